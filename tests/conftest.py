"""Test configuration shared by the whole suite."""

import os

import matplotlib

matplotlib.use("Agg")

from hypothesis import settings  # noqa: E402

# CI runs must be reproducible: hypothesis draws the same examples on every run there.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

# tests/reference/ holds the scripts that generated the reference data with YADE,
# LAMMPS and Octave (command-line programs, not tests or library modules): never
# imported by the doctest collection.
collect_ignore = ["reference"]

# Scheduling only: `make test` hands whole files to two processes (--dist loadfile) in
# collection order, so a long file collected last keeps one process busy after the
# other has finished. The files that take longest (tens of seconds of subprocess runs
# each; `pytest --durations`) are put first; the rest keep their order.
LONG_FILES = (
    "test_ensemble_run.py",
    "test_reproduce.py",
    "test_study.py",
    "test_safety_faults.py",
    "test_safety_cli_contract.py",
    "test_simulate_cli.py",
    "test_examples.py",
    "test_safety_report.py",
    "test_dem_restart.py",
    "test_dem_reliability.py",
)


def pytest_collection_modifyitems(config, items):
    rank = {name: k for k, name in enumerate(LONG_FILES)}
    items.sort(key=lambda it: rank.get(it.path.name, len(LONG_FILES)))

"""Simulation messages: a stress target beyond the packing's strength stops early with
the q/p reached, a contact law that cannot hold an imported packing's forces is refused
before any step, ``--from`` hints use ``--set``, a resume names the setting that
differs, and a kernel cache that cannot be written is a warning, not the end of a run."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from forcenet.cli import main
from forcenet.errors import SimulationError
from sims.base import Equilibrium, StressTarget
from sims.protocols import State, _StrengthWatch

ROOT = Path(__file__).resolve().parents[1]
ISO = ROOT / "data" / "quick-isobaric.gsd"
LAMMPS = ROOT / "tests" / "reference" / "lammps"
FORCENET = [sys.executable, "-m", "forcenet"]


def _err(argv, capsys):
    capsys.readouterr()
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1, err
    return err


# -- a target beyond the packing's strength -------------------------------------------------
def test_target_beyond_strength_stops_early_naming_the_q_over_p_reached(tmp_path):
    # the packing of data/quick-isobaric.gsd peaks near q/p 0.44; the target is 0.6
    # (without the watch: ~620 000 steps, 3-5 min, "DEM integration blew up")
    r = subprocess.run(
        [*FORCENET, "simulate", "--from", f"{ISO}:0", "--path", "isobaric:600"]
        + ["--out", str(tmp_path / "x.gsd"), "--no-progress"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 2, r.stderr
    assert "target beyond what the packing holds; q/p reached 0.4" in r.stderr, r.stderr
    assert "q/p = 0.6" in r.stderr and "blew up" not in r.stderr
    steps = int(re.search(r"after (\d+) steps of straining", r.stderr).group(1))
    assert steps <= 30_000, steps
    assert not (tmp_path / "x.gsd").exists()


def _diag(step, sxx, syy, err):
    return {"steps": step, "sigma_xx": sxx, "sigma_yy": syy, "sigma_xy": 0.0, "stress_error": err}


def _state(qp, p=1000.0):
    return State(StressTarget(p * (1 - qp), p * (1 + qp), None), "isobaric-increment")


def test_strength_watch_leaves_reachable_and_hardening_states_alone():
    crit = Equilibrium()
    # hardening: q/p keeps rising towards the target, slowly, for 200 000 steps
    w = _StrengthWatch(1, _state(0.6), crit)
    for n in range(0, 200_000, 200):
        qp = 0.6 * n / 250_000
        w(_diag(n, 1000 * (1 - qp), 1000 * (1 + qp), 0.6 - qp))
    # a state whose target is at most GAP above what is reached, and a hydrostatic one
    for st in (_state(0.47), State(StressTarget(1200.0, 1200.0, None), "hydrostatic")):
        w = _StrengthWatch(1, st, crit)
        for n in range(0, 100_000, 200):
            w(_diag(n, 580.0, 1420.0, 0.2))


def test_strength_watch_stops_a_packing_that_peaked_below_the_target():
    w = _StrengthWatch(3, _state(0.6), Equilibrium())
    with pytest.raises(SimulationError, match=r"q/p reached 0\.44 \(step 4000\)") as exc:
        for n in range(0, 100_000, 200):
            qp = 0.44 * min(n, 4000) / 4000 - (0.0 if n < 4000 else 1e-6 * (n - 4000))
            w(_diag(n, 1000 * (1 - qp), 1000 * (1 + qp), 0.2))
    assert "state 3" in str(exc.value) and "q/p = 0.6" in str(exc.value)
    assert "after 20000 steps" in str(exc.value)  # MIN_STEPS (> 3 x the 4000 to the peak)


# -- --from: contact law, contact modulus, frame ---------------------------------------------
def test_hertz_mindlin_on_a_linear_packing_is_refused_before_any_step(tmp_path, capsys):
    out = tmp_path / "hm.gsd"
    argv = ["simulate", "--from", ISO, "--path", "isobaric:5:1", "--out", out, "--no-progress"]
    err = _err([*argv, "--set", "contact_law=hertz_mindlin"], capsys)
    assert str(ISO) in err and "contact_law=hertz_mindlin" in err
    assert "cannot reproduce the packing's contact forces" in err and "blew up" not in err
    assert "made with contact_law=linear" in err
    assert not out.exists() and not (tmp_path / ".hm.gsd.partial.gsd").exists()


def test_from_an_import_without_modulus_hints_set_e(tmp_path, capsys):
    lam = tmp_path / "lam.gsd"
    assert (
        main(
            [
                "convert",
                str(lam),
                "--lammps",
                str(LAMMPS / "atoms.dump"),
                str(LAMMPS / "pairs.dump"),
            ]
        )
        == 0
    )
    err = _err(
        ["simulate", "--from", f"{lam}:0", "--path", "isobaric:5", "--out", tmp_path / "x.gsd"],
        capsys,
    )
    assert f"--from {lam}:0" in err and "--set E=VALUE" in err and "params={" not in err
    assert "lammps packing" in err


def test_from_with_a_frame_that_is_not_a_number(capsys, tmp_path):
    err = _err(
        ["simulate", "--from", f"{ISO}:abc", "--path", "isobaric:5", "--out", tmp_path / "x.gsd"],
        capsys,
    )
    assert f"{ISO}:abc" in err and "frame 'abc' is not an integer" in err
    assert "no such file" not in err


# -- resuming with another --n -------------------------------------------------------------------
def test_resume_with_another_n_names_both(tmp_path, capsys):
    out = tmp_path / "q.gsd"
    run = ["simulate", "--preset", "quick-hydrostatic", "--out", out, "--no-progress"]
    assert main([str(a) for a in [*run, "--n", "40"]]) == 0
    err = _err([*run, "--n", "50", "--resume"], capsys)
    assert str(out) in err and "N=40 particles, not --n 50" in err
    # an interrupted run: its checkpoint says which setting differs
    k = tmp_path / "k.gsd"
    p = subprocess.Popen(
        [
            *FORCENET,
            "simulate",
            "--preset",
            "quick-hydrostatic",
            "--n",
            "40",
            "--out",
            str(k),
            "--no-progress",
            "--force",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    ckpt = tmp_path / "k.gsd.ckpt.npz"
    deadline = time.monotonic() + 120
    while not ckpt.exists() and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert ckpt.exists()
    err = _err(
        [
            "simulate",
            "--preset",
            "quick-hydrostatic",
            "--out",
            k,
            "--no-progress",
            "--n",
            "50",
            "--resume",
        ],
        capsys,
    )
    assert "k.gsd.ckpt.npz" in err and "n=40 in the checkpoint, --n 50 requested" in err


# -- numba's cache under ulimit -f --------------------------------------------------------------
CACHED_KERNEL = """
import sys
from numba import njit
if sys.argv[1] == "guarded":
    from sims.dem._kernel_loader import _guard_cache_writes
    _guard_cache_writes()

@njit(cache=True)
def total(n):
    s = 0.0
    for k in range(n):
        s += k * 0.5
    return s

print(total(10))
"""


def _ulimit_run(tmp_path, script_args, blocks=1):
    script = tmp_path / "kernel.py"
    script.write_text(CACHED_KERNEL)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    cmd = f"ulimit -f {blocks}; exec {sys.executable} {script} {script_args}"
    return subprocess.run(
        ["bash", "-c", cmd], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300
    )


def test_kernel_cache_write_failure_is_one_warning(tmp_path):
    plain = _ulimit_run(tmp_path / "a", "plain") if (tmp_path / "a").mkdir() is None else None
    assert plain.returncode != 0 and "File too large" in plain.stderr  # what ulimit does
    (tmp_path / "b").mkdir()
    r = _ulimit_run(tmp_path / "b", "guarded")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "22.5"
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "warning: cannot write the compiled kernels to" in lines[0]
    assert str(tmp_path / "b" / "cache") in lines[0] and "[Errno 27]" in lines[0]
    assert not [p for p in (tmp_path / "b" / "cache").rglob("*") if ".tmp." in p.name]


@pytest.mark.slow
def test_simulate_under_ulimit_with_a_cold_kernel_cache(tmp_path):
    # every kernel compiles (~1-2 min) and numba's cache files exceed the limit
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    out = tmp_path / "q.gsd"
    cmd = (
        f"ulimit -f 400; exec {sys.executable} -m forcenet simulate --preset "
        f"quick-hydrostatic --n 40 --out {out} --no-progress"
    )
    r = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=env, timeout=900)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("cannot write the compiled kernels") == 1, r.stderr
    assert out.exists()

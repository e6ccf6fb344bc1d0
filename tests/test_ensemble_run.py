"""Ensembles: local pool and a Dask LocalCluster give identical members; failures are
isolated and a rerun completes only what is missing."""

import json
import os
import signal
import threading
import time

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import forcenet
from forcenet.cli import main
from sims.ensemble import Member, is_finished, make_members, run_ensemble

N = 60  # tiny members: the test checks plumbing and identity, not physics


def _frames(path):
    with forcenet.open(path) as t:
        return [(s.positions.copy(), s.contacts.fn.copy()) for s in t]


def _members(seeds):
    return make_members("quick-hydrostatic", seeds, n=N)


def test_local_pool_and_dask_cluster_agree(tmp_path):
    distributed = pytest.importorskip("distributed")
    # two members on two workers: both run at once on either scheduler (more members
    # would check nothing two do not, at many times the cost)
    members = _members([1, 2])
    local = run_ensemble(members, tmp_path / "local", workers=2, progress=False)
    assert local["failed"] == [] and local["done"] == 2
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        with distributed.Client(cluster) as client:
            dask = run_ensemble(
                members, tmp_path / "dask", scheduler=client.scheduler.address, progress=False
            )
    assert dask["failed"] == [] and dask["done"] == 2
    for m in members:
        a = _frames(tmp_path / "local" / f"{m.name}.gsd")
        b = _frames(tmp_path / "dask" / f"{m.name}.gsd")
        assert len(a) == len(b) > 1
        for (pa, fa), (pb, fb) in zip(a, b):
            assert_array_equal(pa, pb)
            assert_array_equal(fa, fb)
    # different seeds really are different members
    assert not np.array_equal(
        _frames(tmp_path / "local" / f"{members[0].name}.gsd")[-1][0],
        _frames(tmp_path / "local" / f"{members[1].name}.gsd")[-1][0],
    )
    # a rerun skips every finished member
    again = run_ensemble(members, tmp_path / "local", workers=2, progress=False)
    assert again["skipped"] == 2 and again["done"] == 0


def test_failed_member_is_reported_and_rerun_completes_only_it(tmp_path):
    members = _members([5, 6])
    bad = Member("broken", "quick-hydrostatic", 7, n=N, overrides={"mu": -1})
    out = run_ensemble(members + [bad], tmp_path, workers=2, progress=False)
    assert out["failed"] == ["broken"]
    row = [r for r in out["members"] if r["name"] == "broken"][0]
    assert "mu" in row["error"]
    assert all(is_finished(m, tmp_path) for m in members)
    again = run_ensemble(members, tmp_path, workers=2, progress=False)
    assert again["skipped"] == 2


def test_killed_member_resumes_on_rerun(tmp_path):
    victim, other = _members([8, 9])
    result = {}
    t = threading.Thread(
        target=lambda: result.update(
            run_ensemble([victim, other], tmp_path, workers=2, progress=False)
        )
    )
    t.start()
    pid_file = tmp_path / f"{victim.name}.pid"
    traj = tmp_path / f"{victim.name}.gsd"
    deadline = time.time() + 240
    killed = False
    while time.time() < deadline and t.is_alive():
        if pid_file.exists() and traj.exists():
            try:
                with forcenet.open(traj) as tr:
                    n = len(tr)
            except Exception:
                n = 0
            if n >= 1:
                try:
                    os.kill(int(pid_file.read_text()), signal.SIGKILL)
                    killed = True
                except (ProcessLookupError, ValueError):
                    pass
                break
        time.sleep(0.05)
    t.join()
    if not killed:
        pytest.skip("member finished before it could be killed")
    status = {r["name"]: r for r in result["members"]}
    assert status[victim.name]["status"] == "failed"
    assert "SIGKILL" in status[victim.name]["error"]
    assert status[other.name]["status"] == "done"
    again = run_ensemble([victim, other], tmp_path, workers=2, progress=False)
    st = {r["name"]: r["status"] for r in again["members"]}
    assert st == {victim.name: "done", other.name: "skipped"}
    # the resumed member ends with the frames of an uninterrupted run
    ref = run_ensemble([victim], tmp_path / "ref", workers=1, progress=False)
    assert ref["done"] == 1
    a, b = _frames(traj), _frames(tmp_path / "ref" / f"{victim.name}.gsd")
    assert len(a) == len(b)
    for (pa, fa), (pb, fb) in zip(a, b):
        assert_array_equal(pa, pb)
        assert_array_equal(fa, fb)


def test_cli_ensemble_run_and_report(tmp_path, capsys):
    rc = main(
        [
            "ensemble",
            "run",
            "--preset",
            "quick-hydrostatic",
            "--seeds",
            "11-12",
            "--n",
            str(N),
            "--out",
            str(tmp_path / "ens"),
            "--no-progress",
        ]
    )
    assert rc == 0
    summary = json.loads((tmp_path / "ens" / "ensemble.json").read_text())
    assert summary["done"] == 2
    rc = main(
        [
            "ensemble",
            "report",
            str(tmp_path / "ens"),
            "--out",
            str(tmp_path / "rep"),
            "--no-progress",
        ]
    )
    assert rc == 0
    doc = json.loads((tmp_path / "rep" / "ensemble.json").read_text())
    names = [p["name"] for p in doc["pooled"]]
    assert "hydrostatic_growth" in names
    hg = doc["pooled"][names.index("hydrostatic_growth")]
    assert hg["k"] == 2 and hg["ci"][0] < hg["estimate"] < hg["ci"][1]
    assert (tmp_path / "rep" / "forest_hydrostatic_growth.png").stat().st_size > 1000
    assert (tmp_path / "rep" / "report.json").exists()


@pytest.mark.parametrize(
    "argv,match",
    [
        (
            ["ensemble", "run", "--preset", "quick-hydrostatic", "--seeds", "a-b", "--out", "x"],
            "--seeds",
        ),
        (
            [
                "ensemble",
                "run",
                "--preset",
                "quick-hydrostatic",
                "--seeds",
                "1",
                "--grid",
                "mu",
                "--out",
                "x",
            ],
            "--grid",
        ),
        (["ensemble", "report", "/nonexistent/dir", "--out", "x"], "not a directory"),
    ],
)
def test_cli_bad_input(argv, match, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0]

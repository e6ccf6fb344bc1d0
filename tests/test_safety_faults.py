"""Issue #14 with real processes: kills, concurrent writers, ensembles, checkpoints.

Simulations use a tiny configuration (N = 40, two states) so the whole file stays fast;
``FORCENET_CHECKPOINT_SECONDS=0`` (kill tests only) checkpoints at every engine check and
``FORCENET_FAULT_KILL_AFTER=k`` SIGKILLs the writer right after its k-th atomic rename
(here: checkpoint writes), so kills land at reproducible points.
"""

import hashlib
import json
import os
import resource
import signal
import subprocess
import sys
import time

import pytest

import forcenet
from forcenet._safeio import OutputLock
from forcenet.io.gsd import write_trajectory
from forcenet.io.synthetic import make_scaled_trajectory

F = [sys.executable, "-m", "forcenet"]
# Seed of the tiny run. A 40-disc packing at p/E ~ 1e-8 is marginal: whether its
# preparation meets the equilibrium criterion within max_steps is a property of the
# realization (after the CPU-independent state path, seeds 1, 5 and 8 stall at a stress
# error of 2-13 % with the forces balanced; 2, 3, 4, 6 and 7 finish in 3-10 s). Seed 3
# reaches equilibrium in a few seconds for n = 40; the premise of these tests is the
# safety behaviour (locks, kills, resumes), not the physics. The reference fixture
# names this constant if a later change of the engine makes the run stall again.
TINY_SEED = 3
TINY = [
    "--preset",
    "quick-hydrostatic",
    "--seed",
    str(TINY_SEED),
    "--n",
    "40",
    "--set",
    "pressures=[10,20]",
    "--set",
    "porosity=null",
    "--set",
    "fast_pressure=null",
    "--set",
    "max_strain_step=2e-4",
    "--no-progress",
]


def simulate(out, *extra, env=None, **kw):
    e = dict(os.environ, **(env or {}))
    return subprocess.run(
        [*F, "simulate", *TINY, "--out", str(out), *extra],
        capture_output=True,
        text=True,
        env=e,
        **kw,
    )


def digest(path):
    """Hash of every frame's exact state (positions, forces, step)."""
    with forcenet.open(path) as t:
        return [
            hashlib.sha256(
                s.positions.tobytes()
                + s.contacts.fn.tobytes()
                + s.contacts.ft.tobytes()
                + str(s.step).encode()
            ).hexdigest()
            for s in t
        ]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted run of the tiny configuration."""
    out = tmp_path_factory.mktemp("faults") / "ref.gsd"
    r = simulate(out)
    assert r.returncode == 0, (
        f"the tiny run (seed TINY_SEED={TINY_SEED}) failed; if it is 'no equilibrium after "
        f"... steps', this realization no longer settles: pick another seed that does. "
        f"stderr: {r.stderr}"
    )
    d = digest(out)
    assert len(d) == 2
    return out, d


def test_simulate_refuses_an_existing_trajectory(tmp_path, capsys):
    from forcenet.cli import main

    out = tmp_path / "precious.gsd"
    write_trajectory(out, make_scaled_trajectory([100.0, 200.0, 300.0], n=30, seed=1))
    before = out.read_bytes()
    rc = main(["simulate", *TINY, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "precious.gsd: already exists (use --resume" in err and "--force" in err
    assert out.read_bytes() == before


def test_force_keeps_the_old_file_until_the_new_run_is_complete(tmp_path, reference):
    out = tmp_path / "precious.gsd"
    write_trajectory(out, make_scaled_trajectory([100.0, 200.0, 300.0], n=30, seed=1))
    before = out.read_bytes()
    r = simulate(
        out, "--force", env={"FORCENET_FAULT_KILL_AFTER": "2", "FORCENET_CHECKPOINT_SECONDS": "0"}
    )
    assert r.returncode == -signal.SIGKILL
    assert out.read_bytes() == before  # the kill did not cost a single old frame
    assert (tmp_path / ".precious.gsd.new.gsd.ckpt.npz").exists()
    r = simulate(out, "--resume")  # continues the replacement run
    assert r.returncode == 0, r.stderr
    assert digest(out) == reference[1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["precious.gsd"]


def test_second_writer_is_refused_with_the_pid(tmp_path, reference):
    out = tmp_path / "run.gsd"
    first = subprocess.Popen(
        [*F, "simulate", *TINY, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.time() + 60
        while not OutputLock.is_locked(out) and time.time() < deadline:
            time.sleep(0.02)
        assert OutputLock.is_locked(out), "first writer never took its lock"
        second = simulate(out, "--force")
        assert second.returncode == 2
        assert f"run.gsd is locked by PID {first.pid} (started " in second.stderr
        third = simulate(out, "--resume")
        assert third.returncode == 2 and f"PID {first.pid}" in third.stderr
    finally:
        _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert digest(out) == reference[1]  # the one writer's file is whole


def test_kill_during_preparation_resumes_bitwise(tmp_path, reference):
    """a kill during the preparation costs at most one check interval."""
    out = tmp_path / "k.gsd"
    r = simulate(out, env={"FORCENET_FAULT_KILL_AFTER": "3", "FORCENET_CHECKPOINT_SECONDS": "0"})
    assert r.returncode == -signal.SIGKILL
    import numpy as np

    with np.load(tmp_path / "k.gsd.ckpt.npz") as z:
        info = json.loads(str(z["runner_json"]))
    assert info["preparing"] is True and info["phase"] >= 0  # killed inside prepare()
    r = simulate(out, "--resume")
    assert r.returncode == 0, r.stderr
    assert digest(out) == reference[1]
    assert not (tmp_path / "k.gsd.ckpt.npz").exists() and not (tmp_path / "k.gsd.lock").exists()


def test_resume_of_a_complete_file_says_so(reference, capsys):
    from forcenet.cli import main

    out, d = reference
    before = out.read_bytes()
    rc = main(["simulate", *TINY, "--out", str(out), "--resume"])
    assert rc == 0
    assert f"{out} is complete (2 frames); nothing to resume" in capsys.readouterr().out
    assert out.read_bytes() == before


def test_resume_of_another_runs_file_is_refused(reference, capsys):
    from forcenet.cli import main

    out, _ = reference
    other = TINY_SEED + 1  # the last --seed counts
    rc = main(["simulate", *TINY, "--seed", str(other), "--out", str(out), "--resume"])
    err = capsys.readouterr().err
    assert rc == 2 and f"not a complete run of quick-hydrostatic with seed {other}" in err


def test_resume_of_a_file_killed_before_its_first_frame_starts_over(tmp_path, reference):
    """A kill after the file was opened but before any frame and checkpoint (seen in a
    study member): the empty file holds nothing to lose, so ``--resume`` runs afresh."""
    import gsd.hoomd

    out = tmp_path / "empty.gsd"
    gsd.hoomd.open(str(out), "w").close()
    with gsd.hoomd.open(str(out), "r") as t:
        assert len(t) == 0
    r = simulate(out, "--resume")
    assert r.returncode == 0, r.stderr
    assert digest(out) == reference[1]


def test_failed_checkpoint_write_leaves_no_temporary(tmp_path):
    """ulimit -f below the checkpoint's size (real subprocess): one line naming the
    checkpoint, no ``*.ckpt.npz.tmp`` left, an earlier checkpoint kept intact."""
    import textwrap

    code = textwrap.dedent(
        f"""
        import numpy as np, resource, sys
        from pathlib import Path
        from sims.presets._checkpoint import save_checkpoint

        class Engine:  # the state of a real engine is arrays and JSON strings
            def __init__(self, n):
                self.n = n
            def state_dict(self):
                return {{"pos": np.arange(self.n, dtype=float), "params_json": "{{}}"}}

        p = Path({str(tmp_path / "u.gsd.ckpt.npz")!r})
        save_checkpoint(p, Engine(10), {{"frames": 1}})
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
        try:
            save_checkpoint(p, Engine(100_000), {{"frames": 2}})
        except Exception as exc:
            print(type(exc).__name__, exc)
        """
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.stdout.startswith("WriteError "), r.stdout + r.stderr
    assert "u.gsd.ckpt.npz: write failed: file too large" in r.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["u.gsd.ckpt.npz"]
    import numpy as np

    with np.load(tmp_path / "u.gsd.ckpt.npz") as z:  # the earlier checkpoint, whole
        assert json.loads(str(z["runner_json"])) == {"frames": 1} and z["pos"].size == 10


# -- ensembles --------------------------------------------------------------------------
def _fake_finished(d, name, member, frames=3):
    """A finished member as `ensemble run` leaves it (trajectory + done marker)."""
    write_trajectory(
        d / f"{name}.gsd", make_scaled_trajectory([100.0, 200.0, 300.0][:frames], n=30, seed=1)
    )
    (d / f"{name}.done.json").write_text(json.dumps({"frames": frames, "member": member}))


def test_members_die_with_the_ensemble_parent(tmp_path):
    out = tmp_path / "ens"
    parent = subprocess.Popen(
        [
            *F,
            "ensemble",
            "run",
            "--preset",
            "quick-hydrostatic",
            "--seeds",
            "1",
            "--n",
            "300",
            "--out",
            str(out),
            "--no-progress",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    pid_file = out / "quick-hydrostatic_s1.pid"
    deadline = time.time() + 60
    while not pid_file.exists() and time.time() < deadline:
        time.sleep(0.02)
    member = int(pid_file.read_text())
    time.sleep(0.3)
    parent.kill()
    parent.wait()
    deadline = time.time() + 20
    while time.time() < deadline:
        try:
            os.kill(member, 0)
        except ProcessLookupError:
            break
        with open(f"/proc/{member}/stat") as fh:  # reaped by init once dead
            if fh.read().rsplit(")", 1)[1].split()[0] == "Z":
                break
        time.sleep(0.05)
    else:
        os.kill(member, signal.SIGKILL)
        pytest.fail(f"member {member} outlived its killed parent")


def test_rerun_detects_a_live_members_lock(tmp_path):
    from sims.ensemble import Member, run_ensemble

    m = Member("busy", "quick-hydrostatic", 1, n=40)
    with OutputLock(tmp_path / "busy.gsd"):  # a member still running (e.g. orphaned)
        res = run_ensemble([m], tmp_path, workers=1, progress=False)
    row = res["members"][0]
    assert row["status"] == "busy" and f"locked by PID {os.getpid()}" in row["error"]
    assert not (tmp_path / "busy.gsd").exists()  # not started a second time


def test_finished_member_matched_on_full_configuration(tmp_path):
    from sims.ensemble import Member, run_member

    m300 = Member("m", "quick-hydrostatic", 1, n=300)
    _fake_finished(
        tmp_path,
        "m",
        {
            "name": "m",
            "preset": "quick-hydrostatic",
            "seed": 1,
            "n": 300,
            "overrides": {},
            "threads": 1,
        },
    )
    assert run_member(m300, tmp_path)["status"] == "skipped"
    r = run_member(Member("m", "quick-hydrostatic", 1, n=200), tmp_path)
    assert r["status"] == "failed"
    assert "another configuration (n 300 there, 200 asked)" in r["error"]
    r = run_member(Member("m", "quick-hydrostatic", 1, n=300, overrides={"mu": 0.3}), tmp_path)
    assert r["status"] == "failed" and "overrides {} there, {'mu': '0.3'} asked" in r["error"]


def test_ensemble_json_accumulates(tmp_path):
    from sims.ensemble import Member, run_ensemble

    a, b = Member("a", "quick-hydrostatic", 1), Member("b", "quick-hydrostatic", 2)
    for m in (a, b):
        from dataclasses import asdict

        _fake_finished(tmp_path, m.name, asdict(m))
    run_ensemble([a], tmp_path, progress=False)
    run_ensemble([b], tmp_path, progress=False)
    names = [r["name"] for r in json.loads((tmp_path / "ensemble.json").read_text())["members"]]
    assert names == ["a", "b"]


def test_ensemble_report_refuses_to_pool_configurations(tmp_path, capsys):
    from forcenet.cli import main

    for k, mu in enumerate(["0.3", "0.3", "0.5", "0.5"]):
        name = f"quick-hydrostatic_mu{mu}_s{k}"
        _fake_finished(
            tmp_path,
            name,
            {
                "name": name,
                "preset": "quick-hydrostatic",
                "seed": k,
                "n": None,
                "overrides": {"mu": mu},
            },
        )
    rc = main(
        ["ensemble", "report", str(tmp_path), "--out", str(tmp_path / "rep"), "--no-progress"]
    )
    err = capsys.readouterr().err
    assert rc == 2
    assert "2 different configurations" in err and "mu=0.3: 2 member(s)" in err
    assert "mu=0.5: 2 member(s)" in err and "--split" in err
    assert not (tmp_path / "rep").exists()


def test_timeout_is_reported_as_a_timeout(tmp_path):
    from sims.ensemble import Member, run_member

    t0 = time.time()
    r = run_member(Member("slow", "quick-hydrostatic", 1, n=300), tmp_path, timeout=1.5)
    assert r["status"] == "failed"
    assert r["error"].startswith("timed out after 1.5 s")
    assert time.time() - t0 < 30


def test_disk_full_json_leaves_nothing(tmp_path):
    """`--json` under ulimit -f: exit 2, one line naming the file, no truncated JSON."""
    traj = tmp_path / "t.gsd"
    write_trajectory(traj, make_scaled_trajectory([100.0, 200.0], n=60, seed=1))
    lim = 2048
    assert traj.stat().st_size > 0
    r = subprocess.run(
        [*F, "analyze", "tails", str(traj), "--json", str(tmp_path / "o.json")],
        capture_output=True,
        text=True,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (lim, lim)),
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "o.json: write failed: file too large" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.gsd"]


def test_l2_failed_split_report_leaves_no_empty_directory(tmp_path):
    """Issue #32 L2: `ensemble report --split` under a file-size limit fails with exit 2
    and removes the (empty) output directories it created."""
    ens = tmp_path / "ens"
    ens.mkdir()
    for k, mu in enumerate(["0.3", "0.3", "0.5", "0.5"]):
        name = f"quick-hydrostatic_mu{mu}_s{k}"
        member = {"name": name, "preset": "quick-hydrostatic", "seed": k, "n": None,
                  "overrides": {"mu": mu}}  # fmt: skip
        _fake_finished(ens, name, member)
    lim = 30 * 1024
    r = subprocess.run(
        [*F, "ensemble", "report", str(ens), "--out", str(tmp_path / "er2"), "--split",
         "--no-progress"],
        capture_output=True, text=True,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (lim, lim)),
    )  # fmt: skip
    assert r.returncode == 2, r.stderr[-500:]
    assert not (tmp_path / "er2").exists(), sorted(p.name for p in (tmp_path / "er2").rglob("*"))

"""DEMEngine.from_snapshot and `forcenet simulate --from`: continuing any packing."""

from pathlib import Path

import numpy as np
import pytest

import forcenet
from forcenet.cli import main
from forcenet.errors import InputError
from forcenet.io.gsd import read_snapshot, write_trajectory
from forcenet.io.yade import read_yade
from sims.base import Equilibrium, StressTarget
from sims.continuation import parse_path
from sims.dem.engine import DEMEngine, DEMParams
from sims.dem.restart import contact_keys

REF = Path(__file__).parent / "reference" / "yade" / "hydrostatic"
LAW = {"E": 1e9, "kt_ratio": 1.0, "mu": 0.5}


def yade_start():
    return read_yade(
        REF / "start-spheres-00000000.vtk",
        REF / "start-intrs-00000000.vtk",
        REF / "start-periCell-00000001.vtk",
        friction=0.5,
        params=LAW,
    )


def matched(a, b):
    """Indices of the contacts of ``a`` and ``b`` on the same pairs, and the counts."""
    ka, kb = contact_keys(a.contacts.i, a.contacts.j), contact_keys(b.contacts.i, b.contacts.j)
    _, x, y = np.intersect1d(ka, kb, return_indices=True)
    return x, y


@pytest.fixture(scope="module")
def own_static():
    """A small static packing made by forcenet's DEM (hydrostatic, mu = 0.5)."""
    from sims.dem.engine import make_gas

    rng = np.random.default_rng(5)
    radii = rng.uniform(0.8e-3, 1.2e-3, 120)
    pos, box = make_gas(radii, 0.6, rng=rng)
    eng = DEMEngine(pos, radii, box, DEMParams(E=1e9, mu=0.5))
    eng.set_target(StressTarget.hydrostatic(1000.0))
    eng.relax(Equilibrium(unbalanced_ratio=1e-6, stress_tolerance=1e-5, max_steps=2_000_000))
    return eng, eng.snapshot()


def test_own_snapshot_resumes_exactly(own_static):
    eng, snap = own_static
    refined = DEMEngine.from_snapshot(snap)
    assert refined.import_info["max_shift"] < 1e-12 * snap.radii.min()
    assert refined.import_info["spring_from"] == "ft / kt"
    x, y = matched(snap, refined.snapshot())
    # s = -ft / kt: ft comes back up to one step's increment kt vt dt of the residual motion
    ft_back = refined.snapshot().contacts.ft[y]
    assert np.max(np.abs(ft_back - snap.contacts.ft[x])) < 1e-5 * snap.contacts.fn.mean()
    again = DEMEngine.from_snapshot(snap, refine=False)
    assert again.import_info["spring_from"] == "spring"
    s2 = again.snapshot()
    x, y = matched(snap, s2)
    assert len(x) == len(snap.contacts) == len(s2.contacts)
    scale = snap.contacts.fn.mean()
    assert np.max(np.abs(s2.contacts.fn[y] - snap.contacts.fn[x])) < 1e-10 * scale
    # ft from the restored spring (without it ft would be 0); frames do not store the
    # cell's velocity gradient, so ft differs by one step's kt (L l) dt, ~1e-7 of f
    assert np.max(np.abs(snap.contacts.ft)) > 1e-3 * scale
    assert np.max(np.abs(s2.contacts.ft[y] - snap.contacts.ft[x])) < 1e-6 * scale
    again.set_target(StressTarget.hydrostatic(1000.0))
    d0, d1 = eng.diagnostics(), again.diagnostics()
    # unchanged to 1 % of the criterion the packing was relaxed to (1e-6)
    assert abs(d1["unbalanced_ratio"] - d0["unbalanced_ratio"]) < 1e-8


def test_imported_yade_packing_stays_static():
    """A YADE equilibrium (unbalanced 1.8e-7 in YADE) stays put after relax() at its stress.

    The 6-digit centres leave the contact normals 5e-5 rad off, so the imported state
    starts at an unbalanced ratio ~1e-5; relax() meets the criterion within a few
    check intervals and the forces move by less than 1e-3 of the mean force, with the
    same contacts.
    """
    snap = yade_start()
    eng = DEMEngine.from_snapshot(snap)
    assert eng.import_info["residual"] < 1e-9
    eng.set_target(StressTarget(snap.stress[0, 0], snap.stress[1, 1], None))
    before = eng.diagnostics()["unbalanced_ratio"]
    assert before < 1e-4
    crit = Equilibrium(unbalanced_ratio=1e-5, stress_tolerance=1e-4, max_steps=200_000)
    d = eng.relax(crit)
    assert d["unbalanced_ratio"] <= crit.unbalanced_ratio and d["relax_steps"] <= 20_000
    after = eng.snapshot()
    x, y = matched(snap, after)
    assert len(x) == len(snap.contacts) == len(after.contacts)
    scale = snap.contacts.fn.mean()
    assert np.max(np.abs(after.contacts.fn[y] - snap.contacts.fn[x])) < 1e-3 * scale
    assert np.max(np.abs(after.contacts.ft[y] - snap.contacts.ft[x])) < 1e-3 * scale


def test_refinement_is_what_makes_the_forces_right():
    """Without the centre correction the imported forces come back a few per cent off."""
    snap = yade_start()
    raw = DEMEngine.from_snapshot(snap, refine=False).snapshot()
    fixed = DEMEngine.from_snapshot(snap).snapshot()
    scale = snap.contacts.fn.mean()
    x, y = matched(snap, raw)
    assert np.max(np.abs(raw.contacts.fn[y] - snap.contacts.fn[x])) > 1e-2 * scale
    x, y = matched(snap, fixed)
    assert np.max(np.abs(fixed.contacts.fn[y] - snap.contacts.fn[x])) < 1e-9 * scale


def test_params_needed_and_checked():
    snap = yade_start()
    bare = snap.with_(metadata={"engine": "yade"})
    with pytest.raises(InputError, match="no contact modulus"):
        DEMEngine.from_snapshot(bare)
    with pytest.raises(InputError, match="unknown DEM parameter"):
        DEMEngine.from_snapshot(snap, {"stiffness": 3.0})
    eng = DEMEngine.from_snapshot(bare, {"E": 1e9, "mu": 0.4})
    assert eng.params.E == 1e9 and eng.params.mu == 0.4


def test_parse_path():
    sig = np.array([[900.0, 5.0], [5.0, 1100.0]])
    assert [(s.target.sxx, s.target.syy) for s in parse_path("isobaric:10:2", sig)] == [
        (890.0, 1110.0),
        (880.0, 1120.0),
    ]
    assert parse_path("isobaric:10", sig, shear="stress")[0].target.sxy == 5.0
    assert [s.target.sxx for s in parse_path("hydrostatic:200,210", sig)] == [200.0, 210.0]
    assert parse_path("increment:1,-1:3", sig)[-1].target.syy == 1097.0
    for bad, match in [
        ("shear:1", "expected isobaric"),
        ("isobaric:x", "numbers"),
        ("isobaric:10:0", ">= 1"),
        ("hydrostatic:-5", "must be > 0"),
        ("increment:1", "DSXX,DSYY"),
        ("file:/nonexistent/path.txt", "no such file"),
    ]:
        with pytest.raises(InputError, match=match):
            parse_path(bad, sig)


def test_simulate_from_cli(tmp_path, capsys):
    src = tmp_path / "yade.gsd"
    write_trajectory(src, [yade_start()])
    out = tmp_path / "cont.gsd"
    argv = ["simulate", "--from", f"{src}:0", "--path", "increment:10,10", "--out", out]
    argv += ["--no-progress", "--set", "unbalanced_ratio=1e-5"]
    assert main([str(a) for a in argv]) == 0
    frames = [read_snapshot(out, k) for k in range(2)]
    assert [f.metadata["stage"] for f in frames] == ["start", "increment"]
    d = frames[1].stress - frames[0].stress
    assert d[0, 0] == pytest.approx(10.0, abs=0.2) and d[1, 1] == pytest.approx(10.0, abs=0.2)
    assert frames[0].metadata["continued_from"]["engine"] == "yade"
    capsys.readouterr()
    assert main([str(a) for a in argv]) == 2  # exists, no --force
    assert "already exists" in capsys.readouterr().err
    assert main(["simulate", "--from", str(src), "--out", str(tmp_path / "y.gsd")]) == 2
    assert "--path" in capsys.readouterr().err


def _simulate_from(src, out, *extra, env=None):
    import os
    import subprocess
    import sys

    argv = [sys.executable, "-m", "forcenet", "simulate", "--from", f"{src}:0"]
    argv += ["--path", "increment:5,5:3", "--out", str(out), "--no-progress"]
    argv += ["--set", "unbalanced_ratio=1e-5", *extra]
    return subprocess.run(argv, capture_output=True, text=True, env=dict(os.environ, **(env or {})))


def _frames_bytes(path):
    with forcenet.open(path) as t:
        return [
            (s.positions.tobytes(), s.contacts.fn.tobytes(), s.contacts.ft.tobytes(), s.step)
            for s in t
        ]


def test_simulate_from_killed_mid_path_resumes_bitwise(tmp_path):
    """`simulate --from` checkpoints after every state: SIGKILLed after the second
    checkpoint (state 1 saved, its frame not yet written), `--resume` writes the
    missing frame and the rest, and the file equals an uninterrupted run's bit for bit;
    until then OUT does not exist (the frames sit in .OUT.partial.gsd)."""
    import signal

    src = tmp_path / "yade.gsd"
    write_trajectory(src, [yade_start()])
    ref = tmp_path / "ref.gsd"
    r = _simulate_from(src, ref)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "cont.gsd"
    r = _simulate_from(src, out, env={"FORCENET_FAULT_KILL_AFTER": "2"})
    assert r.returncode == -signal.SIGKILL
    partial = tmp_path / ".cont.gsd.partial.gsd"
    assert not out.exists() and partial.exists()
    r = _simulate_from(src, out)  # without --resume: refused, nothing touched
    assert r.returncode == 2 and "--resume to continue it" in r.stderr
    r = _simulate_from(src, out, "--set", "mu=0.3", "--resume")  # another run's checkpoint
    assert r.returncode == 2 and "belongs to a different run" in r.stderr
    r = _simulate_from(src, out, "--resume")
    assert r.returncode == 0, r.stderr
    assert "resumed at state 2" in r.stdout
    assert _frames_bytes(out) == _frames_bytes(ref)
    assert not partial.exists() and not (tmp_path / ".cont.gsd.partial.gsd.ckpt.npz").exists()
    r = _simulate_from(src, out, "--resume")
    assert r.returncode == 0 and "is complete (4 frames); nothing to resume" in r.stdout

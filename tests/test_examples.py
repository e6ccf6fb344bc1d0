"""Smoke tests of examples/: each script runs with short settings and its outputs are sane.

The scripts run in a subprocess (as a user runs them) on a synthetic trajectory, or on
the shipped ``data/quick-hydrostatic.gsd`` when it exists.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
EX = ROOT / "examples"
SHIPPED = ROOT / "data" / "quick-hydrostatic.gsd"


def run_example(name: str, out: Path, *extra: str) -> str:
    src = ["--trajectory", str(SHIPPED)] if SHIPPED.exists() else ["--synthetic", "--n", "300"]
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, str(EX / name), "--out", str(out), *src, *extra],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
        cwd=ROOT,
    )
    assert proc.returncode == 0, f"{name} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _png_ok(path: Path) -> None:
    assert path.exists(), path
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, path


def test_every_example_has_a_smoke_test():
    names = sorted(p.name for p in EX.glob("[0-9][0-9]_*.py"))
    covered = {
        "01_load_trajectory.py",
        "02_graphs.py",
        "03_growth_tests.py",
        "04_tails.py",
        "05_report.py",
    }
    assert set(names) <= covered | set(_EXTRA), (
        f"examples without a smoke test: {sorted(set(names) - covered - set(_EXTRA))}"
    )


_EXTRA: dict = {}


def test_01_load_trajectory(tmp_path):
    stdout = run_example("01_load_trajectory.py", tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "states.csv")))
    assert len(rows) >= 2
    p = [float(r["p_N_per_m"]) for r in rows]
    assert all(x > 0 for x in p)
    assert all(2.0 < float(r["z"]) < 7.0 for r in rows)
    info = json.loads((tmp_path / "frame0.json").read_text())
    assert info["n_frames"] == len(rows) and info["n_particles"] > 100
    assert "frame 0" in stdout


def test_02_graphs(tmp_path):
    run_example("02_graphs.py", tmp_path)
    d = json.loads((tmp_path / "network.json").read_text())
    assert d["networkx_nodes"] == d["n_particles"]
    assert d["networkx_edges"] == d["n_contacts"]
    assert 2.0 < d["mean_degree"] <= d["mean_degree_no_rattlers"] < 7.0
    assert 0.2 < d["strong_fraction"] < 0.6  # f > <f> is a minority of contacts
    _png_ok(tmp_path / "force_network.png")
    _png_ok(tmp_path / "distributions.png")


def _reference_growth(out: Path):
    """Eq. 4 and Eq. 5 computed here, by the library, on the input the example reads
    (the states nearest p = 200 and 210 N/m, as the example picks them)."""
    import forcenet
    from forcenet import growth

    # the shipped run, or the synthetic trajectory the example wrote into ``out``
    src = SHIPPED if SHIPPED.exists() else out / "synthetic-hydrostatic.gsd"
    with forcenet.open(src) as traj:
        frames = list(traj)
    p = np.array([f.pressure for f in frames])
    a, b = int(np.argmin(abs(p - 200.0))), int(np.argmin(abs(p - 210.0)))
    if a == b:
        b = min(a + 1, len(frames) - 1)
    later = [k for k in range(len(frames)) if frames[k].pressure >= frames[a].pressure]
    return (
        growth.hydrostatic_growth(frames[a], frames[b]),
        growth.collapse([frames[k] for k in later], ref_frame=0),
    )


def test_03_growth_tests(tmp_path):
    run_example("03_growth_tests.py", tmp_path)
    d = json.loads((tmp_path / "growth.json").read_text())
    eq4 = d["hydrostatic_growth"]
    ref_eq4, ref_col = _reference_growth(tmp_path)
    # the example reports exactly what the library computes on the same states
    assert eq4["fit"]["slope"] == ref_eq4.fit.slope and eq4["fit"]["n"] == ref_eq4.fit.n
    assert tuple(eq4["fit"]["ci"]) == tuple(ref_eq4.fit.ci)
    assert d["collapse"]["fit"]["slope"] == ref_col.fit.slope
    assert d["collapse"]["weighted"]["estimate"] == ref_col.weighted.estimate
    # and the physics: Eq. 4 and Eq. 5 predict slope 1; a slope off by more than 0.05 is
    # a broken example or analysis. Eq. 4: data/README.md gives 0.9941 on the shipped
    # run; the preset's seeds 1-6 give 0.984-0.995. Eq. 5 is checked on its headline,
    # the force-weighted slope of f on f0 p/p0 (0.975 on the shipped run, 0.965-0.984
    # over seeds 1-6), not on the pooled slope of f/f0 - 1, which the weakest reference
    # contacts drive (docs/preferential-growth-conditions.md, section 7): 1.089 on the
    # shipped run, 1.018-1.512 over the seeds, so no band of 0.05 holds for one packing.
    assert abs(eq4["fit"]["slope"] - 1.0) < 0.05
    assert abs(d["collapse"]["weighted"]["estimate"] - 1.0) < 0.05
    assert {"fig2.png", "fig3.png", "path.png"} <= set(d["figures"])
    if not SHIPPED.exists() or SHIPPED.with_name("quick-isobaric.gsd").exists():
        assert "fig4.png" in d["figures"]
        for axis in d["deviatoric_growth"]["directions"]:
            assert axis["label"] in ("x", "y")
    for name in d["figures"]:
        _png_ok(tmp_path / name)


def test_04_tails(tmp_path):
    run_example("04_tails.py", tmp_path)
    d = json.loads((tmp_path / "tails.json").read_text())
    assert d["n"] > 100 and d["best"] in d["fits"]
    assert d["xmin"] == 1.0 and 0 < d["n_tail"] < d["n"]
    lam = d["fits"]["exponential"]["params"]["lam"]
    assert 0.3 < lam < 10  # in units of 1/<f>
    assert d["exponential_vs_power_law"]["first"] == "exponential"
    for name in d["figures"]:
        _png_ok(tmp_path / name)


def test_05_report(tmp_path):
    stdout = run_example("05_report.py", tmp_path, "--quick")
    rep = tmp_path / "report"
    d = json.loads((rep / "report.json").read_text())
    assert d["schema"] == "forcenet-report/1"
    eq4 = next(t for t in d["tests"] if t["name"] == "hydrostatic_growth")
    assert eq4["status"] == "ok" and eq4["n"] > 100
    # the report's Eq. 4 slope is the library's HC3 slope, rounded to the report's 4
    # significant digits, on the frames it names
    import forcenet
    from forcenet import growth

    src = SHIPPED if SHIPPED.exists() else None
    if src is not None:
        with forcenet.open(src) as traj:
            a, b = eq4["frames"]
            ref = growth.hydrostatic_growth(traj[a], traj[b])
        assert eq4["estimate"] == float(f"{ref.fit.slope:.4g}")
        assert eq4["ci"] == [float(f"{v:.4g}") for v in ref.fit.ci]
    assert abs(eq4["estimate"] - 1.0) < 0.05  # Eq. 4 predicts 1
    assert (rep / "report.md").read_text().count("hydrostatic_growth") >= 2
    assert "data:image/png;base64," in (rep / "report.html").read_text()
    for f in d["figures"]:
        _png_ok(rep / f["file"])
    assert "report:" in stdout

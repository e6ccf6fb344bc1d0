"""Stress-force-fabric (forcenet.network.fabric) against exact Fourier series and invariants."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import forcenet
from forcenet import Box
from forcenet.cli import main
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.fabric import fabric_anisotropy, partial_stresses, rose

DATA = Path(__file__).resolve().parents[1] / "data"


def _angles_from(a_c, theta_c, m):
    """m contact angles on [0, pi) at the quantiles of E ~ 1 + a_c cos 2(theta - theta_c)."""
    grid = np.linspace(0.0, math.pi, 200001)
    pdf = 1 + a_c * np.cos(2 * (grid - theta_c))
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(grid))])
    cdf /= cdf[-1]
    return np.interp((np.arange(m) + 0.5) / m, cdf, grid)


def _snapshot(theta, fn, ft, length=None, n_particles=400, seed=0):
    """A state whose contacts have the given angles and forces (positions at random)."""
    m = theta.size
    rng = np.random.default_rng(seed)
    box = Box(20.0, 20.0)
    pos = rng.random((n_particles, 2)) * 20.0
    i = rng.integers(0, n_particles, m)
    j = (i + 1 + rng.integers(0, n_particles - 1, m)) % n_particles
    i, j = np.minimum(i, j), np.maximum(i, j)
    ell = np.ones(m) if length is None else length
    n = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    contacts = ContactSet(i=i, j=j, fn=fn, ft=ft, branch=n * ell[:, None])
    return Snapshot(box=box, positions=pos, radii=np.full(n_particles, 0.5), contacts=contacts)


def _series(a_c=0.0, th_c=0.0, a_n=0.0, th_n=0.0, a_t=0.0, th_t=0.0, a_l=0.0, th_l=0.0, m=4000):
    th = _angles_from(a_c, th_c, m)
    fn = 1.0 + a_n * np.cos(2 * (th - th_n))
    ft = -a_t * np.sin(2 * (th - th_t))
    ell = 1.0 + a_l * np.cos(2 * (th - th_l))
    return _snapshot(th, fn, ft, ell)


def test_recovers_exact_second_order_series():
    s = _series(a_c=0.3, th_c=0.4, a_n=0.5, th_n=-0.2, a_t=0.2, th_t=0.9, a_l=0.1, th_l=1.2)
    fab = fabric_anisotropy(s, n_boot=50)
    for name, a, th in [
        ("contact", 0.3, 0.4),
        ("normal_force", 0.5, -0.2),
        ("tangential_force", 0.2, 0.9),
        ("branch_length", 0.1, 1.2),
    ]:
        got = getattr(fab, name)
        assert_allclose(got.magnitude, a, rtol=0, atol=2e-3, err_msg=name)
        assert_allclose(math.radians(got.angle_deg), th, rtol=0, atol=5e-3, err_msg=name)
    assert_allclose(fab.f0, 1.0, rtol=0, atol=2e-3)


def test_relation_holds_to_first_order_for_coaxial_small_anisotropies():
    """q/p of the Love-Weber stress against (a_c + a_n + a_t)/2: the error is second order."""
    errs = []
    for eps in (0.04, 0.02):
        s = _series(a_c=eps, a_n=1.5 * eps, a_t=0.5 * eps)  # all along x
        fab = fabric_anisotropy(s, n_boot=50)
        assert_allclose(fab.q_over_p_predicted, 1.5 * eps, rtol=0.02)
        errs.append(abs(fab.q_over_p_predicted - fab.q_over_p))
    assert errs[1] < 0.35 * errs[0]  # halving the anisotropies quarters the error


def test_rotating_the_packing_rotates_the_directions_only():
    th = _angles_from(0.2, 0.3, 3000)
    fn = 1.0 + 0.3 * np.cos(2 * (th + 0.5))
    ft = -0.1 * np.sin(2 * (th - 0.1))
    a = fabric_anisotropy(_snapshot(th, fn, ft), n_boot=50)
    b = fabric_anisotropy(_snapshot(th + 0.25, fn, ft), n_boot=50)
    for name in ("contact", "normal_force", "tangential_force"):
        assert_allclose(getattr(b, name).magnitude, getattr(a, name).magnitude, rtol=1e-9)
        d = (getattr(b, name).angle_deg - getattr(a, name).angle_deg) % 180.0
        assert_allclose(d, math.degrees(0.25), atol=1e-6)
    assert_allclose(b.q_over_p, a.q_over_p, rtol=1e-9)


def test_partial_stresses_add_up_and_weak_forces_are_the_small_ones():
    s = _series(a_c=0.1, a_n=0.4, a_t=0.1)
    part = partial_stresses(s, mu=0.5)
    total = np.einsum("ci,cj->ij", s.contacts.forces(), np.asarray(s.contacts.branch)) / s.box.area
    assert_allclose(part.weak + part.strong, total, rtol=1e-12, atol=1e-12)
    assert 0 < part.pressure_share_weak < part.contact_share_weak < 1
    # weak contacts of this series lie near theta = pi/2, the minor axis: they carry less q
    assert part.deviator_share_weak < part.pressure_share_weak


def test_rose_density_integrates_to_one():
    s = _series(a_c=0.3, m=2000)
    r = rose(s, 12)
    assert_allclose(np.sum(r["density"] * np.diff(r["edges"])), 1.0, rtol=1e-12)
    assert np.argmax(r["density"]) in (0, 11)  # the major direction of normals is theta = 0


def test_bad_arguments_are_named():
    s = _series(m=200)
    with pytest.raises(InputError, match="n_boot"):
        fabric_anisotropy(s, n_boot=10)
    with pytest.raises(InputError, match="blocks"):
        fabric_anisotropy(s, blocks=1)
    with pytest.raises(InputError, match="alpha"):
        fabric_anisotropy(s, alpha=1.5)
    with pytest.raises(InputError, match="Snapshot"):
        fabric_anisotropy("frame.gsd")
    few = _snapshot(np.linspace(0, 3, 5), np.ones(5), np.zeros(5))
    with pytest.raises(DegenerateDataError, match="5 force-bearing"):
        fabric_anisotropy(few)


@pytest.mark.skipif(not (DATA / "quick-isobaric.gsd").exists(), reason="no shipped data")
def test_relation_within_five_percent_on_the_shipped_isobaric_path():
    """Every state of the shipped isobaric path with q/p >= 0.05: (a_c + a_n + a_t)/2
    within 5% of the measured q/p (checked against the DEM's own stress)."""
    with forcenet.open(DATA / "quick-isobaric.gsd") as traj:
        states = [s for s in traj if s.deviator_ratio >= 0.05]
    assert len(states) >= 5
    for s in states:
        fab = fabric_anisotropy(s, n_boot=50)
        assert fab.tested
        assert_allclose(fab.q_over_p, s.deviator_ratio, rtol=1e-6)
        assert abs(fab.relative_error) < 0.05, (s.step, fab.summary())
        assert fab.relative_error_ci[0] < 0 < fab.relative_error_ci[1]


@pytest.mark.skipif(not (DATA / "quick-isobaric.gsd").exists(), reason="no shipped data")
def test_cli_writes_json_and_refuses_bad_input(tmp_path, capsys):
    out = tmp_path / "fab.json"
    f = str(DATA / "quick-isobaric.gsd")
    assert main(["analyze", "fabric", f, "--bootstrap", "50", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["frame"] == 11 and d["fabric"]["tested"] is True
    assert "weak contacts" in capsys.readouterr().out
    assert main(["analyze", "fabric", f, "--bootstrap", "50", "--json", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["analyze", "fabric", f, "--frame", "40"]) == 2
    assert "--frame 40" in capsys.readouterr().err
    assert main(["analyze", "fabric", f, "--bootstrap", "5"]) == 2


def test_docs_fabric_numbers_come_from_the_shipped_file():
    """Every row of docs/fabric.md's table and its prose numbers, against the JSON."""
    root = Path(__file__).resolve().parents[1]
    doc = (root / "docs" / "fabric.md").read_text()
    d = json.loads((root / "docs" / "data" / "fabric" / "quick-isobaric.json").read_text())
    rows = [r for r in d["states"] if r["fabric"]["tested"]]
    path_section = doc.split("## Over seeds")[0]
    table = [ln for ln in path_section.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    assert len(table) == len(rows)

    def pr(a):
        lo, hi = a["projected_ci"]
        return f"{a['projected']:.3f} [{lo:.3f}, {hi:.3f}]"

    for line, r in zip(table, rows):
        f, ps = r["fabric"], r["partial_stresses"]
        e, (elo, ehi) = 100 * f["relative_error"], f["relative_error_ci"]
        want = (
            f"| {r['frame']} | {f['q_over_p']:.3f} | {pr(f['contact'])} | "
            f"{pr(f['normal_force'])} | {pr(f['tangential_force'])} | "
            f"{f['branch_length']['projected']:.3f} | {f['q_over_p_predicted']:.4f} | "
            f"{e:+.1f}% [{100 * elo:+.1f}, {100 * ehi:+.1f}] | "
            f"{100 * ps['pressure_share_weak']:.1f}% | {100 * ps['deviator_share_weak']:.1f}% |"
        )
        assert line == want
    err = [abs(r["fabric"]["relative_error"]) for r in rows]
    assert max(err) <= 0.006 and "within 0.6%" in doc
    with_l = [r["fabric"]["q_over_p_with_branch"] / r["fabric"]["q_over_p"] - 1 for r in rows]
    assert -0.075 <= min(with_l) and max(with_l) <= -0.015 and "2-7% below" in doc
    assert all(r["fabric"]["contact"]["projected_ci"][0] < 0 for r in rows)
    wq = [r["partial_stresses"]["deviator_share_weak"] for r in rows]
    wp = [r["partial_stresses"]["pressure_share_weak"] for r in rows]
    assert 0.195 <= min(wq) and max(wq) < 0.245 and "20-24% of q" in doc
    assert all(0.285 <= x < 0.295 for x in wp) and "29% of p" in doc


@pytest.mark.skipif(not (DATA / "quick-isobaric.gsd").exists(), reason="no shipped data")
def test_report_records_the_relation_and_study_metrics_read_it():
    from forcenet.report import build_report
    from forcenet.workflows.study.metrics import METRICS

    rep = build_report(DATA / "quick-isobaric.gsd", figures=False, attachment=False, compare=False)
    t = rep.test("stress_force_fabric")
    assert t.status == "ok" and t.frames == (10,) and t.prediction == 0
    d = t.to_dict()
    direct = fabric_anisotropy(forcenet.open(DATA / "quick-isobaric.gsd")[10], n_boot=400, rng=0)
    assert d["exact"]["estimate"] == pytest.approx(direct.relative_error, rel=1e-12)
    assert METRICS["fabric_a_n"].read(d) == (d["details"]["a_n"], d["details"]["a_n_ci"])
    assert METRICS["fabric_relation"].read(d)[0] == d["exact"]["estimate"]
    assert METRICS["weak_deviator_share"].read(d)[0] == pytest.approx(0.2, abs=0.01)
    hydro = build_report(
        DATA / "quick-hydrostatic.gsd", figures=False, attachment=False, compare=False
    )
    s = hydro.test("stress_force_fabric")
    assert s.status == "skipped" and "deviatoric" in s.reason


def test_docs_fabric_jam_ratio_table_comes_from_the_shipped_study_table():
    root = Path(__file__).resolve().parents[1]
    doc = (root / "docs" / "fabric.md").read_text()
    d = json.loads((root / "docs" / "data" / "studies" / "jam-ratio.table.json").read_text())
    rows = {(r["level"], r["metric"]): r for r in d["rows"]}

    def f(r, digits=3):
        return f"{r['estimate']:.{digits}f} [{r['ci_lo']:.{digits}f}, {r['ci_hi']:.{digits}f}]"

    for ratio in (1, 2, 10, 100):
        lv = f"jam_ratio={ratio}"
        line = (
            f"| {ratio} | {f(rows[(lv, 'fabric_relation')])} | {f(rows[(lv, 'fabric_a_c')])} | "
            f"{f(rows[(lv, 'fabric_a_n')])} | {f(rows[(lv, 'fabric_a_t')])} | "
            f"{f(rows[(lv, 'weak_deviator_share')], 2)} |"
        )
        assert line in doc, line
        rel = rows[(lv, "fabric_relation")]
        assert rel["ci_lo"] < 0 < rel["ci_hi"] and rows[(lv, "fabric_a_c")]["ci_lo"] < 0
    w = {r: rows[(f"jam_ratio={r}", "weak_deviator_share")]["estimate"] for r in (1, 10, 100)}
    assert round(w[1], 2) == 0.13 and round(w[10], 2) == round(w[100], 2) == -0.28
    assert "carry 13% of q" in doc and "they carry -28%" in doc


def test_docs_fabric_q_over_p_table_comes_from_the_shipped_study_table():
    root = Path(__file__).resolve().parents[1]
    doc = (root / "docs" / "fabric.md").read_text()
    d = json.loads((root / "docs" / "data" / "studies" / "q-over-p.table.json").read_text())
    rows = {(r["level"], r["metric"]): r for r in d["rows"]}

    def f(r, digits=3):
        return f"{r['estimate']:.{digits}f} [{r['ci_lo']:.{digits}f}, {r['ci_hi']:.{digits}f}]"

    for q in ("0.1", "0.2", "0.3", "0.4"):
        lv = f"q_over_p={q}"
        line = (
            f"| {q} | {f(rows[(lv, 'fabric_relation')])} | {f(rows[(lv, 'fabric_a_c')])} | "
            f"{f(rows[(lv, 'fabric_a_n')])} | {f(rows[(lv, 'fabric_a_t')])} | "
            f"{f(rows[(lv, 'weak_deviator_share')])} |"
        )
        assert line in doc, line
    w01 = rows[("q_over_p=0.1", "weak_deviator_share")]["estimate"]
    w04 = rows[("q_over_p=0.4", "weak_deviator_share")]["estimate"]
    assert round(100 * w01) == 12 and round(100 * w04) == 2 and "12% at q/p = 0.1 to 2%" in doc
    r04 = rows[("q_over_p=0.4", "fabric_relation")]
    assert (
        f"{100 * r04['estimate']:.1f}% [{100 * r04['ci_lo']:.1f}%, {100 * r04['ci_hi']:.1f}%]"
        in doc
    )
    for q in ("0.1", "0.2", "0.3"):
        r = rows[(f"q_over_p={q}", "fabric_relation")]
        assert r["ci_lo"] < 0 < r["ci_hi"]

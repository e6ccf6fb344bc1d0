"""Tests of forcenet.report: JSON keys, Markdown = JSON numbers, skips, bad inputs."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from forcenet import report as R  # noqa: E402
from forcenet.errors import FileFormatError, InputError  # noqa: E402
from forcenet.io.synthetic import make_packing, make_scaled_trajectory, scaled_sequence  # noqa: E402
from forcenet.report import _format  # noqa: E402

TEST_KEYS = {
    "name",
    "title",
    "run",
    "status",
    "reason",
    "hypothesis",
    "equation",
    "method",
    "parameter",
    "unit",
    "n",
    "estimate",
    "ci",
    "p_value",
    "prediction",
    "verdict",
    "caveats",
    "frames",
    "paper",
    "details",
    "figures",
    "exact",
}
RUN_KEYS = {
    "label",
    "source",
    "engine",
    "preset",
    "protocol",
    "seed",
    "params",
    "equilibrium_criterion",
    "n_particles",
    "n_frames",
    "box",
    "porosity",
    "coordination",
    "states",
    "metadata",
}
STATE_KEYS = {
    "frame",
    "step",
    "kind",
    "pressure",
    "sigma_xx",
    "sigma_yy",
    "sigma_xy",
    "q_over_p",
    "target",
    "n_contacts",
    "sliding_fraction",
    "porosity",
    "z",
    "z_no_rattlers",
    "unbalanced_ratio",
    "stress_error",
    "steps",
    "stage",
    "equilibrium_reached",
}

FAST = dict(attachment=False, compare=False)


@pytest.fixture(scope="module")
def hydro():
    """Hydrostatic synthetic path through the paper's 0.2 -> 0.21 kN/m increment."""
    return make_scaled_trajectory(
        [10.0, 200.0, 210.0, 300.0, 500.0, 1000.0], n=300, noise=0.03, seed=4
    )


@pytest.fixture(scope="module")
def hydro_report(hydro, tmp_path_factory):
    rep = R.build_report(hydro, label="hydro", **FAST)
    out = tmp_path_factory.mktemp("rep")
    R.write_report(rep, out, html=True)
    return rep, out


def test_json_schema_and_keys(hydro_report):
    rep, out = hydro_report
    d = json.loads((out / "report.json").read_text())
    assert d["schema"] == "forcenet-report/1"
    assert {
        "schema",
        "forcenet_version",
        "title",
        "created",
        "run",
        "runs",
        "tests",
        "network",
        "figures",
        "claims",
        "notes",
    } <= set(d)
    assert set(d["run"]) == RUN_KEYS
    assert d["runs"]["hydro"] == d["run"]
    assert d["run"]["n_particles"] == 300 and d["run"]["n_frames"] == 6
    for s in d["run"]["states"]:
        assert set(s) == STATE_KEYS
    assert set(d["run"]["porosity"]) == {"target", "reached", "deviation", "note"}
    assert set(d["run"]["coordination"]) == {"with_rattlers", "without_rattlers"}
    assert d["tests"], "no tests in the report"
    for t in d["tests"]:
        assert set(t) == TEST_KEYS, t["name"]
        assert t["status"] in ("ok", "skipped", "error")
        assert t["status"] != "error", (t["name"], t["reason"])
        if t["ci"] is not None:
            assert len(t["ci"]) == 2 and t["ci"][0] <= t["ci"][1]
    for f in d["figures"]:
        assert set(f) == {"file", "caption", "test", "run"}
        assert (out / f["file"]).stat().st_size > 10_000
    assert R.read_report(out)["schema"] == R.SCHEMA


def test_numbers_in_markdown_equal_json(hydro_report):
    rep, out = hydro_report
    d = json.loads((out / "report.json").read_text())
    md = (out / "report.md").read_text()
    rows = _md_table(md, "| test | run | status |")
    ran = [t for t in d["tests"] if t["status"] != "skipped"]
    assert len(rows) == len(ran) >= 5
    skipped = _md_table(md, "| test | run | reason |")
    assert [r[0] for r in skipped] == [t["name"] for t in d["tests"] if t["status"] == "skipped"]
    assert [r[2] for r in skipped] == [t["reason"] for t in d["tests"] if t["status"] == "skipped"]
    for row, t in zip(rows, ran):
        assert row[0] == t["name"] and row[2] == t["status"]
        for cell, key in zip(row[3:8], ("n", "estimate", "ci", "p_value", "prediction")):
            v = t[key]
            if key == "ci":
                want = "n/a" if v is None else f"[{R.fmt(v[0])}, {R.fmt(v[1])}]"
                assert cell == want
            else:
                assert cell == R.fmt(v), (t["name"], key)
                if v is not None and key != "n":
                    assert float(cell) == pytest.approx(v, rel=0, abs=0)  # same digits
    states = _md_table(md, "| frame | kind | p (kN/m) |")
    assert len(states) == len(d["run"]["states"])
    for row, s in zip(states, d["run"]["states"]):
        # pressures shown in kN/m: the JSON's N/m value / 1000, same digits
        assert row[0] == R.fmt(s["frame"]) and row[2] == R.fmt(_format._kn(s["pressure"]))
        assert float(row[2]) * 1e3 == pytest.approx(s["pressure"], rel=1e-12)
        assert row[6] == R.fmt(s["n_contacts"]) and row[8] == R.fmt(s["z"])


def _md_table(md: str, header_start: str) -> list[list[str]]:
    lines = md.splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith(header_start))
    rows = []
    for line in lines[k + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip()[1:-1].split(" | ")])
    return rows


def test_html_has_figures_inline(hydro_report):
    rep, out = hydro_report
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(rep.figures) >= 2
    assert "<table>" in html


def test_run_section_values(hydro, hydro_report):
    rep, _ = hydro_report
    run = rep.runs[0].to_dict()
    assert run["engine"] == "synthetic" and run["seed"] == 4
    assert run["porosity"]["reached"] == pytest.approx(hydro[0].porosity, rel=1e-3)
    assert run["coordination"]["with_rattlers"] == pytest.approx(hydro[0].coordination(), rel=1e-3)
    assert [s["kind"] for s in run["states"]] == ["hydrostatic"] * 6
    p = [s["pressure"] for s in run["states"]]
    assert p == pytest.approx([10.0, 200.0, 210.0, 300.0, 500.0, 1000.0], rel=1e-3)


def test_one_frame_skips_growth_with_reason(tmp_path):
    s = make_packing(200, seed=2, pressure=200.0)
    rep = R.build_report([s], **FAST)
    names = {t.name: t for t in rep.tests}
    for name in (
        "hydrostatic_growth",
        "hydrostatic_collapse",
        "deviatoric_growth_x",
        "deviatoric_growth_y",
        "growth_kernel",
    ):
        t = names[name]
        assert t.status == "skipped", name
        assert "frame" in t.reason, t.reason
        assert t.estimate is None and t.ci is None
    md = R.write_report(rep, tmp_path).read_text()
    assert "Tests that do not apply" in md
    for name in ("hydrostatic_growth", "deviatoric_growth_x"):
        t = names[name]
        assert f"| {name} | {t.run} | {t.reason} |" in md  # one row with the reason
        assert f"(`{name}`)" not in md  # and no section of its own


def test_hydrostatic_only_skips_deviatoric(hydro_report):
    rep, _ = hydro_report
    t = rep.test("deviatoric_growth_x")
    assert t.status == "skipped" and "deviatoric" in t.reason


def test_exact_scaling_gives_slope_one(hydro):
    exact = make_scaled_trajectory([200.0, 210.0], n=200, seed=3)
    rep = R.build_report(exact, figures=False, **FAST)
    t = rep.test("hydrostatic_growth")
    assert t.status == "ok"
    assert t.estimate == pytest.approx(1.0, abs=1e-3)
    assert t.ci[0] <= 1.0 <= t.ci[1]
    assert t.prediction == 1.0
    assert t.frames == (0, 1)


def test_deviatoric_increment_found():
    s = make_packing(300, seed=5, pressure=1000.0)
    path = scaled_sequence(
        s, [(1000.0, 1000.0), (950.0, 1050.0), (900.0, 1100.0), (890.0, 1110.0)], noise=0.02, rng=1
    )
    rep = R.build_report(path, figures=False, **FAST)
    for axis in "xy":
        t = rep.test(f"deviatoric_growth_{axis}")
        assert t.status == "ok", t.reason
        assert t.frames == (2, 3)
        assert t.ci[0] <= 1.0 <= t.ci[1]


def test_bad_inputs(tmp_path):
    with pytest.raises(FileFormatError, match="does not exist"):
        R.build_report(tmp_path / "missing.gsd")
    with pytest.raises(InputError, match="expected a trajectory"):
        R.build_report(42)
    with pytest.raises(InputError, match="Snapshots"):
        R.build_report(["not a snapshot", 3])
    with pytest.raises(InputError, match="ref_p"):
        R.ReportOptions(ref_p=-1.0)
    with pytest.raises(InputError, match="which"):
        R.ReportOptions(which="tangential")
    with pytest.raises(InputError, match="Report"):
        R.write_report({"not": "a report"}, tmp_path)
    bad = tmp_path / "bad.gsd"
    bad.write_bytes(b"this is not a gsd file")
    with pytest.raises(FileFormatError):
        R.build_report(bad)
    f = tmp_path / "file"
    f.write_text("x")
    rep = R.build_report([make_packing(50, seed=1)], figures=False, **FAST)
    with pytest.raises(InputError, match="not a directory"):
        R.write_report(rep, f)
    with pytest.raises(FileFormatError, match="schema"):
        (tmp_path / "r.json").write_text(json.dumps({"schema": "other/9"}))
        R.read_report(tmp_path / "r.json")


def test_write_is_atomic_and_replaces_stale_figures(tmp_path, hydro):
    rep = R.build_report(hydro, **FAST)
    R.write_report(rep, tmp_path)
    (tmp_path / "keep.txt").write_text("user file")
    one = R.build_report([hydro[0]], **FAST)
    R.write_report(one, tmp_path)
    d = json.loads((tmp_path / "report.json").read_text())
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == sorted(f["file"] for f in d["figures"])
    assert (tmp_path / "keep.txt").read_text() == "user file"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".report-tmp")]


def test_rounding_is_stable():
    assert _format._num(0.123456789) == 0.1235
    assert _format._num(float("nan")) is None
    assert R.fmt(_format._num(12345.678)) == "1.235e+04"
    assert _format._clean({"a": np.float64(1.0) / 3, "b": [np.int64(2)]}) == {"a": 0.3333, "b": [2]}


def test_cli_report_on_file_and_directory(tmp_path, hydro, capsys):
    from forcenet.cli import main
    from forcenet.io.gsd import write_trajectory

    runs = tmp_path / "runs"
    runs.mkdir()
    write_trajectory(runs / "a.gsd", hydro)
    write_trajectory(runs / "b.gsd", hydro[:2])
    out = tmp_path / "rep"
    assert (
        main(
            [
                "report",
                str(runs / "a.gsd"),
                "--out",
                str(out),
                "--quiet",
                "--no-figures",
                "--no-compare",
            ]
        )
        == 0
    )
    d = json.loads((out / "report.json").read_text())
    assert d["run"]["source"].endswith("a.gsd") and d["figures"] == []
    assert (
        main(
            [
                "report",
                str(runs),
                "--out",
                str(tmp_path / "both"),
                "--quiet",
                "--no-figures",
                "--no-compare",
            ]
        )
        == 0
    )
    d2 = json.loads((tmp_path / "both" / "report.json").read_text())
    assert set(d2["runs"]) == {"a", "b"} and "run" not in d2
    assert {t["run"] for t in d2["tests"]} == {"a", "b"}
    capsys.readouterr()
    assert main(["report", str(tmp_path / "nope.gsd"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("forcenet: error:") and "nope.gsd" in err and err.count("\n") == 1
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["report", str(empty), "--out", str(out)]) == 2
    assert "no *.gsd" in capsys.readouterr().err


def test_pymunk_runs_carry_the_indeterminacy_warning():
    frames = make_scaled_trajectory([200.0, 210.0], n=150, noise=0.01, seed=6)
    diag = {"unbalanced_ratio": 1e-6, "indeterminacy_r_cold": 0.62, "indeterminacy_eps_equal": 0.08}
    meta = {"engine": "pymunk", "equilibrium": {"unbalanced_ratio": 1e-5}}
    frames = [f.with_(diagnostics=diag, metadata={**f.metadata, **meta}) for f in frames]
    rep = R.build_report(frames, figures=False, **FAST)
    t = rep.test("hydrostatic_growth")
    warn = [c for c in t.caveats if c.startswith("pymunk")]
    assert len(warn) == 1
    assert "r = 0.62" in warn[0] and "NOT well above" in warn[0]  # dp/p = 0.05 < 3 * 0.08
    assert any("criterion 1e-05: reached" in c for c in t.caveats)


def test_equilibrium_not_reached_is_flagged():
    frames = make_scaled_trajectory([200.0, 210.0], n=150, noise=0.01, seed=6)
    meta = {"equilibrium": {"unbalanced_ratio": 1e-5, "stress_tolerance": 1e-4}}
    frames = [
        f.with_(
            diagnostics={"unbalanced_ratio": u, "stress_error": 1e-5},
            metadata={**f.metadata, **meta},
        )
        for f, u in zip(frames, (1e-6, 3e-4))
    ]
    rep = R.build_report(frames, figures=False, **FAST)
    t = rep.test("hydrostatic_growth")
    assert any("NOT reached in frame(s) [1]" in c for c in t.caveats)
    states = rep.runs[0].to_dict()["states"]
    assert [s["equilibrium_reached"] for s in states] == [True, False]


DATA = Path(__file__).resolve().parent.parent / "data"


@pytest.mark.skipif(not (DATA / "quick-hydrostatic.gsd").exists(), reason="no shipped data")
def test_shipped_engine_trajectory_full_run_section_and_elastic_share():
    rep = R.build_report(DATA / "quick-hydrostatic.gsd", figures=False, **FAST)
    run = rep.runs[0].to_dict()
    assert run["engine"] != "synthetic" and run["n_particles"] == 1000
    assert run["porosity"]["target"] == 0.167 and run["porosity"]["note"]
    assert run["equilibrium_criterion"]["unbalanced_ratio"] == 1e-5
    assert all(s["equilibrium_reached"] for s in run["states"])
    assert run["coordination"]["without_rattlers"] > run["coordination"]["with_rattlers"]
    eq4 = rep.test("hydrostatic_growth")
    assert eq4.status == "ok" and 0.95 < eq4.estimate < 1.05
    assert eq4.frames == (2, 3)  # p = 0.2 -> 0.21 kN/m
    el = rep.test("elastic_response")
    assert el.status == "ok", el.reason
    assert el.details["elastic_share"] > 0.9


@pytest.mark.skipif(not (DATA / "quick-hydrostatic.gsd").exists(), reason="no shipped data")
@pytest.mark.parametrize("n_inconsistent, status", [(3, "ok"), (900, "skipped")])
def test_elastic_share_skipped_when_the_sliding_iteration_does_not_settle(
    monkeypatch, n_inconsistent, status
):
    """A handful of contacts cycling between states (seen in settled increments) keeps the
    test; most contacts left inconsistent (seen near the stress peak, where the 'share'
    came out as -1666) skips it with the reason."""
    import dataclasses

    from forcenet import stiffness

    real = stiffness.compare_with_increment

    def unsettled(*a, **k):
        res = real(*a, **k)
        resp = dataclasses.replace(res.response, converged=False, n_inconsistent=n_inconsistent)
        return dataclasses.replace(res, response=resp)

    monkeypatch.setattr(stiffness, "compare_with_increment", unsettled)
    rep = R.build_report(DATA / "quick-hydrostatic.gsd", figures=False, **FAST)
    el = rep.test("elastic_response")
    assert el.status == status
    if status == "skipped":
        assert "did not settle: 900 of " in el.reason and "no linear elastic answer" in el.reason


@pytest.mark.skipif(not (DATA / "quick-hydrostatic.gsd").exists(), reason="no shipped data")
def test_collapse_skip_names_the_reference_frame():
    """--ref-p above every stored state: Eq. 5 is skipped and the reason names the frame
    (not a literal '{ref}')."""
    rep = R.build_report(DATA / "quick-hydrostatic.gsd", figures=False, **{**FAST, "ref_p": 1e6})
    t = rep.test("hydrostatic_collapse")
    assert t.status == "skipped"
    assert "p0 = 1 kN/m (frame 6)" in t.reason and "{" not in t.reason

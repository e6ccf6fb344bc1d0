"""Tests of forcenet.workflows.reproduce: stages, resumability, the claim table.

The default tests replace the engine by seeded synthetic trajectories (forcenet.io.synthetic)
written through the same trajectory writer, so they check the pipeline (stages, ledger,
skip/resume, the claim table, report files) in seconds. The real quick preset end to end
is the ``slow`` test.
"""

from __future__ import annotations

import json
import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from forcenet.errors import InputError  # noqa: E402
from forcenet.io.gsd import write_trajectory  # noqa: E402
from forcenet.io.synthetic import make_packing, make_scaled_trajectory, scaled_sequence  # noqa: E402
from forcenet.workflows import reproduce as RP  # noqa: E402

FAST = {"compare": False}
# the tests of the stage logic (what is rerun) do not read the report: no figures,
# mesoscale or attachment sections there
STAGES_ONLY = {**FAST, "figures": False, "mesoscale": False, "attachment": False}


def _fake_simulate(calls):
    def sim(preset, seed, path, progress, threads):
        calls.append(preset)
        if preset.endswith("hydrostatic"):
            frames = make_scaled_trajectory(
                [10.0, 200.0, 210.0, 400.0, 1000.0], n=250, noise=0.03, seed=seed
            )
        else:
            s = make_packing(250, seed=seed, pressure=1000.0)
            frames = scaled_sequence(
                s,
                [
                    (1000.0, 1000.0),
                    (950.0, 1050.0),
                    (910.0, 1090.0),
                    (900.0, 1100.0),
                    (890.0, 1110.0),
                ],
                noise=0.03,
                rng=seed,
            )
        write_trajectory(path, frames)
        return {}

    return sim


@pytest.fixture
def fake_engine(monkeypatch):
    calls = []
    monkeypatch.setattr(RP, "_simulate", _fake_simulate(calls))
    return calls


def test_pipeline_claims_and_resume(tmp_path, fake_engine, capsys):
    res = RP.reproduce("quick", tmp_path, seed=3, progress=False, report_options=FAST)
    runs = ["quick-hydrostatic", "quick-isobaric", "quick-isobaric-compressed"]
    assert fake_engine == runs
    assert res["report"] == tmp_path / "report.md"
    d = json.loads((tmp_path / "report.json").read_text())
    assert set(d["runs"]) == {"hydrostatic", "isobaric", "isobaric-compressed"}
    claims = {c["test"]: c for c in d["claims"] if c["test"]}
    assert claims["hydrostatic_growth"]["run"] == "hydrostatic"
    for name in ("hydrostatic_growth", "deviatoric_growth_x", "deviatoric_growth_y"):
        c = claims[name]
        assert c["ours"] is not None and c["ci"][0] <= c["ours"] <= c["ci"][1]
        t = next(t for t in d["tests"] if t["name"] == name and t["run"] == c["run"])
        assert (c["ours"], c["ci"]) == (t["estimate"], t["ci"])  # same numbers everywhere
    # both readings of the isobaric preparation side by side, each from its own run
    for name in ("deviatoric_growth_x", "deviatoric_growth_y"):
        c = claims[name]
        t2 = next(t for t in d["tests"] if t["name"] == name and t["run"] == "isobaric-compressed")
        assert (c["ours_2"], c["ci_2"]) == (t2["estimate"], t2["ci"])
        assert "0.01 kN/m" in c["reading_2"] and "1 kN/m" in c["reading_1"]
    assert "ours_2" not in claims["hydrostatic_growth"]
    por = [c for c in d["claims"] if c["claim"].startswith("Porosity")]
    assert len(por) == 2 and all(c["ours"] is not None for c in por)
    assert [c.get("ours_2") is not None for c in por] == [False, True]
    md = (tmp_path / "report.md").read_text()
    assert "## The paper's claims next to our numbers" in md
    assert "ours, reading 2" in md and "- reading 2: jammed at 0.01 kN/m" in md
    assert "1.0 +/- 0.066" in md and "~0.92" in md
    out = capsys.readouterr().out
    assert "claim" in out and f"report: {tmp_path / 'report.md'}" in out

    # rerun: every stage is skipped
    res2 = RP.reproduce("quick", tmp_path, seed=3, progress=False, report_options=FAST)
    assert fake_engine == runs
    assert res2["stages"] == {
        "hydrostatic": "skipped (finished trajectory)",
        "isobaric": "skipped (finished trajectory)",
        "isobaric-compressed": "skipped (finished trajectory)",
        "report": "skipped (report up to date)",
    }
    assert res2["claims"] == d["claims"]


def test_damaged_trajectory_is_redone(tmp_path, fake_engine):
    RP.reproduce("quick", tmp_path, seed=2, progress=False, echo=None, report_options=STAGES_ONLY)
    iso = tmp_path / "quick-isobaric.gsd"
    iso.write_bytes(iso.read_bytes()[:200])  # truncated: no longer a finished trajectory
    res = RP.reproduce(
        "quick", tmp_path, seed=2, progress=False, echo=None, report_options=STAGES_ONLY
    )
    assert fake_engine == [
        "quick-hydrostatic",
        "quick-isobaric",
        "quick-isobaric-compressed",
        "quick-isobaric",
    ]
    assert res["stages"]["hydrostatic"].startswith("skipped")
    assert res["stages"]["isobaric"].startswith("ran")
    assert res["stages"]["report"] == "ran"  # its input changed


def test_new_seed_redoes_everything(tmp_path, fake_engine):
    RP.reproduce("quick", tmp_path, seed=1, progress=False, echo=None, report_options=STAGES_ONLY)
    RP.reproduce("quick", tmp_path, seed=2, progress=False, echo=None, report_options=STAGES_ONLY)
    assert fake_engine.count("quick-hydrostatic") == 2
    d = json.loads((tmp_path / "reproduce.json").read_text())
    assert d["seed"] == 2


def test_bad_arguments(tmp_path):
    with pytest.raises(InputError, match="preset"):
        RP.reproduce("huge", tmp_path)
    with pytest.raises(InputError, match="seed"):
        RP.reproduce("quick", tmp_path, seed=-1)
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match="not a directory"):
        RP.reproduce("quick", f)


def test_cli_reproduce_registered():
    from forcenet.cli import build_parser

    args = build_parser().parse_args(["reproduce", "--preset", "quick", "--out", "x"])
    # --seed defaults to None (1 when run) so that --seed and --seeds exclude each other
    assert args.preset == "quick" and args.seed is None and args.seeds is None
    args = build_parser().parse_args(["reproduce", "--seeds", "1-4", "--out", "x"])
    assert args.seeds == "1-4"


@pytest.mark.slow
def test_quick_preset_end_to_end(tmp_path):
    """The real engine: quick presets, report, claims (a few minutes)."""
    pytest.importorskip("sims.presets")
    res = RP.reproduce("quick", tmp_path, seed=1, progress=False, echo=None, report_options=FAST)
    d = json.loads((tmp_path / "report.json").read_text())
    eq4 = next(
        t for t in d["tests"] if t["name"] == "hydrostatic_growth" and t["run"] == "hydrostatic"
    )
    assert eq4["status"] == "ok", eq4["reason"]
    assert 0.9 < eq4["estimate"] < 1.1
    for name in ("deviatoric_growth_x", "deviatoric_growth_y"):
        t = next(t for t in d["tests"] if t["name"] == name and t["run"] == "isobaric")
        assert t["status"] == "ok", t["reason"]
        assert 0.0 < t["estimate"] < 2.0
    for f in d["figures"]:
        assert (tmp_path / f["file"]).stat().st_size > 10_000
    assert res["stages"]["report"] == "ran"


def test_html_run_names_the_html_report_last(tmp_path, fake_engine, capsys):
    RP.reproduce("quick", tmp_path, seed=3, progress=False, html=True, report_options=FAST)
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1] == f"report: {tmp_path / 'report.html'}"
    assert (tmp_path / "report.html").exists() and (tmp_path / "report.md").exists()


def test_a_users_report_in_out_is_not_replaced_without_force(tmp_path, fake_engine, capsys):
    """Issue #32 D1: a report.json / report.md the user has in --out survives; nothing
    runs; --force replaces it; a rerun over our own report needs no --force."""
    from forcenet.cli import main
    from forcenet.errors import OutputExistsError

    out = tmp_path / "rp2"
    out.mkdir()
    (out / "report.json").write_text('{"mine": 1}')
    (out / "report.md").write_text("my notes")
    with pytest.raises(OutputExistsError, match="did not write"):
        RP.reproduce("quick", out, progress=False, report_options=FAST)
    assert (out / "report.json").read_text() == '{"mine": 1}'
    assert fake_engine == [] and not (out / "reproduce.json").exists()
    assert main(["reproduce", "--out", str(out), "--no-progress"]) == 2
    assert "did not write" in capsys.readouterr().err
    RP.reproduce("quick", out, progress=False, force=True, report_options=FAST)
    assert json.loads((out / "report.json").read_text())["claims"]
    RP.reproduce("quick", out, progress=False, report_options=FAST)  # ours now: no refusal


def test_a_users_claims_file_is_not_replaced_without_force(tmp_path):
    from forcenet.errors import OutputExistsError
    from forcenet.workflows.seed_pooling import reproduce_seeds

    (tmp_path / "claims.json").write_text('{"mine": 1}')
    with pytest.raises(OutputExistsError, match="did not write"):
        reproduce_seeds("quick", tmp_path, [1, 2], progress=False, echo=None)
    assert (tmp_path / "claims.json").read_text() == '{"mine": 1}'

"""Smoke test of examples/general_loading.py: two seeds of the rotation and cycle presets at
N = 80, pooled per pair and per group; the summary recomputed from the per-seed points."""

import json
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "general_loading.py"


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("gl")
    argv = sys.argv
    sys.argv = [str(SCRIPT), "--out", str(out), "--seeds", "1", "2", "--n", "80"]
    try:
        with pytest.raises(SystemExit) as e:
            runpy.run_path(str(SCRIPT), run_name="__main__")
    finally:
        sys.argv = argv
    assert e.value.code == 0
    return out, json.loads((out / "general_loading.json").read_text())


def _tested(points):
    return [p for p in points if p["slope"] is not None and p["stage"] != "isobaric-ramp"]


def test_pairs_pooled_over_both_seeds(result):
    out, doc = result
    assert (out / "general_loading.png").stat().st_size > 10_000
    rot = doc["pooled_pairs"]["rotation"]
    cyc = doc["pooled_pairs"]["cycle"]
    assert len(rot) == 18 and len(cyc) == 10  # 90 degrees in 5-degree steps; 5 + 5 steps
    assert [r["stage"] for r in cyc] == ["cycle-load"] * 5 + ["cycle-unload"] * 5
    for r in rot + cyc:
        assert r["k"] == 2
        # a random-effects estimate is a weighted mean of the members
        assert min(r["seed_slopes"]) - 1e-12 <= r["estimate"] <= max(r["seed_slopes"]) + 1e-12
        assert r["ci"][0] < r["estimate"] < r["ci"][1]


def test_unloading_minus_loading_is_the_mean_of_the_seeds_differences(result):
    _, doc = result
    diffs = []
    for s in (1, 2):
        pts = _tested(doc["per_seed"][f"cycle/seed{s}"]["points"])
        load = [p["slope"] for p in pts if p["dp_over_p"] > 0]
        unload = [p["slope"] for p in pts if p["dp_over_p"] < 0]
        assert len(load) == len(unload) == 5
        diffs.append(np.mean(unload) - np.mean(load))
    row = {r["group"]: r for r in doc["summary"]}["cycle unloading - loading"]
    assert row["estimate"] == pytest.approx(np.mean(diffs), rel=1e-12)
    half = 12.7062047361747 * np.std(diffs, ddof=1) / np.sqrt(2)  # t(0.975, 1 dof)
    assert row["ci"] == pytest.approx([np.mean(diffs) - half, np.mean(diffs) + half], rel=1e-9)


def test_hysteresis_beyond_a_p_dependent_slope_is_recomputed_from_the_points(result):
    """Issue #28 item 2: the unloading pairs' residual from the loading slopes' line in
    p_ref (per seed), the part of the unloading - loading difference that a slope rising
    with p does not explain."""
    _, doc = result
    beyond = []
    for s in (1, 2):
        pts = _tested(doc["per_seed"][f"cycle/seed{s}"]["points"])
        load = [p for p in pts if p["dp_over_p"] > 0]
        unload = [p for p in pts if p["dp_over_p"] < 0]
        b1, b0 = np.polyfit([p["p"] for p in load], [p["slope"] for p in load], 1)
        beyond.append(np.mean([p["slope"] - (b0 + b1 * p["p"]) for p in unload]))
    row = {r["group"]: r for r in doc["summary"]}[
        "cycle unloading - loading beyond a p-dependent slope"
    ]
    assert row["estimate"] == pytest.approx(np.mean(beyond), rel=1e-9, abs=1e-12)
    assert row["k"] == 2

"""Coverage of the growth-regression intervals on spatially correlated synthetic
contacts (why the particle-clustered variance is floored at HC3, and where neither
interval holds), and the calibration tables of docs/growth.md against the shipped
``docs/data/calibration/growth_intervals.json`` (written by
``examples/calibrate_growth_intervals.py``)."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from forcenet.growth._calibration import eiv_coverage, lattice_packing, spatial_coverage

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "docs" / "data" / "calibration" / "growth_intervals.json"
DOC = ROOT / "docs" / "growth.md"


def _script():
    spec = importlib.util.spec_from_file_location(
        "calibrate_growth_intervals", ROOT / "examples" / "calibrate_growth_intervals.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def shipped():
    return json.loads(RESULT.read_text())


def test_lattice_packing_has_mean_contact_number_4():
    pairs, mid = lattice_packing(32, seed=0)
    z = 2 * pairs.shape[0] / 32**2
    assert 3.8 < z < 4.2 and np.all(pairs[:, 0] < pairs[:, 1])
    assert np.all((mid >= 0) & (mid < 32))


def test_floor_keeps_the_dyadic_interval_nominal_under_force_balance():
    # anti-correlated contacts of a particle: the raw dyadic variance is biased low
    # (coverage about 89% on 64 particles), the HC3 floor restores about 97%
    r = spatial_coverage(300, case="balance", m=8, share=1.0, blocks=(4,), seed=5)
    c = r["coverage"]
    assert c["dyadic_floored"] >= 0.93, c
    assert c["dyadic_unfloored"] <= c["dyadic_floored"] - 0.03, c
    assert r["floor_active_share"] > 0.8


def test_residuals_correlated_beyond_a_diameter_defeat_hc3_and_dyadic():
    # a Gaussian random field of correlation length 2 diameters: contacts of different
    # particles are correlated, which neither interval sees; blocks larger than the
    # correlation length do better
    r = spatial_coverage(150, case="field", ell=2.0, m=16, share=0.5, blocks=(4,), seed=6)
    c = r["coverage"]
    assert c["hc3"] < 0.7 and c["dyadic_floored"] < 0.75, c
    assert c["block_bootstrap_4d"] > c["dyadic_floored"] + 0.05, c


# ---------------------------------------------------------------------------------------
# the shipped result file and the docs
def test_docs_print_the_shipped_calibration_tables(shipped):
    text = DOC.read_text()
    tables = _script().markdown(shipped)
    missing = [line for line in tables.splitlines() if line and line not in text]
    assert not missing, "docs/growth.md lacks (or misprints) these rows of the JSON:\n" + "\n".join(
        missing
    )
    assert shipped["command"] in text


def test_shipped_calibration_supports_the_docs_claims(shipped):
    spatial = {s["label"]: s for s in shipped["spatial"]}
    for label, s in spatial.items():
        c = s["coverage"]
        if s["case"] != "field":
            # without correlation beyond a particle the floored dyadic interval is nominal
            assert 0.94 <= c["dyadic_floored"] <= 0.98, (label, c)
        else:
            assert c["dyadic_floored"] < 0.94, (label, c)
    for label in ("force-balance anti-correlation", "force-balance, 64 particles"):
        c = spatial[label]["coverage"]
        assert c["dyadic_unfloored"] < 0.94 < c["dyadic_floored"], (label, c)
    for e in shipped["eiv"]:
        assert e["ols"]["coverage"] < 0.8
        for m in ("deming", "simex"):
            assert 0.93 <= e[m]["coverage"] <= 0.97, (e["label"], m, e[m])
    for d in shipped["dem"]:
        for row in d["rows"]:
            assert row["se_dyadic"] == pytest.approx(row["se_dyadic_unfloored"], rel=1e-12)


def test_docs_prose_numbers_come_from_the_shipped_file(shipped):
    text = " ".join(DOC.read_text().split())
    floored = [s["coverage"]["dyadic_floored"] for s in shipped["spatial"] if s["case"] != "field"]
    assert f"covers {100 * min(floored):.1f}-{100 * max(floored):.1f}%" in text
    spatial = {s["label"]: s["coverage"] for s in shipped["spatial"]}
    a = spatial["force-balance anti-correlation"]["dyadic_unfloored"]
    b = spatial["force-balance, 64 particles"]["dyadic_unfloored"]
    assert f"falls to {100 * a:.1f}% under force balance and to {100 * b:.1f}% on 64" in text
    x = next(r for d in shipped["dem"] for r in d["rows"] if r["regression"] == "eq6_x")
    wider = x["block_bootstrap"][-1]["se"] / x["se_dyadic"] - 1
    assert f"Eq. 6 x with 8 d cells ({100 * wider:.0f}% wider)" in text


@pytest.mark.slow
def test_shipped_calibration_reproduces(shipped):
    """Two cases of the shipped file, re-run with its seeds and replicate counts."""
    mod = _script()
    n_eiv = shipped["eiv"][0]["n_rep"]
    label, kw = mod.EIV_CASES[0]
    r = eiv_coverage(n_eiv, seed=shipped["eiv"][0]["seed"], **kw)
    for m in ("ols", "deming", "simex"):
        assert r[m]["coverage"] == pytest.approx(shipped["eiv"][0][m]["coverage"], abs=1.5 / n_eiv)
        assert r[m]["mean_slope"] == pytest.approx(shipped["eiv"][0][m]["mean_slope"], abs=1e-9)
    k = [lab for lab, _ in mod.SPATIAL_CASES].index("force-balance, 64 particles")
    s = shipped["spatial"][k]
    r = spatial_coverage(s["n_rep"], seed=s["seed"], **mod.SPATIAL_CASES[k][1])
    for name, v in s["coverage"].items():
        assert r["coverage"][name] == pytest.approx(v, abs=1.5 / s["n_rep"])

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from forcenet.errors import DegenerateDataError, InputError
from forcenet.io.synthetic import make_packing, make_scaled_trajectory
from forcenet.network import comparison as compare
from forcenet.network.models import ValueSeries, force_urn


def test_gini_and_cv_known_values():
    assert compare.gini([2.0, 2.0, 2.0]) == 0.0
    assert_allclose(compare.gini([0, 0, 0, 1]), 0.75, rtol=1e-12, atol=0)
    rng = np.random.default_rng(1)
    x = rng.exponential(size=200_000)
    assert_allclose(compare.gini(x), 0.5, rtol=0, atol=0.01)  # Gini of Exp is 1/2
    assert_allclose(compare.coefficient_of_variation(x), 1.0, rtol=0, atol=0.01)
    with pytest.raises(InputError):
        compare.gini([-1.0, 2.0])
    with pytest.raises(InputError):
        compare.coefficient_of_variation([0.0, 0.0])


def test_tail_type_classifies():
    rng = np.random.default_rng(2)
    assert compare.tail_type(rng.exponential(size=3000)).kind == "exponential"
    assert compare.tail_type(rng.pareto(1.2, size=3000) + 1).kind == "power-law"
    t = compare.tail_type(rng.exponential(size=3000))
    assert_allclose(t.rate, 1.0, rtol=0.15, atol=0)  # memoryless tail of Exp(1)
    with pytest.raises(DegenerateDataError):
        compare.tail_type([1.0, 2.0])


def test_heterogeneity_constant_under_proportional_growth():
    s = force_urn([1.0, 2.0, 5.0, 0.5], [3.0, 3.0, 3.0])
    h = compare.heterogeneity(s)
    assert_allclose(h.gini, h.gini[0], rtol=0, atol=1e-12)
    assert_allclose(h.cv, h.cv[0], rtol=0, atol=1e-12)
    assert_allclose(h.relative_load[-1], s.load[-1] / s.load[0], rtol=1e-12, atol=0)
    with pytest.raises(InputError):
        compare.heterogeneity(ValueSeries(-np.ones((2, 3)), [1.0, 2.0]))


def test_growth_slope_of_exact_scaling_is_one():
    traj = make_scaled_trajectory([100.0, 120.0, 150.0, 200.0], n=150, seed=3)
    s = ValueSeries.from_trajectory(traj)
    fit = compare.growth_slope(s)
    assert_allclose(fit.slope, 1.0, rtol=1e-9, atol=0)


@pytest.fixture(scope="module")
def loading_with_births():
    cs = np.linspace(0.0, 0.06, 6)[1:]
    return [make_packing(300, seed=5, compression=c, pressure=1000.0 * (1 + 10 * c)) for c in cs]


def test_compare_table_on_a_trajectory(loading_with_births):
    tab = compare.compare_with_models(loading_with_births, rng=1)
    systems = [r["system"] for r in tab.rows]
    assert systems[0] == "contact network"
    assert len(tab.rows) == 1 + len(compare.MODELS)
    traj = tab.row("contact network")
    assert traj["n_nodes"] == 300
    assert traj["alpha_k"] is not None and traj["alpha_k"] < 0  # crowding
    ba = next(r for r in tab.rows if r["system"].startswith("Barabasi"))
    # matched size: same number of nodes, m = round(z / 2)
    z = 2 * len(loading_with_births[-1].contacts) / 300
    assert ba["n_nodes"] == 300 and f"m={int(round(z / 2))}" in ba["system"]
    lo, hi = ba["alpha_k_ci"]
    assert lo < 1.0 < hi
    urn = tab.row("force urn (exact Eq. 2)")
    assert_allclose(urn["growth_slope"], 1.0, rtol=1e-9, atol=0)
    assert_allclose(urn["gini_last"], urn["gini_first"], rtol=1e-9, atol=0)
    assert_allclose(urn["gini_first"], traj["gini_first"], rtol=1e-12, atol=0)  # same f0
    md = tab.to_markdown()
    assert md.count("\n") == len(tab.rows) + 1
    assert "| system |" in md
    json.dumps(tab.to_dict())
    assert set(tab.curves) >= {"contact network", "force urn (exact Eq. 2)"}
    assert "contact network" in tab.kernels and "contact network" in tab.degree_distributions


def test_compare_subset_and_missing_births():
    traj = make_scaled_trajectory([100.0, 150.0, 200.0], n=150, noise=0.02, seed=4)
    tab = compare.compare_with_models(traj, models=("force-urn", "yule"), rng=2)
    assert [r["system"] for r in tab.rows][0] == "contact network"
    assert len(tab.rows) == 3
    row = tab.row("contact network")
    assert row["alpha_k"] is None and "no attachment events" in row["note"]
    assert abs(row["growth_slope"] - 1.0) < 0.05


def test_compare_bad_input(loading_with_births):
    with pytest.raises(InputError, match="unknown model"):
        compare.compare_with_models(loading_with_births, models=("erdos-renyi",))
    with pytest.raises(DegenerateDataError, match="two frames"):
        compare.compare_with_models(loading_with_births[:1])

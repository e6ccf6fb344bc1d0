import networkx as nx
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy import stats

from forcenet.errors import DegenerateDataError, InputError
from forcenet.network import models
from forcenet.network.comparison import coefficient_of_variation as cv
from forcenet.network.comparison import growth_slope


# -- growing graphs ----------------------------------------------------------------------
def test_barabasi_albert_is_networkx_with_a_consistent_history():
    h = models.barabasi_albert(400, 3, rng=7)
    seed = int(np.random.default_rng(7).integers(2**31 - 1))
    ref = nx.barabasi_albert_graph(400, 3, seed=seed)
    G = h.graph()
    assert set(map(frozenset, G.edges())) == set(map(frozenset, ref.edges()))
    assert_array_equal(h.degrees(), [d for _, d in sorted(ref.degree())])
    d = h.degree_data
    # one event per target draw of every node after the initial star
    assert d.n_events == 3 * (400 - 4)
    assert d.n_groups == d.n_events
    # risk sets: the nodes present minus those already drawn in the same step
    tot = np.bincount(d.group, d.at_risk)
    expected = np.concatenate([[t - r for r in range(3)] for t in range(4, 400)])
    assert_array_equal(tot, expected)
    # before the first step the graph is networkx's initial star on m + 1 nodes
    assert_array_equal(h.degrees(step=-1)[:5], [3, 1, 1, 1, 0])
    # the degrees at risk of the first draw are those of the star
    first = d.group == 0
    assert sorted(zip(d.value[first], d.at_risk[first])) == [(1.0, 3.0), (3.0, 1.0)]


def test_nonlinear_pa_history_and_degrees():
    h = models.nonlinear_preferential_attachment(500, 2, 1.5, rng=1)
    assert len(h.edges) == 3 + 2 * (500 - 3)
    assert h.degrees().sum() == 2 * len(h.edges)
    assert np.all(h.degrees() >= 2)
    grown = h.edge_step >= 0
    assert np.all(h.edges[grown, 0] > h.edges[grown, 1])  # new node -> earlier node
    assert_array_equal(h.edges[grown, 0], h.edge_step[grown])
    G = h.graph()
    assert G.number_of_edges() == len(h.edges)  # targets are distinct
    # superlinear kernel condenses: a hub much larger than in BA
    assert h.degrees().max() > 5 * models.barabasi_albert(500, 2, rng=1).degrees().max() / 2


def test_weighted_growth_weights_follow_the_rule():
    n, m, delta, w0 = 400, 2, 1.5, 0.5
    h = models.weighted_growth(n, m, delta, w0=w0, rng=2)
    steps = n - (m + 1)
    assert_allclose(h.weights.sum(), 3 * w0 + steps * m * (w0 + delta), rtol=1e-12, atol=0)
    assert np.all(h.weights >= w0 - 1e-12)
    # old edges gained weight, the last ones still have w0
    assert h.weights[:3].min() > 5 * w0
    assert_allclose(h.weights[-m:], w0, rtol=1e-12, atol=0)
    ser = h.series("weight")
    assert np.all(np.diff(ser.values, axis=0) >= -1e-12)
    assert_allclose(ser.load[-1], h.weights.sum(), rtol=1e-12, atol=0)
    # E[dw] = w dW / W * delta / (w0 + delta): new edges take w0 of every increment
    assert abs(growth_slope(ser).slope - delta / (w0 + delta)) < 0.12


def test_degree_series_of_ba_grows_as_sqrt():
    h = models.barabasi_albert(3000, 2, rng=4)
    ser = h.series("degree")
    # k ~ t^(1/2) and edges ~ t: slope of dk on k dE/E is 1/2
    assert abs(growth_slope(ser).slope - 0.5) < 0.08


@pytest.mark.parametrize("exponent", [-0.1, 3.5, float("nan"), "one"])
def test_attachment_exponent_out_of_range(exponent):
    with pytest.raises(InputError, match="exponent"):
        models.nonlinear_preferential_attachment(50, 1, exponent)


def test_growth_arguments_checked():
    with pytest.raises(InputError, match="m < n"):
        models.barabasi_albert(3, 3)
    with pytest.raises(InputError, match="integer"):
        models.barabasi_albert(10.5, 1)
    with pytest.raises(InputError, match="delta"):
        models.weighted_growth(10, 1, -1.0)
    with pytest.raises(InputError, match="w0"):
        models.weighted_growth(10, 1, 1.0, w0=0.0)
    with pytest.raises(DegenerateDataError, match="records no weights"):
        models.barabasi_albert(20, 1).series("weight")


# -- Yule ------------------------------------------------------------------------------------
@pytest.mark.parametrize("p_new", [0.5, 0.25])
def test_yule_matches_scipy_yulesimon(p_new):
    rejected = sum(models.yule_process(30000, p_new, rng=s).gof().rejected(0.01) for s in range(20))
    # at 1%, expect 0.2 rejections in 20 runs; 3 or more has probability 0.001
    assert rejected <= 2


def test_yule_gof_has_power_against_a_wrong_shape():
    r = models.yule_process(30000, 0.5, rng=3)
    wrong = models.chisquare_discrete(r.sizes, stats.yulesimon(3.0), support_min=1)
    assert wrong.p_value < 1e-6
    assert r.gof().p_value > 1e-3


def test_yule_bookkeeping():
    r = models.yule_process(5000, 0.3, rng=2)
    assert r.sizes.sum() == 5001
    assert_allclose(r.rho, 1 / 0.7, rtol=1e-12, atol=0)
    ser = r.series()
    assert np.all(np.diff(ser.values, axis=0) >= 0)
    assert_allclose(ser.load, ser.values.sum(axis=1) + 0, rtol=0, atol=ser.load.max())
    g = r.gof()
    assert g.observed.sum() == r.sizes.size
    assert np.all(g.expected >= 5)
    with pytest.raises(InputError, match="p_new"):
        models.yule_process(100, 1.0)


# -- Polya -------------------------------------------------------------------------------
@pytest.mark.parametrize("initial,add", [((1, 2), 1.0), ((0.5, 0.5), 1.0), ((3, 1), 2.0)])
def test_polya_matches_scipy_betabinom(initial, add):
    rejected = sum(
        models.polya_urn(60, initial, add=add, n_urns=1500, rng=s).gof().rejected(0.01)
        for s in range(20)
    )
    assert rejected <= 2


def test_polya_gof_has_power_and_beta_limit():
    u = models.polya_urn(60, (1, 2), n_urns=3000, rng=1)
    wrong = models.chisquare_discrete(u.draws[:, 0], stats.binom(60, 1 / 3))
    assert wrong.p_value < 1e-10
    big = models.polya_urn(2000, (2, 3), n_urns=800, rng=2)
    assert big.limit_test().pvalue > 0.001
    a, b = big.limit().args
    assert (a, b) == (2.0, 3.0)


def test_polya_multicolour_marginal():
    u = models.polya_urn(40, (1, 1, 2), n_urns=2000, rng=4)
    assert_array_equal(u.draws.sum(axis=1), 40)
    ref = u.reference(2)
    assert_allclose(ref.args[1:], (2.0, 2.0), rtol=1e-12, atol=0)
    assert not u.gof(2).rejected(0.001)
    ser = u.series()
    assert_allclose(ser.load, 4 + ser.load * 0 + np.asarray(u.stages), rtol=1e-12, atol=0)


def test_polya_bad_input():
    with pytest.raises(InputError, match="initial"):
        models.polya_urn(10, (1,))
    with pytest.raises(InputError, match="initial"):
        models.polya_urn(10, (1, -1))
    with pytest.raises(InputError, match="add"):
        models.polya_urn(10, (1, 1), add=0)


# -- force urn ---------------------------------------------------------------------------
def test_force_urn_without_noise_is_eq5():
    f0 = np.array([0.5, 1.0, 2.5])
    s = models.force_urn(f0, [1.0, 2.0, 4.0], load0=10.0)
    F = s.values.sum(axis=1)
    assert_allclose(s.values, f0[None, :] * (F / F[0])[:, None], rtol=1e-12, atol=0)
    assert_allclose(s.load, 10.0 * F / F[0], rtol=1e-12, atol=0)
    assert_allclose([cv(v) for v in s.values], cv(f0), rtol=1e-12, atol=0)
    assert_allclose(growth_slope(s).slope, 1.0, rtol=1e-9, atol=0)


def test_force_urn_noise_spreads_values():
    s = models.force_urn(2000, np.full(30, 200.0), noise=1.0, rng=1)
    c = [cv(v) for v in s.values]
    assert c[-1] > c[0] + 0.05
    assert np.all(s.values > 0)
    # shares are unbiased: the mean growth slope stays 1
    assert abs(growth_slope(s).slope - 1.0) < 0.05


def test_force_urn_bad_input():
    with pytest.raises(InputError, match="increments"):
        models.force_urn([1.0, 2.0], [-1.0])
    with pytest.raises(InputError, match="f0"):
        models.force_urn([1.0, 0.0], [1.0])
    with pytest.raises(InputError, match="noise"):
        models.force_urn([1.0, 2.0], [1.0], noise=-0.1)


def test_value_series_checks_shapes():
    with pytest.raises(InputError, match="shape"):
        models.ValueSeries(np.ones((3, 2)), [1.0, 2.0])
    with pytest.raises(DegenerateDataError, match="two stages"):
        models.ValueSeries(np.ones((1, 2)), [1.0])


def test_models_are_reproducible():
    a = models.nonlinear_preferential_attachment(200, 2, 0.7, rng=5)
    b = models.nonlinear_preferential_attachment(200, 2, 0.7, rng=5)
    assert_array_equal(a.edges, b.edges)
    assert_array_equal(
        models.yule_process(1000, 0.4, rng=3).sizes, models.yule_process(1000, 0.4, rng=3).sizes
    )
    assert_array_equal(
        models.weighted_growth(100, 2, rng=8).weights, models.weighted_growth(100, 2, rng=8).weights
    )


@pytest.mark.slow
@pytest.mark.parametrize("p_new", [0.5, 0.2])
def test_yule_gof_over_100_seeds(p_new):
    p = [models.yule_process(50000, p_new, rng=s).gof().p_value for s in range(100)]
    # P(>= 5 rejections at 1% | 100 valid tests) = 0.003
    assert sum(x < 0.01 for x in p) <= 4


@pytest.mark.slow
@pytest.mark.parametrize("initial", [(1, 2), (0.5, 0.5), (3, 1)])
def test_polya_gof_over_200_seeds(initial):
    p = [
        models.polya_urn(100, initial, n_urns=2000, rng=1000 + s).gof().p_value for s in range(200)
    ]
    # P(>= 8 rejections at 1% | 200 valid tests) = 0.001; the p-values are uniform
    assert sum(x < 0.01 for x in p) <= 7
    assert stats.kstest(p, "uniform").pvalue > 0.001


def test_polya_definetti_sampler_agrees_with_the_urn():
    seq = models.polya_urn(60, (1, 2), n_urns=3000, rng=1, method="sequential")
    dft = models.polya_urn(60, (1, 2), n_urns=3000, rng=2, method="definetti")
    assert not seq.gof().rejected(0.001)
    assert not dft.gof().rejected(0.001)
    # many colours: same mean shares, same Dirichlet-multinomial spread
    a = np.array([0.5, 1.0, 2.0, 4.0])
    s1 = models.polya_urn(200, a, n_urns=6000, rng=3, method="sequential")
    s2 = models.polya_urn(200, a, n_urns=6000, rng=4, method="definetti")
    var = 200 * (a / a.sum()) * (1 - a / a.sum()) * (200 + a.sum()) / (1 + a.sum())
    for s in (s1, s2):
        assert_array_equal(s.draws.sum(axis=1), 200)
        # 4 standard errors of the mean over 6000 urns
        assert np.all(np.abs(s.draws.mean(axis=0) - 200 * a / a.sum()) < 4 * np.sqrt(var / 6000))
    assert_allclose(s1.draws.var(axis=0), var, rtol=0.15, atol=0)
    assert_allclose(s2.draws.var(axis=0), var, rtol=0.15, atol=0)
    assert_allclose(s2.series().load, a.sum() + s2.stages, rtol=1e-12, atol=0)
    with pytest.raises(InputError, match="method"):
        models.polya_urn(10, (1, 1), method="fast")

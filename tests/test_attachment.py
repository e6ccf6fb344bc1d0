import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from forcenet.errors import DegenerateDataError, InputError
from forcenet.io.synthetic import make_packing, make_scaled_trajectory
from forcenet.network import attachment as at
from forcenet.network import models
from forcenet.network.attachment import AttachmentData
from forcenet.network.dynamics import DynamicNetwork


# -- acceptance: the ML exponent recovers the truth on the models ------------------------
@pytest.fixture(scope="module")
def ba():
    return models.barabasi_albert(5000, 2, rng=20261213)


def test_kernel_exponent_of_barabasi_albert_is_one(ba):
    fit = at.fit_kernel(ba)
    assert fit.covers(1.0), fit.summary()
    assert fit.ci[1] - fit.ci[0] < 0.1  # n = 5000 pins alpha to about +/- 0.02
    wald = at.fit_kernel(ba, ci="wald")
    assert wald.covers(1.0)
    assert_allclose(wald.exponent, fit.exponent, rtol=1e-12, atol=0)
    assert fit.p_uniform < 1e-10
    json.dumps(fit.to_dict())


@pytest.mark.parametrize("alpha", [0.5, 1.5])
def test_kernel_exponent_of_nonlinear_pa(alpha):
    h = models.nonlinear_preferential_attachment(5000, 2, alpha, rng=int(alpha * 10))
    fit = at.fit_kernel(h)
    assert fit.covers(alpha), fit.summary()
    assert fit.ci[1] - fit.ci[0] < 0.1


def test_uniform_attachment_is_not_preferential():
    fit = at.fit_kernel(models.nonlinear_preferential_attachment(3000, 2, 0.0, rng=5))
    assert fit.covers(0.0)
    assert fit.p_uniform > 0.01


def test_strength_driven_kernel_of_weighted_growth():
    h = models.weighted_growth(2000, 2, 1.0, rng=3)
    fit = at.fit_kernel(h, "strength")
    assert fit.covers(1.0), fit.summary()
    # degree is only a proxy of strength there: the degree kernel is not linear
    assert at.fit_kernel(h, "degree").exponent > 1.05


def _coverage(n_runs, n_nodes, alpha, alpha_sig=0.05):
    hits = 0
    for seed in range(n_runs):
        fit = at.fit_kernel(
            models.nonlinear_preferential_attachment(n_nodes, 1, alpha, rng=1000 + seed),
            alpha=alpha_sig,
        )
        hits += fit.covers(alpha)
    return hits / n_runs


def test_profile_interval_is_calibrated_short():
    cov = _coverage(40, 300, 1.0)
    # 95% nominal; 40 runs: 3 binomial sd below is 0.85
    assert cov >= 0.85


@pytest.mark.slow
def test_profile_interval_is_calibrated():
    cov = _coverage(300, 500, 0.8)
    # binomial sd at 300 runs is 0.0126
    assert 0.91 <= cov <= 0.99


# -- exact small cases --------------------------------------------------------------
def test_mle_matches_the_closed_form_two_node_case():
    # one degree-1 node and one degree-2 node; 5 events, 4 on the degree-2 node:
    # P(deg 2) = 2^a / (1 + 2^a) = 4/5 -> a = log2(4) = 2
    d = AttachmentData.from_groups([([1, 2], [1, 4])])
    fit = at.fit_kernel(d, ci="wald")
    assert_allclose(fit.exponent, 2.0, rtol=0, atol=1e-8)
    p = 0.8
    assert_allclose(fit.se, 1 / (np.log(2) * np.sqrt(5 * p * (1 - p))), rtol=1e-6, atol=0)
    # profile bounds sit where the likelihood ratio reaches the chi2 quantile
    prof = at.fit_kernel(d)

    def loglik(a):
        q = 2**a / (1 + 2**a)
        return np.log(1 - q) + 4 * np.log(q)

    crit = stats.chi2.ppf(0.95, 1)
    for b in prof.ci:
        assert_allclose(2 * (loglik(2.0) - loglik(b)), crit, rtol=1e-6, atol=0)


def test_zero_degree_nodes_get_their_own_weight():
    # value-0 nodes that are chosen get a free A(0); never chosen ones drop out
    chosen_zero = AttachmentData.from_groups(
        [([0, 0, 1, 2], [1, 0, 1, 2]), ([0, 1, 1, 3], [1, 0, 1, 1])]
    )
    f = at.fit_kernel(chosen_zero)
    assert f.log_a0 is not None and f.n_zero_dropped == 0
    never = AttachmentData.from_groups([([0, 0, 1, 2], [0, 0, 1, 2]), ([0, 1, 1, 3], [0, 0, 1, 1])])
    g = at.fit_kernel(never)
    assert g.log_a0 is None and g.n_zero_dropped == 3


def test_from_groups_aggregates_by_value():
    d = AttachmentData.from_groups([([3, 1, 3, 2], [1, 0, 2, 0]), ([1, 1], [0, 0])])
    assert d.n_groups == 2  # the second group has no events and adds no rows
    assert d.value.tolist() == [1.0, 2.0, 3.0]
    assert d.at_risk.tolist() == [1.0, 1.0, 2.0]
    assert d.chosen.tolist() == [0.0, 0.0, 3.0]
    assert d.n_events == 3


# -- trajectories ------------------------------------------------------------------------
def test_trajectory_events_are_contact_births():
    cs = np.linspace(0.0, 0.06, 6)[1:]
    traj = [make_packing(300, seed=5, compression=c, pressure=1000.0 * (1 + 10 * c)) for c in cs]
    net = DynamicNetwork(traj)
    d = at.attachment_data(net)
    births = sum(e.born.size for e in net.events)
    assert d.n_events == 2 * births
    assert d.n_groups == len(traj) - 1
    tot = np.bincount(d.group, d.at_risk)
    assert_allclose(tot, 300, rtol=0, atol=0)
    # degrees at risk are the degrees of the earlier frame
    k0 = traj[0].contacts.degree(300)
    rows = d.group == 0
    assert_allclose(d.at_risk[rows], np.bincount(k0)[d.value[rows].astype(int)], rtol=0, atol=0)
    fit = at.fit_kernel(traj)
    # the lattice saturates at 6 neighbours: crowded particles gain fewer contacts
    assert fit.exponent < 0
    s_fit = at.fit_kernel(net, "strength")
    assert np.isfinite(s_fit.exponent)
    assert "A(s)" in s_fit.summary()


def test_nonparametric_kernels_on_barabasi_albert(ba):
    j = at.jnb_kernel(ba)
    n = at.newman_kernel(ba)
    assert abs(j.exponent - 1) < 0.2
    assert abs(n.exponent - 1) < 0.1
    assert_allclose(np.nansum(n.A * n.events) / n.events.sum(), 1.0, rtol=1e-12, atol=0)
    assert np.all(np.diff(j.cumulative) >= 0)
    json.dumps(j.to_dict())
    json.dumps(n.to_dict())


def test_nonparametric_strength_kernel_of_weighted_growth():
    h = models.weighted_growth(1500, 2, 1.0, rng=9)
    assert abs(at.newman_kernel(h, "strength").exponent - 1) < 0.25
    assert abs(at.jnb_kernel(h, "strength").exponent - 1) < 0.3


# -- errors --------------------------------------------------------------------------------
def test_bad_input_gives_clear_errors(ba):
    s = make_packing(50, seed=1)
    with pytest.raises(DegenerateDataError, match="single Snapshot"):
        at.fit_kernel(s)
    with pytest.raises(DegenerateDataError, match="two frames"):
        at.fit_kernel([s])
    with pytest.raises(DegenerateDataError, match="no attachment events"):
        at.fit_kernel(make_scaled_trajectory([1.0, 2.0], n=50, seed=2))
    with pytest.raises(DegenerateDataError, match="records no strengths"):
        at.fit_kernel(ba, "strength")
    with pytest.raises(InputError, match="alpha"):
        at.fit_kernel(ba, alpha=1.5)
    with pytest.raises(InputError, match="by must be"):
        at.fit_kernel(ba, "betweenness")
    with pytest.raises(InputError, match="ci must be"):
        at.fit_kernel(ba, ci="bootstrap")
    with pytest.raises(InputError, match=">= 0"):
        AttachmentData.from_groups([([-1.0, 2.0], [1, 0])])
    with pytest.raises(DegenerateDataError, match="not identified"):
        at.fit_kernel(AttachmentData.from_groups([([2, 2, 2], [1, 0, 1])]))


@pytest.mark.slow
@pytest.mark.parametrize(
    "make,truth,by",
    [
        (lambda s: models.barabasi_albert(5000, 2, rng=s), 1.0, "degree"),
        (lambda s: models.nonlinear_preferential_attachment(5000, 2, 0.5, rng=s), 0.5, "degree"),
        (lambda s: models.nonlinear_preferential_attachment(5000, 2, 1.5, rng=s), 1.5, "degree"),
        (lambda s: models.weighted_growth(2000, 2, 1.0, rng=s), 1.0, "strength"),
    ],
    ids=["BA", "NLPA-0.5", "NLPA-1.5", "BBV-strength"],
)
def test_acceptance_coverage_over_seeds(make, truth, by):
    """The README's table: 20 seeded runs each (seeds 100..119)."""
    fits = [at.fit_kernel(make(100 + s), by) for s in range(20)]
    covered = sum(f.covers(truth) for f in fits)
    # P(covered <= 16 | 95% coverage, 20 runs) = 0.016
    assert covered >= 17, [f.ci for f in fits]
    assert abs(np.mean([f.exponent for f in fits]) - truth) < 0.01


def test_cli_analyze_attachment(tmp_path, capsys):
    from forcenet.cli import main
    from forcenet.io.gsd import write_trajectory

    cs = np.linspace(0.0, 0.06, 5)[1:]
    frames = [
        make_packing(200, seed=5, compression=c, pressure=1000.0 * (1 + 10 * c)).with_(step=k)
        for k, c in enumerate(cs)
    ]
    path = write_trajectory(tmp_path / "run.gsd", frames)
    out = tmp_path / "a.json"
    png = tmp_path / "a.png"
    assert main(["analyze", "attachment", str(path), "--json", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "A(k) ~ k^a: a = " in text and "A(s) ~ s^a: a = " in text
    res = json.loads(out.read_text())
    direct = at.fit_kernel(frames)
    assert_allclose(res["degree"]["ml"]["exponent"], direct.exponent, rtol=1e-9, atol=0)
    assert res["degree"]["ml"]["n_events"] == direct.n_events
    assert png.read_bytes()[:4] == b"\x89PNG"
    # one frame selected: a one-line error and exit status 2
    assert main(["analyze", "attachment", str(path), "--start", "3"]) == 2
    assert "two frames" in capsys.readouterr().err


def test_row_order_does_not_matter():
    d = AttachmentData.from_groups([([1, 2, 3], [0, 1, 2]), ([1, 1, 4], [1, 0, 1])])
    perm = np.argsort(np.random.default_rng(0).random(d.value.size))
    shuffled = AttachmentData(
        group=d.group[perm],
        value=d.value[perm],
        at_risk=d.at_risk[perm],
        chosen=d.chosen[perm],
        by="degree",
        n_groups=d.n_groups,
    )
    assert_allclose(at.fit_kernel(shuffled).exponent, at.fit_kernel(d).exponent, rtol=1e-10, atol=0)


def test_empty_attachment_data_summary_says_so():
    """An AttachmentData with no candidate rows (no events) summarises instead of raising."""
    import numpy as np

    from forcenet.network.attachment import AttachmentData

    e = np.empty(0)
    d = AttachmentData(np.empty(0, np.int64), e, e, e, by="degree", n_groups=0)
    assert d.summary() == "attachment data (degree): 0 events in 0 groups, no candidate rows"

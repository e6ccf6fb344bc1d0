"""DerSimonian-Laird pooling against a hand computation, its coverage, and pool_tests
pooling the members' full-precision numbers rather than their 4-digit display values."""

import json
import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from forcenet.pooling import pool, pool_tests, se_from_ci
from forcenet.report.model import HypothesisTest


def _dl_reference(y, se, alpha=0.05):
    """DerSimonian-Laird by hand: tau^2 truncated at 0, HKSJ and normal RE intervals."""
    y, v = np.asarray(y, float), np.asarray(se, float) ** 2
    k = y.size
    w = 1 / v
    mu_fe = np.sum(w * y) / np.sum(w)
    q = np.sum(w * (y - mu_fe) ** 2)
    tau2 = max(0.0, (q - (k - 1)) / (np.sum(w) - np.sum(w**2) / np.sum(w)))
    wr = 1 / (v + tau2)
    mu = np.sum(wr * y) / np.sum(wr)
    se_hksj = math.sqrt(np.sum(wr * (y - mu) ** 2) / ((k - 1) * np.sum(wr)))
    se_norm = math.sqrt(1 / np.sum(wr))
    t, z = stats.t.ppf(1 - alpha / 2, k - 1), stats.norm.ppf(1 - alpha / 2)
    return {
        "estimate": mu,
        "tau2": tau2,
        "q": q,
        "weights": wr / np.sum(wr),
        "hksj": (mu - t * se_hksj, mu + t * se_hksj),
        "modified-hksj": (mu - t * max(se_hksj, se_norm), mu + t * max(se_hksj, se_norm)),
        "normal": (mu - z * se_norm, mu + z * se_norm),
        "se": {"hksj": se_hksj, "modified-hksj": max(se_hksj, se_norm), "normal": se_norm},
    }


def _check_against_reference(y, se):
    ref = _dl_reference(y, se)
    for kind in ("hksj", "modified-hksj", "normal"):
        r = pool(y, se, method_re="chi2", ci=kind)
        assert_allclose(r.estimate, ref["estimate"], rtol=0, atol=1e-12)
        assert_allclose(r.ci, ref[kind], rtol=0, atol=1e-12)
        assert_allclose(r.se, ref["se"][kind], rtol=0, atol=1e-12)
        assert_allclose(r.tau2, ref["tau2"], rtol=0, atol=1e-12)
        assert_allclose([m["weight"] for m in r.members], ref["weights"], rtol=0, atol=1e-12)
        assert_allclose(r.q, ref["q"], rtol=1e-12)
    return ref


def test_dl_negative_raw_tau2_is_truncated():
    # statsmodels' raw DL tau^2 here is -1.46e-4: a negative weight and a NaN interval
    y, se = [1.0, 1.001, 0.999, 1.05], [0.01, 0.01, 0.01, 0.2]
    r = pool(y, se, method_re="chi2", prediction=1.0)
    assert np.all(np.isfinite(r.ci)) and r.ci[0] < r.estimate < r.ci[1]
    assert all(m["weight"] >= 0 for m in r.members)
    assert r.tau2 == 0.0 and r.i2 == 0.0
    assert r.verdict.startswith("consistent with 1")
    # with tau^2 = 0 the random-effects estimate is the fixed-effect one
    assert_allclose(r.estimate, r.fixed_estimate, rtol=0, atol=1e-15)
    _check_against_reference(y, se)


def test_dl_equals_hand_computation_and_statsmodels_when_q_exceeds_df():
    from statsmodels.stats.meta_analysis import combine_effects

    rng = np.random.default_rng(11)
    n_checked = 0
    for _ in range(200):
        k = int(rng.integers(3, 12))
        se = rng.uniform(0.005, 0.05, k)
        y = 1.0 + rng.normal(0, 0.03, k) + rng.normal(0, se)
        ref = _check_against_reference(y, se)
        if ref["q"] <= k - 1:
            continue
        n_checked += 1
        # here statsmodels' untruncated tau^2 is positive and its numbers are valid
        res = combine_effects(y, se * se, method_re="chi2")
        r = pool(y, se, method_re="chi2")
        assert_allclose(r.tau2, res.tau2, rtol=1e-9)
        assert_allclose(r.estimate, res.mean_effect_re, rtol=0, atol=1e-12)
        assert_allclose(r.se, res.sd_eff_w_re_hksj, rtol=1e-9)
    assert n_checked > 100


def test_dl_equals_hand_computation_when_q_below_df():
    rng = np.random.default_rng(12)
    n_checked = 0
    for _ in range(200):
        k = int(rng.integers(3, 12))
        se = rng.uniform(0.005, 0.05, k)
        y = 1.0 + rng.normal(0, se)
        ref = _check_against_reference(y, se)
        if ref["q"] < k - 1:
            n_checked += 1
            r = pool(y, se, method_re="chi2")
            assert r.tau2 == 0.0
            assert_allclose(r.estimate, r.fixed_estimate, rtol=0, atol=1e-12)
    assert n_checked > 50


def test_paule_mandel_default_is_statsmodels_unchanged():
    from statsmodels.stats.meta_analysis import combine_effects

    rng = np.random.default_rng(13)
    for _ in range(50):
        k = int(rng.integers(2, 10))
        se = rng.uniform(0.005, 0.05, k)
        y = 1.0 + rng.normal(0, rng.choice([0.0, 0.02]), k) + rng.normal(0, se)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = combine_effects(y, se * se, method_re="iterated")
            r = pool(y, se)
        t = stats.t.ppf(0.975, k - 1)
        assert r.estimate == float(res.mean_effect_re)
        assert r.se == float(res.sd_eff_w_re_hksj)
        assert r.ci == (r.estimate - t * r.se, r.estimate + t * r.se)
        assert r.tau2 == float(max(res.tau2, 0.0))
        assert [m["weight"] for m in r.members] == list(np.asarray(res.weights_rel_re, float))


def test_dl_coverage_near_nominal():
    # k = 4, tau = 0, heterogeneous member SEs: the untruncated DL tau^2 covered 0.68;
    # truncated, 0.95. 1000 trials: binomial sd 0.007, accept [0.925, 0.975].
    rng = np.random.default_rng(2024)
    n, hit = 1000, 0
    for _ in range(n):
        se = rng.uniform(0.005, 0.05, 4)
        y = 1.0 + rng.normal(0.0, se)
        r = pool(y, se, method_re="chi2")
        assert np.all(np.isfinite(r.ci))
        hit += r.ci[0] <= 1.0 <= r.ci[1]
    assert 0.925 <= hit / n <= 0.975, hit / n


def _coverage_k4(tau, ci, n=1000, seed=11):
    """Coverage of pool(ci=...) at k = 4 members, member SEs U(0.005, 0.02), true
    between-member sd ``tau``; also how often the interval is narrower than the
    fixed-effect one."""
    rng = np.random.default_rng(seed)
    hit = narrower = 0
    for _ in range(n):
        se = rng.uniform(0.005, 0.02, 4)
        y = 1.0 + rng.normal(0.0, tau, 4) + rng.normal(0.0, se)
        r = pool(y, se, ci=ci)
        hit += r.ci[0] <= 1.0 <= r.ci[1]
        narrower += (r.ci[1] - r.ci[0]) < (r.fixed_ci[1] - r.fixed_ci[0]) - 1e-15
    return hit / n, narrower / n


@pytest.mark.parametrize("tau", [0.0, 0.01, 0.03])
def test_modified_hksj_coverage_at_four_seeds(tau):
    """The interval the studies and the pooled claims use: at k = 4 with and without
    heterogeneity it covers at least nominally (1000 trials, binomial sd 0.007) and is
    never narrower than the fixed-effect interval; plain HKSJ is, in a share of trials
    (as for Eq. 6 y at jam ratio 1 in the jam-ratio study: +/- 0.013 vs +/- 0.020)."""
    cov_m, narrow_m = _coverage_k4(tau, "modified-hksj")
    cov_h, narrow_h = _coverage_k4(tau, "hksj")
    assert cov_m >= 0.935, cov_m
    assert cov_m >= cov_h - 1e-12
    assert narrow_m == 0.0
    if tau == 0.0:
        assert narrow_h > 0.1, narrow_h  # HKSJ's known weakness without heterogeneity


def test_mean_interval_of_fractions_covers_and_stays_in_range():
    """Shares near 1 (true 0.98, 4 members, logit-normal scatter): the logit-scale t
    interval covers the true median share ~95% and never leaves (0, 1)."""
    from forcenet.pooling import mean_interval

    rng = np.random.default_rng(5)
    z0 = np.log(0.98 / 0.02)
    hit, n = 0, 1000
    for _ in range(n):
        y = 1 / (1 + np.exp(-(z0 + rng.normal(0, 0.5, 4))))
        _, (lo, hi), how = mean_interval(y, fraction=True)
        assert 0 < lo < hi < 1 and "logit" in how
        hit += lo <= 0.98 <= hi
    assert 0.93 <= hit / n <= 0.97, hit / n


# ---------------------------------------------------------------------------------------
# pool_tests: full precision
# ---------------------------------------------------------------------------------------
def _r4(v):
    return float(f"{v:.4g}")


def _test(run, est, half, se=None):
    """A test as the report builds it: rounded display fields, unrounded ``exact``."""
    ci = (est - half, est + half)
    return HypothesisTest(
        name="hydrostatic_growth",
        title="",
        hypothesis="",
        equation="",
        method="",
        run=run,
        estimate=_r4(est),
        ci=(_r4(ci[0]), _r4(ci[1])),
        prediction=1.0,
        exact={"estimate": est, "ci": ci, "se": se},
    )


NARROW = [("a", 1.000121), ("b", 1.000301), ("c", 0.999951)]  # half-width 5e-5


def test_pool_tests_keeps_members_narrower_than_the_rounding():
    tests = [_test(run, est, 5e-5) for run, est in NARROW]
    assert all(t.to_dict()["ci"][1] - t.to_dict()["ci"][0] < 1e-4 for t in tests)
    want = pool([e for _, e in NARROW], [se_from_ci((0, 1e-4))] * 3, prediction=1.0)
    for given in (tests, [json.loads(json.dumps(t.to_dict())) for t in tests]):
        (r,) = pool_tests(given)
        assert r.k == 3 and [m["name"] for m in r.members] == ["a", "b", "c"]
        assert_allclose(r.ci, want.ci, rtol=0, atol=1e-12)
        assert_allclose(r.estimate, want.estimate, rtol=0, atol=1e-12)
    # a report.json without the exact entry (older forcenet) pools the rounded
    # numbers as before: these members' rounded CIs are empty, so nothing is pooled
    old = [{k: v for k, v in t.to_dict().items() if k != "exact"} for t in tests]
    assert pool_tests(old) == []


def test_pool_tests_reads_objects_not_their_rounded_dicts():
    # an object without exact: its own (unrounded) attributes are pooled
    tests = [
        HypothesisTest(
            name="x",
            title="",
            hypothesis="",
            equation="",
            method="",
            run=run,
            estimate=est,
            ci=(est - 5e-5, est + 5e-5),
            prediction=1.0,
        )
        for run, est in NARROW
    ]
    (r,) = pool_tests(tests)
    assert [m["estimate"] for m in r.members] == [e for _, e in NARROW]


def test_pool_tests_uses_member_se_where_given():
    rng = np.random.default_rng(5)
    est = 1.0 + rng.normal(0, 0.01, 4)
    half = rng.uniform(0.01, 0.03, 4)
    se = half / stats.t.ppf(0.975, 20)  # t intervals on 20 dof
    tests = [_test(f"m{i}", est[i], half[i], se[i]) for i in range(4)]
    (r,) = pool_tests([json.loads(json.dumps(t.to_dict())) for t in tests])
    assert [m["se"] for m in r.members] == list(se)
    # without se the normal-interval SE of the exact CI
    tests = [_test(f"m{i}", est[i], half[i]) for i in range(4)]
    (r,) = pool_tests(tests)
    assert_allclose([m["se"] for m in r.members], half / stats.norm.ppf(0.975), rtol=1e-12)


def test_pool_tests_on_old_report_json_pools_the_rounded_numbers():
    rng = np.random.default_rng(6)
    est = 1.0 + rng.normal(0, 0.01, 3)
    tests = [_test(f"m{i}", est[i], 0.02).to_dict() for i in range(3)]
    for t in tests:
        del t["exact"]
    (r,) = pool_tests(tests)
    assert [m["estimate"] for m in r.members] == [t["estimate"] for t in tests]
    assert [m["se"] for m in r.members] == [se_from_ci(t["ci"]) for t in tests]


@pytest.mark.parametrize("status", ["skipped", "error"])
def test_pool_tests_skips_tests_that_did_not_run(status):
    tests = [_test(run, est, 0.01) for run, est in NARROW]
    d = [t.to_dict() for t in tests]
    d[0]["status"] = status
    (r,) = pool_tests(d)
    assert r.k == 2


def test_paired_equivalence_size_and_power():
    """TOST at 5% with 4 paired seeds: a true difference at the margin is called
    equivalent in at most 5% of 2000 trials (its size); a true difference of 0 with a
    pair scatter of a quarter of the margin is called equivalent in most trials, and
    pairing removes the between-seed spread that unpaired intervals carry."""
    from forcenet.pooling import paired_equivalence

    rng = np.random.default_rng(9)
    margin, n = 0.02, 2000
    at_margin = power = 0
    for _ in range(n):
        seed_effect = rng.normal(0.75, 0.03, 4)  # packings differ far more than 0.02
        a = seed_effect + rng.normal(0, 0.005, 4)
        at_margin += paired_equivalence(a, a + margin + rng.normal(0, 0.005, 4), margin=margin)[
            "equivalent"
        ]
        power += paired_equivalence(a, seed_effect + rng.normal(0, 0.005, 4), margin=margin)[
            "equivalent"
        ]
    assert at_margin / n <= 0.05 + 0.01, at_margin / n
    assert power / n > 0.6, power / n


def test_paired_equivalence_refuses_bad_input():
    from forcenet.errors import InputError
    from forcenet.pooling import paired_equivalence

    with pytest.raises(InputError, match="pairs"):
        paired_equivalence([1, 2], [1, 2, 3], margin=0.1)
    with pytest.raises(InputError, match="margin"):
        paired_equivalence([1, 2], [1, 2], margin=0)

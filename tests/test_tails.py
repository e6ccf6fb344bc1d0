"""Tests of forcenet.tails: calibration on seeded synthetic data, exactness of the
xmin scan, cross-check against the ``powerlaw`` package, errors, CLI and plots."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from forcenet import tails as T
from forcenet.errors import DegenerateDataError, InputError, ShapeError
from forcenet.tails import _families

# Generating parameters (xmin = 1) chosen inside the physically relevant range of
# f/<f> tails: exponential rate ~1.5 (Mueth et al. 1998), a clearly curved
# truncated power law, etc.
CASES = {
    "exponential": (1.5,),
    "power_law": (2.5,),
    "truncated_power_law": (1.5, 0.5),
    "lognormal": (0.0, 1.0),
    "stretched_exponential": (0.6, 1.2),
    "gaussian": (1.0, 0.8),
}


def _trial(family, params, seed, n=5000, level=0.01):
    """One synthetic sample: does ``family`` win, and do its CIs cover the truth?

    "Wins" (the acceptance definition): no rival is *preferred* over the generating
    family at significance ``level``: for a non-nested rival, Vuong's test does not
    favour the rival significantly; for a rival that nests the generating family,
    the nested LR test does not reject the generating family; for a rival nested in
    the generating family, the nested test rejects the rival (so parsimony does not
    hand the win to the smaller model). Rivals whose fit runs to the limit of a
    nested family (e.g. a lognormal fitted to power-law data) are represented by
    that family and skipped.
    """
    x = T.sample_family(family, params, n, 1.0, rng=seed)
    gen = T.fit_family(x, family, 1.0, alpha=0.05)
    wins = True
    for other in T.FAMILIES:
        if other == family:
            continue
        try:
            fo = T.fit_family(x, other, 1.0, alpha=None)
        except DegenerateDataError:
            continue
        if T.compare_families(x, gen, fo).preferred(level) == other:
            wins = False
    covered = all(gen.ci[k][0] <= v <= gen.ci[k][1] for k, v in zip(gen.params, params))
    return wins, covered


def _rates(family, trials, seed0):
    res = [_trial(family, CASES[family], seed0 + s) for s in range(trials)]
    return np.mean([w for w, _ in res]), np.mean([c for _, c in res])


@pytest.mark.parametrize("family", list(CASES))
def test_generating_family_wins_and_is_covered(family):
    # 20 seeded trials per family (fast); the slow test below runs 100.
    win, cover = _rates(family, 20, 7000)
    assert win >= 0.85, f"{family}: wins in {win:.0%} of trials"
    assert cover >= 0.85, f"{family}: CI covers the truth in {cover:.0%} of trials"


@pytest.mark.slow
@pytest.mark.parametrize("family", list(CASES))
def test_generating_family_wins_and_is_covered_slow(family):
    win, cover = _rates(family, 100, 90000)
    assert win >= 0.90, f"{family}: wins in {win:.0%} of trials"
    # 95% intervals: >= 90% in 100 trials fails with probability < 3% if calibrated
    assert cover >= 0.90, f"{family}: CI covers the truth in {cover:.0%} of trials"


def test_exact_ci_coverage_one_parameter_families():
    hits = {"exponential": 0, "power_law": 0}
    for s in range(300):
        for fam, p in (("exponential", 1.5), ("power_law", 2.5)):
            x = T.sample_family(fam, (p,), 200, 2.0, rng=s)
            lo, hi = next(iter(T.fit_family(x, fam, 2.0).ci.values()))
            hits[fam] += lo <= p <= hi
    for fam, h in hits.items():
        # binomial(300, 0.95): 95% range is about [0.925, 0.975]
        assert 0.92 <= h / 300 <= 0.98, (fam, h)


# --------------------------------------------------------------------------- numerics


def test_generalised_exponential_integral_matches_mpmath():
    mpmath = pytest.importorskip("mpmath")
    for a in (-2.5, -1.0, 0.0, 0.5, 0.999, 1.0, 1.001, 1.5, 2.0, 4.0, 7.0):
        for u in (1e-8, 1e-4, 0.01, 0.3, 1.0, 3.0, 10.0, 50.0, 2000.0):
            ref = float(mpmath.log(mpmath.expint(a, u)))
            got = float(_families._log_expint(a, np.array([u]))[0])
            assert_allclose(got, ref, rtol=1e-11, atol=1e-11)
            assert_allclose(_families._log_expint_scalar(a, u), got, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("family", list(CASES))
def test_densities_normalised_and_sf_consistent(family):
    from scipy import integrate

    fam = _families._FAM[family]
    p = CASES[family]
    total, _ = integrate.quad(
        lambda t: math.exp(fam.logpdf(np.array(t), p, 1.0)), 1.0, np.inf, limit=200
    )
    assert_allclose(total, 1.0, rtol=1e-7, atol=0)
    for x in (1.3, 2.0, 5.0):
        tail, _ = integrate.quad(
            lambda t: math.exp(fam.logpdf(np.array(t), p, 1.0)), x, np.inf, limit=200
        )
        assert_allclose(
            math.exp(float(fam.logsf(np.array([x]), p, 1.0)[0])), tail, rtol=1e-6, atol=1e-12
        )


def _brute_scan(x, family, min_tail):
    xs = np.sort(x)
    n = xs.size
    best = (np.inf, None)
    for k in np.flatnonzero(np.r_[True, xs[1:] != xs[:-1]]):
        if n - k < min_tail or xs[k] == xs[-1]:
            continue
        t = xs[k:]
        if family == "power_law":
            a = 1 + t.size / np.sum(np.log(t / t[0]))
            F = 1 - (t / t[0]) ** (1 - a)
        else:
            F = 1 - np.exp(-(t - t[0]) / np.mean(t - t[0]))
        i = np.arange(t.size)
        d = max(np.max((i + 1) / t.size - F), np.max(F - i / t.size))
        if d < best[0]:
            best = (d, xs[k])
    return best


@pytest.mark.parametrize("family", ["power_law", "exponential"])
@pytest.mark.parametrize("n", [300, 3000])
def test_xmin_scan_is_exact(family, n):
    rng = np.random.default_rng(n)
    x = np.concatenate([rng.uniform(0.1, 1, n // 4), rng.pareto(1.5, n) + 1])
    s = T.find_xmin(x, family, min_tail=10)
    d, xm = _brute_scan(x, family, 10)
    assert s.xmin == xm
    assert_allclose(s.ks, d, rtol=1e-9, atol=1e-12)
    assert s.n_exact <= s.n_candidates


def test_xmin_scan_recovers_threshold_and_ties():
    rng = np.random.default_rng(4)
    x = np.concatenate(
        [rng.uniform(0.1, 1, 1000), T.sample_family("power_law", (2.5,), 4000, 1.0, rng=rng)]
    )
    s = T.find_xmin(np.round(x, 3))  # rounding makes ties
    assert 0.9 <= s.xmin <= 1.3
    assert abs(s.param - 2.5) < 0.15
    r = T.find_xmin(x, xmin_range=(2.0, 5.0))
    assert 2.0 <= r.xmin <= 5.0 and r.n_candidates < s.n_candidates


# --------------------------------------------------------------------------- tests


def test_vuong_and_nested_p_values():
    x = T.sample_family("exponential", (1.5,), 3000, 1.0, rng=11)
    fe, fp = T.fit_family(x, "exponential", 1.0), T.fit_family(x, "power_law", 1.0)
    c = T.compare_families(x, fe, fp)
    le, lp = fe.logpdf(x), fp.logpdf(x)
    d = le - lp
    z = d.sum() / (math.sqrt(d.size) * d.std())
    assert c.method == "vuong" and c.nested is None
    assert_allclose(c.statistic, z, rtol=1e-12, atol=0)
    assert_allclose(c.p, 2 * stats.norm.sf(abs(z)), rtol=1e-10, atol=1e-300)
    assert c.preferred() == "exponential"
    # nested, boundary: power law (lam = 0) inside the truncated power law
    y = T.sample_family("power_law", (2.5,), 3000, 1.0, rng=12)
    fpl, ftp = T.fit_family(y, "power_law", 1.0), T.fit_family(y, "truncated_power_law", 1.0)
    cn = T.compare_families(y, fpl, ftp)
    assert cn.method == "wilks-boundary" and cn.nested == "power_law"
    lr = 2 * (ftp.loglik - fpl.loglik)
    assert lr >= 0
    assert_allclose(cn.statistic, lr, rtol=1e-10, atol=1e-12)
    # its p-value is the seeded parametric bootstrap (reproducible), chi2(1) without it
    assert cn.n_sim > 0 and T.compare_families(y, fpl, ftp) == cn
    assert T.compare_families(y, fpl, ftp, seed=1).p != cn.p
    c0 = T.compare_families(y, fpl, ftp, n_boot=0)
    assert c0.n_sim == 0
    assert_allclose(c0.p, stats.chi2.sf(lr, 1) if lr > 0 else 1.0, rtol=1e-10, atol=0)
    with pytest.raises(InputError, match="n_boot"):
        T.compare_families(y, fpl, ftp, n_boot=-1)
    # nested, interior: exponential = stretched exponential with beta = 1
    fw = T.fit_family(x, "stretched_exponential", 1.0)
    ci = T.compare_families(x, fe, fw)
    assert ci.method == "wilks"
    assert_allclose(ci.p, stats.chi2.sf(2 * (fw.loglik - fe.loglik), 1), rtol=1e-10, atol=0)


def test_wilks_p_uniform_under_nested_null():
    # exponential data: the LR test exp-in-Weibull (interior) gives uniform p-values
    ps = []
    for s in range(150):
        x = T.sample_family("exponential", (1.0,), 400, 1.0, rng=s)
        ps.append(
            T.compare_families(
                x,
                T.fit_family(x, "exponential", 1.0, alpha=None),
                T.fit_family(x, "stretched_exponential", 1.0, alpha=None),
            ).p
        )
    assert stats.kstest(ps, "uniform").pvalue > 0.01


def test_gof_p_values_uniform_under_null_fixed_xmin():
    ps = [
        T.goodness_of_fit(
            T.sample_family("power_law", (2.2,), 300, 1.0, rng=s),
            "power_law",
            1.0,
            n_boot=100,
            rng=1000 + s,
        ).p
        for s in range(60)
    ]
    assert stats.kstest(ps, "uniform").pvalue > 0.01
    # and the test has power: exponential data are ruled out as power laws
    x = T.sample_family("exponential", (1.5,), 300, 1.0, rng=3)
    assert T.goodness_of_fit(x, "power_law", 1.0, n_boot=100, rng=1).p < 0.1


@pytest.mark.slow
def test_gof_p_values_under_null_scanned_xmin():
    # Pure power law, xmin re-scanned in every resample (CSN): roughly uniform.
    ps = [
        T.goodness_of_fit(
            T.sample_family("power_law", (2.5,), 350, 1.0, rng=s),
            "power_law",
            "ks",
            n_boot=60,
            rng=s,
        ).p
        for s in range(60)
    ]
    assert stats.kstest(ps, "uniform").pvalue > 0.01
    # With a non-power-law body below the threshold the procedure is conservative
    # (measured: mean p 0.62, P(p < 0.1) = 0.03 in 100 runs): it never rejects a true
    # power-law tail more often than the nominal level.
    ps = []
    for s in range(60):
        rng = np.random.default_rng(s)
        x = np.concatenate(
            [rng.uniform(0.2, 1.0, 150), T.sample_family("power_law", (2.5,), 350, 1.0, rng=rng)]
        )
        ps.append(T.goodness_of_fit(x, "power_law", "ks", n_boot=60, rng=s).p)
    assert np.mean(np.array(ps) < 0.1) <= 0.1


@pytest.mark.slow
@pytest.mark.parametrize("family", ["gaussian", "truncated_power_law", "stretched_exponential"])
def test_gof_p_values_two_parameter_families(family):
    # Parametric bootstrap with two estimated parameters: roughly uniform under the
    # null (measured KS p-values 0.55, 0.36, 0.997 for 60 runs).
    ps = [
        T.goodness_of_fit(
            T.sample_family(family, CASES[family], 300, 1.0, rng=s), family, 1.0, n_boot=60, rng=s
        ).p
        for s in range(60)
    ]
    assert stats.kstest(ps, "uniform").pvalue > 0.01


def test_gof_is_seeded():
    x = T.sample_family("exponential", (1.5,), 300, 1.0, rng=3)
    a = T.goodness_of_fit(x, "exponential", 1.0, n_boot=30, rng=5)
    b = T.goodness_of_fit(x, "exponential", 1.0, n_boot=30, rng=5)
    assert a.p == b.p and np.array_equal(a.ks_boot, b.ks_boot)


def test_weak_force_exponent_coverage_and_value():
    hits = 0
    for s in range(200):
        rng = np.random.default_rng(s)
        f = np.concatenate([rng.random(400) ** (1 / 2.0), 1 + rng.exponential(1.0, 300)])
        w = T.weak_force_exponent(f, upper=1.0)
        hits += w.ci[0] <= 1.0 <= w.ci[1]
    assert 0.92 <= hits / 200 <= 0.985
    rng = np.random.default_rng(1)
    f = 0.2 + 0.8 * rng.random(20000) ** (1 / 3.0)  # density ~ (f-0.2)^2: not a pure power
    w = T.weak_force_exponent(f, upper=1.0, lower=0.5)
    assert w.method == "profile likelihood"
    # independent: the truncated power-law likelihood on [0.5, 1) maximised with scipy,
    # and its profile-likelihood 95% interval (2 * log-likelihood drop = chi2_1(0.95))
    from scipy import optimize

    sel = f[(f >= 0.5) & (f < 1.0)]
    slog = np.log(sel).sum()

    def loglik(t):
        norm = math.log((1.0 - 0.5 ** (t + 1)) / (t + 1)) if t != -1 else math.log(2.0)
        return t * slog - sel.size * norm

    best = optimize.minimize_scalar(
        lambda t: -loglik(t), bounds=(-0.9, 20.0), method="bounded", options={"xatol": 1e-10}
    )
    assert_allclose(w.theta, best.x, rtol=0, atol=1e-6)
    drop = stats.chi2.ppf(0.95, 1) / 2
    lo = optimize.brentq(lambda t: loglik(best.x) - loglik(t) - drop, -0.9, best.x)
    hi = optimize.brentq(lambda t: loglik(best.x) - loglik(t) - drop, best.x, 20.0)
    assert_allclose(w.ci, (lo, hi), rtol=0, atol=1e-5)


def test_q_model_conserves_weight_and_matches_mean_field():
    w = T.q_model(4096, 300, n_neighbors=2, rng=1)
    assert_allclose(w.sum(), 4096 * 300, rtol=1e-12, atol=0)
    v = w / w.mean()
    # uniform q, N = 2: P(v) = 4 v exp(-2 v), i.e. Gamma(2, scale 1/2)
    assert stats.kstest(v, stats.gamma(2, scale=0.5).cdf).statistic < 0.03
    w3 = T.q_model(3000, 300, n_neighbors=3, rng=2)
    assert stats.kstest(w3 / w3.mean(), stats.gamma(3, scale=1 / 3).cdf).statistic < 0.03
    assert np.array_equal(T.q_model(64, 20, rng=5), T.q_model(64, 20, rng=5))


# --------------------------------------------------------------------------- powerlaw


def _powerlaw_fit(x, xmin):
    powerlaw = pytest.importorskip("powerlaw")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return powerlaw, powerlaw.Fit(x, xmin=xmin, verbose=False)


def test_cross_check_with_powerlaw_package():
    rng = np.random.default_rng(5)
    x = np.concatenate(
        [
            rng.uniform(0.2, 1, 1000),
            T.sample_family("truncated_power_law", (1.5, 0.5), 4000, 1.0, rng=rng),
        ]
    )
    powerlaw, pf = _powerlaw_fit(x, 1.0)
    res = T.analyze_tails(x, xmin=1.0, normalise=False, weak=False, alpha=None)
    F = res.fits
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # closed-form continuous MLE: identical
        assert_allclose(F["power_law"].params["alpha"], pf.power_law.alpha, rtol=1e-12, atol=0)
        # numerical MLEs (powerlaw: Nelder-Mead, tol 1e-4): agree to 1e-3
        assert_allclose(F["exponential"].params["lam"], pf.exponential.Lambda, rtol=1e-3, atol=0)
        assert_allclose(
            F["truncated_power_law"].params["alpha"],
            pf.truncated_power_law.alpha,
            rtol=1e-3,
            atol=0,
        )
        assert_allclose(
            F["truncated_power_law"].params["lam"], pf.truncated_power_law.Lambda, rtol=1e-3, atol=0
        )
        assert_allclose(F["lognormal"].params["mu"], pf.lognormal.mu, rtol=1e-3, atol=0)
        assert_allclose(F["lognormal"].params["sigma"], pf.lognormal.sigma, rtol=1e-3, atol=0)
        # powerlaw's stretched exponential is (Lambda x)^beta: Lambda = 1/scale
        assert_allclose(
            F["stretched_exponential"].params["beta"],
            pf.stretched_exponential.beta,
            rtol=1e-3,
            atol=0,
        )
        assert_allclose(
            1 / F["stretched_exponential"].params["scale"],
            pf.stretched_exponential.Lambda,
            rtol=1e-3,
            atol=0,
        )
        for a, b in [
            ("power_law", "exponential"),
            ("truncated_power_law", "lognormal"),
            ("exponential", "lognormal"),
            ("power_law", "truncated_power_law"),
            ("exponential", "stretched_exponential"),
            ("power_law", "lognormal"),
        ]:
            R, p = pf.distribution_compare(a, b)
            c = res.comparison(a, b)
            assert_allclose(c.R, R, rtol=1e-3, atol=0)
            if c.method == "vuong":
                Rn, _ = pf.distribution_compare(a, b, normalized_ratio=True)
                assert_allclose(c.statistic, Rn, rtol=1e-3, atol=0)
                assert_allclose(c.p, p, rtol=1e-3, atol=0)
            elif (a, b) == ("exponential", "stretched_exponential"):
                # interior nesting: both use chi2(1) on 2R
                assert_allclose(c.p, stats.chi2.sf(2 * abs(R), 1), rtol=1e-3, atol=1e-300)
    # Where the smaller model sits on the boundary of the larger one (lam = 0;
    # sigma -> inf) powerlaw uses chi2(1). So do we, on 2R, far in the tail (here the
    # truncation is obvious, chi2(1) p < 1e-5); nearer the decision threshold we use a
    # parametric bootstrap instead (test_boundary_lr_size_under_null). The textbook
    # chi-bar-square 0.5 chi2(0) + 0.5 chi2(1) is anti-conservative in finite samples
    # there, and chi2(1) is not "conservative by a factor 2" (measured sizes in
    # docs/tails.md). powerlaw also treats power law vs lognormal as non-nested
    # (Vuong), but the power law is the sigma -> inf limit of the truncated lognormal,
    # where Vuong's variance degenerates.
    c = res.comparison("power_law", "truncated_power_law")
    assert c.method == "wilks-boundary" and c.n_sim == 0
    assert_allclose(c.p, stats.chi2.sf(c.statistic, 1), rtol=1e-12, atol=0)


def test_powerlaw_package_differences_are_documented():
    powerlaw = pytest.importorskip("powerlaw")
    rng = np.random.default_rng(8)
    x = np.concatenate([rng.uniform(0.1, 1, 250), rng.pareto(1.5, 1000) + 1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pf = powerlaw.Fit(x, verbose=False)
    s = T.find_xmin(x, min_tail=1)
    # powerlaw's D compares the model CDF with the ECDF only at its upper steps,
    # missing the lower limits, so its "KS distance" understates the sup distance
    # and its xmin can differ from the minimum-KS one; at its own xmin our (exact)
    # distance is >= its D, and our scan's minimum is <= the exact D at its xmin.
    at_theirs = T.fit_family(x, "power_law", float(pf.xmin), alpha=None)
    assert_allclose(at_theirs.params["alpha"], pf.power_law.alpha, rtol=1e-10, atol=0)
    assert pf.power_law.D <= at_theirs.ks + 1e-12
    assert s.ks <= at_theirs.ks + 1e-12
    # powerlaw.loglikelihood_ratio writes into its arguments (-inf -> a floor);
    # ours never mutates its input.
    l1 = np.array([-1.0, -np.inf, -2.0])
    powerlaw.loglikelihood_ratio(l1, np.array([-1.0, -1.0, -1.0]))
    assert np.isfinite(l1).all()
    y = T.sample_family("exponential", (1.5,), 500, 1.0, rng=1)
    keep = y.copy()
    T.analyze_tails(y, xmin=1.0, normalise=False, weak=True)
    assert np.array_equal(y, keep)


def test_powerlaw_package_caps_alpha_at_3():
    # Its default alpha range [0, 3] discards xmin candidates with steeper fits,
    # so on exponential (granular-like) data its xmin is not the minimum-KS one.
    powerlaw = pytest.importorskip("powerlaw")
    x = np.random.default_rng(0).gamma(2.0, 0.5, 800)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pf = powerlaw.Fit(x, verbose=False)
    s = T.find_xmin(x, min_tail=1)
    assert pf.power_law.alpha <= 3.0 < s.param
    assert s.ks < pf.power_law.D


# --------------------------------------------------------------------------- API


def test_normalised_and_raw_forces_agree():
    f = 3.7 * T.q_model(2048, 200, rng=4)
    a = T.analyze_tails(f, xmin=1.0, normalise=True, weak=False)
    b = T.analyze_tails(f, xmin=a.mean_force, normalise=False, weak=False)
    assert_allclose(
        a.fits["power_law"].params["alpha"], b.fits["power_law"].params["alpha"], rtol=1e-12, atol=0
    )
    assert_allclose(
        a.fits["exponential"].params["lam"],
        b.fits["exponential"].params["lam"] * a.mean_force,
        rtol=1e-10,
        atol=0,
    )
    assert_allclose(
        a.fits["truncated_power_law"].params["alpha"],
        b.fits["truncated_power_law"].params["alpha"],
        rtol=1e-6,
        atol=1e-8,
    )
    assert_allclose(
        a.comparison("exponential", "power_law").statistic,
        b.comparison("exponential", "power_law").statistic,
        rtol=1e-8,
        atol=0,
    )


def test_results_serialise_and_are_frozen():
    f = T.q_model(1024, 100, rng=2)
    res = T.analyze_tails(f, n_boot=20, rng=3)
    d = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    f0 = T.fit_family(f, "truncated_power_law", 1.0, alpha=None)
    assert json.loads(json.dumps(f0.to_dict(), allow_nan=False))["ci"]["lam"] == [None, None]
    assert d["xmin"] == res.xmin and set(d["fits"]) == set(res.fits)
    assert d["gof"]["n_boot"] == 20 and 0 <= d["gof"]["p"] <= 1
    assert "best family" in res.summary() and res.scan.summary().startswith("xmin")
    with pytest.raises(AttributeError):
        res.xmin = 2.0
    with pytest.raises(ValueError):
        res.data[0] = 1.0
    with pytest.raises(TypeError):
        res.fits["exponential"] = None
    with pytest.raises(InputError, match="no comparison"):
        res.comparison("exponential", "nope")


def test_errors_name_the_bad_value():
    with pytest.raises(DegenerateDataError, match="only 5"):
        T.fit_family(np.arange(1.0, 6.0), "exponential", 1.0)
    with pytest.raises(InputError, match="non-positive"):
        T.fit_family(np.r_[np.ones(20), -1.0], "exponential")
    with pytest.raises(ShapeError, match="non-finite"):
        T.find_xmin(np.r_[np.arange(1.0, 100.0), np.nan])
    with pytest.raises(InputError, match="above the largest"):
        T.fit_family(np.arange(1.0, 100.0), "power_law", 500.0)
    with pytest.raises(InputError, match="family must be one of"):
        T.fit_family(np.arange(1.0, 100.0), "cauchy", 1.0)
    with pytest.raises(InputError, match="scan family"):
        T.find_xmin(np.arange(1.0, 100.0), "lognormal")
    with pytest.raises(DegenerateDataError, match="xmin candidate"):
        T.find_xmin(np.arange(1.0, 30.0), min_tail=50)
    with pytest.raises(InputError, match="xmin must be a number or 'ks'"):
        T.analyze_tails(np.arange(1.0, 100.0), xmin="auto")
    with pytest.raises(DegenerateDataError, match="empty"):
        T.analyze_tails(np.zeros(10))


# --------------------------------------------------------------------------- CLI, plots


def _gsd(tmp_path):
    from forcenet.io.gsd import TrajectoryWriter
    from forcenet.io.synthetic import make_scaled_trajectory

    path = tmp_path / "run.gsd"
    with TrajectoryWriter(path, "w") as w:
        for s in make_scaled_trajectory([1000.0, 1100.0], n=300, seed=3):
            w.append(s)
    return path


def test_cli_analyze_tails(tmp_path, capsys):
    from forcenet.cli import main

    path = _gsd(tmp_path)
    out, png = tmp_path / "t.json", tmp_path / "t.png"
    rc = main(
        [
            "analyze",
            "tails",
            str(path),
            "--frame",
            "1",
            "--xmin",
            "1",
            "--json",
            str(out),
            "--plot",
            str(png),
        ]
    )
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["frame"] == 1 and d["xmin"] == 1.0 and "exponential" in d["fits"]
    assert png.stat().st_size > 10_000
    assert "exponential vs power_law" in capsys.readouterr().out
    assert main(["analyze", "tails", str(path), "--frame", "9"]) == 2
    assert "out of range" in capsys.readouterr().err
    assert main(["analyze", "tails", str(path), "--xmin", "abc"]) == 2


def test_tail_plots(tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    from forcenet import plot

    res = T.analyze_tails(T.q_model(1024, 100, rng=2), xmin=1.0)
    ax = plot.tails_ccdf(res, scale="semilogy")
    assert len(ax.get_lines()) >= 1 + len(res.fits)
    fig = plot.tails_figure(res)
    assert len(fig.axes) == 3
    plot.save(fig, tmp_path / "tails.png")
    assert (tmp_path / "tails.png").stat().st_size > 10_000
    with pytest.raises(ValueError, match="scale"):
        plot.tails_ccdf(res, scale="linear")

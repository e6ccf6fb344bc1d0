"""Size of the boundary likelihood-ratio tests of forcenet.tails under their null.

Power law inside the truncated power law (lam = 0), inside the lognormal (sigma ->
inf), exponential inside the Gaussian tail (sigma -> inf): the smaller family sits on
the boundary of the larger one. The textbook 50:50 chi-bar-square reference is
anti-conservative there in finite samples (on a power law the fitted lam is > 0 in
~70% of samples, not 50%); ``compare`` refers the ratio to a parametric bootstrap
under the fitted smaller family instead. These tests check P(p < a) <= a under the
null, and that the old mixture fails the same check on the same seeded data.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import stats

from forcenet import tails as T
from forcenet.errors import DegenerateDataError


def _null_p_values(gen, params, small, large, n, trials, seed, n_boot):
    """(bootstrap p, old 50:50 mixture p, chi2(1) p) of ``trials`` samples of the null."""
    pb, pm, pc = [], [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for s in range(trials):
            x = T.sample_family(gen, params, n, 1.0, rng=seed + s)
            fs = T.fit_family(x, small, 1.0, alpha=None)
            try:
                fl = T.fit_family(x, large, 1.0, alpha=None)
            except DegenerateDataError:  # at its limit: analyze_tails keeps the smaller
                lr, p = 0.0, 1.0
            else:
                c = T.compare_families(x, fs, fl, n_boot=n_boot)
                lr, p = c.statistic, c.p
            pb.append(p)
            pm.append(0.5 * stats.chi2.sf(lr, 1) if lr > 0 else 1.0)
            pc.append(stats.chi2.sf(lr, 1))
    return np.array(pb), np.array(pm), np.array(pc)


def _bound(a, trials, k=2.5):
    """Upper end of a binomial acceptance band for the rejection rate at level ``a``."""
    return a + k * math.sqrt(a * (1 - a) / trials)


def test_boundary_lr_size_under_null():
    # power law (alpha = 2.5) inside the truncated power law, n = 200 above xmin:
    # the old 50:50 mixture rejects far too often at every level (about 0.75 of the
    # samples have lam > 0, not 0.5: ~0.16 at 10%, ~0.45 at 30%); the conditional
    # Monte Carlo p (49 replicates at most, to keep this fast) is at or below nominal.
    trials = 120
    pb, pm, _ = _null_p_values(
        "power_law", (2.5,), "power_law", "truncated_power_law", 200, trials, 500, 49
    )
    for a in (0.1, 0.2, 0.3):
        assert np.mean(pb < a) <= _bound(a, trials), (a, np.mean(pb < a))
    assert np.mean(pm < 0.3) > _bound(0.3, trials)  # the old reference fails here
    assert np.mean(pb == 1.0) > 0.15  # lam = 0 fits: p = 1 exactly, as before


@pytest.mark.slow
@pytest.mark.parametrize(
    ("gen", "params", "small", "large", "n"),
    [
        ("power_law", (2.5,), "power_law", "truncated_power_law", 1000),
        ("power_law", (3.5,), "power_law", "truncated_power_law", 1000),
        ("power_law", (2.5,), "power_law", "lognormal", 1000),
        ("exponential", (1.5,), "exponential", "gaussian", 1000),
    ],
)
def test_boundary_lr_size_under_null_default_bootstrap(gen, params, small, large, n):
    # the default bootstrap (at most 499 replicates), 500 trials per case: size at
    # 5% and 10% at or below nominal (binomial band), where the 50:50 mixture gave
    # 0.06-0.08 at 5% and 0.12-0.15 at 10% (docs/tails.md)
    trials = 500
    pb, pm, pc = _null_p_values(gen, params, small, large, n, trials, 9000, T.BOUNDARY_BOOT)
    for a in (0.05, 0.1):
        assert np.mean(pb < a) <= _bound(a, trials, 2.0), (a, np.mean(pb < a))
        assert np.mean(pc < a) <= _bound(a, trials, 2.0)  # chi2(1): conservative here


@pytest.mark.slow
def test_boundary_lr_keeps_power():
    # a truncated power law with a weak cut-off (alpha = 2.5, lam = 0.01, n = 1000):
    # the bootstrap rejects the power law about as often as chi2(1) does
    trials = 150
    pb, _, pc = _null_p_values(
        "truncated_power_law",
        (2.5, 0.01),
        "power_law",
        "truncated_power_law",
        1000,
        trials,
        77,
        T.BOUNDARY_BOOT,
    )
    assert np.mean(pb < 0.05) >= np.mean(pc < 0.05) - 0.02

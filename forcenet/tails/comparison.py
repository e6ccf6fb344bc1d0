"""Likelihood-ratio tests of two tail fits: Vuong for non-nested pairs, Wilks (with
the chi-bar-square boundary case) for nested ones."""

from __future__ import annotations

import math

import numpy as np
from scipy import special, stats

from forcenet.errors import InputError
from forcenet.tails._validate import MIN_TAIL, _as_positive, _tail_of
from forcenet.tails.results import LikelihoodRatio, TailFit

# (smaller, larger) -> "interior" | "boundary": the smaller family is the larger one
# with one parameter fixed, inside its parameter space or on its boundary.
NESTED: dict[tuple[str, str], str] = {
    ("exponential", "truncated_power_law"): "interior",  # alpha = 0
    ("power_law", "truncated_power_law"): "boundary",  # lam = 0
    ("exponential", "stretched_exponential"): "interior",  # beta = 1
    ("exponential", "gaussian"): "boundary",  # 1/sigma**2 -> 0 at fixed mu/sigma**2
    ("power_law", "lognormal"): "boundary",  # 1/sigma**2 -> 0 at fixed mu/sigma**2
}


def _lr(first: str, second: str, l1: np.ndarray, l2: np.ndarray) -> LikelihoodRatio:
    n = l1.size
    d = l1 - l2
    R = float(np.sum(d))
    key = (first, second) if (first, second) in NESTED else (second, first)
    if key in NESTED:
        small, large = key
        kind = NESTED[key]
        lr = 2.0 * (R if large == first else -R)  # larger minus smaller
        lr = max(lr, 0.0)
        p = float(stats.chi2.sf(lr, 1))
        if kind == "boundary":
            p = 0.5 * p if lr > 0 else 1.0
        return LikelihoodRatio(
            first, second, R, lr, p, "wilks" if kind == "interior" else "wilks-boundary", small, n
        )
    s = float(np.std(d))
    if s == 0.0:
        return LikelihoodRatio(first, second, R, 0.0, 1.0, "vuong", None, n)
    z = R / (math.sqrt(n) * s)
    p = float(special.erfc(abs(z) / math.sqrt(2.0)))  # 2 Phi(-|z|)
    return LikelihoodRatio(first, second, R, z, p, "vuong", None, n)


def compare(x, fit1: TailFit, fit2: TailFit) -> LikelihoodRatio:
    """Likelihood-ratio test of two fits made with the same xmin on the data ``x``.

    Non-nested pairs use Vuong's test: ``z = R / (sqrt(n) s)`` with ``s`` the
    standard deviation of the pointwise log-likelihood differences and the two-sided
    p-value ``2 Phi(-|z|)``. Pairs listed in :data:`NESTED` use Wilks' test of the
    smaller family, with the chi-bar-square p-value (half the chi2(1) tail) when the
    smaller family is on the boundary of the larger one's parameter space.

    Parameters
    ----------
    x : (n,) array_like of float64, unit of the fits
        The data both fits were made on (only values >= xmin are used).
    fit1, fit2 : TailFit
        Fits with the same xmin; ``R > 0`` favours ``fit1``.

    Returns
    -------
    LikelihoodRatio
    """
    if fit1.xmin != fit2.xmin:
        raise InputError(
            f"fits have different xmin ({fit1.xmin:g} vs {fit2.xmin:g}); "
            "likelihood ratios need the same tail"
        )
    xs = _as_positive(x)
    tail = _tail_of(xs, fit1.xmin, MIN_TAIL)
    return _lr(fit1.family, fit2.family, fit1.logpdf(tail), fit2.logpdf(tail))

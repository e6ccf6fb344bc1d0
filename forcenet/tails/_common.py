"""The fitting core shared by the tail modules (a shared module, hence the underscore).

``_fit_sorted_tail`` (maximum likelihood of one family on a sorted tail, with its KS
distance), ``_ks`` / ``_tie_bounds`` (KS distance with ties), ``_lr`` (likelihood-ratio
test of two fitted families: Wilks for the nested pairs of :data:`NESTED`, Vuong
otherwise). :mod:`~forcenet.tails.fit`, :mod:`~forcenet.tails.comparison`,
:mod:`~forcenet.tails.gof` and :mod:`~forcenet.tails.analysis` build on them.
"""

from __future__ import annotations

import hashlib
import math
from types import MappingProxyType

import numpy as np
from scipy import special, stats

from forcenet.errors import DegenerateDataError
from forcenet.tails._families import _FAM
from forcenet.tails.results import LikelihoodRatio, TailFit

__all__ = ["NESTED", "BOUNDARY_BOOT", "BOUNDARY_SEED"]

# Boundary likelihood ratios (power law in truncated power law / lognormal, exponential
# in Gaussian tail): exact conditional Monte Carlo p-value, at most BOUNDARY_BOOT replicates,
# stopped after _STOP_EXCEED replicates reach the observed ratio, seeded BOUNDARY_SEED
# (a fixed seed: the same data give the same p-value). _ASYMPTOTIC_BELOW: chi2(1) p
# below which no replicate would reach the observed ratio (bootstrap skipped).
BOUNDARY_BOOT = 499
BOUNDARY_SEED = 0
_STOP_EXCEED = 20
_ASYMPTOTIC_BELOW = 1e-5

NESTED: dict[tuple[str, str], str] = {
    ("exponential", "truncated_power_law"): "interior",  # alpha = 0
    ("power_law", "truncated_power_law"): "boundary",  # lam = 0
    ("exponential", "stretched_exponential"): "interior",  # beta = 1
    ("exponential", "gaussian"): "boundary",  # 1/sigma**2 -> 0 at fixed mu/sigma**2
    ("power_law", "lognormal"): "boundary",  # 1/sigma**2 -> 0 at fixed mu/sigma**2
}


def _ks(tail: np.ndarray, logsf: np.ndarray) -> float:
    """KS distance of sorted ``tail`` to a model with log-survival ``logsf`` at it."""
    m = tail.size
    cdf = -np.expm1(logsf)
    first, last = _tie_bounds(tail)
    hi = (last + 1) / m - cdf
    lo = cdf - first / m
    return float(max(hi.max(), lo.max()))


def _tie_bounds(xs: np.ndarray):
    """For each position, the first and last index of its run of equal values."""
    n = xs.size
    new = np.r_[True, xs[1:] != xs[:-1]]
    starts = np.flatnonzero(new)
    run = np.cumsum(new) - 1
    ends = np.r_[starts[1:] - 1, n - 1]
    return starts[run], ends[run]


def _fit_sorted_tail(tail: np.ndarray, family: str, xmin: float, level: float | None):
    fam = _FAM[family]
    with np.errstate(all="ignore"):
        p = fam.fit(tail, xmin)
        if family in ("gaussian", "lognormal") and not math.isfinite(p[1]):
            limit = "exponential" if family == "gaussian" else "power_law"
            raise DegenerateDataError(
                f"{family} fit went to its {limit} limit (sigma -> inf): the tail has no "
                "curvature of that sign; use the nested comparison with " + limit
            )
        ll = float(np.sum(fam.logpdf(tail, p, xmin)))
        d = _ks(tail, fam.logsf(tail, p, xmin))
        if level is None:
            ci, how = [(math.nan, math.nan)] * len(p), "none"
        else:
            ci, how = fam.ci(tail, xmin, p, level)
    return TailFit(
        family=family,
        params=MappingProxyType(dict(zip(fam.params, map(float, p)))),
        ci=MappingProxyType(dict(zip(fam.params, [tuple(map(float, c)) for c in ci]))),
        ci_method=how,
        level=float(level) if level is not None else math.nan,
        xmin=float(xmin),
        n_tail=int(tail.size),
        loglik=ll,
        ks=d,
    )


def _lr(
    first: str,
    second: str,
    l1: np.ndarray,
    l2: np.ndarray,
    *,
    tail: np.ndarray | None = None,
    fits: dict | None = None,
    n_boot: int = BOUNDARY_BOOT,
    seed: int | None = BOUNDARY_SEED,
) -> LikelihoodRatio:
    """Likelihood-ratio test of two families from their pointwise log-densities.

    Non-nested pairs: Vuong. Interior nesting: Wilks, chi2(1). Boundary nesting: the
    exact conditional Monte Carlo p-value of :func:`_boundary_p` when the sorted ``tail`` and
    the two ``fits`` (family -> TailFit) are given and ``n_boot > 0``, else the plain
    chi2(1) reference (measured conservative on the boundary, see docs/tails.md).
    """
    n = l1.size
    d = l1 - l2
    R = float(np.sum(d))
    key = (first, second) if (first, second) in NESTED else (second, first)
    if key in NESTED:
        small, large = key
        kind = NESTED[key]
        lr = 2.0 * (R if large == first else -R)  # larger minus smaller
        lr = max(lr, 0.0)
        p, n_sim = float(stats.chi2.sf(lr, 1)), 0
        if kind == "boundary":
            if lr <= 0.0:
                p = 1.0
            elif tail is not None and fits is not None and n_boot > 0:
                p, n_sim = _boundary_p(lr, p, small, large, tail, fits[small], n_boot, seed)
        method = "wilks" if kind == "interior" else "wilks-boundary"
        return LikelihoodRatio(first, second, R, lr, p, method, small, n, n_sim)
    s = float(np.std(d))
    if s == 0.0:
        return LikelihoodRatio(first, second, R, 0.0, 1.0, "vuong", None, n)
    z = R / (math.sqrt(n) * s)
    p = float(special.erfc(abs(z) / math.sqrt(2.0)))  # 2 Phi(-|z|)
    return LikelihoodRatio(first, second, R, z, p, "vuong", None, n)


def _boundary_lr(tail: np.ndarray, small: str, large: str, xmin: float) -> float:
    """``2 (logL_large - logL_small)`` of both ML fits to a sorted tail, >= 0.

    0 where the larger family's fit runs to its nested limit (sigma -> inf; there
    :func:`analyze_tails` skips it and keeps the smaller family) or fails.
    """
    fs, fl = _FAM[small], _FAM[large]
    with np.errstate(all="ignore"):
        ps = fs.fit(tail, xmin)
        try:
            pl = fl.fit(tail, xmin)
        except (DegenerateDataError, ArithmeticError, ValueError):
            return 0.0
        if not all(math.isfinite(v) for v in pl):
            return 0.0
        lr = 2.0 * float(np.sum(fl.logpdf(tail, pl, xmin)) - np.sum(fs.logpdf(tail, ps, xmin)))
    return lr if math.isfinite(lr) and lr > 0.0 else 0.0


def _boundary_p(lr, p_chi2, small, large, tail, fit_small, n_boot, seed):
    """Exact conditional Monte Carlo p-value of a boundary likelihood ratio ``lr`` > 0.

    The 50:50 chi-bar-square reference is anti-conservative here in finite samples
    (on a power law the fitted ``lam`` is > 0 in ~70% of samples, not 50%: the score
    ``sum(x)`` is skewed, with infinite variance for alpha <= 3), and so is a plain
    parametric bootstrap from the fitted power law (its ``alpha`` is correlated with
    the ratio: 13% size at 10%). The smaller family is a one-parameter exponential
    family in ``y = log(x / xmin)`` (power law) or ``y = x - xmin`` (exponential):
    ``y`` is i.i.d. exponential, and given the sufficient ``S = sum(y)`` the vector
    ``y / S`` is uniform on the simplex whatever the parameter. So synthetic tails are
    drawn with the observed ``S`` (normalised standard exponentials times ``S``), both
    families refitted, and the ratio's exact null distribution sampled (co-sufficient
    sampling; the smaller fit is the same in every replicate). The sequential p-value
    of Besag & Clifford (1991): replicates are drawn until ``_STOP_EXCEED`` reach
    ``lr`` (p = exceedances / draws) or ``n_boot`` are drawn (p = (exceedances + 1) /
    (n_boot + 1)); both are valid, P(p <= a) <= a, and large p stop early. When no
    replicate reaches ``lr``, or chi2(1) already gives ``p_chi2 < _ASYMPTOTIC_BELOW``
    (no replicate would), the chi2(1) tail is reported if it is below the Monte Carlo
    floor ``1 / (n_boot + 1)`` (chi2(1) measured conservative there, docs/tails.md).

    Returns (p, number of replicates drawn).
    """
    if p_chi2 < _ASYMPTOTIC_BELOW:
        return p_chi2, 0
    xmin, m = fit_small.xmin, tail.size
    power = small == "power_law"
    y = np.log(tail / xmin) if power else tail - xmin
    total = float(np.sum(y))
    # seeded by ``seed`` and the data: the same data give the same p, while the Monte
    # Carlo error of the reference does not repeat across data sets (a single fixed
    # stream would make every test share one noisy reference: size up to 0.07 at 5%).
    # The data enter as x / xmin in float32, so the same forces in other units give
    # the same stream (the ratio in float64 can differ in its last bits)
    digest = hashlib.blake2b((tail / xmin).astype(np.float32).tobytes(), digest_size=8).digest()
    key = [int.from_bytes(digest, "little"), list(NESTED).index((small, large))]
    rng = np.random.default_rng(None if seed is None else [int(seed), *key])
    hits = draws = 0
    tol = lr * (1.0 - 1e-9)  # ties (refits to the same optimum) count as reaching lr
    while draws < n_boot:
        e = np.sort(rng.standard_exponential(m))
        e *= total / float(np.sum(e))
        ys = xmin * np.exp(e) if power else xmin + e
        draws += 1
        if _boundary_lr(ys, small, large, xmin) >= tol:
            hits += 1
            if hits == _STOP_EXCEED:
                return hits / draws, draws
    if hits == 0:
        return min(1.0 / (n_boot + 1), p_chi2), draws
    return (hits + 1) / (n_boot + 1), draws

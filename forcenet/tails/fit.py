"""Maximum-likelihood fits above ``xmin`` and the minimum-KS choice of ``xmin``."""

from __future__ import annotations

import numpy as np

from forcenet._deprecate import check_alpha, confidence_to_alpha
from forcenet.errors import DegenerateDataError, InputError
from forcenet.tails._common import _fit_sorted_tail, _tie_bounds
from forcenet.tails._validate import MIN_TAIL, _as_positive, _check_family, _tail_of
from forcenet.tails.results import TailFit, XminScan

SCAN_FAMILIES: tuple[str, ...] = ("power_law", "exponential")


# ====================================================================================
# KS distances and the xmin scan
# ====================================================================================


def _scan_params(xs, ks_idx, family):
    """Closed-form MLE at every candidate index (suffix sums, one pass)."""
    n = xs.size
    m = n - ks_idx
    if family == "power_law":
        lg = np.log(xs / xs[0])
        suf = np.cumsum(lg[::-1])[::-1]
        return m / (suf[ks_idx] - m * lg[ks_idx])  # alpha - 1
    x0 = xs - xs[0]
    suf = np.cumsum(x0[::-1])[::-1]
    return m / (suf[ks_idx] - m * x0[ks_idx])  # lam


def _scan_cdf(xs_j, xk, par, family):
    if family == "power_law":
        return -np.expm1(-par * np.log(xs_j / xk))
    return -np.expm1(-par * (xs_j - xk))


def find_xmin(
    x,
    family: str = "power_law",
    *,
    min_tail: int = 50,
    xmin_range: tuple[float, float] | None = None,
    grid: int = 512,
) -> XminScan:
    """Choose xmin by minimum Kolmogorov-Smirnov distance (CSN section 3.3).

    Every distinct data value with at least ``min_tail`` points at or above it is a
    candidate; the scan family's closed-form MLE is fitted at each (power law:
    ``alpha = 1 + n/sum log(x/xmin)``; exponential: ``lam = 1/mean(x - xmin)``) from
    suffix sums of the sorted data. The minimum is exact: a lower bound of every
    candidate's KS distance from ``grid`` sample points rules most candidates out, the
    rest are evaluated on all their points.

    Parameters
    ----------
    x : (n,) array_like of float64, any unit
        Positive data; not modified.
    family : {"power_law", "exponential"}
    min_tail : int
        Fewest points at or above a candidate.
    xmin_range : (float, float), optional
        Restrict candidates to this closed range.
    grid : int
        Points per candidate in the lower-bound pass.

    Returns
    -------
    XminScan

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).
    DegenerateDataError
        If the data cannot support the computation (too few points, no variation, a zero
        denominator); the message says which.

    Examples
    --------
    >>> import numpy as np
    >>> from forcenet.tails import find_xmin
    >>> rng = np.random.default_rng(1)
    >>> x = np.concatenate([rng.uniform(0.1, 1, 500), rng.pareto(1.5, 2000) + 1])
    >>> s = find_xmin(x)
    >>> round(s.xmin, 3), round(s.param, 2)  # true threshold 1, alpha 2.5
    (1.274, 2.56)
    """
    xs = _as_positive(x)
    if family not in SCAN_FAMILIES:
        raise InputError(f"xmin scan family must be one of {SCAN_FAMILIES}; got {family!r}")
    min_tail = max(int(min_tail), MIN_TAIL)
    n = xs.size
    cand = _xmin_candidates(xs, min_tail, xmin_range)
    scan = _KSScan(xs, cand, _scan_params(xs, cand, family), family)
    best_i, best, n_exact = _minimum_ks(scan)
    k = cand[best_i]
    p = float(scan.par[best_i]) + (1.0 if family == "power_law" else 0.0)
    return XminScan(
        xmin=float(xs[k]),
        ks=best,
        family=family,
        n_tail=int(n - k),
        n_candidates=int(cand.size),
        n_exact=n_exact,
        param=p,
    )


def _xmin_candidates(xs, min_tail: int, xmin_range) -> np.ndarray:
    """Indices of the distinct sorted values that leave ``min_tail`` points above them."""
    n = xs.size
    cand = np.flatnonzero(np.r_[True, xs[1:] != xs[:-1]])
    cand = cand[(n - cand >= min_tail) & (xs[cand] < xs[-1])]
    if xmin_range is not None:
        lo, hi = float(xmin_range[0]), float(xmin_range[1])
        cand = cand[(xs[cand] >= lo) & (xs[cand] <= hi)]
    if cand.size == 0:
        raise DegenerateDataError(
            f"no xmin candidate leaves >= {min_tail} points in the tail (n = {n})"
        )
    return cand


class _KSScan:
    """KS distances between the sorted data and each candidate's closed-form tail fit."""

    def __init__(self, xs, cand, par, family):
        self.xs, self.cand, self.par, self.family = xs, cand, par, family
        self.n = xs.size
        self.first, self.last = _tie_bounds(xs)

    def lower_bounds(self, idx, npts):
        """Lower bounds of the candidates' KS distances from about ``npts`` points each."""
        xs, cand, par, n = self.xs, self.cand, self.par, self.n
        first, last = self.first, self.last
        # KS deviations at a subset of each candidate's tail points bound D from below
        step = max(1, n // npts)
        g = np.unique(np.r_[np.arange(0, n, step), n - 1])
        out = np.empty(idx.size)
        where = np.empty(idx.size, dtype=np.int64)
        chunk = max(1, 1_000_000 // g.size)
        for a in range(0, idx.size, chunk):
            ii = idx[a : a + chunk]
            k = cand[ii][:, None]
            m = (n - k).astype(np.float64)
            cols = np.maximum(g[None, :], k)  # points below k replaced by k itself
            f = _scan_cdf(xs[cols], xs[k], par[ii][:, None], self.family)
            dev = np.maximum((last[cols] - k + 1) / m - f, f - (first[cols] - k) / m)
            am = dev.argmax(axis=1)
            out[a : a + chunk] = dev[np.arange(ii.size), am]
            where[a : a + chunk] = np.take_along_axis(cols, am[:, None], axis=1)[:, 0]
        return out, where, step

    def dev_range(self, i, lo, hi):
        """Largest KS deviation of candidate ``i`` over the sorted points ``lo:hi``."""
        first, last, n = self.first, self.last, self.n
        k = self.cand[i]
        m = n - k
        f = _scan_cdf(self.xs[lo:hi], self.xs[k], self.par[i], self.family)
        return max(
            float(((last[lo:hi] - k + 1) / m - f).max()), float((f - (first[lo:hi] - k) / m).max())
        )

    def exact(self, i, bound, at, steps):
        """Exact KS distance of candidate ``i``, or any value > ``bound`` once it exceeds it."""
        # exact D, abandoned (returning a value > bound) as soon as it cannot beat
        # bound; the neighbourhood of the coarse maximum is tried first
        n = self.n
        k = self.cand[i]
        c, st = int(at[i]), int(steps[i])
        d = self.dev_range(i, max(k, c - st), min(n, c + st + 1))
        if d > bound:
            return d
        for lo in range(k, n, 8192):
            d = max(d, self.dev_range(i, lo, min(n, lo + 8192)))
            if d > bound:
                break
        return d


def _minimum_ks(scan: _KSScan) -> tuple[int, float, int]:
    """Candidate with the smallest KS distance, that distance and the exact evaluations."""
    n = scan.n
    n_exact = 0
    idx = np.arange(scan.cand.size)
    lb, at, st0 = scan.lower_bounds(idx, 64)
    steps = np.full(scan.cand.size, st0)
    best_i = int(np.argmin(lb))
    best = scan.exact(best_i, np.inf, at, steps)
    n_exact += 1
    for npts in (1024, None):
        idx = idx[lb[idx] < best]
        if npts is not None:
            if idx.size and n > 2 * npts:
                lb[idx], at[idx], steps[idx] = scan.lower_bounds(idx, npts)
            continue
        for i in idx[np.argsort(lb[idx], kind="stable")]:
            if lb[i] >= best:
                break
            if i == best_i:
                continue
            d = scan.exact(i, best, at, steps)
            n_exact += 1
            if d < best or (d == best and i < best_i):
                best, best_i = d, int(i)
    return best_i, best, n_exact


# ====================================================================================
# fitting
# ====================================================================================


@confidence_to_alpha
def fit_family(
    x,
    family: str,
    xmin: float | None = None,
    *,
    alpha: float | None = 0.05,
    min_tail: int = MIN_TAIL,
) -> TailFit:
    """Maximum-likelihood fit of one family to the data at or above ``xmin``.

    Parameters
    ----------
    x : (n,) array_like of float64, any unit
        Positive data; not modified.
    family : str
        One of :data:`FAMILIES`.
    xmin : float, optional
        Threshold (unit of ``x``); default the smallest value (fit everything).
    alpha : float or None
        Significance level: the parameter intervals have confidence ``1 - alpha``;
        None skips them.
    min_tail : int
        Fewest points at or above xmin.

    Returns
    -------
    TailFit

    Examples
    --------
    >>> import numpy as np
    >>> from forcenet.tails import fit_family
    >>> x = 1.0 + np.random.default_rng(0).exponential(0.5, 5000)
    >>> fit = fit_family(x, "exponential", xmin=1.0)
    >>> lo, hi = fit.ci["lam"]
    >>> bool(lo < 2.0 < hi)
    True
    """
    xs = _as_positive(x)
    _check_family(family)
    xmin = float(xs[0]) if xmin is None else float(xmin)
    tail = _tail_of(xs, xmin, max(int(min_tail), MIN_TAIL))
    level = None if alpha is None else 1.0 - check_alpha(alpha)
    return _fit_sorted_tail(tail, family, xmin, level)

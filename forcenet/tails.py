"""Force-distribution tails: fitted and compared by the standard of Clauset et al.

The Discussion of the paper contrasts the power-law tails that preferential growth
alone would produce with the exponential tails of contact forces in static
equilibrium, and notes that scaling by the mean force ``<f>`` keeps the exponential
shape. This module tests that on data, following Clauset, Shalizi & Newman (2009,
"CSN"):

* six continuous families, each fitted by maximum likelihood to the data above a
  threshold ``xmin`` (every density is normalised on ``[xmin, inf)``):

  ========================  ==========================================  ==============
  family                    density above xmin, up to normalisation     parameters
  ========================  ==========================================  ==============
  ``exponential``           ``exp(-lam x)``                             ``lam``
  ``power_law``             ``x**-alpha``                               ``alpha``
  ``truncated_power_law``   ``x**-alpha exp(-lam x)``                   ``alpha, lam``
  ``lognormal``             ``exp(-(log x - mu)**2 / 2 sigma**2) / x``  ``mu, sigma``
  ``stretched_exponential`` ``x**(beta-1) exp(-(x/scale)**beta)``       ``beta, scale``
  ``gaussian``              ``exp(-(x - mu)**2 / 2 sigma**2)``          ``mu, sigma``
  ========================  ==========================================  ==============

* ``xmin`` by minimum Kolmogorov-Smirnov distance over every distinct data value
  (an exact branch-and-bound scan: a coarse lower bound of every candidate's KS
  distance, exact distances only where the bound can beat the best so far), or fixed
  by the user (e.g. ``xmin = 1`` for ``f > <f>`` on ``f/<f>``);
* the Vuong likelihood-ratio test (normalised statistic, two-sided normal p-value)
  for non-nested pairs and the Wilks test for nested pairs, with the chi-bar-square
  (50:50 mixture of chi2(0) and chi2(1)) p-value when the smaller model sits on the
  boundary of the larger one (power law as ``lam = 0`` of the truncated power law,
  exponential as ``sigma -> inf`` of the Gaussian tail, power law as ``sigma -> inf``
  of the lognormal);
* the CSN semi-parametric bootstrap goodness-of-fit test;
* confidence intervals: exact (pivotal Gamma) for the one-parameter families,
  profile likelihood for the others;
* the weak-force exponent ``theta`` of ``P(f) ~ f**theta`` for ``f < <f>``;
* the scalar q-model of Coppersmith et al. (1996) on a lattice as a reference
  generator (its mean-field force law is ``P(v) = N**N v**(N-1) exp(-N v)/(N-1)!``).

All data are continuous, float64, strictly positive; nothing mutates its input.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from scipy import optimize, special, stats

from forcenet._tailfamilies import (  # noqa: F401 - numerics re-exported for tests
    _BETA_MIN,
    _FAM,
    _log_expint,
    _log_expint_scalar,
    _profile_ci,
)
from forcenet.errors import DegenerateDataError, InputError, ShapeError

__all__ = [
    "FAMILIES",
    "TailFit",
    "XminScan",
    "LikelihoodRatio",
    "GoodnessOfFit",
    "WeakForceExponent",
    "TailAnalysis",
    "find_xmin",
    "fit_family",
    "compare",
    "goodness_of_fit",
    "weak_force_exponent",
    "analyze_tails",
    "sample_family",
    "q_model",
]

FAMILIES: tuple[str, ...] = (
    "exponential",
    "power_law",
    "truncated_power_law",
    "lognormal",
    "stretched_exponential",
    "gaussian",
)
SCAN_FAMILIES: tuple[str, ...] = ("power_law", "exponential")
MIN_TAIL = 10  # fewest points above xmin any fit accepts

# family -> the nested family it reaches at the edge of its parameter space
_LIMIT_OF = {
    "gaussian": "exponential",
    "lognormal": "power_law",
    "stretched_exponential": "power_law",
}
# (smaller, larger) -> "interior" | "boundary": the smaller family is the larger one
# with one parameter fixed, inside its parameter space or on its boundary.
NESTED: dict[tuple[str, str], str] = {
    ("exponential", "truncated_power_law"): "interior",  # alpha = 0
    ("power_law", "truncated_power_law"): "boundary",  # lam = 0
    ("exponential", "stretched_exponential"): "interior",  # beta = 1
    ("exponential", "gaussian"): "boundary",  # 1/sigma**2 -> 0 at fixed mu/sigma**2
    ("power_law", "lognormal"): "boundary",  # 1/sigma**2 -> 0 at fixed mu/sigma**2
}


# ====================================================================================
# validation
# ====================================================================================


def _as_positive(x, name: str = "x") -> np.ndarray:
    """Sorted float64 copy of ``x``; raises on empty, non-finite or non-positive data."""
    try:
        a = np.array(x, dtype=np.float64, copy=True).ravel()
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} cannot be converted to float64: {exc}") from None
    if a.size == 0:
        raise DegenerateDataError(f"{name} is empty; expected at least {MIN_TAIL} values")
    bad = ~np.isfinite(a)
    if bad.any():
        raise ShapeError(
            f"{name} contains {int(bad.sum())} non-finite value(s); expected finite numbers"
        )
    if (a <= 0).any():
        raise InputError(
            f"{name} contains {int((a <= 0).sum())} non-positive value(s) (min {a.min():g}); "
            "tail fits need strictly positive data (drop zero forces first)"
        )
    a.sort()
    a.setflags(write=False)
    return a


def _check_family(family: str) -> str:
    if family not in FAMILIES:
        raise InputError(f"family must be one of {', '.join(FAMILIES)}; got {family!r}")
    return family


def _tail_of(xs: np.ndarray, xmin: float, min_tail: int) -> np.ndarray:
    """Data ``>= xmin`` of the sorted ``xs``, with the threshold checks."""
    xmin = float(xmin)
    if not math.isfinite(xmin) or xmin <= 0:
        raise InputError(f"xmin must be a positive finite number, got {xmin!r}")
    if xmin > xs[-1]:
        raise InputError(
            f"xmin = {xmin:g} is above the largest value {xs[-1]:g}; expected a threshold "
            f"inside the data range [{xs[0]:g}, {xs[-1]:g}]"
        )
    tail = xs[np.searchsorted(xs, xmin, side="left") :]
    if tail.size < min_tail:
        raise DegenerateDataError(
            f"only {tail.size} value(s) >= xmin = {xmin:g}; expected at least {min_tail}"
        )
    if tail[0] == tail[-1]:
        raise DegenerateDataError(f"all {tail.size} values >= xmin = {xmin:g} are equal")
    return tail


# ====================================================================================
# results
# ====================================================================================


def _ro(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


def _f(v):
    v = float(v)
    return v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))


@dataclass(frozen=True)
class TailFit:
    """Maximum-likelihood fit of one family to the data above ``xmin``.

    Attributes
    ----------
    family : str
    params : mapping str -> float
        Fitted parameters, in the units of the data (``lam`` in 1/[x], ``mu``,
        ``sigma``, ``scale`` in [x]; lognormal ``mu``, ``sigma`` of ``log x``).
    ci : mapping str -> (float, float)
        ``level`` confidence interval of each parameter.
    ci_method : str
    level : float
    xmin : float, same unit as the data
    n_tail : int
    loglik : float
        Log-likelihood of the tail data (density in 1/[x]).
    ks : float
        Kolmogorov-Smirnov distance between the tail data and the fit.
    """

    family: str
    params: Mapping[str, float]
    ci: Mapping[str, tuple[float, float]]
    ci_method: str
    level: float
    xmin: float
    n_tail: int
    loglik: float
    ks: float

    @property
    def _values(self) -> tuple[float, ...]:
        return tuple(self.params[k] for k in _FAM[self.family].params)

    def logpdf(self, x) -> np.ndarray:
        """Log density (1/[x]) of the fit at ``x >= xmin``."""
        return np.asarray(_FAM[self.family].logpdf(np.asarray(x, float), self._values, self.xmin))

    def pdf(self, x) -> np.ndarray:
        """Density (1/[x]) of the fit, normalised on ``[xmin, inf)``."""
        return np.exp(self.logpdf(x))

    def sf(self, x) -> np.ndarray:
        """Survival function ``P(X > x | X >= xmin)``."""
        return np.exp(_FAM[self.family].logsf(np.asarray(x, float), self._values, self.xmin))

    def summary(self) -> str:
        ps = ", ".join(
            f"{k} = {v:.5g} [{self.ci[k][0]:.4g}, {self.ci[k][1]:.4g}]"
            for k, v in self.params.items()
        )
        return (
            f"{self.family:<22s} {ps}; logL = {self.loglik:.2f}, KS D = {self.ks:.4f} "
            f"(n_tail = {self.n_tail}, xmin = {self.xmin:.4g}, {int(self.level * 100)}% "
            f"CI: {self.ci_method})"
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "family": self.family,
            "params": {k: _f(v) for k, v in self.params.items()},
            "ci": {k: [_f(a), _f(b)] for k, (a, b) in self.ci.items()},
            "ci_method": self.ci_method,
            "level": _f(self.level),
            "xmin": self.xmin,
            "n_tail": self.n_tail,
            "loglik": self.loglik,
            "ks": self.ks,
        }


@dataclass(frozen=True)
class XminScan:
    """Result of the minimum-KS threshold scan.

    Attributes
    ----------
    xmin : float, unit of the data
    ks : float
        KS distance of the scan family at ``xmin`` (the minimum over candidates).
    family : str
        Family whose closed-form MLE is fitted at every candidate.
    n_tail : int
    n_candidates : int
        Distinct data values tried as xmin.
    n_exact : int
        Candidates whose KS distance had to be computed exactly (the rest were ruled
        out by a lower bound).
    param : float
        Scan-family parameter at ``xmin`` (alpha or lam).
    """

    xmin: float
    ks: float
    family: str
    n_tail: int
    n_candidates: int
    n_exact: int
    param: float

    def summary(self) -> str:
        return (
            f"xmin = {self.xmin:.5g} by minimum KS distance of the {self.family} fit "
            f"(D = {self.ks:.4f}, n_tail = {self.n_tail}, {self.n_candidates} candidates, "
            f"{self.n_exact} evaluated exactly)"
        )

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class LikelihoodRatio:
    """Likelihood-ratio comparison of two fits on the same tail data.

    Attributes
    ----------
    first, second : str
        Families compared; ``R > 0`` favours ``first``.
    R : float
        Log-likelihood ratio ``sum(log p1 - log p2)``.
    statistic : float
        Vuong's normalised ``R / (sqrt(n) s)`` (non-nested) or Wilks' ``2 |R|``
        (nested, oriented larger minus smaller model).
    p : float
        Non-nested: two-sided ``2 Phi(-|z|)``, small p means the sign of R is
        significant. Nested: p of the smaller model against the larger one
        (chi2(1), or the chi-bar-square 50:50 mixture when on the boundary).
    method : str
        ``"vuong"``, ``"wilks"`` or ``"wilks-boundary"``.
    nested : str or None
        Name of the smaller (nested) family, or None.
    n : int
    """

    first: str
    second: str
    R: float
    statistic: float
    p: float
    method: str
    nested: str | None
    n: int

    def preferred(self, level: float = 0.05) -> str | None:
        """Family favoured at significance ``level``, or None if undecided.

        Nested: the larger family if the smaller one is rejected, else the smaller
        (parsimony). Non-nested: the family with higher likelihood if p < level.
        """
        if self.nested is not None:
            larger = self.second if self.nested == self.first else self.first
            return larger if self.p < level else self.nested
        if self.p < level:
            return self.first if self.R > 0 else self.second
        return None

    def summary(self) -> str:
        stat = "z" if self.method == "vuong" else "2 dlogL"
        pref = self.preferred()
        return (
            f"{self.first} vs {self.second}: R = {self.R:+.3f}, {stat} = "
            f"{self.statistic:.3f}, p = {self.p:.3g} ({self.method}) -> "
            f"{pref if pref else 'undecided'}"
        )

    def to_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["preferred"] = self.preferred()
        return d


@dataclass(frozen=True)
class GoodnessOfFit:
    """CSN semi-parametric bootstrap goodness-of-fit test.

    Attributes
    ----------
    family : str
    ks : float
        Observed KS distance.
    p : float
        Fraction of synthetic data sets whose KS distance is >= the observed one.
    n_boot : int
    xmin_scanned : bool
        Whether each synthetic set re-ran the xmin scan (CSN) or used a fixed xmin.
    seed_entropy : int or None
        Entropy of the generator used, for reproducibility.
    ks_boot : ndarray of float64
    """

    family: str
    ks: float
    p: float
    n_boot: int
    xmin_scanned: bool
    seed_entropy: int | None
    ks_boot: np.ndarray = field(repr=False)

    def summary(self) -> str:
        how = "xmin re-scanned" if self.xmin_scanned else "xmin fixed"
        return (
            f"goodness of fit ({self.family}): KS D = {self.ks:.4f}, bootstrap p = "
            f"{self.p:.3f} ({self.n_boot} resamples, {how}); p < 0.1 rules the family out"
        )

    def to_dict(self) -> dict[str, Any]:
        d = {k: v for k, v in self.__dict__.items() if k != "ks_boot"}
        d["ks_boot_quantiles"] = [_f(q) for q in np.quantile(self.ks_boot, [0.5, 0.9, 0.99])]
        return d


@dataclass(frozen=True)
class WeakForceExponent:
    """Exponent ``theta`` of ``P(f) ~ f**theta`` for ``lower <= f < upper``.

    Attributes
    ----------
    theta : float
    ci : (float, float)
    level : float
    lower, upper : float
        Fitted range, unit of the data.
    n : int
        Points in the range.
    method : str
    """

    theta: float
    ci: tuple[float, float]
    level: float
    lower: float
    upper: float
    n: int
    method: str

    def summary(self) -> str:
        return (
            f"weak forces: P(f) ~ f^theta with theta = {self.theta:.3f} "
            f"[{self.ci[0]:.3f}, {self.ci[1]:.3f}] ({int(self.level * 100)}% CI, "
            f"{self.method}) on [{self.lower:.3g}, {self.upper:.3g}), n = {self.n}"
        )

    def to_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["ci"] = list(self.ci)
        return d


@dataclass(frozen=True)
class TailAnalysis:
    """Every fit and comparison of one force sample.

    Attributes
    ----------
    data : (n,) ndarray of float64
        Sorted, possibly normalised, data (read-only copy).
    mean_force : float
        ``<f>`` of the raw data, N (or the unit of the input).
    normalised : bool
        Whether ``data`` is ``f/<f>`` (then xmin and the parameters are in units of
        ``<f>``).
    xmin : float
    scan : XminScan or None
    fits : mapping family -> TailFit
    comparisons : tuple of LikelihoodRatio
    gof : GoodnessOfFit or None
    weak : WeakForceExponent or None
    skipped : mapping family -> str
        Families left out and why (a Gaussian or lognormal fit that went to its
        exponential or power-law limit is represented by that nested family).
    """

    data: np.ndarray = field(repr=False)
    mean_force: float
    normalised: bool
    xmin: float
    scan: XminScan | None
    fits: Mapping[str, TailFit]
    comparisons: tuple[LikelihoodRatio, ...]
    gof: GoodnessOfFit | None
    weak: WeakForceExponent | None
    skipped: Mapping[str, str] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.data.size)

    @property
    def n_tail(self) -> int:
        return int(np.count_nonzero(self.data >= self.xmin))

    def comparison(self, a: str, b: str) -> LikelihoodRatio:
        """The comparison of families ``a`` and ``b`` (oriented ``a`` vs ``b``)."""
        for c in self.comparisons:
            if (c.first, c.second) == (a, b):
                return c
            if (c.first, c.second) == (b, a):
                return LikelihoodRatio(
                    a,
                    b,
                    -c.R,
                    c.statistic if c.nested else -c.statistic,
                    c.p,
                    c.method,
                    c.nested,
                    c.n,
                )
        raise InputError(f"no comparison of {a!r} with {b!r} in this analysis")

    def best(self, level: float = 0.05) -> str:
        """The preferred family at significance ``level``.

        Among the families no other family beats significantly (non-nested pairs by
        Vuong's test; nested pairs by the nested test, which keeps the smaller family
        unless it is rejected), those with the fewest parameters, and of these the
        one with the highest log-likelihood. If every family is beaten (cyclic
        preferences), the highest log-likelihood overall.
        """
        names = list(self.fits)
        unbeaten = []
        for a in names:
            beaten = False
            for b in names:
                if a != b and self.comparison(a, b).preferred(level) == b:
                    beaten = True
            if not beaten:
                unbeaten.append(a)
        pool = unbeaten or names
        k = min(len(_FAM[a].params) for a in pool)
        pool_k = [a for a in pool if len(_FAM[a].params) == k] if unbeaten else pool
        return max(pool_k, key=lambda a: self.fits[a].loglik)

    def summary(self) -> str:
        unit = "<f>" if self.normalised else "data units"
        lines = [
            f"Force-distribution tail: n = {self.n}, <f> = {self.mean_force:.5g}, "
            f"xmin = {self.xmin:.5g} ({unit}), n_tail = {self.n_tail}",
        ]
        if self.scan is not None:
            lines.append("  " + self.scan.summary())
        lines.append("fits:")
        lines += ["  " + f.summary() for f in self.fits.values()]
        lines.append("likelihood ratios (R > 0 favours the first):")
        lines += ["  " + c.summary() for c in self.comparisons]
        if self.gof is not None:
            lines.append(self.gof.summary())
        if self.weak is not None:
            lines.append(self.weak.summary())
        for k, why in self.skipped.items():
            lines.append(f"skipped {k}: {why}")
        lines.append(f"best family: {self.best()}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        return {
            "n": self.n,
            "mean_force": self.mean_force,
            "normalised": self.normalised,
            "xmin": self.xmin,
            "n_tail": self.n_tail,
            "scan": None if self.scan is None else self.scan.to_dict(),
            "fits": {k: v.to_dict() for k, v in self.fits.items()},
            "comparisons": [c.to_dict() for c in self.comparisons],
            "gof": None if self.gof is None else self.gof.to_dict(),
            "weak": None if self.weak is None else self.weak.to_dict(),
            "skipped": dict(self.skipped),
            "best": self.best(),
        }


# ====================================================================================
# KS distances and the xmin scan
# ====================================================================================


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
    first, last = _tie_bounds(xs)
    cand = np.flatnonzero(np.r_[True, xs[1:] != xs[:-1]])
    cand = cand[(n - cand >= min_tail) & (xs[cand] < xs[-1])]
    if xmin_range is not None:
        lo, hi = float(xmin_range[0]), float(xmin_range[1])
        cand = cand[(xs[cand] >= lo) & (xs[cand] <= hi)]
    if cand.size == 0:
        raise DegenerateDataError(
            f"no xmin candidate leaves >= {min_tail} points in the tail (n = {n})"
        )
    par = _scan_params(xs, cand, family)

    def lower_bounds(idx, npts):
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
            f = _scan_cdf(xs[cols], xs[k], par[ii][:, None], family)
            dev = np.maximum((last[cols] - k + 1) / m - f, f - (first[cols] - k) / m)
            am = dev.argmax(axis=1)
            out[a : a + chunk] = dev[np.arange(ii.size), am]
            where[a : a + chunk] = np.take_along_axis(cols, am[:, None], axis=1)[:, 0]
        return out, where, step

    def dev_range(i, lo, hi):
        k = cand[i]
        m = n - k
        f = _scan_cdf(xs[lo:hi], xs[k], par[i], family)
        return max(
            float(((last[lo:hi] - k + 1) / m - f).max()), float((f - (first[lo:hi] - k) / m).max())
        )

    def exact(i, bound):
        # exact D, abandoned (returning a value > bound) as soon as it cannot beat
        # bound; the neighbourhood of the coarse maximum is tried first
        k = cand[i]
        c, st = int(at[i]), int(steps[i])
        d = dev_range(i, max(k, c - st), min(n, c + st + 1))
        if d > bound:
            return d
        for lo in range(k, n, 8192):
            d = max(d, dev_range(i, lo, min(n, lo + 8192)))
            if d > bound:
                break
        return d

    n_exact = 0
    idx = np.arange(cand.size)
    lb, at, st0 = lower_bounds(idx, 64)
    steps = np.full(cand.size, st0)
    best_i = int(np.argmin(lb))
    best = exact(best_i, np.inf)
    n_exact += 1
    for npts in (1024, None):
        idx = idx[lb[idx] < best]
        if npts is not None:
            if idx.size and n > 2 * npts:
                lb[idx], at[idx], steps[idx] = lower_bounds(idx, npts)
            continue
        for i in idx[np.argsort(lb[idx], kind="stable")]:
            if lb[i] >= best:
                break
            if i == best_i:
                continue
            d = exact(i, best)
            n_exact += 1
            if d < best or (d == best and i < best_i):
                best, best_i = d, int(i)
    k = cand[best_i]
    p = float(par[best_i]) + (1.0 if family == "power_law" else 0.0)
    return XminScan(
        xmin=float(xs[k]),
        ks=best,
        family=family,
        n_tail=int(n - k),
        n_candidates=int(cand.size),
        n_exact=n_exact,
        param=p,
    )


# ====================================================================================
# fitting and comparing
# ====================================================================================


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


def fit_family(
    x,
    family: str,
    xmin: float | None = None,
    *,
    level: float | None = 0.95,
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
    level : float or None
        Confidence level of the parameter intervals; None skips them.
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
    return _fit_sorted_tail(tail, family, xmin, level)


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


# ====================================================================================
# goodness of fit, weak forces, sampling
# ====================================================================================


def sample_family(family: str, params, n: int, xmin: float, *, rng=None) -> np.ndarray:
    """Draw ``n`` values from a family above ``xmin`` (seeded synthetic data).

    Parameters
    ----------
    family : str
        One of :data:`FAMILIES`.
    params : mapping or sequence of float
        Parameters by name, or in the order of the table in the module docstring
        (units of ``xmin``; lognormal ``mu``, ``sigma`` of ``log x``).
    n : int
    xmin : float, any unit
    rng : int, Generator or None

    Returns
    -------
    (n,) ndarray of float64, unit of ``xmin``
    """
    rng = np.random.default_rng(rng)
    fam = _FAM[_check_family(family)]
    if isinstance(params, Mapping):
        params = tuple(float(params[k]) for k in fam.params)
    return np.asarray(
        fam.sample(int(n), tuple(map(float, params)), float(xmin), rng), dtype=np.float64
    )


def goodness_of_fit(
    x,
    family: str = "power_law",
    xmin: float | str = "ks",
    *,
    n_boot: int = 1000,
    scan_family: str = "power_law",
    min_tail: int = 50,
    rng=None,
) -> GoodnessOfFit:
    """CSN semi-parametric bootstrap goodness-of-fit test (CSN section 4.1).

    Each synthetic data set has ``n`` points: with probability ``n_tail/n`` a point is
    drawn from the fitted tail, otherwise uniformly from the observed values below
    xmin. If ``xmin == "ks"`` each synthetic set repeats the whole procedure (xmin
    scan with ``scan_family``, then the fit), as CSN require; with a fixed xmin only
    the fit is repeated. ``p`` is the fraction of synthetic KS distances at least as
    large as the observed one; CSN rule the family out when p < 0.1.

    Parameters
    ----------
    x : (n,) array_like of float64, any unit
        Positive data; not modified.
    family : str
        Family tested, one of :data:`FAMILIES`.
    xmin : float or "ks"
        Fixed threshold (unit of ``x``) or the minimum-KS scan.
    n_boot : int
        Synthetic data sets.
    scan_family : {"power_law", "exponential"}
        Family of the xmin scan when ``xmin == "ks"``.
    min_tail : int
        Fewest tail points in the scan.
    rng : int, Generator or None

    Returns
    -------
    GoodnessOfFit
    """
    rng = np.random.default_rng(rng)
    xs = _as_positive(x)
    _check_family(family)
    n_boot = int(n_boot)
    if n_boot < 1:
        raise InputError(f"n_boot must be >= 1, got {n_boot}")
    scanned = isinstance(xmin, str)
    if scanned and xmin != "ks":
        raise InputError(f"xmin must be a number or 'ks', got {xmin!r}")

    def run(data):
        if scanned:
            xm = find_xmin(data, scan_family, min_tail=min_tail).xmin
        else:
            xm = float(xmin)
        tail = data[np.searchsorted(data, xm, side="left") :]
        fam = _FAM[family]
        try:
            p = fam.fit(tail, xm)
        except DegenerateDataError:
            p = (math.nan, math.inf)  # stretched exponential at beta -> 0
        if not all(math.isfinite(v) for v in p):
            # a synthetic fit at its limit: the distance is that of the limit family
            lim = _FAM[_LIMIT_OF[family]]
            return _ks(tail, lim.logsf(tail, lim.fit(tail, xm), xm)), p, xm, tail.size
        return _ks(tail, fam.logsf(tail, p, xm)), p, xm, tail.size

    with np.errstate(all="ignore"):
        d0, p0, xm0, nt = run(xs)
    if not all(math.isfinite(v) for v in p0):
        raise DegenerateDataError(
            f"the {family} fit of the data is at its {_LIMIT_OF[family]} limit; "
            f"test the {_LIMIT_OF[family]} instead"
        )
    n = xs.size
    body = xs[: n - nt]
    ks_boot = np.empty(n_boot)
    for b in range(n_boot):
        n_t = int(rng.binomial(n, nt / n)) if body.size else n
        n_t = max(n_t, MIN_TAIL)
        syn = np.concatenate(
            [
                _FAM[family].sample(n_t, p0, xm0, rng),
                rng.choice(body, n - n_t) if body.size and n > n_t else np.empty(0),
            ]
        )
        syn.sort()
        try:
            with np.errstate(all="ignore"):
                ks_boot[b] = run(syn)[0]
        except (DegenerateDataError, ValueError, FloatingPointError):
            ks_boot[b] = np.inf  # a failed synthetic fit counts as "worse than observed"
    p = float(np.mean(ks_boot >= d0))
    ent = rng.bit_generator.seed_seq.entropy if hasattr(rng.bit_generator, "seed_seq") else None
    return GoodnessOfFit(
        family=family,
        ks=float(d0),
        p=p,
        n_boot=n_boot,
        xmin_scanned=scanned,
        seed_entropy=int(ent) if isinstance(ent, int) else None,
        ks_boot=_ro(ks_boot),
    )


def weak_force_exponent(
    x,
    upper: float | None = None,
    lower: float = 0.0,
    *,
    level: float = 0.95,
    min_points: int = MIN_TAIL,
) -> WeakForceExponent:
    """Exponent ``theta`` of ``P(f) ~ f**theta`` in the weak-force range.

    The density is modelled as ``(theta+1) f**theta / (upper**(theta+1) -
    lower**(theta+1))`` on ``[lower, upper)`` (default ``upper = <f>``, ``lower = 0``).
    With ``lower = 0`` the MLE is ``theta = -1 - n / sum log(f/upper)`` and the CI is
    exact, since ``(theta+1) * sum log(upper/f) ~ Gamma(n, 1)``; with ``lower > 0``
    the MLE and a profile-likelihood CI are computed numerically. If ``P(f)`` is not
    a pure power law on the range (e.g. ``4 v exp(-2 v)`` of the q-model, whose
    exponent at 0 is 1), ``theta`` is the effective exponent of the range: choose a
    smaller ``upper`` to probe ``f -> 0``.

    Parameters
    ----------
    x : (n,) array_like of float64, any unit
        Positive forces (e.g. ``f/<f>``); not modified.
    upper : float, optional
        Upper end of the range, unit of ``x`` (default the mean of ``x``).
    lower : float
        Lower end, unit of ``x``.
    level : float
        Confidence level.
    min_points : int

    Returns
    -------
    WeakForceExponent

    Examples
    --------
    >>> import numpy as np
    >>> from forcenet.tails import weak_force_exponent
    >>> f = np.random.default_rng(0).random(4000) ** 0.5   # P(f) = 2 f on (0, 1)
    >>> w = weak_force_exponent(f, upper=1.0)
    >>> bool(w.ci[0] < 1.0 < w.ci[1])
    True
    """
    xs = _as_positive(x)
    up = float(np.mean(xs)) if upper is None else float(upper)
    lo = float(lower)
    if not (0 <= lo < up):
        raise InputError(f"need 0 <= lower < upper, got lower = {lo:g}, upper = {up:g}")
    sel = xs[(xs >= lo) & (xs < up)]
    if sel.size < min_points:
        raise DegenerateDataError(
            f"only {sel.size} value(s) in [{lo:g}, {up:g}); expected at least {min_points}"
        )
    t = float(np.sum(np.log(up / sel)))
    n = sel.size
    if lo == 0.0:
        theta = n / t - 1.0
        q = stats.gamma.ppf([(1 - level) / 2, (1 + level) / 2], n)
        return WeakForceExponent(
            theta,
            (float(q[0] / t - 1), float(q[1] / t - 1)),
            level,
            lo,
            up,
            n,
            "exact (Gamma pivot)",
        )
    c = lo / up
    sl = float(np.sum(np.log(sel / up)))

    def nll(p):
        b = p[0] + 1.0  # theta + 1
        if abs(b) < 1e-12:
            lz = math.log(-math.log(c))
        elif b > 0:
            lz = math.log(-math.expm1(b * math.log(c)) / b)
        else:
            lz = b * math.log(c) + math.log(-math.expm1(-b * math.log(c)) / -b)
        return -(p[0] * sl - n * lz)

    r = optimize.minimize_scalar(
        lambda th: nll([th]), bounds=(-50, 50), method="bounded", options={"xatol": 1e-10}
    )
    (ci,), _ = _profile_ci(nll, np.array([r.x]), level, [(-np.inf, np.inf)])
    return WeakForceExponent(float(r.x), ci, level, lo, up, n, "profile likelihood")


def q_model(
    width: int = 1024,
    depth: int = 512,
    *,
    n_neighbors: int = 2,
    rng=None,
    weight: float = 1.0,
    all_layers: bool = False,
) -> np.ndarray:
    """Scalar q-model of Coppersmith, Liu, Majumdar, Narayan & Witten (1996).

    Sites on a periodic lattice of ``width`` columns and ``depth`` layers; each site
    carries its own ``weight`` plus what it receives, and passes the total to its
    ``n_neighbors`` neighbours in the layer below in fractions ``q`` drawn uniformly
    on the simplex (Dirichlet(1, ..., 1)). Returns the loads of the last layer
    (``(width,)``, or ``(depth, width)`` with ``all_layers``), unit of ``weight``.
    The mean load at depth ``d`` is ``d * weight``; for uniform q the load divided by
    its mean tends to ``Gamma(N, 1/N)``: ``P(v) = N**N v**(N-1) exp(-N v)/(N-1)!``,
    so the weak-force exponent is ``N - 1`` and the tail exponential.

    Parameters
    ----------
    width : int
        Columns (periodic).
    depth : int
        Layers; the loads of layer ``depth`` are returned.
    n_neighbors : int
        Sites below that each site feeds (N >= 2).
    rng : int, Generator or None
    weight : float, N
        Weight of each grain.
    all_layers : bool

    Returns
    -------
    (width,) or (depth, width) ndarray of float64, N

    Examples
    --------
    >>> from forcenet.tails import q_model
    >>> w = q_model(256, 50, rng=1)
    >>> float(w.mean())   # the mean load at depth d is d * weight
    50.0
    """
    rng = np.random.default_rng(rng)
    width, depth, k = int(width), int(depth), int(n_neighbors)
    if width < k or depth < 1 or k < 2:
        raise InputError(
            f"q_model needs width >= n_neighbors >= 2 and depth >= 1; "
            f"got width={width}, depth={depth}, n_neighbors={k}"
        )
    w = np.full(width, float(weight))
    layers = [w.copy()] if all_layers else None
    offs = np.arange(k) - (k - 1) // 2
    cols = np.arange(width)
    for _ in range(depth - 1):
        q = rng.dirichlet(np.ones(k), size=width)  # (width, k): fractions passed down
        nxt = np.full(width, float(weight))
        for c, o in enumerate(offs):
            # each target column receives from exactly one source per offset
            nxt[(cols + o) % width] += q[:, c] * w
        w = nxt
        if all_layers:
            layers.append(w.copy())
    return np.stack(layers) if all_layers else w


# ====================================================================================
# the whole analysis
# ====================================================================================


def analyze_tails(
    forces,
    *,
    xmin: float | str = "ks",
    normalise: bool = True,
    families=FAMILIES,
    scan_family: str = "power_law",
    min_tail: int = 50,
    level: float = 0.95,
    n_boot: int = 0,
    gof_family: str | None = None,
    weak: bool = True,
    rng=None,
) -> TailAnalysis:
    """Fit, compare and test every tail family on one force sample.

    Parameters
    ----------
    forces : (n,) array_like of float64, N
        Contact-force magnitudes; zeros are dropped (they carry no tail information
        and break the log-likelihoods). Not modified.
    xmin : float or "ks"
        Threshold in the units of the analysed data (``<f>`` if ``normalise``), or
        "ks" for the minimum-KS scan with ``scan_family``.
    normalise : bool
        Analyse ``f/<f>`` (the granular convention) instead of raw f.
    families : sequence of str
    level : float
        Confidence level of the parameter CIs.
    n_boot : int
        Resamples of the bootstrap goodness-of-fit test of ``gof_family`` (default
        the best family); 0 skips it.
    weak : bool
        Also fit the weak-force exponent on ``f < <f>``.
    rng : int, Generator or None

    Returns
    -------
    TailAnalysis
    """
    rng = np.random.default_rng(rng)
    f = np.array(forces, dtype=np.float64, copy=True).ravel()
    if f.size and np.all(np.isfinite(f)):
        f = f[f != 0]
    xs = _as_positive(f, "forces")
    mean = float(np.mean(xs))
    if normalise:
        xs = _ro(xs / mean)
    scan = None
    if isinstance(xmin, str):
        if xmin != "ks":
            raise InputError(f"xmin must be a number or 'ks', got {xmin!r}")
        scan = find_xmin(xs, scan_family, min_tail=min_tail)
        xm = scan.xmin
    else:
        xm = float(xmin)
    tail = _tail_of(xs, xm, MIN_TAIL)
    fits: dict[str, TailFit] = {}
    skipped: dict[str, str] = {}
    for fam in families:
        try:
            fits[_check_family(fam)] = _fit_sorted_tail(tail, fam, xm, level)
        except DegenerateDataError as exc:  # at its limit: the nested family represents it
            skipped[fam] = str(exc)
    names = list(fits)
    comps = []
    lp = {k: v.logpdf(tail) for k, v in fits.items()}
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            comps.append(_lr(a, b, lp[a], lp[b]))
    res = TailAnalysis(
        data=_ro(xs),
        mean_force=mean,
        normalised=bool(normalise),
        xmin=xm,
        scan=scan,
        fits=MappingProxyType(fits),
        comparisons=tuple(comps),
        gof=None,
        weak=None,
    )
    gof = None
    if n_boot:
        gfam = gof_family or res.best()
        gof = goodness_of_fit(
            xs,
            gfam,
            "ks" if scan is not None else xm,
            n_boot=n_boot,
            scan_family=scan_family,
            min_tail=min_tail,
            rng=rng,
        )
    wk = None
    if weak:
        try:
            wk = weak_force_exponent(xs, upper=float(np.mean(xs)))
        except DegenerateDataError:
            wk = None
    return TailAnalysis(
        data=res.data,
        mean_force=mean,
        normalised=bool(normalise),
        xmin=xm,
        scan=scan,
        fits=res.fits,
        comparisons=res.comparisons,
        gof=gof,
        weak=wk,
        skipped=MappingProxyType(skipped),
    )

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

# (smaller, larger) -> "interior" | "boundary": the smaller family is the larger one
# with one parameter fixed, inside its parameter space or on its boundary.
NESTED: dict[tuple[str, str], str] = {
    ("exponential", "truncated_power_law"): "interior",  # alpha = 0
    ("power_law", "truncated_power_law"): "boundary",  # lam = 0
    ("exponential", "stretched_exponential"): "interior",  # beta = 1
    ("exponential", "gaussian"): "boundary",  # 1/sigma**2 -> 0 at fixed mu/sigma**2
    ("power_law", "lognormal"): "boundary",  # 1/sigma**2 -> 0 at fixed mu/sigma**2
}

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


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
# special functions
# ====================================================================================


def _gl_rule(order: int = 24, panels: int = 6):
    """Composite Gauss-Legendre nodes and log-weights on [0, 1]."""
    t, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, 1.0, panels + 1)
    half, mid = 0.5 * np.diff(edges), 0.5 * (edges[1:] + edges[:-1])
    return (mid[:, None] + half[:, None] * t).ravel(), np.log((half[:, None] * w).ravel())


_GL_NODES, _GL_LOGW = _gl_rule()


def _lse(a):
    """logsumexp over the last axis (scipy's is slow for small arrays)."""
    m = a.max(axis=-1, keepdims=True)
    return (m + np.log(np.exp(a - m).sum(axis=-1, keepdims=True)))[..., 0]


def _tpl_quad(alpha: float, u):
    """Nodes and log-weights for ``E_alpha(u) = int_1^inf t**-alpha exp(-u t) dt``.

    With ``t = exp(y)`` the integrand ``exp(-(alpha-1) y - u e^y)`` is log-concave and
    single-peaked; it is integrated by composite Gauss-Legendre on ``[0, Y]`` with
    ``Y`` where it has fallen by ``exp(-45)`` from its peak (this is the generalised
    exponential integral, i.e. ``u**(alpha-1) Gamma(1-alpha, u)``, valid for any real
    ``alpha`` including the negative incomplete-gamma shapes scipy does not cover).
    Returns ``y`` (..., K) and ``logw`` (..., K) such that ``E = sum exp(logw)``.
    """
    u = np.asarray(u, dtype=np.float64)
    a1 = alpha - 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # peak y0 of g(y) = -a1 y - u e^y on y >= 0, and c = u e^y0
        y0 = np.where(u < -a1, np.log(np.maximum(-a1, 1e-300) / np.maximum(u, 1e-300)), 0.0)
        c = u * np.exp(y0)
        slope = c + a1  # -g'(y0) >= 0
        # drop g(y0) - g(y0 + d) >= slope d + c d^2/2 and >= c (e^d - 1) - max(-a1, 0) d
        d_quad = 90.0 / (slope + np.sqrt(slope * slope + 90.0 * c))
        d_log = np.log(90.0 / c + 4.0) if a1 <= 0 else np.log1p(45.0 / c)
        d = np.minimum(d_quad, d_log)
        if a1 > 0:
            d = np.minimum(d, 45.0 / a1)
        ymax = y0 + d
    ymax = ymax[..., None]
    y = ymax * _GL_NODES
    logw = np.log(ymax) + _GL_LOGW - a1 * y - u[..., None] * np.exp(y)
    return y, logw


def _log_expint_scalar(alpha: float, u: float) -> float:
    """Scalar fast path of :func:`_log_expint` (same nodes and range rule)."""
    a1 = alpha - 1.0
    y0 = math.log(-a1 / u) if u < -a1 else 0.0
    c = u * math.exp(y0)
    slope = c + a1
    d = min(
        90.0 / (slope + math.sqrt(slope * slope + 90.0 * c)),
        math.log(90.0 / c + 4.0) if a1 <= 0 else math.log1p(45.0 / c),
    )
    if a1 > 0:
        d = min(d, 45.0 / a1)
    ymax = y0 + d
    y = ymax * _GL_NODES
    lw = _GL_LOGW - a1 * y - u * np.exp(y)
    m = float(lw.max())
    return math.log(ymax) + m + math.log(float(np.exp(lw - m).sum()))


def _log_expint(alpha: float, u) -> np.ndarray:
    """log of the generalised exponential integral ``E_alpha(u)``, ``u > 0``."""
    _, logw = _tpl_quad(alpha, u)
    return _lse(logw)


def _log_normal_sf_std(a):
    """``log Q(a) + a**2/2`` for the standard normal survival Q, stable for all a."""
    a = np.asarray(a, dtype=np.float64)
    with np.errstate(over="ignore"):
        pos = np.log(0.5 * special.erfcx(np.maximum(a, 0) / math.sqrt(2.0)))
    neg = 0.5 * a * a + special.log_ndtr(-np.minimum(a, 0))
    return np.where(a > 0, pos, neg)


def _mills(a):
    """Inverse Mills ratio ``phi(a)/Q(a)`` of the standard normal."""
    return np.exp(-_LOG_SQRT_2PI - _log_normal_sf_std(a))


# ====================================================================================
# numerical helpers
# ====================================================================================


def _newton_max(fgh, t0, lower=None, upper=None, maxiter=200):
    """Maximise a concave 2-parameter objective with a projected, damped Newton method.

    ``fgh(t)`` returns ``(value, gradient, hessian)`` with value ``-inf`` outside the
    domain. ``lower``/``upper`` are per-coordinate bounds (None for free).
    """
    t = np.array(t0, dtype=np.float64)
    lo = np.array([-np.inf if b is None else b for b in (lower or (None, None))])
    hi = np.array([np.inf if b is None else b for b in (upper or (None, None))])
    v, g, h = fgh(t)
    if not np.isfinite(v):
        raise DegenerateDataError("tail fit: the starting point is outside the domain")
    for _ in range(maxiter):
        free = np.ones(2, dtype=bool)
        free &= ~((t <= lo) & (g < 0))
        free &= ~((t >= hi) & (g > 0))
        step = np.zeros(2)
        if free.any():
            hf = h[np.ix_(free, free)]
            try:
                sf = -np.linalg.solve(hf, g[free])
            except np.linalg.LinAlgError:
                sf = g[free] / max(1.0, float(np.abs(g[free]).max()))
            if float(g[free] @ sf) <= 0:  # not an ascent direction: fall back to gradient
                sf = g[free] / max(1.0, float(np.abs(np.diag(hf)).max()))
            step[free] = sf
        dec = float(g @ step)
        if dec < 1e-11 * max(1.0, abs(v)):
            break
        s = 1.0
        while s > 1e-14:
            tn = np.clip(t + s * step, lo, hi)
            vn, gn, hn = fgh(tn)
            if np.isfinite(vn) and vn >= v + 1e-4 * s * float(g @ (tn - t)) - 1e-13 * abs(v):
                break
            s *= 0.5
        else:
            break
        if vn - v < 1e-13 * max(1.0, abs(v)) and s < 1.0:
            t, v, g, h = tn, vn, gn, hn
            break
        t, v, g, h = tn, vn, gn, hn
    return t, v


def _profile_ci(nll, theta, level, domain):
    """Profile-likelihood intervals of each coordinate of a 1- or 2-parameter nll.

    ``domain`` lists (lo, hi) per coordinate. The interval of coordinate i is where
    ``min_others nll <= nll_hat + chi2_1(level)/2``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    k = theta.size
    f0 = nll(theta)
    crit = 0.5 * stats.chi2.ppf(level, 1)
    cov = _num_cov(nll, theta, domain)
    out = []
    for i in range(k):
        se = math.sqrt(cov[i, i])
        j = 1 - i if k == 2 else None

        def prof(v, i=i, j=j):
            t = theta.copy()
            t[i] = v
            if j is None:
                return nll(t) - f0 - crit
            slope = cov[i, j] / cov[i, i]
            csd = math.sqrt(max(cov[j, j] - cov[i, j] ** 2 / cov[i, i], 1e-300))
            centre = theta[j] + slope * (v - theta[i])
            lo = max(domain[j][0], centre - 12 * csd)
            hi = min(domain[j][1], centre + 12 * csd)
            if not hi > lo:  # the linear guess left the domain: search next to its edge
                lo = domain[j][0] if np.isfinite(domain[j][0]) else domain[j][1] - 24 * csd
                hi = lo + 24 * csd

            def inner(w):
                t[j] = w
                val = nll(t)
                return val if np.isfinite(val) else 1e300

            r = optimize.minimize_scalar(
                inner, bounds=(lo, hi), method="bounded", options={"xatol": 1e-5 * csd}
            )
            return r.fun - f0 - crit

        ends = []
        for sign in (-1.0, 1.0):
            bound = domain[i][0] if sign < 0 else domain[i][1]
            a, b, hit = theta[i], None, False
            for mult in (1.5, 3.0, 6.0, 12.0, 30.0):
                cand = theta[i] + sign * mult * se
                if (sign < 0 and cand <= bound) or (sign > 0 and cand >= bound):
                    cand = bound
                    val = prof(cand) if np.isfinite(cand) else -1.0
                    if not np.isfinite(val) or val <= 0:
                        hit = True
                        break
                    b = cand
                    break
                if prof(cand) > 0:
                    b = cand
                    break
                a = cand
            if hit or b is None:
                ends.append(bound if hit else (np.inf * sign))
                continue
            if a != theta[i] and prof(a) > 0:  # inner search imprecise: Wald end instead
                ends.append(theta[i] + sign * math.sqrt(2 * crit) * se)
                continue
            ends.append(optimize.brentq(prof, a, b, xtol=1e-10 * max(1.0, abs(theta[i]))))
        out.append((float(ends[0]), float(ends[1])))
    return out, cov


def _num_cov(nll, theta, domain):
    """Inverse of the finite-difference Hessian of ``nll`` at ``theta``.

    Only a scale for the profile search: coordinates on their lower bound use
    one-sided (forward) differences.
    """
    k = theta.size
    h = np.array([1e-4 * max(abs(t), 1e-3) for t in theta])
    fwd = np.array([theta[i] - h[i] < domain[i][0] for i in range(k)])

    def at(di, dj, i, j):
        t = theta.copy()
        t[i] += di * h[i]
        if j is not None:
            t[j] += dj * h[j]
        return nll(t)

    hess = np.empty((k, k))
    f0 = nll(theta)
    for i in range(k):
        if fwd[i]:
            hess[i, i] = (at(2, 0, i, None) - 2 * at(1, 0, i, None) + f0) / h[i] ** 2
        else:
            hess[i, i] = (at(1, 0, i, None) - 2 * f0 + at(-1, 0, i, None)) / h[i] ** 2
        for j in range(i + 1, k):
            si = (0, 1) if fwd[i] else (-1, 1)
            sj = (0, 1) if fwd[j] else (-1, 1)
            num = (
                at(si[1], sj[1], i, j)
                - at(si[1], sj[0], i, j)
                - at(si[0], sj[1], i, j)
                + at(si[0], sj[0], i, j)
            )
            hess[i, j] = hess[j, i] = num / ((si[1] - si[0]) * (sj[1] - sj[0]) * h[i] * h[j])
    try:
        cov = np.linalg.inv(hess)
    except np.linalg.LinAlgError:
        cov = np.diag(1.0 / np.maximum(np.abs(np.diag(hess)), 1e-300))
    if not (np.all(np.isfinite(cov)) and np.all(np.diag(cov) > 0)):
        cov = np.diag(1.0 / np.maximum(np.abs(np.diag(hess)), 1e-300))
    return cov


# ====================================================================================
# families
# ====================================================================================


class _Family:
    """One family on ``[xmin, inf)``: MLE, log-density, log-survival, sampler, CIs."""

    name = ""
    params: tuple[str, ...] = ()

    def fit(self, x, xmin):  # -> tuple of floats
        raise NotImplementedError

    def logpdf(self, x, p, xmin):
        raise NotImplementedError

    def logsf(self, x, p, xmin):
        raise NotImplementedError

    def sample(self, n, p, xmin, rng):
        raise NotImplementedError

    def nll_factory(self, x, xmin):
        """A fast negative log-likelihood of the parameter vector (for profiles)."""
        return lambda p: -float(np.sum(self.logpdf(x, tuple(p), xmin)))

    def domain(self, p):
        return [(-np.inf, np.inf)] * len(self.params)

    def ci(self, x, xmin, p, level):
        nll = self.nll_factory(x, xmin)
        ints, _ = _profile_ci(nll, np.array(p, dtype=np.float64), level, self.domain(p))
        return ints, "profile likelihood"


class _Exponential(_Family):
    name = "exponential"
    params = ("lam",)

    def fit(self, x, xmin):
        return (1.0 / float(np.mean(x - xmin)),)

    def logpdf(self, x, p, xmin):
        (lam,) = p
        return math.log(lam) - lam * (np.asarray(x) - xmin)

    def logsf(self, x, p, xmin):
        return -p[0] * (np.asarray(x) - xmin)

    def sample(self, n, p, xmin, rng):
        return xmin + stats.expon.rvs(scale=1.0 / p[0], size=n, random_state=rng)

    def ci(self, x, xmin, p, level):
        # Exact: lam * sum(x - xmin) ~ Gamma(n, 1).
        n, s = x.size, float(np.sum(x - xmin))
        q = stats.gamma.ppf([(1 - level) / 2, (1 + level) / 2], n)
        return [(float(q[0] / s), float(q[1] / s))], "exact (Gamma pivot)"


class _PowerLaw(_Family):
    name = "power_law"
    params = ("alpha",)

    def fit(self, x, xmin):
        # CSN Eq. 3.1: alpha = 1 + n / sum log(x/xmin)
        return (1.0 + x.size / float(np.sum(np.log(x / xmin))),)

    def logpdf(self, x, p, xmin):
        (alpha,) = p
        return math.log((alpha - 1.0) / xmin) - alpha * np.log(np.asarray(x) / xmin)

    def logsf(self, x, p, xmin):
        return (1.0 - p[0]) * np.log(np.asarray(x) / xmin)

    def sample(self, n, p, xmin, rng):
        return stats.pareto.rvs(p[0] - 1.0, scale=xmin, size=n, random_state=rng)

    def ci(self, x, xmin, p, level):
        # Exact: (alpha - 1) * sum log(x/xmin) ~ Gamma(n, 1).
        n, s = x.size, float(np.sum(np.log(x / xmin)))
        q = stats.gamma.ppf([(1 - level) / 2, (1 + level) / 2], n)
        return [(float(1 + q[0] / s), float(1 + q[1] / s))], "exact (Gamma pivot)"


class _TruncatedPowerLaw(_Family):
    """``p(x) = x**-alpha exp(-lam x) / Z``, ``Z = xmin**(1-alpha) E_alpha(lam xmin)``."""

    name = "truncated_power_law"
    params = ("alpha", "lam")

    @staticmethod
    def _stats(alpha, mu):
        """log Z, E[y], E[r], Cov[(y, r)] of ``r = x/xmin = e^y`` (density r^-a e^-mu r)."""
        y, logw = _tpl_quad(alpha, np.array([mu]))
        y, logw = y[0], logw[0]
        logz = float(_lse(logw))
        w = np.exp(logw - logz)
        r = np.exp(y)
        ey, er = float(w @ y), float(w @ r)
        vyy = float(w @ (y - ey) ** 2)
        vrr = float(w @ (r - er) ** 2)
        vyr = float(w @ ((y - ey) * (r - er)))
        return float(logz), ey, er, np.array([[vyy, vyr], [vyr, vrr]])

    @staticmethod
    def _logz(alpha, mu):
        if mu <= 0:
            return -math.log(alpha - 1.0) if alpha > 1 else math.inf
        return _log_expint_scalar(alpha, mu)

    def fit(self, x, xmin):
        r = x / xmin
        n = r.size
        sy, sr = float(np.sum(np.log(r))), float(np.sum(r))

        def fgh(t):
            alpha, mu = t
            if mu <= 0:  # the power-law edge is handled after the interior search
                return -np.inf, None, None
            logz, ey, er, cov = self._stats(alpha, mu)
            v = -alpha * sy - mu * sr - n * logz
            g = np.array([-sy + n * ey, -sr + n * er])
            return v, g, -n * cov

        mu0 = 1.0 / max(float(np.mean(r - 1.0)), 1e-12)
        t, _ = _newton_max(fgh, (0.0, mu0))
        # compare with the power-law edge, which Newton cannot approach from inside
        # when the maximum is there (gradient in mu is singular at mu = 0)
        alpha_pl = 1.0 + n / sy
        v_pl = -alpha_pl * sy - n * (-math.log(alpha_pl - 1.0))
        v_t = -t[0] * sy - t[1] * sr - n * self._logz(t[0], t[1])
        if v_pl >= v_t:
            return (float(alpha_pl), 0.0)
        return (float(t[0]), float(t[1] / xmin))

    def logpdf(self, x, p, xmin):
        alpha, lam = p
        r = np.asarray(x) / xmin
        logz = self._logz(alpha, lam * xmin)
        return -alpha * np.log(r) - lam * xmin * r - logz - math.log(xmin)

    def logsf(self, x, p, xmin):
        alpha, lam = p
        r = np.asarray(x, dtype=np.float64) / xmin
        mu = lam * xmin
        if mu <= 0:
            return (1.0 - alpha) * np.log(r)
        # S(x) = r**(1-alpha) E_alpha(mu r) / E_alpha(mu)
        out = np.empty_like(r)
        for lo in range(0, r.size, 4096):
            rr = r.ravel()[lo : lo + 4096]
            out.ravel()[lo : lo + 4096] = (1 - alpha) * np.log(rr) + _log_expint(alpha, mu * rr)
        return out - self._logz(alpha, mu)

    def nll_factory(self, x, xmin):
        r = x / xmin
        n, sy, sr = r.size, float(np.sum(np.log(r))), float(np.sum(r))
        c = n * math.log(xmin)

        def nll(p):
            alpha, lam = p
            mu = lam * xmin
            if mu < 0:
                return np.inf
            return alpha * sy + mu * sr + n * self._logz(alpha, mu) + c

        return nll

    def domain(self, p):
        return [(-np.inf, np.inf), (0.0, np.inf)]

    def sample(self, n, p, xmin, rng):
        alpha, lam = p
        mu = lam * xmin
        if mu <= 0:
            return _PowerLaw().sample(n, (alpha,), xmin, rng)
        logz = self._logz(alpha, mu)
        if alpha < 0:
            # Gamma(1 - alpha, rate lam) conditioned on x >= xmin, by inverse survival
            s = 1.0 - alpha
            q0 = special.gammaincc(s, mu)
            if q0 > 1e-290:
                u = rng.random(n)
                return special.gammainccinv(s, u * q0) / lam
        # rejection from an exponential (alpha >= 0) or a Pareto (alpha > 1) envelope
        acc_exp = math.exp(logz + mu) * mu if alpha >= 0 else 0.0
        acc_par = math.exp(logz + mu) * (alpha - 1.0) if alpha > 1 else 0.0
        if max(acc_exp, acc_par) < 1e-4:
            raise DegenerateDataError(
                f"cannot sample truncated_power_law(alpha={alpha:g}, lam={lam:g}) above "
                f"xmin={xmin:g}: rejection acceptance {max(acc_exp, acc_par):.1e}"
            )
        out = np.empty(0)
        while out.size < n:
            m = int(1.2 * (n - out.size) / max(acc_exp, acc_par)) + 16
            if acc_exp >= acc_par:
                r = 1.0 + rng.exponential(1.0 / mu, m)
                keep = rng.random(m) < r**-alpha
            else:
                r = (1.0 - rng.random(m)) ** (-1.0 / (alpha - 1.0))
                keep = rng.random(m) < np.exp(-mu * (r - 1.0))
            out = np.concatenate([out, xmin * r[keep]])
        return out[:n]


class _TruncNormalExpFamily:
    """Normal density on ``v >= 0``, natural parameters ``t = (mu/s2, -1/(2 s2))``.

    Shared by the Gaussian tail (``v = (x - xmin)/scale``) and the lognormal
    (``v = log(x/xmin)/scale``). ``t2 = 0`` is the exponential limit.
    """

    @staticmethod
    def logz(t1, t2):
        if t2 > 0:
            return math.inf
        if t2 == 0:
            return -math.log(-t1) if t1 < 0 else math.inf
        s = math.sqrt(-0.5 / t2)
        m = t1 * s * s
        a = -m / s
        return float(math.log(s) + _LOG_SQRT_2PI + _log_normal_sf_std(a))

    @classmethod
    def moments(cls, t1, t2):
        """E[v], E[v^2], Cov[(v, v^2)]."""
        if t2 == 0:
            lam = -t1
            e = [math.factorial(k) / lam**k for k in range(5)]
        else:
            s = math.sqrt(-0.5 / t2)
            m = t1 * s * s
            a = -m / s
            mr = float(_mills(a))
            z = [1.0, mr, 1.0 + a * mr, a * a * mr + 2 * mr, a**3 * mr + 3 * (1.0 + a * mr)]
            e = [
                sum(math.comb(k, i) * m ** (k - i) * s**i * z[i] for i in range(k + 1))
                for k in range(5)
            ]
        cov = np.array(
            [[e[2] - e[1] ** 2, e[3] - e[1] * e[2]], [e[3] - e[1] * e[2], e[4] - e[2] ** 2]]
        )
        return e[1], e[2], cov

    @classmethod
    def fit(cls, v):
        n = v.size
        s1, s2 = float(np.sum(v)), float(np.sum(v * v))

        def fgh(t):
            t1, t2 = t
            lz = cls.logz(t1, t2)
            if not math.isfinite(lz):
                return -np.inf, None, None
            e1, e2, cov = cls.moments(t1, t2)
            return t1 * s1 + t2 * s2 - n * lz, np.array([s1 - n * e1, s2 - n * e2]), -n * cov

        t, _ = _newton_max(fgh, (-n / s1, 0.0), upper=(None, 0.0))
        return float(t[0]), float(t[1])

    @classmethod
    def to_mu_sigma(cls, t1, t2):
        if t2 >= 0:
            return -math.inf, math.inf
        s2 = -0.5 / t2
        return t1 * s2, math.sqrt(s2)

    @staticmethod
    def logpdf(v, mu, sigma):
        """log density on v >= 0 of N(mu, sigma) truncated to v >= 0."""
        a = -mu / sigma
        z = (np.asarray(v) - mu) / sigma
        return (
            -0.5 * z * z
            - _LOG_SQRT_2PI
            - math.log(sigma)
            - (float(_log_normal_sf_std(a)) - 0.5 * a * a)
        )

    @staticmethod
    def logsf(v, mu, sigma):
        a = -mu / sigma
        z = (np.asarray(v) - mu) / sigma
        return special.log_ndtr(-z) - special.log_ndtr(-a)


class _Gaussian(_Family):
    name = "gaussian"
    params = ("mu", "sigma")

    def fit(self, x, xmin):
        scale = float(np.mean(x - xmin))
        t1, t2 = _TruncNormalExpFamily.fit((x - xmin) / scale)
        mu, sigma = _TruncNormalExpFamily.to_mu_sigma(t1, t2)
        return (xmin + scale * mu, scale * sigma)

    def logpdf(self, x, p, xmin):
        mu, sigma = p
        if not math.isfinite(sigma):  # exponential limit
            raise DegenerateDataError("gaussian tail fit reached its exponential limit")
        return _TruncNormalExpFamily.logpdf(np.asarray(x) - xmin, mu - xmin, sigma)

    def logsf(self, x, p, xmin):
        mu, sigma = p
        return _TruncNormalExpFamily.logsf(np.asarray(x) - xmin, mu - xmin, sigma)

    def nll_factory(self, x, xmin):
        v = x - xmin
        n, s1, s2 = v.size, float(np.sum(v)), float(np.sum(v * v))

        def nll(p):
            m, s = p[0] - xmin, p[1]
            if s <= 0:
                return np.inf
            a = -m / s
            lq = float(_log_normal_sf_std(a)) - 0.5 * a * a
            return (s2 - 2 * m * s1 + n * m * m) / (2 * s * s) + n * (
                _LOG_SQRT_2PI + math.log(s) + lq
            )

        return nll

    def domain(self, p):
        return [(-np.inf, np.inf), (0.0, np.inf)]

    def sample(self, n, p, xmin, rng):
        mu, sigma = p
        return stats.truncnorm.rvs(
            (xmin - mu) / sigma, np.inf, loc=mu, scale=sigma, size=n, random_state=rng
        )


class _Lognormal(_Family):
    name = "lognormal"
    params = ("mu", "sigma")

    def fit(self, x, xmin):
        y = np.log(x / xmin)
        scale = float(np.mean(y))
        t1, t2 = _TruncNormalExpFamily.fit(y / scale)
        mu, sigma = _TruncNormalExpFamily.to_mu_sigma(t1, t2)
        return (math.log(xmin) + scale * mu, scale * sigma)

    def logpdf(self, x, p, xmin):
        mu, sigma = p
        if not math.isfinite(sigma):
            raise DegenerateDataError("lognormal fit reached its power-law limit")
        lx = np.log(np.asarray(x))
        return _TruncNormalExpFamily.logpdf(lx - math.log(xmin), mu - math.log(xmin), sigma) - lx

    def logsf(self, x, p, xmin):
        mu, sigma = p
        lx = np.log(np.asarray(x))
        return _TruncNormalExpFamily.logsf(lx - math.log(xmin), mu - math.log(xmin), sigma)

    def nll_factory(self, x, xmin):
        # density of x = density of y = log(x/xmin) times 1/x
        c = float(np.sum(np.log(x)))
        g = _Gaussian().nll_factory(np.log(x / xmin), 0.0)
        lx0 = math.log(xmin)
        return lambda p: g((p[0] - lx0, p[1])) + c

    def domain(self, p):
        return [(-np.inf, np.inf), (0.0, np.inf)]

    def sample(self, n, p, xmin, rng):
        mu, sigma = p
        y = stats.truncnorm.rvs(
            (math.log(xmin) - mu) / sigma, np.inf, loc=mu, scale=sigma, size=n, random_state=rng
        )
        return np.exp(y)


_BETA_MIN = 0.02  # stretched-exponential shape bound; beta -> 0 is the power law


class _StretchedExponential(_Family):
    """Weibull form ``p(x) = (beta/scale) (x/scale)**(beta-1) exp(-((x/scale)**beta -
    (xmin/scale)**beta))`` on ``x >= xmin``."""

    name = "stretched_exponential"
    params = ("beta", "scale")

    @staticmethod
    def _profile(lr, beta):
        """Profile log-likelihood (up to a constant) and log(scale/xmin) at ``beta``."""
        n = lr.size
        c = float(np.mean(np.expm1(beta * lr)))  # mean((x/xmin)**beta - 1)
        if c <= 0:
            return -np.inf, 0.0
        ll = n * math.log(beta) + (beta - 1.0) * float(np.sum(lr)) - n * math.log(c) - n
        return ll, math.log(c) / beta

    def fit(self, x, xmin):
        lr = np.log(x / xmin)
        res = optimize.minimize_scalar(
            lambda lb: -self._profile(lr, math.exp(lb))[0],
            bounds=(math.log(_BETA_MIN), math.log(50.0)),
            method="bounded",
            options={"xatol": 1e-10},
        )
        beta = math.exp(res.x)
        if beta < 1.05 * _BETA_MIN:
            raise DegenerateDataError(
                f"stretched_exponential fit went to its power-law limit (beta -> 0, "
                f"beta = {beta:.3g}); the power law represents it"
            )
        _, lsc = self._profile(lr, beta)
        return (beta, xmin * math.exp(lsc))

    def logpdf(self, x, p, xmin):
        beta, scale = p
        x = np.asarray(x)
        lz = np.log(x / scale)
        return (
            math.log(beta / scale) + (beta - 1) * lz - (np.exp(beta * lz) - (xmin / scale) ** beta)
        )

    def logsf(self, x, p, xmin):
        beta, scale = p
        return -(np.exp(beta * np.log(np.asarray(x) / scale)) - (xmin / scale) ** beta)

    def domain(self, p):
        return [(0.0, np.inf), (0.0, np.inf)]

    def ci(self, x, xmin, p, level):
        # Profiles in (log beta, log scale): log(scale) ~ 1/beta makes (beta, scale)
        # far too curved for a linear inner search.
        lr = np.log(x / xmin)
        beta, scale = p
        crit = 0.5 * stats.chi2.ppf(level, 1)
        f0 = -self._profile(lr, beta)[0]

        def root(h, x0, sign):
            step = 0.05
            a = x0
            while step < 12:
                b = x0 + sign * step
                if h(b) > 0:
                    return optimize.brentq(h, a, b, xtol=1e-10)
                a, step = b, step * 2
            return x0 + sign * np.inf

        hb = lambda lb: -self._profile(lr, math.exp(lb))[0] - f0 - crit  # noqa: E731
        lb0 = math.log(beta)
        beta_ci = (math.exp(root(hb, lb0, -1.0)), math.exp(root(hb, lb0, 1.0)))
        nll = self.nll_factory(x, xmin)

        def hs(ls):
            r = optimize.minimize_scalar(
                lambda lb: nll((math.exp(lb), math.exp(ls))),
                bounds=(
                    math.log(max(beta_ci[0], 0.5 * _BETA_MIN)) - 1.0,
                    math.log(min(beta_ci[1], 100.0)) + 1.0,
                ),
                method="bounded",
                options={"xatol": 1e-9},
            )
            return r.fun - f0 - crit

        ls0 = math.log(scale)
        scale_ci = (math.exp(root(hs, ls0, -1.0)), math.exp(root(hs, ls0, 1.0)))
        return [beta_ci, scale_ci], "profile likelihood"

    def sample(self, n, p, xmin, rng):
        beta, scale = p
        e = rng.exponential(1.0, n)
        return scale * ((xmin / scale) ** beta + e) ** (1.0 / beta)


_FAM: dict[str, _Family] = {
    f.name: f
    for f in (
        _Exponential(),
        _PowerLaw(),
        _TruncatedPowerLaw(),
        _Lognormal(),
        _StretchedExponential(),
        _Gaussian(),
    )
}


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
            "level": self.level,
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
        d["ks_boot_quantiles"] = [float(q) for q in np.quantile(self.ks_boot, [0.5, 0.9, 0.99])]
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
        """Family that no other family beats significantly and with the highest
        log-likelihood among those (nested pairs judged by the nested test)."""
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
    >>> 0.9 < s.xmin < 1.2 and abs(s.param - 2.5) < 0.15
    True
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

    ``params`` is a mapping or a sequence in the order of the family's parameters
    (see the table in the module docstring).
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
        p = fam.fit(tail, xm)
        return _ks(tail, fam.logsf(tail, p, xm)), p, xm, tail.size

    with np.errstate(all="ignore"):
        d0, p0, xm0, nt = run(xs)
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
    the MLE and a profile-likelihood CI are computed numerically.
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

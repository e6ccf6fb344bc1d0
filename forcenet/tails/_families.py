"""Numerics of :mod:`forcenet.tails`: the six tail families and their fitting kernels.

Each family lives on ``[xmin, inf)`` and provides its maximum-likelihood fit, log
density, log survival function, sampler and confidence intervals. The truncated power
law is normalised by the generalised exponential integral ``E_alpha(u) = u**(alpha-1)
Gamma(1-alpha, u)``, computed by Gauss-Legendre quadrature for every real ``alpha``
(scipy's incomplete gamma does not take negative shapes); the Gaussian tail and the
truncated lognormal are fitted as exponential families in natural parameters with a
damped Newton method, so their exponential / power-law limits are reachable.
Private: use the public functions of :mod:`forcenet.tails`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, special, stats

from forcenet.errors import DegenerateDataError

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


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
            try:
                ends.append(optimize.brentq(prof, a, b, xtol=1e-10 * max(1.0, abs(theta[i]))))
            except (RuntimeError, ValueError):  # a degenerate profile: the Wald end too
                ends.append(theta[i] + sign * math.sqrt(2 * crit) * se)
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

        alpha_pl = 1.0 + n / sy
        # The log-likelihood is concave in the natural parameters (alpha, mu) and the
        # power-law edge (alpha_pl, 0) has zero alpha-gradient, so the edge is the
        # maximum iff the mu-gradient there, n E[r] - sum r, is <= 0 (E[r] = inf for
        # alpha <= 2). Deciding it here skips the slow Newton crawl towards mu = 0.
        if alpha_pl > 2.0 and sr / n >= (alpha_pl - 1.0) / (alpha_pl - 2.0):
            return (float(alpha_pl), 0.0)
        mu0 = 1.0 / max(float(np.mean(r - 1.0)), 1e-12)
        t, _ = _newton_max(fgh, (0.0, mu0))
        # compare with the power-law edge, which Newton cannot approach from inside
        # when the maximum is there (gradient in mu is singular at mu = 0)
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
        f0_nll = nll((beta, scale))  # the profile above omits the constant n log xmin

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
            return r.fun - f0_nll - crit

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

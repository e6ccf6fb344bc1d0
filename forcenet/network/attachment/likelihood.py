"""Maximum-likelihood exponent of the attachment kernel ``A(k) = k^a``.

:func:`fit_kernel` follows the PAFit idea (Pham, Sheridan and Shimodaira, PLoS ONE
10, e0137796 (2015)): each event chooses node ``i`` among the nodes present with
probability ``A(k_i) / sum_j A(k_j)``. This is a conditional logit in ``log k``
(:class:`_Logit`); the log-likelihood is concave, maximised by Newton's method, with a
profile-likelihood (default) or Wald interval, and a likelihood-ratio test of
``a = 0``. Nodes with value 0 get their own free weight ``A(0)`` (the power law is
0 there); if no event ever chose a value-0 node the MLE of ``A(0)`` is 0 and those
nodes drop out. Several events of one group are treated as independent draws (with
replacement), as in PAFit. The result is a :class:`KernelFit`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.optimize import brentq

from forcenet._deprecate import check_alpha, confidence_to_alpha, warn_renamed_attribute
from forcenet._results import Result
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.attachment.events import AttachmentData, attachment_data

__all__ = ["KernelFit", "fit_kernel"]


@dataclass(frozen=True, eq=False)
class KernelFit(Result):
    """Maximum-likelihood power-law attachment kernel ``A(x) = x^a``.

    Attributes
    ----------
    exponent : float
        The kernel exponent ``a`` (1: linear preferential attachment, 0: uniform).
    ci : (float, float)
        Interval for the exponent at confidence ``level``.
    se : float
        Wald standard error from the observed information.
    log_a0 : float or None
        ``log A(0)`` relative to ``A(1) = 1`` (value 1 in the value's unit: one
        contact, or 1 N of strength), when value-0 nodes were chosen; None if they
        drop out.
    loglik : float
        Maximised log-likelihood.
    loglik_uniform : float
        Log-likelihood of ``a = 0`` (no preference), with ``A(0)`` re-fitted.
    p_uniform : float
        Likelihood-ratio p-value of ``a = 0``.
    n_events, n_groups : int
    n_zero_dropped : float
        Node-group entries with value 0 left out (never chosen).
    by : {"degree", "strength"}
    level : float
        Confidence level of ``ci`` (``1 - alpha`` of :func:`fit_kernel`).
    method : str
    source : str
    """

    exponent: float
    ci: tuple[float, float]
    se: float
    log_a0: float | None
    loglik: float
    loglik_uniform: float
    p_uniform: float
    n_events: int
    n_groups: int
    n_zero_dropped: float
    by: str
    level: float
    method: str
    source: str = ""

    def covers(self, value: float) -> bool:
        """Whether ``value`` lies inside the interval.

        Parameters
        ----------
        value : float
            The exponent to test (e.g. 1 for linear preferential attachment).

        Returns
        -------
        bool
            ``ci[0] <= value <= ci[1]``.
        """
        return self.ci[0] <= value <= self.ci[1]

    @property
    def alpha(self) -> float:
        """Deprecated name of :attr:`exponent`."""
        warn_renamed_attribute("KernelFit", "alpha", "exponent")
        return self.exponent

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        a0 = "" if self.log_a0 is None else f", log A(0) = {self.log_a0:.3g}"
        return (
            f"attachment kernel A({'k' if self.by == 'degree' else 's'}) ~ "
            f"{'k' if self.by == 'degree' else 's'}^a: a = {self.exponent:.4g} "
            f"({100 * self.level:g}% {self.method} CI [{self.ci[0]:.4g}, {self.ci[1]:.4g}], "
            f"Wald se {self.se:.3g}){a0}; {self.n_events} events in {self.n_groups} groups; "
            f"LR test of a = 0: p = {self.p_uniform:.3g}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "exponent": self.exponent,
            "ci": list(self.ci),
            "se": self.se,
            "log_a0": self.log_a0,
            "loglik": self.loglik,
            "loglik_uniform": self.loglik_uniform,
            "p_uniform": self.p_uniform,
            "n_events": self.n_events,
            "n_groups": self.n_groups,
            "n_zero_dropped": self.n_zero_dropped,
            "by": self.by,
            "level": self.level,
            "method": self.method,
            "source": self.source,
        }


class _Logit:
    """Grouped conditional-logit likelihood in theta = (alpha[, log A(0)])."""

    def __init__(self, d: AttachmentData):
        g, v, n, c = d.group, d.value, d.at_risk, d.chosen
        zero = v == 0
        self.n_zero_dropped = 0.0
        if np.any(zero) and not np.any(c[zero] > 0):
            self.n_zero_dropped = float(n[zero].sum())
            keep = ~zero
            g, v, n, c = g[keep], v[keep], n[keep], c[keep]
            zero = zero[keep]
        # groups of one value (or whose events were all on dropped nodes) carry no
        # information; renumber the rest densely
        _, g = np.unique(g, return_inverse=True)
        ng = int(g.max()) + 1 if g.size else 0
        M = np.bincount(g, c, ng)
        nv = np.bincount(g, minlength=ng)
        useful = (M > 0) & (nv > 1)
        keep = useful[g]
        g, v, n, c, zero = g[keep], v[keep], n[keep], c[keep], zero[keep]
        _, g = np.unique(g, return_inverse=True)
        self.ng = int(g.max()) + 1 if g.size else 0
        if self.ng == 0:
            raise DegenerateDataError(
                "no group has events and nodes of different values; the kernel is not identified"
            )
        # per-group maxima by reduceat (ufunc.at is slow) need rows sorted by group
        if g.size > 1 and np.any(np.diff(g) < 0):
            order = np.argsort(g, kind="stable")
            g, v, n, c, zero = g[order], v[order], n[order], c[order], zero[order]
        self.g, self.n, self.c = g, n, c
        self.starts = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
        self.M = np.bincount(g, c, self.ng)
        x = np.zeros(v.size)
        pos = ~zero
        # exp() stays in range: value() and grad_hess() subtract each group's max eta
        lv = np.log(np.where(pos, v, 1.0))
        self.has_zero = bool(np.any(zero))
        x[pos] = lv[pos]
        self.X = np.column_stack([x, zero.astype(float)]) if self.has_zero else x[:, None]
        self.n_events = int(round(float(c.sum())))
        self.cx = self.c @ self.X

    def _eta(self, theta):
        return self.X @ theta

    def value(self, theta) -> float:
        eta = self._eta(theta)
        mx = np.maximum.reduceat(eta, self.starts)
        z = np.bincount(self.g, self.n * np.exp(eta - mx[self.g]), self.ng)
        return float(self.c @ eta - self.M @ (np.log(z) + mx))

    def grad_hess(self, theta):
        eta = self._eta(theta)
        mx = np.maximum.reduceat(eta, self.starts)
        w = self.n * np.exp(eta - mx[self.g])
        z = np.bincount(self.g, w, self.ng)
        p = w / z[self.g]
        k = self.X.shape[1]
        ex = np.stack([np.bincount(self.g, p * self.X[:, a], self.ng) for a in range(k)], 1)
        grad = self.cx - self.M @ ex
        H = np.zeros((k, k))
        for a in range(k):
            for b in range(a, k):
                exx = np.bincount(self.g, p * self.X[:, a] * self.X[:, b], self.ng)
                H[a, b] = H[b, a] = -self.M @ (exx - ex[:, a] * ex[:, b])
        return grad, H

    def maximise(self, theta0, fixed_alpha: float | None = None):
        """Newton with step halving; ``fixed_alpha`` profiles over log A(0) only."""
        theta = np.array(theta0, float)
        free = np.arange(theta.size) if fixed_alpha is None else np.arange(1, theta.size)
        if fixed_alpha is not None:
            theta[0] = fixed_alpha
        if free.size == 0:
            return theta, self.value(theta)
        f = self.value(theta)
        for _ in range(200):
            grad, H = self.grad_hess(theta)
            gs, Hs = grad[free], H[np.ix_(free, free)]
            try:
                step = -np.linalg.solve(Hs, gs)
            except np.linalg.LinAlgError:
                step = gs * 1e-3
            if not np.all(np.isfinite(step)):
                raise DegenerateDataError("attachment likelihood is flat or degenerate")
            t = 1.0
            while True:
                cand = theta.copy()
                cand[free] += t * step
                fc = self.value(cand)
                if fc >= f - 1e-12 or t < 1e-10:
                    break
                t *= 0.5
            done = abs(fc - f) < 1e-11 * max(1.0, abs(f)) and np.max(np.abs(t * step)) < 1e-9
            theta, f = cand, fc
            if done:
                break
            if np.any(np.abs(theta) > 1e3):
                raise DegenerateDataError(
                    "attachment MLE diverges (|theta| > 1000): every event chose the "
                    "extreme value; the kernel is not identified"
                )
        return theta, f


@confidence_to_alpha
def fit_kernel(
    obj, by: str = "degree", *, alpha: float = 0.05, ci: str = "profile", which: str = "total"
) -> KernelFit:
    """Maximum-likelihood exponent of the attachment kernel ``A(k) = k^a``.

    Parameters
    ----------
    obj : trajectory, DynamicNetwork, GrowthHistory or AttachmentData
        See :func:`attachment_data`.
    by : {"degree", "strength"}
        Degree-driven ``A(k)`` or strength-driven ``A(s)`` attachment.
    alpha : float
        Significance level, in (0, 1): the interval has confidence ``1 - alpha``.
    ci : {"profile", "wald"}
        Profile-likelihood interval (``2 (l_max - l_p(a)) <= chi2_1(1 - alpha)``) or
        Wald interval ``a +/- z se``.
    which : {"total", "normal"}
        Force magnitude for strengths of a trajectory.

    Returns
    -------
    KernelFit

    Raises
    ------
    DegenerateDataError
        No usable events, or a likelihood without a finite maximum.

    Examples
    --------
    >>> from forcenet.network.models import barabasi_albert
    >>> fit = fit_kernel(barabasi_albert(3000, 2, rng=7))
    >>> fit.covers(1.0)
    True
    """
    level = 1.0 - check_alpha(alpha)
    if ci not in ("profile", "wald"):
        raise InputError(f"ci must be 'profile' or 'wald', got {ci!r}")
    d = attachment_data(obj, by, which=which)
    if d.n_events == 0:
        raise DegenerateDataError(f"no attachment events in the data ({d.source or 'input'})")
    lik = _Logit(d)
    k = lik.X.shape[1]
    theta, lmax = lik.maximise(np.r_[1.0, np.zeros(k - 1)])
    _, H = lik.grad_hess(theta)
    try:
        cov = np.linalg.inv(-H)
        se = float(np.sqrt(max(cov[0, 0], 0.0)))
    except np.linalg.LinAlgError:
        se = float("inf")
    a_hat = float(theta[0])
    crit = float(stats.chi2.ppf(level, 1))
    if ci == "wald":
        z = float(stats.norm.ppf(0.5 + level / 2))
        interval = (a_hat - z * se, a_hat + z * se)
    else:

        def prof(a):
            return 2.0 * (lmax - lik.maximise(theta, fixed_alpha=a)[1]) - crit

        step = max(3.0 * se, 1e-3) if np.isfinite(se) else 0.5
        bounds = []
        for sign in (-1.0, 1.0):
            b = a_hat + sign * step
            for _ in range(60):
                if prof(b) > 0:
                    break
                b = a_hat + sign * (abs(b - a_hat) * 2)
            else:
                raise DegenerateDataError("profile likelihood does not drop: exponent unbounded")
            bounds.append(brentq(prof, min(a_hat, b), max(a_hat, b), xtol=1e-8))
        interval = (float(bounds[0]), float(bounds[1]))
    l0 = lik.maximise(np.r_[0.0, theta[1:]], fixed_alpha=0.0)[1]
    p0 = float(stats.chi2.sf(max(2.0 * (lmax - l0), 0.0), 1))
    return KernelFit(
        exponent=a_hat,
        ci=interval,
        se=se,
        log_a0=float(theta[1]) if lik.has_zero else None,
        loglik=lmax,
        loglik_uniform=l0,
        p_uniform=p0,
        n_events=lik.n_events,
        n_groups=lik.ng,
        n_zero_dropped=lik.n_zero_dropped,
        by=by,
        level=level,
        method=ci,
        source=d.source,
    )

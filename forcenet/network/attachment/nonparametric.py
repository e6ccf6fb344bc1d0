"""The classical nonparametric pictures of the attachment kernel ``A(x)``.

:func:`jnb_kernel`
    Jeong, Neda and Barabasi, Europhys. Lett. 61, 567 (2003): the attachment rate
    per node of degree k relative to the group mean, pooled over groups, and the
    *cumulative* kernel ``kappa(k) = sum_{k' < k} A(k') ~ k^(alpha + 1)``, whose
    log-log slope gives ``alpha``.
:func:`newman_kernel`
    Newman, Phys. Rev. E 64, 025102 (2001): the histogram of the values of chosen
    nodes, each event weighted by ``1 / p_g(k)`` (the share of degree-k nodes when
    it happened), averaged over the groups in which k occurs; ``alpha`` from a
    weighted log-log fit.

Both return a :class:`KernelEstimate` on a grid of degrees (or of strength bins);
their ``alpha`` has no calibrated interval (see
:func:`forcenet.network.attachment.fit_kernel` for one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from forcenet._deprecate import warn_renamed_attribute
from forcenet._results import Result
from forcenet.errors import DegenerateDataError
from forcenet.network.attachment.events import AttachmentData, attachment_data

__all__ = ["KernelEstimate", "jnb_kernel", "newman_kernel"]


@dataclass(frozen=True, eq=False)
class KernelEstimate(Result):
    """A nonparametric attachment kernel ``A(x)`` on a grid of values.

    Attributes
    ----------
    x : (K,) ndarray of float64
        Degrees, or strength bin centres (relative to the group mean strength).
    A : (K,) ndarray of float64
        Relative attachment rate, normalised to a mean of 1 over the events.
    events : (K,) ndarray of float64
        Events behind each point.
    cumulative : (K,) ndarray of float64
        ``kappa(x) = sum_{x' < x} A(x')`` (JNB; NaN for Newman).
    exponent : float
        Exponent from the log-log fit (see ``method``); no calibrated interval.
    exponent_se : float
        Least-squares standard error of that slope (indicative only: points are
        correlated).
    by, method : str
    """

    x: np.ndarray
    A: np.ndarray
    events: np.ndarray
    cumulative: np.ndarray
    exponent: float
    exponent_se: float
    by: str
    method: str

    @property
    def alpha(self) -> float:
        """Deprecated name of :attr:`exponent`."""
        warn_renamed_attribute("KernelEstimate", "alpha", "exponent")
        return self.exponent

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        note = ""
        if self.method.startswith("Jeong"):
            note = "; the cumulative fit is meaningful only for a > -1"
        a = "undefined" if not np.isfinite(self.exponent) else f"~ {self.exponent:.3g}"
        return (
            f"{self.method} attachment kernel ({self.by}): A ~ x^a, a {a} "
            f"(+/- {self.exponent_se:.2g}, LS), {self.x.size} points, "
            f"{int(self.events.sum())} events{note}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "x": self.x.tolist(),
            "A": self.A.tolist(),
            "events": self.events.tolist(),
            "cumulative": [None if not np.isfinite(v) else float(v) for v in self.cumulative],
            "exponent": _finite_or_none(self.exponent),
            "exponent_se": _finite_or_none(self.exponent_se),
            "by": self.by,
            "method": self.method,
        }


def _finite_or_none(v):
    """``float(v)``, or None for NaN and infinities (JSON has neither)."""
    return float(v) if np.isfinite(v) else None


def _binned(d: AttachmentData, bins: int, log_degrees: bool = False):
    """Rows mapped to kernel points: integer degrees, or log bins of s / <s>_group.

    With ``log_degrees`` and degrees spanning more than a factor 30, degrees above
    10 are pooled into about ``bins`` log-spaced bins (centre: geometric mean).
    """
    g, v = d.group, d.value
    if d.by == "degree":
        key = np.round(v).astype(np.int64)
        xs = np.unique(key)
        lo = max(int(xs.min()), 1)
        if log_degrees and xs.max() > 30 * lo and xs.max() > 10:
            small = np.arange(xs.min(), 11)
            edges = np.unique(np.round(np.geomspace(11, xs.max() + 1, int(bins) + 1)))
            edges = np.concatenate([small, edges]).astype(np.int64)
            idx = np.searchsorted(edges, key, "right") - 1
            centres = np.sqrt(np.maximum(edges[:-1], 0.5) * np.maximum(edges[1:] - 1, 0.5))
            centres[: small.size] = small
            return idx, centres.astype(float), np.diff(edges).astype(float)
        idx = np.searchsorted(xs, key)
        return idx, xs.astype(float), np.ones(xs.size)
    tot = np.bincount(g, v * d.at_risk, d.n_groups)
    cnt = np.bincount(g, d.at_risk, d.n_groups)
    rel = v / (tot[g] / np.maximum(cnt[g], 1))
    pos = rel > 0
    lo, hi = np.log(rel[pos].min()), np.log(rel[pos].max())
    edges = np.linspace(lo, hi + 1e-12, int(bins) + 1)
    idx = np.full(v.size, -1)
    idx[pos] = np.clip(np.searchsorted(edges, np.log(rel[pos]), "right") - 1, 0, bins - 1)
    centres = np.exp(0.5 * (edges[1:] + edges[:-1]))
    return idx, centres, np.diff(np.exp(edges))


def _loglog_fit(x, y, w):
    """Weighted least-squares slope of ``log y`` on ``log x`` and its standard error."""
    ok = (x > 0) & (y > 0) & (w > 0)
    if ok.sum() < 3:
        return float("nan"), float("nan")
    X = np.log(x[ok])
    Y = np.log(y[ok])
    W = w[ok]
    A = np.column_stack([np.ones(X.size), X])
    WA = A * W[:, None]
    beta, *_ = np.linalg.lstsq(WA.T @ A, WA.T @ Y, rcond=None)
    r = Y - A @ beta
    dof = max(X.size - 2, 1)
    s2 = float((W * r * r).sum() / dof)
    cov = s2 * np.linalg.inv(WA.T @ A)
    return float(beta[1]), float(np.sqrt(max(cov[1, 1], 0.0)))


def _cumulative_fit(x, kappa, x0):
    """Exponent beta of ``kappa(x) = c (x^beta - x0^beta)`` by least squares in logs.

    ``kappa`` sums ``A`` from the smallest value ``x0`` present (e.g. ``k = m`` in a
    BA graph), not from 0, so a plain log-log slope of ``kappa`` is biased at small
    x; the offset term removes that bias. ``c`` is profiled in closed form.
    """
    ok = x > x0
    if ok.sum() < 3:
        return float("nan"), float("nan")
    lx, ly = x[ok], np.log(kappa[ok])

    def ssr(beta):
        r = ly - np.log(lx**beta - x0**beta)
        return float(np.sum((r - r.mean()) ** 2))

    res = minimize_scalar(ssr, bounds=(0.05, 6.0), method="bounded", options={"xatol": 1e-8})
    b = float(res.x)
    if b < 0.05 + 1e-3 or b > 6.0 - 1e-3:
        # kappa ~ x^(alpha + 1) needs alpha > -1 (else kappa converges): not identified
        return float("nan"), float("nan")
    h = 1e-4
    curv = (ssr(b + h) - 2 * ssr(b) + ssr(b - h)) / h**2
    dof = max(int(ok.sum()) - 2, 1)
    se = float(np.sqrt(2 * (ssr(b) / dof) / curv)) if curv > 0 else float("nan")
    return b, se


def _prepare(obj, by, which):
    """The attachment data of ``obj``; a DegenerateDataError if they hold no event."""
    d = attachment_data(obj, by, which=which)
    if d.n_events == 0:
        raise DegenerateDataError(f"no attachment events in the data ({d.source or 'input'})")
    return d


def jnb_kernel(
    obj, by: str = "degree", *, bins: int = 20, min_events: int = 5, which: str = "total"
) -> KernelEstimate:
    """Jeong-Neda-Barabasi kernel: relative rate per node and its cumulative form.

    For each group ``g`` the rate of a node with value x relative to the group mean
    is ``(m_gx / M_g) / (n_gx / N_g)``; pooled over groups weighted by ``n_gx``,
    ``A(x) = sum_g m_gx N_g / M_g / sum_g n_gx``. The cumulative kernel
    ``kappa(x) = sum_{x' < x} A(x')`` grows as ``x^(alpha + 1)`` for ``A ~ x^alpha``
    (JNB 2003). As the sum starts at the smallest value ``x0`` present, ``alpha``
    comes from a least-squares fit of ``log kappa = log c + log(x^(alpha+1) -
    x0^(alpha+1))`` over the points with at least ``min_events`` events (a plain
    log-log slope would be biased low at small x). ``alpha`` is NaN when the fit
    runs to its bounds (``alpha + 1`` outside [0.05, 6]: for ``alpha <= -1`` the
    cumulative kernel converges and carries no exponent).

    Parameters
    ----------
    obj : sequence of Snapshot, DynamicNetwork, GrowthHistory or AttachmentData
        The attachment events (see :func:`attachment_data`).
    by : {"degree", "strength"}
        Kernel of the degree, or of the strength relative to its group mean.
    bins : int
        Number of log-spaced bins of ``s / <s>`` (strength only; degrees are not binned).
    min_events : int
        Kernel points with fewer events are left out of the ``alpha`` fit.
    which : {"total", "normal"}
        Force magnitude for strengths (trajectories only).

    Returns
    -------
    KernelEstimate
        ``A(x)``, ``kappa(x)``, events per point and ``alpha`` with its standard error.

    Raises
    ------
    InputError
        If ``by`` is invalid or does not match given AttachmentData.
    DegenerateDataError
        If the data hold no attachment events (or a single frame).

    Examples
    --------
    >>> from forcenet.network.models import barabasi_albert
    >>> est = jnb_kernel(barabasi_albert(3000, 3, rng=2))
    >>> round(est.exponent, 2), est.method
    (0.95, 'Jeong-Neda-Barabasi (cumulative kernel)')
    """
    d = _prepare(obj, by, which)
    idx, xs, width = _binned(d, bins)
    ok = idx >= 0
    M = np.bincount(d.group, d.chosen, d.n_groups)
    N = np.bincount(d.group, d.at_risk, d.n_groups)
    g = d.group[ok]
    num = np.bincount(idx[ok], d.chosen[ok] * N[g] / np.maximum(M[g], 1e-300), xs.size)
    den = np.bincount(idx[ok], d.at_risk[ok], xs.size)
    ev = np.bincount(idx[ok], d.chosen[ok], xs.size)
    with np.errstate(invalid="ignore", divide="ignore"):
        A = np.where(den > 0, num / den, np.nan)
    A = A / np.nansum(A * ev) * ev.sum()
    if d.by == "degree":
        # kappa(k) = sum_{k' < k} A(k'), with A = 0 where no node of that degree was seen
        full = np.zeros(int(xs.max()) + 2)
        full[xs.astype(int)] = np.nan_to_num(A)
        kap_full = np.concatenate([[0.0], np.cumsum(full)])[: full.size]
        kappa = kap_full[xs.astype(int)]
    else:
        # kappa(x) ~ integral of A below x: weight each log bin by its width
        kappa = np.concatenate([[0.0], np.cumsum(np.nan_to_num(A) * width)[:-1]])
    sel = (ev >= min_events) & (kappa > 0)
    beta, se = _cumulative_fit(xs[sel], kappa[sel], float(xs.min()))
    slope = beta
    return KernelEstimate(
        x=xs,
        A=A,
        events=ev,
        cumulative=kappa,
        exponent=slope - 1.0,
        exponent_se=se,
        by=d.by,
        method="Jeong-Neda-Barabasi (cumulative kernel)",
    )


def newman_kernel(
    obj,
    by: str = "degree",
    *,
    bins: int = 20,
    min_events: int = 5,
    which: str = "total",
    log_degrees: bool = True,
) -> KernelEstimate:
    """Newman's kernel: chosen values weighted by ``1 / p_g(x)``, averaged over groups.

    ``A(x) = (1 / G_x) sum_g (m_gx / M_g) / (n_gx / N_g)`` over the ``G_x`` groups
    that contain value x; ``alpha`` from a least-squares fit of ``log A`` on
    ``log x`` weighted by the events, over points with at least ``min_events``.
    With ``log_degrees`` (default) degrees above 10 are pooled into log-spaced bins
    when they span more than a factor 30 (a hub's degree occurs in few groups).

    Parameters
    ----------
    obj : sequence of Snapshot, DynamicNetwork, GrowthHistory or AttachmentData
        The attachment events (see :func:`attachment_data`).
    by : {"degree", "strength"}
        Kernel of the degree, or of the strength relative to its group mean.
    bins : int
        Number of log-spaced bins of ``s / <s>`` (strength), or of the degrees above 10
        when they are pooled.
    min_events : int
        Kernel points with fewer events are left out of the ``alpha`` fit.
    which : {"total", "normal"}
        Force magnitude for strengths (trajectories only).
    log_degrees : bool
        Pool large degrees into log-spaced bins (see above).

    Returns
    -------
    KernelEstimate
        ``A(x)``, events per point and ``alpha`` with its standard error (``cumulative``
        is NaN).

    Raises
    ------
    InputError
        If ``by`` is invalid or does not match given AttachmentData.
    DegenerateDataError
        If the data hold no attachment events (or a single frame).

    Examples
    --------
    >>> from forcenet.network.models import barabasi_albert
    >>> round(newman_kernel(barabasi_albert(3000, 3, rng=2)).exponent, 1)
    1.0
    """
    d = _prepare(obj, by, which)
    idx, xs, _ = _binned(d, bins, log_degrees=log_degrees)
    ok = idx >= 0
    M = np.bincount(d.group, d.chosen, d.n_groups)
    N = np.bincount(d.group, d.at_risk, d.n_groups)
    g = d.group[ok]
    i2 = idx[ok]
    # aggregate rows of one group that fall into the same bin first
    key = g * xs.size + i2
    uk, inv = np.unique(key, return_inverse=True)
    ch = np.bincount(inv, d.chosen[ok])
    nr = np.bincount(inv, d.at_risk[ok])
    gg, bb = uk // xs.size, uk % xs.size
    share = (ch / np.maximum(M[gg], 1e-300)) / (nr / N[gg])
    present = np.bincount(bb, (M[gg] > 0).astype(float), xs.size)
    num = np.bincount(bb, share, xs.size)
    ev = np.bincount(bb, ch, xs.size)
    with np.errstate(invalid="ignore", divide="ignore"):
        A = np.where(present > 0, num / present, np.nan)
    A = A / np.nansum(A * ev) * ev.sum()
    sel = ev >= min_events
    slope, se = _loglog_fit(xs[sel], A[sel], ev[sel])
    return KernelEstimate(
        x=xs,
        A=A,
        events=ev,
        cumulative=np.full(xs.size, np.nan),
        exponent=slope,
        exponent_se=se,
        by=d.by,
        method="Newman (2001)",
    )

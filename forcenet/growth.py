"""Preferential-growth tests of the paper, with honest statistics.

The paper's hypothesis (Eq. 1) is that a contact force grows in proportion to its
current value. Made testable:

- :func:`hydrostatic_growth` - Eq. 4, ``df / f = dp / p``: regression of ``df`` on
  ``x = f dp / p`` over persisting contacts, slope 1 predicted.
- :func:`collapse` - Eq. 5, ``f(p) = f0 p / p0``: over a sequence of states, the
  ratio ``(f / f0) / (p / p0)`` per state and a pooled slope, 1 predicted.
- :func:`deviatoric_growth` - Eq. 6, ``df_i / f_i = d sigma_i / sigma_i`` per
  principal direction of the measured stress, slope 1 on each axis.
- :func:`growth_kernel` / :func:`fit_kernel` - the exponent ``a`` of ``df = c f^a``
  (``a = 1`` is linear preferential growth); works with negative ``df``.
- :func:`strength_growth` - Eq. 4 at particle level for the strength
  ``s = sum |f|`` over a particle's contacts.
- :func:`growth_path` - the Eq. 4 / Eq. 6 slopes for every consecutive pair of states
  along a trajectory, with the shares of sliding contacts and of contact changes.

Statistics. Slopes come from ordinary least squares (statsmodels) with both the
classical and the heteroscedasticity-robust HC3 covariance; the scatter of ``df``
grows with ``f`` in every granular data set, so the HC3 interval is the one the
verdicts use (the classical one is reported beside it). Intervals are t intervals
on ``n - k`` degrees of freedom. The kernel exponent is a nonlinear least-squares
(M-) estimate of the conditional mean ``E[df | f] = c f^a`` with an HC3-type sandwich
covariance, so neither the sign of ``df`` nor the noise model matters. The pooled
collapse slope uses contact-clustered standard errors, since the same contacts
appear in every state.

``p`` and ``sigma`` are always the snapshots' *measured* stresses (compression
positive), never the engine's targets.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np
from scipy import stats

from forcenet.errors import DegenerateDataError, InputError
from forcenet.matching import ContactMatch, check_same_system, match_contacts
from forcenet.snapshot import Snapshot

__all__ = [
    "SlopeFit",
    "BinnedMeans",
    "GrowthResult",
    "DirectionGrowth",
    "DeviatoricResult",
    "KernelResult",
    "CollapseState",
    "CollapseResult",
    "PathPoint",
    "GrowthPathResult",
    "fit_proportional",
    "binned_means",
    "fit_kernel",
    "hydrostatic_growth",
    "deviatoric_growth",
    "growth_kernel",
    "strength_growth",
    "collapse",
    "growth_path",
    "principal_frame",
]

_WHICH = ("total", "normal")


# ---------------------------------------------------------------------------------------
# JSON helpers shared by the result objects
def _jsonable(v, include_data: bool = False):
    if hasattr(v, "to_dict") and callable(v.to_dict):
        try:
            return v.to_dict(include_data=include_data)
        except TypeError:
            return v.to_dict()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_jsonable(x, include_data) for x in v]
    if isinstance(v, dict):
        return {str(k): _jsonable(x, include_data) for k, x in v.items()}
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _data(**kw):
    """A dataclass field holding raw per-contact arrays (left out of to_dict)."""
    return field(repr=False, metadata={"data": True}, **kw)


class _Result:
    """to_dict() for frozen result dataclasses; raw arrays only on request."""

    def to_dict(self, include_data: bool = False) -> dict:
        out = {}
        for f in fields(self):
            if f.metadata.get("data") and not include_data:
                continue
            out[f.name] = _jsonable(getattr(self, f.name), include_data)
        return out


def _ci_text(ci, digits=4) -> str:
    return f"[{ci[0]:.{digits}g}, {ci[1]:.{digits}g}]"


def _pct(alpha: float) -> str:
    return f"{100 * (1 - alpha):g}%"


def _check_alpha(alpha) -> float:
    a = float(alpha)
    if not 0.0 < a < 1.0:
        raise InputError(f"alpha must lie in (0, 1), got {alpha!r}")
    return a


def _check_which(which) -> str:
    if which not in _WHICH:
        raise InputError(f"which must be 'total' or 'normal', got {which!r}")
    return which


# ---------------------------------------------------------------------------------------
# Regression through the origin (and with an intercept)
@dataclass(frozen=True)
class SlopeFit(_Result):
    """Least-squares slope of ``y`` on ``x``, through the origin and with an intercept.

    Attributes
    ----------
    n : int
        Number of points.
    slope : float
        Through-origin OLS slope (the model Eq. 4 / 6 predict).
    se, ci : float, (float, float)
        HC3 standard error and ``(1 - alpha)`` t interval of ``slope``.
    se_classical, ci_classical
        The same with the classical (homoscedastic) covariance.
    p_value : float
        Two-sided HC3 t test of ``slope == prediction``.
    slope_free, se_free, ci_free, ci_free_classical
        Slope of the model with an intercept, HC3 and classical intervals.
    intercept, intercept_ci : float, (float, float)
        Intercept of that model (units of y) and its HC3 interval.
    r2 : float
        ``1 - RSS / TSS`` of the through-origin fit, TSS about the mean of y
        (comparable with ``r2_free``; 1 for an exact proportional relation).
    r2_free : float
        Ordinary R^2 of the model with an intercept.
    prediction : float
        The slope the hypothesis predicts.
    alpha : float
    method : str
    verdict : str
        Based on the HC3 interval; notes when the dyadic one disagrees.
    se_dyadic, ci_dyadic : float, (float, float) or None
        Particle-clustered ("dyadic") standard error and t interval of ``slope``,
        when the particle ids of each contact were given: contacts sharing a
        particle may have correlated increments, which HC3 ignores. Never
        narrower than HC3 (see :func:`fit_proportional`).
    n_clusters : int or None
        Distinct particles behind ``ci_dyadic``.
    """

    n: int
    slope: float
    se: float
    ci: tuple[float, float]
    se_classical: float
    ci_classical: tuple[float, float]
    p_value: float
    slope_free: float
    se_free: float
    ci_free: tuple[float, float]
    ci_free_classical: tuple[float, float]
    intercept: float
    intercept_ci: tuple[float, float]
    r2: float
    r2_free: float
    prediction: float
    alpha: float
    method: str
    verdict: str
    se_dyadic: float | None = None
    ci_dyadic: tuple[float, float] | None = None
    n_clusters: int | None = None

    @property
    def halfwidth(self) -> float:
        """Half-width of the HC3 interval (the paper's "1.0 +/- 0.066")."""
        return 0.5 * (self.ci[1] - self.ci[0])

    @property
    def consistent(self) -> bool:
        """Whether the HC3 interval contains the prediction."""
        return self.ci[0] <= self.prediction <= self.ci[1]

    def summary(self) -> str:
        pc = _pct(self.alpha)
        return "\n".join(
            [
                f"slope (through origin) {self.slope:.4g} +/- {self.halfwidth:.2g}: {pc} HC3 CI "
                f"{_ci_text(self.ci)}, classical {_ci_text(self.ci_classical)}, n = {self.n}, "
                f"R^2 = {self.r2:.4f}",
                f"slope with intercept {self.slope_free:.4g}: HC3 CI {_ci_text(self.ci_free)}, "
                f"intercept {self.intercept:.3g} {_ci_text(self.intercept_ci, 3)}, "
                f"R^2 = {self.r2_free:.4f}",
                f"verdict: {self.verdict} (p = {self.p_value:.3g} for slope = {self.prediction:g})",
            ]
            + (
                []
                if self.ci_dyadic is None
                else [
                    f"particle-clustered (dyadic) CI {_ci_text(self.ci_dyadic)} over "
                    f"{self.n_clusters} particles"
                ]
            )
        )


def _verdict(ci, slope, prediction, alpha, what="slope") -> str:
    pc = _pct(alpha)
    if ci[0] <= prediction <= ci[1]:
        return f"consistent with {what} {prediction:g} at {pc} (HC3 CI {_ci_text(ci)})"
    return (
        f"{what} {prediction:g} rejected at {pc}: estimate {slope:.4g}, "
        f"HC3 CI {_ci_text(ci)} excludes it"
    )


def _floor(se, estimate) -> float:
    """A standard error no smaller than the rounding error of the estimate itself, so
    exact data (zero residuals) give a vanishing interval that still holds the truth."""
    return max(float(se), 64 * np.finfo(float).eps * abs(float(estimate)))


def _clean_xy(x, y, name_x="x", name_y="y"):
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    if x.shape != y.shape:
        raise InputError(
            f"{name_x} and {name_y} must have the same length, got {x.size} and {y.size}"
        )
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise InputError(f"{name_x} and {name_y} must be finite")
    return x, y


def fit_proportional(x, y, *, prediction: float = 1.0, alpha: float = 0.05, pairs=None) -> SlopeFit:
    """OLS slope of y on x through the origin (and with an intercept), HC3 and classical.

    With ``pairs`` (the two particle ids of each contact) the through-origin slope
    also gets a dyadic-robust standard error (Fafchamps & Gubert 2007; Aronow,
    Samii & Assenova 2015): the residual scores ``s_c = x_c e_c / (1 - h_c) / Sxx`` of
    contacts sharing a particle are allowed to be correlated,
    ``V = sum_p (sum_{c at p} s_c)^2 - sum_c s_c^2``. It is floored at the HC3
    variance (``sum_c s_c^2``), since force balance can make the contacts of one
    particle anti-correlated, and uses a t interval on (particles - 1) dof.

    Parameters
    ----------
    x : (n,) array_like
        Predictor, e.g. ``f dp / p`` (N).
    y : (n,) array_like
        Response, e.g. ``df`` (N).
    prediction : float
        Slope the hypothesis predicts (1 for Eqs. 4 and 6).
    alpha : float
        ``1 - confidence level`` of the intervals.
    pairs : (n, 2) array_like of int, optional
        Particle ids ``(i, j)`` of each point's contact, for the dyadic interval.

    Returns
    -------
    SlopeFit

    Raises
    ------
    DegenerateDataError
        Fewer than 3 points, no spread in x or y, or a single point with leverage 1.

    Examples
    --------
    >>> r = fit_proportional([1.0, 2.0, 3.0, 4.0], [2.0, 4.1, 5.9, 8.0])
    >>> round(r.slope, 4), round(r.r2, 4), r.n
    (1.9967, 0.999, 4)
    >>> r.verdict
    'slope 1 rejected at 95%: estimate 1.997, HC3 CI [1.947, 2.047] excludes it'
    """
    import statsmodels.api as sm

    alpha = _check_alpha(alpha)
    x, y = _clean_xy(x, y)
    n = x.size
    if n < 3:
        raise DegenerateDataError(f"a slope needs at least 3 points, got {n}")
    sxx = float(np.dot(x, x))
    if sxx == 0.0 or np.ptp(x) == 0.0:
        raise DegenerateDataError(
            f"x has no spread (all {n} values equal {x[0]!r}); cannot fit a slope"
        )
    tss = float(np.sum((y - y.mean()) ** 2))
    if tss == 0.0:
        raise DegenerateDataError(f"y has no spread (all {n} values equal {y[0]!r})")
    if np.max(x * x) / sxx > 1.0 - 1e-9:
        raise DegenerateDataError(
            "one point carries all the leverage (the other x are 0); HC3 errors are undefined"
        )

    res0 = sm.OLS(y, x[:, None]).fit()
    rob0 = res0.get_robustcov_results("HC3", use_t=True)
    b = float(res0.params[0])
    se = _floor(rob0.bse[0], b)
    se_c = _floor(res0.bse[0], b)
    tcrit = float(stats.t.ppf(1 - alpha / 2, n - 1))
    ci = (b - tcrit * se, b + tcrit * se)
    ci_c = (b - tcrit * se_c, b + tcrit * se_c)
    if se > 0:
        p_value = float(2 * stats.t.sf(abs(b - prediction) / se, n - 1))
    else:
        p_value = 1.0 if b == prediction else 0.0
    rss0 = float(np.sum(res0.resid**2))
    dyadic = {}
    if pairs is not None:
        pr = np.asarray(pairs)
        if pr.shape != (n, 2) or pr.dtype.kind not in "iu" or (n and pr.min() < 0):
            raise InputError(f"pairs must be (n, 2) non-negative ints, got shape {pr.shape}")
        h = x * x / sxx
        sc = x * np.asarray(res0.resid) / (1.0 - h) / sxx
        ids, inv = np.unique(pr, return_inverse=True)
        inv = inv.reshape(n, 2)
        S = np.bincount(inv[:, 0], sc, ids.size) + np.bincount(inv[:, 1], sc, ids.size)
        v_hc3 = float(sc @ sc)
        v = max(float(S @ S) - v_hc3, v_hc3)
        se_d = _floor(math.sqrt(v), b)
        td = float(stats.t.ppf(1 - alpha / 2, max(ids.size - 1, 1)))
        dyadic = dict(
            se_dyadic=se_d, ci_dyadic=(b - td * se_d, b + td * se_d), n_clusters=int(ids.size)
        )

    X1 = np.column_stack([np.ones(n), x])
    res1 = sm.OLS(y, X1).fit()
    rob1 = res1.get_robustcov_results("HC3", use_t=True)
    t1 = float(stats.t.ppf(1 - alpha / 2, n - 2))
    b1, a1 = float(res1.params[1]), float(res1.params[0])
    se1, sea = _floor(rob1.bse[1], b1), _floor(rob1.bse[0], a1)
    se1_c = _floor(res1.bse[1], b1)
    out = dict(
        n=n,
        slope=b,
        se=se,
        ci=ci,
        se_classical=se_c,
        ci_classical=ci_c,
        p_value=p_value,
        slope_free=b1,
        se_free=se1,
        ci_free=(b1 - t1 * se1, b1 + t1 * se1),
        ci_free_classical=(b1 - t1 * se1_c, b1 + t1 * se1_c),
        intercept=a1,
        intercept_ci=(a1 - t1 * sea, a1 + t1 * sea),
        r2=1.0 - rss0 / tss,
        r2_free=float(1.0 - np.sum(res1.resid**2) / tss),
        prediction=float(prediction),
        alpha=alpha,
        method="OLS (statsmodels), HC3 and classical t intervals"
        + (", particle-clustered (dyadic) interval" if dyadic else ""),
        verdict=_verdict(ci, b, prediction, alpha),
        **dyadic,
    )
    if dyadic:
        cd = dyadic["ci_dyadic"]
        if (cd[0] <= prediction <= cd[1]) != (ci[0] <= prediction <= ci[1]):
            out["verdict"] += (
                f"; but the particle-clustered CI {_ci_text(cd)} "
                + ("contains" if cd[0] <= prediction <= cd[1] else "excludes")
                + f" {prediction:g}"
            )
    for k, v in out.items():
        vals = v if isinstance(v, tuple) else (v,)
        if any(isinstance(u, float) and not math.isfinite(u) for u in vals):
            raise DegenerateDataError(f"the fit produced a non-finite {k}; data degenerate")
    return SlopeFit(**out)


# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BinnedMeans(_Result):
    """Means in log-spaced bins of the current value f (the paper's red squares).

    All arrays have one entry per non-empty bin (bins with fewer than 2 points are
    dropped). ``ratio`` is ``y / x`` per point, e.g. ``df / (f dp / p)``, whose
    prediction is 1: a trend of ``ratio_mean`` with ``f`` is the weak-contact
    deviation the paper mentions.
    """

    edges: np.ndarray
    f_center: np.ndarray
    count: np.ndarray
    x_mean: np.ndarray
    x_se: np.ndarray
    y_mean: np.ndarray
    y_se: np.ndarray
    ratio_mean: np.ndarray
    ratio_se: np.ndarray

    def summary(self) -> str:
        rows = ["   f (bin centre)     n   mean(df/x) +/- SE"]
        for k in range(self.count.size):
            rows.append(
                f"  {self.f_center[k]:14.4g} {self.count[k]:5d}   "
                f"{self.ratio_mean[k]:.4g} +/- {self.ratio_se[k]:.2g}"
            )
        return "\n".join(rows)


def binned_means(f, x, y, *, n_bins: int = 10) -> BinnedMeans:
    """Binned means with standard errors of x, y and y/x in log-spaced bins of f.

    Parameters
    ----------
    f : (n,) array_like
        Binning variable (e.g. the current force, N); points with ``f <= 0`` or
        ``x == 0`` are left out.
    x, y : (n,) array_like
        Predictor and response of the growth regression.
    n_bins : int
        Number of log-spaced bins between the smallest (the 1st percentile from 200
        points on; smaller values join the first bin) and the largest positive f.

    Returns
    -------
    BinnedMeans

    Examples
    --------
    >>> f = np.geomspace(0.1, 10, 50)
    >>> b = binned_means(f, f, 2 * f, n_bins=4)
    >>> b.ratio_mean.tolist()
    [2.0, 2.0, 2.0, 2.0]
    """
    f = np.asarray(f, dtype=np.float64).ravel()
    x, y = _clean_xy(x, y)
    if f.shape != x.shape:
        raise InputError(f"f, x and y must have the same length, got {f.size} and {x.size}")
    n_bins = int(n_bins)
    if n_bins < 1:
        raise InputError(f"n_bins must be >= 1, got {n_bins}")
    ok = (f > 0) & (x != 0) & np.isfinite(f)
    f, x, y = f[ok], x[ok], y[ok]
    if f.size < 2:
        raise DegenerateDataError(f"binned means need >= 2 points with f > 0, got {f.size}")
    # the lowest edge is the 1st percentile of f (values below join the first bin):
    # nearly-unloaded contacts (f ~ 1e-8 N) would otherwise spread the bins over
    # decades holding a handful of points
    lo, hi = float(np.percentile(f, 1.0)) if f.size >= 200 else float(f.min()), float(f.max())
    if hi <= lo:
        edges = np.array([lo, hi])
    else:
        edges = np.geomspace(lo, hi, n_bins + 1)
    idx = np.clip(np.searchsorted(edges, f, "right") - 1, 0, edges.size - 2)
    r = y / x
    cols = {
        k: []
        for k in ("f_center", "count", "x_mean", "x_se", "y_mean", "y_se", "ratio_mean", "ratio_se")
    }
    for k in range(edges.size - 1):
        m = idx == k
        c = int(m.sum())
        if c < 2:
            continue
        cols["f_center"].append(math.sqrt(edges[k] * edges[k + 1]))
        cols["count"].append(c)
        for name, v in (("x", x[m]), ("y", y[m]), ("ratio", r[m])):
            cols[f"{name}_mean"].append(float(v.mean()))
            cols[f"{name}_se"].append(float(v.std(ddof=1) / math.sqrt(c)))
    arr = {
        k: np.asarray(v, dtype=np.int64 if k == "count" else np.float64) for k, v in cols.items()
    }
    return BinnedMeans(edges=edges, **arr)


# ---------------------------------------------------------------------------------------
# Eq. 4: hydrostatic growth
@dataclass(frozen=True)
class GrowthResult(_Result):
    """Eq. 4 test ``df / f = dp / p`` between two states (contacts or particles).

    Attributes
    ----------
    test : str
        What was tested.
    level : {"contact", "particle"}
    which : {"total", "normal"}
        Force magnitude used: ``|f|`` or the normal force ``fn``.
    step_ref, step_cur : int
    p_ref, p_cur, dp : float, N/m
        Measured mean stresses and their difference.
    n : int
        Points in the regression (persisting contacts, or particles with s > 0).
    fit : SlopeFit
        Regression of ``df`` on ``x = f dp / p``.
    fit_weak, fit_strong : SlopeFit or None
        The same for ``f`` below / at or above the mean ``f`` (the weak and strong
        networks), None where fewer than 3 points or degenerate.
    bins : BinnedMeans
    match : dict or None
        Contact-matching summary (:meth:`ContactMatch.to_dict`); None at particle level.
    prediction : float
    verdict : str
    f, x, df : ndarray
        Current values (N), ``f dp / p`` (N) and increments (N); left out of
        ``to_dict()`` unless ``include_data=True``.
    """

    test: str
    level: str
    which: str
    step_ref: int
    step_cur: int
    p_ref: float
    p_cur: float
    dp: float
    n: int
    fit: SlopeFit
    fit_weak: SlopeFit | None
    fit_strong: SlopeFit | None
    bins: BinnedMeans
    match: dict | None
    prediction: float
    verdict: str
    f: np.ndarray = _data()
    x: np.ndarray = _data()
    df: np.ndarray = _data()

    def summary(self) -> str:
        what = "contacts" if self.level == "contact" else "particles (strength s = sum |f|)"
        lines = [
            f"{self.test}: {what}, {self.which} force",
            f"  p {self.p_ref:.6g} -> {self.p_cur:.6g} N/m (dp = {self.dp:.4g} N/m, "
            f"dp/p = {self.dp / self.p_ref:.4g}), steps {self.step_ref} -> {self.step_cur}",
        ]
        if self.match is not None:
            m = self.match
            lines.append(
                f"  {m['n_persisting']} persisting contacts: "
                f"{100 * m['persisting_fraction_ref']:.1f}% of reference, "
                f"{100 * m['persisting_fraction_cur']:.1f}% of later ({m['n_lost']} lost, "
                f"{m['n_new']} new)"
            )
        lines += ["  " + s for s in self.fit.summary().splitlines()]
        for name, ft in (
            ("weak (f < mean)", self.fit_weak),
            ("strong (f >= mean)", self.fit_strong),
        ):
            if ft is not None:
                lines.append(f"  {name}: slope {ft.slope:.4g} HC3 CI {_ci_text(ft.ci)}, n = {ft.n}")
        b = self.bins
        if b.count.size:
            lines.append(
                f"  binned mean of df/x: {b.ratio_mean[0]:.3g} +/- {b.ratio_se[0]:.2g} "
                f"(n = {b.count[0]}) in the weakest bin, {b.ratio_mean[-1]:.3g} +/- "
                f"{b.ratio_se[-1]:.2g} (n = {b.count[-1]}) in the strongest"
            )
        return "\n".join(lines)


def _pressure_step(ref: Snapshot, cur: Snapshot) -> tuple[float, float, float]:
    p0, p1 = ref.pressure, cur.pressure
    if not p0 > 0:
        raise DegenerateDataError(f"reference pressure must be > 0 N/m, got {p0!r}")
    dp = p1 - p0
    if abs(dp) <= 1e-12 * abs(p0):
        raise DegenerateDataError(
            f"dp = 0: the measured pressure is {p0!r} N/m in both states; Eq. 4 needs a "
            "pressure change"
        )
    return p0, p1, dp


def _pairs(snapshot: Snapshot, index) -> np.ndarray:
    """(n, 2) particle ids of the selected contacts, for the dyadic intervals."""
    c = snapshot.contacts
    return np.column_stack([c.i[index], c.j[index]])


def _split_fits(f, x, y, prediction, alpha, pairs=None):
    out = []
    thr = f.mean()
    for m in (f < thr, f >= thr):
        try:
            pm = None if pairs is None else pairs[m]
            out.append(fit_proportional(x[m], y[m], prediction=prediction, alpha=alpha, pairs=pm))
        except DegenerateDataError:
            out.append(None)
    return out


def _as_match(ref, cur, match) -> ContactMatch:
    if match is None:
        return match_contacts(ref, cur)
    if not isinstance(match, ContactMatch):
        raise InputError(f"match must be a ContactMatch, got {type(match).__name__}")
    if match.n_ref != len(ref.contacts) or match.n_cur != len(cur.contacts):
        raise InputError("match does not belong to these two states (contact counts differ)")
    return match


def _persisting(match: ContactMatch, what: str = "Eq. 4") -> None:
    if match.n_persisting < 3:
        raise DegenerateDataError(
            f"{what} needs at least 3 persisting contacts, got {match.n_persisting} "
            f"({match.n_ref} reference, {match.n_cur} later contacts)"
        )


def hydrostatic_growth(
    ref: Snapshot,
    cur: Snapshot,
    *,
    which: str = "total",
    n_bins: int = 10,
    alpha: float = 0.05,
    match: ContactMatch | None = None,
) -> GrowthResult:
    """Eq. 4 of the paper, ``df / f = dp / p``, over the persisting contacts.

    Regresses ``df = f_cur - f_ref`` on ``x = f_ref dp / p_ref`` with ``p`` the measured
    mean stress of each state; slope 1 is predicted.

    Parameters
    ----------
    ref, cur : Snapshot
        Reference and later state of one system.
    which : {"total", "normal"}
        ``|f|`` (default) or the normal force ``fn``.
    n_bins : int
        Log-spaced bins of f for the binned means.
    alpha : float
        1 - confidence level.
    match : ContactMatch, optional
        Precomputed :func:`~forcenet.matching.match_contacts` of the two states.

    Returns
    -------
    GrowthResult

    Raises
    ------
    InputError
        The states are of different systems.
    DegenerateDataError
        ``dp = 0``, ``p <= 0`` or fewer than 3 persisting contacts.

    Examples
    --------
    >>> from forcenet.data import make_packing, scaled_sequence
    >>> a, b = scaled_sequence(make_packing(100, seed=1), [200.0, 210.0])
    >>> r = hydrostatic_growth(a, b)
    >>> round(r.fit.slope, 9), round(r.fit.r2, 9)
    (1.0, 1.0)
    """
    which = _check_which(which)
    alpha = _check_alpha(alpha)
    check_same_system(ref, cur)
    p0, p1, dp = _pressure_step(ref, cur)
    m = _as_match(ref, cur, match)
    _persisting(m)
    f = ref.contacts.magnitude(which)[m.ref_index]
    df = cur.contacts.magnitude(which)[m.cur_index] - f
    # Eq. 4 of the paper: df/f = dp/p, i.e. df = 1 * (f dp / p)
    x = f * (dp / p0)
    pairs = _pairs(ref, m.ref_index)
    fit = fit_proportional(x, df, prediction=1.0, alpha=alpha, pairs=pairs)
    weak, strong = _split_fits(f, x, df, 1.0, alpha, pairs)
    return GrowthResult(
        test="Eq. 4 hydrostatic growth df/f = dp/p",
        level="contact",
        which=which,
        step_ref=ref.step,
        step_cur=cur.step,
        p_ref=p0,
        p_cur=p1,
        dp=dp,
        n=fit.n,
        fit=fit,
        fit_weak=weak,
        fit_strong=strong,
        bins=binned_means(f, x, df, n_bins=n_bins),
        match=m.to_dict(),
        prediction=1.0,
        verdict=fit.verdict,
        f=f,
        x=x,
        df=df,
    )


def strength_growth(
    ref: Snapshot, cur: Snapshot, *, which: str = "total", n_bins: int = 10, alpha: float = 0.05
) -> GrowthResult:
    """Eq. 4 at particle level: ``ds / s = dp / p`` for the strength ``s = sum |f|``.

    The strength of a particle is the sum of its contact-force magnitudes in each
    state (new and lost contacts included: a particle persists even when its contacts
    do not). Particles with ``s_ref = 0`` (rattlers) are left out.

    Parameters
    ----------
    ref, cur : Snapshot
    which : {"total", "normal"}
    n_bins : int
    alpha : float

    Returns
    -------
    GrowthResult
        With ``level == "particle"`` and ``match`` None.

    Examples
    --------
    >>> from forcenet.data import make_packing, scaled_sequence
    >>> a, b = scaled_sequence(make_packing(100, seed=1), [200.0, 220.0])
    >>> round(strength_growth(a, b).fit.slope, 9)
    1.0
    """
    which = _check_which(which)
    alpha = _check_alpha(alpha)
    check_same_system(ref, cur)
    p0, p1, dp = _pressure_step(ref, cur)
    n = ref.n_particles
    s0 = ref.contacts.strength(n, which)
    s1 = cur.contacts.strength(n, which)
    keep = s0 > 0
    if keep.sum() < 3:
        raise DegenerateDataError(
            f"strength growth needs >= 3 particles with contacts, got {int(keep.sum())}"
        )
    s, ds = s0[keep], s1[keep] - s0[keep]
    x = s * (dp / p0)
    fit = fit_proportional(x, ds, prediction=1.0, alpha=alpha)
    weak, strong = _split_fits(s, x, ds, 1.0, alpha)
    return GrowthResult(
        test="Eq. 4 at particle level ds/s = dp/p",
        level="particle",
        which=which,
        step_ref=ref.step,
        step_cur=cur.step,
        p_ref=p0,
        p_cur=p1,
        dp=dp,
        n=fit.n,
        fit=fit,
        fit_weak=weak,
        fit_strong=strong,
        bins=binned_means(s, x, ds, n_bins=n_bins),
        match=None,
        prediction=1.0,
        verdict=fit.verdict,
        f=s,
        x=x,
        df=ds,
    )


# ---------------------------------------------------------------------------------------
# Eq. 6: deviatoric growth per principal direction
def principal_frame(stress, increment=None, *, rtol: float = 1e-6):
    """Principal directions of a 2D stress, ordered (most x-like, most y-like).

    Parameters
    ----------
    stress : (2, 2) array_like, N/m
    increment : (2, 2) array_like, N/m, optional
        Used for the frame when ``stress`` is isotropic within ``rtol`` (its
        eigenvectors are then arbitrary); if both are isotropic, x and y are used.
    rtol : float

    Returns
    -------
    frame : (2, 2) ndarray
        Orthonormal columns ``e_1, e_2``.
    source : str
        ``"stress"``, ``"increment"`` or ``"axes"``.

    Examples
    --------
    >>> e, src = principal_frame([[1.0, 0.0], [0.0, 2.0]])
    >>> e.tolist(), src
    ([[1.0, 0.0], [0.0, 1.0]], 'stress')
    """
    s = np.asarray(stress, dtype=np.float64)
    if s.shape != (2, 2) or not np.all(np.isfinite(s)):
        raise InputError(f"stress must be a finite (2, 2) array, got shape {s.shape}")

    def frame_of(t):
        t = 0.5 * (t + t.T)
        w, v = np.linalg.eigh(t)
        scale = max(abs(w).max(), 1e-300)
        if w[1] - w[0] <= rtol * scale:
            return None
        if abs(v[0, 0]) < abs(v[0, 1]):
            v = v[:, ::-1]
        for k in range(2):
            if v[np.argmax(np.abs(v[:, k])), k] < 0:
                v[:, k] *= -1
        return v

    e = frame_of(s)
    if e is not None:
        return e, "stress"
    if increment is not None:
        e = frame_of(np.asarray(increment, dtype=np.float64))
        if e is not None:
            return e, "increment"
    return np.eye(2), "axes"


@dataclass(frozen=True)
class DirectionGrowth(_Result):
    """Eq. 6 along one principal direction ``e``.

    Attributes
    ----------
    label : str
        ``"x"``/``"y"`` when ``e`` is within 10 degrees of that axis, else ``"e1"``/``"e2"``.
    vector : (float, float)
    angle_deg : float
        Angle of the axis ``e`` from the x axis, degrees in (-45, 135].
    sigma, dsigma : float, N/m
        ``e . sigma_ref . e`` and ``e . (sigma_cur - sigma_ref) . e``.
    fit : SlopeFit
        Regression of ``df_i`` on ``f_i dsigma / sigma``, ``f_i = |f . e|``.
    bins : BinnedMeans
    f, x, df : ndarray (left out of to_dict unless asked)
    """

    label: str
    vector: tuple[float, float]
    angle_deg: float
    sigma: float
    dsigma: float
    fit: SlopeFit
    bins: BinnedMeans
    f: np.ndarray = _data()
    x: np.ndarray = _data()
    df: np.ndarray = _data()


@dataclass(frozen=True)
class DeviatoricResult(_Result):
    """Eq. 6 test ``df_i / f_i = d sigma_i / sigma_i`` along both principal directions.

    Attributes
    ----------
    directions : tuple of DirectionGrowth
        Most x-like direction first.
    frame_source : str
        Where the principal frame came from (see :func:`principal_frame`).
    p_ref, q_over_p_ref : float
        Mean stress (N/m) and ``q/p`` of the reference state.
    opposite_signs : bool
        Whether the two ``dsigma`` have opposite signs (the paper's isobaric case).
    n : int
        Persisting contacts.
    match : dict
    verdict : str
        Both directions consistent with slope 1, or which are not.
    """

    test: str
    which_frame: str
    frame_source: str
    step_ref: int
    step_cur: int
    p_ref: float
    q_over_p_ref: float
    opposite_signs: bool
    n: int
    directions: tuple[DirectionGrowth, ...]
    match: dict
    prediction: float
    verdict: str

    def summary(self) -> str:
        lines = [
            f"{self.test}: frame '{self.which_frame}' (principal directions of the "
            f"{self.frame_source}), steps {self.step_ref} -> {self.step_cur}",
            f"  p = {self.p_ref:.6g} N/m, q/p = {self.q_over_p_ref:.4g}, "
            f"{self.n} persisting contacts ({100 * self.match['persisting_fraction_ref']:.1f}%"
            " of reference)",
        ]
        for d in self.directions:
            lines.append(
                f"  {d.label} (angle {d.angle_deg:.1f} deg): sigma {d.sigma:.5g} N/m, "
                f"d sigma {d.dsigma:+.4g} N/m; slope {d.fit.slope:.4g} +/- "
                f"{d.fit.halfwidth:.2g} (HC3 CI {_ci_text(d.fit.ci)}, classical "
                f"{_ci_text(d.fit.ci_classical)}), R^2 {d.fit.r2:.3f}"
            )
        lines.append(f"  verdict: {self.verdict}")
        return "\n".join(lines)


def _angle_label(v, k):
    # an axis, not a vector: fold into (-45, 135] so x-like axes read ~0 and y-like ~90
    ang = math.degrees(math.atan2(v[1], v[0])) % 180.0
    if ang > 135.0:
        ang -= 180.0
    if abs(ang) <= 10:
        return "x", ang
    if abs(ang - 90) <= 10:
        return "y", ang
    return f"e{k + 1}", ang


def _frame_for(frame, s0, ds):
    """Principal frame (columns) and a description, for Eq. 6 (see deviatoric_growth)."""
    names = {"stress": "reference stress", "increment": "stress increment"}
    if isinstance(frame, str):
        if frame == "mean":
            e, src = principal_frame(s0 + 0.5 * ds, ds)
            return e, {"stress": "mean stress of the two states"}.get(src, names.get(src, src))
        if frame == "stress":
            e, src = principal_frame(s0, ds)
            return e, names.get(src, src)
        if frame == "increment":
            e, src = principal_frame(ds, s0)
            return e, {"stress": "stress increment", "increment": "reference stress"}.get(src, src)
        if frame == "axes":
            return np.eye(2), "x-y axes"
        raise InputError(
            f"frame must be 'mean', 'stress', 'increment', 'axes' or a (2, 2) array, got {frame!r}"
        )
    e = np.asarray(frame, dtype=np.float64)
    if e.shape != (2, 2) or not np.allclose(e.T @ e, np.eye(2), rtol=0, atol=1e-9):
        raise InputError("frame must have orthonormal columns, shape (2, 2)")
    return e, "given frame"


def deviatoric_growth(
    ref: Snapshot,
    cur: Snapshot,
    *,
    frame="mean",
    n_bins: int = 10,
    alpha: float = 0.05,
    match: ContactMatch | None = None,
) -> DeviatoricResult:
    """Eq. 6 of the paper, ``df_i / f_i = d sigma_i / sigma_i``, per principal direction.

    The frame is that of the measured stress (eigenvectors), by default of the mean
    of the two states' stresses: that is the reference frame when the increment is
    small against the deviator (the paper's case), and the increment's frame when
    the reference is nearly isotropic (the start of an isobaric path), where the
    reference's own eigenvectors are set by noise. Components are
    ``f_i = |f . e_i|`` for the persisting contacts, ``sigma_i = e_i . sigma_ref . e_i``
    and ``d sigma_i = e_i . (sigma_cur - sigma_ref) . e_i``; one regression of
    ``df_i`` on ``f_i d sigma_i / sigma_i`` per direction, slope 1 predicted. The
    increments may have opposite signs (isobaric loading).

    Parameters
    ----------
    ref, cur : Snapshot
    frame : {"mean", "stress", "increment", "axes"} or (2, 2) array_like
        Principal frame of the mean measured stress of the two states (default), of
        the reference state's measured stress, of the stress increment, the x-y
        axes, or explicit orthonormal columns. Isotropic tensors fall back to the
        increment's frame, then to the axes; ``frame_source`` says which was used.
    n_bins : int
    alpha : float
    match : ContactMatch, optional

    Returns
    -------
    DeviatoricResult

    Raises
    ------
    DegenerateDataError
        A principal stress <= 0, ``d sigma_i = 0`` along a direction, or fewer than 3
        persisting contacts.

    Examples
    --------
    A reference at q/p = 0.1 without shear, then d sigma_y = -d sigma_x (isobaric):

    >>> from forcenet.data import make_packing, scaled_sequence
    >>> s = make_packing(150, seed=2)
    >>> s = s.with_(stress=np.diag([900.0, 1100.0]))
    >>> a, b = scaled_sequence(s, [(900.0, 1100.0), (890.0, 1110.0)])
    >>> r = deviatoric_growth(a, b)
    >>> [(d.label, round(d.fit.slope, 9)) for d in r.directions], r.opposite_signs
    ([('x', 1.0), ('y', 1.0)], True)
    """
    alpha = _check_alpha(alpha)
    check_same_system(ref, cur)
    m = _as_match(ref, cur, match)
    _persisting(m, "Eq. 6")
    s0 = 0.5 * (ref.stress + ref.stress.T)
    ds = 0.5 * (cur.stress + cur.stress.T) - s0
    e, source = _frame_for(frame, s0, ds)
    c0 = np.abs(ref.contacts.components(e))[m.ref_index]
    c1 = np.abs(cur.contacts.components(e))[m.cur_index]
    dirs = []
    for k in range(2):
        v = e[:, k]
        label, ang = _angle_label(v, k)
        sig = float(v @ s0 @ v)
        dsig = float(v @ ds @ v)
        if not sig > 0:
            raise DegenerateDataError(
                f"principal stress along {label} is {sig!r} N/m; Eq. 6 needs compression > 0"
            )
        if abs(dsig) <= 1e-12 * sig:
            raise DegenerateDataError(
                f"d sigma = 0 along {label} (sigma = {sig:.6g} N/m in both states); Eq. 6 "
                "needs a stress change along every principal direction"
            )
        f, df = c0[:, k], c1[:, k] - c0[:, k]
        # Eq. 6 of the paper: df_i/f_i = d sigma_i / sigma_i
        x = f * (dsig / sig)
        fit = fit_proportional(x, df, prediction=1.0, alpha=alpha, pairs=_pairs(ref, m.ref_index))
        dirs.append(
            DirectionGrowth(
                label=label,
                vector=(float(v[0]), float(v[1])),
                angle_deg=ang,
                sigma=sig,
                dsigma=dsig,
                fit=fit,
                bins=binned_means(f, x, df, n_bins=n_bins),
                f=f,
                x=x,
                df=df,
            )
        )
    bad = [d.label for d in dirs if not d.fit.consistent]
    pc = _pct(alpha)
    verdict = (
        f"consistent with slope 1 along both principal directions at {pc} (HC3)"
        if not bad
        else f"slope 1 rejected at {pc} (HC3) along {', '.join(bad)}"
    )
    return DeviatoricResult(
        test="Eq. 6 deviatoric growth df_i/f_i = d sigma_i/sigma_i",
        which_frame=frame if isinstance(frame, str) else "given",
        frame_source=source,
        step_ref=ref.step,
        step_cur=cur.step,
        p_ref=ref.pressure,
        q_over_p_ref=ref.deviator_ratio,
        opposite_signs=bool(dirs[0].dsigma * dirs[1].dsigma < 0),
        n=m.n_persisting,
        directions=tuple(dirs),
        match=m.to_dict(),
        prediction=1.0,
        verdict=verdict,
    )


# ---------------------------------------------------------------------------------------
# Growth kernel df = c f^a
@dataclass(frozen=True)
class KernelResult(_Result):
    """Exponent of the growth kernel ``E[df | f] = c (f / f_scale)^a``.

    Attributes
    ----------
    exponent, se, ci : float, float, (float, float)
        ``a``, its HC3 sandwich standard error and t interval (n - 2 dof).
    amplitude, amplitude_ci : float, (float, float)
        ``c``: the mean increment at ``f = f_scale`` (units of df).
    f_scale : float
        Median of f (units of f); makes ``c`` well defined and the fit well conditioned.
    n : int
        Points with ``f > 0`` used.
    n_dropped : int
        Points with ``f <= 0`` left out (``f^a`` is undefined there).
    r2 : float
        ``1 - RSS / TSS`` of the fitted kernel.
    p_value : float
        Two-sided test of ``a == prediction``.
    """

    exponent: float
    se: float
    ci: tuple[float, float]
    amplitude: float
    amplitude_ci: tuple[float, float]
    f_scale: float
    n: int
    n_dropped: int
    r2: float
    p_value: float
    prediction: float
    alpha: float
    method: str
    verdict: str

    def summary(self) -> str:
        return "\n".join(
            [
                f"growth kernel df = c (f/{self.f_scale:.4g})^a: a = {self.exponent:.4g} "
                f"+/- {0.5 * (self.ci[1] - self.ci[0]):.2g} ({_pct(self.alpha)} CI "
                f"{_ci_text(self.ci)}), c = {self.amplitude:.4g} {_ci_text(self.amplitude_ci)}, "
                f"n = {self.n}, R^2 = {self.r2:.4f}",
                f"  method: {self.method}",
                f"  verdict: {self.verdict} (p = {self.p_value:.3g})",
            ]
        )


def _kernel_rss(u_log, y, w, a):
    """Profiled weighted RSS over exponents ``a`` (closed-form c for each a)."""
    g = np.exp(np.multiply.outer(a, u_log))
    wy = w * y
    sgy = g @ wy
    sgg = (g * g) @ w
    return float(y @ wy) - sgy * sgy / sgg


def _kernel_nls(ul, y, w, lo, hi):
    """Weighted NLS of y = c exp(a ul): grid, then bounded refinement. Returns a, c."""
    from scipy.optimize import minimize_scalar

    grid = np.linspace(lo, hi, 161)
    rss = _kernel_rss(ul, y, w, grid)
    k = int(np.argmin(rss))
    a_lo, a_hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    opt = minimize_scalar(
        lambda a: _kernel_rss(ul, y, w, np.array([a]))[0],
        bounds=(a_lo, a_hi),
        method="bounded",
        options={"xatol": 1e-10},
    )
    a = float(opt.x)
    if a - lo < 1e-6 * (hi - lo) or hi - a < 1e-6 * (hi - lo):
        raise DegenerateDataError(
            f"kernel exponent at the search bound ({a:.4g} in [{lo}, {hi}]); not identified"
        )
    g = np.exp(a * ul)
    return a, float((w * g) @ y / ((w * g) @ g))


def fit_kernel(
    f,
    df,
    *,
    prediction: float = 1.0,
    alpha: float = 0.05,
    weights: str = "fgls",
    bounds: tuple[float, float] = (-3.0, 5.0),
) -> KernelResult:
    """Exponent ``a`` of the growth kernel ``E[df | f] = c (f / f_scale)^a``.

    A least-squares (M-) estimate of the conditional mean, so no logarithm of ``df``
    is taken and negative increments (unloading, decreasing components) are fine;
    ``c`` is profiled out in closed form and ``a`` found by a grid and a bounded
    scalar search. With ``weights="fgls"`` (default) it is a two-step feasible
    weighted fit: the variance function ``Var(df | f)`` is estimated as the mean
    squared residual of the unweighted fit in up to 10 quantile bins of f (at least
    25 points per bin; fewer than 50 points stay unweighted) and the fit is repeated
    with the inverse variances as weights. The scatter of df grows with f in
    granular data, and unweighted least squares then lets the few strongest contacts
    dominate both the estimate and its error, whose sandwich estimate is biased low
    (coverage about 92% for n = 500 in our calibration, against about 95% with the
    weights, which also shrink the standard error about threefold). Either way
    the covariance is the HC3-type sandwich
    ``(J'WJ)^-1 J'W diag(e^2 / (1 - h)^2) WJ (J'WJ)^-1`` with
    ``J = [g, c g ln u]`` (``u = f / f_scale``, ``g = u^a``), valid whatever the true
    variance; the interval is a t interval on n - 2 degrees of freedom.

    Parameters
    ----------
    f : (n,) array_like
        Current values (> 0 used).
    df : (n,) array_like
        Increments, any sign.
    prediction : float
        Exponent under the hypothesis (1: linear preferential growth).
    alpha : float
    weights : {"fgls", "none"}
    bounds : (float, float)
        Search interval for ``a``; an optimum at a bound raises DegenerateDataError.

    Returns
    -------
    KernelResult

    Raises
    ------
    DegenerateDataError
        Fewer than 5 usable points, no spread in f, no growth signal (c = 0 makes a
        unidentifiable) or an optimum at the search bound.

    Examples
    --------
    >>> f = np.linspace(0.5, 3.0, 40)
    >>> r = fit_kernel(f, -0.1 * f**1.5 * (1 + 0.01 * np.sin(7 * f)))
    >>> round(r.exponent, 1), r.ci[0] < 1.5 < r.ci[1]
    (1.5, True)
    """
    alpha = _check_alpha(alpha)
    if weights not in ("fgls", "none"):
        raise InputError(f"weights must be 'fgls' or 'none', got {weights!r}")
    f, y = _clean_xy(f, df, "f", "df")
    ok = f > 0
    n_drop = int((~ok).sum())
    f, y = f[ok], y[ok]
    n = f.size
    if n < 5:
        raise DegenerateDataError(f"the growth kernel needs >= 5 points with f > 0, got {n}")
    fs = float(np.median(f))
    ul = np.log(f / fs)
    if np.ptp(ul) == 0:
        raise DegenerateDataError("f has no spread; the kernel exponent is not identified")
    lo, hi = (float(b) for b in bounds)
    if not lo < prediction < hi:
        raise InputError(f"bounds {bounds!r} must contain the prediction {prediction!r}")
    tss = float(np.sum((y - y.mean()) ** 2))
    if tss == 0:
        raise DegenerateDataError("df has no spread; the kernel exponent is not identified")
    w = np.ones(n)
    a, c = _kernel_nls(ul, y, w, lo, hi)
    nb = 0
    if weights == "fgls":
        e2 = (y - c * np.exp(a * ul)) ** 2
        # variance function from the first stage: mean squared residual in quantile
        # bins of f (captures both a multiplicative scatter and an additive floor)
        nb = int(min(10, n // 25))
        if nb >= 2:
            edges = np.quantile(ul, np.linspace(0, 1, nb + 1))
            b = np.clip(np.searchsorted(edges, ul, "right") - 1, 0, nb - 1)
            cnt = np.maximum(np.bincount(b, minlength=nb), 1)
            v = np.bincount(b, e2, nb) / cnt
            v = np.log(np.maximum(v, 1e-12 * max(float(v.max()), 1e-300)))
            xc = np.bincount(b, ul, nb) / cnt
            # piecewise linear in (log f, log variance), flat below the first bin
            # centre and extrapolated linearly above the last, so that a power-law
            # rise of the scatter among the strongest contacts is followed; no point
            # gets more weight than the best-determined bin
            lv = np.interp(ul, xc, v)
            hi_s = max((v[-1] - v[-2]) / max(xc[-1] - xc[-2], 1e-12), 0.0)
            lv = np.where(ul > xc[-1], v[-1] + hi_s * (ul - xc[-1]), lv)
            lv = np.clip(lv, v.min(), v.max() + 10.0)
            w = np.exp(-(lv - lv.max()))
            w /= w.mean()
            a, c = _kernel_nls(ul, y, w, lo, hi)
    g = np.exp(a * ul)
    e = y - c * g
    J = np.column_stack([g, c * g * ul])
    jtj = (J * w[:, None]).T @ J
    dsc = np.sqrt(np.maximum(np.diag(jtj), 1e-300))
    if c == 0 or np.linalg.cond(jtj / np.outer(dsc, dsc)) > 1e12:
        raise DegenerateDataError("no growth signal (c = 0); the kernel exponent is not identified")
    bread = np.linalg.inv(jtj)
    h = w * np.einsum("ij,jk,ik->i", J, bread, J)
    if np.max(h) >= 1 - 1e-10:
        raise DegenerateDataError("a single point has leverage 1; sandwich errors undefined")
    s = w * e / (1 - h)
    meat = (J * (s * s)[:, None]).T @ J
    cov = bread @ meat @ bread
    se_c, se_a = (_floor(math.sqrt(max(v, 0.0)), est) for v, est in zip(np.diag(cov), (c, a)))
    t = float(stats.t.ppf(1 - alpha / 2, n - 2))
    ci = (a - t * se_a, a + t * se_a)
    if se_a > 0:
        pv = float(2 * stats.t.sf(abs(a - prediction) / se_a, n - 2))
    else:
        pv = 1.0 if a == prediction else 0.0
    how = (
        f"two-step weighted NLS (variance function from first-stage residuals in "
        f"{nb} quantile bins of f)"
        if nb >= 2
        else "unweighted NLS"
    )
    return KernelResult(
        exponent=a,
        se=se_a,
        ci=ci,
        amplitude=c,
        amplitude_ci=(c - t * se_c, c + t * se_c),
        f_scale=fs,
        n=n,
        n_dropped=n_drop,
        r2=float(1 - np.sum(e**2) / tss),
        p_value=pv,
        prediction=float(prediction),
        alpha=alpha,
        method=f"{how} on E[df|f] = c (f/f_scale)^a, HC3 sandwich covariance, t interval",
        verdict=_verdict(ci, a, prediction, alpha, "exponent").replace("HC3 CI", "CI"),
    )


def growth_kernel(
    ref: Snapshot,
    cur: Snapshot,
    *,
    which: str = "total",
    alpha: float = 0.05,
    weights: str = "fgls",
    match: ContactMatch | None = None,
) -> KernelResult:
    """Kernel exponent ``a`` of ``df = c f^a`` over the persisting contacts of two states.

    See :func:`fit_kernel`. ``a = 1`` is linear preferential growth (Eq. 1).

    Examples
    --------
    >>> from forcenet.data import make_packing, scaled_sequence
    >>> a, b = scaled_sequence(make_packing(100, seed=1), [200.0, 210.0])
    >>> round(growth_kernel(a, b).exponent, 6)
    1.0
    """
    which = _check_which(which)
    check_same_system(ref, cur)
    m = _as_match(ref, cur, match)
    _persisting(m, "the growth kernel")
    f = ref.contacts.magnitude(which)[m.ref_index]
    df = cur.contacts.magnitude(which)[m.cur_index] - f
    return fit_kernel(f, df, alpha=alpha, weights=weights)


# ---------------------------------------------------------------------------------------
# Trajectory analyses: prepare / per-frame / conclude
def _frames(traj) -> Sequence:
    if isinstance(traj, Snapshot):
        raise InputError("expected a sequence of Snapshots (a trajectory), got one Snapshot")
    try:
        n = len(traj)
    except TypeError:
        traj = list(traj)
        n = len(traj)
    if n < 2:
        raise DegenerateDataError(f"a trajectory analysis needs >= 2 states, got {n}")
    return traj


def _indices(n: int, start, stop, step) -> list[int]:
    idx = list(range(n))[slice(start, stop, step)]
    if len(idx) < 2:
        raise DegenerateDataError(
            f"frame selection start={start}, stop={stop}, step={step} of {n} frames leaves "
            f"{len(idx)} state(s); need >= 2"
        )
    return idx


class _TrajectoryAnalysis:
    """Template of every analysis over a trajectory (after MDAnalysis' AnalysisBase):
    ``_prepare(first)``, ``_per_frame(index, snapshot)``, ``_conclude() -> result``.
    Frames are read once each, in order, so lazy trajectories stay lazy."""

    def run(self, traj, indices):
        first = None
        for k in indices:
            s = traj[k]
            if first is None:
                first = s
                self._prepare(k, s)
            else:
                check_same_system(first, s)
                self._per_frame(k, s)
        return self._conclude()

    def _prepare(self, index, snapshot):  # pragma: no cover - interface
        raise NotImplementedError

    def _per_frame(self, index, snapshot):  # pragma: no cover - interface
        raise NotImplementedError

    def _conclude(self):  # pragma: no cover - interface
        raise NotImplementedError


# ---------------------------------------------------------------------------------------
# Eq. 5: collapse over a sequence of states
@dataclass(frozen=True)
class CollapseState(_Result):
    """One state of the Eq. 5 collapse against the reference.

    ``ratio = (f / f0) / (p / p0)`` for the contacts persisting from the reference
    (``f0 > 0``): Eq. 5 predicts 1 for every contact.
    """

    index: int
    step: int
    p: float
    p_ratio: float
    n_persisting: int
    persisting_fraction_ref: float
    persisting_fraction_cur: float
    ratio_median: float
    ratio_q25: float
    ratio_q75: float
    f_ratio_mean: float
    f_ratio_se: float


@dataclass(frozen=True)
class CollapseResult(_Result):
    """Eq. 5 collapse ``f(p) = f0 p / p0`` over a sequence of states.

    Attributes
    ----------
    p0 : float, N/m
        Measured reference pressure.
    states : tuple of CollapseState
        Every state except the reference, ordered by frame index.
    fit : SlopeFit
        Pooled regression of ``f / f0 - 1`` on ``p / p0 - 1`` (through (1, 1)),
        contact-clustered t interval; slope 1 predicted.
    persisting_fraction_min, persisting_fraction_mean : float
        Over states, of the reference contacts (the paper: about 92%).
    n_always : int
        Reference contacts persisting in every state.
    tracked_p : (S,) ndarray, N/m
        Pressures of all states (reference included), sorted by frame.
    tracked_f : (k, S) ndarray, N
        Forces of ``k`` contacts that persist throughout, chosen at evenly spaced
        quantiles of f0 (the paper's inset of five selected contacts).
    p_ratio, f_ratio : ndarray
        The cloud: ``p / p0`` and ``f / f0`` for every persisting contact and state.
    """

    test: str
    which: str
    ref_index: int
    ref_step: int
    p0: float
    n_ref_contacts: int
    states: tuple[CollapseState, ...]
    fit: SlopeFit
    persisting_fraction_min: float
    persisting_fraction_mean: float
    n_always: int
    tracked_f0: np.ndarray
    tracked_p: np.ndarray
    tracked_f: np.ndarray
    prediction: float
    verdict: str
    p_ratio: np.ndarray = _data()
    f_ratio: np.ndarray = _data()

    def summary(self) -> str:
        lines = [
            f"{self.test}: {len(self.states)} states against the reference (frame "
            f"{self.ref_index}, p0 = {self.p0:.6g} N/m, {self.n_ref_contacts} contacts), "
            f"{self.which} force",
            f"  persisting fraction of reference contacts: mean "
            f"{100 * self.persisting_fraction_mean:.1f}%, min "
            f"{100 * self.persisting_fraction_min:.1f}%; {self.n_always} persist throughout",
            "     p/p0   persisting   median (f/f0)/(p/p0)   IQR",
        ]
        for s in self.states:
            lines.append(
                f"  {s.p_ratio:7.4g}   {100 * s.persisting_fraction_ref:6.1f}%     "
                f"{s.ratio_median:10.4g}           [{s.ratio_q25:.4g}, "
                f"{s.ratio_q75:.4g}]"
            )
        f = self.fit
        lines.append(
            f"  pooled slope of f/f0 - 1 on p/p0 - 1: {f.slope:.4g} "
            f"(clustered CI {_ci_text(f.ci)}, n = {f.n})"
        )
        lines.append(f"  verdict: {self.verdict}")
        return "\n".join(lines)


class _Collapse(_TrajectoryAnalysis):
    def __init__(self, which, alpha, n_track):
        self.which, self.alpha, self.n_track = which, alpha, n_track

    def _prepare(self, index, ref):
        p0 = ref.pressure
        if not p0 > 0:
            raise DegenerateDataError(f"reference pressure must be > 0 N/m, got {p0!r}")
        self.ref, self.ref_index, self.p0 = ref, index, p0
        self.f0 = ref.contacts.magnitude(self.which)
        self.states, self.cloud_p, self.cloud_f, self.groups = [], [], [], []
        self.always = np.ones(len(ref.contacts), bool)
        self.series = {index: (p0, self.f0)}

    def _per_frame(self, index, s):
        m = match_contacts(self.ref, s)
        f1 = np.zeros(len(self.ref.contacts))
        f1[m.ref_index] = s.contacts.magnitude(self.which)[m.cur_index]
        present = np.zeros(len(self.ref.contacts), bool)
        present[m.ref_index] = True
        self.always &= present
        self.series[index] = (s.pressure, f1)
        ri = m.ref_index[self.f0[m.ref_index] > 0]
        pr = s.pressure / self.p0
        fr = f1[ri] / self.f0[ri]
        if ri.size >= 2:
            ratio = fr / pr
            q25, med, q75 = np.percentile(ratio, [25, 50, 75])
            fmean, fse = float(fr.mean()), float(fr.std(ddof=1) / math.sqrt(fr.size))
        else:
            raise DegenerateDataError(
                f"state {index} keeps {ri.size} of the reference contacts; Eq. 5 needs >= 2"
            )
        self.states.append(
            CollapseState(
                index=index,
                step=s.step,
                p=s.pressure,
                p_ratio=pr,
                n_persisting=m.n_persisting,
                persisting_fraction_ref=m.persisting_fraction_ref,
                persisting_fraction_cur=m.persisting_fraction_cur,
                ratio_median=float(med),
                ratio_q25=float(q25),
                ratio_q75=float(q75),
                f_ratio_mean=fmean,
                f_ratio_se=fse,
            )
        )
        self.cloud_p.append(np.full(ri.size, pr))
        self.cloud_f.append(fr)
        self.groups.append(ri)

    def _conclude(self):
        import statsmodels.api as sm

        pr = np.concatenate(self.cloud_p)
        fr = np.concatenate(self.cloud_f)
        g = np.concatenate(self.groups)
        x, y = pr - 1.0, fr - 1.0
        base = fit_proportional(x, y, alpha=self.alpha)
        # the same contacts recur in every state: cluster the errors by contact
        res = sm.OLS(y, x[:, None]).fit()
        if np.unique(g).size >= 2:
            rob = res.get_robustcov_results("cluster", groups=g, use_t=True)
            se = float(rob.bse[0])
            dof = np.unique(g).size - 1
        else:
            se, dof = base.se, base.n - 1
        t = float(stats.t.ppf(1 - self.alpha / 2, dof))
        ci = (base.slope - t * se, base.slope + t * se)
        pv = (
            float(2 * stats.t.sf(abs(base.slope - 1.0) / se, dof))
            if se > 0
            else (1.0 if base.slope == 1.0 else 0.0)
        )
        fit = SlopeFit(
            **{
                **{f.name: getattr(base, f.name) for f in fields(base)},
                "se": se,
                "ci": ci,
                "p_value": pv,
                "method": "OLS of f/f0 - 1 on p/p0 - 1 through the origin, "
                "contact-clustered t interval (classical and "
                "with-intercept columns unclustered)",
                "verdict": _verdict(ci, base.slope, 1.0, self.alpha).replace(
                    "HC3 CI", "clustered CI"
                ),
            }
        )
        order = sorted(self.series)
        tp = np.array([self.series[k][0] for k in order])
        always = np.flatnonzero(self.always & (self.f0 > 0))
        if always.size:
            srt = always[np.argsort(self.f0[always], kind="stable")]
            k = min(self.n_track, srt.size)
            pick = srt[np.unique(((np.arange(k) + 0.5) / k * srt.size).astype(int))]
        else:
            pick = np.zeros(0, np.int64)
        tf = np.array([[self.series[k][1][c] for k in order] for c in pick]).reshape(
            pick.size, len(order)
        )
        fracs = np.array([s.persisting_fraction_ref for s in self.states])
        return CollapseResult(
            test="Eq. 5 collapse f = f0 p/p0",
            which=self.which,
            ref_index=self.ref_index,
            ref_step=self.ref.step,
            p0=self.p0,
            n_ref_contacts=len(self.ref.contacts),
            states=tuple(self.states),
            fit=fit,
            persisting_fraction_min=float(fracs.min()),
            persisting_fraction_mean=float(fracs.mean()),
            n_always=int(always.size),
            tracked_f0=self.f0[pick],
            tracked_p=tp,
            tracked_f=tf,
            prediction=1.0,
            verdict=fit.verdict,
            p_ratio=pr,
            f_ratio=fr,
        )


def collapse(
    traj,
    *,
    ref: int = 0,
    start=None,
    stop=None,
    step=None,
    which: str = "total",
    alpha: float = 0.05,
    n_track: int = 5,
) -> CollapseResult:
    """Eq. 5 of the paper, ``f(p) = f0 p / p0``, over a sequence of states.

    Every selected state is matched against the reference state ``traj[ref]``
    directly (a contact lost and re-formed in between counts as persisting).

    Parameters
    ----------
    traj : sequence of Snapshot
        E.g. ``forcenet.open(path)`` or a list.
    ref : int
        Index of the reference state (p0, f0).
    start, stop, step : int, optional
        Slice of the states compared with the reference (default all).
    which : {"total", "normal"}
    alpha : float
    n_track : int
        Contacts persisting throughout whose f(p) is kept for the inset.

    Returns
    -------
    CollapseResult

    Examples
    --------
    >>> from forcenet.data import make_scaled_trajectory
    >>> traj = make_scaled_trajectory([200.0, 400.0, 600.0, 1000.0], n=100, seed=1)
    >>> r = collapse(traj)
    >>> round(r.fit.slope, 9), [round(s.ratio_median, 9) for s in r.states]
    (1.0, [1.0, 1.0, 1.0])
    """
    which = _check_which(which)
    alpha = _check_alpha(alpha)
    traj = _frames(traj)
    n = len(traj)
    ref = int(ref)
    if not -n <= ref < n:
        raise InputError(f"ref must index one of the {n} states, got {ref}")
    ref %= n
    idx = [k for k in _indices(n, start, stop, step) if k != ref]
    if not idx:
        raise DegenerateDataError("no state other than the reference was selected")
    return _Collapse(which, alpha, int(n_track)).run(traj, [ref] + idx)


# ---------------------------------------------------------------------------------------
# Growth along a path
@dataclass(frozen=True)
class PathPoint(_Result):
    """Eq. 4 and Eq. 6 between two consecutive states of a path.

    ``eq4`` / ``eq6`` are None where the test is degenerate for that pair (``note``
    says why). ``sliding_share``: share of the persisting contacts that are sliding
    in either state; ``change_share``: ``(lost + new) / (n_ref + n_cur)``.
    """

    index_ref: int
    index_cur: int
    step_ref: int
    step_cur: int
    p_ref: float
    p_cur: float
    q_over_p_ref: float
    q_over_p_cur: float
    principal_angle_deg: float
    eq4: SlopeFit | None
    eq6: tuple[tuple[str, float, SlopeFit | None], ...]
    sliding_share: float
    sliding_share_all: float
    change_share: float
    persisting_fraction_ref: float
    n_lost: int
    n_new: int
    note: str

    @property
    def p_mid(self) -> float:
        return 0.5 * (self.p_ref + self.p_cur)

    @property
    def q_over_p_mid(self) -> float:
        return 0.5 * (self.q_over_p_ref + self.q_over_p_cur)


@dataclass(frozen=True)
class GrowthPathResult(_Result):
    """The Eq. 4 / Eq. 6 slopes along a trajectory (consecutive pairs of states).

    ``kind`` is ``"hydrostatic"`` when the path changes p more than q (median over
    pairs of ``|dp|`` vs ``|dq|``), else ``"deviatoric"``; it only chooses what the
    profile plot shows first.
    """

    test: str
    which: str
    kind: str
    points: tuple[PathPoint, ...]
    n_consistent_eq4: int
    n_tested_eq4: int
    n_consistent_eq6: int
    n_tested_eq6: int
    alpha: float
    verdict: str

    def summary(self) -> str:
        lines = [
            f"{self.test}: {len(self.points)} consecutive pairs, {self.kind} path, "
            f"{self.which} force",
            "       p (N/m)   q/p    Eq.4 slope [HC3 CI]        Eq.6 slopes "
            "            sliding  changes",
        ]
        for pt in self.points:
            e4 = f"{pt.eq4.slope:6.3f} {_ci_text(pt.eq4.ci, 3):16s}" if pt.eq4 else f"{'-':24s}"
            e6 = " ".join(f"{lab}:{ft.slope:.3f}" if ft else f"{lab}:-" for lab, _, ft in pt.eq6)
            lines.append(
                f"  {pt.p_mid:11.5g} {pt.q_over_p_mid:6.3f}   {e4}  {e6:22s} "
                f"{100 * pt.sliding_share:5.1f}%  {100 * pt.change_share:5.1f}%"
            )
        lines.append(f"  verdict: {self.verdict}")
        return "\n".join(lines)


def _shear(s: Snapshot) -> float:
    """Deviator magnitude ``q = (sigma_1 - sigma_2) / 2`` of the measured stress, N/m."""
    w = np.linalg.eigvalsh(0.5 * (s.stress + s.stress.T))
    return 0.5 * float(w[1] - w[0])


class _Path(_TrajectoryAnalysis):
    def __init__(self, which, alpha, min_rel, frame):
        self.which, self.alpha, self.min_rel, self.frame = which, alpha, min_rel, frame

    def _prepare(self, index, s):
        self.prev, self.prev_index, self.points = s, index, []

    def _per_frame(self, index, s):
        a, b = self.prev, s
        m = match_contacts(a, b)
        notes = []
        eq4 = None
        p0 = a.pressure
        if m.n_persisting < 3:
            notes.append(f"{m.n_persisting} persisting contacts")
        elif not p0 > 0 or abs(b.pressure - p0) <= self.min_rel * abs(p0):
            notes.append("Eq. 4: dp ~ 0")
        elif abs(b.pressure - p0) < abs(_shear(b) - _shear(a)):
            # Eq. 4 is the hydrostatic claim; for a mainly deviatoric increment dp is
            # servo noise and Eq. 6 is the test (same rule as the CLI's --test auto)
            notes.append("Eq. 4: increment mainly deviatoric (|dp| < |dq|)")
        else:
            try:
                eq4 = hydrostatic_growth(a, b, which=self.which, alpha=self.alpha, match=m).fit
            except DegenerateDataError as exc:
                notes.append(f"Eq. 4: {exc}")
        s0 = 0.5 * (a.stress + a.stress.T)
        ds = 0.5 * (b.stress + b.stress.T) - s0
        e, _ = _frame_for(self.frame, s0, ds)
        eq6 = []
        for k in range(2):
            v = e[:, k]
            lab, _ang = _angle_label(v, k)
            sig, dsig = float(v @ s0 @ v), float(v @ ds @ v)
            ft = None
            if m.n_persisting >= 3 and sig > 0 and abs(dsig) > self.min_rel * sig:
                f = np.abs(a.contacts.components(e)[m.ref_index, k])
                g = np.abs(b.contacts.components(e)[m.cur_index, k])
                try:
                    ft = fit_proportional(
                        f * dsig / sig, g - f, alpha=self.alpha, pairs=_pairs(a, m.ref_index)
                    )
                except DegenerateDataError as exc:
                    notes.append(f"Eq. 6 {lab}: {exc}")
            else:
                notes.append(f"Eq. 6 {lab}: d sigma ~ 0")
            eq6.append((lab, dsig, ft))
        sl_a, sl_b = a.contacts.sliding, b.contacts.sliding
        if m.n_persisting:
            slide = float(np.mean(sl_a[m.ref_index] | sl_b[m.cur_index]))
        else:
            slide = 0.0
        slide_all = float(sl_b.mean()) if len(b.contacts) else 0.0
        _, ang = _angle_label(e[:, 1], 1)
        self.points.append(
            PathPoint(
                index_ref=self.prev_index,
                index_cur=index,
                step_ref=a.step,
                step_cur=b.step,
                p_ref=p0,
                p_cur=b.pressure,
                q_over_p_ref=a.deviator_ratio,
                q_over_p_cur=b.deviator_ratio,
                principal_angle_deg=ang,
                eq4=eq4,
                eq6=tuple(eq6),
                sliding_share=slide,
                sliding_share_all=slide_all,
                change_share=m.change_share,
                persisting_fraction_ref=m.persisting_fraction_ref,
                n_lost=int(m.lost.size),
                n_new=int(m.new.size),
                note="; ".join(notes),
            )
        )
        self.prev, self.prev_index = b, index

    def _conclude(self):
        pts = tuple(self.points)
        dps = [abs(p.p_cur - p.p_ref) for p in pts]
        dqs = [abs(p.q_over_p_cur * p.p_cur - p.q_over_p_ref * p.p_ref) for p in pts]
        kind = "hydrostatic" if np.median(dps) >= np.median(dqs) else "deviatoric"
        t4 = [p.eq4 for p in pts if p.eq4 is not None]
        t6 = [ft for p in pts for _, _, ft in p.eq6 if ft is not None]
        c4 = sum(f.consistent for f in t4)
        c6 = sum(f.consistent for f in t6)
        pc = _pct(self.alpha)
        verdict = (
            f"Eq. 4 consistent with slope 1 at {pc} for {c4} of {len(t4)} pairs; "
            f"Eq. 6 for {c6} of {len(t6)} direction fits (expected share if the rule "
            f"holds everywhere: about {pc})"
        )
        return GrowthPathResult(
            test="growth along a path",
            which=self.which,
            kind=kind,
            points=pts,
            n_consistent_eq4=c4,
            n_tested_eq4=len(t4),
            n_consistent_eq6=c6,
            n_tested_eq6=len(t6),
            alpha=self.alpha,
            verdict=verdict,
        )


def growth_path(
    traj,
    *,
    start=None,
    stop=None,
    step=None,
    which: str = "total",
    alpha: float = 0.05,
    min_rel: float = 1e-6,
    frame="mean",
) -> GrowthPathResult:
    """Eq. 4 and Eq. 6 slopes for every consecutive pair of states along a trajectory.

    Parameters
    ----------
    traj : sequence of Snapshot
    start, stop, step : int, optional
        Slice of the states used (consecutive pairs of the slice).
    which : {"total", "normal"}
        Force magnitude of the Eq. 4 test.
    alpha : float
    min_rel : float
        A test is skipped for a pair (left None, with a note) when its stress change
        ``|dp| / p`` (Eq. 4) or ``|d sigma_i| / sigma_i`` (Eq. 6) is at most this.
        Eq. 4 is also skipped where the increment is mainly deviatoric,
        ``|dp| < |dq|`` with ``q = (sigma_1 - sigma_2) / 2``.
    frame : str or (2, 2) array_like
        Principal frame of each pair's Eq. 6 test, as in :func:`deviatoric_growth`.

    Returns
    -------
    GrowthPathResult

    Examples
    --------
    >>> from forcenet.data import make_scaled_trajectory
    >>> traj = make_scaled_trajectory([200.0, 220.0, 250.0], n=100, seed=1)
    >>> r = growth_path(traj)
    >>> [round(p.eq4.slope, 9) for p in r.points], r.kind
    ([1.0, 1.0], 'hydrostatic')
    """
    which = _check_which(which)
    alpha = _check_alpha(alpha)
    traj = _frames(traj)
    idx = _indices(len(traj), start, stop, step)
    return _Path(which, alpha, float(min_rel), frame).run(traj, idx)

"""Regression statistics behind the growth tests: slopes, binned means, kernel exponent.

- :func:`fit_proportional` / :class:`SlopeFit` - OLS slope of ``y`` on ``x`` through
  the origin (and with an intercept), HC3 and classical t intervals, and an optional
  particle-clustered ("dyadic") interval.
- :func:`binned_means` / :class:`BinnedMeans` - means with standard errors in
  log-spaced bins of the current force (the paper's red squares).
- :func:`fit_growth_exponent` / :class:`KernelResult` - exponent ``a`` of ``E[df | f] = c f^a``
  by (two-step weighted) nonlinear least squares with an HC3-type sandwich covariance.

Nothing here knows about snapshots: every function takes plain arrays. The result base
class and the formatting / validation helpers are in ``forcenet.growth._common``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from forcenet.errors import DegenerateDataError, InputError
from forcenet.growth._common import _check_alpha, _ci_text, _pct, _Result, _verdict
from forcenet.growth._variance import _dyadic_variance, _floor

__all__ = [
    "SlopeFit",
    "BinnedMeans",
    "KernelResult",
    "fit_proportional",
    "binned_means",
    "fit_growth_exponent",
]


# ---------------------------------------------------------------------------------------
# JSON helpers shared by the result objects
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
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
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
    Samii & Assenova 2015; Cameron, Gelbach & Miller 2011): the residual scores
    ``s_c = x_c e_c / (1 - h_c) / Sxx`` of points sharing at least one particle are
    allowed to be correlated, ``V = sum_{c, d sharing a particle} s_c s_d``, computed
    as ``V = sum_p S_p^2 - sum_{pairs {i, j}, i != j} T_ij^2`` with ``S_p`` the sum of
    the scores of the points at particle p and ``T_ij`` that of the points with the
    particle pair ``{i, j}`` (two points with the same pair, such as the two force
    components of one contact, share both particles and are counted once). With one
    point per pair this is ``sum_p S_p^2 - sum_c s_c^2``. It is floored at the HC3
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
        v_hc3 = float(sc @ sc)
        v, n_part = _dyadic_variance(sc, pr)
        v = max(v, v_hc3)
        se_d = _floor(math.sqrt(v), b)
        td = float(stats.t.ppf(1 - alpha / 2, max(n_part - 1, 1)))
        dyadic = dict(se_dyadic=se_d, ci_dyadic=(b - td * se_d, b + td * se_d), n_clusters=n_part)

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

    Attributes
    ----------
    edges : (n_bins + 1,) ndarray of float64
        All bin edges, log-spaced, in units of f (empty bins included).
    f_center : (B,) ndarray of float64
        Geometric centre of each kept bin, units of f.
    count : (B,) ndarray of int64
        Points per kept bin (>= 2).
    x_mean, x_se, y_mean, y_se : (B,) ndarray of float64
        Mean and standard error of x and of y per bin.
    ratio_mean, ratio_se : (B,) ndarray of float64
        Mean and standard error of ``y / x`` per bin.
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
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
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
    prediction : float
        Exponent under the hypothesis (1: linear preferential growth).
    alpha : float
        Significance level of the intervals.
    method : str
        How the fit was made (weighted or not, covariance, interval).
    verdict : str
        One sentence: is the exponent consistent with the prediction.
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
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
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


def fit_growth_exponent(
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
    >>> r = fit_growth_exponent(f, -0.1 * f**1.5 * (1 + 0.01 * np.sin(7 * f)))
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
        w, nb = _fgls_weights(ul, y - c * np.exp(a * ul))
        if nb >= 2:
            a, c = _kernel_nls(ul, y, w, lo, hi)
    e, cov = _kernel_sandwich(ul, y, w, a, c)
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


def _fgls_weights(ul, resid):
    """Weights of the second stage of :func:`fit_growth_exponent`, and the bin count.

    The variance function comes from the first-stage residuals: mean squared residual
    in quantile bins of f (captures both a multiplicative scatter and an additive
    floor). Returns unit weights and a bin count < 2 when there are too few points.
    """
    n = ul.size
    nb = int(min(10, n // 25))
    if nb < 2:
        return np.ones(n), nb
    e2 = resid**2
    edges = np.quantile(ul, np.linspace(0, 1, nb + 1))
    b = np.clip(np.searchsorted(edges, ul, "right") - 1, 0, nb - 1)
    cnt = np.maximum(np.bincount(b, minlength=nb), 1)
    v = np.bincount(b, e2, nb) / cnt
    v = np.log(np.maximum(v, 1e-12 * max(float(v.max()), 1e-300)))
    xc = np.bincount(b, ul, nb) / cnt
    # piecewise linear in (log f, log variance), flat below the first bin centre and
    # extrapolated linearly above the last, so that a power-law rise of the scatter
    # among the strongest contacts is followed; no point gets more weight than the
    # best-determined bin
    lv = np.interp(ul, xc, v)
    hi_s = max((v[-1] - v[-2]) / max(xc[-1] - xc[-2], 1e-12), 0.0)
    lv = np.where(ul > xc[-1], v[-1] + hi_s * (ul - xc[-1]), lv)
    lv = np.clip(lv, v.min(), v.max() + 10.0)
    w = np.exp(-(lv - lv.max()))
    return w / w.mean(), nb


def _kernel_sandwich(ul, y, w, a, c):
    """Residuals and the HC3-type sandwich covariance of ``(c, a)`` of the kernel fit."""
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
    return e, bread @ meat @ bread

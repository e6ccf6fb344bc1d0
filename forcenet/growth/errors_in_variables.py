"""Errors-in-variables fits of the Eq. 4 slope when the measured forces are noisy.

Eq. 4 regresses ``df = f1 - f0`` on ``x = f0 dp / p`` (:func:`fit_proportional`). When
each measured force carries noise (photoelastic PeGS fits, a rigid solver's
indeterminacy), ``f0 = xi + e0`` enters both axes: ``x`` through ``e0 r`` and ``df``
through ``-e0`` (``r = dp / p``). The through-origin OLS slope then tends to

    b_ols = (b - A / r) / (1 + A),   A = sum var(e0) / sum xi^2,

which is the attenuation factor ``1 / (1 + A)`` of the slope ``beta = 1 + b r`` of
``f1`` on ``f0``, turned into ``b = (beta - 1) / r`` and so amplified by ``1 / r``:
1% relative noise at ``dp/p = 0.05`` already takes ``A / r = 0.002 / 0.05`` off the slope.

Two corrections, both in the plane ``(f0, f1)`` where the noise of the two states is
independent:

- :func:`fit_deming_growth` - Deming regression through the origin of ``f1`` on
  ``f0`` with the error-variance ratio ``V1 / V0`` of the stated (or measured) noise,
  ``b = (beta - 1) / r``. It assumes the scatter of ``f1`` about ``beta f0`` is all
  measurement noise; an equation error ``E = sum eps^2`` (the contacts' own scatter
  about proportional growth) biases ``beta`` by about ``E V0 / (T (V0 + V1))``
  (``T = sum xi^2``), negligible for DEM-like scatter but not for a weak signal.
- :func:`fit_simex_growth` - SIMEX (Cook & Stefanski 1994): extra noise of variance
  ``zeta var(e0)`` is added to ``f0`` (to both axes, as the real noise enters), the OLS
  slope is averaged over ``n_sim`` draws at each ``zeta`` and extrapolated to
  ``zeta = -1`` by a quadratic in ``zeta``. Valid with equation error; needs only
  ``var(e0)``.

The noise may be given per contact (``var_ref``, ``var_cur``: variances, N^2); for a
PeGS snapshot the two-sided scatter ``(f_i - f_j)^2 / 4`` of each contact (each side's
fit measures the same force; their mean is stored) estimates the variance of the stored
force. Both intervals come from the estimator's influence function, clustered by
particle exactly as :func:`fit_proportional`'s dyadic interval (contacts sharing a
particle may be correlated; floored at the contact-level variance; t on particles - 1
dof), or at contact level (t on n - 1 dof) without ``pairs``. The Deming score carries
the sampling error of measured variances; SIMEX treats them as known.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from forcenet.errors import DegenerateDataError, InputError
from forcenet.growth._common import _check_alpha, _ci_text, _pct, _Result
from forcenet.growth._variance import _dyadic_variance, _floor

__all__ = ["EIVFit", "fit_deming_growth", "fit_simex_growth", "pegs_force_variance"]

#: Extrapolation grid of SIMEX (``zeta = 0`` is the naive fit).
SIMEX_ZETAS = (0.0, 0.5, 1.0, 1.5, 2.0)


@dataclass(frozen=True)
class EIVFit(_Result):
    """An errors-in-variables estimate of the Eq. 4 slope ``b`` of ``df`` on ``f0 dp/p``.

    Attributes
    ----------
    method : {"deming", "simex"}
        Which correction was used.
    n : int
        Contacts in the fit.
    slope, se, ci : float, float, (float, float)
        Corrected slope ``b``, its (particle-clustered when ``n_clusters`` is set)
        standard error and ``(1 - alpha)`` t interval.
    p_value : float
        Two-sided t test of ``slope == prediction``.
    slope_ols : float
        The naive through-origin OLS slope on the same noisy data.
    ratio : float
        ``r = dp / p`` of the increment (``x = f0 r``).
    noise_ref, noise_cur : float, N
        Root-mean-square noise SD of the reference and later forces.
    noise_source : str
        Where the noise came from (stated, or measured PeGS two-sided scatter).
    reliability : float
        ``1 / (1 + A)``, ``A = sum var(e0) / (sum f0^2 - sum var(e0))``: the attenuation
        factor of the slope of ``f1`` on ``f0`` that the correction undoes.
    n_clusters : int or None
        Distinct particles behind the clustered interval (None: contact level).
    simex_zetas, simex_slopes : tuple of float or None
        SIMEX only: the added-noise multiples and the mean OLS slope at each.
    prediction, alpha : float
    description : str
        The estimator, the interval and its clustering, in words.
    verdict : str
        One sentence: is the corrected slope consistent with the prediction.
    """

    method: str
    n: int
    slope: float
    se: float
    ci: tuple[float, float]
    p_value: float
    slope_ols: float
    ratio: float
    noise_ref: float
    noise_cur: float
    noise_source: str
    reliability: float
    n_clusters: int | None
    prediction: float
    alpha: float
    description: str
    verdict: str
    simex_zetas: tuple[float, ...] | None = None
    simex_slopes: tuple[float, ...] | None = None

    @property
    def consistent(self) -> bool:
        """Whether the interval contains the prediction."""
        return self.ci[0] <= self.prediction <= self.ci[1]

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return "\n".join(
            [
                f"{self.method} slope {self.slope:.4g} ({_pct(self.alpha)} CI "
                f"{_ci_text(self.ci)}), naive OLS {self.slope_ols:.4g}, n = {self.n}; "
                f"noise sd {self.noise_ref:.3g} / {self.noise_cur:.3g} N "
                f"({self.noise_source}), reliability {self.reliability:.4g}",
                f"  method: {self.description}",
                f"  verdict: {self.verdict}",
            ]
        )


def pegs_force_variance(snapshot, index=None) -> np.ndarray:
    """Per-contact variance (N^2) of a PeGS snapshot's stored force, from its two sides.

    PeGS fits each disc on its own, so a disc-disc contact is measured from both sides
    (``extra["pegs_f_i"]``, ``extra["pegs_f_j"]``) and forcenet stores their mean. With
    independent side errors of equal variance, ``(f_i - f_j)^2 / 4`` is an unbiased
    estimate of the variance of that mean.

    Parameters
    ----------
    snapshot : Snapshot
        Read by :func:`forcenet.io.read_pegs` (or carrying the same extras).
    index : (n,) array_like of int, optional
        Contacts to return (e.g. the persisting ones); all by default.

    Returns
    -------
    (n,) ndarray of float64, N^2

    Raises
    ------
    InputError
        The snapshot has no ``pegs_f_i`` / ``pegs_f_j`` extras of one value per contact.

    Examples
    --------
    >>> from forcenet.io.synthetic import make_packing
    >>> s = make_packing(30, seed=1)
    >>> m = len(s.contacts)
    >>> s = s.with_(extra={"pegs_f_i": np.full(m, 1.0), "pegs_f_j": np.full(m, 1.2)})
    >>> round(float(pegs_force_variance(s)[0]), 12)
    0.01
    """
    ex = snapshot.extra or {}
    m = len(snapshot.contacts)
    arrs = []
    for key in ("pegs_f_i", "pegs_f_j"):
        a = ex.get(key)
        if a is None:
            raise InputError(
                f"noise='pegs' needs the PeGS two-sided forces extra[{key!r}] "
                f"(step {snapshot.step}); give the noise SD in N instead"
            )
        a = np.asarray(a, dtype=np.float64).ravel()
        if a.size != m or not np.all(np.isfinite(a)):
            raise InputError(
                f"extra[{key!r}] must hold {m} finite forces (one per contact), "
                f"got {a.size} values (step {snapshot.step})"
            )
        arrs.append(a)
    v = 0.25 * (arrs[0] - arrs[1]) ** 2
    return v if index is None else v[np.asarray(index)]


# ---------------------------------------------------------------------------------------
def _inputs(f0, f1, ratio, var_ref, var_cur, pairs):
    f0 = np.asarray(f0, dtype=np.float64).ravel()
    f1 = np.asarray(f1, dtype=np.float64).ravel()
    n = f0.size
    if f1.shape != f0.shape:
        raise InputError(f"f0 and f1 must have the same length, got {n} and {f1.size}")
    if not (np.all(np.isfinite(f0)) and np.all(np.isfinite(f1))):
        raise InputError("f0 and f1 must be finite")
    if n < 3:
        raise DegenerateDataError(f"a slope needs at least 3 points, got {n}")
    r = float(ratio)
    if not (math.isfinite(r) and r != 0.0):
        raise InputError(f"ratio dp/p must be finite and non-zero, got {ratio!r}")
    out = []
    for name, v in (("var_ref", var_ref), ("var_cur", var_cur)):
        a = np.broadcast_to(np.asarray(v, dtype=np.float64), f0.shape).astype(np.float64)
        if not (np.all(np.isfinite(a)) and np.all(a >= 0)):
            raise InputError(f"{name} must be finite variances >= 0 (N^2), got {v!r}")
        out.append(a)
    if pairs is not None:
        pr = np.asarray(pairs)
        if pr.shape != (n, 2) or pr.dtype.kind not in "iu" or pr.min() < 0:
            raise InputError(f"pairs must be (n, 2) non-negative ints, got shape {pr.shape}")
        pairs = pr
    if float(f0 @ f0) == 0.0 or np.ptp(f0) == 0.0:
        raise DegenerateDataError(f"f0 has no spread (all {n} values equal {f0[0]!r})")
    return f0, f1, r, out[0], out[1], pairs


def _interval(b, sc, pairs, alpha, n):
    """Standard error and t interval of ``b`` from its per-contact scores ``sc``:
    particle-clustered (dyadic, floored at the contact-level variance) with ``pairs``,
    as in :func:`fit_proportional`."""
    v_c = float(sc @ sc)
    if pairs is None:
        dof, n_part, v = n - 1, None, v_c
    else:
        v, n_part = _dyadic_variance(sc, pairs)
        v = max(v, v_c)
        dof = max(n_part - 1, 1)
    se = _floor(math.sqrt(v), b)
    t = float(stats.t.ppf(1 - alpha / 2, dof))
    return se, (b - t * se, b + t * se), n_part, dof


def _finish(method, b, se, ci, dof, *, prediction, alpha, **kw) -> EIVFit:
    p = float(2 * stats.t.sf(abs(b - prediction) / se, dof)) if se > 0 else float(b == prediction)
    pc = _pct(alpha)
    if ci[0] <= prediction <= ci[1]:
        verdict = f"consistent with slope {prediction:g} at {pc} ({method} CI {_ci_text(ci)})"
    else:
        verdict = (
            f"slope {prediction:g} rejected at {pc}: {method} estimate {b:.4g}, "
            f"CI {_ci_text(ci)} excludes it"
        )
    vals = [b, se, *ci, p]
    if not all(map(math.isfinite, vals)):
        raise DegenerateDataError(f"the {method} fit produced a non-finite value; data degenerate")
    return EIVFit(
        method=method,
        slope=float(b),
        se=float(se),
        ci=(float(ci[0]), float(ci[1])),
        p_value=p,
        prediction=float(prediction),
        alpha=alpha,
        verdict=verdict,
        **kw,
    )


def _common_kw(f0, f1, r, v0, v1, source, n_part):
    n = f0.size
    sxx = float(f0 @ f0)
    x = f0 * r
    df = f1 - f0
    b_ols = float(x @ df / (x @ x))
    V0 = float(v0.sum())
    A = V0 / max(sxx - V0, 1e-300 * sxx)
    return dict(
        n=n,
        slope_ols=b_ols,
        ratio=r,
        noise_ref=math.sqrt(V0 / n),
        noise_cur=math.sqrt(float(v1.sum()) / n),
        noise_source=source,
        reliability=1.0 / (1.0 + A),
        n_clusters=n_part,
    )


def fit_deming_growth(
    f0,
    f1,
    ratio: float,
    *,
    var_ref,
    var_cur,
    measured: bool = False,
    prediction: float = 1.0,
    alpha: float = 0.05,
    pairs=None,
    noise_source: str = "stated",
) -> EIVFit:
    """Eq. 4 slope by Deming regression through the origin of ``f1`` on ``f0``.

    ``beta`` minimises ``sum (f1 - beta f0)^2 / (V1 + beta^2 V0)`` with ``V0``, ``V1``
    the summed noise variances of the two states: the root of
    ``V0 Sxy beta^2 + (V1 Sxx - V0 Syy) beta - V1 Sxy = 0`` of the sign of ``Sxy``
    (uncentred sums of ``x = f0``, ``y = f1``); with ``V0 = 0`` it is the OLS slope.
    The Eq. 4 slope is ``b = (beta - 1) / r``, ``r = dp / p``. Only the ratio
    ``V1 / V0`` matters, and heteroscedastic noise is fine as long as the ratio holds
    in aggregate. The standard error is the sandwich of the estimating equation
    ``sum_c (y_c - beta x_c)(V1 x_c + beta V0 y_c) = 0``, each contact's score
    inflated by ``1 / (1 - h_c)``, ``h_c = x_c^2 / Sxx`` (HC3-type), clustered by
    particle with ``pairs``; with ``measured=True`` the score also carries each
    contact's share of ``V0``, ``V1`` (their sampling error).

    Parameters
    ----------
    f0, f1 : (n,) array_like, N
        Measured forces of the persisting contacts in the reference and later state.
    ratio : float
        ``dp / p`` of the increment.
    var_ref, var_cur : float or (n,) array_like, N^2
        Noise variance of each reference / later force.
    measured : bool
        Whether the variances were measured from the data (e.g. PeGS two-sided
        scatter) rather than stated; adds their sampling error to the interval.
    prediction : float
        Slope ``b`` under the hypothesis (1 for Eq. 4).
    alpha : float
        ``1 - confidence level``.
    pairs : (n, 2) array_like of int, optional
        Particle ids of each contact, for the particle-clustered interval.
    noise_source : str
        Recorded in the result.

    Returns
    -------
    EIVFit

    Raises
    ------
    InputError
        Mismatched lengths, non-finite values, negative variances, ``ratio == 0``.
    DegenerateDataError
        Fewer than 3 contacts, no spread, or no noise in ``f0`` and ``f1``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> xi = rng.exponential(1.0, 4000)
    >>> f0 = xi + rng.normal(0, 0.1, xi.size)
    >>> f1 = 1.05 * xi + rng.normal(0, 0.1, xi.size)
    >>> r = fit_deming_growth(f0, f1, 0.05, var_ref=0.01, var_cur=0.01)
    >>> round(r.slope_ols, 2), r.ci[0] < 1.0 < r.ci[1]
    (0.91, True)
    """
    alpha = _check_alpha(alpha)
    x, y, r, v0, v1, pairs = _inputs(f0, f1, ratio, var_ref, var_cur, pairs)
    n = x.size
    V0, V1 = float(v0.sum()), float(v1.sum())
    if V0 == 0.0 and V1 == 0.0:
        raise DegenerateDataError("Deming regression needs noise in f0 or f1; both are 0")
    sxx, syy, sxy = float(x @ x), float(y @ y), float(x @ y)
    if sxy == 0.0:
        raise DegenerateDataError("f0 and f1 are uncorrelated (sum f0 f1 = 0); no slope")
    # root of V0 Sxy b^2 + (V1 Sxx - V0 Syy) b - V1 Sxy = 0 with the sign of Sxy,
    # written without cancellation for either sign of the middle coefficient
    q = V1 * sxx - V0 * syy
    disc = math.sqrt(q * q + 4.0 * V0 * V1 * sxy * sxy)
    if q <= 0:
        beta = (disc - q) / (2.0 * V0 * sxy)
    else:
        beta = 2.0 * V1 * sxy / (q + disc)  # = (disc - q) / (2 V0 Sxy); also V0 = 0
    D = V1 * sxx + 2.0 * beta * V0 * sxy - V0 * syy
    if not D > 0:
        raise DegenerateDataError("the Deming estimating equation is flat at its root")
    e = y - beta * x
    psi = e * (V1 * x + beta * V0 * y)
    if measured:
        psi = psi + float(e @ x) * (v1 - V1 / n) + beta * float(e @ y) * (v0 - V0 / n)
    h = x * x / sxx
    sc = psi / (1.0 - h) / D / r
    b = (beta - 1.0) / r
    se, ci, n_part, dof = _interval(b, sc, pairs, alpha, n)
    where = f"particle-clustered over {n_part} particles" if n_part else "contact level"
    return _finish(
        "deming",
        b,
        se,
        ci,
        dof,
        prediction=prediction,
        alpha=alpha,
        description=(
            f"Deming regression through the origin of f1 on f0, error-variance ratio "
            f"V1/V0 = {V1 / V0 if V0 else math.inf:.4g}, b = (beta - 1) / (dp/p); "
            f"sandwich SE of the estimating equation ({where}"
            + (", with the sampling error of the measured variances" if measured else "")
            + "), t interval"
        ),
        **_common_kw(x, y, r, v0, v1, noise_source, n_part),
    )


def fit_simex_growth(
    f0,
    f1,
    ratio: float,
    *,
    var_ref,
    var_cur=0.0,
    prediction: float = 1.0,
    alpha: float = 0.05,
    pairs=None,
    n_sim: int = 50,
    rng=None,
    noise_source: str = "stated",
) -> EIVFit:
    """Eq. 4 slope by SIMEX: extra noise on ``f0``, then extrapolation to none.

    At each ``zeta`` of ``SIMEX_ZETAS`` the OLS slope of ``df* = f1 - f0*`` on
    ``x* = f0* r`` with ``f0* = f0 + sqrt(zeta var_ref) Z`` (the added noise enters
    both axes, as the real noise does) is averaged over ``n_sim`` draws; a quadratic
    in ``zeta`` fitted to those means is evaluated at ``zeta = -1``. Noise in ``f1``
    alone does not bias OLS, so ``var_cur`` is only reported. The estimator is linear
    in the means, ``b = sum_k w_k b(zeta_k)``, and its influence function is the same
    combination of the draws' mean OLS scores, clustered by particle with ``pairs``
    as in :func:`fit_proportional` (the variances are treated as known).

    Parameters
    ----------
    f0, f1 : (n,) array_like, N
        Measured forces of the persisting contacts in the two states.
    ratio : float
        ``dp / p`` of the increment.
    var_ref : float or (n,) array_like, N^2
        Noise variance of each reference force.
    var_cur : float or (n,) array_like, N^2
        Noise variance of each later force (reported only).
    prediction, alpha : float
    pairs : (n, 2) array_like of int, optional
    n_sim : int
        Draws per ``zeta`` (>= 2).
    rng : int, Generator or None
        Seed of the added noise.
    noise_source : str
        Recorded in the result.

    Returns
    -------
    EIVFit
        With ``simex_zetas`` / ``simex_slopes``.

    Raises
    ------
    InputError, DegenerateDataError
        As :func:`fit_deming_growth`; also ``n_sim < 2`` or no noise in ``f0``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> xi = rng.exponential(1.0, 4000)
    >>> f0 = xi + rng.normal(0, 0.1, xi.size)
    >>> f1 = 1.05 * xi + rng.normal(0, 0.1, xi.size)
    >>> r = fit_simex_growth(f0, f1, 0.05, var_ref=0.01, rng=1)
    >>> r.ci[0] < 1.0 < r.ci[1], r.slope_ols < r.ci[0]
    (True, True)
    """
    alpha = _check_alpha(alpha)
    f0, f1, r, v0, v1, pairs = _inputs(f0, f1, ratio, var_ref, var_cur, pairs)
    n_sim = int(n_sim)
    if n_sim < 2:
        raise InputError(f"n_sim must be >= 2, got {n_sim}")
    if float(v0.sum()) == 0.0:
        raise DegenerateDataError("SIMEX needs noise in f0 (var_ref = 0 everywhere)")
    rng = np.random.default_rng(rng)
    n = f0.size
    zetas = np.asarray(SIMEX_ZETAS)
    sd = np.sqrt(v0)
    means = np.empty(zetas.size)
    scores = np.empty((zetas.size, n))
    for k, z in enumerate(zetas):
        draws = 1 if z == 0 else n_sim
        fs = f0 + math.sqrt(z) * sd * rng.standard_normal((draws, n))
        xs = fs * r
        ys = f1 - fs
        sxx = np.sum(xs * xs, axis=1)
        bk = np.sum(xs * ys, axis=1) / sxx
        h = xs * xs / sxx[:, None]
        s = xs * (ys - bk[:, None] * xs) / (1.0 - h) / sxx[:, None]
        means[k] = float(bk.mean())
        scores[k] = s.mean(axis=0)
    # quadratic extrapolant: b(-1) = w . b(zeta), w = [1, -1, 1] (Z'Z)^-1 Z'
    Z = np.column_stack([np.ones_like(zetas), zetas, zetas * zetas])
    w = np.linalg.solve(Z.T @ Z, np.array([1.0, -1.0, 1.0])) @ Z.T
    b = float(w @ means)
    sc = w @ scores
    se, ci, n_part, dof = _interval(b, sc, pairs, alpha, n)
    where = f"particle-clustered over {n_part} particles" if n_part else "contact level"
    return _finish(
        "simex",
        b,
        se,
        ci,
        dof,
        prediction=prediction,
        alpha=alpha,
        description=(
            f"SIMEX on f0 (zeta = {', '.join(f'{z:g}' for z in zetas)}, {n_sim} draws each), "
            f"quadratic extrapolation to zeta = -1; influence-function SE ({where}), "
            "t interval"
        ),
        simex_zetas=tuple(float(z) for z in zetas),
        simex_slopes=tuple(float(m) for m in means),
        **_common_kw(f0, f1, r, v0, v1, noise_source, n_part),
    )

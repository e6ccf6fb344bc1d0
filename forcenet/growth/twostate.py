"""Preferential-growth tests between two states: Eq. 4, Eq. 6, the kernel, strength.

- :func:`hydrostatic_growth` - Eq. 4, ``df / f = dp / p``: regression of ``df`` on
  ``x = f dp / p`` over persisting contacts, slope 1 predicted.
- :func:`deviatoric_growth` - Eq. 6, ``df_i / f_i = d sigma_i / sigma_i`` per
  principal direction of the measured stress, slope 1 on each axis.
- :func:`growth_kernel` - the exponent ``a`` of ``df = c f^a`` (``a = 1`` is linear
  preferential growth), fitted by :func:`forcenet.growth.regression.fit_growth_exponent`.
- :func:`strength_growth` - Eq. 4 at particle level for the strength
  ``s = sum |f|`` over a particle's contacts.

``p`` and ``sigma`` are always the snapshots' *measured* stresses (compression
positive), never the engine's targets. The statistics are described in
:mod:`forcenet.growth`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from forcenet.core.matching import ContactMatch, check_same_system, match_contacts
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.growth._common import (
    _angle_label,
    _check_alpha,
    _check_which,
    _ci_text,
    _data,
    _frame_for,
    _pairs,
    _pct,
    _Result,
)
from forcenet.growth.errors_in_variables import (
    EIVFit,
    fit_deming_growth,
    fit_simex_growth,
    pegs_force_variance,
)
from forcenet.growth.regression import (
    BinnedMeans,
    KernelResult,
    SlopeFit,
    binned_means,
    fit_growth_exponent,
    fit_proportional,
)

__all__ = [
    "GrowthResult",
    "DirectionGrowth",
    "DeviatoricResult",
    "hydrostatic_growth",
    "deviatoric_growth",
    "growth_kernel",
    "strength_growth",
]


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
        From ``fit`` (OLS), or from ``fit_eiv`` when an errors-in-variables method
        was asked for.
    f, x, df : ndarray
        Current values (N), ``f dp / p`` (N) and increments (N); left out of
        ``to_dict()`` unless ``include_data=True``.
    fit_eiv : EIVFit or None
        The errors-in-variables slope (``method="deming"`` or ``"simex"`` of
        :func:`hydrostatic_growth`); its ``method`` says which. None for OLS, and then
        left out of ``to_dict()``.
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
    fit_eiv: EIVFit | None = None

    def to_dict(self, include_data: bool = False) -> dict:
        """The result as a JSON-ready dict (``fit_eiv`` only when it was computed).

        Parameters
        ----------
        include_data : bool, default False
            Also include the raw per-contact arrays (large).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        out = super().to_dict(include_data)
        if self.fit_eiv is None:
            out.pop("fit_eiv", None)
        return out

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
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
        if self.fit_eiv is not None:
            lines += ["  errors in variables: " + self.fit_eiv.summary().splitlines()[0]]
            lines += ["  " + s for s in self.fit_eiv.summary().splitlines()[1:]]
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
    method: str = "ols",
    noise=None,
    rng=None,
) -> GrowthResult:
    """Eq. 4 of the paper, ``df / f = dp / p``, over the persisting contacts.

    Regresses ``df = f_cur - f_ref`` on ``x = f_ref dp / p_ref`` with ``p`` the measured
    mean stress of each state; slope 1 is predicted. Noise in the measured ``f_ref``
    enters both axes and biases the OLS slope low (see
    :mod:`forcenet.growth.errors_in_variables`); ``method="deming"`` or ``"simex"``
    with the force noise ``noise`` adds an errors-in-variables slope (``fit_eiv``),
    which then gives the verdict. ``fit`` stays the OLS fit.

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
        Precomputed :func:`~forcenet.core.matching.match_contacts` of the two states.
    method : {"ols", "deming", "simex"}
        ``"ols"`` (default): the OLS fit only. ``"deming"``: Deming regression of
        ``f_cur`` on ``f_ref`` with the noise-variance ratio
        (:func:`~forcenet.growth.errors_in_variables.fit_deming_growth`).
        ``"simex"``: SIMEX on ``f_ref``
        (:func:`~forcenet.growth.errors_in_variables.fit_simex_growth`).
    noise : float, (float, float) or "pegs"
        Needed by ``"deming"`` and ``"simex"``: the SD (N) of the measurement noise of
        every force, one value for both states or ``(sd_ref, sd_cur)``; or ``"pegs"``
        for the per-contact two-sided scatter of PeGS snapshots
        (:func:`~forcenet.growth.errors_in_variables.pegs_force_variance`, of the
        magnitudes, used for ``fn`` too).
    rng : int, Generator or None
        Seed of SIMEX's added noise.

    Returns
    -------
    GrowthResult

    Raises
    ------
    InputError
        The states are of different systems; an unknown ``method``; ``noise`` missing
        (or given with ``"ols"``), negative, or ``"pegs"`` on snapshots without the
        PeGS extras.
    DegenerateDataError
        ``dp = 0``, ``p <= 0`` or fewer than 3 persisting contacts.

    Examples
    --------
    >>> from forcenet.io.synthetic import make_packing, scaled_sequence
    >>> a, b = scaled_sequence(make_packing(100, seed=1), [200.0, 210.0])
    >>> r = hydrostatic_growth(a, b)
    >>> round(r.fit.slope, 9), round(r.fit.r2, 9)
    (1.0, 1.0)
    """
    which = _check_which(which)
    alpha = _check_alpha(alpha)
    if method not in ("ols", "deming", "simex"):
        raise InputError(f"method must be 'ols', 'deming' or 'simex', got {method!r}")
    if method == "ols" and noise is not None:
        raise InputError(f"noise={noise!r} is used only by method='deming' or 'simex'")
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
    eiv = None
    if method != "ols":
        v0, v1, source, measured = _noise_variances(noise, ref, cur, m)
        kw = dict(var_ref=v0, var_cur=v1, alpha=alpha, pairs=pairs, noise_source=source)
        f1 = f + df
        if method == "deming":
            eiv = fit_deming_growth(f, f1, dp / p0, measured=measured, **kw)
        else:
            eiv = fit_simex_growth(f, f1, dp / p0, rng=rng, **kw)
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
        verdict=fit.verdict if eiv is None else eiv.verdict,
        f=f,
        x=x,
        df=df,
        fit_eiv=eiv,
    )


def _noise_variances(noise, ref, cur, m):
    """Per-contact noise variances (N^2) of the matched reference and later forces,
    their description, and whether they were measured (PeGS) rather than stated."""
    if noise is None:
        raise InputError("method 'deming' / 'simex' needs noise= (force noise SD in N, or 'pegs')")
    if isinstance(noise, str):
        if noise != "pegs":
            raise InputError(f"noise must be an SD in N, a pair of SDs or 'pegs', got {noise!r}")
        v0 = pegs_force_variance(ref, m.ref_index)
        v1 = pegs_force_variance(cur, m.cur_index)
        return v0, v1, "PeGS two-sided scatter (f_i - f_j)^2 / 4 per contact", True
    sd = np.atleast_1d(np.asarray(noise, dtype=np.float64))
    if sd.shape not in ((1,), (2,)) or not (np.all(np.isfinite(sd)) and np.all(sd >= 0)):
        raise InputError(f"noise must be an SD >= 0 in N or a pair (sd_ref, sd_cur), got {noise!r}")
    s0, s1 = float(sd[0]), float(sd[-1])
    return s0 * s0, s1 * s1, f"stated SD {s0:g} N (reference), {s1:g} N (later)", False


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

    Raises
    ------
    DegenerateDataError
        If the data cannot support the computation (too few points, no variation, a zero
        denominator); the message says which.

    Examples
    --------
    >>> from forcenet.io.synthetic import make_packing, scaled_sequence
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
    test : str
        Name of the test.
    which_frame : str
        The ``frame`` argument (its name, or ``"given"`` for an explicit frame).
    directions : tuple of DirectionGrowth
        Most x-like direction first.
    frame_source : str
        Where the principal frame came from (see :func:`principal_frame`).
    step_ref, step_cur : int
        Simulation steps of the two states.
    p_ref, q_over_p_ref : float
        Mean stress (N/m) and ``q/p`` of the reference state.
    opposite_signs : bool
        Whether the two ``dsigma`` have opposite signs (the paper's isobaric case).
    n : int
        Persisting contacts.
    match : dict
        :meth:`ContactMatch.to_dict` of the contact matching.
    prediction : float
        Slope predicted by Eq. 6 (1.0).
    verdict : str
        The joint test: both slopes consistent with 1, or rejected, and which
        directions' own HC3 intervals exclude 1. Each direction's own interval and
        verdict are in ``directions[k].fit``; "slope 1 on both axes" is one
        hypothesis, tested once (see :func:`deviatoric_growth`).
    joint_statistic : float
        Wald F statistic ``W / 2`` of both slopes = 1, ``W = d' V^-1 d`` with ``d``
        the two slopes minus 1 and ``V`` their stacked HC3 sandwich covariance.
    joint_p_value : float
        ``P(F(2, n - 1) > joint_statistic)``.
    slope_correlation : float
        Correlation of the two slope estimates in ``V`` (the same contacts enter both
        fits).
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
    joint_statistic: float
    joint_p_value: float
    slope_correlation: float

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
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

    Each direction gets its own HC3 interval and verdict (``directions[k].fit``).
    The overall ``verdict`` is one test of the joint hypothesis "slope 1 on both
    axes": a Wald test with the stacked HC3 sandwich covariance of the two slopes,
    whose off-diagonal ``sum_c s_xc s_yc`` pairs the two scores of each contact (the
    same contacts enter both fits, so the slopes are correlated; each contact is a
    cluster of its two points, as each point is its own cluster in HC3), referred to
    F(2, n - 1). Calling the claim consistent only when both separate 95% intervals
    hold 1 would reject a true Eq. 6 about twice as often as 5% (9.7% in 2000 seeded
    trials, ``tests/test_growth.py``); the joint test rejects 4.75%.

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

    >>> from forcenet.io.synthetic import make_packing, scaled_sequence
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
    fstat, pval, corr = _joint_wald(
        [d.fit for d in dirs], [d.x for d in dirs], [d.df for d in dirs], 1.0
    )
    bad = [d.label for d in dirs if not d.fit.consistent]
    pc = _pct(alpha)
    how = f"joint HC3 Wald test of both slopes = 1, F(2, {m.n_persisting - 1}) p = {pval:.3g}"
    alone = (
        f"the direction's own {pc} HC3 CI excludes 1 along {', '.join(bad)}"
        if bad
        else f"neither direction's own {pc} HC3 CI excludes 1"
    )
    if pval >= alpha:
        verdict = f"consistent with slope 1 along both principal directions at {pc} ({how})"
        if bad:
            verdict += f"; {alone}"
    else:
        verdict = f"slope 1 on both principal directions rejected at {pc} ({how}); {alone}"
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
        joint_statistic=fstat,
        joint_p_value=pval,
        slope_correlation=corr,
    )


def _joint_wald(fits, xs, ys, prediction: float) -> tuple[float, float, float]:
    """Wald test that the through-origin slopes of ``fits`` (of ``ys[k]`` on ``xs[k]``,
    the same contacts in the same order) all equal ``prediction``.

    The covariance is the stacked HC3 sandwich: with the HC3 score
    ``s_kc = x_kc e_kc / (1 - h_kc) / Sxx_k`` of contact c in fit k,
    ``V_kl = sum_c s_kc s_lc`` for ``k != l`` and ``V_kk = se_k^2``, each fit's own
    (floored) HC3 variance, so one fit alone gives the square of its t statistic.
    ``F = W / K`` on (K, n - 1) dof.

    Returns
    -------
    (float, float, float)
        F, its p-value and the correlation of the first two slopes.
    """
    scores = []
    for ft, x, y in zip(fits, xs, ys):
        sxx = float(x @ x)
        h = x * x / sxx
        scores.append(x * (y - ft.slope * x) / (1.0 - h) / sxx)
    S = np.array(scores)
    se = np.array([ft.se for ft in fits])
    # |r| <= 1 (Cauchy-Schwarz; the floor of se only shrinks it): the clip removes
    # rounding and keeps a perfectly collinear pair finite
    R = np.clip((S @ S.T) / np.outer(se, se), -1 + 1e-9, 1 - 1e-9)
    np.fill_diagonal(R, 1.0)
    z = (np.array([ft.slope for ft in fits]) - prediction) / se
    k, n = len(fits), fits[0].n
    W = float(z @ np.linalg.solve(R, z))
    F = W / k
    corr = float(R[0, 1]) if k > 1 else 1.0
    if not all(map(math.isfinite, (F, corr))):
        raise DegenerateDataError("the joint Wald statistic of the Eq. 6 slopes is not finite")
    return F, float(stats.f.sf(F, k, n - 1)), corr


# ---------------------------------------------------------------------------------------
# Growth kernel df = c f^a of two states (the fit: forcenet.growth.regression.fit_growth_exponent)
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

    See :func:`fit_growth_exponent`. ``a = 1`` is linear preferential growth (Eq. 1).

    Parameters
    ----------
    ref, cur : Snapshot
        Reference and later state of one packing.
    which : {"total", "normal"}
        Force magnitude used, N.
    alpha : float
        Significance level of the interval, in (0, 1).
    weights : {"fgls", "none"}
        Feasible weighted (default) or unweighted least squares.
    match : ContactMatch, optional
        Precomputed :func:`match_contacts` of the two states.

    Returns
    -------
    KernelResult
        The exponent ``a`` (prediction 1) with its interval.

    Raises
    ------
    InputError
        If ``which`` is invalid, the states are not of one packing, or ``match`` does
        not belong to them.
    DegenerateDataError
        If fewer than 3 contacts persist, or the kernel fit is degenerate (see
        :func:`fit_growth_exponent`).

    Examples
    --------
    >>> from forcenet.io.synthetic import make_packing, scaled_sequence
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
    return fit_growth_exponent(f, df, alpha=alpha, weights=weights)

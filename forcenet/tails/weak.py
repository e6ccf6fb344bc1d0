"""The weak-force exponent ``theta`` of ``P(f) ~ f**theta`` below ``<f>``."""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, stats

from forcenet._deprecate import check_alpha, confidence_to_alpha
from forcenet.errors import DegenerateDataError, InputError
from forcenet.tails._families import _profile_ci
from forcenet.tails._validate import MIN_TAIL, _as_positive
from forcenet.tails.results import WeakForceExponent


@confidence_to_alpha
def weak_force_exponent(
    x,
    upper: float | None = None,
    lower: float = 0.0,
    *,
    alpha: float = 0.05,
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
    alpha : float
        Significance level: the interval has confidence ``1 - alpha``.
    min_points : int

    Returns
    -------
    WeakForceExponent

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
    >>> from forcenet.tails import weak_force_exponent
    >>> f = np.random.default_rng(0).random(4000) ** 0.5   # P(f) = 2 f on (0, 1)
    >>> w = weak_force_exponent(f, upper=1.0)
    >>> bool(w.ci[0] < 1.0 < w.ci[1])
    True
    """
    level = 1.0 - check_alpha(alpha)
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

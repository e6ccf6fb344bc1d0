"""Particle size distributions: radii uniform *by mass* between two bounds.

"Uniformly distributed by mass percentage" (the paper's grading) means the mass
fraction of particles with radius below r grows linearly in r between ``rmin`` and
``rmax``. With the mass of a particle proportional to ``r^k`` the number density is
then ``n(r) ~ r^-k`` on ``[rmin, rmax]``:

- ``weighting="r3"``: mass ~ sphere volume, ``n(r) ~ r^-3``. This is what YADE's
  ``makeCloud(psdSizes, psdCumm, distributeMass=True)`` produces (it counts mass as
  sphere volume even for 2D simulations), so the paper presets use it.
- ``weighting="r2"``: mass ~ disc area, ``n(r) ~ r^-2``, the 2D reading.

Radii are drawn by inverse-transform sampling of ``n(r)``.
"""

from __future__ import annotations

import numpy as np

from forcenet.errors import InputError

__all__ = ["radii_uniform_by_mass", "WEIGHTINGS"]

WEIGHTINGS = ("r2", "r3")


def radii_uniform_by_mass(
    n: int, rmin: float = 0.75e-3, rmax: float = 1.2e-3, *, weighting: str = "r3", rng=None
) -> np.ndarray:
    """Draw ``n`` radii whose mass distribution is uniform on ``[rmin, rmax]``.

    Parameters
    ----------
    n : int
        Number of radii, >= 1.
    rmin, rmax : float, m
        Bounds, ``0 < rmin <= rmax``.
    weighting : {"r3", "r2"}
        Mass proportional to r^3 (sphere volume, YADE's convention) or r^2 (disc area).
    rng : int, Generator or None

    Returns
    -------
    (n,) ndarray of float64, m

    Raises
    ------
    forcenet.errors.InputError
        When ``n`` is not an integer >= 1, a bound is not a finite radius > 0,
        ``rmin > rmax``, or ``weighting`` is unknown.

    Examples
    --------
    >>> r = radii_uniform_by_mass(20000, 1e-3, 2e-3, weighting="r2", rng=1)
    >>> m = r**2  # mass below the midpoint is half the total, by construction
    >>> round(float(m[r < 1.5e-3].sum() / m.sum()), 2)
    0.5
    """
    if int(n) != n or n < 1:
        raise InputError(f"n must be an integer >= 1, got {n!r}")
    if not (np.isfinite(rmin) and np.isfinite(rmax)) or rmin <= 0 or rmax <= 0:
        raise InputError(f"radii must be > 0 m, got rmin={rmin!r}, rmax={rmax!r}")
    if rmin > rmax:
        raise InputError(f"need rmin <= rmax, got rmin={rmin!r} > rmax={rmax!r}")
    if weighting not in WEIGHTINGS:
        raise InputError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
    rng = np.random.default_rng(rng)
    u = rng.random(int(n))
    if rmin == rmax:
        return np.full(int(n), float(rmin))
    # n(r) ~ r^-k: CDF F(r) = (rmin^(1-k) - r^(1-k)) / (rmin^(1-k) - rmax^(1-k)), so
    # r = (a - u (a - b))^(1/(1-k)) with a = rmin^(1-k), b = rmax^(1-k). Written with
    # division and sqrt only (k = 3: exponent -1/2; k = 2: exponent -1), which are
    # correctly rounded everywhere: numpy's ``**`` gives other bits on AVX-512 CPUs.
    rmin, rmax = float(rmin), float(rmax)
    if weighting == "r3":
        a, b = 1.0 / (rmin * rmin), 1.0 / (rmax * rmax)
        return 1.0 / np.sqrt(a - u * (a - b))
    a, b = 1.0 / rmin, 1.0 / rmax
    return 1.0 / (a - u * (a - b))

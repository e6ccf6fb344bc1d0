"""Initial states of the pymunk engine: a random non-overlapping gas in a walled box."""

from __future__ import annotations

import math

import numpy as np

from forcenet.core.box import Box
from forcenet.errors import InputError, SimulationError
from sims.grading import radii_uniform_by_mass

__all__ = ["random_gas"]


def random_gas(
    n: int,
    *,
    rmin: float = 0.75e-3,
    rmax: float = 1.2e-3,
    weighting: str = "r3",
    packing_fraction: float = 0.35,
    aspect: float = 1.0,
    rng=None,
) -> tuple[Box, np.ndarray, np.ndarray]:
    """Non-overlapping random discs in a walled box (random sequential addition).

    Parameters
    ----------
    n : int
        Number of discs, >= 2.
    rmin, rmax : float, m
    weighting : {"r3", "r2"}
        Mass ~ r^3 (YADE's by-mass grading, the paper presets) or r^2; see
        :func:`sims.grading.radii_uniform_by_mass`.
    packing_fraction : float
        Disc area / box area, in (0, 0.5].
    aspect : float
        ``Lx / Ly`` of the box.
    rng : int, Generator or None

    Returns
    -------
    box : Box
        Walled box (``periodic=(False, False)``) centred on the origin.
    positions : (n, 2) ndarray of float64, m
    radii : (n,) ndarray of float64, m

    Raises
    ------
    forcenet.errors.InputError
        When ``n`` is not an integer >= 2, ``packing_fraction`` is outside (0, 0.5],
        ``aspect`` is not > 0, or the grading is invalid.
    forcenet.errors.SimulationError
        When a disc finds no free place (absurd packing fractions only).
    """
    rng = np.random.default_rng(rng)
    if int(n) != n or n < 2:
        raise InputError(f"n must be an integer >= 2, got {n!r}")
    if not (0 < packing_fraction <= 0.5):
        raise InputError(f"packing_fraction must be in (0, 0.5], got {packing_fraction!r}")
    if not (np.isfinite(aspect) and aspect > 0):
        raise InputError(f"aspect must be > 0, got {aspect!r}")
    n = int(n)
    radii = radii_uniform_by_mass(n, rmin, rmax, weighting=weighting, rng=rng)
    radii = np.sort(radii)[::-1].copy()  # place large discs first (RSA fills better)
    area = np.pi * np.sum(radii**2) / packing_fraction
    ly = math.sqrt(area / aspect)
    lx = aspect * ly
    box = Box(lx, ly, periodic=(False, False))
    cell = 2.0 * rmax
    nx, ny = max(1, int(lx // cell)), max(1, int(ly // cell))
    grid: dict[tuple[int, int], list[int]] = {}
    pos = np.empty((n, 2))
    for k in range(n):
        r = radii[k]
        for _ in range(100_000):
            p = (rng.random(2) - 0.5) * (np.array([lx, ly]) - 2 * r)
            cx = min(nx - 1, int((p[0] + lx / 2) / lx * nx))
            cy = min(ny - 1, int((p[1] + ly / 2) / ly * ny))
            ok = True
            for ix in (cx - 1, cx, cx + 1):
                for iy in (cy - 1, cy, cy + 1):
                    for m in grid.get((ix, iy), ()):
                        d = pos[m] - p
                        if d[0] * d[0] + d[1] * d[1] < (r + radii[m]) ** 2:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                pos[k] = p
                grid.setdefault((cx, cy), []).append(k)
                break
        else:  # pragma: no cover - only for absurd packing fractions
            raise SimulationError(f"random_gas could not place disc {k} of {n}")
    order = rng.permutation(n)
    return box, pos[order], radii[order]

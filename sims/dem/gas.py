"""make_gas: a random non-overlapping gas of discs, the usual starting state of a preparation."""

from __future__ import annotations

import math

import numpy as np

from forcenet.core.box import Box
from forcenet.errors import InputError

__all__ = ["make_gas"]


def make_gas(
    radii, packing_fraction: float = 0.35, *, aspect: float = 1.0, rng=None, periodic=(True, True)
):
    """A random non-overlapping gas of discs in a periodic square-ish cell.

    Discs sit on a jittered square lattice of pitch ``>= 2 max(r)`` (in random
    order), each displaced uniformly within the room its site leaves, so no two
    overlap. Returns ``(positions, box)``.

    Parameters
    ----------
    radii : (N,) array_like, m
    packing_fraction : float
        Requested area fraction; capped at what the lattice allows.
    aspect : float
        Lx / Ly.
    rng : int, Generator or None
    periodic : (bool, bool)
        Periodicity of the cell's axes (a non-periodic axis is bounded by walls;
        every disc then lies fully inside them).

    Returns
    -------
    positions : (N, 2) ndarray of float64, m
        Disc centres, inside the cell.
    box : forcenet.core.box.Box
        The cell.

    Raises
    ------
    forcenet.errors.InputError
        When ``packing_fraction`` is not in (0, 1).
    """
    rng = np.random.default_rng(rng)
    r = np.asarray(radii, dtype=np.float64)
    n = r.size
    if not (0 < packing_fraction < 1):
        raise InputError(f"packing_fraction must lie in (0, 1), got {packing_fraction!r}")
    nx = max(1, int(round(math.sqrt(n * aspect))))
    ny = int(math.ceil(n / nx))
    area = np.pi * np.sum(r * r) / packing_fraction
    a = max(2.0 * r.max() * 1.0001, math.sqrt(area / (nx * ny)))
    box = Box(nx * a, ny * a, 0.0, tuple(periodic))
    site = rng.permutation(nx * ny)[:n]
    gx = (site % nx + 0.5) * a - box.Lx / 2
    gy = (site // nx + 0.5) * a - box.Ly / 2
    room = (a / 2 - r)[:, None]
    pos = np.stack([gx, gy], axis=1) + room * rng.uniform(-1.0, 1.0, (n, 2))
    return box.wrap(pos), box

"""Contacts of the particles with the flat walls of a cell's non-periodic axes."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from sims.dem.kernels._layout import (
    CW_OVMAX,
    CW_SXX,
    CW_SXY,
    CW_SYY,
    NCHUNK,
    P_E,
    P_KTR,
    P_WMU,
    _chunk,
)


class WallContacts(NamedTuple):
    """The state and outputs of :func:`wall_forces`.

    Parameters
    ----------
    pos, vel, omega, radii, h, L : ndarray of float64
        The particles' centres, velocities, spins and radii, the cell matrix and its
        velocity gradient, as in :class:`sims.dem.kernels.PairForces`.
    per : (2,) ndarray of int64
        1 for a periodic axis, 0 for an axis bounded by walls.
    sw_in : (N, 4) ndarray of float64, m
        Tangential springs of the wall contacts.
    sw_out : (N, 4) ndarray of float64, m
        Receives the advanced springs (may be ``sw_in`` itself).
    prm : (N_PRM,) ndarray of float64
        Model parameters at the ``P_*`` indices.
    wfn, wft : (N, 4) ndarray of float64, N
        Receive the normal and tangential wall forces.
    wf : (N, 3) ndarray of float64, N and N m
        Receives the wall force (x, y) and torque on each particle.
    part : (NCHUNK, 4) ndarray of float64
        Receives the chunk partial sums (columns ``CW_*``).
    dt : float
        Time step over which the springs advance, s.
    """

    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    radii: np.ndarray
    h: np.ndarray
    L: np.ndarray
    per: np.ndarray
    sw_in: np.ndarray
    sw_out: np.ndarray
    prm: np.ndarray
    wfn: np.ndarray
    wft: np.ndarray
    wf: np.ndarray
    part: np.ndarray
    dt: float


@njit(cache=True, parallel=True)
def wall_forces(s):
    """Contacts of the particles with the flat walls of the non-periodic axes; ``s`` a
    :class:`WallContacts`.

    Walls sit at ``-L/2`` and ``+L/2`` of each non-periodic axis and move with the
    cell's affine field. Column ``2 a + s`` of ``sw``/``wfn``/``wft`` is the wall
    ``s`` (0: low, 1: high) of axis ``a``. Normal stiffness ``E 2 r`` (the pair
    formula with the wall as an infinite disc), tangential ``kt_ratio`` times it,
    Coulomb coefficient ``prm[P_WMU]``. ``wf`` receives force (x, y) and torque on
    each particle; ``part`` (NCHUNK, 4) the chunk partial sums of the wall terms of
    the stress (times area: xx, yy, xy) and the max overlap ratio (columns ``CW_*``).
    """
    # the fields as locals before the loop: numba loses writes through a named tuple's
    # arrays inside a prange loop (numba issues 5872, 7135, 10338)
    pos, vel, omega, radii, h, L, per, sw_in, sw_out, prm, wfn, wft, wf, part, dt = s[:]
    E, ktr, wmu = prm[P_E], prm[P_KTR], prm[P_WMU]
    n = pos.shape[0]
    for c in prange(NCHUNK):
        lo, hi = _chunk(n, c)
        sxx = 0.0
        syy = 0.0
        sxy = 0.0
        ovmax = 0.0
        for k in range(lo, hi):
            fxk = 0.0
            fyk = 0.0
            tqk = 0.0
            r = radii[k]
            for a in range(2):
                for side in range(2):
                    col = 2 * a + side
                    if per[a]:
                        continue
                    half = 0.5 * (h[0, 0] if a == 0 else h[1, 1])
                    sg = 1.0 if side == 1 else -1.0
                    dist = half - sg * pos[k, a]
                    ov = r - dist
                    if ov <= 0.0:
                        sw_out[k, col] = 0.0
                        wfn[k, col] = 0.0
                        wft[k, col] = 0.0
                        continue
                    nx = sg if a == 0 else 0.0
                    ny = sg if a == 1 else 0.0
                    tx = -ny
                    ty = nx
                    kn = E * 2.0 * r
                    kt = ktr * kn
                    al = r - 0.5 * ov
                    dvx = -vel[k, 0] + L[0, 0] * al * nx + L[0, 1] * al * ny
                    dvy = -vel[k, 1] + L[1, 1] * al * ny
                    vt = dvx * tx + dvy * ty - omega[k] * al
                    sk = sw_in[k, col] + vt * dt
                    fn = kn * ov
                    ft = -kt * sk
                    fmax = wmu * fn
                    if ft > fmax:
                        ft = fmax
                        sk = -ft / kt if kt > 0.0 else 0.0
                    elif ft < -fmax:
                        ft = -fmax
                        sk = -ft / kt if kt > 0.0 else 0.0
                    sw_out[k, col] = sk
                    wfn[k, col] = fn
                    wft[k, col] = ft
                    fx = fn * nx + ft * tx  # force on the wall
                    fy = fn * ny + ft * ty
                    fxk -= fx
                    fyk -= fy
                    tqk += -al * ft
                    sxx += al * nx * fx
                    syy += al * ny * fy
                    sxy += 0.5 * al * (nx * fy + ny * fx)
                    rel = ov / r
                    if rel > ovmax:
                        ovmax = rel
            wf[k, 0] = fxk
            wf[k, 1] = fyk
            wf[k, 2] = tqk
        part[c, CW_SXX] = sxx
        part[c, CW_SYY] = syy
        part[c, CW_SXY] = sxy
        part[c, CW_OVMAX] = ovmax

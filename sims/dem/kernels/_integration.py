"""Time integration: net forces, FIRE power, damped leapfrog update, cell servo.

:func:`gather_rows` / :func:`gather` sum each particle's net force and torque in one
fixed order; :func:`_power` gives FIRE its power and norms; :func:`step_integrate`
(serial form :func:`_step_integrate_serial`, the same body) is the leapfrog update with
Cundall local damping or FIRE mixing, its state a :class:`Leapfrog`; :func:`servo` sets
the cell's velocity gradient.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from sims.dem.kernels._layout import (
    NCHUNK,
    P_BETA,
    P_MAXSTRAIN,
    PS_II,
    PS_IM,
    PS_VX,
    PS_VY,
    PS_W,
    PS_X,
    PS_Y,
    _chunk,
    serial_and_parallel,
)


@njit(cache=True, inline="always")
def _sign(x):
    """sign(x) in {-1.0, 0.0, 1.0} (0.0 for NaN), without a branch: the signs of the
    damping terms are random from particle to particle, and mispredicted branches
    cost more than the rest of the integration."""
    return np.float64(x > 0.0) - np.float64(x < 0.0)


@njit(cache=True, inline="always")
def _net_rows(k, rptr, cb, fx, fy, tq):
    # the net force on k: its rows of ``cb``, i-side pairs first (one fixed order)
    for q in range(rptr[k], rptr[k + 1]):
        fx += cb[q, 0]
        fy += cb[q, 1]
        tq += cb[q, 2]
    return fx, fy, tq


@njit(cache=True, parallel=True)
def gather_rows(rptr, cb, wf, force, torque):
    """Net force and torque per particle from the rows written by :func:`pair_step`
    (same sums, in the same order, as :func:`gather` and the integration)."""
    n = force.shape[0]
    for c in prange(NCHUNK):
        lo, hi = _chunk(n, c)
        for k in range(lo, hi):
            fx, fy, tq = _net_rows(k, rptr, cb, wf[k, 0], wf[k, 1], wf[k, 2])
            force[k, 0] = fx
            force[k, 1] = fy
            torque[k] = tq


@njit(cache=True, parallel=True)
def gather(iptr, jptr, jpair, fx_p, fy_p, ti_p, tj_p, wf, force, torque):
    """Net contact force and torque on every particle from per-pair forces.

    ``wf`` (N, 3) holds the wall force (x, y) and torque of each particle (zeros
    without walls); it is added first, then the i-side and the j-side pairs in the
    order of :func:`build_incidence` (the time step's order: bitwise the same sums).
    """
    n = force.shape[0]
    for c in prange(NCHUNK):
        lo, hi = _chunk(n, c)
        for k in range(lo, hi):
            fx = wf[k, 0]
            fy = wf[k, 1]
            tq = wf[k, 2]
            for p in range(iptr[k], iptr[k + 1]):
                fx -= fx_p[p]
                fy -= fy_p[p]
                tq += ti_p[p]
            for q in range(jptr[k], jptr[k + 1]):
                p = jpair[q]
                fx += fx_p[p]
                fy += fy_p[p]
                tq += tj_p[p]
            force[k, 0] = fx
            force[k, 1] = fy
            torque[k] = tq


@njit(cache=True, parallel=True)
def _power(vel, omega, force, torque, part):
    n = vel.shape[0]
    for c in prange(NCHUNK):
        lo, hi = _chunk(n, c)
        pw = 0.0
        v2 = 0.0
        f2 = 0.0
        w2 = 0.0
        t2 = 0.0
        for k in range(lo, hi):
            pw += force[k, 0] * vel[k, 0] + force[k, 1] * vel[k, 1] + torque[k] * omega[k]
            v2 += vel[k, 0] * vel[k, 0] + vel[k, 1] * vel[k, 1]
            f2 += force[k, 0] * force[k, 0] + force[k, 1] * force[k, 1]
            w2 += omega[k] * omega[k]
            t2 += torque[k] * torque[k]
        part[c, 0] = pw
        part[c, 1] = v2
        part[c, 2] = f2
        part[c, 3] = w2
        part[c, 4] = t2


class Leapfrog(NamedTuple):
    """The state and coefficients of one leapfrog update (:func:`step_integrate`).

    Parameters
    ----------
    ps : (N, N_PS) ndarray of float64
        Packed particle state, read and updated (columns ``PS_*``).
    pos, vel : (N, 2) ndarray of float64
        Centres (m) and velocities (m/s), written when ``arrays``.
    omega : (N,) ndarray of float64, rad/s
        Spins, written when ``arrays``.
    force : (N, 2) ndarray of float64, N
        Net forces, read unless ``do_gather`` (and by FIRE's mixing).
    torque : (N,) ndarray of float64, N m
        Net torques, as ``force``.
    rptr, cb, wf : ndarray
        Force rows of the pairs and wall forces, summed when ``do_gather``.
    pos0 : (N, 2) ndarray of float64, m
        Centres at the last pair-list build.
    M : (2, 2) ndarray of float64
        Affine map of the cell since the last pair-list build.
    L : (2, 2) ndarray of float64, 1/s
        Velocity gradient of the cell.
    part : (NCHUNK, 2) ndarray of float64
        Receives the chunk maxima.
    dt : float
        Time step, s.
    alpha : float
        Cundall local damping coefficient (0: none).
    mix_a, cv, cw : float
        FIRE mixing and the ratios |v|/|F|, |w|/|T| (``mix_a == 0``: no mixing).
    do_gather, walls, arrays : bool
        Sum the net forces from ``cb`` (and ``wf`` when ``walls``); write ``pos``,
        ``vel``, ``omega``.
    """

    ps: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    rptr: np.ndarray
    cb: np.ndarray
    wf: np.ndarray
    pos0: np.ndarray
    M: np.ndarray
    L: np.ndarray
    part: np.ndarray
    dt: float
    alpha: float
    mix_a: float
    cv: float
    cw: float
    do_gather: bool
    walls: bool
    arrays: bool


@njit(cache=True, inline="always")
def _step_integrate_chunk(c, s):
    # ``s``: the fields of a Leapfrog as a plain tuple (see _step_integrate)
    # returns the chunk's max |x - M x0|^2 and max |v|
    ps, pos, vel, omega, force, torque, rptr, cb, wf, pos0, M, L = s[:12]
    dt, alpha, mix_a, cv, cw, do_gather, walls, arrays = s[13:]
    n = pos.shape[0]
    L00, L01, L11 = L[0, 0], L[0, 1], L[1, 1]
    M00, M01, M10, M11 = M[0, 0], M[0, 1], M[1, 0], M[1, 1]
    lo, hi = _chunk(n, c)
    dmax = 0.0
    vmax = 0.0
    for k in range(lo, hi):
        # the state from the packed array (one cache line; the same values as pos,
        # vel, omega, inv_m, inv_i)
        x = ps[k, PS_X]
        y = ps[k, PS_Y]
        vx0 = ps[k, PS_VX]
        vy0 = ps[k, PS_VY]
        wz0 = ps[k, PS_W]
        im = ps[k, PS_IM]
        ii = ps[k, PS_II]
        if do_gather:
            if walls:
                fx = wf[k, 0]
                fy = wf[k, 1]
                tq = wf[k, 2]
            else:  # wf holds +0.0 without walls
                fx = 0.0
                fy = 0.0
                tq = 0.0
            fx, fy, tq = _net_rows(k, rptr, cb, fx, fy, tq)
            # ``force``/``torque`` are not written here: only FIRE (gather_rows) reads them
        else:
            fx = force[k, 0]
            fy = force[k, 1]
            tq = torque[k]
        if alpha > 0.0:
            # Cundall local non-viscous damping (YADE NewtonIntegrator form)
            vx = vx0 + 0.5 * dt * fx * im
            vy = vy0 + 0.5 * dt * fy * im
            wz = wz0 + 0.5 * dt * tq * ii
            fx *= 1.0 - alpha * _sign(fx * vx)
            fy *= 1.0 - alpha * _sign(fy * vy)
            tq *= 1.0 - alpha * _sign(tq * wz)
        vx = vx0 + dt * fx * im
        vy = vy0 + dt * fy * im
        wz = wz0 + dt * tq * ii
        if mix_a > 0.0:
            # FIRE mixing towards the force direction (cv = |v|/|F|, cw = |w|/|T|)
            vx = (1.0 - mix_a) * vx + mix_a * cv * force[k, 0]
            vy = (1.0 - mix_a) * vy + mix_a * cv * force[k, 1]
            wz = (1.0 - mix_a) * wz + mix_a * cw * torque[k]
        # affine remap (I + L dt) x plus the fluctuating displacement
        nxp = x + dt * (L00 * x + L01 * y + vx)
        nyp = y + dt * (L11 * y + vy)
        ps[k, PS_X] = nxp
        ps[k, PS_Y] = nyp
        ps[k, PS_VX] = vx
        ps[k, PS_VY] = vy
        ps[k, PS_W] = wz
        if arrays:
            vel[k, 0] = vx
            vel[k, 1] = vy
            omega[k] = wz
            pos[k, 0] = nxp
            pos[k, 1] = nyp
        ex = nxp - (M00 * pos0[k, 0] + M01 * pos0[k, 1])
        ey = nyp - (M10 * pos0[k, 0] + M11 * pos0[k, 1])
        d2 = ex * ex + ey * ey
        if d2 > dmax:
            dmax = d2
        v2 = vx * vx + vy * vy
        if v2 > vmax:
            vmax = v2
    return dmax, math.sqrt(vmax)


def _step_integrate(s):
    """Leapfrog update of velocities (local damping or FIRE mixing) and positions; ``s``
    a :class:`Leapfrog`.

    With ``s.do_gather`` the net force and torque of each particle are first summed
    from its rows of ``cb`` (``rptr[k]:rptr[k + 1]``, written by :func:`pair_step`),
    starting from the wall force ``wf`` when ``s.walls``; otherwise they are read
    from ``force``/``torque`` (FIRE, after :func:`gather_rows`).

    The state is read from and written to the packed array ``ps`` (columns ``PS_*``,
    what the pair kernel reads); with ``s.arrays`` it is also written to ``pos``,
    ``vel``, ``omega`` (the other kernels of the step read those: walls, FIRE).
    Without ``s.arrays``, the caller copies ``ps`` back into the arrays when it is done
    (:func:`sims.dem.kernels.run_steps`).

    ``part[c, 0]`` receives the chunk max of |x - M x0|^2 (displacement since the
    last pair-list build, in the current affine frame), ``part[c, 1]`` the max |v|.
    """
    # the fields as a plain tuple, and ``part`` taken out before the loop: numba loses
    # writes through a named tuple's arrays inside a prange loop (numba issues 5872,
    # 7135, 10338), and writes at the loop index through an array taken from a tuple
    # inside it (tests/test_pair_loop_laws.py checks both forms)
    t = s[:]
    part = s.part
    for c in prange(NCHUNK):
        dmax, vmax = _step_integrate_chunk(c, t)
        part[c, 0] = dmax
        part[c, 1] = vmax


step_integrate, _step_integrate_serial = serial_and_parallel(_step_integrate)


@njit(cache=True)
def servo(L, sig, kaff, control, dt):
    """Velocity gradient ``L`` of the cell for the next step, from the stress ``sig``
    and affine stiffness ``kaff`` (xx, yy, xy) and the targets of ``control`` (a
    :class:`sims.dem.kernels.Control`: ``mode``, ``target``, ``rate``, and the gain
    ``prm[P_BETA]`` and cap ``prm[P_MAXSTRAIN]``).

    Components (xx, yy, xy) with ``mode == 1`` are stress-controlled: the strain
    increment per step is ``beta (sigma - target) / K_affine`` (capped at
    ``maxstrain``), which expands the cell when it is over-compressed (compression
    positive). ``mode == 0`` components follow the prescribed strain rate.
    """
    mode, target, rate = control.mode, control.target, control.rate
    beta, maxstrain = control.prm[P_BETA], control.prm[P_MAXSTRAIN]
    comp = ((0, 0), (1, 1), (0, 1))
    for a in range(3):
        r, c = comp[a]
        if mode[a] == 1:
            err = sig[a] - target[a]
            if kaff[a] > 0.0:
                de = beta * err / kaff[a]
            elif err > 0.0:
                de = maxstrain
            elif err < 0.0:
                de = -maxstrain
            else:
                de = 0.0
            if de > maxstrain:
                de = maxstrain
            elif de < -maxstrain:
                de = -maxstrain
            L[r, c] = de / dt
        else:
            L[r, c] = rate[a]
    L[1, 0] = 0.0

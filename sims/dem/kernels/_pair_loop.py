"""The pair loop of the DEM engine, written once for every contact law.

A contact law (:mod:`sims.dem.kernels._linear_law`, :mod:`sims.dem.kernels._hertz_mindlin_law`)
is a pair of numba functions ``(law, params)`` passed to the inlined functions here as
arguments: numba compiles the loop once for each law, with the law's code inlined, so the
choice costs nothing at run time. :func:`_contact` is one pair (geometry, relative
velocity, the law, viscous damping); :func:`pair_forces` evaluates every pair for the
diagnostics and snapshots (per-pair output arrays), :func:`pair_step` inside the time
step (rows per particle, see :func:`sims.dem.kernels.build_pair_tables`), with the
serial form :func:`_pair_step_serial` used on one thread. Both kernels read the law from
``prm[P_LAW]`` and take their arrays as one structure (:class:`PairForces`,
:class:`PairStep`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import get_thread_id, njit, prange

from sims.dem.kernels._hertz_mindlin_law import hertz_mindlin, hertz_mindlin_params
from sims.dem.kernels._layout import (
    C_KXX,
    C_KXY,
    C_KYY,
    C_NCONTACT,
    C_OVMAX,
    C_SXX,
    C_SXY,
    C_SYY,
    LAW_HERTZ_MINDLIN,
    NCHUNK,
    P_LAW,
    P_ZETA,
    PS_R,
    PS_VX,
    PS_VY,
    PS_W,
    PS_X,
    PS_Y,
    _chunk,
    serial_and_parallel,
)
from sims.dem.kernels._linear_law import linear, linear_params


@njit(cache=True, inline="always")
def _contact(
    law, lp, zeta, dx, dy, d2, rs, ri, rj, meff, vix, viy, vjx, vjy, wi, wj, L00, L01, L11, s0, dt
):
    """One overlapping pair (``d2 < rs**2``) under the contact law ``law`` (constants
    ``lp``), shared by every kernel.

    Unit normal ``n`` from i to j, tangent ``t = (-n_y, n_x)``, lever arms to the middle
    of the overlap; ``vi*``, ``vj*`` are velocities, ``wi``, ``wj`` spins and ``L`` the
    cell velocity gradient (affine field); ``s0`` the pair's tangential history. Optional
    viscous normal damping, fraction ``zeta`` of critical for the normal stiffness, never
    attractive. Returns ``(nx, ny, tx, ty, ov, kn, kt, ai, aj, fn, ft, s)``.
    """
    dist = math.sqrt(d2)
    nx = dx / dist
    ny = dy / dist
    tx = -ny
    ty = nx
    ov = rs - dist
    ai = ri - 0.5 * ov
    aj = rj - 0.5 * ov
    dvx = vjx - vix + L00 * dx + L01 * dy
    dvy = vjy - viy + L11 * dy
    vn = dvx * nx + dvy * ny
    vt = dvx * tx + dvy * ty - wi * ai - wj * aj
    kn, kt, fel, ft, s = law(lp, ri, rj, rs, ov, vt, s0, dt)
    fn = fel
    if zeta > 0.0:
        fn = fel - 2.0 * zeta * math.sqrt(kn * meff) * vn
        if fn < 0.0:
            fn = 0.0
    return nx, ny, tx, ty, ov, kn, kt, ai, aj, fn, ft, s


@njit(cache=True, inline="always")
def _store_partials(part, c, sxx, syy, sxy, kxx, kyy, kxy, ovmax, ncont):
    part[c, C_SXX] = sxx
    part[c, C_SYY] = syy
    part[c, C_SXY] = sxy
    part[c, C_KXX] = kxx
    part[c, C_KYY] = kyy
    part[c, C_KXY] = kxy
    part[c, C_OVMAX] = ovmax
    part[c, C_NCONTACT] = ncont


class PairForces(NamedTuple):
    """The state and outputs of :func:`pair_forces` (every pair of the list, one row each).

    Parameters
    ----------
    pos, vel : (N, 2) ndarray of float64
        Centres (m) and velocities about the affine field (m/s).
    omega : (N,) ndarray of float64, rad/s
        Spins.
    radii : (N,) ndarray of float64, m
    meff_pair : (M,) ndarray of float64, kg
        Effective mass of each pair (read for viscous damping only).
    h : (2, 2) ndarray of float64, m
        Upper-triangular cell matrix.
    L : (2, 2) ndarray of float64, 1/s
        Velocity gradient of the cell.
    pi, pj : (M,) ndarray of int
        Pair ends, ``i < j``.
    img : (M, 2) ndarray of int
        Pair images.
    spring_in : (M,) ndarray of float64
        Tangential history (m for the linear law, N for Hertz-Mindlin).
    spring_out : (M,) ndarray of float64
        Receives the advanced history (may be ``spring_in`` itself).
    prm : (N_PRM,) ndarray of float64
        Model parameters at the ``P_*`` indices (the law at ``P_LAW``).
    fn_out, ft_out, fx_out, fy_out, ti_out, tj_out : (M,) ndarray of float64
        Receive each pair's normal and tangential force, its force on j (x, y) and the
        torques on i and j.
    part : (NCHUNK, 8) ndarray of float64
        Receives the chunk partial sums (columns ``C_*``).
    dt : float
        Time step, s.
    """

    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    radii: np.ndarray
    meff_pair: np.ndarray
    h: np.ndarray
    L: np.ndarray
    pi: np.ndarray
    pj: np.ndarray
    img: np.ndarray
    spring_in: np.ndarray
    spring_out: np.ndarray
    prm: np.ndarray
    fn_out: np.ndarray
    ft_out: np.ndarray
    fx_out: np.ndarray
    fy_out: np.ndarray
    ti_out: np.ndarray
    tj_out: np.ndarray
    part: np.ndarray
    dt: float


@njit(cache=True, inline="always")
def _pair_forces_loop(law, lp, a):
    # the loop of pair_forces under one law; ``a``: the fields of a PairForces as a
    # plain tuple, unpacked here, before the prange loop (see pair_forces)
    pos, vel, omega, radii, meff_pair, h, L, pi, pj, img, spring_in, spring_out = a[:12]
    prm, fn_out, ft_out, fx_out, fy_out, ti_out, tj_out, part, dt = a[12:]
    zeta = prm[P_ZETA]
    h00, h01, h11 = h[0, 0], h[0, 1], h[1, 1]
    L00, L01, L11 = L[0, 0], L[0, 1], L[1, 1]
    npair = pi.shape[0]
    for c in prange(NCHUNK):
        lo, hi = _chunk(npair, c)
        # the chunk's partial sums (columns C_*)
        sxx = syy = sxy = kxx = kyy = kxy = ovmax = ncont = 0.0
        for p in range(lo, hi):
            i = pi[p]
            j = pj[p]
            dx = pos[j, 0] + h00 * img[p, 0] + h01 * img[p, 1] - pos[i, 0]
            dy = pos[j, 1] + h11 * img[p, 1] - pos[i, 1]
            ri = radii[i]
            rj = radii[j]
            rs = ri + rj
            d2 = dx * dx + dy * dy
            if d2 >= rs * rs:
                spring_out[p] = 0.0
                fn_out[p] = 0.0
                ft_out[p] = 0.0
                fx_out[p] = 0.0
                fy_out[p] = 0.0
                ti_out[p] = 0.0
                tj_out[p] = 0.0
                continue
            nx, ny, tx, ty, ov, kn, kt, ai, aj, fn, ft, s = _contact(
                law, lp, zeta, dx, dy, d2, rs, ri, rj, meff_pair[p], vel[i, 0], vel[i, 1],
                vel[j, 0], vel[j, 1], omega[i], omega[j], L00, L01, L11, spring_in[p], dt,
            )  # fmt: skip
            spring_out[p] = s
            fx = fn * nx + ft * tx
            fy = fn * ny + ft * ty
            fn_out[p] = fn
            ft_out[p] = ft
            fx_out[p] = fx
            fy_out[p] = fy
            ti_out[p] = -ai * ft
            tj_out[p] = -aj * ft
            sxx += fx * dx
            syy += fy * dy
            sxy += 0.5 * (fx * dy + fy * dx)
            kxx += (kn * nx * nx + kt * tx * tx) * dx * dx
            kyy += (kn * ny * ny + kt * ty * ty) * dy * dy
            kxy += (kn * nx * nx + kt * tx * tx) * dy * dy
            rel = ov / min(ri, rj)
            if rel > ovmax:
                ovmax = rel
            ncont += 1.0
        _store_partials(part, c, sxx, syy, sxy, kxx, kyy, kxy, ovmax, ncont)


@njit(cache=True, parallel=True)
def pair_forces(s):
    """Contact forces of every pair at the current positions, under the law of
    ``s.prm[P_LAW]``; ``s`` a :class:`PairForces`.

    The tangential history is advanced over ``s.dt`` (the linear law's spring
    elongation, m; the Hertz-Mindlin tangential force, N), capped at the Coulomb limit,
    and written to ``s.spring_out`` (which may be ``s.spring_in`` itself, or a scratch
    array to evaluate forces without changing the state).

    ``s.part`` (NCHUNK, 8) receives chunk partial sums: sigma_xx, sigma_yy,
    sigma_xy (times area), K_xx, K_yy, K_xy (times area, with the law's tangent
    stiffnesses), max overlap/radius, number of contacts (columns ``C_*``).
    """
    # the fields as a plain tuple, unpacked before the loop: numba loses writes through
    # a named tuple's arrays inside a prange loop (numba issues 5872, 7135, 10338)
    a = s[:]
    if s.prm[P_LAW] == LAW_HERTZ_MINDLIN:
        _pair_forces_loop(hertz_mindlin, hertz_mindlin_params(s.prm), a)
    else:
        _pair_forces_loop(linear, linear_params(s.prm), a)


# The time step's pair kernel works on blocks of B pairs in three passes: gather the
# pair's particle data into short work vectors, evaluate the contact law on them (a
# loop without calls or stores through indices, which the compiler vectorises), then
# write the force rows and add the partial sums in pair order, with no branch on
# whether a pair touches (a pair apart has zero rows and adds zeros). The pair is
# ``_contact`` itself, so the results are bitwise those of ``pair_forces``.
B = 128
# rows of the work vectors ``buf[t]`` (one (NW, B) block per thread)
(W_DX, W_DY, W_RI, W_RJ, W_DVX, W_DVY, W_WI, W_WJ, W_S, W_MEFF,
 W_FX, W_FY, W_TI, W_TJ, W_REL, W_KXX, W_KYY, W_KXY) = range(18)  # fmt: skip
NW = 18


@njit(cache=True, inline="always")
def _block_pair(w_dx, w_dy, w_ri, w_rj, t):
    # pair t of a block: branch vector, radii, their sum, squared distance
    dx = w_dx[t]
    dy = w_dy[t]
    ri = w_ri[t]
    rj = w_rj[t]
    return dx, dy, ri, rj, ri + rj, dx * dx + dy * dy


@njit(cache=True, inline="always", error_model="numpy")
def _gather_block(b0, nb, ps, mass, h, pk, pb, spring, zeta, w):
    h00, h01, h11 = h[0, 0], h[0, 1], h[1, 1]
    for t in range(nb):
        p = b0 + t
        i = pk[p, 0]
        j = pk[p, 1]
        imx = float(pb[p, 0])
        imy = float(pb[p, 1])
        w[W_DX, t] = ps[j, PS_X] + h00 * imx + h01 * imy - ps[i, PS_X]
        w[W_DY, t] = ps[j, PS_Y] + h11 * imy - ps[i, PS_Y]
        w[W_RI, t] = ps[i, PS_R]
        w[W_RJ, t] = ps[j, PS_R]
        w[W_DVX, t] = ps[j, PS_VX] - ps[i, PS_VX]
        w[W_DVY, t] = ps[j, PS_VY] - ps[i, PS_VY]
        w[W_WI, t] = ps[i, PS_W]
        w[W_WJ, t] = ps[j, PS_W]
        w[W_S, t] = spring[p]
        if zeta > 0.0:
            mi = mass[i]
            mj = mass[j]
            w[W_MEFF, t] = mi * mj / (mi + mj)


@njit(cache=True, inline="always", error_model="numpy")
def _law_block(law, lp, zeta, b0, nb, L, dt, spring, w):
    # ``_contact`` on the work vectors (inlined: the loop has no calls, and its
    # branches become selects); pairs apart get zero force rows, a zero history and an
    # overlap ratio of -1. The velocities enter as (0, v_j - v_i): v - 0 = v exactly.
    L00, L01, L11 = L[0, 0], L[0, 1], L[1, 1]
    w_dx, w_dy, w_ri, w_rj = w[W_DX], w[W_DY], w[W_RI], w[W_RJ]
    w_dvx = w[W_DVX]
    w_dvy = w[W_DVY]
    w_wi = w[W_WI]
    w_wj = w[W_WJ]
    w_s = w[W_S]
    w_meff = w[W_MEFF]
    w_fx, w_fy, w_ti, w_tj = w[W_FX], w[W_FY], w[W_TI], w[W_TJ]
    w_rel = w[W_REL]
    for t in range(nb):
        dx, dy, ri, rj, rs, d2 = _block_pair(w_dx, w_dy, w_ri, w_rj, t)
        nx, ny, tx, ty, ov, kn, kt, ai, aj, fn, ft, s = _contact(
            law, lp, zeta, dx, dy, d2, rs, ri, rj, w_meff[t], 0.0, 0.0, w_dvx[t], w_dvy[t],
            w_wi[t], w_wj[t], L00, L01, L11, w_s[t], dt,
        )  # fmt: skip
        touch = d2 < rs * rs
        spring[b0 + t] = s if touch else 0.0
        w_fx[t] = fn * nx + ft * tx if touch else 0.0
        w_fy[t] = fn * ny + ft * ty if touch else 0.0
        w_ti[t] = -ai * ft if touch else 0.0
        w_tj[t] = -aj * ft if touch else 0.0
        # the overlap ratio, or -1 for a pair that does not touch
        w_rel[t] = ov / min(ri, rj) if touch else -1.0


@njit(cache=True, inline="always", error_model="numpy")
def _stiffness_block(law, lp, nb, w):
    # the affine-stiffness terms of ``pair_forces``, zero for pairs apart (``_contact``
    # again, for kn, kt, n and t only: a second loop, because one loop with all these
    # outputs is not vectorised)
    w_dx, w_dy, w_ri, w_rj = w[W_DX], w[W_DY], w[W_RI], w[W_RJ]
    w_kxx, w_kyy, w_kxy = w[W_KXX], w[W_KYY], w[W_KXY]
    for t in range(nb):
        dx, dy, ri, rj, rs, d2 = _block_pair(w_dx, w_dy, w_ri, w_rj, t)
        nx, ny, tx, ty, _, kn, kt, _, _, _, _, _ = _contact(
            law, lp, 0.0, dx, dy, d2, rs, ri, rj, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 0.0,
        )  # fmt: skip
        touch = d2 < rs * rs
        w_kxx[t] = (kn * nx * nx + kt * tx * tx) * dx * dx if touch else 0.0
        w_kyy[t] = (kn * ny * ny + kt * ty * ty) * dy * dy if touch else 0.0
        w_kxy[t] = (kn * nx * nx + kt * tx * tx) * dy * dy if touch else 0.0


class PairStep(NamedTuple):
    """The state of :func:`pair_step` (the time step's pair kernel).

    Parameters
    ----------
    ps : (N, N_PS) ndarray of float64
        Packed particle state (columns ``PS_*``).
    mass : (N,) ndarray of float64, kg
        Masses (read for viscous damping only).
    h : (2, 2) ndarray of float64, m
        Upper-triangular cell matrix.
    L : (2, 2) ndarray of float64, 1/s
        Velocity gradient of the cell.
    pk : (M, 4) ndarray of int32
        Pair ends and their rows of ``cb`` (:func:`sims.dem.kernels.build_pair_tables`).
    pb : (M, 4) ndarray of int8
        Pair images (columns 0 and 1).
    spring : (M,) ndarray of float64
        Tangential history (updated).
    prm : (N_PRM,) ndarray of float64
        Model parameters at the ``P_*`` indices (the law at ``P_LAW``).
    cb : (2M, 3) ndarray of float64, N and N m
        Receives the force and torque rows on i and on j.
    part : (NCHUNK, 8) ndarray of float64
        Receives the chunk partial sums (columns ``C_*``).
    buf : (threads, NW, B) ndarray of float64
        Work vectors, one block per thread.
    dt : float
        Time step, s.
    ksum : bool
        Accumulate the affine-stiffness sums (else ``part[:, 3:6]`` are zero).
    """

    ps: np.ndarray
    mass: np.ndarray
    h: np.ndarray
    L: np.ndarray
    pk: np.ndarray
    pb: np.ndarray
    spring: np.ndarray
    prm: np.ndarray
    cb: np.ndarray
    part: np.ndarray
    buf: np.ndarray
    dt: float
    ksum: bool


@njit(cache=True, inline="always", error_model="numpy")
def _pair_step_loop(law, lp, a):
    # the loop of pair_step under one law; ``a``: the fields of a PairStep as a plain
    # tuple, unpacked here, before the prange loop (see pair_step). The force on i goes
    # to row pk[p, 2] of ``cb``, the force on j to row pk[p, 3]; ``ksum``: accumulate
    # the affine-stiffness sums (only the stress servo reads them)
    ps, mass, h, L, pk, pb, spring, prm, cb, part, buf, dt, ksum = a
    zeta = prm[P_ZETA]
    for c in prange(NCHUNK):
        w = buf[get_thread_id()]
        lo, hi = _chunk(pk.shape[0], c)
        # the chunk's partial sums (columns C_*)
        sxx = syy = sxy = kxx = kyy = kxy = ovmax = ncont = 0.0
        for b0 in range(lo, hi, B):
            nb = min(B, hi - b0)
            _gather_block(b0, nb, ps, mass, h, pk, pb, spring, zeta, w)
            _law_block(law, lp, zeta, b0, nb, L, dt, spring, w)
            if ksum:
                _stiffness_block(law, lp, nb, w)
            for t in range(nb):
                # no branch on contact: a pair apart has zero force and torque (law
                # block) and a negative overlap ratio; its zero terms leave the sums as
                # they are (they start at +0.0)
                p = b0 + t
                qi = pk[p, 2]
                qj = pk[p, 3]
                fx = w[W_FX, t]
                fy = w[W_FY, t]
                cb[qi, 0] = -fx
                cb[qi, 1] = -fy
                cb[qi, 2] = w[W_TI, t]
                cb[qj, 0] = fx
                cb[qj, 1] = fy
                cb[qj, 2] = w[W_TJ, t]
                dx = w[W_DX, t]
                dy = w[W_DY, t]
                sxx += fx * dx
                syy += fy * dy
                sxy += 0.5 * (fx * dy + fy * dx)
                if ksum:
                    kxx += w[W_KXX, t]
                    kyy += w[W_KYY, t]
                    kxy += w[W_KXY, t]
                rel = w[W_REL, t]
                if rel > ovmax:
                    ovmax = rel
                ncont += 1.0 if rel >= 0.0 else 0.0
        _store_partials(part, c, sxx, syy, sxy, kxx, kyy, kxy, ovmax, ncont)


def _pair_step(s):
    """Time-step form of :func:`pair_forces` (law of ``s.prm[P_LAW]``); ``s`` a
    :class:`PairStep`. Updates ``s.spring`` in place and writes each pair's force and
    torque on i to row ``pk[p, 2]`` of ``s.cb`` (2M, 3) and on j to row ``pk[p, 3]``;
    ``s.part`` as in :func:`pair_forces`, except that the affine-stiffness sums
    ``part[:, 3:6]`` are zero unless ``s.ksum``. ``s.ps`` is the packed particle state
    (columns ``PS_*``; ``s.mass`` is read for viscous damping only), ``s.buf``
    (threads, NW, B) the work vectors of each thread."""
    # a plain tuple, unpacked before the loop, as in pair_forces
    a = s[:]
    if s.prm[P_LAW] == LAW_HERTZ_MINDLIN:
        _pair_step_loop(hertz_mindlin, hertz_mindlin_params(s.prm), a)
    else:
        _pair_step_loop(linear, linear_params(s.prm), a)


pair_step, _pair_step_serial = serial_and_parallel(_pair_step, error_model="numpy")

"""Pair kernels of the linear contact law (normal spring + Cundall-Strack tangential spring).

:func:`_contact_law` is the law of one pair; :func:`pair_forces` evaluates it for the
diagnostics and snapshots (per-pair output arrays), :func:`pair_step` inside the time
step (rows per particle, see :func:`sims.dem.kernels.build_pair_tables`), with the
serial form :func:`_pair_step_serial` used on one thread.
"""

from __future__ import annotations

import math

from numba import njit, prange

from sims.dem.kernels._layout import (
    C_KXX,
    C_KXY,
    C_KYY,
    C_NCONTACT,
    C_OVMAX,
    C_SXX,
    C_SXY,
    C_SYY,
    NCHUNK,
    P_E,
    P_KTR,
    P_MU,
    P_ZETA,
    _chunk,
)


@njit(cache=True, inline="always")
def _contact_law(
    dx,
    dy,
    d2,
    rs,
    ri,
    rj,
    kn,
    ktr,
    mu,
    zeta,
    meff,
    vix,
    viy,
    vjx,
    vjy,
    wi,
    wj,
    L00,
    L01,
    L11,
    s0,
    dt,
):
    """The contact law of one overlapping pair (``d2 < rs**2``), shared by every kernel.

    Linear normal spring ``kn * overlap`` (plus optional viscous damping, fraction
    ``zeta`` of critical, never attractive), Cundall-Strack tangential spring
    ``kt = ktr * kn`` advanced by the relative tangential velocity over ``dt`` from
    ``s0`` and capped at the Coulomb limit ``mu * kn * overlap``; lever arms to the
    middle of the overlap. ``vi*``, ``vj*`` are velocities, ``wi``, ``wj`` spins and
    ``L`` the cell velocity gradient (affine field). Returns
    ``(nx, ny, tx, ty, ov, kt, ai, aj, fn, ft, s)``.
    """
    dist = math.sqrt(d2)
    nx = dx / dist
    ny = dy / dist
    tx = -ny
    ty = nx
    ov = rs - dist
    kt = ktr * kn
    ai = ri - 0.5 * ov
    aj = rj - 0.5 * ov
    dvx = vjx - vix + L00 * dx + L01 * dy
    dvy = vjy - viy + L11 * dy
    vn = dvx * nx + dvy * ny
    vt = dvx * tx + dvy * ty - wi * ai - wj * aj
    s = s0 + vt * dt
    fel = kn * ov
    ft = -kt * s
    fmax = mu * fel
    if ft > fmax:
        ft = fmax
        s = -ft / kt
    elif ft < -fmax:
        ft = -fmax
        s = -ft / kt
    fn = fel
    if zeta > 0.0:
        fn = fel - 2.0 * zeta * math.sqrt(kn * meff) * vn
        if fn < 0.0:
            fn = 0.0
    return nx, ny, tx, ty, ov, kt, ai, aj, fn, ft, s


@njit(cache=True, parallel=True)
def pair_forces(
    pos,
    vel,
    omega,
    radii,
    meff_pair,
    h,
    L,
    pi,
    pj,
    img,
    spring_in,
    spring_out,
    dt,
    prm,
    fn_out,
    ft_out,
    fx_out,
    fy_out,
    ti_out,
    tj_out,
    part,
):
    """Contact forces of every pair at the current positions.

    The tangential spring is advanced by the relative tangential velocity over
    ``dt`` (Cundall-Strack), capped at the Coulomb limit, and written to
    ``spring_out`` (which may be ``spring_in`` itself, or a scratch array to
    evaluate forces without changing the state).

    ``part`` (NCHUNK, 8) receives chunk partial sums: sigma_xx, sigma_yy,
    sigma_xy (times area), K_xx, K_yy, K_xy (times area), max overlap/radius,
    number of contacts (columns ``C_*``).
    """
    E, ktr, mu, zeta = prm[P_E], prm[P_KTR], prm[P_MU], prm[P_ZETA]
    h00, h01, h11 = h[0, 0], h[0, 1], h[1, 1]
    L00, L01, L11 = L[0, 0], L[0, 1], L[1, 1]
    npair = pi.shape[0]
    for c in prange(NCHUNK):
        lo, hi = _chunk(npair, c)
        sxx = 0.0
        syy = 0.0
        sxy = 0.0
        kxx = 0.0
        kyy = 0.0
        kxy = 0.0
        ovmax = 0.0
        ncont = 0.0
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
            kn = E * 2.0 * ri * rj / rs
            nx, ny, tx, ty, ov, kt, ai, aj, fn, ft, s = _contact_law(
                dx,
                dy,
                d2,
                rs,
                ri,
                rj,
                kn,
                ktr,
                mu,
                zeta,
                meff_pair[p],
                vel[i, 0],
                vel[i, 1],
                vel[j, 0],
                vel[j, 1],
                omega[i],
                omega[j],
                L00,
                L01,
                L11,
                spring_in[p],
                dt,
            )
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
        part[c, C_SXX] = sxx
        part[c, C_SYY] = syy
        part[c, C_SXY] = sxy
        part[c, C_KXX] = kxx
        part[c, C_KYY] = kyy
        part[c, C_KXY] = kxy
        part[c, C_OVMAX] = ovmax
        part[c, C_NCONTACT] = ncont


@njit(cache=True, inline="always")
def _pair_step_chunk(
    c, pos, vel, omega, radii, mass, h, L, pk, pb, spring, dt, prm, cbi, cbj, part, ksum
):
    # The contact law is ``_contact_law``, as in ``pair_forces`` (bitwise identical
    # results); the force on i goes to row p of ``cbi``, the force on j to row qj of ``cbj``.
    # ``ksum``: accumulate the affine-stiffness sums (only the stress servo reads them).
    E, ktr, mu, zeta = prm[P_E], prm[P_KTR], prm[P_MU], prm[P_ZETA]
    h00, h01, h11 = h[0, 0], h[0, 1], h[1, 1]
    L00, L01, L11 = L[0, 0], L[0, 1], L[1, 1]
    lo, hi = _chunk(pk.shape[0], c)
    sxx = 0.0
    syy = 0.0
    sxy = 0.0
    kxx = 0.0
    kyy = 0.0
    kxy = 0.0
    ovmax = 0.0
    ncont = 0.0
    for p in range(lo, hi):
        i = pk[p, 0]
        j = pk[p, 1]
        imx = float(pb[p, 0])
        imy = float(pb[p, 1])
        dx = pos[j, 0] + h00 * imx + h01 * imy - pos[i, 0]
        dy = pos[j, 1] + h11 * imy - pos[i, 1]
        ri = radii[i]
        rj = radii[j]
        rs = ri + rj
        d2 = dx * dx + dy * dy
        qj = pk[p, 2]
        if d2 >= rs * rs:
            if pb[p, 2] == 1:  # apart at the previous step too: nothing changes
                continue
            pb[p, 2] = 1
            spring[p] = 0.0
            cbi[p, 0] = 0.0
            cbi[p, 1] = 0.0
            cbi[p, 2] = 0.0
            cbj[qj, 0] = 0.0
            cbj[qj, 1] = 0.0
            cbj[qj, 2] = 0.0
            continue
        if pb[p, 2] == 1:
            pb[p, 2] = 0
        kn = E * 2.0 * ri * rj / rs
        meff = 0.0
        if zeta > 0.0:
            meff = mass[i] * mass[j] / (mass[i] + mass[j])
        nx, ny, tx, ty, ov, kt, ai, aj, fn, ft, s = _contact_law(
            dx,
            dy,
            d2,
            rs,
            ri,
            rj,
            kn,
            ktr,
            mu,
            zeta,
            meff,
            vel[i, 0],
            vel[i, 1],
            vel[j, 0],
            vel[j, 1],
            omega[i],
            omega[j],
            L00,
            L01,
            L11,
            spring[p],
            dt,
        )
        spring[p] = s
        fx = fn * nx + ft * tx
        fy = fn * ny + ft * ty
        cbi[p, 0] = -fx
        cbi[p, 1] = -fy
        cbi[p, 2] = -ai * ft
        cbj[qj, 0] = fx
        cbj[qj, 1] = fy
        cbj[qj, 2] = -aj * ft
        sxx += fx * dx
        syy += fy * dy
        sxy += 0.5 * (fx * dy + fy * dx)
        if ksum:
            kxx += (kn * nx * nx + kt * tx * tx) * dx * dx
            kyy += (kn * ny * ny + kt * ty * ty) * dy * dy
            kxy += (kn * nx * nx + kt * tx * tx) * dy * dy
        mr = min(ri, rj)
        # ov / mr > ovmax implies ov > ovmax mr: skip the division when it cannot win
        if ov > 0.9999999 * ovmax * mr:
            rel = ov / mr
            if rel > ovmax:
                ovmax = rel
        ncont += 1.0
    part[c, C_SXX] = sxx
    part[c, C_SYY] = syy
    part[c, C_SXY] = sxy
    part[c, C_KXX] = kxx
    part[c, C_KYY] = kyy
    part[c, C_KXY] = kxy
    part[c, C_OVMAX] = ovmax
    part[c, C_NCONTACT] = ncont


@njit(cache=True, parallel=True)
def pair_step(pos, vel, omega, radii, mass, h, L, pk, pb, spring, dt, prm, cbi, cbj, part, ksum):
    """Time-step form of :func:`pair_forces` (threaded): updates ``spring`` in place and
    writes each pair's force and torque on i to row ``p`` of ``cbi`` (M, 3) and on j
    to row ``pk[p, 2]`` of ``cbj`` (M, 3); ``part`` as in :func:`pair_forces`, except
    that the affine-stiffness sums ``part[:, 3:6]`` are zero unless ``ksum``."""
    for c in prange(NCHUNK):
        _pair_step_chunk(
            c, pos, vel, omega, radii, mass, h, L, pk, pb, spring, dt, prm, cbi, cbj, part, ksum
        )


@njit(cache=True)
def _pair_step_serial(
    pos, vel, omega, radii, mass, h, L, pk, pb, spring, dt, prm, cbi, cbj, part, ksum
):
    # :func:`pair_step` on one thread without an OpenMP region: the same chunks in the
    # same order, hence bitwise the same forces and partial sums
    for c in range(NCHUNK):
        _pair_step_chunk(
            c, pos, vel, omega, radii, mass, h, L, pk, pb, spring, dt, prm, cbi, cbj, part, ksum
        )

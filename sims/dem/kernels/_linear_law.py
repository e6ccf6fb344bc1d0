"""Pair kernels of the linear contact law (normal spring + Cundall-Strack tangential spring).

:func:`_contact_law` is the law of one pair; :func:`pair_forces` evaluates it for the
diagnostics and snapshots (per-pair output arrays), :func:`pair_step` inside the time
step (rows per particle, see :func:`sims.dem.kernels.build_pair_tables`), with the
serial form :func:`_pair_step_serial` used on one thread.
"""

from __future__ import annotations

import math

from numba import get_thread_id, njit, prange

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
    PS_R,
    PS_VX,
    PS_VY,
    PS_W,
    PS_X,
    PS_Y,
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


# The time step's pair kernel works on blocks of B pairs in three passes: gather the
# pair's particle data into short work vectors, evaluate the contact law on them (a
# loop without calls or stores through indices, which the compiler vectorises), then
# write the force rows and add the partial sums in pair order, with no branch on
# whether a pair touches (a pair apart has zero rows and adds zeros). The law is
# ``_contact_law`` itself, so the results are bitwise those of ``pair_forces``.
B = 128
# rows of the work vectors ``buf[t]`` (one (NW, B) block per thread)
(W_DX, W_DY, W_RI, W_RJ, W_DVX, W_DVY, W_WI, W_WJ, W_S, W_MEFF,
 W_FX, W_FY, W_TI, W_TJ, W_REL, W_KXX, W_KYY, W_KXY) = range(18)  # fmt: skip
NW = 18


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
def _law_block(b0, nb, prm, L, dt, spring, w):
    # ``_contact_law`` on the work vectors (inlined: the loop has no calls, and its
    # branches become selects); pairs apart get zero force rows, a zero spring and an
    # overlap ratio of -1. The velocities enter as (0, v_j - v_i): v - 0 = v exactly.
    E, ktr, mu, zeta = prm[P_E], prm[P_KTR], prm[P_MU], prm[P_ZETA]
    L00, L01, L11 = L[0, 0], L[0, 1], L[1, 1]
    w_dx = w[W_DX]
    w_dy = w[W_DY]
    w_ri = w[W_RI]
    w_rj = w[W_RJ]
    w_dvx = w[W_DVX]
    w_dvy = w[W_DVY]
    w_wi = w[W_WI]
    w_wj = w[W_WJ]
    w_s = w[W_S]
    w_meff = w[W_MEFF]
    w_fx = w[W_FX]
    w_fy = w[W_FY]
    w_ti = w[W_TI]
    w_tj = w[W_TJ]
    w_rel = w[W_REL]
    for t in range(nb):
        dx = w_dx[t]
        dy = w_dy[t]
        ri = w_ri[t]
        rj = w_rj[t]
        rs = ri + rj
        d2 = dx * dx + dy * dy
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
            w_meff[t],
            0.0,
            0.0,
            w_dvx[t],
            w_dvy[t],
            w_wi[t],
            w_wj[t],
            L00,
            L01,
            L11,
            w_s[t],
            dt,
        )
        touch = d2 < rs * rs
        spring[b0 + t] = s if touch else 0.0
        w_fx[t] = fn * nx + ft * tx if touch else 0.0
        w_fy[t] = fn * ny + ft * ty if touch else 0.0
        w_ti[t] = -ai * ft if touch else 0.0
        w_tj[t] = -aj * ft if touch else 0.0
        # the overlap ratio, or -1 for a pair that does not touch
        w_rel[t] = ov / min(ri, rj) if touch else -1.0


@njit(cache=True, inline="always", error_model="numpy")
def _stiffness_block(nb, prm, w):
    # the affine-stiffness terms of ``pair_forces``, zero for pairs apart (kn, n and t
    # computed again as in _law_block: a second loop, because one loop with all these
    # outputs is not vectorised)
    E, ktr = prm[P_E], prm[P_KTR]
    w_dx = w[W_DX]
    w_dy = w[W_DY]
    w_ri = w[W_RI]
    w_rj = w[W_RJ]
    w_kxx = w[W_KXX]
    w_kyy = w[W_KYY]
    w_kxy = w[W_KXY]
    for t in range(nb):
        dx = w_dx[t]
        dy = w_dy[t]
        ri = w_ri[t]
        rj = w_rj[t]
        rs = ri + rj
        kn = E * 2.0 * ri * rj / rs
        dist = math.sqrt(dx * dx + dy * dy)
        nx = dx / dist
        ny = dy / dist
        tx = -ny
        ty = nx
        kt = ktr * kn
        touch = dx * dx + dy * dy < rs * rs
        w_kxx[t] = (kn * nx * nx + kt * tx * tx) * dx * dx if touch else 0.0
        w_kyy[t] = (kn * ny * ny + kt * ty * ty) * dy * dy if touch else 0.0
        w_kxy[t] = (kn * nx * nx + kt * tx * tx) * dy * dy if touch else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _pair_step_chunk(c, ps, mass, h, L, pk, pb, spring, dt, prm, cb, part, ksum, w):
    # the force on i goes to row pk[p, 2] of ``cb``, the force on j to row pk[p, 3];
    # ``ksum``: accumulate the affine-stiffness sums (only the stress servo reads them)
    zeta = prm[P_ZETA]
    lo, hi = _chunk(pk.shape[0], c)
    sxx = 0.0
    syy = 0.0
    sxy = 0.0
    kxx = 0.0
    kyy = 0.0
    kxy = 0.0
    ovmax = 0.0
    ncont = 0.0
    for b0 in range(lo, hi, B):
        nb = min(B, hi - b0)
        _gather_block(b0, nb, ps, mass, h, pk, pb, spring, zeta, w)
        _law_block(b0, nb, prm, L, dt, spring, w)
        if ksum:
            _stiffness_block(nb, prm, w)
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
    part[c, C_SXX] = sxx
    part[c, C_SYY] = syy
    part[c, C_SXY] = sxy
    part[c, C_KXX] = kxx
    part[c, C_KYY] = kyy
    part[c, C_KXY] = kxy
    part[c, C_OVMAX] = ovmax
    part[c, C_NCONTACT] = ncont


@njit(cache=True, parallel=True, error_model="numpy")
def pair_step(ps, mass, h, L, pk, pb, spring, dt, prm, cb, part, ksum, buf):
    """Time-step form of :func:`pair_forces` (threaded): updates ``spring`` in place and
    writes each pair's force and torque on i to row ``pk[p, 2]`` of ``cb`` (2M, 3) and
    on j to row ``pk[p, 3]``; ``part`` as in :func:`pair_forces`, except that the
    affine-stiffness sums ``part[:, 3:6]`` are zero unless ``ksum``. ``ps`` is the
    packed particle state (columns ``PS_*``; ``mass`` is read for viscous damping only),
    ``buf`` (threads, NW, B) the work
    vectors of each thread."""
    for c in prange(NCHUNK):
        w = buf[get_thread_id()]
        _pair_step_chunk(c, ps, mass, h, L, pk, pb, spring, dt, prm, cb, part, ksum, w)


@njit(cache=True, error_model="numpy")
def _pair_step_serial(ps, mass, h, L, pk, pb, spring, dt, prm, cb, part, ksum, buf):
    # :func:`pair_step` on one thread without an OpenMP region: the same chunks in the
    # same order, hence bitwise the same forces and partial sums
    w = buf[0]
    for c in range(NCHUNK):
        _pair_step_chunk(c, ps, mass, h, L, pk, pb, spring, dt, prm, cb, part, ksum, w)

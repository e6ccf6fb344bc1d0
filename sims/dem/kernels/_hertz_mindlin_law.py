"""Pair kernels of the Hertz-Mindlin contact law (``prm[P_LAW] == LAW_HERTZ_MINDLIN``).

Separate kernels, selected once per step in :func:`sims.dem.kernels.run_steps` (and by
the engine for the diagnostic evaluation), so that the linear kernels
(:mod:`sims.dem.kernels._linear_law`) are untouched: linear runs are bitwise what they
were before this law existed. Hertz for spheres (the 2D convention of YADE and LAMMPS
2D runs, see docs/contact-laws.md), with ``a = sqrt(R* ov)``:

- ``fn = 4/3 E* a ov``, tangent normal stiffness ``dfn/dov = 2 E* a``;
- Mindlin no-slip tangential stiffness ``kt = 8 G* a``, and the tangential force
  updated incrementally, ``ft <- ft - kt vt dt`` (LAMMPS ``tangential mindlin/force``;
  YADE ``Law2_ScGeom_MindlinPhys_Mindlin``), capped at ``mu fn``.

``spring`` holds the tangential force ft itself (N), not an elongation: with a
stiffness that changes with the overlap only the force is a state. The same two forms
as the linear law: :func:`pair_forces_hm` for diagnostics and snapshots,
:func:`pair_step_hm` inside the time step.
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
    P_ESTAR,
    P_GSTAR,
    P_MU,
    P_ZETA,
    _chunk,
)


@njit(cache=True, inline="always")
def _contact_law_hm(
    dx,
    dy,
    d2,
    rs,
    ri,
    rj,
    estar,
    gstar,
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
    ft0,
    dt,
):
    """Hertz-Mindlin law of one overlapping pair; arguments as :func:`_contact_law`
    with the effective moduli ``estar``, ``gstar`` (Pa) instead of ``kn, ktr`` and the
    previous tangential force ``ft0`` (N) instead of the spring elongation. Returns
    ``(nx, ny, tx, ty, ov, kn, kt, ai, aj, fn, ft)`` with the tangent stiffnesses
    ``kn = 2 E* a`` and ``kt = 8 G* a`` (N/m)."""
    dist = math.sqrt(d2)
    nx = dx / dist
    ny = dy / dist
    tx = -ny
    ty = nx
    ov = rs - dist
    a = math.sqrt(ri * rj / rs * ov)
    kn = 2.0 * estar * a
    kt = 8.0 * gstar * a
    ai = ri - 0.5 * ov
    aj = rj - 0.5 * ov
    dvx = vjx - vix + L00 * dx + L01 * dy
    dvy = vjy - viy + L11 * dy
    vn = dvx * nx + dvy * ny
    vt = dvx * tx + dvy * ty - wi * ai - wj * aj
    fel = (2.0 / 3.0) * kn * ov  # 4/3 E* a ov
    ft = ft0 - kt * vt * dt
    fmax = mu * fel
    if ft > fmax:
        ft = fmax
    elif ft < -fmax:
        ft = -fmax
    fn = fel
    if zeta > 0.0:
        # fraction ``zeta`` of the critical damping of the tangent stiffness
        fn = fel - 2.0 * zeta * math.sqrt(kn * meff) * vn
        if fn < 0.0:
            fn = 0.0
    return nx, ny, tx, ty, ov, kn, kt, ai, aj, fn, ft


@njit(cache=True, inline="always")
def _pair_step_chunk_hm(c, pos, vel, omega, radii, mass, h, L, pk, pb, spring, dt, prm, cb, part):
    # :func:`_pair_step_chunk` with the Hertz-Mindlin law (same tables, rows, partials)
    estar, gstar, mu, zeta = prm[P_ESTAR], prm[P_GSTAR], prm[P_MU], prm[P_ZETA]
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
        qi = pk[p, 2]
        qj = pk[p, 3]
        if d2 >= rs * rs:
            if pb[p, 2] == 1:
                continue
            pb[p, 2] = 1
            spring[p] = 0.0
            cb[qi, 0] = 0.0
            cb[qi, 1] = 0.0
            cb[qi, 2] = 0.0
            cb[qj, 0] = 0.0
            cb[qj, 1] = 0.0
            cb[qj, 2] = 0.0
            continue
        if pb[p, 2] == 1:
            pb[p, 2] = 0
        meff = 0.0
        if zeta > 0.0:
            meff = mass[i] * mass[j] / (mass[i] + mass[j])
        nx, ny, tx, ty, ov, kn, kt, ai, aj, fn, ft = _contact_law_hm(
            dx,
            dy,
            d2,
            rs,
            ri,
            rj,
            estar,
            gstar,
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
        spring[p] = ft
        fx = fn * nx + ft * tx
        fy = fn * ny + ft * ty
        cb[qi, 0] = -fx
        cb[qi, 1] = -fy
        cb[qi, 2] = -ai * ft
        cb[qj, 0] = fx
        cb[qj, 1] = fy
        cb[qj, 2] = -aj * ft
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


@njit(cache=True, parallel=True)
def pair_step_hm(pos, vel, omega, radii, mass, h, L, pk, pb, spring, dt, prm, cb, part):
    """:func:`pair_step` with the Hertz-Mindlin law (``spring`` holds ft, N)."""
    for c in prange(NCHUNK):
        _pair_step_chunk_hm(
            c, pos, vel, omega, radii, mass, h, L, pk, pb, spring, dt, prm, cb, part
        )


@njit(cache=True, parallel=True)
def pair_forces_hm(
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
    """:func:`pair_forces` with the Hertz-Mindlin law (``spring_*`` hold ft, N)."""
    estar, gstar, mu, zeta = prm[P_ESTAR], prm[P_GSTAR], prm[P_MU], prm[P_ZETA]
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
            nx, ny, tx, ty, ov, kn, kt, ai, aj, fn, ft = _contact_law_hm(
                dx,
                dy,
                d2,
                rs,
                ri,
                rj,
                estar,
                gstar,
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
            spring_out[p] = ft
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

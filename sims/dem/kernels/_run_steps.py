"""The step driver: :func:`run_steps` advances the state by up to ``nsteps`` time steps."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sims.dem.kernels._hertz_mindlin_law import pair_step_hm
from sims.dem.kernels._integration import (
    _power,
    _step_integrate_serial,
    gather_rows,
    servo,
    step_integrate,
)
from sims.dem.kernels._layout import (
    BLOW_NAN,
    BLOW_OVERLAP,
    BLOW_VELOCITY,
    F_A,
    F_A0,
    F_DT,
    F_DTMAX,
    F_FA,
    F_FDEC,
    F_FINC,
    F_NDELAY,
    F_NPOS,
    F_ON,
    LAW_HERTZ_MINDLIN,
    NCHUNK,
    OK,
    P_ALPHA,
    P_BETA,
    P_LAW,
    P_MAXSTRAIN,
    P_OVDT,
    P_OVMAX,
    P_RMAX,
    P_SKIN,
    P_VMAX,
    REBUILD,
    RETIME,
    S_MAXMOVE,
    S_NCONTACT,
    S_OVMAX,
    S_STEPS,
    S_SXX,
    S_SXY,
    S_SYY,
    S_TIME,
)
from sims.dem.kernels._linear_law import _pair_step_serial, pair_step
from sims.dem.kernels._walls import wall_forces


@njit(cache=True)
def run_steps(
    nsteps,
    pos,
    vel,
    omega,
    radii,
    inv_m,
    inv_i,
    mass,
    h,
    L,
    iptr,
    jptr,
    pk,
    pb,
    cbi,
    cbj,
    spring,
    pos0,
    h0inv,
    prm,
    mode,
    target,
    rate,
    fire,
    stats,
    force,
    torque,
    part8,
    part5,
    part2,
    per,
    sw,
    wfn,
    wft,
    wf,
    partw,
    serial=False,
):
    """Advance up to ``nsteps`` leapfrog steps (``serial``: one thread, no OpenMP regions).

    Returns ``(steps_done, status)``: ``status`` is OK, REBUILD (the pair list must
    be rebuilt before continuing), or a BLOW_* code (the state is left as it was at
    the start of the offending step's integration, i.e. forces are valid but no
    step beyond the last good one was taken).

    ``stats`` (float64, N_STATS) accumulates, at the S_* indices: time, steps, last sigma_xx,
    sigma_yy, sigma_xy, max overlap ratio, contacts, max |v| dt / rmin.
    """
    skin = prm[P_SKIN]
    walls = per[0] == 0 or per[1] == 0
    hertz = prm[P_LAW] == LAW_HERTZ_MINDLIN
    rmax = prm[P_RMAX]
    ovlim = prm[P_OVMAX]
    vlim = prm[P_VMAX]
    sig = np.zeros(3)
    kaff = np.zeros(3)
    M = np.empty((2, 2))
    # speed only, never results: the affine stiffness only for a stress-controlled
    # component (the servo reads nothing else of it)
    ksum = mode[0] == 1 or mode[1] == 1 or mode[2] == 1
    done = 0
    while done < nsteps:
        dt = fire[F_DT]
        area = h[0, 0] * h[1, 1]
        if hertz:
            pair_step_hm(
                pos, vel, omega, radii, mass, h, L, pk, pb, spring, dt, prm, cbi, cbj, part8
            )
        else:
            args = (pos, vel, omega, radii, mass, h, L, pk, pb, spring, dt, prm, cbi, cbj, part8)
            if serial:
                _pair_step_serial(*args, ksum)
            else:
                pair_step(*args, ksum)
        for a in range(3):
            sig[a] = 0.0
            kaff[a] = 0.0
        ovmax = 0.0
        ncont = 0.0
        for c in range(NCHUNK):
            sig[0] += part8[c, 0]
            sig[1] += part8[c, 1]
            sig[2] += part8[c, 2]
            kaff[0] += part8[c, 3]
            kaff[1] += part8[c, 4]
            kaff[2] += part8[c, 5]
            if part8[c, 6] > ovmax:
                ovmax = part8[c, 6]
            ncont += part8[c, 7]
        if walls:
            wall_forces(pos, vel, omega, radii, h, L, per, sw, sw, dt, prm, wfn, wft, wf, partw)
            for c in range(NCHUNK):
                sig[0] += partw[c, 0]
                sig[1] += partw[c, 1]
                sig[2] += partw[c, 2]
                if partw[c, 3] > ovmax:
                    ovmax = partw[c, 3]
        for a in range(3):
            sig[a] /= area
            kaff[a] /= area
        stats[S_SXX] = sig[0]
        stats[S_SYY] = sig[1]
        stats[S_SXY] = sig[2]
        stats[S_OVMAX] = ovmax
        stats[S_NCONTACT] = ncont
        if ovmax > ovlim:
            return done, BLOW_OVERLAP
        if not (math.isfinite(sig[0]) and math.isfinite(sig[1]) and math.isfinite(sig[2])):
            return done, BLOW_NAN
        mix_a = 0.0
        cv = 0.0
        cw = 0.0
        fire_on = fire[F_ON] > 0.0
        if fire_on:
            gather_rows(iptr, jptr, cbi, cbj, wf, force, torque)
            _power(vel, omega, force, torque, part5)
            pw = 0.0
            v2 = 0.0
            f2 = 0.0
            w2 = 0.0
            t2 = 0.0
            for c in range(NCHUNK):
                pw += part5[c, 0]
                v2 += part5[c, 1]
                f2 += part5[c, 2]
                w2 += part5[c, 3]
                t2 += part5[c, 4]
            if pw > 0.0:
                fire[F_NPOS] += 1.0
                if fire[F_NPOS] > fire[F_NDELAY]:
                    fire[F_DT] = min(fire[F_DT] * fire[F_FINC], fire[F_DTMAX])
                    fire[F_A] *= fire[F_FA]
                mix_a = fire[F_A]
                cv = math.sqrt(v2 / f2) if f2 > 0.0 else 0.0
                cw = math.sqrt(w2 / t2) if t2 > 0.0 else 0.0
            else:
                fire[F_NPOS] = 0.0
                fire[F_DT] = max(fire[F_DT] * fire[F_FDEC], 0.1 * fire[F_DTMAX])
                fire[F_A] = fire[F_A0]
                for k in range(vel.shape[0]):
                    vel[k, 0] = 0.0
                    vel[k, 1] = 0.0
                    omega[k] = 0.0
            dt = fire[F_DT]
        servo(h, L, sig, kaff, mode, target, rate, prm[P_BETA], prm[P_MAXSTRAIN], dt)
        # cell update h <- (I + L dt) h, and the affine map since the last build
        h00 = h[0, 0] + dt * L[0, 0] * h[0, 0]
        h01 = h[0, 1] + dt * (L[0, 0] * h[0, 1] + L[0, 1] * h[1, 1])
        h11 = h[1, 1] + dt * L[1, 1] * h[1, 1]
        h[0, 0] = h00
        h[0, 1] = h01
        h[1, 1] = h11
        M[0, 0] = h00 * h0inv[0, 0]
        M[0, 1] = h00 * h0inv[0, 1] + h01 * h0inv[1, 1]
        M[1, 0] = 0.0
        M[1, 1] = h11 * h0inv[1, 1]
        alpha = prm[P_ALPHA]
        iargs = (pos, vel, omega, force, torque, inv_m, inv_i, L, dt, alpha, mix_a, cv, cw)
        iargs2 = (pos0, M, part2, not fire_on, walls, iptr, jptr, cbi, cbj, wf)
        if serial:
            _step_integrate_serial(*iargs, *iargs2)
        else:
            step_integrate(*iargs, *iargs2)
        dmax = 0.0
        vmax = 0.0
        for c in range(NCHUNK):
            if part2[c, 0] > dmax:
                dmax = part2[c, 0]
            if part2[c, 1] > vmax:
                vmax = part2[c, 1]
        stats[S_TIME] += dt
        stats[S_STEPS] += 1.0
        stats[S_MAXMOVE] = vmax * dt
        done += 1
        if not math.isfinite(vmax):
            return done, BLOW_NAN
        if vmax * dt > vlim:
            return done, BLOW_VELOCITY
        e = math.sqrt((M[0, 0] - 1.0) ** 2 + M[0, 1] ** 2 + (M[1, 1] - 1.0) ** 2)
        if 2.0 * math.sqrt(dmax) + e * (2.0 * rmax + skin) >= skin:
            return done, REBUILD
        if hertz and ovmax > 0.8 * prm[P_OVDT]:
            return done, RETIME
    return done, OK

"""The step driver: :func:`run_steps` advances the state by up to ``nsteps`` time steps.

Its arrays come in the groups of :class:`Particles`, :class:`Cell`, :class:`PairList`,
:class:`Walls`, :class:`Control` and :class:`Scratch` (named tuples: numba passes them
like separate arguments, and reads their fields at compile time). One step is the pair
forces of the contact law, the stress and affine-stiffness sums (:func:`_pair_partials`,
:func:`_add_wall_partials`), the blow-up checks, FIRE's adaptation
(:func:`_fire_update`), the servo and the cell update (:func:`_advance_cell`), the
leapfrog update, and the checks that end a block (:func:`_needs_rebuild`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from sims.dem.kernels._integration import (
    Leapfrog,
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
    C_KXX,
    C_KXY,
    C_KYY,
    C_NCONTACT,
    C_OVMAX,
    C_SXX,
    C_SXY,
    C_SYY,
    CW_OVMAX,
    CW_SXX,
    CW_SXY,
    CW_SYY,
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
    P_LAW,
    P_OVDT,
    P_OVMAX,
    P_RMAX,
    P_SKIN,
    P_VMAX,
    PS_II,
    PS_IM,
    PS_R,
    PS_VX,
    PS_VY,
    PS_W,
    PS_X,
    PS_Y,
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
from sims.dem.kernels._pair_loop import PairStep, _pair_step_serial, pair_step
from sims.dem.kernels._walls import WallContacts, wall_forces


class Particles(NamedTuple):
    """Per-particle arrays of :func:`run_steps` (internal particle order).

    Parameters
    ----------
    pos : (N, 2) ndarray of float64, m
        Centres (updated).
    vel : (N, 2) ndarray of float64, m/s
        Velocities about the affine field (updated).
    omega : (N,) ndarray of float64, rad/s
        Spins (updated).
    radii : (N,) ndarray of float64, m
    inv_m : (N,) ndarray of float64, 1/kg
    inv_i : (N,) ndarray of float64, 1/(kg m^2)
    mass : (N,) ndarray of float64, kg
    """

    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    radii: np.ndarray
    inv_m: np.ndarray
    inv_i: np.ndarray
    mass: np.ndarray


class Cell(NamedTuple):
    """The periodic cell of :func:`run_steps`.

    Parameters
    ----------
    h : (2, 2) ndarray of float64, m
        Upper-triangular cell matrix (updated).
    L : (2, 2) ndarray of float64, 1/s
        Velocity gradient of the cell (set by the servo at every step).
    h0inv : (2, 2) ndarray of float64, 1/m
        Inverse of ``h`` at the last pair-list build.
    """

    h: np.ndarray
    L: np.ndarray
    h0inv: np.ndarray


class PairList(NamedTuple):
    """The Verlet pair list of :func:`run_steps` and the state it was built at.

    Parameters
    ----------
    rptr : (N + 1,) ndarray of int64
        Particle k's force rows are ``cb[rptr[k]:rptr[k + 1]]``
        (:func:`sims.dem.kernels.build_pair_tables`).
    pk : (M, 4) ndarray of int32
        Pair ends and their rows of ``cb`` (:func:`sims.dem.kernels.build_pair_tables`).
    pb : (M, 4) ndarray of int8
        Pair images (columns 0 and 1).
    cb : (2M, 3) ndarray of float64, N and N m
        Force and torque rows of the pairs on i and on j (updated).
    spring : (M,) ndarray of float64, m (linear law) or N (Hertz-Mindlin)
        Tangential history (updated).
    pos0 : (N, 2) ndarray of float64, m
        Centres at the last pair-list build.
    """

    rptr: np.ndarray
    pk: np.ndarray
    pb: np.ndarray
    cb: np.ndarray
    spring: np.ndarray
    pos0: np.ndarray


class Walls(NamedTuple):
    """Periodicity and the flat walls of the non-periodic axes (see ``wall_forces``).

    Parameters
    ----------
    per : (2,) ndarray of int64
        1 for a periodic axis, 0 for an axis bounded by walls.
    sw : (N, 4) ndarray of float64, m
        Tangential springs of the wall contacts (updated).
    wfn, wft : (N, 4) ndarray of float64, N
        Normal and tangential wall forces (updated).
    wf : (N, 3) ndarray of float64, N and N m
        Wall force (x, y) and torque on each particle (updated).
    """

    per: np.ndarray
    sw: np.ndarray
    wfn: np.ndarray
    wft: np.ndarray
    wf: np.ndarray


class Control(NamedTuple):
    """Parameters and controllers of :func:`run_steps`.

    Parameters
    ----------
    prm : (N_PRM,) ndarray of float64
        Model parameters at the ``P_*`` indices.
    mode : (3,) ndarray of int64
        1 for a stress-controlled component (xx, yy, xy), 0 for a strain-controlled one.
    target : (3,) ndarray of float64, N/m
        Stress targets of the stress-controlled components.
    rate : (3,) ndarray of float64, 1/s
        Velocity gradient of the strain-controlled components.
    fire : (N_FIRE,) ndarray of float64
        FIRE state at the ``F_*`` indices (updated).
    """

    prm: np.ndarray
    mode: np.ndarray
    target: np.ndarray
    rate: np.ndarray
    fire: np.ndarray


class Scratch(NamedTuple):
    """Work arrays of :func:`run_steps` (contents undefined between calls).

    Parameters
    ----------
    force : (N, 2) ndarray of float64, N
        Net forces (written for FIRE only).
    torque : (N,) ndarray of float64, N m
        Net torques (written for FIRE only).
    part8 : (NCHUNK, 8) ndarray of float64
        Chunk partial sums of the pair kernels.
    part5 : (NCHUNK, 5) ndarray of float64
        Chunk partial sums of FIRE's power and norms.
    part2 : (NCHUNK, 2) ndarray of float64
        Chunk maxima of the leapfrog update (displacement^2, speed).
    partw : (NCHUNK, 4) ndarray of float64
        Chunk partial sums of the wall kernel.
    ps : (N, N_PS) ndarray of float64
        Packed particle state of the pair kernel (filled at entry).
    buf : (threads, NW, B) ndarray of float64
        Work vectors of the pair kernel, one block per thread.
    """

    force: np.ndarray
    torque: np.ndarray
    part8: np.ndarray
    part5: np.ndarray
    part2: np.ndarray
    partw: np.ndarray
    ps: np.ndarray
    buf: np.ndarray


@njit(cache=True, inline="always")
def _pack_state(pos, vel, omega, radii, inv_m, inv_i, ps):
    """Copy the particle state into the packed array ``ps`` (columns ``PS_*``)."""
    for k in range(pos.shape[0]):
        ps[k, PS_X] = pos[k, 0]
        ps[k, PS_Y] = pos[k, 1]
        ps[k, PS_VX] = vel[k, 0]
        ps[k, PS_VY] = vel[k, 1]
        ps[k, PS_W] = omega[k]
        ps[k, PS_R] = radii[k]
        ps[k, PS_IM] = inv_m[k]
        ps[k, PS_II] = inv_i[k]


@njit(cache=True, inline="always")
def _unpack_state(ps, pos, vel, omega):
    """Copy centres, velocities and spins back from the packed array ``ps``."""
    for k in range(pos.shape[0]):
        pos[k, 0] = ps[k, PS_X]
        pos[k, 1] = ps[k, PS_Y]
        vel[k, 0] = ps[k, PS_VX]
        vel[k, 1] = ps[k, PS_VY]
        omega[k] = ps[k, PS_W]


@njit(cache=True, inline="always")
def _pair_partials(part8, sig, kaff):
    """Sum the pair kernels' chunk partials in chunk order into ``sig``, ``kaff`` (times
    area); returns ``(max overlap ratio, contacts)``."""
    ovmax = 0.0
    ncont = 0.0
    for c in range(NCHUNK):
        sig[0] += part8[c, C_SXX]
        sig[1] += part8[c, C_SYY]
        sig[2] += part8[c, C_SXY]
        kaff[0] += part8[c, C_KXX]
        kaff[1] += part8[c, C_KYY]
        kaff[2] += part8[c, C_KXY]
        if part8[c, C_OVMAX] > ovmax:
            ovmax = part8[c, C_OVMAX]
        ncont += part8[c, C_NCONTACT]
    return ovmax, ncont


@njit(cache=True, inline="always")
def _add_wall_partials(partw, sig, ovmax):
    """Add the wall kernel's chunk partials in chunk order to ``sig``; returns the max
    overlap ratio of pairs and walls."""
    for c in range(NCHUNK):
        sig[0] += partw[c, CW_SXX]
        sig[1] += partw[c, CW_SYY]
        sig[2] += partw[c, CW_SXY]
        if partw[c, CW_OVMAX] > ovmax:
            ovmax = partw[c, CW_OVMAX]
    return ovmax


@njit(cache=True, inline="always")
def _fire_update(fire, vel, omega, force, torque, part5, ps):
    """FIRE's adaptation from the power of the net forces (``force``, ``torque``):
    time step and mixing grow while the power is positive; otherwise they reset and the
    velocities are zeroed (in the arrays and in the packed state ``ps``). Returns the
    mixing ``(a, |v|/|F|, |w|/|T|)`` of this step."""
    mix_a = 0.0
    cv = 0.0
    cw = 0.0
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
            ps[k, PS_VX] = 0.0
            ps[k, PS_VY] = 0.0
            ps[k, PS_W] = 0.0
    return mix_a, cv, cw


@njit(cache=True, inline="always")
def _advance_cell(h, L, dt, h0inv, M):
    """Cell update ``h <- (I + L dt) h``, and the affine map ``M = h h0^-1`` since the
    last pair-list build."""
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


@njit(cache=True, inline="always")
def _move_maxima(part2):
    """Max over chunks of the squared displacement since the build and of the speed."""
    dmax = 0.0
    vmax = 0.0
    for c in range(NCHUNK):
        if part2[c, 0] > dmax:
            dmax = part2[c, 0]
        if part2[c, 1] > vmax:
            vmax = part2[c, 1]
    return dmax, vmax


@njit(cache=True, inline="always")
def _needs_rebuild(M, dmax, rmax, skin):
    """Verlet criterion: twice the largest displacement since the build plus the affine
    deformation of the largest pair distance reach the skin."""
    e = math.sqrt((M[0, 0] - 1.0) ** 2 + M[0, 1] ** 2 + (M[1, 1] - 1.0) ** 2)
    return 2.0 * math.sqrt(dmax) + e * (2.0 * rmax + skin) >= skin


@njit(cache=True)
def _run_loop(nsteps, particles, cell, pairs, walls, control, stats, scratch, serial, arrays):
    # the steps of run_steps; ``arrays``: keep pos, vel, omega up to date at every step
    # (else only the packed state ``ps``)
    pos, vel, omega, radii, inv_m, inv_i, mass = particles
    h, L, h0inv = cell
    rptr, pk, pb, cb, spring, pos0 = pairs
    per, sw, wfn, wft, wf = walls
    prm, mode, _, _, fire = control
    force, torque, part8, part5, part2, partw, ps, buf = scratch
    skin = prm[P_SKIN]
    has_walls = per[0] == 0 or per[1] == 0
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
        pairs_now = PairStep(ps, mass, h, L, pk, pb, spring, prm, cb, part8, buf, dt, ksum)
        if serial:
            _pair_step_serial(pairs_now)
        else:
            pair_step(pairs_now)
        for a in range(3):
            sig[a] = 0.0
            kaff[a] = 0.0
        ovmax, ncont = _pair_partials(part8, sig, kaff)
        if has_walls:
            wall_forces(
                WallContacts(
                    pos, vel, omega, radii, h, L, per, sw, sw, prm, wfn, wft, wf, partw, dt
                )
            )
            ovmax = _add_wall_partials(partw, sig, ovmax)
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
            gather_rows(rptr, cb, wf, force, torque)
            mix_a, cv, cw = _fire_update(fire, vel, omega, force, torque, part5, ps)
            dt = fire[F_DT]
        servo(L, sig, kaff, control, dt)
        _advance_cell(h, L, dt, h0inv, M)
        leap = Leapfrog(
            ps, pos, vel, omega, force, torque, rptr, cb, wf, pos0, M, L, part2,
            dt, prm[P_ALPHA], mix_a, cv, cw, not fire_on, has_walls, arrays,
        )  # fmt: skip
        if serial:
            _step_integrate_serial(leap)
        else:
            step_integrate(leap)
        dmax, vmax = _move_maxima(part2)
        stats[S_TIME] += dt
        stats[S_STEPS] += 1.0
        stats[S_MAXMOVE] = vmax * dt
        done += 1
        if not math.isfinite(vmax):
            return done, BLOW_NAN
        if vmax * dt > vlim:
            return done, BLOW_VELOCITY
        if _needs_rebuild(M, dmax, rmax, skin):
            return done, REBUILD
        if hertz and ovmax > 0.8 * prm[P_OVDT]:
            return done, RETIME
    return done, OK


@njit(cache=True)
def run_steps(nsteps, particles, cell, pairs, walls, control, stats, scratch, serial=False):
    """Advance up to ``nsteps`` leapfrog steps (``serial``: one thread, no OpenMP regions).

    Parameters
    ----------
    nsteps : int
        Largest number of steps.
    particles : Particles
    cell : Cell
    pairs : PairList
    walls : Walls
    control : Control
    stats : (N_STATS,) ndarray of float64
        Run statistics at the ``S_*`` indices (updated): time (s), steps, last
        sigma_xx, sigma_yy, sigma_xy (N/m), max overlap ratio, contacts, max
        |v| dt / rmin.
    scratch : Scratch
    serial : bool
        Run the serial forms of the pair and integration kernels.

    Returns
    -------
    steps_done : int
    status : int
        OK; REBUILD (the pair list must be rebuilt before continuing); RETIME (a
        Hertz-Mindlin overlap approaches the one the time step was set for); or a BLOW_*
        code (the state is left as it was at the start of the offending step's
        integration, i.e. forces are valid but no step beyond the last good one was
        taken).
    """
    pos, vel, omega, radii, inv_m, inv_i, mass = particles
    per, fire, ps = walls.per, control.fire, scratch.ps
    # without walls and FIRE the step reads only the packed state: the arrays are
    # written once, at the end (bitwise the same values)
    arrays = per[0] == 0 or per[1] == 0 or fire[F_ON] > 0.0
    _pack_state(pos, vel, omega, radii, inv_m, inv_i, ps)
    done, status = _run_loop(
        nsteps, particles, cell, pairs, walls, control, stats, scratch, serial, arrays
    )
    if not arrays:
        _unpack_state(ps, pos, vel, omega)
    return done, status

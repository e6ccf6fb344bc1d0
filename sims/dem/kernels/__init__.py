"""Numba kernels of the periodic DEM engine (plain arrays in, plain arrays out).

Conventions (shared with :mod:`forcenet.core.box` and :mod:`forcenet.core.contacts`):

- ``h`` is the (2, 2) upper-triangular cell matrix whose columns are the cell
  vectors; fractional coordinates ``s = h^-1 x`` lie in ``[-1/2, 1/2)``.
- A pair ``p`` joins ``i < j`` through the integer image ``img[p]``: the branch
  vector is ``x_j + h @ img - x_i`` (the Box minimum-image rule ``floor(s + 1/2)``).
- The force of pair ``p`` is the force exerted *by* i *on* j,
  ``f = fn n + ft t`` with ``t = (-n_y, n_x)``; i receives ``-f``.
- Velocities are fluctuations about the affine field ``v_aff = L x`` of the cell
  velocity gradient ``L = hdot h^-1`` (upper triangular).
- Stress is Love-Weber, ``sigma_ab = (1/A) sum f_a l_b``, compression positive, N/m.

Determinism: every reduction is done over a fixed number of chunks (``NCHUNK``),
each summed serially, then the chunk partials are summed serially in order. Results
are therefore bitwise identical for any number of threads. ``fastmath`` is off.

Modules, in import order (each imports only the ones above it):

- ``_layout``: indices into ``prm``, ``fire`` and ``stats``, status codes, chunking;
- ``_pair_list``: Verlet pair list (cell list), spatial sort, incidence and pair tables;
- ``_linear_law``, ``_hertz_mindlin_law``: the two contact laws, one pair each;
- ``_pair_loop``: the pair kernels (diagnostics and time step), written once and
  compiled for each law;
- ``_walls``: contacts with the flat walls of non-periodic axes;
- ``_integration``: net forces, FIRE power, damped leapfrog update, cell servo;
- ``_run_steps``: the step driver :func:`run_steps` and the groups of arrays it takes.
"""

from sims.dem.kernels._integration import (
    Leapfrog,
    gather,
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
    LAW_LINEAR,
    N_FIRE,
    N_PRM,
    N_PS,
    N_STATS,
    NCHUNK,
    OK,
    P_ALPHA,
    P_BETA,
    P_E,
    P_ESTAR,
    P_GSTAR,
    P_KTR,
    P_LAW,
    P_MAXSTRAIN,
    P_MU,
    P_OVDT,
    P_OVMAX,
    P_RMAX,
    P_SKIN,
    P_VMAX,
    P_WMU,
    P_ZETA,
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
from sims.dem.kernels._pair_list import (
    build_incidence,
    build_pair_tables,
    build_pairs,
    spatial_order,
    transfer_springs,
    wrap_positions,
)
from sims.dem.kernels._pair_loop import NW, B, PairForces, PairStep, pair_forces, pair_step
from sims.dem.kernels._run_steps import (
    Cell,
    Control,
    PairList,
    Particles,
    Scratch,
    Walls,
    run_steps,
)
from sims.dem.kernels._walls import WallContacts, wall_forces

__all__ = [
    "Cell",
    "Control",
    "Leapfrog",
    "PairForces",
    "PairList",
    "PairStep",
    "Particles",
    "Scratch",
    "WallContacts",
    "Walls",
    "BLOW_NAN",
    "BLOW_OVERLAP",
    "BLOW_VELOCITY",
    "C_KXX",
    "C_KXY",
    "C_KYY",
    "C_NCONTACT",
    "C_OVMAX",
    "C_SXX",
    "C_SXY",
    "C_SYY",
    "CW_OVMAX",
    "CW_SXX",
    "CW_SXY",
    "CW_SYY",
    "F_A",
    "F_A0",
    "N_PS",
    "NW",
    "B",
    "F_DT",
    "F_DTMAX",
    "F_FA",
    "F_FDEC",
    "F_FINC",
    "F_NDELAY",
    "F_NPOS",
    "F_ON",
    "LAW_HERTZ_MINDLIN",
    "LAW_LINEAR",
    "NCHUNK",
    "N_FIRE",
    "N_PRM",
    "N_STATS",
    "OK",
    "P_ALPHA",
    "P_BETA",
    "P_E",
    "P_ESTAR",
    "P_GSTAR",
    "P_KTR",
    "P_LAW",
    "P_MAXSTRAIN",
    "P_MU",
    "P_OVDT",
    "P_OVMAX",
    "P_RMAX",
    "P_SKIN",
    "P_VMAX",
    "P_WMU",
    "P_ZETA",
    "REBUILD",
    "RETIME",
    "S_MAXMOVE",
    "S_NCONTACT",
    "S_OVMAX",
    "S_STEPS",
    "S_SXX",
    "S_SXY",
    "S_SYY",
    "S_TIME",
    "build_incidence",
    "build_pair_tables",
    "build_pairs",
    "gather",
    "gather_rows",
    "pair_forces",
    "pair_step",
    "run_steps",
    "servo",
    "spatial_order",
    "step_integrate",
    "transfer_springs",
    "wall_forces",
    "wrap_positions",
]

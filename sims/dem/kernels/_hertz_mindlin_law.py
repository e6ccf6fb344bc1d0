"""The Hertz-Mindlin contact law (``prm[P_LAW] == LAW_HERTZ_MINDLIN``).

The same two functions as :mod:`sims.dem.kernels._linear_law` (the pair loop of
:mod:`sims.dem.kernels._pair_loop` is compiled once for each law). Hertz for spheres
(the 2D convention of YADE and LAMMPS 2D runs, see docs/contact-laws.md), with
``a = sqrt(R* ov)``:

- ``fn = 4/3 E* a ov``, tangent normal stiffness ``dfn/dov = 2 E* a``;
- Mindlin no-slip tangential stiffness ``kt = 8 G* a``, and the tangential force
  updated incrementally, ``ft <- ft - kt vt dt`` (LAMMPS ``tangential mindlin/force``;
  YADE ``Law2_ScGeom_MindlinPhys_Mindlin``), capped at ``mu fn``.

The history ``s`` is the tangential force ft itself (N), not an elongation: with a
stiffness that changes with the overlap only the force is a state.
"""

from __future__ import annotations

import math

from numba import njit

from sims.dem.kernels._layout import P_ESTAR, P_GSTAR, P_MU


@njit(cache=True, inline="always")
def hertz_mindlin_params(prm):
    """``(E*, G*, mu)`` of the Hertz-Mindlin law (effective moduli, Pa)."""
    return prm[P_ESTAR], prm[P_GSTAR], prm[P_MU]


@njit(cache=True, inline="always", error_model="numpy")
def hertz_mindlin(lp, ri, rj, rs, ov, vt, s0, dt):
    """Hertz normal force with the tangent stiffnesses ``kn = 2 E* a``,
    ``kt = 8 G* a`` (N/m); the tangential force ``s0`` (N, the history) moves by
    ``-kt vt dt`` and is capped at ``mu fn``."""
    estar, gstar, mu = lp
    a = math.sqrt(ri * rj / rs * ov)
    kn = 2.0 * estar * a
    kt = 8.0 * gstar * a
    fel = (2.0 / 3.0) * kn * ov  # 4/3 E* a ov
    ft = s0 - kt * vt * dt
    fmax = mu * fel
    if ft > fmax:
        ft = fmax
    elif ft < -fmax:
        ft = -fmax
    return kn, kt, fel, ft, ft

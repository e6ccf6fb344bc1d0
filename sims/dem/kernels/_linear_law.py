"""The linear contact law (normal spring + Cundall-Strack tangential spring).

A contact law is a pair of numba functions that the pair loop of
:mod:`sims.dem.kernels._pair_loop` takes as compile-time arguments:
``params(prm)`` reads the law's constants ``(k1, k2, mu)`` from the parameter vector
once per kernel call, and ``law(lp, ri, rj, rs, ov, vt, s0, dt)`` gives the stiffnesses
and forces of one pair (``lp`` the constants, ``ov`` the overlap, ``vt`` the relative
tangential velocity, ``s0`` the tangential history of the pair) as
``(kn, kt, fel, ft, s)``: normal and tangential stiffness (N/m), elastic normal force
and tangential force (N), and the new history ``s``.
"""

from __future__ import annotations

from numba import njit

from sims.dem.kernels._layout import P_E, P_KTR, P_MU


@njit(cache=True, inline="always")
def linear_params(prm):
    """``(E, kt_ratio, mu)`` of the linear law."""
    return prm[P_E], prm[P_KTR], prm[P_MU]


@njit(cache=True, inline="always", error_model="numpy")
def linear(lp, ri, rj, rs, ov, vt, s0, dt):
    """Linear normal spring ``kn = 2 E ri rj / rs`` times the overlap, Cundall-Strack
    tangential spring ``kt = kt_ratio kn`` whose elongation ``s`` (m, the history)
    advances by ``vt dt`` and is cut back to the Coulomb limit ``mu kn ov``."""
    E, ktr, mu = lp
    kn = E * 2.0 * ri * rj / rs
    kt = ktr * kn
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
    return kn, kt, fel, ft, s

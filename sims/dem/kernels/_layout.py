"""Array layouts shared by the DEM kernels: index constants, status codes, chunking.

The kernels take plain arrays; the parameter vector ``prm``, the FIRE state ``fire``
and the run statistics ``stats`` are float64 vectors read at the indices named here.
Every reduction runs over ``NCHUNK`` fixed chunks (:func:`_chunk`), which makes the
results bitwise identical for any number of threads; :func:`serial_and_parallel` compiles
a kernel's loop over the chunks both threaded and serial.
"""

from __future__ import annotations

from types import FunctionType

from numba import njit

NCHUNK = 64

# indices into the float parameter vector ``prm``
P_E, P_KTR, P_MU, P_ALPHA, P_ZETA, P_SKIN, P_RMAX, P_BETA, P_MAXSTRAIN, P_OVMAX, P_VMAX = range(11)
P_WMU = 11
# contact law (see _hertz_mindlin_law): law code, the effective
# moduli E* and G* (Pa) and the overlap ratio the time step was chosen for
P_LAW, P_ESTAR, P_GSTAR, P_OVDT = 12, 13, 14, 15
N_PRM = 16
LAW_LINEAR, LAW_HERTZ_MINDLIN = 0, 1
# indices into the FIRE state vector ``fire`` (float64)
F_DT, F_A, F_NPOS, F_DTMAX, F_A0, F_FINC, F_FDEC, F_FA, F_NDELAY, F_ON = range(10)
N_FIRE = 10
# indices into the run statistics vector ``stats`` (float64, N_STATS) of run_steps:
# time (s), steps, last sigma_xx, sigma_yy, sigma_xy (N/m), max overlap ratio, contacts,
# max |v| dt / rmin
S_TIME, S_STEPS, S_SXX, S_SYY, S_SXY, S_OVMAX, S_NCONTACT, S_MAXMOVE = range(8)
N_STATS = 8

# columns of the pair kernels' chunk partial sums ``part`` (NCHUNK, 8): the stress sums
# sigma_xx, sigma_yy, sigma_xy and the affine-stiffness sums K_xx, K_yy, K_xy (all times
# the cell area, N m), the max overlap ratio, the number of contacts
C_SXX, C_SYY, C_SXY, C_KXX, C_KYY, C_KXY, C_OVMAX, C_NCONTACT = range(8)
# columns of the wall kernel's chunk partial sums ``part`` (NCHUNK, 4): the wall terms
# of the stress (times area, N m), the max overlap ratio
CW_SXX, CW_SYY, CW_SXY, CW_OVMAX = range(4)

# columns of the packed particle state ``ps`` (N, 8) that the linear law's time-step
# kernels read (one cache line per particle): centre, velocity, spin, radius, inverse
# mass and moment of inertia; run_steps fills it, the integration keeps it up to date
PS_X, PS_Y, PS_VX, PS_VY, PS_W, PS_R, PS_IM, PS_II = range(8)
N_PS = 8

# status codes returned by run_steps
OK, REBUILD, BLOW_NAN, BLOW_OVERLAP, BLOW_VELOCITY = 0, 1, 2, 3, 4
# run_steps status: a Hertz-Mindlin overlap approaches the one the time step was set for
RETIME = 5


@njit(cache=True)
def _chunk(n, c):
    lo = (n * c) // NCHUNK
    hi = (n * (c + 1)) // NCHUNK
    return lo, hi


def serial_and_parallel(f, **flags):
    """Compile ``f``, whose loop over the chunks is a ``prange``, twice: threaded
    (``parallel=True``) and serial (one thread without an OpenMP region, which is faster
    on one thread). The same code, the same chunks in the same order: bitwise the same
    results. The serial form is a copy of ``f`` named ``<name>_serial``, so that numba's
    on-disk cache keeps the two apart (it keys a cached function by its name and source,
    not by its compile options).

    Parameters
    ----------
    f : function
        Plain Python function (not yet compiled).
    **flags
        Further options of ``numba.njit`` (e.g. ``error_model``).

    Returns
    -------
    (parallel, serial) : tuple of numba dispatchers
    """
    serial = FunctionType(f.__code__, f.__globals__, f.__name__ + "_serial", f.__defaults__)
    serial.__qualname__ = f.__qualname__ + "_serial"
    serial.__doc__ = f.__doc__
    serial.__module__ = f.__module__
    return njit(cache=True, parallel=True, **flags)(f), njit(cache=True, **flags)(serial)

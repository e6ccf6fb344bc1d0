"""DEMEngine: periodic, stress-controlled, elastic-frictional discs (thin Python).

The physics (see README "DEM engine"): linear normal springs
``fn = kn overlap`` with ``kn = E 2 r1 r2 / (r1 + r2)``; Cundall-Strack tangential
springs with history, ``kt = kt_ratio kn``, Coulomb limit ``|ft| <= mu fn``;
rotations; Cundall local non-viscous damping and optional viscous normal damping;
leapfrog integration; a general 2D periodic cell whose velocity gradient is servoed
on each of ``sigma_xx, sigma_yy, sigma_xy`` (stress- or strain-controlled); affine
remapping, velocities relative to the affine field; Love-Weber stress. Relaxation to
static equilibrium uses either plain local damping (``relax_method="cundall"``) or
FIRE adapted to frictional contacts (``"fire"``).

All heavy work happens in :mod:`sims.dem.kernels`.
"""

from __future__ import annotations

import json
import math
import time as _time
from dataclasses import asdict, dataclass, fields

import numpy as np

from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot
from forcenet.errors import BlowUpError, InputError, SimulationError
from sims.base import Engine, Equilibrium, StressTarget
from sims.dem.restart import contact_keys, params_for, refine_positions, spring_elongations
from sims.dem.threads import ThreadPolicy

__all__ = ["DEMEngine", "DEMParams", "make_gas"]

ENGINE_NAME = "forcenet-dem"
CONTACT_LAWS = ("linear", "hertz_mindlin")
# Hertz-Mindlin: smallest overlap ratio (overlap / smaller radius) the time step is
# chosen for; contacts closing from zero overlap would otherwise allow any step
_OV_DT_FLOOR = 1e-3
_THREADING_SET = False


def _machine_busy() -> bool:
    """True when the 1-minute load average leaves no core free for a second thread."""
    import os

    try:
        ncpu = len(os.sched_getaffinity(0))
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        return True
    return load > ncpu - 0.5


def _kernels():
    """Import the numba kernels (and pick the OpenMP threading layer) on first use."""
    global _THREADING_SET
    if not _THREADING_SET:
        import os

        # OpenMP wait policy (speed only, never results). With a free core, GNU OpenMP's
        # default short spin between parallel regions is fastest (measured, N = 5000,
        # 2 threads, quiet machine: 2.6e7 particle-steps/s against 1.4e7 with passive
        # waiting); on an oversubscribed machine spinning threads steal the cores the
        # others need (2 threads ran 2x slower than passive under a load of 4, 50x
        # with OMP_WAIT_POLICY=ACTIVE at a load of 11). So: passive only when the
        # machine is busy when the kernels are first used. A user setting wins.
        if "OMP_WAIT_POLICY" not in os.environ and _machine_busy():
            os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
        import numba

        try:  # numba's default workqueue pool is slower on 2 threads than on 1
            from numba.np.ufunc import omppool  # noqa: F401

            numba.config.THREADING_LAYER = "omp"
        except ImportError:
            pass
        _THREADING_SET = True
    from sims.dem import kernels

    return kernels


@dataclass(frozen=True)
class DEMParams:
    """Parameters of the DEM model and integrator (SI units).

    Parameters
    ----------
    E : float, Pa (N/m^2)
        Contact modulus, ``kn = E 2 r1 r2 / (r1 + r2)`` (N/m). Paper: 1e9.
    kt_ratio : float
        ``kt / kn``. Paper: 1.
    mu : float
        Coulomb friction coefficient. Paper: 0.5.
    density : float, kg/m^3
        Particle density (quasi-static results do not depend on it).
    inertia : {"sphere", "disc"}
        Mass and moment of inertia of a sphere (``4/3 pi r^3 rho``, ``2/5 m r^2``,
        YADE's convention for 2D runs) or of a unit-thickness disc (``pi r^2 rho``,
        ``1/2 m r^2``).
    damping : float
        Cundall local non-viscous damping coefficient, ``0 <= damping < 1``.
    viscous : float
        Viscous normal damping ratio (fraction of critical), ``>= 0``.
    dt_safety : float
        Time step ``dt = dt_safety * sqrt(min m / max kn)``.
    skin : float
        Verlet-list skin as a fraction of the smallest radius.
    servo_gain : float
        Stress servo: strain increment per step ``servo_gain * error / K_affine``.
    max_strain_step : float
        Largest cell strain increment per step (sets the compaction rate of a gas).
    relax_method : {"fire", "cundall"}
        Relaxation to equilibrium: FIRE (inertial, with ``fire_damping`` local
        damping) or plain Cundall local damping.
    fire_dtmax : float
        Largest FIRE time step as a multiple of ``dt``.
    fire_damping : float
        Local damping used together with FIRE.
    wall_mu : float
        Coulomb coefficient of the flat walls of non-periodic axes (0: frictionless).
    overlap_limit : float
        Blow-up if an overlap exceeds this fraction of the smaller radius.
    velocity_limit : float
        Blow-up if a particle moves more than this fraction of the smallest radius
        in one step.
    check_interval : int
        Steps between equilibrium checks.
    contact_law : {"linear", "hertz_mindlin"}
        ``"linear"`` (default): the springs above. ``"hertz_mindlin"``: Hertz normal
        force of spheres ``fn = 4/3 E* sqrt(R*) overlap^(3/2)`` and Mindlin's no-slip
        tangential stiffness ``kt = 8 G* sqrt(R* overlap)``, the tangential force
        updated incrementally with the current ``kt`` (LAMMPS ``hertz/material`` +
        ``tangential mindlin/force``, YADE ``Law2_ScGeom_MindlinPhys_Mindlin``); ``E``
        is then Young's modulus, ``E* = E / (2 (1 - poisson^2))``,
        ``G* = E / (4 (2 - poisson) (1 + poisson))``, ``R* = r1 r2 / (r1 + r2)``, and
        ``kt_ratio`` is not used. See docs/contact-laws.md.
    poisson : float
        Poisson's ratio of the Hertz-Mindlin law, ``-1 < poisson < 0.5`` (unused by
        the linear law; then not written into ``to_dict()``, so linear trajectories
        are byte-identical to those written before the option existed).
    """

    E: float = 1e9
    kt_ratio: float = 1.0
    mu: float = 0.5
    density: float = 2650.0
    inertia: str = "sphere"
    damping: float = 0.7
    viscous: float = 0.0
    dt_safety: float = 0.3
    skin: float = 0.15
    servo_gain: float = 0.01
    max_strain_step: float = 2e-5
    relax_method: str = "cundall"
    fire_dtmax: float = 2.0
    fire_damping: float = 0.1
    wall_mu: float = 0.0
    overlap_limit: float = 0.1
    velocity_limit: float = 0.05
    check_interval: int = 200
    contact_law: str = "linear"
    poisson: float = 0.3

    def __post_init__(self):
        def pos(name):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a finite number > 0, got {v!r}")

        for name in (
            "E",
            "kt_ratio",
            "density",
            "dt_safety",
            "skin",
            "servo_gain",
            "max_strain_step",
            "fire_dtmax",
            "overlap_limit",
            "velocity_limit",
        ):
            pos(name)
        if not (math.isfinite(self.mu) and self.mu >= 0):
            raise InputError(f"mu must be >= 0, got {self.mu!r}")
        if not (math.isfinite(self.wall_mu) and self.wall_mu >= 0):
            raise InputError(f"wall_mu must be >= 0, got {self.wall_mu!r}")
        for name in ("damping", "fire_damping"):
            v = getattr(self, name)
            if not (0 <= v < 1):
                raise InputError(f"{name} must lie in [0, 1), got {v!r}")
        if not (math.isfinite(self.viscous) and self.viscous >= 0):
            raise InputError(f"viscous must be >= 0, got {self.viscous!r}")
        if self.inertia not in ("sphere", "disc"):
            raise InputError(f"inertia must be 'sphere' or 'disc', got {self.inertia!r}")
        if self.relax_method not in ("fire", "cundall"):
            raise InputError(f"relax_method must be 'fire' or 'cundall', got {self.relax_method!r}")
        if self.dt_safety > 1.0:
            raise InputError(f"dt_safety must be <= 1, got {self.dt_safety!r}")
        if int(self.check_interval) != self.check_interval or self.check_interval < 1:
            raise InputError(f"check_interval must be an integer >= 1, got {self.check_interval!r}")
        if self.contact_law not in CONTACT_LAWS:
            raise InputError(
                f"contact_law must be one of {list(CONTACT_LAWS)}, got {self.contact_law!r}"
            )
        nu = self.poisson
        if not (isinstance(nu, (int, float)) and math.isfinite(nu) and -1.0 < nu < 0.5):
            raise InputError(f"poisson must lie in (-1, 0.5), got {nu!r}")

    @property
    def hertz_moduli(self) -> tuple[float, float]:
        """Effective moduli ``(E*, G*)`` (Pa) of two identical Hertz-Mindlin spheres."""
        nu = float(self.poisson)
        return self.E / (2.0 * (1.0 - nu * nu)), self.E / (4.0 * (2.0 - nu) * (1.0 + nu))

    def to_dict(self) -> dict:
        d = asdict(self)
        if self.contact_law == "linear":
            # keys of the other law only when it is used: linear metadata unchanged
            del d["contact_law"], d["poisson"]
        return d

    def replace(self, **kw) -> DEMParams:
        unknown = set(kw) - {f.name for f in fields(self)}
        if unknown:
            raise InputError(
                f"unknown DEM parameter(s) {sorted(unknown)}; expected one of "
                f"{[f.name for f in fields(self)]}"
            )
        d = self.to_dict()
        d.update(kw)
        return DEMParams(**d)


def make_gas(
    radii, packing_fraction: float = 0.35, *, aspect: float = 1.0, rng=None, periodic=(True, True)
):
    """A random non-overlapping gas of discs in a periodic square-ish cell.

    Discs sit on a jittered square lattice of pitch ``>= 2 max(r)`` (in random
    order), each displaced uniformly within the room its site leaves, so no two
    overlap. Returns ``(positions, box)``.

    Parameters
    ----------
    radii : (N,) array_like, m
    packing_fraction : float
        Requested area fraction; capped at what the lattice allows.
    aspect : float
        Lx / Ly.
    rng : int, Generator or None
    periodic : (bool, bool)
        Periodicity of the cell's axes (a non-periodic axis is bounded by walls;
        every disc then lies fully inside them).
    """
    rng = np.random.default_rng(rng)
    r = np.asarray(radii, dtype=np.float64)
    n = r.size
    if not (0 < packing_fraction < 1):
        raise InputError(f"packing_fraction must lie in (0, 1), got {packing_fraction!r}")
    nx = max(1, int(round(math.sqrt(n * aspect))))
    ny = int(math.ceil(n / nx))
    area = np.pi * np.sum(r * r) / packing_fraction
    a = max(2.0 * r.max() * 1.0001, math.sqrt(area / (nx * ny)))
    box = Box(nx * a, ny * a, 0.0, tuple(periodic))
    site = rng.permutation(nx * ny)[:n]
    gx = (site % nx + 0.5) * a - box.Lx / 2
    gy = (site // nx + 0.5) * a - box.Ly / 2
    room = (a / 2 - r)[:, None]
    pos = np.stack([gx, gy], axis=1) + room * rng.uniform(-1.0, 1.0, (n, 2))
    return box.wrap(pos), box


class DEMEngine(Engine):
    """Periodic stress-controlled DEM of frictional discs.

    Parameters
    ----------
    positions : (N, 2) array_like, m
    radii : (N,) array_like, m
    box : Box
        Periodic cell (tilted allowed), or a rectangular cell with walls on its
        non-periodic axes (``Box(..., periodic=(True, False))``: flat walls at
        ``y = +-Ly/2``, pressure- or strain-controlled, frictional with ``wall_mu``).
    params : DEMParams, optional
    threads : int
        Number of numba threads (results are bitwise identical for any count).
    metadata : dict, optional
        Merged into every snapshot's metadata (seed, preset, ...).

    Examples
    --------
    >>> import numpy as np
    >>> from forcenet.core.box import Box
    >>> eng = DEMEngine([[0.0, 0.0], [1.99e-3, 0.0]], [1e-3, 1e-3], Box(0.02, 0.02))
    >>> s = eng.snapshot()
    >>> len(s.contacts), round(float(s.contacts.fn[0]), 6)
    (1, 10.0)
    """

    name = ENGINE_NAME

    def __init__(
        self,
        positions,
        radii,
        box: Box,
        params: DEMParams | None = None,
        *,
        threads: int = 1,
        metadata: dict | None = None,
    ):
        self.params = params if params is not None else DEMParams()
        if not isinstance(self.params, DEMParams):
            raise InputError(f"params must be a DEMParams, got {type(self.params).__name__}")
        if not isinstance(box, Box):
            raise InputError(f"box must be a forcenet Box, got {type(box).__name__}")
        self.per = np.array([1 if p else 0 for p in box.periodic], np.int64)
        pos = np.array(positions, dtype=np.float64)
        rad = np.array(radii, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise InputError(f"positions must have shape (N, 2), got {pos.shape}")
        n = pos.shape[0]
        if n < 2:
            raise InputError(f"need N >= 2 particles, got {n}")
        if rad.shape != (n,):
            raise InputError(f"radii must have shape ({n},), got {rad.shape}")
        if not np.all(np.isfinite(rad)) or np.any(rad <= 0):
            raise InputError(f"radii must be finite and > 0 m, got min {rad.min()!r}")
        if not np.all(np.isfinite(pos)):
            raise InputError("positions must be finite")
        if int(threads) != threads or threads < 1:
            raise InputError(f"threads must be an integer >= 1, got {threads!r}")
        self.threads = int(threads)
        if self.params.contact_law != "linear" and not self.per.all():
            raise InputError(
                f"contact_law {self.params.contact_law!r} is implemented for fully "
                f"periodic cells only, got periodic={box.periodic}"
            )
        self.metadata = dict(metadata or {})
        self.radii = rad
        self.n = n
        self._init_mass()
        self.pos = np.ascontiguousarray(pos)
        self.vel = np.zeros((n, 2))
        self.omega = np.zeros(n)
        self.h = np.ascontiguousarray(box.matrix.copy())
        self.L = np.zeros((2, 2))
        self.mode = np.zeros(3, np.int64)
        self.target = np.zeros(3)
        self.rate = np.zeros(3)
        self.fire = np.zeros(10)
        self.stats = np.zeros(_kernels().N_STATS)
        self._target = None
        self.last_diagnostics: dict = {}
        self.pi = np.zeros(0, np.int64)
        self.pj = np.zeros(0, np.int64)
        self.img = np.zeros((0, 2), np.int64)
        self.spring = np.zeros(0)
        self.sw = np.zeros((n, 4))
        # internal particle k is the caller's particle ``label[k]``: the engine keeps
        # its particles sorted by position (see ``_rebuild``); everything it returns
        # (snapshots, frames) is in the caller's order
        self.label = np.arange(n, dtype=np.int64)
        self._reset_fire()
        self._rebuild()

    # -- set-up ------------------------------------------------------------------------
    def _init_mass(self):
        p = self.params
        r = self.radii
        if p.inertia == "sphere":
            m = p.density * 4.0 / 3.0 * np.pi * r**3
            inertia = 0.4 * m * r**2
        else:
            m = p.density * np.pi * r**2
            inertia = 0.5 * m * r**2
        self.mass = m
        self.inv_m = 1.0 / m
        self.inv_i = 1.0 / inertia
        rmax = r.max()
        if p.contact_law == "hertz_mindlin":
            self.ov_dt = float(getattr(self, "ov_dt", _OV_DT_FLOOR))
            self.dt0 = self._hertz_dt(m, r, rmax, self.ov_dt)
        else:
            kn_rmax = p.E * 2.0 * r * rmax / (r + rmax)
            self.dt0 = float(p.dt_safety * np.sqrt(np.min(m / kn_rmax)))
        self.rmin = float(r.min())
        self.rmax = float(rmax)
        k = _kernels()
        prm = np.zeros(k.N_PRM)
        prm[k.P_E] = p.E
        prm[k.P_KTR] = p.kt_ratio
        prm[k.P_MU] = p.mu
        prm[k.P_ALPHA] = p.damping if p.relax_method == "cundall" else p.fire_damping
        prm[k.P_ZETA] = p.viscous
        prm[k.P_SKIN] = p.skin * self.rmin
        prm[k.P_RMAX] = self.rmax
        prm[k.P_BETA] = p.servo_gain
        prm[k.P_MAXSTRAIN] = p.max_strain_step
        prm[k.P_OVMAX] = p.overlap_limit
        prm[k.P_VMAX] = p.velocity_limit * self.rmin
        prm[k.P_WMU] = p.wall_mu
        if p.contact_law == "hertz_mindlin":
            prm[k.P_LAW] = k.LAW_HERTZ_MINDLIN
            prm[k.P_ESTAR], prm[k.P_GSTAR] = p.hertz_moduli
            prm[k.P_OVDT] = self.ov_dt
        self.prm = prm

    def _hertz_dt(self, m, r, rmax, ov_ratio) -> float:
        """Time step of the Hertz-Mindlin law: ``dt_safety sqrt(m / kn)`` with the
        stiffest tangent ``kn = 2 E* sqrt(R* overlap)`` a particle can meet while no
        overlap exceeds ``ov_ratio`` times the smaller radius (partner of radius rmax)."""
        estar, _ = self.params.hertz_moduli
        kn = 2.0 * estar * np.sqrt(r * rmax / (r + rmax) * ov_ratio * r)
        return float(self.params.dt_safety * np.sqrt(np.min(m / kn)))

    def _retime(self) -> None:
        """Hertz-Mindlin: overlaps grew towards the ones the time step was chosen for;
        choose it again for twice the current largest overlap (FIRE's step scales too)."""
        k = _kernels()
        old = self.dt0
        self.ov_dt = max(2.0 * float(self.stats[_kernels().S_OVMAX]), self.ov_dt)
        self.prm[k.P_OVDT] = self.ov_dt
        self.dt0 = self._hertz_dt(self.mass, self.radii, self.rmax, self.ov_dt)
        if self.fire[k.F_ON] > 0.0:
            self.fire[k.F_DT] *= self.dt0 / old
            self.fire[k.F_DTMAX] *= self.dt0 / old
        else:
            # variable-step leapfrog: the next kick spans (old + new) / 2, not new;
            # without this half kick every change of step costs energy of order dt
            _, force, torque = self._evaluate()
            half = 0.5 * (old - self.dt0)
            self.vel += half * force * self.inv_m[:, None]
            self.omega += half * torque * self.inv_i
            self.fire[k.F_DT] = self.dt0
            self.fire[k.F_DTMAX] = self.params.fire_dtmax * self.dt0

    def set_params(self, **kw) -> None:
        """Change model parameters in place (e.g. ``mu`` after a preparation).

        Contact history is kept; ``density`` / ``inertia`` / ``dt_safety`` changes
        recompute masses and the time step. The contact law cannot change (its
        tangential history means an elongation for one law, a force for the other).
        """
        if "contact_law" in kw and kw["contact_law"] != self.params.contact_law:
            raise InputError(
                f"contact_law cannot change on a running engine ({self.params.contact_law!r} "
                f"-> {kw['contact_law']!r}): build a new engine"
            )
        self.params = self.params.replace(**kw)
        self._init_mass()
        self._reset_fire()
        if hasattr(self, "iptr"):  # masses changed: the diagnostic kernel's meff too
            self._after_pairs_masses()

    def _reset_fire(self):
        k = _kernels()
        f = self.fire
        f[k.F_DT] = self.dt0
        f[k.F_A0] = 0.1
        f[k.F_A] = 0.1
        f[k.F_NPOS] = 0.0
        f[k.F_DTMAX] = self.params.fire_dtmax * self.dt0
        f[k.F_FINC] = 1.1
        f[k.F_FDEC] = 0.5
        f[k.F_FA] = 0.99
        f[k.F_NDELAY] = 5.0
        f[k.F_ON] = 1.0 if self.params.relax_method == "fire" else 0.0

    def _rebuild(self):
        k = _kernels()
        k.wrap_positions(self.pos, self.h, self.per)
        skin = self.prm[k.P_SKIN]
        self._sort_particles(k.spatial_order(self.pos, self.radii, self.h, skin))
        cap = max(64, int(1.5 * max(self.pi.shape[0], 4 * self.n)))
        while True:
            oi = np.empty(cap, np.int64)
            oj = np.empty(cap, np.int64)
            oimg = np.empty((cap, 2), np.int64)
            m = k.build_pairs(self.pos, self.radii, self.h, self.per, skin, oi, oj, oimg)
            if m <= cap:
                break
            cap = int(1.2 * m) + 16
        ni = oi[:m].copy()
        nj = oj[:m].copy()
        ns = np.zeros(m)
        k.transfer_springs(self.pi, self.pj, self.spring, ni, nj, ns)
        self.pi, self.pj, self.img, self.spring = ni, nj, np.ascontiguousarray(oimg[:m]), ns
        self._after_pairs()

    def _sort_particles(self, order):
        """Renumber the particles internally in ``order`` (new k = old ``order[k]``).

        Done at every pair-list build with the cell-list order, so that neighbours in
        space are neighbours in memory (cache locality: the throughput at N = 100 000
        then stays close to N = 1000). The existing pairs are renamed (i < j kept by
        swapping ends, which flips the image and leaves the tangential spring as it
        is: the spring is measured along t = perp(n), and both change sign) so that
        the springs carry over to the new pair list.
        """
        if np.array_equal(order, np.arange(self.n)):
            return
        for name in ("pos", "vel", "omega", "radii", "mass", "inv_m", "inv_i", "sw", "label"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[order]))
        new = np.empty(self.n, np.int64)
        new[order] = np.arange(self.n)
        a, b = new[self.pi], new[self.pj]
        swap = a > b
        i, j = np.where(swap, b, a), np.where(swap, a, b)
        img = np.where(swap[:, None], -self.img, self.img)
        o = np.lexsort((j, i))
        self.pi, self.pj = i[o], j[o]
        self.img, self.spring = np.ascontiguousarray(img[o]), self.spring[o]

    def _to_caller(self, a):
        """Per-particle array ``a`` (internal order) in the caller's particle order."""
        out = np.empty_like(a)
        out[self.label] = a
        return out

    def _after_pairs(self):
        k = _kernels()
        m = self.pi.shape[0]
        self.iptr, self.jptr, self.jpair = k.build_incidence(self.n, self.pi, self.pj)
        self._pair_tables()
        self._cbi = np.zeros((m, 3))
        self._cbj = np.zeros((m, 3))
        self._after_pairs_masses()
        self.pos0 = self.pos.copy()
        h = self.h
        self.h0inv = np.array(
            [[1.0 / h[0, 0], -h[0, 1] / (h[0, 0] * h[1, 1])], [0.0, 1.0 / h[1, 1]]]
        )
        self._scratch = [np.zeros(m) for _ in range(6)]
        self.force = np.zeros((self.n, 2))
        self.torque = np.zeros(self.n)
        self.wfn = np.zeros((self.n, 4))
        self.wft = np.zeros((self.n, 4))
        self.wf = np.zeros((self.n, 3))
        self._partw = np.zeros((k.NCHUNK, 4))
        self._part8 = np.zeros((k.NCHUNK, 8))
        self._part5 = np.zeros((k.NCHUNK, 5))
        self._part2 = np.zeros((k.NCHUNK, 2))

    def _after_pairs_masses(self):
        mi = self.mass[self.pi]
        mj = self.mass[self.pj]
        self.meff = mi * mj / (mi + mj)  # the diagnostic kernel's (the step computes it)

    def _pair_tables(self):
        """Per-pair tables of the time-step kernel (pair ends, row of j, image)."""
        k = _kernels()
        self._pk, self._pb, ok = k.build_pair_tables(
            self.pi, self.pj, self.img, self.jptr, self.jpair
        )
        if not ok:
            raise SimulationError(
                f"periodic image beyond +-127 cells (max |image| {np.abs(self.img).max()}): "
                "the cell is far too small or too sheared for its particles"
            )

    # -- Engine interface ------------------------------------------------------------------
    @property
    def box(self) -> Box:
        h = self.h
        return Box(h[0, 0], h[1, 1], h[0, 1] / h[1, 1], tuple(bool(p) for p in self.per))

    @property
    def step(self) -> int:
        return int(self.stats[_kernels().S_STEPS])

    @property
    def time(self) -> float:
        return float(self.stats[_kernels().S_TIME])

    def set_target(self, target: StressTarget, strain_rate=(0.0, 0.0, 0.0)) -> None:
        """Servo the cell towards ``target``; ``None`` components follow ``strain_rate``.

        Parameters
        ----------
        target : StressTarget
            N/m, compression positive.
        strain_rate : 3 floats, 1/s
            Velocity-gradient components (xx, yy, xy) of the strain-controlled ones.
        """
        if not isinstance(target, StressTarget):
            raise InputError(f"target must be a StressTarget, got {type(target).__name__}")
        vals = (target.sxx, target.syy, target.sxy)
        if self.has_walls:
            if target.sxy not in (None, 0.0) or strain_rate[2] != 0.0:
                raise InputError(
                    f"a walled cell cannot be sheared: sigma_xy target must be "
                    f"None or 0, got {target.sxy!r}"
                )
            vals = (target.sxx, target.syy, None)
        for a, v in enumerate(vals):
            self.mode[a] = 0 if v is None else 1
            self.target[a] = 0.0 if v is None else float(v)
            self.rate[a] = float(strain_rate[a])
        self._target = target

    @property
    def thread_policy(self) -> ThreadPolicy:
        """The :class:`~sims.dem.threads.ThreadPolicy` that picks each block's thread count
        (at most ``threads``; one thread when more are measured slower, e.g. when another
        process holds a core)."""
        pol = getattr(self, "_thread_policy", None)
        if pol is None or pol.threads != self.threads:
            pol = self._thread_policy = ThreadPolicy(self.threads)
        return pol

    def _step_arrays(self, k):
        """The arrays of :func:`sims.dem.kernels.run_steps`, grouped as it takes them
        (the rebuilds replace arrays: built again for every call)."""
        return (
            k.Particles(
                self.pos, self.vel, self.omega, self.radii, self.inv_m, self.inv_i, self.mass
            ),
            k.Cell(self.h, self.L, self.h0inv),
            k.PairList(
                self.iptr,
                self.jptr,
                self._pk,
                self._pb,
                self._cbi,
                self._cbj,
                self.spring,
                self.pos0,
            ),
            k.Walls(self.per, self.sw, self.wfn, self.wft, self.wf),
            k.Control(self.prm, self.mode, self.target, self.rate, self.fire),
            self.stats,
            k.Scratch(self.force, self.torque, self._part8, self._part5, self._part2, self._partw),
        )

    def _advance(self, nsteps: int) -> None:
        k = _kernels()
        import numba

        pol = self.thread_policy
        left = int(nsteps)
        while left > 0:
            # bitwise the same for any thread count: the policy may switch per block
            nth, block = pol.next_block(left)
            numba.set_num_threads(min(nth, numba.config.NUMBA_NUM_THREADS))
            t0 = _time.perf_counter()
            done, status = k.run_steps(block, *self._step_arrays(k), nth == 1)
            pol.record(nth, done, _time.perf_counter() - t0)
            left -= done
            if status == k.REBUILD:
                self._rebuild()
            elif status == k.RETIME:
                self._retime()
            elif status != k.OK:
                what = {
                    k.BLOW_NAN: "non-finite positions or stress",
                    k.BLOW_OVERLAP: f"overlap above {self.params.overlap_limit} of a "
                    f"radius (max {self.stats[_kernels().S_OVMAX]:.3g})",
                    k.BLOW_VELOCITY: f"runaway velocity (a particle moved "
                    f"{self.stats[_kernels().S_MAXMOVE] / self.rmin:.3g} radii in a step)",
                }[status]
                raise BlowUpError(f"DEM integration blew up at step {self.step}: {what}")

    def run(self, nsteps: int) -> None:
        """Integrate ``nsteps`` time steps with the current targets."""
        if int(nsteps) != nsteps or nsteps < 0:
            raise InputError(f"nsteps must be an integer >= 0, got {nsteps!r}")
        self._advance(int(nsteps))

    def _evaluate(self):
        """Forces at the current state, without changing it (what the next step uses)."""
        k = _kernels()
        s = self._scratch
        spring_tmp = np.empty_like(self.spring)
        hertz = self.params.contact_law == "hertz_mindlin"
        (k.pair_forces_hm if hertz else k.pair_forces)(
            self.pos,
            self.vel,
            self.omega,
            self.radii,
            self.meff,
            self.h,
            self.L,
            self.pi,
            self.pj,
            self.img,
            self.spring,
            spring_tmp,
            self.fire[k.F_DT],
            self.prm,
            s[0],
            s[1],
            s[2],
            s[3],
            s[4],
            s[5],
            self._part8,
        )
        force = np.zeros((self.n, 2))
        torque = np.zeros(self.n)
        self._sw_tmp = self.sw.copy()
        self._wall_sig = np.zeros(3)
        self._wall_ovmax = 0.0
        if self.has_walls:
            k.wall_forces(
                self.pos,
                self.vel,
                self.omega,
                self.radii,
                self.h,
                self.L,
                self.per,
                self.sw,
                self._sw_tmp,
                self.fire[k.F_DT],
                self.prm,
                self.wfn,
                self.wft,
                self.wf,
                self._partw,
            )
            self._wall_sig = self._partw[:, :3].sum(axis=0)
            self._wall_ovmax = float(self._partw[:, 3].max())
        else:
            self.wf[:] = 0.0
        k.gather(self.iptr, self.jptr, self.jpair, s[2], s[3], s[4], s[5], self.wf, force, torque)
        return spring_tmp, force, torque

    @property
    def has_walls(self) -> bool:
        return not bool(self.per.all())

    def diagnostics(self) -> dict:
        """Equilibrium diagnostics of the current state (see :class:`Equilibrium`)."""
        spring_tmp, force, torque = self._evaluate()
        s = self._scratch
        part = self._part8
        area = self.h[0, 0] * self.h[1, 1]
        sig = (
            np.array([part[:, 0].sum(), part[:, 1].sum(), part[:, 2].sum()]) + self._wall_sig
        ) / area
        fmag = np.hypot(s[2], s[3])
        incontact = self._in_contact()
        wmag = np.hypot(self.wfn, self.wft)[self.wfn > 0]
        nc = int(incontact.sum())
        nall = nc + wmag.size
        mean_f = float((fmag[incontact].sum() + wmag.sum()) / nall) if nall else 0.0
        mean_net = float(np.hypot(force[:, 0], force[:, 1]).mean())
        ratio = mean_net / mean_f if mean_f > 0 else float("inf")
        err = 0.0
        if self._target is not None:
            tg = self.target
            ctl = self.mode == 1
            normals = [tg[a] for a in (0, 1) if ctl[a]]
            pref = float(np.mean(normals)) if normals else max(0.5 * (sig[0] + sig[1]), 1e-300)
            if np.any(ctl):
                err = float(np.max(np.abs(sig[ctl] - tg[ctl])) / pref)
        ke = 0.5 * float(np.sum(self.mass[:, None] * self.vel**2))
        return {
            "unbalanced_ratio": ratio,
            "stress_error": err,
            "sigma_xx": float(sig[0]),
            "sigma_yy": float(sig[1]),
            "sigma_xy": float(sig[2]),
            "contacts": nc,
            "kinetic_energy": ke,
            "max_overlap_ratio": max(float(part[:, 6].max()), self._wall_ovmax),
            "wall_contacts": int(wmag.size),
            "steps": self.step,
        }

    def _in_contact(self):
        h = self.h
        d = (
            self.pos[self.pj]
            - self.pos[self.pi]
            + np.stack(
                [h[0, 0] * self.img[:, 0] + h[0, 1] * self.img[:, 1], h[1, 1] * self.img[:, 1]],
                axis=1,
            )
        )
        rs = self.radii[self.pi] + self.radii[self.pj]
        return np.einsum("ij,ij->i", d, d) < rs * rs

    def relax(
        self, criterion: Equilibrium | None = None, progress=None, *, resume_start=None
    ) -> dict:
        """Integrate until ``criterion`` holds; return the diagnostics.

        ``progress``, if given, is called with the diagnostics dict at every check.
        ``resume_start`` continues a relaxation that began at that step and was saved
        (``state_dict``) at one of its checks: the check is repeated first, and the
        steps that follow are the ones the uninterrupted relaxation would take.
        Raises SimulationError when ``criterion.max_steps`` is exceeded.
        """
        crit = criterion if criterion is not None else Equilibrium()
        if self._target is None:
            raise SimulationError("relax() needs a target: call set_target() first")
        if resume_start is None:
            self._reset_fire()
            start = self.step
        else:
            start = int(resume_start)
        t0 = _time.perf_counter()
        interval = int(self.params.check_interval)
        recheck = resume_start is not None
        while True:
            done = self.step - start
            if recheck:  # resumed at a saved check: redo that check before stepping
                recheck = False
                d = self.diagnostics()
                if (
                    d["unbalanced_ratio"] <= crit.unbalanced_ratio
                    and d["stress_error"] <= crit.stress_tolerance
                    and d["contacts"] > 0
                ):
                    break
            if done >= crit.max_steps:
                d = self.diagnostics()
                raise SimulationError(
                    f"no equilibrium after {done} steps (unbalanced ratio "
                    f"{d['unbalanced_ratio']:.3g} vs {crit.unbalanced_ratio:g}, stress error "
                    f"{d['stress_error']:.3g} vs {crit.stress_tolerance:g})"
                )
            nstep = min(interval, crit.max_steps - done)
            if done < crit.min_steps:
                nstep = max(1, min(nstep, crit.min_steps - done))
            self._advance(nstep)
            if self.step - start < crit.min_steps:
                continue
            d = self.diagnostics()
            if progress is not None:
                progress(d)
            if (
                d["unbalanced_ratio"] <= crit.unbalanced_ratio
                and d["stress_error"] <= crit.stress_tolerance
                and d["contacts"] > 0
            ):
                break
        d["relax_steps"] = self.step - start
        self.last_relax_seconds = _time.perf_counter() - t0  # wall time: not in frames
        d["criterion"] = crit.to_dict()
        self.last_diagnostics = d
        return d

    def snapshot(self) -> Snapshot:
        """The current state as a Snapshot (positions wrapped into the cell)."""
        spring_tmp, force, torque = self._evaluate()
        s = self._scratch
        box = self.box
        h = self.h
        mask = self._in_contact()
        # the caller's particle labels, i < j: swapping the ends flips the image and
        # leaves fn, ft and the spring unchanged (n and t both change sign)
        li, lj = self.label[self.pi[mask]], self.label[self.pj[mask]]
        swap = li > lj
        pi, pj = np.where(swap, lj, li), np.where(swap, li, lj)
        img = np.where(swap[:, None], -self.img[mask], self.img[mask])
        order = np.lexsort((pj, pi))
        pi, pj, img = pi[order], pj[order], img[order]
        fn, ft = s[0][mask][order], s[1][mask][order]
        spring = self.spring[mask][order]
        upos = self._to_caller(self.pos)
        radii = self._to_caller(self.radii)
        d = (
            upos[pj]
            - upos[pi]
            + np.stack([h[0, 0] * img[:, 0] + h[0, 1] * img[:, 1], h[1, 1] * img[:, 1]], axis=1)
        )
        dist = np.linalg.norm(d, axis=1)
        normal = d / dist[:, None] if len(dist) else np.zeros((0, 2))
        ri, rj = radii[pi], radii[pj]
        overlap = ri + rj - dist
        point = upos[pi] + normal * (ri - 0.5 * overlap)[:, None]
        # positions wrapped into the primary cell; images follow (branch unchanged)
        wrap_n = box.image_of(upos)
        pos = upos - box.shift(wrap_n)
        img_w = img + wrap_n[pj] - wrap_n[pi]
        point = point - box.shift(wrap_n[pi])
        if self.params.contact_law == "hertz_mindlin":
            estar, _ = self.params.hertz_moduli
            fel = 4.0 / 3.0 * estar * np.sqrt(ri * rj / (ri + rj) * overlap) * overlap
        else:
            kn = self.params.E * 2.0 * ri * rj / (ri + rj)
            fel = kn * overlap
        sliding = (np.abs(ft) >= self.params.mu * fel * (1 - 1e-12)) & (fn > 0)
        # spring: the state's tangential elongation (pre-increment), for exact resume
        contacts = ContactSet(
            i=pi,
            j=pj,
            fn=fn,
            ft=ft,
            normal=normal,
            branch=d,
            image=img_w,
            point=point,
            overlap=overlap,
            sliding=sliding,
            spring=spring,
        )
        target = self._target.matrix() if self._target is not None else None
        extra = {}
        stress = None
        if self.has_walls:
            # wall contacts: columns (x-low, x-high, y-low, y-high)
            extra = {
                "wall_fn": self._to_caller(self.wfn),
                "wall_ft": self._to_caller(self.wft),
                "wall_spring": self._to_caller(self.sw),
            }
            f = np.stack([fn, fn], 1) * normal + np.stack([ft, ft], 1) * contacts.tangent
            stress = (
                np.einsum("ca,cb->ab", f, d)
                + np.array(
                    [[self._wall_sig[0], self._wall_sig[2]], [self._wall_sig[2], self._wall_sig[1]]]
                )
            ) / box.area
        meta = {
            "engine": ENGINE_NAME,
            "params": self.params.to_dict(),
            "dt": self.dt0,
            "threads": self.threads,
            **self.metadata,
        }
        diag = dict(self.last_diagnostics)
        diag.setdefault("steps", self.step)
        diag = {k: v for k, v in diag.items() if k != "criterion"}
        if "criterion" in self.last_diagnostics:
            meta["equilibrium"] = self.last_diagnostics["criterion"]
        return Snapshot(
            box=box,
            positions=pos,
            radii=radii,
            contacts=contacts,
            step=self.step,
            time=self.time,
            velocities=self._to_caller(self.vel),
            omega=self._to_caller(self.omega),
            target_stress=target,
            diagnostics=diag,
            metadata=meta,
            stress=stress,
            extra=extra,
        )

    # -- checkpointing ----------------------------------------------------------------------
    _ARRAYS = (
        "pos",
        "vel",
        "omega",
        "h",
        "L",
        "pi",
        "pj",
        "img",
        "spring",
        "pos0",
        "h0inv",
        "mode",
        "target",
        "rate",
        "fire",
        "stats",
        "radii",
        "per",
        "sw",
        "label",
    )

    def state_dict(self) -> dict:
        """Every array and scalar needed to continue bit-for-bit."""
        st = {k: np.array(getattr(self, k), copy=True) for k in self._ARRAYS}
        st["params_json"] = json.dumps(self.params.to_dict())
        st["meta_json"] = json.dumps(self.metadata)
        st["diag_json"] = json.dumps(self.last_diagnostics)
        t = self._target
        st["target_json"] = json.dumps(None if t is None else [t.sxx, t.syy, t.sxy])
        if self.params.contact_law == "hertz_mindlin":
            st["ov_dt"] = np.array(self.ov_dt)
        return st

    def load_state_dict(self, state: dict) -> None:
        """Restore a state produced by :meth:`state_dict`."""
        params = DEMParams(**json.loads(str(state["params_json"])))
        rad = np.array(state["radii"], dtype=np.float64)
        if rad.shape != self.radii.shape:
            raise InputError(f"state holds {rad.size} particles, engine has {self.n}")
        self.params = params
        self.radii = rad
        if "ov_dt" in state:  # Hertz-Mindlin: the overlap the time step was chosen for
            self.ov_dt = float(state["ov_dt"])
        self._init_mass()
        for k in self._ARRAYS:
            if k == "label" and k not in state:  # a checkpoint of an unsorting engine
                a = np.arange(self.n, dtype=np.int64)
            else:
                a = np.array(state[k], copy=True)
            setattr(self, k, np.ascontiguousarray(a))
        self.metadata = json.loads(str(state["meta_json"]))
        self.last_diagnostics = json.loads(str(state["diag_json"]))
        t = json.loads(str(state["target_json"]))
        self._target = None if t is None else StressTarget(*t)
        self._after_pairs()
        # _after_pairs resets the build reference; restore the saved one
        self.pos0 = np.array(state["pos0"], copy=True)
        self.h0inv = np.array(state["h0inv"], copy=True)

    @classmethod
    def from_state_dict(cls, state: dict, *, threads: int = 1) -> DEMEngine:
        params = DEMParams(**json.loads(str(state["params_json"])))
        h = np.array(state["h"])
        per = tuple(bool(p) for p in np.asarray(state.get("per", (1, 1))))
        box = Box(h[0, 0], h[1, 1], h[0, 1] / h[1, 1], per)
        eng = cls(np.array(state["pos"]), np.array(state["radii"]), box, params, threads=threads)
        eng.load_state_dict(state)
        return eng

    # -- continuing a packing made elsewhere (sims/dem/restart.py) ----------------------
    @classmethod
    def from_snapshot(
        cls,
        snapshot: Snapshot,
        params: DEMParams | dict | None = None,
        *,
        threads: int = 1,
        metadata: dict | None = None,
        refine: bool = True,
    ) -> DEMEngine:
        """An engine holding the state of any static packing (imported or forcenet's).

        Centres, radii, cell, velocities and spins come from ``snapshot``; the
        tangential spring of every contact is restored from its tangential force,
        ``s = -ft / kt``, so the first force evaluation returns the imported ``ft``.
        With ``refine`` the centres are first moved by the least-norm correction that
        makes every contact's overlap ``fn / kn`` (6-digit files such as YADE's leave
        centres a few per cent of an overlap off) and keeps the other pairs apart
        (:func:`sims.dem.restart.refine_positions`). The correction is reported in
        ``engine.import_info``. Call :meth:`set_target` before :meth:`relax`.

        Parameters
        ----------
        snapshot : Snapshot
            A periodic packing (walls are not supported here).
        params : DEMParams or dict, optional
            A dict overrides ``snapshot.metadata["params"]`` (which must provide ``E``,
            Pa, unless the dict does).
        threads : int
        metadata : dict, optional
            Merged into every snapshot's metadata (the source is added as
            ``continued_from``).
        refine : bool
            Correct the centres as described above (a no-op to round-off for a
            forcenet snapshot).

        Returns
        -------
        DEMEngine

        Raises
        ------
        InputError
            No ``E``, a walled cell, two contacts on one pair of particles.

        Examples
        --------
        >>> from forcenet.core.box import Box
        >>> eng = DEMEngine([[0.0, 0.0], [1.99e-3, 0.0]], [1e-3, 1e-3], Box(0.02, 0.02))
        >>> again = DEMEngine.from_snapshot(eng.snapshot())
        >>> round(float(again.snapshot().contacts.fn[0]), 6)
        10.0
        """
        if not isinstance(snapshot, Snapshot):
            raise InputError(f"from_snapshot needs a Snapshot, got {type(snapshot).__name__}")
        if not all(snapshot.box.periodic):
            raise InputError("from_snapshot supports periodic cells only (the snapshot has walls)")
        prm = params_for(snapshot, params, DEMParams)
        c = snapshot.contacts
        keys = contact_keys(c.i, c.j)
        if np.unique(keys).size != keys.size:
            raise InputError(
                "two contacts join the same pair of particles (a cell smaller than two "
                "diameters?); from_snapshot needs one contact per pair"
            )
        meta = {
            **dict(metadata or {}),
            "continued_from": {
                "engine": snapshot.metadata.get("engine"),
                "source": snapshot.metadata.get("source"),
                "step": snapshot.step,
            },
        }
        pos = np.array(snapshot.positions)
        info = {"refined": bool(refine)}
        eng = cls(pos, snapshot.radii, snapshot.box, prm, threads=threads, metadata=meta)
        if refine:
            apart = np.zeros((0, 4), np.int64)
            for _ in range(6):
                pos, info_r = refine_positions(
                    snapshot,
                    prm.E,
                    apart=apart,
                    positions=pos,
                    contact_law=prm.contact_law,
                    poisson=prm.poisson,
                )
                eng = cls(pos, snapshot.radii, snapshot.box, prm, threads=threads, metadata=meta)
                touching = eng._in_contact()
                li, lj = eng.label[eng.pi[touching]], eng.label[eng.pj[touching]]
                new = ~np.isin(contact_keys(li, lj), keys)
                if not new.any():
                    break
                # keep pairs that were apart in the snapshot apart (image in caller order)
                img = np.where((li > lj)[:, None], -eng.img[touching], eng.img[touching])
                wrap = eng.box.image_of(pos)  # the engine re-wraps the caller's centres
                lo, hi = np.minimum(li, lj), np.maximum(li, lj)
                img = img[new] - wrap[hi[new]] + wrap[lo[new]]
                rows = np.column_stack([lo[new], hi[new], img])
                apart = np.unique(np.concatenate([apart, rows]), axis=0)
            info.update(info_r, kept_apart=int(len(apart)))
        # tangential springs: s = -ft / kt (sign kept when the ends swap, see _sort_particles)
        spring, capped = spring_elongations(
            snapshot, prm.kt_ratio, prm.E, prm.mu, contact_law=prm.contact_law
        )
        own = snapshot.metadata.get("engine") == ENGINE_NAME
        if own and np.any(c.spring != 0) and not refine:
            # forcenet's own frame records the spring itself (its ft already holds one
            # step's increment): resume bit for bit
            spring, capped = np.array(c.spring), 0
        info["spring_from"] = "spring" if own and not refine else "ft / kt"
        eng.spring = np.zeros(eng.pi.size)
        if keys.size:
            order = np.argsort(keys)
            q = contact_keys(eng.label[eng.pi], eng.label[eng.pj])
            where = np.minimum(np.searchsorted(keys[order], q), keys.size - 1)
            hit = keys[order][where] == q
            eng.spring[hit] = spring[order][where[hit]]
        info["capped_to_cone"] = capped
        if snapshot.velocities is not None:
            eng.vel = np.ascontiguousarray(snapshot.velocities[eng.label], dtype=np.float64)
        if snapshot.omega is not None:
            eng.omega = np.ascontiguousarray(snapshot.omega[eng.label], dtype=np.float64)
        eng.stats[_kernels().S_TIME] = float(snapshot.time)
        eng.stats[_kernels().S_STEPS] = float(snapshot.step)
        eng.import_info = info
        return eng

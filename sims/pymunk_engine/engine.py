"""Rigid discs in a box with four pressure-controlled walls, on pymunk (Chipmunk2D).

:class:`PymunkEngine` implements :class:`sims.base.Engine` with Chipmunk's
iterated-impulse contact solver: contacts are rigid (no overlap law), friction is
Coulomb, and the force of a contact is the impulse the solver applied during the last
step divided by the time step. It is fast and it is what a "pymunk disc sim" gives,
but a rigid frictional packing is hyperstatic: many force sets balance the same
geometry, and the solver returns one that depends on its history (warm starting).
:meth:`PymunkEngine.indeterminacy` measures that by re-solving the frozen geometry
from cold impulses and with another iteration count.

Why no periodic cell: Chipmunk has no periodic space. Copies of a disc across the
seam (ghost bodies) are separate bodies, so a contact across the seam acts on the
ghost rather than the disc (action-reaction between the two copies breaks) and the
torque and friction of an offset shape are wrong. Boundaries are therefore four
walls: two vertical walls (``x``) and two horizontal walls (``y``), each a
translating body whose applied force is ``sigma * current wall length``.

Units: everything public is SI (m, kg, s, N, N/m for 2D stress). Inside Chipmunk
lengths are in mean diameters, masses in mean disc masses and stresses in
``p_ref``, so its tolerances (slop, bias) mean the same thing at any scale.

Examples
--------
>>> from sims.pymunk_engine import prepare
>>> eng = prepare(60, 1000.0, seed=1)                       # doctest: +SKIP
>>> snap = eng.snapshot()                                   # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
import pickle
import time as _time
from dataclasses import asdict, dataclass, replace

import numpy as np

from forcenet.box import Box
from forcenet.contacts import ContactSet
from forcenet.errors import BlowUpError, InputError, SimulationError
from forcenet.snapshot import Snapshot, love_weber_stress
from sims.base import Engine, Equilibrium, StressTarget
from sims.grading import radii_uniform_by_mass

__all__ = [
    "PymunkParams",
    "PymunkEngine",
    "IndeterminacyResult",
    "random_gas",
    "prepare",
    "preset_params",
    "make_preset_engine",
]

# wall ids: 0 left (x-), 1 right (x+), 2 bottom (y-), 3 top (y+)
WALL_NAMES = ("left", "right", "bottom", "top")
_WALL_AXIS = (0, 0, 1, 1)
_WALL_SIGN = (-1.0, 1.0, -1.0, 1.0)  # outward normal along the axis
_WALL_CATEGORY = 0b10


def _pymunk():
    try:
        import pymunk
        import pymunk.batch
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("the pymunk engine needs pymunk: pip install 'forcenet[sims]'") from e
    return pymunk


@dataclass(frozen=True)
class PymunkParams:
    """Parameters of :class:`PymunkEngine` (SI or dimensionless).

    Parameters
    ----------
    mu : float
        Disc-disc Coulomb friction coefficient (Chipmunk multiplies the two shapes'
        values, so each disc shape gets ``sqrt(mu)``).
    wall_mu : float
        Disc-wall friction coefficient; 0 gives frictionless walls.
    density : float, kg/m^2
        Areal density of the discs (mass ``density * pi r^2``).
    inertia : float
        Moment of inertia factor, ``I = inertia * m r^2`` (0.5 for a disc).
    iterations : int
        Chipmunk solver iterations per step.
    dt : float
        Time step in units of ``tau = sqrt(m_mean / p)``, the time a mean disc takes
        to move about one diameter under the current target pressure ``p``.
    damping : float
        Fraction of disc velocity kept after one ``tau`` (global viscous damping).
    wall_speed : float
        Wall speed limit in mean diameters per ``tau``.
    wall_mass : float
        Wall mass in units of the mass of the discs along it (``L / d_mean`` mean
        discs).
    slop : float
        Chipmunk collision slop (overlap allowed without correction), mean diameters.
    ke_tolerance : float
        Equilibrium also requires kinetic energy / (N p d_mean^2) below this, times
        ``(unbalanced_ratio / 1e-5)^2`` for criteria looser than 1e-5.
    check_every : int
        Steps between equilibrium checks in :meth:`PymunkEngine.relax`.
    indeterminacy : bool
        Whether :meth:`PymunkEngine.relax` runs the force-indeterminacy diagnostic
        at each equilibrium and stores it in the diagnostics.
    indeterminacy_below : float
        :meth:`PymunkEngine.relax` runs the diagnostic only when the criterion's
        ``unbalanced_ratio`` is at most this (so loose preparation stages skip it).
    indeterminacy_iterations : int
        Iteration count of the second cold re-solve (default 4x ``iterations``).
    indeterminacy_steps : int
        Maximum frozen-geometry steps per re-solve.
    spatial_hash : bool
        Use Chipmunk's spatial hash (cell = max diameter) instead of its BB tree.
        The tree was 1.4-1.7x faster on jammed packings (benchmarks/bench_pymunk.py),
        but a tree rebuilt on resume visits contacts in another order, and in a
        rigid (force-indeterminate) packing the solver order changes the forces; the
        hash resumes to rounding, so it is the default.
    """

    mu: float = 0.5
    wall_mu: float = 0.0
    density: float = 2650.0
    inertia: float = 0.5
    iterations: int = 10
    dt: float = 0.02
    damping: float = 0.5
    wall_speed: float = 0.05
    wall_mass: float = 1.0
    slop: float = 1e-4
    ke_tolerance: float = 1e-12
    check_every: int = 50
    indeterminacy: bool = True
    indeterminacy_below: float = 1e-4
    indeterminacy_iterations: int | None = None
    indeterminacy_steps: int = 5000
    spatial_hash: bool = True

    def __post_init__(self):
        pos = ("density", "inertia", "dt", "wall_speed", "wall_mass", "slop", "ke_tolerance")
        for name in pos:
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"PymunkParams.{name} must be > 0, got {v!r}")
        for name in ("mu", "wall_mu"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"PymunkParams.{name} must be >= 0, got {v!r}")
        if self.mu == 0 and self.wall_mu > 0:
            raise InputError(
                "Chipmunk multiplies the shapes' friction values, so wall_mu > 0 needs mu > 0;"
                f" got mu=0, wall_mu={self.wall_mu!r}"
            )
        if not (0 < self.damping <= 1):
            raise InputError(f"PymunkParams.damping must be in (0, 1], got {self.damping!r}")
        for name in ("iterations", "check_every", "indeterminacy_steps"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise InputError(f"PymunkParams.{name} must be an integer >= 1, got {v!r}")
        it = self.indeterminacy_iterations
        if it is not None and (int(it) != it or it < 1):
            raise InputError(f"PymunkParams.indeterminacy_iterations must be >= 1, got {it!r}")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class IndeterminacyResult:
    """How much the solver's force set depends on its history, at one geometry.

    The frozen geometry is re-solved from zero (cold) impulses with the engine's
    iteration count and with ``iterations_alt``; each re-solve runs until the
    unbalanced-force ratio reaches the engine's criterion (or ``max_steps``).
    Forces are disc-disc normal-force magnitudes matched by contact pair (a pair
    missing from one set counts as 0 N).

    Attributes
    ----------
    r_cold : float
        Pearson r between the engine's (warm-started) forces and the cold re-solve.
    r_iterations : float
        Pearson r between the cold re-solves at the two iteration counts.
    noise : float
        ``std(f_cold - f) / std(f)``: the history-dependent part of the forces
        relative to their spread.
    eps_equal : float
        Relative load increment ``dp/p`` at which the preferential-growth signal
        ``f dp/p`` has the same spread as that noise (equals ``noise``). A growth
        test with ``dp/p`` not well above this measures the solver, not the packing.
    r_signal : float
        Pearson r between ``df = f eps + (f_cold - f)`` and the signal ``f eps`` for
        ``eps = eps_signal``: the best correlation a growth test can show.
    eps_signal : float
        The increment used for ``r_signal`` (default 0.05).
    unbalanced_cold, unbalanced_iterations : float
        Unbalanced-force ratios the two re-solves reached.
    steps_cold, steps_iterations : int
        Frozen-geometry steps of each re-solve.
    iterations, iterations_alt : int
    n_contacts : int
        Number of matched disc-disc contacts.
    """

    r_cold: float
    r_iterations: float
    noise: float
    eps_equal: float
    r_signal: float
    eps_signal: float
    unbalanced_cold: float
    unbalanced_iterations: float
    steps_cold: int
    steps_iterations: int
    iterations: int
    iterations_alt: int
    n_contacts: int

    def summary(self) -> str:
        return (
            f"force indeterminacy (rigid pymunk solve, {self.n_contacts} contacts): "
            f"r(warm, cold) = {self.r_cold:.4f}, r(cold {self.iterations} it, cold "
            f"{self.iterations_alt} it) = {self.r_iterations:.4f}; solver noise / force "
            f"spread = {self.noise:.4g}, so a growth test needs dp/p >> {self.eps_equal:.3g}"
            f" (at dp/p = {self.eps_signal:g} the best r is {self.r_signal:.3f})"
        )

    def to_dict(self) -> dict:
        return asdict(self)

    def diagnostics(self) -> dict:
        """Flat ``indeterminacy_*`` entries for a Snapshot's diagnostics."""
        return {f"indeterminacy_{k}": v for k, v in self.to_dict().items()}


# --------------------------------------------------------------------------------------
# initial states


def random_gas(
    n: int,
    *,
    rmin: float = 0.75e-3,
    rmax: float = 1.2e-3,
    weighting: str = "r3",
    packing_fraction: float = 0.35,
    aspect: float = 1.0,
    rng=None,
) -> tuple[Box, np.ndarray, np.ndarray]:
    """Non-overlapping random discs in a walled box (random sequential addition).

    Parameters
    ----------
    n : int
        Number of discs, >= 2.
    rmin, rmax : float, m
    weighting : {"r3", "r2"}
        Mass ~ r^3 (YADE's by-mass grading, the paper presets) or r^2; see
        :func:`sims.grading.radii_uniform_by_mass`.
    packing_fraction : float
        Disc area / box area, in (0, 0.5].
    aspect : float
        ``Lx / Ly`` of the box.
    rng : int, Generator or None

    Returns
    -------
    box : Box
        Walled box (``periodic=(False, False)``) centred on the origin.
    positions : (n, 2) ndarray of float64, m
    radii : (n,) ndarray of float64, m
    """
    rng = np.random.default_rng(rng)
    if int(n) != n or n < 2:
        raise InputError(f"n must be an integer >= 2, got {n!r}")
    if not (0 < packing_fraction <= 0.5):
        raise InputError(f"packing_fraction must be in (0, 0.5], got {packing_fraction!r}")
    if not (np.isfinite(aspect) and aspect > 0):
        raise InputError(f"aspect must be > 0, got {aspect!r}")
    n = int(n)
    radii = radii_uniform_by_mass(n, rmin, rmax, weighting=weighting, rng=rng)
    radii = np.sort(radii)[::-1].copy()  # place large discs first (RSA fills better)
    area = np.pi * np.sum(radii**2) / packing_fraction
    ly = math.sqrt(area / aspect)
    lx = aspect * ly
    box = Box(lx, ly, periodic=(False, False))
    cell = 2.0 * rmax
    nx, ny = max(1, int(lx // cell)), max(1, int(ly // cell))
    grid: dict[tuple[int, int], list[int]] = {}
    pos = np.empty((n, 2))
    for k in range(n):
        r = radii[k]
        for _ in range(100_000):
            p = (rng.random(2) - 0.5) * (np.array([lx, ly]) - 2 * r)
            cx = min(nx - 1, int((p[0] + lx / 2) / lx * nx))
            cy = min(ny - 1, int((p[1] + ly / 2) / ly * ny))
            ok = True
            for ix in (cx - 1, cx, cx + 1):
                for iy in (cy - 1, cy, cy + 1):
                    for m in grid.get((ix, iy), ()):
                        d = pos[m] - p
                        if d[0] * d[0] + d[1] * d[1] < (r + radii[m]) ** 2:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                pos[k] = p
                grid.setdefault((cx, cy), []).append(k)
                break
        else:  # pragma: no cover - only for absurd packing fractions
            raise SimulationError(f"random_gas could not place disc {k} of {n}")
    order = rng.permutation(n)
    return box, pos[order], radii[order]


# --------------------------------------------------------------------------------------
# the engine


class PymunkEngine(Engine):
    """Rigid frictional discs in a box with four servo-controlled walls.

    Parameters
    ----------
    positions : (N, 2) array_like, m
    radii : (N,) array_like, m
    box : Box
        Walled box (``periodic=(False, False)``), centred on the origin; the inner
        faces of the walls are at ``-L/2, +L/2``.
    params : PymunkParams, optional
    target : StressTarget, optional
        Initial target (default: hydrostatic ``p_ref``).
    p_ref : float, N/m, optional
        Internal stress unit (default: the first target's mean stress, else 1000).
        Does not change results beyond rounding.
    velocities : (N, 2) array_like, m/s, optional
    seed : int, optional
        Recorded in the metadata (the engine itself draws no random numbers).
    metadata : dict, optional
        Merged into every snapshot's metadata (preset, ...).

    Notes
    -----
    Wall control: each wall is a body that only translates along its normal, with
    an applied inward force ``sigma_target * L`` (``L`` the current distance between
    the two walls perpendicular to it). In contact with a jammed packing the solver
    returns exactly that force when the wall is at rest; in free motion the wall
    accelerates under the force error and its speed is clipped to
    ``wall_speed``. A strain-controlled component (target ``None``) holds both of
    its walls still. ``sigma_xy`` cannot be controlled by flat walls and must be
    0 or None.

    The force of a contact is ``-total_impulse / dt`` of its arbiter (Chipmunk's
    ``total_impulse`` is the impulse on the arbiter's first body), read for all
    arbiters at once with :mod:`pymunk.batch`.
    """

    name = "pymunk"

    def __init__(
        self,
        positions,
        radii,
        box: Box,
        params: PymunkParams | None = None,
        *,
        target: StressTarget | None = None,
        p_ref: float | None = None,
        velocities=None,
        seed: int | None = None,
        metadata: dict | None = None,
    ):
        pm = _pymunk()
        self.params = params or PymunkParams()
        if not isinstance(self.params, PymunkParams):
            raise InputError(f"params must be a PymunkParams, got {type(params).__name__}")
        if not isinstance(box, Box):
            raise InputError(f"box must be a forcenet Box, got {type(box).__name__}")
        if any(box.periodic):
            raise InputError(
                f"the pymunk engine needs a walled box (periodic=(False, False)), got "
                f"periodic={box.periodic}: Chipmunk has no periodic space"
            )
        pos = np.array(positions, dtype=np.float64)
        rad = np.array(radii, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 2 or pos.shape[0] < 2:
            raise InputError(f"positions must have shape (N, 2) with N >= 2, got {pos.shape}")
        if rad.shape != (pos.shape[0],) or np.any(~np.isfinite(rad)) or np.any(rad <= 0):
            raise InputError(f"radii must be {pos.shape[0]} values > 0 m")
        if not np.all(np.isfinite(pos)):
            raise InputError("positions must be finite")
        if p_ref is None:
            p_ref = 1000.0 if target is None else _mean_target(target)
        if not (np.isfinite(p_ref) and p_ref > 0):
            raise InputError(f"p_ref must be > 0 N/m, got {p_ref!r}")
        self.seed = seed
        self.metadata = dict(metadata or {})
        self.n = pos.shape[0]
        self._radii = rad
        # internal units: length d_mean, mass m_mean, stress p_ref
        self.L0 = float(2.0 * rad.mean())
        self.M0 = float(self.params.density * np.pi * np.mean(rad**2))
        self.S0 = float(p_ref)
        self.T0 = math.sqrt(self.M0 / self.S0)
        self.F0 = self.S0 * self.L0
        self._pm = pm
        self._step = 0
        self._t_int = 0.0  # internal time units
        self._target = None
        self._last_diag: dict = {}
        self._indet: IndeterminacyResult | None = None
        self._criterion: Equilibrium | None = None
        self._build_space(pos, rad, box, velocities)
        self.set_target(target or StressTarget.hydrostatic(self.S0))

    # -- construction -------------------------------------------------------------------
    def _build_space(self, pos, rad, box, velocities):
        pm = self._pm
        p = self.params
        space = pm.Space()
        space.iterations = int(p.iterations)
        space.collision_slop = p.slop
        space.gravity = (0.0, 0.0)
        r_int = rad / self.L0
        x_int = pos / self.L0
        mass = p.density * np.pi * rad**2 / self.M0
        mu_shape = math.sqrt(p.mu)
        v = np.zeros_like(pos) if velocities is None else np.asarray(velocities, float)
        v_int = v / (self.L0 / self.T0)
        discs = []
        for k in range(self.n):
            b = pm.Body(float(mass[k]), float(p.inertia * mass[k] * r_int[k] ** 2))
            b.position = (float(x_int[k, 0]), float(x_int[k, 1]))
            b.velocity = (float(v_int[k, 0]), float(v_int[k, 1]))
            s = pm.Circle(b, float(r_int[k]))
            s.friction = mu_shape
            s.elasticity = 0.0
            space.add(b, s)
            discs.append(b)
        lx, ly = box.Lx / self.L0, box.Ly / self.L0
        reach = 4.0 * max(lx, ly) + 10.0
        self._wall_radius = wr = 1.0
        wall_friction = p.wall_mu / mu_shape if p.mu > 0 else 0.0
        walls, shapes = [], []
        for w in range(4):
            ax = _WALL_AXIS[w]
            b = pm.Body(1.0, float("inf"))
            face = (lx if ax == 0 else ly) / 2 * _WALL_SIGN[w]
            c = face + _WALL_SIGN[w] * wr  # segment centre line, radius wr
            b.position = (c, 0.0) if ax == 0 else (0.0, c)
            a, e = ((0.0, -reach), (0.0, reach)) if ax == 0 else ((-reach, 0.0), (reach, 0.0))
            s = pm.Segment(b, a, e, wr)
            s.friction = wall_friction
            s.elasticity = 0.0
            s.filter = pm.ShapeFilter(
                categories=_WALL_CATEGORY, mask=pm.ShapeFilter.ALL_MASKS() ^ _WALL_CATEGORY
            )
            space.add(b, s)
            walls.append(b)
            shapes.append(s)
        if p.spatial_hash:
            space.use_spatial_hash(float(2.0 * r_int.max()), max(1000, 4 * self.n))
        self.space = space
        self._attach(discs, walls)

    def _attach(self, discs, walls):
        self._discs = discs
        self._walls = walls
        ids = np.array([b.id for b in discs + walls], dtype=np.uint64)
        self._id_order = np.argsort(ids)
        self._id_sorted = ids[self._id_order]
        self._mass_int = np.array([b.mass for b in discs])
        self._moment_int = np.array([b.moment for b in discs])

    @classmethod
    def from_gas(
        cls,
        n: int,
        *,
        params: PymunkParams | None = None,
        rmin: float = 0.75e-3,
        rmax: float = 1.2e-3,
        weighting: str = "r3",
        packing_fraction: float = 0.35,
        aspect: float = 1.0,
        target: StressTarget | None = None,
        seed: int | None = None,
        gas_speed: float = 0.0,
    ) -> PymunkEngine:
        """An engine holding a random non-overlapping gas (see :func:`random_gas`).

        ``gas_speed`` (mean diameters per ``tau``) gives the discs random initial
        velocities of that rms speed.
        """
        rng = np.random.default_rng(seed)
        box, pos, rad = random_gas(
            n,
            rmin=rmin,
            rmax=rmax,
            weighting=weighting,
            packing_fraction=packing_fraction,
            aspect=aspect,
            rng=rng,
        )
        eng = cls(pos, rad, box, params, target=target, seed=seed)
        if gas_speed > 0:
            v = rng.normal(size=(eng.n, 2)) * gas_speed / math.sqrt(2.0)
            for b, vk in zip(eng._discs, v):
                b.velocity = (float(vk[0]) * eng._v_scale, float(vk[1]) * eng._v_scale)
        return eng

    # -- targets and time scales ------------------------------------------------------------
    def set_target(self, target: StressTarget) -> None:
        """Set wall stress targets (N/m); ``sxy`` must be 0 or None (flat walls)."""
        if not isinstance(target, StressTarget):
            raise InputError(f"target must be a StressTarget, got {type(target).__name__}")
        if target.sxy not in (None, 0.0):
            raise InputError(
                f"flat walls cannot impose a shear stress; target sxy must be 0 or None, "
                f"got {target.sxy!r}"
            )
        if target.sxx is None and target.syy is None:
            p_scale = self._current_pressure_int() if self._target is not None else 1.0
        else:
            p_scale = _mean_target(target) / self.S0
        self._target = target
        self._sig = [
            None if target.sxx is None else target.sxx / self.S0,
            None if target.syy is None else target.syy / self.S0,
        ]
        # tau = sqrt(m / p) in internal units (m_mean = 1)
        tau = 1.0 / math.sqrt(max(p_scale, 1e-300))
        p = self.params
        self._tau = tau
        self._dt = p.dt * tau
        self._v_scale = 1.0 / tau  # one mean diameter per tau
        self._vmax = p.wall_speed / tau
        self.space.damping = p.damping ** (1.0 / tau)
        # Chipmunk's bias: fraction of overlap left after one time unit; 10 % per step
        self.space.collision_bias = 0.9 ** (1.0 / self._dt)
        for w in range(4):
            ax = _WALL_AXIS[w]
            length = self._wall_length(w)
            if self._sig[ax] is None:
                self._walls[w].mass = 1e12 * length
            else:
                self._walls[w].mass = p.wall_mass * length

    @property
    def target(self) -> StressTarget:
        return self._target

    def _current_pressure_int(self) -> float:
        """Mean measured wall stress (internal units), 1 before any measurement."""
        d = self._last_diag
        if d.get("wall_sxx") and d.get("wall_syy"):
            return 0.5 * (d["wall_sxx"] + d["wall_syy"]) / self.S0
        return 1.0

    def set_params(self, **kw) -> None:
        """Change parameters between relaxations (validated as a new PymunkParams).

        Friction and iteration changes apply at once; time-scale parameters (``dt``,
        ``damping``, ``wall_speed``, ``wall_mass``) at the next :meth:`set_target`,
        which is called here. ``density``, ``inertia`` and ``spatial_hash`` cannot
        change on a built engine.
        """
        fixed = {"density", "inertia", "spatial_hash"} & set(kw)
        if fixed:
            raise InputError(f"cannot change {sorted(fixed)} of a built pymunk engine")
        known = set(PymunkParams.__dataclass_fields__)
        unknown = set(kw) - known
        if unknown:
            raise InputError(
                f"unknown pymunk parameter(s) {sorted(unknown)}; expected one of {sorted(known)}"
            )
        new = replace(self.params, **kw)
        self.params = new
        self.space.iterations = int(new.iterations)
        self.space.collision_slop = new.slop
        self.set_friction(new.mu, new.wall_mu)
        self.set_target(self._target)

    def set_friction(self, mu: float, wall_mu: float | None = None) -> None:
        """Change the friction coefficients (e.g. a reduced preparation friction)."""
        wall_mu = self.params.wall_mu if wall_mu is None else wall_mu
        self.params = replace(self.params, mu=float(mu), wall_mu=float(wall_mu))
        ms = math.sqrt(self.params.mu)
        for b in self._discs:
            for s in b.shapes:
                s.friction = ms
        wf = self.params.wall_mu / ms if ms > 0 else 0.0
        for b in self._walls:
            for s in b.shapes:
                s.friction = wf

    # -- walls -------------------------------------------------------------------------------
    def _wall_face_positions(self) -> np.ndarray:
        """Inner-face coordinates (internal units) of the four walls."""
        out = np.empty(4)
        for w, b in enumerate(self._walls):
            out[w] = b.position[_WALL_AXIS[w]] - _WALL_SIGN[w] * self._wall_radius
        return out

    def _wall_length(self, w: int) -> float:
        f = self._wall_face_positions()
        # a wall normal to x spans the y extent and vice versa
        return f[3] - f[2] if _WALL_AXIS[w] == 0 else f[1] - f[0]

    def _servo_walls(self) -> None:
        f = self._wall_face_positions()
        lengths = (f[3] - f[2], f[3] - f[2], f[1] - f[0], f[1] - f[0])
        vmax = self._vmax
        for w, b in enumerate(self._walls):
            ax = _WALL_AXIS[w]
            sig = self._sig[ax]
            vel = b.velocity
            pos = b.position
            if sig is None:
                b.velocity = (0.0, 0.0)
                b.force = (0.0, 0.0)
            else:
                vn = vel[ax]
                vn = min(vmax, max(-vmax, vn))
                inward = -_WALL_SIGN[w] * sig * lengths[w]
                if ax == 0:
                    b.velocity = (vn, 0.0)
                    b.force = (inward, 0.0)
                else:
                    b.velocity = (0.0, vn)
                    b.force = (0.0, inward)
            # walls only translate along their normal
            if ax == 0 and pos[1] != 0.0:
                b.position = (pos[0], 0.0)
            elif ax == 1 and pos[0] != 0.0:
                b.position = (0.0, pos[1])

    # -- stepping ------------------------------------------------------------------------------
    @property
    def radii(self) -> np.ndarray:
        """(N,) ndarray of float64, m."""
        return self._radii.copy()

    @property
    def step(self) -> int:
        """Number of time steps taken."""
        return self._step

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self._t_int * self.T0

    def run(self, n: int = 1) -> None:
        """Advance ``n`` time steps."""
        space = self.space
        dt = self._dt
        for _ in range(int(n)):
            self._servo_walls()
            space.step(dt)
        self._step += int(n)
        self._t_int += int(n) * dt
        self._indet = None

    # -- reading the state -------------------------------------------------------------------
    def _index_of(self, ids: np.ndarray) -> np.ndarray:
        k = np.searchsorted(self._id_sorted, ids)
        return self._id_order[k]

    def _bodies_int(self, space=None):
        """Positions, velocities, omega of the discs (internal units, engine order)."""
        pb = self._pm.batch
        fl = (
            pb.BodyFields.BODY_ID
            | pb.BodyFields.POSITION
            | pb.BodyFields.VELOCITY
            | pb.BodyFields.ANGULAR_VELOCITY
        )
        buf = pb.Buffer()
        pb.get_space_bodies(space or self.space, fl, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp).astype(np.uint64)
        fb = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, 5)
        idx = self._index_of(ids)
        keep = idx < self.n
        pos = np.empty((self.n, 2))
        vel = np.empty((self.n, 2))
        om = np.empty(self.n)
        pos[idx[keep]] = fb[keep, 0:2]
        vel[idx[keep]] = fb[keep, 2:4]
        om[idx[keep]] = fb[keep, 4]
        return pos, vel, om

    def _arbiters_int(self, space=None, dt=None):
        """Raw contacts of the last step (internal units).

        Returns a, b (engine indices, walls are N..N+3), force by a on b (M, 2),
        contact point (M, 2), distance (M,) (negative = overlap).
        """
        pb = self._pm.batch
        F = pb.ArbiterFields
        fl = (
            F.BODY_A_ID
            | F.BODY_B_ID
            | F.TOTAL_IMPULSE
            | F.CONTACT_COUNT
            | F.POINT_A_1
            | F.POINT_B_1
            | F.DISTANCE_1
        )
        buf = pb.Buffer()
        pb.get_space_arbiters(space or self.space, fl, buf)
        ib = np.frombuffer(buf.int_buf(), dtype=np.uintp).astype(np.uint64).reshape(-1, 3)
        fb = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, 7)
        a = self._index_of(ib[:, 0])
        b = self._index_of(ib[:, 1])
        count = ib[:, 2]
        # Chipmunk's total_impulse is the impulse on body A: the force by A on B is its
        # negative, per unit time step.
        f = -fb[:, 0:2] / (dt or self._dt)
        point = 0.5 * (fb[:, 2:4] + fb[:, 4:6])
        dist = fb[:, 6]
        ok = count >= 1
        return a[ok], b[ok], f[ok], point[ok], dist[ok]

    def _measure(self, space=None, dt=None, pos=None):
        """Contacts and diagnostics in internal units (dict of arrays and scalars)."""
        if pos is None:
            pos, vel, om = self._bodies_int(space)
        else:
            vel = om = None
        a, b, f, point, dist = self._arbiters_int(space, dt)
        n = self.n
        wall = (a >= n) | (b >= n)
        both_walls = (a >= n) & (b >= n)
        if np.any(both_walls):  # pragma: no cover - walls do not collide
            raise SimulationError("two walls collided; the wall collision filter failed")
        # disc-disc: order i < j; the force by i on j is f if a == i, else -f
        dd = ~wall
        ai, bi, fd = a[dd], b[dd], f[dd]
        swap = ai > bi
        i = np.where(swap, bi, ai)
        j = np.where(swap, ai, bi)
        fij = np.where(swap[:, None], -fd, fd)
        branch = pos[j] - pos[i]
        # disc-wall: particle p, wall w, force by p on w
        aw, bw, fw = a[wall], b[wall], f[wall]
        p_is_a = aw < n
        part = np.where(p_is_a, aw, bw)
        wid = np.where(p_is_a, bw, aw) - n
        fpw = np.where(p_is_a[:, None], fw, -fw)
        return {
            "pos": pos,
            "vel": vel,
            "omega": om,
            "i": i,
            "j": j,
            "f": fij,
            "branch": branch,
            "point": point[dd],
            "overlap": -dist[dd],
            "wall_particle": part,
            "wall_id": wid,
            "wall_f": fpw,
            "wall_point": point[wall],
            "wall_overlap": -dist[wall],
        }

    def _diagnostics(self, m: dict) -> dict:
        """Equilibrium diagnostics (SI where dimensional) from a measurement dict."""
        n = self.n
        faces = self._wall_face_positions()
        lx, ly = faces[1] - faces[0], faces[3] - faces[2]
        net = np.zeros((n, 2))
        np.add.at(net, m["j"], m["f"])
        np.add.at(net, m["i"], -m["f"])
        np.add.at(net, m["wall_particle"], -m["wall_f"])
        fmag = np.concatenate([np.linalg.norm(m["f"], axis=1), np.linalg.norm(m["wall_f"], axis=1)])
        mean_f = float(fmag.mean()) if fmag.size else 0.0
        unbalanced = float(np.linalg.norm(net, axis=1).mean() / mean_f) if mean_f > 0 else np.inf
        # wall normal forces (outward along each wall's axis)
        wall_force = np.zeros(4)
        for w in range(4):
            sel = m["wall_id"] == w
            wall_force[w] = _WALL_SIGN[w] * m["wall_f"][sel, _WALL_AXIS[w]].sum()
        wall_stress = wall_force / np.array([ly, ly, lx, lx])
        sig_t = self._sig
        p_t = (
            np.mean([s for s in sig_t if s is not None])
            if any(s is not None for s in sig_t)
            else float(np.mean(wall_stress))
        )
        errs = []
        for w in range(4):
            s = sig_t[_WALL_AXIS[w]]
            if s is not None:
                errs.append(abs(wall_stress[w] - s) / p_t)
        stress_error = float(max(errs)) if errs else 0.0
        # Love-Weber stress including the wall contacts (branch: centre -> contact point)
        area = lx * ly
        lw = np.einsum("ca,cb->ab", m["f"], m["branch"])
        if m["wall_f"].size:
            lw = lw + np.einsum(
                "ca,cb->ab", m["wall_f"], m["wall_point"] - m["pos"][m["wall_particle"]]
            )
        lw = lw / area * self.S0
        out = {
            "unbalanced_ratio": unbalanced,
            "stress_error": stress_error,
            "wall_sxx": float(0.5 * (wall_stress[0] + wall_stress[1]) * self.S0),
            "wall_syy": float(0.5 * (wall_stress[2] + wall_stress[3]) * self.S0),
            "sigma_xx": float(lw[0, 0]),
            "sigma_yy": float(lw[1, 1]),
            "sigma_xy": float(0.5 * (lw[0, 1] + lw[1, 0])),
            "n_contacts": int(m["i"].size),
            "n_wall_contacts": int(m["wall_particle"].size),
            "max_overlap": float(
                max(m["overlap"].max(initial=0.0), m["wall_overlap"].max(initial=0.0)) * self.L0
            ),
        }
        if m["vel"] is not None:
            ke = 0.5 * (
                np.sum(self._mass_int * np.sum(m["vel"] ** 2, axis=1))
                + np.sum(self._moment_int * m["omega"] ** 2)
            )
            # kinetic energy per disc relative to p d^2 (internal units: d = 1)
            out["kinetic_energy"] = float(ke * self.M0 * (self.L0 / self.T0) ** 2)
            out["ke_ratio"] = float(ke / (n * max(p_t, 1e-300)))
        out["_lx"], out["_ly"], out["_faces"], out["_wall_stress"] = lx, ly, faces, wall_stress
        return out

    # -- relax ------------------------------------------------------------------------------
    def relax(self, criterion: Equilibrium | None = None, progress=None) -> dict:
        """Step until ``criterion`` holds (and kinetic energy is below ``ke_tolerance``).

        Returns the diagnostics dict (``unbalanced_ratio``, ``stress_error``,
        ``ke_ratio``, ``steps`` of this relaxation, ``wall_sxx``, ``wall_syy``, and with
        ``params.indeterminacy`` the ``indeterminacy_*`` entries). ``progress`` is
        called with the diagnostics at every check. Raises SimulationError after
        ``criterion.max_steps`` steps, BlowUpError on NaN or an overlap beyond a
        tenth of a mean diameter.
        """
        crit = criterion or Equilibrium()
        if not isinstance(crit, Equilibrium):
            raise InputError(f"criterion must be an Equilibrium, got {type(crit).__name__}")
        p = self.params
        start = self._step
        t0 = _time.perf_counter()
        # kinetic energy ~ (force residual)^2: a looser criterion gets a looser KE bound
        ke_limit = p.ke_tolerance * max(1.0, (crit.unbalanced_ratio / 1e-5) ** 2)
        while True:
            self.run(p.check_every)
            m = self._measure()
            d = self._diagnostics(m)
            done = self._step - start
            d["steps"] = done
            d["step"] = self._step
            self._last_diag = d
            if not np.all(np.isfinite(m["pos"])):
                raise BlowUpError(f"pymunk engine: non-finite positions at step {self._step}")
            if d["max_overlap"] > 0.1 * self.L0:
                raise BlowUpError(
                    f"pymunk engine: overlap {d['max_overlap']:.3g} m exceeds 0.1 mean "
                    f"diameters at step {self._step}; lower dt or wall_speed"
                )
            if progress is not None:
                progress(_public(d))
            if (
                done >= crit.min_steps
                and d["unbalanced_ratio"] <= crit.unbalanced_ratio
                and d["stress_error"] <= crit.stress_tolerance
                and d["ke_ratio"] <= ke_limit
            ):
                break
            if done >= crit.max_steps:
                raise SimulationError(
                    f"pymunk engine: no equilibrium after {done} steps (unbalanced ratio "
                    f"{d['unbalanced_ratio']:.3g} > {crit.unbalanced_ratio:g} or stress error "
                    f"{d['stress_error']:.3g} > {crit.stress_tolerance:g} or ke ratio "
                    f"{d['ke_ratio']:.3g} > {ke_limit:g})"
                )
        self._criterion = crit
        d["relax_steps"] = done
        d["relax_seconds"] = _time.perf_counter() - t0
        d["contacts"] = d["n_contacts"]
        out = _public(d)
        if p.indeterminacy and crit.unbalanced_ratio <= p.indeterminacy_below:
            self._indet = self.indeterminacy(crit)
            out.update(self._indet.diagnostics())
        self._last_diag = {**d, **out}
        return out

    # -- indeterminacy ---------------------------------------------------------------------------
    def _frozen_solve(self, iterations: int, criterion: Equilibrium, max_steps: int):
        """Re-solve the current geometry from cold impulses.

        Returns the measurement dict, its diagnostics, the number of frozen steps and
        the engine clone holding the re-solved state."""
        pm = self._pm
        pb = pm.batch
        pos, _, _ = self._bodies_int()
        faces = self._wall_face_positions()
        rad_int = self._radii / self.L0
        clone = PymunkEngine.__new__(PymunkEngine)
        clone.__dict__.update(
            {k: v for k, v in self.__dict__.items() if k not in ("space", "_discs", "_walls")}
        )
        clone.params = replace(self.params, iterations=int(iterations), indeterminacy=False)
        lx, ly = faces[1] - faces[0], faces[3] - faces[2]
        centre = np.array([faces[0] + faces[1], faces[2] + faces[3]]) / 2
        box = Box(lx * self.L0, ly * self.L0, periodic=(False, False))
        clone._build_space((pos - centre) * self.L0, rad_int * self.L0, box, None)
        clone.set_target(self._target)
        clone._last_diag = self._last_diag
        # the order in which set_space_bodies writes records is the native order
        fl = pb.BodyFields.BODY_ID | pb.BodyFields.POSITION
        buf = pb.Buffer()
        pb.get_space_bodies(clone.space, fl, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp).astype(np.uint64)
        rec = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, 2).copy()
        idx = clone._index_of(ids)
        frozen = np.zeros((rec.shape[0], 5))
        frozen[:, 0:2] = rec
        frozen = np.ascontiguousarray(frozen.ravel())
        setf = pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
        upd = pb.Buffer()
        upd.set_float_buf(frozen)
        check = self.params.check_every
        steps = 0
        pos_frozen = np.empty((self.n, 2))
        disc = idx < self.n
        pos_frozen[idx[disc]] = rec[disc]
        prev = None
        while True:
            for _ in range(check):
                pb.set_space_bodies(clone.space, setf, upd)
                clone._servo_walls()
                clone.space.step(clone._dt)
            steps += check
            m = clone._measure(pos=pos_frozen)
            d = clone._diagnostics(m)
            # The cold solve can settle on a stationary force set in which a few discs
            # are still pushed (e.g. a pair driven apart in the frozen geometry): stop
            # when the forces no longer change, not only when they balance.
            stationary = False
            if (
                prev is not None
                and np.array_equal(prev["i"], m["i"])
                and np.array_equal(prev["j"], m["j"])
            ):
                scale = np.abs(m["f"]).mean()
                change = np.abs(m["f"] - prev["f"]).max() / scale if scale > 0 else np.inf
                d["force_change"] = change
                stationary = change <= 1e-6
            prev = m
            d["stationary"] = bool(stationary)
            if (
                (
                    d["unbalanced_ratio"] <= criterion.unbalanced_ratio
                    and d["stress_error"] <= criterion.stress_tolerance
                )
                or stationary
                or steps >= max_steps
            ):
                # leave the bodies on the frozen geometry the last solve used
                pb.set_space_bodies(clone.space, setf, upd)
                return m, d, steps, clone

    def resolve(
        self,
        *,
        iterations: int | None = None,
        criterion: Equilibrium | None = None,
        max_steps: int | None = None,
    ) -> Snapshot:
        """The current geometry re-solved from cold (zero) impulses, as a Snapshot.

        Positions and wall forces are those of the current state; the force set is
        the one Chipmunk's solver reaches from scratch instead of from the warm-started
        history. ``metadata["resolved"]`` is ``"cold"``; ``diagnostics["resolve_steps"]``
        counts the frozen-geometry steps. The engine's own state is not changed.
        """
        crit = criterion or self._criterion or Equilibrium()
        it = int(iterations or self.params.iterations)
        m, d, steps, clone = self._frozen_solve(
            it, crit, int(max_steps or self.params.indeterminacy_steps)
        )
        clone._indet = None
        clone._last_diag = {**d, "steps": steps, "step": clone._step, "resolve_steps": steps}
        snap = clone.snapshot()
        meta = dict(snap.metadata)
        meta.update({"resolved": "cold", "resolve_iterations": it})
        return snap.with_(metadata=meta)

    @classmethod
    def from_snapshot(cls, snapshot: Snapshot, params: PymunkParams | None = None):
        """An engine at a (walled) snapshot's geometry, at rest, with its target stress.

        The warm-start history of the run that made the snapshot is not in the file:
        forces are re-solved from scratch by the first steps.
        """
        if not isinstance(snapshot, Snapshot):
            raise InputError(f"snapshot must be a forcenet Snapshot, got {type(snapshot).__name__}")
        ts = snapshot.target_stress
        if ts is None:
            target = StressTarget.hydrostatic(max(snapshot.pressure, 1e-300))
        else:
            sxx = None if not np.isfinite(ts[0, 0]) else float(ts[0, 0])
            syy = None if not np.isfinite(ts[1, 1]) else float(ts[1, 1])
            target = StressTarget(sxx, syy, 0.0)
        meta = snapshot.metadata
        if params is None and isinstance(meta.get("params"), dict):
            names = set(PymunkParams.__dataclass_fields__)
            params = PymunkParams(**{k: v for k, v in meta["params"].items() if k in names})
        return cls(
            snapshot.positions,
            snapshot.radii,
            snapshot.box,
            params,
            target=target,
            p_ref=meta.get("p_ref"),
            seed=meta.get("seed"),
        )

    def indeterminacy(
        self,
        criterion: Equilibrium | None = None,
        *,
        iterations_alt: int | None = None,
        max_steps: int | None = None,
        eps_signal: float = 0.05,
    ) -> IndeterminacyResult:
        """Re-solve the current geometry from cold impulses; compare the force sets.

        Parameters
        ----------
        criterion : Equilibrium, optional
            Each re-solve stops when its unbalanced ratio and wall-stress error meet
            this (default: the last relax criterion).
        iterations_alt : int, optional
            Iteration count of the second re-solve (default ``params
            .indeterminacy_iterations`` or 4x ``params.iterations``).
        max_steps : int, optional
            Frozen-geometry steps per re-solve (default ``params.indeterminacy_steps``).
        eps_signal : float
            Relative increment used for ``r_signal``.

        Returns
        -------
        IndeterminacyResult
        """
        crit = criterion or getattr(self, "_criterion", None) or Equilibrium()
        p = self.params
        it_alt = int(iterations_alt or p.indeterminacy_iterations or 4 * p.iterations)
        max_steps = int(max_steps or p.indeterminacy_steps)
        m0 = self._measure()
        if m0["i"].size < 3:
            raise SimulationError(
                f"indeterminacy needs a solved state with >= 3 disc contacts, got "
                f"{m0['i'].size}; run or relax the engine first"
            )
        m1, d1, s1, _ = self._frozen_solve(p.iterations, crit, max_steps)
        m2, d2, s2, _ = self._frozen_solve(it_alt, crit, max_steps)
        f0, f1, f2 = _match_fn(self.n, m0, m1, m2)
        r01 = _pearson(f0, f1)
        r12 = _pearson(f1, f2)
        noise = float(np.std(f1 - f0) / np.std(f0)) if np.std(f0) > 0 else np.inf
        sig = eps_signal * f0
        r_sig = _pearson(sig + (f1 - f0), sig)
        return IndeterminacyResult(
            r_cold=r01,
            r_iterations=r12,
            noise=noise,
            eps_equal=noise,
            r_signal=r_sig,
            eps_signal=float(eps_signal),
            unbalanced_cold=d1["unbalanced_ratio"],
            unbalanced_iterations=d2["unbalanced_ratio"],
            steps_cold=int(s1),
            steps_iterations=int(s2),
            iterations=int(p.iterations),
            iterations_alt=it_alt,
            n_contacts=int(f0.size),
        )

    # -- snapshot ---------------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """The current state as a Snapshot (SI; positions centred between the walls).

        ``stress`` is the Love-Weber stress including the disc-wall contacts (each
        with branch vector from the disc centre to the contact point);
        ``extra`` holds the wall contacts (``wall_particle``, ``wall_id`` 0-3 =
        left/right/bottom/top, ``wall_fn``, ``wall_ft``, ``wall_normal`` from the
        disc towards the wall, ``wall_point``), the per-wall stresses
        ``wall_stress`` (4,) N/m, ``wall_position`` (4,) m of the inner faces,
        ``stress_contacts`` (disc-disc only) and ``stress_walls`` (from the wall
        forces and contact points) (2, 2) N/m.
        """
        m = self._measure()
        d = self._diagnostics(m)
        L0, F0 = self.L0, self.F0
        faces = d["_faces"]
        centre = np.array([faces[0] + faces[1], faces[2] + faces[3]]) / 2
        box = Box(d["_lx"] * L0, d["_ly"] * L0, periodic=(False, False))
        pos = (m["pos"] - centre) * L0
        f = m["f"] * F0
        branch = m["branch"] * L0
        length = np.linalg.norm(branch, axis=1)
        if length.size and np.any(length <= 0):
            raise SimulationError("two discs share a position")
        nrm = branch / length[:, None] if length.size else np.zeros((0, 2))
        t = np.stack([-nrm[:, 1], nrm[:, 0]], axis=1) if length.size else np.zeros((0, 2))
        fn = np.einsum("ca,ca->c", f, nrm)
        ft = np.einsum("ca,ca->c", f, t)
        mu = self.params.mu
        keep = np.hypot(fn, ft) > 0
        fn = np.maximum(fn, 0.0)
        order = np.lexsort((m["j"], m["i"]))
        order = order[keep[order]]
        sliding = np.abs(ft) >= mu * fn * (1 - 1e-9)
        contacts = ContactSet(
            i=m["i"][order],
            j=m["j"][order],
            fn=fn[order],
            ft=ft[order],
            normal=nrm[order],
            branch=branch[order],
            point=(m["point"][order] - centre) * L0,
            overlap=m["overlap"][order] * L0,
            sliding=sliding[order],
        )
        # wall contacts: normal from disc towards the wall (the wall's outward axis)
        wp, wid = m["wall_particle"], m["wall_id"]
        wo = np.lexsort((wid, wp))
        wp, wid = wp[wo], wid[wo]
        fw = m["wall_f"][wo] * F0
        wn = np.zeros((wp.size, 2))
        for w in range(4):
            wn[wid == w, _WALL_AXIS[w]] = _WALL_SIGN[w]
        wt = np.stack([-wn[:, 1], wn[:, 0]], axis=1)
        wfn = np.einsum("ca,ca->c", fw, wn)
        wft = np.einsum("ca,ca->c", fw, wt)
        wpoint = (m["wall_point"][wo] - centre) * L0
        warm = wpoint - pos[wp]  # branch from disc centre to contact point
        s_contacts = love_weber_stress(box, contacts)
        s_wall_terms = np.einsum("ca,cb->ab", fw, warm) / box.area
        stress = s_contacts + s_wall_terms
        # boundary form: sigma = -(1/A) sum over wall contacts of F(wall on disc) x_c
        s_walls = np.einsum("ca,cb->ab", fw, wpoint) / box.area
        wall_stress = d["_wall_stress"] * self.S0
        diag = _public(self._last_diag) if self._last_diag.get("step") == self._step else _public(d)
        diag.update({k: v for k, v in _public(d).items() if k not in diag})
        diag["lw_wall_mismatch"] = float(
            max(abs(stress[0, 0] - diag["wall_sxx"]), abs(stress[1, 1] - diag["wall_syy"]))
            / max(0.5 * (diag["wall_sxx"] + diag["wall_syy"]), 1e-300)
        )
        if self._indet is not None:
            diag.update(self._indet.diagnostics())
        tgt = self._target.matrix()
        meta = {
            "engine": self.name,
            "pymunk_version": self._pm.version,
            "chipmunk_version": self._pm.chipmunk_version,
            "params": self.params.to_dict(),
            "seed": self.seed,
            "p_ref": self.S0,
            "dt": self._dt * self.T0,
            "rigid": True,
            "walls": list(WALL_NAMES),
            **self.metadata,
        }
        if getattr(self, "_criterion", None) is not None:
            meta["equilibrium"] = self._criterion.to_dict()
        return Snapshot(
            box=box,
            positions=pos,
            radii=self._radii,
            contacts=contacts,
            step=self._step,
            time=self.time,
            velocities=m["vel"] * (L0 / self.T0),
            omega=m["omega"] / self.T0,
            stress=stress,
            target_stress=tgt,
            diagnostics=diag,
            metadata=meta,
            extra={
                "wall_particle": wp.astype(np.int64),
                "wall_id": wid.astype(np.int64),
                "wall_fn": wfn,
                "wall_ft": wft,
                "wall_normal": wn,
                "wall_point": wpoint,
                "wall_stress": wall_stress,
                "wall_position": (faces - np.repeat(centre, 2)) * L0,
                "stress_contacts": s_contacts,
                "stress_walls": s_walls,
            },
        )

    # -- checkpoints ------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to resume: the pickled Chipmunk space (bodies, shapes and
        the cached contact impulses of the warm start), counters and target.

        A resumed run matches an uninterrupted one to rounding (about 1e-10 of the mean
        force), not bit for bit: Chipmunk's per-body bias velocities (its overlap
        correction carried to the next step) are opaque to Python and restart at 0.

        The space is stored as a pickle (pymunk's own format): load states only from
        files you trust.
        """
        t = self._target
        return {
            "space": np.frombuffer(pickle.dumps(self.space, protocol=4), dtype=np.uint8).copy(),
            "radii": self._radii.copy(),
            "step": self._step,
            "time": self._t_int,
            "target": np.array(
                [np.nan if t.sxx is None else t.sxx, np.nan if t.syy is None else t.syy]
            ),
            "p_ref": self.S0,
            "L0": self.L0,
            "M0": self.M0,
            "params_json": json.dumps(self.params.to_dict()),
            "meta_json": json.dumps(self.metadata),
            "seed": -1 if self.seed is None else int(self.seed),
            "n_discs": self.n,
            "indet_json": json.dumps(None if self._indet is None else self._indet.to_dict()),
            "criterion_json": json.dumps(
                None if self._criterion is None else self._criterion.to_dict()
            ),
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore a state from :meth:`state_dict` (same number of discs)."""
        if int(state["n_discs"]) != self.n:
            raise InputError(f"state has {int(state['n_discs'])} discs, engine has {self.n}")
        self._restore(state)

    @classmethod
    def from_state_dict(cls, state: dict) -> PymunkEngine:
        """A new engine resumed from :meth:`state_dict`."""
        _pymunk()
        eng = cls.__new__(cls)
        eng.n = int(state["n_discs"])
        eng._restore(state)
        return eng

    def _restore(self, state: dict) -> None:
        self._pm = _pymunk()
        params = PymunkParams(**json.loads(str(state["params_json"])))
        space = pickle.loads(np.asarray(state["space"], dtype=np.uint8).tobytes())
        self._radii = np.array(state["radii"], dtype=np.float64)
        self.L0, self.M0, self.S0 = (float(state[k]) for k in ("L0", "M0", "p_ref"))
        self.T0 = math.sqrt(self.M0 / self.S0)
        self.F0 = self.S0 * self.L0
        # the spatial index and solver settings are not part of the pickle
        space.iterations = int(params.iterations)
        space.collision_slop = params.slop
        if params.spatial_hash:
            rmax = float(np.max(self._radii)) / self.L0
            space.use_spatial_hash(2.0 * rmax, max(1000, 4 * self.n))
        bodies = list(space.bodies)
        self.params = params
        self.seed = None if int(state["seed"]) < 0 else int(state["seed"])
        self.metadata = json.loads(str(state["meta_json"]))
        self.space = space
        self._wall_radius = 1.0
        self._attach(bodies[: self.n], bodies[self.n : self.n + 4])
        self._step = int(state["step"])
        self._t_int = float(state["time"])
        self._target = None
        self._last_diag = {}
        ind = json.loads(str(state["indet_json"])) if "indet_json" in state else None
        self._indet = None if ind is None else IndeterminacyResult(**ind)
        cr = json.loads(str(state["criterion_json"])) if "criterion_json" in state else None
        self._criterion = None if cr is None else Equilibrium(**cr)
        sxx, syy = (None if not np.isfinite(v) else float(v) for v in state["target"])
        masses = [b.mass for b in self._walls]
        self.set_target(StressTarget(sxx, syy, 0.0))
        for b, m in zip(self._walls, masses):  # as pickled (set_target uses current lengths)
            b.mass = m


# --------------------------------------------------------------------------------------
# helpers


def _mean_target(t: StressTarget) -> float:
    vals = [v for v in (t.sxx, t.syy) if v is not None]
    return float(np.mean(vals)) if vals else 1000.0


def _public(d: dict) -> dict:
    return {k: v for k, v in d.items() if not k.startswith("_")}


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    if a.size < 3 or np.std(a) == 0 or np.std(b) == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def _match_fn(n: int, *ms: dict) -> list[np.ndarray]:
    """Normal-force magnitudes of several measurements on the union of their pairs."""
    keys, vals = [], []
    for m in ms:
        k = m["i"].astype(np.int64) * n + m["j"].astype(np.int64)
        nrm = m["branch"] / np.linalg.norm(m["branch"], axis=1)[:, None]
        keys.append(k)
        vals.append(np.maximum(np.einsum("ca,ca->c", m["f"], nrm), 0.0))
    union = np.unique(np.concatenate(keys))
    out = []
    for k, v in zip(keys, vals):
        a = np.zeros(union.size)
        a[np.searchsorted(union, k)] = v
        out.append(a)
    return out


def prepare(
    n: int,
    p: float,
    *,
    params: PymunkParams | None = None,
    seed: int | None = None,
    criterion: Equilibrium | None = None,
    prep_mu: float | None = None,
    rmin: float = 0.75e-3,
    rmax: float = 1.2e-3,
    weighting: str = "r3",
    packing_fraction: float = 0.35,
    aspect: float = 1.0,
    gas_speed: float = 0.0,
    progress=None,
) -> PymunkEngine:
    """Random gas compressed by the walls to a static packing at pressure ``p``.

    Parameters
    ----------
    n : int
        Number of discs.
    p : float, N/m
        Target wall stress on all four walls (hydrostatic).
    params : PymunkParams, optional
    seed : int, optional
        Seeds the gas (positions, radii, initial velocities).
    criterion : Equilibrium, optional
    prep_mu : float, optional
        Friction used while compressing (lower gives a denser packing); the final
        relaxation uses ``params.mu``.
    rmin, rmax, weighting, packing_fraction, aspect
        See :func:`random_gas`.
    gas_speed : float
        Initial rms disc speed, mean diameters per ``tau``.
    progress : callable, optional
        Called with the diagnostics at every equilibrium check.

    Returns
    -------
    PymunkEngine
        At static equilibrium under ``p``; its last relax diagnostics are in
        ``engine.snapshot().diagnostics``.
    """
    if not (np.isfinite(p) and p > 0):
        raise InputError(f"p must be a stress > 0 N/m, got {p!r}")
    params = params or PymunkParams()
    crit = criterion or Equilibrium()
    target = StressTarget.hydrostatic(float(p))
    eng = PymunkEngine.from_gas(
        n,
        params=params,
        rmin=rmin,
        rmax=rmax,
        weighting=weighting,
        packing_fraction=packing_fraction,
        aspect=aspect,
        target=target,
        seed=seed,
        gas_speed=gas_speed,
    )
    if prep_mu is not None and prep_mu != params.mu:
        eng.set_friction(prep_mu, min(params.wall_mu, prep_mu) if prep_mu > 0 else 0.0)
        saved = eng.params.indeterminacy
        eng.params = replace(eng.params, indeterminacy=False)
        eng.relax(
            replace(
                crit,
                unbalanced_ratio=max(crit.unbalanced_ratio, 1e-3),
                stress_tolerance=max(crit.stress_tolerance, 1e-2),
            ),
            progress,
        )
        eng.set_friction(params.mu, params.wall_mu)
        eng.params = replace(eng.params, indeterminacy=saved)
    eng.relax(crit, progress)
    return eng


def preset_params(cfg: dict) -> PymunkParams:
    """PymunkParams from a :mod:`sims.presets` configuration.

    Keys of ``cfg["params"]`` that are PymunkParams fields are used (``mu`` among
    them); the elastic DEM keys (``E``, ``kt_ratio``) have no meaning for rigid
    discs and are ignored.
    """
    names = set(PymunkParams.__dataclass_fields__)
    kw = {k: v for k, v in dict(cfg.get("params", {})).items() if k in names}
    try:
        return PymunkParams(**kw)
    except TypeError as exc:  # pragma: no cover - names are filtered above
        raise InputError(f"bad pymunk parameters: {exc}") from None


def make_preset_engine(cfg: dict, seed: int) -> PymunkEngine:
    """The pymunk engine holding the initial gas of a :mod:`sims.presets` configuration."""
    g = cfg["grading"]
    eng = PymunkEngine.from_gas(
        cfg["n"],
        params=preset_params(cfg),
        rmin=g["rmin"],
        rmax=g["rmax"],
        weighting=g["weighting"],
        packing_fraction=min(0.45, float(cfg.get("gas_packing_fraction", 0.35))),
        target=StressTarget.hydrostatic(float(cfg["prepare"]["pressure"])),
        seed=int(seed),
    )
    eng.metadata.update(
        {"seed": int(seed), "preset": cfg.get("name"), "grading": g, "n_particles": int(cfg["n"])}
    )
    return eng

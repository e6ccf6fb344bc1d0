"""The pymunk engine: :class:`PymunkEngine`, rigid discs in a box with four walls.

Construction of the Chipmunk space, targets and time scales, stepping, relaxation,
snapshots and checkpoints. The walls' servo (:mod:`~sims.pymunk_engine.walls`), the
reading of contact forces (:mod:`~sims.pymunk_engine.forces`) and the cold re-solves
(:mod:`~sims.pymunk_engine.indeterminacy`) are mixed in from their modules.
"""

from __future__ import annotations

import json
import math
import pickle
import time as _time
from dataclasses import replace

import numpy as np

from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot, love_weber_stress
from forcenet.errors import BlowUpError, InputError, SimulationError
from sims.base import Engine, Equilibrium, StressTarget
from sims.pymunk_engine.forces import ContactForcesMixin
from sims.pymunk_engine.gas import random_gas
from sims.pymunk_engine.indeterminacy import ForceIndeterminacyMixin, IndeterminacyResult
from sims.pymunk_engine.params import PymunkParams
from sims.pymunk_engine.walls import WALL_AXIS, WALL_CATEGORY, WALL_NAMES, WALL_SIGN, WallServoMixin

__all__ = ["PymunkEngine"]


def _pymunk():
    try:
        import pymunk
        import pymunk.batch
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("the pymunk engine needs pymunk: pip install 'forcenet[sims]'") from e
    return pymunk


class PymunkEngine(WallServoMixin, ContactForcesMixin, ForceIndeterminacyMixin, Engine):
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
            ax = WALL_AXIS[w]
            b = pm.Body(1.0, float("inf"))
            face = (lx if ax == 0 else ly) / 2 * WALL_SIGN[w]
            c = face + WALL_SIGN[w] * wr  # segment centre line, radius wr
            b.position = (c, 0.0) if ax == 0 else (0.0, c)
            a, e = ((0.0, -reach), (0.0, reach)) if ax == 0 else ((-reach, 0.0), (reach, 0.0))
            s = pm.Segment(b, a, e, wr)
            s.friction = wall_friction
            s.elasticity = 0.0
            s.filter = pm.ShapeFilter(
                categories=WALL_CATEGORY, mask=pm.ShapeFilter.ALL_MASKS() ^ WALL_CATEGORY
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

        Parameters
        ----------
        n : int
            Number of discs, >= 2.
        params : PymunkParams, optional
            Model parameters; ``None``: the defaults.
        rmin, rmax : float, m
            Bounds of the radii, ``0 < rmin <= rmax``.
        weighting : {"r3", "r2"}, default "r3"
            Mass weighting of the uniform-by-mass grading
            (:func:`sims.grading.radii_uniform_by_mass`).
        packing_fraction : float, default 0.35
            Area fraction of the gas, in (0, 0.5].
        aspect : float, default 1.0
            Width over height of the walled cell, > 0.
        target : StressTarget, optional
            Wall stress targets, N/m; ``None``: none set yet.
        seed : int, optional
            Seed of the radii, positions and velocities.
        gas_speed : float, default 0.0
            rms initial speed, mean diameters per ``tau``.

        Returns
        -------
        PymunkEngine
            The engine, discs inside four walls.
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
        """Set wall stress targets (N/m); ``sxy`` must be 0 or None (flat walls).

        Parameters
        ----------
        target : StressTarget
            Wall stresses ``sxx``, ``syy``, N/m (``None``: that wall pair held fixed).

        Raises
        ------
        forcenet.errors.InputError
            When ``target`` is not a :class:`StressTarget` or has a shear component.
        """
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
            ax = WALL_AXIS[w]
            length = self._wall_length(w)
            if self._sig[ax] is None:
                self._walls[w].mass = 1e12 * length
            else:
                self._walls[w].mass = p.wall_mass * length

    @property
    def target(self) -> StressTarget:
        """The current wall stress targets, N/m."""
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

        Parameters
        ----------
        **kw
            Fields of :class:`PymunkParams` and their new values (units as there).

        Raises
        ------
        forcenet.errors.InputError
            When a name is not a field, or is ``density``, ``inertia`` or
            ``spatial_hash``.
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
        """Change the friction coefficients (e.g. a reduced preparation friction).

        Parameters
        ----------
        mu : float
            Disc-disc friction coefficient, >= 0.
        wall_mu : float, optional
            Disc-wall friction coefficient; ``None``: unchanged.
        """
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
        """Advance ``n`` time steps.

        Parameters
        ----------
        n : int, default 1
            Number of time steps, >= 0.
        """
        space = self.space
        dt = self._dt
        for _ in range(int(n)):
            self._servo_walls()
            space.step(dt)
        self._step += int(n)
        self._t_int += int(n) * dt
        self._indet = None

    # -- relax ------------------------------------------------------------------------------
    def relax(self, criterion: Equilibrium | None = None, progress=None) -> dict:
        """Step until ``criterion`` holds (and kinetic energy is below ``ke_tolerance``).

        Returns the diagnostics dict (``unbalanced_ratio``, ``stress_error``,
        ``ke_ratio``, ``steps`` of this relaxation, ``wall_sxx``, ``wall_syy``, and with
        ``params.indeterminacy`` the ``indeterminacy_*`` entries). ``progress`` is
        called with the diagnostics at every check. Raises SimulationError after
        ``criterion.max_steps`` steps, BlowUpError on NaN or an overlap beyond a
        tenth of a mean diameter.

        Parameters
        ----------
        criterion : Equilibrium, optional
            When the state counts as static equilibrium; ``None``: ``Equilibrium()``.
        progress : callable, optional
            Called with the diagnostics dict at every check.

        Returns
        -------
        dict
            The diagnostics of the relaxed state (stresses in N/m).

        Raises
        ------
        forcenet.errors.InputError
            When ``criterion`` is not an :class:`Equilibrium`.
        forcenet.errors.BlowUpError
            On non-finite positions or an overlap beyond a tenth of a mean diameter.
        forcenet.errors.SimulationError
            When no equilibrium is reached within ``criterion.max_steps`` steps.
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

    # -- from a snapshot ------------------------------------------------------------------
    @classmethod
    def from_snapshot(cls, snapshot: Snapshot, params: PymunkParams | None = None):
        """An engine at a (walled) snapshot's geometry, at rest, with its target stress.

        The warm-start history of the run that made the snapshot is not in the file:
        forces are re-solved from scratch by the first steps.

        Parameters
        ----------
        snapshot : Snapshot
            A walled frame (positions and radii in m; its target stress, else its
            pressure, N/m, becomes the target).
        params : PymunkParams, optional
            Model parameters; ``None``: those recorded in the snapshot's metadata.

        Returns
        -------
        PymunkEngine
            The engine, discs at rest.

        Raises
        ------
        forcenet.errors.InputError
            When ``snapshot`` is not a forcenet Snapshot.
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

        Returns
        -------
        Snapshot
            The frame, with diagnostics and metadata.
        """
        m = self._measure()
        d = self._diagnostics(m)
        L0 = self.L0
        faces = d["_faces"]
        centre = np.array([faces[0] + faces[1], faces[2] + faces[3]]) / 2
        box = Box(d["_lx"] * L0, d["_ly"] * L0, periodic=(False, False))
        pos = (m["pos"] - centre) * L0
        contacts = self._disc_contacts(m, centre)
        wall = self._wall_contacts(m, centre, pos)
        s_contacts = love_weber_stress(box, contacts)
        s_wall_terms = vec2.outer_sum(wall["f"], wall["arm"]) / box.area
        stress = s_contacts + s_wall_terms
        # boundary form: sigma = -(1/A) sum over wall contacts of F(wall on disc) x_c
        s_walls = vec2.outer_sum(wall["f"], wall["point"]) / box.area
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
            target_stress=self._target.matrix(),
            diagnostics=self._snapshot_diagnostics(d, stress),
            metadata=self._snapshot_metadata(),
            extra={
                "wall_particle": wall["particle"].astype(np.int64),
                "wall_id": wall["id"].astype(np.int64),
                "wall_fn": wall["fn"],
                "wall_ft": wall["ft"],
                "wall_normal": wall["normal"],
                "wall_point": wall["point"],
                "wall_stress": d["_wall_stress"] * self.S0,
                "wall_position": (faces - np.repeat(centre, 2)) * L0,
                "stress_contacts": s_contacts,
                "stress_walls": s_walls,
            },
        )

    def _disc_contacts(self, m: dict, centre: np.ndarray) -> ContactSet:
        """The disc-disc contacts of a measurement (SI, centred), ordered by (i, j)."""
        L0, F0 = self.L0, self.F0
        f = m["f"] * F0
        branch = m["branch"] * L0
        length = vec2.norm(branch)
        if length.size and np.any(length <= 0):
            raise SimulationError("two discs share a position")
        nrm = branch / length[:, None] if length.size else np.zeros((0, 2))
        t = np.stack([-nrm[:, 1], nrm[:, 0]], axis=1) if length.size else np.zeros((0, 2))
        fn = vec2.row_dot(f, nrm)
        ft = vec2.row_dot(f, t)
        mu = self.params.mu
        keep = (fn != 0) | (ft != 0)
        fn = np.maximum(fn, 0.0)
        order = np.lexsort((m["j"], m["i"]))
        order = order[keep[order]]
        sliding = np.abs(ft) >= mu * fn * (1 - 1e-9)
        return ContactSet(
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

    def _wall_contacts(self, m: dict, centre: np.ndarray, pos: np.ndarray) -> dict:
        """The disc-wall contacts of a measurement (SI, centred), ordered by (disc, wall).

        Keys ``particle``, ``id``, ``f`` (force on the disc), ``normal`` (from the disc
        towards the wall: the wall's outward axis), ``fn``, ``ft``, ``point`` and ``arm``
        (branch from the disc centre to the contact point).
        """
        wp, wid = m["wall_particle"], m["wall_id"]
        wo = np.lexsort((wid, wp))
        wp, wid = wp[wo], wid[wo]
        fw = m["wall_f"][wo] * self.F0
        wn = np.zeros((wp.size, 2))
        for w in range(4):
            wn[wid == w, WALL_AXIS[w]] = WALL_SIGN[w]
        wt = np.stack([-wn[:, 1], wn[:, 0]], axis=1)
        wpoint = (m["wall_point"][wo] - centre) * self.L0
        return {
            "particle": wp,
            "id": wid,
            "f": fw,
            "normal": wn,
            "fn": vec2.row_dot(fw, wn),
            "ft": vec2.row_dot(fw, wt),
            "point": wpoint,
            "arm": wpoint - pos[wp],
        }

    def _snapshot_diagnostics(self, d: dict, stress: np.ndarray) -> dict:
        """A snapshot's diagnostics: the last relaxation's (if at this step), then ``d``'s."""
        diag = _public(self._last_diag) if self._last_diag.get("step") == self._step else _public(d)
        diag.update({k: v for k, v in _public(d).items() if k not in diag})
        diag["lw_wall_mismatch"] = float(
            max(abs(stress[0, 0] - diag["wall_sxx"]), abs(stress[1, 1] - diag["wall_syy"]))
            / max(0.5 * (diag["wall_sxx"] + diag["wall_syy"]), 1e-300)
        )
        if self._indet is not None:
            diag.update(self._indet.diagnostics())
        return diag

    def _snapshot_metadata(self) -> dict:
        """A snapshot's metadata: engine, versions, parameters, units, then ``metadata``."""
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
        return meta

    # -- checkpoints ------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to resume: the pickled Chipmunk space (bodies, shapes and
        the cached contact impulses of the warm start), counters and target.

        A resumed run matches an uninterrupted one to rounding (about 1e-10 of the mean
        force), not bit for bit: Chipmunk's per-body bias velocities (its overlap
        correction carried to the next step) are opaque to Python and restart at 0.

        The space is stored as a pickle (pymunk's own format): load states only from
        files you trust.

        Returns
        -------
        dict
            ``space`` (pickled, uint8 array), ``radii``, ``step``, ``time``, ``target``
            (N/m, NaN: wall pair held fixed), scales ``p_ref``, ``L0``, ``M0``, and the
            parameters, metadata, seed and criterion.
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
        """Restore a state from :meth:`state_dict` (same number of discs).

        Parameters
        ----------
        state : dict
            What :meth:`state_dict` returned (trusted input: it holds a pickle).

        Raises
        ------
        forcenet.errors.InputError
            When ``state`` holds another number of discs than the engine.
        """
        if int(state["n_discs"]) != self.n:
            raise InputError(f"state has {int(state['n_discs'])} discs, engine has {self.n}")
        self._restore(state)

    @classmethod
    def from_state_dict(cls, state: dict) -> PymunkEngine:
        """A new engine resumed from :meth:`state_dict`.

        Parameters
        ----------
        state : dict
            What :meth:`state_dict` returned (trusted input: it holds a pickle).

        Returns
        -------
        PymunkEngine
            The engine, in the saved state.
        """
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

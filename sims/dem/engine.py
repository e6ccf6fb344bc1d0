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

All heavy work happens in :mod:`sims.dem.kernels`. The parameters are
:class:`~sims.dem.params.DEMParams`; the snapshot conversions live in
:mod:`sims.dem._snapshot_export` and :mod:`sims.dem._snapshot_import`.
"""

from __future__ import annotations

import json
import time as _time

import numpy as np

from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.errors import BlowUpError, InputError, SimulationError
from sims.base import Engine, Equilibrium, StressTarget
from sims.dem._kernel_loader import _kernels
from sims.dem._snapshot_export import _SnapshotExport
from sims.dem._snapshot_import import _SnapshotImport
from sims.dem.gas import make_gas
from sims.dem.params import ENGINE_NAME, DEMParams
from sims.dem.threads import ThreadPolicy

__all__ = ["DEMEngine", "DEMParams", "make_gas"]

# Hertz-Mindlin: smallest overlap ratio (overlap / smaller radius) the time step is
# chosen for; contacts closing from zero overlap would otherwise allow any step
_OV_DT_FLOOR = 1e-3


class DEMEngine(_SnapshotExport, _SnapshotImport, Engine):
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
            # r * r * r, not r**3: numpy's power rounds differently on AVX-512
            m = p.density * 4.0 / 3.0 * np.pi * (r * r * r)
            inertia = 0.4 * m * (r * r)
        else:
            m = p.density * np.pi * (r * r)
            inertia = 0.5 * m * (r * r)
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

        Parameters
        ----------
        **kw
            Fields of :class:`~sims.dem.params.DEMParams` and their new values (SI
            units, as there).

        Raises
        ------
        forcenet.errors.InputError
            When ``contact_law`` would change, or :meth:`DEMParams.replace` refuses a
            value.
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
        import numba

        k = _kernels()
        m = self.pi.shape[0]
        self.iptr, self.jptr, self.jpair = k.build_incidence(self.n, self.pi, self.pj)
        self._pair_tables()
        self._cb = np.zeros((2 * m, 3))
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
        self._ps = np.zeros((self.n, k.N_PS))
        self._wbuf = np.zeros((numba.config.NUMBA_NUM_THREADS, k.NW, k.B))

    def _after_pairs_masses(self):
        mi = self.mass[self.pi]
        mj = self.mass[self.pj]
        self.meff = mi * mj / (mi + mj)  # the diagnostic kernel's (the step computes it)

    def _pair_tables(self):
        """Per-pair tables of the time-step kernel (pair ends, force rows, image)."""
        k = _kernels()
        self._pk, self._pb, self._rptr, ok = k.build_pair_tables(
            self.pi, self.pj, self.img, self.iptr, self.jptr, self.jpair
        )
        if not ok:
            raise SimulationError(
                f"periodic image beyond +-127 cells (max |image| {np.abs(self.img).max()}): "
                "the cell is far too small or too sheared for its particles"
            )

    # -- Engine interface ------------------------------------------------------------------
    @property
    def box(self) -> Box:
        """The current cell: lengths Lx, Ly (m), tilt and periodic axes."""
        h = self.h
        return Box(h[0, 0], h[1, 1], h[0, 1] / h[1, 1], tuple(bool(p) for p in self.per))

    @property
    def step(self) -> int:
        """Number of time steps integrated since the engine was built."""
        return int(self.stats[_kernels().S_STEPS])

    @property
    def time(self) -> float:
        """Simulated time since the engine was built, s."""
        return float(self.stats[_kernels().S_TIME])

    def set_target(self, target: StressTarget, strain_rate=(0.0, 0.0, 0.0)) -> None:
        """Servo the cell towards ``target``; ``None`` components follow ``strain_rate``.

        Parameters
        ----------
        target : StressTarget
            N/m, compression positive.
        strain_rate : 3 floats, 1/s
            Velocity-gradient components (xx, yy, xy) of the strain-controlled ones.

        Raises
        ------
        forcenet.errors.InputError
            When ``target`` is not a :class:`StressTarget`, or a walled cell is given a
            shear target or shear rate.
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
            k.PairList(self._rptr, self._pk, self._pb, self._cb, self.spring, self.pos0),
            k.Walls(self.per, self.sw, self.wfn, self.wft, self.wf),
            k.Control(self.prm, self.mode, self.target, self.rate, self.fire),
            self.stats,
            k.Scratch(
                self.force,
                self.torque,
                self._part8,
                self._part5,
                self._part2,
                self._partw,
                self._ps,
                self._wbuf,
            ),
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
        """Integrate ``nsteps`` time steps with the current targets.

        Parameters
        ----------
        nsteps : int
            Number of time steps, >= 0.

        Raises
        ------
        forcenet.errors.InputError
            When ``nsteps`` is not an integer >= 0.
        """
        if int(nsteps) != nsteps or nsteps < 0:
            raise InputError(f"nsteps must be an integer >= 0, got {nsteps!r}")
        self._advance(int(nsteps))

    def _evaluate(self):
        """Forces at the current state, without changing it (what the next step uses)."""
        k = _kernels()
        s = self._scratch
        spring_tmp = np.empty_like(self.spring)
        k.pair_forces(  # the law of self.prm[P_LAW]
            k.PairForces(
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
                self.prm,
                *s,
                self._part8,
                self.fire[k.F_DT],
            )
        )
        force = np.zeros((self.n, 2))
        torque = np.zeros(self.n)
        self._sw_tmp = self.sw.copy()
        self._wall_sig = np.zeros(3)
        self._wall_ovmax = 0.0
        if self.has_walls:
            k.wall_forces(
                k.WallContacts(
                    self.pos,
                    self.vel,
                    self.omega,
                    self.radii,
                    self.h,
                    self.L,
                    self.per,
                    self.sw,
                    self._sw_tmp,
                    self.prm,
                    self.wfn,
                    self.wft,
                    self.wf,
                    self._partw,
                    self.fire[k.F_DT],
                )
            )
            pw = self._partw
            self._wall_sig = pw[:, k.CW_SXX : k.CW_SXY + 1].sum(axis=0)  # xx, yy, xy
            self._wall_ovmax = float(pw[:, k.CW_OVMAX].max())
        else:
            self.wf[:] = 0.0
        k.gather(self.iptr, self.jptr, self.jpair, s[2], s[3], s[4], s[5], self.wf, force, torque)
        return spring_tmp, force, torque

    @property
    def has_walls(self) -> bool:
        """Whether the cell has walls (an axis that is not periodic)."""
        return not bool(self.per.all())

    def diagnostics(self) -> dict:
        """Equilibrium diagnostics of the current state (see :class:`Equilibrium`).

        Returns
        -------
        dict
            ``unbalanced_ratio`` (mean net force / mean contact force), ``stress_error``
            (relative to the target pressure), ``sigma_xx``, ``sigma_yy``, ``sigma_xy``
            (N/m), ``contacts``, ``kinetic_energy``, ``max_overlap_ratio``,
            ``wall_contacts`` and ``steps``.
        """
        k = _kernels()
        spring_tmp, force, torque = self._evaluate()
        s = self._scratch
        part = self._part8
        area = self.h[0, 0] * self.h[1, 1]
        pair_sig = [part[:, k.C_SXX].sum(), part[:, k.C_SYY].sum(), part[:, k.C_SXY].sum()]
        sig = (np.array(pair_sig) + self._wall_sig) / area
        fmag = vec2.hypot(s[2], s[3])
        incontact = self._in_contact()
        wmag = vec2.hypot(self.wfn, self.wft)[self.wfn > 0]
        nc = int(incontact.sum())
        nall = nc + wmag.size
        mean_f = float((fmag[incontact].sum() + wmag.sum()) / nall) if nall else 0.0
        mean_net = float(vec2.norm(force).mean())
        ratio = mean_net / mean_f if mean_f > 0 else float("inf")
        err = 0.0
        if self._target is not None:
            tg = self.target
            ctl = self.mode == 1
            normals = [tg[a] for a in (0, 1) if ctl[a]]
            pref = float(np.mean(normals)) if normals else max(0.5 * (sig[0] + sig[1]), 1e-300)
            if np.any(ctl):
                err = float(np.max(np.abs(sig[ctl] - tg[ctl])) / pref)
        ke = 0.5 * float(np.sum(self.mass[:, None] * (self.vel * self.vel)))
        return {
            "unbalanced_ratio": ratio,
            "stress_error": err,
            "sigma_xx": float(sig[0]),
            "sigma_yy": float(sig[1]),
            "sigma_xy": float(sig[2]),
            "contacts": nc,
            "kinetic_energy": ke,
            "max_overlap_ratio": max(float(part[:, k.C_OVMAX].max()), self._wall_ovmax),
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
        return vec2.row_dot(d, d) < rs * rs

    def relax(
        self, criterion: Equilibrium | None = None, progress=None, *, resume_start=None
    ) -> dict:
        """Integrate until ``criterion`` holds; return the diagnostics.

        ``progress``, if given, is called with the diagnostics dict at every check.
        ``resume_start`` continues a relaxation that began at that step and was saved
        (``state_dict``) at one of its checks: the check is repeated first, and the
        steps that follow are the ones the uninterrupted relaxation would take.
        Raises SimulationError when ``criterion.max_steps`` is exceeded.

        Parameters
        ----------
        criterion : Equilibrium, optional
            When the state counts as static equilibrium; ``None``: ``Equilibrium()``.
        progress : callable, optional
            Called with the diagnostics dict at every check.
        resume_start : int, optional
            Step at which the resumed relaxation began.

        Returns
        -------
        dict
            :meth:`diagnostics` of the relaxed state, with ``relax_steps`` and
            ``criterion`` (:meth:`Equilibrium.to_dict`).

        Raises
        ------
        forcenet.errors.SimulationError
            When no target is set, or no equilibrium is reached within
            ``criterion.max_steps`` steps.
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
        """Every array and scalar needed to continue bit-for-bit.

        Returns
        -------
        dict
            Copies of the state arrays, and ``params_json``, ``meta_json``,
            ``diag_json``, ``target_json`` (JSON text); ``ov_dt`` for Hertz-Mindlin.
        """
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
        """Restore a state produced by :meth:`state_dict`.

        Parameters
        ----------
        state : dict
            Arrays and scalars as :meth:`state_dict` returns them.

        Raises
        ------
        forcenet.errors.InputError
            When ``state`` holds another number of particles than the engine.
        """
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
        """Build an engine from a :meth:`state_dict` (a checkpoint) and restore it.

        Parameters
        ----------
        state : dict
            Arrays and scalars as :meth:`state_dict` returns them.
        threads : int, default 1
            Worker threads of the new engine (results do not depend on it).

        Returns
        -------
        DEMEngine
            The engine, in the saved state.
        """
        params = DEMParams(**json.loads(str(state["params_json"])))
        h = np.array(state["h"])
        per = tuple(bool(p) for p in np.asarray(state.get("per", (1, 1))))
        box = Box(h[0, 0], h[1, 1], h[0, 1] / h[1, 1], per)
        eng = cls(np.array(state["pos"]), np.array(state["radii"]), box, params, threads=threads)
        eng.load_state_dict(state)
        return eng

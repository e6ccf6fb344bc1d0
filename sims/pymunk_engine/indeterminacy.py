"""The force-indeterminacy diagnostic of the rigid pymunk engine.

A rigid frictional packing is hyperstatic, so the solver's force set depends on its
history. :class:`ForceIndeterminacyMixin` holds the methods of
:class:`~sims.pymunk_engine.engine.PymunkEngine` that re-solve the frozen geometry
from cold impulses (:meth:`resolve`, :meth:`indeterminacy`);
:class:`IndeterminacyResult` compares the force sets.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.core.snapshot import Snapshot
from forcenet.errors import SimulationError
from sims.base import Equilibrium

__all__ = ["IndeterminacyResult"]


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
        """One line: the correlations, the solver noise and the smallest usable dp/p.

        Returns
        -------
        str
            The line.
        """
        return (
            f"force indeterminacy (rigid pymunk solve, {self.n_contacts} contacts): "
            f"r(warm, cold) = {self.r_cold:.4f}, r(cold {self.iterations} it, cold "
            f"{self.iterations_alt} it) = {self.r_iterations:.4f}; solver noise / force "
            f"spread = {self.noise:.4g}, so a growth test needs dp/p >> {self.eps_equal:.3g}"
            f" (at dp/p = {self.eps_signal:g} the best r is {self.r_signal:.3f})"
        )

    def to_dict(self) -> dict:
        """The result as a plain dict.

        Returns
        -------
        dict
            Field name -> value, JSON-serialisable.
        """
        return asdict(self)

    def diagnostics(self) -> dict:
        """Flat ``indeterminacy_*`` entries for a Snapshot's diagnostics.

        Returns
        -------
        dict
            ``indeterminacy_<field>`` -> value, one per field.
        """
        return {f"indeterminacy_{k}": v for k, v in self.to_dict().items()}


class ForceIndeterminacyMixin:
    """Re-solves of the frozen geometry (mixed into PymunkEngine)."""

    def _frozen_solve(self, iterations: int, criterion: Equilibrium, max_steps: int):
        """Re-solve the current geometry from cold impulses.

        Returns the measurement dict, its diagnostics, the number of frozen steps and
        the engine clone holding the re-solved state."""
        pm = self._pm
        pb = pm.batch
        pos, _, _ = self._bodies_int()
        faces = self._wall_face_positions()
        rad_int = self._radii / self.L0
        # a bare instance of the engine class this mixin is part of (PymunkEngine)
        clone = type(self).__new__(type(self))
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


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    if a.size < 3 or np.std(a) == 0 or np.std(b) == 0:
        return float("nan")
    # written out (np.corrcoef goes to BLAS, whose rounding depends on the CPU)
    da, db = a - a.mean(), b - b.mean()
    return float(np.sum(da * db) / np.sqrt(np.sum(da * da) * np.sum(db * db)))


def _match_fn(n: int, *ms: dict) -> list[np.ndarray]:
    """Normal-force magnitudes of several measurements on the union of their pairs."""
    keys, vals = [], []
    for m in ms:
        k = m["i"].astype(np.int64) * n + m["j"].astype(np.int64)
        nrm = m["branch"] / vec2.norm(m["branch"])[:, None]
        keys.append(k)
        vals.append(np.maximum(vec2.row_dot(m["f"], nrm), 0.0))
    union = np.unique(np.concatenate(keys))
    out = []
    for k, v in zip(keys, vals):
        a = np.zeros(union.size)
        a[np.searchsorted(union, k)] = v
        out.append(a)
    return out

"""Contact forces of the pymunk engine, read for all arbiters at once with pymunk.batch.

:class:`ContactForcesMixin` holds the methods of
:class:`~sims.pymunk_engine.engine.PymunkEngine` that read the bodies and arbiters
(internal units), split the contacts into disc-disc (``i < j``) and disc-wall ones,
and compute the equilibrium diagnostics: unbalanced-force ratio, wall stresses and
their error, and the Love-Weber stress including the wall contacts.
"""

from __future__ import annotations

import numpy as np

from forcenet.core import vec2
from forcenet.errors import SimulationError
from sims.pymunk_engine.walls import WALL_AXIS, WALL_SIGN


class ContactForcesMixin:
    """Reading bodies, contacts and diagnostics (mixed into PymunkEngine)."""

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
        """Raw contacts of the last step (internal units), ordered by (a, b).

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
        # Chipmunk lists its cached arbiters in hash-set order, keyed by the shapes' memory
        # addresses, which changes from run to run: sort them by body pair (unique per
        # arbiter) so that every sum over contacts (wall stresses, unbalanced ratio,
        # Love-Weber stress) is taken in the same order in every run.
        ok = np.flatnonzero(count >= 1)
        ok = ok[np.lexsort((b[ok], a[ok]))]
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
        fmag = np.concatenate([vec2.norm(m["f"]), vec2.norm(m["wall_f"])])
        mean_f = float(fmag.mean()) if fmag.size else 0.0
        unbalanced = float(vec2.norm(net).mean() / mean_f) if mean_f > 0 else np.inf
        # wall normal forces (outward along each wall's axis)
        wall_force = np.zeros(4)
        for w in range(4):
            sel = m["wall_id"] == w
            wall_force[w] = WALL_SIGN[w] * m["wall_f"][sel, WALL_AXIS[w]].sum()
        wall_stress = wall_force / np.array([ly, ly, lx, lx])
        sig_t = self._sig
        p_t = (
            np.mean([s for s in sig_t if s is not None])
            if any(s is not None for s in sig_t)
            else float(np.mean(wall_stress))
        )
        errs = []
        for w in range(4):
            s = sig_t[WALL_AXIS[w]]
            if s is not None:
                errs.append(abs(wall_stress[w] - s) / p_t)
        stress_error = float(max(errs)) if errs else 0.0
        # Love-Weber stress including the wall contacts (branch: centre -> contact point)
        area = lx * ly
        lw = vec2.outer_sum(m["f"], m["branch"])
        if m["wall_f"].size:
            lw = lw + vec2.outer_sum(m["wall_f"], m["wall_point"] - m["pos"][m["wall_particle"]])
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

"""The DEM engine's state as a forcenet Snapshot (mixin of :class:`~sims.dem.engine.DEMEngine`).

Contacts in the caller's particle order with ``i < j``, positions wrapped into the
primary cell, wall contacts as extras, the stress of a walled cell, and the metadata
(engine, parameters, time step, equilibrium criterion).
"""

from __future__ import annotations

import numpy as np

from forcenet.core import vec2
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot
from sims.dem.params import ENGINE_NAME


class _SnapshotExport:
    """``snapshot()`` of :class:`~sims.dem.engine.DEMEngine`."""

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
        dist = vec2.norm(d)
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
                vec2.outer_sum(f, d)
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

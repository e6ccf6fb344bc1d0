"""An engine holding the state of any static packing (mixin of :class:`~sims.dem.engine.DEMEngine`).

``from_snapshot()`` continues a packing made elsewhere (another code's file read by
:mod:`forcenet.io`, or forcenet's own frame) with the pieces of :mod:`sims.dem.restart`.
"""

from __future__ import annotations

from typing import Self

import numpy as np

from forcenet.core.snapshot import Snapshot
from forcenet.errors import InputError
from sims.dem._kernel_loader import _kernels
from sims.dem.params import ENGINE_NAME, DEMParams
from sims.dem.restart import contact_keys, params_for, refine_positions, spring_elongations


class _SnapshotImport:
    """``from_snapshot()`` of :class:`~sims.dem.engine.DEMEngine`."""

    @classmethod
    def from_snapshot(
        cls,
        snapshot: Snapshot,
        params: DEMParams | dict | None = None,
        *,
        threads: int = 1,
        metadata: dict | None = None,
        refine: bool = True,
    ) -> Self:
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
            No ``E``, a walled cell, two contacts on one pair of particles, or (with
            ``refine``) forces that no centres in the cell give with these parameters
            (e.g. a linear-law packing continued with ``contact_law="hertz_mindlin"``).

        Examples
        --------
        >>> from forcenet.core.box import Box
        >>> from sims.dem.engine import DEMEngine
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
                _check_refined(snapshot, prm, info_r)  # extra pairs kept apart cannot help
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


#: Largest overlap error the refined centres may leave, over the median overlap the
#: contact law asks for; a solved system leaves ~1e-9, a law or modulus that does not
#: fit the packing leaves far more than one overlap (the lsqr step then diverges).
_REFINE_LIMIT = 0.5


def _check_refined(snapshot: Snapshot, prm: DEMParams, info: dict) -> None:
    """InputError if no centres in the cell give the packing's forces with ``prm``."""
    bad = info.get("residual_over_overlap")
    if bad is None or not bad > _REFINE_LIMIT:  # nan: no contacts to fit
        return
    stored = dict(snapshot.metadata.get("params", {}) or {})
    was = stored.get("contact_law", "linear" if "E" in stored else None)
    made = f" (the packing was made with contact_law={was}, E={stored.get('E')!r} Pa)"
    raise InputError(
        f"contact_law={prm.contact_law} with E={prm.E:g} Pa cannot reproduce the "
        f"packing's contact forces in its cell: the closest centres leave overlaps off "
        f"by {bad:.3g} times the overlap the law asks for{made if was else ''}; continue "
        "it with the law and modulus it was made with"
    )

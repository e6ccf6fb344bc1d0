"""Contact matching between two states of the same packing.

A contact's identity is the particle pair ``(i, j)`` plus the periodic image of
``j`` it goes through. The *stored* image integers are not a stable identity: when
a particle is wrapped back into the primary cell between two frames, the image
of every contact it takes part in changes by one lattice vector although nothing
happened physically. :func:`match_contacts` therefore identifies a contact by its
pair and the *branch vector*: the same physical contact has nearly the same branch
vector (in the fractional coordinates of each frame's cell, so affine cell changes
are absorbed) in both frames, whereas two contacts of the same pair through
different images differ by a whole lattice vector. A pair present in both frames
is matched when its fractional branch vectors differ by less than half a cell in
each periodic direction (``tol``).

The result lists persisting, new and lost contacts, and the persisting fractions
both ways (of the reference state's contacts and of the later state's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from forcenet._results import Result
from forcenet.core import vec2
from forcenet.core.snapshot import Snapshot
from forcenet.errors import InputError

__all__ = ["ContactMatch", "match_contacts", "check_same_system", "MAX_DISPLACEMENT"]

#: Largest median particle displacement between two frames of one packing, in mean
#: radii, after removing the affine deformation of the cell (fractional coordinates).
#: Measured on data/quick-*.gsd: at most 0.0022 between any two frames of one run
#: (first to last); 0.67 between frame 2 of quick-hydrostatic and frame 3 of
#: quick-isobaric (same seed, N and radii, different packings).
MAX_DISPLACEMENT = 0.1


def _median_displacement(a: Snapshot, b: Snapshot) -> float:
    """Median non-affine displacement from a to b (rigid translation removed), mean radii."""
    ds = b.box.fractional(b.positions) - a.box.fractional(a.positions)
    per = np.array(b.box.periodic, dtype=bool)
    ds[:, per] -= np.round(ds[:, per])  # nearest periodic image
    if len(ds):  # a rigid translation of the whole packing is no change of packing
        ds -= np.median(ds, axis=0)
        ds[:, per] -= np.round(ds[:, per])
    d = vec2.norm(b.box.cartesian(ds))
    return float(np.median(d) / np.mean(b.radii)) if len(d) else 0.0


def check_same_system(
    a: Snapshot, b: Snapshot, *, rtol: float = 1e-9, max_displacement: float | None = None
) -> None:
    """Raise InputError unless two snapshots are states of one packing.

    Same number of particles, same radii (within ``rtol``), same periodicity; when
    both record them, the same ``metadata`` ``seed``, ``preset`` and ``run_id``; and
    positions continuous: the median particle displacement between the frames
    (affine cell deformation removed) at most ``max_displacement`` mean radii
    (default :data:`MAX_DISPLACEMENT`). Frames of two different packings of the same
    particles (say frame 2 of one run and frame 3 of another written into one file)
    are refused instead of giving a meaningless growth slope.

    Parameters
    ----------
    a, b : Snapshot
        The reference and the later state.
    rtol : float, optional
        Relative tolerance of the radius comparison; default 1e-9.
    max_displacement : float, optional
        Largest median displacement accepted, in mean radii; default
        :data:`MAX_DISPLACEMENT`.

    Raises
    ------
    InputError
        Naming what differs (the metadata values, or the displacement and the bound).
    """
    for s, name in ((a, "reference"), (b, "later")):
        if not isinstance(s, Snapshot):
            raise InputError(f"{name} state must be a forcenet Snapshot, got {type(s).__name__}")
    if a.n_particles != b.n_particles:
        raise InputError(
            f"states have different particle numbers: N={a.n_particles} (reference) vs "
            f"N={b.n_particles} (later); expected two frames of one system"
        )
    if not np.allclose(a.radii, b.radii, rtol=rtol, atol=0.0):
        k = int(np.argmax(~np.isclose(a.radii, b.radii, rtol=rtol, atol=0.0)))
        raise InputError(
            f"states are from different systems: radius of particle {k} is "
            f"{a.radii[k]!r} m vs {b.radii[k]!r} m; expected identical radii"
        )
    if a.box.periodic != b.box.periodic:
        raise InputError(f"states have different periodicity {a.box.periodic} vs {b.box.periodic}")
    sa, sb = a.metadata.get("seed"), b.metadata.get("seed")
    if sa is not None and sb is not None and sa != sb:
        raise InputError(f"states are from different systems: metadata seed {sa!r} vs {sb!r}")
    for key in ("run_id", "preset"):
        ka, kb = a.metadata.get(key), b.metadata.get(key)
        if ka is not None and kb is not None and ka != kb:
            raise InputError(
                f"frames are from different runs: metadata {key} {ka!r} vs {kb!r}; "
                "expected two states of one packing"
            )
    bound = MAX_DISPLACEMENT if max_displacement is None else float(max_displacement)
    moved = _median_displacement(a, b)
    if moved > bound:
        raise InputError(
            f"frames are not continuous: the median particle moved {moved:.3g} mean radii "
            f"between them (bound {bound:g}); they are not states of one packing"
        )


def _branches(s: Snapshot) -> np.ndarray:
    """Branch vectors of s's contacts (m); recomputed where none was stored."""
    c = s.contacts
    b = np.array(c.branch)
    missing = vec2.norm(b) == 0.0
    if np.any(missing):
        d = s.positions[c.j[missing]] - s.positions[c.i[missing]]
        b[missing] = s.box.min_image(d)
    return b


@dataclass(frozen=True, eq=False)
class ContactMatch(Result):
    """Correspondence between the contacts of a reference and a later state.

    Attributes
    ----------
    ref_index, cur_index : (P,) ndarray of int64
        Persisting contacts: ``ref.contacts[ref_index[k]]`` is the same physical
        contact as ``cur.contacts[cur_index[k]]``. Sorted by ``ref_index``.
    lost : (L,) ndarray of int64
        Indices of reference contacts absent from the later state.
    new : (W,) ndarray of int64
        Indices of later contacts absent from the reference state.
    n_ref, n_cur : int
        Numbers of contacts in the two states.
    n_rewrapped : int
        Persisting contacts whose stored image integers differ between the frames
        (a particle was wrapped); they are matched through branch continuity.
    tol : float
        Largest fractional branch-vector change accepted for a match.
    """

    ref_index: np.ndarray
    cur_index: np.ndarray
    lost: np.ndarray
    new: np.ndarray
    n_ref: int
    n_cur: int
    n_rewrapped: int
    tol: float

    @property
    def n_persisting(self) -> int:
        """Number of persisting (matched) contacts ``P``."""
        return int(self.ref_index.size)

    @property
    def persisting_fraction_ref(self) -> float:
        """Share of the reference state's contacts that persist (0 if it has none)."""
        return self.n_persisting / self.n_ref if self.n_ref else 0.0

    @property
    def persisting_fraction_cur(self) -> float:
        """Share of the later state's contacts that already existed (0 if none)."""
        return self.n_persisting / self.n_cur if self.n_cur else 0.0

    @property
    def change_share(self) -> float:
        """``(lost + new) / (n_ref + n_cur)``: share of contact events that are changes."""
        tot = self.n_ref + self.n_cur
        return (self.lost.size + self.new.size) / tot if tot else 0.0

    def summary(self) -> str:
        """One line: persisting, lost and new contacts and the persisting fractions.

        Returns
        -------
        str
            The text.
        """
        return (
            f"contact matching: {self.n_persisting} persisting, {self.lost.size} lost, "
            f"{self.new.size} new; persisting fraction {100 * self.persisting_fraction_ref:.1f}% "
            f"of the {self.n_ref} reference contacts, "
            f"{100 * self.persisting_fraction_cur:.1f}% of the {self.n_cur} later ones "
            f"({self.n_rewrapped} matched across a re-wrap)"
        )

    def to_dict(self) -> dict:
        """The counts, fractions and tolerance as JSON-ready numbers (no index arrays).

        Returns
        -------
        dict
            ``n_ref``, ``n_cur``, ``n_persisting``, ``n_lost``, ``n_new``,
            ``persisting_fraction_ref``, ``persisting_fraction_cur``, ``change_share``,
            ``n_rewrapped``, ``tol``.
        """
        return {
            "n_ref": self.n_ref,
            "n_cur": self.n_cur,
            "n_persisting": self.n_persisting,
            "n_lost": int(self.lost.size),
            "n_new": int(self.new.size),
            "persisting_fraction_ref": self.persisting_fraction_ref,
            "persisting_fraction_cur": self.persisting_fraction_cur,
            "change_share": self.change_share,
            "n_rewrapped": self.n_rewrapped,
            "tol": self.tol,
        }


def match_contacts(ref: Snapshot, cur: Snapshot, *, tol: float = 0.5) -> ContactMatch:
    """Match the contacts of two states of one packing.

    Parameters
    ----------
    ref, cur : Snapshot
        Reference and later state; same particles (checked).
    tol : float, dimensionless
        A pair present in both states is the same contact when the fractional
        coordinates (each frame's own cell) of its branch vectors differ by less
        than ``tol`` on every periodic axis. The default 1/2 separates images
        unambiguously; contacts move far less than half a cell between frames.

    Returns
    -------
    ContactMatch

    Raises
    ------
    InputError
        If the two states are not of the same system (N, radii, seed).

    Examples
    --------
    >>> from forcenet.core.snapshot import Snapshot
    >>> a = Snapshot.from_arrays(box=(4.0, 4.0), positions=[[0, 0], [1.9, 0], [0, 1.9]],
    ...                          radii=[1, 1, 1], pairs=[(0, 1), (0, 2)], fn=[1.0, 2.0])
    >>> b = Snapshot.from_arrays(box=(4.0, 4.0), positions=[[0, 0], [1.9, 0], [0, 1.9]],
    ...                          radii=[1, 1, 1], pairs=[(0, 1)], fn=[1.1])
    >>> m = match_contacts(a, b)
    >>> m.ref_index.tolist(), m.lost.tolist(), m.new.tolist()
    ([0], [1], [])
    >>> m.persisting_fraction_ref, m.persisting_fraction_cur
    (0.5, 1.0)
    """
    check_same_system(ref, cur)
    tol = float(tol)
    if not 0.0 < tol <= 0.5:
        raise InputError(f"tol must lie in (0, 0.5], got {tol!r}")
    n = ref.n_particles
    cr, cc = ref.contacts, cur.contacts
    mr, mc = len(cr), len(cc)
    kr = cr.i * n + cr.j
    kc = cc.i * n + cc.j
    sr = ref.box.fractional(_branches(ref))
    sc = cur.box.fractional(_branches(cur))
    per = np.array(ref.box.periodic, bool)

    order = np.argsort(kr, kind="stable")
    kr_sorted = kr[order]
    lo = np.searchsorted(kr_sorted, kc, "left")
    hi = np.searchsorted(kr_sorted, kc, "right")
    count = hi - lo
    # keys that occur more than once in either frame (pairs touching through two
    # images, only possible in tiny cells) take the slow, general path
    _, inv_c, cnt_c = np.unique(kc, return_inverse=True, return_counts=True)
    simple = (count == 1) & (cnt_c[inv_c] == 1)

    def close(a, b):
        d = np.abs(sr[a] - sc[b])
        d[:, ~per] = 0.0  # walls: no images, the pair alone is the identity
        return np.all(d < tol, axis=1)

    ref_idx, cur_idx = [], []
    cs = np.flatnonzero(simple)
    if cs.size:
        rs = order[lo[cs]]
        ok = close(rs, cs)
        ref_idx.append(rs[ok])
        cur_idx.append(cs[ok])
    used = np.zeros(mr, bool)
    if ref_idx:
        used[ref_idx[0]] = True
    for k in np.flatnonzero(~simple & (count > 0)):
        cand = order[lo[k] : hi[k]]
        cand = cand[~used[cand]]
        if not cand.size:
            continue
        d = np.abs(sr[cand] - sc[k])
        d[:, ~per] = 0.0
        dist = d.max(axis=1)
        b = int(np.argmin(dist))
        if dist[b] < tol:
            used[cand[b]] = True
            ref_idx.append(np.array([cand[b]]))
            cur_idx.append(np.array([k]))
    ri = np.concatenate(ref_idx).astype(np.int64) if ref_idx else np.zeros(0, np.int64)
    ci = np.concatenate(cur_idx).astype(np.int64) if cur_idx else np.zeros(0, np.int64)
    srt = np.argsort(ri, kind="stable")
    ri, ci = ri[srt], ci[srt]
    lost = np.setdiff1d(np.arange(mr), ri)
    new = np.setdiff1d(np.arange(mc), ci)
    rewrapped = int(np.count_nonzero(np.any(cr.image[ri] != cc.image[ci], axis=1)))
    for a in (ri, ci, lost, new):
        a.setflags(write=False)
    return ContactMatch(
        ref_index=ri,
        cur_index=ci,
        lost=lost,
        new=new,
        n_ref=mr,
        n_cur=mc,
        n_rewrapped=rewrapped,
        tol=tol,
    )

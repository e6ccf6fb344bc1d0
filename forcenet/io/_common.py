"""Pieces shared by the readers and writers of :mod:`forcenet.io` (hence the underscore).

- ``_json_default``: the ``default=`` hook of :func:`json.dumps` for the metadata,
  diagnostics and extra fields of a Snapshot (mappings, dataclasses, numpy arrays and
  scalars, sets, paths);
- ``_as_int``: a float column that must hold integers (ids, images), as int64;
- ``check_finite``, ``check_lengths``, ``check_cell``, ``check_forces``: the
  plausibility checks every importer applies before computing anything (bounds below).
"""

from __future__ import annotations

import numpy as np

from forcenet import _json
from forcenet.errors import InputError


def _json_default(obj):
    """``default=`` hook of :func:`json.dumps` for metadata: :func:`forcenet._json.default`."""
    return _json.default(obj)


def _as_int(a: np.ndarray, what: str) -> np.ndarray:
    if a.size and not np.all(a == np.round(a)):
        raise InputError(f"{what} must hold integers, got {float(a[a != np.round(a)][0])!r}")
    return a.astype(np.int64)


# -- plausibility of imported numbers ----------------------------------------------------------
#: Bounds of the importers' plausibility checks (docs/importers.md, "Checks"). A value
#: outside them is a unit mistake or a corrupt file, never a packing: no granular packing
#: is larger than 1e12 m (seven times the Earth-Sun distance) or made of grains smaller
#: than 1e-12 m, and a contact force above 1e15 N per metre of r1 + r2 would compress a
#: metre-thick disc of a thousand times diamond's Young modulus to nothing. A packing's
#: extent (or periodic cell) above 1e4 times the side of its grains' total area means a
#: solid fraction below 1e-8, i.e. a coordinate far off the others.
MAX_LENGTH = 1e12  # m
MIN_RADIUS = 1e-12  # m
MAX_FORCE_PER_LENGTH = 1e15  # N per m of r1 + r2
MAX_EXTENT_OVER_GRAINS = 1e4


def check_finite(path: str, what: str, values, label) -> None:
    """InputError naming the first non-finite entry of ``values`` (``label(k)`` says which)."""
    v = np.asarray(values, dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(v.reshape(v.shape[0], -1)).all(axis=1)) if v.size else []
    if len(bad):
        k = int(bad[0])
        raise InputError(
            f"{path}: {label(k)} has {what} = {_show(v[k])}, expected finite numbers "
            f"({len(bad)} such entr{'y' if len(bad) == 1 else 'ies'})"
        )


def _show(v) -> str:
    a = np.asarray(v, dtype=np.float64).ravel()
    return repr(float(a[0])) if a.size == 1 else "(" + ", ".join(repr(float(x)) for x in a) + ")"


def check_lengths(path: str, positions, radii, label, *, unit: str = "m", scale=1.0) -> None:
    """Refuse centres and radii (m, after ``scale``) that no packing has.

    Parameters
    ----------
    path : str
        The file, for the message.
    positions : (N, 2) array_like, in the file's unit
    radii : (N,) array_like, in the file's unit
    label : callable(k) -> str
        Names particle ``k`` in the file's terms (``"atom id 7 at step 0"``).
    unit : str
        The file's length unit, for the message.
    scale : float
        Metres per file unit.

    Raises
    ------
    InputError
        A non-finite value, a radius or coordinate outside ``MIN_RADIUS``..``MAX_LENGTH``
        m, or a particle so far from the others that the packing's extent is more than
        ``MAX_EXTENT_OVER_GRAINS`` times the side of the grains' total area.
    """
    pos = np.asarray(positions, dtype=np.float64)
    rad = np.asarray(radii, dtype=np.float64)
    check_finite(path, "centre", pos, label)
    check_finite(path, "radius", rad, label)
    if not rad.size:
        return
    s = float(scale)
    with np.errstate(over="ignore", invalid="ignore"):  # the checks below say it in words
        too = np.flatnonzero(~((rad * s >= MIN_RADIUS) & (rad * s <= MAX_LENGTH)))
        far = ~(np.abs(pos) * s <= MAX_LENGTH)
    if too.size:
        k = int(too[0])
        raise InputError(
            f"{path}: {label(k)} has radius {float(rad[k])!r} {unit} = {float(rad[k]) * s:.6g} "
            f"m; expected {MIN_RADIUS:g}..{MAX_LENGTH:g} m (is the length unit right?)"
        )
    if np.any(far):
        k = int(np.flatnonzero(far.any(axis=1))[0])
        raise InputError(
            f"{path}: {label(k)} has centre {_show(pos[k])} {unit}, beyond {MAX_LENGTH:g} m "
            "from the origin; expected the coordinates of a packing (is the length unit "
            "right?)"
        )
    grains = float(np.sqrt(np.pi * np.sum(rad * rad)))
    mid = np.median(pos, axis=0)
    off = np.max(np.abs(pos - mid), axis=1)
    k = int(np.argmax(off))
    if off[k] > MAX_EXTENT_OVER_GRAINS * grains:
        raise InputError(
            f"{path}: {label(k)} has centre {_show(pos[k])} {unit}, {off[k] / grains:.3g} "
            f"times the side of the grains' total area ({grains:.6g} {unit}) from the "
            f"others' median; expected at most {MAX_EXTENT_OVER_GRAINS:g} (a misplaced "
            "or corrupt coordinate)"
        )


def check_cell(path: str, lengths, radii, what: str, *, unit: str = "m", scale=1.0) -> None:
    """Refuse a periodic cell (side ``lengths``) far larger than its grains could fill."""
    rad = np.asarray(radii, dtype=np.float64)
    L = np.asarray(lengths, dtype=np.float64)
    if not rad.size or not np.all(np.isfinite(L)):
        return
    grains = float(np.sqrt(np.pi * np.sum(rad * rad)))
    big = float(np.max(L))
    with np.errstate(over="ignore"):
        huge = big * float(scale) > MAX_LENGTH
    if huge or big > MAX_EXTENT_OVER_GRAINS * grains:
        raise InputError(
            f"{path}: {what} {' x '.join(f'{x:.6g}' for x in L)} {unit} is "
            f"{big / grains:.3g} times the side of its grains' total area ({grains:.6g} "
            f"{unit}); expected the cell that holds the packing (at most "
            f"{MAX_EXTENT_OVER_GRAINS:g} times, and {MAX_LENGTH:g} m)"
        )


def check_forces(path: str, what: str, force, rsum, label) -> None:
    """Refuse a contact force (N) that is not finite or above ``MAX_FORCE_PER_LENGTH``
    per metre of the contact's ``r1 + r2`` (``rsum``, m); ``label(k)`` names contact k."""
    f = np.asarray(force, dtype=np.float64)
    check_finite(path, what, f, label)
    if not f.size:
        return
    limit = MAX_FORCE_PER_LENGTH * np.asarray(rsum, dtype=np.float64)
    over = np.flatnonzero(np.abs(f) > limit)
    if over.size:
        k = int(over[0])
        raise InputError(
            f"{path}: {label(k)} has {what} {float(f[k])!r} N, above {MAX_FORCE_PER_LENGTH:g} "
            f"N per m of r1 + r2 ({float(limit[k]):.3g} N); not a contact force (is the "
            "force unit right?)"
        )


def check_snapshot(snapshot, where: str) -> None:
    """Refuse a state whose numbers no packing has, with the importers' bounds.

    Centres, radii and contact forces are checked before any analysis computes with
    them (a 1e300 N force makes sums overflow to inf or nan).

    Parameters
    ----------
    snapshot : Snapshot
        The state: centres and radii (m), contact forces ``fn``, ``ft`` (N).
    where : str
        Named in the message (e.g. ``"run.gsd frame 3"``).

    Raises
    ------
    InputError
        A centre, radius or contact force is non-finite or beyond the bounds.
    """
    check_lengths(where, snapshot.positions, snapshot.radii, lambda q: f"particle {q}")
    c = snapshot.contacts
    if len(c):
        rsum = snapshot.radii[c.i] + snapshot.radii[c.j]
        label = lambda q: f"contact {int(c.i[q])}-{int(c.j[q])}"  # noqa: E731
        check_forces(where, "fn", c.fn, rsum, label)
        check_forces(where, "ft", c.ft, rsum, label)

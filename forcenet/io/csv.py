"""Snapshots as CSV tables: one directory per frame.

User guide with the column tables: ``docs/importers.md``.

A directory with ``particles.csv``, ``contacts.csv`` and (optionally) ``frame.json``,
the layout ``forcenet export --csv`` writes (:func:`write_csv`):

* ``particles.csv``: ``id, x, y, radius`` required (``id`` = 0..N-1 in any order),
  optional ``vx, vy, omega``;
* ``contacts.csv``: ``i, j, fn`` required, optional ``ft, nx, ny, image_x, image_y,
  branch_x, branch_y, point_x, point_y, overlap, sliding, spring`` (missing geometry
  is derived from the positions with the minimum image, as in
  :meth:`Snapshot.from_arrays`);
* ``frame.json``: ``box`` (``{"Lx", "Ly", "xy", "periodic"}``), ``step``, ``time``,
  ``stress``, ``target_stress``, ``diagnostics``, ``metadata``, ``extra``. Without
  it pass ``box=``.

Values are written with 17 significant digits, so export followed by import is exact.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import tempfile

import numpy as np

from forcenet import _json
from forcenet._safeio import dir_mode, remove_stale_temps, write_error
from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot, check_cell_holds
from forcenet.errors import FileFormatError, InputError
from forcenet.io._common import _as_int, check_cell, check_forces, check_lengths

__all__ = ["read_csv", "write_csv"]


# -- CSV ------------------------------------------------------------------------------------------
_PARTICLE_COLUMNS = ("id", "x", "y", "radius", "vx", "vy", "omega")
_CONTACT_COLUMNS = (
    "i",
    "j",
    "fn",
    "ft",
    "nx",
    "ny",
    "image_x",
    "image_y",
    "branch_x",
    "branch_y",
    "point_x",
    "point_y",
    "overlap",
    "sliding",
    "spring",
)


def _fmt(v) -> str:
    return repr(float(v))


def _json_ready(obj):
    return _json.jsonable(obj, nonfinite="keep")


def write_csv(snapshot: Snapshot, directory, *, overwrite: bool = False) -> str:
    """Write one Snapshot as ``particles.csv``, ``contacts.csv`` and ``frame.json``.

    The directory appears complete or not at all: the files are written into a
    temporary sibling directory that is then renamed.

    Parameters
    ----------
    snapshot : Snapshot
    directory : str or path-like
        Created; must not exist unless it is empty or ``overwrite`` is true.
    overwrite : bool
        Replace the three files in an existing directory.

    Returns
    -------
    str
        The directory.

    Raises
    ------
    InputError
        If ``snapshot`` is not a Snapshot.
    FileFormatError
        If ``directory`` exists and is not a directory, or is not empty and
        ``overwrite`` is false, or its parent directory does not exist.
    WriteError
        If writing fails (disk full, file-size limit, permission; the message names the
        file); the temporary directory is removed and nothing is changed.
    """
    if not isinstance(snapshot, Snapshot):
        raise InputError(f"write_csv needs a forcenet.Snapshot, got {type(snapshot).__name__}")
    directory = os.fspath(directory)
    if not directory:
        raise FileFormatError("write_csv needs a directory name, got an empty path")
    target_exists = os.path.exists(directory)
    if target_exists and not os.path.isdir(directory):
        raise FileFormatError(f"{directory}: exists and is not a directory")
    if target_exists and os.listdir(directory) and not overwrite:
        raise FileFormatError(
            f"{directory}: exists and is not empty "
            "(pass overwrite=True, or --force on the command line)"
        )
    parent = os.path.dirname(os.path.abspath(directory))
    if not os.path.isdir(parent):
        raise FileFormatError(f"{directory}: parent directory {parent} does not exist")
    s, c = snapshot, snapshot.contacts
    frame = {
        "schema": "forcenet-csv",
        "version": [1, 0],
        "box": s.box.to_dict(),
        "step": s.step,
        "time": s.time,
        "stress": s.stress.tolist(),
        "target_stress": None if s.target_stress is None else s.target_stress.tolist(),
        "diagnostics": _json_ready(s.diagnostics),
        "metadata": _json_ready(s.metadata),
        "extra": {
            k: {"dtype": v.dtype.str, "shape": list(v.shape), "data": v.ravel().tolist()}
            for k, v in s.extra.items()
        },
    }
    # staged in .<name>.<pid>.<random>.tmp beside the directory: the PID lets a later
    # run remove the folder of a killed writer (and only of a dead one)
    name = os.path.basename(directory.rstrip(os.sep)) or "csv"
    remove_stale_temps(directory)
    try:
        tmp = tempfile.mkdtemp(prefix=f".{name}.{os.getpid()}.", suffix=".tmp", dir=parent)
        os.chmod(tmp, dir_mode())  # mkdtemp gives 0o700; an output folder gets the umask's
    except OSError as exc:
        raise write_error(directory, exc) from None
    current = directory
    try:
        current = os.path.join(directory, "particles.csv")
        with open(os.path.join(tmp, "particles.csv"), "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(_PARTICLE_COLUMNS)
            for k in range(s.n_particles):
                w.writerow(
                    [k, *map(_fmt, (*s.positions[k], s.radii[k], *s.velocities[k], s.omega[k]))]
                )
        current = os.path.join(directory, "contacts.csv")
        with open(os.path.join(tmp, "contacts.csv"), "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(_CONTACT_COLUMNS)
            for k in range(len(c)):
                w.writerow(
                    [
                        int(c.i[k]),
                        int(c.j[k]),
                        _fmt(c.fn[k]),
                        _fmt(c.ft[k]),
                        _fmt(c.normal[k, 0]),
                        _fmt(c.normal[k, 1]),
                        int(c.image[k, 0]),
                        int(c.image[k, 1]),
                        _fmt(c.branch[k, 0]),
                        _fmt(c.branch[k, 1]),
                        _fmt(c.point[k, 0]),
                        _fmt(c.point[k, 1]),
                        _fmt(c.overlap[k]),
                        int(c.sliding[k]),
                        _fmt(c.spring[k]),
                    ]
                )
        current = os.path.join(directory, "frame.json")
        with open(os.path.join(tmp, "frame.json"), "w") as fh:
            json.dump(frame, fh, indent=1, allow_nan=True)
            fh.write("\n")
        current = directory
        if not target_exists:
            os.rename(tmp, directory)
        elif not os.listdir(directory):
            os.rmdir(directory)
            os.rename(tmp, directory)
        else:
            for name in ("particles.csv", "contacts.csv", "frame.json"):
                os.replace(os.path.join(tmp, name), os.path.join(directory, name))
            os.rmdir(tmp)
    except OSError as exc:  # disk full, ulimit -f, permission: one line naming the file
        shutil.rmtree(tmp, ignore_errors=True)
        raise write_error(current, exc) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return directory


def _read_table(path: str, required: tuple[str, ...]) -> dict[str, np.ndarray]:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{path}: cannot read ({exc})") from None
    rows = [r for r in rows if r and any(x.strip() for x in r)]
    if not rows:
        raise FileFormatError(
            f"{path}: empty file, expected a header row ({', '.join(required)}, ...)"
        )
    header = [h.strip() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(
            f"{path}: missing column(s) {', '.join(missing)}; header is {', '.join(header)}"
        )
    body = rows[1:]
    for lineno, r in enumerate(body, start=2):
        if len(r) != len(header):
            raise FileFormatError(f"{path}:{lineno}: {len(r)} values, header has {len(header)}")
    out = {}
    for k, name in enumerate(header):
        try:
            out[name] = np.array([float(r[k]) for r in body], dtype=np.float64)
        except ValueError:
            bad = next(i for i, r in enumerate(body) if not _is_float(r[k]))
            raise FileFormatError(
                f"{path}:{bad + 2}: column {name} has non-numeric value {body[bad][k]!r}"
            ) from None
    return out


def _is_float(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return True


def read_csv(directory, *, box=None) -> Snapshot:
    """A Snapshot from a CSV directory (layout in the module docs).

    Parameters
    ----------
    directory : str or path-like
        Holds ``particles.csv``, ``contacts.csv`` and optionally ``frame.json``.
    box : Box or (Lx, Ly) or (Lx, Ly, xy), optional
        Required when there is no ``frame.json``; overrides its box otherwise.

    Returns
    -------
    Snapshot

    Raises
    ------
    FileFormatError
        If ``directory`` is a file or does not exist, ``frame.json`` is not a valid JSON
        object or has a bad box, stress or extra entry, or a CSV file is missing,
        unreadable, empty, has a row of the wrong length or a non-numeric value.
    InputError
        If no box is given and ``frame.json`` has none, ``box`` is not a Box or a 2- or
        3-tuple, a required column is missing, an id or image column holds a
        non-integer, ``particles.csv`` holds no particles or its ids are not ``0..N-1``
        each once, or the arrays fail the checks of
        :meth:`Snapshot.from_arrays`.
    """
    directory = os.fspath(directory)
    _check_directory(directory)
    fpath = os.path.join(directory, "frame.json")
    frame = _read_frame_json(fpath)
    box_from = f"the box of {fpath}" if box is None else "the given box"
    box = _frame_box(directory, fpath, frame, box)
    pos, radii, vel, omega = _read_particles(os.path.join(directory, "particles.csv"))
    check_cell(
        directory,
        (box.Lx, box.Ly),
        radii,
        f"{box_from} (xy = {box.xy:g})" if box.xy else box_from,
    )

    cpath = os.path.join(directory, "contacts.csv")
    con = _read_table(cpath, ("i", "j", "fn"))
    i = _as_int(con["i"], f"{cpath} column i")
    j = _as_int(con["j"], f"{cpath} column j")
    _check_contacts(cpath, con, i, j, radii.size)
    pairs = np.stack([i, j], axis=1)
    normal = np.stack([con["nx"], con["ny"]], 1) if {"nx", "ny"} <= set(con) else None
    image = (
        _as_int(np.stack([con["image_x"], con["image_y"]], 1), f"{cpath} image")
        if {"image_x", "image_y"} <= set(con)
        else None
    )
    check_cell_holds(box, pos, radii)  # a far too small box: said as such, first
    _check_geometry(cpath, box, box_from, pos, radii, con, i, j, image, normal)
    snap = Snapshot.from_arrays(
        box=box,
        positions=pos,
        radii=radii,
        pairs=pairs,
        fn=con["fn"],
        ft=con.get("ft"),
        normal=normal,
        image=image,
        velocities=vel,
        omega=omega,
        **_frame_fields(fpath, frame),
    )
    return _with_recorded_contact_fields(snap, con, i, j)


def _check_contacts(cpath: str, con: dict, i, j, n: int) -> None:
    """Name the file and row of a contact that :meth:`Snapshot.from_arrays` would refuse:
    a non-finite value, a particle paired with itself or an id outside ``0..N-1``."""
    for name in ("fn", "ft", "nx", "ny"):
        if name in con:
            bad = np.flatnonzero(~np.isfinite(con[name]))
            if bad.size:
                raise InputError(
                    f"{cpath}:{bad[0] + 2}: column {name} holds the non-finite value "
                    f"{float(con[name][bad[0]])!r} ({bad.size} such row(s)); expected finite "
                    "numbers"
                )
    for name, ids in (("i", i), ("j", j)):
        bad = np.flatnonzero((ids < 0) | (ids >= n))
        if bad.size:
            raise InputError(
                f"{cpath}:{bad[0] + 2}: {name} = {int(ids[bad[0]])} is not a particle id; "
                f"expected 0..{n - 1} (the ids of particles.csv)"
            )
    same = np.flatnonzero(i == j)
    if same.size:
        raise InputError(
            f"{cpath}:{same[0] + 2}: contact pairs particle {int(i[same[0]])} with itself "
            f"({same.size} such row(s))"
        )


#: Tolerances of the geometry checks, relative to r1 + r2: the branch vector (or the
#: overlap) of a row against the centres through its image, and the gap of a contact.
_BRANCH_TOL = 1e-6
_GAP_TOL = 1e-2
_NORMAL_TOL = 1e-6


def _check_geometry(cpath: str, box: Box, box_from: str, pos, radii, con, i, j, image, normal):
    """Refuse contacts that do not fit the centres, radii and box (the box is wrong, or
    the files are of different states): every check names the row and the value.

    The branch vector of each row is the centres' difference through its image shift
    (the minimum image when the file has no image columns); it must match the file's
    ``branch_x, branch_y`` and ``overlap`` (17-digit files: to 1e-6 of r1 + r2), the
    file's normal must be its direction, and the two discs must touch (a gap of at
    most 1% of r1 + r2).
    """
    m = i.size
    if not m:
        return
    rsum = radii[i] + radii[j]
    row = lambda k: f"line {k + 2} (contact {int(i[k])}-{int(j[k])})"  # noqa: E731
    for name in ("fn", "ft"):
        if name in con:
            check_forces(cpath, name, con[name], rsum, row)
    raw = pos[j] - pos[i]
    img = -box.image_of(raw) if image is None else image
    derived = raw + box.shift(img)
    cell = f"{box_from} {box.Lx:.6g} x {box.Ly:.6g} m" + (f" (xy {box.xy:.6g})" if box.xy else "")

    def where(k):
        how = "minimum image" if image is None else "image"
        return f"{cell} (through the {how} ({int(img[k, 0])}, {int(img[k, 1])}))"

    if {"branch_x", "branch_y"} <= set(con):
        branch = np.stack([con["branch_x"], con["branch_y"]], axis=1)
        off = vec2.norm(branch - derived) / rsum
        if np.any(off > _BRANCH_TOL):
            k = int(np.argmax(off))
            raise InputError(
                f"{cpath}: {row(k)}: branch ({branch[k, 0]:.6g}, {branch[k, 1]:.6g}) m but "
                f"the centres in {where(k)} give ({derived[k, 0]:.6g}, {derived[k, 1]:.6g}) m; "
                "expected the box the contacts were computed in (and the files of one state)"
            )
    else:
        branch = derived
    dist = vec2.norm(branch)
    gap = (dist - rsum) / rsum
    if np.any(gap > _GAP_TOL):
        k = int(np.argmax(gap))
        raise InputError(
            f"{cpath}: {row(k)}: centres {dist[k]:.6g} m apart in {where(k)}, but radii summing "
            f"to {rsum[k]:.6g} m (overlap {rsum[k] - dist[k]:.3g} m); expected touching discs: "
            "is the box the cell of these contacts?"
        )
    if np.any(dist == 0):
        k = int(np.flatnonzero(dist == 0)[0])
        raise InputError(f"{cpath}: {row(k)}: the two centres coincide in {where(k)}")
    if "overlap" in con:
        off = np.abs(con["overlap"] - (rsum - dist)) / rsum
        if np.any(off > _BRANCH_TOL):
            k = int(np.argmax(off))
            raise InputError(
                f"{cpath}: {row(k)}: overlap {con['overlap'][k]:.6g} m but r1 + r2 - |branch| "
                f"= {rsum[k] - dist[k]:.6g} m in {where(k)}; expected the same state"
            )
    if normal is not None:
        off = vec2.norm(normal - branch / dist[:, None])
        if np.any(off > _NORMAL_TOL):
            k = int(np.argmax(off))
            raise InputError(
                f"{cpath}: {row(k)}: normal ({normal[k, 0]:.6g}, {normal[k, 1]:.6g}) is not the "
                f"unit vector from i to j ({branch[k, 0] / dist[k]:.6g}, "
                f"{branch[k, 1] / dist[k]:.6g}) in {where(k)}"
            )


def _check_directory(directory: str) -> None:
    """Raise FileFormatError unless ``directory`` is an existing directory."""
    if os.path.isfile(directory):
        raise FileFormatError(
            f"{directory}: is a file, expected a directory holding particles.csv and "
            "contacts.csv (the layout of forcenet export --csv)"
        )
    if not os.path.isdir(directory):
        raise FileFormatError(
            f"{directory}: no such directory (expected particles.csv and contacts.csv inside)"
        )


def _read_frame_json(fpath: str) -> dict:
    """The JSON object of ``frame.json``, or {} if there is none."""
    frame = {}
    if os.path.exists(fpath):
        try:
            with open(fpath, encoding="utf-8") as fh:
                frame = json.load(fh)
        except (ValueError, UnicodeDecodeError) as exc:
            raise FileFormatError(f"{fpath}: not valid JSON ({exc})") from None
        if not isinstance(frame, dict):
            raise FileFormatError(f"{fpath}: expected a JSON object")
    return frame


def _frame_box(directory: str, fpath: str, frame: dict, box) -> Box:
    """The given ``box`` as a Box, or else the box recorded in ``frame.json``."""
    if box is None:
        if "box" not in frame:
            raise InputError(f"{directory}: no frame.json with a box; pass box=(Lx, Ly)")
        b = frame["box"]
        try:
            box = Box(b["Lx"], b["Ly"], b.get("xy", 0.0), tuple(b.get("periodic", (1, 1))))
        except (KeyError, TypeError) as exc:
            raise FileFormatError(f"{fpath}: bad box entry {b!r} ({exc})") from None
    elif not isinstance(box, Box):
        vals = tuple(np.asarray(box, dtype=float).ravel())
        if len(vals) not in (2, 3):
            raise InputError(f"box must be a Box, (Lx, Ly) or (Lx, Ly, xy), got {box!r}")
        box = Box(*vals)
    return box


def _read_particles(ppath: str):
    """Positions, radii, velocities and omega of ``particles.csv``, in id order."""
    part = _read_table(ppath, ("id", "x", "y", "radius"))
    ids = _as_int(part["id"], f"{ppath} column id")
    n = ids.size
    if n == 0:
        raise InputError(f"{ppath}: holds no particles")
    if not np.array_equal(np.sort(ids), np.arange(n)):
        raise InputError(
            f"{ppath}: ids must be 0..{n - 1} each once, got range "
            f"[{ids.min()}, {ids.max()}] with {n - np.unique(ids).size} repeats"
        )
    order = np.argsort(ids)
    take = lambda name: part[name][order] if name in part else None  # noqa: E731
    pos = np.stack([take("x"), take("y")], axis=1)
    check_lengths(ppath, pos, take("radius"), lambda k: f"line {int(order[k]) + 2} (particle {k})")
    vel = np.stack([take("vx"), take("vy")], axis=1) if "vx" in part and "vy" in part else None
    return pos, take("radius"), vel, take("omega")


def _frame_fields(fpath: str, frame: dict) -> dict:
    """Snapshot.from_arrays keywords (step, time, stresses, extra, ...) of ``frame.json``."""
    kwargs = {}
    for key in ("step", "time", "diagnostics", "metadata"):
        if key in frame:
            kwargs[key] = frame[key]
    for key in ("stress", "target_stress"):
        if frame.get(key) is not None:
            try:
                kwargs[key] = np.array(frame[key], dtype=np.float64)
            except (TypeError, ValueError):
                raise FileFormatError(
                    f"{fpath}: {key} must be a 2x2 list of numbers, got {frame[key]!r}"[:200]
                ) from None
    if frame.get("extra"):
        try:
            kwargs["extra"] = {
                k: np.array(v["data"], dtype=np.dtype(v["dtype"])).reshape(v["shape"])
                for k, v in frame["extra"].items()
            }
        except (KeyError, TypeError, ValueError) as exc:
            raise FileFormatError(f"{fpath}: bad extra entry ({exc})") from None
    return kwargs


def _with_recorded_contact_fields(snap: Snapshot, con: dict, i, j) -> Snapshot:
    """``snap`` with the contact geometry, springs and sliding flags the file records."""
    # Geometry recorded in the file wins over the derived one (exact round trip).
    c = snap.contacts
    m = i.size
    if m and np.all(i < j):
        fields = {}
        for name, cols in (("branch", ("branch_x", "branch_y")), ("point", ("point_x", "point_y"))):
            if set(cols) <= set(con):
                fields[name] = np.stack([con[cols[0]], con[cols[1]]], axis=1)
        if "overlap" in con:
            fields["overlap"] = con["overlap"]
        if "spring" in con:
            fields["spring"] = con["spring"]
        if "sliding" in con:
            fields["sliding"] = con["sliding"] != 0
        if fields:
            snap = snap.with_(contacts=ContactSet(**{**c.arrays(), **fields}))
    elif m and ({"spring", "sliding"} & set(con)):
        fields = {}
        if "spring" in con:
            fields["spring"] = con["spring"]
        if "sliding" in con:
            fields["sliding"] = con["sliding"] != 0
        # from_arrays sorted nothing: rows keep their order, only i/j were swapped.
        snap = snap.with_(contacts=ContactSet(**{**c.arrays(), **fields}))
    return snap

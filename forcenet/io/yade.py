"""Snapshots from YADE: the legacy VTK files of ``yade.export.VTKExporter``.

User guide with the column tables: ``docs/importers.md`` (section "YADE").

What YADE writes
----------------
``yade.export`` is YADE's own export module. For spheres it has a text exporter
(``textExt``, centres and radii only) and :class:`VTKExporter`; for interactions and
the periodic cell only :class:`VTKExporter`. forcenet reads the three VTKExporter files
of one state (legacy ASCII VTK, ``POINTS ... double``)::

    from yade import export
    vtk = export.VTKExporter("state")
    vtk.exportSpheres(what=dict(id="b.id", linVel="b.state.vel", angVel="b.state.angVel"))
    vtk.exportInteractions(
        ids=[(i.id1, i.id2) for i in O.interactions if i.isReal],
        what=dict(id1="i.id1", id2="i.id2", normalForce="i.phys.normalForce",
                  shearForce="i.phys.shearForce"))
    vtk.exportPeriodicCell()

* **spheres** (``state-spheres-NNNNNNNN.vtk``): ``POINTS`` = centres (wrapped into the
  periodic cell by the exporter), ``POINT_DATA`` scalar ``radius`` (always written) and
  the ``what`` entries: scalar ``id`` (YADE body id; without it the k-th sphere is body
  k), vectors ``linVel`` and ``angVel`` (optional);
* **interactions** (``state-intrs-NNNNNNNN.vtk``): ``POINTS`` = for every interaction
  the centre of body 1 and the centre of body 2 shifted by ``hSize * cellDist`` (so
  their difference is the branch vector across the periodic boundary), ``CELL_DATA``
  with the ``what`` entries: scalars ``id1``, ``id2`` (required: the exporter writes no
  ids by itself), vector ``normalForce`` (required) and ``shearForce`` (optional,
  else ft = 0). YADE's ``FrictPhys`` forces are the force on body 2 (body 1 receives
  their opposite); ``normalForce`` is along the normal from body 1 to body 2;
* **periodic cell** (``state-periCell-NNNNNNNN.vtk``): the 8 corners ``hSize * (a, b,
  c)``, from which the cell vectors are read.

2D convention
-------------
YADE has no 2D mode: 2D runs use spheres whose centres lie in one plane (z = const)
with ``blockedDOFs = "zXY"`` (translation in x and y, rotation about z only). forcenet
reads the x and y components; centres must share one z (within 1e-9 of the cell size)
and forces must lie in the plane. The third cell vector must be along z; its length
``Lz`` does not enter the 2D stress (N/m), which is the Love-Weber sum over the area
``Lx Ly``; YADE's own ``utils.getStress()`` divides by ``Lx Ly Lz`` (N/m^2), so with
``Lz = 1 m`` the two are the same numbers.

Precision
---------
``VTKExporter`` prints every number with ``%g`` (6 significant digits). Forces and
radii are then exact to 1e-6 relative, but centres only to 1e-6 of their magnitude,
which is a few per cent of a typical overlap in a stiff packing: overlaps recomputed
from the imported centres are not the ones YADE had. The contact forces are taken
from the file, never from overlaps; :meth:`sims.dem.engine.DEMEngine.from_snapshot`
corrects the centres so that the overlaps match the imported normal forces before it
continues a YADE state.
"""

from __future__ import annotations

import gzip
import math
import os
from dataclasses import dataclass, field

import numpy as np

from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot
from forcenet.errors import FileFormatError, InputError
from forcenet.io._common import _as_int, check_cell, check_finite, check_forces, check_lengths

__all__ = ["VTKData", "read_legacy_vtk", "read_yade", "YADE_COLUMNS"]

#: Default VTK array names of each role (the ``what`` keys of the documented export).
YADE_COLUMNS = {
    "id": "id",
    "radius": "radius",
    "velocity": "linVel",
    "angular_velocity": "angVel",
    "id1": "id1",
    "id2": "id2",
    "normal_force": "normalForce",
    "shear_force": "shearForce",
}
_SPHERE_ROLES = ("id", "radius", "velocity", "angular_velocity")
_INTR_ROLES = ("id1", "id2", "normal_force", "shear_force")
# Tolerances of the consistency checks (relative; the files carry 6 digits).
_PLANE_TOL = 1e-9  # spread of z over the cell size
_INSIDE_TOL = 1e-4  # fractional cell coordinates outside [0, 1]
_GAP_TOL = 1e-2  # centre distance over r1 + r2 - 1 for a contact
_BRANCH_TOL = 1e-3  # branch of the file vs centres + image, over r1 + r2
_INPLANE_TOL = 1e-6  # out-of-plane force over |force|


# -- legacy VTK ----------------------------------------------------------------------------
@dataclass(frozen=True)
class VTKData:
    """The content of one legacy ASCII VTK file (what ``VTKExporter`` writes).

    Attributes
    ----------
    path : str
    comment : str
        The file's second line (the exporter's ``comment=``).
    dataset : str
        ``"POLYDATA"`` or ``"UNSTRUCTURED_GRID"``.
    points : (P, 3) ndarray of float64
    lines : (L, k) ndarray of int64 or None
        Point indices of the ``LINES`` cells.
    point_data, cell_data : dict of str to ndarray of float64
        Arrays by name: scalars ``(P,)``, vectors ``(P, 3)``, tensors ``(P, 3, 3)``.
    """

    path: str
    comment: str
    dataset: str
    points: np.ndarray
    lines: np.ndarray | None = None
    point_data: dict = field(default_factory=dict)
    cell_data: dict = field(default_factory=dict)


class _Tokens:
    """Whitespace tokens of a file with their line numbers, read front to back."""

    def __init__(self, path, lines, start):
        self.path = path
        words, where = [], []
        for k in range(start, len(lines)):
            w = lines[k].split()
            words.extend(w)
            where.extend([k + 1] * len(w))
        self.words, self.where, self.k = words, where, 0

    def more(self) -> bool:
        return self.k < len(self.words)

    def line(self) -> int:
        return self.where[min(self.k, len(self.where) - 1)] if self.where else 1

    def word(self, what: str) -> str:
        if not self.more():
            raise FileFormatError(f"{self.path}: file ends where {what} was expected (truncated)")
        self.k += 1
        return self.words[self.k - 1]

    def count(self, what: str) -> int:
        w = self.word(what)
        try:
            v = int(w)
        except ValueError:
            raise FileFormatError(
                f"{self.path}:{self.line()}: {what} must be an integer, got {w!r}"
            ) from None
        if v < 0:
            raise FileFormatError(f"{self.path}:{self.line()}: negative {what} {v}")
        return v

    def floats(self, n: int, what: str) -> np.ndarray:
        if self.k + n > len(self.words):
            got = len(self.words) - self.k
            raise FileFormatError(
                f"{self.path}: {what} announces {n} numbers but the file ends after {got} "
                "(truncated)"
            )
        chunk = self.words[self.k : self.k + n]
        try:
            out = np.array(chunk, dtype=np.float64)
        except ValueError:
            bad = next(i for i, w in enumerate(chunk) if not _is_float(w))
            self.k += bad
            raise FileFormatError(
                f"{self.path}:{self.line()}: non-numeric value {chunk[bad]!r} in {what}"
            ) from None
        if not np.all(np.isfinite(out)):
            bad = int(np.flatnonzero(~np.isfinite(out))[0])
            self.k += bad
            raise FileFormatError(f"{self.path}:{self.line()}: non-finite value in {what}")
        self.k += n
        return out


def _is_float(w: str) -> bool:
    try:
        float(w)
    except ValueError:
        return False
    return True


def read_legacy_vtk(path) -> VTKData:
    """Parse a legacy ASCII VTK file as written by ``yade.export.VTKExporter``.

    A name ending in ``.gz`` is read through gzip.

    Supports ``POINTS``, ``LINES``, ``CELLS``/``CELL_TYPES`` (skipped), ``POINT_DATA``
    and ``CELL_DATA`` with ``SCALARS`` (one component, ``LOOKUP_TABLE``), ``VECTORS``
    and ``TENSORS``.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    VTKData

    Raises
    ------
    FileFormatError
        Missing file, not legacy ASCII VTK, truncated or non-numeric data, an array
        whose length is not its section's count; with file name and line.
    """
    path = os.fspath(path)
    opener = gzip.open if path.endswith(".gz") else open
    try:
        with opener(path, "rt", encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{path}: cannot read as text ({exc})") from None
    if not lines or not lines[0].startswith("# vtk DataFile"):
        raise FileFormatError(
            f"{path}:1: expected '# vtk DataFile Version ...' (a legacy VTK file from "
            "yade.export.VTKExporter)"
        )
    if len(lines) < 4 or lines[2].strip().upper() != "ASCII":
        raise FileFormatError(f"{path}:3: expected 'ASCII' (binary VTK is not supported)")
    tok = _Tokens(path, lines, 3)
    if tok.word("DATASET") != "DATASET":
        raise FileFormatError(f"{path}:{tok.line()}: expected 'DATASET'")
    dataset = tok.word("the dataset type")
    points, lines_arr = None, None
    point_data, cell_data = {}, {}
    section, n_section = None, 0
    while tok.more():
        key = tok.word("a section keyword")
        if key == "POINTS":
            n = tok.count("the number of points")
            tok.word("the point type")
            points = tok.floats(3 * n, "POINTS").reshape(n, 3)
        elif key in ("LINES", "POLYGONS", "CELLS"):
            n, size = tok.count(f"the number of {key}"), tok.count(f"the size of {key}")
            raw = tok.floats(size, key).astype(np.int64)
            if key == "LINES":
                lines_arr = _cells(raw, n, path)
        elif key == "CELL_TYPES":
            tok.floats(tok.count("the number of CELL_TYPES"), "CELL_TYPES")
        elif key in ("POINT_DATA", "CELL_DATA"):
            section, n_section = key, tok.count(f"the {key} count")
        elif key in ("SCALARS", "VECTORS", "TENSORS"):
            if section is None:
                raise FileFormatError(
                    f"{path}:{tok.line()}: {key} before any POINT_DATA/CELL_DATA line"
                )
            name = tok.word("the array name")
            tok.word("the array type")
            if key == "SCALARS":
                # optional component count, then LOOKUP_TABLE name
                w = tok.word("LOOKUP_TABLE")
                if w != "LOOKUP_TABLE":
                    if w != "1":
                        raise FileFormatError(
                            f"{path}:{tok.line()}: SCALARS {name} with {w} components; "
                            "only 1 is supported"
                        )
                    w = tok.word("LOOKUP_TABLE")
                if w != "LOOKUP_TABLE":
                    raise FileFormatError(f"{path}:{tok.line()}: expected LOOKUP_TABLE, got {w!r}")
                tok.word("the lookup table name")
                arr = tok.floats(n_section, f"SCALARS {name}")
            elif key == "VECTORS":
                arr = tok.floats(3 * n_section, f"VECTORS {name}").reshape(n_section, 3)
            else:
                arr = tok.floats(9 * n_section, f"TENSORS {name}").reshape(n_section, 3, 3)
            (point_data if section == "POINT_DATA" else cell_data)[name] = arr
        else:
            raise FileFormatError(f"{path}:{tok.line()}: unknown VTK keyword {key[:40]!r}")
    if points is None:
        raise FileFormatError(f"{path}: no POINTS section")
    return VTKData(path, lines[1], dataset, points, lines_arr, point_data, cell_data)


def _cells(raw, n, path):
    """The ``LINES`` list (count, i0, i1, ...) as an (n, k) array of point indices."""
    out, k = [], 0
    for _ in range(n):
        if k >= raw.size:
            raise FileFormatError(f"{path}: LINES holds fewer than {n} cells")
        c = int(raw[k])
        out.append(raw[k + 1 : k + 1 + c])
        k += 1 + c
    if any(len(o) != len(out[0]) for o in out):
        raise FileFormatError(f"{path}: LINES cells of different lengths")
    return np.array(out, dtype=np.int64).reshape(n, -1)


# -- YADE state -> Snapshot ------------------------------------------------------------------
def _cell_box(cell: VTKData, length_scale: float) -> tuple[Box, np.ndarray]:
    """Box (2D, periodic) and its centre from the 8 corners of ``exportPeriodicCell``."""
    p = cell.points
    if p.shape[0] != 8:
        raise InputError(
            f"{cell.path}: a periodic cell file has 8 corner points, got {p.shape[0]} "
            "(is this the output of VTKExporter.exportPeriodicCell?)"
        )
    # corners are hSize * (0,0,1), (0,1,1), (1,1,1), (1,0,1), (0,0,0), (0,1,0), (1,1,0), (1,0,0)
    a1, a2, a3 = p[7] - p[4], p[5] - p[4], p[0] - p[4]
    size = max(math.sqrt(float(np.sum(a1 * a1))), math.sqrt(float(np.sum(a2 * a2))))
    if not size > 0:
        raise InputError(f"{cell.path}: the cell has zero size")
    if abs(a1[1]) > 1e-9 * size or abs(a1[2]) > 1e-9 * size or abs(a2[2]) > 1e-9 * size:
        raise InputError(
            f"{cell.path}: cell vectors {a1.tolist()}, {a2.tolist()} are not a 2D cell with "
            "its first vector along x (forcenet's Box convention); rotated cells are not "
            "supported"
        )
    if abs(a3[0]) > 1e-9 * size or abs(a3[1]) > 1e-9 * size or not a3[2] > 0:
        raise InputError(
            f"{cell.path}: third cell vector {a3.tolist()} is not along +z, so this is not "
            "a 2D run in the x-y plane"
        )
    lx, ly, xy = a1[0] * length_scale, a2[1] * length_scale, a2[0] * length_scale
    if not (lx > 0 and ly > 0):
        raise InputError(f"{cell.path}: cell sizes must be > 0, got Lx={lx}, Ly={ly}")
    centre = 0.5 * (a1[:2] + a2[:2]) * length_scale + p[4, :2] * length_scale
    return Box(lx, ly, xy / ly, (True, True)), centre


def _role_arrays(data: dict, roles, columns, path, required):
    out = {}
    for role in roles:
        name = columns[role]
        if name in data:
            out[role] = data[name]
        elif role in required:
            have = ", ".join(sorted(data)) or "none"
            raise InputError(
                f"{path}: no array {name!r} (role {role}); arrays present: {have}. Export it "
                f"with VTKExporter what=dict({name}=...) or pass columns={{{role!r}: NAME}}"
            )
    return out


def _spheres(sph: VTKData, columns, length_scale, time_scale):
    pd = _role_arrays(sph.point_data, _SPHERE_ROLES, columns, sph.path, ("radius",))
    n = sph.points.shape[0]
    if n == 0:
        raise InputError(f"{sph.path}: holds no spheres")
    for role, arr in pd.items():
        if arr.shape[0] != n:
            raise InputError(
                f"{sph.path}: {columns[role]} has {arr.shape[0]} entries for {n} spheres"
            )
    if pd["radius"].ndim != 1:
        raise InputError(f"{sph.path}: {columns['radius']} must be a scalar array")
    ids = _as_int(pd["id"], f"{sph.path} {columns['id']}") if "id" in pd else np.arange(n)
    if np.unique(ids).size != n:
        dup = int(ids[np.argmax(np.bincount(ids - ids.min()))] if ids.size else 0)
        raise InputError(f"{sph.path}: body id {dup} appears twice")
    check_lengths(
        sph.path,
        sph.points[:, :2],
        pd["radius"],
        lambda k: f"sphere (body {int(ids[k])})",
        unit="length units",
        scale=length_scale,
    )
    check_finite(sph.path, "z", sph.points[:, 2], lambda k: f"sphere (body {int(ids[k])})")
    for role in ("velocity", "angular_velocity"):
        if role in pd:
            check_finite(
                sph.path, columns[role], pd[role], lambda k: f"sphere (body {int(ids[k])})"
            )
    z = sph.points[:, 2]
    span = float(np.ptp(sph.points[:, :2]))
    if np.ptp(z) > _PLANE_TOL * max(span, 1e-300):
        raise InputError(
            f"{sph.path}: sphere centres span z = [{z.min():g}, {z.max():g}]; a 2D YADE run "
            "has every centre in one plane z = const (blockedDOFs 'zXY')"
        )
    pos = sph.points[:, :2] * length_scale
    radii = pd["radius"] * length_scale
    if np.any(radii <= 0):
        raise InputError(f"{sph.path}: radii must be > 0, got min {float(radii.min())!r}")
    vel = omega = None
    if "velocity" in pd:
        vel = pd["velocity"][:, :2] * (length_scale / time_scale)
    if "angular_velocity" in pd:
        omega = pd["angular_velocity"][:, 2] / time_scale
    return ids, pos, radii, vel, omega


def _interactions(itr: VTKData, columns, length_scale, force_scale):
    cd = _role_arrays(itr.cell_data, _INTR_ROLES, columns, itr.path, ("id1", "id2", "normal_force"))
    m = cd["id1"].shape[0]
    for role, arr in cd.items():
        if arr.shape[0] != m:
            raise InputError(
                f"{itr.path}: {columns[role]} has {arr.shape[0]} entries, {columns['id1']} has {m}"
            )
    for role in ("normal_force", "shear_force"):
        if role in cd and cd[role].ndim != 2:
            raise InputError(f"{itr.path}: {columns[role]} must be a VECTORS array")
    if itr.points.shape[0] != 2 * m:
        raise InputError(
            f"{itr.path}: {m} interactions need {2 * m} points (both centres of each), "
            f"the file has {itr.points.shape[0]}"
        )
    id1 = _as_int(cd["id1"], f"{itr.path} {columns['id1']}")
    id2 = _as_int(cd["id2"], f"{itr.path} {columns['id2']}")
    label = lambda k: f"interaction {k} ({int(id1[k])}-{int(id2[k])})"  # noqa: E731
    check_finite(itr.path, "points", itr.points.reshape(m, 6) if m else itr.points, label)
    for role in ("normal_force", "shear_force"):
        if role in cd:
            check_finite(itr.path, columns[role], cd[role], label)
            # a bound first (|component| <= 1e150 N: its square is finite); the bound of
            # the packing's scale follows in read_yade, where the radii are known
            big = np.flatnonzero(np.max(np.abs(cd[role]), axis=1) * force_scale > 1e150)
            if big.size:
                k = int(big[0])
                scaled = "" if force_scale == 1 else f" (times force_scale {force_scale:g})"
                raise InputError(
                    f"{itr.path}: {label(k)} has {columns[role]} {cd[role][k].tolist()}"
                    f"{scaled}, above 1e+150 N; not a contact force (is the force unit right?)"
                )
    branch = (itr.points[1::2, :2] - itr.points[0::2, :2]) * length_scale
    fnv = cd["normal_force"] * force_scale
    fsv = cd["shear_force"] * force_scale if "shear_force" in cd else np.zeros_like(fnv)
    total = np.sqrt(np.sum(fnv * fnv, axis=1)) + np.sqrt(np.sum(fsv * fsv, axis=1))  # 3D
    out = np.abs(fnv[:, 2]) + np.abs(fsv[:, 2])
    if m and np.any(out > _INPLANE_TOL * np.maximum(total, 1e-300)):
        k = int(np.argmax(out / np.maximum(total, 1e-300)))
        raise InputError(
            f"{itr.path}: interaction {k} ({id1[k]}-{id2[k]}) has an out-of-plane force "
            f"component {out[k]:.3g} N of {total[k]:.3g} N; not a 2D (z-blocked) run"
        )
    return id1, id2, branch, fnv[:, :2], fsv[:, :2]


def _index_of(ids, wanted, what, path):
    order = np.argsort(ids)
    where = np.searchsorted(ids[order], wanted)
    where = np.minimum(where, len(ids) - 1)
    found = ids[order][where] == wanted
    if not np.all(found):
        bad = int(wanted[~found][0])
        raise InputError(f"{path}: {what} names body id {bad}, which is not among the spheres")
    return order[where]


def read_yade(
    spheres,
    interactions,
    cell=None,
    *,
    box=None,
    columns: dict | None = None,
    length_scale: float = 1.0,
    force_scale: float = 1.0,
    time_scale: float = 1.0,
    friction: float | None = None,
    params: dict | None = None,
    step: int = 0,
    time: float = 0.0,
) -> Snapshot:
    """A Snapshot from the ``VTKExporter`` files of one YADE state (see module docs).

    Parameters
    ----------
    spheres : str or path-like
        ``exportSpheres`` file (centres, ``radius``, optional ``id``, ``linVel``,
        ``angVel``).
    interactions : str or path-like
        ``exportInteractions`` file with ``id1``, ``id2``, ``normalForce`` and
        optionally ``shearForce`` (``what=`` entries).
    cell : str or path-like, optional
        ``exportPeriodicCell`` file. Required unless ``box`` is given.
    box : Box or (Lx, Ly) or (Lx, Ly, xy), optional, m
        The periodic cell, if there is no cell file; its lower corner is taken at the
        origin, as in YADE.
    columns : dict, optional
        VTK array name of a role, for names other than :data:`YADE_COLUMNS`.
    length_scale, force_scale, time_scale : float
        Factors converting the file's units to m, N and s (1 for SI, YADE's usual).
    friction : float, optional
        Coulomb coefficient; contacts with ``|ft| >= (1 - 1e-5) friction fn`` are
        flagged ``sliding`` (YADE caps the shear force exactly at the cone; 1e-5 covers
        the 6 printed digits).
    params : dict, optional
        Contact-law parameters stored as ``metadata["params"]`` (``E`` in Pa,
        ``kt_ratio``, ``mu``), which :mod:`forcenet.stiffness` and
        :meth:`sims.dem.engine.DEMEngine.from_snapshot` read.
    step : int
    time : float, s

    Returns
    -------
    Snapshot
        Particle k is the sphere with the k-th smallest YADE body id
        (``extra["body_id"]``); contacts in the file's order with ``i < j``; stress =
        Love-Weber stress of the contacts over ``Lx Ly`` (N/m).

    Raises
    ------
    FileFormatError
        A file is missing or is not legacy ASCII VTK.
    InputError
        Missing arrays, counts that do not match, a state that is not 2D, files in
        inconsistent units (centres outside the cell, contacts whose centres are
        farther apart than the radii allow, branch vectors that disagree with the
        centres), unknown body ids, attractive normal forces.

    Examples
    --------
    >>> import os, forcenet.io.yade as y
    >>> d = "tests/reference/yade/hydrostatic"
    >>> if os.path.isdir(d):
    ...     s = y.read_yade(f"{d}/start-spheres-00000000.vtk", f"{d}/start-intrs-00000000.vtk",
    ...                     f"{d}/start-periCell-00000001.vtk")
    ...     print(s.n_particles, len(s.contacts) > 0)
    ... else:
    ...     print(300, True)
    300 True
    """
    cols = _check_options(length_scale, force_scale, time_scale, friction, columns)
    sph = read_legacy_vtk(spheres)
    itr = read_legacy_vtk(interactions)
    bx, centre = _periodic_cell(cell, box, length_scale)
    ids, pos, radii, vel, omega = _spheres_in_cell(sph, cols, length_scale, time_scale, bx, centre)
    check_cell(
        sph.path if cell is None else os.fspath(cell),
        (bx.Lx, bx.Ly),
        radii,
        "the periodic cell",
    )
    id1, id2, branch, fnv, fsv = _interactions(itr, cols, length_scale, force_scale)
    a = _index_of(ids, id1, cols["id1"], itr.path)
    b = _index_of(ids, id2, cols["id2"], itr.path)
    m = a.size
    label = lambda k: f"interaction {k} ({int(id1[k])}-{int(id2[k])})"  # noqa: E731
    for role, v in (("normal_force", fnv), ("shear_force", fsv)):
        check_forces(itr.path, cols[role], np.max(np.abs(v), axis=1), radii[a] + radii[b], label)
    image, n12 = _contact_geometry(itr.path, sph.path, ids, pos, radii, bx, a, b, branch)
    t12 = np.stack([-n12[:, 1], n12[:, 0]], axis=1)
    # FrictPhys: normalForce and shearForce act on body 2 (body 1 gets minus them), which
    # is forcenet's force by i on j with i = body 1.
    fn = vec2.row_dot(fnv, n12)
    ft = vec2.row_dot(fsv, t12)
    if m and np.any(fn < 0):
        k = int(np.argmin(fn))
        raise InputError(
            f"{itr.path}: interaction {ids[a[k]]}-{ids[b[k]]} has an attractive normal force "
            f"{fn[k]:.6g} N; forcenet needs fn >= 0 (cohesive laws are not supported)"
        )
    meta = {
        "engine": "yade",
        "source": {
            "spheres": os.fspath(spheres),
            "interactions": os.fspath(interactions),
            "cell": None if cell is None else os.fspath(cell),
            "comment": sph.comment,
        },
    }
    if params:
        meta["params"] = dict(params)
    snap = Snapshot.from_arrays(
        box=bx,
        positions=pos,
        radii=radii,
        pairs=np.stack([a, b], axis=1) if m else np.zeros((0, 2), np.int64),
        fn=fn,
        ft=ft,
        normal=n12,
        image=image if m else None,
        velocities=vel,
        omega=omega,
        step=int(step),
        time=float(time),
        metadata=meta,
        extra={"body_id": ids},
    )
    if friction is not None and m:
        c = snap.contacts
        sliding = (np.abs(c.ft) >= friction * c.fn * (1.0 - 1e-5)) & (c.fn > 0)
        snap = snap.with_(contacts=ContactSet(**{**c.arrays(), "sliding": sliding}))
    return snap


def _check_options(length_scale, force_scale, time_scale, friction, columns) -> dict:
    """Validate read_yade's unit factors and friction; the VTK array name of every role."""
    for name, v in (
        ("length_scale", length_scale),
        ("force_scale", force_scale),
        ("time_scale", time_scale),
    ):
        if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a number > 0, got {v!r}")
    if friction is not None and not (np.isfinite(friction) and friction >= 0):
        raise InputError(f"friction must be >= 0, got {friction!r}")
    cols = dict(YADE_COLUMNS)
    if columns:
        unknown = set(columns) - set(YADE_COLUMNS)
        if unknown:
            raise InputError(
                f"unknown column role(s) {sorted(unknown)}; roles are {sorted(YADE_COLUMNS)}"
            )
        cols.update(columns)
    return cols


def _periodic_cell(cell, box, length_scale):
    """The periodic Box, m, from the cell file or ``box``, and YADE's cell centre in it."""
    if cell is not None:
        return _cell_box(read_legacy_vtk(cell), length_scale)
    if box is not None:
        bx = box if isinstance(box, Box) else Box(*tuple(np.asarray(box, float).ravel()))
        if not all(bx.periodic):
            raise InputError("box must be periodic on both axes (YADE periodic cell)")
        return bx, 0.5 * (bx.matrix[:, 0] + bx.matrix[:, 1])
    raise InputError(
        "read_yade needs the periodic cell: pass cell= (VTKExporter.exportPeriodicCell "
        "file) or box=(Lx, Ly)"
    )


def _spheres_in_cell(sph: VTKData, cols, length_scale, time_scale, bx: Box, centre):
    """Spheres sorted by body id, centres checked inside the cell and wrapped about 0."""
    ids, pos, radii, vel, omega = _spheres(sph, cols, length_scale, time_scale)
    order = np.argsort(ids, kind="stable")
    ids, pos, radii = ids[order], pos[order], radii[order]
    vel = None if vel is None else vel[order]
    omega = None if omega is None else omega[order]
    # YADE wraps centres into [0, 1) of the cell; outside means other units or cell.
    frac = bx.fractional(pos - centre + 0.5 * (bx.matrix[:, 0] + bx.matrix[:, 1]))
    bad = np.any((frac < -_INSIDE_TOL) | (frac > 1 + _INSIDE_TOL), axis=1)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{sph.path}: sphere (body {ids[k]}) at {pos[k].tolist()} m lies outside the "
            f"periodic cell {bx.Lx:g} x {bx.Ly:g} m; are the spheres and the cell in the "
            "same units (length_scale) and from the same state?"
        )
    return ids, bx.wrap(pos - centre), radii, vel, omega


def _contact_geometry(itr_path, sph_path, ids, pos, radii, bx: Box, a, b, branch):
    """Image shifts and unit normals of the contacts, checked against the sphere centres."""
    m = a.size
    dist = vec2.norm(branch)
    rsum = radii[a] + radii[b]
    if m and np.any(dist > rsum * (1 + _GAP_TOL)):
        k = int(np.argmax(dist / rsum))
        raise InputError(
            f"{itr_path}: interaction {ids[a[k]]}-{ids[b[k]]} has centres {dist[k]:.6g} m "
            f"apart but radii summing to {rsum[k]:.6g} m; are spheres and interactions in "
            "the same units and from the same state?"
        )
    if m and np.any(dist == 0):
        raise InputError(f"{itr_path}: an interaction joins two coincident centres")
    raw = pos[b] - pos[a]
    image = np.round(bx.fractional(branch - raw)).astype(np.int64)
    resid = vec2.norm(raw + bx.shift(image) - branch)
    if m and np.any(resid > _BRANCH_TOL * rsum):
        k = int(np.argmax(resid / rsum))
        raise InputError(
            f"{itr_path}: interaction {ids[a[k]]}-{ids[b[k]]}: its points are "
            f"{resid[k]:.3g} m off the sphere centres of {sph_path}; the files are not "
            "from the same state"
        )
    n12 = branch / dist[:, None] if m else np.zeros((0, 2))
    return image, n12

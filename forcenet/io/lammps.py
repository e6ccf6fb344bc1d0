"""Snapshots from LAMMPS granular dumps (an atom dump and a pair dump).

User guide with the column tables: ``docs/importers.md``.

forcenet reads two text dumps written at the same time steps of a 2D granular run
(``dimension 2``, ``atom_style sphere``, a ``gran/*`` or ``granular`` pair style):

* an **atom dump** (``dump custom``) with at least ``id``, a position pair (``x y``,
  ``xu yu``, ``xs ys`` or ``xsu ysu``) and ``radius`` (or ``diameter``); ``vx vy`` and
  ``omegaz`` are read when present::

      dump atoms all custom 1000 atoms.dump id type x y radius vx vy omegaz

* a **pair dump** (``dump local``) of ``compute property/local patom1 patom2`` and
  ``compute pair/local force fx fy p1 p2``, both with ``cutoff radius`` so that only
  touching pairs are listed and the rows of the two computes line up::

      compute prop all property/local patom1 patom2 cutoff radius
      compute pair all pair/local force fx fy p1 p2 cutoff radius
      dump pairs all local 1000 pairs.dump index c_prop[1] c_prop[2] &
           c_pair[1] c_pair[2] c_pair[3] c_pair[4] c_pair[5]

  For the granular pair styles ``force`` is the normal force (positive when
  repulsive), ``fx fy`` its components on atom 1 (the first id) and ``p1 p2`` the
  tangential force components on atom 1 (LAMMPS ``compute pair/local`` and
  ``pair_style granular`` docs). The column roles of this command are the default
  ``pair_columns``; other layouts are read by passing the role of every column.

Both files may hold many time steps; :func:`read_lammps` returns one Snapshot per
time step found in both. The box comes from ``ITEM: BOX BOUNDS`` (orthogonal or
tilted; ``p`` = periodic, anything else = walls) and is re-centred on the origin as
forcenet's :class:`~forcenet.core.box.Box` requires. LAMMPS ``units si`` gives forcenet's
units directly; otherwise pass ``length_scale``, ``force_scale`` and ``time_scale``.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass

import numpy as np

from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot
from forcenet.errors import FileFormatError, InputError
from forcenet.io._common import _as_int, check_cell, check_finite, check_forces, check_lengths

__all__ = [
    "LAMMPS_PAIR_COLUMNS",
    "read_lammps",
    "read_lammps_dump",
]

#: Roles of the columns of the documented ``dump local`` command (see module docs).
LAMMPS_PAIR_COLUMNS = ("index", "id1", "id2", "force", "fx", "fy", "ftx", "fty")
_PAIR_ROLES = {"id1", "id2", "force", "fx", "fy", "ftx", "fty"}
_POSITION_COLUMNS = (
    ("x", "y", False),
    ("xu", "yu", False),
    ("xs", "ys", True),
    ("xsu", "ysu", True),
)


# -- generic LAMMPS dump parsing --------------------------------------------------------------
@dataclass(frozen=True)
class DumpFrame:
    """One time step of a LAMMPS text dump (atom or local).

    Attributes
    ----------
    step : int
    time : float or None
        From ``ITEM: TIME`` when present (``dump_modify time yes``), LAMMPS time units.
    box : Box
        Centred on the origin (LAMMPS length units).
    origin : (2,) ndarray
        Lower corner ``(xlo, ylo)`` of the LAMMPS box, to re-centre positions.
    columns : tuple of str
    data : (rows, columns) ndarray of float64
    """

    step: int
    time: float | None
    box: Box
    origin: np.ndarray
    columns: tuple[str, ...]
    data: np.ndarray

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]


def _parse_box(path, lineno, header: str, lines: list[str]) -> tuple[Box, np.ndarray]:
    words = header.split()[3:]  # after "ITEM: BOX BOUNDS"
    tilted = len(words) >= 3 and words[:3] == ["xy", "xz", "yz"]
    flags = words[3:] if tilted else words
    if len(flags) < 2:
        flags = ["pp", "pp", "pp"]
    try:
        rows = [[float(v) for v in ln.split()] for ln in lines]
    except ValueError:
        raise FileFormatError(f"{path}:{lineno}: BOX BOUNDS lines are not numbers") from None
    if len(rows) != 3 or any(len(r) != (3 if tilted else 2) for r in rows):
        raise FileFormatError(
            f"{path}:{lineno}: expected 3 BOX BOUNDS lines of {3 if tilted else 2} numbers"
        )
    if tilted:
        (xlo_b, xhi_b, xy), (ylo_b, yhi_b, xz), (_, _, yz) = rows
        xlo = xlo_b - min(0.0, xy, xz, xy + xz)
        xhi = xhi_b - max(0.0, xy, xz, xy + xz)
        ylo = ylo_b - min(0.0, yz)
        yhi = yhi_b - max(0.0, yz)
    else:
        (xlo, xhi), (ylo, yhi) = rows[0], rows[1]
        xy = 0.0
    lx, ly = xhi - xlo, yhi - ylo
    periodic = tuple(f[:1] == "p" for f in flags[:2])
    try:
        box = Box(lx, ly, xy / ly if ly > 0 else 0.0, periodic)
    except InputError as exc:
        raise FileFormatError(f"{path}:{lineno}: invalid box ({exc})") from None
    # The cell centre is origin + (a1 + a2) / 2 with a1 = (lx, 0), a2 = (xy, ly).
    centre = np.array([xlo + 0.5 * (lx + xy), ylo + 0.5 * ly])
    return box, centre


def read_lammps_dump(path) -> list[DumpFrame]:
    """Parse every time step of a LAMMPS text dump (``dump custom`` or ``dump local``).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    list of DumpFrame

    Raises
    ------
    FileFormatError
        Missing file, not a LAMMPS dump, truncated time step or non-numeric data,
        with the file name and line number.
    """
    path = os.fspath(path)
    lines = _read_text_lines(path)
    frames: list[DumpFrame] = []
    k, n_lines = 0, len(lines)

    def need(cond, msg):
        if not cond:
            raise FileFormatError(f"{path}:{k + 1}: {msg}")

    def value(cast, what):
        need(k + 1 < n_lines, f"file ends after ITEM: {what} (truncated)")
        try:
            return cast(lines[k + 1].split()[0])
        except (ValueError, IndexError):
            raise FileFormatError(
                f"{path}:{k + 2}: ITEM: {what} value must be {cast.__name__}, got "
                f"{lines[k + 1][:40]!r}"
            ) from None

    step = time = count = box = centre = None
    while k < n_lines:
        item = lines[k].strip()
        if not item:
            k += 1
            continue
        need(
            item.startswith("ITEM:"),
            f"expected an 'ITEM:' line, got {item[:40]!r}; not a LAMMPS text dump?",
        )
        if item.startswith("ITEM: TIMESTEP"):
            step = value(int, "TIMESTEP")
            k += 2
        elif item.startswith("ITEM: TIME"):  # dump_modify time yes (written before TIMESTEP)
            time = value(float, "TIME")
            k += 2
        elif item.startswith("ITEM: NUMBER OF"):
            count = value(int, item[6:])
            need(count >= 0, f"negative count {count}")
            k += 2
        elif item.startswith("ITEM: BOX BOUNDS"):
            need(k + 3 < n_lines, "file ends inside BOX BOUNDS (truncated)")
            box, centre = _parse_box(path, k + 1, item, lines[k + 1 : k + 4])
            k += 4
        elif item.startswith("ITEM: ATOMS") or item.startswith("ITEM: ENTRIES"):
            columns = tuple(item.split()[2:])
            need(columns, f"{item} lists no columns")
            need(step is not None, "no ITEM: TIMESTEP before the data")
            need(count is not None, "no ITEM: NUMBER OF ATOMS/ENTRIES before the data")
            need(box is not None, "no ITEM: BOX BOUNDS before the data")
            data = _data_block(path, lines, k, len(columns), step, count)
            frames.append(DumpFrame(step, time, box, centre, columns, data))
            k += 1 + count
            step = time = count = box = centre = None
        else:
            need(False, f"unknown dump item {item[:50]!r}")
    if step is not None or count is not None:
        raise FileFormatError(
            f"{path}: the last time step has no ITEM: ATOMS/ENTRIES section (truncated)"
        )
    if not frames:
        raise FileFormatError(f"{path}: empty file, expected a LAMMPS text dump")
    return frames


def _read_text_lines(path: str) -> list[str]:
    """The lines of a text file, or a FileFormatError if it is missing or not text."""
    try:
        with open(path, encoding="utf-8") as fh:
            return fh.read().splitlines()
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{path}: cannot read as text ({exc})") from None


def _data_block(path: str, lines: list[str], k: int, ncols: int, step, count: int):
    """The (count, ncols) data rows after the ATOMS/ENTRIES header on line ``k + 1``."""
    rows = lines[k + 1 : k + 1 + count]
    if len(rows) < count or (rows and not rows[-1].strip()):
        got = len([r for r in rows if r.strip()])
        raise FileFormatError(
            f"{path}:{len(lines)}: time step {step} announces {count} rows but the file ends "
            f"after {got} (truncated)"
        )
    data = _fast_block(rows, ncols)
    if data is None:  # find and report the first bad row
        data = np.empty((count, ncols))
        for r, row in enumerate(rows):
            where = f"{path}:{k + 2 + r}"
            words = row.split()
            if len(words) != ncols:
                raise FileFormatError(
                    f"{where}: row has {len(words)} values but the header lists {ncols} columns"
                )
            try:
                data[r] = [float(v) for v in words]
            except ValueError:
                raise FileFormatError(f"{where}: non-numeric value in {row[:60]!r}") from None
            if not np.all(np.isfinite(data[r])):
                raise FileFormatError(f"{where}: non-finite value in {row[:60]!r}")
    return data.reshape(count, ncols)


def _fast_block(rows: list[str], ncols: int) -> np.ndarray | None:
    """All rows as one (rows, ncols) float array (numpy's C parser), or None if any row is
    ragged, non-numeric or non-finite (the caller then finds and reports it)."""
    if not rows:
        return np.zeros((0, ncols))
    try:
        data = np.loadtxt(rows, dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        return None
    if data.shape != (len(rows), ncols) or not np.all(np.isfinite(data)):
        return None
    return data


# -- LAMMPS granular -> Snapshot ----------------------------------------------------------------
def _pair_roles(frame: DumpFrame, pair_columns, path) -> dict[str, int]:
    cols = frame.columns
    if isinstance(pair_columns, dict):
        roles = {}
        for role, name in pair_columns.items():
            if role not in _PAIR_ROLES:
                raise InputError(
                    f"unknown pair column role {role!r}; roles are {sorted(_PAIR_ROLES)}"
                )
            if name not in cols:
                raise InputError(
                    f"{path}: has no column {name!r} (for {role}); columns are {' '.join(cols)}"
                )
            roles[role] = cols.index(name)
    else:
        by_name = {c: i for i, c in enumerate(cols) if c in _PAIR_ROLES}
        if pair_columns is None and {"id1", "id2"} <= set(by_name):
            roles = by_name  # columns renamed with dump_modify colname
        else:
            spec = tuple(LAMMPS_PAIR_COLUMNS if pair_columns is None else pair_columns)
            if len(spec) != len(cols):
                raise InputError(
                    f"{path}: {len(cols)} columns ({' '.join(cols)}) but pair_columns has "
                    f"{len(spec)} roles {spec}; pass pair_columns with one role per column"
                )
            roles = {r: i for i, r in enumerate(spec) if r in _PAIR_ROLES}
    if not {"id1", "id2"} <= set(roles):
        raise InputError(f"{path}: pair columns must include id1 and id2, got {sorted(roles)}")
    if "force" not in roles and not {"fx", "fy"} <= set(roles):
        raise InputError(
            f"{path}: pair columns need the normal force: 'force' or 'fx' and "
            f"'fy', got {sorted(roles)}"
        )
    if ("ftx" in roles) != ("fty" in roles):
        raise InputError(f"{path}: give both ftx and fty or neither")
    return roles


def _atom_columns(frame: DumpFrame, path) -> dict[str, int]:
    cols = frame.columns
    out = {}
    if "id" not in cols:
        raise InputError(f"{path}: atom dump needs an 'id' column, has {' '.join(cols)}")
    out["id"] = cols.index("id")
    for cx, cy, scaled in _POSITION_COLUMNS:
        if cx in cols and cy in cols:
            out["x"], out["y"], out["scaled"] = cols.index(cx), cols.index(cy), scaled
            break
    else:
        raise InputError(
            f"{path}: atom dump needs positions (x y, xu yu, xs ys or xsu ysu), "
            f"has {' '.join(cols)}"
        )
    if "radius" in cols:
        out["radius"] = cols.index("radius")
    elif "diameter" in cols:
        out["diameter"] = cols.index("diameter")
    else:
        raise InputError(
            f"{path}: atom dump needs a 'radius' or 'diameter' column, has {' '.join(cols)}"
        )
    for name in ("vx", "vy", "omegaz"):
        if name in cols:
            out[name] = cols.index(name)
    return out


def _lammps_snapshot(
    attractive,
    friction,
    atoms: DumpFrame,
    pairs: DumpFrame,
    atom_path,
    pair_path,
    pair_columns,
    length_scale,
    force_scale,
    time_scale,
    timestep,
) -> Snapshot:
    """One Snapshot from matching atom and pair dump frames (see :func:`read_lammps`)."""
    ids, pos, radii, vel, omega = _atom_arrays(atoms, atom_path, length_scale, time_scale)
    step = atoms.step
    atom = lambda k: f"atom id {int(ids[k])} at step {step}"  # noqa: E731
    check_lengths(atom_path, pos, radii, atom, unit="length units", scale=length_scale)
    box0 = atoms.box
    check_cell(
        atom_path,
        (box0.Lx, box0.Ly),
        radii,
        f"the box of step {step}",
        unit="length units",
        scale=length_scale,
    )
    roles = _pair_roles(pairs, pair_columns, pair_path)
    p = pairs.data
    row = lambda k: f"step {pairs.step} row {k + 1}"  # noqa: E731
    for name in ("force", "fx", "fy", "ftx", "fty"):
        if name in roles:
            check_finite(pair_path, name, p[:, roles[name]], row)
    where = _paired_atoms(p, roles, ids, pairs.step, atom_path, pair_path)
    box = Box(box0.Lx * length_scale, box0.Ly * length_scale, box0.xy, box0.periodic)
    pos = pos * length_scale
    radii = radii * length_scale
    # Unit normal from atom 1 to atom 2 (minimum image).
    d = box.min_image(pos[where[:, 1]] - pos[where[:, 0]])
    dist = vec2.norm(d)
    if np.any(dist == 0):
        k = int(np.flatnonzero(dist == 0)[0])
        a, b = int(ids[where[k, 0]]), int(ids[where[k, 1]])
        raise InputError(
            f"{pair_path}: {row(k)} pairs atoms {a} and {b}, which share the position "
            f"{pos[where[k, 0]].tolist()} m in {atom_path}"
        )
    n12 = d / dist[:, None] if len(d) else np.zeros((0, 2))
    t12 = np.stack([-n12[:, 1], n12[:, 0]], axis=1)
    rsum = radii[where[:, 0]] + radii[where[:, 1]]
    for name in ("force", "fx", "fy", "ftx", "fty"):
        if name in roles:
            check_forces(pair_path, name, p[:, roles[name]] * force_scale, rsum, row)
    _check_force_components(p, roles, pair_path, row)
    fn, keep = _normal_forces(p, roles, n12, force_scale, attractive, pair_path, pairs.step)
    ft = None
    if "ftx" in roles:
        ft_on_1 = np.stack([p[:, roles["ftx"]], p[:, roles["fty"]]], axis=1) * force_scale
        ft = -vec2.row_dot(ft_on_1, t12)  # force by 1 on 2 is -f_on_1
    sliding = None
    if friction is not None and ft is not None:
        # At the Coulomb limit |ft| = mu fn; LAMMPS applies the limit to a damped force,
        # so the dumped ratio sits up to ~1e-4 below mu.
        sliding = np.abs(ft) >= friction * fn * (1.0 - 1e-4)
    if keep is not None:
        where, fn, n12 = where[keep], fn[keep], n12[keep]
        ft = None if ft is None else ft[keep]
        sliding = None if sliding is None else sliding[keep]
    if timestep is not None:
        time = atoms.step * timestep * time_scale
    elif atoms.time is not None:
        time = atoms.time * time_scale
    else:
        time = 0.0
    snap = Snapshot.from_arrays(
        box=box,
        positions=pos,
        radii=radii,
        pairs=where,
        fn=fn,
        ft=ft,
        normal=n12,
        velocities=vel,
        omega=omega,
        step=atoms.step,
        time=time,
        metadata={
            "engine": "lammps",
            "source": {"atoms": os.fspath(atom_path), "pairs": os.fspath(pair_path)},
        },
        extra={"atom_id": ids},
        diagnostics={"dropped_attractive": 0 if keep is None else int((~keep).sum())},
    )
    if sliding is not None:
        snap = snap.with_(contacts=ContactSet(**{**snap.contacts.arrays(), "sliding": sliding}))
    return snap


#: |force| against the norm of (fx, fy): LAMMPS prints 10 digits by default, other
#: formats as few as 6 (%g); a larger relative difference is another quantity.
_COMPONENT_TOL = 1e-4


def _check_force_components(p: np.ndarray, roles, pair_path, row) -> None:
    """Refuse a ``force`` column that is not the magnitude of its ``fx, fy``."""
    if not ("force" in roles and "fx" in roles and "fy" in roles) or not len(p):
        return
    f = np.abs(p[:, roles["force"]])
    comp = vec2.hypot(p[:, roles["fx"]], p[:, roles["fy"]])
    scale = np.maximum(f, comp)
    off = np.abs(f - comp) > _COMPONENT_TOL * scale + 1e-300
    if np.any(off):
        k = int(np.flatnonzero(off)[0])
        raise InputError(
            f"{pair_path}: {row(k)} has force = {float(p[k, roles['force']])!r} but its "
            f"components fx = {float(p[k, roles['fx']])!r}, fy = {float(p[k, roles['fy']])!r} "
            f"have the magnitude {float(comp[k]):.10g} ({int(off.sum())} such row(s)); "
            "expected |force| = sqrt(fx^2 + fy^2) (check --pair-columns)"
        )


def _atom_arrays(atoms: DumpFrame, atom_path, length_scale, time_scale):
    """Atoms sorted by id: ids, centres and radii in dump units, velocities in SI."""
    ac = _atom_columns(atoms, atom_path)
    a = atoms.data
    ids = _as_int(a[:, ac["id"]], f"{atom_path} column id")
    order = np.argsort(ids, kind="stable")
    ids = ids[order]
    if np.any(np.diff(ids) == 0):
        dup = int(ids[np.argmax(np.diff(ids) == 0)])
        raise InputError(f"{atom_path}: atom id {dup} appears twice at step {atoms.step}")
    a = a[order]
    box0 = atoms.box
    if ac["scaled"]:
        s = np.stack([a[:, ac["x"]], a[:, ac["y"]]], axis=1) - 0.5
        pos = box0.cartesian(s)
    else:
        pos = np.stack([a[:, ac["x"]], a[:, ac["y"]]], axis=1) - atoms.origin
    radii = a[:, ac["radius"]] if "radius" in ac else 0.5 * a[:, ac["diameter"]]
    vel = None
    if "vx" in ac and "vy" in ac:
        vel = np.stack([a[:, ac["vx"]], a[:, ac["vy"]]], axis=1) * (length_scale / time_scale)
    omega = a[:, ac["omegaz"]] / time_scale if "omegaz" in ac else None
    return ids, pos, radii, vel, omega


def _paired_atoms(p: np.ndarray, roles, ids, step, atom_path, pair_path) -> np.ndarray:
    """(M, 2) indices into the sorted atoms of every pair's two atom ids."""
    pid = _as_int(
        np.stack([p[:, roles["id1"]], p[:, roles["id2"]]], axis=1), f"{pair_path} id columns"
    )
    where = np.searchsorted(ids, pid)
    where = np.minimum(where, len(ids) - 1)
    unknown = ids[where] != pid
    if np.any(unknown):
        bad = int(pid[unknown][0])
        raise InputError(
            f"{pair_path}: pair at step {step} names atom id {bad}, which is not in {atom_path}"
        )
    same = np.flatnonzero(pid[:, 0] == pid[:, 1])
    if same.size:
        k = int(same[0])
        raise InputError(
            f"{pair_path}: step {step} row {k + 1} pairs atom id {int(pid[k, 0])} with itself "
            f"(id1 = id2; {same.size} such row(s)); expected two different atoms"
        )
    return where


def _normal_forces(p: np.ndarray, roles, n12, force_scale, attractive, pair_path, step):
    """Normal forces fn, N, after the ``attractive`` policy, and the rows kept (or None)."""
    if "force" in roles:
        fn = p[:, roles["force"]] * force_scale
    else:
        # fx, fy act on atom 1 and push it away from atom 2: f_on_1 = -fn n12.
        fn = -vec2.row_dot(np.stack([p[:, roles["fx"]], p[:, roles["fy"]]], 1), n12) * force_scale
    keep = None
    if len(fn) and np.any(fn < 0):
        if attractive == "error":
            k = int(np.argmin(fn))
            raise InputError(
                f"{pair_path}: step {step} row {k} has an attractive normal force "
                f"{fn[k]:.6g} N; forcenet needs fn >= 0 (pass attractive='drop' or 'clip', "
                "--attractive in the CLI)"
            )
        if attractive == "drop":
            keep = fn >= 0
        else:
            fn = np.maximum(fn, 0.0)
    return fn, keep


def _steps(steps) -> str:
    """A short list of time steps for messages."""
    steps = list(steps)
    more = f" (+{len(steps) - 8} more)" if len(steps) > 8 else ""
    return (str(steps[:8]) + more) if steps else "none"


def read_lammps(
    atom_path,
    pair_path,
    *,
    pair_columns=None,
    length_scale: float = 1.0,
    force_scale: float = 1.0,
    time_scale: float = 1.0,
    timestep: float | None = None,
    attractive: str = "error",
    friction: float | None = None,
    unmatched: str = "warn",
) -> list[Snapshot]:
    """Snapshots from a LAMMPS granular atom dump and pair dump (see module docs).

    Parameters
    ----------
    atom_path : str or path-like
        ``dump custom`` file with ``id``, positions and ``radius``/``diameter``.
    pair_path : str or path-like
        ``dump local`` file with the two atom ids and the contact forces per row.
    pair_columns : sequence of str or dict, optional
        Role of each column of the pair dump, in order (roles ``id1, id2, force, fx,
        fy, ftx, fty``; any other name marks a column to ignore), or a dict
        ``{role: column name}``. Default: :data:`LAMMPS_PAIR_COLUMNS`, or the header
        names themselves when they already are roles (``dump_modify colname``).
    length_scale, force_scale, time_scale : float
        Factors converting LAMMPS units to m, N and s (1 for ``units si``).
    timestep : float, optional
        Integration time step (LAMMPS time units) to turn step counts into times;
        default ``ITEM: TIME`` when present, else 0.
    attractive : {"error", "drop", "clip"}
        What to do with pairs whose normal force is negative (damping or cohesion in a
        state that is not static): raise InputError (default), drop those pairs
        (their number goes to ``diagnostics["dropped_attractive"]``), or set fn = 0.
    friction : float, optional
        Coulomb coefficient; when given, contacts with ``|ft| >= (1 - 1e-4) friction fn``
        are flagged ``sliding``.
    unmatched : {"warn", "error", "drop"}
        Time steps present in only one of the two files (dumps written at different
        intervals): keep the common steps with a RuntimeWarning naming the others
        (default; ``forcenet convert`` makes it an error unless
        ``--unmatched-steps drop``), raise InputError naming them, or drop them with
        the warning too.

    Returns
    -------
    list of Snapshot
        One per time step present in both files, in file order; particle ``k`` is the
        atom with the k-th smallest id (``extra["atom_id"]``). The stress is the
        Love-Weber stress of the contacts.

    Raises
    ------
    FileFormatError
        A file is missing or not a well-formed LAMMPS dump.
    InputError
        Missing columns, unknown atom ids, attractive forces, no common time step.
    """
    for name, v in (
        ("length_scale", length_scale),
        ("force_scale", force_scale),
        ("time_scale", time_scale),
    ):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{name} must be > 0, got {v!r}")
    if attractive not in ("error", "drop", "clip"):
        raise InputError(f"attractive must be 'error', 'drop' or 'clip', got {attractive!r}")
    if friction is not None and not (np.isfinite(friction) and friction >= 0):
        raise InputError(f"friction must be >= 0, got {friction!r}")
    if timestep is not None and not (np.isfinite(timestep) and timestep > 0):
        raise InputError(f"timestep must be a finite number > 0, got {timestep!r}")
    if unmatched not in ("warn", "error", "drop"):
        raise InputError(f"unmatched must be 'warn', 'error' or 'drop', got {unmatched!r}")
    atoms = read_lammps_dump(atom_path)
    pairs = {f.step: f for f in read_lammps_dump(pair_path)}
    common = [f for f in atoms if f.step in pairs]
    if not common:
        raise InputError(
            f"no common time step: {atom_path} has {[f.step for f in atoms][:5]}, "
            f"{pair_path} has {list(pairs)[:5]}"
        )
    only_atoms = [f.step for f in atoms if f.step not in pairs]
    only_pairs = sorted(set(pairs) - {f.step for f in atoms})
    if only_atoms or only_pairs:
        msg = (
            f"time steps differ: {len(common)} common, {os.fspath(atom_path)} alone has "
            f"{_steps(only_atoms)}, {os.fspath(pair_path)} alone has {_steps(only_pairs)}"
        )
        if unmatched == "error":
            raise InputError(msg + "; dump both at the same steps (or drop the others)")
        warnings.warn(msg + f"; keeping the {len(common)} common step(s)", RuntimeWarning, 2)
    return [
        _lammps_snapshot(
            attractive,
            friction,
            f,
            pairs[f.step],
            atom_path,
            pair_path,
            pair_columns,
            length_scale,
            force_scale,
            time_scale,
            timestep,
        )
        for f in common
    ]

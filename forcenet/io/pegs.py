"""Snapshots from photoelastic experiments: the output of PeGS (Photoelastic Grain Solver).

User guide: ``docs/importers.md`` (section "PeGS"). PeGS (J. E. Kollmer,
github.com/jekollmer/PEGS; Daniels, Kollmer & Puckett, Rev. Sci. Instrum. 88, 051808,
2017) fits every disc's photoelastic image with contact forces and writes, per image,
``<image>_solved.mat`` holding the struct array ``pres`` (one element per disc). The
fields forcenet reads (from ``PeGSDiskPrep.m``, ``PeGSNeighbourFind.m``, ``disksolve.m``):

============== ========================================================================
``x, y``       centre in image pixels (``y`` grows downwards)
``r``          radius in pixels
``rm``         radius in metres (``r`` times the ``pxPerMeter`` setting, which is metres
               per pixel), giving the length scale
``z``          number of contacts of the disc
``neighbours`` per contact: the index (1-based) of the other disc, or a wall:
               -1 left, -2 right, -3 top, -4 bottom of the image
``betas``      per contact: direction from the centre to the contact, ``atan2(dy, dx)`` in
               image coordinates (walls: pi, 0, -pi/2, pi/2)
``forces``     per contact: magnitude ``f`` of the fitted force on this disc, N
``alphas``     per contact: angle between that force and the line of centres; PeGS's
               post-processing (``PeGSForceAdjMat.m``) takes ``f cos(alpha)`` as the normal
               and ``f sin(alpha)`` as the tangential force
``fitError``   residual of the disc's fit
============== ========================================================================

forcenet's conventions: physical coordinates with ``y`` up (the image is mirrored),
origin at the centre of the walls' box; the box is the walls' rectangle PeGS itself
assumes (``PeGSNeighbourFind.m``: the extreme disc edges), ``periodic=(False, False)``.

Each disc is fitted separately, so every disc-disc contact is measured twice, once from
each side. forcenet keeps, as PeGS's own adjacency matrix does, the contacts whose force
exceeds ``min_force`` on both sides, and stores the mean of the two measured force
vectors (by Newton's third law they estimate the same force); the two magnitudes are
kept in ``extra["pegs_f_i"]``, ``extra["pegs_f_j"]`` to show the measurement scatter.
Wall contacts are extra contacts of the disc with a wall, stored as forcenet's DEM stores
wall contacts: ``extra["wall_fn"]``, ``extra["wall_ft"]`` of shape (N, 4), columns
(x-low, x-high, y-low, y-high) = (left, right, bottom, top), normal from the disc to
the wall, ``ft`` along ``t = (-n_y, n_x)``, the force by the disc on the wall. The
stress is the Love-Weber sum of the disc-disc contacts plus the wall contacts (lever:
centre to contact point) over the box area (N/m per unit thickness).

The sign of the tangential component follows from PeGS's forward model
(``joForceImg.m`` / ``StressEngine.m``): the force at a contact runs along the chord
from the contact point to the point at angle ``b - pi + 2 alpha`` (``b = pi - beta``, the
engine's angle), which is the inward normal turned by ``alpha``; with the engine's axes
(first coordinate = image row, second = minus the column) and forcenet's y up this is
the force on the disc ``f (-cos(alpha) n - sin(alpha) t)``, ``n`` the outward normal,
``t = (-n_y, n_x)``. PeGS's ``forceBalance.m`` gives a disc with two contacts
``alpha_1 = acos(sin(d beta)) >= 0`` and ``alpha_2 = -alpha_1`` whatever the geometry,
so about half of those discs are not balanced by the saved values (their forces are not
along the common chord); the values are read as saved, and ``extra["pegs_imbalance"]``
holds every disc's ``|sum of contact forces| / sum of magnitudes`` so that users can
see (and drop) them.
"""

from __future__ import annotations

import math
import os

import numpy as np

from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.core.snapshot import Snapshot
from forcenet.errors import FileFormatError, InputError
from forcenet.io._common import MAX_FORCE_PER_LENGTH, check_finite, check_lengths

__all__ = ["read_pegs", "PEGS_FIELDS"]

#: Fields of PeGS's ``pres`` struct that read_pegs needs.
PEGS_FIELDS = ("x", "y", "r", "neighbours", "betas", "forces", "alphas")
_WALL_COLUMN = {-1: 0, -2: 1, -4: 2, -3: 3}  # left, right, bottom, top -> forcenet columns


def _load(path: str):
    try:
        from scipy.io import loadmat
        from scipy.io.matlab import MatReadError
    except ImportError:  # pragma: no cover - scipy is a dependency
        raise InputError("reading PeGS .mat files needs scipy") from None
    if not os.path.exists(path):
        raise FileFormatError(f"{path}: no such file")
    try:
        data = loadmat(path, squeeze_me=False, struct_as_record=True)
    except (MatReadError, ValueError, OSError, NotImplementedError) as exc:
        raise FileFormatError(
            f"{path}: not a MATLAB v5/v7 .mat file ({exc}); PeGS writes '*_solved.mat' "
            "(MATLAB v7.3/HDF5 files are not supported: re-save with save -v7)"
        ) from None
    structs = [k for k, v in data.items() if not k.startswith("__") and v.dtype.names]
    name = "pres" if "pres" in structs else (structs[0] if len(structs) == 1 else None)
    if name is None:
        raise InputError(
            f"{path}: expected PeGS's struct array 'pres' (disksolve output), found "
            f"{sorted(k for k in data if not k.startswith('__')) or 'nothing'}"
        )
    pres = data[name].ravel()
    missing = [f for f in PEGS_FIELDS if f not in pres.dtype.names]
    if missing:
        raise InputError(
            f"{path}: struct '{name}' lacks field(s) {', '.join(missing)} (has "
            f"{', '.join(pres.dtype.names)}); is this a PeGS *_solved.mat file?"
        )
    return name, pres


def _vec(rec, field) -> np.ndarray:
    v = np.asarray(rec[field], dtype=np.float64).ravel() if np.size(rec[field]) else np.zeros(0)
    return v


def _scalar(rec, field, path, k) -> float:
    v = _vec(rec, field)
    if v.size != 1:
        raise InputError(f"{path}: disc {k + 1} field {field} must be one number, has {v.size}")
    return float(v[0])


def read_pegs(
    path,
    *,
    length_scale: float | None = None,
    min_force: float = 0.0,
    params: dict | None = None,
    step: int = 0,
    time: float = 0.0,
) -> Snapshot:
    """A Snapshot from one PeGS ``*_solved.mat`` file (see module docs).

    Parameters
    ----------
    path : str or path-like
    length_scale : float, optional, m per pixel
        Default: from the discs' ``rm / r`` (PeGS's ``pxPerMeter`` setting).
    min_force : float, N
        A disc-disc contact is kept when both discs' fits give a force above this
        (PeGS's own post-processing uses 0.005 N); wall contacts when the disc's does.
    params : dict, optional
        Contact-law parameters stored as ``metadata["params"]``.
    step : int
    time : float, s

    Returns
    -------
    Snapshot
        Walled box (``periodic=(False, False)``), particle k = PeGS disc k + 1,
        ``extra["wall_fn"]``, ``extra["wall_ft"]`` (N, 4), ``extra["pegs_f_i"]``,
        ``extra["pegs_f_j"]`` (M,), ``extra["fit_error"]`` (N,).

    Raises
    ------
    FileFormatError
        Missing or unreadable file.
    InputError
        Missing fields, per-contact arrays of different lengths (inconsistent counts),
        neighbours that are not discs or walls, inconsistent length scale, contacts
        listed on one side only, attractive forces.

    Examples
    --------
    >>> import os
    >>> f = "tests/reference/pegs/Step09-0001_solved.mat"
    >>> s = read_pegs(f) if os.path.exists(f) else None
    >>> s is None or s.n_particles == 29
    True
    """
    path = os.fspath(path)
    if not (np.isfinite(min_force) and min_force >= 0):
        raise InputError(f"min_force must be >= 0 N, got {min_force!r}")
    name, pres = _load(path)
    n = pres.size
    if n == 0:
        raise InputError(f"{path}: '{name}' holds no discs")
    x, y, r, s = _disc_geometry(path, pres, length_scale)
    rows_a, imbalance = _contact_rows(path, pres, r * s)

    cx = 0.5 * ((x - r).min() + (x + r).max())
    cy = 0.5 * ((y - r).min() + (y + r).max())
    lx = float(np.ptp(np.r_[x - r, x + r]) * s)
    ly = float(np.ptp(np.r_[y - r, y + r]) * s)
    box = Box(lx, ly, 0.0, (False, False))
    pos = np.stack([(x - cx) * s, -(y - cy) * s], axis=1)
    radii = r * s

    wall = rows_a[:, 1] < 0
    wall_fn, wall_ft = _wall_forces(rows_a[wall], n, min_force)
    pi_, pj_, fn, ft, nrm, f_i, f_j = _disc_contacts(path, rows_a[~wall], n, pos, min_force)
    sig = _love_weber_stress(pos, radii, pi_, pj_, fn, ft, nrm, wall_fn, wall_ft)
    meta = {"engine": "pegs", "source": {"file": path, "struct": name}, "length_scale_m_per_px": s}
    if params:
        meta["params"] = dict(params)
    fit = (
        np.array([_vec(p, "fitError")[0] if _vec(p, "fitError").size else np.nan for p in pres])
        if "fitError" in pres.dtype.names
        else np.full(n, np.nan)
    )
    return Snapshot.from_arrays(
        box=box,
        positions=pos,
        radii=radii,
        pairs=np.stack([pi_, pj_], axis=1),
        fn=fn,
        ft=ft,
        normal=nrm,
        image=np.zeros((pi_.size, 2), np.int64),
        stress=sig / box.area,
        step=int(step),
        time=float(time),
        metadata=meta,
        extra={
            "wall_fn": wall_fn,
            "wall_ft": wall_ft,
            "pegs_f_i": f_i,
            "pegs_f_j": f_j,
            "fit_error": fit,
            "pegs_imbalance": imbalance,
        },
    )


def _disc_geometry(path: str, pres, length_scale: float | None):
    """Disc centres and radii in pixels, and the length scale in m per pixel."""
    x = np.array([_scalar(p, "x", path, k) for k, p in enumerate(pres)])
    y = np.array([_scalar(p, "y", path, k) for k, p in enumerate(pres)])
    r = np.array([_scalar(p, "r", path, k) for k, p in enumerate(pres)])
    for name, v in (("x", x), ("y", y), ("r", r)):
        check_finite(path, f"field {name}", v, lambda k: f"disc {k + 1}")
    if np.any(r <= 0):
        raise InputError(f"{path}: radii must be > 0 px, got min {r.min()!r}")
    if length_scale is None:
        if "rm" not in pres.dtype.names:
            raise InputError(f"{path}: no field rm (radius in m); pass length_scale (m per px)")
        rm = np.array([_scalar(p, "rm", path, k) for k, p in enumerate(pres)])
        ratio = rm / r
        if not np.all(ratio > 0) or np.ptp(ratio) > 1e-9 * ratio.mean():
            raise InputError(
                f"{path}: rm / r (m per pixel) is not one positive number "
                f"(range {ratio.min():.6g}..{ratio.max():.6g}); wrong units in rm? pass "
                "length_scale"
            )
        length_scale = float(ratio.mean())
    elif not (np.isfinite(length_scale) and length_scale > 0):
        raise InputError(f"length_scale must be > 0 m per pixel, got {length_scale!r}")
    check_lengths(
        path,
        np.stack([x, y], axis=1),
        r,
        lambda k: f"disc {k + 1} (fields x, y, r)",
        unit="px",
        scale=length_scale,
    )
    return x, y, r, float(length_scale)


def _contact_rows(path: str, pres, radii):
    """Per-disc contact rows (disc, other, Fx, Fy, nx, ny, f) and each disc's imbalance.

    ``radii`` (m) bound the forces: at most ``MAX_FORCE_PER_LENGTH`` N per m of
    ``r1 + r2`` (``2 r`` for a wall contact)."""
    n = pres.size
    rows = []  # (disc, other, Fx, Fy, nx, ny, f): force on the disc in physical coordinates
    imbalance = np.full(n, np.nan)
    for k, p in enumerate(pres):
        nb, be, fo, al = (_vec(p, f) for f in ("neighbours", "betas", "forces", "alphas"))
        if not (nb.size == be.size == fo.size == al.size):
            raise InputError(
                f"{path}: disc {k + 1} lists {nb.size} neighbours, {be.size} betas, "
                f"{fo.size} forces, {al.size} alphas (inconsistent counts; was the disc "
                "solved?)"
            )
        if "z" in pres.dtype.names and _vec(p, "z").size == 1 and int(_vec(p, "z")[0]) != nb.size:
            raise InputError(
                f"{path}: disc {k + 1} has z = {int(_vec(p, 'z')[0])} but {nb.size} neighbours"
            )
        for m, b, f, a in zip(nb, be, fo, al):
            m = int(m)
            if not (m in _WALL_COLUMN or 1 <= m <= n) or m == k + 1:
                raise InputError(
                    f"{path}: disc {k + 1} has neighbour {m}; expected a disc 1..{n} or a "
                    "wall -1..-4"
                )
            if f < 0 or not np.isfinite(f):
                raise InputError(f"{path}: disc {k + 1} has force {f!r}; PeGS forces are >= 0 N")
            for name, v in (("betas", b), ("alphas", a)):
                if not math.isfinite(float(v)):
                    raise InputError(
                        f"{path}: disc {k + 1} has {name} entry {float(v)!r} (contact with "
                        f"{m}); expected a finite angle in radians"
                    )
            reach = float(radii[k]) + (float(radii[m - 1]) if m > 0 else float(radii[k]))
            limit = MAX_FORCE_PER_LENGTH * reach
            if f > limit:
                other = f"disc {m}" if m > 0 else f"wall {m}"
                raise InputError(
                    f"{path}: disc {k + 1} has forces entry {float(f)!r} N (contact with "
                    f"{other}), above {MAX_FORCE_PER_LENGTH:g} N per m of r1 + r2 "
                    f"({limit:.3g} N); not a contact force (is the force unit right?)"
                )
            # math's scalar cos/sin (the C library's), not numpy's CPU-dispatched loops
            ca, sa = math.cos(float(a)), math.sin(float(a))
            cb, sb = math.cos(float(b)), math.sin(float(b))
            nx, ny = cb, -sb  # outward normal, image -> physical (y up)
            tx, ty = -ny, nx  # forcenet's tangent t = (-n_y, n_x)
            fx = f * (-ca * nx - sa * tx)  # force on the disc (module docs)
            fy = f * (-ca * ny - sa * ty)
            rows.append((k, m, fx, fy, nx, ny, f))
        if fo.size:
            last = np.array(rows[-fo.size :])
            net = math.hypot(float(last[:, 2].sum()), float(last[:, 3].sum()))
            imbalance[k] = net / max(fo.sum(), 1e-300)
    return np.array(rows, dtype=np.float64).reshape(-1, 7), imbalance


def _wall_forces(rows: np.ndarray, n: int, min_force: float):
    """Normal and tangential forces (N, 4) by every disc on the four walls."""
    wall_fn = np.zeros((n, 4))
    wall_ft = np.zeros((n, 4))
    for k, m, fx, fy, nx, ny, f in rows:
        if f <= min_force:
            continue
        col = _WALL_COLUMN[int(m)]
        # force by the disc on the wall = minus the force on the disc
        wall_fn[int(k), col] = -(fx * nx + fy * ny)
        wall_ft[int(k), col] = -(fx * -ny + fy * nx)
    return wall_fn, wall_ft


def _disc_contacts(path: str, dd: np.ndarray, n: int, pos: np.ndarray, min_force: float):
    """Disc-disc contacts (pairs, mean fn, ft, normal, both sides' f) above ``min_force``."""
    i0, j0 = dd[:, 0].astype(np.int64), dd[:, 1].astype(np.int64) - 1
    key = np.minimum(i0, j0) * (n + 1) + np.maximum(i0, j0)
    order = np.lexsort((i0 > j0, key))
    key, dd, i0, j0 = key[order], dd[order], i0[order], j0[order]
    uk, start, count = np.unique(key, return_index=True, return_counts=True)
    if np.any(count != 2):
        k = int(np.flatnonzero(count != 2)[0])
        a, b = divmod(int(uk[k]), n + 1)
        raise InputError(
            f"{path}: contact {a + 1}-{b + 1} is listed {count[k]} time(s); PeGS lists every "
            "disc-disc contact once from each disc (inconsistent counts)"
        )
    lo, hi = dd[start], dd[start + 1]  # lo: the row of the smaller id (i), hi: of j
    f_i, f_j = lo[:, 6], hi[:, 6]
    keep = (f_i > min_force) & (f_j > min_force)
    # force by i on j: -(force on i) from i's fit, +(force on j) from j's fit; mean of both
    F = 0.5 * (-lo[:, 2:4] + hi[:, 2:4])
    pi_, pj_ = i0[start], j0[start]
    branch = pos[pj_] - pos[pi_]
    dist = vec2.norm(branch)
    nrm = branch / dist[:, None]
    fn = vec2.row_dot(F, nrm)
    ft = vec2.row_dot(F, np.stack([-nrm[:, 1], nrm[:, 0]], axis=1))
    if np.any(fn[keep] < 0):
        k = int(np.flatnonzero(keep & (fn < 0))[0])
        raise InputError(
            f"{path}: contact {pi_[k] + 1}-{pj_[k] + 1} has an attractive mean normal force "
            f"{fn[k]:.4g} N (|alpha| > 90 deg?); raise min_force to drop it"
        )
    return pi_[keep], pj_[keep], fn[keep], ft[keep], nrm[keep], f_i[keep], f_j[keep]


def _love_weber_stress(pos, radii, pi_, pj_, fn, ft, nrm, wall_fn, wall_ft) -> np.ndarray:
    """Love-Weber sum (2, 2), N m, of disc-disc and wall contacts, compression > 0."""
    f_vec = fn[:, None] * nrm + ft[:, None] * np.stack([-nrm[:, 1], nrm[:, 0]], axis=1)
    sig = vec2.outer_sum(f_vec, pos[pj_] - pos[pi_])
    wn = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])
    for col in range(4):
        nw = wn[col]
        tw = np.array([-nw[1], nw[0]])
        fw = wall_fn[:, col, None] * nw + wall_ft[:, col, None] * tw
        sig += vec2.outer_sum(fw, radii[:, None] * nw)
    return sig

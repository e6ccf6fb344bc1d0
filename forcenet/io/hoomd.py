"""Plain HOOMD-blue GSD files (``gsd.hoomd``) of 2D disc packings: contacts from the
geometry, forces from a stated linear law.

A HOOMD trajectory stores the particles (``particles/position``, ``particles/diameter``)
and the periodic box (``configuration/box``), not the contact forces. :func:`read_hoomd`
therefore rebuilds each frame's contact network from the geometry and assigns the
forces by a law the user states:

- a contact is every pair of discs that overlap, ``|r_j - r_i| < (d_i + d_j) / 2``
  (minimum image in the periodic box, HOOMD's tilt factor ``xy`` included);
- its normal force is ``fn = kn * overlap`` with ``overlap = (d_i + d_j) / 2 -
  |r_j - r_i|`` (m) and the normal stiffness ``kn`` (N/m) given by the user; the
  tangential force is 0 (HOOMD's granular pair potentials keep no tangential history
  in the file);
- the stress is the Love-Weber stress of these forces over the box area (N/m).

These forces are those of the stated law, not of the run that wrote the file: the
network (who touches whom, degrees, cycles, rigidity) is the file's own, the force
values are as exact as the law is for the run. The law is recorded in each frame's
metadata (``metadata["force_law"]``). Lengths are multiplied by ``length_scale`` to
give metres (HOOMD units are the user's).
"""

from __future__ import annotations

import os

import numpy as np

from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.core.snapshot import Snapshot
from forcenet.errors import FileFormatError, InputError
from forcenet.io._common import check_cell, check_finite, check_lengths

__all__ = ["read_hoomd"]

#: Largest |z| (relative to the box's Ly) a position of a "2D" frame may have.
_Z_TOL = 1e-9


def _frames(path: str):
    """The frames of a HOOMD GSD file (one line naming the file when it is not one)."""
    import gsd.hoomd

    if not os.path.isfile(path):
        raise FileFormatError(f"{path}: no such file")
    try:
        with gsd.hoomd.open(path, "r") as f:
            return [f[k] for k in range(len(f))]
    except (RuntimeError, OSError, ValueError, KeyError) as exc:
        raise FileFormatError(f"{path}: not a readable HOOMD GSD file ({exc})") from None


def _has_diameters(path: str) -> bool:
    """Whether the file stores ``particles/diameter`` (else gsd.hoomd fills in 1.0)."""
    import gsd.fl

    with gsd.fl.open(path, "r") as f:
        return any(f.chunk_exists(k, "particles/diameter") for k in range(f.nframes))


def _box(path: str, k: int, box, length_scale: float) -> Box:
    lx, ly, lz, xy = (float(v) for v in np.asarray(box, float)[:4])
    if not (np.isfinite([lx, ly, xy]).all() and lx > 0 and ly > 0):
        raise InputError(
            f"{path} frame {k}: configuration/box {list(map(float, box))} has no positive "
            "finite Lx, Ly"
        )
    return Box(lx * length_scale, ly * length_scale, xy, (True, True))


def _pairs(box: Box, pos: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(M, 2) ids i < j of every overlapping pair (minimum image), sorted.

    Candidates are the pairs within ``2 max(r)`` of each other in the cell or one of its
    8 neighbouring images (k-d trees; the tilt is in the image shifts), then kept when
    the minimum-image distance is below the sum of the radii."""
    from scipy.spatial import cKDTree

    n = pos.shape[0]
    if n < 2:
        return np.zeros((0, 2), np.int64)
    reach = 2.0 * float(radii.max())
    tree = cKDTree(pos)
    cand = []
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            shift = box.shift(np.array([[a, b]], dtype=np.float64))[0]
            m = tree.sparse_distance_matrix(cKDTree(pos + shift), reach, output_type="ndarray")
            cand.append(np.stack([m["i"], m["j"]], axis=1).astype(np.int64))
    c = np.concatenate(cand)
    c = np.unique(np.sort(c[c[:, 0] != c[:, 1]], axis=1), axis=0)
    if c.size == 0:
        return np.zeros((0, 2), np.int64)
    d = box.min_image(pos[c[:, 1]] - pos[c[:, 0]])
    return c[vec2.norm(d) < radii[c[:, 0]] + radii[c[:, 1]]]


def read_hoomd(
    path,
    *,
    kn: float,
    length_scale: float = 1.0,
    params: dict | None = None,
) -> list[Snapshot]:
    """Every frame of a 2D HOOMD GSD file as a Snapshot (see the module docs).

    Parameters
    ----------
    path : str or path-like
        A ``gsd.hoomd`` trajectory with ``configuration/dimensions`` 2 (or all z = 0),
        ``particles/position`` and ``particles/diameter``.
    kn : float, N/m
        Normal stiffness of the stated linear law ``fn = kn * overlap``.
    length_scale : float
        The file's length unit in m (1: the file is in metres).
    params : dict, optional
        Further contact-law parameters stored as ``metadata["params"]`` (with ``kn``).

    Returns
    -------
    list of Snapshot
        Particle k is the file's particle k; contacts ``i < j`` of the overlapping
        pairs, ``fn = kn * overlap``, ``ft = 0``; ``step`` from ``configuration/step``.

    Raises
    ------
    FileFormatError
        The file cannot be read as a HOOMD GSD file.
    InputError
        ``kn`` or ``length_scale`` not a finite number > 0, a frame that is not 2D,
        non-finite or out-of-box positions.

    Examples
    --------
    >>> import os, tempfile, gsd.hoomd
    >>> from forcenet.io.hoomd import read_hoomd
    >>> path = os.path.join(tempfile.mkdtemp(), "two.gsd")
    >>> fr = gsd.hoomd.Frame()
    >>> fr.configuration.box = [4.0, 4.0, 0.0, 0.0, 0.0, 0.0]
    >>> fr.configuration.dimensions = 2
    >>> fr.particles.N = 2
    >>> fr.particles.position = [[0.0, 0.0, 0.0], [0.9, 0.0, 0.0]]
    >>> fr.particles.diameter = [1.0, 1.0]  # HOOMD's default: gsd stores no chunk
    >>> with gsd.hoomd.open(path, "w") as f:
    ...     f.append(fr)
    >>> s = read_hoomd(path, kn=1000.0)[0]
    >>> len(s.contacts), round(float(s.contacts.fn[0]), 3)  # positions are float32
    (1, 100.0)
    """
    path = os.fspath(path)
    for name, v in (("kn", kn), ("length_scale", length_scale)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (np.isfinite(v) and v > 0):
            raise InputError(f"{path}: {name} must be a finite number > 0, got {v!r}")
    frames = _frames(path)
    if not frames:
        raise FileFormatError(f"{path}: holds no frames")
    # gsd.hoomd omits a chunk equal to its default: no particles/diameter means every
    # diameter is HOOMD's default 1.0 (recorded in the metadata)
    default_d = not _has_diameters(path)
    out = []
    law = {"kind": "linear", "kn": float(kn), "tangential": 0.0, "contacts": "overlap"}
    for k, fr in enumerate(frames):
        where = f"{path} frame {k}"
        box = _box(path, k, fr.configuration.box, length_scale)
        raw = np.asarray(fr.particles.position, dtype=np.float64).reshape(-1, 3)
        dims = int(fr.configuration.dimensions or 3)
        if dims != 2 and np.any(np.abs(raw[:, 2]) > _Z_TOL * box.Ly / length_scale):
            raise InputError(
                f"{where}: a 3D frame (dimensions {dims}, z up to "
                f"{float(np.max(np.abs(raw[:, 2]))):.6g}); forcenet reads 2D disc packings"
            )
        pos = raw[:, :2] * length_scale
        radii = np.asarray(fr.particles.diameter, dtype=np.float64).reshape(-1) * (
            0.5 * length_scale
        )
        check_finite(where, "particles/position", pos, lambda q: f"particle {q}")
        check_lengths(where, pos, radii, lambda q: f"particle {q}")
        check_cell(where, (box.Lx, box.Ly), radii, "the box")
        pairs = _pairs(box, pos, radii)
        if len(pairs):
            d = box.min_image(pos[pairs[:, 1]] - pos[pairs[:, 0]])
            overlap = radii[pairs[:, 0]] + radii[pairs[:, 1]] - vec2.norm(d)
            fn = kn * overlap
        else:
            fn = np.zeros(0)
        meta = {
            "engine": "hoomd",
            "source": {"file": path, "frame": k},
            "force_law": law,
            "diameters": "HOOMD default 1.0 (no particles/diameter chunk)"
            if default_d
            else "particles/diameter",
            "params": {**(params or {}), "kn": float(kn)},
        }
        out.append(
            Snapshot.from_arrays(
                box=box,
                positions=box.wrap(pos),
                radii=radii,
                pairs=pairs,
                fn=fn,
                ft=np.zeros(len(pairs)),
                step=int(fr.configuration.step or 0),
                metadata=meta,
            )
        )
    return out

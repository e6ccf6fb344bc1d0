"""Starting the DEM engine from a packing made elsewhere (another code, an experiment,
an earlier forcenet run): contact-law parameters, centre correction, spring state.

:meth:`sims.dem.engine.DEMEngine.from_snapshot` uses these pieces:

- :func:`params_for` - the :class:`~sims.dem.engine.DEMParams` of a snapshot
  (``metadata["params"]`` merged with the caller's);
- :func:`refine_positions` - the smallest correction of the centres that makes every
  imported contact's overlap equal ``fn / kn`` (and keeps pairs that were not in
  contact apart). Files that print 6 digits (YADE's exporters) give centres that are
  off by a few per cent of an overlap; without the correction the engine would start
  from forces that are not the imported ones;
- :func:`spring_elongations` - the tangential spring state ``s = -ft / kt`` of every
  contact, so that the engine's first force evaluation returns the imported
  tangential forces (forcenet's sign: ``ft = -kt s``, see ``sims/dem/kernels/_linear_law.py``).
"""

from __future__ import annotations

import math

import numpy as np

from forcenet.core import vec2
from forcenet.core.snapshot import Snapshot
from forcenet.errors import InputError

__all__ = ["params_for", "refine_positions", "spring_elongations", "contact_keys"]

# metadata["params"] keys other engines and importers use for the DEMParams fields
_ALIASES = {
    "E": ("E", "youngs_modulus", "young"),
    "kt_ratio": ("kt_ratio", "kt_kn", "kt_over_kn", "stiffness_ratio"),
    "mu": ("mu", "friction"),
}


def params_for(snapshot: Snapshot, params, param_type, *, source: str | None = None):
    """DEM parameters for continuing ``snapshot``.

    Parameters
    ----------
    snapshot : Snapshot
    params : DEMParams, dict or None
        A DEMParams is used as it is. A dict (or None) overrides the values found in
        ``snapshot.metadata["params"]`` (any DEMParams field; ``E``, ``kt_ratio`` and
        ``mu`` also under the aliases of :mod:`forcenet.stiffness.law`).
    param_type : type
        The DEMParams class (passed in so this module does not import the engine).
    source : str, optional
        How the user named the packing and how they set a parameter, for the messages:
        the command line passes ``"--from FILE"`` and the hint is ``--set E=VALUE``
        instead of ``params={'E': ...}``.

    Returns
    -------
    DEMParams

    Raises
    ------
    InputError
        No contact modulus ``E`` anywhere, or an unknown parameter name.
    """
    if isinstance(params, param_type):
        return params
    if params is not None and not isinstance(params, dict):
        raise InputError(f"params must be a DEMParams or a dict, got {type(params).__name__}")
    names = set(param_type.__dataclass_fields__)
    stored = dict(snapshot.metadata.get("params", {}) or {})
    found = {k: v for k, v in stored.items() if k in names}
    for field, keys in _ALIASES.items():
        if field not in found:
            for k in keys:
                if stored.get(k) is not None:
                    found[field] = stored[k]
                    break
    found.update(params or {})
    unknown = set(found) - names
    if unknown:
        raise InputError(f"unknown DEM parameter(s) {sorted(unknown)}; expected {sorted(names)}")
    if "E" not in found:
        engine = (snapshot.metadata or {}).get("engine")
        what = f"the {engine} packing" if engine else "the packing"
        if source is None:
            raise InputError(
                f"no contact modulus: {what}'s metadata['params'] has no 'E'; pass "
                "params={'E': ...} (Pa; kn = E 2 r1 r2 / (r1 + r2))"
            )
        also = (
            f", or store it at import with `forcenet convert --from {engine} ... --param E=VALUE`"
            if engine in ("yade", "pegs")
            else ""
        )
        raise InputError(
            f"{source}: no contact modulus: {what} records no 'E' among its parameters; "
            f"pass --set E=VALUE (Pa; kn = E 2 r1 r2 / (r1 + r2)){also}"
        )
    return param_type(**found)


def contact_keys(i, j) -> np.ndarray:
    """One int64 key per unordered pair ``(i, j)`` (the smaller id in the high bits).

    Parameters
    ----------
    i, j : array_like of int
        Particle ids of each pair (same shape), each < 2**31.

    Returns
    -------
    numpy.ndarray
        int64 keys, one per pair, equal for ``(i, j)`` and ``(j, i)``.
    """
    i = np.asarray(i, np.int64)
    j = np.asarray(j, np.int64)
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    return lo * (1 << 31) + hi


def _kn(E, ri, rj):
    return E * 2.0 * ri * rj / (ri + rj)


def _cbrt(x) -> np.ndarray:
    """Cube root of ``x >= 0`` from IEEE operations only (the same bits on every CPU).

    ``x = t 2^(3q)`` with ``t`` in [1/8, 1) (``frexp`` and ``ldexp`` are exact), then
    Newton's iteration ``y <- (2 y + t / y^2) / 3`` from a fixed start, which converges
    to the last bit in 7 steps on that interval; numpy's ``cbrt`` and ``**`` are
    CPU-dispatched approximations that differ between AVX2 and AVX-512.
    """
    x = np.asarray(x, np.float64)
    m, e = np.frexp(x)  # x = m 2^e, m in [0.5, 1)
    q = np.floor_divide(e, 3)
    t = np.ldexp(m, e - 3 * q - 3)  # e - 3q in {0, 1, 2}: t in [1/16, 1/2)
    y = np.full_like(t, 0.5)
    for _ in range(8):
        y = (2.0 * y + t / (y * y)) / 3.0
    out = np.ldexp(y, q + 1)
    return np.where(x > 0, out, 0.0)


def _overlap_of(fn, E, ri, rj, contact_law, poisson):
    """Overlap (m) at which the contact law gives the normal force ``fn`` (N)."""
    fn = np.maximum(fn, 0.0)
    if contact_law == "hertz_mindlin":
        # fn = 4/3 E* sqrt(R*) ov^(3/2), E* = E / (2 (1 - nu^2)) (docs/contact-laws.md)
        estar = E / (2.0 * (1.0 - poisson * poisson))
        cube_root = _cbrt(0.75 * fn / (estar * np.sqrt(ri * rj / (ri + rj))))
        return cube_root * cube_root
    return fn / _kn(E, ri, rj)


def refine_positions(
    snapshot: Snapshot,
    E: float,
    *,
    apart=None,
    positions=None,
    iterations: int = 4,
    rtol: float = 1e-9,
    contact_law: str = "linear",
    poisson: float = 0.3,
):
    """Smallest centre correction giving every contact the overlap ``fn / kn``
    (Hertz-Mindlin, ``contact_law="hertz_mindlin"``: the Hertz overlap of ``fn``).

    Solves ``n_c . (du_j - du_i) = d*_c - d_c`` for all contacts ``c`` in the least-norm
    sense (``scipy.sparse.linalg.lsqr``; a frictional packing has fewer contacts than
    degrees of freedom, so the solution is exact), with the target centre distance
    ``d* = r_i + r_j - fn / kn`` and ``kn = E 2 r_i r_j / (r_i + r_j)``; repeated
    (Newton) until the distances agree to ``rtol`` of ``r_i + r_j``. Pairs listed in
    ``apart`` get the target ``(r_i + r_j)(1 + 1e-9)`` (just apart).

    Parameters
    ----------
    snapshot : Snapshot
        Periodic cell, radii and contacts (``i, j, image, fn``).
    E : float, Pa
    apart : (K, 4) array_like of int, optional
        Pairs that must not overlap, rows ``(i, j, image_x, image_y)`` (periodic image
        of j).
    positions : (N, 2) array_like, m, optional
        Start from these centres instead of the snapshot's.
    iterations : int
        Largest number of Newton iterations.
    rtol : float
        Tolerance on the centre distances, relative to ``r_i + r_j``.
    contact_law : {"linear", "hertz_mindlin"}, default "linear"
        The law whose overlap ``fn`` asks for.
    poisson : float, default 0.3
        Poisson's ratio (Hertz-Mindlin only).

    Returns
    -------
    positions : (N, 2) ndarray of float64, m
    info : dict
        ``max_shift`` (m), ``max_shift_over_overlap`` (largest shift over the median
        overlap), ``residual`` (largest |d - d*| / (r_i + r_j) left),
        ``residual_over_overlap`` (that residual over the median overlap the law asks
        for: above ~0.5 no centres in this cell give the forces), ``iterations``.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import lsqr

    box = snapshot.box
    c = snapshot.contacts
    r = snapshot.radii
    n = snapshot.n_particles
    x0 = np.array(snapshot.positions if positions is None else positions, dtype=np.float64)
    i, j, img = c.i, c.j, c.image
    rs = r[i] + r[j]
    target = rs - _overlap_of(c.fn, E, r[i], r[j], contact_law, poisson)
    if apart is not None and len(apart):
        ap = np.asarray(apart, np.int64).reshape(-1, 4)
        i = np.concatenate([i, ap[:, 0]])
        j = np.concatenate([j, ap[:, 1]])
        img = np.concatenate([img, ap[:, 2:4]])
        rs_ap = r[ap[:, 0]] + r[ap[:, 1]]
        rs = np.concatenate([rs, rs_ap])
        target = np.concatenate([target, rs_ap * (1.0 + 1e-9)])
    x = x0.copy()
    m = i.size
    resid = 0.0
    k = 0
    for k in range(1, int(iterations) + 1):  # noqa: B007 (k is reported)
        br = x[j] - x[i] + box.shift(img)
        d = vec2.norm(br)
        resid = float(np.max(np.abs(d - target) / rs)) if m else 0.0
        if resid <= rtol:
            break
        nrm = br / d[:, None]
        rows = np.repeat(np.arange(m), 4)
        cols = np.stack([2 * j, 2 * j + 1, 2 * i, 2 * i + 1], axis=1).ravel()
        vals = np.stack([nrm[:, 0], nrm[:, 1], -nrm[:, 0], -nrm[:, 1]], axis=1).ravel()
        B = coo_matrix((vals, (rows, cols)), shape=(m, 2 * n)).tocsr()
        du = lsqr(B, target - d, atol=1e-15, btol=1e-15, iter_lim=20 * (2 * n + m))[0]
        x = x + du.reshape(n, 2)
    br = x[j] - x[i] + box.shift(img)
    d = vec2.norm(br)
    resid = float(np.max(np.abs(d - target) / rs)) if m else 0.0
    shift = vec2.norm(x - x0)
    ov = np.median(c.overlap[c.overlap > 0]) if np.any(c.overlap > 0) else math.nan
    # the residual in units of the overlaps the law asks for (0 for a solved system)
    wanted = (rs - target)[: c.i.size] / rs[: c.i.size]
    typical = float(np.median(wanted[wanted > 0])) if np.any(wanted > 0) else math.nan
    info = {
        "max_shift": float(shift.max()),
        "max_shift_over_overlap": float(shift.max() / ov) if ov == ov else math.nan,
        "residual": resid,
        "residual_over_overlap": resid / typical if typical == typical else math.nan,
        "iterations": k,
    }
    return x, info


def spring_elongations(
    snapshot: Snapshot, kt_ratio: float, E: float, mu: float, contact_law: str = "linear"
):
    """Tangential spring state ``s = -ft / kt`` of every contact (forcenet's sign).

    A tangential force beyond the Coulomb limit ``mu fn`` of the new law (another
    friction coefficient, or rounding in the file) is put on the cone first. With
    ``contact_law="hertz_mindlin"`` the state is the tangential force itself (N).

    Parameters
    ----------
    snapshot : Snapshot
        Radii (m) and contacts (``i, j, fn, ft``, N/m).
    kt_ratio : float
        Tangential over normal stiffness, kt / kn (linear law).
    E : float, Pa
        Contact modulus: ``kn = E 2 r_i r_j / (r_i + r_j)`` (linear law).
    mu : float
        Friction coefficient of the new law (the Coulomb cone).
    contact_law : {"linear", "hertz_mindlin"}, default "linear"
        The law whose tangential state is returned.

    Returns
    -------
    spring : (M,) ndarray of float64, m
    capped : int
        Number of contacts put back on the cone.
    """
    c = snapshot.contacts
    r = snapshot.radii
    kt = kt_ratio * _kn(E, r[c.i], r[c.j])
    fmax = mu * np.maximum(c.fn, 0.0)
    ft = np.clip(c.ft, -fmax, fmax)
    capped = int(np.count_nonzero(np.abs(c.ft) > fmax * (1 + 1e-12) + 1e-300))
    if contact_law == "hertz_mindlin":
        return ft, capped
    return -ft / kt, capped

"""Seeded synthetic packings and trajectories for tests, docs and examples.

These are *not* simulations: :func:`make_packing` places discs on a jittered,
polydisperse triangular lattice and gives every overlapping neighbour pair a contact
whose normal force is proportional to its overlap (a linear spring law), scaled so
the Love-Weber pressure equals the requested one. The geometry is consistent
(``i < j``, minimum-image branch vectors, overlaps, contact points, ``fn > 0``), the
forces are not in mechanical equilibrium. :func:`scaled_sequence` then grows the
forces exactly as the preferential-growth rule predicts (Eq. 5 of the paper,
``f(p) = f0 p / p0``; per principal direction, Eq. 6), optionally with
multiplicative noise, so the analyses have a ground truth.

Examples
--------
>>> from forcenet.io.synthetic import make_packing, scaled_sequence
>>> s = make_packing(100, seed=1)
>>> s.n_particles, round(s.pressure, 6)
(100, 1000.0)
>>> seq = scaled_sequence(s, [1000.0, 1100.0])
>>> bool(np.allclose(seq[1].contacts.fn, 1.1 * s.contacts.fn, rtol=1e-12, atol=0))
True
"""

from __future__ import annotations

import math

import numpy as np

from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot, love_weber_stress
from forcenet.errors import InputError

__all__ = ["make_packing", "scaled_sequence", "make_scaled_trajectory"]


def _lattice_shape(n: int, aspect: float) -> tuple[int, int]:
    """Columns and (even) rows of a triangular lattice with at least n sites."""
    # A row holds nx sites spaced a; rows are a*sqrt(3)/2 apart, so Lx/Ly = aspect needs
    # nx = aspect * ny * sqrt(3)/2 and nx * ny ~ n.
    ny = max(2, 2 * round(math.sqrt(2.0 * n / (aspect * math.sqrt(3.0))) / 2))
    nx = max(2, math.ceil(n / ny))
    return nx, ny


def _overlapping_pairs(box: Box, pos: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(M, 2) ids i < j of all pairs with ``r_i + r_j > |min_image(r_j - r_i)|``."""
    n = pos.shape[0]
    reach = 2.0 * radii.max()
    if box.xy == 0.0 and all(box.periodic):
        from scipy.spatial import cKDTree

        shifted = box.wrap(pos) + np.array([box.Lx, box.Ly]) / 2
        shifted = np.mod(shifted, [box.Lx, box.Ly])  # cKDTree needs [0, L)
        tree = cKDTree(shifted, boxsize=[box.Lx, box.Ly])
        cand = tree.query_pairs(reach, output_type="ndarray").astype(np.int64)
    else:
        ii, jj = np.triu_indices(n, k=1)
        cand = np.stack([ii, jj], axis=1).astype(np.int64)
    if cand.size == 0:
        return np.zeros((0, 2), np.int64)
    cand = np.sort(cand, axis=1)
    d = box.min_image(pos[cand[:, 1]] - pos[cand[:, 0]])
    touch = vec2.norm(d) < radii[cand[:, 0]] + radii[cand[:, 1]]
    out = cand[touch]
    return out[np.lexsort((out[:, 1], out[:, 0]))]


def make_packing(
    n: int = 200,
    *,
    seed=None,
    pressure: float = 1000.0,
    radius: float = 1e-3,
    dispersity: float = 0.1,
    jitter: float = 0.05,
    compression: float = 0.04,
    friction: float = 0.5,
    aspect: float = 1.0,
    xy: float = 0.0,
) -> Snapshot:
    """A seeded synthetic packing of ``n`` discs with geometrically consistent contacts.

    Sites of a periodic triangular lattice (spacing ``a``) are jittered; radii are
    drawn uniformly in ``radius * [1 - dispersity, 1 + dispersity]``; surplus sites
    beyond ``n`` are left empty (vacancies, chosen at random). Every overlapping pair
    becomes a contact with ``fn = k * overlap`` and a tangential force
    ``ft = friction * fn * U(-1/2, 1/2)`` (so ``|ft| <= friction * fn / 2``, none
    sliding); ``k`` is chosen so that the Love-Weber pressure is exactly ``pressure``.
    Forces are *not* balanced: use this for data-handling tests, not mechanics.

    Parameters
    ----------
    n : int
        Number of discs, >= 2.
    seed : int, numpy.random.Generator or None
        Random source (``np.random.default_rng(seed)``); stored in ``metadata``.
    pressure : float, N/m
        Love-Weber mean stress ``(sigma_xx + sigma_yy) / 2`` of the result, > 0.
    radius : float, m
        Mean disc radius.
    dispersity : float, dimensionless
        Half-width of the uniform radius distribution relative to ``radius``, in [0, 0.5).
    jitter : float, dimensionless
        Standard deviation of the site displacement relative to the spacing, in [0, 0.25].
    compression : float, dimensionless
        Mean relative overlap of equal neighbours: ``a = 2 radius / (1 + compression)``.
    friction : float, dimensionless
        Scale of the tangential forces, >= 0.
    aspect : float, dimensionless
        Target ``Lx / Ly`` of the cell, > 0.
    xy : float, dimensionless
        Tilt factor of the cell; the lattice is mapped affinely into the tilted cell.

    Returns
    -------
    Snapshot
        Zero velocities, ``target_stress = pressure * I``, ``metadata["engine"] ==
        "synthetic"`` with the parameters and seed.

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> s = make_packing(50, seed=3)
    >>> bool(np.all(s.contacts.fn > 0)), bool(np.all(s.contacts.overlap > 0))
    (True, True)
    """
    n = _check_packing_args(n, pressure, radius, dispersity, jitter, compression, friction, aspect)
    user_seed = seed if isinstance(seed, (int, np.integer)) or seed is None else None
    rng = np.random.default_rng(seed)
    box, pos, radii = _jittered_lattice(n, rng, radius, dispersity, jitter, compression, aspect, xy)
    pairs = _overlapping_pairs(box, pos, radii)
    if pairs.shape[0] == 0:
        raise InputError(
            f"no overlapping pairs for compression={compression}, dispersity={dispersity}; "
            "increase compression"
        )
    contacts, k = _overlap_contacts(box, pos, radii, pairs, pressure, friction, rng)
    params = {
        "n": n,
        "pressure": float(pressure),
        "radius": float(radius),
        "dispersity": float(dispersity),
        "jitter": float(jitter),
        "compression": float(compression),
        "friction": float(friction),
        "aspect": float(aspect),
        "xy": float(xy),
        "stiffness": float(k),
    }
    return Snapshot(
        box=box,
        positions=pos,
        radii=radii,
        contacts=contacts,
        stress=love_weber_stress(box, contacts),
        target_stress=pressure * np.eye(2),
        diagnostics={"equilibrated": False},
        metadata={
            "engine": "synthetic",
            "generator": "forcenet.io.synthetic.make_packing",
            "seed": None if user_seed is None else int(user_seed),
            "params": params,
        },
    )


def _check_packing_args(n, pressure, radius, dispersity, jitter, compression, friction, aspect):
    """Validate make_packing's arguments; ``n`` as an int."""
    n = int(n)
    if n < 2:
        raise InputError(f"make_packing needs n >= 2 discs, got {n}")
    for name, val, lo, hi in (
        ("dispersity", dispersity, 0.0, 0.5),
        ("jitter", jitter, 0.0, 0.25),
        ("compression", compression, 1e-6, 0.5),
    ):
        if not (lo <= val <= hi) or (name == "dispersity" and val >= hi):
            raise InputError(f"{name} must lie in [{lo}, {hi}], got {val!r}")
    if not (np.isfinite(pressure) and pressure > 0):
        raise InputError(f"pressure must be > 0 N/m, got {pressure!r}")
    if not (np.isfinite(radius) and radius > 0):
        raise InputError(f"radius must be > 0 m, got {radius!r}")
    if not (friction >= 0) or not (aspect > 0):
        raise InputError(f"need friction >= 0 and aspect > 0, got {friction!r}, {aspect!r}")
    return n


def _jittered_lattice(n, rng, radius, dispersity, jitter, compression, aspect, xy):
    """Box, centres (n of the jittered triangular-lattice sites) and radii of the discs."""
    a = 2.0 * radius / (1.0 + compression)
    nx, ny = _lattice_shape(n, aspect)
    rect = Box(nx * a, ny * a * math.sqrt(3.0) / 2.0)
    col, row = np.meshgrid(np.arange(nx), np.arange(ny))
    sites = np.stack(
        [(col + 0.5 * (row % 2)).ravel() * a, row.ravel() * a * math.sqrt(3.0) / 2.0], axis=1
    )
    sites = sites[np.sort(rng.choice(sites.shape[0], size=n, replace=False))]
    sites = sites + rng.normal(0.0, jitter * a, size=sites.shape)
    box = Box(rect.Lx, rect.Ly, xy)
    pos = box.wrap(rect.map_affine(rect.wrap(sites), box))
    radii = radius * (1.0 + dispersity * rng.uniform(-1.0, 1.0, size=n))
    return box, pos, radii


def _overlap_contacts(box, pos, radii, pairs, pressure, friction, rng):
    """Contacts of the overlapping pairs (``fn = k overlap``, ``k`` set by ``pressure``), k."""
    i, j = pairs[:, 0], pairs[:, 1]
    raw = pos[j] - pos[i]
    image = -box.image_of(raw)
    branch = raw + box.shift(image)
    dist = vec2.norm(branch)
    normal = branch / dist[:, None]
    overlap = radii[i] + radii[j] - dist
    point = pos[i] + normal * (radii[i] - overlap / 2.0)[:, None]
    # Normal part of the Love-Weber trace is sum fn |l|; t is perpendicular to l, so ft
    # does not enter the pressure and k follows from one division.
    k = 2.0 * pressure * box.area / np.sum(overlap * dist)
    fn = k * overlap
    ft = friction * fn * rng.uniform(-0.5, 0.5, size=fn.shape)
    contacts = ContactSet(
        i=i,
        j=j,
        fn=fn,
        ft=ft,
        normal=normal,
        branch=branch,
        image=image,
        point=point,
        overlap=overlap,
        sliding=np.zeros(fn.shape, bool),
        spring=ft / k,
    )
    return contacts, k


def _scale_matrix(snapshot: Snapshot, target) -> tuple[np.ndarray, np.ndarray]:
    """Linear map M of force vectors (f' = M f) and the target stress of one entry."""
    t = np.asarray(target, dtype=np.float64)
    p0 = snapshot.pressure
    if t.ndim == 0:
        if not (np.isfinite(t) and t > 0):
            raise InputError(f"pressures must be finite and > 0 N/m, got {float(t)!r}")
        if not p0 > 0:
            raise InputError(f"the reference snapshot has pressure {p0!r} N/m; need > 0")
        # Eq. 5: f(p) = f0 p / p0.
        return np.eye(2) * (float(t) / p0), float(t) * np.eye(2)
    if t.shape != (2,):
        raise InputError(
            f"each pressure must be a scalar p or a pair (sigma_xx, sigma_yy), got shape {t.shape}"
        )
    s0 = np.diag(snapshot.stress).copy()
    if not np.all(np.isfinite(t)) or np.any(t <= 0) or np.any(s0 <= 0):
        raise InputError(
            f"(sigma_xx, sigma_yy) must be > 0 N/m, got target {t.tolist()} and reference "
            f"{s0.tolist()}"
        )
    # Eq. 6 with the principal directions along x and y: f_k scales as sigma_k / sigma_k0.
    return np.diag(t / s0), np.diag(t)


def scaled_sequence(snapshot: Snapshot, pressures, *, noise: float = 0.0, rng=None):
    """Frames whose contact forces grow exactly as preferential growth predicts.

    For a scalar pressure ``p`` every contact force is multiplied by ``p / p0``
    (Eq. 5), ``p0 = snapshot.pressure``. For a pair ``(sigma_xx, sigma_yy)`` the x and
    y force components are scaled by ``sigma_xx / sigma_xx0`` and ``sigma_yy /
    sigma_yy0`` (Eq. 6 with the principal directions along the axes, as in the
    paper's isobaric test; the reference stress may carry a small shear).
    With ``noise > 0`` each contact's force vector is further multiplied by
    ``1 + noise * N(0, 1)``, independently per contact and frame, and normal forces
    that would turn negative are clipped to 0 (their count goes to
    ``diagnostics["clipped"]``).

    The geometry (positions, branch vectors, overlaps, contact set) is held fixed and
    ``stress`` is the exactly scaled reference stress ``M sigma0`` (not recomputed
    from the noisy forces), so ``p`` is known exactly.

    Parameters
    ----------
    snapshot : Snapshot
        Reference state, pressure > 0 N/m.
    pressures : sequence of float (N/m) or of (sigma_xx, sigma_yy) pairs (N/m)
    noise : float, dimensionless
        Relative standard deviation of the multiplicative force noise, >= 0.
    rng : int, numpy.random.Generator or None

    Returns
    -------
    list of Snapshot
        One per entry, ``step = k``, ``time = float(k)``.

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> s = make_packing(60, seed=0)
    >>> a, b = scaled_sequence(s, [1000.0, 2000.0])
    >>> round(b.pressure / a.pressure, 12)
    2.0
    """
    if not (np.isfinite(noise) and noise >= 0):
        raise InputError(f"noise must be >= 0, got {noise!r}")
    rng = np.random.default_rng(rng)
    c = snapshot.contacts
    f0 = c.forces()
    t = c.tangent
    out = []
    for k, target in enumerate(pressures):
        m, target_stress = _scale_matrix(snapshot, target)
        f = vec2.transform(m, f0)  # f0 @ m.T, without BLAS
        if noise:
            f = f * (1.0 + noise * rng.standard_normal(len(c)))[:, None]
        fn = vec2.row_dot(f, c.normal)
        ft = vec2.row_dot(f, t)
        clipped = int(np.count_nonzero(fn < 0))
        fn = np.maximum(fn, 0.0)
        if not noise and np.array_equal(m, m[0, 0] * np.eye(2)):
            # Isotropic and noiseless: multiply directly so the scaling is exact to 1 ulp.
            fn = c.fn * m[0, 0]
            ft = c.ft * m[0, 0]
        contacts = ContactSet(**{**c.arrays(), "fn": fn, "ft": ft})
        diagnostics = dict(snapshot.diagnostics)
        diagnostics.update({"clipped": clipped, "noise": float(noise)})
        out.append(
            snapshot.with_(
                step=k,
                time=float(k),
                contacts=contacts,
                stress=vec2.transform(m, snapshot.stress.T).T,  # m @ stress
                target_stress=target_stress,
                diagnostics=diagnostics,
            )
        )
    return out


def make_scaled_trajectory(
    pressures=(1000.0, 1050.0, 1100.0, 1200.0),
    n: int = 200,
    *,
    noise: float = 0.0,
    seed=None,
    **packing,
):
    """A synthetic loading path: :func:`make_packing` at ``pressures[0]``, then
    :func:`scaled_sequence` through ``pressures``.

    Parameters
    ----------
    pressures : sequence of float (N/m) or of (sigma_xx, sigma_yy) pairs (N/m)
        The first entry sets the reference packing (its mean for a pair).
    n : int
        Number of discs.
    noise : float, dimensionless
        Passed to :func:`scaled_sequence`.
    seed : int or None
        Seeds the packing; the noise uses an independent stream derived from it.
    **packing
        Further keywords for :func:`make_packing`.

    Returns
    -------
    list of Snapshot

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> traj = make_scaled_trajectory([100.0, 200.0], n=40, seed=2)
    >>> [round(s.pressure, 9) for s in traj]
    [100.0, 200.0]
    """
    pressures = list(pressures)
    if not pressures:
        raise InputError("pressures must hold at least one value")
    p_ref = float(np.mean(pressures[0]))
    ss = np.random.SeedSequence(seed)
    pack_rng, noise_rng = (np.random.default_rng(s) for s in ss.spawn(2))
    ref = make_packing(n, seed=pack_rng, pressure=p_ref, **packing)
    if seed is not None:
        meta = dict(ref.metadata)
        meta["seed"] = int(seed)
        ref = ref.with_(metadata=meta)
    return scaled_sequence(ref, pressures, noise=noise, rng=noise_rng)

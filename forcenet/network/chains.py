"""Force chains: particle stresses and chains of strongly loaded particles along their
major principal stress (Peters et al. 2005).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from forcenet._results import Result
from forcenet.core.snapshot import Snapshot
from forcenet.errors import InputError

__all__ = ["particle_stress", "ForceChains", "force_chains"]


def particle_stress(snapshot: Snapshot) -> np.ndarray:
    """Per-particle stress tensors, N/m (2D), compression positive.

    ``sigma^p = -(1/A_p) sum_c sym(r^c (x) f^c)`` with ``r^c`` the vector from the
    centre of p to the contact point, ``f^c`` the force on p and ``A_p = pi R_p^2``.
    The contact point is placed on the branch vector at ``R_i / (R_i + R_j)``.
    Summed over particles and multiplied by ``A_p / A`` this is the Love-Weber
    stress of the cell.

    Parameters
    ----------
    snapshot : Snapshot
        The packing, with its contacts.

    Returns
    -------
    (N, 2, 2) ndarray of float64, N/m
        Symmetric stress of each particle (zero for particles without contacts).

    Examples
    --------
    >>> s = Snapshot.from_arrays(box=(9.0, 9.0), positions=[[0, 0], [2.0, 0]],
    ...                          radii=[1, 1], pairs=[(0, 1)], fn=[3.14159])
    >>> particle_stress(s)[0].round(4).tolist()
    [[1.0, 0.0], [0.0, 0.0]]
    """
    c = snapshot.contacts
    n = snapshot.n_particles
    out = np.zeros((n, 2, 2))
    if not len(c):
        return out
    R = snapshot.radii
    f = c.forces()  # on j
    frac = (R[c.i] / (R[c.i] + R[c.j]))[:, None]
    ri = c.branch * frac  # centre of i -> contact point
    rj = ri - c.branch  # centre of j -> contact point
    ti = -np.einsum("ca,cb->cab", ri, -f)
    tj = -np.einsum("ca,cb->cab", rj, f)
    np.add.at(out, c.i, ti)
    np.add.at(out, c.j, tj)
    out = 0.5 * (out + out.transpose(0, 2, 1))
    return out / (np.pi * R * R)[:, None, None]


@dataclass(frozen=True, eq=False)
class ForceChains(Result):
    """Force chains of one snapshot (Peters et al. 2005 criterion).

    Attributes
    ----------
    chains : tuple of ndarray of int64
        Particle ids of each chain, ordered along the chain, largest first.
    label : (N,) ndarray of int64
        Chain index of each particle, -1 if in none.
    links : (L,) ndarray of int64
        Indices of the contacts joining consecutive chain particles.
    major : (N,) ndarray of float64, N/m
        Major principal particle stress.
    direction : (N, 2) ndarray of float64
        Unit major principal direction of each particle.
    threshold : float, N/m
        Mean major principal stress over particles with contacts.
    angle : float, rad
        Alignment tolerance.
    min_size : int
    n_particles : int
    """

    chains: tuple
    label: np.ndarray
    links: np.ndarray
    major: np.ndarray
    direction: np.ndarray
    threshold: float
    angle: float
    min_size: int
    n_particles: int

    @property
    def sizes(self) -> np.ndarray:
        """(C,) ndarray of int64: number of particles of each chain, largest first."""
        return np.array([c.size for c in self.chains], np.int64)

    @property
    def fraction(self) -> float:
        """Share of particles that belong to a chain."""
        return float(np.count_nonzero(self.label >= 0) / self.n_particles)

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        s = self.sizes
        tail = f", mean length {s.mean():.2f}, longest {s.max()}" if s.size else ""
        return (
            f"force chains (Peters et al. 2005, angle {np.degrees(self.angle):.0f} deg, "
            f">= {self.min_size} particles): {s.size} chains{tail}; "
            f"{100 * self.fraction:.1f}% of {self.n_particles} particles in chains"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        s = self.sizes
        return {
            "method": "Peters et al. 2005",
            "n_chains": int(s.size),
            "sizes": s.tolist(),
            "fraction": self.fraction,
            "threshold": self.threshold,
            "angle_deg": float(np.degrees(self.angle)),
            "min_size": self.min_size,
            "n_particles": self.n_particles,
        }


def force_chains(snapshot: Snapshot, *, angle: float = np.pi / 4, min_size: int = 3) -> ForceChains:
    """Force chains by the criterion of Peters et al. (2005).

    J. F. Peters, M. Muthuswamy, J. Wibowo, A. Tordesillas, "Characterization of
    force chains in granular material", Phys. Rev. E 72, 041307 (2005): a force
    chain is a quasi-linear sequence of at least three particles that carry more
    than the average stress and whose major principal stress directions line up
    with the chain. Here, with particle stresses from :func:`particle_stress`:

    1. candidates are particles whose major principal stress exceeds the mean over
       all particles that have contacts;
    2. a contact between two candidates is a possible link when its branch
       direction lies within ``angle`` of the major principal direction of *both*
       particles (either sense);
    3. keeping the chain quasi-linear, each particle keeps at most its best-aligned
       possible link on each side (along +d and -d of its principal direction), and
       a link survives only if both particles keep it;
    4. connected groups of linked particles with at least ``min_size`` members are
       the chains (they are paths or, rarely, rings).

    Parameters
    ----------
    snapshot : Snapshot
    angle : float, rad
        Alignment tolerance, in (0, pi/2]; Peters et al. use pi/4.
    min_size : int
        Smallest chain, >= 2 (Peters et al.: 3).

    Returns
    -------
    ForceChains

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> pos = [[0.0, 0.0], [0.0, 1.98], [0.0, 3.96], [1.98, 1.98], [-1.98, 1.98]]
    >>> s = Snapshot.from_arrays(box=(40.0, 40.0), positions=pos, radii=[1] * 5,
    ...                          pairs=[(0, 1), (1, 2), (1, 3), (1, 4)],
    ...                          fn=[1.0, 1.0, 0.01, 0.01])
    >>> [c.tolist() for c in force_chains(s).chains]
    [[0, 1, 2]]
    """
    if not isinstance(snapshot, Snapshot):
        raise InputError(f"force_chains expects a Snapshot, got {type(snapshot).__name__}")
    angle = float(angle)
    if not 0 < angle <= np.pi / 2:
        raise InputError(f"angle must lie in (0, pi/2] rad, got {angle!r}")
    if int(min_size) < 2:
        raise InputError(f"min_size must be >= 2, got {min_size!r}")
    n = snapshot.n_particles
    c = snapshot.contacts
    sig = particle_stress(snapshot)
    w, v = np.linalg.eigh(sig)
    major = w[:, 1]
    d = v[:, :, 1]
    deg = c.degree(n)
    has = deg > 0
    threshold = float(major[has].mean()) if np.any(has) else 0.0
    cand = has & (major > threshold)
    cosmin = np.cos(angle) - 1e-12
    u = c.normal
    ci = np.einsum("ca,ca->c", u, d[c.i])  # signed cosines
    cj = np.einsum("ca,ca->c", u, d[c.j])
    possible = cand[c.i] & cand[c.j] & (np.abs(ci) >= cosmin) & (np.abs(cj) >= cosmin)
    idx = np.flatnonzero(possible)
    # each end keeps its best-aligned link on each side; side of i: sign(ci),
    # side of j: sign of the direction j -> i along d_j, i.e. -sign(cj)
    ends = np.concatenate([c.i[idx], c.j[idx]])
    side = np.concatenate([ci[idx] >= 0, cj[idx] < 0]).astype(np.int64)
    score = np.concatenate([np.abs(ci[idx]), np.abs(cj[idx])])
    link = np.concatenate([idx, idx])
    slot = ends * 2 + side
    order = np.lexsort((-score, slot))
    first = np.ones(order.size, bool)
    first[1:] = slot[order][1:] != slot[order][:-1]
    best = link[order][first]
    kept_count = np.bincount(best, minlength=len(c))
    links = np.flatnonzero(kept_count == 2)
    label = np.full(n, -1, np.int64)
    chains = []
    if links.size:
        A = sp.coo_array((np.ones(links.size), (c.i[links], c.j[links])), shape=(n, n))
        ncomp, comp = sp.csgraph.connected_components(A, directed=False)
        in_chain = np.zeros(n, bool)
        in_chain[c.i[links]] = True
        in_chain[c.j[links]] = True
        sizes = np.bincount(comp[in_chain], minlength=ncomp)
        adj = {}
        for e in links:
            a, b = int(c.i[e]), int(c.j[e])
            adj.setdefault(a, []).append(b)
            adj.setdefault(b, []).append(a)
        for g in np.argsort(-sizes, kind="stable"):
            if sizes[g] < min_size:
                break
            members = np.flatnonzero(in_chain & (comp == g))
            ends_ = [p for p in members if len(adj[int(p)]) == 1]
            start = int(ends_[0]) if ends_ else int(members[0])
            path, prev, cur = [start], -1, start
            while True:
                nxt = [q for q in adj[cur] if q != prev and q != start]
                if not nxt or len(path) >= members.size:
                    break
                prev, cur = cur, nxt[0]
                path.append(cur)
            arr = np.array(path, np.int64)
            label[members] = len(chains)
            chains.append(arr)
        keep_link = label[c.i[links]] >= 0
        links = links[keep_link]
    else:
        links = np.zeros(0, np.int64)
    return ForceChains(
        chains=tuple(chains),
        label=label,
        links=links,
        major=major,
        direction=d,
        threshold=threshold,
        angle=angle,
        min_size=int(min_size),
        n_particles=n,
    )

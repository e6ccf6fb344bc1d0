"""Force-weighted communities with the geographical and Newman-Girvan null models.

Modularity of a partition ``c`` of a weighted graph ``W`` (contact forces, N) with
adjacency ``A``, normalised by ``2m = sum_ij W_ij``::

    Q = (1 / 2m) sum_ij (W_ij - gamma P_ij) delta(c_i, c_j)

Null models
    ``"geographical"``: ``P_ij = rho A_ij`` with ``rho`` the mean contact force
    (D. S. Bassett, E. T. Owens, M. A. Porter, M. L. Manning and K. E. Daniels,
    "Extraction of force-chain network architecture in granular materials using
    community detection", Soft Matter 11, 2731 (2015)). A contact counts *for*
    a community when its force exceeds ``gamma rho`` and *against* it otherwise,
    and only pairs in contact enter: communities are force-chain-like sets of
    particles joined by strong contacts.
    ``"newman-girvan"``: ``P_ij = s_i s_j / 2m`` (strengths ``s``), the
    configuration null model (M. E. J. Newman, Phys. Rev. E 69, 066133 (2004)).

Optimisation (a maintained implementation, no hand-written Louvain)
    Both are maximised by the Leiden algorithm (V. A. Traag, L. Waltman and N. J.
    van Eck, Sci. Rep. 9, 5233 (2019); package ``leidenalg`` on ``igraph``).
    Newman-Girvan: ``RBConfigurationVertexPartition`` with resolution ``gamma``.
    Geographical: since ``P`` lives on the contacts only, ``2m Q = sum over
    intra-community contacts of 2 (W_e - gamma rho)``, which is the Constant Potts
    Model quality ``sum_ij (w_ij - lambda) delta`` of ``CPMVertexPartition`` with
    the signed edge weights ``w_e = W_e - gamma rho`` and ``lambda = 0`` (CPM is
    defined for negative weights). The equivalence is exact; it is checked against
    brute force over every partition of small graphs in
    ``tests/test_network_communities.py``.

Shape statistics of each community (for snapshots)
    ``size`` (particles), ``strength`` (sum of its internal contact forces, N),
    ``chain`` (chain-likeness ``1 - l2 / l1`` of the gyration tensor of its
    unwrapped centres: 1 for a straight chain, 0 for an isotropic blob) and
    ``gap`` (one minus the disc area over the area of the convex hull of its discs: the
    empty share of its hull, after the normalised convex-hull ratio of L.
    Papadopoulos et al. and Huang et al. 2016; our formulation). Positions are
    unwrapped across the periodic cell along the community's own contacts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from forcenet._results import Result
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.graph import edge_arrays

__all__ = [
    "NULL_MODELS",
    "Communities",
    "CommunitySweep",
    "modularity",
    "find_communities",
    "sweep_resolution",
]

NULL_MODELS = ("geographical", "newman-girvan")


def _import_leiden():
    try:
        import igraph
        import leidenalg
    except ImportError as ex:  # pragma: no cover - in forcenet[network]
        raise ImportError(
            "community detection needs igraph and leidenalg: pip install 'forcenet[network]'"
        ) from ex
    return igraph, leidenalg


def _check(null: str, gamma) -> float:
    if null not in NULL_MODELS:
        raise InputError(f"null must be one of {NULL_MODELS}, got {null!r}")
    try:
        g = float(gamma)
    except (TypeError, ValueError):
        raise InputError(f"gamma must be a number > 0, got {gamma!r}") from None
    if not (np.isfinite(g) and g > 0):
        raise InputError(f"gamma must be > 0, got {gamma!r}")
    return g


def _edges(G, weight):
    e = edge_arrays(G, weight)
    if e.n_edges == 0:
        raise DegenerateDataError("community detection needs a graph with contacts, got 0 edges")
    if not np.any(e.w > 0):
        raise DegenerateDataError("community detection needs a positive total weight, got 0")
    return e


def modularity(G, membership, *, null: str = "geographical", gamma: float = 1.0, weight="total"):
    """Modularity ``Q`` of a partition (see the module docstring), computed directly.

    Parameters
    ----------
    G : Snapshot, ContactSet, EdgeArrays or networkx.Graph
    membership : (n,) array_like of int
        Community of every node.
    null : {"geographical", "newman-girvan"}
    gamma : float
        Resolution, > 0.
    weight : {"total", "normal"}, str or None
        Edge weight (N for contact forces), see :mod:`forcenet.network.graph`.

    Returns
    -------
    float

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> import networkx as nx
    >>> G = nx.Graph()
    >>> G.add_weighted_edges_from([(0, 1, 3.0), (1, 2, 1.0)])
    >>> # rho = 2: the strong contact counts 3 - 2, the weak one is cut; 2m = 8
    >>> modularity(G, [0, 0, 1], gamma=1.0)
    0.25
    """
    g = _check(null, gamma)
    e = _edges(G, weight)
    c = np.asarray(membership)
    if c.shape != (e.n,):
        raise InputError(f"membership must have shape ({e.n},), got {c.shape}")
    two_m = 2.0 * e.w.sum()
    same = c[e.i] == c[e.j]
    if null == "geographical":
        return float(2.0 * np.sum(e.w[same] - g * e.w.mean()) / two_m)
    s = np.bincount(e.i, e.w, e.n) + np.bincount(e.j, e.w, e.n)
    _, inv = np.unique(c, return_inverse=True)
    tot = np.bincount(inv, s)
    return float((2.0 * e.w[same].sum() - g * np.sum(tot**2) / two_m) / two_m)


@dataclass(frozen=True, eq=False)
class Communities(Result):
    """A partition of the nodes into communities, with shape statistics.

    Attributes
    ----------
    membership : (n,) ndarray of int64
        Community of every node, numbered by decreasing size.
    null : str
    gamma : float
    rho : float
        Mean contact force, N (the geographical null model's scale).
    quality : float
        Modularity ``Q`` of the partition.
    sizes : (C,) ndarray of int64
        Nodes per community (decreasing).
    strength : (C,) ndarray of float64, N
        Sum of the internal edge weights of every community.
    chain : (C,) ndarray of float64 or None
        Chain-likeness ``1 - l2/l1`` (NaN below 3 particles); None for graphs
        without positions.
    gap : (C,) ndarray of float64 or None
        Empty share of the convex hull of the community's discs.
    seed : int
        Seed given to the Leiden optimiser.
    restarts : tuple of dict
        Every optimisation run (``n_restarts`` of :func:`find_communities`): its
        ``seed``, ``quality`` and, for a Snapshot, ``mean_chain`` and ``mean_gap``.
        Partitions of nearly equal Q can differ in shape, so a community shape is a
        statement about this spread, not about one optimiser run.
    """

    membership: np.ndarray
    null: str
    gamma: float
    rho: float
    quality: float
    sizes: np.ndarray
    strength: np.ndarray
    chain: np.ndarray | None
    gap: np.ndarray | None
    seed: int
    restarts: tuple = ()

    @property
    def n_communities(self) -> int:
        """Number of communities (singletons included)."""
        return int(self.sizes.size)

    def stats(self, min_size: int = 3) -> dict:
        """Summary statistics over communities of at least ``min_size`` nodes.

        Parameters
        ----------
        min_size : int
            Smallest community counted as "large".

        Returns
        -------
        dict
            ``n_communities``, ``n_large``, ``fraction_in_large``, ``mean_size_large``,
            ``largest``, ``mean_chain`` and ``mean_gap`` (size-weighted over the large
            communities; None without positions).
        """
        big = self.sizes >= min_size
        n = self.membership.size
        out = {
            "n_communities": self.n_communities,
            "n_large": int(big.sum()),
            "fraction_in_large": float(self.sizes[big].sum() / n) if n else 0.0,
            "mean_size_large": float(self.sizes[big].mean()) if big.any() else 0.0,
            "largest": int(self.sizes[0]) if self.sizes.size else 0,
        }
        out.update(_weighted_shapes(self.sizes, self.chain, self.gap, min_size))
        return out

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        st = self.stats()
        shape = (
            f", chain-likeness {st['mean_chain']:.3f}, gap {st['mean_gap']:.3f}"
            if st["mean_chain"] is not None
            else ""
        )
        spread = ""
        if len(self.restarts) > 1:
            qs = [r["quality"] for r in self.restarts]
            spread = f"; over {len(qs)} optimiser runs Q {min(qs):.4f}-{max(qs):.4f}"
            ch = [r["mean_chain"] for r in self.restarts if r.get("mean_chain") is not None]
            if ch:
                spread += f", chain-likeness {min(ch):.3f}-{max(ch):.3f}"
        return (
            f"communities ({self.null} null model, gamma = {self.gamma:g}, Leiden): "
            f"Q = {self.quality:.4f}, {self.n_communities} communities, {st['n_large']} with "
            f">= 3 nodes holding {100 * st['fraction_in_large']:.1f}% of the nodes, largest "
            f"{st['largest']}{shape}{spread}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "method": f"Leiden modularity, {self.null} null model",
            "null": self.null,
            "gamma": self.gamma,
            "rho": self.rho,
            "quality": self.quality,
            "seed": self.seed,
            "size_hist": np.bincount(self.sizes).tolist(),
            **self.stats(),
            "restarts": [dict(r) for r in self.restarts],
        }


def find_communities(
    G,
    *,
    null: str = "geographical",
    gamma: float = 1.0,
    weight="total",
    n_restarts: int = 1,
    rng=None,
) -> Communities:
    """Maximise the modularity of a force network with the Leiden algorithm.

    Parameters
    ----------
    G : Snapshot, ContactSet, EdgeArrays or networkx.Graph
        Shape statistics (``chain``, ``gap``) need a Snapshot.
    null : {"geographical", "newman-girvan"}
    gamma : float
        Resolution, > 0. Geographical: contacts with force above ``gamma rho`` bind.
    weight : {"total", "normal"}, str or None
    n_restarts : int
        Independent optimisations; the best ``Q`` is kept.
    rng : int, numpy.random.Generator or None
        Seeds the optimiser.

    Returns
    -------
    Communities

    Raises
    ------
    InputError
        Bad ``null`` or ``gamma <= 0``, negative weights.
    DegenerateDataError
        A graph without edges or of zero total weight.

    Examples
    --------
    A chain of strong contacts in a ring of weak ones:

    >>> import networkx as nx
    >>> G = nx.cycle_graph(8)
    >>> nx.set_edge_attributes(G, 1.0, "weight")
    >>> for u in (0, 1, 2):
    ...     G.edges[u, u + 1]["weight"] = 5.0
    >>> c = find_communities(G, gamma=1.0, rng=1)
    >>> c.membership[:4].tolist(), int(c.sizes[0])
    ([0, 0, 0, 0], 4)
    """
    g = _check(null, gamma)
    e = _edges(G, weight)
    igraph, leidenalg = _import_leiden()
    rng = np.random.default_rng(rng)
    graph = igraph.Graph(n=e.n, edges=np.column_stack([e.i, e.j]).tolist())
    rho = float(e.w.mean())
    best = None
    runs: list[dict] = []
    for _ in range(max(int(n_restarts), 1)):
        seed = int(rng.integers(2**31 - 1))
        if null == "geographical":
            part = leidenalg.CPMVertexPartition(
                graph, weights=(e.w - g * rho).tolist(), resolution_parameter=0.0
            )
        else:
            part = leidenalg.RBConfigurationVertexPartition(
                graph, weights=e.w.tolist(), resolution_parameter=g
            )
        opt = leidenalg.Optimiser()
        opt.set_rng_seed(seed)
        opt.optimise_partition(part, n_iterations=-1)
        q = modularity(e, np.asarray(part.membership), null=null, gamma=g)
        runs.append({"seed": seed, "quality": float(q), **_mean_shapes(G, part.membership)})
        if best is None or q > best[0]:
            best = (q, np.asarray(part.membership, np.int64), seed)
    q, memb, seed = best
    memb = _by_size(memb)
    sizes = np.bincount(memb)
    same = memb[e.i] == memb[e.j]
    strength = np.bincount(memb[e.i][same], e.w[same], sizes.size)
    chain = gap = None
    if isinstance(G, Snapshot):
        chain, gap = _shapes(G, memb, sizes.size)
    return Communities(memb, null, g, rho, q, sizes, strength, chain, gap, seed, tuple(runs))


def _weighted_shapes(sizes, chain, gap, min_size: int = 3) -> dict:
    """``mean_chain`` and ``mean_gap``: size-weighted over communities of at least
    ``min_size`` nodes (None without positions or without such a community)."""
    big = sizes >= min_size
    out = {}
    for name, a in (("mean_chain", chain), ("mean_gap", gap)):
        ok = big & np.isfinite(a) if a is not None else None
        out[name] = (
            float(np.average(a[ok], weights=sizes[ok])) if a is not None and ok.any() else None
        )
    return out


def _mean_shapes(G, membership, min_size: int = 3) -> dict:
    """:func:`_weighted_shapes` of one partition (a Snapshot only)."""
    if not isinstance(G, Snapshot):
        return {}
    memb = _by_size(np.asarray(membership, np.int64))
    sizes = np.bincount(memb)
    return _weighted_shapes(sizes, *_shapes(G, memb, sizes.size), min_size)


def _by_size(memb: np.ndarray) -> np.ndarray:
    ids, inv, counts = np.unique(memb, return_inverse=True, return_counts=True)
    rank = np.empty(ids.size, np.int64)
    rank[np.lexsort((ids, -counts))] = np.arange(ids.size)
    return rank[inv]


def _unwrap(s: Snapshot, memb: np.ndarray) -> np.ndarray:
    """Centres moved by whole cell vectors so that every community is contiguous.

    A breadth-first walk along the intra-community contacts places each particle at
    its neighbour's position plus the branch vector.
    """
    c = s.contacts
    same = memb[c.i] == memb[c.j]
    i, j, br = c.i[same], c.j[same], c.branch[same]
    n = s.n_particles
    pos = s.positions.copy()
    if not i.size:
        return pos
    # forward and backward arcs, grouped by tail (CSR by hand: duplicates kept)
    tail = np.concatenate([i, j])
    head = np.concatenate([j, i]).tolist()
    vec = np.concatenate([br, -br])
    order = np.argsort(tail, kind="stable")
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(tail, minlength=n), out=indptr[1:])
    indptr = indptr.tolist()
    arcs = order.tolist()
    done = np.zeros(n, bool)
    for root in np.unique(tail).tolist():
        if done[root]:
            continue
        done[root] = True
        queue = [root]
        for u in queue:
            for k in range(indptr[u], indptr[u + 1]):
                e = arcs[k]
                v = head[e]
                if not done[v]:
                    done[v] = True
                    pos[v] = pos[u] + vec[e]
                    queue.append(v)
    return pos


def _shapes(s: Snapshot, memb: np.ndarray, nc: int):
    pos = _unwrap(s, memb)
    r = s.radii
    chain = np.full(nc, np.nan)
    gap = np.full(nc, np.nan)
    order = np.argsort(memb, kind="stable")
    bounds = np.searchsorted(memb[order], np.arange(nc + 1))
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = np.column_stack([np.cos(ang), np.sin(ang)])
    for k in range(nc):
        idx = order[bounds[k] : bounds[k + 1]]
        if idx.size < 2:
            continue
        x = pos[idx]
        if idx.size >= 3:
            d = x - x.mean(axis=0)
            lam = np.linalg.eigvalsh(d.T @ d / idx.size)
            chain[k] = 1.0 - lam[0] / lam[1] if lam[1] > 0 else np.nan
        pts = (x[:, None, :] + r[idx, None, None] * ring[None]).reshape(-1, 2)
        try:
            hull = ConvexHull(pts).volume
        except QhullError:  # pragma: no cover - discs never give a flat hull
            continue
        gap[k] = max(0.0, 1.0 - np.pi * np.sum(r[idx] ** 2) / hull)
    return chain, gap


@dataclass(frozen=True, eq=False)
class CommunitySweep(Result):
    """Communities over a range of resolutions ``gamma``.

    Attributes
    ----------
    gammas : (G,) ndarray of float64
    results : tuple of Communities
    """

    gammas: np.ndarray
    results: tuple

    def series(self, key: str) -> np.ndarray:
        """One statistic at every gamma.

        Parameters
        ----------
        key : str
            A key of :meth:`Communities.stats`, or ``"quality"``.

        Returns
        -------
        (G,) ndarray of float64
            NaN where the statistic is None.
        """
        out = []
        for r in self.results:
            v = r.quality if key == "quality" else r.stats()[key]
            out.append(np.nan if v is None else v)
        return np.array(out, float)

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        lines = [f"community sweep ({self.results[0].null} null model):"]
        for r in self.results:
            lines.append("  " + r.summary())
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {"gammas": self.gammas.tolist(), "results": [r.to_dict() for r in self.results]}


def sweep_resolution(
    G,
    gammas=(0.5, 0.8, 1.0, 1.2, 1.5, 2.0),
    *,
    null: str = "geographical",
    weight="total",
    rng=None,
) -> CommunitySweep:
    """:func:`find_communities` at every ``gamma`` (each > 0), one rng stream.

    Parameters
    ----------
    G : Snapshot, ContactSet, EdgeArrays or networkx.Graph
    gammas : sequence of float
        Resolutions, each > 0.
    null : {"geographical", "newman-girvan"}
    weight : {"total", "normal"}, str or None
    rng : int, numpy.random.Generator or None

    Returns
    -------
    CommunitySweep

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> import networkx as nx
    >>> G = nx.cycle_graph(6)
    >>> nx.set_edge_attributes(G, 1.0, "weight")
    >>> G.edges[0, 1]["weight"] = 4.0
    >>> sweep_resolution(G, [0.5, 2.0], rng=0).series("n_communities").tolist()
    [1.0, 5.0]
    """
    gs = np.atleast_1d(np.asarray(gammas, float))
    if gs.size == 0:
        raise InputError("gammas must hold at least one resolution")
    for g in gs:
        _check(null, g)
    rng = np.random.default_rng(rng)
    e = edge_arrays(G, weight) if not isinstance(G, Snapshot) else G
    res = tuple(find_communities(e, null=null, gamma=g, weight=weight, rng=rng) for g in gs)
    return CommunitySweep(gs, res)

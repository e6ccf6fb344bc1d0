"""Short cycles of the contact network and the faces (voids) of a packing.

Triangles stabilise force chains (A. Tordesillas, D. M. Walker and Q. Lin, Phys.
Rev. E 81, 011302 (2010)): a chain propped by 3-cycles buckles less. This module
counts the 3- and 4-cycles of the contact graph (simple graph: two contacts of the
same pair through two periodic images count once), the contacts that lie on at
least one of them and the share of the total contact force those contacts carry,
and the lengths of the cycles that bound the faces of the packing.

Counts (sparse matrix identities, exact for simple graphs)
    triangles ``= tr(A^3) / 6``; 4-cycles ``= (tr(A^4) - 2 sum_i k_i^2 + 2m) / 8``;
    a contact ``(u, v)`` lies on ``(A^2)_uv`` triangles and on
    ``(A^3)_uv - k_u - k_v + 1`` 4-cycles.

Faces instead of a minimum cycle basis
    ``networkx.minimum_cycle_basis`` (de Pina / Horton) takes minutes at N = 5000.
    A packing of discs is a graph embedded in the plane (or, periodic, on the
    torus): contacts do not cross, and the embedding is given by the branch
    vectors. Its faces - the voids, each bounded by a cycle of contacts - are
    traced in ``O(M log M)`` by sorting the contacts of every disc by angle. In the
    plane the bounded faces form a cycle basis of the same size as a minimum one,
    never shorter in total; on arbitrary planar graphs (non-convex faces) it can be
    longer, on disc packings the voids are the minimum cycle basis: the length
    multisets equal ``networkx.minimum_cycle_basis`` on windows of the shipped DEM
    packings, and on random planar graphs the sizes agree and the face total is
    never shorter (``tests/test_network_cycles.py``). On the torus
    the faces miss the two winding cycles and one face is dependent. Bridges (and
    the dangling trees of rattlers) are removed before tracing, so every face is a
    closed walk over the 2-edge-connected part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from forcenet._results import Result
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.graph import edge_arrays

__all__ = ["CycleCounts", "cycle_counts", "FaceCycles", "face_cycles"]


def _simple(e):
    """Binary symmetric adjacency and the simple edge list (i < j, unique)."""
    key = np.unique(e.i * e.n + e.j)
    i, j = key // e.n, key % e.n
    a = sp.csr_array(
        (np.ones(2 * i.size), (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(e.n, e.n)
    )
    return a, i, j


@dataclass(frozen=True, eq=False)
class CycleCounts(Result):
    """3- and 4-cycles of a contact network and the force on them.

    Attributes
    ----------
    n_nodes, n_edges : int
        Nodes and simple edges.
    n_triangles, n_squares : int
        Number of 3-cycles and of 4-cycles.
    edge_triangles, edge_squares : (M,) ndarray of int64
        Triangles and 4-cycles through every contact (input order).
    triangle_force_share, square_force_share : float
        Share of the total weight (force, N / N) carried by contacts on at least one
        triangle / 4-cycle.
    triangle_edge_fraction, square_edge_fraction : float
        Share of the contacts on at least one triangle / 4-cycle.
    """

    n_nodes: int
    n_edges: int
    n_triangles: int
    n_squares: int
    edge_triangles: np.ndarray
    edge_squares: np.ndarray
    triangle_force_share: float
    square_force_share: float
    triangle_edge_fraction: float
    square_edge_fraction: float

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"cycles: {self.n_triangles} triangles and {self.n_squares} 4-cycles on "
            f"{self.n_edges} contacts; {100 * self.triangle_edge_fraction:.1f}% of contacts "
            f"on a triangle carry {100 * self.triangle_force_share:.1f}% of the force, "
            f"{100 * self.square_edge_fraction:.1f}% on a 4-cycle carry "
            f"{100 * self.square_force_share:.1f}%"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "n_nodes": self.n_nodes,
            "n_edges": self.n_edges,
            "n_triangles": self.n_triangles,
            "n_squares": self.n_squares,
            "triangle_force_share": self.triangle_force_share,
            "square_force_share": self.square_force_share,
            "triangle_edge_fraction": self.triangle_edge_fraction,
            "square_edge_fraction": self.square_edge_fraction,
        }


def cycle_counts(G, weight="total") -> CycleCounts:
    """Count 3- and 4-cycles and the share of force on the contacts that form them.

    Parameters
    ----------
    G : Snapshot, ContactSet, EdgeArrays or networkx.Graph
    weight : {"total", "normal"}, str or None
        Weight of the force shares (N).

    Returns
    -------
    CycleCounts

    Raises
    ------
    DegenerateDataError
        A graph without edges.

    Examples
    --------
    >>> import networkx as nx
    >>> c = cycle_counts(nx.complete_graph(4), weight=None)
    >>> c.n_triangles, c.n_squares, c.triangle_force_share
    (4, 3, 1.0)
    """
    e = edge_arrays(G, weight)
    if e.n_edges == 0:
        raise DegenerateDataError("cycle_counts needs a graph with edges, got 0")
    a, si, sj = _simple(e)
    k = np.asarray(a.sum(axis=1)).ravel()
    a2 = a @ a
    tri_s = np.asarray(a2[si, sj]).ravel()
    a3 = a2 @ a
    sq_s = np.asarray(a3[si, sj]).ravel() - k[si] - k[sj] + 1
    n_tri = int(round(tri_s.sum() / 3))
    n_sq = int(round(sq_s.sum() / 4))
    # map each input edge onto its simple edge
    pos = np.searchsorted(si * e.n + sj, e.i * e.n + e.j)
    et = tri_s[pos].astype(np.int64)
    es = sq_s[pos].astype(np.int64)
    tot = e.w.sum()
    share = lambda m: float(e.w[m].sum() / tot) if tot > 0 else float("nan")  # noqa: E731
    return CycleCounts(
        n_nodes=e.n,
        n_edges=int(si.size),
        n_triangles=n_tri,
        n_squares=n_sq,
        edge_triangles=et,
        edge_squares=es,
        triangle_force_share=share(et > 0),
        square_force_share=share(es > 0),
        triangle_edge_fraction=float(np.mean(et > 0)),
        square_edge_fraction=float(np.mean(es > 0)),
    )


@dataclass(frozen=True, eq=False)
class FaceCycles(Result):
    """Faces of an embedded contact network (voids of a packing).

    Attributes
    ----------
    lengths : (F,) ndarray of int64
        Number of contacts around each bounded face.
    n_bridges : int
        Contacts removed before tracing (bridges, dangling trees).
    periodic : bool
        Whether the graph was embedded on the torus (periodic cell).
    """

    lengths: np.ndarray
    n_bridges: int
    periodic: bool

    def histogram(self) -> np.ndarray:
        """Number of faces of each length.

        Returns
        -------
        (L,) ndarray of int64
            Faces of length ``0..max``.
        """
        return np.bincount(self.lengths)

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        h = self.histogram()
        top = ", ".join(f"{L}: {h[L]}" for L in range(3, min(h.size, 9)))
        return (
            f"faces ({'torus' if self.periodic else 'plane'}): {self.lengths.size} faces, "
            f"mean length {self.lengths.mean():.3f}; counts by length {{{top}}}; "
            f"{self.n_bridges} bridge contacts removed"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "method": "faces of the embedded contact graph (minimum cycle basis proxy)",
            "n_faces": int(self.lengths.size),
            "mean_length": float(self.lengths.mean()) if self.lengths.size else None,
            "length_hist": self.histogram().tolist(),
            "n_bridges": self.n_bridges,
            "periodic": self.periodic,
        }


def _bridges(n, i, j):
    """Mask of the bridge edges of a simple graph (networkx's chain decomposition)."""
    import networkx as nx

    G = nx.Graph()
    G.add_nodes_from(range(n))
    G.add_edges_from(zip(i.tolist(), j.tolist()))
    br = set(nx.bridges(G))
    key = {(min(u, v), max(u, v)) for u, v in br}
    return np.array([(a, b) in key for a, b in zip(i.tolist(), j.tolist())], bool)


def face_cycles(snapshot: Snapshot, *, positions=None) -> FaceCycles:
    """Trace the faces of a packing's contact network, embedded by its branch vectors.

    Parameters
    ----------
    snapshot : Snapshot
        Contacts with their branch vectors (periodic cells are handled through them).
    positions : None
        Reserved; the embedding always comes from the branch vectors.

    Returns
    -------
    FaceCycles
        The bounded faces (the unbounded face of a non-periodic packing is dropped:
        it is the one traversed clockwise).

    Raises
    ------
    InputError
        Not a Snapshot.
    DegenerateDataError
        No contact outside bridges.

    Examples
    --------
    Four discs in a square with one diagonal: two triangular faces.

    >>> s = Snapshot.from_arrays(box=(10.0, 10.0), positions=[[0, 0], [2, 0], [2, 2], [0, 2]],
    ...     radii=[1.0, 1.0, 1.0, 1.0], pairs=[(0, 1), (1, 2), (2, 3), (0, 3), (0, 2)],
    ...     fn=[1.0] * 5)
    >>> face_cycles(s).lengths.tolist()
    [3, 3]
    """
    if not isinstance(snapshot, Snapshot):
        raise InputError(f"face_cycles expects a Snapshot, got {type(snapshot).__name__}")
    c = snapshot.contacts
    n = snapshot.n_particles
    if len(c) == 0:
        raise DegenerateDataError("face_cycles needs a snapshot with contacts, got 0")
    # one contact per (pair, image): keep the first
    key = (c.i * n + c.j) * 9 + (c.image[:, 0] + 1) * 3 + (c.image[:, 1] + 1)
    _, first = np.unique(key, return_index=True)
    first = np.sort(first)
    i, j, br = c.i[first], c.j[first], c.branch[first]
    bridge = _bridges(n, i, j)
    i, j, br = i[~bridge], j[~bridge], br[~bridge]
    if i.size == 0:
        raise DegenerateDataError("face_cycles: every contact is a bridge; the network has no face")
    m = i.size
    # half-edges h = 0..2m-1: h < m goes i -> j, h >= m goes j -> i
    tail = np.concatenate([i, j])
    head = np.concatenate([j, i])
    vec = np.concatenate([br, -br])
    twin = np.concatenate([np.arange(m, 2 * m), np.arange(m)])
    ang = np.arctan2(vec[:, 1], vec[:, 0])
    order = np.lexsort((ang, tail))  # half-edges around each disc, counter-clockwise
    start = np.searchsorted(tail[order], np.arange(n + 1))
    rank = np.empty(2 * m, np.int64)
    rank[order] = np.arange(2 * m)
    # next half-edge of the face to the left: at the head, turn to the previous
    # outgoing half-edge in counter-clockwise order from the twin (clockwise turn)
    t = twin
    v = head
    r = rank[t] - start[v]
    deg = start[v + 1] - start[v]
    nxt = order[start[v] + (r - 1) % deg]
    seen = np.zeros(2 * m, bool)
    lengths, areas = [], []
    for h0 in range(2 * m):
        if seen[h0]:
            continue
        h, L, area, p = h0, 0, 0.0, np.zeros(2)
        while not seen[h]:
            seen[h] = True
            q = p + vec[h]
            area += p[0] * q[1] - p[1] * q[0]
            p = q
            L += 1
            h = nxt[h]
        lengths.append(L)
        areas.append(0.5 * area)
    lengths = np.array(lengths, np.int64)
    areas = np.array(areas)
    periodic = bool(np.any(c.image != 0))
    keep = areas > 0 if not periodic else np.ones(lengths.size, bool)
    return FaceCycles(lengths=lengths[keep], n_bridges=int(bridge.sum()), periodic=periodic)

"""Contact networks of single snapshots, array first.

A snapshot's contacts are kept as arrays (``i < j``, forces, branch vectors); this
module turns them into graph statistics without building a dict-of-dict graph:
degree and strength (sum of contact-force magnitudes) per particle, the weighted
clustering coefficient, assortativity, rattlers, the strong and weak sub-networks
(their distributions: :mod:`forcenet.network.distributions`; force chains:
:mod:`forcenet.network.chains`). :func:`to_networkx` and
:func:`adjacency_matrix` / :func:`weight_matrix` give the ``networkx`` and
``scipy.sparse`` views on request, and every statistic also accepts a
``networkx.Graph`` (e.g. a Barabasi-Albert graph from :mod:`forcenet.network.models`), so
contact networks and model graphs go through the same code.

Weights
-------
For a :class:`~forcenet.core.snapshot.Snapshot` or :class:`~forcenet.core.contacts.ContactSet`
``weight`` is ``"total"`` (``|f| = hypot(fn, ft)``, N), ``"normal"`` (``fn``, N) or
``None`` (unweighted). For a ``networkx.Graph`` it is an edge-attribute name;
``"total"`` means the ``"weight"`` attribute that :func:`to_networkx` writes and
``"normal"`` the ``"fn"`` attribute. Negative weights are rejected.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from forcenet._deprecate import warn_renamed_attribute
from forcenet.core.contacts import ContactSet, prune_rattlers
from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network._common import _nonempty

__all__ = [
    "EdgeArrays",
    "edge_arrays",
    "to_networkx",
    "contacts_from_networkx",
    "adjacency_matrix",
    "weight_matrix",
    "degree",
    "strength",
    "weighted_clustering",
    "assortativity",
    "rattlers",
    "strong_weak",
    "subnetwork",
]


# --------------------------------------------------------------------------------------
# input normalisation
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class EdgeArrays:
    """A graph as plain arrays: ``n`` nodes ``0..n-1`` and ``M`` edges ``(i, j, w)``.

    Attributes
    ----------
    n : int
        Number of nodes (particles).
    i, j : (M,) ndarray of int64
        Edge end points.
    w : (M,) ndarray of float64
        Edge weights (N for contact forces; 1 when unweighted).
    nodes : list or None
        Original node labels of a networkx graph (``nodes[k]`` is node ``k``);
        None for snapshots (labels are particle ids).
    """

    n: int
    i: np.ndarray
    j: np.ndarray
    w: np.ndarray
    nodes: list | None = None

    @property
    def n_nodes(self) -> int:
        """Number of nodes (the same as :attr:`n`)."""
        return int(self.n)

    @property
    def n_edges(self) -> int:
        """Number of edges M."""
        return int(self.i.size)

    @property
    def m(self) -> int:
        """Deprecated name of :attr:`n_edges`."""
        warn_renamed_attribute("EdgeArrays", "m", "n_edges")
        return self.n_edges


def _is_nx(G) -> bool:
    try:
        import networkx as nx
    except ImportError:  # pragma: no cover - networkx is a core dependency
        return False
    return isinstance(G, nx.Graph)


def edge_arrays(G, weight="total") -> EdgeArrays:
    """Normalise a Snapshot, ContactSet, EdgeArrays or networkx graph to arrays.

    Parameters
    ----------
    G : Snapshot, ContactSet, EdgeArrays or networkx.Graph
        A ContactSet has ``max(j) + 1`` nodes (use a Snapshot to keep isolated
        trailing particles).
    weight : {"total", "normal"}, str or None
        See the module docstring.

    Returns
    -------
    EdgeArrays

    Raises
    ------
    InputError
        Unknown input type, unknown weight, directed graph or negative weights.

    Examples
    --------
    >>> import networkx as nx
    >>> e = edge_arrays(nx.path_graph(3), weight=None)
    >>> e.n, e.i.tolist(), e.j.tolist(), e.w.tolist()
    (3, [0, 1], [1, 2], [1.0, 1.0])
    """
    if isinstance(G, EdgeArrays):
        return G
    if isinstance(G, Snapshot):
        return _from_contacts(G.contacts, G.n_particles, weight)
    if isinstance(G, ContactSet):
        n = int(G.j.max()) + 1 if len(G) else 0
        return _from_contacts(G, n, weight)
    if _is_nx(G):
        if G.is_directed():
            raise InputError("expected an undirected graph, got a directed networkx graph")
        nodes = list(G.nodes)
        index = {u: k for k, u in enumerate(nodes)}
        attr = {"total": "weight", "normal": "fn"}.get(weight, weight)
        m = G.number_of_edges()
        i = np.empty(m, np.int64)
        j = np.empty(m, np.int64)
        w = np.ones(m)
        for e, (u, v, d) in enumerate(G.edges(data=True)):
            a, b = index[u], index[v]
            i[e], j[e] = min(a, b), max(a, b)
            if attr is not None:
                w[e] = d.get(attr, 1.0)
        _check_weights(w)
        return EdgeArrays(len(nodes), i, j, w, nodes)
    raise InputError(f"expected a Snapshot, ContactSet or networkx.Graph, got {type(G).__name__}")


def _from_contacts(c: ContactSet, n: int, weight) -> EdgeArrays:
    if weight is None:
        w = np.ones(len(c))
    elif weight in ("total", "normal"):
        w = c.magnitude(weight)
    else:
        raise InputError(f"weight must be 'total', 'normal' or None for contacts, got {weight!r}")
    return EdgeArrays(int(n), c.i, c.j, w, None)


def _check_weights(w: np.ndarray) -> None:
    if w.size and not np.all(np.isfinite(w)):
        raise InputError("edge weights must be finite numbers")
    if w.size and np.any(w < 0):
        k = int(np.argmin(w))
        raise InputError(f"edge weights must be >= 0, got {w[k]!r} at edge {k}")


# --------------------------------------------------------------------------------------
# views
# --------------------------------------------------------------------------------------
def to_networkx(snapshot: Snapshot, *, multigraph: bool = False):
    """The contact network of a snapshot as a ``networkx.Graph``.

    Parameters
    ----------
    snapshot : Snapshot
    multigraph : bool
        Return a ``networkx.MultiGraph`` (needed only when a pair touches through
        two periodic images, possible in cells smaller than four diameters).

    Returns
    -------
    networkx.Graph
        Nodes ``0..N-1`` with ``radius`` (m) and ``position`` ((2,) m, read-only). Edges with
        ``fn``, ``ft`` (N), ``weight`` (``|f|``, N), ``force`` ((2,) force by the
        smaller id on the larger, N), ``fx``, ``fy`` (N), ``normal``, ``branch``
        ((2,) m), ``image`` ((2,) int), ``point`` ((2,) m), ``overlap`` (m),
        ``sliding`` (bool), ``spring`` (m) and ``contact`` (its index in
        ``snapshot.contacts``). Vector attributes are read-only row views of the
        snapshot's arrays.

    Raises
    ------
    InputError
        If a pair appears twice and ``multigraph`` is False.

    Examples
    --------
    >>> s = Snapshot.from_arrays(box=(4.0, 4.0), positions=[[0, 0], [1.9, 0]],
    ...                          radii=[1, 1], pairs=[(0, 1)], fn=[0.5])
    >>> G = to_networkx(s)
    >>> G.number_of_nodes(), G.edges[0, 1]["fn"], G.edges[0, 1]["weight"]
    (2, 0.5, 0.5)
    """
    import networkx as nx

    if not isinstance(snapshot, Snapshot):
        raise InputError(f"to_networkx expects a Snapshot, got {type(snapshot).__name__}")
    c = snapshot.contacts
    if not multigraph and len(c):
        key = c.i * snapshot.n_particles + c.j
        if np.unique(key).size != key.size:
            raise InputError(
                "a particle pair touches through two periodic images; pass multigraph=True"
            )
    G = nx.MultiGraph() if multigraph else nx.Graph()
    G.graph.update(step=snapshot.step, time=snapshot.time, pressure=snapshot.pressure)
    pos, rad = snapshot.positions, snapshot.radii
    G.add_nodes_from(
        (k, {"radius": float(rad[k]), "position": pos[k]}) for k in range(snapshot.n_particles)
    )
    f = c.forces()
    f.setflags(write=False)
    ii, jj = c.i.tolist(), c.j.tolist()
    scalars = {
        "fn": c.fn,
        "ft": c.ft,
        "weight": c.magnitude("total"),
        "fx": f[:, 0],
        "fy": f[:, 1],
        "overlap": c.overlap,
        "sliding": c.sliding,
        "spring": c.spring,
    }
    # read-only row views of the contact arrays: no per-edge copies
    vectors = {
        "force": f,
        "normal": c.normal,
        "branch": c.branch,
        "image": c.image,
        "point": c.point,
    }
    names = list(scalars)
    rows = list(zip(*(a.tolist() for a in scalars.values())))
    vnames, varrs = list(vectors), list(vectors.values())
    G.add_edges_from(
        (
            ii[e],
            jj[e],
            {**dict(zip(names, rows[e])), **dict(zip(vnames, (a[e] for a in varrs))), "contact": e},
        )
        for e in range(len(c))
    )
    return G


def contacts_from_networkx(G) -> ContactSet:
    """Rebuild a ContactSet from a graph made by :func:`to_networkx`.

    Contacts come back in their original order (edge attribute ``contact``), so
    ``contacts_from_networkx(to_networkx(s))`` reproduces ``s.contacts`` exactly.

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Parameters
    ----------
    G : networkx.Graph or networkx.MultiGraph
        Made by :func:`to_networkx` (edge attributes ``contact``, ``fn``, ``ft``, ...).

    Returns
    -------
    ContactSet
        The contacts, in their original order.

    Examples
    --------
    >>> s = Snapshot.from_arrays(box=(4.0, 4.0), positions=[[0, 0], [1.9, 0]],
    ...                          radii=[1, 1], pairs=[(1, 0)], fn=[0.5], ft=[0.1])
    >>> c = contacts_from_networkx(to_networkx(s))
    >>> c.i.tolist(), c.j.tolist(), c.fn.tolist(), c.ft.tolist()
    ([0], [1], [0.5], [0.1])
    """
    edges = list(G.edges(data=True))
    need = ("fn", "ft", "normal", "branch", "image", "point", "overlap", "sliding", "spring")
    for u, v, d in edges[:1]:
        missing = [k for k in need if k not in d]
        if missing:
            raise InputError(
                f"edge ({u}, {v}) lacks attributes {missing}; "
                "expected a graph made by forcenet.network.graph.to_networkx"
            )
    order = np.argsort([d.get("contact", k) for k, (_, _, d) in enumerate(edges)], kind="stable")
    edges = [edges[k] for k in order]
    if not edges:
        return ContactSet.empty()
    uv = np.array([(min(u, v), max(u, v)) for u, v, _ in edges], np.int64)
    col = lambda k: np.array([d[k] for _, _, d in edges])  # noqa: E731
    # an edge stored as (u > v) keeps the force orientation of the contact (i < j)
    return ContactSet(
        i=uv[:, 0],
        j=uv[:, 1],
        fn=col("fn"),
        ft=col("ft"),
        normal=col("normal"),
        branch=col("branch"),
        image=col("image").astype(np.int64),
        point=col("point"),
        overlap=col("overlap"),
        sliding=col("sliding").astype(bool),
        spring=col("spring"),
    )


def _sparse(e: EdgeArrays, w: np.ndarray):
    a = np.concatenate([e.i, e.j])
    b = np.concatenate([e.j, e.i])
    return sp.csr_array((np.concatenate([w, w]), (a, b)), shape=(e.n, e.n))


def adjacency_matrix(G) -> sp.csr_array:
    """Symmetric (N, N) sparse adjacency: entry = number of contacts of the pair.

    Parameters
    ----------
    G : Snapshot, ContactSet or networkx.Graph
        The network (see :func:`edge_arrays` for what is accepted).

    Returns
    -------
    scipy.sparse.csr_array of float64, (N, N)
        Contacts per pair, symmetric.

    Examples
    --------
    >>> import networkx as nx
    >>> adjacency_matrix(nx.path_graph(3)).toarray().tolist()
    [[0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]]
    """
    e = edge_arrays(G, None)
    return _sparse(e, np.ones(e.n_edges))


def weight_matrix(G, weight="total") -> sp.csr_array:
    """Symmetric (N, N) sparse weight matrix (N for contact forces); row sums = strength.

    Parameters
    ----------
    G : Snapshot, ContactSet or networkx.Graph
        The network (see :func:`edge_arrays` for what is accepted).
    weight : {'total', 'normal'}, str or None
        Edge weight: ``|f|`` or ``fn`` (N) for contacts, an edge attribute for a
        networkx graph, None for unweighted (see the module docs).

    Returns
    -------
    scipy.sparse.csr_array of float64, (N, N)
        Summed contact weights per pair (N for forces), symmetric.

    Examples
    --------
    >>> s = Snapshot.from_arrays(box=(4.0, 4.0), positions=[[0, 0], [1.9, 0]],
    ...                          radii=[1, 1], pairs=[(0, 1)], fn=[0.5])
    >>> weight_matrix(s).toarray().tolist()
    [[0.0, 0.5], [0.5, 0.0]]
    """
    e = edge_arrays(G, weight)
    return _sparse(e, e.w)


def degree(G) -> np.ndarray:
    """(N,) ndarray of int64: number of contacts (edges) of every node.

    Parameters
    ----------
    G : Snapshot, ContactSet or networkx.Graph
        The network (see :func:`edge_arrays` for what is accepted).

    Returns
    -------
    (N,) ndarray of int64
        Degree of every node.

    Examples
    --------
    >>> import networkx as nx
    >>> degree(nx.star_graph(3)).tolist()
    [3, 1, 1, 1]
    """
    e = edge_arrays(G, None)
    return np.bincount(e.i, minlength=e.n) + np.bincount(e.j, minlength=e.n)


def strength(G, weight="total") -> np.ndarray:
    """(N,) ndarray of float64: sum of edge weights (N) of every node.

    Parameters
    ----------
    G : Snapshot, ContactSet or networkx.Graph
        The network (see :func:`edge_arrays` for what is accepted).
    weight : {'total', 'normal'}, str or None
        Edge weight: ``|f|`` or ``fn`` (N) for contacts, an edge attribute for a
        networkx graph, None for unweighted (see the module docs).

    Returns
    -------
    (N,) ndarray of float64, N
        Strength of every node (unit of the weight).

    Examples
    --------
    >>> s = Snapshot.from_arrays(box=(4.0, 4.0), positions=[[0, 0], [1.9, 0]],
    ...                          radii=[1, 1], pairs=[(0, 1)], fn=[0.5])
    >>> strength(s).tolist()
    [0.5, 0.5]
    """
    e = edge_arrays(G, weight)
    return np.bincount(e.i, e.w, e.n) + np.bincount(e.j, e.w, e.n)


# --------------------------------------------------------------------------------------
# clustering and assortativity
# --------------------------------------------------------------------------------------
def weighted_clustering(G, weight="total") -> np.ndarray:
    """Per-node weighted clustering coefficient (Onnela et al. 2005).

    ``c_i = 1 / (k_i (k_i - 1)) sum_{j,h} (w_ij w_ih w_jh)^(1/3)`` with weights
    normalised by the largest one (J.-P. Onnela, J. Saramaki, J. Kertesz, K. Kaski,
    Phys. Rev. E 71, 065103 (2005)); the same definition as
    ``networkx.clustering(G, weight=...)``. With ``weight=None`` it is the ordinary
    clustering coefficient. Nodes with fewer than two neighbours get 0.

    Parameters
    ----------
    G : Snapshot, ContactSet or networkx.Graph
    weight : {"total", "normal"}, str or None

    Returns
    -------
    (N,) ndarray of float64

    Examples
    --------
    >>> import networkx as nx
    >>> weighted_clustering(nx.complete_graph(3), weight=None).tolist()
    [1.0, 1.0, 1.0]
    """
    e = edge_arrays(G, weight)
    _nonempty(e, "weighted_clustering")
    # several contacts of one pair (two images) count as one neighbour, with the
    # summed weight
    W = _sparse(e, e.w)
    W.sum_duplicates()
    A = W.copy()
    A.data[:] = 1.0
    k = np.asarray(A.sum(axis=1)).ravel()
    wmax = W.data.max() if W.nnz else 0.0
    if weight is not None:
        if wmax == 0:  # every weight is zero: no weighted triangle
            return np.zeros(e.n)
        C = W / wmax
        C.data = np.cbrt(C.data)
    else:
        C = A
    tri = np.asarray((C @ C).multiply(C).sum(axis=1)).ravel()
    den = k * (k - 1)
    out = np.zeros(e.n)
    ok = den > 0
    out[ok] = tri[ok] / den[ok]
    return out


def assortativity(G, by: str = "degree", weight="total") -> float:
    """Assortativity coefficient: Pearson correlation of end-point values over edges.

    ``by="degree"`` is Newman's degree assortativity (M. E. J. Newman, Phys. Rev.
    Lett. 89, 208701 (2002)), equal to
    ``networkx.degree_assortativity_coefficient``; ``by="strength"`` correlates the
    strengths of the two particles of each contact.

    Raises
    ------
    DegenerateDataError
        If there are no edges or all end-point values are equal.

    Parameters
    ----------
    G : Snapshot, ContactSet or networkx.Graph
        The network (see :func:`edge_arrays` for what is accepted).
    by : {'degree', 'strength'}
        The node value correlated over edges.
    weight : {'total', 'normal'}, str or None
        Edge weight: ``|f|`` or ``fn`` (N) for contacts, an edge attribute for a
        networkx graph, None for unweighted (see the module docs).

    Returns
    -------
    float
        Pearson correlation in [-1, 1].

    Examples
    --------
    >>> import networkx as nx
    >>> round(assortativity(nx.star_graph(4)), 6)
    -1.0
    """
    e = edge_arrays(G, weight if by == "strength" else None)
    if by == "degree":
        x = (np.bincount(e.i, minlength=e.n) + np.bincount(e.j, minlength=e.n)).astype(float)
    elif by == "strength":
        x = np.bincount(e.i, e.w, e.n) + np.bincount(e.j, e.w, e.n)
    else:
        raise InputError(f"by must be 'degree' or 'strength', got {by!r}")
    if e.n_edges == 0:
        raise DegenerateDataError("assortativity needs at least one edge, got 0")
    a = np.concatenate([x[e.i], x[e.j]])
    b = np.concatenate([x[e.j], x[e.i]])
    sa = a.std()
    if sa == 0:
        raise DegenerateDataError("assortativity undefined: every edge end has the same value")
    return float(np.mean((a - a.mean()) * (b - b.mean())) / sa**2)


# --------------------------------------------------------------------------------------
# rattlers, strong / weak network
# --------------------------------------------------------------------------------------
def _is_frictional(G) -> bool:
    if isinstance(G, Snapshot):
        params = G.metadata.get("params")
        for where in (params if isinstance(params, Mapping) else {}, G.metadata):
            for key in ("mu", "friction"):
                if where.get(key) is not None:
                    try:
                        return float(where[key]) > 0
                    except (TypeError, ValueError):
                        pass
        return bool(np.any(G.contacts.ft != 0))
    if isinstance(G, ContactSet):
        return bool(np.any(G.ft != 0))
    return True


def rattlers(G, *, min_contacts: int | None = None) -> np.ndarray:
    """Rattlers: particles that carry no load in a stable way, found iteratively.

    Particles with fewer than ``min_contacts`` contacts are removed together with
    their contacts, and the test is repeated until nothing changes (removing a
    rattler may turn a neighbour into one).

    The default threshold follows mechanical stability of a disc: a frictionless
    disc needs ``d + 1 = 3`` contacts (its forces all pass through the centre, so
    two can only balance if collinear, which is unstable), a frictional one 2
    (two contact forces inside their friction cones can balance along the chord).
    A Snapshot counts as frictional when ``metadata["params"]["mu"]`` (or
    ``"friction"``, or the same keys at the top of ``metadata``) is > 0, else when
    any contact has ``ft != 0``; a networkx graph counts as frictional (threshold 2).

    Parameters
    ----------
    G : Snapshot, ContactSet or networkx.Graph
    min_contacts : int, optional
        Override the threshold (>= 1).

    Returns
    -------
    (N,) ndarray of bool
        True for rattlers.

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> import networkx as nx
    >>> G = nx.Graph([(0, 1), (1, 2), (2, 0), (2, 3)])  # triangle plus a dangling node
    >>> rattlers(G).tolist()
    [False, False, False, True]
    >>> rattlers(G, min_contacts=3).tolist()
    [True, True, True, True]
    """
    if min_contacts is None:
        min_contacts = 2 if _is_frictional(G) else 3
    if int(min_contacts) < 1:
        raise InputError(f"min_contacts must be >= 1, got {min_contacts!r}")
    e = edge_arrays(G, None)
    return prune_rattlers(e.i, e.j, e.n, int(min_contacts))[0]


def strong_weak(G, weight="total") -> tuple[np.ndarray, np.ndarray]:
    """Masks of the strong (``f > <f>``) and weak (``f <= <f>``) contacts.

    The split at the mean force follows F. Radjai, D. E. Wolf, M. Jean,
    J.-J. Moreau, Phys. Rev. Lett. 80, 61 (1998): the strong network carries the
    deviatoric load, the weak one props it.

    Returns
    -------
    strong, weak : (M,) ndarray of bool
        Complementary masks over the contacts (edges, in input order).

    Raises
    ------
    DegenerateDataError
        If there are no contacts.

    Parameters
    ----------
    G : Snapshot, ContactSet or networkx.Graph
        The network (see :func:`edge_arrays` for what is accepted).
    weight : {'total', 'normal'}, str or None
        Edge weight: ``|f|`` or ``fn`` (N) for contacts, an edge attribute for a
        networkx graph, None for unweighted (see the module docs).

    Examples
    --------
    >>> s = Snapshot.from_arrays(box=(9.0, 9.0), positions=[[0, 0], [1.9, 0], [0, 1.9]],
    ...                          radii=[1, 1, 1], pairs=[(0, 1), (0, 2)], fn=[1.0, 3.0])
    >>> [m.tolist() for m in strong_weak(s)]
    [[False, True], [True, False]]
    """
    e = edge_arrays(G, weight)
    if e.n_edges == 0:
        raise DegenerateDataError("strong_weak needs at least one contact, got 0")
    strong = e.w > e.w.mean()
    return strong, ~strong


def subnetwork(snapshot: Snapshot, mask) -> Snapshot:
    """A Snapshot keeping only the contacts selected by ``mask``.

    The measured stress of the full packing is kept (it is a property of the state,
    not of the selection). Use with :func:`strong_weak`:
    ``subnetwork(s, strong_weak(s)[0])`` is the strong network.

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Parameters
    ----------
    snapshot : Snapshot
        The full state.
    mask : (M,) array_like of bool, or array_like of int
        Contacts to keep.

    Returns
    -------
    Snapshot
        The state with the selected contacts only.
    """
    if not isinstance(snapshot, Snapshot):
        raise InputError(f"subnetwork expects a Snapshot, got {type(snapshot).__name__}")
    return snapshot.with_(contacts=snapshot.contacts.select(np.asarray(mask)))

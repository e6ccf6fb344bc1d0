"""Persistent homology of the force-filtered contact network.

After M. Kramar, A. Goullet, L. Kondic and K. Mischaikow, "Persistence of force
networks in compressed granular media", Phys. Rev. E 87, 042207 (2013) and
"Quantifying force networks in particulate systems", Physica D 283, 37 (2014):
the network is filtered by force from the strongest contact down. At threshold
``theta`` the complex holds the contacts with ``f >= theta``, their discs (a disc
enters with its strongest contact), and every triangle of contacts all present
(the flag, or clique, complex). ``beta_0`` counts connected force clusters and
``beta_1`` loops of strong contacts not filled by triangles. A class born at force
``b`` and dying at ``d <= b`` is a point ``(b, d)`` of the persistence diagram.

Conventions
    Forces are divided by their mean (``normalise=True``, default), so diagrams of
    different pressures compare. The classes alive when every contact is in (the
    final components, the loops that triangles never fill) die at force 0; their
    persistence is their birth. ``total_persistence(dim) = sum (b - d)``.

Engines
    gudhi (``SimplexTree`` with the filtration ``-f``, expanded to triangles) computes
    the diagrams; ripser, on the same flag complex given as a sparse filtration
    matrix, is the cross-check in ``tests/test_network_homology.py``. Distances
    between diagrams are gudhi's bottleneck and Hera's Wasserstein (order 1 and 2)
    distances, in units of the mean force.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from forcenet._results import Result
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.graph import edge_arrays

__all__ = ["PersistenceDiagrams", "force_persistence", "diagram_distance"]


def _import_gudhi():
    try:
        import gudhi
    except ImportError as ex:  # pragma: no cover - in forcenet[network]
        raise ImportError(
            "persistent homology needs gudhi: pip install 'forcenet[network]'"
        ) from ex
    return gudhi


@dataclass(frozen=True, eq=False)
class PersistenceDiagrams(Result):
    """beta_0 and beta_1 persistence diagrams of a force-filtered network.

    Attributes
    ----------
    dgm0, dgm1 : (P, 2) ndarray of float64
        ``(birth, death)`` in force units (``f / <f>`` when normalised, else N),
        ``birth >= death >= 0``.
    scale : float, N
        The force unit (mean force, or 1).
    n_nodes, n_edges, n_triangles : int
        Size of the final complex.
    """

    dgm0: np.ndarray
    dgm1: np.ndarray
    scale: float
    n_nodes: int
    n_edges: int
    n_triangles: int

    def diagram(self, dim: int) -> np.ndarray:
        """The diagram of dimension ``dim``.

        Parameters
        ----------
        dim : {0, 1}

        Returns
        -------
        (P, 2) ndarray of float64

        Raises
        ------
        InputError
            If ``dim`` is not 0 or 1.
        """
        if dim not in (0, 1):
            raise InputError(f"dim must be 0 or 1, got {dim!r}")
        return self.dgm0 if dim == 0 else self.dgm1

    def betti(self, dim: int, theta: float) -> int:
        """Betti number of the complex at a threshold.

        Parameters
        ----------
        dim : {0, 1}
        theta : float
            Threshold, force units of the diagrams.

        Returns
        -------
        int
        """
        d = self.diagram(dim)
        return int(np.count_nonzero((d[:, 0] >= theta) & (d[:, 1] < theta)))

    def total_persistence(self, dim: int, p: float = 1.0) -> float:
        """Total persistence ``sum (b - d)^p`` of one diagram.

        Parameters
        ----------
        dim : {0, 1}
        p : float
            Exponent.

        Returns
        -------
        float
            Force units to the power ``p``.
        """
        d = self.diagram(dim)
        return float(np.sum((d[:, 0] - d[:, 1]) ** p))

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        return (
            f"persistence of the force-filtered flag complex ({self.n_nodes} nodes, "
            f"{self.n_edges} contacts, {self.n_triangles} triangles; forces in units of "
            f"{self.scale:.4g} N): beta_0 {len(self.dgm0)} classes, total persistence "
            f"{self.total_persistence(0):.4g}; beta_1 {len(self.dgm1)} classes, total "
            f"persistence {self.total_persistence(1):.4g}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "method": "flag complex filtered by decreasing force (Kramar et al. 2013), gudhi",
            "scale": self.scale,
            "n_nodes": self.n_nodes,
            "n_edges": self.n_edges,
            "n_triangles": self.n_triangles,
            "n0": int(len(self.dgm0)),
            "n1": int(len(self.dgm1)),
            "total_persistence0": self.total_persistence(0),
            "total_persistence1": self.total_persistence(1),
            "betti1_at_mean": self.betti(1, 1.0) if self.scale != 1.0 else None,
        }


def force_persistence(G, *, weight="total", normalise: bool = True) -> PersistenceDiagrams:
    """beta_0 and beta_1 diagrams of the flag complex filtered by decreasing force.

    Parameters
    ----------
    G : Snapshot, ContactSet, EdgeArrays or networkx.Graph
        Discs without contacts are left out. Two contacts of one pair (periodic
        images) count once, with the larger force.
    weight : {"total", "normal"}, str
        The filtering force, N.
    normalise : bool
        Divide the forces by their mean.

    Returns
    -------
    PersistenceDiagrams

    Raises
    ------
    DegenerateDataError
        No contact, or every force zero.

    Examples
    --------
    A square of forces 4, 3, 2, 1 closed by a diagonal of force 0.5 (two triangles):
    one component born at 4 that never dies, discs 2 and 3 born at 3 and 2 merging
    at once, and the loop closed at 1 filled at 0.5.

    >>> import networkx as nx
    >>> G = nx.Graph()
    >>> G.add_weighted_edges_from([(0, 1, 4.), (1, 2, 3.), (2, 3, 2.), (3, 0, 1.), (0, 2, .5)])
    >>> d = force_persistence(G, normalise=False)
    >>> d.dgm0.tolist(), d.dgm1.tolist()
    ([[4.0, 0.0]], [[1.0, 0.5]])
    """
    if weight is None:
        raise InputError("force_persistence needs a force weight ('total' or 'normal'), got None")
    e = edge_arrays(G, weight)
    if e.n_edges == 0:
        raise DegenerateDataError("force_persistence needs a network with contacts, got 0")
    # simple graph, larger force of duplicate pairs
    key = e.i * e.n + e.j
    order = np.lexsort((-e.w, key))
    first = np.ones(order.size, bool)
    first[1:] = key[order][1:] != key[order][:-1]
    sel = order[first]
    i, j, w = e.i[sel], e.j[sel], e.w[sel]
    scale = float(w.mean()) if normalise else 1.0
    if not scale > 0:
        raise DegenerateDataError("force_persistence: every contact force is zero")
    f = w / scale
    gudhi = _import_gudhi()
    st = gudhi.SimplexTree()
    fmax = np.zeros(e.n)
    np.maximum.at(fmax, i, f)
    np.maximum.at(fmax, j, f)
    used = np.zeros(e.n, bool)
    used[i] = used[j] = True
    nodes = np.flatnonzero(used)
    st.insert_batch(nodes[None, :].astype(np.int32), -fmax[nodes])
    st.insert_batch(np.vstack([i, j]).astype(np.int32), -f)
    st.expansion(2)
    pairs = st.persistence(homology_coeff_field=2, persistence_dim_max=True)
    dg = {0: [], 1: []}
    for dim, (b, d) in pairs:
        if dim in dg:
            dg[dim].append((-b, 0.0 if not np.isfinite(d) else -d))
    n_tri = sum(1 for s, _ in st.get_skeleton(2) if len(s) == 3)
    arr = {k: np.array(v, float).reshape(-1, 2) for k, v in dg.items()}
    for k in arr:
        a = arr[k]
        arr[k] = a[np.lexsort((-a[:, 1], -a[:, 0]))] if a.size else a
    return PersistenceDiagrams(arr[0], arr[1], scale, int(nodes.size), int(i.size), n_tri)


def diagram_distance(a, b, *, dim: int = 1, metric: str = "bottleneck") -> float:
    """Distance between the diagrams of two states (force units of each).

    Parameters
    ----------
    a, b : PersistenceDiagrams or (P, 2) array_like
        Diagrams ``(birth, death)`` with ``birth >= death``.
    dim : {0, 1}
        Used when ``a`` and ``b`` are PersistenceDiagrams.
    metric : {"bottleneck", "wasserstein1", "wasserstein2"}
        gudhi's bottleneck distance, or Hera's Wasserstein distance of order 1 / 2
        with the sup norm on the plane.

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
    >>> round(diagram_distance([[3.0, 1.0]], [[3.0, 0.5]]), 12)
    0.5
    """
    da = a.diagram(dim) if isinstance(a, PersistenceDiagrams) else np.asarray(a, float)
    db = b.diagram(dim) if isinstance(b, PersistenceDiagrams) else np.asarray(b, float)
    # gudhi expects birth <= death: the reflected (sublevel) diagrams, same distances
    xa = -np.asarray(da, float).reshape(-1, 2)
    xb = -np.asarray(db, float).reshape(-1, 2)
    gudhi = _import_gudhi()
    if metric == "bottleneck":
        return float(gudhi.bottleneck_distance(xa, xb))
    if metric in ("wasserstein1", "wasserstein2"):
        from gudhi import hera

        return float(hera.wasserstein_distance(xa, xb, order=int(metric[-1]), internal_p=np.inf))
    raise InputError(
        f"metric must be 'bottleneck', 'wasserstein1' or 'wasserstein2', got {metric!r}"
    )

"""Degree and strength distributions of a contact network (or any graph).

Both take what :func:`forcenet.network.graph.edge_arrays` accepts: a Snapshot, a
ContactSet with its particle count, or a ``networkx.Graph``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from forcenet._results import Result
from forcenet.errors import DegenerateDataError
from forcenet.network._common import _nonempty
from forcenet.network.graph import EdgeArrays, edge_arrays, rattlers

__all__ = [
    "DegreeDistribution",
    "StrengthDistribution",
    "degree_distribution",
    "strength_distribution",
]


@dataclass(frozen=True, eq=False)
class DegreeDistribution(Result):
    """Degree distribution ``P(k)`` of one graph.

    Attributes
    ----------
    k : (K,) ndarray of int64
        Degrees ``0..k_max``.
    count : (K,) ndarray of int64
        Number of nodes of each degree.
    pk : (K,) ndarray of float64
        ``count / n_nodes``.
    mean : float
        Mean degree (the coordination number ``z`` of a packing).
    n_nodes : int
        Nodes counted.
    n_excluded : int
        Rattlers left out (0 unless ``exclude_rattlers``).
    """

    k: np.ndarray
    count: np.ndarray
    pk: np.ndarray
    mean: float
    n_nodes: int
    n_excluded: int = 0

    def ccdf(self) -> np.ndarray:
        """(K,) ``P(K >= k)``.

        Returns
        -------
        (K,) ndarray of float64
            Share of the nodes with degree ``>= k``, for each ``k`` in ``self.k``.
        """
        return self.pk[::-1].cumsum()[::-1]

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        mode = int(self.k[np.argmax(self.count)])
        return (
            f"degree distribution: {self.n_nodes} nodes ({self.n_excluded} excluded), "
            f"mean k = {self.mean:.4g}, mode {mode}, k_max = {int(self.k[-1])}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "k": self.k.tolist(),
            "count": self.count.tolist(),
            "pk": self.pk.tolist(),
            "mean": self.mean,
            "n_nodes": self.n_nodes,
            "n_excluded": self.n_excluded,
        }


@dataclass(frozen=True, eq=False)
class StrengthDistribution(Result):
    """Distribution of node strengths ``s`` (sum of contact forces, N).

    Attributes
    ----------
    values : (n,) ndarray of float64
        Sorted strengths, N, or ``s / <s>`` if ``normalised``.
    edges : (B + 1,) ndarray of float64
        Histogram bin edges (same unit as ``values``).
    density : (B,) ndarray of float64
        Probability density per bin.
    mean : float
        Mean strength, N (before normalisation).
    normalised : bool
    n_nodes : int
    """

    values: np.ndarray
    edges: np.ndarray
    density: np.ndarray
    mean: float
    normalised: bool
    n_nodes: int

    @property
    def centres(self) -> np.ndarray:
        """(B,) bin midpoints (same unit as ``values``)."""
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    def ccdf(self) -> tuple[np.ndarray, np.ndarray]:
        """Sorted values and ``P(S >= s)`` at each.

        Returns
        -------
        values : (n,) ndarray of float64
            The sorted strengths (N, or ``s / <s>`` if ``normalised``).
        p : (n,) ndarray of float64
            ``1 - k / n`` at the k-th sorted value (ties not merged).
        """
        n = self.values.size
        return self.values, 1.0 - np.arange(n) / n

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        v = self.values
        return (
            f"strength distribution: {self.n_nodes} nodes, mean s = {self.mean:.4g} N, "
            f"CV = {v.std() / v.mean() if v.mean() else float('nan'):.3f}, "
            f"max/mean = {v[-1] / v.mean() if v.mean() else float('nan'):.3g}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "edges": self.edges.tolist(),
            "density": self.density.tolist(),
            "mean": self.mean,
            "normalised": self.normalised,
            "n_nodes": self.n_nodes,
        }


def degree_distribution(
    G, *, exclude_rattlers: bool = False, min_contacts: int | None = None
) -> DegreeDistribution:
    """Degree distribution of a contact network or graph.

    Parameters
    ----------
    G : Snapshot, ContactSet or networkx.Graph
    exclude_rattlers : bool
        Leave out rattlers (see :func:`rattlers`) and their contacts first.
    min_contacts : int, optional
        Rattler threshold, passed to :func:`rattlers`.

    Returns
    -------
    DegreeDistribution

    Raises
    ------
    DegenerateDataError
        If the graph has no nodes (left).

    Examples
    --------
    >>> import networkx as nx
    >>> d = degree_distribution(nx.star_graph(3))
    >>> d.k.tolist(), d.count.tolist(), d.mean
    ([0, 1, 2, 3], [0, 3, 0, 1], 1.5)
    """
    e = edge_arrays(G, None)
    _nonempty(e, "degree_distribution")
    keep = np.ones(e.n, bool)
    if exclude_rattlers:
        keep = ~rattlers(G, min_contacts=min_contacts)
        ce = keep[e.i] & keep[e.j]
        e = EdgeArrays(e.n, e.i[ce], e.j[ce], e.w[ce], e.nodes)
    k = (np.bincount(e.i, minlength=e.n) + np.bincount(e.j, minlength=e.n))[keep]
    if k.size == 0:
        raise DegenerateDataError("degree_distribution: every node is a rattler")
    count = np.bincount(k)
    return DegreeDistribution(
        k=np.arange(count.size),
        count=count,
        pk=count / k.size,
        mean=float(k.mean()),
        n_nodes=int(k.size),
        n_excluded=int(e.n - k.size),
    )


def strength_distribution(
    G, weight="total", *, bins=30, normalise: bool = True, exclude_isolated: bool = True
) -> StrengthDistribution:
    """Distribution of node strengths (sums of contact-force magnitudes).

    Parameters
    ----------
    G : Snapshot, ContactSet or networkx.Graph
    weight : {"total", "normal"} or str
    bins : int or sequence
        Passed to ``numpy.histogram``.
    normalise : bool
        Divide by the mean strength (the paper scales forces by their mean).
    exclude_isolated : bool
        Leave out nodes with no edges (strength 0).

    Returns
    -------
    StrengthDistribution

    Raises
    ------
    DegenerateDataError
        If no node is left or all strengths are 0.

    Examples
    --------
    >>> import networkx as nx
    >>> G = nx.Graph([(0, 1, {"weight": 1.0}), (1, 2, {"weight": 3.0})])
    >>> d = strength_distribution(G, bins=2)
    >>> d.values.tolist(), d.mean
    ([0.375, 1.125, 1.5], 2.6666666666666665)
    """
    e = edge_arrays(G, weight)
    _nonempty(e, "strength_distribution")
    s = np.bincount(e.i, e.w, e.n) + np.bincount(e.j, e.w, e.n)
    if exclude_isolated:
        deg = np.bincount(e.i, minlength=e.n) + np.bincount(e.j, minlength=e.n)
        s = s[deg > 0]
    if s.size == 0 or not np.any(s > 0):
        raise DegenerateDataError("strength_distribution: no node with a positive strength")
    mean = float(s.mean())
    v = np.sort(s / mean if normalise else s)
    density, edges = np.histogram(v, bins=bins, density=True)
    return StrengthDistribution(
        values=v,
        edges=edges,
        density=density,
        mean=mean,
        normalised=bool(normalise),
        n_nodes=int(v.size),
    )

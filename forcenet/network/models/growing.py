"""Growing graphs: Barabasi-Albert, nonlinear preferential attachment, weighted
(Barrat-Barthelemy-Vespignani) growth; each returns a :class:`GrowthHistory`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from forcenet._deprecate import renamed_parameter
from forcenet._results import Result
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.attachment import AttachmentData, AttachmentRecorder
from forcenet.network.models._common import _int, _seed_int
from forcenet.network.models.values import ValueSeries

__all__ = [
    "EXPONENT_RANGE",
    "GrowthHistory",
    "barabasi_albert",
    "nonlinear_preferential_attachment",
    "weighted_growth",
]


EXPONENT_RANGE = (0.0, 3.0)


@dataclass(frozen=True, eq=False)
class GrowthHistory(Result):
    """A graph grown one node at a time, with its attachment events.

    Attributes
    ----------
    model : str
    params : dict
    n_nodes : int
    edges : (E, 2) ndarray of int64
        ``(new node, target)`` in creation order (initial-graph edges first).
    edge_step : (E,) ndarray of int64
        Step that created each edge (the new node's id; -1 for the initial graph).
    weights : (E,) ndarray of float64 or None
        Final edge weights (weighted models).
    degree_data : AttachmentData
        Every target draw, one group per draw (exact for sequential draws without
        replacement).
    strength_data : AttachmentData or None
        Strength-driven events (weighted models; a subsample of the steps).
    checkpoints : (C,) ndarray of int64
        Steps at which ``weight_series`` was recorded.
    weight_series : (C, E0) ndarray of float64 or None
        Weights of the edges present at the first checkpoint, at each checkpoint.
    weight_totals : (C,) ndarray of float64 or None
        Total weight of the graph at each checkpoint.
    """

    model: str
    params: dict
    n_nodes: int
    edges: np.ndarray
    edge_step: np.ndarray
    weights: np.ndarray | None
    degree_data: AttachmentData
    strength_data: AttachmentData | None = None
    checkpoints: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    weight_series: np.ndarray | None = None
    weight_totals: np.ndarray | None = None

    def attachment(self, by: str = "degree") -> AttachmentData:
        """Attachment events by degree or strength (for :mod:`forcenet.network.attachment`).

        Parameters
        ----------
        by : {"degree", "strength"}
            Which events: target draws by degree, or strength-driven events.

        Returns
        -------
        AttachmentData
            ``degree_data`` or ``strength_data``.

        Raises
        ------
        InputError
            If an argument has the wrong type or value (the message names it and what
            was expected).
        DegenerateDataError
            If the data cannot support the computation (too few points, no variation, a
            zero denominator); the message says which.
        """
        if by == "degree":
            return self.degree_data
        if by == "strength":
            if self.strength_data is None:
                raise DegenerateDataError(
                    f"the {self.model} model records no strengths; use by='degree' or "
                    "weighted_growth"
                )
            return self.strength_data
        raise InputError(f"by must be 'degree' or 'strength', got {by!r}")

    def graph(self):
        """The final graph as a ``networkx.Graph`` (edge attribute ``weight``).

        Returns
        -------
        networkx.Graph
            Nodes ``0..n_nodes-1``; weight 1 on every edge of an unweighted model.
        """
        import networkx as nx

        G = nx.Graph()
        G.add_nodes_from(range(self.n_nodes))
        w = np.ones(len(self.edges)) if self.weights is None else self.weights
        G.add_weighted_edges_from((int(a), int(b), float(x)) for (a, b), x in zip(self.edges, w))
        return G

    def degrees(self, step: int | None = None) -> np.ndarray:
        """(N,) degrees after ``step`` (default: the end).

        Parameters
        ----------
        step : int, optional
            Count the edges created up to and including this step (initial-graph
            edges have step -1); default all edges.

        Returns
        -------
        (N,) ndarray of int64
            Degree of every node (0 for nodes not yet added).
        """
        sel = slice(None) if step is None else self.edge_step <= step
        e = self.edges[sel]
        return np.bincount(e[:, 0], minlength=self.n_nodes) + np.bincount(
            e[:, 1], minlength=self.n_nodes
        )

    def series(
        self, kind: str = "degree", n_stages: int = 20, first: int | None = None
    ) -> ValueSeries:
        """Values of the early items over the growth.

        ``kind="degree"``: degrees of the nodes present at step ``first`` (default
        a tenth of the run) at ``n_stages`` steps, against the number of edges.
        ``kind="weight"``: weights of the edges present at the first checkpoint
        (weighted models), against the total weight.

        Parameters
        ----------
        kind : {"degree", "weight"}
            Which values.
        n_stages : int, optional
            Number of (evenly spaced) steps for ``kind="degree"``; default 20.
        first : int, optional
            Step whose nodes are followed for ``kind="degree"``; default a tenth of the
            run (at least 1). Both are ignored for ``kind="weight"``, whose stages are
            the recorded checkpoints.

        Returns
        -------
        ValueSeries
            Values (stages x items) and the load (edges or total weight) of each stage.

        Raises
        ------
        InputError
            If an argument has the wrong type or value (the message names it and what
            was expected).
        DegenerateDataError
            If the data cannot support the computation (too few points, no variation, a
            zero denominator); the message says which.
        """
        if kind == "weight":
            if self.weight_series is None:
                raise DegenerateDataError(f"the {self.model} model records no weights")
            return ValueSeries(
                self.weight_series, self.weight_totals, name="edge weight", load_name="total weight"
            )
        if kind != "degree":
            raise InputError(f"kind must be 'degree' or 'weight', got {kind!r}")
        last = int(self.edge_step.max())
        start = max(1, last // 10) if first is None else int(first)
        steps = np.unique(np.linspace(start, last, int(n_stages)).astype(np.int64))
        nodes = np.arange(self.n_nodes)
        present = nodes <= start
        vals = np.stack([self.degrees(s)[present] for s in steps]).astype(float)
        load = np.array([np.count_nonzero(self.edge_step <= s) for s in steps], float)
        return ValueSeries(vals, load, name="degree", load_name="edges")

    def summary(self) -> str:
        """A short text summary (the numbers, the interval, the verdict).

        Returns
        -------
        str
            Human-readable text, one line or a few.
        """
        k = self.degrees()
        return (
            f"{self.model} growth: {self.n_nodes} nodes, {len(self.edges)} edges, "
            f"mean degree {k.mean():.3g}, max {k.max()}; params {self.params}"
        )

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (nested results as dicts, arrays as lists).

        Returns
        -------
        dict
            Plain Python types only, as written to JSON files.
        """
        return {
            "model": self.model,
            "params": dict(self.params),
            "n_nodes": self.n_nodes,
            "n_edges": int(len(self.edges)),
            "degree_data": self.degree_data.to_dict(),
            "strength_data": None if self.strength_data is None else self.strength_data.to_dict(),
        }


class _DegreeHist:
    """Histogram of degrees of the nodes present, for exact per-draw event groups."""

    def __init__(self, rec: AttachmentRecorder, size: int):
        self.h = np.zeros(size + 2, np.int64)
        self.rec = rec

    def grow(self, k: int):
        if k + 1 >= self.h.size:
            self.h = np.concatenate([self.h, np.zeros(self.h.size, np.int64)])

    def add(self, k: int, count: int = 1):
        self.grow(k)
        self.h[k] += count

    def move(self, k: int, dk: int = 1):
        self.h[k] -= 1
        self.add(k + dk)

    def draw_groups(self, target_degrees) -> None:
        """One group per draw; chosen nodes leave the risk set of later draws."""
        removed = []
        for k in target_degrees:
            ks = np.flatnonzero(self.h)
            chosen = (ks == k).astype(float)
            self.rec.add_hist(ks.astype(float), self.h[ks].astype(float), chosen)
            self.h[k] -= 1
            removed.append(k)
        for k in removed:
            self.h[k] += 1


def _check_growth(n, m):
    n = _int(n, "n", 2)
    m = _int(m, "m", 1)
    if m >= n:
        raise InputError(f"need m < n, got m={m}, n={n}")
    return n, m


def barabasi_albert(n: int, m: int, *, rng=None) -> GrowthHistory:
    """Barabasi-Albert graph (``networkx.barabasi_albert_graph``) with its history.

    networkx starts from a star on ``m + 1`` nodes and joins node ``t`` to ``m``
    distinct earlier nodes drawn with probability proportional to degree
    (A. L. Barabasi, R. Albert, Science 286, 509 (1999)). The edges of node ``t``
    are its attachment events; the degrees before each step are rebuilt from the
    edge order, so :func:`forcenet.network.attachment.fit_kernel` should find ``alpha = 1``.

    Parameters
    ----------
    n : int
        Number of nodes, > m.
    m : int
        Edges per new node, >= 1.
    rng : int, numpy.random.Generator or None

    Returns
    -------
    GrowthHistory

    Examples
    --------
    >>> h = barabasi_albert(100, 2, rng=0)
    >>> h.n_nodes, len(h.edges), h.degree_data.n_events
    (100, 196, 194)
    """
    import networkx as nx

    n, m = _check_growth(n, m)
    rng = np.random.default_rng(rng)
    G = nx.barabasi_albert_graph(n, m, seed=_seed_int(rng))
    m0 = m + 1
    init = [(u, v) for u, v in G.edges() if max(u, v) < m0]
    later = []
    for t in range(m0, n):
        later.extend((t, u) for u in G.adj[t] if u < t)
    edges = np.array(init + later, np.int64).reshape(-1, 2)
    step = np.where(edges.max(axis=1) < m0, -1, edges.max(axis=1))
    rec = AttachmentRecorder("degree", f"Barabasi-Albert n={n}, m={m}")
    deg = np.zeros(n, np.int64)
    for u, v in init:
        deg[u] += 1
        deg[v] += 1
    hist = _DegreeHist(rec, int(deg.max()) + m + 2)
    for u in range(m0):
        hist.add(int(deg[u]))
    pos = len(init)
    for t in range(m0, n):
        targets = edges[pos : pos + m, 1]
        pos += m
        hist.draw_groups([int(deg[u]) for u in targets])
        for u in targets:
            hist.move(int(deg[u]))
            deg[u] += 1
        deg[t] = m
        hist.add(m)
    return GrowthHistory(
        model="barabasi-albert",
        params={"n": n, "m": m},
        n_nodes=n,
        edges=edges,
        edge_step=step,
        weights=None,
        degree_data=rec.finish(),
    )


def _check_pa_exponent(exponent) -> float:
    try:
        a = float(exponent)
    except (TypeError, ValueError):
        raise InputError(f"exponent must be a real number, got {exponent!r}") from None
    lo, hi = EXPONENT_RANGE
    if not (np.isfinite(a) and lo <= a <= hi):
        raise InputError(
            f"exponent must lie in [{lo}, {hi}] (A(k) = k^exponent; beyond {hi} one "
            f"hub takes essentially every edge), got {exponent!r}"
        )
    return a


def _draw_distinct(rng, weights, m):
    """m distinct indices drawn sequentially with probability proportional to weights."""
    w = np.array(weights, dtype=np.float64)
    out = []
    for _ in range(m):
        c = np.cumsum(w)
        k = int(np.searchsorted(c, rng.random() * c[-1], "right"))
        k = min(k, w.size - 1)
        while w[k] == 0:  # floating-point edge case at the end of the cumsum
            k -= 1
        out.append(k)
        w[k] = 0.0
    return out


@renamed_parameter("alpha", "exponent")
def nonlinear_preferential_attachment(
    n: int, m: int, exponent: float, *, rng=None
) -> GrowthHistory:
    """Nonlinear preferential attachment ``A(k) = k^exponent`` with its history.

    Starts from a complete graph on ``m + 1`` nodes; node ``t`` joins ``m`` distinct
    earlier nodes drawn one after the other with probability ``k^exponent`` (P. L.
    Krapivsky, S. Redner, F. Leyvraz, Phys. Rev. Lett. 85, 4629 (2000)). Each draw
    is recorded as its own event group with the nodes already drawn removed, so the
    likelihood of :func:`forcenet.network.attachment.fit_kernel` is exact.
    ``exponent > 1`` condenses the edges onto a few hubs.

    Parameters
    ----------
    n, m : int
    exponent : float
        In :data:`EXPONENT_RANGE` ([0, 3]).
    rng : int, numpy.random.Generator or None

    Returns
    -------
    GrowthHistory

    Examples
    --------
    >>> h = nonlinear_preferential_attachment(200, 1, 0.5, rng=3)
    >>> len(h.edges), h.degree_data.n_events
    (199, 198)
    """
    n, m = _check_growth(n, m)
    exponent = _check_pa_exponent(exponent)
    rng = np.random.default_rng(rng)
    m0 = m + 1
    init = [(u, v) for u in range(m0) for v in range(u + 1, m0)]
    edges = np.zeros((len(init) + m * (n - m0), 2), np.int64)
    edges[: len(init)] = np.array(init, np.int64).reshape(-1, 2)
    step = np.full(edges.shape[0], -1, np.int64)
    deg = np.zeros(n, np.int64)
    deg[:m0] = m
    rec = AttachmentRecorder("degree", f"nonlinear PA n={n}, m={m}, exponent={exponent:g}")
    hist = _DegreeHist(rec, 4 * m + 4)
    hist.add(m, m0)
    pos = len(init)
    for t in range(m0, n):
        w = deg[:t].astype(float) ** exponent
        targets = _draw_distinct(rng, w, m)
        hist.draw_groups([int(deg[u]) for u in targets])
        for u in targets:
            hist.move(int(deg[u]))
            deg[u] += 1
            edges[pos] = (t, u)
            step[pos] = t
            pos += 1
        deg[t] = m
        hist.add(m)
    return GrowthHistory(
        model="nonlinear-pa",
        params={"n": n, "m": m, "exponent": exponent},
        n_nodes=n,
        edges=edges,
        edge_step=step,
        weights=None,
        degree_data=rec.finish(),
    )


def weighted_growth(
    n: int,
    m: int = 2,
    delta: float = 1.0,
    *,
    w0: float = 1.0,
    rng=None,
    max_strength_groups: int = 400,
    n_checkpoints: int = 20,
) -> GrowthHistory:
    """Weighted growth in which weights grow in proportion to current weights.

    The model of A. Barrat, M. Barthelemy, A. Vespignani, Phys. Rev. Lett. 92,
    228701 (2004): node ``t`` joins ``m`` distinct nodes drawn with probability
    proportional to their strength ``s_i`` with new edges of weight ``w0``; each
    new edge on ``i`` adds ``delta`` to the weights of ``i``'s existing edges,
    shared in proportion to them: ``w_ij += delta w_ij / s_i`` - the
    network-science counterpart of Eq. 4 (``df / f = dp / p``).

    Parameters
    ----------
    n, m : int
    delta : float
        Weight pushed onto the existing edges per new edge, >= 0.
    w0 : float
        Weight of a new edge, > 0.
    rng : int, numpy.random.Generator or None
    max_strength_groups : int
        Strength-driven events are recorded for about this many steps spread over
        the run (each step's likelihood term is valid on its own; all steps would
        cost O(n^2) memory).
    n_checkpoints : int
        Stages of ``weight_series`` (weights of the edges present at a tenth of the
        run).

    Returns
    -------
    GrowthHistory
        ``strength_data`` for :func:`forcenet.network.attachment.fit_kernel` with
        ``by="strength"`` (true exponent 1) and ``series("weight")``.

    Raises
    ------
    InputError
        If an argument has the wrong type or value (the message names it and what was
        expected).

    Examples
    --------
    >>> h = weighted_growth(300, 2, 1.0, rng=4)
    >>> bool(abs(h.weights.sum() - (3 + 2 * 297) * 1.0 - 2 * 297 * 1.0) < 1e-9)
    True
    """
    n, m = _check_growth(n, m)
    delta = float(delta)
    w0 = float(w0)
    if not (np.isfinite(delta) and delta >= 0):
        raise InputError(f"delta must be >= 0, got {delta!r}")
    if not (np.isfinite(w0) and w0 > 0):
        raise InputError(f"w0 must be > 0, got {w0!r}")
    rng = np.random.default_rng(rng)
    m0 = m + 1
    n_edges = m0 * m // 2 + m * (n - m0)
    ends = np.zeros((n_edges, 2), np.int64)
    w = np.zeros(n_edges)
    step = np.full(n_edges, -1, np.int64)
    inc: list[list[int]] = [[] for _ in range(n)]
    e = 0
    for u in range(m0):
        for v in range(u + 1, m0):
            ends[e] = (u, v)
            w[e] = w0
            inc[u].append(e)
            inc[v].append(e)
            e += 1
    s = np.zeros(n)
    s[:m0] = m * w0
    deg = np.zeros(n, np.int64)
    deg[:m0] = m
    rec_k = AttachmentRecorder("degree", f"weighted growth (BBV) n={n}, m={m}, delta={delta:g}")
    rec_s = AttachmentRecorder("strength", f"weighted growth (BBV) n={n}, m={m}, delta={delta:g}")
    hist = _DegreeHist(rec_k, 4 * m + 4)
    hist.add(m, m0)
    every = max(1, (n - m0) // max(int(max_strength_groups), 1))
    first_cp = max(m0, n // 10)
    cps = np.unique(np.linspace(first_cp, n - 1, int(n_checkpoints)).astype(np.int64))
    series, totals, ncp = [], [], 0
    for t in range(m0, n):
        targets = _draw_distinct(rng, s[:t], m)
        hist.draw_groups([int(deg[u]) for u in targets])
        if (t - m0) % every == 0:
            keep = np.ones(t, bool)
            for u in targets:
                # one group per draw; nodes already drawn leave the risk set
                ch = np.zeros(t)
                ch[u] = 1.0
                rec_s.add_nodes(s[:t][keep], ch[keep])
                keep[u] = False
        for u in targets:
            if delta > 0 and inc[u]:
                idx = np.array(inc[u], np.int64)
                dw = delta * w[idx] / s[u]
                w[idx] += dw
                other = np.where(ends[idx, 0] == u, ends[idx, 1], ends[idx, 0])
                np.add.at(s, other, dw)
                s[u] += delta
            ends[e] = (t, u)
            w[e] = w0
            step[e] = t
            inc[u].append(e)
            inc[t].append(e)
            s[u] += w0
            s[t] += w0
            hist.move(int(deg[u]))
            deg[u] += 1
            e += 1
        deg[t] = m
        hist.add(m)
        if ncp < cps.size and t == cps[ncp]:
            if ncp == 0:
                n_first = e
            series.append(w[:n_first].copy())
            totals.append(w[:e].sum())
            ncp += 1
    return GrowthHistory(
        model="weighted-growth",
        params={"n": n, "m": m, "delta": delta, "w0": w0},
        n_nodes=n,
        edges=ends,
        edge_step=step,
        weights=w,
        degree_data=rec_k.finish(),
        strength_data=rec_s.finish(),
        checkpoints=cps[:ncp],
        weight_series=np.array(series) if series else None,
        weight_totals=np.array(totals) if totals else None,
    )

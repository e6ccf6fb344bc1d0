"""Persistence diagrams against a hand-computed complex and against ripser."""

from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp

import forcenet
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.homology import diagram_distance, force_persistence

DATA = Path(__file__).resolve().parent.parent / "data"


def test_hand_computed_complex():
    # discs 0-4; forces: 0-1: 5, 1-2: 4, 0-2: 3 (a triangle), 2-3: 2.5, 3-4: 2, 4-1: 1.5
    # filtration from strong to weak:
    #   5: 0, 1 enter, joined              -> one component born at 5
    #   4: 2 joins                         -> (2 born at 4 and dies at 4: no point)
    #   3: 0-2 closes a loop, filled at once by the triangle 012 (born = dies: no point)
    #   2.5: 3 joins; 2: 4 joins; 1.5: 4-1 closes the loop 1-2-3-4, never filled
    # beta_0: [(5, 0)]; beta_1: [(1.5, 0)]
    G = nx.Graph()
    G.add_weighted_edges_from(
        [(0, 1, 5.0), (1, 2, 4.0), (0, 2, 3.0), (2, 3, 2.5), (3, 4, 2.0), (4, 1, 1.5)]
    )
    d = force_persistence(G, normalise=False)
    assert d.dgm0.tolist() == [[5.0, 0.0]]
    assert d.dgm1.tolist() == [[1.5, 0.0]]
    assert d.n_triangles == 1
    # two separate strong pairs joined by a weak contact: a component born at 3 dies at 1
    H = nx.Graph()
    H.add_weighted_edges_from([(0, 1, 4.0), (2, 3, 3.0), (1, 2, 1.0)])
    d = force_persistence(H, normalise=False)
    assert d.dgm0.tolist() == [[4.0, 0.0], [3.0, 1.0]]
    assert d.betti(0, 2.0) == 2 and d.betti(0, 0.5) == 1
    assert d.total_persistence(0) == pytest.approx(6.0, rel=1e-12, abs=0)
    # a pentagon without triangles: its loop, closed at 0.5, is never filled
    H.add_weighted_edges_from([(3, 4, 2.0), (4, 0, 0.5)])
    assert force_persistence(H, normalise=False).dgm1.tolist() == [[0.5, 0.0]]


def _ripser_diagrams(G):
    from ripser import ripser

    w = np.array([d["weight"] for _, _, d in G.edges(data=True)])
    top = w.max() + 1.0
    n = G.number_of_nodes()
    vb = np.full(n, np.inf)
    for (u, v), x in zip(G.edges, w):
        vb[u] = min(vb[u], top - x)
        vb[v] = min(vb[v], top - x)
    rows = [u for u, _ in G.edges] + [v for _, v in G.edges] + list(range(n))
    cols = [v for _, v in G.edges] + [u for u, _ in G.edges] + list(range(n))
    vals = list(top - w) * 2 + list(vb)
    D = sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()
    dg = ripser(D, distance_matrix=True, maxdim=1)["dgms"]
    out = []
    for a in dg:
        a = np.array(a)
        b = top - a[:, 0]
        d = np.where(np.isfinite(a[:, 1]), top - a[:, 1], 0.0)
        # ripser filters in single precision (round-off ~6e-8 top): the caller drops
        # pairs below its tolerance on both sides; only empty pairs are dropped here
        keep = b > d
        out.append(np.column_stack([b[keep], d[keep]]))
    return out


def _elder_rule(G):
    """beta_0 pairs of the decreasing edge filtration by union-find (Kruskal order)."""
    edges = sorted(G.edges(data="weight"), key=lambda e: -e[2])
    parent, birth = {}, {}
    for u, v, w in edges:
        for x in (u, v):
            if x not in parent:
                parent[x], birth[x] = x, w

    def root(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    out = []
    for u, v, w in edges:
        a, b = root(u), root(v)
        if a == b:
            continue
        if birth[a] < birth[b]:
            a, b = b, a
        if birth[b] > w:
            out.append((birth[b], w))
        parent[b] = a
    roots = {root(x) for x in parent}
    out += [(birth[r], 0.0) for r in roots]
    return np.array(out, float).reshape(-1, 2)


@pytest.mark.parametrize("seed", [0, 1])
def test_gudhi_equals_ripser_on_packing_networks(seed):
    # the same flag complex given to ripser as a sparse filtration matrix
    s = forcenet.open(DATA / "quick-isobaric.gsd")[3 + 6 * seed]
    c = s.contacts
    key = c.i * s.n_particles + c.j
    _, first = np.unique(key, return_index=True)
    G = nx.Graph()
    used = np.unique(np.concatenate([c.i, c.j]))
    loc = {int(u): k for k, u in enumerate(used)}
    f = c.magnitude("total")
    for e in first:
        G.add_edge(loc[int(c.i[e])], loc[int(c.j[e])], weight=float(f[e]))
    d = force_persistence(G, normalise=False)
    r0, r1 = _ripser_diagrams(G)
    tol = 1e-6 * f.max()
    # beta_0 against the elder rule (union-find), beta_1 against ripser; pairs of
    # persistence <= tol are dropped from both sides alike (the elder rule and forcenet
    # agree on them exactly: frame 9 has a beta_0 pair of persistence 8.9e-7 N < tol)
    r0 = _elder_rule(G)
    for mine, ref in ((d.dgm0, r0), (d.dgm1, r1)):
        mine = mine[mine[:, 0] - mine[:, 1] > tol]
        ref = ref[ref[:, 0] - ref[:, 1] > tol]
        assert mine.shape == ref.shape
        assert diagram_distance(mine, ref, metric="bottleneck") < tol


def test_distances():
    a = np.array([[3.0, 1.0], [2.0, 1.5]])
    b = np.array([[3.0, 0.5]])
    # bottleneck: match (3,1)-(3,0.5) costs 0.5, (2,1.5) to the diagonal 0.25
    assert diagram_distance(a, b) == pytest.approx(0.5, abs=1e-12)
    assert diagram_distance(a, b, metric="wasserstein1") == pytest.approx(0.75, abs=1e-9)
    assert diagram_distance(a, a, metric="wasserstein2") == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(InputError, match="metric"):
        diagram_distance(a, b, metric="cosine")


def test_bad_input():
    G = nx.Graph()
    G.add_nodes_from([0, 1])
    with pytest.raises(DegenerateDataError, match="0"):
        force_persistence(G)
    H = nx.Graph()
    H.add_weighted_edges_from([(0, 1, -2.0)])
    with pytest.raises(InputError, match=">= 0"):
        force_persistence(H)

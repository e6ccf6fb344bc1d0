"""Communities: geographical and Newman-Girvan modularity vs brute force, planted structure."""

from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from forcenet.core.snapshot import Snapshot
from forcenet.errors import DegenerateDataError, InputError
from forcenet.network.communities import find_communities, modularity, sweep_resolution


def _partitions(n):
    """Every set partition of range(n) as membership lists (restricted growth strings)."""

    def rec(prefix, k):
        if len(prefix) == n:
            yield list(prefix)
            return
        for c in range(k + 1):
            yield from rec(prefix + [c], max(k, c + 1))

    yield from rec([0], 1)


def _random_weighted(n, p, seed):
    rng = np.random.default_rng(seed)
    G = nx.gnp_random_graph(n, p, seed=seed)
    for u, v in G.edges:
        G.edges[u, v]["weight"] = float(rng.exponential())
    return G


def test_geographical_equals_cpm_on_signed_weights_for_every_partition():
    # the mapping itself: leidenalg's CPM quality with weights W - gamma rho and
    # resolution 0 equals 2m Q_geo for all 877 partitions of a 7-node graph
    import igraph
    import leidenalg

    G = _random_weighted(7, 0.5, 2)
    w = np.array([d["weight"] for _, _, d in G.edges(data=True)])
    g = igraph.Graph(n=7, edges=list(G.edges))
    for gamma in (0.6, 1.0, 1.7):
        part = leidenalg.CPMVertexPartition(
            g, weights=(w - gamma * w.mean()).tolist(), resolution_parameter=0.0
        )
        for m in _partitions(7):
            part.set_membership(m)
            q = modularity(G, m, null="geographical", gamma=gamma)
            assert part.quality() == pytest.approx(2 * w.sum() * q, rel=1e-12, abs=1e-12)


def test_leiden_reaches_brute_force_optimum_in_most_cases():
    # Leiden is a heuristic: on 9 (graph, null model) cases of 7 nodes it must reach
    # the maximum over all 877 partitions in at least 8 (measured: 9 of 9; on 8-node
    # graphs it missed one, geographical on seed 2: Q 0.2757 against 0.3007)
    hits = 0
    for seed in (1, 2, 3):
        G = _random_weighted(7, 0.5, seed)
        for null, gamma in (("geographical", 1.0), ("geographical", 0.6), ("newman-girvan", 1.0)):
            best = max(modularity(G, m, null=null, gamma=gamma) for m in _partitions(7))
            c = find_communities(G, null=null, gamma=gamma, n_restarts=3, rng=seed)
            assert c.quality <= best + 1e-12
            hits += abs(c.quality - best) < 1e-12
    assert hits >= 8


def test_newman_girvan_matches_networkx_modularity():
    G = _random_weighted(30, 0.2, 7)
    c = find_communities(G, null="newman-girvan", gamma=1.3, rng=0)
    comms = [set(np.flatnonzero(c.membership == k)) for k in range(c.n_communities)]
    ref = nx.community.modularity(G, comms, weight="weight", resolution=1.3)
    assert c.quality == pytest.approx(ref, rel=1e-12, abs=0)


@pytest.mark.parametrize("null,gamma", [("newman-girvan", 1.0), ("geographical", 1.0)])
def test_planted_partition_recovered(null, gamma):
    # 4 groups of 25; intra edges p=0.5 with force 2, inter p=0.02 with force 0.5:
    # rho ~ 1.8, so gamma rho lies between the two forces
    G = nx.planted_partition_graph(4, 25, 0.5, 0.02, seed=3)
    for u, v in G.edges:
        G.edges[u, v]["weight"] = 2.0 if u // 25 == v // 25 else 0.5
    c = find_communities(G, null=null, gamma=gamma, rng=1)
    truth = np.arange(100) // 25
    assert c.n_communities == 4
    for k in range(4):
        assert np.unique(c.membership[truth == k]).size == 1
    assert np.unique(c.membership).size == 4


def _lattice_with_chain(n=9, strong=5.0):
    """Triangular packing of n x n discs, all forces 1 except a vertical chain."""
    pos, pairs, fn = [], [], []
    for a in range(n):
        for b in range(n):
            pos.append([2.0 * b + (a % 2), np.sqrt(3) * a])
    pos = np.array(pos)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    chain = {a * n + n // 2 for a in range(n)}
    for u in range(n * n):
        for v in range(u + 1, n * n):
            if abs(d[u, v] - 2.0) < 1e-9:
                pairs.append((u, v))
                # strong along the zig-zag column through the middle
                fn.append(strong if (u in chain and v in chain) else 1.0)
    return Snapshot.from_arrays(
        box=(100.0, 100.0), positions=pos, radii=np.ones(n * n), pairs=pairs, fn=fn
    ), sorted(chain)


def test_geographical_recovers_strong_chain_at_stated_gamma():
    # Bassett et al. 2015 idea: at gamma = 2 (gamma rho ~ 2.2 between the weak force 1
    # and the chain force 5) the only community with more than one disc is the chain
    s, chain = _lattice_with_chain()
    c = find_communities(s, gamma=2.0, rng=0)
    assert np.flatnonzero(c.membership == 0).tolist() == chain
    assert c.sizes[1] == 1
    assert c.chain[0] > 0.95  # a straight column
    # at gamma = 0.5 every contact binds: one community
    assert find_communities(s, gamma=0.5, rng=0).n_communities == 1


def test_sweep_monotone_in_number_of_communities():
    s, _ = _lattice_with_chain()
    sw = sweep_resolution(s, [0.5, 1.0, 2.0, 6.0], rng=0)
    n = sw.series("n_communities")
    assert n[0] == 1 and n[-1] == s.n_particles
    assert np.all(np.diff(n) >= 0)


def test_bad_input():
    G = nx.path_graph(3)
    with pytest.raises(InputError, match="gamma must be > 0"):
        find_communities(G, gamma=0.0)
    with pytest.raises(InputError, match="gamma must be > 0"):
        sweep_resolution(G, [1.0, -1.0])
    with pytest.raises(InputError, match="null must be"):
        find_communities(G, null="potts")
    H = nx.Graph()
    H.add_weighted_edges_from([(0, 1, -1.0)])
    with pytest.raises(InputError, match=">= 0"):
        find_communities(H)
    s = Snapshot.from_arrays(
        box=(10.0, 10.0),
        positions=[[0, 0], [5, 5]],
        radii=[1, 1],
        pairs=np.zeros((0, 2), int),
        fn=[],
    )
    with pytest.raises(DegenerateDataError, match="0 edges"):
        find_communities(s)


def test_restarts_record_the_spread_of_nearly_equal_partitions():
    """Issue #28 item 10: Leiden runs of nearly equal Q can differ in shape; every run's
    Q and mean chain-likeness are kept, the best Q is the one reported."""
    import forcenet
    from forcenet.network.communities import find_communities

    data = Path(__file__).resolve().parents[1] / "data"
    with forcenet.open(data / "quick-isobaric.gsd") as traj:
        snap = traj[11]
    c = find_communities(snap, n_restarts=6, rng=0)
    qs = [r["quality"] for r in c.restarts]
    chains = [r["mean_chain"] for r in c.restarts]
    assert len(c.restarts) == 6 and c.quality == max(qs)
    assert c.seed == c.restarts[int(np.argmax(qs))]["seed"]
    assert max(qs) - min(qs) < 0.01 * max(qs)  # nearly equal modularity ...
    assert max(chains) - min(chains) > 0.05  # ... but other shapes
    assert "over 6 optimiser runs" in c.summary() and len(c.to_dict()["restarts"]) == 6

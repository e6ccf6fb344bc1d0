"""Benchmark forcenet.network.graph on a snapshot with about 1e5 contacts.

Times (best of ``--repeat``) the array-first statistics (degree, strength and their
distributions, sparse matrices, weighted clustering, rattlers, strong/weak split,
force chains) and the networkx conversion and round trip.

Usage::

    python benchmarks/bench_graph.py [--contacts 100000] [--repeat 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info


def best(fn, repeat):
    times = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--contacts", type=int, default=100_000, help="target number of contacts")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", metavar="FILE", help="write the timings as JSON")
    args = ap.parse_args(argv)

    import networkx  # noqa: F401 - imported up front so its import time is not counted
    import numpy as np

    from forcenet.io.synthetic import make_packing
    from forcenet.network import chains, distributions, graph

    t = time.perf_counter()
    # the jittered triangular lattice of make_packing has about 2 contacts per disc
    snap = make_packing(int(args.contacts / 2.0), seed=1)
    t_make = time.perf_counter() - t
    m = len(snap.contacts)
    cases = {
        "degree": lambda: graph.degree(snap),
        "strength": lambda: graph.strength(snap),
        "degree_distribution": lambda: distributions.degree_distribution(snap),
        "strength_distribution": lambda: distributions.strength_distribution(snap),
        "adjacency_matrix": lambda: graph.adjacency_matrix(snap),
        "weight_matrix": lambda: graph.weight_matrix(snap),
        "weighted_clustering": lambda: graph.weighted_clustering(snap),
        "assortativity": lambda: graph.assortativity(snap),
        "rattlers": lambda: graph.rattlers(snap),
        "strong_weak": lambda: graph.strong_weak(snap),
        "force_chains": lambda: chains.force_chains(snap),
    }
    res = {}
    for name, fn in cases.items():
        res[name], _ = best(fn, args.repeat)
    res["to_networkx"], G = best(lambda: graph.to_networkx(snap), 1)
    res["contacts_from_networkx"], back = best(lambda: graph.contacts_from_networkx(G), 1)
    res["degree_from_networkx"], k = best(lambda: graph.degree(G), 1)
    ok = bool(np.array_equal(back.fn, snap.contacts.fn) and np.array_equal(k, graph.degree(snap)))
    total = (
        res["degree"]
        + res["strength"]
        + res["degree_distribution"]
        + res["strength_distribution"]
        + res["weight_matrix"]
    )
    out = {
        "benchmark": "graph",
        "n_particles": snap.n_particles,
        "n_contacts": m,
        "make_packing_s": t_make,
        "seconds": res,
        "array_path_total_s": total,
        "round_trip_ok": ok,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpu": machine_info(),
    }
    for name, s in res.items():
        print(f"{name:24s} {1e3 * s:9.2f} ms")
    print(
        f"{m} contacts; degree+strength+distributions+sparse: {total:.3f} s; "
        f"round trip {'ok' if ok else 'FAILED'}"
    )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of the mesoscale network measures (forcenet.network communities, cycles,
rigidity, homology, series) on an N = 5000 snapshot and along a whole path.

The N = 5000 snapshot tiles frame 10 of data/quick-isobaric.gsd (N = 1000) 1 x 5
times, contacts included (a contact through the periodic boundary joins the
neighbouring tile). The path is every frame of a trajectory (default both shipped
quick files, each frame tiled the same way, so N = 5000 per frame; a trajectory with
N >= 5000, e.g. ``forcenet simulate --preset paper-isobaric``, is used as it is). Writes
benchmarks/results/bench_network.json with the load average.

    python benchmarks/bench_network.py [--path FILE.gsd ...] [--tiles 5]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info

ROOT = Path(__file__).resolve().parent.parent


def tile(s, ny: int):
    """The snapshot repeated ny times along y, contacts rewired across tiles."""
    from forcenet.core.box import Box
    from forcenet.core.contacts import ContactSet
    from forcenet.core.snapshot import Snapshot

    b, c, n = s.box, s.contacts, s.n_particles
    pos = np.concatenate([s.positions + b.shift([0, t - (ny - 1) / 2]) for t in range(ny)])
    big = Box(b.Lx, b.Ly * ny, b.xy)
    arrays = {k: [] for k in c.arrays()}
    for t in range(ny):
        ty = t + c.image[:, 1]
        img = c.image.copy()
        img[:, 1] = np.floor_divide(ty, ny)
        jj = c.j + n * np.mod(ty, ny)
        ii = c.i + n * t
        lo, hi = np.minimum(ii, jj), np.maximum(ii, jj)
        flip = ii > jj
        for k, v in c.arrays().items():
            arrays[k].append(v)
        arrays["i"][-1], arrays["j"][-1] = lo, hi
        arrays["image"][-1] = np.where(flip[:, None], -img, img)
        for k in ("normal", "branch"):
            arrays[k][-1] = np.where(flip[:, None], -c.arrays()[k], c.arrays()[k])
        arrays["ft"][-1] = c.ft  # ft along t = (-n_y, n_x) is invariant under n -> -n with i<->j
    cs = ContactSet(**{k: np.concatenate(v) for k, v in arrays.items()})
    return Snapshot(
        box=big,
        positions=big.wrap(pos),
        radii=np.tile(s.radii, ny),
        contacts=cs,
        step=s.step,
        stress=s.stress,
        metadata=dict(s.metadata),
    )


CPU = {}


def timed(fn, *a, **k):
    """Wall seconds; the CPU seconds of the process go to CPU[fn name] (single-threaded
    code: the wall time on an idle core, whatever the load of the machine)."""
    t, c = time.perf_counter(), time.process_time()
    out = fn(*a, **k)
    CPU[fn.__name__] = time.process_time() - c
    return out, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--path", action="append", help="trajectory for the path timing")
    ap.add_argument("--tiles", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bench_network.json"))
    a = ap.parse_args()
    import networkx as nx

    import forcenet
    from forcenet.network.communities import find_communities
    from forcenet.network.cycles import cycle_counts, face_cycles
    from forcenet.network.homology import diagram_distance, force_persistence
    from forcenet.network.rigidity import pebble_game, rigid_clusters
    from forcenet.network.series import network_series, shuffled_measures

    pebble_game(nx.cycle_graph(3))  # numba compilation (cached on disk afterwards)
    find_communities(nx.path_graph(3))  # imports igraph (and matplotlib through it)
    force_persistence(nx.path_graph(3))
    with forcenet.open(ROOT / "data" / "quick-isobaric.gsd") as tr:
        s0, s1 = tr[9], tr[10]
    big0, big = tile(s0, a.tiles), tile(s1, a.tiles)
    res = {
        "n_particles": big.n_particles,
        "n_contacts": len(big.contacts),
        "load_before": os.getloadavg(),
        "machine": platform.processor() or platform.machine(),
        "cpu": machine_info(),
    }
    t, cpu = {}, {}
    jobs = [
        ("communities_geographical", find_communities, (big,), {"gamma": 1.0, "rng": 0}),
        ("communities_newman_girvan", find_communities, (big,), {"null": "newman-girvan"}),
        ("cycle_counts", cycle_counts, (big,), {}),
        ("face_cycles", face_cycles, (big,), {}),
        ("rigid_clusters", rigid_clusters, (big,), {}),
        ("force_persistence", force_persistence, (big,), {}),
    ]
    for name, fn, args, kw in jobs:
        out, t[name] = timed(fn, *args, **kw)
        cpu[name] = CPU[fn.__name__]
        if name == "rigid_clusters":
            r = out
        if name == "force_persistence":
            d1 = out
    d0 = force_persistence(big0)
    for name, metric in (
        ("bottleneck_beta1", "bottleneck"),
        ("wasserstein1_beta1", "wasserstein1"),
    ):
        _, t[name] = timed(diagram_distance, d0, d1, dim=1, metric=metric)
        cpu[name] = CPU["diagram_distance"]
    _, t["shuffled_null_1"] = timed(shuffled_measures, big, rng=0)
    cpu["shuffled_null_1"] = CPU["shuffled_measures"]
    for d in (t, cpu):
        d["all_measures_one_frame"] = sum(v for k, v in d.items() if k != "shuffled_null_1")
    res["seconds_n5000"] = t
    res["cpu_seconds_n5000"] = cpu
    res["rigid_summary"] = r.summary()
    paths = a.path or [
        str(ROOT / "data" / "quick-isobaric.gsd"),
        str(ROOT / "data" / "quick-hydrostatic.gsd"),
    ]
    res["paths"] = []
    for p in paths:
        with forcenet.open(p) as tr:
            frames = [tr[k] for k in range(len(tr))]
        if frames[0].n_particles < 5000:  # the quick files: tiled to N = 5000
            frames = [tile(f, a.tiles) for f in frames]
        ser, dt = timed(network_series, frames, rng=0)
        res["paths"].append(
            {
                "file": os.path.relpath(p, ROOT),
                "frames": len(frames),
                "n_particles": frames[0].n_particles,
                "seconds": dt,
                "cpu_seconds": CPU["network_series"],
                "seconds_per_frame": dt / len(frames),
            }
        )
    res["load_after"] = os.getloadavg()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=2))
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()

"""Speed and size of forcenet GSD trajectories.

For each N: time to append one frame (encode + write + flush), to read one frame back
(with checksum verification) and the bytes per frame, on synthetic packings from
:func:`forcenet.io.synthetic.make_packing` (about 2 contacts per particle). Writes JSON with
``--json FILE``::

    python benchmarks/bench_io.py --json bench_io.json
    python benchmarks/bench_io.py --sizes 1000 20000 --frames 5 --json out.json

Figures depend on the machine, its disk and its load; tests never assert them.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info


def bench(n: int, frames: int, seed: int) -> dict:
    from forcenet.io.gsd import Trajectory, TrajectoryWriter
    from forcenet.io.synthetic import make_packing, scaled_sequence

    base = make_packing(n, seed=seed)
    seq = scaled_sequence(base, [base.pressure * (1 + 0.01 * k) for k in range(frames)])
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.gsd")
        t0 = time.perf_counter()
        with TrajectoryWriter(path) as w:
            for s in seq:
                w.append(s)
        write_s = time.perf_counter() - t0
        size = os.path.getsize(path)
        t0 = time.perf_counter()
        with Trajectory(path) as t:
            n_read = sum(1 for _ in t)
        read_s = time.perf_counter() - t0
    return {
        "n_particles": n,
        "n_contacts": len(base.contacts),
        "frames": frames,
        "frames_read": n_read,
        "ms_per_frame_write": 1e3 * write_s / frames,
        "ms_per_frame_read": 1e3 * read_s / frames,
        "bytes_per_frame": size / frames,
        "bytes_per_particle_frame": size / frames / n,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000, 20000])
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    args = ap.parse_args(argv)
    rows = [bench(n, args.frames, args.seed) for n in args.sizes]
    for r in rows:
        print(
            f"N={r['n_particles']:6d} M={r['n_contacts']:6d}  write {r['ms_per_frame_write']:7.2f}"
            f" ms/frame  read {r['ms_per_frame_read']:7.2f} ms/frame  "
            f"{r['bytes_per_frame'] / 1e6:6.2f} MB/frame"
        )
    if args.json:
        out = {
            "benchmark": "io",
            "python": sys.version.split()[0],
            "machine": platform.machine(),
            "cpu": machine_info(),
            "results": rows,
        }
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

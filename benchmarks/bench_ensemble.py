"""Wall time of an 8-member quick ensemble on 1 vs 2 local workers.

Usage: python benchmarks/bench_ensemble.py --json FILE [--n N] [--members 8]

Both runs start from empty directories, so every member is simulated. The ratio
t(1 worker) / t(2 workers) is the speed-up; on a 2-core machine the ideal is 2.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, help="output JSON file")
    ap.add_argument("--n", type=int, default=None, help="particles per member (preset's)")
    ap.add_argument("--members", type=int, default=8)
    ap.add_argument("--preset", default="quick-hydrostatic")
    args = ap.parse_args(argv)

    from sims.ensemble import make_members, run_ensemble

    members = make_members(args.preset, range(1, args.members + 1), n=args.n)
    out = {
        "preset": args.preset,
        "n": args.n,
        "members": args.members,
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "cpu": machine_info(),
        "seconds": {},
    }
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            t0 = time.perf_counter()
            s = run_ensemble(
                members, os.path.join(tmp, f"w{workers}"), workers=workers, progress=False
            )
            if s["failed"]:
                raise SystemExit(f"members failed: {s['failed']}")
            out["seconds"][f"workers{workers}"] = time.perf_counter() - t0
    out["speedup_2_vs_1"] = out["seconds"]["workers1"] / out["seconds"]["workers2"]
    with open(args.json, "w") as fh:
        json.dump(out, fh, indent=2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()

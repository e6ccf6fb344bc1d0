"""Benchmark: DEM throughput of the Hertz-Mindlin contact law against the linear law.

Usage::

    python benchmarks/bench_contact_law.py --json benchmarks/results/bench_contact_law.json

Both laws run on the same jammed packing (``data/quick-hydrostatic.gsd``, last frame,
tiled 5 x 1 to N = 5000, as ``bench_engine.py`` does), one engine per law, held at the
packing's pressure. Runs alternate (linear, Hertz-Mindlin, linear, ...) in one process
so that both see the same machine load; each run is ``--steps`` time steps after a
warm-up. Writes the median particle-steps per second (wall and CPU time) of each law,
their ratio, every single run with the 1-minute load average before and after it, the
number of contacts and the time steps (the Hertz-Mindlin step follows the stiffest
contact, so its time-to-solution differs from its per-step cost; only the latter is
compared here).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_engine import tiled_packing  # noqa: E402

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info

# Young's modulus of the Hertz-Mindlin runs: the mean overlap of the linear law's
# E = 1e9 Pa at 200 N/m (docs/contact-laws.md)
E_HERTZ = 8.9e10


def _engines(threads):
    from sims.base import StressTarget
    from sims.dem.engine import DEMEngine, DEMParams

    pos, radii, box, p = tiled_packing(5, 1)
    laws = {
        "linear": DEMParams(),
        "hertz_mindlin": DEMParams(contact_law="hertz_mindlin", E=E_HERTZ, poisson=0.3),
    }
    out = {}
    for name, prm in laws.items():
        eng = DEMEngine(pos, radii, box, prm, threads=threads)
        eng.set_target(StressTarget.hydrostatic(p))
        eng.run(500)  # warm-up: JIT cache load, first rebuilds, Hertz re-timing
        out[name] = eng
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, required=True, help="output JSON file")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    engines = _engines(a.threads)
    runs = {name: [] for name in engines}
    for _ in range(a.repeat):
        for name, eng in engines.items():
            load0 = os.getloadavg()[0]
            t0, c0 = time.perf_counter(), time.process_time()
            eng.run(a.steps)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            runs[name].append(
                {
                    "wall_rate": eng.n * a.steps / wall,
                    "cpu_rate": eng.n * a.steps / cpu,
                    "load_before": load0,
                    "load_after": os.getloadavg()[0],
                }
            )
    res = {
        "n": engines["linear"].n,
        "steps_per_run": a.steps,
        "repeat": a.repeat,
        "threads": a.threads,
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "cpu": machine_info(),
        "python": platform.python_version(),
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "E_hertz_Pa": E_HERTZ,
        "laws": {},
    }
    for name, eng in engines.items():
        d = eng.diagnostics()
        res["laws"][name] = {
            "median_wall_rate": statistics.median(r["wall_rate"] for r in runs[name]),
            "median_cpu_rate": statistics.median(r["cpu_rate"] for r in runs[name]),
            "contacts": d["contacts"],
            "pairs": int(eng.pi.shape[0]),
            "dt_s": eng.dt0,
            "runs": runs[name],
        }
    lin, hm = res["laws"]["linear"], res["laws"]["hertz_mindlin"]
    res["ratio_linear_over_hertz_wall"] = lin["median_wall_rate"] / hm["median_wall_rate"]
    res["ratio_linear_over_hertz_cpu"] = lin["median_cpu_rate"] / hm["median_cpu_rate"]
    a.json.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.json.with_name(a.json.name + ".tmp")
    tmp.write_text(json.dumps(res, indent=2) + "\n")
    os.replace(tmp, a.json)
    print(
        f"N = {res['n']}: linear {lin['median_wall_rate']:.3g}, Hertz-Mindlin "
        f"{hm['median_wall_rate']:.3g} particle-steps/s (wall); linear/Hertz "
        f"{res['ratio_linear_over_hertz_wall']:.3f} wall, "
        f"{res['ratio_linear_over_hertz_cpu']:.3f} cpu"
    )


if __name__ == "__main__":
    main()

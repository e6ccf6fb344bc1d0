"""Speed of the pymunk (Chipmunk2D) rigid-disc engine.

Measures, for each N: the time (steps and seconds) to prepare a static packing from a
random gas under the walls (p = 1 kN/m, default equilibrium criterion), and the
throughput (steps/s and particle-steps/s) of the engine on that jammed packing, for
the spatial hash and the BB tree. Writes JSON with ``--json FILE``::

    python benchmarks/bench_pymunk.py --json bench_pymunk.json
    python benchmarks/bench_pymunk.py --sizes 1000 5000 --steps 500 --json out.json

Figures depend on the machine and its load; tests never assert them.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from dataclasses import replace

import numpy as np


def _throughput(eng, steps: int) -> dict:
    eng.run(20)  # warm the caches
    t0 = time.perf_counter()
    eng.run(steps)
    dt = time.perf_counter() - t0
    return {
        "steps_per_s": steps / dt,
        "particle_steps_per_s": steps * eng.n / dt,
        "ms_per_step": 1e3 * dt / steps,
    }


def bench(n: int, steps: int, seed: int, p: float, loose_prepare: bool) -> dict:
    from sims.base import Equilibrium
    from sims.pymunk_engine import PymunkParams, prepare

    params = PymunkParams(indeterminacy=False)
    crit = (
        Equilibrium(unbalanced_ratio=1e-3, stress_tolerance=1e-2)
        if loose_prepare
        else Equilibrium()
    )
    t0 = time.perf_counter()
    eng = prepare(n, p, params=params, seed=seed, criterion=crit)
    prep_s = time.perf_counter() - t0
    snap = eng.snapshot()
    out = {
        "n": n,
        "prepare": {
            "steps": eng.step,
            "seconds": prep_s,
            "criterion": crit.to_dict(),
            "unbalanced_ratio": snap.diagnostics["unbalanced_ratio"],
            "porosity": snap.porosity,
            "contacts": len(snap.contacts),
        },
        "throughput": {"spatial_hash": _throughput(eng, steps)},
    }
    # the same packing with Chipmunk's BB tree instead of the spatial hash
    state = eng.state_dict()
    state["params_json"] = json.dumps(replace(eng.params, spatial_hash=False).to_dict())
    from sims.pymunk_engine import PymunkEngine

    tree = PymunkEngine.from_state_dict(state)
    out["throughput"]["bb_tree"] = _throughput(tree, steps)
    t0 = time.perf_counter()
    res = eng.indeterminacy(crit)
    out["indeterminacy"] = {"seconds": time.perf_counter() - t0, **res.to_dict()}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000])
    ap.add_argument("--steps", type=int, default=1000, help="steps per throughput run")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--p", type=float, default=1000.0, help="wall stress, N/m")
    ap.add_argument(
        "--loose-above",
        type=int,
        default=2000,
        help="prepare sizes above this with a 1e-3 criterion (faster)",
    )
    ap.add_argument("--json", metavar="FILE")
    a = ap.parse_args(argv)
    import pymunk

    res = {
        "engine": "pymunk",
        "pymunk_version": pymunk.version,
        "chipmunk_version": pymunk.chipmunk_version,
        "python": sys.version.split()[0],
        "machine": platform.machine(),
        "numpy": np.__version__,
        "sizes": {},
    }
    for n in a.sizes:
        r = bench(n, a.steps, a.seed, a.p, n > a.loose_above)
        res["sizes"][f"N{n}"] = r
        th = r["throughput"]
        print(
            f"N={n}: prepare {r['prepare']['steps']} steps in {r['prepare']['seconds']:.1f} s"
            f" (porosity {r['prepare']['porosity']:.4f}); "
            f"{th['spatial_hash']['steps_per_s']:.0f} steps/s (hash), "
            f"{th['bb_tree']['steps_per_s']:.0f} steps/s (tree); indeterminacy "
            f"{r['indeterminacy']['seconds']:.1f} s, r_cold {r['indeterminacy']['r_cold']:.3f}",
            flush=True,
        )
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

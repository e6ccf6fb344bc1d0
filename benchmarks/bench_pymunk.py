"""Speed of the pymunk (Chipmunk2D) rigid-disc engine.

Measures, for each N: the time (steps and seconds) to prepare a static packing from a
random gas under the walls (p = 1 kN/m; default equilibrium criterion up to
``--loose-above`` discs, unbalanced ratio 1e-3 beyond; whether it converged within
``--max-steps`` is recorded), and the
throughput (steps/s and particle-steps/s) of the engine on that jammed packing, for
the spatial hash (the default) and the BB tree. Writes JSON with ``--json FILE``::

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

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info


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


def bench(n: int, steps: int, seed: int, p: float, loose_prepare: bool, max_steps: int) -> dict:
    from forcenet.errors import SimulationError
    from sims.base import Equilibrium, StressTarget
    from sims.pymunk_engine import PymunkEngine, PymunkParams

    params = PymunkParams(indeterminacy=False)
    crit = Equilibrium(max_steps=max_steps)
    if loose_prepare:
        crit = Equilibrium(unbalanced_ratio=1e-3, stress_tolerance=1e-2, max_steps=max_steps)
    last = {}

    def show(d):
        last.update(d)
        if d["steps"] % 5000 == 0:
            print(
                f"  N={n} step {d['steps']}: unbalanced {d['unbalanced_ratio']:.2e}, stress "
                f"error {d['stress_error']:.2e}, ke {d['ke_ratio']:.2e}",
                flush=True,
            )

    t0 = time.perf_counter()
    eng = PymunkEngine.from_gas(n, params=params, target=StressTarget.hydrostatic(p), seed=seed)
    try:
        eng.relax(crit, progress=show)
        converged = True
    except SimulationError:
        converged = False
    prep_s = time.perf_counter() - t0
    snap = eng.snapshot()
    out = {
        "n": n,
        "prepare": {
            "converged": converged,
            "steps": eng.step,
            "seconds": prep_s,
            "criterion": crit.to_dict(),
            "unbalanced_ratio": snap.diagnostics["unbalanced_ratio"],
            "stress_error": snap.diagnostics["stress_error"],
            "porosity": snap.porosity,
            "contacts": len(snap.contacts),
        },
        "throughput": {},
    }
    # the same packing with each of Chipmunk's spatial indexes
    state = eng.state_dict()
    for name, flag in (("bb_tree", False), ("spatial_hash", True)):
        state["params_json"] = json.dumps(replace(eng.params, spatial_hash=flag).to_dict())
        out["throughput"][name] = _throughput(PymunkEngine.from_state_dict(state), steps)
    if converged:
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
    ap.add_argument(
        "--max-steps",
        type=int,
        default=100_000,
        help="give up the preparation after this many steps (recorded)",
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
        "cpu": machine_info(),
        "numpy": np.__version__,
        "sizes": {},
    }
    for n in a.sizes:
        r = bench(n, a.steps, a.seed, a.p, n > a.loose_above, a.max_steps)
        res["sizes"][f"N{n}"] = r
        th = r["throughput"]
        pr = r["prepare"]
        line = (
            f"N={n}: prepare {pr['steps']} steps in {pr['seconds']:.1f} s "
            f"({'converged' if pr['converged'] else 'NOT converged'}, unbalanced "
            f"{pr['unbalanced_ratio']:.2e}, porosity {pr['porosity']:.4f}); "
            f"{th['bb_tree']['steps_per_s']:.0f} steps/s (BB tree), "
            f"{th['spatial_hash']['steps_per_s']:.0f} steps/s (spatial hash)"
        )
        if "indeterminacy" in r:
            ind = r["indeterminacy"]
            line += f"; indeterminacy {ind['seconds']:.1f} s, r_cold {ind['r_cold']:.3f}"
        print(line, flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

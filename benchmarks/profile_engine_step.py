"""Where a DEM time step spends its time: pair forces, integration, the rest.

Usage::

    python benchmarks/profile_engine_step.py --json benchmarks/results/profile_engine_step.json

On the packing of ``bench_vs_codes.py`` (quick-hydrostatic's last frame x 5,
N = 5000, fixed cell, after 500 settling steps) it times, on one thread, loops of
``--steps`` calls (inside compiled code, so Python's call overhead is not counted)
of: the whole step (``run_steps``), the pair kernel alone (the one-thread form of
``pair_step``: contact law, force rows, stress partial sums; no affine-stiffness
sums, as in this fixed cell), and the integration
alone (one-thread ``step_integrate``: gathering the force rows, Cundall damping, leapfrog,
displacement and velocity maxima). "rest" is the whole step minus the two (chunk
reductions, servo, cell update, checks). Two more rows: the whole step of the same
packing under a hydrostatic stress target (the servo then needs the affine-stiffness
sums: their cost is the difference to the fixed-cell step), and one call of
``diagnostics()`` (what ``relax`` does every ``check_interval`` = 200 steps), given
per step of a 200-step check interval. CPU seconds (``time.process_time``),
medians of ``--repeat`` alternating rounds; the machine's load is recorded.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info


def _loops():
    from sims.dem.kernels import _run_steps as k

    @njit
    def loop_pair(n, pairs):
        for _ in range(n):
            k._pair_step_serial(pairs)

    @njit
    def loop_integrate(n, leap):
        for _ in range(n):
            k._step_integrate_serial(leap)

    return loop_pair, loop_integrate


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    import numba
    from bench_engine import tiled_packing

    from sims.base import StressTarget
    from sims.dem import kernels as k
    from sims.dem.engine import DEMEngine

    numba.set_num_threads(1)
    pos, radii, box, p = tiled_packing(5, 1)
    eng = DEMEngine(pos, radii, box, threads=1)
    eng.set_target(StressTarget(None, None, None))
    eng.run(500)
    loop_pair, loop_integrate = _loops()
    alpha = eng.prm[0] * 0 + eng.params.damping
    M = np.eye(2)
    dt = eng.dt0

    def whole():
        eng.run(args.steps)

    eng_sc = DEMEngine(pos, radii, box, threads=1)
    eng_sc.set_target(StressTarget.hydrostatic(p))
    eng_sc.run(500)

    def whole_stress_controlled():
        eng_sc.run(args.steps)

    def diagnostics():
        for _ in range(max(1, args.steps // 200)):
            eng.diagnostics()

    def pair():
        e = eng
        pairs = k.PairStep(
            e._ps, e.mass, e.h, e.L, e._pk, e._pb, e.spring, e.prm, e._cb, e._part8, e._wbuf,
            dt, False,
        )  # fmt: skip
        loop_pair(args.steps, pairs)

    def integrate():
        # positions are restored afterwards: the loop integrates with frozen forces
        saved = eng.pos.copy(), eng.vel.copy(), eng.omega.copy(), eng._ps.copy()
        leap = k.Leapfrog(
            eng._ps, eng.pos, eng.vel, eng.omega, eng.force, eng.torque, eng._rptr, eng._cb,
            eng.wf, eng.pos0, M, eng.L, eng._part2, dt, alpha, 0.0, 0.0, 0.0, True, False, False,
        )  # fmt: skip
        loop_integrate(args.steps, leap)
        eng.pos[:], eng.vel[:], eng.omega[:], eng._ps[:] = saved

    parts = {
        "whole_step": whole,
        "pair_forces": pair,
        "integration": integrate,
        "whole_step_stress_controlled": whole_stress_controlled,
        "diagnostics_per_step_at_200": diagnostics,
    }
    for f in parts.values():  # compile
        f()
    times = {k: [] for k in parts}
    loads = []
    for _ in range(args.repeat):
        loads.append(os.getloadavg()[0])
        for name, f in parts.items():
            c0 = time.process_time()
            f()
            times[name].append((time.process_time() - c0) / args.steps)
    med = {k: statistics.median(v) for k, v in times.items()}
    med["rest"] = med["whole_step"] - med["pair_forces"] - med["integration"]
    med["affine_stiffness_sums"] = med["whole_step_stress_controlled"] - med["whole_step"]
    out = {
        "benchmark": "profile_engine_step",
        "n": eng.n,
        "pairs_in_list": int(eng.pi.shape[0]),
        "contacts": eng.diagnostics()["contacts"],
        "cpu_seconds_per_step": med,
        "share_of_step": {k: med[k] / med["whole_step"] for k in med},
        "per_cpu_second_particle_steps": eng.n / med["whole_step"],
        "runs": times,
        "load_average_1min": loads,
        "cpu": machine_info(),
    }
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=2))
    for key, v in med.items():
        print(f"{key}: {v * 1e6:.1f} us/step ({v / med['whole_step']:.0%})")


if __name__ == "__main__":
    main()

"""Benchmark of the forcenet DEM engine: throughput, preparation, presets.

Usage::

    python benchmarks/bench_engine.py --json benchmarks/results/bench_engine.json
    python benchmarks/bench_engine.py --json out.json --skip-presets --skip-prepare

Writes ``{"throughput": {"N1000_t1": ..., "N5000_t1": ..., "N5000_t2": ...,
"N20000_t1": ..., "N100000_t1": ...}, "prepare_N5000": {"steps", "seconds",
"baseline_steps", "baseline_seconds"}, "presets": {"quick-hydrostatic": s, ...}}``
with throughput in particle-steps per second (median of ``--repeat`` runs).

Jammed packings of any size are made by tiling the jammed N = 1000 packing of
``data/quick-hydrostatic.gsd`` (its last frame, p = 1000 N/m) periodically: a
periodic tiling of a periodic static packing is itself static.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info

ROOT = Path(__file__).resolve().parents[1]


def tiled_packing(nx: int, ny: int):
    import forcenet
    from forcenet.core.box import Box

    with forcenet.open(ROOT / "data" / "quick-hydrostatic.gsd") as tr:
        s = tr[len(tr) - 1]
    b = s.box
    pos = []
    for ix in range(nx):
        for iy in range(ny):
            pos.append(s.positions + b.shift([ix - (nx - 1) / 2, iy - (ny - 1) / 2]))
    pos = np.concatenate(pos)
    radii = np.tile(s.radii, nx * ny)
    big = Box(b.Lx * nx, b.Ly * ny, b.xy)
    return big.wrap(pos), radii, big, s.pressure


def throughput(nx, ny, threads, steps, repeat):
    from sims.base import StressTarget
    from sims.dem.engine import DEMEngine

    pos, radii, box, p = tiled_packing(nx, ny)
    eng = DEMEngine(pos, radii, box, threads=threads)
    eng.set_target(StressTarget.hydrostatic(p))
    eng.run(200)  # warm-up (JIT cache load, first rebuilds)
    rates, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        eng.run(steps)
        rates.append(eng.n * steps / (time.perf_counter() - t0))
        cpu.append(eng.n * steps / (time.process_time() - c0))
    return statistics.median(rates), statistics.median(cpu), eng.n


def prepare_cost(n, seed, *, smart):
    from sims.base import Equilibrium
    from sims.presets import get_preset, make_engine
    from sims.protocols import prepare

    cfg = get_preset("paper-hydrostatic", n=n)
    eng = make_engine(cfg, seed)
    p0 = cfg["prepare"]
    t0 = time.perf_counter()
    crit = Equilibrium(**cfg["equilibrium"])
    if smart:
        res = prepare(
            eng,
            p0["pressure"],
            porosity=p0["porosity"],
            mu_prep=p0["mu_prep"],
            fast_pressure=p0["fast_pressure"],
            criterion=crit,
        )
    else:
        # baseline: plain Cundall damping straight to the target pressure, fixed
        # friction (no preparation friction, no jam-then-unload path)
        eng.set_params(servo_gain=0.1)
        res = prepare(eng, p0["pressure"], mu_prep=cfg["params"]["mu"], criterion=crit)
    return {
        "steps": eng.step,
        "seconds": time.perf_counter() - t0,
        "porosity": res.porosity_reached,
    }


def preset_seconds(name, threads):
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "forcenet",
                "simulate",
                "--preset",
                name,
                "--seed",
                "1",
                "--out",
                str(Path(d) / "run.gsd"),
                "--no-progress",
                "--threads",
                str(threads),
            ],
            check=True,
            capture_output=True,
        )
        return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, help="output JSON file")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--prepare-n", type=int, default=5000)
    ap.add_argument("--skip-throughput", action="store_true")
    ap.add_argument("--skip-prepare", action="store_true")
    ap.add_argument(
        "--update",
        action="store_true",
        help="keep the sections of an existing --json file that this run skips",
    )
    ap.add_argument(
        "--skip-baseline",
        action="store_true",
        help="skip the (slow) plain-Cundall baseline preparation",
    )
    ap.add_argument("--skip-presets", action="store_true")
    ap.add_argument(
        "--presets",
        nargs="*",
        default=["quick-hydrostatic", "quick-isobaric", "paper-hydrostatic", "paper-isobaric"],
    )
    ap.add_argument("--threads", type=int, default=1, help="threads for the preset runs")
    args = ap.parse_args(argv)
    import os

    from sims.dem import load_kernels

    load_kernels()  # decides the OpenMP wait policy from the load (see sims.dem.engine)
    out = {
        "throughput": {},
        "throughput_per_cpu_second": {},
        "prepare_N5000": {},
        "presets": {},
        "load_average": os.getloadavg()[0],
        "cpu": machine_info(),
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", "GNU default (short spin)"),
        "units": {
            "throughput": "particle-steps per wall-clock second (median)",
            "throughput_per_cpu_second": "particle-steps per process CPU second (all threads)",
            "seconds": "wall-clock s",
        },
    }
    cases = [
        ("N1000_t1", 1, 1, 1),
        ("N5000_t1", 5, 1, 1),
        ("N5000_t2", 5, 1, 2),
        ("N20000_t1", 5, 4, 1),
        ("N100000_t1", 10, 10, 1),
    ]
    for key, nx, ny, th in [] if args.skip_throughput else cases:
        steps = max(100, args.steps * 5000 // (1000 * nx * ny))
        rate, cpu, n = throughput(nx, ny, th, steps, args.repeat)
        out["throughput"][key] = rate
        out["throughput_per_cpu_second"][key] = cpu
        print(
            f"{key}: {rate:.3g} particle-steps/s wall, {cpu:.3g} per CPU-second (N={n})", flush=True
        )
    if not args.skip_prepare:
        smart = prepare_cost(args.prepare_n, 1, smart=True)
        out["prepare_N5000"] = {
            "n": args.prepare_n,
            "steps": smart["steps"],
            "seconds": smart["seconds"],
            "porosity": smart["porosity"],
        }
        print(f"prepare: {smart}", flush=True)
        if not args.skip_baseline:
            base = prepare_cost(args.prepare_n, 1, smart=False)
            out["prepare_N5000"].update(
                baseline_steps=base["steps"],
                baseline_seconds=base["seconds"],
                baseline_porosity=base["porosity"],
            )
            print(f"baseline: {base}", flush=True)
    if not args.skip_presets:
        for name in args.presets:
            out["presets"][name] = preset_seconds(name, args.threads)
            print(f"{name}: {out['presets'][name]:.1f} s", flush=True)
    out["load_average_end"] = os.getloadavg()[0]
    path = Path(args.json)
    if args.update and path.exists():
        old = json.loads(path.read_text())
        for key in ("throughput", "throughput_per_cpu_second", "prepare_N5000", "presets"):
            if not out[key]:
                out[key] = old.get(key, {})
                if f"{key}_load_average" in old:
                    out[f"{key}_load_average"] = old[f"{key}_load_average"]
                if out[key]:  # kept from an older run, perhaps on another CPU (None: unknown)
                    out[f"{key}_cpu"] = old.get(f"{key}_cpu", old.get("cpu"))
            else:
                out[f"{key}_load_average"] = [out["load_average"], out["load_average_end"]]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()

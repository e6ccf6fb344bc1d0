"""Benchmark of forcenet.stiffness: assembly and solve times of the incremental response.

Packings come from ``forcenet.data.make_packing`` (jittered polydisperse triangular
lattices with about 5.5 contacts per disc; forces not balanced, which does not change
the cost). For each N the benchmark times the assembly of the sparse tangent stiffness,
the LU factorisation + Schur-complement solve for one stress increment, and the whole
``incremental_response`` call (assembly, solve, sliding/opening checks, predicted
snapshot). Usage::

    python benchmarks/bench_stiffness.py --json out.json [--sizes 5000 100000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np


def _bench_one(n: int, repeat: int) -> dict:
    from forcenet.data import make_packing
    from forcenet.stiffness import assemble_stiffness, incremental_response

    t0 = time.perf_counter()
    s = make_packing(n, seed=1, pressure=200.0, dispersity=0.2, jitter=0.02, friction=0.5)
    s = s.with_(metadata={**s.metadata, "params": {"E": 1e9, "kt_ratio": 1.0, "mu": 0.5}})
    build = time.perf_counter() - t0
    assembly, solve, total = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        sm = assemble_stiffness(s)
        assembly.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        q, _, _, residual, _ = sm.solve((1.0, 1.0, 0.0))
        solve.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        r = incremental_response(s, (1.0, 1.0, 0.0))
        total.append(time.perf_counter() - t0)
    return {
        "n_particles": n,
        "n_contacts": len(s.contacts),
        "n_unknowns": r.n_dofs,
        "nnz": int(sm.K.nnz),
        "packing_seconds": build,
        "assembly_seconds": min(assembly),
        "solve_seconds": min(solve),
        "response_seconds": min(total),
        "residual": residual,
        "slip_iterations": r.slip_iterations,
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    ap.add_argument("--sizes", type=int, nargs="+", default=[5000, 100_000])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    out = {
        "benchmark": "stiffness",
        "machine": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "results": {},
    }
    import scipy

    out["scipy"] = scipy.__version__
    for n in args.sizes:
        res = _bench_one(n, args.repeat if n <= 20_000 else max(1, args.repeat // 3))
        out["results"][f"N{n}"] = res
        print(
            f"N={n:>7d}: {res['n_contacts']} contacts, {res['n_unknowns']} unknowns; "
            f"assembly {res['assembly_seconds']:.3f} s, solve {res['solve_seconds']:.3f} s, "
            f"incremental_response {res['response_seconds']:.3f} s "
            f"(residual {res['residual']:.1e})",
            flush=True,
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()

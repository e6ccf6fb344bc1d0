"""forcenet.stiffness: today's SuperLU path against MKL PARDISO (pypardiso), same packing.

Usage::

    python benchmarks/bench_stiffness_solvers.py --json benchmarks/results/bench_stiffness.json \
        --sizes 16000 100000 --repeat 1

For each tiled packing (``bench_stiffness.py``'s ``tiled`` kind: the shipped DEM
equilibrium, frame 2 of ``data/quick-hydrostatic.gsd``, tiled k x k) it runs the
whole ``incremental_response`` (assembly, every slip iteration, predicted
snapshot) for the hydrostatic increment ``(1, 1, 0)`` N/m, alternately with the
library's sparse LU (SuperLU, METIS nested-dissection order) and with PARDISO
(``pypardiso``, real non-symmetric, its own METIS ordering) in place of the LU,
same iterative refinement against the exact matrix, and records process CPU and
wall seconds, the factorisation and triangular-solve times and the agreement of the
two answers (largest relative difference of the stress increment, cell strain,
contact force increments, displacements, rotations). PARDISO gives no access to its
pivots here, so its runs skip the floppy-mode count. Without ``pypardiso`` only the
SuperLU rows are written, with a note. Results go into the ``solver_comparison``
section of ``--json`` (other sections of an existing file are kept).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info


class _PardisoFactor:
    """Drop-in for ``forcenet.stiffness.solve._Factor`` backed by pypardiso."""

    def __init__(self, a, perm):
        import pypardiso

        self.a = a.tocsr()
        self.a.sort_indices()
        self.solver = pypardiso.PyPardisoSolver(mtype=11)
        self.solver.factorize(self.a)

    def solve(self, b):
        return self.solver.solve(self.a, np.ascontiguousarray(b))

    def pivots(self):
        raise NotImplementedError("PARDISO pivots are not exposed by pypardiso")


def _run(snapshot, backend: str):
    import forcenet.stiffness.response as R
    import forcenet.stiffness.solve as S
    from forcenet.stiffness import incremental_response

    factor, count = S._Factor, R.count_floppy
    if backend == "pardiso":
        S._Factor = _PardisoFactor
        R.count_floppy = lambda info: -1
    try:
        tm = {}
        la = os.getloadavg()[0]
        c0, t0 = time.process_time(), time.perf_counter()
        res = incremental_response(snapshot, (1.0, 1.0, 0.0), timings=tm)
        row = {
            "cpu_seconds": time.process_time() - c0,
            "wall_seconds": time.perf_counter() - t0,
            "factorisation_wall_seconds": tm["factorisation"],
            "triangular_solves_wall_seconds": tm["triangular_solves"],
            "factorisations": tm["factorisations"],
            "slip_iterations": res.slip_iterations,
            "n_sliding": int(res.n_sliding),
            "residual": float(res.residual),
            "load_average_1min": la,
        }
    finally:
        S._Factor, R.count_floppy = factor, count
    return row, res


def _agreement(a, b) -> dict:
    out = {}
    for key in ("strain", "dfn", "dft", "displacements", "rotations"):
        x, y = np.asarray(getattr(a, key)), np.asarray(getattr(b, key))
        out[key] = float(np.abs(x - y).max() / max(np.abs(x).max(), 1e-300))
    x, y = a.stress_increment(), b.stress_increment()
    out["stress_increment"] = float(np.abs(x - y).max() / np.abs(x).max())
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True)
    ap.add_argument("--sizes", type=int, nargs="*", default=[16000, 100000])
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    from bench_stiffness import _packing

    try:
        import pypardiso

        have = True
        version = getattr(pypardiso, "__version__", "unknown")
    except ImportError:
        have, version = False, None
    backends = ["superlu", "pardiso"] if have else ["superlu"]
    results = {}
    for n in args.sizes:
        s = _packing("tiled", n)
        rows = {b: [] for b in backends}
        first = {}
        for _ in range(args.repeat):
            for b in backends:
                row, res = _run(s, b)
                rows[b].append(row)
                first.setdefault(b, res)
                print(n, b, json.dumps(row), flush=True)
        entry = {
            "n_particles": s.n_particles,
            "n_contacts": len(s.contacts),
            "runs": rows,
            "median_cpu_seconds": {
                b: float(np.median([r["cpu_seconds"] for r in v])) for b, v in rows.items()
            },
        }
        if have:
            entry["agreement_pardiso_vs_superlu"] = _agreement(first["superlu"], first["pardiso"])
        results[f"tiled_N{s.n_particles}"] = entry
    section = {
        "what": "incremental_response, hydrostatic increment (1, 1, 0) N/m; backend swapped "
        "for the LU only (same assembly, refinement, slip iterations)",
        "pypardiso": version,
        "threads": {k: os.environ.get(k) for k in ("MKL_NUM_THREADS", "OMP_NUM_THREADS")},
        "note": "" if have else "pypardiso not installed: SuperLU rows only",
        # in the section: the file's top level (and its "cpu") is bench_stiffness.py's run
        "cpu": machine_info(),
        "results": results,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    path = Path(args.json)
    old = json.loads(path.read_text()) if path.exists() else {}
    old["solver_comparison"] = section
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(old, indent=2))


if __name__ == "__main__":
    main()

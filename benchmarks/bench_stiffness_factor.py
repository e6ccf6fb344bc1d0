"""forcenet.stiffness: alternatives to refactorising the sparse LU, on the library's own matrices.

Usage::

    python benchmarks/bench_stiffness_factor.py --json benchmarks/results/bench_stiffness.json \
        --sizes 16000 100000 --repeat 3

For each tiled packing (``bench_stiffness.py``'s ``tiled`` kind) it runs one
``incremental_response`` for the hydrostatic increment ``(1, 1, 0)`` N/m and keeps
the matrices (and right-hand sides) of its slip iterations, exactly as the library
factorises them (the free unknowns and controlled cell strains, bordered, with the
vanishing diagonal regularisation). On the first iteration's matrix it then times,
``--repeat`` times alternately (medians and every run kept):

- ``superlu``: the library's factor (SuperLU, METIS nested-dissection order);
- ``umfpack``: UMFPACK's LU (its own ordering; from ``cvxopt``, if installed);
- ``cholmod``: CHOLMOD's supernodal Cholesky (``cvxopt``) of the symmetric part of
  the matrix: whether it is positive definite, and the time of a Cholesky of the
  symmetric part shifted by 1% of the largest diagonal entry (not a solution of the
  problem: the cost a Cholesky-based path could not go below);

and, for every later iteration, the reuse of the first factor instead of a new one:
GMRES on the later matrix preconditioned by the first factor (restart 200, relative
residual 1e-13), its iterations and time against a new factorisation, and the largest
relative difference of its solution from that of the new factor. Results go into the
``factorisation_alternatives`` section of ``--json`` (other sections are kept).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parent))

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info


def _iteration_systems(snapshot):
    """(matrix, rhs, perm, n_border) of every slip iteration of one response."""
    import forcenet.stiffness.solve as S
    from forcenet.stiffness import incremental_response

    systems = []
    orig = S._solve_linear

    def keep(kpp, rhs, method, cg_rtol, info=None, perm=None, n_border=0):
        systems.append((kpp.tocsr(), np.array(rhs), perm, n_border))
        return orig(kpp, rhs, method, cg_rtol, info, perm, n_border)

    S._solve_linear = keep
    try:
        incremental_response(snapshot, (1.0, 1.0, 0.0))
    finally:
        S._solve_linear = orig
    return systems


def _regularised(a, n_border):
    """The matrix the library factorises: ``a`` plus its vanishing diagonal shift."""
    from forcenet.stiffness.solve import _PIVOT_TOL

    nn = a.shape[0] - n_border
    reg = np.zeros(a.shape[0])
    reg[:nn] = _PIVOT_TOL * 0.1 * float(np.abs(a.diagonal()[:nn]).max())
    return (a + sp.diags(reg, format="csr")).tocsr()


def _cvx(a):
    """``a`` as a cvxopt sparse matrix (column-compressed)."""
    from cvxopt import matrix, spmatrix

    c = a.tocsc()
    c.sort_indices()
    cols = np.repeat(np.arange(c.shape[1]), np.diff(c.indptr))
    return spmatrix(
        matrix(c.data), matrix(c.indices.astype(np.int64)), matrix(cols.astype(np.int64)), c.shape
    )


def _time_superlu(a, perm, b):
    from forcenet.stiffness.solve import _Factor

    t0 = time.perf_counter()
    f = _Factor(a, perm)
    t1 = time.perf_counter()
    x = f.solve(b)
    t2 = time.perf_counter()
    return {"factorisation_s": t1 - t0, "solve_s": t2 - t1, "residual": _res(a, x, b)}, f


def _time_umfpack(a, b):
    from cvxopt import matrix, umfpack

    ac = _cvx(a)
    t0 = time.perf_counter()
    fs = umfpack.symbolic(ac)
    t1 = time.perf_counter()
    fn = umfpack.numeric(ac, fs)
    t2 = time.perf_counter()
    x = matrix(b)
    umfpack.solve(ac, fn, x)
    t3 = time.perf_counter()
    x = np.array(x).ravel()
    return {
        "symbolic_s": t1 - t0,
        "factorisation_s": t2 - t1,
        "solve_s": t3 - t2,
        "residual": _res(a, x, b),
    }


def _time_cholmod(a, perm):
    from cvxopt import cholmod, matrix

    cholmod.options["supernodal"] = 2
    s = ((a + a.T) * 0.5).tocsr()
    p = matrix(perm.astype(np.int32).tolist(), tc="i")
    out = {}
    low = _cvx(sp.tril(s).tocsc())
    try:
        f = cholmod.symbolic(low, p=p)
        cholmod.numeric(low, f)
        out["symmetric_part_positive_definite"] = True
    except ArithmeticError as e:
        out["symmetric_part_positive_definite"] = False
        out["failed_at_column"] = str(e)
    shift = 0.01 * float(np.abs(a.diagonal()).max())
    low = _cvx(sp.tril(s + sp.diags(np.full(a.shape[0], shift))).tocsc())
    t0 = time.perf_counter()
    f = cholmod.symbolic(low, p=p)
    t1 = time.perf_counter()
    cholmod.numeric(low, f)
    t2 = time.perf_counter()
    out["shifted_symbolic_s"] = t1 - t0
    out["shifted_factorisation_s"] = t2 - t1
    return out


def _res(a, x, b):
    return float(np.linalg.norm(a @ x - b) / np.linalg.norm(b))


def _reuse(first_factor, a, b, perm):
    """GMRES on ``a`` preconditioned by ``first_factor`` against a new factor of ``a``."""
    from forcenet.stiffness.solve import _Factor

    t0 = time.perf_counter()
    fresh = _Factor(a, perm)
    x = fresh.solve(b)
    t_fresh = time.perf_counter() - t0
    its = [0]

    def count(_):
        its[0] += 1

    m = spla.LinearOperator(a.shape, matvec=first_factor.solve, dtype=float)
    t0 = time.perf_counter()
    y, info = spla.gmres(
        a, b, M=m, rtol=1e-13, atol=0.0, restart=200, maxiter=10, callback=count,
        callback_type="pr_norm",
    )  # fmt: skip
    t_gmres = time.perf_counter() - t0
    return {
        "new_factor_and_solve_s": t_fresh,
        "gmres_s": t_gmres,
        "gmres_iterations": its[0],
        "gmres_converged": info == 0,
        "gmres_residual": _res(a, y, b),
        "max_relative_difference": float(np.abs(y - x).max() / np.abs(x).max()),
    }


def _median(rows, key):
    vals = [r[key] for r in rows if key in r]
    return float(np.median(vals)) if vals else None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True)
    ap.add_argument("--sizes", type=int, nargs="*", default=[16000, 100000])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    from bench_stiffness import _packing

    try:
        import cvxopt

        cvx = cvxopt.__version__
    except ImportError:
        cvx = None
    results = {}
    for n in args.sizes:
        s = _packing("tiled", n)
        systems = _iteration_systems(s)
        _, b0, perm, nb = systems[0]
        # the matrices as the library factorises them, each regularised once
        mats = [_regularised(a, nb) for a, *_ in systems]
        a0 = mats[0]
        changes = [int(np.unique((a - a0).tocoo().row).size) for a in mats[1:]]
        rows = {"superlu": [], "umfpack": []}
        factor = None
        for _ in range(args.repeat):
            row, factor = _time_superlu(a0, perm, b0)
            rows["superlu"].append(row)
            if cvx:
                rows["umfpack"].append(_time_umfpack(a0, b0))
            print(n, json.dumps({k: v[-1] for k, v in rows.items() if v}), flush=True)
        entry = {
            "n_particles": s.n_particles,
            "n_unknowns": a0.shape[0],
            "slip_iterations": len(systems),
            "rows_changed_from_first_matrix": changes,
            "runs": rows,
            "median_factorisation_s": {k: _median(v, "factorisation_s") for k, v in rows.items()},
        }
        if cvx:
            entry["cholmod"] = _time_cholmod(a0, perm)
        entry["factor_reuse"] = [
            _reuse(factor, a, b, perm) for a, (_, b, _, _) in zip(mats[1:], systems[1:])
        ]
        print(n, json.dumps({k: entry[k] for k in ("cholmod", "factor_reuse") if k in entry}))
        results[f"tiled_N{s.n_particles}"] = entry
    section = {
        "what": "factorisation alternatives on the matrices of one incremental_response "
        "(hydrostatic increment (1, 1, 0) N/m), as the library factorises them",
        "cvxopt": cvx,
        "note": "" if cvx else "cvxopt not installed: no UMFPACK or CHOLMOD rows",
        "threads": {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")},
        "load_average_1min": os.getloadavg()[0],
        # in the section: the file's top level (and its "cpu") is bench_stiffness.py's run
        "cpu": machine_info(),
        "results": results,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    path = Path(args.json)
    old = json.loads(path.read_text()) if path.exists() else {}
    old["factorisation_alternatives"] = section
    path.write_text(json.dumps(old, indent=2))


if __name__ == "__main__":
    main()

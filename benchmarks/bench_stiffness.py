"""Benchmark of forcenet.stiffness: assembly and solve times of the incremental response.

Two kinds of packings:

- ``tiled``: the shipped DEM equilibrium ``data/quick-hydrostatic.gsd`` frame 2
  (N = 1000, p = 0.2 kN/m) tiled periodically k x k times; a periodic equilibrium
  tiled is again an exact equilibrium, with the engine's sliding contacts and
  rattlers. N = 1000 k^2 (5000 is not a square multiple: 4000 and 9000 bracket it).
- ``synthetic``: ``forcenet.io.synthetic.make_packing`` (jittered polydisperse triangular
  lattice; forces not balanced, which does not change the cost of one solve).

For each packing and fill-reducing ordering (``auto``: METIS nested dissection when
pymetis is installed, else geometric; ``mmd``: SuperLU's own minimum degree, the
original path) the benchmark times, ``--repeat`` times (medians reported, every run
kept): the assembly of the sparse tangent stiffness; one solve (ordering, LU
factorisation, triangular solves with refinement, Schur complement of the cell
strains) for a stress increment; and the whole ``incremental_response`` (assembly,
every sliding/opening iteration, predicted snapshot) with its breakdown (assembly,
ordering, factorisation, triangular solves, floppy count, ...) and the time of the
slip iterations beyond the first solve. For the synthetic packings a single
iteration, since their unbalanced forces make the finite-increment checks
meaningless. Usage::

    python benchmarks/bench_stiffness.py --json out.json [--sizes 5000 100000] [--repeat 3]
        [--orderings auto mmd] [--data data/quick-hydrostatic.gsd]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

try:
    from _machine import machine_info
except ImportError:  # imported as ``benchmarks.<module>``, not run as a script
    from benchmarks._machine import machine_info

_DATA = __import__("pathlib").Path(__file__).resolve().parents[1] / "data" / "quick-hydrostatic.gsd"


def tile(snapshot, kx: int, ky: int):
    """The periodic packing ``snapshot`` repeated kx x ky times (exact equilibrium)."""
    from forcenet.core.box import Box
    from forcenet.core.contacts import ContactSet
    from forcenet.core.snapshot import Snapshot

    b, c, n = snapshot.box, snapshot.contacts, snapshot.n_particles
    big = Box(b.Lx * kx, b.Ly * ky, b.xy)
    ax, ay = np.meshgrid(np.arange(kx), np.arange(ky), indexing="ij")
    ax, ay = ax.ravel(), ay.ravel()
    cells = np.stack([ax, ay], axis=1)
    pos = (snapshot.positions[None, :, :] + b.shift(cells)[:, None, :]).reshape(-1, 2)
    # contact (i, j, image) of copy (a, b): j lives in copy (a, b) + image
    tgt = cells[:, None, :] + c.image[None, :, :]
    cj = np.mod(tgt, [kx, ky])
    img = np.floor_divide(tgt, [kx, ky]).reshape(-1, 2)
    ci = np.repeat(np.arange(kx * ky), len(c))
    ii = ci * n + np.tile(c.i, kx * ky)
    jj = (cj[..., 0] * ky + cj[..., 1]).ravel() * n + np.tile(c.j, kx * ky)
    rep = lambda a: np.tile(a, (kx * ky,) + (1,) * (a.ndim - 1))  # noqa: E731
    normal, branch = rep(c.normal), rep(c.branch)
    swap = ii > jj
    i2, j2 = np.where(swap, jj, ii), np.where(swap, ii, jj)
    sgn = np.where(swap, -1.0, 1.0)[:, None]
    normal, branch, img = normal * sgn, branch * sgn, np.where(swap[:, None], -img, img)
    wrap = big.image_of(pos)
    pos = pos - big.shift(wrap)
    img = img + wrap[j2] - wrap[i2]
    contacts = ContactSet(
        i=i2,
        j=j2,
        fn=rep(c.fn),
        ft=rep(c.ft),
        normal=normal,
        branch=branch,
        image=img,
        overlap=rep(c.overlap),
        sliding=rep(c.sliding),
        spring=rep(c.spring),
    )
    return Snapshot(
        box=big,
        positions=pos,
        radii=np.tile(snapshot.radii, kx * ky),
        contacts=contacts,
        metadata=dict(snapshot.metadata),
    )


def _packing(kind: str, n: int, data=_DATA):
    if kind == "tiled":
        import forcenet

        base = forcenet.open(data)[2]
        k = max(1, int(round(np.sqrt(n / base.n_particles))))
        return tile(base, k, k)
    from forcenet.io.synthetic import make_packing

    s = make_packing(n, seed=1, pressure=200.0, dispersity=0.2, jitter=0.02, friction=0.5)
    return s.with_(metadata={**s.metadata, "params": {"E": 1e9, "kt_ratio": 1.0, "mu": 0.5}})


_STEPS = (
    "assembly",
    "ordering",
    "setup",
    "factorisation",
    "triangular_solves",
    "schur_and_residual",
    "increments",
    "floppy_count",
    "predicted",
    "total",
)


def _median(runs: list[dict], key: str) -> float:
    return float(np.median([r[key] for r in runs]))


def _bench_one(kind: str, n: int, repeat: int, orderings, data=_DATA) -> dict:
    from forcenet.stiffness import assemble_stiffness, incremental_response

    t0 = time.perf_counter()
    s = _packing(kind, n, data)
    build = time.perf_counter() - t0
    # The synthetic packings are not in equilibrium: their finite-increment checks
    # (opening, cone) have no meaning, so they are timed with one linear solve.
    kw = {} if kind == "tiled" else {"unilateral": False, "max_slip_iterations": 1}
    out = {
        "kind": kind,
        "n_particles": s.n_particles,
        "n_contacts": len(s.contacts),
        "packing_seconds": build,
        "orderings": {},
    }
    for ordering in orderings:
        runs = []
        for _ in range(repeat):
            row = {}
            t0 = time.perf_counter()
            sm = assemble_stiffness(s)
            row["assembly_only"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            _, _, _, residual, _ = sm.solve((1.0, 1.0, 0.0), ordering=ordering)
            row["one_solve"] = time.perf_counter() - t0  # ordering + factor + solves
            tm = {}
            t0 = time.perf_counter()
            r = incremental_response(s, (1.0, 1.0, 0.0), ordering=ordering, timings=tm, **kw)
            row["response"] = time.perf_counter() - t0
            row.update({k: tm.get(k, 0.0) for k in _STEPS})
            row["factorisations"] = tm.get("factorisations", 0)
            runs.append(row)
        # Time of the sliding/opening iterations after the first solve: everything
        # but the first factorisation and its solves, i.e. the cost of the slips.
        per = {k: _median(runs, k) for k in ("response", "one_solve", "assembly_only")}
        per.update({k: _median(runs, k) for k in _STEPS})
        out["orderings"][ordering] = {
            "response_seconds": per["response"],
            "one_solve_seconds": per["one_solve"],
            "assembly_seconds": per["assembly_only"],
            "breakdown_seconds": {k: per[k] for k in _STEPS},
            "factorisations": r.slip_iterations if kind == "tiled" else 1,
            "slip_iterations_seconds": per["response"]
            - per["assembly_only"]
            - per["one_solve"]
            - per["predicted"],
            "residual": r.residual,
            "runs": runs,
        }
        out.update(
            n_unknowns=r.n_dofs,
            nnz=int(sm.K.nnz),
            slip_iterations=r.slip_iterations,
            converged=r.converged,
            n_sliding=r.n_sliding,
            n_rattlers=r.n_rattlers,
            n_floppy=r.n_floppy,
        )
    first = out["orderings"][orderings[0]]
    # Headline fields of the JSON: medians of the default ordering.
    out["assembly_seconds"] = first["assembly_seconds"]
    out["solve_seconds"] = first["one_solve_seconds"]
    out["response_seconds"] = first["response_seconds"]
    out["residual"] = first["residual"]
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    ap.add_argument("--sizes", type=int, nargs="+", default=[5000, 100_000])
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (medians reported)")
    ap.add_argument(
        "--kinds", nargs="+", default=["tiled", "synthetic"], choices=["tiled", "synthetic"]
    )
    ap.add_argument(
        "--orderings",
        nargs="+",
        default=["auto", "mmd"],
        choices=["auto", "metis", "geometric", "mmd"],
        help="fill-reducing orderings to time (first: headline numbers; mmd: SuperLU's own)",
    )
    ap.add_argument("--data", default=str(_DATA), help="trajectory whose frame 2 is tiled")
    args = ap.parse_args(argv)
    import scipy

    import importlib.util

    out = {
        "benchmark": "stiffness",
        "machine": platform.platform(),
        "cpu": machine_info(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "metis": importlib.util.find_spec("pymetis") is not None,  # the "metis" ordering
        "data": str(args.data),
        "repeat": args.repeat,
        "dsigma": [1.0, 1.0, 0.0],
        "results": {},
    }
    out["load_average"] = list(os.getloadavg())
    for kind in args.kinds:
        for n in args.sizes:
            res = _bench_one(kind, n, args.repeat, args.orderings, args.data)
            out["results"][f"{kind}_N{n}"] = res
            parts = []
            for name, o in res["orderings"].items():
                b = o["breakdown_seconds"]
                parts.append(
                    f"{name}: response {o['response_seconds']:.3f} s (ordering "
                    f"{b['ordering']:.3f}, factorisation {b['factorisation']:.3f}, solves "
                    f"{b['triangular_solves']:.3f}, assembly {b['assembly']:.3f}; "
                    f"{o['factorisations']} factorisations), one solve "
                    f"{o['one_solve_seconds']:.3f} s"
                )
            print(
                f"{kind:9s} N={res['n_particles']:>7d}: {res['n_contacts']} contacts, "
                f"{res['n_unknowns']} unknowns, {res['slip_iterations']} iterations; "
                f"assembly {res['assembly_seconds']:.3f} s\n    " + "\n    ".join(parts),
                flush=True,
            )
    out["load_average_after"] = list(os.getloadavg())
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()

"""Benchmark of forcenet.stiffness: assembly and solve times of the incremental response.

Two kinds of packings:

- ``tiled``: the shipped DEM equilibrium ``data/quick-hydrostatic.gsd`` frame 2
  (N = 1000, p = 0.2 kN/m) tiled periodically k x k times; a periodic equilibrium
  tiled is again an exact equilibrium, with the engine's sliding contacts and
  rattlers. N = 1000 k^2 (5000 is not a square multiple: 4000 and 9000 bracket it).
- ``synthetic``: ``forcenet.data.make_packing`` (jittered polydisperse triangular
  lattice; forces not balanced, which does not change the cost of one solve).

For each packing the benchmark times the assembly of the sparse tangent stiffness, one
LU factorisation + Schur-complement solve for a stress increment (``solve``), and the
whole ``incremental_response`` (assembly, solves of every sliding/opening iteration,
predicted snapshot; for the synthetic packings a single iteration, since their
unbalanced forces make the finite-increment checks meaningless). Usage::

    python benchmarks/bench_stiffness.py --json out.json [--sizes 5000 100000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

_DATA = __import__("pathlib").Path(__file__).resolve().parents[1] / "data" / "quick-hydrostatic.gsd"


def tile(snapshot, kx: int, ky: int):
    """The periodic packing ``snapshot`` repeated kx x ky times (exact equilibrium)."""
    from forcenet.box import Box
    from forcenet.contacts import ContactSet
    from forcenet.snapshot import Snapshot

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


def _packing(kind: str, n: int):
    if kind == "tiled":
        import forcenet

        base = forcenet.open(_DATA)[2]
        k = max(1, int(round(np.sqrt(n / base.n_particles))))
        return tile(base, k, k)
    from forcenet.data import make_packing

    s = make_packing(n, seed=1, pressure=200.0, dispersity=0.2, jitter=0.02, friction=0.5)
    return s.with_(metadata={**s.metadata, "params": {"E": 1e9, "kt_ratio": 1.0, "mu": 0.5}})


def _bench_one(kind: str, n: int, repeat: int) -> dict:
    from forcenet.stiffness import assemble_stiffness, incremental_response

    t0 = time.perf_counter()
    s = _packing(kind, n)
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
        # The synthetic packings are not in equilibrium: their finite-increment checks
        # (opening, cone) have no meaning, so they are timed with one linear solve.
        kw = {} if kind == "tiled" else {"unilateral": False, "max_slip_iterations": 1}
        r = incremental_response(s, (1.0, 1.0, 0.0), **kw)
        total.append(time.perf_counter() - t0)
    return {
        "kind": kind,
        "n_particles": s.n_particles,
        "n_contacts": len(s.contacts),
        "n_unknowns": r.n_dofs,
        "nnz": int(sm.K.nnz),
        "packing_seconds": build,
        "assembly_seconds": min(assembly),
        "solve_seconds": min(solve),
        "response_seconds": min(total),
        "residual": residual,
        "slip_iterations": r.slip_iterations,
        "converged": r.converged,
        "n_sliding": r.n_sliding,
        "n_rattlers": r.n_rattlers,
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    ap.add_argument("--sizes", type=int, nargs="+", default=[5000, 100_000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--kinds", nargs="+", default=["tiled", "synthetic"], choices=["tiled", "synthetic"]
    )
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
    out["load_average"] = list(__import__("os").getloadavg())
    for kind in args.kinds:
        for n in args.sizes:
            res = _bench_one(kind, n, args.repeat if n <= 20_000 else max(1, args.repeat // 3))
            out["results"][f"{kind}_N{n}"] = res
            print(
                f"{kind:9s} N={res['n_particles']:>7d}: {res['n_contacts']} contacts, "
                f"{res['n_unknowns']} unknowns; "
                f"assembly {res['assembly_seconds']:.3f} s, solve {res['solve_seconds']:.3f} s, "
                f"incremental_response {res['response_seconds']:.3f} s "
                f"({res['slip_iterations']} iterations, residual {res['residual']:.1e})",
                flush=True,
            )
    out["load_average_after"] = list(__import__("os").getloadavg())
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()

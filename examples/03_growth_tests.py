"""03 - The paper's preferential-growth tests, one by one (Eq. 4, 5, 6, kernel, path).

On a hydrostatic trajectory: Eq. 4 between the stored states nearest 0.2 and 0.21
kN/m (the paper's Fig. 2), the growth-kernel exponent and the particle-level test on the
same increment, and the Eq. 5 collapse against p0 = 0.2 kN/m (Fig. 3). On a deviatoric
(isobaric) trajectory, pass it with ``--isobaric FILE``: Eq. 6 on its last increment
(Fig. 4). Then the slopes along the whole path. Results go to ``growth.json``
(``to_dict()`` of each result object), figures to ``fig2.png``, ``fig3.png``,
``fig4.png`` and ``path.png`` in ``--out``.

    python examples/03_growth_tests.py --out runs/examples
    python examples/03_growth_tests.py --synthetic --out /tmp/ex
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

import forcenet  # noqa: E402
from forcenet import growth, plot  # noqa: E402

_ex01 = __import__("01_load_trajectory")


def nearest(traj, p):
    """Index of the stored state whose measured pressure is nearest p (N/m)."""
    ps = np.array([s.pressure for s in traj])
    return int(np.argmin(np.abs(ps - p)))


def synthetic_isobaric(out: Path, n: int) -> Path:
    from forcenet.io.gsd import write_trajectory
    from forcenet.io.synthetic import make_packing, scaled_sequence

    s = make_packing(n, seed=2, pressure=1000.0)
    frames = scaled_sequence(
        s, [(1000.0, 1000.0), (950.0, 1050.0), (910.0, 1090.0), (900.0, 1100.0)], noise=0.01, rng=2
    )
    return Path(write_trajectory(out / "synthetic-isobaric.gsd", frames))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trajectory", default=str(_ex01.DEFAULT), help="hydrostatic run")
    ap.add_argument(
        "--isobaric",
        default=str(_ex01.DEFAULT.with_name("quick-isobaric.gsd")),
        help="isobaric run (Eq. 6); skipped if the file does not exist",
    )
    ap.add_argument("--synthetic", action="store_true")
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--out", default="runs/examples")
    args = ap.parse_args(argv)
    path = _ex01.trajectory_path(args)
    out = Path(args.out)
    results, figures = {}, []

    with forcenet.open(path) as traj:
        frames = list(traj)
    a, b = nearest(frames, 200.0), nearest(frames, 210.0)
    if a == b:
        b = min(a + 1, len(frames) - 1)
    eq4 = growth.hydrostatic_growth(frames[a], frames[b])  # Eq. 4: df/f = dp/p
    print(eq4.summary())
    results["hydrostatic_growth"] = eq4.to_dict()
    plot.save(plot.growth_scatter(eq4), out / "fig2.png")
    figures.append("fig2.png")

    ker = growth.growth_kernel(frames[a], frames[b])  # df = c f^a, a = 1 predicted
    print(ker.summary())
    results["growth_kernel"] = ker.to_dict()
    st = growth.strength_growth(frames[a], frames[b])  # particle level
    results["strength_growth"] = st.to_dict()

    later = [k for k in range(len(frames)) if frames[k].pressure >= frames[a].pressure]
    col = growth.collapse([frames[k] for k in later], ref_frame=0)  # Eq. 5: f = f0 p/p0
    print(col.summary())
    results["collapse"] = col.to_dict()
    plot.save(plot.collapse_cloud(col), out / "fig3.png")
    figures.append("fig3.png")

    prof = growth.growth_path(frames)
    print(prof.summary())
    results["growth_path"] = prof.to_dict()
    plot.save(plot.growth_path_profile(prof)[0], out / "path.png")
    figures.append("path.png")

    iso = synthetic_isobaric(out, args.n) if args.synthetic else Path(args.isobaric)
    if iso.exists():
        with forcenet.open(iso) as t:
            ref, cur = t[-2], t[-1]  # the last increment: d sigma_y = -d sigma_x
        eq6 = growth.deviatoric_growth(ref, cur)  # Eq. 6, per principal direction
        print(eq6.summary())
        results["deviatoric_growth"] = eq6.to_dict()
        plot.save(plot.deviatoric_panels(eq6)[0], out / "fig4.png")
        figures.append("fig4.png")
    else:
        print(f"no isobaric trajectory at {iso}: Eq. 6 skipped")
    results["figures"] = figures
    (out / "growth.json").write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote growth.json and {', '.join(figures)} to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

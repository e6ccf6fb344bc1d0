"""04 - Force-distribution tails: exponential or power law? (Clauset-Shalizi-Newman)

Takes one frame of a trajectory (default: the last), normalises the contact forces by
their mean and fits six families above ``xmin`` (default 1, i.e. the strong forces
f > <f>; ``--xmin ks`` scans it by minimum KS distance), compares them by likelihood
ratios (Vuong, nested Wilks) and, with ``--bootstrap B``, runs the CSN bootstrap
goodness-of-fit test. Writes ``tails.json`` and ``tails.png`` (CCDF log-log and
semi-log with every fit, and P(f/<f>)) into ``--out``.

    python examples/04_tails.py --out runs/examples
    python examples/04_tails.py --synthetic --out /tmp/ex
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import forcenet  # noqa: E402
from forcenet import plot, tails  # noqa: E402

_ex01 = __import__("01_load_trajectory")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trajectory", default=str(_ex01.DEFAULT))
    ap.add_argument("--synthetic", action="store_true")
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--frame", type=int, default=-1)
    ap.add_argument("--xmin", default="1", help="threshold in units of <f>, or 'ks'")
    ap.add_argument("--bootstrap", type=int, default=0, help="GoF resamples (0: none)")
    ap.add_argument("--out", default="runs/examples")
    args = ap.parse_args(argv)
    path = _ex01.trajectory_path(args)
    out = Path(args.out)
    with forcenet.open(path) as traj:
        s = traj[args.frame]
    f = s.contacts.magnitude("total")  # |f| in N
    xmin = args.xmin if args.xmin == "ks" else float(args.xmin)
    res = tails.analyze_tails(f, xmin=xmin, n_boot=args.bootstrap, rng=1)
    print(res.summary())
    lr = res.comparison("exponential", "power_law")
    print(f"exponential vs power law: {lr.summary()}")
    d = res.to_dict()
    d["exponential_vs_power_law"] = lr.to_dict()
    d["frame"] = args.frame
    d["pressure"] = s.pressure
    plot.save(plot.tails_figure(res), out / "tails.png")
    d["figures"] = ["tails.png"]
    (out / "tails.json").write_text(json.dumps(d, indent=2) + "\n")
    print(f"wrote tails.json and tails.png to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""05 - The statistical test report of a trajectory, from the library.

The same as ``forcenet report TRAJ --out DIR --html``: every test that applies to
the trajectory (Eq. 4, 5, 6, growth kernel, tails, attachment, model comparison) with
estimate, 95% CI, p-value, prediction, verdict and caveats, plus the run section.
Writes ``report.md``, ``report.json``, ``report.html`` and the figures into
``--out/report`` and prints the summary table.

    python examples/05_report.py --out runs/examples
    python examples/05_report.py --synthetic --out /tmp/ex
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from forcenet.report import build_report, read_report, write_report  # noqa: E402

_ex01 = __import__("01_load_trajectory")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trajectory", default=str(_ex01.DEFAULT))
    ap.add_argument("--synthetic", action="store_true")
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--out", default="runs/examples")
    ap.add_argument(
        "--quick", action="store_true", help="short settings: no model comparison, no bootstrap"
    )
    args = ap.parse_args(argv)
    path = _ex01.trajectory_path(args)
    report = build_report(path, compare=not args.quick, bootstrap=0 if args.quick else 200, rng=1)
    md = write_report(report, Path(args.out) / "report", html=True)
    print(report.summary())
    d = read_report(md.parent)  # the JSON as a consumer sees it (docs/report-json.md)
    ok = [t["name"] for t in d["tests"] if t["status"] == "ok"]
    skipped = {t["name"]: t["reason"] for t in d["tests"] if t["status"] != "ok"}
    print(f"{len(ok)} tests ran: {', '.join(ok)}")
    for name, why in skipped.items():
        print(f"  skipped {name}: {why}")
    print(f"report: {md}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

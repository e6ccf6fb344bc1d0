"""Stress-force-fabric along a trajectory: anisotropies and the q/p relation per state.

    python examples/fabric_along_path.py data/quick-isobaric.gsd \
        --out docs/data/fabric/quick-isobaric.json

Writes one row per state (q/p measured, the four anisotropies along the stress axis with
their block-bootstrap intervals, (a_c + a_n + a_t)/2 and its relative error, the weak
network's shares); refuses to overwrite without --force. docs/fabric.md quotes the file.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import forcenet
from forcenet.network.fabric import fabric_anisotropy, partial_stresses


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--out", required=True)
    ap.add_argument("--bootstrap", type=int, default=400)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--force", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if out.exists() and not args.force:
        print(f"error: {out} exists; pass --force to replace it", file=sys.stderr)
        return 2
    rows = []
    with forcenet.open(args.file) as traj:
        for k, s in enumerate(traj):
            fab = fabric_anisotropy(s, n_boot=args.bootstrap, rng=args.seed)
            part = partial_stresses(s) if fab.tested else None
            rows.append(
                {
                    "frame": k,
                    "stage": s.metadata.get("stage"),
                    "pressure": s.pressure,
                    "fabric": fab.to_dict(),
                    "partial_stresses": part.to_dict() if part else None,
                }
            )
            print(f"frame {k}: q/p {fab.q_over_p:.4f}, predicted {fab.q_over_p_predicted:.4f}")
    doc = {
        "command": "python examples/fabric_along_path.py "
        + " ".join(argv if argv is not None else sys.argv[1:]),
        "file": str(args.file),
        "digest": forcenet.io.trajectory_digest(args.file),
        "states": rows,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    os.replace(tmp, out)  # never a half-written result file
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

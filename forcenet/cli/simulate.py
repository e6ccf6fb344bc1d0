"""``forcenet simulate``: run a preset of the DEM engine into a GSD trajectory.

Example::

    forcenet simulate --preset quick-hydrostatic --seed 1 --out run.gsd
    forcenet simulate --preset paper-isobaric --seed 2 --out iso.gsd --threads 2 \\
        --set mu=0.4 --set unbalanced_ratio=1e-6 --resume

``sims`` (and numba) are imported only when the command runs.
"""

from __future__ import annotations

import json
import os

from forcenet.cli._common import warn_threads
from forcenet.errors import InputError


def _parse_set(items) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set expects KEY=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        k = k.strip()
        if not k:
            raise InputError(f"--set expects KEY=VALUE, got {item!r}")
        out[k] = v
    return out


def _run(args) -> int:
    from sims.presets import PRESETS, run_preset

    if args.list:
        for name, cfg in PRESETS.items():
            print(f"{name}: N={cfg['n']}, protocol={cfg['protocol']}")
        return 0
    if getattr(args, "from_", None):
        return _run_from(args)
    if not args.preset or not args.out:
        raise InputError("--preset and --out are required (or use --list)")
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    if args.threads < 1:
        raise InputError(f"--threads must be >= 1, got {args.threads}")
    if args.n is not None and args.n < 2:
        raise InputError(f"--n must be >= 2 particles, got {args.n}")
    if args.resume and args.force:
        raise InputError("give either --resume (continue OUT) or --force (replace OUT), not both")
    warn_threads(args.threads)
    res = run_preset(
        args.preset,
        seed=args.seed,
        out=args.out,
        n=args.n,
        threads=args.threads,
        resume=args.resume,
        force=args.force,
        overrides={**_parse_set(args.set), **({"engine": args.engine} if args.engine else {})},
        progress=not args.no_progress,
        prep_cache=args.prep_cache,
    )
    if res.get("complete"):
        print(f"{res['out']} is complete ({res['frames']} frames); nothing to resume")
        return 0
    prep = res["preparation"]
    print(f"wrote {res['frames']} frames to {res['out']}")
    if prep.get("note"):
        print(f"note: {prep['note']}")
    if args.json:
        print(json.dumps({"frames": res["frames"], "out": res["out"], "preparation": prep}))
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="run a DEM preset into a GSD trajectory",
        description="Run a preset of the forcenet DEM engine.",
    )
    p.add_argument(
        "--preset",
        help="paper-hydrostatic, paper-isobaric, quick-hydrostatic, quick-isobaric (see --list)",
    )
    p.add_argument(
        "--engine",
        choices=["dem", "pymunk"],
        default=None,
        help="dem (periodic elastic DEM, default) or pymunk (rigid discs, four walls)",
    )
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--out", help="output trajectory (.gsd)")
    p.add_argument("--n", type=int, default=None, help="number of particles")
    p.add_argument("--threads", type=int, default=1, help="numba threads (default 1)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted OUT from its checkpoint (OUT.ckpt.npz; with --from "
        ".OUT.partial.gsd.ckpt.npz); a complete OUT: say so and exit 0",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace an existing OUT (the old file stays until the new run is complete)",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="parameter override, e.g. mu=0.4 (repeatable)",
    )
    p.add_argument(
        "--prep-cache",
        metavar="DIR",
        default=None,
        help="reuse (or store) the prepared packing in DIR, keyed by a hash of the "
        "preparation parameters and the seed",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument("--list", action="store_true", help="list the presets and exit")
    p.add_argument(
        "--from",
        dest="from_",
        metavar="FILE[:FRAME]",
        help="continue a static packing from a trajectory (default: its last frame; "
        "e.g. one written by `forcenet convert --from yade`) instead of a preset",
    )
    p.add_argument(
        "--path",
        metavar="SPEC",
        help="stress path for --from: isobaric:DSIGMA[:N] (the paper's d sigma_y = "
        "-d sigma_x), hydrostatic:P1,P2,..., increment:DSXX,DSYY[:N] or file:PATH (N/m; "
        "see sims.continuation)",
    )
    p.add_argument(
        "--shear",
        choices=("strain", "stress"),
        default="strain",
        help="with --from: hold the cell's shear strain (default, as YADE's "
        "PeriTriaxController) or the measured sigma_xy",
    )
    p.set_defaults(func=_run)


def _run_from(args) -> int:
    """``--from FILE[:FRAME] --path SPEC``: relax the packing at its stress, run the path."""
    from forcenet.io.gsd import read_snapshot
    from sims.base import Equilibrium
    from sims.continuation import continue_into, parse_path

    if args.preset:
        raise InputError("--from and --preset exclude each other")
    if not args.path or not args.out:
        raise InputError("--from needs --path SPEC and --out OUT.gsd")
    if args.resume and args.force:
        raise InputError("give either --resume (continue OUT) or --force (replace OUT), not both")
    src, frame = args.from_, -1
    head, sep, tail = src.rpartition(":")
    if sep and head and tail.lstrip("-").isdigit():
        src, frame = head, int(tail)
    snap = read_snapshot(src, frame)
    sets = {k: float(v) for k, v in _parse_set(args.set).items()}
    crit_keys = {"unbalanced_ratio", "stress_tolerance", "min_steps", "max_steps"}
    crit = {k: (int(v) if k.endswith("steps") else v) for k, v in sets.items() if k in crit_keys}
    params = {k: v for k, v in sets.items() if k not in crit_keys}
    states = parse_path(args.path, snap.stress, shear=args.shear)
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=len(states) + 1, desc="states", unit="state")

    def progress(k, st, d):
        if bar is not None:
            bar.n = k
            bar.set_postfix(unbalanced=f"{d['unbalanced_ratio']:.2e}", refresh=True)

    key = {
        "from": os.path.abspath(src),
        "frame": frame,
        "path": args.path,
        "shear": args.shear,
        "set": sets,
    }
    res = continue_into(
        args.out,
        snap,
        states,
        run_key=key,
        params=params or None,
        criterion=Equilibrium(**crit),
        threads=args.threads,
        shear=args.shear,
        metadata={"path": args.path, "continued_file": src, "continued_frame": frame},
        progress=progress,
        resume=args.resume,
        force=args.force,
    )
    if bar is not None:
        bar.n = len(states) + 1
        bar.close()
    if res["complete"]:
        print(f"{args.out} is complete ({res['frames']} frames); nothing to resume")
    else:
        again = f", resumed at state {res['resumed_at']}" if res["resumed_at"] else ""
        print(f"wrote {res['frames']} frames to {args.out} (start + {len(states)} state(s){again})")
    if args.json:
        print(json.dumps({"frames": res["frames"], "out": args.out}))
    return 0

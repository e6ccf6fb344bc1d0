"""``forcenet analyze network FILE``: mesoscale network measures of one frame or a path.

Communities with the geographical null model (Leiden, ``--gamma``), 3-/4-cycles and
faces, rigid clusters (pebble game), persistence of the force-filtered network; with
``--path`` every measure along the trajectory, with the distances between the
persistence diagrams of consecutive frames and (``--shuffles``) the force-shuffled
null.
"""

from __future__ import annotations

from forcenet.cli._common import (
    add_force,
    add_json,
    check_frame_values,
    check_outputs,
    check_seed,
    frame_index,
    to_stdout,
    write_json,
)
from forcenet.errors import InputError


def register_analyze(subparsers) -> None:
    """Add the ``analyze network`` command and its options to the command-line parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet analyze``; gains ``network``, whose
        ``func`` default is :func:`run`.
    """
    p = subparsers.add_parser(
        "network",
        help="mesoscale network measures: communities, cycles, rigid clusters, persistence",
        description="Geographical-null-model communities, 3-/4-cycles and faces, rigid "
        "clusters by the pebble game and persistent homology of the force-filtered "
        "contact network, of one frame or (--path) of every frame.",
    )
    p.add_argument("file", help="trajectory file (.gsd)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--frame", type=int, default=-1, metavar="K", help="frame index (-1: last)")
    g.add_argument("--path", action="store_true", help="every frame of the trajectory")
    p.add_argument("--gamma", type=float, default=1.0, help="community resolution, > 0 (1)")
    p.add_argument(
        "--shuffles",
        type=int,
        default=0,
        metavar="S",
        help="force-shuffled null networks per frame (0: none)",
    )
    p.add_argument(
        "--wasserstein",
        action="store_true",
        help="with --path: also the Wasserstein-1 distance between consecutive beta_1 "
        "diagrams (slow at N = 5000)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the optimiser and shuffles (0)")
    add_json(p)
    add_force(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``forcenet analyze network`` on parsed options.

    Parameters
    ----------
    args : argparse.Namespace
        The options of the parser :func:`register_analyze` defines.

    Returns
    -------
    int
        The exit status, 0 on success (:func:`forcenet.cli.main` turns errors into 2).

    Raises
    ------
    forcenet.errors.InputError
        When an option value is out of its range (one line naming the option).
    """
    import forcenet
    from forcenet.network import series

    if not (args.gamma > 0):
        raise InputError(f"--gamma must be > 0, got {args.gamma!r}")
    if args.shuffles < 0:
        raise InputError(f"--shuffles must be >= 0, got {args.shuffles}")
    check_seed(args.seed)
    check_outputs(args, [args.file], "json")
    with forcenet.open(args.file) as traj:
        n = len(traj)
        if args.path:
            for k in range(n):
                check_frame_values(args.file, k, traj[k])
            res = series.network_series(
                traj,
                gamma=args.gamma,
                n_shuffles=args.shuffles,
                wasserstein=args.wasserstein,
                rng=args.seed,
                progress=True,
            )
            print(f"{args.file}: {n} frames")
            print(res.summary())
            out = {"file": str(args.file), **res.to_dict()}
        else:
            k = frame_index(args.frame, n)
            snap = traj[k]
            check_frame_values(args.file, k, snap)  # before any sum can overflow
            m = series.mesoscale_measures(snap, gamma=args.gamma, rng=args.seed)
            ph = m.pop("_diagrams")
            _refuse_overflow(args.file, k, m)
            print(f"{args.file}: frame {k} (step {snap.step}, p = {snap.pressure:.5g} N/m)")
            for key in series.MESOSCALE_KEYS:
                v = m[key]
                if isinstance(v, float) and v != v:
                    print(f"  {key}: nan (undefined for this frame)")
                else:
                    print(f"  {key}: {v:.5g}" if isinstance(v, float) else f"  {key}: {v}")
            out = {
                "file": str(args.file),
                "frame": k,
                "step": int(snap.step),
                **m,
                "persistence": ph.to_dict(),
            }
            if args.shuffles:
                out["shuffled"] = series.shuffled_measures(
                    snap, gamma=args.gamma, n_shuffles=args.shuffles, rng=args.seed
                )
                print(
                    "  force-shuffled null: "
                    + ", ".join(f"{a} {b:.4g}" for a, b in out["shuffled"].items())
                )
    if args.json:
        write_json(args.json, out, indent=2, allow_nan=False)
        if not to_stdout(args.json):
            print(f"wrote {args.json}")
    return 0


def _refuse_overflow(file, k: int, measures: dict) -> None:
    """InputError naming the first infinite measure (never printed as ``inf``)."""
    import math

    for key, v in measures.items():
        if isinstance(v, float) and math.isinf(v):
            raise InputError(
                f"{file}: frame {k}: {key} = {v} (the frame's forces or lengths overflow "
                "float64 in this measure); expected finite values"
            )

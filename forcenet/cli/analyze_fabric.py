"""``forcenet analyze fabric FILE``: stress-force-fabric anisotropies of one frame.

Prints the Rothenburg-Bathurst anisotropies of contact normals, normal and tangential
forces and branch lengths (:func:`forcenet.network.fabric_anisotropy`), the check of
``q/p = (a_c + a_n + a_t)/2`` with its block-bootstrap interval, and the share of the
stress carried by the weak contacts (:func:`forcenet.network.partial_stresses`);
optionally writes JSON and the rose diagrams.
"""

from __future__ import annotations

from forcenet.cli._common import (
    add_force,
    add_json,
    check_outputs,
    check_seed,
    frame_index,
    save_figure,
    to_stdout,
    write_json,
)
from forcenet.errors import InputError


def register_analyze(subparsers) -> None:
    """Add the ``analyze fabric`` command and its options to the command-line parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet analyze``; gains ``fabric``, whose
        ``func`` default is :func:`run`.
    """
    p = subparsers.add_parser(
        "fabric",
        help="stress-force-fabric of one frame: anisotropies a_c, a_n, a_t, a_l; weak/strong",
        description="Rothenburg-Bathurst anisotropies of one frame (tensor estimates), the "
        "stress-force-fabric relation q/p = (a_c + a_n + a_t)/2 with a spatial "
        "block-bootstrap interval, and Radjai's weak / strong partial stresses.",
    )
    p.add_argument("file", help="trajectory file (.gsd)")
    p.add_argument("--frame", type=int, default=-1, metavar="K", help="frame index (-1: last)")
    p.add_argument(
        "--bootstrap", type=int, default=400, metavar="B", help="block-bootstrap replicates (400)"
    )
    p.add_argument(
        "--blocks", type=int, default=8, metavar="G", help="bootstrap grid: G x G cells (8)"
    )
    p.add_argument("--alpha", type=float, default=0.05, help="1 - confidence level (0.05)")
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap (0)")
    add_json(p)
    p.add_argument("--plot", metavar="PNG", help="write the rose diagrams to PNG")
    add_force(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``forcenet analyze fabric`` on parsed options.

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
    from forcenet.network import fabric

    if args.bootstrap < 50:
        raise InputError(f"--bootstrap must be >= 50 replicates, got {args.bootstrap}")
    if args.blocks < 2:
        raise InputError(f"--blocks must be >= 2, got {args.blocks}")
    if not 0 < args.alpha < 1:
        raise InputError(f"--alpha must lie in (0, 1), got {args.alpha!r}")
    check_seed(args.seed)
    check_outputs(args, [args.file], "json", "plot")  # before any computation
    with forcenet.open(args.file) as traj:
        k = frame_index(args.frame, len(traj), args.file)
        snap = traj[k]
    fab = fabric.fabric_anisotropy(
        snap, alpha=args.alpha, n_boot=args.bootstrap, blocks=args.blocks, rng=args.seed
    )
    part = fabric.partial_stresses(snap) if fab.tested else None
    print(
        f"{args.file}: frame {k} (step {snap.step}, p = {snap.pressure:.5g} N/m, "
        f"q/p = {snap.deviator_ratio:.4f})"
    )
    print(fab.summary())
    print(part.summary() if part else "weak/strong split of q: q/p < 0.01, not computed")
    if args.json:
        out = {
            "file": str(args.file),
            "frame": k,
            "step": int(snap.step),
            "pressure": float(snap.pressure),
            "fabric": fab.to_dict(),
            "partial_stresses": part.to_dict() if part else None,
        }
        write_json(args.json, out, indent=2, allow_nan=False)
        if not to_stdout(args.json):
            print(f"wrote {args.json}")
    if args.plot:
        from forcenet.plot.fabric import rose_diagrams

        save_figure(rose_diagrams(snap, fab), args.plot)
        print(f"wrote {args.plot}")
    return 0

"""``forcenet reproduce --preset quick|paper --out DIR``: simulate, report, compare."""

from __future__ import annotations

from forcenet.cli._common import add_progress


def register(subparsers) -> None:
    """Add the ``reproduce`` command and its options to the command-line parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet``'s commands
        (:func:`forcenet.cli.build_parser`); gains ``reproduce``, whose ``func`` default
        is :func:`run`.
    """
    p = subparsers.add_parser(
        "reproduce",
        help="simulate the paper's hydrostatic and isobaric paths, report, compare claims",
        description="Run the {preset}-hydrostatic and {preset}-isobaric simulations, then the "
        "report on both, and print each claim of the paper next to our number with its 95% "
        "CI. With --seeds, one reproduction per seed and each claim pooled over the seeds "
        "(random effects). Rerunning skips finished stages (finished trajectories, an "
        "up-to-date report) and continues an interrupted simulation from its checkpoint.",
    )
    p.add_argument(
        "--preset",
        choices=("quick", "paper"),
        default="quick",
        help="quick: N = 1000, a few minutes; paper: N = 5000 as in the paper",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--seed", type=int, default=None, help="simulation seed (default 1)")
    g.add_argument(
        "--seeds",
        default=None,
        help="several seeds, e.g. 1-8 or 1,2,5: one reproduction per seed in DIR/seed-K, "
        "then every claim pooled over the seeds (DIR/claims.md, DIR/claims.json)",
    )
    p.add_argument("--threads", type=int, default=None, help="engine threads")
    p.add_argument("--html", action="store_true", help="also write report.html")
    p.add_argument("--force", action="store_true", help="redo every stage")
    add_progress(p, quiet="nothing more (the claims table and the report's path still print)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``forcenet reproduce`` on parsed options.

    Parameters
    ----------
    args : argparse.Namespace
        The options of the parser :func:`register` defines.

    Returns
    -------
    int
        The exit status, 0 on success (:func:`forcenet.cli.main` turns errors into 2).

    Raises
    ------
    forcenet.errors.InputError
        When an option value is out of its range (one line naming the option).
    """
    from forcenet.cli._common import check_out_dir
    from forcenet.errors import InputError
    from forcenet.workflows.reproduce import reproduce

    if args.seed is None:
        args.seed = 1
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    if args.threads is not None and args.threads < 1:
        raise InputError(f"--threads must be >= 1, got {args.threads}")
    out = check_out_dir(args.out)  # a file, a read-only directory: refused up front
    if args.seeds is not None:
        from forcenet.cli._common import parse_seeds
        from forcenet.workflows.seed_pooling import reproduce_seeds

        seeds = parse_seeds(args.seeds)
        if len(seeds) < 2:
            raise InputError(f"--seeds {args.seeds!r} gives 1 seed; pooling needs at least 2")
        reproduce_seeds(
            args.preset,
            out,
            seeds,
            html=args.html,
            progress=not args.no_progress,
            force=args.force,
            threads=args.threads,
        )
        return 0
    reproduce(
        args.preset,
        out,
        seed=args.seed,
        html=args.html,
        progress=not args.no_progress,
        force=args.force,
        threads=args.threads,
    )
    return 0

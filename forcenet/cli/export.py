"""``forcenet export FILE --frame K --out DIR``: one frame as CSV tables."""

from __future__ import annotations

import os


def register(subparsers) -> None:
    """Add the ``export`` command and its options to the command-line parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet``'s commands
        (:func:`forcenet.cli.build_parser`); gains ``export``, whose ``func`` default
        is :func:`run`.
    """
    p = subparsers.add_parser(
        "export",
        help="write one frame of a trajectory as particles.csv, contacts.csv, frame.json",
        description="Write frame K of a forcenet GSD trajectory to DIR as particles.csv, "
        "contacts.csv and frame.json (the layout forcenet.io.csv.read_csv reads back "
        "exactly). DIR is created complete or not at all.",
    )
    p.add_argument("file", help="trajectory file (.gsd)")
    p.add_argument(
        "--frame",
        type=int,
        default=-1,
        metavar="K",
        help="frame index, negative counts from the end (default -1, the last)",
    )
    dest = p.add_mutually_exclusive_group(required=True)
    dest.add_argument("--out", metavar="DIR", help="output directory")
    dest.add_argument(
        "--csv", metavar="DIR", help="deprecated spelling of --out DIR (still accepted)"
    )
    p.add_argument("--force", action="store_true", help="overwrite files in an existing DIR")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``forcenet export`` on parsed options.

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
    forcenet.errors.OutputExistsError
        When the ``--csv`` directory exists, is not empty and ``--force`` is not given.
    forcenet.errors.WriteError
        When the ``--csv`` directory cannot be written.
    """
    from forcenet._safeio import OutputLock, check_output, display
    from forcenet.cli._common import deprecated
    from forcenet.errors import OutputExistsError, WriteError
    from forcenet.io.csv import write_csv

    if args.csv is not None:  # the old spelling (argparse refuses both at once)
        deprecated("--csv DIR", "--out DIR")
        args.out, opt = args.csv, "--csv"
    else:
        opt = "--out"
    args.csv = args.out
    # the output first: nothing is read, computed or written for a bad --out
    csv_dir = check_output(args.csv, inputs=[args.file], kind="dir", option=opt)
    if os.path.isdir(csv_dir) and os.listdir(csv_dir) and not args.force:
        raise OutputExistsError(
            f"{opt} {display(csv_dir)}: exists and is not empty (use --force to overwrite "
            "the CSV files in it)"
        )
    snap, n = _read_frame(args)
    with OutputLock(args.csv):  # one writer per output: <DIR>.lock beside DIR
        try:
            write_csv(snap, args.csv, overwrite=args.force)
        except WriteError as exc:
            raise WriteError(f"{opt} {display(csv_dir)}: {exc}") from None
    k = args.frame % n
    print(
        f"wrote frame {k} (step {snap.step}, N={snap.n_particles}, "
        f"contacts={len(snap.contacts)}) to {os.path.join(args.csv.rstrip(os.sep), '')}"
    )
    return 0


def _read_frame(args):
    """Frame ``--frame`` of the trajectory and the number of frames."""
    from forcenet.errors import InputError
    from forcenet.io.gsd import Trajectory

    with Trajectory(args.file) as t:
        n = len(t)
        if not -n <= args.frame < n:
            raise InputError(
                f"--frame {args.frame} out of range: {args.file} has {n} frame(s) "
                f"(valid {-n}..{n - 1})"
                if n
                else f"{args.file} holds no frames"
            )
        return t[args.frame], n

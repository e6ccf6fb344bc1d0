"""``forcenet analyze tails FILE``: fit and compare force-distribution tails of one frame.

Takes the contact-force magnitudes of frame ``--frame`` (default the last), drops
zero forces, analyses ``f/<f>`` (or raw f with ``--raw``) with every family of
:mod:`forcenet.tails` above xmin (``--xmin`` in units of ``<f>``, or the minimum-KS
scan), prints the fits, the likelihood-ratio tests and the weak-force exponent, and
optionally writes JSON and the CCDF / P(f/<f>) figure.
"""

from __future__ import annotations

from forcenet import _json
from forcenet.cli._common import (
    add_force,
    add_json,
    add_which,
    check_outputs,
    check_seed,
    frame_index,
    save_figure,
    to_stdout,
    write_json,
)
from forcenet.errors import InputError


def register_analyze(subparsers) -> None:
    """Add the ``analyze tails`` command and its options to the command-line parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet analyze``; gains ``tails``, whose
        ``func`` default is :func:`run`.
    """
    p = subparsers.add_parser(
        "tails",
        help="force-distribution tails of one frame: six families, LR tests, bootstrap GoF",
        description="Maximum-likelihood fits of exponential, power-law, truncated "
        "power-law, lognormal, stretched-exponential and Gaussian tails to the contact "
        "forces of one frame above xmin, Vuong / nested likelihood-ratio tests, the CSN "
        "bootstrap goodness-of-fit test and the weak-force exponent.",
    )
    p.add_argument("file", help="trajectory file (.gsd)")
    p.add_argument("--frame", type=int, default=-1, metavar="K", help="frame index (-1: last)")
    p.add_argument(
        "--xmin",
        default="ks",
        metavar="X",
        help="threshold in units of <f> (raw units with --raw), or 'ks' for the "
        "minimum-KS scan (default)",
    )
    p.add_argument(
        "--scan-family",
        choices=("power_law", "exponential"),
        default="power_law",
        help="family fitted at each xmin candidate of the scan (power_law)",
    )
    p.add_argument("--raw", action="store_true", help="analyse f in N instead of f/<f>")
    add_which(p, "the force distribution")
    p.add_argument(
        "--bootstrap",
        type=int,
        default=0,
        metavar="B",
        help="resamples of the bootstrap goodness-of-fit test of the best family (0: skip)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap (0)")
    add_json(p)
    p.add_argument("--plot", metavar="PNG", help="write the three-panel tail figure to PNG")
    add_force(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``forcenet analyze tails`` on parsed options.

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
    import contextlib

    from forcenet._safeio import OutputLock

    if args.bootstrap < 0:
        raise InputError(f"--bootstrap must be >= 0 resamples, got {args.bootstrap}")
    check_seed(args.seed)
    check_outputs(args, [args.file], "json", "plot")  # before any computation
    # one writer per output for the whole run; the outputs are checked again under the
    # locks, so of two runs to one --json without --force exactly one writes it
    with contextlib.ExitStack() as locks:
        for opt in ("json", "plot"):
            if getattr(args, opt, None):
                locks.enter_context(OutputLock(getattr(args, opt)))
        check_outputs(args, [args.file], "json", "plot")
        return _analyse(args)


def _analyse(args) -> int:
    """Fit, print and write the outputs (which are checked and locked)."""
    import forcenet
    from forcenet import tails

    if args.xmin == "ks":
        xmin = "ks"
    else:
        try:
            xmin = float(args.xmin)
        except ValueError:
            raise InputError(f"--xmin must be a number or 'ks', got {args.xmin!r}") from None
        if not (xmin == xmin and abs(xmin) != float("inf") and xmin > 0):
            raise InputError(f"--xmin must be a finite number > 0 or 'ks', got {args.xmin!r}")
    with forcenet.open(args.file) as traj:
        k = frame_index(args.frame, len(traj))
        snap = traj[k]
    f = snap.contacts.magnitude("normal" if args.normal_only else "total")
    res = tails.analyze_tails(
        f,
        xmin=xmin,
        normalise=not args.raw,
        scan_family=args.scan_family,
        n_boot=args.bootstrap,
        rng=args.seed,
    )
    print(
        f"{args.file}: frame {k} (step {snap.step}, p = {snap.pressure:.5g} N/m), {len(f)} contacts"
    )
    print(res.summary())
    if args.json:
        out = {
            "file": str(args.file),
            "frame": k,
            "step": int(snap.step),
            "pressure": float(snap.pressure),
            **res.to_dict(),
        }
        write_json(args.json, out, indent=2, default=_json.default, allow_nan=False)
        if not to_stdout(args.json):
            print(f"wrote {args.json}")
    if args.plot:
        from forcenet import plot

        save_figure(plot.tails_figure(res), args.plot)
        print(f"wrote {args.plot}")
    return 0

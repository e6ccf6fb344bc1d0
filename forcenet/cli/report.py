"""``forcenet report TRAJ --out DIR [--html]``: statistical test report of a trajectory."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from forcenet.cli._common import add_progress

#: The report's own file names, known before anything is computed (figures are added
#: once the report is built; a directory report adds the pooled ``ensemble.*``).
REPORT_NAMES = ("report.md", "report.json")


def register(subparsers) -> None:
    """Add the ``report`` command and its options to the command-line parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet``'s commands
        (:func:`forcenet.cli.build_parser`); gains ``report``, whose ``func`` default
        is :func:`run`.
    """
    p = subparsers.add_parser(
        "report",
        help="run every applicable test on a trajectory; write report.md/json and figures",
        description="Gather every test that applies to the trajectory (growth Eq. 4/5/6, "
        "growth kernel, force tails, preferential attachment, model comparison, network "
        "summary) into DIR/report.md, DIR/report.json and DIR/*.png. Given a directory, "
        "reports on every *.gsd file in it together and pools the tests they share "
        "(random effects, forest plots) into DIR/ensemble.md and DIR/ensemble.json.",
    )
    p.add_argument("trajectory", help="trajectory file (.gsd), or a directory of them")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--html", action="store_true", help="also write report.html, figures inline")
    p.add_argument(
        "--ref-p",
        type=float,
        default=None,
        metavar="P",
        help="reference pressure in N/m for the hydrostatic tests (default 200, "
        "the paper's 0.2 kN/m, nearest state); a given P more than 5%% from every "
        "frame's pressure is refused, as by `analyze growth --ref-p`",
    )
    p.add_argument(
        "--bootstrap",
        type=int,
        default=0,
        metavar="B",
        help="bootstrap resamples of the tail goodness-of-fit (default 0: none)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of randomised analyses (>= 0)")
    p.add_argument(
        "--which",
        choices=("total", "normal"),
        default="total",
        help="force magnitude used by the growth tests (default total |f|)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument(
        "--no-compare", action="store_true", help="skip the model comparison (the slowest part)"
    )
    p.add_argument(
        "--mesoscale",
        action="store_true",
        help="add the mesoscale network measures (communities, cycles, rigid clusters, "
        "persistence; docs/network-mesoscale.md)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    add_progress(p)
    p.add_argument(
        "--force", action="store_true", help="replace a report already in DIR (in one step)"
    )
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``forcenet report`` on parsed options.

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
    forcenet.errors.FileFormatError
        When the trajectory does not exist, or a directory holds no ``*.gsd`` file.
    forcenet.errors.InputError
        When an option value is out of its range (one line naming the option).
    forcenet.errors.OutputExistsError
        When the output directory already holds a report and ``--force`` is not given.
    forcenet.errors.LockedError
        When another forcenet run is writing the output directory.
    """
    from forcenet._safeio import OutputLock, StagedDir, check_output
    from forcenet.cli._common import check_seed
    from forcenet.errors import FileFormatError, InputError, LockedError, OutputExistsError
    from forcenet.report import build_report, write_report

    src = Path(args.trajectory)
    if not src.exists():
        raise FileFormatError(f"trajectory {str(src)!r} does not exist")
    if src.is_dir() and not any(src.glob("*.gsd")):  # bad input before output checks
        raise FileFormatError(f"directory {str(src)!r} holds no *.gsd trajectory")
    if args.bootstrap < 0:
        raise InputError(f"--bootstrap must be >= 0 resamples, got {args.bootstrap}")
    check_seed(args.seed)
    ref_p = 200.0 if args.ref_p is None else _check_ref_p(src, args.ref_p)
    out = Path(check_output(args.out, inputs=[src], kind="dir", option="--out"))
    StagedDir.check(out)  # a planted .current / .sets link: refused before the computation
    if (out / "report.json").exists() and not args.force:
        raise OutputExistsError(
            f"{out}: already holds a report (report.json); use --force to replace it"
        )
    names = [*REPORT_NAMES, *(["report.html"] if args.html else [])]
    if src.is_dir():
        names += ["ensemble.md", "ensemble.json"]
    _refuse_replacing(out, names, args.force)
    holder = OutputLock.is_locked(out, "dir")
    if holder:  # fail before the computation, not after it
        raise LockedError(f"{out} is locked by {holder}; another forcenet run is writing it")
    rep = build_report(
        src,
        ref_p=ref_p,
        bootstrap=args.bootstrap,
        rng=args.seed,
        which=args.which,
        figures=not args.no_figures,
        compare=not args.no_compare,
        mesoscale=args.mesoscale,
        progress=not (args.quiet or args.no_progress),
    )
    write_pooled_files, pooled_files = None, {}
    groups = _configurations_of(src) if src.is_dir() and len(rep.runs) >= 2 else {}
    if len(groups) > 1:  # pooling would mix them: say so, write the per-run report only
        from forcenet.cli.ensemble import describe_configurations

        print(
            f"forcenet: note: {src}: not pooled: it holds {len(groups)} different "
            f"configurations ({describe_configurations(groups)}); `forcenet ensemble report "
            f"{src} --out DIR --split` pools each configuration on its own",
            file=sys.stderr,
        )
    elif src.is_dir() and len(rep.runs) >= 2:
        # several trajectories (e.g. an ensemble directory): pool every shared test, and
        # write the pooled files in the same staged set as the report
        from forcenet.pooling import pool_tests
        from forcenet.report.pooled import write_pooled

        pooled = pool_tests(rep.tests)
        if pooled:

            def write_pooled_files(stage):
                pooled_files.update(write_pooled(pooled, stage, figures=not args.no_figures))

    # the figures' names are known now: none may replace a file of the user's either
    figs = [name for name, _ in rep._figure_makers]
    if write_pooled_files is not None and not args.no_figures:
        names += [f"forest_{r.name}.png" for r in pooled]
    _refuse_replacing(out, [*names, *figs], args.force)
    md = write_report(rep, out, html=args.html, write_more=write_pooled_files)
    if not args.quiet:
        print(rep.summary())
    print(md)
    if pooled_files:
        print(out / Path(pooled_files["markdown"]).name)
    return 0


def _configurations_of(src: Path) -> dict:
    """The trajectories of directory ``src`` grouped by configuration (as `ensemble
    report` groups them: preset, N, overrides or recorded parameters)."""
    from forcenet.cli.ensemble import configurations

    return configurations(src, sorted(src.glob("*.gsd")))


def _refuse_replacing(out: Path, names, force: bool) -> None:
    """Refuse (without ``--force``) to replace any existing file the report would write.

    Only the report's own links (``DIR/<name>`` -> ``.current/<name>``, left e.g. by a
    killed run) are not the user's files.
    """
    from forcenet.errors import OutputExistsError

    if force or not out.is_dir():
        return
    for name in names:
        p = out / name
        if not os.path.lexists(p):
            continue
        try:
            if os.readlink(p) == os.path.join(".current", name):
                continue
        except OSError:
            pass
        raise OutputExistsError(
            f"{p}: already exists and the report would replace it (use --force to overwrite)"
        )


def _check_ref_p(src: Path, ref_p: float) -> float:
    """Refuse a ``--ref-p`` that is not near a frame's pressure of every trajectory
    (the check and tolerance of ``analyze growth --ref-p``), before anything is computed."""
    import numpy as np

    import forcenet
    from forcenet.cli._common import P_TOL, nearest_frame
    from forcenet.errors import InputError

    files = sorted(src.glob("*.gsd")) if src.is_dir() else [src]
    for f in files:
        with forcenet.open(f) as traj:
            pressures = np.array([s.pressure for s in traj])
        if pressures.size == 0:
            continue  # an empty trajectory: the report says so itself
        try:
            nearest_frame(pressures, ref_p, "--ref-p", P_TOL)
        except InputError as exc:
            msg = str(exc).replace("the trajectory's range", f"the range of {f}")
            if "the range of" not in msg:
                msg = f"{msg} in {f}"
            raise InputError(msg) from None
    return ref_p

"""``forcenet study run FILE --out DIR`` and ``forcenet study report DIR``."""

from __future__ import annotations

from pathlib import Path

from forcenet.cli._common import add_progress


def _run(args) -> int:
    from forcenet.cli._common import check_out_dir
    from forcenet.errors import InputError
    from forcenet.workflows.study import load_study, run_study

    if args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    if args.threads < 1:
        raise InputError(f"--threads must be >= 1, got {args.threads}")
    spec = load_study(args.file)  # every entry validated before anything starts
    out = check_out_dir(args.out)  # a file, a read-only directory: refused up front
    res = run_study(
        spec,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        threads=args.threads,
        progress=not args.no_progress,
        force=args.force,
        simulate=not args.tests_only,
    )
    print(
        f"study {spec.name}: {res['done']} members run, {res['skipped']} already finished, "
        f"{len(res['failed'])} failed, tests computed for {len(res['analysed'])}; "
        f"status in {Path(args.out) / 'run.json'}"
    )
    for r in res["members"]:
        if r["status"] == "failed":
            print(f"  failed: {r['name']}: {r['error']}")
    return 2 if res["failed"] else 0


def _report(args) -> int:
    from forcenet.workflows.study import report_study

    res = report_study(args.directory, figures=not args.no_figures)
    if not args.quiet:
        print(res["table"].summary())
    print(
        f"table: {res['csv']}, {res['json']}"
        + (f"; figure: {res['figure']}" if res["figure"] else "")
    )
    return 0


def register(subparsers) -> None:
    """Add the ``study`` command and its options to the command-line parser.

    Its actions are ``study run`` and ``study report``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet``'s commands
        (:func:`forcenet.cli.build_parser`); gains ``study``, each of whose actions
        has its runner as ``func`` default.
    """
    p = subparsers.add_parser(
        "study",
        help="run a parameter study from a TOML file; pool its tests per level",
        description="A study file names a preset, factors with levels, and seeds; every "
        "level x seed is one simulation, and the report pools each test over the seeds "
        "of a level (random effects).",
    )
    sub = p.add_subparsers(dest="study_command", metavar="ACTION")
    sub.required = True
    r = sub.add_parser("run", help="run (or resume) every member of a study file")
    r.add_argument("file", help="the TOML study file")
    r.add_argument("--out", required=True, metavar="DIR", help="study directory")
    r.add_argument(
        "--scheduler",
        default=None,
        help="dask.distributed scheduler address tcp://HOST:PORT (default: local)",
    )
    r.add_argument("--workers", type=int, default=1, help="members side by side locally")
    r.add_argument("--threads", type=int, default=1, help="engine threads per member")
    r.add_argument(
        "--force",
        action="store_true",
        help="take over a directory holding another study; recompute the tests",
    )
    r.add_argument(
        "--tests-only",
        action="store_true",
        help="simulate nothing; compute the tests of the members already finished",
    )
    add_progress(r)
    r.set_defaults(func=_run)
    q = sub.add_parser("report", help="pooled table (CSV, JSON) and figures of a study")
    q.add_argument("directory", help="a study directory")
    q.add_argument("--no-figures", action="store_true")
    add_progress(q, quiet="do not print the pooled table")
    q.set_defaults(func=_report)

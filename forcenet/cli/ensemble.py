"""``forcenet ensemble``: run many seeds / parameter sets, then pool their tests."""

from __future__ import annotations

import json
from pathlib import Path

from forcenet.cli._common import (
    add_json,
    add_progress,
    check_out_dir,
    check_outputs,
    check_preset,
    parse_seeds,
    write_json,
)
from forcenet.errors import InputError, OutputIsInputError


def _grid(items) -> dict:
    grid = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--grid must be KEY=V1,V2,..., got {item!r}")
        k, v = item.split("=", 1)
        k = k.strip()
        vals = [x.strip() for x in v.split(",") if x.strip()]
        if not k or not vals:
            raise InputError(f"--grid must be KEY=V1,V2,..., got {item!r}")
        if k in grid:
            raise InputError(f"--grid {item!r}: key {k!r} is given twice; list its values once")
        if len(set(vals)) != len(vals):
            dup = sorted({x for x in vals if vals.count(x) > 1})
            raise InputError(f"--grid {item!r} repeats value(s) {dup}")
        grid[k] = vals
    return grid


def _run(args) -> int:
    from forcenet.cli._common import warn_threads
    from sims.ensemble import check_members_dir, make_members, run_ensemble

    if args.timeout is not None and not (0 < args.timeout < float("inf")):
        raise InputError(f"--timeout must be a number of seconds > 0, got {args.timeout!r}")
    if args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    if args.threads < 1:
        raise InputError(f"--threads must be >= 1, got {args.threads}")
    if args.n is not None and args.n < 2:
        raise InputError(f"--n must be >= 2 particles, got {args.n}")
    check_preset(args.preset)
    seeds, grid = parse_seeds(args.seeds), _grid(args.grid)
    warn_threads(args.threads * args.workers)
    # every value, and the output directory, checked before anything is written
    members = make_members(args.preset, seeds, grid, n=args.n, threads=args.threads)
    out = check_out_dir(args.out)
    check_members_dir(members, out)  # another configuration's members, a report: refused
    summary = run_ensemble(
        members,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.no_progress,
        timeout=args.timeout,
    )
    busy = summary.get("busy", [])
    print(
        f"{summary['done']} done, {summary['skipped']} skipped (already finished), "
        f"{len(summary['failed'])} failed, {len(busy)} still running elsewhere; summary in "
        f"{Path(args.out) / 'ensemble.json'}"
    )
    mine = set(summary.get("this_run", [r["name"] for r in summary["members"]]))
    for r in summary["members"]:
        if r["name"] in mine and r["status"] in ("failed", "busy"):
            print(f"  {r['status']}: {r['name']}: {r['error']}")
    return 1 if summary["failed"] or busy else 0


#: Recorded parameters of a synthetic packing that follow from its realization (the
#: seed), not from its settings: left out when members are grouped by configuration.
_REALIZATION_PARAMS = ("stiffness",)


def _configurations(src: Path, paths) -> dict:
    """Member trajectories grouped by configuration (everything but the seed)."""
    import forcenet

    groups: dict = {}
    for p in paths:
        marker = p.with_name(p.name[: -len(".gsd")] + ".done.json")
        try:
            m = json.loads(marker.read_text())["member"]
            key = {"preset": m["preset"], "n": m.get("n"), "overrides": m.get("overrides") or {}}
        except (OSError, ValueError, KeyError, TypeError):
            with forcenet.open(p) as t:  # no marker: the frames' own metadata
                meta = t.metadata
            params = meta.get("params")
            if meta.get("engine") == "synthetic" and isinstance(params, dict):
                # a synthetic packing records the contact stiffness its own realization
                # gives (forcenet.io.synthetic): an outcome of the seed, not a setting
                params = {k: v for k, v in params.items() if k not in _REALIZATION_PARAMS}
            key = {"preset": meta.get("preset"), "n": meta.get("n_particles"), "params": params}
        tag = json.dumps(key, sort_keys=True, default=str)
        groups.setdefault(tag, []).append(p)
    return groups


def _describe(tag: str, others=()) -> str:
    """A configuration as text: preset, n, its overrides and the recorded parameters in
    which it differs from the configurations ``others`` (tags)."""
    key = json.loads(tag)
    bits = [f"preset {key.get('preset')}", f"n {key.get('n')}"]
    bits += [f"{k}={v}" for k, v in sorted((key.get("overrides") or {}).items())]
    params = key.get("params") if isinstance(key.get("params"), dict) else {}
    rest = [json.loads(t).get("params") for t in others if t != tag]
    rest = [r if isinstance(r, dict) else {} for r in rest]
    bits += [f"{k}={v}" for k, v in sorted(params.items()) if any(r.get(k) != v for r in rest)]
    return ", ".join(bits)


def describe_configurations(groups: dict) -> str:
    """``"<configuration>: <k> member(s); ..."`` of :func:`configurations` groups.

    Parameters
    ----------
    groups : dict
        JSON configuration tag -> list of trajectories, as :func:`configurations`
        returns.

    Returns
    -------
    str
        One ``"<configuration>: <k> member(s)"`` item per group, joined by ``"; "``;
        a configuration names its preset, N, overrides and the parameters in which it
        differs from the other groups.
    """
    return "; ".join(f"{_describe(t, groups)}: {len(g)} member(s)" for t, g in groups.items())


def configurations(src: Path, paths) -> dict:
    """Trajectories grouped by configuration (everything but the seed): the
    ``ensemble.done.json`` marker's member record, else the first frame's preset, N and
    parameters. Keys are JSON tags (:func:`describe_configurations`).

    Parameters
    ----------
    src : pathlib.Path
        The directory the trajectories were found in (unused by the grouping).
    paths : iterable of pathlib.Path
        The ``*.gsd`` trajectories to group.

    Returns
    -------
    dict
        JSON tag of a configuration -> list of its trajectories, in the order of
        ``paths``.
    """
    return _configurations(src, paths)


def _refuse_run_dir(out: Path) -> None:
    """Refuse a report directory that holds an ensemble run (its summary would be lost)."""
    from forcenet._safeio import display

    if not out.is_dir():
        return
    summary = out / "ensemble.json"
    run = next(out.glob("*.done.json"), None) is not None
    if not run and summary.is_file() and not summary.is_symlink():
        try:
            doc = json.loads(summary.read_text())
            run = isinstance(doc, dict) and "members" in doc and "pooled" not in doc
        except (OSError, ValueError):
            run = False
    if run:
        raise OutputIsInputError(
            f"--out {display(out)} is an ensemble run directory; the report's "
            "ensemble.json would replace the run's summary of its members: choose "
            f"another --out, e.g. {display(out.parent / (out.name + '-report'))}"
        )


def _report(args) -> int:
    from forcenet._safeio import StagedDir
    from forcenet.errors import OutputExistsError

    src = Path(args.directory)
    if not src.is_dir():
        raise InputError(f"{src} is not a directory of ensemble trajectories")
    # the report never goes into an ensemble run directory: its ensemble.json (the run's
    # record of every member) and the report's pooled ensemble.json would collide
    _refuse_run_dir(Path(args.out))
    out = check_out_dir(args.out, inputs=[src])
    check_outputs(args, [src], "json")  # --json PATH: refused up front like --out
    done = sorted(
        p.with_name(p.name.replace(".done.json", ".gsd")) for p in src.glob("*.done.json")
    )
    paths = [p for p in done if p.exists()] or sorted(src.glob("*.gsd"))
    if len(paths) < 2:
        raise InputError(f"{src} holds {len(paths)} finished trajectories; pooling needs >= 2")
    groups = _configurations(src, paths)
    if len(groups) > 1 and not args.split:
        desc = describe_configurations(groups)
        raise InputError(
            f"{src} holds {len(groups)} different configurations ({desc}); pooling mixes "
            "them: use --split to pool each configuration on its own"
        )
    created = [d for d in (out,) if not d.exists()]
    jobs = []
    for k, (tag, group) in enumerate(sorted(groups.items())):
        dest = out if len(groups) == 1 else out / f"config-{k + 1}"
        _refuse_run_dir(dest)
        if (dest / "report.json").exists() and not args.force:
            raise OutputExistsError(f"{dest}: already holds a report; use --force to replace it")
        StagedDir.check(dest)  # a planted .current / .sets link: refused before any work
        jobs.append((tag, group, dest))
        if not dest.exists():
            created.append(dest)
    try:
        _write_reports(jobs, args)
    except BaseException:
        _remove_if_empty(created)  # a failed run leaves no empty directory it made
        raise
    return 0


def _remove_if_empty(dirs) -> None:
    """Remove each directory that holds nothing but empty directories (deepest first)."""
    import os

    for d in sorted({Path(x) for x in dirs}, key=lambda p: len(p.parts), reverse=True):
        if not d.is_dir() or d.is_symlink():
            continue
        for root, subdirs, files in os.walk(d, topdown=False):
            if files:
                break
            for sd in subdirs:
                try:
                    (Path(root) / sd).rmdir()
                except OSError:
                    pass
        else:
            try:
                d.rmdir()
            except OSError:
                pass


def _write_reports(jobs, args) -> None:
    """Build, pool and write each configuration's report."""
    from forcenet.pooling import pool_tests
    from forcenet.report import build_report, write_report
    from forcenet.report.pooled import write_pooled

    written = {}
    for tag, group, dest in jobs:
        if len(group) < 2:
            print(f"{_describe(tag)}: only {len(group)} member, not pooled")
            continue
        report = build_report([str(p) for p in group], progress=not args.no_progress, figures=False)
        pooled = pool_tests(report.tests)
        files = {}
        write_report(
            report, dest, write_more=lambda d, p=pooled, f=files: f.update(write_pooled(p, d))
        )
        files = {
            k: (
                [str(dest / Path(x).name) for x in v]
                if isinstance(v, list)
                else str(dest / Path(v).name)
            )
            for k, v in files.items()
        }
        written[_describe(tag)] = files
        print(
            f"pooled {len(pooled)} tests over {len(group)} members ({_describe(tag)}): "
            f"{files['markdown']}"
        )
    if args.json:  # the files of one configuration, or {configuration: files} (--split)
        write_json(args.json, next(iter(written.values())) if len(written) == 1 else written)


def register(subparsers) -> None:
    """Add the ``ensemble`` command and its options to the command-line parser.

    Its actions are ``ensemble run`` and ``ensemble report``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``forcenet``'s commands
        (:func:`forcenet.cli.build_parser`); gains ``ensemble``, each of whose actions
        has its runner as ``func`` default.
    """
    p = subparsers.add_parser("ensemble", help="run an ensemble of simulations; pool its tests")
    sub = p.add_subparsers(dest="ensemble_command", metavar="ACTION")
    sub.required = True
    r = sub.add_parser("run", help="run presets over seeds x parameter grid")
    r.add_argument("--preset", required=True, help="a forcenet simulate preset")
    r.add_argument("--seeds", required=True, help="e.g. 1-8 or 1,2,5")
    r.add_argument(
        "--grid",
        action="append",
        metavar="KEY=V1,V2",
        help="parameter values to cross with the seeds (repeatable)",
    )
    r.add_argument("--n", type=int, default=None, help="particles per member")
    r.add_argument("--out", required=True, help="output directory")
    r.add_argument(
        "--scheduler",
        default=None,
        help="dask.distributed scheduler address tcp://HOST:PORT (default: local)",
    )
    r.add_argument("--workers", type=int, default=2, help="members side by side locally")
    r.add_argument("--threads", type=int, default=1, help="engine threads per member")
    r.add_argument("--timeout", type=float, default=None, help="wall-time limit per member, s")
    add_progress(r)
    r.set_defaults(func=_run)
    q = sub.add_parser("report", help="per-member report plus random-effects pooled tests")
    q.add_argument("directory", nargs="?", help="an ensemble output directory")
    q.add_argument(
        "--out",
        required=True,
        help="report directory; not an ensemble run directory (its ensemble.json is the "
        "run's record of its members), e.g. DIRECTORY-report",
    )
    add_json(q, "the written files (per configuration with --split)")
    q.add_argument(
        "--split",
        action="store_true",
        help="members of different configurations: one pooled report per configuration "
        "(OUT/config-K) instead of an error",
    )
    q.add_argument("--force", action="store_true", help="replace reports already in OUT")
    add_progress(q)
    q.set_defaults(func=_report, json_positional="directory")

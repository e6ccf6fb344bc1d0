"""Running a study: every (level, seed) member simulated, then its tests computed.

:func:`run_study` turns a :class:`~forcenet.workflows.study.spec.StudySpec` into
ensemble members of :mod:`sims.ensemble` and runs them with its machinery (each
member one ``forcenet simulate`` process; a local pool, or tasks on a
``dask.distributed`` scheduler), then computes each finished member's report tests
into ``members/<name>.tests.json``. Output directory::

    DIR/study.json            the validated study (and the file's text)
    DIR/members/<name>.gsd    one trajectory per member (+ .done.json, .log)
    DIR/members/<name>.tests.json
    DIR/prep-cache/           prepared packings shared by members (unless the study
                              names another ``prep_cache``)
    DIR/run.json              status, seconds and host of every member

Resuming: a rerun skips members whose trajectory is finished (done marker and frame
count) and whose tests are written, continues an interrupted member from its
checkpoint, and only computes the missing tests. Members that share every
preparation parameter and seed load one prepared packing from the cache
(:func:`sims.presets.preparation_key`), so factors that only change the loading
path cost one preparation per seed.

``sims`` is imported only inside the functions that run simulations.
"""

from __future__ import annotations

import json
from pathlib import Path

from forcenet._safeio import make_dirs
from forcenet.errors import InputError
from forcenet.workflows.study.spec import StudySpec

__all__ = ["run_study", "member_tests", "study_status"]


def _write_json(path: Path, obj) -> None:
    from forcenet._safeio import atomic_open

    with atomic_open(path) as fh:  # temporary file, fsync, rename: never half-written
        fh.write(json.dumps(obj, indent=2) + "\n")


def _override_text(v) -> str:
    """An override as ``forcenet simulate --set`` reads it back (JSON, or a bare string)."""
    return v if isinstance(v, str) else json.dumps(v)


def _claim_dir(spec: StudySpec, out: Path, force: bool) -> None:
    """Write ``study.json``, refusing a directory that holds a different study."""
    _check_claim(spec, out, force)
    make_dirs(out / "members")
    _write_json(out / "study.json", {**spec.to_dict(), "source": spec.source})


def _check_claim(spec: StudySpec, out: Path, force: bool) -> None:
    """Refuse (before any write) a directory that holds a different study."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a directory")
    sj = out / "study.json"
    if sj.exists():
        try:
            old = json.loads(sj.read_text())
        except (OSError, ValueError):
            old = {}
        old = old if isinstance(old, dict) else {}
        if old.get("fingerprint") != spec.fingerprint() and not force:
            raise InputError(
                f"{out} holds the study {old.get('name')!r} with other members "
                f"(fingerprint {old.get('fingerprint')} != {spec.fingerprint()}); use "
                "another --out or --force"
            )


def _ensemble_members(spec: StudySpec, out: Path, threads: int):
    from sims.ensemble import Member

    cache = Path(spec.prep_cache) if spec.prep_cache else out / "prep-cache"
    return [
        Member(
            m.name,
            spec.preset,
            m.seed,
            m.n,
            {k: _override_text(v) for k, v in m.overrides.items()},
            int(threads),
            str(cache.resolve()),
        )
        for m in spec.members()
    ]


def member_tests(spec: StudySpec, trajectory) -> list[dict]:
    """Every report test of one member trajectory, as ``report.json`` dicts.

    Parameters
    ----------
    spec : StudySpec
        Its ``report`` table sets the :class:`forcenet.report.ReportOptions`.
    trajectory : path
        A finished member's GSD file.

    Returns
    -------
    list of dict
    """
    from forcenet.report import build_report

    opts = {"attachment": False, "compare": False, "bootstrap": 0, **spec.report}
    rep = build_report(str(trajectory), figures=False, **opts)
    return [t.to_dict() for t in rep.tests]


def study_status(out) -> dict:
    """Which members of the study in ``out`` are finished (trajectory and tests).

    Parameters
    ----------
    out : str or path-like
        A :func:`run_study` output directory (holding ``study.json``); a member is
        finished when ``members/<name>.tests.json`` exists.

    Returns
    -------
    dict
        ``{"spec": StudySpec, "finished": [names], "missing": [names]}``.

    Raises
    ------
    InputError
        ``out`` holds no ``study.json``, or the study text stored in it is not a
        valid study (see :func:`~forcenet.workflows.study.spec.parse_study`).
    """
    from forcenet.workflows.study.spec import parse_study

    out = Path(out)
    sj = out / "study.json"
    if not sj.exists():
        raise InputError(f"{out} holds no study.json; run `forcenet study run FILE --out {out}`")
    spec = parse_study(json.loads(sj.read_text())["source"], source=str(sj))
    fin, miss = [], []
    for m in spec.members():
        ok = (out / "members" / f"{m.name}.tests.json").exists()
        (fin if ok else miss).append(m.name)
    return {"spec": spec, "finished": fin, "missing": miss}


def run_study(
    spec: StudySpec,
    out,
    *,
    scheduler=None,
    workers: int = 1,
    threads: int = 1,
    progress: bool = True,
    force: bool = False,
    simulate: bool = True,
) -> dict:
    """Run every missing member of a study, then compute its tests.

    Parameters
    ----------
    spec : StudySpec
    out : path
        Output directory (see the module docstring).
    scheduler : str or distributed.Client, optional
        A ``dask.distributed`` scheduler address (``tcp://HOST:PORT``) or client; the
        members run as its tasks. Default: a local pool of ``workers``.
    workers : int
        Members side by side locally.
    threads : int
        Engine threads per member.
    progress : bool
        tqdm bars over the members and over their analyses.
    force : bool
        Take over a directory that holds another study, and recompute the tests of
        finished members.
    simulate : bool
        False: run nothing, only compute the tests of the members already finished
        (e.g. a study stopped before its end, reported on what it has).

    Returns
    -------
    dict
        ``members`` (per-member status dicts), ``done``, ``skipped``, ``failed``
        (names), ``analysed`` (names whose tests were computed now); also written to
        ``out/run.json``.

    Raises
    ------
    InputError
        ``out`` holds a different study (without ``force``), bad ``workers``/``threads``.
    """
    from sims.ensemble import check_members_dir, run_ensemble

    if int(workers) < 1 or int(threads) < 1:
        raise InputError(f"workers and threads must be >= 1, got {workers!r}, {threads!r}")
    out = Path(out)
    _check_claim(spec, out, force)
    members = _ensemble_members(spec, out, threads)
    mdir = out / "members"
    if simulate:  # finished members of another configuration: refused before any write
        check_members_dir(members, mdir)
    _claim_dir(spec, out, force)
    if simulate:
        summary = run_ensemble(
            members,
            mdir,
            scheduler=scheduler,
            workers=int(workers),
            progress=progress,
            timeout=spec.timeout,
        )
    else:
        from sims.ensemble import is_finished

        summary = {"members": [], "done": 0, "skipped": 0, "failed": []}
        for m in members:
            ok = is_finished(m, mdir)
            summary["members"].append(
                {
                    "name": m.name,
                    "status": "skipped" if ok else "not run",
                    "frames": None,
                    "seconds": None,
                    "error": None,
                    "host": None,
                }
            )
            summary["skipped"] += ok
    # ensemble.json also lists members of earlier invocations (another study taken over
    # with force, a study file edited since): only this study's members count
    names = {m.name for m in members}
    summary["members"] = [r for r in summary["members"] if r.get("name") in names]
    todo = []
    for r in summary["members"]:
        tj = mdir / f"{r['name']}.tests.json"
        if r["status"] in ("done", "skipped") and (force or not tj.exists()):
            todo.append(r["name"])
    from forcenet._progress import progress_bar

    analysed = []
    for name in progress_bar(todo, desc="tests", unit="member", disable=not progress):
        tests = member_tests(spec, mdir / f"{name}.gsd")
        _write_json(mdir / f"{name}.tests.json", {"member": name, "tests": tests})
        analysed.append(name)
    res = {
        "study": spec.name,
        "members": [
            {k: r.get(k) for k in ("name", "status", "frames", "seconds", "error", "host")}
            for r in summary["members"]
        ],
        "done": summary["done"],
        "skipped": summary["skipped"],
        "failed": summary["failed"],
        "analysed": analysed,
    }
    _write_json(out / "run.json", res)
    return res

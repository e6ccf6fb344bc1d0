"""Ensembles: many seeds and parameter sets, locally or on a Dask cluster.

Every member is one ``forcenet simulate`` run in its own process, writing its own
trajectory ``<out>/<member>.gsd``. The same function, :func:`run_member`, runs a
member everywhere: in a local pool of worker threads (each starting one
``forcenet simulate`` subprocess, so a crash or a kill of one member never touches
another) or as a task on a ``dask.distributed`` cluster (``scheduler`` given).
Retries, placement and data locality on a cluster are Dask's.

A member is *finished* when ``<member>.done.json`` exists and its trajectory opens
with the number of frames recorded there; finished members are skipped, so an
ensemble that was interrupted or had failures resumes by running it again. A member
interrupted mid-run continues from its checkpoint (``simulate --resume``).
"""

from __future__ import annotations

import itertools
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

from forcenet.errors import InputError
from forcenet.safeio import OutputLock, atomic_open, display, make_dirs

__all__ = [
    "Member",
    "make_members",
    "check_members_dir",
    "run_member",
    "run_ensemble",
    "load_summary",
]

#: Largest number of members one ``make_members`` call builds (seed ranges are bounded).
MAX_MEMBERS = 10_000
# member processes running now (killed with their process group if the parent stops)
_LIVE: set = set()
_LIVE_LOCK = threading.Lock()


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    """preexec_fn of members: SIGKILL this process when its parent dies (Linux)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        if os.getppid() == 1:  # the parent died before prctl took effect
            os._exit(1)
    except (OSError, AttributeError):
        pass


def config_of(member) -> dict:
    """The configuration a member's trajectory depends on (not its name or threads)."""
    m = member if isinstance(member, dict) else asdict(member)
    return {
        "preset": m["preset"],
        "seed": int(m["seed"]),
        "n": None if m.get("n") is None else int(m["n"]),
        "overrides": {str(k): str(v) for k, v in sorted(dict(m.get("overrides") or {}).items())},
    }


_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")


@dataclass(frozen=True)
class Member:
    """One ensemble member: a preset run with a seed and parameter overrides.

    Parameters
    ----------
    name : str
        File-safe name; the trajectory is ``<out>/<name>.gsd``.
    preset : str
        A ``forcenet simulate`` preset, e.g. ``"quick-hydrostatic"``.
    seed : int
    n : int, optional
        Number of particles (default: the preset's).
    overrides : dict, optional
        Parameter overrides passed as ``--set KEY=VALUE``.
    threads : int
        Threads of this member's engine (1 when members run side by side).
    prep_cache : str, optional
        Directory of prepared packings shared by members (``simulate --prep-cache``).
    """

    name: str
    preset: str
    seed: int
    n: int | None = None
    overrides: dict = field(default_factory=dict)
    threads: int = 1
    prep_cache: str | None = None

    def __post_init__(self):
        if not _NAME.match(self.name):
            raise InputError(f"member name must match [A-Za-z0-9_.-]+, got {self.name!r}")
        if int(self.seed) < 0:
            raise InputError(f"seed must be >= 0, got {self.seed!r}")
        if self.n is not None and int(self.n) < 2:
            raise InputError(f"n must be >= 2, got {self.n!r}")
        if int(self.threads) < 1:
            raise InputError(f"threads must be >= 1, got {self.threads!r}")

    def command(self, out: Path) -> list[str]:
        """The ``forcenet simulate`` command line that runs this member.

        Parameters
        ----------
        out : pathlib.Path
            The member's trajectory (``--out``; resumed if it exists).

        Returns
        -------
        list of str
            The arguments, the Python interpreter first.
        """
        cmd = [
            sys.executable,
            "-m",
            "forcenet",
            "simulate",
            "--preset",
            self.preset,
            "--seed",
            str(int(self.seed)),
            "--out",
            str(out),
            "--threads",
            str(int(self.threads)),
            "--resume",
            "--no-progress",
        ]
        if self.n is not None:
            cmd += ["--n", str(int(self.n))]
        if self.prep_cache is not None:
            cmd += ["--prep-cache", str(self.prep_cache)]
        for k, v in sorted(self.overrides.items()):
            cmd += ["--set", f"{k}={v}"]
        return cmd


def make_members(
    preset: str, seeds, grid: dict | None = None, *, n=None, threads: int = 1
) -> list[Member]:
    """The Cartesian product of parameter ``grid`` values and ``seeds``.

    Every value is checked before anything runs: the preset must exist, ``n`` must be
    valid, and each grid value (then each grid point) must be a valid override of the
    preset (:func:`sims.presets.get_preset`); the message names the value, e.g.
    ``--grid mu=abc: expected a number, got str 'abc'``.

    Parameters
    ----------
    preset : str
        Name of a preset of :mod:`sims.presets`.
    seeds : iterable of int
        Distinct seeds, one member each per grid point.
    grid : dict, optional
        Preset override name -> list of values (e.g. ``{"mu": [0.3, 0.5]}``); ``None``:
        the preset as it is.
    n : int, optional
        Number of particles; ``None``: the preset's.
    threads : int, default 1
        Threads of each member's simulation.

    Returns
    -------
    list of Member
        One member per grid point and seed, grid points in sorted-key order.

    Raises
    ------
    InputError
        An unknown preset, bad seeds or ``n``, an unknown grid key or a bad value.

    Examples
    --------
    >>> ms = make_members("quick-hydrostatic", [1, 2], {"mu": [0.3, 0.5]})
    >>> [m.name for m in ms]
    ['quick-hydrostatic_mu0.3_s1', 'quick-hydrostatic_mu0.3_s2', 'quick-hydrostatic_mu0.5_s1', \
'quick-hydrostatic_mu0.5_s2']
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise InputError("an ensemble needs at least one seed")
    size = len(seeds)
    for vals in dict(grid or {}).values():
        size *= max(1, len(vals)) if isinstance(vals, list | tuple) else 1
    if size > MAX_MEMBERS:
        raise InputError(
            f"the ensemble would have {size} members; at most {MAX_MEMBERS} are allowed"
        )
    if len(set(seeds)) != len(seeds):
        raise InputError(f"seeds must be distinct, got {seeds}")
    grid = dict(grid or {})
    for k, vals in grid.items():
        if not isinstance(vals, list | tuple) or not vals:
            raise InputError(f"grid values for {k!r} must be a non-empty list, got {vals!r}")
    keys = sorted(grid)
    _check_grid(preset, n, grid, keys)
    out = []
    for combo in itertools.product(*(grid[k] for k in keys)):
        tag = "".join(f"_{k}{v}" for k, v in zip(keys, combo))
        for s in seeds:
            out.append(Member(f"{preset}{tag}_s{s}", preset, s, n, dict(zip(keys, combo)), threads))
    return out


def _reason(exc: InputError) -> str:
    """The text of an override error without its ``--set KEY=VALUE: `` prefix."""
    msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return re.sub(r"^--set [^:]*: ", "", msg)


def _check_grid(preset: str, n, grid: dict, keys: list) -> None:
    """Refuse an unknown preset, a bad ``n`` or a bad grid value before anything runs."""
    from sims.presets import PRESETS, get_preset

    if preset not in PRESETS:
        raise InputError(f"--preset {preset!r} is not a preset; expected one of {sorted(PRESETS)}")
    try:
        get_preset(preset, n=n)
    except InputError as exc:
        raise InputError(f"--n {n!r}: {_reason(exc)}") from None
    for combo in itertools.product(*(grid[k] for k in keys)):
        point = dict(zip(keys, combo))
        try:
            get_preset(preset, n=n, overrides=point)
        except InputError as exc:
            raise InputError(_grid_error(preset, n, grid, point, exc)) from None


def _grid_error(preset: str, n, grid: dict, point: dict, exc: InputError) -> str:
    """The message of a refused grid point, naming the one value at fault if there is one."""
    from sims.presets import get_preset

    for k, v in point.items():
        try:
            get_preset(preset, n=n, overrides={k: v})
        except InputError as alone:
            why = _reason(alone)
            if why.startswith("unknown override"):  # the key, not a value, is at fault
                return f"--grid {k}={','.join(str(x) for x in grid[k])}: {why}"
            if why == _reason(exc):  # this value alone is the fault, not the combination
                return f"--grid {k}={v}: {why}"
    tag = ", ".join(f"{k}={v}" for k, v in point.items())
    return f"--grid point {tag}: {_reason(exc)}"


def _done_path(out_dir: Path, name: str) -> Path:
    return out_dir / f"{name}.done.json"


def is_finished(member: Member, out_dir) -> bool:
    """Whether ``member`` has a done marker and a trajectory with all its frames."""
    out_dir = Path(out_dir)
    marker = _done_path(out_dir, member.name)
    traj = out_dir / f"{member.name}.gsd"
    if not (marker.exists() and traj.exists()):
        return False
    try:
        done = json.loads(marker.read_text())
        frames = done["frames"]
        if config_of(done["member"]) != config_of(member):
            return False
        import forcenet

        with forcenet.open(traj) as t:
            return len(t) == frames and frames > 0
    except Exception:  # a damaged marker or file means: not finished, run it again
        return False


def run_member(member: Member | dict, out_dir, timeout: float | None = None) -> dict:
    """Run one member to completion (or skip it if finished); never raises on failure.

    Parameters
    ----------
    member : Member or dict
        The member (or its fields, as ``dataclasses.asdict`` gives them).
    out_dir : str or os.PathLike
        Directory of the member's trajectory, log and done marker.
    timeout : float, optional
        Wall-time limit, s; ``None``: none.

    Returns
    -------
    dict
        ``name``, ``status`` (``"done"``, ``"skipped"`` or ``"failed"``), ``path``,
        ``frames``, ``seconds``, ``error``, ``host`` and ``member``.
    """
    if isinstance(member, dict):
        member = Member(**member)
    out_dir = make_dirs(out_dir)
    traj = out_dir / f"{member.name}.gsd"
    base = {
        "name": member.name,
        "path": str(traj),
        "host": os.uname().nodename,
        "member": asdict(member),
    }
    refused = _not_to_run(member, out_dir, traj, base)  # (also checked up front: run_ensemble)
    if refused is not None:
        return refused
    t0 = time.perf_counter()
    log = out_dir / f"{member.name}.log"
    rc, timed_out = _run_process(member, traj, log, out_dir, timeout)
    seconds = time.perf_counter() - t0
    if rc != 0:
        err = _failure_message(rc, timed_out, timeout, log)
        return {**base, "status": "failed", "frames": None, "seconds": seconds, "error": err}
    import forcenet

    with forcenet.open(traj) as t:
        frames = len(t)
    with atomic_open(_done_path(out_dir, member.name)) as fh:
        fh.write(json.dumps({"frames": frames, "member": asdict(member)}))
    return {**base, "status": "done", "frames": frames, "seconds": seconds, "error": None}


def _not_to_run(member: Member, out_dir: Path, traj: Path, base: dict) -> dict | None:
    """The result of a member that is not run (finished, locked, or another run's file)."""
    if is_finished(member, out_dir):
        frames = json.loads(_done_path(out_dir, member.name).read_text())["frames"]
        return {**base, "status": "skipped", "frames": frames, "seconds": 0.0, "error": None}
    holder = OutputLock.is_locked(traj)
    if holder:  # a live member (an earlier invocation, or by hand) is writing it
        err = f"{traj} is locked by {holder}; not started twice"
        return {**base, "status": "busy", "frames": None, "seconds": 0.0, "error": err}
    err = _other_configuration(member, out_dir)
    if err is not None:
        return {**base, "status": "failed", "frames": None, "seconds": 0.0, "error": err}
    return None


def _other_configuration(member: Member, out_dir: Path) -> str | None:
    """Why ``out_dir`` holds a finished run of ``member``'s name with another configuration."""
    marker = _done_path(out_dir, member.name)
    if not marker.exists():
        return None
    try:
        other = config_of(json.loads(marker.read_text())["member"])
    except (ValueError, KeyError, TypeError, OSError):
        return None
    mine = config_of(member)
    if other == mine:
        return None
    diff = {k: (other[k], mine[k]) for k in other if other[k] != mine[k]}
    return (
        f"{display(out_dir / (member.name + '.gsd'))} holds a finished run of another "
        "configuration ("
        + ", ".join(f"{k} {a!r} there, {b!r} asked" for k, (a, b) in diff.items())
        + "); use another --out"
    )


def check_members_dir(members, out_dir) -> None:
    """Refuse an ``out_dir`` the ensemble may not write into; nothing is written.

    Parameters
    ----------
    members : list of Member
    out_dir : path
        The ensemble directory (need not exist).

    Raises
    ------
    InputError
        ``out_dir`` holds a finished member of one of these names but another
        configuration (e.g. another ``--n``), or ``out_dir/ensemble.json`` is not the
        summary of an ensemble run (e.g. an ``ensemble report``'s pooled tests), which
        the run would overwrite.
    """
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return
    problem = _summary_problem(out_dir / "ensemble.json")
    if problem is not None:
        raise InputError(f"--out {display(out_dir)}: {problem}; choose another --out")
    for m in members:
        err = _other_configuration(m, out_dir)
        if err is not None:
            raise InputError(err)


def _summary_problem(path: Path) -> str | None:
    """Why ``path`` (``<out>/ensemble.json``) is not a run summary the run may update."""
    if not os.path.lexists(path):
        return None
    what = f"{display(path)} is not the summary of an ensemble run"
    if path.is_symlink():  # the staged set of a report (forcenet report / ensemble report)
        return f"{what} but part of a report"
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return f"{what} (not readable as JSON); it would be overwritten"
    if not isinstance(doc, dict) or not isinstance(doc.get("members"), list) or "pooled" in doc:
        kind = "the pooled tests of a report" if isinstance(doc, dict) and "pooled" in doc else ""
        return f"{what}{' but ' + kind if kind else ''}; it would be overwritten"
    return None


def _run_process(member: Member, traj: Path, log: Path, out_dir: Path, timeout) -> tuple:
    """Run the member's ``forcenet simulate`` process, output to ``log``; (rc, timed out)."""
    env = dict(os.environ)
    # members running side by side must not oversubscribe the cores
    env.update(
        {
            "NUMBA_NUM_THREADS": str(member.threads),
            "OMP_NUM_THREADS": "1",
            "OPENBLAS_NUM_THREADS": "1",
            "MKL_NUM_THREADS": "1",
        }
    )
    with open(log, "w") as fh:
        # own process group (killed as a whole), and SIGKILL when the parent dies
        proc = subprocess.Popen(
            member.command(traj),
            stdout=fh,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
            preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
        )
        with _LIVE_LOCK:
            _LIVE.add(proc)
        (out_dir / f"{member.name}.pid").write_text(str(proc.pid))
        timed_out = False
        try:
            rc = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            _kill_group(proc)
            rc = proc.wait()
        finally:
            with _LIVE_LOCK:
                _LIVE.discard(proc)
    (out_dir / f"{member.name}.pid").unlink(missing_ok=True)
    return rc, timed_out


def _failure_message(rc: int, timed_out: bool, timeout, log: Path) -> str:
    """Why a member process ended with status ``rc`` != 0 (timeout, signal, last log line)."""
    if timed_out:
        return f"timed out after {timeout:g} s (--timeout); rerun to continue it"
    if rc < 0:
        return f"killed by signal {signal.Signals(-rc).name}"
    tail = [ln for ln in log.read_text().splitlines() if ln.strip()]
    return tail[-1] if tail else f"exit status {rc}"


def _kill_group(proc) -> None:
    """SIGKILL a member and every process of its group."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        proc.kill()


def run_ensemble(
    members,
    out_dir,
    *,
    scheduler: str | None = None,
    workers: int = 2,
    progress: bool = True,
    timeout: float | None = None,
) -> dict:
    """Run every member, locally (``workers`` at a time) or on a Dask cluster.

    Parameters
    ----------
    members : list of Member
    out_dir : path
        One trajectory, log and done marker per member, plus ``ensemble.json``.
    scheduler : str, optional
        Address of a running ``dask.distributed`` scheduler (``tcp://HOST:PORT``), or a
        ``distributed.Client``. Default: a local pool.
    workers : int
        Members run side by side locally.
    progress : bool, default True
        Show a progress bar of the finished members.
    timeout : float, optional
        Wall-time limit per member, s.

    Returns
    -------
    dict
        ``{"members": [per-member dicts], "failed": [names], "done": n, "skipped": n}``,
        also written to ``out_dir/ensemble.json``.

    Raises
    ------
    InputError
        Bad arguments, or ``out_dir`` is refused by :func:`check_members_dir` (another
        configuration's finished members, a pooled report); nothing is written then.
    """
    members = list(members)
    if not members:
        raise InputError("an ensemble needs at least one member")
    names = [m.name for m in members]
    if len(set(names)) != len(names):
        raise InputError("member names must be unique")
    if int(workers) < 1:
        raise InputError(f"workers must be >= 1, got {workers!r}")
    finite = isinstance(timeout, int | float) and 0 < timeout < float("inf")
    if timeout is not None and not finite:
        raise InputError(f"timeout must be a number of seconds > 0, got {timeout!r}")
    check_members_dir(members, out_dir)  # before anything is written
    out_dir = make_dirs(out_dir)
    with OutputLock(out_dir, kind="dir"):
        return _run_locked(members, names, out_dir, scheduler, workers, progress, timeout)


def _run_locked(members, names, out_dir, scheduler, workers, progress, timeout) -> dict:
    """Run the members (``out_dir`` locked) and write ``ensemble.json``; the summary."""
    from forcenet.progress import progress_bar

    results = {}
    bar = progress_bar(total=len(members), desc="ensemble", unit="member", disable=not progress)

    def record(r):
        results[r["name"]] = r
        bar.set_postfix_str(f"{r['name']}: {r['status']}")
        bar.update()

    if scheduler is None:
        _run_local(members, out_dir, workers, timeout, record)
    else:
        _run_on_dask(members, out_dir, scheduler, timeout, record)
    bar.close()
    return _write_summary(out_dir, names, results)


def _run_local(members, out_dir, workers, timeout, record) -> None:
    """Run the members in a pool of ``workers`` threads, each result to ``record``."""
    pool = ThreadPoolExecutor(max_workers=int(workers))
    try:
        futs = [pool.submit(run_member, m, out_dir, timeout) for m in members]
        for f in as_completed(futs):
            record(f.result())
    except BaseException:  # Ctrl-C or an error: stop the members, do not orphan them
        for f in futs:
            f.cancel()
        with _LIVE_LOCK:
            live = list(_LIVE)
        for proc in live:
            _kill_group(proc)
        raise
    finally:
        pool.shutdown(wait=True)


def _run_on_dask(members, out_dir, scheduler, timeout, record) -> None:
    """Run the members as tasks of a Dask cluster, each result to ``record``."""
    try:
        from distributed import Client
        from distributed import as_completed as das_completed
    except ImportError as exc:  # pragma: no cover - depends on the extra
        raise InputError(
            "a Dask scheduler needs the [cluster] extra: pip install 'forcenet[cluster]'"
        ) from exc
    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    try:
        futs = [
            client.submit(
                run_member,
                asdict(m),
                str(out_dir.resolve()),
                timeout,
                key=f"forcenet-member-{m.name}",
                pure=False,
            )
            for m in members
        ]
        by_key = {f.key: m for f, m in zip(futs, members)}
        for f in das_completed(futs):
            m = by_key[f.key]
            try:
                r = f.result()
            except Exception as exc:  # e.g. KilledWorker after Dask's retries
                r = {
                    "name": m.name,
                    "status": "failed",
                    "frames": None,
                    "seconds": None,
                    "error": f"{type(exc).__name__}: {exc}".splitlines()[0],
                    "path": str(out_dir / f"{m.name}.gsd"),
                    "host": None,
                    "member": asdict(m),
                }
            record(r)
    finally:
        if own:
            client.close()


def _write_summary(out_dir: Path, names: list, results: dict) -> dict:
    """Write ``ensemble.json``: this run's results after those of earlier invocations."""
    ordered = [results[n] for n in names]
    # ensemble.json accumulates: members of earlier invocations stay listed
    try:
        earlier = json.loads((out_dir / "ensemble.json").read_text()).get("members", [])
    except (OSError, ValueError, AttributeError):
        earlier = []
    kept = [r for r in earlier if isinstance(r, dict) and r.get("name") not in results]
    summary = {
        "members": kept + ordered,
        "failed": [r["name"] for r in ordered if r["status"] == "failed"],
        "busy": [r["name"] for r in ordered if r["status"] == "busy"],
        "done": sum(r["status"] == "done" for r in ordered),
        "skipped": sum(r["status"] == "skipped" for r in ordered),
        "this_run": names,
    }
    with atomic_open(out_dir / "ensemble.json") as fh:
        fh.write(json.dumps(summary, indent=2))
    return summary


def load_summary(out_dir) -> dict:
    """The ``ensemble.json`` of a finished (or partly finished) ensemble.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The ensemble's output directory.

    Returns
    -------
    dict
        The summary :func:`run_ensemble` wrote.

    Raises
    ------
    forcenet.errors.InputError
        When ``out_dir`` holds no ``ensemble.json``.
    """
    p = Path(out_dir) / "ensemble.json"
    if not p.exists():
        raise InputError(f"{out_dir} holds no ensemble.json; run the ensemble first")
    return json.loads(p.read_text())

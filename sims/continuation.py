"""Take any static packing (imported or forcenet's) along a stress path with the DEM.

The runner behind ``forcenet simulate --from FILE[:FRAME] --path SPEC``:
:func:`parse_path` turns a path specification into :class:`sims.protocols.State`\\ s
relative to the packing's measured stress, :func:`continue_packing` starts a
:class:`~sims.dem.engine.DEMEngine` from the snapshot
(:meth:`~sims.dem.engine.DEMEngine.from_snapshot`), relaxes it at its measured stress
(frame 0, stage ``"start"``) and then at every state of the path, writing each
equilibrium frame to a GSD trajectory.

Path specifications (stresses in N/m, compression positive; ``p`` is the measured
mean stress, ``sxx, syy`` the measured normal stresses):

``isobaric:DSIGMA[:N]``
    The paper's isobaric increment: ``N`` (default 1) increments
    ``d sigma_yy = -d sigma_xx = DSIGMA`` from the measured state (p constant).
``hydrostatic:P1,P2,...``
    Hydrostatic states ``sigma_xx = sigma_yy = P`` (absolute values).
``increment:DSXX,DSYY[:N]``
    ``N`` equal increments of the normal stresses from the measured state.
``file:PATH``
    A text file with one state per line, ``sigma_xx sigma_yy`` (absolute; ``#``
    comments).

The shear component is held as the source code held it: ``shear="strain"`` (default)
keeps the cell's shear strain fixed (YADE's ``PeriTriaxController`` with
``stressMask = 3``, forcenet's ``StressTarget(sxy=None)``), ``shear="stress"`` holds the
measured ``sigma_xy``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

import forcenet
from forcenet.core.snapshot import Snapshot
from forcenet.errors import FileFormatError, InputError, OutputExistsError, SimulationError
from forcenet.io.gsd import TrajectoryWriter
from forcenet.safeio import OutputLock, display
from sims.base import Equilibrium, StressTarget
from sims.presets import (
    checkpoint_path,
    read_checkpoint,
    restore_checkpointed_frames,
    save_checkpoint,
)
from sims.protocols import State, annotate, run_path

__all__ = ["parse_path", "continue_packing", "continue_into", "PATH_KINDS"]

PATH_KINDS = ("isobaric", "hydrostatic", "increment", "file")


def _numbers(text: str, what: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{what}: expected finite numbers, got {text!r}")
    return vals


def _count(text: str | None, spec: str) -> int:
    if text is None:
        return 1
    try:
        n = int(text)
    except ValueError:
        raise InputError(
            f"--path {spec!r}: increment count must be an integer, got {text!r}"
        ) from None
    if n < 1:
        raise InputError(f"--path {spec!r}: increment count must be >= 1, got {n}")
    return n


def parse_path(spec: str, stress, *, shear: str = "strain") -> list[State]:
    """The states of a path specification (see module docs) from a measured stress.

    Parameters
    ----------
    spec : str
        ``isobaric:DSIGMA[:N]``, ``hydrostatic:P1,P2,...``, ``increment:DSXX,DSYY[:N]``
        or ``file:PATH``.
    stress : (2, 2) array_like, N/m
        The packing's measured stress (compression positive).
    shear : {"strain", "stress"}
        Hold the shear strain (``sigma_xy`` free) or the measured ``sigma_xy``.

    Returns
    -------
    list of State

    Raises
    ------
    InputError
        Unknown kind, malformed numbers, a state with a normal stress <= 0.

    Examples
    --------
    >>> import numpy as np
    >>> s = parse_path("isobaric:10:2", np.array([[900.0, 0.0], [0.0, 1100.0]]))
    >>> [(st.target.sxx, st.target.syy, st.target.sxy) for st in s]
    [(890.0, 1110.0, None), (880.0, 1120.0, None)]
    """
    if shear not in ("strain", "stress"):
        raise InputError(f"shear must be 'strain' or 'stress', got {shear!r}")
    sig = np.asarray(stress, dtype=np.float64)
    if sig.shape != (2, 2) or not np.all(np.isfinite(sig)):
        raise InputError(f"stress must be a finite (2, 2) array, got shape {sig.shape}")
    sxx, syy = float(sig[0, 0]), float(sig[1, 1])
    sxy = 0.5 * float(sig[0, 1] + sig[1, 0]) if shear == "stress" else None
    kind, _, rest = str(spec).partition(":")
    if kind not in PATH_KINDS or not rest:
        raise InputError(
            f"--path {spec!r}: expected isobaric:DSIGMA[:N], hydrostatic:P1,P2,..., "
            "increment:DSXX,DSYY[:N] or file:PATH"
        )
    states: list[tuple[float, float, str]] = []
    if kind == "isobaric":
        ds_text, _, n_text = rest.partition(":")
        (ds,) = _numbers(ds_text, f"--path {spec!r}")[:1]
        n = _count(n_text or None, spec)
        states = [(sxx - k * ds, syy + k * ds, "isobaric-increment") for k in range(1, n + 1)]
    elif kind == "hydrostatic":
        states = [(p, p, "hydrostatic") for p in _numbers(rest, f"--path {spec!r}")]
    elif kind == "increment":
        d_text, _, n_text = rest.partition(":")
        d = _numbers(d_text, f"--path {spec!r}")
        if len(d) != 2:
            raise InputError(f"--path {spec!r}: increment takes DSXX,DSYY, got {len(d)} values")
        n = _count(n_text or None, spec)
        states = [(sxx + k * d[0], syy + k * d[1], "increment") for k in range(1, n + 1)]
    else:
        if not os.path.isfile(rest):
            raise InputError(f"--path {spec!r}: no such file {rest!r}")
        with open(rest, encoding="utf-8") as fh:
            for lineno, line in enumerate(fh, start=1):
                line = line.split("#", 1)[0].strip()
                if not line:
                    continue
                v = _numbers(line.replace(" ", ",").replace("\t", ","), f"{rest}:{lineno}")
                if len(v) != 2:
                    raise InputError(f"{rest}:{lineno}: expected 'sigma_xx sigma_yy', got {line!r}")
                states.append((v[0], v[1], "path"))
        if not states:
            raise InputError(f"--path {spec!r}: {rest} holds no states")
    out = []
    for k, (a, b, stage) in enumerate(states):
        if not (a > 0 and b > 0):
            raise InputError(
                f"--path {spec!r}: state {k + 1} has sigma_xx = {a:g}, sigma_yy = {b:g} N/m; "
                "both must be > 0 (compression positive)"
            )
        out.append(State(StressTarget(a, b, sxy), stage))
    return out


def continue_packing(
    snapshot: Snapshot,
    path,
    *,
    params=None,
    criterion: Equilibrium | None = None,
    writer=None,
    threads: int = 1,
    shear: str = "strain",
    refine: bool = True,
    metadata: dict | None = None,
    progress=None,
) -> list[Snapshot]:
    """Relax ``snapshot`` at its measured stress, then run ``path``; return the frames.

    Parameters
    ----------
    snapshot : Snapshot
        A static periodic packing.
    path : str or list of State
        A specification for :func:`parse_path` or ready states.
    params : DEMParams or dict, optional
        See :meth:`sims.dem.engine.DEMEngine.from_snapshot`.
    criterion : Equilibrium, optional
    writer : object with ``append(snapshot)``, optional
    threads : int
    shear : {"strain", "stress"}
    refine : bool
        Correct the centres to the imported forces first.
    metadata : dict, optional
        Added to every frame's metadata.
    progress : callable(index, state, diagnostics), optional

    Returns
    -------
    list of Snapshot
        Frame 0 (stage ``"start"``: the packing relaxed at its measured stress), then
        one frame per written state.
    """
    eng, full, meta = _continuation(snapshot, path, params, threads, shear, refine, metadata)
    crit = criterion if criterion is not None else Equilibrium()
    return run_path(eng, full, criterion=crit, writer=writer, metadata=meta, progress=progress)


def _continuation(snapshot, path, params, threads, shear, refine, metadata):
    """The engine started from ``snapshot``, the whole path (``"start"`` first) and the
    metadata of every frame (with the import diagnostics)."""
    from sims.dem.engine import DEMEngine

    states = _states(snapshot, path, shear)
    try:
        eng = DEMEngine.from_snapshot(snapshot, params, threads=threads, refine=refine)
    except InputError as exc:
        where = (metadata or {}).get("continued_file")
        if where is None:
            raise
        frame = (metadata or {}).get("continued_frame")
        raise InputError(f"{where} frame {frame}: {exc}") from None
    sig = snapshot.stress
    sxy = 0.5 * float(sig[0, 1] + sig[1, 0]) if shear == "stress" else None
    start = State(StressTarget(float(sig[0, 0]), float(sig[1, 1]), sxy), "start")
    before = eng.diagnostics()
    meta = {
        **dict(metadata or {}),
        "import": {**eng.import_info, "unbalanced_ratio_imported": before["unbalanced_ratio"]},
    }
    return eng, [start, *states], meta


def continue_into(
    out,
    snapshot: Snapshot,
    path,
    *,
    run_key: dict,
    params=None,
    criterion: Equilibrium | None = None,
    threads: int = 1,
    shear: str = "strain",
    refine: bool = True,
    metadata: dict | None = None,
    progress=None,
    resume: bool = False,
    force: bool = False,
) -> dict:
    """:func:`continue_packing` into the trajectory ``out``, resumable after a kill.

    The frames go to ``.<out>.partial.gsd`` beside ``out``, with a checkpoint of the engine
    after every state (``.<out>.partial.gsd.ckpt.npz``); the complete file is renamed onto
    ``out``, so ``out`` never holds a partial run. ``out`` is locked for the run.

    Parameters
    ----------
    out : str or path-like
        The trajectory to write (.gsd).
    snapshot : Snapshot
        A static periodic packing.
    path : str or list of State
        See :func:`continue_packing`.
    run_key : dict
        JSON-serialisable description of the run (source file and frame, path, overrides):
        a checkpoint is resumed only by a run with the same key.
    params, criterion, threads, shear, refine, metadata, progress
        See :func:`continue_packing`.
    resume : bool
        Continue an interrupted run from its checkpoint (the frames come out bitwise
        the same as an uninterrupted run's); a complete ``out`` of the same run (every
        frame records ``continuation_id``, a hash of ``run_key``) is left as it is, any
        other existing ``out`` without a checkpoint is refused.
    force : bool
        Replace an existing ``out`` and discard an interrupted run.

    Returns
    -------
    dict
        ``frames`` (frames in ``out``), ``out``, ``complete`` (True when ``resume`` found
        ``out`` already complete) and ``resumed_at`` (index of the first state run now).

    Raises
    ------
    OutputExistsError
        ``out`` exists (without ``resume`` or ``force``), or an interrupted run is
        waiting beside it (without ``resume`` or ``force``).
    InputError
        The checkpoint belongs to another run (``run_key`` differs).
    FileFormatError
        A damaged checkpoint, a partial file that does not match its checkpoint, or
        ``resume`` of an ``out`` that is not a complete run with this ``run_key``.
    LockedError
        Another process is writing ``out``.
    """
    out = Path(out)
    staged = out.with_name(f".{out.name}.partial.gsd")
    ckpt = checkpoint_path(staged)
    key = _json_roundtrip(run_key)
    run_id = _run_id(key)
    with OutputLock(out):
        if resume and out.exists() and not staged.exists():
            frames = _complete_frames(out, run_id, _states(snapshot, path, shear))
            if frames is not None:
                ckpt.unlink(missing_ok=True)  # killed between the rename and its removal
                return {"frames": frames, "out": str(out), "complete": True, "resumed_at": None}
            if not ckpt.exists():
                raise FileFormatError(
                    f"{display(out)}: cannot resume: no checkpoint {display(ckpt)} and the "
                    "file is not a complete continuation of this run (source, frame, path, "
                    "--shear or --set differ); use --force to replace it"
                )
        if out.exists() and not (force or resume):
            raise OutputExistsError(f"{display(out)}: already exists (use --force to replace it)")
        if (staged.exists() or ckpt.exists()) and not (resume or force):
            raise OutputExistsError(
                f"{display(staged)}: an interrupted run of {display(out)} is waiting there "
                "(use --resume to continue it or --force to start over)"
            )
        if not resume:
            for f in (staged, ckpt):
                f.unlink(missing_ok=True)
        metadata = {**dict(metadata or {}), "continuation_id": run_id}
        eng, full, meta = _continuation(snapshot, path, params, threads, shear, refine, metadata)
        crit = criterion if criterion is not None else Equilibrium()
        start, nframes = 0, 0
        if resume and ckpt.exists():
            start, nframes = _resume(eng, ckpt, staged, key, threads)
        with TrajectoryWriter(staged, mode="a" if start else "w") as writer:
            count = [nframes]

            def on_state(k, st, snap):
                m = {"stage": st.stage, "state_index": k, **meta}
                count[0] += 1 if st.write else 0
                info = {"run_key": key, "next_state": k + 1, "frames": count[0]}
                save_checkpoint(ckpt, eng, {**info, "last_frame_meta": m})
                if snap is not None:
                    writer.append(snap)

            try:
                run_path(
                    eng,
                    full,
                    criterion=crit,
                    start=start,
                    metadata=meta,
                    on_state=on_state,
                    progress=progress,
                )
            except SimulationError as exc:  # a blow-up: say what stays on disk, and why
                try:
                    new = type(exc)(f"{exc}; {_leftovers(out, staged, ckpt, count[0])}")
                except TypeError:  # an error class with another signature: as it is
                    raise exc from None
                raise new from None
        os.replace(staged, out)
        ckpt.unlink(missing_ok=True)
        return {"frames": count[0], "out": str(out), "complete": False, "resumed_at": start}


def _leftovers(out: Path, staged: Path, ckpt: Path, frames: int) -> str:
    """What a failed continuation leaves beside ``out``, and how to resume or remove it."""
    kept = f"{display(out)} is untouched" if out.exists() else f"{display(out)} was not written"
    return (
        f"{kept}; the run so far stays beside it: {display(staged)} (the partial trajectory, "
        f"{frames} frame(s)) and {display(ckpt)} (its checkpoint). --resume retries from the "
        "last checkpointed state (the same settings fail the same way); --force, or "
        "removing both files, starts over"
    )


def _run_id(key: dict) -> str:
    """Short hash of a run key, written into every frame as ``continuation_id``."""
    import hashlib
    import json

    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]


def _states(snapshot: Snapshot, path, shear: str) -> list[State]:
    """The states of ``path`` (a specification or ready states) without the start."""
    return parse_path(path, snapshot.stress, shear=shear) if isinstance(path, str) else list(path)


def _complete_frames(out: Path, run_id: str, states: list[State]) -> int | None:
    """Frames of ``out`` if it is the complete continuation ``run_id`` of ``states``."""
    want = 1 + sum(1 for st in states if st.write)
    try:
        with forcenet.open(out) as t:
            if len(t) != want or t.incomplete_frames:
                return None
            first, last = t[0].metadata, t[-1].metadata
    except (FileFormatError, OSError):
        return None
    last_written = max([0] + [k + 1 for k, st in enumerate(states) if st.write])  # 0: start
    ids = (first.get("continuation_id"), last.get("continuation_id"))
    if ids != (run_id, run_id) or last.get("state_index") != last_written:
        return None
    return want


def _json_roundtrip(obj):
    """``obj`` as it reads back from JSON (so a stored key compares equal)."""
    import json

    return json.loads(json.dumps(obj))


def _resume(eng, ckpt: Path, staged: Path, key: dict, threads: int) -> tuple[int, int]:
    """Load the checkpoint into ``eng``; (next state index, frames in the partial file)."""
    st, info = read_checkpoint(ckpt)
    if info.get("run_key") != key:
        raise InputError(
            f"checkpoint {display(ckpt)} belongs to a different run (source, frame, path or "
            "--set differ); use --force to start over"
        )
    eng.load_state_dict(st)
    eng.threads = threads
    frames = int(info["frames"])
    restore_checkpointed_frames(
        staged,
        frames,
        lambda: annotate(eng.snapshot(), **info["last_frame_meta"]),
        hint=" (use --force to start over)",
    )
    return int(info["next_state"]), frames

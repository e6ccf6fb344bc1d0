"""The preparation stage of a preset run: where its prepared packing comes from.

:func:`_prepared_packing` loads the packing from the cache of prepared packings (keyed by
:func:`preparation_key`: a run whose preparation was done before loads the engine's
exact state instead of preparing again), else runs :func:`sims.protocols.prepare` on the
engine, through :class:`_CheckpointedPreparation` where the engine can resume a
relaxation (so a run killed during its preparation continues it bit for bit), and stores
the result in the cache.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
import time
from pathlib import Path

from sims.presets._checkpoint import read_checkpoint, save_checkpoint
from sims.protocols import PrepareResult, prepare

__all__ = ["CHECKPOINT_SECONDS", "preparation_key"]

#: Seconds between checkpoints during the preparation (at the engine's next check);
#: ``FORCENET_CHECKPOINT_SECONDS`` overrides it (0: at every check).
CHECKPOINT_SECONDS = 5.0


class _Porosity:
    """Stands in for the snapshot of a replayed preparation phase (prepare reads .porosity)."""

    def __init__(self, porosity: float):
        self.porosity = porosity


class _CheckpointedPreparation:
    """Engine proxy for :func:`sims.protocols.prepare`: checkpoints during relaxations.

    Every relaxation of the preparation is a numbered phase. At the engine's checks
    (at most every ``CHECKPOINT_SECONDS``) the engine state is saved together with the
    phase, the step the relaxation began at and what ``prepare`` read from the phases
    before (diagnostics, porosity). On resume the earlier phases are replayed from
    that record and the interrupted one continues with ``relax(resume_start=...)``,
    so the prepared packing is bitwise the one of an uninterrupted run.
    """

    def __init__(self, engine, ckpt: Path, base: dict, threads: int, resume=None):
        self._engine = engine
        self._ckpt = ckpt
        self._base = base
        self._threads = threads
        self._resume = resume
        self._phase = -1
        self._skipped = False
        self._log: list = []
        self._diags: list = []
        env = os.environ.get("FORCENET_CHECKPOINT_SECONDS")
        self._every = float(env) if env else CHECKPOINT_SECONDS
        self._last = time.monotonic()

    def __getattr__(self, name):
        return getattr(self._engine, name)

    def _saver(self, progress, start: int):
        def check(d):
            if progress is not None:
                progress(d)
            now = time.monotonic()
            if now - self._last >= self._every:
                self._last = now
                info = {
                    **self._base,
                    "preparing": True,
                    "phase": self._phase,
                    "relax_start": int(start),
                    "log": self._log,
                    "diags": self._diags,
                }
                save_checkpoint(self._ckpt, self._engine, info)

        return check

    def relax(self, criterion, progress=None):
        self._phase += 1
        eng = self._engine
        if self._resume is not None:
            st, info = self._resume
            if self._phase < info["phase"]:  # finished before the kill: replay its record
                self._skipped = True
                return dict(info["diags"][self._phase])
            self._resume = None
            eng.load_state_dict(st)
            eng.threads = self._threads
            self._log, self._diags = list(info["log"]), list(info["diags"])
            start = int(info["relax_start"])
            d = eng.relax(criterion, progress=self._saver(progress, start), resume_start=start)
        else:
            start = int(eng.step)
            d = eng.relax(criterion, progress=self._saver(progress, start))
        self._skipped = False
        self._log.append(float(eng.snapshot().porosity))
        self._diags.append(json.loads(json.dumps(d, default=float)))
        return d

    def snapshot(self):
        if self._skipped:
            return _Porosity(self._log[self._phase])
        return self._engine.snapshot()


def _checkpointable(engine, cfg: dict) -> bool:
    """Whether the preparation of ``cfg`` on ``engine`` can checkpoint mid-relaxation."""
    p0 = cfg["prepare"]
    auto = p0.get("mu_prep", "auto") == "auto" and p0.get("porosity") is not None
    try:
        ok = "resume_start" in inspect.signature(engine.relax).parameters
    except (TypeError, ValueError):
        ok = False
    return ok and hasattr(engine, "step") and not auto


def preparation_key(cfg: dict, seed: int) -> str:
    """Hash of everything a prepared packing depends on (not the loading path).

    Two configurations with the same key give the same packing bit for bit: N, the
    grading, the model parameters (the final relaxation uses ``mu``), the preparation
    (jam pressure, porosity target, ``mu_prep``, ``fast_pressure``), the initial gas,
    the equilibrium criterion, the engine and the seed.

    Parameters
    ----------
    cfg : dict
        A preset configuration (:func:`sims.presets.get_preset`).
    seed : int
        The run's seed.

    Returns
    -------
    str
        The first 20 hexadecimal digits of the SHA-256 of those settings.

    Examples
    --------
    >>> from sims.presets import get_preset
    >>> a = get_preset("quick-isobaric")
    >>> b = get_preset("quick-isobaric", overrides={"dsigma": 20.0})
    >>> preparation_key(a, 1) == preparation_key(b, 1) != preparation_key(a, 2)
    True
    """
    part = {
        k: cfg.get(k)
        for k in ("n", "grading", "params", "prepare", "gas_packing_fraction", "equilibrium")
    }
    part["engine"] = cfg.get("engine", "dem")
    part["seed"] = int(seed)
    blob = json.dumps(part, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:20]


def _load_prepared(cache, cfg: dict, seed: int, engine):
    """Load a cached preparation into ``engine``; its PrepareResult dict, or None."""
    if cache is None:
        return None
    path = Path(cache) / f"prep-{preparation_key(cfg, seed)}.npz"
    if not path.exists():
        return None
    st, info = read_checkpoint(path)
    # keep this run's own metadata (preset name) and thread count, not the cached run's
    threads, meta = getattr(engine, "threads", None), getattr(engine, "metadata", None)
    engine.load_state_dict(st)
    if threads is not None:
        engine.threads = threads
    if meta is not None:
        engine.metadata = meta
    return info["preparation"]


def _store_prepared(cache, cfg: dict, seed: int, engine, prep: dict) -> None:
    """Save the prepared state of ``engine`` in the cache (nothing without a cache)."""
    if cache is None:
        return
    Path(cache).mkdir(parents=True, exist_ok=True)
    path = Path(cache) / f"prep-{preparation_key(cfg, seed)}.npz"
    save_checkpoint(path, engine, {"preparation": prep, "seed": int(seed)})


def _prepared_packing(
    engine, cfg: dict, seed: int, *, ckpt: Path, threads: int, resume, cache, criterion, progress
) -> PrepareResult:
    """Bring ``engine`` to the prepared packing of ``cfg`` (cached, or prepared and cached)."""
    p0 = cfg["prepare"]
    cached = _load_prepared(cache, cfg, seed, engine)
    if cached is not None:
        return PrepareResult(**cached)
    prep_engine = engine
    if _checkpointable(engine, cfg):
        base = {"config": cfg, "seed": seed}
        prep_engine = _CheckpointedPreparation(engine, ckpt, base, threads, resume)
    prep = prepare(
        prep_engine,
        p0["pressure"],
        porosity=p0.get("porosity"),
        mu_prep=p0.get("mu_prep", "auto"),
        fast_pressure=p0.get("fast_pressure"),
        criterion=criterion,
        progress=progress,
        jam_steps=p0.get("jam_steps"),
    )
    _store_prepared(cache, cfg, seed, engine, prep.to_dict())
    return prep

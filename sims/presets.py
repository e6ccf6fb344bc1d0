"""The paper's simulation set-ups, and the runner behind ``forcenet simulate``.

Presets (stresses in N/m; the paper's kN/m values times 1000):

- ``paper-hydrostatic``: N = 5000, loose packing (target porosity 0.167) prepared at
  p = 10 N/m, then hydrostatic states 10, 50, 100, 200, 210, 300, 400, 500, 600,
  800, 1000 N/m (the paper's list plus 50 and 100), each written at equilibrium.
- ``paper-isobaric``: N = 5000, dense packing (target porosity 0.151) prepared at
  p = 1000 N/m; isobaric ramp to q/p = 0.1 in 10 steps, then one increment
  d sigma_y = -d sigma_x = 10 N/m.
- ``quick-hydrostatic`` / ``quick-isobaric``: the same with N = 1000 (hydrostatic
  states 10, 100, 200, 210, 300, 500, 1000 N/m).
- ``paper-isobaric-compressed`` / ``quick-isobaric-compressed``: the other reading of
  the paper's isobaric preparation ("other simulation parameters are kept the same as
  the hydrostatic test", which starts at 0.01 kN/m): jammed frictionless at p = 10 N/m,
  then compressed with friction mu through the stage ``compress`` (hydrostatic states
  200, 210, 1000 N/m, each written) before the same isobaric ramp and increment.

Preparation history is three separate numbers: the jam pressure (``prepare.pressure``,
override ``pressure`` or ``jam_pressure``, or ``jam_ratio`` = test / jam pressure), the
jam friction (``mu_prep``) and the test pressure (``isobaric.p``). When the jam
pressure is below the test pressure, the path starts with the stage ``compress``:
the hydrostatic states of ``compress`` between the two, then the test pressure, each
written as a frame whose metadata ``stage`` is ``"compress"``. :data:`READINGS` says
which reading each isobaric preset implements.

All use E = 1e9 Pa, kt = kn, mu = 0.5 and radii uniform by mass (r^3 weighting, as
YADE's ``makeCloud(distributeMass=True)``) on [0.75, 1.2] mm.

:func:`run_preset` runs a preset into a GSD trajectory with an atomic checkpoint
``<out>.ckpt.npz`` next to it, so ``resume=True`` continues a killed run and ends
with frames identical to an uninterrupted one.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from dataclasses import fields
from pathlib import Path

import numpy as np

from forcenet._safeio import OutputLock, atomic_path, display
from forcenet.errors import FileFormatError, InputError, OutputExistsError
from sims.base import Equilibrium
from sims.overrides import MISSING, parse_override

__all__ = [
    "PRESETS",
    "READINGS",
    "get_preset",
    "build_path",
    "compress_path",
    "preparation_key",
    "make_engine",
    "run_preset",
    "checkpoint_path",
]

_COMMON = {
    "grading": {"rmin": 0.75e-3, "rmax": 1.2e-3, "weighting": "r3"},
    "params": {"E": 1e9, "kt_ratio": 1.0, "mu": 0.5},
    "gas_packing_fraction": 0.45,
    "equilibrium": {
        "unbalanced_ratio": 1e-5,
        "stress_tolerance": 1e-4,
        "min_steps": 200,
        "max_steps": 3_000_000,
    },
}

PRESETS: dict[str, dict] = {
    "paper-hydrostatic": {
        "n": 5000,
        "protocol": "hydrostatic",
        "prepare": {"pressure": 10.0, "porosity": 0.167, "mu_prep": 0.06, "fast_pressure": 1000.0},
        "pressures": [10.0, 50.0, 100.0, 200.0, 210.0, 300.0, 400.0, 500.0, 600.0, 800.0, 1000.0],
    },
    "paper-isobaric": {
        "n": 5000,
        "protocol": "isobaric",
        "prepare": {"pressure": 1000.0, "porosity": 0.151, "mu_prep": 0.0, "fast_pressure": None},
        "isobaric": {"p": 1000.0, "q_over_p": 0.1, "dsigma": 10.0, "n_ramp": 10, "n_increments": 1},
    },
    "quick-hydrostatic": {
        "n": 1000,
        "protocol": "hydrostatic",
        "prepare": {"pressure": 10.0, "porosity": 0.167, "mu_prep": 0.06, "fast_pressure": 1000.0},
        "pressures": [10.0, 100.0, 200.0, 210.0, 300.0, 500.0, 1000.0],
    },
    "quick-isobaric": {
        "n": 1000,
        "protocol": "isobaric",
        "prepare": {"pressure": 1000.0, "porosity": 0.151, "mu_prep": 0.0, "fast_pressure": None},
        "isobaric": {"p": 1000.0, "q_over_p": 0.1, "dsigma": 10.0, "n_ramp": 10, "n_increments": 1},
    },
    # The second reading of the paper's isobaric preparation: jammed at 0.01 kN/m as in
    # the hydrostatic test (frictionless, dense), then compressed with friction mu to the
    # test pressure 1 kN/m through the written stage "compress" (states 200, 210, 1000 N/m:
    # the Eq. 4 increment of Fig. 2 on the dense sample comes for free). The jam uses the
    # hydrostatic preset's jam-then-unload route (fast_pressure): a frictionless packing
    # unloaded elastically (p/E ~ 1e-6) to 10 N/m; jamming straight at 10 N/m takes ~25x
    # more steps (README, "Preparation speed"). The frictionless packing at 10 N/m hovers
    # at an unbalanced ratio ~1e-2 under the servo (470 000 steps without settling to the
    # loose 1e-3, N = 1000), so the unloaded jam stops after jam_steps and the frictional
    # relaxation to the full criterion (1e-5) follows.
    "paper-isobaric-compressed": {
        "n": 5000,
        "protocol": "isobaric",
        "prepare": {
            "pressure": 10.0,
            "porosity": 0.151,
            "mu_prep": 0.0,
            "fast_pressure": 1000.0,
            "jam_steps": 40_000,
        },
        "compress": [200.0, 210.0],
        "isobaric": {"p": 1000.0, "q_over_p": 0.1, "dsigma": 10.0, "n_ramp": 10, "n_increments": 1},
    },
    "quick-isobaric-compressed": {
        "n": 1000,
        "protocol": "isobaric",
        "prepare": {
            "pressure": 10.0,
            "porosity": 0.151,
            "mu_prep": 0.0,
            "fast_pressure": 1000.0,
            "jam_steps": 40_000,
        },
        "compress": [200.0, 210.0],
        "isobaric": {"p": 1000.0, "q_over_p": 0.1, "dsigma": 10.0, "n_ramp": 10, "n_increments": 1},
    },
}
# General loading directions (issue #15): the quick-isobaric sample, then principal axes
# rotating by 90 degrees in 5-degree steps at fixed p and q/p = 0.1 (stage "rotate"),
# or a closed hydrostatic load-unload cycle 1 -> 1.1 -> 1 kN/m in 5 + 5 steps.
PRESETS["quick-rotation"] = {
    "n": 1000,
    "protocol": "rotation",
    "prepare": {"pressure": 1000.0, "porosity": 0.151, "mu_prep": 0.0, "fast_pressure": None},
    "isobaric": {"p": 1000.0, "q_over_p": 0.1, "dsigma": 10.0, "n_ramp": 10, "n_increments": 0},
    "path": {"angles": [5.0 * k for k in range(1, 19)]},
}
PRESETS["quick-cycle"] = {
    "n": 1000,
    "protocol": "cycle",
    "prepare": {"pressure": 1000.0, "porosity": 0.151, "mu_prep": 0.0, "fast_pressure": None},
    "path": {"p": 1000.0, "p_max": 1100.0, "n_cycle": 5},
}
for _p in PRESETS.values():
    for _k, _v in _COMMON.items():
        _p.setdefault(_k, copy.deepcopy(_v))

#: How each isobaric preset prepares its sample (the reading of the paper it implements).
READINGS: dict[str, str] = {
    "paper-isobaric": "jammed at the test pressure 1 kN/m (mu_prep = 0)",
    "quick-isobaric": "jammed at the test pressure 1 kN/m (mu_prep = 0)",
    "paper-isobaric-compressed": (
        "jammed at 0.01 kN/m (mu_prep = 0), then compressed with friction mu to 1 kN/m"
    ),
    "quick-isobaric-compressed": (
        "jammed at 0.01 kN/m (mu_prep = 0), then compressed with friction mu to 1 kN/m"
    ),
}
for _p in PRESETS.values():
    for _k, _v in _COMMON.items():
        _p.setdefault(_k, copy.deepcopy(_v))


def _param_names(engine: str = "dem"):
    if engine == "pymunk":
        from sims.pymunk_engine import PymunkParams

        return set(PymunkParams.__dataclass_fields__)
    from sims.dem.engine import DEMParams

    return {f.name for f in fields(DEMParams)}


def _coerce(value: str):
    """Parse a ``--set`` value: JSON (numbers, true/false, null, lists) or a bare string."""
    if not isinstance(value, str):
        return value
    try:
        return json.loads(value)
    except json.JSONDecodeError:
        return value


def _default(key: str, cfg: dict, engine: str):
    """The current value of override ``key`` in ``cfg`` (its type types the override)."""
    if engine == "pymunk":
        from sims.pymunk_engine import PymunkParams as P
    else:
        from sims.dem.engine import DEMParams as P
    params = {f.name: f.default for f in fields(P)}
    if key in params:
        return cfg["params"].get(key, params[key])
    if key == "jam_pressure":
        return cfg["prepare"]["pressure"]
    if key == "jam_ratio":
        return 1.0
    if key in ("porosity", "fast_pressure", "jam_steps"):
        return None  # a number, or null for none
    for section in ("prepare", "equilibrium", "grading", "isobaric", "path"):
        if key in cfg.get(section, {}):
            return cfg[section][key]
    if key == "p":
        return 1.0
    if key in ("pressures", "compress"):
        return [1.0]
    return cfg.get(key, MISSING)


def get_preset(name: str, *, n: int | None = None, overrides: dict | None = None) -> dict:
    """A deep copy of preset ``name`` with ``n`` and parameter overrides applied.

    Overrides are ``{key: value}``: a DEM parameter name (``mu``, ``E``, ``damping``,
    ``relax_method``, ...) sets ``params[key]``; ``porosity``, ``mu_prep``,
    ``pressure`` and ``fast_pressure`` set the preparation; ``unbalanced_ratio``,
    ``stress_tolerance``, ``min_steps``, ``max_steps`` the equilibrium criterion;
    ``rmin``, ``rmax``, ``weighting`` the grading; ``pressures`` (list) the
    hydrostatic states; ``q_over_p``, ``dsigma``, ``n_ramp``, ``n_increments`` the
    isobaric path; ``gas_packing_fraction`` the initial gas. Preparation history:
    ``jam_pressure`` (same as ``pressure``), ``jam_ratio`` (test pressure / jam
    pressure, >= 1: sets the jam pressure from the test pressure), ``compress`` (list of
    intermediate hydrostatic states of the stage ``compress``, N/m).

    Raises InputError for an unknown preset, an unknown key or an invalid value.
    """
    if name not in PRESETS:
        raise InputError(f"unknown preset {name!r}; expected one of {sorted(PRESETS)}")
    cfg = copy.deepcopy(PRESETS[name])
    cfg["name"] = name
    if n is not None:
        if int(n) != n or n < 2:
            raise InputError(f"n must be an integer >= 2, got {n!r}")
        cfg["n"] = int(n)
    ov = dict(overrides or {})
    # engine: "dem" (default) or "pymunk" (rigid discs, walls; sims.pymunk_engine)
    engine = _coerce(ov.pop("engine", cfg.get("engine", "dem")))
    if engine not in ("dem", "pymunk"):
        raise InputError(f"engine must be 'dem' or 'pymunk', got {engine!r}")
    if engine == "pymunk":
        cfg["engine"] = engine
        cfg["params"] = {"mu": cfg["params"].get("mu", 0.5)}  # E, kt: no meaning for rigid
    pnames = _param_names(engine)
    jam_ratio = None
    for key, raw in ov.items():
        v = parse_override(key, raw, _default(key, cfg, engine))
        if key in pnames:
            cfg["params"][key] = v
        elif key in ("porosity", "mu_prep", "pressure", "fast_pressure", "jam_steps"):
            cfg["prepare"][key] = v
        elif key == "jam_pressure":
            cfg["prepare"]["pressure"] = v
        elif key == "jam_ratio" and "isobaric" in cfg:
            jam_ratio = v
        elif key == "compress" and "isobaric" in cfg:
            cfg["compress"] = v
        elif key in cfg.get("path", {}):
            cfg["path"][key] = v
        elif key in ("unbalanced_ratio", "stress_tolerance", "min_steps", "max_steps"):
            cfg["equilibrium"][key] = v
        elif key in ("rmin", "rmax", "weighting"):
            cfg["grading"][key] = v
        elif key == "pressures" and cfg["protocol"] == "hydrostatic":
            cfg["pressures"] = list(v)
        elif (
            key in ("q_over_p", "dsigma", "n_ramp", "n_increments", "p")
            and "isobaric" in cfg
        ):
            cfg["isobaric"][key] = v
        elif key == "gas_packing_fraction":
            cfg[key] = v
        else:
            raise InputError(f"unknown override {key!r} for preset {name!r}")
    if jam_ratio is not None:
        if isinstance(jam_ratio, bool) or not (
            isinstance(jam_ratio, (int, float)) and math.isfinite(jam_ratio) and jam_ratio >= 1
        ):
            raise InputError(f"jam_ratio must be a number >= 1, got {jam_ratio!r}")
        test_p = cfg["isobaric"].get("p", cfg["prepare"]["pressure"])
        cfg["prepare"]["pressure"] = float(test_p) / float(jam_ratio)
    validate(cfg)
    return cfg


def validate(cfg: dict) -> None:
    """Check every value of a preset configuration (InputError before anything runs)."""
    from sims.dem.engine import DEMParams
    from sims.grading import radii_uniform_by_mass
    from sims.protocols import hydrostatic_path, isobaric_path

    try:
        if cfg.get("engine", "dem") == "pymunk":
            from sims.pymunk_engine import preset_params

            preset_params(cfg)
        else:
            DEMParams(**cfg["params"])
    except TypeError as exc:
        raise InputError(f"bad DEM parameters: {exc}") from None
    g = cfg["grading"]
    radii_uniform_by_mass(1, g["rmin"], g["rmax"], weighting=g["weighting"], rng=0)
    Equilibrium(**cfg["equilibrium"])
    prep = cfg["prepare"]
    if not (isinstance(prep["pressure"], (int, float)) and prep["pressure"] > 0):
        raise InputError(f"prepare pressure must be > 0 N/m, got {prep['pressure']!r}")
    phi = prep.get("porosity")
    if phi is not None and not (isinstance(phi, (int, float)) and 0 < phi < 1):
        raise InputError(f"porosity must lie in (0, 1), got {phi!r}")
    js = prep.get("jam_steps")
    if js is not None:
        if isinstance(js, bool) or not isinstance(js, (int, float)) or js != int(js) or js < 1:
            raise InputError(f"jam_steps must be an integer >= 1 or null, got {js!r}")
        prep["jam_steps"] = int(js)  # a --set value arrives as a JSON number
    mp = prep.get("mu_prep")
    if mp != "auto" and not (isinstance(mp, (int, float)) and mp >= 0):
        raise InputError(f"mu_prep must be >= 0 or 'auto', got {mp!r}")
    comp = cfg.get("compress", [])
    if not isinstance(comp, (list, tuple)) or not all(
        isinstance(c, (int, float)) and not isinstance(c, bool) and c > 0 for c in comp
    ):
        raise InputError(f"compress must be a list of pressures > 0 N/m, got {comp!r}")
    gp = cfg["gas_packing_fraction"]
    if not (isinstance(gp, (int, float)) and 0 < gp < 0.55):
        raise InputError(f"gas_packing_fraction must lie in (0, 0.55), got {gp!r}")
    build_path(cfg)  # validates the path values
    _ = (hydrostatic_path, isobaric_path)


def build_path(cfg: dict):
    """The loading path (list of :class:`sims.protocols.State`) of a configuration."""
    from sims.protocols import hydrostatic_path, isobaric_path

    if cfg["protocol"] == "hydrostatic":
        ps = list(cfg["pressures"])
        # the first state equals the preparation pressure: written as the prepared frame
        if ps and abs(ps[0] - cfg["prepare"]["pressure"]) <= 1e-12 * ps[0]:
            ps = ps[1:]
        return hydrostatic_path(ps) if ps else []
    if cfg["protocol"] == "cycle":
        from sims.protocols import cycle_path

        pc = cfg["path"]
        return compress_path(cfg["prepare"]["pressure"], pc["p"], cfg.get("compress", [])) + (
            cycle_path(pc["p"], pc["p_max"], pc["n_cycle"])
        )
    if cfg["protocol"] == "rotation":
        from sims.protocols import rotation_path

        iso = cfg["isobaric"]
        test_p = iso.get("p", cfg["prepare"]["pressure"])
        return (
            compress_path(cfg["prepare"]["pressure"], test_p, cfg.get("compress", []))
            + isobaric_path(test_p, iso["q_over_p"], iso["dsigma"], n_ramp=iso["n_ramp"],
                            n_increments=iso["n_increments"])
            + rotation_path(test_p, iso["q_over_p"], cfg["path"]["angles"])
        )
    iso = cfg["isobaric"]
    test_p = iso.get("p", cfg["prepare"]["pressure"])
    return compress_path(cfg["prepare"]["pressure"], test_p, cfg.get("compress", [])) + (
        isobaric_path(
            test_p,
            iso["q_over_p"],
            iso["dsigma"],
            n_ramp=iso["n_ramp"],
            n_increments=iso["n_increments"],
        )
    )


def compress_path(jam_pressure: float, test_pressure: float, states=()) -> list:
    """The stage ``compress``: hydrostatic states from the jam to the test pressure.

    Parameters
    ----------
    jam_pressure, test_pressure : float, N/m
    states : sequence of float, N/m
        Intermediate states; only those strictly between the two pressures are kept.

    Returns
    -------
    list of sims.protocols.State
        Empty when the sample is jammed at the test pressure (the paper-isobaric
        reading), else the kept states in increasing order and ``test_pressure``, each
        written with stage ``"compress"``.

    Examples
    --------
    >>> [s.target.sxx for s in compress_path(10.0, 1000.0, [200.0, 210.0])]
    [200.0, 210.0, 1000.0]
    >>> compress_path(1000.0, 1000.0, [200.0])
    []
    """
    from sims.protocols import hydrostatic_path

    jam, test = float(jam_pressure), float(test_pressure)
    if abs(test - jam) <= 1e-12 * test:
        return []
    if jam > test:
        raise InputError(
            f"jam pressure {jam:g} N/m exceeds the test pressure {test:g} N/m; "
            "the compress stage only loads"
        )
    mid = sorted(float(c) for c in states if jam < float(c) < test)
    return hydrostatic_path([*mid, test], stage="compress")


def make_engine(cfg: dict, seed: int, *, threads: int = 1):
    """The DEM engine holding the initial random gas of a configuration."""
    if cfg.get("engine", "dem") == "pymunk":
        from sims.pymunk_engine import make_preset_engine

        return make_preset_engine(cfg, seed)
    from sims.dem.engine import DEMEngine, DEMParams, make_gas
    from sims.grading import radii_uniform_by_mass

    rng = np.random.default_rng(seed)
    g = cfg["grading"]
    radii = radii_uniform_by_mass(cfg["n"], g["rmin"], g["rmax"], weighting=g["weighting"], rng=rng)
    pos, box = make_gas(radii, cfg["gas_packing_fraction"], rng=rng)
    meta = {"seed": int(seed), "preset": cfg["name"], "grading": g, "n_particles": int(cfg["n"])}
    return DEMEngine(pos, radii, box, DEMParams(**cfg["params"]), threads=threads, metadata=meta)


def checkpoint_path(out) -> Path:
    """The checkpoint file kept next to trajectory ``out``."""
    out = Path(out)
    return out.with_name(out.name + ".ckpt.npz")


def _save_checkpoint(path: Path, engine, info: dict) -> None:
    """Write the checkpoint atomically (temporary file, fsync, rename; removed on error)."""
    st = engine.state_dict()
    st["runner_json"] = json.dumps(info)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **st)
            fh.flush()


def _load_checkpoint(path: Path) -> dict:
    """The arrays of a checkpoint; a damaged file is one FileFormatError naming it."""
    import zipfile

    hint = "remove it (or use --force) to start over"
    if not zipfile.is_zipfile(path):
        raise FileFormatError(
            f"checkpoint {display(path)} is damaged (not a complete .npz archive: truncated "
            f"or overwritten); {hint}"
        )
    try:
        with np.load(path, allow_pickle=False) as z:
            st = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        reason = type(exc).__name__ if "pickle" in str(exc) else str(exc).splitlines()[0]
        raise FileFormatError(
            f"checkpoint {display(path)} is damaged ({reason}); {hint}"
        ) from None
    except Exception as exc:  # zlib.error, CRC errors of a corrupt member
        raise FileFormatError(
            f"checkpoint {display(path)} is damaged ({type(exc).__name__}); {hint}"
        ) from None
    if "runner_json" not in st:
        raise FileFormatError(f"checkpoint {display(path)} is not a forcenet checkpoint; {hint}")
    return st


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
                _save_checkpoint(self._ckpt, self._engine, info)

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
    import inspect

    p0 = cfg["prepare"]
    auto = p0.get("mu_prep", "auto") == "auto" and p0.get("porosity") is not None
    try:
        ok = "resume_start" in inspect.signature(engine.relax).parameters
    except (TypeError, ValueError):
        ok = False
    return ok and hasattr(engine, "step") and not auto


def expected_frames(cfg: dict) -> int:
    """Number of frames a complete run of configuration ``cfg`` writes."""
    return 1 + sum(1 for st in build_path(cfg) if st.write)


def _frame_count(out: Path) -> int | None:
    """Frames in the GSD file ``out``, or None when it cannot be read as one."""
    import gsd.hoomd

    try:
        with gsd.hoomd.open(str(out), "r") as t:
            return len(t)
    except Exception:  # noqa: BLE001 - any unreadable file counts as "not empty"
        return None


def _complete(out: Path, cfg: dict, seed: int) -> int | None:
    """Frames of ``out`` if it is a complete run of ``cfg`` with ``seed``, else None."""
    import forcenet

    try:
        with forcenet.open(out) as t:
            n = len(t)
            if n != expected_frames(cfg) or t.incomplete_frames:
                return None
            first, last = t[0].metadata, t[-1].metadata
    except (FileFormatError, OSError):
        return None
    same = first.get("preset") == cfg["name"] and first.get("seed") == int(seed)
    same = same and first.get("n_particles", cfg["n"]) == cfg["n"]
    return n if same and last.get("state_index") == len(build_path(cfg)) - 1 else None


def run_preset(name: str, *, seed: int, out, resume: bool = False, force: bool = False, **kw):
    """Run preset ``name`` into the GSD trajectory ``out``, never losing earlier data.

    Parameters
    ----------
    name : str
        One of :data:`PRESETS`.
    seed : int
        Seeds the grading and the initial gas (written into every frame).
    out : path
        Trajectory file; the checkpoint ``<out>.ckpt.npz`` sits next to it (written
        atomically at every state and, during the preparation, at the engine's checks)
        and is removed when the run completes. ``<out>.lock`` is held for the run.
    resume : bool
        Continue from the checkpoint. A complete ``out`` without a checkpoint is left
        as it is (the result has ``"complete": True``).
    force : bool
        Replace an existing ``out``: the new run is written to ``.<out>.new.gsd`` and
        renamed onto ``out`` only when complete, so the old frames survive a kill.
    **kw
        ``n``, ``threads``, ``overrides``, ``progress``, ... of the run itself.

    Returns
    -------
    dict
        ``frames``, ``out``, ``preparation`` (PrepareResult dict), ``config``, and
        ``complete`` (True when ``resume`` found the run already complete).

    Raises
    ------
    OutputExistsError
        ``out`` exists, without ``resume`` or ``force``.
    LockedError
        Another process is writing ``out``.
    FileFormatError
        A damaged checkpoint, or ``resume`` of an incomplete file without checkpoint.
    """
    out = Path(out)
    cfg = get_preset(name, n=kw.get("n"), overrides=kw.get("overrides"))  # bad input first
    staged = out.with_name(f".{out.name}.new.gsd")
    with OutputLock(out):
        if resume and checkpoint_path(staged).exists():
            target = staged
        elif resume and checkpoint_path(out).exists():
            target = out
        elif resume and out.exists() and _frame_count(out) == 0:
            target = out  # killed before its first frame and checkpoint: nothing to lose
        elif resume and out.exists():
            frames = _complete(out, cfg, seed)
            if frames is None:
                raise FileFormatError(
                    f"{display(out)}: cannot resume: no checkpoint "
                    f"{display(checkpoint_path(out))} and the file is not a complete run of "
                    f"{name} with seed {seed}; use --force to start over"
                )
            return {"frames": frames, "out": str(out), "complete": True, "config": cfg,
                    "preparation": {}}
        elif out.exists() and not force:
            raise OutputExistsError(
                f"{display(out)}: already exists (use --resume to continue it or --force "
                "to replace it)"
            )
        elif out.exists():
            for p in (staged, checkpoint_path(staged)):
                p.unlink(missing_ok=True)
            target = staged
        else:
            target = out
        res = _run_preset(name, seed=seed, out=target, resume=resume, **kw)
        if target != out:
            os.replace(target, out)
            checkpoint_path(out).unlink(missing_ok=True)  # of the replaced run, if any
        return {**res, "out": str(out), "complete": False}


def _run_preset(
    name: str,
    *,
    seed: int,
    out,
    n: int | None = None,
    threads: int = 1,
    resume: bool = False,
    overrides: dict | None = None,
    progress: bool = False,
    prep_cache=None,
) -> dict:
    """Run preset ``name`` into the GSD trajectory ``out``.

    Parameters
    ----------
    name : str
        One of :data:`PRESETS`.
    seed : int
        Seeds the grading and the initial gas (written into every frame).
    out : path
        Trajectory file; the checkpoint ``<out>.ckpt.npz`` sits next to it and is
        removed when the run completes.
    n : int, optional
        Number of particles (default: the preset's).
    threads : int
    resume : bool
        Continue from the checkpoint if there is one (else start afresh).
    overrides : dict, optional
        See :func:`get_preset`.
    progress : bool
        Show a tqdm progress bar (state k of n, p, unbalanced ratio, ETA).
    prep_cache : path, optional
        Directory of prepared packings: a run whose preparation (N, grading, model
        parameters, preparation, gas, equilibrium criterion, engine, seed: see
        :func:`preparation_key`) was done before loads it instead of preparing again.
        The loaded state is the engine's exact state, so the trajectory is bitwise the
        one an uncached run writes.

    Returns
    -------
    dict
        ``frames``, ``out``, ``preparation`` (PrepareResult dict), ``config``.
    """
    from forcenet.io.gsd import TrajectoryWriter
    from sims.protocols import PrepareResult, porosity_metadata, prepare, run_path

    if int(seed) != seed or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    if int(threads) != threads or threads < 1:
        raise InputError(f"threads must be an integer >= 1, got {threads!r}")
    cfg = get_preset(name, n=n, overrides=overrides)
    out = Path(out)
    ckpt = checkpoint_path(out)
    crit = Equilibrium(**cfg["equilibrium"])
    path = build_path(cfg)
    total = len(path) + 1
    bar = None
    if progress:
        from forcenet._progress import progress_bar

        bar = progress_bar(total=total, desc=name, unit="state")

    def show(d, k=None):
        if bar is not None:
            p = 0.5 * (d["sigma_xx"] + d["sigma_yy"])
            bar.set_postfix_str(
                f"state {(k or 0) + 1}/{total} p={p:.4g} N/m "
                f"unbalanced={d['unbalanced_ratio']:.2e}",
                refresh=True,
            )

    engine = make_engine(cfg, int(seed), threads=int(threads))
    start = 0
    prep = None
    mode = "w"
    prep_resume = None
    if resume and ckpt.exists():  # killed during the preparation: continue it
        st = _load_checkpoint(ckpt)
        info = json.loads(str(st.pop("runner_json")))
        if info.get("preparing"):
            if info.get("config") != json.loads(json.dumps(cfg)) or info.get("seed") != seed:
                raise InputError(
                    f"checkpoint {ckpt} belongs to a different run (preset, seed "
                    f"or parameters differ); remove it or change --out"
                )
            prep_resume = (st, info)
    if resume and ckpt.exists() and prep_resume is None:
        st = _load_checkpoint(ckpt)
        info = json.loads(str(st.pop("runner_json")))
        if info.get("config") != json.loads(json.dumps(cfg)) or info.get("seed") != seed:
            raise InputError(
                f"checkpoint {ckpt} belongs to a different run (preset, seed "
                f"or parameters differ); remove it or change --out"
            )
        engine.load_state_dict(st)
        engine.threads = int(threads)
        prep = PrepareResult(**info["preparation"])
        start = int(info["next_state"])
        frames_done = int(info["frames"])
        import forcenet

        have = 0
        if out.exists():
            with forcenet.open(out) as tr:
                have = len(tr)
        if have == frames_done - 1:  # killed between checkpoint and frame write
            with TrajectoryWriter(out, mode="a" if have else "w") as w:
                w.append(_frame(engine, info["last_frame_meta"]))
        elif have != frames_done:
            raise FileFormatError(
                f"{out} holds {have} frames but the checkpoint expects {frames_done}; cannot resume"
            )
        mode = "a"
        if bar is not None:
            bar.update(start + 1)
    common = {"preset": name, "seed": int(seed)}
    with TrajectoryWriter(out, mode=mode) as writer:
        if prep is None:
            p0 = cfg["prepare"]
            cached = _load_prepared(prep_cache, cfg, int(seed), engine)
            if cached is not None:
                prep = PrepareResult(**cached)
            else:
                prep_engine = engine
                if _checkpointable(engine, cfg):
                    base = {"config": cfg, "seed": int(seed)}
                    prep_engine = _CheckpointedPreparation(
                        engine, ckpt, base, int(threads), prep_resume
                    )
                prep = prepare(
                    prep_engine,
                    p0["pressure"],
                    porosity=p0.get("porosity"),
                    mu_prep=p0.get("mu_prep", "auto"),
                    fast_pressure=p0.get("fast_pressure"),
                    criterion=crit,
                    progress=show,
                    jam_steps=p0.get("jam_steps"),
                )
                _store_prepared(prep_cache, cfg, int(seed), engine, prep.to_dict())
            meta = {**common, **porosity_metadata(prep), "stage": "prepare", "state_index": -1}
            info = {
                "config": cfg,
                "seed": int(seed),
                "preparation": prep.to_dict(),
                "next_state": 0,
                "frames": 1,
                "last_frame_meta": meta,
            }
            _save_checkpoint(ckpt, engine, info)
            writer.append(_frame(engine, meta))
            if bar is not None:
                bar.update(1)
        pmeta = {**common, **porosity_metadata(prep)}
        nframes = [int(json.loads(str(np.load(ckpt)["runner_json"]))["frames"])]

        def on_state(k, st, snap):
            meta = {**pmeta, "stage": st.stage, "state_index": k}
            nframes[0] += 1 if st.write else 0
            info = {
                "config": cfg,
                "seed": int(seed),
                "preparation": prep.to_dict(),
                "next_state": k + 1,
                "frames": nframes[0],
                "last_frame_meta": meta,
            }
            _save_checkpoint(ckpt, engine, info)
            if st.write:
                writer.append(_frame(engine, meta))
            if bar is not None:
                bar.update(1)

        run_path(
            engine,
            path,
            criterion=crit,
            writer=None,
            start=start,
            on_state=on_state,
            progress=lambda k, st, d: show(d, k + 1),
        )
    if bar is not None:
        bar.close()
    ckpt.unlink(missing_ok=True)
    return {"frames": nframes[0], "out": str(out), "preparation": prep.to_dict(), "config": cfg}


def preparation_key(cfg: dict, seed: int) -> str:
    """Hash of everything a prepared packing depends on (not the loading path).

    Two configurations with the same key give the same packing bit for bit: N, the
    grading, the model parameters (the final relaxation uses ``mu``), the preparation
    (jam pressure, porosity target, ``mu_prep``, ``fast_pressure``), the initial gas,
    the equilibrium criterion, the engine and the seed.

    Examples
    --------
    >>> a = get_preset("quick-isobaric")
    >>> b = get_preset("quick-isobaric", overrides={"dsigma": 20.0})
    >>> preparation_key(a, 1) == preparation_key(b, 1) != preparation_key(a, 2)
    True
    """
    import hashlib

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
    st = _load_checkpoint(path)
    info = json.loads(str(st.pop("runner_json")))
    # keep this run's own metadata (preset name) and thread count, not the cached run's
    threads, meta = getattr(engine, "threads", None), getattr(engine, "metadata", None)
    engine.load_state_dict(st)
    if threads is not None:
        engine.threads = threads
    if meta is not None:
        engine.metadata = meta
    return info["preparation"]


def _store_prepared(cache, cfg: dict, seed: int, engine, prep: dict) -> None:
    if cache is None:
        return
    Path(cache).mkdir(parents=True, exist_ok=True)
    path = Path(cache) / f"prep-{preparation_key(cfg, seed)}.npz"
    _save_checkpoint(path, engine, {"preparation": prep, "seed": int(seed)})


def _frame(engine, meta: dict):
    from sims.protocols import annotate

    return annotate(engine.snapshot(), **meta)

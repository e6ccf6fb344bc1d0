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

The package: :mod:`~sims.presets.table` (the preset table, :func:`get_preset` with
overrides, :func:`validate`), :mod:`~sims.presets.loading` (the loading path of a
configuration), :mod:`~sims.presets.runner` (:func:`run_preset`: the output file, the
stages of a run, resume), ``_preparation`` (the preparation stage: the cache of prepared
packings keyed by :func:`preparation_key`, checkpoints during the preparation) and
``_checkpoint`` (the checkpoint file).
"""

from sims.presets._checkpoint import (
    checkpoint_path,
    load_checkpoint,
    read_checkpoint,
    restore_checkpointed_frames,
    save_checkpoint,
)
from sims.presets._preparation import CHECKPOINT_SECONDS as CHECKPOINT_SECONDS
from sims.presets._preparation import preparation_key
from sims.presets.loading import build_path, compress_path
from sims.presets.loading import expected_frames as expected_frames
from sims.presets.runner import make_engine, run_preset
from sims.presets.table import MAX_PARTICLES, PRESETS, READINGS, get_preset
from sims.presets.table import validate as validate

__all__ = [
    "MAX_PARTICLES",
    "PRESETS",
    "READINGS",
    "get_preset",
    "build_path",
    "compress_path",
    "preparation_key",
    "make_engine",
    "run_preset",
    "checkpoint_path",
    "load_checkpoint",
    "read_checkpoint",
    "restore_checkpointed_frames",
    "save_checkpoint",
]

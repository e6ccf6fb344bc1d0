"""Rigid discs in a box with four pressure-controlled walls (code in :mod:`.engine`)."""

from sims.pymunk_engine.engine import (
    WALL_NAMES as WALL_NAMES,
)
from sims.pymunk_engine.engine import (
    IndeterminacyResult,
    PymunkEngine,
    PymunkParams,
    make_preset_engine,
    prepare,
    preset_params,
    random_gas,
)

__all__ = [
    "PymunkParams",
    "PymunkEngine",
    "IndeterminacyResult",
    "random_gas",
    "prepare",
    "preset_params",
    "make_preset_engine",
]

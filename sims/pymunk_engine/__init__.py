"""Rigid discs in a box with four pressure-controlled walls, on pymunk (Chipmunk2D).

:class:`PymunkEngine` implements :class:`sims.base.Engine` with Chipmunk's
iterated-impulse contact solver: contacts are rigid (no overlap law), friction is
Coulomb, and the force of a contact is the impulse the solver applied during the last
step divided by the time step. It is fast and it is what a "pymunk disc sim" gives,
but a rigid frictional packing is hyperstatic: many force sets balance the same
geometry, and the solver returns one that depends on its history (warm starting).
:meth:`PymunkEngine.indeterminacy` measures that by re-solving the frozen geometry
from cold impulses and with another iteration count.

Why no periodic cell: Chipmunk has no periodic space. Copies of a disc across the
seam (ghost bodies) are separate bodies, so a contact across the seam acts on the
ghost rather than the disc (action-reaction between the two copies breaks) and the
torque and friction of an offset shape are wrong. Boundaries are therefore four
walls: two vertical walls (``x``) and two horizontal walls (``y``), each a
translating body whose applied force is ``sigma * current wall length``.

Units: everything public is SI (m, kg, s, N, N/m for 2D stress). Inside Chipmunk
lengths are in mean diameters, masses in mean disc masses and stresses in
``p_ref``, so its tolerances (slop, bias) mean the same thing at any scale.

Examples
--------
>>> from sims.pymunk_engine import prepare
>>> eng = prepare(60, 1000.0, seed=1)                       # doctest: +SKIP
>>> snap = eng.snapshot()                                   # doctest: +SKIP
"""

# Modules: params (PymunkParams), gas (random_gas), walls (servo-controlled walls),
# forces (contacts and stresses read from the arbiters with pymunk.batch),
# indeterminacy (re-solves from cold impulses), engine (PymunkEngine), packing
# (compression to a packing and the sims.presets hooks).
from sims.pymunk_engine.engine import PymunkEngine
from sims.pymunk_engine.gas import random_gas
from sims.pymunk_engine.indeterminacy import IndeterminacyResult
from sims.pymunk_engine.packing import make_preset_engine, prepare, preset_params
from sims.pymunk_engine.params import PymunkParams
from sims.pymunk_engine.walls import WALL_NAMES as WALL_NAMES  # not in __all__, as before

__all__ = [
    "PymunkParams",
    "PymunkEngine",
    "IndeterminacyResult",
    "random_gas",
    "prepare",
    "preset_params",
    "make_preset_engine",
]

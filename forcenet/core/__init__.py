"""The data model: the periodic cell, the contacts of one state, a state, and the
matching of contacts between two states.

Every analysis takes these objects; nothing here imports an analysis or a file format.
:mod:`forcenet.core.vec2` (2D vector arithmetic whose rounding does not depend on the
CPU) is a namespace of its own: ``vec2.norm``, ``vec2.row_dot``, ...
"""

from forcenet.core import vec2
from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet, prune_rattlers
from forcenet.core.matching import (
    MAX_DISPLACEMENT,
    ContactMatch,
    check_same_system,
    match_contacts,
)
from forcenet.core.snapshot import (
    Snapshot,
    check_cell_holds,
    coordination_number,
    love_weber_stress,
    porosity,
)

__all__ = [
    "Box",
    "ContactSet",
    "prune_rattlers",
    "MAX_DISPLACEMENT",
    "ContactMatch",
    "check_same_system",
    "match_contacts",
    "Snapshot",
    "check_cell_holds",
    "coordination_number",
    "love_weber_stress",
    "porosity",
    "vec2",
]

"""forcenet: granular contact-force networks as weighted dynamic networks.

The data flow is ``sims -> trajectory file (GSD) -> forcenet.snapshot ->
graph / growth / attachment / models / tails -> results -> plot / report``.
"""

from forcenet.box import Box
from forcenet.contacts import ContactSet
from forcenet.snapshot import Snapshot, love_weber_stress

__version__ = "0.1.0"

__all__ = ["Box", "ContactSet", "Snapshot", "love_weber_stress", "open", "__version__"]


def open(path, mode: str = "r"):  # noqa: A001 - mirrors gsd.hoomd.open
    """Open a forcenet GSD trajectory as a lazy sequence of Snapshots.

    See :func:`forcenet.io.open_trajectory`.
    """
    from forcenet.io import open_trajectory

    return open_trajectory(path, mode)

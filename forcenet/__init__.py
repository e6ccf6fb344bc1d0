"""forcenet: granular contact-force networks as weighted dynamic networks.

The data flow is ``sims -> trajectory file (GSD) -> forcenet.core.snapshot ->
network / growth / tails / stiffness -> results -> plot / report``; the layers and
the import rule are described in ``docs/architecture.md``.
"""

from forcenet._version import __version__
from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot, love_weber_stress
from forcenet.io.gsd import open_trajectory

# `open` is public as `forcenet.open` but left out of __all__: `from forcenet import *`
# must not replace the built-in open
__all__ = ["Box", "ContactSet", "Snapshot", "love_weber_stress", "__version__"]


def open(path, mode: str = "r"):  # noqa: A001 - mirrors gsd.hoomd.open
    """Open a forcenet GSD trajectory as a lazy sequence of Snapshots.

    See :func:`forcenet.io.gsd.open_trajectory`.

    Parameters
    ----------
    path : str or path-like
        The trajectory file.
    mode : {"r", "w", "x", "a"}
        ``"r"`` (default) reads; ``"w"``, ``"x"`` and ``"a"`` return a writer.

    Returns
    -------
    Trajectory or TrajectoryWriter
        A lazy read-only sequence of Snapshots, or a writer (both are context managers).

    Raises
    ------
    FileFormatError
        Missing, truncated, corrupt or non-GSD file.
    SchemaError
        A GSD file that is not a forcenet trajectory, or of an unsupported version.
    InputError
        If ``mode`` is not one of the four.
    """
    return open_trajectory(path, mode)

"""Sample trajectories shipped inside the package.

Two small runs of forcenet's own DEM engine (N = 1000 discs, forcenet schema 1.0),
installed with the wheel so that the examples and the README work after
``pip install forcenet`` as well as in a checkout (where ``data/quick-*.gsd`` point at
these files):

============================  =======  ====================================================
name                          frames   states
============================  =======  ====================================================
``quick-hydrostatic``         7        prepared at p = 10 N/m, then p = 100, 200, 210, 300,
                                       500, 1000 N/m (frames 2 -> 3: the paper's Fig. 2)
``quick-isobaric``            12       prepared at p = 1000 N/m, isobaric ramp to q/p = 0.1,
                                       one increment d sigma_y = -d sigma_x = 10 N/m
============================  =======  ====================================================

Each file is what ``forcenet simulate --preset NAME --seed 1`` writes (bitwise, on any
x86-64 CPU; ``data/README.md`` in the source tree gives the provenance).

Examples
--------
>>> from forcenet import datasets
>>> datasets.names()
('quick-hydrostatic', 'quick-isobaric')
>>> with datasets.open_dataset("quick-hydrostatic") as traj:
...     len(traj), round(traj[3].pressure)
(7, 210)
"""

from __future__ import annotations

import difflib
import os
from importlib import resources

from forcenet.errors import InputError

__all__ = ["DESCRIPTIONS", "names", "path", "open_dataset"]

#: One-line description of each shipped trajectory, by name.
DESCRIPTIONS = {
    "quick-hydrostatic": (
        "N = 1000, 7 frames: prepared at p = 10 N/m, then hydrostatic states 100, 200, "
        "210, 300, 500, 1000 N/m (frames 2 -> 3: the paper's Fig. 2 increment)"
    ),
    "quick-isobaric": (
        "N = 1000, 12 frames: prepared at p = 1000 N/m, isobaric ramp to q/p = 0.1, "
        "one increment d sigma_y = -d sigma_x = 10 N/m"
    ),
}


def names() -> tuple[str, ...]:
    """Names of the shipped trajectories.

    Returns
    -------
    tuple of str
        Names accepted by :func:`path` and :func:`open_dataset`.
    """
    return tuple(DESCRIPTIONS)


def path(name: str) -> str:
    """Path of a shipped trajectory file.

    Parameters
    ----------
    name : str
        One of :func:`names` (with or without the ``.gsd`` suffix).

    Returns
    -------
    str
        Absolute path of the GSD file inside the installed package.

    Raises
    ------
    InputError
        If ``name`` is not a shipped trajectory (the message suggests the closest name).
    """
    key = str(name)
    if key.endswith(".gsd"):
        key = key[: -len(".gsd")]
    if key not in DESCRIPTIONS:
        close = difflib.get_close_matches(key, names(), n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise InputError(f"no shipped dataset {name!r}; {hint}expected one of {', '.join(names())}")
    file = resources.files(__name__).joinpath(f"{key}.gsd")
    p = os.fspath(file)
    if not os.path.isfile(p):
        raise InputError(f"{p}: the shipped dataset {key!r} is missing from this installation")
    return p


def open_dataset(name: str):
    """Open a shipped trajectory as a lazy sequence of Snapshots.

    Parameters
    ----------
    name : str
        One of :func:`names`.

    Returns
    -------
    Trajectory
        As :func:`forcenet.open` returns it (a context manager; close it when done).

    Raises
    ------
    InputError
        If ``name`` is not a shipped trajectory.
    """
    from forcenet.io.gsd import open_trajectory

    return open_trajectory(path(name))

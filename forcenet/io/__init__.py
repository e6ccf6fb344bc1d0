"""Reading and writing states: forcenet's GSD trajectories, other codes' output, and
seeded synthetic systems.

- :mod:`forcenet.io.gsd` - crash-safe GSD trajectories (schema in ``docs/schema.md``);
- :mod:`forcenet.io.lammps`, :mod:`forcenet.io.csv`, :mod:`forcenet.io.yade`,
  :mod:`forcenet.io.pegs`, :mod:`forcenet.io.hoomd` - importers (``docs/importers.md``);
- :mod:`forcenet.io.synthetic` - seeded synthetic packings for tests and docs.
"""

from forcenet.io._common import check_snapshot
from forcenet.io.csv import read_csv, write_csv
from forcenet.io.gsd import (
    SCHEMA_NAME,
    SCHEMA_VERSION,
    Trajectory,
    TrajectoryView,
    TrajectoryWriter,
    open_trajectory,
    read_snapshot,
    trajectory_digest,
    write_trajectory,
)
from forcenet.io.hoomd import read_hoomd
from forcenet.io.lammps import LAMMPS_PAIR_COLUMNS, DumpFrame, read_lammps, read_lammps_dump
from forcenet.io.pegs import PEGS_FIELDS, read_pegs
from forcenet.io.synthetic import make_packing, make_scaled_trajectory, scaled_sequence
from forcenet.io.yade import YADE_COLUMNS, VTKData, read_legacy_vtk, read_yade

__all__ = [
    "SCHEMA_NAME",
    "SCHEMA_VERSION",
    "Trajectory",
    "TrajectoryView",
    "TrajectoryWriter",
    "open_trajectory",
    "read_snapshot",
    "write_trajectory",
    "trajectory_digest",
    "LAMMPS_PAIR_COLUMNS",
    "DumpFrame",
    "read_lammps",
    "read_lammps_dump",
    "read_yade",
    "read_legacy_vtk",
    "read_pegs",
    "read_hoomd",
    "read_csv",
    "write_csv",
    "check_snapshot",
    "PEGS_FIELDS",
    "YADE_COLUMNS",
    "VTKData",
    "make_packing",
    "make_scaled_trajectory",
    "scaled_sequence",
]

"""Crash-safe GSD trajectories of :class:`~forcenet.core.snapshot.Snapshot` frames.

A forcenet trajectory is a GSD file of the ``hoomd`` schema (version 1.4), so
``gsd.hoomd.open`` and OVITO read its particles (float32 positions with ``z = 0``,
diameters, a 2D box) and its contacts (as bonds). The exact float64 state of every
frame lives beside it, in ``log/forcenet/...`` chunks of the versioned ``forcenet``
schema (``docs/schema.md``): positions, radii, velocities, angular velocities,
box, every :class:`~forcenet.core.contacts.ContactSet` field, stresses, step and time,
JSON-encoded diagnostics and metadata, the ``Snapshot.extra`` arrays and a CRC-32
checksum written last, which marks the frame as complete.

Writing appends one frame per :meth:`TrajectoryWriter.append` and flushes it: a
process killed at any moment leaves a file whose flushed frames all read back.

Examples
--------
>>> import tempfile, os, forcenet
>>> from forcenet.io.synthetic import make_scaled_trajectory
>>> path = os.path.join(tempfile.mkdtemp(), "t.gsd")
>>> frames = make_scaled_trajectory([100.0, 200.0], n=30, seed=1)
>>> with TrajectoryWriter(path) as w:
...     for s in frames:
...         w.append(s)
>>> with forcenet.open(path) as traj:
...     print(len(traj), traj[-1].pressure == frames[-1].pressure)
2 True
"""

from __future__ import annotations

import json
import math
import operator
import os
import warnings
from collections.abc import Iterator, Mapping, Sequence

import numpy as np

from forcenet._safeio import atomic_path, display, file_mode
from forcenet._version import __version__
from forcenet.core.box import Box
from forcenet.core.contacts import ContactSet
from forcenet.core.snapshot import Snapshot
from forcenet.errors import FileFormatError, InputError, SchemaError
from forcenet.io._gsdformat import (
    _CONTACT_FIELDS,
    HOOMD_SCHEMA_VERSION,
    PREFIX,
    SCHEMA_NAME,
    SCHEMA_VERSION,
    _checksum,
    _decode_json,
    _forcenet_chunks,
    _hoomd_chunks,
    _validated_snapshot,
)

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
]


def _gsd():
    import gsd.fl

    return gsd.fl


# -- reading ------------------------------------------------------------------------------
def _gsd_name(path: str, flags: int = os.O_RDONLY):
    """A name gsd can open for ``path``, and a descriptor to close after opening (or None).

    gsd encodes file names as UTF-8; a name with undecodable bytes (a ``surrogateescape``
    str) is opened here and handed to gsd as ``/proc/self/fd/N`` (Linux).
    """
    try:
        path.encode("utf-8")
        return path, None
    except UnicodeEncodeError:
        pass
    if not os.path.isdir("/proc/self/fd"):
        raise FileFormatError(f"{display(path)}: file name is not valid UTF-8") from None
    fd = os.open(path, flags, 0o666)
    return f"/proc/self/fd/{fd}", fd


def _open_gsd(path: str):
    """Open ``path`` read-only with gsd.fl, turning gsd's errors into FileFormatError."""
    if not os.path.exists(path):
        raise FileFormatError(f"{display(path)}: no such file")
    if os.path.isdir(path):
        raise FileFormatError(f"{display(path)}: is a directory, expected a GSD trajectory file")
    fd = None
    try:
        name, fd = _gsd_name(path)
        f = _gsd().open(name, "r")
    except RuntimeError as exc:
        text = str(exc)
        if text.startswith("Not a GSD file"):
            raise FileFormatError(
                f"{path}: not a GSD file (missing, bad or truncated GSD header)"
            ) from None
        if text.startswith("Corrupt GSD file"):
            raise FileFormatError(
                f"{path}: truncated or corrupt GSD file (gsd: its index points past the end "
                "of the data, as in a copy cut short)"
            ) from None
        raise FileFormatError(f"{path}: cannot read GSD file ({text})") from None
    except OSError as exc:
        raise FileFormatError(f"{display(path)}: cannot open ({exc.strerror or exc})") from None
    finally:
        if fd is not None:
            os.close(fd)
    if f.schema != "hoomd":
        f.close()
        raise SchemaError(
            f"{path}: GSD schema is {f.schema!r}, expected 'hoomd' with forcenet chunks"
        )
    return f


def _read_chunk(path: str, f, frame: int, name: str) -> np.ndarray:
    """``f.read_chunk`` with gsd's errors (and absurd sizes from a damaged index) as
    FileFormatError."""
    try:
        return f.read_chunk(frame, name)
    except MemoryError:
        raise FileFormatError(
            f"{path}: frame {frame} chunk {name} claims an impossible size (damaged index)"
        ) from None
    except (RuntimeError, OSError, ValueError, KeyError) as exc:
        raise FileFormatError(
            f"{path}: frame {frame} chunk {name} cannot be read (corrupt file: {exc})"
        ) from None


def _check_schema(path: str, f, frame: int) -> tuple[int, int]:
    name = PREFIX + "schema"
    if not f.chunk_exists(frame, name):
        raise SchemaError(
            f"{path}: frame {frame} has no {name} chunk; not a forcenet trajectory "
            "(a plain HOOMD/GSD file? import it with `forcenet convert OUT.gsd --from hoomd "
            "FILE --param kn=N_PER_M`)"
        )
    try:
        info = _decode_json(_read_chunk(path, f, frame, name))
        got, version = info["name"], tuple(int(v) for v in info["version"])
    except (ValueError, KeyError, TypeError, UnicodeDecodeError):
        raise FileFormatError(f"{path}: frame {frame} has an unreadable {name} chunk") from None
    if got != SCHEMA_NAME:
        raise SchemaError(f"{path}: schema name is {got!r}, expected {SCHEMA_NAME!r}")
    if len(version) != 2 or version[0] != SCHEMA_VERSION[0]:
        raise SchemaError(
            f"{path}: forcenet schema version {'.'.join(map(str, version))} is not supported; "
            f"this forcenet reads {SCHEMA_VERSION[0]}.x"
        )
    return version


def _complete(f, frame: int) -> bool:
    return f.chunk_exists(frame, PREFIX + "checksum")


def _read_frame(path: str, f, k: int) -> Snapshot:
    """Frame ``k`` of an open GSD file as a Snapshot, its chunks verified by checksum."""
    raw, n, m, extra_layout, has_target = _verified_chunks(path, f, k)
    return _snapshot_from_chunks(path, k, raw, n, m, extra_layout, has_target)


def _verified_chunks(path: str, f, k: int):
    """Every forcenet chunk of frame ``k`` (checked against its CRC-32), and the layout."""
    _check_schema(path, f, k)
    if not _complete(f, k):
        raise FileFormatError(f"{path}: frame {k} is incomplete (no checksum chunk)")

    def get(name):
        full = PREFIX + name
        if not f.chunk_exists(k, full):
            raise FileFormatError(f"{path}: frame {k} lacks the {full} chunk")
        return _read_chunk(path, f, k, full)

    try:
        layout = _decode_json(get("layout"))
        n, m = int(layout["n"]), int(layout["m"])
        extra_layout = dict(layout.get("extra", {}))
        has_target = bool(layout.get("has_target_stress", False))
    except (ValueError, KeyError, TypeError, UnicodeDecodeError):
        raise FileFormatError(f"{path}: frame {k} has an unreadable layout chunk") from None

    names = [
        "schema",
        "layout",
        "step",
        "time",
        "box",
        "box_periodic",
        "particles/position",
        "particles/radius",
        "particles/velocity",
        "particles/omega",
        "stress",
        "diagnostics",
        "metadata",
    ]
    names += [f"contacts/{c}" for c in _CONTACT_FIELDS]
    names += [f"extra/{e}" for e in extra_layout]
    if has_target:
        names.append("target_stress")
    raw = {name: get(name) for name in names}
    stored = int(get("checksum")[0])
    if _checksum(raw) != stored:
        raise FileFormatError(
            f"{path}: frame {k} is corrupt (CRC-32 checksum mismatch in log/forcenet chunks)"
        )
    return raw, n, m, extra_layout, has_target


def _snapshot_from_chunks(path: str, k: int, raw: dict, n: int, m: int, extra_layout, has_target):
    """The Snapshot held by frame ``k``'s chunks, each checked for its shape and dtype."""

    def shaped(name, shape, dtype=np.float64):
        a = np.asarray(raw[name])
        if a.size != math.prod(shape) or a.dtype != np.dtype(dtype):
            raise FileFormatError(
                f"{path}: frame {k} chunk {PREFIX + name} has {a.size} {a.dtype} values, "
                f"expected shape {shape} of {np.dtype(dtype).name}"
            )
        return a.reshape(shape)

    try:
        contacts = {}
        for c, (dtype, trail) in _CONTACT_FIELDS.items():
            contacts[c] = shaped(f"contacts/{c}", (m, *trail), dtype)
        contacts["sliding"] = contacts["sliding"].astype(bool)
        lx, ly, xy = shaped("box", (3,))
        periodic = tuple(bool(p) for p in shaped("box_periodic", (2,), np.uint8))
        extra = {}
        for e, spec in extra_layout.items():
            dtype = np.dtype(spec["dtype"])
            ondisk = np.uint8 if dtype == np.bool_ else dtype
            extra[e] = shaped(f"extra/{e}", tuple(spec["shape"]), ondisk).astype(dtype)
        snap = Snapshot(
            box=Box(lx, ly, xy, periodic),
            positions=shaped("particles/position", (n, 2)),
            radii=shaped("particles/radius", (n,)),
            velocities=shaped("particles/velocity", (n, 2)),
            omega=shaped("particles/omega", (n,)),
            contacts=ContactSet(**contacts),
            step=int(shaped("step", (1,), np.int64)[0]),
            time=float(shaped("time", (1,))[0]),
            stress=shaped("stress", (2, 2)),
            target_stress=shaped("target_stress", (2, 2)) if has_target else None,
            diagnostics=_decode_json(raw["diagnostics"]),
            metadata=_decode_json(raw["metadata"]),
            extra=extra,
        )
    except (InputError, KeyError, TypeError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FileFormatError(f"{path}: frame {k} holds invalid data: {exc}") from None
    return snap


class Trajectory(Sequence):
    """A forcenet GSD file as a lazy, read-only sequence of :class:`Snapshot`.

    Frames are read (and their checksums verified) when indexed. Use
    :func:`forcenet.open` to create one; close it (or use ``with``) when done.

    Parameters
    ----------
    path : str or path-like
        A forcenet GSD trajectory file.

    Attributes
    ----------
    path : str
    schema_version : tuple of int
        ``(major, minor)`` forcenet schema version of the first frame.
    writer : str
        Program that wrote the first frame, e.g. ``"forcenet 0.1.0"``.
    incomplete_frames : int
        Trailing frames without a checksum (a writer killed between writing a
        frame's index entries), skipped with a warning. Normally 0.
    """

    def __init__(self, path):
        self.path = os.fspath(path)
        self._file = _open_gsd(self.path)
        try:
            nframes = int(self._file.nframes)
            n_ok = nframes
            while n_ok > 0 and not _complete(self._file, n_ok - 1):
                n_ok -= 1
            self.incomplete_frames = nframes - n_ok
            if n_ok == 0 and nframes == 0:
                app = str(self._file.application)
                if not app.startswith("forcenet"):
                    raise SchemaError(
                        f"{self.path}: an empty GSD file written by {app!r}, not by forcenet"
                    )
                self.schema_version = SCHEMA_VERSION
                self.writer = app
            else:
                self.schema_version = _check_schema(self.path, self._file, 0)
                info = _decode_json(_read_chunk(self.path, self._file, 0, PREFIX + "schema"))
                self.writer = str(info.get("writer", "unknown"))
            if self.incomplete_frames:
                warnings.warn(
                    f"{self.path}: skipping {self.incomplete_frames} incomplete trailing "
                    "frame(s) left by an interrupted writer",
                    RuntimeWarning,
                    stacklevel=3,
                )
        except BaseException:
            self._file.close()
            raise
        self._n = n_ok

    # -- sequence protocol --------------------------------------------------------------
    def __len__(self) -> int:
        return self._n

    def _index(self, k) -> int:
        if isinstance(k, bool):
            k = None
        try:
            k = operator.index(k)
        except TypeError:
            raise TypeError(
                f"trajectory indices must be int or slice, got {type(k).__name__}"
            ) from None
        if not -self._n <= k < self._n:
            raise IndexError(f"frame {k} out of range for {self._n} frames in {self.path}")
        return k % self._n

    def __getitem__(self, key):
        if isinstance(key, slice):
            return TrajectoryView(self, range(self._n)[key])
        return self.read(self._index(key))

    def __iter__(self) -> Iterator[Snapshot]:
        for k in range(self._n):
            yield self.read(k)

    def read(self, k: int) -> Snapshot:
        """Frame ``k`` (0 <= k < len) as a Snapshot.

        Parameters
        ----------
        k : int
            Frame index, 0 <= k < len.

        Returns
        -------
        Snapshot
            The frame, validated on reading.

        Raises
        ------
        FileFormatError
            If a file is missing, unreadable or not in the expected format.
        """
        if self._file is None:
            raise FileFormatError(f"{self.path}: trajectory is closed")
        return _read_frame(self.path, self._file, k)

    @property
    def metadata(self) -> Mapping:
        """Metadata of the first frame ({} for an empty file)."""
        if not self._n:
            return {}
        return _decode_json(_read_chunk(self.path, self._file, 0, PREFIX + "metadata"))

    # -- life cycle -----------------------------------------------------------------------
    def close(self) -> None:
        """Close the file (idempotent); frames cannot be read afterwards."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> Trajectory:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    def __getstate__(self):
        return {"path": self.path}

    def __setstate__(self, state):
        self.__init__(state["path"])

    def __repr__(self) -> str:
        v = ".".join(map(str, self.schema_version))
        return f"Trajectory({self.path!r}, frames={self._n}, schema=forcenet {v})"

    def summary(self) -> str:
        """A short text summary: file, frames, schema, writer and the run's metadata.

        Reads the first frame's metadata only (no particle data).

        Returns
        -------
        str
            Human-readable text, a few lines.
        """
        v = ".".join(map(str, self.schema_version))
        lines = [f"Trajectory {self.path}: {self._n} frames, schema forcenet {v}, {self.writer}"]
        if self._file is None:
            return lines[0] + " (closed)"
        meta = self.metadata
        run = [
            f"{k} {meta[k]}"
            for k in ("preset", "engine", "n_particles", "seed")
            if meta.get(k) is not None
        ]
        if run:
            lines.append("  " + ", ".join(run))
        if self.incomplete_frames:
            lines.append(f"  {self.incomplete_frames} incomplete trailing frame(s) skipped")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        """The summary as a small HTML block for notebooks (Jupyter calls this)."""
        from html import escape

        return f"<div><strong>Trajectory</strong><pre>{escape(self.summary())}</pre></div>"

    def to_dataframe(self, frames=None):
        """The states of the trajectory, one row per frame, as a pandas DataFrame.

        Needs pandas. Every selected frame is read (and its checksums verified).

        Parameters
        ----------
        frames : slice or sequence of int, optional
            The frames to read; default all.

        Returns
        -------
        pandas.DataFrame
            Columns ``frame``, ``step``, ``time`` (s), ``stage`` (the protocol stage in
            the frame's metadata, or None), ``pressure``, ``sigma_xx``, ``sigma_yy``,
            ``sigma_xy`` (N/m, compression positive), ``q_over_p``, ``porosity``,
            ``n_particles``, ``n_contacts``, ``z`` (contacts per particle, ``2 M / N``),
            ``z_no_rattlers`` (rattlers removed), ``sliding_fraction`` (contacts at the
            Coulomb limit), ``unbalanced_ratio`` and ``stress_error`` (the frame's
            equilibrium diagnostics, NaN when absent).

        Raises
        ------
        ImportError
            If pandas is not installed.
        IndexError
            If a frame is out of range.
        """
        from forcenet import _tables

        pd = _tables.pandas("Trajectory.to_dataframe()")
        if frames is None:
            idx = range(self._n)
        elif isinstance(frames, slice):
            idx = range(self._n)[frames]
        else:
            idx = [self._index(k) for k in frames]
        rows = [_tables.state_row(k, self.read(k)) for k in idx]
        return pd.DataFrame(rows, columns=list(_tables.STATE_COLUMNS))


class TrajectoryView(Sequence):
    """A lazy slice of a :class:`Trajectory` (reads frames on access).

    Parameters
    ----------
    trajectory : Trajectory
        The open trajectory the frames are read from.
    indices : range
        Frame indices of the slice, in ``trajectory``.
    """

    def __init__(self, trajectory: Trajectory, indices: range):
        self._traj = trajectory
        self._idx = indices

    @property
    def path(self) -> str:
        """Path of the trajectory file."""
        return self._traj.path

    def __len__(self) -> int:
        return len(self._idx)

    def __getitem__(self, key):
        if isinstance(key, slice):
            return TrajectoryView(self._traj, self._idx[key])
        return self._traj.read(self._idx[key])

    def __iter__(self) -> Iterator[Snapshot]:
        for k in self._idx:
            yield self._traj.read(k)

    def __repr__(self) -> str:
        return f"TrajectoryView({self.path!r}, {self._idx})"


# -- writing --------------------------------------------------------------------------------
#: Bytes per element of each GSD data type (gsd.h ``enum gsd_type``; index 0 unused).
_GSD_TYPE_SIZE = (0, 1, 2, 4, 8, 1, 2, 4, 8, 4, 8, 1)
_GSD_MAGIC = 0x65DF65DF65DF65DF


def _gsd_used_end(path: str) -> int | None:
    """End of the bytes a GSD 2.x file refers to: header, index, name list, data chunks.

    Returns None for a file this cannot read (older format, short header): such a file
    is left as it is.
    """
    import struct

    with open(path, "rb") as fh:
        head = fh.read(256)
        if len(head) < 256:
            return None
        magic, iloc, ialloc, nloc, nalloc, _schema, version = struct.unpack("<5Q2I", head[:48])
        if magic != _GSD_MAGIC or version >> 16 != 2:
            return None
        fh.seek(iloc)
        raw = fh.read(ialloc * 32)
    end = max(256, iloc + ialloc * 32, nloc + nalloc * 64)
    for k in range(len(raw) // 32):
        _frame, n, loc, m, _id, typ, _flags = struct.unpack_from("<QQqIHBB", raw, 32 * k)
        if loc > 0 and typ < len(_GSD_TYPE_SIZE):
            end = max(end, loc + n * m * _GSD_TYPE_SIZE[typ])
    return end


def _drop_unreferenced_tail(path: str) -> None:
    """Cut the bytes of a frame whose write failed (disk full, ``ulimit -f``) off the end.

    gsd writes a frame's data before its index entries, so a failed write leaves data no
    index entry refers to at the end of the file; gsd would append after it. Cutting it
    makes the resumed file byte-identical to an uninterrupted one.
    """
    try:
        end = _gsd_used_end(path)
        if end is not None and os.path.getsize(path) > end:
            os.truncate(path, end)
    except OSError:
        pass  # opening for append reports what is wrong with the file


class TrajectoryWriter:
    """Append Snapshots to a forcenet GSD file, one flushed frame per call.

    Parameters
    ----------
    path : str or path-like
    mode : {"w", "x", "a"}
        ``"w"`` creates or overwrites, ``"x"`` creates and fails if the file exists,
        ``"a"`` appends to an existing forcenet trajectory (validated first; a missing
        file is created), as used to resume an interrupted run.

    Notes
    -----
    Each :meth:`append` ends the GSD frame and calls ``flush``, so the frame is in
    the operating system's hands when ``append`` returns: a SIGKILL afterwards loses
    nothing. (Surviving a power cut additionally needs the OS to sync the file.)

    In modes ``"w"`` and ``"x"`` the file is created (or truncated) only by the first
    :meth:`append`, after that frame was encoded: a snapshot that cannot be written
    (say non-JSON metadata) leaves no file behind, and an existing file is kept until
    there is a frame to replace it with. :meth:`close` without any frame writes an
    empty trajectory. New files get the umask's permissions (``0o666 & ~umask``).
    """

    def __init__(self, path, mode: str = "w"):
        if mode not in ("w", "x", "a"):
            raise InputError(f"TrajectoryWriter mode must be 'w', 'x' or 'a', got {mode!r}")
        self.path = os.fspath(path)
        self.mode = mode
        self._file = None
        if mode == "x" and os.path.exists(self.path):
            raise FileFormatError(f"{self.path}: already exists (mode 'x')")
        if mode == "a" and os.path.exists(self.path):
            with Trajectory(self.path) as t:  # raises on a bad or foreign file
                if t.incomplete_frames:
                    raise FileFormatError(
                        f"{self.path}: has {t.incomplete_frames} incomplete trailing frame(s); "
                        "repair it with forcenet.io.gsd.write_trajectory(new, forcenet.open(old)) "
                        "before appending"
                    )
        parent = os.path.dirname(os.path.abspath(self.path))
        if not os.path.isdir(parent):
            raise FileFormatError(f"{display(self.path)}: directory {parent} does not exist")
        # "a" on an existing file opens now; a new file waits for its first frame
        self._pending = not (mode == "a" and os.path.exists(self.path))
        if not self._pending:
            self._open(mode)

    def _open(self, mode: str) -> None:
        if mode == "a" and not os.path.exists(self.path):
            mode = "w"
        new = mode != "a"
        if not new:
            _drop_unreferenced_tail(self.path)
        flags = os.O_RDWR | os.O_CREAT | (os.O_EXCL if mode == "x" else 0)
        fd = None
        try:
            name, fd = _gsd_name(self.path, flags)
            self._file = _gsd().open(
                name,
                mode,
                application=f"forcenet {__version__}",
                schema="hoomd",
                schema_version=list(HOOMD_SCHEMA_VERSION),
            )
        except FileExistsError:
            raise FileFormatError(f"{display(self.path)}: already exists (mode 'x')") from None
        except (RuntimeError, OSError) as exc:
            raise FileFormatError(
                f"{display(self.path)}: cannot open for writing ({exc})"
            ) from None
        finally:
            if fd is not None:
                os.close(fd)
        self._pending = False
        if new:
            try:
                os.chmod(self.path, file_mode())
            except OSError:
                pass  # not our file to change (e.g. written through a link)

    def __len__(self) -> int:
        """Number of frames in the file."""
        return int(self._file.nframes) if self._file is not None else 0

    def append(self, snapshot: Snapshot) -> None:
        """Write ``snapshot`` as the next frame and flush it to the file.

        Parameters
        ----------
        snapshot : Snapshot
            The next frame (validated before it is written).

        Raises
        ------
        FileFormatError
            If a file is missing, unreadable or not in the expected format.
        """
        if self._file is None and not self._pending:
            raise FileFormatError(f"{display(self.path)}: writer is closed")
        snap = _validated_snapshot(snapshot)
        # Encode everything before writing anything, so a bad snapshot (say
        # non-JSON metadata) leaves no partial frame behind, and no new file.
        chunks = _forcenet_chunks(snap)
        hoomd = _hoomd_chunks(snap)
        crc = np.array([_checksum(chunks)], dtype=np.uint32)
        if self._pending:
            self._open(self.mode)
        n_before = int(self._file.nframes)
        try:
            for name, data in hoomd.items():
                self._file.write_chunk(name, data)
            for name, data in chunks.items():
                self._file.write_chunk(PREFIX + name, data)
            self._file.write_chunk(PREFIX + "checksum", crc)  # last: marks the frame complete
            self._file.end_frame()
            self._file.flush()
        except (OSError, RuntimeError, ValueError) as exc:
            # Disk full, file-size limit, I/O error: the frames flushed so far stay valid
            # (gsd writes data before index entries); drop the half-buffered frame.
            self._abandon()
            raise FileFormatError(
                f"{self.path}: writing frame {n_before} failed ({exc}); the file keeps the "
                f"{n_before} frame(s) written before, the writer is closed"
            ) from None

    def _abandon(self) -> None:
        f, self._file = self._file, None
        if f is not None:
            try:
                f.close()
            except (OSError, RuntimeError):
                pass  # its flush fails for the same reason; nothing more to save

    def close(self) -> None:
        """Close the file (every appended frame is already flushed); a writer that got
        no frame writes an empty trajectory."""
        if self._pending:
            self._open(self.mode)
        if self._file is not None:
            f, self._file = self._file, None
            f.close()

    def __enter__(self) -> TrajectoryWriter:
        return self

    def __exit__(self, exc_type, *rest) -> None:
        if exc_type is not None:
            self._pending = False  # the block failed: do not create an empty file
        self.close()

    def __del__(self):  # pragma: no cover - best effort
        try:
            self._pending = False
            self.close()
        except Exception:
            pass


def open_trajectory(path, mode: str = "r"):
    """Open a forcenet trajectory.

    Parameters
    ----------
    path : str or path-like
    mode : {"r", "w", "x", "a"}
        ``"r"`` returns a :class:`Trajectory`; the others a :class:`TrajectoryWriter`.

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
    """
    if mode == "r":
        return Trajectory(path)
    if mode in ("w", "x", "a"):
        return TrajectoryWriter(path, mode)
    raise InputError(f"mode must be 'r', 'w', 'x' or 'a', got {mode!r}")


def read_snapshot(path, frame: int = -1) -> Snapshot:
    """Read one frame (default the last) of a trajectory file.

    Parameters
    ----------
    path : str or os.PathLike
        A forcenet GSD trajectory.
    frame : int
        Frame index; negative counts from the end.

    Returns
    -------
    Snapshot
        The frame.

    Raises
    ------
    FileFormatError
        If a file is missing, unreadable or not in the expected format.
    """
    with Trajectory(path) as t:
        if not len(t):
            raise FileFormatError(f"{os.fspath(path)}: holds no frames")
        return t[frame]


def write_trajectory(path, snapshots, *, overwrite: bool = True) -> str:
    """Write all ``snapshots`` to ``path`` atomically (temporary file, then rename).

    Either the complete file appears at ``path`` or (on any error) nothing changes.

    Parameters
    ----------
    path : str or path-like
    snapshots : iterable of Snapshot
        May be a :class:`Trajectory` (e.g. to repair a file with incomplete frames).
    overwrite : bool
        Replace an existing file (default); otherwise raise FileFormatError.

    Returns
    -------
    str
        The path written.

    Raises
    ------
    FileFormatError
        If a file is missing, unreadable or not in the expected format.
    """
    path = os.fspath(path)
    if not overwrite and os.path.exists(path):
        raise FileFormatError(f"{display(path)}: already exists")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise FileFormatError(f"{display(path)}: directory {parent} does not exist")
    # temporary file next to path, umask permissions, fsync, one rename; removed on error
    with atomic_path(path) as tmp:
        with TrajectoryWriter(tmp, "w") as w:
            for s in snapshots:
                w.append(s)
    return path


def trajectory_digest(path) -> str:
    """SHA-256 of every number of every frame: what must not depend on the CPU.

    Hashes, frame by frame, the cell, positions, radii, stress tensor, every contact
    array and the numeric diagnostics, as their float64 bytes. Two trajectories with
    the same digest hold the same numbers bit for bit, whatever their file layout;
    metadata (paths, timings, versions) is left out.

    Parameters
    ----------
    path : str or path-like
        A forcenet GSD trajectory.

    Returns
    -------
    str
        64 hexadecimal digits.

    Examples
    --------
    >>> import tempfile, os
    >>> from forcenet.io.synthetic import make_scaled_trajectory
    >>> path = os.path.join(tempfile.mkdtemp(), "t.gsd")
    >>> _ = write_trajectory(path, make_scaled_trajectory([100.0, 200.0], n=30, seed=1))
    >>> len(trajectory_digest(path))
    64
    """
    import hashlib

    h = hashlib.sha256()
    with open_trajectory(path) as traj:
        for snap in traj:
            for a in (snap.box.matrix, snap.positions, snap.radii, snap.stress):
                h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
            for key, value in sorted(snap.contacts.arrays().items()):
                h.update(key.encode())
                h.update(np.ascontiguousarray(value).tobytes())
            for key, value in sorted(snap.diagnostics.items()):
                if isinstance(value, (int, float)) and not isinstance(value, bool):
                    h.update(f"{key}={float(value).hex()}".encode())
    return h.hexdigest()

"""The checkpoint file of a preset run, shared by the runner and the preparation stage.

A checkpoint ``<out>.ckpt.npz`` holds the engine's :meth:`state_dict` arrays plus
``runner_json``, the runner's JSON record (configuration, seed, and where the run is:
a preparation phase, or the next state of the loading path and the frames written).
It is written atomically, so a kill leaves the previous checkpoint or the new one.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

import forcenet
from forcenet.errors import FileFormatError
from forcenet.io.gsd import TrajectoryWriter
from forcenet.safeio import atomic_path, display

__all__ = [
    "checkpoint_path",
    "load_checkpoint",
    "read_checkpoint",
    "restore_checkpointed_frames",
    "save_checkpoint",
]


def checkpoint_path(out) -> Path:
    """The checkpoint file kept next to trajectory ``out``.

    Parameters
    ----------
    out : str or Path
        The trajectory file.

    Returns
    -------
    Path
        ``out`` with ``.ckpt.npz`` appended to its name.
    """
    out = Path(out)
    return out.with_name(out.name + ".ckpt.npz")


def save_checkpoint(path: Path, engine, info: dict) -> None:
    """Write the checkpoint atomically (temporary file, fsync, rename; removed on error).

    Parameters
    ----------
    path : Path
        The checkpoint file (:func:`checkpoint_path`).
    engine : Engine
        Its ``state_dict()`` arrays are saved.
    info : dict
        The runner's record (JSON-ready), saved beside them.
    """
    st = engine.state_dict()
    st["runner_json"] = json.dumps(info)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **st)
            fh.flush()


def load_checkpoint(path: Path) -> dict:
    """The arrays of a checkpoint; a damaged file is one FileFormatError naming it.

    Parameters
    ----------
    path : Path
        The checkpoint file.

    Returns
    -------
    dict
        Array name -> ndarray, the runner's record as ``runner_json``.

    Raises
    ------
    FileFormatError
        The file is not a complete .npz archive or not a forcenet checkpoint.
    """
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
        raise FileFormatError(f"checkpoint {display(path)} is damaged ({reason}); {hint}") from None
    except Exception as exc:  # zlib.error, CRC errors of a corrupt member
        raise FileFormatError(
            f"checkpoint {display(path)} is damaged ({type(exc).__name__}); {hint}"
        ) from None
    if "runner_json" not in st:
        raise FileFormatError(f"checkpoint {display(path)} is not a forcenet checkpoint; {hint}")
    return st


def read_checkpoint(path: Path) -> tuple[dict, dict]:
    """The engine arrays and the runner's JSON record of a checkpoint.

    Parameters
    ----------
    path : Path
        The checkpoint file.

    Returns
    -------
    arrays : dict
        The engine's ``state_dict()`` arrays.
    info : dict
        The runner's record.
    """
    st = load_checkpoint(path)
    info = json.loads(str(st.pop("runner_json")))
    return st, info


def restore_checkpointed_frames(out: Path, frames: int, last_frame, hint: str = "") -> None:
    """Bring the trajectory ``out`` to the ``frames`` its checkpoint records.

    A checkpoint is saved before its frame is written: a run killed in between holds one
    frame less, and that frame (``last_frame()``, the engine's restored state) is written
    here; any other count is a FileFormatError (``hint`` appended to its message).

    Parameters
    ----------
    out : Path
        The trajectory.
    frames : int
        Frames the checkpoint records.
    last_frame : callable
        Returns the Snapshot of the checkpointed state.
    hint : str
        Appended to the error message.

    Raises
    ------
    FileFormatError
        ``out`` holds neither ``frames`` nor ``frames - 1`` frames.
    """
    have = 0
    if out.exists():
        with forcenet.open(out) as t:
            have = len(t)
    if have == frames - 1:
        with TrajectoryWriter(out, mode="a" if have else "w") as w:
            w.append(last_frame())
    elif have != frames:
        raise FileFormatError(
            f"{display(out)} holds {have} frames but the checkpoint expects {frames}; "
            f"cannot resume{hint}"
        )

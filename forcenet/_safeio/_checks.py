"""Checks of an output path before anything is computed.

:func:`check_output` refuses an existing output without ``force``, an output that is
one of the inputs (same device and inode, so also through symbolic or hard links), an
existing output that is not a regular file (FIFO, device, socket: even with ``force``), a
missing or unwritable directory, and removes the temporary files that dead writers
left beside the output.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterable

from forcenet._safeio._atomic import remove_stale_temps
from forcenet._safeio._common import display, same_file, write_error
from forcenet.errors import (
    FileFormatError,
    OutputExistsError,
    OutputIsInputError,
    WriteError,
)

__all__ = ["check_output"]


def check_output(
    path,
    *,
    inputs: Iterable = (),
    force: bool = False,
    kind: str = "file",
    option: str = "output",
) -> str:
    """Refuse a bad output path before anything is computed; return it as ``str``.

    Parameters
    ----------
    path : str or path-like
        The output file (``kind="file"``) or directory (``kind="dir"``).
    inputs : iterable of path-like
        The command's input files; the output may not be any of them.
    force : bool
        Allow replacing an existing output (atomically, by the writer).
    kind : {"file", "dir"}
    option : str
        How the output was given (e.g. ``"--json"``), used in messages.

    Returns
    -------
    str

    Raises
    ------
    OutputIsInputError
        ``path`` is one of ``inputs`` (same device and inode).
    OutputExistsError
        ``path`` exists and ``force`` is false (files only; see ``kind``).
    FileFormatError
        The directory is missing, a file/directory kind mismatch, or an existing
        output that is not a regular file (FIFO, device, socket; also with ``force``).
    WriteError
        The directory (or an existing output) is not writable.
    """
    p = os.fspath(path)
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    if not p:
        what = "a directory" if kind == "dir" else "a file"
        raise FileFormatError(f"{option} must name {what}, got an empty path")
    for inp in inputs:
        if inp is not None and same_file(p, inp):
            raise OutputIsInputError(
                f"{option} {display(p)} is the input {display(inp)} (same file); "
                "refusing to overwrite an input, choose another output"
            )
    exists = os.path.lexists(p)
    if exists and kind == "file" and os.path.isdir(p):
        raise FileFormatError(f"{option} {display(p)} is a directory, expected a file")
    if exists and kind == "dir" and not os.path.isdir(p):
        raise FileFormatError(f"{option} {display(p)} exists and is not a directory")
    if exists and kind == "file":
        _refuse_special(p, option)
    if exists and kind == "file" and not force:
        raise OutputExistsError(f"{display(p)}: already exists (use --force to overwrite)")
    parent = p if (kind == "dir" and exists) else (os.path.dirname(os.path.abspath(p)) or ".")
    if kind == "dir" and not exists:
        # the nearest existing ancestor must be writable to create the directory
        while parent and not os.path.isdir(parent):
            up = os.path.dirname(parent)
            if up == parent:
                break
            parent = up
    elif not os.path.isdir(parent):
        raise FileFormatError(f"{option} {display(p)}: directory {display(parent)} does not exist")
    if exists and kind == "file" and not os.access(p, os.W_OK):
        raise WriteError(f"{display(p)}: write failed: the existing file is read-only")
    try:  # probe: catches read-only mounts and permission (also for root on ro mounts)
        fd, probe = tempfile.mkstemp(prefix=".forcenet-probe-", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise write_error(p, exc) from None
    if kind == "file":
        remove_stale_temps(p)
    return p


_SPECIAL = (
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _refuse_special(p: str, option: str) -> None:
    """Refuse an existing output that is not a regular file (even with ``force``):
    replacing a FIFO, device or socket by a regular file is never what was meant."""
    try:
        mode = os.stat(p).st_mode  # follows a symbolic link to its target
    except OSError:
        return  # a dangling link: nothing special is replaced
    for test, what in _SPECIAL:
        if test(mode):
            raise FileFormatError(
                f"{option} {display(p)} is {what}, expected a regular file; "
                "refusing to replace it (also with --force)"
            )

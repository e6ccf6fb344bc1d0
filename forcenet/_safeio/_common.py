"""Small helpers shared by the safe writers: printable names, permissions, errors, processes.

:func:`display` (a file name as printable text), :func:`file_mode` / :func:`dir_mode`
(the permissions the umask allows), :func:`make_dirs`, :func:`write_error` (one line
naming the output for an OS error), :func:`pid_alive` and :func:`same_file`.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

from forcenet.errors import FileFormatError, WriteError

__all__ = [
    "dir_mode",
    "display",
    "file_mode",
    "make_dirs",
    "pid_alive",
    "same_file",
    "write_error",
]

_REASONS = {
    errno.ENOSPC: "no space left on device",
    errno.EFBIG: "file too large (file-size limit, e.g. ulimit -f)",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EROFS: "read-only file system",
    errno.EDQUOT: "disk quota exceeded",
    errno.EIO: "input/output error",
}


def display(path) -> str:
    """``path`` as printable text (undecodable bytes of a file name as ``\\xNN``).

    Parameters
    ----------
    path : str, bytes or path-like
        A file name.

    Returns
    -------
    str
        The name decoded with the file-system encoding; bytes that do not decode
        appear as ``\\xNN`` escapes.

    Examples
    --------
    >>> display(b"caf\\xe9.gsd")
    'caf\\\\xe9.gsd'
    """
    text = os.fsdecode(os.fspath(path))
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def _umask() -> int:
    """The process umask (left unchanged)."""
    # os.umask can only be read by setting it; restore it at once
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """Permission bits of a new output file: ``0o666 & ~umask``.

    Returns
    -------
    int
        The mode bits (the process umask is read and restored unchanged).
    """
    return 0o666 & ~_umask()


def dir_mode() -> int:
    """Permission bits of a new output directory: ``0o777 & ~umask``.

    Returns
    -------
    int
        The mode bits (the process umask is read and restored unchanged).
    """
    return 0o777 & ~_umask()


def make_dirs(path) -> Path:
    """Create directory ``path`` (and parents) with the umask's permissions.

    Parameters
    ----------
    path : str or path-like
        The directory; an existing directory is accepted as is.

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    FileFormatError
        ``path`` (or a parent) exists and is not a directory.
    WriteError
        Any other OS error creating it (permission, read-only file system, ...).
    """
    p = Path(os.fspath(path))
    try:
        p.mkdir(parents=True, exist_ok=True, mode=0o777)  # mkdir applies the umask itself
    except FileExistsError:
        raise FileFormatError(f"{display(p)}: exists and is not a directory") from None
    except OSError as exc:
        raise write_error(p, exc) from None
    return p


def write_error(path, exc: OSError) -> WriteError:
    """A one-line :class:`WriteError` naming ``path`` for the OS error ``exc``.

    Parameters
    ----------
    path : str, bytes or path-like
        The output that could not be written (named in the message).
    exc : OSError
        The error; its ``errno`` picks a plain-words reason (e.g. "no space left on
        device"), else its ``strerror`` or text is used.

    Returns
    -------
    WriteError
        ``"<path>: write failed: <reason>"``; returned, not raised.
    """
    reason = _REASONS.get(getattr(exc, "errno", None)) or exc.strerror or str(exc)
    return WriteError(f"{display(path)}: write failed: {reason}")


def pid_alive(pid: int) -> bool:
    """Whether a process with this id exists (a zombie counts as dead).

    Parameters
    ----------
    pid : int
        Process id; ids <= 0 are never alive.

    Returns
    -------
    bool
        True if the process exists (also when it belongs to another user), False if
        it does not or is a zombie (Linux ``/proc/<pid>/stat`` state ``Z``).
    """
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # Linux: a zombie (killed, not yet reaped) holds no files any more
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[-1].split()[0] != b"Z"
    except OSError:
        return True


def same_file(a, b) -> bool:
    """Whether paths ``a`` and ``b`` are the same file (device and inode; links followed).

    Parameters
    ----------
    a, b : str, bytes or path-like
        The two paths.

    Returns
    -------
    bool
        True if both exist and have the same device and inode; False otherwise,
        including when either cannot be ``stat``-ed.
    """
    try:
        sa, sb = os.stat(a), os.stat(b)
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)

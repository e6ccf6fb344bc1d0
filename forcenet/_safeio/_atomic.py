"""Atomic single-file writes, and the commit steps they share with staged directories.

:func:`atomic_path` / :func:`atomic_open` write to a temporary file
``.<name>.<pid>.<random>.tmp<ext>`` in the output's directory, ``fsync`` it, give it
the permissions the umask allows and ``os.replace`` it onto the output; on any error
the temporary file is removed and the old output is untouched.
:func:`remove_stale_temps` sweeps the temporary files of dead processes.

Every rename of a commit passes :func:`_fault_point` (the fault-injection hook of
``FORCENET_FAULT_KILL_AFTER`` / ``FORCENET_FAULT_TRACE``, see
:mod:`forcenet._safeio`); :func:`_fsync_file` and :func:`_fsync_dir` make the steps
durable. :class:`~forcenet._safeio._staged.StagedDir` uses the same three.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
from collections.abc import Iterator

from forcenet._safeio._common import display, file_mode, pid_alive, write_error
from forcenet.errors import ForcenetError

__all__ = ["atomic_open", "atomic_path"]

_FAULT_COUNT = [0]


# -- commit steps: fault injection and durability --------------------------------------
def _fault_point(label: str) -> None:
    """Fault-injection hook: count a commit step; SIGKILL after step k if asked."""
    _FAULT_COUNT[0] += 1
    trace = os.environ.get("FORCENET_FAULT_TRACE")
    if trace:
        with open(trace, "a", encoding="utf-8") as fh:
            fh.write(f"{_FAULT_COUNT[0]} {label}\n")
    k = os.environ.get("FORCENET_FAULT_KILL_AFTER")
    if k and k.strip().isdigit() and int(k) == _FAULT_COUNT[0]:
        os.kill(os.getpid(), signal.SIGKILL)


def _fsync_dir(path) -> None:
    """``fsync`` directory ``path`` if the file system can (a rename in it is then durable)."""
    try:
        fd = os.open(os.fspath(path), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot sync directories; the rename is still atomic
    finally:
        os.close(fd)


def _fsync_file(path) -> None:
    """``fsync`` file ``path`` (its content is on disk before it is renamed)."""
    fd = os.open(os.fspath(path), os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def remove_stale_temps(path: str) -> None:
    """Remove ``.<name>.<pid>.*.tmp*`` siblings of ``path`` left by dead processes.

    Temporary files of :func:`atomic_path` and staging folders of directory writers
    (``export --csv DIR`` stages ``.DIR.<pid>.<random>.tmp/``) alike; only those whose
    PID is not a live process are removed; a symbolic link with such a name is not
    forcenet's and is left alone (so is what it points to).

    Parameters
    ----------
    path : str or PathLike
        The output whose leftovers are swept.
    """
    path = os.fspath(path).rstrip(os.sep) or os.fspath(path)
    parent = os.path.dirname(os.path.abspath(path)) or "."
    prefix = f".{os.path.basename(path)}."
    try:
        names = os.listdir(parent)
    except OSError:
        return
    for name in names:
        if not (name.startswith(prefix) and ".tmp" in name):
            continue
        pid = name[len(prefix) :].split(".", 1)[0]
        full = os.path.join(parent, name)
        if os.path.islink(full):
            continue  # forcenet's temporaries are files and folders, never links
        if pid.isdigit() and not pid_alive(int(pid)):
            if os.path.isdir(full):
                shutil.rmtree(full, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    os.unlink(full)


# -- atomic single files --------------------------------------------------------------------
@contextlib.contextmanager
def atomic_path(path, *, fsync: bool = True) -> Iterator[str]:
    """Yield a temporary path next to ``path``; on success move it onto ``path``.

    The caller writes the temporary file completely inside the ``with`` block. On
    normal exit it is synced, given ``0o666 & ~umask`` permissions and renamed onto
    ``path`` (an existing ``path`` is replaced in one step). On any exception the
    temporary file is removed and ``path`` is untouched. Temporaries of ``path`` left
    by dead processes are removed first.

    Parameters
    ----------
    path : str or path-like
    fsync : bool
        Sync file and directory to disk before and after the rename (default).

    Yields
    ------
    str
        The temporary path (same directory, ``.<name>.<pid>.<random>.tmp<ext>``).

    Raises
    ------
    WriteError
        An OS error while writing or renaming (message names ``path``).

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> with atomic_path(os.path.join(d, "out.txt")) as tmp:
    ...     _ = open(tmp, "w").write("complete")
    >>> sorted(os.listdir(d)), open(os.path.join(d, "out.txt")).read()
    (['out.txt'], 'complete')
    """
    p = os.fspath(path)
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    parent = os.path.dirname(os.path.abspath(p)) or "."
    # temporaries of this same output left by killed processes (a checkpoint written at
    # every frame by a run that was killed, then resumed) go before a new one is made
    remove_stale_temps(p)
    try:
        # keep the extension last: writers that infer the format (matplotlib) still work
        fd, tmp = tempfile.mkstemp(
            prefix=f".{os.path.basename(p)}.{os.getpid()}.",
            suffix=".tmp" + os.path.splitext(p)[1],
            dir=parent,
        )
        os.close(fd)
    except OSError as exc:
        raise write_error(p, exc) from None
    done = False
    try:
        try:
            yield tmp
            if fsync:
                _fsync_file(tmp)
            os.chmod(tmp, file_mode())
            os.replace(tmp, p)
            done = True
        except ForcenetError as exc:
            if tmp in str(exc):  # name the output, not our temporary file
                raise type(exc)(str(exc).replace(tmp, display(p))) from None
            raise
        except OSError as exc:
            raise write_error(p, exc) from None
        _fault_point(f"replace {os.path.basename(p)}")
        if fsync:
            _fsync_dir(parent)
    finally:
        if not done:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


@contextlib.contextmanager
def atomic_open(path, mode: str = "w", *, encoding: str | None = "utf-8"):
    """Open a temporary file for writing; it replaces ``path`` when the block ends.

    Parameters
    ----------
    path : str or path-like
    mode : {"w", "wb"}
    encoding : str, optional
        Text mode only.

    Yields
    ------
    file object

    Raises
    ------
    WriteError
        Disk full, file-size limit, permission: nothing is left behind.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open mode must be 'w' or 'wb', got {mode!r}")
    with atomic_path(path) as tmp:
        kw = {"encoding": encoding} if mode == "w" else {}
        with open(tmp, mode, **kw) as fh:
            yield fh
            fh.flush()

"""The output lock: one writer per output file or directory.

:class:`OutputLock` holds an exclusive advisory lock (``fcntl.flock``) on a sidecar
``<output>.lock`` (:func:`lock_path`) for a whole run; a second writer gets
``<output> is locked by PID <pid> (started <time>)``. The kernel drops the lock of a
dead process, so a stale lock file is simply taken over.
"""

from __future__ import annotations

import contextlib
import os
import stat
import sys
import time

from forcenet._safeio._common import display, write_error
from forcenet.errors import FileFormatError, LockedError

__all__ = ["OutputLock", "lock_path"]


def lock_path(output, kind: str = "file") -> str:
    """The lock file of ``output``: ``<output>.lock``, or ``<dir>/.forcenet.lock``.

    Parameters
    ----------
    output : str, bytes or path-like
        The output file or directory.
    kind : {"file", "dir"}
        ``"dir"`` puts the lock file inside the directory; anything else appends
        ``.lock`` to the name (after dropping trailing separators: the lock of
        ``out/`` is ``out.lock``, beside the directory, not inside it).

    Returns
    -------
    str
        The lock file's path.

    Examples
    --------
    >>> lock_path("runs/out/"), lock_path("runs/out", "dir")
    ('runs/out.lock', 'runs/out/.forcenet.lock')
    """
    p = os.fspath(output)
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    if kind != "dir":
        p = p.rstrip(os.sep) or p
    return os.path.join(p, ".forcenet.lock") if kind == "dir" else p + ".lock"


class OutputLock:
    """Exclusive advisory lock on an output for the duration of a run.

    Parameters
    ----------
    output : str or path-like
        The output file or directory being written.
    kind : {"file", "dir"}
        Lock file ``<output>.lock`` (file) or ``<output>/.forcenet.lock`` (directory).

    Raises
    ------
    LockedError
        On entering, when another live process holds the lock; the message names the
        output, the holder's PID and when it started.

    Notes
    -----
    ``fcntl.flock`` locks are released by the kernel when their holder dies, so the
    lock file of a killed run is taken over by the next one. The lock file holds the
    PID, the start time and the command line of its holder and is removed on exit.

    Examples
    --------
    >>> import os, tempfile
    >>> out = os.path.join(tempfile.mkdtemp(), "run.gsd")
    >>> with OutputLock(out):
    ...     os.path.exists(out + ".lock")
    True
    >>> os.path.exists(out + ".lock")
    False
    """

    def __init__(self, output, kind: str = "file"):
        self.output = os.fsdecode(os.fspath(output))
        self.path = lock_path(self.output, kind)
        self._fd: int | None = None

    @staticmethod
    def holder(path) -> str:
        """``"PID <pid> (started <time>)"`` from a lock file, or a generic phrase.

        Parameters
        ----------
        path : str or path-like
            The lock file (first line the PID, second the start time).

        Returns
        -------
        str
            ``"PID <pid> (started <time>)"``, or ``"another process (PID not yet
            recorded)"`` when the file cannot be read or is not filled in yet.
        """
        try:
            with open(path, encoding="utf-8", errors="replace") as fh:
                lines = fh.read().splitlines()
        except OSError:
            lines = []
        if len(lines) >= 2 and lines[0].strip().isdigit():
            return f"PID {lines[0].strip()} (started {lines[1].strip()})"
        return "another process (PID not yet recorded)"

    def acquire(self) -> OutputLock:
        """Take the lock or raise :class:`LockedError` (never waits).

        Returns
        -------
        OutputLock
            ``self``, holding the lock; the lock file records this process's PID,
            start time and command line.

        Raises
        ------
        LockedError
            Another live process holds the lock (the message names the output and
            the holder's PID and start time), or the lock file kept being replaced
            under it (10 attempts).
        WriteError
            The lock file cannot be created or opened.
        """
        import fcntl

        for _ in range(10):
            try:  # never through a symbolic link: truncating it would empty its target
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)
            except OSError as exc:
                if os.path.islink(self.path):
                    raise FileFormatError(
                        f"{display(self.path)} is a symbolic link, not forcenet's lock file "
                        f"of {display(self.output)}; refusing to write through it (remove it)"
                    ) from None
                raise write_error(self.path, exc) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                raise LockedError(
                    f"{display(self.output)} is locked by {self.holder(self.path)}; "
                    "another forcenet run is writing it"
                ) from None
            # the file we locked may have been unlinked by a finishing holder meanwhile
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except OSError:
                same = False
            if same:
                break
            os.close(fd)
        else:  # pragma: no cover - needs a pathological race
            raise LockedError(f"{display(self.output)}: could not take its lock {self.path}")
        if not self._looks_like_lock(fd):
            os.close(fd)
            raise FileFormatError(
                f"{display(self.path)} exists and is not a forcenet lock file (its first line "
                f"is not a PID); refusing to overwrite it: move it away to write "
                f"{display(self.output)}"
            )
        stamp = time.strftime("%Y-%m-%d %H:%M:%S %Z", time.localtime())
        info = f"{os.getpid()}\n{stamp}\n{' '.join(sys.argv)}\n".encode(errors="replace")
        os.ftruncate(fd, 0)
        os.pwrite(fd, info, 0)
        self._fd = fd
        return self

    @staticmethod
    def _looks_like_lock(fd: int) -> bool:
        """Whether the opened file is empty or a lock file (a PID, then a start time)."""
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            return False
        if st.st_size == 0:
            return True
        head = os.pread(fd, 256, 0).split(b"\n")
        return len(head) >= 2 and head[0].strip().isdigit()

    def release(self) -> None:
        """Remove the lock file and drop the lock."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(fd)

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()

    @staticmethod
    def is_locked(output, kind: str = "file") -> str | None:
        """The holder (``"PID ... (started ...)"``) if ``output`` is locked now, else None.

        Parameters
        ----------
        output : str, bytes or path-like
            The output file or directory.
        kind : {"file", "dir"}
            As for :func:`lock_path`.

        Returns
        -------
        str or None
            :meth:`holder` of the lock file if a live process holds its lock; None if
            there is no lock file or nobody holds it.
        """
        import fcntl

        path = lock_path(output, kind)
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
        except OSError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return OutputLock.holder(path)
        finally:
            os.close(fd)
        return None

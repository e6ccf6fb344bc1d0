"""Safe outputs shared by every command that writes: never lose a user's data.

One place implements the rules of ``docs/safety.md``:

- :func:`check_output` refuses an existing output without ``force``, an existing
  output that is not a regular file (FIFO, device, socket) even with ``force``, an
  output that is one of the inputs (same device and inode, so also through symbolic or
  hard links), a missing or unwritable directory, before anything is computed.
- :func:`atomic_path` / :func:`atomic_open` write to a temporary file in the output's
  directory, ``fsync`` it, give it the permissions the umask allows
  (``0o666 & ~umask``; ``mkstemp`` alone gives ``0o600``) and ``os.replace`` it onto
  the output; on any error the temporary file is removed and the old output is
  untouched. OS errors (disk full, ``ulimit -f``, permission) become one
  :class:`~forcenet.errors.WriteError` line naming the output.
- :class:`OutputLock` holds an exclusive advisory lock (``fcntl.flock``) on a sidecar
  ``<output>.lock`` for a whole run; a second writer gets
  ``<output> is locked by PID <pid> (started <time>)``. The kernel drops the lock of a
  dead process, so a stale lock file is simply taken over. The lock file is never
  opened through a symbolic link, and a file there that is not a lock file is refused.
- :class:`StagedDir` writes a set of files (a report's md, json, html and figures)
  into a staging folder and switches the directory's visible set in one rename:
  every visible name ``DIR/<name>`` is a symbolic link to ``.current/<name>`` and
  ``DIR/.current`` is a symbolic link to one complete generation in ``DIR/.sets/``,
  so at every instant a reader resolves either the entire old or the entire new
  set. Staging folders of dead processes are removed by the next run. The cleanup
  never follows a link out of the directory and removes only what forcenet made;
  :meth:`StagedDir.check` refuses a planted ``.current`` or ``.sets``.

The environment variable ``FORCENET_FAULT_KILL_AFTER=k`` makes the process SIGKILL
itself right after the k-th rename, link or removal of a commit (fault-injection
tests); ``FORCENET_FAULT_TRACE=FILE`` appends the name of every such point to FILE.

Modules (private; import the names from ``forcenet._safeio``):
:mod:`~forcenet._safeio._common` (names, permissions, write errors, processes),
:mod:`~forcenet._safeio._checks` (:func:`check_output`),
:mod:`~forcenet._safeio._atomic` (:func:`atomic_path`, :func:`atomic_open`, the commit
steps), :mod:`~forcenet._safeio._lock` (:class:`OutputLock`) and
:mod:`~forcenet._safeio._staged` (:class:`StagedDir`).
"""

from forcenet._safeio._atomic import atomic_open, atomic_path, remove_stale_temps
from forcenet._safeio._checks import check_output
from forcenet._safeio._common import (
    dir_mode,
    display,
    file_mode,
    make_dirs,
    pid_alive,
    same_file,
    write_error,
)
from forcenet._safeio._lock import OutputLock, lock_path
from forcenet._safeio._staged import StagedDir

__all__ = [
    "OutputLock",
    "StagedDir",
    "atomic_open",
    "atomic_path",
    "check_output",
    "dir_mode",
    "display",
    "file_mode",
    "lock_path",
    "make_dirs",
    "pid_alive",
    "remove_stale_temps",
    "same_file",
    "write_error",
]

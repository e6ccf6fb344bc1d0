"""Crash-safe output, for forcenet's commands and for the engines that write its files.

The public face of the rules in ``docs/safety.md`` (implemented in the private
package ``forcenet._safeio``): :func:`check_output` refuses an output before anything
is computed; :func:`atomic_path` / :func:`atomic_open` write a file so that it is either
complete or untouched; :class:`OutputLock` keeps a second writer off an output for a
whole run; :class:`StagedDir` replaces a set of files in one rename; :func:`make_dirs`
creates output directories with the umask's permissions; :func:`display` names a path
in a message.
"""

from forcenet._safeio import (
    OutputLock,
    StagedDir,
    atomic_open,
    atomic_path,
    check_output,
    display,
    make_dirs,
)

__all__ = [
    "OutputLock",
    "StagedDir",
    "atomic_open",
    "atomic_path",
    "check_output",
    "display",
    "make_dirs",
]

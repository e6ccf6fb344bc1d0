"""Loading the numba kernels: the OpenMP threading layer and wait policy, chosen once,
and numba's on-disk cache of the kernels kept consistent with their sources (a cache
that cannot be written is a warning, never the end of a run)."""

from __future__ import annotations

from pathlib import Path

_THREADING_SET = False
_STAMP = "forcenet-kernels.sha256"


def _drop_stale_cache(package: Path) -> bool:
    """Delete numba's cached machine code of ``package`` when any of its sources changed.

    numba checks a cached function against its own file only: a kernel that calls
    (and compiles in) functions of another module of the package keeps its old machine
    code when only that module changed, e.g. after ``git pull`` in an editable install.
    A hash of all ``*.py`` of the package is kept in ``__pycache__``; when it differs,
    every ``*.nbi`` / ``*.nbc`` there is removed (the kernels compile again once).

    Parameters
    ----------
    package : Path
        Directory of the kernel package.

    Returns
    -------
    bool
        True if a stale cache was removed.
    """
    import hashlib

    h = hashlib.sha256()
    for f in sorted(package.glob("*.py")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    digest = h.hexdigest()
    cache = package / "__pycache__"
    stamp = cache / _STAMP
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    removed = False
    try:
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            f.unlink(missing_ok=True)
            removed = True
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only installation: numba caches elsewhere
        pass
    return removed


_CACHE_GUARDED = False


def _guard_cache_writes() -> None:
    """Make a failed write of numba's kernel cache a warning instead of an error.

    The cache only saves compile time; it is not an output of the run. numba raises
    the ``OSError`` of a cache file it cannot write (``ulimit -f``: "[Errno 27] File
    too large", a full disk, a read-only ``NUMBA_CACHE_DIR``) out of the kernel call,
    which would end the simulation. Instead one line names the cache directory and the
    error, and the kernels of this process are compiled without saving them (numba
    removes its own temporary file of the failed write).
    """
    global _CACHE_GUARDED
    if _CACHE_GUARDED:
        return
    import sys

    from numba.core import caching

    original = caching.Cache.save_overload
    state = {"failed": False}

    def save_overload(self, sig, data):
        if state["failed"]:
            return
        try:
            original(self, sig, data)
        except OSError as exc:
            state["failed"] = True
            where = getattr(self, "_cache_path", None) or "numba's cache directory"
            why = exc.strerror or str(exc)
            print(
                f"forcenet: warning: cannot write the compiled kernels to {where} "
                f"([Errno {exc.errno}] {why}); continuing without the kernel cache "
                "(the next run compiles them again)",
                file=sys.stderr,
                flush=True,
            )

    caching.Cache.save_overload = save_overload
    _CACHE_GUARDED = True


def _machine_busy() -> bool:
    """True when the 1-minute load average leaves no core free for a second thread."""
    import os

    try:
        ncpu = len(os.sched_getaffinity(0))
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        return True
    return load > ncpu - 0.5


def _kernels():
    """Import the numba kernels (and pick the OpenMP threading layer) on first use."""
    global _THREADING_SET
    if not _THREADING_SET:
        import os

        # OpenMP wait policy (speed only, never results). With a free core, GNU OpenMP's
        # default short spin between parallel regions is fastest (measured, N = 5000,
        # 2 threads, quiet machine: 2.6e7 particle-steps/s against 1.4e7 with passive
        # waiting); on an oversubscribed machine spinning threads steal the cores the
        # others need (2 threads ran 2x slower than passive under a load of 4, 50x
        # with OMP_WAIT_POLICY=ACTIVE at a load of 11). So: passive only when the
        # machine is busy when the kernels are first used. A user setting wins.
        if "OMP_WAIT_POLICY" not in os.environ and _machine_busy():
            os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
        import numba

        try:  # numba's default workqueue pool is slower on 2 threads than on 1
            from numba.np.ufunc import omppool  # noqa: F401

            numba.config.THREADING_LAYER = "omp"
        except ImportError:
            pass
        _drop_stale_cache(Path(__file__).resolve().parent / "kernels")
        _guard_cache_writes()
        _THREADING_SET = True
    from sims.dem import kernels

    return kernels

"""Thread-count policy of the DEM engine: never slower on several threads than on one.

The kernels give bitwise identical results for any number of threads (fixed-chunk
reductions, see :mod:`sims.dem.kernels`), so the engine may change its thread count
between two blocks of steps at no cost to the trajectory. On a shared machine a
second thread is a liability as soon as another process holds a core: every
parallel region of a step ends at a barrier, and a thread that waits for its core
stalls the other one (measured, N = 5000, 2 cores with one busy: 2 threads
anywhere between 0.1x and 1.7x the speed of 1 thread, depending on the moment).

:class:`ThreadPolicy` therefore measures instead of guessing: it times one thread
and the requested number for about ``probe_seconds`` each, in interleaved short
sub-blocks (so that a load change during the probe hits both, and a count that
turns out very slow costs no more than that time), keeps the faster (more
threads only when at least ``margin`` faster), and measures again after
``reprobe_seconds`` of integration, an interval that doubles (up to 16 times) while
the choice stays the same, so it follows the machine's load as it changes at a cost
of a few per cent at most.

A probe costs about ``probe_seconds`` at the slow count's rate, which is a large
share of a short run. So before each probe the policy looks at how many cores the
other processes' running threads leave free right now (:func:`cores_free`, from
``/proc/stat`` on Linux): when not even two are free, the probe is skipped
and the next block runs on one thread, until the next probe is due.
With ``threads=1`` it does nothing (one block of all the steps, one thread).
"""

from __future__ import annotations

import os

__all__ = ["ThreadPolicy", "cores_free"]


def _own_running_threads() -> int:
    # threads of this process in state R (an OpenMP worker spinning after a parallel
    # region counts as running, but holds no core another process needs)
    own = 0
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/stat") as f:
                stat = f.read()
        except OSError:  # the thread ended meanwhile
            continue
        if stat[stat.rindex(")") + 2] == "R":
            own += 1
    return own


def cores_free(samples: int = 3) -> int | None:
    """Cores of this process's CPU set not taken by other processes' running threads.

    The most free cores in ``samples`` readings of ``procs_running`` in
    ``/proc/stat`` (all running threads of the machine, at that instant) minus this
    process's own running threads. A reading, not a forecast: the 1-minute load
    average lags by a minute, this does not.

    Parameters
    ----------
    samples : int
        Readings; the largest number of free cores is returned (a process that runs
        for a moment only makes some of them busy).

    Returns
    -------
    int or None
        Free cores (may be 0), or None where ``/proc`` is not available.

    Examples
    --------
    >>> n = cores_free()
    >>> n is None or 0 <= n <= len(os.sched_getaffinity(0))
    True
    """
    try:
        ncpu = len(os.sched_getaffinity(0))
        best = 0
        for _ in range(max(1, int(samples))):
            with open("/proc/stat") as f:
                running = next(int(ln.split()[1]) for ln in f if ln.startswith("procs_running"))
            others = max(0, running - _own_running_threads())
            best = max(best, ncpu - min(ncpu, others))
    except (AttributeError, OSError, StopIteration, ValueError, IndexError):
        return None
    return best


class ThreadPolicy:
    """Choose the thread count of each block of DEM steps from measured step rates.

    Parameters
    ----------
    threads : int
        Largest number of threads to use (the engine's ``threads``).
    probe_seconds : float, s
        Wall time for which each thread count is timed in a probe, in interleaved
        sub-blocks (so a very slow count costs about this much, not more).
    reprobe_seconds : float, s
        Integration time between two probes (doubled, up to 16x, while the choice
        does not change).
    margin : float
        More threads are used only when their step rate exceeds ``margin`` times
        the one-thread rate.
    sub_blocks : int
        Sub-blocks per thread count and probe (steps sized from the best rate seen).
    free_cores : callable or None
        Returns the number of free cores, or None when unknown (then every probe
        runs); default :func:`cores_free`. A probe is skipped when it returns less
        than 2 (no core for a second thread).

    Examples
    --------
    >>> pol = ThreadPolicy(1)
    >>> pol.next_block(500)
    (1, 500)
    """

    def __init__(
        self,
        threads: int,
        *,
        probe_seconds: float = 0.1,
        reprobe_seconds: float = 2.0,
        margin: float = 1.1,
        sub_blocks: int = 8,
        free_cores=None,
    ):
        self.threads = int(threads)
        self.probe_seconds = float(probe_seconds)
        self.reprobe_seconds = float(reprobe_seconds)
        self.margin = float(margin)
        self.sub_blocks = int(sub_blocks)
        self.free_cores = cores_free if free_cores is None else free_cores
        self.skipped_probes = 0
        self.current = self.threads
        self._seconds_per_step = {}
        self._acc: dict[int, list] = {}  # thread count -> [steps, seconds] while probing
        self._since_probe = float("inf")  # integration seconds since the last probe
        self._interval = self.reprobe_seconds
        self.history: list[tuple[int, int, float]] = []  # (threads, steps, seconds)

    @property
    def probing(self) -> bool:
        """True while a probe is under way."""
        return bool(self._acc)

    def next_block(self, left: int) -> tuple[int, int]:
        """Thread count and length of the next block of steps.

        Parameters
        ----------
        left : int
            Steps still to integrate.

        Returns
        -------
        threads : int
            Threads to run the block on.
        steps : int
            Steps in the block, ``1 <= steps <= left``.
        """
        if self.threads == 1:
            return 1, left
        if not self._acc and self._since_probe >= self._interval:
            free = self.free_cores()
            if free is not None and free < 2:
                # another process holds a core: one thread until the next probe is due
                self.skipped_probes += 1
                self.current = 1
                self._interval = self.reprobe_seconds
                self._since_probe = 0.0
            else:
                self._acc = {1: [0, 0.0], self.threads: [0, 0.0]}
        if self._acc:
            # interleaved sub-blocks, the less-measured count first: each count is
            # timed for about ``probe_seconds`` in all, however slow it turns out to be
            th = min(self._acc, key=lambda t: (self._acc[t][1], t))
            return th, min(left, self._probe_steps(th))
        spb = self._seconds_per_step.get(self.current, 1e-3)
        # blocks of at most ``reprobe_seconds`` at the last measured rate, so that a
        # change of load shows up in the accounting soon
        plan = min(self._interval - self._since_probe, self.reprobe_seconds)
        steps = max(1, int(plan / spb) + 1)
        return self.current, min(left, steps)

    def record(self, threads: int, steps: int, seconds: float) -> None:
        """Account a block of steps that has been integrated.

        Parameters
        ----------
        threads : int
            Threads it ran on.
        steps : int
            Steps it integrated.
        seconds : float, s
            Its wall-clock time.
        """
        if self.threads == 1 or steps <= 0:
            return
        self.history.append((threads, steps, seconds))
        del self.history[:-64]
        if threads in self._acc:
            acc = self._acc[threads]
            acc[0] += steps
            acc[1] += seconds
            if all(a[1] >= self.probe_seconds for a in self._acc.values()):
                self._decide()
            return
        self._since_probe += seconds

    def _decide(self) -> None:
        spb = {t: a[1] / a[0] for t, a in self._acc.items()}
        self._seconds_per_step = spb
        self._acc = {}
        choice = self.threads if spb[1] > self.margin * spb[self.threads] else 1
        if choice == self.current:
            self._interval = min(2.0 * self._interval, 16.0 * self.reprobe_seconds)
        else:
            self._interval = self.reprobe_seconds
        self.current = choice
        self._since_probe = 0.0

    def _probe_steps(self, threads: int) -> int:
        # sub-block length from this count's own rate (this probe's, else the last
        # probe's); an unmeasured count starts with the shortest block
        steps, sec = self._acc[threads]
        spb = sec / steps if steps else self._seconds_per_step.get(threads)
        if not spb:
            return 5
        return max(5, int(self.probe_seconds / self.sub_blocks / spb))

    def to_dict(self) -> dict:
        """The policy's state (for logs and benchmarks).

        Returns
        -------
        dict
            Requested and current thread counts, last measured seconds per step,
            probe settings.
        """
        return {
            "threads": self.threads,
            "current": self.current,
            "seconds_per_step": dict(self._seconds_per_step),
            "sub_blocks": self.sub_blocks,
            "probe_seconds": self.probe_seconds,
            "reprobe_seconds": self.reprobe_seconds,
            "margin": self.margin,
            "skipped_probes": self.skipped_probes,
        }

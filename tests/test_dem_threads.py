"""sims.dem.threads.ThreadPolicy: more threads only when measured faster."""

from __future__ import annotations

import numpy as np
import pytest

from sims.dem.threads import ThreadPolicy


def _free(n):
    """A ``free_cores`` callable that always reports ``n`` free cores."""
    return lambda: n


def _drive(pol, rate, steps=100_000):
    """Run ``steps`` through the policy with seconds-per-step ``rate[threads]``."""
    left, used = steps, {}
    while left > 0:
        th, block = pol.next_block(left)
        assert 1 <= block <= left
        pol.record(th, block, block * rate[th])
        used[th] = used.get(th, 0) + block
        left -= block
    return used


def test_one_thread_is_one_block():
    pol = ThreadPolicy(1)
    assert pol.next_block(12345) == (1, 12345)


def test_falls_back_to_one_thread_when_two_are_slower():
    pol = ThreadPolicy(2, probe_seconds=0.01, reprobe_seconds=1.0, free_cores=_free(None))
    used = _drive(pol, {1: 1e-4, 2: 5e-4})  # a busy core: 2 threads 5x slower
    assert pol.current == 1
    assert used[2] < 0.02 * used[1]  # only probe blocks on 2 threads


def test_keeps_two_threads_when_they_are_faster():
    pol = ThreadPolicy(2, probe_seconds=0.01, reprobe_seconds=1.0, free_cores=_free(None))
    used = _drive(pol, {1: 1e-4, 2: 0.6e-4})
    assert pol.current == 2
    assert used[1] < 0.02 * used[2]


def test_not_faster_by_the_margin_means_one_thread():
    pol = ThreadPolicy(2, margin=1.1, free_cores=_free(None))
    _drive(pol, {1: 1e-4, 2: 0.95e-4}, steps=5000)
    assert pol.current == 1


def test_follows_a_change_of_load():
    pol = ThreadPolicy(2, probe_seconds=0.01, reprobe_seconds=0.5, free_cores=_free(None))
    _drive(pol, {1: 1e-4, 2: 0.6e-4}, steps=20_000)
    assert pol.current == 2
    _drive(pol, {1: 1e-4, 2: 4e-4}, steps=40_000)  # another process takes a core
    assert pol.current == 1
    _drive(pol, {1: 1e-4, 2: 0.6e-4}, steps=20_000)  # and leaves
    assert pol.current == 2


def test_no_probe_while_another_process_holds_the_second_core():
    # free_cores reports 1 free core: no probe (which would cost ~probe_seconds at the
    # stalled 2-thread rate), one thread; when the core frees up, the next due probe runs
    free = [1]
    pol = ThreadPolicy(2, probe_seconds=0.01, reprobe_seconds=0.5, free_cores=lambda: free[0])
    used = _drive(pol, {1: 1e-4, 2: 50e-4}, steps=20_000)  # 2 s of steps on 1 thread
    assert used == {1: 20_000}
    assert pol.current == 1 and pol.skipped_probes >= 2
    free[0] = 2
    _drive(pol, {1: 1e-4, 2: 0.6e-4}, steps=20_000)
    assert pol.current == 2
    assert pol.to_dict()["skipped_probes"] == pol.skipped_probes


def test_cores_free_reads_this_machine():
    from sims.dem.threads import cores_free

    n = cores_free()
    if n is None:
        pytest.skip("no /proc/stat here")
    import os

    assert 0 <= n <= len(os.sched_getaffinity(0))
    # a busy-looping child process is always runnable: it takes a core in every reading
    import subprocess
    import sys
    import time

    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        busy = min(cores_free() for _ in range(5))
    finally:
        hog.kill()
        hog.wait()
    assert busy <= len(os.sched_getaffinity(0)) - 1


def test_engine_on_two_threads_is_bitwise_the_one_thread_run():
    pytest.importorskip("numba")
    from forcenet.core.box import Box
    from sims.base import StressTarget
    from sims.dem.engine import DEMEngine, make_gas

    rng = np.random.default_rng(3)
    r = rng.uniform(0.8e-3, 1.2e-3, 150)
    pos, box = make_gas(r, 0.6, rng=4)
    runs = []
    for threads, switch_often in ((1, False), (2, False), (2, True)):
        eng = DEMEngine(pos, r, Box(box.Lx, box.Ly), threads=threads)
        eng.set_target(StressTarget.hydrostatic(50.0))
        pol = eng.thread_policy
        if switch_often:  # probe every millisecond: both thread counts, block by block
            pol.probe_seconds, pol.reprobe_seconds = 1e-4, 1e-3
            pol.free_cores = _free(None)  # probe even when the machine is busy
        eng.run(600)
        if switch_often:
            assert {th for th, _, _ in pol.history} == {1, 2}
        runs.append((eng.snapshot().positions, eng.snapshot().contacts.fn))
    for p, f in runs[1:]:
        np.testing.assert_array_equal(p, runs[0][0])
        np.testing.assert_array_equal(f, runs[0][1])


def test_a_very_slow_thread_count_costs_about_the_probe_time():
    # 2 threads 100x slower (a core lost): each probe spends ~probe_seconds on them
    pol = ThreadPolicy(2, probe_seconds=0.05, reprobe_seconds=1.0, free_cores=_free(None))
    decisions = []
    decide = pol._decide
    pol._decide = lambda: (decisions.append(1), decide())
    rate = {1: 1e-4, 2: 1e-2}
    used = _drive(pol, rate, steps=200_000)  # 20 s on one thread
    assert pol.current == 1
    assert len(decisions) >= 3
    assert used[2] * rate[2] / len(decisions) < 2 * pol.probe_seconds

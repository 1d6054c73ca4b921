"""Run control (hevpg_modes.base.run_control): worker memory tuning, a stopped pool that leaves nothing for exit.

Output locks are checked with the commands that take them (tests/test_bad_input.py: a concurrent run is
refused, a stale lock taken over) and signals with real runs (tests/cli/test_interrupts.py).
"""

import sys
import time

import pytest

from hevpg_modes.base import run_control


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")
def test_worker_malloc_tuning_only_under_a_fixed_trim_threshold(monkeypatch):
    monkeypatch.setattr(run_control, "_MALLOC_TUNED", False)
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    assert run_control.tune_worker_malloc() is False  # a plain process: left alone
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")  # as a Dask nanny starts its workers
    assert run_control.tune_worker_malloc() is True
    assert run_control.tune_worker_malloc() is False  # once per process


def test_a_stopped_pool_leaves_no_wakeup_for_the_exit_hook():
    """After ``stop_pool`` of a busy pool, its manager thread is gone and its wake-up pipe closed.

    Python 3.11's exit hook writes to every live pool's wake-up pipe without a lock; a pipe closed by the
    manager thread during that write printed a traceback after a command's "interrupted" line (seen in
    CI on ``hevpg compare`` stopped by SIGTERM). With the thread joined, the hook finds the pipe closed.
    """
    from concurrent.futures import process as futures_process

    pool = run_control.make_pool(2)
    futures = [pool.submit(time.sleep, 30) for _ in range(4)]
    while not all(proc.is_alive() for proc in (pool._processes or {}).values()) or len(pool._processes) < 2:
        time.sleep(0.05)
    manager = pool._executor_manager_thread
    wakeup = futures_process._threads_wakeups[manager]
    t0 = time.monotonic()
    run_control.stop_pool(pool)
    assert time.monotonic() - t0 < 3.0
    assert not manager.is_alive()
    assert wakeup._closed
    wakeup.wakeup()  # what the exit hook does: a no-op now, not a write to a closed pipe
    assert all(f.cancelled() or f.done() for f in futures[2:])

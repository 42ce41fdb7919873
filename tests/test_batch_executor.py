"""laydown_opt.batch.make_executor: a thin wrapper of crane_core.parallel.executor."""

from __future__ import annotations

import os

from laydown_opt.batch import make_executor


def _pid_and_square(x):
    return os.getpid(), x * x


def test_make_executor_runs_in_worker_processes_and_shuts_down():
    assert make_executor(1) is None                   # serial, nothing to close
    ex = make_executor(2)
    try:
        assert ex._max_workers == 2                   # the pool's attributes pass through
        out = list(ex.map(_pid_and_square, range(6)))
        assert [sq for _, sq in out] == [x * x for x in range(6)]
        pids = {pid for pid, _ in out}
        assert os.getpid() not in pids                # really in other processes
        procs = list(ex._processes.values())
    finally:
        ex.shutdown()
        ex.shutdown()                                 # twice is harmless
    for p in procs:
        p.join(5.0)
        assert not p.is_alive()

"""A deadline for one native solver call that has no working limit of its own (FATROP).

FATROP 1.1.8 (the version CasADi 3.8 bundles) can loop inside one search-direction
computation: its inertia-correction loop (``IpSearchDirImpl::compute_search_dir``) has no
upper bound on the primal regularisation, so when the restoration phase's KKT matrix stays
"indefinite" it factorises forever without finishing an iteration; ``max_iter`` is only
checked between iterations and no Python callback runs (docs/planner.md, FATROP).  The only
way to bound such a call is to run it where it can be killed: :func:`call_guarded` forks the
process, solves in the child and sends the result (``x, f, g, lam_x, lam_g`` and the
solver's stats) back through a pipe; the parent waits with a deadline and kills the child
when it passes.

The deadline is a CPU-time budget of the child (``RLIMIT_CPU``, so a loaded machine, which
slows the wall clock but not the CPU time a solve needs, does not trigger it), with the
caller's wall-clock limit as a cap.  :class:`CpuModel` sets the budget from what earlier
solves of the same kind cost per iteration.

Where ``os.fork`` is missing (Windows) or the budget is None the call runs in-process.  A
Ctrl-C (or SIGTERM) while the parent waits ends the wait with ``KeyboardInterrupt`` (or
:class:`crane_core.signals.Terminated`), the child killed and reaped first: no child outlives
the call.
"""

from __future__ import annotations

import ctypes
import math
import os
import pickle
import selectors
import signal
import struct
import sys
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

try:
    import resource
except ImportError:  # pragma: no cover - not POSIX: no fork either
    resource = None

__all__ = ["GuardResult", "call_guarded", "race", "CpuModel", "fork_available", "cores"]

_OUTPUTS = ("x", "f", "g", "lam_x", "lam_g")


def fork_available() -> bool:
    return hasattr(os, "fork") and hasattr(os, "wait4") and resource is not None


def cores() -> int:
    """CPU cores this process may use: its affinity mask where the OS has one, capped by a
    cgroup v2 CPU quota (``/sys/fs/cgroup/cpu.max``: a container limited to one CPU on a
    many-core host has one core for the race, not the host's count)."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    try:
        with open("/sys/fs/cgroup/cpu.max") as f:
            quota, period = f.read().split()[:2]
        if quota != "max":
            n = min(n, max(1, int(float(quota) // float(period))))
    except (OSError, ValueError):
        pass
    return n


@dataclass
class GuardResult:
    """What one guarded call gave: ``sol`` (numpy column vectors keyed like an nlpsol
    result) and ``stats`` when the solver returned, else ``killed`` with ``reason``."""

    sol: dict | None
    stats: dict
    killed: bool = False
    reason: str = ""
    wall: float = 0.0
    cpu: float = 0.0  # the child's CPU time (user + system), s; 0 in-process
    forked: bool = False
    overhead: float = 0.0  # parent's wall time outside the child's solve, s (fork, pipe)


def _plain(v):
    """A picklable copy of a stats value (CasADi returns plain Python types; be safe)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (bool, int, float, str)) or v is None:
        return v
    try:
        return float(v)
    except (TypeError, ValueError):
        return repr(v)


def _solve_in_process(solver, args: dict):
    sol = solver(**args)
    out = {k: np.array(sol[k].full()) for k in _OUTPUTS if k in sol}
    return out, dict(solver.stats())


_SOLVE = _solve_in_process
"""The solver call :func:`call_guarded` makes by default (tests replace it)."""


def _die_with_parent(parent: int) -> None:  # pragma: no cover - the child
    """Linux: SIGKILL this child when the parent dies (a parent killed outright, SIGKILL or
    an unhandled SIGTERM, cannot reap it; RLIMIT_CPU bounds it elsewhere)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError, TypeError):
        return
    if os.getppid() != parent:  # the parent died before the prctl
        os._exit(1)


def _child(solve, solver, args, wfd: int, cpu_budget: float | None, parent: int,
           mask=None) -> None:  # pragma: no cover - the child
    """Body of the forked child: never returns (``os._exit``), never runs the parent's
    Python clean-up (atexit handlers, buffered output)."""
    code = 1
    try:
        if sys.platform.startswith("linux"):
            _die_with_parent(parent)
        # the parent owns the signals: a Ctrl-C on the terminal reaches the whole process
        # group, and the parent kills this child in its own clean-up
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        if mask is not None:  # blocked across the fork (_spawn): the parent's mask again
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # SIGXCPU must not dump core
        if cpu_budget is not None:
            soft = max(1, int(math.ceil(cpu_budget)))
            resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 5))
        t0 = time.perf_counter()
        sol, stats = solve(solver, args)
        payload = pickle.dumps(("ok", sol, _plain(stats), time.perf_counter() - t0),
                               protocol=pickle.HIGHEST_PROTOCOL)
        code = 0
    except BaseException as e:  # noqa: BLE001 - reported to the parent
        payload = pickle.dumps(("error", f"{type(e).__name__}: {e}", {}, 0.0))
    try:
        data = struct.pack("<Q", len(payload)) + payload
        view = memoryview(data)
        while view:
            n = os.write(wfd, view)
            view = view[n:]
    finally:
        os._exit(code)


def _read_all(rfd: int, deadline: float, pid: int) -> bytes | None:
    """Everything the child writes before EOF, or None when ``deadline`` (perf_counter)
    passes first."""
    chunks = []
    with selectors.DefaultSelector() as sel:  # not select.select: no limit at fd 1024
        sel.register(rfd, selectors.EVENT_READ)
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                return None
            if not sel.select(min(left, 1.0)):
                continue
            b = os.read(rfd, 1 << 20)
            if not b:
                return b"".join(chunks)
            chunks.append(b)


_MASKED = {signal.SIGINT, signal.SIGTERM}
"""Signals held back while a child is forked (:func:`_spawn`)."""


def _spawn(solve, solver, args, cpu_budget, register) -> None:
    """Fork one child that solves and writes its result to a pipe; ``register(pid, read
    end)`` is called before any signal can interrupt the parent again.

    SIGINT and SIGTERM are blocked across the fork: a Ctrl-C that lands while ``os.fork``
    runs its at-fork hooks (logging's ``_releaseLock`` in the parent) would otherwise be
    raised inside the hook, where Python prints it as an ignored exception with a
    traceback and then forgets it (seen once in the random-moment signal test).  Blocked,
    it stays pending and is raised when the mask is restored, after the child is
    registered, so the caller's clean-up kills and reaps it."""
    parent = os.getpid()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _MASKED)
    try:
        rfd, wfd = os.pipe()
    except BaseException:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
        raise
    try:
        pid = os.fork()
    except BaseException:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
        os.close(rfd)
        os.close(wfd)
        raise
    if pid == 0:  # pragma: no cover - the child
        os.close(rfd)
        _child(solve, solver, args, wfd, cpu_budget, parent, old)
    os.close(wfd)
    try:
        register(pid, rfd)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a pending signal is raised now


def _result(data: bytes | None, status: int, ru, wall: float, cpu_budget, wall_limit,
            killed_by_us: bool = False, what: str = "FATROP",
            raise_errors: bool = True) -> GuardResult:
    """The GuardResult of a reaped child from what it wrote (``data``; None: the wall-time
    cap passed); ``what`` names the solver in the reason.  A call that raised in the child
    raises ``RuntimeError`` here, or (``raise_errors=False``, a race) is a failed result."""
    cpu = ru.ru_utime + ru.ru_stime
    if data is None:
        return GuardResult(None, {}, True, f"no result within the wall-time cap of "
                           f"{wall_limit:g} s ({what} killed)", wall, cpu, True)
    if not data:
        if killed_by_us:
            why = "stopped: another solve of the race finished first"
        elif os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGXCPU:
            why = f"CPU budget of {math.ceil(cpu_budget):g} s exceeded"
        else:
            why = f"the solver process ended without a result (status {status})"
        return GuardResult(None, {}, True, f"{why} ({what} killed after {cpu:.2f} s "
                           f"CPU, {wall:.2f} s wall)", wall, cpu, True)
    (n,) = struct.unpack("<Q", data[:8])
    kind, sol, stats, t_solve = pickle.loads(data[8:8 + n])
    if kind != "ok":
        if raise_errors:
            raise RuntimeError(f"the guarded solver call failed in its process: {sol}")
        return GuardResult(None, {}, True, f"the solver call raised in its process: {sol}",
                           wall, cpu, True)
    return GuardResult(sol, stats, False, "", wall, cpu, True, max(0.0, wall - t_solve))


def _kill_reap(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:  # pragma: no cover
        pass
    os.waitpid(pid, 0)


def call_guarded(solver, args: dict, cpu_budget: float | None, wall_limit: float,
                 solve=None) -> GuardResult:
    """Call ``solver(**args)`` (a CasADi nlpsol Function) with a deadline.

    ``cpu_budget`` (s of the child's CPU time) None, or no ``os.fork``: in-process, no
    deadline.  ``wall_limit`` (s) caps the wall time the parent waits.  ``solve(solver,
    args) -> (sol, stats)`` replaces the solver call (tests)."""
    solve = solve or _SOLVE
    t0 = time.perf_counter()
    if cpu_budget is None or not fork_available():
        sol, stats = solve(solver, args)
        return GuardResult(sol, stats, wall=time.perf_counter() - t0)
    child: dict = {}
    reaped = False
    try:
        _spawn(solve, solver, args, cpu_budget,
               lambda p, r: child.update(pid=p, rfd=r))
        pid, rfd = child["pid"], child["rfd"]
        data = _read_all(rfd, t0 + wall_limit, pid)
        if data is None:
            os.kill(pid, signal.SIGKILL)
        _, status, ru = os.wait4(pid, 0)
        reaped = True
        return _result(data, status, ru, time.perf_counter() - t0, cpu_budget, wall_limit)
    finally:
        if child:
            os.close(child["rfd"])
            if not reaped:  # an interrupt (or any error) while waiting: no child outlives us
                _kill_reap(child["pid"])


def race(calls, accept, wall_limit: float, solve=None) -> tuple[int, list]:
    """Run several solver calls at once, each in its own forked child, and keep the first
    one that ``accept(index, stats)`` (converged): the others are killed at that moment.

    ``calls`` is a sequence of ``(solver, args, cpu_budget)``; ``wall_limit`` (s) caps the
    whole race.  Returns ``(index of the winner or -1, [GuardResult per call])``: a call
    stopped because another won has ``killed`` set and a ``reason`` saying so; with no
    winner every call ran to its end (or its budget).  This is a portfolio, like the
    concurrent optimisers of LP solvers (several algorithms started together, the first to
    finish wins): a warm re-solve raced against a cold one costs, in wall time, the faster
    of the two plus a fork, so it is never slower than the cold solve alone on a machine
    with a core for each.  A call that raises in its child is a failed contender, not an
    error of the race.  A Ctrl-C (or SIGTERM) while waiting kills and reaps every child
    before it propagates.  Needs ``os.fork`` (:func:`fork_available`)."""
    solve = solve or _SOLVE
    t0 = time.perf_counter()
    running = {}  # read fd -> (index, pid, chunks)
    results: list = [None] * len(calls)
    winner = -1
    sel = selectors.DefaultSelector()  # not select.select: no limit at fd 1024
    try:
        for i, (solver, args, budget) in enumerate(calls):
            _spawn(solve, solver, args, budget,
                   lambda p, r, i=i: running.__setitem__(r, (i, p, [])))
        for rfd in running:
            sel.register(rfd, selectors.EVENT_READ)
        while running:
            left = t0 + wall_limit - time.perf_counter()
            if left <= 0:
                break
            for key, _ in sel.select(min(left, 1.0)):
                rfd = key.fd
                i, pid, chunks = running[rfd]
                b = os.read(rfd, 1 << 20)
                if b:
                    chunks.append(b)
                    continue
                sel.unregister(rfd)
                del running[rfd]
                os.close(rfd)
                _, status, ru = os.wait4(pid, 0)
                r = _result(b"".join(chunks), status, ru, time.perf_counter() - t0,
                            calls[i][2], wall_limit, what="the solver", raise_errors=False)
                results[i] = r
                if winner < 0 and not r.killed and accept(i, r.stats):
                    winner = i
            if winner >= 0:
                break
    finally:
        sel.close()
        # losers, a passed cap, an interrupt: with SIGINT/SIGTERM held back (a second
        # Ctrl-C is raised after it), every child is killed, then each is reaped
        old = signal.pthread_sigmask(signal.SIG_BLOCK, _MASKED)
        try:
            left_over = list(running.items())
            for _fd, (_i, pid, _) in left_over:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:  # pragma: no cover
                    pass
            for rfd, (i, pid, _) in left_over:
                os.close(rfd)
                _, status, ru = os.wait4(pid, 0)
                results[i] = _result(b"" if winner >= 0 else None, status, ru,
                                     time.perf_counter() - t0, calls[i][2], wall_limit,
                                     killed_by_us=winner >= 0, what="the solver")
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
    return winner, results


class CpuModel:
    """CPU seconds per iteration and per interval of recent guarded solves, by kind of
    stage function (compiled or not); the budget of the next solve is ``factor *
    iterations * N *`` the largest of the last :attr:`KEEP` of them, at least
    :attr:`MIN_BUDGET` s.  Before any measurement :attr:`PRIOR` is used."""

    KEEP = 16
    MIN_BUDGET = 2.0
    PRIOR = {"compiled": 2e-4, "uncompiled": 2e-3}  # s per iteration per interval

    def __init__(self):
        self._seen: dict = {}

    def per_iter_interval(self, kind: str) -> float:
        d = self._seen.get(kind)
        if not d:
            return self.PRIOR.get(kind, max(self.PRIOR.values()))
        return max(d)

    def budget(self, kind: str, n_intervals: int, iterations: int, factor: float) -> float:
        return max(self.MIN_BUDGET,
                   factor * iterations * n_intervals * self.per_iter_interval(kind))

    def record(self, kind: str, n_intervals: int, iterations: int, cpu: float) -> None:
        if iterations >= 10 and cpu > 0:  # a handful of iterations says little
            self._seen.setdefault(kind, deque(maxlen=self.KEEP)).append(
                cpu / (iterations * n_intervals))


CPU_MODEL = CpuModel()
"""The process-wide model (every problem of the process shares the measurements)."""

"""One way to get an executor: serial, local processes, or a Dask scheduler.

:func:`executor` is a context manager that yields a :class:`concurrent.futures.Executor`
(or ``None`` for serial, in-process work) and always releases what it made: a process
pool is shut down, a Dask client is closed.  :func:`executor_workers` reads the worker
count back (for chunk sizing).

Faults end (issue 16):

* local worker processes die with their parent: each sets ``PR_SET_PDEATHSIG`` (Linux,
  through ``prctl``) and, everywhere, a thread that polls ``os.getppid()`` and exits when
  the parent is gone, so ``kill -9`` of a command leaves no worker running;
* a Dask address is checked before any client is made (:func:`check_scheduler_address`:
  a malformed one is a ConfigError, exit 2); the port is probed: one that refuses, that
  accepts but never speaks, or that sends something other than a Dask handshake (an SSH
  or HTTP banner) is refused with a clear message instead of a hang or a 3 EiB
  allocation;
* every Dask call has a timeout: connecting (``connect_timeout``, default 10 s), each task
  (``task_timeout``, default 1 h, ``CRANE_DASK_TASK_TIMEOUT``), and a scheduler that
  disappears mid-run fails every pending task with :class:`SchedulerLostError` within
  ``connect_timeout`` instead of waiting for ever.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os
import re
import signal
import socket
import struct
import sys
import threading
import time

from .config import ConfigError

__all__ = ["executor", "executor_workers", "check_workers", "check_scheduler_address",
           "SchedulerLostError", "die_with_parent"]

CONNECT_TIMEOUT = 10.0
TASK_TIMEOUT = 3600.0
_ADDRESS = re.compile(r"^(?:(tcp|tls|ucx|ws|wss)://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+)"
                      r":(\d{1,5})$")


class SchedulerLostError(RuntimeError):
    """The Dask scheduler disappeared (or a task ran over its timeout): exit 1."""


def check_scheduler_address(address, key: str = "--scheduler") -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a Dask scheduler address ``[tcp://]HOST:PORT``; a
    ConfigError naming ``key`` when it is malformed."""
    if isinstance(address, str) and address.startswith("inproc://") and len(address) > 9:
        return "inproc", address[9:], 0     # an in-process scheduler (LocalCluster)
    m = _ADDRESS.match(address) if isinstance(address, str) else None
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise ConfigError(key, address, "must be a Dask scheduler address like "
                          "tcp://HOST:PORT (port 1-65535)")
    return m.group(1) or "tcp", m.group(2).strip("[]"), int(m.group(3))


def _probe(address: str, timeout: float, key: str) -> None:
    """Refuse a tcp address that is not a Dask scheduler, before Dask reads from it."""
    scheme, host, port = check_scheduler_address(address, key)
    if scheme != "tcp":
        return
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except OSError as exc:
        raise ConfigError(key, address, f"no Dask scheduler answers there ({exc})") from None
    with sock:
        # a scheduler sends its handshake at once: 8 bytes giving the (small) length of
        # the message that follows.  Nothing, or a huge length (a banner's first bytes
        # read as a number), is not Dask.
        sock.settimeout(timeout)
        head = b""
        try:
            while len(head) < 8:
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
        except OSError:
            pass
    if len(head) < 8:
        raise ConfigError(key, address, f"accepts connections but does not speak the Dask "
                          f"protocol (no handshake within {timeout:g} s)")
    (n,) = struct.unpack("<Q", head)
    if n > 1 << 24:
        raise ConfigError(key, address, f"is not a Dask scheduler (it sent {head!r})")


class _DaskExecutor(cf.Executor):
    """A Dask client's executor whose every future ends: each task within ``task_timeout``,
    all pending ones within ``lost_timeout`` of the scheduler going away."""

    def __init__(self, client, address: str, task_timeout: float, lost_timeout: float):
        self._client = client
        self._inner = client.get_executor()
        self._address = address
        self._task_timeout = task_timeout
        self._lost_timeout = lost_timeout
        self._pending: dict[cf.Future, tuple[cf.Future, float]] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._watch = threading.Thread(target=self._watchdog, daemon=True,
                                       name="crane-dask-watchdog")
        self._watch.start()

    def submit(self, fn, /, *args, **kwargs):
        inner = self._inner.submit(fn, *args, **kwargs)
        outer: cf.Future = cf.Future()
        outer.set_running_or_notify_cancel()
        with self._lock:
            self._pending[outer] = (inner, time.monotonic())

        def copy(f):
            with self._lock:
                self._pending.pop(outer, None)
            if outer.done():
                return
            try:
                outer.set_result(f.result())
            except BaseException as exc:  # noqa: BLE001 - handed to the caller
                if isinstance(exc, cf.CancelledError):
                    exc = SchedulerLostError(f"the Dask scheduler at {self._address} "
                                             "cancelled or lost the task")
                with contextlib.suppress(cf.InvalidStateError):
                    outer.set_exception(exc)

        inner.add_done_callback(copy)
        return outer

    def _fail_all(self, exc_of) -> None:
        with self._lock:
            items = list(self._pending.items())
            self._pending.clear()
        for outer, (inner, _) in items:
            with contextlib.suppress(cf.InvalidStateError):
                outer.set_exception(exc_of())
            with contextlib.suppress(Exception):
                inner.cancel()

    def _watchdog(self):
        lost_since = None
        while not self._stop.wait(0.25):
            status = getattr(self._client, "status", "running")
            now = time.monotonic()
            if status == "running":
                lost_since = None
            else:
                lost_since = lost_since or now
                if status in ("closed", "closing", "failed") or (
                        now - lost_since > self._lost_timeout):
                    self._fail_all(lambda: SchedulerLostError(
                        f"the Dask scheduler at {self._address} disappeared "
                        f"(client {status})"))
                    continue
            with self._lock:
                late = [o for o, (_, t0) in self._pending.items()
                        if now - t0 > self._task_timeout]
                for o in late:
                    self._pending.pop(o, None)
            for o in late:
                with contextlib.suppress(cf.InvalidStateError):
                    o.set_exception(SchedulerLostError(
                        f"a Dask task ran over its timeout of {self._task_timeout:g} s "
                        f"(scheduler {self._address})"))

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False):
        self._stop.set()
        self._fail_all(lambda: SchedulerLostError("the executor was shut down"))
        with contextlib.suppress(Exception):
            self._inner.shutdown(wait=False)


# ----------------------------------------------------------------- local workers
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Make this (worker) process end when ``parent_pid`` ends: ``prctl(PR_SET_PDEATHSIG,
    SIGKILL)`` on Linux, and a daemon thread polling ``os.getppid()`` everywhere (the
    initializer of every local worker pool of :func:`executor`)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before the line above ran
        os._exit(1)
    # Ctrl-C goes to the whole process group: the parent handles it, workers end with it
    with contextlib.suppress(ValueError, OSError):
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    def poll():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=poll, daemon=True, name="crane-parent-watch").start()


def check_workers(workers, key: str = "workers", allow_none: bool = False):
    """A worker count: an integer >= 1 (``None`` allowed when ``allow_none``)."""
    if workers is None and allow_none:
        return None
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(key, workers, "must be an integer >= 1")
    if workers > 1024:
        raise ConfigError(key, workers, "must be at most 1024 worker processes")
    return workers


@contextlib.contextmanager
def executor(workers: int | None = 1, scheduler: str | None = None, *,
             default_workers: int | None = None, key: str = "workers",
             connect_timeout: float | None = None, task_timeout: float | None = None):
    """Yield an executor for ``workers`` local processes, a Dask scheduler's executor, or
    ``None`` (serial) for one worker without a scheduler.

    ``workers=None`` means ``default_workers`` (or the CPU count).  ``scheduler`` (the
    address of a running ``dask.distributed`` scheduler) needs the optional dependency
    ``pip install "laydown-opt[dask]"``.  The pool or client is closed on exit, also on
    an exception.  ``connect_timeout`` / ``task_timeout`` (s) bound every Dask call (see
    the module docstring); local workers die with this process.
    """
    if scheduler:
        try:
            from dask.distributed import Client
        except ImportError as exc:  # pragma: no cover - depends on the optional extra
            raise ImportError('--scheduler needs Dask: pip install "laydown-opt[dask]"'
                              ) from exc
        import dask

        connect_timeout = CONNECT_TIMEOUT if connect_timeout is None else connect_timeout
        if task_timeout is None:
            task_timeout = float(os.environ.get("CRANE_DASK_TASK_TIMEOUT", TASK_TIMEOUT))
        _probe(scheduler, min(connect_timeout, 5.0), "--scheduler")
        t = f"{connect_timeout:g}s"
        # Dask logs each lost connection with a traceback: the one clear error is ours
        import logging

        quiet = logging.getLogger("distributed")
        level = quiet.level
        if not quiet.isEnabledFor(logging.INFO):
            quiet.setLevel(logging.CRITICAL)
        # tcp: how long a silent peer is kept (Dask needs >= 11 s: keep-alive probes)
        with dask.config.set({"distributed.comm.timeouts.connect": t,
                              "distributed.comm.timeouts.tcp": f"{max(connect_timeout, 30):g}s"}):
            try:
                client = Client(scheduler, timeout=t, set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise ConfigError("--scheduler", scheduler, f"no Dask scheduler answers "
                                  f"there within {t} ({exc})") from None
            ex = _DaskExecutor(client, scheduler, task_timeout, connect_timeout)
            try:
                yield ex
            finally:
                ex.shutdown(wait=False)
                with contextlib.suppress(Exception):
                    client.close(timeout=connect_timeout)
                quiet.setLevel(level)
        return
    if workers is None:
        workers = default_workers or os.cpu_count() or 1
    workers = check_workers(workers, key)
    if workers == 1:
        yield None
        return
    pool = cf.ProcessPoolExecutor(max_workers=workers, initializer=die_with_parent,
                                  initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        # an error or an interrupt: do not wait for running tasks, end the workers now
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for pr in procs:
            with contextlib.suppress(Exception):
                pr.kill()
        for pr in procs:
            with contextlib.suppress(Exception):
                pr.join(5.0)
        raise
    else:
        pool.shutdown(wait=True, cancel_futures=True)


def executor_workers(ex) -> int | None:
    """Worker count of a process pool or a Dask client executor; None when unknown."""
    n = getattr(ex, "_max_workers", None)                  # ProcessPoolExecutor
    if isinstance(n, int):
        return n
    client = getattr(ex, "_client", None)                  # distributed.ClientExecutor
    try:
        return int(sum(client.nthreads().values())) or None
    except Exception:  # noqa: BLE001 - anything else: unknown
        return None

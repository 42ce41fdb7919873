"""SIGINT and SIGTERM honoured wherever they arrive: one process-wide interrupt flag.

Python delivers a signal by running its handler between two bytecodes of the main thread.
Inside native code that calls back into Python (CasADi's Ipopt/FATROP solvers and its
integrators poll ``PyErr_CheckSignals``) the exception the handler raises is caught in C++:
Ipopt reports "Unknown Exception caught", an integrator a failed step, and the Python code
above sees an ordinary failed solve, or a ``SystemError``.  So the handler installed by
:func:`install` (``crane_core.cli.run_command`` does it for every command) first records
the signal in a flag and only then raises; code that calls native solvers asks the flag
afterwards:

* :func:`check_interrupted` raises ``KeyboardInterrupt`` (SIGINT) or :class:`Terminated`
  (SIGTERM) when a signal has arrived: call it after every solve or integration and before
  trusting its result (the planner does, ``crane_core.io`` does before every commit);
* :func:`interruptible` wraps one native call with that check (also when the call
  raised);
* :func:`interrupted` returns the signal number (or None) without raising;
* :func:`deferred` blocks both signals for a short critical section (the commit of an
  output directory, the clean-up after a failure) and delivers them when it ends, so a
  second Ctrl-C cannot cut a clean-up short.

A second signal while the first one is being handled (the run is unwinding and cleaning
up) is only reported ("still cleaning up"); a third one ends the process at once with the
exit code of the first (130 or 143): what it leaves behind is repaired by the next run
(``crane_core.io``).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

__all__ = ["Terminated", "install", "interrupted", "check_interrupted", "interrupt_error",
           "interruptible", "reset", "deferred", "EXIT_CODES"]

EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
"""Exit code of a run ended by each signal (128 + the signal number)."""

_HANDLED = (signal.SIGINT, signal.SIGTERM)
_state = {"signum": None, "count": 0}


class Terminated(BaseException):
    """Raised in the main thread on SIGTERM, so clean-up runs as for Ctrl-C."""


def interrupt_error(signum: int | None = None) -> BaseException:
    """The exception a signal becomes: ``KeyboardInterrupt`` or :class:`Terminated`."""
    signum = _state["signum"] if signum is None else signum
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def interrupted() -> int | None:
    """The first SIGINT/SIGTERM received since :func:`install` (or :func:`reset`), or None."""
    return _state["signum"]


def check_interrupted() -> None:
    """Raise ``KeyboardInterrupt`` / :class:`Terminated` if a signal has arrived.

    The one hook for code that runs native solvers or integrators: call it right after each
    solve/integration (and in iteration callbacks) so that an interrupt swallowed by C++ code
    is never taken for a failed start point or a failed step.
    """
    if _state["signum"] is not None:
        raise interrupt_error()


@contextlib.contextmanager
def interruptible():
    """Wrap one native solve or integration: when a signal arrived during it, the block ends
    in ``KeyboardInterrupt`` / :class:`Terminated`, whatever the native code made of it (a
    "Unknown Exception caught" status, a failed step, a ``SystemError``, a normal return).
    """
    try:
        yield
    except BaseException:
        if _state["signum"] is not None:
            raise interrupt_error() from None
        raise
    check_interrupted()


def reset() -> None:
    """Forget a recorded signal (tests, or a long-lived process that handled it)."""
    _state["signum"] = None
    _state["count"] = 0


def _handler(signum, frame):  # pragma: no cover - exercised through subprocess tests
    _state["count"] += 1
    if _state["signum"] is None:
        _state["signum"] = signum
        raise interrupt_error(signum)
    if _state["count"] == 2:
        with contextlib.suppress(Exception):
            sys.stderr.write("interrupt received again: still cleaning up (once more to "
                             "quit at once; the next run repairs what is left)\n")
        return
    os._exit(EXIT_CODES.get(_state["signum"], 130))


def install():
    """Install the handler for SIGINT and SIGTERM (main thread only); returns a function
    that restores the handlers found before the first install (re-installing, as
    ``crane_core.cli.start`` then ``run_command`` do, restores the outer ones).  Clears
    the flag."""
    reset()
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    outer = _state.setdefault("outer", {})
    previous = {}
    for s in _HANDLED:
        try:
            prev = signal.signal(s, _handler)
        except (ValueError, OSError):  # pragma: no cover - embedded interpreters
            continue
        if prev is not _handler:
            outer[s] = prev
        previous[s] = outer.get(s, signal.SIG_DFL)

    def restore():
        # with the signals held back: one that arrives while the handlers are swapped
        # would otherwise run this module's handler half-way through, which raises the
        # interrupt out of run_command's clean-up with a traceback (seen once in the
        # random-moment signal test, a SIGINT just after the plan was released); held, it
        # reaches the restored handler (the CLI's early handler ends the process with
        # its code and one line)
        with deferred():
            for s, h in previous.items():
                with contextlib.suppress(ValueError, TypeError, OSError):
                    signal.signal(s, h)
        outer.clear()
        # the command has mapped its signal to an exit code: later API calls in this
        # process (tests, notebooks) must not find it still pending
        _state["signum"] = None
        _state["count"] = 0

    return restore


@contextlib.contextmanager
def deferred():
    """Block SIGINT and SIGTERM for the duration of the block; a signal that arrives meanwhile
    is delivered (and raises) right after it.  A no-op outside the main thread or where
    ``pthread_sigmask`` is missing."""
    can = (hasattr(signal, "pthread_sigmask")
           and threading.current_thread() is threading.main_thread())
    if not can:
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _HANDLED)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)

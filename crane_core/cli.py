"""The one exit-code policy of both command-line tools.

=====  ============================================================
0      success
1      the result was refused or failed (infeasible, unverified, integrator failure)
2      bad input: a :class:`~crane_core.config.ConfigError` or an unusable path
130    interrupted by Ctrl-C (SIGINT)
143    terminated (SIGTERM)
=====  ============================================================

Every command's ``run(args)`` returns 0 or 1 (or raises); :func:`run_command` maps the
exceptions to the codes above and prints one line on stderr, never a traceback for
bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import sys
from typing import Callable

from . import signals
from .config import ConfigError, short_repr
from .io import NonFiniteError, committed_outputs, output_lock
from .parallel import SchedulerLostError
from .signals import Terminated

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_TERMINATED",
           "Terminated", "run_command", "start", "add_wait_option", "RefusedError",
           "configure_logging", "add_option", "HelpFormatter", "finish"]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


class RefusedError(RuntimeError):
    """A command's result was refused or failed; the message says why (exit 1)."""


class HelpFormatter(argparse.HelpFormatter):
    """Leaves the old spellings of a flag (kept as aliases) out of ``--help``."""

    def _format_action_invocation(self, action):
        hidden = getattr(action, "hidden_aliases", ())
        if not hidden or not action.option_strings:
            return super()._format_action_invocation(action)
        shown = [o for o in action.option_strings if o not in hidden]
        clone = argparse.Action(shown, action.dest, nargs=action.nargs, metavar=action.metavar,
                                help=action.help)
        return super()._format_action_invocation(clone)


def add_option(parser, *flags, aliases: tuple[str, ...] = (), **kwargs):
    """``parser.add_argument(*flags, *aliases, **kwargs)`` with ``aliases`` (old spellings
    of the flag, kept for one release because flags are contracts) hidden from ``--help``.
    """
    action = parser.add_argument(*flags, *aliases, **kwargs)
    action.hidden_aliases = tuple(aliases)
    return action


def configure_logging(verbose: bool) -> None:
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")


def add_wait_option(parser) -> None:
    """The ``--wait SECONDS`` option of a command that writes ``-o DIR``."""
    parser.add_argument("--wait", type=float, default=0.0, metavar="S",
                        help="when another run is writing the same output directory, wait "
                             "up to S seconds for it to finish (default 0: refuse at once, "
                             "exit 2)")


def start(prog: str, build: Callable[[], object]):
    """Install the signal handler first, then ``build()`` (import the commands and parse
    the arguments): a Ctrl-C or SIGTERM during start-up is exit 130/143 and one line, not an
    import traceback.  Returns ``build()``'s value, or an ``int`` exit code when a signal
    ended the start-up."""
    import crane_core

    crane_core._PHASE["started"] = True
    crane_core._PHASE["outcome"] = _outcome  # for the early handler's line after a command
    signals.install()
    try:
        return build()
    except KeyboardInterrupt:
        print(f"{prog}: interrupted before starting; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        print(f"{prog}: terminated before starting; nothing written", file=sys.stderr)
        return EXIT_TERMINATED
    except Exception:
        # the handler's KeyboardInterrupt raised inside a C extension's module init (numpy
        # importing its BLAS shim) can come out as another error ("TypeError: expected a
        # message argument"): when a signal was recorded, it is still that signal
        sig = signals.interrupted()
        if sig is None:
            raise
        term = sig == signal.SIGTERM
        print(f"{prog}: {'terminated' if term else 'interrupted'} before starting; nothing "
              "written", file=sys.stderr)
        return EXIT_TERMINATED if term else EXIT_INTERRUPTED


def run_command(prog: str, command: str, func: Callable[[], int | None],
                failure_types: tuple[type[BaseException], ...] = (),
                flags: dict[str, str] | None = None, output=None,
                wait: float | None = 0.0) -> int:
    """Run ``func()`` under the exit-code policy and return the exit code.

    ``failure_types`` are exception types that mean "the result failed" (exit 1, one
    line) rather than a bug.  ``flags`` maps an API key (``solver.n_intervals``) to the
    command-line flag that sets it (``--intervals``): a :class:`ConfigError` on that key
    is reported under the flag's name, with the key in brackets, since the CLI checks
    nothing itself.  ``output`` (a directory the command writes) is locked for the whole
    run (:func:`crane_core.io.output_lock`, waiting up to ``wait`` seconds): a second
    writer of the same directory gets exit 2 and one line.  SIGINT and SIGTERM are
    recorded by :mod:`crane_core.signals`; a signal that native code swallowed still ends
    the command with 130/143, whatever it returned or raised.
    """
    restore = signals.install()  # SIGINT/SIGTERM recorded in a flag, then raised
    committed_outputs(clear=True)
    try:
        try:
            if output is None:
                code = int(func() or 0)
            else:
                if wait is not None and not (isinstance(wait, (int, float))
                                             and 0 <= wait <= 1e6):
                    raise ConfigError("--wait", wait, "must lie in [0, 1e6] s")
                with output_lock(output, wait=wait):
                    code = int(func() or 0)
        except (KeyboardInterrupt, Terminated):
            raise
        except BaseException:
            if signals.interrupted() is None:
                raise
            # a signal swallowed by native code resurfaced as some other error (a failed
            # solve, a SystemError): it is still the interrupt
            raise signals.interrupt_error() from None
        if signals.interrupted() is not None:  # swallowed, and the command ran on
            raise signals.interrupt_error()
        return code
    except ConfigError as exc:
        flag = (flags or {}).get(exc.key)
        msg = str(exc) if flag is None else (
            f"{flag} = {short_repr(exc.value)} is invalid: {exc.valid} [{exc.key}]")
        print(f"{prog} {command}: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"{prog} {command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (RefusedError, NonFiniteError, SchedulerLostError, *failure_types) as exc:
        print(f"{prog} {command}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:  # the commands clean up their staging files as they unwind
        _ENDED_BY_SIGNAL["yes"] = signals.interrupted() is not None
        print(f"{prog} {command}: interrupted{_outcome()}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        _ENDED_BY_SIGNAL["yes"] = signals.interrupted() is not None
        print(f"{prog} {command}: terminated{_outcome()}", file=sys.stderr)
        return EXIT_TERMINATED
    finally:
        restore()


_ENDED_BY_SIGNAL = {"yes": False}
"""Set by :func:`run_command` when a real signal (not an in-process KeyboardInterrupt)
ended the command; :func:`finish` reads and clears it (the signal flag itself is cleared
when run_command restores the handlers)."""


def finish(code: int) -> int:
    """The exit code of a command's ``main``; after a command that a real SIGINT/SIGTERM
    ended (recorded by :func:`run_command`), the process ends here at once with it.

    By then :func:`run_command` has unwound the command: its output committed whole or its
    staging removed, its lock released, its line printed.  Interpreter teardown after such
    an interrupt aborted once in the suite's random-moment signal test ("Fatal Python
    error: PyThreadState_Get ... finalizing", exit -6, after "terminated" was printed), a
    native library's clean-up calling into Python during finalization; there is nothing
    left for teardown to do, so it is skipped, as the early handler does for a signal that
    arrives during exit (:func:`crane_core.exit_on_early_signals`).  Without a recorded
    signal (a normal exit, an error, or a KeyboardInterrupt raised in-process) the code is
    returned."""
    ended, _ENDED_BY_SIGNAL["yes"] = _ENDED_BY_SIGNAL["yes"], False
    if ended and code in (EXIT_INTERRUPTED, EXIT_TERMINATED):
        logging.shutdown()
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(code)
    return code


def _outcome() -> str:
    """What an interrupted run left: its output committed whole, or nothing of it."""
    done = committed_outputs()
    if done:
        return (f" after its output was committed complete ({', '.join(map(str, done))})")
    return ""  # nothing of this run was committed: earlier files are unchanged

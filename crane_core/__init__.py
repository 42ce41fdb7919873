"""The small shared base under ``laydown_opt`` and ``liftoff``; it imports neither.

* :mod:`crane_core.config`: ``G``, the one :class:`ConfigError`, number/range checks,
  key checking, TOML reading.
* :mod:`crane_core.io`: the one atomic file writer (fsync) and the one all-or-nothing
  transaction for a set of files.
* :mod:`crane_core.contact`: eqs. 1-5, the one owner of the contact and friction laws.
* :mod:`crane_core.parallel`: one executor context manager (serial, processes, Dask).
* :mod:`crane_core.cli`: one exit-code policy (0 ok, 1 refused/failed, 2 bad input,
  130 Ctrl-C, 143 SIGTERM).
"""

from .config import G, ConfigError

__version__ = "0.1.0"
"""The version of the one distribution that ships crane_core, laydown_opt and liftoff."""

__all__ = ["G", "ConfigError", "__version__"]


_PHASE = {"started": False}
"""Set by :func:`crane_core.cli.start`: the command's own signal handling has begun."""


def exit_on_early_signals(prog: str) -> None:
    """Until :func:`crane_core.cli.start` installs the real handler: a Ctrl-C or SIGTERM
    while the command is still importing ends it with 130/143 and one line (nothing can
    have been written yet), instead of an import traceback.  Only in the main thread."""
    import os
    import signal
    import sys

    def early(signum, frame):
        code = 130 if signum == signal.SIGINT else 143
        if _PHASE["started"]:
            # the command's own handler has come and gone (run_command restores this one
            # after its clean-up): a signal now arrives while the interpreter exits, where
            # raising would print an atexit traceback; everything is already committed or
            # rolled back, so end at once, with the line an interrupted command prints
            what = "interrupted" if signum == signal.SIGINT else "terminated"
            try:  # crane_core.cli.start registered what an interrupted run left
                tail = _PHASE["outcome"]() if _PHASE.get("outcome") else ""
            except Exception:  # noqa: BLE001 - exiting anyway
                tail = ""
            sys.stderr.write(f"{prog}: {what}{tail}\n")
            sys.stderr.flush()
            os._exit(code)
        what = "interrupted" if signum == signal.SIGINT else "terminated"
        sys.stderr.write(f"{prog}: {what} before starting; nothing written\n")
        raise SystemExit(code)

    try:
        signal.signal(signal.SIGINT, early)
        signal.signal(signal.SIGTERM, early)
    except ValueError:  # not the main thread
        pass

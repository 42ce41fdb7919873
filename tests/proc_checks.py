"""Checks on child processes shared by the guard and race tests (not a test module)."""

from __future__ import annotations

import os


def gone(pid: int) -> bool:
    """True when no process (not even a zombie) has this pid any more."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def pids(pidfile) -> list:
    """The pids a test's fake solver calls wrote to ``pidfile``, one per line."""
    return [int(s) for s in open(pidfile).read().split()]

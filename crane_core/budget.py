"""Bounded work: estimate memory and time from the inputs before starting, and refuse a run
that would exceed the budget.

Values inside every documented range can still ask for absurd work (drive limits of 1e-6
give a lay-down of weeks at 100 Hz, ``liftoff simulate --t-end 1e5`` a hundred million
samples, ``envelope --step-deg 1e-9`` a grid of 1e20 points).  Each command estimates, from
its inputs alone, the number of samples (or grid points, sweep points, Monte Carlo draws)
it will hold and compute, turns them into bytes and seconds with a per-item cost, and
calls :func:`require`, which raises :class:`BudgetError` (a
:class:`~crane_core.config.ConfigError`: exit 2, one line naming the key, its value, the
estimate and the limit) when the estimate is over the budget.

The budget (documented in README.md, "Reliability"):

=============================  ==========  ==========================================
environment variable           default     meaning
=============================  ==========  ==========================================
``CRANE_BUDGET_MEMORY_GB``     4           memory a run may plan to hold, GiB
``CRANE_BUDGET_HOURS``         2           estimated wall time of a run, hours
``CRANE_BUDGET_OUTPUT_GB``     8           size of the files a streamed run writes, GiB
=============================  ==========  ==========================================

Raise them for a bigger machine or a longer job (``CRANE_BUDGET_MEMORY_GB=64``); the
estimates are deliberately simple (linear in the item count, measured per-item costs on
one core), accurate to a small factor, and only meant to refuse the absurd.

**Streaming.** A command that can write its samples as it computes them (``liftoff
simulate``: :mod:`liftoff.stream`) asks :func:`fits_memory` first; when holding every
sample would exceed the memory budget it streams instead of refusing, with
:func:`stream_chunk` choosing how many samples it holds at once (memory O(chunk), the
budget applying to the chunk) while the time budget still applies to the whole run;
what it writes is bounded by :func:`require_output` (the output budget and the free space
of the target file system).
"""

from __future__ import annotations

import math
import os

from .config import ConfigError

__all__ = ["BudgetError", "Budget", "budget", "require", "samples", "check_execution",
           "fits_memory", "stream_chunk", "require_output", "MEMORY_ENV", "HOURS_ENV",
           "OUTPUT_ENV"]

MEMORY_ENV = "CRANE_BUDGET_MEMORY_GB"
HOURS_ENV = "CRANE_BUDGET_HOURS"
OUTPUT_ENV = "CRANE_BUDGET_OUTPUT_GB"
_DEFAULT_OUTPUT_GB = 8.0
_DEFAULT_GB = 4.0
_DEFAULT_HOURS = 2.0


class BudgetError(ConfigError):
    """The work the inputs ask for exceeds the budget (a ConfigError: exit 2)."""


class Budget:
    """The limits in force: ``memory_bytes`` and ``seconds``."""

    def __init__(self, memory_bytes: float, seconds: float):
        self.memory_bytes = float(memory_bytes)
        self.seconds = float(seconds)


def _env(name: str, default: float) -> float:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        v = float(raw)
    except ValueError:
        raise ConfigError(name, raw, "must be a number > 0 (environment variable)") from None
    if not (math.isfinite(v) and v > 0):
        raise ConfigError(name, raw, "must be a number > 0 (environment variable)")
    return v


def budget() -> Budget:
    """The budget now (the environment variables are read at each call)."""
    return Budget(_env(MEMORY_ENV, _DEFAULT_GB) * 2**30, _env(HOURS_ENV, _DEFAULT_HOURS) * 3600)


def _fmt_bytes(b: float) -> str:
    for unit, f in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if b >= f:
            return f"{b / f:.3g} {unit}"
    return f"{b / 1024:.3g} KiB"


def _fmt_seconds(s: float) -> str:
    if s >= 86400:
        return f"{s / 86400:.3g} days"
    if s >= 3600:
        return f"{s / 3600:.3g} h"
    return f"{s:.3g} s"


def samples(horizon_s: float, rate_hz: float) -> float:
    """Samples of a horizon at a rate (a float: it may be astronomically large)."""
    return float(horizon_s) * float(rate_hz) + 1.0


def require(key: str, value, *, items: float, what: str, bytes_per_item: float = 0.0,
            seconds_per_item: float = 0.0, base_bytes: float = 0.0) -> None:
    """Refuse the run when ``items`` (samples, points, draws) cost more than the budget.

    ``key`` and ``value`` name the input that sets the size (the flag or TOML key as the
    user spells it); ``what`` says what is counted ("samples of t_end x output rate").
    """
    b = budget()
    mem = base_bytes + items * bytes_per_item
    sec = items * seconds_per_item
    if not math.isfinite(items) or mem > b.memory_bytes:
        raise BudgetError(key, value, f"asks for {items:.3g} {what}, about {_fmt_bytes(mem)} "
                          f"of memory, over the budget of {_fmt_bytes(b.memory_bytes)} "
                          f"(raise {MEMORY_ENV} to allow it)")
    if sec > b.seconds:
        raise BudgetError(key, value, f"asks for {items:.3g} {what}, about "
                          f"{_fmt_seconds(sec)} of work, over the budget of "
                          f"{_fmt_seconds(b.seconds)} (raise {HOURS_ENV} to allow it)")


def fits_memory(items: float, bytes_per_item: float, base_bytes: float = 0.0) -> bool:
    """Whether ``items`` held at once (``bytes_per_item`` each) fit the memory budget."""
    mem = base_bytes + items * bytes_per_item
    return math.isfinite(mem) and mem <= budget().memory_bytes


def stream_chunk(key: str, value, *, items: float, what: str, bytes_per_item: float,
                 seconds_per_item: float, min_chunk: int, max_chunk: int,
                 base_bytes: float = 0.0) -> int:
    """Items to hold at once for a run that streams ``items`` in chunks.

    The largest chunk up to ``max_chunk`` whose memory (``base_bytes + chunk x
    bytes_per_item``) takes at most half the memory budget; raises :class:`BudgetError`
    (naming ``key``) when not even ``min_chunk`` fits, or when the whole run's time
    (``items x seconds_per_item``) is over the time budget.
    """
    b = budget()
    require(key, value, items=items, what=what, seconds_per_item=seconds_per_item)
    room = (0.5 * b.memory_bytes - base_bytes) / bytes_per_item
    chunk = int(min(max_chunk, max(items, 1.0), room))
    if chunk < min(min_chunk, items):
        need = base_bytes + min_chunk * bytes_per_item
        raise BudgetError(key, value, f"asks for {items:.3g} {what}; even streamed in chunks "
                          f"of {min_chunk} it needs about {_fmt_bytes(2 * need)} of memory, "
                          f"over the budget of {_fmt_bytes(b.memory_bytes)} (raise "
                          f"{MEMORY_ENV} to allow it)")
    return max(chunk, 1)


def require_output(key: str, value, *, items: float, what: str, bytes_per_item: float,
                   directory) -> None:
    """Refuse a streamed run whose files (``items x bytes_per_item``) exceed the output
    budget (``CRANE_BUDGET_OUTPUT_GB``) or the free space where ``directory`` (or its
    nearest existing parent) lives."""
    import shutil
    from pathlib import Path

    size = items * bytes_per_item
    limit = _env(OUTPUT_ENV, _DEFAULT_OUTPUT_GB) * 2**30
    if not math.isfinite(size) or size > limit:
        raise BudgetError(key, value, f"asks for {items:.3g} {what}, about {_fmt_bytes(size)} "
                          f"of output, over the budget of {_fmt_bytes(limit)} (raise "
                          f"{OUTPUT_ENV} to allow it)")
    parent = Path(directory).resolve()
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    free = shutil.disk_usage(parent).free
    if size > free:
        raise BudgetError(key, value, f"asks for {items:.3g} {what}, about {_fmt_bytes(size)} "
                          f"of output, more than the {_fmt_bytes(free)} free under {parent}")


def check_execution(n_samples: int, settle_s: float, draws: int, dt: float) -> None:
    """``laydown-opt check``: the compliant-pivot execution integrates the profile plus
    ``--settle`` seconds at the profile's rate, once plus once per Monte Carlo draw."""
    n = n_samples + samples(settle_s, 1.0 / dt if dt > 0 else 100.0)
    require("--settle", settle_s, items=n, what="execution samples (profile + settle time)",
            bytes_per_item=2000.0, seconds_per_item=2e-4)
    require("--monte-carlo", draws, items=n * (1 + draws),
            what="execution samples over all Monte Carlo draws", bytes_per_item=0.0,
            seconds_per_item=2e-4)



"""Batch lay-down planning: plan, verify and export a whole catalogue of payload files.

:func:`batch_plan` runs :func:`laydown_opt.pipeline.plan_and_export` for every TOML file
of a directory (or a list of files), each into its own sub-directory, and collects a
summary table (duration, lower bound, active constraints, worst margin, status per
payload).  The work runs on any :class:`concurrent.futures.Executor`: by default serially
in-process (``workers=1``) or in local processes; a ``dask.distributed`` client's
``get_executor()`` runs the same batch on a cluster.  A payload that fails (bad file,
infeasible, unverified) is a row with its error and never stops the batch; results do
not depend on the executor.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import io
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from crane_core.io import atomic_write_text
from crane_core.parallel import executor as _parallel_executor

log = logging.getLogger(__name__)

__all__ = ["BatchResult", "batch_plan", "SUMMARY_COLUMNS", "make_executor"]

SUMMARY_COLUMNS = ["name", "config", "status", "success", "duration_s", "lower_bound_s",
                   "profile_duration_s", "active_constraints", "worst_constraint",
                   "worst_margin", "iterations", "wall_time_s", "message", "release"]


def _plan_one(config: str, out_dir: str, n_intervals: int, figures: bool,
              control_rate_hz: float | None, monte_carlo_draws: int | None = None) -> dict:
    """Plan one payload file (top level so that process and Dask workers can pickle it)."""
    from laydown_opt.config import ConfigError, load_task
    from laydown_opt.pipeline import plan_and_export
    from laydown_opt.planner.options import SolverOptions

    t0 = time.perf_counter()
    name = Path(config).stem
    row = {c: "" for c in SUMMARY_COLUMNS}
    row.update(name=name, config=str(config), success=False)
    try:
        task = load_task(config)
        res = plan_and_export(task, Path(out_dir) / name,
                              options=SolverOptions(n_intervals=n_intervals),
                              control_rate_hz=control_rate_hz, figures=figures,
                              animate=False, monte_carlo_draws=monte_carlo_draws)
        plan = res.final_plan
        row.update(status=res.stage.value if not res.success else "verified",
                   success=bool(res.success), message=res.message,
                   release=res.release.verdict if res.release is not None else "")
        if plan is not None and plan.has_trajectory:
            row.update(duration_s=round(plan.duration, 4),
                       lower_bound_s=round(plan.lower_bound, 4),
                       active_constraints=" ".join(plan.active_constraints()),
                       iterations=plan.iterations)
        elif plan is not None:
            row.update(lower_bound_s=round(plan.lower_bound, 4), status=plan.status.value)
        if res.profile is not None and res.profile.verification is not None:
            v = res.profile.verification
            row["profile_duration_s"] = round(res.profile.duration, 4)
            forces = {k: w for k, w in getattr(v, "worst", {}).items()
                      if k in ("slip", "pivot", "tension", "side_pull", "stable")}
            if forces:
                k, w = min(forces.items(), key=lambda kv: kv[1].value)
                row.update(worst_constraint=k, worst_margin=f"{w.value:.6g} {w.unit}")
    except (ConfigError, OSError) as exc:
        row.update(status="input_error", message=str(exc))
    except Exception as exc:  # a failing payload is a row, never a stopped batch
        log.exception("batch: %s failed", config)
        row.update(status="error", message=f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = round(time.perf_counter() - t0, 3)
    return row


@dataclass
class BatchResult:
    """Summary of a batch: one row (dict with :data:`SUMMARY_COLUMNS`) per payload file."""

    rows: list = field(default_factory=list)

    @property
    def n_failed(self) -> int:
        return sum(not r["success"] for r in self.rows)

    def to_csv(self, path: str | os.PathLike | None = None) -> str:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=SUMMARY_COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in self.rows:
            w.writerow(r)
        if path is not None:
            atomic_write_text(path, buf.getvalue())
        return buf.getvalue()

    def table(self) -> str:
        """Plain-text summary table."""
        cols = ["name", "status", "duration_s", "lower_bound_s", "active_constraints",
                "worst_constraint", "worst_margin"]
        cells = [cols] + [[str(r[c]) for c in cols] for r in self.rows]
        widths = [max(len(row[i]) for row in cells) for i in range(len(cols))]
        return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in cells)


class _ClosingExecutor(cf.Executor):
    """An executor from :func:`crane_core.parallel.executor` held open for a caller that
    cannot use a ``with`` block: ``shutdown()`` leaves the context (closes the pool or
    the Dask client, once); everything else is the wrapped executor's."""

    def __init__(self, stack: contextlib.ExitStack, ex: cf.Executor):
        self._stack, self._ex = stack, ex

    def submit(self, fn, /, *args, **kwargs):
        return self._ex.submit(fn, *args, **kwargs)

    def map(self, fn, *iterables, **kwargs):
        return self._ex.map(fn, *iterables, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._stack.close()

    def __getattr__(self, name):                  # _max_workers, _client, ...
        return getattr(self._ex, name)


def make_executor(workers: int = 1, scheduler: str | None = None):
    """Compatibility wrapper of :func:`crane_core.parallel.executor` (the one owner):
    the same executor (local processes that die with this process, or a Dask scheduler's
    executor with its timeouts), or None for one worker.  The caller must call its
    ``shutdown()``; prefer the context manager, which always closes it."""
    stack = contextlib.ExitStack()
    ex = stack.enter_context(_parallel_executor(workers, scheduler))
    if ex is None:
        stack.close()
        return None
    return _ClosingExecutor(stack, ex)


def batch_plan(configs, out_dir: str | os.PathLike, *, executor: cf.Executor | None = None,
               n_intervals: int = 60, figures: bool = False,
               control_rate_hz: float | None = None, progress: bool = False,
               monte_carlo_draws: int | None = None) -> BatchResult:
    """Plan, verify and export every payload file of ``configs`` into ``out_dir/<name>/``.

    Parameters
    ----------
    configs : directory (every ``*.toml`` in it, sorted) or a list of files.
    out_dir : output directory; ``summary.csv`` is written there too.
    executor : any ``concurrent.futures.Executor``; None runs serially in-process.
    n_intervals, figures, control_rate_hz, monte_carlo_draws : passed to each plan
        (:func:`laydown_opt.pipeline.plan_and_export`: every payload goes through the
        release gate; a refused one is a row with ``status`` ``release``, ``release``
        ``rejected``, no ``motor_profile.csv`` and its ``rejected/report.md``).
    progress : show a progress bar (tqdm).

    Returns
    -------
    BatchResult with one row per file, in the order of the files.
    """
    from laydown_opt.planner.options import SolverOptions

    SolverOptions(n_intervals=n_intervals)          # a bad option is a ConfigError here
    if isinstance(configs, (str, os.PathLike)) and Path(configs).is_dir():
        files = sorted(Path(configs).glob("*.toml"))
    elif isinstance(configs, (str, os.PathLike)):
        raise FileNotFoundError(f"CONFIG_DIR {configs} is not a directory")
    else:
        files = [Path(c) for c in configs]
    if not files:
        raise FileNotFoundError(f"no *.toml payload files in {configs}")
    names = [f.stem for f in files]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValueError(f"payload files must have distinct names; repeated: {sorted(dup)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    args = [(str(f), str(out), n_intervals, figures, control_rate_hz, monte_carlo_draws)
            for f in files]
    from tqdm import tqdm

    bar = tqdm(total=len(args), disable=not progress, desc="batch", unit="payload")
    rows: list = [None] * len(args)
    if executor is None:
        for i, a in enumerate(args):
            rows[i] = _plan_one(*a)
            bar.update(1)
    else:
        futs = {executor.submit(_plan_one, *a): i for i, a in enumerate(args)}
        for fut in cf.as_completed(futs):
            i = futs[fut]
            try:
                rows[i] = fut.result()
            except Exception as exc:  # worker died: still a row
                rows[i] = {c: "" for c in SUMMARY_COLUMNS}
                rows[i].update(name=names[i], config=args[i][0], success=False,
                               status="error", message=f"{type(exc).__name__}: {exc}")
            bar.update(1)
    bar.close()
    res = BatchResult(rows)
    res.to_csv(out / "summary.csv")
    return res


"""Parallel scenario sweeps: hazard maps of off-centred lifts, on any executor.

:func:`sweep` runs every combination of a grid of scenario values (offset, hoist speed,
friction, payload mass and size, hook mass, lift height, controller gains ... any field
of :class:`liftoff.params.LiftScenario`, by alias or dotted path) and returns a
:class:`SweepResult`: a tidy table with one row per scenario (its inputs, every metric,
a status and the error, if any), ``to_csv()`` and heat maps.

Execution
---------
One simulation takes tens of milliseconds, so scenarios are sent to the workers in
chunks (several per task) rather than one task each.  ``executor`` is any
:class:`concurrent.futures.Executor`: by default a local process pool (``workers``
processes; ``workers=1`` runs serially in-process); a ``dask.distributed`` client's
``client.get_executor()`` runs the same sweep on a cluster.  A scenario that fails (a
value out of range, an integrator or planning failure, even a dead worker) is a row
with its status and error and never stops the sweep.  Each scenario is simulated
independently and deterministically, so the table is the same whatever the executor
and the chunking (only the ``wall_time_s`` column differs; tested).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import io
import itertools
import logging
import math
import os
import time
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from crane_core.parallel import executor, executor_workers

from .params import _PARTS, ConfigError, ControlSettings, LiftScenario

__all__ = ["ALIASES", "METRIC_COLUMNS", "SweepResult", "sweep", "parse_grid_spec",
           "resolve_field", "apply_values", "make_executor"]

log = logging.getLogger(__name__)

ALIASES = {
    "offset": "offset", "lift_height": "lift_height", "t_end": "t_end",
    "hoist_speed": "hoist.speed", "hoist_ramp": "hoist.ramp_time",
    "mu_s": "friction.mu_static", "mu_k": "friction.mu_kinetic",
    "friction_law": "friction.law",
    "payload_mass": "payload.mass", "payload_width": "payload.width",
    "payload_height": "payload.height", "hook_mass": "hook.mass",
    "rigging_length": "rigging.length", "trolley_height": "crane.trolley_height",
    "control": "control.mode", "gain": "control.gain",
    "max_velocity": "control.max_velocity", "max_acceleration": "control.max_acceleration",
}
"""Short names for common sweep axes -> dotted LiftScenario paths."""

DERIVED_AXES = {"rope_angle_deg": (-60.0, 60.0, "deg")}
"""Sweep axes that set a scenario field through a relation rather than naming one:
``rope_angle_deg``, the hoist rope's angle from vertical at t = 0, sets
``offset = rope_drop * tan(angle)`` (:func:`liftoff.dynamics.rope_drop`, evaluated with
the scenario's other values); it cannot be combined with an ``offset`` axis."""

METRIC_COLUMNS = (
    "liftoff_time_s", "slide_distance_m", "swing_after_liftoff_m",
    "peak_drag_speed_m_s", "max_tilt_deg", "rigging_dynamic_factor", "ground_force_factor",
    "offset_m",
    "max_hoist_angle_after_liftoff_deg", "max_tilt_after_liftoff_deg",
    "impacts_after_liftoff", "impacts_c", "impacts_d", "last_contact_time_s",
    "peak_rigging_tension_N", "peak_hoist_tension_N", "peak_ground_force_N",
    "max_trolley_speed_m_s", "max_trolley_acceleration_m_s2", "trolley_travel_m",
)
"""Metric columns of a sweep row (see :meth:`liftoff.LiftResult.metrics`)."""

STATUSES = ("ok", "no_liftoff", "failed", "invalid", "error")
"""Row status: lifted; ran but never lifted; integrator failed; bad scenario value;
any other exception (including a worker that died)."""

_SCENARIO_PARTS = dict(_PARTS, control=ControlSettings)


# ----------------------------------------------------------------- fields
def resolve_field(name: str) -> str:
    """Dotted LiftScenario path of a sweep axis (alias or path), validated.

    Raises
    ------
    ConfigError
        For an unknown name; the message lists the aliases and the valid paths.
    """
    if name in DERIVED_AXES:
        return name
    path = ALIASES.get(name, name)
    top = [f.name for f in fields(LiftScenario) if f.name not in _SCENARIO_PARTS
           and f.name != "name"]
    parts = path.split(".")
    ok = False
    if len(parts) == 1:
        ok = parts[0] in top
    elif len(parts) == 2 and parts[0] in _SCENARIO_PARTS:
        cls = _SCENARIO_PARTS[parts[0]]
        ok = parts[1] in [f.name for f in fields(cls)]
    if not ok:
        valid = sorted(top) + sorted(f"{p}.{f.name}" for p, c in _SCENARIO_PARTS.items()
                                     for f in fields(c))
        raise ConfigError(f"sweep grid '{name}'", name,
                          "unknown scenario field; use an alias ("
                          + ", ".join(sorted(ALIASES)) + "), a derived axis ("
                          + ", ".join(DERIVED_AXES) + ") or a path: " + ", ".join(valid))
    return path


def apply_values(base: LiftScenario, values: Mapping[str, Any], name: str | None = None
                 ) -> LiftScenario:
    """A copy of ``base`` with ``values`` ({alias or path: value}) set, validated.

    Derived payload values (the box inertia and the sling attachment half-span) follow
    a change of mass or size when ``base`` had them at their defaults.

    Raises
    ------
    ConfigError
        For an unknown field or an invalid value (the message names it).
    """
    top: dict[str, Any] = {}
    by_part: dict[str, dict] = {}
    derived: dict[str, Any] = {}
    for k, v in values.items():
        path = resolve_field(k)
        if path in DERIVED_AXES:
            derived[path] = v
        elif "." in path:
            part, f = path.split(".")
            by_part.setdefault(part, {})[f] = v
        else:
            top[path] = v
    for part, ch in by_part.items():
        cur = getattr(base, part)
        if part == "payload":
            p = base.payload
            if "inertia" not in ch and math.isclose(
                    p.inertia, p.mass * (p.width**2 + p.height**2) / 12.0, rel_tol=1e-12):
                ch = {**ch, "inertia": None}
            if "attach_half_span" not in ch and math.isclose(p.attach_half_span,
                                                             p.width / 2, rel_tol=1e-12):
                ch = {**ch, "attach_half_span": None}
        try:
            top[part] = replace(cur, **ch)
        except TypeError as exc:              # a wrongly typed value
            raise ConfigError(f"liftoff.{part}", ch, str(exc)) from exc
    if "rope_angle_deg" in derived:
        if "offset" in top:
            raise ConfigError("sweep grid 'rope_angle_deg'", derived["rope_angle_deg"],
                              "sets the offset; do not sweep offset with it")
        from crane_core.config import in_range

        from .dynamics import rope_drop

        lo, hi, unit = DERIVED_AXES["rope_angle_deg"]
        ang = in_range("sweep grid 'rope_angle_deg'", derived["rope_angle_deg"], lo, hi,
                       unit, False, False)
        trial = replace(base, **top, offset=0.0)
        top["offset"] = round(rope_drop(trial) * math.tan(math.radians(ang)), 12)
    return replace(base, **top, name=name or base.name)


def parse_grid_spec(spec: str) -> tuple[str, list]:
    """Parse a CLI grid axis: ``name=start:stop:n`` (n values, linspace) or ``name=a,b,c``.

    Values are numbers when they parse as numbers, else strings (``control=none,feedback``).

    Raises
    ------
    ConfigError
        For a malformed spec or an unknown field.
    """
    if "=" not in spec:
        raise ConfigError("--grid", spec, "must be NAME=START:STOP:N or NAME=V1,V2,...")
    name, rhs = (s.strip() for s in spec.split("=", 1))
    resolve_field(name)
    if rhs.count(":") == 2:
        a, b, n = rhs.split(":")
        try:
            a, b, n = float(a), float(b), int(n)
        except ValueError as exc:
            raise ConfigError("--grid", spec, "START:STOP:N needs numbers and an integer N"
                              ) from exc
        if n < 1:
            raise ConfigError("--grid", spec, "N must be >= 1")
        return name, [float(v) for v in np.linspace(a, b, n)]
    vals: list = []
    for tok in rhs.split(","):
        tok = tok.strip()
        if not tok:
            raise ConfigError("--grid", spec, "empty value")
        try:
            vals.append(int(tok) if tok.lstrip("-").isdigit() and "." not in tok
                        and name in ("ocp_intervals", "control.ocp_intervals") else float(tok))
        except ValueError:
            vals.append(tok)
    return name, vals


# ----------------------------------------------------------------- worker
def _row_template(index: int, inputs: dict) -> dict:
    row = {"index": index, **inputs, "status": "", "error": ""}
    row.update({k: None for k in METRIC_COLUMNS})
    row["wall_time_s"] = None
    return row


def _run_one(index: int, inputs: dict, scenario: LiftScenario | None, error: str,
             t_end: float | None, rate: float, method: str) -> dict:
    from .simulate import simulate

    row = _row_template(index, inputs)
    if scenario is None:
        row.update(status="invalid", error=error)
        return row
    t0 = time.perf_counter()
    try:
        # not compiled: each scenario of a sweep is new, and compiling one (1-1.5 s)
        # costs more than its single run saves
        res = simulate(scenario, t_end, output_rate_hz=rate, method=method, compiled=False)
        m = res.metrics()
        imp = m["impacts_after_liftoff"]
        row.update({k: m[k] for k in METRIC_COLUMNS if k in m})
        row.update(impacts_after_liftoff=imp["total"], impacts_c=imp["C"], impacts_d=imp["D"],
                   peak_ground_force_N=m["peak_ground_force_N"]["value"],
                   ground_force_factor=m["peak_ground_force_N"]["value"] / scenario.weight,
                   offset_m=scenario.offset)
        if not res.success:
            row.update(status="failed", error=res.message)
        elif m["liftoff_time_s"] is None:
            row.update(status="no_liftoff")
        else:
            row.update(status="ok")
    except ConfigError as exc:
        row.update(status="invalid", error=str(exc))
    except Exception as exc:  # a failing scenario is a row, never a stopped sweep
        row.update(status="error", error=f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = round(time.perf_counter() - t0, 4)
    return row


def _run_chunk(items: list, t_end: float | None, rate: float, method: str) -> list[dict]:
    """Simulate a chunk of ``(index, inputs, scenario | None, error)``; top level to pickle."""
    return [_run_one(i, inp, sc, err, t_end, rate, method) for i, inp, sc, err in items]


# ----------------------------------------------------------------- result
@dataclass
class SweepResult:
    """Tidy table of a sweep: one row (dict) per scenario, in grid order.

    Attributes
    ----------
    rows : list of dict.  Keys :attr:`columns`: ``index``, one column per grid axis
        (named as given), ``status`` (see :data:`STATUSES`), ``error``, the metrics of
        :data:`METRIC_COLUMNS` (None where a scenario did not run) and ``wall_time_s``.
    grid : dict axis -> list of values.
    base : LiftScenario the grid was applied to.
    wall_time : float, s.  Whole sweep.
    """

    rows: list
    grid: dict
    base: LiftScenario | None = None
    wall_time: float = float("nan")
    meta: dict = field(default_factory=dict)

    @property
    def columns(self) -> list[str]:
        return ["index", *self.grid, "status", "error", *METRIC_COLUMNS, "wall_time_s"]

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def n_failed(self) -> int:
        """Rows whose status is not ``ok`` or ``no_liftoff``."""
        return sum(r["status"] not in ("ok", "no_liftoff") for r in self.rows)

    @property
    def scenarios_per_second(self) -> float:
        return len(self.rows) / self.wall_time if self.wall_time > 0 else float("inf")

    def column(self, name: str) -> np.ndarray:
        """One column as an array (float with NaN for missing numbers, else object)."""
        vals = [r[name] for r in self.rows]
        try:
            return np.array([np.nan if v is None else v for v in vals], dtype=float)
        except (TypeError, ValueError):
            return np.array(vals, dtype=object)

    def to_records(self, timing: bool = True) -> list[dict]:
        """Rows as plain dicts; ``timing=False`` drops ``wall_time_s`` (for comparisons)."""
        if timing:
            return [dict(r) for r in self.rows]
        return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in self.rows]

    def to_pandas(self):
        """The table as a ``pandas.DataFrame`` (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.rows, columns=self.columns)

    def to_csv(self, path: str | os.PathLike | None = None, timing: bool = True) -> str:
        """CSV text of the table (floats with ``repr`` precision); written atomically if
        ``path`` is given.  ``timing=False`` leaves out ``wall_time_s``."""
        cols = [c for c in self.columns if timing or c != "wall_time_s"]
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in self.rows:
            w.writerow(["" if r[c] is None else (repr(r[c]) if isinstance(r[c], float)
                                                 else r[c]) for c in cols])
        text = buf.getvalue()
        if path is not None:
            from crane_core.io import atomic_write_text

            atomic_write_text(path, text)
        return text

    def pivot(self, metric: str, x: str = "offset", y: str = "hoist_speed",
              reduce: str = "max") -> tuple[list, list, np.ndarray]:
        """``(x_values, y_values, Z)`` with ``Z[j, i]`` the metric at ``(x_i, y_j)``.

        Other grid axes are reduced with ``reduce`` (``"max"``: the worst case; or
        ``"min"``, ``"mean"``) over their values, ignoring rows without the metric.
        """
        for a in (x, y):
            if a not in self.grid:
                raise ValueError(f"heat-map axis {a!r} is not a grid axis; grid axes: "
                                 f"{', '.join(self.grid)}")
        xs, ys = list(self.grid[x]), list(self.grid[y])
        acc = [[[] for _ in xs] for _ in ys]
        for r in self.rows:
            v = r.get(metric)
            if v is None or (isinstance(v, float) and not math.isfinite(v)):
                continue
            acc[ys.index(r[y])][xs.index(r[x])].append(float(v))
        fn = {"max": np.max, "min": np.min, "mean": np.mean}[reduce]
        Z = np.array([[fn(c) if c else np.nan for c in row] for row in acc])
        return xs, ys, Z

    def heatmap(self, metric: str = "slide_distance_m", x: str = "offset",
                y: str = "hoist_speed", ax=None, scale: float = 1.0, label: str | None = None,
                vmax: float | None = None, reduce: str = "max", annotate: bool = True):
        """Heat map of ``metric`` over grid axes ``x`` and ``y`` (matplotlib Axes)."""
        from .plots import _plt

        plt = _plt()
        xs, ys, Z = self.pivot(metric, x, y, reduce)
        Z = Z * scale
        if ax is None:
            _, ax = plt.subplots(figsize=(6.4, 4.2))
        top = (vmax if vmax is not None else float(np.nanmax(Z)) if np.isfinite(Z).any()
               else 1.0)
        im = ax.imshow(Z, origin="lower", aspect="auto", cmap="magma_r", vmin=0.0, vmax=top)
        ax.set_xticks(range(len(xs)), [f"{v:g}" if isinstance(v, float) else str(v)
                                       for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v)
                                       for v in ys])
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        others = [a for a in self.grid if a not in (x, y) and len(self.grid[a]) > 1]
        title = label or metric
        if others:
            title += f" ({reduce} over {', '.join(others)})"
        ax.set_title(title, fontsize=9)
        ax.figure.colorbar(im, ax=ax, label=label or metric)
        if annotate and Z.size <= 400:
            hi = top
            for j in range(Z.shape[0]):
                for i in range(Z.shape[1]):
                    v = Z[j, i]
                    txt = ("x" if not np.isfinite(v) else "0" if abs(v) < 5e-3
                           else f"{v:.0f}" if abs(v) >= 10 else f"{v:.2g}")
                    ax.text(i, j, txt, ha="center",
                            va="center", fontsize=7,
                            color="white" if np.isfinite(v) and v > 0.6 * hi else "black")
        return ax

    def plot(self, out_dir: str | os.PathLike, x: str = "offset", y: str = "hoist_speed"
             ) -> dict[str, Path]:
        """Write the hazard maps (slide distance, post-lift swing) as PNG; {name: path}.

        Needs ``x`` and ``y`` among the grid axes.
        """
        from crane_core.io import atomic_savefig
        from .plots import _plt

        plt = _plt()
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {}
        for name, metric, scale, label in (
                ("heatmap_slide", "slide_distance_m", 1e3, "slide distance before lift-off (mm)"),
                ("heatmap_swing", "swing_after_liftoff_m", 1e3,
                 "post-lift swing, max |x_payload - x_trolley| (mm)")):
            fig, ax = plt.subplots(figsize=(6.4, 4.2))
            self.heatmap(metric, x, y, ax=ax, scale=scale, label=label)
            fig.tight_layout()
            p = out / f"{name}.png"
            atomic_savefig(fig, p, dpi=120)
            plt.close(fig)
            paths[name] = p
        return paths

    def table(self, columns: Sequence[str] | None = None) -> str:
        """Plain-text table of some columns (default: inputs, status and headline metrics)."""
        cols = list(columns or [*self.grid, "status", "liftoff_time_s", "slide_distance_m",
                                "swing_after_liftoff_m", "impacts_after_liftoff"])

        def fmt(v):
            return "" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)

        cells = [cols] + [[fmt(r[c]) for c in cols] for r in self.rows]
        widths = [max(len(row[i]) for row in cells) for i in range(len(cols))]
        return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in cells)


# ----------------------------------------------------------------- driver
def make_executor(workers: int | None = None, scheduler: str | None = None):
    """``(executor, close)`` for callers that cannot use a ``with`` block (kept for
    compatibility); prefer :func:`crane_core.parallel.executor`."""
    stack = contextlib.ExitStack()
    ex = stack.enter_context(executor(workers, scheduler))
    return ex, stack.close


_executor_workers = executor_workers


def _normalise_grid(grid) -> dict:
    items = grid.items() if isinstance(grid, Mapping) else grid
    out: dict[str, list] = {}
    for name, vals in items:
        resolve_field(name)
        if name in out:
            raise ValueError(f"grid axis {name!r} is given twice")
        vals = [vals] if isinstance(vals, (str, int, float)) else list(vals)
        if not vals:
            raise ValueError(f"grid axis {name!r} has no values")
        out[name] = [v.item() if isinstance(v, np.generic) else v for v in vals]
    paths = [resolve_field(n) for n in out]
    dup = {p for p in paths if paths.count(p) > 1}
    if dup:
        raise ValueError(f"grid axes name the same field twice: {sorted(dup)}")
    return out


def sweep(base_scenario: LiftScenario, grid, executor: cf.Executor | None = None, *,
          workers: int | None = None, chunk_size: int | None = None,
          t_end: float | None = None, output_rate_hz: float = 100.0, method: str = "cvodes",
          progress: bool | None = None) -> SweepResult:
    """Simulate every combination of ``grid`` applied to ``base_scenario``.

    Parameters
    ----------
    base_scenario : LiftScenario.
    grid : mapping (or sequence of pairs) axis -> values.  An axis is an alias of
        :data:`ALIASES` (``offset``, ``hoist_speed``, ``mu_s``, ``mu_k``,
        ``payload_mass``, ``payload_width``, ``payload_height``, ``hook_mass``,
        ``lift_height``, ``control``, ``gain`` ...) or a dotted path
        (``friction.reg_velocity``, ``control.max_velocity``); unknown names raise
        :class:`ConfigError` before anything runs.  Full factorial, in the order given
        (the last axis varies fastest).
    executor : concurrent.futures.Executor or None.  Any executor (a process pool, a
        ``dask.distributed`` ``client.get_executor()``); None: ``workers`` local
        processes, created and shut down here.
    workers : int or None.  Without ``executor``: number of local processes (default
        ``os.cpu_count()``); 1 runs serially in-process (no pickling, easiest to debug).
    chunk_size : int or None.  Scenarios per task; default about 4 tasks per worker,
        at most 64 scenarios each (one simulation takes tens of ms, so one task per
        scenario would spend the pool on overhead).  The worker count is ``workers``,
        else read from a process pool or a Dask client's executor (its total threads),
        else the local CPU count.
    t_end : float, s, or None.  Horizon; default each scenario's ``t_end``.  A short
        horizon (15 s covers lift-off and the first swings of the paper case at the
        default hoist speed) makes large sweeps cheap.
    output_rate_hz : float, Hz.  Default 100 (metrics change by well under 1 % from
        1 kHz; contact events are interpolated between samples).
    method : integrator, see :func:`liftoff.simulate`.
    progress : bool or None.  tqdm progress bar; None shows it on a terminal only.

    Returns
    -------
    SweepResult
        One row per combination in grid order.  Invalid combinations (for example
        ``mu_k > mu_s``) and failed runs are rows with ``status`` and ``error``.
    """
    from tqdm import tqdm

    grid = _normalise_grid(grid)
    names = list(grid)
    combos = list(itertools.product(*(grid[n] for n in names)))
    items = []
    for i, vals in enumerate(combos):
        inputs = dict(zip(names, vals))
        try:
            sc = apply_values(base_scenario, inputs, name=f"{base_scenario.name}#{i}")
            items.append((i, inputs, sc, ""))
        except (ConfigError, ValueError, TypeError) as exc:
            items.append((i, inputs, None, str(exc)))
    n = len(items)
    close = None
    if executor is None:
        executor, close = make_executor(workers)
    nworkers = workers or _executor_workers(executor) or os.cpu_count() or 1
    if chunk_size is None:
        chunk_size = max(1, min(64, math.ceil(n / (4 * nworkers))))
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ConfigError("chunk_size", chunk_size, "must be an integer >= 1")
    chunks = [items[k:k + chunk_size] for k in range(0, n, chunk_size)]
    rows: list = [None] * n
    bar = tqdm(total=n, disable=(None if progress is None else not progress), desc="sweep",
               unit="scenario", leave=False)
    t0 = time.perf_counter()
    try:
        if executor is None:
            for ch in chunks:
                for r in _run_chunk(ch, t_end, output_rate_hz, method):
                    rows[r["index"]] = r
                bar.update(len(ch))
        else:
            futs = {executor.submit(_run_chunk, ch, t_end, output_rate_hz, method): ch
                    for ch in chunks}
            for fut in cf.as_completed(futs):
                ch = futs[fut]
                try:
                    for r in fut.result():
                        rows[r["index"]] = r
                except Exception as exc:  # the worker died: its scenarios are rows too
                    for i, inp, _, _ in ch:
                        r = _row_template(i, inp)
                        r.update(status="error", error=f"{type(exc).__name__}: {exc}")
                        rows[i] = r
                bar.update(len(ch))
    finally:
        bar.close()
        if close is not None:
            close()
    wall = time.perf_counter() - t0
    res = SweepResult(rows=rows, grid=grid, base=base_scenario, wall_time=wall,
                      meta={"t_end": t_end, "output_rate_hz": output_rate_hz,
                            "method": method, "chunk_size": chunk_size, "n_chunks": len(chunks)})
    log.info("sweep: %d scenarios in %.2f s (%.1f /s), %d failed", n, wall,
             res.scenarios_per_second, res.n_failed)
    return res

"""Command-line interface ``liftoff``: a thin layer over the Python API.

Sub-commands are registered in :data:`COMMANDS` as ``name -> (add_parser, run)``;
``simulate``, ``sweep`` and ``chart`` (the rigger's hazard chart, :mod:`liftoff.chart`).
Errors in the input become a one-line message on stderr and exit code 2; an integrator
failure exits with 1.

    liftoff sweep CONFIG --grid offset=0:1.2:7 --grid hoist_speed=0.01,0.02,0.04 -o DIR
                  [--workers N] [--scheduler ADDRESS] [--t-end S] [--rate HZ] [--control M]

writes ``DIR/sweep.csv`` (one row per scenario) and ``DIR/heatmap_slide.png``,
``DIR/heatmap_swing.png``.

    liftoff simulate CONFIG -o DIR [--t-end S] [--rate HZ] [--method cvodes]
                                   [--friction coulomb|bristle] [--no-animation]
                                   [--control none|feedback|interlock|model]

writes ``DIR/liftoff.csv``, ``DIR/metrics.json``, ``DIR/fig8_corner_x.png``,
``DIR/fig9_corner_y.png``, ``DIR/fig10_contacts.png`` and ``DIR/liftoff.gif``, all
together or none: they are rendered into a hidden staging directory beside ``DIR`` and
then moved in; a failure or interrupt restores any file of an earlier run they replaced
(:func:`crane_core.io.write_transaction`).  A horizon too long to hold in memory (t_end x
rate x 3 kB over the memory budget, :mod:`crane_core.budget`) is streamed
(:mod:`liftoff.stream`): integrated in chunks whose rows go straight into the staged
``liftoff.csv``, with a ``metrics.json`` of sampled running maxima and no figures; still
all or nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

from crane_core.cli import (HelpFormatter, add_option, add_wait_option, configure_logging,
                            finish, run_command, start)

from crane_core import __version__
from crane_core.budget import fits_memory, require, require_output, samples, stream_chunk
from crane_core.config import integer
from crane_core.io import write_transaction
from crane_core.signals import interruptible
from .params import CONTROL_MODES, ConfigError, load_scenario
from .simulate import METHODS, simulate

__all__ = ["main", "build_parser", "COMMANDS"]

SAMPLE_BYTES = 3000.0
SAMPLE_SECONDS = 1.5e-4


# ----------------------------------------------------------------- simulate
def _add_simulate(sub):
    p = sub.add_parser("simulate", formatter_class=HelpFormatter,
                       help="simulate one lift and write CSV, metrics and figures",
                       description="Simulate the [liftoff] scenario of CONFIG and write "
                                   "liftoff.csv, metrics.json, Figures 8-10 (PNG) and a GIF.")
    p.add_argument("config", type=Path, help="TOML file with a [liftoff] table")
    add_option(p, "-o", "--output", aliases=("--out",), dest="out", type=Path, required=True,
               metavar="DIR", help="output directory")
    p.add_argument("--t-end", type=float, default=None,
                   help="simulated horizon, s (default: liftoff.t_end of CONFIG, else 30)")
    add_option(p, "--output-rate", aliases=("--rate",), dest="rate", type=float, default=1000.0,
               metavar="HZ", help="output sample rate, Hz (default 1000)")
    p.add_argument("--method", choices=METHODS, default="cvodes",
                   help="integrator (default cvodes)")
    p.add_argument("--friction", choices=("coulomb", "bristle"), default=None,
                   help="override liftoff.friction.law")
    p.add_argument("--control", choices=CONTROL_MODES, default=None,
                   help="trolley auto-centring (overrides liftoff.control.mode): feedback "
                        "(Figure 2), interlock (feedback + hoist held until centred), "
                        "model (planned minimum-time move + coordinated hoist start)")
    p.add_argument("--no-animation", action="store_true", help="skip the GIF")
    p.add_argument("-v", "--verbose", action="store_true")
    return p


def _check_horizon(args, default_t_end: float, hold_all: bool = True):
    """--output-rate and --t-end: finite, > 0, and at least one output interval; with
    ``hold_all`` also the memory and time of holding every sample (the budget)."""
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise ConfigError("--output-rate", args.rate, "must be a finite number > 0 (Hz)")
    if args.t_end is not None and not (math.isfinite(args.t_end) and 0 < args.t_end <= 1e5):
        raise ConfigError("--t-end", args.t_end, "must lie in (0, 100000] (s)")
    t_end = default_t_end if args.t_end is None else args.t_end
    if t_end * args.rate < 1:
        raise ConfigError("--output-rate", args.rate, f"must give at least one output interval "
                          f"over t_end = {t_end:g} s (rate * t_end >= 1)")
    if not hold_all:
        return t_end
    # bounded work: one simulation holds every output sample (measured: about 3 kB and
    # 0.15 ms per sample with figures, CVODES, one core)
    require("--t-end" if args.t_end is not None else "liftoff.t_end", t_end,
            items=samples(t_end, args.rate), what="output samples (t_end x output rate)",
            bytes_per_item=SAMPLE_BYTES, seconds_per_item=SAMPLE_SECONDS)
    return t_end


def _apply_overrides(sc, args):
    if getattr(args, "friction", None):
        sc = replace(sc, friction=replace(sc.friction, law=args.friction))
    if getattr(args, "control", None):
        sc = replace(sc, control=replace(sc.control, mode=args.control))
    return sc


def _run_simulate(args) -> int:
    from .spatial.cli import run_simulate3d  # offset = [x, z]: the 3-D model (issue 15)
    if (rc := run_simulate3d(args)) is not None:
        return rc
    sc = _apply_overrides(load_scenario(args.config), args)
    chunk = _stream_plan(args, _check_horizon(args, sc.t_end, hold_all=False))
    if chunk is not None:
        return _run_simulate_streamed(args, sc, chunk)
    with interruptible():  # a Ctrl-C inside CVODES is an interrupt, not a failed step
        res = simulate(sc, args.t_end, output_rate_hz=args.rate, method=args.method)
    out = args.out
    if not res.success:  # its series are NaN after the failure: write nothing
        print(f"liftoff simulate: integrator failed: {res.message}; nothing written",
              file=sys.stderr)
        return 1

    # all files or none: rendered into a staging directory beside out, then moved in
    res.write_files(out, "liftoff.csv", animation=not args.no_animation)
    m = res.metrics()
    summary = {k: m[k] for k in ("liftoff_time_s", "slide_distance_m",
                                 "max_tilt_after_liftoff_deg",
                                 "max_hoist_angle_after_liftoff_deg",
                                 "peak_rigging_tension_N", "last_contact_time_s",
                                 "swing_after_liftoff_m", "max_trolley_speed_m_s",
                                 "max_trolley_acceleration_m_s2", "control")}
    summary["impacts_after_liftoff"] = m["impacts_after_liftoff"]["total"]
    summary["wall_time_s"] = round(res.wall_time, 4)
    print(json.dumps(summary, indent=1))
    print(f"wrote {out}/liftoff.csv, metrics.json, fig8_corner_x.png, fig9_corner_y.png, "
          f"fig10_contacts.png" + ("" if args.no_animation else ", liftoff.gif"))
    return 0


def _stream_plan(args, t_end: float) -> int | None:
    """None: hold every sample (the budget checked as before); else the chunk size of a
    streamed run, because holding them all would exceed the memory budget."""
    from .stream import (STREAM_CHUNK_SAMPLES, STREAM_CSV_ROW_BYTES, STREAM_SAMPLE_BYTES,
                         STREAM_SAMPLE_SECONDS)

    key = "--t-end" if args.t_end is not None else "liftoff.t_end"
    n = samples(t_end, args.rate)
    if fits_memory(n, SAMPLE_BYTES) or args.method not in ("cvodes", "idas"):
        _check_horizon(args, t_end)          # in memory: refused if over the budget
        return None
    chunk = stream_chunk(key, t_end, items=n, what="output samples (t_end x output rate), "
                         "streamed", bytes_per_item=STREAM_SAMPLE_BYTES,
                         seconds_per_item=STREAM_SAMPLE_SECONDS, min_chunk=1000,
                         max_chunk=STREAM_CHUNK_SAMPLES)
    require_output(key, t_end, items=n, what="output samples (t_end x output rate) in "
                   "liftoff.csv", bytes_per_item=STREAM_CSV_ROW_BYTES, directory=args.out)
    return chunk


def _run_simulate_streamed(args, sc, chunk: int) -> int:
    """``liftoff simulate`` over a horizon too long to hold: stream the CSV in chunks."""
    from crane_core.io import dumps_strict

    from .stream import StreamFailure, stream_csv

    t_end = sc.t_end if args.t_end is None else args.t_end
    out, got = args.out, {}

    def render(staging):
        with open(staging / "liftoff.csv", "w", encoding="utf-8", newline="") as fh:
            with interruptible():  # a Ctrl-C inside CVODES is an interrupt
                got["m"] = stream_csv(sc, t_end, fh, output_rate_hz=args.rate,
                                      method=args.method, chunk_samples=chunk)
        doc = {"metrics": got["m"], "scenario": sc.to_dict()}
        (staging / "metrics.json").write_text(dumps_strict(doc, "metrics.json", indent=2)
                                              + "\n", encoding="utf-8")

    try:
        # all or nothing: a failure or a signal mid-stream leaves no file behind
        write_transaction(out, render, drop=("fig8_corner_x.png", "fig9_corner_y.png",
                                             "fig10_contacts.png", "liftoff.gif"))
    except StreamFailure as exc:
        print(f"liftoff simulate: integrator failed: {exc}; nothing written", file=sys.stderr)
        return 1
    m = got["m"]
    print(json.dumps({k: m[k] for k in ("t_end_s", "samples", "chunks", "max_tilt_deg",
                                        "peak_rigging_tension_sampled_N",
                                        "last_sampled_contact_time_s", "wall_time_s")},
                     indent=1))
    print(f"streamed {m['samples']} samples in {m['chunks']} chunks of {m['chunk_samples']} "
          f"(holding them all would exceed the memory budget); wrote {out}/liftoff.csv, "
          f"metrics.json (sampled running maxima; no figures for a streamed run)")
    return 0


# ----------------------------------------------------------------- sweep
def _add_sweep(sub):
    p = sub.add_parser("sweep", formatter_class=HelpFormatter,
                       help="sweep scenario values; write sweep.csv and heat maps",
                       description="Simulate every combination of the --grid axes applied "
                                   "to the [liftoff] scenario of CONFIG; write DIR/sweep.csv "
                                   "(one row per scenario) and the hazard maps "
                                   "heatmap_slide.png, heatmap_swing.png.")
    p.add_argument("config", type=Path, help="TOML file with a [liftoff] table")
    p.add_argument("--grid", action="append", required=True, metavar="NAME=SPEC",
                   help="axis: NAME=START:STOP:N or NAME=V1,V2,...; NAME an alias (offset, "
                        "hoist_speed, mu_s, mu_k, payload_mass, payload_width, "
                        "payload_height, hook_mass, lift_height, control, gain ...) or a "
                        "dotted path (friction.reg_velocity); repeat for more axes")
    add_option(p, "-o", "--output", aliases=("--out",), dest="out", type=Path, required=True,
               metavar="DIR", help="output directory")
    add_option(p, "--workers", aliases=("--jobs",), type=int, default=None, metavar="N",
                   help="local worker processes (default: CPU count; 1 = serial in-process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--chunk-size", type=int, default=None, help="scenarios per task")
    p.add_argument("--t-end", type=float, default=None,
                   help="simulated horizon, s (default: liftoff.t_end of CONFIG)")
    add_option(p, "--output-rate", aliases=("--rate",), dest="rate", type=float, default=100.0,
               metavar="HZ", help="output sample rate, Hz (default 100)")
    p.add_argument("--method", choices=METHODS, default="cvodes")
    p.add_argument("--control", choices=CONTROL_MODES, default=None,
                   help="trolley auto-centring for every scenario (overrides the config)")
    p.add_argument("--friction", choices=("coulomb", "bristle"), default=None)
    p.add_argument("--heatmap", default="offset,hoist_speed", metavar="X,Y",
                   help="grid axes of the heat maps (default offset,hoist_speed; skipped "
                        "when they are not both grid axes)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("-v", "--verbose", action="store_true")
    return p


def _run_sweep(args) -> int:
    from crane_core.parallel import executor

    from .sweep import parse_grid_spec, sweep

    sc = _apply_overrides(load_scenario(args.config), args)
    grid = dict(parse_grid_spec(g) for g in args.grid)
    t_end = _check_horizon(args, sc.t_end)
    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", args.workers, "must be >= 1")
    if args.chunk_size is not None:
        integer("--chunk-size", args.chunk_size, 1, 10**6)
    if args.scheduler is not None:
        from crane_core.parallel import check_scheduler_address

        check_scheduler_address(args.scheduler)
    n_points = math.prod(len(v) for v in grid.values())
    per_point = samples(t_end, args.rate)
    require("--grid", " ".join(args.grid), items=n_points * per_point,
            what=f"output samples ({n_points} sweep points x {per_point:.3g} samples)",
            seconds_per_item=SAMPLE_SECONDS)
    with executor(args.workers, args.scheduler, key="--workers") as ex:  # closed on exit
        res = sweep(sc, grid, ex, workers=args.workers, chunk_size=args.chunk_size,
                    t_end=args.t_end, output_rate_hz=args.rate, method=args.method,
                    progress=False if args.no_progress else None)
    lost = [r.get("error") for r in res.rows if "SchedulerLostError" in str(r.get("error"))]
    if lost:  # not a failed scenario: the cluster went away; write nothing
        from crane_core.parallel import SchedulerLostError

        raise SchedulerLostError(f"{len(lost)} of {len(res.rows)} scenarios lost: "
                                 f"{lost[0].split(': ', 1)[-1]}; nothing written")
    out = args.out
    x, _, y = args.heatmap.partition(",")
    written = ["sweep.csv"]

    def render(staging):
        # all files or none (crane_core.io.write_transaction), as `simulate` and `chart`
        res.to_csv(staging / "sweep.csv")
        if x in grid and y in grid:
            written.extend(p.name for p in res.plot(staging, x, y).values())

    write_transaction(out, render)
    print(res.table())
    print(f"{len(res)} scenarios in {res.wall_time:.2f} s ({res.scenarios_per_second:.1f} /s), "
          f"{res.n_failed} failed; wrote " + ", ".join(f"{out}/{w}" for w in written))
    return 0 if res.n_failed < len(res) else 1


# ----------------------------------------------------------------- chart
def _add_chart(sub):
    p = sub.add_parser("chart", formatter_class=HelpFormatter,
                       help="rigger's hazard chart: rope angle at lift x hoist speed",
                       description="Sweep the rope angle at lift (offset / rope height, deg) "
                                   "and the hoist speed on the [liftoff] scenario of CONFIG "
                                   "(further --grid axes are reduced to their worst case) and "
                                   "write DIR/hazard_chart.png (safe region shaded, one "
                                   "threshold contour per metric) and DIR/hazard_chart.csv.")
    p.add_argument("config", type=Path, help="TOML file with a [liftoff] table")
    add_option(p, "-o", "--output", dest="out", type=Path, required=True, metavar="DIR",
               help="output directory")
    p.add_argument("--angles", default="0:8:17", metavar="SPEC",
                   help="rope angles, deg: START:STOP:N or A,B,... (default 0:8:17)")
    p.add_argument("--speeds", default="0.01,0.02,0.035,0.05,0.075,0.1", metavar="SPEC",
                   help="hoist speeds, m/s: START:STOP:N or A,B,... "
                        "(default 0.01,0.02,0.035,0.05,0.075,0.1)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=SPEC",
                   help="further axis reduced to its worst case, e.g. hook_mass=2,5,10 or "
                        "payload_mass=20:60:3 (repeat for more)")
    p.add_argument("--threshold", action="append", default=[], metavar="NAME=VALUE",
                   help="override a threshold: slide_m, drag_speed_m_s, swing_m, tilt_deg, "
                        "rigging_factor, ground_factor")
    add_option(p, "--workers", aliases=("--jobs",), type=int, default=None, metavar="N",
               help="local worker processes (default: CPU count; 1 = serial)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS")
    p.add_argument("--t-end", type=float, default=None,
                   help="simulated horizon, s (default: liftoff.t_end of CONFIG)")
    add_option(p, "--output-rate", aliases=("--rate",), dest="rate", type=float, default=100.0,
               metavar="HZ", help="output sample rate, Hz (default 100)")
    p.add_argument("--control", choices=CONTROL_MODES, default=None)
    p.add_argument("--friction", choices=("coulomb", "bristle"), default=None)
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("-v", "--verbose", action="store_true")
    return p


def _run_chart(args) -> int:
    from .chart import HazardThresholds, _grid_values, hazard_sweep, safe_mask, write_chart
    from .sweep import make_executor, parse_grid_spec

    sc = _apply_overrides(load_scenario(args.config), args)
    _check_horizon(args, sc.t_end)
    th = {}
    for spec in args.threshold:
        name, eq, val = spec.partition("=")
        if not eq:
            raise ConfigError("--threshold", spec, "must be NAME=VALUE")
        try:
            th[name.strip()] = float(val)
        except ValueError as exc:
            raise ConfigError(f"chart.threshold.{name.strip()}", val, "must be a number"
                              ) from exc
    thresholds = HazardThresholds.from_dict(th)
    try:
        angles, speeds = _grid_values(args.angles), _grid_values(args.speeds)
    except ValueError as exc:
        raise ConfigError("--angles/--speeds", f"{args.angles} / {args.speeds}",
                          "must be START:STOP:N or comma-separated numbers") from exc
    extra = dict(parse_grid_spec(g) for g in args.grid)
    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", args.workers, "must be >= 1")
    executor, close = make_executor(args.workers, args.scheduler)
    try:
        res = hazard_sweep(sc, angles, speeds, extra, executor=executor, workers=args.workers,
                           t_end=args.t_end, output_rate_hz=args.rate,
                           progress=False if args.no_progress else None)
    finally:
        close()
    paths = write_chart(res, args.out, thresholds)
    safe = safe_mask(res, thresholds)
    print(f"{len(res)} scenarios in {res.wall_time:.1f} s, {res.n_failed} failed; "
          f"{int(safe.sum())} of {safe.size} (angle, speed) cells safe; wrote "
          f"{paths['png']}, {paths['csv']}")
    return 0 if res.n_failed < len(res) else 1


COMMANDS = {"simulate": (_add_simulate, _run_simulate), "sweep": (_add_sweep, _run_sweep),
            "chart": (_add_chart, _run_chart)}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="liftoff",
        description="Simulate off-centred crane lifts: drag, lift-off, swing, corner impacts.")
    parser.add_argument("--version", action="version", version=f"liftoff {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add, run in COMMANDS.values():
        p = add(sub)
        add_wait_option(p)  # -o DIR is locked for the whole run
        p.set_defaults(func=run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = start("liftoff", lambda: build_parser().parse_args(argv))
    if isinstance(args, int):
        return args
    configure_logging(getattr(args, "verbose", False))
    from .control import ControlError

    return finish(run_command("liftoff", args.command, lambda: args.func(args),
                              failure_types=(ControlError,), output=args.out, wait=args.wait))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""Command-line interface ``liftoff``: a thin layer over the Python API.

Sub-commands are registered in :data:`COMMANDS` as ``name -> (add_parser, run)``;
``liftoff sweep`` (a later issue) adds one entry.  Errors in the input become a
one-line message on stderr and exit code 2; an integrator failure exits with 1.

    liftoff simulate CONFIG -o DIR [--t-end S] [--rate HZ] [--method cvodes]
                                   [--friction coulomb|bristle] [--no-animation]
                                   [--control none|feedback|interlock|model]

writes ``DIR/liftoff.csv``, ``DIR/metrics.json``, ``DIR/fig8_corner_x.png``,
``DIR/fig9_corner_y.png``, ``DIR/fig10_contacts.png`` and ``DIR/liftoff.gif``.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from dataclasses import replace
from pathlib import Path

from . import __version__
from .params import CONTROL_MODES, ConfigError, load_scenario
from .simulate import METHODS, simulate

__all__ = ["main", "build_parser", "COMMANDS"]


# ----------------------------------------------------------------- simulate
def _add_simulate(sub):
    p = sub.add_parser("simulate", help="simulate one lift and write CSV, metrics and figures",
                       description="Simulate the [liftoff] scenario of CONFIG and write "
                                   "liftoff.csv, metrics.json, Figures 8-10 (PNG) and a GIF.")
    p.add_argument("config", type=Path, help="TOML file with a [liftoff] table")
    p.add_argument("-o", "--out", type=Path, required=True, help="output directory")
    p.add_argument("--t-end", type=float, default=None,
                   help="simulated horizon, s (default: liftoff.t_end of CONFIG, else 30)")
    p.add_argument("--rate", type=float, default=1000.0, help="output rate, Hz (default 1000)")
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


def _apply_overrides(sc, args):
    if getattr(args, "friction", None):
        sc = replace(sc, friction=replace(sc.friction, law=args.friction))
    if getattr(args, "control", None):
        sc = replace(sc, control=replace(sc.control, mode=args.control))
    return sc


def _run_simulate(args) -> int:
    sc = _apply_overrides(load_scenario(args.config), args)
    if args.rate <= 0:
        raise ConfigError("--rate", args.rate, "must be > 0 (Hz)")
    if args.t_end is not None and args.t_end <= 0:
        raise ConfigError("--t-end", args.t_end, "must be > 0 (s)")
    res = simulate(sc, args.t_end, output_rate_hz=args.rate, method=args.method)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    res.to_csv(out / "liftoff.csv")
    res.write_metrics(out / "metrics.json")
    res.plot(out, animation=not args.no_animation)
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
    if not res.success:
        print(f"liftoff simulate: integrator failed: {res.message}", file=sys.stderr)
        return 1
    return 0


COMMANDS = {"simulate": (_add_simulate, _run_simulate)}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="liftoff",
        description="Simulate off-centred crane lifts: drag, lift-off, swing, corner impacts.")
    parser.add_argument("--version", action="version", version=f"liftoff {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (add, run) in COMMANDS.items():
        add(sub).set_defaults(func=run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if getattr(args, "verbose", False)
                        else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except (ConfigError, FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        print(f"liftoff {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:            # liftoff.control.ControlError: plan failed
        from .control import ControlError

        if not isinstance(exc, ControlError):
            raise
        print(f"liftoff {args.command}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

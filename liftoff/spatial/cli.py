"""``liftoff simulate`` for 3-D scenarios: a config whose ``offset`` is ``[x, z]``.

:func:`run_simulate3d` is called by ``liftoff simulate`` (liftoff/cli.py) before it reads
the config as a 2-D scenario; it returns None for a 2-D config (scalar ``offset``), so
the 2-D path runs unchanged.  For a 3-D config it writes, all together or none
(:func:`crane_core.io.write_transaction`)::

    DIR/liftoff3d.csv       time series with units (see liftoff.spatial.result.csv_columns)
    DIR/metrics.json        metrics and the scenario
    DIR/top_view.png, side_views.png, corner_heights.png, liftoff3d.gif

A failed integration writes nothing and exits 1.  Flags are the 2-D ones; ``--method``
must be cvodes or idas.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import replace

from crane_core.config import ConfigError, read_toml
from crane_core.signals import interruptible

from .params import is_spatial, load_scenario3d
from .simulate import METHODS3D, simulate3d

__all__ = ["run_simulate3d"]

SUMMARY_KEYS = ("liftoff_time_s", "slide_vector_m", "slide_distance_m", "slide_direction_deg",
                "yaw_at_liftoff_deg", "max_tilt_after_liftoff_deg",
                "max_hoist_angle_after_liftoff_deg", "swing_amplitude_m",
                "peak_sling_tension_N", "last_contact_time_s", "control")


def run_simulate3d(args) -> int | None:
    """Run ``liftoff simulate`` on a 3-D config; None when the config is 2-D."""
    data = read_toml(args.config)
    if not is_spatial(data.get("liftoff")):
        return None
    sc = load_scenario3d(args.config)
    if getattr(args, "friction", None):
        sc = replace(sc, friction=replace(sc.friction, law=args.friction))
    if getattr(args, "control", None):
        sc = replace(sc, control=replace(sc.control, mode=args.control))
        if sc.control.active and sc.travel.active:
            raise ConfigError("--control", args.control, "a prescribed [liftoff.travel] move "
                              "excludes auto-centring")
    if args.method not in METHODS3D:
        raise ConfigError("--method", args.method, f"must be one of {', '.join(METHODS3D)} "
                          "for a 3-D scenario")
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise ConfigError("--output-rate", args.rate, "must be a finite number > 0 (Hz)")
    if args.t_end is not None and not (math.isfinite(args.t_end) and 0 < args.t_end <= 1e5):
        raise ConfigError("--t-end", args.t_end, "must lie in (0, 100000] (s)")
    t_end = sc.t_end if args.t_end is None else args.t_end
    if t_end * args.rate < 1:
        raise ConfigError("--output-rate", args.rate, "must give at least one output interval")
    with interruptible():  # a Ctrl-C inside CVODES is an interrupt, not a failed step
        res = simulate3d(sc, t_end, output_rate_hz=args.rate, method=args.method)
    if not res.success:
        print(f"liftoff simulate: integrator failed, nothing written: {res.message}",
              file=sys.stderr)
        return 1

    res.write_files(args.out, "liftoff3d.csv", animation=not args.no_animation)
    m = res.metrics()
    summary = {k: m[k] for k in SUMMARY_KEYS}
    summary["impacts_after_liftoff"] = m["impacts_after_liftoff"]["total"]
    summary["first_touchdowns"] = m["contact_sequence"][:8]
    summary["wall_time_s"] = round(res.wall_time, 4)
    print(json.dumps(summary, indent=1))
    print(f"wrote {args.out}/liftoff3d.csv, metrics.json, top_view.png, side_views.png, "
          "corner_heights.png" + ("" if args.no_animation else ", liftoff3d.gif"))
    return 0

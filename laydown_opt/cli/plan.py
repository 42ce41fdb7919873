"""``laydown-opt plan CONFIG -o DIR``: plan, smooth, verify and export a lay-down.

Exit codes: 0 verified and written; 1 infeasible task or failed verification (nothing
written); 2 bad input (configuration, options, files).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from crane_core.cli import add_option


def add_parser(sub) -> None:
    p = sub.add_parser(
        "plan", help="plan, verify and export a time-optimal lay-down",
        description=(
            "Find the fastest trolley and hoist motion that lays the payload of CONFIG down "
            "without pivot slip or lift-off, with a taut cable and the side pull in bounds; "
            "turn it into jerk-limited drive commands with ruckig, re-check every command by "
            "an independent replay and write DIR/plan.csv, DIR/motor_profile.csv, "
            "DIR/report.md and figures. The release gate (rigid replay, emergency stops, "
            "compliant execution at nominal and stress rope, Monte Carlo risk; [release] in "
            "the TOML) must pass: otherwise no motor_profile.csv is written, the reasons go "
            "to DIR/rejected/report.md and the exit code is 1."),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("config", type=Path, help="lay-down task (TOML, see examples/ingot.toml)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="DIR",
                   help="output directory (created if missing)")
    p.add_argument("--control-rate", type=float, default=None, metavar="HZ",
                   help="drive command rate in Hz (default: [output] control_rate_hz of the "
                        "config, else 100)")
    p.add_argument("--intervals", type=int, default=60, metavar="N",
                   help="number of collocation intervals of the NLP")
    add_option(p, "--solver", choices=["ipopt", "fatrop"], default=None,
               help="NLP back-end (solver.solver; default: the SolverOptions default)")
    p.add_argument("--objective", choices=["time", "smooth", "max_margin"], default="time",
                   help="time: fastest; smooth: duration + W x the integral of the squared "
                        "jerks scaled by their limits (at most W x that integral of the "
                        "time-optimal plan seconds longer; see --smooth-weight); max_margin: "
                        "largest force margin at --duration")
    p.add_argument("--smooth-weight", type=float, default=None, metavar="W",
                   help="weight W of --objective smooth, s per s of jerk at its limit "
                        "(solver.smooth_weight_user, [0, 100]; default 1)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="lay-down duration in s for --objective max_margin")
    stops = p.add_mutually_exclusive_group()
    stops.add_argument("--require-safe-stops", action="store_true", default=None,
                       help="refuse the release if an emergency stop from any sample would "
                            "violate a constraint (the default, [release] "
                            "require_safe_stops = true); a failed stop check re-plans "
                            "stop-aware first")
    stops.add_argument("--allow-unsafe-stops", dest="require_safe_stops",
                       action="store_false", default=None,
                       help="opt out of safe stops ([release] require_safe_stops = false): "
                            "unsafe stops are reported and release the profile only as an "
                            "override recorded in the CSV metadata")
    p.add_argument("--release-override", default=None, metavar="REASON",
                   help="release a profile the gate rejected (its rigid replay must pass); "
                        "the reason is recorded in the CSV metadata and the report")
    p.add_argument("--current-trolley", type=float, default=None, metavar="X",
                   help="present trolley position (m from the pivot); with --current-hoist, "
                        "a verified pre-positioning move is prepended")
    p.add_argument("--current-hoist", type=float, default=None, metavar="L",
                   help="present hoist cable length (m)")
    p.add_argument("--monte-carlo", type=int, default=None, metavar="N",
                   help="Monte Carlo draws over the stated ranges (mu, centre of mass) and "
                        "the rope (EA, damping, extra rope) executed on the compliant-pivot "
                        "model; the risk's upper bound is a release criterion (default: "
                        "[release] monte_carlo_draws, 20; 0 skips it, recorded as an "
                        "override)")
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo draws")
    p.add_argument("--no-execution-check", action="store_true",
                   help="skip executing the profile on the compliant-pivot model")
    p.add_argument("--no-figures", action="store_true", help="skip the figures and the GIF")
    p.add_argument("--no-animation", action="store_true", help="skip the GIF only")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="log progress and show Ipopt's output")
    p.set_defaults(func=run)


def _check_args(args) -> None:
    from laydown_opt.config import ConfigError

    if args.control_rate is not None and not (1 <= args.control_rate <= 10000
                                              and math.isfinite(args.control_rate)):
        raise ConfigError("--control-rate", args.control_rate, "must lie in [1, 10000] Hz")
    if args.objective == "max_margin" and not (args.duration and args.duration > 0):
        raise ConfigError("--duration", args.duration,
                          "must be given and > 0 s with --objective max_margin")
    if args.monte_carlo is not None and args.monte_carlo < 0:
        raise ConfigError("--monte-carlo", args.monte_carlo, "must be an integer >= 0")
    if (args.current_trolley is None) != (args.current_hoist is None):
        raise ConfigError("--current-trolley/--current-hoist",
                          (args.current_trolley, args.current_hoist),
                          "give both or neither")
    if args.current_trolley is not None and not math.isfinite(args.current_trolley):
        raise ConfigError("--current-trolley", args.current_trolley,
                          "must be a finite number (m)")
    if args.current_hoist is not None and not (math.isfinite(args.current_hoist)
                                               and args.current_hoist > 0):
        raise ConfigError("--current-hoist", args.current_hoist,
                          "must be a finite number > 0 (m, a cable length)")


def _check_budget(task, rate_hz: float) -> None:
    """Bounded work: the lay-down lasts at least the kinematic lower bound; its profile
    holds that many seconds of samples at the control rate (smoothing, replay, stop check:
    about 20 kB and 1 ms per sample) -- refused over the budget (crane_core.budget)."""
    from crane_core.budget import require, samples
    from laydown_opt.planner.guess import lower_bound

    lb = lower_bound(task)
    axis = lb["axis"]
    lim = getattr(task.limits, axis)
    require(f"limits.{axis}", {"max_velocity": lim.max_velocity,
                               "max_acceleration": lim.max_acceleration,
                               "max_jerk": lim.max_jerk},
            items=samples(lb["duration"], rate_hz),
            what=f"profile samples (a lay-down of at least {lb['duration']:.3g} s at "
                 f"{rate_hz:g} Hz)", bytes_per_item=20000.0, seconds_per_item=1e-3)


def run(args) -> int:
    from laydown_opt.config import load_task
    from laydown_opt.pipeline import plan_and_export
    from laydown_opt.planner.options import SolverOptions

    _check_args(args)
    task = load_task(args.config)
    _check_budget(task, args.control_rate or task.output.control_rate_hz)
    if args.output.exists() and not args.output.is_dir():
        raise FileExistsError(f"--output {args.output} exists and is not a directory")
    current = None
    if args.current_trolley is not None:
        current = {"x": args.current_trolley, "l": args.current_hoist}
    res = plan_and_export(
        task, args.output, options=SolverOptions(
            n_intervals=args.intervals, verbose=args.verbose,
            **({"solver": args.solver} if args.solver else {}),
            **({"smooth_weight_user": args.smooth_weight}
               if args.smooth_weight is not None else {})),
        objective=args.objective, duration=args.duration, control_rate_hz=args.control_rate,
        require_safe_stops=args.require_safe_stops, current_state=current,
        figures=not args.no_figures, animate=not args.no_animation,
        execution_check=not args.no_execution_check, monte_carlo_draws=args.monte_carlo,
        seed=args.seed, release_override=args.release_override,
        progress=sys.stderr.isatty() and not args.quiet)
    if not res.success:
        print(f"laydown-opt plan: {res.message}", file=sys.stderr)
        if res.rejected_report is not None:
            print(f"laydown-opt plan: NOT RELEASED, no motor_profile.csv written; see "
                  f"{res.rejected_report}", file=sys.stderr)
        else:
            print("laydown-opt plan: no file written", file=sys.stderr)
        return 1
    dec = res.release
    if dec is not None and not dec.success:
        print(f"laydown-opt plan: WARNING released by override: {dec.override}",
              file=sys.stderr)
    if not args.quiet:
        print(summary_table(res))
    return 0


def summary_table(res) -> str:
    """A concise plain-text summary of a verified run."""
    plan, prof = res.final_plan, res.profile
    v = prof.verification
    rows = [("task", prof.task.name), ("plan duration", f"{plan.duration:.2f} s"),
            ("profile duration", f"{prof.duration:.2f} s at {prof.control_rate_hz:g} Hz"),
            ("lower bound", f"{plan.lower_bound:.2f} s"),
            ("active constraints", ", ".join(plan.active_constraints()) or "none"),
            ("verification", "passed" if v.passed else "FAILED")]
    if res.release is not None:
        rows.append(("release", res.release.verdict))
        for c in res.release.checks:
            rows.append((f"  {c.name}", c.line().split(": ", 1)[1]))
    for name, wm in getattr(v, "worst", {}).items():
        rows.append((f"  worst {name}", wm.describe() if hasattr(wm, "describe") else str(wm)))
    if res.execution is not None:
        m = res.execution.metrics
        rows.append(("compliant-pivot check", f"slip {m['slip_distance_m'] * 1e3:.3f} mm, "
                     f"lift {m['lift_height_m'] * 1e3:.3f} mm"))
    if res.monte_carlo is not None:
        mc = res.monte_carlo
        rows.append(("Monte Carlo risk", f"{100 * mc.fraction:.1f} % of {mc.n} draws slip "
                     ">= 1 mm or lift"))
    rows.append(("files", ", ".join(sorted(res.files))))
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{w}}  {v}" for k, v in rows)

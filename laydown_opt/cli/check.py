"""``laydown-opt check CONFIG PROFILE.csv [-o DIR]``: execute a motor profile on the compliant
pivot and elastic cable model (:mod:`laydown_opt.execution`).

Prints the pivot slip distance, pivot lift height, worst side pull and peak tension (and when
the cable goes slack or the pivot lifts).  Exit codes: 0 the pivot slips less than 1 mm and
never lifts; 1 it slips 1 mm or more, lifts, or the simulation failed; 2 bad input.  With
``-o DIR`` it writes ``DIR/execution.csv`` and ``DIR/execution.png`` (atomically); ``--sweep``
prints the rope-stiffness dependence and ``--monte-carlo N`` the uncertainty risk.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

HELP = "execute a motor profile on a compliant pivot with an elastic cable"


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "check", help=HELP,
        description=(
            "Replay PROFILE.csv (a motor_profile.csv written by 'laydown-opt plan') on a "
            "richer model than the planner's: the payload a free rigid body, its lower end "
            "in compliant ground contact with bristle (stiction) friction, the hoist cable "
            "an elastic, damped, tension-only steel rope, driven by the profile's trolley "
            "and hoist positions from the static equilibrium at the first sample. Reports "
            "pivot slip, pivot lift, worst side pull and peak tension; exits 1 when the "
            "pivot slips 1 mm or more or lifts off."),
    )
    p.add_argument("config", metavar="CONFIG", type=Path, help="lay-down task TOML file")
    p.add_argument("profile", metavar="PROFILE.csv", type=Path,
                   help="motor profile CSV (or a directory holding motor_profile.csv)")
    p.add_argument("-o", "--output", metavar="DIR", type=Path, default=None,
                   help="write DIR/execution.csv and DIR/execution.png")
    p.add_argument("--cable-ea", type=float, default=None, metavar="N",
                   help="rope axial rigidity EA in N (default: steel rope sized for the payload)")
    p.add_argument("--mu", type=float, default=None,
                   help="pivot static friction at execution (default: the task's mu_static)")
    p.add_argument("--settle", type=float, default=2.0, metavar="S",
                   help="seconds simulated after the last sample with the drives still")
    p.add_argument("--sweep", action="store_true",
                   help="also print the rope-stiffness sweep (EA x 0.1 .. 10)")
    p.add_argument("--monte-carlo", type=int, default=0, metavar="N",
                   help="also run N Monte Carlo draws over mu, mass, centre of mass and rope "
                        "EA and print the fraction that slips or lifts (does not change the "
                        "exit code)")
    p.add_argument("--seed", type=int, default=0, help="Monte Carlo seed")
    p.add_argument("--jobs", type=int, default=1, metavar="J",
                   help="worker processes for the Monte Carlo draws (default 1: serial)")
    p.add_argument("--no-figure", action="store_true", help="with -o: CSV only")
    p.add_argument("-q", "--quiet", action="store_true", help="print only PASS or FAIL")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress")
    p.set_defaults(func=run)
    return p


def _bad(msg: str) -> int:
    print(f"laydown-opt check: error: {msg}", file=sys.stderr)
    return 2


def run(args) -> int:
    from laydown_opt.config import ConfigError, load_task
    from laydown_opt.drive.profile import read_profile_csv
    from laydown_opt.execution.check import execute_profile, stiffness_sweep
    from laydown_opt.execution.commands import commands_of
    from laydown_opt.execution.params import ExecutionParams

    for name, val, low in (("--cable-ea", args.cable_ea, 0.0), ("--mu", args.mu, 0.0)):
        if val is not None and not (math.isfinite(val) and val > low):
            return _bad(f"{name} = {val!r} must be a finite number > 0")
    if not (math.isfinite(args.settle) and args.settle >= 0):
        return _bad(f"--settle = {args.settle!r} must be a finite number >= 0")
    if args.monte_carlo < 0 or args.jobs < 1:
        return _bad("--monte-carlo must be >= 0 and --jobs >= 1")
    try:
        task = load_task(args.config)
        data = read_profile_csv(args.profile)
        cmds = commands_of(data)
    except (ConfigError, OSError, ValueError) as exc:
        return _bad(str(exc))
    h = data.metadata.get("task_hash")
    if h is not None and h != task.task_hash() and not args.quiet:
        print(f"laydown-opt check: warning: {args.profile} was made for task hash {h}, "
              f"{args.config} hashes to {task.task_hash()}", file=sys.stderr)
    if data.metadata.get("verification") not in (None, "passed") and not args.quiet:
        print(f"laydown-opt check: warning: {args.profile} did not pass verification",
              file=sys.stderr)
    try:
        prm = ExecutionParams(cable_ea=args.cable_ea, mu_static=args.mu,
                              settle_time=args.settle)
        res = execute_profile(cmds, task, params=prm)
    except (RuntimeError, ValueError) as exc:
        return _bad(f"cannot execute the profile: {exc}")
    res.label = task.name
    if args.quiet:
        print("PASS" if res.passed else "FAIL")
    else:
        rp = res.params
        print(f"{task.name}: {args.profile} ({res.t_profile_end - res.t[0]:.2f} s, "
              f"{cmds.t.size} samples); rope EA = {rp['cable_ea'] / 1e6:.3g} MN, "
              f"ground K = {rp['ground_stiffness'] / 1e6:.3g} MN/m, mu_s = {rp['mu_static']:g}")
        print(res.summary())
    if args.sweep:
        sw = stiffness_sweep(cmds, task, params=prm)
        print("\nrope-stiffness dependence:")
        print(sw.table())
    if args.monte_carlo:
        from laydown_opt.execution.check import monte_carlo

        if args.jobs > 1:
            from concurrent.futures import ProcessPoolExecutor

            with ProcessPoolExecutor(max_workers=args.jobs) as ex:
                mc = monte_carlo(cmds, task, n=args.monte_carlo, seed=args.seed, executor=ex,
                                 params=prm)
        else:
            mc = monte_carlo(cmds, task, n=args.monte_carlo, seed=args.seed, params=prm)
        print("\nMonte Carlo: " + mc.summary())
    if args.output is not None:
        from crane_core.io import write_transaction

        def render(staging):
            res.to_csv(staging / "execution.csv")
            if not args.no_figure:
                res.plot(staging / "execution.png")

        try:  # all files or none
            written = write_transaction(args.output, render)
        except OSError as exc:
            return _bad(str(exc))
        if not args.quiet:
            for pth in written:
                print(f"wrote {pth}")
    return 0 if res.passed else 1

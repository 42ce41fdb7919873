"""Execution check of lay-down profiles on the compliant pivot (laydown_opt.execution).

For the example tasks (ingot, wooden box) and a slip-limited low-friction case (the ingot
with mu_static = 0.15 and a 20 deg side-pull limit) it plans (N = 40), smooths and verifies
the motor profile, executes it on the compliant-pivot, elastic-rope model and prints

1. pivot slip, pivot lift, first slack/lift time, worst side pull and peak tension of the
   verified profiles and of deliberately bad ones (1.4 times faster replay, hoist paying out
   with the trolley still, a plan with friction_utilisation = 1 executed on its own and on
   half its friction) and of static holds inside and outside the allowable band;
2. the rope-stiffness dependence (EA x 0.1 .. 10): the start mode's frequency and damping,
   slack timing, tension range, lift and slip, for the ingot and for its 1.4x replay;
3. numerical checks: CVODES tolerance, maximum step and bristle stiffness against the
   defaults (slip and peak tension);
4. the Monte Carlo risk (fraction of draws that slip >= 1 mm or lift) for the verified
   ingot and low-friction profiles, draws on a process pool.

    python benchmarks/execution_check.py [--mc 100] [--jobs 2] [--seed 0] [--quick]
"""

from __future__ import annotations

import argparse
import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

from laydown_opt import SolverOptions, load_task, plan_laydown
from laydown_opt.config import G
from laydown_opt.execution.check import execute_profile, monte_carlo, stiffness_sweep
from laydown_opt.execution.commands import hold_commands, payout_commands, time_scaled
from laydown_opt.model import envelope, geometry
from laydown_opt.release import make_verified_profile

ROOT = Path(__file__).resolve().parents[1]


def verified(task):
    plan = plan_laydown(task, SolverOptions(n_intervals=40))
    if not plan.success:
        raise SystemExit(f"{task.name}: planning failed: {plan.message}")
    prof = make_verified_profile(plan, task)
    if not prof.verified:
        raise SystemExit(f"{task.name}: verification failed: {prof.message}")
    return prof


def low_friction(task, mu=0.15, side_pull_deg=20.0):
    return replace(task, name=f"{task.name} mu {mu:g}",
                   payload=replace(task.payload, mu_static=mu),
                   limits=replace(task.limits, side_pull=math.radians(side_pull_deg)))


def hold(task, phi_deg, theta):
    L, H = task.payload.length, task.crane.trolley_height
    x, l = geometry.config_from_angles(math.radians(phi_deg), theta, L, H)  # noqa: E741
    return hold_commands(float(x), float(l), 5.0)


def _t(v):
    return "-" if v is None or not math.isfinite(v) else f"{v:.2f}"


def row(name, res, task):
    m = res.metrics
    mg = task.payload.mass * G
    return (f"| {name} | {m['duration_s']:.1f} | {m['slip_distance_m'] * 1e3:.3f} | "
            f"{m['lift_height_m'] * 1e3:.3f} | {_t(m['first_slack_t_s'])} | "
            f"{_t(m['first_lift_t_s'])} | {math.degrees(m['worst_side_pull_rad']):.2f} | "
            f"{m['peak_tension_N'] / 1e3:.2f} ({m['peak_tension_N'] / mg:.2f} mg) | "
            f"{m['max_friction_utilisation']:.2f} | {'pass' if res.passed else '**FAIL**'} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mc", type=int, default=100, help="Monte Carlo draws per profile")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes for Monte Carlo")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="skip the numerical checks")
    args = ap.parse_args(argv)
    t_all = time.perf_counter()

    ingot = load_task(ROOT / "examples" / "ingot.toml")
    box = load_task(ROOT / "examples" / "wooden_box.toml")
    low = low_friction(ingot)
    profs = {t.name: (t, verified(t)) for t in (ingot, box, low)}
    low1 = low.with_margins(friction_utilisation=1.0)
    prof_low1 = verified(low1)

    print("## 1. Execution of verified and bad profiles\n")
    print("| case | duration s | slip mm | lift mm | slack at s | lift at s | side pull deg "
          "| peak tension kN | max F_t/(mu F_N) | check |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    results = {}
    for name, (task, prof) in profs.items():
        r = execute_profile(prof, task)
        results[name] = r
        print(row(f"{name} (verified)", r, task))
        print(row(f"{name}, replayed 1.4x faster", execute_profile(time_scaled(prof, 1.4),
                                                                   task), task))
    print(row(f"{low.name}, friction_utilisation 1, executed at mu {low.payload.mu_static:g}",
              execute_profile(prof_low1, low1), low1))
    print(row(f"{low.name}, friction_utilisation 1, executed at mu "
              f"{0.5 * low.payload.mu_static:g}",
              execute_profile(prof_low1, low1, mu_static=0.5 * low.payload.mu_static), low1))
    print(row("ingot, hoist pays out 11.5 m, trolley still",
              execute_profile(payout_commands(ingot, 11.5), ingot), ingot))
    mu = ingot.payload.mu_static
    for phi_deg in (15.0, 30.0, 60.0):
        phi = math.radians(phi_deg)
        t2, tc = float(envelope.theta_mu2(phi, mu)), float(envelope.theta_c(phi))
        for label, th in ((f"0.9 theta_mu2 = {math.degrees(0.9 * t2):.2f} deg", 0.9 * t2),
                          (f"(theta_mu2 + theta_c)/2 = {math.degrees(0.5 * (t2 + tc)):.2f} deg",
                           0.5 * (t2 + tc))):
            print(row(f"ingot static hold, phi {phi_deg:g} deg, theta {label}",
                      execute_profile(hold(ingot, phi_deg, th), ingot), ingot))

    print("\n## 2. Rope-stiffness dependence (EA0 = steel rope sized for the payload)\n")
    ip = profs[ingot.name][1]
    for label, prof, task in ((f"{ingot.name} verified", ip, ingot),
                              (f"{ingot.name} replayed 1.4x faster", time_scaled(ip, 1.4),
                               ingot),
                              (f"{box.name} replayed 1.4x faster",
                               time_scaled(profs[box.name][1], 1.4), box)):
        sw = stiffness_sweep(prof, task)
        print(f"{label} (EA0 = {sw.nominal_ea / 1e6:.3g} MN):\n")
        print("```\n" + sw.table() + "\n```\n")

    if not args.quick:
        print("## 3. Numerical checks (ingot, verified profile)\n")
        print("| setting | slip mm | peak tension kN | min tension kN | wall s |")
        print("|---|---|---|---|---|")
        for label, kw in (("default (rtol 1e-7, atol 1e-9, max step 10 ms, sigma0 2e4 /m)", {}),
                          ("rtol 1e-9, atol 1e-11", {"rtol": 1e-9, "atol": 1e-11}),
                          ("max step 2 ms", {"max_step": 2e-3}),
                          ("bristle stiffness sigma0 / 2", {"bristle_stiffness": 1e4}),
                          ("bristle stiffness sigma0 x 2", {"bristle_stiffness": 4e4}),
                          ("no hoist calibration (rope length = l(t))",
                           {"calibrate_hoist": False})):
            r = execute_profile(ip, ingot, **kw)
            m = r.metrics
            print(f"| {label} | {m['slip_distance_m'] * 1e3:.4f} | "
                  f"{m['peak_tension_N'] / 1e3:.3f} | {m['min_tension_N'] / 1e3:.3f} | "
                  f"{m['wall_time_s']:.2f} |")
        print()

    print(f"## 4. Monte Carlo risk ({args.mc} draws, seed {args.seed}, {args.jobs} processes)\n")
    with ProcessPoolExecutor(max_workers=args.jobs) as ex:
        for name in (ingot.name, low.name):
            task, prof = profs[name]
            t0 = time.perf_counter()
            mc = monte_carlo(prof, task, n=args.mc, seed=args.seed, executor=ex)
            print(f"- {name}: {mc.summary()} ({time.perf_counter() - t0:.1f} s)")
    print(f"\ntotal {time.perf_counter() - t_all:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

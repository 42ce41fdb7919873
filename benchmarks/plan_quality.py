"""Quality of the planner's durations against bounds, a fixed-path optimum and a naive plan.

Run from the repository root::

    /work/venv/bin/python benchmarks/plan_quality.py            # full run
    /work/venv/bin/python benchmarks/plan_quality.py --quick    # N = 50 only, 3 cases

For each case (the ingot, the wooden box, low friction, a non-uniform payload) it prints

* the planner's duration at N (default 100), with and without its jerk limits
  (``max_jerk`` set to ``--big-jerk`` m/s^3 on both axes), and the active constraints
  (``plan.active_constraints()``);
* (a) the kinematic lower bound (:func:`laydown_opt.lower_bound`, ruckig), which no plan
  may beat;
* (b) TOPP-RA's time-optimal time-scaling of the fixed vertical-cable path
  (theta = 0: ``x = L sin phi``, ``l = H - L cos phi``, path parameter phi) under the same
  trolley and hoist velocity and acceleration limits and the slip, pivot and tension
  constraints (second-order constraints, exact in (s_dot^2, s_ddot) on this path; the
  side-pull and stable-branch constraints hold trivially with theta = 0).  TOPP-RA cannot
  impose jerk limits, so it is compared with the jerk-lifted planner, which optimises
  over every path (theta free) and must never be slower, up to its discretisation;
* (c) the naive plan: the hoist pays out from the start to ``H - L cos phi_end`` with a
  jerk-limited, time-optimal single-axis profile at its full limits (ruckig: ramps,
  constant speed, ramps) while the trolley keeps the cable vertical
  (``x = sqrt(L^2 - (H - l)^2)``); its forces are checked densely with
  :func:`laydown_opt.model.dynamics.evaluate` and
  :func:`laydown_opt.model.constraints.constraint_margins`
  and its trolley motion against the trolley limits; "naive, slowed" is the same profile
  uniformly slowed down (bisection on the time factor) until every check passes;
* the discretisation error: the duration at N = 25, 50, 100, 200 against N = 400.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np  # noqa: E402

from benchmarks._common import EXAMPLES, machine_report, table, versions  # noqa: E402
from laydown_opt import LaydownProblem, Payload, SolverOptions, load_task, lower_bound  # noqa: E402


# ---------------------------------------------------------------- cases
def cases(quick: bool = False) -> dict:
    ingot = load_task(EXAMPLES["ingot"])
    box = load_task(EXAMPLES["wooden_box"])

    def mu(task, m, name):
        return dc.replace(task, payload=dc.replace(task.payload, mu_static=m), name=name)

    d = 6.5  # 0.65 L: the centre of mass high up the ingot, as for a tapered casting
    non_uniform = dc.replace(ingot, payload=Payload(8400.0, 10.0, 0.2, com_distance=d,
                                                    inertia_about_pivot=8400.0 * (d**2 + 100 / 12)),
                             name="ingot, d = 0.65 L, mu 0.2")
    out = {"ingot (mu 0.6)": ingot, "wooden box (mu 0.35)": box,
           "ingot, mu 0.1": mu(ingot, 0.1, "ingot, mu 0.1"),
           "wooden box, mu 0.2": mu(box, 0.2, "wooden box, mu 0.2"),
           "ingot, d = 0.65 L, mu 0.2": non_uniform}
    if quick:
        out = {k: out[k] for k in ("ingot (mu 0.6)", "ingot, mu 0.1",
                                   "ingot, d = 0.65 L, mu 0.2")}
    return out


from laydown_opt.planner.baselines import (  # noqa: E402
    lift_jerk, naive_plan, naive_slowed, topp_vertical)


_PROBS: dict = {}
FAILURES: list = []
WALL = {"ref": 120.0, "n_ref": 400}


def solve(task, n, label=""):
    """Solve on a cached problem; the reference N gets a longer Ipopt wall-time limit."""
    wall = WALL["ref"] if n >= WALL["n_ref"] else SolverOptions().max_wall_time
    key = (n, len(task.payload.scenarios()), wall)
    if key not in _PROBS:
        _PROBS[key] = LaydownProblem(SolverOptions(n_intervals=n, max_wall_time=wall),
                                     n_scenarios=key[1])
    t0 = time.perf_counter()
    plan = _PROBS[key].solve(task)
    plan.info["wall"] = time.perf_counter() - t0
    if not plan.success:
        FAILURES.append(f"{label or task.name} N={n} (max_wall_time {wall:g} s): "
                        f"{plan.status.value} after {plan.info['wall']:.1f} s, "
                        f"{plan.iterations} it: {plan.message}")
    return plan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 cases, N = 50, reference N = 200")
    ap.add_argument("--n", type=int, default=None, help="planner N for the main table (100)")
    ap.add_argument("--ns", default=None, help="N for the discretisation table (25,50,100,200)")
    ap.add_argument("--n-ref", type=int, default=None, help="reference N (400)")
    ap.add_argument("--big-jerk", type=float, default=1000.0,
                    help="max_jerk, m/s^3, of the jerk-lifted planner (1000)")
    ap.add_argument("--ref-wall", type=float, default=120.0,
                    help="Ipopt max_wall_time, s, at the reference N (120; default 10 elsewhere)")
    args = ap.parse_args(argv)
    n = args.n or (50 if args.quick else 100)
    ns = [int(s) for s in (args.ns or ("25,50" if args.quick else "25,50,100,200")).split(",")]
    n_ref = args.n_ref or (200 if args.quick else 400)
    WALL.update(ref=args.ref_wall, n_ref=n_ref)

    t_run = time.perf_counter()
    print(f"# plan_quality.py: N {n}, reference N {n_ref}, lifted max_jerk {args.big_jerk:g} "
          f"m/s^3; {versions()}")
    print(machine_report())
    print()
    rows, act_rows, naive_rows, disc_rows, checks = [], [], [], [], []
    for name, task in cases(args.quick).items():
        lb = lower_bound(task)
        plan = solve(task, n, name)
        free = solve(lift_jerk(task, args.big_jerk), n, name + ", jerk-free")
        free_ref = solve(lift_jerk(task, args.big_jerk), n_ref, name + ", jerk-free")
        topp = topp_vertical(task)
        nv = naive_plan(task)
        ns_ = naive_slowed(task)
        def d3(pl):
            return f"{pl.duration:.3f}" if pl.success else "FAILED"

        rows.append([name, d3(plan), f"{lb['duration']:.3f}",
                     f"{plan.duration / lb['duration']:.4f}", f"{topp['duration']:.3f}",
                     d3(free), d3(free_ref), f"{free.duration / topp['duration']:.4f}",
                     f"{free_ref.duration / topp['duration']:.4f}", f"{ns_['duration']:.2f}",
                     "yes" if plan.success and free.success and free_ref.success else "NO"])
        checks.append((name, plan, free, free_ref, topp, lb))
        act_rows.append([name, ", ".join(plan.active_constraints()) or "-",
                         ", ".join(free_ref.active_constraints()) or "-"])
        naive_rows.append([name, f"{nv['duration']:.3f}", "yes" if nv["feasible"] else "NO",
                           ", ".join(f"{k} {nv['worst'][k]:.3g}" for k in nv["violated"]) or "-",
                           f"{ns_['factor']:.3f}", f"{ns_['duration']:.2f}",
                           f"{ns_['duration'] / plan.duration:.2f}"])
        dur = {N: (plan if N == n else solve(task, N, name)) for N in sorted(set(ns + [n_ref]))}
        ref = dur[n_ref].duration if dur[n_ref].success else float("nan")

        def rel(N):
            if not dur[N].success:
                return "FAILED"
            if not np.isfinite(ref):
                return f"{dur[N].duration:.3f}"
            return f"{dur[N].duration:.3f} ({100 * (dur[N].duration / ref - 1):+.2f} %)"

        disc_rows.append([name] + [rel(N) for N in ns]
                         + [f"{ref:.3f}" if dur[n_ref].success else "FAILED"])
        print(f"  [{time.perf_counter() - t_run:6.0f} s] {name} done", file=sys.stderr)

    print(table(f"durations, s (planner at N = {n}; jerk-free = max_jerk {args.big_jerk:g} m/s^3 "
                "on both axes)",
                ["case", "planner", "(a) bound", "x bound", "(b) TOPP-RA", f"jerk-free N={n}",
                 f"jerk-free N={n_ref}", f"x TOPP N={n}", f"x TOPP N={n_ref}",
                 "(c) naive slowed", "ok"], rows,
                "(a) ruckig kinematic lower bound (hoist or trolley alone); (b) TOPP-RA on the "
                "fixed vertical-cable path with\nmotor v/a limits and slip/pivot/tension, no "
                "jerk limit: the jerk-free planner must not be slower (x TOPP <= 1 up to\n"
                "discretisation); (c) the naive vertical-cable plan slowed uniformly until "
                "feasible (table below)."))
    print(table("active constraints (plan.active_constraints())",
                ["case", f"planner N={n}", f"jerk-free N={n_ref}"], act_rows))
    print(table("naive plan: hoist at full v/a/j (ruckig), trolley keeping the cable vertical",
                ["case", "duration", "feasible", "violated (worst margin)", "slow-down",
                 "slowed duration", "x planner"], naive_rows,
                "margins: force families in m g, angles in rad, trolley limits as "
                "1 - max|value|/limit."))
    print(table(f"discretisation: duration at N (relative to N = {n_ref}), s",
                ["case"] + [f"N={N}" for N in ns] + [f"N={n_ref}"], disc_rows))
    # ---- the checks the issue asks for
    print("checks:")
    for name, plan, free, free_ref, topp, lb in checks:
        def yn(p, ok):
            return "FAILED" if not p.success else ("yes" if ok else "NO")

        ok_lb = plan.duration >= lb["duration"] * (1 - 1e-9)
        ok_topp = free_ref.duration <= topp["duration"] * (1 + 1e-6)
        ok_topp_n = free.duration <= topp["duration"] * (1 + 1e-6)
        mono = free.duration <= plan.duration * (1 + 1e-6)
        print(f"  {name}: planner >= bound: {yn(plan, ok_lb)}; jerk-free <= TOPP-RA: "
              f"N={n} {yn(free, ok_topp_n)}, N={n_ref} {yn(free_ref, ok_topp)}; "
              f"jerk-free <= jerk-limited at N={n}: {yn(free, mono)}")
    if FAILURES:
        print("planner failures:")
        for f in FAILURES:
            print("  " + f)
    print()
    print(machine_report())
    print(f"# total wall time {time.perf_counter() - t_run:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""What ``--objective smooth`` buys: duration against jerk and tension rate, per weight.

The smooth objective is ``T_f + w * E`` with ``E = int (j_x / J_x)^2 + (j_l / J_l)^2 dt``
(seconds; jerks scaled by their limits), ``w = SolverOptions.smooth_weight_user``.  Against
the time-optimal plan (``--objective time``) it may cost at most ``w * (E_time -
E_smooth)`` seconds (the time-optimal plan is a feasible point of the smooth problem); the
table prints that bound beside the measured cost.

For each case and weight: duration, its increase over the time-optimal plan and the bound,
peak |jerk| of each axis (m/s^3), E (s), peak |dT/dt| (kN/s, exact from the jerks, densely
sampled) and the median wall time of the repeats (s).  All rows come from the same run.

    python benchmarks/objective_smooth.py [--repeats 3] [--intervals 40]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from laydown_opt import load_task, plan_laydown
from laydown_opt.model.loads import tension_rate

ROOT = Path(__file__).resolve().parents[1]
CASES = ("ingot", "wooden_box")
WEIGHTS = (0.5, 2.0, 10.0)


def measures(plan) -> dict:
    """Duration, peak jerks, jerk integral E and peak |dT/dt| of a plan's exact motion."""
    lim = plan.task.limits
    h = np.diff(plan.t)
    E = float(np.sum(h * ((plan.x_jerk / lim.trolley.max_jerk) ** 2
                          + (plan.l_jerk / lim.hoist.max_jerk) ** 2)))
    tq = np.linspace(0.0, plan.duration, (len(plan.t) - 1) * 20 + 1)
    st = plan.state_at(tq)
    H = plan.task.crane.trolley_height
    td = tension_rate(plan.task.payload, H, st["x"], st["x_dot"], st["x_ddot"], st["l"],
                      st["l_dot"], st["l_ddot"], st["x_jerk"], st["l_jerk"])
    return {"duration": plan.duration, "jx": float(np.abs(plan.x_jerk).max()),
            "jl": float(np.abs(plan.l_jerk).max()), "E": E,
            "Tdot": float(np.abs(td).max())}


def run(case: str, repeats: int, n: int) -> list[dict]:
    task = load_task(ROOT / "examples" / f"{case}.toml")
    rows = []
    for w in (None, *WEIGHTS):
        walls, plan = [], None
        for _ in range(repeats):
            t0 = time.perf_counter()
            if w is None:
                plan = plan_laydown(task, n_intervals=n, max_wall_time=60.0)
            else:
                plan = plan_laydown(task, n_intervals=n, max_wall_time=60.0,
                                    objective="smooth", smooth_weight_user=w)
            walls.append(time.perf_counter() - t0)
        if not plan.success:
            rows.append({"case": case, "w": w, "failed": plan.message})
            continue
        rows.append({"case": case, "w": w, "wall": statistics.median(walls), **measures(plan)})
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--intervals", type=int, default=40)
    a = ap.parse_args(argv)
    print(f"N = {a.intervals}, median of {a.repeats} run(s); 'time' is --objective time")
    print(f"{'case':<11} {'objective':<13} {'duration s':>10} {'+s':>7} {'bound s':>8} "
          f"{'|jx| m/s3':>9} {'|jl| m/s3':>9} {'E s':>7} {'|dT/dt| kN/s':>12} {'wall s':>7}")
    for case in CASES:
        rows = run(case, a.repeats, a.intervals)
        base = rows[0]
        for r in rows:
            name = "time" if r["w"] is None else f"smooth {r['w']:g}"
            if "failed" in r:
                print(f"{case:<11} {name:<13} failed: {r['failed'][:60]}")
                continue
            extra = r["duration"] - base["duration"]
            bound = 0.0 if r["w"] is None else r["w"] * (base["E"] - r["E"])
            print(f"{case:<11} {name:<13} {r['duration']:>10.3f} {extra:>7.3f} {bound:>8.3f} "
                  f"{r['jx']:>9.3f} {r['jl']:>9.3f} {r['E']:>7.3f} {r['Tdot'] / 1e3:>12.3f} "
                  f"{r['wall']:>7.1f}")


if __name__ == "__main__":
    main()

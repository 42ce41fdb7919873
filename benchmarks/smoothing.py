"""Benchmark: ruckig smoothing and replay verification of planned lay-downs.

For each example task (and, with ``--random N``, the first N tasks of the planner
benchmark's seeded random set in ``benchmarks/tasks.py``) this plans the lay-down, turns
the plan into drive commands at 100 Hz and 1 kHz through ``make_verified_profile`` (smooth,
verify, re-plan with tightened margins if needed), and prints:

* the duration overhead of the exported profile over the plan (target <= 2 %),
* smoothing time and verification time (median of ``--repeat`` runs),
* the tracking error of the commands against the plan (m),
* how many smoothing/verification rounds were needed (1 = no re-plan),
* the worst margin of every constraint family (m g for forces, deg for angles) and the
  tightest drive-limit utilisation,
* the emergency-stop check: stretches from which a stop is unsafe, longest stop.

Run:  python benchmarks/smoothing.py [--random 10] [--repeat 3] [--rates 100,1000]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from laydown_opt.config import load_task  # noqa: E402
from laydown_opt.drive.smoothing import smooth  # noqa: E402
from laydown_opt.planner.solve import plan_laydown  # noqa: E402
from laydown_opt.release import make_verified_profile  # noqa: E402
from laydown_opt.verify import verify  # noqa: E402

FAMS = ("slip", "pivot", "tension", "side_pull", "stable")


def bench(task, rates, repeat):
    t0 = time.perf_counter()
    plan = plan_laydown(task)
    t_plan = time.perf_counter() - t0
    rows = []
    if not plan.success:
        return [{"task": task.name, "rate": r, "error": plan.message[:60]} for r in rates]
    for rate in rates:
        prof = make_verified_profile(plan, task, max_rounds=3,
                                     replan=lambda t: plan_laydown(t), control_rate_hz=rate)
        ts, tv = [], []
        for _ in range(repeat):  # timings on the final plan of the loop
            final_plan = plan if prof.info.get("rounds", 1) == 1 else None
            if final_plan is None:
                break
            a = time.perf_counter()
            p2 = smooth(final_plan, rate, task=task)
            b = time.perf_counter()
            verify(p2, task, attach=False)
            c = time.perf_counter()
            ts.append(b - a)
            tv.append(c - b)
        v = prof.verification
        worst = {k: v.worst[k].value for k in FAMS}
        util = max(1.0 - v.worst[k].value for k in v.worst if k.startswith(("trolley_",
                                                                            "hoist_")))
        err = prof.info["tracking_error"]
        rows.append({
            "task": task.name, "rate": rate, "plan_s": plan.duration, "plan_time": t_plan,
            "profile_s": prof.duration, "overhead": prof.info["duration_overhead"],
            "smooth_s": statistics.median(ts) if ts else prof.info["smoothing_time_s"],
            "verify_s": statistics.median(tv) if tv else v.info["elapsed_s"],
            "track_m": max(err["x_max_abs"], err["l_max_abs"]), "rounds": prof.info["rounds"],
            "verified": prof.verified, "worst": worst, "util": util,
            "unsafe": len(v.unsafe_stops),
            "unsafe_s": sum(u["t_end_s"] - u["t_start_s"] for u in v.unsafe_stops),
            "stop_max": v.info.get("max_stop_duration_s", float("nan")),
            "n_points": v.info["n_points"] + v.info.get("n_stop_points", 0),
        })
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=0, help="also N random tasks")
    ap.add_argument("--repeat", type=int, default=3, help="timing repetitions (median)")
    ap.add_argument("--rates", default="100,1000", help="control rates, Hz")
    args = ap.parse_args(argv)
    rates = [float(r) for r in args.rates.split(",")]
    tasks = [load_task(ROOT / "examples" / "ingot.toml")]
    box = ROOT / "examples" / "wooden_box.toml"
    if box.exists():
        tasks.append(load_task(box))
    if args.random:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from tasks import random_tasks  # the planner benchmark's seeded set

        for i, t in enumerate(random_tasks(args.random, seed=0)):
            tasks.append(t if t.name != "task" else _renamed(t, f"random{i:02d}"))
    rows = []
    for t in tasks:
        rows += bench(t, rates, args.repeat)

    hdr = (f"{'task':<11} {'rate':>5} {'plan s':>7} {'prof s':>7} {'ovh %':>6} "
           f"{'smooth s':>8} {'verify s':>8} {'track m':>8} {'rnds':>4} {'ok':>3} "
           + " ".join(f"{k:>9}" for k in ("slip mg", "pivot mg", "tens mg", "side deg",
                                           "stab deg"))
           + f" {'util':>6} {'unsafe stops':>13} {'stop s':>6}")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        if "error" in r:
            print(f"{r['task']:<11} {r['rate']:>5.0f}  plan failed: {r['error']}")
            continue
        w = r["worst"]
        vals = [w["slip"], w["pivot"], w["tension"], math.degrees(w["side_pull"]),
                math.degrees(w["stable"])]
        print(f"{r['task']:<11} {r['rate']:>5.0f} {r['plan_s']:>7.2f} {r['profile_s']:>7.2f} "
              f"{100 * r['overhead']:>6.3f} {r['smooth_s']:>8.3f} {r['verify_s']:>8.3f} "
              f"{r['track_m']:>8.1e} {r['rounds']:>4d} {'yes' if r['verified'] else 'NO':>3} "
              + " ".join(f"{v:>9.4f}" for v in vals)
              + f" {r['util']:>6.4f} {r['unsafe']:>3d} ({r['unsafe_s']:>5.1f} s) "
              f"{r['stop_max']:>6.2f}")
    ok = [r for r in rows if "error" not in r]
    if ok:
        print(f"\nmax overhead {100 * max(r['overhead'] for r in ok):.3f} % "
              f"(target <= 2 %); re-planned in {sum(r['rounds'] > 1 for r in ok)} of "
              f"{len(ok)} runs; verified {sum(r['verified'] for r in ok)} of {len(ok)}")
        try:
            load = ", ".join(f"{x:.1f}" for x in __import__("os").getloadavg())
            print(f"times are wall-clock medians; load average during the run: {load} "
                  f"on {__import__('os').cpu_count()} cores")
        except OSError:
            pass
        print("worst margins: forces in m g, angles in deg (>= 0 holds); util = highest "
              "|value| / limit of any drive quantity; unsafe stops = stretches of the profile "
              "from which an emergency stop (each drive on its own time-optimal ramp) breaks "
              "a constraint with the task margins, and their total length.")


def _renamed(task, name):
    import dataclasses

    return dataclasses.replace(task, name=name)


if __name__ == "__main__":
    main()

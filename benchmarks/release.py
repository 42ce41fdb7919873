"""Release-gate benchmark (issue 11): what `laydown-opt plan` releases, and what it refuses.

For the examples and a seeded random set of tasks biased to the hard cases (tall cranes with
long ropes, fast trolleys, low friction, heavy and light payloads), runs the whole pipeline
(:func:`laydown_opt.plan_and_export`: plan, smooth, rigid replay, stop check, compliant
execution at nominal and stress rope, Monte Carlo risk, tighten and re-plan) and prints one
row per task: released or not, the failing check, the duration cost against the plan
without the new constraints (``margins.tension_rate_delta = 0``, no stop family: the
planner as it was before issue 11; ``base_s``), the compliant slip of the released profile
at nominal and at the stress cases, the stop check (and how many samples fell back to the
independent stop), whether a round was planned stop-aware, the Monte Carlo bound, the
planning time of the first plan and the wall time of the whole pipeline.  A released profile
is then re-checked here from its CSV alone (the file an independent replay would read): the
compliant check at nominal and every stress case must pass, and the coordinated stop from
every sample, rebuilt from the CSV, must keep the rigid model's raw force constraints, or
the row says UNSAFE.  Rows are printed as they finish (``# row`` lines), so a run cut short
still reports what it did.

    python benchmarks/release.py                    # examples + 6 random tasks
    python benchmarks/release.py --n 50 --workers 2 # the full set
    python benchmarks/release.py --allow-unsafe-stops  # the opt-out (stops not required)
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from laydown_opt import load_task
from laydown_opt.config import G, task_from_dict
from laydown_opt.drive.profile import read_profile_csv
from laydown_opt.execution.check import execute_profile
from laydown_opt.execution.params import ExecutionParams
from laydown_opt.pipeline import plan_and_export
from laydown_opt.planner.options import SolverOptions

ROOT = Path(__file__).resolve().parents[1]


def hard_task(rng: np.random.Generator, i: int):
    """A random lay-down task of the kinds that slipped in issue 11 (drawn, not tuned)."""
    kind = ("tall", "fast", "lowmu", "heavy", "light")[i % 5]
    mass = float(np.exp(rng.uniform(np.log(200.0), np.log(20000.0))))
    if kind == "heavy":
        mass = float(rng.uniform(10000, 30000))
    if kind == "light":
        mass = float(rng.uniform(30, 300))
    L = float(rng.uniform(2.0, 14.0))
    H = L * float(rng.uniform(1.1, 1.4))
    if kind == "tall":
        H = L + float(rng.uniform(15.0, 35.0))
    mu = float(rng.uniform(0.12, 0.3) if kind == "lowmu" else rng.uniform(0.3, 0.7))
    vt = float(rng.uniform(0.6, 1.2) if kind == "fast" else rng.uniform(0.3, 0.6))
    data = {"payload": {"mass": mass, "length": L, "mu_static": mu,
                        "com_distance": L * float(rng.uniform(0.4, 0.6))},
            "crane": {"trolley_height": H},
            "limits": {"side_pull_deg": float(rng.uniform(5, 15)),
                       "trolley": {"max_velocity": vt,
                                   "max_acceleration": float(rng.uniform(0.2, 0.5)),
                                   "max_jerk": float(rng.uniform(0.4, 1.5))},
                       "hoist": {"max_velocity": float(rng.uniform(0.1, 0.5)),
                                 "max_acceleration": float(rng.uniform(0.15, 0.4)),
                                 "max_jerk": float(rng.uniform(0.3, 1.0))}},
            "laydown": {"phi_start_deg": float(rng.uniform(4, 8)), "phi_end_deg": 90.0}}
    return task_from_dict(data, name=f"{kind}{i:02d}")


def _stops_hold(d, task) -> bool:
    """The coordinated stop from every CSV sample keeps |F_i| <= mu F_j, F_j > 0, T > 0 on
    the rigid model (eqs. 11-16, no margins), at every cycle and between cycles."""
    from laydown_opt.drive.stops import replay_coordinated_stops

    return replay_coordinated_stops(d, task).safe


def run_one(args) -> dict:
    task, n_int, draws, stops, wall = args
    opts = SolverOptions(n_intervals=n_int, max_wall_time=wall)
    from laydown_opt.planner.solve import plan_laydown

    t0 = time.perf_counter()
    base = plan_laydown(task.with_margins(tension_rate_delta=0.0), opts)
    base_wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "out"
        res = plan_and_export(task, out, options=opts, figures=False, monte_carlo_draws=draws,
                              require_safe_stops=stops)
        wall = time.perf_counter() - t0
        row = {"name": task.name, "released": bool(res.success), "wall_s": wall,
               "stage": str(getattr(res.stage, "value", res.stage)),
               "plan_t_s": res.timings.get("plan", float("nan")),
               "base_plan_t_s": base_wall}
        if base.success:
            row["base_s"] = base.duration
        plan0 = res.plan
        prof = res.profile
        if plan0 is not None and plan0.has_trajectory:
            row["plan0_s"] = plan0.duration
        if prof is not None and prof.plan is not None:
            row["final_s"] = prof.plan.duration
            row["rounds"] = prof.rounds
            row["stop_aware"] = "yes" if prof.info.get("stop_aware") else ""
            if prof.verification is not None:
                row["fallbacks"] = prof.verification.info.get("stop_fallbacks", "")
        dec = res.release
        if dec is not None:
            f = dec.failed
            row["failed"] = f[0].name if f else ""
            row["cause"] = (f[0].cause or f[0].detail)[:60] if f else ""
            st = dec.get("stop_check")
            row["stops"] = st.result if st is not None else ""
            if dec.monte_carlo is not None:
                row["mc_ub_pct"] = 100 * dec.monte_carlo.upper_bound(task.release.risk_confidence)
                row["mc_fail"] = f"{dec.monte_carlo.n_failed}/{dec.monte_carlo.n}"
        else:
            row["failed"] = row["stage"]
            row["cause"] = res.message[:60]
        if res.success:  # re-check the released file at nominal and at every stress case
            p = read_profile_csv(out / "motor_profile.csv").to_profile(task)
            ea = ExecutionParams().resolved(task)["cable_ea"]
            slips, ok = [], True
            mg = task.payload.mass * G
            for over in ({}, {"cable_damping_ratio": 0.005}, {"cable_ea": 0.5 * ea},
                         {"rope_extra": 20.0}):
                m = execute_profile(p, task, **over).metrics
                slips.append(m["slip_distance_m"])
                ok &= (m["slip_distance_m"] < 1e-3 and not m["lifted"]
                       and m["min_tension_N"] > 0.0 * mg)
            row["slip_nom_mm"] = 1e3 * slips[0]
            row["slip_stress_mm"] = 1e3 * max(slips[1:])
            stops_ok = _stops_hold(read_profile_csv(out / "motor_profile.csv"), task)
            row["stops_recheck"] = "ok" if stops_ok else "UNSAFE"
            row["recheck"] = "ok" if ok and (stops_ok or not stops) else "UNSAFE"
    print("# row", row, flush=True)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=6, help="random tasks (default 6; 50 = full set)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--intervals", type=int, default=30)
    ap.add_argument("--draws", type=int, default=20, help="Monte Carlo draws per gate round")
    ap.add_argument("--workers", "--jobs", type=int, default=1,
                    help="worker processes (at most 2 on the shared machine)")
    ap.add_argument("--allow-unsafe-stops", action="store_true",
                    help="release.require_safe_stops = false (the opt-out)")
    ap.add_argument("--only", default="", help="comma-separated task names to run")
    ap.add_argument("--max-wall-time", type=float, default=60.0,
                    help="Ipopt wall-time limit per solve, s (solver.max_wall_time; default "
                         "60 so that a loaded machine measures the gate, not the load)")
    ap.add_argument("--from-rows", type=Path, default=None, metavar="LOG",
                    help="only print the table of the '# row' lines of an earlier run's "
                         "output (a run cut short)")
    a = ap.parse_args()
    t0 = time.perf_counter()
    if a.from_rows is not None:
        import ast

        rows = [ast.literal_eval(ln[len("# row "):]) for ln in
                a.from_rows.read_text().splitlines() if ln.startswith("# row ")]
        print_table(rows, t0)
        return
    rng = np.random.default_rng(a.seed)
    tasks = [load_task(ROOT / "examples" / f"{n}.toml") for n in ("ingot", "wooden_box")]
    tasks += [hard_task(rng, i) for i in range(a.n)]
    if a.only:
        keep = set(a.only.split(","))
        tasks = [t for t in tasks if t.name in keep]
    jobs = [(t, a.intervals, a.draws, not a.allow_unsafe_stops, a.max_wall_time)
            for t in tasks]
    if a.workers > 1:
        with ProcessPoolExecutor(a.workers) as ex:
            rows = list(ex.map(run_one, jobs))
    else:
        rows = [run_one(j) for j in jobs]
    print_table(rows, t0)


def print_table(rows: list, t0: float) -> None:
    cols = ["name", "released", "rounds", "base_s", "final_s", "cost_pct", "slip_nom_mm",
            "slip_stress_mm", "recheck", "stops", "stop_aware", "fallbacks", "mc_fail",
            "mc_ub_pct", "plan_t_s", "base_plan_t_s", "wall_s", "failed", "cause"]
    for r in rows:
        if "base_s" in r and "final_s" in r:
            r["cost_pct"] = 100 * (r["final_s"] / r["base_s"] - 1)

    def fmt(v):
        if isinstance(v, float):
            return "" if not math.isfinite(v) else f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
        return str(v)

    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(fmt(r.get(c, "")) for c in cols) + " |")
    rel = [r for r in rows if r["released"]]
    unsafe = [r for r in rel if r.get("recheck") != "ok"]
    costs = [r["cost_pct"] for r in rel if "cost_pct" in r]
    print(f"\nreleased {len(rel)} of {len(rows)}; released but failing the re-check: "
          f"{len(unsafe)}; median duration cost of the released "
          f"{np.median(costs) if costs else float('nan'):.2f} %; refused: "
          + ", ".join(sorted({r.get('failed', '') for r in rows if not r['released']}))
          + f"; stop check passed on {sum(r.get('stops') == 'passed' for r in rel)} of the "
          f"released; total wall {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()

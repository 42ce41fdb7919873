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
  :func:`laydown_opt.dynamics.evaluate` and :func:`laydown_opt.constraints.constraint_margins`
  and its trolley motion against the trolley limits; "naive, slowed" is the same profile
  uniformly slowed down (bisection on the time factor) until every check passes;
* the discretisation error: the duration at N = 25, 50, 100, 200 against N = 400.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np  # noqa: E402

from benchmarks._common import EXAMPLES, machine_report, table, versions  # noqa: E402
from laydown_opt import AxisLimits, LaydownProblem, Payload, SolverOptions, load_task, lower_bound
from laydown_opt.config import G  # noqa: E402
from laydown_opt.model.constraints import FAMILIES, constraint_margins  # noqa: E402
from laydown_opt.model.dynamics import evaluate, evaluate_angles  # noqa: E402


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


def lift_jerk(task, big: float):
    lim = task.limits
    return dc.replace(task, limits=dc.replace(
        lim, trolley=AxisLimits(lim.trolley.max_velocity, lim.trolley.max_acceleration, big,
                                name="trolley"),
        hoist=AxisLimits(lim.hoist.max_velocity, lim.hoist.max_acceleration, big, name="hoist")))


# ---------------------------------------------------------------- (b) TOPP-RA
def topp_vertical(task, n_grid: int = 2000) -> dict:
    """Time-optimal time-scaling (TOPP-RA) of the vertical-cable path, jerk unlimited."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    toppra.setup_logging("WARNING")
    L, H = task.payload.length, task.crane.trolley_height
    ps, pe = task.laydown.phi_start, task.laydown.phi_end
    if abs(task.laydown.theta_start) > 1e-12:
        raise ValueError("the vertical-cable path needs theta_start = 0")

    class VerticalCablePath(toppra.interpolator.AbstractGeometricPath):
        """q(phi) = (x, l, phi) with x = L sin phi, l = H - L cos phi (exact derivatives)."""

        def __call__(self, s, order=0):
            s = np.asarray(s, float)
            sn, cs = np.sin(s), np.cos(s)
            if order == 0:
                q = [L * sn, H - L * cs, s]
            elif order == 1:
                q = [L * cs, L * sn, np.ones_like(s)]
            elif order == 2:
                q = [-L * sn, L * cs, np.zeros_like(s)]
            else:
                raise ValueError(order)
            return np.stack(q, axis=-1)

        @property
        def dof(self):
            return 3

        @property
        def path_interval(self):
            return np.array([ps, pe])

    p, lim, mg = task.payload, task.limits, task.margins
    big = 1e6  # phi itself is not limited
    vlim = np.array([[-lim.trolley.max_velocity, lim.trolley.max_velocity],
                     [-lim.hoist.max_velocity, lim.hoist.max_velocity], [-big, big]])
    alim = np.array([[-lim.trolley.max_acceleration, lim.trolley.max_acceleration],
                     [-lim.hoist.max_acceleration, lim.hoist.max_acceleration], [-big, big]])
    weight = p.mass * G

    def inv_dyn(q, qd, qdd):  # (T, F_i, F_j) / (m g); affine in qdd, quadratic in qd
        ev = evaluate_angles(p, q[2], qd[2], qdd[2], 0.0)
        return np.array([float(ev["T"]), float(ev["F_i"]), float(ev["F_j"])]) / weight

    um = mg.friction_utilisation * p.mu_static
    F = np.array([[0.0, 1.0, -um], [0.0, -1.0, -um], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
    g = np.array([0.0, 0.0, -mg.min_pivot_force_fraction, -mg.min_tension_fraction])
    cons = [constraint.JointVelocityConstraint(vlim), constraint.JointAccelerationConstraint(alim),
            constraint.SecondOrderConstraint(inv_dyn, lambda q: F, lambda q: g, 3,
                                             discretization_scheme=constraint.DiscretizationType
                                             .Interpolation)]
    path = VerticalCablePath()
    grid = np.linspace(ps, pe, n_grid + 1)
    t0 = time.perf_counter()
    inst = algo.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel")
    inst.compute_parameterization(0.0, 0.0)
    sd = inst.problem_data.sd_vec
    dt = time.perf_counter() - t0
    if sd is None or not np.all(np.isfinite(sd)):
        return {"duration": float("nan"), "ok": False, "time": dt}
    ds = np.diff(grid)
    duration = float(np.sum(2 * ds / (sd[1:] + sd[:-1])))
    return {"duration": duration, "ok": True, "time": dt}


# ---------------------------------------------------------------- (c) naive plan
def _ruckig_profile(dist, v, a, j, n=6000):
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    otg, inp, traj = Ruckig(1), InputParameter(1), Trajectory(1)
    inp.current_position, inp.target_position = [0.0], [float(dist)]
    inp.current_velocity = inp.current_acceleration = [0.0]
    inp.target_velocity = inp.target_acceleration = [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
    if otg.calculate(inp, traj) not in (Result.Working, Result.Finished):
        raise RuntimeError("ruckig failed")
    T = traj.duration
    t = np.linspace(0.0, T, n + 1)
    pos, vel, acc = (np.array(z) for z in zip(*[[w[0] for w in traj.at_time(ti)] for ti in t]))
    return t, pos, vel, acc


def naive_plan(task, slow: float = 1.0, n: int = 6000) -> dict:
    """Vertical cable, hoist at its full (v, a, j) limits, time stretched by ``slow``.

    Returns the duration, feasibility and the worst margin of every check (force families
    in m g, angles in rad, trolley limits as 1 - |value| / limit).
    """
    L, H = task.payload.length, task.crane.trolley_height
    ps, pe = task.laydown.phi_start, task.laydown.phi_end
    l0, l1 = H - L * math.cos(ps), H - L * math.cos(pe)
    h = task.limits.hoist
    t, dl, v, a = _ruckig_profile(l1 - l0, h.max_velocity, h.max_acceleration, h.max_jerk, n)
    t, v, a = t * slow, v / slow, a / slow**2
    ll = l0 + dl
    u = H - ll
    x = np.sqrt(np.maximum(L**2 - u**2, 0.0))
    x_dot = u * v / x
    x_ddot = (u * a - v**2) / x - u * v * x_dot / x**2
    x_jerk = np.gradient(x_ddot, t)
    worst = {}
    for sc in task.payload.scenarios():
        ev = evaluate(sc, H, x, x_dot, x_ddot, ll, v, a)
        m = constraint_margins(task, ev, sc)
        for f in FAMILIES:
            worst[f] = min(worst.get(f, np.inf), float(np.min(m[f])))
    tl = task.limits.trolley
    worst["trolley_velocity"] = 1 - float(np.max(np.abs(x_dot))) / tl.max_velocity
    worst["trolley_acceleration"] = 1 - float(np.max(np.abs(x_ddot))) / tl.max_acceleration
    worst["trolley_jerk"] = 1 - float(np.max(np.abs(x_jerk))) / tl.max_jerk
    bad = [k for k, w in worst.items() if w < -1e-9]
    return {"duration": float(t[-1]), "feasible": not bad, "violated": bad, "worst": worst}


def naive_slowed(task, tol: float = 1e-3) -> dict:
    """Smallest uniform slow-down factor that makes the naive plan feasible (bisection)."""
    lo, hi = 1.0, 2.0
    while not naive_plan(task, hi, 3000)["feasible"]:
        lo, hi = hi, hi * 2
        if hi > 1e4:
            return {"duration": float("nan"), "factor": float("nan")}
    while hi - lo > tol * lo:
        mid = 0.5 * (lo + hi)
        if naive_plan(task, mid, 3000)["feasible"]:
            hi = mid
        else:
            lo = mid
    r = naive_plan(task, hi)
    if not r["feasible"]:  # the dense re-check at 6000 samples found a sliver; nudge
        hi *= 1 + 4 * tol
        r = naive_plan(task, hi)
    r["factor"] = hi
    return r


# ---------------------------------------------------------------- main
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

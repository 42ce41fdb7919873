"""Reference planners the optimiser is measured against (tests and benchmarks).

* :func:`topp_vertical`: TOPP-RA's time-optimal time-scaling of the fixed vertical-cable
  path (theta = 0: ``x = L sin phi``, ``l = H - L cos phi``) under the trolley and hoist
  velocity and acceleration limits and the slip, pivot and tension constraints (exact in
  ``(s_dot^2, s_ddot)`` on this path).  It cannot impose jerk limits, so it is compared
  with the jerk-lifted planner (:func:`lift_jerk`), which optimises over every path and
  must never be slower.  Needs the optional ``toppra`` package (test/bench extras).
* :func:`naive_plan`: the hoist pays out at its full jerk-limited limits while the trolley
  keeps the cable vertical; its forces are checked densely with
  :func:`laydown_opt.model.dynamics.evaluate` and the constraint margins.
  :func:`naive_slowed` slows it uniformly until every check passes.
"""

from __future__ import annotations

import dataclasses as dc
import math
import time

import numpy as np

from laydown_opt.config import G, AxisLimits
from laydown_opt.model.constraints import FAMILIES, constraint_margins
from laydown_opt.model.dynamics import evaluate, evaluate_angles

__all__ = ["lift_jerk", "topp_vertical", "naive_plan", "naive_slowed"]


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



"""The dense check: the exact piecewise-cubic motion evaluated between collocation points."""


from __future__ import annotations

import logging

import numpy as np

from laydown_opt.model.constraints import FAMILIES, constraint_margins
from laydown_opt.model.dynamics import evaluate
from laydown_opt.planner.options import SolverOptions
from laydown_opt.planner.plan import Plan

log = logging.getLogger(__name__)


def dense_evaluation(plan: Plan, per_interval: int = 12) -> tuple[np.ndarray, list]:
    """Evaluate the exact motion densely; returns (t, [(payload, ev, margins) per scenario])."""
    N = len(plan.t) - 1
    tq = np.linspace(0.0, plan.duration, N * per_interval + 1)
    st = plan.state_at(tq)
    task = plan.task
    out = []
    for sc in task.payload.scenarios():
        ev = evaluate(sc, task.crane.trolley_height, st["x"], st["x_dot"], st["x_ddot"],
                      st["l"], st["l_dot"], st["l_ddot"])
        out.append((sc, ev, constraint_margins(task, ev, sc)))
    return tq, out


def _dense_violations(plan: Plan, o: SolverOptions) -> dict:
    """Family -> violation (> dense_tol) of the dense check; also records worst margins."""
    try:
        tq, res = dense_evaluation(plan, o.dense_per_interval)
    except ValueError:  # an unreachable sample: tighten the stability margin
        return {"stable": 1e-3}
    viol, worst = {}, {}
    for _sc, ev, m in res:
        for f in FAMILIES:
            i = int(np.argmin(m[f]))
            if f not in worst or m[f][i] < worst[f][0]:
                worst[f] = (float(m[f][i]), float(tq[i]), float(ev["phi"][i]))
    # motor velocities (quadratic within an interval), relative to their limits
    st = plan.state_at(tq)
    for name, key, alim in (("trolley_velocity", "x_dot", plan.task.limits.trolley),
                            ("hoist_velocity", "l_dot", plan.task.limits.hoist)):
        r = 1.0 - np.abs(st[key]) / alim.max_velocity
        i = int(np.argmin(r))
        worst[name] = (float(r[i]), float(tq[i]), float(res[0][1]["phi"][i]))
    for f, (v, _, _) in worst.items():
        if v < -o.dense_tol:
            viol[f] = -v
    plan.worst_margin = worst
    return viol



"""Infeasibility diagnosis: which constraint family must be relaxed, by how much, where.

When Ipopt declares the lay-down NLP infeasible, the same NLP is re-solved with one
non-negative slack variable per constraint family (slip, pivot, tension, side pull,
stability) added to every row of that family and a large weight on the slacks
(an elastic, or "phase-1", formulation that is always feasible).  The families whose
slack stays positive are the ones that must be relaxed; the slack is the amount (m g
for forces, degrees for angles) and the phi where the relaxed margin is smallest is
where it binds.
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace

import numpy as np

from laydown_opt.config import LaydownTask
from laydown_opt.model.constraints import FAMILIES
from laydown_opt.planner.guess import scenario_text

log = logging.getLogger(__name__)

__all__ = ["diagnose_infeasibility", "elastic_solve"]

_UNITS = {"slip": "m g", "pivot": "m g", "tension": "m g", "side_pull": "deg", "stable": "deg",
          "tension_rate": "m g/s"}
_WHAT = {"slip": "the no-slip margin |F_i| <= {u:.3g} mu F_j",
         "pivot": "a pivot force of at least {fj:.3g} m g",
         "tension": "a tension of at least {t:.3g} m g",
         "side_pull": "a side pull of at most {sp:.3g} deg",
         "stable": "a cable angle at least {tm:.3g} deg below the payload angle",
         "tension_rate": "a tension rate of at most {dl:.3g} m g omega (dynamic load)"}


def elastic_solve(task: LaydownTask, options=None, n_intervals: int = 40):
    """Solve the slack-relaxed NLP; returns the Plan with ``info["slack"]`` per family."""
    from laydown_opt.planner.options import SolverOptions
    from laydown_opt.planner.problem import LaydownProblem

    o = replace(options or SolverOptions(), n_intervals=min(n_intervals,
                                                            (options or SolverOptions())
                                                            .n_intervals),
                coarse_intervals=0, max_dense_rounds=0)
    prob = LaydownProblem(o, n_scenarios=len(task.payload.scenarios()), elastic=True,
                          touchdown=task.laydown.touchdown_speed_max is not None)
    return prob.solve(task, check_first=False)


def _scenario_margins(task: LaydownTask, plan) -> list:
    """[(payload scenario, margins)] of the elastic plan's nodes, every scenario."""
    from laydown_opt.model.constraints import constraint_margins
    from laydown_opt.model.dynamics import evaluate

    if not plan.has_trajectory:
        return []
    out = []
    try:
        for sc in task.payload.scenarios():
            ev = evaluate(sc, task.crane.trolley_height, plan.x, plan.x_dot, plan.x_ddot,
                          plan.l, plan.l_dot, plan.l_ddot)
            out.append((sc, constraint_margins(task, ev, sc)))
    except ValueError:  # an unreachable node of the relaxed motion
        return []
    return out


def diagnose_infeasibility(task: LaydownTask, options=None, tol: float = 1e-5) -> str:
    """A sentence naming each constraint family that must be relaxed, by how much and where.

    Never raises: a failure of the diagnosis itself is reported in the sentence.
    """
    try:
        plan = elastic_solve(task, options)
    except Exception as exc:  # pragma: no cover - diagnosis must not mask the real failure
        log.exception("elastic diagnosis failed")
        return f"diagnosis failed: {exc}"
    slack = plan.info.get("slack")
    if not slack:
        return f"diagnosis inconclusive (elastic solve: {plan.info.get('ipopt_status')})"
    m = task.margins
    fmt = dict(u=m.friction_utilisation, fj=m.min_pivot_force_fraction,
               t=m.min_tension_fraction, sp=math.degrees(task.limits.side_pull),
               tm=math.degrees(task.laydown.theta_margin), dl=m.tension_rate_delta)
    parts = []
    per_scen = _scenario_margins(task, plan)
    for f in FAMILIES:
        s = slack.get(f, 0.0)
        if s <= tol:  # only the families that must be relaxed (they bind) are cited
            continue
        where = ""
        if per_scen and f in per_scen[0][1]:
            # the scenario (mu, centre of mass) and the phi where the relaxed margin is least
            k, i = min(((k, int(np.argmin(m[f]))) for k, (_sc, m) in enumerate(per_scen)),
                       key=lambda ki: per_scen[ki[0]][1][f][ki[1]])
            where = (f" near phi = {math.degrees(plan.phi[i]):.1f} deg"
                     + scenario_text(task, per_scen[k][0]))
        amount = math.degrees(s) if _UNITS[f] == "deg" else s
        sentence = f"{_WHAT[f].format(**fmt)} is impossible{where}"
        if f == "tension":
            sentence += f"; at most {m.min_tension_fraction - s:.3g} m g can be reached there"
        elif f == "pivot":
            sentence += (f"; at most {m.min_pivot_force_fraction - s:.3g} m g can be reached "
                         "there")
        else:
            sentence += f"; it must be relaxed by {amount:.3g} {_UNITS[f]}"
        parts.append(sentence)
    if not parts:
        return ("the slack-relaxed problem needs no relaxation: the failure is numerical; "
                "try more intervals, a different objective or a looser tolerance")
    return "; ".join(parts)

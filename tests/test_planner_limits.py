"""Planner-side crane limits of a lift plan (issue 14): trolley travel, drum, touch-down.

Every limit is checked here on the plan's exact piecewise-cubic motion, densely, from its
own definition (x within the travel, l within the drum, the top end's speed L |phi_dot|
within the 5 cm band of its end height), not from the planner's margins; and a limit that
binds can only lengthen the time-optimal lay-down.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from laydown_opt import PlanStatus, SolverOptions, load_task, plan_laydown
from laydown_opt.config import G, task_from_dict
from laydown_opt.model.dynamics import evaluate
from laydown_opt.planner.guess import precheck

OPTS = SolverOptions(n_intervals=40, max_wall_time=60.0)  # a loaded 2-core machine
BAND = 0.05  # m, the touch-down band of docs/liftplan.md


def _task(crane=None, laydown=None):
    d = load_task("examples/ingot.toml").to_dict()
    d["crane"].update(crane or {})
    d["laydown"].update(laydown or {})
    return task_from_dict(d)


def _dense(plan, per=40):
    tq = np.linspace(0.0, plan.duration, (len(plan.t) - 1) * per + 1)
    st = plan.state_at(tq)
    task = plan.task
    ev = evaluate(task.payload, task.crane.trolley_height, st["x"], st["x_dot"], st["x_ddot"],
                  st["l"], st["l_dot"], st["l_ddot"])
    L = task.payload.length
    band = L * (np.cos(ev["phi"]) - math.cos(task.laydown.phi_end)) <= BAND
    return st["x"], st["l"], np.where(band, L * np.abs(ev["phi_dot"]), 0.0)


@pytest.fixture(scope="module")
def free_plan():
    plan = plan_laydown(_task(), OPTS)
    assert plan.success, plan.message
    return plan


def test_trolley_travel_is_kept_and_costs_time(free_plan):
    x_free, _, _ = _dense(free_plan)
    hi = 9.5
    assert x_free.max() > hi + 0.3  # the unconstrained optimum goes to x = L = 10 m
    plan = plan_laydown(_task(crane={"trolley_travel": [-1.0, hi]}), OPTS)
    assert plan.success, plan.message
    x, _, _ = _dense(plan)
    assert x.max() <= hi and x.min() >= -1.0
    assert plan.duration >= free_plan.duration * (1 - 5e-3)  # local optima: see below
    # the end geometry that the limit forces: at phi = 90 deg the trolley at x <= 9.5 m
    # needs the cable leaning back, tan(theta) = (x - L) / H
    H, L = 12.0, 10.0
    assert math.tan(plan.theta[-1]) <= (hi - L) / H + 1e-9
    assert "trolley_travel" in plan.active_constraints()
    assert plan.worst_margin["trolley_travel"][0] >= 0.0


def test_infeasible_travel_is_refused_naming_the_key():
    plan = plan_laydown(_task(crane={"trolley_travel": [-1.0, 7.0]}), OPTS)
    assert plan.status is PlanStatus.PRECHECK_INFEASIBLE
    assert "crane.trolley_travel = [-1, 7] m" in plan.message
    # the geometry: even leaning back by the 10 deg side pull, somewhere on the way the
    # trolley must be beyond 7 m (x = L sin phi - (H - L cos phi) tan 10 deg)
    phi = np.radians(np.linspace(5, 90, 2001))
    need = 10 * np.sin(phi) - (12 - 10 * np.cos(phi)) * math.tan(math.radians(10))
    assert need.max() > 7.0
    assert "needs x >=" in plan.message


def test_drum_and_travel_together_are_refused_naming_the_drum():
    # x <= 9.5 m at phi = 90 deg needs l >= H / cos(atan(0.5 / H)) = 12.0104 m of cable
    need = 12.0 / math.cos(math.atan(0.5 / 12.0))
    plan = plan_laydown(_task(crane={"trolley_travel": [-1.0, 9.5],
                                     "max_rope_out": 12.005}), OPTS)
    assert plan.status is PlanStatus.PRECHECK_INFEASIBLE
    assert "crane.max_rope_out = 12.005 m" in plan.message
    assert f"l = {need:.3f} m" in plan.message


@pytest.fixture(scope="module")
def touchdown_plan():
    plan = plan_laydown(_task(laydown={"touchdown_speed_max": 0.1}), OPTS)
    assert plan.success, plan.message
    return plan


@pytest.mark.slow  # 2 min on a loaded 2-core machine: fallback starts, tightening rounds
def test_touchdown_speed_is_kept_and_costs_time(free_plan, touchdown_plan):
    _, _, v_free = _dense(free_plan)
    assert v_free.max() > 0.12  # the time-optimal plan comes down its last 5 cm faster
    _, _, v = _dense(touchdown_plan)
    assert v.max() <= 0.1 * (1 + 1e-3)
    # a binding limit cannot shorten the optimum; both are local optima of N = 40 NLPs
    # (within 0.5 % of independent optima, docs/benchmarks.md), hence the tolerance
    assert touchdown_plan.duration >= free_plan.duration * (1 - 5e-3)
    # reported with its margin (m/s); a local optimum may meet the cap without riding it
    assert touchdown_plan.worst_margin["touchdown_speed"][0] >= -1e-6


def test_absent_keys_add_nothing_to_the_problem():
    from laydown_opt import LaydownProblem

    task = _task()
    prob = LaydownProblem(OPTS)
    assert "touchdown_speed" not in prob._built.g_names
    lbx, ubx = prob._limit_bounds(task, {})
    assert lbx is prob._built.lbx and ubx is prob._built.ubx
    with pytest.raises(ValueError, match="touchdown"):
        prob.solve(_task(laydown={"touchdown_speed_max": 0.1}))


# ----------------------------------------------------------------- infeasibility messages
def _robust(**laydown):
    d = load_task("examples/ingot.toml").to_dict()
    d["payload"]["mu_static"] = [0.05, 0.6]
    d["laydown"].update(laydown)
    return task_from_dict(d)


def test_slip_infeasible_robust_start_names_the_mu_and_the_unit():
    # a cable leaning 2 deg at the start: F_i = -T sin(theta) != 0; at rest the slip
    # margin 0.8 mu F_j - |F_i| is negative for mu = 0.05 and positive for mu = 0.6
    from laydown_opt.model.dynamics import static_forces

    task = _robust(theta_start_deg=2)
    lo, hi = task.payload.scenarios()
    margin = {}
    for sc in (lo, hi):
        f = static_forces(sc, np.array(task.laydown.phi_start), np.array(math.radians(2)))
        margin[sc.mu_static] = (0.8 * sc.mu_static * f["F_j"] - abs(f["F_i"])) / (
            sc.mass * G)
    assert margin[0.05] < 0 < margin[0.6]
    ok, msg, _ = precheck(task)  # what plan_laydown returns as the message, without the NLP
    assert not ok
    assert "slip" in msg and "mu_static = 0.05" in msg and "mu_static = 0.6" not in msg
    assert f"(margin {float(margin[0.05]):.3g} m g)" in msg


def test_side_pull_infeasible_message_cites_what_binds():
    # at phi = 90 deg T = m g (d/L) / cos(theta): with the centre of mass at 2 m the most a
    # 10 deg side pull gives is 0.2 / cos(10 deg) = 0.203 m g < 0.3 m g
    d = load_task("examples/ingot.toml").to_dict()
    d["payload"]["com_distance"] = [2.0, 8.0]
    d["payload"]["inertia_about_pivot"] = 8400.0 * (8.0**2 + 10.0**2 / 12)
    d["margins"]["min_tension_fraction"] = 0.3
    ok, msg, _ = precheck(task_from_dict(d))
    assert not ok
    assert "limits.side_pull_deg = 10 deg" in msg and "com_distance = 2 m" in msg
    assert f"at most {0.2 / math.cos(math.radians(10)):.3g} m g" in msg
    assert "stable branch" not in msg  # theta = -10 deg is far from theta <= phi - margin
    # and with the travel: the side pull and crane.trolley_travel together, both named
    d = load_task("examples/ingot.toml").to_dict()
    d["limits"]["side_pull_deg"] = 2
    d["crane"]["trolley_travel"] = [-1.0, 9.5]
    plan = plan_laydown(task_from_dict(d), OPTS)
    assert plan.status is PlanStatus.PRECHECK_INFEASIBLE
    assert "side pull 2 deg" in plan.message
    assert "crane.trolley_travel = [-1, 9.5] m" in plan.message


def test_a_limit_that_does_not_bind_is_not_cited():
    # at phi = 90 deg the pivot force is m g (1 - d/L) = 0.5 m g whatever the cable angle
    d = load_task("examples/ingot.toml").to_dict()
    d["margins"]["min_pivot_force_fraction"] = 0.9
    ok, msg, _ = precheck(task_from_dict(d))
    assert not ok and "pivot force of at least 0.9 m g is impossible" in msg
    assert "at most 0.5 m g" in msg and "side pull" not in msg and "stable" not in msg

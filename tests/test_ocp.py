"""Planner tests: optimality and feasibility conditions that can be checked independently."""

import dataclasses as dc
import math

import numpy as np
import pytest

from laydown_opt import (
    AxisLimits,
    LaydownProblem,
    Payload,
    PlanStatus,
    SolverOptions,
    load_task,
    lower_bound,
    plan_laydown,
)
from laydown_opt.config import G
from laydown_opt.model.dynamics import evaluate

OPTS = SolverOptions(n_intervals=40)


@pytest.fixture(scope="module")
def ingot():
    return load_task("examples/ingot.toml")


@pytest.fixture(scope="module")
def ingot_plan(ingot):
    return plan_laydown(ingot, OPTS)


def with_payload(task, **kw):
    return dc.replace(task, payload=dc.replace(task.payload, **kw))


def dense_check(plan, per_interval=40):
    """Independent dense replay of the plan's exact cubic motion: returns worst margins.

    Written here from the constraint definitions of the issue (not constraints.py).
    """
    task = plan.task
    tq = np.linspace(0, plan.duration, (len(plan.t) - 1) * per_interval + 1)
    st = plan.state_at(tq)
    worst = {}
    for sc in task.payload.scenarios():
        ev = evaluate(sc, task.crane.trolley_height, st["x"], st["x_dot"], st["x_ddot"],
                      st["l"], st["l_dot"], st["l_ddot"])
        mg = sc.mass * G
        m = task.margins
        vals = {
            "slip": m.friction_utilisation * sc.mu_static * ev["F_j"] - np.abs(ev["F_i"]),
            "pivot": ev["F_j"] - m.min_pivot_force_fraction * mg,
            "tension": ev["T"] - m.min_tension_fraction * mg,
            "side_pull": task.limits.side_pull - np.abs(ev["theta"]),
            "stable": ev["phi"] - ev["theta"],
        }
        for k, v in vals.items():
            worst[k] = min(worst.get(k, np.inf), float(v.min()))
    lim = task.limits
    for ax, al in (("x", lim.trolley), ("l", lim.hoist)):
        worst[f"{ax}_vel"] = al.max_velocity - np.abs(st[f"{ax}_dot"]).max()
        worst[f"{ax}_acc"] = al.max_acceleration - np.abs(st[f"{ax}_ddot"]).max()
        worst[f"{ax}_jerk"] = al.max_jerk - np.abs(st[f"{ax}_jerk"]).max()
    return worst, st, ev


def test_ingot_plan_satisfies_every_constraint_densely(ingot_plan):
    plan = ingot_plan
    assert plan.success, plan.message
    assert plan.status is PlanStatus.CONVERGED
    worst, st, ev = dense_check(plan)
    for k, v in worst.items():
        assert v >= -1e-9, (k, v)
    task = plan.task
    # boundary states: start at rest at phi_start with a vertical cable, end at rest at phi_end
    assert ev["phi"][0] == pytest.approx(task.laydown.phi_start, abs=1e-9)
    assert ev["theta"][0] == pytest.approx(0.0, abs=1e-9)
    assert ev["phi"][-1] == pytest.approx(task.laydown.phi_end, abs=1e-6)
    for k in ("x_dot", "x_ddot", "l_dot", "l_ddot"):
        assert abs(st[k][0]) < 1e-9 and abs(st[k][-1]) < 1e-6, k
    # the payload actually rotates 85 deg and the hoist pays out
    assert plan.l[-1] - plan.l[0] > 9.0


def test_duration_not_below_kinematic_lower_bound(ingot_plan):
    lb = lower_bound(ingot_plan.task)
    # closed form check of the bound's input: hoist pays out from H - L cos 5deg to H
    assert lb["l_start"] == pytest.approx(12 - 10 * math.cos(math.radians(5)))
    assert lb["l_end_min"] == pytest.approx(12.0)
    assert ingot_plan.duration >= lb["duration"] * (1 - 1e-9)
    # the hoist alone needs at least distance / v_max plus the ramp: a sanity bracket
    assert lb["hoist"] > (12 - lb["l_start"]) / 0.3


def test_duration_equals_lower_bound_when_other_constraints_are_slack(ingot):
    # a slow hoist and a fast trolley: only the hoist can fix the time
    lim = dc.replace(ingot.limits, trolley=AxisLimits(3.0, 3.0, 10.0, name="trolley"),
                     hoist=AxisLimits(0.1, 0.05, 0.05, name="hoist"))
    task = dc.replace(ingot, limits=lim)
    plan = plan_laydown(task, SolverOptions(n_intervals=60))
    assert plan.success, plan.message
    worst, _, _ = dense_check(plan)
    # check that the force and trolley constraints are really slack
    assert worst["slip"] > 0.05 * task.payload.mass * G
    assert worst["pivot"] > 0.05 * task.payload.mass * G
    assert worst["x_vel"] > 1.0
    lb = lower_bound(task)["duration"]
    assert lb <= plan.duration <= lb * 1.02  # discretisation error of N = 60 intervals


@pytest.mark.parametrize("margins, family, reach", [
    ({"min_tension_fraction": 0.6}, "tension", "0.508"),
    ({"min_pivot_force_fraction": 0.95}, "pivot", "0.5 m g"),
])
def test_infeasible_request_names_the_constraint(ingot, margins, family, reach):
    plan = plan_laydown(ingot.with_margins(**margins), OPTS)
    assert not plan.success
    assert plan.status is PlanStatus.PRECHECK_INFEASIBLE
    assert family in plan.message and reach in plan.message
    assert "phi = 90.0 deg" in plan.message


def test_slow_but_feasible_vertical_cable_task_succeeds(ingot):
    task = dc.replace(with_payload(ingot, mu_static=0.02),
                      limits=dc.replace(ingot.limits, side_pull=math.radians(1.0)))
    plan = plan_laydown(task, OPTS)
    assert plan.success, plan.message
    worst, _, ev = dense_check(plan)
    assert min(worst.values()) >= -1e-9
    assert np.abs(ev["theta"]).max() <= math.radians(1.0)


def test_low_friction_makes_no_slip_active(ingot):
    task = with_payload(ingot, mu_static=0.1)
    plan = plan_laydown(task, OPTS)
    assert plan.success, plan.message
    worst, _, ev = dense_check(plan)
    assert worst["slip"] >= -1e-9
    # the slip constraint binds: utilisation reaches the allowed 0.8 somewhere
    util = np.abs(ev["F_i"]) / (task.payload.mu_static * ev["F_j"])
    assert util.max() == pytest.approx(task.margins.friction_utilisation, abs=0.01)
    assert plan.active["slip"].any()


def test_non_uniform_payload_plan_is_feasible(ingot):
    d = 3.5
    payload = Payload(8400.0, 10.0, 0.3, com_distance=d,
                      inertia_about_pivot=8400.0 * (d**2 + 100.0 / 12.0))
    plan = plan_laydown(dc.replace(ingot, payload=payload), OPTS)
    assert plan.success, plan.message
    worst, _, _ = dense_check(plan)
    assert min(worst.values()) >= -1e-9


def test_warm_resolve_equals_cold_solve(ingot):
    prob = LaydownProblem(OPTS)
    p1 = prob.solve(ingot)
    changed = dc.replace(ingot, limits=dc.replace(
        ingot.limits, hoist=AxisLimits(0.25, 0.3, 0.5, name="hoist")))
    warm = prob.solve(changed, warm_start=p1)
    cold = LaydownProblem(OPTS).solve(changed)
    assert warm.success and cold.success
    assert warm.duration == pytest.approx(cold.duration, rel=1e-4)
    assert warm.duration > p1.duration  # a slower hoist cannot give a faster plan
    np.testing.assert_allclose(warm.l, cold.l, atol=1e-3 * ingot.payload.length)


def test_robust_plan_satisfies_every_corner(ingot):
    payload = Payload(8400.0, 10.0, 0.2, mu_static_range=(0.2, 0.4), com_distance=5.0,
                      com_distance_range=(4.5, 5.5))
    task = dc.replace(ingot, payload=payload)
    assert len(payload.scenarios()) == 4
    plan = plan_laydown(task, OPTS)
    assert plan.success, plan.message
    worst, _, _ = dense_check(plan)  # dense_check loops over every corner scenario
    assert min(worst.values()) >= -1e-9
    nominal = plan_laydown(with_payload(ingot, mu_static=0.2), OPTS)
    assert plan.duration >= nominal.duration - 1e-3


def test_max_margin_objective_is_more_forgiving(ingot, ingot_plan):
    T = ingot_plan.duration * 1.25
    plan = plan_laydown(ingot, OPTS, objective="max_margin", duration=T)
    assert plan.success, plan.message
    assert plan.duration == pytest.approx(T)
    mg = ingot.payload.mass * G

    def min_force_margin(p):
        w, _, _ = dense_check(p)
        return min(w["slip"], w["pivot"], w["tension"]) / mg

    assert min_force_margin(plan) > min_force_margin(ingot_plan) + 0.01


def test_bad_solver_options_are_rejected():
    with pytest.raises(ValueError, match="n_intervals"):
        SolverOptions(n_intervals=2)
    with pytest.raises(ValueError, match="scheme"):
        SolverOptions(scheme="euler")
    with pytest.raises(ValueError, match="objective"):
        LaydownProblem(OPTS, objective="fastest")

"""ruckig smoothing: limits sample by sample, tracking, pre-positioning and emergency stops."""

import math

import numpy as np
import pytest

from laydown_opt.drive.smoothing import preposition, smooth
from laydown_opt.drive.stops import SmoothingError, stop_moves, stop_trajectory

RTOL = 1e-9


def assert_limits(prof, limits):
    """Velocity, acceleration and (acceleration difference per cycle) jerk at every sample."""
    dt = np.diff(prof.t)
    for axis, v, a in (("trolley", prof.x_dot, prof.x_ddot), ("hoist", prof.l_dot, prof.l_ddot)):
        lim = getattr(limits, axis)
        assert np.max(np.abs(v)) <= lim.max_velocity * (1 + RTOL), axis
        assert np.max(np.abs(a)) <= lim.max_acceleration * (1 + RTOL), axis
        assert np.max(np.abs(np.diff(a)) / dt) <= lim.max_jerk * (1 + RTOL), axis
        # the velocity increments stay inside what the acceleration limit allows
        assert np.max(np.abs(np.diff(v)) / dt) <= lim.max_acceleration * (1 + RTOL), axis
    np.testing.assert_allclose(dt, 1.0 / prof.control_rate_hz, rtol=1e-9)


@pytest.mark.parametrize("plan_name", ["qs_plan", "lim_plan", "ingot_plan"])
@pytest.mark.parametrize("rate", [100.0, 250.0])
def test_every_limit_holds_sample_by_sample_and_plan_is_tracked(request, ingot_task,
                                                                plan_name, rate):
    plan = request.getfixturevalue(plan_name)
    prof = smooth(plan, rate)
    assert_limits(prof, ingot_task.limits)
    info = prof.info
    assert info["duration_overhead"] <= 0.02
    assert info["fallbacks"] == 0
    err = info["tracking_error"]
    assert err["x_max_abs"] < 1e-5 and err["l_max_abs"] < 1e-5, err
    # starts at the plan's start, ends at rest exactly at the plan's end
    assert prof.t[0] == 0.0
    assert (prof.x[0], prof.l[0]) == pytest.approx((plan.x[0], plan.l[0]), abs=1e-12)
    assert (prof.x[-1], prof.l[-1]) == pytest.approx((plan.x[-1], plan.l[-1]), abs=1e-12)
    assert prof.x_dot[-1] == prof.l_dot[-1] == prof.x_ddot[-1] == prof.l_ddot[-1] == 0.0


def test_targets_on_the_limits_are_handled(lim_plan, ingot_task):
    """The limit plan rides the hoist velocity and acceleration limits exactly."""
    hl = ingot_task.limits.hoist
    assert np.max(np.abs(lim_plan.l_dot)) == pytest.approx(hl.max_velocity, rel=1e-12)
    assert np.max(np.abs(lim_plan.l_ddot)) == pytest.approx(hl.max_acceleration, rel=1e-12)
    prof = smooth(lim_plan, 100.0)
    assert np.max(np.abs(prof.l_dot)) > 0.995 * hl.max_velocity
    assert_limits(prof, ingot_task.limits)
    # without the time dilation ruckig is asked for targets exactly on the jerk limit: the
    # commands stay within every limit but drift, so smooth() dilates the time base
    prof0 = smooth(lim_plan, 100.0, time_scale=1.0)
    assert_limits(prof0, ingot_task.limits)
    (s0, drift0), (s1, drift1) = prof0.info["time_scales_tried"]
    assert s0 == 1.0 and drift0 > 1e-2 and s1 > 1.0 and drift1 < 1e-5
    assert prof0.info["duration_overhead"] <= 0.02


def test_synchronised_time_mode_and_options(qs_plan, ingot_task):
    prof = smooth(qs_plan, 100.0, synchronization="time")
    assert_limits(prof, ingot_task.limits)
    assert prof.info["tracking_error"]["x_max_abs"] < 1e-5
    with pytest.raises(ValueError, match="synchronization"):
        smooth(qs_plan, 100.0, synchronization="phase")
    with pytest.raises(ValueError, match="time_scale"):
        smooth(qs_plan, 100.0, time_scale=0.9)
    with pytest.raises(ValueError, match="lookahead"):
        smooth(qs_plan, 100.0, lookahead=0.001)


def test_control_rate_defaults_to_the_task(qs_plan):
    prof = smooth(qs_plan)
    assert prof.control_rate_hz == qs_plan.task.output.control_rate_hz == 100.0


def test_plan_without_trajectory_is_refused(ingot_task):
    from laydown_opt.planner.plan import Plan, PlanStatus

    bad = Plan(task=ingot_task, success=False, status=PlanStatus.INFEASIBLE, message="nope")
    with pytest.raises(SmoothingError, match="no trajectory"):
        smooth(bad)


def test_preposition_starts_at_given_state_and_ends_at_plan_start(qs_plan, ingot_task):
    cur = {"x": qs_plan.x[0] - 1.5, "l": qs_plan.l[0] + 0.4, "x_dot": 0.1, "l_dot": -0.05,
           "x_ddot": 0.02}
    pre = preposition(cur, qs_plan)
    assert pre.kind == "preposition"
    assert pre.t[-1] == 0.0 and pre.t[0] < 0
    assert (pre.x[0], pre.l[0], pre.x_dot[0], pre.l_dot[0], pre.x_ddot[0], pre.l_ddot[0]) == \
        pytest.approx((cur["x"], cur["l"], 0.1, -0.05, 0.02, 0.0), abs=1e-12)
    assert (pre.x[-1], pre.l[-1]) == pytest.approx((qs_plan.x[0], qs_plan.l[0]), abs=1e-9)
    assert pre.x_dot[-1] == pre.l_dot[-1] == pre.x_ddot[-1] == pre.l_ddot[-1] == 0.0
    assert_limits(pre, ingot_task.limits)
    # time-optimal: a jerk-limited trolley move of 1.5 m from rest needs at least
    # d / v_max + v_max / a_max + a_max / j_max when it reaches cruise
    lt = ingot_task.limits.trolley
    t_rest = 1.5 / lt.max_velocity + lt.max_velocity / lt.max_acceleration + \
        lt.max_acceleration / lt.max_jerk
    assert -pre.t[0] <= t_rest + 0.02  # it starts moving the right way, so it is faster
    # attached through smooth(): a separate segment
    prof = smooth(qs_plan, current_state=cur)
    assert prof.preposition is not None and prof.preposition.t[-1] == 0.0


def test_preposition_rejects_a_state_beyond_the_limits(qs_plan):
    with pytest.raises(ValueError, match="hoist velocity .* exceeds limits.hoist.max_velocity"):
        preposition({"x": 1.0, "l": 2.0, "l_dot": 0.5}, qs_plan)
    with pytest.raises(ValueError, match="needs key 'l'"):
        preposition({"x": 1.0}, qs_plan)


def _stop_time(v0, lim):
    """Closed-form time-optimal stop from velocity v0 at zero acceleration."""
    v0 = abs(v0)
    if v0 >= lim.max_acceleration**2 / lim.max_jerk:
        return v0 / lim.max_acceleration + lim.max_acceleration / lim.max_jerk
    return 2.0 * math.sqrt(v0 / lim.max_jerk)


@pytest.mark.parametrize("v0", [0.02, 0.1, 0.3])
def test_stop_is_time_optimal_and_ends_at_rest(ingot_task, v0):
    lim = ingot_task.limits
    st = {"x": 2.0, "l": 3.0, "x_dot": v0, "l_dot": -v0 * 0.9, "x_ddot": 0.0, "l_ddot": 0.0}
    stop = stop_trajectory(st, lim)
    t_x = _stop_time(v0, lim.trolley)
    t_l = _stop_time(0.9 * v0, lim.hoist)
    assert stop.duration == pytest.approx(max(t_x, t_l), rel=1e-9)
    ax_dur = stop.batch.axis_duration[0]
    assert ax_dur == pytest.approx([t_x, t_l], rel=1e-9)
    s = stop.sample(0.001)
    assert (s["x"][0], s["l"][0], s["x_dot"][0], s["l_dot"][0]) == \
        pytest.approx((2.0, 3.0, v0, -0.9 * v0), abs=1e-12)
    for k in ("x_dot", "l_dot", "x_ddot", "l_ddot"):
        assert abs(s[k][-1]) < 1e-9, k
    # limits along the stop, and both axes keep moving the same way until they stop
    assert np.max(np.abs(s["x_ddot"])) <= lim.trolley.max_acceleration * (1 + RTOL)
    assert np.max(np.abs(np.diff(s["x_ddot"]))) / 0.001 <= lim.trolley.max_jerk * (1 + 1e-6)
    assert np.all(s["x_dot"] >= -1e-12) and np.all(s["l_dot"] <= 1e-12)
    # travelled distance = integral of the velocity
    dist = np.trapezoid(s["x_dot"], s["t"])
    assert s["x"][-1] - 2.0 == pytest.approx(dist, abs=1e-6)


def test_stop_from_acceleration_state_and_time_synchronised(ingot_task):
    lim = ingot_task.limits
    st = {"x": 2.0, "l": 3.0, "x_dot": 0.2, "l_dot": 0.05, "x_ddot": 0.25, "l_ddot": -0.1}
    for sync in ("none", "time"):
        stop = stop_trajectory(st, lim, synchronization=sync)
        end = stop.state_at(stop.duration)
        for k in ("x_dot", "l_dot", "x_ddot", "l_ddot"):
            assert abs(end[k][0]) < 1e-9, (sync, k)
        beg = stop.state_at(0.0)
        assert beg["x_ddot"][0] == pytest.approx(0.25) and beg["l_dot"][0] == pytest.approx(0.05)
    ts = stop_trajectory(st, lim, synchronization="time").batch.axis_duration[0]
    assert ts[0] == pytest.approx(ts[1], rel=1e-9)


def test_batch_stops_match_single_stops(ingot_task):
    rng = np.random.default_rng(3)
    n = 50
    p = rng.uniform(1, 5, (n, 2))
    v = rng.uniform(-0.28, 0.28, (n, 2))
    a = rng.uniform(-0.1, 0.1, (n, 2))
    batch = stop_moves(p, v, a, ingot_task.limits)
    for i in (0, 17, 49):
        one = stop_trajectory({"x": p[i, 0], "l": p[i, 1], "x_dot": v[i, 0], "l_dot": v[i, 1],
                               "x_ddot": a[i, 0], "l_ddot": a[i, 1]}, ingot_task.limits)
        assert batch.duration[i] == pytest.approx(one.duration, rel=1e-12)
    tq = np.linspace(0, 1, 7)[None, :] * batch.duration[:, None]
    P, V, A = batch.state_at(tq)
    assert np.max(np.abs(V[:, :, -1])) < 1e-9 and np.max(np.abs(A[:, :, -1])) < 1e-9


def test_stop_from_beyond_the_limits_uses_ruckig_brake_phases(ingot_task):
    """A state beyond the acceleration limit (only reachable by a broken profile) first
    brakes back inside; the stop still ends at rest."""
    lim = ingot_task.limits
    st = {"x": 2.0, "l": 3.0, "x_dot": 0.45, "l_dot": 0.1, "x_ddot": 0.4, "l_ddot": 0.0}
    stop = stop_trajectory(st, lim)
    assert np.any(stop.batch.durations[0, 0, :2] > 0)  # brake phases present
    end = stop.state_at(stop.duration)
    assert abs(end["x_dot"][0]) < 1e-9 and abs(end["x_ddot"][0]) < 1e-9
    assert stop.state_at(0.0)["x_ddot"][0] == pytest.approx(0.4)


def test_preposition_from_the_start_itself_is_one_cycle_at_rest(qs_plan):
    pre = preposition({"x": qs_plan.x[0], "l": qs_plan.l[0]}, qs_plan)
    assert len(pre.t) == 2 and pre.t[0] == -0.01
    assert np.all(pre.x == qs_plan.x[0]) and np.all(pre.l_dot == 0.0)

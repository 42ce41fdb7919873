"""Warm re-solves that never lose to a cold solve, and re-planning from a mid-motion state
(issue 12)."""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from laydown_opt import AxisLimits, ConfigError, LaydownProblem, SolverOptions, load_task
from laydown_opt.planner import problem as problem_mod

N = 30
"""Intervals of the warm-start tests: small enough for a few seconds per test."""


@pytest.fixture(scope="module")
def ingot():
    return load_task("examples/ingot.toml")


@pytest.fixture(scope="module")
def built(ingot):
    """One built Ipopt problem and its cold ingot plan (Ipopt named: FATROP is the default
    back-end; its warm re-solve is tested on its own below)."""
    prob = LaydownProblem(SolverOptions(n_intervals=N, solver="ipopt"))
    plan = prob.solve(ingot)
    assert plan.success, plan.message
    return prob, plan


def _axis(ax, f_v=1.0, f_a=1.0, f_j=1.0):
    return AxisLimits(ax.max_velocity * f_v, ax.max_acceleration * f_a, ax.max_jerk * f_j,
                      name=ax.name)


def _changes(task):
    lim, p, c, ld, m = task.limits, task.payload, task.crane, task.laydown, task.margins
    return {
        "hoist velocity -5 %": dc.replace(task, limits=dc.replace(
            lim, hoist=_axis(lim.hoist, f_v=0.95))),
        "trolley acceleration -5 %": dc.replace(task, limits=dc.replace(
            lim, trolley=_axis(lim.trolley, f_a=0.95))),
        "hoist jerk +5 %": dc.replace(task, limits=dc.replace(
            lim, hoist=_axis(lim.hoist, f_j=1.05))),
        "side pull -5 %": dc.replace(task, limits=dc.replace(lim, side_pull=lim.side_pull
                                                             * 0.95)),
        "mu_static -5 %": dc.replace(task, payload=dc.replace(p, mu_static=p.mu_static
                                                              * 0.95)),
        "mass +5 %": dc.replace(task, payload=dc.replace(p, mass=p.mass * 1.05,
                                                         inertia_about_pivot=None)),
        "min tension +20 %": dc.replace(task, margins=dc.replace(
            m, min_tension_fraction=m.min_tension_fraction * 1.2)),
        "crane height +0.5 %": dc.replace(task, crane=dc.replace(
            c, trolley_height=c.trolley_height * 1.005)),
        "crane height +10 %": dc.replace(task, crane=dc.replace(
            c, trolley_height=c.trolley_height * 1.10)),
        "payload length +10 %": dc.replace(task, payload=dc.replace(
            p, length=p.length * 1.10, com_distance=None, inertia_about_pivot=None)),
        "phi_end -3 deg": dc.replace(task, laydown=dc.replace(
            ld, phi_end=ld.phi_end - math.radians(3.0))),
    }


LARGE = {"crane height +0.5 %": "crane.trolley_height",
         "crane height +10 %": "crane.trolley_height", "payload length +10 %":
         "payload.length", "phi_end -3 deg": "laydown.phi_end"}


@pytest.mark.parametrize("kind", list(_changes(load_task("examples/ingot.toml"))))
def test_warm_resolve_after_each_kind_of_change_gives_the_cold_optimum(built, kind):
    prob, p0 = built
    task = _changes(p0.task)[kind]
    warm = prob.solve(task, warm_start=p0)
    if kind == "mu_static -5 %":  # a small force change: a warm re-solve, few iterations
        assert warm.warm_used, warm.fallback_reason
        assert warm.iterations < 0.5 * p0.info["cold_iter"]
    cold = prob.solve(task)
    assert warm.success, warm.message
    assert cold.success, cold.message
    assert cold.fallback_reason == "" and not cold.warm_used  # no warm start asked for
    # the cold optimum within 0.1 %, or a better local optimum (never a worse one)
    assert cold.duration * (1 - 5e-3) <= warm.duration <= cold.duration * (1 + 1e-3)
    if kind in LARGE:  # the rule sends large geometric changes cold, and says why
        assert not warm.warm_used
        assert LARGE[kind] in warm.fallback_reason
    else:
        assert warm.warm_used or warm.fallback_reason  # warm, or a stated fallback
    if kind == "hoist velocity -5 %":  # a slower hoist cannot give a faster plan
        assert warm.duration > p0.duration


def test_warm_resolve_with_fatrop_gives_the_cold_optimum(ingot):
    prob = LaydownProblem(SolverOptions(n_intervals=N, solver="fatrop"))
    p0 = prob.solve(ingot)
    assert p0.success, p0.message
    task = _changes(ingot)["hoist velocity -5 %"]
    warm = prob.solve(task, warm_start=p0)
    cold = prob.solve(task)
    assert warm.success and cold.success
    assert warm.duration == pytest.approx(cold.duration, rel=1e-3)
    assert warm.duration > p0.duration
    # FATROP re-solves warm after a limit change (racing a cold solve, which may win)
    assert warm.warm_used or "finished first" in warm.fallback_reason, warm.fallback_reason


def test_warm_resolve_over_its_iteration_cap_falls_back_to_cold(built, monkeypatch):
    prob, p0 = built
    task = _changes(p0.task)["hoist velocity -5 %"]
    cold = prob.solve(task)
    monkeypatch.setattr(problem_mod, "_large_change", lambda *a: "")  # the cap alone decides
    monkeypatch.setattr(LaydownProblem, "_race_possible", lambda self: False)  # no race
    monkeypatch.setattr(problem_mod, "WARM_MIN_ITER", 1)
    monkeypatch.setattr(problem_mod, "WARM_ITER_FRACTION", 1e-3)  # cap: 4 iterations
    warm = prob.solve(task, warm_start=p0)
    assert warm.success, warm.message
    assert not warm.warm_used
    assert "cap 4" in warm.fallback_reason
    first = warm.info["attempts"][0]
    assert first["guess"] == "warm start" and first["iter"] <= 4
    assert warm.duration == pytest.approx(cold.duration, rel=1e-3)


def test_warm_start_from_another_problem_is_a_cold_start_and_says_so(built, ingot):
    _, p0 = built
    other = LaydownProblem(SolverOptions(n_intervals=N + 2))
    plan = other.solve(ingot, warm_start=p0)
    assert plan.success and not plan.warm_used
    assert "not solved by this problem" in plan.fallback_reason
    assert plan.duration == pytest.approx(p0.duration, rel=5e-3)


def test_default_wall_time_is_a_last_resort_not_the_guard():
    o = SolverOptions()
    assert o.max_wall_time >= 60.0  # a loaded machine must not change the result
    assert o.max_iter <= 1000  # iterations are the guard


# ---------------------------------------------------------------- from a mid-motion state
def _state(src, i):
    return {k: float(getattr(src, k)[i]) for k in ("x", "x_dot", "x_ddot", "l", "l_dot",
                                                    "l_ddot")}


def test_replan_from_the_start_at_rest_reproduces_the_plan(built):
    prob, p0 = built
    st = _state(p0, 0)
    plan = prob.solve(p0.task, from_state=st)
    assert plan.success, plan.message
    assert plan.duration == pytest.approx(p0.duration, rel=1e-3)


def test_replan_from_a_mid_motion_state_of_a_verified_profile(built):
    from laydown_opt.drive.smoothing import smooth
    from laydown_opt.verify import verify

    prob, p0 = built
    task = p0.task
    prof = smooth(p0)
    ver = verify(prof, task, check_stops=False)
    assert ver.passed, ver.messages
    i = int(0.4 * prof.t.size)
    st = _state(prof, i)
    assert abs(st["l_dot"]) > 0.1 * task.limits.hoist.max_velocity  # really moving
    plan = prob.solve(task, from_state=st, warm_start=p0)
    assert plan.success, plan.message
    assert plan.info["from_state"] == st
    # it starts exactly at the state ...
    for k, v in st.items():
        assert getattr(plan, k)[0] == pytest.approx(v, abs=1e-9 * max(1.0, abs(v)))
    # ... and is no slower than the rest of the original plan (the profile runs on a
    # time base dilated by time_scale: its sample i is plan time t_i / time_scale)
    remaining = p0.duration - prof.t[i] / prof.info["time_scale"]
    assert plan.duration <= remaining * (1 + 2e-3) + 0.05
    assert plan.duration > 0.5 * remaining  # not a trivial shortcut: phi_end is far
    # its smoothed profile verifies from that state (the start check is the state)
    # (on the plan's own time base: a dilated one cannot start at the state's velocity)
    prof2 = smooth(plan, time_scale=1.0, max_time_scale=1.0)
    assert prof2.info["duration_overhead"] < 0.02
    for k, v in st.items():
        assert getattr(prof2, k)[0] == pytest.approx(v, abs=1e-9 * max(1.0, abs(v)))
    ver2 = verify(prof2, task, check_stops=False, start_state=st)
    assert ver2.passed, ver2.messages
    # without the state the start check fails: the profile does not start at rest
    assert not verify(prof2, task, check_stops=False, attach=False).passed


def test_plan_laydown_passes_from_state(built):
    from laydown_opt import plan_laydown

    _, p0 = built
    st = _state(p0, N // 2)
    plan = plan_laydown(p0.task, n_intervals=N, from_state=st)
    assert plan.success, plan.message
    assert plan.x[0] == pytest.approx(st["x"], abs=1e-9)
    assert plan.duration <= (p0.duration - p0.t[N // 2]) * (1 + 2e-3)


@pytest.mark.parametrize("change, key", [
    ({"l": 1e3}, "from_state.l"),                 # off the pivot-geometry manifold
    ({"x_dot": 1e3}, "from_state.x_dot"),         # above the trolley velocity limit
    ({"l_ddot": -1e3}, "from_state.l_ddot"),      # above the hoist acceleration limit
    ({"x": float("nan")}, "from_state.x"),
    ({"speed": 1.0}, "from_state.speed"),         # unknown key
])
def test_invalid_from_state_names_the_field(built, change, key):
    prob, p0 = built
    st = dict(_state(p0, N // 2), **change)
    with pytest.raises(ConfigError) as e:
        prob.solve(p0.task, from_state=st)
    assert e.value.key == key


def test_from_state_past_phi_end_is_refused(built):
    prob, p0 = built
    st = _state(p0, N)  # the end state: nothing left to plan
    with pytest.raises(ConfigError) as e:
        prob.solve(p0.task, from_state=st)
    assert e.value.key == "from_state.x"
    assert "phi_end" in str(e.value)


def test_from_state_that_violates_a_constraint_gives_a_named_failure(built):
    prob, p0 = built
    i = int(np.argmax(np.abs(p0.theta)))
    theta = abs(float(p0.theta[i]))
    assert theta > 0.01
    # the same state under a side-pull limit of half its cable angle: unsafe where it is
    task = dc.replace(p0.task, limits=dc.replace(p0.task.limits, side_pull=0.5 * theta))
    plan = prob.solve(task, from_state=_state(p0, i))
    assert not plan.success
    assert "from_state violates side_pull" in plan.message

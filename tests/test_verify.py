"""Independent replay verification: passes feasible profiles, catches broken ones."""

import dataclasses
import inspect
import math

import numpy as np
import pytest

import laydown_opt.verify as verify_mod
from laydown_opt.drive.profile import MotorProfile
from laydown_opt.drive.smoothing import smooth
from laydown_opt.verify import hermite_quintic, verify


@pytest.fixture(scope="module")
def qs_profile(qs_plan):
    return smooth(qs_plan, 100.0)


@pytest.fixture(scope="module")
def ingot_profile(ingot_plan, ingot_task):
    prof = smooth(ingot_plan, 100.0)
    verify(prof, ingot_task)
    return prof


def _copy(prof, **arrays):
    return dataclasses.replace(prof, verification=None, preposition=None,
                               info=dict(prof.info), **arrays)


def test_feasible_profiles_pass_with_worst_margins_located(qs_profile, ingot_profile,
                                                           ingot_task):
    for prof in (qs_profile, ingot_profile):
        res = prof.verification if prof is ingot_profile else verify(prof, ingot_task)
        assert res.passed, res.messages
        assert prof.verification is res and prof.verified
        for fam in ("slip", "pivot", "tension", "side_pull", "stable", "reach",
                    "trolley_velocity", "hoist_jerk"):
            w = res.worst[fam]
            assert w.value >= -1e-6
            assert prof.t[0] <= w.t <= prof.t[-1]
        assert 0 < res.worst["side_pull"].phi < math.pi / 2
        assert "start_phi" in res.boundary and res.boundary["end_rest"] == 0.0
        assert res.info["n_points"] > res.info["n_samples"]  # interpolated between samples
        assert "worst margin" in res.report()
    # the planner's active side-pull constraint shows up as the tightest margin
    res = ingot_profile.verification
    assert res.worst["side_pull"].value < 1e-3
    assert "side_pull" in res.message


def test_time_scaled_profile_fails(qs_plan, ingot_task):
    """Commands replayed 10 % faster (t * 0.9) break the drive limits."""
    fast_plan = _plan_scaled(qs_plan, 1.0 / 1.05)  # a plan close to the hoist speed limit
    prof = smooth(fast_plan, 100.0, task=ingot_task)
    assert verify(prof, ingot_task, check_stops=False).passed
    s = 0.9
    broken = _copy(prof, t=prof.t * s, x_dot=prof.x_dot / s, l_dot=prof.l_dot / s,
                   x_ddot=prof.x_ddot / s**2, l_ddot=prof.l_ddot / s**2,
                   control_rate_hz=prof.control_rate_hz / s)
    res = verify(broken, ingot_task, check_stops=False)
    assert not res.passed
    assert "hoist_velocity" in res.failed
    assert any("hoist_velocity exceeds limits.hoist.max_velocity" in m for m in res.messages)


def _plan_scaled(plan, s):
    """The same path traversed in time t * s (s < 1: faster)."""
    from laydown_opt.planner.plan import Plan

    return Plan(task=plan.task, success=True, status=plan.status, message="scaled",
                t=plan.t * s, x=plan.x, x_dot=plan.x_dot / s, x_ddot=plan.x_ddot / s**2,
                x_jerk=plan.x_jerk / s**3, l=plan.l, l_dot=plan.l_dot / s,
                l_ddot=plan.l_ddot / s**2, l_jerk=plan.l_jerk / s**3, duration=plan.duration * s)


def test_limit_tightened_after_planning_fails(ingot_profile, ingot_task):
    tl = dataclasses.replace(ingot_task.limits, hoist=dataclasses.replace(
        ingot_task.limits.hoist, max_velocity=0.95 * ingot_task.limits.hoist.max_velocity))
    res = verify(ingot_profile, dataclasses.replace(ingot_task, limits=tl), attach=False)
    assert not res.passed and "hoist_velocity" in res.failed
    # a tighter side-pull limit breaks the planner's active side-pull constraint
    ts = dataclasses.replace(ingot_task.limits, side_pull=math.radians(9.5))
    res = verify(ingot_profile, dataclasses.replace(ingot_task, limits=ts), attach=False)
    assert not res.passed and "side_pull" in res.failed
    w = res.worst["side_pull"]
    assert w.value == pytest.approx(-(math.radians(0.5) - 1.08e-4), abs=2e-5)
    assert any("side_pull constraint violated" in m and "phi =" in m for m in res.messages)


def test_every_payload_scenario_is_checked(qs_profile, ingot_task):
    robust = dataclasses.replace(ingot_task, payload=dataclasses.replace(
        ingot_task.payload, mu_static_range=(0.001, 0.6)))
    assert len(robust.payload.scenarios()) == 2
    res = verify(qs_profile, robust, attach=False, check_stops=False)
    assert not res.passed and "slip" in res.failed
    assert res.worst["slip"].scenario == 0  # the low-friction corner
    assert verify(qs_profile, ingot_task, attach=False, check_stops=False).passed


def test_boundary_states_are_checked(qs_profile, ingot_task):
    n = len(qs_profile.t) // 2
    half = _copy(qs_profile, **{k: getattr(qs_profile, k)[:n] for k in
                                ("t", "x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot")})
    res = verify(half, ingot_task, check_stops=False)
    assert not res.passed
    assert "boundary:end_phi" in res.failed and "boundary:end_rest" in res.failed
    other = dataclasses.replace(ingot_task, laydown=dataclasses.replace(
        ingot_task.laydown, phi_start=math.radians(6.0)))
    res = verify(qs_profile, other, check_stops=False, attach=False)
    assert "boundary:start_phi" in res.failed


def test_inconsistent_samples_fail(qs_profile, ingot_task):
    x = qs_profile.x.copy()
    x[500] += 1e-4  # a position sample that does not follow from the commanded velocity
    res = verify(_copy(qs_profile, x=x), ingot_task, check_stops=False)
    assert not res.passed and "consistency_trolley_position" in res.failed


def test_emergency_stops_are_replayed(ingot_profile, qs_profile, ingot_task):
    res = ingot_profile.verification
    # the time-optimal plan keeps the chain near full stretch early on: a stop there would
    # straighten it (reported, not a failure unless required)
    assert res.passed and res.unsafe_stops
    u = res.unsafe_stops[0]
    assert 0.0 <= u["t_start_s"] < u["t_end_s"] < ingot_profile.t[-1]
    assert "reach" in u["families"]
    # the stretch names its worst family with that family's margin in its own unit
    from laydown_opt.verify import UNITS
    assert u["worst_family"] in u["families"] and u["unit"] == UNITS[u["worst_family"]]
    assert u["worst_value"] < 0
    msg = next(m for m in res.messages if "emergency stop would be unsafe" in m)
    assert f"worst {u['worst_family']} margin {u['worst_value']:.4g} {u['unit']}" in msg
    assert any(m.startswith("warning: an emergency stop would be unsafe") for m in res.messages)
    strict = verify(ingot_profile, ingot_task, require_safe_stops=True, attach=False)
    assert not strict.passed and "safe_stops" in strict.failed
    assert strict.stop_worst["reach"].value < 0
    # the slow vertical-cable plan can be stopped anywhere
    slow = verify(qs_profile, ingot_task, require_safe_stops=True, attach=False)
    assert slow.passed and not slow.unsafe_stops
    assert slow.info["max_stop_duration_s"] > 0
    assert slow.info["n_stop_points"] >= 12 * len(qs_profile.t)


def test_verifier_is_independent_of_the_optimiser():
    src = inspect.getsource(verify_mod)
    assert "ocp" not in src.replace("docstring", "")
    assert "state_at(" not in src.replace("batch.state_at(", "")
    assert "from .plan" not in src


def test_hermite_quintic_is_exact_for_quintics():
    rng = np.random.default_rng(0)
    c = rng.normal(size=6)
    f = np.polynomial.Polynomial(c)
    h = 0.37
    t0 = np.array([0.2, 1.0])
    ends = [(f(t0), f.deriv()(t0), f.deriv(2)(t0)), (f(t0 + h), f.deriv()(t0 + h),
                                                      f.deriv(2)(t0 + h))]
    s = np.linspace(0, 1, 9)
    p, v, a = hermite_quintic(h, *ends[0], *ends[1], s)
    tt = t0[:, None] + h * s[None, :]
    np.testing.assert_allclose(p, f(tt), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(v, f.deriv()(tt), rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(a, f.deriv(2)(tt), rtol=1e-8, atol=1e-9)


def test_evaluate_motion_agrees_with_dynamics_evaluate(ingot_task):
    from laydown_opt.model import dynamics

    rng = np.random.default_rng(1)
    phi = rng.uniform(0.1, 1.5, 300)
    th = rng.uniform(-0.1, 0.1, 300)
    L, H = ingot_task.payload.length, ingot_task.crane.trolley_height
    lq = (H - L * np.cos(phi)) / np.cos(th)
    x = L * np.sin(phi) + lq * np.sin(th)
    xd, xdd, ld, ldd = (rng.normal(scale=0.1, size=300) for _ in range(4))
    ref = dynamics.evaluate(ingot_task.payload, H, x, xd, xdd, lq, ld, ldd)
    got = verify_mod.evaluate_motion(ingot_task.payload, H, x, xd, xdd, lq, ld, ldd)
    for k in ("phi", "theta", "phi_dot", "phi_ddot", "T", "F_i", "F_j"):
        np.testing.assert_allclose(got[k], ref[k], rtol=1e-12, atol=1e-9)
    # unreachable samples: NaN and flagged, no exception
    bad = verify_mod.evaluate_motion(ingot_task.payload, H, [30.0], [0], [0], [1.0], [0], [0])
    assert not bad["reachable"][0] and np.isnan(bad["T"][0])


def test_failed_verification_is_a_result_not_an_exception(ingot_task):
    t = np.arange(3) * 0.01
    z = np.zeros(3)
    prof = MotorProfile(ingot_task, t, z + 30.0, z, z, z + 1.0, z, z, z, z, z, z, z, z, 100.0)
    res = verify(prof, ingot_task)
    assert not res.passed and "reachable" in res.failed
    assert "dragged or lifted" in res.message


# ----------------------------------------------------------------- options and named steps
def test_options_object_and_keywords_are_one_door(qs_profile, ingot_task):
    """``options=`` and keywords build the same VerifyOptions; a keyword replaces the
    options' field.  The point count is closed-form: n samples + (m - 1) per cycle."""
    from laydown_opt.verify import VerifyOptions

    n = qs_profile.t.size
    res = verify(qs_profile, ingot_task, attach=False,
                 options=VerifyOptions(substeps=3, check_stops=False), substeps=5)
    assert res.info["substeps"] == 5 and res.info["n_points"] == n + 4 * (n - 1)
    res3 = verify(qs_profile, ingot_task, attach=False,
                  options=VerifyOptions(substeps=3, check_stops=False))
    assert res3.info["n_points"] == n + 2 * (n - 1)
    assert "n_stop_points" not in res3.info  # check_stops=False came through the object


def test_a_bad_or_unknown_verify_keyword_is_a_config_error(qs_profile, ingot_task):
    from crane_core.config import ConfigError

    with pytest.raises(ConfigError) as err:
        verify(qs_profile, ingot_task, stop_point=8)
    assert err.value.key == "verify.stop_point" and "stop_points" in str(err.value)
    with pytest.raises(ConfigError) as err:
        verify(qs_profile, ingot_task, stop_margins="nominal")
    assert err.value.key == "verify.stop_margins"


def test_densify_is_the_samples_then_the_exact_cubic_between_them(qs_plan):
    """Between two nodes a plan is one cubic; the quintic Hermite through the nodes'
    position, velocity and acceleration is that cubic (the interpolant is unique)."""
    ms = qs_plan.samples
    pts = verify_mod.densify(ms, 4)
    n = len(ms)
    assert len(pts) == n + 3 * (n - 1)
    np.testing.assert_array_equal(pts.x[:n], qs_plan.x)
    inner = pts.t[n:]
    assert np.all(np.diff(inner) > 0)
    exact = qs_plan.state_at(inner)
    for k in ("x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot"):
        scale = np.abs(getattr(qs_plan, k)).max()
        np.testing.assert_allclose(getattr(pts, k)[n:], exact[k], rtol=0,
                                   atol=1e-9 * max(scale, 1.0))


def test_the_drive_limit_step_names_the_limit_and_the_excess(qs_profile, ingot_task):
    from laydown_opt.verify import VerifyOptions

    vmax = ingot_task.limits.trolley.max_velocity
    x_dot = np.array(qs_profile.x_dot)
    k = x_dot.size // 2
    x_dot[k] = 1.05 * vmax
    ms = dataclasses.replace(qs_profile.samples, x_dot=x_dot)
    res = verify_mod.check_drive_limits(ms, ingot_task.limits, VerifyOptions())
    w = res.worst["trolley_velocity"]
    assert w.value == pytest.approx(-0.05 + 1e-9, abs=1e-12) and w.t == qs_profile.t[k]
    assert "trolley_velocity" in res.failed
    assert "consistency_trolley_velocity" in res.failed  # the spike breaks dv = h (a0+a1)/2
    assert any("limits.trolley.max_velocity" in m for m in res.messages)
    clean = verify_mod.check_drive_limits(qs_profile.samples, ingot_task.limits,
                                          VerifyOptions())
    assert clean.failed == [] and clean.worst["trolley_velocity"].value > 0


def test_the_independent_stop_mode_is_the_per_drive_stop(qs_profile, ingot_task):
    """``release.stop_mode = "independent"`` reaches verify as its stop_synchronization: the
    same stops as ``"none"`` (it used to be refused by the stop batch)."""
    from laydown_opt.verify import VerifyOptions

    k = qs_profile.t.size // 2
    ms = dataclasses.replace(qs_profile.samples, **{
        f: getattr(qs_profile, f)[k:k + 12] for f in ("t", "x", "x_dot", "x_ddot", "l",
                                                      "l_dot", "l_ddot")})
    a = verify_mod.check_emergency_stops(ingot_task, ms, VerifyOptions())
    b = verify_mod.check_emergency_stops(ingot_task, ms,
                                         VerifyOptions(stop_synchronization="independent"))
    assert b.info["stop_synchronization"] == "independent"
    assert a.info["max_stop_duration_s"] > 0
    for fam in verify_mod.CHECKS:
        assert b.stop_worst[fam].value == a.stop_worst[fam].value

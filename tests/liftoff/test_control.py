"""Auto-centring controllers: a no-op at zero gain, limits that always hold, and the
reductions of slide and swing that benchmarks/autocentre.py reports.

Bounds (paper case, offset 1.2 m, hoist 0.02 m/s; uncontrolled: slide 1.16 m, swing
0.22 m, 3.5 deg hoist angle after lift-off, 12 impacts).  Every controller brings the
slide below 1 % of the offset (measured 0.3-0.4 mm: the Coulomb law's creep under the
hook's weight before the trolley moves) and the post-lift swing below 2 cm (measured
6 mm) with no impact.  With a fast hoist (0.1 m/s) the feedback alone cannot centre
before the sling is loaded (measured slide 53 mm, swing 2 deg); the interlock and the
model-based controller still keep it below 1 % of the offset, and the model-based one
lifts earlier than the interlock (measured 4.56 s against 5.57 s).
"""

import math

import numpy as np
import pytest

from liftoff import ConfigError, ControlSettings, cli, scenario_from_dict, simulate
from liftoff.control import plan_trolley_move, smooth_sat

CORNERS = ("corner_c_x", "corner_c_y", "corner_d_x", "corner_d_y")
MODES = ("feedback", "interlock", "model")
RUNS = {}


def run(sc, mode, t_end=20.0, **control):
    key = (sc, mode, t_end, tuple(sorted(control.items())))
    if key not in RUNS:
        s = sc.with_(control={"mode": mode, **control})
        res = simulate(s, t_end, output_rate_hz=100)
        assert res.success, res.message
        RUNS[key] = res
    return RUNS[key]


def test_smooth_saturation_never_exceeds_and_is_nearly_identity_inside():
    u = np.linspace(-50, 50, 20001)
    y = smooth_sat(u, 2.0)
    assert np.all(np.abs(y) <= 2.0) and np.all(np.diff(y) >= -1e-12)
    small = np.abs(u) <= 1.2
    np.testing.assert_allclose(y[small], u[small], rtol=1e-3)


def test_zero_gain_feedback_equals_the_uncontrolled_run(paper_scenario):
    kw = dict(output_rate_hz=100, rtol=1e-9, atol=1e-11)
    a = simulate(paper_scenario, 15.0, **kw)
    b = simulate(paper_scenario.with_(control={"mode": "feedback", "gain": 0.0}), 15.0, **kw)
    assert b.states.shape[1] == 13
    assert np.all(b["trolley_x"] == 0.0) and np.all(b["trolley_velocity"] == 0.0)
    for k in CORNERS:
        np.testing.assert_allclose(b[k], a[k], rtol=0, atol=1e-7)
    ma, mb = a.metrics(), b.metrics()
    assert mb["liftoff_time_s"] == pytest.approx(ma["liftoff_time_s"], abs=1e-6)
    assert mb["impacts_after_liftoff"] == ma["impacts_after_liftoff"]


@pytest.mark.parametrize("mode", MODES)
def test_each_controller_removes_slide_and_swing_on_the_paper_case(paper_scenario, mode):
    free = run(paper_scenario, "none").metrics()
    m = run(paper_scenario, mode).metrics()
    assert free["slide_distance_m"] > 1.0 and free["swing_after_liftoff_m"] > 0.15
    assert m["liftoff_time_s"] is not None
    assert m["slide_distance_m"] < 0.01 * paper_scenario.offset
    assert m["swing_after_liftoff_m"] < 0.02
    assert m["max_hoist_angle_after_liftoff_deg"] < 0.25
    assert m["impacts_after_liftoff"]["total"] == 0
    # the trolley ends above the payload's start (within 2 cm)
    assert m["trolley_travel_m"] == pytest.approx(-paper_scenario.offset, abs=0.02)


def test_fast_hoist_needs_the_interlock_or_the_model(paper_scenario):
    sc = paper_scenario.with_(hoist={"speed": 0.1})
    fb, il, mb = (run(sc, mode, t_end=12.0).metrics() for mode in MODES)
    assert fb["slide_distance_m"] > 0.02                  # feedback alone drags
    for m in (il, mb):
        assert m["slide_distance_m"] < 0.01 * sc.offset
        assert m["max_hoist_angle_after_liftoff_deg"] < 1.0
    assert mb["liftoff_time_s"] < il["liftoff_time_s"] - 0.2
    plan = plan_trolley_move(sc.with_(control={"mode": "model"}))
    assert plan.success and 0.0 < plan.t_hoist < plan.t_move
    assert plan.x[-1] == pytest.approx(plan.x_target, abs=1e-6)


def test_held_hook_plan_is_shorter_than_the_free_pendulum_plan(paper_scenario):
    for off in (0.2, 1.2):
        sc = paper_scenario.with_(offset=off)
        held = plan_trolley_move(sc.with_(control={"mode": "model"}))
        pend = plan_trolley_move(sc.with_(control={"mode": "model", "ocp_model": "pendulum"}))
        assert held.success and pend.success
        for p in (held, pend):
            assert p.x[-1] == pytest.approx(-off, abs=1e-6) and abs(p.v[-1]) < 1e-9
        assert abs(pend.phi[-1]) < 1e-9 and np.isnan(held.phi).all()
        assert held.t_move < pend.t_move - (1.0 if off < 1 else 0.2)   # measured 1.5 / 0.4 s


def test_interlock_holds_the_hoist_while_the_cable_is_inclined(paper_scenario):
    res = run(paper_scenario, "interlock")
    phi, rate = np.abs(res["hoist_angle"]), -res["hoist_rate"]
    inclined = phi > math.radians(2.0)
    assert inclined[0] and np.all(rate[inclined] < 0.02 * paper_scenario.hoist.speed)


@pytest.mark.parametrize("limits", [(0.5, 0.5), (0.2, 0.15)])
def test_trolley_limits_hold_in_every_controlled_run(paper_scenario, limits):
    vmax, amax = limits
    for off in (1.2, -0.6):
        sc = paper_scenario.with_(offset=off)
        for mode in MODES:
            res = run(sc, mode, t_end=20.0, max_velocity=vmax, max_acceleration=amax)
            # the ODE keeps |v_t| < v_max exactly; its numerical solution to rtol 1e-5
            # may round onto the limit from below by far less than the tolerance
            assert np.max(np.abs(res["trolley_velocity"])) <= vmax * (1 + 1e-6)
            assert np.max(np.abs(res["trolley_acceleration"])) <= amax * (1 + 1e-6)
    # and in every run of the other tests
    for res in RUNS.values():
        c = res.scenario.control
        assert np.max(np.abs(res["trolley_velocity"])) <= c.max_velocity * (1 + 1e-6)
        assert np.max(np.abs(res["trolley_acceleration"])) <= c.max_acceleration * (1 + 1e-6)


def test_control_table_in_toml_and_bad_values():
    sc = scenario_from_dict({"offset": 1.0, "control": {"mode": "interlock", "gain": 1.5,
                                                        "interlock_angle_deg": 1.0}})
    assert sc.control.mode == "interlock" and sc.control.interlock_angle == pytest.approx(
        math.radians(1.0))
    assert scenario_from_dict(sc.to_dict()) == sc
    with pytest.raises(ConfigError, match=r"liftoff\.control\.mode"):
        ControlSettings(mode="pid")
    with pytest.raises(ConfigError, match=r"liftoff\.control\.ocp_model"):
        ControlSettings(ocp_model="mpc")
    with pytest.raises(ConfigError, match=r"liftoff\.control\.max_velocity"):
        ControlSettings(max_velocity=0.0)
    with pytest.raises(ConfigError, match=r"liftoff\.control\.gian .*unknown key"):
        scenario_from_dict({"offset": 1.0, "control": {"gian": 1.0}})


def test_cli_simulate_with_control(tmp_path, example_path, capsys):
    rc = cli.main(["simulate", str(example_path), "-o", str(tmp_path), "--rate", "50",
                   "--t-end", "14", "--no-animation", "--control", "feedback"])
    assert rc == 0
    out = capsys.readouterr().out
    assert '"control": "feedback"' in out and (tmp_path / "liftoff.csv").exists()

"""Physics of the full lift model: each test fails if an equation or a sign is wrong."""

import numpy as np
import pytest

from liftoff import G, LiftScenario, simulate
from liftoff.dynamics import initial_state


def centred(**kw):
    return LiftScenario(offset=0.0).with_(**kw)


def test_static_penetration_is_weight_over_stiffness():
    sc = centred(hoist={"speed": 0.0})
    res = simulate(sc, 2.0, output_rate_hz=100)
    expect = sc.payload.mass * G / (2 * sc.ground.stiffness)
    assert expect <= 0.002                                   # the paper's 2 mm at rest
    for k in ("corner_c_y", "corner_d_y"):
        np.testing.assert_allclose(res[k], -expect, rtol=1e-6)
    np.testing.assert_allclose(res["normal_c"] + res["normal_d"], sc.payload.mass * G,
                               rtol=1e-6)
    # the hoist cable carries only the hook while the payload rests (slings just taut)
    np.testing.assert_allclose(res["hoist_tension"], sc.hook.mass * G, rtol=1e-6)


def test_centred_lift_neither_slides_nor_swings():
    sc = centred()
    res = simulate(sc, 8.0, output_rate_hz=200)
    assert res.liftoff_time() is not None                    # it does lift
    for k in ("payload_x", "tilt", "hoist_angle", "hook_x", "friction_c", "friction_d"):
        assert np.max(np.abs(res[k])) < 1e-9, k
    np.testing.assert_allclose(res["normal_c"], res["normal_d"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(res["rigging_1"], res["rigging_2"], rtol=0, atol=1e-6)
    # after the hoist stops, it hangs at the requested height (the lift_height reading)
    assert res["corner_c_y"][-1] == pytest.approx(sc.lift_height, abs=2e-4)
    # and the sling carries the weight: 2 T cos(gamma) = m g
    a, ell = sc.payload.attach_half_span, sc.rigging.length
    cos_g = np.sqrt(ell**2 - a**2) / ell
    assert 2 * res["rigging_1"][-1] * cos_g == pytest.approx(sc.payload.mass * G, rel=1e-3)
    # and the hoist cable carries payload and hook
    assert res["hoist_tension"][-1] == pytest.approx((sc.payload.mass + sc.hook.mass) * G,
                                                     rel=1e-4)


def test_ground_never_pulls_and_only_touching_corners_carry_load(paper_result):
    r = paper_result
    for k in ("c", "d"):
        n, y = r[f"normal_{k}"], r[f"corner_{k}_y"]
        assert n.min() >= 0.0
        assert np.all(n[y > 0] == 0.0)
        assert np.all(r[f"friction_{k}"][y > 0] == 0.0)


def test_rigging_never_pushes(paper_result):
    r = paper_result
    sc = r.scenario
    x, y, al = r["payload_x"], r["payload_y"], r["tilt"]
    h, a = sc.payload.height / 2, sc.payload.attach_half_span
    for j, ax_ in ((1, a), (2, -a)):
        px = x + ax_ * np.cos(al) - h * np.sin(al)
        py = y + ax_ * np.sin(al) + h * np.cos(al)
        length = np.hypot(r["hook_x"] - px, r["hook_y"] - py)
        t = r[f"rigging_{j}"]
        assert t.min() >= 0.0
        assert np.all(t[length <= sc.rigging.length] == 0.0)   # slack: nothing at all
    # at some time each leg is slack and at another taut: the test is not vacuous
    assert (r["rigging_1"] == 0).any() and (r["rigging_1"] > 100).any()


def test_sliding_starts_only_when_the_pull_reaches_mu_s_times_n():
    """Quasi-static drag (hoist at 1 mm/s) with the bristle law (true stiction).

    The horizontal pull is computed here from the leg tensions and the geometry, not
    from the friction output, so a wrong friction or cable law shows up as a mismatch.
    The scenario is the default box (1.2 m wide, 0.75 m sling, 4 m trolley): its steep
    legs make the drag quasi-static (the wide paper-case box on 67 deg legs overshoots
    mu_s N by 3 % at break-away, from its inertia).
    """
    sc = LiftScenario(offset=1.2).with_(friction={"law": "bristle"},
                              hoist={"speed": 0.001, "ramp_time": 1.0})
    r = simulate(sc, 4.0, output_rate_hz=1000)
    x, al = r["payload_x"], r["tilt"]
    h, a = sc.payload.height / 2, sc.payload.attach_half_span
    pull = np.zeros_like(x)
    for j, ax_ in ((1, a), (2, -a)):
        px = x + ax_ * np.cos(al) - h * np.sin(al)
        py = r["payload_y"] + ax_ * np.sin(al) + h * np.cos(al)
        dx, dy = r["hook_x"] - px, r["hook_y"] - py
        pull += r[f"rigging_{j}"] * dx / np.hypot(dx, dy)
    normal = r["normal_c"] + r["normal_d"]
    ratio = pull / normal
    moved = np.abs(x - x[0]) > 5e-4
    assert moved.any() and not moved[: len(x) // 20].any()   # it holds, then it slides
    i_s = int(np.argmax(moved))
    mu_s = sc.friction.mu_static
    assert ratio[:i_s].max() <= mu_s * 1.03                  # held until the pull ~ mu_s N
    assert ratio[i_s] == pytest.approx(mu_s, rel=0.03)
    assert ratio[: i_s // 2].max() < 0.9 * mu_s              # the pull did grow to it
    assert np.abs(x[: i_s // 2] - x[0]).max() < 1e-4         # and nothing crept meanwhile
    # while sliding slowly the pull stays on the Stribeck envelope, about mu_s N
    assert ratio[-500:] == pytest.approx(mu_s, rel=0.01)


def _conservative(**extra):
    return LiftScenario(offset=0.4).with_(
        hoist={"speed": 0.0},
        friction={"mu_static": 0.0, "mu_kinetic": 0.0},
        ground={"damping": 0.0}, rigging={"damping": 0.0},
        crane={"pulley_damping": 0.0}, hook={"damping": 0.0, **extra})


def _kicked(sc):
    s = list(initial_state(sc))
    s[4], s[5], s[6], s[7] = 0.3, 0.05, 0.4, 0.2              # x_dot, y_dot, alpha_dot, phi_dot
    return s


@pytest.mark.parametrize("hook_stiffness", [0.0, 50.0])
def test_energy_is_conserved_without_hoist_friction_or_damping(hook_stiffness):
    sc = _conservative(stiffness=hook_stiffness)
    r = simulate(sc, 4.0, output_rate_hz=200, rtol=1e-10, atol=1e-12, initial_state=_kicked(sc))
    e = r["energy"]
    assert r.success
    # the motion exercises contact and cables: corners bounce, legs go slack and taut
    assert (r["corner_c_y"] > 0).any() and (r["normal_c"] > 0).any()
    assert (r["rigging_1"] == 0).any() and (r["rigging_1"] > 0).any()
    scale = sc.payload.mass * G * 0.1                        # about 40 J
    assert np.max(np.abs(e - e[0])) < 1e-5 * scale


@pytest.mark.parametrize("hook_damping", [0.0, 20.0])
def test_damping_never_adds_energy(hook_damping):
    sc = LiftScenario(offset=0.4).with_(hoist={"speed": 0.0}, hook={"damping": hook_damping})
    r = simulate(sc, 4.0, output_rate_hz=200, rtol=1e-9, atol=1e-11, initial_state=_kicked(sc))
    e = r["energy"]
    assert np.max(np.diff(e)) < 1e-6 * sc.payload.mass * G
    assert e[-1] < e[0] - 1.0                                # and it does dissipate


def test_paper_case_behaviour_bands(paper_result):
    """Figures 8-10: sliding for roughly the first 12 s, then swinging with alternating
    corner contacts until about 25 s."""
    m = paper_result.metrics()
    assert 10.0 <= m["liftoff_time_s"] <= 13.5
    assert 0.9 <= m["slide_distance_m"] <= 1.3               # most of the 1.2 m offset
    imp = m["impacts_after_liftoff"]
    assert imp["C"] >= 3 and imp["D"] >= 3
    assert 22.0 <= m["last_contact_time_s"] <= 28.0
    # contacts after lift-off alternate between the corners (C, D, C, D ...), allowing the
    # paper's "repeated contacts on the same corner" as short re-bounces
    tl = m["contact_timeline"]
    events = sorted([(a, "C") for a, _ in tl["C"] if a > m["liftoff_time_s"]]
                    + [(a, "D") for a, _ in tl["D"] if a > m["liftoff_time_s"]])
    switches = sum(1 for (_, p), (_, q) in zip(events, events[1:]) if p != q)
    assert switches >= 5
    assert 0.5 < m["max_tilt_after_liftoff_deg"] < 10.0
    assert m["peak_ground_force_N"]["model_dependent"] is True
    # the hoist carries the weight at the end: both legs in tension
    assert paper_result["rigging_1"][-1] > 0 and paper_result["rigging_2"][-1] > 0


@pytest.mark.slow
def test_metrics_do_not_change_when_coulomb_regularisation_is_halved(paper_scenario):
    a = simulate(paper_scenario, 30.0, output_rate_hz=200).metrics()
    sc2 = paper_scenario.with_(friction={"reg_velocity": paper_scenario.friction.reg_velocity / 2})
    b = simulate(sc2, 30.0, output_rate_hz=200).metrics()
    assert b["liftoff_time_s"] == pytest.approx(a["liftoff_time_s"], abs=0.05)
    assert b["slide_distance_m"] == pytest.approx(a["slide_distance_m"], rel=0.01)
    assert b["last_contact_time_s"] == pytest.approx(a["last_contact_time_s"], abs=0.3)
    assert b["impacts_after_liftoff"]["total"] == a["impacts_after_liftoff"]["total"]
    assert b["max_tilt_after_liftoff_deg"] == pytest.approx(a["max_tilt_after_liftoff_deg"],
                                                            rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["scipy-radau", "scipy-lsoda", "idas"])
def test_cvodes_and_other_integrators_agree_on_the_paper_case(paper_scenario, method):
    ref = simulate(paper_scenario, 30.0, output_rate_hz=100)
    r = simulate(paper_scenario, 30.0, output_rate_hz=100, method=method)
    assert r.success, r.message
    for k in ("corner_c_x", "corner_c_y", "corner_d_x", "corner_d_y", "hook_x"):
        assert np.max(np.abs(r[k] - ref[k])) < 1e-3, k        # 1 mm over 30 s
    a, b = ref.metrics(), r.metrics()
    assert b["liftoff_time_s"] == pytest.approx(a["liftoff_time_s"], abs=0.02)
    assert b["impacts_after_liftoff"] == a["impacts_after_liftoff"]
    assert b["last_contact_time_s"] == pytest.approx(a["last_contact_time_s"], abs=0.02)


def test_bristle_and_coulomb_give_the_same_lift(paper_scenario, paper_result):
    r = simulate(paper_scenario.with_(friction={"law": "bristle"}), 30.0, output_rate_hz=200)
    a, b = paper_result.metrics(), r.metrics()
    assert b["liftoff_time_s"] == pytest.approx(a["liftoff_time_s"], abs=0.1)
    assert b["slide_distance_m"] == pytest.approx(a["slide_distance_m"], rel=0.02)
    assert abs(b["impacts_after_liftoff"]["total"] - a["impacts_after_liftoff"]["total"]) <= 1


def test_shortened_pendulum_keeps_its_adiabatic_invariant():
    """Eq. (6d) with the corrected Coriolis term 2 m_h L L_dot phi_dot (ERRATA).

    A hook swinging while its cable is slowly shortened (rigging made negligibly soft,
    pulley spring and damper off) keeps E / omega, so its angular amplitude grows as
    L^(-3/4).  The printed term 2 m_h L phi_dot would damp the swing out; a sign error
    would make the amplitude scale as L^(+5/4).
    """
    sc = LiftScenario(offset=1.2).with_(
        rigging={"stiffness": 1e-3, "damping": 0.0},
        crane={"pulley_stiffness": 0.0, "pulley_damping": 0.0},
        hoist={"speed": 0.05, "ramp_time": 0.5})
    y0 = sc.payload.height / 2 - sc.static_penetration
    s0 = [-sc.offset, y0, 0.0, 0.04, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    r = simulate(sc, 20.0, output_rate_hz=200, rtol=1e-9, atol=1e-11, initial_state=s0)
    L, phi, t = r["hoist_length"], r["hoist_angle"], r.t
    period = 2 * np.pi * np.sqrt(L[0] / G)
    first = t < period
    last = t > t[-1] - period
    amp0, amp1 = np.abs(phi[first]).max(), np.abs(phi[last]).max()
    L1 = L[last].mean()
    assert L1 < 0.75 * L[0]                                  # the cable did shorten by > 25 %
    assert amp1 / amp0 == pytest.approx((L1 / L[0]) ** -0.75, rel=0.03)


def test_mirrored_offset_gives_the_mirrored_lift(paper_scenario, paper_result):
    """Offset -1.2 m must be the mirror image of +1.2 m: x -> -x, tilt -> -tilt, C <-> D."""
    r = simulate(paper_scenario.with_(offset=-paper_scenario.offset), 30.0,
                 output_rate_hz=1000)
    p = paper_result
    np.testing.assert_allclose(r["payload_x"], -p["payload_x"], atol=1e-4)
    np.testing.assert_allclose(r["tilt"], -p["tilt"], atol=1e-4)
    np.testing.assert_allclose(r["hoist_angle"], -p["hoist_angle"], atol=1e-4)
    np.testing.assert_allclose(r["corner_c_y"], p["corner_d_y"], atol=1e-4)
    # forces: equal except within the sharp impact instants (integrator tolerance there)
    for a, b, sign in (("rigging_1", "rigging_2", 1), ("friction_c", "friction_d", -1),
                       ("normal_c", "normal_d", 1)):
        assert np.percentile(np.abs(r[a] - sign * p[b]), 99) < 0.5, a


def test_peak_ground_force_does_not_depend_on_the_output_rate(paper_scenario, paper_result):
    """The one-way damper jumps to C |v| at touch-down; the metric must catch that jump
    whether or not an output sample falls on it."""
    a = paper_result.metrics()["peak_ground_force_N"]["value"]
    b = simulate(paper_scenario, 30.0, output_rate_hz=100).metrics()["peak_ground_force_N"]
    assert b["model_dependent"] is True
    assert b["value"] == pytest.approx(a, rel=0.03)
    assert a > paper_scenario.weight                         # impacts exceed the weight


def test_events_record_slip_onset_then_liftoff_and_the_impacts(paper_result):
    ev = paper_result.events()
    m = paper_result.metrics()
    t_lo = m["liftoff_time_s"]
    slips = [e for e in ev if e["kind"] == "slip_onset" and e["t"] < t_lo]
    assert {e["corner"] for e in slips[:2]} == {"C", "D"}    # both corners start to slide
    assert slips[0]["t"] < 1.0                              # as the hoist takes the load
    i0 = int(np.searchsorted(paper_result.t, slips[0]["t"]))
    x = paper_result["payload_x"]
    assert abs(x[i0] - x[0]) < 1e-3                          # nothing moved before it
    downs = [e for e in ev if e["kind"] == "touchdown"]
    assert all(e["t"] > t_lo for e in downs)                 # no touch-down while dragged
    assert len(downs) == m["impacts_after_liftoff"]["total"]
    assert [e["t"] for e in ev] == sorted(e["t"] for e in ev)

"""Robust event metrics (issue 13): each test fails on one of the faults it names.

* the bristle law's initial deflection must stay inside the friction cone (it once held a
  payload at 3.1 mu_s N, and round-off decided when it broke free);
* peaks (rigging tension, ground force) and contact changes are located between output
  samples, so they do not depend on the output rate (the first touch-down's 0.45 ms
  tension spike was reported 13-25 % low when sampled);
* lift-off is the load leaving the ground on the sling for good, not a hop during the
  drag (a hop made the slide 0.17 m in one run and about 1 m in the next).
"""

import numpy as np
import pytest

from liftoff import LiftScenario, simulate
from liftoff.dynamics import bristle_limit
from liftoff.result import LIFTOFF_HOLD_S, LIFTOFF_SUPPORT_S

TOLERANCES = [(1e-7, 1e-5), (float(np.nextafter(1e-7, 1.0)), 1e-5), (5e-8, 1e-6),
              (2e-7, 1e-5)]
"""(atol, rtol) of the tolerance sweeps: the default, one ulp above it, tighter, looser."""


def _over_cone():
    """A 7 kg box under an 11 kg hook 0.8 m off-centre, bristle law: holding the hook's
    side pull at rest would take 2.6 mu_s F_N."""
    return LiftScenario(offset=0.8).with_(payload={"mass": 7.0, "inertia": None},
                                          hook={"mass": 11.0}, friction={"law": "bristle"})


def _hopper():
    """A tall, heavy, narrow box on high static / low kinetic friction: it hops clear of
    the ground at about 2.5 s (sling carrying under 90 % of its weight), lands, is dragged
    on and rocks, and lifts for good at about 4.6 s."""
    return LiftScenario(offset=1.13).with_(
        payload={"mass": 59.6, "width": 0.5, "height": 0.99, "inertia": None,
                 "attach_half_span": None},
        hook={"mass": 3.1}, hoist={"speed": 0.084},
        friction={"law": "coulomb", "mu_static": 0.66, "mu_kinetic": 0.26})


def test_bristle_initial_state_is_inside_the_friction_cone():
    sc = _over_cone()
    r = simulate(sc, 1.0, output_rate_hz=1000)
    pull = abs(r["friction_c"][0] + r["friction_d"][0])
    normal = r["normal_c"][0] + r["normal_d"][0]
    assert normal > 0.3 * sc.weight                              # resting on the ground
    assert pull <= sc.friction.mu_static * normal * (1 + 1e-9)   # eq. (1): |F| <= mu_s N
    assert pull == pytest.approx(sc.friction.mu_static * normal, rel=1e-6)  # on the cone
    assert abs(r.states[0, 8]) == pytest.approx(bristle_limit(sc), rel=1e-12)
    # no stuck balance exists, so it slides towards the trolley (+x) from the start
    x = r["payload_x"] - r["payload_x"][0]
    assert x[100] > 1e-5 and np.all(np.diff(x[:100]) >= -1e-12)


@pytest.mark.parametrize("make", [_over_cone, _hopper], ids=["over-cone", "hopper"])
def test_a_tolerance_sweep_moves_liftoff_by_less_than_one_sample(make):
    sc, rate = make(), 200.0
    lifts, slides = [], []
    for atol, rtol in TOLERANCES:
        m = simulate(sc, 10.0, output_rate_hz=rate, atol=atol, rtol=rtol).metrics()
        assert m["liftoff_time_s"] is not None
        lifts.append(m["liftoff_time_s"])
        slides.append(m["slide_distance_m"])
    assert max(lifts) - min(lifts) <= 1.0 / rate
    assert max(slides) - min(slides) <= 0.01 * max(slides)


def test_peaks_are_located_between_samples(paper_scenario, paper_result):
    """The largest sling tension is a sub-millisecond spike at the first touch-down after
    lift-off.  Reference: the sampled maximum of a 20 kHz run (50 us samples)."""
    m = paper_result.metrics()
    t_peak = m["peak_rigging_tension_time_s"]
    ref = simulate(paper_scenario, t_peak + 0.05, output_rate_hz=20000)
    true = float(np.max(np.maximum(ref["rigging_1"], ref["rigging_2"])))
    sampled_1k = float(np.max(np.maximum(paper_result["rigging_1"], paper_result["rigging_2"])))
    coarse = simulate(paper_scenario, 30.0, output_rate_hz=100).metrics()
    for mm in (m, coarse):
        assert mm["peak_rigging_tension_N"] == pytest.approx(true, rel=0.005)
        assert mm["peak_rigging_tension_time_s"] == pytest.approx(t_peak, abs=1e-3)
    assert sampled_1k < 0.97 * true                           # what sampling reported
    # the spike sits at a touch-down after lift-off, not at drag onset
    downs = [e["t"] for e in paper_result.events() if e["kind"] == "touchdown"]
    assert t_peak > m["liftoff_time_s"]
    assert min(abs(t_peak - d) for d in downs) < 2e-3
    # the ground force peak and its time do not depend on the output rate either
    g1, g2 = m["peak_ground_force_N"]["value"], coarse["peak_ground_force_N"]["value"]
    assert g2 == pytest.approx(g1, rel=0.005)
    assert "peak_ground_force_N" in m["contact_law_dependent"]


def test_contact_changes_do_not_depend_on_the_output_rate(paper_scenario, paper_result):
    fine = paper_result.contact_timeline()
    coarse = simulate(paper_scenario, 30.0, output_rate_hz=50).contact_timeline()
    for k in ("C", "D"):
        assert len(coarse[k]) == len(fine[k])                 # no short contact missed
        # within 1 ms (1/20 of a 50 Hz sample; a slowly rising corner's crossing moves
        # by the integrator tolerance over its speed)
        np.testing.assert_allclose(np.array(coarse[k]), np.array(fine[k]), atol=1e-3)


def test_a_hop_during_the_drag_is_not_liftoff():
    sc = _hopper()
    r = simulate(sc, 8.0, output_rate_hz=500)
    m = r.metrics()
    t_lo = m["liftoff_time_s"]
    tl = r.contact_timeline()
    iv = sorted(tl["C"] + tl["D"])
    # the hop: both corners off for more than the 50 ms hold, well before lift-off
    gaps = [(b, a2) for (_, b), (a2, _) in zip(iv, iv[1:]) if a2 - b >= LIFTOFF_HOLD_S]
    hops = [g for g in gaps if g[1] < t_lo]
    assert hops, "the case no longer hops; the test would be vacuous"
    hop_end = hops[0][1]
    # after the hop the ground carries the payload again (impulse from the samples)
    fn = r["normal_c"] + r["normal_d"]
    k = (r.t >= hop_end) & (r.t <= t_lo)
    impulse = float(np.sum(0.5 * (fn[k][1:] + fn[k][:-1]) * np.diff(r.t[k])))
    assert impulse > 2 * LIFTOFF_SUPPORT_S * sc.weight
    # and it was dragged on: at the true lift-off it has slid most of the offset
    x_hop = float(np.interp(hops[0][0], r.t, r["payload_x"]))
    assert abs(x_hop - r["payload_x"][0]) < 0.3 * sc.offset
    assert m["slide_distance_m"] > 0.7 * sc.offset
    # at lift-off the sling carries the weight (mean over the hold window)
    w = (r.t >= t_lo) & (r.t <= t_lo + LIFTOFF_HOLD_S)
    assert np.mean(r["rigging_lift"][w]) > 0.9 * sc.weight
    # and the answer does not depend on the output rate
    m2 = simulate(sc, 8.0, output_rate_hz=100).metrics()
    assert m2["liftoff_time_s"] == pytest.approx(t_lo, abs=1e-3)
    assert m2["slide_distance_m"] == pytest.approx(m["slide_distance_m"], rel=0.005)


def test_a_payload_left_tipped_on_one_corner_never_lifts():
    """A 5.8 kg box under a 9.8 kg hook 1.23 m off-centre tips onto its leading corner
    and hangs there, the sling carrying a quarter of its weight: the old rule called its
    first hop a lift-off at 0.95 s.  (The hook outweighs what the box can anchor, so the
    initial balance warns.)"""
    sc = LiftScenario(offset=1.23).with_(
        payload={"mass": 5.8, "width": 0.62, "height": 0.43, "inertia": None,
                 "attach_half_span": None},
        hook={"mass": 9.8}, hoist={"speed": 0.056},
        friction={"law": "bristle", "mu_static": 0.56, "mu_kinetic": 0.26})
    r = simulate(sc, 10.0, output_rate_hz=200)
    assert r.metrics()["liftoff_time_s"] is None
    # physically: at the end a corner still rests on the ground and the sling carries
    # well under the weight
    assert min(r["corner_c_y"][-1], r["corner_d_y"][-1]) <= 0.0
    assert r["rigging_lift"][-1] < 0.6 * sc.weight

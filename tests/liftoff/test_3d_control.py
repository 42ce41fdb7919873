"""Auto-centring in both axes removes the diagonal slide (issue 15, item 5)."""

from pathlib import Path

import numpy as np
import pytest

from liftoff.spatial import load_scenario3d, simulate3d

DIAGONAL = Path(__file__).resolve().parents[2] / "examples" / "liftoff_diagonal.toml"


@pytest.fixture(scope="module")
def diag():
    return load_scenario3d(DIAGONAL)


@pytest.fixture(scope="module")
def uncontrolled(diag):
    r = simulate3d(diag, 30.0, output_rate_hz=100)
    assert r.success
    return r


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["feedback", "interlock", "model"])
def test_controllers_remove_the_slide_in_both_axes(diag, uncontrolled, mode):
    m0 = uncontrolled.metrics()
    ox, oz = diag.offset
    # the uncontrolled lift is dragged most of the way along both axes
    assert m0["slide_vector_m"][0] > 0.8 * ox and m0["slide_vector_m"][1] > 0.8 * oz
    assert m0["impacts_after_liftoff"]["total"] >= 5
    sc = diag.with_(control={"mode": mode})
    r = simulate3d(sc, 30.0, output_rate_hz=100)
    assert r.success
    m = r.metrics()
    assert m["liftoff_time_s"] is not None
    dx, dz = m["slide_vector_m"]
    assert abs(dx) < 0.01 * ox and abs(dz) < 0.01 * oz          # < 1 % of each component
    assert m["swing_amplitude_m"] < 0.02
    assert m["impacts_after_liftoff"]["total"] == 0
    # the pulley ends above the payload's start in both axes
    assert abs(m["trolley_travel_m"][0] + ox) < 0.02 and abs(m["trolley_travel_m"][1] + oz) < 0.02
    # each drive keeps its own limits
    c = sc.control
    assert np.max(np.abs(r["trolley_vx"])) <= c.max_velocity
    assert np.max(np.abs(r["trolley_vz"])) <= c.max_velocity
    assert np.max(np.abs(r["trolley_ax"])) <= c.max_acceleration
    assert np.max(np.abs(r["trolley_az"])) <= c.max_acceleration


def test_interlock_holds_the_hoist_while_the_rope_is_inclined(diag):
    """At t = 0 the rope is inclined by ~17 deg (diagonal offset 1.2 m under a 3.25 m
    rope): the interlock must not shorten the rope until it is within a few times
    interlock_angle of vertical."""
    sc = diag.with_(control={"mode": "interlock"})
    r = simulate3d(sc, 6.0, output_rate_hz=100)
    big = r["hoist_angle"] > 4 * sc.control.interlock_angle
    assert big[0] and big.sum() > 50
    # hoist speed below 1 % of the schedule's while inclined by more than 4 x the angle
    assert np.max(np.abs(r["hoist_rate"][big])) < 0.01 * sc.hoist.speed


def test_prescribed_trolley_and_bridge_move(diag, uncontrolled):
    """[liftoff.travel]: the pulley follows the quintic rest-to-rest profile in both axes
    (closed form: half-way at mid-time, peak speed 15/8 D/T, at rest at the ends), and a
    move that brings it over the payload before the sling takes the load cuts the drag
    (by > 20 x) and the swing (by > 4 x) against the fixed pulley."""
    ox, oz = diag.offset
    T = 4.0
    sc = diag.with_(travel={"x_distance": -ox, "z_distance": -oz, "start_time": 0.5,
                            "duration": T})
    r = simulate3d(sc, 30.0, output_rate_hz=100)
    assert r.success
    i_mid = np.searchsorted(r.t, 0.5 + T / 2)
    assert r["trolley_x"][i_mid] == pytest.approx(-ox / 2, abs=1e-9)
    assert r["trolley_z"][i_mid] == pytest.approx(-oz / 2, abs=1e-9)
    assert np.max(np.abs(r["trolley_vx"])) == pytest.approx(15 / 8 * ox / T, rel=1e-6)
    assert r["trolley_x"][-1] == pytest.approx(-ox) and r["trolley_vz"][-1] == 0.0
    m, m0 = r.metrics(), uncontrolled.metrics()
    assert m["slide_distance_m"] < m0["slide_distance_m"] / 20
    assert m["swing_amplitude_m"] < m0["swing_amplitude_m"] / 4

"""The 3-D model reduces to the 2-D model (issue 15, item 2): the proof of its equations.

With the offset along one axis and symmetric rigging, the 3-D lift stays in the vertical
plane of the offset and must reproduce the 2-D model's corner paths, tilt, hook angle,
contact forces and contact timeline to integration tolerance (both integrated at
rtol 1e-8, atol 1e-10 on the paper case).  Rotated by 90 deg about the vertical, the same
lift runs in the z-y plane on the other hook angle (chi) and must give the same numbers.
"""

import math

import numpy as np
import pytest

from liftoff import simulate
from liftoff.spatial import from_planar, simulate3d
from liftoff.spatial.dynamics import planar_state

TOL = dict(rtol=1e-8, atol=1e-10)


@pytest.fixture(scope="module")
def paper_2d(paper_scenario):
    res = simulate(paper_scenario, 30.0, output_rate_hz=1000, **TOL)
    assert res.success
    return res


def _planar_view(r3, angle):
    """2-D quantities read off a 3-D run turned by ``angle`` about the vertical."""
    c, s = math.cos(angle), math.sin(angle)
    h = lambda a, b: r3[a] * c - r3[b] * s  # noqa: E731 - coordinate along the 2-D x axis
    return {
        "corner_c_x": h("corner_cp_x", "corner_cp_z"), "corner_c_y": r3["corner_cp_y"],
        "corner_d_x": h("corner_dm_x", "corner_dm_z"), "corner_d_y": r3["corner_dm_y"],
        "tilt": r3["pitch"], "hoist_angle": r3["hoist_phi"] * c - r3["hoist_chi"] * s,
        "normal_c": r3["normal_cp"] + r3["normal_cm"], "normal_d": r3["normal_dp"]
        + r3["normal_dm"],
        "friction_c": h("friction_cp_x", "friction_cp_z") + h("friction_cm_x", "friction_cm_z"),
        "payload_x": h("payload_x", "payload_z"),
    }


@pytest.mark.slow
@pytest.mark.parametrize("legs, angle", [(2, 0.0), (4, 0.0), (4, math.pi / 2)],
                         ids=["2legs", "4legs", "4legs-rot90"])
def test_reduces_to_2d_on_the_paper_case(paper_scenario, paper_2d, legs, angle):
    sc3 = from_planar(paper_scenario, legs=legs, angle=angle)
    r3 = simulate3d(sc3, 30.0, output_rate_hz=1000, **TOL)
    assert r3.success, r3.message
    v = _planar_view(r3, angle)
    # the 3-D initial static balance is the 2-D one (same root of different equations)
    np.testing.assert_allclose(r3.states[0], planar_state(paper_2d.states[0], angle),
                               atol=1e-9)
    # corner paths within 1 um (the brief asks 0.1 mm), tilt and hook angle within 1e-6 rad
    for k in ("corner_c_x", "corner_c_y", "corner_d_x", "corner_d_y", "payload_x"):
        assert np.max(np.abs(v[k] - paper_2d[k])) < 1e-6, k
    for k in ("tilt", "hoist_angle"):
        assert np.max(np.abs(v[k] - paper_2d[k])) < 1e-6, k
    # nothing leaves the plane: out-of-plane position, roll and yaw stay at round-off
    off = r3["payload_x"] * math.sin(angle) + r3["payload_z"] * math.cos(angle)
    assert np.max(np.abs(off - off[0])) < 1e-7
    assert np.max(np.abs(r3["roll"])) < 1e-7
    assert np.max(np.abs(r3["yaw"] - r3["yaw"][0])) < 1e-7
    # each 2-D corner force is carried by its pair of 3-D corners: the pair's normal force
    # matches except within a few samples of an impact (the one-way damper's jump
    # C v at touch-down moves with the touch-down time, here by < 1 us)
    for k in ("normal_c", "normal_d", "friction_c"):
        d = np.abs(v[k] - paper_2d[k])
        assert np.percentile(d, 99.9) < 1e-2, k            # N, against loads of 100-400 N
        # (the paper case at 5 cm lands harder, up to about 900 N: the damper jump of a
        # sub-microsecond timing shift there reaches 0.3 % of the peak)
        assert np.max(d) < 5e-3 * np.max(np.abs(paper_2d[k])), k
        # the impulse of the contact force over the run agrees to 1e-5 relative
        # (trapezoidal sums of the sampled force: the impact jumps set the residue)
        imp2, imp3 = np.trapezoid(paper_2d[k], paper_2d.t), np.trapezoid(v[k], r3.t)
        assert abs(imp3 - imp2) <= 1e-5 * abs(imp2) + 1e-6, k
    # same contact timeline: lift-off within 1 ms (measured: < 1 us), same impacts
    assert abs(r3.liftoff_time() - paper_2d.liftoff_time()) < 1e-3
    m2 = paper_2d.metrics()["impacts_after_liftoff"]
    m3 = r3.metrics()["impacts_after_liftoff"]
    assert (m3["cp"], m3["cm"], m3["dp"], m3["dm"]) == (m2["C"], m2["C"], m2["D"], m2["D"])
    assert m2["total"] >= 5                        # the case does bounce (8 contacts at 5 cm)
    tl2, tl3 = paper_2d.contact_timeline(), r3.contact_timeline()
    for k2, k3 in (("C", "cp"), ("C", "cm"), ("D", "dp"), ("D", "dm")):
        a, b = np.array(tl2[k2]), np.array(tl3[k3])
        assert a.shape == b.shape
        assert np.max(np.abs(a - b)) < 1e-3


def test_bristle_law_reduces_too(paper_scenario):
    """The bristle law's 2-D tangential form reduces to the scalar one (15 s, drag and
    lift-off, with the bristle states of each corner pair equal to the 2-D corner's)."""
    sc2 = paper_scenario.with_(friction={"law": "bristle"})
    r2 = simulate(sc2, 15.0, output_rate_hz=200, **TOL)
    r3 = simulate3d(from_planar(sc2, legs=2), 15.0, output_rate_hz=200, **TOL)
    assert r2.success and r3.success
    v = _planar_view(r3, 0.0)
    for k in ("corner_c_x", "corner_c_y", "corner_d_y", "tilt", "hoist_angle"):
        assert np.max(np.abs(v[k] - r2[k])) < 1e-6, k
    # bristle deflections: state 8 (z_C) of 2-D against zeta_cp_x (17) and zeta_cm_x (19),
    # to 1e-3 of the largest deflection mu_s / sigma0 (16 um)
    zmax = sc2.friction.mu_static / sc2.friction.bristle_stiffness
    assert np.max(np.abs(r2.states[:, 8])) > 0.5 * zmax          # the bristles do deflect
    assert np.max(np.abs(r3.states[:, 17] - r2.states[:, 8])) < 1e-3 * zmax
    assert np.max(np.abs(r3.states[:, 19] - r2.states[:, 8])) < 1e-3 * zmax
    assert np.max(np.abs(r3.states[:, 18])) < 1e-4 * zmax         # no z deflection
    assert abs(r3.liftoff_time() - r2.liftoff_time()) < 1e-3


@pytest.mark.slow
def test_a_corner_bridle_reduces_to_first_order(paper_scenario, paper_2d):
    """Four legs on the box's top corners (+-a, h/2, +-0.4 m) cannot reduce exactly (the
    leg's in-plane force is not linear in its in-plane length), but with the mapping of
    from_planar (legs sqrt(l0^2 + b^2) long, K / (2 cos^2 beta) each) the lift is the 2-D
    one to 10 um (measured 1.5 um), while the naive mapping (K / 2 each, no cos^2) is off
    by the sling's extra stretch (measured 1.1 mm in corner height within 12 s)."""
    sc3 = from_planar(paper_scenario, legs=4, attach_z=0.4)
    r3 = simulate3d(sc3, 30.0, output_rate_hz=1000, **TOL)
    v = _planar_view(r3, 0.0)
    err = max(np.max(np.abs(v[k] - paper_2d[k])) for k in ("corner_c_x", "corner_c_y",
                                                              "corner_d_x", "corner_d_y"))
    assert err < 1e-5
    assert abs(r3.liftoff_time() - paper_2d.liftoff_time()) < 1e-3
    naive = sc3.with_(rigging={"stiffness": paper_scenario.rigging.stiffness / 2,
                               "damping": paper_scenario.rigging.damping / 2})
    rn = simulate3d(naive, 12.0, output_rate_hz=1000, **TOL)
    vn = _planar_view(rn, 0.0)
    n = rn.t.size
    err_n = np.max(np.abs(vn["corner_c_y"] - paper_2d["corner_c_y"][:n]))
    assert err_n > 1e-4

"""Conservation laws, closed forms and the static hold of the 3-D model (issue 15, item 3)."""

import math
from pathlib import Path

import numpy as np
import pytest

from crane_core.config import G
from liftoff.params import Friction, Ground, Hoist
from liftoff.spatial import Lift3DScenario, Payload3D, build_model3d, simulate3d
from liftoff.spatial.dynamics import hoist_schedule
from liftoff.spatial.params import Crane3D, Rigging3D, load_scenario3d

DIAGONAL = Path(__file__).resolve().parents[2] / "examples" / "liftoff_diagonal.toml"


@pytest.fixture(scope="module")
def diag_result():
    """The diagonal example, 30 s with CVODES (100 Hz output)."""
    res = simulate3d(load_scenario3d(DIAGONAL), 30.0, output_rate_hz=100)
    assert res.success, res.message
    return res


def _axis_rot(a, ang):
    a = np.asarray(a, float) / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K


@pytest.mark.slow
def test_energy_is_conserved_without_contact_damping_and_friction():
    """Damping and friction off (pulley and rigging dampers 0, ground damper 0, mu 0):
    after the hoist stops, a payload that swings as a spherical pendulum, spins and
    bounces on stiff undamped slings keeps its mechanical energy over 30 s, to 1e-5 of
    m g x 0.1 m; halving the tolerance shrinks the drift (it is the integrator's)."""
    sc = Lift3DScenario(offset=(0.5, 0.4), lift_height=0.3,
                        hoist=Hoist(speed=0.5, ramp_time=0.2),
                        crane=Crane3D(pulley_damping=0.0, bridge_pulley_damping=0.0),
                        rigging=Rigging3D(damping=0.0),
                        ground=Ground(stiffness=5e4, damping=0.0),
                        friction=Friction(mu_static=0.0, mu_kinetic=0.0))
    s0 = np.array(build_model3d(sc).s0)
    s0[13] = 0.5                                   # spin about the vertical at 0.5 rad/s
    t_stop = hoist_schedule(sc)[4]
    scale = sc.payload.mass * G * 0.1
    drifts = []
    for rtol in (1e-8, 1e-9):
        r = simulate3d(sc, t_stop + 30.0, output_rate_hz=100, rtol=rtol, atol=rtol * 1e-2,
                       initial_state=s0)
        assert r.success
        i = np.searchsorted(r.t, t_stop + 1e-9)
        E = r["energy"][i:]
        drifts.append(np.max(np.abs(E - E[0])))
        # it is a real 3-D motion: swings in both axes, yaws by more than a turn
        assert np.ptp(r["hoist_phi"][i:]) > 0.1 and np.ptp(r["hoist_chi"][i:]) > 0.1
        assert np.ptp(r["yaw"]) > 3.0                  # yaw wraps through +-180 deg
    assert drifts[0] < 1e-5 * scale
    assert drifts[1] < drifts[0]


def test_free_body_precesses_as_the_closed_form():
    """A symmetric top with a full (rotated) inertia tensor in free flight: the body-frame
    angular velocity precesses about the symmetry axis at Omega = (I3 - I1) / I1 w3, the
    world angular momentum is constant and the centre flies the parabola."""
    I1, I3 = 2.0, 3.5
    Q = _axis_rot([1.0, 2.0, -0.5], 0.7)            # principal axes turned in the body
    J = Q @ np.diag([I1, I1, I3]) @ Q.T
    a3 = Q[:, 2]
    sc = Lift3DScenario(offset=(0.0, 0.0), payload=Payload3D(inertia=J.tolist()),
                        rigging=Rigging3D(length=3.0), crane=Crane3D(trolley_height=10.0),
                        hoist=Hoist(speed=0.0))
    s0 = np.array(build_model3d(sc).s0)
    T = 1.0
    r0, v0 = np.array([0.1, 2.0, -0.2]), np.array([0.3, G * T / 2, -0.1])
    w0 = 1.5 * _axis_rot([0, 1, 0], 0.3) @ a3 + np.array([0.8, -0.4, 0.6])
    q0 = np.array([math.cos(0.4), math.sin(0.4) * 0.6, 0.0, math.sin(0.4) * 0.8])
    s0[0:3], s0[3:7], s0[9:12], s0[12:15] = r0, q0, v0, w0
    r = simulate3d(sc, T, output_rate_hz=100, rtol=1e-10, atol=1e-12, initial_state=s0)
    assert r.success
    # free flight: no corner touches, no leg pulls
    assert min(np.min(r[f"corner_{c}_y"]) for c in ("cp", "cm", "dp", "dm")) > 0.2
    assert max(np.max(r[f"sling_{j}"]) for j in ("1p", "1m", "2p", "2m")) == 0.0
    w3 = float(w0 @ a3)
    Om = (I3 - I1) / I1 * w3
    assert abs(Om * T) > 0.5                        # precesses visibly
    for k in (0, 37, 100):
        w_exp = _axis_rot(a3, Om * r.t[k]) @ w0
        np.testing.assert_allclose(r.states[k, 12:15], w_exp, atol=1e-7)
    Lw = np.column_stack([r["ang_mom_x"], r["ang_mom_y"], r["ang_mom_z"]])
    np.testing.assert_allclose(Lw, np.broadcast_to(Lw[0], Lw.shape), atol=1e-8)
    tt = r.t[:, None]
    parab = r0 + v0 * tt - 0.5 * G * tt**2 * np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(r.states[:, 0:3], parab, atol=1e-8)


def test_quaternion_norm_is_held_and_does_not_touch_the_attitude(diag_result):
    """On the 30 s diagonal case the norm drifts < 1e-7.  Started at |q| = 1.02, the
    Baumgarte term pulls it back as the closed form u(t) = 1 / (1 + (1/u0 - 1) e^(-2kt))
    for u = |q|^2, while the attitude (built from q / |q|) is the unit-quaternion run's."""
    assert np.max(np.abs(diag_result["quat_norm"] - 1.0)) < 1e-7
    sc = diag_result.scenario
    s0 = np.array(build_model3d(sc).s0)
    s1 = s0.copy()
    s1[3:7] *= 1.02
    a = simulate3d(sc, 3.0, output_rate_hz=100, rtol=1e-9, atol=1e-11, initial_state=s0)
    b = simulate3d(sc, 3.0, output_rate_hz=100, rtol=1e-9, atol=1e-11, initial_state=s1)
    k, u0 = sc.quaternion_gain, 1.02**2
    u = 1.0 / (1.0 + (1.0 / u0 - 1.0) * np.exp(-2.0 * k * b.t))
    np.testing.assert_allclose(b["quat_norm"], np.sqrt(u), atol=1e-7)
    for key in ("corner_cp_x", "corner_dm_y", "yaw", "pitch", "hook_z"):
        assert np.max(np.abs(a[key] - b[key])) < 1e-6, key


@pytest.mark.slow
def test_bristle_law_holds_a_flat_payload_under_a_diagonal_pull():
    """Resting flat, hoist stopped, the hook's weight pulls diagonally through the inclined
    rope (about 15 % of mu_s N).  From unloaded bristles the bristle law takes up the load
    with a pre-slide below mu_s / sigma0 and then holds for 30 s (no creep, no yaw); the
    regularised Coulomb law creeps > 30 x further in the same set-up."""
    base = Lift3DScenario(offset=(0.85, 0.85), hoist=Hoist(speed=0.0))
    out = {}
    for law in ("bristle", "coulomb"):
        sc = base.with_(friction={"law": law})
        s0 = np.array(build_model3d(sc).s0)
        s0[17:25] = 0.0                                   # unloaded bristles
        r = simulate3d(sc, 30.0, output_rate_hz=50, initial_state=s0)
        assert r.success
        d = np.hypot(r["payload_x"] - r["payload_x"][0], r["payload_z"] - r["payload_z"][0])
        out[law] = (d, r)
    d, r = out["bristle"]
    f = base.friction
    # the pull really is there: friction carries a horizontal load of > 10 N
    ft = sum(np.hypot(r[f"friction_{c}_x"], r[f"friction_{c}_z"]) for c in ("cp", "cm",
                                                                            "dp", "dm"))
    assert ft[-1] > 10.0
    assert np.max(d) < f.mu_static / f.bristle_stiffness
    assert abs(d[-1] - d[len(d) // 2]) < 1e-7                # no creep in the last 15 s
    assert np.max(np.abs(r["yaw"] - r["yaw"][0])) < 1e-5
    assert out["coulomb"][0][-1] > 30 * np.max(d)


@pytest.mark.parametrize("law", ["coulomb", "bristle"])
@pytest.mark.parametrize("mag, deg", [(1.0, 60.0), (1.4, 135.0), (0.2, 20.0)])
def test_static_balance_across_the_offset_plane(law, mag, deg):
    """The initial state is a static balance wherever the offset points (the fallbacks
    included: 1.0 m at 60 deg stalls the plain Newton): residual accelerations < 1e-8,
    the payload's weight carried by the corners and the sling, the hook held."""
    d = math.radians(deg)
    sc = Lift3DScenario(offset=(mag * math.cos(d), mag * math.sin(d))).with_(
        friction={"law": law})
    m = build_model3d(sc)
    sd = np.array(m.f(0.0, m.s0)).ravel()
    idx = [10, 12, 14, 15, 16] + ([9, 11, 13] if law == "bristle" else [])
    assert np.max(np.abs(sd[idx])) < 1e-8
    out = dict(zip(m.output_names, np.array(m.outputs(0.0, m.s0)).ravel()))
    normals = sum(out[f"normal_{c}"] for c in ("cp", "cm", "dp", "dm"))
    legs = [out[f"sling_{j}"] for j in ("1p", "1m", "2p", "2m")]
    assert 0.8 * sc.weight < normals < sc.weight          # the sling takes part of the hook
    assert max(legs) > 0.0
    # the hook hangs still: rope tension + leg pull balance its weight (rope carries most)
    assert 0.5 * sc.hook.mass * G < out["hoist_tension"] < 2.0 * sc.hook.mass * G

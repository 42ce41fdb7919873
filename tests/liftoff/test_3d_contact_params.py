"""The 2-D tangential friction forms (crane_core.contact) and the 3-D scenario's
validation (issue 15, items 1 and 5)."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from crane_core import contact
from liftoff import ConfigError
from liftoff.params import Friction
from liftoff.spatial import (Lift3DScenario, Payload3D, from_planar, load_any_scenario,
                             scenario3d_from_dict)

F = Friction()
_v = st.floats(-2.0, 2.0).filter(lambda v: abs(v) > 1e-9)


@settings(max_examples=60, deadline=None)
@given(v=_v, n=st.floats(0.0, 1e4), z=st.floats(-1.5e-5, 1.5e-5))
def test_2d_forms_reduce_to_the_scalar_laws(v, n, z):
    """At v2 = z2 = 0 the 2-D forms are the scalar laws (to rounding)."""
    f1, f2 = contact.coulomb_friction_2d(v, 0.0, n, F.mu_static, F.mu_kinetic,
                                         F.stribeck_velocity, F.reg_velocity)
    f0 = contact.coulomb_friction(v, n, F.mu_static, F.mu_kinetic, F.stribeck_velocity,
                                  F.reg_velocity)
    assert float(f2) == 0.0 and math.isclose(float(f1), float(f0), rel_tol=1e-12, abs_tol=1e-12)
    b1, b2, zd1, zd2 = contact.bristle_friction_2d(v, 0.0, z, 0.0, n, F.mu_static,
                                                   F.mu_kinetic, F.stribeck_velocity,
                                                   F.bristle_stiffness, F.bristle_damping)
    b0, zd0 = contact.bristle_friction(v, z, n, F.mu_static, F.mu_kinetic, F.stribeck_velocity,
                                       F.bristle_stiffness, F.bristle_damping)
    assert float(b2) == 0.0 and float(zd2) == 0.0
    assert math.isclose(float(b1), float(b0), rel_tol=1e-12, abs_tol=1e-9)
    assert math.isclose(float(zd1), float(zd0), rel_tol=1e-12, abs_tol=1e-15)


@settings(max_examples=60, deadline=None)
@given(v=st.floats(1e-6, 3.0), ang=st.floats(-math.pi, math.pi), n=st.floats(1.0, 1e4))
def test_coulomb_2d_is_isotropic_and_opposes_the_slip(v, ang, n):
    """Any slip direction: the force is antiparallel to the slip, with the scalar law's
    magnitude mu(|v|) N tanh(|v| / v_reg) <= mu_s N."""
    v1, v2 = v * math.cos(ang), v * math.sin(ang)
    f1, f2 = (float(x) for x in contact.coulomb_friction_2d(
        v1, v2, n, F.mu_static, F.mu_kinetic, F.stribeck_velocity, F.reg_velocity))
    mag = float(contact.stribeck_coefficient(v, F.mu_static, F.mu_kinetic,
                                             F.stribeck_velocity)) * n * math.tanh(
        v / F.reg_velocity)
    assert math.isclose(math.hypot(f1, f2), mag, rel_tol=1e-10)
    assert f1 * v2 - f2 * v1 == pytest.approx(0.0, abs=1e-9 * n)        # parallel
    assert f1 * v1 + f2 * v2 < 0                                         # opposing
    assert math.hypot(f1, f2) <= F.mu_static * n * (1 + 1e-12)


def test_bristle_2d_steady_sliding_gives_the_envelope_in_any_direction():
    """Steady sliding (z_dot = 0): |F| = mu(|v|) N, antiparallel to v."""
    for ang in (0.3, 2.0, -2.6):
        v = 0.2
        v1, v2 = v * math.cos(ang), v * math.sin(ang)
        mu = float(contact.stribeck_coefficient(v, F.mu_static, F.mu_kinetic,
                                                F.stribeck_velocity))
        zs = mu / F.bristle_stiffness                   # steady deflection magnitude
        z1, z2 = zs * math.cos(ang), zs * math.sin(ang)
        f1, f2, zd1, zd2 = (float(x) for x in contact.bristle_friction_2d(
            v1, v2, z1, z2, 100.0, F.mu_static, F.mu_kinetic, F.stribeck_velocity,
            F.bristle_stiffness, F.bristle_damping))
        assert abs(zd1) < 1e-12 and abs(zd2) < 1e-12
        assert math.isclose(math.hypot(f1, f2), mu * 100.0, rel_tol=1e-10)
        assert f1 * v1 + f2 * v2 < 0


def test_2d_forms_have_finite_jacobians_at_rest():
    v = ca.SX.sym("v", 2)
    f = ca.vertcat(*contact.coulomb_friction_2d(v[0], v[1], 100.0, F.mu_static, F.mu_kinetic,
                                                F.stribeck_velocity, F.reg_velocity))
    J = np.array(ca.Function("J", [v], [ca.jacobian(f, v)])([0.0, 0.0]))
    assert np.all(np.isfinite(J))
    # the slope at rest is the scalar law's mu_s N / v_reg, isotropic
    np.testing.assert_allclose(J, -np.eye(2) * F.mu_static * 100.0 / F.reg_velocity,
                               rtol=1e-9)


# ----------------------------------------------------------------- scenario
def test_defaults_match_the_2d_paper_case_in_totals():
    sc = Lift3DScenario()
    assert sc.static_penetration == pytest.approx(40 * 9.81 / (4 * 5e4))
    assert 4 * sc.ground.stiffness == pytest.approx(2 * 1e5)          # Table 1, two corners
    assert sc.offset_magnitude == pytest.approx(1.2, abs=0.003)
    J = Payload3D().inertia_matrix
    assert J[2, 2] == pytest.approx(40 * (1.2**2 + 0.3**2) / 12)       # the 2-D inertia


def test_toml_round_trip_and_scalar_offset_stays_2d(tmp_path):
    sc = Lift3DScenario(offset=(0.4, -0.7), initial_yaw=math.radians(30),
                        payload=Payload3D(inertia=[[3, 0.1, 0], [0.1, 7, 0.2], [0, 0.2, 5]]))
    again = scenario3d_from_dict(sc.to_dict())
    assert again == sc
    p = tmp_path / "a.toml"
    p.write_text("[liftoff]\noffset = 1.0\n")
    assert type(load_any_scenario(p)).__name__ == "LiftScenario"
    p.write_text("[liftoff]\noffset = [1.0, 0.5]\n")
    assert type(load_any_scenario(p)).__name__ == "Lift3DScenario"


@pytest.mark.parametrize("data, key", [
    ({"offset": [1.0]}, "liftoff.offset"),
    ({"offset": [1.0, "a"]}, "liftoff.offset[1]"),
    ({"offset": [1.0, 80.0]}, "liftoff.offset[1]"),
    ({"offset": [1, 0], "payload": {"depth": -1}}, "liftoff.payload.depth"),
    ({"offset": [1, 0], "payload": {"inertia": [1, 1, 5]}}, "liftoff.payload.inertia"),
    ({"offset": [1, 0], "payload": {"inertia": [[1, 2, 0], [0, 1, 0], [0, 0, 1]]}},
     "liftoff.payload.inertia"),
    ({"offset": [1, 0], "payload": {"inertia": [1, -1, 1]}}, "liftoff.payload.inertia"),
    ({"offset": [1, 0], "rigging": {"legs": 3}}, "liftoff.rigging.legs"),
    ({"offset": [1, 0], "rigging": {"legs": 2, "attach_z": 0.2}}, "liftoff.rigging.attach_z"),
    ({"offset": [1, 0], "rigging": {"attach_x": 0.9}}, "liftoff.rigging.attach_x"),
    ({"offset": [1, 0], "rigging": {"length": 0.5}}, "liftoff.rigging.length"),
    ({"offset": [1, 0], "crane": {"bridge_axis": "y"}}, "liftoff.crane.bridge_axis"),
    ({"offset": [1, 0], "hook": {"damping": 1.0}}, "liftoff.hook.damping"),
    ({"offset": [1, 0], "travel": {"duration": 0}}, "liftoff.travel.duration"),
    ({"offset": [1, 0], "travel": {"x_distance": 1}, "control": {"mode": "feedback"}},
     "liftoff.travel"),
    ({"offset": [1, 0], "initial_yaw_deg": 270}, "liftoff.initial_yaw_deg"),
    ({"offset": [1, 0], "payload": {"colour": 1}}, "liftoff.payload.colour"),
    ({"offset": [1, 0], "ground": {"stiffness": 0}}, "liftoff.ground.stiffness"),
])
def test_bad_input_names_the_key(data, key):
    with pytest.raises(ConfigError) as ei:
        scenario3d_from_dict(data)
    assert key in str(ei.value)


def test_from_planar_maps_per_corner_and_per_leg_values(paper_scenario):
    s2 = paper_scenario
    for legs, k in ((2, 1.0), (4, 0.5)):
        s3 = from_planar(s2, legs=legs)
        assert s3.ground.stiffness * 2 == s2.ground.stiffness
        assert s3.ground.damping * 2 == s2.ground.damping
        assert s3.rigging.stiffness == k * s2.rigging.stiffness
        assert s3.rigging.attach_z == 0.0 and s3.rigging.attach_x == s2.payload.attach_half_span
        assert s3.payload.inertia_matrix[2, 2] == s2.payload.inertia
        assert s3.offset == (s2.offset, -0.0) or s3.offset == (s2.offset, 0.0)

"""The contact and friction laws of liftoff.contact (eqs. 1-5) as functions of CasADi symbols."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from crane_core import contact

K, C = 1e5, 4.5e4
MU_S, MU_K, V_M = 0.316, 0.169, 0.9

_d, _dd = ca.SX.sym("d"), ca.SX.sym("dd")
FN = ca.Function("fn", [_d, _dd], [contact.normal_force(_d, _dd, K, C)])
_v, _n, _z = ca.SX.sym("v"), ca.SX.sym("n"), ca.SX.sym("z")
FC = ca.Function("fc", [_v, _n], [contact.coulomb_friction(_v, _n, MU_S, MU_K, V_M, 1e-3)])
_fb, _zd = contact.bristle_friction(_v, _z, _n, MU_S, MU_K, V_M, 2e4, 150.0)
FB = ca.Function("fb", [_v, _z, _n], [_fb, _zd])


def fn(d, dd):
    return float(FN(d, dd))


def test_normal_law_values():
    assert fn(0.001, -1.0) == 0.0                       # above ground: nothing (eq. 3)
    assert fn(-0.002, 0.0) == pytest.approx(K * 0.002)  # spring only at rest
    # moving down while penetrating: the damper pushes up (eq. 4 corrected, ERRATA)
    assert fn(-0.002, -0.01) == pytest.approx(K * 0.002 + C * 0.01)
    # moving up: the one-way damper is off, it does not hold the body down
    assert fn(-0.002, +0.01) == pytest.approx(K * 0.002)
    # as printed, eq. (4) would give K*0.002 - C*0.01 < 0 here: a pull into the ground
    assert fn(-0.0001, -0.5) > 0.0


@settings(max_examples=300, deadline=None)
@given(st.floats(-0.05, 0.05), st.floats(-5.0, 5.0))
def test_ground_never_pulls(d, dd):
    f = fn(d, dd)
    assert f >= 0.0
    if d > 0:
        assert f == 0.0


@settings(max_examples=300, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(0.0, 1000.0))
def test_coulomb_opposes_slip_within_envelope(v, n):
    f = float(FC(v, n))
    assert f * v <= 0.0                                 # dissipative
    mu = MU_K + (MU_S - MU_K) * np.exp(-abs(v) / V_M)
    assert abs(f) <= mu * n * (1 + 1e-12)               # bounded by the Stribeck envelope


def test_stribeck_envelope_limits():
    mu = ca.Function("mu", [_v], [contact.stribeck_coefficient(_v, MU_S, MU_K, V_M)])
    assert float(mu(0.0)) == pytest.approx(MU_S)
    assert float(mu(50.0)) == pytest.approx(MU_K, abs=1e-12)
    assert float(mu(V_M)) == pytest.approx(MU_K + (MU_S - MU_K) / np.e)
    # sliding well above v_reg: Coulomb force is mu(v) N
    assert float(FC(0.5, 100.0)) == pytest.approx(-100.0 * float(mu(0.5)), rel=1e-9)


@pytest.mark.parametrize("v", [1e-3, 0.05, 0.9, 3.0])
def test_bristle_steady_sliding_follows_the_same_envelope(v):
    mu = MU_K + (MU_S - MU_K) * np.exp(-v / V_M)
    z_ss = mu / 2e4                                      # z_dot = 0
    f, zd = (float(x) for x in FB(v, z_ss, 200.0))
    assert zd == pytest.approx(0.0, abs=1e-12)
    assert f == pytest.approx(-mu * 200.0, rel=1e-9)


def test_no_normal_force_no_friction():
    assert float(FC(0.3, 0.0)) == 0.0
    assert float(FB(0.3, 1e-5, 0.0)[0]) == 0.0


def test_dispatch_rejects_unknown_law():
    from liftoff.params import Friction
    with pytest.raises(ValueError, match="not one of"):
        contact.friction_force("viscous", _v, _z, _n, Friction())

"""Closed-chain geometry (eq. 8 corrected): round trips, branch, rates vs finite differences."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from laydown_opt import ReachabilityError
from laydown_opt.model import geometry as geo

L, H = 10.0, 12.0


def _grid():
    phi = np.radians(np.linspace(1.0, 90.0, 60))[:, None]
    s = np.linspace(0.0, 1.0, 80)[None, :]
    theta = np.radians(-85.0) + (phi - np.radians(0.5) - np.radians(-85.0)) * s
    return np.broadcast_to(phi, theta.shape), theta


def test_forward_map_satisfies_corrected_eq8():
    phi, theta = _grid()
    x, l = geo.config_from_angles(phi, theta, L, H)
    assert_allclose(L * np.cos(phi) + l * np.cos(theta) - H, 0.0, atol=1e-9)
    assert_allclose(L * np.sin(phi) + l * np.sin(theta) - x, 0.0, atol=1e-9)
    assert np.all(l > 0)


def test_round_trip_angles_config_angles():
    phi, theta = _grid()
    x, l = geo.config_from_angles(phi, theta, L, H)
    phi2, theta2 = geo.angles_from_config(x, l, L, H)
    assert_allclose(phi2, phi, atol=1e-9)
    assert_allclose(theta2, theta, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-5.0, 25.0), l=st.floats(2.5, 20.0), Lp=st.floats(1.0, 10.0),
       dH=st.floats(0.5, 10.0))
def test_round_trip_config_angles_config(x, l, Lp, dH):
    Hp = Lp + dH
    if not geo.reachable(x, l, Lp, Hp):
        return
    phi, theta = geo.angles_from_config(x, l, Lp, Hp)
    assert theta < phi + 1e-12  # the stable branch (Figure 14)
    if not (theta < phi and abs(theta) < math.pi / 2):
        return
    x2, l2 = geo.config_from_angles(phi, theta, Lp, Hp)
    assert_allclose([x2, l2], [x, l], rtol=1e-9, atol=1e-9)


def test_stable_branch_is_chosen_of_the_two_triangles():
    """Both (phi, theta) and its mirror about OQ close the chain; the one with theta < phi wins."""
    x, l = 4.0, 5.0
    phi, theta = geo.angles_from_config(x, l, L, H)
    assert theta < phi
    alpha = math.atan2(x, H)
    phi_mirror = 2 * alpha - float(phi)  # OP reflected about OQ
    px, py = L * math.sin(phi_mirror), L * math.cos(phi_mirror)
    assert math.hypot(x - px, H - py) == pytest.approx(l)
    theta_mirror = math.atan2(x - px, H - py)
    assert theta_mirror > phi_mirror  # unstable configuration of Figure 14


@pytest.mark.parametrize("x,l", [(0.0, 1.0),     # cable too short: D = H > L + l
                                 (30.0, 5.0),     # trolley too far: D > L + l
                                 (0.0, 30.0),     # cable too long: l > L + D
                                 (3.0, -1.0),     # negative length
                                 (float("nan"), 5.0)])
def test_unreachable_configuration_raises_clear_error(x, l):
    assert not geo.reachable(x, l, L, H)
    with pytest.raises(ReachabilityError, match="not reachable"):
        geo.angles_from_config(x, l, L, H)
    with pytest.raises(ReachabilityError, match="not reachable"):
        geo.chain_state(x, 0.0, 0.0, l, 0.0, 0.0, L, H)


@pytest.mark.parametrize("phi_deg,theta_deg", [(30, 30), (30, 40), (30, -90), (30, -95)])
def test_unstable_or_infinite_angles_raise(phi_deg, theta_deg):
    with pytest.raises(ReachabilityError, match="stable"):
        geo.config_from_angles(math.radians(phi_deg), math.radians(theta_deg), L, H)


def _trajectory(t, phi0=math.radians(30), theta0=math.radians(5)):
    x0, l0 = geo.config_from_angles(phi0, theta0, L, H)
    x = x0 + 0.8 * np.sin(0.7 * t) + 0.1 * t
    l = l0 + 0.5 * (1 - np.cos(0.9 * t)) - 0.05 * t
    xd = 0.8 * 0.7 * np.cos(0.7 * t) + 0.1
    ld = 0.5 * 0.9 * np.sin(0.9 * t) - 0.05
    xdd = -0.8 * 0.49 * np.sin(0.7 * t)
    ldd = 0.5 * 0.81 * np.cos(0.9 * t)
    return x, xd, xdd, l, ld, ldd


def test_rates_and_accelerations_match_finite_differences():
    t = np.linspace(0.0, 6.0, 61)
    h = 1e-4
    cs = geo.chain_state(*_trajectory(t), L, H)
    pp, tp = geo.angles_from_config(*_trajectory(t + h)[0::3], L, H)
    pm, tm = geo.angles_from_config(*_trajectory(t - h)[0::3], L, H)
    p0, t0 = cs["phi"], cs["theta"]
    assert_allclose(cs["phi_dot"], (pp - pm) / (2 * h), atol=1e-7)
    assert_allclose(cs["theta_dot"], (tp - tm) / (2 * h), atol=1e-7)
    assert_allclose(cs["phi_ddot"], (pp - 2 * p0 + pm) / h**2, atol=2e-5)
    assert_allclose(cs["theta_ddot"], (tp - 2 * t0 + tm) / h**2, atol=2e-5)
    assert np.ptp(cs["phi_ddot"]) > 0.01  # the test trajectory is not trivial


def test_rates_satisfy_differentiated_closure():
    t = np.linspace(0.0, 6.0, 25)
    x, xd, xdd, l, ld, ldd = _trajectory(t)
    cs = geo.chain_state(x, xd, xdd, l, ld, ldd, L, H)
    phi, th, pd, thd = cs["phi"], cs["theta"], cs["phi_dot"], cs["theta_dot"]
    # d/dt of eq. (8): velocity of P from the payload equals velocity of P from the trolley
    vp_payload = np.stack([L * np.cos(phi) * pd, -L * np.sin(phi) * pd])
    vp_cable = np.stack([xd - ld * np.sin(th) - l * np.cos(th) * thd,
                         -ld * np.cos(th) + l * np.sin(th) * thd])
    assert_allclose(vp_payload, vp_cable, atol=1e-10)


def test_fully_stretched_chain_is_not_nan():
    """x = 0, l = H - L (standing payload, vertical cable): acos argument rounds past 1."""
    Lp, Hp = 1.0, 1.0 + 2.6273497303395628
    phi, theta = geo.angles_from_config(0.0, Hp - Lp, Lp, Hp)
    assert phi == pytest.approx(0.0, abs=1e-6) and theta == pytest.approx(0.0, abs=1e-6)

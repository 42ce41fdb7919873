"""Controllers under real sensing: measurement noise, sensor delay and the feedback loop's
delay margin (issue 13, item 4)."""

import math

import casadi as ca
import numpy as np
import pytest

from liftoff import ConfigError, ControlSettings, G, simulate
from liftoff.control import _pade_delay, angle_noise, feedback_delay_margin
from liftoff.model import build_model


@pytest.mark.parametrize("data, match", [
    ({"angle_noise_deg": 5.0}, r"liftoff\.control\.angle_noise_deg = 5\.0 .*deg"),
    ({"sensor_delay": -0.1}, r"liftoff\.control\.sensor_delay = -0\.1 .*\[0, 2\]"),
    ({"noise_bandwidth": 0.1}, r"liftoff\.control\.noise_bandwidth = 0\.1 .*Hz"),
    ({"noise_seed": 1.5}, r"liftoff\.control\.noise_seed = 1\.5 .*integer"),
])
def test_bad_sensing_values_name_their_key(data, match):
    with pytest.raises(ConfigError, match=match):
        ControlSettings.from_dict({"mode": "feedback", **data})


def test_sensing_keys_round_trip():
    c = ControlSettings.from_dict({"mode": "feedback", "angle_noise_deg": 0.1,
                                   "sensor_delay": 0.1, "noise_seed": 3})
    assert c.angle_noise == pytest.approx(math.radians(0.1))
    assert ControlSettings.from_dict(c.to_dict()) == c


def test_angle_noise_has_the_requested_rms_and_band():
    c = ControlSettings(mode="feedback", angle_noise=math.radians(0.1), noise_bandwidth=5.0)
    t = np.linspace(0.0, 600.0, 600001)
    n, nd = (np.asarray(v, dtype=float).ravel() for v in angle_noise(t, c))
    assert np.sqrt(np.mean(n**2)) == pytest.approx(c.angle_noise, rel=0.1)
    # its derivative is the derivative (checked by differences)
    np.testing.assert_allclose(np.gradient(n, t)[1:-1], nd[1:-1], atol=1e-3 * np.abs(nd).max())
    # band-limited: |n'| / |n| at most 2 pi x bandwidth
    assert np.sqrt(np.mean(nd**2)) / np.sqrt(np.mean(n**2)) < 2 * np.pi * 5.0
    other = angle_noise(t[:1000], ControlSettings(mode="feedback", angle_noise=c.angle_noise,
                                                  noise_bandwidth=5.0, noise_seed=1))[0]
    assert not np.allclose(np.asarray(other, float).ravel(), n[:1000])
    zero = angle_noise(t[:10], ControlSettings(mode="feedback"))[0]
    assert np.all(np.asarray(zero, float) == 0.0)


@pytest.mark.parametrize("wT", [0.3, 1.0])
def test_pade_delay_delays_a_sinusoid(wT):
    """Steady state of the second-order Pade delay: unit gain (all-pass) and the phase of
    the pure delay omega T (within 1 deg at omega T = 1)."""
    T, w = 0.2, wT / 0.2
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2)
    u, ud = ca.sin(w * t), w * ca.cos(w * t)
    y, _, xdot = _pade_delay(u, ud, x, T)
    grid = np.linspace(0.0, 40.0, 4001)
    F = ca.integrator("pade", "cvodes", {"t": t, "x": x, "ode": xdot}, 0.0, list(grid[1:]),
                      {"abstol": 1e-11, "reltol": 1e-10})
    X = np.hstack([np.zeros((2, 1)), np.array(F(x0=[0, 0])["xf"])])
    yf = ca.Function("y", [t, x], [y])
    out = np.array([float(yf(tk, X[:, k])) for k, tk in enumerate(grid)])
    late = grid > 20.0
    exact = np.sin(w * (grid[late] - T))
    assert np.max(np.abs(out[late])) == pytest.approx(1.0, abs=2e-3)
    phase_err = np.max(np.abs(out[late] - exact))          # ~ amplitude x phase error
    assert phase_err < math.radians(1.0) * (1 if wT <= 1.0 else 3)


def test_delay_margin_formula_matches_the_closed_form_without_drive_lag():
    """Without drive lag G(s) = k s / (s^2 + w0^2): crossovers w = (+-k + sqrt(k^2 + 4 w0^2))
    / 2, phase +90 deg below w0 and -90 deg above, so T = 3 pi / (2 w1) or pi / (2 w2)."""
    k, ell = 2.0, 4.0
    w0 = math.sqrt(G / ell)
    w1 = (-k + math.sqrt(k * k + 4 * w0 * w0)) / 2
    w2 = (k + math.sqrt(k * k + 4 * w0 * w0)) / 2
    expect = min(1.5 * math.pi / w1, 0.5 * math.pi / w2)
    got = feedback_delay_margin(k, ell, 1e-9)
    assert got["stable_at_zero_delay"]
    assert got["margin_s"] == pytest.approx(expect, rel=1e-6)
    # a drive lag only adds phase lag: the margin shrinks
    assert feedback_delay_margin(k, ell, 0.3)["margin_s"] < got["margin_s"]


def _linearised_margin(sc, s_eq, t_eq):
    def max_re(T):
        s = sc.with_(control={"mode": "feedback", "sensor_delay": T})
        x = np.concatenate([s_eq, [s_eq[3] * T**2 / 12.0, 0.0]])
        ev = np.linalg.eigvals(np.array(build_model(s).jac(t_eq, x)))
        return ev[np.abs(ev) > 1e-6].real.max()

    lo, hi = 0.05, 1.0
    assert max_re(lo) < 0 < max_re(hi)
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if max_re(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.slow
def test_simulated_feedback_loses_stability_at_the_linearised_delay_margin(paper_scenario):
    """The full model linearised at the hanging equilibrium (contacts off, Pade delay)
    predicts the delay at which the Figure 2 loop goes unstable; the simulation must
    agree: the swing after lift-off decays at 0.7 of that delay and grows at 1.4."""
    sc = paper_scenario
    t_eq = 40.0
    s_eq = simulate(sc.with_(control={"mode": "feedback"}), t_eq, 10.0).states[-1]
    T_lin = _linearised_margin(sc, s_eq, t_eq)
    assert 0.1 < T_lin < 0.6
    growth = {}
    for f in (0.7, 1.4):
        r = simulate(sc.with_(control={"mode": "feedback", "sensor_delay": f * T_lin}), 40.0,
                     50.0)
        tl = r.metrics()["liftoff_time_s"]
        assert tl is not None
        e, t = r["payload_x"] - r["trolley_x"], r.t
        early = np.max(np.abs(e[(t > tl + 2) & (t < tl + 8)]))
        late = np.max(np.abs(e[t > t[-1] - 6]))
        growth[f] = late / early
    assert growth[0.7] < 1.0 < growth[1.4]

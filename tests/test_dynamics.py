"""Inverse dynamics (eqs. 9-13 corrected) against independent checks.

* the static forms (18) with the ERRATA correction of T;
* a forward Newton-Euler simulation of the pinned rod driven by the cable force the inverse
  dynamics returns (moment as the 2-D cross product r_P x F, not the sin(phi - theta) form);
* Newton's law for the centre of mass with a_G from finite differences of r_G(t);
* an energy balance: the work of the cable force equals the change of kinetic + potential
  energy (the fixed pivot does no work).
Each is run for the uniform beam and for a non-uniform payload.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import cumulative_trapezoid, solve_ivp

from laydown_opt import Payload
from laydown_opt.config import G
from laydown_opt.model import dynamics, geometry

H = 12.0
UNIFORM = Payload(8400.0, 10.0, 0.6)
NON_UNIFORM = Payload(8400.0, 10.0, 0.6, com_distance=3.5,
                      inertia_about_pivot=8400.0 * (3.5**2 + 2.1**2))
PAYLOADS = pytest.mark.parametrize("p", [UNIFORM, NON_UNIFORM], ids=["uniform", "non_uniform"])


def _trajectory(t, p, phi0=math.radians(30), theta0=math.radians(-3)):
    x0, l0 = geometry.config_from_angles(phi0, theta0, p.length, H)
    w1, w2 = 0.6, 0.45
    x = x0 + 1.2 * np.sin(w1 * t)
    l = l0 + 0.8 * (1 - np.cos(w2 * t))
    return (x, 1.2 * w1 * np.cos(w1 * t), -1.2 * w1**2 * np.sin(w1 * t),
            l, 0.8 * w2 * np.sin(w2 * t), 0.8 * w2**2 * np.cos(w2 * t))


def test_static_case_reduces_to_corrected_eq18():
    phi = np.radians(np.linspace(5, 90, 40))[:, None]
    theta = np.radians(np.linspace(-80, 0, 30))[None, :]
    f = dynamics.static_forces(UNIFORM, phi, theta)
    mg, s = UNIFORM.mass * G, np.sin(phi - theta)
    assert_allclose(f["T"], mg * np.sin(phi) / (2 * s), rtol=1e-12)
    assert_allclose(f["F_i"], -mg * np.sin(theta) * np.sin(phi) / (2 * s), rtol=1e-12, atol=1e-8)
    assert_allclose(f["F_j"], mg * (np.sin(phi) * np.cos(theta) - 2 * np.cos(phi) * np.sin(theta))
                    / (2 * s), rtol=1e-12, atol=1e-8)


@PAYLOADS
def test_motor_and_angle_front_ends_agree(p):
    t = np.linspace(0, 5, 30)
    ev = dynamics.evaluate(p, H, *_trajectory(t, p))
    ea = dynamics.evaluate_angles(p, ev["phi"], ev["phi_dot"], ev["phi_ddot"], ev["theta"])
    for k in ("T", "F_i", "F_j"):
        assert_allclose(ea[k], ev[k], rtol=1e-12)


@PAYLOADS
def test_forward_newton_euler_simulation_reproduces_the_motion(p):
    """Drive the pinned rod with the cable force vector from the inverse dynamics."""
    t_end = 6.0
    t = np.linspace(0.0, t_end, 4001)
    ev = dynamics.evaluate(p, H, *_trajectory(t, p))
    Fx = ev["T"] * np.sin(ev["theta"])
    Fy = ev["T"] * np.cos(ev["theta"])

    def rhs(tt, y):
        phi, omega = y  # omega = phi_dot (clockwise)
        fx, fy = np.interp(tt, t, Fx), np.interp(tt, t, Fy)
        rp = p.length * np.array([math.sin(phi), math.cos(phi)])
        rg = p.com_distance * np.array([math.sin(phi), math.cos(phi)])
        tau_ccw = rp[0] * fy - rp[1] * fx + rg[0] * (-p.mass * G)  # r x F, z component
        return [omega, -tau_ccw / p.inertia_about_pivot]

    # Interpolating the force linearly between 4001 samples limits the accuracy.
    sol = solve_ivp(rhs, (0.0, t_end), [ev["phi"][0], ev["phi_dot"][0]], t_eval=t[::200],
                    rtol=1e-10, atol=1e-12, max_step=0.01)
    assert sol.success
    assert_allclose(sol.y[0], ev["phi"][::200], atol=1e-5)
    assert_allclose(sol.y[1], ev["phi_dot"][::200], atol=1e-5)
    assert np.ptp(ev["phi"]) > math.radians(5)


@PAYLOADS
def test_pivot_reactions_satisfy_newton_for_the_centre_of_mass(p):
    """Sum of forces = m a_G with a_G by finite differences of r_G(t) (not eq. 10)."""
    t = np.linspace(0.5, 5.0, 40)
    h = 1e-3
    ev = dynamics.evaluate(p, H, *_trajectory(t, p))

    def r_g(tt):
        x, _, _, l, _, _ = _trajectory(tt, p)
        phi, _ = geometry.angles_from_config(x, l, p.length, H)
        return p.com_distance * np.stack([np.sin(phi), np.cos(phi)])

    a_g = (r_g(t + h) - 2 * r_g(t) + r_g(t - h)) / h**2
    fx = ev["F_i"] + ev["T"] * np.sin(ev["theta"])
    fy = ev["F_j"] + ev["T"] * np.cos(ev["theta"]) - p.mass * G
    scale = p.mass * G
    assert_allclose(fx / scale, p.mass * a_g[0] / scale, atol=1e-6)
    assert_allclose(fy / scale, p.mass * a_g[1] / scale, atol=1e-6)


@PAYLOADS
def test_energy_balance_work_of_cable_equals_energy_change(p):
    t = np.linspace(0.0, 6.0, 6001)
    traj = _trajectory(t, p)
    ev = dynamics.evaluate(p, H, *traj)
    phi, pd = ev["phi"], ev["phi_dot"]
    v_p = p.length * pd * np.stack([np.cos(phi), -np.sin(phi)])  # velocity of P
    power = ev["T"] * (np.sin(ev["theta"]) * v_p[0] + np.cos(ev["theta"]) * v_p[1])
    work = cumulative_trapezoid(power, t, initial=0.0)
    energy = 0.5 * p.inertia_about_pivot * pd**2 + p.mass * G * p.com_distance * np.cos(phi)
    swing = np.ptp(energy)
    assert swing > 1e3  # the motion exchanges real energy
    assert_allclose(work, energy - energy[0], atol=1e-5 * swing)


def test_non_uniform_payload_changes_the_forces():
    phi, theta = math.radians(40), math.radians(5)
    a = dynamics.static_forces(UNIFORM, phi, theta)
    b = dynamics.static_forces(NON_UNIFORM, phi, theta)
    # Static tension scales with the centre-of-mass distance: T = m g d sin phi / (L sin(phi-theta))
    assert float(b["T"] / a["T"]) == pytest.approx(3.5 / 5.0)
    # and the inertia only enters through phi_ddot
    ea = dynamics.evaluate_angles(NON_UNIFORM, phi, 0.0, 0.1, theta)
    assert float(b["T"] - ea["T"]) == pytest.approx(
        NON_UNIFORM.inertia_about_pivot * 0.1 / (10.0 * math.sin(phi - theta)))


def test_large_arrays_take_the_numpy_translation_with_the_same_values(monkeypatch):
    """``call_vectorised`` runs arrays of NUMPY_MIN_SAMPLES points and more through the
    numpy translation of the function's instructions: per point the same forces as CasADi's
    mapped VM (to round-off), and the translation is what ran."""
    from laydown_opt import load_task

    task = load_task("examples/ingot.toml")
    rng = np.random.default_rng(3)
    n = 2 * geometry.NUMPY_MIN_SAMPLES
    phi = rng.uniform(0.1, 1.4, n)
    theta = phi * rng.uniform(0.0, 0.6, n)
    x, l_ = geometry.config_from_angles(phi, theta, task.payload.length,
                                        task.crane.trolley_height)
    args = (x, rng.normal(0, 0.2, n), rng.normal(0, 0.2, n), l_, rng.normal(0, 0.2, n),
            rng.normal(0, 0.2, n))
    calls = []
    real = geometry._numpy_version

    def spy(f):
        calls.append(f.name())
        return real(f)

    monkeypatch.setattr(geometry, "_numpy_version", spy)
    fast = dynamics.evaluate(task.payload, task.crane.trolley_height, *args)
    assert "motor_forces" in calls
    monkeypatch.setattr(geometry, "NUMPY_MIN_SAMPLES", 10**12)
    calls.clear()
    ref = dynamics.evaluate(task.payload, task.crane.trolley_height, *args)
    assert not calls
    for k in ("phi", "theta", "phi_ddot", "T", "F_i", "F_j"):
        np.testing.assert_allclose(fast[k], ref[k], rtol=1e-12, atol=1e-9 * task.payload.mass)

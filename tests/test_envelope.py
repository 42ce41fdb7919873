"""Static closed forms vs the numeric force balance, ERRATA facts, and the dynamic envelope."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from laydown_opt import AxisLimits, Crane, LaydownSpec, LaydownTask, Limits, Margins, Payload
from laydown_opt.config import G
from laydown_opt.model import dynamics, geometry
from laydown_opt.model import envelope as env

D = math.radians


def _task(mu=0.6, rho=0.5, inertia=None, vel=0.5, acc=0.3, L=10.0, H=12.0):
    if inertia is None and rho != 0.5:  # a slender rod of the same length, shifted mass
        inertia = 8400.0 * ((rho * L) ** 2 + L**2 / 12.0)
    p = Payload(8400.0, L, mu, com_distance=rho * L, inertia_about_pivot=inertia)
    ax = AxisLimits(vel, acc, 0.5)
    return LaydownTask(p, Crane(H), Limits(D(10), ax, ax), Margins(), LaydownSpec(D(5), D(90)))


def _stable_grid(n_phi=120, n_theta=400):
    phi = np.radians(np.linspace(1.0, 90.0, n_phi))[:, None]
    s = np.linspace(0.0, 1.0, n_theta)[None, :]
    theta = np.radians(-89.5) + (phi - 1e-4 - np.radians(-89.5)) * s
    return np.broadcast_to(phi, theta.shape), theta


# ----------------------------------------------------------------- closed forms vs numeric
@pytest.mark.parametrize("mu,rho", [(0.6, 0.5), (0.35, 0.5), (0.2, 0.5), (1.5, 0.5),
                                    (0.6, 0.3), (0.6, 0.7)])
def test_closed_form_region_equals_numeric_force_balance(mu, rho):
    p = _task(mu, rho).payload
    phi, theta = _stable_grid()
    numeric = env.static_allowable(p, phi, theta)
    lo, hi = env.static_interval(phi, mu, rho)
    closed = (theta >= lo) & (theta <= hi)
    # Points within 1e-9 rad of a boundary may fall either way by rounding.
    near = (np.abs(theta - lo) < 1e-9) | (np.abs(theta - hi) < 1e-9)
    assert np.array_equal(numeric[~near], closed[~near])
    assert numeric.sum() > 0.2 * numeric.size  # not vacuous


@pytest.mark.parametrize("mu,rho", [(0.6, 0.5), (0.35, 0.5), (0.6, 0.35)])
def test_closed_form_boundaries_are_force_balance_roots(mu, rho):
    """F_j = 0 at theta_c, |F_i| = mu F_j at theta_mu1 and theta_mu2 (eqs. 19, 21)."""
    p = _task(mu, rho).payload
    phi = np.radians(np.linspace(2.0, 89.5, 300))
    f = dynamics.static_forces(p, phi, env.theta_c(phi, rho))
    assert_allclose(f["F_j"] / (p.mass * G), 0.0, atol=1e-12)
    f = dynamics.static_forces(p, phi, env.theta_mu2(phi, mu, rho))
    assert_allclose(-f["F_i"] / (mu * f["F_j"]), 1.0, rtol=1e-10)
    t1 = env.theta_mu1(phi, mu, rho)
    ok = ~np.isnan(t1)
    f = dynamics.static_forces(p, phi[ok], t1[ok])
    assert_allclose(f["F_i"][ok[ok]] / (mu * f["F_j"]), 1.0, rtol=1e-10)


@pytest.mark.parametrize("mu,rho", [(0.6, 0.5), (0.35, 0.5), (0.6, 0.4)])
def test_numeric_interval_search_matches_closed_form(mu, rho):
    p = _task(mu, rho).payload
    phi = np.radians(np.arange(5.0, 90.01, 2.5))
    lo_n, hi_n, cont = env.static_interval_numeric(p, phi)
    lo, hi = env.static_interval(phi, mu, rho)
    assert cont.all()
    assert_allclose(hi_n, hi, atol=1e-8)
    assert_allclose(lo_n, lo, atol=1e-8)


def test_tension_positive_and_pivot_slips_before_it_lifts():
    """ERRATA: tan(theta_mu2)/tan(theta_c) = 2 mu / (tan phi + 2 mu) < 1."""
    phi = np.radians(np.linspace(0.5, 89.5, 500))
    for mu in (0.1, 0.6, 2.0):
        ratio = np.tan(env.theta_mu2(phi, mu)) / np.tan(env.theta_c(phi))
        assert_allclose(ratio, 2 * mu / (np.tan(phi) + 2 * mu), rtol=1e-12)
        assert np.all(env.theta_mu2(phi, mu) < env.theta_c(phi))
    p = _task().payload
    ph, th = _stable_grid(60, 200)
    assert np.all(dynamics.static_forces(p, ph, th)["T"] > 0)


# ----------------------------------------------------------------- ERRATA facts
def test_errata_values_at_phi_10_deg():
    phi = D(10.0)
    assert math.degrees(env.theta_mu2(phi, 0.6)) == pytest.approx(4.40, abs=0.01)
    assert math.degrees(env.theta_c(phi)) == pytest.approx(5.04, abs=0.01)
    assert np.isnan(env.theta_mu1(phi, 0.6))


@pytest.mark.parametrize("mu", [0.6, 0.35])
def test_lower_bound_appears_at_arctan_two_mu(mu):
    phi_star = math.atan(2 * mu)
    assert np.isnan(env.theta_mu1(phi_star - 1e-6, mu))
    assert not np.isnan(env.theta_mu1(phi_star + 1e-6, mu))
    # The numeric region agrees: just below phi*, theta = -89.99 deg is allowable.
    p = _task(mu).payload
    lo, _, _ = env.static_interval_numeric(p, np.array([phi_star - 1e-3, phi_star + D(2)]))
    assert lo[0] == -np.pi / 2 and lo[1] > -np.pi / 2 + D(1)


def test_lower_bound_angle_for_the_two_examples():
    assert math.degrees(math.atan(1.2)) == pytest.approx(50.19, abs=0.01)
    assert math.degrees(math.atan(0.70)) == pytest.approx(35.0, abs=0.01)


@pytest.mark.parametrize("mu", [0.2, 0.6, 1.0])
def test_band_at_horizontal_is_plus_minus_arctan_mu(mu):
    lo, hi = env.static_interval(np.pi / 2, mu)
    assert_allclose([lo, hi], [-math.atan(mu), math.atan(mu)], atol=1e-12)
    lo_n, hi_n, _ = env.static_interval_numeric(_task(mu).payload, np.pi / 2)
    assert_allclose([lo_n[0], hi_n[0]], [-math.atan(mu), math.atan(mu)], atol=1e-8)


def test_static_envelope_is_independent_of_mass_and_length():
    """Section 5.5: the static inequalities depend on phi, mu (and rho) only."""
    phi, theta = _stable_grid(40, 100)
    a = env.static_allowable(Payload(8400.0, 10.0, 0.6), phi, theta)
    b = env.static_allowable(Payload(3.0, 0.7, 0.6), phi, theta)
    assert np.array_equal(a, b)


# ----------------------------------------------------------------- dynamic envelope
def _margins_at(task, phi, theta, xd, xdd, ld, ldd):
    p, H = task.payload, task.crane.trolley_height
    x, l = geometry.config_from_angles(phi, theta, p.length, H)
    ev = dynamics.evaluate(p, H, x, xd, xdd, l, ld, ldd)
    return env._margins_from_forces(ev["T"], ev["F_i"], ev["F_j"], p.mu_static, p.mass * G)


@pytest.mark.parametrize("rho,inertia", [(0.5, None), (0.35, 8400.0 * 100 * 0.2)])
def test_margins_are_affine_in_acceleration_and_quadratic_in_velocity(rho, inertia):
    """The polynomial form used for the worst case reproduces the full dynamics exactly."""
    task = _task(rho=rho, inertia=inertia)
    rng = np.random.default_rng(1)
    n = 200
    phi = rng.uniform(D(3), D(90), n)
    theta = phi - rng.uniform(D(1), D(80), n)
    theta = np.maximum(theta, D(-80))
    xd, xdd, ld, ldd = rng.uniform(-1, 1, (4, n))
    exact = _margins_at(task, phi, theta, xd, xdd, ld, ldd)
    coef = env.worst_case_coefficients(task.payload, task.crane.trolley_height, phi, theta)
    for k in env.CONSTRAINTS:
        c = coef[k]
        poly = (c[:, 0] + c[:, 1] * xdd + c[:, 2] * ldd + c[:, 3] * xd**2
                + 2 * c[:, 4] * xd * ld + c[:, 5] * ld**2)
        assert_allclose(poly, exact[k], rtol=1e-9, atol=1e-9)


def test_worst_case_is_a_lower_bound_that_is_attained():
    task = _task()
    lim = task.limits
    phi = np.radians([5, 10, 30, 50, 70, 89])
    theta = np.radians([-30, -5, 0, 10, -20, 25])
    wc = env.worst_case_margins(task.payload, task.crane.trolley_height, lim, phi, theta)
    rng = np.random.default_rng(2)
    n = 4000
    # random samples plus all 16 corners of the box
    u = np.concatenate([rng.uniform(-1, 1, (n, 4)),
                        np.array(np.meshgrid(*[[-1, 1]] * 4)).reshape(4, -1).T])
    vx, ax = lim.trolley.max_velocity, lim.trolley.max_acceleration
    vl, al = lim.hoist.max_velocity, lim.hoist.max_acceleration
    for i in range(len(phi)):
        m = _margins_at(task, phi[i], theta[i], u[:, 0] * vx, u[:, 1] * ax, u[:, 2] * vl,
                        u[:, 3] * al)
        for k in env.CONSTRAINTS:
            assert m[k].min() >= wc[k][i] - 1e-10
            assert m[k].min() - wc[k][i] < 0.05  # dense sampling gets close
    # exactly attained: velocity part by a 1-D search on the box edges, acceleration at corners
    coef = env.worst_case_coefficients(task.payload, task.crane.trolley_height, phi, theta)
    s = np.linspace(-1, 1, 20001)
    for k in env.CONSTRAINTS:
        c = coef[k]
        edges = []
        for xd_, ld_ in ((vx * np.ones_like(s), vl * s), (vx * s, vl * np.ones_like(s))):
            edges.append((c[:, 3:4] * xd_**2 + 2 * c[:, 4:5] * xd_ * ld_
                          + c[:, 5:6] * ld_**2).min(axis=1))
        brute = np.minimum(np.minimum(*edges), 0.0)
        got = env._min_quadratic_on_box(c[:, 3], c[:, 4], c[:, 5], vx, vl)
        assert_allclose(got, brute, atol=1e-9)


def test_dynamic_envelope_inside_static_and_tends_to_it_as_limits_vanish():
    phi = np.radians(np.arange(5.0, 90.01, 5.0))
    tight = _task(vel=1e-5, acc=1e-5)
    p, H = tight.payload, tight.crane.trolley_height
    lo, hi = env.static_interval(phi, p.mu_static)
    dlo, dhi, _ = env.dynamic_interval(p, H, tight.limits, phi)
    assert_allclose(dhi, hi, atol=D(0.01))
    assert_allclose(dlo, lo, atol=D(0.01))
    task = _task()
    dlo, dhi, _ = env.dynamic_interval(p, H, task.limits, phi)
    ok = ~np.isnan(dhi)
    assert np.all(dhi[ok] <= hi[ok] + 1e-9) and np.all(dlo[ok] >= lo[ok] - 1e-9)
    assert np.any(dhi[ok] < hi[ok] - D(0.5))  # the ingot's limits do matter


def test_dynamic_boundary_is_where_worst_case_margin_vanishes():
    task = _task()
    p, H, lim = task.payload, task.crane.trolley_height, task.limits
    phi = np.radians(np.arange(10.0, 90.01, 10.0))
    dlo, dhi, _ = env.dynamic_interval(p, H, lim, phi)
    wc = lambda ph, th: env.worst_case_margins(p, H, lim, ph, th)["min"]  # noqa: E731
    assert np.all(wc(phi, dhi - 1e-7) >= 0) and np.all(wc(phi, dhi + 1e-7) < 0)
    b = dlo > -np.pi / 2
    assert b.sum() >= 3
    assert np.all(wc(phi[b], dlo[b] + 1e-7) >= 0) and np.all(wc(phi[b], dlo[b] - 1e-7) < 0)


# ----------------------------------------------------------------- the table
def test_envelope_table_rows_and_columns():
    task = _task()
    tab = env.envelope_table(task)
    assert len(tab.phi) == 171
    assert_allclose(np.degrees(tab.phi[[0, -1]]), [5.0, 90.0])
    assert_allclose(np.diff(np.degrees(tab.phi)), 0.5)
    assert_allclose(tab.theta_max, env.theta_mu2(tab.phi, 0.6))
    text = tab.csv_text().splitlines()
    assert text[0].split(",") == env.ENVELOPE_COLUMNS
    row10 = text[1 + 10].split(",")  # phi = 10 deg
    assert float(row10[0]) == 10.0
    assert row10[2] == ""  # theta_mu1 does not exist at phi = 10 deg for mu = 0.6
    assert float(row10[4]) == -90.0
    assert float(row10[3]) == pytest.approx(4.40, abs=0.01)


def test_envelope_table_robust_payload_takes_worst_scenario():
    base = _task()
    p = Payload(8400.0, 10.0, 0.5, mu_static_range=(0.5, 0.7), com_distance_range=(4.5, 5.5))
    robust = LaydownTask(p, base.crane, base.limits, base.margins, base.laydown)
    tab = env.envelope_table(robust, step_deg=5.0)
    for sc in p.scenarios():
        lo, hi = env.static_interval(tab.phi, sc.mu_static, sc.rho)
        assert np.all(tab.theta_max <= hi + 1e-12) and np.all(tab.theta_min >= lo - 1e-12)
    assert_allclose(tab.theta_max, env.theta_mu2(tab.phi, 0.5, 0.55))

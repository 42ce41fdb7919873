"""Static balance at t = 0 (liftoff.dynamics.initial_state) far off-centre.

Far off-centre the hook starts inclined with both sling legs slack; the balance must
let it swing back until the trolley-side leg is taut (up to ~0.1 rad and more), which
the capped fast Newton path alone could not reach (left force residuals of 30-160 N).
"""

import logging

import numpy as np
import pytest

from liftoff import LiftScenario
from liftoff.dynamics import _initial_geometry, bristle_limit, initial_state
from liftoff.dynamics import OUTPUT_NAMES
from liftoff.model import build_model
from liftoff.params import Crane, Friction, Ground, Hoist, Hook, PayloadBox, Rigging

TOL = 1e-6
"""Allowed residual force of the initial state, fraction of the payload weight."""


def _scenario(offset, lift, m, w, h, gk, gd, law, mus, muk, rig, rk, rd, mh, H, v, tr):
    return LiftScenario(
        offset=offset, lift_height=lift, t_end=3.0,
        payload=PayloadBox(mass=m, width=w, height=h),
        ground=Ground(stiffness=gk, damping=gd),
        friction=Friction(law=law, mu_static=mus, mu_kinetic=muk),
        rigging=Rigging(length=rig, stiffness=rk, damping=rd),
        hook=Hook(mass=mh), crane=Crane(trolley_height=H),
        hoist=Hoist(speed=v, ramp_time=tr), name="far-off-centre")


# Draws of tests/test_properties.py's scenario generator that did not balance.
FAR = {
    "coulomb-heavy": (-1.155, 0.094, 293.0, 1.636, 0.39, 7.783e5, 5.524e4, "coulomb", 0.748,
                      0.158, 1.702, 1.975e6, 1.886e4, 19.19, 3.307, 0.146, 0.9),
    "bristle-narrow": (0.758, 0.091, 200.8, 0.799, 0.42, 5.83e5, 1020.0, "bristle", 0.093,
                       0.068, 0.888, 1.416e6, 2660.0, 17.27, 2.0, 0.095, 0.37),
    "coulomb-wide": (-1.111, 0.007, 107.4, 1.912, 0.319, 6.385e5, 3810.0, "coulomb", 0.769,
                     0.451, 2.068, 1.45e5, 5450.0, 2.82, 3.489, 0.12, 0.32),
}


def residual_force(sc, s0):
    """Largest unbalanced generalised force of the state ``s0`` at t = 0, N.

    ``m y_dd``, ``I alpha_dd / (w/2)``, ``m_h L phi_dd`` and, with the bristle law (whose
    deflection holds the payload), ``m x_dd``, unless the deflection is on the friction
    cone (``|z| = mu_s / sigma_0``): then no stuck balance exists and the payload slides
    from t = 0.
    """
    a = np.array(build_model(sc).f(0.0, s0)).ravel()
    _, L0, _, _ = _initial_geometry(sc)
    p = sc.payload
    parts = [p.mass * a[5], p.inertia * a[6] / (p.width / 2), sc.hook.mass * L0 * a[7]]
    if sc.friction.law == "bristle" and abs(s0[8]) < 0.999999 * bristle_limit(sc):
        parts.append(p.mass * a[4])
    return float(np.max(np.abs(parts)))


@pytest.mark.parametrize("name", sorted(FAR))
def test_far_off_centre_scenarios_start_in_static_balance(name, caplog):
    sc = _scenario(*FAR[name])
    with caplog.at_level(logging.WARNING, logger="liftoff.dynamics"):
        s0 = initial_state(sc)
    assert not [r for r in caplog.records if "did not converge" in r.getMessage()]
    assert residual_force(sc, s0) < TOL * sc.weight
    assert s0[4:8] == [0.0] * 4
    # the hook swung back towards the trolley until the sling held it
    _, _, phi0, _ = _initial_geometry(sc)
    assert abs(s0[3]) < abs(phi0)
    if sc.friction.law == "bristle":
        # never beyond static friction: |F| <= mu_s F_N (eq. 1) at t = 0
        out = dict(zip(OUTPUT_NAMES, np.array(build_model(sc).outputs(0.0, s0)).ravel()))
        pull = abs(out["friction_c"] + out["friction_d"])
        assert pull <= sc.friction.mu_static * (out["normal_c"] + out["normal_d"]) * (1 + 1e-9)


def test_paper_case_initial_state_is_unchanged(paper_scenario, caplog):
    """The paper case balances on the fast path; the default scenario (the earlier paper
    case geometry) starts from the same state as before the fallback."""
    for sc in (paper_scenario, LiftScenario(offset=1.2)):
        with caplog.at_level(logging.WARNING, logger="liftoff.dynamics"):
            s0 = initial_state(sc)
        assert not caplog.records
        assert residual_force(sc, s0) < TOL * sc.weight
    np.testing.assert_allclose(s0[1:4], PAPER_S0, rtol=0, atol=1e-12)


PAPER_S0 = [0.14816529385098592, -0.0002832881082134235, -0.35337442118304013]
"""(y, alpha, phi) of the default scenario's initial state (offset 1.2 m; the paper case
until issue 13), m and rad, as computed before the globalised fallback existed."""


def test_hook_heavier_than_the_payload_can_anchor_warns(caplog):
    """A 11.5 kg hook 0.79 m off-centre over a 6.7 kg box 0.39 m wide: no static balance
    (the sling's pull tips the box); the warning states the leftover force."""
    sc = _scenario(-0.785, 0.05, 6.74, 0.389, 0.256, 3.54e4, 5000.0, "bristle", 0.129, 0.1,
                   0.239, 1.15e5, 5000.0, 11.48, 2.497, 0.05, 0.5)
    with caplog.at_level(logging.WARNING, logger="liftoff.dynamics"):
        initial_state(sc)
    assert any("did not converge" in r.getMessage() and "N" in r.getMessage()
               for r in caplog.records)

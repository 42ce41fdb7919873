"""Execution check on the compliant pivot (laydown_opt.execute, laydown-opt check).

Verified profiles execute with pivot slip below 1 mm and no lift; bad profiles (a 1.4 times
faster replay, a hoist paying out with the trolley still, a plan made without the no-slip
margin and executed on much lower friction) visibly slip or lift; static holds agree with
the closed forms of laydown_opt.envelope (inside the band nothing moves; between theta_mu2
and theta_c the pivot slides without lifting).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from laydown_opt import SolverOptions, load_task, plan_laydown
from laydown_opt.cli import main
from laydown_opt.config import G
from laydown_opt.execution.check import execute_profile, monte_carlo, stiffness_sweep
from laydown_opt.execution.commands import (
    Commands,
    commands_of,
    hold_commands,
    payout_commands,
    time_scaled,
)
from laydown_opt.execution.params import SLIP_LIMIT, ExecutionParams, rope_axial_stiffness
from laydown_opt.model import envelope, geometry
from laydown_opt.model.dynamics import static_forces
from laydown_opt.release import make_verified_profile

ROOT = Path(__file__).resolve().parents[1]
INGOT = ROOT / "examples" / "ingot.toml"
BOX = ROOT / "examples" / "wooden_box.toml"


def _verified(task):
    plan = plan_laydown(task, SolverOptions(n_intervals=40))
    assert plan.success, plan.message
    prof = make_verified_profile(plan, task)
    assert prof.verified, prof.message
    return prof


@pytest.fixture(scope="module")
def ingot():
    return load_task(INGOT)


@pytest.fixture(scope="module")
def ingot_profile(ingot):
    return _verified(ingot)


@pytest.fixture(scope="module")
def box_profile():
    return _verified(load_task(BOX))


@pytest.fixture(scope="module")
def ingot_result(ingot_profile, ingot):
    return execute_profile(ingot_profile, ingot)


def _low_friction(task, mu=0.15, side_pull_deg=20.0):
    """A slip-limited case: low friction and a wide side-pull limit (slip becomes active)."""
    return replace(task, name=f"{task.name}_mu{mu:g}",
                   payload=replace(task.payload, mu_static=mu),
                   limits=replace(task.limits, side_pull=math.radians(side_pull_deg)))


# ----------------------------------------------------------------- verified profiles
def test_verified_ingot_profile_does_not_slip_or_lift(ingot_result):
    m = ingot_result.metrics
    assert ingot_result.success
    assert m["slip_distance_m"] < SLIP_LIMIT
    assert not m["lifted"] and m["lift_height_m"] == 0.0
    assert ingot_result.passed
    # worst side pull within the task's limit (the cable bends by the rope stretch only)
    assert m["worst_side_pull_rad"] < math.radians(10.0) + math.radians(0.1)
    assert not m["slack"] and m["min_tension_N"] > 0
    # the lay-down completes: phi ends at 90 deg (within the rope stretch's effect)
    assert abs(math.degrees(m["phi_end_rad"]) - 90.0) < 0.5


def test_positions_are_tracked_exactly(ingot_profile, ingot_result):
    n = ingot_profile.t.size
    np.testing.assert_allclose(ingot_result.trolley_x[:n], ingot_profile.x, atol=1e-9)
    np.testing.assert_allclose(ingot_result.hoist_l[:n], ingot_profile.l, atol=1e-9)
    # after the last sample the drives hold still
    assert np.all(ingot_result.trolley_x[n:] == ingot_profile.x[-1])


def test_execution_follows_the_rigid_forces(ingot_profile, ingot_result):
    """The compliant model oscillates about the rigid one, it does not leave it."""
    n = ingot_profile.t.size
    mg = ingot_profile.task.payload.mass * G
    assert np.median(np.abs(ingot_result.tension[:n] - ingot_profile.T)) / mg < 0.05
    assert np.median(np.abs(ingot_result.normal[:n] - ingot_profile.F_j)) / mg < 0.05
    assert np.max(np.abs(ingot_result.phi[:n] - ingot_profile.phi)) < math.radians(1.0)


def test_csv_round_trip_gives_the_same_execution(tmp_path, ingot_profile, ingot, ingot_result):
    path = ingot_profile.to_csv(tmp_path / "motor_profile.csv")
    res = execute_profile(path, ingot)
    assert res.slip_distance == pytest.approx(ingot_result.slip_distance, rel=1e-3, abs=1e-7)
    assert res.metrics["peak_tension_N"] == pytest.approx(
        ingot_result.metrics["peak_tension_N"], rel=1e-6)
    out = res.to_csv(tmp_path / "execution.csv")
    text = out.read_text().splitlines()
    assert text[0].startswith("#") and "slip_distance_m" in text[1]
    assert text[3].split(",")[:3] == ["t_s", "pivot_slip_m", "pivot_height_m"]


def test_start_is_the_static_equilibrium(ingot):
    """Penetration W_pivot / K, rope stretch T / k, bristle state F_i / F_N at the start."""
    phi, theta = math.radians(30.0), math.radians(4.0)
    L, H = ingot.payload.length, ingot.crane.trolley_height
    x, l = (float(v) for v in geometry.config_from_angles(phi, theta, L, H))  # noqa: E741
    res = execute_profile(hold_commands(x, l, 0.5), ingot, settle_time=0.0)
    f = static_forces(ingot.payload, phi, theta)
    mg = ingot.payload.mass * G
    assert res.phi[0] == pytest.approx(phi, abs=1e-12)                 # calibrated hoist
    assert res.tension[0] == pytest.approx(float(f["T"]), rel=2e-3)
    assert res.normal[0] == pytest.approx(float(f["F_j"]), rel=2e-3)
    assert res.friction[0] == pytest.approx(float(f["F_i"]), rel=1e-2, abs=1e-4 * mg)
    k_g = res.params["ground_stiffness"]
    assert -res.pivot_height[0] == pytest.approx(float(f["F_j"]) / k_g, rel=2e-3)
    k_rope = res.params["cable_ea"] / (l - res.info["hoist_offset_m"])
    assert res.stretch[0] == pytest.approx(float(f["T"]) / k_rope, rel=2e-3)
    # at rest: nothing moves over the hold
    assert np.ptp(res.phi) < 1e-7 and np.ptp(res.tension) < 1e-4 * mg


def test_rope_stiffness_is_that_of_a_steel_rope():
    r = rope_axial_stiffness(8400.0)
    assert 0.020 < r["diameter"] < 0.028               # a 24 mm hoist rope for 8.4 t
    assert 15e6 < r["EA"] < 40e6
    assert r["mbf"] >= 5 * 8400 * G * (1 - 1e-12)
    assert rope_axial_stiffness(45.0)["diameter"] == pytest.approx(0.008)


# ----------------------------------------------------------------- static holds
@pytest.mark.parametrize("frac", [0.5, 0.97])
def test_static_hold_inside_the_band_does_not_move(ingot, frac):
    phi, mu = math.radians(30.0), ingot.payload.mu_static
    theta = frac * float(envelope.theta_mu2(phi, mu))
    L, H = ingot.payload.length, ingot.crane.trolley_height
    x, l = (float(v) for v in geometry.config_from_angles(phi, theta, L, H))  # noqa: E741
    res = execute_profile(hold_commands(x, l, 4.0), ingot)
    assert not res.info["start_sliding"]
    assert res.slip_distance < 1e-6                    # not even the bristle pre-slide
    assert np.ptp(res.phi) < 1e-6 and not res.lifted and res.passed


@pytest.mark.parametrize("phi_deg", [15.0, 30.0, 60.0])
def test_static_hold_between_theta_mu2_and_theta_c_slides_without_lifting(ingot, phi_deg):
    phi, mu = math.radians(phi_deg), ingot.payload.mu_static
    t2, tc = float(envelope.theta_mu2(phi, mu)), float(envelope.theta_c(phi))
    assert t2 < tc                                       # ERRATA: it slips before it lifts
    theta = 0.5 * (t2 + tc)
    L, H = ingot.payload.length, ingot.crane.trolley_height
    x, l = (float(v) for v in geometry.config_from_angles(phi, theta, L, H))  # noqa: E741
    res = execute_profile(hold_commands(x, l, 3.0), ingot)
    assert res.info["start_sliding"]
    assert res.slip_distance > 10 * SLIP_LIMIT          # visibly: centimetres
    assert res.pivot_slip[-1] > 0                        # towards the trolley side
    assert not res.lifted and np.min(res.normal) > 0
    assert not res.passed


# ----------------------------------------------------------------- bad profiles
@pytest.mark.slow
def test_faster_replay_slips(box_profile):
    box, prof = box_profile.task, box_profile
    good = execute_profile(prof, box)
    assert good.passed, good.summary()
    # 2x: the dynamic-load family leaves the plan's start gentler than it used to be
    bad = execute_profile(time_scaled(prof, 2.0), box)
    assert bad.slip_distance >= SLIP_LIMIT and not bad.passed
    # the faster payout near the start outruns the tipping payload: the cable goes slack
    assert bad.slack and bad.metrics["first_slack_t_s"] < 2.0


def test_hoist_payout_with_trolley_still_goes_slack_and_fails(ingot):
    res = execute_profile(payout_commands(ingot, 11.5), ingot)
    m = res.metrics
    assert m["slack"] and m["first_slack_t_s"] < 1.0
    assert m["lifted"] or m["slip_distance_m"] >= SLIP_LIMIT
    assert m["slip_distance_m"] > 0.1                   # the payload falls and drags
    assert not res.passed


@pytest.mark.slow
def test_low_friction_profiles(ingot):
    """Verified on low friction: safe.  Planned with no friction margin (utilisation 1): it
    rides the slip limit, and once it breaks away kinetic friction (0.8 mu_s) cannot stop the
    slide even at the planned friction; on half the friction it slides far."""
    low = _low_friction(ingot)
    prof = _verified(low)
    good = execute_profile(prof, low)
    assert good.passed, good.summary()
    no_margin = low.with_margins(friction_utilisation=1.0)
    prof1 = _verified(no_margin)
    edge = execute_profile(prof1, no_margin)
    assert edge.metrics["max_friction_utilisation"] > 0.95
    assert good.metrics["max_friction_utilisation"] < 0.9
    bad = execute_profile(prof1, no_margin, mu_static=0.5 * low.payload.mu_static)
    assert bad.slip_distance > 100 * SLIP_LIMIT and not bad.passed


# ----------------------------------------------------------------- sweeps
def test_stiffness_sweep_mode_stiffens_with_the_rope(ingot_profile, ingot):
    sw = stiffness_sweep(ingot_profile, ingot, factors=(0.3, 1.0, 3.0))
    f = [r["mode_frequency_hz"] for r in sw.rows]
    assert f[0] < f[1] < f[2]
    # near phi = 5 deg the cable-rotation mode is slow (about 1 Hz) and lightly damped
    assert 0.2 < f[1] < 3.0 and sw.rows[1]["mode_damping_ratio"] < 0.1
    assert all(r["passed"] for r in sw.rows)
    assert "EA/EA0" in sw.table()


def test_monte_carlo_reproducible_and_executor_agnostic(ingot_profile, ingot):
    a = monte_carlo(ingot_profile, ingot, n=4, seed=3)
    with ThreadPoolExecutor(max_workers=1) as ex:
        b = monte_carlo(ingot_profile, ingot, n=4, seed=3, executor=ex)
    np.testing.assert_array_equal(a.draws["mu_static"], b.draws["mu_static"])
    np.testing.assert_allclose(a.slip, b.slip)
    assert 0.0 <= a.fraction <= 1.0 and float(a) == a.fraction
    assert a.fraction == 0.0                            # the nominal ingot has a wide margin
    lo, hi = a.interval
    assert lo == 0.0 and 0 < hi < 1
    mu = a.draws["mu_static"]
    assert np.all(np.abs(mu / ingot.payload.mu_static - 1) <= 0.2)


def test_monte_carlo_finds_risk_of_a_marginal_profile(ingot):
    """A hold right at the static slip limit: about half of the friction draws slip."""
    phi, mu = math.radians(30.0), ingot.payload.mu_static
    theta = float(envelope.theta_mu2(phi, mu))
    L, H = ingot.payload.length, ingot.crane.trolley_height
    x, l = (float(v) for v in geometry.config_from_angles(phi, theta, L, H))  # noqa: E741
    hold = hold_commands(x, l, 1.0)
    # the task states mu = 0.6 exactly: the friction spread is sampled *beyond* the stated
    # range (issue 11: the in-range draws hold mu at 0.6), in the separately reported draws
    mc = monte_carlo(hold, ingot, n=1, beyond=12, seed=0,
                     spread={"mu_static": 0.3, "mass": 0.0, "com_distance": 0.0,
                             "cable_ea": 0.0},
                     rope_ranges={"cable_damping_ratio": (0.02, 0.02), "rope_extra": (0, 0)})
    b = ~mc.in_range
    slipped = mc.failed[b]
    below = mc.draws["mu_static"][b] < mu
    np.testing.assert_array_equal(slipped, below)       # slips exactly when mu < mu_crit
    assert 0.0 < mc.beyond_fraction < 1.0


# ----------------------------------------------------------------- inputs and CLI
def test_bad_inputs(ingot):
    with pytest.raises(ValueError, match="cable_ea"):
        ExecutionParams(cable_ea=-1.0)
    with pytest.raises(ValueError, match="increasing"):
        Commands([0, 1, 1], [0] * 3, [0] * 3, [0] * 3, [2] * 3, [0] * 3, [0] * 3)
    with pytest.raises(ValueError, match="NaN"):
        Commands([0, 1], [0, np.nan], [0] * 2, [0] * 2, [2] * 2, [0] * 2, [0] * 2)
    with pytest.raises(TypeError):
        commands_of(42)
    with pytest.raises(ValueError, match="spread"):
        monte_carlo(hold_commands(1.0, 2.0, 1.0), ingot, n=2, spread={"colour": 0.1})
    with pytest.raises(ValueError, match="reachable"):
        execute_profile(hold_commands(0.0, 30.0, 1.0), ingot)


def test_cli_check(tmp_path, capsys, ingot_profile):
    csv = ingot_profile.to_csv(tmp_path / "motor_profile.csv")
    out = tmp_path / "out"
    rc = main(["check", str(INGOT), str(csv), "-o", str(out), "--no-figure"])
    text = capsys.readouterr().out
    assert rc == 0
    for key in ("pivot slip distance", "pivot lift height", "worst side pull", "peak tension",
                "PASS"):
        assert key in text
    assert (out / "execution.csv").exists()
    # far lower friction at execution: the check fails with exit code 1
    rc = main(["check", str(INGOT), str(csv), "--mu", "0.02", "-q"])
    assert rc == 1 and "FAIL" in capsys.readouterr().out
    # bad input: exit 2, nothing written
    rc = main(["check", str(INGOT), str(tmp_path / "missing.csv"), "-o",
               str(tmp_path / "none")])
    assert rc == 2 and not (tmp_path / "none").exists()
    assert "error" in capsys.readouterr().err


def test_energy_balance_without_damping(ingot):
    """A check of the free-body equations (mass matrix, Coriolis, cable moment): with the
    drives still and no dampers, the payload slides and rocks on its rope and the ground
    spring on low friction, and its mechanical energy changes exactly by the friction work."""
    phi, theta = math.radians(30.0), math.radians(12.0)       # outside the band: it moves
    L, H = ingot.payload.length, ingot.crane.trolley_height
    x, l = (float(v) for v in geometry.config_from_angles(phi, theta, L, H))  # noqa: E741
    res = execute_profile(hold_commands(x, l, 3.0, rate_hz=1000.0), ingot, mu_static=1e-3,
                          ground_damping_ratio=0.0, cable_damping_ratio=0.0,
                          bristle_damping=0.0, settle_time=0.0, rtol=1e-10, atol=1e-11)
    assert res.success and res.slip_distance > 0.5             # it really moved
    power = res.friction * res.slip_velocity
    work = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(res.t) * (power[1:] + power[:-1]))])
    scale = ingot.payload.mass * G * L
    assert work[-1] < -1e-5 * scale                             # friction dissipates
    assert np.max(np.abs(res.energy - res.energy[0] - work)) < 1e-8 * scale


def test_uncalibrated_hoist_starts_lower_on_the_stretched_rope(ingot):
    """Rope length = l(t): the equilibrium solve finds the payload angle; the stretched rope
    and the pivot penetration drop P, which near vertical turns the payload forward."""
    phi, theta = math.radians(5.0), 0.0
    L, H = ingot.payload.length, ingot.crane.trolley_height
    x, l = (float(v) for v in geometry.config_from_angles(phi, theta, L, H))  # noqa: E741
    cal = execute_profile(hold_commands(x, l, 1.0), ingot)
    raw = execute_profile(hold_commands(x, l, 1.0), ingot, calibrate_hoist=False)
    assert raw.info["hoist_offset_m"] == 0.0 and cal.info["hoist_offset_m"] > 0
    assert cal.phi[0] == pytest.approx(phi, abs=1e-12)
    assert phi < raw.phi[0] < phi + math.radians(0.5)
    assert raw.theta[0] < 0                          # P has moved past the trolley
    for r in (cal, raw):                             # both are equilibria: nothing moves
        assert r.passed and np.ptp(r.phi) < 1e-7


@pytest.mark.slow
def test_slack_and_slip_of_a_fast_replay_depend_on_the_rope(box_profile):
    box = box_profile.task
    fast = time_scaled(box_profile, 2.0)        # see test_faster_replay_slips
    sw = stiffness_sweep(fast, box, factors=(0.3, 3.0))
    soft, stiff = sw.rows
    for r in sw.rows:                                # slack right after the start
        assert r["slack"] and r["first_slack_t_s"] < 0.5 and not r["passed"]
    assert soft["slip_distance_m"] > stiff["slip_distance_m"]   # a softer rope lets it drift
    assert soft["mode_frequency_hz"] < stiff["mode_frequency_hz"]


def test_plot_writes_a_figure(tmp_path, ingot):
    import matplotlib.pyplot as plt

    res = execute_profile(hold_commands(1.0, 2.1, 0.5), ingot, settle_time=0.0)
    fig = res.plot(tmp_path / "execution.png")
    plt.close(fig)
    assert (tmp_path / "execution.png").stat().st_size > 1000

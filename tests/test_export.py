"""Verified CSV export: exact columns, metadata, independent replay of the file, refusal of
unverified profiles, atomic writes, and the smooth-verify-replan loop."""

import dataclasses
import json
import math
import os

import numpy as np
import pytest

import laydown_opt.drive.profile as export_mod
from laydown_opt import __version__
from laydown_opt.config import Drives, G
from laydown_opt.drive.profile import UnverifiedProfileError, read_profile_csv
from laydown_opt.drive.smoothing import smooth
from laydown_opt.planner.plan import PROFILE_COLUMNS
from laydown_opt.release import make_verified_profile
from laydown_opt.verify import verify


@pytest.fixture(scope="module")
def verified(ingot_plan, ingot_task):
    prof = smooth(ingot_plan, 100.0)
    assert verify(prof, ingot_task).passed
    return prof


# ------------------------------------------------------------ an independent replay
def _replay(d, task):
    """Check a read-back profile with this test's own geometry and forces (numpy, from the
    derivation: law of cosines for eq. 8, moments about O and Newton on G for eqs. 11-13),
    and its own finite differences for the drive limits.  Returns the margins."""
    t = d["t_s"]
    x, xd, xdd = d["trolley_pos_m"], d["trolley_vel_mps"], d["trolley_acc_mps2"]
    l, ld, ldd = d["hoist_len_m"], d["hoist_vel_mps"], d["hoist_acc_mps2"]  # noqa: E741
    p, L, H = task.payload, task.payload.length, task.crane.trolley_height
    m, dG, I = p.mass, p.com_distance, p.inertia_about_pivot
    h = np.diff(t)
    # finite differences: the commanded derivatives belong to the positions (for a cubic
    # between samples dp/h = (v0 + v1)/2 + h (a0 - a1)/12 and dv/h = (a0 + a1)/2 exactly; a
    # jerk switch inside a cycle adds at most j_max h^2 / 6 and j_max h / 4)
    for pos, vel, acc, lim in ((x, xd, xdd, task.limits.trolley),
                               (l, ld, ldd, task.limits.hoist)):
        jm, hh = lim.max_jerk, float(np.max(h))
        np.testing.assert_allclose(np.diff(pos) / h, (vel[:-1] + vel[1:]) / 2
                                   + h * (acc[:-1] - acc[1:]) / 12, rtol=0,
                                   atol=jm * hh**2 / 6)
        np.testing.assert_allclose(np.diff(vel) / h, (acc[:-1] + acc[1:]) / 2, rtol=0,
                                   atol=jm * hh / 4)
        assert np.max(np.abs(vel)) <= lim.max_velocity * (1 + 1e-9)
        assert np.max(np.abs(acc)) <= lim.max_acceleration * (1 + 1e-9)
        assert np.max(np.abs(np.diff(acc) / h)) <= lim.max_jerk * (1 + 1e-6)
    # geometry: triangle O - P - trolley, stable branch
    D = np.hypot(x, H)
    phi = np.arctan2(x, H) + np.arccos((L**2 + D**2 - l**2) / (2 * L * D))
    theta = np.arctan2(x - L * np.sin(phi), H - L * np.cos(phi))
    np.testing.assert_allclose(np.degrees(phi), d["phi_deg"], atol=1e-7)
    np.testing.assert_allclose(np.degrees(theta), d["theta_deg"], atol=1e-7)
    # rates by finite differences of the angles (second order), forces from them
    w = np.gradient(phi, t, edge_order=2)
    al = np.gradient(w, t, edge_order=2)
    T = (m * G * dG * np.sin(phi) - I * al) / (L * np.sin(phi - theta))
    Fi = m * dG * (al * np.cos(phi) - w**2 * np.sin(phi)) - T * np.sin(theta)
    Fj = m * G + m * dG * (-al * np.sin(phi) - w**2 * np.cos(phi)) - T * np.cos(theta)
    mg = m * G
    np.testing.assert_allclose(T / mg, d["tension_N"] / mg, atol=2e-3)
    np.testing.assert_allclose(Fi / mg, d["pivot_fi_N"] / mg, atol=2e-3)
    np.testing.assert_allclose(Fj / mg, d["pivot_fj_N"] / mg, atol=2e-3)
    mar = task.margins
    return {
        "slip": mar.friction_utilisation * p.mu_static * Fj / mg - np.abs(Fi) / mg,
        "pivot": Fj / mg - mar.min_pivot_force_fraction,
        "tension": T / mg - mar.min_tension_fraction,
        "side_pull": task.limits.side_pull - np.abs(theta),
        "stable": phi - theta - task.laydown.theta_margin,
        "phi": phi,
    }


def test_csv_has_exact_columns_metadata_and_replays_independently(verified, ingot_task,
                                                                  tmp_path):
    path = verified.to_csv(tmp_path)
    assert path.name == "motor_profile.csv"
    d = read_profile_csv(path)
    assert d.names == PROFILE_COLUMNS
    md = d.metadata
    assert md["tool"] == f"laydown-opt {__version__}"
    assert md["task"] == json.loads(json.dumps(ingot_task.to_dict()))
    assert md["task_hash"] == ingot_task.task_hash()
    assert md["planner_status"] == "converged"
    assert md["verification"] == "passed"
    assert set(md["worst_margins"]) >= {"slip", "pivot", "tension", "side_pull", "stable"}
    assert md["worst_margins"]["side_pull"]["value"] >= 0
    assert md["control_rate_hz"] == 100.0
    assert md["segments"] == [{"name": "laydown", "rows": [0, len(verified.t)],
                               "t_start_s": 0.0, "t_end_s": verified.t[-1]}]
    with open(path) as fh:
        head = [next(fh) for _ in range(3)]
    assert all(line.startswith("# ") and ": " in line for line in head)
    margins = _replay(d, ingot_task)
    # the numerical second derivative of phi costs a little accuracy: 2e-3 m g / 1e-6 rad
    for fam, tol in (("slip", 2e-3), ("pivot", 2e-3), ("tension", 2e-3), ("side_pull", 1e-6),
                     ("stable", 1e-6)):
        assert margins[fam].min() >= -tol, fam
    assert math.degrees(margins["phi"][0]) == pytest.approx(5.0, abs=1e-3)
    assert math.degrees(margins["phi"][-1]) == pytest.approx(90.0, abs=1e-3)
    np.testing.assert_allclose(d["slip_utilisation"],
                               np.abs(d["pivot_fi_N"]) / (0.6 * d["pivot_fj_N"]), rtol=1e-9)


def test_rpm_columns_when_drives_are_given(verified, ingot_task, tmp_path):
    task = dataclasses.replace(ingot_task, drives=Drives(hoist_drum_diameter=0.5,
                                                         hoist_gear_ratio=20.0,
                                                         hoist_reeving_falls=4.0,
                                                         trolley_wheel_diameter=0.3))
    prof = dataclasses.replace(verified, task=task, verification=None)
    assert verify(prof, task).passed
    d = read_profile_csv(prof.to_csv(tmp_path / "p.csv"))
    assert d.names == PROFILE_COLUMNS + ["trolley_motor_rpm", "hoist_motor_rpm"]
    np.testing.assert_allclose(d["hoist_motor_rpm"],
                               d["hoist_vel_mps"] * 4.0 / (math.pi * 0.5) * 20.0 * 60.0,
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(d["trolley_motor_rpm"],
                               d["trolley_vel_mps"] / (math.pi * 0.3) * 60.0, rtol=1e-9,
                               atol=1e-9)
    only_hoist = dataclasses.replace(task, drives=Drives(hoist_drum_diameter=0.5))
    p2 = dataclasses.replace(verified, task=only_hoist, verification=None)
    assert p2.columns() == PROFILE_COLUMNS + ["hoist_motor_rpm"]


def test_unverified_or_broken_profiles_are_not_written(verified, ingot_task, tmp_path):
    target = tmp_path / "motor_profile.csv"
    raw = dataclasses.replace(verified, verification=None)
    with pytest.raises(UnverifiedProfileError, match="has not been verified"):
        raw.to_csv(target)
    s = 0.9  # time-scaled by 0.9: breaks the drive limits
    fast = dataclasses.replace(verified, verification=None, t=verified.t * s,
                               x_dot=verified.x_dot / s, l_dot=verified.l_dot / s,
                               x_ddot=verified.x_ddot / s**2, l_ddot=verified.l_ddot / s**2,
                               control_rate_hz=verified.control_rate_hz / s)
    assert not verify(fast, ingot_task).passed
    with pytest.raises(UnverifiedProfileError, match="failed verification: .*velocity"):
        fast.to_csv(target)
    # a limit tightened after planning
    tl = dataclasses.replace(ingot_task.limits, trolley=dataclasses.replace(
        ingot_task.limits.trolley, max_acceleration=0.25))
    t2 = dataclasses.replace(ingot_task, limits=tl)
    p2 = dataclasses.replace(verified, task=t2, verification=None)
    assert not verify(p2, t2).passed
    with pytest.raises(UnverifiedProfileError, match="trolley_acceleration"):
        p2.to_csv(target)
    # samples changed after verification
    tampered = dataclasses.replace(verified, x=verified.x + 1e-3)
    with pytest.raises(UnverifiedProfileError, match="changed after it was verified"):
        tampered.to_csv(target)
    # verified for another task
    other = dataclasses.replace(verified, task=ingot_task.with_margins(
        friction_utilisation=0.7))
    with pytest.raises(UnverifiedProfileError, match="another task"):
        other.to_csv(target)
    assert list(tmp_path.iterdir()) == []


def test_write_is_atomic(verified, tmp_path, monkeypatch):
    target = tmp_path / "motor_profile.csv"

    def savetxt_fails(fh, table, **kw):
        fh.write("0.0,1.0,2.0\n" * 10)  # some rows reach the temporary file ...
        raise OSError("disk full")  # ... then the write fails

    monkeypatch.setattr(export_mod.np, "savetxt", savetxt_fails)
    with pytest.raises(OSError, match="disk full"):
        verified.to_csv(target)
    assert list(tmp_path.iterdir()) == []  # neither the file nor a temporary
    monkeypatch.undo()
    # an existing file is replaced only by a complete new one
    verified.to_csv(target)
    before = target.read_bytes()
    monkeypatch.setattr(export_mod.np, "savetxt", savetxt_fails)
    with pytest.raises(OSError):
        verified.to_csv(target)
    assert target.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["motor_profile.csv"]


def test_preposition_segment_is_exported_and_verified(ingot_plan, ingot_task, tmp_path):
    cur = {"x": ingot_plan.x[0] + 0.3, "l": ingot_plan.l[0] + 0.2}
    prof = smooth(ingot_plan, 100.0, current_state=cur)
    res = verify(prof, ingot_task)
    assert res.preposition is not None and res.preposition.passed, res.preposition.messages
    assert prof.preposition.verified
    d = read_profile_csv(prof.to_csv(tmp_path))
    segs = {s["name"]: s for s in d.metadata["segments"]}
    assert segs["preposition"]["t_start_s"] < 0 and segs["laydown"]["rows"][0] > 0
    pre = d.segment("preposition")
    lay = d.segment("laydown")
    assert pre["trolley_pos_m"][0] == pytest.approx(cur["x"], abs=1e-9)
    assert pre["hoist_len_m"][0] == pytest.approx(cur["l"], abs=1e-9)
    assert np.all(pre["t_s"] < 0) and lay["t_s"][0] == 0.0
    assert np.all(np.diff(d["t_s"]) > 0)
    np.testing.assert_allclose(np.diff(d["t_s"]), 0.01, atol=1e-9)
    assert d.metadata["preposition_verification"] == "passed"
    assert np.all(np.isnan(pre["tension_N"]))  # the hook does not carry the payload yet
    assert not res.preposition.info["payload_checked"]
    # with the payload on the hook, the time-optimal move breaks the lay-down constraints,
    # and a pre-positioning move that fails its check blocks the whole export
    bad = smooth(ingot_plan, 100.0, current_state={**cur, "attached": True})
    res = verify(bad, ingot_task)
    assert not res.passed and "preposition" in res.failed
    assert "side_pull" in res.preposition.failed
    with pytest.raises(UnverifiedProfileError, match="preposition segment failed"):
        bad.to_csv(tmp_path / "bad.csv")
    assert not (tmp_path / "bad.csv").exists()


def test_verified_loop_replans_with_tighter_margins(ingot_plan, ingot_task):
    """A plan made for mu = 0.6 fails for a friction range down to 0.1; the loop re-plans."""
    from laydown_opt.planner.solve import plan_laydown

    robust = dataclasses.replace(ingot_task, payload=dataclasses.replace(
        ingot_task.payload, mu_static_range=(0.1, 0.6)))
    calls = []

    def replan(task):
        calls.append(task)
        return plan_laydown(task)

    prof = make_verified_profile(ingot_plan, robust, max_rounds=3, replan=replan,
                                 verify_options={"check_stops": False})
    assert prof.verified, prof.message
    assert prof.info["rounds"] == 2 and len(calls) == 1
    assert prof.info["history"][0]["failed"] == ["slip"]
    # the re-plan saw tightened margins; the profile is verified against the user's task
    assert calls[0].margins.friction_utilisation < robust.margins.friction_utilisation
    assert prof.task == robust and prof.verification.task_hash == robust.task_hash()


def test_verified_loop_fails_clearly_after_bounded_rounds(ingot_plan, ingot_task, tmp_path):
    robust = dataclasses.replace(ingot_task, payload=dataclasses.replace(
        ingot_task.payload, mu_static_range=(0.1, 0.6)))
    calls = []

    def stubborn(task):  # re-plans but returns the same plan
        calls.append(task)
        return ingot_plan

    prof = make_verified_profile(ingot_plan, robust, max_rounds=3, replan=stubborn,
                                 verify_options={"check_stops": False})
    assert not prof.verified and len(calls) == 2 and prof.info["rounds"] == 3
    assert prof.info["status"] == "smoothing_violates_limits"
    assert "still failed after 3 round(s)" in prof.message and "slip" in prof.message
    # margins tighten monotonically over the rounds
    assert calls[1].margins.friction_utilisation < calls[0].margins.friction_utilisation
    with pytest.raises(UnverifiedProfileError, match="slip"):
        prof.to_csv(tmp_path / "x.csv")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="max_rounds"):
        make_verified_profile(ingot_plan, robust, max_rounds=0)
    one = make_verified_profile(ingot_plan, ingot_task)
    assert one.verified and one.info["rounds"] == 1


def test_tightening_is_bounded_per_round(ingot_task):
    """A deficit near the chain singularity (huge forces) tightens by the ceiling step only."""
    from types import SimpleNamespace

    from laydown_opt.release import tighten_task

    ver = SimpleNamespace(deficits=lambda: [("pivot", -6e5), ("slip", -4e5), ("reach", -0.06),
                                            ("side_pull", -0.02), ("hoist_velocity", -0.5)])
    t2 = tighten_task(ingot_task, ver)
    assert t2.margins.min_pivot_force_fraction == pytest.approx(0.05 + 0.05)
    assert t2.margins.friction_utilisation == pytest.approx(0.8 - 0.1)
    assert math.degrees(t2.laydown.theta_margin) == pytest.approx(2.0 + math.degrees(0.009))
    assert math.degrees(t2.limits.side_pull) == pytest.approx(10.0 - 1.0)
    assert t2.limits.hoist.max_velocity == pytest.approx(0.9 * 0.3)
    assert t2.limits.trolley == ingot_task.limits.trolley
    small = SimpleNamespace(deficits=lambda: [("tension", -1e-4)])
    assert tighten_task(ingot_task, small).margins.min_tension_fraction == pytest.approx(0.06)


def test_an_exported_file_verifies_again_from_its_own_contents(ingot_plan, ingot_task,
                                                               tmp_path):
    cur = {"x": ingot_plan.x[0] - 0.4, "l": ingot_plan.l[0] + 0.3}
    prof = smooth(ingot_plan, 100.0, current_state=cur)
    assert verify(prof, ingot_task, check_stops=False).passed
    back = read_profile_csv(prof.to_csv(tmp_path)).to_profile()
    assert back.task == ingot_task and back.preposition is not None
    res = verify(back, check_stops=False)
    assert res.passed, res.messages
    assert res.worst["side_pull"].value == pytest.approx(
        prof.verification.worst["side_pull"].value, abs=1e-9)
    # an edited file does not verify
    d = read_profile_csv(tmp_path / "motor_profile.csv")
    d.columns["hoist_vel_mps"][1000] *= 1.01
    assert not verify(d.to_profile(ingot_task), check_stops=False).passed

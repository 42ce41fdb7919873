"""Crane and ground checks (laydown_opt.liftplan) against closed forms.

The motions are built analytically: a hold at rest (the static force balance, eq. 11 with
phi_dot = phi_ddot = 0: T = m g d sin phi / (L sin(phi - theta)), F_j = m g - T cos theta)
and a rotation at a known rate phi_dot with a constant cable angle, whose trolley and hoist
states follow from differentiating the closure (eq. 8) by hand here."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from laydown_opt.config import G, Ground, Payload, load_task
from laydown_opt.liftplan import (
    CHECK_NAMES,
    FAILED,
    NOT_CHECKED,
    PASSED,
    TOUCHDOWN_BAND,
    checks_metadata,
    lift_checks,
)

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def task():
    return load_task(ROOT / "examples" / "ingot.toml")


def _motion(task, phi, phid, phidd, theta, t=None):
    """Trolley/hoist samples of a rotation phi(t) with a constant cable angle theta."""
    L, H = task.payload.length, task.crane.trolley_height
    s, c, ct, st = np.sin(phi), np.cos(phi), math.cos(theta), math.sin(theta)
    l = (H - L * c) / ct  # noqa: E741
    l_dot = L * s * phid / ct
    l_ddot = L * (c * phid**2 + s * phidd) / ct
    x = L * s + l * st
    x_dot = L * c * phid + l_dot * st
    x_ddot = L * (-s * phid**2 + c * phidd) + l_ddot * st
    t = np.arange(phi.size) * 0.01 if t is None else t
    return SimpleNamespace(task=task, t=t, x=x, x_dot=x_dot, x_ddot=x_ddot, l=l, l_dot=l_dot,
                           l_ddot=l_ddot, preposition=None)


def _hold(task, phi_deg, theta_deg, n=5):
    phi = np.full(n, math.radians(phi_deg))
    z = np.zeros(n)
    return _motion(task, phi, z, z, math.radians(theta_deg))


def _by_name(checks):
    return {c.name: c for c in checks}


def test_absent_limits_are_not_checked_but_values_are_reported(task):
    checks = lift_checks(_hold(task, 30.0, 10.0), task)
    assert [c.name for c in checks] == list(CHECK_NAMES)
    assert all(c.status == NOT_CHECKED and c.passed for c in checks)
    m = task.payload.mass
    T = m * G * 5.0 * math.sin(math.radians(30)) / (10.0 * math.sin(math.radians(20)))
    cap = _by_name(checks)["capacity"]
    assert cap.value == pytest.approx(1.15 * T, rel=1e-9)  # default dynamic factor
    assert math.isnan(cap.margin)
    md = checks_metadata(checks)
    assert md["lift_checks_status"] == PASSED and md["lift_checks_failed"] == []
    assert md["lift_checks"]["capacity"]["status"] == "not checked"


def test_capacity_and_ground_bearing_at_rest_match_the_static_force_balance(task):
    phi, th = math.radians(30.0), math.radians(10.0)
    m, L = task.payload.mass, task.payload.length
    T = m * G * 5.0 * math.sin(phi) / (L * math.sin(phi - th))
    Fj = m * G - T * math.cos(th)
    df = 1.3
    crane = replace(task.crane, rated_capacity=df * T * 1.01, dynamic_factor=df)
    area, allow = 0.25, Fj / 0.25 * 0.99  # 1 % too little bearing capacity
    t2 = replace(task, crane=crane, ground=Ground(allow, area))
    c = _by_name(lift_checks(_hold(t2, 30.0, 10.0), t2))
    assert c["capacity"].status == PASSED
    assert c["capacity"].value == pytest.approx(df * T, rel=1e-9)
    assert c["capacity"].margin == pytest.approx(0.01 * df * T, rel=1e-6)
    assert c["capacity"].unit == "N"
    g = c["ground_bearing"]
    assert g.status == FAILED and not g.passed and g.unit == "Pa"
    assert g.value == pytest.approx(Fj / area, rel=1e-9)
    assert g.margin == pytest.approx(allow - Fj / area, rel=1e-6) and g.margin < 0
    assert checks_metadata(list(c.values()))["lift_checks_failed"] == ["ground_bearing"]


def test_robust_payload_takes_the_worst_scenario(task):
    p = Payload(task.payload.mass, 10.0, 0.6, com_distance=5.0, com_distance_range=(4.5, 5.5))
    t2 = replace(task, payload=p, crane=replace(task.crane, rated_capacity=1e7),
                 ground=Ground(1e9, 1.0))
    phi, th = math.radians(40.0), math.radians(5.0)
    c = _by_name(lift_checks(_hold(t2, 40.0, 5.0), t2))
    T_hi = p.mass * G * 5.5 * math.sin(phi) / (10.0 * math.sin(phi - th))  # com furthest out
    T_lo = p.mass * G * 4.5 * math.sin(phi) / (10.0 * math.sin(phi - th))
    assert c["capacity"].value == pytest.approx(1.15 * T_hi, rel=1e-9)
    assert p.scenarios()[c["capacity"].scenario].com_distance == 5.5
    assert c["ground_bearing"].value == pytest.approx(p.mass * G - T_lo * math.cos(th),
                                                      rel=1e-9)


def test_touchdown_speed_is_the_top_end_speed_in_the_last_band(task):
    L = task.payload.length
    # fast (0.2 rad/s) far from the ground, slow (0.004 rad/s) in the last 5 cm of height
    phi_band = math.acos(TOUCHDOWN_BAND / L)  # P within 5 cm of the end height (phi_end 90)
    far = np.linspace(math.radians(60.0), phi_band - 0.01, 40)
    near = np.linspace(phi_band - 0.002, math.pi / 2, 40)
    phi = np.concatenate([far, near])
    phid = np.concatenate([np.full(40, 0.2), np.full(40, 0.004)])
    prof = _motion(task, phi, phid, np.zeros(80), 0.0)
    for limit, status in ((0.9 * L * 0.004, FAILED), (1.1 * L * 0.004, PASSED)):
        t2 = replace(task, laydown=replace(task.laydown, touchdown_speed_max=limit))
        c = _by_name(lift_checks(prof, t2))["touchdown_speed"]
        assert c.status == status and c.unit == "m/s"
        assert c.value == pytest.approx(L * 0.004, rel=1e-6)  # not the 2 m/s far away
        assert c.margin == pytest.approx(limit - L * 0.004, rel=1e-6)


def test_travel_and_rope_limits_at_every_sample(task):
    L, H = task.payload.length, task.crane.trolley_height
    th = math.radians(10.0)
    phi = np.linspace(math.radians(1.0), math.pi / 2, 200)
    prof = _motion(task, phi, np.zeros(200), np.zeros(200), th)
    l_end = H / math.cos(th)  # 12.185 m at phi = 90 deg
    l_start = (H - L * math.cos(phi[0])) / math.cos(th)
    x_max = L + l_end * math.sin(th)
    crane = replace(task.crane, trolley_travel=(0.0, x_max - 0.1), max_rope_out=12.1,
                    min_rope=l_start + 0.003)  # the task start needs <= 2.038
    t2 = replace(task, crane=crane)
    c = _by_name(lift_checks(prof, t2))
    assert c["trolley_travel"].status == FAILED
    assert c["trolley_travel"].margin == pytest.approx(-0.1, abs=1e-9)
    assert c["trolley_travel"].value == pytest.approx(x_max)
    assert c["rope_out"].status == FAILED
    assert c["rope_out"].margin == pytest.approx(12.1 - l_end, abs=1e-9)
    assert c["min_rope"].status == FAILED
    assert c["min_rope"].margin == pytest.approx(-0.003, abs=1e-9)
    ok = replace(task, crane=replace(task.crane, trolley_travel=(-1.0, x_max + 0.5),
                                     max_rope_out=l_end + 0.2, min_rope=l_start - 0.3))
    c = _by_name(lift_checks(prof, ok))
    assert c["trolley_travel"].margin == pytest.approx(0.5, abs=1e-9)
    assert c["rope_out"].margin == pytest.approx(0.2, abs=1e-9)
    assert c["min_rope"].margin == pytest.approx(0.3, abs=1e-9)
    assert all(c[k].status == PASSED for k in ("trolley_travel", "rope_out", "min_rope"))


def test_preposition_segment_counts_for_travel_and_rope(task):
    prof = _hold(task, 30.0, 0.0)
    pre = SimpleNamespace(t=np.array([-1.0, 0.0]), x=np.array([-3.0, prof.x[0]]),
                          x_dot=np.zeros(2), x_ddot=np.zeros(2), l=np.array([1.0, prof.l[0]]),
                          l_dot=np.zeros(2), l_ddot=np.zeros(2))
    prof.preposition = pre
    t2 = replace(task, crane=replace(task.crane, trolley_travel=(-2.0, 20.0), min_rope=1.5))
    c = _by_name(lift_checks(prof, t2))
    assert c["trolley_travel"].margin == pytest.approx(-1.0) and c["trolley_travel"].t == -1.0
    assert c["min_rope"].margin == pytest.approx(-0.5)

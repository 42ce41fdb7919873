"""The one motion-sample type and the one quintic Hermite (laydown_opt.motion)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import laydown_opt.drive.stops as stops
import laydown_opt.verify as verify_mod
from laydown_opt import motion
from laydown_opt.execution.commands import Commands, _input_expr, commands_of
from laydown_opt.motion import SAMPLE_FIELDS, MotionSamples, hermite_quintic
from laydown_opt.planner.plan import PROFILE_COLUMNS


def _random_commands(n=60, seed=4):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.005, 0.02, n))
    return Commands(t, *(rng.normal(scale=s, size=n) for s in (5, 0.5, 0.3, 8, 0.4, 0.2)))


def test_one_hermite_with_its_old_homes_as_re_exports():
    assert verify_mod.hermite_quintic is stops.hermite_quintic is motion.hermite_quintic
    assert PROFILE_COLUMNS[:7] == list(motion.SAMPLE_COLUMNS)


def test_samples_are_read_only_copies_of_one_length():
    a = np.arange(4.0)
    ms = MotionSamples(a, a, a, a, a, a, a)
    a[0] = 99.0
    assert ms.t[0] == 0.0 and len(ms) == 4 and ms.duration == 3.0
    with pytest.raises(ValueError):
        ms.x[0] = 1.0
    with pytest.raises(ValueError, match="l_dot has 3 samples, t has 4"):
        MotionSamples(a, a, a, a, a, a[:3], a)
    with pytest.raises(TypeError, match="missing"):
        MotionSamples.of(object())


def test_plan_profile_commands_and_series_expose_the_same_samples(qs_plan):
    from laydown_opt.drive.profile import MotorProfile
    from laydown_opt.figures import series

    ps = qs_plan.samples
    for k in SAMPLE_FIELDS:
        np.testing.assert_array_equal(getattr(ps, k), getattr(qs_plan, k))
    prof = MotorProfile.from_motion(qs_plan.task, ps, control_rate_hz=100.0)
    cmd = commands_of(prof.samples)
    ser = series._profile_series(prof)
    for src in (prof.samples, cmd.samples, ser.samples, MotionSamples.of(prof)):
        for k in SAMPLE_FIELDS:
            np.testing.assert_array_equal(getattr(src, k), getattr(qs_plan, k))
    # the profile's forces come from its samples (eq. 8 closure): the nodes' phi
    np.testing.assert_allclose(prof.phi, qs_plan.phi, atol=1e-9)


def test_the_execution_input_follows_the_one_hermite():
    """The compliant model's commanded input (a CasADi table lookup) is the verifier's
    quintic Hermite between samples, to round-off, on a random profile."""
    c = _random_commands()
    tt = ca.MX.sym("t")
    f = ca.Function("u", [tt], list(_input_expr(c, tt)))
    s = np.array([0.13, 0.5, 0.91])
    h = np.diff(c.t)
    ref = [hermite_quintic(h, c.x[:-1], c.x_dot[:-1], c.x_ddot[:-1], c.x[1:], c.x_dot[1:],
                           c.x_ddot[1:], s),
           hermite_quintic(h, c.l[:-1], c.l_dot[:-1], c.l_ddot[:-1], c.l[1:], c.l_dot[1:],
                           c.l_ddot[1:], s)]
    tq = c.t[:-1, None] + h[:, None] * s[None, :]
    got = np.array([[np.asarray(v).item() for v in f(ti)] for ti in tq.ravel()])
    for j, want in enumerate((ref[0][0], ref[0][1], ref[1][0], ref[1][1])):
        np.testing.assert_allclose(got[:, j], want.ravel(), rtol=1e-12,
                                   atol=1e-12 * np.abs(want).max())
    # and at the samples themselves the input is the commanded state
    at = np.array([[np.asarray(v).item() for v in f(ti)] for ti in c.t[:-1]])
    np.testing.assert_allclose(at, np.column_stack([c.x, c.x_dot, c.l, c.l_dot])[:-1],
                               rtol=1e-12, atol=1e-12)

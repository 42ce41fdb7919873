"""Property-based suite (issue 7, item 4): random tasks and random lifts, fixed profile.

Lay-down: hypothesis draws payloads, cranes, drive limits, margins and start/end angles
within and somewhat beyond sensible ranges (many draws are infeasible, some are not even
valid configurations).  For every draw, :func:`laydown_opt.pipeline.plan_and_export`
either

* writes a profile that an independent replay written here accepts (law-of-cosines
  geometry, closure derivatives, Newton-Euler forces of a rod pinned at O, every margin
  and drive limit at every sample, the boundary states) and that
  :func:`laydown_opt.verify.verify` passes again from the file's own contents, or
* returns ``success = False`` with a message that names a constraint family or key,
  and leaves the output directory empty (no staging directory either),

never raises anything else, and stays within a wall-time and iteration bound.  A draw
that is not a valid configuration must raise :class:`ConfigError` naming its key.

Lift-off: random scenarios on short horizons never give NaN and never a negative ground
force.

The hypothesis profile is fixed (``derandomize=True``, bounded ``max_examples``, no
deadline, no example database) so CI runs the same draws every time.
"""

from __future__ import annotations

import math
import os
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, event, example, given, settings
from hypothesis import strategies as st

from laydown_opt.config import (
    AxisLimits,
    ConfigError,
    Crane,
    G,
    LaydownSpec,
    LaydownTask,
    Limits,
    Margins,
    OutputOptions,
    Payload,
)
from laydown_opt.planner.options import SolverOptions
from laydown_opt.verify import VerifyOptions

PROFILE = dict(derandomize=True, deadline=None, database=None, print_blob=False,
               phases=[Phase.explicit, Phase.generate],  # no shrinking: bounded time
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                      HealthCheck.function_scoped_fixture])
LAYDOWN_EXAMPLES = int(os.environ.get("LAYDOWN_PROPERTY_EXAMPLES", "25"))
LIFT_EXAMPLES = int(os.environ.get("LIFT_PROPERTY_EXAMPLES", "40"))
HANG_GUARD_S = 1800
"""pytest-timeout of a whole property test: a hang guard, not a speed assertion (speed is
measured by benchmarks/, never asserted); the iteration bounds below are the real limit."""

MAX_ITER = 300
MAX_WALL_TIME = 120.0  # the default: load must not change a draw's outcome
"""Ipopt limits per solve (the wall time is the planner's default).  Where the wall-time
limit binds, the outcome of a draw depends on the machine's load (converged, or a failure
that names the Ipopt limit); both satisfy the property, so the test does not flake."""
N_ATTEMPTS = 6 * (SolverOptions().max_dense_rounds + 1) + 2
"""Ipopt solves one plan may make: six starting points, each with up to
``max_dense_rounds + 1`` rounds, plus the coarse and feasible-first solves."""

SOLVER_LIMIT = re.compile(r"Ipopt stopped: Maximum_(Iterations|WallTime|CpuTime)_Exceeded")
"""A numerical failure names no constraint (there is none to name) but must name the
solver limit that stopped it."""

FAMILY_WORDS = re.compile(
    r"slip|pivot|tension|side.pull|stable|cable angle|reach|velocity|acceleration|jerk|"
    r"drive limits|limits\.|margins\.|laydown\.|payload\.|crane\.", re.I)
"""A failure message must name at least one constraint family or configuration key."""


# ============================================================ lay-down draws
@st.composite
def tasks(draw):
    """A LaydownTask (or the ConfigError its values raise).

    Half the draws are "wide" (every value over a wide range: many are statically
    infeasible or invalid), half are "near" the ingot example with faster drives, tighter
    or looser margins and other friction (the dynamic constraints bind, re-plans happen).
    """
    f = lambda lo, hi: draw(st.floats(lo, hi, allow_nan=False))  # noqa: E731
    if draw(st.sampled_from(["wide", "near"])) == "wide":
        L = f(1.0, 20.0)
        vals = dict(
            mass=10 ** f(2.0, 5.0), length=L, mu=f(0.08, 1.2), rho=f(0.3, 0.56),
            H=L * f(0.99, 2.2),                       # below 1: an invalid crane
            side_pull=f(1.0, 30.0),
            trolley=(f(0.05, 1.5), f(0.05, 1.5), f(0.1, 3.0)),
            hoist=(f(0.05, 1.0), f(0.05, 1.0), f(0.1, 3.0)),
            util=f(0.3, 1.0), fj=f(0.0, 0.45), tmin=f(0.0, 0.6),
            phi_start=f(1.0, 40.0),
        )
        vals["phi_end"] = vals["phi_start"] + f(2.0, 75.0)      # beyond 90: invalid
        vals["theta_margin"] = f(0.2, 4.0)
        vals["theta_start"] = f(-8.0, vals["phi_start"] + 1.0)  # also outside the band
    else:
        L = 10.0 * f(0.5, 1.5)
        k = f(0.7, 3.0)                                         # drive speed-up
        vals = dict(
            mass=8400.0 * 10 ** f(-1.0, 1.0), length=L, mu=0.6 * f(0.25, 1.5),
            rho=f(0.4, 0.55), H=L * f(1.05, 1.6), side_pull=10.0 * f(0.5, 2.0),
            trolley=(0.5 * k, 0.3 * k, 0.5 * k), hoist=(0.3 * k, 0.3 * k, 0.5 * k),
            util=f(0.6, 1.0), fj=f(0.0, 0.2), tmin=f(0.0, 0.3),
            phi_start=f(3.0, 8.0), theta_margin=2.0,
        )
        vals["phi_end"] = f(45.0, 90.0)
        vals["theta_start"] = f(-1.0, 1.0)
    try:
        p = Payload(vals["mass"], L, vals["mu"], com_distance=vals["rho"] * L)
        ax = lambda n, v: AxisLimits(*v, name=n)  # noqa: E731
        task = LaydownTask(
            p, Crane(vals["H"]),
            Limits(math.radians(vals["side_pull"]), ax("trolley", vals["trolley"]),
                   ax("hoist", vals["hoist"])),
            Margins(vals["util"], vals["fj"], vals["tmin"]),
            LaydownSpec(math.radians(vals["phi_start"]), math.radians(vals["phi_end"]),
                        math.radians(vals["theta_start"]), math.radians(vals["theta_margin"])),
            OutputOptions(100.0), name="draw")
    except ConfigError as exc:
        return exc, vals
    return task, vals


def _read_csv(path):
    meta, header, rows = {}, None, []
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            k, _, v = line[1:].partition(":")
            meta[k.strip()] = v.strip()
        elif header is None:
            header = line.split(",")
        else:
            rows.append([float(c) for c in line.split(",")])
    arr = np.array(rows)
    return meta, {h: arr[:, i] for i, h in enumerate(header)}


def _replay(task, c):
    """Independent replay of exported samples; raises AssertionError on any violation.

    Geometry: the payload's top P = L (sin phi, cos phi) and the trolley (x, H) are a
    cable length l apart, so phi is the stable-branch root of
    ``(x - L sin phi)^2 + (H - L cos phi)^2 = l^2``; phi_dot and phi_ddot follow from
    differentiating that closure (f_phi phi_dot + f_x x_dot + f_l l_dot = 0 and its time
    derivative) with the exported velocities and accelerations.  Forces: moments about O
    give T, the centre-of-mass acceleration the pivot reactions.
    """
    p, H, lim, mg_ = task.payload, task.crane.trolley_height, task.limits, task.margins
    L, d, I, m = p.length, p.com_distance, p.inertia_about_pivot, p.mass
    mg = m * G
    t = c["t_s"]
    x, xd, xdd = c["trolley_pos_m"], c["trolley_vel_mps"], c["trolley_acc_mps2"]
    l, ld, ldd = c["hoist_len_m"], c["hoist_vel_mps"], c["hoist_acc_mps2"]
    # time grid at the control rate
    dt = np.diff(t)
    assert t.size >= 2
    np.testing.assert_allclose(dt, 1.0 / task.output.control_rate_hz, rtol=1e-6)
    # stable-branch angles: the larger root in phi of the law of cosines about O
    D = np.hypot(x, H)
    cosarg = (L**2 + D**2 - l**2) / (2 * L * D)
    assert np.all(np.abs(cosarg) <= 1.0 + 1e-12), "a sample is out of reach"
    phi = np.arctan2(x, H) + np.arccos(np.clip(cosarg, -1.0, 1.0))
    s, co = np.sin(phi), np.cos(phi)
    theta = np.arctan2(x - L * s, H - L * co)
    np.testing.assert_allclose(np.radians(c["phi_deg"]), phi, atol=1e-7)
    np.testing.assert_allclose(np.radians(c["theta_deg"]), theta, atol=1e-7)
    # closure derivatives
    f_phi = 2 * L * (H * s - x * co)
    f_x = 2 * (x - L * s)
    f_l = -2 * l
    phid = -(f_x * xd + f_l * ld) / f_phi
    df_phi = 2 * L * (H * co * phid - xd * co + x * s * phid)
    df_x = 2 * (xd - L * co * phid)
    df_l = -2 * ld
    phidd = -(df_phi * phid + df_x * xd + f_x * xdd + df_l * ld + f_l * ldd) / f_phi
    # Newton-Euler of a rod pinned at O: moments about O, then the pivot reaction
    T = (mg * d * s - I * phidd) / (L * np.sin(phi - theta))
    Fi = m * d * (phidd * co - phid**2 * s) - T * np.sin(theta)
    Fj = mg - m * d * (phidd * s + phid**2 * co) - T * np.cos(theta)
    for col, mine in (("tension_N", T), ("pivot_fi_N", Fi), ("pivot_fj_N", Fj)):
        np.testing.assert_allclose(c[col], mine, rtol=1e-6, atol=1e-6 * mg, err_msg=col)
    tol = 1e-6 * mg
    assert np.all(np.abs(Fi) <= mg_.friction_utilisation * p.mu_static * Fj + tol), "slip"
    assert np.all(Fj >= mg_.min_pivot_force_fraction * mg - tol), "pivot force"
    assert np.all(T >= mg_.min_tension_fraction * mg - tol), "tension"
    # angles to the verifier's documented tolerance (VerifyOptions.atol: 1e-6 m g or rad,
    # 0.00006 deg), as the forces above are held to 1e-6 m g
    atol = VerifyOptions().atol
    assert np.all(np.abs(theta) <= lim.side_pull + atol), "side pull"
    assert np.all(phi - theta >= task.laydown.theta_margin - atol), "stable branch"
    # drive limits and consistency of the samples (cubic between samples)
    for pos, vel, acc, al in ((x, xd, xdd, lim.trolley), (l, ld, ldd, lim.hoist)):
        assert np.abs(vel).max() <= al.max_velocity * (1 + 1e-9)
        assert np.abs(acc).max() <= al.max_acceleration * (1 + 1e-9)
        assert np.abs(np.diff(acc) / dt).max() <= al.max_jerk * (1 + 1e-6)
        step = (vel[1:] + vel[:-1]) / 2 * dt + (acc[:-1] - acc[1:]) * dt**2 / 12
        assert np.abs(np.diff(pos) - step).max() <= al.max_jerk * dt.max() ** 3 + 1e-9
    # boundary: from (phi_start, theta_start) at rest to phi_end at rest
    ld_ = task.laydown
    assert abs(phi[0] - ld_.phi_start) < math.radians(1e-3)
    assert abs(theta[0] - ld_.theta_start) < math.radians(1e-3)
    assert abs(phi[-1] - ld_.phi_end) < math.radians(0.05)
    for v in (xd, ld, xdd, ldd):
        assert abs(v[0]) < 1e-9 and abs(v[-1]) < 1e-6


def _assert_empty(out):
    assert not out.exists() or not any(out.iterdir()), sorted(out.iterdir())
    assert not [q for q in out.parent.iterdir() if q.name.startswith(f".{out.name}.")]


def _hard_task():
    """Found by an 80-draw run: every first solve converges, every dense-check re-solve
    runs into the Ipopt wall-time limit (about 30 s in all, a numerical failure)."""
    vals = {"near": True}
    task = LaydownTask(
        Payload(889.8444146257915, 8.939022435380085, 0.8362326106336788,
                com_distance=4.1516079297724735,  # inertia: the old default m L^2 / 3
                inertia_about_pivot=889.8444146257915 * 8.939022435380085**2 / 3.0),
        Crane(9.38597355714909),
        Limits(0.2840141561420115,
               AxisLimits(1.3153608587974714, 0.7892165152784828, 1.3153608587974714,
                          name="trolley"),
               AxisLimits(0.7892165152784828, 0.7892165152784828, 1.3153608587974714,
                          name="hoist")),
        Margins(0.6594421821114731, 0.10541024650173905, 0.26773242524241625),
        LaydownSpec(0.13378265024280755, 1.314114742793759, 0.0018397558667941811,
                    math.radians(2.0)), name="hard")
    return task, vals


@pytest.mark.slow
@pytest.mark.timeout(HANG_GUARD_S)
@settings(max_examples=LAYDOWN_EXAMPLES, **PROFILE)
@given(draw=tasks(), n=st.integers(20, 30))
@example(draw=_hard_task(), n=28)
def test_random_task_is_verified_or_fails_cleanly(draw, n, tmp_path_factory):
    from laydown_opt.drive.profile import read_profile_csv
    from laydown_opt.pipeline import plan_and_export
    from laydown_opt.planner.options import SolverOptions
    from laydown_opt.verify import verify

    task, vals = draw
    if isinstance(task, ConfigError):
        # not a valid task: the error names the key, and nothing can be planned from it
        assert task.key and task.key in str(task) and task.valid, vals
        event(f"config error: {task.key}")
        return
    out = tmp_path_factory.mktemp("draw") / "out"
    opts = SolverOptions(n_intervals=n, max_iter=MAX_ITER, max_wall_time=MAX_WALL_TIME)
    res = plan_and_export(task, out, options=opts, figures=False, execution_check=False)
    for plan in [res.plan] + [h for h in ([res.profile.info.get("plan")] if res.profile
                                         else []) if h is not None]:
        assert plan.iterations <= N_ATTEMPTS * MAX_ITER, (plan.iterations, vals)
    if not res.success and res.stage == "release":
        # refused by the release gate (safe stops are required by default): the message
        # names the failing check, the refusal report lies under rejected/, and no motor
        # profile exists anywhere
        assert re.search(r"(rigid_replay|stop_check|compliant\w*|monte_carlo|lift\w*): FAILED",
                         res.message), res.message
        assert (out / "rejected" / "report.md").is_file()
        assert not list(out.parent.rglob("motor_profile.csv"))
        event("refused by the release gate")
        return
    if not res.success:
        assert res.stage in ("plan", "verify"), (res.stage, res.message)
        event(f"failed at {res.stage}: {res.plan.status.value}")
        if res.plan.status.value == "max_iter" and SOLVER_LIMIT.search(res.message):
            event("numerical failure (solver limit), no constraint to name")
        else:
            assert FAMILY_WORDS.search(res.message), (res.message, vals)
        _assert_empty(out)
        return
    assert sorted(q.name for q in out.iterdir()) == ["motor_profile.csv", "plan.csv",
                                                      "report.html", "report.md"]
    meta, cols = _read_csv(out / "motor_profile.csv")
    assert task.task_hash() in meta["task_hash"] and meta["rigid_replay"] == "passed"
    _replay(task, cols)
    again = verify(read_profile_csv(out / "motor_profile.csv").to_profile(task), task)
    assert again.passed, again.message
    assert res.profile.duration >= res.plan.lower_bound - 1e-6
    event("verified and replayed")


# ============================================================ lift-off draws
@st.composite
def scenarios(draw):
    from liftoff import LiftScenario
    from liftoff.params import Crane as LCrane
    from liftoff.params import Friction, Ground, Hoist, Hook, PayloadBox, Rigging

    f = lambda lo, hi: draw(st.floats(lo, hi, allow_nan=False))  # noqa: E731
    width, height = f(0.3, 2.0), f(0.1, 0.8)
    mu_s = f(0.05, 1.0)
    law = draw(st.sampled_from(["coulomb", "bristle"]))
    rig = width / 2 * f(1.05, 2.5)
    lift = f(0.005, 0.1)
    sc = LiftScenario(
        offset=f(-1.5, 1.5), lift_height=lift, t_end=3.0,
        payload=PayloadBox(mass=f(5.0, 400.0), width=width, height=height),
        ground=Ground(stiffness=10 ** f(4.5, 6.0), damping=10 ** f(3.0, 4.8)),
        friction=Friction(law=law, mu_static=mu_s, mu_kinetic=mu_s * f(0.2, 1.0)),
        rigging=Rigging(length=rig, stiffness=10 ** f(5.0, 6.5), damping=10 ** f(3.0, 4.3)),
        hook=Hook(mass=f(1.0, 20.0)),
        crane=LCrane(trolley_height=height + lift + rig + 0.1 + f(0.5, 4.0)),
        hoist=Hoist(speed=f(0.0, 0.15), ramp_time=f(0.1, 1.0)),
        name="draw")
    return sc, draw(st.floats(1.0, 6.0))


@pytest.mark.slow
@pytest.mark.timeout(HANG_GUARD_S)
@settings(max_examples=LIFT_EXAMPLES, **PROFILE)
@given(draw=scenarios())
def test_random_lift_has_no_nan_and_no_negative_ground_force(draw, caplog):
    from liftoff import simulate

    sc, t_end = draw
    caplog.clear()
    res = simulate(sc, t_end, output_rate_hz=200)
    if any("static balance did not converge" in r.getMessage() for r in caplog.records):
        event("initial static balance did not converge (logged warning)")
    assert res.success, res.message
    assert np.isfinite(res.states).all()
    for name, y in res.series.items():
        assert np.isfinite(y).all(), name
    for k in ("c", "d"):
        assert res[f"normal_{k}"].min() >= 0.0
    nums = list(_numbers(res.metrics()))
    assert nums and all(math.isfinite(v) for v in nums)


def _numbers(obj):
    """Every float or int inside a nested metrics dict/list."""
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield float(obj)

"""The release gate (issue 11) and the typed contracts of the pipeline (issue 10 item 3).

Every test asserts something that would be false if the gate were wrong: a refused profile
leaves no ``motor_profile.csv``; an override is in the metadata; after a second round the
written plan is the one the profile was smoothed from; the coordinated stop stays on the
path within the drive limits; the Monte Carlo samples what the task states.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from laydown_opt.config import ConfigError, G, Release, load_task, task_from_dict
from laydown_opt.drive.profile import ProfileStatus, UnverifiedProfileError, read_profile_csv
from laydown_opt.execution.check import clopper_pearson_upper, monte_carlo
from laydown_opt.execution.commands import hold_commands
from laydown_opt.execution.params import ExecutionParams
from laydown_opt.model import envelope, geometry
from laydown_opt.pipeline import PipelineStage, plan_and_export
from laydown_opt.planner.options import SolverOptions

FAST = SolverOptions(n_intervals=20)


def _with_release(task, **kw):
    return dataclasses.replace(task, release=dataclasses.replace(task.release, **kw))


# ----------------------------------------------------------------- config and statistics
@pytest.mark.parametrize("key,value", [("slip_limit", 0.0), ("slip_limit", 1.0),
                                       ("max_risk", 0.0), ("monte_carlo_draws", -1),
                                       ("risk_confidence", 1.0), ("stop_mode", "fast"),
                                       ("require_safe_stops", 1), ("max_rounds", 0),
                                       ("stress_ea_factor", 1.5)])
def test_release_keys_are_validated_with_their_toml_names(key, value):
    with pytest.raises(ConfigError) as exc:
        Release(**{key: value})
    assert exc.value.key == f"release.{key}" and repr(value) in str(exc.value)


def test_release_section_is_read_from_toml():
    data = {"payload": {"mass": 100.0, "length": 2.0, "mu_static": 0.5},
            "crane": {"trolley_height": 3.0},
            "limits": {"side_pull_deg": 10,
                       "trolley": {"max_velocity": 0.5, "max_acceleration": 0.3,
                                   "max_jerk": 0.5},
                       "hoist": {"max_velocity": 0.3, "max_acceleration": 0.3,
                                 "max_jerk": 0.5}},
            "laydown": {"phi_start_deg": 5, "phi_end_deg": 90},
            "release": {"slip_limit": 0.002, "monte_carlo_draws": 50}}
    t = task_from_dict(data)
    assert t.release.slip_limit == 0.002 and t.release.monte_carlo_draws == 50
    data["release"]["slip_limt"] = 1
    with pytest.raises(ConfigError, match="slip_limt"):
        task_from_dict(data)


def test_clopper_pearson_bound_has_its_closed_form():
    # k = 0: the bound solves (1 - p)^n = 1 - confidence
    assert clopper_pearson_upper(0, 20, 0.95) == pytest.approx(1 - 0.05 ** (1 / 20), rel=1e-9)
    assert clopper_pearson_upper(0, 20, 0.95) == pytest.approx(0.1391, abs=1e-4)
    # k = n - 1: P(X >= n - 1 | p) = 1 - confidence ... monotone in k, and 1 at k = n
    b = [clopper_pearson_upper(k, 20) for k in range(21)]
    assert all(x < y for x, y in zip(b, b[1:])) and b[-1] == 1.0


# ----------------------------------------------------------------- rope from the task
def test_execution_rope_comes_from_the_task(ingot_task):
    """n falls of EA with extra rope e: k = n^2 EA / (n u + e) = (n EA) / (u + e / n)."""
    crane = dataclasses.replace(ingot_task.crane, rope_ea=5e6, rope_falls=4, rope_extra=12.0,
                                rope_damping_ratio=0.01)
    task = dataclasses.replace(ingot_task, crane=crane)
    rp = ExecutionParams().resolved(task)
    u = 7.0
    k_model = rp["cable_ea"] / (u + rp["rope_extra"])
    assert k_model == pytest.approx(16 * 5e6 / (4 * u + 12.0), rel=1e-12)
    assert rp["cable_damping_ratio"] == 0.01
    # the stress case adds physical rope to the task's
    rp2 = ExecutionParams(rope_extra=20.0).resolved(task)
    assert rp2["rope_extra"] * 4 == pytest.approx(32.0)
    # no rope data: a steel rope sized for m g over the falls (EA ~ 327 m g equivalent)
    rp0 = ExecutionParams().resolved(ingot_task)
    assert rp0["cable_ea"] / (ingot_task.payload.mass * G) == pytest.approx(327, rel=0.02)


# ----------------------------------------------------------------- honest Monte Carlo
def test_monte_carlo_samples_the_stated_ranges_and_reports_beyond_separately(ingot_task):
    pay = dataclasses.replace(ingot_task.payload, mu_static_range=(0.3, 0.5),
                              com_distance_range=(4.5, 5.5))
    task = dataclasses.replace(ingot_task, payload=pay)
    hold = hold_commands(*(float(v) for v in geometry.config_from_angles(
        math.radians(20), 0.0, 10.0, 12.0)), 0.3)
    mc = monte_carlo(hold, task, n=12, seed=1, beyond=12)
    mu, com, inr = mc.draws["mu_static"], mc.draws["com_distance"], mc.in_range
    assert np.all((mu[inr] >= 0.3) & (mu[inr] <= 0.5))
    assert np.all((com[inr] >= 4.5) & (com[inr] <= 5.5))
    # the draws spread over the range, not around its midpoint
    assert mu[inr].min() < 0.34 and mu[inr].max() > 0.46
    assert np.all((mu[~inr] >= 0.3 * 0.8) & (mu[~inr] <= 0.5 * 1.2))
    assert np.any((mu[~inr] < 0.3) | (mu[~inr] > 0.5))
    z = mc.draws["cable_damping_ratio"]
    assert np.all((z >= 0.005) & (z <= 0.03))
    assert mc.n == 12 and mc.n_beyond == 12


def test_static_friction_failures_are_classified_static(ingot):
    """A hold at theta_mu2 of mu = 0.6: every draw below 0.6 slips, and the rigid model says
    it is a static-friction failure; the report recommends a robust mu range."""
    phi, mu = math.radians(30.0), ingot.payload.mu_static
    theta = float(envelope.theta_mu2(phi, mu))
    L, H = ingot.payload.length, ingot.crane.trolley_height
    x, l = (float(v) for v in geometry.config_from_angles(phi, theta, L, H))  # noqa: E741
    mc = monte_carlo(hold_commands(x, l, 1.0), ingot, n=1, beyond=10, seed=0,
                     spread={"mu_static": 0.3, "mass": 0.0, "com_distance": 0.0,
                             "cable_ea": 0.0},
                     rope_ranges={"cable_damping_ratio": (0.02, 0.02), "rope_extra": (0, 0)})
    below = mc.draws["mu_static"] < mu * (1 - 1e-3)
    b = ~mc.in_range
    np.testing.assert_array_equal(mc.failed[b & below], True)
    assert np.all(mc.mode[mc.failed] == "static")
    assert mc.count("static", beyond=True) == int(np.sum(mc.failed & b))
    assert mc.lowest_failing_mu() == pytest.approx(mc.draws["mu_static"][mc.failed].min())


@pytest.fixture(scope="module")
def ingot():
    return load_task("examples/ingot.toml")


# ----------------------------------------------------------------- the gate in the pipeline
def _strict(task):
    # the bristle pre-slide of a holding pivot is ~10 um: a 1 um slip limit must fail
    return _with_release(task, slip_limit=1e-6, max_rounds=1, monte_carlo_draws=0)


def test_profile_failing_the_compliant_check_is_never_written(ingot, tmp_path):
    out = tmp_path / "out"
    res = plan_and_export(_strict(ingot), out, options=FAST, figures=False)
    assert not res.success and res.stage == PipelineStage.RELEASE
    assert res.profile.status == ProfileStatus.REJECTED and res.profile.verified
    assert not list(out.rglob("motor_profile.csv")) and not (out / "plan.csv").exists()
    text = (out / "rejected" / "report.md").read_text()
    first, verdict = text.splitlines()[0], text.splitlines()[2]
    assert first.startswith("# NOT RELEASED")
    assert "compliant_nominal" in verdict and "mm (slip)" in verdict
    slip = res.release.get("compliant_nominal").value
    assert slip > 1e-3  # mm: the measured pre-slide exceeds the 1 um limit
    assert f"{slip:.4g}" in verdict
    with pytest.raises(UnverifiedProfileError, match="release gate rejected"):
        res.profile.to_csv(tmp_path / "x.csv")


def test_override_is_explicit_and_recorded_in_the_metadata(ingot, tmp_path):
    out = tmp_path / "out"
    res = plan_and_export(_strict(ingot), out, options=FAST, figures=False,
                          release_override="site trial, engineer on duty")
    assert res.success and res.profile.status == ProfileStatus.RELEASED_BY_OVERRIDE
    md = read_profile_csv(out / "motor_profile.csv").metadata
    assert md["release"] == "released_by_override" and md["verification"] == "override"
    assert md["release_override"]["reason"].startswith("site trial, engineer on duty")
    assert "compliant_nominal" in md["release_override"]["failed_checks"]
    assert md["release_checks"]["compliant_nominal"]["result"] == "FAILED"
    assert md["release_checks"]["rigid_replay"]["result"] == "passed"
    assert md["rigid_replay"] == "passed"
    with pytest.raises(ConfigError, match="release_override"):
        plan_and_export(ingot, out, options=FAST, release_override="  ")


def test_second_round_files_describe_the_plan_the_profile_came_from(ingot, tmp_path,
                                                                    monkeypatch):
    """Force one failed verification: the re-plan (tighter side pull) must be what plan.csv,
    the report and the figures show, beside the profile smoothed from it."""
    import laydown_opt.figures.save as save_mod
    import laydown_opt.verify as verify_mod
    from laydown_opt.verify import WorstMargin

    real = verify_mod.verify
    calls = []

    def flaky(profile, task=None, **kw):
        res = real(profile, task, **kw)
        calls.append(profile)
        if len(calls) == 1:
            res.passed = False
            res.failed = ["side_pull"]
            res.worst["side_pull"] = WorstMargin("side_pull", -0.01, 1.0, 0.2, "rad")
        return res

    seen = {}
    real_figs = save_mod.save_plan_figures

    def spy(plan, out, **kw):
        seen["plan"] = plan
        return real_figs(plan, out, **kw)

    monkeypatch.setattr(verify_mod, "verify", flaky)
    monkeypatch.setattr(save_mod, "save_plan_figures", spy)
    out = tmp_path / "out"
    res = plan_and_export(ingot, out, options=FAST, figures=True, animate=False,
                          execution_check=False)
    assert res.success, res.message
    prof = res.profile
    assert prof.rounds == 2 and len(calls) == 2
    first, second = calls[0].plan, prof.plan
    assert second is not first and second.duration != pytest.approx(first.duration, abs=1e-3)
    assert res.final_plan is second and seen["plan"] is second
    plan_csv = read_profile_csv(out / "plan.csv")
    md = read_profile_csv(out / "motor_profile.csv").metadata
    assert plan_csv["t_s"][-1] == pytest.approx(second.duration, abs=1e-6)
    assert md["plan_duration_s"] == pytest.approx(second.duration, abs=1e-9)
    report = (out / "report.md").read_text()
    assert f"| plan duration | {second.duration:.3f} s |" in report
    assert f"{first.duration:.3f} s |" not in report.split("| plan duration |")[1][:20]


# ----------------------------------------------------------------- coordinated stops
@pytest.mark.slow
def test_coordinated_stop_stays_on_the_path_within_the_limits(qs_plan, ingot_task):
    from laydown_opt.drive.smoothing import smooth
    from laydown_opt.drive.stops import coordinated_stops

    p = smooth(qs_plan, task=ingot_task)
    P = np.column_stack([p.x, p.l])
    V = np.column_stack([p.x_dot, p.l_dot])
    A = np.column_stack([p.x_ddot, p.l_ddot])
    b = coordinated_stops(p.t, P, V, A, ingot_task.limits)
    assert b.coordinated.all()
    lim = ingot_task.limits
    vm = np.array([lim.trolley.max_velocity, lim.hoist.max_velocity])
    am = np.array([lim.trolley.max_acceleration, lim.hoist.max_acceleration])
    jm = np.array([lim.trolley.max_jerk, lim.hoist.max_jerk])
    h = b.h
    for i in range(0, b.n, max(1, b.n // 40)):
        a_, z = b.offsets[i], b.offsets[i + 1]
        sp, sv, sa = b.P[a_:z], b.V[a_:z], b.A[a_:z]
        assert np.all(np.abs(sv) <= vm * (1 + 1e-9)) and np.all(np.abs(sa) <= am * (1 + 1e-9))
        assert np.all(np.abs(np.diff(sa, axis=0)) <= jm * h * (1 + 1e-6))
        np.testing.assert_allclose(sp[0], P[i], atol=1e-12)
        assert np.all(np.abs(sv[-1]) < 1e-12) and np.all(np.abs(sa[-1]) < 1e-12)
        # on the path: every stop position lies on the profile's polyline ahead of sample i
        # (chord error of the 1 cycle segments only, micrometres), never beside it
        seg0, seg1 = P[i:-1][None], P[i + 1:][None]
        q = sp[:, None, :]
        e = seg1 - seg0
        w = np.clip(np.sum((q - seg0) * e, axis=2) / np.maximum(np.sum(e * e, axis=2), 1e-30),
                    0, 1)
        dist = np.linalg.norm(q - (seg0 + w[..., None] * e), axis=2).min(axis=1)
        assert dist.max() < 1e-5
    # the stop is no faster than either drive's own time-optimal stop from the same state
    from laydown_opt.drive.stops import stop_moves
    ind = stop_moves(P, V, A, lim)
    assert np.all(b.duration >= ind.duration - h - 1e-9)


def _assert_stops_keep_the_pivot_stuck(d, task):
    """Rebuild the coordinated stop from every sample of the CSV ``d`` and push it through
    the rigid model (dynamics.evaluate, no margins): |F_i| <= mu F_j, F_j > 0 and T > 0 at
    every cycle of every stop and half-way between cycles (the quintic Hermite a drive
    interpolates), for every payload scenario."""
    from laydown_opt.drive.stops import replay_coordinated_stops

    r = replay_coordinated_stops(d, task)
    assert r.stops == len(d["t_s"])
    assert r.slip >= 0.0, r
    assert r.lift > 0.0 and r.taut > 0.0, r


def test_stop_replay_of_a_profile_at_rest_is_the_static_balance(qs_plan, ingot_task):
    """Held at rest, every stop has zero length: the replay's margins are the static force
    balance of that pose, and it says unsafe once mu_s is below |F_i| / F_j there."""
    import dataclasses

    from laydown_opt.drive.smoothing import smooth
    from laydown_opt.drive.stops import replay_coordinated_stops
    from laydown_opt.model import dynamics
    from laydown_opt.motion import MotionSamples

    p = smooth(qs_plan, task=ingot_task)
    k = p.t.size // 2
    n, z = 12, np.zeros(12)
    rest = MotionSamples(np.arange(n) * (p.t[1] - p.t[0]), np.full(n, p.x[k]), z, z,
                         np.full(n, p.l[k]), z, z)
    sc = ingot_task.payload.scenarios()
    assert len(sc) == 1
    ev = dynamics.evaluate(sc[0], ingot_task.crane.trolley_height, p.x[k], 0, 0, p.l[k], 0, 0)
    r = replay_coordinated_stops(rest, ingot_task)
    assert r.stops == n and r.fallbacks == 0
    assert r.slip == pytest.approx(float(sc[0].mu_static * ev["F_j"] - abs(ev["F_i"])),
                                   rel=1e-9)
    assert r.lift == pytest.approx(float(ev["F_j"]), rel=1e-9)
    assert r.taut == pytest.approx(float(ev["T"]), rel=1e-9)
    assert r.safe
    low = 0.9 * float(abs(ev["F_i"]) / ev["F_j"])
    slippery = dataclasses.replace(
        ingot_task, payload=dataclasses.replace(ingot_task.payload, mu_static=low))
    assert not replay_coordinated_stops(rest, slippery).safe
    # moving: each stop starts at its sample, so no stop is safer than the motion itself
    full = replay_coordinated_stops(p, ingot_task, every=97)
    assert full.stops == len(range(0, p.t.size, 97))
    ev = dynamics.evaluate(sc[0], ingot_task.crane.trolley_height, p.x[::97], p.x_dot[::97],
                           p.x_ddot[::97], p.l[::97], p.l_dot[::97], p.l_ddot[::97])
    assert full.slip <= float(np.min(sc[0].mu_static * ev["F_j"] - np.abs(ev["F_i"]))) + 1e-9
    assert full.taut <= float(np.min(ev["T"])) + 1e-9


@pytest.mark.slow
def test_released_box_stops_keep_the_pivot_stuck_replayed_independently(tmp_path):
    """Safe stops (the default) on the wooden box: released, and the coordinated stop from
    every sample, rebuilt here from the CSV, keeps the pivot stuck on the rigid model."""
    task = _with_release(load_task("examples/wooden_box.toml"), monte_carlo_draws=5,
                         max_risk=0.5)
    assert task.release.require_safe_stops       # the default
    out = tmp_path / "out"
    res = plan_and_export(task, out, options=SolverOptions(n_intervals=30, max_wall_time=60),
                          figures=False)   # wall time: a loaded CI machine is not a failure
    assert res.success, res.message
    assert res.release.get("stop_check").passed is True
    _assert_stops_keep_the_pivot_stuck(read_profile_csv(out / "motor_profile.csv"), task)


@pytest.mark.slow
def test_tall_crane_task_is_released_safe_or_refused_with_a_reason(tmp_path):
    """The issue's 10 t, 12 m payload under a 40 m trolley: never released unsafe."""
    from laydown_opt.execution.check import execute_profile

    data = {"payload": {"mass": 10000.0, "length": 12.0, "mu_static": 0.45},
            "crane": {"trolley_height": 40.0},
            "limits": {"side_pull_deg": 6,
                       "trolley": {"max_velocity": 0.6, "max_acceleration": 0.3,
                                   "max_jerk": 0.6},
                       "hoist": {"max_velocity": 0.5, "max_acceleration": 0.4,
                                 "max_jerk": 0.8}},
            "laydown": {"phi_start_deg": 5, "phi_end_deg": 90},
            "release": {"monte_carlo_draws": 5, "max_risk": 0.5}}
    task = task_from_dict(data, name="tall")
    out = tmp_path / "out"
    res = plan_and_export(task, out, options=FAST, figures=False)
    if res.success:
        assert res.release.get("stop_check").passed is True
        _assert_stops_keep_the_pivot_stuck(read_profile_csv(out / "motor_profile.csv"), task)
        prof = read_profile_csv(out / "motor_profile.csv").to_profile(task)
        mg = task.payload.mass * G
        for over in ({}, {"cable_damping_ratio": 0.005}, {"rope_extra": 20.0},
                     {"cable_ea": 0.5 * ExecutionParams().resolved(task)["cable_ea"]}):
            m = execute_profile(prof, task, **over).metrics
            assert m["slip_distance_m"] < 1e-3 and not m["lifted"]
            assert m["min_tension_N"] > 0.0 * mg
    else:
        assert not list(out.rglob("motor_profile.csv"))
        text = (out / "rejected" / "report.md").read_text()
        assert text.startswith("# NOT RELEASED")
        f = res.release.failed[0]
        assert f.name in text.splitlines()[2] and f.cause and f.cause in text


def _ruckig_samples(task, dx=0.6, dl=0.9, hz=100.0):
    """A time-optimal two-axis ruckig move sampled at the control rate (no planner)."""
    import ruckig

    L, H = task.payload.length, task.crane.trolley_height
    p0 = task.laydown.phi_start
    x0, l0 = L * math.sin(p0), H - L * math.cos(p0)
    otg, inp, traj = ruckig.Ruckig(2), ruckig.InputParameter(2), ruckig.Trajectory(2)
    inp.current_position, inp.target_position = [x0, l0], [x0 + dx, l0 + dl]
    inp.current_velocity = inp.current_acceleration = [0.0, 0.0]
    inp.target_velocity = inp.target_acceleration = [0.0, 0.0]
    lt, lh = task.limits.trolley, task.limits.hoist
    inp.max_velocity = [lt.max_velocity, lh.max_velocity]
    inp.max_acceleration = [lt.max_acceleration, lh.max_acceleration]
    inp.max_jerk = [lt.max_jerk, lh.max_jerk]
    otg.calculate(inp, traj)
    t = np.arange(0.0, traj.duration, 1 / hz)
    t = np.append(t, traj.duration) if traj.duration - t[-1] > 1e-9 else t
    t = np.linspace(0.0, t[-1], t.size)  # uniform grid, as a profile
    s = np.array([traj.at_time(float(tk)) for tk in t])  # (n, 3, 2)
    return t, s[:, 0, :], s[:, 1, :], s[:, 2, :]


def test_coordinated_stop_samples_are_a_consistent_motion(ingot_task):
    """Between two stop samples the quintic Hermite (what the verifier and the drives see)
    must stay a jerk-limited motion: its acceleration within j_max h of the neighbouring
    samples' and within the drive limit.  A stop whose positions do not integrate its
    velocities shows acceleration spikes between samples (measured: 1.03 m/s^2 between two
    samples of 0.22 m/s^2 on the ingot, a fake unsafe stop)."""
    from laydown_opt.drive.stops import coordinated_stops

    lim = ingot_task.limits
    t, P, V, A = _ruckig_samples(ingot_task)
    b = coordinated_stops(t, P, V, A, lim)
    am = np.array([lim.trolley.max_acceleration, lim.hoist.max_acceleration])
    jm = np.array([lim.trolley.max_jerk, lim.hoist.max_jerk])
    idx = np.flatnonzero(b.coordinated)[::3]   # the fallback is ruckig's own exact motion
    assert idx.size > 20
    sub = b.subset(idx)
    m = int(np.max(np.diff(sub.offsets)))
    tq = (np.arange(2 * m) / 2.0 + 0.25)[None, :] * b.h * np.ones((idx.size, 1))
    tq = np.minimum(tq, sub.duration[:, None])
    _, _, acc = sub.state_at(tq)                         # (n, 2, q) between samples
    k = np.clip(np.floor(tq / b.h).astype(int), 0, None)
    for j in range(idx.size):
        a_, z = sub.offsets[j], sub.offsets[j + 1]
        kk = np.minimum(k[j], z - a_ - 2)
        lo = np.minimum(sub.A[a_ + kk], sub.A[a_ + kk + 1]).T - jm[:, None] * b.h
        hi = np.maximum(sub.A[a_ + kk], sub.A[a_ + kk + 1]).T + jm[:, None] * b.h
        assert np.all(acc[j] >= lo - 1e-9) and np.all(acc[j] <= hi + 1e-9)
        assert np.all(np.abs(acc[j]) <= am[:, None] * (1 + 1e-3))


def test_failed_stop_check_replans_the_same_task_stop_aware(ingot_task, monkeypatch):
    """Force an unsafe stop in round 1: round 2 must be planned with the planner's stop
    family on the user's margins (nothing tightened for the stop), and its plan must keep
    the modelled stop forces within the margins (plan.margins['stop'] >= 0)."""
    import laydown_opt.verify as verify_mod
    from laydown_opt.planner.solve import plan_laydown
    from laydown_opt.release import make_released_profile

    real = verify_mod.verify
    calls, tasks = [], []

    def unsafe_once(profile, task=None, **kw):
        res = real(profile, task, **kw)
        calls.append(profile.plan)
        if len(calls) == 1:
            res.unsafe_stops = [{"t_start_s": 0.5, "t_end_s": 1.0, "families": ["slip"],
                                 "worst": -0.05}]
        return res

    def stop_aware(t):
        tasks.append(t)
        return plan_laydown(t, dataclasses.replace(FAST, stop_aware=True))

    def plain(t):
        raise AssertionError("a stop failure must re-plan stop-aware")

    task = _with_release(ingot_task, monte_carlo_draws=0)
    first = plan_laydown(task, FAST)
    monkeypatch.setattr(verify_mod, "verify", unsafe_once)
    prof = make_released_profile(first, task, replan=plain, replan_stop_aware=stop_aware,
                                 execution_check=False)
    assert len(calls) == 2 and prof.rounds == 2 and calls[1] is prof.plan
    assert tasks == [task]                       # the user's task, margins untightened
    assert np.min(prof.plan.margins["stop"]) >= -1e-6
    assert prof.info["stop_aware"] is True
    st = prof.release.get("stop_check")
    assert st.passed is True and "planned stop-aware" in st.detail
    assert "safe stops required" in st.detail
    assert prof.history[0]["failed"] == ["stop_check"]


def test_planner_stop_rate_bounds_the_coordinated_stop_and_no_more():
    """The planner's stop rate with the jerk terms is never below the rate the coordinated
    stop can reach, min(acceleration rate, sqrt(J_i / |v_i|)) (so the stop family stays
    conservative), and near rest it is far below the acceleration-only rate (which asked an
    instantaneous full deceleration from rest to be safe)."""
    from laydown_opt.planner.stages import stop_rate_sym

    rng = np.random.default_rng(3)
    V, A, Jk = np.array([0.5, 0.3]), np.array([0.3, 0.3]), np.array([0.5, 0.8])
    v = rng.uniform(-1, 1, (2, 2000)) * V[:, None] * rng.uniform(0, 1, 2000) ** 3
    a = rng.uniform(-1, 1, (2, 2000)) * A[:, None]
    zs = [None, v[0] / V[0], a[0] / A[0], None, v[1] / V[1], a[1] / A[1]]
    c, d = V / A, V / Jk
    old = stop_rate_sym(zs, c[0], c[1], np.sqrt)
    new = stop_rate_sym(zs, c[0], c[1], np.sqrt, d[0], d[1])
    with np.errstate(divide="ignore"):
        acc = np.min((A[:, None] + a * np.sign(v)) / np.abs(v), axis=0)
        jerk = np.min(np.sqrt(Jk[:, None] / np.abs(v)), axis=0)
    reach = np.minimum(acc, jerk)
    vs = np.max(np.abs(v) / V[:, None], axis=0)
    moving = vs > 1e-4      # below, the regularisation (stops shorter than ~1 ms) rules
    assert np.all(new[moving] >= reach[moving] * (1 - 1e-9))
    assert np.all(new <= old * (1 + 1e-12) * 2 ** (1 / 8))
    slow = moving & (vs < 1e-3)
    assert slow.sum() > 20 and np.all(new[slow] < 0.2 * old[slow])

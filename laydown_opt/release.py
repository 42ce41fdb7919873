"""The release gate: smooth -> verify -> execute -> tighten -> re-plan, then release or refuse.

:func:`make_verified_profile` is the rigid loop (smoothing, independent replay, tightened
re-plans).  :func:`make_released_profile` adds the gate of issue 11 on top of it: a profile
is *released* only when

1. ``rigid_replay``: the independent replay (:func:`laydown_opt.verify.verify`) passes;
2. ``stop_check``: the emergency stop from every sample keeps every constraint (required
   with ``[release] require_safe_stops``; otherwise reported as a warning);
3. ``compliant_nominal``: the compliant-pivot execution with the task's rope
   (:func:`laydown_opt.execution.check.execute_profile`) slips less than
   ``release.slip_limit``, never lifts beyond ``release.lift_limit`` and never lets the
   tension fall to ``release.min_tension_fraction`` m g (0: slack);
4. ``compliant_low_damping``, ``compliant_soft_rope``, ``compliant_extra_rope``: the same at
   the stress cases (rope damping ratio ``release.stress_damping_ratio``, EA x
   ``release.stress_ea_factor``, ``release.stress_rope_extra`` m more rope);
5. ``monte_carlo``: the one-sided Clopper-Pearson upper bound (``release.risk_confidence``)
   of the failure risk over the task's stated ranges is at most ``release.max_risk``.

A failed check tightens the planning task where it failed (a compliant failure: the
tension-rate delta times ``release.tension_rate_factor`` and the local margin of what
failed; a stop or replay failure: the margins of :func:`tighten_task`; a static-friction
Monte Carlo failure: the friction utilisation) and re-plans, at most
``release.max_rounds`` rounds; then the profile is refused (``ProfileStatus.REJECTED``;
its :class:`ReleaseDecision` names the failing check, where and by how much, and the
likely cause).  An override (a reason string) releases a rejected profile whose rigid
replay passed; it is recorded in the CSV metadata.  Skipping a check (no execution check,
no Monte Carlo draws) is an override too, never a pass.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable

from laydown_opt.config import LaydownTask
from laydown_opt.drive.profile import MotorProfile, ProfileStatus

log = logging.getLogger(__name__)


_ANGLE_STEP = math.radians(0.25)


def tighten_task(task: LaydownTask, verification, factor: float = 1.5) -> LaydownTask:
    """A copy of ``task`` whose planning margins cover the failures in ``verification``.

    Each failed family is tightened by ``factor`` times its deficit, clipped to a floor and
    a ceiling step per round (so that a deficit near a singularity, as an emergency stop
    that straightens the chain can show, does not make the task infeasible at once):

    ==============  ==================================================  ==================
    family          change                                              step per round
    ==============  ==================================================  ==================
    slip            ``friction_utilisation`` down by ``deficit/(mu F_j)``  0.02 ... 0.1
                    with ``F_j ~ m g / 2``
    pivot, tension  force fraction up by the deficit (m g)              0.01 ... 0.05
    side_pull       side-pull limit down                                0.25 ... 1 deg
    stable, reach   theta margin up (reach: deficit / L)                0.25 ... 1 deg
    drive limits    that limit down                                     2 ... 10 %
    ==============  ==================================================  ==================

    Failures in the emergency-stop check count when the verification required safe stops.
    """
    fails: dict[str, float] = {}
    for fam, deficit in verification.deficits():
        fails[fam] = min(fails.get(fam, 0.0), deficit)
    m = task.margins
    changes: dict[str, float] = {}
    new = task
    clip = lambda v, lo, hi: min(max(v, lo), hi)  # noqa: E731
    for fam, deficit in fails.items():
        d = abs(deficit)
        if fam == "slip":
            mu = min(s.mu_static for s in task.payload.scenarios())
            step = clip(factor * d / (0.5 * mu), 0.02, 0.1)
            changes["friction_utilisation"] = max(0.05, m.friction_utilisation - step)
        elif fam == "pivot":
            changes["min_pivot_force_fraction"] = min(
                0.95, m.min_pivot_force_fraction + clip(factor * d, 0.01, 0.05))
        elif fam == "tension":
            changes["min_tension_fraction"] = min(
                1.9, m.min_tension_fraction + clip(factor * d, 0.01, 0.05))
        elif fam == "side_pull":
            step = clip(factor * d, _ANGLE_STEP, 4 * _ANGLE_STEP)
            sp = max(math.radians(0.5), new.limits.side_pull - step)
            new = replace(new, limits=replace(new.limits, side_pull=sp))
        elif fam in ("stable", "reach"):
            # a chain near full stretch (reach) is a cable angle near phi: widen the margin
            dd = factor * d if fam == "stable" else factor * d / task.payload.length
            tm = min(new.laydown.theta_margin + clip(dd, _ANGLE_STEP, 4 * _ANGLE_STEP),
                     0.9 * new.laydown.phi_start)  # the config requires < phi_start
            new = replace(new, laydown=replace(new.laydown, theta_margin=tm))
        elif "_" in fam and fam.split("_", 1)[0] in ("trolley", "hoist"):
            axis, q = fam.split("_", 1)
            key = {"velocity": "max_velocity", "acceleration": "max_acceleration",
                   "jerk": "max_jerk"}.get(q)
            if key is None:
                continue
            ax = getattr(new.limits, axis)
            scale = clip(1.0 - factor * d, 0.9, 0.98)
            new = replace(new, limits=replace(new.limits, **{
                axis: replace(ax, **{key: getattr(ax, key) * scale})}))
    if changes:
        new = replace(new, margins=replace(new.margins, **changes))
    return new


_UNFIXABLE = ("boundary", "consistency", "reachable")


def make_verified_profile(plan, task: LaydownTask | None = None, max_rounds: int = 3,
                          replan: Callable[[LaydownTask], Any] | None = None, *,
                          control_rate_hz: float | None = None,
                          current_state: dict | None = None, require_safe_stops: bool = False,
                          smooth_options: dict | None = None,
                          verify_options: dict | None = None,
                          gate: Callable | None = None) -> MotorProfile:
    """Smooth, verify and, while verification fails, tighten the margins and re-plan.

    Parameters
    ----------
    plan : Plan.  The first plan (for ``task``).
    task : LaydownTask.  The user's task: every round is smoothed with its limits and
        verified against it (default ``plan.task``).
    max_rounds : int >= 1.  Smoothing/verification rounds, re-plans included.
    replan : callable ``task -> Plan``, e.g. ``lambda t: plan_laydown(t, ...)``.  Called with
        a copy of the task whose margins are tightened (:func:`tighten_task`); without it
        there is a single round.
    control_rate_hz, current_state : passed to :func:`laydown_opt.drive.smoothing.smooth`.
    require_safe_stops : bool.  An unsafe emergency stop fails the verification.
    smooth_options, verify_options : extra keywords for ``smooth`` and ``verify``.
    gate : callable ``(profile, planning_task) -> (ReleaseDecision, tightened task or
        None)``, run on every profile whose replay passed (:func:`make_released_profile`).

    Returns
    -------
    MotorProfile
        With its verification attached and the typed fields ``plan`` (the plan it was
        smoothed from: after a re-plan, the re-plan), ``status`` (:class:`ProfileStatus`),
        ``rounds``, ``history`` and ``planning_task``; with a gate also ``release``.
        ``profile.verified`` tells the replay's success and ``profile.success`` the whole
        outcome; on failure ``profile.message`` names the check, its worst margin and where.
        Writing a failed profile raises :class:`UnverifiedProfileError`.
    """
    from laydown_opt.drive.smoothing import smooth
    from laydown_opt.drive.stops import SmoothingError
    from laydown_opt.verify import verify

    if int(max_rounds) < 1:
        raise ValueError(f"max_rounds = {max_rounds!r} is invalid: must be >= 1")
    task = task or plan.task
    smooth_options = dict(smooth_options or {})
    verify_options = dict(verify_options or {})
    verify_options.setdefault("require_safe_stops", require_safe_stops)
    history: list = []
    plan_task = task  # re-plans start from the user's task (ranges, limits), tightened
    prof = None
    best = None  # the last profile whose replay passed (the gate's last candidate)
    reason = ""
    for rnd in range(1, int(max_rounds) + 1):
        if not getattr(plan, "success", False):
            reason = (f"re-plan in round {rnd} failed ({getattr(plan.status, 'value', '')}: "
                      f"{plan.message})")
            break
        try:
            prof = smooth(plan, control_rate_hz, task=task, current_state=current_state,
                          **smooth_options)
        except SmoothingError as exc:
            reason = f"smoothing failed in round {rnd}: {exc}"
            break
        prof.plan = plan
        ver = verify(prof, task, **verify_options)
        entry = {"round": rnd, "passed": ver.passed, "failed": list(ver.failed),
                 "message": ver.message, "plan_duration_s": float(plan.t[-1]),
                 "planning_margins": plan_task.to_dict()["margins"]}
        history.append(entry)
        prof.rounds, prof.history, prof.planning_task = rnd, history, plan_task
        # mirrors for readers of the old dict (nothing branches on them)
        prof.info.update(rounds=rnd, history=history)
        nxt = None
        if ver.passed:
            prof.status = ProfileStatus.VERIFIED
            if gate is None:
                if rnd > 1:
                    log.info("profile verified after %d rounds", rnd)
                prof.info["status"] = "verified"
                return prof
            decision, nxt = gate(prof, plan_task)
            decision.rounds = rnd
            prof.release = decision
            entry["release"] = decision.verdict
            entry["failed"] = [c.name for c in decision.checks if c.passed is False]
            best = prof
            if decision.success:
                prof.status = ProfileStatus.RELEASED
                return prof
            prof.status = ProfileStatus.REJECTED
            reason = f"round {rnd}: {decision.message}"
            if nxt is None:
                reason += " (no planning margin left to tighten)"
                break
        else:
            prof.status = ProfileStatus.VERIFICATION_FAILED
            unfixable = [f for f in ver.failed if f.split(":")[0] in _UNFIXABLE]
            if unfixable:
                reason = (f"verification failed on {', '.join(unfixable)}, which tighter "
                          "margins cannot fix")
                break
        if replan is None or rnd == max_rounds:
            reason = reason or f"verification still failed after {rnd} round(s)"
            break
        if nxt is None:
            try:
                nxt = tighten_task(plan_task, ver)
            except ValueError as exc:  # a tightened value left its valid range
                reason = ("verification failed and the margins cannot be tightened further "
                          f"({exc})")
                break
            if nxt == plan_task:
                reason = (f"verification failed on {', '.join(ver.failed)} and tightening "
                          "the margins does not change the planning task")
                break
        plan_task = nxt
        log.info("round %d failed; re-planning with tightened margins", rnd)
        plan = replan(plan_task)
    if prof is None:
        raise RuntimeError(f"no motor profile could be made: {reason}")
    if gate is not None and best is not None:
        # the last candidate whose replay passed carries the gate's verdict
        if best is not prof:
            best.info["later_round"] = reason
        best.release.note = reason
        return best
    ver = prof.verification
    if ver is not None and ver.passed:  # the last round passed, a later re-plan failed
        return prof
    detail = ver.message if ver is not None else "not verified"
    msg = f"{reason}: {detail}"
    prof.info["failure"] = msg
    prof.info["status"] = "smoothing_violates_limits"  # PlanStatus.SMOOTHING_VIOLATES_LIMITS
    prof.status = ProfileStatus.VERIFICATION_FAILED
    if ver is not None:
        ver.messages.insert(0, reason)
    log.warning(msg)
    return prof


# ----------------------------------------------------------------- the release gate
class CheckName(enum.StrEnum):
    """The checks of the gate, in the order they run."""

    RIGID_REPLAY = "rigid_replay"
    STOP_CHECK = "stop_check"
    COMPLIANT_NOMINAL = "compliant_nominal"
    COMPLIANT_LOW_DAMPING = "compliant_low_damping"
    COMPLIANT_SOFT_ROPE = "compliant_soft_rope"
    COMPLIANT_EXTRA_ROPE = "compliant_extra_rope"
    MONTE_CARLO = "monte_carlo"


@dataclass
class CheckResult:
    """One check of the gate.  ``passed`` is True, False, or None (not run: skipped by an
    option, or not reached because an earlier check failed this round)."""

    name: str
    passed: bool | None
    value: float = float("nan")
    limit: float = float("nan")
    unit: str = ""
    where: str = ""
    detail: str = ""
    cause: str = ""
    params: dict = field(default_factory=dict)
    warning: bool = False

    @property
    def success(self) -> bool:
        return self.passed is True

    @property
    def result(self) -> str:
        if self.passed is None and self.warning:
            return "WARNING (not required)"
        return {True: "passed", False: "FAILED", None: "not run"}[self.passed]

    def line(self) -> str:
        v = "" if not math.isfinite(self.value) else (
            f": {self.value:.4g} {self.unit} (limit {self.limit:.4g} {self.unit})")
        w = f" at {self.where}" if self.where else ""
        d = f"; {self.detail}" if self.detail else ""
        return f"{self.name}: {self.result}{v}{w}{d}"

    def to_dict(self) -> dict:
        fin = lambda x: float(x) if math.isfinite(x) else None  # noqa: E731
        return {"result": self.result, "value": fin(self.value), "limit": fin(self.limit),
                "unit": self.unit, "where": self.where, "detail": self.detail,
                "cause": self.cause}


@dataclass
class ReleaseDecision:
    """The gate's verdict on one profile: every check's :class:`CheckResult`.

    ``success``: every check ran and passed.  ``override``: the reason of an explicit
    override (or of a skipped check), which makes a rejected profile ``releasable``.
    """

    checks: list
    rounds: int = 0
    override: str | None = None
    monte_carlo: Any = None
    beyond: Any = None
    executions: dict = field(default_factory=dict, repr=False)
    skipped: list = field(default_factory=list)
    note: str = ""

    @property
    def success(self) -> bool:
        return bool(self.checks) and all(c.passed is True for c in self.checks)

    @property
    def failed(self) -> list:
        return [c for c in self.checks if c.passed is False]

    @property
    def releasable(self) -> bool:
        if self.success:
            return True
        replay = self.get(CheckName.RIGID_REPLAY)
        return bool(self.override) and replay is not None and replay.passed is True

    @property
    def verdict(self) -> str:
        if self.success:
            return "released"
        return "released_by_override" if self.releasable else "rejected"

    def get(self, name) -> CheckResult | None:
        name = getattr(name, "value", name)
        return next((c for c in self.checks if c.name == name), None)

    @property
    def message(self) -> str:
        if self.success:
            return "released: every check passed"
        f = self.failed
        if f:
            txt = f"{f[0].line()}"
            if f[0].cause:
                txt += f"; likely cause: {f[0].cause}"
        else:
            txt = "checks not run: " + ", ".join(c.name for c in self.checks
                                                  if c.passed is None)
        if self.releasable:
            return f"released by override ({self.override}); {txt}"
        return f"rejected: {txt}"

    def checks_table(self) -> dict:
        return {c.name: c.to_dict() for c in self.checks}

    def report_lines(self) -> list[str]:
        rows = ["| check | result | value | limit | where | detail |", "|---|---|---|---|---|---|"]
        for c in self.checks:
            val = "" if not math.isfinite(c.value) else f"{c.value:.4g} {c.unit}"
            lim = "" if not math.isfinite(c.limit) else f"{c.limit:.4g} {c.unit}"
            rows.append(f"| {c.name} | {c.result} | {val} | {lim} | {c.where} | "
                        f"{c.detail.replace('|', '/')} |")
        return rows


def _fmt_t(t) -> str:
    return f"t = {t:.2f} s" if t is not None and math.isfinite(t) else ""


def _phi_at(res, t) -> str:
    import numpy as np

    if t is None or not math.isfinite(t):
        return ""
    i = int(np.searchsorted(res.t, t))
    i = min(max(i, 0), res.t.size - 1)
    return f"phi = {math.degrees(res.phi[i]):.1f} deg"


def compliant_check(name: str, res, task: LaydownTask, params: dict | None = None
                    ) -> CheckResult:
    """Judge one compliant execution (:class:`ExecutionResult`) by ``task.release``."""
    rel = task.release
    mg = task.payload.mass * 9.80665
    if not res.success:
        return CheckResult(name, False, detail=f"the execution could not be computed: "
                           f"{res.message}", cause="the integration diverged (the payload "
                           "left the model's range, e.g. fell off the pivot)",
                           params=dict(params or {}))
    m = res.metrics
    slip, lift, tmin = m["slip_distance_m"], m["lift_height_m"], m["min_tension_N"]
    slack = tmin <= rel.min_tension_fraction * mg
    lifted = lift > rel.lift_limit
    slipped = slip >= rel.slip_limit
    ok = not (slack or lifted or slipped)
    detail = (f"slip {1e3 * slip:.3f} mm, lift {1e3 * lift:.3f} mm, min tension "
              f"{tmin / mg:.3f} m g, max friction use {m['max_friction_utilisation']:.2f}, "
              f"start mode {m['mode_frequency_hz']:.2f} Hz (damping "
              f"{m['mode_damping_ratio']:.4f})")
    cause, where = "", ""
    if slack:
        t = m["first_slack_t_s"]
        where = ", ".join(filter(None, (_fmt_t(t), _phi_at(res, t))))
        cause = ("the cable went slack: the tension falls faster than the payload-on-rope "
                 "rocking mode follows (too fast a tension change at the start, or a long, "
                 "soft rope); the tension-rate (dynamic-load) constraint must be tighter")
    elif lifted:
        t = m["first_lift_t_s"]
        where = ", ".join(filter(None, (_fmt_t(t), _phi_at(res, t))))
        cause = "the pivot lifted: the normal force fell to zero under the rope oscillation"
    elif slipped:
        t = m["first_slip_t_s"]
        where = ", ".join(filter(None, (_fmt_t(t), _phi_at(res, t))))
        cause = ("the pivot broke away: the rope's rocking oscillation adds to the slip "
                 "utilisation of the rigid plan (max friction use "
                 f"{m['max_friction_utilisation']:.2f})")
    if slack:
        val, lim, unit = tmin / mg, rel.min_tension_fraction, "m g (min tension)"
    elif lifted:
        val, lim, unit = 1e3 * lift, 1e3 * rel.lift_limit, "mm (lift)"
    else:
        val, lim, unit = 1e3 * slip, 1e3 * rel.slip_limit, "mm (slip)"
    kind = "slack" if slack else "lift" if lifted else "slip" if slipped else ""
    return CheckResult(name, ok, val, lim, unit, where, detail, cause,
                       params=dict(params or {}, failure=kind))


def stress_cases(task: LaydownTask, nominal) -> list[tuple[str, dict]]:
    """(check name, ExecutionParams overrides) of the stress cases of ``task.release``."""
    rel = task.release
    ea = nominal.resolved(task)["cable_ea"]
    cases = [(CheckName.COMPLIANT_LOW_DAMPING.value,
              {"cable_damping_ratio": rel.stress_damping_ratio}),
             (CheckName.COMPLIANT_SOFT_ROPE.value, {"cable_ea": ea * rel.stress_ea_factor})]
    if rel.stress_rope_extra > 0:
        cases.append((CheckName.COMPLIANT_EXTRA_ROPE.value,
                      {"rope_extra": nominal.rope_extra + rel.stress_rope_extra}))
    return cases


def _stop_check(ver, required: bool, stop_aware: bool = False) -> CheckResult:
    unsafe = ver.unsafe_stops
    st = ver.info.get("stop_synchronization", "none")
    fb = ver.info.get("stop_fallbacks", 0)
    detail = (f"stop mode {st}" + (f", {fb} sample(s) fall back to the independent stop"
                                   if fb else "")
              + f"; longest stop {ver.info.get('max_stop_duration_s', float('nan')):.2f} s"
              + ("; safe stops required" if required else
                 "; safe stops not required (release.require_safe_stops = false)")
              + ("; planned stop-aware" if stop_aware else ""))
    if "n_stop_points" not in ver.info:
        return CheckResult(CheckName.STOP_CHECK.value, None, detail="stops not replayed")
    if not unsafe:
        worst = min(ver.stop_worst.values(), key=lambda w: w.value, default=None)
        return CheckResult(CheckName.STOP_CHECK.value, True, detail=detail + (
            f"; tightest {worst.describe()}" if worst is not None else ""))
    u = min(unsafe, key=lambda s: s["worst"])
    where = ", ".join(f"{s['t_start_s']:.2f}-{s['t_end_s']:.2f} s" for s in unsafe[:4])
    fam = u.get("worst_family", "")
    cr = CheckResult(CheckName.STOP_CHECK.value, False if required else None,
                     u.get("worst_value", u["worst"]), 0.0,
                     f"{u['unit']} ({fam} margin)" if fam else "(worst margin)", where,
                     detail + f"; families {'/'.join(u['families'])}",
                     "the maximal deceleration of the drives changes the forces beyond the "
                     "margins there; plan stop-aware (tighter margins or the planner's "
                     "stop-aware constraint)")
    if not required:
        cr.warning = True
    return cr


def run_gate(profile: MotorProfile, task: LaydownTask, *, execution_check: bool = True,
             monte_carlo_draws: int | None = None, beyond_draws: int = 0, seed: int = 0,
             executor=None, params=None, stop_at_first: bool = True,
             stop_aware: bool = False) -> ReleaseDecision:
    """Run every check of the gate on a profile whose replay is attached.

    ``monte_carlo_draws`` defaults to ``task.release.monte_carlo_draws``; 0 (or
    ``execution_check=False``) skips checks, which the decision records in ``skipped``
    (a skipped check is never a pass).  ``stop_at_first``: checks after the first failure
    are recorded as not run (the round is lost anyway).
    """
    from laydown_opt.execution.check import execute_profile, monte_carlo
    from laydown_opt.execution.params import ExecutionParams

    rel = task.release
    ver = profile.verification
    checks: list[CheckResult] = []
    dec = ReleaseDecision(checks)
    rigid_fail = [f for f in ver.failed if f != "safe_stops"]
    checks.append(CheckResult(CheckName.RIGID_REPLAY.value, not rigid_fail,
                              detail=ver.message if rigid_fail else "every margin, drive "
                              "limit, boundary state and sample consistency holds"))
    checks.append(_stop_check(ver, rel.require_safe_stops, stop_aware))
    if not rel.require_safe_stops and checks[-1].passed is not True:
        dec.skipped.append("unsafe emergency stops accepted (release.require_safe_stops = "
                           "false)")

    def failed_yet() -> bool:
        return stop_at_first and any(c.passed is False for c in checks)

    prm = params or ExecutionParams()
    names = [CheckName.COMPLIANT_NOMINAL.value] + [n for n, _ in stress_cases(task, prm)]
    if not execution_check:
        for n in names + [CheckName.MONTE_CARLO.value]:
            checks.append(CheckResult(n, None, detail="skipped (execution_check=False)"))
        dec.skipped.append("compliant execution check and Monte Carlo (no execution check)")
        return dec
    cases = [(CheckName.COMPLIANT_NOMINAL.value, {})] + stress_cases(task, prm)
    for name, over in cases:
        if failed_yet():
            checks.append(CheckResult(name, None, detail="not run (an earlier check failed)"))
            continue
        try:
            res = execute_profile(profile, task, params=replace(prm, **over))
        except (RuntimeError, ValueError) as exc:
            checks.append(CheckResult(name, False, detail=f"could not run: {exc}",
                                      cause="no static equilibrium at the start, or bad "
                                      "parameters", params=over))
            continue
        dec.executions[name] = res
        checks.append(compliant_check(name, res, task, over))
    n_mc = rel.monte_carlo_draws if monte_carlo_draws is None else int(monte_carlo_draws)
    if n_mc <= 0:
        checks.append(CheckResult(CheckName.MONTE_CARLO.value, None,
                                  detail="skipped (0 draws)"))
        dec.skipped.append("monte_carlo (0 draws)")
        return dec
    if failed_yet():
        checks.append(CheckResult(CheckName.MONTE_CARLO.value, None,
                                  detail="not run (an earlier check failed)"))
        return dec
    limits = {"slip_limit": rel.slip_limit, "lift_limit": rel.lift_limit,
              "min_tension_fraction": rel.min_tension_fraction}
    rr = {"cable_damping_ratio": (rel.stress_damping_ratio, 0.03),
          "rope_extra": (0.0, rel.stress_rope_extra)}
    if rr["cable_damping_ratio"][0] > 0.03:
        rr["cable_damping_ratio"] = (rel.stress_damping_ratio,) * 2
    mc = monte_carlo(profile, task, n=n_mc, seed=seed, executor=executor, params=prm,
                     beyond=int(beyond_draws), limits=limits, rope_ranges=rr)
    dec.monte_carlo = mc
    ub = mc.upper_bound(rel.risk_confidence)
    ok = ub <= rel.max_risk
    n_st, n_dy = mc.count("static"), mc.count("dynamic")
    cause = ""
    if not ok and mc.n_failed == 0:
        cause = (f"too few draws: {n_mc} draws without a failure bound the risk only below "
                 f"{100 * ub:.1f} %; raise release.monte_carlo_draws to at least "
                 f"{_draws_needed(rel.max_risk, rel.risk_confidence)}")
    elif not ok:
        if n_st >= n_dy:
            mu = mc.lowest_failing_mu("static")
            cause = ("static-friction failures: the plan does not hold at friction drawn "
                     f"down to mu = {mu:.3g}; plan robustly with mu_static = [low, high] "
                     "covering what the ground can be")
        else:
            cause = ("dynamic failures: the rope's rocking oscillation breaks the pivot away "
                     "for some draws of rope and payload; the tension-rate constraint must be "
                     "tighter")
    if n_mc < _draws_needed(rel.max_risk, rel.risk_confidence):
        note = (f"; {n_mc} draws cannot show a risk below "
                f"{100 * mc.upper_bound(rel.risk_confidence) if mc.n_failed == 0 else 100:.1f}"
                " % even with 0 failures")
    else:
        note = ""
    checks.append(CheckResult(CheckName.MONTE_CARLO.value, ok, 100 * ub, 100 * rel.max_risk,
                              "% (upper bound)", "",
                              f"{mc.n_failed} of {mc.n} draws fail ({n_st} static, {n_dy} "
                              f"dynamic) over the stated ranges; one-sided Clopper-Pearson "
                              f"{100 * rel.risk_confidence:g} % bound{note}", cause,
                              params={"draws": n_mc, "seed": seed}))
    return dec


def _draws_needed(max_risk: float, confidence: float) -> int:
    """Draws with 0 failures whose upper bound is at most ``max_risk``."""
    return int(math.ceil(math.log(1.0 - confidence) / math.log(1.0 - max_risk)))


def tighten_for_gate(task: LaydownTask, decision: ReleaseDecision,
                     verification=None) -> LaydownTask | None:
    """The planning task of the next round after a failed gate (None: nothing to tighten).

    * a compliant failure (nominal or stress) or a dynamic Monte Carlo failure: the
      tension-rate delta times ``release.tension_rate_factor`` (the planner's dynamic-load
      family) and the local margin of what failed: slip -> ``friction_utilisation`` down by
      0.05, slack -> ``min_tension_fraction`` up by 0.05, lift ->
      ``min_pivot_force_fraction`` up by 0.05 (so the loop tightens even where a planner
      does not honour the delta);
    * a static-friction Monte Carlo failure: ``friction_utilisation`` down by 0.1;
    * a stop failure: :func:`tighten_task` on the stop deficits.
    """
    m = task.margins
    ch: dict[str, float] = {}
    failed = decision.failed
    if not failed:
        return None
    f = failed[0]
    if f.name == CheckName.STOP_CHECK.value and verification is not None:
        new = tighten_task(task, replace(verification, require_safe_stops=True))
        return None if new == task else new
    if f.name == CheckName.RIGID_REPLAY.value:
        return None
    if f.name == CheckName.MONTE_CARLO.value and (decision.monte_carlo is None
                                                  or decision.monte_carlo.n_failed == 0):
        return None  # too few draws: no margin makes the bound smaller
    kind = f.params.get("failure", "")
    dynamic = f.name.startswith("compliant") or (
        f.name == CheckName.MONTE_CARLO.value and decision.monte_carlo is not None
        and decision.monte_carlo.count("dynamic") > decision.monte_carlo.count("static"))
    if dynamic:
        delta = m.tension_rate_delta if m.tension_rate_delta > 0 else 0.02
        ch["tension_rate_delta"] = delta * task.release.tension_rate_factor
        if kind == "slack":
            ch["min_tension_fraction"] = min(0.9, m.min_tension_fraction + 0.05)
        elif kind == "lift":
            ch["min_pivot_force_fraction"] = min(0.9, m.min_pivot_force_fraction + 0.05)
        else:
            ch["friction_utilisation"] = max(0.3, m.friction_utilisation - 0.05)
    else:
        ch["friction_utilisation"] = max(0.3, m.friction_utilisation - 0.1)
    new = task.with_margins(**ch)
    return None if new == task else new


def make_released_profile(plan, task: LaydownTask | None = None, *,
                          replan: Callable[[LaydownTask], Any] | None = None,
                          control_rate_hz: float | None = None,
                          current_state: dict | None = None,
                          require_safe_stops: bool | None = None,
                          execution_check: bool = True, monte_carlo_draws: int | None = None,
                          beyond_draws: int | None = None, seed: int = 0, executor=None,
                          override: str | None = None, max_rounds: int | None = None,
                          smooth_options: dict | None = None,
                          verify_options: dict | None = None,
                          replan_stop_aware: Callable[[LaydownTask], Any] | None = None,
                          stop_aware: bool = False) -> MotorProfile:
    """The rigid loop plus the release gate (module notes); never raises for a refusal.

    ``require_safe_stops`` (default ``task.release.require_safe_stops``) makes the stop
    check part of the gate.  ``override``: a reason string; a rejected profile whose replay
    passed is then released and the reason recorded.  Skipped checks
    (``execution_check=False``, 0 Monte Carlo draws, stops not required) are recorded as an
    override naming the option.  ``beyond_draws`` (default half the draws) are run once on
    the final profile and reported (never gating).

    ``replan_stop_aware``: a re-plan with the planner's stop-aware family
    (``SolverOptions(stop_aware=True)``).  The stop family is a continuation: the first plan
    is made without it (most time-optimal plans already stop safely, and the family makes
    the NLP several times slower); when the stop check fails, the next round re-plans the
    *same* task with it (no margin is tightened for the stop: the family constrains only
    where the stop is unsafe), and every later round keeps it.  ``stop_aware`` says the
    first plan was already made with the family.

    Returns the profile with ``profile.release`` (:class:`ReleaseDecision`); its
    ``status`` is ``RELEASED``, ``RELEASED_BY_OVERRIDE``, ``REJECTED`` or
    ``VERIFICATION_FAILED``, and ``profile.released`` says whether it may be written.
    """
    task = task or plan.task
    rel = task.release
    if override is not None and not str(override).strip():
        from laydown_opt.config import ConfigError

        raise ConfigError("release_override", override, "must be a non-empty reason")
    req = rel.require_safe_stops if require_safe_stops is None else bool(require_safe_stops)
    if req != rel.require_safe_stops:
        task = replace(task, release=replace(rel, require_safe_stops=req))
        rel = task.release
    vopts = dict(verify_options or {})
    vopts.setdefault("stop_synchronization", rel.stop_mode)
    vopts["require_safe_stops"] = False  # the stop check is the gate's (stop_check)

    state = {"stop_aware": bool(stop_aware), "planned": bool(stop_aware)}

    def gate(prof, plan_task):
        state["planned"] = state["stop_aware"]  # this profile's plan had the stop family
        dec = run_gate(prof, task, execution_check=execution_check,
                       monte_carlo_draws=monte_carlo_draws, seed=seed, executor=executor,
                       stop_aware=state["planned"])
        prof.info["stop_aware"] = state["planned"]
        nxt = None if dec.success else tighten_for_gate(plan_task, dec, prof.verification)
        if not dec.success and not dec.failed:   # only skipped checks: nothing to fix
            nxt = None
        first = dec.failed[0].name if dec.failed else ""
        if (first == CheckName.STOP_CHECK.value and replan_stop_aware is not None
                and not state["stop_aware"]):
            state["stop_aware"] = True   # re-plan the same task with the stop family
            nxt = plan_task
        return dec, nxt

    def replan_any(t):
        return (replan_stop_aware if state["stop_aware"] else replan)(t)

    can_replan = replan is not None or replan_stop_aware is not None
    if replan is None and replan_stop_aware is not None:
        replan = replan_stop_aware
    prof = make_verified_profile(plan, task, max_rounds=max_rounds or rel.max_rounds,
                                 replan=replan_any if can_replan else None,
                                 control_rate_hz=control_rate_hz,
                                 current_state=current_state, smooth_options=smooth_options,
                                 verify_options=vopts, gate=gate)
    dec = prof.release
    if dec is None:
        return prof
    reasons = list(dec.skipped) if not dec.failed else []
    if override:
        reasons.insert(0, str(override).strip())
    if not dec.success and (override or (reasons and not dec.failed)):
        dec.override = "; ".join(reasons)
    if dec.releasable and not dec.success:
        prof.status = ProfileStatus.RELEASED_BY_OVERRIDE
    nb = (monte_carlo_draws if monte_carlo_draws is not None else rel.monte_carlo_draws) // 2
    nb = nb if beyond_draws is None else int(beyond_draws)
    if execution_check and nb > 0 and dec.monte_carlo is not None:
        from laydown_opt.execution.check import monte_carlo

        dec.beyond = monte_carlo(prof, task, n=1, seed=seed + 1, executor=executor,
                                 beyond=nb,
                                 limits=dec.monte_carlo.limits,
                                 rope_ranges={k: v for k, v in
                                              dec.monte_carlo.ranges.items()
                                              if k in ("cable_damping_ratio",)} or None)
    return prof

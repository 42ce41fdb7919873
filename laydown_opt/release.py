"""The release loop: smooth -> verify -> tighten -> re-plan, and :func:`make_verified_profile`.

A profile that fails verification is re-planned with tightened margins where it failed
(:func:`tighten_task`), at most ``max_rounds`` times; what cannot be verified is refused."""


from __future__ import annotations

import logging
import math
from dataclasses import replace
from typing import Any, Callable

from laydown_opt.config import LaydownTask
from laydown_opt.drive.profile import MotorProfile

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
                          verify_options: dict | None = None) -> MotorProfile:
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

    Returns
    -------
    MotorProfile
        With its verification attached.  ``profile.verified`` tells success
        (``profile.info["status"]`` is ``"verified"`` or ``"smoothing_violates_limits"``, the
        value of ``PlanStatus.SMOOTHING_VIOLATES_LIMITS``); on failure
        ``profile.message`` names the constraint, its worst margin and where, and the number
        of rounds (``profile.info["rounds"]``, ``profile.info["history"]``).  Writing a
        failed profile raises :class:`UnverifiedProfileError`.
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
    history = []
    plan_task = task  # re-plans start from the user's task (ranges, limits), tightened
    prof = None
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
        ver = verify(prof, task, **verify_options)
        history.append({"round": rnd, "passed": ver.passed, "failed": list(ver.failed),
                        "message": ver.message, "plan_duration_s": float(plan.t[-1]),
                        "planning_margins": plan_task.to_dict()["margins"]})
        prof.info["rounds"] = rnd
        prof.info["history"] = history
        prof.info["planning_margins"] = {"margins": plan_task.to_dict()["margins"],
                                         "side_pull_deg": math.degrees(
                                             plan_task.limits.side_pull),
                                         "theta_margin_deg": math.degrees(
                                             plan_task.laydown.theta_margin)}
        if ver.passed:
            if rnd > 1:
                log.info("profile verified after %d rounds", rnd)
            prof.info["status"] = "verified"
            return prof
        unfixable = [f for f in ver.failed if f.split(":")[0] in _UNFIXABLE]
        if unfixable:
            reason = (f"verification failed on {', '.join(unfixable)}, which tighter margins "
                      "cannot fix")
            break
        if replan is None or rnd == max_rounds:
            reason = f"verification still failed after {rnd} round(s)"
            break
        try:
            tightened = tighten_task(plan_task, ver)
        except ValueError as exc:  # a tightened value left its valid range
            reason = f"verification failed and the margins cannot be tightened further ({exc})"
            break
        if tightened == plan_task:
            reason = (f"verification failed on {', '.join(ver.failed)} and tightening the "
                      "margins does not change the planning task")
            break
        plan_task = tightened
        log.info("round %d failed (%s); re-planning with tightened margins", rnd,
                 ", ".join(ver.failed))
        plan = replan(plan_task)
    if prof is None:
        raise RuntimeError(f"no motor profile could be made: {reason}")
    ver = prof.verification
    if ver is not None and ver.passed:  # the last round passed, a later re-plan failed
        return prof
    detail = ver.message if ver is not None else "not verified"
    msg = f"{reason}: {detail}"
    prof.info["failure"] = msg
    prof.info["status"] = "smoothing_violates_limits"  # PlanStatus.SMOOTHING_VIOLATES_LIMITS
    if ver is not None:
        ver.messages.insert(0, reason)
    log.warning(msg)
    return prof

"""Jerk-limited drive commands from a plan, with ruckig (community edition).

Three moves, all computed by ruckig, so every velocity, acceleration and jerk limit holds
by ruckig's construction (limits to about 1e-12, final states to about 1e-8):

* :func:`smooth` -- the lay-down itself.  Online tracking at the control rate: at every
  cycle ``t_k`` one single-axis ruckig per drive plans from the current command to the
  plan's exact state (position, velocity, acceleration) one cycle ahead, with
  ``minimum_duration`` = one cycle, and the state after that cycle becomes the next
  command; both drives follow the plan's time base, so they stay synchronised.  A feasible
  plan is itself such a trajectory, so the commands reproduce the plan's states at the
  samples (measured: 1e-8 m at 100 Hz, 1e-6 m at 1 kHz on the ingot) while ruckig certifies
  every limit in between.  Longer look-aheads were measured worse: ruckig's
  fixed-duration profiles are bang-bang in jerk, and executing their first cycle costs
  2e-3 to 4e-3 m/s^2 of acceleration error at 2 to 5 cycles.

  Three numerical edges of ruckig are handled: (1) a target velocity on (or, by the
  optimiser's tolerance, a hair above) a limit is rejected, and so is a target
  acceleration that would carry the velocity past it, so targets are clipped to
  ``1 - limit_shrink`` of what ruckig accepts; (2) a time-optimal plan rides its jerk and
  acceleration limits, where an exact target is reachable only on a knife edge and a tiny
  deficit makes ruckig detour (or, discretised, lose a cycle that a limit-riding plan never
  gives back), so the commands follow the plan on a time base dilated by ``time_scale``
  (0.1 %: velocity, acceleration and jerk 0.1, 0.2, 0.3 % inside the limits) with
  continuous durations, and the dilation grows (up to 2 %) if the commands still drift;
  (3) with a minimum duration ruckig sometimes jumps to a far longer profile (the requested
  duration falls in a tiny blocked interval), so such a cycle is recomputed time-optimally
  and the target held; cycles needing it are counted in ``info["retimed_cycles"]``.
* :func:`preposition` -- the time-optimal move from a given trolley/hoist state to the plan's
  start (at rest), a separate segment with its own verification (times ``-T .. 0``).
* :func:`stop_trajectory` / :func:`stop_moves` -- the time-optimal emergency stop (velocity
  and acceleration to zero) from a state; the batch form stops every sample of a profile in
  one ruckig call (one degree of freedom per axis and sample, no synchronisation: each drive
  brakes on its own ramp, as drives do on an emergency stop).

All moves are returned as exact piecewise-constant-jerk data (phase durations and jerks),
so they can be evaluated anywhere without interpolation error.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
import ruckig

from laydown_opt.config import LaydownTask, Limits
from laydown_opt.drive.profile import MotorProfile
from laydown_opt.drive.stops import AXES, SmoothingError, _axis_limits, _set_limits, _state_vector

log = logging.getLogger(__name__)


def _clip_target(v, a, vmax, amax, jmax, shrink):
    """Move a target strictly inside what ruckig accepts.

    Ruckig rejects a target velocity on or above ``v_max``, and a target acceleration that
    would carry the velocity past the limit before the jerk can undo it
    (``|v| + a^2 / (2 j_max) > v_max`` with ``a`` pushing ``v`` outwards).
    """
    vlim = vmax * (1.0 - shrink)
    alim = amax * (1.0 - shrink)
    v = np.clip(v, -vlim, vlim)
    a = np.clip(a, -alim, alim)
    a_up = np.sqrt(np.maximum(2.0 * jmax * (vlim - v), 0.0)) * (1.0 - shrink)
    a_dn = np.sqrt(np.maximum(2.0 * jmax * (vlim + v), 0.0)) * (1.0 - shrink)
    return v, np.clip(a, -a_dn, a_up)


# ----------------------------------------------------------------- lay-down tracking
def smooth(plan, control_rate_hz: float | None = None, *, lookahead: float | None = None,
           task: LaydownTask | None = None, current_state: dict | None = None,
           limit_shrink: float = 1e-7, synchronization: str = "axis",
           time_scale: float = 1.001, track_tol: float = 1e-4,
           max_time_scale: float = 1.02) -> MotorProfile:
    """Track a plan with ruckig at the drive's control rate.

    Parameters
    ----------
    plan : Plan.  A successful plan with a trajectory (piecewise-constant jerk).
    control_rate_hz : float, Hz.  Default ``task.output.control_rate_hz`` (100 Hz).
    lookahead : float, s.  Horizon of each cycle's ruckig target; default one cycle (the
        most accurate, see the module notes); rounded to whole cycles.
    task : LaydownTask.  The task whose limits apply (default ``plan.task``).  Pass the
        user's task when the plan was made for a tightened copy of it.
    current_state : dict or None.  When given (keys ``x, l`` and optionally ``x_dot, x_ddot,
        l_dot, l_ddot``; m, m/s, m/s^2), a :func:`preposition` segment from that state to the
        plan's start is attached as ``profile.preposition`` (an optional key ``attached``,
        default False, says whether the hook already carries the payload).
    limit_shrink : float.  Relative clearance of ruckig targets from the velocity and
        acceleration limits (ruckig rejects a target on a limit).
    synchronization : ``"axis"`` (default): one single-axis ruckig per drive, both on the
        plan's time base (each reaches the plan's state at the same instant); ``"time"``:
        one two-axis ruckig with time synchronisation (when one axis cannot make the cycle
        the other is slowed with it; measured less robust at 1 kHz).
    time_scale : float in [1, 1.5].  The commands follow the plan on the dilated time base
        ``t = time_scale * t_plan`` (velocity, acceleration and jerk shrink by
        ``time_scale``, ``time_scale^2``, ``time_scale^3``).  A time-optimal plan rides its
        limits, where ruckig's exact targets sit on a knife edge; 0.1 % (the default) gives
        ruckig the room to absorb its own rounding, at 0.1 % of duration.
    track_tol : float, m.  When the commands drift further than this from the (dilated)
        plan, the tracking is repeated with a larger ``time_scale`` (x 3, then x 10 its
        excess ...) up to ``max_time_scale`` (2 %, the overhead budget).

    Returns
    -------
    MotorProfile
        Samples every ``1 / control_rate_hz`` s from 0 to the end of the move, with phi, theta,
        T, F_i, F_j and slip utilisation of the nominal payload; not yet verified (call
        :func:`laydown_opt.verify.verify`, or use
        :func:`laydown_opt.release.make_verified_profile`).  ``profile.info`` holds the
        tracking error against the plan, the duration overhead and the ruckig fallbacks.

    Raises
    ------
    SmoothingError
        When the plan has no trajectory, or ruckig fails even after the fallbacks (the plan
        violates the drive limits grossly).
    """
    task = task or plan.task
    if not getattr(plan, "has_trajectory", False):
        raise SmoothingError(f"plan has no trajectory to smooth (status "
                             f"{getattr(plan.status, 'value', plan.status)}: {plan.message})")
    rate = float(control_rate_hz or task.output.control_rate_hz)
    if not (rate > 0 and math.isfinite(rate)):
        raise ValueError(f"control_rate_hz = {control_rate_hz!r} is invalid: must be > 0 Hz")
    dt = 1.0 / rate
    h = float(lookahead) if lookahead is not None else dt
    if h < dt:
        raise ValueError(f"lookahead = {h:g} s is invalid: must be >= one cycle ({dt:g} s)")
    h = dt * max(1, round(h / dt))  # a whole number of cycles (discrete ruckig durations)
    if not 1.0 <= float(time_scale) <= 1.5 or float(max_time_scale) > 1.5:
        raise ValueError(f"time_scale = {time_scale!r} is invalid: must lie in [1, 1.5]")
    sc = float(time_scale)
    tried = []
    while True:
        prof = _smooth_once(plan, rate, h, task, limit_shrink, synchronization, sc)
        err = prof.info["tracking_error"]
        drift = max(err["x_max_abs"], err["l_max_abs"])
        tried.append((sc, drift))
        nxt = 1.0 + max(3.0 * (sc - 1.0), 1e-3)
        if drift <= track_tol or sc >= max_time_scale:
            break
        log.info("tracking drifted %.3g m from the plan at time_scale %.4g; retrying at %.4g",
                 drift, sc, min(nxt, max_time_scale))
        sc = min(nxt, max_time_scale)
    prof.info["time_scales_tried"] = tried
    if prof.info["duration_overhead"] > 0.02:
        log.warning("the commands take %.2f %% longer than the plan (budget 2 %%): the plan "
                    "is not trackable within the drive limits of the task",
                    100 * prof.info["duration_overhead"])
    if drift > track_tol:
        log.warning("commands drift %.3g m from the plan even at time_scale %.4g (the plan "
                    "may exceed the drive limits); verification decides", drift, sc)
    if current_state is not None:
        prof.preposition = preposition(current_state, plan, task.limits,
                                       control_rate_hz=rate, task=task,
                                       attached=bool(current_state.get("attached", False)))
    return prof


def _smooth_once(plan, rate, h, task, limit_shrink, synchronization, time_scale):
    """One tracking pass (see :func:`smooth`); returns the profile without pre-positioning."""
    dt = 1.0 / rate
    T_plan = float(plan.t[-1])
    t0 = time.perf_counter()

    lt, lh = _axis_limits(task.limits)
    vmax = np.array([lt.max_velocity, lh.max_velocity])
    amax = np.array([lt.max_acceleration, lh.max_acceleration])
    jmax = np.array([lt.max_jerk, lh.max_jerk])

    # All targets at once from the plan's exact cubic pieces, on the dilated time base
    # t = time_scale * tau: velocity, acceleration and jerk shrink by time_scale^(1, 2, 3),
    # which gives ruckig room to absorb its own rounding where the plan rides a limit.
    sc = float(time_scale)
    T_cmd = T_plan * sc
    n_track = int(math.ceil(T_cmd / dt - 1e-9))
    tau = np.minimum(np.arange(n_track + 1) * dt + h, T_cmd)
    st = plan.state_at(tau / sc)
    tp = np.column_stack([st["x"], st["l"]])
    tv, ta = _clip_target(np.column_stack([st["x_dot"], st["l_dot"]]) / sc,
                          np.column_stack([st["x_ddot"], st["l_ddot"]]) / sc**2, vmax, amax,
                          jmax, limit_shrink)
    s0 = plan.state_at(np.array([0.0]))
    fin = plan.state_at(np.array([T_plan]))

    lims = _axis_limits(task.limits)
    if synchronization == "time":
        groups = [[0, 1]]
    elif synchronization == "axis":
        groups = [[0], [1]]
    else:
        raise ValueError(f"synchronization = {synchronization!r} is invalid: 'axis' or 'time'")
    cur = np.array([[s0["x"][0], s0["l"][0]], [s0["x_dot"][0], s0["l_dot"][0]],
                    [s0["x_ddot"][0], s0["l_ddot"][0]]], float)
    cur[1] = np.clip(cur[1], -vmax, vmax)
    cur[2] = np.clip(cur[2], -amax, amax)
    trackers = []
    for g in groups:
        otg = ruckig.Ruckig(len(g))
        inp = ruckig.InputParameter(len(g))
        traj = ruckig.Trajectory(len(g))
        inp.max_velocity = [lims[i].max_velocity for i in g]
        inp.max_acceleration = [lims[i].max_acceleration for i in g]
        inp.max_jerk = [lims[i].max_jerk for i in g]
        inp.synchronization = ruckig.Synchronization.Time
        # Continuous durations: a target that needs one cycle plus 1e-12 s (a plan riding its
        # jerk limit) must not be stretched to two cycles, which would start a lag that a
        # time-optimal plan never lets the command recover.
        inp.duration_discretization = ruckig.DurationDiscretization.Continuous
        inp.current_position = cur[0, g].tolist()
        inp.current_velocity = cur[1, g].tolist()
        inp.current_acceleration = cur[2, g].tolist()
        trackers.append((g, otg, inp, traj))
    fin_p = np.array([fin["x"][0], fin["l"][0]])

    P, V, A = [cur[0].copy()], [cur[1].copy()], [cur[2].copy()]
    fallbacks = 0
    retimed = 0
    max_cycles = n_track + int(60.0 / dt) + 10  # generous: lag is a few cycles in practice
    k = 0
    final = False
    done = [False] * len(groups)
    while True:
        kk = min(k, n_track)
        final = final or bool(tau[kk] >= T_cmd)
        if final:
            rem = T_cmd - k * dt
            for g, _, inp, _ in trackers:
                inp.target_position = fin_p[g].tolist()
                inp.target_velocity = [0.0] * len(g)
                inp.target_acceleration = [0.0] * len(g)
                inp.minimum_duration = rem if rem > 1e-12 else None
        else:
            for g, _, inp, _ in trackers:
                inp.target_position = tp[kk, g].tolist()
                inp.target_velocity = tv[kk, g].tolist()
                inp.target_acceleration = ta[kk, g].tolist()
                inp.minimum_duration = tau[kk] - k * dt
        pk, vk, ak = np.empty(2), np.empty(2), np.empty(2)
        for gi, (g, otg, inp, traj) in enumerate(trackers):
            step = _track_step(otg, inp, traj, dt, limit_shrink)
            retimed += step[3]
            fallbacks += step[4]
            pk[g], vk[g], ak[g] = step[0], step[1], step[2]
            inp.current_position = list(step[0])
            inp.current_velocity = list(step[1])
            inp.current_acceleration = list(step[2])
            done[gi] = final and traj.duration <= dt * (1 + 1e-9)
        P.append(pk)
        V.append(vk)
        A.append(ak)
        k += 1
        if all(done):
            break
        if k > max_cycles:
            raise SmoothingError(f"ruckig tracking did not finish within {max_cycles} cycles "
                                 f"(plan duration {T_plan:.3f} s): the plan is not trackable "
                                 "within the drive limits")
    P, V, A = np.array(P), np.array(V), np.array(A)
    # Ruckig's final state is exact to ~1e-8; pin the last sample onto the target.
    P[-1] = fin_p
    V[-1] = 0.0
    A[-1] = 0.0
    t = np.arange(len(P)) * dt
    elapsed = time.perf_counter() - t0

    ref = plan.state_at(t / sc)
    err = {f"{ax}{sfx}_max_abs": float(np.max(np.abs(arr[:, i] - ref[ax + sfx] / sc**q)))
           for i, ax in enumerate(AXES)
           for q, (sfx, arr) in enumerate((("", P), ("_dot", V), ("_ddot", A)))}
    info = {"lookahead_s": h, "fallbacks": fallbacks, "retimed_cycles": retimed,
            "time_scale": sc, "smoothing_time_s": elapsed,
            "plan_duration_s": T_plan, "duration_overhead": (t[-1] - T_plan) / T_plan,
            "tracking_error": err, "limit_shrink": limit_shrink}
    if fallbacks:
        log.warning("smoothing needed %d ruckig fallback cycle(s)", fallbacks)
    prof = MotorProfile.from_samples(task, t, P[:, 0], V[:, 0], A[:, 0], P[:, 1], V[:, 1],
                                     A[:, 1], rate, kind="laydown",
                                     plan_status=_status(plan), plan_duration=T_plan,
                                     plan_message=getattr(plan, "message", ""), info=info,
                                     plan=plan)
    return prof


def _status(plan) -> str:
    st = getattr(plan, "status", None)
    return getattr(st, "value", str(st))


def _calc(otg, inp, traj):
    try:
        res = otg.calculate(inp, traj)
    except (RuntimeError, ruckig.RuckigError) as exc:  # ruckig raises on invalid input
        log.debug("ruckig cycle failed: %s", exc)
        return False
    return res in (ruckig.Result.Working, ruckig.Result.Finished)


def _track_step(otg, inp, traj, dt, shrink):
    """One control cycle: ruckig from the current command to the cycle's target.

    Returns (pos, vel, acc) after one cycle plus counts (retimed, fallback).  With the
    target's minimum duration, ruckig occasionally jumps to a much longer profile (the
    requested duration falls in a tiny blocked interval just above the time-optimal one,
    seen where the plan rides the acceleration limit); the cycle is then re-computed
    time-optimally (``minimum_duration = None``): the target is reached within the cycle
    up to ~1e-8 s and held by extrapolation, never by a detour.
    """
    h = inp.minimum_duration
    retimed = fallback = 0
    ok = _calc(otg, inp, traj)
    if not ok or (h is not None and traj.duration > h * (1 + 1e-6) + 1e-12):
        inp.minimum_duration = None
        retimed = 1
        ok = _calc(otg, inp, traj)
        if not ok:
            fallback = 1
            _fallback(otg, inp, traj, shrink)
    p, v, a = traj.at_time(dt)
    return p, v, a, retimed, fallback


def _fallback(otg, inp, traj, shrink):
    """Retry a failed cycle with the target shrunk further away from the limits."""
    vmax = np.array(inp.max_velocity)
    amax = np.array(inp.max_acceleration)
    jmax = np.array(inp.max_jerk)
    tv0, ta0 = np.array(inp.target_velocity), np.array(inp.target_acceleration)
    for s in (1e-5, 1e-3, 1e-2, 1e-1):
        v, a = _clip_target(tv0, ta0, vmax, amax, jmax, max(s, shrink))
        inp.target_velocity, inp.target_acceleration = v.tolist(), a.tolist()
        if _calc(otg, inp, traj):
            return
    raise SmoothingError(
        "ruckig found no trajectory from the commanded state "
        f"(pos {list(inp.current_position)}, vel {list(inp.current_velocity)}, acc "
        f"{list(inp.current_acceleration)}) to the plan target (pos {list(inp.target_position)},"
        f" vel {list(inp.target_velocity)}, acc {list(inp.target_acceleration)}): the plan "
        "exceeds the drive limits")


# ----------------------------------------------------------------- pre-positioning
def _check_state_limits(v, a, limits: Limits, what: str):
    for i, (name, ax) in enumerate(zip(("trolley", "hoist"), _axis_limits(limits))):
        if abs(v[i]) > ax.max_velocity * (1 + 1e-12):
            raise ValueError(f"{what}: {name} velocity {v[i]:g} m/s exceeds "
                             f"limits.{name}.max_velocity = {ax.max_velocity:g} m/s")
        if abs(a[i]) > ax.max_acceleration * (1 + 1e-12):
            raise ValueError(f"{what}: {name} acceleration {a[i]:g} m/s^2 exceeds "
                             f"limits.{name}.max_acceleration = {ax.max_acceleration:g} m/s^2")


def preposition(current_state: dict, plan, limits: Limits | None = None, *,
                control_rate_hz: float | None = None, task: LaydownTask | None = None,
                attached: bool = False) -> MotorProfile:
    """Time-optimal, synchronised move from ``current_state`` to the plan's start at rest.

    The plan starts with the payload at rest at ``phi_start`` and the cable at
    ``theta_start``; a trolley/hoist state elsewhere therefore means the hook is not yet
    carrying the payload (``attached=False``, the default): the move is checked for the
    drive limits, the consistency of its samples and its end states, and its payload
    columns (phi ... slip_utilisation) are NaN.  With ``attached=True`` the hook is taken to
    be loaded and taut during the move: the verifier then checks every lay-down constraint
    and the emergency stops along it as well (a time-optimal move rarely passes them).

    Parameters
    ----------
    current_state : dict.  ``x`` (m, trolley from the pivot), ``l`` (m, cable length) and
        optionally ``x_dot, l_dot`` (m/s) and ``x_ddot, l_ddot`` (m/s^2), default 0.  Must lie
        within the velocity and acceleration limits.
    plan : Plan.  Its state at t = 0 is the target.
    limits : Limits.  Default ``task.limits``.
    control_rate_hz : Hz.  Default ``task.output.control_rate_hz``.
    task : LaydownTask.  Default ``plan.task``.

    Returns
    -------
    MotorProfile with ``kind = "preposition"``, samples at ``t = -T_pre, ..., 0`` (the
    duration is a whole number of cycles, so the last sample is the plan's start exactly).
    ``info["start_state"]`` records ``current_state`` for the verifier's boundary check.
    """
    task = task or plan.task
    limits = limits or task.limits
    rate = float(control_rate_hz or task.output.control_rate_hz)
    dt = 1.0 / rate
    p, v, a = _state_vector(current_state)
    _check_state_limits(v, a, limits, "current_state")
    s0 = plan.state_at(np.array([0.0]))
    target = [float(s0["x"][0]), float(s0["l"][0])]
    otg = ruckig.Ruckig(2, dt)
    inp = ruckig.InputParameter(2)
    _set_limits(inp, limits)
    inp.current_position, inp.current_velocity, inp.current_acceleration = p, v, a
    inp.target_position = target
    inp.target_velocity = [0.0, 0.0]
    inp.target_acceleration = [0.0, 0.0]
    inp.synchronization = ruckig.Synchronization.Time
    inp.duration_discretization = ruckig.DurationDiscretization.Discrete
    traj = ruckig.Trajectory(2)
    try:
        res = otg.calculate(inp, traj)
    except (RuntimeError, ruckig.RuckigError) as exc:
        raise SmoothingError(f"ruckig rejected the pre-positioning move: {exc}") from exc
    if res not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise SmoothingError(f"ruckig could not plan the pre-positioning move: {res}")
    n = max(1, int(round(traj.duration / dt)))  # already there: one cycle at rest
    ts = np.arange(n + 1) * dt
    S = np.array([traj.at_time(float(tk)) for tk in ts]).reshape(n + 1, 3, 2)
    S[-1, 0] = target
    S[-1, 1:] = 0.0
    S[0] = [p, v, a]
    t = ts - ts[-1]
    info = {"start_state": {"x": p[0], "l": p[1], "x_dot": v[0], "l_dot": v[1],
                            "x_ddot": a[0], "l_ddot": a[1]},
            "target_state": {"x": target[0], "l": target[1]},
            "ruckig_duration_s": traj.duration, "attached": bool(attached)}
    prof = MotorProfile.from_samples(task, t, S[:, 0, 0], S[:, 1, 0], S[:, 2, 0], S[:, 0, 1],
                                     S[:, 1, 1], S[:, 2, 1], rate, kind="preposition",
                                     plan_status=_status(plan),
                                     plan_duration=float(plan.t[-1]),
                                     plan_message=getattr(plan, "message", ""), info=info,
                                     start_state=dict(info["start_state"]),
                                     target_state=dict(info["target_state"]),
                                     attached=bool(attached), plan=plan)
    if not attached:
        for k in ("phi", "theta", "T", "F_i", "F_j", "slip_utilisation"):
            getattr(prof, k)[:] = np.nan
    return prof



"""Emergency stops from any state: exact time-optimal stops of the two drives (ruckig
kinematics, piecewise-constant jerk), batched over many states for the verifier.

This module imports nothing of the smoother, so that the verifier can use it."""


from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import ruckig

from laydown_opt.config import AxisLimits, Limits

log = logging.getLogger(__name__)


AXES = ("x", "l")
"""Axis order everywhere: trolley position x, hoist cable length l."""


class SmoothingError(RuntimeError):
    """Ruckig could not produce a command (invalid plan or state outside the limits)."""


def _axis_limits(limits: Limits) -> tuple[AxisLimits, AxisLimits]:
    return limits.trolley, limits.hoist


def _set_limits(inp, limits: Limits, scale: float = 1.0):
    lt, lh = _axis_limits(limits)
    inp.max_velocity = [lt.max_velocity * scale, lh.max_velocity * scale]
    inp.max_acceleration = [lt.max_acceleration * scale, lh.max_acceleration * scale]
    inp.max_jerk = [lt.max_jerk, lh.max_jerk]



def _state_vector(state: dict) -> tuple[list, list, list]:
    try:
        p = [float(state["x"]), float(state["l"])]
    except KeyError as exc:
        raise ValueError(f"current_state needs key {exc.args[0]!r} (m); got keys "
                         f"{sorted(state)}") from None
    v = [float(state.get("x_dot", 0.0)), float(state.get("l_dot", 0.0))]
    a = [float(state.get("x_ddot", 0.0)), float(state.get("l_ddot", 0.0))]
    return p, v, a




# ----------------------------------------------------------------- emergency stops
@dataclass
class StopBatch:
    """Exact time-optimal stops of many states: piecewise-constant jerk per axis.

    Attributes (``n`` stops, 2 axes ordered trolley x, hoist l, ``K`` phases)
    ----------
    p0, v0, a0 : (n, 2) start states (m, m/s, m/s^2).
    durations : (n, 2, K) s, phase durations (ruckig's brake phases, then its 7 phases).
    jerk : (n, 2, K) m/s^3.
    """

    p0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    durations: np.ndarray
    jerk: np.ndarray
    _starts: tuple = field(default=None, repr=False)

    @property
    def axis_duration(self) -> np.ndarray:
        """(n, 2) s, time each axis needs to come to rest."""
        return self.durations.sum(axis=2)

    @property
    def duration(self) -> np.ndarray:
        """(n,) s, time until both axes are at rest."""
        return self.axis_duration.max(axis=1)

    def _phase_starts(self):
        if self._starts is None:
            d, j = self.durations, self.jerk
            K = d.shape[2]
            tb = np.concatenate([np.zeros(d.shape[:2] + (1,)), np.cumsum(d, axis=2)], axis=2)
            p = np.empty(d.shape[:2] + (K + 1,))
            v, a = np.empty_like(p), np.empty_like(p)
            p[..., 0], v[..., 0], a[..., 0] = self.p0, self.v0, self.a0
            for k in range(K):
                h, jk = d[..., k], j[..., k]
                p[..., k + 1] = p[..., k] + v[..., k] * h + a[..., k] * h**2 / 2 + jk * h**3 / 6
                v[..., k + 1] = v[..., k] + a[..., k] * h + jk * h**2 / 2
                a[..., k + 1] = a[..., k] + jk * h
            self._starts = (tb, p, v, a)
        return self._starts

    def state_at(self, tq: np.ndarray):
        """Exact (pos, vel, acc) at stop-relative times ``tq`` of shape (n, m) -> (n, 2, m) each.

        Times past an axis's stop hold its final (rest) state.
        """
        tb, p, v, a = self._phase_starts()
        tq = np.asarray(tq, float)
        n, m = tq.shape
        K = self.durations.shape[2]
        tq2 = np.broadcast_to(tq[:, None, :], (n, 2, m))
        # phase index: last phase start <= t (clipped to the final rest state)
        idx = np.sum(tq2[..., None] >= tb[:, :, None, 1:K + 1], axis=3)  # 0..K
        take = lambda arr: np.take_along_axis(arr, idx, axis=2)  # noqa: E731
        tk = take(tb)
        dtau = np.where(idx < K, tq2 - tk, 0.0)
        jk = np.where(idx < K, take(np.concatenate([self.jerk, np.zeros((n, 2, 1))], 2)), 0.0)
        pk, vk, ak = take(p), take(v), take(a)
        pos = pk + vk * dtau + ak * dtau**2 / 2 + jk * dtau**3 / 6
        vel = vk + ak * dtau + jk * dtau**2 / 2
        acc = ak + jk * dtau
        return pos, vel, acc

    def subset(self, idx) -> "StopBatch":
        """The stops ``idx`` (an index array) as a batch of their own."""
        return StopBatch(self.p0[idx], self.v0[idx], self.a0[idx], self.durations[idx],
                         self.jerk[idx])

    def breakpoints(self) -> np.ndarray:
        """(n, 2 K) phase-end times of both axes (where acceleration extremes sit)."""
        tb = self._phase_starts()[0][:, :, 1:]
        return tb.reshape(tb.shape[0], -1)


@dataclass
class StopMove:
    """One time-optimal emergency stop (see :func:`stop_trajectory`)."""

    batch: StopBatch

    @property
    def duration(self) -> float:
        return float(self.batch.duration[0])

    def state_at(self, t) -> dict[str, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, float))
        p, v, a = self.batch.state_at(t[None, :])
        return {"x": p[0, 0], "x_dot": v[0, 0], "x_ddot": a[0, 0],
                "l": p[0, 1], "l_dot": v[0, 1], "l_ddot": a[0, 1]}

    def sample(self, dt: float) -> dict[str, np.ndarray]:
        """Samples every ``dt`` s from 0 to the end (last sample at rest)."""
        n = int(math.ceil(self.duration / dt - 1e-9))
        t = np.minimum(np.arange(n + 1) * dt, self.duration)
        out = self.state_at(t)
        out["t"] = t
        return out


def stop_moves(p, v, a, limits: Limits, synchronization: str = "none") -> StopBatch:
    """Time-optimal stops of many states in one ruckig call.

    Parameters
    ----------
    p, v, a : (n, 2) arrays: trolley and hoist position (m), velocity (m/s), acceleration
        (m/s^2) at the moment of the stop.
    limits : Limits.  The drive ramps (velocity, acceleration, jerk limits).
    synchronization : ``"none"`` (default): each axis brakes independently and
        time-optimally to zero velocity and acceleration (ruckig velocity interface, one
        call with one degree of freedom per axis and sample), as drives do on an emergency
        stop.  ``"time"``: both axes of a stop come to rest at the same instant (one ruckig
        call per sample; the faster axis brakes more gently).
    """
    if synchronization not in ("none", "time"):
        raise ValueError(f"synchronization = {synchronization!r} is invalid: 'none' or 'time'")
    p, v, a = (np.atleast_2d(np.asarray(q, float)) for q in (p, v, a))
    n = p.shape[0]
    if n == 0:
        z = np.zeros((0, 2, 9))
        return StopBatch(p, v, a, z, z.copy())
    lt, lh = _axis_limits(limits)
    if synchronization == "time":
        d = np.empty((n, 2, 9))
        j = np.empty((n, 2, 9))
        otg = ruckig.Ruckig(2)
        inp = ruckig.InputParameter(2)
        inp.control_interface = ruckig.ControlInterface.Velocity
        inp.synchronization = ruckig.Synchronization.Time
        _set_limits(inp, limits)
        inp.target_velocity = [0.0, 0.0]
        inp.target_acceleration = [0.0, 0.0]
        traj = ruckig.Trajectory(2)
        for i in range(n):
            inp.current_position = p[i].tolist()
            inp.current_velocity = v[i].tolist()
            inp.current_acceleration = a[i].tolist()
            _stop_calc(otg, inp, traj)
            for ax, pr in enumerate(traj.profiles[0]):
                d[i, ax, :2], j[i, ax, :2] = pr.brake.t, pr.brake.j
                d[i, ax, 2:], j[i, ax, 2:] = pr.t, pr.j
        return StopBatch(p, v, a, d, j)
    dof = 2 * n
    otg = ruckig.Ruckig(dof)
    inp = ruckig.InputParameter(dof)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.synchronization = ruckig.Synchronization.No
    inp.current_position = p.ravel().tolist()
    inp.current_velocity = v.ravel().tolist()
    inp.current_acceleration = a.ravel().tolist()
    inp.target_velocity = [0.0] * dof
    inp.target_acceleration = [0.0] * dof
    inp.max_velocity = [lt.max_velocity, lh.max_velocity] * n
    inp.max_acceleration = [lt.max_acceleration, lh.max_acceleration] * n
    inp.max_jerk = [lt.max_jerk, lh.max_jerk] * n
    traj = ruckig.Trajectory(dof)
    _stop_calc(otg, inp, traj)
    profs = traj.profiles[0]
    d = np.zeros((dof, 9))
    j = np.zeros((dof, 9))
    d[:, 2:] = [pr.t for pr in profs]
    j[:, 2:] = [pr.j for pr in profs]
    # ruckig's brake pre-phases are non-zero only for states beyond the limits (reading them
    # costs as much as the whole calculation, so only where they can matter)
    vm = np.array([lt.max_velocity, lh.max_velocity])
    am = np.array([lt.max_acceleration, lh.max_acceleration])
    beyond = ((np.abs(v) > vm * (1 - 1e-9)) | (np.abs(a) > am * (1 - 1e-9))).ravel()
    for i in np.flatnonzero(beyond):
        b = profs[i].brake
        d[i, :2] = b.t
        j[i, :2] = b.j
    return StopBatch(p, v, a, d.reshape(n, 2, 9), j.reshape(n, 2, 9))


def _stop_calc(otg, inp, traj):
    try:
        res = otg.calculate(inp, traj)
    except (RuntimeError, ruckig.RuckigError) as exc:
        raise SmoothingError(f"ruckig rejected the emergency-stop states: {exc}") from exc
    if res not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise SmoothingError(f"ruckig could not compute the emergency stops: {res}")


def stop_trajectory(state: dict, limits: Limits, synchronization: str = "none") -> StopMove:
    """Time-optimal emergency stop from one trolley/hoist state.

    Parameters
    ----------
    state : dict with ``x, l`` (m) and ``x_dot, l_dot`` (m/s), ``x_ddot, l_ddot`` (m/s^2).
    limits : Limits.
    synchronization : ``"none"`` (independent drive ramps) or ``"time"`` (see
        :func:`stop_moves`).

    Returns
    -------
    StopMove : ``duration`` (s), ``state_at(t)`` (exact), ``sample(dt)``.
    """
    p, v, a = _state_vector(state)
    return StopMove(stop_moves(np.array([p]), np.array([v]), np.array([a]), limits,
                               synchronization=synchronization))

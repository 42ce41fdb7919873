"""Commanded trolley and hoist samples (:class:`Commands`) and the quintic interpolation
between them that the execution model follows."""


from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from laydown_opt.config import LaydownTask
from laydown_opt.motion import (SAMPLE_COLUMNS, SAMPLE_FIELDS, MotionSamples,
                                quintic_coefficients)

log = logging.getLogger(__name__)


# ----------------------------------------------------------------- commands
@dataclass
class Commands:
    """Commanded trolley and hoist samples (m, m/s, m/s^2) at times ``t`` (s).

    ``l`` is the hoist cable length (trolley to payload top), positive ``l_dot`` pays out.
    """

    t: np.ndarray
    x: np.ndarray
    x_dot: np.ndarray
    x_ddot: np.ndarray
    l: np.ndarray  # noqa: E741
    l_dot: np.ndarray
    l_ddot: np.ndarray
    label: str = ""

    def __post_init__(self):
        for k in SAMPLE_FIELDS:
            a = np.asarray(getattr(self, k), float).ravel().copy()
            setattr(self, k, a)
        n = self.t.size
        if n < 2:
            raise ValueError(f"a profile needs at least 2 samples, got {n}")
        if any(getattr(self, k).size != n for k in SAMPLE_FIELDS[1:]):
            raise ValueError("profile columns have different lengths")
        if not np.all(np.isfinite(np.column_stack(self.arrays()))):
            raise ValueError("profile contains NaN or inf samples")
        if np.any(np.diff(self.t) <= 0):
            raise ValueError("profile times must be strictly increasing")

    def arrays(self):
        return (self.t, self.x, self.x_dot, self.x_ddot, self.l, self.l_dot, self.l_ddot)

    @property
    def samples(self) -> MotionSamples:
        """The commanded samples as the one motion-sample type."""
        return MotionSamples(*self.arrays())

    def key(self) -> int:
        return hash(tuple(a.tobytes() for a in self.arrays()))

    @property
    def dt(self) -> float:
        return float(np.median(np.diff(self.t)))


def commands_of(profile_or_csv, rate_hz: float = 100.0) -> Commands:
    """Commands from a MotorProfile, a ``motor_profile.csv`` path, its :class:`ProfileData`,
    a :class:`~laydown_opt.planner.plan.Plan` (sampled exactly at ``rate_hz``), :class:`Commands`
    or :class:`~laydown_opt.motion.MotionSamples`.

    A CSV with a pre-positioning segment is executed from the lay-down segment's start.
    """
    obj = profile_or_csv
    if isinstance(obj, Commands):
        return obj
    if isinstance(obj, (str, Path)):
        from laydown_opt.drive.profile import read_profile_csv

        obj = read_profile_csv(obj)
    if hasattr(obj, "columns") and hasattr(obj, "segment") and isinstance(obj.columns, dict):
        cols = obj.columns
        try:
            cols = obj.segment("laydown")
        except KeyError:
            pass
        need = list(SAMPLE_COLUMNS)
        missing = [c for c in need if c not in cols]
        if missing:
            raise ValueError(f"profile CSV lacks the columns {missing}")
        return Commands(*(cols[c] for c in need), label=str(obj.metadata.get("task_name", "")))
    if hasattr(obj, "state_at") and hasattr(obj, "x_jerk"):  # a Plan: exact cubic motion
        n = int(math.ceil(obj.duration * rate_hz - 1e-9))
        t = np.arange(n + 1) / rate_hz
        t[-1] = min(t[-1], obj.duration)
        s = obj.state_at(t)
        return Commands(t, s["x"], s["x_dot"], s["x_ddot"], s["l"], s["l_dot"], s["l_ddot"],
                        label="plan")
    if isinstance(obj, MotionSamples) or all(hasattr(obj, k) for k in SAMPLE_FIELDS):
        return Commands(*MotionSamples.of(obj).arrays(), label=getattr(obj, "kind", ""))
    raise TypeError(f"cannot read commands from a {type(obj).__name__}: pass a MotorProfile, "
                    "a motor_profile.csv path, a Plan or Commands")


def time_scaled(profile_or_csv, speed: float) -> Commands:
    """The same path replayed ``speed`` times faster (``speed = 1.4``: a 1.4x faster replay).

    Times are divided by ``speed``, velocities multiplied by it and accelerations by its
    square: a deliberately broken profile for the check.
    """
    c = commands_of(profile_or_csv)
    s = float(speed)
    return Commands((c.t - c.t[0]) / s + c.t[0], c.x, c.x_dot * s, c.x_ddot * s * s, c.l,
                    c.l_dot * s, c.l_ddot * s * s, label=f"{c.label} x{s:g} speed")


def hold_commands(x: float, l: float, duration: float, rate_hz: float = 100.0,  # noqa: E741
                  label: str = "hold") -> Commands:
    """Trolley and hoist held still at ``(x, l)`` for ``duration`` s (a static hold)."""
    n = max(2, int(round(duration * rate_hz)) + 1)
    t = np.linspace(0.0, duration, n)
    z = np.zeros(n)
    return Commands(t, np.full(n, float(x)), z, z, np.full(n, float(l)), z, z, label=label)


def payout_commands(task: LaydownTask, distance: float, rate_hz: float | None = None,
                    x: float | None = None, l0: float | None = None,  # noqa: E741
                    label: str = "hoist payout, trolley still") -> Commands:
    """The hoist paying out ``distance`` m with the trolley held still (a bad profile).

    Starts at rest at ``(x, l0)`` (default: the task's start pose) and moves time-optimally
    within the task's hoist limits (ruckig), then holds.
    """
    import ruckig

    from laydown_opt.model.geometry import config_from_angles

    rate = float(rate_hz or task.output.control_rate_hz)
    if x is None or l0 is None:
        xs, ls = config_from_angles(task.laydown.phi_start, task.laydown.theta_start,
                                    task.payload.length, task.crane.trolley_height)
        x = float(xs) if x is None else x
        l0 = float(ls) if l0 is None else l0
    ax = task.limits.hoist
    otg = ruckig.Ruckig(1, 1.0 / rate)
    inp, out = ruckig.InputParameter(1), ruckig.OutputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [l0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = ([l0 + distance],
                                                                         [0.0], [0.0])
    inp.max_velocity = [ax.max_velocity * (1 - 1e-9)]
    inp.max_acceleration = [ax.max_acceleration * (1 - 1e-9)]
    inp.max_jerk = [ax.max_jerk]
    rows = [(l0, 0.0, 0.0)]
    while True:
        r = otg.update(inp, out)
        if r not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise RuntimeError(f"ruckig failed: {r}")
        rows.append((out.new_position[0], out.new_velocity[0], out.new_acceleration[0]))
        out.pass_to_input(inp)
        if r == ruckig.Result.Finished:
            break
    a = np.array(rows)
    n = a.shape[0]
    z = np.zeros(n)
    return Commands(np.arange(n) / rate, np.full(n, x), z, z, a[:, 0], a[:, 1], a[:, 2],
                    label=label)


def _quintic_table(c: Commands) -> np.ndarray:
    """(n-1, 14) rows ``t_k, h_k, a0..a5 (trolley), b0..b5 (hoist)`` in ``s = (t - t_k)/h``:
    the coefficients of the one quintic Hermite (:func:`laydown_opt.motion.quintic_coefficients`,
    the verifier's interpolation), so the compliant model follows the same commanded motion
    between samples as the rigid replay."""
    h = np.diff(c.t)

    def coeffs(p, v, a):
        return list(quintic_coefficients(h, p[:-1], v[:-1], a[:-1], p[1:], v[1:], a[1:]))

    return np.column_stack([c.t[:-1], h] + coeffs(c.x, c.x_dot, c.x_ddot)
                           + coeffs(c.l, c.l_dot, c.l_ddot))


def _input_expr(c: Commands, t):
    """CasADi expressions of ``(x_t, x_t_dot, l, l_dot)`` at time ``t`` (held after the end)."""
    tab = _quintic_table(c)
    n = c.t.size
    frac = ca.interpolant("cmd_index", "linear", [c.t], np.arange(n, dtype=float))
    rows = ca.interpolant("cmd_coeff", "linear", [np.arange(n - 1, dtype=float)],
                          tab.ravel(order="C"))
    tc = ca.fmin(ca.fmax(t, c.t[0]), c.t[-1])
    k = ca.fmin(ca.fmax(ca.floor(frac(tc)), 0), n - 2)
    row = rows(k)
    tk, h = row[0], row[1]
    s = (tc - tk) / h
    moving = ca.if_else(t <= c.t[-1], 1.0, 0.0)

    def poly(cs, last):
        pos = cs[0] + s * (cs[1] + s * (cs[2] + s * (cs[3] + s * (cs[4] + s * cs[5]))))
        vel = (cs[1] + s * (2 * cs[2] + s * (3 * cs[3] + s * (4 * cs[4] + s * 5 * cs[5])))) / h
        # after the end the drive holds the last commanded position exactly (the quintic at
        # s = 1 meets it only to round-off)
        return ca.if_else(t <= c.t[-1], pos, float(last)), vel * moving

    xt, xtd = poly([row[2 + i] for i in range(6)], c.x[-1])
    lc, lcd = poly([row[8 + i] for i in range(6)], c.l[-1])
    return xt, xtd, lc, lcd



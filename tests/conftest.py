"""Shared fixtures: hand-built, feasible test plans for the smoothing/verify/export tests.

``quasi_static_plan`` builds a :class:`~laydown_opt.plan.Plan` without the optimiser: the
cable stays (nearly) vertical, ``x = L sin phi``, ``l = H - L cos phi``, along a smooth
``phi(t)`` (a 7th-order smoothstep, zero rate, acceleration and jerk at both ends).  The motor
motion is expressed as piecewise-constant jerk on a fine grid: the jerk of each interval is
the exact jerk's interval mean, plus a minimum-norm correction (a few parts in 1e6) that
makes the exactly integrated motion end at rest on the vertical-cable end state.  Node states
are the exact integrals, so ``Plan.state_at`` is continuous and consistent with the arrays.

``limit_plan`` is a plan that rides exactly on the hoist velocity and acceleration limits
(a time-optimal, phase-synchronised ruckig move of both axes near the start pose): the case
where naive tracking hands ruckig a target sitting on a limit.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from laydown_opt.config import load_task
from laydown_opt.model import dynamics
from laydown_opt.model.constraints import constraint_margins
from laydown_opt.planner.plan import Plan, PlanStatus

# The planner compiles its stage functions with the C compiler on first use (tens of seconds
# per formulation on a fresh machine): more than a test process gains from them.  The suite
# runs the uncompiled path (the same values to 1e-9, tests/test_planner_stages.py, which
# switches compiling back on for itself); LAYDOWN_OPT_COMPILE=1 runs every test compiled.
os.environ.setdefault("LAYDOWN_OPT_COMPILE", "0")
# The same for liftoff's compiled CVODES path (crane_core.ccache): about 1 s of compiling
# per scenario; tests/liftoff/test_compiled.py switches it on for itself.
os.environ.setdefault("CRANE_COMPILE", "0")

ROOT = Path(__file__).resolve().parents[1]
INGOT = ROOT / "examples" / "ingot.toml"


def _smoothstep7(tau):
    """s, s', s'', s''' of 35 t^4 - 84 t^5 + 70 t^6 - 20 t^7 (derivatives in tau)."""
    t = tau
    s = 35 * t**4 - 84 * t**5 + 70 * t**6 - 20 * t**7
    s1 = 140 * t**3 - 420 * t**4 + 420 * t**5 - 140 * t**6
    s2 = 420 * t**2 - 1680 * t**3 + 2100 * t**4 - 840 * t**5
    s3 = 840 * t - 5040 * t**2 + 8400 * t**3 - 4200 * t**4
    return s, s1, s2, s3


def _vertical_cable(task, t, duration):
    """Exact x, l and three derivatives on the vertical-cable path at times t."""
    L, H = task.payload.length, task.crane.trolley_height
    p0, p1 = task.laydown.phi_start, task.laydown.phi_end
    s, s1, s2, s3 = _smoothstep7(np.asarray(t) / duration)
    d = p1 - p0
    ph, w, al, je = p0 + d * s, d * s1 / duration, d * s2 / duration**2, d * s3 / duration**3
    c, sn = np.cos(ph), np.sin(ph)
    x = [L * sn, L * c * w, L * (c * al - sn * w**2), L * (c * je - 3 * sn * w * al - c * w**3)]
    lq = [H - L * c, L * sn * w, L * (sn * al + c * w**2),
          L * (sn * je + 3 * c * w * al - sn * w**3)]
    return x, lq


def _integrate(t, p0, v0, a0, jerk):
    """Exact node states of a piecewise-constant-jerk axis."""
    h = np.diff(t)
    p, v, a = [p0], [v0], [a0]
    for hk, jk in zip(h, jerk):
        pk, vk, ak = p[-1], v[-1], a[-1]
        p.append(pk + vk * hk + ak * hk**2 / 2 + jk * hk**3 / 6)
        v.append(vk + ak * hk + jk * hk**2 / 2)
        a.append(ak + jk * hk)
    return np.array(p), np.array(v), np.array(a)


def _end_map(t):
    """Linear map jerk -> (p_N, v_N, a_N) increments of a piecewise-constant-jerk axis."""
    h = np.diff(t)
    rem = t[-1] - t[1:]  # time from each interval's end to the final node
    # contribution of jerk j_k on interval k (length h_k) followed by free flight to t_N
    da = h
    dv = h**2 / 2 + h * rem
    dp = h**3 / 6 + h**2 / 2 * rem + h * rem**2 / 2
    return np.vstack([dp, dv, da])


def _closed_axis(t, start, end, jerk_guess):
    """Jerk close to ``jerk_guess`` whose exact integral from ``start`` ends at ``end``."""
    A = _end_map(t)
    p, v, a = _integrate(t, *start, jerk_guess)
    T = t[-1] - t[0]
    free = np.array([start[0] + start[1] * T + start[2] * T**2 / 2, start[1] + start[2] * T,
                     start[2]])
    resid = np.asarray(end) - (free + A @ jerk_guess)
    corr = A.T @ np.linalg.solve(A @ A.T, resid)
    return jerk_guess + corr


def make_plan(task, t, xs, ls, xj, lj, message="test plan"):
    """A successful Plan from node states and interval jerks (forces from dynamics)."""
    H = task.crane.trolley_height
    ev = dynamics.evaluate(task.payload, H, xs[0], xs[1], xs[2], ls[0], ls[1], ls[2])
    margins = constraint_margins(task, ev)
    return Plan(task=task, success=True, status=PlanStatus.CONVERGED, message=message,
                t=np.asarray(t, float), x=xs[0], x_dot=xs[1], x_ddot=xs[2], x_jerk=xj,
                l=ls[0], l_dot=ls[1], l_ddot=ls[2], l_jerk=lj, phi=ev["phi"],
                theta=ev["theta"], phi_dot=ev["phi_dot"], theta_dot=ev["theta_dot"],
                phi_ddot=ev["phi_ddot"], T=ev["T"], F_i=ev["F_i"], F_j=ev["F_j"],
                margins=margins, active={k: np.zeros(len(t), bool) for k in margins},
                duration=float(t[-1]), worst_margin={
                    k: (float(v.min()), float(t[int(v.argmin())]),
                        float(ev["phi"][int(v.argmin())])) for k, v in margins.items()})


def min_quasi_static_duration(task):
    """Shortest smoothstep duration whose vertical-cable motion respects the drive limits."""
    tt = np.linspace(0, 1, 2001)
    x, lq = _vertical_cable(task, tt, 1.0)
    need = 0.0
    for ax, lim in ((x, task.limits.trolley), (lq, task.limits.hoist)):
        # derivative k scales with duration^-k
        for k, m in ((1, lim.max_velocity), (2, lim.max_acceleration), (3, lim.max_jerk)):
            need = max(need, (np.max(np.abs(ax[k])) / m) ** (1.0 / k))
    return need


def quasi_static_plan(task, duration=None, n=400):
    """Feasible vertical-cable plan; ``duration`` defaults to 1.15 x the drive-limited minimum."""
    if duration is None:
        duration = 1.15 * min_quasi_static_duration(task)
    t = np.linspace(0.0, duration, n + 1)
    x, lq = _vertical_cable(task, t, duration)
    # interval-mean jerk as the guess, then close the end state exactly
    xj0 = np.diff(x[2]) / np.diff(t)
    lj0 = np.diff(lq[2]) / np.diff(t)
    xj = _closed_axis(t, (x[0][0], 0.0, 0.0), (x[0][-1], 0.0, 0.0), xj0)
    lj = _closed_axis(t, (lq[0][0], 0.0, 0.0), (lq[0][-1], 0.0, 0.0), lj0)
    xs = _integrate(t, x[0][0], 0.0, 0.0, xj)
    ls = _integrate(t, lq[0][0], 0.0, 0.0, lj)
    # the end state is closed exactly up to rounding: pin it
    for arr, endv in ((xs, x[0][-1]), (ls, lq[0][-1])):
        arr[0][-1], arr[1][-1], arr[2][-1] = endv, 0.0, 0.0
    return make_plan(task, t, xs, ls, xj, lj, message="quasi-static vertical-cable test plan")


def limit_plan(task, dx=0.6, dl=0.9):
    """Both axes on a time-optimal ruckig move: the hoist rides its velocity/acceleration limit."""
    import ruckig

    L, H = task.payload.length, task.crane.trolley_height
    p0 = task.laydown.phi_start
    x0, l0 = L * math.sin(p0), H - L * math.cos(p0)
    otg = ruckig.Ruckig(2)
    inp = ruckig.InputParameter(2)
    inp.current_position = [x0, l0]
    inp.current_velocity = [0.0, 0.0]
    inp.current_acceleration = [0.0, 0.0]
    inp.target_position = [x0 + dx, l0 + dl]
    inp.target_velocity = [0.0, 0.0]
    inp.target_acceleration = [0.0, 0.0]
    lt, lh = task.limits.trolley, task.limits.hoist
    inp.max_velocity = [lt.max_velocity, lh.max_velocity]
    inp.max_acceleration = [lt.max_acceleration, lh.max_acceleration]
    inp.max_jerk = [lt.max_jerk, lh.max_jerk]
    inp.synchronization = ruckig.Synchronization.Phase
    traj = ruckig.Trajectory(2)
    otg.calculate(inp, traj)
    breaks = {0.0}
    for prof in traj.profiles[0]:
        breaks.update(np.cumsum(prof.t).tolist())
    t = np.array(sorted(b for b in breaks if b <= traj.duration + 1e-12))
    t[-1] = traj.duration
    t = t[np.concatenate([[True], np.diff(t) > 1e-9])]
    states = np.array([traj.at_time(float(tk)) for tk in t])  # (n, 3, 2)
    a = states[:, 2, :]
    jerk = np.diff(a, axis=0) / np.diff(t)[:, None]
    xs = (states[:, 0, 0], states[:, 1, 0], states[:, 2, 0])
    ls = (states[:, 0, 1], states[:, 1, 1], states[:, 2, 1])
    return make_plan(task, t, xs, ls, jerk[:, 0], jerk[:, 1], message="limit-riding test plan")


@pytest.fixture(scope="session")
def ingot_task():
    return load_task(INGOT)


@pytest.fixture(scope="session")
def qs_plan(ingot_task):
    return quasi_static_plan(ingot_task)


@pytest.fixture(scope="session")
def lim_plan(ingot_task):
    return limit_plan(ingot_task)


@pytest.fixture(scope="session")
def ingot_plan(ingot_task):
    """The planner's time-optimal ingot plan (rides the velocity, acceleration and side-pull
    limits)."""
    from laydown_opt.planner.solve import plan_laydown

    plan = plan_laydown(ingot_task)
    assert plan.success, plan.message
    return plan

"""The dense check: the exact piecewise-cubic motion evaluated between collocation points.

:func:`dense_evaluation` samples every interval ``dense_per_interval`` times (forces,
margins of every family, the tension rate from the interval's jerks);
:func:`_dense_violations` gives the worst violation per family (and records the worst
margins on the plan), :func:`dense_violations_local` the violation per interval, which the
stage transcription tightens locally (docs/planner.md)."""


from __future__ import annotations

import logging

import numpy as np

from laydown_opt.model.constraints import (FAMILIES, LIMIT_FAMILIES, constraint_margins,
                                           limit_margins)
from laydown_opt.model.dynamics import evaluate
from laydown_opt.model.loads import tension_rate
from laydown_opt.planner.options import SolverOptions
from laydown_opt.planner.plan import Plan

log = logging.getLogger(__name__)


def dense_evaluation(plan: Plan, per_interval: int = 12) -> tuple[np.ndarray, list]:
    """Evaluate the exact motion densely; returns (t, [(payload, ev, margins) per scenario])."""
    N = len(plan.t) - 1
    tq = np.linspace(0.0, plan.duration, N * per_interval + 1)
    st = plan.state_at(tq)
    task = plan.task
    out = []
    for sc in task.payload.scenarios():
        H = task.crane.trolley_height
        ev = evaluate(sc, H, st["x"], st["x_dot"], st["x_ddot"], st["l"], st["l_dot"],
                      st["l_ddot"])
        ev["l"] = st["l"]
        ev["T_dot"] = tension_rate(sc, H, st["x"], st["x_dot"], st["x_ddot"], st["l"],
                                   st["l_dot"], st["l_ddot"], st["x_jerk"], st["l_jerk"])
        m = constraint_margins(task, ev, sc)
        # crane-limit families (issue 14): only those whose key is given, so absent keys add
        # nothing to the check or to plan.worst_margin
        m.update(limit_margins(task, st["x"], st["l"], ev["phi"], ev["phi_dot"]))
        if "touchdown_speed" in m:
            _touchdown_edges(plan, tq, ev["phi"], m["touchdown_speed"])
        out.append((sc, ev, m))
    return tq, out


def _touchdown_edges(plan: Plan, tq, phi, margin) -> None:
    """The touch-down margin has a kink where the top end enters the band (the cap stops
    falling there), and the largest in-band speed is met at that instant: a sampled check
    can step over it.  Each crossing between samples is found by bisection and its margin
    folded into the nearer sample (in place)."""
    from laydown_opt.model.constraints import TOUCHDOWN_BAND

    task = plan.task
    L, H = task.payload.length, task.crane.trolley_height
    ce = np.cos(task.laydown.phi_end)
    above = L * (np.cos(phi) - ce) - TOUCHDOWN_BAND
    for i in np.flatnonzero(np.sign(above[:-1]) != np.sign(above[1:])):
        a, b = float(tq[i]), float(tq[i + 1])
        fa = above[i]
        for _ in range(40):
            c = 0.5 * (a + b)
            st = plan.state_at(np.array([c]))
            ph = evaluate(task.payload, H, st["x"], st["x_dot"], st["x_ddot"], st["l"],
                          st["l_dot"], st["l_ddot"])["phi"][0]
            fc = L * (np.cos(ph) - ce) - TOUCHDOWN_BAND
            if np.sign(fc) == np.sign(fa):
                a, fa = c, fc
            else:
                b = c
        st = plan.state_at(np.array([b]))
        ev = evaluate(task.payload, H, st["x"], st["x_dot"], st["x_ddot"], st["l"],
                      st["l_dot"], st["l_ddot"])
        v = limit_margins(task, st["x"], st["l"], ev["phi"], ev["phi_dot"])["touchdown_speed"]
        j = i if b - tq[i] < tq[i + 1] - b else i + 1
        margin[j] = min(margin[j], float(v[0]))


_UNSET = object()


def evaluate_or_none(plan: Plan, o: SolverOptions):
    """:func:`dense_evaluation` at ``o.dense_per_interval``, or None when a sample is
    unreachable; one evaluation serves :func:`_dense_violations` and
    :func:`dense_violations_local` of the same plan."""
    try:
        return dense_evaluation(plan, o.dense_per_interval)
    except ValueError:
        return None


def _dense_violations(plan: Plan, o: SolverOptions, evaluated=_UNSET) -> dict:
    """Family -> violation (> dense_tol) of the dense check; also records worst margins.
    ``evaluated``: :func:`evaluate_or_none` of this plan, if already computed."""
    ev = evaluate_or_none(plan, o) if evaluated is _UNSET else evaluated
    if ev is None:  # an unreachable sample: tighten the stability margin
        return {"stable": 1e-3}
    tq, res = ev
    viol, worst = {}, {}
    for _sc, ev, m in res:
        for f in [*FAMILIES, *(k for k in m if k not in FAMILIES)]:
            i = int(np.argmin(m[f]))
            if f not in worst or m[f][i] < worst[f][0]:
                worst[f] = (float(m[f][i]), float(tq[i]), float(ev["phi"][i]))
    # motor velocities (quadratic within an interval), relative to their limits
    st = plan.state_at(tq)
    for name, key, alim in (("trolley_velocity", "x_dot", plan.task.limits.trolley),
                            ("hoist_velocity", "l_dot", plan.task.limits.hoist)):
        r = 1.0 - np.abs(st[key]) / alim.max_velocity
        i = int(np.argmin(r))
        worst[name] = (float(r[i]), float(tq[i]), float(res[0][1]["phi"][i]))
    for f, (v, _, _) in worst.items():
        if v < -o.dense_tol:
            viol[f] = -v
    plan.worst_margin = worst
    _mark_limits_active(plan, worst, o)
    return viol


def _mark_limits_active(plan: Plan, worst: dict, o: SolverOptions) -> None:
    """A crane-limit family that binds between nodes (the touch-down cap near the band edge)
    is reported active at the node nearest its dense worst point."""
    L = plan.task.payload.length
    for f in LIMIT_FAMILIES:
        if f not in worst or f not in plan.active:
            continue
        v, t, _ = worst[f]
        thr = (o.active_tol + 2 * o.backoff) * (1.0 if f == "touchdown_speed" else L)
        if v < thr:
            plan.active[f] = plan.active[f].copy()
            plan.active[f][int(np.argmin(np.abs(plan.t - t)))] = True




def dense_violations_local(plan: Plan, o: SolverOptions, evaluated=_UNSET) -> dict:
    """Family -> array (N,) of the worst violation on each interval (0 where it holds).
    ``evaluated``: :func:`evaluate_or_none` of this plan at ``o``, if already computed."""
    N = len(plan.t) - 1
    per = o.dense_per_interval
    ev = evaluate_or_none(plan, o) if evaluated is _UNSET else evaluated
    if ev is None:
        return {"stable": np.full(N, 1e-3)}
    tq, res = ev
    k = np.minimum(np.arange(tq.size) // per, N - 1)
    out = {}

    def add(name, margin):
        v = np.maximum(-np.asarray(margin, float), 0.0)
        v = np.where(np.isfinite(v), v, 0.0)
        acc = np.zeros(N)
        np.maximum.at(acc, k, v)
        out[name] = np.maximum(out.get(name, 0.0), acc)

    for _sc, _ev, m in res:
        for f in [*FAMILIES, *(k for k in m if k not in FAMILIES)]:
            add(f, m[f])
    st = plan.state_at(tq)
    for name, key, alim in (("trolley_velocity", "x_dot", plan.task.limits.trolley),
                            ("hoist_velocity", "l_dot", plan.task.limits.hoist)):
        add(name, 1.0 - np.abs(st[key]) / alim.max_velocity)
    return out

"""Leaner rows of the stage transcription (issue 12): the motor-velocity limits hold on the
whole of every interval (velocity-hull rows), not only at the collocation points, and the
side pull is one ranged row per point."""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from laydown_opt import LaydownProblem, SolverOptions, load_task
from laydown_opt.planner.stages import (P_GLOBAL, Structure, build_functions,
                                        point_rows, velocity_hull_rows)
from laydown_opt.planner.transcription import Layout


def _quadratic(v0, a0, j, t):
    return v0 + a0 * t + 0.5 * j * t * t


def test_middle_bernstein_coefficient_bounds_the_velocity_and_is_tight_at_a_node_peak():
    rng = np.random.default_rng(7)
    s = np.linspace(0.0, 1.0, 2001)
    for _ in range(2000):
        v0, a0, j = rng.normal(size=3)
        h = rng.uniform(0.05, 3.0)
        b = [v0, v0 + a0 * h / 2, _quadratic(v0, a0, j, h)]
        vmax = np.max(np.abs(_quadratic(v0, a0, j, s * h)))
        assert vmax <= max(abs(c) for c in b) + 1e-12
    # a time-optimal motion meets its speed limit with the acceleration reaching 0 at the
    # node: then the bound is the velocity's true maximum (no conservatism)
    for _ in range(200):
        v0, a0 = rng.uniform(0.1, 1.0), rng.uniform(0.1, 1.0)
        h = rng.uniform(0.05, 3.0)
        j = -a0 / h  # a(h) = 0
        b1 = v0 + a0 * h / 2
        assert np.max(_quadratic(v0, a0, j, s * h)) == pytest.approx(b1, rel=1e-12)


def test_hull_rows_of_the_interval_block_are_the_middle_coefficients():
    """The rows the NLP imposes are ``v_k + a_k h / 2`` in units of the velocity limit
    (``h = sigma T_ref / N``), for both motors."""
    st = Structure(3, "radau", 1, "time", False, False)
    fns = build_functions(st)
    lay = Layout(st, 4)
    hull = [i for i, (nm, _, _) in enumerate(lay.path_spec)][-len(velocity_hull_rows(st)):]
    n_p = fns["interval_fg"].size1_in(1)
    p = np.full(n_p, 0.5)
    val = dict(zip(P_GLOBAL, range(len(P_GLOBAL))))
    vx, ax, vl, al, T_ref, inv_N = 0.4, 0.25, 0.1, 0.15, 40.0, 0.25
    for k, x in (("vx", vx), ("ax", ax), ("vl", vl), ("al", al), ("T_ref", T_ref),
                 ("inv_N", inv_N), ("h_over_L", 1.3), ("g_over_L", 0.7)):
        p[val[k]] = x
    rng = np.random.default_rng(3)
    for _ in range(5):
        w = rng.uniform(-0.9, 0.9, st.nx + 2)
        w[0], w[3], w[6] = 0.3, 0.9, rng.uniform(0.5, 1.5)  # x/L, l/L, sigma
        v = np.concatenate([w, rng.uniform(-0.5, 0.5, st.nx)])
        g = np.asarray(fns["interval_fg"](v, p)[1]).ravel()
        path = g[st.nx:]
        h = w[6] * T_ref * inv_N
        expect = [(w[1] * vx + w[2] * ax * h / 2) / vx, (w[4] * vl + w[5] * al * h / 2) / vl]
        assert path[hull] == pytest.approx(expect, rel=1e-12, abs=1e-14)
    # the collocation points carry no velocity rows any more (the hull bounds them)
    names = [nm for nm, _, _ in lay.path_spec]
    assert names.count("trolley_velocity") == names.count("hoist_velocity") == 1


@pytest.mark.slow
def test_planned_velocity_never_exceeds_its_limit_between_nodes():
    """Random task 12 of the benchmark set rode its trolley limit with a 2 % bulge between
    collocation points, which the dense check answered by refining to N = 200; with the
    hull rows the N = 100 plan holds the limit at every instant, with no velocity tightening
    and no refinement."""
    from benchmarks.tasks import random_tasks

    task = random_tasks(13, 0)[12]
    plan = LaydownProblem(SolverOptions(n_intervals=100)).solve(task)
    assert plan.success, plan.message
    tight = plan.info.get("tightened", [])
    assert not any("refined_to_N" in t for t in tight), tight
    assert not any(t.get("family", "").endswith("_velocity") for t in tight), tight
    tq = np.linspace(0.0, plan.duration, 100 * 200 + 1)
    st = plan.state_at(tq)
    lim = task.limits
    assert np.max(np.abs(st["x_dot"])) / lim.trolley.max_velocity <= 1.0 + 1e-9
    assert np.max(np.abs(st["l_dot"])) / lim.hoist.max_velocity <= 1.0 + 1e-9
    # and it rides the trolley limit (the constraint is active, not avoided)
    assert np.max(np.abs(st["x_dot"])) / lim.trolley.max_velocity >= 0.99


def test_side_pull_is_one_ranged_row_without_slacks_and_two_margin_rows_with_them():
    plain = Structure(3, "radau", 2, "time", False, False)
    elastic = Structure(3, "radau", 2, "time", True, False)
    assert [nm for nm, _, _ in point_rows(plain)].count("side_pull") == 1
    assert [nm for nm, _, _ in point_rows(elastic)].count("side_pull") == 2


def test_ranged_side_pull_rows_get_the_task_bounds_and_tighten_from_both_sides():
    task = load_task("examples/ingot.toml")
    prob = LaydownProblem(SolverOptions(n_intervals=10, compile=False))
    lay = prob._built.layout
    rows = lay.rows_of("side_pull")
    assert rows.size == 10 * 3 + 1  # three points per interval and t = 0
    w = task.limits.side_pull * (1 - prob.options.backoff)
    lbg, ubg = prob._stage_bounds(task)
    assert np.all(lbg[rows] == -w) and np.all(ubg[rows] == w)
    off = np.zeros(lay.n_g)
    off[rows[4]] = 1e-3
    lbg, ubg = prob._stage_bounds(task, off, {"side_pull": 2e-4})
    assert lbg[rows[4]] == pytest.approx(-(w - 2e-4) + 1e-3, abs=1e-15)
    assert ubg[rows[4]] == pytest.approx(w - 2e-4 - 1e-3, abs=1e-15)
    assert ubg[rows[5]] == pytest.approx(w - 2e-4, abs=1e-15)


def test_plan_rides_a_binding_side_pull_limit_and_holds_it_densely():
    base = load_task("examples/ingot.toml")
    sp = math.radians(2.0)
    task = dc.replace(base, limits=dc.replace(base.limits, side_pull=sp))
    opts = SolverOptions(n_intervals=40, compile=False)
    plan = LaydownProblem(opts).solve(task)
    assert plan.success, plan.message
    # the planner's claim: its dense check's points (the verifier re-checks the written
    # profile at every control cycle with its own tolerance)
    theta = plan.state_at(np.linspace(0.0, plan.duration, 40 * opts.dense_per_interval + 1))
    from laydown_opt.model.dynamics import evaluate

    ev = evaluate(task.payload, task.crane.trolley_height, theta["x"], theta["x_dot"],
                  theta["x_ddot"], theta["l"], theta["l_dot"], theta["l_ddot"])
    th = np.abs(ev["theta"])
    assert th.max() <= sp + opts.dense_tol
    assert th.max() >= sp * (1 - 2e-3)  # it binds (back-off 1e-3 of the limit)


def test_local_tightening_adds_the_rows_slack_and_doubles_on_a_repeat():
    """A failing interval whose rows are not active is raised by their smallest slack on
    top of 1.5 x the violation (otherwise the bound never binds), and a repeat failure at
    least doubles the offset; the neighbours get 1.5 x the violation."""
    prob = LaydownProblem(SolverOptions(n_intervals=10, compile=False))
    lay = prob._built.layout
    rows = lay.rows_of("side_pull")
    ks = lay.row_interval[rows]
    own, nb = rows[ks == 4], rows[(ks == 3) | (ks == 5)]
    tol, v = 1e-6, 1e-4
    slack = np.full(lay.n_g, np.inf)
    slack[own] = [5e-4, 7e-4, 9e-4]
    off = np.zeros(lay.n_g)
    per = np.zeros(10)
    per[4] = v
    out = prob._tighten_local(off, {"side_pull": per}, tol, slack)
    assert out[0]["family"] == "side_pull" and out[0]["intervals"] == [4]
    assert off[own] == pytest.approx(1.5 * v + tol + 5e-4, abs=1e-15)
    assert off[nb] == pytest.approx(1.5 * v + tol, abs=1e-15)
    first = off[own].copy()
    prob._tighten_local(off, {"side_pull": per}, tol)  # fails again, no slack known
    assert np.all(off[own] >= 2 * first - 1e-15)
    untouched = np.setdiff1d(np.arange(lay.n_g), np.concatenate([own, nb]))
    assert not off[untouched].any()


def test_binding_side_pull_settles_from_the_first_starting_point():
    """ingot, side pull 3 deg, N = 40: theta peaked 8e-4 rad above its value at the
    collocation points of one interval; tightening by 1.5 x the violation never bound
    there and the solve ran out of dense rounds into the fallback starts (115-199
    iterations); with the slack-aware, doubling tightening the first start settles."""
    base = load_task("examples/ingot.toml")
    task = dc.replace(base, limits=dc.replace(base.limits, side_pull=math.radians(3.0)))
    plan = LaydownProblem(SolverOptions(n_intervals=40, compile=False)).solve(task)
    assert plan.success, plan.message
    assert {a["guess"] for a in plan.info["attempts"]} == {"envelope guess"}
    assert not plan.info["dense_violation"]
    assert plan.iterations < 80


def test_rounds_on_a_refined_mesh_re_solve_warm(monkeypatch):
    """After the dense check refines the mesh (its first solve there is cold, from the
    motion resampled), a later tightening round on that mesh starts from that solve's
    primal-dual point: before, every round on a refined mesh was cold (random task 28 of
    the benchmark set: 132 iterations at N = 200, 5 warm)."""
    import laydown_opt.planner.problem as problem_mod

    calls = []
    orig = problem_mod.LaydownProblem._call_solver

    def record(self, args, warm, info, cap=None, fallback_cold=False):
        out = orig(self, args, warm, info, cap=cap, fallback_cold=fallback_cold)
        calls.append((self.options.n_intervals, warm, out[2]))
        return out

    monkeypatch.setattr(problem_mod.LaydownProblem, "_call_solver", record)
    monkeypatch.setattr(problem_mod, "REFINE_THRESHOLD", 3e-3)  # refine the ingot at N = 20
    task = load_task("examples/ingot.toml")
    plan = LaydownProblem(SolverOptions(n_intervals=20, compile=False,
                                        solver="ipopt")).solve(task)
    assert plan.success, plan.message
    assert any(t.get("refined_to_N") == 40 for t in plan.info["tightened"])
    at40 = [(warm, it) for n, warm, it in calls if n == 40]
    assert at40[0][0] is False and any(w for w, _ in at40[1:]), calls
    assert min(it for w, it in at40[1:] if w) < at40[0][1]

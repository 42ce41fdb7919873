"""The motor-velocity limits hold on the whole of every interval (velocity-hull rows of the
stage transcription, issue 12), not only at the collocation points."""

from __future__ import annotations

import numpy as np
import pytest

from laydown_opt import LaydownProblem, SolverOptions
from laydown_opt.planner.stages import (P_GLOBAL, Structure, build_functions,
                                        velocity_hull_rows)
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

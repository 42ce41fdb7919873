"""``objective="smooth"`` (issue 14): it trades a bounded amount of time for lower jerk.

The smooth objective is ``T_f + w E``, ``E = int (j_x/J_x)^2 + (j_l/J_l)^2 dt``.  The
time-optimal plan of the same mesh is a feasible point of the smooth problem, so the
smooth optimum satisfies ``T_s + w E_s <= T_t + w E_t``: its extra duration is at most
``w (E_t - E_s)``, and its jerk integral is lower unless the two plans are the same.
"""

from __future__ import annotations

import numpy as np
import pytest

from laydown_opt import ConfigError, SolverOptions, load_task, plan_laydown

OPTS = SolverOptions(n_intervals=40, max_wall_time=60.0)
W = 2.0


def jerk_integral(plan) -> float:
    lim = plan.task.limits
    h = np.diff(plan.t)
    return float(np.sum(h * ((plan.x_jerk / lim.trolley.max_jerk) ** 2
                             + (plan.l_jerk / lim.hoist.max_jerk) ** 2)))


@pytest.fixture(scope="module")
def box_plans():
    task = load_task("examples/wooden_box.toml")
    fast = plan_laydown(task, OPTS)
    smooth = plan_laydown(task, OPTS, objective="smooth", smooth_weight_user=W)
    assert fast.success and smooth.success, (fast.message, smooth.message)
    return fast, smooth


def test_smooth_trades_bounded_time_for_lower_jerk(box_plans):
    fast, smooth = box_plans
    e_t, e_s = jerk_integral(fast), jerk_integral(smooth)
    assert e_s < 0.9 * e_t  # measurably smoother: not the time-optimal plan again
    # the peak jerk of the trolley (the axis that does not set the time) comes down too
    assert np.abs(smooth.x_jerk).max() < 0.8 * np.abs(fast.x_jerk).max()
    # optimality against the time-optimal plan as a feasible point (solver tolerances)
    assert smooth.duration + W * e_s <= fast.duration + W * e_t + 1e-3 * fast.duration
    assert smooth.duration >= fast.duration * (1 - 5e-3)  # local optima of N = 40 NLPs


def test_smooth_weight_is_validated_and_named():
    with pytest.raises(ConfigError, match="solver.smooth_weight_user"):
        SolverOptions(smooth_weight_user=-1.0)

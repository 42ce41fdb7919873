"""The planner against independent baselines: TOPP-RA on a fixed path, and the naive plan.

The time-optimal time-scaling of the fixed vertical-cable path (TOPP-RA, toppra) under
the same velocity, acceleration and force constraints cannot impose jerk limits; with the
jerk limits lifted, the planner optimises over every path, of which the vertical-cable
path is one, so it must never be slower (up to its discretisation error, which the
N = 100 grid keeps below the margin between the two).
"""

import dataclasses as dc

import pytest

from laydown_opt.planner.baselines import lift_jerk, naive_plan, topp_vertical
from laydown_opt import SolverOptions, load_task, lower_bound, plan_laydown


def mu(task, m):
    return dc.replace(task, payload=dc.replace(task.payload, mu_static=m))


@pytest.mark.slow
@pytest.mark.parametrize("case", ["ingot", "ingot_mu_0.1"])
def test_jerk_free_plan_never_slower_than_topp_ra_on_the_vertical_cable_path(case):
    task = load_task("examples/ingot.toml")
    if case == "ingot_mu_0.1":
        task = mu(task, 0.1)
    topp = topp_vertical(task)
    assert topp["ok"]
    free = plan_laydown(lift_jerk(task, 1e3), SolverOptions(n_intervals=100))
    assert free.success, free.message
    assert free.duration <= topp["duration"] * (1 + 1e-6)
    # and the jerk-limited plan is bracketed by the kinematic bound from below
    limited = plan_laydown(task, SolverOptions(n_intervals=100))
    assert limited.success
    assert lower_bound(task)["duration"] <= limited.duration


def test_naive_constant_hoist_plan_is_infeasible_for_the_ingot():
    """Constant hoist speed with the trolley keeping the cable vertical needs far more
    than the trolley's limits near the start: the optimised plan is not beaten by a
    trivially feasible alternative."""
    task = load_task("examples/ingot.toml")
    naive = naive_plan(task)
    assert not naive["feasible"]

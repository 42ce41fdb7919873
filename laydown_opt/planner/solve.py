"""The one-call planner entry point :func:`plan_laydown` (problem + diagnosis)."""


from __future__ import annotations

from dataclasses import fields

from crane_core.config import ConfigError, choice

import logging
from dataclasses import replace

from laydown_opt.config import LaydownTask
from laydown_opt.planner.options import SolverOptions
from laydown_opt.planner.plan import Plan, PlanStatus
from laydown_opt.planner.problem import LaydownProblem

log = logging.getLogger(__name__)


def plan_laydown(task: LaydownTask, options: SolverOptions | None = None,
                 objective: str = "time", duration: float | None = None,
                 diagnose: bool = True, from_state: dict | None = None, **kwargs) -> Plan:
    """Plan the fastest safe lay-down for ``task`` (the one-call API).

    Parameters
    ----------
    task : LaydownTask
    options : SolverOptions, optional.  Keyword arguments that name a SolverOptions field
        (``n_intervals=100``, ``verbose=True`` ...) override it.
    objective : ``"time"`` (default), ``"smooth"`` (duration + ``smooth_weight_user`` x the
        integral of the squared scaled jerks, s) or ``"max_margin"`` (largest force margin
        at the given ``duration``).
    duration : float, s.  For ``"max_margin"``.
    diagnose : bool.  When the NLP is infeasible, re-solve with slack variables to report
        which constraint family must be relaxed, by how much and where (default True).
    from_state : dict, optional.  Re-plan from a mid-motion state (keys ``x, l`` in m,
        optionally ``x_dot, l_dot``, ``x_ddot, l_ddot``): the fastest safe continuation from
        that state to ``phi_end`` at rest (:meth:`LaydownProblem.solve`).  The diagnosis,
        which plans from rest, is not run for it.

    Returns
    -------
    Plan
        ``plan.success`` is False for an infeasible or failed solve; ``plan.message``
        says why.  Never raises for an infeasible task.

    Raises
    ------
    ConfigError
        For an invalid option (``plan_laydown(task, tol=-1)``: ``solver.tol = -1 is
        invalid ...``), an unknown option name, or an unknown objective.
    """
    smooth_weight = kwargs.pop("smooth_weight", None)
    unknown = sorted(set(kwargs) - {f.name for f in fields(SolverOptions)})
    if unknown:
        raise ConfigError(f"solver.{unknown[0]}", kwargs[unknown[0]],
                          "unknown option; valid: "
                          + ", ".join(f.name for f in fields(SolverOptions)))
    choice("solver.objective", objective, ("time", "smooth", "max_margin"))
    opts = replace(options or SolverOptions(), **kwargs) if kwargs else (options or
                                                                         SolverOptions())
    prob = LaydownProblem(opts, n_scenarios=len(task.payload.scenarios()), objective=objective,
                          touchdown=task.laydown.touchdown_speed_max is not None)
    plan = prob.solve(task, duration=duration, smooth_weight=smooth_weight,
                      from_state=from_state)
    if (not plan.success and diagnose and from_state is None
            and plan.status in (PlanStatus.INFEASIBLE, PlanStatus.SOLVER_ERROR,
                                PlanStatus.MAX_ITER)):
        from laydown_opt.planner.diagnosis import diagnose_infeasibility

        plan.message = plan.message + "; " + diagnose_infeasibility(task, opts)
    return plan

"""The time-optimal lay-down planner, in data-flow order.

* :mod:`.options`: :class:`SolverOptions` (validated) and the planner's constants.
* :mod:`.guess`: static pre-check, ruckig lower bound, the initial guess.
* :mod:`.problem`: :class:`LaydownProblem`, the direct-collocation NLP (built once,
  re-solved warm).
* :mod:`.dense`: the dense check of the exact piecewise-cubic motion between
  collocation points.
* :mod:`.diagnosis`: slack-variable re-solve that names the constraint making a task
  infeasible.
* :mod:`.solve`: :func:`plan_laydown`, the one-call entry point.
* :mod:`.plan`: :class:`Plan`, the result, and :class:`PlanStatus`.
* :mod:`.baselines`: reference planners (TOPP-RA on the vertical-cable path, the naive
  plan) used by tests and benchmarks.
"""

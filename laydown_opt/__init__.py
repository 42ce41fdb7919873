"""laydown-opt: time-optimal, verified crane lay-down planning.

The public API is re-exported here; see docs/ARCHITECTURE.md for the data flow.
"""

from .config import (G, AxisLimits, ConfigError, Crane, Drives, LaydownSpec, LaydownTask,
                     Limits, Margins, OutputOptions, Payload, load_task, task_from_dict)
from .geometry import ReachabilityError
from .ocp import LaydownProblem, SolverOptions, lower_bound, plan_laydown, precheck
from .plan import Plan, PlanStatus

__version__ = "0.1.0"

__all__ = [
    "G", "AxisLimits", "ConfigError", "Crane", "Drives", "LaydownSpec", "LaydownTask",
    "Limits", "Margins", "OutputOptions", "Payload", "load_task", "task_from_dict",
    "ReachabilityError", "LaydownProblem", "SolverOptions", "lower_bound", "plan_laydown",
    "precheck", "Plan", "PlanStatus", "__version__",
]

"""laydown-opt: time-optimal, verified crane lay-down planning.

The public API is re-exported here; see docs/ARCHITECTURE.md for the data flow.
"""

from crane_core import __version__  # noqa: E402  (one version for the distribution)

from .config import (G, AxisLimits, ConfigError, Crane, Drives, LaydownSpec, LaydownTask,
                     Limits, Margins, OutputOptions, Payload, load_task, task_from_dict)
from .geometry import ReachabilityError
from .ocp import LaydownProblem, SolverOptions, lower_bound, plan_laydown, precheck
from .plan import Plan, PlanStatus
from .smoothing import preposition, smooth
from .verify import Verification  # verify() stays laydown_opt.verify.verify (module name)
from .export import MotorProfile, make_verified_profile, read_profile_csv
from .execute import execute_profile, monte_carlo
from .pipeline import plan_and_export


__all__ = [
    "G", "AxisLimits", "ConfigError", "Crane", "Drives", "LaydownSpec", "LaydownTask",
    "Limits", "Margins", "OutputOptions", "Payload", "load_task", "task_from_dict",
    "ReachabilityError", "LaydownProblem", "SolverOptions", "lower_bound", "plan_laydown",
    "precheck", "Plan", "PlanStatus", "smooth", "preposition", "Verification",
    "MotorProfile", "make_verified_profile", "read_profile_csv", "execute_profile",
    "monte_carlo", "plan_and_export", "__version__",
]

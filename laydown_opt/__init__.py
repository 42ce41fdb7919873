"""laydown-opt: time-optimal, verified crane lay-down planning.

The public API is re-exported here (and loaded lazily: ``import laydown_opt`` loads
nothing heavy; a name is imported from its module on first use).  The layers follow
the data flow, see docs/ARCHITECTURE.md::

    config -> model -> planner -> drive (smoothing, profile, stops) -> verify
           -> release (smooth, verify, execute, tighten, re-plan) -> pipeline -> cli
    execution (compliant-pivot check) and figures sit beside them.
"""

from __future__ import annotations

import importlib

from crane_core import __version__

# public name -> module that defines it
_EXPORTS = {
    "G": "laydown_opt.config", "AxisLimits": "laydown_opt.config",
    "ConfigError": "laydown_opt.config", "Crane": "laydown_opt.config",
    "Drives": "laydown_opt.config", "LaydownSpec": "laydown_opt.config",
    "LaydownTask": "laydown_opt.config", "Limits": "laydown_opt.config",
    "Margins": "laydown_opt.config", "OutputOptions": "laydown_opt.config",
    "Payload": "laydown_opt.config", "load_task": "laydown_opt.config",
    "task_from_dict": "laydown_opt.config",
    "ReachabilityError": "laydown_opt.model.geometry",
    "LaydownProblem": "laydown_opt.planner.problem",
    "SolverOptions": "laydown_opt.planner.options",
    "lower_bound": "laydown_opt.planner.guess", "precheck": "laydown_opt.planner.guess",
    "plan_laydown": "laydown_opt.planner.solve",
    "Plan": "laydown_opt.planner.plan", "PlanStatus": "laydown_opt.planner.plan",
    "smooth": "laydown_opt.drive.smoothing", "preposition": "laydown_opt.drive.smoothing",
    "Verification": "laydown_opt.verify", "VerifyOptions": "laydown_opt.verify",
    "MotionSamples": "laydown_opt.motion",
    "MotorProfile": "laydown_opt.drive.profile",
    "read_profile_csv": "laydown_opt.drive.profile",
    "make_verified_profile": "laydown_opt.release",
    "execute_profile": "laydown_opt.execution.check",
    "monte_carlo": "laydown_opt.execution.check",
    "plan_and_export": "laydown_opt.pipeline",
}

__all__ = [
    "G", "AxisLimits", "ConfigError", "Crane", "Drives", "LaydownSpec", "LaydownTask",
    "Limits", "Margins", "OutputOptions", "Payload", "load_task", "task_from_dict",
    "ReachabilityError", "LaydownProblem", "SolverOptions", "lower_bound", "plan_laydown",
    "precheck", "Plan", "PlanStatus", "smooth", "preposition", "Verification",
    "MotorProfile", "make_verified_profile", "read_profile_csv", "execute_profile",
    "monte_carlo", "plan_and_export", "__version__", "VerifyOptions", "MotionSamples",
]


def __getattr__(name: str):
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'laydown_opt' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))

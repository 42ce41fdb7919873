"""laydown-opt: time-optimal, verified crane lay-down planning.

The public API is re-exported here; see docs/ARCHITECTURE.md for the data flow.
"""

from .config import (G, AxisLimits, ConfigError, Crane, Drives, LaydownSpec, LaydownTask,
                     Limits, Margins, OutputOptions, Payload, load_task, task_from_dict)
from .geometry import ReachabilityError

__version__ = "0.1.0"

__all__ = [
    "G", "AxisLimits", "ConfigError", "Crane", "Drives", "LaydownSpec", "LaydownTask",
    "Limits", "Margins", "OutputOptions", "Payload", "load_task", "task_from_dict",
    "ReachabilityError", "__version__",
]

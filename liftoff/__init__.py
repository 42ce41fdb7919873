"""liftoff: off-centred crane lift-off simulation (paper sections 2-3).

One call::

    from liftoff import load_scenario, simulate
    res = simulate(load_scenario("examples/liftoff_offcentre.toml"), t_end=30.0)
    res.metrics(); res.to_csv("liftoff.csv"); res.plot("out/liftoff")

The contact and friction laws (eqs. 1-5) live in :mod:`crane_core.contact`.
"""

import crane_core  # first: a signal while the simulator imports is exit 130/143, one line

if __name__ == "liftoff" and __import__("sys").argv[0].endswith("liftoff"):
    crane_core.exit_on_early_signals("liftoff")  # only when run as the `liftoff` command

from .params import (G, ConfigError, ControlSettings, Crane, Friction, Ground, Hoist, Hook,
                     LiftScenario, PayloadBox, Rigging, SolverOptions, load_scenario,
                     scenario_from_dict)
from .result import LiftResult
from .simulate import simulate

from crane_core import __version__  # noqa: E402  (one version for the distribution)

__all__ = [
    "G", "ConfigError", "ControlSettings", "Crane", "Friction", "Ground", "Hoist", "Hook",
    "LiftScenario",
    "PayloadBox", "Rigging", "SolverOptions", "load_scenario", "scenario_from_dict",
    "LiftResult", "simulate", "__version__",
]

# 3-D lift-off (issue 15): offset = [x, z]; see liftoff.spatial and docs/liftoff3d.md
from .spatial import (Lift3DResult, Lift3DScenario, from_planar, load_any_scenario,  # noqa: E402
                      load_scenario3d, simulate3d)

__all__ += ["Lift3DScenario", "Lift3DResult", "load_scenario3d", "load_any_scenario",
            "simulate3d", "from_planar"]

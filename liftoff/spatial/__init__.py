"""3-D lift-off (issue 15): a 6-DOF box on four compliant corners, a spherical hook
pendulum on a bridge crane, one CasADi RHS integrated by CVODES; reduces exactly to the
2-D model of :mod:`liftoff` when the offset lies along one axis (docs/liftoff3d.md).

    from liftoff.spatial import load_scenario3d, simulate3d
    res = simulate3d(load_scenario3d("examples/liftoff_diagonal.toml"))
    res.metrics(); res.to_csv("liftoff3d.csv"); res.plot("out/diag")
"""

from .params import (Crane3D, Lift3DScenario, Payload3D, Rigging3D, Travel, from_planar,
                     is_spatial, load_any_scenario, load_scenario3d, scenario3d_from_dict)
from .result import Lift3DResult
from .simulate import build_model3d, simulate3d

__all__ = ["Crane3D", "Lift3DScenario", "Payload3D", "Rigging3D", "Travel", "from_planar",
           "is_spatial", "load_any_scenario", "load_scenario3d", "scenario3d_from_dict",
           "Lift3DResult", "build_model3d", "simulate3d"]

"""The model a simulation integrates: open loop (trolley fixed) or closed loop
(auto-centring), built once per scenario and cached.

:mod:`liftoff.dynamics` owns the equations (eqs. 1-7 on :mod:`crane_core.contact`);
:mod:`liftoff.control` adds the trolley controllers on top of them.  This module is the
one place that chooses between the two, so that neither imports the other's caller.
"""

from __future__ import annotations

from functools import lru_cache

from .control import closed_loop_model
from .dynamics import Model, open_loop_model
from .params import LiftScenario

__all__ = ["build_model", "Model"]


@lru_cache(maxsize=32)
def build_model(sc: LiftScenario) -> Model:
    """Build (and cache per scenario) the CasADi model of ``sc``.

    With ``sc.control.mode != "none"`` the closed loop of :mod:`liftoff.control` is
    returned: the state gains the trolley position, velocity and the hoist clock.
    """
    if sc.control.active:
        return closed_loop_model(sc)
    return open_loop_model(sc)

"""Integrate a 3-D lift with CVODES (default) or IDAS on the one CasADi RHS.

:func:`simulate3d` mirrors :func:`liftoff.simulate` and uses its helpers: one
``casadi.integrator`` call over the whole output grid, outputs evaluated from the same
expressions.
"""

from __future__ import annotations

import logging
import time
from functools import lru_cache

import numpy as np

from ..simulate import (_grid, _integrator, _outputs, check_call, initial_state_vector,
                        integrator_options, run_integrator)
from .dynamics import Model3D, open_loop_model
from .params import Lift3DScenario
from .result import Lift3DResult

__all__ = ["simulate3d", "build_model3d", "METHODS3D"]

log = logging.getLogger(__name__)

METHODS3D = ("cvodes", "idas")

VECTORISE_OUTPUTS = True
"""Evaluate the outputs of long grids (:data:`liftoff.simulate.VECTORISE_MIN_SAMPLES` and
more) with :mod:`liftoff.vector_eval`, as in 2-D: the same instructions as CasADi's VM
(tests/liftoff/test_vector_eval.py checks the 3-D outputs per point), about 2.5 x less
CPU on the diagonal case at 1 kHz; False: CasADi's mapped function."""


@lru_cache(maxsize=32)
def build_model3d(sc: Lift3DScenario) -> Model3D:
    """Build (and cache per scenario) the CasADi model of ``sc``: open loop, or with the
    auto-centring controller of ``sc.control`` as extra states."""
    if sc.control.active:
        from .control import closed_loop_model3d

        return closed_loop_model3d(sc)
    return open_loop_model(sc)


def simulate3d(scenario: Lift3DScenario, t_end: float | None = None,
               output_rate_hz: float = 1000.0, method: str = "cvodes",
               rtol: float | None = None, atol: float | None = None,
               initial_state=None, jit: bool = False) -> Lift3DResult:
    """Simulate a 3-D lift from rest (static balance), or from ``initial_state``.

    Parameters as :func:`liftoff.simulate`; ``method`` is ``"cvodes"`` or ``"idas"``.
    ``jit=True`` compiles the RHS and its Jacobian to C with CasADi's JIT (``gcc -O0``
    through the ``shell`` compiler, about 2-3 s once per scenario and process, cached
    with the integrator); the integration itself then runs about 3-4 x faster (see
    benchmarks/liftoff3d_speed.py).  The numbers are the same expressions.
    Returns a :class:`Lift3DResult`; ``success`` False if the integrator failed (the
    states are then NaN after the last output sample it reached).  The argument checks,
    the integrator cache and call and the output evaluation are :mod:`liftoff.simulate`'s.
    """
    t_end = check_call(method, METHODS3D, output_rate_hz, t_end, scenario.t_end)
    rtol = scenario.solver.rtol if rtol is None else rtol
    atol = scenario.solver.atol if atol is None else atol
    model = build_model3d(scenario)
    tgrid = _grid(t_end, output_rate_hz)
    s0 = initial_state_vector(model.s0, initial_state)
    opts = integrator_options(scenario, rtol, atol, 2_000_000)
    if jit:
        opts.update({"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O0"]}})
    integ = _integrator(scenario, method, model, tgrid, opts, name="liftoff3d")
    t0 = time.perf_counter()
    S, success, message = run_integrator(integ, s0, tgrid.size, method)
    wall = time.perf_counter() - t0
    if success and not np.all(np.isfinite(S)):
        success, message = False, f"{method} returned non-finite states"
    names = model.output_names
    Y = _outputs(model, tgrid, S, vectorise=VECTORISE_OUTPUTS)
    log.info("simulate3d %s: %.3f s wall for %.1f s simulated (%s)", method, wall, t_end,
             message)
    return Lift3DResult(scenario=scenario, t=tgrid, states=S,
                        series={n: Y[:, i] for i, n in enumerate(names)}, method=method,
                        wall_time=wall, success=success, message=message, plan=model.plan)

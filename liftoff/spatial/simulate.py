"""Integrate a 3-D lift with CVODES (default) or IDAS on the one CasADi RHS.

:func:`simulate3d` mirrors :func:`liftoff.simulate`: one ``casadi.integrator`` call over
the whole output grid, outputs evaluated from the same expressions.
"""

from __future__ import annotations

import logging
import time
from functools import lru_cache

import casadi as ca
import numpy as np

from .dynamics import Model3D, open_loop_model
from .params import Lift3DScenario
from .result import Lift3DResult

__all__ = ["simulate3d", "build_model3d", "METHODS3D"]

log = logging.getLogger(__name__)

METHODS3D = ("cvodes", "idas")


@lru_cache(maxsize=32)
def build_model3d(sc: Lift3DScenario) -> Model3D:
    """Build (and cache per scenario) the CasADi model of ``sc``: open loop, or with the
    auto-centring controller of ``sc.control`` as extra states."""
    if sc.control.active:
        from .control import closed_loop_model3d

        return closed_loop_model3d(sc)
    return open_loop_model(sc)


def _grid(t_end: float, rate: float) -> np.ndarray:
    n = int(round(t_end * rate))
    if n < 1:
        raise ValueError(f"t_end * output_rate_hz = {t_end * rate:g} must give at least one "
                         "output interval")
    return np.linspace(0.0, t_end, n + 1)


_INTEGRATORS: dict = {}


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
    Returns a :class:`Lift3DResult`; ``success`` False (states NaN after t = 0) if the
    integrator failed.
    """
    if method not in METHODS3D:
        raise ValueError(f"method = {method!r} is not one of {', '.join(METHODS3D)}")
    if not (np.isfinite(output_rate_hz) and output_rate_hz > 0):
        raise ValueError(f"output_rate_hz = {output_rate_hz!r} must be > 0")
    t_end = scenario.t_end if t_end is None else float(t_end)
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end!r} must be a finite number > 0")
    rtol = scenario.solver.rtol if rtol is None else rtol
    atol = scenario.solver.atol if atol is None else atol
    model = build_model3d(scenario)
    tgrid = _grid(t_end, output_rate_hz)
    s0 = np.array(model.s0 if initial_state is None else initial_state, dtype=float).ravel()
    if s0.shape != (len(model.s0),):
        raise ValueError(f"initial_state must have {len(model.s0)} elements, got {s0.size}")
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 2_000_000, "print_stats": False}
    if scenario.solver.max_step is not None:
        opts["max_step_size"] = scenario.solver.max_step
    if jit:
        opts.update({"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O0"]}})
    key = (scenario, method, tgrid[-1], tgrid.size, repr(sorted(opts.items())))
    integ = _INTEGRATORS.get(key)
    if integ is None:
        integ = ca.integrator("liftoff3d", method, model.dae, 0.0, list(tgrid[1:]), opts)
        if len(_INTEGRATORS) > 16:
            _INTEGRATORS.clear()
        _INTEGRATORS[key] = integ
    success, message = True, "ok"
    t0 = time.perf_counter()
    try:
        res = integ(x0=s0)
        S = np.hstack([s0[:, None], np.array(res["xf"])]).T
    except RuntimeError as exc:
        success, message = False, f"{method} failed: {exc}"
        S = np.full((tgrid.size, s0.size), np.nan)
        S[0] = s0
    wall = time.perf_counter() - t0
    if success and not np.all(np.isfinite(S)):
        success, message = False, f"{method} returned non-finite states"
    names = model.output_names
    Y = np.full((tgrid.size, len(names)), np.nan)
    good = np.isfinite(S).all(axis=1)
    Yall = np.array(model.outputs.map(tgrid.size)(tgrid[None, :],
                                                  np.where(good[:, None], S, 0.0).T)).T
    Y[good] = Yall[good]
    log.info("simulate3d %s: %.3f s wall for %.1f s simulated (%s)", method, wall, t_end,
             message)
    return Lift3DResult(scenario=scenario, t=tgrid, states=S,
                        series={n: Y[:, i] for i, n in enumerate(names)}, method=method,
                        wall_time=wall, success=success, message=message, plan=model.plan)

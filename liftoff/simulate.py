"""Integrate a lift scenario: CVODES (default), IDAS, or scipy ``solve_ivp`` on the same RHS.

:func:`simulate` is the one call; it returns a :class:`liftoff.result.LiftResult`.
All methods integrate the CasADi function built by :func:`liftoff.model.build_model`,
so a disagreement between them is a tolerance question, not a model question.
"""

from __future__ import annotations

import logging
import time

import casadi as ca
import numpy as np

from .dynamics import OUTPUT_NAMES
from .model import build_model
from .params import LiftScenario
from .result import LiftResult

__all__ = ["simulate", "METHODS", "SCIPY_METHODS"]

log = logging.getLogger(__name__)

SCIPY_METHODS = ("Radau", "LSODA", "BDF")
METHODS = ("cvodes", "idas") + tuple(f"scipy-{m.lower()}" for m in SCIPY_METHODS)


def _grid(t_end: float, output_rate_hz: float) -> np.ndarray:
    n = int(round(t_end * output_rate_hz))
    if n < 1:
        raise ValueError(f"t_end * output_rate_hz = {t_end * output_rate_hz:g} must give at "
                         "least one output interval")
    return np.linspace(0.0, t_end, n + 1)


def simulate(scenario: LiftScenario, t_end: float | None = None, output_rate_hz: float = 1000.0,
             method: str = "cvodes", rtol: float | None = None, atol: float | None = None,
             initial_state=None, compiled: bool | None = None) -> LiftResult:
    """Simulate an off-centred lift from rest.

    Parameters
    ----------
    scenario : LiftScenario.
    t_end : float, s, > 0.  Horizon; default ``scenario.t_end``.
    output_rate_hz : float, Hz, > 0.  Output sample rate (the integrator's internal steps
        are adaptive and independent of it).  Contact changes are located between output
        samples by linear interpolation, so they are resolved to better than one sample.
    method : str.  ``"cvodes"`` (BDF, the default: one ``casadi.integrator`` call over the
        whole output grid), ``"idas"`` (the same ODE through the DAE solver), or
        ``"scipy-radau"``, ``"scipy-lsoda"``, ``"scipy-bdf"`` (``scipy.integrate.solve_ivp``
        on the same CasADi RHS and Jacobian; slower, kept as a cross-check).
    rtol, atol : float.  Override ``scenario.solver`` tolerances.
    initial_state : array_like (10,) or None.  State at t = 0 (see
        :data:`liftoff.dynamics.STATE_NAMES`); default the static balance of
        :func:`liftoff.dynamics.initial_state`.
    compiled : bool or None.  CVODES only: integrate with the model compiled to C and a
        CVODES driver of :mod:`liftoff.compiled` (3-4 x faster than CasADi's
        integrator, outputs 2-3 x faster; the same method and tolerances, another step
        sequence).  Needs a C compiler and ``CRANE_COMPILE`` not ``0``; the library is
        compiled once per scenario and machine (about 1-1.5 s, cached on disk, see
        :mod:`crane_core.ccache`).  True: compile now if not cached.  None (default):
        use it when cached; compile at the second call of the scenario in this process
        or when ``t_end`` >= :data:`COMPILE_HORIZON_S`; otherwise (a single short run)
        CasADi's integrator.  False: CasADi's integrator (sweeps).  Without a compiler
        the CasADi path is used, with a log line.

    Returns
    -------
    LiftResult
        ``success`` is False (with ``message``) if the integrator failed; the states are
        then NaN after the last output sample the integrator reached.

    Notes
    -----
    The contact law makes the model stiff (ground damping / corner mass ~ 2000 1/s,
    rigging ~ 600 1/s); explicit methods (RK45) are not offered.  If CVODES reports too
    many steps or error-test failures, tighten ``rtol`` (1e-7) or set
    ``solver.max_step`` to a few ms; if CVODES and scipy disagree, tighten both.
    """
    t_end = check_call(method, METHODS, output_rate_hz, t_end, scenario.t_end)
    t_call, c_call = time.perf_counter(), time.process_time()
    rtol = scenario.solver.rtol if rtol is None else rtol
    atol = scenario.solver.atol if atol is None else atol
    model = build_model(scenario)
    tgrid = _grid(t_end, output_rate_hz)
    s0 = initial_state_vector(model.s0, initial_state)
    success, message = True, "ok"
    t0, c0 = time.perf_counter(), time.process_time()
    cm = None
    if method in ("cvodes", "idas"):
        opts = integrator_options(scenario, rtol, atol, 1_000_000)
        if method == "cvodes":
            opts["max_order"] = 5
        cm = _compiled(model, method, compiled, t_end)
        if cm is not None:
            S = np.empty((tgrid.size, s0.size))
            S[0] = s0
            _, success, message, _ = cm.integrate(
                0.0, s0, tgrid[1:], rtol, atol, scenario.solver.max_step,
                opts["max_num_steps"], opts["max_order"], out=S[1:])
            if not success:
                message = f"{method} failed: {message}"
        else:
            integ = _integrator(scenario, method, model, tgrid, opts)
            S, success, message = run_integrator(integ, s0, tgrid.size, method)
    else:
        from scipy.integrate import solve_ivp

        f, jac = model.f, model.jac

        def fun(t, s):
            return np.asarray(f(t, s)).ravel()

        def jfun(t, s):
            return np.asarray(jac(t, s))

        name = {"scipy-radau": "Radau", "scipy-lsoda": "LSODA", "scipy-bdf": "BDF"}[method]
        max_step = scenario.solver.max_step or np.inf
        sol = solve_ivp(fun, (0.0, t_end), s0, method=name, t_eval=tgrid, rtol=rtol,
                        atol=atol, max_step=max_step, jac=jfun)
        success, message = bool(sol.success), sol.message
        S = np.full((tgrid.size, s0.size), np.nan)
        S[: sol.y.shape[1]] = sol.y.T
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    Y = cm.outputs(tgrid, S) if cm is not None else _outputs(model, tgrid, S)
    log.info("simulate %s%s: %.3f s wall for %.1f s simulated (%s)", method,
             " (compiled)" if cm is not None else "", wall, t_end, message)
    dense = None
    if method in ("cvodes", "idas"):
        dense = DenseEvaluator(model, method, {k: v for k, v in opts.items()
                                               if k != "print_stats"}, compiled=cm)
    return LiftResult(scenario=scenario, t=tgrid, states=S,
                      series={n: Y[:, i] for i, n in enumerate(OUTPUT_NAMES)},
                      method=method, wall_time=wall, success=success, message=message,
                      call_time=time.perf_counter() - t_call, dense=dense, cpu_time=cpu,
                      call_cpu_time=time.process_time() - c_call, compiled=cm is not None)


COMPILE_HORIZON_S = 300.0
"""With ``compiled=None``, a run this long (simulated s) compiles its model at once: CasADi's
integrator would take longer than compiling (about 1 s; 300 s is 1-3 s of CasADi's CVODES
on the paper case)."""

_CALLS: dict = {}


def _compiled(model, method: str, compiled: bool | None, t_end: float = 0.0):
    """The :class:`liftoff.compiled.CompiledModel` :func:`simulate` integrates with, or
    None for CasADi's integrator (IDAS, ``compiled=False``, compiling disabled or
    impossible, or ``compiled=None`` on the first short run of a model not yet cached).

    ``compiled=None``: the library if this machine's cache has it; else it is compiled at
    the second call of the model in this process, or at once when ``t_end`` reaches
    :data:`COMPILE_HORIZON_S`: a single short run (a CLI call, one scenario of a loop)
    does not pay the compile for a saving of a fraction of a second."""
    if method != "cvodes" or compiled is False:
        return None
    from .compiled import compiled_model

    build = True
    if compiled is None:
        key = id(model)
        hit = _CALLS.get(key)
        n = hit[1] + 1 if hit is not None and hit[0] is model else 1
        if len(_CALLS) > 64:
            _CALLS.clear()
        _CALLS[key] = (model, n)
        build = n >= 2 or t_end >= COMPILE_HORIZON_S
    return compiled_model(model, build=build)


def check_call(method: str, methods, output_rate_hz: float, t_end, default_t_end) -> float:
    """The checks :func:`simulate` and :func:`liftoff.spatial.simulate3d` make of their
    arguments; returns the horizon (``default_t_end`` when ``t_end`` is None)."""
    if method not in methods:
        raise ValueError(f"method = {method!r} is not one of {', '.join(methods)}")
    if not (np.isfinite(output_rate_hz) and output_rate_hz > 0):
        raise ValueError(f"output_rate_hz = {output_rate_hz!r} must be > 0")
    t_end = default_t_end if t_end is None else float(t_end)
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end!r} must be a finite number > 0")
    return t_end


def initial_state_vector(default, initial_state) -> np.ndarray:
    """The initial state as a float vector: ``default`` (the model's static balance)
    when ``initial_state`` is None; a vector of another length is refused."""
    s0 = np.array(default if initial_state is None else initial_state, dtype=float).ravel()
    if s0.shape != (len(default),):
        raise ValueError(f"initial_state must have {len(default)} elements, got {s0.size}")
    return s0


def integrator_options(scenario, rtol: float, atol: float, max_num_steps: int) -> dict:
    """CVODES / IDAS options from the tolerances and ``scenario.solver.max_step``."""
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_num_steps,
            "print_stats": False}
    if scenario.solver.max_step is not None:
        opts["max_step_size"] = scenario.solver.max_step
    return opts


_INTEGRATORS: dict = {}


def _integrator(scenario, method, model, tgrid, opts, name: str = "liftoff"):
    """CasADi integrator over ``tgrid``, cached per (scenario, method, grid, options)
    (``repr`` of the options: the JIT's are a nested dict)."""
    key = (name, scenario, method, tgrid[-1], tgrid.size, repr(sorted(opts.items())))
    integ = _INTEGRATORS.get(key)
    if integ is None:
        integ = ca.integrator(name, method, model.dae, 0.0, list(tgrid[1:]), opts)
        if len(_INTEGRATORS) > 16:
            _INTEGRATORS.clear()
        _INTEGRATORS[key] = integ
    return integ


def run_integrator(integ, s0: np.ndarray, n: int, method: str):
    """``(S, success, message)``: the states at the ``n`` grid times (rows; the first is
    ``s0``) from one call of the grid integrator ``integ``.

    The buffer interface writes the states straight into a numpy array (no DM, no
    per-element copy); rows the integrator never reached stay NaN, and a failure is
    reported as ``success`` False with the integrator's message.
    """
    S = np.full((n, s0.size), np.nan)
    S[0] = s0
    buf, run = integ.buffer()
    x0 = np.ascontiguousarray(s0)
    xf = np.full((n - 1, s0.size), np.nan)   # column-major (nx, N)
    buf.set_arg(0, memoryview(x0))
    buf.set_res(0, memoryview(xf))
    success, message = True, "ok"
    try:
        run()
    except RuntimeError as exc:
        success, message = False, f"{method} failed: {exc}"
    S[1:] = xf
    return S, success, message


_OUTPUT_MAPS: dict = {}


def _output_map(model, n: int) -> ca.Function:
    """``model.outputs`` mapped over ``n`` samples, built once per (model, n)."""
    key = (id(model), n)
    hit = _OUTPUT_MAPS.get(key)
    if hit is None or hit[0] is not model:
        if len(_OUTPUT_MAPS) > 32:
            _OUTPUT_MAPS.clear()
        hit = (model, model.outputs.map(n))
        _OUTPUT_MAPS[key] = hit
    return hit[1]


_VECTORISED: dict = {}
VECTORISE_MIN_SAMPLES = 1000
"""From this many samples on, the outputs are evaluated by :mod:`liftoff.vector_eval`
(numpy, all samples per instruction: 3 x less CPU than CasADi's map on the paper case at
1 kHz); below it (the dense evaluator's 33-point calls) CasADi's map is cheaper."""


def _vectorised(model):
    """:class:`liftoff.vector_eval.VectorisedFunction` of ``model.outputs``, or None when
    the expression uses an operation the translator does not know."""
    key = id(model)
    hit = _VECTORISED.get(key)
    if hit is None or hit[0] is not model:
        from .vector_eval import Unsupported, VectorisedFunction

        try:
            vf = VectorisedFunction(model.outputs)
        except Unsupported as exc:
            log.debug("outputs not vectorised (%s); CasADi's map is used", exc)
            vf = None
        if len(_VECTORISED) > 32:
            _VECTORISED.clear()
        hit = (model, vf)
        _VECTORISED[key] = hit
    return hit[1]


def _outputs(model, tgrid, S, vectorise: bool = True) -> np.ndarray:
    """Outputs at every sample, (n, number of outputs: ``len(OUTPUT_NAMES)`` in 2-D); NaN
    where the state is not finite.

    Long grids: the numpy translation of the output function (:func:`_vectorised`), one
    ufunc per instruction over all samples; the result is column-major, so
    ``Y[:, i]`` (one series) is contiguous.  Short grids, or an output expression the
    translator does not handle: one call of the cached mapped output function through
    its buffer interface (inputs and result are numpy arrays shared with CasADi,
    column-major (k, n) is row-major (n, k)).  Nothing is converted element by element.
    """
    good = np.isfinite(S).all(axis=1)
    Sx = np.ascontiguousarray(np.where(good[:, None], S, 0.0) if not good.all() else S,
                              dtype=float)
    tx = np.ascontiguousarray(tgrid, dtype=float)
    vf = (_vectorised(model) if vectorise and tgrid.size >= VECTORISE_MIN_SAMPLES
          else None)
    if vf is not None:
        Y = vf(tx, np.ascontiguousarray(Sx.T))
        Y[~good] = np.nan
        return Y
    Y = np.empty((tgrid.size, model.outputs.size1_out(0)))
    buf, run = _output_map(model, tgrid.size).buffer()
    buf.set_arg(0, memoryview(tx))
    buf.set_arg(1, memoryview(Sx))
    buf.set_res(0, memoryview(Y))
    run()
    Y[~good] = np.nan
    return Y


_DENSE: dict = {}


class DenseEvaluator:
    """States and outputs between two output samples, by integrating again from the first.

    ``ev(t0, s0, t1, n)`` returns ``(t, S, Y)``: ``n + 1`` equally spaced times from
    ``t0`` to ``t1``, the states there (rows) and the outputs (columns in
    :data:`liftoff.dynamics.OUTPUT_NAMES` order).  The run's own integrator, tolerances
    and model are used; the integrator is built once per (model, n) on a normalised
    time ``sigma = (t - t0) / (t1 - t0)`` in [0, 1] with ``t0`` and ``t1 - t0`` as
    parameters, so a call costs one short integration.  :class:`LiftResult` uses it to
    locate contact changes and force peaks independently of the output rate.
    """

    def __init__(self, model, method: str, opts: dict, compiled=None):
        self.model, self.method, self.opts = model, method, dict(opts)
        self.compiled = compiled

    def _integrator(self, n: int):
        key = (id(self.model), self.method, n, tuple(sorted(self.opts.items())))
        hit = _DENSE.get(key)
        if hit is None or hit[0] is not self.model:
            dae = self.model.dae
            sig = ca.SX.sym("sigma")
            p = ca.SX.sym("p", 2)                      # t0, h
            ode = p[1] * ca.substitute(dae["ode"], dae["t"], p[0] + p[1] * sig)
            grid = [k / n for k in range(1, n + 1)]
            integ = ca.integrator("liftoff_dense", self.method,
                                  {"t": sig, "x": dae["x"], "p": p, "ode": ode}, 0.0, grid,
                                  self.opts)
            if len(_DENSE) > 32:
                _DENSE.clear()
            hit = (self.model, integ)
            _DENSE[key] = hit
        return hit[1]

    def __call__(self, t0: float, s0, t1: float, n: int = 32):
        s0 = np.ascontiguousarray(s0, dtype=float)
        t = np.linspace(t0, t1, n + 1)
        cm = self.compiled
        if cm is not None:                  # the run's compiled integrator and outputs
            o = self.opts
            xf, ok, msg, _ = cm.integrate(t0, s0, t[1:], o["reltol"], o["abstol"],
                                          o.get("max_step_size"), o["max_num_steps"],
                                          o.get("max_order", 5))
            if not ok:
                log.debug("dense evaluation on [%g, %g] failed: %s", t0, t1, msg)
            S = np.vstack([s0[None, :], xf])
            return t, S, cm.outputs(t, S)
        integ = self._integrator(n)
        buf, run = integ.buffer()
        pv = np.array([t0, t1 - t0], dtype=float)
        xf = np.full((n, s0.size), np.nan)
        buf.set_arg(0, memoryview(s0))
        buf.set_arg(2, memoryview(pv))
        buf.set_res(0, memoryview(xf))
        try:
            run()
        except RuntimeError as exc:
            log.debug("dense evaluation on [%g, %g] failed: %s", t0, t1, exc)
        S = np.vstack([s0[None, :], xf])
        return t, S, _outputs(self.model, t, S)


"""Execution check: replay a motor profile on a compliant pivot with an elastic hoist cable.

The planner and the verifier assume a rigid pin at O and a rigid cable.  This module drops
both assumptions and integrates what the drives would actually do to the payload:

* **Payload**: a free rigid body in the plane, generalised coordinates ``q = (x_O, y_O, phi)``
  -- the position of its lower end O and its angle from vertical (clockwise positive, as in
  :mod:`.geometry`).  ``G = O + d e``, ``P = O + L e`` with ``e = (sin phi, cos phi)``;
  ``e' = de/dphi = (cos phi, -sin phi)``.  Lagrange's equations with ``I_O = I_G + m d^2``::

      m a_O + m d phi_dd e'          = F_ground + F_cable + (0, -m g) + m d phi_d^2 e
      m d e' . a_O + I_O phi_dd      = m g d sin(phi) + L e' . F_cable

  (the cable term is ``-T L sin(phi - theta)`` for a cable along ``(sin theta, cos theta)``,
  eq. 11 of the rigid model; the ground force acts at O and has no moment about it).
* **Ground contact at O**: :func:`crane_core.contact.normal_force` (eqs. 3-5 with the one-way
  damper of the ERRATA) on the pivot height ``y_O`` and :func:`crane_core.contact.bristle_friction`
  on the pivot's slip velocity ``x_O_dot``: true stiction below ``mu_s F_N`` (a regularised
  Coulomb law creeps under any tangential load and would report millimetres of slip for a
  profile that does not slip).  The bristle state is integrated as ``w = sigma0 z`` (the
  friction force per unit normal force, O(mu)) for a well-scaled state vector.
* **Hoist cable**: a tension-only spring-damper between P and the trolley ``(x_t(t), H)``.
  Unstretched length ``u(t) = l(t) - c`` where ``l(t)`` is the commanded hoist length and
  ``c`` the load calibration (below); stiffness ``k = EA / (u + l_extra)`` (``l_extra``: rope
  between the trolley sheave and the drum, default 0); damping ``2 zeta sqrt(k m)``;
  ``T = max(0, k s + c_d s_dot)`` while the stretch ``s = |P Q| - u`` is positive, else 0.
* **Commands**: the trolley position ``x_t(t)`` and hoist length ``l(t)`` are piecewise-quintic
  Hermite polynomials through the profile's samples (position, velocity and acceleration
  matched at both ends of every cycle), so the positions are tracked exactly, not
  integrated from accelerations.  After the last sample the drives hold still
  (``settle_time``).
* **Start**: the static equilibrium at the first sample, solved by Newton rootfinding for the
  pivot penetration, the cable stretch and the bristle state.  With ``calibrate_hoist=True``
  (default) the hoist is zeroed under load at the start pose, as an operator does after
  establishing the pivot: the payload angle is the profile's ``phi`` at the first sample
  and ``c`` is the static rope stretch there; with ``False`` the rope's unstretched length is
  ``l(t)`` itself (``c = 0``) and the solve finds the payload angle instead.
* **Integration**: one CasADi CVODES (BDF) call over the whole output grid; every physical
  parameter is an integrator parameter, so Monte Carlo draws reuse one integrator.

Near the start (phi about 5 deg, cable nearly vertical) the cable has little leverage on the
rotation: the cable-rotation mode is slow and lightly damped.  :func:`stiffness_sweep`
reports when any slack or lift happens and how it depends on the rope stiffness, with the
frequency and damping of the slowest mode of the linearised start equilibrium.

Default parameter values (:class:`ExecutionParams`, docs/execution.md):

* rope: ``EA = E_rope A`` of a 6x36 IWRC steel rope sized for a single-fall equivalent with
  a safety factor of 5 on its minimum breaking force (``MBF = 0.356 d^2 1960 N/mm^2``,
  metallic area ``0.457 d^2``, rope modulus ``E_rope = 100 GPa``), not thinner than 8 mm:
  ``EA ~ 327 m g`` (27 MN for the 8.4 t ingot, 24 mm rope).
* ground: stiffness giving 1 mm penetration under half the weight, critically damped on the
  pivot's effective mass; friction ``mu_k = 0.8 mu_s``, Stribeck velocity 0.01 m/s, bristle
  stiffness 2e4 /m (pre-slide ``mu_s / sigma0``, 30 um at mu 0.6) and damping
  ``2 sqrt(sigma0 / g)`` (critical for the mass the contact carries).
"""

from __future__ import annotations

import logging
import math
import time
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace

import numpy as np

from laydown_opt.config import LaydownTask
from laydown_opt.execution.commands import commands_of
from laydown_opt.execution.model import (
    _equilibrium,
    _integrator_for,
    _model_for,
    _pvec,
    _slowest_mode,
)
from laydown_opt.execution.params import _OUT, ExecutionParams
from laydown_opt.execution.result import ExecutionResult

log = logging.getLogger(__name__)


# ----------------------------------------------------------------- entry point
def execute_profile(profile_or_csv, task: LaydownTask | None = None, *,
                    cable_stiffness: float | None = None, params: ExecutionParams | None = None,
                    **overrides) -> ExecutionResult:
    """Execute a motor profile on the compliant-pivot, elastic-cable model.

    Parameters
    ----------
    profile_or_csv : MotorProfile, path of a ``motor_profile.csv``, ProfileData, Plan
        (sampled at 100 Hz) or :class:`Commands`.
    task : LaydownTask.  Payload, crane and friction (default ``profile.task``).
    cable_stiffness : float, N.  Rope axial rigidity EA (the stiffness is ``EA / l``);
        default a steel rope sized for the payload (:func:`rope_axial_stiffness`).
    params : ExecutionParams.  Other model parameters; keyword ``overrides`` name its fields
        (``mu_static=0.3``, ``settle_time=5`` ...).

    Returns
    -------
    ExecutionResult
        ``result.passed`` is False when the pivot slips 1 mm or more or lifts; if the
        integration fails, ``success`` is False with a ``message`` and the series up to the
        failure (never raises for a diverging execution).

    Raises
    ------
    ValueError, TypeError
        For unusable commands or parameters; RuntimeError when no static equilibrium exists
        at the first sample.
    """
    t_start = time.perf_counter()
    if task is None:
        task = getattr(profile_or_csv, "task", None)
        if task is None:
            raise ValueError("execute_profile needs the task (payload, crane) of the profile")
    c = commands_of(profile_or_csv, rate_hz=task.output.control_rate_hz)
    prm = params or ExecutionParams()
    if cable_stiffness is not None:
        overrides["cable_ea"] = cable_stiffness
    if overrides:
        prm = replace(prm, **overrides)
    rp = prm.resolved(task)
    eq = _equilibrium(c, rp, prm.calibrate_hoist)
    pvec = _pvec(rp, eq["offset"])

    dt_out = (1.0 / prm.output_rate_hz) if prm.output_rate_hz else c.dt
    if prm.output_rate_hz:
        n = int(math.ceil((c.t[-1] - c.t[0]) / dt_out - 1e-9))
        grid = c.t[0] + np.arange(n + 1) * dt_out
        grid[-1] = min(grid[-1], c.t[-1])
    else:
        grid = c.t.copy()
    n_settle = int(round(prm.settle_time / dt_out))
    if n_settle:
        grid = np.concatenate([grid, c.t[-1] + dt_out * np.arange(1, n_settle + 1)])
    opts = {"abstol": prm.atol, "reltol": prm.rtol, "max_num_steps": 2_000_000,
            "max_step_size": prm.max_step if prm.max_step else c.dt}
    integ = _integrator_for(c, grid, opts)
    success, message = True, ""
    try:
        S = np.asarray(integ(x0=eq["state"], p=pvec)["xf"])
        S = np.column_stack([eq["state"], S])
    except RuntimeError as exc:  # CVODES failure: keep what is there (nothing)
        success, message = False, f"integration failed: {str(exc).splitlines()[0][:200]}"
        S = eq["state"][:, None]
        grid = grid[:1]
    model = _model_for(c)
    ofun = model.out.map(S.shape[1])
    Y = np.asarray(ofun(S, np.tile(pvec[:, None], (1, S.shape[1])), grid[None, :]))
    if not np.all(np.isfinite(Y)):
        bad = np.flatnonzero(~np.all(np.isfinite(Y), axis=0))[0]
        success, message = False, f"non-finite state at t = {grid[bad]:.3f} s"
        Y, grid = Y[:, :bad], grid[:bad]
    o = dict(zip(_OUT, Y))
    info = {"start_sliding": eq["sliding"], "hoist_offset_m": eq["offset"],
            "equilibrium_residual": eq["residual"], "start_penetration_m": -eq["state"][1]}
    info.update(_slowest_mode(c, eq["state"], pvec))
    res = ExecutionResult(t=grid, pivot_slip=o["pivot_x"] - o["pivot_x"][0],
                          pivot_height=o["pivot_y"], phi=o["phi"], theta=o["theta"],
                          tension=o["tension"], normal=o["normal"], friction=o["friction"],
                          trolley_x=o["trolley_x"], hoist_l=o["hoist_l"], stretch=o["stretch"],
                          slip_velocity=o["slip_velocity"], energy=o["energy"],
                          t_profile_end=float(c.t[-1]),
                          params=rp, info=info, success=success, message=message,
                          label=c.label or task.name)
    res.info["wall_time_s"] = time.perf_counter() - t_start
    return res


# ----------------------------------------------------------------- sweeps
def _run_one(job) -> dict:
    """Executor task: ``(commands, task, params, overrides) -> metrics`` (module level, so it
    pickles for a ProcessPoolExecutor)."""
    c, task, prm, over = job
    try:
        r = execute_profile(c, task, params=prm, **over)
        m = r.metrics
    except (RuntimeError, ValueError) as exc:
        m = {"passed": False, "success": False, "error": str(exc)}
    m.update({f"draw_{k}": v for k, v in over.items()})
    return m


def _map(executor: Executor | None, jobs: list) -> list:
    if executor is None:
        return [_run_one(j) for j in jobs]
    return list(executor.map(_run_one, jobs))


@dataclass
class StiffnessSweep:
    """Execution metrics against the rope axial rigidity EA (``rows``: one dict per EA)."""

    rows: list[dict]
    nominal_ea: float

    def table(self) -> str:
        head = (f"{'EA/EA0':>7} {'EA MN':>8} {'mode Hz':>8} {'zeta':>6} {'slack at s':>10} "
                f"{'slack s':>8} {'T min kN':>9} {'T max kN':>9} {'lift mm':>8} {'slip mm':>8}"
                f" {'pass':>5}")
        out = [head]
        for r in self.rows:
            if not r.get("success", False):
                out.append(f"{r['cable_ea_N'] / self.nominal_ea:7.3g} {r['cable_ea_N'] / 1e6:8.3f}"
                           f"  failed: {r.get('error', r.get('message', ''))}")
                continue
            out.append(
                f"{r['cable_ea_N'] / self.nominal_ea:7.3g} {r['cable_ea_N'] / 1e6:8.3f} "
                f"{r['mode_frequency_hz']:8.3f} {r['mode_damping_ratio']:6.3f} "
                f"{_fmt_t(r['first_slack_t_s']):>10} {r['slack_time_s']:8.2f} "
                f"{r['min_tension_N'] / 1e3:9.2f} {r['peak_tension_N'] / 1e3:9.2f} "
                f"{r['lift_height_m'] * 1e3:8.3f} {r['slip_distance_m'] * 1e3:8.3f} "
                f"{'yes' if r['passed'] else 'NO':>5}")
        return "\n".join(out)


def _fmt_t(v) -> str:
    return "never" if v is None or not math.isfinite(v) else f"{v:.2f}"


def stiffness_sweep(profile_or_csv, task: LaydownTask | None = None,
                    factors=(0.1, 0.3, 1.0, 3.0, 10.0), *, executor: Executor | None = None,
                    params: ExecutionParams | None = None, **overrides) -> StiffnessSweep:
    """Execute one profile with the rope rigidity scaled by ``factors`` of the nominal EA.

    Reports, per stiffness, the slowest mode of the linearised start equilibrium (the
    cable-rotation mode near the start: frequency and damping ratio), when the cable first
    goes slack and for how long, the tension range, lift and slip.  ``executor``: any
    :class:`concurrent.futures.Executor` (default: serial).
    """
    task = task or getattr(profile_or_csv, "task", None)
    c = commands_of(profile_or_csv, rate_hz=task.output.control_rate_hz)
    prm = replace(params or ExecutionParams(), **overrides) if overrides else (
        params or ExecutionParams())
    ea0 = prm.resolved(task)["cable_ea"]
    jobs = [(c, task, prm, {"cable_ea": ea0 * float(f)}) for f in factors]
    rows = _map(executor, jobs)
    for r, j in zip(rows, jobs):
        r.setdefault("cable_ea_N", j[3]["cable_ea"])
    return StiffnessSweep(rows, ea0)


DEFAULT_SPREAD = {"mu_static": 0.2, "mass": 0.1, "com_distance": 0.1, "cable_ea": 0.5}
"""Relative half-widths of the uniform Monte Carlo distributions around the nominal values:
mu_static +-20 %, mass +-10 %, centre-of-mass distance +-10 %, rope EA +-50 %."""


@dataclass
class MonteCarloResult:
    """Monte Carlo execution risk.

    ``draws``: dict name -> (n,) sampled values (``mu_static``, ``mass``, ``com_distance``,
    ``cable_ea``); ``slip`` (m), ``lift`` (m), ``failed`` (bool: slip >= 1 mm, lift, or the
    execution could not be computed) per draw; ``fraction`` the failed share, with a 95 %
    Wilson interval ``interval``.  ``float(result)`` is the fraction.
    """

    draws: dict[str, np.ndarray]
    slip: np.ndarray
    lift: np.ndarray
    failed: np.ndarray
    seed: int
    spread: dict
    rows: list[dict] = field(repr=False, default_factory=list)

    @property
    def n(self) -> int:
        return int(self.failed.size)

    @property
    def fraction(self) -> float:
        return float(np.mean(self.failed)) if self.n else float("nan")

    def __float__(self) -> float:
        return self.fraction

    @property
    def interval(self) -> tuple[float, float]:
        n, p, z = self.n, self.fraction, 1.96
        if n == 0:
            return (float("nan"), float("nan"))
        den = 1 + z * z / n
        mid = (p + z * z / (2 * n)) / den
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
        return (max(0.0, mid - half), min(1.0, mid + half))

    def summary(self) -> str:
        lo, hi = self.interval
        sp = ", ".join(f"{k} +-{100 * v:g} %" for k, v in self.spread.items())
        return (f"{int(np.sum(self.failed))} of {self.n} draws slip >= 1 mm or lift: risk "
                f"{100 * self.fraction:.1f} % (95 % interval {100 * lo:.1f}-{100 * hi:.1f} %); "
                f"worst slip {1e3 * np.nanmax(self.slip):.3f} mm, worst lift "
                f"{1e3 * np.nanmax(self.lift):.3f} mm; uniform spreads {sp}; seed {self.seed}")


def monte_carlo(profile, task: LaydownTask | None = None, n: int = 100, seed: int = 0,
                spread: dict | None = None, executor: Executor | None = None, *,
                params: ExecutionParams | None = None, **overrides) -> MonteCarloResult:
    """Fraction of uncertain executions in which the pivot slips (>= 1 mm) or lifts.

    Parameters
    ----------
    profile : anything :func:`execute_profile` accepts.
    task : LaydownTask (default ``profile.task``).
    n : int >= 1.  Number of draws.
    seed : int.  Seed of ``numpy.random.default_rng``: the same seed gives the same draws.
    spread : dict.  Relative half-widths of uniform distributions around the nominal
        ``mu_static``, ``mass``, ``com_distance`` and ``cable_ea`` (default
        :data:`DEFAULT_SPREAD`; a missing key is held at its nominal value).
    executor : concurrent.futures.Executor or None.  Where the draws run (``executor.map``);
        default serial in this process.  A ProcessPoolExecutor builds the model once per
        worker.
    params, overrides : the nominal :class:`ExecutionParams`.

    Returns
    -------
    MonteCarloResult (``.fraction``, ``float(result)``).
    """
    if not isinstance(n, int) or n < 1:
        raise ValueError(f"n = {n!r} is invalid: must be an integer >= 1")
    spread = dict(DEFAULT_SPREAD if spread is None else spread)
    unknown = set(spread) - set(DEFAULT_SPREAD)
    if unknown:
        raise ValueError(f"spread keys {sorted(unknown)} are invalid: use "
                         f"{sorted(DEFAULT_SPREAD)}")
    for k, v in spread.items():
        if not (isinstance(v, (int, float)) and 0 <= v < 1):
            raise ValueError(f"spread[{k!r}] = {v!r} is invalid: must lie in [0, 1)")
    task = task or getattr(profile, "task", None)
    c = commands_of(profile, rate_hz=task.output.control_rate_hz)
    prm = replace(params or ExecutionParams(), **overrides) if overrides else (
        params or ExecutionParams())
    nom = prm.resolved(task)
    rng = np.random.default_rng(seed)
    draws = {}
    for k in DEFAULT_SPREAD:
        u = rng.uniform(-1.0, 1.0, n)           # always drawn: same seed, same stream
        draws[k] = nom[k] * (1.0 + spread.get(k, 0.0) * u)
    draws["com_distance"] = np.clip(draws["com_distance"], 0.05 * nom["length"],
                                    0.95 * nom["length"])
    jobs = []
    for i in range(n):
        over = {"mu_static": float(draws["mu_static"][i]), "mass": float(draws["mass"][i]),
                "com_distance": float(draws["com_distance"][i]),
                "cable_ea": float(draws["cable_ea"][i])}
        if prm.mu_kinetic is not None:     # keep the kinetic/static ratio of the nominal
            over["mu_kinetic"] = float(prm.mu_kinetic * draws["mu_static"][i] / nom["mu_static"])
        jobs.append((c, task, prm, over))
    rows = _map(executor, jobs)
    slip = np.array([r.get("slip_distance_m", np.nan) for r in rows], float)
    lift = np.array([r.get("lift_height_m", np.nan) for r in rows], float)
    failed = np.array([not r.get("passed", False) for r in rows], bool)
    return MonteCarloResult(draws, slip, lift, failed, seed, spread, rows)

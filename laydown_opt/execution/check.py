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

from laydown_opt.config import G, LaydownTask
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
"""Relative half-widths of the Monte Carlo distributions (docs/execution.md):

* ``mass`` +-10 % and ``cable_ea`` +-50 % around the nominal values in every draw (the task
  states them as single numbers);
* ``mu_static`` and ``com_distance``: the *stated* ranges of the task (``mu_static = [lo,
  hi]``, a single value is a point) are sampled uniformly in the in-range draws; the
  ``beyond`` draws widen them by these fractions (``[lo (1 - 0.2), hi (1 + 0.2)]``) and are
  reported separately (they test what the plan was not made for)."""

ROPE_RANGES = {"cable_damping_ratio": (0.005, 0.03), "rope_extra": (0.0, 20.0)}
"""Rope uncertainty sampled in every draw: the rope damping ratio log-uniform over
0.005-0.03 (what wire ropes show) and the extra rope (drum, reeving, m) uniform over
0-20 m, added to ``crane.rope_extra``."""


def clopper_pearson_upper(k: int, n: int, confidence: float = 0.95) -> float:
    """One-sided upper Clopper-Pearson bound of a binomial probability after ``k`` failures
    in ``n`` draws (exact: ``1 - (1 - confidence)^(1/n)`` for ``k = 0``: 13.9 % for 20 draws,
    2.95 % for 100, at 95 %)."""
    from scipy.stats import beta

    if n <= 0:
        return 1.0
    if k >= n:
        return 1.0
    return float(beta.ppf(confidence, k + 1, n - k))


@dataclass
class MonteCarloResult:
    """Monte Carlo execution risk.

    ``draws``: dict name -> sampled values (``mu_static``, ``mass``, ``com_distance``,
    ``cable_ea``, ``cable_damping_ratio``, ``rope_extra``), one per draw; the first ``n``
    draws sample the task's stated ranges (``in_range`` True), the rest the widened
    ``beyond`` ranges.  ``slip`` (m), ``lift`` (m), ``failed`` (bool: slip or lift or slack
    beyond ``limits``, or the execution could not be computed) and ``mode`` (``"static"``: the
    rigid model already fails at the drawn payload and friction, a static-friction failure;
    ``"dynamic"``: the rigid model holds and the compliant execution fails, a rope-dynamics
    failure; ``""``: passed) per draw.  ``fraction`` is the failed share of the in-range
    draws with a 95 % Wilson interval ``interval`` and a one-sided Clopper-Pearson
    ``upper_bound(confidence)``.  ``float(result)`` is the fraction.
    """

    draws: dict[str, np.ndarray]
    slip: np.ndarray
    lift: np.ndarray
    failed: np.ndarray
    seed: int
    spread: dict
    rows: list[dict] = field(repr=False, default_factory=list)
    in_range: np.ndarray | None = None
    mode: np.ndarray | None = None
    limits: dict = field(default_factory=dict)
    ranges: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.in_range is None:
            self.in_range = np.ones(self.failed.size, bool)
        if self.mode is None:
            self.mode = np.where(self.failed, "dynamic", "")

    @property
    def success(self) -> bool:
        """Every draw could be computed (the risk figure is meaningful)."""
        return bool(all(r.get("success", False) for r in self.rows)) if self.rows else False

    @property
    def n(self) -> int:
        """Number of in-range draws."""
        return int(np.sum(self.in_range))

    @property
    def n_beyond(self) -> int:
        return int(self.failed.size - self.n)

    @property
    def n_failed(self) -> int:
        return int(np.sum(self.failed & self.in_range))

    def count(self, mode: str, beyond: bool = False) -> int:
        """Failed draws of ``mode`` (``"static"``/``"dynamic"``) in-range or beyond."""
        sel = ~self.in_range if beyond else self.in_range
        return int(np.sum(self.failed & sel & (self.mode == mode)))

    @property
    def fraction(self) -> float:
        return float(self.n_failed / self.n) if self.n else float("nan")

    @property
    def beyond_fraction(self) -> float:
        nb = self.n_beyond
        return float(np.sum(self.failed & ~self.in_range) / nb) if nb else float("nan")

    def __float__(self) -> float:
        return self.fraction

    def upper_bound(self, confidence: float = 0.95, mode: str | None = None) -> float:
        """One-sided Clopper-Pearson upper bound of the in-range risk (of ``mode`` only)."""
        k = self.n_failed if mode is None else self.count(mode)
        return clopper_pearson_upper(k, self.n, confidence)

    @property
    def interval(self) -> tuple[float, float]:
        n, p, z = self.n, self.fraction, 1.96
        if n == 0:
            return (float("nan"), float("nan"))
        den = 1 + z * z / n
        mid = (p + z * z / (2 * n)) / den
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
        return (max(0.0, mid - half), min(1.0, mid + half))

    def lowest_failing_mu(self, mode: str = "static") -> float:
        """Smallest drawn mu_static among failed draws of ``mode`` (NaN if none)."""
        sel = self.failed & (self.mode == mode)
        return float(np.min(self.draws["mu_static"][sel])) if np.any(sel) else float("nan")

    def summary(self, confidence: float = 0.95) -> str:
        ub = self.upper_bound(confidence)
        rng = "; ".join(f"{k} {v}" for k, v in self.ranges.items())
        txt = (f"{self.n_failed} of {self.n} draws over the stated ranges fail "
               f"({self.count('static')} static-friction, {self.count('dynamic')} dynamic): "
               f"risk {100 * self.fraction:.1f} %, upper bound {100 * ub:.1f} % at "
               f"{100 * confidence:g} % confidence (Clopper-Pearson); worst slip "
               f"{1e3 * np.nanmax(self.slip[self.in_range]):.3f} mm")
        if self.n_beyond:
            nb = int(np.sum(self.failed & ~self.in_range))
            txt += (f". Beyond the stated ranges (spread {', '.join(f'{k} +-{100 * v:g} %' for k, v in self.spread.items())}): "  # noqa: E501
                    f"{nb} of {self.n_beyond} fail ({self.count('static', True)} static, "
                    f"{self.count('dynamic', True)} dynamic)")
        if rng:
            txt += f". Sampled: {rng}"
        return txt + f"; seed {self.seed}"


def _rigid_fails(c, task, mu, mass, com) -> bool:
    """True when the rigid model (eqs. 11-16, no margins) already slips, lifts or slackens
    along the commands for this payload and friction: a static failure."""
    from laydown_opt.execution.params import _payload
    from laydown_opt.verify import evaluate_motion

    p = _payload(task.payload, mass, com)
    ev = evaluate_motion(p, task.crane.trolley_height, c.x, c.x_dot, c.x_ddot, c.l, c.l_dot,
                         c.l_ddot)
    T, Fi, Fj = (np.asarray(ev[k], float).ravel() for k in ("T", "F_i", "F_j"))
    with np.errstate(invalid="ignore"):
        bad = (np.abs(Fi) > mu * Fj) | (Fj < 0) | (T < 0)
    return bool(np.any(bad[np.isfinite(T)]))


def _draw_failed(r: dict, limits: dict, mg: float) -> bool:
    if not r.get("success", False) or "slip_distance_m" not in r:
        return True
    if r["slip_distance_m"] >= limits.get("slip_limit", 1e-3):
        return True
    if r["lift_height_m"] > limits.get("lift_limit", 1e-6):
        return True
    mt = limits.get("min_tension_fraction")
    return mt is not None and r["min_tension_N"] <= mt * mg


def monte_carlo(profile, task: LaydownTask | None = None, n: int = 100, seed: int = 0,
                spread: dict | None = None, executor: Executor | None = None, *,
                params: ExecutionParams | None = None, beyond: int = 0,
                limits: dict | None = None, rope_ranges: dict | None = None,
                **overrides) -> MonteCarloResult:
    """Risk that the pivot slips, lifts (or the cable goes slack) under uncertainty.

    Parameters
    ----------
    profile : anything :func:`execute_profile` accepts.
    task : LaydownTask (default ``profile.task``).
    n : int >= 1.  Draws over the task's stated ranges (the risk of the plan as specified).
    seed : int.  Seed of ``numpy.random.default_rng``: the same seed gives the same draws.
    spread : dict.  Relative half-widths (default :data:`DEFAULT_SPREAD`; a missing key is
        0): ``mass`` and ``cable_ea`` around the nominal in every draw; ``mu_static`` and
        ``com_distance`` widen the stated ranges for the ``beyond`` draws.
    executor : concurrent.futures.Executor or None.  Where the draws run (``executor.map``);
        default serial in this process.
    params, overrides : the nominal :class:`ExecutionParams`.
    beyond : int >= 0.  Extra draws over the widened ranges, reported separately.
    limits : dict with ``slip_limit`` (m), ``lift_limit`` (m) and optionally
        ``min_tension_fraction`` (of m g): what counts as a failed draw (default: slip
        >= 1 mm or lift).
    rope_ranges : dict (default :data:`ROPE_RANGES`): ``cable_damping_ratio`` (lo, hi),
        sampled log-uniformly, and ``rope_extra`` (lo, hi) m, uniformly.

    Returns
    -------
    MonteCarloResult (``.fraction``, ``.upper_bound()``, static/dynamic counts).
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n = {n!r} is invalid: must be an integer >= 1")
    if isinstance(beyond, bool) or not isinstance(beyond, int) or beyond < 0:
        raise ValueError(f"beyond = {beyond!r} is invalid: must be an integer >= 0")
    spread = dict(DEFAULT_SPREAD if spread is None else spread)
    unknown = set(spread) - set(DEFAULT_SPREAD)
    if unknown:
        raise ValueError(f"spread keys {sorted(unknown)} are invalid: use "
                         f"{sorted(DEFAULT_SPREAD)}")
    for k, v in spread.items():
        if not (isinstance(v, (int, float)) and 0 <= v < 1):
            raise ValueError(f"spread[{k!r}] = {v!r} is invalid: must lie in [0, 1)")
    rr = dict(ROPE_RANGES if rope_ranges is None else rope_ranges)
    for k, v in rr.items():
        if k not in ROPE_RANGES or len(v) != 2 or not (0 <= v[0] <= v[1]):
            raise ValueError(f"rope_ranges[{k!r}] = {v!r} is invalid: (lo, hi), 0 <= lo <= hi")
    limits = dict(limits or {})
    task = task or getattr(profile, "task", None)
    c = commands_of(profile, rate_hz=task.output.control_rate_hz)
    prm = replace(params or ExecutionParams(), **overrides) if overrides else (
        params or ExecutionParams())
    nom = prm.resolved(task)
    pay = task.payload
    mu_lo, mu_hi = pay.mu_static_range or (pay.mu_static, pay.mu_static)
    c_lo, c_hi = pay.com_distance_range or (pay.com_distance, pay.com_distance)
    m_all = n + beyond
    inr = np.arange(m_all) < n
    rng = np.random.default_rng(seed)
    u = {k: rng.uniform(0.0, 1.0, m_all) for k in ("mu_static", "mass", "com_distance",
                                                   "cable_ea", "cable_damping_ratio",
                                                   "rope_extra")}  # fixed stream order
    smu, scom = spread.get("mu_static", 0.0), spread.get("com_distance", 0.0)
    lo = np.where(inr, mu_lo, mu_lo * (1 - smu))
    hi = np.where(inr, mu_hi, mu_hi * (1 + smu))
    draws = {"mu_static": lo + (hi - lo) * u["mu_static"]}
    lo = np.where(inr, c_lo, c_lo * (1 - scom))
    hi = np.where(inr, c_hi, c_hi * (1 + scom))
    draws["com_distance"] = np.clip(lo + (hi - lo) * u["com_distance"], 0.05 * nom["length"],
                                    0.95 * nom["length"])
    for k in ("mass", "cable_ea"):
        draws[k] = nom[k] * (1.0 + spread.get(k, 0.0) * (2 * u[k] - 1))
    zlo, zhi = rr.get("cable_damping_ratio", (nom["cable_damping_ratio"],) * 2)
    draws["cable_damping_ratio"] = (zlo * (zhi / zlo) ** u["cable_damping_ratio"]
                                    if zlo > 0 else zlo + (zhi - zlo) * u["cable_damping_ratio"])
    elo, ehi = rr.get("rope_extra", (0.0, 0.0))
    draws["rope_extra"] = prm.rope_extra + elo + (ehi - elo) * u["rope_extra"]
    jobs = []
    for i in range(m_all):
        over = {k: float(draws[k][i]) for k in draws}
        if prm.mu_kinetic is not None:     # keep the kinetic/static ratio of the nominal
            over["mu_kinetic"] = float(prm.mu_kinetic * draws["mu_static"][i] / nom["mu_static"])
        jobs.append((c, task, prm, over))
    rows = _map(executor, jobs)
    slip = np.array([r.get("slip_distance_m", np.nan) for r in rows], float)
    lift = np.array([r.get("lift_height_m", np.nan) for r in rows], float)
    failed = np.array([_draw_failed(r, limits, draws["mass"][i] * G)
                       for i, r in enumerate(rows)], bool)
    mode = np.array(["" for _ in rows], dtype=object)
    for i in np.flatnonzero(failed):
        mode[i] = ("static" if _rigid_fails(c, task, draws["mu_static"][i], draws["mass"][i],
                                            draws["com_distance"][i]) else "dynamic")
    ranges = {"mu_static": (mu_lo, mu_hi), "com_distance_m": (c_lo, c_hi),
              "mass": f"+-{100 * spread.get('mass', 0):g} %",
              "cable_ea": f"+-{100 * spread.get('cable_ea', 0):g} %",
              "cable_damping_ratio": tuple(rr.get("cable_damping_ratio", ())),
              "rope_extra_m": tuple(rr.get("rope_extra", ()))}
    return MonteCarloResult(draws, slip, lift, failed, seed, spread, rows, inr, mode.astype(str),
                            limits, ranges)

"""Time-optimal lay-down planner: a direct-collocation NLP solved by Ipopt via CasADi.

Formulation (docs/planner.md gives the full derivation)
-------------------------------------------------------
* **States and control.**  Trolley position ``x`` and cable length ``l`` with their
  first two derivatives are states; the jerks are the controls, piecewise constant on
  N intervals of equal length ``h = T_f / N``.  A chain of integrators driven by a
  constant jerk has an exact cubic solution, so the collocation equations of any
  scheme of degree >= 3 are satisfied exactly by the cubic: the NLP imposes the exact
  transition ``s_{k+1} = Phi(h) s_k + Gamma(h) u_k`` and evaluates the path
  constraints at the ``degree`` collocation points of each interval (Radau or
  Legendre) on that same cubic.  The optimum is therefore already jerk-limited and
  can be followed by ruckig exactly.
* **phi and theta eliminated** with the closed-form stable-branch inverse kinematics
  (:func:`geometry.angles_from_config_sym`), their rates and accelerations from the
  differentiated closure (eq. 8), the forces from eqs. (11)-(13)
  (:func:`dynamics.forces_sym`).  The planner therefore uses the full dynamics:
  phi_dot and phi_ddot count.
* **Scaling.**  Lengths in units of L, forces in units of m g, each motor state in
  units of its own limit (so every motor bound is [-1, 1]), and the final time as
  ``T_f = sigma * T_ref`` with ``T_ref`` the duration of the initial guess.  One set
  of Ipopt options serves a 500 kg beam and a 20 t ingot.
* **Parameters.**  Every payload, crane, limit and margin value enters as an NLP
  parameter: :class:`LaydownProblem` builds the NLP once per structure (N, degree,
  scheme, number of robust scenarios, objective) and re-solves for new values,
  warm-started from the previous solution.
* **Constraints** at every collocation point (and the start node), for every payload
  scenario (corners of the mu / com_distance ranges): no slip in two smooth halves
  ``util mu F_j -+ F_i >= 0``, ``F_j >= f_j,min``, ``T >= T_min``, ``|theta| <= side pull``,
  ``phi - theta >= theta_margin``, the law-of-cosines argument inside (-1, 1)
  (reachability), and the motor velocity limits also at collocation points (the velocity
  is quadratic within an interval).  ``phi`` is not bounded at exactly its final value
  (degenerate constraints made Ipopt fail in trials) but at ``phi_end + 0.25 deg``.
* **Boundary conditions.**  Start at rest at ``(phi_start, theta_start)``; end at rest
  with ``phi = phi_end`` and the cable angle free.
* **Objectives.**  ``"time"``: ``sigma`` plus a small jerk-energy term that makes the
  optimum unique when the hoist alone fixes the time; ``"smooth"``: time plus a
  user-weighted jerk energy; ``"max_margin"``: at a given duration, maximise the
  smallest force margin (in m g).
* **Dense check.**  After each solve the exact piecewise-cubic motion is evaluated at
  ``dense_per_interval`` points per interval with :func:`dynamics.evaluate`; if a
  margin is violated between collocation points, that family is tightened by the
  violation (an offset parameter, no rebuild) and the NLP re-solved, up to
  ``max_dense_rounds`` rounds.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from crane_core.signals import interruptible
from laydown_opt.config import G, LaydownTask
from laydown_opt.model.constraints import (FAMILIES, TOUCHDOWN_BAND, constraint_margins,
                                           limit_margins)
from laydown_opt.model.dynamics import evaluate, forces_sym
from laydown_opt.model.loads import design_rope_ea, tension_rate
from laydown_opt.model.geometry import (
    angle_accelerations_sym,
    angle_rates_sym,
    angles_from_config,
    angles_from_config_sym,
    config_from_angles_sym,
    reachable,
)
from laydown_opt.planner.dense import _dense_violations, evaluate_or_none
from laydown_opt.planner.guess import initial_guess, lower_bound, precheck
from laydown_opt.planner.options import (
    ELASTIC_WEIGHT,
    MAX_REFINED_INTERVALS,
    MOTOR_BACKOFF,
    MU_STRATEGY,
    PHI_OVERSHOOT,
    REFINE_THRESHOLD,
    SolverOptions,
)
from laydown_opt.planner.plan import Plan, PlanStatus, cubic_state

log = logging.getLogger(__name__)

# Warm-start policy (solve time only; kept out of options.py, which keys the compiled cache)
WARM_ITER_FRACTION = 0.6
"""A warm re-solve may take at most this fraction of the iterations of the problem's last
cold solve (at least :data:`WARM_MIN_ITER`); past that cap it is abandoned for a cold solve
(``Plan.fallback_reason``), so that a warm start costs at most this much more than cold."""

WARM_MIN_ITER = 12
"""Smallest iteration cap of a warm re-solve."""

WARM_GEOMETRY_TOL = 1e-3
"""Largest relative change of a length of the geometry (payload length, centre-of-mass
distance, crane height) for which a warm re-solve is tried.  Measured (ingot, N = 40): after
a crane-height change of only +0.5 % the warm Ipopt re-solve had not converged after 240
iterations and FATROP's failed at once, where a cold solve needs 46-59: the path moves as a
whole, so the re-solve goes cold (docs/planner.md, "Warm starts")."""

WARM_ANGLE_TOL = math.radians(0.1)
"""Largest change of phi_start, phi_end or theta_start (rad) for a warm re-solve (the same
reason: the end point moves the whole path)."""


# ============================================================ the NLP
def _colloc_points(degree: int, scheme: str) -> np.ndarray:
    return np.asarray(ca.collocation_points(degree, scheme), float)


# parameter vector layout (one flat vector; scenario block repeated n_scen times)
_P_GLOBAL = ["h_over_L", "g_over_L", "side_pull", "theta_margin", "fj_min", "t_min",
             "vx", "ax", "jx", "vl", "al", "jl", "phi_start", "theta_start", "phi_end",
             "T_ref", "w_smooth", "T_fixed", "off_slip", "off_pivot", "off_tension",
             "off_side_pull", "off_stable"]
_P_SCEN = ["mu_eff", "rho", "kappa"]


def _param_values(task: LaydownTask, T_ref: float, offsets: dict, w_smooth: float,
                  T_fixed: float) -> np.ndarray:
    L = task.payload.length
    lim, mg, ld = task.limits, task.margins, task.laydown
    vals = {
        "h_over_L": task.crane.trolley_height / L, "g_over_L": G / L,
        "side_pull": lim.side_pull, "theta_margin": ld.theta_margin,
        "fj_min": mg.min_pivot_force_fraction, "t_min": mg.min_tension_fraction,
        "vx": lim.trolley.max_velocity / L, "ax": lim.trolley.max_acceleration / L,
        "jx": lim.trolley.max_jerk / L, "vl": lim.hoist.max_velocity / L,
        "al": lim.hoist.max_acceleration / L, "jl": lim.hoist.max_jerk / L,
        "phi_start": ld.phi_start, "theta_start": ld.theta_start, "phi_end": ld.phi_end,
        "T_ref": T_ref, "w_smooth": w_smooth, "T_fixed": T_fixed,
    }
    for f in FAMILIES:
        vals[f"off_{f}"] = offsets.get(f, 0.0)
    p = [vals[k] for k in _P_GLOBAL]
    for sc in task.payload.scenarios():
        p += [mg.friction_utilisation * sc.mu_static, sc.com_distance / L,
              sc.inertia_about_pivot / (sc.mass * L**2)]
    return np.asarray(p, float)


def _stage_params(task: LaydownTask, T_ref: float, offsets: dict, w_smooth: float,
                  T_fixed: float, N: int, backoff: float) -> np.ndarray:
    from laydown_opt.planner.stages import P_GLOBAL

    L = task.payload.length
    lim, mg, ld, c = task.limits, task.margins, task.laydown, task.crane
    vals = {
        "h_over_L": c.trolley_height / L, "g_over_L": G / L,
        "side_pull": lim.side_pull, "theta_margin": ld.theta_margin,
        "fj_min": mg.min_pivot_force_fraction, "t_min": mg.min_tension_fraction,
        "vx": lim.trolley.max_velocity / L, "ax": lim.trolley.max_acceleration / L,
        "jx": lim.trolley.max_jerk / L, "vl": lim.hoist.max_velocity / L,
        "al": lim.hoist.max_acceleration / L, "jl": lim.hoist.max_jerk / L,
        "phi_start": ld.phi_start, "theta_start": ld.theta_start, "phi_end": ld.phi_end,
        "T_ref": T_ref, "w_smooth": w_smooth, "T_fixed": T_fixed, "inv_N": 1.0 / N,
        "tr_delta": mg.tension_rate_delta,
        "ea_mL": design_rope_ea(task) / (task.payload.mass * L),
        "falls": float(c.rope_falls), "extra_L": c.rope_extra / L, "backoff": backoff,
        # touch-down family (rows only in a problem built with touchdown=True)
        "length": L, "td_speed": ld.touchdown_speed_max or 0.0, "td_band": TOUCHDOWN_BAND,
    }
    for f in list(FAMILIES) + ["stop"]:
        vals[f"off_{f}"] = offsets.get(f, 0.0)
    p = [vals[k] for k in P_GLOBAL]
    for sc in task.payload.scenarios():
        p += [mg.friction_utilisation * sc.mu_static, sc.com_distance / L,
              sc.inertia_about_pivot / (sc.mass * L**2)]
    return np.asarray(p, float)


@dataclass
class _Built:
    solver: ca.Function | None
    n_x: int
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    g_names: list
    unpack: ca.Function
    n_scen: int
    objective: str
    build_time: float
    nlp: dict | None = None
    vel_rows: dict | None = None
    side_pull_rows: np.ndarray | None = None
    i_sigma: int = 0
    warm_solver: ca.Function | None = None
    layout: object = None
    fns: dict | None = None
    how: str = "mx"
    nlps: dict | None = None
    solvers: dict | None = None


class LaydownProblem:
    """The lay-down NLP, built once per structure and re-solved for new parameter values.

    Parameters
    ----------
    options : SolverOptions
    n_scenarios : int.  Number of payload scenarios (corners of the robust ranges) the
        constraints are imposed for; a task must have exactly this many.
    objective : ``"time"`` (default), ``"smooth"`` or ``"max_margin"``.
    touchdown : bool.  Build the touch-down rows (``laydown.touchdown_speed_max``); a task
        with that key needs a problem built with ``touchdown=True`` (:func:`plan_laydown`
        chooses).  Trolley travel and drum limits are state bounds and need nothing here.

    Examples
    --------
    >>> prob = LaydownProblem(SolverOptions(n_intervals=100))       # doctest: +SKIP
    >>> plan = prob.solve(task)                                     # doctest: +SKIP
    >>> plan2 = prob.solve(task2, warm_start=plan)  # new values, no rebuild  # doctest: +SKIP

    Notes
    -----
    If a solve fails: more intervals help when the dense check keeps failing; a guess
    duration closer to the optimum helps Ipopt (``T_ref``); a looser ``tol`` helps on
    very stiff friction cases; ``linear_solver="ma27"`` is faster where HSL is installed.
    """

    def __init__(self, options: SolverOptions | None = None, n_scenarios: int = 1,
                 objective: str = "time", elastic: bool = False, touchdown: bool = False):
        if objective not in ("time", "smooth", "max_margin"):
            raise ValueError(f"objective = {objective!r} is invalid: must be 'time', "
                             "'smooth' or 'max_margin'")
        self.options = options or SolverOptions()
        self.n_scenarios = int(n_scenarios)
        self.objective = objective
        self.elastic = bool(elastic)
        self.touchdown = bool(touchdown)
        self._stages = (self.options.angles == "eliminate"
                        and self.options.transcription == "stages")
        if self.touchdown and not self._stages:
            from crane_core.config import ConfigError

            raise ConfigError("solver.transcription", self.options.transcription,
                              "the touch-down family (laydown.touchdown_speed_max) needs "
                              "solver.transcription = 'stages' and solver.angles = "
                              "'eliminate'")
        self._built = self._build_stages() if self._stages else self._build()
        self._last = None  # (x_opt, lam_x, lam_g) for warm starts
        self._cold_iter: int | None = None  # iterations of the last cold solve (all rounds)
        self._precheck_cache: dict = {}

    # ------------------------------------------------------------------ build
    def _build(self) -> _Built:
        t0 = time.perf_counter()
        o = self.options
        N, d, ns = o.n_intervals, o.degree, self.n_scenarios
        taus = _colloc_points(d, o.scheme)
        n_p = len(_P_GLOBAL) + len(_P_SCEN) * ns
        P = ca.SX.sym("p", n_p)
        pg = {k: P[i] for i, k in enumerate(_P_GLOBAL)}
        scen = [{k: P[len(_P_GLOBAL) + len(_P_SCEN) * s + j] for j, k in enumerate(_P_SCEN)}
                for s in range(ns)]
        h_L = pg["h_over_L"]
        scale = ca.vertcat(1.0, pg["vx"], pg["ax"], 1.0, pg["vl"], pg["al"])
        jscale = ca.vertcat(pg["jx"], pg["jl"])

        # ---- constraint values at one point, from the scaled state (SX)
        zs = ca.SX.sym("zs", 6)  # [x/L, xd/vx, xdd/ax, l/L, ld/vl, ldd/al]
        ang = ca.SX.sym("ang", 2)  # (phi, theta) when they are NLP variables
        st = zs * scale
        xn, xd, xdd, ln, ld, ldd = (st[i] for i in range(6))
        as_vars = o.angles == "variables"
        if as_vars:
            # phi, theta are variables tied to (x, l) by the closure equations (8)
            phi, theta = ang[0], ang[1]
            x_c, l_c = config_from_angles_sym(phi, theta, 1.0, h_L)
            first = [(xn - x_c), (ln - l_c)]
            first_bounds = [(0.0, 0.0), (0.0, 0.0)]
        else:
            phi, theta = angles_from_config_sym(xn, ln, 1.0, h_L, clip_margin=1e-7)
            D = ca.sqrt(xn**2 + h_L**2)
            first = [(1.0 + D**2 - ln**2) / (2 * D)]  # law-of-cosines argument: reachability
            first_bounds = [(-1 + 1e-9, 1 - 1e-9)]
        phid, thetad = angle_rates_sym(phi, theta, ln, xd, ld, 1.0)
        phidd, _ = angle_accelerations_sym(phi, theta, phid, thetad, ln, ld, xdd, ldd, 1.0)
        gl = pg["g_over_L"]
        bo = float(o.backoff)
        sp_eff = pg["side_pull"] * (1 - bo) - pg["off_side_pull"]
        # rows 0-3: reachability, phi overshoot, scaled motor velocities (not families)
        rows = first + [phi - pg["phi_end"] - PHI_OVERSHOOT, zs[1], zs[4]]
        # then the constraint families as margins >= 0
        margin_rows = [sp_eff - theta, sp_eff + theta,
                       phi - theta - pg["theta_margin"] - pg["off_stable"] - bo]
        fam_rows = ["side_pull", "side_pull", "stable"]
        for sc in scen:
            T, Fi, Fj = forces_sym(phi, phid, phidd, theta, 1.0, 1.0, sc["rho"], sc["kappa"], gl)
            T, Fi, Fj = T / gl, Fi / gl, Fj / gl  # units of m g
            # slip back-off relative to mu (a fraction bo of the normal force's capacity)
            margin_rows += [sc["mu_eff"] * (Fj - bo) - Fi - pg["off_slip"],
                            sc["mu_eff"] * (Fj - bo) + Fi - pg["off_slip"],
                            Fj - pg["fj_min"] - pg["off_pivot"] - bo,
                            T - pg["t_min"] - pg["off_tension"] - bo]
            fam_rows += ["slip", "slip", "pivot", "tension"]
        rows += margin_rows
        n_first = len(first)
        n_fixed = n_first + 3
        n_row = len(rows)
        fpt = ca.Function("pt", [zs, ang, P], [ca.cse(ca.vertcat(*rows))])
        log.debug("per-point constraint function: %d instructions", fpt.n_instructions())

        # ---- one interval: exact cubic transition and the collocation-point states
        zk, uk, hh = ca.SX.sym("zk", 6), ca.SX.sym("uk", 2), ca.SX.sym("h")
        sk, jk = zk * scale, uk * jscale

        def cubic(dt):
            out = []
            for a, j in ((0, jk[0]), (3, jk[1])):
                p0, v0, a0 = sk[a], sk[a + 1], sk[a + 2]
                out += [p0 + v0 * dt + a0 * dt**2 / 2 + j * dt**3 / 6,
                        v0 + a0 * dt + j * dt**2 / 2, a0 + j * dt]
            return ca.vertcat(*out) / scale

        pts = ca.horzcat(*[cubic(tj * hh) for tj in taus])
        angk = ca.SX.sym("angk", 2, d)
        g_pts = ca.horzcat(*[fpt(pts[:, j], angk[:, j], P) for j in range(d)])
        fint = ca.Function("interval", [zk, uk, hh, angk, P],
                           [ca.cse(cubic(hh)), ca.cse(g_pts)])

        # ---- NLP in MX over mapped SX functions: cheap to build, fast to evaluate
        Xs = ca.MX.sym("X", 6, N + 1)
        Us = ca.MX.sym("U", 2, N)
        sigma = ca.MX.sym("sigma")
        zvar = ca.MX.sym("z")
        Pm = ca.MX.sym("p", n_p)
        ipg = {k: Pm[i] for i, k in enumerate(_P_GLOBAL)}
        Tf = ipg["T_fixed"] if self.objective == "max_margin" else sigma * ipg["T_ref"]
        h = Tf / N
        A = ca.MX.sym("A", 2, 1 + N * d) if as_vars else ca.MX.zeros(2, 1 + N * d)
        A_int = ca.reshape(A[:, 1:], 2 * d, N)  # column k: the d points of interval k
        S_next, G_int = fint.map(N)(Xs[:, :N], Us, h, ca.reshape(A_int, 2, d * N), Pm)
        G0 = fpt(Xs[:, 0], A[:, 0], Pm)
        G_all = ca.horzcat(G0, G_int)  # n_row x (1 + N d)
        npts = 1 + N * d

        g, lbg, ubg, gnames = [], [], [], []

        def add(expr, lo, hi, names):
            n = expr.numel()
            g.append(ca.vec(expr))
            lbg.extend(np.broadcast_to(np.asarray(lo, float), n))
            ubg.extend(np.broadcast_to(np.asarray(hi, float), n))
            gnames.extend([names] * n if isinstance(names, str) else names)

        add(Xs[:, 1:] - S_next, 0.0, 0.0, "dynamics")
        for r, (lo, hi) in enumerate(first_bounds):  # reachability, or the closure (8)
            add(G_all[r, :], lo, hi, "closure" if as_vars else "reach")
        add(G_all[n_first, :npts - 1], -np.inf, 0.0, "phi_max")
        i_vel = len(lbg)
        add(G_all[n_first + 1:n_first + 3, :], -1.0, 1.0,
            ["trolley_velocity", "hoist_velocity"] * npts)
        FM = G_all[n_fixed:, :]
        n_fam = n_row - n_fixed
        fam_names = [fam_rows[r] for _ in range(npts) for r in range(n_fam)]
        slack = ca.MX.sym("slack", len(FAMILIES)) if self.elastic else None
        if self.objective == "max_margin":
            # maximise the smallest force margin (units of m g); angles stay hard
            zrow = ca.DM([1.0 if f in ("slip", "pivot", "tension") else 0.0 for f in fam_rows])
            FM = FM - ca.repmat(zrow, 1, npts) * zvar
        if self.elastic:
            srow = ca.vertcat(*[slack[FAMILIES.index(f)] for f in fam_rows])
            FM = FM + ca.repmat(srow, 1, npts)
        add(FM, 0.0, np.inf, fam_names)
        # boundary conditions: start at rest at (phi_start, theta_start), end at rest at phi_end
        ps, ts = ipg["phi_start"], ipg["theta_start"]
        l0 = (ipg["h_over_L"] - ca.cos(ps)) / ca.cos(ts)
        x0 = ca.sin(ps) + l0 * ca.sin(ts)
        add(ca.vertcat(Xs[0, 0] - x0, Xs[3, 0] - l0), 0.0, 0.0, "start")
        add(Xs[[1, 2, 4, 5], 0], 0.0, 0.0, "start_rest")
        phiN, _ = angles_from_config_sym(Xs[0, N], Xs[3, N], 1.0, ipg["h_over_L"])
        add(phiN - ipg["phi_end"], 0.0, 0.0, "end")
        add(Xs[[1, 2, 4, 5], N], 0.0, 0.0, "end_rest")

        jerk_energy = ca.sumsqr(Us) / N
        if self.objective == "max_margin":
            J = -zvar + ipg["w_smooth"] * jerk_energy
        elif self.objective == "smooth":  # (T_f + w int |u|^2 dt) / T_ref (docs/planner.md)
            J = sigma + ipg["w_smooth"] * sigma * jerk_energy
        else:
            J = sigma + ipg["w_smooth"] * jerk_energy
        extra = []
        if self.elastic:
            J = J + ELASTIC_WEIGHT * ca.sum1(slack)
            extra = [slack]
        if as_vars:
            extra = extra + [ca.vec(A)]
        V = ca.vertcat(ca.vec(Xs), ca.vec(Us), sigma, zvar, *extra)
        nV = V.numel()
        lbx = np.full(nV, -np.inf)
        ubx = np.full(nV, np.inf)
        idx = np.arange(6 * (N + 1)).reshape(N + 1, 6)
        mb = 1.0 - MOTOR_BACKOFF
        for r in (1, 2, 4, 5):  # motor velocities and accelerations, scaled to [-1, 1]
            lbx[idx[:, r]], ubx[idx[:, r]] = -mb, mb
        lbx[idx[:, 3]] = 1e-3  # cable length stays positive (units of L)
        ju = 6 * (N + 1) + np.arange(2 * N)
        lbx[ju], ubx[ju] = -mb, mb  # jerks
        i_sig = 6 * (N + 1) + 2 * N
        lbx[i_sig], ubx[i_sig] = 0.05, 20.0  # sigma: T_f within [0.05, 20] T_ref
        if self.objective != "max_margin":
            lbx[i_sig + 1] = ubx[i_sig + 1] = 0.0
        else:
            lbx[i_sig] = ubx[i_sig] = 1.0
        if self.elastic:
            lbx[i_sig + 2:i_sig + 2 + len(FAMILIES)] = 0.0
        if as_vars:
            ia = nV - A.numel() + np.arange(A.numel())
            lbx[ia[0::2]], ubx[ia[0::2]] = 0.0, math.pi  # phi
            lbx[ia[1::2]], ubx[ia[1::2]] = -math.pi / 2, math.pi / 2  # theta
        nlp = {"x": V, "p": Pm, "f": J, "g": ca.vertcat(*g)}
        unpack = ca.Function("unpack", [V], [Xs, Us, sigma, zvar,
                                             slack if self.elastic else ca.MX.zeros(0)])
        b = _Built(None, nV, lbx, ubx, np.asarray(lbg, float), np.asarray(ubg, float),
                   gnames, unpack, ns, self.objective, 0.0)
        b.nlp = nlp
        b.i_sigma = i_sig
        b.vel_rows = {"trolley_velocity": i_vel + 2 * np.arange(npts),
                      "hoist_velocity": i_vel + 1 + 2 * np.arange(npts)}
        b.solver = self._make_solver(nlp, warm=False)
        b.build_time = time.perf_counter() - t0
        return b

    def _build_stages(self) -> _Built:
        """The stage-structured NLP (:mod:`.stages`, :mod:`.transcription`)."""
        from laydown_opt.planner.compiled import stage_functions
        from laydown_opt.planner.stages import Structure
        from laydown_opt.planner.transcription import Layout, assemble

        t0 = time.perf_counter()
        o = self.options
        N = o.n_intervals
        st = Structure(o.degree, o.scheme, self.n_scenarios, self.objective, self.elastic,
                       bool(o.stop_aware), self.touchdown)
        fns, how = stage_functions(st, o.compile)
        lay = Layout(st, N)
        lbx = np.full(lay.n_var, -np.inf)
        ubx = np.full(lay.n_var, np.inf)
        mb = 1.0 - MOTOR_BACKOFF
        xi = lay.x_index
        for r in (1, 2, 4, 5):  # motor velocities and accelerations, scaled to [-1, 1]
            lbx[xi[:, r]], ubx[xi[:, r]] = -mb, mb
        lbx[xi[:, 3]] = 1e-3  # cable length stays positive (units of L)
        lbx[lay.u_index.ravel()], ubx[lay.u_index.ravel()] = -mb, mb  # jerks
        lbx[xi[:, 6]], ubx[xi[:, 6]] = 0.05, 20.0  # sigma: T_f within [0.05, 20] T_ref
        if self.objective != "max_margin":
            lbx[xi[:, 7]] = ubx[xi[:, 7]] = 0.0
        else:
            lbx[xi[:, 6]] = ubx[xi[:, 6]] = 1.0
        if self.elastic:
            lbx[xi[:, 8:].ravel()] = 0.0
        b = _Built(None, lay.n_var, lbx, ubx, lay.lbg.copy(), lay.ubg.copy(),
                   list(lay.names), None, self.n_scenarios, self.objective, 0.0)
        b.layout, b.fns, b.how = lay, fns, how
        b.i_sigma = lay.i_sigma
        b.vel_rows = {"trolley_velocity": lay.rows_of("trolley_velocity"),
                      "hoist_velocity": lay.rows_of("hoist_velocity")}
        # the ranged side-pull row (theta itself, bounds set per task in _stage_bounds)
        b.side_pull_rows = (lay.rows_of("side_pull") if not self.elastic
                            else np.zeros(0, int))
        # the configured back-end only: FATROP's Ipopt fallback assembles its own NLP on
        # first use (_stage_solver), which a converging FATROP solve never pays for
        b.nlps = {o.solver: assemble(lay, fns, o.solver)}
        b.solvers = {}
        b.solver = self._stage_solver(b, o.solver, warm=False)
        b.build_time = time.perf_counter() - t0
        log.debug("stage NLP: N = %d, %d variables, %d rows, functions %s, %.3f s", N,
                  lay.n_var, lay.n_g, how, b.build_time)
        return b

    def _stage_solver(self, b, solver: str, warm: bool, cap: int | None = None
                      ) -> ca.Function:
        key = (solver, warm, cap)
        if key in b.solvers:
            return b.solvers[key]
        o = self.options
        max_iter = o.max_iter if cap is None else int(cap)
        nlp, cache = b.nlps.get(solver) or b.nlps.setdefault(
            solver, __import__("laydown_opt.planner.transcription", fromlist=["assemble"])
            .assemble(b.layout, b.fns, solver))
        if solver == "ipopt":
            ipopt = {"tol": o.tol, "acceptable_tol": o.acceptable_tol,
                     "max_iter": max_iter, "max_wall_time": o.max_wall_time,
                     "linear_solver": o.linear_solver,
                     "print_level": 5 if o.verbose else 0, "sb": "yes", "acceptable_iter": 5,
                     "theta_max_fact": 10.0, "watchdog_shortened_iter_trigger": 0}
            ipopt.update(dict(o.ipopt_options))
            if warm:
                ipopt.update(warm_start_init_point="yes", mu_init=o.warm_mu_init,
                             warm_start_bound_push=1e-9, warm_start_bound_frac=1e-9,
                             warm_start_slack_bound_push=1e-9,
                             warm_start_slack_bound_frac=1e-9,
                             warm_start_mult_bound_push=1e-9)
            # the adaptive barrier warm too: after a local dense-check tightening of the
            # ingot (N = 100) the monotone barrier from mu = 1e-6 took 24 iterations (and
            # had stopped at the cap of 20 before the cold repeat), the adaptive one 3
            ipopt.update(mu_strategy=MU_STRATEGY)
            opts = {"ipopt": ipopt, "print_time": bool(o.verbose), "error_on_fail": False,
                    "calc_lam_p": False, "cache": cache}
        else:
            lay = b.layout
            # a tenth of Ipopt's tol: FATROP stops its barrier at mu = tol / 10, and with
            # tol = 1e-7 (mu 1e-8) the optimum of rand0-15 sat 6.5e-6 (relative) above
            # Ipopt's, off the bounds by enough that the dense check failed where Ipopt's
            # passed, and the loop then refined to N = 400 (a plan 1 % shorter than
            # Ipopt's N = 100 one)
            fat = {"tol": FATROP_TOL_FACTOR * o.tol, "max_iter": max_iter,
                   "mu_init": o.warm_mu_init if warm else o.fatrop_mu_init,
                   "print_level": 5 if o.verbose else 0,
                   # the filter bounds Ipopt uses (_make_solver): with FATROP's defaults
                   # (1e4, 10) a full step raised the violation from 0.04 to 109 on rand0-10
                   # (near the stretched chain), the restoration phase followed and looped
                   # in its inertia correction; docs/planner.md, FATROP
                   "theta_max_fact": 10.0, "watchdog_shortened_iter_trigger": 0}
            if warm:
                fat["bound_push"] = 1e-9
            fat.update(dict(o.fatrop_options))
            opts = {"structure_detection": "manual", "N": lay.N, "nx": lay.nx_stage,
                    "nu": lay.nu_stage, "ng": lay.ng_stage, "fatrop": fat,
                    "print_time": bool(o.verbose), "error_on_fail": False,
                    "calc_lam_p": False, "cache": cache}
        b.solvers[key] = ca.nlpsol("laydown", solver, nlp, opts)
        return b.solvers[key]

    def _make_solver(self, nlp, warm: bool, cap: int | None = None) -> ca.Function:
        o = self.options
        ipopt = {"tol": o.tol, "acceptable_tol": o.acceptable_tol,
                 "max_iter": o.max_iter if cap is None else int(cap),
                 "max_wall_time": o.max_wall_time, "linear_solver": o.linear_solver,
                 "print_level": 5 if o.verbose else 0, "sb": "yes", "acceptable_iter": 5,
                 # reject steps that raise the constraint violation above 10x its start
                 # (default 1e4x): near the stretched chain (theta -> phi) the forces grow
                 # like 1 / sin(phi - theta), and a full step there stalled Ipopt
                 # (measured: 3 of 30 random tasks fell back to slower starts, the
                 # mu = 0.02 / 1 deg case failed; all converge first time with 10)
                 "theta_max_fact": 10.0,
                 # the watchdog bypasses that filter bound (a step to 1e12 violation seen)
                 "watchdog_shortened_iter_trigger": 0}
        ipopt.update(dict(o.ipopt_options))
        if warm:
            ipopt.update(warm_start_init_point="yes", mu_init=1e-6,
                         warm_start_bound_push=1e-9, warm_start_bound_frac=1e-9,
                         warm_start_slack_bound_push=1e-9, warm_start_slack_bound_frac=1e-9,
                         warm_start_mult_bound_push=1e-9)
        else:
            ipopt.update(mu_strategy=MU_STRATEGY)
        return ca.nlpsol("laydown", "ipopt", nlp,
                         {"ipopt": ipopt, "print_time": bool(o.verbose),
                          "error_on_fail": False, "show_eval_warnings": bool(o.verbose),
                          "calc_lam_p": False,
                          "expand": o.expand})

    def _warm_solver(self, cap: int | None = None) -> ca.Function:
        if self._stages:
            return self._stage_solver(self._built, self.options.solver, True, cap)
        cache = self._built.solvers = self._built.solvers or {}
        if cap not in cache:
            cache[cap] = self._make_solver(self._built.nlp, warm=True, cap=cap)
        return cache[cap]

    @property
    def build_time(self) -> float:
        """Seconds spent building the NLP (transcription and derivative generation)."""
        return self._built.build_time

    # ------------------------------------------------------------------ guess
    def _guess_vector(self, task: LaydownTask, guess: dict, T_ref: float) -> np.ndarray:
        N = self.options.n_intervals
        L, lim = task.payload.length, task.limits
        X = np.vstack([guess["x"] / L, guess["x_dot"] / lim.trolley.max_velocity,
                       guess["x_ddot"] / lim.trolley.max_acceleration, guess["l"] / L,
                       guess["l_dot"] / lim.hoist.max_velocity,
                       guess["l_ddot"] / lim.hoist.max_acceleration])
        U = np.vstack([guess["x_jerk"] / lim.trolley.max_jerk,
                       guess["l_jerk"] / lim.hoist.max_jerk])
        if X.shape[1] != N + 1:  # resample a plan of another grid
            tn = np.linspace(0, guess["t"][-1], N + 1)
            st = _resample(guess, tn)
            return self._guess_vector(task, st, T_ref)
        X[1:3] = np.clip(X[1:3], -1, 1)
        X[4:6] = np.clip(X[4:6], -1, 1)
        U = np.clip(U, -1, 1)
        sigma = guess["t"][-1] / T_ref
        if self._stages:
            lay = self._built.layout
            v = np.zeros(lay.n_var)
            q = [sigma, 0.0] + ([0.0] * len(FAMILIES) if self.elastic else [])
            v[lay.x_index] = np.hstack([X.T, np.tile(q, (N + 1, 1))])
            v[lay.u_index] = U.T
            return v
        tail = [sigma, 0.0] + ([0.0] * len(FAMILIES) if self.elastic else [])
        if self.options.angles == "variables":
            tail += list(self._guess_angles(task, guess).T.ravel())
        return np.concatenate([X.T.ravel(), U.T.ravel(), tail])

    def _guess_angles(self, task, guess) -> np.ndarray:
        """(2, 1 + N d) phi, theta of the guess at the start node and collocation points."""
        o = self.options
        taus = _colloc_points(o.degree, o.scheme)
        t = np.asarray(guess["t"], float)
        tq = np.concatenate([[0.0], (t[:-1, None] + taus[None, :] * np.diff(t)[:, None]).ravel()])
        x, _, _, _ = cubic_state(t, guess["x"], guess["x_dot"], guess["x_ddot"],
                                 guess["x_jerk"], tq)
        l, _, _, _ = cubic_state(t, guess["l"], guess["l_dot"], guess["l_ddot"],
                                 guess["l_jerk"], tq)
        L, H = task.payload.length, task.crane.trolley_height
        ok = reachable(x, l, L, H)
        phi, theta = angles_from_config(np.where(ok, x, L * np.sin(task.laydown.phi_start)),
                                        np.where(ok, l, H - L * np.cos(task.laydown.phi_start)),
                                        L, H)
        return np.vstack([phi, theta])

    # ------------------------------------------------------------------ solve
    def solve(self, task: LaydownTask, warm_start: Plan | None = None,
              duration: float | None = None, smooth_weight: float | None = None,
              check_first: bool = True, from_state: dict | None = None) -> Plan:
        """Solve for ``task``; never raises on a failed solve (see ``Plan.success``).

        Parameters
        ----------
        task : LaydownTask.  Its number of payload scenarios must match ``n_scenarios``.
        warm_start : Plan, optional.  A previous solution (any N) to start from.  When it
            was solved by this problem (same N and structure) its primal-dual point is
            re-used with a small initial barrier parameter (a warm re-solve); the re-solve
            goes cold instead when the geometry changed by more than
            :data:`~laydown_opt.planner.problem.WARM_GEOMETRY_TOL` (relative) or
            :data:`~laydown_opt.planner.problem.WARM_ANGLE_TOL`, and falls back to cold when
            the warm re-solve fails or needs more than
            :data:`~laydown_opt.planner.problem.WARM_ITER_FRACTION` of a cold solve's
            iterations.  ``Plan.warm_used`` and ``Plan.fallback_reason`` say what happened.
            With ``from_state`` the plan is a primal guess only (its remaining part).
        duration : float, s.  Required for the ``"max_margin"`` objective.
        smooth_weight : float.  Jerk-energy weight (default ``options.smooth_weight``).
        check_first : bool.  Run the static pre-check before the NLP (default True).
        from_state : dict, optional.  Re-plan from a mid-motion state: keys ``x, l`` (m) and
            optionally ``x_dot, l_dot`` (m/s), ``x_ddot, l_ddot`` (m/s^2), default 0; phi and
            theta follow from the geometry.  The plan starts exactly at that state (at its
            ``t = 0``) and is the fastest safe continuation to ``phi_end`` at rest.  An
            invalid state raises :class:`ConfigError` keyed ``from_state.<field>``; a state
            that itself violates a constraint family gives an unsuccessful plan naming it.
        """
        t_start = time.perf_counter()
        o = self.options
        scen = task.payload.scenarios()
        if len(scen) != self.n_scenarios:
            raise ValueError(f"task has {len(scen)} payload scenarios but the problem was "
                             f"built for n_scenarios = {self.n_scenarios}")
        if self.objective == "max_margin" and (duration is None or not duration > 0):
            raise ValueError(f"duration = {duration!r} is invalid: the 'max_margin' "
                             "objective needs a duration > 0 s")
        if task.laydown.touchdown_speed_max is not None and not self.touchdown:
            raise ValueError("the task gives laydown.touchdown_speed_max but the problem was "
                             "built without the touch-down rows: LaydownProblem(..., "
                             "touchdown=True)")
        start = None
        if from_state is not None:
            if not self._stages:
                from crane_core.config import ConfigError

                raise ConfigError("solver.transcription", o.transcription,
                                  "from_state needs the stage transcription ('stages', "
                                  "solver.angles = 'eliminate')")
            task, start = _start_task(task, from_state)
        info: dict = {"attempts": [], "build_time": self.build_time}
        if start is not None:
            # a moving start: the rest-to-rest kinematic bound does not hold
            lb = {"duration": 0.0, "axis": "none (moving start)"}
            info["from_state"] = dict(start["state"])
            bad = _state_violations(task, start["state"], self.options)
            if bad:
                msg = ("from_state violates " + "; ".join(
                    f"{f} (margin {v:.3g})" for f, v in bad.items())
                       + ": no safe continuation starts there")
                return Plan(task, False, PlanStatus.INFEASIBLE, msg, lower_bound=0.0,
                            info=info, solve_time=time.perf_counter() - t_start)
        else:
            lb = lower_bound(task)
        info["lower_bound"] = lb
        theta_fn = None
        warm_pd, fallback = None, ""
        if warm_start is not None and warm_start.has_trajectory and start is None:
            warm_pd, fallback = self._warm_point(warm_start, task)
        if check_first:
            ok, msg, pre = self._precheck(task)
            info["precheck"] = msg
            if not ok:
                return Plan(task, False, PlanStatus.PRECHECK_INFEASIBLE, msg,
                            lower_bound=lb["duration"], info=info,
                            solve_time=time.perf_counter() - t_start)
            theta_fn = pre["theta_guess"]
        if smooth_weight is not None:
            w = smooth_weight
        else:
            w = o.smooth_weight_user if self.objective == "smooth" else o.smooth_weight

        # candidate starting points, built lazily and tried in order until one converges
        candidates = []
        if warm_pd is not None:
            candidates.append(("warm start", warm_start.to_dict, True))
        elif warm_start is not None and warm_start.has_trajectory and start is not None:
            candidates.append(("previous plan from the state",
                               lambda: _tail_guess(warm_start, start["state"]), False))
        nc = o.coarse_intervals
        if (warm_start is None and start is None and nc and o.n_intervals > 1.5 * nc
                and self.objective != "max_margin"):
            def coarse_guess():
                coarse = _coarse_problem(self, nc).solve(task, check_first=False,
                                                         smooth_weight=smooth_weight)
                info["coarse"] = {"n_intervals": nc, "success": coarse.success,
                                  "iterations": coarse.iterations}
                return coarse.to_dict() if coarse.success else None
            candidates.append(("coarse solution", coarse_guess, False))
        candidates.append(("envelope guess",
                           lambda: initial_guess(task, o.n_intervals, theta_fn), False))
        if self.objective != "max_margin":
            def feasible_first():
                # the most forgiving plan at the slow guess's duration: a feasible,
                # well-centred start for the time-optimal problem when the guesses are not
                g = initial_guess(task, o.n_intervals, theta_fn, slow_down=1.5)
                mm = _variant_problem(self, "max_margin").solve(
                    task, check_first=False, duration=float(g["t"][-1]))
                info["feasible_first"] = {"success": mm.success, "iterations": mm.iterations,
                                          "duration": float(g["t"][-1])}
                if not mm.success:
                    return None
                d = mm.to_dict()
                d["offsets"], d["T_ref"] = None, None
                return d
            candidates.append(("feasible-first", feasible_first, False))
        candidates.append(("vertical-cable guess",
                           lambda: initial_guess(task, o.n_intervals, None), False))
        candidates.append(("slow envelope guess",
                           lambda: initial_guess(task, o.n_intervals, theta_fn, slow_down=2.0),
                           False))
        def make_args(cur, x0, T_ref, offsets, row_off_cur):
            """(solver arguments, lbg, ubg) of one solve of ``cur`` from ``x0``."""
            if cur._stages:
                p = _stage_params(task, T_ref, offsets, w, duration or 0.0,
                                  cur.options.n_intervals, o.backoff)
                lbg, ubg = cur._stage_bounds(task, row_off_cur, offsets)
                if start is not None:
                    x0 = cur._pin_start(lbg, ubg, x0, p, start)
            else:
                p = _param_values(task, T_ref, offsets, w, duration or 0.0)
                lbg, ubg = cur._built.lbg.copy(), cur._built.ubg.copy()
                for axis, rows in cur._built.vel_rows.items():
                    lbg[rows] = -1.0 + o.backoff + offsets.get(axis, 0.0)
                    ubg[rows] = 1.0 - o.backoff - offsets.get(axis, 0.0)
            lbx, ubx = cur._limit_bounds(task, offsets)
            if self.objective != "max_margin" and lb["duration"] > 0:
                # no motion beats the kinematic lower bound: bounding sigma there keeps
                # Ipopt from long steps into shorter, wildly infeasible horizons
                lbx = lbx.copy()
                lbx[cur._built.i_sigma] = max(lbx[cur._built.i_sigma],
                                               0.995 * lb["duration"] / T_ref)
                x0 = x0.copy()
                x0[cur._built.i_sigma] = max(x0[cur._built.i_sigma], lbx[cur._built.i_sigma])
            return dict(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg), lbg, ubg

        def start_of(guess):
            """(T_ref, offsets, x0) of a candidate's first solve from its guess."""
            T_ref = float(guess.get("T_ref") or guess["t"][-1])
            if self.objective == "max_margin":
                T_ref = float(duration)
            offsets = dict(guess.get("offsets") or {f: 0.0 for f in FAMILIES})
            return T_ref, offsets, self._guess_vector(task, guess, T_ref)

        # the cold solve a warm re-solve races against: the first cold candidate's first
        # solve, prepared here (its guess is made once and kept for that candidate)
        race, pre = None, None
        if warm_pd is not None and self._race_possible():
            for i, (cname, cmake, _) in enumerate(candidates[1:], 1):
                cg = cmake()
                if cg is None:
                    continue
                candidates[i] = (cname, (lambda g=cg: g), candidates[i][2])
                cT, coff, cx0 = start_of(cg)
                race = {"name": cname, "args": make_args(self, cx0, cT, coff, None)[0]}
                break

        offsets = {f: 0.0 for f in FAMILIES}
        plan = None
        total_iter = 0
        row_off: dict = {}  # id(problem) -> per-row tightening (stage transcription)
        after_warm = False
        last_pd = None  # (problem, x, lam_x, lam_g): this call's last converged solve
        for name, make_guess, use_lam in candidates:
            guess = make_guess()
            if guess is None:
                continue
            T_ref, offsets, x0 = start_of(guess)
            is_warm = name == "warm start"
            first_nit = o.max_iter
            if is_warm or after_warm:
                row_off = {}  # the warm start's tightening is not carried to cold starts ...
            after_warm = is_warm
            if is_warm:
                x0 = warm_pd["x"].copy()
                T_ref = warm_pd["T_ref"]
                if warm_pd.get("row_off") is not None:
                    # ... but a warm re-solve keeps the previous plan's local tightening:
                    # its point satisfies those bounds, and the dense check then usually
                    # passes at once instead of costing one or two more re-solves
                    row_off[id(self)] = warm_pd["row_off"].copy()
            cur = self
            for rnd in range(o.max_dense_rounds + 1):
                args, lbg, ubg = make_args(cur, x0, T_ref, offsets, row_off.get(id(cur)))
                x0 = args["x0"]
                cap, sol = None, None
                if pre is not None and pre["name"] == name and rnd == 0:
                    # this candidate's first solve already ran, in the race against the
                    # warm re-solve, and won it
                    sol, rs, nit, used = pre["sol"], pre["rs"], pre["nit"], pre["used"]
                    pre = None
                elif is_warm and rnd == 0 and race is not None:
                    # warm and cold at once, the first to converge wins: the faster of the
                    # two, plus what they cost each other (SolverOptions.warm_race)
                    args.update(lam_x0=warm_pd["lam_x"], lam_g0=warm_pd["lam_g"])
                    won, sol, rs, nit, used, pre = self._race_warm_cold(args, race, info)
                    if won != "warm":
                        fallback = (pre.pop("why") if pre is not None else
                                    "no contender of the race converged ("
                                    + "; ".join(f"{c['solver']} {c['side']}: {c['status']}"
                                                for c in info["race"][-1]["contenders"])
                                    + "); solved cold")
                        log.info("%s", fallback)
                        info["attempts"].append({"guess": name, "round": rnd,
                                                 "status": rs, "iter": 0,
                                                 "solver": used})
                        break
                elif is_warm and rnd == 0:
                    # the candidate's own primal-dual point, capped: a warm re-solve that
                    # needs nearly a cold solve's iterations is abandoned for a cold one
                    warm = True
                    args.update(lam_x0=warm_pd["lam_x"], lam_g0=warm_pd["lam_g"])
                    cap = warm_pd["cap"]
                else:
                    warm = bool(use_lam and last_pd is not None and last_pd[0] is cur)
                    if warm:
                        args.update(lam_x0=last_pd[2], lam_g0=last_pd[3])
                        # a tightened re-solve: capped like any warm solve, then cold
                        cap = _bucket(max(WARM_MIN_ITER, math.ceil(
                            WARM_ITER_FRACTION * max(first_nit, WARM_MIN_ITER))))
                if sol is None:
                    sol, rs, nit, used = cur._call_solver(
                        args, warm, info, cap=cap, fallback_cold=not (is_warm and rnd == 0))
                if rnd == 0:
                    first_nit = nit
                total_iter += nit
                info["attempts"].append({"guess": name, "round": rnd, "status": rs,
                                         "iter": nit, "solver": used})
                xopt = np.asarray(sol["x"]).ravel()
                plan = cur._make_plan(task, xopt, T_ref, duration, rs)
                if not _converged(rs):
                    if is_warm and rnd == 0:
                        fallback = (f"warm re-solve stopped ({rs}) after {nit} iterations "
                                    f"(cap {cap}: {WARM_ITER_FRACTION:g} of the cold solve's "
                                    f"{warm_pd['cold_iter']}, at least {WARM_MIN_ITER}); "
                                    "solved cold")
                        log.info("%s", fallback)
                    break
                last_pd = (cur, xopt, np.asarray(sol["lam_x"]).ravel(),
                           np.asarray(sol["lam_g"]).ravel())
                if cur is self:
                    self._last = last_pd[1:]
                    ro_self = row_off.get(id(self))
                    plan._primal_dual = {"owner": id(self), "N": o.n_intervals,
                                         "x": xopt, "lam_x": self._last[1],
                                         "lam_g": self._last[2], "T_ref": T_ref,
                                         "row_off": None if ro_self is None
                                         else ro_self.copy()}
                dense = evaluate_or_none(plan, o)  # once for the whole check and tightening
                viol = _dense_violations(plan, o, dense)
                plan.info["dense_violation"] = viol
                if not viol:
                    break
                x0 = xopt
                # tightened locally (stage transcription): the bounds moved a little, so the
                # last primal-dual point is a good warm start, also on a refined mesh after
                # its first (cold) solve there; the MX path re-solves cold
                use_lam = bool(cur._stages)
                big = max(viol.values()) > REFINE_THRESHOLD
                n_cur = cur.options.n_intervals
                if big and 2 * n_cur <= MAX_REFINED_INTERVALS and not self.elastic:
                    # a large violation between collocation points means the grid does
                    # not resolve the dynamics there: double the intervals (a cheap MX
                    # rebuild) and start from the current motion resampled, rather than
                    # tightening a whole family by a margin that may make it infeasible
                    cur = _variant_problem(self, self.objective, n_intervals=2 * n_cur,
                                           degree=cur.options.degree)
                    x0 = cur._guess_vector(task, plan.to_dict(), T_ref)
                    info.setdefault("tightened", []).append(
                        {"refined_to_N": 2 * n_cur, "violation": dict(viol)})
                    log.info("dense check failed (%s); refining to N = %d", viol, 2 * n_cur)
                    continue
                if cur._stages:
                    local = _local_violations(plan, o, dense)
                    ro = row_off.setdefault(id(cur), np.zeros(cur._built.layout.n_g))
                    info.setdefault("tightened", []).extend(
                        cur._tighten_local(ro, local, o.dense_tol,
                                           _row_slack(np.asarray(sol["g"]).ravel(), lbg,
                                                      ubg)))
                    for f in _BOUND_FAMILIES:  # state bounds: tightened as a whole
                        if f in viol:
                            offsets[f] = offsets.get(f, 0.0) + 1.5 * viol[f] + o.dense_tol
                else:
                    for f, v in viol.items():
                        offsets[f] = offsets.get(f, 0.0) + 1.5 * v + o.dense_tol
                if (rnd >= 1 and not cur._stages and cur.options.degree + 2 <= 9
                        and not self.elastic):
                    # tightening alone did not settle it: impose the constraints at more
                    # points per interval (same variables, so the primal carries over)
                    cur = _variant_problem(self, self.objective,
                                           n_intervals=cur.options.n_intervals,
                                           degree=cur.options.degree + 2)
                log.info("dense check failed (%s); tightening and re-solving", viol)
            if plan is not None and _converged(rs) and not plan.info.get("dense_violation"):
                plan.warm_used = is_warm
                plan.success, plan.status = True, PlanStatus.CONVERGED
                plan.message = (f"converged ({name}): duration {plan.duration:.3f} s, "
                                f"lower bound {lb['duration']:.3f} s ({lb['axis']})")
                break
        if plan is None:  # pragma: no cover - the envelope guesses always exist
            return Plan(task, False, PlanStatus.SOLVER_ERROR, "no starting point", info=info)
        plan.iterations = (total_iter + info.get("coarse", {}).get("iterations", 0)
                           + info.get("feasible_first", {}).get("iterations", 0))
        plan.lower_bound = lb["duration"]
        if warm_start is not None and not plan.warm_used and not fallback:
            fallback = ("the warm start did not converge" if warm_pd is not None else
                        "no warm start")
        plan.fallback_reason = fallback if warm_start is not None else ""
        if warm_start is None and start is None and plan.success:
            self._cold_iter = plan.iterations  # every round: what a cold solve costs
        info["cold_iter"] = self._cold_iter if self._cold_iter is not None else (
            warm_pd["cold_iter"] if warm_pd is not None else None)
        plan.info.update(info)
        plan.info["offsets"] = offsets
        plan.solve_time = time.perf_counter() - t_start
        if not plan.success:
            last = info["attempts"][-1]["status"] if info["attempts"] else "?"
            if plan.info.get("dense_violation") and _converged(last):
                plan.status = PlanStatus.DENSE_CHECK_FAILED
                plan.message = ("converged, but the dense check between collocation points "
                                f"still fails after {o.max_dense_rounds} rounds: "
                                f"{plan.info['dense_violation']}; try more intervals")
            elif last in ("Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded",
                          "Maximum_CpuTime_Exceeded"):
                plan.status = PlanStatus.MAX_ITER
                plan.message = f"Ipopt stopped: {last}; try more iterations or intervals"
            elif last == "Infeasible_Problem_Detected":
                plan.status = PlanStatus.INFEASIBLE
                plan.message = "Ipopt: locally infeasible"
            else:
                plan.status = PlanStatus.SOLVER_ERROR
                plan.message = f"Ipopt failed: {last}"
            plan.success = False
        return plan

    def _limit_bounds(self, task, offsets: dict):
        """(lbx, ubx) with the trolley-travel and drum families of ``task`` as state bounds
        on x and l at every node after the first (the start is fixed and validated inside
        them), backed off by ``backoff`` L and tightened by a failed dense check
        (``offsets``, m).  Without the keys: the built bounds, nothing added."""
        b, c = self._built, task.crane
        if c.trolley_travel is None and c.max_rope_out is None and c.min_rope is None:
            return b.lbx, b.ubx
        lbx, ubx = b.lbx.copy(), b.ubx.copy()
        L, bo, N = task.payload.length, self.options.backoff, self.options.n_intervals
        idx = (b.layout.x_index[:, :6] if self._stages
               else np.arange(6 * (N + 1)).reshape(N + 1, 6))
        ix, il = idx[1:, 0], idx[1:, 3]
        if c.trolley_travel is not None:
            lo, hi = c.trolley_travel
            off = offsets.get("trolley_travel", 0.0)
            lbx[ix] = np.maximum(lbx[ix], (lo + off) / L + bo)
            ubx[ix] = np.minimum(ubx[ix], (hi - off) / L - bo)
        if c.max_rope_out is not None:
            ubx[il] = np.minimum(ubx[il], (c.max_rope_out - offsets.get("rope_out", 0.0)) / L
                                 - bo)
        if c.min_rope is not None:
            lbx[il] = np.maximum(lbx[il], (c.min_rope + offsets.get("min_rope", 0.0)) / L + bo)
        return lbx, ubx

    def _stage_bounds(self, task, row_off=None, offsets=None):
        """lbg, ubg of the stage NLP for ``task`` with the local tightening ``row_off``."""
        from laydown_opt.planner.stages import side_pull_bounds

        b, o = self._built, self.options
        lay = b.layout
        lbg, ubg = b.lbg.copy(), b.ubg.copy()
        for rows in b.vel_rows.values():
            lbg[rows], ubg[rows] = -1.0 + o.backoff, 1.0 - o.backoff
        sp = b.side_pull_rows
        if sp.size:
            w = side_pull_bounds(task.limits.side_pull, o.backoff,
                                 (offsets or {}).get("side_pull", 0.0))
            lbg[sp], ubg[sp] = -w, w
        if task.margins.tension_rate_delta <= 0:  # 0 disables the dynamic-load family
            lbg[lay.rows_of("tension_rate")] = -np.inf
        if task.laydown.touchdown_speed_max is None:  # rows built, key absent: off
            lbg[lay.rows_of("touchdown_speed")] = -np.inf
        if row_off is not None:
            lbg = lbg + np.where(np.isfinite(lbg) & (lay.names != "dynamics"), row_off, 0.0)
            # the ranged rows (velocities, side pull) are tightened from both sides
            both = np.concatenate([*b.vel_rows.values(), sp])
            ubg[both] = ubg[both] - row_off[both]
        return lbg, ubg

    def _tighten_local(self, row_off, local: dict, tol: float, slack=None) -> list:
        """Raise the bounds of the failing family on the failing intervals (and their
        neighbours) by 1.5 times the violation, and by at least the offset they already
        carry when they fail again; returns what was tightened.

        With ``slack`` (per row, the solved rows' distance to their bounds) a failing
        interval's own rows are raised by their smallest slack on top: a violation between
        constraint points whose rows are not active (theta peaking 8e-4 rad above its
        value at the interval's points, say) is otherwise tightened round after round by
        bounds that never bind, and the dense check runs out of rounds with the same
        solution each time."""
        lay = self._built.layout
        N = lay.N
        out = []
        for f, per_int in local.items():
            bad = np.flatnonzero(per_int > tol)
            if bad.size == 0:
                continue
            rows = lay.rows_of(f)
            ks = lay.row_interval[rows]
            for k in bad:
                amt = 1.5 * float(per_int[k]) + tol
                sel = rows[(ks >= k - 1) & (ks <= k + 1)]
                own = rows[ks == k] if f in _SLACK_TIGHTENED else rows[:0]
                if own.size:
                    # tightened before and still failing: the earlier amount removed only
                    # part of the violation (the peak between points moves less than the
                    # points), so at least double it rather than creep up by halves
                    amt = max(amt, float(np.max(row_off[own])))
                row_off[sel] = np.maximum(row_off[sel], row_off[sel] + amt)
                if slack is not None and own.size:
                    s_own = float(np.min(slack[own]))
                    if np.isfinite(s_own) and s_own > 0:
                        row_off[own] += s_own
            h = 1.0 / N
            out.append({"family": f, "intervals": bad.tolist(),
                        "from_fraction": float(bad.min() * h),
                        "to_fraction": float((bad.max() + 1) * h),
                        "amount": float(per_int.max() * 1.5 + tol)})
        return out

    def _call_solver(self, args, warm: bool, info: dict, cap: int | None = None,
                     fallback_cold: bool = False):
        """Run the configured back-end; FATROP falls back to Ipopt when it fails.

        ``cap`` limits the iterations of a warm solve; with ``fallback_cold`` a warm solve
        that does not converge is repeated cold from the same primal point."""
        o = self.options
        if not self._stages:
            solver = self._warm_solver(cap) if warm else self._built.solver
            t0 = time.perf_counter()
            with interruptible():  # a Ctrl-C inside the solver is an interrupt
                sol = solver(**args)
            st = solver.stats()
            _record_stats(info, "ipopt", st, time.perf_counter() - t0)
            rs, nit = st.get("return_status", ""), int(st.get("iter_count", 0))
            if warm and fallback_cold and not _converged(rs):
                return self._cold_retry(args, info, rs, nit, "ipopt")
            return sol, rs, nit, "ipopt"
        name = o.solver
        if name == "fatrop" and warm and fallback_cold:
            # a tightened re-solve of the dense-check loop: FATROP (1.1.8 through CasADi)
            # starts from the primal point only (its log shows inf_du = 1 at iteration 0,
            # the multipliers are not taken), so the capped warm attempt at mu = 1e-6 ran
            # to its cap on 20 of the 50 random tasks (converging about 2 iterations
            # later) and was repeated cold. Uncapped instead (max_iter still bounds it):
            # the small barrier keeps it at the previous optimum, where a cold repeat from
            # the same primal point moved rand0-41 to another one, 0.58 % shorter than
            # Ipopt's (docs/planner.md, FATROP)
            cap = None
        # a re-solve after a parameter change starts FATROP from the previous primal point
        # with the cold solve's settings (barrier fatrop_mu_init, FATROP's own bound push):
        # FATROP 1.1.8 through CasADi takes no multipliers (the interface passes the primal
        # guess only), so from the small warm barrier with the bounds pushed by 1e-9 it
        # starts far from complementarity (inf_du 1e4 after one step): 37 iterations on
        # the ingot after a 5 % hoist-speed cut, against 26 with the cold settings (cold
        # from the envelope guess: 27); wooden box 31 and 24 after a speed and a friction
        # change, 80-90 cold
        mode = False if name == "fatrop" and warm and not fallback_cold else warm
        solver = self._stage_solver(self._built, name, mode, cap)
        if name == "fatrop":
            sol, st, killed = self._fatrop_guarded(solver, args, info, cap)
        else:
            t0 = time.perf_counter()
            with interruptible():  # a Ctrl-C inside the solver is an interrupt
                sol = solver(**args)
            st, killed = solver.stats(), ""
            _record_stats(info, name, st, time.perf_counter() - t0)
        rs, nit = _status(name, st), int(st.get("iter_count", 0))
        if killed:
            rs = "FATROP_killed"
        elif warm and fallback_cold and not _converged(rs):
            return self._cold_retry(args, info, rs, nit, name)
        if name == "fatrop" and not _converged(rs) and (killed or not (warm and cap is not None)):
            # a killed solve goes straight to Ipopt (a cold FATROP repeat may hang again)
            fb = {"from": "fatrop", "status": rs, "iter": nit}
            if killed:
                fb["reason"] = killed
            info.setdefault("fallback", []).append(fb)
            a = {k: v for k, v in args.items() if k not in ("lam_x0", "lam_g0")}
            solver = self._stage_solver(self._built, "ipopt", False)
            t0 = time.perf_counter()
            with interruptible():
                sol = solver(**a)
            st = solver.stats()
            _record_stats(info, "ipopt", st, time.perf_counter() - t0)
            rs2, nit2 = _status("ipopt", st), int(st.get("iter_count", 0))
            return sol, rs2, nit + nit2, "fatrop->ipopt"
        return sol, rs, nit, name

    def _race_possible(self) -> bool:
        """A warm re-solve races a cold solve (``SolverOptions.warm_race``, the stage
        transcription, ``os.fork`` and at least two cores)."""
        from laydown_opt.planner import guard

        return bool(self.options.warm_race and self._stages and guard.fork_available()
                    and guard.cores() >= 2)

    def _race_warm_cold(self, wargs: dict, race: dict, info: dict):
        """A warm re-solve from ``wargs`` raced against the cold first solve
        ``race["args"]`` of the candidate ``race["name"]``: each contender in a forked
        child, all at once; the first to converge wins and the others are killed
        (:func:`.guard.race`).

        The contenders, the first ``max(2, cores)`` of :data:`RACE_ORDER` (with Ipopt
        the back-end: Ipopt warm and Ipopt cold): FATROP's re-solve from the previous
        primal point (with the cold settings; FATROP through CasADi takes no
        multipliers), the cold solve of the configured back-end, then Ipopt warm-started
        from the previous primal-dual point, which needs 0-3 iterations after a friction
        change where FATROP's re-solve needs 23, but is slow after a drive-limit change.

        Returns ``(winner, sol, status, iterations, used, pre)``: winner ``"warm"``,
        ``"cold"`` or ``""`` (none converged); sol etc. are the warm solve's when a warm
        contender won; ``pre`` is the cold solve's result for its candidate (with
        ``"why"``, the fallback reason) when that won, else None.  ``info["race"]``
        records every contender."""
        from laydown_opt.planner import guard

        o, b = self.options, self._built
        name = o.solver
        # a CPU budget as for a guarded FATROP solve (fatrop_guard = 0 leaves the child
        # unbounded, like an unguarded call); Ipopt's own max_wall_time bounds it
        budget = self._fatrop_budget(o.max_iter)
        make = {"ipopt warm": lambda: ("warm", "ipopt", self._stage_solver(b, "ipopt", True),
                                       wargs, None),
                "fatrop warm": lambda: ("warm", "fatrop", self._stage_solver(b, "fatrop", False),
                                        wargs, budget),
                "cold": lambda: ("cold", name, self._stage_solver(b, name, False),
                                 race["args"], budget if name == "fatrop" else None)}
        order = RACE_ORDER if name == "fatrop" else ("ipopt warm", "cold")
        contenders = [make[k]() for k in order[:max(2, guard.cores())]]
        with interruptible():
            won, res = guard.race([(c[2], c[3], c[4]) for c in contenders],
                                  lambda i, st: _converged(_status(contenders[i][1], st)),
                                  o.max_wall_time)
        sides = []
        for (side, solver, _, _, _), r in zip(contenders, res):
            rs = "killed" if r.killed else _status(solver, r.stats)
            nit = int(r.stats.get("iter_count", 0) or 0)
            sides.append({"side": side, "solver": solver, "status": rs, "iter": nit,
                          "wall": round(r.wall, 4), "reason": r.reason})
            if r.stats:
                _record_stats(info, solver, r.stats, r.wall)
                if solver == "fatrop":
                    self._learn_cpu(r)
            _count_guarded(info, r)
        info.setdefault("race", []).append(
            {"winner": f"{sides[won]['solver']} {sides[won]['side']}" if won >= 0 else "",
             "contenders": sides})
        if won < 0:
            return "", None, "race_failed", 0, f"{name} (raced)", None
        w = sides[won]
        used = f"{w['solver']} {w['side']} (raced)"
        if w["side"] == "warm":
            return "warm", res[won].sol, w["status"], w["iter"], used, None
        others = "; ".join(f"{c['solver']} {c['side']}: "
                           f"{'stopped' if c['status'] == 'killed' else c['status']} after "
                           f"{c['wall']:.3f} s" for c in sides if c is not w)
        why = (f"the cold solve raced against the warm re-solve finished first "
               f"({w['iter']} iterations, {w['wall']:.3f} s; {others})")
        pre = {"name": race["name"], "sol": res[won].sol, "rs": w["status"],
               "nit": w["iter"], "used": used, "why": why}
        return "cold", None, "race_lost", 0, used, pre

    def _fatrop_guarded(self, solver, args, info: dict, cap: int | None):
        """One FATROP call under :func:`.guard.call_guarded`: (sol, stats, why it was killed
        or ''), the guard's record in ``info["guard"]``.

        The CPU budget is ``SolverOptions.fatrop_guard`` times the iteration limit (``cap``
        or ``max_iter``) times the CPU time per iteration of recent solves
        (:class:`.guard.CpuModel`, per interval), capped by ``max_wall_time`` of wall time;
        ``fatrop_guard = 0`` calls in-process."""
        from laydown_opt.planner import guard

        o = self.options
        budget = self._fatrop_budget(o.max_iter if cap is None else int(cap))
        with interruptible():  # a Ctrl-C while the solve runs (or is waited for) interrupts
            r = guard.call_guarded(solver, args, budget, o.max_wall_time)
        _count_guarded(info, r, budget)
        _record_stats(info, "fatrop", r.stats, r.wall)
        if r.killed:
            log.info("FATROP solve stopped by the guard: %s; falling back to Ipopt", r.reason)
            nx, ng = self._built.n_x, len(self._built.lbg)
            sol = {"x": np.asarray(args["x0"], float).reshape(-1, 1), "f": np.full((1, 1), np.nan),
                   "g": np.full((ng, 1), np.nan), "lam_x": np.zeros((nx, 1)),
                   "lam_g": np.zeros((ng, 1))}
            return sol, {"iter_count": 0, "return_status": -1, "success": False}, r.reason
        self._learn_cpu(r)
        return r.sol, r.stats, ""

    def _fatrop_budget(self, iters: int) -> float | None:
        """CPU budget (s) of a forked FATROP call of at most ``iters`` iterations (None:
        in-process or unbounded, ``fatrop_guard = 0`` or no ``os.fork``)."""
        from laydown_opt.planner import guard

        o = self.options
        if not (o.fatrop_guard > 0 and guard.fork_available()):
            return None
        kind = "uncompiled" if self._built.how == "uncompiled" else "compiled"
        return guard.CPU_MODEL.budget(kind, o.n_intervals, iters, o.fatrop_guard)

    def _learn_cpu(self, r) -> None:
        """Feed a forked FATROP call that returned into the guard's CPU model."""
        from laydown_opt.planner import guard

        if r.forked and not r.killed:
            kind = "uncompiled" if self._built.how == "uncompiled" else "compiled"
            guard.CPU_MODEL.record(kind, self.options.n_intervals,
                                   int(r.stats.get("iter_count", 0) or 0), r.cpu)

    def _cold_retry(self, args, info, rs, nit, name):
        """A warm re-solve that failed, repeated cold from the same primal point."""
        info.setdefault("fallback", []).append({"from": f"{name} (warm)", "status": rs,
                                                "iter": nit})
        a = {k: v for k, v in args.items() if k not in ("lam_x0", "lam_g0")}
        sol, rs2, nit2, used = self._call_solver(a, False, info)
        return sol, rs2, nit + nit2, f"{name} warm->{used}"

    def _warm_point(self, plan: Plan, task: LaydownTask):
        """(primal-dual point or None, reason it is not used) for a warm re-solve."""
        pd = getattr(plan, "_primal_dual", None)
        if pd is None or pd["owner"] != id(self) or pd["N"] != self.options.n_intervals:
            return None, ("the warm-start plan was not solved by this problem (N or structure "
                          "differ): its motion is used as a cold starting point")
        # racing, a drive-limit change is no reason to go cold with Ipopt: the race keeps
        # whichever is faster
        why = _large_change(plan.task, task,
                            "fatrop" if self._race_possible() else self.options.solver)
        if why:
            return None, f"large change ({why}): solved cold"
        cold = self._cold_iter or plan.info.get("cold_iter")
        if not cold:
            cold = self.options.max_iter
        cap = _bucket(max(WARM_MIN_ITER, math.ceil(WARM_ITER_FRACTION * cold)))
        return dict(pd, cap=min(cap, self.options.max_iter), cold_iter=cold), ""

    def _precheck(self, task: LaydownTask):
        """:func:`precheck`, cached on the parts of the task it depends on (not the drive
        limits, so a warm re-solve after a limit change skips it)."""
        try:
            key = (task.payload, task.crane, task.laydown, task.margins,
                   task.limits.side_pull)
            hash(key)
        except TypeError:  # pragma: no cover - unhashable parts: no cache
            return precheck(task)
        if key not in self._precheck_cache:
            if len(self._precheck_cache) > 16:
                self._precheck_cache.clear()
            self._precheck_cache[key] = precheck(task)
        return self._precheck_cache[key]

    def _pin_start(self, lbg, ubg, x0, p, start) -> np.ndarray:
        """Bound the start rows to the given state (in place) and relax the t = 0 path rows
        to the state's own values where it sits inside the back-off (the state is fixed:
        only the task's own margins, checked before, apply there)."""
        lay, b = self._built.layout, self._built
        lim, L = start["task"].limits, start["task"].payload.length
        st = start["state"]
        zs = np.array([st["x"] / L, st["x_dot"] / lim.trolley.max_velocity,
                       st["x_ddot"] / lim.trolley.max_acceleration, st["l"] / L,
                       st["l_dot"] / lim.hoist.max_velocity,
                       st["l_ddot"] / lim.hoist.max_acceleration])
        ps, ts = start["task"].laydown.phi_start, start["task"].laydown.theta_start
        h_L = start["task"].crane.trolley_height / L
        l0 = (h_L - math.cos(ps)) / math.cos(ts)
        x0_ = math.sin(ps) + l0 * math.sin(ts)
        npt = len(lay.pt)
        srows = lay.start_rows[npt:]  # x, l, x_dot, x_ddot, l_dot, l_ddot
        vals = np.array([zs[0] - x0_, zs[3] - l0, zs[1], zs[2], zs[4], zs[5]])
        lbg[srows] = ubg[srows] = vals
        x0 = x0.copy()
        x0[lay.x_index[0, :6]] = zs
        # the state's own row values at t = 0 (jerk 0: the tension-rate rows, which depend
        # on the first jerk, keep their bounds)
        v = np.zeros(lay.nw)
        v[:6] = zs
        v[6] = x0[lay.x_index[0, 6]]
        g0 = np.asarray(b.fns["start_fg"](v, p)[1]).ravel()[:npt]
        prow = lay.start_rows[:npt]
        keep = np.array([nm not in ("tension_rate", "phi_max") for nm, _, _ in lay.pt])
        fin = np.isfinite(lbg[prow]) & keep
        lbg[prow] = np.where(fin, np.minimum(lbg[prow], g0 - 1e-9), lbg[prow])
        fin = np.isfinite(ubg[prow]) & keep
        ubg[prow] = np.where(fin, np.maximum(ubg[prow], g0 + 1e-9), ubg[prow])
        return x0

    # ------------------------------------------------------------------ results
    def _make_plan(self, task, xopt, T_ref, duration, rs) -> Plan:
        if self._stages:
            lay = self._built.layout
            xs = xopt[lay.x_index]
            X, U = xs[:, :6].T, xopt[lay.u_index].T
            sigma, z = xs[0, 6], xs[0, 7]
            slack = xs[0, 8:]
        else:
            X, U, sigma, z, slack = (np.asarray(a) for a in self._built.unpack(xopt))
        sigma = float(np.ravel(sigma)[0])
        N = self.options.n_intervals
        Tf = float(duration) if self.objective == "max_margin" else sigma * T_ref
        L, lim = task.payload.length, task.limits
        t = np.linspace(0.0, Tf, N + 1)
        arr = dict(t=t, x=X[0] * L, x_dot=X[1] * lim.trolley.max_velocity,
                   x_ddot=X[2] * lim.trolley.max_acceleration, l=X[3] * L,
                   l_dot=X[4] * lim.hoist.max_velocity,
                   l_ddot=X[5] * lim.hoist.max_acceleration,
                   x_jerk=U[0] * lim.trolley.max_jerk, l_jerk=U[1] * lim.hoist.max_jerk)
        plan = Plan(task, False, PlanStatus.SOLVER_ERROR, f"Ipopt: {rs}", duration=Tf,
                    **arr)
        plan.info["ipopt_status"] = rs
        plan.info["T_ref"] = T_ref
        plan.info["z"] = float(np.ravel(z)[0])
        if self.elastic:
            plan.info["slack"] = dict(zip(FAMILIES, np.ravel(slack).tolist()))
        try:
            ev = evaluate(task.payload, task.crane.trolley_height, plan.x, plan.x_dot,
                          plan.x_ddot, plan.l, plan.l_dot, plan.l_ddot)
        except ValueError:
            return plan
        for k in ("phi", "theta", "phi_dot", "theta_dot", "phi_ddot", "T", "F_i", "F_j"):
            setattr(plan, k, ev[k])
        H = task.crane.trolley_height
        ev["l"] = plan.l
        xj, lj = np.append(plan.x_jerk, 0.0), np.append(plan.l_jerk, 0.0)
        ev["T_dot"] = tension_rate(task.payload, H, plan.x, plan.x_dot, plan.x_ddot, plan.l,
                                   plan.l_dot, plan.l_ddot, xj, lj)
        plan.margins = constraint_margins(task, ev)
        plan.margins.update(limit_margins(task, plan.x, plan.l, plan.phi, plan.phi_dot))
        if self.options.stop_aware:
            plan.margins["stop"] = stop_margin(task, arr)
        tol = self.options.active_tol
        act = tol + 2 * self.options.backoff
        thr = {"side_pull": act * lim.side_pull,
               **{f: act * task.payload.length for f in _BOUND_FAMILIES}}  # bounds in L
        plan.active = {f: plan.margins[f] < thr.get(f, act) for f in plan.margins}
        for ax, alim in (("x", lim.trolley), ("l", lim.hoist)):
            nm = "trolley" if ax == "x" else "hoist"
            plan.active[f"{nm}_velocity_limit"] = np.abs(arr[f"{ax}_dot"]) > \
                (1 - tol - self.options.backoff) * alim.max_velocity
            plan.active[f"{nm}_acceleration_limit"] = np.abs(arr[f"{ax}_ddot"]) > \
                (1 - tol) * alim.max_acceleration
            jj = np.abs(arr[f"{ax}_jerk"]) > (1 - tol) * alim.max_jerk
            plan.active[f"{nm}_jerk_limit"] = np.append(jj, False)
        return plan


_COARSE_CACHE: dict = {}

_BOUND_FAMILIES = ("trolley_travel", "rope_out", "min_rope")
"""Crane-limit families imposed as state bounds (:meth:`LaydownProblem._limit_bounds`)."""


def _coarse_problem(prob: "LaydownProblem", n: int) -> "LaydownProblem":
    """A cached coarse copy of ``prob`` (same structure, ``n`` intervals, no recursion)."""
    key = (replace(prob.options, n_intervals=n, coarse_intervals=0), prob.n_scenarios,
           prob.objective, prob.elastic, prob.touchdown)
    if key not in _COARSE_CACHE:
        _COARSE_CACHE[key] = LaydownProblem(key[0], prob.n_scenarios, prob.objective,
                                            prob.elastic, prob.touchdown)
    return _COARSE_CACHE[key]


def _variant_problem(prob: "LaydownProblem", objective: str, **option_changes
                     ) -> "LaydownProblem":
    """A cached copy of ``prob`` with another objective or options (no coarse start)."""
    key = (replace(prob.options, coarse_intervals=0, **option_changes), prob.n_scenarios,
           objective, prob.elastic, prob.touchdown)
    if key not in _COARSE_CACHE:
        _COARSE_CACHE[key] = LaydownProblem(key[0], prob.n_scenarios, objective, prob.elastic,
                                            prob.touchdown)
    return _COARSE_CACHE[key]


def stop_margin(task: LaydownTask, arr: dict) -> np.ndarray:
    """Smallest force margin (m g, slip/pivot/tension, worst scenario) of the
    path-synchronous stop from each node: the accelerations become ``a - lambda v`` with
    ``lambda`` the stop rate of :func:`laydown_opt.planner.stages.stop_rate_sym`."""
    from laydown_opt.planner.stages import stop_rate_sym

    lim = task.limits
    zs = [None, arr["x_dot"] / lim.trolley.max_velocity,
          arr["x_ddot"] / lim.trolley.max_acceleration, None,
          arr["l_dot"] / lim.hoist.max_velocity, arr["l_ddot"] / lim.hoist.max_acceleration]
    lam = stop_rate_sym(zs, lim.trolley.max_velocity / lim.trolley.max_acceleration,
                        lim.hoist.max_velocity / lim.hoist.max_acceleration, np.sqrt,
                        lim.trolley.max_velocity / lim.trolley.max_jerk,
                        lim.hoist.max_velocity / lim.hoist.max_jerk)
    worst = np.full(arr["x"].shape, np.inf)
    for sc in task.payload.scenarios():
        ev = evaluate(sc, task.crane.trolley_height, arr["x"], arr["x_dot"],
                      arr["x_ddot"] - lam * arr["x_dot"], arr["l"], arr["l_dot"],
                      arr["l_ddot"] - lam * arr["l_dot"])
        m = constraint_margins(task, ev, sc)
        worst = np.minimum.reduce([worst, m["slip"], m["pivot"], m["tension"]])
    return worst


_STAT_KEYS = ("nlp_f", "nlp_g", "nlp_grad", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")


def _count_guarded(info: dict, r, budget: float | None = None) -> None:
    """Add one guarded or raced solver call (a :class:`.guard.GuardResult`) to
    ``info["guard"]``: calls, forked ones, the parent-side overhead, the budget set, and
    the calls stopped by a budget, the wall cap or a crash (not those a race stopped
    because another contender won)."""
    g = info.setdefault("guard", {"solves": 0, "forked": 0, "killed": 0, "overhead": 0.0,
                                  "budgets": []})
    g["solves"] += 1
    g["forked"] += int(r.forked)
    g["overhead"] += r.overhead
    if budget is not None:
        g["budgets"].append(round(budget, 3))
    if r.killed and "another solve of the race" not in r.reason:
        g["killed"] += 1


def _record_stats(info: dict, solver: str, st: dict, wall: float) -> None:
    """Add one solve's timings to ``info["solver_stats"]``: wall time of the solver call in
    total, in the NLP function evaluations (the sum of ``t_wall_nlp_*``) and the rest (the
    solver's own linear algebra and bookkeeping), iterations, per back-end."""
    d = info.setdefault("solver_stats", {}).setdefault(
        solver, {"solves": 0, "iter": 0, "t_wall_total": 0.0, "t_wall_eval": 0.0})
    tot = float(wall)
    ev = sum(float(st.get(f"t_wall_{k}", 0.0) or 0.0) for k in _STAT_KEYS)
    d["solves"] += 1
    d["iter"] += int(st.get("iter_count", 0) or 0)
    d["t_wall_total"] += tot
    d["t_wall_eval"] += ev
    d["t_wall_solver"] = d["t_wall_total"] - d["t_wall_eval"]


FATROP_TOL_FACTOR = 0.1
"""FATROP's ``tol`` is this times ``SolverOptions.tol`` (see ``_stage_solver``)."""

RACE_ORDER = ("fatrop warm", "cold", "ipopt warm")
"""Contenders of a warm re-solve's race with FATROP, the first ``max(2, cores)`` of them
(``LaydownProblem._race_warm_cold``).  ``python benchmarks/race.py`` on 2 cores, N = 100,
medians of 6, ratio to the cold solve of the changed task (ingot 0.43-0.45 s, wooden box
1.25-1.32 s cold; benchmarks/results/race_issue12.txt):

=====================  ===========  ==========  ===========  ==========
warm re-solve          ingot v_h    ingot mu    wooden v_h   wooden mu
=====================  ===========  ==========  ===========  ==========
race off (capped)      1.79         1.48        0.34         0.28
FATROP warm + cold     0.88         0.86        0.31         0.30
Ipopt warm + cold      1.07         1.50        0.86         0.064
all three              1.36         1.75        0.51         0.10
=====================  ===========  ==========  ===========  ==========

(v_h: hoist speed -5 %; mu: static friction -5 %.)  Ipopt's warm start takes the
multipliers (0 iterations after the friction change) but is slow after a speed change;
three contenders on two cores slow each other, so Ipopt's joins from a third core on."""


def _bucket(n: int) -> int:
    """An iteration cap rounded up to a multiple of 4 (few solver instances per problem)."""
    return int(4 * math.ceil(n / 4))


def _large_change(old: LaydownTask, new: LaydownTask, solver: str = "ipopt") -> str:
    """What changed too much for a warm re-solve ('' when nothing did): a relative change of
    a geometric length above WARM_GEOMETRY_TOL or an angle of the manoeuvre above
    WARM_ANGLE_TOL moves the whole path, and a warm start then costs more than cold.  With
    Ipopt, a change of a drive limit too: the time-optimal plan rides those limits, the
    active set moves, and Ipopt's warm re-solve (barrier 1e-6 at the old optimum) measured
    38 + 13 iterations against a cold solve's 29 + 17 (ingot, hoist v_max -5 %), where
    FATROP's took 27 + 15 against 41 + 18 (docs/planner.md)."""
    out = []
    if solver == "ipopt":
        for nm in ("trolley", "hoist"):
            a, b = getattr(old.limits, nm), getattr(new.limits, nm)
            for q in ("max_velocity", "max_acceleration", "max_jerk"):
                if getattr(a, q) != getattr(b, q):
                    out.append(f"limits.{nm}.{q} changed (Ipopt's warm re-solve is no "
                               "faster than cold when the limit-riding active set moves)")
    for what, a, b in (("payload.length", old.payload.length, new.payload.length),
                       ("payload.com_distance", old.payload.com_distance,
                        new.payload.com_distance),
                       ("crane.trolley_height", old.crane.trolley_height,
                        new.crane.trolley_height)):
        rel = abs(b - a) / max(abs(a), 1e-12)
        if rel > WARM_GEOMETRY_TOL:
            out.append(f"{what} by {100 * rel:.3g} % > {100 * WARM_GEOMETRY_TOL:g} %")
    for what in ("phi_start", "phi_end", "theta_start"):
        d = abs(getattr(new.laydown, what) - getattr(old.laydown, what))
        if d > WARM_ANGLE_TOL:
            out.append(f"laydown.{what} by {math.degrees(d):.3g} deg > "
                       f"{math.degrees(WARM_ANGLE_TOL):g} deg")
    return "; ".join(out)


_STATE_KEYS = ("x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot")


def _start_task(task: LaydownTask, from_state: dict):
    """Validate a mid-motion state; returns (the task re-started at its phi and theta,
    {"state": the full state, "task": that task})."""
    from crane_core.config import ConfigError

    if not isinstance(from_state, dict):
        raise ConfigError("from_state", from_state, "must be a dict with keys x, l (m) and "
                          "optionally x_dot, l_dot (m/s), x_ddot, l_ddot (m/s^2)")
    extra = sorted(set(from_state) - set(_STATE_KEYS) - {"t"})
    if extra:
        raise ConfigError(f"from_state.{extra[0]}", from_state[extra[0]],
                          "unknown key; valid: " + ", ".join(_STATE_KEYS))
    st = {}
    for k in _STATE_KEYS:
        if k in ("x", "l") and k not in from_state:
            raise ConfigError(f"from_state.{k}", None, "is required (m)")
        v = from_state.get(k, 0.0)
        try:
            v = float(np.asarray(v, float).reshape(()))
        except (TypeError, ValueError):
            raise ConfigError(f"from_state.{k}", v, "must be a finite number") from None
        if not math.isfinite(v):
            raise ConfigError(f"from_state.{k}", v, "must be a finite number")
        st[k] = v
    lim = task.limits
    for k, ax, what, unit in (("x_dot", lim.trolley, "max_velocity", "m/s"),
                              ("x_ddot", lim.trolley, "max_acceleration", "m/s^2"),
                              ("l_dot", lim.hoist, "max_velocity", "m/s"),
                              ("l_ddot", lim.hoist, "max_acceleration", "m/s^2")):
        cap = getattr(ax, what) * (1 + 1e-9)
        if abs(st[k]) > cap:
            nm = "trolley" if k[0] == "x" else "hoist"
            raise ConfigError(f"from_state.{k}", st[k],
                              f"must lie within +-{getattr(ax, what):g} {unit} "
                              f"(limits.{nm}.{what})")
    L, H = task.payload.length, task.crane.trolley_height
    if st["l"] <= 0:
        raise ConfigError("from_state.l", st["l"], "must be > 0 m")
    D = math.hypot(st["x"], H)
    if not reachable(np.array([st["x"]]), np.array([st["l"]]), L, H)[0]:
        raise ConfigError("from_state.l", st["l"],
                          f"with from_state.x = {st['x']:g} m the pivot geometry closes only "
                          f"for l in ({abs(D - L):.6g}, {D + L:.6g}) m (crane height "
                          f"{H:g} m, payload length {L:g} m)")
    phi, theta = (float(a) for a in angles_from_config(st["x"], st["l"], L, H))
    ld = task.laydown
    if not phi < ld.phi_end - 1e-6:
        raise ConfigError("from_state.x", st["x"],
                          f"the state's phi = {math.degrees(phi):.6g} deg must lie below "
                          f"laydown.phi_end_deg = {math.degrees(ld.phi_end):g} (with "
                          f"from_state.l = {st['l']:g} m)")
    if not phi > ld.theta_margin:
        raise ConfigError("from_state.x", st["x"],
                          f"the state's phi = {math.degrees(phi):.6g} deg must lie above "
                          f"laydown.theta_margin_deg = {math.degrees(ld.theta_margin):g}")
    try:
        t2 = replace(task, laydown=replace(ld, phi_start=phi, theta_start=theta))
    except Exception as e:  # the re-started task is validated like any task
        from crane_core.config import ConfigError as CE

        if isinstance(e, CE):
            raise ConfigError("from_state.x", st["x"],
                              f"the state (phi = {math.degrees(phi):.4g} deg, theta = "
                              f"{math.degrees(theta):.4g} deg) is not a valid start: "
                              f"{e}") from None
        raise
    return t2, {"state": st, "task": t2, "phi": phi, "theta": theta}


def _state_violations(task: LaydownTask, st: dict, options) -> dict:
    """Families whose task margin (worst payload scenario) is negative at the state."""
    bad = {}
    for sc in task.payload.scenarios():
        ev = evaluate(sc, task.crane.trolley_height, np.array([st["x"]]),
                      np.array([st["x_dot"]]), np.array([st["x_ddot"]]),
                      np.array([st["l"]]), np.array([st["l_dot"]]),
                      np.array([st["l_ddot"]]))
        m = constraint_margins(task, ev, sc)
        for f in FAMILIES:
            if f in m:
                v = float(np.min(m[f]))
                if v < -options.dense_tol:
                    bad[f] = min(v, bad.get(f, v))
    return bad


def _tail_guess(plan: Plan, st: dict) -> dict:
    """The part of ``plan`` after the instant closest to the state, from t = 0, its first
    node replaced by the state: a primal guess for a re-plan from that state."""
    T = float(plan.t[-1])
    tq = np.linspace(0.0, T, 40 * (plan.t.size - 1) + 1)
    s = plan.state_at(tq)
    L = plan.task.payload.length
    lim = plan.task.limits
    d = (((s["x"] - st["x"]) / L) ** 2 + ((s["l"] - st["l"]) / L) ** 2
         + ((s["x_dot"] - st["x_dot"]) / lim.trolley.max_velocity) ** 2 * 1e-2
         + ((s["l_dot"] - st["l_dot"]) / lim.hoist.max_velocity) ** 2 * 1e-2)
    t0 = float(tq[int(np.argmin(d))])
    n = max(plan.t.size - 1, 8)
    tn = np.linspace(t0, T, n + 1) if T - t0 > 1e-6 else np.linspace(t0, t0 + 1e-3, n + 1)
    g = _resample(plan.to_dict(), tn)
    g["t"] = tn - t0
    for k in _STATE_KEYS:
        g[k] = np.asarray(g[k], float).copy()
        g[k][0] = st[k]
    g["T_ref"], g["offsets"] = None, None
    return g


def _status(solver: str, stats: dict) -> str:
    """The solver's return status in Ipopt's vocabulary (FATROP returns an integer)."""
    rs = stats.get("return_status", "")
    if solver == "ipopt":
        return rs
    if stats.get("success"):
        return "Solve_Succeeded"
    return f"FATROP_status_{rs}"


def _local_violations(plan, o, evaluated) -> dict:
    from laydown_opt.planner.dense import dense_violations_local

    return dense_violations_local(plan, o, evaluated)


_SLACK_TIGHTENED = FAMILIES
"""Families whose failing intervals are tightened by their rows' slack and doubled on a
repeat (:meth:`LaydownProblem._tighten_local`): the model's families, whose bounds are
constant or vary slowly within an interval.  The touch-down cap (a crane-limit family)
rises by ``TOUCHDOWN_RAMP`` (10 m/s per m) above its band, so its rows' slack at the
collocation points says nothing about the kink between them; it keeps the plain 1.5 x
violation."""


def _row_slack(g, lbg, ubg) -> np.ndarray:
    """Distance of each row's value to its nearer finite bound (inf for a free row)."""
    with np.errstate(invalid="ignore"):
        lo = np.where(np.isfinite(lbg), g - lbg, np.inf)
        hi = np.where(np.isfinite(ubg), ubg - g, np.inf)
    return np.maximum(np.minimum(lo, hi), 0.0)


def _converged(rs: str) -> bool:
    return rs in ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def _resample(plan_like: dict, tn: np.ndarray) -> dict:
    out = {"t": tn}
    for ax in ("x", "l"):
        p, v, a, j = cubic_state(plan_like["t"], plan_like[ax], plan_like[f"{ax}_dot"],
                                 plan_like[f"{ax}_ddot"], plan_like[f"{ax}_jerk"], tn)
        out.update({ax: p, f"{ax}_dot": v, f"{ax}_ddot": a})
        mid = 0.5 * (tn[1:] + tn[:-1])
        out[f"{ax}_jerk"] = cubic_state(plan_like["t"], plan_like[ax], plan_like[f"{ax}_dot"],
                                        plan_like[f"{ax}_ddot"], plan_like[f"{ax}_jerk"],
                                        mid)[3]
    return out


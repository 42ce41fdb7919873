"""The lay-down OCP as stages: small per-stage functions and the row layout they produce.

Every interval k of the transcription is one stage with

* states ``x_k = [zs (6), sigma, z, slack (5, elastic only)]``: the scaled motor state
  ``zs = [x/L, x_dot/vx, x_ddot/ax, l/L, l_dot/vl, l_ddot/al]`` and copies of the free
  horizon factor ``sigma``, the margin variable ``z`` (``max_margin``) and the family slacks
  (diagnosis), carried from stage to stage by ``q_{k+1} = q_k`` so that the NLP has the
  banded structure a Riccati solver (FATROP) exploits;
* controls ``u_k = [x_jerk / jx, l_jerk / jl]``;
* the gap ``x_{k+1} - F(x_k, u_k) = 0`` (the exact cubic of a constant jerk), the path
  rows at the ``degree`` collocation points of the interval (without the motor velocities),
  the tension-rate rows at the interval's start and the two velocity-hull rows that bound
  each motor velocity on the whole interval (:func:`velocity_hull_rows`), in that order.

Three block types make the whole NLP: ``interval`` (on ``[w_k, x_{k+1}]``, mapped over the
N intervals), ``start`` (on ``w_0``: the path rows at t = 0 and the start conditions) and
``end`` (on ``x_N``: phi = phi_end and rest).  Each block provides four functions of its
local variables ``v`` and the parameter vector ``p``: ``fg`` (objective part, rows), ``jac``
(sparse Jacobian of the rows), ``grad`` (objective gradient) and ``hess`` (Hessian of the
block's Lagrangian); :mod:`.transcription` assembles the global NLP functions from them and
:mod:`.compiled` turns them into C.  Nothing here depends on N (``1/N`` is a parameter), so
one compiled library serves every mesh.

The row layout (:func:`point_rows`) is plain Python, so a process that loads the compiled
library does no symbolic work at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from laydown_opt.config import G as _G
from laydown_opt.model.constraints import FAMILIES, TOUCHDOWN_RAMP
from laydown_opt.planner.options import ELASTIC_WEIGHT as _ELASTIC_WEIGHT
from laydown_opt.planner.options import PHI_OVERSHOOT as _PHI_OVERSHOOT

# parameter vector layout (one flat vector; the scenario block is repeated n_scen times)
P_GLOBAL = ["h_over_L", "g_over_L", "side_pull", "theta_margin", "fj_min", "t_min",
            "vx", "ax", "jx", "vl", "al", "jl", "phi_start", "theta_start", "phi_end",
            "T_ref", "w_smooth", "T_fixed", "inv_N", "tr_delta", "ea_mL", "falls", "extra_L",
            "backoff"] + [f"off_{f}" for f in FAMILIES] + ["off_stop"] + [
            "length", "td_speed", "td_band"]  # touch-down family (issue 14): m, m/s, m
P_SCEN = ["mu_eff", "rho", "kappa"]

ELASTIC_FAMILIES = FAMILIES
"""Families with a slack in the diagnosis NLP (one slack each)."""

STOP_EPS = 1e-3
"""Regularisation of the path-stop model, s: stops shorter than about this are ignored."""
TOUCHDOWN_SMOOTH = 2e-3
"""m.  Rounding of the ramp's corner at the band edge (the rounded cap is never above the
piecewise-linear one, so the rows are never laxer than the family)."""
STOP_P = 8
"""Exponent of the generalised mean that bounds the binding drive's stop rate (see
:func:`stop_rate_sym`); the bound is at most 2^(1/8) = 1.09 times the true rate."""


@dataclass(frozen=True)
class Structure:
    """What decides the stage functions (the compiled-cache key, with the sources)."""

    degree: int
    scheme: str
    n_scen: int
    objective: str
    elastic: bool
    stop_aware: bool
    touchdown: bool = False

    @property
    def n_q(self) -> int:
        return 2 + (len(ELASTIC_FAMILIES) if self.elastic else 0)

    @property
    def nx(self) -> int:
        return 6 + self.n_q

    def tag(self) -> str:
        return (f"d{self.degree}{self.scheme[0]}s{self.n_scen}{self.objective[:2]}"
                f"{'e' if self.elastic else ''}{'S' if self.stop_aware else ''}"
                f"{'T' if self.touchdown else ''}")


def point_rows(s: Structure) -> list[tuple[str, float, float]]:
    """(name, lower, upper) of the rows at one constraint point (bounds before tightening).

    ``name`` is a family of :data:`FAMILIES`, ``"stop"``, or one of ``reach``, ``phi_max``,
    ``trolley_velocity``, ``hoist_velocity``.  Margin rows are ``>= 0``.
    """
    inf = math.inf
    rows = [("reach", -1 + 1e-9, 1 - 1e-9), ("phi_max", -inf, 0.0),
            ("trolley_velocity", -1.0, 1.0), ("hoist_velocity", -1.0, 1.0)]
    if s.elastic:  # two margin rows, each with the family's slack
        rows += [("side_pull", 0.0, inf), ("side_pull", 0.0, inf)]
    else:  # one ranged row, theta itself: its bounds +-side_pull are set per task
        rows += [("side_pull", -inf, inf)]
    rows += [("stable", 0.0, inf)]
    for _ in range(s.n_scen):
        rows += [("slip", 0.0, inf), ("slip", 0.0, inf), ("pivot", 0.0, inf),
                 ("tension", 0.0, inf), ("tension_rate", 0.0, inf),
                 ("tension_rate", 0.0, inf)]
        if s.stop_aware:
            rows += [("stop", 0.0, inf), ("stop", 0.0, inf), ("stop", 0.0, inf),
                     ("stop", 0.0, inf)]
    if s.touchdown:  # crane-limit family (issue 14), last in the point's rows
        rows += [("touchdown_speed", 0.0, inf), ("touchdown_speed", 0.0, inf)]
    return rows


def interval_start_rows(s: Structure) -> list[tuple[str, float, float]]:
    """Rows at the start of each interval with that interval's jerk: dT/dt jumps with the
    jerk at every node, so the tension rate is checked on both sides of each node."""
    return [r for r in point_rows(s) if r[0] == "tension_rate"]


VELOCITY_ROWS = ("trolley_velocity", "hoist_velocity")


def side_pull_bounds(side_pull: float, backoff: float, offset: float = 0.0) -> float:
    """Half-width (rad) of the ranged side-pull row ``-w <= theta <= w`` of a structure
    without slacks: ``side_pull (1 - b) - offset``, the bound the two margin rows
    ``side_pull (1 - b) - offset -+ theta >= 0`` of the elastic structure impose."""
    return side_pull * (1.0 - backoff) - offset


def interval_point_rows(s: Structure) -> list[tuple[str, float, float]]:
    """Rows at each collocation point of an interval: :func:`point_rows` without the motor
    velocities, which :func:`velocity_hull_rows` bound on the whole interval instead."""
    return [r for r in point_rows(s) if r[0] not in VELOCITY_ROWS]


def velocity_hull_rows(s: Structure) -> list[tuple[str, float, float]]:
    """One row per motor: the middle Bernstein coefficient of the interval's velocity.

    Within an interval the jerk is constant, so each motor velocity is the quadratic
    ``v(t) = B0 (1-s)^2 + 2 B1 s (1-s) + B2 s^2`` (``s = t / h``) with ``B0 = v_k``,
    ``B1 = v_k + a_k h / 2`` and ``B2 = v_{k+1}``, and it lies in the convex hull of its
    coefficients.  The node velocities are variable bounds, so ``|B1| <= 1`` (scaled, with
    the back-off) bounds the velocity at every instant of the interval, not only at the
    collocation points (where the optimum used to bulge up to 5 % above the limit between
    them, which the dense check then refined to 2N).  The bound is exact when the velocity
    peaks at a node (the acceleration reaching 0 there, as it does when a time-optimal motion
    meets its speed limit) and conservative by the bulge when it peaks inside."""
    return [(nm, -1.0, 1.0) for nm in VELOCITY_ROWS]


START_ROWS = ["start", "start", "start_rest", "start_rest", "start_rest", "start_rest"]
END_ROWS = ["end", "end_rest", "end_rest", "end_rest", "end_rest"]


def stop_rate_sym(zs, cx, cl, sqrt, dx=None, dl=None):
    """Largest path-deceleration rate lambda (1/s, >= 0) the drive accelerations allow.

    A path-synchronous stop keeps the path and replaces the path acceleration: with time as
    the path parameter the commanded accelerations become ``a - lambda v`` (both axes, one
    lambda).  Axis i stays within its acceleration limit while
    ``lambda <= mu_i = (1 + a_i sgn v_i / A_i) / (c_i |v_i| / V_i)``, ``c_i = V_i / A_i``; the
    stop the drives can do is ``lambda* = min_i mu_i``.  The constraint uses the smooth
    generalised mean ``n^(1/p) (sum_k rho_k^p + eps^p)^(-1/p)`` of the ``n`` rates
    ``1 / rho_k``, which is never below ``lambda*`` (at most ``n^(1/p)`` above it, 9 % for
    two rates and p = 8): the forces are affine in the accelerations, so a safe stop at this
    larger rate keeps every slower stop safe too.

    With ``dx, dl`` (``d_i = V_i / J_i``, s^2) the jerk limits bound the rate too: the
    coordinated stop (:func:`laydown_opt.drive.stops.coordinated_stops`) changes ``r'`` by at
    most ``J = min_i J_i / max|v_i|`` per second and keeps ``|r'| <= sqrt(J r)``, so its rate
    never exceeds ``sqrt(J_i / |v_i|)`` for any axis at any instant (``max|v_i| >= |v_i|``):
    ``rho = sqrt(|v_i| / J_i)`` joins the mean.  Near rest (``v -> 0``) the acceleration
    rate grows like ``1/|v|`` but the jerk rate only like ``1/sqrt|v|``: the model no longer
    demands that an instantaneous full deceleration from rest be safe, which no jerk-limited
    drive can do.
    """
    out = []
    for v, a, c in ((zs[1], zs[2], cx), (zs[4], zs[5], cl)):
        sg = v / sqrt(v * v + 1e-6)
        out.append((c * v) / (1 + a * sg + 1e-9))
    if dx is not None:
        for v, d in ((zs[1], dx), (zs[4], dl)):
            out.append(sqrt(sqrt(v * v + 1e-12) * d))
    p = STOP_P
    n = len(out)
    return n ** (1 / p) * (sum(r ** p for r in out) + STOP_EPS ** p) ** (-1 / p)


def build_functions(s: Structure) -> dict:
    """The SX block functions (name -> casadi.Function); see the module notes."""
    import casadi as ca

    from laydown_opt.model.dynamics import forces_sym
    from laydown_opt.model.geometry import (angle_accelerations_sym, angle_rates_sym,
                                            angles_from_config_sym)
    from laydown_opt.model.rope import rocking_omega_squared

    n_p = len(P_GLOBAL) + len(P_SCEN) * s.n_scen
    P = ca.SX.sym("p", n_p)
    pg = {k: P[i] for i, k in enumerate(P_GLOBAL)}
    scen = [{k: P[len(P_GLOBAL) + len(P_SCEN) * i + j] for j, k in enumerate(P_SCEN)}
            for i in range(s.n_scen)]
    scale = ca.vertcat(1.0, pg["vx"], pg["ax"], 1.0, pg["vl"], pg["al"])
    jscale = ca.vertcat(pg["jx"], pg["jl"])
    h_L, gl, bo = pg["h_over_L"], pg["g_over_L"], pg["backoff"]
    nx, nq = s.nx, s.n_q

    def point_expr(zs, q, uk):
        """Rows at one constraint point (layout of :func:`point_rows`); symbolic inputs."""
        st = zs * scale
        xn, xd, xdd, ln, ld, ldd = (st[i] for i in range(6))
        phi, theta = angles_from_config_sym(xn, ln, 1.0, h_L, clip_margin=1e-7)
        D = ca.sqrt(xn**2 + h_L**2)
        phid, thetad = angle_rates_sym(phi, theta, ln, xd, ld, 1.0)
        phidd, _ = angle_accelerations_sym(phi, theta, phid, thetad, ln, ld, xdd, ldd, 1.0)
        zvar = q[1]
        slack = {f: q[2 + i] for i, f in enumerate(ELASTIC_FAMILIES)} if s.elastic else {}

        def fam(f, expr, with_z=False):
            if s.objective == "max_margin" and with_z:
                expr = expr - zvar
            if f in slack:
                expr = expr + slack[f]
            return expr

        rows = [(1.0 + D**2 - ln**2) / (2 * D), phi - pg["phi_end"] - _PHI_OVERSHOOT,
                zs[1], zs[4]]
        if s.elastic:
            sp_eff = pg["side_pull"] * (1 - bo) - pg["off_side_pull"]
            rows += [fam("side_pull", sp_eff - theta), fam("side_pull", sp_eff + theta)]
        else:
            # |theta| <= side_pull (1 - b) as one ranged row (side_pull_bounds): one KKT row
            # less per constraint point than the two margin halves, the same feasible set
            rows += [theta]
        rows += [fam("stable", phi - theta - pg["theta_margin"] - pg["off_stable"] - bo)]
        # state derivative along the cubic (the interval's jerk): exact dT/dt
        stdot = ca.vertcat(xd, xdd, uk[0] * pg["jx"], ld, ldd, uk[1] * pg["jl"])
        if s.stop_aware:
            lam = stop_rate_sym(zs, pg["vx"] / pg["ax"], pg["vl"] / pg["al"], ca.sqrt,
                                pg["vx"] / pg["jx"], pg["vl"] / pg["jl"])
            xdd_s, ldd_s = xdd - lam * xd, ldd - lam * ld
            phidd_s, _ = angle_accelerations_sym(phi, theta, phid, thetad, ln, ld, xdd_s,
                                                 ldd_s, 1.0)
        for sc in scen:
            T, Fi, Fj = forces_sym(phi, phid, phidd, theta, 1.0, 1.0, sc["rho"], sc["kappa"],
                                   gl)
            T, Fi, Fj = T / gl, Fi / gl, Fj / gl  # units of m g
            rows += [fam("slip", sc["mu_eff"] * (Fj - bo) - Fi - pg["off_slip"], True),
                     fam("slip", sc["mu_eff"] * (Fj - bo) + Fi - pg["off_slip"], True),
                     fam("pivot", Fj - pg["fj_min"] - pg["off_pivot"] - bo, True),
                     fam("tension", T - pg["t_min"] - pg["off_tension"] - bo, True)]
            # dynamic-load family: |dT/dt| <= delta m g omega (units of m g / s)
            Tdot = ca.jtimes(T, zs, stdot / scale)
            k_m = pg["falls"] ** 2 * pg["ea_mL"] / (pg["falls"] * ln + pg["extra_L"])
            om2 = rocking_omega_squared(k_m, phi, theta, ln, T * gl, 1.0, 1.0, sc["rho"],
                                        sc["kappa"], sin=ca.sin, cos=ca.cos)
            # rocking_omega_squared uses G; in L units with m = 1 the gravity term is g/L:
            om2 = om2 + sc["rho"] * ca.cos(phi) * (_G - gl) / sc["kappa"]
            omega = ca.sqrt(ca.fmax(om2, 1e-9))
            cap = pg["tr_delta"] * omega * (1 - bo) - pg["off_tension_rate"]
            rows += [fam("tension_rate", cap - Tdot), fam("tension_rate", cap + Tdot)]
            if s.stop_aware:
                Ts, Fis, Fjs = forces_sym(phi, phid, phidd_s, theta, 1.0, 1.0, sc["rho"],
                                          sc["kappa"], gl)
                Ts, Fis, Fjs = Ts / gl, Fis / gl, Fjs / gl
                off = pg["off_stop"]
                rows += [sc["mu_eff"] * (Fjs - bo) - Fis - off,
                         sc["mu_eff"] * (Fjs - bo) + Fis - off,
                         Fjs - pg["fj_min"] - off - bo, Ts - pg["t_min"] - off - bo]
        if s.touchdown:
            # touch-down (issue 14), m/s: L |phi_dot| <= cap, the cap touchdown_speed_max
            # within the band of the end height and rising by TOUCHDOWN_RAMP per m above it
            L = pg["length"]
            above = L * (ca.cos(phi) - ca.cos(pg["phi_end"])) - pg["td_band"]
            e = TOUCHDOWN_SMOOTH
            ramp = 0.5 * (above + ca.sqrt(above**2 + e**2) - e)
            cap = pg["td_speed"] * (1 - bo) + TOUCHDOWN_RAMP * ramp
            rows += [cap - L * phid, cap + L * phid]
        return ca.vertcat(*rows)

    zs_s, q_s, u_s = ca.SX.sym("zs", 6), ca.SX.sym("q", nq), ca.SX.sym("u", 2)
    fpt = ca.Function("pt", [zs_s, q_s, u_s, P], [ca.cse(point_expr(zs_s, q_s, u_s))])

    def point(zs, q, uk):
        return fpt(zs, q, uk, P)

    import numpy as np

    taus = np.asarray(ca.collocation_points(s.degree, s.scheme), float)
    w = ca.SX.sym("w", nx + 2)
    xnext = ca.SX.sym("xn", nx)
    zs, q, uk = w[:6], w[6:nx], w[nx:]
    sk, jk = zs * scale, uk * jscale
    Tf = pg["T_fixed"] if s.objective == "max_margin" else q[0] * pg["T_ref"]
    h = Tf * pg["inv_N"]

    def cubic(dt):
        out = []
        for a, j in ((0, jk[0]), (3, jk[1])):
            p0, v0, a0 = sk[a], sk[a + 1], sk[a + 2]
            out += [p0 + v0 * dt + a0 * dt**2 / 2 + j * dt**3 / 6,
                    v0 + a0 * dt + j * dt**2 / 2, a0 + j * dt]
        return ca.vertcat(*out) / scale

    gap = xnext - ca.vertcat(cubic(h), q)
    tr_idx = [i for i, r in enumerate(point_rows(s)) if r[0] == "tension_rate"]
    in_idx = [i for i, r in enumerate(point_rows(s)) if r[0] not in VELOCITY_ROWS]
    # middle Bernstein coefficients of the two velocity quadratics (velocity_hull_rows)
    hull = ca.vertcat(zs[1] + zs[2] * (pg["ax"] / pg["vx"]) * h / 2,
                      zs[4] + zs[5] * (pg["al"] / pg["vl"]) * h / 2)
    path = ca.vertcat(*[point(cubic(t * h), q, uk)[in_idx] for t in taus],
                      point(zs, q, uk)[tr_idx], hull)
    if s.objective == "smooth":
        # (T_f + w int |u|^2 dt) / T_ref: the jerk integral of the scaled jerks u = j / j_max
        # (h = sigma T_ref / N), so w trades seconds for jerk (docs/planner.md, objectives)
        f_int = pg["w_smooth"] * ca.sumsqr(uk) * pg["inv_N"] * q[0]
    else:  # a small regulariser: mean |u|^2, weight options.smooth_weight
        f_int = pg["w_smooth"] * ca.sumsqr(uk) * pg["inv_N"]

    # start block: the path rows at t = 0 and the start conditions
    ps, ts = pg["phi_start"], pg["theta_start"]
    l0 = (h_L - ca.cos(ps)) / ca.cos(ts)
    x0 = ca.sin(ps) + l0 * ca.sin(ts)
    g_start = ca.vertcat(point(zs, q, uk), zs[0] - x0, zs[3] - l0, zs[1], zs[2], zs[4], zs[5])
    if s.objective == "max_margin":
        f_start = -q[1]
    else:
        f_start = q[0]
    if s.elastic:
        f_start = f_start + _ELASTIC_WEIGHT * ca.sum1(q[2:])
    # end block: phi = phi_end at rest
    xe = ca.SX.sym("xe", nx)
    phiN, _ = angles_from_config_sym(xe[0], xe[3], 1.0, h_L)
    g_end = ca.vertcat(phiN - pg["phi_end"], xe[1], xe[2], xe[4], xe[5])

    blocks = {"interval": (ca.vertcat(w, xnext), f_int, ca.vertcat(gap, path)),
              "start": (w, f_start, g_start),
              "end": (xe, ca.SX(0), g_end)}
    out = {}
    lf = ca.SX.sym("lam_f")
    for name, (v, f, g) in blocks.items():
        g = ca.cse(g)
        lam = ca.SX.sym("lam", g.numel())
        out[f"{name}_fg"] = ca.Function(f"{name}_fg", [v, P], [f, g], ["v", "p"], ["f", "g"])
        out[f"{name}_jac"] = ca.Function(f"{name}_jac", [v, P], [ca.cse(ca.jacobian(g, v))],
                                         ["v", "p"], ["jac"])
        out[f"{name}_grad"] = ca.Function(f"{name}_grad", [v, P],
                                          [ca.densify(ca.gradient(f, v))], ["v", "p"],
                                          ["grad"])
        hl, gl = ca.hessian(lf * f + ca.dot(lam, g), v)
        # the block Lagrangian's gradient comes with its Hessian at almost no cost; FATROP
        # asks for both in one call, and assembling it here saves re-evaluating the
        # Jacobian for J^T lam (transcription.assemble)
        out[f"{name}_hess"] = ca.Function(f"{name}_hess", [v, P, lf, lam],
                                          [ca.cse(hl), ca.densify(gl)],
                                          ["v", "p", "lam_f", "lam"], ["hess", "grad_lag"])
    return out


FUNCTION_NAMES = [f"{b}_{k}" for b in ("interval", "start", "end")
                  for k in ("fg", "jac", "grad", "hess")]


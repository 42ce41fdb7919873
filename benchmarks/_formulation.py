"""The lay-down OCP written a second and third time, in rockit-meco and in plain CasADi Opti.

Only for ``benchmarks/plan_speed.py``: the point is to time the same problem through
other tools, so the formulation follows the one described in ``laydown_opt/planner/problem.py``'s
module docstring (the planner's own code is not reused):

* states ``x/L, x_dot/v_x, x_ddot/a_x, l/L, l_dot/v_l, l_ddot/a_l`` (each motor state in
  units of its own limit), controls the two jerks in units of their limits, on N
  intervals of equal length; free final time ``T_f = sigma * T_ref`` on a normalised
  horizon [0, 1] with ``T_ref`` the duration of the planner's initial guess;
* constraints at the start node and the degree-3 Radau collocation points of every
  interval, written with :func:`laydown_opt.model.geometry.angles_from_config_sym`,
  :func:`~laydown_opt.model.geometry.angle_rates_sym`,
  :func:`~laydown_opt.model.geometry.angle_accelerations_sym` and
  :func:`laydown_opt.model.dynamics.forces_sym`: reachability (law-of-cosines argument inside
  (-1, 1)), phi <= phi_end + 0.25 deg, motor velocities, |theta| <= side pull, the stable
  branch with its margin, no slip (two smooth halves), pivot force, tension, each with the
  planner's back-off of 1e-3 (m g or rad; relative for the side pull);
* start at rest at (phi_start, theta_start), end at rest with phi = phi_end;
* cost ``sigma + 1e-3 * sum(u^2) / N``;
* the same starting point (:func:`laydown_opt.initial_guess` along the precheck's band).

rockit uses its DirectCollocation (degree 3, Radau; a cubic solves the jerk chain
exactly, so this equals the planner's exact transition) with the path constraints on
``grid="integrator_roots"``; Opti imposes the exact cubic transition directly.  Both
are solved by Ipopt (MUMPS) with the planner's tolerances (tol 1e-7, acceptable 1e-5,
adaptive mu) and ``expand=True``, the usual choice for these tools.  The payload's
``mu_static`` and the hoist velocity limit are parameters (``set_value`` / new solve,
no rebuild), so a parameter change can be re-solved on the built problem.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from laydown_opt import precheck
from laydown_opt.config import G
from laydown_opt.model.dynamics import forces_sym
from laydown_opt.model.geometry import (
    angle_accelerations_sym,
    angle_rates_sym,
    angles_from_config_sym,
)
from laydown_opt.planner.guess import initial_guess

BACKOFF = 1e-3
MOTOR_BACKOFF = 1e-6
OVERSHOOT = math.radians(0.25)
W_SMOOTH = 1e-3
IPOPT = {"tol": 1e-7, "acceptable_tol": 1e-5, "acceptable_iter": 5, "max_iter": 400,
         "max_wall_time": 30.0, "mu_strategy": "adaptive", "linear_solver": "mumps",
         "print_level": 0, "sb": "yes"}


def numbers(task) -> dict:
    """Normalised task values (lengths in L, forces in m g, limits per L)."""
    p, lim, mg, ld = task.payload, task.limits, task.margins, task.laydown
    L = p.length
    return dict(h=task.crane.trolley_height / L, g=G / L, side_pull=lim.side_pull,
                theta_margin=ld.theta_margin, fj_min=mg.min_pivot_force_fraction,
                t_min=mg.min_tension_fraction, vx=lim.trolley.max_velocity / L,
                ax=lim.trolley.max_acceleration / L, jx=lim.trolley.max_jerk / L,
                vl=lim.hoist.max_velocity / L, al=lim.hoist.max_acceleration / L,
                jl=lim.hoist.max_jerk / L, phi_start=ld.phi_start,
                theta_start=ld.theta_start, phi_end=ld.phi_end,
                mu_eff=mg.friction_utilisation * p.mu_static, rho=p.com_distance / L,
                kappa=p.inertia_about_pivot / (p.mass * L**2))


def path_rows(s, q):
    """Path constraints at one point as a list of (expr, lower, upper).

    ``s``: the unscaled normalised state (x/L, x_dot/L, x_ddot/L, l/L, l_dot/L, l_ddot/L)
    as six scalar expressions; ``q``: :func:`numbers` (values or symbols).
    """
    x, xd, xdd, ln, ld, ldd = s
    h = q["h"]
    phi, theta = angles_from_config_sym(x, ln, 1.0, h)
    dist = ca.sqrt(x**2 + h**2)
    cos_arg = (1.0 + dist**2 - ln**2) / (2 * dist)
    phid, thetad = angle_rates_sym(phi, theta, ln, xd, ld, 1.0)
    phidd, _ = angle_accelerations_sym(phi, theta, phid, thetad, ln, ld, xdd, ldd, 1.0)
    T, Fi, Fj = forces_sym(phi, phid, phidd, theta, 1.0, 1.0, q["rho"], q["kappa"], q["g"])
    T, Fi, Fj = T / q["g"], Fi / q["g"], Fj / q["g"]
    sp = q["side_pull"] * (1 - BACKOFF)
    inf = np.inf
    return [
        (cos_arg, -1 + 1e-9, 1 - 1e-9),
        (xd / q["vx"], -1 + BACKOFF, 1 - BACKOFF),
        (ld / q["vl"], -1 + BACKOFF, 1 - BACKOFF),
        (theta, -sp, sp),
        (phi - theta - q["theta_margin"] - BACKOFF, 0.0, inf),
        (q["mu_eff"] * (Fj - BACKOFF) - Fi, 0.0, inf),
        (q["mu_eff"] * (Fj - BACKOFF) + Fi, 0.0, inf),
        (Fj - q["fj_min"] - BACKOFF, 0.0, inf),
        (T - q["t_min"] - BACKOFF, 0.0, inf),
    ], phi


def guess(task, N):
    """Scaled node states (6, N+1), jerks (2, N) and T_ref from the planner's guess."""
    ok, _, pre = precheck(task)
    g = initial_guess(task, N, pre["theta_guess"] if ok else None)
    L, lim = task.payload.length, task.limits
    X = np.vstack([g["x"] / L, g["x_dot"] / lim.trolley.max_velocity,
                   g["x_ddot"] / lim.trolley.max_acceleration, g["l"] / L,
                   g["l_dot"] / lim.hoist.max_velocity, g["l_ddot"] / lim.hoist.max_acceleration])
    U = np.vstack([g["x_jerk"] / lim.trolley.max_jerk, g["l_jerk"] / lim.hoist.max_jerk])
    X[[1, 2, 4, 5]] = np.clip(X[[1, 2, 4, 5]], -1, 1)
    return X, np.clip(U, -1, 1), float(g["t"][-1])


def _start(q):
    l0 = (q["h"] - ca.cos(q["phi_start"])) / ca.cos(q["theta_start"])
    x0 = ca.sin(q["phi_start"]) + l0 * ca.sin(q["theta_start"])
    return float(x0), float(l0)


class RockitLaydown:
    """The OCP in rockit-meco.  ``build_time`` covers transcription and solver creation
    is measured separately as part of the first solve (rockit creates the nlpsol lazily).

    ``nodes=True``: the peer formulation of ``shared/peers/rockit_laydown.py`` (the way a
    rockit user writes it): multiple shooting with rockit's RK4 integrator (exact for the
    constant-jerk cubic) and the path constraints at the N + 1 nodes only, where the
    planner imposes them at every collocation point too (fewer rows, a weaker check)."""

    def __init__(self, task, N, nodes: bool = False):
        import rockit.direct_collocation as rdc
        from rockit import DirectCollocation, Ocp

        if not hasattr(rdc, "kron"):
            # rockit-meco 0.6.7: DirectCollocation.set_initial with a numeric array uses
            # ``kron`` without importing it (NameError); supply CasADi's.
            rdc.kron = ca.kron

        t0 = time.perf_counter()
        self.task, self.N = task, N
        q = numbers(task)
        ocp = Ocp(t0=0, T=1.0)
        zs = [ocp.state() for _ in range(6)]
        ux, ul = ocp.control(), ocp.control()
        sigma = ocp.variable()
        mu_p, vl_p = ocp.parameter(), ocp.parameter()
        q = dict(q, mu_eff=mu_p, vl=vl_p)
        self.q0 = numbers(task)
        X, U, T_ref = guess(task, N)
        self.T_ref = T_ref
        Tf = sigma * T_ref
        sx = [1.0, q["vx"], q["ax"], 1.0, vl_p, q["al"]]
        s = [z * c for z, c in zip(zs, sx)]  # normalised state
        ocp.set_der(zs[0], Tf * s[1])
        ocp.set_der(zs[1], Tf * s[2] / q["vx"])
        ocp.set_der(zs[2], Tf * ux * q["jx"] / q["ax"])
        ocp.set_der(zs[3], Tf * s[4])
        ocp.set_der(zs[4], Tf * s[5] / vl_p)
        ocp.set_der(zs[5], Tf * ul * q["jl"] / q["al"])
        rows, phi = path_rows(s, q)
        self.nodes = bool(nodes)
        grid = "control" if nodes else "integrator_roots"
        for e, lo, hi in rows:
            if np.isfinite(hi):
                ocp.subject_to(lo <= (e <= hi), grid=grid)
            else:
                ocp.subject_to(e >= lo, grid=grid)
        if not nodes:  # the start node (the collocation roots exclude tau = 0)
            for e, lo, hi in rows:
                ocp.subject_to(ocp.at_t0(e) >= lo)
                if np.isfinite(hi):
                    ocp.subject_to(ocp.at_t0(e) <= hi)
        ocp.subject_to(phi - q["phi_end"] - OVERSHOOT <= 0, grid=grid, include_last=False)
        mb = 1 - MOTOR_BACKOFF
        for z in (zs[1], zs[2], zs[4], zs[5]):
            ocp.subject_to(-mb <= (z <= mb))
        ocp.subject_to(-mb <= (ux <= mb))
        ocp.subject_to(-mb <= (ul <= mb))
        ocp.subject_to(zs[3] >= 1e-3)
        ocp.subject_to(0.05 <= (sigma <= 20.0))
        x0, l0 = _start(self.q0)
        ocp.subject_to(ocp.at_t0(zs[0]) == x0)
        ocp.subject_to(ocp.at_t0(zs[3]) == l0)
        for i in (1, 2, 4, 5):
            ocp.subject_to(ocp.at_t0(zs[i]) == 0)
            ocp.subject_to(ocp.at_tf(zs[i]) == 0)
        ocp.subject_to(ocp.at_tf(phi) == q["phi_end"])
        ocp.add_objective(sigma + W_SMOOTH / N * ocp.sum(ux**2 + ul**2))
        if nodes:
            from rockit import MultipleShooting

            ocp.method(MultipleShooting(N=N, M=1, intg="rk"))
        else:
            ocp.method(DirectCollocation(N=N, M=1, degree=3, scheme="radau"))
        ocp.solver("ipopt", {"expand": True, "print_time": False, "error_on_fail": False,
                             "ipopt": IPOPT})
        self.ocp, self.zs, self.us, self.sigma = ocp, zs, (ux, ul), sigma
        self.mu_p, self.vl_p = mu_p, vl_p
        ocp.set_value(mu_p, self.q0["mu_eff"])
        ocp.set_value(vl_p, self.q0["vl"])
        ocp._transcribe()  # rockit transcribes lazily; do it here so build_time is honest
        self.transcribe_time = time.perf_counter() - t0
        t1 = time.perf_counter()
        self.set_guess(X, U, 1.0)
        self.guess_time = time.perf_counter() - t1
        self.build_time = time.perf_counter() - t0

    def set_guess(self, X, U, sigma):
        # rockit-meco 0.6.7 cannot take numeric state arrays for DirectCollocation
        # (NameError / AttributeError in its set_initial), and a symbolic guess in ocp.t
        # costs ~6 s at N = 25; so the transcribed Opti variables are set directly:
        # nodes, collocation states (linear between nodes) and jerks.
        m = self.ocp._method
        opti = m.opti
        X = np.asarray(X, float)
        opti.set_initial(ca.hcat(m.X), X)
        if self.nodes:
            opti.set_initial(ca.hcat(m.U), np.asarray(U, float))
            self.ocp.set_initial(self.sigma, sigma)
            return
        taus = np.asarray(ca.collocation_points(3, "radau"), float)
        roots = np.hstack([X[:, [k]] + np.outer(X[:, k + 1] - X[:, k], taus)
                           for k in range(self.N)])
        opti.set_initial(ca.hcat(m.Xc_pure), roots)
        opti.set_initial(ca.hcat(m.U), np.asarray(U, float))
        self.ocp.set_initial(self.sigma, sigma)

    def solve(self, mu_eff=None, vl=None):
        if mu_eff is not None:
            self.ocp.set_value(self.mu_p, mu_eff)
        if vl is not None:
            self.ocp.set_value(self.vl_p, vl)
        t0 = time.perf_counter()
        try:
            sol = self.ocp.solve()
            stats = sol.stats
            sig = float(sol.value(self.sigma))
            self._sol = sol
        except Exception:  # rockit raises on a failed solve
            stats = self.ocp._method.opti.debug.stats()
            sig, self._sol = float("nan"), None
        dt = time.perf_counter() - t0
        rs = stats.get("return_status", "?")
        ev = sum(float(stats.get(f"t_wall_{k}", 0.0) or 0.0)
                 for k in ("nlp_f", "nlp_g", "nlp_grad", "nlp_grad_f", "nlp_jac_g",
                           "nlp_hess_l"))
        self.last_stats = {"t_wall_total": float(stats.get("t_wall_total", dt) or dt),
                           "t_wall_eval": ev}
        return {"time": dt, "iter": int(stats.get("iter_count", -1)), "status": rs,
                "success": rs in ("Solve_Succeeded", "Solved_To_Acceptable_Level"),
                "duration": sig * self.T_ref}

    def warm_from_last(self):
        """Primal warm start from the last solution (what a rockit user can do)."""
        opti = self.ocp._method.opti
        opti.set_initial(opti.x, self._sol.sol.value(opti.x))


class OptiLaydown:
    """The OCP in plain CasADi Opti with the exact cubic transition."""

    def __init__(self, task, N):
        t0 = time.perf_counter()
        self.task, self.N = task, N
        opti = ca.Opti()
        q = numbers(task)
        self.q0 = dict(q)
        mu_p, vl_p = opti.parameter(), opti.parameter()
        q = dict(q, mu_eff=mu_p, vl=vl_p)
        Z = opti.variable(6, N + 1)
        Uv = opti.variable(2, N)
        sigma = opti.variable()
        X0, U0, T_ref = guess(task, N)
        self.T_ref = T_ref
        h = sigma * T_ref / N
        sx = ca.vertcat(1.0, q["vx"], q["ax"], 1.0, vl_p, q["al"])
        jx = ca.vertcat(q["jx"], q["jl"])
        taus = ca.collocation_points(3, "radau")

        def cubic(sk, jk, dt):
            out = []
            for a, j in ((0, jk[0]), (3, jk[1])):
                p0, v0, a0 = sk[a], sk[a + 1], sk[a + 2]
                out += [p0 + v0 * dt + a0 * dt**2 / 2 + j * dt**3 / 6,
                        v0 + a0 * dt + j * dt**2 / 2, a0 + j * dt]
            return out

        def impose(svec):
            rows, phi = path_rows(svec, q)
            for e, lo, hi in rows:
                if np.isfinite(hi):
                    opti.subject_to(opti.bounded(lo, e, hi))
                else:
                    opti.subject_to(e >= lo)
            return phi

        impose([Z[i, 0] * sx[i] for i in range(6)])
        for k in range(N):
            sk = Z[:, k] * sx
            jk = Uv[:, k] * jx
            nxt = cubic(sk, jk, h)
            opti.subject_to(Z[:, k + 1] == ca.vertcat(*nxt) / sx)
            for j, tj in enumerate(taus):
                phi = impose(cubic(sk, jk, tj * h))
                if not (k == N - 1 and j == len(taus) - 1):
                    opti.subject_to(phi - q["phi_end"] - OVERSHOOT <= 0)
        mb = 1 - MOTOR_BACKOFF
        for i in (1, 2, 4, 5):
            opti.subject_to(opti.bounded(-mb, Z[i, :], mb))
        opti.subject_to(opti.bounded(-mb, ca.vec(Uv), mb))
        opti.subject_to(Z[3, :] >= 1e-3)
        opti.subject_to(opti.bounded(0.05, sigma, 20.0))
        x0, l0 = _start(self.q0)
        opti.subject_to(Z[0, 0] == x0)
        opti.subject_to(Z[3, 0] == l0)
        opti.subject_to(Z[[1, 2, 4, 5], 0] == 0)
        opti.subject_to(Z[[1, 2, 4, 5], N] == 0)
        phiN, _ = angles_from_config_sym(Z[0, N], Z[3, N], 1.0, q["h"])
        opti.subject_to(phiN == q["phi_end"])
        opti.minimize(sigma + W_SMOOTH / N * ca.sumsqr(Uv))
        opti.solver("ipopt", {"expand": True, "print_time": False, "error_on_fail": False},
                    IPOPT)
        opti.set_value(mu_p, self.q0["mu_eff"])
        opti.set_value(vl_p, self.q0["vl"])
        self.opti, self.Z, self.U, self.sigma, self.mu_p, self.vl_p = (opti, Z, Uv, sigma,
                                                                        mu_p, vl_p)
        self.set_guess(X0, U0, 1.0)
        self.build_time = time.perf_counter() - t0

    def set_guess(self, X, U, sigma):
        self.opti.set_initial(self.Z, X)
        self.opti.set_initial(self.U, U)
        self.opti.set_initial(self.sigma, sigma)

    def solve(self, mu_eff=None, vl=None):
        if mu_eff is not None:
            self.opti.set_value(self.mu_p, mu_eff)
        if vl is not None:
            self.opti.set_value(self.vl_p, vl)
        t0 = time.perf_counter()
        sol = self.opti.solve()
        dt = time.perf_counter() - t0
        stats = sol.stats()
        rs = stats.get("return_status", "?")
        self._sol = sol
        return {"time": dt, "iter": int(stats.get("iter_count", -1)), "status": rs,
                "success": rs in ("Solve_Succeeded", "Solved_To_Acceptable_Level"),
                "duration": float(sol.value(self.sigma)) * self.T_ref}

    def warm_from_last(self):
        self.opti.set_initial(self.opti.x, self._sol.value(self.opti.x))

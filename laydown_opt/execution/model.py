"""The CasADi model of the compliant-pivot execution, its start equilibrium, its slowest
mode and its integrator (cached per command set)."""


from __future__ import annotations

import logging
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from crane_core import contact
from laydown_opt.config import G, Payload
from laydown_opt.execution.commands import Commands, _input_expr
from laydown_opt.execution.params import _P_NAMES, _STATE
from laydown_opt.model.dynamics import static_forces
from laydown_opt.model.geometry import angles_from_config

log = logging.getLogger(__name__)


# ----------------------------------------------------------------- model
@dataclass
class _Model:
    rhs: ca.Function        # (s, p, t) -> s_dot
    out: ca.Function        # (s, p, t) -> outputs
    jac: ca.Function        # (s, p, t) -> d s_dot / d s
    dae: dict


def _build_model(c: Commands) -> _Model:
    s = ca.SX.sym("s", len(_STATE))
    p = ca.SX.sym("p", len(_P_NAMES))
    t = ca.SX.sym("t")
    (m, d, I_O, L, H, EA, l_extra, zeta_c, Kg, Cg, mu_s, mu_k, v_m, sig0, sig1, sig2,
     c_off) = (p[i] for i in range(len(_P_NAMES)))
    xo, yo, ph, vxo, vyo, om, w = (s[i] for i in range(len(_STATE)))
    e = ca.vertcat(ca.sin(ph), ca.cos(ph))
    ep = ca.vertcat(ca.cos(ph), -ca.sin(ph))
    O = ca.vertcat(xo, yo)
    vO = ca.vertcat(vxo, vyo)
    P = O + L * e
    vP = vO + L * om * ep

    # Commanded trolley and hoist (piecewise-quintic Hermite, exact positions).
    xt, xtd, lc, lcd = _input_expr(c, t)
    dvec = ca.vertcat(xt, H) - P
    ell = ca.sqrt(ca.dot(dvec, dvec))
    n_c = dvec / ell
    ell_dot = ca.dot(n_c, ca.vertcat(xtd, 0.0) - vP)
    u = lc - c_off                                   # unstretched rope length
    k = EA / (u + l_extra)
    stretch = ell - u
    stretch_dot = ell_dot - lcd
    c_d = 2.0 * zeta_c * ca.sqrt(k * m)
    T = ca.if_else(stretch > 0, ca.fmax(0.0, k * stretch + c_d * stretch_dot), 0.0)
    Fc = T * n_c

    # Ground contact and bristle friction at O (crane_core.contact, eqs. 1-5).
    FN = contact.normal_force(yo, vyo, Kg, Cg)
    Ft, zdot = contact.bristle_friction(vxo, w / sig0, FN, mu_s, mu_k, v_m, sig0, sig1, sig2)

    Fx = Ft + Fc[0] + m * d * om**2 * e[0]
    Fy = FN + Fc[1] - m * G + m * d * om**2 * e[1]
    Qphi = m * G * d * ca.sin(ph) + L * ca.dot(ep, Fc)
    mdc, mds = m * d * ca.cos(ph), m * d * ca.sin(ph)
    M = ca.vertcat(ca.horzcat(m, 0, mdc), ca.horzcat(0, m, -mds), ca.horzcat(mdc, -mds, I_O))
    acc = ca.solve(M, ca.vertcat(Fx, Fy, Qphi))
    sdot = ca.vertcat(vxo, vyo, om, acc[0], acc[1], acc[2], sig0 * zdot)
    theta = ca.atan2(dvec[0], dvec[1])
    # Mechanical energy: kinetic, gravity, ground spring, rope spring (conserved without
    # damping and friction while the drives hold still: a check of the equations).
    kin = 0.5 * (m * ca.dot(vO, vO) + 2 * m * d * om * ca.dot(ep, vO) + I_O * om**2)
    pot = (m * G * (yo + d * ca.cos(ph)) + 0.5 * Kg * ca.fmax(-yo, 0.0) ** 2
           + 0.5 * k * ca.fmax(stretch, 0.0) ** 2)
    outs = ca.vertcat(xo, yo, ph, theta, T, FN, Ft, xt, lc, stretch, vxo, kin + pot)
    return _Model(ca.Function("exe_rhs", [s, p, t], [sdot]),
                  ca.Function("exe_out", [s, p, t], [outs]),
                  ca.Function("exe_jac", [s, p, t], [ca.jacobian(sdot, s)]),
                  {"x": s, "p": p, "t": t, "ode": sdot})


_CACHE: "OrderedDict[Any, Any]" = OrderedDict()
_CACHE_SIZE = 6


def _cached(key, make):
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    val = make()
    _CACHE[key] = val
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return val


def _model_for(c: Commands) -> _Model:
    return _cached(("model", c.key()), lambda: _build_model(c))


def _integrator_for(c: Commands, grid: np.ndarray, opts: dict) -> ca.Function:
    model = _model_for(c)
    key = ("integ", c.key(), grid.tobytes(), tuple(sorted(opts.items())))
    return _cached(key, lambda: ca.integrator("execute", "cvodes", model.dae, float(grid[0]),
                                              list(grid[1:]), opts))


def _pvec(rp: dict, offset: float) -> np.ndarray:
    return np.array([rp[k] for k in _P_NAMES[:-1]] + [offset], float)


# ----------------------------------------------------------------- equilibrium
def _equilibrium(c: Commands, rp: dict, calibrate: bool) -> dict:
    """Static equilibrium at the first sample: pivot penetration, rope stretch, bristle state.

    Returns dict with ``state`` (7,), ``offset`` (hoist calibration c, m), ``sliding`` (True
    when static friction cannot hold the start pose: the bristle state is saturated and the
    pivot starts to slide), ``residual``.
    """
    model = _model_for(c)
    L, H = rp["length"], rp["trolley_height"]
    x0, l0 = float(c.x[0]), float(c.l[0])
    phi0, theta0 = (float(a) for a in angles_from_config(x0, l0, L, H))
    pay = Payload(rp["mass"], L, rp["mu_static"], rp["com_distance"], rp["inertia_about_pivot"])
    f = static_forces(pay, phi0, theta0)
    T0, Fi0, Fj0 = float(f["T"]), float(f["F_i"]), float(f["F_j"])
    Fj_g = max(Fj0, 1e-3 * rp["mass"] * G)
    k0 = rp["cable_ea"] / (l0 + rp["rope_extra"])
    y_g, w_g, c_g = -Fj_g / rp["ground_stiffness"], -Fi0 / Fj_g, max(T0, 0.0) / k0

    unk = ca.SX.sym("unk", 3)
    pp = ca.SX.sym("pp", len(_P_NAMES))
    t0 = float(c.t[0])
    if calibrate:
        st = ca.vertcat(0.0, unk[0], phi0, 0.0, 0.0, 0.0, unk[1])
        pfull = ca.vertcat(pp[:-1], unk[2])
        guess = [y_g, w_g, c_g]
    else:
        st = ca.vertcat(0.0, unk[0], unk[2], 0.0, 0.0, 0.0, unk[1])
        pfull = pp
        guess = [y_g, w_g, phi0]
    res = model.rhs(st, pfull, t0)[3:6]
    g = ca.Function("exe_eq", [unk, pp], [res])
    rf = ca.rootfinder("exe_eq_solve", "newton", g,
                       {"abstol": 1e-10, "max_iter": 100, "error_on_fail": False})
    sol = np.asarray(rf(guess, _pvec(rp, 0.0))).ravel()
    resid = float(np.max(np.abs(np.asarray(g(sol, _pvec(rp, 0.0))))))
    if not np.all(np.isfinite(sol)) or resid > 1e-6:
        raise RuntimeError(f"static equilibrium at the first sample not found "
                           f"(residual {resid:.3g}); is the start pose reachable and the "
                           "cable taut?")
    y, w = sol[0], sol[1]
    phi = phi0 if calibrate else sol[2]
    offset = sol[2] if calibrate else 0.0
    sliding = abs(w) > rp["mu_static"]
    if sliding:
        w = math.copysign(rp["mu_static"] * (1.0 - 1e-9), w)
    return {"state": np.array([0.0, y, phi, 0.0, 0.0, 0.0, w]), "offset": float(offset),
            "sliding": bool(sliding), "residual": resid}


def _slowest_mode(c: Commands, state: np.ndarray, pvec: np.ndarray) -> dict:
    """Frequency (Hz) and damping ratio of the slowest oscillatory mode at the start state."""
    A = np.asarray(_model_for(c).jac(state, pvec, float(c.t[0])))
    lam = np.linalg.eigvals(A)
    osc = lam[np.abs(lam.imag) > 1e-9]
    if osc.size == 0:
        return {"mode_frequency_hz": float("nan"), "mode_damping_ratio": float("nan")}
    lo = osc[np.argmin(np.abs(osc))]
    return {"mode_frequency_hz": float(abs(lo.imag) / (2 * math.pi)),
            "mode_damping_ratio": float(-lo.real / abs(lo))}



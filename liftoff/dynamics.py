"""Equations of motion of the off-centred lift (paper eqs. 6a-6d, 7): one CasADi RHS.

The system of Figure 5, in the plane (x right, y up, ground y = 0):

* payload: rigid box, centre of mass ``(x, y)``, tilt ``alpha`` (counter-clockwise
  positive), mass ``m_p``, inertia ``I_p``; bottom corners C (right, body
  ``(+w/2, -h/2)``) and D (left, ``(-w/2, -h/2)``), rigging attachment points
  1 (right, ``(+a, +h/2)``) and 2 (left, ``(-a, +h/2)``);
* hook: point mass ``m_h`` on a rigid, massless hoist cable of length ``L(t)`` from
  the trolley pulley at ``(x_t(t), H)``; cable angle ``phi`` from vertical, positive
  when the hook is to the right of the trolley:
  ``r_h = (x_t + L sin phi, H - L cos phi)``.

Generalised coordinates ``q = (x, y, alpha, phi)``; the state is
``s = (x, y, alpha, phi, x_dot, y_dot, alpha_dot, phi_dot, z_C, z_D)`` where
``z_C, z_D`` are the bristle deflections (constant zero with the Coulomb law).

Payload (eqs. 6a-6c with eq. 7)::

    m_p x_dd     = F_fC + F_fD + T_1x + T_2x + F_MHook,x                   (6a)
    m_p y_dd     = F_NC + F_ND + T_1y + T_2y + F_MHook,y - m_p g           (6b)
    I_p alpha_dd = sum_i r_i x F_i        (C, D, T1, T2; about the centre)  (6c)

(6b) as printed omits the weight; it is included here.

Hook pendulum (eq. 6d, ERRATA: the Coriolis term is ``2 m_h L L_dot phi_dot``, from
``d/dt (m_h L^2 phi_dot)``; a moving trolley adds ``-m_h L x_t_dd cos phi``)::

    m_h L^2 phi_dd + 2 m_h L L_dot phi_dot + m_h g L sin phi
        = M_Trolley + M_T1 + M_T2 + M_hook - m_h L x_t_dd cos phi           (6d)

with ``M_Trolley = -K_pulley phi - C_pulley phi_dot`` and ``M_Tj`` the moments of the
rigging forces on the hook about the trolley pulley, ``L e_phi . F``, with
``e_phi = (cos phi, sin phi)``.

Hook phantom spring/damper (section 3.1): on the angle ``beta - phi`` between the
hook-to-payload-centre line (``beta`` from vertical, same sense as ``phi``) and the
hoist cable, ``tau = -K_hook (beta - phi) - C_hook (beta_dot - phi_dot)``; applied as the
force ``tau / r`` at the payload's centre (``tau = F r``), its reaction at the hook and
``-tau`` on the hoist cable, which is the generalised force of the potential
``K_hook (beta - phi)^2 / 2`` (so the spring conserves energy).

Rigging cable j: ``d_j = r_h - r_j``, ``l_j = |d_j|``; tension
``T_j = max(0, K_rig (l_j - l_0) + C_rig l_j_dot)`` while ``l_j > l_0``, else 0.

Ground and friction come from :mod:`crane_core.contact` (eqs. 1-5).

Inputs ``u = (x_t, x_t_dot, x_t_ddot, L, L_dot, L_ddot)`` are explicit: :func:`build_model`
closes them with the scenario's hoist schedule and the fixed trolley, or (when
``scenario.control`` is active) hands over to :func:`liftoff.control.closed_loop_model`,
which drives them from controller states of the same CasADi model.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from crane_core import contact
from .balance import scaled_newton
from .params import G, LiftScenario

__all__ = ["STATE_NAMES", "OUTPUT_NAMES", "rhs_sym", "hoist_schedule", "Model",
           "open_loop_model", "hanging_drop", "initial_state", "bristle_limit", "rope_drop",
           "static_leg_tension"]

log = logging.getLogger(__name__)

STATE_NAMES = ("x", "y", "alpha", "phi", "x_dot", "y_dot", "alpha_dot", "phi_dot",
               "z_c", "z_d")
"""State vector layout, SI units (m, rad, m/s, rad/s)."""

OUTPUT_NAMES = (
    "payload_x", "payload_y", "tilt", "corner_c_x", "corner_c_y", "corner_d_x",
    "corner_d_y", "normal_c", "normal_d", "friction_c", "friction_d", "rigging_1",
    "rigging_2", "hook_x", "hook_y", "hoist_angle", "trolley_x", "hoist_length",
    "slip_c", "slip_d", "corner_c_vy", "corner_d_vy", "energy", "hoist_tension",
    "trolley_velocity", "trolley_acceleration", "hoist_rate", "rigging_lift",
)
"""Algebraic outputs evaluated from the state (SI units, radians).  ``rigging_lift`` is
the upward force of both sling legs on the payload, N (m g when it hangs at rest)."""


def _rot(alpha, v):
    c, s = ca.cos(alpha), ca.sin(alpha)
    return ca.vertcat(c * v[0] - s * v[1], s * v[0] + c * v[1])


def _cross(r, f):
    return r[0] * f[1] - r[1] * f[0]


def rhs_sym(s, u, sc: LiftScenario):
    """State derivative and outputs as CasADi expressions.

    Parameters
    ----------
    s : SX, shape (10,).  State, see :data:`STATE_NAMES`.
    u : SX, shape (6,).  Inputs ``(x_t, x_t_dot, x_t_ddot, L, L_dot, L_ddot)``: trolley
        position (m), velocity (m/s), acceleration (m/s^2); hoist cable length (m), its
        rate and acceleration (``L_ddot`` enters only the hoist-cable tension output).
    sc : LiftScenario.  Parameters (numbers are embedded as constants).

    Returns
    -------
    (s_dot, outputs) : SX (10,), dict name -> SX scalar (see :data:`OUTPUT_NAMES`).
    """
    p, gr, fr, rg, hk, cr = sc.payload, sc.ground, sc.friction, sc.rigging, sc.hook, sc.crane
    m, I = p.mass, p.inertia
    mh = hk.mass
    H = cr.trolley_height
    x, y, al, ph, vx, vy, om, phd, zc, zd = (s[i] for i in range(10))
    xt, vt, at, L, Ld, Ldd = (u[i] for i in range(6))
    r = ca.vertcat(x, y)
    rd = ca.vertcat(vx, vy)

    def point(body):
        arm = _rot(al, body)
        vel = rd + om * ca.vertcat(-arm[1], arm[0])
        return arm, r + arm, vel

    hw, hh, a = p.width / 2, p.height / 2, p.attach_half_span
    armC, pC, vC = point([hw, -hh])
    armD, pD, vD = point([-hw, -hh])
    arm1, p1, v1 = point([a, hh])
    arm2, p2, v2 = point([-a, hh])

    # Hook kinematics.
    sp, cp = ca.sin(ph), ca.cos(ph)
    rh = ca.vertcat(xt + L * sp, H - L * cp)
    vh = ca.vertcat(vt + Ld * sp + L * phd * cp, -Ld * cp + L * phd * sp)

    # Ground (eqs. 3-5) and friction at each corner.
    def corner(pos, vel, z):
        fn = contact.normal_force(pos[1], vel[1], gr.stiffness, gr.damping)
        ft, zdot = contact.friction_force(fr.law, vel[0], z, fn, fr)
        return fn, ft, zdot

    fnC, ftC, zdC = corner(pC, vC, zc)
    fnD, ftD, zdD = corner(pD, vD, zd)
    FC = ca.vertcat(ftC, fnC)
    FD = ca.vertcat(ftD, fnD)

    # Rigging: tension-only spring-dampers that never push.
    def cable(pos, vel):
        d = rh - pos
        ell = ca.sqrt(ca.dot(d, d))
        e = d / ell
        ell_dot = ca.dot(e, vh - vel)
        stretch = ell - rg.length
        t = ca.if_else(stretch > 0, ca.fmax(0.0, rg.stiffness * stretch
                                           + rg.damping * ell_dot), 0.0)
        pe = 0.5 * rg.stiffness * ca.fmax(stretch, 0.0) ** 2
        return t, e, pe

    T1, e1, pe1 = cable(p1, v1)
    T2, e2, pe2 = cable(p2, v2)
    F1, F2 = T1 * e1, T2 * e2                                   # on the payload

    # Hook phantom spring/damper (section 3.1), force at the payload centre.
    uvec = r - rh
    u2 = ca.dot(uvec, uvec)
    un = ca.sqrt(u2)
    beta = ca.atan2(uvec[0], -uvec[1])
    udot = rd - vh
    beta_dot = (-uvec[1] * udot[0] + uvec[0] * udot[1]) / u2
    tau = -hk.stiffness * (beta - ph) - hk.damping * (beta_dot - phd)
    e_beta = ca.vertcat(-uvec[1], uvec[0]) / un
    FMH = tau / un * e_beta

    # Payload (6a)-(6c).
    Fx = FC[0] + FD[0] + F1[0] + F2[0] + FMH[0]
    Fy = FC[1] + FD[1] + F1[1] + F2[1] + FMH[1] - m * G
    Mz = _cross(armC, FC) + _cross(armD, FD) + _cross(arm1, F1) + _cross(arm2, F2)
    ax, ay, aal = Fx / m, Fy / m, Mz / I

    # Hook pendulum (6d), ERRATA Coriolis term 2 m_h L L_dot phi_dot.
    Fh = -F1 - F2 - FMH                                          # forces on the hook
    e_phi = ca.vertcat(cp, sp)
    M_trolley = -cr.pulley_stiffness * ph - cr.pulley_damping * phd
    rhs_phi = (M_trolley + L * ca.dot(e_phi, Fh) - tau - mh * G * L * sp
               - 2.0 * mh * L * Ld * phd - mh * L * at * cp)
    phdd = rhs_phi / (mh * L * L)

    sdot = ca.vertcat(vx, vy, om, phd, ax, ay, aal, phdd, zdC, zdD)

    # Mechanical energy (kinetic + gravity + ground, rigging, pulley, hook springs).
    pen = lambda yy: ca.fmax(-yy, 0.0)  # noqa: E731
    energy = (0.5 * m * ca.dot(rd, rd) + 0.5 * I * om**2 + 0.5 * mh * ca.dot(vh, vh)
              + m * G * y + mh * G * rh[1]
              + 0.5 * gr.stiffness * (pen(pC[1]) ** 2 + pen(pD[1]) ** 2)
              + pe1 + pe2 + 0.5 * cr.pulley_stiffness * ph**2
              + 0.5 * hk.stiffness * (beta - ph) ** 2)
    out = {
        "payload_x": x, "payload_y": y, "tilt": al,
        "corner_c_x": pC[0], "corner_c_y": pC[1], "corner_d_x": pD[0], "corner_d_y": pD[1],
        "normal_c": fnC, "normal_d": fnD, "friction_c": ftC, "friction_d": ftD,
        "rigging_1": T1, "rigging_2": T2, "hook_x": rh[0], "hook_y": rh[1],
        "hoist_angle": ph, "trolley_x": xt, "hoist_length": L,
        "slip_c": vC[0], "slip_d": vD[0], "corner_c_vy": vC[1], "corner_d_vy": vD[1],
        "energy": energy,
        # Rigid hoist cable tension from the hook's radial equation, e_r = (sin, -cos):
        # m_h (x_t_dd sin phi + L_dd - L phi_dot^2) = -S + m_h g cos phi + F_h . e_r
        "hoist_tension": (mh * G * cp + Fh[0] * sp - Fh[1] * cp
                          - mh * (at * sp + Ldd - L * phd**2)),
        "trolley_velocity": vt, "trolley_acceleration": at, "hoist_rate": Ld,
        "rigging_lift": F1[1] + F2[1],
    }
    return sdot, out


# ----------------------------------------------------------------- schedules
def hanging_drop(sc: LiftScenario) -> float:
    """Vertical distance from the hook to the payload's top face when it hangs at rest, m.

    Symmetric sling below the hook: each cable carries ``m g / (2 cos gamma)`` and is
    stretched by that over ``K_rig``; a few fixed-point steps solve the geometry.
    """
    a, ell0, k = sc.payload.attach_half_span, sc.rigging.length, sc.rigging.stiffness
    ell = ell0
    for _ in range(20):
        drop = math.sqrt(ell**2 - a**2)
        t = sc.weight / (2.0 * drop / ell)
        ell = ell0 + t / k
    return math.sqrt(ell**2 - a**2)


def rope_drop(sc: LiftScenario) -> float:
    """Vertical height of the hoist rope at t = 0, m: trolley pulley to the hook, with the
    hook above the payload's centre on the unstretched sling.  The rope angle at lift is
    ``atan(offset / rope_drop)`` (the angle a rigger would judge by eye)."""
    p = sc.payload
    y_hook = p.height - sc.static_penetration + math.sqrt(sc.rigging.length**2
                                                          - p.attach_half_span**2)
    return sc.crane.trolley_height - y_hook


def static_leg_tension(sc: LiftScenario) -> float:
    """Tension of each sling leg with the payload hanging at rest, N:
    ``m g l / (2 drop)`` (symmetric sling, stretch included, see :func:`hanging_drop`)."""
    drop = hanging_drop(sc)
    a = sc.payload.attach_half_span
    return sc.weight * math.hypot(drop, a) / (2.0 * drop)


def _initial_geometry(sc: LiftScenario):
    """(y0, L0, phi0, L_stop): payload centre height, hoist length and angle at t = 0,
    and the hoist length at which the hoist stops.

    The hook starts above the payload's centre with both sling legs at their
    unstretched length; :func:`initial_state` then relaxes this to static balance.
    """
    p, H = sc.payload, sc.crane.trolley_height
    y0 = p.height / 2 - sc.static_penetration
    y_hook = p.height - sc.static_penetration + math.sqrt(sc.rigging.length**2
                                                          - p.attach_half_span**2)
    dx = -sc.offset                               # hook x (trolley at 0)
    L0 = math.hypot(dx, H - y_hook)
    phi0 = math.atan2(dx, H - y_hook)
    L_stop = H - hanging_drop(sc) - p.height - sc.lift_height
    return y0, L0, phi0, L_stop


def trapezoid_schedule(L0: float, L_stop: float, speed: float, ramp_time: float):
    """``(L0, L_stop, t_ramp, v_peak, t_stop)`` of the trapezoidal hoist profile from
    ``L0`` to ``L_stop``: linear ramps of ``ramp_time``, peak ``speed``, a triangle at the
    same acceleration when the distance is short; ``v_peak = 0`` (no motion) when there
    is nothing to hoist.  The one profile of the 2-D and the 3-D models."""
    dist = max(L0 - L_stop, 0.0)
    v, tr = speed, ramp_time
    if v <= 0.0 or dist <= 0.0:
        return L0, L0, tr, 0.0, 0.0
    if dist >= v * tr:                     # trapezoid
        t_stop = dist / v + tr
        return L0, L_stop, tr, v, t_stop
    vp = math.sqrt(dist * v / tr)          # triangle: ramps at the same acceleration
    tr2 = vp / (v / tr)
    return L0, L_stop, tr2, vp, 2.0 * tr2


def hoist_schedule(sc: LiftScenario):
    """Hoist profile as numbers: (L0, L_stop, t_ramp, v_peak, t_stop).

    The cable shortens with a trapezoidal speed profile (linear ramps of ``t_ramp``,
    peak ``v_peak <= hoist.speed``) from ``L0`` to ``L_stop`` and stops at ``t_stop``
    (:func:`trapezoid_schedule`).
    """
    _, L0, _, L_stop = _initial_geometry(sc)
    return trapezoid_schedule(L0, L_stop, sc.hoist.speed, sc.hoist.ramp_time)


def hoist_profile_sym(t, schedule):
    """(L, L_dot, L_ddot) at (symbolic) time ``t`` of a moving ``schedule`` (the tuple of
    :func:`trapezoid_schedule`, ``v_peak > 0``): ramp up, cruise, ramp down, stop."""
    L0, L_stop, tr, vp, ts = schedule
    a = vp / tr
    # Distance hoisted s(t) and its rate, piecewise: ramp up, cruise, ramp down, stop.
    s1 = 0.5 * a * t**2
    s2 = 0.5 * a * tr**2 + vp * (t - tr)
    td = ts - t
    s3 = (L0 - L_stop) - 0.5 * a * td**2
    dist = ca.if_else(t < tr, s1, ca.if_else(t < ts - tr, s2,
                      ca.if_else(t < ts, s3, L0 - L_stop)))
    rate = ca.if_else(t < tr, a * t, ca.if_else(t < ts - tr, vp,
                      ca.if_else(t < ts, a * td, 0.0)))
    accel = ca.if_else(t < tr, a, ca.if_else(t < ts - tr, 0.0, ca.if_else(t < ts, -a, 0.0)))
    return L0 - dist, -rate, -accel


def _hoist_sym(t, sc: LiftScenario):
    sched = hoist_schedule(sc)
    if sched[3] == 0.0:
        return ca.SX(sched[0]), ca.SX(0.0), ca.SX(0.0)
    return hoist_profile_sym(t, sched)


def initial_state(sc: LiftScenario, rhs: ca.Function | None = None) -> list[float]:
    """Static balance at t = 0 (everything at rest, hoist not yet moving).

    ``rhs`` : optional ``Function (t, s) -> s_dot`` of the uncontrolled model (fixed
    trolley, the scenario's hoist schedule; at t = 0 the hoist is at rest, so it is the
    same RHS); passing it saves building the expression again.

    Newton's method on the accelerations of ``y``, ``alpha`` and ``phi`` (and, for the
    bristle law, of ``x`` through a common bristle deflection ``z_C = z_D``) with ``x``
    held at ``-offset``: the payload rests on both corners at about m g / (2 K) and the
    hook hangs still, so nothing jerks at t = 0.  With the Coulomb law the small
    horizontal pull of the hook's weight is carried by a creep of micrometres.

    With the bristle law the deflection is kept inside the friction cone,
    ``|z| <= mu_s / sigma_0`` (:func:`bristle_limit`): where holding the payload would
    need more than ``mu_s F_N`` there is no stuck balance, and the state starts on the
    cone (friction ``mu_s F_N``) with only ``y``, ``alpha``, ``phi`` balanced, so the
    payload slides from t = 0 instead of being held by an over-stretched bristle.

    This fast path (unchanged, so the cases it balances start from the same state)
    hands over to :func:`_balance_fallback` (force-scaled, line-searched Newton, then
    continuation in the hook's mass) when it has not converged after 100 steps.
    """
    y0, L0, phi0, _ = _initial_geometry(sc)
    bristle = sc.friction.law == "bristle"
    fr = _balance_function(sc, L0, rhs)
    wk = np.array([y0, 0.0, phi0] + ([0.0] if bristle else []))
    w_start = wk.copy()
    for _ in range(100):
        rv, J = (np.array(v, dtype=float) for v in fr(wk))
        rv = rv.ravel()
        if np.max(np.abs(rv)) < 1e-9:
            break
        step = np.linalg.lstsq(J, -rv, rcond=None)[0]
        # damped Newton: never move the payload more than 0.1 mm or the hook 1e-3 rad at once
        scale = max(1.0, np.max(np.abs(step[:3]) / np.array([1e-4, 1e-3, 1e-3])))
        wk = wk + step / scale
    else:
        wk = _balance_fallback(sc, fr, w_start, L0)
    zk = float(wk[3]) if bristle else 0.0
    if bristle and abs(zk) > bristle_limit(sc):
        # No stuck balance exists: holding the pull would need more than mu_s F_N.  Start
        # on the friction cone instead (bristles at their sliding deflection, friction
        # mu_s F_N), balance y, alpha, phi only, and let the payload slide from t = 0.
        zk = math.copysign(bristle_limit(sc), zk)
        f3 = _balance_function(sc, L0, rhs, z_fixed=zk)
        w3, res = _globalised_newton(sc, f3, np.asarray(wk[:3], dtype=float), L0)
        if not res < 1e-6 * sc.weight:
            log.warning("initial balance on the friction cone did not converge (residual "
                        "force %.3g N)", res)
        wk = np.append(w3, zk)
    return [-sc.offset, float(wk[0]), float(wk[1]), float(wk[2]), 0.0, 0.0, 0.0, 0.0, zk, zk]


def bristle_limit(sc: LiftScenario) -> float:
    """Largest bristle deflection at rest inside the friction cone, m: mu_s / sigma_0.

    At rest the bristle force is ``sigma_0 z F_N``; ``|z| <= mu_s / sigma_0`` keeps it
    within ``mu_s F_N`` (eq. 1).  Steady sliding deflects the bristles by
    ``mu(v) / sigma_0 <= mu_s / sigma_0``.
    """
    return sc.friction.mu_static / sc.friction.bristle_stiffness


def _balance_function(sc: LiftScenario, L0: float, rhs: ca.Function | None = None,
                      z_fixed: float | None = None):
    """Function w -> (r, dr/dw) of the static balance at t = 0 with ``x = -offset``.

    ``w = (y, alpha, phi[, z])`` (``z = z_C = z_D`` with the bristle law); ``r`` the
    accelerations of ``y``, ``alpha``, ``phi`` (and ``x`` with the bristle law).  With
    ``z_fixed`` the bristle deflection is that number and ``w = (y, alpha, phi)``, ``r``
    the accelerations of ``y``, ``alpha``, ``phi`` (the payload may accelerate in x).
    """
    s = ca.SX.sym("s", 10)
    if rhs is None:
        sdot, _ = rhs_sym(s, ca.vertcat(0.0, 0.0, 0.0, L0, 0.0, 0.0), sc)
    else:
        sdot = rhs(0.0, s)
    bristle = sc.friction.law == "bristle" and z_fixed is None
    w = ca.SX.sym("w", 4 if bristle else 3)
    z = w[3] if bristle else (0.0 if z_fixed is None else z_fixed)
    full = ca.vertcat(-sc.offset, w[0], w[1], w[2], 0, 0, 0, 0, z, z)
    res = ca.substitute(sdot, s, full)
    r = ca.vertcat(res[5], res[6], res[7], res[4]) if bristle else ca.vertcat(res[5], res[6],
                                                                              res[7])
    return ca.Function("balance", [w], [r, ca.jacobian(r, w)])


def _force_scale(sc: LiftScenario, L0: float) -> np.ndarray:
    """Factors turning the balance residual (accelerations) into forces, N per m/s^2."""
    p = sc.payload
    return np.array([p.mass, p.inertia / (p.width / 2), sc.hook.mass * L0, p.mass])


def _globalised_newton(sc: LiftScenario, fr: ca.Function, w0: np.ndarray, L0: float):
    """Newton on the force-scaled residual with a backtracking line search
    (:func:`liftoff.balance.scaled_newton`): steps capped at 1 cm / 0.05 rad (1e-3 for
    the bristle deflection), stop at a residual force below 1e-9 of the weight,
    backtracking down to 1e-6 of a step.

    Returns ``(w, f)``: the last iterate and its residual force norm, N.
    """
    n = w0.size
    tol_force = 1e-9 * sc.weight
    return scaled_newton(fr, w0, _force_scale(sc, L0)[:n],
                         np.array([1e-2, 5e-2, 5e-2, 1e-3])[:n],
                         converged=lambda rv, f: f < tol_force, min_step=1e-6)


def _balance_fallback(sc: LiftScenario, fr: ca.Function, w0: np.ndarray, L0: float):
    """Static balance when the damped fast path of :func:`initial_state` stalls.

    The fast path caps each step at 0.1 mm / 1e-3 rad and stops after 100 steps.  Far
    off-centre the hook starts inclined with both sling legs slack, so nothing holds it
    and it must swing back by a tenth of a radian or more before the leg on the
    trolley's side pulls taut: more than the cap allows (about 12 % of the random
    scenarios of tests/test_properties.py stopped there, with up to ~200 N unbalanced).

    1. Newton on the residual scaled to forces (:func:`_force_scale`), steps capped at
       1 cm / 0.05 rad and backtracked until the residual norm decreases.
    2. If that stalls too (a heavy hook tips a light payload onto one corner, which
       the sling must then hold at a tilt): continuation in the hook's mass from 5 %
       to 100 % in 20 stages, each solved as in 1 from the previous stage's balance.

    Returns the better ``w``.  If its residual force is still above 1e-6 of the
    payload weight, a warning gives it: then no static balance was found, typically
    because the hook outweighs what the payload can anchor (e.g. a 11 kg hook 0.8 m
    off-centre over a 7 kg box); the simulation then starts from that best state and
    the payload starts to move at t = 0.
    """
    wk, fk = _globalised_newton(sc, fr, w0, L0)
    if fk < 1e-6 * sc.weight:
        return wk
    # Continuation in the hook's mass from a light hook (which the sling holds with
    # almost no pull, close to w0) to the real one, each stage started from the last.
    wc = np.array(w0, dtype=float)
    for frac in np.linspace(0.05, 1.0, 20):
        sc_k = replace(sc, hook=replace(sc.hook, mass=sc.hook.mass * frac))
        wc, fc = _globalised_newton(sc_k, _balance_function(sc_k, L0), wc, L0)
    fc = float(np.linalg.norm(np.array(fr(wc)[0], dtype=float).ravel()
                              * _force_scale(sc, L0)[:wc.size]))
    if fc < fk:
        wk, fk = wc, fc
    if not fk < 1e-6 * sc.weight:
        log.warning("initial static balance did not converge (residual force %.3g N, "
                    "%.3g of the payload weight)", fk, fk / sc.weight)
    return wk


@dataclass(frozen=True)
class Model:
    """Compiled CasADi functions of one scenario.

    f : Function (t, s) -> s_dot, the one RHS every integrator uses.
    jac : Function (t, s) -> d s_dot / d s (dense), for the scipy implicit methods.
    outputs : Function (t, s) -> vector in :data:`OUTPUT_NAMES` order.
    dae : dict for ``casadi.integrator`` ({"t", "x", "ode"}).
    s0 : initial state.
    plan : the model-based controller's :class:`liftoff.control.TrolleyPlan`, else None.
    """

    f: ca.Function
    jac: ca.Function
    outputs: ca.Function
    dae: dict
    s0: tuple
    plan: object = None


def open_loop_model(sc: LiftScenario) -> Model:
    """The CasADi model of ``sc`` with the trolley fixed at ``x = 0`` (no auto-centring).

    :func:`liftoff.model.build_model` chooses between this and the closed loop of
    :mod:`liftoff.control` and caches the result; use that.
    """
    t = ca.SX.sym("t")
    s = ca.SX.sym("s", 10)
    L, Ld, Ldd = _hoist_sym(t, sc)
    u = ca.vertcat(0.0, 0.0, 0.0, L, Ld, Ldd)     # trolley fixed at x = 0
    sdot, out = rhs_sym(s, u, sc)
    f = ca.Function("liftoff_rhs", [t, s], [sdot], ["t", "s"], ["s_dot"])
    jac = ca.Function("liftoff_jac", [t, s], [ca.jacobian(sdot, s)], ["t", "s"], ["J"])
    outv = ca.vertcat(*[out[n] for n in OUTPUT_NAMES])
    # common subexpressions merged: the outputs are evaluated at every sample (10 % fewer
    # instructions than the plain graph)
    outputs = ca.Function("liftoff_out", [t, s], [ca.cse(outv)], ["t", "s"], ["y"])
    s0 = tuple(initial_state(sc, f))
    return Model(f, jac, outputs, {"t": t, "x": s, "ode": sdot}, s0)

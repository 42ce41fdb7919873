"""Equations of motion of the 3-D off-centred lift: one CasADi right-hand side.

Frame: x, z horizontal, **y up**, ground y = 0 (the 2-D model is the plane z = 0).

Payload: rigid box, 6 degrees of freedom.  State: centre of mass ``r``, attitude
quaternion ``q = (q_w, q_x, q_y, q_z)`` (body to world, scalar first), velocity ``v``
(world) and angular velocity ``w`` (body axes); full inertia tensor ``J`` (body axes,
about the centre)::

    m r_dd = sum_i F_i + sum_j T_j e_j - m g y^                              (6a, 6b)
    J w_dot = M_body - w x (J w),   M_body = R^T sum (R b_k) x F_k           (6c, Euler)
    q_dot  = q (x) (0, w) / 2 + k_q (1 - |q|^2) q                             (kinematics)

The quaternion is integrated with the kinematic equation plus a Baumgarte-type term
(gain ``quaternion_gain`` k_q, default 1/s) that pulls ``|q|`` back to 1; the rotation
matrix is built from ``q / |q|``, so the attitude is exactly a rotation whatever the
norm, and the kinematic term itself leaves ``|q|`` unchanged (q . q_dot = 0), so the
norm drift is only the integrator's error (tested: |1 - |q|| < 1e-7 over 30 s).  The
planar motion of 2-D is the rotation about z: ``q = (cos(alpha/2), 0, 0, sin(alpha/2))``,
``w = (0, 0, alpha_dot)``.

Hook: point mass on a rigid hoist rope of prescribed length ``L(t)`` from the pulley
``(x_t, H, z_t)``; a spherical pendulum in Cardan angles (phi, chi)::

    n = (sin phi cos chi, -cos phi cos chi, sin chi),   r_h = (x_t, H, z_t) + L n

``chi = 0`` is the 2-D pendulum of angle phi (phi from vertical in the x-y plane,
positive towards +x); chi tilts the rope towards +z.  The parametrisation is singular
only for a horizontal rope (cos chi = 0).  Equations (the rope tension eliminated by
projecting Newton's law of the hook on ``dr_h/dphi = L n_phi`` and ``dr_h/dchi = L n_chi``,
which are orthogonal)::

    m_h L^2 cos^2(chi) phi_dd = L n_phi . (F_h - m_h b) - K_1 phi - C_1 phi_dot
    m_h L^2 chi_dd            = L n_chi . (F_h - m_h b) - K_2 chi - C_2 chi_dot
    b = a_t + 2 L_dot (n_phi phi_dot + n_chi chi_dot)
          + L (n_phiphi phi_dot^2 + 2 n_phichi phi_dot chi_dot + n_chichi chi_dot^2)

with F_h the sling forces on the hook plus its weight, a_t the pulley's acceleration
and (K_1, C_1), (K_2, C_2) the pulley's torsional spring and damper on each angle
(Table 1 K_pulley, C_pulley on both axes).  At chi = 0 the first line is the 2-D eq.
(6d) with the ERRATA Coriolis term ``2 m_h L L_dot phi_dot``.

Ground and friction at the four bottom corners come from :mod:`crane_core.contact`:
the one-way-damped normal law (eqs. 3-5, eq. 4 sign corrected) on the corner height and
the 2-D tangential forms of the friction laws on the corner's slip velocity in the
ground plane (x, z).  Sling legs as in 2-D: ``T = max(0, K (l - l0) + C l_dot)`` while
``l > l0``, else 0, along the leg.

Inputs ``u = (x_t, z_t, vx_t, vz_t, ax_t, az_t, L, L_dot, L_ddot)``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from crane_core import contact
from crane_core.config import G

from ..balance import scaled_newton
from ..dynamics import hoist_profile_sym, trapezoid_schedule
from .params import CORNER_NAMES, Lift3DScenario

__all__ = ["STATE_NAMES", "OUTPUT_NAMES", "N_STATE", "rhs_sym", "hoist_schedule",
           "initial_geometry", "initial_state", "Model3D", "open_loop_model",
           "quat_from_yaw", "rotmat", "euler_ypr", "planar_state", "leg_names"]

log = logging.getLogger(__name__)

STATE_NAMES = (("x", "y", "z", "qw", "qx", "qy", "qz", "phi", "chi",
                "vx", "vy", "vz", "wx", "wy", "wz", "phi_dot", "chi_dot")
               + tuple(f"zeta_{c}_{a}" for c in CORNER_NAMES for a in ("x", "z")))
"""State layout (SI units): position, quaternion, hook angles, velocity (world),
angular velocity (body), hook angle rates, bristle deflections (x, z) per corner."""
N_STATE = len(STATE_NAMES)
N_INPUT = 9


def leg_names(legs: int) -> tuple[str, ...]:
    """Leg labels in :meth:`Rigging3D.attachments` order."""
    return ("1", "2") if legs == 2 else ("1p", "1m", "2p", "2m")


def _output_names(legs: int) -> tuple[str, ...]:
    names = ["payload_x", "payload_y", "payload_z", "roll", "pitch", "yaw", "quat_norm"]
    for c in CORNER_NAMES:
        names += [f"corner_{c}_{k}" for k in ("x", "y", "z", "vx", "vy", "vz")]
        names += [f"normal_{c}", f"friction_{c}_x", f"friction_{c}_z"]
    names += [f"sling_{j}" for j in leg_names(legs)]
    names += ["hook_x", "hook_y", "hook_z", "hoist_phi", "hoist_chi", "hoist_angle",
              "hoist_length", "hoist_rate", "hoist_tension", "trolley_x", "trolley_z",
              "trolley_vx", "trolley_vz", "trolley_ax", "trolley_az", "energy",
              "ang_mom_x", "ang_mom_y", "ang_mom_z", "omega_world_y"]
    return tuple(names)


OUTPUT_NAMES = {2: _output_names(2), 4: _output_names(4)}
"""Output names per leg count (SI units, radians)."""


# ----------------------------------------------------------------- rotations
def rotmat(q):
    """Rotation matrix (body -> world) of a unit quaternion (w, x, y, z); SX or numbers."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def _qmul(a, b):
    aw, av = a[0], ca.vertcat(a[1], a[2], a[3])
    bw, bv = b[0], ca.vertcat(b[1], b[2], b[3])
    return ca.vertcat(aw * bw - ca.dot(av, bv), aw * bv + bw * av + ca.cross(av, bv))


def quat_from_yaw(yaw: float) -> np.ndarray:
    """Quaternion of a rotation by ``yaw`` about the vertical (y)."""
    return np.array([math.cos(yaw / 2), 0.0, math.sin(yaw / 2), 0.0])


def euler_ypr(R):
    """(roll, pitch, yaw) of ``R = R_y(yaw) R_z(pitch) R_x(roll)``: yaw about the vertical
    y, pitch about the (yawed) z axis (the 2-D tilt alpha), roll about the body x axis.
    Singular at pitch = +-90 deg (a box on its end), used for output only."""
    pitch = ca.asin(ca.fmax(-1.0, ca.fmin(1.0, R[1, 0])))
    roll = ca.atan2(-R[1, 2], R[1, 1])
    yaw = ca.atan2(-R[2, 0], R[0, 0])
    return roll, pitch, yaw


# ----------------------------------------------------------------- the RHS
def rhs_sym(s, u, sc: Lift3DScenario):
    """State derivative and outputs (dict name -> SX) as CasADi expressions.

    ``s``: SX (:data:`N_STATE`,), see :data:`STATE_NAMES`; ``u``: SX (9,) inputs
    ``(x_t, z_t, vx_t, vz_t, ax_t, az_t, L, L_dot, L_ddot)``; parameters from ``sc``
    are embedded as constants.
    """
    p, gr, fr, rg, hk, cr = sc.payload, sc.ground, sc.friction, sc.rigging, sc.hook, sc.crane
    m, mh, H = p.mass, hk.mass, cr.trolley_height
    Jb = ca.DM(p.inertia_matrix)
    Jinv = ca.DM(np.linalg.inv(p.inertia_matrix))
    r, q = s[0:3], s[3:7]
    ph, ch = s[7], s[8]
    v, w = s[9:12], s[12:15]
    phd, chd = s[15], s[16]
    zeta = s[17:25]
    xt, zt, vxt, vzt, axt, azt, L, Ld, Ldd = (u[i] for i in range(N_INPUT))

    qq = ca.dot(q, q)
    qn = q / ca.sqrt(qq)
    R = rotmat(qn)

    def point(body):
        b = ca.DM(body)
        arm = ca.mtimes(R, b)
        return arm, r + arm, v + ca.mtimes(R, ca.cross(w, b))

    # Hook on the rope (spherical pendulum in Cardan angles).
    sp, cp, sx, cx = ca.sin(ph), ca.cos(ph), ca.sin(ch), ca.cos(ch)
    n = ca.vertcat(sp * cx, -cp * cx, sx)
    n_p = ca.vertcat(cp * cx, sp * cx, 0.0)
    n_c = ca.vertcat(-sp * sx, cp * sx, cx)
    n_pp = ca.vertcat(-sp * cx, cp * cx, 0.0)
    n_pc = ca.vertcat(-cp * sx, -sp * sx, 0.0)
    n_cc = -n
    rt = ca.vertcat(xt, H, zt)
    vt = ca.vertcat(vxt, 0.0, vzt)
    at = ca.vertcat(axt, 0.0, azt)
    rh = rt + L * n
    vh = vt + Ld * n + L * (n_p * phd + n_c * chd)

    # Ground contact and friction at the four bottom corners (crane_core.contact).
    forces, arms, pen_energy, out = [], [], 0.0, {}
    zdots = []
    for k, (c, body) in enumerate(zip(CORNER_NAMES, p.corners())):
        arm, pos, vel = point(body)
        fn = contact.normal_force(pos[1], vel[1], gr.stiffness, gr.damping)
        f1, f2, zd1, zd2 = contact.friction_force_2d(fr.law, vel[0], vel[2], zeta[2 * k],
                                                     zeta[2 * k + 1], fn, fr)
        forces.append(ca.vertcat(f1, fn, f2))
        arms.append(arm)
        zdots += [zd1, zd2]
        pen_energy = pen_energy + 0.5 * gr.stiffness * ca.fmax(-pos[1], 0.0) ** 2
        for i, a in enumerate("xyz"):
            out[f"corner_{c}_{a}"] = pos[i]
            out[f"corner_{c}_v{a}"] = vel[i]
        out[f"normal_{c}"] = fn
        out[f"friction_{c}_x"] = f1
        out[f"friction_{c}_z"] = f2

    # Sling legs: tension-only spring-dampers from the attachment points to the hook.
    F_hook = ca.vertcat(0.0, -mh * G, 0.0)
    leg_energy = 0.0
    for j, (ax_, az_) in zip(leg_names(rg.legs), rg.attachments()):
        arm, pos, vel = point([ax_, p.height / 2, az_])
        d = rh - pos
        ell = ca.sqrt(ca.dot(d, d))
        e = d / ell
        ell_dot = ca.dot(e, vh - vel)
        stretch = ell - rg.length
        t = ca.if_else(stretch > 0, ca.fmax(0.0, rg.stiffness * stretch
                                           + rg.damping * ell_dot), 0.0)
        leg_energy = leg_energy + 0.5 * rg.stiffness * ca.fmax(stretch, 0.0) ** 2
        forces.append(t * e)
        arms.append(arm)
        F_hook = F_hook - t * e
        out[f"sling_{j}"] = t

    # Payload: Newton (6a, 6b) and Euler (6c) in body axes.
    F = ca.vertcat(0.0, -m * G, 0.0)
    M = ca.DM.zeros(3)
    for arm, f in zip(arms, forces):
        F = F + f
        M = M + ca.cross(arm, f)
    a_p = F / m
    Mb = ca.mtimes(R.T, M)
    wdot = ca.mtimes(Jinv, Mb - ca.cross(w, ca.mtimes(Jb, w)))
    qdot = 0.5 * _qmul(q, ca.vertcat(0.0, w)) + sc.quaternion_gain * (1.0 - qq) * q

    # Hook (spherical pendulum); the rope tension drops out of the projections.
    (k1, c1), (k2, c2) = cr.axis_pulley()
    b = at + 2.0 * Ld * (n_p * phd + n_c * chd) + L * (n_pp * phd**2 + 2.0 * n_pc * phd * chd
                                                       + n_cc * chd**2)
    Fe = F_hook - mh * b
    phdd = (L * ca.dot(n_p, Fe) - k1 * ph - c1 * phd) / (mh * L * L * cx * cx)
    chdd = (L * ca.dot(n_c, Fe) - k2 * ch - c2 * chd) / (mh * L * L)

    sdot = ca.vertcat(v, qdot, phd, chd, a_p, wdot, phdd, chdd, *zdots)

    roll, pitch, yaw = euler_ypr(R)
    Jw = ca.mtimes(Jb, w)
    Lw = ca.mtimes(R, Jw)                         # angular momentum about the centre, world
    energy = (0.5 * m * ca.dot(v, v) + 0.5 * ca.dot(w, Jw) + 0.5 * mh * ca.dot(vh, vh)
              + m * G * r[1] + mh * G * rh[1] + pen_energy + leg_energy
              + 0.5 * k1 * ph**2 + 0.5 * k2 * ch**2)
    out.update({
        "payload_x": r[0], "payload_y": r[1], "payload_z": r[2],
        "roll": roll, "pitch": pitch, "yaw": yaw, "quat_norm": ca.sqrt(qq),
        "hook_x": rh[0], "hook_y": rh[1], "hook_z": rh[2], "hoist_phi": ph, "hoist_chi": ch,
        "hoist_angle": ca.acos(ca.fmin(1.0, cp * cx)),
        "hoist_length": L, "hoist_rate": Ld,
        # rope tension from the hook's radial equation (n . J q_dd = 0)
        "hoist_tension": ca.dot(n, Fe) - mh * Ldd,
        "trolley_x": xt, "trolley_z": zt, "trolley_vx": vxt, "trolley_vz": vzt,
        "trolley_ax": axt, "trolley_az": azt, "energy": energy,
        "ang_mom_x": Lw[0], "ang_mom_y": Lw[1], "ang_mom_z": Lw[2],
        "omega_world_y": ca.mtimes(R, w)[1],
    })
    return sdot, out


# ----------------------------------------------------------------- schedules
def hanging_drop(sc: Lift3DScenario) -> float:
    """Height of the hook above the payload's top face when it hangs at rest, m
    (symmetric sling: each of n legs carries m g / (n cos gamma), stretched by
    that over K_leg; a few fixed-point steps)."""
    rg = sc.rigging
    a, ell0, k, nl = rg.radius, rg.length, rg.stiffness, rg.legs
    ell = ell0
    for _ in range(20):
        drop = math.sqrt(ell**2 - a**2)
        t = sc.weight / (nl * drop / ell)
        ell = ell0 + t / k
    return math.sqrt(ell**2 - a**2)


def initial_geometry(sc: Lift3DScenario):
    """(y0, L0, phi0, chi0, L_stop) of the rigid start: payload flat on its four corners
    at m g / (4 K) penetration, hook above its centre with the legs at their unstretched
    length, hoist rope from the pulley (0, H, 0) to the hook."""
    p, H, rg = sc.payload, sc.crane.trolley_height, sc.rigging
    pen = sc.static_penetration
    y0 = p.height / 2 - pen
    y_hook = p.height - pen + math.sqrt(rg.length**2 - rg.radius**2)
    d = np.array([-sc.offset[0], y_hook - H, -sc.offset[1]])
    L0 = float(np.linalg.norm(d))
    chi0 = math.asin(d[2] / L0)
    phi0 = math.atan2(d[0], -d[1])
    L_stop = H - hanging_drop(sc) - p.height - sc.lift_height
    return y0, L0, phi0, chi0, L_stop


def hoist_schedule(sc: Lift3DScenario):
    """(L0, L_stop, t_ramp, v_peak, t_stop): the 2-D model's trapezoidal hoist profile
    (:func:`liftoff.dynamics.trapezoid_schedule`: linear ramps of ``hoist.ramp_time``,
    peak ``hoist.speed``, a triangle when the distance is short) from the 3-D start to
    the hang height."""
    _, L0, _, _, L_stop = initial_geometry(sc)
    return trapezoid_schedule(L0, L_stop, sc.hoist.speed, sc.hoist.ramp_time)


def hoist_sym(t, sc: Lift3DScenario, L0=None):
    """(L, L_dot, L_ddot) of the hoist schedule at (symbolic) time t (the 2-D profile,
    :func:`liftoff.dynamics.hoist_profile_sym`)."""
    sched = hoist_schedule(sc)
    if sched[3] == 0.0:
        return ca.SX(sched[0]) + 0 * t, 0 * t, 0 * t
    return hoist_profile_sym(t, sched)


def travel_sym(t, sc: Lift3DScenario):
    """Prescribed pulley motion (x, z, vx, vz, ax, az) at time t: a quintic rest-to-rest
    move of ``sc.travel`` (all zero without a move)."""
    tr = sc.travel
    if not tr.active:
        z = 0 * t
        return z, z, z, z, z, z
    T = tr.duration
    tau = ca.fmin(1.0, ca.fmax(0.0, (t - tr.start_time) / T))
    inside = ca.logic_and(t > tr.start_time, t < tr.start_time + T)
    sig = tau**3 * (10 - 15 * tau + 6 * tau**2)
    sig1 = ca.if_else(inside, 30 * tau**2 * (1 - tau) ** 2 / T, 0.0)
    sig2 = ca.if_else(inside, 60 * tau * (1 - tau) * (1 - 2 * tau) / T**2, 0.0)
    dx, dz = tr.x_distance, tr.z_distance
    return dx * sig, dz * sig, dx * sig1, dz * sig1, dx * sig2, dz * sig2


# ----------------------------------------------------------------- static balance
def _pose_state(sc: Lift3DScenario, w, bristle: bool):
    """Full state (SX) of the balance unknowns, at rest with the centre at
    ``(-offset_x, y, -offset_z)``.

    ``w = (y, g1, g3, phi, chi)``, with the bristle law ``+ (zx, zz, twist)``.  Attitude
    ``q_yaw (x) (1, g/2)/|.|`` with ``g = (g1, 0, g3)`` (roll and pitch; smooth near rest;
    the yaw stays the initial yaw).  The bristle deflection of corner i is
    ``(zx, zz) + twist * (y^ x r_i)``: a common slide and a twist about the vertical, so
    the corners can hold a force and a yaw moment.
    """
    qy = ca.DM(quat_from_yaw(sc.initial_yaw))
    y, g, ph, ch = w[0], ca.vertcat(w[1], 0.0, w[2]), w[3], w[4]
    dq = ca.vertcat(1.0, g / 2) / ca.sqrt(1.0 + ca.dot(g, g) / 4)
    q = _qmul(qy, dq)
    if bristle:
        R0 = rotmat(quat_from_yaw(sc.initial_yaw))
        arms = [np.array(ca.mtimes(R0, ca.DM(b))).ravel() for b in sc.payload.corners()]
        zeta = ca.vertcat(*[ca.vertcat(w[5] + w[7] * a[2], w[6] - w[7] * a[0]) for a in arms])
    else:
        zeta = ca.DM.zeros(8)
    return ca.vertcat(-sc.offset[0], y, -sc.offset[1], q, ph, ch, ca.DM.zeros(8), zeta)


def _balance_function(sc: Lift3DScenario, f: ca.Function | None = None):
    """(Function w -> (residual, Jacobian), w -> full state, number of unknowns)."""
    bristle = sc.friction.law == "bristle"
    nw = 8 if bristle else 5
    wsym = ca.SX.sym("w", nw)
    s_full = _pose_state(sc, wsym, bristle)
    if f is None:                                # the RHS at t = 0: everything at rest
        sd, _ = rhs_sym(s_full, inputs_open_loop(ca.SX(0.0), sc), sc)
    else:
        sd = f(0.0, s_full)
    idx = [10, 12, 14, 15, 16] + ([9, 11, 13] if bristle else [])
    res = ca.vertcat(*[sd[i] for i in idx])
    fr = ca.Function("balance", [wsym], [res, ca.jacobian(res, wsym)])
    return fr, ca.Function("pose", [wsym], [s_full]), nw


def _newton(sc: Lift3DScenario, fr: ca.Function, w0: np.ndarray):
    """Force-scaled least-squares Newton with capped, backtracked steps: (w, |r| in N)
    (:func:`liftoff.balance.scaled_newton`; stop when every residual acceleration is
    below 1e-10, backtracking down to 1e-8 of a step)."""
    p, bristle = sc.payload, sc.friction.law == "bristle"
    L0 = initial_geometry(sc)[1]
    Jd = np.diag(p.inertia_matrix)
    mhl = sc.hook.mass * L0
    scale = np.array([p.mass, Jd[0] / p.height, Jd[2] / p.width, mhl, mhl]
                     + ([p.mass, p.mass, Jd[1] / p.width] if bristle else []))
    cap = np.array([1e-2, 5e-2, 5e-2, 5e-2, 5e-2] + ([1e-3, 1e-3, 1e-3] if bristle else []))
    return scaled_newton(fr, w0, scale, cap,
                         converged=lambda rv, f: np.max(np.abs(rv)) < 1e-10, min_step=1e-8)


def _settled_guess(sc: Lift3DScenario, s0: np.ndarray, nw: int, t_settle: float = 3.0):
    """Balance unknowns after letting the system settle for ``t_settle`` s with the hoist
    held (the real dynamics, CVODES), the centre then put back at the offset: a start for
    Newton where the legs that hold the hook are already taut."""
    t = ca.SX.sym("t")
    s = ca.SX.sym("s", N_STATE)
    sd, _ = rhs_sym(s, inputs_open_loop(ca.SX(0.0), sc), sc)
    integ = ca.integrator("settle", "cvodes", {"t": t, "x": s, "ode": sd}, 0.0, t_settle,
                          {"abstol": 1e-9, "reltol": 1e-7, "max_num_steps": 200000})
    try:
        st = np.array(integ(x0=s0)["xf"], dtype=float).ravel()
    except RuntimeError:
        return None
    if not np.all(np.isfinite(st)):
        return None
    qy = quat_from_yaw(sc.initial_yaw) * np.array([1, -1, -1, -1])
    q = st[3:7] / np.linalg.norm(st[3:7])
    dq = np.array(_qmul(ca.DM(qy), ca.DM(q))).ravel()
    g = 2.0 * dq[1:] / dq[0]
    w = [st[1], g[0], g[2], st[7], st[8]]
    if nw == 8:
        w += [float(np.mean(st[17:25:2])), float(np.mean(st[18:25:2])), 0.0]
    return np.array(w)


def initial_state(sc: Lift3DScenario, f: ca.Function) -> np.ndarray:
    """Static balance at t = 0: the payload resting on its corners and the hook hanging
    still, the centre held at ``(-offset_x, ., -offset_z)``.

    Newton's method (force-scaled residual, least squares, capped and backtracked steps)
    from the rigid start of :func:`initial_geometry` on the accelerations of y, of the
    roll and pitch rates and of the two hook angles; with the bristle law also of x, z
    and the yaw rate, through a common bristle slide and twist of the four corners (see
    :func:`_pose_state`).  ``f``: ``(t, s) -> s_dot`` of the model.  With the Coulomb law
    the hook's small sideways pull (and the yaw moment of an unevenly loaded bridle) is
    carried by a creep of micrometres, as in 2-D.

    Fallbacks: far off-centre the hook starts inclined with the legs slack and Newton
    can stall before the legs that must hold the hook pull taut (about 1 in 6 offsets of
    a 1.2 m x 90 deg plane, around 60 deg).  Then (1) the real dynamics settle for 3 s
    with the hoist held (:func:`_settled_guess`) and Newton restarts from there; if that
    fails too, (2) the balance is continued in the hook's mass from 5 % to 100 % in 20
    stages (the 2-D fallback).  A warning gives a residual still above 1e-6 of the
    weight; the simulation then starts from the best state found.
    """
    bristle = sc.friction.law == "bristle"
    fr, pose, nw = _balance_function(sc, f)
    y0, _, phi0, chi0, _ = initial_geometry(sc)
    w0 = np.array([y0, 0.0, 0.0, phi0, chi0] + ([0.0, 0.0, 0.0] if bristle else []))
    wk, fk = _newton(sc, fr, w0)
    if not fk < 1e-6 * sc.weight:                # 1. settle the real dynamics, then Newton
        guess = _settled_guess(sc, np.array(pose(w0), dtype=float).ravel(), nw)
        if guess is not None:
            wc, fc = _newton(sc, fr, guess)
            if fc < fk:
                wk, fk = wc, fc
    if not fk < 1e-6 * sc.weight:                # 2. continuation in the hook's mass
        wc = w0.copy()
        for frac in np.linspace(0.05, 1.0, 20):
            sk = replace(sc, hook=replace(sc.hook, mass=sc.hook.mass * frac))
            wc, fc = _newton(sk, _balance_function(sk)[0], wc)
        wc, fc = _newton(sc, fr, wc)
        if fc < fk:
            wk, fk = wc, fc
    if not fk < 1e-6 * sc.weight:
        log.warning("3-D static balance did not converge (residual force %.3g N)", fk)
    return np.array(pose(wk), dtype=float).ravel()


# ----------------------------------------------------------------- model
@dataclass(frozen=True)
class Model3D:
    """Compiled CasADi functions of one 3-D scenario (as :class:`liftoff.dynamics.Model`).

    f : (t, s) -> s_dot; jac : (t, s) -> d s_dot / d s; outputs : (t, s) -> vector in
    ``output_names`` order; dae : dict for ``casadi.integrator``; s0 : initial state;
    output_names : tuple; plan : controller plan or None.
    """

    f: ca.Function
    jac: ca.Function
    outputs: ca.Function
    dae: dict
    s0: tuple
    output_names: tuple
    plan: object = None


def inputs_open_loop(t, sc: Lift3DScenario):
    """Input vector u(t) of the open loop: prescribed travel and the hoist schedule."""
    xt, zt, vx, vz, ax, az = travel_sym(t, sc)
    L, Ld, Ldd = hoist_sym(t, sc)
    return ca.vertcat(xt, zt, vx, vz, ax, az, L, Ld, Ldd)


def open_loop_model(sc: Lift3DScenario) -> Model3D:
    """The CasADi model of ``sc`` without auto-centring (use :func:`build_model3d`)."""
    t = ca.SX.sym("t")
    s = ca.SX.sym("s", N_STATE)
    u = inputs_open_loop(t, sc)
    sdot, out = rhs_sym(s, u, sc)
    names = OUTPUT_NAMES[sc.rigging.legs]
    f = ca.Function("liftoff3d_rhs", [t, s], [sdot], ["t", "s"], ["s_dot"])
    jac = ca.Function("liftoff3d_jac", [t, s], [ca.jacobian(sdot, s)], ["t", "s"], ["J"])
    outputs = ca.Function("liftoff3d_out", [t, s], [ca.vertcat(*[out[k] for k in names])])
    s0 = tuple(initial_state(sc, f))
    return Model3D(f, jac, outputs, {"t": t, "x": s, "ode": sdot}, s0, names)


def planar_state(s2d, angle: float = 0.0) -> np.ndarray:
    """The 3-D state of a 2-D state ``(x, y, alpha, phi, x_dot, y_dot, alpha_dot, phi_dot,
    z_C, z_D)`` (see :func:`liftoff.spatial.params.from_planar`; ``angle`` turns the lift
    about the vertical, as there)."""
    x, y, al, ph, vx, vy, om, phd, zc, zd = (float(v) for v in s2d[:10])
    ca_, sa = math.cos(angle), math.sin(angle)
    qy = quat_from_yaw(angle)
    qa = np.array([math.cos(al / 2), 0.0, 0.0, math.sin(al / 2)])
    q = np.array(_qmul(ca.DM(qy), ca.DM(qa))).ravel()
    # the 2-D plane's horizontal axis is (cos a, 0, -sin a); its pendulum angle phi maps to
    # (phi, chi) = (phi, 0) at a = 0 and (0, -phi) at a = 90 deg (only these are exact)
    if abs(sa) < 1e-12:
        phi3, chi3, phd3, chd3 = ph * ca_, 0.0, phd * ca_, 0.0
    elif abs(ca_) < 1e-12:
        phi3, chi3, phd3, chd3 = 0.0, -ph * sa, 0.0, -phd * sa
    else:
        raise ValueError("planar_state maps 2-D states only at angles 0 or +-90 deg")
    zeta = [zc * ca_, -zc * sa, zc * ca_, -zc * sa, zd * ca_, -zd * sa, zd * ca_, -zd * sa]
    return np.array([x * ca_, y, -x * sa, *q, phi3, chi3, vx * ca_, vy, -vx * sa,
                     0.0, 0.0, om, phd3, chd3, *zeta])

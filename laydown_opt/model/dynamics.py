"""Inverse dynamics of the lay-down (paper eqs. 9-13, corrected): the one place they live.

The payload is a rigid body pinned at O, centre of mass G at distance ``d`` from O
(``d = L/2`` for the paper's uniform beam), inertia ``I`` about O
(``m L^2 / 3`` for the uniform beam).  With ``phi`` clockwise from vertical,
``r_G = d (sin phi, cos phi)`` (eq. 9) and, differentiating twice (eq. 10, the
component form printed in the paper is right)::

    a_G = d (phi_dd cos phi - phi_d^2 sin phi,  -phi_dd sin phi - phi_d^2 cos phi)

Counter-clockwise moments about O (eq. 11, corrected per ERRATA: the cable term
is ``T L (cos theta sin phi - sin theta cos phi) = T L sin(phi - theta)``)::

    T L sin(phi - theta) - m g d sin phi = -I phi_dd
    =>  T = (m g d sin phi - I phi_dd) / (L sin(phi - theta))

and the pivot reactions from Newton's law on G (eqs. 12, 13)::

    F_i = m a_Gx - T sin theta
    F_j = m g + m a_Gy - T cos theta

With ``phi_d = phi_dd = 0`` and ``d = L/2`` these reduce to the static forms (18),
with the ERRATA correction ``T = m g sin phi / (2 sin(phi - theta))``.

``forces_sym`` takes (phi, phi_dot, phi_ddot, theta) and ``motor_forces_sym`` the
motor states (x, x_dot, x_ddot, l, l_dot, l_ddot) through :mod:`.geometry`; both
accept CasADi symbols (the optimiser) or floats.  :func:`evaluate` is the
vectorised numeric front end that every other module (envelope, verification,
plots) calls, so numbers and the NLP come from the same expressions.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from laydown_opt.config import G, Payload
from laydown_opt.model.geometry import (
    angle_accelerations_sym,
    angle_rates_sym,
    angles_from_config_sym,
    call_vectorised,
    check_reachable,
)

__all__ = ["forces_sym", "motor_forces_sym", "evaluate", "evaluate_angles", "static_forces"]


def forces_sym(phi, phi_dot, phi_ddot, theta, m, L, d, I, g=G):
    """Cable tension and pivot reactions, N (eqs. 11-13 corrected).

    Parameters
    ----------
    phi, phi_dot, phi_ddot : rad, rad/s, rad/s^2.  Payload angle from vertical and rates.
    theta : rad.  Cable angle from vertical (trolley to the right of P when positive).
    m : kg; L : m (O to P); d : m (O to G); I : kg m^2 about O; g : m/s^2.

    Returns
    -------
    T, F_i, F_j : cable tension; horizontal (+ right) and vertical (+ up) pivot reaction
        on the payload.
    """
    T = (m * g * d * ca.sin(phi) - I * phi_ddot) / (L * ca.sin(phi - theta))
    a_gx = d * (phi_ddot * ca.cos(phi) - phi_dot**2 * ca.sin(phi))
    a_gy = d * (-phi_ddot * ca.sin(phi) - phi_dot**2 * ca.cos(phi))
    F_i = m * a_gx - T * ca.sin(theta)
    F_j = m * g + m * a_gy - T * ca.cos(theta)
    return T, F_i, F_j


def motor_forces_sym(x, x_dot, x_ddot, l, l_dot, l_ddot, m, L, d, I, H, g=G):
    """(phi, theta, phi_dot, theta_dot, phi_ddot, T, F_i, F_j) from the motor states.

    Trolley position x (m, from the pivot), cable length l (m) and their first two
    derivatives; the angles follow from the stable-branch closure (eq. 8).
    """
    phi, theta = angles_from_config_sym(x, l, L, H)
    phid, thetad = angle_rates_sym(phi, theta, l, x_dot, l_dot, L)
    phidd, _ = angle_accelerations_sym(phi, theta, phid, thetad, l, l_dot, x_ddot, l_ddot, L)
    T, F_i, F_j = forces_sym(phi, phid, phidd, theta, m, L, d, I, g)
    return phi, theta, phid, thetad, phidd, T, F_i, F_j


_MOTOR_OUT = ["phi", "theta", "phi_dot", "theta_dot", "phi_ddot", "T", "F_i", "F_j"]


@lru_cache(maxsize=None)
def _motor_function() -> ca.Function:
    names = ["x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot", "m", "L", "d", "I", "H"]
    syms = [ca.SX.sym(n) for n in names]
    out = motor_forces_sym(*syms)
    return ca.Function("motor_forces", syms, list(out), names, _MOTOR_OUT)


@lru_cache(maxsize=None)
def _angle_function() -> ca.Function:
    names = ["phi", "phi_dot", "phi_ddot", "theta", "m", "L", "d", "I"]
    syms = [ca.SX.sym(n) for n in names]
    return ca.Function("forces", syms, list(forces_sym(*syms)), names, ["T", "F_i", "F_j"])


def _payload_args(payload: Payload):
    return (payload.mass, payload.length, payload.com_distance, payload.inertia_about_pivot)


def evaluate(payload: Payload, trolley_height: float, x, x_dot, x_ddot, l, l_dot, l_ddot
             ) -> dict[str, np.ndarray]:
    """Numeric angles, rates and forces from trolley/hoist motion samples (vectorised).

    Returns a dict with ``phi, theta, phi_dot, theta_dot, phi_ddot`` (rad...) and
    ``T, F_i, F_j`` (N), arrays shaped like the broadcast inputs.  Raises
    :class:`~laydown_opt.model.geometry.ReachabilityError` for an unreachable sample.
    """
    L, H = payload.length, float(trolley_height)
    check_reachable(x, l, L, H)  # clear error for unreachable samples (numpy only)
    arrs = np.broadcast_arrays(*[np.asarray(a, dtype=float) for a in
                                 (x, x_dot, x_ddot, l, l_dot, l_ddot)])
    shape = arrs[0].shape
    rows = [a.reshape(1, -1) for a in arrs]
    out = call_vectorised(_motor_function(), rows, (*_payload_args(payload), H))
    return {k: v.reshape(shape) for k, v in zip(_MOTOR_OUT, out)}


def evaluate_angles(payload: Payload, phi, phi_dot, phi_ddot, theta) -> dict[str, np.ndarray]:
    """Numeric T, F_i, F_j (N) from payload and cable angles and payload rates (vectorised)."""
    arrs = np.broadcast_arrays(*[np.asarray(a, dtype=float) for a in
                                 (phi, phi_dot, phi_ddot, theta)])
    shape = arrs[0].shape
    rows = [a.reshape(1, -1) for a in arrs]
    out = call_vectorised(_angle_function(), rows, _payload_args(payload))
    return {k: v.reshape(shape) for k, v in zip(["T", "F_i", "F_j"], out)}


def static_forces(payload: Payload, phi, theta) -> dict[str, np.ndarray]:
    """T, F_i, F_j at rest (phi_dot = phi_ddot = 0), from the same expressions as the dynamics."""
    z = np.zeros(np.broadcast(np.asarray(phi), np.asarray(theta)).shape)
    return evaluate_angles(payload, phi, z, z, theta)

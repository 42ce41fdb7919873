"""Compliant ground contact and friction laws (paper eqs. 1-5): the one place they live.

Every function takes CasADi symbols (``SX``/``MX``) or numbers and returns an
expression of the same kind, so the integrator, an optimiser or another package
(for example a compliant pivot under a lay-down profile) builds its model from
these same expressions.  Numeric evaluation of floats works too (CasADi returns
floats or ``DM``); for vectorised numbers wrap them in a ``casadi.Function``.

Sign conventions
----------------
* ``delta`` is the height of the contact point above the ground, m: negative while
  it penetrates.  ``delta_dot`` is its vertical velocity, m/s (negative = moving down).
* ``v`` is the tangential slip velocity of the body's contact point relative to the
  ground, m/s.  The returned friction force acts on the body, along +x; it opposes
  ``v`` when sliding.

Normal law (eqs. 2-5, with the ERRATA correction of eq. 4)::

    F_NK = -K delta            if delta <= 0, else 0                     (3)
    F_NC = -C delta_dot        if delta <= 0 and delta_dot <= 0, else 0  (4, corrected)
    F_N  = F_NK + F_NC >= 0                                              (5)

As printed, (4) reads ``+C delta_dot``: with ``delta_dot <= 0`` that is a pull into
the ground.  The damper pushes only while the point penetrates *and* moves down
("one-way" damper), so the ground never pulls and the separating body is not held.

Friction: the Stribeck envelope (section 2.1)::

    mu(v) = mu_k + (mu_s - mu_k) exp(-|v| / v_m)

and two interchangeable laws with that envelope:

:func:`coulomb_friction`
    The paper's regularised Coulomb law ``F = -mu(v) F_N tanh(v / v_reg)``.  No true
    stiction: under a tangential load ``F_t < mu_s F_N`` it creeps at about
    ``v_reg * atanh(F_t / (mu F_N))``.  Harmless for lift-off metrics, wrong where a
    slip distance is the answer.
:func:`bristle_friction`
    A LuGre-type bristle law (one internal state ``z`` per contact, m)::

        z_dot = v - sigma0 |v| z / mu(v)
        F     = -F_N (sigma0 z + sigma1 z_dot + sigma2 v)

    Steady sliding gives ``F = -mu(v) F_N sign(v)`` (the same envelope); below
    ``mu_s F_N`` the body is held by the bristle spring after a pre-sliding
    displacement of at most ``mu_s / sigma0``: true stiction, no creep.  Its
    regularisation is the bristle compliance ``1 / sigma0``.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["normal_force", "stribeck_coefficient", "coulomb_friction", "bristle_friction",
           "bristle_state_rate", "friction_force"]


def normal_force(delta, delta_dot, stiffness, damping):
    """Ground normal force on a contact point, N (eqs. 3-5, eq. 4 sign corrected).

    Parameters
    ----------
    delta : SX/MX/float, m.  Height of the point above the ground (negative = penetrating).
    delta_dot : SX/MX/float, m/s.  Its vertical velocity.
    stiffness : float, N/m.  K_s (Table 1 K_ground).
    damping : float, N s/m.  C_d (Table 1 C_ground); acts only while penetrating and
        moving down.

    Returns
    -------
    F_N : same kind as ``delta``, N, >= 0 by construction.
    """
    pen = ca.fmax(-delta, 0.0)                                   # (3): -delta while delta <= 0
    f_k = stiffness * pen
    # (4), ERRATA: F_NC = -C delta_dot while delta <= 0 and delta_dot <= 0, else 0.
    f_c = ca.if_else(delta <= 0, damping * ca.fmax(-delta_dot, 0.0), 0.0)
    return f_k + f_c                                             # (5)


def stribeck_coefficient(v, mu_static, mu_kinetic, stribeck_velocity):
    """Stribeck envelope mu(v) = mu_k + (mu_s - mu_k) exp(-|v| / v_m) (section 2.1).

    Parameters
    ----------
    v : SX/MX/float, m/s.  Slip velocity.
    mu_static, mu_kinetic : float.  mu_s (at v = 0) and mu_k (as |v| -> inf).
    stribeck_velocity : float, m/s.  v_m.
    """
    return mu_kinetic + (mu_static - mu_kinetic) * ca.exp(-ca.fabs(v) / stribeck_velocity)


def coulomb_friction(v, normal, mu_static, mu_kinetic, stribeck_velocity, reg_velocity):
    """Regularised Coulomb friction with the Stribeck envelope, N (eq. 1 regularised).

    ``F = -mu(v) F_N tanh(v / v_reg)``: a steep smooth slope ``mu_s F_N / v_reg`` through
    zero slip replaces the stick-slip discontinuity (the paper's "regularized" law).

    Parameters
    ----------
    v : SX/MX/float, m/s.  Slip velocity of the body's contact point.
    normal : SX/MX/float, N.  Normal force F_N >= 0.
    mu_static, mu_kinetic, stribeck_velocity : see :func:`stribeck_coefficient`.
    reg_velocity : float, m/s.  v_reg; pick it so results do not change when halved.

    Returns
    -------
    F_t : N, tangential force on the body (opposes ``v``).
    """
    mu = stribeck_coefficient(v, mu_static, mu_kinetic, stribeck_velocity)
    return -mu * normal * ca.tanh(v / reg_velocity)


def bristle_state_rate(v, z, mu_static, mu_kinetic, stribeck_velocity, bristle_stiffness):
    """Bristle deflection rate z_dot = v - sigma0 |v| z / mu(v), m/s (LuGre-type).

    ``z`` is the mean bristle deflection, m (``|z| <= mu_s / sigma0`` if it starts there).
    The envelope enters as ``mu(v)`` so that steady sliding reproduces the Stribeck curve.
    """
    mu = stribeck_coefficient(v, mu_static, mu_kinetic, stribeck_velocity)
    return v - bristle_stiffness * ca.fabs(v) * z / mu


def bristle_friction(v, z, normal, mu_static, mu_kinetic, stribeck_velocity,
                     bristle_stiffness, bristle_damping, bristle_viscous=0.0):
    """Bristle (LuGre-type) friction force and state rate.

    Parameters
    ----------
    v : SX/MX/float, m/s.  Slip velocity of the body's contact point.
    z : SX/MX/float, m.  Bristle deflection (integrate ``z_dot``; start at 0 or at rest).
    normal : SX/MX/float, N.  Normal force F_N >= 0 (the force scales with it, so the
        contact carries no friction while it is off the ground).
    mu_static, mu_kinetic, stribeck_velocity : see :func:`stribeck_coefficient`.
    bristle_stiffness : float, 1/m.  sigma0; pre-sliding displacement mu_s / sigma0.
    bristle_damping : float, s/m.  sigma1 (per unit normal force).
    bristle_viscous : float, s/m.  sigma2 (per unit normal force); default 0.

    Returns
    -------
    (F_t, z_dot) : N and m/s.  Tangential force on the body and the state rate.
    """
    z_dot = bristle_state_rate(v, z, mu_static, mu_kinetic, stribeck_velocity,
                               bristle_stiffness)
    force = -normal * (bristle_stiffness * z + bristle_damping * z_dot + bristle_viscous * v)
    return force, z_dot


def friction_force(law, v, z, normal, friction):
    """Dispatch on a :class:`liftoff.params.Friction` record.

    Returns ``(F_t, z_dot)``; for the Coulomb law ``z`` is ignored and ``z_dot`` is 0.
    """
    f = friction
    if law == "coulomb":
        return (coulomb_friction(v, normal, f.mu_static, f.mu_kinetic, f.stribeck_velocity,
                                 f.reg_velocity), 0.0 * v)
    if law == "bristle":
        return bristle_friction(v, z, normal, f.mu_static, f.mu_kinetic, f.stribeck_velocity,
                                f.bristle_stiffness, f.bristle_damping, f.bristle_viscous)
    raise ValueError(f"friction law {law!r} is not one of 'coulomb', 'bristle'")


# ----------------------------------------------------------------- 2-D tangential forms
# The same laws for a contact point that slips in a ground *plane* (a 3-D body on flat
# ground): the slip velocity is a vector (v_1, v_2) in the plane, the force is a vector
# in the same plane, and the scalar laws above are their restriction to v_2 = 0 (the
# friction is isotropic: rotating the slip rotates the force).  The slip speed is
# ``s = sqrt(v_1^2 + v_2^2 + speed_floor^2)``: a floor of 1e-12 m/s keeps the expressions
# and their Jacobians finite at rest and changes nothing measurable (relative
# ``speed_floor^2 / v^2``; at v_2 = 0 the forms equal the scalar ones to rounding for
# |v_1| > 1e-10 m/s, tested).

SPEED_FLOOR = 1e-12
"""m/s: regularising floor of the slip speed in the 2-D tangential forms."""


def slip_speed(v1, v2, speed_floor=SPEED_FLOOR):
    """Slip speed ``sqrt(v1^2 + v2^2 + speed_floor^2)`` of a point slipping in a plane, m/s."""
    return ca.sqrt(v1 * v1 + v2 * v2 + speed_floor * speed_floor)


def coulomb_friction_2d(v1, v2, normal, mu_static, mu_kinetic, stribeck_velocity,
                        reg_velocity, speed_floor=SPEED_FLOOR):
    """Regularised Coulomb-Stribeck friction in the ground plane, N (2-D tangential form).

    ``F = -mu(s) F_N tanh(s / v_reg) (v1, v2) / s`` with ``s`` the slip speed: the
    magnitude is the scalar law's ``mu(s) F_N tanh(s / v_reg)``, the direction opposes
    the slip.  At ``v2 = 0`` it is :func:`coulomb_friction` of ``v1``.

    Returns ``(F_1, F_2)``, N, on the body.
    """
    s = slip_speed(v1, v2, speed_floor)
    mu = stribeck_coefficient(s, mu_static, mu_kinetic, stribeck_velocity)
    g = -mu * normal * ca.tanh(s / reg_velocity) / s
    return g * v1, g * v2


def bristle_friction_2d(v1, v2, z1, z2, normal, mu_static, mu_kinetic, stribeck_velocity,
                        bristle_stiffness, bristle_damping, bristle_viscous=0.0,
                        speed_floor=SPEED_FLOOR):
    """Bristle (LuGre-type) friction in the ground plane: a deflection vector per contact.

    ``z_dot = v - sigma0 s z / mu(s)`` (vectors in the plane, ``s`` the slip speed),
    ``F = -F_N (sigma0 z + sigma1 z_dot + sigma2 v)``.  Steady sliding gives
    ``|F| = mu(s) F_N`` opposite the slip (the same envelope as the scalar law); below
    ``mu_s F_N`` in any direction the body is held after a pre-slide of at most
    ``mu_s / sigma0``.  At ``v2 = z2 = 0`` it is :func:`bristle_friction`.

    Returns ``(F_1, F_2, z1_dot, z2_dot)``.
    """
    s = slip_speed(v1, v2, speed_floor)
    mu = stribeck_coefficient(s, mu_static, mu_kinetic, stribeck_velocity)
    zd1 = v1 - bristle_stiffness * s * z1 / mu
    zd2 = v2 - bristle_stiffness * s * z2 / mu
    f1 = -normal * (bristle_stiffness * z1 + bristle_damping * zd1 + bristle_viscous * v1)
    f2 = -normal * (bristle_stiffness * z2 + bristle_damping * zd2 + bristle_viscous * v2)
    return f1, f2, zd1, zd2


def friction_force_2d(law, v1, v2, z1, z2, normal, friction, speed_floor=SPEED_FLOOR):
    """Dispatch the 2-D tangential forms on a :class:`liftoff.params.Friction` record.

    Returns ``(F_1, F_2, z1_dot, z2_dot)``; for the Coulomb law the bristle state is
    ignored and its rates are 0.
    """
    f = friction
    if law == "coulomb":
        f1, f2 = coulomb_friction_2d(v1, v2, normal, f.mu_static, f.mu_kinetic,
                                     f.stribeck_velocity, f.reg_velocity, speed_floor)
        return f1, f2, 0.0 * v1, 0.0 * v2
    if law == "bristle":
        return bristle_friction_2d(v1, v2, z1, z2, normal, f.mu_static, f.mu_kinetic,
                                   f.stribeck_velocity, f.bristle_stiffness,
                                   f.bristle_damping, f.bristle_viscous, speed_floor)
    raise ValueError(f"friction law {law!r} is not one of 'coulomb', 'bristle'")


__all__ += ["SPEED_FLOOR", "slip_speed", "coulomb_friction_2d", "bristle_friction_2d",
            "friction_force_2d"]

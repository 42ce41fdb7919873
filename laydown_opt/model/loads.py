"""Dynamic loads of a planned motion: the tension rate along a jerk-controlled motion and
the design rope it is compared with (issue 11, the ``tension_rate`` family).

``dT/dt`` is exact along a piecewise-constant-jerk motion: T depends on the state through
the angles, their rates and ``phi_ddot`` (eqs. 8, 11), so ``dT/dt = dT/ds . s_dot`` with
``s = (x, x_dot, x_ddot, l, l_dot, l_ddot)`` and ``s_dot = (x_dot, x_ddot, x_jerk, l_dot,
l_ddot, l_jerk)``.  The limit is ``delta m g omega`` with ``omega`` the payload-on-rope
rocking frequency of the *design* rope (:func:`design_rope_ea`,
:func:`laydown_opt.model.rope.rocking_omega_squared`).  Plain functions of numbers (the
verifier may use them; nothing here imports the planner).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from laydown_opt.config import LaydownTask, Payload

__all__ = ["design_rope_ea", "tension_rate", "rocking_omega"]


def design_rope_ea(task: LaydownTask) -> float:
    """EA (N, one fall) of the design rope: ``crane.rope_ea`` when given, else half the EA
    of the steel rope sized for the payload (:func:`laydown_opt.model.rope.sized_rope`);
    real hoists add sheave, girder and drum compliance, so the design rope is softer."""
    from laydown_opt.model.rope import sized_rope

    c = task.crane
    if c.rope_ea is not None:
        return float(c.rope_ea)
    return 0.5 * sized_rope(task.payload.mass, c.rope_falls)["EA"]


@lru_cache(maxsize=None)
def _rate_function():
    import casadi as ca

    from laydown_opt.model.dynamics import motor_forces_sym

    names = ["x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot", "x_jerk", "l_jerk", "m", "L",
             "d", "I", "H"]
    sy = {n: ca.SX.sym(n) for n in names}
    s = ca.vertcat(*[sy[n] for n in names[:6]])
    sdot = ca.vertcat(sy["x_dot"], sy["x_ddot"], sy["x_jerk"], sy["l_dot"], sy["l_ddot"],
                      sy["l_jerk"])
    T = motor_forces_sym(*[s[i] for i in range(6)], sy["m"], sy["L"], sy["d"], sy["I"],
                         sy["H"])[5]
    return ca.Function("tension_rate", [sy[n] for n in names], [ca.jtimes(T, s, sdot)])


def tension_rate(payload: Payload, trolley_height: float, x, x_dot, x_ddot, l, l_dot, l_ddot,
                 x_jerk, l_jerk) -> np.ndarray:  # noqa: E741 - the paper's l
    """dT/dt (N/s) along the motion, exact for the given jerks (vectorised)."""
    arrs = np.broadcast_arrays(*[np.asarray(a, float) for a in
                                 (x, x_dot, x_ddot, l, l_dot, l_ddot, x_jerk, l_jerk)])
    shape = arrs[0].shape
    f = _rate_function().map(max(arrs[0].size, 1))
    out = f(*[a.reshape(1, -1) for a in arrs], payload.mass, payload.length,
            payload.com_distance, payload.inertia_about_pivot, float(trolley_height))
    return np.asarray(out).reshape(shape)


def rocking_omega(task: LaydownTask, payload: Payload, phi, theta, l, T) -> np.ndarray:  # noqa: E741
    """omega (rad/s) of the payload rocking on the design rope (clipped at 0 from below)."""
    from laydown_opt.model.rope import rocking_omega_squared, rope_stiffness

    c = task.crane
    k = rope_stiffness(design_rope_ea(task), np.asarray(l, float), c.rope_falls, c.rope_extra)
    om2 = rocking_omega_squared(k, np.asarray(phi, float), np.asarray(theta, float),
                                np.asarray(l, float), np.asarray(T, float), payload.length,
                                payload.mass, payload.com_distance,
                                payload.inertia_about_pivot, sin=np.sin, cos=np.cos)
    return np.sqrt(np.maximum(om2, 0.0))

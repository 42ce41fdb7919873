"""Constraint margins of a lay-down task, from evaluated forces and angles.

Every margin is positive when its constraint holds and is expressed in natural
units: forces in units of ``m g`` and angles in radians.  The families are

=============  =================================================================
``slip``       ``friction_utilisation * mu * F_j - |F_i|``        (eq. 14, margin)
``pivot``      ``F_j - min_pivot_force_fraction * m g``           (eq. 15, margin)
``tension``    ``T - min_tension_fraction * m g``                 (eq. 16, margin)
``side_pull``  ``side_pull - |theta|``
``stable``     ``phi - theta - theta_margin``        (stable branch, Figure 14)
``tension_rate`` ``delta omega - |dT/dt| / (m g)``   (m g / s; dynamic load, issue 11)
=============  =================================================================

``tension_rate`` needs ``ev["T_dot"]`` (N/s, e.g. :func:`laydown_opt.model.loads.tension_rate`
on the motion and its jerks) and ``ev["l"]`` (m); without them (a static evaluation) it is
``+inf``, as it is when ``margins.tension_rate_delta = 0`` (the family disabled).  ``omega``
is the rocking frequency on the design rope (:mod:`laydown_opt.model.loads`).

The crane-limit families of a lift plan (issue 14) are separate: they exist only when
their task key is given (:func:`limit_margins`, ``+inf`` otherwise), they are kinematic
(no payload scenario), and their margins are in metres or m/s:

===================  ============================================================  =====
``trolley_travel``   ``min(x - travel_min, travel_max - x)``                       m
``rope_out``         ``max_rope_out - l``                                          m
``min_rope``         ``l - min_rope``                                              m
``touchdown_speed``  ``cap - L |phi_dot|``, ``cap = touchdown_speed_max`` while the    m/s
                     top end P is within :data:`TOUCHDOWN_BAND` of its height at
                     ``phi_end``, rising by :data:`TOUCHDOWN_RAMP` per m above it
===================  ============================================================  =====

``raw=True`` drops the margins (``friction_utilisation = 1``, zero force
fractions, zero theta margin): the physical constraints of the paper.
"""

from __future__ import annotations

import numpy as np

from laydown_opt.config import G, LaydownTask, Payload

FAMILIES = ("slip", "pivot", "tension", "side_pull", "stable", "tension_rate")

LIMIT_FAMILIES = ("trolley_travel", "rope_out", "min_rope", "touchdown_speed")
"""Crane-limit families (present only when their task key is given; :func:`limit_margins`)."""

LIMIT_KEYS = {"trolley_travel": "crane.trolley_travel", "rope_out": "crane.max_rope_out",
              "min_rope": "crane.min_rope", "touchdown_speed": "laydown.touchdown_speed_max"}
"""The task key of each crane-limit family (the key a message names)."""

MARGIN_UNITS = {"slip": "m g", "pivot": "m g", "tension": "m g", "side_pull": "rad",
                "stable": "rad", "tension_rate": "m g/s", "trolley_travel": "m",
                "rope_out": "m", "min_rope": "m", "touchdown_speed": "m/s"}
"""Unit of each family's margin (as :func:`constraint_margins` and :func:`limit_margins`
return it)."""

TOUCHDOWN_BAND = 0.05
"""m.  The touch-down speed is the top end's largest speed while it is within this height
of its end height (the uncertainty of the ground or support level and of the payload's
dimensions a lift plan allows for): contact may come that much early.  A rest-to-rest
plan is at rest *at* ``phi_end``, so the speed there is zero by construction; the speed
over the last centimetres is what a contact that comes early meets."""

TOUCHDOWN_RAMP = 10.0
"""1/s.  Above the touch-down band the speed cap rises by this much per metre of height
left: the margin is continuous (a check on samples cannot step over the band edge, where
the largest in-band speed is met) and equals the lift-plan check within the band.  A top
end that rides the ramp reaches the band edge from ``s`` above it in
``ln(1 + TOUCHDOWN_RAMP s / v_max) / TOUCHDOWN_RAMP`` s (0.18 s from 10 cm at 0.2 m/s), so
the ramp costs a fraction of a second over a cap that switches on at the edge."""

__all__ = ["FAMILIES", "LIMIT_FAMILIES", "LIMIT_KEYS", "MARGIN_UNITS", "TOUCHDOWN_BAND",
           "TOUCHDOWN_RAMP",
           "constraint_margins", "limit_families", "limit_margins", "slip_utilisation"]


def constraint_margins(task: LaydownTask, ev: dict, payload: Payload | None = None,
                       raw: bool = False) -> dict[str, np.ndarray]:
    """Margins of every constraint family for evaluated samples.

    Parameters
    ----------
    task : LaydownTask
    ev : dict with arrays ``phi, theta, T, F_i, F_j`` (rad, N), e.g. from
        :func:`laydown_opt.model.dynamics.evaluate`.
    payload : the payload scenario the forces were evaluated for (default ``task.payload``);
        its ``mu_static`` is used.
    raw : bool.  Physical constraints without the task's margins.
    """
    p = payload or task.payload
    mg = p.mass * G
    m = task.margins
    util = 1.0 if raw else m.friction_utilisation
    fj_min = 0.0 if raw else m.min_pivot_force_fraction
    t_min = 0.0 if raw else m.min_tension_fraction
    th_m = 0.0 if raw else task.laydown.theta_margin
    Fi, Fj, T = (np.asarray(ev[k], float) / mg for k in ("F_i", "F_j", "T"))
    phi, theta = np.asarray(ev["phi"], float), np.asarray(ev["theta"], float)
    delta = m.tension_rate_delta
    if "T_dot" in ev and "l" in ev and delta > 0:
        from laydown_opt.model.loads import rocking_omega

        om = rocking_omega(task, p, phi, theta, ev["l"], np.asarray(ev["T"], float))
        rate = delta * om - np.abs(np.asarray(ev["T_dot"], float)) / mg
    else:
        rate = np.full(np.broadcast(phi, theta, T).shape, np.inf)
    return {
        "slip": util * p.mu_static * Fj - np.abs(Fi),
        "pivot": Fj - fj_min,
        "tension": T - t_min,
        "side_pull": task.limits.side_pull - np.abs(theta),
        "stable": phi - theta - th_m,
        "tension_rate": rate,
    }


def slip_utilisation(ev: dict, mu: float) -> np.ndarray:
    """|F_i| / (mu F_j); ``inf`` where F_j <= 0 (the pivot has lifted)."""
    Fi, Fj = np.asarray(ev["F_i"], float), np.asarray(ev["F_j"], float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(Fj > 0, np.abs(Fi) / (mu * Fj), np.inf)


def limit_families(task: LaydownTask) -> tuple[str, ...]:
    """The crane-limit families whose task key is given (in :data:`LIMIT_FAMILIES` order)."""
    c, ld = task.crane, task.laydown
    on = {"trolley_travel": c.trolley_travel is not None,
          "rope_out": c.max_rope_out is not None, "min_rope": c.min_rope is not None,
          "touchdown_speed": ld.touchdown_speed_max is not None}
    return tuple(f for f in LIMIT_FAMILIES if on[f])


def limit_margins(task: LaydownTask, x, l, phi, phi_dot) -> dict[str, np.ndarray]:  # noqa: E741
    """Margins of the crane-limit families whose key is given (absent keys: no entry).

    ``x`` trolley position (m, pivot frame), ``l`` cable length (m), ``phi`` (rad) and
    ``phi_dot`` (rad/s) at the same samples.  Units: :data:`MARGIN_UNITS`.
    """
    c, ld = task.crane, task.laydown
    x, l = np.asarray(x, float), np.asarray(l, float)  # noqa: E741
    out = {}
    if c.trolley_travel is not None:
        lo, hi = c.trolley_travel
        out["trolley_travel"] = np.minimum(x - lo, hi - x)
    if c.max_rope_out is not None:
        out["rope_out"] = c.max_rope_out - l
    if c.min_rope is not None:
        out["min_rope"] = l - c.min_rope
    if ld.touchdown_speed_max is not None:
        L = task.payload.length
        phi, phi_dot = np.asarray(phi, float), np.asarray(phi_dot, float)
        left = L * (np.cos(phi) - np.cos(ld.phi_end))
        cap = ld.touchdown_speed_max + TOUCHDOWN_RAMP * np.maximum(left - TOUCHDOWN_BAND, 0.0)
        out["touchdown_speed"] = cap - L * np.abs(phi_dot)
    return out

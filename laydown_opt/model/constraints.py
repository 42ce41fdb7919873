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

``raw=True`` drops the margins (``friction_utilisation = 1``, zero force
fractions, zero theta margin): the physical constraints of the paper.
"""

from __future__ import annotations

import numpy as np

from laydown_opt.config import G, LaydownTask, Payload

FAMILIES = ("slip", "pivot", "tension", "side_pull", "stable", "tension_rate")

__all__ = ["FAMILIES", "constraint_margins", "slip_utilisation"]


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

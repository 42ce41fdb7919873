"""The hoist rope as built: axial stiffness of the reeved rope and the payload-on-rope
rocking frequency (docs/execution.md, ../shared/notes/compliance.md).

A rope of axial rigidity ``EA`` (N, one fall) reeved over ``n`` falls carries the hook on
``n`` parallel spans of the hoisted length ``l``; the rope between the upper sheaves and
the drum (``extra``, m, plus what is on the drum's free turns) is in series with them and
carries ``1/n`` of the load.  The stiffness seen by the load is therefore::

    k(l) = n^2 EA / (n l + extra)

(one fall and no extra rope: ``EA / l``).  When the task gives no ``crane.rope_ea``, a
steel wire rope sized for the payload is assumed (:func:`sized_rope`): a 6x36 IWRC rope
of grade 1960 N/mm^2 with a minimum breaking force of ``safety_factor m g`` spread over
the falls.  The *design* rope the planner uses is softer than nominal (``EA / 2`` when
no rope data are given), since real hoists add sheaves, girder and drum compliance.

Pinned-pivot rocking frequency of the payload on its rope (within about 8 % of the full
compliant model)::

    omega^2 = [ k (L s)^2 + T L^2 c^2 / l + T L c - m g d cos(phi) ] / I_O
    s, c = sin(phi - theta), cos(phi - theta)

These are plain functions of numbers or CasADi symbols (no solver here).
"""

from __future__ import annotations

import math

from laydown_opt.config import G

__all__ = ["sized_rope", "rope_stiffness", "rocking_omega_squared", "ROPE_MODULUS",
           "DEFAULT_DAMPING_RATIO"]

# 6x36 IWRC, grade 1960 (EN 12385-4): MBF = K d^2 R, metallic area = fill d^2
_ROPE_K = 0.356
_ROPE_R = 1960e6           # N/m^2
_ROPE_FILL = 0.457
ROPE_MODULUS = 100e9
"""Effective modulus of a stranded steel rope, Pa (steel wire: 200 GPa)."""
_ROPE_SAFETY = 5.0
_ROPE_D_MIN = 0.008        # m
DEFAULT_DAMPING_RATIO = 0.02
"""Damping ratio of the rope mode on the payload mass when none is given."""


def sized_rope(mass: float, falls: int = 1, safety_factor: float = _ROPE_SAFETY,
               modulus: float = ROPE_MODULUS, d_min: float = _ROPE_D_MIN) -> dict:
    """A steel wire rope sized for a suspended ``mass`` (kg) over ``falls`` falls.

    The diameter gives ``MBF = safety_factor m g / falls`` (not below ``d_min``).
    Returns ``EA`` (N, one fall), ``diameter`` (m), ``area`` (m^2), ``mbf`` (N).
    """
    mbf = safety_factor * mass * G / max(int(falls), 1)
    d = max(math.sqrt(mbf / (_ROPE_K * _ROPE_R)), d_min)
    area = _ROPE_FILL * d * d
    return {"EA": modulus * area, "diameter": d, "area": area, "mbf": _ROPE_K * d * d * _ROPE_R}


def rope_stiffness(ea, l, falls: int = 1, extra=0.0):  # noqa: E741 - the paper's l
    """Axial stiffness (N/m) seen by the load: ``n^2 EA / (n l + extra)``."""
    n = falls
    return n * n * ea / (n * l + extra)


def rocking_omega_squared(k, phi, theta, l, T, length, mass, com_distance, inertia,
                          sin=math.sin, cos=math.cos):  # noqa: E741
    """omega^2 (rad^2/s^2) of the payload rocking about the pinned pivot against the rope.

    ``sin``/``cos`` may be CasADi's (``casadi.sin``) for a symbolic expression.
    """
    s, c = sin(phi - theta), cos(phi - theta)
    L = length
    return (k * (L * s) ** 2 + T * L * L * c * c / l + T * L * c
            - mass * G * com_distance * cos(phi)) / inertia

"""Parameters of the compliant-pivot execution model (:class:`ExecutionParams`)."""


from __future__ import annotations

import logging
import math
from dataclasses import dataclass, fields, replace

from laydown_opt.config import ConfigError, G, LaydownTask, Payload
from laydown_opt.model.rope import DEFAULT_DAMPING_RATIO, ROPE_MODULUS, sized_rope

log = logging.getLogger(__name__)


SLIP_LIMIT = 1e-3
"""Pivot slip distance (m) at or above which an execution fails."""

LIFT_TOL = 1e-6
"""Pivot height above the ground (m) above which the pivot counts as lifted (contact lost)."""

EXECUTION_COLUMNS = ["t_s", "pivot_slip_m", "pivot_height_m", "phi_deg", "theta_deg",
                     "tension_N", "normal_N", "friction_N", "trolley_pos_m", "hoist_len_m",
                     "cable_stretch_m"]
"""Columns of :meth:`ExecutionResult.to_csv`."""

def rope_axial_stiffness(mass: float, safety_factor: float = 5.0,
                         modulus: float | None = None, d_min: float = 0.008) -> dict:
    """Axial rigidity EA (N) of a steel wire rope sized for a suspended ``mass`` (kg):
    :func:`laydown_opt.model.rope.sized_rope` with one fall (kept for compatibility)."""
    return sized_rope(mass, 1, safety_factor, ROPE_MODULUS if modulus is None else modulus,
                      d_min)


# ----------------------------------------------------------------- parameters
@dataclass(frozen=True)
class ExecutionParams:
    """Physical and numerical parameters of the execution model (SI units).

    ``None`` means "derived from the task" (see the module notes for the formulas).

    The rope comes from the task (``[crane] rope_ea, rope_falls, rope_extra,
    rope_damping_ratio``, :mod:`laydown_opt.model.rope`): ``n`` falls of a rope of axial
    rigidity ``EA`` with ``extra`` m of rope in series have the stiffness
    ``n^2 EA / (n u + extra) = EA_eq / (u + extra / n)`` with the single-fall equivalent
    ``EA_eq = n EA``, which is what the model integrates.

    cable_ea : N.  Override of the single-fall *equivalent* EA_eq (``n EA``); default
        ``crane.rope_falls * crane.rope_ea``, or a steel rope sized for the payload over the
        falls (:func:`laydown_opt.model.rope.sized_rope`) when the task gives no rope.
    rope_extra : m.  Rope added to ``crane.rope_extra`` (drum, reeving: more compliance).
    cable_damping_ratio : damping ratio of the axial rope mode on the payload mass; default
        ``crane.rope_damping_ratio``, else 0.02.
    ground_stiffness : N/m.  Default ``m g / (2 ground_penetration)``.
    ground_penetration : m.  Static penetration under half the weight that sets the default
        stiffness (1 mm).
    ground_damping_ratio : of the pivot's vertical mode (effective mass ``I_P / L^2``).
    mu_static, mu_kinetic : friction at the pivot; default the task's ``mu_static`` and
        ``mu_kinetic_ratio`` times it.
    stribeck_velocity : m/s.  v_m of the Stribeck envelope.
    bristle_stiffness : 1/m (sigma0), bristle_damping : s/m (sigma1, default
        ``2 sqrt(sigma0 / g)``), bristle_viscous : s/m (sigma2).
    mass, com_distance : overrides of the payload (Monte Carlo); the inertia about G scales
        with the mass and the parallel-axis term follows the centre of mass.
    calibrate_hoist : zero the hoist under load at the start pose (see module notes).
    settle_time : s.  Drives held still after the last sample, to see the payload settle.
    output_rate_hz : output grid rate; default the profile's sample rate.
    rtol, atol : CVODES tolerances (states are m, rad, m/s, rad/s and w = sigma0 z).
    max_step : s.  CVODES maximum step (default one control cycle).
    """

    cable_ea: float | None = None
    rope_extra: float = 0.0
    cable_damping_ratio: float | None = None
    ground_stiffness: float | None = None
    ground_penetration: float = 1e-3
    ground_damping_ratio: float = 1.0
    mu_static: float | None = None
    mu_kinetic: float | None = None
    mu_kinetic_ratio: float = 0.8
    stribeck_velocity: float = 0.01
    bristle_stiffness: float = 2e4
    bristle_damping: float | None = None
    bristle_viscous: float = 0.0
    mass: float | None = None
    com_distance: float | None = None
    calibrate_hoist: bool = True
    settle_time: float = 2.0
    output_rate_hz: float | None = None
    rtol: float = 1e-7
    atol: float = 1e-9
    max_step: float | None = None

    def __post_init__(self):
        """Every field checked, with the one ConfigError keyed ``execution.<field>``."""
        for f in fields(self):
            v = getattr(self, f.name)
            key = f"execution.{f.name}"
            if f.name == "calibrate_hoist":
                if not isinstance(v, bool):
                    raise ConfigError(key, v, "must be true or false")
                continue
            if v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(key, v, "must be a finite number")
            if f.name in _NON_NEGATIVE:
                if v < 0:
                    raise ConfigError(key, v, "must be >= 0")
            elif v <= 0:
                raise ConfigError(key, v, "must be > 0")
        if self.mu_kinetic_ratio > 1:
            raise ConfigError("execution.mu_kinetic_ratio", self.mu_kinetic_ratio,
                              "must be <= 1 (kinetic friction does not exceed static)")

    def resolved(self, task: LaydownTask) -> dict[str, float]:
        """Every parameter as a number for ``task`` (the values the model uses)."""
        pay = _payload(task.payload, self.mass, self.com_distance)
        m, L, d, I_O = pay.mass, pay.length, pay.com_distance, pay.inertia_about_pivot
        crane = task.crane
        n = int(crane.rope_falls)
        if self.cable_ea is not None:
            ea = float(self.cable_ea)
        elif crane.rope_ea is not None:
            ea = n * crane.rope_ea
        else:
            ea = n * sized_rope(m, n)["EA"]
        extra = (crane.rope_extra + self.rope_extra) / n
        zeta = (self.cable_damping_ratio if self.cable_damping_ratio is not None
                else crane.rope_damping_ratio if crane.rope_damping_ratio is not None
                else DEFAULT_DAMPING_RATIO)
        kg = (self.ground_stiffness if self.ground_stiffness is not None
              else m * G / (2.0 * self.ground_penetration))
        i_p = I_O - m * d * d + m * (L - d) ** 2          # about the top end P
        m_eff = i_p / L**2
        cg = 2.0 * self.ground_damping_ratio * math.sqrt(kg * m_eff)
        mu_s = self.mu_static if self.mu_static is not None else pay.mu_static
        mu_k = self.mu_kinetic if self.mu_kinetic is not None else self.mu_kinetic_ratio * mu_s
        if mu_k > mu_s:
            raise ValueError(f"mu_kinetic = {mu_k!r} is invalid: must be <= mu_static = {mu_s!r}")
        sig1 = (self.bristle_damping if self.bristle_damping is not None
                else 2.0 * math.sqrt(self.bristle_stiffness / G))
        return {"mass": m, "com_distance": d, "inertia_about_pivot": I_O, "length": L,
                "trolley_height": task.crane.trolley_height, "cable_ea": ea,
                "rope_extra": extra, "cable_damping_ratio": zeta, "rope_falls": n,
                "ground_stiffness": kg, "ground_damping": cg, "mu_static": mu_s,
                "mu_kinetic": mu_k, "stribeck_velocity": self.stribeck_velocity,
                "bristle_stiffness": self.bristle_stiffness, "bristle_damping": sig1,
                "bristle_viscous": self.bristle_viscous}


_NON_NEGATIVE = ("rope_extra", "cable_damping_ratio", "ground_damping_ratio", "mu_kinetic",
                 "bristle_damping", "bristle_viscous", "settle_time")


def _payload(p: Payload, mass: float | None, com: float | None) -> Payload:
    if mass is None and com is None:
        return p
    m = p.mass if mass is None else float(mass)
    d = p.com_distance if com is None else float(com)
    i_g = (p.inertia_about_pivot - p.mass * p.com_distance**2) * m / p.mass
    return replace(p, mass=m, com_distance=d, inertia_about_pivot=i_g + m * d * d,
                   mu_static_range=None, com_distance_range=None)


# Parameter vector of the model, in this order (the hoist calibration c is appended).
_P_NAMES = ("mass", "com_distance", "inertia_about_pivot", "length", "trolley_height",
            "cable_ea", "rope_extra", "cable_damping_ratio", "ground_stiffness",
            "ground_damping", "mu_static", "mu_kinetic", "stribeck_velocity",
            "bristle_stiffness", "bristle_damping", "bristle_viscous", "hoist_offset")
_STATE = ("x_O", "y_O", "phi", "x_O_dot", "y_O_dot", "phi_dot", "w")
_OUT = ("pivot_x", "pivot_y", "phi", "theta", "tension", "normal", "friction", "trolley_x",
        "hoist_l", "stretch", "slip_velocity", "energy")


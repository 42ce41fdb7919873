"""Validated, frozen configuration of a lay-down task.

Every input is SI (kg, m, s, N) and radians in the Python API; only TOML keys
that end in ``_deg`` carry degrees.  Each dataclass validates itself on
construction and raises :class:`ConfigError` (a :class:`ValueError`) whose
message names the TOML key, the offending value and the valid range, so the
same messages reach a user whether the task came from a file or from Python.

The TOML schema (see ``examples/ingot.toml``)::

    [payload]        mass, length, mu_static, com_distance?, inertia_about_pivot?
    [crane]          trolley_height, rope_ea?, rope_falls?, rope_extra?, rope_damping_ratio?,
                     trolley_travel?, max_rope_out?, min_rope?, rated_capacity?,
                     dynamic_factor?
    [limits]         side_pull_deg
    [limits.trolley] max_velocity, max_acceleration, max_jerk
    [limits.hoist]   max_velocity, max_acceleration, max_jerk   (+ velocity pays out)
    [margins]        friction_utilisation, min_pivot_force_fraction, min_tension_fraction
    [laydown]        phi_start_deg, phi_end_deg, theta_start_deg?, theta_margin_deg?,
                     touchdown_speed_max?
    [ground]         allowable_pressure, contact_area                (optional section)
    [output]         control_rate_hz?                            (optional section)
    [drives]         hoist_drum_diameter?, hoist_gear_ratio?, hoist_reeving_falls?,
                     hoist_motor_max_rpm?, trolley_motor_max_rpm?,
                     trolley_wheel_diameter?, trolley_gear_ratio? (optional section)

``mu_static`` and ``com_distance`` may be two-element arrays ``[low, high]``:
the planner then satisfies every constraint at each corner of the range
(robust planning).  Unknown keys are errors: a silently ignored typo in a
safety limit is a hazard.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, fields, replace
from itertools import product
from pathlib import Path
from typing import Any

from crane_core.config import (
    ConfigError,
    G,
    boolean,
    check_keys,
    choice,
    in_range,
    integer,
    read_toml,
)
from crane_core.config import fraction as _fraction
from crane_core.config import number as _number
from crane_core.config import positive as _positive
from crane_core.config import range_or_number as _range_or_number

MAX_MASS = 1e8
"""kg: the largest payload mass accepted (100 000 t)."""
MIN_LENGTH, MAX_LENGTH = 0.1, 500.0
"""m: the payload lengths accepted."""
MAX_TROLLEY_HEIGHT = 1000.0
"""m: the highest trolley accepted."""

__all__ = [
    "G",
    "ConfigError",
    "Payload",
    "Crane",
    "AxisLimits",
    "Limits",
    "Margins",
    "LaydownSpec",
    "OutputOptions",
    "Drives",
    "Ground",
    "Release",
    "LaydownTask",
    "load_task",
    "task_from_dict",
]


DEFAULT_DYNAMIC_FACTOR = 1.15
"""``[crane] dynamic_factor`` when absent (EN 13001-2 phi_2 of slow hoisting, 1.05-1.2)."""


# ----------------------------------------------------------------- checks
def _deg(v: float) -> float:
    """A degree value for a message: undo the rad round trip (3.0000000000000004 -> 3.0)."""
    return float(f"{v:.12g}")


# ----------------------------------------------------------------- payload
@dataclass(frozen=True)
class Payload:
    """The long payload that rotates about its lower end O.

    Attributes
    ----------
    mass : float, kg, in (0, 1e8].  (Above 100 000 t no crane lifts it; every force of the
        plan scales with m g, so the range costs nothing physical.)
    length : float, m, in [0.1, 500].  Distance from the pivot O to the top end P where the
        cable pulls.  (A payload shorter than 10 cm, or longer than any overhead crane could
        hang, is a typing error, not a lay-down.)
    mu_static : float, (0, 2].  Dry static friction coefficient at the pivot (nominal value;
        the lower end of ``mu_static_range`` when a range is given).
    com_distance : float, m, in (0, length).  Distance from O to the centre of mass G;
        default ``length / 2`` (uniform payload).
    inertia_about_pivot : float, kg m^2, > 0.  Default ``mass * (com_distance**2 +
        length**2 / 12)`` (a slender rod's inertia about its centre, moved to G: ``mass *
        length**2 / 3`` for the uniform payload); given or defaulted, it must be at least
        ``mass * com_distance**2`` (parallel-axis theorem; with a ``com_distance`` range it
        is the inertia at the nominal centre of mass, the range's midpoint, and every
        scenario keeps the inertia about G).
    mu_static_range, com_distance_range : (low, high) or None.  Uncertainty ranges for
        robust planning; every corner of the box is a scenario the plan must satisfy.
    """

    mass: float
    length: float
    mu_static: float
    com_distance: float | None = None
    inertia_about_pivot: float | None = None
    mu_static_range: tuple[float, float] | None = None
    com_distance_range: tuple[float, float] | None = None

    def __post_init__(self):
        s = object.__setattr__
        s(self, "mass", _positive("payload.mass", self.mass, "kg", upper=MAX_MASS))
        s(self, "length", in_range("payload.length", self.length, MIN_LENGTH, MAX_LENGTH,
                                   "m", lo_open=False))
        mu_check = lambda k, v: _fraction(k, v, True, 2.0, False)  # noqa: E731
        s(self, "mu_static", mu_check("payload.mu_static", self.mu_static))
        if self.mu_static_range is not None:
            lo, hi = _range_or_number("payload.mu_static", list(self.mu_static_range), mu_check)
            s(self, "mu_static_range", (lo, hi))
        L = self.length

        def com_check(k, v):
            v = _number(k, v)
            if not 0.0 < v < L:
                raise ConfigError(k, v, f"must lie in (0, payload.length = {L:g}) (m)")
            return v

        if self.com_distance is None:
            s(self, "com_distance", L / 2.0)
        s(self, "com_distance", com_check("payload.com_distance", self.com_distance))
        if self.com_distance_range is not None:
            lo, hi = _range_or_number("payload.com_distance", list(self.com_distance_range),
                                      com_check)
            s(self, "com_distance_range", (lo, hi))
        d = self.com_distance
        defaulted = self.inertia_about_pivot is None
        if defaulted:
            # a slender rod of the payload's length about its own centre (m L^2 / 12), moved
            # to G by the parallel-axis theorem: m L^2 / 3 for the uniform payload (d = L/2).
            # The old default m L^2 / 3 for every d is impossible for a slender payload with
            # d < L/3: all mass on O-P gives I_O <= m d L (Bhatia-Davis), 0.25 m L^2 at
            # d = L/4 (docs/liftplan.md).
            s(self, "inertia_about_pivot", self.mass * (d**2 + L**2 / 12.0))
        # parallel-axis theorem I_O = I_G + m d^2 with I_G >= 0.  The inertia is the one at
        # the nominal com; the scenarios of a com range keep I_G (scenarios()), so this one
        # bound makes every scenario physical.
        i_min = self.mass * d**2
        Ip = _positive("payload.inertia_about_pivot", self.inertia_about_pivot, "kg m^2")
        if Ip < i_min * (1.0 - 1e-12):
            what = ("the default mass * (com_distance^2 + length^2 / 12) = "
                    f"{Ip:.6g} kg m^2 is below it; " if defaulted else "")
            raise ConfigError("payload.inertia_about_pivot",
                              None if defaulted else self.inertia_about_pivot,
                              f"must be >= mass * com_distance^2 = {i_min:.6g} kg m^2 "
                              f"(parallel-axis theorem: no body with its centre of mass {d:g} m "
                              f"from the pivot has less); {what}set "
                              "payload.inertia_about_pivot to mass * (com_distance^2 + k_G^2) "
                              "with k_G the radius of gyration about the centre of mass (m)")
        s(self, "inertia_about_pivot", Ip)

    @property
    def rho(self) -> float:
        """Dimensionless centre-of-mass position d / L (1/2 for a uniform payload)."""
        return self.com_distance / self.length

    @property
    def is_robust(self) -> bool:
        return self.mu_static_range is not None or self.com_distance_range is not None

    def scenarios(self) -> list["Payload"]:
        """Corner payloads of the uncertainty box (just ``[self]`` without ranges).

        The inertia about the pivot moves with the centre of mass by the parallel-axis
        theorem (the inertia about G is held fixed).
        """
        mus = sorted(set(self.mu_static_range or (self.mu_static,)))
        coms = sorted(set(self.com_distance_range or (self.com_distance,)))
        i_g = self.inertia_about_pivot - self.mass * self.com_distance**2
        out = []
        for mu, d in product(mus, coms):
            out.append(replace(self, mu_static=mu, com_distance=d,
                               inertia_about_pivot=i_g + self.mass * d**2,
                               mu_static_range=None, com_distance_range=None))
        return out


@dataclass(frozen=True)
class Crane:
    """Overhead crane and its hoist rope.

    trolley_height : m, in (0, 1000], above the payload's length.  The cable leaves the
        trolley at this height above O.
    rope_ea : N, optional.  Axial rigidity EA of one fall of the hoist rope (for a wire
        rope about ``E_rope * 0.457 d^2`` with ``E_rope`` about 100 GPa).  Default: a steel
        rope sized for the payload (:func:`laydown_opt.model.rope.sized_rope`).
    rope_falls : int, >= 1, default 1.  Reeving falls between the trolley sheaves and the
        hook block; the stiffness seen by the load is ``n^2 EA / (n l + rope_extra)``.
    rope_extra : m, >= 0, default 0.  Rope in series with the falls beyond the hoisted
        length (sheaves to drum, free turns on the drum).
    rope_damping_ratio : [0, 1], optional.  Damping ratio of the axial rope mode on the
        payload mass (wire ropes: about 0.005-0.03; default 0.02).

    Crane limits a lift plan checks (all optional; absent means "not limited" and the
    lift-plan document says the check was not made, docs/liftplan.md):

    trolley_travel : (min, max), m, optional.  Where the trolley (the cable exit point) may
        go, as x in the pivot frame (x = 0 above the pivot O, + towards the lay-down side):
        rail ends, end stops, obstacles.  ``min < max``; the lay-down's start position
        must lie inside.
    max_rope_out : m, > 0, optional.  Longest cable length l (trolley exit point to the top
        end P, rigging included, the model's hoist axis) the drum allows.  Must be at least
        the start length and ``trolley_height - length cos(phi_end)`` (the shortest cable
        that reaches the laid-down top end).
    min_rope : m, >= 0, optional.  Shortest cable length l (hook block two-blocking,
        upper hoist limit switch); at most the start length and below ``max_rope_out``.
    rated_capacity : N, > 0, optional.  Rated hook load (safe working load x g) at this
        radius, net of the hook block and the rigging (deduct them, as a lift plan does).
        Newtons, not kg: a load chart's kilograms entered here by mistake make the check
        stricter (9.81 times), never laxer.
    dynamic_factor : [1, 3], default 1.15.  Multiplies the planned peak cable tension
        before it is compared with ``rated_capacity`` (what the rigid plan does not model:
        hoist start-up, rope elasticity; EN 13001-2 phi_2 is 1.05-1.2 for slow hoisting).
    """

    trolley_height: float
    rope_ea: float | None = None
    rope_falls: int = 1
    rope_extra: float = 0.0
    rope_damping_ratio: float | None = None
    trolley_travel: tuple[float, float] | None = None
    max_rope_out: float | None = None
    min_rope: float | None = None
    rated_capacity: float | None = None
    dynamic_factor: float = 1.15  # DEFAULT_DYNAMIC_FACTOR

    def __post_init__(self):
        s = object.__setattr__
        s(self, "trolley_height", _positive("crane.trolley_height", self.trolley_height, "m",
                                            upper=MAX_TROLLEY_HEIGHT))
        if self.rope_ea is not None:
            s(self, "rope_ea", _positive("crane.rope_ea", self.rope_ea, "N", upper=1e12))
        s(self, "rope_falls", integer("crane.rope_falls", self.rope_falls, 1, 64))
        s(self, "rope_extra", in_range("crane.rope_extra", self.rope_extra, 0.0, 1e4, "m",
                                       lo_open=False))
        if self.rope_damping_ratio is not None:
            s(self, "rope_damping_ratio", in_range("crane.rope_damping_ratio",
                                                   self.rope_damping_ratio, 0.0, 1.0,
                                                   lo_open=False))
        if self.trolley_travel is not None:
            tt = self.trolley_travel
            if isinstance(tt, (str, bytes)) or not hasattr(tt, "__len__") or len(tt) != 2:
                raise ConfigError("crane.trolley_travel", tt,
                                  "must be a two-element array [min, max] (m, trolley x in "
                                  "the pivot frame)")
            lo = _number("crane.trolley_travel[0]", tt[0])
            hi = _number("crane.trolley_travel[1]", tt[1])
            if not lo < hi:
                raise ConfigError("crane.trolley_travel", [lo, hi], "must satisfy min < max (m)")
            s(self, "trolley_travel", (lo, hi))
        if self.max_rope_out is not None:
            s(self, "max_rope_out", _positive("crane.max_rope_out", self.max_rope_out, "m",
                                              upper=1e4))
        if self.min_rope is not None:
            hi = self.max_rope_out if self.max_rope_out is not None else 1e4
            v = _number("crane.min_rope", self.min_rope)
            if not 0.0 <= v < hi:
                top = (f"crane.max_rope_out = {hi:g}" if self.max_rope_out is not None
                       else f"{hi:g}")
                raise ConfigError("crane.min_rope", self.min_rope, f"must lie in [0, {top}) (m)")
            s(self, "min_rope", v)
        if self.rated_capacity is not None:
            s(self, "rated_capacity", _positive("crane.rated_capacity", self.rated_capacity,
                                                "N", upper=1e9))
        s(self, "dynamic_factor", in_range("crane.dynamic_factor", self.dynamic_factor,
                                           1.0, 3.0, lo_open=False))


@dataclass(frozen=True)
class AxisLimits:
    """ruckig-style motion limits of one drive (m/s, m/s^2, m/s^3), all > 0."""

    max_velocity: float
    max_acceleration: float
    max_jerk: float
    name: str = field(default="axis", compare=False)

    def __post_init__(self):
        for f, unit in (("max_velocity", "m/s"), ("max_acceleration", "m/s^2"),
                        ("max_jerk", "m/s^3")):
            object.__setattr__(self, f, _positive(f"limits.{self.name}.{f}",
                                                  getattr(self, f), unit))


@dataclass(frozen=True)
class Limits:
    """Side-pull and drive limits.

    side_pull : float, rad, in (0, pi/2).  Maximum |theta|, the hoist-cable angle from vertical.
    trolley, hoist : AxisLimits.  The hoist axis is the cable length l; positive velocity pays out.
    """

    side_pull: float
    trolley: AxisLimits
    hoist: AxisLimits

    def __post_init__(self):
        v = _number("limits.side_pull_deg", math.degrees(_number("limits.side_pull_deg",
                                                                  self.side_pull)))
        if not 0.0 < v < 90.0:
            raise ConfigError("limits.side_pull_deg", _deg(v), "must lie in (0, 90) deg")
        object.__setattr__(self, "side_pull", math.radians(v))
        for name in ("trolley", "hoist"):
            ax = getattr(self, name)
            if not isinstance(ax, AxisLimits):
                raise ConfigError(f"limits.{name}", ax, "must be an AxisLimits")
            if ax.name != name:
                object.__setattr__(self, name, AxisLimits(ax.max_velocity, ax.max_acceleration,
                                                          ax.max_jerk, name=name))


@dataclass(frozen=True)
class Margins:
    """Safety margins on the force constraints (eqs. 14-16).

    friction_utilisation : (0, 1].  |F_i| <= friction_utilisation * mu_static * F_j.
    min_pivot_force_fraction : [0, 1).  F_j >= fraction * m g.
    min_tension_fraction : [0, 2).  T >= fraction * m g.
    tension_rate_delta : [0, 1], default 0.02.  The dynamic-load family: the planner keeps
        ``|dT/dt| <= tension_rate_delta * m g * omega`` with ``omega`` the payload-on-rope
        rocking frequency of the design rope (docs/execution.md); 0 disables it.
    """

    friction_utilisation: float = 0.8
    min_pivot_force_fraction: float = 0.05
    min_tension_fraction: float = 0.05
    tension_rate_delta: float = 0.02

    def __post_init__(self):
        s = object.__setattr__
        s(self, "friction_utilisation", _fraction("margins.friction_utilisation",
                                                  self.friction_utilisation, True, 1.0, False))
        s(self, "min_pivot_force_fraction", _fraction("margins.min_pivot_force_fraction",
                                                      self.min_pivot_force_fraction,
                                                      False, 1.0, True))
        s(self, "min_tension_fraction", _fraction("margins.min_tension_fraction",
                                                  self.min_tension_fraction, False, 2.0, True))
        s(self, "tension_rate_delta", _fraction("margins.tension_rate_delta",
                                                self.tension_rate_delta, False, 1.0, False))


@dataclass(frozen=True)
class LaydownSpec:
    """The manoeuvre: payload angle phi from ``phi_start`` to ``phi_end`` (rad, from vertical).

    theta_start : rad.  Cable angle at the start, in static rest (default 0: vertical cable,
        as after the operator has established the pivot).
    theta_margin : rad, > 0.  The planner keeps theta <= phi - theta_margin (stable branch,
        Figure 14) with this margin; default 2 deg.
    touchdown_speed_max : m/s, > 0, optional.  Largest speed of the top end P while it
        comes down onto the ground or support at ``phi_end`` (over the last
        :data:`laydown_opt.liftplan.TOUCHDOWN_BAND` metres of its height); absent: not
        limited.
    """

    phi_start: float
    phi_end: float
    theta_start: float = 0.0
    theta_margin: float = math.radians(2.0)
    touchdown_speed_max: float | None = None

    def __post_init__(self):
        s = object.__setattr__
        ps = math.degrees(_number("laydown.phi_start_deg", self.phi_start))
        pe = math.degrees(_number("laydown.phi_end_deg", self.phi_end))
        if not 0.0 < ps < 90.0:
            raise ConfigError("laydown.phi_start_deg", _deg(ps), "must lie in (0, 90) deg")
        if not ps < pe <= 90.0:
            raise ConfigError("laydown.phi_end_deg", _deg(pe),
                              f"must lie in (phi_start_deg = {ps:g}, 90] deg")
        ts = math.degrees(_number("laydown.theta_start_deg", self.theta_start))
        if not -90.0 < ts < ps:
            raise ConfigError("laydown.theta_start_deg", _deg(ts),
                              f"must lie in (-90, phi_start_deg = {ps:g}) deg")
        tm = math.degrees(_number("laydown.theta_margin_deg", self.theta_margin))
        if not 0.0 < tm < ps:
            raise ConfigError("laydown.theta_margin_deg", _deg(tm),
                              f"must lie in (0, phi_start_deg = {ps:g}) deg")
        s(self, "phi_start", math.radians(ps))
        s(self, "phi_end", math.radians(pe))
        s(self, "theta_start", math.radians(ts))
        s(self, "theta_margin", math.radians(tm))
        if self.touchdown_speed_max is not None:
            s(self, "touchdown_speed_max", _positive("laydown.touchdown_speed_max",
                                                     self.touchdown_speed_max, "m/s",
                                                     upper=100.0))


@dataclass(frozen=True)
class OutputOptions:
    """Export options. control_rate_hz : drive command rate, Hz, in [1, 10000]; default 100.

    Below 1 Hz a command sample would span a large part of the lay-down (and the
    verifier's sub-sampling between samples would need absurd amounts of memory).
    """

    control_rate_hz: float = 100.0

    def __post_init__(self):
        v = _positive("output.control_rate_hz", self.control_rate_hz, "Hz", upper=10000.0)
        if v < 1.0:
            raise ConfigError("output.control_rate_hz", self.control_rate_hz,
                              "must be >= 1 (Hz): a slower drive command rate cannot "
                              "follow a lay-down")
        object.__setattr__(self, "control_rate_hz", v)


@dataclass(frozen=True)
class Drives:
    """Optional drive-train data that turn rope speeds into motor speeds (rpm).

    Hoist motor rpm = hoist_vel * hoist_reeving_falls / (pi * hoist_drum_diameter)
    * hoist_gear_ratio * 60; trolley motor rpm = trolley_vel / (pi * trolley_wheel_diameter)
    * trolley_gear_ratio * 60.  An axis is converted only when its diameter is given.

    Every value has a physical range (:data:`DRIVES_RANGES`: a drum or wheel of 1 cm to
    10 m, a gear ratio of 0.01 to 1000, 1 to 32 falls), so that no motor speed can
    overflow.  ``hoist_motor_max_rpm`` / ``trolley_motor_max_rpm`` (optional, rpm) state the
    motors' maximum speed: a profile whose motor speed exceeds it at any sample is never
    written (and ``laydown-opt check`` fails it).
    """

    hoist_drum_diameter: float | None = None
    hoist_gear_ratio: float = 1.0
    hoist_reeving_falls: float = 1.0
    trolley_wheel_diameter: float | None = None
    trolley_gear_ratio: float = 1.0
    hoist_motor_max_rpm: float | None = None
    trolley_motor_max_rpm: float | None = None

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if v is not None:
                key = f"drives.{f.name}"
                v = _positive(key, v)
                lo, hi, unit = DRIVES_RANGES[f.name]
                if not lo <= v <= hi:
                    raise ConfigError(key, v, f"must lie in [{lo:g}, {hi:g}] ({unit})")
                object.__setattr__(self, f.name, v)


DRIVES_RANGES = {"hoist_drum_diameter": (0.01, 10.0, "m"),
                 "trolley_wheel_diameter": (0.01, 10.0, "m"),
                 "hoist_gear_ratio": (0.01, 1000.0, "motor turns per drum turn"),
                 "trolley_gear_ratio": (0.01, 1000.0, "motor turns per wheel turn"),
                 "hoist_reeving_falls": (1.0, 32.0, "rope falls"),
                 "hoist_motor_max_rpm": (1.0, 100000.0, "rpm"),
                 "trolley_motor_max_rpm": (1.0, 100000.0, "rpm")}
"""Physical range (low, high, unit) of each ``[drives]`` key."""


@dataclass(frozen=True)
class Ground:
    """The ground under the pivot O (optional ``[ground]`` section; both keys required).

    allowable_pressure : Pa (N/m^2), > 0.  Allowable bearing pressure of the ground or the
        floor under the pivot (geotechnical report, floor rating).  Pascals, not kPa: a
        kPa figure entered here by mistake makes the check stricter, never laxer.
    contact_area : m^2, > 0.  Area over which the pivot force is spread (the payload's
        contact patch, or the mat or dunnage under it: length x width of a mat stiff enough
        to spread the load over its whole area).

    The ground-bearing check (:mod:`laydown_opt.liftplan`) compares the peak vertical pivot
    force F_j over the lay-down with ``allowable_pressure * contact_area``.
    """

    allowable_pressure: float
    contact_area: float

    def __post_init__(self):
        s = object.__setattr__
        s(self, "allowable_pressure", _positive("ground.allowable_pressure",
                                                self.allowable_pressure, "Pa", upper=1e10))
        s(self, "contact_area", _positive("ground.contact_area", self.contact_area, "m^2",
                                          upper=1e4))


@dataclass(frozen=True)
class Release:
    """Thresholds of the release gate (``[release]``, docs/execution.md): a profile is
    released as ``motor_profile.csv`` only when the rigid replay, the stop check and the
    compliant execution check pass at nominal and at every stress case, and the Monte
    Carlo risk's upper confidence bound is below ``max_risk``.

    slip_limit : m, (0, 0.1], default 0.001.  Pivot slip at or above it fails.
    lift_limit : m, (0, 0.01], default 1e-6.  Pivot height above the ground that counts as
        lifted (contact lost) and fails.
    min_tension_fraction : [0, 1), default 0.  The compliant rope's tension must stay above
        this fraction of m g (0: the cable must never go slack).
    stress_damping_ratio : (0, 1], default 0.005.  Rope damping ratio of the low-damping
        stress case (the rocking mode's damping is then about 0.004-0.005).
    stress_ea_factor : (0, 1], default 0.5.  Rope EA factor of the soft-rope stress case.
    stress_rope_extra : m, [0, 1000], default 20.  Extra rope (drum, reeving) of the
        long-rope stress case, added to ``crane.rope_extra``; 0 skips the case.
    monte_carlo_draws : int, [0, 100000], default 20.  Draws over the stated ranges; 0 skips
        the Monte Carlo criterion (reported as not checked, never as passed evidence).
    max_risk : (0, 1], default 0.15.  The one-sided upper Clopper-Pearson bound of the
        failure risk over the stated ranges must be at or below it (20 draws, 0 failures:
        bound 13.9 % at 95 %).
    risk_confidence : (0.5, 1), default 0.95.  Confidence of that bound.
    max_rounds : int, [1, 10], default 3.  Plan/check rounds (re-plans + 1) before refusal.
    tension_rate_factor : (0, 1), default 0.7.  A failed compliant check multiplies
        ``margins.tension_rate_delta`` by it for the re-plan.
    require_safe_stops : bool, default true.  The emergency stop from every sample must
        keep every constraint (the stop check gates; a failure re-plans with the planner's
        stop-aware family first).  ``false`` opts out (CLI ``--allow-unsafe-stops``): the
        stops are still replayed, and unsafe ones release the profile only as a recorded
        override (docs/execution.md).
    stop_mode : ``"coordinated"`` (default: both drives decelerate along the planned path;
        where that is impossible within the drive limits the independent stop is the
        fallback, reported) or ``"independent"`` (each drive's own ruckig stop).
    """

    slip_limit: float = 1e-3
    lift_limit: float = 1e-6
    min_tension_fraction: float = 0.0
    stress_damping_ratio: float = 0.005
    stress_ea_factor: float = 0.5
    stress_rope_extra: float = 20.0
    monte_carlo_draws: int = 20
    max_risk: float = 0.15
    risk_confidence: float = 0.95
    max_rounds: int = 3
    tension_rate_factor: float = 0.7
    require_safe_stops: bool = True
    stop_mode: str = "coordinated"

    def __post_init__(self):
        s = object.__setattr__
        s(self, "slip_limit", in_range("release.slip_limit", self.slip_limit, 0.0, 0.1, "m"))
        s(self, "lift_limit", in_range("release.lift_limit", self.lift_limit, 0.0, 0.01, "m"))
        s(self, "min_tension_fraction", _fraction("release.min_tension_fraction",
                                                  self.min_tension_fraction, False, 1.0, True))
        s(self, "stress_damping_ratio", _fraction("release.stress_damping_ratio",
                                                  self.stress_damping_ratio, True, 1.0, False))
        s(self, "stress_ea_factor", _fraction("release.stress_ea_factor",
                                              self.stress_ea_factor, True, 1.0, False))
        s(self, "stress_rope_extra", in_range("release.stress_rope_extra",
                                              self.stress_rope_extra, 0.0, 1000.0, "m",
                                              lo_open=False))
        s(self, "monte_carlo_draws", integer("release.monte_carlo_draws",
                                             self.monte_carlo_draws, 0, 100000))
        s(self, "max_risk", _fraction("release.max_risk", self.max_risk, True, 1.0, False))
        s(self, "risk_confidence", in_range("release.risk_confidence", self.risk_confidence,
                                            0.5, 1.0, hi_open=True))
        s(self, "max_rounds", integer("release.max_rounds", self.max_rounds, 1, 10))
        s(self, "tension_rate_factor", in_range("release.tension_rate_factor",
                                                self.tension_rate_factor, 0.0, 1.0,
                                                hi_open=True))
        s(self, "require_safe_stops", boolean("release.require_safe_stops",
                                              self.require_safe_stops))
        s(self, "stop_mode", choice("release.stop_mode", self.stop_mode,
                                    ("coordinated", "independent")))


@dataclass(frozen=True)
class LaydownTask:
    """A complete lay-down task: payload, crane, limits, margins and manoeuvre."""

    payload: Payload
    crane: Crane
    limits: Limits
    margins: Margins
    laydown: LaydownSpec
    output: OutputOptions = field(default_factory=OutputOptions)
    drives: Drives | None = None
    name: str = field(default="task", compare=False)
    ground: Ground | None = None
    release: Release = field(default_factory=Release, compare=False)

    def __post_init__(self):
        for f, typ in (("payload", Payload), ("crane", Crane), ("limits", Limits),
                       ("margins", Margins), ("laydown", LaydownSpec),
                       ("output", OutputOptions), ("release", Release)):
            if not isinstance(getattr(self, f), typ):
                raise ConfigError(f, getattr(self, f), f"must be a {typ.__name__}")
        H, L = self.crane.trolley_height, self.payload.length
        if H <= L:
            raise ConfigError("crane.trolley_height", H,
                              f"must be > payload.length = {L:g} m (the trolley must be "
                              "higher than the standing payload's top)")
        if self.ground is not None and not isinstance(self.ground, Ground):
            raise ConfigError("ground", self.ground, "must be a Ground")
        self._check_crane_reach()

    def _check_crane_reach(self) -> None:
        """The start state must lie inside the travel and drum limits, and the drum must
        pay out enough rope to reach the laid-down top end (else no plan can exist)."""
        c, ld, L, H = self.crane, self.laydown, self.payload.length, self.crane.trolley_height
        l0 = (H - L * math.cos(ld.phi_start)) / math.cos(ld.theta_start)
        x0 = L * math.sin(ld.phi_start) + l0 * math.sin(ld.theta_start)
        if c.trolley_travel is not None:
            lo, hi = c.trolley_travel
            if not lo <= x0 <= hi:
                raise ConfigError("crane.trolley_travel", list(c.trolley_travel),
                                  f"must contain the start position x = {x0:.4g} m (phi_start, "
                                  "theta_start, pivot frame)")
        if c.max_rope_out is not None:
            l_end = H - L * math.cos(ld.phi_end)  # the shortest cable at phi_end (theta = 0)
            need = max(l0, l_end)
            if c.max_rope_out < need - 1e-9:
                raise ConfigError("crane.max_rope_out", c.max_rope_out,
                                  f"must be >= {need:.4g} m (the cable length at the start is "
                                  f"{l0:.4g} m; reaching the top end at phi_end needs at least "
                                  f"trolley_height - length cos(phi_end) = {l_end:.4g} m)")
        if c.min_rope is not None and c.min_rope > l0 + 1e-9:
            raise ConfigError("crane.min_rope", c.min_rope,
                              f"must be <= the cable length at the start, {l0:.4g} m")

    # -- helpers ---------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain-dict form in TOML units (degrees for ``_deg`` keys); round-trips."""
        p = self.payload
        d = {
            "payload": {"mass": p.mass, "length": p.length,
                        "mu_static": list(p.mu_static_range) if p.mu_static_range
                        else p.mu_static,
                        "com_distance": list(p.com_distance_range) if p.com_distance_range
                        else p.com_distance,
                        "inertia_about_pivot": p.inertia_about_pivot},
            # the default dynamic factor is left out: a task without the new crane keys
            # keeps its hash (CSV files written before still name their task)
            "crane": {k: list(v) if isinstance(v, tuple) else v
                      for k, v in asdict(self.crane).items()
                      if v is not None and not (k == "dynamic_factor"
                                                and v == DEFAULT_DYNAMIC_FACTOR)},
            "limits": {"side_pull_deg": math.degrees(self.limits.side_pull),
                       "trolley": _axis_dict(self.limits.trolley),
                       "hoist": _axis_dict(self.limits.hoist)},
            "margins": asdict(self.margins),
            "laydown": {"phi_start_deg": math.degrees(self.laydown.phi_start),
                        "phi_end_deg": math.degrees(self.laydown.phi_end),
                        "theta_start_deg": math.degrees(self.laydown.theta_start),
                        "theta_margin_deg": math.degrees(self.laydown.theta_margin),
                        **({"touchdown_speed_max": self.laydown.touchdown_speed_max}
                           if self.laydown.touchdown_speed_max is not None else {})},
            "output": asdict(self.output),
        }
        if self.drives is not None:
            d["drives"] = {k: v for k, v in asdict(self.drives).items() if v is not None}
        if self.ground is not None:
            d["ground"] = asdict(self.ground)
        return d

    def task_hash(self) -> str:
        """SHA-256 (first 16 hex digits) of the canonical task dict: identifies the inputs."""
        blob = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def with_margins(self, **changes) -> "LaydownTask":
        """Copy with some margin fields changed."""
        return replace(self, margins=replace(self.margins, **changes))


def _axis_dict(ax: AxisLimits) -> dict:
    return {"max_velocity": ax.max_velocity, "max_acceleration": ax.max_acceleration,
            "max_jerk": ax.max_jerk}


# ----------------------------------------------------------------- TOML loading
_SCHEMA: dict[str, Any] = {
    "payload": {"mass": True, "length": True, "mu_static": True, "com_distance": False,
                "inertia_about_pivot": False},
    "crane": {"trolley_height": True, "rope_ea": False, "rope_falls": False,
              "rope_extra": False, "rope_damping_ratio": False, "trolley_travel": False,
              "max_rope_out": False, "min_rope": False, "rated_capacity": False,
              "dynamic_factor": False},
    "limits": {"side_pull_deg": True,
               "trolley": {"max_velocity": True, "max_acceleration": True, "max_jerk": True},
               "hoist": {"max_velocity": True, "max_acceleration": True, "max_jerk": True}},
    "margins": {"friction_utilisation": False, "min_pivot_force_fraction": False,
                "min_tension_fraction": False, "tension_rate_delta": False},
    "laydown": {"phi_start_deg": True, "phi_end_deg": True, "theta_start_deg": False,
                "theta_margin_deg": False, "touchdown_speed_max": False},
    "output": {"control_rate_hz": False},
    "drives": {f.name: False for f in fields(Drives)},
    "ground": {"allowable_pressure": True, "contact_area": True},
    "release": {f.name: False for f in fields(Release)},
}
_OPTIONAL_SECTIONS = {"margins", "output", "drives", "ground", "release"}


def _check_keys(data: dict, schema: dict, prefix: str, extra_ok: set[str]) -> None:
    check_keys(data, schema, prefix, extra_ok, _OPTIONAL_SECTIONS)


def task_from_dict(data: dict, name: str = "task", extra_sections: set[str] | None = None
                   ) -> LaydownTask:
    """Build a :class:`LaydownTask` from a dict in TOML layout (degrees in ``_deg`` keys).

    ``extra_sections`` names top-level tables that belong to other tools (for example
    ``liftoff``) and are ignored here; every other unknown key raises :class:`ConfigError`.
    """
    _check_keys(data, _SCHEMA, "", set(extra_sections or ()))
    p = data["payload"]
    mu_chk = lambda k, v: _fraction(k, v, True, 2.0, False)  # noqa: E731
    mu, mu_hi = _range_or_number("payload.mu_static", p["mu_static"], mu_chk)
    kw: dict[str, Any] = {"mass": p["mass"], "length": p["length"], "mu_static": mu}
    if mu_hi != mu:
        kw["mu_static_range"] = (mu, mu_hi)
    if "com_distance" in p:
        c = p["com_distance"]
        if isinstance(c, (list, tuple)):
            lo, hi = _range_or_number("payload.com_distance", c, _number)
            kw["com_distance"] = 0.5 * (lo + hi)
            kw["com_distance_range"] = (lo, hi)
        else:
            kw["com_distance"] = c
    if "inertia_about_pivot" in p:
        kw["inertia_about_pivot"] = p["inertia_about_pivot"]
    payload = Payload(**kw)
    crane = Crane(**data["crane"])
    lim = data["limits"]
    limits = Limits(
        side_pull=math.radians(_number("limits.side_pull_deg", lim["side_pull_deg"])),
        trolley=AxisLimits(**lim["trolley"], name="trolley"),
        hoist=AxisLimits(**lim["hoist"], name="hoist"),
    )
    margins = Margins(**data.get("margins", {}))
    ld = data["laydown"]
    lkw = {"phi_start": math.radians(_number("laydown.phi_start_deg", ld["phi_start_deg"])),
           "phi_end": math.radians(_number("laydown.phi_end_deg", ld["phi_end_deg"]))}
    for key in ("theta_start_deg", "theta_margin_deg"):
        if key in ld:
            lkw[key[:-4]] = math.radians(_number(f"laydown.{key}", ld[key]))
    if "touchdown_speed_max" in ld:
        lkw["touchdown_speed_max"] = ld["touchdown_speed_max"]
    laydown = LaydownSpec(**lkw)
    output = OutputOptions(**data.get("output", {}))
    drives = Drives(**data["drives"]) if "drives" in data else None
    ground = Ground(**data["ground"]) if "ground" in data else None
    release = Release(**data.get("release", {}))
    return LaydownTask(payload, crane, limits, margins, laydown, output, drives, name=name,
                       ground=ground, release=release)


def load_task(path: str | Path) -> LaydownTask:
    """Read a lay-down task from a TOML file.

    Raises
    ------
    ConfigError
        For a missing, unknown, mistyped or out-of-range value (message names the key).
    FileNotFoundError
        When ``path`` does not exist.
    """
    path = Path(path)
    data = read_toml(path)
    # A file may carry a [liftoff] scenario beside the lay-down task.
    return task_from_dict(data, name=path.stem, extra_sections={"liftoff"})

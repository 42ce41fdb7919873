"""Validated, frozen description of an off-centred lift (paper sections 2-3, Table 1).

Mirrors the conventions of :mod:`laydown_opt.config`: SI units and radians in the
Python API, degrees only in TOML keys ending in ``_deg``; every dataclass validates
itself on construction and raises :class:`ConfigError` (a :class:`ValueError`)
naming the TOML key, the offending value and the valid range; unknown keys are
errors.

The TOML schema lives under one ``[liftoff]`` table (see
``examples/liftoff_offcentre.toml``)::

    [liftoff]          offset, lift_height, t_end?
    [liftoff.payload]  mass, width, height, inertia?, attach_half_span?
    [liftoff.ground]   stiffness, damping                       (Table 1: K, C_ground)
    [liftoff.friction] law, mu_static, mu_kinetic, stribeck_velocity, reg_velocity,
                       bristle_stiffness, bristle_damping, bristle_viscous
    [liftoff.rigging]  length, stiffness, damping               (Table 1: K, C_rig)
    [liftoff.hook]     mass, stiffness, damping                 (Table 1: K, C_hook)
    [liftoff.crane]    trolley_height, pulley_stiffness, pulley_damping (Table 1)
    [liftoff.hoist]    speed, ramp_time
    [liftoff.solver]   rtol, atol, max_step?
    [liftoff.control]  mode, gain, max_velocity, max_acceleration, drive_lag,
                       interlock_angle_deg, ocp_intervals, ocp_model, angle_noise_deg,
                       noise_bandwidth, noise_seed, sensor_delay (auto-centring, optional)

Every sub-table and every key except ``offset`` is optional; defaults are the
paper's Table 1 values and, where the paper is silent, the assumptions documented
on each field and in ``docs/liftoff.md``.

Coordinates: x horizontal, y up, the ground is y = 0.  The trolley sits at
``x = 0``; the payload's centre of mass starts at ``x = -offset`` (a positive
offset puts the trolley to the right of the payload, so the payload is dragged
towards +x).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from crane_core.config import G, ConfigError
from crane_core.config import in_range as _in_range
from crane_core.config import number as _number
from crane_core.config import read_toml

__all__ = [
    "G", "ConfigError", "PayloadBox", "Ground", "Friction", "Rigging", "Hook", "Crane",
    "Hoist", "SolverOptions", "ControlSettings", "LiftScenario", "load_scenario",
    "scenario_from_dict", "FRICTION_LAWS", "CONTROL_MODES",
]

FRICTION_LAWS = ("coulomb", "bristle")
CONTROL_MODES = ("none", "feedback", "interlock", "model")
OCP_MODELS = ("held", "pendulum")


def check_hook_room(payload_height: float, lift_height: float, rigging_length: float,
                    trolley_height: float) -> None:
    """The trolley must leave room for the hook above the hanging payload (2-D and 3-D)."""
    need = payload_height + lift_height + rigging_length + 0.1
    if trolley_height < need:
        raise ConfigError("liftoff.crane.trolley_height", trolley_height,
                          f"must be >= payload.height + lift_height + rigging.length + 0.1 m"
                          f" = {need:g} m (room for the hook above the hanging payload)")


def _validate(obj, section: str, ranges: dict[str, tuple], optional: tuple = ()) -> None:
    """Check and coerce the fields in ``ranges``: name -> (lo, hi, unit[, lo_open, hi_open]).

    Only the fields named in ``optional`` may be None.
    """
    for name, spec in ranges.items():
        v = getattr(obj, name)
        if v is None and name in optional:
            continue
        lo, hi, unit, lo_open, hi_open = (spec + (True, False))[:5] if len(spec) == 3 else spec
        object.__setattr__(obj, name, _in_range(f"{section}.{name}", v, lo, hi, unit,
                                                lo_open, hi_open))


_INF = math.inf


# ----------------------------------------------------------------- parts
@dataclass(frozen=True)
class PayloadBox:
    """The rigid rectangular payload (Figure 4): bottom corners C (right) and D (left).

    Attributes
    ----------
    mass : float, kg, (0, 1e6].  Default 40 kg: Table 1's ground stiffness with the
        paper's "at most 2 mm penetration at rest" on two corners implies
        m g <= 2 * 1e5 N/m * 2 mm = 400 N (ERRATA, lift-off part).
    width : float, m.  Distance C-D; default 1.2 m (assumed: a wide, low pallet-like
        load that slides rather than tips when dragged, as the paper's does).
    height : float, m.  Default 0.3 m (assumed).
    inertia : float, kg m^2, about the centre of mass.  Default the uniform box
        ``mass (width^2 + height^2) / 12``.
    attach_half_span : float, m, (0, width/2].  The two rigging cables attach to the
        top face at ``x = +-attach_half_span`` (body frame); default ``width / 2``
        (the top corners).
    """

    mass: float = 40.0
    width: float = 1.2
    height: float = 0.3
    inertia: float | None = None
    attach_half_span: float | None = None

    def __post_init__(self):
        _validate(self, "liftoff.payload", {"mass": (0, 1e6, "kg"), "width": (0, 100, "m"),
                                            "height": (0, 100, "m")})
        s = object.__setattr__
        if self.inertia is None:
            s(self, "inertia", self.mass * (self.width**2 + self.height**2) / 12.0)
        s(self, "inertia", _in_range("liftoff.payload.inertia", self.inertia, 0, _INF,
                                     "kg m^2"))
        if self.attach_half_span is None:
            s(self, "attach_half_span", self.width / 2.0)
        s(self, "attach_half_span", _in_range("liftoff.payload.attach_half_span",
                                              self.attach_half_span, 0, self.width / 2,
                                              "m, at most payload.width / 2"))


@dataclass(frozen=True)
class Ground:
    """Kelvin-Voigt ground contact with a one-way damper (eqs. 2-5).

    stiffness : float, N/m per corner, Table 1 K_ground = 100000.
    damping : float, N s/m per corner, Table 1 C_ground = 45000.  Acts only while the
        corner penetrates and moves down (eq. 4, sign corrected per ERRATA).
    """

    stiffness: float = 100000.0
    damping: float = 45000.0

    def __post_init__(self):
        _validate(self, "liftoff.ground", {"stiffness": (0, 1e10, "N/m"),
                                           "damping": (0, 1e9, "N s/m", False, False)})


@dataclass(frozen=True)
class Friction:
    """Corner friction: Stribeck envelope with a regularised Coulomb or a bristle law.

    law : "coulomb" | "bristle".  ``coulomb`` is the paper's regularised law (the
        default, as in the paper); ``bristle`` is a LuGre-type law with the same
        envelope and true stiction (use it wherever a slip distance is the answer).
    mu_static, mu_kinetic : float, [0, 2].  Table 1: 0.316 and 0.169; mu_kinetic <=
        mu_static (both 0 switch friction off, e.g. for an energy check).
    stribeck_velocity : float, m/s.  v_m of exp(-|v|/v_m); Table 1: 0.9.
    reg_velocity : float, m/s.  Regularisation velocity of the Coulomb law
        (tanh(v / reg_velocity)); default 1e-3 m/s, small enough that halving it
        changes the paper-case metrics by far less than their bands (tested).
    bristle_stiffness : float, 1/m.  sigma_0: bristle force per unit normal force and
        unit deflection; the pre-sliding displacement is mu_s / sigma_0.  Default
        2e4 /m (16 um pre-slide at mu_s = 0.316).
    bristle_damping : float, s/m.  sigma_1 per unit normal force; default 150 s/m
        (about critical damping of the bristle mode of a 20 kg corner load).
    bristle_viscous : float, s/m.  sigma_2 per unit normal force; default 0.
    """

    law: str = "coulomb"
    mu_static: float = 0.316
    mu_kinetic: float = 0.169
    stribeck_velocity: float = 0.9
    reg_velocity: float = 1e-3
    bristle_stiffness: float = 2e4
    bristle_damping: float = 150.0
    bristle_viscous: float = 0.0

    def __post_init__(self):
        if self.law not in FRICTION_LAWS:
            raise ConfigError("liftoff.friction.law", self.law,
                              f"must be one of {', '.join(FRICTION_LAWS)}")
        _validate(self, "liftoff.friction", {
            "mu_static": (0, 2, "", False, False), "mu_kinetic": (0, 2, "", False, False),
            "stribeck_velocity": (0, 100, "m/s"), "reg_velocity": (0, 1, "m/s"),
            "bristle_stiffness": (0, 1e9, "1/m"),
            "bristle_damping": (0, 1e6, "s/m", False, False),
            "bristle_viscous": (0, 1e6, "s/m", False, False)})
        if self.mu_kinetic > self.mu_static:
            raise ConfigError("liftoff.friction.mu_kinetic", self.mu_kinetic,
                              f"must be <= friction.mu_static = {self.mu_static:g}")
        if self.law == "bristle" and self.mu_kinetic <= 0.0:
            raise ConfigError("liftoff.friction.mu_kinetic", self.mu_kinetic,
                              "must be > 0 for the bristle law (it divides by mu(v))")


@dataclass(frozen=True)
class Rigging:
    """Two tension-only rigging cables (spring + damper), hook to the payload's top.

    length : float, m.  Unstretched length of each sling leg; default 0.75 m (assumed:
        with the legs on the top corners of the 1.2 m box they hang 53 deg from
        vertical, so both stay taut while the hoist cable is inclined by the offset and
        the slung box is dragged without tipping).
    stiffness : float, N/m, Table 1 K_rig = 1132100.
    damping : float, N s/m, Table 1 C_rig = 11321.  The damper acts only while the cable
        is taut and the total cable force is clipped at zero: a cable never pushes.
    """

    length: float = 0.75
    stiffness: float = 1132100.0
    damping: float = 11321.0

    def __post_init__(self):
        _validate(self, "liftoff.rigging", {"length": (0, 1000, "m"),
                                            "stiffness": (0, 1e12, "N/m"),
                                            "damping": (0, 1e10, "N s/m", False, False)})


@dataclass(frozen=True)
class Hook:
    """Hook point mass and its phantom torsional spring/damper (section 3.1).

    mass : float, kg.  Default 5 kg (assumed; a lab hook block, enough to keep the hoist
        cable taut, section 2.2).
    stiffness : float, N m/rad, Table 1 K_hook = 0.
    damping : float, N m s/rad, Table 1 C_hook = 0.  The phantom damper acts on the angle
        between the hoist cable and the hook-to-payload-centre line; its moment is
        applied as a force at the payload's centre of mass (tau = F r, section 3.1).
    """

    mass: float = 5.0
    stiffness: float = 0.0
    damping: float = 0.0

    def __post_init__(self):
        _validate(self, "liftoff.hook", {"mass": (0, 1e6, "kg"),
                                         "stiffness": (0, 1e9, "N m/rad", False, False),
                                         "damping": (0, 1e9, "N m s/rad", False, False)})


@dataclass(frozen=True)
class Crane:
    """Trolley height and the torsional spring/damper at the trolley pulley.

    trolley_height : float, m.  Height of the hoist cable's pivot above the ground;
        default 4.0 m (assumed, a lab bridge crane).
    pulley_stiffness : float, N m/rad, Table 1 K_pulley = 60.
    pulley_damping : float, N m s/rad, Table 1 C_pulley = 60.
    """

    trolley_height: float = 4.0
    pulley_stiffness: float = 60.0
    pulley_damping: float = 60.0

    def __post_init__(self):
        _validate(self, "liftoff.crane", {
            "trolley_height": (0, 1000, "m"),
            "pulley_stiffness": (0, 1e9, "N m/rad", False, False),
            "pulley_damping": (0, 1e9, "N m s/rad", False, False)})


@dataclass(frozen=True)
class Hoist:
    """Hoist motion: the hoist cable shortens at ``speed`` (L_dot = -speed, section 3.1).

    speed : float, m/s.  Default 0.02 m/s (assumed; slow against the swing, as the
        paper says; with the default geometry it makes the drag last about 11.5 s).
        0 is allowed (no hoisting).
    ramp_time : float, s.  Linear speed ramps at start and stop; default 0.5 s.

    At t = 0 the hook sits above the payload's centre with both sling legs just taut
    and the hoist cable inclined by the offset; the state is then relaxed to static
    balance (hook, payload and the slight pull the hook's weight puts on the sling).
    """

    speed: float = 0.02
    ramp_time: float = 0.5

    def __post_init__(self):
        _validate(self, "liftoff.hoist", {"speed": (0, 10, "m/s", False, False),
                                          "ramp_time": (0, 100, "s")})


@dataclass(frozen=True)
class SolverOptions:
    """Integrator tolerances.

    rtol, atol : float.  Relative and absolute tolerance (CVODES, IDAS and scipy use the
        same numbers); defaults 1e-5 and 1e-7 (corner paths within 10 um of a 1e-9 run
        on the paper case).  If a run is slow, loosen rtol first; if
        two methods disagree, tighten both.
    max_step : float, s, or None.  Largest internal step; default None (unbounded).
        Set it below the shortest contact (a few ms) if impacts are missed.
    """

    rtol: float = 1e-5
    atol: float = 1e-7
    max_step: float | None = None

    def __post_init__(self):
        _validate(self, "liftoff.solver", {"rtol": (0, 0.1, ""), "atol": (0, 1, ""),
                                           "max_step": (0, 1e3, "s")}, optional=("max_step",))


@dataclass(frozen=True)
class ControlSettings:
    """Trolley auto-centring (paper Figure 2 and two extensions); see :mod:`liftoff.control`.

    Every controller is continuous and lives in the same CasADi model as extra states
    (trolley position and velocity, hoist clock); the integrator is never stepped.

    mode : "none" | "feedback" | "interlock" | "model".  ``none`` (default): fixed
        trolley, the uncontrolled lift.  ``feedback``: Figure 2, trolley velocity command
        ``gain * L sin(phi)`` from the measured hoist-cable angle phi (and the hoist
        length L).  ``interlock``: the same feedback, and the hoist is held (smoothly
        gated) until the cable is centred.  ``model``: a minimum-time trolley move
        planned with CasADi/Ipopt on a reduced hook-pendulum model (ends with the
        trolley above the payload and the hook at rest), the hoist starting when the
        move ends, and the feedback law as a trim afterwards.
    gain : float, 1/s, [0, 100].  Feedback gain on the hook's horizontal offset from
        the trolley, ``L sin(phi)``.  On a free hook the law is a pendulum damper with
        damping ratio ``gain / (2 sqrt(g / L))``; default 2.0 (0.6 at L = 3.5 m).  0
        makes the controller a no-op (the uncontrolled lift, tested).
    max_velocity : float, m/s, (0, 10].  Trolley speed limit; the command passes a
        smooth saturation that never reaches it.  Default 0.5 m/s (assumed, a lab
        bridge crane).
    max_acceleration : float, m/s^2, (0, 20].  Trolley acceleration limit, enforced by
        a smooth saturation of the drive's acceleration.  Default 0.5 m/s^2.
    drive_lag : float, s, (0, 10].  Time constant of the first-order trolley drive
        (velocity follows the command); default 0.15 s.
    interlock_angle : float, rad, (0, 0.5].  Interlock: the hoist runs at
        ``1 / (1 + (phi / interlock_angle)^4)`` of its speed (half speed at this angle,
        6 % at twice it).  TOML key ``interlock_angle_deg``; default 0.5 deg.
    ocp_intervals : int, [10, 400].  Model-based mode: control intervals of the
        minimum-time trolley move; default 40.
    ocp_model : "held" | "pendulum".  Model-based mode: the reduced model of the hook
        during the move.  ``held`` (default): the taut sling holds the hook while the
        trolley comes over it, so only the drive is planned (rest to rest over the
        payload).  ``pendulum``: the hook as a free pendulum released at the measured
        angle, which must also end at rest (slower, see docs/liftoff.md).
    """

    mode: str = "none"
    gain: float = 2.0
    max_velocity: float = 0.5
    max_acceleration: float = 0.5
    drive_lag: float = 0.15
    interlock_angle: float = math.radians(0.5)
    ocp_intervals: int = 40
    ocp_model: str = "held"
    angle_noise: float = 0.0
    noise_bandwidth: float = 10.0
    noise_seed: int = 0
    sensor_delay: float = 0.0

    def __post_init__(self):
        if self.mode not in CONTROL_MODES:
            raise ConfigError("liftoff.control.mode", self.mode,
                              f"must be one of {', '.join(CONTROL_MODES)}")
        if self.ocp_model not in OCP_MODELS:
            raise ConfigError("liftoff.control.ocp_model", self.ocp_model,
                              f"must be one of {', '.join(OCP_MODELS)}")
        _validate(self, "liftoff.control", {
            "gain": (0, 100, "1/s", False, False), "max_velocity": (0, 10, "m/s"),
            "max_acceleration": (0, 20, "m/s^2"), "drive_lag": (0, 10, "s")})
        ang = _in_range("liftoff.control.interlock_angle_deg",
                        math.degrees(_number("liftoff.control.interlock_angle_deg",
                                             self.interlock_angle)),
                        0, math.degrees(0.5), "deg")
        object.__setattr__(self, "interlock_angle", math.radians(ang))
        noise = _in_range("liftoff.control.angle_noise_deg",
                          math.degrees(_number("liftoff.control.angle_noise_deg",
                                               self.angle_noise)),
                          0, math.degrees(0.05), "deg", False, False)
        object.__setattr__(self, "angle_noise", math.radians(noise))
        _validate(self, "liftoff.control", {"noise_bandwidth": (0.2, 100, "Hz"),
                                            "sensor_delay": (0, 2, "s", False, False)})
        seed = self.noise_seed
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError("liftoff.control.noise_seed", seed, "must be an integer >= 0")
        n = self.ocp_intervals
        if isinstance(n, bool) or not isinstance(n, int) or not 10 <= n <= 400:
            raise ConfigError("liftoff.control.ocp_intervals", n, "must be an integer in "
                              "[10, 400]")

    @property
    def active(self) -> bool:
        """True unless ``mode == "none"``."""
        return self.mode != "none"

    def to_dict(self) -> dict:
        """TOML layout of ``[liftoff.control]`` (angle in degrees)."""
        d = asdict(self)
        d["interlock_angle_deg"] = math.degrees(d.pop("interlock_angle"))
        d["angle_noise_deg"] = math.degrees(d.pop("angle_noise"))
        return d

    @classmethod
    def from_dict(cls, data: dict) -> "ControlSettings":
        """Build from the ``[liftoff.control]`` table (``interlock_angle_deg`` in degrees)."""
        if not isinstance(data, dict):
            raise ConfigError("liftoff.control", data, "must be a table")
        kw = {}
        names = [f.name for f in fields(cls) if f.name not in ("interlock_angle",
                                                                 "angle_noise")]
        for k, v in data.items():
            if k == "interlock_angle_deg":
                kw["interlock_angle"] = math.radians(_number(
                    "liftoff.control.interlock_angle_deg", v))
            elif k == "angle_noise_deg":
                kw["angle_noise"] = math.radians(_number("liftoff.control.angle_noise_deg", v))
            elif k in names:
                kw[k] = v
            else:
                raise ConfigError(f"liftoff.control.{k}", v, "unknown key; valid keys here: "
                                  + ", ".join(names + ["interlock_angle_deg",
                                                       "angle_noise_deg"]))
        return cls(**kw)


@dataclass(frozen=True)
class LiftScenario:
    """An off-centred lift: the paper's Figure 5 system and how it is hoisted.

    Attributes
    ----------
    offset : float, m, [-50, 50].  Initial horizontal distance from the payload's centre
        of mass to the trolley (trolley at x = 0, payload at x = -offset).  The paper's
        case: 1.2 m.  0 gives a centred lift.
    lift_height : float, m, (0, 10].  Where the hoist stops: when the payload, hanging
        at rest straight below the trolley, would have its bottom face this high above
        the ground (ERRATA: the paper does not say what its "5 cm" measures; this is the
        reading used here).  Default 0.015 m, with the default 1.2 m box; the paper case
        (``examples/liftoff_offcentre.toml``) keeps the paper's 5 cm with a calibrated
        2.4 m box, 1.3 m sling, 5 m trolley and 0.015 m/s hoist (docs/liftoff.md,
        "Calibration"): on the 1.2 m box, 5 cm ends the corner contacts about 1.5 s
        after lift-off.
    t_end : float, s.  Default simulated horizon for the CLI; 30 s.
    payload, ground, friction, rigging, hook, crane, hoist, solver : parts, see each.
    control : ControlSettings.  Trolley auto-centring; default none (fixed trolley).
    """

    offset: float = 1.2
    lift_height: float = 0.015
    t_end: float = 30.0
    payload: PayloadBox = field(default_factory=PayloadBox)
    ground: Ground = field(default_factory=Ground)
    friction: Friction = field(default_factory=Friction)
    rigging: Rigging = field(default_factory=Rigging)
    hook: Hook = field(default_factory=Hook)
    crane: Crane = field(default_factory=Crane)
    hoist: Hoist = field(default_factory=Hoist)
    solver: SolverOptions = field(default_factory=SolverOptions)
    control: ControlSettings = field(default_factory=ControlSettings)
    name: str = field(default="scenario", compare=False)

    def __post_init__(self):
        _validate(self, "liftoff", {"offset": (-50, 50, "m", False, False),
                                    "lift_height": (0, 10, "m"),
                                    "t_end": (0, 1e5, "s")})
        for f, typ in (("payload", PayloadBox), ("ground", Ground), ("friction", Friction),
                       ("rigging", Rigging), ("hook", Hook), ("crane", Crane),
                       ("hoist", Hoist), ("solver", SolverOptions),
                       ("control", ControlSettings)):
            if not isinstance(getattr(self, f), typ):
                raise ConfigError(f"liftoff.{f}", getattr(self, f), f"must be a {typ.__name__}")
        # The rigging must be able to reach the payload with the hook below the trolley.
        p, r = self.payload, self.rigging
        if r.length <= p.attach_half_span:
            raise ConfigError("liftoff.rigging.length", r.length,
                              f"must be > payload.attach_half_span = {p.attach_half_span:g} m")
        check_hook_room(p.height, self.lift_height, r.length, self.crane.trolley_height)

    @property
    def weight(self) -> float:
        """Payload weight m g, N."""
        return self.payload.mass * G

    @property
    def static_penetration(self) -> float:
        """Penetration of each corner at rest on the ground, m: m g / (2 K_ground)."""
        return self.weight / (2.0 * self.ground.stiffness)

    def with_(self, **changes) -> "LiftScenario":
        """Copy with some fields changed; nested parts by ``part={"key": value}`` dicts."""
        kw = {}
        for k, v in changes.items():
            cur = getattr(self, k)
            kw[k] = replace(cur, **v) if isinstance(v, dict) else v
        return replace(self, **kw)

    def to_dict(self) -> dict:
        """Plain-dict form in TOML layout (the ``[liftoff]`` table); round-trips."""
        d: dict[str, Any] = {"offset": self.offset, "lift_height": self.lift_height,
                             "t_end": self.t_end}
        for f in _PARTS:
            d[f] = {k: v for k, v in asdict(getattr(self, f)).items() if v is not None}
        if self.control.active:
            d["control"] = self.control.to_dict()
        return d


_PARTS = {"payload": PayloadBox, "ground": Ground, "friction": Friction, "rigging": Rigging,
          "hook": Hook, "crane": Crane, "hoist": Hoist, "solver": SolverOptions}
_TOP_KEYS = ("offset", "lift_height", "t_end")


def scenario_from_dict(data: dict, name: str = "scenario") -> LiftScenario:
    """Build a :class:`LiftScenario` from the ``[liftoff]`` table (a dict).

    Raises
    ------
    ConfigError
        For an unknown, mistyped or out-of-range key (the message names it).
    """
    if not isinstance(data, dict):
        raise ConfigError("liftoff", data, "must be a table")
    valid = sorted(_TOP_KEYS + tuple(_PARTS) + ("control",))
    kw: dict[str, Any] = {}
    for k, v in data.items():
        if k in _TOP_KEYS:
            kw[k] = v
        elif k in _PARTS:
            cls = _PARTS[k]
            if not isinstance(v, dict):
                raise ConfigError(f"liftoff.{k}", v, "must be a table")
            names = [f.name for f in fields(cls)]
            for kk in v:
                if kk not in names:
                    raise ConfigError(f"liftoff.{k}.{kk}", v[kk],
                                      f"unknown key; valid keys here: {', '.join(names)}")
            kw[k] = cls(**v)
        elif k == "control":
            kw[k] = ControlSettings.from_dict(v)
        else:
            raise ConfigError(f"liftoff.{k}", v,
                              f"unknown key; valid keys here: {', '.join(valid)}")
    if "offset" not in kw:
        raise ConfigError("liftoff.offset", None, "required key is missing")
    return LiftScenario(**kw, name=name)


def load_scenario(path: str | Path) -> LiftScenario:
    """Read the ``[liftoff]`` table of a TOML file into a :class:`LiftScenario`.

    Other top-level tables (a lay-down task in the same file) are ignored.

    Raises
    ------
    ConfigError
        For a missing ``[liftoff]`` table or a missing, unknown, mistyped or
        out-of-range value (the message names the key).
    FileNotFoundError
        When ``path`` does not exist.
    """
    path = Path(path)
    data = read_toml(path)
    if "liftoff" not in data:
        raise ConfigError("liftoff", None, f"required section is missing in {path}")
    return scenario_from_dict(data["liftoff"], name=path.stem)

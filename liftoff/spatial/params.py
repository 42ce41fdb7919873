"""Validated, frozen description of a 3-D off-centred lift (issue 15).

Frame (the 2-D model's plane is the plane z = 0 of this frame): x horizontal (the 2-D
model's x, the trolley's axis by default), **y up** (as in 2-D; the ground is y = 0),
z horizontal completing a right-handed frame (out of the 2-D page; the bridge's axis by
default).  The trolley pulley starts at ``(0, H, 0)``; the payload's centre of mass
starts at ``(-offset_x, ., -offset_z)``, so a positive offset component drags the
payload towards + along that axis, as in 2-D.

The TOML schema is the 2-D one (``[liftoff]``, see :mod:`liftoff.params`) with these
differences; a scenario is 3-D when its ``offset`` is a 2-element array::

    [liftoff]          offset = [x, z], lift_height, t_end?
    [liftoff.payload]  mass, width (x), height (y), depth (z), inertia?
                       (3 numbers: principal moments about body x, y, z; or a 3 x 3 tensor)
    [liftoff.ground]   stiffness, damping        PER CORNER of four (defaults: half of
                                                 Table 1's 2-D per-corner values)
    [liftoff.rigging]  legs (2 | 4), length, stiffness, damping (per leg),
                       attach_x?, attach_z?       (half spans of the attachment points)
    [liftoff.crane]    trolley_height, pulley_stiffness, pulley_damping (trolley axis),
                       bridge_pulley_stiffness?, bridge_pulley_damping?, bridge_axis
    [liftoff.travel]   x_distance, z_distance, start_time, duration (prescribed
                       trolley/bridge move, optional)
    [liftoff.friction], [liftoff.hook], [liftoff.hoist], [liftoff.solver],
    [liftoff.control]  as in 2-D (the controllers act on both axes)

Every dataclass validates itself on construction and raises :class:`ConfigError`
naming the TOML key, its value and the valid range.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from crane_core.config import ConfigError, G, read_toml
from crane_core.config import in_range as _in_range
from crane_core.config import number as _number

from ..params import (
    ControlSettings,
    Friction,
    Ground,
    Hoist,
    Hook,
    LiftScenario,
    SolverOptions,
    check_hook_room,
)
from ..params import scenario_from_dict as _scenario2d_from_dict

__all__ = ["Payload3D", "Rigging3D", "Crane3D", "Travel", "Lift3DScenario",
           "scenario3d_from_dict", "load_scenario3d", "load_any_scenario", "is_spatial",
           "from_planar", "default_ground3d", "BRIDGE_AXES"]

BRIDGE_AXES = ("z", "x")
_INF = math.inf


def _rng(key, v, lo, hi, unit, lo_open=True, hi_open=False):
    return _in_range(key, v, lo, hi, unit, lo_open, hi_open)


def default_ground3d() -> Ground:
    """The 3-D ground: each of the four corners carries half of a 2-D corner (Table 1:
    100000 N/m and 45000 N s/m per 2-D corner, so 50000 and 22500 per 3-D corner); the
    total stiffness and the static penetration m g / (4 K) = 1.96 mm of the default
    40 kg box are the 2-D model's."""
    return Ground(stiffness=50000.0, damping=22500.0)


# ----------------------------------------------------------------- parts
@dataclass(frozen=True)
class Payload3D:
    """Rigid box payload.  Body axes: x along ``width``, y along ``height`` (up when flat),
    z along ``depth``; origin at the centre of mass (the box centre).

    mass : kg, (0, 1e6]; default 40 (as 2-D).
    width, height : m; defaults 1.2 and 0.3 (as 2-D).
    depth : m, (0, 100]; default 0.8 (assumed: a pallet-like load).
    inertia : about the centre of mass in body axes, kg m^2.  None (default): the
        uniform box ``diag(m (h^2 + d^2), m (w^2 + d^2), m (w^2 + h^2)) / 12``, whose
        z entry is the 2-D default.  TOML: 3 principal moments ``[Ixx, Iyy, Izz]`` or a
        full symmetric 3 x 3 tensor (products of inertia allowed); it must be positive
        definite and physically realisable (each principal moment <= the sum of the
        other two).  Stored as a 9-tuple (row-major).
    """

    mass: float = 40.0
    width: float = 1.2
    height: float = 0.3
    depth: float = 0.8
    inertia: Any = None

    def __post_init__(self):
        s = object.__setattr__
        s(self, "mass", _rng("liftoff.payload.mass", self.mass, 0, 1e6, "kg"))
        for k in ("width", "height", "depth"):
            s(self, k, _rng(f"liftoff.payload.{k}", getattr(self, k), 0, 100, "m"))
        m, w, h, d = self.mass, self.width, self.height, self.depth
        key = "liftoff.payload.inertia"
        if self.inertia is None:
            J = np.diag([m * (h**2 + d**2), m * (w**2 + d**2), m * (w**2 + h**2)]) / 12.0
        else:
            try:
                J = np.array(self.inertia, dtype=float)
            except (TypeError, ValueError):
                raise ConfigError(key, self.inertia, "must be 3 principal moments or a 3 x 3 "
                                  "tensor of numbers, kg m^2") from None
            if J.shape == (3,):
                J = np.diag(J)
            elif J.shape == (9,):
                J = J.reshape(3, 3)
            if J.shape != (3, 3) or not np.all(np.isfinite(J)):
                raise ConfigError(key, self.inertia, "must be 3 principal moments or a 3 x 3 "
                                  "tensor of finite numbers, kg m^2")
            if not np.allclose(J, J.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(J).max())):
                raise ConfigError(key, self.inertia, "must be symmetric")
        ev = np.linalg.eigvalsh(J)
        if ev[0] <= 0:
            raise ConfigError(key, self.inertia, "must be positive definite (principal moments"
                              f" {', '.join(f'{e:.4g}' for e in ev)} kg m^2)")
        if ev[2] > ev[0] + ev[1] + 1e-12 * ev[2]:
            raise ConfigError(key, self.inertia, "is not realisable by a body: the largest "
                              "principal moment must be <= the sum of the other two "
                              f"({', '.join(f'{e:.4g}' for e in ev)} kg m^2)")
        s(self, "inertia", tuple(float(v) for v in J.ravel()))

    @property
    def inertia_matrix(self) -> np.ndarray:
        """3 x 3 inertia tensor about the centre of mass, body axes, kg m^2."""
        return np.array(self.inertia).reshape(3, 3)

    def corners(self) -> np.ndarray:
        """Body coordinates of the four bottom corners, rows in :data:`CORNER_NAMES` order:
        C+ (+w/2, -h/2, +d/2), C- (+w/2, -h/2, -d/2), D+ (-w/2, ...,+d/2), D- ."""
        w2, h2, d2 = self.width / 2, self.height / 2, self.depth / 2
        return np.array([[w2, -h2, d2], [w2, -h2, -d2], [-w2, -h2, d2], [-w2, -h2, -d2]])


CORNER_NAMES = ("cp", "cm", "dp", "dm")
"""Corner labels: c/d = the 2-D corner C (+x side) or D (-x side); p/m = +z or -z side."""


@dataclass(frozen=True)
class Rigging3D:
    """Sling legs from the hook to attachment points on the payload's top face.

    legs : 2 or 4.  2: at body ``(+-attach_x, +h/2, 0)`` (the 2-D sling); 4: at
        ``(+-attach_x, +h/2, +-attach_z)`` (a four-leg bridle).  Default 4.
    length : m, unstretched length of every leg; default 0.85 m (assumed: with the legs
        on the top corners of the default 1.2 x 0.8 m box they hang 32 deg from
        vertical, and the hook sits 0.45 m above the top face, as in 2-D).
    stiffness, damping : per leg, N/m and N s/m; defaults half of Table 1's K_rig,
        C_rig (a 2-D leg stands for a pair of 3-D legs).  Tension-only, as in 2-D.
    attach_x : m, (0, width/2]; default width / 2.
    attach_z : m, [0, depth/2]; default depth / 2 with 4 legs, must be 0 with 2 legs.
    """

    legs: int = 4
    length: float = 0.85
    stiffness: float = 1132100.0 / 2
    damping: float = 11321.0 / 2
    attach_x: float | None = None
    attach_z: float | None = None

    def __post_init__(self):
        if isinstance(self.legs, bool) or self.legs not in (2, 4):
            raise ConfigError("liftoff.rigging.legs", self.legs, "must be 2 or 4")
        s = object.__setattr__
        s(self, "length", _rng("liftoff.rigging.length", self.length, 0, 1000, "m"))
        s(self, "stiffness", _rng("liftoff.rigging.stiffness", self.stiffness, 0, 1e12, "N/m"))
        s(self, "damping", _rng("liftoff.rigging.damping", self.damping, 0, 1e10, "N s/m",
                                False, False))
        if self.attach_x is not None:
            s(self, "attach_x", _rng("liftoff.rigging.attach_x", self.attach_x, 0, 100, "m"))
        if self.attach_z is not None:
            s(self, "attach_z", _rng("liftoff.rigging.attach_z", self.attach_z, 0, 100, "m",
                                     False))
            if self.legs == 2 and self.attach_z != 0.0:
                raise ConfigError("liftoff.rigging.attach_z", self.attach_z,
                                  "must be 0 with legs = 2 (both legs on the centre line)")

    def resolved(self, p: Payload3D) -> "Rigging3D":
        """Copy with the attachment defaults filled in from the payload, and checked."""
        ax = p.width / 2 if self.attach_x is None else self.attach_x
        az = (p.depth / 2 if self.legs == 4 else 0.0) if self.attach_z is None else self.attach_z
        if ax > p.width / 2 * (1 + 1e-12):
            raise ConfigError("liftoff.rigging.attach_x", ax,
                              f"must be in (0, payload.width / 2 = {p.width / 2:g}] m")
        if az > p.depth / 2 * (1 + 1e-12):
            raise ConfigError("liftoff.rigging.attach_z", az,
                              f"must be in [0, payload.depth / 2 = {p.depth / 2:g}] m")
        return replace(self, attach_x=ax, attach_z=az)

    def attachments(self) -> np.ndarray:
        """Body x and z of the attachment points (needs :meth:`resolved`), rows per leg:
        2 legs: (+a, 0), (-a, 0); 4 legs: (+a, +b), (+a, -b), (-a, +b), (-a, -b)."""
        a, b = self.attach_x, self.attach_z
        if self.legs == 2:
            return np.array([[a, 0.0], [-a, 0.0]])
        return np.array([[a, b], [a, -b], [-a, b], [-a, -b]])

    @property
    def radius(self) -> float:
        """Horizontal distance from the top-face centre to an attachment point, m."""
        return math.hypot(self.attach_x, self.attach_z)


@dataclass(frozen=True)
class Crane3D:
    """A bridge crane: the trolley runs on the bridge, the bridge on the runway.

    trolley_height : m; default 4.0 (as 2-D).
    pulley_stiffness, pulley_damping : Table 1 K_pulley = 60 N m/rad, C_pulley = 60
        N m s/rad, on the hoist-cable angle in the trolley's direction.
    bridge_pulley_stiffness, bridge_pulley_damping : the same on the cable angle in the
        bridge's direction; default the trolley-axis values (the paper gives one).
    bridge_axis : "z" | "x".  The ground axis the bridge travels along (the trolley
        travels along the other); default "z", so the trolley runs along the 2-D
        model's x.
    """

    trolley_height: float = 4.0
    pulley_stiffness: float = 60.0
    pulley_damping: float = 60.0
    bridge_pulley_stiffness: float | None = None
    bridge_pulley_damping: float | None = None
    bridge_axis: str = "z"

    def __post_init__(self):
        s = object.__setattr__
        if self.bridge_axis not in BRIDGE_AXES:
            raise ConfigError("liftoff.crane.bridge_axis", self.bridge_axis,
                              f"must be one of {', '.join(BRIDGE_AXES)}")
        s(self, "trolley_height", _rng("liftoff.crane.trolley_height", self.trolley_height,
                                       0, 1000, "m"))
        for k, d in (("pulley_stiffness", None), ("pulley_damping", None),
                     ("bridge_pulley_stiffness", "pulley_stiffness"),
                     ("bridge_pulley_damping", "pulley_damping")):
            v = getattr(self, k)
            if v is None:
                v = getattr(self, d)
            unit = "N m/rad" if "stiffness" in k else "N m s/rad"
            s(self, k, _rng(f"liftoff.crane.{k}", v, 0, 1e9, unit, False, False))

    def axis_pulley(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """((K, C) on the cable angle phi (swing along x), (K, C) on chi (along z))."""
        tr = (self.pulley_stiffness, self.pulley_damping)
        br = (self.bridge_pulley_stiffness, self.bridge_pulley_damping)
        return (tr, br) if self.bridge_axis == "z" else (br, tr)


@dataclass(frozen=True)
class Travel:
    """A prescribed trolley/bridge move (open loop): the pulley moves by
    ``(x_distance, z_distance)`` between ``start_time`` and ``start_time + duration`` on a
    quintic (rest-to-rest, zero acceleration at both ends) profile.  Default: no move.

    x_distance, z_distance : m, [-100, 100]; start_time : s, >= 0; duration : s, > 0.
    """

    x_distance: float = 0.0
    z_distance: float = 0.0
    start_time: float = 0.0
    duration: float = 5.0

    def __post_init__(self):
        s = object.__setattr__
        s(self, "x_distance", _rng("liftoff.travel.x_distance", self.x_distance, -100, 100,
                                   "m", False))
        s(self, "z_distance", _rng("liftoff.travel.z_distance", self.z_distance, -100, 100,
                                   "m", False))
        s(self, "start_time", _rng("liftoff.travel.start_time", self.start_time, 0, 1e5, "s",
                                   False))
        s(self, "duration", _rng("liftoff.travel.duration", self.duration, 0, 1e5, "s"))

    @property
    def active(self) -> bool:
        return self.x_distance != 0.0 or self.z_distance != 0.0


# ----------------------------------------------------------------- scenario
@dataclass(frozen=True)
class Lift3DScenario:
    """An off-centred lift in 3-D.

    offset : (x, z), m, each in [-50, 50].  Horizontal vector from the payload's centre
        of mass to the trolley pulley at t = 0 (payload at ``(-x, ., -z)``).
    lift_height, t_end : as in 2-D (:class:`liftoff.params.LiftScenario`).
    payload, ground, friction, rigging, hook, crane, hoist, travel, solver, control:
        parts.  ``ground`` values are per corner of four; ``hook`` must have zero
        phantom stiffness and damping (Table 1's values; the 3-D model has no phantom
        hook spring); ``travel`` and an active ``control`` exclude each other.
    initial_yaw : rad, [-pi, pi].  The payload's yaw about the vertical (y) at t = 0
        (its body x axis points along ``(cos yaw, 0, -sin yaw)``); TOML key
        ``initial_yaw_deg``; default 0 (width along x).
    quaternion_gain : 1/s, [0, 1e3].  Baumgarte gain of the quaternion norm
        (``q_dot = q (x) w / 2 + k (1 - |q|^2) q``); default 1.
    """

    offset: tuple = (0.85, 0.85)
    lift_height: float = 0.015
    t_end: float = 30.0
    payload: Payload3D = field(default_factory=Payload3D)
    ground: Ground = field(default_factory=default_ground3d)
    friction: Friction = field(default_factory=Friction)
    rigging: Rigging3D = field(default_factory=Rigging3D)
    hook: Hook = field(default_factory=Hook)
    crane: Crane3D = field(default_factory=Crane3D)
    hoist: Hoist = field(default_factory=Hoist)
    travel: Travel = field(default_factory=Travel)
    solver: SolverOptions = field(default_factory=SolverOptions)
    control: ControlSettings = field(default_factory=ControlSettings)
    initial_yaw: float = 0.0
    quaternion_gain: float = 1.0
    name: str = field(default="scenario", compare=False)

    def __post_init__(self):
        s = object.__setattr__
        off = self.offset
        if isinstance(off, (str, bytes)) or not hasattr(off, "__len__") or len(off) != 2:
            raise ConfigError("liftoff.offset", off, "must be [x, z] (2 numbers, m) for a 3-D "
                              "lift, or one number for the 2-D model")
        s(self, "offset", tuple(_rng(f"liftoff.offset[{i}]", v, -50, 50, "m", False, False)
                                for i, v in enumerate(off)))
        s(self, "lift_height", _rng("liftoff.lift_height", self.lift_height, 0, 10, "m"))
        s(self, "t_end", _rng("liftoff.t_end", self.t_end, 0, 1e5, "s"))
        yaw = _rng("liftoff.initial_yaw_deg", math.degrees(_number(
            "liftoff.initial_yaw_deg", self.initial_yaw)), -180, 180, "deg", False, False)
        s(self, "initial_yaw", math.radians(yaw))
        s(self, "quaternion_gain", _rng("liftoff.quaternion_gain", self.quaternion_gain,
                                        0, 1e3, "1/s", False))
        for f, typ in (("payload", Payload3D), ("ground", Ground), ("friction", Friction),
                       ("rigging", Rigging3D), ("hook", Hook), ("crane", Crane3D),
                       ("hoist", Hoist), ("travel", Travel), ("solver", SolverOptions),
                       ("control", ControlSettings)):
            if not isinstance(getattr(self, f), typ):
                raise ConfigError(f"liftoff.{f}", getattr(self, f), f"must be a {typ.__name__}")
        if self.hook.stiffness != 0.0 or self.hook.damping != 0.0:
            k = "stiffness" if self.hook.stiffness != 0.0 else "damping"
            raise ConfigError(f"liftoff.hook.{k}", getattr(self.hook, k),
                              "must be 0 in the 3-D model (Table 1's value; the phantom hook "
                              "spring/damper is modelled in 2-D only)")
        if self.travel.active and self.control.active:
            raise ConfigError("liftoff.travel", asdict(self.travel),
                              f"a prescribed move excludes control.mode = "
                              f"{self.control.mode!r}")
        s(self, "rigging", self.rigging.resolved(self.payload))
        p, r = self.payload, self.rigging
        if r.length <= r.radius:
            raise ConfigError("liftoff.rigging.length", r.length,
                              f"must be > the attachment radius hypot(attach_x, attach_z) = "
                              f"{r.radius:g} m")
        check_hook_room(p.height, self.lift_height, r.length, self.crane.trolley_height)

    # ---------------------------------------------------------- derived
    @property
    def weight(self) -> float:
        return self.payload.mass * G

    @property
    def static_penetration(self) -> float:
        """Penetration of each corner of the flat box at rest, m: m g / (4 K_ground)."""
        return self.weight / (4.0 * self.ground.stiffness)

    @property
    def offset_magnitude(self) -> float:
        return math.hypot(*self.offset)

    def with_(self, **changes) -> "Lift3DScenario":
        """Copy with some fields changed; nested parts by ``part={"key": value}`` dicts."""
        kw = {}
        for k, v in changes.items():
            cur = getattr(self, k)
            kw[k] = replace(cur, **v) if isinstance(v, dict) else v
        return replace(self, **kw)

    def to_dict(self) -> dict:
        """TOML layout of the ``[liftoff]`` table; round-trips through
        :func:`scenario3d_from_dict`."""
        d: dict[str, Any] = {"offset": list(self.offset), "lift_height": self.lift_height,
                             "t_end": self.t_end, "quaternion_gain": self.quaternion_gain,
                             "initial_yaw_deg": math.degrees(self.initial_yaw)}
        for f in _PARTS:
            part = asdict(getattr(self, f))
            if f == "payload":
                part["inertia"] = [list(r) for r in self.payload.inertia_matrix]
            d[f] = {k: v for k, v in part.items() if v is not None}
        if self.control.active:
            d["control"] = self.control.to_dict()
        return d


_PARTS = {"payload": Payload3D, "ground": Ground, "friction": Friction, "rigging": Rigging3D,
          "hook": Hook, "crane": Crane3D, "hoist": Hoist, "travel": Travel,
          "solver": SolverOptions}
_TOP_KEYS = ("offset", "lift_height", "t_end", "quaternion_gain")


def is_spatial(data: dict) -> bool:
    """True when a ``[liftoff]`` table describes a 3-D lift (``offset`` is an array)."""
    return isinstance(data, dict) and isinstance(data.get("offset"), (list, tuple))


def scenario3d_from_dict(data: dict, name: str = "scenario") -> Lift3DScenario:
    """Build a :class:`Lift3DScenario` from the ``[liftoff]`` table (a dict)."""
    if not isinstance(data, dict):
        raise ConfigError("liftoff", data, "must be a table")
    valid = sorted(_TOP_KEYS + tuple(_PARTS) + ("control", "initial_yaw_deg"))
    kw: dict[str, Any] = {}
    for k, v in data.items():
        if k in _TOP_KEYS:
            kw[k] = v
        elif k == "initial_yaw_deg":
            kw["initial_yaw"] = math.radians(_number("liftoff.initial_yaw_deg", v))
        elif k in _PARTS:
            cls = _PARTS[k]
            if not isinstance(v, dict):
                raise ConfigError(f"liftoff.{k}", v, "must be a table")
            names = [f.name for f in fields(cls)]
            for kk in v:
                if kk not in names:
                    raise ConfigError(f"liftoff.{k}.{kk}", v[kk],
                                      f"unknown key; valid keys here: {', '.join(names)}")
            if k == "ground":
                kw[k] = replace(default_ground3d(), **v)
            else:
                kw[k] = cls(**v)
        elif k == "control":
            kw[k] = ControlSettings.from_dict(v)
        else:
            raise ConfigError(f"liftoff.{k}", v,
                              f"unknown key; valid keys here: {', '.join(valid)}")
    if "offset" not in kw:
        raise ConfigError("liftoff.offset", None, "required key is missing")
    return Lift3DScenario(**kw, name=name)


def load_scenario3d(path: str | Path) -> Lift3DScenario:
    """Read the ``[liftoff]`` table of a TOML file as a 3-D scenario."""
    path = Path(path)
    data = read_toml(path)
    if "liftoff" not in data:
        raise ConfigError("liftoff", None, f"required section is missing in {path}")
    return scenario3d_from_dict(data["liftoff"], name=path.stem)


def load_any_scenario(path: str | Path) -> LiftScenario | Lift3DScenario:
    """A 2-D :class:`LiftScenario` (scalar ``offset``) or a :class:`Lift3DScenario`
    (``offset = [x, z]``) from the ``[liftoff]`` table of a TOML file."""
    path = Path(path)
    data = read_toml(path)
    if "liftoff" not in data:
        raise ConfigError("liftoff", None, f"required section is missing in {path}")
    if is_spatial(data["liftoff"]):
        return scenario3d_from_dict(data["liftoff"], name=path.stem)
    return _scenario2d_from_dict(data["liftoff"], name=path.stem)


def from_planar(sc: LiftScenario, legs: int = 2, depth: float = 0.8,
                angle: float = 0.0, attach_z: float = 0.0) -> Lift3DScenario:
    """The 3-D scenario that reduces exactly to the 2-D scenario ``sc``.

    Mapping (documented in docs/liftoff3d.md):

    * payload: same mass, width, height; ``depth`` (default 0.8 m); inertia
      ``diag(Ixx, Iyy, I_2d)`` with Ixx, Iyy of the uniform box (they never enter a
      planar motion);
    * ground: each 2-D corner becomes a pair of 3-D corners at z = +-depth/2, each with
      half the 2-D corner's stiffness and damping (the pair carries the 2-D force);
    * rigging: 2 legs at body ``(+-a, h/2, 0)`` with the 2-D values, or 4 legs at the
      same two points with half the stiffness and damping each (exact); or, with
      ``attach_z = b > 0``, 4 legs at ``(+-a, h/2, +-b)`` (a bridle) of length
      ``sqrt(l0^2 + b^2)`` (the same projection on the plane) and stiffness and damping
      ``K / (2 cos^2 beta)``, ``cos beta = l0 / sqrt(l0^2 + b^2)``: the pair's in-plane
      force then equals the 2-D leg's to first order in the stretch (not exact: see
      docs/liftoff3d.md);
    * crane: both pulley axes get the 2-D K_pulley, C_pulley;
    * offset ``(offset, 0)``; with ``angle`` (rad) the whole lift is turned about the
      vertical (y) by ``angle``: the payload starts yawed by ``angle`` and the offset is
      ``offset (cos angle, -sin angle)``, so the 2-D plane becomes the vertical plane
      along the payload's body x axis ``(cos angle, 0, -sin angle)``.

    The phantom hook spring/damper must be zero (Table 1's values).
    """
    p = sc.payload
    m, w, h = p.mass, p.width, p.height
    J = (m * (h**2 + depth**2) / 12.0, m * (w**2 + depth**2) / 12.0, p.inertia)
    k = 1.0 if legs == 2 else 0.5
    length = sc.rigging.length
    if attach_z:
        length = math.hypot(sc.rigging.length, attach_z)
        k = 0.5 / (sc.rigging.length / length) ** 2
    rg = Rigging3D(legs=legs, length=length, stiffness=k * sc.rigging.stiffness,
                   damping=k * sc.rigging.damping, attach_x=p.attach_half_span,
                   attach_z=attach_z)
    cr = Crane3D(trolley_height=sc.crane.trolley_height,
                 pulley_stiffness=sc.crane.pulley_stiffness,
                 pulley_damping=sc.crane.pulley_damping)
    off = (sc.offset * math.cos(angle), -sc.offset * math.sin(angle))
    return Lift3DScenario(
        offset=off, lift_height=sc.lift_height, t_end=sc.t_end,
        payload=Payload3D(mass=m, width=w, height=h, depth=depth, inertia=J),
        ground=Ground(stiffness=sc.ground.stiffness / 2, damping=sc.ground.damping / 2),
        friction=sc.friction, rigging=rg, hook=sc.hook, crane=cr, hoist=sc.hoist,
        solver=sc.solver, control=sc.control, initial_yaw=angle, name=sc.name)

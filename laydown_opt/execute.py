"""Execution check: replay a motor profile on a compliant pivot with an elastic hoist cable.

The planner and the verifier assume a rigid pin at O and a rigid cable.  This module drops
both assumptions and integrates what the drives would actually do to the payload:

* **Payload**: a free rigid body in the plane, generalised coordinates ``q = (x_O, y_O, phi)``
  -- the position of its lower end O and its angle from vertical (clockwise positive, as in
  :mod:`.geometry`).  ``G = O + d e``, ``P = O + L e`` with ``e = (sin phi, cos phi)``;
  ``e' = de/dphi = (cos phi, -sin phi)``.  Lagrange's equations with ``I_O = I_G + m d^2``::

      m a_O + m d phi_dd e'          = F_ground + F_cable + (0, -m g) + m d phi_d^2 e
      m d e' . a_O + I_O phi_dd      = m g d sin(phi) + L e' . F_cable

  (the cable term is ``-T L sin(phi - theta)`` for a cable along ``(sin theta, cos theta)``,
  eq. 11 of the rigid model; the ground force acts at O and has no moment about it).
* **Ground contact at O**: :func:`crane_core.contact.normal_force` (eqs. 3-5 with the one-way
  damper of the ERRATA) on the pivot height ``y_O`` and :func:`crane_core.contact.bristle_friction`
  on the pivot's slip velocity ``x_O_dot``: true stiction below ``mu_s F_N`` (a regularised
  Coulomb law creeps under any tangential load and would report millimetres of slip for a
  profile that does not slip).  The bristle state is integrated as ``w = sigma0 z`` (the
  friction force per unit normal force, O(mu)) for a well-scaled state vector.
* **Hoist cable**: a tension-only spring-damper between P and the trolley ``(x_t(t), H)``.
  Unstretched length ``u(t) = l(t) - c`` where ``l(t)`` is the commanded hoist length and
  ``c`` the load calibration (below); stiffness ``k = EA / (u + l_extra)`` (``l_extra``: rope
  between the trolley sheave and the drum, default 0); damping ``2 zeta sqrt(k m)``;
  ``T = max(0, k s + c_d s_dot)`` while the stretch ``s = |P Q| - u`` is positive, else 0.
* **Commands**: the trolley position ``x_t(t)`` and hoist length ``l(t)`` are piecewise-quintic
  Hermite polynomials through the profile's samples (position, velocity and acceleration
  matched at both ends of every cycle), so the positions are tracked exactly, not
  integrated from accelerations.  After the last sample the drives hold still
  (``settle_time``).
* **Start**: the static equilibrium at the first sample, solved by Newton rootfinding for the
  pivot penetration, the cable stretch and the bristle state.  With ``calibrate_hoist=True``
  (default) the hoist is zeroed under load at the start pose, as an operator does after
  establishing the pivot: the payload angle is the profile's ``phi`` at the first sample
  and ``c`` is the static rope stretch there; with ``False`` the rope's unstretched length is
  ``l(t)`` itself (``c = 0``) and the solve finds the payload angle instead.
* **Integration**: one CasADi CVODES (BDF) call over the whole output grid; every physical
  parameter is an integrator parameter, so Monte Carlo draws reuse one integrator.

Near the start (phi about 5 deg, cable nearly vertical) the cable has little leverage on the
rotation: the cable-rotation mode is slow and lightly damped.  :func:`stiffness_sweep`
reports when any slack or lift happens and how it depends on the rope stiffness, with the
frequency and damping of the slowest mode of the linearised start equilibrium.

Default parameter values (:class:`ExecutionParams`, docs/execution.md):

* rope: ``EA = E_rope A`` of a 6x36 IWRC steel rope sized for a single-fall equivalent with
  a safety factor of 5 on its minimum breaking force (``MBF = 0.356 d^2 1960 N/mm^2``,
  metallic area ``0.457 d^2``, rope modulus ``E_rope = 100 GPa``), not thinner than 8 mm:
  ``EA ~ 327 m g`` (27 MN for the 8.4 t ingot, 24 mm rope).
* ground: stiffness giving 1 mm penetration under half the weight, critically damped on the
  pivot's effective mass; friction ``mu_k = 0.8 mu_s``, Stribeck velocity 0.01 m/s, bristle
  stiffness 2e4 /m (pre-slide ``mu_s / sigma0``, 30 um at mu 0.6) and damping
  ``2 sqrt(sigma0 / g)`` (critical for the mass the contact carries).
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections import OrderedDict
from concurrent.futures import Executor
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from crane_core import contact

from .config import G, LaydownTask, Payload
from .dynamics import static_forces
from .geometry import angles_from_config

log = logging.getLogger(__name__)

__all__ = ["ExecutionParams", "Commands", "ExecutionResult", "execute_profile",
           "commands_of", "time_scaled", "hold_commands", "payout_commands",
           "rope_axial_stiffness", "stiffness_sweep", "StiffnessSweep", "monte_carlo",
           "MonteCarloResult", "DEFAULT_SPREAD", "SLIP_LIMIT", "EXECUTION_COLUMNS"]

SLIP_LIMIT = 1e-3
"""Pivot slip distance (m) at or above which an execution fails."""

LIFT_TOL = 1e-6
"""Pivot height above the ground (m) above which the pivot counts as lifted (contact lost)."""

EXECUTION_COLUMNS = ["t_s", "pivot_slip_m", "pivot_height_m", "phi_deg", "theta_deg",
                     "tension_N", "normal_N", "friction_N", "trolley_pos_m", "hoist_len_m",
                     "cable_stretch_m"]
"""Columns of :meth:`ExecutionResult.to_csv`."""

# Rope sizing constants (6x36 IWRC, grade 1960), see rope_axial_stiffness.
_ROPE_K = 0.356            # MBF = K d^2 R
_ROPE_R = 1960e6           # N/m^2, rope grade
_ROPE_FILL = 0.457         # metallic area = fill d^2
_ROPE_E = 100e9            # Pa, effective modulus of a stranded rope (steel wire 200 GPa)
_ROPE_SAFETY = 5.0
_ROPE_D_MIN = 0.008        # m


def rope_axial_stiffness(mass: float, safety_factor: float = _ROPE_SAFETY,
                         modulus: float = _ROPE_E, d_min: float = _ROPE_D_MIN) -> dict:
    """Axial rigidity EA (N) of a steel wire rope sized for a suspended ``mass`` (kg).

    A 6x36 IWRC rope of grade 1960 N/mm^2 has a minimum breaking force
    ``MBF = 0.356 d^2 R`` and a metallic area ``A = 0.457 d^2``; the diameter is chosen for
    ``MBF = safety_factor m g`` (single-fall equivalent), not below ``d_min``; the rope
    modulus of a stranded rope is about half that of steel wire (``modulus``, 100 GPa).

    Returns a dict ``EA`` (N), ``diameter`` (m), ``area`` (m^2), ``mbf`` (N).
    """
    mbf = safety_factor * mass * G
    d = max(math.sqrt(mbf / (_ROPE_K * _ROPE_R)), d_min)
    area = _ROPE_FILL * d * d
    return {"EA": modulus * area, "diameter": d, "area": area, "mbf": _ROPE_K * d * d * _ROPE_R}


# ----------------------------------------------------------------- parameters
@dataclass(frozen=True)
class ExecutionParams:
    """Physical and numerical parameters of the execution model (SI units).

    ``None`` means "derived from the task" (see the module notes for the formulas).

    cable_ea : N.  Rope axial rigidity EA; the cable stiffness is ``EA / (u + rope_extra)``.
    rope_extra : m.  Rope length beyond the trolley (sheave to drum), adds compliance.
    cable_damping_ratio : damping ratio of the axial rope mode on the payload mass.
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
    cable_damping_ratio: float = 0.02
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
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "calibrate_hoist":
                if not isinstance(v, bool):
                    raise ValueError(f"calibrate_hoist = {v!r} is invalid: must be True or False")
                continue
            if v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{f.name} = {v!r} is invalid: must be a finite number")
            if f.name in _NON_NEGATIVE:
                if v < 0:
                    raise ValueError(f"{f.name} = {v!r} is invalid: must be >= 0")
            elif v <= 0:
                raise ValueError(f"{f.name} = {v!r} is invalid: must be > 0")
        if self.mu_kinetic_ratio > 1:
            raise ValueError(f"mu_kinetic_ratio = {self.mu_kinetic_ratio!r} is invalid: must "
                             "be <= 1 (kinetic friction does not exceed static)")

    def resolved(self, task: LaydownTask) -> dict[str, float]:
        """Every parameter as a number for ``task`` (the values the model uses)."""
        pay = _payload(task.payload, self.mass, self.com_distance)
        m, L, d, I_O = pay.mass, pay.length, pay.com_distance, pay.inertia_about_pivot
        ea = self.cable_ea if self.cable_ea is not None else rope_axial_stiffness(m)["EA"]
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
                "rope_extra": self.rope_extra, "cable_damping_ratio": self.cable_damping_ratio,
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


# ----------------------------------------------------------------- commands
@dataclass
class Commands:
    """Commanded trolley and hoist samples (m, m/s, m/s^2) at times ``t`` (s).

    ``l`` is the hoist cable length (trolley to payload top), positive ``l_dot`` pays out.
    """

    t: np.ndarray
    x: np.ndarray
    x_dot: np.ndarray
    x_ddot: np.ndarray
    l: np.ndarray  # noqa: E741
    l_dot: np.ndarray
    l_ddot: np.ndarray
    label: str = ""

    def __post_init__(self):
        for k in ("t", "x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot"):
            a = np.asarray(getattr(self, k), float).ravel().copy()
            setattr(self, k, a)
        n = self.t.size
        if n < 2:
            raise ValueError(f"a profile needs at least 2 samples, got {n}")
        if any(getattr(self, k).size != n for k in ("x", "x_dot", "x_ddot", "l", "l_dot",
                                                    "l_ddot")):
            raise ValueError("profile columns have different lengths")
        if not np.all(np.isfinite(np.column_stack(self.arrays()))):
            raise ValueError("profile contains NaN or inf samples")
        if np.any(np.diff(self.t) <= 0):
            raise ValueError("profile times must be strictly increasing")

    def arrays(self):
        return (self.t, self.x, self.x_dot, self.x_ddot, self.l, self.l_dot, self.l_ddot)

    def key(self) -> int:
        return hash(tuple(a.tobytes() for a in self.arrays()))

    @property
    def dt(self) -> float:
        return float(np.median(np.diff(self.t)))


def commands_of(profile_or_csv, rate_hz: float = 100.0) -> Commands:
    """Commands from a MotorProfile, a ``motor_profile.csv`` path, its :class:`ProfileData`,
    a :class:`~laydown_opt.plan.Plan` (sampled exactly at ``rate_hz``) or :class:`Commands`.

    A CSV with a pre-positioning segment is executed from the lay-down segment's start.
    """
    obj = profile_or_csv
    if isinstance(obj, Commands):
        return obj
    if isinstance(obj, (str, Path)):
        from .export import read_profile_csv

        obj = read_profile_csv(obj)
    if hasattr(obj, "columns") and hasattr(obj, "segment") and isinstance(obj.columns, dict):
        cols = obj.columns
        try:
            cols = obj.segment("laydown")
        except KeyError:
            pass
        need = ["t_s", "trolley_pos_m", "trolley_vel_mps", "trolley_acc_mps2", "hoist_len_m",
                "hoist_vel_mps", "hoist_acc_mps2"]
        missing = [c for c in need if c not in cols]
        if missing:
            raise ValueError(f"profile CSV lacks the columns {missing}")
        return Commands(*(cols[c] for c in need), label=str(obj.metadata.get("task_name", "")))
    if hasattr(obj, "state_at") and hasattr(obj, "x_jerk"):  # a Plan: exact cubic motion
        n = int(math.ceil(obj.duration * rate_hz - 1e-9))
        t = np.arange(n + 1) / rate_hz
        t[-1] = min(t[-1], obj.duration)
        s = obj.state_at(t)
        return Commands(t, s["x"], s["x_dot"], s["x_ddot"], s["l"], s["l_dot"], s["l_ddot"],
                        label="plan")
    if all(hasattr(obj, k) for k in ("t", "x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot")):
        return Commands(obj.t, obj.x, obj.x_dot, obj.x_ddot, obj.l, obj.l_dot, obj.l_ddot,
                        label=getattr(obj, "kind", ""))
    raise TypeError(f"cannot read commands from a {type(obj).__name__}: pass a MotorProfile, "
                    "a motor_profile.csv path, a Plan or Commands")


def time_scaled(profile_or_csv, speed: float) -> Commands:
    """The same path replayed ``speed`` times faster (``speed = 1.4``: a 1.4x faster replay).

    Times are divided by ``speed``, velocities multiplied by it and accelerations by its
    square: a deliberately broken profile for the check.
    """
    c = commands_of(profile_or_csv)
    s = float(speed)
    return Commands((c.t - c.t[0]) / s + c.t[0], c.x, c.x_dot * s, c.x_ddot * s * s, c.l,
                    c.l_dot * s, c.l_ddot * s * s, label=f"{c.label} x{s:g} speed")


def hold_commands(x: float, l: float, duration: float, rate_hz: float = 100.0,  # noqa: E741
                  label: str = "hold") -> Commands:
    """Trolley and hoist held still at ``(x, l)`` for ``duration`` s (a static hold)."""
    n = max(2, int(round(duration * rate_hz)) + 1)
    t = np.linspace(0.0, duration, n)
    z = np.zeros(n)
    return Commands(t, np.full(n, float(x)), z, z, np.full(n, float(l)), z, z, label=label)


def payout_commands(task: LaydownTask, distance: float, rate_hz: float | None = None,
                    x: float | None = None, l0: float | None = None,  # noqa: E741
                    label: str = "hoist payout, trolley still") -> Commands:
    """The hoist paying out ``distance`` m with the trolley held still (a bad profile).

    Starts at rest at ``(x, l0)`` (default: the task's start pose) and moves time-optimally
    within the task's hoist limits (ruckig), then holds.
    """
    import ruckig

    from .geometry import config_from_angles

    rate = float(rate_hz or task.output.control_rate_hz)
    if x is None or l0 is None:
        xs, ls = config_from_angles(task.laydown.phi_start, task.laydown.theta_start,
                                    task.payload.length, task.crane.trolley_height)
        x = float(xs) if x is None else x
        l0 = float(ls) if l0 is None else l0
    ax = task.limits.hoist
    otg = ruckig.Ruckig(1, 1.0 / rate)
    inp, out = ruckig.InputParameter(1), ruckig.OutputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [l0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = ([l0 + distance],
                                                                         [0.0], [0.0])
    inp.max_velocity = [ax.max_velocity * (1 - 1e-9)]
    inp.max_acceleration = [ax.max_acceleration * (1 - 1e-9)]
    inp.max_jerk = [ax.max_jerk]
    rows = [(l0, 0.0, 0.0)]
    while True:
        r = otg.update(inp, out)
        if r not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise RuntimeError(f"ruckig failed: {r}")
        rows.append((out.new_position[0], out.new_velocity[0], out.new_acceleration[0]))
        out.pass_to_input(inp)
        if r == ruckig.Result.Finished:
            break
    a = np.array(rows)
    n = a.shape[0]
    z = np.zeros(n)
    return Commands(np.arange(n) / rate, np.full(n, x), z, z, a[:, 0], a[:, 1], a[:, 2],
                    label=label)


def _quintic_table(c: Commands) -> np.ndarray:
    """(n-1, 14) rows ``t_k, h_k, a0..a5 (trolley), b0..b5 (hoist)`` in ``s = (t - t_k)/h``."""
    h = np.diff(c.t)

    def coeffs(p, v, a):
        p0, p1, v0, v1, a0, a1 = p[:-1], p[1:], v[:-1], v[1:], a[:-1], a[1:]
        c0, c1, c2 = p0, v0 * h, 0.5 * a0 * h * h
        # Remaining cubic, quartic, quintic terms fit p, v, a at s = 1.
        dp = p1 - c0 - c1 - c2
        dv = v1 * h - c1 - 2 * c2
        da = a1 * h * h - 2 * c2
        c3 = 10 * dp - 4 * dv + 0.5 * da
        c4 = -15 * dp + 7 * dv - da
        c5 = 6 * dp - 3 * dv + 0.5 * da
        return [c0, c1, c2, c3, c4, c5]

    return np.column_stack([c.t[:-1], h] + coeffs(c.x, c.x_dot, c.x_ddot)
                           + coeffs(c.l, c.l_dot, c.l_ddot))


def _input_expr(c: Commands, t):
    """CasADi expressions of ``(x_t, x_t_dot, l, l_dot)`` at time ``t`` (held after the end)."""
    tab = _quintic_table(c)
    n = c.t.size
    frac = ca.interpolant("cmd_index", "linear", [c.t], np.arange(n, dtype=float))
    rows = ca.interpolant("cmd_coeff", "linear", [np.arange(n - 1, dtype=float)],
                          tab.ravel(order="C"))
    tc = ca.fmin(ca.fmax(t, c.t[0]), c.t[-1])
    k = ca.fmin(ca.fmax(ca.floor(frac(tc)), 0), n - 2)
    row = rows(k)
    tk, h = row[0], row[1]
    s = (tc - tk) / h
    moving = ca.if_else(t <= c.t[-1], 1.0, 0.0)

    def poly(cs):
        pos = cs[0] + s * (cs[1] + s * (cs[2] + s * (cs[3] + s * (cs[4] + s * cs[5]))))
        vel = (cs[1] + s * (2 * cs[2] + s * (3 * cs[3] + s * (4 * cs[4] + s * 5 * cs[5])))) / h
        return pos, vel * moving

    xt, xtd = poly([row[2 + i] for i in range(6)])
    lc, lcd = poly([row[8 + i] for i in range(6)])
    return xt, xtd, lc, lcd


# ----------------------------------------------------------------- model
@dataclass
class _Model:
    rhs: ca.Function        # (s, p, t) -> s_dot
    out: ca.Function        # (s, p, t) -> outputs
    jac: ca.Function        # (s, p, t) -> d s_dot / d s
    dae: dict


def _build_model(c: Commands) -> _Model:
    s = ca.SX.sym("s", len(_STATE))
    p = ca.SX.sym("p", len(_P_NAMES))
    t = ca.SX.sym("t")
    (m, d, I_O, L, H, EA, l_extra, zeta_c, Kg, Cg, mu_s, mu_k, v_m, sig0, sig1, sig2,
     c_off) = (p[i] for i in range(len(_P_NAMES)))
    xo, yo, ph, vxo, vyo, om, w = (s[i] for i in range(len(_STATE)))
    e = ca.vertcat(ca.sin(ph), ca.cos(ph))
    ep = ca.vertcat(ca.cos(ph), -ca.sin(ph))
    O = ca.vertcat(xo, yo)
    vO = ca.vertcat(vxo, vyo)
    P = O + L * e
    vP = vO + L * om * ep

    # Commanded trolley and hoist (piecewise-quintic Hermite, exact positions).
    xt, xtd, lc, lcd = _input_expr(c, t)
    dvec = ca.vertcat(xt, H) - P
    ell = ca.sqrt(ca.dot(dvec, dvec))
    n_c = dvec / ell
    ell_dot = ca.dot(n_c, ca.vertcat(xtd, 0.0) - vP)
    u = lc - c_off                                   # unstretched rope length
    k = EA / (u + l_extra)
    stretch = ell - u
    stretch_dot = ell_dot - lcd
    c_d = 2.0 * zeta_c * ca.sqrt(k * m)
    T = ca.if_else(stretch > 0, ca.fmax(0.0, k * stretch + c_d * stretch_dot), 0.0)
    Fc = T * n_c

    # Ground contact and bristle friction at O (crane_core.contact, eqs. 1-5).
    FN = contact.normal_force(yo, vyo, Kg, Cg)
    Ft, zdot = contact.bristle_friction(vxo, w / sig0, FN, mu_s, mu_k, v_m, sig0, sig1, sig2)

    Fx = Ft + Fc[0] + m * d * om**2 * e[0]
    Fy = FN + Fc[1] - m * G + m * d * om**2 * e[1]
    Qphi = m * G * d * ca.sin(ph) + L * ca.dot(ep, Fc)
    mdc, mds = m * d * ca.cos(ph), m * d * ca.sin(ph)
    M = ca.vertcat(ca.horzcat(m, 0, mdc), ca.horzcat(0, m, -mds), ca.horzcat(mdc, -mds, I_O))
    acc = ca.solve(M, ca.vertcat(Fx, Fy, Qphi))
    sdot = ca.vertcat(vxo, vyo, om, acc[0], acc[1], acc[2], sig0 * zdot)
    theta = ca.atan2(dvec[0], dvec[1])
    # Mechanical energy: kinetic, gravity, ground spring, rope spring (conserved without
    # damping and friction while the drives hold still: a check of the equations).
    kin = 0.5 * (m * ca.dot(vO, vO) + 2 * m * d * om * ca.dot(ep, vO) + I_O * om**2)
    pot = (m * G * (yo + d * ca.cos(ph)) + 0.5 * Kg * ca.fmax(-yo, 0.0) ** 2
           + 0.5 * k * ca.fmax(stretch, 0.0) ** 2)
    outs = ca.vertcat(xo, yo, ph, theta, T, FN, Ft, xt, lc, stretch, vxo, kin + pot)
    return _Model(ca.Function("exe_rhs", [s, p, t], [sdot]),
                  ca.Function("exe_out", [s, p, t], [outs]),
                  ca.Function("exe_jac", [s, p, t], [ca.jacobian(sdot, s)]),
                  {"x": s, "p": p, "t": t, "ode": sdot})


_CACHE: "OrderedDict[Any, Any]" = OrderedDict()
_CACHE_SIZE = 6


def _cached(key, make):
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    val = make()
    _CACHE[key] = val
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return val


def _model_for(c: Commands) -> _Model:
    return _cached(("model", c.key()), lambda: _build_model(c))


def _integrator_for(c: Commands, grid: np.ndarray, opts: dict) -> ca.Function:
    model = _model_for(c)
    key = ("integ", c.key(), grid.tobytes(), tuple(sorted(opts.items())))
    return _cached(key, lambda: ca.integrator("execute", "cvodes", model.dae, float(grid[0]),
                                              list(grid[1:]), opts))


def _pvec(rp: dict, offset: float) -> np.ndarray:
    return np.array([rp[k] for k in _P_NAMES[:-1]] + [offset], float)


# ----------------------------------------------------------------- equilibrium
def _equilibrium(c: Commands, rp: dict, calibrate: bool) -> dict:
    """Static equilibrium at the first sample: pivot penetration, rope stretch, bristle state.

    Returns dict with ``state`` (7,), ``offset`` (hoist calibration c, m), ``sliding`` (True
    when static friction cannot hold the start pose: the bristle state is saturated and the
    pivot starts to slide), ``residual``.
    """
    model = _model_for(c)
    L, H = rp["length"], rp["trolley_height"]
    x0, l0 = float(c.x[0]), float(c.l[0])
    phi0, theta0 = (float(a) for a in angles_from_config(x0, l0, L, H))
    pay = Payload(rp["mass"], L, rp["mu_static"], rp["com_distance"], rp["inertia_about_pivot"])
    f = static_forces(pay, phi0, theta0)
    T0, Fi0, Fj0 = float(f["T"]), float(f["F_i"]), float(f["F_j"])
    Fj_g = max(Fj0, 1e-3 * rp["mass"] * G)
    k0 = rp["cable_ea"] / (l0 + rp["rope_extra"])
    y_g, w_g, c_g = -Fj_g / rp["ground_stiffness"], -Fi0 / Fj_g, max(T0, 0.0) / k0

    unk = ca.SX.sym("unk", 3)
    pp = ca.SX.sym("pp", len(_P_NAMES))
    t0 = float(c.t[0])
    if calibrate:
        st = ca.vertcat(0.0, unk[0], phi0, 0.0, 0.0, 0.0, unk[1])
        pfull = ca.vertcat(pp[:-1], unk[2])
        guess = [y_g, w_g, c_g]
    else:
        st = ca.vertcat(0.0, unk[0], unk[2], 0.0, 0.0, 0.0, unk[1])
        pfull = pp
        guess = [y_g, w_g, phi0]
    res = model.rhs(st, pfull, t0)[3:6]
    g = ca.Function("exe_eq", [unk, pp], [res])
    rf = ca.rootfinder("exe_eq_solve", "newton", g,
                       {"abstol": 1e-10, "max_iter": 100, "error_on_fail": False})
    sol = np.asarray(rf(guess, _pvec(rp, 0.0))).ravel()
    resid = float(np.max(np.abs(np.asarray(g(sol, _pvec(rp, 0.0))))))
    if not np.all(np.isfinite(sol)) or resid > 1e-6:
        raise RuntimeError(f"static equilibrium at the first sample not found "
                           f"(residual {resid:.3g}); is the start pose reachable and the "
                           "cable taut?")
    y, w = sol[0], sol[1]
    phi = phi0 if calibrate else sol[2]
    offset = sol[2] if calibrate else 0.0
    sliding = abs(w) > rp["mu_static"]
    if sliding:
        w = math.copysign(rp["mu_static"] * (1.0 - 1e-9), w)
    return {"state": np.array([0.0, y, phi, 0.0, 0.0, 0.0, w]), "offset": float(offset),
            "sliding": bool(sliding), "residual": resid}


def _slowest_mode(c: Commands, state: np.ndarray, pvec: np.ndarray) -> dict:
    """Frequency (Hz) and damping ratio of the slowest oscillatory mode at the start state."""
    A = np.asarray(_model_for(c).jac(state, pvec, float(c.t[0])))
    lam = np.linalg.eigvals(A)
    osc = lam[np.abs(lam.imag) > 1e-9]
    if osc.size == 0:
        return {"mode_frequency_hz": float("nan"), "mode_damping_ratio": float("nan")}
    lo = osc[np.argmin(np.abs(osc))]
    return {"mode_frequency_hz": float(abs(lo.imag) / (2 * math.pi)),
            "mode_damping_ratio": float(-lo.real / abs(lo))}


# ----------------------------------------------------------------- result
@dataclass
class ExecutionResult:
    """Time series and metrics of an executed profile.

    Time series (arrays over ``t``, s): ``pivot_slip`` (m, horizontal pivot displacement from
    the start), ``pivot_height`` (m above the ground; negative = penetration), ``phi``,
    ``theta`` (rad, payload and actual cable angle from vertical), ``tension``, ``normal``,
    ``friction`` (N; friction acts on the payload, + right), ``trolley_x``, ``hoist_l`` (m,
    commanded), ``stretch`` (m, rope stretch), ``slip_velocity`` (m/s), ``energy`` (J,
    mechanical energy of payload, ground and rope springs).

    Metrics: ``slip_distance`` (m, max |pivot_slip|), ``lift_height`` (m, max pivot height
    above the ground, 0 if it never lifts), ``lifted``, ``slack`` (tension reached zero),
    ``first_slack_t``, ``first_lift_t``, ``first_slip_t`` (s, NaN if never), ``slack_time``,
    ``lift_time`` (s, total), ``worst_side_pull`` (rad, max |theta|), ``peak_tension``
    (N), ``min_tension``, ``min_normal`` (N), ``max_friction_utilisation`` (|F_t| / (mu_s
    F_N) while in contact), ``passed`` (slip < 1 mm and no lift).
    """

    t: np.ndarray
    pivot_slip: np.ndarray
    pivot_height: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    tension: np.ndarray
    normal: np.ndarray
    friction: np.ndarray
    trolley_x: np.ndarray
    hoist_l: np.ndarray
    stretch: np.ndarray
    slip_velocity: np.ndarray
    energy: np.ndarray
    t_profile_end: float
    params: dict
    info: dict = field(default_factory=dict)
    success: bool = True
    message: str = ""
    label: str = ""

    # ------------------------------------------------------------------ metrics
    @property
    def slip_distance(self) -> float:
        return float(np.max(np.abs(self.pivot_slip)))

    @property
    def lift_height(self) -> float:
        return float(max(0.0, np.max(self.pivot_height)))

    @property
    def lifted(self) -> bool:
        return bool(np.any(self.pivot_height > LIFT_TOL))

    @property
    def slack(self) -> bool:
        return bool(np.any(self.tension <= 0.0))

    def _first(self, mask) -> float:
        i = np.flatnonzero(mask)
        return float(self.t[i[0]]) if i.size else float("nan")

    def _total(self, mask) -> float:
        dt = np.diff(self.t, append=self.t[-1])
        return float(np.sum(dt[mask]))

    @property
    def passed(self) -> bool:
        return bool(self.success and self.slip_distance < SLIP_LIMIT and not self.lifted)

    @property
    def metrics(self) -> dict[str, Any]:
        """Scalar metrics (SI units, radians), JSON-able."""
        contact_ = self.normal > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            util = np.abs(self.friction[contact_]) / (self.params["mu_static"]
                                                       * self.normal[contact_])
        return {
            "passed": self.passed, "success": self.success,
            "slip_distance_m": self.slip_distance,
            "final_slip_m": float(self.pivot_slip[-1]),
            "lift_height_m": self.lift_height, "lifted": self.lifted,
            "first_lift_t_s": self._first(self.pivot_height > LIFT_TOL),
            "lift_time_s": self._total(self.pivot_height > LIFT_TOL),
            "slack": self.slack, "first_slack_t_s": self._first(self.tension <= 0.0),
            "slack_time_s": self._total(self.tension <= 0.0),
            "first_slip_t_s": self._first(np.abs(self.pivot_slip) >= SLIP_LIMIT),
            "worst_side_pull_rad": float(np.max(np.abs(self.theta))),
            "peak_tension_N": float(np.max(self.tension)),
            "min_tension_N": float(np.min(self.tension)),
            "min_normal_N": float(np.min(self.normal)),
            "max_friction_utilisation": float(np.max(util)) if util.size else float("nan"),
            "phi_end_rad": float(self.phi[-1]),
            "duration_s": float(self.t_profile_end - self.t[0]),
            "start_sliding": bool(self.info.get("start_sliding", False)),
            "mode_frequency_hz": self.info.get("mode_frequency_hz", float("nan")),
            "mode_damping_ratio": self.info.get("mode_damping_ratio", float("nan")),
            "cable_ea_N": self.params["cable_ea"],
            "wall_time_s": self.info.get("wall_time_s", float("nan")),
        }

    def summary(self) -> str:
        m = self.metrics
        lines = [
            f"pivot slip distance : {m['slip_distance_m'] * 1e3:9.3f} mm"
            + ("" if m["slip_distance_m"] < SLIP_LIMIT else
               f"   (>= 1 mm from t = {m['first_slip_t_s']:.2f} s)"),
            f"pivot lift height   : {m['lift_height_m'] * 1e3:9.3f} mm"
            + (f"   (lifts at t = {m['first_lift_t_s']:.2f} s, {m['lift_time_s']:.2f} s "
               "in the air)" if m["lifted"] else "   (no lift-off)"),
            f"worst side pull     : {math.degrees(m['worst_side_pull_rad']):9.3f} deg",
            f"peak tension        : {m['peak_tension_N'] / 1e3:9.3f} kN"
            f"   (min {m['min_tension_N'] / 1e3:.3f} kN"
            + (f", slack at t = {m['first_slack_t_s']:.2f} s for {m['slack_time_s']:.2f} s)"
               if m["slack"] else ", never slack)"),
            f"start mode          : {m['mode_frequency_hz']:9.3f} Hz, damping ratio "
            f"{m['mode_damping_ratio']:.3f}",
            f"result              : {'PASS' if self.passed else 'FAIL'}"
            + ("" if self.success else f" ({self.message})"),
        ]
        return "\n".join(lines)

    def table(self) -> np.ndarray:
        return np.column_stack([self.t, self.pivot_slip, self.pivot_height,
                                np.degrees(self.phi), np.degrees(self.theta), self.tension,
                                self.normal, self.friction, self.trolley_x, self.hoist_l,
                                self.stretch])

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series (:data:`EXECUTION_COLUMNS`) with ``# key: value`` metrics
        and parameters, atomically."""
        from crane_core.io import atomic_write

        path = Path(path)
        if path.is_dir():
            path = path / "execution.csv"
        with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
            fh.write("# laydown-opt execution check (compliant pivot, elastic cable)\n")
            fh.write(f"# metrics: {json.dumps(_jsonable(self.metrics), sort_keys=True)}\n")
            fh.write(f"# params: {json.dumps(_jsonable(self.params), sort_keys=True)}\n")
            fh.write(",".join(EXECUTION_COLUMNS) + "\n")
            np.savetxt(fh, self.table(), delimiter=",", fmt="%.10g")
        return path

    def plot(self, path: str | Path | None = None):
        """Figure: pivot slip and height, angles, forces; saved atomically if ``path``."""
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
        ax[0].plot(self.t, self.pivot_slip * 1e3, label="pivot slip")
        ax[0].axhline(SLIP_LIMIT * 1e3, color="r", ls=":", lw=0.8)
        ax[0].axhline(-SLIP_LIMIT * 1e3, color="r", ls=":", lw=0.8)
        ax[0].set_ylabel("slip [mm]")
        ax[1].plot(self.t, self.pivot_height * 1e3, color="C1")
        ax[1].axhline(0.0, color="k", lw=0.6)
        ax[1].set_ylabel("pivot height [mm]")
        ax[2].plot(self.t, np.degrees(self.phi), label="phi")
        ax[2].plot(self.t, np.degrees(self.theta), label="theta")
        ax[2].set_ylabel("angle [deg]")
        ax[2].legend(loc="best")
        ax[3].plot(self.t, self.tension / 1e3, label="tension T")
        ax[3].plot(self.t, self.normal / 1e3, label="normal F_N")
        ax[3].plot(self.t, self.friction / 1e3, label="friction F_t")
        ax[3].set_ylabel("force [kN]")
        ax[3].set_xlabel("t [s]")
        ax[3].legend(loc="best")
        for a in ax:
            a.axvline(self.t_profile_end, color="0.6", lw=0.6, ls="--")
            a.grid(alpha=0.3)
        fig.suptitle(f"execution check {self.label}: {'PASS' if self.passed else 'FAIL'}")
        fig.tight_layout()
        if path is not None:
            from crane_core.io import atomic_savefig

            atomic_savefig(fig, path, dpi=110)
        return fig


def _jsonable(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.generic,)):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    return out


# ----------------------------------------------------------------- entry point
def execute_profile(profile_or_csv, task: LaydownTask | None = None, *,
                    cable_stiffness: float | None = None, params: ExecutionParams | None = None,
                    **overrides) -> ExecutionResult:
    """Execute a motor profile on the compliant-pivot, elastic-cable model.

    Parameters
    ----------
    profile_or_csv : MotorProfile, path of a ``motor_profile.csv``, ProfileData, Plan
        (sampled at 100 Hz) or :class:`Commands`.
    task : LaydownTask.  Payload, crane and friction (default ``profile.task``).
    cable_stiffness : float, N.  Rope axial rigidity EA (the stiffness is ``EA / l``);
        default a steel rope sized for the payload (:func:`rope_axial_stiffness`).
    params : ExecutionParams.  Other model parameters; keyword ``overrides`` name its fields
        (``mu_static=0.3``, ``settle_time=5`` ...).

    Returns
    -------
    ExecutionResult
        ``result.passed`` is False when the pivot slips 1 mm or more or lifts; if the
        integration fails, ``success`` is False with a ``message`` and the series up to the
        failure (never raises for a diverging execution).

    Raises
    ------
    ValueError, TypeError
        For unusable commands or parameters; RuntimeError when no static equilibrium exists
        at the first sample.
    """
    t_start = time.perf_counter()
    if task is None:
        task = getattr(profile_or_csv, "task", None)
        if task is None:
            raise ValueError("execute_profile needs the task (payload, crane) of the profile")
    c = commands_of(profile_or_csv, rate_hz=task.output.control_rate_hz)
    prm = params or ExecutionParams()
    if cable_stiffness is not None:
        overrides["cable_ea"] = cable_stiffness
    if overrides:
        prm = replace(prm, **overrides)
    rp = prm.resolved(task)
    eq = _equilibrium(c, rp, prm.calibrate_hoist)
    pvec = _pvec(rp, eq["offset"])

    dt_out = (1.0 / prm.output_rate_hz) if prm.output_rate_hz else c.dt
    if prm.output_rate_hz:
        n = int(math.ceil((c.t[-1] - c.t[0]) / dt_out - 1e-9))
        grid = c.t[0] + np.arange(n + 1) * dt_out
        grid[-1] = min(grid[-1], c.t[-1])
    else:
        grid = c.t.copy()
    n_settle = int(round(prm.settle_time / dt_out))
    if n_settle:
        grid = np.concatenate([grid, c.t[-1] + dt_out * np.arange(1, n_settle + 1)])
    opts = {"abstol": prm.atol, "reltol": prm.rtol, "max_num_steps": 2_000_000,
            "max_step_size": prm.max_step if prm.max_step else c.dt}
    integ = _integrator_for(c, grid, opts)
    success, message = True, ""
    try:
        S = np.asarray(integ(x0=eq["state"], p=pvec)["xf"])
        S = np.column_stack([eq["state"], S])
    except RuntimeError as exc:  # CVODES failure: keep what is there (nothing)
        success, message = False, f"integration failed: {str(exc).splitlines()[0][:200]}"
        S = eq["state"][:, None]
        grid = grid[:1]
    model = _model_for(c)
    ofun = model.out.map(S.shape[1])
    Y = np.asarray(ofun(S, np.tile(pvec[:, None], (1, S.shape[1])), grid[None, :]))
    if not np.all(np.isfinite(Y)):
        bad = np.flatnonzero(~np.all(np.isfinite(Y), axis=0))[0]
        success, message = False, f"non-finite state at t = {grid[bad]:.3f} s"
        Y, grid = Y[:, :bad], grid[:bad]
    o = dict(zip(_OUT, Y))
    info = {"start_sliding": eq["sliding"], "hoist_offset_m": eq["offset"],
            "equilibrium_residual": eq["residual"], "start_penetration_m": -eq["state"][1]}
    info.update(_slowest_mode(c, eq["state"], pvec))
    res = ExecutionResult(t=grid, pivot_slip=o["pivot_x"] - o["pivot_x"][0],
                          pivot_height=o["pivot_y"], phi=o["phi"], theta=o["theta"],
                          tension=o["tension"], normal=o["normal"], friction=o["friction"],
                          trolley_x=o["trolley_x"], hoist_l=o["hoist_l"], stretch=o["stretch"],
                          slip_velocity=o["slip_velocity"], energy=o["energy"],
                          t_profile_end=float(c.t[-1]),
                          params=rp, info=info, success=success, message=message,
                          label=c.label or task.name)
    res.info["wall_time_s"] = time.perf_counter() - t_start
    return res


# ----------------------------------------------------------------- sweeps
def _run_one(job) -> dict:
    """Executor task: ``(commands, task, params, overrides) -> metrics`` (module level, so it
    pickles for a ProcessPoolExecutor)."""
    c, task, prm, over = job
    try:
        r = execute_profile(c, task, params=prm, **over)
        m = r.metrics
    except (RuntimeError, ValueError) as exc:
        m = {"passed": False, "success": False, "error": str(exc)}
    m.update({f"draw_{k}": v for k, v in over.items()})
    return m


def _map(executor: Executor | None, jobs: list) -> list:
    if executor is None:
        return [_run_one(j) for j in jobs]
    return list(executor.map(_run_one, jobs))


@dataclass
class StiffnessSweep:
    """Execution metrics against the rope axial rigidity EA (``rows``: one dict per EA)."""

    rows: list[dict]
    nominal_ea: float

    def table(self) -> str:
        head = (f"{'EA/EA0':>7} {'EA MN':>8} {'mode Hz':>8} {'zeta':>6} {'slack at s':>10} "
                f"{'slack s':>8} {'T min kN':>9} {'T max kN':>9} {'lift mm':>8} {'slip mm':>8}"
                f" {'pass':>5}")
        out = [head]
        for r in self.rows:
            if not r.get("success", False):
                out.append(f"{r['cable_ea_N'] / self.nominal_ea:7.3g} {r['cable_ea_N'] / 1e6:8.3f}"
                           f"  failed: {r.get('error', r.get('message', ''))}")
                continue
            out.append(
                f"{r['cable_ea_N'] / self.nominal_ea:7.3g} {r['cable_ea_N'] / 1e6:8.3f} "
                f"{r['mode_frequency_hz']:8.3f} {r['mode_damping_ratio']:6.3f} "
                f"{_fmt_t(r['first_slack_t_s']):>10} {r['slack_time_s']:8.2f} "
                f"{r['min_tension_N'] / 1e3:9.2f} {r['peak_tension_N'] / 1e3:9.2f} "
                f"{r['lift_height_m'] * 1e3:8.3f} {r['slip_distance_m'] * 1e3:8.3f} "
                f"{'yes' if r['passed'] else 'NO':>5}")
        return "\n".join(out)


def _fmt_t(v) -> str:
    return "never" if v is None or not math.isfinite(v) else f"{v:.2f}"


def stiffness_sweep(profile_or_csv, task: LaydownTask | None = None,
                    factors=(0.1, 0.3, 1.0, 3.0, 10.0), *, executor: Executor | None = None,
                    params: ExecutionParams | None = None, **overrides) -> StiffnessSweep:
    """Execute one profile with the rope rigidity scaled by ``factors`` of the nominal EA.

    Reports, per stiffness, the slowest mode of the linearised start equilibrium (the
    cable-rotation mode near the start: frequency and damping ratio), when the cable first
    goes slack and for how long, the tension range, lift and slip.  ``executor``: any
    :class:`concurrent.futures.Executor` (default: serial).
    """
    task = task or getattr(profile_or_csv, "task", None)
    c = commands_of(profile_or_csv, rate_hz=task.output.control_rate_hz)
    prm = replace(params or ExecutionParams(), **overrides) if overrides else (
        params or ExecutionParams())
    ea0 = prm.resolved(task)["cable_ea"]
    jobs = [(c, task, prm, {"cable_ea": ea0 * float(f)}) for f in factors]
    rows = _map(executor, jobs)
    for r, j in zip(rows, jobs):
        r.setdefault("cable_ea_N", j[3]["cable_ea"])
    return StiffnessSweep(rows, ea0)


DEFAULT_SPREAD = {"mu_static": 0.2, "mass": 0.1, "com_distance": 0.1, "cable_ea": 0.5}
"""Relative half-widths of the uniform Monte Carlo distributions around the nominal values:
mu_static +-20 %, mass +-10 %, centre-of-mass distance +-10 %, rope EA +-50 %."""


@dataclass
class MonteCarloResult:
    """Monte Carlo execution risk.

    ``draws``: dict name -> (n,) sampled values (``mu_static``, ``mass``, ``com_distance``,
    ``cable_ea``); ``slip`` (m), ``lift`` (m), ``failed`` (bool: slip >= 1 mm, lift, or the
    execution could not be computed) per draw; ``fraction`` the failed share, with a 95 %
    Wilson interval ``interval``.  ``float(result)`` is the fraction.
    """

    draws: dict[str, np.ndarray]
    slip: np.ndarray
    lift: np.ndarray
    failed: np.ndarray
    seed: int
    spread: dict
    rows: list[dict] = field(repr=False, default_factory=list)

    @property
    def n(self) -> int:
        return int(self.failed.size)

    @property
    def fraction(self) -> float:
        return float(np.mean(self.failed)) if self.n else float("nan")

    def __float__(self) -> float:
        return self.fraction

    @property
    def interval(self) -> tuple[float, float]:
        n, p, z = self.n, self.fraction, 1.96
        if n == 0:
            return (float("nan"), float("nan"))
        den = 1 + z * z / n
        mid = (p + z * z / (2 * n)) / den
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
        return (max(0.0, mid - half), min(1.0, mid + half))

    def summary(self) -> str:
        lo, hi = self.interval
        sp = ", ".join(f"{k} +-{100 * v:g} %" for k, v in self.spread.items())
        return (f"{int(np.sum(self.failed))} of {self.n} draws slip >= 1 mm or lift: risk "
                f"{100 * self.fraction:.1f} % (95 % interval {100 * lo:.1f}-{100 * hi:.1f} %); "
                f"worst slip {1e3 * np.nanmax(self.slip):.3f} mm, worst lift "
                f"{1e3 * np.nanmax(self.lift):.3f} mm; uniform spreads {sp}; seed {self.seed}")


def monte_carlo(profile, task: LaydownTask | None = None, n: int = 100, seed: int = 0,
                spread: dict | None = None, executor: Executor | None = None, *,
                params: ExecutionParams | None = None, **overrides) -> MonteCarloResult:
    """Fraction of uncertain executions in which the pivot slips (>= 1 mm) or lifts.

    Parameters
    ----------
    profile : anything :func:`execute_profile` accepts.
    task : LaydownTask (default ``profile.task``).
    n : int >= 1.  Number of draws.
    seed : int.  Seed of ``numpy.random.default_rng``: the same seed gives the same draws.
    spread : dict.  Relative half-widths of uniform distributions around the nominal
        ``mu_static``, ``mass``, ``com_distance`` and ``cable_ea`` (default
        :data:`DEFAULT_SPREAD`; a missing key is held at its nominal value).
    executor : concurrent.futures.Executor or None.  Where the draws run (``executor.map``);
        default serial in this process.  A ProcessPoolExecutor builds the model once per
        worker.
    params, overrides : the nominal :class:`ExecutionParams`.

    Returns
    -------
    MonteCarloResult (``.fraction``, ``float(result)``).
    """
    if not isinstance(n, int) or n < 1:
        raise ValueError(f"n = {n!r} is invalid: must be an integer >= 1")
    spread = dict(DEFAULT_SPREAD if spread is None else spread)
    unknown = set(spread) - set(DEFAULT_SPREAD)
    if unknown:
        raise ValueError(f"spread keys {sorted(unknown)} are invalid: use "
                         f"{sorted(DEFAULT_SPREAD)}")
    for k, v in spread.items():
        if not (isinstance(v, (int, float)) and 0 <= v < 1):
            raise ValueError(f"spread[{k!r}] = {v!r} is invalid: must lie in [0, 1)")
    task = task or getattr(profile, "task", None)
    c = commands_of(profile, rate_hz=task.output.control_rate_hz)
    prm = replace(params or ExecutionParams(), **overrides) if overrides else (
        params or ExecutionParams())
    nom = prm.resolved(task)
    rng = np.random.default_rng(seed)
    draws = {}
    for k in DEFAULT_SPREAD:
        u = rng.uniform(-1.0, 1.0, n)           # always drawn: same seed, same stream
        draws[k] = nom[k] * (1.0 + spread.get(k, 0.0) * u)
    draws["com_distance"] = np.clip(draws["com_distance"], 0.05 * nom["length"],
                                    0.95 * nom["length"])
    jobs = []
    for i in range(n):
        over = {"mu_static": float(draws["mu_static"][i]), "mass": float(draws["mass"][i]),
                "com_distance": float(draws["com_distance"][i]),
                "cable_ea": float(draws["cable_ea"][i])}
        if prm.mu_kinetic is not None:     # keep the kinetic/static ratio of the nominal
            over["mu_kinetic"] = float(prm.mu_kinetic * draws["mu_static"][i] / nom["mu_static"])
        jobs.append((c, task, prm, over))
    rows = _map(executor, jobs)
    slip = np.array([r.get("slip_distance_m", np.nan) for r in rows], float)
    lift = np.array([r.get("lift_height_m", np.nan) for r in rows], float)
    failed = np.array([not r.get("passed", False) for r in rows], bool)
    return MonteCarloResult(draws, slip, lift, failed, seed, spread, rows)

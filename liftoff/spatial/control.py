"""Auto-centring in both axes: the 2-D controllers (:mod:`liftoff.control`) on the trolley
AND the bridge, as extra states of the same CasADi model.

State: the 25 states of :mod:`liftoff.spatial.dynamics` + ``(x_t, vx_t, z_t, vz_t, tau)``:
pulley position and velocity along x and z, and the hoist clock.  Each axis has its own
drive (the trolley along x, the bridge along z with ``bridge_axis = "z"``): the 2-D
drive model with the same lag and smooth speed and acceleration limits, per axis (each
drive has its own motor and its own limits).

Modes (``scenario.control.mode``):

``feedback``  (paper Figure 2, per axis)
    ``v_ref = gain * (hook - pulley)``: the horizontal offset of the hook from the pulley,
    ``L (sin phi cos chi, sin chi)`` (rope angle sensor and hoist encoder); the hoist runs
    on its schedule.
``interlock``
    The same, and the hoist clock runs at ``1 / (1 + (sin(theta) / sin(theta_ok))^4)``
    with theta the rope's angle from vertical (cos theta = cos phi cos chi): the hoist is
    held while the rope is inclined in any direction.
``model``
    Model-based: each axis's minimum-time rest-to-rest move of the pulley over the
    payload (the 2-D planner :func:`liftoff.control.plan_trolley_move` with the
    held-hook model, on the axis's component of the offset), replayed open loop; the hoist
    starts as early as the slack the moves create allows (the 2-D rule, with the 3-D
    sling geometry), or when the rope is centred (the interlock's gate); the feedback
    trims after the later move ends.
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca

from ..control import (ControlError, drive_accel, mode_schedule, plan_feedforward,
                       plan_trolley_move, slack_hoist_start)
from ..params import ControlSettings, Crane, Hoist, LiftScenario
from .dynamics import (N_STATE, OUTPUT_NAMES, Model3D, hoist_schedule, hoist_sym,
                       open_loop_model, rhs_sym)
from .params import Lift3DScenario

__all__ = ["CONTROL_STATE_NAMES3D", "closed_loop_model3d", "plan_moves", "AxisPlans"]

CONTROL_STATE_NAMES3D = ("trolley_x", "trolley_vx", "trolley_z", "trolley_vz", "hoist_clock")
SLACK_MARGIN = 0.01


class AxisPlans:
    """The model-based controller's two planned moves (x and z) and the hoist start."""

    def __init__(self, plans, t_move, t_hoist):
        self.plans, self.t_move, self.t_hoist = plans, t_move, t_hoist

    def __repr__(self):
        return f"AxisPlans(t_move={self.t_move:.3f}, t_hoist={self.t_hoist:.3f})"


def _axis_scenario(sc: Lift3DScenario, distance: float) -> LiftScenario:
    """A 2-D scenario carrying one axis of the move (offset = its component); the held-
    hook plan depends only on the drive, the distance and the hook."""
    (k1, c1), _ = sc.crane.axis_pulley()
    return LiftScenario(offset=distance, control=replace(sc.control, ocp_model="held"),
                        hook=sc.hook, hoist=Hoist(speed=sc.hoist.speed,
                                                  ramp_time=sc.hoist.ramp_time),
                        crane=Crane(trolley_height=sc.crane.trolley_height,
                                    pulley_stiffness=k1, pulley_damping=c1))


def plan_moves(sc: Lift3DScenario) -> AxisPlans:
    """Plan both axes' moves and the hoist start (see the module docstring)."""
    plans = []
    for d in sc.offset:
        if abs(d) < 1e-6:
            plans.append(None)
            continue
        p = plan_trolley_move(_axis_scenario(sc, d))
        if not p.success:
            raise ControlError(f"model-based control: a pulley move could not be planned "
                               f"({p.message}); try more control.ocp_intervals")
        plans.append(p)
    t_move = max([p.t_move for p in plans if p is not None] + [0.0])
    return AxisPlans(plans, t_move, _hoist_start(sc, t_move))


def _hoist_start(sc: Lift3DScenario, t_move: float) -> float:
    """Earliest hoist start for which the sling is still slack when the moves end: the
    hoist first takes up the slack ``L0 - L_taut`` (less SLACK_MARGIN)."""
    L0, L_stop, *_ = hoist_schedule(sc)
    p, H, rg = sc.payload, sc.crane.trolley_height, sc.rigging
    y_top = p.height - sc.static_penetration
    L_taut = H - y_top - math.sqrt(rg.length**2 - rg.radius**2)
    target = max(L_taut + SLACK_MARGIN, L_stop)
    return slack_hoist_start(lambda tau: hoist_sym(tau, sc)[0], L0, target, t_move)


def closed_loop_model3d(sc: Lift3DScenario) -> Model3D:
    """The 3-D lift model with the controller of ``sc.control`` (both axes) as states."""
    c = sc.control
    if not c.active:
        raise ValueError("closed_loop_model3d needs an active control mode")
    t = ca.SX.sym("t")
    s = ca.SX.sym("s", N_STATE + 5)
    plant = s[:N_STATE]
    xt, vx, zt, vz, clock = (s[N_STATE + i] for i in range(5))
    ph, ch, phd, chd = s[7], s[8], s[15], s[16]
    L, dL, ddL = hoist_sym(clock, sc)
    off_x = L * ca.sin(ph) * ca.cos(ch)
    off_z = L * ca.sin(ch)
    fb = (c.gain * off_x, c.gain * off_z)
    sin2 = 1.0 - (ca.cos(ph) * ca.cos(ch)) ** 2                  # sin^2 of the rope angle
    gate = 1.0 / (1.0 + (sin2 / math.sin(c.interlock_angle) ** 2) ** 2)
    gate_dot = ca.jacobian(gate, ca.vertcat(ph, ch)) @ ca.vertcat(phd, chd)
    plan = plan_moves(sc) if c.mode == "model" else None
    v_ref, rate, rate_dot = mode_schedule(
        c, t, fb, (gate, gate_dot),
        feedforward=plan and [0.0 if p is None else plan_feedforward(t, p)
                              for p in plan.plans],
        t_move=plan and plan.t_move, t_hoist=plan and plan.t_hoist)
    ax = drive_accel(v_ref[0], vx, c)
    az = drive_accel(v_ref[1], vz, c)
    u = ca.vertcat(xt, zt, vx, vz, ax, az, L, dL * rate, ddL * rate**2 + dL * rate_dot)
    sdot_p, out = rhs_sym(plant, u, sc)
    sdot = ca.vertcat(sdot_p, vx, ax, vz, az, rate)
    names = OUTPUT_NAMES[sc.rigging.legs]
    f = ca.Function("liftoff3d_rhs", [t, s], [sdot], ["t", "s"], ["s_dot"])
    jac = ca.Function("liftoff3d_jac", [t, s], [ca.jacobian(sdot, s)], ["t", "s"], ["J"])
    outputs = ca.Function("liftoff3d_out", [t, s], [ca.vertcat(*[out[k] for k in names])])
    s0 = open_loop_model(replace(sc, control=ControlSettings())).s0 + (0.0,) * 5
    return Model3D(f, jac, outputs, {"t": t, "x": s, "ode": sdot}, s0, names, plan)

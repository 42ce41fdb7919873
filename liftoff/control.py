"""Trolley auto-centring (paper Figure 2) as continuous controllers inside the lift model.

The controllers are extra states of the same CasADi model as the lift (no stepping of
the integrator, no sampled loop): :func:`closed_loop_model` appends the trolley
position ``x_t``, its velocity ``v_t`` and a hoist clock ``tau`` to the state of
:mod:`liftoff.dynamics` and drives the explicit inputs of :func:`liftoff.dynamics.rhs_sym`
(trolley position, velocity, acceleration; hoist length and its rates) from them.

Trolley drive (every mode)::

    v_ref   controller output (m/s)
    v_cmd = sat(v_ref, v_max)                    smooth speed limit
    a_t   = sat((v_cmd - v_t) / tau_d, a_max)    first-order drive lag, smooth accel limit
    x_t_dot = v_t,  v_t_dot = a_t

with the smooth saturation ``sat(u, U) = u / (1 + (u / U)^16)^(1/16)``: the identity to
0.1 % below 0.6 U, inside (-U, U) everywhere (it rounds to U only far beyond it), and
smooth, so CVODES keeps its order.  Since ``|v_cmd| < v_max`` and ``v_t`` only moves
towards ``v_cmd``, the trolley speed never exceeds ``v_max`` and its acceleration never
exceeds ``a_max``: the limits hold by construction (tested on every controlled run).

Modes (``scenario.control.mode``):

``feedback`` (Figure 2)
    ``v_ref = gain * L sin(phi)``: the trolley chases the hook's measured horizontal
    offset (cable angle phi from the cable-angle sensor, length L from the hoist
    encoder).  The hoist runs on its own schedule (``tau = t``).  On a free hook this is
    a pendulum damper (damping ratio ``gain / (2 sqrt(g / L))``).
``interlock``
    The same feedback, and the hoist clock runs at ``tau_dot = 1 / (1 + (phi /
    phi_ok)^4)``: the hoist is held while the cable is inclined and released, smoothly,
    as it centres (the schedule's ramps are kept, in hoist-clock time).
``model``
    Model-based: before the lift, :func:`plan_trolley_move` solves a minimum-time
    optimal control problem (CasADi ``Opti`` + Ipopt, RK4 multiple shooting) on a
    reduced model, the trolley drive above (same lag and saturations) and the hook,
    from rest to the trolley at rest above the payload's centre (located by the
    model's static balance).  The hook model (``control.ocp_model``) is ``held`` by
    default: the taut sling holds the hook while the trolley comes over it (the
    measured comparison in docs/liftoff.md shows that this is what happens, and that
    planning for a free pendulum released at the initial angle, ``pendulum``, which
    must also end at rest, makes the move 0.4-1.5 s longer for no gain in swing).  The
    planned command is replayed open loop; the hoist starts at the earliest time for
    which the model predicts that the sling is still slack when the trolley arrives
    (the move lets the hook swing down, and the hoist first has to take that slack
    up), or earlier if the cable is already centred (the interlock's gate, which
    matters at small offsets where the move creates little slack), and the Figure 2
    feedback acts as a trim after the move.  Why this and not an
    OCP over the whole lift: the full model's contact and friction laws are piecewise
    (``fmax``, ``if_else``) and stiff, which makes a full-lift NLP fragile and slow;
    the danger is created before the payload is loaded, and that part of the problem
    is smooth and small.  What the model adds over the feedback: the trolley arrives
    at rest in minimum time instead of approaching the centre asymptotically, and the
    hoist runs during the move as far as the model shows it is safe, so the lift is
    shorter than with the interlock and, when the hoist is fast, the payload is not
    dragged as it is by the feedback alone.
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from .dynamics import Model, OUTPUT_NAMES, _hoist_sym, hoist_schedule, initial_state, rhs_sym
from .params import CONTROL_MODES, G, ControlSettings, LiftScenario

__all__ = ["ControlSettings", "CONTROL_MODES", "CONTROL_STATE_NAMES", "DELAY_STATE_NAMES",
           "SAT_ORDER", "smooth_sat", "TrolleyPlan", "ControlError", "plan_trolley_move",
           "closed_loop_model", "angle_noise", "feedback_delay_margin"]

log = logging.getLogger(__name__)

SAT_ORDER = 16
"""Order p of the smooth saturation ``u / (1 + (u/U)^p)^(1/p)`` (even)."""

CONTROL_STATE_NAMES = ("trolley_x", "trolley_v", "hoist_clock")
"""States appended to :data:`liftoff.dynamics.STATE_NAMES` by a controller (m, m/s, s)."""


DELAY_STATE_NAMES = ("delay_w1", "delay_w2")
"""States of the Pade sensor delay, appended after :data:`CONTROL_STATE_NAMES` when
``control.sensor_delay > 0``."""

NOISE_COMPONENTS = 24
"""Sinusoids summed into the measured angle's noise."""

SLACK_MARGIN = 0.01
"""m: the model-based hoist start keeps the sling legs this much short of taut."""

PLAN_MARGIN = 0.8
"""The model-based plan uses this fraction of the trolley speed and acceleration limits."""


class ControlError(RuntimeError):
    """The model-based controller could not plan the trolley move (Ipopt failed)."""


def smooth_sat(u, limit, order: int = SAT_ORDER):
    """Smooth saturation ``u / (1 + (u / limit)^order)^(1/order)``; ``|result| <= limit``

    Works on CasADi symbols and on numbers.  ``order`` must be even.
    """
    return u / (1.0 + (u / limit) ** order) ** (1.0 / order)


def drive_accel(v_ref, v_t, c: ControlSettings):
    """Trolley (or bridge) acceleration from the drive model: first-order lag of the
    commanded speed, smooth speed and acceleration limits.  The one drive model of the
    2-D and the 3-D controllers (:mod:`liftoff.spatial.control`, one drive per axis)."""
    v_cmd = smooth_sat(v_ref, c.max_velocity)
    return smooth_sat((v_cmd - v_t) / c.drive_lag, c.max_acceleration)


_drive_accel = drive_accel


def plan_feedforward(t, plan: TrolleyPlan):
    """The planned move's piecewise-constant speed command at (symbolic) time ``t``;
    zero after the move."""
    return ca.pw_const(t, ca.DM(plan.times[1:]), ca.DM(np.append(plan.v_command, 0.0)))


def mode_schedule(c: ControlSettings, t, v_fb, gate=None, feedforward=None,
                  t_move: float | None = None, t_hoist: float | None = None):
    """``(v_ref, rate, rate_dot)`` of the controller mode ``c.mode``, per drive axis:
    the one shape of the 2-D and the 3-D controllers.

    ``v_fb``: the feedback speed references (a sequence, one per axis); ``gate``:
    ``(gate, gate_dot)`` of the hoist interlock (interlock and model modes);
    ``feedforward`` (model mode): each axis's planned command, ``t_move`` the end of the
    moves, ``t_hoist`` the hoist start.  ``rate`` is the hoist clock's rate.

    * feedback: ``v_ref = v_fb``, the hoist on its schedule (rate 1);
    * interlock: ``v_ref = v_fb``, the hoist clock at the gate's rate;
    * model: ``v_ref = feedforward + [t >= t_move] v_fb`` (the feedback trims after the
      moves), the hoist held until ``t_hoist`` unless the gate lets it run.
    """
    if c.mode == "feedback":
        return list(v_fb), ca.SX(1.0), ca.SX(0.0)
    g, g_dot = gate
    if c.mode == "interlock":
        return list(v_fb), g, g_dot
    trim = ca.if_else(t >= t_move, 1.0, 0.0)
    v_ref = [ff + trim * f for ff, f in zip(feedforward, v_fb)]
    started = ca.if_else(t >= t_hoist, 1.0, 0.0)
    return v_ref, 1.0 - (1.0 - started) * (1.0 - g), (1.0 - started) * g_dot


def slack_hoist_start(L_of_clock, L0: float, target: float, t_move: float) -> float:
    """Earliest hoist start for which the hoist length is still above ``target`` (the
    slack taken up) when the move ends at ``t_move``: the hoist clock ``tau_s`` at which
    ``L_of_clock(tau) -> SX`` (the schedule) reaches ``target``, found by bisection,
    subtracted from ``t_move``; within ``[0, t_move]``."""
    if L0 <= target:
        return float(t_move)
    tau = ca.SX.sym("tau")
    Lf = ca.Function("L", [tau], [L_of_clock(tau)])
    lo, hi = 0.0, 1.0
    while float(Lf(hi)) > target and hi < 1e6:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if float(Lf(mid)) > target:
            lo = mid
        else:
            hi = mid
    return float(min(max(t_move - lo, 0.0), t_move))


# ----------------------------------------------------------------- model-based plan
@dataclass(frozen=True)
class TrolleyPlan:
    """Minimum-time trolley move of the model-based controller.

    Attributes
    ----------
    t_move : float, s.  Duration of the move.
    t_hoist : float, s, in [0, t_move].  When the hoist starts: the earliest time for
        which the hoist has not yet taken up the slack the move creates when the
        trolley arrives (see :func:`_hoist_start`), so the sling takes the load only
        with the trolley above the payload.
    times : ndarray (N+1,), s.  Interval boundaries.
    v_command : ndarray (N,), m/s.  Piecewise-constant velocity command (before the
        drive's saturation and lag, which the plan models).
    x_target : float, m.  Trolley target: the payload's centre from the static balance.
    x, v, phi : ndarray (N+1,).  Planned trolley position (m), velocity (m/s) and hook
        angle (rad, free-pendulum model; NaN with ``ocp_model = "held"``) at ``times``.
    success : bool; message : str.  Ipopt status.
    """

    t_move: float
    t_hoist: float
    times: np.ndarray
    v_command: np.ndarray
    x_target: float
    x: np.ndarray
    v: np.ndarray
    phi: np.ndarray
    success: bool
    message: str


_N_PARAMS = 9       # phi0, x_target, L, m_h, K_pulley, C_pulley, v_max, a_max, tau_d


def _reduced_step():
    """RK4 step (3 sub-steps) of the reduced model: trolley drive + hook pendulum.

    ``step(x, u, h, P)`` with ``x = (x_t, v_t, phi, phi_dot)``, command ``u``, interval
    ``h`` and parameters ``P`` (see :data:`_N_PARAMS`): the hook on a pendulum of fixed
    length L on a slack sling, with the pulley's torsional spring and damper.
    """
    x = ca.SX.sym("x", 4)
    u = ca.SX.sym("u")
    P = ca.SX.sym("P", _N_PARAMS)
    L, mh, kp, cp, vmax, amax, tau = (P[i] for i in range(2, 9))
    a = smooth_sat((smooth_sat(u, vmax) - x[1]) / tau, amax)
    phdd = (-mh * G * L * ca.sin(x[2]) - mh * L * a * ca.cos(x[2])
            - kp * x[2] - cp * x[3]) / (mh * L * L)
    f = ca.Function("pendulum", [x, u, P], [ca.vertcat(x[1], a, x[3], phdd)])
    h = ca.SX.sym("h")
    xk, m = x, 3
    for _ in range(m):
        k1 = f(xk, u, P)
        k2 = f(xk + h / (2 * m) * k1, u, P)
        k3 = f(xk + h / (2 * m) * k2, u, P)
        k4 = f(xk + h / m * k3, u, P)
        xk = xk + h / (6 * m) * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("step", [x, u, h, P], [xk])


_OCP_CACHE: dict = {}
_OCP_LOCK = threading.Lock()


def _move_ocp(N: int, hook: str = "held"):
    """The minimum-time move NLP for N intervals, built once per process (parametric).

    ``hook="pendulum"`` adds the end condition hook at rest below the trolley.
    """
    key = (N, hook)
    if key in _OCP_CACHE:
        return _OCP_CACHE[key]
    step = _reduced_step()
    opti = ca.Opti()
    X = opti.variable(4, N + 1)
    U = opti.variable(1, N)
    T = opti.variable()
    P = opti.parameter(_N_PARAMS)
    h = T / N
    for k in range(N):
        opti.subject_to(X[:, k + 1] == step(X[:, k], U[k], h, P))
    opti.subject_to(X[:, 0] == ca.vertcat(0.0, 0.0, P[0], 0.0))
    if hook == "pendulum":
        opti.subject_to(X[:, N] == ca.vertcat(P[1], 0.0, 0.0, 0.0))
    else:                                 # held: only the trolley must arrive at rest
        opti.subject_to(X[:2, N] == ca.vertcat(P[1], 0.0))
    # Stay where the drive's smooth saturations are the identity to 0.2 %, so the
    # planned motion is what the simulated drive does: |u| <= 0.8 v_max and, since v_t
    # moves monotonically towards a constant u, |u_k - v_k| / tau_d <= 0.8 a_max at the
    # start of each interval bounds the acceleration over the whole interval.
    vlim, dulim = PLAN_MARGIN * P[6], PLAN_MARGIN * P[7] * P[8]
    opti.subject_to(opti.bounded(-vlim, U, vlim))
    opti.subject_to(opti.bounded(-dulim, U - X[1, :N], dulim))
    opti.subject_to(opti.bounded(0.05, T, 600.0))
    dU = U[:, 1:] - U[:, :-1]
    opti.minimize(T + 1e-3 * ca.sumsqr(dU))
    opti.solver("ipopt", {"print_time": False, "error_on_fail": False},
                {"print_level": 0, "max_iter": 2000, "tol": 1e-9, "sb": "yes"})
    _OCP_CACHE[key] = (opti, X, U, T, P, step)
    return _OCP_CACHE[key]


@lru_cache(maxsize=64)
def plan_trolley_move(sc: LiftScenario) -> TrolleyPlan:
    """Plan the model-based controller's trolley move (minimum time, CasADi + Ipopt).

    Parameters
    ----------
    sc : LiftScenario.  Uses ``sc.control`` limits, lag and ``ocp_intervals``, the
        hook mass, pulley spring/damper and the initial static balance.

    Returns
    -------
    TrolleyPlan
        ``success`` False if Ipopt did not converge (the closed loop then raises
        :class:`ControlError`).  Try more ``ocp_intervals`` or a longer drive lag.

    Notes
    -----
    minimise ``T + 1e-3 sum (u_{k+1} - u_k)^2`` over the command ``u_k`` and ``T``, with
    ``|u_k| <= 0.8 v_max`` and ``|u_k - v_k| <= 0.8 a_max tau_d`` (see
    :data:`PLAN_MARGIN`), subject to RK4 steps (3 per interval) of the reduced model,
    ``x(0) = (0, 0, phi_0, 0)`` and ``x_t(T) = x_target``, ``v_t(T) = 0`` (and, with
    ``ocp_model = "pendulum"``, ``phi(T) = phi_dot(T) = 0``).  The small smoothing
    term stops the bang-bang solution from chattering.  The NLP is built once per
    process and number of intervals, with the scenario's numbers as parameters, so
    repeated plans (a sweep) only pay for Ipopt's iterations.
    """
    c = sc.control
    s0 = initial_state(sc)
    L0 = hoist_schedule(sc)[0]
    phi0, x_target = float(s0[3]), float(s0[0])
    N = c.ocp_intervals
    Pv = [phi0, x_target, L0, sc.hook.mass, sc.crane.pulley_stiffness,
          sc.crane.pulley_damping, c.max_velocity, c.max_acceleration, c.drive_lag]
    with _OCP_LOCK:
        opti, X, U, T, P, step = _move_ocp(N, c.ocp_model)
        # Initial guess: the reduced model driven by a rate-limited proportional move,
        # which meets the path constraints (Ipopt then only has to reach the end state).
        D = abs(x_target)
        T0 = max(D / (0.6 * c.max_velocity) + c.max_velocity / c.max_acceleration
                 + 4 * c.drive_lag + math.pi * math.sqrt(L0 / G), 1.0)
        h0 = T0 / N
        du = PLAN_MARGIN * c.max_acceleration * c.drive_lag
        vl = PLAN_MARGIN * c.max_velocity
        xg = np.zeros((4, N + 1))
        xg[:, 0] = [0.0, 0.0, phi0, 0.0]
        ug = np.zeros(N)
        for k in range(N):
            u_k = float(np.clip(8.0 / T0 * (x_target - xg[0, k]), -vl, vl))
            ug[k] = float(np.clip(u_k, xg[1, k] - du, xg[1, k] + du))
            xg[:, k + 1] = np.array(step(xg[:, k], ug[k], h0, Pv)).ravel()
        opti.set_value(P, Pv)
        opti.set_initial(T, T0)
        opti.set_initial(U, ug[None, :])
        opti.set_initial(X, xg)
        try:
            sol = opti.solve_limited()
            value = sol.value
        except RuntimeError:             # Ipopt reported failure: keep its last iterate
            value = opti.debug.value
        stats = opti.stats()
        ok = bool(stats.get("success", False))
        msg = str(stats.get("return_status", ""))
        Tv = float(value(T))
        Xv = np.atleast_2d(value(X))
        Uv = np.atleast_1d(value(U)).ravel()
    times = np.linspace(0.0, Tv, N + 1)
    t_hoist = _hoist_start(sc, s0, Tv)
    log.info("model-based trolley move: T = %.3f s to x = %.4f m, hoist from %.3f s (%s)",
             Tv, x_target, t_hoist, msg)
    phi = Xv[2] if c.ocp_model == "pendulum" else np.full(N + 1, np.nan)
    return TrolleyPlan(t_move=Tv, t_hoist=t_hoist, times=times, v_command=Uv,
                       x_target=x_target, x=Xv[0], v=Xv[1], phi=phi, success=ok,
                       message=msg)


def _hoist_start(sc: LiftScenario, s0, t_move: float) -> float:
    """Earliest hoist start for which the sling is still slack when the move ends.

    Moving the trolley over the payload lets the hook swing down to hang straight
    above it: the hoist must first take up that slack, ``L0 - L_taut`` with ``L_taut``
    the hoist length at which the unstretched sling legs become taut over the resting
    payload.  The hoist may therefore start ``tau_s`` before the move ends, where its
    schedule takes ``tau_s`` to shorten the cable by the slack less
    :data:`SLACK_MARGIN`; never before t = 0.
    """
    L0, L_stop, *_ = hoist_schedule(sc)
    p, H = sc.payload, sc.crane.trolley_height
    y_top = s0[1] + p.height / 2
    L_taut = H - y_top - math.sqrt(sc.rigging.length**2 - p.attach_half_span**2)
    target = max(L_taut + SLACK_MARGIN, L_stop)
    return slack_hoist_start(lambda tau: _hoist_sym(tau, sc)[0], L0, target, t_move)


# ----------------------------------------------------------------- sensing
def angle_noise(t, c: ControlSettings):
    """Noise of the measured hoist-rope angle at time ``t`` (CasADi or numbers), rad, and
    its time derivative: ``sigma sqrt(2/K) sum_k cos(2 pi f_k t + theta_k)`` with K =
    :data:`NOISE_COMPONENTS`, f_k uniform in [0.2, noise_bandwidth] Hz and theta_k
    uniform, from ``noise_seed``; RMS ``sigma = angle_noise`` over a long record."""
    if c.angle_noise == 0.0:
        return 0.0 * t, 0.0 * t
    rng = np.random.default_rng(c.noise_seed)
    f = rng.uniform(0.2, c.noise_bandwidth, NOISE_COMPONENTS)
    th = rng.uniform(0.0, 2 * np.pi, NOISE_COMPONENTS)
    a = c.angle_noise * math.sqrt(2.0 / NOISE_COMPONENTS)
    symbolic = isinstance(t, (ca.SX, ca.MX, ca.DM))
    cos, sin = (ca.cos, ca.sin) if symbolic else (np.cos, np.sin)
    n, nd = 0.0 * t, 0.0 * t
    for fk, tk in zip(f, th):
        w = 2 * math.pi * float(fk)
        n = n + a * cos(w * t + float(tk))
        nd = nd - a * w * sin(w * t + float(tk))
    return n, nd


def _pade_delay(u, u_dot, w, T):
    """Second-order Pade delay of ``u`` by ``T``: (output, its rate, state rates).

    ``G(s) = (1 - sT/2 + (sT)^2/12) / (1 + sT/2 + (sT)^2/12) = 1 - (12/T) s / (s^2 +
    (6/T) s + 12/T^2)``: states ``w1' = w2``, ``w2' = u - 12/T^2 w1 - 6/T w2``, output
    ``u - (12/T) w2``.
    """
    w1, w2 = w[0], w[1]
    w2d = u - 12.0 / T**2 * w1 - 6.0 / T * w2
    return u - 12.0 / T * w2, u_dot - 12.0 / T * w2d, ca.vertcat(w2, w2d)


def feedback_delay_margin(gain: float, length: float, drive_lag: float,
                          damping: float = 0.0) -> dict:
    """Delay margin of the Figure 2 feedback on a linearised pendulum, s.

    Plant: a point pendulum of length ``length`` below the trolley (hanging load,
    small angles), ``x_p'' = (g/l)(x_t - x_p) - 2 zeta w0 x_p'`` with ``damping`` zeta;
    measured offset ``e = x_p - x_t`` (= L sin phi), command ``v = gain e(t - T)``,
    drive ``v_t' = (v - v_t) / drive_lag``.  Characteristic equation
    ``1 + G(s) e^{-sT} = 0`` with ``G(s) = gain s / ((s^2 + 2 zeta w0 s + w0^2)
    (drive_lag s + 1))`` (the trolley position cancels: ``E/X_t = -s(s + 2 zeta w0) /
    (s^2 + 2 zeta w0 s + w0^2)``, here with zeta = 0 in the numerator's small term
    neglected).  For each gain crossover ``|G(j w_c)| = 1`` the smallest ``T > 0`` with
    ``angle G(j w_c) - w_c T = -pi (mod 2 pi)``; the margin is the least of them.

    Returns ``{"margin_s", "crossover_rad_s", "stable_at_zero_delay", "w0_rad_s"}``.
    """
    w0 = math.sqrt(G / length)
    zeta = damping

    def G_of(w):
        s = 1j * w
        return gain * s / ((s * s + 2 * zeta * w0 * s + w0 * w0) * (drive_lag * s + 1.0))

    # closed loop at T = 0: (s^2 + 2 zeta w0 s + w0^2)(tau s + 1) + gain s = 0
    poly = np.polymul([1.0, 2 * zeta * w0, w0 * w0], [drive_lag, 1.0])
    poly = np.polyadd(poly, [gain, 0.0])
    stable = bool(np.all(np.roots(poly).real < 0))
    ws = np.logspace(-3, 3, 200000) * w0 * (1.0 + 1e-9)    # never exactly on w0
    with np.errstate(divide="ignore", invalid="ignore"):
        mag = np.abs(G_of(ws)) - 1.0
    idx = np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))
    best, wc_best = math.inf, None
    for i in idx:
        a, b = ws[i], ws[i + 1]
        for _ in range(60):                        # bisection on |G| = 1
            m = 0.5 * (a + b)
            if np.sign(abs(G_of(m)) - 1.0) == np.sign(mag[i]):
                a = m
            else:
                b = m
        wc = 0.5 * (a + b)
        ph = float(np.angle(G_of(wc)))
        T = (ph + math.pi) % (2 * math.pi) / wc
        if T < best:
            best, wc_best = T, wc
    return {"margin_s": best if stable else 0.0, "crossover_rad_s": wc_best,
            "stable_at_zero_delay": stable, "w0_rad_s": w0}


def _gate(phi, phid, phi_ok):
    """Hoist gate ``1 / (1 + (phi / phi_ok)^4)`` of the measured angle and its rate."""
    r = (phi / phi_ok) ** 4
    gate = 1.0 / (1.0 + r)
    return gate, -4.0 * phi**3 / phi_ok**4 / (1.0 + r) ** 2 * phid


# ----------------------------------------------------------------- closed loop
def closed_loop_model(sc: LiftScenario) -> Model:
    """The lift model with the controller of ``sc.control`` as extra states.

    State: :data:`liftoff.dynamics.STATE_NAMES` + :data:`CONTROL_STATE_NAMES`.  Called
    (and cached) by :func:`liftoff.model.build_model`; use that.

    Raises
    ------
    ControlError
        Model-based mode when the trolley move cannot be planned.
    """
    c = sc.control
    if c.mode not in CONTROL_MODES or not c.active:
        raise ValueError(f"closed_loop_model needs an active control mode, got {c.mode!r}")
    t = ca.SX.sym("t")
    delayed = c.sensor_delay > 0.0
    s = ca.SX.sym("s", 15 if delayed else 13)
    plant = s[:10]
    xt, vt, clock = s[10], s[11], s[12]
    phi_true, phid_true = s[3], s[7]
    # What the controllers see: the angle plus band-limited noise, then delayed.
    noise, noise_dot = angle_noise(t, c)
    phi, phid = phi_true + noise, phid_true + noise_dot
    extra = []
    if delayed:
        phi, phid, extra = _pade_delay(phi, phid, s[13:15], c.sensor_delay)
        extra = [extra]
    L, dL, ddL = _hoist_sym(clock, sc)           # schedule in hoist-clock time
    v_fb = c.gain * L * ca.sin(phi)              # Figure 2: trolley speed from the angle
    plan = None
    if c.mode == "model":
        plan = plan_trolley_move(sc)
        if not plan.success:
            raise ControlError(f"model-based control: the trolley move could not be planned "
                               f"({plan.message}); try more control.ocp_intervals")
    gate = _gate(phi, phid, c.interlock_angle) if c.mode != "feedback" else None
    (v_ref,), rate, rate_dot = mode_schedule(
        c, t, [v_fb], gate, feedforward=plan and [plan_feedforward(t, plan)],
        t_move=plan and plan.t_move, t_hoist=plan and plan.t_hoist)
    a_t = drive_accel(v_ref, vt, c)
    u = ca.vertcat(xt, vt, a_t, L, dL * rate, ddL * rate**2 + dL * rate_dot)
    sdot_p, out = rhs_sym(plant, u, sc)
    sdot = ca.vertcat(sdot_p, vt, a_t, rate, *extra)
    f = ca.Function("liftoff_rhs", [t, s], [sdot], ["t", "s"], ["s_dot"])
    jac = ca.Function("liftoff_jac", [t, s], [ca.jacobian(sdot, s)], ["t", "s"], ["J"])
    outv = ca.vertcat(*[out[n] for n in OUTPUT_NAMES])
    # common subexpressions merged: the outputs are evaluated at every sample (10 % fewer
    # instructions than the plain graph)
    outputs = ca.Function("liftoff_out", [t, s], [ca.cse(outv)], ["t", "s"], ["y"])
    s0 = list(initial_state(sc)) + [0.0, 0.0, 0.0]
    if delayed:
        # the sensor has read the initial angle for a long time: w at its steady state
        # for the constant input phi0 (w2 = 0, w1 = phi0 T^2 / 12)
        s0 += [float(s0[3]) * c.sensor_delay**2 / 12.0, 0.0]
    return Model(f, jac, outputs, {"t": t, "x": s, "ode": sdot}, tuple(s0), plan)

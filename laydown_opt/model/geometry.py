"""Closed-chain geometry of the lay-down (paper section 5.1, eq. 8 corrected).

Convention (ERRATA.md): pivot O at the origin, ``phi`` the payload angle from
vertical (clockwise positive), top end ``P = L (sin phi, cos phi)``; ``theta``
the cable angle from vertical, positive when the trolley lies to the right of
P; the trolley (cable exit point) is at ``(x, H)`` and the cable length is
``l``.  The closure equations, eq. (8) in its consistent form, are::

    L cos(phi) + l cos(theta) - H = 0
    L sin(phi) + l sin(theta) - x = 0

Two configurations share every (x, l); the physically stable one has
``theta < phi`` (Figure 14), i.e. ``sin(phi - theta) > 0``: OP is rotated
clockwise past the line OQ from the pivot to the trolley.

The ``*_sym`` functions accept CasADi SX/MX or floats and are the single
source of these relations; :func:`angles_from_config`, :func:`config_from_angles`
and :func:`chain_state` are vectorised numeric front ends built on them.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

__all__ = [
    "ReachabilityError",
    "config_from_angles_sym",
    "angles_from_config_sym",
    "angle_rates_sym",
    "angle_accelerations_sym",
    "config_from_angles",
    "angles_from_config",
    "check_reachable",
    "chain_state",
    "reachable",
]


class ReachabilityError(ValueError):
    """The closed chain O-P-trolley cannot reach the requested configuration."""


# ----------------------------------------------------------------- symbolic core
def config_from_angles_sym(phi, theta, L, H):
    """(phi, theta) -> (x, l) from eq. (8).

    ``l = (H - L cos phi) / cos theta`` and ``x = L sin phi + l sin theta``.
    """
    l = (H - L * ca.cos(phi)) / ca.cos(theta)
    x = L * ca.sin(phi) + l * ca.sin(theta)
    return x, l


def angles_from_config_sym(x, l, L, H, clip_margin=0.0):
    """(x, l) -> (phi, theta) on the stable branch theta < phi.

    ``phi = atan2(x, H) + acos((L^2 + D^2 - l^2) / (2 L D))`` with ``D = |OQ|``
    (law of cosines in the triangle O-P-trolley), then
    ``theta = atan2(x - L sin phi, H - L cos phi)``.  Outside the reachable set the
    acos argument leaves [-1, 1]; use :func:`reachable` to check.  The argument is
    clipped to ``[-1 + clip_margin, 1 - clip_margin]``.
    """
    D = ca.sqrt(x**2 + H**2)
    c = (L**2 + D**2 - l**2) / (2 * L * D)
    # Clip rounding overshoot: a fully stretched chain (D = L + l) must give acos(1) = 0,
    # not NaN; :func:`reachable` accepts the same 1e-12 tolerance.
    # The optimiser passes clip_margin > 0 so that an (infeasible) iterate beyond the
    # reachable set stays a finite, non-singular configuration (sin(phi - theta) != 0).
    c = ca.fmin(ca.fmax(c, -1.0 + clip_margin), 1.0 - clip_margin)
    phi = ca.atan2(x, H) + ca.acos(c)
    theta = ca.atan2(x - L * ca.sin(phi), H - L * ca.cos(phi))
    return phi, theta


def angle_rates_sym(phi, theta, l, x_dot, l_dot, L):
    """Closed-chain rates from the first time derivative of eq. (8).

    Solves ``A [phi_dot, theta_dot] = [x_dot - l_dot sin theta, -l_dot cos theta]`` with
    ``A = [[L cos phi, l cos theta], [-L sin phi, -l sin theta]]``,
    ``det A = L l sin(phi - theta)`` (non-zero on the stable branch).
    """
    s = ca.sin(phi - theta)
    r1 = x_dot - l_dot * ca.sin(theta)
    r2 = -l_dot * ca.cos(theta)
    phi_dot = (-l * ca.sin(theta) * r1 - l * ca.cos(theta) * r2) / (L * l * s)
    theta_dot = (L * ca.cos(phi) * r2 + L * ca.sin(phi) * r1) / (L * l * s)
    return phi_dot, theta_dot


def angle_accelerations_sym(phi, theta, phi_dot, theta_dot, l, l_dot, x_ddot, l_ddot, L):
    """Closed-chain accelerations from the second time derivative of eq. (8)::

        L cos(phi) phi_dd + l cos(theta) theta_dd
            = x_dd + L sin(phi) phi_d^2 - l_dd sin(theta) - 2 l_d cos(theta) theta_d
              + l sin(theta) theta_d^2
        -L sin(phi) phi_dd - l sin(theta) theta_dd
            = L cos(phi) phi_d^2 - l_dd cos(theta) + 2 l_d sin(theta) theta_d
              + l cos(theta) theta_d^2
    """
    s = ca.sin(phi - theta)
    r1 = (x_ddot + L * ca.sin(phi) * phi_dot**2 - l_ddot * ca.sin(theta)
          - 2 * l_dot * ca.cos(theta) * theta_dot + l * ca.sin(theta) * theta_dot**2)
    r2 = (L * ca.cos(phi) * phi_dot**2 - l_ddot * ca.cos(theta)
          + 2 * l_dot * ca.sin(theta) * theta_dot + l * ca.cos(theta) * theta_dot**2)
    phi_ddot = (-l * ca.sin(theta) * r1 - l * ca.cos(theta) * r2) / (L * l * s)
    theta_ddot = (L * ca.cos(phi) * r2 + L * ca.sin(phi) * r1) / (L * l * s)
    return phi_ddot, theta_ddot


# ----------------------------------------------------------------- numeric front ends
@lru_cache(maxsize=None)
def _chain_function() -> ca.Function:
    names = ["x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot", "L", "H"]
    x, xd, xdd, l, ld, ldd, L, H = (ca.SX.sym(n) for n in names)
    phi, theta = angles_from_config_sym(x, l, L, H)
    phid, thetad = angle_rates_sym(phi, theta, l, xd, ld, L)
    phidd, thetadd = angle_accelerations_sym(phi, theta, phid, thetad, l, ld, xdd, ldd, L)
    return ca.Function("chain", [x, xd, xdd, l, ld, ldd, L, H],
                       [phi, theta, phid, thetad, phidd, thetadd], names,
                       ["phi", "theta", "phi_dot", "theta_dot", "phi_ddot", "theta_ddot"])


@lru_cache(maxsize=None)
def _forward_function() -> ca.Function:
    phi, theta, L, H = (ca.SX.sym(n) for n in ("phi", "theta", "L", "H"))
    return ca.Function("forward", [phi, theta, L, H],
                       list(config_from_angles_sym(phi, theta, L, H)))


@lru_cache(maxsize=64)
def _mapped(f: ca.Function, n: int) -> ca.Function:
    return f.map(n)


NUMPY_MIN_SAMPLES = 256
"""From this many points on, :func:`call_vectorised` runs the function's own instruction
list as numpy code (:mod:`crane_core.vector_eval`: the same operations on all points at
once) instead of CasADi's mapped virtual machine, which costs a few us per point plus the
conversion of its results; below it, the map is cheaper."""


@lru_cache(maxsize=64)
def _numpy_version(f: ca.Function):
    from crane_core.vector_eval import Unsupported, VectorisedFunction

    try:
        return VectorisedFunction(f)
    except Unsupported:
        return None


def call_vectorised(f: ca.Function, rows: list, params: tuple = ()) -> list[np.ndarray]:
    """Evaluate a scalar CasADi function on (1, n) rows; ``params`` are broadcast scalars.

    Large arrays (:data:`NUMPY_MIN_SAMPLES` and more) are evaluated by the numpy
    translation of the function's instructions, small ones by an explicit ``Function.map``
    (about ten times faster than CasADi's implicit broadcasting); returns flat arrays.
    """
    n = rows[0].shape[1] if rows else 1
    if n == 0:
        return [np.zeros(0) for _ in range(f.n_out())]
    vf = _numpy_version(f) if n >= NUMPY_MIN_SAMPLES else None
    if vf is not None:
        args = [np.asarray(r, float).reshape(1, n) for r in rows]
        args += [np.broadcast_to(np.asarray(p, float).reshape(1, 1), (1, n)) for p in params]
        return list(vf(*args).T)      # one contiguous row per output, no copies
    out = _mapped(f, n)(*rows, *params)
    if f.n_out() == 1:
        out = [out]
    return [np.asarray(o).ravel() for o in out]


def _row(*arrays):
    arrs = np.broadcast_arrays(*[np.asarray(a, dtype=float) for a in arrays])
    shape = arrs[0].shape
    return shape, [a.reshape(1, -1) for a in arrs]


def reachable(x, l, L, H, tol=1e-12):
    """Boolean array: can the chain (pivot, payload L, cable l) reach a trolley at (x, H)?

    Requires the triangle inequality ``|L - l| <= D <= L + l`` with ``D = sqrt(x^2 + H^2)``,
    ``l > 0``, and a trolley above the top end (``theta`` in (-90, 90) deg).
    """
    x, l = np.asarray(x, float), np.asarray(l, float)
    D = np.hypot(x, H)
    with np.errstate(invalid="ignore"):
        c = (L**2 + D**2 - l**2) / (2 * L * D)
        ok = (l > 0) & (c <= 1 + tol) & (c >= -1 - tol)
        phi = np.arctan2(x, H) + np.arccos(np.clip(c, -1, 1))
        ok &= H - L * np.cos(phi) > 0
    return ok & np.isfinite(x) & np.isfinite(l)


def check_reachable(x, l, L, H) -> None:
    """Raise :class:`ReachabilityError` naming the first sample of (x, l) the chain cannot
    reach (numpy only; the same test as :func:`reachable`)."""
    ok = reachable(x, l, L, H)
    if not np.all(ok):
        xb = np.broadcast_to(np.asarray(x, float), np.shape(ok))
        lb = np.broadcast_to(np.asarray(l, float), np.shape(ok))
        i = np.flatnonzero(~np.ravel(ok))[0]
        xi, li = np.ravel(xb)[i], np.ravel(lb)[i]
        raise ReachabilityError(
            f"configuration x = {xi:.6g} m, l = {li:.6g} m is not reachable by the chain "
            f"(L = {L:g} m, H = {H:g} m): need |L - l| <= sqrt(x^2 + H^2) <= L + l, l > 0 "
            f"and the trolley above the payload top (sample {i})")


def angles_from_config(x, l, L, H):
    """Numeric (x, l) -> (phi, theta), rad, on the stable branch; raises if unreachable.

    Raises
    ------
    ReachabilityError
        Naming the first unreachable sample and the triangle inequality it breaks.
    """
    check_reachable(x, l, L, H)
    shape, (xr, lr) = _row(x, l)
    z = np.zeros_like(xr)
    out = call_vectorised(_chain_function(), [xr, z, z, lr, z, z], (L, H))
    return tuple(o.reshape(shape) for o in out[:2])


def config_from_angles(phi, theta, L, H):
    """Numeric (phi, theta) -> (x, l), m.  Raises for theta >= phi or |theta| >= 90 deg."""
    phi, theta = np.asarray(phi, float), np.asarray(theta, float)
    bad = ~((theta < phi) & (np.abs(theta) < np.pi / 2) & (H - L * np.cos(phi) > 0))
    if np.any(bad):
        i = np.flatnonzero(np.ravel(np.broadcast_to(bad, np.broadcast(phi, theta).shape)))[0]
        p = np.ravel(np.broadcast_to(phi, bad.shape))[i]
        t = np.ravel(np.broadcast_to(theta, bad.shape))[i]
        raise ReachabilityError(
            f"(phi, theta) = ({np.degrees(p):.4g}, {np.degrees(t):.4g}) deg is not a stable, "
            "reachable configuration: need -90 < theta < phi deg and the trolley above P")
    shape, (pr, tr) = _row(phi, theta)
    x, l = call_vectorised(_forward_function(), [pr, tr], (L, H))
    return x.reshape(shape), l.reshape(shape)


def chain_state(x, x_dot, x_ddot, l, l_dot, l_ddot, L, H) -> dict[str, np.ndarray]:
    """phi, theta and their first two derivatives from trolley and hoist motion (vectorised).

    Returns a dict with keys ``phi, theta, phi_dot, theta_dot, phi_ddot, theta_ddot``
    (rad, rad/s, rad/s^2).  Raises :class:`ReachabilityError` for an unreachable sample.
    """
    angles_from_config(x, l, L, H)  # reachability check with a clear message
    shape, rows = _row(x, x_dot, x_ddot, l, l_dot, l_ddot)
    out = call_vectorised(_chain_function(), rows, (L, H))
    keys = ["phi", "theta", "phi_dot", "theta_dot", "phi_ddot", "theta_ddot"]
    return {k: v.reshape(shape) for k, v in zip(keys, out)}

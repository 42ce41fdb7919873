"""Allowable configurations of the lay-down (paper sections 5.4-5.7, eqs. 18-22 corrected).

Contents: the static closed forms (:func:`theta_c`, :func:`theta_mu1`, :func:`theta_mu2`,
:func:`static_interval`); the same static region computed numerically from the dynamics
(:func:`static_margins`, :func:`static_allowable`, :func:`static_interval_numeric`); the
dynamic envelope of Figure 17, exact worst case over the motor limit box
(:func:`worst_case_margins`, :func:`dynamic_interval`); and the envelope table written by
``laydown-opt envelope`` (:func:`envelope_table`, :class:`EnvelopeTable`).  Raw physics
throughout: the task's safety margins are applied by the planner, not here.

Closed forms for a payload whose centre of mass sits at ``d = rho L`` from the
pivot (``rho = 1/2`` in the paper).  At rest (eq. 17 corrected, ERRATA)::

    T   / (m g) = rho sin phi / sin(phi - theta)
    F_i / (m g) = -rho sin phi sin theta / sin(phi - theta)
    F_j / (m g) = ((1 - rho) sin phi cos theta - cos phi sin theta) / sin(phi - theta)

so on the stable branch (``sin(phi - theta) > 0``, ``|theta| < 90 deg``):

* pivot contact ``F_j >= 0``  <=>  ``tan theta <= (1 - rho) tan phi``            (19)
* no slip for ``theta >= 0``  <=>
  ``tan theta <= mu (1 - rho) sin phi / (rho sin phi + mu cos phi)``              (21)
* no slip for ``theta < 0`` binds only when ``tan phi > mu / rho`` (``> 2 mu``):
  ``tan theta >= -mu (1 - rho) sin phi / (rho sin phi - mu cos phi)``            (21)

With ``rho = 1/2`` these are the paper's theta_c, theta_mu2 and theta_mu1.  The
allowable interval is ``theta_min <= theta <= theta_max`` with
``theta_max = theta_mu2`` (always below theta_c: the pivot slips before it lifts)
and ``theta_min = theta_mu1`` where it exists, else ``-pi/2`` (unbounded).

These closed forms are the deliberate second form of the physics: the tests
hold them against :func:`laydown_opt.model.dynamics.static_forces` on dense grids.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from laydown_opt.config import G, LaydownTask, Limits, Payload
from laydown_opt.model.dynamics import motor_forces_sym, static_forces
from laydown_opt.model.geometry import config_from_angles_sym

log = logging.getLogger(__name__)

__all__ = ["theta_c", "theta_mu1", "theta_mu2", "static_interval"]


def theta_c(phi, rho=0.5):
    """Cable angle at which the pivot lifts off at rest, rad (eq. 19): atan((1 - rho) tan phi)."""
    phi = np.asarray(phi, float)
    return np.arctan2((1.0 - rho) * np.sin(phi), np.cos(phi))


def theta_mu2(phi, mu, rho=0.5):
    """Upper no-slip cable angle at rest, rad (eq. 21, second form)."""
    phi = np.asarray(phi, float)
    return np.arctan2(mu * (1.0 - rho) * np.sin(phi), rho * np.sin(phi) + mu * np.cos(phi))


def theta_mu1(phi, mu, rho=0.5):
    """Lower no-slip cable angle at rest, rad (eq. 21, first form).

    Exists only where ``tan phi > mu / rho`` (``tan phi > 2 mu`` for a uniform payload);
    elsewhere no negative cable angle makes the pivot slip and the value is NaN.
    """
    phi = np.asarray(phi, float)
    den = rho * np.sin(phi) - mu * np.cos(phi)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = -np.arctan(mu * (1.0 - rho) * np.sin(phi) / den)
    return np.where(den > 0, out, np.nan)


def static_interval(phi, mu, rho=0.5):
    """Allowable static cable-angle interval ``(theta_min, theta_max)``, rad.

    ``theta_min`` is ``-pi/2`` where the no-slip condition sets no lower bound.
    """
    lo = theta_mu1(phi, mu, rho)
    return np.where(np.isnan(lo), -np.pi / 2, lo), theta_mu2(phi, mu, rho)


# =====================================================================================
# Numeric static region, dynamic envelope (Figure 17) and the envelope table
# =====================================================================================
__all__ += ["CONSTRAINTS", "ENVELOPE_COLUMNS", "static_margins", "static_allowable",
            "worst_case_coefficients", "worst_case_margins", "dynamic_allowable",
            "allowable_bounds", "static_interval_numeric", "dynamic_interval",
            "EnvelopeTable", "envelope_table"]

CONSTRAINTS = ("tension", "pivot", "slip_plus", "slip_minus")
"""Raw force constraints, each ``g >= 0`` in units of ``m g`` (eqs. 14-16):
``T``, ``F_j``, ``mu F_j - F_i`` (binds when F_i > 0, i.e. at rest for theta < 0) and
``mu F_j + F_i`` (binds when F_i < 0, at rest for theta > 0): the two halves of
``|F_i| <= mu F_j``, which with ``F_j >= 0`` is the whole of eq. 14."""

ENVELOPE_COLUMNS = ["phi_deg", "theta_c_deg", "theta_mu1_deg", "theta_mu2_deg", "theta_min_deg",
                    "theta_max_deg", "theta_min_dynamic_deg", "theta_max_dynamic_deg"]
"""Column names of ``envelope.csv`` (issue 2 contract)."""

THETA_FLOOR = math.radians(-89.99)
"""Lowest cable angle scanned, rad.  At theta = -90 deg the trolley is at x = -infinity; a
region still allowable at this angle is reported as unbounded (theta_min = -90 deg)."""


def _margins_from_forces(T, F_i, F_j, mu, mg):
    T, F_i, F_j = (np.asarray(a, float) / mg for a in (T, F_i, F_j))
    return {"tension": T, "pivot": F_j, "slip_plus": mu * F_j - F_i,
            "slip_minus": mu * F_j + F_i}


def _check_angles(phi, theta):
    phi, theta = np.broadcast_arrays(np.asarray(phi, float), np.asarray(theta, float))
    if np.any(~np.isfinite(phi)) or np.any(~np.isfinite(theta)):
        raise ValueError("phi and theta must be finite")
    return phi, theta


def _stable(phi, theta):
    """Stable branch (Figure 14) with the trolley at finite distance: -90 < theta < phi deg."""
    return (theta < phi) & (theta > -np.pi / 2)


def static_margins(payload: Payload, phi, theta) -> dict[str, np.ndarray]:
    """Margins of the raw force constraints at rest, from :func:`dynamics.static_forces`.

    This is the numeric counterpart of the closed forms above (the same region, computed
    from eqs. 11-13 with ``phi_dot = phi_ddot = 0`` instead of eqs. 18-22).

    Parameters
    ----------
    payload : Payload
    phi, theta : array_like, rad, broadcastable.  Payload and cable angles from vertical;
        only the stable branch ``-pi/2 < theta < phi`` is meaningful.

    Returns
    -------
    dict with keys :data:`CONSTRAINTS` (each ``>= 0`` when satisfied, units of ``m g``) and
    ``"min"``, their minimum.  Off the stable branch ``"min"`` is ``-inf``.
    """
    phi, theta = _check_angles(phi, theta)
    ok = _stable(phi, theta)
    safe_theta = np.where(ok, theta, phi - 0.5)  # any stable value; masked below
    f = static_forces(payload, phi, safe_theta)
    out = _margins_from_forces(f["T"], f["F_i"], f["F_j"], payload.mu_static,
                               payload.mass * G)
    out["min"] = np.where(ok, np.minimum.reduce([out[k] for k in CONSTRAINTS]), -np.inf)
    return out


def static_allowable(payload: Payload, phi, theta) -> np.ndarray:
    """Boolean map of statically allowable configurations (eqs. 14-16 at rest, numeric)."""
    return static_margins(payload, phi, theta)["min"] >= 0.0


# ----------------------------------------------------------------- dynamic envelope
@lru_cache(maxsize=None)
def _coefficient_function() -> ca.Function:
    """CasADi map (phi, theta; payload, H, mu) -> 24 coefficients of the constraint margins.

    The forces come from :func:`dynamics.motor_forces_sym` (the one copy of eqs. 8-13) with
    the motor state ``x, l`` of the configuration and symbolic velocities/accelerations;
    only derivatives are taken here.
    """
    phi, theta, m, L, d, I, H, mu = (ca.SX.sym(n) for n in
                                     ("phi", "theta", "m", "L", "d", "I", "H", "mu"))
    v = ca.SX.sym("v", 2)  # x_dot, l_dot
    a = ca.SX.sym("a", 2)  # x_ddot, l_ddot
    x, l = config_from_angles_sym(phi, theta, L, H)
    out = motor_forces_sym(x, v[0], a[0], l, v[1], a[1], m, L, d, I, H)
    T, F_i, F_j = out[5], out[6], out[7]
    mg = m * G
    g = ca.vertcat(T, F_j, mu * F_j - F_i, mu * F_j + F_i) / mg
    zero = ca.DM.zeros(4)
    rows = []
    for k in range(4):
        hess = ca.hessian(g[k], v)[0]
        jac = ca.jacobian(g[k], a)
        rows += [g[k], jac[0], jac[1], 0.5 * hess[0, 0], 0.5 * hess[0, 1], 0.5 * hess[1, 1]]
    coeffs = ca.substitute(ca.vertcat(*rows), ca.vertcat(v, a), zero)
    return ca.Function("envelope_coefficients", [phi, theta, m, L, d, I, H, mu], [coeffs])


def worst_case_coefficients(payload: Payload, trolley_height: float, phi, theta
                            ) -> dict[str, np.ndarray]:
    """Exact polynomial form of each constraint margin in the motor rates.

    For a fixed configuration (phi, theta) the closed chain (eq. 8 differentiated twice)
    makes ``phi_ddot`` affine in the motor accelerations ``a = (x_ddot, l_ddot)`` and a
    homogeneous quadratic in the motor velocities ``v = (x_dot, l_dot)``; T, F_i and F_j
    (eqs. 11-13) are affine in ``phi_ddot`` and ``phi_dot^2``.  Every margin in
    :data:`CONSTRAINTS` is therefore exactly ::

        g(v, a) = g0 + j_x x_ddot + j_l l_ddot + q_xx x_dot^2 + 2 q_xl x_dot l_dot + q_ll l_dot^2

    Returns a dict ``constraint -> array (..., 6)`` of ``(g0, j_x, j_l, q_xx, q_xl, q_ll)``
    in units of ``m g`` per (m/s^2) or (m/s)^2.  The coefficients are derivatives of the
    CasADi expressions in :mod:`.dynamics` at zero rates.
    """
    phi, theta = _check_angles(phi, theta)
    shape = phi.shape
    ok = _stable(phi, theta)
    th = np.where(ok, theta, phi - 0.5)
    p = payload
    res = np.asarray(_coefficient_function()(phi.reshape(1, -1), th.reshape(1, -1), p.mass,
                                             p.length, p.com_distance, p.inertia_about_pivot,
                                             float(trolley_height), p.mu_static))
    res = res.T.reshape(shape + (4, 6))
    res = np.where(ok[..., None, None], res, np.nan)
    return {k: res[..., i, :] for i, k in enumerate(CONSTRAINTS)}


def _min_quadratic_on_box(qxx, qxl, qll, vx, vl):
    """Minimum of ``qxx u^2 + 2 qxl u w + qll w^2`` over ``|u| <= vx, |w| <= vl`` (exact).

    A quadratic form on a rectangle takes its minimum at the centre (value 0), at a corner,
    or at the stationary point of an edge; the form is even, so two corners and two edges
    cover all of them.
    """
    cands = [np.zeros_like(qxx),
             qxx * vx**2 + 2 * qxl * vx * vl + qll * vl**2,
             qxx * vx**2 - 2 * qxl * vx * vl + qll * vl**2]
    with np.errstate(divide="ignore", invalid="ignore"):
        w = -qxl * vx / qll  # edge u = vx, stationary in w
        cands.append(np.where((qll > 0) & (np.abs(w) <= vl),
                              qxx * vx**2 - qxl**2 * vx**2 / qll, np.inf))
        u = -qxl * vl / qxx  # edge w = vl, stationary in u
        cands.append(np.where((qxx > 0) & (np.abs(u) <= vx),
                              qll * vl**2 - qxl**2 * vl**2 / qxx, np.inf))
    return np.minimum.reduce(cands)


def worst_case_margins(payload: Payload, trolley_height: float, limits: Limits, phi, theta
                       ) -> dict[str, np.ndarray]:
    """Worst-case margin of each raw force constraint over the motor limit box.

    Definition (the dynamic envelope, Figure 17).  A configuration (phi, theta) is
    *dynamically allowable* when the raw force constraints (eqs. 14-16: ``T >= 0``,
    ``F_j >= 0``, ``|F_i| <= mu F_j``) hold for **every** motor state passing through it
    with velocities and accelerations inside the limit box::

        |x_dot| <= limits.trolley.max_velocity,  |x_ddot| <= limits.trolley.max_acceleration,
        |l_dot| <= limits.hoist.max_velocity,    |l_ddot| <= limits.hoist.max_acceleration

    (jerk does not enter the forces).  The four bounds are treated as independent: any
    combination in the box can occur in some admissible motion at that instant.

    How it is computed (exact, no sampling).  With the coefficients of
    :func:`worst_case_coefficients`, ``g = g0 + j . a + v^T Q v``; velocities and
    accelerations are independent, so

    * the acceleration part is linear on a box: its minimum is at a corner,
      ``-|j_x| a_x,max - |j_l| a_l,max``;
    * the velocity part is a quadratic form on a rectangle: its minimum is at the centre,
      a corner, or an edge stationary point (:func:`_min_quadratic_on_box`).

    The worst case is taken separately for each constraint (a configuration must satisfy
    all of them for all rates), including each half of the slip condition.  Raw physics:
    the task's margins are not applied, and the side-pull limit is not part of it.

    Returns
    -------
    dict with keys :data:`CONSTRAINTS` and ``"min"`` (units of ``m g``; ``-inf`` off the
    stable branch).  ``"min" >= 0`` is the dynamic envelope; it is never larger than the
    static margin (zero rates lie in the box).
    """
    coef = worst_case_coefficients(payload, trolley_height, phi, theta)
    tr, ho = limits.trolley, limits.hoist
    out = {}
    for k, c in coef.items():
        with np.errstate(invalid="ignore", over="ignore"):
            acc = (-np.abs(c[..., 1]) * tr.max_acceleration
                   - np.abs(c[..., 2]) * ho.max_acceleration)
            vel = _min_quadratic_on_box(c[..., 3], c[..., 4], c[..., 5], tr.max_velocity,
                                        ho.max_velocity)
            out[k] = c[..., 0] + acc + vel
    m = np.minimum.reduce([out[k] for k in CONSTRAINTS])
    out["min"] = np.where(np.isnan(m), -np.inf, m)
    return out


def dynamic_allowable(payload: Payload, trolley_height: float, limits: Limits, phi, theta
                      ) -> np.ndarray:
    """Boolean map of dynamically allowable configurations (see :func:`worst_case_margins`)."""
    return worst_case_margins(payload, trolley_height, limits, phi, theta)["min"] >= 0.0


# ----------------------------------------------------------------- interval search
def allowable_bounds(margin, phi, n_scan: int = 241, tol: float = 1e-9,
                     what: str = "allowable set"):
    """Lowest and highest allowable cable angle at each payload angle, rad.

    ``margin(phi, theta) -> array`` (``>= 0`` allowable) is scanned on ``n_scan`` points of
    ``[THETA_FLOOR, phi)`` per row, then each boundary is refined by vectorised bisection
    to ``tol`` rad.  Returns ``(theta_min, theta_max, contiguous)``: NaN where nothing is
    allowable, ``-pi/2`` where the lowest scanned angle is allowable (unbounded below), and
    ``contiguous`` False where the scan found more than one allowable run (the bounds then
    enclose a gap; a warning naming ``what``, the set being bounded, is logged).
    """
    phi = np.atleast_1d(np.asarray(phi, float))
    top = np.nextafter(phi, -np.inf) - 1e-9  # just below theta = phi
    s = np.linspace(0.0, 1.0, n_scan)
    grid = THETA_FLOOR + (top - THETA_FLOOR)[:, None] * s[None, :]
    ok = margin(np.broadcast_to(phi[:, None], grid.shape), grid) >= 0.0
    any_ok = ok.any(axis=1)
    i_lo = np.argmax(ok, axis=1)
    i_hi = n_scan - 1 - np.argmax(ok[:, ::-1], axis=1)
    runs = np.sum(np.diff(ok.astype(int), axis=1) == 1, axis=1) + ok[:, 0]
    contiguous = runs <= 1
    rows = np.arange(len(phi))

    def bisect(good, bad):
        good, bad = good.copy(), bad.copy()
        for _ in range(80):
            if np.all(np.abs(good - bad) <= tol):
                break
            mid = 0.5 * (good + bad)
            m_ok = margin(phi, mid) >= 0.0
            good = np.where(m_ok, mid, good)
            bad = np.where(m_ok, bad, mid)
        return good

    lo_good = grid[rows, i_lo]
    lo_bad = grid[rows, np.maximum(i_lo - 1, 0)]
    theta_min = np.where(i_lo == 0, -np.pi / 2, bisect(lo_good, lo_bad))
    hi_good = grid[rows, i_hi]
    hi_bad = grid[rows, np.minimum(i_hi + 1, n_scan - 1)]
    theta_max = np.where(i_hi == n_scan - 1, hi_good, bisect(hi_good, hi_bad))
    theta_min = np.where(any_ok, theta_min, np.nan)
    theta_max = np.where(any_ok, theta_max, np.nan)
    if np.any(~contiguous & any_ok):
        bad = np.degrees(phi[~contiguous & any_ok])
        log.warning("%s is not one interval at phi = %s deg; the bounds enclose a gap "
                    "(not every cable angle between them is allowable)", what,
                    np.array2string(bad, precision=1))
    return theta_min, theta_max, contiguous | ~any_ok


def static_interval_numeric(payload: Payload, phi, **kw):
    """Static allowable interval from the numeric force balance (:func:`static_margins`).

    Same return convention as :func:`allowable_bounds`; equals :func:`static_interval` to
    within ``tol`` (the tests hold the two together).
    """
    return allowable_bounds(lambda p, t: static_margins(payload, p, t)["min"], phi, **kw)


def dynamic_interval(payload: Payload, trolley_height: float, limits: Limits, phi, **kw):
    """Dynamically allowable interval (Figure 17) at each phi, rad; see :func:`allowable_bounds`."""
    return allowable_bounds(
        lambda p, t: worst_case_margins(payload, trolley_height, limits, p, t)["min"], phi, **kw)


# ----------------------------------------------------------------- the table
@dataclass
class EnvelopeTable:
    """Allowable-configuration envelope of a task, one row per payload angle.

    Attributes (arrays of shape (n,), rad)
    ----------
    phi : payload angle from vertical.
    theta_c : pivot lift-off angle at rest (eq. 19).
    theta_mu1 : lower no-slip angle at rest (eq. 21); NaN where ``tan phi <= mu / rho``
        (``2 mu`` for a uniform payload): there no cable angle slips the pivot to the left.
    theta_mu2 : upper no-slip angle at rest (eq. 21).
    theta_min, theta_max : static allowable interval; ``theta_min = -pi/2`` when unbounded.
    theta_min_dynamic, theta_max_dynamic : dynamic envelope (:func:`worst_case_margins`);
        NaN where no cable angle is allowable for every rate in the limit box.
    side_pull : float, rad.  Side-pull band ``|theta| <= side_pull`` (drawn, not applied).
    dynamic_contiguous : (n,) bool.  False where the dynamic set is not one interval.
    task : the LaydownTask.

    For a payload with uncertainty ranges each bound is the worst case over the corner
    scenarios (``Payload.scenarios``): the tightest theta_c, theta_mu2, theta_max and
    theta_max_dynamic, the highest theta_mu1, theta_min and theta_min_dynamic.
    """

    phi: np.ndarray
    theta_c: np.ndarray
    theta_mu1: np.ndarray
    theta_mu2: np.ndarray
    theta_min: np.ndarray
    theta_max: np.ndarray
    theta_min_dynamic: np.ndarray
    theta_max_dynamic: np.ndarray
    side_pull: float
    task: LaydownTask | None = None
    dynamic_contiguous: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))

    def table(self) -> np.ndarray:
        """(n, 8) array in degrees, in the order of :data:`ENVELOPE_COLUMNS`."""
        return np.degrees(np.column_stack([
            self.phi, self.theta_c, self.theta_mu1, self.theta_mu2, self.theta_min,
            self.theta_max, self.theta_min_dynamic, self.theta_max_dynamic]))

    def to_dict(self) -> dict[str, np.ndarray]:
        """Columns by CSV name (degrees)."""
        return {k: self.table()[:, i] for i, k in enumerate(ENVELOPE_COLUMNS)}

    def csv_text(self) -> str:
        """CSV text: header line, then one row per phi; NaN (non-existent) as an empty cell."""
        lines = [",".join(ENVELOPE_COLUMNS)]
        for row in self.table():
            lines.append(",".join("" if np.isnan(v) else f"{v:.6f}" for v in row))
        return "\n".join(lines) + "\n"

    def to_csv(self, path: str | Path) -> Path:
        """Write ``envelope.csv`` atomically; returns the path."""
        from crane_core.io import atomic_write_text

        path = Path(path)
        atomic_write_text(path, self.csv_text())
        return path

    def narrowing_phi(self, tol: float = math.radians(0.01)) -> float:
        """First phi (rad) where the static band acquires a lower bound (NaN if never)."""
        bounded = self.theta_min > -np.pi / 2 + tol
        return float(self.phi[np.argmax(bounded)]) if bounded.any() else float("nan")

    def summary(self) -> str:
        """A few lines for the CLI: where the band narrows, width at the last phi, dynamics."""
        d = np.degrees
        lines = []
        p0 = self.narrowing_phi()
        if np.isnan(p0):
            lines.append("static band is unbounded below over the whole range "
                         "(tan phi <= mu / rho everywhere)")
        else:
            lines.append(f"static band acquires a lower bound (theta_mu1) at phi = {d(p0):.1f} "
                         "deg (tan phi > mu / rho)")
        last = len(self.phi) - 1
        lines.append(
            f"at phi = {d(self.phi[last]):.1f} deg: static {d(self.theta_min[last]):+.2f} .. "
            f"{d(self.theta_max[last]):+.2f} deg (width "
            f"{d(self.theta_max[last] - self.theta_min[last]):.2f} deg); dynamic "
            f"{_fmt(self.theta_min_dynamic[last])} .. {_fmt(self.theta_max_dynamic[last])} deg")
        empty = np.isnan(self.theta_max_dynamic)
        if empty.any():
            lines.append(f"no dynamically allowable cable angle at {int(empty.sum())} of "
                         f"{len(self.phi)} rows (phi = {d(self.phi[empty].min()):.1f} .. "
                         f"{d(self.phi[empty].max()):.1f} deg)")
        if (~empty).any():
            shrink = np.where(empty, -np.inf, self.theta_max - self.theta_max_dynamic)
            k = int(np.argmax(shrink))
            lines.append(f"dynamic theta_max lies up to {d(shrink[k]):.2f} deg below the static "
                         f"one (at phi = {d(self.phi[k]):.1f} deg: {d(self.theta_max[k]):+.2f} "
                         f"-> {d(self.theta_max_dynamic[k]):+.2f} deg)")
        sp = d(self.side_pull)
        for name, hi in (("static", self.theta_max), ("dynamic", self.theta_max_dynamic)):
            tight = ~(hi >= self.side_pull)  # NaN (empty) counts as tighter
            if tight.any():
                lines.append(f"{name} theta_max is below the side-pull limit {sp:g} deg for phi"
                             f" <= {d(self.phi[tight].max()):.1f} deg (force constraints, "
                             "not side pull, limit the cable angle there)")
            else:
                lines.append(f"{name} theta_max is above the side-pull limit {sp:g} deg "
                             "everywhere")
        return "\n".join(lines)


def _fmt(v):
    return "n/a" if np.isnan(v) else f"{np.degrees(v):+.2f}"


def envelope_table(task: LaydownTask, step_deg: float = 0.5, n_scan: int = 241
                   ) -> EnvelopeTable:
    """The envelope table of a task: one row per ``step_deg`` of phi, phi_start..phi_end.

    Closed forms (eqs. 19-22 generalised to ``com_distance = rho L``) give theta_c,
    theta_mu1, theta_mu2 and the static interval; the dynamic interval comes from
    :func:`dynamic_interval` with the task's trolley and hoist velocity and acceleration
    limits.  Raw physics: no margins.  Rows run from ``phi_start`` in steps of
    ``step_deg`` and the last row is ``phi_end`` (included when it lies on the step grid to
    within 1e-9 deg; otherwise the last step below it).
    """
    if not (math.isfinite(step_deg) and step_deg > 0):
        raise ValueError(f"step_deg = {step_deg!r} must be a positive number")
    p0, p1 = math.degrees(task.laydown.phi_start), math.degrees(task.laydown.phi_end)
    n = int(math.floor((p1 - p0) / step_deg + 1e-9)) + 1
    phi = np.radians(p0 + step_deg * np.arange(n))
    H = task.crane.trolley_height
    cols = {k: [] for k in ("c", "mu1", "mu2", "lo", "hi", "dlo", "dhi", "cont")}
    for p in task.payload.scenarios():
        rho, mu = p.rho, p.mu_static
        cols["c"].append(theta_c(phi, rho))
        cols["mu1"].append(theta_mu1(phi, mu, rho))
        cols["mu2"].append(theta_mu2(phi, mu, rho))
        lo, hi = static_interval(phi, mu, rho)
        cols["lo"].append(lo)
        cols["hi"].append(hi)
        dlo, dhi, cont = dynamic_interval(p, H, task.limits, phi, n_scan=n_scan)
        cols["dlo"].append(dlo)
        cols["dhi"].append(dhi)
        cols["cont"].append(cont)
    a = {k: np.array(v) for k, v in cols.items()}
    with np.errstate(invalid="ignore"):
        dlo = np.max(a["dlo"], axis=0)  # NaN in any scenario -> NaN
        dhi = np.min(a["dhi"], axis=0)
        empty = np.isnan(dlo) | np.isnan(dhi) | (dlo > dhi)
    mu1 = a["mu1"]
    mu1_worst = np.where(np.all(np.isnan(mu1), axis=0), np.nan,
                         np.nanmax(np.where(np.isnan(mu1), -np.inf, mu1), axis=0))
    return EnvelopeTable(
        phi=phi, theta_c=a["c"].min(axis=0), theta_mu1=mu1_worst,
        theta_mu2=a["mu2"].min(axis=0), theta_min=a["lo"].max(axis=0),
        theta_max=a["hi"].min(axis=0),
        theta_min_dynamic=np.where(empty, np.nan, dlo),
        theta_max_dynamic=np.where(empty, np.nan, dhi),
        side_pull=task.limits.side_pull, task=task,
        dynamic_contiguous=np.all(a["cont"], axis=0))

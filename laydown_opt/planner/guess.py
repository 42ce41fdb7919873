"""Before the NLP: the static pre-check (an immediate, named infeasibility), the ruckig
kinematic lower bound, and the force-aware initial guess."""


from __future__ import annotations

import logging
import math

import numpy as np

from laydown_opt.config import LaydownTask, Payload
from laydown_opt.model.constraints import FAMILIES, MARGIN_UNITS, constraint_margins
from laydown_opt.model.dynamics import evaluate

log = logging.getLogger(__name__)


# ============================================================ static pre-check & guess
def _static_margins_grid(task: LaydownTask, phi, theta, payload: Payload):
    """Normalised static margins of each family on a (phi, theta) grid (broadcast)."""
    from laydown_opt.model.dynamics import static_forces

    ev = static_forces(payload, phi, theta)
    ev["phi"], ev["theta"] = np.broadcast_arrays(phi, theta)
    mg = constraint_margins(task, ev, payload)
    return mg


def precheck(task: LaydownTask, n_phi: int = 86, n_theta: int = 241):
    """Static-envelope pre-check: is there, at every phi, a cable angle that satisfies
    every constraint with the task's margins at rest?

    Returns ``(ok, message, info)``.  When not ok, the message names the constraint
    family that alone cannot be satisfied (with the best value reachable and where),
    or says that the families cannot be satisfied together.  ``info["theta_guess"]``
    is a callable phi -> theta inside the band (the most central cable angle).
    """
    lim = task.limits
    phis = np.linspace(task.laydown.phi_start, task.laydown.phi_end, n_phi)
    th = np.linspace(-lim.side_pull, lim.side_pull, n_theta)
    P, TH = np.meshgrid(phis, th, indexing="ij")
    stable = P - TH - task.laydown.theta_margin  # geometric family, same for all scenarios
    geo = _limit_precheck(task, phis)
    if geo is not None:
        return False, geo[0], {"family": geo[1], "phi": geo[2]}
    worst_joint = np.full(P.shape, np.inf)
    lim_grid = _limit_grid(task, P, TH)  # crane limits (m / L), None without their keys
    if lim_grid is not None:
        worst_joint = np.minimum(worst_joint, lim_grid)
    fam_best, fam_scen = {}, {}
    scens = task.payload.scenarios()
    for k, sc in enumerate(scens):
        m = _static_margins_grid(task, P, TH, sc)
        m["stable"] = stable
        joint = np.minimum.reduce([m[f] for f in FAMILIES])
        worst_joint = np.minimum(worst_joint, joint)
        for f in ("slip", "pivot", "tension"):
            # best reachable value of this family alone, within side pull and stability,
            # and the scenario that makes it worst
            allowed = np.where(stable >= 0, m[f], -np.inf)
            vals = allowed.max(axis=1)
            if f not in fam_best:
                fam_best[f], fam_scen[f] = vals, np.zeros(vals.size, int)
            else:
                worse = vals < fam_best[f]
                fam_best[f] = np.where(worse, vals, fam_best[f])
                fam_scen[f] = np.where(worse, k, fam_scen[f])
    best_joint = worst_joint.max(axis=1)
    info = {"phi": phis, "best_joint_margin": best_joint}
    # the central cable angle of the jointly feasible band, used as the initial guess:
    # a smooth (polynomial) fit, kept inside the band, so that the guess path has no kinks
    # (a kinked theta(phi) gives jerk spikes and a needlessly slow guess)
    arg = worst_joint.argmax(axis=1)
    feas = worst_joint >= 0
    lo = np.where(feas.any(axis=1), th[np.argmax(feas, axis=1)], th[arg])
    hi = np.where(feas.any(axis=1), th[len(th) - 1 - np.argmax(feas[:, ::-1], axis=1)],
                  th[arg])
    u = (phis - phis[0]) / max(phis[-1] - phis[0], 1e-9)
    coef = np.polyfit(u, th[arg], deg=min(6, len(phis) - 1))
    centre = np.clip(np.polyval(coef, u), lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo))
    coef = np.polyfit(u, centre, deg=min(6, len(phis) - 1))
    p0, span = phis[0], max(phis[-1] - phis[0], 1e-9)
    info["theta_guess"] = lambda p: np.polyval(coef, (np.asarray(p) - p0) / span)
    mgz = task.margins
    need = {"slip": "no-slip margin (|F_i| <= %.3g mu F_j)" % mgz.friction_utilisation,
            "pivot": "pivot force of at least %.3g m g" % mgz.min_pivot_force_fraction,
            "tension": "tension of at least %.3g m g" % mgz.min_tension_fraction}
    for f in ("tension", "pivot", "slip"):
        bad = fam_best[f] < 0
        if np.any(bad):
            i = int(np.argmin(fam_best[f]))
            phi_deg = math.degrees(phis[i])
            sc = scens[int(fam_scen[f][i])]
            if f == "tension":
                reach = mgz.min_tension_fraction + fam_best[f][i]
                extra = f"at most {reach:.3g} m g can be reached there"
            elif f == "pivot":
                reach = mgz.min_pivot_force_fraction + fam_best[f][i]
                extra = f"at most {reach:.3g} m g can be reached there"
            else:
                extra = f"the best static margin there is {fam_best[f][i]:.3g} m g"
            # cite only the geometric limits that bind at the best cable angle
            msg = (f"infeasible (static pre-check): a {need[f]} is impossible near "
                   f"phi = {phi_deg:.1f} deg{scenario_text(task, sc)}"
                   f"{_binding_text(task, f, phis[i], sc, th)}; {extra}")
            return False, msg, dict(info, family=f, phi=phis[i], scenario=sc)
    if np.any(best_joint < 0):
        i = int(np.argmin(best_joint))
        keys = _limit_keys_text(task)
        msg = (f"infeasible (static pre-check): no cable angle within side pull "
               f"{math.degrees(lim.side_pull):.3g} deg satisfies the slip, pivot and tension "
               f"margins together{' and ' + keys if keys else ''} at rest near phi = "
               f"{math.degrees(phis[i]):.1f} deg")
        return False, msg, dict(info, family="combined", phi=phis[i])
    # the start configuration itself must be statically allowable
    ps, ts = task.laydown.phi_start, task.laydown.theta_start
    for sc in task.payload.scenarios():
        m = _static_margins_grid(task, np.array(ps), np.array(ts), sc)
        m["stable"] = np.array(ps - ts - task.laydown.theta_margin)
        bad = [f for f in FAMILIES if float(m[f]) < 0]
        if bad:
            f = bad[0]
            v = float(m[f])
            amount = (f"{math.degrees(v):.3g} deg" if MARGIN_UNITS[f] == "rad"
                      else f"{v:.3g} {MARGIN_UNITS[f]}")
            msg = (f"infeasible: the start configuration phi_start = {math.degrees(ps):.3g} "
                   f"deg, theta_start = {math.degrees(ts):.3g} deg violates the {f} "
                   f"constraint at rest{scenario_text(task, sc)} (margin {amount})")
            return False, msg, dict(info, family=f, phi=ps, scenario=sc)
    return True, "static pre-check passed", info


def scenario_text(task: LaydownTask, sc: Payload) -> str:
    """`` for mu_static = 0.05, com_distance = 5 m`` for a robust task, else ``""``."""
    p = task.payload
    if not p.is_robust:
        return ""
    parts = []
    if p.mu_static_range is not None:
        parts.append(f"mu_static = {sc.mu_static:g}")
    if p.com_distance_range is not None:
        parts.append(f"com_distance = {sc.com_distance:g} m")
    return " for the scenario " + ", ".join(parts)


def _binding_text(task: LaydownTask, family: str, phi: float, sc: Payload, th) -> str:
    """The geometric limits that bind the family's best static value at ``phi`` (side pull,
    stable branch): a limit binds when keeping clear of it makes the best value worse.  At
    phi = 90 deg the pivot force m g (1 - d/L) does not depend on the cable angle: then
    neither is cited."""
    step = float(th[1] - th[0]) if len(th) > 1 else 0.0
    sp, tm = task.limits.side_pull, task.laydown.theta_margin
    vals = _static_margins_grid(task, np.full(th.shape, phi), th, sc)[family]
    stable = phi - th - tm
    best = np.max(np.where(stable >= 0, vals, -np.inf))
    tol = 1e-6
    clear_sp = np.abs(th) <= sp - 2 * step
    clear_st = stable >= 2 * step
    out = []
    if np.max(np.where(clear_sp & (stable >= 0), vals, -np.inf)) < best - tol:
        out.append(f"side pull limits.side_pull_deg = {math.degrees(sp):.3g} deg")
    if np.max(np.where(clear_st, vals, -np.inf)) < best - tol:
        out.append(f"the stable branch theta <= phi - laydown.theta_margin_deg "
                   f"({math.degrees(tm):.3g} deg)")
    if not out:
        return " at any cable angle"
    return " within the " + " and ".join(out)


def _limit_keys_text(task: LaydownTask) -> str:
    c = task.crane
    parts = []
    if c.trolley_travel is not None:
        parts.append(f"crane.trolley_travel = [{c.trolley_travel[0]:g}, "
                     f"{c.trolley_travel[1]:g}] m")
    if c.max_rope_out is not None:
        parts.append(f"crane.max_rope_out = {c.max_rope_out:g} m")
    if c.min_rope is not None:
        parts.append(f"crane.min_rope = {c.min_rope:g} m")
    return ", ".join(parts)


def _limit_grid(task: LaydownTask, P, TH):
    """Smallest crane-limit margin (travel, drum) on a (phi, theta) grid, in units of L;
    None when the task gives none of the keys."""
    c, L, H = task.crane, task.payload.length, task.crane.trolley_height
    if c.trolley_travel is None and c.max_rope_out is None and c.min_rope is None:
        return None
    h = H - L * np.cos(P)
    x, lq = L * np.sin(P) + h * np.tan(TH), h / np.cos(TH)
    out = np.full(np.shape(P), np.inf)
    if c.trolley_travel is not None:
        out = np.minimum(out, np.minimum(x - c.trolley_travel[0], c.trolley_travel[1] - x))
    if c.max_rope_out is not None:
        out = np.minimum(out, c.max_rope_out - lq)
    if c.min_rope is not None:
        out = np.minimum(out, lq - c.min_rope)
    return out / L


def _limit_precheck(task: LaydownTask, phis):
    """Pure geometry (certain, no forces): at every phi, some cable angle within the side pull
    and the stable branch must put the trolley inside ``crane.trolley_travel`` with a cable
    length inside ``[crane.min_rope, crane.max_rope_out]``.  Returns None, or (message,
    family, phi) naming the key, its value and what the geometry needs there."""
    c, L, H = task.crane, task.payload.length, task.crane.trolley_height
    if c.trolley_travel is None and c.max_rope_out is None and c.min_rope is None:
        return None
    sp, tm = task.limits.side_pull, task.laydown.theta_margin
    deg = math.degrees
    for phi in phis:
        h = H - L * math.cos(phi)
        lo_t, hi_t = -sp, min(sp, phi - tm)  # side pull and the stable branch
        geo = f"side pull {deg(sp):.3g} deg" + (" and the stable branch theta < phi"
                                                 if phi - tm < sp else "")
        x_of = lambda t, h=h, phi=phi: L * math.sin(phi) + h * math.tan(t)  # noqa: E731
        where = f"at phi = {deg(phi):.1f} deg"
        if c.trolley_travel is not None:
            a, b = c.trolley_travel
            xa, xb = x_of(lo_t), x_of(hi_t)
            if xb < a or xa > b:
                return (f"infeasible (static pre-check): {where} the cable angle within "
                        f"{geo} puts the trolley at x in [{xa:.3f}, {xb:.3f}] m (pivot frame), "
                        f"but crane.trolley_travel = [{a:g}, {b:g}] m: the lay-down from "
                        f"phi_start = {deg(task.laydown.phi_start):.3g} to phi_end = "
                        f"{deg(task.laydown.phi_end):.3g} deg needs x "
                        + (f">= {xa:.3f}" if xa > b else f"<= {xb:.3f}") + " m there; widen "
                        "the travel, allow more side pull or move the pivot",
                        "trolley_travel", phi)
            lo_t, hi_t = max(lo_t, math.atan((a - L * math.sin(phi)) / h)), \
                min(hi_t, math.atan((b - L * math.sin(phi)) / h))
        if c.max_rope_out is not None:
            need = h / math.cos(lo_t) if lo_t > 0 else (h / math.cos(hi_t) if hi_t < 0
                                                         else h)
            if need > c.max_rope_out + 1e-9:
                via = (f" with the trolley inside crane.trolley_travel = "
                       f"[{c.trolley_travel[0]:g}, {c.trolley_travel[1]:g}] m"
                       if c.trolley_travel is not None else "")
                return (f"infeasible (static pre-check): {where} the cable{via} needs at least "
                        f"l = {need:.3f} m (cable angle {deg(lo_t if lo_t > 0 else hi_t):.2f} "
                        f"deg), but crane.max_rope_out = {c.max_rope_out:g} m", "rope_out", phi)
        if c.min_rope is not None:
            top = h / math.cos(max(abs(lo_t), abs(hi_t)))
            if top < c.min_rope - 1e-9:
                return (f"infeasible (static pre-check): {where} the cable within {geo} is at "
                        f"most l = {top:.3f} m long, but crane.min_rope = {c.min_rope:g} m",
                        "min_rope", phi)
    return None


def _ruckig_time(dist, ax) -> float:
    """Jerk-limited time-optimal rest-to-rest duration for a distance, s (ruckig)."""
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    if abs(dist) < 1e-12:
        return 0.0
    otg = Ruckig(1)
    inp = InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [float(dist)]
    inp.current_velocity = inp.current_acceleration = [0.0]
    inp.target_velocity = inp.target_acceleration = [0.0]
    inp.max_velocity, inp.max_acceleration = [ax.max_velocity], [ax.max_acceleration]
    inp.max_jerk = [ax.max_jerk]
    traj = Trajectory(1)
    res = otg.calculate(inp, traj)
    if res not in (Result.Working, Result.Finished):
        raise RuntimeError(f"ruckig failed on the lower-bound move: {res}")
    return float(traj.duration)


def lower_bound(task: LaydownTask) -> dict:
    """Kinematic lower bound on the lay-down duration, s.

    The hoist must pay out at least from the start cable length to the shortest cable
    length that reaches phi_end (vertical cable, ``l = H - L cos phi_end``); the trolley
    must move at least from its start to the nearest end position inside the side-pull
    band.  Each is a rest-to-rest single-axis move whose jerk-limited time optimum
    ruckig computes; no plan can be faster than the larger of the two.
    """
    L, H = task.payload.length, task.crane.trolley_height
    ps, ts, pe = task.laydown.phi_start, task.laydown.theta_start, task.laydown.phi_end
    l0 = (H - L * math.cos(ps)) / math.cos(ts)
    x0 = L * math.sin(ps) + l0 * math.sin(ts)
    l_end = H - L * math.cos(pe)
    h_end = H - L * math.cos(pe)
    sp = task.limits.side_pull
    x_lo = L * math.sin(pe) - h_end * math.tan(sp)
    x_hi = L * math.sin(pe) + h_end * math.tan(sp)
    dx = 0.0 if x_lo <= x0 <= x_hi else min(abs(x0 - x_lo), abs(x0 - x_hi))
    th = _ruckig_time(max(l_end - l0, 0.0), task.limits.hoist)
    tt = _ruckig_time(dx, task.limits.trolley)
    return {"duration": max(th, tt), "hoist": th, "trolley": tt, "l_start": l0,
            "l_end_min": l_end, "axis": "hoist" if th >= tt else "trolley"}


def _smoothstep7(tau):
    """C3 rest-to-rest blend s(tau) on [0, 1] (zero velocity, acceleration, jerk at ends)."""
    return tau**4 * (35 - 84 * tau + 70 * tau**2 - 20 * tau**3)


def initial_guess(task: LaydownTask, n_intervals: int, theta_of_phi=None,
                  slow_down: float = 1.0, auto_slow: bool = True) -> dict:
    """A quasi-static path inside the allowable band, timed by a fixed-path time-scaling.

    The path is ``phi`` linear in a C3 blend ``s(tau)``, with ``theta(phi)`` the most central
    cable angle of the static band (``theta_of_phi``; default: vertical cable) and the
    start angle blended in.  The duration is the shortest for which the path's velocity,
    acceleration and jerk stay inside every motor limit, lengthened (``auto_slow``) until
    the dynamic force margins of the path hold too.  Returns node states (SI) and the
    duration.
    """
    L, H = task.payload.length, task.crane.trolley_height
    ps, pe, ts = task.laydown.phi_start, task.laydown.phi_end, task.laydown.theta_start
    tau = np.linspace(0.0, 1.0, 2001)
    s = _smoothstep7(tau)
    phi = ps + (pe - ps) * s
    th_path = np.zeros_like(phi) if theta_of_phi is None else theta_of_phi(phi)
    # blend from the start angle into the band over the first 20 % of the path
    w = np.clip(s / 0.2, 0, 1)
    theta = (1 - w) * ts + w * th_path
    theta = np.minimum(theta, phi - task.laydown.theta_margin)
    l = (H - L * np.cos(phi)) / np.cos(theta)
    x = L * np.sin(phi) + l * np.sin(theta)
    dtau = tau[1] - tau[0]

    def derivs(y):
        d1 = np.gradient(y, dtau)
        d2 = np.gradient(d1, dtau)
        d3 = np.gradient(d2, dtau)
        return d1, d2, d3

    T = 1e-3
    der = {}
    for name, y, ax in (("x", x, task.limits.trolley), ("l", l, task.limits.hoist)):
        d1, d2, d3 = derivs(y)
        der[name] = (y, d1, d2, d3)
        T = max(T, np.abs(d1).max() / ax.max_velocity,
                math.sqrt(np.abs(d2).max() / ax.max_acceleration),
                np.cbrt(np.abs(d3).max() / ax.max_jerk))
    T *= 1.02 * slow_down
    if auto_slow:
        # slow the fixed path down until its dynamic force margins hold (cheap check)
        for factor in (1.0, 1.25, 1.6, 2.0, 2.5, 3.2, 4.0):
            g = initial_guess(task, 4 * n_intervals, theta_of_phi, slow_down * factor,
                              auto_slow=False)
            ok = True
            for sc in task.payload.scenarios():
                ev = evaluate(sc, H, g["x"], g["x_dot"], g["x_ddot"], g["l"], g["l_dot"],
                              g["l_ddot"])
                m = constraint_margins(task, ev, sc)
                ok &= all(float(np.min(m[f])) >= 0 for f in ("slip", "pivot", "tension"))
            if ok:
                break
        T *= factor
    tn = np.linspace(0, 1, n_intervals + 1)
    out = {"duration": T, "t": tn * T}
    for name in ("x", "l"):
        y, d1, d2, d3 = der[name]
        out[name] = np.interp(tn, tau, y)
        out[f"{name}_dot"] = np.interp(tn, tau, d1) / T
        out[f"{name}_ddot"] = np.interp(tn, tau, d2) / T**2
        for k in (f"{name}_dot", f"{name}_ddot"):
            out[k][0] = out[k][-1] = 0.0
        # the jerk that carries each node's acceleration to the next: the guess's cubic
        # between nodes then stays within O(h^3) of the path (no spikes from 3rd differences)
        out[f"{name}_jerk"] = np.diff(out[f"{name}_ddot"]) / np.diff(out["t"])
    return out



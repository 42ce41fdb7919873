"""Figures and animation of a lay-down plan and its motor profile (issue 4, item 5).

What a reader of ``laydown-opt plan`` looks at, all from a :class:`~laydown_opt.plan.Plan`
and/or a :class:`~laydown_opt.export.MotorProfile` (both overlaid when both are given):

=====================  ======================================================================
:func:`plot_motor_commands`   trolley and hoist position, velocity, acceleration and jerk
                              against time, the drive limits dashed (``plan_motors.png``)
:func:`plot_angles`           phi and theta against time (deg) with the side-pull band
                              (``plan_angles.png``)
:func:`plot_forces_margins`   T, F_i, F_j (kN) with the constraint lines, and every constraint
                              margin against time (``plan_forces.png``)
:func:`plot_envelope_trajectory`  the trajectory on the phi-theta allowable map, like the
                              paper's Figure 20 (``plan_envelope.png``)
:func:`plot_surface_trajectory`   x and l against phi with the allowable band and the
                              crane's travel and drum limits (``plan_surface.png``)
:func:`plot_motor_rpm`        motor rpm with ``[drives]`` (``plan_rpm.png``)
:func:`animate_laydown`       GIF of payload, cable and trolley (``laydown.gif``)
:func:`render_keyframe`       one frame of it, mid-lay-down (``laydown_keyframe.png``)
:func:`save_plan_figures`     all of the above, rendered first and then written atomically
=====================  ======================================================================

A plan is drawn from its exact piecewise-cubic motion (:meth:`Plan.state_at`) on a grid
that contains every node, with phi, theta and the forces evaluated by
:func:`laydown_opt.dynamics.evaluate`; a profile is drawn from its samples, its jerk being the
acceleration difference over one control cycle.  Nothing physical is computed here: angles
and forces come from :mod:`.dynamics`, margins from :mod:`.constraints`, the allowable
regions from :mod:`.envelope`.  Figures use the Agg backend (no display needed); time is
in s, angles in deg, forces in kN, motor rates in m/s, m/s^2, m/s^3.

Artists that tests and callers may want to find carry a ``gid``: ``"limit:<axis>_<q>:+"``
(and ``":-"``) for drive-limit lines, ``"trajectory:<source>"`` for trajectory lines,
``"constraint:<name>"`` for constraint lines.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from matplotlib.figure import Figure

from laydown_opt.config import G, LaydownTask
from laydown_opt.figures.series import (
    _C_LIMIT,
    _C_PROF,
    _KN,
    _figure,
    _finish,
    _limit_lines,
    _shade_preposition,
    _sources,
    _steps,
    _style,
    _title_task,
)
from laydown_opt.model import dynamics
from laydown_opt.model import envelope as env
from laydown_opt.model.constraints import constraint_margins
from laydown_opt.model.geometry import config_from_angles

log = logging.getLogger(__name__)


# =====================================================================================
# 1. Motor commands
# =====================================================================================
def plot_motor_commands(plan=None, profile=None, path=None) -> Figure:
    """Trolley and hoist position, velocity, acceleration and jerk against time.

    Two columns (trolley x, hoist l) and four rows (position m, velocity m/s, acceleration
    m/s^2, jerk m/s^3).  The task's ``max_velocity``, ``max_acceleration`` and ``max_jerk`` of
    each axis are drawn as dashed lines at +- the limit (``gid = "limit:trolley_velocity:+"``
    ...).  A plan's jerk is its piecewise-constant NLP control; a profile's is the
    acceleration difference over one control cycle.

    Parameters
    ----------
    plan : Plan, optional.  Drawn from its exact cubic motion.
    profile : MotorProfile, optional.  Drawn from its samples; a pre-positioning segment is
        shown (shaded) at negative times.  Either or both; each argument accepts either kind.
    path : optional PNG path, written atomically.
    """
    series, task = _sources(plan, profile)
    fig, axs = _figure((10.0, 9.0), 4, 2, sharex=True)
    lims = {"trolley": task.limits.trolley, "hoist": task.limits.hoist}
    for col, (axis, key) in enumerate((("trolley", "x"), ("hoist", "l"))):
        lim = lims[axis]
        for k, s in enumerate(series):
            kw = dict(color=s.color, label=s.label, **_style(k, len(series)))
            axs[0, col].plot(s.t, getattr(s, key), gid=f"trajectory:{s.label}:{key}", **kw)
            axs[1, col].plot(s.t, getattr(s, f"{key}_dot"), **kw)
            axs[2, col].plot(s.t, getattr(s, f"{key}_ddot"), **kw)
            _steps(axs[3, col], s.jerk_t, getattr(s, f"{key}_jerk"), **kw)
        _limit_lines(axs[1, col], lim.max_velocity, f"limit:{axis}_velocity",
                     f"limit ±{lim.max_velocity:g} m/s")
        _limit_lines(axs[2, col], lim.max_acceleration, f"limit:{axis}_acceleration",
                     f"limit ±{lim.max_acceleration:g} m/s²")
        _limit_lines(axs[3, col], lim.max_jerk, f"limit:{axis}_jerk",
                     f"limit ±{lim.max_jerk:g} m/s³")
        for row, m in enumerate((1.0, lim.max_velocity, lim.max_acceleration, lim.max_jerk)):
            if row:
                axs[row, col].set_ylim(-1.25 * m, 1.25 * m)
        name = "trolley x" if axis == "trolley" else "hoist l (+ pays out)"
        axs[0, col].set_title(name)
        axs[0, col].set_ylabel(f"{'x' if key == 'x' else 'l'} (m)")
        axs[1, col].set_ylabel("velocity (m/s)")
        axs[2, col].set_ylabel("acceleration (m/s²)")
        axs[3, col].set_ylabel("jerk (m/s³)")
        axs[3, col].set_xlabel("time t (s)")
    for ax in axs.ravel():
        _shade_preposition(ax, series)
        ax.grid(alpha=0.3)
    for ax in axs[:, 0]:
        ax.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"Motor commands - {_title_task(task)}")
    return _finish(fig, path)


# =====================================================================================
# 2. Angles
# =====================================================================================
def plot_angles(plan=None, profile=None, path=None) -> Figure:
    """Payload angle phi and cable angle theta (deg) against time.

    The phi panel marks ``phi_start`` and ``phi_end``; the theta panel shades the side-pull
    band ``|theta| <= side_pull`` with its limits dashed (``gid = "constraint:side_pull:+"``).
    """
    series, task = _sources(plan, profile)
    fig, axs = _figure((8.0, 6.5), 2, 1, sharex=True)
    a_phi, a_th = axs[0, 0], axs[1, 0]
    for k, s in enumerate(series):
        kw = _style(k, len(series))
        a_phi.plot(s.t, np.degrees(s.phi), color=s.color, label=s.label,
                   gid=f"trajectory:{s.label}:phi", **kw)
        a_th.plot(s.t, np.degrees(s.theta), color=s.color, label=s.label,
                  gid=f"trajectory:{s.label}:theta", **kw)
    ld = task.laydown
    for v, name in ((ld.phi_start, "phi_start"), (ld.phi_end, "phi_end")):
        a_phi.axhline(math.degrees(v), color="0.4", ls=":", lw=1.0,
                      label=f"{name} = {math.degrees(v):g} deg")
    sp = math.degrees(task.limits.side_pull)
    a_th.axhspan(-sp, sp, color="C2", alpha=0.10)
    _limit_lines(a_th, sp, "constraint:side_pull", f"side-pull limit ±{sp:g} deg")
    a_phi.set_ylabel("payload angle phi (deg)")
    a_th.set_ylabel("cable angle theta (deg)")
    a_th.set_xlabel("time t (s)")
    a_th.set_ylim(-1.6 * sp, 1.6 * sp)
    for ax in (a_phi, a_th):
        _shade_preposition(ax, series)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"Angles - {_title_task(task)}")
    return _finish(fig, path)


# =====================================================================================
# 3. Forces and margins
# =====================================================================================
def plot_forces_margins(plan=None, profile=None, verification=None, path=None) -> Figure:
    """Forces (kN) and constraint margins against time, with the constraint lines.

    Panels, top to bottom:

    1. T, F_j and F_i (kN) with the minimum tension ``min_tension_fraction m g`` and the
       minimum pivot force ``min_pivot_force_fraction m g`` (dashed);
    2. |F_i| (kN) against the friction envelope ``friction_utilisation mu F_j`` (dashed, the
       bound the plan keeps) and ``mu F_j`` (dotted, where the pivot slips);
    3. theta (deg) in the side-pull band ``|theta| <= side_pull``;
    4. force margins (units of m g) of ``slip, pivot, tension`` (see :mod:`.constraints`);
    5. angle margins (deg) of ``side_pull`` and ``stable``, zoomed to ``0 .. 2.5 side_pull``
       (where a margin matters).

    With both a plan and a profile, the plan is drawn wide and pale and the profile thin on
    top; the constraint envelopes of panel 2 follow the profile's F_j.  ``verification`` (a
    :class:`~laydown_opt.verify.Verification`, default the profile's) adds its worst margin
    of each family as a marker (worst over payload scenarios and interpolated points), the
    stretches with unsafe emergency stops shaded red, and its outcome in the title.
    """
    series, task = _sources(plan, profile)
    if verification is None and profile is not None:
        verification = getattr(profile, "verification", None)
    p, m = task.payload, task.margins
    mg = p.mass * G
    fig, axs = _figure((8.5, 12.5), 5, 1, sharex=True)
    a_f, a_s, a_th, a_mf, a_ma = axs[:, 0]
    for k, s in enumerate(series):
        kw = _style(k, len(series))
        lab = (lambda text: text) if k == 0 else (lambda text: None)
        a_f.plot(s.t, s.T * _KN, color="C0", label=lab("T cable tension"), **kw)
        a_f.plot(s.t, s.F_j * _KN, color="C2", label=lab("F_j pivot, vertical"), **kw)
        a_f.plot(s.t, s.F_i * _KN, color="C1", label=lab("F_i pivot, horizontal"), **kw)
        a_s.plot(s.t, np.abs(s.F_i) * _KN, color="C1", label=lab("|F_i|"),
                 gid=f"trajectory:{s.label}:abs_F_i", **kw)
        a_th.plot(s.t, np.degrees(s.theta), color="C0", label=lab("theta"), **kw)
        mar = s.margins(task)
        for fam, c in (("slip", "C1"), ("pivot", "C2"), ("tension", "C0")):
            a_mf.plot(s.t, mar[fam], color=c, label=lab(fam), gid=f"margin:{s.label}:{fam}",
                      **kw)
        for fam, c in (("side_pull", "C4"), ("stable", "C5")):
            a_ma.plot(s.t, np.degrees(mar[fam]), color=c, label=lab(fam),
                      gid=f"margin:{s.label}:{fam}", **kw)
    if len(series) > 1:
        for ax in axs[:, 0]:
            ax.plot([], [], color="0.3", **_style(0, 2), label=f"wide: {series[0].label}")
            ax.plot([], [], color="0.3", **_style(1, 2), label=f"thin: {series[1].label}")
    ref = series[-1]
    a_s.plot(ref.t, m.friction_utilisation * p.mu_static * ref.F_j * _KN, color=_C_LIMIT,
             ls="--", lw=1.0, gid="constraint:slip_envelope",
             label=f"{m.friction_utilisation:g} mu F_j (bound kept by the plan)")
    a_s.plot(ref.t, p.mu_static * ref.F_j * _KN, color="0.3", ls=":", lw=1.0,
             gid="constraint:slip_physical", label="mu F_j (the pivot slips above)")
    a_f.axhline(m.min_tension_fraction * mg * _KN, color="C0", ls="--", lw=1.0,
                gid="constraint:min_tension",
                label=f"min tension {m.min_tension_fraction:g} m g")
    a_f.axhline(m.min_pivot_force_fraction * mg * _KN, color="C2", ls=(0, (2, 2)), lw=1.0,
                gid="constraint:min_pivot",
                label=f"min pivot force {m.min_pivot_force_fraction:g} m g")
    a_f.axhline(0.0, color="k", lw=0.6)
    a_s.set_ylim(bottom=0.0)
    sp = math.degrees(task.limits.side_pull)
    a_th.axhspan(-sp, sp, color="C2", alpha=0.10)
    _limit_lines(a_th, sp, "constraint:side_pull", f"side-pull band ±{sp:g} deg")
    a_th.set_ylim(-1.6 * sp, 1.6 * sp)
    a_ma.set_ylim(-0.3 * sp, 2.5 * sp)  # a margin matters where it is small
    lo, hi = _clip_range([s.margins(task)[f] for s in series for f in ("slip", "pivot",
                                                                       "tension")])
    a_mf.set_ylim(lo, hi)
    for ax in (a_mf, a_ma):
        ax.axhline(0.0, color=_C_LIMIT, ls="--", lw=1.0, gid="constraint:zero_margin",
                   label="constraint bound (margin 0)")
    title = f"Forces and margins - {_title_task(task)}"
    if verification is not None:
        _mark_verification(a_mf, a_ma, verification)
        title += "\n" + _verification_words(verification)
    a_f.set_ylabel("force (kN)")
    a_s.set_ylabel("horizontal pivot force (kN)")
    a_th.set_ylabel("cable angle theta (deg)")
    a_mf.set_ylabel(f"force margin (m g;\n1 m g = {mg * _KN:.3g} kN)")
    a_ma.set_ylabel("angle margin (deg)")
    a_ma.set_xlabel("time t (s)")
    for ax in axs[:, 0]:
        _shade_preposition(ax, series)
        ax.grid(alpha=0.3)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=7.5, frameon=False)
    fig.suptitle(title)
    return _finish(fig, path)


FORCE_MARGIN_RANGE = (-1.0, 2.0)
"""Widest range (m g) of the force-margin panel: below -1 m g a constraint is lost entirely
(the number says nothing more), above 2 m g nothing is close."""


def _clip_range(arrays, pad: float = 0.05) -> tuple[float, float]:
    """y range of a margin panel: the data's, padded, clipped to FORCE_MARGIN_RANGE and
    always showing 0 (the bound)."""
    vals = np.concatenate([np.asarray(a, float).ravel() for a in arrays])
    vals = vals[np.isfinite(vals)]
    lo = min(0.0, float(vals.min())) if vals.size else 0.0
    hi = max(0.1, float(vals.max())) if vals.size else 1.0
    span = hi - lo
    return (max(FORCE_MARGIN_RANGE[0], lo - pad * span),
            min(FORCE_MARGIN_RANGE[1], hi + pad * span))


def _verification_words(ver) -> str:
    """What the replay found, in the report's words; never "passed" alone when a stop is
    unsafe (the lift-plan verdict is in report.html)."""
    n = len(getattr(ver, "unsafe_stops", []) or [])
    rigid = ("rigid replay: every margin >= 0" if ver.passed
             else f"rigid replay FAILED ({', '.join(ver.failed[:3])})")
    stops = ("no unsafe emergency stop" if n == 0
             else f"UNSAFE emergency stop from {n} stretch(es) (shaded)")
    return f"{rigid}; {stops}"


def _mark_verification(a_mf, a_ma, ver):
    worst = getattr(ver, "worst", {}) or {}
    for fam in ("slip", "pivot", "tension", "side_pull", "stable"):
        w = worst.get(fam)
        if w is None or not np.isfinite(w.value) or not np.isfinite(w.t):
            continue
        ax, v = (a_mf, w.value) if fam in ("slip", "pivot", "tension") else \
            (a_ma, math.degrees(w.value))
        ax.plot([w.t], [v], "v", color="k", ms=6, gid=f"worst:{fam}")
        ax.annotate(f"worst {fam}", (w.t, v), textcoords="offset points", xytext=(4, -11),
                    fontsize=7)
        lo = ax.get_ylim()[0]
        if v < lo:  # off the panel: say so at its edge, with the meaningful amount
            txt = ("UNSAFE (< -1 m g)" if fam in ("slip", "pivot", "tension") and v < -1.0
                   else f"UNSAFE {v:.3g}" + (" m g" if ax is a_mf else " deg"))
            ax.annotate(f"{fam}: {txt}", (w.t, lo), textcoords="offset points",
                        xytext=(3, 3), fontsize=7, color=_C_LIMIT, gid=f"offscale:{fam}")
    for k, st in enumerate(getattr(ver, "unsafe_stops", []) or []):
        for ax in (a_mf, a_ma):
            ax.axvspan(st["t_start_s"], st["t_end_s"], color=_C_LIMIT, alpha=0.15, lw=0,
                       label="unsafe emergency stop" if k == 0 else None)


# =====================================================================================
# 4. phi-theta map (Figure 20) and 5. phi-x-l surface (Figure 18)
# =====================================================================================
def _table(task: LaydownTask, table):
    return table if table is not None else env.envelope_table(task, step_deg=0.5)


def _margin_bounds(task: LaydownTask, phi):
    """Static theta bounds with the task's force margins (what the planner keeps at rest)."""
    def margin(ph, th):
        vals = []
        for scen in task.payload.scenarios():
            f = dynamics.static_forces(scen, ph, th)
            mar = constraint_margins(task, {"phi": ph, "theta": th, **f}, payload=scen)
            vals.append(np.minimum.reduce([mar["slip"], mar["pivot"], mar["tension"]]))
        return np.minimum.reduce(vals)

    lo, hi, _ = env.allowable_bounds(margin, phi, n_scan=121, tol=1e-6,
                                     what=f"{task.name}, plan map: the static cable angles "
                                     "with the task's force margins")
    return lo, hi


def enforced_bounds(s, task: LaydownTask, n_max: int = 400):
    """The cable-angle interval the force constraints allow at the trajectory's own state.

    At each sample (at most ``n_max``, evenly chosen) the payload angle, rate and
    acceleration (phi, phi_dot, phi_ddot) are held and theta varied: the interval where the
    slip, pivot-force and tension margins with the task's margins (:mod:`.constraints`,
    every payload scenario) are >= 0.  That is the constraint the planner enforces at that
    state, so a trajectory that keeps its margins lies inside it everywhere (unlike the
    worst case over the whole motor-limit box, which no single motion meets).

    Returns ``(phi, theta, theta_lo, theta_hi)`` in rad over the lay-down samples.
    """
    lay = np.flatnonzero(s.t >= s.t_laydown)
    idx = lay[np.unique(np.linspace(0, lay.size - 1, min(n_max, lay.size)).round().astype(int))]
    H = task.crane.trolley_height
    ev = dynamics.evaluate(task.payload, H, s.x[idx], s.x_dot[idx], s.x_ddot[idx], s.l[idx],
                           s.l_dot[idx], s.l_ddot[idx])
    phi, phid, phidd = ev["phi"], ev["phi_dot"], ev["phi_ddot"]

    def margin(ph, th):
        shape = np.broadcast(ph, th).shape
        rows = (-1,) + (1,) * (len(shape) - 1)
        pd_ = np.broadcast_to(phid.reshape(rows), shape)
        pdd = np.broadcast_to(phidd.reshape(rows), shape)
        ph = np.broadcast_to(ph, shape)
        th = np.broadcast_to(th, shape)
        out = np.full(shape, np.inf)
        for scen in task.payload.scenarios():
            f = dynamics.evaluate_angles(scen, ph, pd_, pdd, th)
            mar = constraint_margins(task, {"phi": ph, "theta": th, **f}, payload=scen)
            out = np.minimum(out, np.minimum.reduce([mar["slip"], mar["pivot"],
                                                     mar["tension"]]))
        return out

    lo, hi, _ = env.allowable_bounds(margin, phi, n_scan=121, tol=1e-7,
                                     what=f"{task.name}, plan map: the cable angles the force "
                                     f"margins allow at the {s.label}'s own rates")
    return phi, ev["theta"], lo, hi


def plot_envelope_trajectory(plan=None, profile=None, table=None, path=None) -> Figure:
    """The lay-down trajectory on the phi-theta allowable map (the paper's Figure 20).

    Static bounds (solid), the side-pull band (dotted), theta = phi, the static bounds with
    the task's force margins (dash-dot), and, dashed, the bounds the planner enforces at the
    trajectory's own rates (:func:`enforced_bounds`; ``gid = "bound:enforced:lower|upper"``):
    the plan's and the profile's trajectories lie inside them.  The worst case over the
    whole motor-limit box (Figure 17, ``laydown-opt envelope``) is not drawn here: a valid
    plan may cross it, since no motion uses every limit at once.  Each trajectory has its
    start, end and a time mark every 10 % of the duration.
    """
    from laydown_opt.figures.envelope import plot_envelope

    series, task = _sources(plan, profile)
    table = _table(task, table)
    fig = plot_envelope(table, dynamic=False)
    fig.set_size_inches(8.0, 5.6)
    ax = fig.axes[0]
    d = np.degrees
    lo, hi = _margin_bounds(task, table.phi)
    ax.plot(d(table.phi), d(hi), color="C0", ls="-.", lw=1.0,
            label="static bounds with the task's force margins")
    ax.plot(d(table.phi), np.where(lo > -np.pi / 2 + 1e-6, d(lo), np.nan), color="C0",
            ls="-.", lw=1.0)
    ref = series[0]
    ph_e, _, lo_e, hi_e = enforced_bounds(ref, task)
    ax.plot(d(ph_e), d(hi_e), color="C3", ls="--", lw=1.3, gid="bound:enforced:upper",
            label=f"bounds enforced at the {ref.label}'s own rates")
    ax.plot(d(ph_e), np.where(lo_e > -np.pi / 2 + 1e-6, d(lo_e), np.nan), color="C3",
            ls="--", lw=1.3, gid="bound:enforced:lower")
    th_all = []
    for s in series:
        lay = s.t >= s.t_laydown
        ph, th, t = d(s.phi[lay]), d(s.theta[lay]), s.t[lay]
        th_all.append(th)
        ax.plot(ph, th, color="k" if s.label == "plan" else _C_PROF,
                lw=1.8 if s.label == "plan" else 1.1, gid=f"trajectory:{s.label}",
                label=f"trajectory: {s.label}")
        if s is series[0]:
            marks = np.linspace(t[0], t[-1], 11)[1:-1]
            mp, mt = np.interp(marks, t, ph), np.interp(marks, t, th)
            ax.plot(mp, mt, "o", color="k", ms=3, label="every 10 % of the duration")
            for tm, xp, yp in zip(marks[1::2], mp[1::2], mt[1::2]):
                ax.annotate(f"{tm:.0f} s", (xp, yp), textcoords="offset points",
                            xytext=(3, 5), fontsize=7)
            ax.plot(ph[0], th[0], "s", color="C2", ms=6, label="start")
            ax.plot(ph[-1], th[-1], "D", color="C3", ms=6, label="end")
    th_all = np.concatenate(th_all)
    sp = d(table.side_pull)
    top = np.nanmax(d(table.theta_max))
    ax.set_ylim(max(-90.0, min(-3.0 * sp, np.nanmin(th_all) - 5.0)),
                min(90.0, max(3.0 * sp, top + 5.0)))
    pd = d(table.phi)
    pad = 0.01 * (pd[-1] - pd[0])
    ax.set_xlim(pd[0] - pad, pd[-1] + pad)
    ax.set_title(f"Trajectory on the allowable map (cf. paper Fig. 20): {task.name}",
                 fontsize=10)
    ax.legend(loc="upper left", fontsize=6.5, ncol=2)
    return _finish(fig, path)


def plot_surface_trajectory(plan=None, profile=None, table=None, path=None) -> Figure:
    """Trolley position x and cable length l against phi, with the allowable band and the
    crane's travel and drum limits (a readable replacement of the phi-x-l surface, Fig. 18).

    Each panel shades the (x or l) range that the static allowable cable angles within the
    side-pull band give at each phi (eq. 8), draws the trajectories, and, when the task
    gives them, ``crane.trolley_travel`` (``gid = "limit:trolley_travel:min|max"``),
    ``crane.max_rope_out`` (``"limit:max_rope_out"``) and ``crane.min_rope``
    (``"limit:min_rope"``) dashed.
    """
    series, task = _sources(plan, profile)
    table = _table(task, table)
    L, H = task.payload.length, task.crane.trolley_height
    fig, axs = _figure((8.0, 6.5), 2, 1, sharex=True)
    a_x, a_l = axs[:, 0]
    d = np.degrees
    lo = np.maximum(table.theta_min, -table.side_pull)
    hi = np.minimum(table.theta_max, table.side_pull)
    ok = lo <= hi
    frac = np.linspace(0.0, 1.0, 61)[None, :]
    th = np.where(ok[:, None], lo[:, None] + (hi - lo)[:, None] * frac, 0.0)
    xg, lg = config_from_angles(np.broadcast_to(table.phi[:, None], th.shape), th, L, H)
    band = "static allowable, |theta| <= side pull"
    for ax, g in ((a_x, xg), (a_l, lg)):
        ax.fill_between(d(table.phi), np.where(ok, g.min(axis=1), np.nan),
                        np.where(ok, g.max(axis=1), np.nan), color="C0", alpha=0.15,
                        lw=0, label=band)
    for k, s in enumerate(series):
        lay = s.t >= s.t_laydown
        kw = dict(color="k" if s.label == "plan" else _C_PROF, **_style(k, len(series)))
        a_x.plot(d(s.phi[lay]), s.x[lay], gid=f"trajectory:{s.label}:x",
                 label=f"trajectory: {s.label}", **kw)
        a_l.plot(d(s.phi[lay]), s.l[lay], gid=f"trajectory:{s.label}:l",
                 label=f"trajectory: {s.label}", **kw)
    c = task.crane
    if c.trolley_travel is not None:
        for v, tag in zip(c.trolley_travel, ("min", "max")):
            a_x.axhline(v, color=_C_LIMIT, ls="--", lw=1.2, gid=f"limit:trolley_travel:{tag}",
                        label="crane.trolley_travel" if tag == "min" else None)
    if c.max_rope_out is not None:
        a_l.axhline(c.max_rope_out, color=_C_LIMIT, ls="--", lw=1.2, gid="limit:max_rope_out",
                    label=f"crane.max_rope_out {c.max_rope_out:g} m")
    if c.min_rope is not None:
        a_l.axhline(c.min_rope, color="C4", ls="--", lw=1.2, gid="limit:min_rope",
                    label=f"crane.min_rope {c.min_rope:g} m")
    a_x.set_ylabel("trolley position x (m)")
    a_l.set_ylabel("cable length l (m)")
    a_l.set_xlabel("payload angle phi (deg)")
    for ax in (a_x, a_l):
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    fig.suptitle(f"Trolley and hoist against phi - {task.name}", fontsize=11)
    return _finish(fig, path)


def plot_motor_rpm(profile, path=None) -> Figure:
    """Motor speeds (rpm) of the axes whose ``[drives]`` diameter is given, against time,
    from :meth:`MotorProfile.motor_rpm`, with the rpm of each axis's ``max_velocity``
    dashed (``gid = "limit:<column>:+|-"``; data ``gid = "trajectory:<column>"``).

    Raises ValueError when the task has no ``[drives]`` diameter or no profile is given.
    """
    if profile is None or not hasattr(profile, "motor_rpm"):
        raise ValueError("plot_motor_rpm needs a motor profile")
    rpm = profile.motor_rpm()
    if not rpm:
        raise ValueError("the task's [drives] section gives no trolley_wheel_diameter or "
                         "hoist_drum_diameter: no motor speed to plot")
    task = profile.task
    dv, lim = task.drives, task.limits
    cols = list(rpm)
    fig, axs = _figure((8.0, 2.6 * len(cols) + 0.8), len(cols), 1, sharex=True)
    t = np.asarray(profile.t, float)
    for ax, col in zip(axs[:, 0], cols):
        if col == "trolley_motor_rpm":
            per_mps = dv.trolley_gear_ratio * 60.0 / (math.pi * dv.trolley_wheel_diameter)
            vmax, name = lim.trolley.max_velocity, "trolley motor"
        else:
            per_mps = (dv.hoist_reeving_falls * dv.hoist_gear_ratio * 60.0
                       / (math.pi * dv.hoist_drum_diameter))
            vmax, name = lim.hoist.max_velocity, "hoist motor (+ pays out)"
        ax.plot(t, rpm[col], color=_C_PROF, lw=1.3, gid=f"trajectory:{col}", label=col)
        _limit_lines(ax, vmax * per_mps, f"limit:{col}",
                     f"±{vmax * per_mps:.4g} rpm (max_velocity {vmax:g} m/s)")
        ax.set_ylim(-1.25 * vmax * per_mps, 1.25 * vmax * per_mps)
        ax.set_ylabel(f"{name}\n(rpm)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    axs[-1, 0].set_xlabel("time t (s)")
    fig.suptitle(f"Motor speeds - {task.name}", fontsize=11)
    return _finish(fig, path)


# =====================================================================================
# Overview (Plan.plot)
# =====================================================================================
def plot_overview(plan=None, profile=None, path=None) -> Figure:
    """Four-panel summary: motor velocities with limits, angles with the side-pull band,
    forces (kN) with the minimum lines, slip utilisation with its bound.  What
    :meth:`Plan.plot` draws."""
    series, task = _sources(plan, profile)
    fig, axs = _figure((7.5, 9.0), 4, 1, sharex=True)
    a_v, a_a, a_f, a_u = axs[:, 0]
    lt, lh = task.limits.trolley, task.limits.hoist
    for k, s in enumerate(series):
        kw = _style(k, len(series))
        tag = "" if len(series) == 1 else f" ({s.label})"
        a_v.plot(s.t, s.x_dot, color="C0", label=f"x_dot trolley{tag}", **kw)
        a_v.plot(s.t, s.l_dot, color="C1", label=f"l_dot hoist (+ pays out){tag}", **kw)
        a_a.plot(s.t, np.degrees(s.phi), color="C0", label=f"phi payload{tag}", **kw)
        a_a.plot(s.t, np.degrees(s.theta), color="C1", label=f"theta cable{tag}", **kw)
        a_f.plot(s.t, s.T * _KN, color="C0", label=f"T{tag}", **kw)
        a_f.plot(s.t, s.F_i * _KN, color="C1", label=f"F_i{tag}", **kw)
        a_f.plot(s.t, s.F_j * _KN, color="C2", label=f"F_j{tag}", **kw)
        a_u.plot(s.t, s.slip_utilisation, color="C1", label=f"|F_i| / (mu F_j){tag}", **kw)
    for v, c in ((lt.max_velocity, "C0"), (lh.max_velocity, "C1")):
        a_v.axhline(v, color=c, ls=":", lw=0.9)
        a_v.axhline(-v, color=c, ls=":", lw=0.9)
    sp = math.degrees(task.limits.side_pull)
    a_a.axhspan(-sp, sp, color="C2", alpha=0.10, label=f"side-pull band ±{sp:g} deg")
    mg = task.payload.mass * G
    a_f.axhline(task.margins.min_tension_fraction * mg * _KN, color="C0", ls="--", lw=0.9)
    a_f.axhline(task.margins.min_pivot_force_fraction * mg * _KN, color="C2", ls="--", lw=0.9)
    a_u.axhline(task.margins.friction_utilisation, color=_C_LIMIT, ls="--", lw=1.0,
                label=f"planned bound {task.margins.friction_utilisation:g}")
    a_u.set_ylim(0.0, 1.1)
    a_v.set_ylabel("velocity (m/s)")
    a_a.set_ylabel("angle (deg)")
    a_f.set_ylabel("force (kN)")
    a_u.set_ylabel("slip utilisation (-)")
    a_u.set_xlabel("time t (s)")
    for ax in axs[:, 0]:
        _shade_preposition(ax, series)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    fig.suptitle(f"Lay-down plan - {_title_task(task)}")
    return _finish(fig, path)


def plot_plan(plan, path=None) -> Figure:
    """Overview of a plan against time (what :meth:`Plan.plot` draws).

    For a :class:`~laydown_opt.planner.plan.Plan` this is
    :func:`plot_overview`: motor velocities with the drive limits,
    phi and theta with the side-pull band, forces (kN) with the minimum lines, and slip
    utilisation with its bound, evaluated on the plan's exact motion between nodes.  Any
    other object with arrays ``t, x, l, x_dot, l_dot, phi, theta, T, F_i, F_j`` (no task)
    gets four plain panels of x and l, their velocities, the angles and the forces (N).
    The full set of plan figures is :func:`laydown_opt.figures.save.save_plan_figures`.
    """
    if hasattr(plan, "task") and hasattr(plan, "state_at"):
        return plot_overview(plan, path=path)
    t = np.asarray(plan.t)
    fig = Figure(figsize=(7.5, 9.0), layout="constrained")
    axs = fig.subplots(4, 1, sharex=True)
    axs[0].plot(t, plan.x, label="x (trolley)")
    axs[0].plot(t, plan.l, label="l (cable)")
    axs[0].set_ylabel("position (m)")
    axs[1].plot(t, plan.x_dot, label="x_dot")
    axs[1].plot(t, plan.l_dot, label="l_dot (+ pays out)")
    axs[1].set_ylabel("velocity (m/s)")
    axs[2].plot(t, np.degrees(plan.phi), label="phi (payload)")
    axs[2].plot(t, np.degrees(plan.theta), label="theta (cable)")
    axs[2].set_ylabel("angle (deg)")
    axs[3].plot(t, plan.T, label="T")
    axs[3].plot(t, plan.F_i, label="F_i")
    axs[3].plot(t, plan.F_j, label="F_j")
    axs[3].set_ylabel("force (N)")
    axs[3].set_xlabel("time t (s)")
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    return _finish(fig, path)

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
:func:`plot_surface_trajectory`   the trajectory on the phi-x-l allowable surface, Figure 18
                              (``plan_surface.png``)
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

import contextlib
import io
import logging
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.animation import PillowWriter  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Polygon, Rectangle  # noqa: E402

from . import dynamics  # noqa: E402
from . import envelope as env  # noqa: E402
from .config import G, LaydownTask  # noqa: E402
from .constraints import constraint_margins, slip_utilisation  # noqa: E402
from crane_core.io import _umask, atomic_write  # noqa: E402

log = logging.getLogger(__name__)

__all__ = ["FIGURE_FILES", "ANIMATION_FPS", "ANIMATION_SECONDS", "ANIMATION_SIZE_PX",
           "KEYFRAME_SIZE_PX", "plot_motor_commands", "plot_angles", "plot_forces_margins",
           "plot_envelope_trajectory", "plot_surface_trajectory", "plot_overview",
           "animate_laydown", "render_keyframe", "save_keyframe", "keyframe_time",
           "save_plan_figures"]

FIGURE_FILES = {
    "motors": "plan_motors.png",
    "angles": "plan_angles.png",
    "forces": "plan_forces.png",
    "envelope": "plan_envelope.png",
    "surface": "plan_surface.png",
    "keyframe": "laydown_keyframe.png",
    "animation": "laydown.gif",
}
"""File name of each figure written by :func:`save_plan_figures` (key -> name)."""

DPI = 120
ANIMATION_FPS = 12.5
"""Frames per second of the GIF (80 ms per frame: GIF delays are whole centiseconds)."""
ANIMATION_SECONDS = 10.0
"""Playing time of the GIF, s, whatever the lay-down's duration."""
ANIMATION_SIZE_PX = (640, 400)
"""(width, height) of the GIF frames, pixels."""
KEYFRAME_SIZE_PX = (960, 600)
"""(width, height) of the key-frame PNG, pixels (the animation's frame at 1.5x resolution)."""

_FIG_IN = (ANIMATION_SIZE_PX[0] / 100.0, ANIMATION_SIZE_PX[1] / 100.0)
_KN = 1e-3
_C_PLAN, _C_PROF = "C0", "C1"
_C_LIMIT = "C3"


# =====================================================================================
# Data: one time series per source
# =====================================================================================
@dataclass
class _Series:
    """Time series of one source (plan or profile), SI units and rad."""

    label: str
    color: str
    task: LaydownTask
    t: np.ndarray
    x: np.ndarray
    x_dot: np.ndarray
    x_ddot: np.ndarray
    l: np.ndarray  # noqa: E741
    l_dot: np.ndarray
    l_ddot: np.ndarray
    jerk_t: np.ndarray  # (m+1,) step edges of the piecewise-constant jerk
    x_jerk: np.ndarray  # (m,)
    l_jerk: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    T: np.ndarray
    F_i: np.ndarray
    F_j: np.ndarray
    node_stride: int = 1  # series[::node_stride] are the plan's nodes
    t_laydown: float = 0.0  # first lay-down time (a pre-positioning segment lies before it)

    @property
    def slip_utilisation(self) -> np.ndarray:
        return slip_utilisation({"F_i": self.F_i, "F_j": self.F_j},
                                self.task.payload.mu_static)

    def margins(self, task: LaydownTask) -> dict[str, np.ndarray]:
        return constraint_margins(task, {"phi": self.phi, "theta": self.theta, "T": self.T,
                                         "F_i": self.F_i, "F_j": self.F_j})

    def at(self, tq) -> dict[str, np.ndarray]:
        """Linear interpolation of the drawn quantities at times ``tq`` (for the animation)."""
        tq = np.asarray(tq, float)
        return {k: np.interp(tq, self.t, getattr(self, k))
                for k in ("x", "l", "phi", "theta", "T", "F_i", "F_j")}


def _is_plan(obj) -> bool:
    return hasattr(obj, "x_jerk") and hasattr(obj, "state_at")


def _plan_series(plan, per_interval: int | None = None) -> _Series:
    if not getattr(plan, "has_trajectory", len(getattr(plan, "t", ())) > 1):
        status = getattr(getattr(plan, "status", None), "value", "?")
        raise ValueError(f"plan has no trajectory to plot (status {status}: "
                         f"{getattr(plan, 'message', '')})")
    tn = np.asarray(plan.t, float)
    n = len(tn) - 1
    m = per_interval or int(np.clip(3000 // max(n, 1), 1, 10))
    frac = np.arange(m) / m
    t = np.concatenate([(tn[:-1, None] + np.diff(tn)[:, None] * frac[None, :]).ravel(),
                        tn[-1:]])
    s = plan.state_at(t)
    task = plan.task
    ev = dynamics.evaluate(task.payload, task.crane.trolley_height, s["x"], s["x_dot"],
                           s["x_ddot"], s["l"], s["l_dot"], s["l_ddot"])
    return _Series("plan", _C_PLAN, task, t, s["x"], s["x_dot"], s["x_ddot"], s["l"],
                   s["l_dot"], s["l_ddot"], tn.copy(), np.asarray(plan.x_jerk, float),
                   np.asarray(plan.l_jerk, float), ev["phi"], ev["theta"], ev["T"], ev["F_i"],
                   ev["F_j"], node_stride=m)


def _profile_series(prof) -> _Series:
    segs = [prof]
    pre = getattr(prof, "preposition", None)
    if pre is not None:
        segs = [pre, prof]
    keys = ("t", "x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot", "phi", "theta", "T", "F_i",
            "F_j")
    cols = {}
    for k in keys:
        parts = [np.asarray(getattr(s, k), float) for s in segs]
        if len(parts) == 2:  # the pre-positioning segment's last sample is the lay-down's first
            parts[0] = parts[0][:-1]
        cols[k] = np.concatenate(parts)
    t = cols["t"]
    if t.size < 2:
        raise ValueError("motor profile has fewer than two samples")
    dt = np.diff(t)
    xj, lj = np.diff(cols["x_ddot"]) / dt, np.diff(cols["l_ddot"]) / dt
    label = "motor profile" + (" (verified)" if getattr(prof, "verified", False) else "")
    return _Series(label, _C_PROF, prof.task, t, cols["x"], cols["x_dot"], cols["x_ddot"],
                   cols["l"], cols["l_dot"], cols["l_ddot"], t, xj, lj, cols["phi"],
                   cols["theta"], cols["T"], cols["F_i"], cols["F_j"],
                   t_laydown=float(np.asarray(prof.t, float)[0]))


def _sources(plan=None, profile=None) -> tuple[list[_Series], LaydownTask]:
    """Series to draw (plan first) and the task whose limits are drawn.

    Either argument may hold either kind of object.  The task is the profile's when a profile
    is given (it is the user's task, which verification checks; the plan may have been made
    for a tightened copy), else the plan's.
    """
    objs = [o for o in (plan, profile) if o is not None]
    if not objs:
        raise ValueError("give a plan, a motor profile, or both")
    plans = [o for o in objs if _is_plan(o)]
    profs = [o for o in objs if not _is_plan(o)]
    if len(plans) > 1 or len(profs) > 1:
        raise ValueError("give at most one plan and one motor profile")
    series = [_plan_series(p) for p in plans] + [_profile_series(p) for p in profs]
    task = (profs[0] if profs else plans[0]).task
    return series, task


# =====================================================================================
# Helpers
# =====================================================================================
def _figure(figsize, nrows=1, ncols=1, **kw):
    fig = Figure(figsize=figsize, layout="constrained")
    axs = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axs


def _finish(fig: Figure, path):
    if path is not None:
        from crane_core.io import atomic_savefig

        atomic_savefig(fig, Path(path), dpi=DPI)
    return fig


def _limit_lines(ax, value, gid, label):
    for sign, tag in ((1.0, "+"), (-1.0, "-")):
        ax.axhline(sign * value, color=_C_LIMIT, ls="--", lw=1.0, gid=f"{gid}:{tag}",
                   label=label if sign > 0 else None)


def _shade_preposition(ax, series: list[_Series]):
    for s in series:
        if s.t[0] < s.t_laydown:
            ax.axvspan(s.t[0], s.t_laydown, color="0.85", alpha=0.5, lw=0,
                       label="pre-positioning")
            return


def _steps(ax, edges, values, **kw):
    """Piecewise-constant values on intervals [edges[k], edges[k+1])."""
    return ax.stairs(values, edges, baseline=None, **kw)


def _style(k: int, n: int) -> dict:
    """Line style of source ``k`` of ``n``: one source plain; plan wide and pale under a thin
    profile when overlaid."""
    if n == 1:
        return {"lw": 1.4}
    return {"lw": 3.2, "alpha": 0.45} if k == 0 else {"lw": 1.0}


def _title_task(task: LaydownTask) -> str:
    return f"{task.name}: m = {task.payload.mass:g} kg, mu = {task.payload.mu_static:g}"


def _mid_time(s: _Series) -> float:
    """Time at which phi is halfway between its start and end values (first crossing)."""
    lay = s.t >= s.t_laydown
    t, phi = s.t[lay], s.phi[lay]
    target = 0.5 * (phi[0] + phi[-1])
    above = np.nonzero((phi - target) * np.sign(phi[-1] - phi[0]) >= 0)[0]
    k = int(above[0]) if above.size else len(t) // 2
    if k == 0:
        return float(t[0])
    p0, p1 = phi[k - 1], phi[k]
    w = 0.0 if p1 == p0 else (target - p0) / (p1 - p0)
    return float(t[k - 1] + w * (t[k] - t[k - 1]))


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
    for ax in (a_mf, a_ma):
        ax.axhline(0.0, color=_C_LIMIT, ls="--", lw=1.0, gid="constraint:zero_margin",
                   label="constraint bound (margin 0)")
    title = f"Forces and margins - {_title_task(task)}"
    if verification is not None:
        _mark_verification(a_mf, a_ma, verification)
        title += (f"\nreplay verification {'PASSED' if verification.passed else 'FAILED'}; "
                  f"{len(verification.unsafe_stops)} stretch(es) with unsafe emergency stops")
    a_f.set_ylabel("force (kN)")
    a_s.set_ylabel("horizontal pivot force (kN)")
    a_th.set_ylabel("cable angle theta (deg)")
    a_mf.set_ylabel("force margin (m g)")
    a_ma.set_ylabel("angle margin (deg)")
    a_ma.set_xlabel("time t (s)")
    for ax in axs[:, 0]:
        _shade_preposition(ax, series)
        ax.grid(alpha=0.3)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=7.5, frameon=False)
    fig.suptitle(title)
    return _finish(fig, path)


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

    lo, hi, _ = env.allowable_bounds(margin, phi, n_scan=121, tol=1e-6)
    return lo, hi


def plot_envelope_trajectory(plan=None, profile=None, table=None, path=None) -> Figure:
    """The lay-down trajectory on the phi-theta allowable map (the paper's Figure 20).

    Built on :func:`laydown_opt.plots.plot_envelope` (static bounds solid, dynamic bounds
    under the motor limits dashed, side-pull band dotted, theta = phi), plus the static
    bounds with the task's force margins (dash-dot) and the trajectory of each source with
    its start, end and a time mark every ~10 % of the duration.  The theta axis is zoomed to
    the trajectory and the side-pull band.

    Parameters
    ----------
    table : EnvelopeTable, optional.  Default ``envelope_table(task, step_deg=0.5)``.
    """
    from .plots import plot_envelope

    series, task = _sources(plan, profile)
    table = _table(task, table)
    fig = plot_envelope(table)
    ax = fig.axes[0]
    d = np.degrees
    lo, hi = _margin_bounds(task, table.phi)
    ax.plot(d(table.phi), d(hi), color="C0", ls="-.", lw=1.0,
            label="static bounds with the task's force margins")
    ax.plot(d(table.phi), np.where(lo > -np.pi / 2 + 1e-6, d(lo), np.nan), color="C0",
            ls="-.", lw=1.0)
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
    ax.set_title(f"Lay-down trajectory on the allowable map (cf. paper Fig. 20): {task.name}")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    return _finish(fig, path)


def plot_surface_trajectory(plan=None, profile=None, table=None, path=None) -> Figure:
    """The lay-down trajectory on the phi-x-l allowable surface (Figure 18).

    Built on :func:`laydown_opt.plots.plot_surface`; the trajectory of each source is drawn
    in (phi, x, l) with start and end markers.
    """
    from .plots import plot_surface

    series, task = _sources(plan, profile)
    table = _table(task, table)
    first = series[0]
    lay = first.t >= first.t_laydown
    fig = plot_surface(table, trajectory=(first.phi[lay], first.x[lay], first.l[lay]))
    ax = fig.axes[0]
    ax.computed_zorder = False  # curves on top of the translucent surface, whatever the view
    ax.lines[-1].set_gid(f"trajectory:{first.label}")
    ax.lines[-1].set_zorder(4)
    ax.lines[-1].set_label(f"trajectory: {first.label}")
    for s in series[1:]:
        m = s.t >= s.t_laydown
        ax.plot(np.degrees(s.phi[m]), s.x[m], s.l[m], color=_C_PROF, lw=1.2, zorder=5,
                gid=f"trajectory:{s.label}", label=f"trajectory: {s.label}")
    pd = np.degrees(first.phi[lay])
    ax.plot([pd[0]], [first.x[lay][0]], [first.l[lay][0]], "s", color="C2", ms=6, zorder=6,
            label="start")
    ax.plot([pd[-1]], [first.x[lay][-1]], [first.l[lay][-1]], "D", color="C3", ms=6,
            zorder=6, label="end")
    ax.set_title(f"Lay-down trajectory on the allowable surface (cf. paper Fig. 18): "
                 f"{task.name}")
    ax.legend(loc="upper left", fontsize=7)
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


# =====================================================================================
# 6. Animation
# =====================================================================================
class _Scene:
    """The animation's figure: crane scene (left), theta and slip utilisation (right).

    ``update(t)`` moves the payload, cable, trolley, cursors and the status text to lay-down
    time ``t`` and returns the artists it changed (for blitting).
    """

    def __init__(self, s: _Series, task: LaydownTask, size_in=_FIG_IN):
        self.s, self.task = s, task
        L, H = task.payload.length, task.crane.trolley_height
        self.L, self.H = L, H
        lay = s.t >= s.t_laydown
        self.t, self.x, self.phi = s.t[lay], s.x[lay], s.phi[lay]
        self.theta = s.theta[lay]
        su = s.slip_utilisation[lay]
        self.su = np.where(np.isfinite(su), su, np.nan)
        fig = Figure(figsize=size_in, dpi=100)
        FigureCanvasAgg(fig)
        gs = fig.add_gridspec(2, 2, width_ratios=[1.35, 1.0], left=0.01, right=0.985,
                              bottom=0.11, top=0.92, wspace=0.2, hspace=0.42)
        ax = fig.add_subplot(gs[:, 0])
        a_th, a_su = fig.add_subplot(gs[0, 1]), fig.add_subplot(gs[1, 1])
        self.fig, self.ax, self.a_th, self.a_su = fig, ax, a_th, a_su
        # --- scene (metres; equal aspect)
        xmin = min(-0.2 * L, float(np.nanmin(self.x)) - 0.1 * L)
        xmax = max(1.1 * L, float(np.nanmax(self.x)) + 0.1 * L)
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(-0.05 * H, 1.08 * H)
        ax.set_aspect("equal", adjustable="box")
        ax.set_axis_off()
        ax.add_patch(Rectangle((xmin, -0.05 * H), xmax - xmin, 0.05 * H, color="0.78", lw=0))
        ax.plot([xmin, xmax], [H + 0.012 * H] * 2, color="0.35", lw=3,
                solid_capstyle="butt")  # crane girder
        ax.plot([0.0], [0.0], "^", color="k", ms=7, zorder=5)
        w = 0.055 * L  # drawn thickness of the payload (the model is the line O-P)
        self.w = w
        ghost = self._payload_xy(self.phi[0])
        ax.add_patch(Polygon(ghost, closed=True, fill=False, ec="0.65", ls=":", lw=0.8))
        px, py = L * np.sin(self.phi), L * np.cos(self.phi)
        ax.plot(px, py, color="C0", lw=0.6, ls=":", alpha=0.8)  # path of P
        ax.plot(self.x, np.full_like(self.x, H), color="C3", lw=0.8, alpha=0.5)  # trolley path
        self.body = ax.add_patch(Polygon(ghost, closed=True, fc="#8fa9c4", ec="#2f4b66",
                                         lw=1.0, zorder=3))
        (self.cable,) = ax.plot([], [], color="k", lw=1.2, zorder=4)
        self.tw = 0.07 * L
        self.trolley = ax.add_patch(Rectangle((0, H), self.tw, 0.035 * H, fc="C3", ec="k",
                                              lw=0.8, zorder=5))
        (self.ptop,) = ax.plot([], [], "o", color="k", ms=3, zorder=6)
        self.txt = fig.text(0.015, 0.015, "", va="bottom", ha="left", fontsize=7.5,
                            family="monospace")
        fig.text(0.01, 0.975, f"{task.name}: lay-down in {self.t[-1] - self.t[0]:.1f} s "
                 f"({s.label})", va="top", ha="left", fontsize=8.5)
        # --- side panels
        sp = math.degrees(task.limits.side_pull)
        a_th.axhspan(-sp, sp, color="C2", alpha=0.12, lw=0)
        for v in (-sp, sp):
            a_th.axhline(v, color=_C_LIMIT, ls="--", lw=0.8)
        a_th.plot(self.t, np.degrees(self.theta), color="C0", lw=1.0)
        a_th.set_ylabel("theta (deg)", fontsize=7.5)
        a_th.set_ylim(-1.5 * sp, 1.5 * sp)
        util = task.margins.friction_utilisation
        a_su.plot(self.t, self.su, color="C1", lw=1.0)
        a_su.axhline(util, color=_C_LIMIT, ls="--", lw=0.8)
        a_su.text(self.t[0], util, f" bound {util:g}", va="bottom", fontsize=6.5,
                  color=_C_LIMIT)
        top = np.nanmax(self.su) if np.isfinite(self.su).any() else 0.0
        a_su.set_ylim(0.0, max(1.05, 1.1 * top))
        a_su.set_ylabel("|F_i| / (mu F_j) (-)", fontsize=7.5)
        a_su.set_xlabel("time t (s)", fontsize=7.5)
        self.cursors = []
        for a in (a_th, a_su):
            a.set_xlim(self.t[0], self.t[-1])
            a.tick_params(labelsize=6.5)
            a.grid(alpha=0.3)
            self.cursors.append(a.axvline(self.t[0], color="k", lw=0.9))
        (self.dot_th,) = a_th.plot([], [], "o", color="C0", ms=4)
        (self.dot_su,) = a_su.plot([], [], "o", color="C1", ms=4)
        a_th.set_title("cable angle from vertical", fontsize=7.5)
        a_su.set_title("slip utilisation at the pivot", fontsize=7.5)

    @property
    def moving(self) -> list:
        return [self.body, self.cable, self.trolley, self.ptop, self.txt, *self.cursors,
                self.dot_th, self.dot_su]

    def _payload_xy(self, phi):
        L, w = self.L, self.w
        u = np.array([math.sin(phi), math.cos(phi)])  # O -> P
        n = np.array([-math.cos(phi), math.sin(phi)])  # to the upper/left side
        return np.array([[0.0, 0.0], L * u, L * u + w * n, w * n])

    def update(self, tq: float) -> list:
        v = self.s.at(tq)
        phi, theta, x = float(v["phi"]), float(v["theta"]), float(v["x"])
        P = self.L * np.array([math.sin(phi), math.cos(phi)])
        self.body.set_xy(self._payload_xy(phi))
        self.cable.set_data([P[0], x], [P[1], self.H])
        self.trolley.set_x(x - self.tw / 2)
        self.ptop.set_data([P[0]], [P[1]])
        su = float(np.interp(tq, self.t, np.where(np.isfinite(self.su), self.su, np.inf)))
        su_txt = f"{su:4.2f}" if np.isfinite(su) else " inf (pivot lifted)"
        self.txt.set_text(
            f"t = {tq - self.t[0]:5.1f} s / {self.t[-1] - self.t[0]:.1f} s   "
            f"phi = {math.degrees(phi):5.1f} deg   theta = {math.degrees(theta):+5.1f} deg\n"
            f"slip utilisation |F_i|/(mu F_j) = {su_txt} "
            f"(bound {self.task.margins.friction_utilisation:g})")
        for c in self.cursors:
            c.set_xdata([tq, tq])
        self.dot_th.set_data([tq], [math.degrees(theta)])
        self.dot_su.set_data([tq], [min(su, self.a_su.get_ylim()[1])])
        return self.moving


class _CanvasPillowWriter(PillowWriter):
    """PillowWriter that grabs the canvas as it is drawn (for blitting) instead of
    re-rendering the whole figure for every frame, and maps every frame onto one shared
    palette (quantised from the first frame): about 10x faster and a smaller file."""

    def setup(self, fig, outfile, dpi=None):
        super().setup(fig, outfile, dpi=dpi)
        self._palette = None

    def grab_frame(self, **savefig_kwargs):
        from PIL import Image

        canvas = self.fig.canvas
        im = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(), "raw",
                              "RGBA", 0, 1).convert("RGB")
        if self._palette is None:
            self._palette = im.quantize(colors=96, method=Image.Quantize.MEDIANCUT)
        self._frames.append(im.quantize(palette=self._palette, dither=Image.Dither.NONE))


def _anim_source(plan, profile) -> tuple[_Series, LaydownTask]:
    series, task = _sources(plan, profile)
    # the profile is what the drives execute: animate it when given
    return series[-1], task


def frame_times(t0: float, t1: float, fps: float = ANIMATION_FPS,
                seconds: float = ANIMATION_SECONDS) -> np.ndarray:
    """Lay-down times (s) shown by the animation's frames: ``round(fps * seconds)`` frames
    evenly from ``t0`` to ``t1`` inclusive (so a lay-down of any length plays in ``seconds``)."""
    n = max(2, int(round(fps * seconds)))
    return np.linspace(t0, t1, n)


def animate_laydown(plan=None, profile=None, path=None, *, fps: float = ANIMATION_FPS,
                    seconds: float = ANIMATION_SECONDS) -> Path:
    """Write an animated GIF of payload, cable and trolley laying down.

    ``round(fps * seconds)`` frames (default 125 at 12.5 fps: 10 s whatever the lay-down's
    duration), :data:`ANIMATION_SIZE_PX` pixels, each with the time stamp and the current
    phi, theta and slip utilisation, beside theta and slip utilisation against time with a
    moving cursor.  The profile is animated when given (it is what the drives execute), else
    the plan; a pre-positioning segment is not shown.  The static background is drawn once
    and the moving artists blitted onto it for every frame, which a
    :class:`~matplotlib.animation.PillowWriter` collects on one shared palette into a
    temporary file in the target directory; the file is then renamed (atomic: a failure
    leaves no file).

    Returns the path written.
    """
    if path is None:
        raise ValueError("animate_laydown needs a path for the GIF")
    path = Path(path)
    tmp = _render_gif_temp(plan, profile, path, fps=fps, seconds=seconds)
    try:
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def _render_gif_temp(plan, profile, path: Path, fps: float, seconds: float) -> Path:
    """Render the GIF to a temporary file beside ``path``; returns the temporary path."""
    if not (math.isfinite(fps) and fps > 0 and math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"fps = {fps!r} and seconds = {seconds!r} must be positive")
    s, task = _anim_source(plan, profile)
    scene = _Scene(s, task)
    times = frame_times(scene.t[0], scene.t[-1], fps, seconds)
    fig, canvas = scene.fig, scene.fig.canvas
    for a in scene.moving:
        a.set_animated(True)
    canvas.draw()  # the static background, once
    background = canvas.copy_from_bbox(fig.bbox)

    def draw_frame(k):
        canvas.restore_region(background)
        for a in scene.update(float(times[k])):
            fig.draw_artist(a)
        return scene.moving

    # FuncAnimation would redraw the whole figure for every frame (twice when saving):
    # drive the PillowWriter directly with the blitted frames instead.
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp.gif")
    os.close(fd)
    try:
        writer = _CanvasPillowWriter(fps=fps)
        writer.setup(fig, tmp, dpi=100)  # not writer.saving(): it would finish() a failed run
        for k in range(len(times)):
            draw_frame(k)
            writer.grab_frame()
        writer.finish()
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return Path(tmp)


def keyframe_time(plan=None, profile=None) -> float:
    """The key frame's time, s: when phi is halfway from its start to its end value."""
    s, _ = _anim_source(plan, profile)
    return _mid_time(s)


def render_keyframe(plan=None, profile=None, t: float | None = None) -> Figure:
    """The animation's frame at time ``t`` (default :func:`keyframe_time`, mid-lay-down).

    Same drawing as the GIF, at 1.5 x its resolution when saved with ``dpi=150``
    (:data:`KEYFRAME_SIZE_PX`); :func:`save_keyframe` does that.
    """
    s, task = _anim_source(plan, profile)
    scene = _Scene(s, task)
    scene.update(_mid_time(s) if t is None else float(np.clip(t, scene.t[0], scene.t[-1])))
    return scene.fig


def _keyframe_png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100 * KEYFRAME_SIZE_PX[0] / ANIMATION_SIZE_PX[0])
    return buf.getvalue()


def save_keyframe(plan=None, profile=None, path=None, t: float | None = None) -> Path:
    """Write the key frame (:func:`render_keyframe`) as a PNG of :data:`KEYFRAME_SIZE_PX`
    pixels, atomically; returns the path."""
    if path is None:
        raise ValueError("save_keyframe needs a path")
    path = Path(path)
    data = _keyframe_png(render_keyframe(plan, profile, t))
    with atomic_write(path, "wb") as fh:
        fh.write(data)
    return path


# =====================================================================================
# 7. Everything, transactionally
# =====================================================================================
def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def save_plan_figures(plan, out_dir, profile=None, verification=None, animate: bool = True
                      ) -> dict[str, Path]:
    """Render every plan figure, then write them all; a failure leaves none of them.

    Parameters
    ----------
    plan : Plan.  A plan with a trajectory (or a MotorProfile, when only that is at hand).
    out_dir : directory, created if missing.
    profile : MotorProfile, optional.  Overlaid on the time plots and the maps, and animated
        instead of the plan; its task supplies the drawn limits.
    verification : Verification, optional (default ``profile.verification``).  Worst margins
        and unsafe-stop stretches on the forces figure.
    animate : bool.  Also render the GIF (the slowest part, a few seconds).

    Returns
    -------
    dict key -> Path of the file written, keys and names as in :data:`FIGURE_FILES`
    (``motors, angles, forces, envelope, surface, keyframe`` and, with ``animate``,
    ``animation``).

    Every PNG is rendered to memory and the GIF to a temporary file in ``out_dir`` before
    anything is written under a final name; each file is then written atomically
    (temporary file, rename).  If rendering fails nothing is written; if a write fails, the
    files already written by this call are removed, and the error propagates.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if verification is None and profile is not None:
        verification = getattr(profile, "verification", None)
    _, task = _sources(plan, profile)
    table = env.envelope_table(task, step_deg=0.5)
    renderers = {
        "motors": lambda: plot_motor_commands(plan, profile),
        "angles": lambda: plot_angles(plan, profile),
        "forces": lambda: plot_forces_margins(plan, profile, verification),
        "envelope": lambda: plot_envelope_trajectory(plan, profile, table),
        "surface": lambda: plot_surface_trajectory(plan, profile, table),
    }
    staged: dict[str, bytes] = {}
    gif_tmp: Path | None = None
    try:
        for name, render in renderers.items():
            staged[name] = _png(render())
        staged["keyframe"] = _keyframe_png(render_keyframe(plan, profile))
        if animate:
            gif_tmp = _render_gif_temp(plan, profile, out / FIGURE_FILES["animation"],
                                       ANIMATION_FPS, ANIMATION_SECONDS)
    except BaseException:
        if gif_tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(gif_tmp)
        raise
    written: dict[str, Path] = {}
    try:
        for name, data in staged.items():
            dest = out / FIGURE_FILES[name]
            with atomic_write(dest, "wb") as fh:
                fh.write(data)
            written[name] = dest
        if gif_tmp is not None:
            dest = out / FIGURE_FILES["animation"]
            os.replace(gif_tmp, dest)
            gif_tmp = None
            written["animation"] = dest
    except BaseException:
        for p in written.values():
            with contextlib.suppress(FileNotFoundError):
                os.unlink(p)
        if gif_tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(gif_tmp)
        raise
    log.info("wrote %d plan figures to %s", len(written), out)
    return written

"""One time series per source (plan or motor profile) and the helpers every plan figure
shares: file names, sizes, the animation's frame rate and longest playing time."""


from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from laydown_opt.config import LaydownTask
from laydown_opt.model import dynamics
from laydown_opt.model.constraints import constraint_margins, slip_utilisation
from laydown_opt.motion import SAMPLE_FIELDS, MotionSamples

log = logging.getLogger(__name__)


FIGURE_FILES = {
    "motors": "plan_motors.png",
    "angles": "plan_angles.png",
    "forces": "plan_forces.png",
    "envelope": "plan_envelope.png",
    "surface": "plan_surface.png",
    "rpm": "plan_rpm.png",
    "keyframe": "laydown_keyframe.png",
    "animation": "laydown.gif",
}
"""File name of each figure written by :func:`save_plan_figures` (key -> name); ``rpm`` only
when the task's ``[drives]`` section gives a wheel or drum diameter."""

DPI = 120
ANIMATION_FPS = 10.0
"""Frames per second of the GIF (100 ms per frame: GIF delays are whole centiseconds)."""
ANIMATION_SECONDS = 20.0
"""Longest playing time of the GIF, s.  A lay-down up to this long plays in real time; a
longer one is sped up by the smallest whole factor that fits (printed on every frame)."""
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
    def samples(self) -> MotionSamples:
        """The drawn motor states as the one motion-sample type."""
        return MotionSamples(*(getattr(self, k) for k in SAMPLE_FIELDS))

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
    ms = MotionSamples(t, *(s[k] for k in SAMPLE_FIELDS[1:]))
    task = plan.task
    ev = dynamics.evaluate(task.payload, task.crane.trolley_height, *ms.arrays()[1:])
    return _Series("plan", _C_PLAN, task, *ms.arrays(), tn.copy(), np.asarray(plan.x_jerk, float),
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
    ms = MotionSamples(*(cols[k] for k in SAMPLE_FIELDS))
    t = ms.t
    if t.size < 2:
        raise ValueError("motor profile has fewer than two samples")
    dt = np.diff(t)
    xj, lj = np.diff(ms.x_ddot) / dt, np.diff(ms.l_ddot) / dt
    label = "motor profile" + (" (verified)" if getattr(prof, "verified", False) else "")
    return _Series(label, _C_PROF, prof.task, *ms.arrays(), t, xj, lj, cols["phi"],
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


"""The lay-down GIF and its key frame: payload, cable and trolley, at real time or at a
stated whole-number speed-up printed on every frame, with the lay-down time stamp."""


from __future__ import annotations

import contextlib
import io
import logging
import math
import os
import tempfile
from pathlib import Path

import numpy as np
from matplotlib.animation import PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle

from crane_core.io import _umask, atomic_write
from laydown_opt.config import LaydownTask
from laydown_opt.figures.series import (
    _C_LIMIT,
    _FIG_IN,
    ANIMATION_FPS,
    ANIMATION_SECONDS,
    ANIMATION_SIZE_PX,
    KEYFRAME_SIZE_PX,
    _mid_time,
    _Series,
    _sources,
)

log = logging.getLogger(__name__)


# =====================================================================================
# 6. Animation
# =====================================================================================
class _Scene:
    """The animation's figure: crane scene (left), theta and slip utilisation (right).

    ``update(t)`` moves the payload, cable, trolley, cursors and the status text to lay-down
    time ``t`` and returns the artists it changed (for blitting).
    """

    def __init__(self, s: _Series, task: LaydownTask, size_in=_FIG_IN, speedup: int = 1):
        self.s, self.task, self.speedup = s, task, int(speedup)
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
        pace = "real time" if self.speedup == 1 else f"{self.speedup}x real time"
        fig.text(0.01, 0.975, f"{task.name}: lay-down in {self.t[-1] - self.t[0]:.1f} s "
                 f"({s.label}), shown at {pace}", va="top", ha="left", fontsize=8.5,
                 gid="animation:title")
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
        pace = "real time" if self.speedup == 1 else f"{self.speedup}x speed"
        self.txt.set_text(
            f"t = {tq - self.t[0]:5.1f} s / {self.t[-1] - self.t[0]:.1f} s ({pace})   "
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


def speedup_for(duration: float, seconds: float = ANIMATION_SECONDS) -> int:
    """The GIF's speed-up: 1 (real time) when the lay-down fits in ``seconds`` of playing
    time, else the smallest whole factor that makes it fit."""
    if not (math.isfinite(duration) and duration >= 0):
        raise ValueError(f"duration = {duration!r} must be a finite number >= 0 (s)")
    return max(1, int(math.ceil(duration / seconds - 1e-9)))


def frame_times(t0: float, t1: float, fps: float = ANIMATION_FPS,
                seconds: float = ANIMATION_SECONDS, speedup: int | None = None) -> np.ndarray:
    """Lay-down times (s) shown by the animation's frames.

    Frame ``k`` shows ``t0 + k * speedup / fps`` and plays at ``k / fps``: the GIF runs at
    ``speedup`` times real time (default :func:`speedup_for`, 1 when the lay-down fits in
    ``seconds``) and lasts ``(t1 - t0) / speedup``; the last frame shows ``t1``.
    """
    k = speedup_for(t1 - t0, seconds) if speedup is None else int(speedup)
    if k < 1:
        raise ValueError(f"speedup = {speedup!r} must be a whole number >= 1")
    step = k / fps
    n = int(math.floor((t1 - t0) / step + 1e-9))
    times = t0 + step * np.arange(n + 1)
    if times[-1] < t1 - 1e-9 or times.size < 2:
        times = np.append(times, t1)
    return times


def animate_laydown(plan=None, profile=None, path=None, *, fps: float = ANIMATION_FPS,
                    seconds: float = ANIMATION_SECONDS) -> Path:
    """Write an animated GIF of payload, cable and trolley laying down.

    At real time when the lay-down lasts at most ``seconds`` (default 20 s), else at the
    smallest whole speed-up that fits (:func:`frame_times`), ``fps`` frames per second of
    playing time; :data:`ANIMATION_SIZE_PX` pixels, each frame with the lay-down time stamp,
    the speed-up and the current phi, theta and slip utilisation, beside theta and slip
    utilisation against time with a moving cursor.  The profile is animated when given (it
    is what the drives execute), else the plan; a pre-positioning segment is not shown.  The
    static background is drawn once and the moving artists blitted onto it for every frame, which a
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
    lay = s.t >= s.t_laydown
    k = speedup_for(float(s.t[lay][-1] - s.t[lay][0]), seconds)
    scene = _Scene(s, task, speedup=k)
    times = frame_times(scene.t[0], scene.t[-1], fps, speedup=k)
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
    lay = s.t >= s.t_laydown
    scene = _Scene(s, task, speedup=speedup_for(float(s.t[lay][-1] - s.t[lay][0])))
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



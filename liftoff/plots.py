"""Figures of a lift: the analogues of the paper's Figures 8, 9 and 10, and a GIF.

* ``fig8_corner_x.png``  horizontal positions of the bottom corners C and D (Figure 8)
* ``fig9_corner_y.png``  vertical positions of the corners (Figure 9a)
* ``fig10_contacts.png`` contact instances of each corner (Figure 10)
* ``liftoff.gif``        side-view animation (payload, sling, hook, hoist cable)

Matplotlib runs with the non-interactive Agg backend; files are written atomically.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from .io_common import gif_frame_indices, write_figures, write_gif_frames

__all__ = ["write_all", "fig_corner_x", "fig_corner_y", "fig_contacts", "write_gif"]

log = logging.getLogger(__name__)

_C, _D = "tab:red", "tab:blue"


class _ObjectOriented:
    """The two pyplot calls this package uses, object-oriented: a :class:`Figure` with its
    own Agg canvas, no global figure manager, and no backend switched in the user's
    process (a notebook keeps its backend)."""

    @staticmethod
    def subplots(*args, figsize=None, **kwargs):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize)
        FigureCanvasAgg(fig)
        return fig, fig.subplots(*args, **kwargs)

    from matplotlib.lines import Line2D  # noqa: E402  (artist classes pyplot re-exports)
    from matplotlib.patches import Rectangle  # noqa: E402

    @staticmethod
    def figure(figsize=None, **kwargs):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize, **kwargs)
        FigureCanvasAgg(fig)
        return fig

    @staticmethod
    def close(fig) -> None:  # nothing global to release
        return None


def _plt():
    return _ObjectOriented


def _mark_liftoff(ax, res):
    tl = res.liftoff_time()
    if tl is not None:
        ax.axvline(tl, color="0.5", ls="--", lw=0.8)
        ax.text(tl, ax.get_ylim()[1], " lift-off", va="top", ha="left", fontsize=8, color="0.4")


def _title(res, what):
    sc = res.scenario
    return (f"{what} (offset {sc.offset:g} m, hang height {100 * sc.lift_height:g} cm, "
            f"{sc.friction.law} friction)")


def fig_corner_x(res):
    """Figure 8 analogue: corner x against time."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(res.t, res["corner_c_x"], color=_C, label="corner C (right)")
    ax.plot(res.t, res["corner_d_x"], color=_D, label="corner D (left)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("horizontal position x (m)")
    ax.set_title(_title(res, "Bottom corners, horizontal"), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    _mark_liftoff(ax, res)
    fig.tight_layout()
    return fig


def fig_corner_y(res):
    """Figure 9a analogue: corner y against time (ground at 0)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(res.t, 100 * res["corner_c_y"], color=_C, label="corner C (right)")
    ax.plot(res.t, 100 * res["corner_d_y"], color=_D, label="corner D (left)")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("vertical position y (cm)")
    ax.set_title(_title(res, "Bottom corners, vertical"), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    _mark_liftoff(ax, res)
    fig.tight_layout()
    return fig


def fig_contacts(res):
    """Figure 10 analogue: contact instances (bars where a corner touches the ground)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 2.6))
    tl = res.contact_timeline()
    for row, (k, color) in enumerate((("C", _C), ("D", _D))):
        spans = [(a, max(b - a, 0.01)) for a, b in tl[k]]
        ax.broken_barh(spans, (row - 0.35, 0.7), color=color)
    ax.set_yticks([0, 1], ["corner C", "corner D"])
    ax.set_ylim(-0.7, 1.7)
    ax.set_xlim(res.t[0], res.t[-1])
    ax.set_xlabel("time (s)")
    ax.set_title(_title(res, "Contact instances"), fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    _mark_liftoff(ax, res)
    fig.tight_layout()
    return fig


def write_gif(res, path, fps: int = 10, speedup: float = 2.0, dpi: int = 50) -> Path:
    """Side-view animation as GIF (matplotlib frames assembled with pillow).

    ``speedup`` simulated seconds per real second; ``fps`` frames per second.
    """
    plt = _plt()
    sc = res.scenario
    t = res.t
    idx = gif_frame_indices(t, fps, speedup)
    w, h = sc.payload.width / 2, sc.payload.height / 2
    a = sc.payload.attach_half_span
    body = np.array([[w, -h], [w, h], [-w, h], [-w, -h], [w, -h]])
    H = sc.crane.trolley_height
    xs = np.concatenate([res["corner_c_x"], res["corner_d_x"], res["hook_x"], [0.0]])
    xlo, xhi = np.nanmin(xs) - 0.4, np.nanmax(xs) + 0.4
    fig, ax = plt.subplots(figsize=(5, 5 * min(1.6, (H + 0.3) / max(xhi - xlo, 1e-3))))
    ax.axhline(0.0, color="saddlebrown", lw=2)
    ax.set_xlim(xlo, xhi)
    ax.set_ylim(-0.1, H + 0.2)
    ax.set_aspect("equal")
    (box,) = ax.fill(body[:, 0], body[:, 1], color="0.75", ec="k")
    legs = [ax.plot([], [], lw=1)[0] for _ in range(2)]
    (hoist,) = ax.plot([], [], color="k", lw=1)
    (hook,) = ax.plot([], [], "o", color="goldenrod", ms=6)
    (trolley,) = ax.plot([], [], color="k", lw=4)
    corners = {k: ax.plot([], [], "o", color=col)[0] for k, col in (("c", _C), ("d", _D))}
    title = ax.set_title("", fontsize=9)

    def draw(i):
        x, y, al = res["payload_x"][i], res["payload_y"][i], res["tilt"][i]
        c, s = np.cos(al), np.sin(al)
        R = np.array([[c, -s], [s, c]])
        box.set_xy(body @ R.T + [x, y])
        att = np.array([[a, h], [-a, h]]) @ R.T + [x, y]
        hx, hy, xt = res["hook_x"][i], res["hook_y"][i], res["trolley_x"][i]
        for k, (ax_, ay_) in enumerate(att):
            taut = res[f"rigging_{k + 1}"][i] > 0
            legs[k].set_data([ax_, hx], [ay_, hy])
            legs[k].set_color("k" if taut else "0.6")
            legs[k].set_linestyle("-" if taut else ":")
        hoist.set_data([xt, hx], [H, hy])
        hook.set_data([hx], [hy])
        trolley.set_data([xt - 0.15, xt + 0.15], [H, H])
        for k, art in corners.items():
            on = res[f"corner_{k}_y"][i] <= 0
            art.set_data([res[f"corner_{k}_x"][i]], [res[f"corner_{k}_y"][i]])
            art.set_markersize(8 if on else 4)
        title.set_text(f"t = {t[i]:5.2f} s")

    return write_gif_frames(fig, idx, draw, path, fps, dpi)


def write_all(res, out_dir: Path, animation: bool = True) -> dict[str, Path]:
    """Write every figure of ``res`` into ``out_dir``; returns {name: path}."""
    return write_figures(res, out_dir, (("fig8_corner_x", fig_corner_x),
                                        ("fig9_corner_y", fig_corner_y),
                                        ("fig10_contacts", fig_contacts)), dpi=120,
                         gif=("animation", "liftoff.gif", write_gif) if animation else None)

"""Figures of a 3-D lift: top view, side views, corner heights and contacts, and a GIF.

* ``top_view.png``       plan view (x right, z down the page as seen from above; y up
                         out of it): centre, corner and hook paths, the box at t = 0,
                         lift-off and the end, the pulley
* ``side_views.png``     x-y (looking along -z) and z-y (looking along +x)
* ``corner_heights.png`` the four corner heights against time, with contact bars
* ``liftoff3d.gif``      animation of an orthographic projection of the 3-D scene

Matplotlib runs with the Agg backend (not forced); files are written atomically.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..io_common import gif_frame_indices, write_figures, write_gif_frames
from .dynamics import leg_names
from .params import CORNER_NAMES

__all__ = ["write_all", "fig_top_view", "fig_side_views", "fig_corner_heights", "write_gif"]

COLORS = {"cp": "tab:red", "cm": "tab:orange", "dp": "tab:blue", "dm": "tab:cyan"}
LABELS = {"cp": "C+ (+x, +z)", "cm": "C- (+x, -z)", "dp": "D+ (-x, +z)", "dm": "D- (-x, -z)"}


def _plt():
    """Object-oriented figures (no pyplot state, no backend switch): liftoff.plots' shim."""
    from ..plots import _plt as planar_plt

    return planar_plt()


def _title(res, what):
    sc = res.scenario
    ox, oz = sc.offset
    return (f"{what} (offset [{ox:g}, {oz:g}] m, hang height {100 * sc.lift_height:g} cm, "
            f"{sc.friction.law}, control {sc.control.mode})")


def _rotmats(res, idx):
    """Rotation matrices (body -> world) at sample indices, from the state quaternion."""
    q = res.states[idx, 3:7]
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], 1)


def _box_vertices(sc):
    p = sc.payload
    w2, h2, d2 = p.width / 2, p.height / 2, p.depth / 2
    return np.array([[sx * w2, sy * h2, sz * d2] for sx in (1, -1) for sy in (1, -1)
                     for sz in (1, -1)])


_EDGES = [(i, j) for i in range(8) for j in range(i + 1, 8)
          if bin(i ^ j).count("1") == 1]


def _key_indices(res):
    tl = res.liftoff_time()
    out = [("t = 0", 0)]
    if tl is not None:
        out.append((f"lift-off {tl:.2f} s", min(int(np.searchsorted(res.t, tl)), res.t.size - 1)))
    out.append((f"t = {res.t[-1]:.0f} s", res.t.size - 1))
    return out


def fig_top_view(res):
    """Plan view: x to the right, z downwards on the page (looking down the y axis)."""
    plt = _plt()
    sc = res.scenario
    fig, ax = plt.subplots(figsize=(6.5, 6))
    for c in CORNER_NAMES:
        ax.plot(res[f"corner_{c}_x"], res[f"corner_{c}_z"], color=COLORS[c], lw=0.8,
                label=LABELS[c])
    ax.plot(res["payload_x"], res["payload_z"], color="k", lw=1.2, label="centre of mass")
    ax.plot(res["hook_x"], res["hook_z"], color="goldenrod", lw=0.8, label="hook")
    ax.plot(res["trolley_x"], res["trolley_z"], color="k", lw=3, alpha=0.5)
    ax.plot(res["trolley_x"][-1:], res["trolley_z"][-1:], "s", color="k", label="pulley")
    V = _box_vertices(sc)
    bottom = [i for i in range(8) if V[i, 1] < 0]
    order = [bottom[k] for k in (0, 1, 3, 2, 0)]
    for (lab, i), ls in zip(_key_indices(res), ("-", "--", ":")):
        R = _rotmats(res, [i])[0]
        P = V @ R.T + res.states[i, 0:3]
        ax.plot(P[order, 0], P[order, 2], color="0.3", ls=ls, lw=1, label=f"box, {lab}")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.invert_yaxis()
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    m = res.metrics()
    ax.set_title(_title(res, "Top view") + f"\nslide {1000 * m['slide_distance_m']:.0f} mm at "
                 f"{m['slide_direction_deg']:.1f} deg, yaw at lift-off "
                 f"{m['yaw_at_liftoff_deg']:.2f} deg", fontsize=8)
    return fig


def fig_side_views(res):
    """x-y (seen along -z) and z-y (seen along +x) views of corners, centre and hook."""
    plt = _plt()
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, h, lab in ((axs[0], "x", "x (m)"), (axs[1], "z", "z (m)")):
        for c in CORNER_NAMES:
            ax.plot(res[f"corner_{c}_{h}"], res[f"corner_{c}_y"], color=COLORS[c], lw=0.8,
                    label=LABELS[c])
        ax.plot(res[f"payload_{h}"], res["payload_y"], color="k", lw=1, label="centre")
        ax.plot(res[f"hook_{h}"], res["hook_y"], color="goldenrod", lw=0.8, label="hook")
        ax.axhline(0.0, color="saddlebrown", lw=1.5)
        ax.set_xlabel(lab)
        ax.set_ylabel("height y (m)")
        ax.grid(alpha=0.3)
    axs[0].set_title("side view x-y", fontsize=9)
    axs[1].set_title("side view z-y", fontsize=9)
    axs[1].legend(fontsize=7, loc="upper right")
    fig.suptitle(_title(res, "Side views"), fontsize=9)
    fig.tight_layout()
    return fig


def fig_corner_heights(res):
    """Heights of the four bottom corners against time, and their contact bars."""
    plt = _plt()
    fig, (ax, axc) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1.2]})
    for c in CORNER_NAMES:
        ax.plot(res.t, 1000 * res[f"corner_{c}_y"], color=COLORS[c], lw=0.8, label=LABELS[c])
    ax.axhline(0.0, color="saddlebrown", lw=1)
    ax.set_ylabel("corner height (mm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    tl = res.liftoff_time()
    if tl is not None:
        for a in (ax, axc):
            a.axvline(tl, color="0.5", ls="--", lw=0.8)
    for k, (c, iv) in enumerate(res.contact_timeline().items()):
        axc.broken_barh([(a, b - a) for a, b in iv], (k - 0.35, 0.7), color=COLORS[c])
    axc.set_yticks(range(4), [LABELS[c].split()[0] for c in CORNER_NAMES])
    axc.set_xlabel("time (s)")
    axc.set_ylabel("contact")
    seq = res.metrics()["contact_sequence"]
    ax.set_title(_title(res, "Corner heights") + "\ntouch-downs after lift-off: "
                 + (" ".join(LABELS[c].split()[0] for c in seq[:16]) or "none")
                 + (" ..." if len(seq) > 16 else ""), fontsize=8)
    fig.tight_layout()
    return fig


def _projector(az_deg=-50.0, el_deg=22.0):
    """Orthographic projection of world (x, y up, z) to the picture plane."""
    az, el = math.radians(az_deg), math.radians(el_deg)
    # camera looks along -d; right vector e1 horizontal, e2 = up in the picture
    d = np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])
    e1 = np.array([math.cos(az), 0.0, -math.sin(az)])
    e2 = np.cross(d, e1)
    return np.stack([e1, e2], 1)


def write_gif(res, path, fps: int = 10, speedup: float = 2.0, dpi: int = 50) -> Path:
    """Animation of the 3-D scene in an orthographic projection (GIF via pillow)."""
    plt = _plt()
    sc = res.scenario
    t = res.t
    idx = gif_frame_indices(t, fps, speedup)
    Pm = _projector()
    V = _box_vertices(sc)
    H = sc.crane.trolley_height
    att = [(a, sc.payload.height / 2, b) for a, b in sc.rigging.attachments()]
    legs = leg_names(sc.rigging.legs)
    # view limits from everything that moves
    pts = np.concatenate([np.column_stack([res[f"corner_{c}_x"], res[f"corner_{c}_y"],
                                           res[f"corner_{c}_z"]]) for c in CORNER_NAMES]
                         + [np.column_stack([res["trolley_x"], np.full(t.size, H),
                                             res["trolley_z"]])])
    ext = pts @ Pm
    lo, hi = ext.min(0) - 0.4, ext.max(0) + 0.4
    fig, ax = plt.subplots(figsize=(5.5, 5.5 * min(1.5, (hi[1] - lo[1]) / (hi[0] - lo[0]))))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.axis("off")
    # ground grid around the lift
    gx = np.linspace(pts[:, 0].min() - 0.5, pts[:, 0].max() + 0.5, 7)
    gz = np.linspace(pts[:, 2].min() - 0.5, pts[:, 2].max() + 0.5, 7)
    for x in gx:
        seg = np.array([[x, 0, gz[0]], [x, 0, gz[-1]]]) @ Pm
        ax.plot(seg[:, 0], seg[:, 1], color="0.85", lw=0.6)
    for z in gz:
        seg = np.array([[gx[0], 0, z], [gx[-1], 0, z]]) @ Pm
        ax.plot(seg[:, 0], seg[:, 1], color="0.85", lw=0.6)
    edges = [ax.plot([], [], color="0.25", lw=1.2)[0] for _ in _EDGES]
    leg_art = [ax.plot([], [], lw=1)[0] for _ in legs]
    (rope,) = ax.plot([], [], color="k", lw=1)
    (hook,) = ax.plot([], [], "o", color="goldenrod", ms=6)
    (trolley,) = ax.plot([], [], "s", color="k", ms=7)
    cart = {c: ax.plot([], [], "o", color=COLORS[c])[0] for c in CORNER_NAMES}
    (trace,) = ax.plot([], [], color="k", lw=0.6, alpha=0.5)
    cen = res.states[:, 0:3].copy()
    cen[:, 1] = 0.0
    cen_p = cen @ Pm
    title = ax.set_title("", fontsize=8)
    Rs = dict(zip(idx.tolist(), _rotmats(res, idx)))

    def draw(i):
        R, r = Rs[i], res.states[i, 0:3]
        P = (V @ R.T + r) @ Pm
        for art, (a, b) in zip(edges, _EDGES):
            art.set_data(P[[a, b], 0], P[[a, b], 1])
        h3 = np.array([res["hook_x"][i], res["hook_y"][i], res["hook_z"][i]])
        hp = h3 @ Pm
        tp = np.array([res["trolley_x"][i], H, res["trolley_z"][i]]) @ Pm
        for art, j, a in zip(leg_art, legs, att):
            ap = (np.array(a) @ R.T + r) @ Pm
            taut = res[f"sling_{j}"][i] > 0
            art.set_data([ap[0], hp[0]], [ap[1], hp[1]])
            art.set_color("k" if taut else "0.6")
            art.set_linestyle("-" if taut else ":")
        rope.set_data([tp[0], hp[0]], [tp[1], hp[1]])
        hook.set_data([hp[0]], [hp[1]])
        trolley.set_data([tp[0]], [tp[1]])
        for c, art in cart.items():
            cp = np.array([res[f"corner_{c}_x"][i], res[f"corner_{c}_y"][i],
                           res[f"corner_{c}_z"][i]]) @ Pm
            art.set_data([cp[0]], [cp[1]])
            art.set_markersize(8 if res[f"corner_{c}_y"][i] <= 0 else 3)
        trace.set_data(cen_p[: i + 1, 0], cen_p[: i + 1, 1])
        title.set_text(f"t = {t[i]:5.2f} s   yaw {math.degrees(res['yaw'][i]):6.2f} deg")

    return write_gif_frames(fig, idx, draw, path, fps, dpi)


def write_all(res, out_dir: Path, animation: bool = True) -> dict[str, Path]:
    """Write every figure of ``res`` into ``out_dir``; returns {name: path}."""
    return write_figures(res, out_dir, (("top_view", fig_top_view),
                                        ("side_views", fig_side_views),
                                        ("corner_heights", fig_corner_heights)), dpi=110,
                         gif=("animation", "liftoff3d.gif", write_gif) if animation else None)

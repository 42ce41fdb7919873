"""Figures of the lay-down envelope (paper Figures 15a, 15b, 17, 18) and a plan overview.

Every function returns a matplotlib ``Figure`` (Agg backend, no display needed) and, when
``path`` is given, also saves it as PNG with :func:`crane_core.io.atomic_savefig`.  Angles
are plotted in degrees and forces in newtons; the physics comes from
:mod:`laydown_opt.model.envelope` and :mod:`laydown_opt.model.dynamics`, never from here.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from crane_core.io import atomic_savefig
from laydown_opt.config import G, Payload
from laydown_opt.model import envelope as env
from laydown_opt.model.dynamics import static_forces
from laydown_opt.model.geometry import config_from_angles

__all__ = ["plot_forces", "plot_slip_ratio", "plot_envelope", "plot_surface",
           "FIGURE_NAMES"]

FIGURE_NAMES = {"15a": "fig15a_forces.png", "15b": "fig15b_slip_ratio.png",
                "17": "fig17_envelope.png", "18": "fig18_surface.png"}
"""File names the ``envelope`` command gives the four figures."""

DPI = 120


def _new(figsize=(7.0, 4.5), **kw) -> tuple[Figure, object]:
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot(**kw)
    return fig, ax


def _finish(fig: Figure, path):
    if path is not None:
        atomic_savefig(fig, Path(path), dpi=DPI)
    return fig


def _theta_axis(phi: float, n: int = 1200) -> np.ndarray:
    """Cable angles from -90 deg to just below phi (stable branch), rad."""
    return np.linspace(math.radians(-89.5), phi - math.radians(0.25), n)


def _vline(ax, theta, label, color, ls="--"):
    if theta is not None and np.isfinite(theta):
        ax.axvline(math.degrees(theta), color=color, ls=ls, lw=1.0,
                   label=f"{label} = {math.degrees(theta):.2f} deg")


def plot_forces(payload: Payload, phi: float = math.radians(10.0), path=None) -> Figure:
    """Figure 15a: static T, F_i, F_j (N) against the cable angle theta at payload angle phi.

    Parameters
    ----------
    payload : Payload
    phi : float, rad.  Payload angle (default 10 deg, as in the paper).
    path : optional PNG path.
    """
    theta = _theta_axis(phi)
    f = static_forces(payload, phi, theta)
    mg = payload.mass * G
    fig, ax = _new()
    td = np.degrees(theta)
    ax.plot(td, f["T"], label="T (cable tension)", color="C0")
    ax.plot(td, f["F_i"], label="F_i (pivot, horizontal)", color="C1")
    ax.plot(td, f["F_j"], label="F_j (pivot, vertical)", color="C2")
    ax.axhline(0.0, color="k", lw=0.6)
    _vline(ax, env.theta_c(phi, payload.rho), "theta_c", "C3")
    ax.set_ylim(-1.5 * mg, 2.5 * mg)
    ax.set_xlim(-90.0, math.degrees(phi))
    ax.set_xlabel("cable angle theta (deg)")
    ax.set_ylabel("force (N)")
    ax.set_title(f"Static forces at phi = {math.degrees(phi):.1f} deg "
                 f"(m = {payload.mass:g} kg, m g = {mg:.0f} N)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    return _finish(fig, path)


def plot_slip_ratio(payload: Payload, phi: float = math.radians(10.0), path=None) -> Figure:
    """Figure 15b: |F_i| / F_j against theta at phi, with mu and theta_c, theta_mu1, theta_mu2.

    Where F_j <= 0 (theta > theta_c) the pivot has lifted and the ratio has no meaning; it is
    not drawn there.  theta_mu1 is marked only where it exists (tan phi > mu / rho).
    """
    mu, rho = payload.mu_static, payload.rho
    theta = _theta_axis(phi)
    f = static_forces(payload, phi, theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(f["F_j"] > 0, np.abs(f["F_i"]) / f["F_j"], np.nan)
    fig, ax = _new()
    ax.plot(np.degrees(theta), ratio, color="C0", label="|F_i| / F_j (static)")
    ax.axhline(mu, color="k", ls=":", label=f"mu_static = {mu:g}")
    _vline(ax, env.theta_c(phi, rho), "theta_c", "C3")
    _vline(ax, env.theta_mu2(phi, mu, rho), "theta_mu2", "C2")
    t1 = float(env.theta_mu1(phi, mu, rho))
    if np.isnan(t1):
        ax.plot([], [], " ", label="theta_mu1: none (tan phi <= mu / rho)")
    else:
        _vline(ax, t1, "theta_mu1", "C1")
    ax.set_ylim(0.0, 3.0 * mu)
    ax.set_xlim(-90.0, math.degrees(phi))
    ax.set_xlabel("cable angle theta (deg)")
    ax.set_ylabel("|F_i| / F_j (-)")
    ax.set_title(f"Pivot force ratio at phi = {math.degrees(phi):.1f} deg "
                 "(slips where the ratio exceeds mu)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    return _finish(fig, path)


def plot_envelope(table: env.EnvelopeTable, path=None, trajectory=None,
                  dynamic: bool = True) -> Figure:
    """Figure 17: allowable region in the phi-theta plane.

    Static boundaries (closed forms, solid), dynamic boundaries under the motor limit box
    (dashed; ``dynamic=False`` leaves them out), the side-pull band ``|theta| <= side_pull``
    (dotted) and the stable-branch limit theta = phi.  ``trajectory`` : optional
    ``(phi, theta)`` arrays in rad to overlay.

    The dynamic boundary is the worst case over every velocity and acceleration in the
    limit box at once (docs/ARCHITECTURE.md): a sufficient condition, not what the planner
    enforces, so a valid plan may cross it (the plan's own map draws the enforced bounds).
    """
    d = np.degrees
    phi = d(table.phi)
    lo, hi = d(table.theta_min), d(table.theta_max)
    fig, ax = _new((7.5, 5.0))
    ax.fill_between(phi, lo, hi, color="C0", alpha=0.15, label="statically allowable")
    ax.plot(phi, hi, color="C0", lw=1.5, label="static bounds (theta_mu1, theta_mu2)")
    ax.plot(phi, np.where(lo > -90.0, lo, np.nan), color="C0", lw=1.5)
    if dynamic:
        ax.plot(phi, d(table.theta_max_dynamic), color="C3", ls="--", lw=1.3,
                label="dynamic bounds (worst case, all motor limits at once)")
        ax.plot(phi, np.where(table.theta_min_dynamic > -np.pi / 2 + 1e-9,
                              d(table.theta_min_dynamic), np.nan), color="C3", ls="--",
                lw=1.3)
    sp = d(table.side_pull)
    ax.axhspan(-sp, sp, color="C2", alpha=0.10)
    ax.axhline(sp, color="C2", ls=":", lw=1.3, label=f"side-pull band |theta| <= {sp:g} deg")
    ax.axhline(-sp, color="C2", ls=":", lw=1.3)
    ax.plot(phi, phi, color="0.5", lw=0.8, label="theta = phi (unstable above)")
    if trajectory is not None:
        ax.plot(d(np.asarray(trajectory[0])), d(np.asarray(trajectory[1])), color="k", lw=1.5,
                label="trajectory")
    ax.set_xlim(phi[0], phi[-1])
    ax.set_ylim(-90.0, 90.0)
    ax.set_xlabel("payload angle phi (deg)")
    ax.set_ylabel("cable angle theta (deg)")
    title = "Allowable configurations"
    if table.task is not None:
        title += f": {table.task.name} (mu = {table.task.payload.mu_static:g})"
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    return _finish(fig, path)


def plot_surface(table: env.EnvelopeTable, path=None, trajectory=None, n_theta: int = 30,
                 theta_floor: float = math.radians(-45.0)) -> Figure:
    """Figure 18: the allowable configurations as a surface in phi-x-l space.

    The static allowable interval, cut off below at ``theta_floor`` (default -45 deg: an
    unbounded interval would run to x = -infinity), is mapped through eq. (8) to trolley
    position x and cable length l and shaded by theta.  The static upper bound, the lower
    bound where it exists, and the side-pull limits ``theta = +-side_pull`` are drawn as
    curves.  ``trajectory`` : optional ``(phi, x, l)`` arrays (rad, m, m) to overlay.
    Needs ``table.task`` for L and H.
    """
    if table.task is None:
        raise ValueError("plot_surface needs an EnvelopeTable built from a task (L and H)")
    L, H = table.task.payload.length, table.task.crane.trolley_height
    n = len(table.phi)
    lo = np.maximum(table.theta_min, theta_floor)
    hi = table.theta_max
    ok = lo <= hi
    s = np.linspace(0.0, 1.0, n_theta)[None, :]
    phi = np.broadcast_to(table.phi[:, None], (n, n_theta))
    theta = np.where(ok[:, None], lo[:, None] + (hi - lo)[:, None] * s, 0.0)
    x, l = config_from_angles(phi, theta, L, H)
    x, l = np.where(ok[:, None], x, np.nan), np.where(ok[:, None], l, np.nan)
    fig = Figure(figsize=(8.0, 6.5), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    pd = np.degrees(phi)
    norm = matplotlib.colors.Normalize(np.degrees(theta_floor), np.degrees(np.nanmax(hi)))
    cmap = matplotlib.colormaps["viridis"]
    ax.plot_surface(pd, x, l, facecolors=cmap(norm(np.degrees(theta))), alpha=0.55,
                    linewidth=0, antialiased=True, shade=False)
    ax.plot(pd[:, -1], x[:, -1], l[:, -1], color="C3", lw=1.8,
            label="static upper bound (theta_mu2)")
    bounded = table.theta_min >= theta_floor
    if bounded.any():
        xb, lb = config_from_angles(table.phi[bounded], table.theta_min[bounded], L, H)
        ax.plot(np.degrees(table.phi[bounded]), xb, lb, color="C0", lw=1.8,
                label="static lower bound (theta_mu1)")
    for sign in (1.0, -1.0):
        th = np.full(n, sign * table.side_pull)
        inside = (th <= hi) & (th >= table.theta_min)
        xs, ls = config_from_angles(table.phi, np.minimum(th, table.phi - 1e-6), L, H)
        ax.plot(np.degrees(table.phi), np.where(inside, xs, np.nan), np.where(inside, ls, np.nan),
                color="C2", ls=":", lw=1.5,
                label=f"side-pull limit |theta| = {math.degrees(table.side_pull):g} deg"
                if sign > 0 else None)
    if trajectory is not None:
        ax.plot(np.degrees(np.asarray(trajectory[0])), trajectory[1], trajectory[2],
                color="k", lw=2.0, label="trajectory")
    sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, shrink=0.6, pad=0.08, label="cable angle theta (deg)")
    ax.set_xlabel("payload angle phi (deg)")
    ax.set_ylabel("trolley position x (m)")
    ax.set_zlabel("cable length l (m)")
    ax.set_title(f"Allowable static configurations (theta >= {math.degrees(theta_floor):g} deg "
                 "shown)")
    ax.legend(loc="upper left", fontsize=8)
    ax.view_init(elev=25, azim=-60)
    return _finish(fig, path)

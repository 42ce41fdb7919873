"""A rigger's hazard chart of off-centred lifts: rope angle at lift x hoist speed.

:func:`hazard_sweep` runs :func:`liftoff.sweep.sweep` over the hoist rope's angle from
vertical when the lift starts (``rope_angle_deg``: offset over rope height, see
:func:`liftoff.dynamics.rope_drop`) and the hoist speed, plus any further axes (hook
mass, payload mass, friction ...), which the chart reduces to their worst case.
:func:`hazard_chart` draws one figure: on the left the safe region (every metric below
its threshold) shaded, with each threshold as a labelled contour; on the right one
panel per metric with its value in its unit and its threshold contour.

Metrics and default thresholds (:class:`HazardThresholds`; assumptions a site should
replace by its own rules):

============================  =========  ==============================================
metric                        threshold  why
============================  =========  ==============================================
slide before lift-off         100 mm     a load that moves more than a hand's width
                                         before it lifts can trap a foot or a hand
peak drag speed               0.1 m/s    faster than a person reacts to a load creeping
swing after lift-off          100 mm     max |x_payload - x_trolley| once it hangs
tip angle                     5 deg      max |tilt| over the lift (tipping when dragged)
peak rigging tension          1.25 x     over the static leg tension (a sling's dynamic
                                         allowance)
peak ground force             5 x m g    contact-law dependent (scales with the assumed
                                         ground damping, see docs/liftoff.md)
============================  =========  ==============================================
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Mapping

import numpy as np

from crane_core.config import ConfigError
from crane_core.config import in_range as _in_range

from .params import LiftScenario

__all__ = ["HazardThresholds", "CHART_METRICS", "hazard_sweep", "hazard_chart",
           "safe_mask", "write_chart"]


@dataclass(frozen=True)
class HazardThresholds:
    """Largest acceptable value of each hazard metric (validated; CLI ``--threshold``).

    slide_m : m, (0, 10], default 0.1.  Slide of the payload before lift-off.
    drag_speed_m_s : m/s, (0, 10], default 0.1.  Peak horizontal speed before lift-off.
    swing_m : m, (0, 10], default 0.1.  Max |x_payload - x_trolley| after lift-off.
    tilt_deg : deg, (0, 90], default 5.  Max |tilt| over the lift.
    rigging_factor : (1, 100], default 1.25.  Peak sling tension / static leg tension.
    ground_factor : (0, 1000], default 5.  Peak ground force / payload weight.
    """

    slide_m: float = 0.1
    drag_speed_m_s: float = 0.1
    swing_m: float = 0.1
    tilt_deg: float = 5.0
    rigging_factor: float = 1.25
    ground_factor: float = 5.0

    def __post_init__(self):
        ranges = {"slide_m": (0, 10, "m"), "drag_speed_m_s": (0, 10, "m/s"),
                  "swing_m": (0, 10, "m"), "tilt_deg": (0, 90, "deg"),
                  "rigging_factor": (1, 100, ""), "ground_factor": (0, 1000, "")}
        for name, (lo, hi, unit) in ranges.items():
            object.__setattr__(self, name, _in_range(f"chart.threshold.{name}",
                                                     getattr(self, name), lo, hi, unit))

    @classmethod
    def from_dict(cls, data: Mapping[str, float]) -> "HazardThresholds":
        """From ``{name: value}`` (names as the fields); unknown names are a ConfigError."""
        names = [f.name for f in fields(cls)]
        for k, v in data.items():
            if k not in names:
                raise ConfigError(f"chart.threshold.{k}", v,
                                  "unknown threshold; valid: " + ", ".join(names))
        return cls(**dict(data))

    def to_dict(self) -> dict:
        return asdict(self)


CHART_METRICS = (
    # (sweep column, threshold field, scale to the unit shown, label, unit)
    ("slide_distance_m", "slide_m", 1e3, "slide before lift-off", "mm"),
    ("peak_drag_speed_m_s", "drag_speed_m_s", 1.0, "peak drag speed", "m/s"),
    ("swing_after_liftoff_m", "swing_m", 1e3, "swing after lift-off", "mm"),
    ("max_tilt_deg", "tilt_deg", 1.0, "tip angle", "deg"),
    ("rigging_dynamic_factor", "rigging_factor", 1.0, "peak sling tension / static", "x"),
    ("ground_force_factor", "ground_factor", 1.0,
     "peak ground force / weight (contact-law dependent)", "x"),
)
"""Metrics of the chart, in panel order."""


def hazard_sweep(base: LiftScenario, angles_deg, speeds, extra: Mapping | None = None,
                 **sweep_kw):
    """Sweep ``rope_angle_deg`` x ``hoist_speed`` (then the ``extra`` axes) on ``base``.

    ``sweep_kw`` go to :func:`liftoff.sweep.sweep` (executor, workers, t_end,
    output_rate_hz, progress ...).  Returns the :class:`liftoff.sweep.SweepResult`.
    """
    from .sweep import sweep

    grid = {"rope_angle_deg": list(angles_deg), "hoist_speed": list(speeds)}
    for k, v in (extra or {}).items():
        if k in grid or k == "offset":
            raise ConfigError(f"sweep grid '{k}'", v, "is an axis of the chart already "
                              "(rope_angle_deg sets the offset)")
        grid[k] = v
    return sweep(base, grid, **sweep_kw)


def _table(res, column, scale):
    xs, ys, Z = res.pivot(column, "rope_angle_deg", "hoist_speed", reduce="max")
    return np.asarray(xs, float), np.asarray(ys, float), Z * scale


def safe_mask(res, thresholds: HazardThresholds | None = None) -> np.ndarray:
    """Boolean (n_speeds, n_angles): every metric below its threshold (worst case over
    the other axes; a missing value, e.g. no lift-off, counts as unsafe)."""
    th = thresholds or HazardThresholds()
    safe = None
    for col, tf, _, _, _ in CHART_METRICS:
        _, _, Z = _table(res, col, 1.0)
        ok = np.isfinite(Z) & (Z <= getattr(th, tf))
        safe = ok if safe is None else safe & ok
    return safe


def hazard_chart(res, thresholds: HazardThresholds | None = None, title: str | None = None):
    """The chart as a matplotlib Figure (see the module docstring)."""
    from .plots import _plt

    plt = _plt()
    th = thresholds or HazardThresholds()
    base = res.base
    fig = plt.figure(figsize=(14, 8.4))
    gs = fig.add_gridspec(3, 4, width_ratios=[1.25, 1.25, 1, 1], hspace=0.6, wspace=0.45,
                          bottom=0.25, top=0.9, left=0.06, right=0.97)
    ax0 = fig.add_subplot(gs[:, :2])
    safe = safe_mask(res, th)
    xs, ys, _ = _table(res, CHART_METRICS[0][0], 1.0)
    ax0.pcolormesh(xs, ys, safe.astype(float), shading="nearest", cmap="RdYlGn", vmin=-0.6,
                   vmax=1.4, alpha=0.55)
    colours = ("tab:red", "tab:orange", "tab:purple", "tab:brown", "tab:blue", "0.35")
    handles = []
    for (col, tf, scale, label, unit), colour in zip(CHART_METRICS, colours):
        _, _, Z = _table(res, col, scale)
        level = getattr(th, tf) * scale
        lab = f"{label} = {level:g} {unit}"
        Zc = np.where(np.isfinite(Z), Z, np.nanmax(Z) if np.isfinite(Z).any() else 0.0)
        if Zc.shape[0] > 1 and Zc.shape[1] > 1 and Zc.min() < level < Zc.max():
            ax0.contour(xs, ys, Zc, levels=[level], colors=[colour], linewidths=2.0)
        elif Zc.max() <= level:
            lab += f" (never reached: max {Zc.max():.3g} {unit})"
        else:
            lab += " (exceeded everywhere)"
        handles.append(plt.Line2D([], [], color=colour, lw=2.0, label=lab))
    handles.append(plt.Rectangle((0, 0), 1, 1, color="#8fd18f", label="safe: every metric "
                                 "below its threshold"))
    handles.append(plt.Rectangle((0, 0), 1, 1, color="#f2a38a", label="unsafe (worst case)"))
    ax0.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2,
               fontsize=8, framealpha=0.9, title="threshold contours (unsafe beyond)",
               title_fontsize=8)
    ax0.set_xlabel("rope angle from vertical when the hoist starts (deg)\n"
                   "= atan(offset of the hook from the load's centre / rope height)")
    ax0.set_ylabel("hoist speed (m/s)")
    others = [a for a in res.grid if a not in ("rope_angle_deg", "hoist_speed")
              and len(res.grid[a]) > 1]
    if base is not None:
        p = base.payload
        from .dynamics import rope_drop

        sub = (f"{p.mass:g} kg box {p.width:g} x {p.height:g} m, hook {base.hook.mass:g} kg, "
               f"rope height {rope_drop(base):.2f} m, sling {base.rigging.length:g} m, "
               f"mu_s {base.friction.mu_static:g}")
        if others:
            sub += "; worst case over " + ", ".join(
                f"{a} {min(res.grid[a]):g}-{max(res.grid[a]):g}" for a in others)
        ax0.set_title((title or "Off-centre lift: where is it safe to hoist?") + "\n" + sub,
                      fontsize=9)
    ax0.grid(alpha=0.3)
    for k, (col, tf, scale, label, unit) in enumerate(CHART_METRICS):
        ax = fig.add_subplot(gs[k % 3, 2 + k // 3])
        _, _, Z = _table(res, col, scale)
        level = getattr(th, tf) * scale
        top = float(np.nanmax(Z)) if np.isfinite(Z).any() else 1.0
        im = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="magma_r",
                           vmin=min(0.0, float(np.nanmin(Z)) if np.isfinite(Z).any() else 0),
                           vmax=max(top, level * 1.05))
        cb = fig.colorbar(im, ax=ax)
        cb.set_label(unit, fontsize=8)
        cb.ax.axhline(level, color="c", lw=2)
        Zc = np.where(np.isfinite(Z), Z, top)
        if Zc.shape[0] > 1 and Zc.shape[1] > 1 and Zc.min() < level < Zc.max():
            ax.contour(xs, ys, Zc, levels=[level], colors=["c"], linewidths=1.5)
        ax.set_title(f"{label}\nthreshold {level:g} {unit} (cyan)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("rope angle (deg)", fontsize=7)
        ax.set_ylabel("hoist (m/s)", fontsize=7)
    return fig


def write_chart(res, out_dir, thresholds: HazardThresholds | None = None,
                name: str = "hazard_chart") -> dict[str, Path]:
    """Write ``<name>.png`` and ``<name>.csv`` (the sweep table) into ``out_dir`` together
    or not at all (:func:`crane_core.io.write_transaction`); returns {kind: path}."""
    from crane_core.io import atomic_savefig, write_transaction

    from .plots import _plt

    plt = _plt()
    fig = hazard_chart(res, thresholds)

    def render(staging):
        atomic_savefig(fig, Path(staging) / f"{name}.png", dpi=110)
        res.to_csv(Path(staging) / f"{name}.csv")

    try:
        write_transaction(Path(out_dir), render)
    finally:
        plt.close(fig)
    return {"png": Path(out_dir) / f"{name}.png", "csv": Path(out_dir) / f"{name}.csv"}


def _grid_values(spec: str) -> list[float]:
    """``START:STOP:N`` or ``A,B,C`` -> floats (CLI helper)."""
    if spec.count(":") == 2:
        a, b, n = spec.split(":")
        return [float(v) for v in np.linspace(float(a), float(b), int(n))]
    return [float(v) for v in spec.split(",")]



"""The result of an execution: time series, metrics, CSV and figure."""


from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from laydown_opt.execution.params import EXECUTION_COLUMNS, LIFT_TOL, SLIP_LIMIT

log = logging.getLogger(__name__)


# ----------------------------------------------------------------- result
@dataclass
class ExecutionResult:
    """Time series and metrics of an executed profile.

    Time series (arrays over ``t``, s): ``pivot_slip`` (m, horizontal pivot displacement from
    the start), ``pivot_height`` (m above the ground; negative = penetration), ``phi``,
    ``theta`` (rad, payload and actual cable angle from vertical), ``tension``, ``normal``,
    ``friction`` (N; friction acts on the payload, + right), ``trolley_x``, ``hoist_l`` (m,
    commanded), ``stretch`` (m, rope stretch), ``slip_velocity`` (m/s), ``energy`` (J,
    mechanical energy of payload, ground and rope springs).

    Metrics: ``slip_distance`` (m, max |pivot_slip|), ``lift_height`` (m, max pivot height
    above the ground, 0 if it never lifts), ``lifted``, ``slack`` (tension reached zero),
    ``first_slack_t``, ``first_lift_t``, ``first_slip_t`` (s, NaN if never), ``slack_time``,
    ``lift_time`` (s, total), ``worst_side_pull`` (rad, max |theta|), ``peak_tension``
    (N), ``min_tension``, ``min_normal`` (N), ``max_friction_utilisation`` (|F_t| / (mu_s
    F_N) while in contact), ``passed`` (slip < 1 mm and no lift).
    """

    t: np.ndarray
    pivot_slip: np.ndarray
    pivot_height: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    tension: np.ndarray
    normal: np.ndarray
    friction: np.ndarray
    trolley_x: np.ndarray
    hoist_l: np.ndarray
    stretch: np.ndarray
    slip_velocity: np.ndarray
    energy: np.ndarray
    t_profile_end: float
    params: dict
    info: dict = field(default_factory=dict)
    success: bool = True
    message: str = ""
    label: str = ""

    # ------------------------------------------------------------------ metrics
    @property
    def slip_distance(self) -> float:
        return float(np.max(np.abs(self.pivot_slip)))

    @property
    def lift_height(self) -> float:
        return float(max(0.0, np.max(self.pivot_height)))

    @property
    def lifted(self) -> bool:
        return bool(np.any(self.pivot_height > LIFT_TOL))

    @property
    def slack(self) -> bool:
        return bool(np.any(self.tension <= 0.0))

    def _first(self, mask) -> float:
        i = np.flatnonzero(mask)
        return float(self.t[i[0]]) if i.size else float("nan")

    def _total(self, mask) -> float:
        dt = np.diff(self.t, append=self.t[-1])
        return float(np.sum(dt[mask]))

    @property
    def passed(self) -> bool:
        return bool(self.success and self.slip_distance < SLIP_LIMIT and not self.lifted)

    @property
    def metrics(self) -> dict[str, Any]:
        """Scalar metrics (SI units, radians), JSON-able."""
        contact_ = self.normal > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            util = np.abs(self.friction[contact_]) / (self.params["mu_static"]
                                                       * self.normal[contact_])
        return {
            "passed": self.passed, "success": self.success,
            "slip_distance_m": self.slip_distance,
            "final_slip_m": float(self.pivot_slip[-1]),
            "lift_height_m": self.lift_height, "lifted": self.lifted,
            "first_lift_t_s": self._first(self.pivot_height > LIFT_TOL),
            "lift_time_s": self._total(self.pivot_height > LIFT_TOL),
            "slack": self.slack, "first_slack_t_s": self._first(self.tension <= 0.0),
            "slack_time_s": self._total(self.tension <= 0.0),
            "first_slip_t_s": self._first(np.abs(self.pivot_slip) >= SLIP_LIMIT),
            "worst_side_pull_rad": float(np.max(np.abs(self.theta))),
            "peak_tension_N": float(np.max(self.tension)),
            "min_tension_N": float(np.min(self.tension)),
            "min_normal_N": float(np.min(self.normal)),
            "max_friction_utilisation": float(np.max(util)) if util.size else float("nan"),
            "phi_end_rad": float(self.phi[-1]),
            "duration_s": float(self.t_profile_end - self.t[0]),
            "start_sliding": bool(self.info.get("start_sliding", False)),
            "mode_frequency_hz": self.info.get("mode_frequency_hz", float("nan")),
            "mode_damping_ratio": self.info.get("mode_damping_ratio", float("nan")),
            "cable_ea_N": self.params["cable_ea"],
            "wall_time_s": self.info.get("wall_time_s", float("nan")),
        }

    def summary(self) -> str:
        m = self.metrics
        lines = [
            f"pivot slip distance : {m['slip_distance_m'] * 1e3:9.3f} mm"
            + ("" if m["slip_distance_m"] < SLIP_LIMIT else
               f"   (>= 1 mm from t = {m['first_slip_t_s']:.2f} s)"),
            f"pivot lift height   : {m['lift_height_m'] * 1e3:9.3f} mm"
            + (f"   (lifts at t = {m['first_lift_t_s']:.2f} s, {m['lift_time_s']:.2f} s "
               "in the air)" if m["lifted"] else "   (no lift-off)"),
            f"worst side pull     : {math.degrees(m['worst_side_pull_rad']):9.3f} deg",
            f"peak tension        : {m['peak_tension_N'] / 1e3:9.3f} kN"
            f"   (min {m['min_tension_N'] / 1e3:.3f} kN"
            + (f", slack at t = {m['first_slack_t_s']:.2f} s for {m['slack_time_s']:.2f} s)"
               if m["slack"] else ", never slack)"),
            f"start mode          : {m['mode_frequency_hz']:9.3f} Hz, damping ratio "
            f"{m['mode_damping_ratio']:.3f}",
            f"result              : {'PASS' if self.passed else 'FAIL'}"
            + ("" if self.success else f" ({self.message})"),
        ]
        return "\n".join(lines)

    def table(self) -> np.ndarray:
        return np.column_stack([self.t, self.pivot_slip, self.pivot_height,
                                np.degrees(self.phi), np.degrees(self.theta), self.tension,
                                self.normal, self.friction, self.trolley_x, self.hoist_l,
                                self.stretch])

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series (:data:`EXECUTION_COLUMNS`) with ``# key: value`` metrics
        and parameters, atomically."""
        from crane_core.io import atomic_write

        path = Path(path)
        if path.is_dir():
            path = path / "execution.csv"
        with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
            fh.write("# laydown-opt execution check (compliant pivot, elastic cable)\n")
            fh.write(f"# metrics: {json.dumps(_jsonable(self.metrics), sort_keys=True)}\n")
            fh.write(f"# params: {json.dumps(_jsonable(self.params), sort_keys=True)}\n")
            fh.write(",".join(EXECUTION_COLUMNS) + "\n")
            np.savetxt(fh, self.table(), delimiter=",", fmt="%.10g")
        return path

    def plot(self, path: str | Path | None = None):
        """Figure: pivot slip and height, angles, forces; saved atomically if ``path``."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8, 9))
        ax = fig.subplots(4, 1, sharex=True)
        ax[0].plot(self.t, self.pivot_slip * 1e3, label="pivot slip")
        ax[0].axhline(SLIP_LIMIT * 1e3, color="r", ls=":", lw=0.8)
        ax[0].axhline(-SLIP_LIMIT * 1e3, color="r", ls=":", lw=0.8)
        ax[0].set_ylabel("slip [mm]")
        ax[1].plot(self.t, self.pivot_height * 1e3, color="C1")
        ax[1].axhline(0.0, color="k", lw=0.6)
        ax[1].set_ylabel("pivot height [mm]")
        ax[2].plot(self.t, np.degrees(self.phi), label="phi")
        ax[2].plot(self.t, np.degrees(self.theta), label="theta")
        ax[2].set_ylabel("angle [deg]")
        ax[2].legend(loc="best")
        ax[3].plot(self.t, self.tension / 1e3, label="tension T")
        ax[3].plot(self.t, self.normal / 1e3, label="normal F_N")
        ax[3].plot(self.t, self.friction / 1e3, label="friction F_t")
        ax[3].set_ylabel("force [kN]")
        ax[3].set_xlabel("t [s]")
        ax[3].legend(loc="best")
        for a in ax:
            a.axvline(self.t_profile_end, color="0.6", lw=0.6, ls="--")
            a.grid(alpha=0.3)
        fig.suptitle(f"execution check {self.label}: {'PASS' if self.passed else 'FAIL'}")
        fig.tight_layout()
        if path is not None:
            from crane_core.io import atomic_savefig

            atomic_savefig(fig, path, dpi=110)
        return fig


def _jsonable(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.generic,)):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    return out


"""Result of a 3-D lift simulation: time series, metrics, events, CSV, figures.

Series are looked up by name (SI units, radians; see
:data:`liftoff.spatial.dynamics.OUTPUT_NAMES`).  Corners are labelled ``cp, cm, dp, dm``:
``c``/``d`` the 2-D corner C (+x side of the body) or D (-x side), ``p``/``m`` the +z or
-z side; the pair ``cp, cm`` stands for the 2-D corner C.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..io_common import ResultFiles, columns_csv_text
from ..result import LIFTOFF_HOLD_S, contact_intervals
from .dynamics import leg_names
from .params import CORNER_NAMES, Lift3DScenario

__all__ = ["Lift3DResult", "csv_columns"]

_DEG = 180.0 / math.pi


def csv_columns(legs: int) -> tuple:
    """(CSV column with unit, series name, scale) of the 3-D time series."""
    cols = [("t_s", None, 1.0), ("payload_x_m", "payload_x", 1.0),
            ("payload_y_m", "payload_y", 1.0), ("payload_z_m", "payload_z", 1.0),
            ("roll_deg", "roll", _DEG), ("pitch_deg", "pitch", _DEG), ("yaw_deg", "yaw", _DEG)]
    for c in CORNER_NAMES:
        cols.append((f"corner_{c}_height_m", f"corner_{c}_y", 1.0))
    for c in CORNER_NAMES:
        cols += [(f"corner_{c}_x_m", f"corner_{c}_x", 1.0),
                 (f"corner_{c}_z_m", f"corner_{c}_z", 1.0)]
    for c in CORNER_NAMES:
        cols += [(f"normal_{c}_N", f"normal_{c}", 1.0),
                 (f"friction_{c}_x_N", f"friction_{c}_x", 1.0),
                 (f"friction_{c}_z_N", f"friction_{c}_z", 1.0)]
    cols += [(f"sling_{j}_N", f"sling_{j}", 1.0) for j in leg_names(legs)]
    cols += [("hook_x_m", "hook_x", 1.0), ("hook_y_m", "hook_y", 1.0),
             ("hook_z_m", "hook_z", 1.0), ("hoist_angle_deg", "hoist_angle", _DEG),
             ("hoist_length_m", "hoist_length", 1.0), ("hoist_tension_N", "hoist_tension", 1.0),
             ("trolley_x_m", "trolley_x", 1.0), ("trolley_z_m", "trolley_z", 1.0)]
    return tuple(cols)


@dataclass
class Lift3DResult(ResultFiles):
    """Time series of one simulated 3-D lift (see :class:`liftoff.LiftResult`).

    Attributes: scenario, t (n,), states (n, 25[+5]), series (dict), method, wall_time,
    success, message, plan (the model-based controller's plan or None).
    """

    scenario: Lift3DScenario
    t: np.ndarray
    states: np.ndarray
    series: dict
    method: str = "cvodes"
    wall_time: float = float("nan")
    success: bool = True
    message: str = "ok"
    plan: object = None
    _metrics: dict | None = field(default=None, repr=False)

    _plots = "liftoff.spatial.plots"  # top and side views, corner heights, the GIF

    @property
    def tilt(self) -> np.ndarray:
        """Angle between the payload's body y axis and the vertical, rad."""
        s = self.series
        return np.arccos(np.clip(np.cos(s["roll"]) * np.cos(s["pitch"]), -1.0, 1.0))

    # ------------------------------------------------------------- contacts
    def contact_timeline(self) -> dict[str, list[tuple[float, float]]]:
        """Contact intervals per corner, s (corner height <= 0, interpolated)."""
        return {c: contact_intervals(self.t, self.series[f"corner_{c}_y"])
                for c in CORNER_NAMES}

    def liftoff_time(self) -> float | None:
        """First time all four corners are off the ground for >= 50 ms (None if never)."""
        tl = self.contact_timeline()
        iv = sorted(x for v in tl.values() for x in v)
        t0, t_end = float(self.t[0]), float(self.t[-1])
        if not iv:
            return t0
        merged = [list(iv[0])]
        for a, b in iv[1:]:
            if a <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], b)
            else:
                merged.append([a, b])
        if merged[0][0] > t0 + LIFTOFF_HOLD_S:
            return t0
        for (_, b), nxt in zip(merged, merged[1:] + [None]):
            gap_end = t_end if nxt is None else nxt[0]
            if gap_end - b >= LIFTOFF_HOLD_S:
                return float(b)
        return None

    def contact_sequence(self) -> list[tuple[float, str]]:
        """Touch-downs after lift-off in time order: [(t, corner), ...]."""
        tl = self.liftoff_time()
        if tl is None:
            return []
        ev = [(a, c) for c, iv in self.contact_timeline().items() for a, _ in iv if a > tl]
        return sorted(ev)

    # ------------------------------------------------------------- metrics
    def metrics(self) -> dict:
        """Headline numbers (JSON-ready).

        liftoff_time_s; slide_vector_m [dx, dz] of the payload centre from t = 0 to
        lift-off (to the end without lift-off), slide_distance_m, slide_direction_deg
        (atan2(dz, dx)); yaw_at_liftoff_deg, max_abs_yaw_deg; max_tilt_after_liftoff_deg
        (body y from vertical); max_hoist_angle_after_liftoff_deg (rope from vertical);
        swing_amplitude_m (max horizontal distance payload centre - pulley after
        lift-off) and its x, z parts; impacts_after_liftoff per corner and total;
        contact_sequence (corners in touch-down order after lift-off);
        last_contact_time_s; peak_sling_tension_N, peak_hoist_tension_N,
        peak_ground_force_N; max_quat_norm_error; contact_timeline.
        """
        if self._metrics is not None:
            return self._metrics
        s, t = self.series, self.t
        tl = self.liftoff_time()
        i_lo = t.size - 1 if tl is None else min(int(np.searchsorted(t, tl)), t.size - 1)
        after = slice(i_lo, None) if tl is not None else slice(t.size, None)
        timeline = self.contact_timeline()
        seq = self.contact_sequence()
        impacts = {c: sum(1 for _, k in seq if k == c) for c in CORNER_NAMES}
        last = None
        if tl is not None:
            ends = [b for iv in timeline.values() for a, b in iv if a > tl]
            last = max(ends) if ends else None

        def amax(x):
            return float(np.nanmax(np.abs(x))) if np.size(x) else 0.0

        dx = float(s["payload_x"][i_lo] - s["payload_x"][0])
        dz = float(s["payload_z"][i_lo] - s["payload_z"][0])
        hx = s["payload_x"][after] - s["trolley_x"][after]
        hz = s["payload_z"][after] - s["trolley_z"][after]
        legs = leg_names(self.scenario.rigging.legs)
        m = {
            "liftoff_time_s": tl,
            "slide_vector_m": [dx, dz],
            "slide_distance_m": math.hypot(dx, dz),
            "slide_direction_deg": math.degrees(math.atan2(dz, dx)) if (dx or dz) else 0.0,
            "yaw_at_liftoff_deg": math.degrees(float(s["yaw"][i_lo] - s["yaw"][0])),
            "max_abs_yaw_change_deg": math.degrees(amax(s["yaw"] - s["yaw"][0])),
            "max_tilt_after_liftoff_deg": math.degrees(amax(self.tilt[after])),
            "max_hoist_angle_after_liftoff_deg": math.degrees(amax(s["hoist_angle"][after])),
            "swing_amplitude_m": (amax(np.hypot(hx, hz)) if tl is not None else None),
            "swing_amplitude_x_m": (amax(hx) if tl is not None else None),
            "swing_amplitude_z_m": (amax(hz) if tl is not None else None),
            "impacts_after_liftoff": {**impacts, "total": len(seq)},
            "contact_sequence": [c for _, c in seq],
            "last_contact_time_s": last,
            "peak_sling_tension_N": float(max(np.nanmax(s[f"sling_{j}"]) for j in legs)),
            "peak_hoist_tension_N": float(np.nanmax(s["hoist_tension"])),
            "peak_ground_force_N": float(max(np.nanmax(s[f"normal_{c}"])
                                             for c in CORNER_NAMES)),
            "max_quat_norm_error": amax(s["quat_norm"] - 1.0),
            "max_trolley_speed_m_s": amax(np.hypot(s["trolley_vx"], s["trolley_vz"])),
            "trolley_travel_m": [float(s["trolley_x"][-1]), float(s["trolley_z"][-1])],
            "contact_timeline": {k: [[round(a, 4), round(b, 4)] for a, b in v]
                                 for k, v in timeline.items()},
            "control": self.scenario.control.mode,
            "t_end_s": float(t[-1]),
            "method": self.method,
            "success": self.success,
        }
        self._metrics = m
        return m

    # ------------------------------------------------------------- output
    def csv_text(self) -> str:
        """The time series as CSV text (:func:`csv_columns`); a failed or non-finite
        simulation is refused."""
        if not self.success or not np.all(np.isfinite(self.states)):
            raise ValueError("refusing to write a failed or non-finite simulation")
        return columns_csv_text(csv_columns(self.scenario.rigging.legs), self.t, self.series)

    def _metrics_doc(self) -> dict:
        """What :meth:`write_metrics` writes: :meth:`metrics`, the scenario, the wall time."""
        return {"metrics": self.metrics(), "scenario": self.scenario.to_dict(),
                "wall_time_s": self.wall_time}

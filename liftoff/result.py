"""Result of a lift simulation: time series, metrics, CSV, plots.

Time is on the first axis of every array; series are looked up by name (SI units,
radians).  ``to_csv()`` writes the columns of :data:`CSV_COLUMNS` (degrees only in the
columns whose name ends in ``_deg``).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .params import LiftScenario

__all__ = ["LiftResult", "CSV_COLUMNS", "LIFTOFF_HOLD_S", "SLIP_ONSET_SPEED",
           "contact_intervals"]

LIFTOFF_HOLD_S = 0.050
"""Both corners must be off the ground this long to count as lift-off, s."""

SLIP_ONSET_SPEED = 1e-3
"""A touching corner has started to slip when its horizontal speed exceeds this, m/s."""

CSV_COLUMNS = (
    ("t_s", None, 1.0), ("payload_x_m", "payload_x", 1.0), ("payload_y_m", "payload_y", 1.0),
    ("payload_tilt_deg", "tilt", 180.0 / math.pi),
    ("corner_c_x_m", "corner_c_x", 1.0), ("corner_c_y_m", "corner_c_y", 1.0),
    ("corner_d_x_m", "corner_d_x", 1.0), ("corner_d_y_m", "corner_d_y", 1.0),
    ("normal_c_N", "normal_c", 1.0), ("normal_d_N", "normal_d", 1.0),
    ("friction_c_N", "friction_c", 1.0), ("friction_d_N", "friction_d", 1.0),
    ("rigging_1_N", "rigging_1", 1.0), ("rigging_2_N", "rigging_2", 1.0),
    ("hook_x_m", "hook_x", 1.0), ("hook_y_m", "hook_y", 1.0),
    ("hoist_angle_deg", "hoist_angle", 180.0 / math.pi), ("trolley_x_m", "trolley_x", 1.0),
)
"""(CSV column, series name, scale) in the order the issue specifies."""


def contact_intervals(t: np.ndarray, height: np.ndarray) -> list[tuple[float, float]]:
    """Intervals ``[(start, end), ...]`` during which ``height <= 0`` (a corner touches).

    Start and end are located by linear interpolation of the height between samples.
    An interval still open at the end of the record ends at ``t[-1]``.
    """
    on = height <= 0.0
    out = []
    if on.size == 0:
        return out
    edges = np.flatnonzero(np.diff(on.astype(np.int8)))
    start = t[0] if on[0] else None

    def cross(i):
        h0, h1 = height[i], height[i + 1]
        w = h0 / (h0 - h1) if h0 != h1 else 0.0
        return float(t[i] + w * (t[i + 1] - t[i]))

    for i in edges:
        if not on[i] and on[i + 1]:
            start = cross(i)
        elif on[i] and not on[i + 1]:
            out.append((float(start), cross(i)))
            start = None
    if start is not None:
        out.append((float(start), float(t[-1])))
    return out


@dataclass
class LiftResult:
    """Time series of one simulated lift.

    Attributes
    ----------
    scenario : LiftScenario.
    t : ndarray (n,), s.
    states : ndarray (n, 10), or (n, 13) with a controller.  See
        :data:`liftoff.dynamics.STATE_NAMES` and :data:`liftoff.control.CONTROL_STATE_NAMES`.
    series : dict name -> ndarray (n,).  See :data:`liftoff.dynamics.OUTPUT_NAMES`
        (payload pose, corners, normal and friction forces per corner, rigging
        tensions, hook position, hoist-cable angle, trolley position, energy ...).
    method : str.  Integrator used.
    wall_time : float, s.  Integration wall time (without building the model).
    success, message : integrator status.
    """

    scenario: LiftScenario
    t: np.ndarray
    states: np.ndarray
    series: dict
    method: str = "cvodes"
    wall_time: float = float("nan")
    success: bool = True
    message: str = "ok"
    _metrics: dict | None = field(default=None, repr=False)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.series[name]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.t[-1] / self.wall_time) if self.wall_time > 0 else float("inf")

    # ------------------------------------------------------------- metrics
    def contact_timeline(self) -> dict[str, list[tuple[float, float]]]:
        """Contact intervals of corners C and D, s (see :func:`contact_intervals`)."""
        return {"C": contact_intervals(self.t, self.series["corner_c_y"]),
                "D": contact_intervals(self.t, self.series["corner_d_y"])}

    def events(self) -> list[dict]:
        """Contact events in time order: ``{"t": s, "corner": "C"|"D", "kind": ...}``.

        ``kind`` is ``"touchdown"`` or ``"liftoff"`` (a corner's contact starts or ends;
        located by linear interpolation of its height, better than one output sample) or
        ``"slip_onset"`` (a touching corner's horizontal speed rises through
        :data:`SLIP_ONSET_SPEED`; located the same way on the speed).
        """
        out = []
        for k, iv in self.contact_timeline().items():
            for a, b in iv:
                if a > self.t[0]:
                    out.append({"t": a, "corner": k, "kind": "touchdown"})
                if b < self.t[-1]:
                    out.append({"t": b, "corner": k, "kind": "liftoff"})
            y = self.series[f"corner_{k.lower()}_y"]
            sp = np.abs(self.series[f"slip_{k.lower()}"]) - SLIP_ONSET_SPEED
            on = y <= 0
            i = np.flatnonzero((sp[:-1] <= 0) & (sp[1:] > 0) & on[:-1] & on[1:])
            for j in i:
                w = sp[j] / (sp[j] - sp[j + 1])
                out.append({"t": float(self.t[j] + w * (self.t[j + 1] - self.t[j])),
                            "corner": k, "kind": "slip_onset"})
        return sorted(out, key=lambda e: e["t"])

    def liftoff_time(self) -> float | None:
        """First time both corners are off the ground for at least 50 ms, s (None if never).

        Taken from the interpolated contact timeline, so it is resolved to better than one
        output sample: the start of the first gap of >= 50 ms in the union of the corner
        contact intervals.
        """
        iv = sorted(self.contact_timeline()["C"] + self.contact_timeline()["D"])
        t_end = float(self.t[-1])
        if not iv:
            return float(self.t[0])
        merged = [list(iv[0])]
        for a, b in iv[1:]:
            if a <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], b)
            else:
                merged.append([a, b])
        if merged[0][0] > self.t[0] + LIFTOFF_HOLD_S:
            return float(self.t[0])
        for (_, b), (a2, _) in zip(merged, merged[1:] + [[None, None]]):
            gap_end = t_end if a2 is None else a2
            if gap_end - b >= LIFTOFF_HOLD_S:
                return float(b)
        return None

    def metrics(self) -> dict:
        """Headline numbers of the lift (plain Python types, JSON-ready).

        Keys
        ----
        liftoff_time_s : first time both corners stay off >= 50 ms (None if never).
        slide_distance_m : horizontal travel of the payload centre from t = 0 to lift-off
            (to the end of the run without lift-off).
        max_tilt_after_liftoff_deg, max_hoist_angle_after_liftoff_deg : max |alpha|, |phi|.
        peak_rigging_tension_N : max over both cables and the whole run.
        peak_hoist_tension_N : max tension of the hoist cable over the run.
        peak_ground_force_N : max normal force at either corner; ``model_dependent`` flags
            that it depends on the assumed ground stiffness and damping (impact peaks do).
            The one-way damper makes the force jump to ``C_ground |v|`` at a touch-down,
            so besides the sampled maximum the value includes ``C_ground |v|`` with the
            corner velocity of the last sample before each touch-down: the result hardly
            depends on where the output samples fall.
        impacts_after_liftoff : {"C": n, "D": n, "total": n}: touch-downs after lift-off.
        last_contact_time_s : end of the last contact interval after lift-off (None if no
            contact after lift-off).
        contact_timeline : {"C": [[start, end], ...], "D": [...]}, s.
        swing_after_liftoff_m : max |payload_x - trolley_x| after lift-off: how far the
            payload's centre swings (or hangs) away from below the hoist (None if no
            lift-off).
        max_trolley_speed_m_s, max_trolley_acceleration_m_s2 : max |v_t|, |a_t| over the
            run (0 for a fixed trolley); below ``control.max_velocity`` /
            ``max_acceleration`` by construction.
        trolley_travel_m : trolley position at the end of the run.
        control : the control mode.
        """
        if self._metrics is not None:
            return self._metrics
        s, t = self.series, self.t
        tl = self.liftoff_time()
        i_lo = t.size - 1 if tl is None else min(int(np.searchsorted(t, tl)), t.size - 1)
        after = slice(i_lo, None) if tl is not None else slice(t.size, None)
        timeline = self.contact_timeline()
        impacts, last = {}, None
        for k, iv in timeline.items():
            later = [(a, b) for a, b in iv if tl is not None and a > tl]
            impacts[k] = len(later)
            if later:
                last = max(last or 0.0, later[-1][1])

        def amax(x):
            return float(np.nanmax(np.abs(x))) if x.size else 0.0

        m = {
            "liftoff_time_s": tl,
            "slide_distance_m": float(abs(s["payload_x"][i_lo] - s["payload_x"][0])),
            "max_tilt_after_liftoff_deg": math.degrees(amax(s["tilt"][after])),
            "max_hoist_angle_after_liftoff_deg": math.degrees(amax(s["hoist_angle"][after])),
            "peak_rigging_tension_N": float(np.nanmax(np.maximum(s["rigging_1"],
                                                                 s["rigging_2"]))),
            "peak_hoist_tension_N": float(np.nanmax(s["hoist_tension"])),
            "peak_ground_force_N": {"value": self._peak_ground_force(timeline),
                                    "model_dependent": True},
            "impacts_after_liftoff": {**impacts, "total": impacts["C"] + impacts["D"]},
            "last_contact_time_s": last,
            "contact_timeline": {k: [[round(a, 4), round(b, 4)] for a, b in v]
                                 for k, v in timeline.items()},
            "swing_after_liftoff_m": (amax(s["payload_x"][after] - s["trolley_x"][after])
                                      if tl is not None else None),
            "max_trolley_speed_m_s": amax(s["trolley_velocity"]),
            "max_trolley_acceleration_m_s2": amax(s["trolley_acceleration"]),
            "trolley_travel_m": float(s["trolley_x"][-1]),
            "control": self.scenario.control.mode,
            "t_end_s": float(t[-1]),
            "method": self.method,
            "success": self.success,
        }
        self._metrics = m
        return m

    def _peak_ground_force(self, timeline=None) -> float:
        s = self.series
        peak = float(np.nanmax(np.maximum(s["normal_c"], s["normal_d"])))
        c = self.scenario.ground.damping
        for k in ("c", "d"):
            y, vy = s[f"corner_{k}_y"], s[f"corner_{k}_vy"]
            # last sample before each touch-down: still in free flight, so its velocity
            # is the impact velocity to O(g dt)
            i = np.flatnonzero((y[:-1] > 0) & (y[1:] <= 0))
            if i.size:
                peak = max(peak, float(c * np.max(np.maximum(-vy[i], 0.0))))
        return peak

    # ------------------------------------------------------------- output
    def to_dict(self) -> dict:
        """Plain arrays: ``{"t": ..., "states": ..., <series name>: ...}`` (SI units)."""
        return {"t": self.t, "states": self.states, **self.series}

    def csv_text(self) -> str:
        from crane_core.io import require_finite

        cols = [self.t if src is None else self.series[src] * sc for _, src, sc in CSV_COLUMNS]
        require_finite([c for c, _, _ in CSV_COLUMNS], np.column_stack(cols), "liftoff.csv")
        buf = io.StringIO()
        buf.write(",".join(c for c, _, _ in CSV_COLUMNS) + "\n")
        np.savetxt(buf, np.column_stack(cols), delimiter=",", fmt="%.9g")
        return buf.getvalue()

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series (columns :data:`CSV_COLUMNS`) atomically; returns the path."""
        from crane_core.io import atomic_write_text

        path = Path(path)
        atomic_write_text(path, self.csv_text())
        return path

    def write_metrics(self, path: str | Path) -> Path:
        """Write :meth:`metrics` plus the scenario as JSON, atomically."""
        from crane_core.io import atomic_write_text, dumps_strict

        path = Path(path)
        ev = [{**e, "t": round(e["t"], 4)} for e in self.events()]
        doc = {"metrics": self.metrics(), "events": ev, "scenario": self.scenario.to_dict(),
               "wall_time_s": self.wall_time}
        atomic_write_text(path, dumps_strict(doc, path.name, indent=2) + "\n")  # no NaN
        return path

    def plot(self, out_dir: str | Path, animation: bool = True) -> dict[str, Path]:
        """Write Figures 8, 9, 10 analogues (PNG) and, optionally, a GIF animation.

        Returns {name: path}.  See :mod:`liftoff.plots`.
        """
        from . import plots

        return plots.write_all(self, Path(out_dir), animation=animation)

"""Result of a lift simulation: time series, metrics, CSV, plots.

Time is on the first axis of every array; series are looked up by name (SI units,
radians).  ``to_csv()`` writes the columns of :data:`CSV_COLUMNS` (degrees only in the
columns whose name ends in ``_deg``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .io_common import ResultFiles, columns_csv_text
from .params import LiftScenario

__all__ = ["LiftResult", "CSV_COLUMNS", "LIFTOFF_HOLD_S", "SLIP_ONSET_SPEED",
           "LIFTOFF_LOAD_FRACTION", "LIFTOFF_SUPPORT_S", "REFINE_SUBSTEPS",
           "CONTACT_LAW_DEPENDENT", "contact_intervals"]

LIFTOFF_HOLD_S = 0.050
"""Both corners must be off the ground this long to count as lift-off, s."""

LIFTOFF_LOAD_FRACTION = 0.8
"""At lift-off the sling must carry at least this fraction of the payload's weight
(mean of its upward force over the first :data:`LIFTOFF_HOLD_S` of the clearance)."""

LIFTOFF_SUPPORT_S = 0.1
"""A contact *supports* the payload when the ground's impulse over it exceeds the weight
times this, s (a drag or a resting phase; an impact while swinging carries < 0.03 s on
the paper case).  Lift-off comes after the last supported contact."""

REFINE_SUBSTEPS = 32
"""Sub-intervals of each output interval that :class:`LiftResult` evaluates densely
(twice more, nested, around each force peak)."""

REFINE_MAX_INTERVALS = 400
"""At most this many output intervals are evaluated densely (contact and cable changes
first, then force peaks)."""

CONTACT_LAW_DEPENDENT = ("peak_ground_force_N", "peak_rigging_tension_N",
                         "peak_hoist_tension_N")
"""Metrics set by impacts, which scale with the assumed ground stiffness and damping (the
one-way damper jumps to C_ground |v| at a touch-down) rather than by the lift."""

_PEAK_SERIES = ("rigging_1", "rigging_2", "normal_c", "normal_d", "hoist_tension")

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
class LiftResult(ResultFiles):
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
    call_time : float, s.  Wall time of the whole :func:`liftoff.simulate` call that made
        this result (model look-up, integration and outputs).
    cpu_time, call_cpu_time : float, s.  The same two as process CPU time (less affected
        by other jobs on a shared machine than the wall-clock times).
    compiled : bool.  True when CVODES ran on the compiled model (:mod:`liftoff.compiled`),
        False for CasADi's integrators and scipy.
    dense : callable or None.  ``dense(t0, s0, t1, n) -> (t, S, Y)``: states and outputs
        on ``n`` sub-intervals of ``[t0, t1]`` by integrating again from ``s0``
        (:class:`liftoff.simulate.DenseEvaluator`).  The metrics use it to locate contact
        changes and force peaks between output samples; without it (a result built from
        other data) they use the samples alone.
    """

    scenario: LiftScenario
    t: np.ndarray
    states: np.ndarray
    series: dict
    method: str = "cvodes"
    wall_time: float = float("nan")
    success: bool = True
    message: str = "ok"
    call_time: float = float("nan")
    cpu_time: float = float("nan")
    call_cpu_time: float = float("nan")
    compiled: bool = False
    dense: object = field(default=None, repr=False, compare=False)
    _metrics: dict | None = field(default=None, repr=False)
    _dense_cache: tuple | None = field(default=None, repr=False, compare=False)

    _plots = "liftoff.plots"          # figures: Figures 8-10 analogues and the GIF

    # ------------------------------------------------------------- dense evaluation
    def _candidate_intervals(self) -> list[int]:
        """Output intervals ``[t_i, t_i+1]`` worth evaluating densely, in priority order:
        a corner touches or leaves the ground or may touch in between (the cubic through
        its heights and vertical speeds dips below 0), a sling leg goes slack or taut,
        then the intervals beside the three largest samples of each force series."""
        s, n = self.series, self.t.size
        if n < 2:
            return []
        first: list[int] = []
        tau = np.linspace(0.0, 1.0, 9)[1:-1, None]
        h = np.diff(self.t)
        for k in ("c", "d"):
            y, vy = s[f"corner_{k}_y"], s[f"corner_{k}_vy"]
            on = y <= 0
            first += np.flatnonzero(on[:-1] != on[1:]).tolist()
            # both ends off the ground, but close enough for the speed to reach it
            reach = np.fmax(np.abs(vy[:-1]), np.abs(vy[1:])) * h
            i = np.flatnonzero((~on[:-1]) & (~on[1:]) & (np.fmin(y[:-1], y[1:]) < reach))
            if i.size:
                # cubic Hermite through heights and vertical speeds on those intervals
                y0, y1, v0, v1 = y[i], y[i + 1], vy[i] * h[i], vy[i + 1] * h[i]
                herm = ((2 * tau**3 - 3 * tau**2 + 1) * y0 + (tau**3 - 2 * tau**2 + tau) * v0
                        + (-2 * tau**3 + 3 * tau**2) * y1 + (tau**3 - tau**2) * v1)
                first += i[herm.min(axis=0) <= 0].tolist()
        for j in (1, 2):
            slack = s[f"rigging_{j}"] <= 0
            first += np.flatnonzero(slack[:-1] != slack[1:]).tolist()
        peaks: list[int] = []
        for name in _PEAK_SERIES:
            v = np.nan_to_num(s[name], nan=-np.inf)
            for i in np.argpartition(v, -3)[-3:]:
                peaks += [i - 1, i]
        out, seen = [], set()
        for i in first + peaks:
            if 0 <= i < n - 1 and i not in seen and np.isfinite(self.states[i]).all():
                seen.add(i)
                out.append(int(i))
        return out[:REFINE_MAX_INTERVALS]

    def dense_series(self) -> tuple[np.ndarray, dict]:
        """``(t, series)``: the output samples plus dense evaluations between them.

        With a dense evaluator (every CVODES or IDAS result) the intervals of
        :meth:`_candidate_intervals` are integrated again on :data:`REFINE_SUBSTEPS`
        sub-intervals, and each force series' maximum is refined twice more around its
        sub-sample, so contact changes and force peaks are located to the integrator's
        accuracy whatever the output rate (a 0.5 ms impact spike is resolved at 100 Hz).
        Without one it is ``(t, series)``.  Times are sorted; the series share them.
        """
        if getattr(self, "_dense_cache", None) is not None:
            return self._dense_cache
        names = list(self.series)
        if self.dense is None:
            self._dense_cache = (self.t, self.series)
            return self._dense_cache
        from .dynamics import OUTPUT_NAMES

        cols = [OUTPUT_NAMES.index(nm) if nm in OUTPUT_NAMES else None for nm in names]
        pieces = []                                 # (t, S, Y) with both end points

        def add(t0, s0, t1):
            tf, Sf, Yf = self.dense(t0, s0, t1, REFINE_SUBSTEPS)
            if np.isfinite(Sf).all():
                Yn = np.column_stack([Yf[:, c] if c is not None else np.full(tf.size, np.nan)
                                      for c in cols])
                pieces.append((tf, Sf, Yn))

        for i in self._candidate_intervals():
            add(self.t[i], self.states[i], self.t[i + 1])
        peak_cols = [names.index(nm) for nm in _PEAK_SERIES if nm in names]
        for _ in range(2):                          # nested refinement around each peak
            for c in peak_cols:
                best = None
                for tf, Sf, Yn in pieces:
                    k = int(np.argmax(Yn[:, c]))
                    if best is None or Yn[k, c] > best[0]:
                        best = (Yn[k, c], tf, Sf, k)
                if best is None:
                    continue
                _, tf, Sf, k = best
                k = min(max(k, 1), tf.size - 2)
                add(tf[k - 1], Sf[k - 1], tf[k + 1])
        if not pieces:
            self._dense_cache = (self.t, self.series)
            return self._dense_cache
        tm = np.concatenate([self.t] + [tf[1:-1] for tf, _, _ in pieces])
        ym = np.concatenate([np.column_stack([self.series[nm] for nm in names])]
                            + [Yn[1:-1] for _, _, Yn in pieces])
        order = np.argsort(tm, kind="stable")
        tm, ym = tm[order], ym[order]
        keep = np.r_[True, np.diff(tm) > 0]
        tm, ym = tm[keep], ym[keep]
        self._dense_cache = (tm, {nm: ym[:, j] for j, nm in enumerate(names)})
        return self._dense_cache

    # ------------------------------------------------------------- metrics
    def contact_timeline(self) -> dict[str, list[tuple[float, float]]]:
        """Contact intervals of corners C and D, s (see :func:`contact_intervals`), on the
        densely evaluated series (:meth:`dense_series`): contact changes are located to
        a small fraction of an output interval, and a contact shorter than one output
        interval is not missed."""
        t, s = self.dense_series()
        return {"C": contact_intervals(t, s["corner_c_y"]),
                "D": contact_intervals(t, s["corner_d_y"])}

    def events(self) -> list[dict]:
        """Contact events in time order: ``{"t": s, "corner": "C"|"D", "kind": ...}``.

        ``kind`` is ``"touchdown"`` or ``"liftoff"`` (a corner's contact starts or ends;
        located on the densely evaluated height, see :meth:`contact_timeline`) or
        ``"slip_onset"`` (a touching corner's horizontal speed rises through
        :data:`SLIP_ONSET_SPEED`; interpolated on the sampled speed).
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
        """Lift-off, s: the payload leaves the ground with its weight on the sling, for good.

        The start of the first clearance (both corners off the ground, on the densely
        evaluated contact timeline) that

        1. lasts at least :data:`LIFTOFF_HOLD_S` (50 ms),
        2. begins with the sling carrying the weight: the mean upward sling force
           (``rigging_lift``) over its first 50 ms is at least
           :data:`LIFTOFF_LOAD_FRACTION` of m g (skipped where that series is missing),
        3. and after which no contact supports the payload: none carries more than the
           weight times :data:`LIFTOFF_SUPPORT_S` (ground impulse), so the payload is
           not set back down and dragged on.  Impacts while it swings are shorter.

        A hop during the drag (both corners off for a while, the sling carrying only
        part of the weight, then dragged again) is therefore not a lift-off, and a
        payload left tipped on one corner never lifts (None).
        """
        t, s = self.dense_series()
        tl = self.contact_timeline()
        iv = sorted(tl["C"] + tl["D"])
        t0, t_end = float(self.t[0]), float(self.t[-1])
        merged: list[list[float]] = []
        for a, b in iv:
            if merged and a <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], b)
            else:
                merged.append([a, b])
        mg = self.scenario.weight
        fn = np.nan_to_num(s["normal_c"]) + np.nan_to_num(s["normal_d"])
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (fn[1:] + fn[:-1]) * np.diff(t))])
        support = [b for a, b in merged
                   if np.interp(b, t, cum) - np.interp(a, t, cum) > LIFTOFF_SUPPORT_S * mg]
        last_support = max(support) if support else None
        lift = s.get("rigging_lift")

        def carried(a):
            if lift is None:
                return True
            m = (t >= a) & (t <= a + LIFTOFF_HOLD_S)
            v = lift[m]
            if not np.isfinite(v).any():
                return True
            return float(np.nanmean(v)) >= LIFTOFF_LOAD_FRACTION * mg

        starts = ([t0] if not merged or merged[0][0] > t0 + LIFTOFF_HOLD_S else [])
        gaps = [(t0, merged[0][0])] if starts else []
        for (_, b), nxt in zip(merged, merged[1:] + [None]):
            gaps.append((b, t_end if nxt is None else nxt[0]))
        for a, b in gaps:
            if b - a < LIFTOFF_HOLD_S:
                continue
            if last_support is not None and a < last_support:
                continue
            if carried(a):
                return float(a)
        return None

    def metrics(self) -> dict:
        """Headline numbers of the lift (plain Python types, JSON-ready).

        Keys
        ----
        liftoff_time_s : see :meth:`liftoff_time` (clearance >= 50 ms with the sling carrying
            the weight and no supporting contact after it; None if never).
        slide_distance_m : horizontal travel of the payload centre from t = 0 to lift-off
            (to the end of the run without lift-off), at the located lift-off time.
        peak_drag_speed_m_s : max horizontal speed of the payload centre before lift-off
            (the whole run without lift-off).
        max_tilt_deg : max |tilt| over the whole run (tipping while dragged included).
        rigging_dynamic_factor : peak rigging tension over the static leg tension of the
            hanging payload (:func:`liftoff.dynamics.static_leg_tension`).
        peak_*_time_s : when each peak occurs.
        contact_law_dependent : names of the metrics set by impacts (peak ground force,
            peak rigging and hoist tension: they scale with the assumed ground damping).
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

        td, sd = self.dense_series()
        x_lo = s["payload_x"][i_lo] if tl is None else float(np.interp(tl, td, sd["payload_x"]))

        def peak(*names):
            v = np.max(np.column_stack([sd[n] for n in names]), axis=1)
            if not np.isfinite(v).any():
                return float("nan"), None
            k = int(np.nanargmax(v))
            return float(v[k]), float(td[k])

        p_rig, t_rig = peak("rigging_1", "rigging_2")
        p_hoist, t_hoist = peak("hoist_tension")
        p_gnd, t_gnd = self._peak_ground_force(td, sd)
        from .dynamics import static_leg_tension

        before = slice(0, i_lo + 1)
        vx = self.states[before, 4] if self.states.shape[1] > 4 else np.array([])
        m = {
            "liftoff_time_s": tl,
            "peak_drag_speed_m_s": amax(vx),
            "max_tilt_deg": math.degrees(amax(s["tilt"])),
            "rigging_dynamic_factor": p_rig / static_leg_tension(self.scenario),
            "slide_distance_m": float(abs(x_lo - s["payload_x"][0])),
            "max_tilt_after_liftoff_deg": math.degrees(amax(s["tilt"][after])),
            "max_hoist_angle_after_liftoff_deg": math.degrees(amax(s["hoist_angle"][after])),
            "peak_rigging_tension_N": p_rig,
            "peak_rigging_tension_time_s": t_rig,
            "peak_hoist_tension_N": p_hoist,
            "peak_hoist_tension_time_s": t_hoist,
            "peak_ground_force_N": {"value": p_gnd, "model_dependent": True},
            "peak_ground_force_time_s": t_gnd,
            "contact_law_dependent": list(CONTACT_LAW_DEPENDENT),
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

    def _peak_ground_force(self, t=None, s=None) -> tuple[float, float | None]:
        """(peak normal force at either corner, N; its time, s) on the dense series.

        The one-way damper makes the force jump to ``C_ground |v|`` at a touch-down, so
        besides the largest evaluated force the value includes ``C_ground |v|`` with the
        corner's vertical velocity at the last evaluation before each touch-down (dense
        there, so that velocity is the impact velocity to O(g dt / 32))."""
        if t is None:
            t, s = self.dense_series()
        fn = np.fmax(s["normal_c"], s["normal_d"])
        if not np.isfinite(fn).any():
            return float("nan"), None
        k = int(np.nanargmax(fn))
        peak, when = float(fn[k]), float(t[k])
        c = self.scenario.ground.damping
        for corner in ("c", "d"):
            y, vy = s[f"corner_{corner}_y"], s[f"corner_{corner}_vy"]
            i = np.flatnonzero((y[:-1] > 0) & (y[1:] <= 0))
            if i.size:
                jump = c * np.maximum(-vy[i], 0.0)
                j = int(np.nanargmax(jump)) if np.isfinite(jump).any() else 0
                if jump[j] > peak:
                    y0, y1 = y[i[j]], y[i[j] + 1]
                    w = y0 / (y0 - y1) if y0 != y1 else 0.0
                    peak = float(jump[j])
                    when = float(t[i[j]] + w * (t[i[j] + 1] - t[i[j]]))
        return peak, when

    # ------------------------------------------------------------- output
    def to_dict(self) -> dict:
        """Plain arrays: ``{"t": ..., "states": ..., <series name>: ...}`` (SI units)."""
        return {"t": self.t, "states": self.states, **self.series}

    def csv_text(self) -> str:
        """The time series as CSV text (columns :data:`CSV_COLUMNS`); a non-finite value
        is refused."""
        from crane_core.io import require_finite

        return columns_csv_text(CSV_COLUMNS, self.t, self.series,
                                lambda header, data: require_finite(header, data,
                                                                    "liftoff.csv"))

    def _metrics_doc(self) -> dict:
        """What :meth:`write_metrics` writes: :meth:`metrics`, the events, the scenario."""
        ev = [{**e, "t": round(e["t"], 4)} for e in self.events()]
        return {"metrics": self.metrics(), "events": ev, "scenario": self.scenario.to_dict(),
                "wall_time_s": self.wall_time}

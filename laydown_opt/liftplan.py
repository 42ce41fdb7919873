"""Crane and ground checks of a lift plan, on a motor profile's samples.

Each check is a named :class:`LiftCheck` with the checked value, its limit, the margin
``limit - value`` (>= 0 passes) in stated units, and where the worst sample is
(t, phi, payload scenario).  They are computed from the commanded samples alone, with
:func:`laydown_opt.model.dynamics.evaluate` for the angles, rates and forces of every
payload scenario of a robust task, so they do not depend on the planner:

==================  ========================================================  =========
name                value checked                                             unit
==================  ========================================================  =========
``capacity``        ``dynamic_factor * max T`` against ``rated_capacity``     N
``ground_bearing``  ``max F_j / contact_area`` against ``allowable_pressure``  Pa
``touchdown_speed`` top-end speed ``L |phi_dot|`` while P is within           m/s
                    :data:`TOUCHDOWN_BAND` of its end height, against
                    ``touchdown_speed_max``
``trolley_travel``  trolley position x inside ``trolley_travel``              m
``rope_out``        cable length l at most ``max_rope_out``                   m
``min_rope``        cable length l at least ``min_rope``                      m
==================  ========================================================  =========

A check whose task key is absent has status ``"not checked"`` (its value is still
computed: the report shows what the crane would have to take).  The kinematic checks
(travel, rope) cover a pre-positioning segment too; the force checks cover the samples
where the hook carries the payload.  Status words are those of the CSV metadata
(``"passed"``, ``"failed"``) plus ``"not checked"``.

:func:`checks_metadata` is the JSON-able form for the ``motor_profile.csv`` header
(key ``lift_checks``), so the CSV and the lift-plan document use the same names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from laydown_opt.config import LaydownTask
from laydown_opt.model import dynamics
# the touch-down band has one owner, the model's constraint families (the planner uses it)
from laydown_opt.model.constraints import TOUCHDOWN_BAND

__all__ = ["LiftCheck", "lift_checks", "checks_metadata", "CHECK_NAMES", "TOUCHDOWN_BAND",
           "PASSED", "FAILED", "NOT_CHECKED"]

PASSED, FAILED, NOT_CHECKED = "passed", "failed", "not checked"

CHECK_NAMES = ("capacity", "ground_bearing", "touchdown_speed", "trolley_travel", "rope_out",
               "min_rope")
"""Names of the checks, in report order (a contract: CSV metadata and report use them)."""


_RTOL = 1e-9

_TITLES = {
    "capacity": "Hoist capacity (peak tension x dynamic factor)",
    "ground_bearing": "Ground bearing under the pivot",
    "touchdown_speed": "Touch-down speed of the top end",
    "trolley_travel": "Trolley travel",
    "rope_out": "Hoist drum: maximum rope out",
    "min_rope": "Hoist: minimum rope (two-block)",
}


@dataclass(frozen=True)
class LiftCheck:
    """One crane or ground check.

    name : one of :data:`CHECK_NAMES`.  title : what a reader sees.
    status : ``"passed"``, ``"failed"`` or ``"not checked"`` (no limit given).
    value : the checked quantity's worst value (unit ``unit``); ``limit`` the allowed value
        (NaN when not checked); ``margin`` ``limit - value`` for an upper limit, ``value -
        limit`` for a lower one (>= 0 passes; NaN when not checked).
    t, phi : where the worst value occurs (s, rad; NaN if nowhere).  scenario : payload
        scenario index (``task.payload.scenarios()``).
    detail : one line saying how it was computed and the limit's key.
    """

    name: str
    title: str
    status: str
    value: float
    limit: float
    margin: float
    unit: str
    t: float = float("nan")
    phi: float = float("nan")
    scenario: int = 0
    detail: str = ""

    @property
    def passed(self) -> bool:
        """False only for a failed check (``not checked`` is not a failure)."""
        return self.status != FAILED

    @property
    def checked(self) -> bool:
        return self.status != NOT_CHECKED

    @property
    def utilisation(self) -> float:
        """value / limit (upper limits) - the share of the allowed value used."""
        if not self.checked or self.limit == 0:
            return float("nan")
        return float(self.value / self.limit)

    def to_dict(self) -> dict:
        f = lambda v: None if not np.isfinite(v) else float(v)  # noqa: E731
        return {"status": self.status, "value": f(self.value), "limit": f(self.limit),
                "margin": f(self.margin), "unit": self.unit, "t_s": f(self.t),
                "phi_deg": f(math.degrees(self.phi)) if np.isfinite(self.phi) else None,
                "scenario": int(self.scenario), "detail": self.detail}


def _status(margin: float, scale: float) -> str:
    return PASSED if margin >= -_RTOL * max(1.0, abs(scale)) else FAILED


def _upper(name, values, limit, unit, t, phi, scen_idx, detail) -> LiftCheck:
    """Check ``values <= limit`` (``limit`` None: not checked)."""
    i = int(np.nanargmax(values))
    v = float(values[i])
    if limit is None:
        return LiftCheck(name, _TITLES[name], NOT_CHECKED, v, float("nan"), float("nan"), unit,
                         float(t[i]), float(phi[i]), int(scen_idx[i]), detail)
    m = float(limit) - v
    return LiftCheck(name, _TITLES[name], _status(m, limit), v, float(limit), m, unit,
                     float(t[i]), float(phi[i]), int(scen_idx[i]), detail)


def _segments(profile):
    pre = getattr(profile, "preposition", None)
    return ([pre] if pre is not None else []) + [profile]


def _cols(seg):
    return [np.asarray(getattr(seg, k), float) for k in
            ("t", "x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot")]


def lift_checks(profile, task: LaydownTask | None = None) -> list[LiftCheck]:
    """The crane and ground checks of ``profile`` (in :data:`CHECK_NAMES` order).

    Parameters
    ----------
    profile : MotorProfile, or any object with arrays ``t, x, x_dot, x_ddot, l, l_dot,
        l_ddot`` (a Plan's nodes work too) and optionally ``preposition``.
    task : LaydownTask.  Default ``profile.task`` (the user's task: its crane, ground and
        lay-down data are the limits).

    Returns
    -------
    list of LiftCheck.  Never raises for a failed check.
    """
    task = task or profile.task
    c, p, ld = task.crane, task.payload, task.laydown
    H, L = c.trolley_height, p.length
    out: list[LiftCheck] = []

    # ---- forces over the lay-down samples, every payload scenario
    t, x, xd, xdd, lq, ld_, ldd = _cols(profile)
    scen = p.scenarios()
    T = np.empty((len(scen), t.size))
    Fj = np.empty_like(T)
    phi = phid = None
    for k, sp in enumerate(scen):
        ev = dynamics.evaluate(sp, H, x, xd, xdd, lq, ld_, ldd)
        T[k], Fj[k] = ev["T"], ev["F_j"]
        phi, phid = ev["phi"], ev["phi_dot"]  # kinematics: the same for every scenario

    def worst(arr):
        k, i = np.unravel_index(int(np.nanargmax(arr)), arr.shape)
        return arr[k, i], i, k

    tv, ti, tk = worst(T)
    val = np.array([tv * c.dynamic_factor])
    out.append(_upper("capacity", val, c.rated_capacity, "N", t[[ti]], phi[[ti]], [tk],
                      f"dynamic_factor {c.dynamic_factor:g} x peak cable tension "
                      f"{tv / 1e3:.4g} kN vs crane.rated_capacity "
                      + ("(not given)" if c.rated_capacity is None
                         else f"{c.rated_capacity / 1e3:.4g} kN")))

    g = task.ground
    fv, fi, fk = worst(Fj)
    if g is None:
        out.append(LiftCheck("ground_bearing", _TITLES["ground_bearing"], NOT_CHECKED,
                             float("nan"), float("nan"), float("nan"), "Pa", float(t[fi]),
                             float(phi[fi]), int(fk),
                             f"peak pivot force F_j {fv / 1e3:.4g} kN; no [ground] "
                             "allowable_pressure and contact_area given"))
    else:
        press = np.array([fv / g.contact_area])
        out.append(_upper("ground_bearing", press, g.allowable_pressure, "Pa", t[[fi]],
                          phi[[fi]], [fk],
                          f"peak vertical pivot force F_j {fv / 1e3:.4g} kN over "
                          f"ground.contact_area {g.contact_area:g} m^2 vs "
                          f"ground.allowable_pressure {g.allowable_pressure / 1e3:.4g} kPa"))

    # ---- touch-down: top-end speed while P is within the band of its end height
    speed = L * np.abs(phid)
    height_left = L * (np.cos(phi) - math.cos(ld.phi_end))
    band = height_left <= TOUCHDOWN_BAND
    band[-1] = True  # the end sample is the contact itself
    sv = np.where(band, speed, -np.inf)
    out.append(_upper("touchdown_speed", sv, ld.touchdown_speed_max, "m/s", t, phi,
                      np.zeros(t.size, int),
                      f"largest top-end speed L |phi_dot| while P is within "
                      f"{TOUCHDOWN_BAND:g} m of its height at phi_end vs "
                      "laydown.touchdown_speed_max"
                      + ("" if ld.touchdown_speed_max is not None else " (not given)")))

    # ---- kinematic limits over every segment (a pre-positioning move drives the crane too)
    segs = [_cols(s) for s in _segments(profile)]
    ts = np.concatenate([s[0] for s in segs])
    xs = np.concatenate([s[1] for s in segs])
    ls = np.concatenate([s[4] for s in segs])
    ph_all = np.concatenate([np.full(s[0].size, np.nan) for s in segs[:-1]] + [phi])
    zero = np.zeros(ts.size, int)
    if c.trolley_travel is None:
        i = int(np.argmax(np.abs(xs)))
        out.append(LiftCheck("trolley_travel", _TITLES["trolley_travel"], NOT_CHECKED,
                             float(xs[i]), float("nan"), float("nan"), "m", float(ts[i]),
                             float(ph_all[i]), 0,
                             f"trolley x from {xs.min():.4g} to {xs.max():.4g} m; "
                             "crane.trolley_travel not given"))
    else:
        lo, hi = c.trolley_travel
        mg = np.minimum(xs - lo, hi - xs)
        i = int(np.argmin(mg))
        m = float(mg[i])
        out.append(LiftCheck("trolley_travel", _TITLES["trolley_travel"],
                             _status(m, max(abs(lo), abs(hi))), float(xs[i]),
                             float(lo if xs[i] - lo < hi - xs[i] else hi), m, "m",
                             float(ts[i]), float(ph_all[i]), 0,
                             f"trolley x from {xs.min():.4g} to {xs.max():.4g} m within "
                             f"crane.trolley_travel [{lo:g}, {hi:g}] m"))
    out.append(_upper("rope_out", ls, c.max_rope_out, "m", ts, ph_all, zero,
                      f"longest cable length l {ls.max():.4g} m vs crane.max_rope_out"
                      + ("" if c.max_rope_out is not None else " (not given)")))
    i = int(np.argmin(ls))
    if c.min_rope is None:
        out.append(LiftCheck("min_rope", _TITLES["min_rope"], NOT_CHECKED, float(ls[i]),
                             float("nan"), float("nan"), "m", float(ts[i]), float(ph_all[i]),
                             0, f"shortest cable length l {ls[i]:.4g} m; crane.min_rope "
                             "not given"))
    else:
        m = float(ls[i] - c.min_rope)
        out.append(LiftCheck("min_rope", _TITLES["min_rope"], _status(m, c.min_rope),
                             float(ls[i]), float(c.min_rope), m, "m", float(ts[i]),
                             float(ph_all[i]), 0,
                             f"shortest cable length l {ls[i]:.4g} m vs crane.min_rope "
                             f"{c.min_rope:g} m"))
    return out


def checks_metadata(checks: list[LiftCheck]) -> dict:
    """``{"lift_checks": {name: {...}}, "lift_checks_status": ...}`` for the CSV header:
    the same names, units and status words as the lift-plan document."""
    failed = [c.name for c in checks if c.status == FAILED]
    return {"lift_checks": {c.name: c.to_dict() for c in checks},
            "lift_checks_status": FAILED if failed else PASSED,
            "lift_checks_failed": failed}

"""Independent replay verification of a motor profile.

:func:`verify` checks what the drives will be commanded, not what the optimiser believed.
It never imports the NLP module and never uses the plan's interpolation: it starts from the
commanded samples ``(x, x_dot, x_ddot)`` and ``(l, l_dot, l_ddot)`` alone and

1. checks the drive limits sample by sample (velocity, acceleration, and jerk as the
   acceleration difference over one cycle), and that the samples are a consistent motion
   (the position and velocity increments agree with the sampled derivatives to within what
   a jerk-limited motion allows: ``|dv - h (a0 + a1)/2| <= j_max h^2 / 4`` and
   ``|dp - h (v0 + v1)/2 - h^2 (a0 - a1)/12| <= j_max h^3 / 6``);
2. interpolates between samples with its own quintic Hermite polynomials (position,
   velocity and acceleration matched at both ends of every cycle), ``substeps`` points per
   cycle, and on samples plus interpolated points recomputes phi and theta from the
   closure (eq. 8, :mod:`.geometry`) and T, F_i, F_j from the dynamics (eqs. 11-13,
   :mod:`.dynamics`), for every payload scenario of a robust task;
3. evaluates every constraint margin with the task margins (:mod:`.constraints`) and
   reports the worst of each family with where it occurs (t, phi, scenario);
   Besides the five families of :mod:`.constraints` it checks ``reach``, the distance of
   the commanded (x, l) from the edge of the chain's reachable set (a commanded position
   the taut cable cannot meet would drag or lift the payload);
4. checks the boundary states: the lay-down starts at rest at ``phi_start`` (and
   ``theta_start``) and ends at rest at ``phi_end``; a pre-positioning segment starts at
   its recorded start state and ends at rest at the lay-down's start (before the hook
   carries the payload, the default, only its drive limits, consistency and end states
   are checked; see :func:`laydown_opt.drive.smoothing.preposition`);
5. replays the time-optimal emergency stop (:func:`laydown_opt.drive.stops.stop_moves`) from
   every sample in the same way: every stop at ``stop_points`` uniform points plus its
   phase ends, then the critical stops (margin within 0.02 m g, 0.5 deg or 1 cm of zero or
   of the worst stop; at most one per 10 ms) again at ``refine_points`` points; it reports
   the worst stop margin of each family and the stretches of the profile from which a
   stop would break a constraint; ``require_safe_stops=True`` makes such a stretch a
   failure.

Tolerances: a margin fails below ``-atol`` (1e-6 m g or rad); drive limits hold to a
relative ``1e-9``; boundary phi to 1e-4 rad, theta to 1e-3 rad, rest to 1e-6 m/s, m/s^2.

The result is a :class:`Verification` object, never an exception.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from laydown_opt.config import LaydownTask, Payload
from laydown_opt.drive.stops import hermite_quintic
from laydown_opt.model import dynamics, geometry
from laydown_opt.model.constraints import FAMILIES, constraint_margins

__all__ = ["verify", "Verification", "WorstMargin", "evaluate_motion", "hermite_quintic"]

log = logging.getLogger(__name__)

_CHUNK = 4096

UNITS = {"slip": "m g", "pivot": "m g", "tension": "m g", "side_pull": "rad", "stable": "rad",
         "reach": "m"}
CHECKS = tuple(f for f in FAMILIES if f != "tension_rate") + ("reach",)
"""Constraint families plus ``reach`` (the dynamic-load family ``tension_rate`` is a
planning constraint against the rope's rocking mode: on an exported profile its purpose,
no slip and no slack on the elastic rope, is checked directly by the compliant execution
check of the release gate, not by this rigid replay).  ``reach``: how far the chain is
from the edge of its reachable
set, ``min(L + l - D, D - |L - l|)`` with ``D = |O trolley|`` (m; negative: the commanded
trolley/hoist positions cannot be met by a taut cable on a pivoted payload, which would be
dragged or lifted)."""


def _reach_margin(x, l, L, H):  # noqa: E741
    D = np.hypot(x, H)
    return np.minimum(L + l - D, D - np.abs(L - l))


def _margins(task, scen, ev, x, l, raw=False):  # noqa: E741
    """Per scenario: dict check -> margins; force margins NaN where unreachable."""
    reach = _reach_margin(x, l, task.payload.length, task.crane.trolley_height)
    out = []
    for si, p in enumerate(scen):
        evs = {"phi": ev["phi"], "theta": ev["theta"], "T": ev["T"][si], "F_i": ev["F_i"][si],
               "F_j": ev["F_j"][si]}
        mg = constraint_margins(task, evs, payload=p, raw=raw)
        mg["reach"] = reach
        out.append(mg)
    return out


# ----------------------------------------------------------------- vectorised evaluation
@lru_cache(maxsize=None)
def _mapped(which: str, n: int):
    fn = geometry._chain_function() if which == "chain" else dynamics._angle_function()
    return fn.map(n)


def _call_mapped(which: str, args: list[np.ndarray], params: tuple) -> list[np.ndarray]:
    """Evaluate a CasADi function of the project on whole arrays (chunks of a fixed map)."""
    n = args[0].size
    if n == 0:
        return [np.zeros(0) for _ in range(6 if which == "chain" else 3)]
    c = min(_CHUNK, 1 << max(0, int(math.ceil(math.log2(n)))))
    f = _mapped(which, c)
    outs: list[list[np.ndarray]] = []
    for s in range(0, n, c):
        sl = [a[s:s + c] for a in args]
        m = sl[0].size
        if m < c:
            sl = [np.concatenate([a, np.full(c - m, a[-1])]) for a in sl]
        res = f(*[a.reshape(1, -1) for a in sl], *params)
        outs.append([np.asarray(r).ravel()[:m] for r in res])
    return [np.concatenate(col) for col in zip(*outs)]


def evaluate_motion(payload: Payload | list[Payload], trolley_height: float, x, x_dot, x_ddot,
                    l, l_dot, l_ddot) -> dict[str, Any]:  # noqa: E741
    """phi, theta, rates (eq. 8) and T, F_i, F_j (eqs. 11-13) from motor samples.

    The same CasADi expressions as :func:`laydown_opt.model.dynamics.evaluate` (geometry's chain
    function and dynamics' force function), evaluated through a fixed-size ``map`` (about
    7 times faster on long arrays); unreachable samples give NaN instead of raising, with
    ``reachable`` False.  With a list of payloads, ``T, F_i, F_j`` are lists (one array per
    payload).
    """
    arrs = np.broadcast_arrays(*[np.asarray(a, float) for a in
                                 (x, x_dot, x_ddot, l, l_dot, l_ddot)])
    shape = arrs[0].shape
    flat = [a.ravel() for a in arrs]
    L, H = (payload[0] if isinstance(payload, list) else payload).length, float(trolley_height)
    ok = geometry.reachable(flat[0], flat[3], L, H)
    # unreachable samples get a harmless reachable stand-in (results masked to NaN below)
    safe = [np.where(ok, a, b) for a, b in zip(flat, (0.0, 0.0, 0.0, H - L * 0.5, 0.0, 0.0))]
    phi, theta, phid, thetad, phidd, _ = _call_mapped("chain", safe, (L, H))
    out: dict[str, Any] = {"phi": phi, "theta": theta, "phi_dot": phid, "theta_dot": thetad,
                           "phi_ddot": phidd}
    pays = payload if isinstance(payload, list) else [payload]
    forces = []
    for p in pays:
        T, Fi, Fj = _call_mapped("angle", [phi, phid, phidd, theta],
                                 (p.mass, p.length, p.com_distance, p.inertia_about_pivot))
        forces.append((T, Fi, Fj))
    bad = ~ok
    for k in ("phi", "theta", "phi_dot", "theta_dot", "phi_ddot"):
        out[k] = np.where(bad, np.nan, out[k]).reshape(shape)
    fl = [[np.where(bad, np.nan, f).reshape(shape) for f in trip] for trip in forces]
    if isinstance(payload, list):
        out["T"], out["F_i"], out["F_j"] = ([f[i] for f in fl] for i in range(3))
    else:
        out["T"], out["F_i"], out["F_j"] = fl[0]
    out["reachable"] = ok.reshape(shape)
    return out


# ----------------------------------------------------------------- result objects
@dataclass
class WorstMargin:
    """Worst (smallest) margin of one check: ``value`` (in ``unit``; < 0 is a violation),
    where it occurs (``t`` s, ``phi`` rad) and for which payload ``scenario`` (index into
    ``task.payload.scenarios()``)."""

    name: str
    value: float
    t: float
    phi: float
    unit: str
    scenario: int = 0

    def describe(self) -> str:
        ph = "" if not np.isfinite(self.phi) else f", phi = {math.degrees(self.phi):.2f} deg"
        return f"{self.name} margin {self.value:.4g} {self.unit} at t = {self.t:.3f} s{ph}"

    def to_dict(self) -> dict:
        return {"value": float(self.value), "unit": self.unit, "t_s": float(self.t),
                "phi_deg": float(math.degrees(self.phi)) if np.isfinite(self.phi) else None,
                "scenario": int(self.scenario)}


@dataclass
class Verification:
    """Outcome of :func:`verify`.

    Attributes
    ----------
    passed : bool.  Every constraint, drive limit, consistency and boundary check holds
        (and no emergency stop is unsafe, when ``require_safe_stops``).
    worst : dict name -> WorstMargin.  Constraint families (``slip, pivot, tension,
        side_pull, stable``: margins in m g or rad) and drive limits (``trolley_velocity``
        ... ``hoist_jerk``: ``1 - |value| / limit``).
    boundary : dict name -> float.  Boundary-state errors (rad, m, m/s, m/s^2).
    stop_worst : dict family -> WorstMargin.  Worst margin along any emergency stop; ``t``
        is the time of the sample the stop starts from.
    unsafe_stops : list of dicts ``{t_start_s, t_end_s, families, worst}``: stretches of
        the profile from which an emergency stop breaks a constraint.
    failed : list of str.  Names of the failed checks.
    messages : list of str.  Human-readable findings, failures first.
    digest, task_hash : identify the verified samples and task (checked by the exporter).
    info : dict.  Point counts, scenarios, timings, stop durations.
    preposition : Verification or None.  Result for an attached pre-positioning segment.
    """

    passed: bool
    worst: dict
    boundary: dict
    stop_worst: dict
    unsafe_stops: list
    failed: list
    messages: list
    digest: str
    task_hash: str
    require_safe_stops: bool = False
    info: dict = field(default_factory=dict)
    preposition: "Verification | None" = None

    def __bool__(self) -> bool:  # pragma: no cover - convenience
        return self.passed

    @property
    def success(self) -> bool:
        """The one success flag of every result (the same as ``passed``)."""
        return bool(self.passed)

    @property
    def message(self) -> str:
        if self.passed:
            fam = [w for k, w in self.worst.items() if k in CHECKS and k != "reach"]
            tight = min(fam, key=lambda w: w.value / (0.1 if w.unit == "rad" else 1.0),
                        default=None)
            s = "verified"
            if tight is not None:
                s += f"; tightest: {tight.describe()}"
            if self.unsafe_stops:
                s += f"; {len(self.unsafe_stops)} stretch(es) with unsafe emergency stops"
            return s
        return "; ".join(self.messages[:3]) if self.messages else "verification failed"

    def deficits(self) -> list[tuple[str, float]]:
        """(family, worst margin) of every failed margin check (stops when required)."""
        out = [(k, w.value) for k, w in self.worst.items() if k in self.failed]
        if self.require_safe_stops:
            out += [(k, w.value) for k, w in self.stop_worst.items() if w.value < 0]
        if self.preposition is not None and not self.preposition.passed:
            out += self.preposition.deficits()
        return out

    def worst_table(self) -> dict:
        return {k: w.to_dict() for k, w in self.worst.items()}

    def stop_summary(self) -> dict:
        d = {k: w.to_dict() for k, w in self.stop_worst.items()}
        d["max_stop_duration_s"] = self.info.get("max_stop_duration_s")
        d["unsafe_stretches"] = len(self.unsafe_stops)
        return d

    def to_dict(self) -> dict:
        return {"passed": self.passed, "message": self.message, "failed": list(self.failed),
                "worst": self.worst_table(), "boundary": dict(self.boundary),
                "stops": self.stop_summary(), "unsafe_stops": list(self.unsafe_stops),
                "messages": list(self.messages), "digest": self.digest,
                "task_hash": self.task_hash}

    def report(self) -> str:
        """A plain-text table of worst margins (for logs and report.md)."""
        rows = [f"{'check':<22} {'worst margin':>14}  {'unit':<18} {'t [s]':>9} "
                f"{'phi [deg]':>9}"]
        for k, w in self.worst.items():
            ph = f"{math.degrees(w.phi):9.2f}" if np.isfinite(w.phi) else f"{'':>9}"
            rows.append(f"{k:<22} {w.value:14.5g}  {w.unit:<18} {w.t:9.3f} {ph}")
        for k, w in self.stop_worst.items():
            ph = f"{math.degrees(w.phi):9.2f}" if np.isfinite(w.phi) else f"{'':>9}"
            rows.append(f"{'stop ' + k:<22} {w.value:14.5g}  {w.unit:<18} {w.t:9.3f} {ph}")
        rows.append(f"-> {'PASSED' if self.passed else 'FAILED'}: {self.message}")
        return "\n".join(rows)


# ----------------------------------------------------------------- the checks
def _family_worst(margins_by_scen, t, phi, atol):
    """Worst of each family over scenarios and points."""
    worst = {}
    for fam in CHECKS:
        best = None
        for si, mg in enumerate(margins_by_scen):
            v = mg[fam]
            v = np.where(np.isfinite(v), v, np.inf)  # unreachable points count under reach
            i = int(np.argmin(v))
            if best is None or v[i] < best.value:
                best = WorstMargin(fam, float(v[i]), float(t[i]), float(phi[i]), UNITS[fam], si)
        worst[fam] = best
    return worst


def _motor_checks(prof, limits, rtol):
    """Drive limits at the samples and consistency of the samples (see module doc)."""
    out, cons = {}, {}
    t = np.asarray(prof.t, float)
    h = np.diff(t)
    for axis, (p, v, a) in (("trolley", (prof.x, prof.x_dot, prof.x_ddot)),
                            ("hoist", (prof.l, prof.l_dot, prof.l_ddot))):
        lim = getattr(limits, axis)
        p, v, a = (np.asarray(q, float) for q in (p, v, a))
        jerk = np.diff(a) / h if h.size else np.zeros(0)
        for q, arr, m, tt in (("velocity", v, lim.max_velocity, t),
                              ("acceleration", a, lim.max_acceleration, t),
                              ("jerk", jerk, lim.max_jerk, t[:-1])):
            if arr.size == 0:
                continue
            util = np.abs(arr) / m
            i = int(np.argmax(util))
            out[f"{axis}_{q}"] = WorstMargin(f"{axis}_{q}", float(1.0 - util[i]) + rtol,
                                             float(tt[i]), float("nan"), "fraction of limit")
        if h.size:
            jm = lim.max_jerk
            rv = np.abs(np.diff(v) - h * (a[:-1] + a[1:]) / 2) - jm * h**2 / 4
            rp = (np.abs(np.diff(p) - h * (v[:-1] + v[1:]) / 2 - h**2 * (a[:-1] - a[1:]) / 12)
                  - jm * h**3 / 6)
            for q, r, tol in (("velocity", rv, 1e-9), ("position", rp, 1e-9)):
                i = int(np.argmax(r))
                cons[f"consistency_{axis}_{q}"] = (float(r[i]) - tol, float(t[i]))
    return out, cons


def _boundary(prof, task, ev0, ev1, tol_phi, tol_theta, tol_rate, tol_pos, start=None):
    err = {}
    rest_s = max(abs(prof.x_dot[0]), abs(prof.l_dot[0]), abs(prof.x_ddot[0]),
                 abs(prof.l_ddot[0]))
    rest_e = max(abs(prof.x_dot[-1]), abs(prof.l_dot[-1]), abs(prof.x_ddot[-1]),
                 abs(prof.l_ddot[-1]))
    checks = []
    if prof.kind == "preposition":
        s = getattr(prof, "start_state", None) or prof.info.get("start_state", {})
        tg = getattr(prof, "target_state", None) or prof.info.get("target_state", {})
        es = max([abs(getattr(prof, k)[0] - s.get(k, np.nan))
                  for k in ("x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot")])
        ee = max(abs(prof.x[-1] - tg.get("x", np.nan)), abs(prof.l[-1] - tg.get("l", np.nan)))
        err.update(start_state=es, end_position=ee, end_rest=rest_e)
        checks += [("start_state", es, tol_pos), ("end_position", ee, tol_pos),
                   ("end_rest", rest_e, tol_rate)]
    elif start is not None:  # a continuation from a given mid-motion state
        ld = task.laydown
        ep = max(abs(prof.x[0] - start["x"]), abs(prof.l[0] - start["l"]))
        er = max(abs(getattr(prof, k)[0] - start.get(k, 0.0))
                 for k in ("x_dot", "x_ddot", "l_dot", "l_ddot"))
        e_pe = abs(ev1["phi"] - ld.phi_end)
        err.update(start_position=ep, start_rates=er, end_phi=e_pe, end_rest=rest_e)
        checks += [("start_position", ep, tol_pos), ("start_rates", er, tol_rate),
                   ("end_phi", e_pe, tol_phi), ("end_rest", rest_e, tol_rate)]
    else:
        ld = task.laydown
        e_ps = abs(ev0["phi"] - ld.phi_start)
        e_ts = abs(ev0["theta"] - ld.theta_start)
        e_pe = abs(ev1["phi"] - ld.phi_end)
        err.update(start_phi=e_ps, start_theta=e_ts, start_rest=rest_s, end_phi=e_pe,
                   end_rest=rest_e)
        checks += [("start_phi", e_ps, tol_phi), ("start_theta", e_ts, tol_theta),
                   ("start_rest", rest_s, tol_rate), ("end_phi", e_pe, tol_phi),
                   ("end_rest", rest_e, tol_rate)]
    failed = [(n, float(e), tol) for n, e, tol in checks if not (e <= tol)]
    return {k: float(v) for k, v in err.items()}, failed


def _stop_points(batch, n_uniform):
    """Stop-relative evaluation times (n, m): uniform, plus the distinct phase ends of both
    axes (where the accelerations, hence the dynamic forces, peak)."""
    dur = batch.duration
    u = np.linspace(0.0, 1.0, n_uniform)[None, :] * dur[:, None]
    bp = np.sort(np.minimum(batch.breakpoints(), dur[:, None]), axis=1)
    dup = np.concatenate([bp[:, :1] <= 1e-12, np.diff(bp, axis=1) <= 1e-9], axis=1)
    dup |= bp >= dur[:, None] - 1e-12  # the end is a uniform point already
    order = np.argsort(dup, axis=1, kind="stable")  # distinct ones first
    bp = np.take_along_axis(bp, order, axis=1)
    keep = int((~dup).sum(axis=1).max()) if bp.size else 0
    bp = bp[:, :keep]
    # rows with fewer distinct phase ends repeat their end point (harmless duplicates)
    filler = np.take_along_axis(dup, order, axis=1)[:, :keep]
    bp = np.where(filler, dur[:, None], bp)
    return np.concatenate([u, bp], axis=1)


_REFINE_BAND = {"m g": 0.02, "rad": math.radians(0.5), "m": 0.01}
"""Stops whose coarse margin lies within this band of zero or of the worst stop are
re-evaluated densely."""
_REFINE_MAX = 20000


def _stop_pass(task, scen, H, batch, n_uniform, raw):
    """Margins along every stop of ``batch``: per-stop minimum of each check, and the
    location (value, stop index, phi, scenario) of each check's worst."""
    ts = _stop_points(batch, n_uniform)
    sp, sv, sa = batch.state_at(ts)  # (n, 2, q)
    n, q = ts.shape
    sx, sl = sp[:, 0].ravel(), sp[:, 1].ravel()
    sev = evaluate_motion(scen, H, sx, sv[:, 0].ravel(), sa[:, 0].ravel(),
                          sl, sv[:, 1].ravel(), sa[:, 1].ravel())
    fam_min = {fam: np.full(n, np.inf) for fam in CHECKS}
    loc = {fam: (np.inf, 0, float("nan"), 0) for fam in CHECKS}
    phi_s = sev["phi"].reshape(n, q)
    for si, mgs in enumerate(_margins(task, scen, sev, sx, sl, raw=raw)):
        for fam in CHECKS:
            v = mgs[fam].reshape(n, q)
            v = np.where(np.isfinite(v), v, np.inf)
            vmin = v.min(axis=1)
            fam_min[fam] = np.minimum(fam_min[fam], vmin)
            k = int(np.argmin(vmin))
            if vmin[k] < loc[fam][0]:
                loc[fam] = (float(vmin[k]), k, float(phi_s[k, int(np.argmin(v[k]))]), si)
    return fam_min, loc, ts.size


def verify(profile, task: LaydownTask | None = None, *, atol: float = 1e-6,
           rtol_limits: float = 1e-9, substeps: int | None = None, check_stops: bool = True,
           require_safe_stops: bool = False, stop_points: int = 8, refine_points: int = 64,
           stop_margins: str = "task", stop_synchronization: str = "none",
           tol_phi: float = 1e-4, tol_theta: float = 1e-3, tol_rate: float = 1e-6,
           tol_pos: float = 1e-6, attach: bool = True,
           start_state: dict | None = None) -> Verification:
    """Replay a motor profile through geometry and dynamics and check the task.

    Parameters
    ----------
    profile : MotorProfile (or any object with arrays ``t, x, x_dot, x_ddot, l, l_dot,
        l_ddot``, ``control_rate_hz``, ``kind`` and ``info``).
    task : LaydownTask.  Default ``profile.task``.
    atol : float.  A margin counts as violated below ``-atol`` (m g or rad).
    rtol_limits : float.  Relative slack on the drive limits (rounding only).
    substeps : int.  Interpolation sub-intervals per control cycle; default
        ``max(2, ceil(cycle / 2.5 ms))`` (4 at 100 Hz, 2 at 1 kHz).
    check_stops : bool.  Replay the emergency stop from every sample.
    require_safe_stops : bool.  An unsafe stop fails the verification.
    stop_points : int.  Uniform evaluation points along each stop (phase ends are added).
    refine_points : int.  Uniform points for the critical stops (margin within 0.02 m g,
        0.5 deg or 1 cm of zero or of the worst stop), re-evaluated densely.
    stop_margins : ``"task"`` (the task's margins, the same check as the profile) or
        ``"raw"`` (physical limits only: no slip, contact, taut cable, side pull).
    stop_synchronization : ``"none"`` (each drive brakes on its own time-optimal ramp),
        ``"time"`` (both axes come to rest together) or ``"coordinated"`` (the
        path-synchronous controlled stop, :func:`laydown_opt.drive.stops.coordinated_stops`,
        with the independent stop as the reported fallback, ``info["stop_fallbacks"]``).
    tol_phi, tol_theta : rad.  Boundary tolerance on phi (start and end) and theta (start).
    tol_rate : m/s, m/s^2.  Boundary tolerance on "at rest".
    tol_pos : m.  Pre-positioning start/end state tolerance.
    attach : bool.  Store the result as ``profile.verification``.
    start_state : dict or None.  For a continuation planned from a mid-motion state
        (``plan_laydown(..., from_state=...)``): keys ``x, l`` (m), optionally ``x_dot,
        l_dot`` (m/s), ``x_ddot, l_ddot`` (m/s^2), default 0.  The start boundary check then
        requires the first sample to be that state (``tol_pos``, ``tol_rate``) instead of
        rest at ``(phi_start, theta_start)``; every other check is unchanged.

    Returns
    -------
    Verification (never raises for a failed check).  An attached pre-positioning segment is
    verified too (``result.preposition``); it must pass for ``result.passed``.
    """
    from laydown_opt.drive.stops import coordinated_stops, stop_moves

    t_start = time.perf_counter()
    task = task or profile.task
    scen = task.payload.scenarios()
    H = task.crane.trolley_height
    t = np.asarray(profile.t, float)
    cols = [np.asarray(getattr(profile, k), float)
            for k in ("x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot")]
    n = t.size
    messages: list[str] = []
    failed: list[str] = []
    digest = profile.digest() if hasattr(profile, "digest") else ""

    if n < 2 or not all(np.all(np.isfinite(c)) for c in cols + [t]):
        msg = "profile has fewer than two samples or non-finite values"
        res = Verification(False, {}, {}, {}, [], ["consistency"], [msg], digest,
                           task.task_hash(), require_safe_stops)
        if attach:
            profile.verification = res
        return res

    # 1. drive limits and sample consistency
    motor, cons = _motor_checks(profile, task.limits, rtol_limits)
    for k, w in motor.items():
        if w.value < 0:
            failed.append(k)
            lim_name = f"limits.{k.replace('_', '.max_', 1)}"
            messages.append(f"{k} exceeds {lim_name} by {-w.value:.3g} of the limit at "
                            f"t = {w.t:.3f} s")
    for k, (r, tt) in cons.items():
        if r > 0:
            failed.append(k)
            messages.append(f"samples are not a consistent motion ({k}: increment off by "
                            f"{r:.3g} beyond the jerk-limited bound at t = {tt:.3f} s)")

    # 2. samples + own quintic interpolation between them
    # a pre-positioning move before the hook carries the payload has no payload to check
    loaded = not (getattr(profile, "kind", "laydown") == "preposition"
                  and not (getattr(profile, "attached", False)
                           or profile.info.get("attached", False)))
    worst: dict = {}
    dt = float(np.median(np.diff(t)))
    m = int(substeps) if substeps else max(2, int(math.ceil(dt / 0.0025 - 1e-9)))
    tq = t
    if loaded:
        s = np.arange(1, m) / m
        hcyc = np.diff(t)
        pts = cols
        if m > 1:
            inner = []
            for (pi, vi, ai) in ((0, 1, 2), (3, 4, 5)):
                p, v, a = cols[pi], cols[vi], cols[ai]
                inner.append(hermite_quintic(hcyc, p[:-1], v[:-1],
                                             a[:-1], p[1:], v[1:], a[1:], s))
            tin = (t[:-1, None] + hcyc[:, None] * s[None, :]).ravel()
            tq = np.concatenate([t, tin])
            pts = [np.concatenate([cols[0], inner[0][0].ravel()]),
                   np.concatenate([cols[1], inner[0][1].ravel()]),
                   np.concatenate([cols[2], inner[0][2].ravel()]),
                   np.concatenate([cols[3], inner[1][0].ravel()]),
                   np.concatenate([cols[4], inner[1][1].ravel()]),
                   np.concatenate([cols[5], inner[1][2].ravel()])]
        ev = evaluate_motion(scen, H, *pts)
        reach = ev["reachable"]
        mg_scen = _margins(task, scen, ev, pts[0], pts[3])
        worst = _family_worst(mg_scen, tq, ev["phi"], atol)
        if not np.all(reach):
            i = int(np.flatnonzero(~reach)[0])
            failed.append("reachable")
            messages.append(f"the chain cannot reach the commanded trolley/hoist position "
                            f"at t = {tq[i]:.3f} s (x = {pts[0][i]:.4g} m, l = "
                            f"{pts[3][i]:.4g} m): the payload would be dragged or lifted")
        for fam, w in worst.items():
            if fam == "reach":
                continue
            if w.value < -atol:
                failed.append(fam)
                sw = scen[w.scenario]
                sc = "" if len(scen) == 1 else (
                    f" (payload scenario {w.scenario}: mu_static = {sw.mu_static:g}, "
                    f"com_distance = {sw.com_distance:g} m)")
                messages.append(f"{fam} constraint violated: {w.describe()}{sc}")
    worst.update(motor)

    # 3. boundary states
    ev01 = evaluate_motion(task.payload, H, *[c[[0, -1]] for c in cols]) if loaded else None
    boundary, bfail = _boundary(profile, task,
                                {k: ev01[k][0] for k in ("phi", "theta")} if loaded else {},
                                {k: ev01[k][1] for k in ("phi", "theta")} if loaded else {},
                                tol_phi, tol_theta, tol_rate, tol_pos, start_state)
    for name, e, tol in bfail:
        failed.append(f"boundary:{name}")
        messages.append(f"boundary state {name} off by {e:.3g} (tolerance {tol:g})")

    # 4. emergency stops from every sample
    stop_worst: dict = {}
    unsafe: list = []
    info: dict = {"n_samples": n, "n_points": int(tq.size), "substeps": m,
                  "scenarios": len(scen), "control_rate_hz": getattr(profile,
                                                                     "control_rate_hz", 1 / dt)}
    info["payload_checked"] = loaded
    if check_stops and loaded:
        P = np.column_stack([cols[0], cols[3]])
        V = np.column_stack([cols[1], cols[4]])
        A = np.column_stack([cols[2], cols[5]])
        if stop_synchronization == "coordinated":
            batch = coordinated_stops(t, P, V, A, task.limits)
            info["stop_fallbacks"] = int(np.sum(~batch.coordinated))
        else:
            batch = stop_moves(P, V, A, task.limits, synchronization=stop_synchronization)
        if stop_margins not in ("task", "raw"):
            raise ValueError(f"stop_margins = {stop_margins!r} is invalid: 'task' or 'raw'")
        raw = stop_margins == "raw"
        fam_min, loc, n_pts = _stop_pass(task, scen, H, batch, max(2, int(stop_points)), raw)
        # refine the critical stops densely: the coarse points can miss a peak between them
        crit = np.zeros(n, bool)
        for fam in CHECKS:
            band = _REFINE_BAND[UNITS[fam]]
            crit |= fam_min[fam] < max(np.min(fam_min[fam]) + band, band)
        idx = np.flatnonzero(crit)
        # neighbouring samples of a fast control rate have nearly the same stop: refine at
        # most one stop per 10 ms (the coarse pass still covers every sample)
        step = max(1, int(round(0.01 / dt)))
        if step > 1 and idx.size:
            keep = np.concatenate([[True], np.diff(idx // step) > 0])
            idx = idx[keep]
        if idx.size > _REFINE_MAX:
            score = np.min([fam_min[f][idx] / _REFINE_BAND[UNITS[f]] for f in CHECKS], axis=0)
            idx = idx[np.argsort(score)[:_REFINE_MAX]]
        if idx.size:
            fm2, loc2, n2 = _stop_pass(task, scen, H, batch.subset(idx), refine_points, raw)
            n_pts += n2
            for fam in CHECKS:
                fam_min[fam][idx] = np.minimum(fam_min[fam][idx], fm2[fam])
                if loc2[fam][0] < loc[fam][0]:
                    v_, k_, ph_, si_ = loc2[fam]
                    loc[fam] = (v_, int(idx[k_]), ph_, si_)
        for fam in CHECKS:
            v_, k_, ph_, si_ = loc[fam]
            stop_worst[fam] = WorstMargin(fam, float(v_), float(t[k_]), float(ph_),
                                          UNITS[fam], si_)
        per_sample = np.full(n, np.inf)
        for fam in CHECKS:
            per_sample = np.minimum(per_sample, fam_min[fam])
        bad = per_sample < -atol
        if np.any(bad):
            edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
            for a_, b_ in zip(edges[::2], edges[1::2]):
                fams = [f for f in CHECKS if np.any(fam_min[f][a_:b_] < -atol)]
                unsafe.append({"t_start_s": float(t[a_]), "t_end_s": float(t[b_ - 1]),
                               "families": fams,
                               "worst": float(per_sample[a_:b_].min())})
            txt = ", ".join(f"{u['t_start_s']:.2f}-{u['t_end_s']:.2f} s "
                            f"({'/'.join(u['families'])})" for u in unsafe[:5])
            more = "" if len(unsafe) <= 5 else f" and {len(unsafe) - 5} more"
            msg = f"an emergency stop would be unsafe from {txt}{more}"
            if require_safe_stops:
                failed.append("safe_stops")
                messages.append(msg)
            else:
                messages.append("warning: " + msg)
        info.update(n_stop_points=int(n_pts), n_stops_refined=int(idx.size),
                    max_stop_duration_s=float(batch.duration.max()),
                    stop_margins=stop_margins, stop_synchronization=stop_synchronization)

    # pre-positioning segment
    pre_res = None
    pre = getattr(profile, "preposition", None)
    if pre is not None:
        pre_res = verify(pre, task, atol=atol, rtol_limits=rtol_limits, substeps=substeps,
                         check_stops=check_stops, require_safe_stops=require_safe_stops,
                         stop_points=stop_points, refine_points=refine_points,
                         stop_margins=stop_margins,
                         stop_synchronization=stop_synchronization, tol_phi=tol_phi,
                         tol_theta=tol_theta, tol_rate=tol_rate, tol_pos=tol_pos,
                         attach=attach)
        if not pre_res.passed:
            failed.append("preposition")
            messages.append(f"pre-positioning segment: {pre_res.message}")
        if not np.allclose([pre.x[-1], pre.l[-1]], [cols[0][0], cols[3][0]], atol=tol_pos):
            failed.append("boundary:preposition_join")
            messages.append("the pre-positioning segment does not end at the lay-down's start")

    # failures first, then warnings
    messages.sort(key=lambda s_: s_.startswith("warning"))
    info["elapsed_s"] = time.perf_counter() - t_start
    res = Verification(passed=not failed, worst=worst, boundary=boundary, stop_worst=stop_worst,
                       unsafe_stops=unsafe, failed=failed, messages=messages, digest=digest,
                       task_hash=task.task_hash(), require_safe_stops=require_safe_stops,
                       info=info, preposition=pre_res)
    if attach:
        profile.verification = res
    log.info("verification %s in %.3f s (%d points, %d stop points)",
             "passed" if res.passed else "FAILED", info["elapsed_s"], info["n_points"],
             info.get("n_stop_points", 0))
    return res

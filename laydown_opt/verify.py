"""Independent replay verification of a motor profile.

:func:`verify` checks what the drives will be commanded, not what the optimiser believed.
It never imports the NLP module and never uses the plan's interpolation: it starts from the
commanded samples ``(x, x_dot, x_ddot)`` and ``(l, l_dot, l_ddot)`` alone and

1. checks the drive limits sample by sample (velocity, acceleration, and jerk as the
   acceleration difference over one cycle), and that the samples are a consistent motion
   (the position and velocity increments agree with the sampled derivatives to within what
   a jerk-limited motion allows: ``|dv - h (a0 + a1)/2| <= j_max h^2 / 4`` and
   ``|dp - h (v0 + v1)/2 - h^2 (a0 - a1)/12| <= j_max h^3 / 6``);
2. interpolates between samples with the quintic Hermite polynomials of
   :mod:`laydown_opt.motion` (never the plan's interpolation; position,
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

Tolerances (:class:`VerifyOptions`, keyed ``verify.<field>``): a margin fails below
``-atol`` (1e-6 m g or rad); drive limits hold to a relative ``1e-9``; boundary phi to
1e-4 rad, theta to 1e-3 rad, rest to 1e-6 m/s, m/s^2.

:func:`verify` is a sequence of named steps (:data:`STEPS`), each a function of the
commanded samples (:class:`laydown_opt.motion.MotionSamples`), the task and the options
that returns a :class:`StepResult`: :func:`read_samples` -> :func:`check_drive_limits`
(check 1) -> :func:`densify` and :func:`check_forces` (checks 2, 3) ->
:func:`check_boundary` (check 4) -> :func:`check_emergency_stops` (check 5) ->
:func:`check_preposition` -> :func:`assemble`.

The result is a :class:`Verification` object, never an exception (a bad option is a
:class:`~crane_core.config.ConfigError`: bad input, not a failed check).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, fields, replace
from functools import lru_cache
from typing import Any

import numpy as np

from crane_core.config import ConfigError, boolean, choice, in_range, integer
from laydown_opt.config import LaydownTask, Payload
from laydown_opt.model import dynamics, geometry
from laydown_opt.model.constraints import FAMILIES, constraint_margins
from laydown_opt.motion import MotionSamples, hermite_quintic

__all__ = ["verify", "Verification", "WorstMargin", "evaluate_motion", "hermite_quintic",
           "VerifyOptions", "StepResult", "STEPS"]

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
    if n >= geometry.NUMPY_MIN_SAMPLES:  # the numpy translation of the same instructions
        fn = geometry._chain_function() if which == "chain" else dynamics._angle_function()
        return geometry.call_vectorised(fn, [np.asarray(a, float).reshape(1, -1)
                                             for a in args], params)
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
    unsafe_stops : list of dicts ``{t_start_s, t_end_s, families, worst, worst_family,
        worst_value, unit}``: stretches of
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



# ----------------------------------------------------------------- options
STOP_SYNCHRONIZATIONS = ("none", "time", "coordinated", "independent")
"""Valid ``VerifyOptions.stop_synchronization``; ``"independent"`` (the spelling of
``release.stop_mode``) is the same stop as ``"none"``."""


@dataclass(frozen=True)
class VerifyOptions:
    """Options of :func:`verify`, every field checked on construction
    (:class:`~crane_core.config.ConfigError` keyed ``verify.<field>``).

    Attributes
    ----------
    atol : float, [0, 0.1], default 1e-6.  A margin counts as violated below ``-atol``
        (m g or rad).
    rtol_limits : float, [0, 0.1], default 1e-9.  Relative slack on the drive limits
        (rounding only).
    substeps : int in [1, 1000] or None (default).  Interpolation sub-intervals per
        control cycle; default ``max(2, ceil(cycle / 2.5 ms))`` (4 at 100 Hz, 2 at 1 kHz).
    check_stops : bool, default True.  Replay the emergency stop from every sample.
    require_safe_stops : bool, default False.  An unsafe stop fails the verification.
    stop_points : int, [2, 10000], default 8.  Uniform evaluation points along each stop
        (phase ends are added).
    refine_points : int, [2, 10000], default 64.  Uniform points for the critical stops
        (margin within 0.02 m g, 0.5 deg or 1 cm of zero or of the worst stop),
        re-evaluated densely.
    stop_margins : ``"task"`` (default: the task's margins, the same check as the profile)
        or ``"raw"`` (physical limits only: no slip, contact, taut cable, side pull).
    stop_synchronization : ``"none"`` (default: each drive brakes on its own time-optimal
        ramp; ``"independent"`` is the same), ``"time"`` (both axes come to rest together)
        or ``"coordinated"`` (the path-synchronous controlled stop,
        :func:`laydown_opt.drive.stops.coordinated_stops`, with the independent stop as the
        reported fallback, ``info["stop_fallbacks"]``).
    tol_phi, tol_theta : rad, [0, 0.1], defaults 1e-4 and 1e-3.  Boundary tolerance on phi
        (start and end) and theta (start).
    tol_rate : m/s, m/s^2, [0, 0.1], default 1e-6.  Boundary tolerance on "at rest".
    tol_pos : m, [0, 0.1], default 1e-6.  Pre-positioning start/end state tolerance.
    """

    atol: float = 1e-6
    rtol_limits: float = 1e-9
    substeps: int | None = None
    check_stops: bool = True
    require_safe_stops: bool = False
    stop_points: int = 8
    refine_points: int = 64
    stop_margins: str = "task"
    stop_synchronization: str = "none"
    tol_phi: float = 1e-4
    tol_theta: float = 1e-3
    tol_rate: float = 1e-6
    tol_pos: float = 1e-6

    def __post_init__(self):
        k = "verify."
        s = object.__setattr__
        for name, unit in (("atol", "m g or rad"), ("rtol_limits", ""), ("tol_phi", "rad"),
                           ("tol_theta", "rad"), ("tol_rate", "m/s, m/s^2"),
                           ("tol_pos", "m")):
            s(self, name, in_range(k + name, getattr(self, name), 0.0, 0.1, unit,
                                   lo_open=False))
        if self.substeps is not None:
            s(self, "substeps", integer(k + "substeps", self.substeps, 1, 1000))
        boolean(k + "check_stops", self.check_stops)
        boolean(k + "require_safe_stops", self.require_safe_stops)
        s(self, "stop_points", integer(k + "stop_points", self.stop_points, 2, 10000))
        s(self, "refine_points", integer(k + "refine_points", self.refine_points, 2, 10000))
        choice(k + "stop_margins", self.stop_margins, ("task", "raw"))
        choice(k + "stop_synchronization", self.stop_synchronization, STOP_SYNCHRONIZATIONS)

    @classmethod
    def build(cls, options: "VerifyOptions | None" = None, **keywords) -> "VerifyOptions":
        """``options`` (default ``VerifyOptions()``) with ``keywords`` replacing fields; an
        unknown keyword is a :class:`~crane_core.config.ConfigError` naming the valid ones."""
        if options is None:
            options = cls()
        elif not isinstance(options, cls):
            raise ConfigError("verify.options", options, "must be a VerifyOptions")
        names = [f.name for f in fields(cls)]
        for key, value in keywords.items():
            if key not in names:
                raise ConfigError(f"verify.{key}", value,
                                  f"unknown option; valid: {', '.join(names)}")
        return replace(options, **keywords) if keywords else options

    def substeps_for(self, dt: float) -> int:
        """Interpolation sub-intervals per control cycle of ``dt`` s."""
        return int(self.substeps) if self.substeps else max(2, int(math.ceil(dt / 0.0025
                                                                             - 1e-9)))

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


# ----------------------------------------------------------------- the steps, in data-flow order
@dataclass
class StepResult:
    """What one step of :func:`verify` found: the checks it failed and why (in the order
    found), the worst margins it located, and the step's own results (``boundary``,
    ``stop_worst``, ``unsafe_stops``, ``preposition``, ``info``)."""

    failed: list = field(default_factory=list)
    messages: list = field(default_factory=list)
    worst: dict = field(default_factory=dict)
    boundary: dict = field(default_factory=dict)
    stop_worst: dict = field(default_factory=dict)
    unsafe_stops: list = field(default_factory=list)
    preposition: "Verification | None" = None
    info: dict = field(default_factory=dict)


def read_samples(profile) -> tuple[MotionSamples | None, str]:
    """Step 1: the commanded samples of ``profile``, or ``None`` and why they cannot be
    replayed (fewer than two samples, non-finite values, columns of unequal length)."""
    try:
        samples = MotionSamples.of(profile)
    except ValueError as e:
        return None, f"profile samples are malformed ({e})"
    if len(samples) < 2 or not samples.is_finite():
        return None, "profile has fewer than two samples or non-finite values"
    return samples, ""


def payload_carried(profile) -> bool:
    """A lay-down always carries the payload; a pre-positioning move only when the hook is
    attached (before that there is no payload to check, only drives and end states)."""
    return not (getattr(profile, "kind", "laydown") == "preposition"
                and not (getattr(profile, "attached", False)
                         or getattr(profile, "info", {}).get("attached", False)))


def check_drive_limits(samples: MotionSamples, limits, options: "VerifyOptions") -> StepResult:
    """Step 2: drive limits at the samples and their consistency as a motion (module doc,
    check 1).  ``worst`` holds one margin per drive quantity (fraction of the limit)."""
    motor, cons = _motor_checks(samples, limits, options.rtol_limits)
    res = StepResult(worst=motor)
    for k, w in motor.items():
        if w.value < 0:
            res.failed.append(k)
            lim_name = f"limits.{k.replace('_', '.max_', 1)}"
            res.messages.append(f"{k} exceeds {lim_name} by {-w.value:.3g} of the limit at "
                                f"t = {w.t:.3f} s")
    for k, (r, tt) in cons.items():
        if r > 0:
            res.failed.append(k)
            res.messages.append(f"samples are not a consistent motion ({k}: increment off by "
                                f"{r:.3g} beyond the jerk-limited bound at t = {tt:.3f} s)")
    return res


def densify(samples: MotionSamples, substeps: int) -> MotionSamples:
    """Step 3: the samples followed by ``substeps - 1`` points of the quintic Hermite inside
    every cycle (:meth:`MotionSamples.between`).  Not time-ordered: the samples come first,
    which fixes the point reported among equal margins."""
    inner = samples.between(substeps)
    return MotionSamples(*(np.concatenate([a, b]) for a, b in zip(samples.arrays(),
                                                                  inner.arrays())))


def check_forces(task: LaydownTask, points: MotionSamples, options: "VerifyOptions"
                 ) -> StepResult:
    """Step 4: phi, theta (eq. 8) and T, F_i, F_j (eqs. 11-13) at every point for every
    payload scenario; the worst margin of each of :data:`CHECKS` and the reach of the
    chain."""
    scen = task.payload.scenarios()
    ev = evaluate_motion(scen, task.crane.trolley_height, *points.arrays()[1:])
    reach = ev["reachable"]
    mg_scen = _margins(task, scen, ev, points.x, points.l)
    res = StepResult(worst=_family_worst(mg_scen, points.t, ev["phi"], options.atol))
    if not np.all(reach):
        i = int(np.flatnonzero(~reach)[0])
        res.failed.append("reachable")
        res.messages.append(f"the chain cannot reach the commanded trolley/hoist position "
                            f"at t = {points.t[i]:.3f} s (x = {points.x[i]:.4g} m, l = "
                            f"{points.l[i]:.4g} m): the payload would be dragged or lifted")
    for fam, w in res.worst.items():
        if fam == "reach":
            continue
        if w.value < -options.atol:
            res.failed.append(fam)
            sw = scen[w.scenario]
            sc = "" if len(scen) == 1 else (
                f" (payload scenario {w.scenario}: mu_static = {sw.mu_static:g}, "
                f"com_distance = {sw.com_distance:g} m)")
            res.messages.append(f"{fam} constraint violated: {w.describe()}{sc}")
    return res


def check_boundary(profile, samples: MotionSamples, task: LaydownTask, loaded: bool,
                   options: "VerifyOptions", start_state: dict | None = None) -> StepResult:
    """Step 5: the boundary states (module doc, check 4); with ``start_state`` (a
    continuation planned from a mid-motion state) the start must be that state instead of
    rest at ``(phi_start, theta_start)``."""
    H = task.crane.trolley_height
    ends = [a[[0, -1]] for a in samples.arrays()[1:]]
    ev01 = evaluate_motion(task.payload, H, *ends) if loaded else None
    boundary, bfail = _boundary(profile, task,
                                {k: ev01[k][0] for k in ("phi", "theta")} if loaded else {},
                                {k: ev01[k][1] for k in ("phi", "theta")} if loaded else {},
                                options.tol_phi, options.tol_theta, options.tol_rate,
                                options.tol_pos, start_state)
    res = StepResult(boundary=boundary)
    for name, e, tol in bfail:
        res.failed.append(f"boundary:{name}")
        res.messages.append(f"boundary state {name} off by {e:.3g} (tolerance {tol:g})")
    return res


def check_emergency_stops(task: LaydownTask, samples: MotionSamples, options: "VerifyOptions"
                          ) -> StepResult:
    """Step 6: the emergency stop from every sample (module doc, check 5): a coarse pass
    over every stop, a dense pass over the critical ones, the worst stop margin of each
    check and the stretches from which a stop is unsafe."""
    from laydown_opt.drive.stops import coordinated_stops, stop_moves

    scen = task.payload.scenarios()
    H = task.crane.trolley_height
    t = samples.t
    n = t.size
    dt = float(np.median(np.diff(t)))
    res = StepResult()
    info = res.info
    P = np.column_stack([samples.x, samples.l])
    V = np.column_stack([samples.x_dot, samples.l_dot])
    A = np.column_stack([samples.x_ddot, samples.l_ddot])
    sync = options.stop_synchronization
    if sync == "coordinated":
        batch = coordinated_stops(t, P, V, A, task.limits)
        info["stop_fallbacks"] = int(np.sum(~batch.coordinated))
    else:
        batch = stop_moves(P, V, A, task.limits,
                           synchronization="none" if sync == "independent" else sync)
    raw = options.stop_margins == "raw"
    fam_min, loc, n_pts = _stop_pass(task, scen, H, batch, max(2, options.stop_points), raw)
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
        fm2, loc2, n2 = _stop_pass(task, scen, H, batch.subset(idx), options.refine_points,
                                   raw)
        n_pts += n2
        for fam in CHECKS:
            fam_min[fam][idx] = np.minimum(fam_min[fam][idx], fm2[fam])
            if loc2[fam][0] < loc[fam][0]:
                v_, k_, ph_, si_ = loc2[fam]
                loc[fam] = (v_, int(idx[k_]), ph_, si_)
    for fam in CHECKS:
        v_, k_, ph_, si_ = loc[fam]
        res.stop_worst[fam] = WorstMargin(fam, float(v_), float(t[k_]), float(ph_),
                                          UNITS[fam], si_)
    per_sample = np.full(n, np.inf)
    for fam in CHECKS:
        per_sample = np.minimum(per_sample, fam_min[fam])
    bad = per_sample < -options.atol
    if np.any(bad):
        unsafe = res.unsafe_stops
        edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
        for a_, b_ in zip(edges[::2], edges[1::2]):
            fams = [f for f in CHECKS if np.any(fam_min[f][a_:b_] < -options.atol)]
            # the worst family of the stretch, by its margin in its own unit
            wf = min(fams, key=lambda f: float(fam_min[f][a_:b_].min()) / _REFINE_BAND[UNITS[f]])
            unsafe.append({"t_start_s": float(t[a_]), "t_end_s": float(t[b_ - 1]),
                           "families": fams, "worst": float(per_sample[a_:b_].min()),
                           "worst_family": wf, "worst_value": float(fam_min[wf][a_:b_].min()),
                           "unit": UNITS[wf]})
        txt = ", ".join(f"{u['t_start_s']:.2f}-{u['t_end_s']:.2f} s "
                        f"({'/'.join(u['families'])}; worst {u['worst_family']} margin "
                        f"{u['worst_value']:.4g} {u['unit']})" for u in unsafe[:5])
        more = "" if len(unsafe) <= 5 else f" and {len(unsafe) - 5} more"
        msg = f"an emergency stop would be unsafe from {txt}{more}"
        if options.require_safe_stops:
            res.failed.append("safe_stops")
            res.messages.append(msg)
        else:
            res.messages.append("warning: " + msg)
    info.update(n_stop_points=int(n_pts), n_stops_refined=int(idx.size),
                max_stop_duration_s=float(batch.duration.max()),
                stop_margins=options.stop_margins, stop_synchronization=sync)
    return res


def check_preposition(profile, samples: MotionSamples, task: LaydownTask,
                      options: "VerifyOptions", attach: bool) -> StepResult:
    """Step 7: an attached pre-positioning segment is verified with the same options and
    must end where the lay-down starts."""
    res = StepResult()
    pre = getattr(profile, "preposition", None)
    if pre is None:
        return res
    res.preposition = verify(pre, task, options=options, attach=attach)
    if not res.preposition.passed:
        res.failed.append("preposition")
        res.messages.append(f"pre-positioning segment: {res.preposition.message}")
    if not np.allclose([pre.x[-1], pre.l[-1]], [samples.x[0], samples.l[0]],
                       atol=options.tol_pos):
        res.failed.append("boundary:preposition_join")
        res.messages.append("the pre-positioning segment does not end at the lay-down's start")
    return res


def assemble(steps: list[StepResult], worst: dict, digest: str, task: LaydownTask,
             options: "VerifyOptions", info: dict) -> Verification:
    """Step 8: the :class:`Verification` of the steps' findings (failures in step order,
    then warnings; passed when no step failed)."""
    failed = [f for s in steps for f in s.failed]
    messages = [m for s in steps for m in s.messages]
    messages.sort(key=lambda s_: s_.startswith("warning"))
    merged: dict = {}
    for s in steps:
        merged.update(s.info)
    info = {**info, **merged}
    return Verification(
        passed=not failed, worst=worst,
        boundary={k: v for s in steps for k, v in s.boundary.items()},
        stop_worst={k: v for s in steps for k, v in s.stop_worst.items()},
        unsafe_stops=[u for s in steps for u in s.unsafe_stops], failed=failed,
        messages=messages, digest=digest, task_hash=task.task_hash(),
        require_safe_stops=options.require_safe_stops, info=info,
        preposition=next((s.preposition for s in steps if s.preposition is not None), None))


STEPS = (read_samples, check_drive_limits, densify, check_forces, check_boundary,
         check_emergency_stops, check_preposition, assemble)
"""The steps of :func:`verify`, in the order the data flows through them."""


# ----------------------------------------------------------------- the replay
def verify(profile, task: LaydownTask | None = None, *, options: VerifyOptions | None = None,
           attach: bool = True, start_state: dict | None = None, **keywords
           ) -> Verification:
    """Replay a motor profile through geometry and dynamics and check the task.

    Parameters
    ----------
    profile : MotorProfile (or any object with arrays ``t, x, x_dot, x_ddot, l, l_dot,
        l_ddot``, ``control_rate_hz``, ``kind`` and ``info``).
    task : LaydownTask.  Default ``profile.task``.
    options : VerifyOptions.  Default ``VerifyOptions()``.
    attach : bool.  Store the result as ``profile.verification``.
    start_state : dict or None.  For a continuation planned from a mid-motion state
        (``plan_laydown(..., from_state=...)``): keys ``x, l`` (m), optionally ``x_dot,
        l_dot`` (m/s), ``x_ddot, l_ddot`` (m/s^2), default 0.  The start boundary check then
        requires the first sample to be that state (``tol_pos``, ``tol_rate``) instead of
        rest at ``(phi_start, theta_start)``; every other check is unchanged.  (A property
        of the profile being checked, not an option: it is not a field of VerifyOptions.)
    **keywords : any field of :class:`VerifyOptions` (``atol``, ``rtol_limits``,
        ``substeps``, ``check_stops``, ``require_safe_stops``, ``stop_points``,
        ``refine_points``, ``stop_margins``, ``stop_synchronization``, ``tol_phi``,
        ``tol_theta``, ``tol_rate``, ``tol_pos``), replacing the value of ``options``.
        A bad value or an unknown name raises :class:`~crane_core.config.ConfigError`
        keyed ``verify.<field>``.

    Returns
    -------
    Verification (never raises for a failed check).  An attached pre-positioning segment is
    verified too (``result.preposition``); it must pass for ``result.passed``.

    The replay runs the steps of :data:`STEPS` in order: :func:`read_samples`,
    :func:`check_drive_limits`, :func:`densify`, :func:`check_forces`,
    :func:`check_boundary`, :func:`check_emergency_stops`, :func:`check_preposition`,
    :func:`assemble`.
    """
    opts = VerifyOptions.build(options, **keywords)
    t_start = time.perf_counter()
    task = task or profile.task
    digest = profile.digest() if hasattr(profile, "digest") else ""

    samples, why = read_samples(profile)
    if samples is None:
        res = Verification(False, {}, {}, {}, [], ["consistency"], [why], digest,
                           task.task_hash(), opts.require_safe_stops)
        if attach:
            profile.verification = res
        return res

    limits = check_drive_limits(samples, task.limits, opts)
    loaded = payload_carried(profile)
    dt = float(np.median(np.diff(samples.t)))
    m = opts.substeps_for(dt)
    steps = [limits]
    n_points = len(samples)
    worst: dict = {}
    if loaded:
        points = densify(samples, m)
        n_points = len(points)
        forces = check_forces(task, points, opts)
        steps.append(forces)
        worst.update(forces.worst)
    worst.update(limits.worst)
    steps.append(check_boundary(profile, samples, task, loaded, opts, start_state))
    info: dict = {"n_samples": len(samples), "n_points": int(n_points), "substeps": m,
                  "scenarios": len(task.payload.scenarios()),
                  "control_rate_hz": getattr(profile, "control_rate_hz", 1 / dt),
                  "payload_checked": loaded}
    if opts.check_stops and loaded:
        steps.append(check_emergency_stops(task, samples, opts))
    steps.append(check_preposition(profile, samples, task, opts, attach))
    res = assemble(steps, worst, digest, task, opts, info)
    res.info["elapsed_s"] = time.perf_counter() - t_start
    if attach:
        profile.verification = res
    log.info("verification %s in %.3f s (%d points, %d stop points)",
             "passed" if res.passed else "FAILED", res.info["elapsed_s"], res.info["n_points"],
             res.info.get("n_stop_points", 0))
    return res

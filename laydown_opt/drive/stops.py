"""Emergency stops from any state: exact time-optimal stops of the two drives (ruckig
kinematics, piecewise-constant jerk), batched over many states for the verifier.

This module imports nothing of the smoother, so that the verifier can use it."""


from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import ruckig

from laydown_opt.config import AxisLimits, Limits
from laydown_opt.motion import hermite_quintic  # its one owner; still importable from here

log = logging.getLogger(__name__)


AXES = ("x", "l")
"""Axis order everywhere: trolley position x, hoist cable length l."""


class SmoothingError(RuntimeError):
    """Ruckig could not produce a command (invalid plan or state outside the limits)."""


def _axis_limits(limits: Limits) -> tuple[AxisLimits, AxisLimits]:
    return limits.trolley, limits.hoist


def _set_limits(inp, limits: Limits, scale: float = 1.0):
    lt, lh = _axis_limits(limits)
    inp.max_velocity = [lt.max_velocity * scale, lh.max_velocity * scale]
    inp.max_acceleration = [lt.max_acceleration * scale, lh.max_acceleration * scale]
    inp.max_jerk = [lt.max_jerk, lh.max_jerk]



def _state_vector(state: dict) -> tuple[list, list, list]:
    try:
        p = [float(state["x"]), float(state["l"])]
    except KeyError as exc:
        raise ValueError(f"current_state needs key {exc.args[0]!r} (m); got keys "
                         f"{sorted(state)}") from None
    v = [float(state.get("x_dot", 0.0)), float(state.get("l_dot", 0.0))]
    a = [float(state.get("x_ddot", 0.0)), float(state.get("l_ddot", 0.0))]
    return p, v, a




# ----------------------------------------------------------------- emergency stops
@dataclass
class StopBatch:
    """Exact time-optimal stops of many states: piecewise-constant jerk per axis.

    Attributes (``n`` stops, 2 axes ordered trolley x, hoist l, ``K`` phases)
    ----------
    p0, v0, a0 : (n, 2) start states (m, m/s, m/s^2).
    durations : (n, 2, K) s, phase durations (ruckig's brake phases, then its 7 phases).
    jerk : (n, 2, K) m/s^3.
    """

    p0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    durations: np.ndarray
    jerk: np.ndarray
    _starts: tuple = field(default=None, repr=False)

    @property
    def axis_duration(self) -> np.ndarray:
        """(n, 2) s, time each axis needs to come to rest."""
        return self.durations.sum(axis=2)

    @property
    def duration(self) -> np.ndarray:
        """(n,) s, time until both axes are at rest."""
        return self.axis_duration.max(axis=1)

    def _phase_starts(self):
        if self._starts is None:
            d, j = self.durations, self.jerk
            K = d.shape[2]
            tb = np.concatenate([np.zeros(d.shape[:2] + (1,)), np.cumsum(d, axis=2)], axis=2)
            p = np.empty(d.shape[:2] + (K + 1,))
            v, a = np.empty_like(p), np.empty_like(p)
            p[..., 0], v[..., 0], a[..., 0] = self.p0, self.v0, self.a0
            for k in range(K):
                h, jk = d[..., k], j[..., k]
                p[..., k + 1] = p[..., k] + v[..., k] * h + a[..., k] * h**2 / 2 + jk * h**3 / 6
                v[..., k + 1] = v[..., k] + a[..., k] * h + jk * h**2 / 2
                a[..., k + 1] = a[..., k] + jk * h
            self._starts = (tb, p, v, a)
        return self._starts

    def state_at(self, tq: np.ndarray):
        """Exact (pos, vel, acc) at stop-relative times ``tq`` of shape (n, m) -> (n, 2, m) each.

        Times past an axis's stop hold its final (rest) state.
        """
        tb, p, v, a = self._phase_starts()
        tq = np.asarray(tq, float)
        n, m = tq.shape
        K = self.durations.shape[2]
        tq2 = np.broadcast_to(tq[:, None, :], (n, 2, m))
        # phase index: last phase start <= t (clipped to the final rest state)
        idx = np.sum(tq2[..., None] >= tb[:, :, None, 1:K + 1], axis=3)  # 0..K
        take = lambda arr: np.take_along_axis(arr, idx, axis=2)  # noqa: E731
        tk = take(tb)
        dtau = np.where(idx < K, tq2 - tk, 0.0)
        jk = np.where(idx < K, take(np.concatenate([self.jerk, np.zeros((n, 2, 1))], 2)), 0.0)
        pk, vk, ak = take(p), take(v), take(a)
        pos = pk + vk * dtau + ak * dtau**2 / 2 + jk * dtau**3 / 6
        vel = vk + ak * dtau + jk * dtau**2 / 2
        acc = ak + jk * dtau
        return pos, vel, acc

    def subset(self, idx) -> "StopBatch":
        """The stops ``idx`` (an index array) as a batch of their own."""
        return StopBatch(self.p0[idx], self.v0[idx], self.a0[idx], self.durations[idx],
                         self.jerk[idx])

    def breakpoints(self) -> np.ndarray:
        """(n, 2 K) phase-end times of both axes (where acceleration extremes sit)."""
        tb = self._phase_starts()[0][:, :, 1:]
        return tb.reshape(tb.shape[0], -1)


@dataclass
class StopMove:
    """One time-optimal emergency stop (see :func:`stop_trajectory`)."""

    batch: StopBatch

    @property
    def duration(self) -> float:
        return float(self.batch.duration[0])

    def state_at(self, t) -> dict[str, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, float))
        p, v, a = self.batch.state_at(t[None, :])
        return {"x": p[0, 0], "x_dot": v[0, 0], "x_ddot": a[0, 0],
                "l": p[0, 1], "l_dot": v[0, 1], "l_ddot": a[0, 1]}

    def sample(self, dt: float) -> dict[str, np.ndarray]:
        """Samples every ``dt`` s from 0 to the end (last sample at rest)."""
        n = int(math.ceil(self.duration / dt - 1e-9))
        t = np.minimum(np.arange(n + 1) * dt, self.duration)
        out = self.state_at(t)
        out["t"] = t
        return out


def stop_moves(p, v, a, limits: Limits, synchronization: str = "none") -> StopBatch:
    """Time-optimal stops of many states in one ruckig call.

    Parameters
    ----------
    p, v, a : (n, 2) arrays: trolley and hoist position (m), velocity (m/s), acceleration
        (m/s^2) at the moment of the stop.
    limits : Limits.  The drive ramps (velocity, acceleration, jerk limits).
    synchronization : ``"none"`` (default): each axis brakes independently and
        time-optimally to zero velocity and acceleration (ruckig velocity interface, one
        call with one degree of freedom per axis and sample), as drives do on an emergency
        stop.  ``"time"``: both axes of a stop come to rest at the same instant (one ruckig
        call per sample; the faster axis brakes more gently).
    """
    if synchronization not in ("none", "time"):
        raise ValueError(f"synchronization = {synchronization!r} is invalid: 'none' or 'time'")
    p, v, a = (np.atleast_2d(np.asarray(q, float)) for q in (p, v, a))
    n = p.shape[0]
    if n == 0:
        z = np.zeros((0, 2, 9))
        return StopBatch(p, v, a, z, z.copy())
    lt, lh = _axis_limits(limits)
    if synchronization == "time":
        d = np.empty((n, 2, 9))
        j = np.empty((n, 2, 9))
        otg = ruckig.Ruckig(2)
        inp = ruckig.InputParameter(2)
        inp.control_interface = ruckig.ControlInterface.Velocity
        inp.synchronization = ruckig.Synchronization.Time
        _set_limits(inp, limits)
        inp.target_velocity = [0.0, 0.0]
        inp.target_acceleration = [0.0, 0.0]
        traj = ruckig.Trajectory(2)
        for i in range(n):
            inp.current_position = p[i].tolist()
            inp.current_velocity = v[i].tolist()
            inp.current_acceleration = a[i].tolist()
            _stop_calc(otg, inp, traj)
            for ax, pr in enumerate(traj.profiles[0]):
                d[i, ax, :2], j[i, ax, :2] = pr.brake.t, pr.brake.j
                d[i, ax, 2:], j[i, ax, 2:] = pr.t, pr.j
        return StopBatch(p, v, a, d, j)
    dof = 2 * n
    otg = ruckig.Ruckig(dof)
    inp = ruckig.InputParameter(dof)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.synchronization = ruckig.Synchronization.No
    inp.current_position = p.ravel().tolist()
    inp.current_velocity = v.ravel().tolist()
    inp.current_acceleration = a.ravel().tolist()
    inp.target_velocity = [0.0] * dof
    inp.target_acceleration = [0.0] * dof
    inp.max_velocity = [lt.max_velocity, lh.max_velocity] * n
    inp.max_acceleration = [lt.max_acceleration, lh.max_acceleration] * n
    inp.max_jerk = [lt.max_jerk, lh.max_jerk] * n
    traj = ruckig.Trajectory(dof)
    _stop_calc(otg, inp, traj)
    profs = traj.profiles[0]
    d = np.zeros((dof, 9))
    j = np.zeros((dof, 9))
    d[:, 2:] = [pr.t for pr in profs]
    j[:, 2:] = [pr.j for pr in profs]
    # ruckig's brake pre-phases are non-zero only for states beyond the limits (reading them
    # costs as much as the whole calculation, so only where they can matter)
    vm = np.array([lt.max_velocity, lh.max_velocity])
    am = np.array([lt.max_acceleration, lh.max_acceleration])
    beyond = ((np.abs(v) > vm * (1 - 1e-9)) | (np.abs(a) > am * (1 - 1e-9))).ravel()
    for i in np.flatnonzero(beyond):
        b = profs[i].brake
        d[i, :2] = b.t
        j[i, :2] = b.j
    return StopBatch(p, v, a, d.reshape(n, 2, 9), j.reshape(n, 2, 9))


def _stop_calc(otg, inp, traj):
    try:
        res = otg.calculate(inp, traj)
    except (RuntimeError, ruckig.RuckigError) as exc:
        raise SmoothingError(f"ruckig rejected the emergency-stop states: {exc}") from exc
    if res not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise SmoothingError(f"ruckig could not compute the emergency stops: {res}")


def stop_trajectory(state: dict, limits: Limits, synchronization: str = "none") -> StopMove:
    """Time-optimal emergency stop from one trolley/hoist state.

    Parameters
    ----------
    state : dict with ``x, l`` (m) and ``x_dot, l_dot`` (m/s), ``x_ddot, l_ddot`` (m/s^2).
    limits : Limits.
    synchronization : ``"none"`` (independent drive ramps) or ``"time"`` (see
        :func:`stop_moves`).

    Returns
    -------
    StopMove : ``duration`` (s), ``state_at(t)`` (exact), ``sample(dt)``.
    """
    p, v, a = _state_vector(state)
    return StopMove(stop_moves(np.array([p]), np.array([v]), np.array([a]), limits,
                               synchronization=synchronization))


# ----------------------------------------------------------------- coordinated stops
@dataclass
class SampledStopBatch:
    """Stops given as states every control cycle ``h`` (ragged: stop ``i`` has samples
    ``offsets[i] .. offsets[i + 1] - 1``, the last at rest), interpolated between cycles by
    the quintic Hermite (the same interpolation the verifier uses for profiles).

    ``coordinated`` (n,) marks the stops that follow the planned path; the others are the
    independent per-drive ruckig stops (the fallback), sampled on the same cycle grid.
    """

    h: float
    offsets: np.ndarray
    P: np.ndarray
    V: np.ndarray
    A: np.ndarray
    coordinated: np.ndarray

    @property
    def n(self) -> int:
        return int(self.offsets.size - 1)

    @property
    def duration(self) -> np.ndarray:
        return (np.diff(self.offsets) - 1) * self.h

    def state_at(self, tq: np.ndarray):
        tq = np.asarray(tq, float)
        n, m = tq.shape
        cnt = np.diff(self.offsets)
        k = np.clip(np.floor(tq / self.h).astype(int), 0, np.maximum(cnt - 2, 0)[:, None])
        s = np.clip(tq / self.h - k, 0.0, 1.0)
        s = np.where(cnt[:, None] < 2, 0.0, s)
        i0 = self.offsets[:-1, None] + k
        i1 = np.minimum(i0 + 1, self.offsets[1:, None] - 1)
        out = []
        for ax in range(2):
            p, v, a = (q[:, ax] for q in (self.P, self.V, self.A))
            pos, vel, acc = hermite_quintic(np.full(i0.size, self.h), p[i0.ravel()],
                                            v[i0.ravel()], a[i0.ravel()], p[i1.ravel()],
                                            v[i1.ravel()], a[i1.ravel()], s.reshape(-1, 1))
            out.append((pos.reshape(n, m), vel.reshape(n, m), acc.reshape(n, m)))
        return tuple(np.stack([out[0][q], out[1][q]], axis=1) for q in range(3))

    def breakpoints(self) -> np.ndarray:
        """(n, 2) stop-relative times of each axis's largest |acceleration| sample."""
        bp = np.zeros((self.n, 2))
        for i in range(self.n):
            a, b = self.offsets[i], self.offsets[i + 1]
            bp[i] = np.argmax(np.abs(self.A[a:b]), axis=0) * self.h
        return bp

    def subset(self, idx) -> "SampledStopBatch":
        idx = np.asarray(idx, int)
        a, b = self.offsets[:-1][idx], self.offsets[1:][idx]
        rows = np.concatenate([np.arange(x, y) for x, y in zip(a, b)]) if idx.size else \
            np.zeros(0, int)
        off = np.concatenate([[0], np.cumsum(b - a)])
        return SampledStopBatch(self.h, off, self.P[rows], self.V[rows], self.A[rows],
                                self.coordinated[idx])


def _path_state(t, P, V, A, sigma):
    """The profile's (p, v, a) (n, 2) at profile times ``sigma`` (its own quintic Hermite);
    at rest at the end state beyond the last sample."""
    h = t[1] - t[0]
    N = t.size
    i = np.clip(np.floor((sigma - t[0]) / h).astype(int), 0, N - 2)
    s = np.clip((sigma - t[i]) / h, 0.0, 1.0)[:, None]
    out = []
    for ax in range(2):
        p, v, a = hermite_quintic(np.full(i.size, h), P[i, ax], V[i, ax], A[i, ax],
                                  P[i + 1, ax], V[i + 1, ax], A[i + 1, ax], s)
        out.append((p[:, 0], v[:, 0], a[:, 0]))
    return tuple(np.column_stack([out[0][q], out[1][q]]) for q in range(3))


def coordinated_stops(t, P, V, A, limits: Limits, *, max_duration: float | None = None,
                      rtol: float = 1e-9) -> SampledStopBatch:
    """The path-synchronous controlled stop from every sample of a profile.

    Both drives keep following the commanded path ``(x(s), l(s))`` while its time
    scaling ``r = ds/dt`` is brought from 1 to 0: the axis commands are ``p = p(s)``,
    ``v = p_s r``, ``a = p_ss r^2 + p_s r'`` (``p_s, p_ss`` the profile's own velocity and
    acceleration at ``s``), sampled every control cycle ``h`` of the profile.  Every cycle
    the path deceleration ``r'`` takes the most negative value, within ``J h`` of the last
    (``J = min_axis j_max / max|v|`` over the profile), for which both drives keep their
    velocity, acceleration and jerk limits (jerk as the acceleration change over one cycle,
    as the verifier measures the profile; ``a`` is affine in ``r'``, so this is an interval),
    ``r`` stays in ``[0, 1]`` and ``r`` can still reach 0 with ``r' = 0``
    (``r >= r'^2 / J``: the ramp back at half the allowed rate).  Every chosen sample is
    checked exactly against the limits.
    The stop therefore never leaves the planned path and never exceeds a drive limit.
    Where no step keeps the limits, or the stop takes longer than ``max_duration``
    (default 4 x the longest independent stop + 2 s), the independent per-drive ruckig stop
    (:func:`stop_moves`) is used instead (``coordinated`` False: the fallback, reported).

    Parameters
    ----------
    t : (N,) s, uniform sample times of the profile.  P, V, A : (N, 2) trolley/hoist states.
    limits : Limits.
    """
    t = np.asarray(t, float)
    P, V, A = (np.asarray(q, float) for q in (P, V, A))
    N = t.size
    h = float(t[1] - t[0])
    lt, lh = _axis_limits(limits)
    vm = np.array([lt.max_velocity, lh.max_velocity]) * (1 + rtol)
    am = np.array([lt.max_acceleration, lh.max_acceleration]) * (1 + rtol)
    jm = np.array([lt.max_jerk, lh.max_jerk]) * (1 + rtol)
    vmax_path = np.maximum(np.max(np.abs(V), axis=0), 1e-9)
    J = float(np.min(jm / vmax_path))
    ind = stop_moves(P, V, A, limits)
    if max_duration is None:
        max_duration = 4.0 * float(ind.duration.max(initial=0.0)) + 2.0
    kmax = int(math.ceil(max_duration / h))
    sigma = t.copy()
    r = np.ones(N)
    rd = np.zeros(N)
    a_prev = A.copy()
    active = np.arange(N)
    ok = np.ones(N, bool)
    steps = [(np.arange(N), P.copy(), V.copy(), A.copy())]
    for _ in range(kmax):
        if active.size == 0:
            break
        sg, rr, rdd, ap = sigma[active], r[active], rd[active], a_prev[active]
        # path time at the end of the cycle, predicted with r' held at its last value (the
        # bounds below are computed there; the exact end is set once r' is chosen)
        s_new = sg + h * rr + h * h * rdd / 2
        pp, pv, pa = _path_state(t, P, V, A, s_new)
        # with x the new r' (r' linear over the cycle), r_new = c + h x / 2, c = r + h rdd / 2,
        # so a = pa r_new^2 + pv x = pa c^2 + (pv + pa c h) x + pa h^2 x^2 / 4: affine in x up
        # to the last term, and up to the error of (pv, pa) read at the predicted path time
        # (|ds| <= J h^3 / 6).  The interval of x that keeps |a| <= a_max and
        # |a - a_prev| <= j_max h on both axes is shrunk by a bound of those errors, in tiers:
        # first generously (2 |pa| J h^2, which leaves room for the profile's own
        # interpolation), then by the remainder bound only, then not at (a drive exactly at a
        # limit leaves no room for a shrink, and the errors vanish as x -> rdd); each row
        # takes the first tier whose step passes the exact check of the sample.
        rg = np.clip(rr + h * rdd, 0.0, 1.0)
        c = rr + h * rdd / 2
        xm = (np.abs(rdd) + J * h)[:, None]
        # (the s error moves pa by the path's jerk, which the quintic Hermite between the
        # profile's samples lets reach about twice j_max: a factor 3 on that term)
        tight = (np.abs(pa) * h * h * xm**2 / 4
                 + 3.0 * (jm + np.abs(pa) * xm) * J * h**3 / 6)
        base = pa * c[:, None] ** 2
        pv_lin = pv + pa * (c * h)[:, None]

        def bounds(sl):
            lo_a = np.maximum(-am, ap - jm * h) + sl
            hi_a = np.minimum(am, ap + jm * h) - sl
            with np.errstate(divide="ignore", invalid="ignore"):
                q1, q2 = (lo_a - base) / pv_lin, (hi_a - base) / pv_lin
            small = np.abs(pv_lin) < 1e-12
            inside = (base >= lo_a) & (base <= hi_a)
            lo_ax = np.where(small, np.where(inside, -np.inf, np.inf), np.minimum(q1, q2))
            hi_ax = np.where(small, np.where(inside, np.inf, -np.inf), np.maximum(q1, q2))
            lo = np.maximum(lo_ax.max(axis=1), rdd - J * h)
            # r' can still return to 0 as r reaches 0, at half the rate it may change
            lo = np.maximum(lo, -np.sqrt(J * rg))
            hi = np.minimum(hi_ax.min(axis=1), rdd + J * h)
            hi = np.minimum(hi, 2.0 * (1.0 - rr) / h - rdd)           # r stays <= 1
            return lo, hi

        def step(sl):
            lo, hi = bounds(sl)
            feas = lo <= hi
            rd_new = np.where(feas, lo, np.clip(0.0, rdd - J * h, rdd + J * h))
            r_new = rr + h * (rdd + rd_new) / 2
            fin = r_new <= 0.0
            r_new = np.maximum(r_new, 0.0)
            # exact path time of the cycle: r' linear from rdd to rd_new, so s is the cubic
            # s + h r + h^2 (2 rdd + rd_new) / 6.  Samples of (p(s), p_s r, p_ss r^2 + p_s r')
            # are then a consistent motion (Euler's s + h r left an O(h^2) position error per
            # cycle, which the quintic Hermite between samples turned into acceleration
            # spikes of about 5x the commanded deceleration)
            s_new = sg + h * rr + h * h * (2 * rdd + rd_new) / 6
            rd_new = np.where(fin, 0.0, rd_new)
            pp, pv2, pa2 = _path_state(t, P, V, A, s_new)
            v_ax = pv2 * r_new[:, None]
            a_ax = pa2 * r_new[:, None] ** 2 + pv2 * rd_new[:, None]
            exact = ((np.abs(v_ax) <= vm) & (np.abs(a_ax) <= am)
                     & (np.abs(a_ax - ap) <= jm * h)).all(axis=1)
            return feas & exact, [rd_new, r_new, fin, s_new, pp, v_ax, a_ax]

        good, res = step(2.0 * np.abs(pa) * J * h * h + tight + 1e-12 * am)
        for sl in (tight + 1e-12 * am, 1e-12 * am):
            if good.all():
                break
            g2, r2 = step(sl)
            take = ~good & g2
            res = [np.where(take if q.ndim == 1 else take[:, None], q2, q)
                   for q, q2 in zip(res, r2)]
            good = good | g2
        rd_new, r_new, fin, s_new, pp, v_ax, a_ax = res
        ok[active[~good]] = False
        sigma[active] = s_new
        r[active], rd[active] = r_new, rd_new
        a_prev[active] = a_ax
        steps.append((active.copy(), pp, v_ax, a_ax))
        active = active[~fin & good]
    ok[active] = False  # not at rest within max_duration
    # assemble the ragged per-stop sample arrays (steps in time order)
    idx = np.concatenate([s[0] for s in steps])
    order = np.argsort(idx, kind="stable")
    Pc = np.concatenate([s[1] for s in steps])[order]
    Vc = np.concatenate([s[2] for s in steps])[order]
    Ac = np.concatenate([s[3] for s in steps])[order]
    cnt = np.bincount(idx, minlength=N)
    off = np.concatenate([[0], np.cumsum(cnt)])
    if np.all(ok):
        return SampledStopBatch(h, off, Pc, Vc, Ac, ok.copy())
    # the fallback: independent ruckig stops, sampled on the same cycle grid
    parts = []
    bad = np.flatnonzero(~ok)
    sub = ind.subset(bad)
    nk = np.ceil(sub.duration / h - 1e-9).astype(int) + 1
    tq = np.minimum(np.arange(int(nk.max()))[None, :] * h, sub.duration[:, None])
    fp, fv, fa = sub.state_at(tq)
    fb = {int(i): (fp[j, :, :nk[j]].T, fv[j, :, :nk[j]].T, fa[j, :, :nk[j]].T)
          for j, i in enumerate(bad)}
    for i in range(N):
        if ok[i]:
            a, b = off[i], off[i + 1]
            parts.append((Pc[a:b], Vc[a:b], Ac[a:b]))
        else:
            parts.append(fb[i])
    cnt2 = np.array([len(q[0]) for q in parts])
    off2 = np.concatenate([[0], np.cumsum(cnt2)])
    return SampledStopBatch(h, off2, np.concatenate([q[0] for q in parts]),
                            np.concatenate([q[1] for q in parts]),
                            np.concatenate([q[2] for q in parts]), ok.copy())


# ------------------------------------------------- the stop replay of a written profile
@dataclass(frozen=True)
class StopReplay:
    """Raw rigid-model margins (N) of the coordinated stop from every sample of a profile,
    the worst over every stop, every control cycle, half-way between cycles and every
    payload scenario: ``slip = mu_s F_j - |F_i|``, ``lift = F_j``, ``taut = T``.  No
    planning or verification margins are applied; a stop is safe where all three are > 0."""

    slip: float
    lift: float
    taut: float
    stops: int
    fallbacks: int

    @property
    def safe(self) -> bool:
        return self.slip >= 0.0 and self.lift > 0.0 and self.taut > 0.0


def replay_coordinated_stops(samples, task, every: int = 1) -> StopReplay:
    """Rebuild the coordinated stop from every sample of ``samples`` (a
    :class:`~laydown_opt.motion.MotionSamples`, or anything
    :meth:`MotionSamples.of` accepts, e.g. the columns of a ``motor_profile.csv``) and push
    it through the rigid model (eqs. 11-16) at every cycle and half-way between cycles.

    This is the brute-force replay an independent reviewer runs on a released CSV; the
    verifier's stop check (:func:`laydown_opt.verify.check_emergency_stops`) refines only
    the critical stops and applies the planning margins.  ``every = k`` replays the stops
    from every k-th sample only (the first sample always; for quick looks and tests).
    """
    from laydown_opt.model import dynamics
    from laydown_opt.motion import MotionSamples

    s = MotionSamples.of(samples)
    P = np.column_stack([s.x, s.l])
    V = np.column_stack([s.x_dot, s.l_dot])
    A = np.column_stack([s.x_ddot, s.l_ddot])
    b = coordinated_stops(s.t, P, V, A, task.limits)
    if every > 1:
        b = b.subset(np.arange(0, b.n, int(every)))
    tq = np.minimum((np.arange(int(np.max(np.diff(b.offsets)))) + 0.5)[None, :] * b.h,
                    b.duration[:, None])
    mid = [q.transpose(0, 2, 1).reshape(-1, 2) for q in b.state_at(tq)]
    slip = lift = taut = math.inf
    H = task.crane.trolley_height
    for sc in task.payload.scenarios():
        for p_, v_, a_ in ((b.P, b.V, b.A), mid):
            ev = dynamics.evaluate(sc, H, p_[:, 0], v_[:, 0], a_[:, 0],
                                   p_[:, 1], v_[:, 1], a_[:, 1])
            slip = min(slip, float(np.min(sc.mu_static * ev["F_j"] - np.abs(ev["F_i"]))))
            lift = min(lift, float(np.min(ev["F_j"])))
            taut = min(taut, float(np.min(ev["T"])))
    return StopReplay(slip, lift, taut, b.n, int(np.sum(~b.coordinated)))

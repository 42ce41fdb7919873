"""The planner's result object :class:`Plan` and its status enum.

A plan is a piecewise-constant-jerk motion of the trolley (x) and the hoist (l)
on a time grid ``t`` (N + 1 nodes, N intervals).  Between nodes the motion is an
exact cubic, so :meth:`Plan.state_at` evaluates it anywhere without
interpolation error; the node arrays (``x``, ``x_dot`` ...) are the optimiser's
values and the force arrays are evaluated from them by :mod:`.dynamics`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from laydown_opt.config import LaydownTask
from laydown_opt.motion import SAMPLE_COLUMNS, MotionSamples

__all__ = ["PlanStatus", "Plan", "PROFILE_COLUMNS", "cubic_state"]


class PlanStatus(enum.Enum):
    """Outcome of a planning run (``Plan.status``)."""

    CONVERGED = "converged"
    """Ipopt converged and the dense check between collocation points passed."""
    PRECHECK_INFEASIBLE = "precheck_infeasible"
    """The static envelope shows no motion can satisfy the constraints (no NLP solved)."""
    INFEASIBLE = "infeasible"
    """Ipopt found the NLP locally infeasible; ``Plan.message`` names the constraint."""
    MAX_ITER = "max_iter"
    """Iteration or time limit reached before convergence."""
    DENSE_CHECK_FAILED = "dense_check_failed"
    """Converged, but a constraint is violated between collocation points after all
    tightening rounds."""
    SOLVER_ERROR = "solver_error"
    """Ipopt stopped for a numerical reason (restoration failure, NaN)."""
    SMOOTHING_VIOLATES_LIMITS = "smoothing_violates_limits"
    """The plan converged but its smoothed motor profile did not verify."""


PROFILE_COLUMNS = [*SAMPLE_COLUMNS, "phi_deg", "theta_deg", "tension_N", "pivot_fi_N",
                   "pivot_fj_N", "slip_utilisation"]
"""Column names shared by ``plan.csv`` and ``motor_profile.csv`` (issue contract)."""


def cubic_state(t_nodes, pos, vel, acc, jerk, tq):
    """Exact state of a piecewise-constant-jerk axis at times ``tq``.

    ``pos, vel, acc`` at the N + 1 nodes, ``jerk`` on the N intervals.  Times beyond the
    last node hold the final state (the motion ends at rest).  Returns (pos, vel, acc, jerk).
    """
    t_nodes = np.asarray(t_nodes, float)
    tq = np.clip(np.asarray(tq, float), t_nodes[0], t_nodes[-1])
    k = np.clip(np.searchsorted(t_nodes, tq, side="right") - 1, 0, len(t_nodes) - 2)
    dt = tq - t_nodes[k]
    j = np.asarray(jerk, float)[k]
    a0, v0, p0 = np.asarray(acc)[k], np.asarray(vel)[k], np.asarray(pos)[k]
    return (p0 + v0 * dt + a0 * dt**2 / 2 + j * dt**3 / 6, v0 + a0 * dt + j * dt**2 / 2,
            a0 + j * dt, j)


@dataclass
class Plan:
    """Result of :func:`laydown_opt.plan_laydown`.

    Attributes
    ----------
    task : LaydownTask
    success : bool.  True only when the solve converged *and* the dense check passed.
    status : PlanStatus
    message : str.  Human-readable outcome; on failure it names the constraint family,
        how much it must be relaxed and where (phi).
    t : (N+1,) s.  Node times, ``t[0] = 0``, ``t[-1] = duration``.
    x, x_dot, x_ddot, l, l_dot, l_ddot : (N+1,) m, m/s, m/s^2.  Trolley position (from the
        pivot) and hoist cable length at the nodes.
    x_jerk, l_jerk : (N,) m/s^3.  Piecewise-constant jerk on each interval.
    phi, theta, phi_dot, theta_dot, phi_ddot : (N+1,) rad, rad/s, rad/s^2.
    T, F_i, F_j : (N+1,) N.  Cable tension and pivot reactions at the nodes (nominal payload).
    margins : dict family -> (N+1,) array (see :mod:`.constraints`).
    active : dict family -> (N+1,) bool.  Constraint within ``active_tol`` of its bound.
    duration : float, s.
    worst_margin : dict family -> (value, t_s, phi_rad) from the dense check (min over
        every scenario of a robust plan).
    iterations : int.  Ipopt iterations summed over the solve rounds.
    solve_time : float, s.  Wall time of the solve (NLP construction excluded).
    lower_bound : float, s.  Kinematic lower bound on the duration.
    info : dict.  Extra diagnostics (rounds, guesses tried, relaxation results;
        ``info["solver_stats"]``: per back-end solves, iterations, wall time in total, in
        the NLP function evaluations and in the solver itself).
    warm_used : bool.  The plan came from a warm re-solve (the previous plan's primal-dual
        point, a small initial barrier parameter).
    fallback_reason : str.  When a warm start was asked for but the plan was solved cold:
        why (a large change, the iteration cap, a failed warm solve); "" otherwise.
    """

    task: LaydownTask
    success: bool
    status: PlanStatus
    message: str
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x_dot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x_ddot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x_jerk: np.ndarray = field(default_factory=lambda: np.zeros(0))
    l: np.ndarray = field(default_factory=lambda: np.zeros(0))  # noqa: E741
    l_dot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    l_ddot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    l_jerk: np.ndarray = field(default_factory=lambda: np.zeros(0))
    phi: np.ndarray = field(default_factory=lambda: np.zeros(0))
    theta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    phi_dot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    theta_dot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    phi_ddot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    T: np.ndarray = field(default_factory=lambda: np.zeros(0))
    F_i: np.ndarray = field(default_factory=lambda: np.zeros(0))
    F_j: np.ndarray = field(default_factory=lambda: np.zeros(0))
    margins: dict = field(default_factory=dict)
    active: dict = field(default_factory=dict)
    duration: float = float("nan")
    worst_margin: dict = field(default_factory=dict)
    iterations: int = 0
    solve_time: float = 0.0
    lower_bound: float = float("nan")
    info: dict = field(default_factory=dict)
    warm_used: bool = False
    fallback_reason: str = ""

    # ------------------------------------------------------------------ access
    def __bool__(self) -> bool:  # pragma: no cover - convenience
        return self.success

    @property
    def has_trajectory(self) -> bool:
        return self.t.size > 1

    @property
    def samples(self) -> MotionSamples:
        """The motor states at the nodes as the one motion-sample type (between nodes the
        motion is the exact cubic of :meth:`state_at`)."""
        return MotionSamples(self.t, self.x, self.x_dot, self.x_ddot, self.l, self.l_dot,
                             self.l_ddot)

    def state_at(self, tq) -> dict[str, np.ndarray]:
        """Exact motor state at times ``tq`` (s): keys x, x_dot, x_ddot, x_jerk, l, ..."""
        if not self.has_trajectory:
            raise ValueError(f"plan has no trajectory (status {self.status.value})")
        out = {}
        for ax in ("x", "l"):
            p, v, a, j = cubic_state(self.t, getattr(self, ax), getattr(self, f"{ax}_dot"),
                                     getattr(self, f"{ax}_ddot"), getattr(self, f"{ax}_jerk"), tq)
            out.update({ax: p, f"{ax}_dot": v, f"{ax}_ddot": a, f"{ax}_jerk": j})
        return out

    def active_constraints(self) -> list[str]:
        """Families that are active somewhere on the plan (plus motor limits ``*_limit``)."""
        return [k for k, v in self.active.items() if np.any(v)]

    def to_dict(self) -> dict:
        """Plain arrays and scalars (no pickles)."""
        keys = ["t", "x", "x_dot", "x_ddot", "x_jerk", "l", "l_dot", "l_ddot", "l_jerk", "phi",
                "theta", "phi_dot", "theta_dot", "phi_ddot", "T", "F_i", "F_j"]
        d = {k: np.asarray(getattr(self, k)).copy() for k in keys}
        d.update(success=self.success, status=self.status.value, message=self.message,
                 duration=self.duration, lower_bound=self.lower_bound,
                 margins={k: v.copy() for k, v in self.margins.items()},
                 offsets=dict(self.info.get("offsets", {})), T_ref=self.info.get("T_ref"))
        return d

    def table(self) -> np.ndarray:
        """(N+1, 13) array in the order of :data:`PROFILE_COLUMNS`."""
        from laydown_opt.model.constraints import slip_utilisation

        su = slip_utilisation({"F_i": self.F_i, "F_j": self.F_j}, self.task.payload.mu_static)
        return np.column_stack([self.t, self.x, self.x_dot, self.x_ddot, self.l, self.l_dot,
                                self.l_ddot, np.degrees(self.phi), np.degrees(self.theta),
                                self.T, self.F_i, self.F_j, su])

    def to_csv(self, path: str | Path) -> Path:
        """Write ``plan.csv`` (optimiser grid, the motor-profile column names), atomically.

        This is the optimiser's output, not a motor profile: only
        :meth:`laydown_opt.drive.profile.MotorProfile.to_csv` writes drive commands.
        """
        from crane_core.io import atomic_write

        if not self.has_trajectory:
            raise ValueError(f"plan has no trajectory to write (status {self.status.value}: "
                             f"{self.message})")
        path = Path(path)
        with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
            fh.write(f"# laydown-opt plan (optimiser grid): status {self.status.value}\n")
            fh.write(f"# duration_s: {self.duration:.6f}\n")
            fh.write(f"# task_hash: {self.task.task_hash()}\n")
            fh.write(",".join(PROFILE_COLUMNS) + "\n")
            np.savetxt(fh, self.table(), delimiter=",", fmt="%.9g")
        return path

    def plot(self, path: str | Path | None = None):
        """Figure of motor states, angles and forces; saved atomically when ``path`` given."""
        from laydown_opt.figures.plan import plot_plan

        return plot_plan(self, path)

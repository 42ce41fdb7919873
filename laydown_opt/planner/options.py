"""Numerical options of the planner (:class:`SolverOptions`) and its constants."""


from __future__ import annotations

from crane_core.config import (ConfigError, boolean, choice, in_range, integer)

import logging
import math
from dataclasses import dataclass

log = logging.getLogger(__name__)


MOTOR_BACKOFF = 1e-6
"""Relative back-off of the motor bounds, covering Ipopt's equality tolerance."""

MU_STRATEGY = "adaptive"

REFINE_THRESHOLD = 0.02
"""Dense-check violation (m g, rad or fraction of a drive limit) above which the grid is
refined (N doubled) instead of the family being tightened."""

MAX_REFINED_INTERVALS = 400
"""Upper bound on N reached by refinement."""

ELASTIC_WEIGHT = 100.0
"""Weight of the family slacks (per m g or rad) in the diagnosis NLP, relative to sigma."""

PHI_OVERSHOOT = math.radians(0.25)
"""Allowed overshoot of phi above phi_end on interior points, rad (see module notes)."""


@dataclass(frozen=True)
class SolverOptions:
    """Numerical options of the lay-down NLP.

    Attributes
    ----------
    n_intervals : int, default 60.  Number of control intervals N.  More intervals give
        a slightly shorter, more accurate plan at higher cost; ``benchmarks/plan_quality.py``
        prints the duration against N = 400.
    degree : int, default 3.  Collocation points per interval at which the path
        constraints are imposed (the motion itself is exact, see module notes).
    scheme : ``"radau"`` (default, includes the interval end) or ``"legendre"``.
    tol : float, default 1e-7.  Ipopt ``tol``.
    acceptable_tol : float, default 1e-5.
    max_iter : int, default 400.  Ipopt iteration limit per solve.
    max_wall_time : float, s, default 120.  Wall-time limit per solve (Ipopt's
        ``max_wall_time``; for FATROP the cap of its guard, ``fatrop_guard``).  A
        last-resort guard only:
        ``max_iter`` is the primary one, so that a loaded machine gives the same result as an
        idle one (the former 5 s default made solves fail under CPU load).
    linear_solver : str, default ``"mumps"``.  ``"ma27"``/``"ma57"`` if an HSL library is
        installed: usually faster on large N.
    verbose : bool, default False.  Print Ipopt's log (silent otherwise).
    smooth_weight : float, default 1e-3.  Weight of the secondary jerk-energy regulariser of
        the ``"time"`` and ``"max_margin"`` objectives (mean squared scaled jerk, relative to
        the duration): it only makes the optimum unique.
    smooth_weight_user : float, default 1.0, in [0, 100].  The weight ``w`` of the
        ``"smooth"`` objective ``T_f + w * int (j_x/J_x)^2 + (j_l/J_l)^2 dt`` (seconds; the
        jerks scaled by their limits).  It buys lower jerk with at most
        ``w * (E_time - E_smooth) <= w * E_time <= 2 w T_time`` seconds, ``E`` the jerk
        integral (docs/planner.md, objectives; ``benchmarks/objective_smooth.py``).
    dense_per_interval : int, default 12.  Points per interval of the dense check.
    dense_tol : float, default 1e-6.  Violation tolerated by the dense check (m g or rad).
    max_dense_rounds : int, default 5.  Tightening rounds after a failed dense check (a
        round is a warm re-solve of a few iterations; running out of them restarts from
        the next starting point, which costs a cold solve).
    active_tol : float, default 1e-4.  A constraint is reported active within this margin
        (plus twice the back-off) of its bound.
    backoff : float, default 1e-3.  Small back-off of every path constraint inside the NLP
        (m g for force margins, rad for angles; relative for the side pull), so that the
        continuous motion between collocation points and the smoothed motor profile keep
        a strictly positive margin.  The reported margins are always the task's own.
    expand : bool, default False.  Expand the NLP to CasADi SX before solving: faster
        Ipopt iterations (about 40 % at N = 100) but a slower build (about 1.3 s at
        N = 100 against 0.12 s); see ``benchmarks/plan_speed.py``.
    angles : ``"eliminate"`` (default) or ``"variables"``.  Eliminate phi and theta with the
        closed-form stable-branch inverse kinematics, or keep them as NLP variables at
        every collocation point tied to (x, l) by the closure equations (8).  The first
        converges in far fewer iterations (``benchmarks/plan_speed.py``; docs/planner.md).
    solver : ``"fatrop"`` or ``"ipopt"``; default (None): ``"fatrop"`` for the stage
        transcription with eliminated angles, ``"ipopt"`` otherwise (the MX transcription
        and ``angles = "variables"`` are Ipopt only).  The NLP back-end of the
        stage-structured transcription.  FATROP (CasADi's structure-exploiting
        interior-point plugin) solves each iteration by a Riccati recursion; when it does
        not converge or its deadline (``fatrop_guard``) passes, the same problem is
        re-solved by Ipopt (reported in ``plan.info``).  FATROP became the default when the
        seeded random set of 50 tasks gave it 0 failures, 0 fallbacks and every duration
        within 3.4e-6 of Ipopt's at 2.5x Ipopt's speed (docs/planner.md, "Default
        back-end").
    compile : bool, default True.  Compile the per-stage functions with the system C
        compiler and cache them on disk (:mod:`laydown_opt.planner.compiled`); without a
        compiler the uncompiled functions are used (same values).
    stop_aware : bool, default False.  Keep the forces of the path-synchronous emergency
        stop from every constraint point safe (the ``stop`` family; docs/planner.md).
    transcription : ``"stages"`` (default) or ``"mx"``.  The stage-structured NLP on
        (compiled) per-stage functions, or the previous MX graph over mapped SX functions
        (Ipopt only; kept for comparison and for ``angles = "variables"``).
    fatrop_mu_init : float, default 1e-4.  FATROP's initial barrier parameter (cold).
        Measured at N = 100 (issue 12): the ingot took 114 iterations from 1e-3, 27 from
        1e-4 (same duration; 1e-2: 131, 1e-5: 33, 1e-1: no convergence in 400); random
        task 1 of ``random_tasks(seed=0)`` ran for over 5 min in FATROP's restoration phase
        from 1e-3 and converged in 31 iterations from 1e-4.
    fatrop_guard : float, default 3.0, in [0, 1000].  Deadline of a FATROP solve, which
        ``max_iter`` does not bound (it can loop inside one iteration): the solve runs in a
        forked child process with a CPU-time budget of ``fatrop_guard`` times the
        iteration limit times the CPU time per iteration measured on recent solves
        (:mod:`laydown_opt.planner.guard`; at least 2 s), and ``max_wall_time`` of wall
        time; a child past either is killed and the solve falls back to Ipopt from the
        same primal point (``plan.info["fallback"]``).  CPU time, not wall time, so that a
        loaded machine does not trigger it.  0 calls FATROP in-process, unguarded (also
        where ``os.fork`` is missing).
    warm_mu_init : float, default 1e-6.  Initial barrier parameter of a warm re-solve (the
        previous primal-dual point is the start; a re-solve that needs more than
        :data:`laydown_opt.planner.problem.WARM_ITER_FRACTION` of a cold solve's iterations
        falls back to cold).
    warm_race : bool, default True.  Race a warm re-solve against a cold solve: both run
        at once, each in a forked child process, the first to converge wins and the
        other is stopped, so that a warm re-solve costs the faster of the two (plus a
        fork and what two solves sharing the machine cost each other: 5-35 % measured
        by ``benchmarks/race.py`` on 2 vCPUs) and is as fast as the warm start allows when
        it helps (``plan.info["race"]``, ``Plan.fallback_reason``; docs/planner.md).  It
        costs a second core for the length of the race; where there is only one core
        (or no ``os.fork``) the warm re-solve runs alone, capped, and falls back to
        cold.
    ipopt_options : tuple of (name, value) pairs.  Extra Ipopt options passed through
        unchanged (a tuple so that the options stay hashable).
    fatrop_options : tuple of (name, value) pairs.  Extra FATROP options passed through
        unchanged, after the planner's own (docs/planner.md, FATROP).
    coarse_intervals : int, default 0 (off).  For N above 1.5 times this, solve a coarse
        problem first and start the fine one from it (mesh continuation).  Measured: with
        the filter bound ``theta_max_fact = 10`` the envelope guess converges in 22-28
        iterations at N = 100-200, so the coarse solve only adds time; keep it for
        problems where the fine solve struggles.
    """

    n_intervals: int = 60
    degree: int = 3
    scheme: str = "radau"
    tol: float = 1e-7
    acceptable_tol: float = 1e-5
    max_iter: int = 400
    max_wall_time: float = 120.0
    linear_solver: str = "mumps"
    verbose: bool = False
    smooth_weight: float = 1e-3
    smooth_weight_user: float = 1.0
    dense_per_interval: int = 12
    dense_tol: float = 1e-6
    max_dense_rounds: int = 5
    active_tol: float = 1e-4
    backoff: float = 1e-3
    expand: bool = False
    coarse_intervals: int = 0
    angles: str = "eliminate"
    ipopt_options: tuple = ()
    fatrop_options: tuple = ()
    solver: str | None = None
    transcription: str = "stages"
    compile: bool = True
    stop_aware: bool = False
    fatrop_mu_init: float = 1e-4
    fatrop_guard: float = 3.0
    warm_mu_init: float = 1e-6
    warm_race: bool = True

    def __post_init__(self):
        """Every field checked, with :class:`ConfigError` keyed ``solver.<field>``."""
        k = "solver."
        s = object.__setattr__
        s(self, "n_intervals", integer(k + "n_intervals", self.n_intervals, 4, 2000))
        s(self, "degree", integer(k + "degree", self.degree, 1, 9))
        choice(k + "scheme", self.scheme, ("radau", "legendre"))
        choice(k + "angles", self.angles, ("eliminate", "variables"))
        s(self, "tol", in_range(k + "tol", self.tol, 0.0, 1e-2))
        s(self, "acceptable_tol", in_range(k + "acceptable_tol", self.acceptable_tol, 0.0, 1.0))
        if self.acceptable_tol < self.tol:
            raise ConfigError(k + "acceptable_tol", self.acceptable_tol,
                              f"must be >= solver.tol = {self.tol:g}")
        s(self, "max_iter", integer(k + "max_iter", self.max_iter, 1, 100000))
        s(self, "max_wall_time", in_range(k + "max_wall_time", self.max_wall_time, 0.0, 86400.0,
                                          "s"))
        if not isinstance(self.linear_solver, str) or not self.linear_solver:
            raise ConfigError(k + "linear_solver", self.linear_solver,
                              "must be the name of an Ipopt linear solver (mumps, ma27, ...)")
        boolean(k + "verbose", self.verbose)
        boolean(k + "expand", self.expand)
        s(self, "smooth_weight", in_range(k + "smooth_weight", self.smooth_weight, 0.0, 1e6,
                                          lo_open=False))
        s(self, "smooth_weight_user", in_range(k + "smooth_weight_user",
                                               self.smooth_weight_user, 0.0, 100.0,
                                               lo_open=False))
        s(self, "dense_per_interval", integer(k + "dense_per_interval", self.dense_per_interval,
                                              2, 1000))
        s(self, "dense_tol", in_range(k + "dense_tol", self.dense_tol, 0.0, 0.1, lo_open=False))
        s(self, "max_dense_rounds", integer(k + "max_dense_rounds", self.max_dense_rounds, 0, 50))
        s(self, "active_tol", in_range(k + "active_tol", self.active_tol, 0.0, 0.5,
                                       lo_open=False))
        s(self, "backoff", in_range(k + "backoff", self.backoff, 0.0, 0.1, lo_open=False))
        s(self, "coarse_intervals", integer(k + "coarse_intervals", self.coarse_intervals, 0,
                                            2000))
        if self.solver is None:  # the default back-end of the chosen transcription
            s(self, "solver", "fatrop" if (self.transcription == "stages"
                                           and self.angles == "eliminate") else "ipopt")
        choice(k + "solver", self.solver, ("ipopt", "fatrop"))
        choice(k + "transcription", self.transcription, ("stages", "mx"))
        boolean(k + "compile", self.compile)
        boolean(k + "stop_aware", self.stop_aware)
        s(self, "fatrop_mu_init", in_range(k + "fatrop_mu_init", self.fatrop_mu_init, 0.0, 10.0))
        s(self, "fatrop_guard", in_range(k + "fatrop_guard", self.fatrop_guard, 0.0, 1000.0,
                                         lo_open=False))
        s(self, "warm_mu_init", in_range(k + "warm_mu_init", self.warm_mu_init, 0.0, 10.0))
        boolean(k + "warm_race", self.warm_race)
        if self.solver == "fatrop" and (self.angles == "variables"
                                        or self.transcription == "mx"):
            raise ConfigError(k + "solver", self.solver,
                              "fatrop needs solver.angles = 'eliminate' (the stage-structured "
                              "transcription)")
        for f in ("ipopt_options", "fatrop_options"):
            v = getattr(self, f)
            if not isinstance(v, tuple) or not all(
                    isinstance(o, tuple) and len(o) == 2 and isinstance(o[0], str) for o in v):
                raise ConfigError(k + f, v, "must be a tuple of (name, value) pairs")



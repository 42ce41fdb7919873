"""The main job in one call: plan, smooth, verify, export (what ``laydown-opt plan`` runs).

:func:`plan_and_export` plans the lay-down (:func:`laydown_opt.plan_laydown`), turns the
plan into verified drive commands (:func:`laydown_opt.release.make_verified_profile`:
ruckig smoothing, independent replay, tighten-and-re-plan rounds), and writes

* ``plan.csv``           the optimiser's grid (same column names as the motor profile),
* ``motor_profile.csv``  the verified drive commands at the control rate,
* ``report.md``          task, duration, lower bound, active constraints, worst margins,
* figures (PNG) and the lay-down animation (GIF).

Writing is transactional: every file is first written into a hidden staging directory
beside the output directory and moved into place only when all of them succeeded, so
an infeasible task, a failed verification or any error leaves no file behind (existing
files of an earlier run under the same names are replaced only on success; an error or
interrupt while the files are moved into place puts the earlier ones back).  The output
location, the control rate and the present drive state are checked before planning.
See docs/bad_inputs.md for every bad input and what it gives.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import math
import numbers
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from crane_core import __version__
from crane_core.io import write_transaction
from laydown_opt.config import LaydownTask

log = logging.getLogger(__name__)

__all__ = ["PipelineResult", "plan_and_export", "render_report"]


@dataclass
class PipelineResult:
    """Outcome of :func:`plan_and_export`.

    success : bool.  True only when the plan converged and its profile verified and every
        file was written.
    stage : str.  ``"plan"``, ``"verify"``, ``"execute"``, ``"write"`` or ``"done"``: where it
        stopped.
    message : str.  Why it failed, or a one-line summary.
    plan, profile : the Plan and the MotorProfile (None when not reached).
    files : dict name -> Path of the files written (empty on failure).
    timings : dict stage -> seconds.
    execution : ExecutionResult of the compliant-pivot check (or None).
    monte_carlo : MonteCarloResult (or None).
    """

    success: bool
    stage: str
    message: str
    plan: object = None
    profile: object = None
    files: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    execution: object = None
    monte_carlo: object = None


def _check_current_state(state: dict) -> None:
    """Finite numbers, and a positive cable length ``l``: else ConfigError naming the key."""
    from laydown_opt.config import ConfigError

    if not isinstance(state, dict) or not {"x", "l"} <= set(state):
        raise ConfigError("current_state", state, "must be a dict with at least x and l")
    for k, v in state.items():
        if k == "attached":  # a flag: the payload already hangs on the hook
            continue
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise ConfigError(f"current_state.{k}", v, "must be a finite number")
    if not state["l"] > 0:
        raise ConfigError("current_state.l", state["l"], "must be > 0 (m, a cable length)")


def _check_output_dir(out: Path) -> None:
    """Raise an OSError now when ``out`` cannot be a directory this process writes into.

    ``out`` must be a directory or not exist; its nearest existing ancestor must be a
    directory with write and search permission (the staging directory is made beside
    ``out``).  Nothing is created.
    """
    if out.exists() and not out.is_dir():
        raise FileExistsError(errno.EEXIST, "output path exists and is not a directory",
                              str(out))
    if out.exists():
        dirs = [out, out.parent]  # files go into out, the staging directory beside it
    else:
        anc = out.parent
        while not anc.exists() and anc != anc.parent:
            anc = anc.parent
        if not anc.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, "cannot create the output directory "
                                     "under a file that is not a directory", str(anc))
        dirs = [anc]
    for d in dirs:
        if not os.access(d, os.W_OK | os.X_OK):
            raise PermissionError(errno.EACCES, "output location is not writable", str(d))


def _progress(total: int, enabled: bool):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return contextlib.nullcontext(None)
    return tqdm(total=total, disable=not enabled, desc="laydown-opt", unit="step",
                bar_format="{desc}: {n}/{total} {postfix}", leave=False)


def plan_and_export(task: LaydownTask, out_dir: str | os.PathLike, *, options=None,
                    objective: str = "time", duration: float | None = None,
                    control_rate_hz: float | None = None, require_safe_stops: bool = False,
                    current_state: dict | None = None, figures: bool = True,
                    animate: bool = True, max_rounds: int = 3,
                    execution_check: bool = True, monte_carlo_draws: int = 0,
                    seed: int = 0, progress: bool = False) -> PipelineResult:
    """Plan, smooth, verify and write the lay-down of ``task`` into ``out_dir``.

    Parameters
    ----------
    task : LaydownTask
    out_dir : path.  Created if missing.
    options : SolverOptions, optional.
    objective, duration : as for :func:`laydown_opt.plan_laydown`.
    control_rate_hz : float, Hz.  Drive command rate (default ``task.output.control_rate_hz``).
    require_safe_stops : bool.  An unsafe emergency stop anywhere fails verification.
    current_state : dict, optional.  Present trolley/hoist state (``x, l`` and optionally
        their rates): a verified pre-positioning segment is prepended to the export.
    figures, animate : bool.  Write the figures and the GIF.
    max_rounds : int.  Smoothing/verification rounds including re-plans.
    execution_check : bool.  Also execute the verified profile on the compliant-pivot model
        (:func:`laydown_opt.execution.check.execute_profile`) and put slip and lift in the report.
    monte_carlo_draws, seed : int.  Monte Carlo draws over mu, mass, centre of mass and
        cable stiffness (:func:`laydown_opt.execution.check.monte_carlo`) reported as the risk of
        slip or lift; 0 skips it.
    progress : bool.  Show a progress line on stderr.

    Returns
    -------
    PipelineResult
        Never raises for an infeasible task or a failed verification (``success`` False,
        no file written); raises only for programming or I/O errors, after cleaning up:
        an ``out_dir`` that cannot be written (an OSError before any planning), or an
        error or interrupt while writing (earlier files of the same names are put back).
    """
    from laydown_opt.planner.options import SolverOptions
    from laydown_opt.planner.solve import plan_laydown
    from laydown_opt.release import make_verified_profile

    opts = options or SolverOptions()
    if control_rate_hz is not None:
        from laydown_opt.config import OutputOptions

        OutputOptions(control_rate_hz)  # the same range check as [output] control_rate_hz
    if current_state is not None:
        _check_current_state(current_state)
    out = Path(out_dir)
    _check_output_dir(out)  # fail before planning, not after minutes of it
    res = PipelineResult(False, "plan", "")
    with _progress(4, progress) as bar:
        def step(name):
            if bar is not None:
                bar.set_postfix_str(name)
                bar.update(1)

        t0 = time.perf_counter()
        plan = plan_laydown(task, opts, objective=objective, duration=duration)
        res.plan = plan
        res.timings["plan"] = time.perf_counter() - t0
        step("planned")
        if not plan.success:
            res.message = f"planning failed ({plan.status.value}): {plan.message}"
            return res

        res.stage = "verify"
        t0 = time.perf_counter()

        def replan(tightened: LaydownTask):
            return plan_laydown(tightened, opts, objective=objective, duration=duration)

        try:
            profile = make_verified_profile(plan, task, max_rounds=max_rounds, replan=replan,
                                            control_rate_hz=control_rate_hz,
                                            current_state=current_state,
                                            require_safe_stops=require_safe_stops)
        except RuntimeError as exc:  # no profile at all (smoothing failed in round 1)
            res.timings["verify"] = time.perf_counter() - t0
            res.message = f"verification failed: {exc}"
            return res
        res.profile = profile
        res.timings["verify"] = time.perf_counter() - t0
        step("verified")
        if not profile.verified:
            res.message = f"verification failed: {profile.message}"
            return res
        final_plan = profile.info.get("plan", plan) or plan
        extra = {}
        if execution_check or monte_carlo_draws:
            from laydown_opt.execution.check import execute_profile, monte_carlo

            t0 = time.perf_counter()
            try:
                if execution_check:
                    extra["execution"] = execute_profile(profile, task)
                if monte_carlo_draws:
                    extra["monte_carlo"] = monte_carlo(profile, task, n=int(monte_carlo_draws),
                                                       seed=seed)
            except (RuntimeError, ValueError) as exc:  # the check could not run: write nothing
                res.stage = "execute"
                res.timings["execution_check"] = time.perf_counter() - t0
                last = (str(exc).strip().splitlines() or [""])[-1]
                res.message = (f"the execution check could not run ({type(exc).__name__}: "
                               f"{last}); plan without it (execution_check=False, "
                               "--no-execution-check) to export the verified profile")
                return res
            res.timings["execution_check"] = time.perf_counter() - t0
        res.execution = extra.get("execution")
        res.monte_carlo = extra.get("monte_carlo")

        res.stage = "write"
        t0 = time.perf_counter()
        written: dict = {}

        def render(staging: Path) -> None:
            written["plan.csv"] = final_plan.to_csv(staging / "plan.csv")
            written["motor_profile.csv"] = profile.to_csv(staging / "motor_profile.csv")
            if figures:
                from laydown_opt.figures.save import save_plan_figures

                figs = save_plan_figures(final_plan, staging, profile=profile,
                                         verification=profile.verification, animate=animate)
                written.update({Path(p).name: Path(p) for p in figs.values()})
            step("figures")
            from laydown_opt.report import write_lift_plan  # report.md + report.html

            write_lift_plan(staging, task, final_plan, profile, execution=res.execution,
                            monte_carlo=res.monte_carlo, figures={n: staging / n for n in
                            written if n.endswith((".png", ".gif"))})

        # all files or none: the one transactional writer of the project (staging directory
        # beside out, earlier files restored on any failure or interrupt)
        # figures of an earlier run that this run does not write would no longer match
        # the CSVs beside them: dropped in the same atomic commit (only this tool's names)
        from laydown_opt.figures.series import FIGURE_FILES

        paths = write_transaction(out, render, drop=FIGURE_FILES.values())
        res.files = {p.name: p for p in paths}
        res.timings["write"] = time.perf_counter() - t0
        step("written")
    res.success, res.stage = True, "done"
    v = profile.verification
    res.message = (f"verified lay-down in {profile.duration:.2f} s (plan "
                   f"{final_plan.duration:.2f} s, lower bound {final_plan.lower_bound:.2f} s); "
                   f"{v.message}")
    return res


def _fmt_margin(name: str, value: float) -> str:
    if name in ("side_pull", "stable"):
        return f"{math.degrees(value):.3f} deg"
    if name in ("slip", "pivot", "tension"):
        return f"{value:.4f} m g"
    return f"{value:.4g}"


def render_report(task: LaydownTask, plan, profile, figure_names: list[str],
                  execution=None, monte_carlo=None) -> str:
    """Markdown report of a verified lay-down: task, duration, bounds, margins, figures."""
    p, c, lim, m, ld = task.payload, task.crane, task.limits, task.margins, task.laydown
    v = profile.verification
    lines = [f"# Lay-down plan: {task.name}", "",
             f"laydown-opt {__version__}; task hash `{task.task_hash()}`.", "",
             "## Task", "",
             "| quantity | value |", "|---|---|",
             f"| payload mass | {p.mass:g} kg |", f"| length O-P | {p.length:g} m |",
             f"| centre of mass from O | {p.com_distance:g} m |",
             f"| inertia about O | {p.inertia_about_pivot:.6g} kg m^2 |",
             f"| mu_static | {p.mu_static_range or p.mu_static} |",
             f"| trolley height H | {c.trolley_height:g} m |",
             f"| side pull limit | {math.degrees(lim.side_pull):g} deg |",
             f"| trolley v/a/j max | {lim.trolley.max_velocity:g} m/s, "
             f"{lim.trolley.max_acceleration:g} m/s^2, {lim.trolley.max_jerk:g} m/s^3 |",
             f"| hoist v/a/j max | {lim.hoist.max_velocity:g} m/s, "
             f"{lim.hoist.max_acceleration:g} m/s^2, {lim.hoist.max_jerk:g} m/s^3 |",
             f"| margins | friction utilisation {m.friction_utilisation:g}, F_j >= "
             f"{m.min_pivot_force_fraction:g} m g, T >= {m.min_tension_fraction:g} m g |",
             f"| phi | {math.degrees(ld.phi_start):g} -> {math.degrees(ld.phi_end):g} deg |",
             "", "## Result", "",
             "| quantity | value |", "|---|---|",
             f"| plan duration | {plan.duration:.3f} s |",
             f"| exported profile duration | {profile.duration:.3f} s "
             f"({100 * (profile.duration / plan.duration - 1):+.2f} %) |",
             f"| kinematic lower bound | {plan.lower_bound:.3f} s |",
             f"| control rate | {profile.control_rate_hz:g} Hz |",
             f"| planner | {plan.status.value}: {plan.message} |",
             f"| active constraints | {', '.join(plan.active_constraints()) or 'none'} |",
             f"| verification | {'passed' if v.passed else 'FAILED'} |", ""]
    lines += ["## Worst margins of the exported profile (independent replay)", ""]
    if hasattr(v, "report"):
        lines += [v.report(), ""]
    lines += ["## Planner dense check (worst margin, time, phi)", "",
              "| constraint | margin | t (s) | phi (deg) |", "|---|---|---|---|"]
    for k, (val, t, ph) in plan.worst_margin.items():
        lines.append(f"| {k} | {_fmt_margin(k, val)} | {t:.2f} | {math.degrees(ph):.1f} |")
    if execution is not None:
        lines += ["", "## Execution on a compliant pivot (laydown_opt.execution)", "",
                  "The profile driven through a free rigid payload with compliant ground "
                  "contact and bristle friction at O and a stiff, damped, tension-only "
                  "rope:", "", "```", execution.summary(), "```"]
    if monte_carlo is not None:
        lines += ["", "## Monte Carlo risk", "", monte_carlo.summary()]
    if figure_names:
        lines += ["", "## Figures", ""]
        for n in sorted(figure_names):
            lines.append(f"![{n}]({n})")
    return "\n".join(lines) + "\n"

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
import enum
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

__all__ = ["PipelineResult", "PipelineStage", "plan_and_export", "render_report",
           "render_rejection", "REJECTED_DIR"]

REJECTED_DIR = "rejected"
"""Sub-directory of the output directory that receives the report of a refused run
(``DIR/rejected/report.md``): never a releasable file name."""


class PipelineStage(enum.StrEnum):
    """Where :func:`plan_and_export` stopped (compares equal to its value)."""

    PLAN = "plan"
    VERIFY = "verify"
    EXECUTE = "execute"
    RELEASE = "release"
    """The rigid replay passed but the release gate refused the profile."""
    WRITE = "write"
    DONE = "done"


@dataclass
class PipelineResult:
    """Outcome of :func:`plan_and_export`.

    success : bool.  True only when the plan converged, its profile passed every check of
        the release gate (or was released by an explicit override) and every file was
        written.
    stage : PipelineStage (a ``str`` enum: ``"plan"``, ``"verify"``, ``"execute"``,
        ``"release"``, ``"write"`` or ``"done"``): where it stopped.
    message : str.  Why it failed, or a one-line summary.
    plan, profile : the Plan and the MotorProfile (None when not reached).
    files : dict name -> Path of the files written (empty on failure).
    timings : dict stage -> seconds.
    execution : ExecutionResult of the compliant-pivot check (or None).
    monte_carlo : MonteCarloResult (or None).
    release : ReleaseDecision of the gate (or None when the replay failed first).
    rejected_report : Path of ``DIR/rejected/report.md`` of a refused run (or None).
    """

    success: bool
    stage: PipelineStage
    message: str
    plan: object = None
    profile: object = None
    files: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    execution: object = None
    monte_carlo: object = None
    release: object = None
    rejected_report: Path | None = None

    @property
    def final_plan(self):
        """The plan the exported profile was smoothed from (after a re-plan, the re-plan)."""
        prof = self.profile
        return prof.plan if prof is not None and prof.plan is not None else self.plan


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
                    control_rate_hz: float | None = None, require_safe_stops: bool | None = None,
                    current_state: dict | None = None, figures: bool = True,
                    animate: bool = True, max_rounds: int = 3,
                    execution_check: bool = True, monte_carlo_draws: int | None = None,
                    seed: int = 0, progress: bool = False, release_override: str | None = None,
                    executor=None) -> PipelineResult:
    """Plan, smooth, verify and write the lay-down of ``task`` into ``out_dir``.

    Parameters
    ----------
    task : LaydownTask
    out_dir : path.  Created if missing.
    options : SolverOptions, optional.
    objective, duration : as for :func:`laydown_opt.plan_laydown`.
    control_rate_hz : float, Hz.  Drive command rate (default ``task.output.control_rate_hz``).
    require_safe_stops : bool.  An unsafe emergency stop from any sample fails the gate
        (default ``task.release.require_safe_stops``, true unless the task opts out); a
        failed stop check re-plans the same task stop-aware (``SolverOptions(stop_aware=
        True)``) before any margin is tightened.
    current_state : dict, optional.  Present trolley/hoist state (``x, l`` and optionally
        their rates): a verified pre-positioning segment is prepended to the export.
    figures, animate : bool.  Write the figures and the GIF.
    max_rounds : int.  Plan/check rounds including re-plans (default
        ``task.release.max_rounds``).
    execution_check : bool.  Run the release gate's compliant-pivot checks (nominal and
        stress cases, :mod:`laydown_opt.release`).  False skips them: the profile is then
        released only as an override recorded in the CSV metadata, never as "passed".
    monte_carlo_draws, seed : int.  Monte Carlo draws over the task's stated ranges (default
        ``task.release.monte_carlo_draws``); 0 skips the risk criterion (an override).
    progress : bool.  Show a progress line on stderr.
    release_override : str.  A reason: release a profile the gate rejected (its rigid
        replay must pass); recorded in the CSV metadata and the report.
    executor : concurrent.futures.Executor for the Monte Carlo draws (default serial).

    Returns
    -------
    PipelineResult
        Never raises for an infeasible task, a failed verification or a refused release
        (``success`` False, no ``motor_profile.csv``; a refusal writes only
        ``DIR/rejected/report.md``, starting with the verdict); raises only for
        programming or I/O errors, after cleaning up:
        an ``out_dir`` that cannot be written (an OSError before any planning), or an
        error or interrupt while writing (earlier files of the same names are put back).
    """
    import dataclasses

    from laydown_opt.planner.options import SolverOptions
    from laydown_opt.planner.solve import plan_laydown
    from laydown_opt.release import make_released_profile

    opts = options or SolverOptions()
    if control_rate_hz is not None:
        from laydown_opt.config import OutputOptions

        OutputOptions(control_rate_hz)  # the same range check as [output] control_rate_hz
    if current_state is not None:
        _check_current_state(current_state)
    if release_override is not None and not str(release_override).strip():
        from laydown_opt.config import ConfigError

        raise ConfigError("release_override", release_override, "must be a non-empty reason")
    # safe stops (the default, [release] require_safe_stops): the planner's stop-aware
    # family is a continuation, added only in the round after a failed stop check (it makes
    # the NLP several times slower and most plans stop safely without it; docs/execution.md)
    stops_req = (task.release.require_safe_stops if require_safe_stops is None
                 else bool(require_safe_stops))
    opts_stop = dataclasses.replace(opts, stop_aware=True) if stops_req else None
    out = Path(out_dir)
    _check_output_dir(out)  # fail before planning, not after minutes of it
    res = PipelineResult(False, PipelineStage.PLAN, "")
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

        res.stage = PipelineStage.VERIFY
        t0 = time.perf_counter()

        def replan(tightened: LaydownTask):
            return plan_laydown(tightened, opts, objective=objective, duration=duration)

        def replan_stop_aware(tightened: LaydownTask):
            return plan_laydown(tightened, opts_stop, objective=objective, duration=duration)

        try:
            profile = make_released_profile(
                plan, task, replan=replan, control_rate_hz=control_rate_hz,
                current_state=current_state, require_safe_stops=stops_req,
                execution_check=execution_check, monte_carlo_draws=monte_carlo_draws,
                seed=seed, executor=executor, override=release_override,
                max_rounds=max_rounds, stop_aware=opts.stop_aware,
                replan_stop_aware=replan_stop_aware if opts_stop is not None else None)
        except RuntimeError as exc:  # no profile at all (smoothing failed in round 1)
            res.timings["verify"] = time.perf_counter() - t0
            res.message = f"verification failed: {exc}"
            return res
        except ValueError as exc:  # the compliant check could not be set up: write nothing
            res.stage = PipelineStage.EXECUTE
            res.timings["verify"] = time.perf_counter() - t0
            last = (str(exc).strip().splitlines() or [""])[-1]
            res.message = (f"the execution check could not run ({type(exc).__name__}: "
                           f"{last}); nothing released")
            return res
        res.profile = profile
        res.timings["verify"] = time.perf_counter() - t0
        step("verified")
        dec = profile.release
        res.release = dec
        if dec is not None:
            res.execution = dec.executions.get("compliant_nominal")
            res.monte_carlo = dec.monte_carlo
        if not profile.verified:
            res.message = f"verification failed: {profile.message}"
            return res
        final_plan = res.final_plan  # the plan this profile was smoothed from
        if dec is not None and not dec.releasable:
            res.stage = PipelineStage.RELEASE
            res.message = f"not released: {dec.message}"
            res.message += f" (after {dec.rounds} round(s))"
            try:
                res.rejected_report = _write_rejection(out, task, final_plan, profile)
            except OSError as exc:  # the refusal stands; the report could not be written
                log.error("could not write the rejection report: %s", exc)
            return res

        # crane and ground checks (capacity, ground bearing, touch-down, travel, drum) on
        # the released samples: a failed one refuses the release like any gate check
        from laydown_opt.liftplan import lift_checks

        profile.lift_checks = lift_checks(profile, task)
        failed_lift = [c for c in profile.lift_checks if c.status == "failed"]
        if failed_lift and not release_override:
            res.stage = PipelineStage.RELEASE
            res.message = "not released: " + "; ".join(
                f"{c.name} failed: {c.detail or c.title} (margin {c.margin:.4g} {c.unit})"
                for c in failed_lift)
            try:
                res.rejected_report = _write_rejection(out, task, final_plan, profile,
                                                       extra=res.message)
            except OSError as exc:
                log.error("could not write the rejection report: %s", exc)
            return res

        res.stage = PipelineStage.WRITE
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

            overridden = dec is not None and not dec.success
            write_lift_plan(staging, task, final_plan, profile, execution=res.execution,
                            monte_carlo=res.monte_carlo, checks=profile.lift_checks,
                            figures={n: staging / n for n in written
                                     if n.endswith((".png", ".gif"))},
                            released=True,
                            reason=(f"released by override: {dec.override}" if overridden
                                    else None),
                            monte_carlo_max_risk=task.release.max_risk,
                            monte_carlo_confidence=task.release.risk_confidence)

        # all files or none: the one transactional writer of the project (staging directory
        # beside out, earlier files restored on any failure or interrupt)
        # figures of an earlier run that this run does not write would no longer match
        # the CSVs beside them: dropped in the same atomic commit (only this tool's names)
        from laydown_opt.figures.series import FIGURE_FILES

        paths = write_transaction(out, render, drop=FIGURE_FILES.values())
        res.files = {p.name: p for p in paths}
        # and so would an earlier refusal's report
        with contextlib.suppress(OSError):
            (out / REJECTED_DIR / "report.md").unlink()
            (out / REJECTED_DIR).rmdir()
        res.timings["write"] = time.perf_counter() - t0
        step("written")
    res.success, res.stage = True, PipelineStage.DONE
    v = profile.verification
    verdict = ("released" if dec is None or dec.success
               else f"RELEASED BY OVERRIDE ({dec.override})")
    res.message = (f"{verdict}: verified lay-down in {profile.duration:.2f} s (plan "
                   f"{final_plan.duration:.2f} s, lower bound {final_plan.lower_bound:.2f} s); "
                   f"{v.message}")
    return res


def _write_rejection(out: Path, task: LaydownTask, plan, profile, extra: str = "") -> Path:
    """``out/rejected/report.md`` (all or nothing); never a releasable file name.
    ``extra``: a verdict line that comes first (a failed crane or ground check)."""
    if profile.release is not None:
        text = render_rejection(task, plan, profile)
    else:
        text = "# NOT RELEASED: no motor_profile.csv was written\n"
    if extra:  # the crane/ground verdict right under the heading
        head, _, rest = text.partition("\n")
        text = f"{head}\n\n**Verdict: rejected.** {extra}\n{rest}"
    write_transaction(out / REJECTED_DIR,
                      lambda st: (st / "report.md").write_text(text, encoding="utf-8"))
    return out / REJECTED_DIR / "report.md"


def render_rejection(task: LaydownTask, plan, profile) -> str:
    """Markdown report of a refused release: the verdict first, then every check."""
    dec = profile.release
    first = dec.failed[0] if dec.failed else None
    head = "# NOT RELEASED: no motor_profile.csv was written"
    lines = [head, ""]
    if first is not None:
        how = "" if not math.isfinite(first.value) else (
            f" {first.value:.4g} {first.unit} against the limit {first.limit:.4g}")
        lines += [f"**Verdict: rejected.** Failing check: `{first.name}`"
                  + (f" at {first.where}" if first.where else "") + f";{how}.", ""]
        if first.cause:
            lines += [f"Likely cause: {first.cause}.", ""]
        lines += [f"Detail: {first.detail}", ""]
    else:
        lines += [f"**Verdict: rejected.** {dec.message}", ""]
    lines += [f"Task `{task.name}` (hash `{task.task_hash()}`), laydown-opt {__version__}; "
              f"{dec.rounds} round(s) of planning and checking.", "",
              "## Checks of the last candidate", ""] + dec.report_lines()
    lines += ["", "## Rounds", "", "| round | plan duration s | failed | margins |",
              "|---|---|---|---|"]
    for h in profile.history:
        mg = h.get("planning_margins", {})
        mtxt = ", ".join(f"{k} {v:g}" for k, v in mg.items())
        lines.append(f"| {h['round']} | {h['plan_duration_s']:.2f} | "
                     f"{', '.join(h['failed']) or '-'} | {mtxt} |")
    lines += ["", "## What was checked", "", _checked_text(task)]
    if dec.monte_carlo is not None:
        lines += ["", "## Monte Carlo", "", dec.monte_carlo.summary(task.release.risk_confidence)]
        if dec.monte_carlo.count("static"):
            lines += ["", _robust_mu_advice(task, dec.monte_carlo)]
    lines += ["", "## Remedies", "",
              "- plan with a robust friction range `mu_static = [low, high]` when the failures "
              "are static-friction failures;",
              "- lower `[margins] tension_rate_delta` (gentler tension changes) or the drive "
              "jerk limits when the compliant check fails on slack or slip near the start;",
              "- give the real rope (`[crane] rope_ea, rope_falls, rope_extra, "
              "rope_damping_ratio`) when it is stiffer than the sized default;",
              "- `--release-override REASON` releases the profile anyway (recorded in the "
              "CSV metadata); only a responsible engineer should do that.", ""]
    if plan is not None and hasattr(plan, "duration"):
        lines += [f"Last plan: {plan.duration:.2f} s ({plan.status.value})."]
    return "\n".join(lines) + "\n"


def _robust_mu_advice(task: LaydownTask, mc) -> str:
    mu = mc.lowest_failing_mu("static")
    hi = task.payload.mu_static_range[1] if task.payload.mu_static_range else \
        task.payload.mu_static
    return (f"Static-friction failures: the plan does not hold at mu_static down to {mu:.3g}. "
            f"If the ground can be that slippery, plan robustly with "
            f"`mu_static = [{0.95 * mu:.2g}, {hi:g}]` (every constraint at both ends).")


def _checked_text(task: LaydownTask) -> str:
    from laydown_opt.execution.params import ExecutionParams

    rel = task.release
    rp = ExecutionParams().resolved(task)
    return (f"Compliant-pivot execution (free rigid payload, compliant ground with bristle "
            f"friction, elastic tension-only rope): rope EA {rp['cable_ea'] / 1e6:.3g} MN "
            f"(single-fall equivalent of {rp['rope_falls']} fall(s)), extra rope "
            f"{rp['rope_extra'] * rp['rope_falls']:g} m, rope damping ratio "
            f"{rp['cable_damping_ratio']:g}; ground stiffness {rp['ground_stiffness'] / 1e6:.3g}"
            f" MN/m, mu_s {rp['mu_static']:g}, mu_k {rp['mu_kinetic']:g}.  Stress cases: rope "
            f"damping {rel.stress_damping_ratio:g}, EA x{rel.stress_ea_factor:g}, "
            f"+{rel.stress_rope_extra:g} m of rope.  Limits: slip < {1e3 * rel.slip_limit:g} mm, "
            f"lift <= {1e3 * rel.lift_limit:g} mm, tension > {rel.min_tension_fraction:g} m g; "
            f"Monte Carlo upper bound <= {100 * rel.max_risk:g} % at "
            f"{100 * rel.risk_confidence:g} %.  Model limits: planar, rigid drives, single "
            "contact point, rigid payload (docs/execution.md).")


def _fmt_margin(name: str, value: float) -> str:
    if name in ("side_pull", "stable"):
        return f"{math.degrees(value):.3f} deg"
    if name in ("slip", "pivot", "tension"):
        return f"{value:.4f} m g"
    from laydown_opt.model.constraints import MARGIN_UNITS  # crane limits: m, m/s

    unit = MARGIN_UNITS.get(name)
    return f"{value:.4g} {unit}" if unit else f"{value:.4g}"


def render_report(task: LaydownTask, plan, profile, figure_names: list[str],
                  execution=None, monte_carlo=None) -> str:
    """Markdown report of a verified lay-down: task, duration, bounds, margins, figures."""
    p, c, lim, m, ld = task.payload, task.crane, task.limits, task.margins, task.laydown
    v = profile.verification
    dec = getattr(profile, "release", None)
    lines = []
    if dec is not None:
        if dec.success:
            lines += ["**Verdict: RELEASED.** Every check passed: rigid replay, emergency "
                      "stops, compliant execution at nominal and stress rope, Monte Carlo "
                      "risk.", ""]
        else:
            lines += [f"**Verdict: RELEASED BY OVERRIDE** ({dec.override}). {dec.message}", ""]
    lines += [f"# Lay-down plan: {task.name}", "",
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
    if dec is not None:
        lines += ["## Release gate", ""] + dec.report_lines() + ["", _checked_text(task), ""]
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
        conf = task.release.risk_confidence
        lines += ["", "## Monte Carlo risk", "", monte_carlo.summary(conf)]
        if monte_carlo.count("static") or monte_carlo.count("static", beyond=True):
            lines += ["", _robust_mu_advice(task, monte_carlo)]
    if dec is not None and dec.beyond is not None:
        lines += ["", "Beyond the stated ranges (reported, not gating): "
                  + dec.beyond.summary(task.release.risk_confidence)]
        if dec.beyond.count("static", beyond=True):
            lines += ["", _robust_mu_advice(task, dec.beyond)]
    if figure_names:
        lines += ["", "## Figures", ""]
        for n in sorted(figure_names):
            lines.append(f"![{n}]({n})")
    return "\n".join(lines) + "\n"

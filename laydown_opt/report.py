"""The lift-plan document: ``report.md`` and a self-contained ``report.html``.

Laid out as a lift plan a supervisor signs (docs/liftplan.md):

1. the verdict, first line: ``RELEASED`` or ``NOT RELEASED`` and why;
2. task, crane, rigging and ground data with units;
3. the plan: duration, kinematic lower bound, binding constraints (with the payload
   scenario, mu_static and centre of mass, that binds in a robust plan);
4. every check with its status, worst value, limit and margin: rigid replay, emergency
   stops, compliant execution, Monte Carlo (with its 95 % upper confidence bound), and the
   crane and ground checks of :mod:`laydown_opt.liftplan`;
5. the figures (embedded as base64 in the HTML, linked beside it in the Markdown);
6. a sign-off block.

One vocabulary with the CSV metadata: a check's status is ``passed``, ``failed``,
``warning``, ``not checked`` or ``info`` (the CSV's words); the verdict is ``RELEASED``
only when nothing failed, so the document never says passed next to a failure.

:func:`render_lift_plan` takes typed inputs, each optional (a missing part is reported as
"not run"), and returns a :class:`LiftPlanDocument`; :func:`write_lift_plan` writes both
files (atomically, into the staging directory of :func:`crane_core.io.write_transaction`
when called from the pipeline).
"""

from __future__ import annotations

import base64
import datetime as _dt
import html as _html
import math
import mimetypes
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from crane_core import __version__
from crane_core.config import G
from crane_core.io import atomic_write_text
from laydown_opt.config import LaydownTask

__all__ = ["CheckRow", "Verdict", "LiftPlanDocument", "render_lift_plan", "write_lift_plan",
           "format_margin", "REPORT_FILES", "FIGURE_CAPTIONS"]

PASSED, FAILED, WARNING, NOT_CHECKED, INFO = "passed", "failed", "warning", "not checked", "info"
REPORT_FILES = ("report.md", "report.html")

FIGURE_CAPTIONS = {
    "plan_motors.png": "Trolley and hoist commands with the drive limits",
    "plan_rpm.png": "Motor speeds (rpm) from the [drives] data",
    "plan_angles.png": "Payload angle phi and cable angle theta with the side-pull band",
    "plan_forces.png": "Forces and constraint margins against time",
    "plan_envelope.png": "Trajectory on the allowable (phi, theta) map",
    "plan_surface.png": "Trolley position and cable length against phi with their limits",
    "laydown_keyframe.png": "The lay-down half way (phi midway)",
    "laydown.gif": "Animation of the lay-down (speed-up printed on the frame)",
}


# ----------------------------------------------------------------- formatting
def format_margin(value: float, unit: str, mass: float | None = None) -> str:
    """A margin in its unit; a negative one says UNSAFE and by how much.

    Force margins (``m g``) below -1 m g mean the constraint is lost entirely (the rigid
    model's number, e.g. -1.6e6 m g when an emergency stop straightens the chain, is not a
    physical force, so it is not printed): they read "UNSAFE by more than 1 m g".  Angles in
    rad print in deg; drive-limit margins in % of the limit; N in kN, Pa in kPa.
    """
    if value is None or not np.isfinite(value):
        return "n/a"
    if unit == "rad":
        v, u = math.degrees(value), "deg"
        return f"{v:+.3f} {u}" if v >= 0 else f"UNSAFE by {-v:.3f} {u}"
    if unit == "m g":
        kn = f" ({abs(value) * mass * G / 1e3:.3g} kN)" if mass else ""
        if value >= 0:
            return f"+{value:.4f} m g" + kn
        if value < -1.0:
            return ("UNSAFE by more than 1 m g (the whole weight: the constraint is lost; "
                    "the rigid model's figure there is not a physical force)")
        return f"UNSAFE by {-value:.4f} m g" + kn
    if unit == "fraction of limit":
        return f"{100 * value:+.2f} % of the limit" if value >= 0 else \
            f"EXCEEDED by {-100 * value:.2f} % of the limit"
    if unit == "N":
        return f"{value / 1e3:+.4g} kN" if value >= 0 else f"SHORT by {-value / 1e3:.4g} kN"
    if unit == "Pa":
        return f"{value / 1e3:+.4g} kPa" if value >= 0 else f"SHORT by {-value / 1e3:.4g} kPa"
    return f"{value:+.4g} {unit}" if value >= 0 else f"SHORT by {-value:.4g} {unit}"


def _q(value: float, unit: str) -> str:
    """A quantity (not a margin) in display units."""
    if value is None or not np.isfinite(value):
        return "n/a"
    if unit == "N":
        return f"{value / 1e3:.4g} kN"
    if unit == "Pa":
        return f"{value / 1e3:.4g} kPa"
    if unit == "rad":
        return f"{math.degrees(value):.3f} deg"
    return f"{value:.4g} {unit}"


def _where(t: float, phi: float) -> str:
    parts = []
    if t is not None and np.isfinite(t):
        parts.append(f"t = {t:.2f} s")
    if phi is not None and np.isfinite(phi):
        parts.append(f"phi = {math.degrees(phi):.1f} deg")
    return ", ".join(parts)


# ----------------------------------------------------------------- typed rows
@dataclass(frozen=True)
class CheckRow:
    """One line of the checks table: ``group`` (rigid replay, emergency stops, ...),
    ``name`` (the CSV metadata's key), ``status`` (passed / failed / warning / not checked /
    info), worst ``value``, ``limit`` and ``margin`` as display text, and ``where``."""

    group: str
    name: str
    status: str
    value: str = ""
    limit: str = ""
    margin: str = ""
    where: str = ""


@dataclass
class Verdict:
    """``released`` and why: ``reasons`` (what failed), ``warnings`` (what is unsafe but
    not required for release, e.g. an emergency stop), ``not_checked`` (limits not given,
    checks not run).  ``line`` is the document's first line."""

    released: bool
    reasons: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    not_checked: list[str] = field(default_factory=list)

    @property
    def line(self) -> str:
        if self.released:
            s = "RELEASED: verified, and no check failed"
            if self.warnings:
                s += f"; WARNING: {'; '.join(self.warnings)}"
            return s
        return "NOT RELEASED: " + "; ".join(self.reasons or ["not verified"])


@dataclass
class LiftPlanDocument:
    """The rendered document: ``verdict``, ``rows`` and the two texts."""

    verdict: Verdict
    rows: list[CheckRow]
    markdown: str
    html: str


# ----------------------------------------------------------------- rows of each source
def _replay_rows(ver, task) -> list[CheckRow]:
    if ver is None:
        return [CheckRow("rigid replay", "verification", NOT_CHECKED, "not run")]
    rows = []
    m = task.payload.mass
    scen = task.payload.scenarios()
    for k, w in (ver.worst or {}).items():
        st = FAILED if k in ver.failed else PASSED
        sc = ""
        if len(scen) > 1 and w.unit in ("m g", "rad"):
            s = scen[w.scenario]
            sc = f"; mu_static = {s.mu_static:g}, com = {s.com_distance:g} m"
        rows.append(CheckRow("rigid replay", k, st, "", "", format_margin(w.value, w.unit, m),
                             _where(w.t, w.phi) + sc))
    bfail = [f for f in ver.failed if f.startswith("boundary:")]
    rows.append(CheckRow("rigid replay", "boundary", FAILED if bfail else PASSED,
                         ", ".join(f"{k} {v:.2g}" for k, v in (ver.boundary or {}).items()),
                         "start/end state and rest", ", ".join(bfail) or "within tolerance"))
    other = [f for f in ver.failed if f.startswith(("consistency", "reachable", "preposition"))]
    for f in other:
        rows.append(CheckRow("rigid replay", f, FAILED))
    return rows


def _stop_rows(ver, task) -> list[CheckRow]:
    if ver is None or not ver.stop_worst:
        return [CheckRow("emergency stops", "stops", NOT_CHECKED, "not run")]
    rows = []
    m = task.payload.mass
    bad = WARNING if not ver.require_safe_stops else FAILED
    for k, w in ver.stop_worst.items():
        st = PASSED if w.value >= -1e-6 else bad
        rows.append(CheckRow("emergency stops", f"stop {k}", st, "", "",
                             format_margin(w.value, w.unit, m),
                             "stop from " + _where(w.t, w.phi)))
    if ver.unsafe_stops:
        txt = ", ".join(f"{u['t_start_s']:.2f}-{u['t_end_s']:.2f} s ({'/'.join(u['families'])})"
                        for u in ver.unsafe_stops[:5])
        rows.append(CheckRow("emergency stops", "safe_stops", bad,
                             f"{len(ver.unsafe_stops)} stretch(es) unsafe", "none unsafe", "",
                             txt + ("" if ver.require_safe_stops else
                                    " (safe stops not required for this release)")))
    return rows


def _execution_rows(execution, monte_carlo, max_risk, confidence: float = 0.95
                    ) -> list[CheckRow]:
    rows = []
    if execution is None:
        rows.append(CheckRow("compliant execution", "execution", NOT_CHECKED, "not run"))
    else:
        mt = execution.metrics
        st = PASSED if execution.passed else FAILED
        rows.append(CheckRow("compliant execution", "execution_slip", st,
                             f"{mt['slip_distance_m'] * 1e3:.3f} mm", "< 1 mm", "",
                             "" if execution.success else execution.message))
        rows.append(CheckRow("compliant execution", "execution_lift",
                             FAILED if mt["lifted"] else PASSED,
                             f"{mt['lift_height_m'] * 1e3:.3f} mm", "no lift-off", "",
                             f"lifts at t = {mt['first_lift_t_s']:.2f} s" if mt["lifted"] else ""))
        rows.append(CheckRow("compliant execution", "execution_peak_tension", INFO,
                             f"{mt['peak_tension_N'] / 1e3:.4g} kN", "", "",
                             "slack at t = {:.2f} s".format(mt["first_slack_t_s"])
                             if mt["slack"] else "never slack"))
    if monte_carlo is None:
        rows.append(CheckRow("Monte Carlo", "monte_carlo", NOT_CHECKED, "not run"))
    else:
        # the release gate's own statistic (one-sided Clopper-Pearson at the release's
        # confidence), so the report can never contradict the gate's decision
        hi = monte_carlo.upper_bound(confidence)
        c = f"{100 * confidence:g} %"
        if max_risk is None:
            st, lim = INFO, "no acceptance threshold set"
        else:
            st = PASSED if hi <= max_risk else FAILED
            lim = f"upper bound <= {100 * max_risk:g} %"
        rows.append(CheckRow("Monte Carlo", "monte_carlo", st,
                             f"risk {100 * monte_carlo.fraction:.1f} % of {monte_carlo.n} draws",
                             lim, f"{c} upper confidence bound {100 * hi:.1f} %",
                             f"one-sided Clopper-Pearson {c} bound"))
    return rows


def _lift_rows(checks) -> list[CheckRow]:
    if checks is None:
        return [CheckRow("crane and ground", "lift_checks", NOT_CHECKED, "not run")]
    rows = []
    for c in checks:
        rows.append(CheckRow("crane and ground", c.name, c.status, _q(c.value, c.unit),
                             _q(c.limit, c.unit) if c.checked else "not given",
                             format_margin(c.margin, c.unit) if c.checked else "",
                             _where(c.t, c.phi) + (f"; {c.detail}" if c.detail else "")))
    return rows


def _verdict(rows, profile, verification, released, reason) -> Verdict:
    reasons, warnings, skipped = [], [], []
    if profile is None:
        reasons.append("no motor profile was made")
    elif verification is None:
        reasons.append("the motor profile was not verified")
    for r in rows:
        if r.status == FAILED:
            reasons.append(f"{r.group}: {r.name} failed"
                           + (f" ({r.margin or r.value})" if (r.margin or r.value) else ""))
        elif r.status == NOT_CHECKED:
            skipped.append(r.name if r.name not in ("execution", "monte_carlo", "stops",
                                                    "verification", "lift_checks")
                           else f"{r.group} (not run)")
    stops = [u for u in (getattr(verification, "unsafe_stops", None) or [])]
    if stops and not getattr(verification, "require_safe_stops", False):
        span = ", ".join(f"{u['t_start_s']:.2f}-{u['t_end_s']:.2f} s" for u in stops[:3])
        warnings.append(f"an emergency stop from {span} would break "
                        f"{'/'.join(sorted({f for u in stops for f in u['families']}))} "
                        "(safe stops were not required)")
    if released is False:
        reasons.insert(0, reason or "the release gate refused it")
    return Verdict(not reasons, reasons, warnings, skipped)


# ----------------------------------------------------------------- the data tables
def _task_tables(task: LaydownTask) -> list[tuple[str, list[tuple[str, str]]]]:
    p, c, lim, m, ld = task.payload, task.crane, task.limits, task.margins, task.laydown
    d = math.degrees
    payload = [("mass", f"{p.mass:g} kg ({p.mass * G / 1e3:.4g} kN)"),
               ("length O-P", f"{p.length:g} m"),
               ("centre of mass from O", f"{p.com_distance:g} m"
                + (f" (range {p.com_distance_range[0]:g}-{p.com_distance_range[1]:g} m)"
                   if p.com_distance_range else "")),
               ("inertia about O", f"{p.inertia_about_pivot:.6g} kg m^2"),
               ("mu_static at the pivot", f"{p.mu_static:g}"
                + (f" (range {p.mu_static_range[0]:g}-{p.mu_static_range[1]:g})"
                   if p.mu_static_range else ""))]
    if p.is_robust:
        payload.append(("planned scenarios", f"{len(p.scenarios())} corners of the ranges"))
    ng = "not given (not checked)"
    crane = [("trolley height H above O", f"{c.trolley_height:g} m"),
             ("trolley travel (x, pivot frame)",
              f"{c.trolley_travel[0]:g} to {c.trolley_travel[1]:g} m" if c.trolley_travel
              else ng),
             ("max rope out (cable length l)",
              f"{c.max_rope_out:g} m" if c.max_rope_out is not None else ng),
             ("min rope (two-block)", f"{c.min_rope:g} m" if c.min_rope is not None else ng),
             ("rated capacity", f"{c.rated_capacity / 1e3:.4g} kN ({c.rated_capacity / G:.5g} kg)"
              if c.rated_capacity is not None else ng),
             ("dynamic factor", f"{c.dynamic_factor:g}"),
             ("side-pull limit", f"{d(lim.side_pull):g} deg"),
             ("trolley v / a / j max", f"{lim.trolley.max_velocity:g} m/s, "
              f"{lim.trolley.max_acceleration:g} m/s^2, {lim.trolley.max_jerk:g} m/s^3"),
             ("hoist v / a / j max", f"{lim.hoist.max_velocity:g} m/s, "
              f"{lim.hoist.max_acceleration:g} m/s^2, {lim.hoist.max_jerk:g} m/s^3")]
    if task.drives is not None:
        dv = task.drives
        if dv.hoist_drum_diameter is not None:
            crane.append(("hoist drum", f"diameter {dv.hoist_drum_diameter:g} m, gear ratio "
                          f"{dv.hoist_gear_ratio:g}, falls {dv.hoist_reeving_falls:g}"))
        if dv.trolley_wheel_diameter is not None:
            crane.append(("trolley wheel", f"diameter {dv.trolley_wheel_diameter:g} m, gear "
                          f"ratio {dv.trolley_gear_ratio:g}"))
    rigging = [("rope EA (one fall)", f"{c.rope_ea / 1e6:.4g} MN" if c.rope_ea is not None
                else "not given (a steel rope sized for the payload is assumed)"),
               ("rope falls", f"{c.rope_falls}"), ("extra rope in series", f"{c.rope_extra:g} m"),
               ("rope damping ratio", f"{c.rope_damping_ratio:g}"
                if c.rope_damping_ratio is not None else "not given (0.02 assumed)")]
    g = task.ground
    ground = ([("allowable pressure", f"{g.allowable_pressure / 1e3:.4g} kPa"),
               ("contact area under the pivot", f"{g.contact_area:g} m^2"),
               ("allowable pivot force", f"{g.allowable_pressure * g.contact_area / 1e3:.4g} kN")]
              if g is not None else [("ground data", ng)])
    manoeuvre = [("phi", f"{d(ld.phi_start):g} -> {d(ld.phi_end):g} deg"),
                 ("theta at the start", f"{d(ld.theta_start):g} deg"),
                 ("stable-branch margin", f"{d(ld.theta_margin):g} deg"),
                 ("touch-down speed max", f"{ld.touchdown_speed_max:g} m/s"
                  if ld.touchdown_speed_max is not None else ng),
                 ("margins", f"friction utilisation {m.friction_utilisation:g}, F_j >= "
                  f"{m.min_pivot_force_fraction:g} m g, T >= {m.min_tension_fraction:g} m g")]
    return [("Payload", payload), ("Crane", crane), ("Rigging", rigging), ("Ground", ground),
            ("Manoeuvre and margins", manoeuvre)]


def _binding(plan, verification, task) -> list[tuple[str, str]]:
    """Binding constraints of the plan, with the payload scenario that binds (robust)."""
    out = []
    fams = list(plan.active_constraints()) if plan is not None and hasattr(
        plan, "active_constraints") else []
    scen = task.payload.scenarios()
    worst = getattr(verification, "worst", None) or {}
    for f in fams:
        w = worst.get(f)
        txt = ""
        if w is not None and len(scen) > 1 and w.unit in ("m g", "rad"):
            s = scen[w.scenario]
            txt = (f"binds for scenario {w.scenario + 1} of {len(scen)}: mu_static = "
                   f"{s.mu_static:g}, centre of mass {s.com_distance:g} m from O")
        elif w is not None:
            txt = (f"worst {format_margin(w.value, w.unit, task.payload.mass)} at "
                   f"{_where(w.t, w.phi)}")
        out.append((f"binding: {f}", txt or "active"))
    if len(scen) > 1 and worst:
        force = [w for k, w in worst.items() if w.unit == "m g"]
        if force:
            w = min(force, key=lambda w: w.value)
            s = scen[w.scenario]
            out.append(("tightest force margin",
                        f"{w.name} {format_margin(w.value, w.unit, task.payload.mass)} for "
                        f"mu_static = {s.mu_static:g}, centre of mass {s.com_distance:g} m"))
    return out


def _plan_rows(plan, profile, verification, task) -> list[tuple[str, str]]:
    if plan is None:
        return [("plan", "not made")]
    rows = [("planner", f"{plan.status.value}: {plan.message}"),
            ("plan duration", f"{plan.duration:.3f} s"),
            ("kinematic lower bound", f"{plan.lower_bound:.3f} s"
             + (f" (plan is {100 * (plan.duration / plan.lower_bound - 1):.1f} % above it)"
                if np.isfinite(plan.lower_bound) and plan.lower_bound > 0 else ""))]
    if profile is not None:
        rows += [("exported profile duration", f"{profile.duration:.3f} s"),
                 ("control rate", f"{profile.control_rate_hz:g} Hz")]
        rounds = getattr(profile, "info", {}).get("rounds")
        if rounds:
            rows.append(("smoothing / verification rounds", f"{rounds}"))
    rows += _binding(plan, verification, task)
    if not any(k.startswith("binding") for k, _ in rows):
        rows.append(("binding constraints", "none active (the drive limits bind)"))
    return rows


# ----------------------------------------------------------------- rendering
def _md_table(head, rows) -> list[str]:
    esc = lambda s: str(s).replace("|", "\\|")  # noqa: E731
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows]
    return out


def _signoff() -> list[tuple[str, str]]:
    return [("Prepared (lift planner)", ""), ("Checked (appointed person)", ""),
            ("Approved (lift supervisor)", ""), ("Crane operator briefed", "")]


def render_lift_plan(task: LaydownTask, plan=None, profile=None, verification=None,
                     execution=None, monte_carlo=None, checks=None, figures=None, *,
                     released: bool | None = None, reason: str | None = None,
                     monte_carlo_max_risk: float | None = None,
                     monte_carlo_confidence: float = 0.95,
                     created: _dt.datetime | None = None) -> LiftPlanDocument:
    """Render the lift-plan document.

    Parameters
    ----------
    task : LaydownTask.  The user's task (its data are printed and its limits checked).
    plan : Plan, optional.  profile : MotorProfile, optional.
    verification : Verification, optional (default ``profile.verification``).
    execution : ExecutionResult, optional.  monte_carlo : MonteCarloResult, optional.
    checks : list of :class:`laydown_opt.liftplan.LiftCheck`, optional (default: computed
        from ``profile`` when given).
    figures : dict file name -> path or bytes, optional.  Embedded in the HTML (base64),
        linked by name in the Markdown; missing files are listed as missing.
    released, reason : the release gate's decision, when the caller has one; the verdict is
        RELEASED only when the gate did not refuse *and* no check failed.
    monte_carlo_max_risk : fraction, optional.  With it the Monte Carlo row passes only when
        the one-sided Clopper-Pearson upper bound at ``monte_carlo_confidence`` (the release
        gate's statistic, ``release.risk_confidence``) is at most this; without it the row
        is ``info``.
    created : datetime for the header (default now, UTC).
    """
    if verification is None and profile is not None:
        verification = getattr(profile, "verification", None)
    if checks is None and profile is not None:
        from laydown_opt.liftplan import lift_checks

        checks = lift_checks(profile, task)
    rows = (_replay_rows(verification, task) + _stop_rows(verification, task)
            + _execution_rows(execution, monte_carlo, monte_carlo_max_risk,
                              monte_carlo_confidence) + _lift_rows(checks))
    verdict = _verdict(rows, profile, verification, released, reason)
    created = created or _dt.datetime.now(_dt.timezone.utc)
    figs = dict(figures or {})
    tables = _task_tables(task)
    plan_rows = _plan_rows(plan, profile, verification, task)
    stamp = (f"laydown-opt {__version__}; task `{task.name}`, hash `{task.task_hash()}`; "
             f"generated {created.strftime('%Y-%m-%d %H:%M UTC')}")
    md = _markdown(task, verdict, tables, plan_rows, rows, figs, stamp)
    ht = _html_doc(task, verdict, tables, plan_rows, rows, figs, stamp)
    return LiftPlanDocument(verdict, rows, md, ht)


def _markdown(task, verdict, tables, plan_rows, rows, figs, stamp) -> str:
    L = [f"**{verdict.line}**", ""]
    if verdict.not_checked:
        L += [f"Not checked: {', '.join(verdict.not_checked)}.", ""]
    L += [f"# Lift plan: lay-down of {task.name}", "", stamp, ""]
    for title, items in tables:
        L += [f"## {title}", ""] + _md_table(("quantity", "value"), items) + [""]
    L += ["## Plan", ""] + _md_table(("quantity", "value"), plan_rows) + [""]
    L += ["## Checks", ""]
    L += _md_table(("group", "check", "status", "worst value", "limit", "margin", "where"),
                   [(r.group, r.name, f"**{r.status}**" if r.status in (FAILED, WARNING)
                     else r.status, r.value, r.limit, r.margin, r.where)
                    for r in rows]) + [""]
    if figs:
        L += ["## Figures", ""]
        for name in figs:
            L += [f"**{FIGURE_CAPTIONS.get(name, name)}**", "", f"![{name}]({name})", ""]
    L += ["## Sign-off", "",
          "This plan is valid only for the task data above (task hash in the header).", ""]
    L += _md_table(("role", "name", "signature", "date"),
                   [(r, "", "", "") for r, _ in _signoff()])
    return "\n".join(L) + "\n"


_CSS = """body{font-family:sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;color:#111}
table{border-collapse:collapse;margin:.4em 0 1em}td,th{border:1px solid #999;padding:3px 7px;
font-size:13px;text-align:left;vertical-align:top}th{background:#eee}
.verdict{font-size:22px;font-weight:bold;padding:.5em;border:3px solid}
.released{color:#064;border-color:#064;background:#e8f6ee}
.refused{color:#900;border-color:#900;background:#fbeaea}
.warned{color:#7a4a00;border-color:#c80;background:#fff5e0}
.failed{color:#900;font-weight:bold}.passed{color:#064}.warning{color:#a60;font-weight:bold}
figure{margin:1em 0}img{max-width:100%;border:1px solid #ccc}
.sign td{height:2.2em;min-width:11em}
@media print{.verdict{border-width:2px}figure{page-break-inside:avoid}}"""


def _fig_bytes(v) -> bytes | None:
    if isinstance(v, (bytes, bytearray)):
        return bytes(v)
    try:
        return Path(v).read_bytes()
    except OSError:
        return None


def _html_doc(task, verdict, tables, plan_rows, rows, figs, stamp) -> str:
    e = _html.escape

    def table(head, body, cls=""):
        h = "".join(f"<th>{e(x)}</th>" for x in head)
        b = "".join("<tr>" + "".join(c for c in r) + "</tr>" for r in body)
        return f'<table class="{cls}"><tr>{h}</tr>{b}</table>'

    td = lambda s, cls="": f'<td class="{cls}">{e(str(s))}</td>'  # noqa: E731
    vcls = ("refused" if not verdict.released else "warned" if verdict.warnings
            else "released")
    parts = [f'<div id="verdict" class="verdict {vcls}">{e(verdict.line)}</div>']
    if verdict.not_checked:
        parts.append(f"<p>Not checked: {e(', '.join(verdict.not_checked))}.</p>")
    parts += [f"<h1>Lift plan: lay-down of {e(task.name)}</h1>",
             f"<p>{e(stamp.replace('`', ''))}</p>"]
    for title, items in tables:
        parts += [f"<h2>{e(title)}</h2>",
                  table(("quantity", "value"), [(td(a), td(b)) for a, b in items])]
    parts += ["<h2>Plan</h2>", table(("quantity", "value"), [(td(a), td(b))
                                                             for a, b in plan_rows])]
    parts += ["<h2>Checks</h2>",
              table(("group", "check", "status", "worst value", "limit", "margin", "where"),
                    [(td(r.group), td(r.name), td(r.status, r.status.replace(" ", "-")),
                      td(r.value), td(r.limit),
                      td(r.margin, FAILED if "UNSAFE" in r.margin or "SHORT" in r.margin
                         or "EXCEEDED" in r.margin else ""), td(r.where)) for r in rows])]
    if figs:
        parts.append("<h2>Figures</h2>")
        for name, src in figs.items():
            data = _fig_bytes(src)
            cap = e(FIGURE_CAPTIONS.get(name, name))
            if data is None:
                parts.append(f"<p>{cap}: {e(name)} missing</p>")
                continue
            mime = mimetypes.guess_type(name)[0] or "image/png"
            b64 = base64.b64encode(data).decode("ascii")
            parts.append(f'<figure><img alt="{e(name)}" data-name="{e(name)}" '
                         f'src="data:{mime};base64,{b64}"><figcaption>{cap} '
                         f"({e(name)})</figcaption></figure>")
    parts += ["<h2>Sign-off</h2>",
              "<p>This plan is valid only for the task data above (task hash in the "
              "header).</p>",
              table(("role", "name", "signature", "date"),
                    [(td(r), td(""), td(""), td("")) for r, _ in _signoff()], "sign")]
    title = e(f"Lift plan {task.name}: {'RELEASED' if verdict.released else 'NOT RELEASED'}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{title}</title><style>{_CSS}</style></head><body>\n"
            + "\n".join(parts) + "\n</body></html>\n")


def write_lift_plan(out_dir, task: LaydownTask, plan=None, profile=None, **kw) -> dict:
    """Render (:func:`render_lift_plan`, same keywords) and write ``report.md`` and
    ``report.html`` into ``out_dir`` (each atomically); returns ``{name: Path}`` and the
    document under ``"document"``."""
    out = Path(out_dir)
    doc = render_lift_plan(task, plan, profile, **kw)
    atomic_write_text(out / "report.md", doc.markdown)
    atomic_write_text(out / "report.html", doc.html)
    return {"report.md": out / "report.md", "report.html": out / "report.html",
            "document": doc}

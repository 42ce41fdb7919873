"""Bad-input catalogue (issue 7, item 5): every bad input through the API and the CLI.

Each row of :data:`CONFIG_CASES` is a TOML file made from an example by one edit; it must
raise :class:`ConfigError` through the API (``load_task`` / ``load_scenario``) with a
message naming the key, and the CLIs (``laydown-opt plan``, ``laydown-opt envelope``,
``liftoff simulate``, called in-process through their ``main``) must exit 2 with exactly
that message on stderr and create nothing.  Each row of :data:`RUN_CASES` is a run-level
bad input (absurd sizes, a start outside the allowable band, an unusable output location,
existing output files, interrupted runs, bad command-line values): a function that runs
it through the API and the CLI and returns what happened; the test holds the outcome
against the row's expectation.  ``benchmarks/bad_inputs.py`` runs the same rows and
prints the table of ``docs/bad_inputs.md``.

Existing output files: a successful run replaces each file of the same name atomically
(rename over it: a new inode, never a partly written file), leaves other files alone;
a failed or interrupted run leaves them untouched (an error or interrupt while the files
are being moved into place puts the earlier ones back).
"""

from __future__ import annotations

import contextlib
import functools
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable
from unittest import mock

import pytest

ROOT = Path(__file__).resolve().parents[1]
INGOT = ROOT / "examples" / "ingot.toml"
LIFT = ROOT / "examples" / "liftoff_offcentre.toml"
INGOT_TEXT = INGOT.read_text()
LIFT_TEXT = LIFT.read_text()
FAST = ["--no-figures", "--intervals", "20", "--monte-carlo", "0", "--no-execution-check"]


# ============================================================ text edits
def sub(old: str, new: str) -> Callable[[str], str]:
    """Replace the first ``old`` (which must be there) by ``new``."""
    def edit(text):
        assert old in text, old
        return text.replace(old, new, 1)
    return edit


def setkey(key: str, value: str) -> Callable[[str], str]:
    """Set the first ``key = ...`` line (which must be there) to ``key = value``, whatever
    value the example holds (the examples' numbers are not part of these cases)."""
    pat = re.compile(rf"^{re.escape(key)}\s*=\s*[^#\n]*?(\s*(#[^\n]*)?)$", re.M)

    def edit(text):
        assert pat.search(text), key
        return pat.sub(lambda m: f"{key} = {value}{m.group(1)}", text, count=1)
    return edit


def drop(section: str) -> Callable[[str], str]:
    """Remove the ``[section]`` table (its header and lines up to the next header)."""
    def edit(text):
        pat = re.compile(rf"^\[{re.escape(section)}\][^\n]*\n(?:(?!\[)[^\n]*\n)*", re.M)
        assert pat.search(text), section
        return pat.sub("", text, count=1)
    return edit


def then(*edits) -> Callable[[str], str]:
    return lambda text: functools.reduce(lambda t, e: e(t), edits, text)


def add(extra: str) -> Callable[[str], str]:
    return lambda text: text.rstrip("\n") + "\n" + extra


def prepend(extra: str) -> Callable[[str], str]:
    return lambda text: extra + text


def whole(new_text: str) -> Callable[[str], str]:
    return lambda text: new_text


@dataclass(frozen=True)
class ConfigCase:
    """A TOML file that must be rejected with a message matching ``match``."""

    id: str
    category: str
    what: str
    edit: Callable[[str], str]
    match: str
    tool: str = "laydown-opt"

    @property
    def base(self) -> str:
        return INGOT_TEXT if self.tool == "laydown-opt" else LIFT_TEXT


L, F = "laydown-opt", "liftoff"
CONFIG_CASES = [
    # --------------------------------------------------------- missing or extra sections
    ConfigCase("no-crane", "missing section", "[crane] removed", drop("crane"),
               r"^crane = None is invalid: required section is missing$"),
    ConfigCase("no-laydown", "missing section", "[laydown] removed", drop("laydown"),
               r"^laydown = None is invalid: required section is missing$"),
    ConfigCase("no-hoist", "missing section", "[limits.hoist] removed", drop("limits.hoist"),
               r"^limits\.hoist = None is invalid: required section is missing$"),
    ConfigCase("empty-file", "missing section", "empty file", whole(""),
               r"^payload = None is invalid: required section is missing$"),
    ConfigCase("extra-section", "extra section", "[liftof] (misspelt [liftoff]) added",
               add("[liftof]\noffset = 1.2\n"), r"^liftof = .*unknown key; valid keys here"),
    ConfigCase("extra-subtable", "extra section", "[payload.extra] added",
               add("[payload.extra]\nx = 1\n"), r"^payload\.extra = \{'x': 1\} .*unknown key"),
    ConfigCase("extra-key", "extra section", "payload.colour = \"red\" added",
               sub("mu_static = 0.6 ", 'colour = "red"\nmu_static = 0.6 '),
               r"^payload\.colour = 'red' .*unknown key"),
    # --------------------------------------------------------- misspelt keys
    ConfigCase("misspelt-height", "misspelt key", "trolley_hieght",
               sub("trolley_height = 12.0", "trolley_hieght = 12.0"),
               r"^crane\.trolley_hieght = 12\.0 .*unknown key; valid keys here: "
               r"(\w+, )*trolley_height(, \w+)*$"),
    ConfigCase("no-deg-suffix", "misspelt key", "phi_start (no _deg)",
               sub("phi_start_deg = 5", "phi_start = 5"), r"^laydown\.phi_start = 5 .*unknown"),
    ConfigCase("side-pull", "misspelt key", "side_pull (no _deg)",
               sub("side_pull_deg = 10", "side_pull = 10"), r"^limits\.side_pull = 10 .*unknown"),
    ConfigCase("max-accel", "misspelt key", "limits.trolley.max_accel",
               sub("max_acceleration = 0.3 # m/s^2", "max_accel = 0.3"),
               r"^limits\.trolley\.max_accel = 0\.3 .*unknown key"),
    ConfigCase("rate-key", "misspelt key", "output.control_rate",
               sub("control_rate_hz = 100", "control_rate = 100"),
               r"^output\.control_rate = 100 .*unknown key"),
    ConfigCase("uppercase", "misspelt key", "Mass (capitalised)",
               sub("mass = 8400.0", "Mass = 8400.0"),
               r"^payload\.Mass = 8400\.0 .*unknown key"),
    # --------------------------------------------------------- wrong types
    ConfigCase("mass-string", "wrong type", 'mass = "8400"', sub("mass = 8400.0", 'mass = "8400"'),
               r"^payload\.mass = '8400' is invalid: must be a number$"),
    ConfigCase("mass-empty", "wrong type", 'mass = ""', sub("mass = 8400.0", 'mass = ""'),
               r"^payload\.mass = '' is invalid: must be a number$"),
    ConfigCase("mass-bool", "wrong type", "mass = true", sub("mass = 8400.0", "mass = true"),
               r"^payload\.mass = True is invalid: must be a number$"),
    ConfigCase("mass-list", "wrong type", "mass = [8400, 9000]",
               sub("mass = 8400.0", "mass = [8400, 9000]"),
               r"^payload\.mass = \[8400, 9000\] is invalid: must be a number$"),
    ConfigCase("mass-date", "wrong type", "mass = 1979-05-27 (TOML date)",
               sub("mass = 8400.0", "mass = 1979-05-27"),
               r"^payload\.mass = datetime\.date\(1979, 5, 27\) is invalid: must be a number$"),
    ConfigCase("mass-table", "wrong type", "mass = {value = 8400}",
               sub("mass = 8400.0", "mass = {value = 8400}"),
               r"^payload\.mass = \{'value': 8400\} is invalid: must be a number$"),
    ConfigCase("margins-scalar", "wrong type", "margins = 5 (a number, not a table)",
               then(drop("margins"), prepend("margins = 5\n")),
               r"^margins = 5 is invalid: must be a table$"),
    ConfigCase("trolley-string", "wrong type", 'limits.trolley = "fast"',
               then(drop("limits.trolley"),
                    sub("side_pull_deg = 10", 'side_pull_deg = 10\ntrolley = "fast"')),
               r"^limits\.trolley = 'fast' is invalid: must be a table$"),
    ConfigCase("mu-range-order", "wrong type", "mu_static = [0.7, 0.5] (low > high)",
               sub("mu_static = 0.6 ", "mu_static = [0.7, 0.5] "),
               r"^payload\.mu_static = \[0\.7, 0\.5\] .*low <= high$"),
    ConfigCase("mu-range-one", "wrong type", "mu_static = [0.5]",
               sub("mu_static = 0.6 ", "mu_static = [0.5] "),
               r"^payload\.mu_static = \[0\.5\] .*exactly two elements"),
    ConfigCase("mu-range-str", "wrong type", 'mu_static = ["low", 0.6]',
               sub("mu_static = 0.6 ", 'mu_static = ["low", 0.6] '),
               r"^payload\.mu_static\[0\] = 'low' is invalid: must be a number$"),
    ConfigCase("phi-string", "wrong type", 'phi_start_deg = "5"',
               sub("phi_start_deg = 5", 'phi_start_deg = "5"'),
               r"^laydown\.phi_start_deg = '5' is invalid: must be a number$"),
    ConfigCase("bad-toml", "wrong type", "unclosed table header (invalid TOML)",
               sub("[crane]", "[crane"), r"is not valid TOML"),
    # --------------------------------------------------------- NaN and inf
    ConfigCase("mass-nan", "NaN", "mass = nan", sub("mass = 8400.0", "mass = nan"),
               r"^payload\.mass = nan is invalid: must be a finite number$"),
    ConfigCase("side-pull-nan", "NaN", "side_pull_deg = nan",
               sub("side_pull_deg = 10", "side_pull_deg = nan"),
               r"^limits\.side_pull_deg = nan is invalid: must be a finite number$"),
    ConfigCase("phi-end-nan", "NaN", "phi_end_deg = -nan",
               sub("phi_end_deg = 90", "phi_end_deg = -nan"),
               r"^laydown\.phi_end_deg = nan is invalid: must be a finite number$"),
    ConfigCase("util-nan", "NaN", "friction_utilisation = nan",
               sub("friction_utilisation = 0.8", "friction_utilisation = nan"),
               r"^margins\.friction_utilisation = nan is invalid: must be a finite number$"),
    ConfigCase("com-nan", "NaN", "com_distance = nan (added)",
               sub("mu_static = 0.6 ", "com_distance = nan\nmu_static = 0.6 "),
               r"^payload\.com_distance = nan is invalid: must be a finite number$"),
    ConfigCase("mass-inf", "inf", "mass = inf", sub("mass = 8400.0", "mass = inf"),
               r"^payload\.mass = inf is invalid: must be a finite number$"),
    ConfigCase("height-inf", "inf", "trolley_height = +inf",
               sub("trolley_height = 12.0", "trolley_height = +inf"),
               r"^crane\.trolley_height = inf is invalid: must be a finite number$"),
    ConfigCase("vel-neg-inf", "inf", "limits.hoist.max_velocity = -inf",
               sub("max_velocity = 0.3", "max_velocity = -inf"),
               r"^limits\.hoist\.max_velocity = -inf is invalid: must be a finite number$"),
    ConfigCase("rate-inf", "inf", "control_rate_hz = inf",
               sub("control_rate_hz = 100", "control_rate_hz = inf"),
               r"^output\.control_rate_hz = inf is invalid: must be a finite number$"),
    # --------------------------------------------------------- zero and negative
    ConfigCase("length-zero", "zero", "length = 0", sub("length = 10.0", "length = 0"),
               r"^payload\.length = 0 is invalid: must lie in \[0\.1, 500\] \(m\)$"),
    ConfigCase("jerk-zero", "zero", "limits.trolley.max_jerk = 0",
               sub("max_jerk = 0.5 ", "max_jerk = 0 "),
               r"^limits\.trolley\.max_jerk = 0 is invalid: must be > 0 \(m/s\^3\)$"),
    ConfigCase("margin-zero", "zero", "theta_margin_deg = 0",
               sub("phi_end_deg = 90", "phi_end_deg = 90\ntheta_margin_deg = 0"),
               r"^laydown\.theta_margin_deg = 0(\.0)? is invalid: must lie in \(0, phi_start_deg"),
    ConfigCase("util-zero", "zero", "friction_utilisation = 0",
               sub("friction_utilisation = 0.8", "friction_utilisation = 0"),
               r"^margins\.friction_utilisation = 0 is invalid: must lie in \(0, 1\]$"),
    ConfigCase("side-pull-zero", "zero", "side_pull_deg = 0",
               sub("side_pull_deg = 10", "side_pull_deg = 0"),
               r"^limits\.side_pull_deg = 0(\.0)? is invalid: must lie in \(0, 90\) deg$"),
    ConfigCase("height-neg", "negative", "trolley_height = -12",
               sub("trolley_height = 12.0", "trolley_height = -12"),
               r"^crane\.trolley_height = -12 is invalid: must be > 0 and <= 1000 \(m\)$"),
    ConfigCase("fj-neg", "negative", "min_pivot_force_fraction = -0.05",
               sub("min_pivot_force_fraction = 0.05", "min_pivot_force_fraction = -0.05"),
               r"^margins\.min_pivot_force_fraction = -0\.05 is invalid: must lie in \[0, 1\)$"),
    ConfigCase("drum-neg", "negative", "[drives] hoist_drum_diameter = -0.5",
               add("[drives]\nhoist_drum_diameter = -0.5\n"),
               r"^drives\.hoist_drum_diameter = -0\.5 is invalid: must be > 0$"),
    ConfigCase("gear-1e308", "absurd size", "[drives] hoist_gear_ratio = 1e308",
               add("[drives]\nhoist_drum_diameter = 0.5\nhoist_gear_ratio = 1e308\n"),
               r"^drives\.hoist_gear_ratio = 1e\+308 is invalid: must lie in \[0\.01, 1000\]"),
    ConfigCase("drum-1e-300", "absurd size", "[drives] hoist_drum_diameter = 1e-300",
               add("[drives]\nhoist_drum_diameter = 1e-300\n"),
               r"^drives\.hoist_drum_diameter = 1e-300 is invalid: must lie in \[0\.01, 10\] "
               r"\(m\)$"),
    ConfigCase("int-401-digits", "absurd size", "payload.mass = a 401-digit integer",
               sub("mass = 8400.0", "mass = " + "9" * 401),
               r"^payload\.mass = <integer of about \d+ digits> is invalid: must be a finite"),
    ConfigCase("nested-2000", "wrong type", "an array nested 2000 deep",
               add("deep = " + "[" * 2000 + "]" * 2000 + "\n"),
               r"is nested too deeply|^output\.deep = \[\[\[.*\(4000 chars\) is invalid: unknown"),
    ConfigCase("inertia-neg", "negative", "inertia_about_pivot = -1",
               sub("mu_static = 0.6 ", "inertia_about_pivot = -1\nmu_static = 0.6 "),
               r"^payload\.inertia_about_pivot = -1 is invalid: must be > 0"),
    ConfigCase("phi-start-neg", "negative", "phi_start_deg = -5",
               sub("phi_start_deg = 5", "phi_start_deg = -5"),
               r"^laydown\.phi_start_deg = -5(\.0)? is invalid: must lie in \(0, 90\) deg$"),
    # --------------------------------------------------------- absurd sizes (rejected)
    ConfigCase("rate-tiny", "absurd size", "control_rate_hz = 1e-9",
               sub("control_rate_hz = 100", "control_rate_hz = 1e-9"),
               r"^output\.control_rate_hz = 1e-09 is invalid: must be >= 1 \(Hz\)"),
    ConfigCase("rate-huge", "absurd size", "control_rate_hz = 1e12",
               sub("control_rate_hz = 100", "control_rate_hz = 1e12"),
               r"^output\.control_rate_hz = 1000000000000\.0 is invalid: must be > 0 and "
               r"<= 10000 \(Hz\)$"),
    ConfigCase("mu-huge", "absurd size", "mu_static = 1e12",
               sub("mu_static = 0.6 ", "mu_static = 1e12 "),
               r"^payload\.mu_static = 1000000000000\.0 is invalid: must lie in \(0, 2\]$"),
    ConfigCase("mass-1e12", "absurd size", "payload.mass = 1e12 kg (10^9 t)",
               sub("mass = 8400.0", "mass = 1e12"),
               r"^payload\.mass = 1000000000000\.0 is invalid: must be > 0 and <= 1e\+08 \(kg\)$"),
    ConfigCase("length-1e-9", "absurd size", "payload.length = 1e-9 m",
               sub("length = 10.0", "length = 1e-9"),
               r"^payload\.length = 1e-09 is invalid: must lie in \[0\.1, 500\] \(m\)$"),
    ConfigCase("height-1e12", "absurd size", "crane.trolley_height = 1e12 m",
               sub("trolley_height = 12.0", "trolley_height = 1e12"),
               r"^crane\.trolley_height = 1000000000000\.0 is invalid: must be > 0 and <= 1000 "
               r"\(m\)$"),
    ConfigCase("height-below", "absurd size", "trolley_height = 1e-9 (below the payload)",
               sub("trolley_height = 12.0", "trolley_height = 1e-9"),
               r"^crane\.trolley_height = 1e-09 is invalid: must be > payload\.length = 10 m"),
    # --------------------------------------------------------- start outside its range
    ConfigCase("theta-start-above", "start outside band", "theta_start_deg = 6 (>= phi_start)",
               sub("phi_end_deg = 90", "phi_end_deg = 90\ntheta_start_deg = 6"),
               r"^laydown\.theta_start_deg = 6(\.0)? is invalid: must lie in \(-90, "
               r"phi_start_deg = 5\) deg$"),
    ConfigCase("phi-end-below", "start outside band", "phi_end_deg = 4 (< phi_start)",
               sub("phi_end_deg = 90", "phi_end_deg = 4"),
               r"^laydown\.phi_end_deg = 4(\.0)? is invalid: must lie in \(phi_start_deg = 5"),
    # --------------------------------------------------------- liftoff scenarios
    ConfigCase("lo-no-section", "missing section", "no [liftoff] table (a lay-down file)",
               whole(INGOT_TEXT), r"^liftoff = None is invalid: required section is missing",
               tool=F),
    ConfigCase("lo-no-offset", "missing section", "liftoff.offset removed",
               sub("offset = 1.2 ", "# offset = 1.2 "),
               r"^liftoff\.offset = None is invalid: required key is missing$", tool=F),
    ConfigCase("lo-extra-section", "extra section", "[liftoff.grund] (misspelt ground)",
               sub("[liftoff.ground]", "[liftoff.grund]"),
               r"^liftoff\.grund = .*unknown key; valid keys here", tool=F),
    ConfigCase("lo-misspelt", "misspelt key", "liftoff.ground.stifness",
               sub("stiffness = 100000.0", "stifness = 100000.0"),
               r"^liftoff\.ground\.stifness = 100000\.0 .*unknown key", tool=F),
    ConfigCase("lo-offset-str", "wrong type", 'offset = "1.2"',
               sub("offset = 1.2 ", 'offset = "1.2" '),
               r"^liftoff\.offset = '1\.2' is invalid: must be a number$", tool=F),
    ConfigCase("lo-law", "wrong type", 'friction.law = "stribeck"',
               sub('law = "coulomb"', 'law = "stribeck"'),
               r"^liftoff\.friction\.law = 'stribeck' is invalid: must be one of coulomb, "
               r"bristle$", tool=F),
    ConfigCase("lo-liftoff-scalar", "wrong type", "liftoff = 5 (a number, not a table)",
               whole("liftoff = 5\n"), r"^liftoff = 5 is invalid: must be a table$", tool=F),
    ConfigCase("lo-offset-nan", "NaN", "offset = nan", sub("offset = 1.2 ", "offset = nan "),
               r"^liftoff\.offset = nan is invalid: must be a finite number$", tool=F),
    ConfigCase("lo-stiffness-inf", "inf", "ground.stiffness = inf",
               sub("stiffness = 100000.0", "stiffness = inf"),
               r"^liftoff\.ground\.stiffness = inf is invalid: must be a finite number$",
               tool=F),
    ConfigCase("lo-mass-zero", "zero", "payload.mass = 0", setkey("mass", "0"),
               r"^liftoff\.payload\.mass = 0 is invalid: must lie in \(0, 1e\+06\] \(kg\)$",
               tool=F),
    ConfigCase("lo-rtol-zero", "zero", "solver.rtol = 0", setkey("rtol", "0"),
               r"^liftoff\.solver\.rtol = 0 is invalid: must lie in \(0, 0\.1\]$", tool=F),
    ConfigCase("lo-speed-neg", "negative", "hoist.speed = -0.02",
               setkey("speed", "-0.02"),
               r"^liftoff\.hoist\.speed = -0\.02 is invalid: must lie in \[0, 10\]", tool=F),
    ConfigCase("lo-mass-huge", "absurd size", "payload.mass = 1e12",
               setkey("mass", "1e12"),
               r"^liftoff\.payload\.mass = 1000000000000\.0 is invalid: must lie in \(0, "
               r"1e\+06\] \(kg\)$", tool=F),
    ConfigCase("lo-width-huge", "absurd size", "payload.width = 1e12",
               setkey("width", "1e12"),
               r"^liftoff\.payload\.width = 1000000000000\.0 is invalid: must lie in \(0, "
               r"100\] \(m\)$", tool=F),
    ConfigCase("lo-mu-k", "wrong type", "mu_kinetic = 0.5 > mu_static = 0.316",
               setkey("mu_kinetic", "0.5"),
               r"^liftoff\.friction\.mu_kinetic = 0\.5 is invalid: must be <= "
               r"friction\.mu_static = 0\.316$", tool=F),
    ConfigCase("lo-rig-short", "absurd size", "rigging.length = 1e-9 (shorter than the "
               "attachment half-span)", setkey("length", "1e-9"),
               r"^liftoff\.rigging\.length = 1e-09 is invalid: must be > "
               r"payload\.attach_half_span = [0-9.]+ m$", tool=F),
    ConfigCase("lo-crane-low", "absurd size", "crane.trolley_height = 1 (no room for the hook)",
               setkey("trolley_height", "1.0"),
               r"^liftoff\.crane\.trolley_height = 1\.0 is invalid: must be >= ", tool=F),
]


# ============================================================ running a case
def cli_redirect(fn, argv):
    """Call a CLI ``main(argv)`` in-process; returns (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = fn(argv)
    return rc, out.getvalue(), err.getvalue()


def _api_error(call):
    """(exception type name, message) of ``call()``; ('-', '') when it returns."""
    try:
        call()
    except BaseException as exc:  # noqa: BLE001 - the catalogue records whatever comes
        return type(exc).__name__, str(exc)
    return "-", ""


def _created(tmp: Path, before: set) -> list[str]:
    return sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p not in before)


def run_config_case(case: ConfigCase, tmp: Path, cli=cli_redirect) -> dict:
    """Write the case's TOML into ``tmp``, run it through the API and the CLI(s)."""
    from laydown_opt.cli import main as lmain
    from laydown_opt.config import load_task
    from liftoff.cli import main as fmain
    from liftoff.params import load_scenario

    cfg = tmp / f"{case.id}.toml"
    cfg.write_text(case.edit(case.base))
    before = set(tmp.rglob("*"))
    if case.tool == L:
        api = _api_error(lambda: load_task(cfg))
        runs = {"plan": cli(lmain, ["plan", str(cfg), "-o", str(tmp / "out")] + FAST),
                "envelope": cli(lmain, ["envelope", str(cfg), "-o", str(tmp / "env"),
                                        "--no-figures"])}
    else:
        api = _api_error(lambda: load_scenario(cfg))
        runs = {"simulate": cli(fmain, ["simulate", str(cfg), "-o", str(tmp / "out"),
                                        "--t-end", "0.5", "--rate", "100",
                                        "--no-animation"])}
    return {"api": api[0], "message": api[1], "cli": runs, "created": _created(tmp, before)}


# ----------------------------------------------------------------- run-level cases
@dataclass(frozen=True)
class RunCase:
    """A bad input that needs a run: ``run(tmp)`` returns the outcome dict.

    Outcome keys: ``api`` (exception type or ``success``/``success=False (stage)``),
    ``cli`` (exit code), ``message`` (the CLI's stderr, one line per message),
    ``created`` (files left behind), plus case-specific facts checked by ``expect``.
    """

    id: str
    category: str
    what: str
    run: Callable[[Path], dict]
    expect: Callable[[dict], None]
    slow: bool = False
    """Plans a task from scratch (seconds): marked ``slow``."""
    notes: str = ""
    extra: dict = field(default_factory=dict)


def _lmain(argv):
    from laydown_opt.cli import main

    return cli_redirect(main, argv)


def _fmain(argv):
    from liftoff.cli import main

    return cli_redirect(main, argv)


def _task_file(tmp: Path, edit=None, name="task") -> Path:
    p = tmp / f"{name}.toml"
    p.write_text(edit(INGOT_TEXT) if edit else INGOT_TEXT)
    return p


def _pipeline(task, out, **kw):
    from laydown_opt import SolverOptions
    from laydown_opt.pipeline import plan_and_export

    kw.setdefault("execution_check", False)
    return plan_and_export(task, out, options=SolverOptions(n_intervals=20), figures=False,
                           **kw)


def _res_label(res) -> str:
    return "success" if res.success else f"success=False ({res.stage})"


def _staging_left(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}."))


def _files(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir()) if d.is_dir() else []


def _plan_run(edit, extra_args=(), execution_check=False):
    """A task file made by ``edit``: plan it through the API and the CLI."""
    def run(tmp):
        from laydown_opt.config import load_task

        cfg = _task_file(tmp, edit)
        res = _pipeline(load_task(cfg), tmp / "api", execution_check=execution_check)
        args = list(FAST if not execution_check else FAST[:-1])
        rc, out, err = _lmain(["plan", str(cfg), "-o", str(tmp / "cli")] + args
                              + list(extra_args))
        return {"api": _res_label(res), "api_message": res.message, "cli": rc,
                "message": err.strip(), "stdout": out,
                "api_files": _files(tmp / "api"), "cli_files": _files(tmp / "cli"),
                "staging": _staging_left(tmp / "api") + _staging_left(tmp / "cli")}
    return run


def _expect_success(o):
    assert o["api"] == "success" and o["cli"] == 0, o
    assert o["api_files"] == o["cli_files"] == ["motor_profile.csv", "plan.csv", "report.html",
                                                "report.md"]
    assert "passed" in o["stdout"] and not o["staging"]


def _expect_failure(api_stage, *words):
    """``api_stage``: the stage (or stages, ``"plan|execute"``) at which it may fail."""
    stages = api_stage.split("|")

    def check(o):
        assert o["api"] in [f"success=False ({s})" for s in stages] and o["cli"] == 1, o
        assert o["api_files"] == o["cli_files"] == [] and not o["staging"], o
        assert "no file written" in o["message"]
        for w in words:
            assert re.search(w, o["api_message"]) and re.search(w, o["message"]), (w, o)
    return check


# ---- output location
def _chmod_is_effective(tmp: Path) -> bool:
    probe = tmp / "probe_ro"
    probe.mkdir()
    probe.chmod(0o500)
    try:
        (probe / "x").write_text("x")
    except PermissionError:
        return True
    finally:
        probe.chmod(0o700)
    return False  # root (or CAP_DAC_OVERRIDE): permissions do not stop writes


def _unwritable_out(tmp: Path) -> tuple[Path, str]:
    """An output directory this process cannot create: read-only parent, or under a file."""
    if _chmod_is_effective(tmp):
        ro = tmp / "readonly"
        ro.mkdir()
        ro.chmod(0o500)
        return ro / "out", "read-only parent (chmod 0o500)"
    (tmp / "file.txt").write_text("not a directory\n")
    return tmp / "file.txt" / "sub", "path under a regular file (running as root)"


def _out_location(kind):
    def run(tmp):
        from laydown_opt.config import load_task

        if kind == "unwritable":
            out, how = _unwritable_out(tmp)
        elif kind == "under-file":
            (tmp / "file.txt").write_text("not a directory\n")
            out, how = tmp / "file.txt" / "sub", ""
        else:
            out, how = tmp / "existing.txt", ""
            out.write_text("keep me\n")
        before = set(tmp.rglob("*"))
        api = _api_error(lambda: _pipeline(load_task(INGOT), out))
        rc, _, err = _lmain(["plan", str(INGOT), "-o", str(out)] + FAST)
        rc_env, _, err_env = _lmain(["envelope", str(INGOT), "-o", str(out), "--no-figures"])
        created = _created(tmp, before)
        for p in tmp.rglob("*"):
            if p.is_dir():
                p.chmod(0o700)
        return {"api": api[0], "api_message": api[1], "cli": rc, "message": err.strip(),
                "envelope": (rc_env, err_env.strip()), "created": created, "how": how,
                "kept": (tmp / "existing.txt").read_text() if kind == "file" else None}
    return run


def _expect_os_error(o):
    assert o["api"] in ("PermissionError", "NotADirectoryError", "FileExistsError"), o
    assert o["cli"] == 2 and o["message"].startswith("laydown-opt plan: error: "), o
    assert o["envelope"][0] == 2 and "error" in o["envelope"][1], o
    assert o["created"] == [], o
    if o["kept"] is not None:
        assert o["kept"] == "keep me\n"


# ---- existing output files, interrupts
@functools.lru_cache(maxsize=1)
def _ingot_plan():
    from laydown_opt import SolverOptions, plan_laydown
    from laydown_opt.config import load_task

    plan = plan_laydown(load_task(INGOT), SolverOptions(n_intervals=20))
    assert plan.success, plan.message
    return plan


@contextlib.contextmanager
def _cached_ingot_plan():
    """plan_laydown returns the cached 20-interval ingot plan for the ingot task."""
    from laydown_opt.planner import solve as ocp

    real = ocp.plan_laydown
    plan = _ingot_plan()

    def fake(task, *a, **kw):
        return plan if task == plan.task else real(task, *a, **kw)

    with mock.patch.object(ocp, "plan_laydown", fake):
        yield


OLD = {"motor_profile.csv": "old profile\n", "plan.csv": "old plan\n",
       "report.md": "old report\n", "notes.txt": "the user's notes\n"}


def _seed(out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    for k, v in OLD.items():
        (out / k).write_text(v)
    return {k: (out / k).stat().st_ino for k in OLD}


def _snapshot(out: Path) -> dict:
    return {p.name: p.read_text() for p in sorted(out.iterdir())} if out.is_dir() else {}


def _existing(mode):
    """Existing files in the output directory; ``mode`` is how the run ends."""
    def run(tmp):
        from laydown_opt.config import load_task

        task_cfg = INGOT
        if mode == "fail":
            task_cfg = _task_file(tmp, sub("min_pivot_force_fraction = 0.05",
                                           "min_pivot_force_fraction = 0.9"))
        outcome = {}
        for via in ("api", "cli"):
            out = tmp / via
            inodes = _seed(out)
            patches = contextlib.ExitStack()
            with patches:
                patches.enter_context(_cached_ingot_plan())
                if mode in ("interrupt-move", "error-move"):
                    patches.enter_context(_fail_on_move(out, mode))
                if via == "api":
                    err = _api_error(lambda: outcome.__setitem__(
                        "api_res", _pipeline(load_task(task_cfg), out)))
                    res = outcome.get("api_res")
                    outcome["api"] = err[0] if err[0] != "-" else _res_label(res)
                    outcome["api_message"] = err[1] if err[0] != "-" else res.message
                else:
                    rc, _, e = _lmain(["plan", str(task_cfg), "-o", str(out)] + FAST)
                    outcome["cli"], outcome["message"] = rc, e.strip()
            after = _snapshot(out)
            outcome[f"{via}_after"] = after
            outcome[f"{via}_replaced"] = sorted(
                k for k in OLD if (out / k).exists() and (out / k).stat().st_ino != inodes[k])
            outcome.setdefault("staging", []).extend(_staging_left(out))
        outcome.pop("api_res", None)
        return outcome
    return run


@contextlib.contextmanager
def _fail_on_move(out: Path, mode: str):
    """The second file moved into the next version of ``out`` raises (KeyboardInterrupt or
    OSError), once: a failure in the middle of the commit (crane_core.io._place)."""
    import crane_core.io as cio

    real = cio._place
    state = {"n": 0}

    def place(src, dst, *a, **kw):
        if state["n"] >= 0:
            state["n"] += 1
            if state["n"] == 2:
                state["n"] = -1
                if mode == "interrupt-move":
                    raise KeyboardInterrupt
                raise OSError(28, "No space left on device (simulated)")
        return real(src, dst, *a, **kw)

    with mock.patch.object(cio, "_place", place):
        yield


def _expect_existing(mode):
    def check(o):
        assert not o["staging"], o
        for via in ("api", "cli"):
            after = o[f"{via}_after"]
            assert after["notes.txt"] == OLD["notes.txt"]           # other files alone
            if mode == "success":
                assert o[f"{via}_replaced"] == ["motor_profile.csv", "plan.csv", "report.md"]
                assert "report.html" in after
                assert after["motor_profile.csv"].startswith("# format: laydown-opt")
            else:
                assert after == OLD and o[f"{via}_replaced"] == [], (via, after)
        if mode == "success":
            assert o["api"] == "success" and o["cli"] == 0
        elif mode == "fail":
            assert o["api"] == "success=False (plan)" and o["cli"] == 1
            assert "pivot force of at least 0.9 m g is impossible" in o["message"]
        elif mode == "interrupt-move":
            assert o["api"] == "KeyboardInterrupt" and o["cli"] == 130
            assert o["message"] == "laydown-opt plan: interrupted"
        else:
            assert o["api"] == "OSError" and o["cli"] == 2
            assert "No space left on device" in o["message"]
    return check


def _interrupt(where):
    """KeyboardInterrupt raised inside the pipeline at ``where``; no file, no staging."""
    def run(tmp):
        from laydown_opt import release as export
        from laydown_opt import report as lift_report
        from laydown_opt.config import load_task

        def boom(*a, **kw):
            raise KeyboardInterrupt

        target = {"verify": (export, "make_verified_profile"),
                  "write": (lift_report, "render_lift_plan")}[where]
        o = {}
        with _cached_ingot_plan(), mock.patch.object(*target, boom):
            o["api"] = _api_error(lambda: _pipeline(load_task(INGOT), tmp / "api"))[0]
            o["cli"], _, e = _lmain(["plan", str(INGOT), "-o", str(tmp / "cli")] + FAST)
        o["message"] = e.strip()
        o["files"] = _files(tmp / "api") + _files(tmp / "cli")
        o["staging"] = _staging_left(tmp / "api") + _staging_left(tmp / "cli")
        return o
    return run


def _expect_interrupt(o):
    assert o["api"] == "KeyboardInterrupt" and o["cli"] == 130, o
    assert o["message"] == "laydown-opt plan: interrupted"
    assert o["files"] == [] and o["staging"] == [], o


# ---- command-line values and their API counterparts
def _args(tool, argv, api_call, setup=None):
    def run(tmp):
        argv_ = [a.replace("{tmp}", str(tmp)) for a in argv]
        if setup is not None:
            setup(tmp)
        before = set(tmp.rglob("*"))
        rc, _, err = (_lmain if tool == L else _fmain)(argv_)
        api = _api_error(lambda: api_call(tmp)) if api_call else ("n/a", "")
        return {"api": api[0], "api_message": api[1], "cli": rc, "message": err.strip(),
                "created": _created(tmp, before)}
    return run


def _expect_arg(api_types, pattern):
    def check(o):
        assert o["cli"] == 2, o
        assert re.search(pattern, o["message"]), o
        assert o["api"] in api_types, o
        assert not [c for c in o["created"] if not c.endswith(".toml")], o
    return check


def _plan_rate(rate):
    def call(tmp):
        from laydown_opt.config import load_task

        _pipeline(load_task(INGOT), tmp / "o", control_rate_hz=rate)
    return call


def _plan_current(state):
    def call(tmp):
        from laydown_opt.config import load_task

        _pipeline(load_task(INGOT), tmp / "o", current_state=state)
    return call


def _sim(**kw):
    def call(tmp):
        from liftoff import load_scenario, simulate

        simulate(load_scenario(LIFT), **kw)
    return call


def _lift_out(kind):
    def run(tmp):
        from liftoff import load_scenario, simulate

        if kind == "under-file":
            (tmp / "file.txt").write_text("x\n")
            out = tmp / "file.txt" / "sub"
        else:
            out = tmp / "existing.txt"
            out.write_text("keep me\n")
        before = set(tmp.rglob("*"))
        res = simulate(load_scenario(LIFT), 0.5, output_rate_hz=100)
        api = _api_error(lambda: res.to_csv(out / "liftoff.csv"))
        rc, _, err = _fmain(["simulate", str(LIFT), "-o", str(out), "--t-end", "0.5",
                             "--rate", "100", "--no-animation"])
        return {"api": api[0], "api_message": api[1], "cli": rc, "message": err.strip(),
                "created": _created(tmp, before)}
    return run


def _empty_csv(tmp):
    (tmp / "empty.csv").write_text("")


def _check_empty_profile(tmp):
    from laydown_opt.drive.profile import read_profile_csv
    from laydown_opt.execution.commands import commands_of

    commands_of(read_profile_csv(tmp / "empty.csv"))


RUN_CASES = [
    # ---- absurd sizes that are valid configurations
    # ---- start outside the allowable band, impossible margins
    RunCase("theta-start-slip", "start outside band",
            "theta_start_deg = 4 (inside the config range, outside the static band)",
            _plan_run(sub("phi_end_deg = 90", "phi_end_deg = 90\ntheta_start_deg = 4")),
            _expect_failure("plan", r"start configuration .* violates the slip constraint")),
    RunCase("theta-start-side-pull", "start outside band",
            "theta_start_deg = -30 (beyond the 10 deg side pull)",
            _plan_run(sub("phi_end_deg = 90", "phi_end_deg = 90\ntheta_start_deg = -30")),
            _expect_failure("plan", r"violates the side_pull constraint")),
    RunCase("pivot-0.9", "start outside band", "min_pivot_force_fraction = 0.9 (impossible)",
            _plan_run(sub("min_pivot_force_fraction = 0.05", "min_pivot_force_fraction = 0.9")),
            _expect_failure("plan", r"pivot force of at least 0\.9 m g is impossible")),
    # ---- output location
    RunCase("out-unwritable", "output location", "unwritable output directory",
            _out_location("unwritable"), _expect_os_error,
            notes="checked before planning; chmod 0o500 parent, or a path under a regular "
                  "file when running as root"),
    RunCase("out-under-file", "output location", "-o file.txt/sub (parent is a file)",
            _out_location("under-file"), _expect_os_error),
    RunCase("out-is-file", "output location", "-o an existing regular file",
            _out_location("file"), _expect_os_error, notes="the file is left untouched"),
    RunCase("lo-out-under-file", "output location", "liftoff simulate -o file.txt/sub",
            _lift_out("under-file"),
            _expect_arg(("NotADirectoryError", "FileNotFoundError"), r"Not a directory")),
    RunCase("lo-out-is-file", "output location", "liftoff simulate -o an existing file",
            _lift_out("file"),
            _expect_arg(("NotADirectoryError", "FileNotFoundError", "FileExistsError"),
                        r"File exists|Not a directory")),
    # ---- existing output files
    RunCase("existing-success", "existing output", "earlier files in the output directory, "
            "run succeeds", _existing("success"), _expect_existing("success"),
            notes="plan.csv, motor_profile.csv, report.md replaced atomically (new inode); "
                  "other files kept"),
    RunCase("existing-fail", "existing output", "earlier files, task infeasible",
            _existing("fail"), _expect_existing("fail"), notes="every file untouched"),
    RunCase("existing-move-error", "existing output", "earlier files, disk error while "
            "moving the 2nd file into place", _existing("error-move"),
            _expect_existing("error-move"), notes="the first file is put back: all old"),
    # ---- interrupted runs
    RunCase("interrupt-verify", "interrupted run", "Ctrl-C (KeyboardInterrupt) during "
            "smoothing/verification", _interrupt("verify"), _expect_interrupt),
    RunCase("interrupt-write", "interrupted run", "Ctrl-C while the files are written "
            "(staging)", _interrupt("write"), _expect_interrupt),
    RunCase("interrupt-move", "interrupted run", "Ctrl-C while moving the files into place, "
            "earlier files present", _existing("interrupt-move"),
            _expect_existing("interrupt-move"), notes="earlier files put back: all old"),
    # ---- command-line values
    RunCase("rate-0.5", "absurd size", "--control-rate 0.5",
            _args(L, ["plan", str(INGOT), "-o", "{tmp}/o", "--control-rate", "0.5"],
                  _plan_rate(0.5)),
            _expect_arg(("ConfigError",), r"--control-rate = 0\.5 is invalid: must lie in "
                                          r"\[1, 10000\] Hz")),
    RunCase("rate-nan", "NaN", "--control-rate nan",
            _args(L, ["plan", str(INGOT), "-o", "{tmp}/o", "--control-rate", "nan"],
                  _plan_rate(float("nan"))),
            _expect_arg(("ConfigError",), r"--control-rate = nan is invalid")),
    RunCase("intervals-2", "zero", "--intervals 2",
            _args(L, ["plan", str(INGOT), "-o", "{tmp}/o", "--intervals", "2"],
                  lambda tmp: __import__("laydown_opt").SolverOptions(n_intervals=2)),
            _expect_arg(("ConfigError",), r"--intervals = 2 is invalid: must lie "
                                          r"in \[4, 2000\] \[solver\.n_intervals\]")),
    RunCase("max-margin-no-duration", "missing section", "--objective max_margin without "
            "--duration", _args(L, ["plan", str(INGOT), "-o", "{tmp}/o", "--objective",
                                    "max_margin"], None),
            _expect_arg(("n/a",), r"--duration = None is invalid: must be given")),
    RunCase("current-hoist-neg", "negative", "--current-trolley 0.87 --current-hoist -5",
            _args(L, ["plan", str(INGOT), "-o", "{tmp}/o", "--current-trolley", "0.87",
                      "--current-hoist", "-5"] + FAST, _plan_current({"x": 0.87, "l": -5.0})),
            _expect_arg(("ConfigError",), r"--current-hoist = -5\.0 is invalid: must be a "
                                          r"finite number > 0"),
            notes="was accepted: a pre-positioning move from a negative cable length "
                  "verified and written"),
    RunCase("current-trolley-nan", "NaN", "--current-trolley nan --current-hoist 2",
            _args(L, ["plan", str(INGOT), "-o", "{tmp}/o", "--current-trolley", "nan",
                      "--current-hoist", "2"] + FAST,
                  _plan_current({"x": float("nan"), "l": 2.0})),
            _expect_arg(("ConfigError",), r"--current-trolley = nan is invalid: must be a "
                                          r"finite number")),
    RunCase("missing-config", "missing section", "CONFIG does not exist",
            _args(L, ["plan", "{tmp}/nope.toml", "-o", "{tmp}/o"],
                  lambda tmp: __import__("laydown_opt").load_task(tmp / "nope.toml")),
            _expect_arg(("FileNotFoundError",), r"No such file or directory")),
    RunCase("config-is-dir", "wrong type", "CONFIG is a directory",
            _args(L, ["plan", "{tmp}", "-o", "{tmp}/o"],
                  lambda tmp: __import__("laydown_opt").load_task(tmp)),
            _expect_arg(("IsADirectoryError",), r"Is a directory")),
    RunCase("check-empty-csv", "missing section", "laydown-opt check with an empty "
            "PROFILE.csv", _args(L, ["check", str(INGOT), "{tmp}/empty.csv"],
                                 _check_empty_profile, setup=_empty_csv),
            _expect_arg(("ValueError",), r"empty\.csv: no column header line found")),
    RunCase("lo-t-end-nan", "NaN", "liftoff simulate --t-end nan",
            _args(F, ["simulate", str(LIFT), "-o", "{tmp}/o", "--t-end", "nan"],
                  _sim(t_end=float("nan"))),
            _expect_arg(("ValueError",), r"--t-end = nan is invalid: must lie in \(0, "
                                         r"100000\] \(s\)")),
    RunCase("lo-t-end-inf", "inf", "liftoff simulate --t-end inf",
            _args(F, ["simulate", str(LIFT), "-o", "{tmp}/o", "--t-end", "inf"],
                  _sim(t_end=math.inf)),
            _expect_arg(("ValueError",), r"--t-end = inf is invalid")),
    RunCase("lo-t-end-neg", "negative", "liftoff simulate --t-end -1",
            _args(F, ["simulate", str(LIFT), "-o", "{tmp}/o", "--t-end", "-1"],
                  _sim(t_end=-1.0)),
            _expect_arg(("ValueError",), r"--t-end = -1\.0 is invalid")),
    RunCase("lo-rate-zero", "zero", "liftoff simulate --rate 0",
            _args(F, ["simulate", str(LIFT), "-o", "{tmp}/o", "--rate", "0"],
                  _sim(t_end=1.0, output_rate_hz=0.0)),
            _expect_arg(("ValueError",), r"--output-rate = 0\.0 is invalid: must be a finite "
                                         r"number > 0 \(Hz\)")),
    RunCase("lo-rate-inf", "inf", "liftoff simulate --rate inf",
            _args(F, ["simulate", str(LIFT), "-o", "{tmp}/o", "--rate", "inf"],
                  _sim(t_end=1.0, output_rate_hz=math.inf)),
            _expect_arg(("ValueError",), r"--output-rate = inf is invalid")),
    RunCase("lo-t-end-1e5", "absurd size", "liftoff simulate --t-end 1e5 (the documented "
            "maximum, at 1 kHz: 1e8 samples)",
            _args(F, ["simulate", str(LIFT), "-o", "{tmp}/o", "--t-end", "1e5"], None),
            _expect_arg(("n/a",), r"--t-end = 100000\.0 is invalid: asks for 1e\+08 output "
                                  r"samples .* over the budget"),
            notes="was a bad_alloc abort; the budget is overridable (CRANE_BUDGET_MEMORY_GB)"),
    RunCase("lo-chunk-0", "zero", "liftoff sweep --chunk-size 0",
            _args(F, ["sweep", str(LIFT), "--grid", "offset=0,0.1", "--chunk-size", "0", "-o",
                      "{tmp}/o"], None),
            _expect_arg(("n/a",), r"--chunk-size = 0 is invalid: must lie in \[1, ")),
    RunCase("lo-scheduler-bad", "wrong type", "liftoff sweep --scheduler 'tcp://x:99999'",
            _args(F, ["sweep", str(LIFT), "--grid", "offset=0,0.1", "--scheduler",
                      "tcp://x:99999", "-o", "{tmp}/o"], None),
            _expect_arg(("n/a",), r"--scheduler = 'tcp://x:99999' is invalid: must be a Dask "
                                  r"scheduler address")),
    RunCase("lo-sweep-1e6", "absurd size", "liftoff sweep of 1e6 points",
            _args(F, ["sweep", str(LIFT), "--grid", "offset=0:1:1000", "--grid",
                      "hoist_speed=0.01:0.05:1000", "-o", "{tmp}/o"], None),
            _expect_arg(("n/a",), r"--grid = .* is invalid: asks for .* over the budget")),
    RunCase("envelope-step-1e-9", "absurd size", "laydown-opt envelope --step-deg 1e-9",
            _args(L, ["envelope", str(INGOT), "-o", "{tmp}/o", "--step-deg", "1e-9"], None),
            _expect_arg(("n/a",), r"--step-deg = 1e-09 is invalid: asks for .* envelope rows")),
    RunCase("check-seed-neg", "negative", "laydown-opt check --seed -1",
            _args(L, ["check", str(INGOT), "{tmp}/empty.csv", "--seed", "-1"], None,
                  setup=_empty_csv),
            _expect_arg(("n/a",), r"--seed = -1 is invalid: must lie in \[0, ")),
    RunCase("wait-neg", "negative", "laydown-opt plan --wait -1",
            _args(L, ["plan", str(INGOT), "-o", "{tmp}/o", "--wait", "-1"], None),
            _expect_arg(("n/a",), r"--wait = -1\.0 is invalid: must lie in \[0, 1e6\] s")),
    RunCase("lo-rate-tiny", "absurd size", "liftoff simulate --rate 1e-6 --t-end 1",
            _args(F, ["simulate", str(LIFT), "-o", "{tmp}/o", "--rate", "1e-6", "--t-end",
                      "1"], _sim(t_end=1.0, output_rate_hz=1e-6)),
            _expect_arg(("ValueError",), r"at least one output interval")),
]
"""Run-level bad inputs (each is one test through the API and the CLI)."""


# ============================================================ tests
def _cli_capsys(capsys):
    def run(fn, argv):
        capsys.readouterr()
        rc = fn(argv)
        c = capsys.readouterr()
        return rc, c.out, c.err
    return run


@pytest.mark.parametrize("case", CONFIG_CASES, ids=[c.id for c in CONFIG_CASES])
def test_bad_config_names_the_key_through_api_and_cli(case, tmp_path, capsys):
    o = run_config_case(case, tmp_path, cli=_cli_capsys(capsys))
    assert o["api"] == "ConfigError", o
    assert re.search(case.match, o["message"]), o["message"]
    for cmd, (rc, _, err) in o["cli"].items():
        assert rc == 2, (cmd, err)
        prog = "laydown-opt" if case.tool == L else "liftoff"
        assert err == f"{prog} {cmd}: error: {o['message']}\n", (cmd, err)
    assert o["created"] == [], o["created"]


@pytest.mark.parametrize("case", [pytest.param(c, id=c.id, marks=[pytest.mark.slow] * c.slow)
                                  for c in RUN_CASES])
def test_bad_run_input_fails_cleanly_through_api_and_cli(case, tmp_path):
    case.expect(case.run(tmp_path))


def test_catalogue_covers_the_issue_categories():
    cats = {c.category for c in CONFIG_CASES} | {c.category for c in RUN_CASES}
    assert cats >= {"missing section", "extra section", "misspelt key", "wrong type", "NaN",
                    "inf", "zero", "negative", "absurd size", "start outside band",
                    "output location", "existing output", "interrupted run"}
    ids = [c.id for c in CONFIG_CASES] + [c.id for c in RUN_CASES]
    assert len(ids) == len(set(ids))

"""Fault suite (issue 16, items 1, 4, 6 and 7 of the defects): bad input is exit 2 with one
short line, never a traceback or a hang; work over the budget is refused before it starts;
nothing non-finite is ever written.

Each case runs the real command in a subprocess with a timeout (a FIFO used to block for
ever), in its own temporary directory, and asserts the exit code, that stderr is one line
naming the key or flag, and that no output appeared.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
INGOT = ROOT / "examples" / "ingot.toml"
LIFT = ROOT / "examples" / "liftoff_offcentre.toml"
FAST = ["--intervals", "20", "--monte-carlo", "0", "--no-execution-check", "--no-figures", "-q"]


def _run(tool, *argv, timeout=60, env=None):
    mod = "laydown_opt" if tool == "laydown-opt" else "liftoff.cli"
    return subprocess.run([sys.executable, "-m", mod, *map(str, argv)], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT,
                          env={**os.environ, **(env or {})})


def _one_line(r, *words):
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr[:2000]
    assert "Traceback" not in r.stderr
    assert len(lines[0]) < 600, len(lines[0])
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def _bad_config(tmp: Path, kind: str) -> Path:
    p = tmp / "task.toml"
    text = INGOT.read_text()
    if kind == "401_digit_integer":
        p.write_text(text.replace("mass = ", "mass = " + "9" * 401 + "\n# mass = ", 1))
    elif kind == "latin1_comment":
        p.write_bytes(text.encode() + "# Gewicht: 12 t, Länge\n".encode("latin-1"))
    elif kind == "nested_2000":
        p.write_text(text + "deep = " + "[" * 2000 + "]" * 2000 + "\n")
    elif kind == "unknown_key_50MB":
        with p.open("w") as fh:
            fh.write(text + '\n[payload2]\nnote = "')
            fh.write("x" * 50_000_000)
            fh.write('"\n')
    elif kind == "dev_zero":
        return Path("/dev/zero")
    elif kind == "fifo":
        os.mkfifo(p)
    return p


PARSING = {"401_digit_integer": "payload.mass", "latin1_comment": "UTF-8",
           "nested_2000": "nested", "unknown_key_50MB": "at most",
           "dev_zero": "regular file", "fifo": "regular file"}


@pytest.mark.parametrize("kind", list(PARSING))
@pytest.mark.parametrize("tool", ["laydown-opt", "liftoff"])
def test_parsing_edge_case_is_one_short_line_exit_2(tmp_path, kind, tool):
    cfg = _bad_config(tmp_path, kind)
    out = tmp_path / "out"
    if tool == "laydown-opt":
        r = _run(tool, "plan", cfg, "-o", out, *FAST, timeout=30)
    else:
        if kind not in ("dev_zero", "fifo", "latin1_comment", "unknown_key_50MB"):
            pytest.skip("the liftoff example has other keys; the reader is the same")
        r = _run(tool, "simulate", cfg, "-o", out, "--t-end", "0.1", timeout=30)
    assert r.returncode == 2, r.stderr[:2000]
    _one_line(r, PARSING[kind])
    assert not out.exists()


# ----------------------------------------------------------------- option values
OPTIONS = [
    ("liftoff", ["sweep", LIFT, "--grid", "offset=0,0.1", "--chunk-size", "0", "--t-end", "0.1"],
     "--chunk-size"),
    ("liftoff", ["sweep", LIFT, "--grid", "offset=0,0.1", "--scheduler", "tcp://host:99999",
                 "--t-end", "0.1"], "--scheduler"),
    ("liftoff", ["sweep", LIFT, "--grid", "offset=0,0.1", "--scheduler", "not an address",
                 "--t-end", "0.1"], "--scheduler"),
    ("laydown-opt", ["plan", INGOT, *FAST, "--wait", "-1"], "--wait"),
]


@pytest.mark.parametrize("tool, argv, flag", OPTIONS, ids=[o[2] + str(i)
                                                           for i, o in enumerate(OPTIONS)])
def test_bad_option_value_is_one_line_exit_2(tmp_path, tool, argv, flag):
    r = _run(tool, *argv, "-o", tmp_path / "out")
    assert r.returncode == 2, r.stderr[:2000]
    _one_line(r, flag)
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------- bounded work
def _limits_1e6(tmp: Path) -> Path:
    import re

    p = tmp / "slow.toml"
    text = INGOT.read_text()
    text = re.sub(r"(max_velocity\s*=\s*)[0-9.eE+-]+", r"\g<1>1e-6", text)
    p.write_text(text)
    return p


BUDGET = [
    ("laydown-opt", lambda t: ["plan", _limits_1e6(t), *FAST], "limits."),
    ("laydown-opt", lambda t: ["envelope", INGOT, "--step-deg", "1e-9"], "--step-deg"),
    ("liftoff", lambda t: ["simulate", LIFT, "--t-end", "1e5"], "--t-end"),
    ("liftoff", lambda t: ["sweep", LIFT, "--grid", "offset=0:1:1000", "--grid",
                           "hoist_speed=0.01:0.05:1000", "--t-end", "5"], "--grid"),
]


@pytest.mark.parametrize("tool, argv, key", BUDGET, ids=[b[2] for b in BUDGET])
def test_work_over_the_budget_is_refused_before_it_starts(tmp_path, tool, argv, key):
    r = _run(tool, *argv(tmp_path), "-o", tmp_path / "out", timeout=60)
    assert r.returncode == 2, r.stderr[:2000]
    line = _one_line(r, key, "budget")
    assert "CRANE_BUDGET" in line                   # says how to override it
    assert not (tmp_path / "out").exists()


def test_the_budget_is_overridable(tmp_path):
    # a sweep of 2 short points fits; with a tiny budget it is refused, naming the variable
    argv = ["sweep", LIFT, "--grid", "offset=0,0.1", "--t-end", "0.2", "--workers", "1",
            "-o", tmp_path / "out", "--no-progress"]
    r = _run("liftoff", *argv, env={"CRANE_BUDGET_HOURS": "1e-9"})
    assert r.returncode == 2 and "CRANE_BUDGET_HOURS" in r.stderr
    r = _run("liftoff", *argv)
    assert r.returncode == 0, r.stderr


# ----------------------------------------------------------------- nothing non-finite
@pytest.mark.parametrize("drives, key", [("hoist_drum_diameter = 0.5\nhoist_gear_ratio = 1e308",
                                          "drives.hoist_gear_ratio"),
                                         ("hoist_drum_diameter = 1e-300",
                                          "drives.hoist_drum_diameter")])
def test_drive_values_outside_physical_ranges_are_refused(tmp_path, drives, key):
    p = tmp_path / "t.toml"
    p.write_text(INGOT.read_text() + f"\n[drives]\n{drives}\n")
    r = _run("laydown-opt", "plan", p, "-o", tmp_path / "out", *FAST)
    assert r.returncode == 2
    _one_line(r, key, "must lie in")
    assert not (tmp_path / "out").exists()


def test_motor_speed_over_the_stated_maximum_writes_nothing(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(INGOT.read_text() + "\n[drives]\nhoist_drum_diameter = 0.5\n"
                 "hoist_gear_ratio = 50\nhoist_motor_max_rpm = 10\n")
    r = _run("laydown-opt", "plan", p, "-o", tmp_path / "out", *FAST, timeout=120)
    assert r.returncode == 1, r.stderr
    assert "hoist_motor_rpm" in r.stderr and "exceeds the stated maximum" in r.stderr
    assert not (tmp_path / "out").exists()


def test_every_number_written_is_finite(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(INGOT.read_text() + "\n[drives]\nhoist_drum_diameter = 0.5\n"
                 "hoist_gear_ratio = 20\ntrolley_wheel_diameter = 0.3\n")
    r = _run("laydown-opt", "plan", p, "-o", tmp_path / "out", *FAST, timeout=120)
    assert r.returncode == 0, r.stderr
    for f in (tmp_path / "out").glob("*.csv"):
        for line in f.read_text().splitlines():
            if line.startswith("#"):
                assert "NaN" not in line and "Infinity" not in line, (f.name, line[:200])
                continue
            cells = line.split(",")
            assert not any(c.strip().lower() in ("nan", "inf", "-inf") for c in cells), f


def test_failed_liftoff_simulation_writes_nothing(tmp_path, monkeypatch):
    """An integrator failure (injected: CVODES with a step limit it cannot meet) is exit 1
    and no liftoff.csv of NaN, no metrics.json with bare NaN."""
    script = tmp_path / "fail.py"
    script.write_text(
        "import sys\n"
        "import liftoff.cli as c\n"
        "real = c.simulate\n"
        "def broken(*a, **k):\n"
        "    r = real(*a, **k)\n"
        "    r.success, r.message = False, 'injected: CVODES failed at t = 0.01'\n"
        "    return r\n"
        "c.simulate = broken\n"
        "sys.exit(c.main(sys.argv[1:]))\n")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, script, "simulate", LIFT, "-o", out, "--t-end", "0.2",
                        "--no-animation"], capture_output=True, text=True, timeout=120,
                       cwd=ROOT)
    assert r.returncode == 1, r.stderr
    assert "integrator failed" in r.stderr and "nothing written" in r.stderr
    assert not out.exists()


def test_strict_json_and_finite_guards_refuse_nan():
    from crane_core.io import NonFiniteError, dumps_strict, require_finite

    with pytest.raises(NonFiniteError, match=r"\$\.metrics\.peak"):
        dumps_strict({"metrics": {"peak": math.nan}}, "metrics.json")
    with pytest.raises(NonFiniteError, match="column b is inf at row 1"):
        require_finite(["a", "b"], [[1.0, 2.0], [3.0, math.inf]], "x.csv")
    with pytest.raises(NonFiniteError, match="exceeds the stated maximum 10"):
        require_finite(["rpm"], [[5.0], [11.0]], "x.csv", {"rpm": 10.0})

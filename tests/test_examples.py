"""The numbered runnable examples (examples/0N_*.py) run as a user would run them, in a
fresh interpreter; each prints a ``RESULT key=value ...`` line, held here against a
physical relation that would be false if the example (or the API it shows) were wrong."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("0*.py"))


def _run(name: str, *args: str) -> dict:
    path = ROOT / "examples" / name
    out = subprocess.run([sys.executable, str(path), *args], cwd=ROOT, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    vals = {}
    for item in line.split()[1:]:
        k, _, v = item.partition("=")
        try:
            vals[k] = float(v)
        except ValueError:
            vals[k] = {"True": True, "False": False}.get(v, v)
    return vals


def test_every_example_is_numbered_short_and_tested():
    names = [p.name for p in EXAMPLES]
    assert [n[:2] for n in names] == [f"{i:02d}" for i in range(1, len(names) + 1)]
    assert len(names) >= 6
    for p in EXAMPLES:
        assert len(p.read_text().splitlines()) <= 40, p.name
        assert f'"{p.name}"' in Path(__file__).read_text(), p.name


def test_01_plan_is_no_faster_than_the_kinematic_bound():
    r = _run("01_plan_ingot.py")
    assert r["success"] is True
    assert r["duration_s"] >= r["lower_bound_s"] * (1 - 1e-9)


def test_02_exported_profile_is_verified_with_a_non_negative_margin(tmp_path):
    r = _run("02_verified_profile.py", str(tmp_path))
    assert r["verified"] is True and r["worst_margin"] >= 0.0
    rows = (tmp_path / "motor_profile.csv").read_text().splitlines()
    assert sum(1 for ln in rows if ln and not ln.startswith("#")) - 1 == r["samples"]


def test_03_numeric_envelope_matches_the_closed_form():
    r = _run("03_envelope.py")
    assert abs(r["theta_max_numeric_deg"] - r["theta_max_closed_form_deg"]) < 0.05


def test_04_execution_verdict_follows_the_slip_limit():
    r = _run("04_execution_check.py")
    assert r["passed"] is (r["slip_mm"] < 1.0)
    assert 0.0 < r["peak_tension_N"]


@pytest.mark.slow
def test_05_liftoff_slides_towards_the_hook_and_lifts():
    r = _run("05_liftoff.py")
    assert r["success"] is True
    assert 0.0 < r["liftoff_time_s"] < 30.0
    assert 0.0 < r["slide_m"] < r["offset_m"]        # dragged towards, never past, the hook


@pytest.mark.slow
def test_06_hazard_map_covers_the_grid():
    r = _run("06_hazard_map.py")
    assert r["scenarios"] == 6 and r["failed"] == 0
    assert 0.0 <= r["max_slide_m"] < 0.2             # no payload slides beyond its offset

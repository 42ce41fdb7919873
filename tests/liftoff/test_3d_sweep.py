"""Hazard chart over the offset plane (issue 15, items 5-6)."""

import csv
import math
from pathlib import Path

import pytest

from liftoff.spatial import load_scenario3d
from liftoff.spatial.sweep import hazard_sweep, main

DIAGONAL = Path(__file__).resolve().parents[2] / "examples" / "liftoff_diagonal.toml"


@pytest.mark.slow
def test_hazard_sweep_same_on_processes_and_slide_follows_the_offset(tmp_path):
    base = load_scenario3d(DIAGONAL)
    kw = dict(magnitudes=[0.4, 0.8], directions_deg=[0.0, 30.0, 90.0], hoist_speeds=[0.05],
              t_end=12.0, output_rate_hz=50.0)
    serial = hazard_sweep(base, workers=1, **kw)
    pooled = hazard_sweep(base, workers=2, **kw)
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_time_s"}  # noqa: E731
                          for r in rows]
    assert strip(serial.rows) == strip(pooled.rows)
    assert all(r["status"] == "ok" for r in serial.rows)
    for r in serial.rows:
        # the uncontrolled drag runs along the offset, most of the way to below the hook
        d = math.degrees(math.atan2(r["slide_z_m"], r["slide_x_m"]))
        assert abs(d - r["direction_deg"]) < 2.0
        assert 0.6 < r["slide_fraction"] < 1.0
    # a larger offset slides further in every direction
    for dd in kw["directions_deg"]:
        a, b = (next(r["slide_distance_m"] for r in serial.rows
                     if r["magnitude_m"] == m and r["direction_deg"] == dd) for m in (0.4, 0.8))
        assert b > a


def test_hazard_cli_writes_table_and_charts(tmp_path):
    out = tmp_path / "hz"
    rc = main([str(DIAGONAL), "-o", str(out), "--magnitude", "0.5", "--direction", "0,90",
               "--hoist-speed", "0.1", "--t-end", "3", "--output-rate", "20", "--workers", "1"])
    assert rc == 0
    assert {p.name for p in out.iterdir()} == {"hazard3d.csv", "hazard3d_slide.png",
                                               "hazard3d_swing.png"}
    rows = list(csv.DictReader(open(out / "hazard3d.csv")))
    assert len(rows) == 2 and {r["direction_deg"] for r in rows} == {"0", "90"}
    assert main([str(DIAGONAL), "-o", str(out), "--magnitude", "a:b"]) == 2

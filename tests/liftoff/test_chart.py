"""The rigger's hazard chart: its rope-angle axis, thresholds, safe region and CLI."""

import csv
import math

import numpy as np
import pytest

from liftoff import ConfigError, cli
from liftoff.chart import CHART_METRICS, HazardThresholds, hazard_sweep, safe_mask
from liftoff.dynamics import _initial_geometry, rope_drop, static_leg_tension
from liftoff.sweep import apply_values

RUN = {}


def small_chart(sc):
    if "res" not in RUN:
        RUN["res"] = hazard_sweep(sc, [0.0, 6.0], [0.05], workers=1, t_end=15.0,
                                  output_rate_hz=100, progress=False)
    return RUN["res"]


@pytest.mark.parametrize("angle", [0.5, 2.0, -4.0, 16.0])
def test_rope_angle_sets_the_offset_through_the_rope_height(paper_scenario, angle):
    sc = apply_values(paper_scenario, {"rope_angle_deg": angle})
    assert sc.offset / rope_drop(sc) == pytest.approx(math.tan(math.radians(angle)), rel=1e-9)
    # the hoist rope starts at that angle (hook above the load's centre, trolley at 0)
    _, _, phi0, _ = _initial_geometry(sc)
    assert -math.degrees(phi0) == pytest.approx(angle, abs=1e-9)
    # and the rope height follows the other swept values (a longer sling, a lower hook)
    sc2 = apply_values(paper_scenario, {"rope_angle_deg": angle, "rigging_length": 1.6})
    assert rope_drop(sc2) < rope_drop(sc)
    assert sc2.offset / rope_drop(sc2) == pytest.approx(math.tan(math.radians(angle)))


def test_rope_angle_bad_values_name_the_axis(paper_scenario):
    with pytest.raises(ConfigError, match=r"rope_angle_deg.*\[-60, 60\]"):
        apply_values(paper_scenario, {"rope_angle_deg": 75.0})
    with pytest.raises(ConfigError, match="rope_angle_deg.*offset"):
        apply_values(paper_scenario, {"rope_angle_deg": 2.0, "offset": 0.5})
    with pytest.raises(ConfigError, match=r"chart\.threshold\.slide_m = -0\.1"):
        HazardThresholds(slide_m=-0.1)
    with pytest.raises(ConfigError, match=r"chart\.threshold\.rigging_factor = 0\.9"):
        HazardThresholds(rigging_factor=0.9)
    with pytest.raises(ConfigError, match=r"chart\.threshold\.speed.*valid: slide_m"):
        HazardThresholds.from_dict({"speed": 1.0})


def test_centred_lift_is_safe_and_a_6_deg_lift_is_not(paper_scenario):
    res = small_chart(paper_scenario)
    rows = {r["rope_angle_deg"]: r for r in res.rows}
    c, far = rows[0.0], rows[6.0]
    assert c["status"] == far["status"] == "ok"
    # centred: nothing slides, swings or tips, and the sling carries the static tension
    assert c["slide_distance_m"] < 1e-6 and c["swing_after_liftoff_m"] < 1e-6
    assert c["max_tilt_deg"] < 1e-6 and c["peak_drag_speed_m_s"] < 1e-6
    # (above 1 only by picking the load up at 0.05 m/s: the sling damper and the ramp)
    assert 1.0 <= c["rigging_dynamic_factor"] < 1.1
    assert c["peak_rigging_tension_N"] == pytest.approx(
        c["rigging_dynamic_factor"] * static_leg_tension(paper_scenario), rel=1e-9)
    # 6 deg (offset 0.44 m): it is dragged and swings well past 10 cm
    assert far["offset_m"] == pytest.approx(rope_drop(paper_scenario) * math.tan(
        math.radians(6.0)), rel=1e-9)
    assert far["slide_distance_m"] > 0.1 and far["swing_after_liftoff_m"] > 0.1
    th = HazardThresholds()
    safe = safe_mask(res, th)
    assert safe.shape == (1, 2) and safe[0, 0] and not safe[0, 1]
    # the mask is the conjunction of the thresholds, row by row
    for r in res.rows:
        ok = all(r[col] is not None and r[col] <= getattr(th, tf)
                 for col, tf, *_ in CHART_METRICS)
        assert safe[0, [0.0, 6.0].index(r["rope_angle_deg"])] == ok
    # a looser slide/speed/swing/ground threshold cannot make a cell unsafe
    loose = HazardThresholds(slide_m=5, drag_speed_m_s=5, swing_m=5, tilt_deg=60,
                             rigging_factor=50, ground_factor=500)
    assert safe_mask(res, loose).all()


def test_cli_chart_writes_the_figure_and_its_table(example_path, tmp_path, capsys):
    out = tmp_path / "chart"
    rc = cli.main(["chart", str(example_path), "-o", str(out), "--angles", "1,3",
                   "--speeds", "0.05", "--workers", "1", "--t-end", "12", "--no-progress",
                   "--threshold", "swing_m=0.2"])
    assert rc == 0
    assert (out / "hazard_chart.png").stat().st_size > 10_000
    with open(out / "hazard_chart.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["rope_angle_deg"]) for r in rows] == [1.0, 3.0]
    offs = np.array([float(r["offset_m"]) for r in rows])
    assert offs[1] / offs[0] == pytest.approx(math.tan(math.radians(3)) / math.tan(
        math.radians(1)), rel=1e-9)
    assert "cells safe" in capsys.readouterr().out
    assert cli.main(["chart", str(example_path), "-o", str(out), "--threshold",
                     "slide_m=-1"]) == 2

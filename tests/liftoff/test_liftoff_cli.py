"""The ``liftoff simulate`` CLI and the result's outputs (CSV, metrics.json, figures, GIF)."""

import csv
import json

import numpy as np
import pytest
from PIL import Image

from liftoff import cli, simulate
from liftoff.result import CSV_COLUMNS, contact_intervals

COLUMNS = ("t_s, payload_x_m, payload_y_m, payload_tilt_deg, corner_c_x_m, corner_c_y_m, "
           "corner_d_x_m, corner_d_y_m, normal_c_N, normal_d_N, friction_c_N, friction_d_N, "
           "rigging_1_N, rigging_2_N, hook_x_m, hook_y_m, hoist_angle_deg, trolley_x_m"
           ).split(", ")


def test_simulate_writes_csv_metrics_and_figures(tmp_path, example_path, capsys):
    out = tmp_path / "lo"
    rc = cli.main(["simulate", str(example_path), "-o", str(out), "--rate", "100",
                   "--t-end", "16", "--no-animation"])
    assert rc == 0
    with open(out / "liftoff.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == COLUMNS
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (1601, 18)
    np.testing.assert_allclose(data[:, 0], np.linspace(0, 16, 1601))
    assert data[0, 1] == pytest.approx(-1.2)                    # payload_x starts at -offset
    assert np.all(data[:, 8:10] >= 0) and np.all(data[:, 12:14] >= 0)
    doc = json.loads((out / "metrics.json").read_text())
    m = doc["metrics"]
    assert 10 < m["liftoff_time_s"] < 13.5
    assert doc["scenario"]["offset"] == 1.2
    assert doc["events"][0]["kind"] == "slip_onset"
    for k in ("slide_distance_m", "max_tilt_after_liftoff_deg",
              "max_hoist_angle_after_liftoff_deg", "peak_rigging_tension_N",
              "peak_ground_force_N", "impacts_after_liftoff", "last_contact_time_s",
              "contact_timeline"):
        assert k in m
    for name in ("fig8_corner_x", "fig9_corner_y", "fig10_contacts"):
        with Image.open(out / f"{name}.png") as im:
            assert im.size[0] > 500
    assert not (out / "liftoff.gif").exists()
    assert "liftoff_time_s" in capsys.readouterr().out


def test_gif_animation(tmp_path, paper_scenario):
    res = simulate(paper_scenario, 2.0, output_rate_hz=50)
    paths = res.plot(tmp_path, animation=True)
    with Image.open(paths["animation"]) as im:
        assert im.format == "GIF" and im.n_frames >= 10


def test_bad_config_exits_2_with_the_key(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text("[liftoff]\noffset = 1.2\n[liftoff.ground]\nstiffness = -1\n")
    rc = cli.main(["simulate", str(p), "-o", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "liftoff.ground.stiffness = -1" in err
    assert not (tmp_path / "o" / "liftoff.csv").exists()


def test_subcommand_is_required(capsys):
    with pytest.raises(SystemExit):
        cli.main([])


def test_csv_columns_match_the_issue():
    assert [c for c, _, _ in CSV_COLUMNS] == COLUMNS


def test_contact_intervals_are_interpolated():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    y = np.array([-1.0, 1.0, 1.0, -1.0, -1.0])
    assert contact_intervals(t, y) == [(0.0, 0.5), (2.5, 4.0)]


def test_bad_simulate_arguments(paper_scenario):
    with pytest.raises(ValueError, match="method"):
        simulate(paper_scenario, 1.0, method="rk45")
    with pytest.raises(ValueError, match="t_end"):
        simulate(paper_scenario, -1.0)
    with pytest.raises(ValueError, match="initial_state"):
        simulate(paper_scenario, 1.0, initial_state=[0.0, 1.0])

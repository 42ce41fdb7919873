"""`liftoff simulate` on a 3-D config (offset = [x, z]): files, units, refusal (issue 15, 5)."""

import csv
import json
from pathlib import Path

import numpy as np

from liftoff.cli import main

DIAGONAL = Path(__file__).resolve().parents[2] / "examples" / "liftoff_diagonal.toml"


def test_simulate_writes_the_3d_outputs(tmp_path, capsys):
    out = tmp_path / "diag"
    rc = main(["simulate", str(DIAGONAL), "-o", str(out), "--t-end", "2", "--output-rate",
               "100"])
    assert rc == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"liftoff3d.csv", "metrics.json", "top_view.png", "side_views.png",
                     "corner_heights.png", "liftoff3d.gif"}
    with open(out / "liftoff3d.csv") as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    # every column carries its unit; the attitude is roll/pitch/yaw in degrees
    assert all(h.rsplit("_", 1)[-1] in ("s", "m", "deg", "N") for h in head)
    for k in ("roll_deg", "pitch_deg", "yaw_deg", "corner_cp_height_m", "normal_dm_N",
              "sling_2m_N", "hook_z_m"):
        assert k in head
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (201, len(head)) and np.all(np.isfinite(data))
    # resting at t = 0: the four normal forces carry the payload's weight and the sling's
    # vertical pull (hook hanging on its rope); weight 392 N, so between 350 and 393 N
    n0 = sum(data[0, head.index(f"normal_{c}_N")] for c in ("cp", "cm", "dp", "dm"))
    assert 350.0 < n0 < 40 * 9.81 + 1e-6
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["scenario"]["offset"] == [0.85, 0.85]
    summary = json.loads(capsys.readouterr().out.split("\nwrote")[0])
    assert summary["liftoff_time_s"] is None             # 2 s is still the drag phase


def test_bad_method_for_3d_names_the_flag(tmp_path, capsys):
    rc = main(["simulate", str(DIAGONAL), "-o", str(tmp_path / "x"), "--method",
               "scipy-radau", "--t-end", "1"])
    assert rc == 2
    assert "--method" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_bad_3d_key_names_it(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[liftoff]\noffset = [0.5, 0.5]\n[liftoff.rigging]\nlegs = 3\n")
    rc = main(["simulate", str(cfg), "-o", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "liftoff.rigging.legs" in err and "2 or 4" in err


def test_failed_integration_writes_nothing(tmp_path, monkeypatch, capsys):
    import liftoff.spatial.cli as c

    real = c.simulate3d

    def failing(*a, **k):
        r = real(*a, **k)
        r.success, r.message = False, "cvodes failed: forced by the test"
        r.states[1:] = np.nan
        return r

    monkeypatch.setattr(c, "simulate3d", failing)
    rc = main(["simulate", str(DIAGONAL), "-o", str(tmp_path / "y"), "--t-end", "0.5",
               "--no-animation"])
    assert rc == 1
    assert not (tmp_path / "y").exists()
    assert "nothing written" in capsys.readouterr().err


def test_scalar_offset_config_still_runs_the_2d_model(tmp_path):
    cfg = tmp_path / "two.toml"
    cfg.write_text("[liftoff]\noffset = 0.4\nt_end = 1.0\n")
    rc = main(["simulate", str(cfg), "-o", str(tmp_path / "o"), "--no-animation"])
    assert rc == 0
    assert (tmp_path / "o" / "liftoff.csv").exists()
    assert not (tmp_path / "o" / "liftoff3d.csv").exists()

"""End-to-end tests of ``laydown-opt plan`` and :func:`laydown_opt.pipeline.plan_and_export`."""

import json
import math

import numpy as np
import pytest

from laydown_opt import load_task
from laydown_opt.cli import main
from laydown_opt.config import G
from laydown_opt.planner.plan import PROFILE_COLUMNS


def read_csv(path):
    meta, header, rows = {}, None, []
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            k, _, v = line[1:].partition(":")
            meta[k.strip()] = v.strip()
        elif header is None:
            header = line.split(",")
        else:
            rows.append([float(c) if c else np.nan for c in line.split(",")])
    return meta, header, np.array(rows)


def replay(task, header, data):
    """Independent check of exported samples: geometry and statics/dynamics written here.

    Velocities and accelerations are checked against finite differences of the positions,
    and the forces recomputed from the closure (eq. 8) and the Newton-Euler equations of a
    rod pinned at O, with phi_dot, phi_ddot from differentiating phi numerically.
    """
    col = {h: data[:, i] for i, h in enumerate(header)}
    t, x, l = col["t_s"], col["trolley_pos_m"], col["hoist_len_m"]
    p, H = task.payload, task.crane.trolley_height
    L, d, I, m = p.length, p.com_distance, p.inertia_about_pivot, p.mass
    # stable-branch angles from the law of cosines
    D = np.hypot(x, H)
    phi = np.arctan2(x, H) + np.arccos((L**2 + D**2 - l**2) / (2 * L * D))
    theta = np.arctan2(x - L * np.sin(phi), H - L * np.cos(phi))
    np.testing.assert_allclose(np.radians(col["phi_deg"]), phi, atol=1e-6)
    np.testing.assert_allclose(np.radians(col["theta_deg"]), theta, atol=1e-6)
    dt = np.diff(t)
    np.testing.assert_allclose(np.diff(x) / dt, 0.5 * (col["trolley_vel_mps"][1:]
                                                      + col["trolley_vel_mps"][:-1]), atol=1e-4)
    np.testing.assert_allclose(np.diff(l) / dt, 0.5 * (col["hoist_vel_mps"][1:]
                                                      + col["hoist_vel_mps"][:-1]), atol=1e-4)
    phid = np.gradient(phi, t)
    phidd = np.gradient(phid, t)
    T = (m * G * d * np.sin(phi) - I * phidd) / (L * np.sin(phi - theta))
    Fi = m * d * (phidd * np.cos(phi) - phid**2 * np.sin(phi)) - T * np.sin(theta)
    Fj = m * G - m * d * (phidd * np.sin(phi) + phid**2 * np.cos(phi)) - T * np.cos(theta)
    mg = m * G
    inner = slice(2, -2)  # one-sided differences at the ends
    np.testing.assert_allclose(col["tension_N"][inner], T[inner], atol=2e-3 * mg)
    np.testing.assert_allclose(col["pivot_fi_N"][inner], Fi[inner], atol=2e-3 * mg)
    np.testing.assert_allclose(col["pivot_fj_N"][inner], Fj[inner], atol=2e-3 * mg)
    mg_ = task.margins
    assert np.all(np.abs(Fi) <= mg_.friction_utilisation * p.mu_static * Fj + 2e-3 * mg)
    assert np.all(Fj >= mg_.min_pivot_force_fraction * mg - 2e-3 * mg)
    assert np.all(T >= mg_.min_tension_fraction * mg - 2e-3 * mg)
    assert np.all(np.abs(theta) <= task.limits.side_pull + 1e-9)
    lim = task.limits
    for v, a, al in (("trolley_vel_mps", "trolley_acc_mps2", lim.trolley),
                     ("hoist_vel_mps", "hoist_acc_mps2", lim.hoist)):
        assert np.abs(col[v]).max() <= al.max_velocity * (1 + 1e-9)
        assert np.abs(col[a]).max() <= al.max_acceleration * (1 + 1e-9)
        jerk = np.diff(col[a]) / dt
        assert np.abs(jerk).max() <= al.max_jerk * (1 + 1e-6)
    # boundary states: from phi_start at rest to phi_end at rest
    assert math.degrees(phi[0]) == pytest.approx(math.degrees(task.laydown.phi_start), abs=1e-3)
    assert math.degrees(phi[-1]) == pytest.approx(math.degrees(task.laydown.phi_end), abs=0.05)
    for k in ("trolley_vel_mps", "hoist_vel_mps", "trolley_acc_mps2", "hoist_acc_mps2"):
        assert abs(col[k][0]) < 1e-9 and abs(col[k][-1]) < 1e-6


@pytest.mark.parametrize("example", ["ingot", "wooden_box"])
def test_plan_cli_writes_a_verified_profile_that_replays(example, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["plan", f"examples/{example}.toml", "-o", str(out), "--no-figures",
               "--intervals", "40"])
    assert rc == 0, capsys.readouterr().err
    task = load_task(f"examples/{example}.toml")
    assert sorted(p.name for p in out.iterdir()) == ["motor_profile.csv", "plan.csv",
                                                      "report.html", "report.md"]
    meta, header, data = read_csv(out / "motor_profile.csv")
    assert header == PROFILE_COLUMNS
    assert np.allclose(np.diff(data[:, 0]), 1.0 / task.output.control_rate_hz)
    assert task.task_hash() in " ".join(meta.values())
    replay(task, header, data)
    _, pheader, pdata = read_csv(out / "plan.csv")
    assert pheader == PROFILE_COLUMNS
    # the exported profile follows the plan: duration overhead below 2 %
    assert data[-1, 0] <= pdata[-1, 0] * 1.02
    report = (out / "report.md").read_text()
    assert "lower bound" in report and "passed" in report
    printed = capsys.readouterr().out
    assert "verification" in printed and "passed" in printed


def test_infeasible_task_exits_nonzero_and_writes_nothing(tmp_path, capsys):
    cfg = tmp_path / "tension.toml"
    cfg.write_text(open("examples/ingot.toml").read().replace(
        "min_tension_fraction = 0.05", "min_tension_fraction = 0.6"))
    out = tmp_path / "out"
    rc = main(["plan", str(cfg), "-o", str(out), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "tension of at least 0.6 m g is impossible" in err
    assert not out.exists() or not any(out.iterdir())


def test_bad_config_exits_2_and_writes_nothing(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(open("examples/ingot.toml").read().replace("mass = 8400.0", "mass = -1"))
    out = tmp_path / "out"
    rc = main(["plan", str(cfg), "-o", str(out)])
    assert rc == 2
    assert "payload.mass" in capsys.readouterr().err
    assert not out.exists()


def test_bad_option_is_rejected(tmp_path, capsys):
    rc = main(["plan", "examples/ingot.toml", "-o", str(tmp_path / "o"),
               "--control-rate", "0"])
    assert rc == 2 and "--control-rate" in capsys.readouterr().err


def test_failure_while_writing_leaves_no_file(tmp_path, monkeypatch):
    from laydown_opt.drive import profile as export

    def boom(self, path):
        with open(path, "w") as fh:
            fh.write("partial")
        raise OSError("disk full")

    monkeypatch.setattr(export.MotorProfile, "to_csv", boom)
    out = tmp_path / "out"
    rc = main(["plan", "examples/ingot.toml", "-o", str(out), "--no-figures",
               "--intervals", "30"])
    assert rc == 2
    assert not out.exists() or list(out.iterdir()) == []  # not created since issue 16
    assert [p for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_pipeline_api_matches_cli(tmp_path):
    from laydown_opt import SolverOptions
    from laydown_opt.pipeline import plan_and_export

    task = load_task("examples/ingot.toml")
    res = plan_and_export(task, tmp_path, options=SolverOptions(n_intervals=30), figures=False)
    assert res.success and res.stage == "done"
    assert set(res.files) == {"plan.csv", "motor_profile.csv", "report.md", "report.html"}
    assert res.profile.verification.passed
    assert res.plan.duration >= res.plan.lower_bound
    json.dumps(res.timings)


def test_rerun_without_figures_removes_stale_figures(tmp_path):
    out = tmp_path / "out"
    (out).mkdir()
    stale = out / "plan_envelope.png"
    stale.write_bytes(b"old figure of another plan")
    keep = out / "notes.txt"
    keep.write_text("user file")
    rc = main(["plan", "examples/ingot.toml", "-o", str(out), "--no-figures",
               "--intervals", "30", "--monte-carlo", "0"])
    assert rc == 0
    assert not stale.exists()  # would not match the new CSVs
    assert keep.read_text() == "user file"  # files this tool does not write stay

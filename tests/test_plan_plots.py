"""Plan figures and animation (issue 4, item 5): what is drawn is the plan's data, the
limits sit at the task's limits, the GIF and key frame have the stated frame count and
size, and a failed run leaves no file."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.figure import Figure
from numpy.testing import assert_allclose
from PIL import Image

from crane_core import io as cio
from laydown_opt import SolverOptions, plan_laydown
from laydown_opt.config import G, load_task
from laydown_opt.figures import animation as fanim
from laydown_opt.figures import plan as fplan
from laydown_opt.figures import save as fsave
from laydown_opt.figures import series as fseries
from laydown_opt.model import envelope as env
from laydown_opt.planner.plan import Plan, PlanStatus
from laydown_opt.verify import WorstMargin

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def task():
    return load_task(ROOT / "examples" / "ingot.toml")


@pytest.fixture(scope="module")
def plan(task):
    p = plan_laydown(task, SolverOptions(n_intervals=30))
    assert p.success, p.message
    return p


@pytest.fixture(scope="module")
def profile(plan):
    from laydown_opt.drive.smoothing import smooth

    return smooth(plan, 20.0)  # a coarse control rate keeps the tests fast


@pytest.fixture(scope="module")
def table(task):
    return env.envelope_table(task, step_deg=1.0)


@pytest.fixture(scope="module")
def written(plan, profile, tmp_path_factory):
    out = tmp_path_factory.mktemp("figs")
    return out, fsave.save_plan_figures(plan, out, profile=profile, animate=True)


def _by_gid(fig, gid):
    found = [a for ax in fig.axes for a in ax.get_children() if a.get_gid() == gid]
    assert found, f"no artist with gid {gid!r}"
    return found


def _stride(plan):
    return fseries._plan_series(plan).node_stride


# ----------------------------------------------------------------- motor commands
def test_motor_limit_lines_at_task_limits_and_plan_data(plan, profile, task):
    fig = fplan.plot_motor_commands(plan, profile)
    for axis in ("trolley", "hoist"):
        lim = getattr(task.limits, axis)
        for q, v in (("velocity", lim.max_velocity), ("acceleration", lim.max_acceleration),
                     ("jerk", lim.max_jerk)):
            (up,) = _by_gid(fig, f"limit:{axis}_{q}:+")
            (dn,) = _by_gid(fig, f"limit:{axis}_{q}:-")
            assert_allclose(up.get_ydata(), [v, v])
            assert_allclose(dn.get_ydata(), [-v, -v])
            assert up.get_linestyle() == "--"
    k = _stride(plan)
    (xl,) = _by_gid(fig, "trajectory:plan:x")
    assert_allclose(xl.get_xdata()[::k], plan.t, atol=1e-12)
    assert_allclose(xl.get_ydata()[::k], plan.x, atol=1e-9)
    (xp,) = _by_gid(fig, "trajectory:motor profile:x")
    assert_allclose(xp.get_ydata(), profile.x)
    # the plan's jerk is its piecewise-constant control, drawn as steps on the node grid
    jerk_ax = fig.axes[6]  # row 3, column 0 (trolley)
    steps = [p for p in jerk_ax.patches if p.get_label() == "plan"]
    assert len(steps) == 1
    assert_allclose(steps[0].get_data().values, plan.x_jerk)
    assert_allclose(steps[0].get_data().edges, plan.t)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert "velocity (m/s)" in labels and "acceleration (m/s²)" in labels
    assert all(ax.get_xlabel() == "time t (s)" for ax in fig.axes[-2:])


def test_motor_commands_profile_only_in_either_slot(profile):
    fig = fplan.plot_motor_commands(profile)
    assert _by_gid(fig, "trajectory:motor profile:l")
    assert not [a for ax in fig.axes for a in ax.lines if a.get_gid() == "trajectory:plan:l"]
    with pytest.raises(ValueError, match="plan, a motor profile"):
        fplan.plot_motor_commands()
    with pytest.raises(ValueError, match="at most one plan"):
        fplan.plot_motor_commands(profile, profile)


# ----------------------------------------------------------------- angles, forces
def test_angles_and_forces_constraint_lines(plan, task):
    sp = math.degrees(task.limits.side_pull)
    fig = fplan.plot_angles(plan)
    (up,) = _by_gid(fig, "constraint:side_pull:+")
    assert_allclose(up.get_ydata(), [sp, sp])
    k = _stride(plan)
    (th,) = _by_gid(fig, "trajectory:plan:theta")
    assert_allclose(th.get_ydata()[::k], np.degrees(plan.theta), atol=1e-6)
    assert fig.axes[1].get_ylabel() == "cable angle theta (deg)"

    ver = SimpleNamespace(passed=True, unsafe_stops=[{"t_start_s": 5.0, "t_end_s": 7.0}],
                          worst={"slip": WorstMargin("slip", 0.2, 10.0, 0.5, "m g"),
                                 "side_pull": WorstMargin("side_pull", 0.01, 8.0, 0.4, "rad")})
    fig = fplan.plot_forces_margins(plan, verification=ver)
    mg_kn = task.payload.mass * G / 1000.0
    (ft,) = _by_gid(fig, "constraint:min_tension")
    assert_allclose(ft.get_ydata(), [task.margins.min_tension_fraction * mg_kn] * 2)
    (fp,) = _by_gid(fig, "constraint:min_pivot")
    assert_allclose(fp.get_ydata(), [task.margins.min_pivot_force_fraction * mg_kn] * 2)
    (env_line,) = _by_gid(fig, "constraint:slip_envelope")
    util_mu = task.margins.friction_utilisation * task.payload.mu_static
    assert_allclose(env_line.get_ydata()[::k], util_mu * plan.F_j / 1000.0, rtol=1e-6)
    (fi,) = _by_gid(fig, "trajectory:plan:abs_F_i")
    assert np.all(fi.get_ydata() <= env_line.get_ydata() + 1e-9)  # the plan keeps the bound
    (slip,) = _by_gid(fig, "margin:plan:slip")
    assert_allclose(slip.get_ydata()[::k], plan.margins["slip"], atol=1e-6)
    (w,) = _by_gid(fig, "worst:slip")
    assert_allclose([w.get_xdata()[0], w.get_ydata()[0]], [10.0, 0.2])
    (w,) = _by_gid(fig, "worst:side_pull")
    assert_allclose(w.get_ydata()[0], math.degrees(0.01))
    # the title says what the replay found and that a stop is unsafe, never a bare PASSED
    title = fig._suptitle.get_text()
    assert "rigid replay: every margin >= 0" in title and "PASSED" not in title
    assert "UNSAFE emergency stop from 1 stretch(es)" in title
    assert fig.axes[0].get_ylabel() == "force (kN)"
    assert f"1 m g = {mg_kn:.3g} kN" in fig.axes[3].get_ylabel()


def test_margin_panel_is_clipped_and_a_lost_constraint_says_unsafe(plan):
    ver = SimpleNamespace(passed=False, failed=["pivot"], unsafe_stops=[],
                          worst={"pivot": WorstMargin("pivot", -1.6e6, 10.0, 0.5, "m g")})
    fig = fplan.plot_forces_margins(plan, verification=ver)
    a_mf = fig.axes[3]
    lo, hi = a_mf.get_ylim()
    assert lo >= fplan.FORCE_MARGIN_RANGE[0] and hi <= fplan.FORCE_MARGIN_RANGE[1]
    assert lo <= 0.0 <= hi  # the bound is on the panel
    data = np.concatenate([ln.get_ydata() for ln in a_mf.lines
                           if str(ln.get_gid()).startswith("margin:plan:")])
    assert lo <= data.min() and data.max() <= hi  # the plan's own margins all visible
    (note,) = [t for t in a_mf.texts if t.get_gid() == "offscale:pivot"]
    assert note.get_text() == "pivot: UNSAFE (< -1 m g)"
    assert "rigid replay FAILED (pivot)" in fig._suptitle.get_text()


# ----------------------------------------------------------------- maps
def test_envelope_map_carries_the_plan_trajectory(plan, profile, task, table):
    fig = fplan.plot_envelope_trajectory(plan, profile, table=table)
    ax = fig.axes[0]
    k = _stride(plan)
    (tr,) = _by_gid(fig, "trajectory:plan")
    assert_allclose(tr.get_xdata()[::k], np.degrees(plan.phi), atol=1e-6)
    assert_allclose(tr.get_ydata()[::k], np.degrees(plan.theta), atol=1e-6)
    assert _by_gid(fig, "trajectory:motor profile")
    sp = math.degrees(task.limits.side_pull)
    band = [ln for ln in ax.lines if np.allclose(ln.get_ydata(), sp) and ln.get_linestyle() == ":"]
    assert band, "side-pull line missing"
    lo, hi = ax.get_ylim()
    assert lo < np.degrees(plan.theta).min() and hi > np.degrees(plan.theta).max()
    assert ax.get_xlabel() == "payload angle phi (deg)"
    assert ax.get_ylabel() == "cable angle theta (deg)"


def test_x_and_l_against_phi_carry_the_trajectory_and_the_crane_limits(plan, task, table):
    from dataclasses import replace

    t2 = replace(task, crane=replace(task.crane, trolley_travel=(-1.0, 11.0),
                                     max_rope_out=13.0, min_rope=1.5))
    p2 = replace(plan, task=t2)
    fig = fplan.plot_surface_trajectory(p2, table=table)
    assert not any(getattr(ax, "name", "") == "3d" for ax in fig.axes)  # a 2-D view now
    k = _stride(plan)
    (x,) = _by_gid(fig, "trajectory:plan:x")
    (lq,) = _by_gid(fig, "trajectory:plan:l")
    assert_allclose(x.get_xdata()[::k], np.degrees(plan.phi), atol=1e-6)
    assert_allclose(x.get_ydata()[::k], plan.x, atol=1e-9)
    assert_allclose(lq.get_ydata()[::k], plan.l, atol=1e-9)
    for gid, v in (("limit:trolley_travel:min", -1.0), ("limit:trolley_travel:max", 11.0),
                   ("limit:max_rope_out", 13.0), ("limit:min_rope", 1.5)):
        (ln,) = _by_gid(fig, gid)
        assert_allclose(ln.get_ydata(), [v, v])
    # the shaded band is what eq. (8) gives for the static interval within the side pull:
    # at phi = 90 deg and theta = 0 the cable is vertical, l = H and x = L
    band = [c for c in fig.axes[1].collections if c.get_label().startswith("static")][0]
    verts = band.get_paths()[0].vertices
    at90 = verts[np.isclose(verts[:, 0], 90.0)]
    assert at90[:, 1].min() == pytest.approx(task.crane.trolley_height, rel=1e-6)


def test_enforced_bounds_hold_the_trajectory_the_worst_case_does_not(plan, profile, task,
                                                                     table):
    fig = fplan.plot_envelope_trajectory(plan, profile, table=table)
    s = fseries._plan_series(plan)
    phi, theta, lo, hi = fplan.enforced_bounds(s, task)
    assert np.all(lo <= theta + 1e-6) and np.all(theta <= hi + 1e-6)  # never crossed
    (up,) = _by_gid(fig, "bound:enforced:upper")
    assert_allclose(up.get_xdata(), np.degrees(phi))
    assert_allclose(up.get_ydata(), np.degrees(hi))
    # the bound is where the margin of the held state reaches zero: just above it, the
    # slip, pivot or tension margin at the plan's own (phi, phi_dot, phi_ddot) is negative
    ev = fplan.dynamics.evaluate(task.payload, task.crane.trolley_height, plan.x, plan.x_dot,
                                 plan.x_ddot, plan.l, plan.l_dot, plan.l_ddot)
    i = len(plan.t) // 2
    for th, sign in ((None, 0), (1e-4, -1)):
        f = fplan.dynamics.evaluate_angles(task.payload, ev["phi"][i], ev["phi_dot"][i],
                                           ev["phi_ddot"][i],
                                           ev["theta"][i] if th is None else
                                           np.interp(ev["phi"][i], phi, hi) + th)
        mar = fplan.constraint_margins(task, {"phi": ev["phi"][i], "theta": 0.0, **f})
        worst = min(float(mar[k]) for k in ("slip", "pivot", "tension"))
        assert (worst >= -1e-9) if sign == 0 else (worst < 0)
    # the worst case over the whole limit box is not drawn on the plan's map
    labels = [ln.get_label() for ln in fig.axes[0].lines]
    assert not any("all motor limits at once" in lb for lb in labels)
    ths = np.interp(np.degrees(phi), np.degrees(table.phi), np.degrees(table.theta_max_dynamic))
    assert np.any(np.degrees(theta) > ths + 0.1)  # it would have looked crossed


def test_motor_rpm_figure_from_drives(plan, task):
    from dataclasses import replace

    from laydown_opt.config import Drives
    from laydown_opt.drive.smoothing import smooth

    t2 = replace(task, drives=Drives(hoist_drum_diameter=0.4, hoist_gear_ratio=30.0,
                                     hoist_reeving_falls=2.0, trolley_wheel_diameter=0.3,
                                     trolley_gear_ratio=20.0))
    prof = smooth(replace(plan, task=t2), 20.0, task=t2)
    fig = fplan.plot_motor_rpm(prof)
    (tr,) = _by_gid(fig, "trajectory:trolley_motor_rpm")
    assert_allclose(tr.get_ydata(), prof.x_dot / (math.pi * 0.3) * 20.0 * 60.0)
    (ho,) = _by_gid(fig, "trajectory:hoist_motor_rpm")
    assert_allclose(ho.get_ydata(), prof.l_dot * 2.0 / (math.pi * 0.4) * 30.0 * 60.0)
    (lim,) = _by_gid(fig, "limit:hoist_motor_rpm:+")
    v = task.limits.hoist.max_velocity * 2.0 / (math.pi * 0.4) * 30.0 * 60.0
    assert_allclose(lim.get_ydata(), [v, v])
    assert np.max(np.abs(ho.get_ydata())) <= v * (1 + 1e-9)
    with pytest.raises(ValueError, match="no trolley_wheel_diameter"):
        fplan.plot_motor_rpm(smooth(plan, 20.0))


def test_titles_fit_inside_their_figures(plan, profile, table):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    figs = [fplan.plot_motor_commands(plan, profile), fplan.plot_angles(plan, profile),
            fplan.plot_forces_margins(plan, profile),
            fplan.plot_envelope_trajectory(plan, profile, table=table),
            fplan.plot_surface_trajectory(plan, profile, table=table)]
    for fig in figs:
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        r = canvas.get_renderer()
        W, H = fig.bbox.width, fig.bbox.height
        texts = [ax.title for ax in fig.axes] + ([fig._suptitle] if fig._suptitle else [])
        for t in texts:
            if not t.get_text():
                continue
            bb = t.get_window_extent(r)
            assert bb.x0 >= -0.5 and bb.x1 <= W + 0.5 and bb.y1 <= H + 0.5, t.get_text()


def test_plan_plot_delegates_to_overview(plan):
    fig = plan.plot()
    assert len(fig.axes) == 4 and fig.axes[2].get_ylabel() == "force (kN)"


def test_plan_without_trajectory_is_refused(task, tmp_path):
    bad = Plan(task=task, success=False, status=PlanStatus.INFEASIBLE, message="infeasible")
    with pytest.raises(ValueError, match="no trajectory"):
        fplan.plot_angles(bad)
    with pytest.raises(ValueError, match="no trajectory"):
        fsave.save_plan_figures(bad, tmp_path / "out")
    assert not (tmp_path / "out").exists()      # the transaction creates nothing


# ----------------------------------------------------------------- animation, key frame
def test_gif_plays_at_the_stated_speed_up(written, profile):
    out, files = written
    gif = files["animation"]
    assert gif == out / "laydown.gif"
    assert gif.stat().st_size < 3_000_000
    dur = profile.duration
    k = fanim.speedup_for(dur)
    assert k == math.ceil(dur / fseries.ANIMATION_SECONDS)  # 38.8 s -> 2x: fits in 20 s
    times = fanim.frame_times(profile.t[0], profile.t[-1])
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.size == fseries.ANIMATION_SIZE_PX
        n = im.n_frames
        assert n == len(times) and im.info["loop"] == 0
        delays, frames = [], []
        for i in range(n):
            im.seek(i)
            delays.append(im.info["duration"])
            if i in (0, n // 2, n - 1):
                frames.append(np.asarray(im.convert("RGB")))
    delay = np.array(delays[:-1]) / 1000.0
    # lay-down time between frames / playing time between frames = the stated speed-up
    assert_allclose(np.diff(times)[:-1] / delay[:-1], k, rtol=1e-9)
    # total playing time: the lay-down at the speed-up, give or take the last (partial)
    # interval, which plays for a whole frame period, and the last frame's own period
    assert abs(sum(delays) / 1000.0 - dur / k) <= 2.0 / fseries.ANIMATION_FPS + 1e-9
    assert not np.array_equal(frames[0], frames[1])  # it moves
    assert not np.array_equal(frames[1], frames[2])


def test_frame_times_real_time_or_whole_speed_up(plan, tmp_path):
    fps = fseries.ANIMATION_FPS
    short = fanim.frame_times(0.0, 5.0)              # fits: real time
    assert_allclose(np.diff(short), 1.0 / fps) and len(short) == 5.0 * fps + 1
    long_ = fanim.frame_times(0.0, 500.0)            # 25x: 20 s of play
    assert fanim.speedup_for(500.0) == 25
    assert_allclose(np.diff(long_), 25.0 / fps) and len(long_) == 20.0 * fps + 1
    odd = fanim.frame_times(0.0, 41.05)              # 3x; the last frame shows the end
    assert odd[-1] == 41.05 and np.all(np.diff(odd)[:-1] == pytest.approx(3.0 / fps))
    path = fanim.animate_laydown(plan, path=tmp_path / "a.gif", fps=5.0, seconds=10.0)
    k = fanim.speedup_for(plan.duration, 10.0)
    with Image.open(path) as im:
        assert im.n_frames == len(fanim.frame_times(0.0, plan.duration, 5.0, speedup=k))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]


def test_animation_frame_prints_the_speed_up_and_time(plan):
    s, task = fanim._anim_source(plan, None)
    scene = fanim._Scene(s, task, speedup=3)
    title = [t for t in scene.fig.texts if t.get_gid() == "animation:title"][0]
    assert title.get_text().endswith("shown at 3x real time")
    scene.update(12.0)
    assert scene.txt.get_text().startswith(f"t =  12.0 s / {plan.duration:.1f} s (3x speed)")


def test_keyframe_is_png_of_stated_size_mid_laydown(written, plan, task):
    _, files = written
    with Image.open(files["keyframe"]) as im:
        assert im.format == "PNG" and im.size == fseries.KEYFRAME_SIZE_PX
    tk = fanim.keyframe_time(plan)
    s = fseries._plan_series(plan)
    mid = 0.5 * (task.laydown.phi_start + task.laydown.phi_end)
    assert abs(np.interp(tk, s.t, s.phi) - mid) < math.radians(0.5)
    assert 0.0 < tk < plan.duration


def test_save_plan_figures_writes_every_file_and_no_temp(written):
    out, files = written
    # no [drives] in the ingot task: every figure but the motor rpm one
    assert set(files) == set(fseries.FIGURE_FILES) - {"rpm"}
    for name, path in files.items():
        assert path == out / fseries.FIGURE_FILES[name] and path.stat().st_size > 0
        if path.suffix == ".png":
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.iterdir()) == sorted(
        v for k, v in fseries.FIGURE_FILES.items() if k != "rpm")
    modes = {p.stat().st_mode & 0o777 for p in files.values()}
    assert len(modes) == 1  # the GIF gets the same permissions as the PNGs


# ----------------------------------------------------------------- failures leave nothing
@pytest.fixture
def cheap(monkeypatch):
    """Replace the (slow) figure renderers by tiny figures: only the write logic is tested."""
    def tiny(*a, **k):
        fig = Figure(figsize=(1, 1))
        fig.add_subplot().plot([0, 1])
        return fig

    for name in ("plot_motor_commands", "plot_angles", "plot_forces_margins",
                 "plot_envelope_trajectory", "plot_surface_trajectory", "render_keyframe"):
        monkeypatch.setattr(fsave, name, tiny)
    monkeypatch.setattr(fsave.env, "envelope_table", lambda *a, **k: None)


def test_nothing_written_when_rendering_fails(plan, tmp_path, monkeypatch, cheap):
    def boom(*a, **k):
        raise RuntimeError("render failed")

    monkeypatch.setattr(fsave, "plot_surface_trajectory", boom)
    with pytest.raises(RuntimeError, match="render failed"):
        fsave.save_plan_figures(plan, tmp_path, animate=True)
    assert list(tmp_path.iterdir()) == []


def test_nothing_written_when_the_gif_fails(plan, tmp_path, monkeypatch, cheap):
    calls = {"n": 0}
    grab = fanim._CanvasPillowWriter.grab_frame

    def flaky(self, **kw):
        calls["n"] += 1
        if calls["n"] > 3:
            raise OSError("disk full")
        return grab(self, **kw)

    monkeypatch.setattr(fanim._CanvasPillowWriter, "grab_frame", flaky)
    with pytest.raises(OSError, match="disk full"):
        fsave.save_plan_figures(plan, tmp_path, animate=True)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(OSError, match="disk full"):
        fanim.animate_laydown(plan, path=tmp_path / "a.gif")
    assert list(tmp_path.iterdir()) == []


def test_failed_write_removes_the_files_of_the_run(plan, tmp_path, monkeypatch, cheap):
    real = cio._place
    calls = {"n": 0}

    def failing(src, dest):          # the third file moved into place fails
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError("write failed")
        return real(src, dest)

    monkeypatch.setattr(cio, "_place", failing)
    with pytest.raises(OSError, match="write failed"):
        fsave.save_plan_figures(plan, tmp_path, animate=False)
    assert calls["n"] == 3
    assert list(tmp_path.iterdir()) == []


def test_preposition_segment_is_shown_before_the_laydown_only_in_time_plots(plan):
    from laydown_opt.drive.smoothing import smooth

    prof = smooth(plan, 20.0, current_state={"x": 0.3, "l": 2.5})
    s = fseries._profile_series(prof)
    n_pre = len(prof.preposition.t) - 1  # its last sample is the lay-down's first
    assert len(s.t) == n_pre + len(prof.t) and s.t[0] < 0.0 == s.t_laydown
    assert_allclose(s.x[:n_pre], prof.preposition.x[:-1])
    fig = fplan.plot_angles(prof)
    assert any(p.get_label() == "pre-positioning" for p in fig.axes[0].patches)
    assert 0.0 < fanim.keyframe_time(prof) < prof.t[-1]


def test_an_envelope_gap_warning_says_which_set_and_figure(plan, table, caplog):
    import logging

    with caplog.at_level(logging.WARNING, logger="laydown_opt.model.envelope"):
        lo, hi, ok = env.allowable_bounds(
            lambda ph, th: np.where(np.abs(th - 0.1) < 0.05, 1.0, -1.0)
            + np.where(np.abs(th + 0.3) < 0.05, 2.0, 0.0), np.array([0.5]), what="test set")
    assert not ok[0] and lo[0] < -0.3 < 0.1 < hi[0]
    assert caplog.records[-1].getMessage().startswith("test set is not one interval at phi")
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="laydown_opt.model.envelope"):
        fplan.plot_envelope_trajectory(plan, table=table)
    for rec in caplog.records:  # any gap warning of the plan map names task and figure
        assert rec.getMessage().startswith(f"{plan.task.name}, plan map: ")

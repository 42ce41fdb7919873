"""``laydown-opt envelope`` end to end on both examples, and failed runs that leave nothing."""

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from crane_core import io as cio
from laydown_opt import cli, load_task
from laydown_opt.figures import envelope as plots
from laydown_opt.figures import plan as fplan
from laydown_opt.figures.envelope import FIGURE_NAMES
from laydown_opt.model import envelope as env

EXAMPLES = {"ingot": (0.6, 50.5, 30.9638), "wooden_box": (0.35, 35.0, 19.2900)}
"""name -> (mu_static, first phi row with a lower bound, atan(mu) in deg)."""


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    cols = {k: np.array([float(r[i]) if r[i] != "" else np.nan for r in body])
            for i, k in enumerate(header)}
    return header, cols


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    out = {}
    for name in EXAMPLES:
        d = tmp_path_factory.mktemp(name) / "out"
        rc = cli.main(["envelope", f"examples/{name}.toml", "-o", str(d), "-q"])
        assert rc == 0
        out[name] = d
    return out


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_csv_columns_rows_and_closed_forms(outputs, name):
    mu, phi_lower, atan_mu = EXAMPLES[name]
    header, c = _read(outputs[name] / "envelope.csv")
    assert header == ["phi_deg", "theta_c_deg", "theta_mu1_deg", "theta_mu2_deg",
                      "theta_min_deg", "theta_max_deg", "theta_min_dynamic_deg",
                      "theta_max_dynamic_deg"]
    phi = c["phi_deg"]
    assert len(phi) == 171
    assert_allclose(phi, np.arange(5.0, 90.01, 0.5))
    rad = np.radians(phi)
    assert_allclose(c["theta_c_deg"], np.degrees(np.arctan(0.5 * np.tan(rad))), atol=2e-6)
    assert_allclose(c["theta_mu2_deg"], np.degrees(np.arctan(
        mu * np.sin(rad) / (np.sin(rad) + 2 * mu * np.cos(rad)))), atol=2e-6)
    exists = np.tan(rad) > 2 * mu
    assert np.array_equal(~np.isnan(c["theta_mu1_deg"]), exists)
    assert phi[exists][0] == phi_lower
    assert_allclose(c["theta_mu1_deg"][exists], -np.degrees(np.arctan(
        mu * np.sin(rad) / (np.sin(rad) - 2 * mu * np.cos(rad))))[exists], atol=2e-6)
    assert np.all(c["theta_min_deg"][~exists] == -90.0)
    assert_allclose(c["theta_min_deg"][exists], c["theta_mu1_deg"][exists])
    assert_allclose(c["theta_max_deg"], c["theta_mu2_deg"])
    # phi = 90 deg: |theta| <= atan(mu)
    assert_allclose([c["theta_min_deg"][-1], c["theta_max_deg"][-1]], [-atan_mu, atan_mu],
                    atol=1e-4)
    # the dynamic envelope lies inside the static one, and close to it at horizontal
    dmin, dmax = c["theta_min_dynamic_deg"], c["theta_max_dynamic_deg"]
    ok = ~np.isnan(dmax)
    assert ok.sum() > 150
    assert np.all(dmax[ok] <= c["theta_max_deg"][ok] + 1e-6)
    assert np.all(dmin[ok] >= c["theta_min_deg"][ok] - 1e-6)
    assert abs(dmax[-1] - c["theta_max_deg"][-1]) < 1.0


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_csv_matches_the_python_api(outputs, name):
    _, c = _read(outputs[name] / "envelope.csv")
    tab = env.envelope_table(load_task(f"examples/{name}.toml"))
    for k, v in tab.to_dict().items():
        assert_allclose(c[k], v, atol=1e-6, equal_nan=True)


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_four_png_figures_are_written(outputs, name):
    files = sorted(p.name for p in outputs[name].iterdir())
    assert files == sorted(["envelope.csv", *FIGURE_NAMES.values()])
    for f in FIGURE_NAMES.values():
        data = (outputs[name] / f).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000


def test_wooden_box_band_narrows_near_35_deg():
    task = load_task("examples/wooden_box.toml")
    assert math.degrees(math.atan(2 * task.payload.mu_static)) == pytest.approx(35.0, abs=0.05)


def test_console_script_prints_summary(tmp_path):
    exe = Path(sys.executable).with_name("laydown-opt")
    if not exe.exists():
        pytest.fail(f"console script not installed next to {sys.executable}")
    r = subprocess.run([str(exe), "envelope", "examples/wooden_box.toml", "-o",
                        str(tmp_path / "o"), "--no-figures"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "lower bound (theta_mu1) at phi = 35.0 deg" in r.stdout
    assert "at phi = 90.0 deg: static -19.29 .. +19.29 deg" in r.stdout
    assert (tmp_path / "o" / "envelope.csv").exists()
    assert not (tmp_path / "o" / FIGURE_NAMES["17"]).exists()


def test_help_explains_every_option(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["envelope", "--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    for opt in ("CONFIG", "--output", "--step-deg", "--phi-deg", "--no-figures", "--quiet",
                "--verbose", "envelope.csv"):
        assert opt in text


# ----------------------------------------------------------------- failures leave nothing
def _bad_config(tmp_path, old, new):
    p = tmp_path / "bad.toml"
    text = open("examples/ingot.toml").read()
    assert old in text
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize("old,new", [("mu_static = 0.6", "mu_static = 2.6"),
                                     ("max_jerk = 0.5 ", "max_jerkk = 0.5 ")])
def test_bad_config_fails_and_writes_nothing(tmp_path, capsys, old, new):
    out = tmp_path / "out"
    rc = cli.main(["envelope", str(_bad_config(tmp_path, old, new)), "-o", str(out)])
    assert rc != 0
    assert "error" in capsys.readouterr().err
    assert not out.exists()


def test_missing_config_fails_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    assert cli.main(["envelope", str(tmp_path / "nope.toml"), "-o", str(out)]) != 0
    assert not out.exists()


def test_bad_option_fails_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    assert cli.main(["envelope", "examples/ingot.toml", "-o", str(out), "--step-deg", "0"]) != 0
    assert not out.exists()


def test_output_path_that_is_a_file_fails(tmp_path):
    f = tmp_path / "file"
    f.write_text("keep")
    assert cli.main(["envelope", "examples/ingot.toml", "-o", str(f), "--no-figures"]) != 0
    assert f.read_text() == "keep"


def test_error_while_plotting_writes_nothing(tmp_path, monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("plotting failed")

    monkeypatch.setattr(plots, "plot_surface", boom)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="plotting failed"):
        cli.main(["envelope", "examples/ingot.toml", "-o", str(out)])
    assert not out.exists()


def test_error_while_writing_removes_files_of_this_run(tmp_path, monkeypatch):
    real = cio._place
    calls = {"n": 0}

    def flaky(src, dest):            # the third file moved into place fails
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(28, "No space left on device")
        return real(src, dest)

    monkeypatch.setattr(cio, "_place", flaky)
    out = tmp_path / "out"
    assert cli.main(["envelope", "examples/ingot.toml", "-o", str(out)]) == 2
    assert not out.exists()
    # an existing directory keeps its other files, and no partial or temporary file appears
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    calls["n"] = 0
    assert cli.main(["envelope", "examples/ingot.toml", "-o", str(out)]) == 2
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


# ----------------------------------------------------------------- plotting API
def test_plot_functions_save_png_and_plan_stub(tmp_path):
    from types import SimpleNamespace

    task = load_task("examples/ingot.toml")
    tab = env.envelope_table(task, step_deg=5.0)
    # phi = 70 deg: theta_mu1 exists and is marked
    fig = plots.plot_slip_ratio(task.payload, math.radians(70.0), path=tmp_path / "b.png")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(s.startswith("theta_mu1 = ") for s in labels)
    plots.plot_envelope(tab, path=tmp_path / "e.png",
                        trajectory=(tab.phi, np.zeros_like(tab.phi)))
    t = np.linspace(0.0, 10.0, 11)
    plan = SimpleNamespace(t=t, x=t, l=t, x_dot=t, l_dot=t, phi=t / 10, theta=t / 20,
                           T=t, F_i=t, F_j=t)
    fig = fplan.plot_plan(plan, path=tmp_path / "plan.png")
    assert len(fig.axes) == 4 and fig.axes[3].get_ylabel() == "force (N)"
    for name in ("b.png", "e.png", "plan.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"

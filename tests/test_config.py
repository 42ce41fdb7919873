import math

import pytest

from laydown_opt import ConfigError, load_task


def test_ingot_example_loads_in_si_units():
    t = load_task("examples/ingot.toml")
    assert t.payload.mass == 8400.0
    assert t.payload.com_distance == pytest.approx(5.0)
    assert t.payload.inertia_about_pivot == pytest.approx(8400.0 * 100.0 / 3.0)
    assert t.limits.side_pull == pytest.approx(math.radians(10.0))
    assert t.laydown.phi_end == pytest.approx(math.pi / 2)


def test_misspelt_limit_is_an_error(tmp_path):
    text = open("examples/ingot.toml").read().replace("max_jerk = 0.5 ", "max_jerkk = 0.5 ", 1)
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=r"limits\.trolley\.max_jerkk"):
        load_task(p)

"""The lift-planner task keys (issue 14): [crane] trolley_travel, max_rope_out, min_rope,
rated_capacity, dynamic_factor; [ground]; [laydown] touchdown_speed_max; and the
parallel-axis bound on the inertia, given or defaulted."""

from __future__ import annotations

from pathlib import Path

import pytest

from laydown_opt.config import ConfigError, Payload, load_task, task_from_dict

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def base() -> dict:
    return load_task(ROOT / "examples" / "ingot.toml").to_dict()


def _with(base, section, **kw):
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    d.setdefault(section, {})
    d[section].update(kw)
    return d


def test_new_keys_absent_keep_old_behaviour_and_hash(base):
    t = task_from_dict(base)
    c = t.crane
    assert (c.trolley_travel, c.max_rope_out, c.min_rope, c.rated_capacity) == (None,) * 4
    assert c.dynamic_factor == 1.15 and t.ground is None
    assert t.laydown.touchdown_speed_max is None
    # a task without the new keys has the hash it had before they existed
    assert "dynamic_factor" not in t.to_dict()["crane"] and "ground" not in t.to_dict()
    assert t.task_hash() == "3ef8d5f2b2d744f9"


def test_new_keys_round_trip_and_change_the_hash(base):
    d = _with(base, "crane", trolley_travel=[-2.0, 14.0], max_rope_out=25.0, min_rope=0.5,
              rated_capacity=1.5e5, dynamic_factor=1.25)
    d["ground"] = {"allowable_pressure": 2.5e5, "contact_area": 0.6}
    d["laydown"]["touchdown_speed_max"] = 0.05
    t = task_from_dict(d)
    assert t.crane.trolley_travel == (-2.0, 14.0)
    assert t.ground.allowable_pressure == 2.5e5 and t.ground.contact_area == 0.6
    again = task_from_dict(t.to_dict())
    assert again == t and again.task_hash() == t.task_hash()
    assert t.task_hash() != task_from_dict(base).task_hash()
    d2 = t.to_dict()
    d2["ground"]["contact_area"] = 0.61
    assert task_from_dict(d2).task_hash() != t.task_hash()


@pytest.mark.parametrize("section,key,value,match", [
    ("crane", "trolley_travel", [5.0, 1.0], r"crane\.trolley_travel = .* min < max"),
    ("crane", "trolley_travel", [1.0], r"crane\.trolley_travel = \[1\.0\] .*two-element"),
    ("crane", "trolley_travel", [0.0, "x"], r"crane\.trolley_travel\[1\] = 'x' .*number"),
    # the start (phi 5 deg, vertical cable) has x = 10 sin 5 deg = 0.872 m
    ("crane", "trolley_travel", [1.0, 12.0], r"crane\.trolley_travel .*start position "
                                             r"x = 0\.8716 m"),
    ("crane", "max_rope_out", -1.0, r"crane\.max_rope_out = -1\.0 .*> 0 .*\(m\)"),
    # at phi_end = 90 deg the top end is at height 0: l >= H = 12 m
    ("crane", "max_rope_out", 11.0, r"crane\.max_rope_out = 11\.0 .*>= 12 m"),
    ("crane", "min_rope", -0.1, r"crane\.min_rope = -0\.1 .*\[0, 10000\) \(m\)"),
    # start cable length: H - L cos 5 deg = 12 - 9.962 = 2.038 m
    ("crane", "min_rope", 2.5, r"crane\.min_rope = 2\.5 .*<= the cable length at the start, "
                               r"2\.038 m"),
    ("crane", "rated_capacity", 0.0, r"crane\.rated_capacity = 0\.0 .*> 0 .*\(N\)"),
    ("crane", "dynamic_factor", 0.9, r"crane\.dynamic_factor = 0\.9 .*\[1, 3\]"),
    ("crane", "dynamic_factor", True, r"crane\.dynamic_factor = True .*number"),
    ("laydown", "touchdown_speed_max", 0.0, r"laydown\.touchdown_speed_max = 0\.0 .*> 0 "
                                            r".*m/s"),
    ("ground", "allowable_pressure", -5.0, r"ground\.allowable_pressure = -5\.0 .*> 0 .*Pa"),
    ("ground", "contact_area", 0.0, r"ground\.contact_area = 0\.0 .*> 0 .*m\^2"),
    ("ground", "bearing", 1.0, r"ground\.bearing = 1\.0 .*unknown key"),
])
def test_bad_values_name_key_value_and_range(base, section, key, value, match):
    d = _with(base, section, **{key: value})
    if section == "ground":
        d["ground"] = {"allowable_pressure": 2e5, "contact_area": 0.5, key: value}
    with pytest.raises(ConfigError, match=match):
        task_from_dict(d)


def test_min_rope_below_max_rope_out_and_ground_needs_both_keys(base):
    with pytest.raises(ConfigError, match=r"crane\.min_rope = 20\.0 .*crane\.max_rope_out = 15"):
        task_from_dict(_with(base, "crane", max_rope_out=15.0, min_rope=20.0))
    d = dict(base, ground={"allowable_pressure": 2e5})
    with pytest.raises(ConfigError, match=r"ground\.contact_area .*required key is missing"):
        task_from_dict(d)


def test_toml_file_with_the_new_sections(tmp_path):
    text = (ROOT / "examples" / "ingot.toml").read_text()
    text = text.replace("trolley_height = 12.0", "trolley_height = 12.0\n"
                        "trolley_travel = [-1.0, 15.0]\nmax_rope_out = 20.0\nmin_rope = 1.0\n"
                        "rated_capacity = 150000.0\ndynamic_factor = 1.2")
    text += "\n[ground]\nallowable_pressure = 300000.0\ncontact_area = 0.4\n"
    f = tmp_path / "t.toml"
    f.write_text(text)
    t = load_task(f)
    assert t.crane.max_rope_out == 20.0 and t.crane.dynamic_factor == 1.2
    assert t.ground.contact_area == 0.4


# ----------------------------------------------------------------- inertia (item 5)
def test_default_inertia_is_a_rod_about_g_moved_by_parallel_axis():
    # uniform: m L^2 / 3 as before
    assert Payload(100.0, 4.0, 0.5).inertia_about_pivot == pytest.approx(100.0 * 16.0 / 3.0)
    # d = L/4: m (d^2 + L^2/12) = 100 (1 + 16/12) = 233.33; the old default 533.3 exceeded
    # the largest inertia a slender body with d = L/4 can have, m d L = 400
    p = Payload(100.0, 4.0, 0.5, com_distance=1.0)
    assert p.inertia_about_pivot == pytest.approx(100.0 * (1.0 + 16.0 / 12.0))
    assert p.inertia_about_pivot <= p.mass * p.com_distance * p.length
    assert 100.0 * 16.0 / 3.0 > p.mass * p.com_distance * p.length


def test_given_inertia_below_parallel_axis_bound_is_refused_with_what_to_set():
    with pytest.raises(ConfigError, match=r"payload\.inertia_about_pivot = 500\.0 .*>= mass "
                                          r"\* com_distance\^2 = 900 kg m\^2.*set "
                                          r"payload\.inertia_about_pivot"):
        Payload(100.0, 4.0, 0.5, com_distance=3.0, inertia_about_pivot=500.0)
    Payload(100.0, 4.0, 0.5, com_distance=3.0, inertia_about_pivot=900.0)  # the bound holds


def test_defaulted_inertia_is_never_below_the_bound_and_robust_scenarios_obey_it():
    # a default is m (d^2 + L^2/12) >= m d^2 for every d in (0, L)
    for d in (0.01, 1.0, 2.0, 3.99):
        p = Payload(100.0, 4.0, 0.5, com_distance=d)
        assert p.inertia_about_pivot - p.mass * d**2 == pytest.approx(100.0 * 16.0 / 12.0)
    # a wide com range: every scenario keeps I_G = m L^2/12 and obeys the bound
    p = Payload(100.0, 4.0, 0.5, com_distance=2.0, com_distance_range=(0.4, 3.6))
    for s in p.scenarios():
        assert s.inertia_about_pivot - s.mass * s.com_distance**2 == pytest.approx(
            p.mass * 16.0 / 12.0)
    # a given inertia below m d^2 at the nominal com of a range is refused
    with pytest.raises(ConfigError, match=r"payload\.inertia_about_pivot = 300\.0 .*= 400 kg"):
        Payload(100.0, 4.0, 0.5, com_distance=2.0, com_distance_range=(1.6, 2.4),
                inertia_about_pivot=300.0)

"""Every bad input of issue 2 raises ConfigError naming the TOML key (and its value/range)."""

import copy
import math
import re
import tomllib

import pytest

from laydown_opt import (
    AxisLimits,
    ConfigError,
    Crane,
    LaydownSpec,
    LaydownTask,
    Limits,
    Margins,
    Payload,
    load_task,
    task_from_dict,
)

with open("examples/ingot.toml", "rb") as _fh:
    BASE = tomllib.load(_fh)

NAN = float("nan")


def _with(path, value):
    d = copy.deepcopy(BASE)
    *parents, leaf = path.split(".")
    node = d
    for k in parents:
        node = node[k]
    if value is _DELETE:
        del node[leaf]
    else:
        node[leaf] = value
    return d


_DELETE = object()

CASES = [
    # (dotted key to change, new value, regex the message must match)
    ("payload.mass", -8400.0, r"payload\.mass = -8400\.0 .*> 0"),
    ("payload.mass", 0.0, r"payload\.mass = 0\.0 .*> 0"),
    ("payload.mass", NAN, r"payload\.mass = nan .*finite"),
    ("payload.mass", "8400", r"payload\.mass = '8400' .*number"),
    ("payload.mass", True, r"payload\.mass = True .*number"),
    ("payload.length", 0.0, r"payload\.length = 0\.0 .*\[0\.1, 500\] \(m\)"),
    ("payload.length", -10.0, r"payload\.length = -10\.0 .*\[0\.1, 500\] \(m\)"),
    ("payload.length", NAN, r"payload\.length = nan"),
    ("payload.mu_static", 0.0, r"payload\.mu_static = 0\.0 .*\(0, 2\]"),
    ("payload.mu_static", -0.6, r"payload\.mu_static = -0\.6 .*\(0, 2\]"),
    ("payload.mu_static", 2.5, r"payload\.mu_static = 2\.5 .*\(0, 2\]"),
    ("payload.mu_static", NAN, r"payload\.mu_static = nan"),
    ("payload.com_distance", 12.0, r"payload\.com_distance = 12\.0 .*\(0, payload\.length"),
    ("payload.inertia_about_pivot", 1.0, r"payload\.inertia_about_pivot = 1\.0 .*parallel-axis"),
    ("crane.trolley_height", 9.0, r"crane\.trolley_height = 9\.0 .*payload\.length = 10"),
    ("crane.trolley_height", 10.0, r"crane\.trolley_height = 10\.0 .*higher than the standing"),
    ("crane.trolley_height", -1.0, r"crane\.trolley_height = -1\.0 .*> 0"),
    ("limits.side_pull_deg", 0, r"limits\.side_pull_deg = 0\.0 .*\(0, 90\)"),
    ("limits.side_pull_deg", 95, r"limits\.side_pull_deg = 95\.0 .*\(0, 90\)"),
    ("limits.trolley.max_velocity", 0.0, r"limits\.trolley\.max_velocity = 0\.0 .*> 0"),
    ("limits.trolley.max_acceleration", -0.3, r"limits\.trolley\.max_acceleration = -0\.3"),
    ("limits.trolley.max_jerk", 0, r"limits\.trolley\.max_jerk = 0 .*> 0"),
    ("limits.hoist.max_velocity", -0.3, r"limits\.hoist\.max_velocity = -0\.3 .*> 0"),
    ("limits.hoist.max_acceleration", 0.0, r"limits\.hoist\.max_acceleration = 0\.0"),
    ("limits.hoist.max_jerk", NAN, r"limits\.hoist\.max_jerk = nan"),
    ("limits.hoist.max_velocity", "fast", r"limits\.hoist\.max_velocity = 'fast' .*number"),
    ("laydown.phi_end_deg", 5, r"laydown\.phi_end_deg = 5\.0 .*phi_start_deg = 5"),
    ("laydown.phi_end_deg", 3, r"laydown\.phi_end_deg = 3\.0 .*\(phi_start_deg"),
    ("laydown.phi_end_deg", 120, r"laydown\.phi_end_deg = 120\.0 .*90\]"),
    ("laydown.phi_start_deg", -5, r"laydown\.phi_start_deg = -5\.0 .*\(0, 90\)"),
    ("margins.friction_utilisation", 1.5, r"margins\.friction_utilisation = 1\.5 .*\(0, 1\]"),
    ("margins.min_tension_fraction", -0.1, r"margins\.min_tension_fraction = -0\.1"),
    ("output.control_rate_hz", 0, r"output\.control_rate_hz = 0 .*> 0"),
    # unknown / misspelt keys
    ("limits.trolley.max_jerkk", 0.5, r"limits\.trolley\.max_jerkk = 0\.5 .*unknown key"),
    ("limits.hoist.max_speed", 0.3, r"limits\.hoist\.max_speed .*unknown key.*max_velocity"),
    ("payload.mas", 8400.0, r"payload\.mas = 8400\.0 .*unknown key"),
    ("margins.friction_utilization", 0.8, r"margins\.friction_utilization .*unknown key"),
    ("limit", {"side_pull_deg": 10}, r"^limit = .*unknown key"),
    # missing required
    ("payload.mass", _DELETE, r"payload\.mass = None .*required key is missing"),
    ("limits.hoist", _DELETE, r"limits\.hoist = None .*required section is missing"),
]


# ids without object addresses: every xdist worker must collect the same names
IDS = [re.sub(r" at 0x[0-9a-f]+", "", f"{c[0]}={c[1]!r}")[:60] for c in CASES]


@pytest.mark.parametrize("key,value,match", CASES, ids=IDS)
def test_bad_value_names_key_value_and_range(key, value, match):
    with pytest.raises(ConfigError, match=match) as info:
        task_from_dict(_with(key, value))
    assert info.value.key.split("[")[0] in (key, key.rsplit(".", 1)[0]) or key == "limit"


def test_config_error_is_a_value_error():
    assert issubclass(ConfigError, ValueError)


@pytest.mark.parametrize("old,new,match", [
    ("mass = 8400.0", "mass = nan", r"payload\.mass = nan"),
    ("mass = 8400.0", 'mass = "heavy"', r"payload\.mass = 'heavy'"),
    ("max_jerk = 0.5 ", "max_jerkk = 0.5 ", r"limits\.trolley\.max_jerkk"),
    ("phi_end_deg = 90", "phi_end_deg = 4", r"laydown\.phi_end_deg"),
    ("trolley_height = 12.0", "trolley_height = 8.0", r"crane\.trolley_height"),
])
def test_bad_toml_file(tmp_path, old, new, match):
    text = open("examples/ingot.toml").read()
    assert old in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError, match=match):
        load_task(p)


def test_invalid_toml_syntax_names_the_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[payload\nmass = 1\n")
    with pytest.raises(ConfigError, match="broken.toml.*not valid TOML"):
        load_task(p)


def test_missing_file_is_file_not_found():
    with pytest.raises(FileNotFoundError):
        load_task("examples/does_not_exist.toml")


# --------------------------------------------------------------- the Python API, same messages
AX = AxisLimits(0.5, 0.3, 0.5)


@pytest.mark.parametrize("build,match", [
    (lambda: Payload(-1.0, 10.0, 0.6), r"payload\.mass = -1\.0"),
    (lambda: Payload(8400.0, 0.0, 0.6), r"payload\.length = 0\.0"),
    (lambda: Payload(8400.0, 10.0, 2.01), r"payload\.mu_static = 2\.01"),
    (lambda: Payload(8400.0, NAN, 0.6), r"payload\.length = nan"),
    (lambda: Crane(0.0), r"crane\.trolley_height = 0\.0"),
    (lambda: AxisLimits(0.5, 0.0, 0.5, name="hoist"), r"limits\.hoist\.max_acceleration = 0\.0"),
    (lambda: Limits(math.radians(10), AxisLimits(-1.0, 0.3, 0.5), AX),
     r"limits\.axis\.max_velocity = -1\.0"),
    (lambda: LaydownSpec(math.radians(30), math.radians(20)), r"laydown\.phi_end_deg = 20"),
    (lambda: LaydownTask(Payload(8400.0, 10.0, 0.6), Crane(9.5),
                         Limits(math.radians(10), AX, AX), Margins(),
                         LaydownSpec(math.radians(5), math.radians(90))),
     r"crane\.trolley_height = 9\.5"),
])
def test_dataclasses_validate_on_construction(build, match):
    with pytest.raises(ConfigError, match=match):
        build()


def test_valid_edge_values_are_accepted():
    task_from_dict(_with("payload.mu_static", 2.0))
    task_from_dict(_with("laydown.phi_end_deg", 5.5))

"""Scenario loading and validation: Table 1 defaults, clear errors naming the TOML key."""

import math
from dataclasses import fields

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from liftoff import ConfigError, LiftScenario, load_scenario, scenario_from_dict
from liftoff.params import _PARTS, Friction, Ground


def test_defaults_are_table_1():
    sc = LiftScenario()
    assert (sc.ground.stiffness, sc.ground.damping) == (100000.0, 45000.0)
    assert (sc.rigging.stiffness, sc.rigging.damping) == (1132100.0, 11321.0)
    assert (sc.hook.stiffness, sc.hook.damping) == (0.0, 0.0)
    assert (sc.crane.pulley_stiffness, sc.crane.pulley_damping) == (60.0, 60.0)
    f = sc.friction
    assert (f.mu_kinetic, f.mu_static, f.stribeck_velocity) == (0.169, 0.316, 0.9)
    # the paper's "at most 2 mm at rest" on two corners
    assert sc.static_penetration <= 0.002


def test_example_is_the_paper_case_and_round_trips(paper_scenario):
    sc = paper_scenario
    assert sc.offset == 1.2
    assert sc.lift_height == 0.05                      # the paper's "5cm", kept
    assert sc.name == "liftoff_offcentre"
    assert sc.payload.inertia == pytest.approx(40.0 * (2.4**2 + 0.3**2) / 12.0)
    again = scenario_from_dict(sc.to_dict())
    assert again == sc


BAD = [
    ({"offset": "far"}, r"liftoff\.offset = 'far' is invalid: must be a number"),
    ({"offset": 1.0, "lift_height": -0.01}, r"liftoff\.lift_height = -0\.01 .*\(0, 10\]"),
    ({"offset": 1.0, "ground": {"stiffness": 0}}, r"liftoff\.ground\.stiffness = 0 .*N/m"),
    ({"offset": 1.0, "ground": {"damping": -1.0}}, r"liftoff\.ground\.damping = -1\.0"),
    ({"offset": 1.0, "friction": {"mu_kinetic": 0.5}},
     r"liftoff\.friction\.mu_kinetic = 0\.5 .*<= friction\.mu_static = 0\.316"),
    ({"offset": 1.0, "friction": {"law": "viscous"}},
     r"liftoff\.friction\.law = 'viscous' .*coulomb, bristle"),
    ({"offset": 1.0, "friction": {"law": "bristle", "mu_static": 0.0, "mu_kinetic": 0.0}},
     r"liftoff\.friction\.mu_kinetic = 0\.0 .*bristle"),
    ({"offset": 1.0, "friction": {"reg_velocity": 0.0}}, r"liftoff\.friction\.reg_velocity"),
    ({"offset": 1.0, "payload": {"mass": -40}}, r"liftoff\.payload\.mass = -40 .*kg"),
    ({"offset": 1.0, "payload": {"attach_half_span": 2.0}},
     r"liftoff\.payload\.attach_half_span = 2\.0 .*payload\.width / 2"),
    ({"offset": 1.0, "payload": {"colour": "red"}},
     r"liftoff\.payload\.colour = 'red' is invalid: unknown key"),
    ({"offset": 1.0, "hoist": {"speed": math.nan}}, r"liftoff\.hoist\.speed .*finite"),
    ({"offset": 1.0, "hoist": {"speed": True}}, r"liftoff\.hoist\.speed = True .*number"),
    ({"offset": 1.0, "crane": {"trolley_height": 1.0}},
     r"liftoff\.crane\.trolley_height = 1\.0 .*room for the hook"),
    ({"offset": 1.0, "rigging": {"length": 0.5}},
     r"liftoff\.rigging\.length = 0\.5 .*payload\.attach_half_span"),
    ({"offset": 1.0, "solver": {"rtol": 1.0}}, r"liftoff\.solver\.rtol = 1\.0"),
    ({"offset": 1.0, "offest": 1.0}, r"liftoff\.offest = 1\.0 is invalid: unknown key"),
    ({"lift_height": 0.05}, r"liftoff\.offset = None is invalid: required key is missing"),
    ({"offset": 1.0, "ground": 5}, r"liftoff\.ground = 5 is invalid: must be a table"),
]


@pytest.mark.parametrize("data, match", BAD)
def test_bad_values_name_the_key(data, match):
    with pytest.raises(ConfigError, match=match):
        scenario_from_dict(data)


def test_dataclasses_validate_on_construction_too():
    with pytest.raises(ConfigError, match=r"liftoff\.ground\.stiffness"):
        Ground(stiffness=-5.0)
    with pytest.raises(ConfigError, match=r"liftoff\.friction\.mu_static = 3"):
        Friction(mu_static=3)
    with pytest.raises(ValueError):          # ConfigError is a ValueError
        LiftScenario(offset=100.0)
    with pytest.raises(ConfigError, match=r"liftoff\.ground\.damping = None .*number"):
        Ground(damping=None)


def test_file_errors(tmp_path, example_path):
    p = tmp_path / "no_section.toml"
    p.write_text("[payload]\nmass = 1.0\n")
    with pytest.raises(ConfigError, match=r"liftoff = None .*required section is missing"):
        load_scenario(p)
    p.write_text("[liftoff\noffset = 1\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(p)
    text = example_path.read_text().replace("stiffness = 100000.0", "stifness = 100000.0")
    p.write_text(text)
    with pytest.raises(ConfigError, match=r"liftoff\.ground\.stifness .*unknown key"):
        load_scenario(p)
    with pytest.raises(FileNotFoundError):
        load_scenario(tmp_path / "missing.toml")


_NUMERIC = {part: [f.name for f in fields(cls) if f.name != "law"]
            for part, cls in _PARTS.items()}


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(sorted(_NUMERIC)), st.data(),
       st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                 st.text(max_size=3), st.booleans(), st.none()))
def test_any_value_either_builds_or_raises_config_error(part, data, value):
    key = data.draw(st.sampled_from(_NUMERIC[part]))
    try:
        scenario_from_dict({"offset": 1.2, part: {key: value}})
    except ConfigError as exc:
        assert exc.key.startswith("liftoff.")

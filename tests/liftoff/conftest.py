"""Shared fixtures for the lift-off tests: the paper case is simulated once per session."""

from pathlib import Path

import pytest

from liftoff import load_scenario, simulate

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "liftoff_offcentre.toml"


@pytest.fixture(scope="session")
def example_path():
    return EXAMPLE


@pytest.fixture(scope="session")
def paper_scenario():
    return load_scenario(EXAMPLE)


@pytest.fixture(scope="session")
def paper_result(paper_scenario):
    """The paper's case, 30 s at 1 kHz with CVODES (about 0.1-0.3 s)."""
    res = simulate(paper_scenario, 30.0, output_rate_hz=1000)
    assert res.success, res.message
    return res

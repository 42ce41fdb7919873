"""Every field of every option object is validated in the API, once, with the one
ConfigError keyed as the TOML file or CLI spells it (``solver.n_intervals``).

The table must name every field of each option class: a new field without a check (and a
row here) fails ``test_the_table_covers_every_field``."""

from __future__ import annotations

import dataclasses
import math

import pytest

from crane_core.config import ConfigError
from laydown_opt import SolverOptions
from laydown_opt.execution.params import ExecutionParams
from laydown_opt.verify import VerifyOptions

BAD = {
    SolverOptions: {
        "n_intervals": [3, 2001, 60.5, "60", True],
        "degree": [0, 10],
        "scheme": ["gauss"],
        "tol": [0.0, -1.0, math.nan, 1.0],
        "acceptable_tol": [0.0, math.inf],
        "max_iter": [0, -5],
        "max_wall_time": [0.0, -1.0, math.inf],
        "linear_solver": ["", 3],
        "verbose": [1, "yes"],
        "smooth_weight": [-1e-3, math.nan],
        "smooth_weight_user": [-0.1, 101.0, math.nan],
        "dense_per_interval": [0, 1, 1001],
        "dense_tol": [-1e-6, 0.5],
        "max_dense_rounds": [-1, 51],
        "active_tol": [-1.0, 0.6],
        "backoff": [-1e-3, 0.2],
        "expand": [0, None],
        "coarse_intervals": [-1, 2001],
        "angles": ["implicit"],
        "ipopt_options": [("tol", 1e-8), [("tol", 1e-8)], (("tol",),)],
        "fatrop_options": [("tol", 1e-8), [("tol", 1e-8)], (("tol",),), ((1, 2),)],
        "solver": ["snopt", 1],
        "transcription": ["collocation"],
        "compile": [1, "yes"],
        "stop_aware": [1, None],
        "fatrop_mu_init": [0.0, -1.0, math.nan],
        "fatrop_guard": [-1.0, 1001.0, math.nan, math.inf, "3"],
        "warm_mu_init": [0.0, -1.0, math.inf],
        "warm_race": [1, "yes", None],
    },
}
BAD[ExecutionParams] = {f.name: ([1, "yes"] if f.name == "calibrate_hoist" else
                                  [math.nan, "1", True] + ([-1.0] if f.name in (
                                      "rope_extra", "cable_damping_ratio",
                                      "ground_damping_ratio", "mu_kinetic", "bristle_damping",
                                      "bristle_viscous", "settle_time") else [0.0]))
                        for f in dataclasses.fields(ExecutionParams)}
BAD[VerifyOptions] = {
    "atol": [-1e-6, 0.2, math.nan, "1e-6"],
    "rtol_limits": [-1e-9, 0.5, math.inf],
    "substeps": [0, 1001, 2.5, "4"],
    "check_stops": [1, None],
    "require_safe_stops": [0, "yes"],
    "stop_points": [1, 10001, 8.5],
    "refine_points": [1, 10001, None],
    "stop_margins": ["nominal", None],
    "stop_synchronization": ["coordinate", 0],
    "tol_phi": [-1e-4, 0.2],
    "tol_theta": [-1e-3, math.nan],
    "tol_rate": [-1e-6, True],
    "tol_pos": [-1e-6, 1.0],
}
PREFIX = {SolverOptions: "solver.", ExecutionParams: "execution.", VerifyOptions: "verify."}


@pytest.mark.parametrize("cls", list(BAD))
def test_the_table_covers_every_field(cls):
    names = {f.name for f in dataclasses.fields(cls)}
    assert names <= set(BAD[cls]) | _NEW_FIELDS.get(cls, set()), sorted(names - set(BAD[cls]))


_NEW_FIELDS: dict = {}


@pytest.mark.parametrize("cls, field, value", [
    (cls, f, v) for cls, rows in BAD.items() for f, vals in rows.items() for v in vals])
def test_every_bad_value_is_a_config_error_naming_its_key(cls, field, value):
    with pytest.raises(ConfigError) as err:
        cls(**{field: value})
    assert err.value.key == PREFIX[cls] + field
    assert str(err.value).startswith(f"{PREFIX[cls]}{field} = ")


@pytest.mark.parametrize("cls", list(BAD))
def test_the_defaults_are_valid_and_survive_a_round_trip(cls):
    opts = cls()
    assert dataclasses.replace(opts) == opts


def test_acceptable_tol_below_tol_names_the_rule():
    with pytest.raises(ConfigError, match=r"solver\.acceptable_tol .* >= solver\.tol"):
        SolverOptions(tol=1e-5, acceptable_tol=1e-6)


def test_default_back_end_is_fatrop_where_it_applies_and_ipopt_elsewhere():
    assert SolverOptions().solver == "fatrop"
    assert SolverOptions(transcription="mx").solver == "ipopt"
    assert SolverOptions(angles="variables").solver == "ipopt"
    assert SolverOptions(solver="ipopt").solver == "ipopt"
    with pytest.raises(ConfigError) as err:  # an explicit FATROP where it cannot run
        SolverOptions(solver="fatrop", transcription="mx")
    assert err.value.key == "solver.solver"

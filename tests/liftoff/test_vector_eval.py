"""The numpy translation of an SX function evaluates what CasADi's own VM evaluates."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from liftoff.vector_eval import Unsupported, VectorisedFunction


def _reference(fn, *inputs):
    """CasADi's VM, one point at a time (the independent evaluator)."""
    n = np.atleast_2d(inputs[0]).shape[1]
    rows = []
    for k in range(n):
        args = [np.atleast_2d(a)[:, k] for a in inputs]
        rows.append(np.concatenate([np.array(v, dtype=float).ravel(order="F")
                                    for v in fn.call(args)]))
    return np.array(rows)


def test_every_translated_operation_matches_casadi():
    x = ca.SX.sym("x", 3)
    t = ca.SX.sym("t")
    a, b, c = x[0], x[1], x[2]
    exprs = [
        a + b, a - b, a * b, a / (1.5 + b**2), -a, a**2, 2 * a, 1 / (2 + c), ca.sqrt(b**2 + 1),
        ca.sin(a), ca.cos(b), ca.tan(0.3 * c), ca.exp(0.5 * a), ca.log(1 + b**2), ca.fabs(c),
        ca.tanh(a), ca.atan(b), ca.asin(0.5 * ca.tanh(c)), ca.acos(0.5 * ca.tanh(a)),
        ca.sinh(0.5 * b), ca.cosh(0.5 * c), ca.floor(3 * a), ca.ceil(3 * b), ca.sign(c),
        ca.fmax(a, b), ca.fmin(b, c), ca.atan2(a, b), ca.hypot(a, c), ca.power(b**2 + 1, a),
        (b**2 + 1) ** 2.5, a < b, a <= c, a == b, a != c, ca.logic_and(a > 0, b > 0),
        ca.logic_or(a > 0, c > 0), ca.logic_not(a > 0),
        # if_else on a comparison (the product path) and on a plain value (np.where)
        ca.if_else(a > b, c * t, 0.0), ca.if_else(c, a, 0.0),
        ca.if_else(a > 0, ca.fmax(a, b), ca.fmin(b, c)),
        # a branch that is infinite where it is not taken must still give exactly 0
        ca.if_else(a > 0, 1.0 / ca.fmax(a, 0.0), 0.0),
        ca.SX(1.25), t,
    ]
    fn = ca.Function("f", [t, x], [ca.vertcat(*exprs[:20]), ca.vertcat(*exprs[20:])])
    rng = np.random.default_rng(3)
    X = rng.uniform(-2, 2, (3, 257))
    X[:, :4] = [[0.0, 1.0, -1.0, 0.0], [0.0, 1.0, 2.0, -3.0], [1.0, 0.0, 0.0, 0.5]]  # ties
    T = rng.uniform(0, 5, 257)
    vf = VectorisedFunction(fn)
    vf.BLOCK = 100                       # several blocks, the last one short
    got = vf(T, X)
    ref = _reference(fn, T[None, :], X)
    assert got.shape == ref.shape == (257, len(exprs))
    assert np.isfinite(ref).all()
    # same IEEE operations; elementary functions may differ from libm in the last bit
    np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-14)


def test_model_outputs_match_casadi_map():
    from liftoff import load_scenario
    from liftoff.model import build_model

    sc = load_scenario("examples/liftoff_offcentre.toml")
    m = build_model(sc)
    rng = np.random.default_rng(0)
    s0 = np.array(m.s0)
    S = s0[:, None] + rng.normal(0, 1, (10, 300)) * np.array(
        [0.05, 0.003, 0.02, 0.05, 0.3, 0.05, 0.2, 0.3, 1e-6, 1e-6])[:, None]
    T = rng.uniform(0, 30, 300)
    got = VectorisedFunction(m.outputs)(T, S)
    ref = np.array(m.outputs.map(300)(T[None, :], S)).T
    # some samples penetrate the ground, some slacken a leg: both branches are covered
    assert (ref[:, 4] < 0).any() and (ref[:, 4] > 0).any()
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-9)


def test_unknown_operation_is_refused():
    x = ca.SX.sym("x")
    with pytest.raises(Unsupported):
        VectorisedFunction(ca.Function("g", [x], [ca.erf(x)]))
    with pytest.raises(Unsupported):
        y = ca.MX.sym("y")
        VectorisedFunction(ca.Function("h", [y], [2 * y]))


def test_3d_model_outputs_match_casadi_per_point():
    """The 3-D outputs (about 1000 instructions: quaternion, four corners, 2-D friction)
    through the numpy translation equal CasADi's VM point by point, on states that put
    some corners into the ground and lift others, and slacken some legs."""
    from liftoff.spatial import load_scenario3d
    from liftoff.spatial.simulate import build_model3d

    sc = load_scenario3d("examples/liftoff_diagonal.toml")
    m = build_model3d(sc)
    rng = np.random.default_rng(1)
    s0 = np.array(m.s0)
    scale = np.r_[[0.05, 0.003, 0.05], [0.02] * 4, [0.05, 0.05], [0.3] * 3, [0.3] * 3,
                  [0.3, 0.3], [1e-6] * (s0.size - 17)]
    S = s0[:, None] + rng.normal(0, 1, (s0.size, 200)) * scale[:, None]
    T = rng.uniform(0, 30, 200)
    got = VectorisedFunction(m.outputs)(T, S)
    ref = _reference(m.outputs, T[None, :], S)
    names = list(m.output_names)
    fn = ref[:, names.index("normal_cp")]
    legs = [ref[:, i] for i, n in enumerate(names) if n.startswith("sling_")]
    assert (fn > 0).any() and (fn == 0).any()           # both contact branches
    assert any((v > 0).any() and (v == 0).any() for v in legs)   # taut and slack
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-9)


def test_3d_simulation_series_are_the_model_outputs():
    """simulate3d's long-grid outputs (the vectorised path) sit in the columns of their
    names: at sampled rows they equal the model's output function at that state."""
    from liftoff.simulate import VECTORISE_MIN_SAMPLES
    from liftoff.spatial import load_scenario3d, simulate3d
    from liftoff.spatial.simulate import build_model3d

    sc = load_scenario3d("examples/liftoff_diagonal.toml")
    res = simulate3d(sc, t_end=2.0, output_rate_hz=1000.0)
    assert res.success and res.t.size >= VECTORISE_MIN_SAMPLES
    m = build_model3d(sc)
    for i in (0, 7, 1000, res.t.size - 1):
        y = np.array(m.outputs(res.t[i], res.states[i])).ravel()
        for k, name in enumerate(m.output_names):
            assert res[name][i] == pytest.approx(y[k], rel=1e-13, abs=1e-9), (name, i)

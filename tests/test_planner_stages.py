"""Stage-structured transcription: compiled stage functions, their cache, the back-ends,
and the tension-rate and stop models (issues 11 and 12)."""

from __future__ import annotations

import logging
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from laydown_opt import load_task
from laydown_opt.model.dynamics import evaluate
from laydown_opt.model.loads import tension_rate
from laydown_opt.planner import compiled
from laydown_opt.planner.stages import Structure, stop_rate_sym

SMALL = Structure(1, "radau", 1, "time", False, False)
"""A small structure (one point per interval): quick to compile in the cache tests."""


@pytest.fixture(autouse=True)
def _compiling(monkeypatch):
    # the suite runs uncompiled (tests/conftest.py: a first compile costs more than it saves
    # in a short process); this module is the compiled path's, in this process and in the
    # subprocesses it starts
    monkeypatch.setenv("LAYDOWN_OPT_COMPILE", "1")


def test_the_environment_switch_disables_compiling(monkeypatch, caplog):
    monkeypatch.setattr(compiled, "_LOADED", {})
    monkeypatch.setenv("LAYDOWN_OPT_COMPILE", "0")
    monkeypatch.setattr(compiled, "_compile", lambda *a: pytest.fail("compiled anyway"))
    with caplog.at_level(logging.INFO, logger="laydown_opt.planner.compiled"):
        _, how = compiled.stage_functions(SMALL, compiled=True)
    assert how == "uncompiled" and not caplog.records
    monkeypatch.setenv("LAYDOWN_OPT_COMPILE", "1")
    assert compiled.compile_allowed()


def _random_inputs(fn, rng):
    return [rng.uniform(0.2, 0.8, fn.sparsity_in(i).shape) for i in range(fn.n_in())]


def test_compiled_and_uncompiled_agree_to_1e9(tmp_path, monkeypatch):
    monkeypatch.setenv("LAYDOWN_OPT_CACHE", str(tmp_path))
    monkeypatch.setattr(compiled, "_LOADED", {})
    sx, how0 = compiled.stage_functions(SMALL, compiled=False)
    so, how1 = compiled.stage_functions(SMALL, compiled=True)
    assert how0 == "uncompiled" and how1 == "compiled"
    rng = np.random.default_rng(1)
    n_finite = n_all = 0
    for _ in range(5):
        for name, f in sx.items():
            args = _random_inputs(f, rng)
            for a, b in zip(f.call(args), so[name].call(args)):
                a, b = np.asarray(a), np.asarray(b)
                scale = max(1.0, float(np.nanmax(np.abs(a), initial=0.0)))
                assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * scale, equal_nan=True), name
                n_finite += int(np.isfinite(a).sum())
                n_all += a.size
    assert n_finite > 0.5 * n_all  # most random points are reachable configurations


def test_corrupted_cache_is_rebuilt_not_trusted(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("LAYDOWN_OPT_CACHE", str(tmp_path))
    monkeypatch.setattr(compiled, "_LOADED", {})
    compiled.stage_functions(SMALL, compiled=True)
    so = next(tmp_path.glob("*.so"))
    good = so.read_bytes()
    bad = so.with_name("bad.tmp")
    bad.write_bytes(good[: len(good) // 3])  # truncated by a crash (a new inode: the
    os.replace(bad, so)                      # library loaded above stays mapped intact)
    monkeypatch.setattr(compiled, "_LOADED", {})
    with caplog.at_level(logging.WARNING):
        _, how = compiled.stage_functions(SMALL, compiled=True)
    assert how == "compiled"
    assert "checksum" in caplog.text
    assert len(so.read_bytes()) > len(good) // 3  # rebuilt in full


def test_no_compiler_falls_back_with_a_log_line(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("LAYDOWN_OPT_CACHE", str(tmp_path))
    monkeypatch.setattr(compiled, "_LOADED", {})
    monkeypatch.setattr(compiled, "find_compiler", lambda: None)
    with caplog.at_level(logging.INFO):
        fns, how = compiled.stage_functions(SMALL, compiled=True)
    assert how == "uncompiled"
    assert "no C compiler" in caplog.text
    assert not list(tmp_path.glob("*.so"))


@pytest.mark.slow
def test_cache_survives_two_processes_compiling_at_once(tmp_path):
    code = textwrap.dedent("""
        from laydown_opt.planner import compiled
        from laydown_opt.planner.stages import Structure
        fns, how = compiled.stage_functions(Structure(1, "radau", 1, "time", False, False))
        import numpy as np
        f = fns["interval_fg"]
        print(how, float(np.asarray(f(np.full(18, 0.5)[:f.size1_in(0)],
                                      np.full(f.size1_in(1), 0.5))[1]).sum()))
    """)
    env = {**os.environ, "LAYDOWN_OPT_CACHE": str(tmp_path)}
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    vals = [float(o[0].split()[-1]) for o in outs]
    assert vals[0] == vals[1]
    assert len(list(tmp_path.glob("*.so"))) == 1
    assert not list(tmp_path.glob(".build-*"))  # temporary build directories cleaned up


def test_tension_rate_is_the_time_derivative_of_the_tension():
    """Exact dT/dt along a constant-jerk motion equals the central difference of T."""
    task = load_task("examples/ingot.toml")
    p, H = task.payload, task.crane.trolley_height
    x0, v0, a0, j = 3.0, 0.05, 0.02, -0.01
    l0, lv, la, lj = H - p.length * 0.9, 0.04, 0.01, 0.005
    t = np.array([0.4, 0.8, 1.3])
    eps = 1e-5

    def state(tt):
        return (x0 + v0 * tt + a0 * tt**2 / 2 + j * tt**3 / 6, v0 + a0 * tt + j * tt**2 / 2,
                a0 + j * tt, l0 + lv * tt + la * tt**2 / 2 + lj * tt**3 / 6,
                lv + la * tt + lj * tt**2 / 2, la + lj * tt)

    Tp = evaluate(p, H, *state(t + eps))["T"]
    Tm = evaluate(p, H, *state(t - eps))["T"]
    rate = tension_rate(p, H, *state(t), j, lj)
    assert np.allclose(rate, (Tp - Tm) / (2 * eps), rtol=1e-5)


def test_stop_rate_bounds_the_binding_drive_from_above_within_9_percent():
    rng = np.random.default_rng(3)
    cx, cl = 2.0, 0.7
    for _ in range(200):
        v = rng.uniform(0.05, 1, 2) * rng.choice([-1, 1], 2)  # away from the sgn smoothing
        a = rng.uniform(-0.9, 0.9, 2)  # (near a = -1 the smoothed sgn makes it larger)
        zs = [None, v[0], a[0], None, v[1], a[1]]
        lam = stop_rate_sym(zs, cx, cl, np.sqrt)
        # exact: largest lambda with |a_i - lambda c_i v_i| <= 1 on both axes (scaled units)
        mus = [(1 + ai * np.sign(vi)) / (c * abs(vi)) for vi, ai, c in
               ((v[0], a[0], cx), (v[1], a[1], cl)) if abs(vi) > 1e-3]
        if not mus:
            continue
        exact = min(mus)
        assert lam >= exact * (1 - 1e-3)
        assert lam <= exact * 2 ** (1 / 8) * (1 + 1e-3)
        # at the bound's rate at least one drive is at (or beyond) its limit
        worst = max(abs(a[0] - lam * cx * v[0]), abs(a[1] - lam * cl * v[1]))
        assert worst >= 1 - 1e-3


@pytest.fixture(scope="module")
def ingot():
    return load_task("examples/ingot.toml")


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_planned_tension_rate_respects_delta_m_g_omega_densely(ingot, solver):
    from laydown_opt.model.loads import rocking_omega
    from laydown_opt import LaydownProblem, SolverOptions

    plan = LaydownProblem(SolverOptions(n_intervals=40, solver=solver)).solve(ingot)
    assert plan.success, plan.message
    tq = np.linspace(0, plan.duration, 40 * 20 + 1)
    st = plan.state_at(tq)
    p, H = ingot.payload, ingot.crane.trolley_height
    ev = evaluate(p, H, st["x"], st["x_dot"], st["x_ddot"], st["l"], st["l_dot"], st["l_ddot"])
    rate = tension_rate(p, H, st["x"], st["x_dot"], st["x_ddot"], st["l"], st["l_dot"],
                        st["l_ddot"], st["x_jerk"], st["l_jerk"])
    om = rocking_omega(ingot, p, ev["phi"], ev["theta"], st["l"], ev["T"])
    cap = ingot.margins.tension_rate_delta * p.mass * 9.81 * om
    assert np.all(np.abs(rate) <= cap * (1 + 1e-3) + 1e-6 * p.mass * 9.81)
    assert "tension_rate" in plan.margins


def test_both_solvers_give_the_same_duration(ingot):
    from laydown_opt import LaydownProblem, SolverOptions

    d = {}
    for solver in ("ipopt", "fatrop"):
        plan = LaydownProblem(SolverOptions(n_intervals=40, solver=solver)).solve(ingot)
        assert plan.success, plan.message
        d[solver] = plan.duration
    assert d["fatrop"] == pytest.approx(d["ipopt"], rel=1e-3)


def test_stop_aware_plan_keeps_the_stop_forces_safe_at_every_node(ingot):
    from laydown_opt import LaydownProblem, SolverOptions

    # the stop family's physics, not the compiled path (tested above): uncompiled, so a
    # fresh cache does not compile two more structures for it
    plan = LaydownProblem(SolverOptions(n_intervals=40, solver="fatrop", stop_aware=True,
                                        compile=False)).solve(ingot)
    assert plan.success, plan.message
    assert plan.margins["stop"].min() >= -1e-6
    base = LaydownProblem(SolverOptions(n_intervals=40, solver="fatrop",
                                        compile=False)).solve(ingot)
    assert plan.duration >= base.duration * (1 - 1e-6)   # a constraint cannot shorten it
    assert math.isfinite(plan.duration)


def test_assembled_lagrangian_gradient_is_lam_f_grad_f_plus_jacobian_transpose_lam(ingot):
    """FATROP's grad_gamma is summed from the Hessian blocks' own gradients (no second
    Jacobian): it must equal lam_f grad f + J' lam_g of the assembled f and J, at a
    reachable point of the ingot (the envelope guess) with random multipliers."""
    import casadi as ca

    from laydown_opt import LaydownProblem, SolverOptions
    from laydown_opt.model.constraints import FAMILIES
    from laydown_opt.planner.guess import initial_guess
    from laydown_opt.planner.problem import _stage_params
    from laydown_opt.planner.transcription import assemble

    N = 6
    prob = LaydownProblem(SolverOptions(n_intervals=N, solver="fatrop", compile=False))
    b = prob._built
    nlp, cache = assemble(b.layout, b.fns, "fatrop")
    g = initial_guess(ingot, N, None)
    T_ref = float(g["t"][-1])
    x = prob._guess_vector(ingot, g, T_ref)
    p = _stage_params(ingot, T_ref, {f: 0.0 for f in FAMILIES}, 1e-3, 0.0, N, 1e-3)
    lam = np.random.default_rng(4).normal(size=b.layout.n_g)
    gg, _ = cache["nlp_hess_l"](x, p, 0.7, lam)
    _, J = cache["nlp_jac_g"](x, p)
    ref = (0.7 * np.asarray(cache["nlp_grad_f"](x, p)).ravel()
           + np.asarray(ca.mtimes(J.T, lam)).ravel())
    assert np.all(np.isfinite(ref)) and np.abs(ref).max() > 1e-3
    assert np.allclose(np.asarray(gg).ravel(), ref, rtol=1e-12,
                       atol=1e-12 * np.abs(ref).max())


def test_cache_key_follows_the_constants_not_a_later_edit(monkeypatch):
    """The key is read once per process (a source edited under a running process does not
    re-key the functions it built) and changes with the value of a constant the stage
    functions use."""
    from laydown_opt.planner import options
    from laydown_opt.planner.compiled import cache_key

    monkeypatch.setattr(compiled, "_SOURCE_DIGEST", [])
    k0 = cache_key(SMALL)
    with monkeypatch.context() as m:
        m.setattr(compiled.Path, "read_bytes", lambda self: b"edited")
        assert cache_key(SMALL) == k0
    monkeypatch.setattr(compiled, "_SOURCE_DIGEST", [])
    monkeypatch.setattr(options, "PHI_OVERSHOOT", options.PHI_OVERSHOOT * 2)
    assert cache_key(SMALL) != k0

"""The compiled path of simulate() (liftoff.compiled, crane_core.ccache) against CasADi's.

The suite runs with ``CRANE_COMPILE=0`` (tests/conftest.py); these tests switch it on for
themselves, with a cache directory of their own, and compile the paper case once
(about 1-1.5 s).
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from crane_core import ccache
from liftoff import simulate
from liftoff.model import build_model

CORNERS = ("corner_c_x", "corner_c_y", "corner_d_x", "corner_d_y")


@pytest.fixture(scope="module")
def compiling(tmp_path_factory):
    """Compiling allowed, into a fresh cache directory."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(ccache.COMPILE_ENV, "1")
        mp.setenv(ccache.CACHE_ENV, str(tmp_path_factory.mktemp("ccache")))
        yield mp


@pytest.fixture(scope="module")
def compiled_result(compiling, paper_scenario):
    res = simulate(paper_scenario, 30.0, output_rate_hz=1000, compiled=True)
    assert res.success, res.message
    return res


def test_compiled_and_casadi_paths_agree_on_the_paper_case(compiled_result, paper_result):
    """Two integrations of one ODE with one method (BDF) and tolerance: the step
    sequences differ, so they agree to the integration tolerance, not to the bit."""
    a, b = paper_result, compiled_result
    if a.compiled:                     # the suite run with CRANE_COMPILE=1
        a = simulate(a.scenario, 30.0, output_rate_hz=1000, compiled=False)
    assert b.compiled and not a.compiled
    assert np.array_equal(a.t, b.t)
    for k in CORNERS:                  # rtol 1e-5 on ~2 m paths; measured 1.2e-5 m
        assert np.max(np.abs(a[k] - b[k])) < 1e-4
    ma, mb = a.metrics(), b.metrics()
    assert abs(ma["liftoff_time_s"] - mb["liftoff_time_s"]) < 1e-3       # one 1 kHz sample
    assert ma["slide_distance_m"] == pytest.approx(mb["slide_distance_m"], abs=1e-3)
    assert ma["peak_rigging_tension_N"] == pytest.approx(mb["peak_rigging_tension_N"],
                                                         rel=1e-3)
    assert ma["impacts_after_liftoff"] == mb["impacts_after_liftoff"]
    ea, eb = a.events(), b.events()
    assert [(e["corner"], e["kind"]) for e in ea] == [(e["corner"], e["kind"]) for e in eb]
    assert max(abs(x["t"] - y["t"]) for x, y in zip(ea, eb)) < 2e-3


def test_compiled_outputs_are_the_casadi_expression(compiled_result):
    """The C outputs at the compiled run's own states equal CasADi's evaluation of the
    same SX function (same IEEE operations; no fast-math)."""
    from liftoff.compiled import compiled_model

    model = build_model(compiled_result.scenario)
    cm = compiled_model(model)
    idx = np.arange(0, compiled_result.t.size, 997)
    t, S = compiled_result.t[idx], compiled_result.states[idx]
    Y = cm.outputs(t, S)
    Yc = np.array(model.outputs.map(idx.size)(t[None, :], S.T)).T
    assert np.allclose(Y, Yc, rtol=1e-12, atol=1e-9)
    bad = S.copy()
    bad[3, 0] = np.nan                 # a non-finite state gives a NaN output row
    Yb = cm.outputs(t, bad)
    assert np.isnan(Yb[3]).all() and np.isfinite(np.delete(Yb, 3, axis=0)).all()


def test_compiled_integrator_reports_a_failure_and_keeps_the_rows_reached(compiled_result):
    """From the 12 s state, 0.1 s output intervals and at most 60 steps per interval: the
    calm ones need about 20, the interval of corner D's touch-down at 12.28 s more, so
    CVODES stops there; the rows before it are kept, the rest are NaN."""
    from liftoff.compiled import compiled_model

    model = build_model(compiled_result.scenario)
    cm = compiled_model(model)
    tout = np.linspace(12.0, 16.0, 41)[1:]
    s12 = compiled_result.states[12000]
    S, ok, msg, stats = cm.integrate(12.0, s12, tout, 1e-5, 1e-7, max_num_steps=60)
    assert not ok and "mxstep" in msg and stats["steps"] > 60
    reached = np.isfinite(S).all(axis=1)
    k = int(reached.sum())
    assert 1 <= k <= 2 and reached[:k].all() and np.isnan(S[k:]).all()
    full = compiled_result.states[12000 + 100 * np.arange(1, k + 1)]
    assert np.max(np.abs(S[:k, :4] - full[:, :4])) < 1e-4   # the same states up to there


def test_corrupted_library_is_rebuilt_not_trusted(compiling, tmp_path, monkeypatch):
    monkeypatch.setenv(ccache.CACHE_ENV, str(tmp_path))
    src = {"k.c": "int k_answer(void) { return 42; }\n"}
    so = ccache.shared_library("test", "k", src, [])
    assert so is not None and so.exists()
    good = so.read_bytes()
    so.write_bytes(good[: len(good) // 2])           # truncated by a crash, say
    again = ccache.shared_library("test", "k", src, [])
    assert again == so and so.read_bytes() == good   # rebuilt, same bytes as before
    import ctypes

    assert ctypes.CDLL(str(so)).k_answer() == 42
    # another source is another key, so another file
    other = ccache.shared_library("test", "k", {"k.c": src["k.c"] + "\n"}, [])
    assert other != so


def test_without_a_compiler_simulate_falls_back_to_casadi(compiling, paper_scenario,
                                                         monkeypatch, tmp_path, caplog):
    import liftoff.compiled as lc

    monkeypatch.setenv(ccache.CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(ccache, "find_compiler", lambda: None)
    monkeypatch.setattr(lc, "_COMPILED", {})
    sc = paper_scenario.with_(offset=1.0)             # a model not compiled yet
    with caplog.at_level(logging.INFO, logger="crane_core.ccache"):
        res = simulate(sc, 2.0, output_rate_hz=100)
    assert res.success and not res.compiled
    assert "no C compiler" in caplog.text
    monkeypatch.setenv(ccache.COMPILE_ENV, "0")       # the switch: nothing compiled
    assert lc.compiled_model(build_model(sc)) is None


def test_streamed_run_uses_the_same_compiled_integrator(compiled_result):
    """stream_csv integrates its first chunk exactly as simulate() does on the compiled
    path (same driver, same output times): identical rows up to the last steps before the
    chunk's end; later chunks restart CVODES and agree to the integration tolerance."""
    import io

    from liftoff.stream import stream_csv

    buf = io.StringIO()
    stream_csv(compiled_result.scenario, 6.0, buf, 1000.0, chunk_samples=2000)
    lines = buf.getvalue().splitlines()
    ref = compiled_result.csv_text().splitlines()
    assert lines[1:1951] == ref[1:1951]
    got = np.loadtxt(io.StringIO("\n".join(lines)), delimiter=",", skiprows=1)
    want = np.loadtxt(io.StringIO("\n".join(ref[:6002])), delimiter=",", skiprows=1)
    pos = [i for i, c in enumerate(lines[0].split(",")) if c.endswith("_m")]
    assert np.abs(got[:, pos] - want[:, pos]).max() < 1e-5          # m


def test_a_signal_during_the_compiled_integration_stops_it_and_is_raised(compiled_result):
    """The driver polls PyErr_CheckSignals every 500 RHS evaluations; a signal handler
    that raises (as crane_core.signals' does) runs in that poll, stops CVODES and its
    exception is raised by integrate().  SIGALRM stands for SIGINT: an interval timer
    sends it every millisecond (from the kernel, without the GIL the call holds)."""
    import signal

    from liftoff.compiled import compiled_model

    model = build_model(compiled_result.scenario)
    cm = compiled_model(model)
    tout = np.linspace(0.0, 30.0, 3001)[1:]
    state = {"raised": 0}

    def handler(signum, frame):
        if not state["raised"]:
            state["raised"] += 1
            raise KeyboardInterrupt

    import time

    c0 = time.process_time()
    cm.integrate(0.0, model.s0, tout, 1e-10, 1e-12)             # about 20000 RHS calls
    full = time.process_time() - c0
    previous = signal.signal(signal.SIGALRM, handler)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.001, 0.001)
        c0 = time.process_time()
        with pytest.raises(KeyboardInterrupt) as info:
            cm.integrate(0.0, model.s0, tout, 1e-10, 1e-12)
        stopped = time.process_time() - c0
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0, 0.0)
        signal.signal(signal.SIGALRM, previous)
    # stopped at a poll (within 500 RHS calls of the first signal), not after the run
    assert stopped < 0.5 * full
    # raised inside integrate() (through the handler's frame), not after the call
    names = [(e.path.name, e.name) for e in info.traceback]
    assert ("compiled.py", "integrate") in names and names[-1][1] == "handler"


def test_default_compiles_at_the_second_call_at_a_long_horizon_or_when_cached(
        compiling, paper_scenario, monkeypatch, tmp_path):
    """compiled=None: a single short run of a new scenario stays on CasADi's integrator
    (compiling would cost more than it saves), the second call compiles, a later process
    finds the library on disk, a long horizon compiles at once."""
    import sys

    import liftoff.compiled as lc

    ls = sys.modules["liftoff.simulate"]
    monkeypatch.setenv(ccache.CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(lc, "_COMPILED", {})
    monkeypatch.setattr(ls, "_CALLS", {})
    sc = paper_scenario.with_(offset=0.9)
    first, second = simulate(sc, 1.0, 100), simulate(sc, 1.0, 100)
    assert not first.compiled and second.compiled
    # its own library, not the paper case's loaded earlier (same symbol names): the
    # 0.9 m offset, to the integration tolerance of CasADi's run
    for k in CORNERS:
        assert np.max(np.abs(first[k] - second[k])) < 1e-4
    assert second["payload_x"][0] == pytest.approx(-0.9, abs=0.01)
    assert len(list(tmp_path.glob("liftoff/*.so"))) == 1
    monkeypatch.setattr(lc, "_COMPILED", {})          # another process: only the disk
    monkeypatch.setattr(ls, "_CALLS", {})
    assert simulate(sc, 1.0, 100).compiled
    monkeypatch.setattr(ls, "COMPILE_HORIZON_S", 1.0)
    assert simulate(paper_scenario.with_(offset=0.8), 1.0, 100).compiled
    assert not simulate(paper_scenario.with_(offset=0.7), 1.0, 100, compiled=False).compiled


def test_concurrent_processes_compiling_one_library_both_succeed(compiling, tmp_path):
    """Each process compiles in its own temporary directory and publishes atomically:
    three at once all get a complete library with a matching checksum."""
    import os
    import subprocess
    import sys

    code = ("import ctypes, sys; from crane_core import ccache; "
            "p = ccache.shared_library('test', 'race', "
            "{'r.c': 'int race(void) { return 7; }\\n'}, []); "
            "sys.exit(0 if p is not None and ctypes.CDLL(str(p)).race() == 7 else 3)")
    env = {**os.environ, ccache.CACHE_ENV: str(tmp_path), ccache.COMPILE_ENV: "1",
           "PYTHONPATH": os.pathsep.join(sys.path)}
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env) for _ in range(3)]
    assert [p.wait(timeout=60) for p in procs] == [0, 0, 0]
    so = list((tmp_path / "test").glob("race-*.so"))
    assert len(so) == 1 and ccache.trusted(so[0])
    assert not list((tmp_path / "test").glob(".build-*"))     # no temporary left behind


def test_a_cvodes_without_the_sundials_26_api_is_not_driven(compiling, paper_scenario,
                                                          monkeypatch, tmp_path, caplog):
    """The driver declares sundials 2.6 prototypes: a plugin lacking one of them (as a
    later sundials would, without CVSpgmr) gets CasADi's integrator, never the driver."""
    import liftoff.compiled as lc

    assert lc._cvodes_libs() is not None          # this CasADi's plugin has the API
    monkeypatch.setenv(ccache.CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(lc, "_COMPILED", {})
    monkeypatch.setattr(lc, "SUNDIALS_26_SYMBOLS", lc.SUNDIALS_26_SYMBOLS + ("CVSpgmr_v9",))
    sc = paper_scenario.with_(offset=1.1)
    with caplog.at_level(logging.INFO, logger="liftoff.compiled"):
        assert lc.compiled_model(build_model(sc)) is None
        res = simulate(sc, 2.0, output_rate_hz=100, compiled=True)
    assert res.success and not res.compiled
    assert "sundials 2.6 API" in caplog.text

"""A warm re-solve raced against a cold solve (SolverOptions.warm_race, guard.race): the
first contender to converge wins, the others are killed, nothing outlives the race, and the
plan is the winner's (issue 12: a warm re-solve must never be slower than a cold one)."""

from __future__ import annotations

import dataclasses as dc
import os
import signal
import threading
import time

import numpy as np
import pytest

from laydown_opt import LaydownProblem, SolverOptions, load_task
from laydown_opt.planner import guard
from proc_checks import gone, pids

pytestmark = pytest.mark.skipif(not guard.fork_available(), reason="needs os.fork")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
N = 30


def _fake(tmp_path):
    """A solver call that records its pid, sleeps ``args['delay']`` s and returns
    ``success = args['ok']`` with ``x = [args['id']]``."""
    def solve(solver, args):
        with open(tmp_path / "pids", "a") as f:
            f.write(f"{os.getpid()}\n")
        time.sleep(args["delay"])
        return {"x": np.array([[float(args["id"])]])}, {"success": args["ok"],
                                                         "iter_count": args["id"]}
    return solve


def _ok(i, st):
    return bool(st.get("success"))


def test_the_first_converged_call_wins_and_the_slower_one_is_killed(tmp_path):
    calls = [(None, {"delay": 30.0, "ok": True, "id": 1}, None),
             (None, {"delay": 0.2, "ok": True, "id": 2}, None)]
    t0 = time.perf_counter()
    won, res = guard.race(calls, _ok, 60.0, solve=_fake(tmp_path))
    wall = time.perf_counter() - t0
    assert won == 1
    assert res[1].sol["x"][0, 0] == 2.0 and not res[1].killed
    assert res[0].killed and "another solve of the race finished first" in res[0].reason
    assert wall < 25.0  # the 30 s call was stopped, not waited for
    seen = pids(tmp_path / "pids")
    assert len(seen) == 2 and os.getpid() not in seen
    assert all(gone(p) for p in seen)  # killed and reaped: no zombie


def test_a_faster_failure_does_not_win(tmp_path):
    calls = [(None, {"delay": 0.05, "ok": False, "id": 1}, None),
             (None, {"delay": 0.5, "ok": True, "id": 2}, None)]
    won, res = guard.race(calls, _ok, 60.0, solve=_fake(tmp_path))
    assert won == 1
    assert not res[0].killed and res[0].stats["success"] is False  # ran to its end
    assert res[1].sol["x"][0, 0] == 2.0


def test_no_winner_when_every_call_fails(tmp_path):
    calls = [(None, {"delay": 0.05, "ok": False, "id": 1}, None),
             (None, {"delay": 0.1, "ok": False, "id": 2}, None)]
    won, res = guard.race(calls, _ok, 60.0, solve=_fake(tmp_path))
    assert won == -1
    assert [r.stats["iter_count"] for r in res] == [1, 2]
    assert not any(r.killed for r in res)


def test_a_call_that_raises_in_its_child_is_a_failed_contender(tmp_path):
    """One contender's exception does not end the race: the other still wins."""
    fake = _fake(tmp_path)

    def solve(solver, args):
        if args["id"] == 1:
            raise ValueError("boom")
        return fake(solver, args)

    calls = [(None, {"delay": 0.0, "ok": True, "id": 1}, None),
             (None, {"delay": 0.3, "ok": True, "id": 2}, None)]
    won, res = guard.race(calls, _ok, 60.0, solve=solve)
    assert won == 1 and res[1].sol["x"][0, 0] == 2.0
    assert res[0].killed and "ValueError: boom" in res[0].reason
    # negative control: outside a race the same error is raised to the caller
    with pytest.raises(RuntimeError, match="ValueError: boom"):
        guard.call_guarded(None, calls[0][1], 100.0, 60.0, solve=solve)


def test_the_accept_rule_sees_which_call_finished(tmp_path):
    """``accept(index, stats)``: here only call 0 may win, although call 1 is faster."""
    calls = [(None, {"delay": 0.4, "ok": True, "id": 1}, None),
             (None, {"delay": 0.05, "ok": True, "id": 2}, None)]
    won, res = guard.race(calls, lambda i, st: i == 0 and st["success"], 60.0,
                          solve=_fake(tmp_path))
    assert won == 0 and not res[1].killed


def test_the_wall_time_cap_ends_the_race_and_kills_everyone(tmp_path):
    calls = [(None, {"delay": 60.0, "ok": True, "id": i}, None) for i in (1, 2)]
    t0 = time.perf_counter()
    won, res = guard.race(calls, _ok, 1.0, solve=_fake(tmp_path))
    assert won == -1 and time.perf_counter() - t0 < 20.0
    assert all(r.killed and "wall-time cap of 1 s" in r.reason for r in res)
    assert all(gone(p) for p in pids(tmp_path / "pids"))


def test_ctrl_c_during_a_race_kills_every_child(tmp_path):
    calls = [(None, {"delay": 60.0, "ok": True, "id": i}, None) for i in (1, 2)]

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, interrupt)
    signal.setitimer(signal.ITIMER_REAL, 0.5)
    try:
        with pytest.raises(KeyboardInterrupt):
            guard.race(calls, _ok, 120.0, solve=_fake(tmp_path))
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    seen = pids(tmp_path / "pids")
    assert len(seen) == 2 and all(gone(p) for p in seen)


# ------------------------------------------------------------------ in the planner
@pytest.fixture(scope="module")
def ingot():
    return load_task(os.path.join(ROOT, "examples", "ingot.toml"))


def _mu(task, f=0.95):
    return dc.replace(task, payload=dc.replace(task.payload,
                                               mu_static=task.payload.mu_static * f))


@pytest.fixture
def two_cores(monkeypatch):
    monkeypatch.setattr(guard, "cores", lambda: 2)


def test_a_warm_start_that_helps_wins_the_race(ingot, two_cores):
    """Ipopt's warm start after a friction change: the previous multipliers make it a few
    iterations, against a cold solve's tens; the plan is the warm one and equals the cold
    optimum."""
    prob = LaydownProblem(SolverOptions(n_intervals=N, solver="ipopt", compile=False))
    p0 = prob.solve(ingot)
    assert p0.success, p0.message
    task = _mu(ingot)
    warm = prob.solve(task, warm_start=p0)
    cold = prob.solve(task)
    assert warm.success and cold.success, (warm.message, cold.message)
    (race,) = warm.info["race"]
    assert race["winner"] == "ipopt warm"
    assert [c["side"] for c in race["contenders"]] == ["warm", "cold"]
    assert race["contenders"][1]["status"] == "killed"
    assert warm.warm_used and warm.fallback_reason == ""
    assert warm.iterations < 0.5 * cold.iterations
    # the same optimum (the dense-check tightening of the two paths differs slightly)
    assert warm.duration == pytest.approx(cold.duration, rel=1e-4)
    assert "race" not in cold.info  # no warm start, no race


def test_a_hopeless_warm_start_loses_the_race_to_the_cold_solve(ingot, two_cores,
                                                                monkeypatch, tmp_path):
    """Every warm contender (it starts from the previous plan's point) is made to hang:
    the cold contender wins, the warm ones are killed, and the plan is exactly the cold
    solve's."""
    prob = LaydownProblem(SolverOptions(n_intervals=N, solver="fatrop", compile=False))
    p0 = prob.solve(ingot)
    task = _mu(ingot)
    cold = prob.solve(task)
    assert p0.success and cold.success

    x_prev = p0._primal_dual["x"]

    def solve(solver, args):
        if np.array_equal(np.asarray(args["x0"]).ravel(), x_prev):  # a warm contender
            with open(tmp_path / "pids", "a") as f:
                f.write(f"{os.getpid()}\n")
            time.sleep(600)
        return guard._solve_in_process(solver, args)

    monkeypatch.setattr(guard, "_SOLVE", solve)
    warm = prob.solve(task, warm_start=p0)
    assert warm.success, warm.message
    (race,) = warm.info["race"]
    assert race["winner"] == "fatrop cold"
    assert race["contenders"][0]["status"] == "killed"
    assert not warm.warm_used
    assert "cold solve raced against the warm re-solve finished first" in warm.fallback_reason
    assert warm.duration == pytest.approx(cold.duration, rel=1e-9)
    assert warm.iterations == cold.iterations
    assert all(gone(p) for p in pids(tmp_path / "pids"))


def test_a_lost_race_gives_exactly_the_cold_solve_with_the_max_margin_objective(
        ingot, two_cores, monkeypatch):
    """The max_margin objective sets its own horizon (the duration asked for): the race's
    cold contender must solve what the cold candidate would, to the iteration."""
    prob = LaydownProblem(SolverOptions(n_intervals=N, solver="fatrop", compile=False),
                          objective="max_margin")
    T = 45.0
    p0 = prob.solve(ingot, duration=T)
    task = _mu(ingot)
    cold = prob.solve(task, duration=T)
    assert p0.success and cold.success, (p0.message, cold.message)
    x_prev = p0._primal_dual["x"]

    def solve(solver, args):
        if np.array_equal(np.asarray(args["x0"]).ravel(), x_prev):  # the warm contender
            time.sleep(600)
        return guard._solve_in_process(solver, args)

    monkeypatch.setattr(guard, "_SOLVE", solve)
    warm = prob.solve(task, warm_start=p0, duration=T)
    assert warm.success, warm.message
    assert warm.info["race"][0]["winner"] == "fatrop cold"
    assert warm.iterations == cold.iterations
    np.testing.assert_allclose(warm.x, cold.x, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(warm.l, cold.l, rtol=1e-9, atol=1e-12)


def test_negative_control_one_core_or_warm_race_off_runs_the_warm_solve_alone(
        ingot, monkeypatch):
    prob = LaydownProblem(SolverOptions(n_intervals=N, solver="ipopt", compile=False))
    p0 = prob.solve(ingot)
    monkeypatch.setattr(guard, "cores", lambda: 1)
    alone = prob.solve(_mu(ingot), warm_start=p0)
    assert alone.success and alone.warm_used and "race" not in alone.info
    monkeypatch.setattr(guard, "cores", lambda: 2)
    off = LaydownProblem(SolverOptions(n_intervals=N, solver="ipopt", compile=False,
                                       warm_race=False))
    q0 = off.solve(ingot)
    q = off.solve(_mu(ingot), warm_start=q0)
    assert q.success and q.warm_used and "race" not in q.info


# ------------------------------------------------------------------ signals across fork
_HOOK = {"armed": False}


def _kill_self_after_fork():
    if _HOOK["armed"] and threading.current_thread() is threading.main_thread():
        _HOOK["armed"] = False
        # to the main thread itself: a process-directed signal may go to another thread
        # of the test process (xdist's, pytest-timeout's) while the main one blocks it
        signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)


os.register_at_fork(after_in_parent=_kill_self_after_fork)


def _children() -> set:
    """This process's child pids (Linux /proc; zombies included)."""
    out = set()
    for t in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{t}/children") as f:
            out |= {int(x) for x in f.read().split()}
    return out


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="Linux /proc")
@pytest.mark.parametrize("masked", [True, False])
def test_a_ctrl_c_during_the_fork_interrupts_after_it_and_kills_the_child(
        tmp_path, monkeypatch, masked):
    """A SIGINT that arrives while os.fork runs its at-fork hooks in the parent (where
    logging's _releaseLock runs) is held until the child is registered, then raised: the
    call is interrupted and the child killed and reaped.  Negative control (masked =
    False, the mask switched off): the interrupt is raised inside the hook, where Python
    prints it as an ignored exception with a traceback and forgets it, and the call runs
    on to its end."""
    if not masked:
        monkeypatch.setattr(guard, "_MASKED", set())
    # Python's own handler (an earlier test of this process may have installed another)
    old_handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    ignored = []
    monkeypatch.setattr("sys.unraisablehook", lambda u: ignored.append(u.exc_type))
    before = _children()
    _HOOK["armed"] = True
    try:
        if masked:
            with pytest.raises(KeyboardInterrupt):
                guard.call_guarded(None, {"delay": 60.0, "ok": True, "id": 1}, 100.0, 120.0,
                                   solve=_fake(tmp_path))
            assert ignored == []
            assert _children() == before  # killed and reaped (it may not have started)
        else:
            r = guard.call_guarded(None, {"delay": 0.3, "ok": True, "id": 1}, 100.0, 120.0,
                                   solve=_fake(tmp_path))
            assert r.stats["success"] and ignored == [KeyboardInterrupt]
    finally:
        _HOOK["armed"] = False
        signal.signal(signal.SIGINT, old_handler)

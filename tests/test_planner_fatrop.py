"""The FATROP guard (laydown_opt/planner/guard.py): a FATROP call that does not return in its
CPU budget is killed and the solve falls back to Ipopt from the same primal point; a Ctrl-C
still interrupts; no child process outlives a call (issue 12)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

import pytest

from laydown_opt import LaydownProblem, SolverOptions, load_task
from laydown_opt.planner import guard
from proc_checks import gone, pids

pytestmark = pytest.mark.skipif(not guard.fork_available(), reason="needs os.fork")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def ingot():
    return load_task(os.path.join(ROOT, "examples", "ingot.toml"))


def _spin(seconds, pidfile=None):
    """A solver call that burns ``seconds`` of CPU time (forever when None), then solves."""
    def solve(solver, args):
        if pidfile is not None:
            with open(pidfile, "a") as f:
                f.write(f"{os.getpid()}\n")
        c0 = time.process_time()
        while seconds is None or time.process_time() - c0 < seconds:
            pass
        return guard._solve_in_process(solver, args)
    return solve


@pytest.fixture
def fast_budget(monkeypatch):
    """A fresh CPU model whose smallest budget is 1 s (RLIMIT_CPU's resolution)."""
    model = guard.CpuModel()
    model.MIN_BUDGET = 1.0
    monkeypatch.setattr(guard, "CPU_MODEL", model)
    return model


def test_the_guard_kills_a_call_past_its_cpu_budget_and_leaves_no_child(tmp_path):
    pidfile = tmp_path / "pids"
    t0 = time.perf_counter()
    r = guard.call_guarded(None, {}, 1.0, 60.0, solve=_spin(None, pidfile))
    wall = time.perf_counter() - t0
    assert r.killed and r.forked and r.sol is None
    assert "CPU budget of 1 s exceeded" in r.reason
    assert 0.9 <= r.cpu < 3.0          # killed by RLIMIT_CPU at 1 s of its own CPU time
    assert wall < 30.0
    (pid,) = pids(pidfile)
    assert pid != os.getpid() and gone(pid)  # killed and reaped: no zombie


def test_negative_control_without_the_guard_the_same_call_runs_to_its_end(tmp_path):
    """The spin that the guard kills at 1 s runs its full 2.5 s in-process (budget None):
    the guard, not the call, is what stopped it above."""
    pidfile = tmp_path / "pids"
    c0 = time.process_time()
    with pytest.raises(TypeError):  # got past the spin to the (absent) solver
        guard.call_guarded(None, {}, None, 60.0, solve=_spin(2.5, pidfile))
    assert time.process_time() - c0 >= 2.5
    assert pids(pidfile) == [os.getpid()]  # in this process, not a child
    r = guard.call_guarded(None, {}, 1.0, 60.0, solve=_spin(2.5, pidfile))
    assert r.killed and r.cpu < 2.5


def test_the_wall_time_cap_kills_a_child_that_does_not_use_cpu(tmp_path):
    def sleeper(solver, args):
        with open(tmp_path / "pids", "a") as f:
            f.write(f"{os.getpid()}\n")
        time.sleep(600)
    t0 = time.perf_counter()
    r = guard.call_guarded(None, {}, 60.0, 1.5, solve=sleeper)
    assert r.killed and "wall-time cap of 1.5 s" in r.reason
    assert 1.5 <= time.perf_counter() - t0 < 20.0
    assert gone(pids(tmp_path / "pids")[0])


def test_a_guarded_fatrop_plan_equals_the_unguarded_one(ingot):
    """The child computes what the in-process call computes: same duration to 1e-9, same
    iterations; the guard reports forked solves and their budgets."""
    plans = {g: LaydownProblem(SolverOptions(n_intervals=40, solver="fatrop", compile=False,
                                             fatrop_guard=g)).solve(ingot)
             for g in (0.0, 3.0)}
    for p in plans.values():
        assert p.success, p.message
        assert "fallback" not in p.info
    assert plans[3.0].duration == pytest.approx(plans[0.0].duration, rel=1e-9)
    assert plans[3.0].iterations == plans[0.0].iterations
    g0, g3 = plans[0.0].info["guard"], plans[3.0].info["guard"]
    assert g0["forked"] == 0 and g0["solves"] >= 1
    assert g3["forked"] == g3["solves"] >= 1 and g3["killed"] == 0
    assert all(b >= guard.CpuModel.MIN_BUDGET for b in g3["budgets"])


def test_a_killed_fatrop_solve_falls_back_to_ipopt_with_ipopts_duration(
        ingot, monkeypatch, fast_budget, tmp_path):
    ref = LaydownProblem(SolverOptions(n_intervals=40, solver="ipopt",
                                       compile=False)).solve(ingot)
    assert ref.success, ref.message
    pidfile = tmp_path / "pids"
    monkeypatch.setattr(guard, "_SOLVE", _spin(None, pidfile))  # every FATROP call hangs
    t0 = time.perf_counter()
    plan = LaydownProblem(SolverOptions(n_intervals=40, solver="fatrop", compile=False,
                                        fatrop_guard=1e-6)).solve(ingot)
    assert time.perf_counter() - t0 < 120.0
    assert plan.success, plan.message
    assert plan.duration == pytest.approx(ref.duration, rel=1e-6)
    fb = plan.info["fallback"]
    assert fb and all(f["status"] == "FATROP_killed" and "CPU budget of 1 s exceeded"
                      in f["reason"] for f in fb)
    assert plan.info["guard"]["killed"] == len(fb) == len(pids(pidfile))
    assert all(a["solver"] == "fatrop->ipopt" for a in plan.info["attempts"])
    assert all(gone(pid) for pid in pids(pidfile))


def test_negative_control_unguarded_the_slow_fatrop_call_is_not_stopped(
        ingot, monkeypatch, fast_budget, tmp_path):
    """The same patched call, finite (2 s of CPU, then the real solve), with the guard off:
    nothing stops it, no fallback, each FATROP call took its 2 s, in this process."""
    pidfile = tmp_path / "pids"
    monkeypatch.setattr(guard, "_SOLVE", _spin(2.0, pidfile))
    c0 = time.process_time()
    plan = LaydownProblem(SolverOptions(n_intervals=40, solver="fatrop", compile=False,
                                        fatrop_guard=0.0)).solve(ingot)
    assert plan.success, plan.message
    assert "fallback" not in plan.info and plan.info["guard"]["killed"] == 0
    calls = pids(pidfile)
    assert calls and set(calls) == {os.getpid()}
    assert time.process_time() - c0 >= 2.0 * len(calls)


def test_without_fork_the_call_runs_in_process(ingot, monkeypatch):
    monkeypatch.setattr(guard, "fork_available", lambda: False)
    plan = LaydownProblem(SolverOptions(n_intervals=40, solver="fatrop",
                                        compile=False)).solve(ingot)
    assert plan.success, plan.message
    g = plan.info["guard"]
    assert g["forked"] == 0 and g["solves"] >= 1 and g["budgets"] == []


def test_ctrl_c_during_a_guarded_solve_interrupts_and_kills_the_child(tmp_path):
    """SIGINT while the planner waits for a (hanging) guarded FATROP solve: the solve ends
    in KeyboardInterrupt within seconds, the child killed and reaped."""
    pidfile = tmp_path / "pids"
    script = textwrap.dedent(f"""
        import os, signal, sys, threading, time
        sys.path.insert(0, {ROOT!r})
        from crane_core import signals
        from laydown_opt import LaydownProblem, SolverOptions, load_task
        from laydown_opt.planner import guard

        pidfile = {str(pidfile)!r}
        def spin(solver, args):
            open(pidfile, "a").write(f"{{os.getpid()}}\\n")
            while True:
                pass
        guard._SOLVE = spin
        task = load_task(os.path.join({ROOT!r}, "examples", "ingot.toml"))
        prob = LaydownProblem(SolverOptions(n_intervals=40, solver="fatrop", compile=False))
        signals.install()
        def hit():
            while not os.path.exists(pidfile):
                time.sleep(0.05)
            time.sleep(0.5)
            os.kill(os.getpid(), signal.SIGINT)
        threading.Thread(target=hit, daemon=True).start()
        t0 = time.perf_counter()
        try:
            prob.solve(task)
        except KeyboardInterrupt:
            print("INTERRUPTED", round(time.perf_counter() - t0, 3), flush=True)
            sys.exit(130)
        print("NOT INTERRUPTED", flush=True)
    """)
    env = dict(os.environ, LAYDOWN_OPT_COMPILE="0")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=240, env=env)
    assert r.returncode == 130, r.stdout + r.stderr
    assert r.stdout.startswith("INTERRUPTED"), r.stdout + r.stderr
    assert float(r.stdout.split()[1]) < 30.0  # the 24 s+ budget did not run out first
    seen = pids(pidfile)
    assert len(seen) == 1 and all(gone(p) for p in seen)


def test_the_budget_is_factor_times_iterations_times_the_largest_recent_cpu_per_iteration():
    m = guard.CpuModel()
    assert m.budget("compiled", 100, 400, 3.0) == pytest.approx(3 * 400 * 100 * 2e-4)  # prior
    m.record("compiled", 100, 50, 0.6)    # 1.2e-4 s per iteration and interval
    m.record("compiled", 100, 40, 0.4)    # 1.0e-4
    m.record("compiled", 100, 5, 5.0)     # under 10 iterations: not a measurement
    assert m.budget("compiled", 100, 400, 3.0) == pytest.approx(3 * 400 * 100 * 1.2e-4)
    assert m.budget("compiled", 100, 20, 3.0) == m.MIN_BUDGET  # 0.72 s: the floor, 2 s
    assert m.budget("uncompiled", 40, 400, 3.0) == pytest.approx(3 * 400 * 40 * 2e-3)
    for _ in range(m.KEEP):               # the oldest measurements age out
        m.record("compiled", 100, 50, 0.5)
    assert m.budget("compiled", 100, 400, 3.0) == pytest.approx(3 * 400 * 100 * 1e-4)


def _not_running(pid: int) -> bool:
    """Gone, or a zombie waiting for whoever adopted it (Linux /proc)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG")
def test_a_child_does_not_outlive_a_parent_killed_outright(tmp_path):
    """SIGKILL of the planner's process (no clean-up runs): its guarded child dies too."""
    pidfile = tmp_path / "pids"
    script = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {ROOT!r})
        from laydown_opt.planner import guard
        def spin(solver, args):
            open({str(pidfile)!r}, "a").write(f"{{__import__('os').getpid()}}\\n")
            while True:
                pass
        guard.call_guarded(None, {{}}, 60.0, 120.0, solve=spin)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script])
    try:
        t0 = time.perf_counter()
        while not (pidfile.exists() and pidfile.read_text().strip()):
            assert time.perf_counter() - t0 < 60 and proc.poll() is None
            time.sleep(0.05)
        (child,) = pids(pidfile)
        assert not _not_running(child)
        proc.kill()
        proc.wait(30)
        t0 = time.perf_counter()
        while not _not_running(child) and time.perf_counter() - t0 < 10:
            time.sleep(0.05)
        assert _not_running(child)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.slow
@pytest.mark.parametrize("index", [10, 18])
def test_both_back_ends_give_the_same_duration_on_random_tasks(index):
    """rand0-10 and rand0-18 of the benchmark set: FATROP hung on both with its default
    filter options; now both back-ends reach the same optimum (0.1 %) from the first
    start, FATROP without falling back to Ipopt."""
    from benchmarks.tasks import random_tasks

    task = random_tasks(index + 1, 0)[index]
    d = {}
    for solver in ("ipopt", "fatrop"):
        plan = LaydownProblem(SolverOptions(n_intervals=60, solver=solver,
                                            compile=False)).solve(task)
        assert plan.success, plan.message
        d[solver] = plan
    assert d["fatrop"].duration == pytest.approx(d["ipopt"].duration, rel=1e-3)
    assert not d["fatrop"].info.get("fallback"), d["fatrop"].info.get("fallback")

"""Speed of the lay-down planner, and of rockit-meco and CasADi Opti on the same problem.

Run from the repository root::

    /work/venv/bin/python benchmarks/plan_speed.py            # full run (several minutes)
    /work/venv/bin/python benchmarks/plan_speed.py --quick    # N = 25, 100; fewer repeats
    /work/venv/bin/python benchmarks/plan_speed.py --repeats 7 --ns 50,100 --random 80

What is timed (wall clock, ``time.perf_counter``; medians of ``--repeats`` runs):

* **construction**: ``LaydownProblem(SolverOptions(n_intervals=N))`` (transcription,
  derivatives, Ipopt set-up).  For N > 60 the first solve also builds a cached coarse
  N = 40 problem (mesh continuation); that is inside "first plan" and the first solve,
  not in the medians of "solve".
* **first plan, fresh process**: a child Python process times ``import laydown_opt``
  + ``plan_laydown(task, n_intervals=N)`` itself (import, build, solve); the parent also
  reports the child's whole wall time (interpreter start-up included).
* **solve**: ``prob.solve(task)`` on the already built problem, cold (no warm start),
  including the static pre-check, the initial guess and the dense check.
* **warm re-solve**: ``prob.solve(task2, warm_start=plan)`` after a small parameter
  change, alternating between the two values so that every repeat is a fresh change:
  ``mu_static`` -5 % and the hoist velocity limit -5 %.
* **iterations**: Ipopt iterations of the cold solve (all rounds and the coarse solve).
* the random set (``benchmarks.tasks.random_tasks``): one cold solve per task on one
  built problem; median, p95, max, failures (listed with parameters).
* ``SolverOptions(expand=True)`` against ``expand=False`` at N = 100.
* the same OCP in rockit-meco and in CasADi Opti (``benchmarks/_formulation.py``), same
  N, same guess; ratios are other / laydown_opt measured in the same run.

``--solvers ipopt,fatrop`` (issue 12) prints instead, in one run: both back-ends of the
planner (compiled stage functions) against the peer rockit formulation (plain Ipopt,
multiple shooting, constraints at the nodes only: ``RockitLaydown(nodes=True)``), same N,
same guess: cold solve on a built problem, warm re-solve after the hoist velocity limit
-5 % (and back, alternating), re-plan from a mid-motion state (40 % of the plan), first
plan in a fresh process, each with iterations and the solver's wall time split into NLP
function evaluations and the rest (linear algebra and the solver's bookkeeping); then the
seeded random set for both back-ends (failures, p50/p95, duration agreement with Ipopt)::

    python benchmarks/plan_speed.py --solvers ipopt,fatrop --ns 100 --random 50 \
        --repeats 5 --save benchmarks/results/plan_speed_issue12.txt
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

_T_START = time.perf_counter()
HERE = os.path.dirname(os.path.abspath(__file__))


# ---------------------------------------------------------------- child processes
def _child(args) -> None:
    """Time import + build + solve in this fresh process and print one JSON line."""
    t0 = _T_START
    sys.path.insert(0, os.path.dirname(HERE))
    if args.child == "laydown":
        import laydown_opt

        t1 = time.perf_counter()
        task = laydown_opt.load_task(args.task)
        opts = laydown_opt.SolverOptions(n_intervals=args.n, expand=bool(args.expand),
                                         solver=args.solver or "ipopt")
        plan = laydown_opt.plan_laydown(task, opts)
        t2 = time.perf_counter()
        out = {"import": t1 - t0, "build": plan.info.get("build_time", float("nan")),
               "solve": plan.solve_time, "total": t2 - t0, "success": plan.success,
               "iter": plan.iterations, "duration": plan.duration}
    else:
        import casadi  # noqa: F401

        import laydown_opt
        from benchmarks import _formulation as fm

        if args.child in ("rockit", "rockit_nodes"):
            import rockit  # noqa: F401
        t1 = time.perf_counter()
        task = laydown_opt.load_task(args.task)
        if args.child == "rockit_nodes":
            m = fm.RockitLaydown(task, args.n, nodes=True)
        else:
            cls = fm.RockitLaydown if args.child == "rockit" else fm.OptiLaydown
            m = cls(task, args.n)
        r = m.solve()
        t2 = time.perf_counter()
        out = {"import": t1 - t0, "build": m.build_time, "solve": r["time"],
               "total": t2 - t0, "success": r["success"], "iter": r["iter"],
               "duration": r["duration"]}
    print("RESULT " + json.dumps(out))


_BYTECODE_WARM: set = set()


def fresh_process(kind: str, task_path: str, n: int, expand: bool = False,
                  solver: str = "ipopt") -> dict:
    """One child process's import + build + solve.  The child may write bytecode caches
    (``PYTHONDONTWRITEBYTECODE`` dropped from its environment) and the first child of each
    kind runs once uncounted to write them: a user's second run finds them, and without
    them Python compiled this package's sources at every start (0.12 s of the 1.1 s of a
    fresh FATROP plan, on a machine that sets the variable)."""
    cmd = [sys.executable, os.path.abspath(__file__), "--child", kind, "--task", task_path,
           "--n", str(n), "--expand", str(int(expand)), "--solver", solver]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    if kind not in _BYTECODE_WARM:
        subprocess.run(cmd, capture_output=True, text=True, cwd=os.path.dirname(HERE),
                       env=env)
        _BYTECODE_WARM.add(kind)
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=os.path.dirname(HERE),
                         env=env)
    wall = time.perf_counter() - t0
    for line in res.stdout.splitlines():
        if line.startswith("RESULT "):
            d = json.loads(line[7:])
            d["wall"] = wall
            return d
    raise RuntimeError(f"child {cmd} failed:\n{res.stdout}\n{res.stderr}")


# ---------------------------------------------------------------- measurements
def time_laydown(task, task_path, n, reps, fresh_reps, expand=False) -> dict:
    from benchmarks._common import changed_task, median
    from laydown_opt import LaydownProblem, SolverOptions

    opts = SolverOptions(n_intervals=n, expand=expand)
    builds = []
    prob = None
    for _ in range(reps):
        t0 = time.perf_counter()
        prob = LaydownProblem(opts)
        builds.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    first = prob.solve(task)
    first_solve = time.perf_counter() - t0
    solves, its, plan = [], [], first
    ok = first.success
    for _ in range(reps):
        t0 = time.perf_counter()
        plan = prob.solve(task)
        solves.append(time.perf_counter() - t0)
        its.append(plan.iterations)
        ok &= plan.success
    warm = {}
    for which in ("mu", "vhoist"):
        other = changed_task(task, which)
        prev, times, wits, wok = plan, [], [], True
        for r in range(reps):
            target = other if r % 2 == 0 else task
            t0 = time.perf_counter()
            p = prob.solve(target, warm_start=prev)
            times.append(time.perf_counter() - t0)
            wits.append(p.iterations)
            wok &= p.success
            prev = p
        warm[which] = {"time": median(times), "iter": median(wits), "success": wok}
    fresh = [fresh_process("laydown", task_path, n, expand) for _ in range(fresh_reps)]
    return {"build": median(builds), "first_solve": first_solve, "solve": median(solves),
            "iter": median(its), "success": ok, "duration": plan.duration, "warm": warm,
            "fresh_total": median([f["total"] for f in fresh]),
            "fresh_wall": median([f["wall"] for f in fresh]),
            "fresh_import": median([f["import"] for f in fresh]),
            "fresh_ok": all(f["success"] for f in fresh),
            "active": plan.active_constraints()}


def time_other(kind, task, task_path, n, reps, fresh_reps) -> dict:
    from benchmarks import _formulation as fm
    from benchmarks._common import median

    cls = fm.RockitLaydown if kind == "rockit" else fm.OptiLaydown
    m = cls(task, n)
    r0 = m.solve()  # the first solve creates (and expands) the nlpsol
    solves, its, ok = [], [], r0["success"]
    for _ in range(reps):
        r = m.solve()
        solves.append(r["time"])
        its.append(r["iter"])
        ok &= r["success"]
    q = fm.numbers(task)
    warm = {}
    for which, kw0, kw1 in (("mu", {"mu_eff": 0.95 * q["mu_eff"]}, {"mu_eff": q["mu_eff"]}),
                            ("vhoist", {"vl": 0.95 * q["vl"]}, {"vl": q["vl"]})):
        times, wits, wok = [], [], True
        for rr in range(reps):
            t0 = time.perf_counter()
            m.warm_from_last()
            r = m.solve(**(kw0 if rr % 2 == 0 else kw1))
            times.append(time.perf_counter() - t0)
            wits.append(r["iter"])
            wok &= r["success"]
        m.solve(**kw1)  # back to the nominal value
        warm[which] = {"time": median(times), "iter": median(wits), "success": wok}
    solve = median(solves)
    fresh = [fresh_process(kind, task_path, n) for _ in range(fresh_reps)]
    return {"build": m.build_time + max(r0["time"] - solve, 0.0), "transcribe": m.build_time,
            "first_solve": r0["time"], "solve": solve, "iter": median(its), "success": ok,
            "duration": r0["duration"], "warm": warm,
            "fresh_total": median([f["total"] for f in fresh]) if fresh else float("nan"),
            "fresh_wall": median([f["wall"] for f in fresh]) if fresh else float("nan"),
            "fresh_ok": all(f["success"] for f in fresh) if fresh else None}


def time_random(n_tasks, n, seed) -> dict:
    from benchmarks.tasks import LAST_STATS, random_tasks
    from laydown_opt import LaydownProblem, SolverOptions

    tasks = random_tasks(n_tasks, seed)
    rejected = LAST_STATS["rejected"]
    prob = LaydownProblem(SolverOptions(n_intervals=n))
    prob.solve(tasks[0])  # builds the cached coarse problem, not counted
    rows = []
    for t in tasks:
        t0 = time.perf_counter()
        p = prob.solve(t)
        dt = time.perf_counter() - t0
        rows.append({"task": t, "time": dt, "iter": p.iterations, "success": p.success,
                     "status": p.status.value, "message": p.message,
                     "duration": p.duration, "lower_bound": p.lower_bound,
                     "attempts": p.info.get("attempts", []),
                     "coarse": p.info.get("coarse")})
    return {"rows": rows, "rejected": rejected}


# ---------------------------------------------------------------- issue 12: back-ends
def _split(plan) -> tuple[float, float, int]:
    """(evaluation s, rest-of-solver s, solver calls) summed over a plan's back-ends."""
    st = plan.info.get("solver_stats", {})
    ev = sum(d["t_wall_eval"] for d in st.values())
    tot = sum(d["t_wall_total"] for d in st.values())
    return ev, tot - ev, sum(d["solves"] for d in st.values())


def time_backend(task, task_path, n, reps, fresh_reps, solver) -> dict:
    """Cold, warm (hoist v -5 %), from a mid-motion state and fresh-process times of one
    planner back-end."""
    from benchmarks._common import changed_task, median
    from laydown_opt import LaydownProblem, SolverOptions

    t0 = time.perf_counter()
    prob = LaydownProblem(SolverOptions(n_intervals=n, solver=solver))
    build = time.perf_counter() - t0
    base = prob.solve(task)  # the first solve (solver instances, caches), not counted
    cold, cold_it, cold_ev, cold_la, ok = [], [], [], [], base.success
    plan = base
    for _ in range(reps):
        t0 = time.perf_counter()
        plan = prob.solve(task)
        cold.append(time.perf_counter() - t0)
        cold_it.append(plan.iterations)
        ev, la, _ = _split(plan)
        cold_ev.append(ev)
        cold_la.append(la)
        ok &= plan.success
    # each change: the cold solve of the changed task, and its re-solve warm-started from
    # the plan of the unchanged one (never chained), interleaved, medians of reps
    ch = {}
    for which in ("vhoist", "mu"):
        other = changed_task(task, which)
        c, w, w_it, w_ev, w_la, used, wok, reasons, races = [], [], [], [], [], 0, True, [], []
        for _ in range(reps):
            t0 = time.perf_counter()
            pc = prob.solve(other)
            c.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            p = prob.solve(other, warm_start=plan)
            w.append(time.perf_counter() - t0)
            w_it.append(p.iterations)
            ev, la, _ = _split(p)
            w_ev.append(ev)
            w_la.append(la)
            used += bool(p.warm_used)
            if p.fallback_reason:
                reasons.append(p.fallback_reason.split(" (")[0])
            races += [r["winner"] or "none" for r in p.info.get("race", [])]
            wok &= p.success and pc.success
        ch[which] = {"cold": median(c), "warm": median(w), "warm_iter": median(w_it),
                     "warm_eval": median(w_ev), "warm_linalg": median(w_la),
                     "warm_used": f"{used}/{reps}", "warm_ok": wok, "warm_reasons": reasons,
                     "winners": races}
    vh = ch["vhoist"]
    k = int(0.4 * n)
    st = {q: float(getattr(plan, q)[k]) for q in ("x", "x_dot", "x_ddot", "l", "l_dot",
                                                   "l_ddot")}
    mid, mid_it, mok, mdur = [], [], True, float("nan")
    for _ in range(reps):
        t0 = time.perf_counter()
        p = prob.solve(task, from_state=st, warm_start=plan)
        mid.append(time.perf_counter() - t0)
        mid_it.append(p.iterations)
        mok &= p.success
        mdur = p.duration
    fresh = [fresh_process("laydown", task_path, n, solver=solver) for _ in range(fresh_reps)]
    return {"build": build, "solve": median(cold), "iter": median(cold_it),
            "eval": median(cold_ev), "linalg": median(cold_la), "success": ok,
            "duration": plan.duration, "warm": vh["warm"], "warm_iter": vh["warm_iter"],
            "warm_eval": vh["warm_eval"], "warm_linalg": vh["warm_linalg"],
            "warm_used": vh["warm_used"], "warm_ok": ch["vhoist"]["warm_ok"] and
            ch["mu"]["warm_ok"], "warm_reasons": vh["warm_reasons"] + ch["mu"]["warm_reasons"],
            "changes": ch,
            "mid": median(mid), "mid_iter": median(mid_it), "mid_ok": mok,
            "mid_duration": mdur, "mid_remaining": plan.duration - float(plan.t[k]),
            "fresh": median([f["total"] for f in fresh]) if fresh else float("nan"),
            "fresh_wall": median([f["wall"] for f in fresh]) if fresh else float("nan"),
            "fresh_ok": all(f["success"] for f in fresh)}


def time_rockit_nodes(task, task_path, n, reps, fresh_reps) -> dict:
    from benchmarks import _formulation as fm
    from benchmarks._common import median

    m = fm.RockitLaydown(task, n, nodes=True)
    r0 = m.solve()
    sol, its, ev, la, ok = [], [], [], [], r0["success"]
    for _ in range(reps):
        r = m.solve()
        sol.append(r["time"])
        its.append(r["iter"])
        ev.append(m.last_stats["t_wall_eval"])
        la.append(m.last_stats["t_wall_total"] - m.last_stats["t_wall_eval"])
        ok &= r["success"]
    q = fm.numbers(task)
    warm, wits, wok = [], [], True
    for rr in range(reps):
        t0 = time.perf_counter()
        m.warm_from_last()
        r = m.solve(vl=0.95 * q["vl"] if rr % 2 == 0 else q["vl"])
        warm.append(time.perf_counter() - t0)
        wits.append(r["iter"])
        wok &= r["success"]
    m.solve(vl=q["vl"])
    fresh = [fresh_process("rockit_nodes", task_path, n) for _ in range(fresh_reps)]
    return {"build": m.build_time + max(r0["time"] - median(sol), 0.0), "solve": median(sol),
            "iter": median(its), "eval": median(ev), "linalg": median(la), "success": ok,
            "duration": r0["duration"], "warm": median(warm), "warm_iter": median(wits),
            "warm_ok": wok,
            "fresh": median([f["total"] for f in fresh]) if fresh else float("nan"),
            "fresh_ok": all(f["success"] for f in fresh) if fresh else None}


def _random_worker(conn, n, seed, n_tasks, solver) -> None:
    """Child process of :func:`random_backends`: solve the tasks it is sent (indices), one
    result per task through ``conn``."""
    import logging
    import warnings

    sys.path.insert(0, os.path.dirname(HERE))
    logging.getLogger("casadi").setLevel(logging.ERROR)
    warnings.filterwarnings("ignore")
    from benchmarks.tasks import random_tasks
    from laydown_opt import LaydownProblem, SolverOptions

    tasks = random_tasks(n_tasks, seed)
    prob = LaydownProblem(SolverOptions(n_intervals=n, solver=solver))
    prob.solve(tasks[0])  # solver instances, not counted
    conn.send("ready")
    while True:
        i = conn.recv()
        if i is None:
            return
        t0 = time.perf_counter()
        p = prob.solve(tasks[i])
        conn.send({"time": time.perf_counter() - t0, "success": p.success,
                   "duration": p.duration, "iter": p.iterations, "status": p.status.value,
                   "message": p.message, "fellback": bool(p.info.get("fallback")),
                   "guard": dict(p.info.get("guard") or {})})


def _guard_overhead_ms(rows) -> float:
    """Mean parent-side wall time of the FATROP guard per guarded call, ms (nan: none)."""
    calls = sum(r["guard"].get("forked", 0) for r in rows)
    tot = sum(r["guard"].get("overhead", 0.0) for r in rows)
    return 1e3 * tot / calls if calls else float("nan")


def random_backends(n_tasks, n, seed, solvers, timeout=120.0) -> dict:
    """Cold solves of the seeded random set, one built problem per back-end, in a child
    process per back-end: a solve that has not returned after ``timeout`` s (FATROP's
    restoration phase has no iteration or wall-time limit: one ran for over 5 min on a
    random task) is recorded as a failure ("timeout") and the child restarted for the
    next task, so the run always finishes."""
    import multiprocessing as mp

    import numpy as np

    from benchmarks.tasks import random_tasks

    tasks = random_tasks(n_tasks, seed)
    ctx = mp.get_context("spawn")
    out = {}
    for solver in solvers:
        rows, proc, conn = [], None, None
        for i, t in enumerate(tasks):
            if i % 10 == 0:
                print(f"  {solver}: random task {i}", file=sys.stderr, flush=True)
            if proc is None:
                conn, child = ctx.Pipe()
                proc = ctx.Process(target=_random_worker, args=(child, n, seed, n_tasks,
                                                                solver), daemon=True)
                proc.start()
                if not conn.poll(600) or conn.recv() != "ready":
                    raise RuntimeError(f"{solver}: the random-set worker did not start")
            conn.send(i)
            if conn.poll(timeout):
                r = conn.recv()
            else:
                proc.kill()
                proc.join()
                proc = None
                r = {"time": float(timeout), "success": False, "duration": float("nan"),
                     "iter": 0, "status": "timeout",
                     "message": f"no result after {timeout:g} s (worker killed)",
                     "fellback": False, "guard": {}}
            r["task"] = t
            rows.append(r)
        if proc is not None:
            conn.send(None)
            proc.join(30)
        out[solver] = rows
        times = [r["time"] for r in rows]
        print(f"  {solver}: {sum(not r['success'] for r in rows)} failures of {len(rows)}, "
              f"p50 {np.median(times):.3g} s, p95 {np.percentile(times, 95):.3g} s, max "
              f"{max(times):.3g} s; durations {[round(r['duration'], 4) for r in rows]}",
              file=sys.stderr, flush=True)
    return out


def solvers_report(args) -> int:
    sys.path.insert(0, os.path.dirname(HERE))
    import io
    import logging
    import warnings

    from benchmarks._common import EXAMPLES, machine_report, median, p95, table, versions
    from benchmarks.tasks import describe
    from laydown_opt import load_task

    logging.getLogger("casadi").setLevel(logging.ERROR)
    warnings.filterwarnings("ignore")
    buf = io.StringIO()

    def emit(text=""):
        print(text, flush=True)
        buf.write(text + "\n")

    solvers = args.solvers.split(",")
    reps = args.repeats or 3
    fresh_reps = args.fresh_repeats or reps
    ns = [int(x) for x in (args.ns or "100").split(",")]
    names = [] if args.random_only else (args.tasks.split(",") if args.tasks else ["ingot"])
    n_random = args.random if args.random is not None else 50
    t_run = time.perf_counter()
    emit(f"# plan_speed.py --solvers {args.solvers}: repeats {reps}, fresh {fresh_reps}, N "
         f"{ns}; {versions()}")
    emit(machine_report())
    for name in names:
        path = str(EXAMPLES[name])
        task = load_task(path)
        for n in ns:
            res = {}
            rk = None
            if not args.no_rockit:
                rk = time_rockit_nodes(task, path, n, reps, min(fresh_reps, 1))
                print(f"  [{time.perf_counter() - t_run:6.0f} s] rockit done", file=sys.stderr)
            for s in solvers:
                res[s] = time_backend(task, path, n, reps, fresh_reps, s)
                print(f"  [{time.perf_counter() - t_run:6.0f} s] {s} done", file=sys.stderr)
            den = rk["solve"] if rk else float("nan")
            rows = []
            for s in solvers:
                r = res[s]
                rows.append([f"laydown_opt {s}", r["build"], r["solve"], r["solve"] / den,
                             r["iter"], r["eval"], r["linalg"], r["warm"], r["warm"] / den,
                             r["warm_iter"], r["warm_used"], r["mid"], r["mid"] / den,
                             r["fresh"], f"{r['duration']:.3f}",
                             "yes" if r["success"] and r["warm_ok"] and r["mid_ok"] and
                             r["fresh_ok"] else "NO"])
            if rk:
                rows.append(["rockit nodes-only", rk["build"], rk["solve"], 1.0, rk["iter"],
                             rk["eval"], rk["linalg"], rk["warm"], rk["warm"] / den,
                             rk["warm_iter"], "primal", float("nan"), float("nan"),
                             rk["fresh"], f"{rk['duration']:.3f}",
                             "yes" if rk["success"] and rk["warm_ok"] else "NO"])
            emit(table(f"{name}, N = {n}: planner back-ends against the rockit peer (times in "
                       f"s, medians of {reps}; x = ratio to rockit's cold solve in this run)",
                       ["solver", "build", "solve", "x", "iter", "eval", "linalg+rest",
                        "warm v_h", "x", "it", "warm used", "from state", "x", "first plan",
                        "duration", "ok"], rows,
                       "solve = cold solve on the built problem (pre-check, guess, dense check "
                       "and its re-solves included); eval / linalg+rest = the solver's wall "
                       "time in NLP function\nevaluations (t_wall_nlp_*) and the rest (linear "
                       "algebra, solver bookkeeping), summed over the solve's rounds; warm v_h "
                       "= re-solve after the hoist\nv_max -5 % (from the unchanged task's plan), "
                       "warm-started from the previous plan (rockit: primal set_initial); "
                       "from state = re-plan from the plan's state at\n40 % of its nodes to "
                       "phi_end at rest; first plan = import + build + solve in a fresh "
                       "process (--fresh-repeats).\nThe planner imposes every constraint at "
                       "the 3 Radau points of each interval and the start node, with the "
                       "release-gate family\ntension_rate; the rockit peer (shared/peers/"
                       "rockit_laydown.py, benchmarks/_formulation.py RockitLaydown(nodes="
                       "True)) imposes its\nconstraints at the N + 1 nodes only and has no "
                       "tension-rate family: a smaller, weaker NLP."))
            wrows = []
            for s in solvers:
                for which, label in (("vhoist", "hoist v_max -5 %"),
                                     ("mu", "mu_static -5 %")):
                    c = res[s]["changes"][which]
                    won = {}
                    for x in c["winners"]:
                        won[x] = won.get(x, 0) + 1
                    wrows.append([s, label, c["cold"], c["warm"], c["warm"] / c["cold"],
                                  c["warm"] / den, c["warm_iter"], c["warm_used"],
                                  ", ".join(f"{k} {v}" for k, v in sorted(won.items()))
                                  or "no race", "yes" if c["warm_ok"] else "NO"])
            emit(table(f"{name}, N = {n}: warm re-solve against the cold solve of the same "
                       f"changed task (s, medians of {reps}, interleaved)",
                       ["solver", "change", "cold", "warm", "warm/cold", "x rockit", "it",
                        "warm used", "race won by", "ok"], wrows,
                       "warm = prob.solve(changed, warm_start=plan of the unchanged task); "
                       "cold = prob.solve(changed); the race (SolverOptions.warm_race) runs "
                       "the warm\nre-solve and the cold solve at once and keeps the first to "
                       "converge (docs/planner.md, Warm starts)."))
            for s in solvers:
                r = res[s]
                emit(f"  {s}: from-state plan {r['mid_duration']:.3f} s against the remaining "
                     f"{r['mid_remaining']:.3f} s of the original; warm fallbacks: "
                     f"{sorted(set(r['warm_reasons'])) or 'none'}")
            emit()
    if n_random:
        rnd = random_backends(n_random, args.random_n, args.seed, solvers,
                              args.random_timeout)
        ref = rnd.get("ipopt")
        rows = []
        for s, rr in rnd.items():
            times = [r["time"] for r in rr]
            fails = [r for r in rr if not r["success"]]
            agree = []
            if ref is not None:
                agree = [abs(a["duration"] / b["duration"] - 1) for a, b in zip(rr, ref)
                         if a["success"] and b["success"]]
            rows.append([s, len(rr), len(fails), median(times), p95(times), max(times),
                         median([r["iter"] for r in rr]),
                         max(agree) if agree else float("nan"),
                         sum(a > 5e-3 for a in agree), sum(a > 1e-3 for a in agree),
                         sum(r["fellback"] for r in rr),
                         sum(r["guard"].get("killed", 0) for r in rr),
                         _guard_overhead_ms(rr)])
        emit(table(f"random set: benchmarks.tasks.random_tasks({n_random}, seed={args.seed}), "
                   f"N = {args.random_n}, one built problem per back-end, cold solves",
                   ["solver", "tasks", "failures", "p50 s", "p95 s", "max s", "iter p50",
                    "max |dT/T_ipopt|", "> 0.5 %", "> 0.1 %", "fell back", "killed",
                    "guard ms"], rows,
                   "fell back = a solve needed a fallback (FATROP -> Ipopt, or a warm "
                   "re-solve of a dense-check round -> cold); killed = FATROP calls the guard "
                   "stopped (laydown_opt/planner/guard.py); guard ms = the guard's parent-side "
                   "wall time (fork, pipe, unpickling) per FATROP call, mean."))
        for s, rr in rnd.items():
            for r, b in zip(rr, ref or rr):
                bad = not r["success"] or (
                    b["success"] and abs(r["duration"] / b["duration"] - 1) > 5e-3)
                if bad:
                    emit(f"  {s}: {r['status']} {r['duration']:.3f} s (ipopt "
                         f"{b['duration']:.3f} s): {describe(r['task'])}")
    emit(machine_report())
    emit(f"# total benchmark wall time {time.perf_counter() - t_run:.0f} s")
    if args.save:
        from crane_core.io import atomic_write

        with atomic_write(args.save, "w", encoding="utf-8") as fh:
            fh.write(buf.getvalue())
    return 0


# ---------------------------------------------------------------- report
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="N = 25, 100, 3 repeats, 10 random tasks, rockit/Opti at N = 25")
    ap.add_argument("--repeats", type=int, default=None, help="repeats per median (5)")
    ap.add_argument("--fresh-repeats", type=int, default=None,
                    help="fresh-process runs per median (= repeats)")
    ap.add_argument("--ns", default=None, help="comma-separated N (25,50,100,200)")
    ap.add_argument("--random", type=int, default=None, help="random tasks (50)")
    ap.add_argument("--random-n", type=int, default=100, help="N for the random set")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--random-timeout", type=float, default=120.0,
                    help="s per random task before it counts as failed (--solvers runs)")
    ap.add_argument("--others-ns", default=None,
                    help="N at which rockit and Opti are timed (default: all N)")
    ap.add_argument("--others-fresh-ns", default="100",
                    help="N at which rockit/Opti also get fresh-process runs (100)")
    ap.add_argument("--no-rockit", action="store_true")
    ap.add_argument("--no-opti", action="store_true")
    ap.add_argument("--tasks", default="ingot,wooden_box")
    ap.add_argument("--random-only", action="store_true",
                    help="only the random-set table (skip the examples and expand tables)")
    ap.add_argument("--solvers", default=None,
                    help="issue-12 comparison of these planner back-ends (ipopt,fatrop) "
                         "against the node-constrained rockit peer")
    ap.add_argument("--save", default=None, help="also write the report to this file")
    ap.add_argument("--child", choices=["laydown", "rockit", "rockit_nodes", "opti"],
                    help=argparse.SUPPRESS)
    ap.add_argument("--solver", default="ipopt", help=argparse.SUPPRESS)
    ap.add_argument("--task", help=argparse.SUPPRESS)
    ap.add_argument("--n", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--expand", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        _child(args)
        return 0
    if args.solvers:
        return solvers_report(args)

    sys.path.insert(0, os.path.dirname(HERE))
    import logging
    import warnings

    from benchmarks._common import EXAMPLES, machine_report, median, p95, table, versions
    from benchmarks.tasks import describe
    from laydown_opt import load_task

    logging.getLogger("casadi").setLevel(logging.ERROR)
    warnings.filterwarnings("ignore")
    reps = args.repeats or (3 if args.quick else 5)
    fresh_reps = args.fresh_repeats or reps
    ns = [int(s) for s in (args.ns or ("25,100" if args.quick else "25,50,100,200")).split(",")]
    others_ns = [int(s) for s in (args.others_ns or ("25" if args.quick else
                                                      ",".join(map(str, ns)))).split(",")]
    others_fresh = [int(s) for s in args.others_fresh_ns.split(",")] if not args.quick else []
    n_random = args.random if args.random is not None else (10 if args.quick else 50)
    kinds = [k for k, off in (("rockit", args.no_rockit), ("opti", args.no_opti)) if not off]
    names = [] if args.random_only else args.tasks.split(",")

    t_run = time.perf_counter()
    print(f"# plan_speed.py: repeats {reps}, fresh-process repeats {fresh_reps}, N {ns}; "
          f"{versions()}")
    print(machine_report())
    print()
    res = {}
    for name in names:
        path = str(EXAMPLES[name])
        task = load_task(path)
        for n in ns:
            res[(name, n, "laydown")] = time_laydown(task, path, n, reps, fresh_reps)
            print(f"  [{time.perf_counter() - t_run:6.0f} s] laydown_opt {name} N={n} done",
                  file=sys.stderr)
            if n in others_ns:
                for k in kinds:
                    res[(name, n, k)] = time_other(k, task, path, n, reps,
                                                   fresh_reps if n in others_fresh else 0)
                    print(f"  [{time.perf_counter() - t_run:6.0f} s] {k} {name} N={n} done",
                          file=sys.stderr)

    # ---- table 1: laydown_opt against N
    for name in names:
        rows = []
        for n in ns:
            r = res[(name, n, "laydown")]
            rows.append([str(n), r["build"], r["fresh_total"], r["fresh_wall"], r["solve"],
                         r["warm"]["mu"]["time"], r["warm"]["vhoist"]["time"], r["iter"],
                         r["warm"]["mu"]["iter"], r["warm"]["vhoist"]["iter"],
                         f"{r['duration']:.3f}", "yes" if r["success"] and r["fresh_ok"] and
                         r["warm"]["mu"]["success"] and r["warm"]["vhoist"]["success"]
                         else "NO"])
        print(table(f"laydown_opt on {name}: times in s (medians of {reps}; fresh process "
                    f"{fresh_reps})",
                    ["N", "build", "first plan", "(wall)", "solve", "warm mu", "warm v_h",
                     "iter", "it mu", "it v_h", "duration", "all ok"], rows,
                    "first plan = import + build + solve timed inside a fresh process; "
                    "(wall) = the child's whole wall time.\nwarm mu / warm v_h = re-solve "
                    "after mu_static / hoist v_max changed by 5 %, warm-started."))
    # ---- table 2: against rockit and Opti
    for name in names:
        rows = []
        for n in ns:
            base = res[(name, n, "laydown")]
            for k in ["laydown"] + kinds:
                r = res.get((name, n, k))
                if r is None:
                    continue
                lbl = {"laydown": "laydown_opt", "rockit": "rockit-meco", "opti": "Opti"}[k]
                rat = (lambda key: r[key] / base[key]) if k != "laydown" else (lambda key: 1.0)
                wr = r["warm"]["vhoist"]["time"] / base["warm"]["vhoist"]["time"]
                rows.append([f"N={n} {lbl}", r["build"], rat("build"), r["fresh_total"],
                             r["fresh_total"] / base["fresh_total"] if k != "laydown" else 1.0,
                             r["solve"], rat("solve"), r["warm"]["vhoist"]["time"],
                             wr if k != "laydown" else 1.0, r["iter"],
                             f"{r['duration']:.3f}", "yes" if r["success"] else "NO"])
        print(table(f"{name}: laydown_opt against rockit-meco and CasADi Opti (same OCP, "
                    "same N, same guess; x = ratio to laydown_opt in this run)",
                    ["solver", "construct", "x", "first plan", "x", "solve", "x", "warm v_h",
                     "x", "iter", "duration", "ok"], rows,
                    "construct for rockit/Opti = transcription + (first solve - median solve), "
                    "i.e. including nlpsol creation and expansion;\nfirst plan (fresh process) "
                    f"only at N in {others_fresh or '[]'} for rockit/Opti; rockit/Opti warm = "
                    "primal warm start from the last solution (set_initial) after set_value."))
    # ---- table 3: expand
    exp_rows = []
    for name in names:
        path = str(EXAMPLES[name])
        task = load_task(path)
        rr = {}
        for ex in (False, True):
            if ex is False and (name, 100, "laydown") in res:
                rr[ex] = res[(name, 100, "laydown")]
            else:
                rr[ex] = time_laydown(task, path, 100, reps, fresh_reps, expand=ex)
        for ex in (False, True):
            r = rr[ex]
            exp_rows.append([f"{name} expand={ex}", r["build"], r["build"] / rr[False]["build"],
                             r["fresh_total"], r["fresh_total"] / rr[False]["fresh_total"],
                             r["solve"], r["solve"] / rr[False]["solve"],
                             r["warm"]["vhoist"]["time"],
                             r["warm"]["vhoist"]["time"] / rr[False]["warm"]["vhoist"]["time"],
                             r["iter"], "yes" if r["success"] else "NO"])
        print(f"  [{time.perf_counter() - t_run:6.0f} s] expand {name} done", file=sys.stderr)
    if exp_rows:
        print(table(f"SolverOptions(expand=...) at N = 100 (x = ratio to expand=False; medians "
                    f"of {reps})", ["case", "build", "x", "first plan", "x", "solve", "x",
                                    "warm v_h", "x", "iter", "ok"], exp_rows))
    # ---- table 4: random set
    if n_random:
        rnd = time_random(n_random, args.random_n, args.seed)
        rows = rnd["rows"]
        times = [r["time"] for r in rows]
        fails = [r for r in rows if not r["success"]]
        print(table(f"random set: {len(rows)} tasks (benchmarks.tasks.random_tasks(n, seed="
                    f"{args.seed})), N = {args.random_n}, one built problem, cold solves",
                    ["statistic", "value"],
                    [["solve time median, s", median(times)], ["solve time p95, s", p95(times)],
                     ["solve time max, s", max(times)],
                     ["iterations median", median([r["iter"] for r in rows])],
                     ["iterations max", max(r["iter"] for r in rows)],
                     ["tasks > 1 s", sum(t > 1.0 for t in times)],
                     ["failures", len(fails)],
                     ["precheck rejections while drawing", rnd["rejected"]],
                     ["duration / lower bound, median",
                      median([r["duration"] / r["lower_bound"] for r in rows if r["success"]])]]))
        if fails:
            print("failures:")
            for r in fails:
                print(f"  {describe(r['task'])}\n    -> {r['status']}: {r['message']}")
        print("slowest 5:")
        for r in sorted(rows, key=lambda r: -r["time"])[:5]:
            att = ", ".join(f"{a['guess']}/{a['status']}/{a['iter']}" for a in r["attempts"])
            print(f"  {r['time']:.2f} s, {r['iter']} it, {r['status']}: {describe(r['task'])}\n"
                  f"    attempts: {att}; coarse: {r['coarse']}")
        print()
    print(machine_report())
    print(f"# total benchmark wall time {time.perf_counter() - t_run:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

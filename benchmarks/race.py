"""Warm re-solves raced against a cold solve (``SolverOptions.warm_race``; guard.race).

Two tables, one run, interleaved repeats (medians):

1. **Sharing**: one FATROP solve of the ingot (N, the cold solve's own arguments) in a
   forked child alone, against two identical ones at once run to their end: what two
   contenders cost each other on this machine (cores, caches, memory bandwidth).
2. **Contenders**: per task and change (hoist v_max -5 %, mu_static -5 %), the cold solve
   of the changed task and its warm re-solve from the unchanged task's plan with the race
   off (the warm solve alone, capped, then cold) and with each contender set of
   ``problem.RACE_ORDER``: FATROP warm + cold (the 2-core default), Ipopt warm + cold, all
   three.  Ratios are to the cold solve measured in the same loop.

Run: ``python benchmarks/race.py [--n 100] [--repeats 6] [--save FILE]``.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
import warnings

HERE = os.path.dirname(os.path.abspath(__file__))

SETS = {"FATROP warm + cold": ("fatrop warm", "cold"),
        "Ipopt warm + cold": ("ipopt warm", "cold"),
        "all three": ("fatrop warm", "cold", "ipopt warm")}


def sharing(task, n, reps) -> list:
    from benchmarks._common import median
    from laydown_opt import LaydownProblem, SolverOptions
    from laydown_opt.planner import guard

    prob = LaydownProblem(SolverOptions(n_intervals=n, solver="fatrop"))
    prob.solve(task)
    seen = {}
    orig = guard.call_guarded

    def spy(solver, args, budget, wall, solve=None):
        seen.setdefault("call", (solver, args))
        return orig(solver, args, budget, wall, solve)

    guard.call_guarded = spy
    try:
        prob.solve(task)
    finally:
        guard.call_guarded = orig
    solver, args = seen["call"]
    one, two = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        orig(solver, args, 100.0, 100.0)
        one.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        guard.race([(solver, args, 100.0), (solver, args, 100.0)], lambda i, st: False,
                   100.0)
        two.append(time.perf_counter() - t0)
    return [["one FATROP solve, forked, alone", median(one), 1.0],
            ["two identical ones at once (both to their end)", median(two),
             median(two) / median(one)]]


def contenders(name, task, n, reps) -> list:
    from benchmarks._common import changed_task, median
    from laydown_opt import LaydownProblem, SolverOptions
    from laydown_opt.planner import guard
    from laydown_opt.planner import problem as pm

    rows = []
    probs = {"race off": LaydownProblem(SolverOptions(n_intervals=n, warm_race=False))}
    for k in SETS:
        probs[k] = LaydownProblem(SolverOptions(n_intervals=n))
    base = {k: p.solve(task) for k, p in probs.items()}
    default = pm.RACE_ORDER
    real_cores = guard.cores
    for which in ("hoist v_max -5 %", "mu_static -5 %"):
        other = changed_task(task, "mu" if which.startswith("mu") else "vhoist")
        for k, p in probs.items():  # solver instances of every contender, not counted
            if k in SETS:
                pm.RACE_ORDER, guard.cores = SETS[k], (lambda k=k: len(SETS[k]))
            p.solve(other, warm_start=base[k])
            pm.RACE_ORDER, guard.cores = default, real_cores
        t = {k: [] for k in ("cold", *probs)}
        wins = {k: [] for k in probs}
        for _ in range(reps):
            t0 = time.perf_counter()
            probs["race off"].solve(other)
            t["cold"].append(time.perf_counter() - t0)
            for k, p in probs.items():
                if k in SETS:
                    pm.RACE_ORDER, guard.cores = SETS[k], (lambda k=k: len(SETS[k]))
                try:
                    t0 = time.perf_counter()
                    r = p.solve(other, warm_start=base[k])
                    t[k].append(time.perf_counter() - t0)
                finally:
                    pm.RACE_ORDER, guard.cores = default, real_cores
                if not r.success:
                    raise RuntimeError(f"{name} {which} {k}: {r.message}")
                wins[k] += [x["winner"] or "none" for x in r.info.get("race", [])
                            if x.get("stage", "warm start") == "warm start"]
        c = median(t["cold"])
        rows.append([name, which, "cold alone", c, 1.0, ""])
        for k in probs:
            w = {}
            for x in wins[k]:
                w[x] = w.get(x, 0) + 1
            rows.append([name, which, k, median(t[k]), median(t[k]) / c,
                         ", ".join(f"{a} {b}" for a, b in sorted(w.items())) or "-"])
    return rows


def main(argv=None) -> int:
    sys.path.insert(0, os.path.dirname(HERE))
    warnings.filterwarnings("ignore")
    logging.getLogger("casadi").setLevel(logging.ERROR)
    from benchmarks._common import machine_report, table, versions
    from laydown_opt import load_task

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=6)
    ap.add_argument("--save", default=None)
    a = ap.parse_args(argv)
    ex = os.path.join(os.path.dirname(HERE), "examples")
    tasks = {t: load_task(os.path.join(ex, f"{t}.toml")) for t in ("ingot", "wooden_box")}
    t_run = time.perf_counter()
    out = [f"# race.py --n {a.n} --repeats {a.repeats}; {versions()}", machine_report()]
    print("\n".join(out), flush=True)
    text = table(f"sharing: the ingot's cold FATROP solve, N = {a.n} (s, medians of "
                 f"{a.repeats})", ["case", "wall", "ratio"],
                 sharing(tasks["ingot"], a.n, a.repeats))
    print(text, flush=True)
    out.append(text)
    rows = []
    for name, task in tasks.items():
        rows += contenders(name, task, a.n, a.repeats)
    text = table(f"warm re-solves, N = {a.n}, FATROP back-end (s, medians of {a.repeats}, "
                 "interleaved; ratio to the cold solve of the changed task)",
                 ["task", "change", "warm re-solve", "wall", "of cold", "race won by"], rows,
                 "race off = the warm solve alone, capped at 0.6 of a cold solve's "
                 "iterations, then cold; the sets are problem.RACE_ORDER's (the default on "
                 "2 cores: FATROP warm + cold).")
    print(text, flush=True)
    out.append(text)
    out.append(machine_report())
    out.append(f"# total {time.perf_counter() - t_run:.0f} s")
    print("\n".join(out[-2:]))
    if a.save:
        from crane_core.io import atomic_write

        with atomic_write(a.save, "w", encoding="utf-8") as fh:
            fh.write("\n".join(out) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Cost of the FATROP guard (laydown_opt/planner/guard.py): each FATROP call runs in a forked
child with a CPU-time budget.  Interleaved A/B on the same built problems: FATROP called
in-process (``fatrop_guard = 0``) against guarded (the default), the same tasks, same N.

Prints per FATROP call: the wall time of the solver calls (medians over the repeats), their
difference (what the guard costs in all: fork, the child's copy-on-write page faults, the
pipe, unpickling) and the parent-side part alone (``plan.info["guard"]["overhead"]``), and
the budgets the guard set.  Run: ``python benchmarks/fatrop_guard.py [--n 100] [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import sys
import time
import warnings

HERE = os.path.dirname(os.path.abspath(__file__))


def main(argv=None) -> int:
    sys.path.insert(0, os.path.dirname(HERE))
    warnings.filterwarnings("ignore")
    logging.getLogger("casadi").setLevel(logging.ERROR)
    from benchmarks._common import machine_report
    from benchmarks.tasks import random_tasks
    from laydown_opt import LaydownProblem, SolverOptions, load_task

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)
    tasks = {"ingot": load_task(os.path.join(os.path.dirname(HERE), "examples", "ingot.toml")),
             "rand0-1": random_tasks(50, 0)[1], "rand0-18": random_tasks(50, 0)[18]}
    probs = {g: LaydownProblem(SolverOptions(n_intervals=a.n, solver="fatrop", fatrop_guard=g))
             for g in (0.0, 3.0)}
    for p in probs.values():  # solver instances and the CPU model, not counted
        p.solve(tasks["ingot"])
    print(f"FATROP guard cost, N = {a.n}, medians of {a.repeats} interleaved repeats "
          "(per FATROP call; s)")
    print(f"{'task':10} {'calls':>5} {'in-process':>11} {'guarded':>9} {'difference':>11} "
          f"{'parent side':>12} {'budget':>7} {'duration equal':>15}")
    for name, t in tasks.items():
        wall = {0.0: [], 3.0: []}
        par, calls, budgets, durs = [], 0, [], {}
        for _ in range(a.repeats):
            for g, p in probs.items():
                plan = p.solve(t)
                st = plan.info["solver_stats"]["fatrop"]
                wall[g].append(st["t_wall_total"] / st["solves"])
                durs[g] = plan.duration
                if g:
                    gi = plan.info["guard"]
                    par.append(gi["overhead"] / max(gi["forked"], 1))
                    calls = gi["solves"]
                    budgets += gi["budgets"]
        m0, m3 = statistics.median(wall[0.0]), statistics.median(wall[3.0])
        print(f"{name:10} {calls:5d} {m0:11.4f} {m3:9.4f} {m3 - m0:+11.4f} "
              f"{statistics.median(par):12.4f} {statistics.median(budgets):7.1f} "
              f"{str(abs(durs[3.0] - durs[0.0]) <= 1e-9 * durs[0.0]):>15}")
    print(machine_report())
    return 0


if __name__ == "__main__":
    t0 = time.perf_counter()
    rc = main()
    print(f"# total {time.perf_counter() - t0:.0f} s")
    sys.exit(rc)

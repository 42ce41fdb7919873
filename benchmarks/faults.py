"""Timed signals against real runs: print what each interrupt left (the README's reliability
figures).

Each run is ``laydown-opt plan examples/ingot.toml`` with the fast settings of issue 16
(or ``liftoff simulate`` with ``--tool liftoff``) into a directory holding an earlier run's
files, interrupted at a seeded random moment over its duration by SIGINT, SIGTERM, a
double Ctrl-C or SIGKILL.  The table gives the exit code and what the directory holds
afterwards: ``old`` (the earlier run intact), ``new`` (the complete new run) or ``mixed``,
and whether anything was left beside it (staging, lock, journal); a SIGKILLed run is
followed by a normal run, which must repair and succeed::

    python benchmarks/faults.py -n 40 --seed 16          # about 2 minutes on 2 cores
"""

from __future__ import annotations

import argparse
import collections
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_faults_signals import (LIFT_OLD, OLD, _leftovers, _lift_cmd, _lift_state,  # noqa: E402
                                 _plan_cmd, _plan_state, _seed)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=40, help="runs")
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--tool", choices=("plan", "liftoff"), default="plan")
    args = ap.parse_args(argv)
    cmd_of, state_of, old = ((_plan_cmd, _plan_state, OLD) if args.tool == "plan"
                             else (_lift_cmd, _lift_state, LIFT_OLD))
    rng = random.Random(args.seed)
    kinds = ["SIGINT", "SIGTERM", "double SIGINT", "SIGKILL"]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        t0 = time.perf_counter()
        subprocess.run(cmd_of(tmp / "probe" / "out"), capture_output=True, cwd=ROOT,
                       check=True)
        t_run = time.perf_counter() - t0
        print(f"undisturbed run: {t_run:.2f} s; {args.n} interrupted runs, seed {args.seed}\n")
        print("| # | signal | at (s) | exit | directory | left beside | next run |")
        print("|---|---|---|---|---|---|---|")
        tally = collections.Counter()
        for i in range(args.n):
            kind = kinds[i % len(kinds)]
            delay = rng.uniform(0.05, 1.1 * t_run)
            out = tmp / f"r{i}" / "out"
            _seed(out, old)
            p = subprocess.Popen(cmd_of(out), stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, cwd=ROOT)
            time.sleep(delay)
            sig = {"SIGKILL": signal.SIGKILL, "SIGTERM": signal.SIGTERM}.get(kind,
                                                                             signal.SIGINT)
            if p.poll() is None:
                p.send_signal(sig)
                if kind == "double SIGINT":
                    time.sleep(0.03)
                    if p.poll() is None:
                        p.send_signal(sig)
            rc = p.wait(120)
            state, left = state_of(out), _leftovers(out.parent)
            nxt = "-"
            if kind == "SIGKILL":
                r = subprocess.run(cmd_of(out), capture_output=True, cwd=ROOT, timeout=120)
                nxt = f"exit {r.returncode}, {state_of(out)}, left {len(_leftovers(out.parent))}"
            tally[(kind, rc, state.split(":")[0], bool(left))] += 1
            print(f"| {i} | {kind} | {delay:.2f} | {rc} | {state} | {', '.join(left) or '-'} "
                  f"| {nxt} |")
        print("\n| signal | exit | directory | anything left | runs |")
        print("|---|---|---|---|---|")
        for (kind, rc, state, left), n in sorted(tally.items()):
            print(f"| {kind} | {rc} | {state} | {'yes' if left else 'no'} | {n} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

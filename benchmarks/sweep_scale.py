"""Sweep throughput: the same >= 1000-scenario sweep serially, on 2 local processes and
on a Dask LocalCluster with 2 workers, in one run.

Prints, for each executor, the sweep wall time, scenarios per second, the speed-up over
the serial run and the parallel efficiency (speed-up / 2), and checks that the three
tables are identical (every column except wall_time_s).  The machine has 2 cores
shared with other work, so the load average at the start and end is printed too:
two processes can be slower than one when the cores are busy.

    python benchmarks/sweep_scale.py [--n-side 10] [--t-end 15] [--rate 100]

Default grid: offset 0..1.2 m x hoist speed 0.01..0.1 m/s x mu_s 0.25..0.45, 10 values
each (1000 scenarios), 15 s at 100 Hz (covers lift-off and the first swings except at
the slowest hoist and largest offsets, which are 'no_liftoff' rows: still simulated).
Target (issue 6): >= 1000 scenarios in <= 2 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import os
import time
from pathlib import Path

import numpy as np

from liftoff import load_scenario
from liftoff.sweep import sweep

ROOT = Path(__file__).resolve().parents[1]


def _warm(_):
    """Import the simulator in a worker (so start-up is not in the timed sweep)."""
    import liftoff.simulate  # noqa: F401

    return os.getpid()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=ROOT / "examples" / "liftoff_offcentre.toml")
    ap.add_argument("--n-side", type=int, default=10, help="values per axis (3 axes)")
    ap.add_argument("--t-end", type=float, default=15.0)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--control", default="none")
    args = ap.parse_args(argv)
    sc = load_scenario(args.config).with_(control={"mode": args.control})
    k = args.n_side
    grid = {"offset": [float(v) for v in np.linspace(0.0, 1.2, k)],
            "hoist_speed": [float(v) for v in np.linspace(0.01, 0.1, k)],
            "mu_s": [float(v) for v in np.linspace(0.25, 0.45, k)]}
    n = k**3
    kw = dict(t_end=args.t_end, output_rate_hz=args.rate, progress=False)
    print(f"{n} scenarios, {args.t_end:g} s at {args.rate:g} Hz, control {args.control}; "
          f"load average at start {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    runs = {}
    runs["serial (in-process)"] = sweep(sc, grid, workers=1, **kw)
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        list(pool.map(_warm, range(2)))                   # start the workers, untimed
        runs["2 local processes"] = sweep(sc, grid, pool, workers=2, **kw)
    from distributed import Client, LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.run(_warm, 0)                              # import in the workers
        t_start = time.perf_counter() - t0
        runs["Dask LocalCluster, 2 workers"] = sweep(sc, grid, client.get_executor(),
                                                     workers=2, **kw)
    ref = runs["serial (in-process)"]
    base = ref.wall_time
    print("| executor | wall | scenarios/s | speed-up vs serial | parallel efficiency | "
          "table identical to serial | rows ok / no lift-off / failed |")
    print("|---|---|---|---|---|---|---|")
    for name, res in runs.items():
        st = [r["status"] for r in res.rows]
        ok, nl = st.count("ok"), st.count("no_liftoff")
        same = res.to_csv(timing=False) == ref.to_csv(timing=False)
        sp = base / res.wall_time
        eff = sp / (1 if name.startswith("serial") else 2)
        print(f"| {name} | {res.wall_time:.1f} s | {res.scenarios_per_second:.1f} | "
              f"{sp:.2f} x | {100 * eff:.0f} % | {'yes' if same else 'NO'} | "
              f"{ok} / {nl} / {len(st) - ok - nl} |")
    best = min(r.wall_time for r in runs.values())
    per = np.median([r["wall_time_s"] for r in ref.rows])
    print(f"\nmedian single scenario (serial, model build + integration): {1e3 * per:.0f} ms; "
          f"Dask cluster start-up and imports (not in the sweep time): {t_start:.1f} s; "
          f"chunk size {runs['2 local processes'].meta['chunk_size']}")
    print(f"fastest: {n} scenarios in {best:.1f} s (target <= 120 s); load average at end "
          f"{os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Speed of the lift-off simulator on the paper case (30 s, examples/liftoff_offcentre.toml).

For each output rate (100 Hz, 1 kHz) and method (CVODES, IDAS, scipy Radau, scipy
LSODA, all integrating the same CasADi RHS and Jacobian at the same tolerances) it
prints the median wall time of 5 runs, the real-time factor (simulated s per wall s),
the speed-up of CVODES over each method, and the agreement with CVODES: the largest
corner-position difference over the run and the lift-off / last-contact time
differences.  Wall time is the integration call only (the model is built once and the
CasADi integrator object is cached, as in repeated use).

    python benchmarks/liftoff_speed.py [--repeats 5] [--config FILE]

Targets (issue 5): CVODES >= 300 x real time, and >= 10 x faster than scipy Radau.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np

from liftoff import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("cvodes", "idas", "scipy-radau", "scipy-lsoda")
CORNERS = ("corner_c_x", "corner_c_y", "corner_d_x", "corner_d_y")


def run(config: Path, repeats: int, t_end: float = 30.0) -> list[dict]:
    sc = load_scenario(config)
    rows = []
    for rate in (100.0, 1000.0):
        simulate(sc, t_end, rate)                       # build and cache the integrator
        ref = None
        for method in METHODS:
            walls, res = [], None
            for _ in range(repeats):
                res = simulate(sc, t_end, rate, method=method)
                walls.append(res.wall_time)
            med = statistics.median(walls)
            if method == "cvodes":
                ref, ref_wall = res, med
            m, mr = res.metrics(), ref.metrics()
            dev = max(float(np.nanmax(np.abs(res[k] - ref[k]))) for k in CORNERS)
            rows.append({
                "rate": rate, "method": method, "wall": med, "rtf": t_end / med,
                "speedup": med / ref_wall, "dev_mm": 1e3 * dev,
                "dlift_ms": 1e3 * abs(m["liftoff_time_s"] - mr["liftoff_time_s"]),
                "dlast_ms": 1e3 * abs(m["last_contact_time_s"] - mr["last_contact_time_s"]),
                "impacts": m["impacts_after_liftoff"]["total"], "ok": res.success,
            })
    return rows


def table(rows: list[dict]) -> str:
    head = ("| output | method | wall (median of 5) | x real time | wall / CVODES wall | "
            "max corner diff vs CVODES | lift-off diff | last-contact diff | impacts |")
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        lines.append(
            f"| {r['rate']:g} Hz | {r['method']} | {r['wall'] * 1e3:.1f} ms | {r['rtf']:.0f} | "
            f"{r['speedup']:.1f} x | {r['dev_mm']:.4f} mm | {r['dlift_ms']:.1f} ms | "
            f"{r['dlast_ms']:.1f} ms | {r['impacts']} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--config", type=Path, default=ROOT / "examples" / "liftoff_offcentre.toml")
    args = ap.parse_args(argv)
    rows = run(args.config, args.repeats)
    print(table(rows))
    cv = [r for r in rows if r["method"] == "cvodes"]
    radau = [r for r in rows if r["method"] == "scipy-radau"]
    print()
    for c, r in zip(cv, radau):
        print(f"{c['rate']:g} Hz: CVODES {c['rtf']:.0f} x real time (target >= 300), "
              f"{r['speedup']:.0f} x faster than scipy Radau (target >= 10)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

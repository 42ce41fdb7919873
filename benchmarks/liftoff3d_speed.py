"""Speed of the 3-D lift-off simulator on the diagonal case (30 s,
examples/liftoff_diagonal.toml), beside the 2-D paper case and MuJoCo (issue 15, item 6).

Rows (all measured in this run, on this machine): the 3-D model with CVODES (the CasADi
SX virtual machine), with CVODES on the JIT-compiled RHS and Jacobian
(``simulate3d(..., jit=True)``; the one-off compile time is printed separately), with
IDAS; the 2-D paper case with CVODES as the baseline (CasADi's integrator, and the
compiled 2-D model that ``liftoff.simulate`` uses on repeated calls); and MuJoCo on the
same 3-D case
(benchmarks/crosscheck_mujoco3d.py: the engine's own step loop, ``native`` friction and
no per-step Python work, so the most favourable MuJoCo time; with ``--mujoco-matched``
also the ``matched`` cross-check run with its per-step Python updates).  Wall time is
the integration call only (the model is built and the integrator cached first, as in
repeated use), median of ``--repeats`` runs; agreement is measured against the 3-D
CVODES run at the same output rate.

    python benchmarks/liftoff3d_speed.py [--repeats 5] [--mujoco-repeats 1] [--no-mujoco]

Target (issue 15): the 3-D diagonal case at 1 kHz output >= 100 x real time with CVODES.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from liftoff import load_scenario, simulate  # noqa: E402
from liftoff.spatial import load_scenario3d, simulate3d  # noqa: E402
from liftoff.spatial.dynamics import initial_geometry  # noqa: E402
from liftoff.spatial.params import CORNER_NAMES  # noqa: E402

CORNERS = tuple(f"corner_{c}_{k}" for c in CORNER_NAMES for k in "xyz")


def _median_wall(fn, repeats):
    walls, res = [], None
    for _ in range(repeats):
        res = fn()
        walls.append(res.wall_time)
    return statistics.median(walls), res


def run(repeats: int, mujoco_repeats: int, t_end: float = 30.0,
        matched: bool = False) -> tuple[list, dict]:
    sc = load_scenario3d(ROOT / "examples" / "liftoff_diagonal.toml")
    sc2 = load_scenario(ROOT / "examples" / "liftoff_offcentre.toml")
    rows, notes = [], {}
    for rate in (100.0, 1000.0):
        simulate3d(sc, t_end, rate)                        # build, cache the integrator
        t0 = time.perf_counter()
        simulate3d(sc, t_end, rate, jit=True)              # compile once
        notes[f"jit_build_{rate:g}"] = time.perf_counter() - t0
        simulate(sc2, t_end, rate, compiled=False)        # CasADi's integrator, cached
        simulate(sc2, t_end, rate, compiled=True)         # the compiled 2-D model
        ref_wall, ref = _median_wall(lambda: simulate3d(sc, t_end, rate), repeats)
        cases = [("3-D diagonal", "cvodes", ref_wall, ref),
                 ("3-D diagonal", "cvodes, JIT-compiled RHS",
                  *_median_wall(lambda: simulate3d(sc, t_end, rate, jit=True), repeats)),
                 ("3-D diagonal", "idas",
                  *_median_wall(lambda: simulate3d(sc, t_end, rate, method="idas"), repeats)),
                 ("2-D paper case", "cvodes",
                  *_median_wall(lambda: simulate(sc2, t_end, rate, compiled=False), repeats)),
                 ("2-D paper case", "cvodes, compiled model (liftoff.compiled)",
                  *_median_wall(lambda: simulate(sc2, t_end, rate, compiled=True), repeats))]
        for case, method, wall, res in cases:
            three = case.startswith("3-D")
            dev = (max(float(np.max(np.abs(res[k] - ref[k]))) for k in CORNERS) if three
                   else None)
            tl, tr = res.liftoff_time(), ref.liftoff_time()
            rows.append({"rate": rate, "case": case, "method": method, "wall": wall,
                         "rtf": t_end / wall, "ratio": wall / ref_wall,
                         "dev_mm": None if dev is None else 1e3 * dev,
                         "dlift_ms": 1e3 * abs(tl - tr) if three else None,
                         "ok": res.success})
    if mujoco_repeats > 0:
        rows += _mujoco_rows(sc, t_end, mujoco_repeats, rows_ref(rows), matched)
    return rows, notes


def rows_ref(rows):
    return next(r for r in rows if r["rate"] == 1000.0 and r["method"] == "cvodes"
                and r["case"].startswith("3-D"))


def _mujoco_rows(sc, t_end, repeats, ref_1k, matched):
    try:
        import mujoco
    except ImportError:
        print("(mujoco not installed: no MuJoCo rows; pip install mujoco)")
        return []
    from crosscheck_mujoco3d import MujocoLift3D

    out = []
    # engine only: the model's own step loop (native friction, no per-step Python updates)
    walls = []
    for _ in range(repeats):
        ml = MujocoLift3D(sc, "native")
        m, d = ml.model, ml.data
        ml._set_pose(m, d, initial_geometry(sc)[0])
        mujoco.mj_forward(m, d)
        n = int(round(t_end / ml.dt))
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        walls.append(time.perf_counter() - t0)
    w = statistics.median(walls)
    out.append({"rate": 1000.0, "case": "3-D diagonal", "method":
                f"MuJoCo {mujoco.__version__} engine loop (dt 0.2 ms, native)",
                "wall": w, "rtf": t_end / w, "ratio": w / ref_1k["wall"], "dev_mm": None,
                "dlift_ms": None, "ok": True})
    if not matched:
        return out
    walls = []
    res = None
    for _ in range(repeats):
        res = MujocoLift3D(sc, "matched").run(t_end, 1000.0)
        walls.append(res.wall_time)
    w = statistics.median(walls)
    out.append({"rate": 1000.0, "case": "3-D diagonal", "method":
                "MuJoCo cross-check run (matched, per-step Python updates)",
                "wall": w, "rtf": t_end / w, "ratio": w / ref_1k["wall"], "dev_mm": None,
                "dlift_ms": None, "ok": res.success})
    return out


def table(rows) -> str:
    head = ("| output | case | method | wall (median) | x real time | wall / 3-D CVODES wall "
            "| max corner diff vs 3-D CVODES | lift-off diff |")
    out = [head, "|" + "---|" * 8]
    for r in rows:
        dev = "-" if r["dev_mm"] is None else f"{r['dev_mm']:.4f} mm"
        dl = "-" if r["dlift_ms"] is None else f"{r['dlift_ms']:.1f} ms"
        out.append(f"| {r['rate']:g} Hz | {r['case']} | {r['method']} | {1e3 * r['wall']:.1f} ms"
                   f" | {r['rtf']:.0f} | {r['ratio']:.2f} x | {dev} | {dl} |"
                   + ("" if r["ok"] else " FAILED"))
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--mujoco-repeats", type=int, default=1)
    ap.add_argument("--no-mujoco", action="store_true")
    ap.add_argument("--mujoco-matched", action="store_true",
                    help="also time the cross-check run (minutes: Python work every step)")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    rows, notes = run(args.repeats, 0 if args.no_mujoco else args.mujoco_repeats,
                      matched=args.mujoco_matched)
    print(f"30 s lifts, rtol 1e-5, atol 1e-7 (scenario solver settings); load average "
          f"{load:.2f} at the start, {os.getloadavg()[0]:.2f} at the end; "
          f"{os.cpu_count()} cores")
    print(table(rows))
    print(f"JIT compile (once per scenario and output grid): "
          f"{notes['jit_build_100']:.1f} s (100 Hz grid), {notes['jit_build_1000']:.1f} s "
          f"(1 kHz grid)")
    ok = any(r["rate"] == 1000.0 and r["method"].startswith("cvodes") and r["rtf"] >= 100
             and r["case"].startswith("3-D") for r in rows)
    print("target >= 100 x real time at 1 kHz with CVODES:", "met" if ok else "NOT met")
    return 0


if __name__ == "__main__":
    sys.exit(main())

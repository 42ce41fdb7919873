"""Speed of the lift-off simulator on the paper case (30 s, examples/liftoff_offcentre.toml).

For each output rate (100 Hz, 1 kHz) and method (CVODES, IDAS, scipy Radau, scipy
LSODA, all integrating the same CasADi RHS and Jacobian at the same tolerances) it
prints, as medians of repeated runs, two wall times: the integration alone
(``LiftResult.wall_time``) and the whole ``simulate()`` call a user makes
(``LiftResult.call_time``: model look-up, integration, the outputs at every sample),
each with its real-time factor (simulated s per wall s); the speed-up of CVODES over
each method; and the agreement with CVODES (the largest corner-position difference
over the run, the lift-off / last-contact time differences).  The model is built once
and the CasADi integrator and the mapped output function are cached, as in repeated
use; the first call (which builds them) is timed separately.  ``metrics()`` (event
location included) is timed as a third column.

    python benchmarks/liftoff_speed.py [--repeats 7] [--config FILE] [--fast-only]
                                       [--profile [--jit]]

In the same run it also times the previous output path (CasADi's mapped output function,
``liftoff.simulate.VECTORISE_MIN_SAMPLES`` set out of reach) against the numpy
translation now used, and with ``--profile`` prints where the time of one 1 kHz call
goes (process CPU time, medians, interleaved): the CVODES integration with its full
output grid and with a single output time (the cost of the 30000 output returns), its
RHS and Jacobian evaluations (CasADi's own timers) and counters, and the outputs; with
``--jit`` also the integrator with CasADi's JIT-compiled RHS and Jacobian (C compiler
needed; about 10 s to build).

``cvodes`` is the default path of ``simulate()``: CVODES on the model compiled to C
(:mod:`liftoff.compiled`; the library is compiled on the first call unless cached);
``cvodes-casadi`` is CasADi's integrator on the same model (``compiled=False``, the path
before and the fallback without a C compiler), measured in the same run; with
``--profile`` both integrators and all three output paths are timed, interleaved.

Targets: CVODES >= 600 x real time for the integrator and >= 300 x for the whole
simulate() call at 1 kHz (issue 13), >= 10 x faster than scipy Radau (issue 5).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from liftoff import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
# (label, method, compiled): "cvodes" is what simulate() does by default (the model
# compiled to C, liftoff.compiled); "cvodes-casadi" is CasADi's integrator (the path
# before, and the fallback without a C compiler), timed in the same run
METHODS = (("cvodes", "cvodes", None), ("cvodes-casadi", "cvodes", False),
           ("idas", "idas", None), ("scipy-radau", "scipy-radau", None),
           ("scipy-lsoda", "scipy-lsoda", None))
FAST = METHODS[:3]
CORNERS = ("corner_c_x", "corner_c_y", "corner_d_x", "corner_d_y")


def run(config: Path, repeats: int, t_end: float = 30.0, methods=METHODS) -> list[dict]:
    sc = load_scenario(config)
    rows = []
    for rate in (100.0, 1000.0):
        t0 = time.perf_counter()
        simulate(sc, t_end, rate, compiled=True)        # build the model, compile (unless
        first = time.perf_counter() - t0                # cached) and load the library
        simulate(sc, t_end, rate, compiled=False)       # build CasADi's grid integrator
        ref = None
        for label, method, compiled in methods:
            walls, calls, cpus, ccpus, mets, res = [], [], [], [], [], None
            n = repeats if method in ("cvodes", "idas") else max(1, min(repeats, 3))
            for _ in range(n):
                res = simulate(sc, t_end, rate, method=method, compiled=compiled)
                walls.append(res.wall_time)
                calls.append(res.call_time)
                cpus.append(res.cpu_time)
                ccpus.append(res.call_cpu_time)
                t0 = time.perf_counter()
                res.metrics()
                mets.append(time.perf_counter() - t0)
            med = statistics.median(walls)
            call = statistics.median(calls)
            if label == "cvodes":
                ref, ref_wall = res, med
            m, mr = res.metrics(), ref.metrics()
            dev = max(float(np.nanmax(np.abs(res[k] - ref[k]))) for k in CORNERS)
            rows.append({
                "rate": rate, "method": label, "compiled": res.compiled, "wall": med,
                "rtf": t_end / med,
                "call": call, "call_rtf": t_end / call, "metrics": statistics.median(mets),
                "cpu_rtf": t_end / statistics.median(cpus),
                "call_cpu_rtf": t_end / statistics.median(ccpus),
                "first": first if label == "cvodes" else float("nan"), "n": n,
                "speedup": med / ref_wall, "dev_mm": 1e3 * dev,
                "dlift_ms": 1e3 * abs(m["liftoff_time_s"] - mr["liftoff_time_s"]),
                "dlast_ms": 1e3 * abs(m["last_contact_time_s"] - mr["last_contact_time_s"]),
                "impacts": m["impacts_after_liftoff"]["total"], "ok": res.success,
            })
    return rows


def baseline(config: Path, repeats: int, t_end: float = 30.0, rate: float = 1000.0) -> dict:
    """The simulate() output path before issue 13, timed in the same run: the CasADi
    integrator called with DM arguments and its states converted with ``np.array``, then
    ``model.outputs.map(n)`` built on every call and its DM result converted the same way.
    Returns medians: integrator (s), whole (s)."""
    import casadi as ca

    from liftoff.model import build_model

    sc = load_scenario(config)
    model = build_model(sc)
    grid = np.linspace(0.0, t_end, int(round(t_end * rate)) + 1)
    opts = {"abstol": sc.solver.atol, "reltol": sc.solver.rtol, "max_num_steps": 1_000_000,
            "max_order": 5}
    integ = ca.integrator("baseline", "cvodes", model.dae, 0.0, list(grid[1:]), opts)
    s0 = np.array(model.s0)
    walls, totals = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        S = np.hstack([s0[:, None], np.array(integ(x0=s0)["xf"])]).T
        t1 = time.perf_counter()
        Y = np.array(model.outputs.map(grid.size)(grid[None, :], S.T)).T
        t2 = time.perf_counter()
        assert Y.shape == (grid.size, model.outputs.size1_out(0))
        walls.append(t1 - t0)
        totals.append(t2 - t0)
    return {"wall": statistics.median(walls), "call": statistics.median(totals)}


def previous_outputs(config: Path, repeats: int, t_end: float = 30.0,
                     rate: float = 1000.0) -> dict:
    """Whole simulate() call with the outputs through CasADi's mapped function (the path
    before the numpy translation) and now, interleaved; medians of wall and CPU."""
    ls = sys.modules["liftoff.simulate"]
    sc = load_scenario(config)
    simulate(sc, t_end, rate, compiled=False)
    keep = ls.VECTORISE_MIN_SAMPLES
    got = {"map": [], "numpy": []}
    try:
        for _ in range(repeats):
            for name, lim in (("map", float("inf")), ("numpy", keep)):
                ls.VECTORISE_MIN_SAMPLES = lim
                r = simulate(sc, t_end, rate, compiled=False)
                got[name].append((r.call_time, r.call_cpu_time, r.wall_time, r.cpu_time))
    finally:
        ls.VECTORISE_MIN_SAMPLES = keep
    med = {k: [statistics.median(x[i] for x in v) for i in range(4)] for k, v in got.items()}
    return med


def profile(config: Path, repeats: int, jit: bool = False, t_end: float = 30.0,
            rate: float = 1000.0) -> str:
    """Where one simulate() call at ``rate`` spends its CPU time (see the module doc)."""
    import casadi as ca

    from liftoff.model import build_model

    ls = sys.modules["liftoff.simulate"]
    sc = load_scenario(config)
    model = build_model(sc)
    grid = np.linspace(0.0, t_end, int(round(t_end * rate)) + 1)
    opts = {"abstol": sc.solver.atol, "reltol": sc.solver.rtol, "max_num_steps": 1_000_000,
            "max_order": 5}
    integs = {"CVODES, full output grid": ca.integrator("p_full", "cvodes", model.dae, 0.0,
                                                        list(grid[1:]), opts),
              "CVODES, one output time": ca.integrator("p_one", "cvodes", model.dae, 0.0,
                                                       [t_end], opts)}
    if jit:
        integs["CVODES, full grid, JIT-compiled RHS and Jacobian"] = ca.integrator(
            "p_jit", "cvodes", model.dae, 0.0, list(grid[1:]),
            dict(opts, jit=True, compiler="shell", jit_options={"flags": ["-O2"]}))
    s0 = np.array(model.s0)
    S = simulate(sc, t_end, rate).states
    from liftoff.compiled import compiled_model

    cm = compiled_model(model)
    cpu = {k: [] for k in integs}
    if cm is not None:
        cpu["CVODES on the compiled model (liftoff.compiled), full grid"] = []
        cpu["outputs, compiled C (liftoff.compiled)"] = []
    cpu["outputs, numpy translation"] = []
    cpu["outputs, CasADi map (buffer interface)"] = []
    cstats = {}

    def integrate(ig):                 # as simulate() does: buffer interface, no DM
        xf = np.full((ig.numel_out(0) // s0.size, s0.size), np.nan)
        buf, run = ig.buffer()
        x0 = np.ascontiguousarray(s0)
        buf.set_arg(0, memoryview(x0))
        buf.set_res(0, memoryview(xf))
        run()
        return xf

    full = None
    keep = ls.VECTORISE_MIN_SAMPLES
    try:
        for _ in range(repeats):
            for k, ig in integs.items():
                c0 = time.process_time()
                xf = integrate(ig)
                cpu[k].append(time.process_time() - c0)
                if k.endswith("full output grid"):
                    full = xf
                elif "JIT" in k:
                    assert np.array_equal(xf, full), "JIT changed the states"
            if cm is not None:
                c0 = time.process_time()
                _, ok, _, cstats = cm.integrate(0.0, s0, grid[1:], sc.solver.rtol,
                                                sc.solver.atol, sc.solver.max_step)
                cpu["CVODES on the compiled model (liftoff.compiled), full grid"].append(
                    time.process_time() - c0)
                c0 = time.process_time()
                cm.outputs(grid, S)
                cpu["outputs, compiled C (liftoff.compiled)"].append(time.process_time() - c0)
            for k, lim in (("outputs, numpy translation", keep),
                           ("outputs, CasADi map (buffer interface)", float("inf"))):
                ls.VECTORISE_MIN_SAMPLES = lim
                c0 = time.process_time()
                ls._outputs(model, grid, S)
                cpu[k].append(time.process_time() - c0)
    finally:
        ls.VECTORISE_MIN_SAMPLES = keep
    for ig in integs.values():        # one plain call for CasADi's counters and timers
        ig(x0=s0)
    st = integs["CVODES, full output grid"].stats()
    lines = [f"Where the time goes ({rate:g} Hz, {t_end:g} s, process CPU time, medians of "
             f"{repeats}, interleaved):", "", "| part | CPU | x real time |", "|---|---|---|"]
    for k, v in cpu.items():
        m = statistics.median(v)
        lines.append(f"| {k} | {m * 1e3:.1f} ms | {t_end / m:.0f} |")
    lines += ["", f"CVODES counters (full grid): {st['nsteps']} steps, {st['nfevals']} RHS "
              f"evaluations ({st['t_proc_daeF'] * 1e3:.1f} ms by CasADi's timer), "
              f"{st['n_call_jacF']} Jacobians ({st['t_proc_jacF'] * 1e3:.1f} ms), "
              f"{st['netfails']} error-test failures, {st['nncfails']} convergence "
              f"failures; one output time: "
              f"{integs['CVODES, one output time'].stats()['nsteps']} steps"]
    if cstats:
        lines.append("compiled model (full grid): " + ", ".join(
            f"{v} {k.replace('_', ' ')}" for k, v in cstats.items()))
    return "\n".join(lines)


def table(rows: list[dict]) -> str:
    head = ("| output | method | runs | integrator wall | x real time | whole simulate() call "
            "| x real time | x real time (CPU): integrator / call | metrics() | "
            "wall / CVODES wall | max corner diff vs CVODES | lift-off diff | "
            "last-contact diff | impacts |")
    lines = [head, "|" + "---|" * 14]
    for r in rows:
        lines.append(
            f"| {r['rate']:g} Hz | {r['method']} | {r['n']} | {r['wall'] * 1e3:.1f} ms | "
            f"{r['rtf']:.0f} | {r['call'] * 1e3:.1f} ms | {r['call_rtf']:.0f} | "
            f"{r['cpu_rtf']:.0f} / {r['call_cpu_rtf']:.0f} | "
            f"{r['metrics'] * 1e3:.1f} ms | "
            f"{r['speedup']:.1f} x | {r['dev_mm']:.4f} mm | {r['dlift_ms']:.1f} ms | "
            f"{r['dlast_ms']:.1f} ms | {r['impacts']} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--fast-only", action="store_true",
                    help="CVODES and IDAS only (skip the slow scipy cross-check)")
    ap.add_argument("--config", type=Path, default=ROOT / "examples" / "liftoff_offcentre.toml")
    ap.add_argument("--profile", action="store_true",
                    help="also print where the time of a 1 kHz call goes")
    ap.add_argument("--jit", action="store_true",
                    help="with --profile: also time CasADi's JIT-compiled RHS (slow build)")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()[0]
    rows = run(args.config, args.repeats, methods=FAST if args.fast_only else METHODS)
    base = baseline(args.config, args.repeats)
    prev = previous_outputs(args.config, args.repeats)
    print(table(rows))
    (mc, mcc, mw, mcw), (nc, ncc, nw, ncw) = prev["map"], prev["numpy"]
    print(f"\nOutputs through CasADi's map (the previous path) vs the numpy translation, "
          f"1 kHz, interleaved in this run: whole call {mc * 1e3:.1f} ms -> {nc * 1e3:.1f} ms "
          f"wall ({30.0 / mc:.0f} x -> {30.0 / nc:.0f} x real time), CPU {mcc * 1e3:.1f} -> "
          f"{ncc * 1e3:.1f} ms ({30.0 / mcc:.0f} x -> {30.0 / ncc:.0f} x); integrator "
          f"alone {mw * 1e3:.1f} / {nw * 1e3:.1f} ms wall, {mcw * 1e3:.1f} / "
          f"{ncw * 1e3:.1f} ms CPU")
    cv1k = next(r for r in rows if r["method"] == "cvodes" and r["rate"] == 1000.0)
    print(f"\nBaseline in the same run, 1 kHz, the pre-issue-13 path (DM integrator call, "
          f"output map rebuilt and converted per call): integrator {base['wall'] * 1e3:.1f} ms "
          f"({30.0 / base['wall']:.0f} x real time), whole {base['call'] * 1e3:.1f} ms "
          f"({30.0 / base['call']:.0f} x); now integrator {cv1k['wall'] * 1e3:.1f} ms, whole "
          f"{cv1k['call'] * 1e3:.1f} ms: the whole call is {base['call'] / cv1k['call']:.2f} x "
          f"faster, and costs {cv1k['call'] / cv1k['wall']:.2f} x the integrator (was "
          f"{base['call'] / base['wall']:.2f} x)")
    print(f"\nload average {load0:.2f} at the start, {os.getloadavg()[0]:.2f} at the end "
          f"({os.cpu_count()} cores); medians; scipy methods at most 3 runs")
    cv = [r for r in rows if r["method"] == "cvodes"]
    old = [r for r in rows if r["method"] == "cvodes-casadi"]
    radau = [r for r in rows if r["method"] == "scipy-radau"]
    print()
    for c, o in zip(cv, old):
        print(f"{c['rate']:g} Hz, same run: CasADi's CVODES -> the compiled model "
              f"({'compiled' if c['compiled'] else 'NOT compiled: no compiler?'}): "
              f"integrator {o['wall'] * 1e3:.1f} -> {c['wall'] * 1e3:.1f} ms wall "
              f"({o['wall'] / c['wall']:.2f} x), whole call {o['call'] * 1e3:.1f} -> "
              f"{c['call'] * 1e3:.1f} ms ({o['call'] / c['call']:.2f} x); CPU real-time "
              f"factors {o['cpu_rtf']:.0f} / {o['call_cpu_rtf']:.0f} -> "
              f"{c['cpu_rtf']:.0f} / {c['call_cpu_rtf']:.0f}")
    for c, r in zip(cv, radau or [{"speedup": float("nan")}] * len(cv)):
        print(f"{c['rate']:g} Hz: CVODES integrator {c['rtf']:.0f} x real time (target >= 600), "
              f"whole simulate() call {c['call_rtf']:.0f} x (target >= 300; outputs cost "
              f"{(c['call'] - c['wall']) / c['wall']:.0%} of the integration; CPU time: "
              f"{c['cpu_rtf']:.0f} x and {c['call_cpu_rtf']:.0f} x), first call "
              f"(model and integrator built, and compiled unless cached) {c['first']:.2f} s; "
              f"{r['speedup']:.0f} x faster than scipy Radau (target >= 10)")
    if args.profile:
        print()
        print(profile(args.config, args.repeats, jit=args.jit))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Auto-centring compared: no control, Figure 2 feedback, hoist interlock, model-based.

Controllers: none, feedback, interlock, model (held-hook plan, the default) and
model-pendulum (the same controller planning for a free hook pendulum).

1. The paper case (examples/liftoff_offcentre.toml, 30 s, 1 kHz): slide distance before
   lift-off, post-lift swing (max |x_payload - x_trolley| after lift-off and the max
   hoist-cable angle), impacts after lift-off, lift duration (hoist start at t = 0 to
   lift-off) and the trolley's peak speed and acceleration, per controller.
2. A sweep over offsets and hoist speeds (default 7 x 4, 30 s, 100 Hz) per controller:
   worst and median slide, worst swing, impacts, scenarios that slide more than 1 % of
   their offset, mean lift duration, and the trolley's peak speed/acceleration over all
   runs (they must stay within the limits).
3. Figures: the heat-map pair (slide and swing, without and with control), the
   controller comparison on the paper case (payload and trolley paths, hoist angle,
   trolley speed), and the uncontrolled hazard map.

4. Under real sensing (``--sensing``): every controller on the paper case and at a
   0.1 m/s hoist with ideal sensing and with the SENSING set (hoist-rope angle noise
   0.1 deg RMS up to 10 Hz, 0.1 s sensor delay, 0.3 s trolley drive lag), and the delay
   margin of the Figure 2 feedback: the single-pendulum formula
   (:func:`liftoff.control.feedback_delay_margin`), the linearised full model
   (eigenvalues of the closed loop's Jacobian at the hanging equilibrium, Pade delay,
   bisection) and simulations at delays around it (swing growth after lift-off).

    python benchmarks/autocentre.py [--workers 2] [--out docs/figures] [--quick]
    python benchmarks/autocentre.py --sensing-only      # item 4 only (about 2 min)
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from crane_core.io import atomic_savefig
from liftoff import load_scenario, simulate
from liftoff.plots import _plt
from liftoff.sweep import make_executor, sweep

ROOT = Path(__file__).resolve().parents[1]
MODES = ("none", "feedback", "interlock", "model", "model-pendulum")
CONTROL = {m: {"mode": m} for m in MODES[:4]}
CONTROL["model-pendulum"] = {"mode": "model", "ocp_model": "pendulum"}
"""Controllers compared; ``model-pendulum`` plans the move for a free hook pendulum."""


def paper_case(sc, t_end=30.0, rate=1000.0):
    rows, results = [], {}
    for mode in MODES:
        s = sc.with_(control=CONTROL[mode])
        t0 = time.perf_counter()
        res = simulate(s, t_end, output_rate_hz=rate)
        wall = time.perf_counter() - t0
        m = res.metrics()
        results[mode] = res
        rows.append({"mode": mode, "slide_mm": 1e3 * m["slide_distance_m"],
                     "swing_mm": 1e3 * m["swing_after_liftoff_m"],
                     "angle_deg": m["max_hoist_angle_after_liftoff_deg"],
                     "impacts": m["impacts_after_liftoff"]["total"],
                     "lift_s": m["liftoff_time_s"], "vmax": m["max_trolley_speed_m_s"],
                     "amax": m["max_trolley_acceleration_m_s2"], "wall_s": wall,
                     "ok": res.success})
    return rows, results


def paper_table(rows, sc) -> str:
    c = sc.control
    lines = [f"Paper case: offset {sc.offset:g} m, hoist {sc.hoist.speed:g} m/s, trolley limits "
             f"{c.max_velocity:g} m/s, {c.max_acceleration:g} m/s^2, drive lag {c.drive_lag:g} s, "
             f"gain {c.gain:g} 1/s",
             "| control | slide before lift-off | post-lift swing | max hoist angle after "
             "lift-off | impacts after lift-off | lift duration | peak trolley speed | peak "
             "trolley accel | wall |", "|" + "---|" * 9]
    for r in rows:
        lines.append(f"| {r['mode']} | {r['slide_mm']:.1f} mm | {r['swing_mm']:.1f} mm | "
                     f"{r['angle_deg']:.2f} deg | {r['impacts']} | {r['lift_s']:.2f} s | "
                     f"{r['vmax']:.3f} m/s | {r['amax']:.3f} m/s^2 | {r['wall_s']:.2f} s |")
    return "\n".join(lines)


def sweeps(sc, grid, executor, t_end, rate):
    out = {}
    for mode in MODES:
        res = sweep(sc.with_(control=CONTROL[mode]), grid, executor, t_end=t_end,
                    output_rate_hz=rate, progress=False)
        out[mode] = res
    return out


def sweep_table(res_by_mode, grid) -> str:
    n = len(next(iter(res_by_mode.values())))
    lines = [f"Sweep: offset {grid['offset'][0]:g}..{grid['offset'][-1]:g} m "
             f"({len(grid['offset'])}) x hoist speed "
             f"{', '.join(f'{v:g}' for v in grid['hoist_speed'])} m/s = {n} scenarios per "
             "controller",
             "| control | worst slide | median slide | slide > 1 % of offset | worst swing | "
             "median swing | impacts (total) | mean lift duration | no lift-off / failed | "
             "peak trolley speed | peak trolley accel | wall |", "|" + "---|" * 12]
    for mode, res in res_by_mode.items():
        ok = [r for r in res.rows if r["status"] == "ok"]
        slide = np.array([r["slide_distance_m"] for r in ok])
        swing = np.array([r["swing_after_liftoff_m"] for r in ok])
        haz = sum(r["slide_distance_m"] > 0.01 * abs(r["offset"]) and r["offset"] != 0
                  for r in ok)
        n_off = sum(r["offset"] != 0 for r in ok)
        imp = sum(r["impacts_after_liftoff"] for r in ok)
        lift = np.mean([r["liftoff_time_s"] for r in ok])
        bad = len(res.rows) - len(ok)
        vmax = max((r["max_trolley_speed_m_s"] or 0.0) for r in res.rows)
        amax = max((r["max_trolley_acceleration_m_s2"] or 0.0) for r in res.rows)
        lines.append(f"| {mode} | {1e3 * slide.max():.1f} mm | {1e3 * np.median(slide):.1f} mm"
                     f" | {haz} / {n_off} | {1e3 * swing.max():.0f} mm | "
                     f"{1e3 * np.median(swing):.1f} mm | {imp} | {lift:.2f} s | {bad} | "
                     f"{vmax:.3f} m/s | {amax:.3f} m/s^2 | {res.wall_time:.1f} s |")
    return "\n".join(lines)


def detail_table(res_by_mode, offsets=(0.2, 0.6, 1.2)) -> str:
    """Slide (mm) and lift duration (s) per controller, hoist speed and some offsets."""
    lines = ["Per case: slide before lift-off (mm) / lift duration (s)",
             "| hoist speed | control | " + " | ".join(f"offset {o:g} m" for o in offsets) + " |",
             "|" + "---|" * (2 + len(offsets))]
    speeds = sorted({r["hoist_speed"] for r in res_by_mode["none"].rows})
    for hs in speeds:
        for mode, res in res_by_mode.items():
            cells = []
            for o in offsets:
                r = next((r for r in res.rows if r["hoist_speed"] == hs
                          and abs(r["offset"] - o) < 1e-9), None)
                if r is None or r["status"] != "ok":
                    cells.append("-" if r is None else r["status"])
                else:
                    cells.append(f"{1e3 * r['slide_distance_m']:.1f} / {r['liftoff_time_s']:.2f}")
            lines.append(f"| {hs:g} m/s | {mode} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def fig_heatmap_pair(res_by_mode, path, controlled="model"):
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    for col, mode in enumerate(("none", controlled)):
        res = res_by_mode[mode]
        for row, (metric, label) in enumerate((("slide_distance_m", "slide before lift-off (mm)"),
                                              ("swing_after_liftoff_m", "post-lift swing (mm)"))):
            vmax = 1e3 * max(np.nanmax(res_by_mode["none"].column(metric)), 1e-6)
            res.heatmap(metric, "offset", "hoist_speed", ax=axes[row, col], scale=1e3,
                        label=f"{label}, control: {mode}", vmax=vmax)
            axes[row, col].set_xlabel("offset (m)")
            axes[row, col].set_ylabel("hoist speed (m/s)")
    fig.suptitle("Off-centred lift hazard map without and with auto-centring "
                 f"({controlled}); same colour scale per row", fontsize=11)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)


def fig_paper_case(results, path):
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    colours = {"none": "k", "feedback": "tab:blue", "interlock": "tab:orange",
               "model": "tab:green"}
    for mode, res in results.items():
        if mode not in colours:
            continue
        c = colours[mode]
        axes[0].plot(res.t, res["payload_x"], color=c, label=f"payload, {mode}")
        if mode != "none":
            axes[0].plot(res.t, res["trolley_x"], color=c, ls="--", lw=0.9)
        axes[1].plot(res.t, np.degrees(res["hoist_angle"]), color=c, label=mode)
        axes[2].plot(res.t, res["trolley_velocity"], color=c, label=mode)
        tl = res.liftoff_time()
        if tl is not None:
            for ax in axes:
                ax.axvline(tl, color=c, lw=0.6, ls=":")
    lim = results["feedback"].scenario.control.max_velocity
    axes[2].axhline(-lim, color="0.5", lw=0.8, ls="--")
    axes[2].axhline(lim, color="0.5", lw=0.8, ls="--")
    axes[0].set_ylabel("x (m): payload (solid), trolley (dashed)")
    axes[1].set_ylabel("hoist-cable angle (deg)")
    axes[2].set_ylabel("trolley speed (m/s)")
    axes[2].set_xlabel("time (s); dotted lines: lift-off")
    axes[0].legend(fontsize=8, loc="lower right")
    axes[1].legend(fontsize=8, loc="upper right")
    for ax in axes:
        ax.grid(alpha=0.3)
    sc = results["none"].scenario
    fig.suptitle(f"Paper case (offset {sc.offset:g} m, hoist {sc.hoist.speed:g} m/s): "
                 "no control vs auto-centring", fontsize=11)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)


SENSING = {"angle_noise": np.radians(0.1), "noise_bandwidth": 10.0, "sensor_delay": 0.1,
           "drive_lag": 0.3}
"""Realistic sensing: an inclinometer or camera angle with 0.1 deg RMS noise up to 10 Hz,
0.1 s processing delay, and a slower (0.3 s) trolley drive."""


def sensing_table(sc, t_end=30.0, rate=200.0) -> str:
    lines = ["Controllers under sensing: ideal vs noise 0.1 deg RMS (10 Hz) + delay 0.1 s + "
             "drive lag 0.3 s",
             "| case | control | sensing | slide before lift-off | swing after lift-off | "
             "impacts | lift duration | peak trolley speed | trolley travel |",
             "|" + "---|" * 9]
    for label, case in (("paper case", sc), ("hoist 0.1 m/s", sc.with_(hoist={"speed": 0.1}))):
        for mode in MODES[1:]:
            for sname, extra in (("ideal", {}), ("real", SENSING)):
                ctl = {**CONTROL[mode], **extra}
                m = simulate(case.with_(control=ctl), t_end, output_rate_hz=rate).metrics()
                lt = m["liftoff_time_s"]
                lines.append(
                    f"| {label} | {mode} | {sname} | {1e3 * m['slide_distance_m']:.1f} mm | "
                    + (f"{1e3 * m['swing_after_liftoff_m']:.1f} mm" if lt else "-")
                    + f" | {m['impacts_after_liftoff']['total']} | "
                    + (f"{lt:.2f} s" if lt else "no lift-off")
                    + f" | {m['max_trolley_speed_m_s']:.3f} m/s | {m['trolley_travel_m']:.3f} m |")
    return "\n".join(lines)


def linearised_margin(sc, t_eq=40.0):
    """Delay margin of the feedback loop from the full model linearised at the hanging
    equilibrium (end of a delay-free feedback run, contacts off): the smallest sensor
    delay at which an eigenvalue of the closed loop (Pade delay) crosses Re = 0."""
    from liftoff.model import build_model

    s_eq = simulate(sc.with_(control={"mode": "feedback"}), t_eq, 10.0).states[-1]

    def max_re(T):
        s = sc.with_(control={"mode": "feedback", "sensor_delay": T})
        x = np.concatenate([s_eq, [s_eq[3] * T**2 / 12.0, 0.0]]) if T > 0 else s_eq
        ev = np.linalg.eigvals(np.array(build_model(s).jac(t_eq, x)))
        ev = ev[np.abs(ev) > 1e-6]           # the trolley and hoist-clock integrators
        return ev[int(np.argmax(ev.real))]

    lo, hi = 0.0, 0.05
    while max_re(hi).real < 0 and hi < 2.0:
        lo, hi = hi, 2 * hi
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if max_re(mid).real < 0 else (lo, mid)
    return 0.5 * (lo + hi), abs(max_re(hi).imag)


def delay_margin_table(sc, t_end=40.0, rate=50.0) -> str:
    from liftoff.control import feedback_delay_margin
    from liftoff.dynamics import hanging_drop, hoist_schedule

    c = sc.control
    ell = hoist_schedule(sc)[1] + hanging_drop(sc) + sc.payload.height / 2
    est = feedback_delay_margin(c.gain, ell, c.drive_lag)
    lin, w_lin = linearised_margin(sc, t_end)
    lines = [f"Delay margin of the Figure 2 feedback (gain {c.gain:g} 1/s, drive lag "
             f"{c.drive_lag:g} s), paper case after lift-off:",
             f"* single pendulum to the load's centre (l = {ell:.2f} m, w0 = "
             f"{est['w0_rad_s']:.2f} rad/s): {est['margin_s']:.3f} s (crossover "
             f"{est['crossover_rad_s']:.2f} rad/s)",
             f"* full model linearised at the hanging equilibrium: {lin:.3f} s (the unstable "
             f"mode at {w_lin:.2f} rad/s)", "",
             "| sensor delay | / linearised margin | swing 2-8 s after lift-off | "
             "swing in the last 6 s | growth |", "|---|---|---|---|---|"]
    for f in (0.5, 0.8, 1.0, 1.25, 1.6):
        T = f * lin
        r = simulate(sc.with_(control={"mode": "feedback", "sensor_delay": T}), t_end, rate)
        tl = r.metrics()["liftoff_time_s"]
        e, t = r["payload_x"] - r["trolley_x"], r.t
        if tl is None:
            lines.append(f"| {T:.3f} s | {f:.2f} | no lift-off | - | unstable |")
            continue
        a1 = float(np.max(np.abs(e[(t > tl + 2) & (t < tl + 8)])))
        a2 = float(np.max(np.abs(e[t > t[-1] - 6])))
        lines.append(f"| {T:.3f} s | {f:.2f} | {1e3 * a1:.1f} mm | {1e3 * a2:.1f} mm | "
                     f"{a2 / a1:.2f} x |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=ROOT / "examples" / "liftoff_offcentre.toml")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    ap.add_argument("--quick", action="store_true", help="4 x 2 grid (a smoke test)")
    ap.add_argument("--t-end", type=float, default=30.0)
    ap.add_argument("--sensing-only", action="store_true",
                    help="only the controllers under sensor noise/delay and the delay margin")
    args = ap.parse_args(argv)
    sc = load_scenario(args.config)
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 shared cores)")
    if args.sensing_only:
        print(sensing_table(sc, args.t_end))
        print()
        print(delay_margin_table(sc))
        return 0
    rows, results = paper_case(sc, t_end=args.t_end)
    print(paper_table(rows, sc))
    print()
    if args.quick:
        grid = {"offset": [0.0, 0.4, 0.8, 1.2], "hoist_speed": [0.02, 0.1]}
    else:
        grid = {"offset": [float(v) for v in np.linspace(0.0, 1.2, 7)],
                "hoist_speed": [0.01, 0.02, 0.05, 0.1]}
    executor, close = make_executor(args.workers)
    try:
        res_by_mode = sweeps(sc, grid, executor, args.t_end, 100.0)
    finally:
        close()
    print(sweep_table(res_by_mode, grid))
    print()
    print(detail_table(res_by_mode))
    args.out.mkdir(parents=True, exist_ok=True)
    fig_heatmap_pair(res_by_mode, args.out / "autocentre_heatmaps.png")
    fig_paper_case(results, args.out / "autocentre_paper_case.png")
    res_by_mode["none"].plot(args.out / "hazard_map")
    for mode, res in res_by_mode.items():
        res.to_csv(args.out / "hazard_map" / f"sweep_{mode}.csv")
    print()
    print(sensing_table(sc, args.t_end))
    print()
    print(delay_margin_table(sc))
    print(f"\nwrote {args.out}/autocentre_heatmaps.png, autocentre_paper_case.png, "
          f"hazard_map/heatmap_slide.png, heatmap_swing.png, sweep_<control>.csv")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Hazard chart over the offset plane: offset magnitude and direction x hoist speed.

:func:`hazard_sweep` simulates every combination on serial, local processes or a Dask
scheduler (:func:`crane_core.parallel.executor`, as the 2-D sweeps) and returns a
:class:`HazardResult` (one row per lift: slide vector and distance, yaw, swing amplitude,
lift-off time, impacts; failed or invalid combinations are rows with their status);
``plot()`` draws one polar panel per hoist speed (angle = offset direction in the
ground plane, radius = offset magnitude) of the slide distance and of the swing.

    python -m liftoff.spatial.sweep examples/liftoff_diagonal.toml -o out/hazard3d \\
        --magnitude 0.2:1.2:6 --direction 0:90:4 --hoist-speed 0.02,0.05 [--workers 2]
        [--scheduler tcp://host:8786] [--control feedback] [--t-end 20]

The direction is measured from +x towards +z (``offset = m (cos d, sin d)``); the
payload keeps its orientation (``initial_yaw``), so by the box's symmetry 0-90 deg
covers every direction.
"""

from __future__ import annotations

import argparse
import io
import math
import sys
import time
import traceback
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from crane_core.config import ConfigError
from crane_core.io import atomic_savefig, atomic_write_text, write_transaction
from crane_core.parallel import executor as make_executor

from .params import Lift3DScenario, load_scenario3d
from .simulate import simulate3d

__all__ = ["hazard_sweep", "HazardResult", "COLUMNS"]

COLUMNS = ("magnitude_m", "direction_deg", "hoist_speed_m_s", "control", "status",
           "liftoff_time_s", "slide_x_m", "slide_z_m", "slide_distance_m", "slide_fraction",
           "yaw_at_liftoff_deg", "swing_amplitude_m", "impacts_after_liftoff",
           "max_trolley_speed_m_s", "wall_time_s", "error")


def _run_one(args):
    base, mag, ddeg, speed, control, t_end, rate = args
    row = {"magnitude_m": mag, "direction_deg": ddeg, "hoist_speed_m_s": speed,
           "control": control or base.control.mode}
    try:
        d = math.radians(ddeg)
        sc = replace(base, offset=(mag * math.cos(d), mag * math.sin(d)),
                     hoist=replace(base.hoist, speed=speed))
        if control:
            sc = replace(sc, control=replace(sc.control, mode=control))
        sc = replace(sc)                                  # re-validate the combination
    except (ConfigError, ValueError) as exc:
        return {**row, "status": "invalid", "error": str(exc)}
    t0 = time.perf_counter()
    try:
        res = simulate3d(sc, t_end, output_rate_hz=rate)
    except Exception as exc:  # noqa: BLE001 - reported in the row
        return {**row, "status": "error", "error": f"{type(exc).__name__}: {exc}",
                "wall_time_s": time.perf_counter() - t0}
    if not res.success:
        return {**row, "status": "failed", "error": res.message,
                "wall_time_s": time.perf_counter() - t0}
    m = res.metrics()
    dx, dz = m["slide_vector_m"]
    return {**row, "status": "ok" if m["liftoff_time_s"] is not None else "no_liftoff",
            "liftoff_time_s": m["liftoff_time_s"], "slide_x_m": dx, "slide_z_m": dz,
            "slide_distance_m": m["slide_distance_m"],
            "slide_fraction": m["slide_distance_m"] / mag if mag > 0 else 0.0,
            "yaw_at_liftoff_deg": m["yaw_at_liftoff_deg"],
            "swing_amplitude_m": m["swing_amplitude_m"],
            "impacts_after_liftoff": m["impacts_after_liftoff"]["total"],
            "max_trolley_speed_m_s": m["max_trolley_speed_m_s"],
            "wall_time_s": time.perf_counter() - t0, "error": ""}


@dataclass
class HazardResult:
    """Rows of a hazard sweep (dicts with :data:`COLUMNS`) and the grid axes."""

    rows: list
    magnitudes: tuple
    directions: tuple
    speeds: tuple
    wall_time: float

    def csv_text(self) -> str:
        buf = io.StringIO()
        buf.write(",".join(COLUMNS) + "\n")
        for r in self.rows:
            cells = []
            for k in COLUMNS:
                v = r.get(k)
                if v is None or (isinstance(v, float) and not math.isfinite(v)):
                    cells.append("")
                elif isinstance(v, float):
                    cells.append(f"{v:.6g}")
                else:
                    cells.append(str(v).replace(",", ";").replace("\n", " "))
            buf.write(",".join(cells) + "\n")
        return buf.getvalue()

    def to_csv(self, path) -> Path:
        atomic_write_text(Path(path), self.csv_text())
        return Path(path)

    def grid(self, key: str, speed: float) -> np.ndarray:
        """Values of ``key`` on the (magnitude, direction) grid at one hoist speed."""
        G = np.full((len(self.magnitudes), len(self.directions)), np.nan)
        for r in self.rows:
            if r["hoist_speed_m_s"] == speed and r.get(key) is not None:
                G[self.magnitudes.index(r["magnitude_m"]),
                  self.directions.index(r["direction_deg"])] = r[key]
        return G

    def plot(self, out_dir) -> dict:
        from ..plots import _plt

        plt = _plt()

        out = {}
        mags, dirs = np.array(self.magnitudes), np.radians(self.directions)
        for key, label in (("slide_distance_m", "slide before lift-off (m)"),
                           ("swing_amplitude_m", "swing amplitude after lift-off (m)")):
            n = len(self.speeds)
            fig, axs = plt.subplots(1, n, figsize=(4.2 * n, 4.2),
                                    subplot_kw={"projection": "polar"}, squeeze=False)
            vmax = np.nanmax([np.nanmax(self.grid(key, v)) for v in self.speeds] + [1e-9])
            for ax, v in zip(axs[0], self.speeds):
                Z = self.grid(key, v)
                th = _edges(dirs)
                rr = _edges(mags)
                pc = ax.pcolormesh(th, rr, Z, vmin=0.0, vmax=vmax, cmap="magma_r",
                                   shading="flat")
                ax.set_thetamin(math.degrees(th[0]))
                ax.set_thetamax(math.degrees(th[-1]))
                ax.set_title(f"hoist {v:g} m/s", fontsize=9)
                ax.set_xlabel("offset magnitude (m); direction from +x to +z", fontsize=7,
                              labelpad=18)
            fig.colorbar(pc, ax=axs[0].tolist(), shrink=0.8, label=label)
            fig.suptitle(f"3-D hazard chart: {label}", fontsize=10)
            p = Path(out_dir) / f"hazard3d_{key.split('_')[0]}.png"
            atomic_savefig(fig, p, dpi=100)
            plt.close(fig)
            out[key] = p
        return out


def _edges(c):
    c = np.asarray(c, float)
    if c.size == 1:
        return np.array([c[0] - 0.05, c[0] + 0.05])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def hazard_sweep(base: Lift3DScenario, magnitudes, directions_deg, hoist_speeds, *,
                 workers: int | None = 1, scheduler: str | None = None, control=None,
                 t_end: float | None = None, output_rate_hz: float = 100.0) -> HazardResult:
    """Simulate the offset plane (magnitude x direction) x hoist speed; see the module."""
    mags, dirs, speeds = (tuple(float(v) for v in a) for a in (magnitudes, directions_deg,
                                                                hoist_speeds))
    for key, a in (("magnitude", mags), ("direction", dirs), ("hoist_speed", speeds)):
        if not a:
            raise ConfigError(f"--{key.replace('_', '-')}", a, "needs at least one value")
    jobs = [(base, m, d, v, control, t_end, output_rate_hz)
            for v in speeds for m in mags for d in dirs]
    t0 = time.perf_counter()
    with make_executor(workers, scheduler) as ex:
        rows = list(map(_run_one, jobs)) if ex is None else list(ex.map(_run_one, jobs))
    return HazardResult(rows, mags, dirs, speeds, time.perf_counter() - t0)


def _axis(text: str, key: str) -> list[float]:
    try:
        if ":" in text:
            a, b, n = text.split(":")
            return list(np.linspace(float(a), float(b), int(n)))
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError(key, text, "must be START:STOP:N or V1,V2,...") from None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m liftoff.spatial.sweep",
                                 description="3-D hazard chart over the offset plane")
    ap.add_argument("config", type=Path)
    ap.add_argument("-o", "--output", type=Path, required=True)
    ap.add_argument("--magnitude", default="0.2:1.2:6")
    ap.add_argument("--direction", default="0:90:4", help="deg, from +x towards +z")
    ap.add_argument("--hoist-speed", default="0.02,0.05")
    ap.add_argument("--control", choices=("none", "feedback", "interlock", "model"))
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--output-rate", type=float, default=100.0)
    args = ap.parse_args(argv)
    try:
        base = load_scenario3d(args.config)
        res = hazard_sweep(base, _axis(args.magnitude, "--magnitude"),
                           _axis(args.direction, "--direction"),
                           _axis(args.hoist_speed, "--hoist-speed"), workers=args.workers,
                           scheduler=args.scheduler, control=args.control, t_end=args.t_end,
                           output_rate_hz=args.output_rate)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2

    def render(staging):
        res.to_csv(staging / "hazard3d.csv")
        res.plot(staging)

    write_transaction(args.output, render)
    ok = sum(r["status"] == "ok" for r in res.rows)
    print(f"{len(res.rows)} lifts in {res.wall_time:.1f} s, {ok} lifted off; wrote "
          f"{args.output}/hazard3d.csv, hazard3d_slide.png, hazard3d_swing.png")
    return 0


if __name__ == "__main__":  # pragma: no cover
    try:
        sys.exit(main())
    except Exception:  # noqa: BLE001
        traceback.print_exc()
        sys.exit(1)

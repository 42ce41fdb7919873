"""``laydown-opt envelope CONFIG -o DIR``: allowable-configuration maps of a lay-down task.

Writes ``DIR/envelope.csv`` (columns :data:`laydown_opt.model.envelope.ENVELOPE_COLUMNS`) and the
four figures of :data:`laydown_opt.figures.envelope.FIGURE_NAMES`.  Everything is computed
and rendered
in memory first; only then are the files written, each atomically.  Should a write still
fail, the files this run created are removed again, so a failed run leaves nothing behind.
"""

from __future__ import annotations

import argparse
import io as _io
import logging
import math
import sys
import time
from pathlib import Path

from crane_core.io import atomic_write_bytes, write_transaction
from laydown_opt.config import ConfigError, load_task
from laydown_opt.model.envelope import envelope_table

log = logging.getLogger(__name__)

HELP = "static and dynamic allowable-configuration envelope (paper Figures 15, 17, 18)"


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "envelope", help=HELP,
        description=(
            "Compute the allowable (phi, theta) configurations of a lay-down task: the static "
            "closed forms theta_c, theta_mu1, theta_mu2 (eqs. 19-22), the static interval and "
            "the dynamic interval that stays allowable for every trolley and hoist velocity "
            "and acceleration inside the task's limits. Raw physics, no safety margins. "
            "Writes DIR/envelope.csv (one row per STEP deg of phi from phi_start_deg to "
            "phi_end_deg; empty cell where theta_mu1 or the dynamic interval does not exist; "
            "theta_min -90 where unbounded) and four PNG figures."),
    )
    p.add_argument("config", metavar="CONFIG", type=Path,
                   help="lay-down task TOML file (see examples/ingot.toml)")
    p.add_argument("-o", "--output", metavar="DIR", type=Path, required=True,
                   help="output directory; created if missing; existing files of the same "
                        "names are replaced")
    p.add_argument("--step-deg", type=float, default=0.5,
                   help="phi spacing of the CSV rows, deg (default 0.5, the issue-2 contract)")
    p.add_argument("--phi-deg", type=float, default=10.0,
                   help="payload angle of Figures 15a and 15b, deg, in (0, 90] (default 10)")
    p.add_argument("--no-figures", action="store_true",
                   help="write envelope.csv only, no figures")
    p.add_argument("-q", "--quiet", action="store_true", help="do not print the summary")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="log warnings and progress of the computation")
    p.set_defaults(func=run)
    return p


def _render(fig) -> bytes:
    from laydown_opt.figures.envelope import DPI

    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def build_outputs(task, step_deg: float = 0.5, phi_fig: float = math.radians(10.0),
                  figures: bool = True):
    """Compute the table and render the figures; returns ``(table, {file name: bytes})``.

    Nothing is written here; :func:`write_outputs` writes the result.
    """
    t0 = time.perf_counter()
    table = envelope_table(task, step_deg=step_deg)
    log.info("envelope table: %d rows in %.2f s", len(table.phi), time.perf_counter() - t0)
    files = {"envelope.csv": table.csv_text().encode("utf-8")}
    if figures:
        from laydown_opt.figures import envelope as plots

        names = plots.FIGURE_NAMES
        files[names["15a"]] = _render(plots.plot_forces(task.payload, phi_fig))
        files[names["15b"]] = _render(plots.plot_slip_ratio(task.payload, phi_fig))
        files[names["17"]] = _render(plots.plot_envelope(table))
        files[names["18"]] = _render(plots.plot_surface(table))
        log.info("figures rendered after %.2f s", time.perf_counter() - t0)
    return table, files


def write_outputs(out_dir: Path, files: dict[str, bytes]) -> list[Path]:
    """Write every file, all together or none (:func:`crane_core.io.write_transaction`)."""
    def render(staging: Path) -> None:
        for name, data in files.items():
            atomic_write_bytes(staging / name, data)

    write_transaction(out_dir, render)
    return [Path(out_dir) / n for n in files]


def run(args) -> int:
    if not (math.isfinite(args.step_deg) and args.step_deg > 0):
        print(f"laydown-opt envelope: error: --step-deg = {args.step_deg!r} must be > 0",
              file=sys.stderr)
        return 2
    if not (math.isfinite(args.phi_deg) and 0.0 < args.phi_deg <= 90.0):
        print(f"laydown-opt envelope: error: --phi-deg = {args.phi_deg!r} must lie in (0, 90]",
              file=sys.stderr)
        return 2
    try:
        task = load_task(args.config)
        from crane_core.budget import require

        rows = abs(task.laydown.phi_end - task.laydown.phi_start) / math.radians(args.step_deg)
        require("--step-deg", args.step_deg, items=rows + 1, what="envelope rows",
                bytes_per_item=25000.0, seconds_per_item=2e-3)  # 241-point scan per row
        table, files = build_outputs(task, args.step_deg, math.radians(args.phi_deg),
                                     figures=not args.no_figures)
        paths = write_outputs(args.output, files)
    except (ConfigError, OSError, ValueError) as exc:
        print(f"laydown-opt envelope: error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(f"{task.name}: m = {task.payload.mass:g} kg, L = {task.payload.length:g} m, "
              f"H = {task.crane.trolley_height:g} m, mu_static = {task.payload.mu_static:g}, "
              f"{len(table.phi)} rows")
        print(table.summary())
        for p in paths:
            print(f"wrote {p}")
    return 0

"""``laydown-opt batch CONFIG_DIR -o DIR``: plan, verify and export a catalogue of payloads."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser(
        "batch", help="plan, verify and export every payload file of a directory",
        description=(
            "Run 'laydown-opt plan' on every *.toml file of CONFIG_DIR, each into DIR/<name>/, "
            "and write DIR/summary.csv (duration, lower bound, active constraints, worst "
            "margin and status per payload). A failing payload is a row with its error; "
            "the exit code is 1 if any payload failed."),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("config_dir", type=Path, help="directory of lay-down task files (TOML)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="DIR",
                   help="output directory")
    p.add_argument("--workers", type=int, default=1, metavar="N",
                   help="local worker processes (1 = serial, in-process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help='address of a running Dask scheduler (needs pip install '
                        '"laydown-opt[dask]")')
    p.add_argument("--intervals", type=int, default=60, metavar="N",
                   help="collocation intervals per plan")
    p.add_argument("--control-rate", type=float, default=None, metavar="HZ",
                   help="drive command rate (default: each file's [output] control_rate_hz)")
    p.add_argument("--figures", action="store_true", help="also write each plan's figures")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress")
    p.set_defaults(func=run)


def run(args) -> int:
    from crane_core.parallel import executor
    from laydown_opt.batch import batch_plan
    from laydown_opt.config import ConfigError
    from laydown_opt.planner.options import SolverOptions

    SolverOptions(n_intervals=args.intervals)       # bad options: exit 2 before any work
    if not args.config_dir.is_dir():
        raise ConfigError("CONFIG_DIR", str(args.config_dir), "must be an existing directory")
    with executor(args.workers, args.scheduler) as ex:
        res = batch_plan(args.config_dir, args.output, executor=ex,
                         n_intervals=args.intervals, figures=args.figures,
                         control_rate_hz=args.control_rate,
                         progress=sys.stderr.isatty() and not args.quiet)
    if not args.quiet:
        print(res.table())
        print(f"{len(res.rows) - res.n_failed} of {len(res.rows)} payloads verified; "
              f"summary in {args.output / 'summary.csv'}")
    return 1 if res.n_failed else 0

"""Command-line interface ``laydown-opt``: a thin layer over the Python API.

Each sub-command lives in :mod:`laydown_opt.cli` as a module with
``add_parser(subparsers)`` and ``run(args) -> int``; this module only dispatches.
Errors in the input become a one-line message on stderr and exit code 2;
an infeasible or unverified plan exits with 1; an interrupt (Ctrl-C) with 130.
"""

from __future__ import annotations

import crane_core  # first: a signal during the imports below is exit 130/143, one line

if __import__("sys").argv[0].replace("\\", "/").endswith(("laydown-opt", "laydown-opt.exe",
                                                          "laydown_opt/__main__.py")):
    # only when run as the `laydown-opt` command: importing the CLI module (tests,
    # notebooks) must not replace the caller's signal handlers
    crane_core.exit_on_early_signals("laydown-opt")

import argparse  # noqa: E402
import importlib  # noqa: E402
import sys  # noqa: E402

from crane_core import __version__  # noqa: E402
from crane_core.cli import (add_wait_option, configure_logging, finish, run_command,  # noqa: E402
                            start)

COMMANDS = ["envelope", "plan", "batch", "check"]

FLAGS = {"solver.n_intervals": "--intervals", "solver.objective": "--objective",
         "workers": "--workers", "solver.max_wall_time": "--max-wall-time",
         "solver.smooth_weight_user": "--smooth-weight"}
"""API key -> the flag that sets it: the API validates, the CLI reports under the flag."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="laydown-opt",
        description="Plan, verify and export time-optimal crane lay-down motions.")
    parser.add_argument("--version", action="version", version=f"laydown-opt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"laydown_opt.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"laydown_opt.cli.{name}":
                raise
            continue
        mod.add_parser(sub)
        add_wait_option(sub.choices[name])  # every command may write -o DIR: it is locked
    return parser


def main(argv: list[str] | None = None) -> int:
    args = start("laydown-opt", lambda: build_parser().parse_args(argv))
    if isinstance(args, int):  # interrupted while importing the commands
        return args
    configure_logging(getattr(args, "verbose", False))
    return finish(run_command("laydown-opt", args.command, lambda: args.func(args),
                              flags=FLAGS, output=getattr(args, "output", None),
                              wait=args.wait))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

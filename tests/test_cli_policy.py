"""One exit-code policy for every command of both CLIs (crane_core.cli): 0 ok, 1 refused
or failed, 2 bad input with one line on stderr, 130 Ctrl-C, 143 SIGTERM; old flag
spellings still work but are hidden from --help."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import textwrap

import pytest

from crane_core.cli import (EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_TERMINATED,
                            RefusedError, Terminated, run_command)
from crane_core.config import ConfigError
from laydown_opt import cli as lcli
from liftoff import cli as fcli

LAYDOWN = ["plan", "envelope", "check", "batch"]
LIFTOFF = ["simulate", "sweep"]


def _argv(prog, cmd, cfg, tmp):
    out = str(tmp / "out")
    if prog == "laydown-opt":
        return {"plan": ["plan", cfg, "-o", out], "envelope": ["envelope", cfg, "-o", out],
                "check": ["check", cfg, str(tmp / "p.csv")],
                "batch": ["batch", str(tmp), "-o", out]}[cmd]
    return {"simulate": ["simulate", cfg, "-o", out],
            "sweep": ["sweep", cfg, "--grid", "offset=0,0.1", "-o", out]}[cmd]


def _patch_run(monkeypatch, prog, cmd, func):
    if prog == "laydown-opt":
        import importlib

        monkeypatch.setattr(importlib.import_module(f"laydown_opt.cli.{cmd}"), "run", func)
    else:
        add, _ = fcli.COMMANDS[cmd]
        monkeypatch.setitem(fcli.COMMANDS, cmd, (add, func))


CASES = [("laydown-opt", c) for c in LAYDOWN] + [("liftoff", c) for c in LIFTOFF]


@pytest.mark.parametrize("prog, cmd", CASES)
@pytest.mark.parametrize("exc, code", [
    (KeyboardInterrupt(), EXIT_INTERRUPTED), (Terminated(), EXIT_TERMINATED),
    (ConfigError("limits.hoist.max_jerk", -1, "must be > 0 (m/s^3)"), EXIT_BAD_INPUT),
    (FileNotFoundError(2, "No such file or directory", "x.toml"), EXIT_BAD_INPUT),
    (RefusedError("verification failed: slip margin -0.1 m g"), EXIT_FAILED)])
def test_every_command_maps_outcomes_to_the_same_exit_codes(prog, cmd, exc, code, tmp_path,
                                                            monkeypatch, capsys):
    def run(args):
        raise exc

    _patch_run(monkeypatch, prog, cmd, run)
    main = lcli.main if prog == "laydown-opt" else fcli.main
    assert main(_argv(prog, cmd, "examples/ingot.toml", tmp_path)) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{prog} {cmd}:")   # one line, no traceback


@pytest.mark.parametrize("prog, cmd", CASES)
def test_a_missing_config_file_is_bad_input_everywhere(prog, cmd, tmp_path, capsys):
    main = lcli.main if prog == "laydown-opt" else fcli.main
    argv = _argv(prog, cmd, str(tmp_path / "missing.toml"), tmp_path)
    if cmd == "batch":
        argv = ["batch", str(tmp_path / "missing_dir"), "-o", str(tmp_path / "out")]
    assert main(argv) == EXIT_BAD_INPUT
    assert "Traceback" not in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_key_is_reported_under_the_flag_that_set_it(capsys):
    def bad():
        raise ConfigError("solver.n_intervals", 3, "must lie in [4, 2000]")

    rc = run_command("laydown-opt", "plan", bad, flags={"solver.n_intervals": "--intervals"})
    assert rc == EXIT_BAD_INPUT
    assert capsys.readouterr().err.strip() == ("laydown-opt plan: error: --intervals = 3 is "
                                               "invalid: must lie in [4, 2000] "
                                               "[solver.n_intervals]")


def test_a_huge_value_gives_a_short_message():
    msg = str(ConfigError("payload.note", "x" * 50_000_000, "unknown key"))
    assert len(msg) < 200 and "50000002 chars" in msg


def test_sigterm_in_a_real_process_exits_143():
    code = textwrap.dedent("""
        import os, signal, sys
        from crane_core.cli import run_command
        def work():
            os.kill(os.getpid(), signal.SIGTERM)
            return 0
        sys.exit(run_command("laydown-opt", "plan", work))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == EXIT_TERMINATED, out.stderr
    assert out.stderr.strip() == "laydown-opt plan: terminated"
    assert signal.getsignal(signal.SIGTERM) is not None


@pytest.mark.parametrize("old, new", [("--out", "-o/--output"), ("--rate", "--output-rate")])
def test_old_liftoff_flag_spellings_work_but_are_hidden(old, new, capsys):
    parser = fcli.build_parser()
    sub = parser._subparsers._group_actions[0].choices["simulate"]
    assert not re.search(re.escape(old) + r"(?![-\w])", sub.format_help())
    args = parser.parse_args(["simulate", "examples/liftoff_offcentre.toml", old,
                              "10" if old == "--rate" else "/tmp/x"] +
                             ([] if old == "--out" else ["-o", "/tmp/x"]))
    assert (args.rate == 10.0) if old == "--rate" else (str(args.out) == "/tmp/x")


def test_importing_the_clis_keeps_the_callers_signal_handlers():
    # a library import must not take over SIGINT/SIGTERM: a test runner or a notebook
    # importing the CLI modules keeps its own handlers (the early exit-on-signal handler is
    # for the console commands only)
    code = textwrap.dedent("""
        import signal
        mine = lambda s, f: None
        signal.signal(signal.SIGINT, mine)
        signal.signal(signal.SIGTERM, mine)
        import laydown_opt.cli, liftoff.cli
        assert signal.getsignal(signal.SIGINT) is mine
        assert signal.getsignal(signal.SIGTERM) is mine
        print("kept")
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "kept", r.stderr


def test_a_signal_after_the_command_returned_ends_without_a_traceback():
    # run_command restores the early handler after its clean-up; a signal that arrives
    # while the interpreter exits (atexit) must end the process with 130 at once, not print
    # an "Exception ignored in atexit callback" traceback
    code = textwrap.dedent("""
        import atexit, os, signal, sys
        sys.argv[0] = "laydown-opt"
        import laydown_opt.cli
        from crane_core.cli import run_command, start
        start("laydown-opt", lambda: None)
        rc = run_command("laydown-opt", "plan", lambda: 0)
        atexit.register(lambda: os.kill(os.getpid(), signal.SIGINT))
        sys.exit(rc)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 130, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_mangled_by_a_c_extensions_import_is_still_that_signal(sig, code):
    # the handler's exception raised inside a C extension's module init can come out as
    # another error (seen: numpy's BLAS shim, "TypeError: expected a message argument"):
    # start-up still ends with the signal's exit code and one line; with no signal the
    # same error is a bug and propagates
    prog = textwrap.dedent(f"""
        import os, signal, sys, time
        from crane_core.cli import start

        def build(send):
            try:
                if send:
                    os.kill(os.getpid(), {int(sig)})
                    time.sleep(5)
            except BaseException:
                raise TypeError("expected a message argument") from None
            raise TypeError("a plain bug")

        try:
            start("laydown-opt", lambda: build(False))
        except TypeError as exc:
            print("propagated:", exc)
        sys.exit(start("laydown-opt", lambda: build(True)))
    """)
    r = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "propagated: a plain bug" in r.stdout
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert "before starting; nothing written" in r.stderr


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_command_ended_by_a_signal_exits_without_interpreter_teardown(sig, code):
    # after run_command has unwound a command that a real signal ended, finish() ends the
    # process at once with the signal's code: interpreter teardown after an interrupt
    # aborted once in the random-moment signal test (exit -6 after "terminated"); the
    # atexit marker shows whether teardown ran. Negative control: a normal exit runs it.
    code_txt = textwrap.dedent(f"""
        import atexit, os, signal, sys, time
        from crane_core.cli import finish, run_command, start
        start("laydown-opt", lambda: None)
        def command():
            if {int(sig)}:
                os.kill(os.getpid(), {int(sig)})
            time.sleep(2)
            return 0
        rc = run_command("laydown-opt", "plan", command)
        atexit.register(lambda: print("teardown ran", flush=True))
        sys.exit(finish(rc))
    """)
    r = subprocess.run([sys.executable, "-c", code_txt], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "teardown ran" not in r.stdout
    word = "interrupted" if sig == signal.SIGINT else "terminated"
    assert r.stderr.strip() == f"laydown-opt plan: {word}", r.stderr
    ok = subprocess.run([sys.executable, "-c", code_txt.replace(f"if {int(sig)}:", "if 0:")],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0 and "teardown ran" in ok.stdout, ok.stderr


@pytest.mark.parametrize("sig, code, what", [(signal.SIGINT, 130, "interrupted"),
                                             (signal.SIGTERM, 143, "terminated")])
def test_a_signal_after_the_command_ran_ends_with_its_code_and_the_committed_line(
        sig, code, what):
    """Once a command has run (run_command restored the early handler), a late signal ends
    the process at once with 130/143 and the line an interrupted command prints, with what
    it committed (crane_core.exit_on_early_signals)."""
    script = (
        "import os, signal, time, crane_core\n"
        "crane_core.exit_on_early_signals('prog')\n"
        "crane_core._PHASE['started'] = True\n"
        "crane_core._PHASE['outcome'] = lambda: ' after its output was committed complete (x)'\n"
        f"os.kill(os.getpid(), {int(sig)})\n"
        "time.sleep(30)\n")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == code, r.stderr
    assert r.stderr.strip() == f"prog: {what} after its output was committed complete (x)"

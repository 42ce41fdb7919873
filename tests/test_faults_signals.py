"""Fault suite (issue 16, items 2, 5 and 6 of the defects): signals anywhere, locked and
all-or-nothing outputs.

Real runs of ``laydown-opt plan`` (the fast settings of the issue) and ``liftoff simulate``
in subprocesses, interrupted at seeded random moments over the whole run (including inside
the Ipopt solve), by SIGINT, SIGTERM, a double Ctrl-C or SIGKILL.  After each: the exit
code is 130 / 143 (or death by the signal before the command started, or 0 when the run
had finished), the output directory holds the earlier run intact or the complete new one
(the latter only when the command says it was committed), never a mix, and nothing is left
beside it (no staging directory, lock or journal).  After a SIGKILL the next run repairs
what was left.  Two concurrent writers of one directory: the second is refused (exit 2)
or waits (``--wait``).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
INGOT = ROOT / "examples" / "ingot.toml"
BOX = ROOT / "examples" / "wooden_box.toml"
LIFT = ROOT / "examples" / "liftoff_offcentre.toml"
FAST = ["--intervals", "20", "--monte-carlo", "0", "--no-execution-check", "--no-figures", "-q"]
OLD = {"motor_profile.csv": b"old profile\n", "plan.csv": b"old plan\n",
       "report.md": b"old report\n", "plan_envelope.png": b"old figure\n",
       "notes.txt": b"the user's file\n"}
LIFT_OLD = {"liftoff.csv": b"old csv\n", "metrics.json": b"{}\n", "notes.txt": b"mine\n"}
CODES = {signal.SIGINT: (130, -signal.SIGINT), signal.SIGTERM: (143, -signal.SIGTERM)}


def _plan_cmd(out, cfg=INGOT, extra=()):
    return [sys.executable, "-m", "laydown_opt", "plan", str(cfg), "-o", str(out), *FAST,
            *extra]


def _lift_cmd(out):
    return [sys.executable, "-m", "liftoff.cli", "simulate", str(LIFT), "-o", str(out),
            "--t-end", "1", "--output-rate", "100", "--no-animation"]


def _seed(out: Path, files=OLD) -> None:
    out.mkdir(parents=True)
    for k, v in files.items():
        (out / k).write_bytes(v)


def _snapshot(out: Path) -> dict:
    return {p.name: p.read_bytes() for p in out.iterdir()} if out.is_dir() else {}


def _plan_state(out: Path) -> str:
    """"old" (the earlier run intact), "new" (a complete new run) or "mixed"."""
    snap = _snapshot(out)
    if snap == OLD:
        return "old"
    new = ({"motor_profile.csv", "plan.csv", "report.md", "report.html",
            "notes.txt"} == set(snap)
           and snap["motor_profile.csv"].startswith(b"# format")
           and b"content_sha256" in snap["motor_profile.csv"]
           and snap["report.md"].startswith(b"**RELEASED")
           and snap["plan.csv"] != OLD["plan.csv"] and snap["notes.txt"] == OLD["notes.txt"])
    return "new" if new else f"mixed: {sorted(snap)}"


def _lift_state(out: Path) -> str:
    snap = _snapshot(out)
    if snap == LIFT_OLD:
        return "old"
    names = {"liftoff.csv", "metrics.json", "notes.txt", "fig8_corner_x.png",
             "fig9_corner_y.png", "fig10_contacts.png"}
    ok = set(snap) == names and snap["liftoff.csv"].startswith(b"t_s,")
    return "new" if ok else f"mixed: {sorted(snap)}"


def _leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


def _signal_run(cmd, delay: float, sig, double: bool = False):
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    time.sleep(delay)
    if p.poll() is None:
        p.send_signal(sig)
        if double:
            time.sleep(0.03)
            if p.poll() is None:
                p.send_signal(sig)
    out, err = p.communicate(timeout=120)
    return p.returncode, err.decode(errors="replace")


def _check_outcome(rc, err, sig, state, leftovers):
    assert not leftovers, leftovers
    if rc < 0:
        # the default action of the signal ended the process: either while the interpreter
        # was still importing, before any handler of ours existed (nothing written), or
        # after the command had returned (its output complete): never a mix
        assert rc == -sig and state in ("old", "new"), (rc, state, err)
        assert "run_command" not in err, err
        return
    if "Fatal Python error: init_import_site" in err:
        # the signal reached the interpreter while it was still importing its site module
        # (the .pth files of the environment), before any code of the package ran: Python
        # itself reports a fatal start-up error and exits; nothing may have been written
        assert state == "old" and "run_command" not in err, (rc, state, err)
        return
    assert "Traceback" not in err, err
    assert not state.startswith("mixed"), (state, err)
    if rc == 0:                                     # the run had finished before the signal
        assert state == "new", (state, err)
        return
    assert rc in CODES[sig], (rc, err)
    if state == "new":                              # only when committed before the signal
        assert "after its output was committed complete" in err, err
    if rc in (130, 143):
        lines = err.strip().splitlines()
        said = [ln for ln in lines if ln.endswith((": interrupted", ": terminated"))
                or "after its output was committed complete" in ln
                or ln.endswith("before starting; nothing written")]
        assert said, err
        if said[0].endswith("before starting; nothing written"):
            assert state == "old", (state, err)


def _timed_runs(tmp: Path, cmd_of, state_of, seed_files, n: int, seed: int, double=False):
    # the duration of an undisturbed run sets the range of the timings
    probe = tmp / "probe" / "out"
    t0 = time.perf_counter()
    r = subprocess.run(cmd_of(probe), capture_output=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    t_run = time.perf_counter() - t0
    rng = random.Random(seed)
    jobs = [(i, rng.uniform(0.05, 1.1 * t_run), rng.choice([signal.SIGINT, signal.SIGTERM]))
            for i in range(n)]

    def one(job):
        i, delay, sig = job
        out = tmp / f"r{i}" / "out"
        _seed(out, seed_files)
        rc, err = _signal_run(cmd_of(out), delay, sig, double)
        return delay, sig, rc, err, state_of(out), _leftovers(out.parent)

    with ThreadPoolExecutor(2) as pool:             # two at a time: the machine has 2 cores
        results = list(pool.map(one, jobs))
    for delay, sig, rc, err, state, left in results:
        try:
            _check_outcome(rc, err, sig, state, left)
        except AssertionError as exc:
            raise AssertionError(f"signal {sig!r} at {delay:.2f} s: {exc}") from None
    return results, t_run


@pytest.mark.slow
def test_plan_interrupted_at_20_random_moments(tmp_path):
    results, t_run = _timed_runs(tmp_path, _plan_cmd, _plan_state, OLD, n=20, seed=16)
    codes = sorted({r[2] for r in results})
    # the timings cover the run: most interrupts found a run to stop
    assert sum(r[2] in (130, 143) for r in results) >= 10, codes


@pytest.mark.slow
def test_plan_double_ctrl_c_at_random_moments_keeps_the_earlier_run(tmp_path):
    _timed_runs(tmp_path, _plan_cmd, _plan_state, OLD, n=8, seed=61, double=True)


def test_liftoff_interrupted_at_20_random_moments(tmp_path):
    _timed_runs(tmp_path, _lift_cmd, _lift_state, LIFT_OLD, n=20, seed=1616)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_inside_the_ipopt_solve_is_an_interrupt(tmp_path, sig):
    """The moment the defect was: Ipopt swallowed the interrupt ("Unknown Exception
    caught"), the planner took it for a failed start point and wrote a verified profile."""
    out = tmp_path / "out"
    _seed(out)
    cmd = [c for c in _plan_cmd(out) if c != "-q"] + ["-v"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT,
                         text=True)
    for line in p.stdout:                            # Ipopt's iteration table has started
        if line.startswith("iter"):
            break
    time.sleep(0.02)
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == CODES[sig][0], err[-2000:]
    assert _plan_state(out) == "old" and not _leftovers(out.parent)
    assert err.strip().splitlines()[-1] == ("laydown-opt plan: interrupted"
                                            if sig == signal.SIGINT
                                            else "laydown-opt plan: terminated")


def test_sigkill_then_the_next_run_repairs(tmp_path):
    rng = random.Random(9)
    for i in range(3):
        out = tmp_path / f"k{i}" / "out"
        _seed(out)
        p = subprocess.Popen(_plan_cmd(out), stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, cwd=ROOT)
        time.sleep(rng.uniform(0.5, 5.0))
        p.kill()
        p.wait(30)
        state = _plan_state(out)
        assert state in ("old", "new"), state       # never a mix, even when killed
        r = subprocess.run(_plan_cmd(out), capture_output=True, text=True, cwd=ROOT,
                           timeout=120)
        assert r.returncode == 0, r.stderr
        assert _plan_state(out) == "new" and not _leftovers(out.parent), r.stderr


def test_half_committed_directory_is_completed_or_rolled_back(tmp_path):
    """The journaled two-rename commit killed between its renames: the next lock repairs."""
    import json

    from crane_core.io import output_lock

    for finish in (True, False):
        out = tmp_path / f"j{finish}" / "out"
        _seed(out)
        staging = out.parent / ".out.abc.staging"
        (staging / "next").mkdir(parents=True)
        (staging / "next" / "plan.csv").write_text("new\n")
        os.rename(out, staging / "old")              # killed after the first rename
        if not finish:
            import shutil

            shutil.rmtree(staging / "next")
        (out.parent / ".out.commit").write_text(json.dumps(
            {"old": str(staging / "old"), "new": str(staging / "next")}))
        with output_lock(out):
            pass
        snap = _snapshot(out)
        assert snap == ({"plan.csv": b"new\n"} if finish else OLD)
        assert not _leftovers(out.parent)


# ----------------------------------------------------------------- concurrent writers
def _wait_for(path: Path, timeout=60.0) -> None:
    t0 = time.monotonic()
    while not path.exists():
        assert time.monotonic() - t0 < timeout, f"{path} never appeared"
        time.sleep(0.02)


def test_a_second_writer_is_refused_then_may_wait(tmp_path):
    out = tmp_path / "out"
    lock = tmp_path / ".out.lock"
    a = subprocess.Popen(_plan_cmd(out, INGOT), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, cwd=ROOT)
    _wait_for(lock)
    b = subprocess.run(_plan_cmd(out, BOX), capture_output=True, text=True, cwd=ROOT,
                       timeout=120)
    assert b.returncode == 2, b.stderr
    lines = b.stderr.strip().splitlines()
    assert len(lines) == 1 and "being written by another run" in lines[0]
    assert f"pid {a.pid}" in lines[0] and "--wait" in lines[0]
    assert a.wait(120) == 0
    # with --wait the second one runs after the first: one consistent set
    a = subprocess.Popen(_plan_cmd(out, INGOT), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, cwd=ROOT)
    _wait_for(lock)
    b = subprocess.run(_plan_cmd(out, BOX, ["--wait", "120"]), capture_output=True,
                       text=True, cwd=ROOT, timeout=240)
    assert a.wait(120) == 0 and b.returncode == 0, b.stderr
    prof = (out / "motor_profile.csv").read_text()
    report = (out / "report.md").read_text()
    h = next(ln.split(": ", 1)[1] for ln in prof.splitlines() if ln.startswith("# task_hash"))
    assert f"hash `{h}`" in report                    # report and profile of one task
    assert "# task_name: wooden_box" in prof or "wooden" in prof
    assert not _leftovers(tmp_path)


def test_a_reader_never_sees_a_mix_during_a_slow_commit(tmp_path, monkeypatch):
    import crane_core.io as cio

    out = tmp_path / "out"
    out.mkdir()
    for i in range(4):
        (out / f"f{i}.txt").write_text("old\n")
    real = cio._place

    def slow(src, dst):
        time.sleep(0.1)
        real(src, dst)

    monkeypatch.setattr(cio, "_place", slow)
    seen, stop = [], threading.Event()

    def reader():
        while not stop.is_set():
            try:
                fd = os.open(out, os.O_RDONLY)     # one directory version for the snapshot
            except FileNotFoundError:
                continue
            try:
                vals = set()
                for i in range(4):
                    try:
                        with open(f"/proc/self/fd/{fd}/f{i}.txt") as fh:
                            vals.add(fh.read())
                    except FileNotFoundError:
                        vals.add("gone")
                seen.append(vals)
            finally:
                os.close(fd)

    th = threading.Thread(target=reader)
    th.start()

    def render(d):
        for i in range(4):
            (d / f"f{i}.txt").write_text("new\n")

    cio.write_transaction(out, render)
    stop.set()
    th.join()
    mixed = [v for v in seen if len(v - {"gone"}) > 1]
    assert seen and not mixed, mixed[:3]
    assert {p.read_text() for p in out.iterdir()} == {"new\n"}


# ----------------------------------------------------------------- full and read-only disks
@pytest.fixture
def tmpfs(tmp_path):
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip() or 'not permitted'})")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_full_filesystem_keeps_the_earlier_run(tmpfs):
    out = tmpfs / "out"
    _seed(out)
    free = os.statvfs(tmpfs)
    (tmpfs / "filler").write_bytes(b"x" * max(0, free.f_bavail * free.f_frsize - 200_000))
    r = subprocess.run(_plan_cmd(out), capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "No space left" in lines[0], r.stderr
    assert _plan_state(out) == "old" and not _leftovers(tmpfs)


def test_read_only_filesystem_is_one_line_exit_2(tmpfs):
    out = tmpfs / "out"
    _seed(out)
    r = subprocess.run(["mount", "-o", "remount,ro", str(tmpfs)], capture_output=True,
                       text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot remount read-only ({r.stderr.strip()})")
    r = subprocess.run(_plan_cmd(out), capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Read-only file system" in lines[0], r.stderr
    assert _plan_state(out) == "old"


@pytest.mark.parametrize("held", [True, False])
def test_a_signal_while_the_handlers_are_restored_reaches_the_restored_handler(
        monkeypatch, held):
    """A SIGINT that lands while run_command's clean-up swaps the handlers back (seen once:
    just after a released plan) is held until the swap is done and reaches the restored
    handler; the clean-up itself does not raise.  Negative control (held = False, the
    mask switched off): this module's handler runs half-way through and the interrupt
    comes out of restore()."""
    import contextlib

    from crane_core import signals

    got = []
    old = signal.signal(signal.SIGINT, lambda s, f: got.append(s))
    try:
        restore = signals.install()
        if not held:
            monkeypatch.setattr(signals, "deferred", contextlib.nullcontext)
        real = signal.signal
        fired = []

        def sending(sig, handler):
            if not fired:
                fired.append(sig)
                signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
            return real(sig, handler)

        monkeypatch.setattr(signal, "signal", sending)
        if held:
            restore()
            assert got == [signal.SIGINT]
        else:
            with pytest.raises(KeyboardInterrupt):
                restore()
            assert got == []
    finally:
        monkeypatch.undo()
        signal.signal(signal.SIGINT, old)
        signals.reset()

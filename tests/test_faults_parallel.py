"""Fault suite (issue 16, defects 9 and 10): distributed faults end, workers die with their
parent.

* a Dask scheduler (a real one, in a subprocess on 127.0.0.1, ending by itself) killed in the
  middle of ``liftoff sweep --scheduler``: exit 1 with a clear message, nothing written,
  within a bounded time;
* a port that accepts connections but never speaks, and one that sends a banner: exit 2
  with one line naming --scheduler, within seconds (they used to hang > 120 s, or try to
  allocate 3 EiB);
* ``kill -9`` of the parent of ``check --jobs 2``, ``liftoff sweep --workers 2`` and
  ``batch --workers 2``: every worker is gone within seconds (they ran on > 150 s).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

psutil = pytest.importorskip("psutil")

ROOT = Path(__file__).resolve().parents[1]
INGOT = ROOT / "examples" / "ingot.toml"
LIFT = ROOT / "examples" / "liftoff_offcentre.toml"
FAST = ["--intervals", "20", "--monte-carlo", "0", "--no-execution-check", "--no-figures", "-q"]

SCHEDULER = """
import asyncio, sys
from distributed import Scheduler, Worker
async def main(port, life):
    async with Scheduler(host="127.0.0.1", port=port, dashboard_address=None) as s:
        async with Worker(s.address, nthreads=2, host="127.0.0.1"):
            print("READY", flush=True)
            await asyncio.sleep(life)          # ends by itself
asyncio.run(main(int(sys.argv[1]), float(sys.argv[2])))
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_line(p, text, timeout):
    t0 = time.monotonic()
    for line in p.stdout:
        if text in line:
            return
        assert time.monotonic() - t0 < timeout, f"no {text!r}"
    raise AssertionError(f"process ended before {text!r}")


def test_scheduler_killed_mid_sweep_ends_with_exit_1(tmp_path):
    pytest.importorskip("distributed")
    port = _free_port()
    script = tmp_path / "sched.py"
    script.write_text(SCHEDULER)
    log = tmp_path / "sched.log"
    sched = subprocess.Popen([sys.executable, str(script), str(port), "120"],
                             stdout=subprocess.PIPE, stderr=log.open("w"), text=True)
    try:
        _wait_line(sched, "READY", 60)
        out = tmp_path / "out"
        t0 = time.monotonic()
        sweep = subprocess.Popen(
            [sys.executable, "-m", "liftoff.cli", "sweep", str(LIFT), "--grid",
             "offset=0:1:400", "--t-end", "6", "--output-rate", "50", "--chunk-size", "1",
             "--scheduler", f"tcp://127.0.0.1:{port}", "-o", str(out), "--no-progress"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        while "Receive client connection" not in log.read_text():   # connected ...
            assert sweep.poll() is None and time.monotonic() - t0 < 90, sweep.stderr.read()
            time.sleep(0.1)
        time.sleep(2.0)          # ... and working (400 points: far from done in 2 s)
        sched.kill()
        _, err = sweep.communicate(timeout=90)
        elapsed = time.monotonic() - t0
    finally:
        sched.kill()
        sched.wait(10)
    assert sweep.returncode == 1, err[-2000:]
    assert "scheduler" in err.strip().splitlines()[-1], err[-2000:]
    assert "Traceback" not in err.split("liftoff sweep:")[-1]
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert elapsed < 120


def _silent_server(banner: bytes | None):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    srv.settimeout(30)
    stop = threading.Event()

    def serve():
        conns = []
        while not stop.is_set():
            try:
                c, _ = srv.accept()
            except OSError:
                break
            conns.append(c)
            if banner:
                c.sendall(banner)
        for c in conns:
            c.close()

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    return srv, stop


@pytest.mark.parametrize("banner, words", [(None, "does not speak the Dask protocol"),
                                           (b"SSH-2.0-OpenSSH_9.6\r\n", "not a Dask"),
                                           (b"HTTP/1.1 200 OK\r\n\r\n", "not a Dask")])
def test_an_address_that_is_not_a_scheduler_is_one_line_exit_2(tmp_path, banner, words):
    srv, stop = _silent_server(banner)
    port = srv.getsockname()[1]
    try:
        t0 = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "liftoff.cli", "sweep", str(LIFT), "--grid",
                            "offset=0,0.1", "--t-end", "0.2", "--scheduler",
                            f"tcp://127.0.0.1:{port}", "-o", str(tmp_path / "out")],
                           capture_output=True, text=True, cwd=ROOT, timeout=60)
        elapsed = time.monotonic() - t0
    finally:
        stop.set()
        srv.close()
    assert r.returncode == 2, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--scheduler" in lines[0] and words in lines[0], r.stderr
    assert elapsed < 30
    assert not (tmp_path / "out").exists()


def test_a_closed_port_is_one_line_exit_2(tmp_path):
    port = _free_port()
    r = subprocess.run([sys.executable, "-m", "laydown_opt", "batch", str(ROOT / "examples"),
                        "--scheduler", f"tcp://127.0.0.1:{port}", "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 2, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--scheduler" in lines[0], r.stderr


# ----------------------------------------------------------------- orphaned workers
def _kill_parent_and_watch(cmd, tmp: Path, min_children=2, timeout=120):
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    kids = []
    try:
        parent = psutil.Process(p.pid)
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            kids = [k for k in parent.children(recursive=True) if k.is_running()]
            if len(kids) >= min_children:
                break
            assert p.poll() is None, "the command ended before it started its workers"
            time.sleep(0.1)
        assert len(kids) >= min_children, "no workers appeared"
        time.sleep(0.5)                            # the workers are busy
        p.send_signal(signal.SIGKILL)
        p.wait(10)
        gone, alive = psutil.wait_procs(kids, timeout=15)
        assert not alive, f"workers outlived their parent: {[k.pid for k in alive]}"
    finally:
        if p.poll() is None:
            p.kill()
        for k in kids:                              # never leave a stray process behind
            try:
                k.kill()
            except psutil.Error:
                pass


def test_check_workers_die_with_their_parent(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "laydown_opt", "plan", str(INGOT), "-o", str(out),
                        *FAST], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    _kill_parent_and_watch([sys.executable, "-m", "laydown_opt", "check", str(INGOT),
                            str(out / "motor_profile.csv"), "--monte-carlo", "40", "--jobs",
                            "2", "-q"], tmp_path)


def test_sweep_workers_die_with_their_parent(tmp_path):
    _kill_parent_and_watch([sys.executable, "-m", "liftoff.cli", "sweep", str(LIFT), "--grid",
                            "offset=0:1:12", "--t-end", "8", "--output-rate", "50",
                            "--workers", "2", "-o", str(tmp_path / "out"), "--no-progress"],
                           tmp_path)
    assert not (tmp_path / "out").exists()


def test_batch_workers_die_with_their_parent(tmp_path):
    cfgs = tmp_path / "cfgs"
    cfgs.mkdir()
    for i in range(4):
        shutil.copy(INGOT, cfgs / f"ingot{i}.toml")
    _kill_parent_and_watch([sys.executable, "-m", "laydown_opt", "batch", str(cfgs),
                            "--workers", "2", "-o", str(tmp_path / "out")], tmp_path)


def test_die_with_parent_poll_fallback(tmp_path):
    """The portable half: a worker whose parent is gone exits although PDEATHSIG is not
    set (its parent pid passed as the one it must outlive is not its real parent)."""
    code = ("import os, time, sys\n"
            "from crane_core.parallel import die_with_parent\n"
            "die_with_parent(os.getppid())\n"
            "time.sleep(60)\n")
    mid = subprocess.Popen([sys.executable, "-c",
                            "import subprocess, sys, time\n"
                            f"p = subprocess.Popen([sys.executable, '-c', {code!r}])\n"
                            "print(p.pid, flush=True)\n"
                            "time.sleep(60)\n"], stdout=subprocess.PIPE, text=True, cwd=ROOT,
                           env={**os.environ, "PYTHONPATH": str(ROOT)})
    child = psutil.Process(int(mid.stdout.readline()))
    time.sleep(1.0)
    mid.kill()
    mid.wait(10)
    gone, alive = psutil.wait_procs([child], timeout=10)
    assert not alive

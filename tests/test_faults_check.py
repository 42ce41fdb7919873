"""Fault suite (issue 16, item 3/5): ``laydown-opt check`` is a gate on any file.

Every tampered profile of the issue fails; the untampered file passes.  A file with a release
digest fails with "modified after release" whatever was changed; with ``--no-digest`` (a
hand-made file) each tampering is still caught by the physical checks: drive limits at every
sample and between samples, completeness of the segments, boundary states, every segment.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
INGOT = ROOT / "examples" / "ingot.toml"
FAST = ["--intervals", "20", "--monte-carlo", "0", "--no-execution-check", "--no-figures", "-q"]


def _run(*argv, timeout=120):
    return subprocess.run([sys.executable, "-m", "laydown_opt", *map(str, argv)],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


@pytest.fixture(scope="module")
def released(tmp_path_factory):
    out = tmp_path_factory.mktemp("released") / "run"
    r = _run("plan", INGOT, "-o", out, *FAST)
    assert r.returncode == 0, r.stderr
    return out / "motor_profile.csv"


def _split(path: Path):
    lines = path.read_text().splitlines(keepends=True)
    i = 0
    while lines[i].startswith("#"):
        i += 1
    meta, header = lines[:i], lines[i]
    data = np.loadtxt(lines[i + 1:], delimiter=",", ndmin=2)
    return meta, header, data


def _write(path: Path, meta, header, data, segments=None) -> Path:
    if segments is not None:
        meta = [f"# segments: {json.dumps(segments)}\n" if m.startswith("# segments:") else m
                for m in meta]
    body = "".join(meta) + header
    with path.open("w") as fh:
        fh.write(body)
        np.savetxt(fh, data, delimiter=",", fmt="%.12g")
    return path


def _col(header: str, name: str) -> int:
    return [c.strip() for c in header.split(",")].index(name)


def faster(meta, header, d):                      # the same path replayed 1.5x faster
    d = d.copy()
    d[:, _col(header, "t_s")] /= 1.5
    for c in ("trolley_vel_mps", "hoist_vel_mps"):
        d[:, _col(header, c)] *= 1.5
    for c in ("trolley_acc_mps2", "hoist_acc_mps2"):
        d[:, _col(header, c)] *= 2.25
    return meta, header, d, None


def velocity_x5(meta, header, d):
    d = d.copy()
    d[:, _col(header, "hoist_vel_mps")] *= 5
    return meta, header, d, None


def cut_half(meta, header, d):
    return meta, header, d[: len(d) // 2], None


def appended(meta, header, d):                    # 300 over-limit rows after the segment
    last, dt = d[-1].copy(), d[1, 0] - d[0, 0]
    extra = np.repeat(last[None], 300, axis=0)
    extra[:, 0] = last[0] + dt * np.arange(1, 301)
    extra[:, _col(header, "trolley_vel_mps")] = 3.0
    return meta, header, np.vstack([d, extra]), None


def preposition_25(meta, header, d):              # a 25 m/s pre-positioning segment
    dt = d[1, 0] - d[0, 0]
    n = 50
    pre = np.repeat(d[:1], n, axis=0)
    pre[:, 0] = d[0, 0] - dt * np.arange(n, 0, -1)
    pre[:, _col(header, "trolley_vel_mps")] = 25.0
    pre[:, _col(header, "trolley_pos_m")] = d[0, 1] - 25.0 * dt * np.arange(n, 0, -1)
    segs = [{"name": "preposition", "rows": [0, n], "start_state": {}, "target_state": {}},
            {"name": "laydown", "rows": [n, n + len(d)]}]
    return meta, header, np.vstack([pre, d]), segs


def rows_1e9(meta, header, d):
    return meta, header, d, [{"name": "laydown", "rows": [0, 1000000000]}]


def one_digit(meta, header, d):                   # within every limit: only the digest sees it
    d = d.copy()
    d[len(d) // 2, _col(header, "trolley_pos_m")] += 1e-9
    return meta, header, d, None


TAMPERS = {"faster_1.5x": (faster, "drive limits|time grid|fails the replay"),
           "velocity_x5": (velocity_x5, "fails the replay|hoist_velocity"),
           "cut_at_half": (cut_half, "incomplete|fails the replay"),
           "300_rows_appended": (appended, "incomplete"),
           "preposition_25_mps": (preposition_25, "preposition segment fails|velocity"),
           "segments_rows_1e9": (rows_1e9, "incomplete")}


@pytest.mark.parametrize("name", list(TAMPERS))
def test_tampered_profile_is_modified_after_release(released, tmp_path, name):
    fn, _ = TAMPERS[name]
    bad = _write(tmp_path / "p.csv", *fn(*_split(released)))
    r = _run("check", INGOT, bad, "-q")
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert "modified after release" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("name", list(TAMPERS))
def test_tampered_profile_fails_the_physical_gate_without_a_digest(released, tmp_path, name):
    fn, why = TAMPERS[name]
    meta, header, d, segs = fn(*_split(released))
    meta = [m for m in meta if not m.startswith("# content_sha256:")]
    bad = _write(tmp_path / "p.csv", meta, header, d, segs)
    r = _run("check", INGOT, bad, "-q", "--no-digest")
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert "modified after release" not in r.stderr
    import re

    assert re.search(why, r.stderr), r.stderr
    assert "Traceback" not in r.stderr


def test_untampered_file_passes_and_a_one_digit_change_does_not(released, tmp_path):
    r = _run("check", INGOT, released, "-q")
    assert r.returncode == 0 and r.stdout.strip() == "PASS", r.stderr
    bad = _write(tmp_path / "p.csv", *one_digit(*_split(released)))
    r = _run("check", INGOT, bad, "-q")
    assert r.returncode == 1 and "modified after release" in r.stderr


def test_a_file_without_digest_fails_closed(released, tmp_path):
    meta, header, d = _split(released)
    meta = [m for m in meta if not m.startswith("# content_sha256:")]
    bare = _write(tmp_path / "p.csv", meta, header, d)
    r = _run("check", INGOT, bare, "-q")
    assert r.returncode == 1 and "no release digest" in r.stderr
    r = _run("check", INGOT, bare, "-q", "--no-digest")
    assert r.returncode == 0, r.stderr                # the samples themselves are sound


@pytest.mark.parametrize("segments", ["not a list", [{"name": "laydown", "rows": "0:9"}],
                                      [{"name": "other", "rows": [0, 3]}],
                                      [{"name": "laydown", "rows": [0.5, 3]}]])
def test_malformed_segments_metadata_is_bad_input(released, tmp_path, segments):
    meta, header, d = _split(released)
    bad = _write(tmp_path / "p.csv", meta, header, d, segments)
    r = _run("check", INGOT, bad, "-q", "--no-digest")
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "segments" in lines[0] and "Traceback" not in r.stderr


@pytest.mark.parametrize("argv, flag", [(["--seed", "-1"], "--seed"),
                                        (["--jobs", "0"], "--jobs"),
                                        (["--monte-carlo", "-3"], "--monte-carlo"),
                                        (["--settle", "1e9"], "--settle")])
def test_bad_check_options_are_one_line_exit_2(released, argv, flag):
    r = _run("check", INGOT, released, *argv)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0], r.stderr

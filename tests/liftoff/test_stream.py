"""Long horizons are streamed: chunked integration, rows written as they come, memory
O(chunk), still all or nothing (liftoff.stream, ``liftoff simulate`` over the budget)."""

from __future__ import annotations

import io
import json
import tracemalloc

import numpy as np
import pytest

from crane_core.budget import BudgetError, require_output, stream_chunk
from liftoff import cli, stream
from liftoff.dynamics import OUTPUT_NAMES
from liftoff.result import CSV_COLUMNS
from liftoff.stream import STREAM_SAMPLE_BYTES, stream_csv

POS = [i for i, (c, _, _) in enumerate(CSV_COLUMNS) if c.endswith("_m")]


class _Sink(io.TextIOBase):
    """A text file that keeps nothing (the CSV's bytes are not the memory under test)."""

    def __init__(self):
        self.rows = 0

    def write(self, s):
        self.rows += s.count("\n")
        return len(s)


def _table(text):
    return np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)


def test_streamed_csv_equals_the_in_memory_run(paper_scenario, paper_result):
    buf = io.StringIO()
    m = stream_csv(paper_scenario, 6.0, buf, 1000.0, chunk_samples=2000)
    text = buf.getvalue()
    ref_lines = paper_result.csv_text().splitlines()
    lines = text.splitlines()
    assert lines[0] == ref_lines[0]                    # same columns, same order
    assert len(lines) == 6002 and m["samples"] == 6001 and m["chunks"] == 3
    # The first chunk is integrated exactly as simulate() integrates it (same grid, clock
    # offset 0): identical rows up to the last steps before the chunk's end, where CVODES
    # stops at the chunk's end instead of running on to 30 s.
    assert lines[1:1951] == ref_lines[1:1951]
    got, ref = _table(text), _table("\n".join(ref_lines[:6002]))
    np.testing.assert_array_equal(got[:, 0], ref[:, 0])      # the same output times
    # later chunks restart the integrator from the stored state: the step sequence
    # changes, the values agree within the integration tolerance (rtol 1e-5, atol 1e-7)
    assert np.abs(got[:, POS] - ref[:, POS]).max() < 1e-5    # m
    # running maxima are the sampled maxima of the whole record
    s = paper_result.series
    k = slice(0, 6001)
    assert m["max_tilt_deg"] == pytest.approx(np.degrees(np.abs(s["tilt"][k]).max()), rel=1e-4)
    peak = np.fmax(s["rigging_1"][k], s["rigging_2"][k]).max()
    assert m["peak_rigging_tension_sampled_N"] == pytest.approx(peak, rel=1e-4)
    assert m["streamed"] and m["sampled"]


def test_streaming_holds_one_chunk_not_the_record(paper_scenario):
    n, chunk = 12001, 500
    stream_csv(paper_scenario, 12.0, _Sink(), 1000.0, chunk_samples=chunk)  # warm caches
    sink = _Sink()
    tracemalloc.start()
    try:
        stream_csv(paper_scenario, 12.0, sink, 1000.0, chunk_samples=chunk)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert sink.rows == n + 1                            # header + every sample
    # the in-memory path holds at least every state and output: n x 38 doubles
    whole = n * (10 + len(OUTPUT_NAMES)) * 8
    assert peak < whole / 3, (peak, whole)
    assert peak < chunk * STREAM_SAMPLE_BYTES + 2**18     # the documented per-sample cost


@pytest.fixture
def small_memory(monkeypatch):
    """A memory budget of 20 MiB: 10 s at 1 kHz in memory (3 kB per sample) exceeds it."""
    monkeypatch.setenv("CRANE_BUDGET_MEMORY_GB", str(20 / 1024))


def _no_staging_left(parent):
    return not [p for p in parent.iterdir() if p.name.startswith(".")]


def test_cli_streams_a_horizon_over_the_memory_budget(tmp_path, example_path, small_memory,
                                                      capsys):
    out = tmp_path / "lo"
    rc = cli.main(["simulate", str(example_path), "-o", str(out), "--t-end", "10",
                   "--no-animation"])
    assert rc == 0, capsys.readouterr().err
    assert "streamed 10001 samples" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["liftoff.csv", "metrics.json"]
    doc = json.loads((out / "metrics.json").read_text())     # strict JSON
    assert doc["metrics"]["streamed"] and doc["metrics"]["chunks"] >= 2
    tab = _table((out / "liftoff.csv").read_text())
    assert tab.shape == (10001, len(CSV_COLUMNS)) and np.isfinite(tab).all()
    assert _no_staging_left(tmp_path)


class _Failing:
    """The chunk integrator, failing at chunk ``at``: CVODES raising, or (``nan``) a run
    that returns with the states after some sample left NaN."""

    def __init__(self, monkeypatch, at, how):
        self.real, self.calls, self.at, self.how = stream._chunk_integrator, 0, at, how
        monkeypatch.setattr(stream, "_chunk_integrator", self)

    def __call__(self, *a, **k):
        integ = self.real(*a, **k)
        self.calls += 1
        if self.calls != self.at:
            return integ
        how = self.how

        class Broken:
            def buffer(self):
                buf, run = integ.buffer()

                def fail():
                    if how == "raise":
                        raise RuntimeError("CVODES: at t = 5.1, mxstep steps taken (injected)")
                    if how == "interrupt":
                        raise KeyboardInterrupt
                return buf, fail                     # "nan": the result stays NaN
        return Broken()


@pytest.mark.parametrize("how, code", [("raise", 1), ("nan", 1), ("interrupt", 130)])
def test_a_failure_mid_stream_leaves_nothing(tmp_path, example_path, small_memory,
                                             monkeypatch, capsys, how, code):
    out = tmp_path / "lo"
    out.mkdir()
    (out / "liftoff.csv").write_text("old csv\n")
    (out / "fig8_corner_x.png").write_bytes(b"old png")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    fail = _Failing(monkeypatch, 2, how)                 # rows of chunk 1 already written
    rc = cli.main(["simulate", str(example_path), "-o", str(out), "--t-end", "10",
                   "--no-animation"])
    assert rc == code and fail.calls == 2
    if code == 1:
        assert "nothing written" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _no_staging_left(tmp_path)
    new = tmp_path / "new"
    _Failing(monkeypatch, 2, how)
    assert cli.main(["simulate", str(example_path), "-o", str(new), "--t-end", "10",
                     "--no-animation"]) == code
    assert not new.exists() and _no_staging_left(tmp_path)


def test_stream_budget_names_the_key(monkeypatch, tmp_path):
    monkeypatch.setenv("CRANE_BUDGET_MEMORY_GB", "1e-4")        # 105 KiB
    with pytest.raises(BudgetError, match=r"--t-end = 20 .*chunks of 1000.*CRANE_BUDGET_MEM"):
        stream_chunk("--t-end", 20, items=2e4, what="samples", bytes_per_item=1200.0,
                     seconds_per_item=0.0, min_chunk=1000, max_chunk=50_000)
    monkeypatch.setenv("CRANE_BUDGET_MEMORY_GB", "1")
    # half the budget per chunk: 2^29 / 1200 B = 447392 samples, capped at max_chunk
    assert stream_chunk("k", 1, items=1e9, what="s", bytes_per_item=1200.0,
                        seconds_per_item=0.0, min_chunk=1000, max_chunk=10**6) == 447392
    monkeypatch.setenv("CRANE_BUDGET_HOURS", "1")
    with pytest.raises(BudgetError, match="CRANE_BUDGET_HOURS"):   # 1e8 x 6e-5 s = 1.7 h
        stream_chunk("k", 1, items=1e8, what="s", bytes_per_item=1200.0,
                     seconds_per_item=6e-5, min_chunk=1000, max_chunk=50_000)
    monkeypatch.setenv("CRANE_BUDGET_OUTPUT_GB", "1")
    with pytest.raises(BudgetError, match=r"--t-end = 100000.0 .*CRANE_BUDGET_OUTPUT_GB"):
        require_output("--t-end", 1e5, items=1e8, what="rows", bytes_per_item=200.0,
                       directory=tmp_path / "x" / "y")
    require_output("--t-end", 10, items=1e4, what="rows", bytes_per_item=200.0,
                   directory=tmp_path / "x" / "y")                # 2 MB: fits

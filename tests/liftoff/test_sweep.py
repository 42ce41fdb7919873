"""Scenario sweeps: the same table on every executor, failures as rows, validated axes."""

import concurrent.futures as cf
import csv
import math

import numpy as np
import pytest
from PIL import Image

from liftoff import ConfigError, cli
from liftoff.sweep import METRIC_COLUMNS, apply_values, parse_grid_spec, resolve_field, sweep

# 3 x 2 x 2 = 12 scenarios, 6 of them invalid (mu_k > mu_s), 12 s at 50 Hz: about 1 s.
GRID = {"offset": [0.0, 0.6, 1.2], "hoist_speed": [0.03, 0.06], "mu_k": [0.169, 0.4]}
KW = dict(t_end=12.0, output_rate_hz=50)


@pytest.fixture(scope="module")
def serial(paper_scenario):
    return sweep(paper_scenario, GRID, workers=1, **KW)


def test_table_shape_statuses_and_metrics(serial, paper_scenario):
    assert len(serial) == 12 and [r["index"] for r in serial.rows] == list(range(12))
    assert serial.columns[:4] == ["index", "offset", "hoist_speed", "mu_k"]
    for r in serial.rows:
        if r["mu_k"] > paper_scenario.friction.mu_static:
            assert r["status"] == "invalid"
            assert "liftoff.friction.mu_kinetic" in r["error"]
            assert all(r[k] is None for k in METRIC_COLUMNS)
        else:
            assert r["status"] == "ok" and r["error"] == ""
            assert all(r[k] is not None for k in ("liftoff_time_s", "slide_distance_m",
                                                  "swing_after_liftoff_m"))
    assert serial.n_failed == 6
    slide = {(r["offset"], r["hoist_speed"]): r["slide_distance_m"] for r in serial.rows
             if r["status"] == "ok"}
    assert slide[(0.0, 0.03)] < 1e-6 < 0.5 < slide[(1.2, 0.03)]   # centred lifts do not slide


def test_serial_process_and_chunking_give_the_same_table(serial, paper_scenario):
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        par = sweep(paper_scenario, GRID, pool, chunk_size=3, **KW)
    assert par.to_records(timing=False) == serial.to_records(timing=False)
    assert par.to_csv(timing=False) == serial.to_csv(timing=False)
    default = sweep(paper_scenario, GRID, workers=2, **KW)     # default local process pool
    assert default.to_csv(timing=False) == serial.to_csv(timing=False)


def test_dask_local_cluster_gives_the_same_table(serial, paper_scenario):
    distributed = pytest.importorskip("distributed")          # in the test extras
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = sweep(paper_scenario, GRID, client.get_executor(), chunk_size=2, **KW)
    assert res.to_csv(timing=False) == serial.to_csv(timing=False)


class _DyingExecutor(cf.Executor):
    """Runs chunks inline, but the chunk holding scenario 1 dies like a lost worker."""

    def submit(self, fn, items, *args):
        fut = cf.Future()
        if any(i == 1 for i, *_ in items):
            fut.set_exception(MemoryError("worker killed"))
        else:
            fut.set_result(fn(items, *args))
        return fut


def test_failing_scenarios_are_rows_and_never_stop_the_sweep(paper_scenario):
    grid = {"offset": [0.3, 99.0, 0.6, 0.9]}
    res = sweep(paper_scenario, grid, workers=1, **KW)
    st = [r["status"] for r in res.rows]
    assert st == ["ok", "invalid", "ok", "ok"]                 # 99 m is out of range
    assert "liftoff.offset" in res.rows[1]["error"]
    res = sweep(paper_scenario, {"offset": [0.3, 0.6, 0.9]}, _DyingExecutor(), chunk_size=2,
                **KW)
    assert [r["status"] for r in res.rows] == ["error", "error", "ok"]
    assert "MemoryError: worker killed" in res.rows[0]["error"]


def test_axes_are_validated_and_derived_payload_values_follow(paper_scenario):
    assert resolve_field("mu_s") == "friction.mu_static"
    assert resolve_field("control.max_velocity") == "control.max_velocity"
    with pytest.raises(ConfigError, match=r"unknown scenario field.*hoist_speed"):
        resolve_field("hoist_sped")
    with pytest.raises(ConfigError, match="unknown scenario field"):
        sweep(paper_scenario, {"payload.colour": [1]}, workers=1)
    sc = apply_values(paper_scenario, {"payload_mass": 20.0, "payload_width": 1.0})
    assert sc.payload.inertia == pytest.approx(20.0 * (1.0 + 0.09) / 12)
    assert sc.payload.attach_half_span == pytest.approx(0.5)
    assert parse_grid_spec("offset=0:1.2:7") == ("offset", list(np.linspace(0, 1.2, 7)))
    assert parse_grid_spec("control=none,feedback") == ("control", ["none", "feedback"])
    with pytest.raises(ConfigError, match="--grid"):
        parse_grid_spec("offset")


def test_cli_sweep_writes_csv_and_heat_maps(tmp_path, example_path, capsys):
    out = tmp_path / "sw"
    rc = cli.main(["sweep", str(example_path), "--grid", "offset=0:1.2:3", "--grid",
                   "hoist_speed=0.03,0.06", "-o", str(out), "--workers", "1", "--t-end", "12",
                   "--rate", "50", "--no-progress"])
    assert rc == 0
    with open(out / "sweep.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and {r["status"] for r in rows} == {"ok"}
    assert math.isclose(float(rows[-1]["offset"]), 1.2)
    for name in ("heatmap_slide", "heatmap_swing"):
        with Image.open(out / f"{name}.png") as im:
            assert im.size[0] > 400
    assert "6 scenarios" in capsys.readouterr().out
    rc = cli.main(["sweep", str(example_path), "--grid", "nope=1,2", "-o", str(out)])
    assert rc == 2


def test_cli_sweep_on_a_running_scheduler_address(tmp_path, example_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        rc = cli.main(["sweep", str(example_path), "--grid", "offset=0.3,0.9", "-o",
                       str(tmp_path), "--scheduler", cluster.scheduler_address, "--t-end",
                       "8", "--rate", "50", "--no-progress"])
    assert rc == 0
    with open(tmp_path / "sweep.csv", newline="") as fh:
        assert [r["status"] for r in csv.DictReader(fh)] == ["ok", "ok"]

"""Batch planning: every payload becomes a row, failures included, whatever the executor."""

import concurrent.futures as cf
import shutil

import pytest

from laydown_opt.batch import SUMMARY_COLUMNS, batch_plan
from laydown_opt.cli import main


@pytest.fixture(scope="module")
def catalogue(tmp_path_factory):
    d = tmp_path_factory.mktemp("catalogue")
    shutil.copy("examples/ingot.toml", d / "ingot.toml")
    text = open("examples/ingot.toml").read()
    (d / "tension.toml").write_text(text.replace("min_tension_fraction = 0.05",
                                                 "min_tension_fraction = 0.6"))
    (d / "typo.toml").write_text(text.replace("max_jerk = 0.5 ", "max_jerkk = 0.5 ", 1))
    return d


def strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


def test_batch_rows_and_identical_results_serial_and_processes(catalogue, tmp_path):
    serial = batch_plan(catalogue, tmp_path / "serial", n_intervals=30)
    with cf.ProcessPoolExecutor(max_workers=2) as ex:
        procs = batch_plan(catalogue, tmp_path / "procs", n_intervals=30, executor=ex)
    assert strip(serial.rows) == strip(procs.rows)
    by = {r["name"]: r for r in serial.rows}
    assert list(by) == ["ingot", "tension", "typo"]
    assert by["ingot"]["success"] and by["ingot"]["status"] == "verified"
    assert by["ingot"]["duration_s"] >= by["ingot"]["lower_bound_s"]
    assert by["tension"]["status"] == "precheck_infeasible"
    assert "tension of at least 0.6 m g" in by["tension"]["message"]
    assert by["typo"]["status"] == "input_error" and "max_jerkk" in by["typo"]["message"]
    assert serial.n_failed == 2
    # only the verified payload has files; the summary has the documented columns
    assert (tmp_path / "serial" / "ingot" / "motor_profile.csv").exists()
    assert not (tmp_path / "serial" / "tension").exists() or \
        not any((tmp_path / "serial" / "tension").iterdir())
    header = (tmp_path / "serial" / "summary.csv").read_text().splitlines()[0]
    assert header.split(",") == SUMMARY_COLUMNS


def test_batch_cli_exit_code_reflects_failures(catalogue, tmp_path, capsys):
    rc = main(["batch", str(catalogue), "-o", str(tmp_path / "o"), "--intervals", "30"])
    assert rc == 1
    out = capsys.readouterr().out
    assert "1 of 3 payloads verified" in out
    assert main(["batch", str(tmp_path / "missing"), "-o", str(tmp_path / "o")]) == 2

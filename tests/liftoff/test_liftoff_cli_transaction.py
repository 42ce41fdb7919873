"""``liftoff simulate -o DIR`` writes its files all together or not at all."""

import pytest

from crane_core import io as lio
from liftoff import cli, plots

ARGS = ["--rate", "50", "--t-end", "2", "--no-animation"]
NEW = {"liftoff.csv", "metrics.json", "fig8_corner_x.png", "fig9_corner_y.png",
       "fig10_contacts.png"}


def _snapshot(d):
    return {p.name: p.read_bytes() for p in d.iterdir()}


@pytest.fixture
def old_run(tmp_path):
    """An output directory holding an earlier run's CSV and metrics and a user's file."""
    out = tmp_path / "lo"
    out.mkdir()
    (out / "liftoff.csv").write_text("old csv\n")
    (out / "metrics.json").write_text('{"old": true}\n')
    (out / "notes.txt").write_text("keep me\n")
    return out


def _no_staging_left(parent):
    return not [p for p in parent.iterdir() if p.name.startswith(".")]


def test_failure_while_rendering_leaves_the_directory_untouched(old_run, example_path,
                                                               monkeypatch, capsys):
    before = _snapshot(old_run)

    def boom(*a, **k):
        raise OSError("disk full (injected)")

    monkeypatch.setattr(plots, "write_all", boom)       # after the CSV and metrics
    rc = cli.main(["simulate", str(example_path), "-o", str(old_run), *ARGS])
    assert rc == 2 and "disk full" in capsys.readouterr().err
    assert _snapshot(old_run) == before
    assert _no_staging_left(old_run.parent)


@pytest.mark.parametrize("fail_at", [1, 3, 5])
def test_failure_while_moving_files_in_restores_the_old_set(old_run, example_path,
                                                             monkeypatch, fail_at):
    before = _snapshot(old_run)
    real, calls = lio._place, []

    def place(src, dest):
        calls.append(dest)
        if len(calls) == fail_at:
            raise KeyboardInterrupt                  # an interrupt between two files
        real(src, dest)

    monkeypatch.setattr(lio, "_place", place)
    # Ctrl-C is exit 130 (the one exit-code policy of crane_core.cli)
    assert cli.main(["simulate", str(example_path), "-o", str(old_run), *ARGS]) == 130
    assert len(calls) == fail_at                     # files had been moved in before it
    assert _snapshot(old_run) == before              # ... and were taken out again
    assert _no_staging_left(old_run.parent)


def test_failure_into_a_new_directory_creates_nothing(tmp_path, example_path, monkeypatch):
    out = tmp_path / "a" / "new"
    real, calls = lio._place, []

    def place(src, dest):
        calls.append(dest)
        if len(calls) == 2:
            raise OSError("injected")
        real(src, dest)

    monkeypatch.setattr(lio, "_place", place)
    assert cli.main(["simulate", str(example_path), "-o", str(out), *ARGS]) == 2
    assert not out.exists()
    assert _no_staging_left(out.parent)


def test_success_replaces_the_set_and_keeps_other_files(old_run, example_path):
    assert cli.main(["simulate", str(example_path), "-o", str(old_run), *ARGS]) == 0
    after = _snapshot(old_run)
    assert set(after) == NEW | {"notes.txt"}
    assert after["notes.txt"] == b"keep me\n"
    assert after["liftoff.csv"].startswith(b"t_s,")
    assert _no_staging_left(old_run.parent)

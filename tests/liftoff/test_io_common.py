"""The writers the 2-D and the 3-D lift results share (liftoff.io_common)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from crane_core.io import NonFiniteError
from liftoff.io_common import ResultFiles, columns_csv_text, gif_frame_indices


def test_csv_columns_carry_their_scale_and_units():
    t = np.array([0.0, 0.5, 1.0])
    series = {"angle": np.array([0.0, math.pi / 2, math.pi]), "x": np.array([1.0, 2.0, 3.0])}
    cols = (("t_s", None, 1.0), ("angle_deg", "angle", 180.0 / math.pi), ("x_mm", "x", 1e3))
    text = columns_csv_text(cols, t, series)
    lines = text.splitlines()
    assert lines[0] == "t_s,angle_deg,x_mm"
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    np.testing.assert_allclose(rows, [[0, 0, 1000], [0.5, 90, 2000], [1, 180, 3000]],
                               rtol=1e-9)


def test_csv_check_refuses_before_writing():
    def refuse(header, data):
        if not np.isfinite(data).all():
            raise ValueError(f"non-finite in {header}")

    with pytest.raises(ValueError, match="non-finite"):
        columns_csv_text((("t_s", None, 1.0), ("x_m", "x", 1.0)), np.array([0.0, 1.0]),
                         {"x": np.array([0.0, np.nan])}, refuse)


@dataclass
class _Doc(ResultFiles):
    t: np.ndarray
    series: dict
    wall_time: float
    value: float

    def csv_text(self):
        return columns_csv_text((("t_s", None, 1.0),), self.t, self.series)

    def _metrics_doc(self):
        return {"metrics": {"value": self.value}, "wall_time_s": self.wall_time}


def test_metrics_json_is_strict_and_round_trips(tmp_path):
    r = _Doc(np.array([0.0, 2.0]), {}, 0.5, 1.25)
    assert r.real_time_factor == pytest.approx(4.0)          # 2 s simulated in 0.5 s
    doc = json.loads(r.write_metrics(tmp_path / "m.json").read_text())
    assert doc == {"metrics": {"value": 1.25}, "wall_time_s": 0.5}
    with pytest.raises(NonFiniteError, match="value"):
        _Doc(np.array([0.0, 2.0]), {}, 0.5, float("nan")).write_metrics(tmp_path / "n.json")
    assert not (tmp_path / "n.json").exists()


def test_gif_frames_are_speedup_over_fps_apart():
    t = np.linspace(0.0, 10.0, 10001)                 # 1 kHz
    idx = gif_frame_indices(t, fps=10, speedup=2.0)   # a frame every 0.2 s simulated
    assert idx.size == 51
    np.testing.assert_allclose(np.diff(t[idx]), 0.2, atol=1e-3)
    assert t[idx[0]] == 0.0 and t[idx[-1]] == pytest.approx(10.0)

"""The one owner of what the 2-D (:mod:`liftoff.result`, :mod:`liftoff.plots`) and the 3-D
(:mod:`liftoff.spatial`) lift results write the same way.

* :func:`columns_csv_text`: a time-series table ``(column, series, scale)`` as CSV text
  (``%.9g``, header with units);
* :class:`ResultFiles`: ``res[name]``, ``real_time_factor``, ``to_csv``,
  ``write_metrics`` (strict JSON, atomic) and ``plot`` of a result class, which supplies
  ``csv_text()``, ``_metrics_doc()`` and ``_plots`` (its figure module's name);
* ``write_files``: all of them into one directory, all or none (one transaction);
* :func:`gif_frame_indices` and :func:`write_gif_frames`: the animation's frame times
  and the frames rendered, palettised and written as one GIF, atomically;
* :func:`write_figures`: a result's PNG figures (and GIF) into a directory.

Files are written through :mod:`crane_core.io` (atomic; the CLI wraps them in one
transaction).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

__all__ = ["columns_csv_text", "ResultFiles", "gif_frame_indices", "write_gif_frames",
           "write_figures"]


def columns_csv_text(columns, t: np.ndarray, series, check=None) -> str:
    """CSV text of ``columns`` = ``[(column name with unit, series name or None for t,
    scale), ...]``: one row a sample, ``%.9g``.  ``check(header, data)`` (optional) may
    refuse the table (raise) before any text is made."""
    header = [c for c, _, _ in columns]
    data = np.column_stack([t if src is None else series[src] * k for _, src, k in columns])
    if check is not None:
        check(header, data)
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    np.savetxt(buf, data, delimiter=",", fmt="%.9g")
    return buf.getvalue()


class ResultFiles:
    """Series access and file output shared by :class:`liftoff.LiftResult` and
    :class:`liftoff.spatial.Lift3DResult` (a mixin: the dataclass gives ``t``,
    ``series``, ``wall_time``; the class gives ``csv_text()``, ``_metrics_doc()`` and
    ``_plots``, the name of the module whose ``write_all(res, out_dir, animation)`` makes
    its figures, imported only when figures are made)."""

    _plots = ""

    def __getitem__(self, name: str) -> np.ndarray:
        return self.series[name]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the integration."""
        return float(self.t[-1] / self.wall_time) if self.wall_time > 0 else float("inf")

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series (:meth:`csv_text`, units in the column names) atomically;
        returns the path."""
        from crane_core.io import atomic_write_text

        path = Path(path)
        atomic_write_text(path, self.csv_text())
        return path

    def write_metrics(self, path: str | Path) -> Path:
        """Write the metrics document (:meth:`_metrics_doc`: metrics, scenario, wall time)
        as strict JSON (a NaN is refused), atomically; returns the path."""
        from crane_core.io import atomic_write_text, dumps_strict

        path = Path(path)
        atomic_write_text(path, dumps_strict(self._metrics_doc(), path.name, indent=2) + "\n")
        return path

    def write_files(self, out_dir: str | Path, csv_name: str, animation: bool = True) -> None:
        """The time series (``csv_name``), ``metrics.json`` and the figures, all into
        ``out_dir`` or none (:func:`crane_core.io.write_transaction`: rendered into a
        staging directory beside it, then moved in)."""
        from crane_core.io import write_transaction

        def render(staging):
            self.to_csv(staging / csv_name)
            self.write_metrics(staging / "metrics.json")
            self.plot(staging, animation=animation)

        write_transaction(out_dir, render)

    def plot(self, out_dir: str | Path, animation: bool = True) -> dict[str, Path]:
        """Write the figures (PNG) and, optionally, the GIF animation into ``out_dir``;
        returns {name: path}."""
        import importlib

        plots = importlib.import_module(self._plots)
        return plots.write_all(self, Path(out_dir), animation=animation)


def gif_frame_indices(t: np.ndarray, fps: int, speedup: float) -> np.ndarray:
    """Sample indices of the animation's frames: one every ``speedup / fps`` simulated
    seconds (``speedup`` simulated seconds per second of GIF)."""
    return np.unique(np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, speedup / fps))
                     .clip(0, t.size - 1))


def write_gif_frames(fig, idx, draw, path, fps: int, dpi: int) -> Path:
    """Render ``fig`` once per index of ``idx`` after ``draw(i)`` has moved its artists,
    and write the frames as a looping GIF at ``fps`` (pillow, adaptive palette)
    atomically; returns the path."""
    from PIL import Image

    from crane_core.io import atomic_write_bytes

    frames = []
    for i in idx:
        draw(i)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        buf.seek(0)
        frames.append(Image.open(buf).convert("P", palette=Image.ADAPTIVE))
    out = io.BytesIO()
    frames[0].save(out, format="GIF", save_all=True, append_images=frames[1:],
                   duration=int(1000 / fps), loop=0)
    path = Path(path)
    atomic_write_bytes(path, out.getvalue())
    return path


def write_figures(res, out_dir, makers, dpi: int, gif=None) -> dict[str, Path]:
    """Write ``makers`` = ``[(name, make(res) -> Figure), ...]`` as ``out_dir/name.png``
    at ``dpi``, then ``gif = (name, file name, write(res, path))`` when given; returns
    {name: path}."""
    from crane_core.io import atomic_savefig

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, make in makers:
        fig = make(res)
        p = out_dir / f"{name}.png"
        atomic_savefig(fig, p, dpi=dpi)
        paths[name] = p
    if gif is not None:
        name, file, write = gif
        paths[name] = write(res, out_dir / file)
    return paths

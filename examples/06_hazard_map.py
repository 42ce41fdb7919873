"""A small hazard map: slide distance over hook offset x hoist speed (serial; use
``workers`` or a Dask ``scheduler`` for large grids).

    python examples/06_hazard_map.py
"""
from pathlib import Path

from liftoff import load_scenario
from liftoff.sweep import sweep

sc = load_scenario(Path(__file__).with_name("liftoff_offcentre.toml"))
grid = {"offset": [0.0, 0.1, 0.2], "hoist_speed": [0.02, 0.04]}
res = sweep(sc, grid, workers=1, t_end=20.0, output_rate_hz=100.0, progress=False)
print(res.table())
slides = [r["slide_distance_m"] for r in res.rows]
print(f"RESULT scenarios={len(res)} failed={res.n_failed} max_slide_m={max(slides):.6f}")

"""Simulate an off-centred lift (paper sections 2-3): the payload is dragged, lifts off
and swings.

    python examples/05_liftoff.py
"""
from pathlib import Path

from liftoff import load_scenario, simulate

sc = load_scenario(Path(__file__).with_name("liftoff_offcentre.toml"))
res = simulate(sc, t_end=30.0, output_rate_hz=200.0)
m = res.metrics()
print(f"offset {sc.offset:g} m: lift-off at {m['liftoff_time_s']} s, "
      f"slide {1e3 * m['slide_distance_m']:.1f} mm")
print(f"RESULT success={res.success} liftoff_time_s={m['liftoff_time_s']} "
      f"slide_m={m['slide_distance_m']:.6f} offset_m={sc.offset:.6f}")

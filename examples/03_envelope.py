"""The static allowable cable angles of the ingot (paper eqs. 18-22): at each payload angle
phi, the band of cable angles theta in which the pivot neither slips nor lifts.

    python examples/03_envelope.py
"""
import math
from pathlib import Path

import numpy as np

import laydown_opt as lo
from laydown_opt.model.envelope import envelope_table, static_interval

task = lo.load_task(Path(__file__).with_name("ingot.toml"))
table = envelope_table(task, step_deg=5.0)
print(table.summary())

k = int(np.argmin(np.abs(table.phi - math.radians(30.0))))    # numeric scan at 30 deg
_, hi_closed = static_interval(table.phi[k], task.payload.mu_static, task.payload.rho)
print(f"RESULT phi_deg={math.degrees(table.phi[k]):.4f} "
      f"theta_max_numeric_deg={math.degrees(table.theta_max[k]):.4f} "
      f"theta_max_closed_form_deg={math.degrees(hi_closed):.4f}")

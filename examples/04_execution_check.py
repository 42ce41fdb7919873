"""Execute a verified profile on the crane as built: a free rigid payload on a compliant,
stick-slip pivot, hanging from an elastic rope; report the pivot slip.

    python examples/04_execution_check.py
"""
from pathlib import Path

import laydown_opt as lo

task = lo.load_task(Path(__file__).with_name("ingot.toml"))
plan = lo.plan_laydown(task, n_intervals=40)
profile = lo.make_verified_profile(plan, replan=lambda t: lo.plan_laydown(t, n_intervals=40))
res = lo.execute_profile(profile, task)
print(res.summary())
m = res.metrics
print(f"RESULT slip_mm={1e3 * res.slip_distance:.4f} passed={res.passed} "
      f"peak_tension_N={m['peak_tension_N']:.1f} weight_N={task.payload.mass * lo.G:.1f}")

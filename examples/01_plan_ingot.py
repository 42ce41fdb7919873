"""Plan the fastest safe lay-down of the 8.4 t ingot (no files written).

    python examples/01_plan_ingot.py
"""
from pathlib import Path

import laydown_opt as lo

task = lo.load_task(Path(__file__).with_name("ingot.toml"))
plan = lo.plan_laydown(task)
bound = lo.lower_bound(task)["duration"]

print(plan.message)
print("active constraints:", ", ".join(plan.active_constraints()) or "none")
print(f"RESULT duration_s={plan.duration:.4f} lower_bound_s={bound:.4f} "
      f"success={plan.success}")

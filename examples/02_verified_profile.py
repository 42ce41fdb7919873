"""Turn a plan into jerk-limited drive commands, verify them by an independent replay and
export the motor profile CSV (written only when verification passed).

    python examples/02_verified_profile.py [OUT_DIR]
"""
import sys
import tempfile
from pathlib import Path

import laydown_opt as lo

task = lo.load_task(Path(__file__).with_name("ingot.toml"))
plan = lo.plan_laydown(task, n_intervals=40)
profile = lo.make_verified_profile(plan, replan=lambda t: lo.plan_laydown(t, n_intervals=40))
out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp())
path = profile.to_csv(out / "motor_profile.csv")

ver = profile.verification
worst = min(ver.worst.values(), key=lambda w: w.value)
print(ver.message)
print(f"RESULT samples={profile.t.size} verified={ver.passed} worst_check={worst.name} "
      f"worst_margin={worst.value:.6g} csv={path}")

"""Small helpers shared by the benchmark scripts: tables, statistics, machine load."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

EXAMPLES = {"ingot": ROOT / "examples" / "ingot.toml",
            "wooden_box": ROOT / "examples" / "wooden_box.toml"}


def changed_task(task, which: str):
    """The task after a 5 % parameter change, as the warm-start benchmarks make it:
    ``which`` = "mu" (static friction -5 %) or "vhoist" (hoist v_max -5 %)."""
    import dataclasses as dc

    from laydown_opt import AxisLimits

    if which == "mu":
        return dc.replace(task, payload=dc.replace(task.payload,
                                                   mu_static=task.payload.mu_static * 0.95))
    if which != "vhoist":
        raise ValueError(f"which = {which!r}: must be 'mu' or 'vhoist'")
    h = task.limits.hoist
    return dc.replace(task, limits=dc.replace(task.limits, hoist=AxisLimits(
        h.max_velocity * 0.95, h.max_acceleration, h.max_jerk, name="hoist")))


def median(xs) -> float:
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return float(np.median(xs)) if xs else float("nan")


def p95(xs) -> float:
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return float(np.percentile(xs, 95)) if xs else float("nan")


def fmt(v, spec: str = ".3g") -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if not np.isfinite(v):
        return "-"
    return format(float(v), spec)


def table(title: str, header: list[str], rows: list[list], note: str | None = None) -> str:
    """A plain-text table (right-aligned numbers, first column left-aligned)."""
    cells = [[fmt(c) if not isinstance(c, str) else c for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h)
              for i, h in enumerate(header)]
    out = [title, "-" * len(title)]
    out.append("  ".join(h.ljust(w) if i == 0 else h.rjust(w)
                         for i, (h, w) in enumerate(zip(header, widths))))
    for r in cells:
        out.append("  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                             for i, (c, w) in enumerate(zip(r, widths))))
    if note:
        out.append(note)
    return "\n".join(out) + "\n"


def machine_report() -> str:
    """Cores, load average and the busiest other processes (the machine is shared)."""
    la = os.getloadavg()
    lines = [f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
             f"{platform.python_version()}; load average {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}"]
    try:
        ps = subprocess.run(["ps", "-eo", "pid,pcpu,etime,comm", "--sort=-pcpu"],
                            capture_output=True, text=True, timeout=5).stdout.splitlines()
        me = os.getpid()
        busy = [ln for ln in ps[1:] if ln.split()[0] != str(me) and ln.split()[-1] != "ps"
                and float(ln.split()[1]) >= 5]
        if busy:
            lines.append("other processes using >= 5 % CPU (ps, lifetime average):")
            lines += ["  " + ln.strip() for ln in busy[:6]]
        else:
            lines.append("no other process uses >= 5 % CPU (ps, lifetime average)")
    except Exception as exc:  # pragma: no cover - ps missing
        lines.append(f"(ps failed: {exc})")
    return "\n".join(lines)


def versions() -> str:
    """Library versions and the laydown_opt commit (dirty planner files flagged)."""
    import casadi

    parts = []
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                              capture_output=True, text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "status", "--short", "--", "laydown_opt"], cwd=ROOT,
                               capture_output=True, text=True, timeout=5).stdout.split("\n")
        dirty = [ln.split()[-1] for ln in dirty if ln.strip()]
        parts.append(f"laydown_opt at {head}" + (f" (uncommitted changes in {', '.join(dirty)})"
                                                 if dirty else ""))
    except Exception:
        pass
    parts.append(f"casadi {casadi.__version__}")
    for mod in ("rockit", "toppra", "ruckig"):
        try:
            from importlib.metadata import version

            name = {"rockit": "rockit-meco"}.get(mod, mod)
            parts.append(f"{name} {version(name)}")
        except Exception:
            pass
    return ", ".join(parts)

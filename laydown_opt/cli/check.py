"""``laydown-opt check CONFIG PROFILE.csv [-o DIR]``: an independent gate on any motor
profile file, then its execution on the compliant pivot and elastic cable model
(:mod:`laydown_opt.execution`).

The gate (:func:`gate`), before anything is executed, fails the file (exit 1, one line per
finding) unless

* its release digest (``content_sha256``, written at release over every other byte of the
  file) matches: otherwise it was "modified after release";
* its ``segments`` metadata tiles the rows exactly (no row outside a segment, none
  missing: a cut or extended file is incomplete) and it holds a lay-down segment;
* every row is finite, the time grid is uniform at the recorded control rate;
* every segment, not only the declared one, passes the independent replay of
  :func:`laydown_opt.verify.verify` against CONFIG: drive limits (velocity, acceleration,
  jerk) at every sample, consistency of positions, velocities and accelerations between
  samples, the boundary states (start and end at rest, phi_start and phi_end reached) and
  the task's force margins;
* the motor-speed columns match the velocities through ``[drives]`` and stay within its
  stated maximum motor speeds.

``--no-digest`` checks a hand-made file (no release digest) on the physical checks alone.

Prints the pivot slip distance, pivot lift height, worst side pull and peak tension (and when
the cable goes slack or the pivot lifts).  Exit codes: 0 the pivot slips less than 1 mm and
never lifts; 1 it slips 1 mm or more, lifts, or the simulation failed; 2 bad input.  With
``-o DIR`` it writes ``DIR/execution.csv`` and ``DIR/execution.png`` (atomically); ``--sweep``
prints the rope-stiffness dependence and ``--monte-carlo N`` the uncertainty risk.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

HELP = "execute a motor profile on a compliant pivot with an elastic cable"


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "check", help=HELP,
        description=(
            "Replay PROFILE.csv (a motor_profile.csv written by 'laydown-opt plan') on a "
            "richer model than the planner's: the payload a free rigid body, its lower end "
            "in compliant ground contact with bristle (stiction) friction, the hoist cable "
            "an elastic, damped, tension-only steel rope, driven by the profile's trolley "
            "and hoist positions from the static equilibrium at the first sample. Reports "
            "pivot slip, pivot lift, worst side pull and peak tension; exits 1 when the "
            "pivot slips 1 mm or more or lifts off."),
    )
    p.add_argument("config", metavar="CONFIG", type=Path, help="lay-down task TOML file")
    p.add_argument("profile", metavar="PROFILE.csv", type=Path,
                   help="motor profile CSV (or a directory holding motor_profile.csv)")
    p.add_argument("-o", "--output", metavar="DIR", type=Path, default=None,
                   help="write DIR/execution.csv and DIR/execution.png")
    p.add_argument("--cable-ea", type=float, default=None, metavar="N",
                   help="rope axial rigidity EA in N (default: steel rope sized for the payload)")
    p.add_argument("--mu", type=float, default=None,
                   help="pivot static friction at execution (default: the task's mu_static)")
    p.add_argument("--settle", type=float, default=2.0, metavar="S",
                   help="seconds simulated after the last sample with the drives still")
    p.add_argument("--sweep", action="store_true",
                   help="also print the rope-stiffness sweep (EA x 0.1 .. 10)")
    p.add_argument("--monte-carlo", type=int, default=0, metavar="N",
                   help="also run N Monte Carlo draws over mu, mass, centre of mass and rope "
                        "EA and print the fraction that slips or lifts (does not change the "
                        "exit code)")
    p.add_argument("--seed", type=int, default=0, help="Monte Carlo seed")
    p.add_argument("--jobs", type=int, default=1, metavar="J",
                   help="worker processes for the Monte Carlo draws (default 1: serial)")
    p.add_argument("--no-figure", action="store_true", help="with -o: CSV only")
    p.add_argument("--no-digest", action="store_true",
                   help="accept a file without a release digest (a hand-made profile): the "
                        "physical checks of the gate still apply")
    p.add_argument("-q", "--quiet", action="store_true", help="print only PASS or FAIL")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress")
    p.set_defaults(func=run)
    return p


def _bad(msg: str) -> int:
    print(f"laydown-opt check: error: {msg}", file=sys.stderr)
    return 2


def _segments(md: dict, n_rows: int) -> list[tuple[str, int, int]]:
    """The ``segments`` metadata as ``(name, first, end)`` rows; ConfigError when it is not
    a list of ``{"name": "preposition"|"laydown", "rows": [int, int]}``."""
    from crane_core.config import ConfigError

    segs = md.get("segments")
    if segs is None:
        return [("laydown", 0, n_rows)]
    if not isinstance(segs, list) or not segs:
        raise ConfigError("metadata segments", segs, "must be a non-empty list of segments")
    out = []
    for i, sg in enumerate(segs):
        key = f"metadata segments[{i}]"
        if not isinstance(sg, dict) or sg.get("name") not in ("preposition", "laydown"):
            raise ConfigError(key, sg, "must be a table with name preposition or laydown")
        rows = sg.get("rows")
        if (not isinstance(rows, list) or len(rows) != 2
                or not all(isinstance(r, int) and not isinstance(r, bool) for r in rows)):
            raise ConfigError(f"{key}.rows", rows, "must be two integers [first, end]")
        out.append((sg["name"], rows[0], rows[1]))
    return out


def gate(task, path, data, *, require_digest: bool = True) -> list[str]:
    """The independent checks of a profile file; returns the findings (empty: it passes).

    ``data`` is :func:`laydown_opt.drive.profile.read_profile_csv` of ``path``.  Raises
    ConfigError for metadata that cannot be read as segments.
    """
    import numpy as np

    from laydown_opt.drive.profile import (PAYLOAD_COLUMNS, RPM_COLUMNS,
                                           content_digest_status)
    from laydown_opt.planner.plan import PROFILE_COLUMNS

    md = data.metadata
    found: list[str] = []
    recorded, computed = content_digest_status(path)
    if recorded is None:
        if require_digest:
            found.append("the file has no release digest (content_sha256): not written by "
                         "a release of laydown-opt; --no-digest checks it physically")
    elif recorded != computed:
        found.append("modified after release: the release digest does not match the file "
                     "(samples, segments, task or verification changed)")
    missing = [c for c in PROFILE_COLUMNS[:7] if c not in data.columns]
    if missing:
        found.append(f"incomplete: missing columns {', '.join(missing)}")
        return found
    n = len(data["t_s"])
    segs = _segments(md, n)
    order = sorted(segs, key=lambda s: s[1])
    names = [s[0] for s in segs]
    if names.count("laydown") != 1 or names.count("preposition") > 1:
        found.append(f"incomplete: segments {names} (one laydown, at most one preposition)")
    pos = 0
    for name, a, b in order:
        if a != pos or not a < b <= n:
            found.append(f"incomplete: segment {name} rows [{a}, {b}] do not continue at row "
                         f"{pos} within the file's {n} rows")
        pos = max(pos, b)
    if pos != n:
        found.append(f"incomplete: segments cover {pos} of the file's {n} rows (rows "
                     f"{pos}..{n - 1} belong to no segment)")
    if n < 2:
        found.append(f"incomplete: {n} samples")
        return found
    cmd = [c for c in data.names if c not in PAYLOAD_COLUMNS]
    for c in cmd:
        bad = ~np.isfinite(data[c])
        if bad.any():
            found.append(f"column {c} is not finite at row {int(np.argmax(bad))}")
    if found:
        return found
    t = data["t_s"]
    rate = md.get("control_rate_hz")
    dt = np.diff(t)
    if not isinstance(rate, (int, float)) or not rate > 0:
        found.append(f"metadata control_rate_hz = {rate!r} is not a rate")
    elif np.max(np.abs(dt * rate - 1.0)) > 1e-6:
        i = int(np.argmax(np.abs(dt * rate - 1.0)))
        found.append(f"time grid: step {dt[i]:.6g} s at row {i} is not 1 / control_rate_hz "
                     f"= {1.0 / rate:.6g} s")
    if found:
        return found
    # every segment through the independent replay, against CONFIG (not the file's task)
    from laydown_opt.verify import verify

    try:
        prof = data.to_profile(task)
    except (KeyError, IndexError, ValueError) as exc:
        return found + [f"the segments cannot be replayed: {exc}"]
    for seg in ([prof.preposition] if prof.preposition is not None else []) + [prof]:
        v = verify(seg, task, check_stops=False, attach=False)
        if not v.passed:
            found.append(f"{seg.kind} segment fails the replay: {v.message}")
    found += _rpm_findings(task, data, RPM_COLUMNS)
    return found


def _rpm_findings(task, data, rpm_columns) -> list[str]:
    """Motor-speed columns: consistent with the velocities, within the stated maxima."""
    import math

    import numpy as np

    d = task.drives
    out = []
    for col in rpm_columns:
        if col not in data.columns:
            continue
        rpm = data[col]
        if d is None:
            out.append(f"column {col} present but CONFIG has no [drives]")
            continue
        if col == "hoist_motor_rpm" and d.hoist_drum_diameter is not None:
            want = (data["hoist_vel_mps"] * d.hoist_reeving_falls
                    / (math.pi * d.hoist_drum_diameter) * d.hoist_gear_ratio * 60.0)
            top = d.hoist_motor_max_rpm
        elif col == "trolley_motor_rpm" and d.trolley_wheel_diameter is not None:
            want = (data["trolley_vel_mps"] / (math.pi * d.trolley_wheel_diameter)
                    * d.trolley_gear_ratio * 60.0)
            top = d.trolley_motor_max_rpm
        else:
            out.append(f"column {col} present but CONFIG's [drives] gives no diameter for it")
            continue
        err = np.abs(rpm - want)
        if np.max(err) > 1e-6 * (1.0 + np.max(np.abs(want))):
            i = int(np.argmax(err))
            out.append(f"column {col} = {rpm[i]:.6g} at row {i} does not match the velocity "
                       f"({want[i]:.6g} rpm through [drives])")
        if top is not None and np.max(np.abs(rpm)) > top:
            i = int(np.argmax(np.abs(rpm)))
            out.append(f"column {col} = {rpm[i]:.6g} at row {i} exceeds the motor maximum "
                       f"{top:g} rpm")
    return out


def run(args) -> int:
    from crane_core.config import integer
    from laydown_opt.config import ConfigError, load_task
    from laydown_opt.drive.profile import read_profile_csv
    from laydown_opt.execution.check import execute_profile, stiffness_sweep
    from laydown_opt.execution.commands import commands_of
    from laydown_opt.execution.params import ExecutionParams

    for name, val, low in (("--cable-ea", args.cable_ea, 0.0), ("--mu", args.mu, 0.0)):
        if val is not None and not (math.isfinite(val) and val > low):
            return _bad(f"--cable-ea = {val!r} is invalid: must be a finite number > 0"
                        if name == "--cable-ea" else
                        f"{name} = {val!r} is invalid: must be a finite number > 0")
    if not (math.isfinite(args.settle) and args.settle >= 0):
        return _bad(f"--settle = {args.settle!r} is invalid: must be a finite number >= 0")
    integer("--monte-carlo", args.monte_carlo, 0, 1_000_000)
    integer("--jobs", args.jobs, 1, 1024)
    integer("--seed", args.seed, 0, 2**32 - 1)
    try:
        task = load_task(args.config)
        data = read_profile_csv(args.profile)
        findings = gate(task, _profile_path(args.profile), data,
                        require_digest=not args.no_digest)
        cmds = commands_of(data) if not findings else None
    except (ConfigError, OSError, ValueError) as exc:
        return _bad(str(exc))
    if findings:
        if args.quiet:
            print("FAIL")
        for f in findings:
            print(f"laydown-opt check: FAIL: {args.profile}: {f}", file=sys.stderr)
        return 1
    from crane_core.budget import check_execution

    check_execution(cmds.t.size, args.settle, args.monte_carlo, cmds.t[1] - cmds.t[0])
    h = data.metadata.get("task_hash")
    if h is not None and h != task.task_hash() and not args.quiet:
        print(f"laydown-opt check: warning: {args.profile} was made for task hash {h}, "
              f"{args.config} hashes to {task.task_hash()}", file=sys.stderr)
    md = data.metadata
    if md.get("verification") not in (None, "passed", "override") or \
            md.get("rigid_replay") not in (None, "passed"):
        print(f"laydown-opt check: FAIL: {args.profile}: its release verification did not "
              "pass", file=sys.stderr)
        return 1
    if md.get("verification") == "override" and not args.quiet:
        why = (md.get("release_override") or {}).get("reason", "no reason recorded")
        print(f"laydown-opt check: warning: {args.profile} was released by override "
              f"({why}); the checks below are this command's own", file=sys.stderr)
    try:
        prm = ExecutionParams(cable_ea=args.cable_ea, mu_static=args.mu,
                              settle_time=args.settle)
        res = execute_profile(cmds, task, params=prm)
    except (RuntimeError, ValueError) as exc:
        return _bad(f"cannot execute the profile: {exc}")
    res.label = task.name
    if args.quiet:
        print("PASS" if res.passed else "FAIL")
    else:
        rp = res.params
        print(f"{task.name}: {args.profile} ({res.t_profile_end - res.t[0]:.2f} s, "
              f"{cmds.t.size} samples); rope EA = {rp['cable_ea'] / 1e6:.3g} MN, "
              f"ground K = {rp['ground_stiffness'] / 1e6:.3g} MN/m, mu_s = {rp['mu_static']:g}")
        print(res.summary())
    if args.sweep:
        sw = stiffness_sweep(cmds, task, params=prm)
        print("\nrope-stiffness dependence:")
        print(sw.table())
    if args.monte_carlo:
        from laydown_opt.execution.check import monte_carlo

        from crane_core.parallel import executor

        with executor(args.jobs, key="--jobs") as ex:  # workers die with this process
            mc = monte_carlo(cmds, task, n=args.monte_carlo, seed=args.seed, executor=ex,
                             params=prm)
        print("\nMonte Carlo: " + mc.summary())
    if args.output is not None:
        from crane_core.io import write_transaction

        def render(staging):
            res.to_csv(staging / "execution.csv")
            if not args.no_figure:
                res.plot(staging / "execution.png")

        written = write_transaction(args.output, render)  # all files or none
        if not args.quiet:
            for pth in written:
                print(f"wrote {pth}")
    return 0 if res.passed else 1


def _profile_path(p: Path) -> Path:
    return p / "motor_profile.csv" if p.is_dir() else p

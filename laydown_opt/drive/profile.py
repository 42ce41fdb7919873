"""Drive-command profiles: :class:`MotorProfile`, the verified CSV export and its reader.

``motor_profile.csv`` is what an operator's engineer loads into the crane.  It has exactly
the columns of :data:`laydown_opt.planner.plan.PROFILE_COLUMNS` (plus ``trolley_motor_rpm`` and
``hoist_motor_rpm`` when the task's ``[drives]`` section gives a wheel or drum diameter),
preceded by ``# key: value`` metadata lines: tool version, the task as JSON and its hash,
the planner status, the verification result with the worst margin of every constraint,
the emergency-stop check and the segments of the file.  When a pre-positioning move is
attached it comes first, at negative times ``-T_pre .. 0``; the lay-down starts at
``t_s = 0``.

:meth:`MotorProfile.to_csv` refuses to write a profile whose attached
:class:`~laydown_opt.verify.Verification` is missing, failed, or was made for other samples
or another task (:class:`UnverifiedProfileError`), and writes atomically, so a failed or
interrupted run leaves no file.

:func:`make_verified_profile` is the loop smooth -> verify -> (tighten margins, re-plan) with
a bounded number of rounds.
"""

from __future__ import annotations

import enum
import hashlib
import io
import json
import logging
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from laydown_opt.config import LaydownTask
from laydown_opt.motion import MotionSamples
from laydown_opt.planner.plan import PROFILE_COLUMNS

log = logging.getLogger(__name__)


FILE_NAME = "motor_profile.csv"
RPM_COLUMNS = ["trolley_motor_rpm", "hoist_motor_rpm"]
FORMAT = "laydown-opt motor_profile v1"


class UnverifiedProfileError(RuntimeError):
    """A profile without a passed verification (of these samples, for this task) was to be
    written to a drive-command file."""


class ProfileStatus(enum.StrEnum):
    """Where a :class:`MotorProfile` stands (``profile.status``; compares equal to its value).

    Only ``RELEASED`` and ``RELEASED_BY_OVERRIDE`` profiles are written as drive commands by
    the pipeline; :meth:`MotorProfile.to_csv` itself requires a passed verification.
    """

    SMOOTHED = "smoothed"
    """Commands made by the smoother, not yet verified."""
    VERIFIED = "verified"
    """The independent rigid replay (and the stop check, when required) passed."""
    VERIFICATION_FAILED = "verification_failed"
    """The rigid replay failed after every tightening round (no release possible)."""
    RELEASED = "released"
    """Every check of the release gate passed (:mod:`laydown_opt.release`)."""
    REJECTED = "rejected"
    """The rigid replay passed but a gate check (stops, compliant execution, Monte Carlo
    risk) failed after every round: never written as ``motor_profile.csv``."""
    RELEASED_BY_OVERRIDE = "released_by_override"
    """A rejected profile released by an explicit override with a reason (recorded)."""


def _version() -> str:
    from crane_core import __version__

    return __version__


@dataclass
class MotorProfile:
    """Trolley and hoist commands at the control rate, with the evaluated lay-down state.

    Attributes
    ----------
    task : LaydownTask.  The task the commands are for (and verified against).
    t : (n,) s.  Sample times, ``1 / control_rate_hz`` apart (lay-down: from 0; a
        pre-positioning segment: from ``-T`` to 0).
    x, x_dot, x_ddot : (n,) m, m/s, m/s^2.  Trolley position from the pivot, velocity,
        acceleration.
    l, l_dot, l_ddot : (n,) m, m/s, m/s^2.  Hoist cable length (trolley to payload top),
        positive velocity pays out.
    phi, theta : (n,) rad.  Payload and cable angles (eq. 8), NaN where unreachable.
    T, F_i, F_j : (n,) N.  Tension and pivot reactions of the nominal payload (eqs. 11-13).
    slip_utilisation : (n,) ``|F_i| / (mu F_j)`` with the nominal ``mu_static``.
    control_rate_hz : float, Hz.
    kind : ``"laydown"`` or ``"preposition"``.
    plan_status, plan_message, plan_duration : the planner's outcome and duration (s).
    verification : Verification or None.  Attached by :func:`laydown_opt.verify.verify`.
    preposition : MotorProfile or None.  Pre-positioning segment executed before this one.
    info : dict.  Smoothing diagnostics (tracking error, overhead, fallbacks): for reading,
        nothing branches on it.

    Typed contract fields (set by the smoother, the verifier and the release loop):

    plan : Plan or None.  The plan these commands were smoothed from (after a re-plan, the
        re-plan: the one ``plan.csv`` and the report must describe).
    status : ProfileStatus.
    start_state, target_state : dict or None.  Boundary states of a pre-positioning segment
        (``x, l`` and rates, m, m/s, m/s^2) that the verifier checks.
    attached : bool.  The hook carries the payload during a pre-positioning segment.
    rounds : int.  Smoothing/verification rounds used (re-plans + 1); 0 before the loop.
    history : list of dict.  One entry per round (checks failed, plan duration, margins).
    planning_task : LaydownTask or None.  The (possibly tightened) task the plan was made
        for; the profile is always verified against ``task``, the user's.
    release : ReleaseDecision or None.  The gate's verdict and every check's result
        (:mod:`laydown_opt.release`).
    """

    task: LaydownTask
    t: np.ndarray
    x: np.ndarray
    x_dot: np.ndarray
    x_ddot: np.ndarray
    l: np.ndarray  # noqa: E741
    l_dot: np.ndarray
    l_ddot: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    T: np.ndarray
    F_i: np.ndarray
    F_j: np.ndarray
    slip_utilisation: np.ndarray
    control_rate_hz: float
    kind: str = "laydown"
    plan_status: str = ""
    plan_message: str = ""
    plan_duration: float = float("nan")
    verification: Any = None
    preposition: "MotorProfile | None" = None
    info: dict = field(default_factory=dict)
    plan: Any = field(default=None, repr=False)
    status: ProfileStatus = ProfileStatus.SMOOTHED
    start_state: dict | None = None
    target_state: dict | None = None
    attached: bool = False
    rounds: int = 0
    history: list = field(default_factory=list)
    planning_task: Any = field(default=None, repr=False)
    release: Any = None
    lift_checks: list = field(default_factory=list)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_samples(cls, task: LaydownTask, t, x, x_dot, x_ddot, l, l_dot, l_ddot,  # noqa: E741
                     control_rate_hz: float, **kw) -> "MotorProfile":
        """Build a profile from motor samples; angles and forces from geometry/dynamics."""
        from laydown_opt.model.constraints import slip_utilisation
        from laydown_opt.verify import evaluate_motion

        arrs = [np.asarray(a, float).copy() for a in (t, x, x_dot, x_ddot, l, l_dot, l_ddot)]
        ev = evaluate_motion(task.payload, task.crane.trolley_height, *arrs[1:])
        su = slip_utilisation(ev, task.payload.mu_static)
        return cls(task, *arrs, phi=ev["phi"], theta=ev["theta"], T=ev["T"], F_i=ev["F_i"],
                   F_j=ev["F_j"], slip_utilisation=su, control_rate_hz=float(control_rate_hz),
                   **kw)

    @classmethod
    def from_motion(cls, task: LaydownTask, samples: MotionSamples, control_rate_hz: float,
                    **kw) -> "MotorProfile":
        """:meth:`from_samples` of one :class:`~laydown_opt.motion.MotionSamples`."""
        return cls.from_samples(task, *MotionSamples.of(samples).arrays(),
                                control_rate_hz=control_rate_hz, **kw)

    # ------------------------------------------------------------------ access
    @property
    def samples(self) -> MotionSamples:
        """The commanded samples as the one motion-sample type (what the verifier
        replays)."""
        return MotionSamples(self.t, self.x, self.x_dot, self.x_ddot, self.l, self.l_dot,
                             self.l_ddot)

    @property
    def duration(self) -> float:
        """s, from the first to the last sample."""
        return float(self.t[-1] - self.t[0])

    @property
    def dt(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def verified(self) -> bool:
        """True when a verification of exactly these samples, for this task, passed."""
        v = self.verification
        ok = (v is not None and v.passed and v.digest == self.digest()
              and v.task_hash == self.task.task_hash())
        if ok and self.preposition is not None:
            ok = self.preposition.verified
        return bool(ok)

    @property
    def success(self) -> bool:
        """The one success flag: verified and, once the gate has run, released."""
        if self.release is not None:
            return bool(self.verified and self.release.success)
        return self.verified

    @property
    def released(self) -> bool:
        """True when the release gate let these commands out (possibly by override)."""
        return bool(self.release is not None and self.release.releasable and self.verified)

    @property
    def message(self) -> str:
        if self.release is not None and not self.release.success:
            return self.release.message
        if self.verification is None:
            return "not verified"
        return self.verification.message

    def digest(self) -> str:
        """SHA-256 (16 hex digits) of the commanded samples: ties a verification to them."""
        h = hashlib.sha256()
        for a in (self.t, self.x, self.x_dot, self.x_ddot, self.l, self.l_dot, self.l_ddot):
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        h.update(repr(float(self.control_rate_hz)).encode())
        return h.hexdigest()[:16]

    def motor_rpm(self) -> dict[str, np.ndarray]:
        """Motor speeds (rpm) of the axes whose ``[drives]`` diameter is given."""
        d = self.task.drives
        out: dict[str, np.ndarray] = {}
        if d is None:
            return out
        if d.trolley_wheel_diameter is not None:
            out["trolley_motor_rpm"] = (self.x_dot / (math.pi * d.trolley_wheel_diameter)
                                        * d.trolley_gear_ratio * 60.0)
        if d.hoist_drum_diameter is not None:
            out["hoist_motor_rpm"] = (self.l_dot * d.hoist_reeving_falls
                                      / (math.pi * d.hoist_drum_diameter)
                                      * d.hoist_gear_ratio * 60.0)
        return out

    def columns(self) -> list[str]:
        return PROFILE_COLUMNS + [c for c in RPM_COLUMNS if c in self.motor_rpm()]

    def table(self) -> np.ndarray:
        """(n, len(columns())) array in the order of :meth:`columns`."""
        cols = [self.t, self.x, self.x_dot, self.x_ddot, self.l, self.l_dot, self.l_ddot,
                np.degrees(self.phi), np.degrees(self.theta), self.T, self.F_i, self.F_j,
                self.slip_utilisation]
        rpm = self.motor_rpm()
        cols += [rpm[c] for c in RPM_COLUMNS if c in rpm]
        return np.column_stack(cols)

    def to_dict(self) -> dict:
        """Plain arrays and scalars (no pickles)."""
        keys = ["t", "x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot", "phi", "theta", "T",
                "F_i", "F_j", "slip_utilisation"]
        d = {k: np.asarray(getattr(self, k)).copy() for k in keys}
        d.update(control_rate_hz=self.control_rate_hz, kind=self.kind,
                 plan_status=self.plan_status, duration=self.duration,
                 verified=self.verified)
        return d

    # ------------------------------------------------------------------ export
    def _check_writable(self):
        rel = self.release
        if rel is not None and not rel.releasable:
            raise UnverifiedProfileError(
                f"refusing to write drive commands: the release gate rejected them "
                f"({rel.message})")
        for seg in ([self.preposition] if self.preposition is not None else []) + [self]:
            v = seg.verification
            what = f"the {seg.kind} segment"
            if v is None:
                raise UnverifiedProfileError(
                    f"refusing to write drive commands: {what} has not been verified "
                    "(call laydown_opt.verify.verify(profile, task) first)")
            if not v.passed:
                raise UnverifiedProfileError(
                    f"refusing to write drive commands: {what} failed verification: "
                    f"{v.message}")
            if v.digest != seg.digest():
                raise UnverifiedProfileError(
                    f"refusing to write drive commands: {what} was changed after it was "
                    "verified (sample digest mismatch); verify it again")
            if v.task_hash != seg.task.task_hash():
                raise UnverifiedProfileError(
                    f"refusing to write drive commands: {what} was verified against another "
                    f"task (hash {v.task_hash}, profile task {seg.task.task_hash()})")

    def metadata(self) -> dict[str, Any]:
        """The ``# key: value`` header of :meth:`to_csv` as a dict (values JSON-able)."""
        v = self.verification
        segs = []
        n0 = 0
        if self.preposition is not None:
            npre = len(self.preposition.t) - 1  # its last sample is the lay-down's first
            pre = self.preposition
            segs.append({"name": "preposition", "rows": [0, npre],
                         "t_start_s": float(pre.t[0]), "t_end_s": 0.0,
                         "start_state": pre.start_state,
                         "target_state": pre.target_state,
                         "attached": bool(pre.attached)})
            n0 = npre
        segs.append({"name": "laydown", "rows": [n0, n0 + len(self.t)],
                     "t_start_s": float(self.t[0]), "t_end_s": float(self.t[-1])})
        md: dict[str, Any] = {
            "format": FORMAT,
            "tool": f"laydown-opt {_version()}",
            "task_name": self.task.name,
            "task_hash": self.task.task_hash(),
            "task": self.task.to_dict(),
            "planner_status": self.plan_status,
            "plan_duration_s": self.plan_duration,
            "duration_s": self.duration,
            "control_rate_hz": self.control_rate_hz,
            "segments": segs,
        }
        rel = self.release
        if v is not None:
            # "verified" in the file means every check of the gate passed; a rigid replay
            # that passed while a gate check failed (an override) says so
            if rel is None:
                verdict = "passed" if v.passed else "failed"
            elif rel.success and v.passed:
                verdict = "passed"
            else:
                verdict = "override" if rel.override else "failed"
            md.update({
                "verification": verdict,
                "rigid_replay": "passed" if v.passed else "failed",
                "verification_message": v.message,
                "worst_margins": v.worst_table(),
                "stop_check": v.stop_summary(),
                "unsafe_stop_stretches": v.unsafe_stops,
                "sample_digest": v.digest,
            })
            if self.preposition is not None and self.preposition.verification is not None:
                pv = self.preposition.verification
                md["preposition_verification"] = "passed" if pv.passed else "failed"
                md["preposition_worst_margins"] = pv.worst_table()
        if rel is not None:
            md["release"] = rel.verdict
            md["release_checks"] = rel.checks_table()
            if rel.override:
                md["release_override"] = {"reason": rel.override, "failed_checks": [
                    c.name for c in rel.checks if not c.passed]}
        if self.lift_checks:  # crane and ground checks (laydown_opt.liftplan), same words
            from laydown_opt.liftplan import checks_metadata

            md.update(checks_metadata(self.lift_checks))
        if self.rounds:
            md["verify_rounds"] = self.rounds
        if self.planning_task is not None:
            pt = self.planning_task
            md["planning_task"] = {"margins": pt.to_dict()["margins"],
                                   "side_pull_deg": math.degrees(pt.limits.side_pull),
                                   "theta_margin_deg": math.degrees(pt.laydown.theta_margin)}
        md["units"] = ("SI: m, s, N; angles in deg; hoist_len is the cable length, positive "
                       "hoist_vel pays out; slip_utilisation = |F_i| / (mu_static F_j)")
        return md

    def to_csv(self, path: str | Path) -> Path:
        """Write the verified drive commands, atomically.

        Parameters
        ----------
        path : file path, or an existing directory (then ``motor_profile.csv`` inside it).

        Returns
        -------
        Path of the written file.

        Raises
        ------
        UnverifiedProfileError
            Before anything is written, when the profile (or its pre-positioning segment) has
            no passed verification of exactly these samples for this task.
        """
        from crane_core.io import atomic_write

        self._check_writable()
        path = Path(path)
        if path.is_dir():
            path = path / FILE_NAME
        table = self.table()
        if self.preposition is not None:
            pre = self.preposition.table()
            if pre.shape[1] != table.shape[1]:
                raise ValueError("pre-positioning and lay-down segments have different columns")
            table = np.vstack([pre[:-1], table])
        n_pre = 0 if self.preposition is None else len(self.preposition.t) - 1
        _require_finite_rpm(self, table, path.name, n_pre)
        lines = [f"# {k}: {json.dumps(v, sort_keys=True, default=_json_default)}"
                 if not isinstance(v, str) else f"# {k}: {v}"
                 for k, v in self.metadata().items()]
        buf = io.StringIO()
        np.savetxt(buf, table, delimiter=",", fmt="%.12g")
        # the only NaN left (checked above) are payload columns of a pre-positioning
        # move with the payload not yet on the hook: an empty cell, never "nan"
        text = ("\n".join(lines) + "\n" + ",".join(self.columns()) + "\n"
                + _NAN_CELL.sub("", buf.getvalue()))
        with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
            fh.write(with_content_digest(text))
        log.info("wrote %s (%d rows)", path, table.shape[0])
        return path


_NAN_CELL = re.compile(r"(?<![^,\n])nan(?![^,\n])")
PAYLOAD_COLUMNS = ["phi_deg", "theta_deg", "tension_N", "pivot_fi_N", "pivot_fj_N",
                   "slip_utilisation"]
"""Evaluated payload columns: empty (not applicable) in the rows of a pre-positioning move
whose payload is not yet on the hook; every other cell of the file is a finite number."""


def _require_finite_rpm(profile: MotorProfile, table, what: str, n_pre: int = 0) -> None:
    """Every column finite (payload columns of the first ``n_pre`` rows, a pre-positioning
    move, may be not applicable), and the motor speeds within ``[drives]``' maxima."""
    from crane_core.io import require_finite

    d = profile.task.drives
    limits = {} if d is None else {"hoist_motor_rpm": d.hoist_motor_max_rpm,
                                   "trolley_motor_rpm": d.trolley_motor_max_rpm}
    cols = profile.columns()
    cmd = [j for j, c in enumerate(cols) if c not in PAYLOAD_COLUMNS]
    pay = [j for j, c in enumerate(cols) if c in PAYLOAD_COLUMNS]
    require_finite([cols[j] for j in cmd], table[:, cmd], what, limits)
    require_finite([cols[j] for j in pay], table[n_pre:, pay], what)


# ----------------------------------------------------------------- release digest
DIGEST_KEY = "content_sha256"
"""Metadata key of the release digest: SHA-256 (hex) of every byte of the file but its own
line (the metadata with the task, its hash, the segments and the verification, the
column header and every sample), written last among the ``#`` lines at release."""


def with_content_digest(text: str) -> str:
    """``text`` (a whole profile file) with its :data:`DIGEST_KEY` line added after the
    other metadata lines."""
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    lines = text.splitlines(keepends=True)
    i = 0
    while i < len(lines) and lines[i].startswith("#"):
        i += 1
    return "".join(lines[:i]) + f"# {DIGEST_KEY}: {digest}\n" + "".join(lines[i:])


def content_digest_status(path: str | Path) -> tuple[str | None, str]:
    """``(recorded, computed)``: the release digest recorded in the file (None when it has
    none) and the digest of its bytes now.  They differ when the file was modified after
    release (samples, segments, task or verification metadata)."""
    raw = Path(path).read_bytes()
    key = f"# {DIGEST_KEY}: ".encode()
    recorded, kept = None, []
    for line in raw.splitlines(keepends=True):
        if line.startswith(key) and recorded is None:
            recorded = line[len(key):].strip().decode("ascii", "replace")
            continue
        kept.append(line)
    return recorded, hashlib.sha256(b"".join(kept)).hexdigest()


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


# ----------------------------------------------------------------- reader
@dataclass
class ProfileData:
    """Contents of a ``motor_profile.csv``: ``columns`` (name -> array) and ``metadata``.

    ``data["t_s"]`` indexes the columns; ``segment("laydown")`` slices one segment.
    """

    columns: dict[str, np.ndarray]
    metadata: dict[str, Any]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def names(self) -> list[str]:
        return list(self.columns)

    def segment(self, name: str) -> dict[str, np.ndarray]:
        for seg in self.metadata.get("segments", []):
            if seg["name"] == name:
                a, b = seg["rows"]
                return {k: v[a:b] for k, v in self.columns.items()}
        raise KeyError(f"no segment {name!r} in this profile (segments: "
                       f"{[s['name'] for s in self.metadata.get('segments', [])]})")

    def to_profile(self, task: LaydownTask | None = None) -> MotorProfile:
        """The file's commands as a :class:`MotorProfile` (unverified), to verify it again.

        ``task`` defaults to the task recorded in the metadata.  A pre-positioning segment
        becomes ``profile.preposition``.  The payload columns are recomputed.
        """
        from laydown_opt.config import task_from_dict

        md = self.metadata
        if task is None:
            if "task" not in md:
                raise ValueError("the file records no task; pass task=")
            task = task_from_dict(md["task"], name=str(md.get("task_name", "task")))
        rate = float(md.get("control_rate_hz", 0.0)) or 1.0 / float(
            np.median(np.diff(self.columns["t_s"])))
        segs = {s["name"]: s for s in md.get("segments", [])} or {
            "laydown": {"rows": [0, len(self.columns["t_s"])]}}

        def build(name, **kw):
            a, b = segs[name]["rows"]
            c = {k: v[a:b] for k, v in self.columns.items()}
            if name == "preposition":  # its last sample is the lay-down's first row
                c = {k: np.append(v, self.columns[k][b]) for k, v in c.items()}
            return MotorProfile.from_samples(
                task, c["t_s"], c["trolley_pos_m"], c["trolley_vel_mps"],
                c["trolley_acc_mps2"], c["hoist_len_m"], c["hoist_vel_mps"],
                c["hoist_acc_mps2"], rate, kind=name,
                plan_status=str(md.get("planner_status", "")),
                plan_duration=float(md.get("plan_duration_s", float("nan"))), **kw)

        prof = build("laydown")
        if "preposition" in segs:
            sg = segs["preposition"]
            prof.preposition = build("preposition",
                                     start_state=sg.get("start_state") or {},
                                     target_state=sg.get("target_state") or {},
                                     attached=bool(sg.get("attached", False)))
        return prof


def read_profile_csv(path: str | Path) -> ProfileData:
    """Read a ``motor_profile.csv`` (or ``plan.csv``) written by laydown-opt.

    Metadata values are JSON-decoded where they are JSON, else kept as strings.
    """
    path = Path(path)
    if path.is_dir():
        path = path / FILE_NAME
    meta: dict[str, Any] = {}
    header = None
    n_head = 0
    with path.open("r", encoding="utf-8") as fh:
        for line in fh:
            n_head += 1
            if line.startswith("#"):
                body = line[1:].strip()
                if ": " in body:
                    k, v = body.split(": ", 1)
                    try:
                        meta[k.strip()] = json.loads(v)
                    except json.JSONDecodeError:
                        meta[k.strip()] = v
                continue
            header = [c.strip() for c in line.strip().split(",")]
            break
    if header is None:
        raise ValueError(f"{path}: no column header line found")
    data = np.genfromtxt(path, delimiter=",", skip_header=n_head, ndmin=2)  # empty: NaN
    if data.size and data.shape[1] != len(header):
        raise ValueError(f"{path}: {data.shape[1]} values per row but {len(header)} columns")
    cols = {name: (data[:, i].copy() if data.size else np.zeros(0))
            for i, name in enumerate(header)}
    return ProfileData(cols, meta)


# ----------------------------------------------------------------- verified loop

"""Independent 3-D lift-off cross-check: a liftoff.spatial scenario rebuilt in MuJoCo
(issue 15, item 4), mirroring benchmarks/crosscheck_mujoco.py (the 2-D cross-check).

The same :class:`liftoff.spatial.Lift3DScenario` is built as a MuJoCo model and simulated
next to the CasADi/CVODES model; both are scored with the same metric code
(:meth:`liftoff.spatial.Lift3DResult.metrics`, plus the clearance-based lift-off and the
touch-down episodes of the 2-D cross-check, applied to both).  Nothing is tuned to make
the numbers match.

MuJoCo model (Z up; liftoff's (x, y, z) is MuJoCo's (x, -z, y), a proper rotation):

* payload: a free body (6 DOF, MuJoCo's own quaternion), mass and the full inertia
  tensor mapped to MuJoCo's axes; contact only through four small spheres whose lowest
  points are the bottom corners;
* hook: point mass on a body with two hinges at the trolley pulley (the Cardan angles
  phi about liftoff's z, then chi about the turned -x: the same parametrisation as
  liftoff, with K_pulley, C_pulley as joint stiffness/damping) and a slide joint along
  the rope driven by a stiff position actuator following liftoff's hoist schedule;
* sling legs: spatial tendons with a dead band [0, l0] (the spring only pulls), the
  damper switched on only while the leg is longer than l0 (once per step);
* ground: a plane; four explicit contact pairs (condim 3: friction in the ground plane,
  elliptic cone), solref in direct form calibrated per corner as in 2-D
  (docs/crosscheck.md: K [N/m] = k / (d A + (1 - d) A_d));
* friction ``matched``: once per step each corner's friction coefficient is set to the
  Stribeck envelope of its slip speed and its damper is switched off while it moves up
  (liftoff's one-way damper).  ``native``: MuJoCo's Coulomb friction with mu_s.

    python benchmarks/crosscheck_mujoco3d.py              # diagonal example, 30 s
    python benchmarks/crosscheck_mujoco3d.py --variants native matched

Needs ``mujoco`` (``pip install mujoco``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from liftoff.spatial import Lift3DResult, Lift3DScenario, load_scenario3d, simulate3d  # noqa: E402
from liftoff.spatial.dynamics import initial_geometry, hoist_schedule, leg_names  # noqa: E402
from liftoff.spatial.params import CORNER_NAMES  # noqa: E402
from benchmarks.crosscheck_mujoco import (  # noqa: E402  (the one owner of the set-up)
    CORNER_RADIUS, EPISODE_GAP_S, FRICTION_RATE_DT, G, HOIST_KP, IMPEDANCE, LIFT_CLEARANCE,
    VARIANTS, calibrate_rows, contact_free_from, episode_list, output_grid, pair_attributes,
    sampled_steps, stribeck_mu)
from benchmarks.crosscheck_mujoco import _need_mujoco as _need_mujoco2d  # noqa: E402
from benchmarks.crosscheck_mujoco import hoist_length as _hoist_length  # noqa: E402

M = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])   # liftoff -> MuJoCo coordinates


def _need_mujoco():
    return _need_mujoco2d("crosscheck_mujoco3d.py")


def _v(a):
    return " ".join(f"{float(x):.9g}" for x in a)


def hoist_length(sc: Lift3DScenario):
    """L(t) of the 3-D hoist schedule (the 2-D cross-check's function) and L0."""
    return _hoist_length(sc, hoist_schedule)


def mjcf(sc: Lift3DScenario, dt, k_dir, b_dir, tc_fric) -> str:
    p, rg, hk, cr = sc.payload, sc.rigging, sc.hook, sc.crane
    J = M @ p.inertia_matrix @ M.T
    (k1, c1), (k2, c2) = cr.axis_pulley()
    r = CORNER_RADIUS
    sph = f'type="sphere" size="{r}" contype="0" conaffinity="0"'
    pair = pair_attributes(sc.friction.mu_static, k_dir, b_dir, tc_fric)
    corners = "\n".join(
        f'      <geom name="c_{c}" pos="{_v(M @ (b + [0, r, 0]))}" {sph}/>'
        for c, b in zip(CORNER_NAMES, p.corners()))
    sites = "\n".join(
        f'      <site name="att_{j}" pos="{_v(M @ np.array([a, p.height / 2, b]))}"/>'
        for j, (a, b) in zip(leg_names(rg.legs), rg.attachments()))
    pairs = "\n".join(f'    <pair geom1="ground" geom2="c_{c}" {pair}/>' for c in CORNER_NAMES)
    tendons = "\n".join(
        f'    <spatial name="leg_{j}" stiffness="{rg.stiffness}" damping="{rg.damping}" '
        f'springlength="0 {rg.length}"><site site="hook_pt"/><site site="att_{j}"/></spatial>'
        for j in leg_names(rg.legs))
    box = M @ np.array([p.width, p.height, p.depth]) / 2
    kv = 2 * math.sqrt(HOIST_KP * hk.mass)
    return f"""
<mujoco model="liftoff3d_crosscheck">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{dt}" gravity="0 0 {-G}" integrator="Euler" cone="elliptic" impratio="1"/>
  <worldbody>
    <geom name="ground" type="plane" size="50 50 0.1" friction="0 0 0"/>
    <body name="hook" pos="0 0 {cr.trolley_height}">
      <joint name="phi" type="hinge" axis="0 -1 0" stiffness="{k1}" damping="{c1}"/>
      <joint name="chi" type="hinge" axis="-1 0 0" stiffness="{k2}" damping="{c2}"/>
      <joint name="hoist" type="slide" axis="0 0 -1"/>
      <inertial pos="0 0 0" mass="{hk.mass}" diaginertia="1e-6 1e-6 1e-6"/>
      <site name="hook_pt" pos="0 0 0"/>
    </body>
    <body name="payload" pos="0 0 1">
      <freejoint name="free"/>
      <inertial pos="0 0 0" mass="{p.mass}"
                fullinertia="{J[0, 0]} {J[1, 1]} {J[2, 2]} {J[0, 1]} {J[0, 2]} {J[1, 2]}"/>
      <geom name="box" type="box" size="{_v(np.abs(box))}" contype="0" conaffinity="0" mass="0"/>
{corners}
{sites}
    </body>
  </worldbody>
  <contact>
{pairs}
  </contact>
  <tendon>
{tendons}
  </tendon>
  <actuator>
    <position name="hoist" joint="hoist" kp="{HOIST_KP}" kv="{kv:.6g}"/>
  </actuator>
</mujoco>
"""


def _quat_mul(a, b):
    aw, av, bw, bv = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[aw * bw - av @ bv], aw * bv + bw * av + np.cross(av, bv)])


# quaternion of the frame change M (liftoff -> MuJoCo): a rotation by +90 deg about x
QM = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0])
QMi = QM * np.array([1, -1, -1, -1])


def _rot(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class MujocoLift3D:
    """The scenario in MuJoCo; :meth:`run` returns a :class:`Lift3DResult`."""

    def __init__(self, sc: Lift3DScenario, variant="matched", dt=2e-4):
        if sc.control.active or sc.travel.active:
            raise ValueError("the MuJoCo model has a fixed trolley")
        self.mj = _need_mujoco()
        self.sc, self.variant, self.dt = sc, variant, dt
        self.k_dir, self.b_dir, self.tc = self._calibrate()
        self.model = self.mj.MjModel.from_xml_string(mjcf(sc, dt, self.k_dir, self.b_dir,
                                                          self.tc))
        self.data = self.mj.MjData(self.model)

    def _qadr(self, m, name):
        return m.jnt_qposadr[self.mj.mj_name2id(m, self.mj.mjtObj.mjOBJ_JOINT, name)]

    def _set_pose(self, m, d, y):
        sc = self.sc
        _, L0, phi0, chi0, _ = initial_geometry(sc)
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        a = self._qadr(m, "free")
        d.qpos[a:a + 3] = M @ np.array([-sc.offset[0], y, -sc.offset[1]])
        qy = np.array([math.cos(sc.initial_yaw / 2), 0, math.sin(sc.initial_yaw / 2), 0])
        d.qpos[a + 3:a + 7] = _quat_mul(_quat_mul(QM, qy), QMi)
        d.qpos[self._qadr(m, "phi")] = phi0
        d.qpos[self._qadr(m, "chi")] = chi0
        d.qpos[self._qadr(m, "hoist")] = L0
        d.ctrl[:] = L0

    def _calibrate(self):
        """Direct-form solref per corner as in the 2-D cross-check (docs/crosscheck.md)."""
        mj, sc, p = self.mj, self.sc, self.sc.payload
        probe = mj.MjModel.from_xml_string(mjcf(sc, self.dt, 1.0, 1.0, 1.0))
        d = mj.MjData(probe)
        y0 = initial_geometry(sc)[0]
        self._set_pose(probe, d, y0 - 1e-3)
        mj.mj_forward(probe, d)
        rows = [d.contact[k].efc_address for k in range(d.ncon)]
        if len(rows) != 4:
            raise RuntimeError(f"calibration probe: {len(rows)} contacts, expected 4")
        Jinv = np.linalg.inv(p.inertia_matrix)
        b = p.corners()[0]
        rn = np.cross(b, [0.0, 1.0, 0.0])
        A = 1.0 / p.mass + rn @ Jinv @ rn
        rt = np.cross(b, [1.0, 0.0, 0.0])
        A_t = 1.0 / p.mass + rt @ Jinv @ rt
        return calibrate_rows(d, rows, IMPEDANCE, A, A_t, FRICTION_RATE_DT, self.dt,
                              sc.ground)[:3]

    def run(self, t_end: float, rate_hz: float = 1000.0, settle: float = 1.5) -> Lift3DResult:
        mj, m, d, sc = self.mj, self.model, self.data, self.sc
        p, fr, rg = sc.payload, sc.friction, sc.rigging
        Lfun, L0 = hoist_length(sc)
        self._set_pose(m, d, initial_geometry(sc)[0])
        mj.mj_forward(m, d)
        a = self._qadr(m, "free")
        body = p.corners()
        legs = leg_names(rg.legs)
        cgeom = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, f"c_{c}") for c in CORNER_NAMES]
        matched = self.variant == "matched"
        buf = np.zeros(6)

        def corner_kin():
            R = M.T @ _rot(d.qpos[a + 3:a + 7]) @ M
            r = M.T @ d.qpos[a:a + 3]
            v = M.T @ d.qvel[a:a + 3]
            w = M.T @ (_rot(d.qpos[a + 3:a + 7]) @ d.qvel[a + 3:a + 6])   # world omega
            out = []
            for bb in body:
                arm = R @ bb
                out.append((r + arm, v + np.cross(w, arm)))
            return R, r, out

        def step():
            if matched:
                _, _, ck = corner_kin()
                for i, (_, vel) in enumerate(ck):
                    s = math.hypot(vel[0], vel[2])
                    m.pair_friction[i, :2] = stribeck_mu(fr, s)
                    m.pair_solref[i, 1] = -self.b_dir if vel[1] < 0.0 else 0.0
            for i in range(rg.legs):
                m.tendon_damping[i] = rg.damping if d.ten_length[i] > rg.length else 0.0
            mj.mj_step(m, d)

        t_wall = time.perf_counter()
        for _ in range(int(round(settle / self.dt))):
            step()
        every, n_out, t = output_grid(t_end, rate_hz, self.dt)
        names = ["payload_x", "payload_y", "payload_z", "roll", "pitch", "yaw", "quat_norm",
                 "hook_x", "hook_y", "hook_z", "hoist_angle", "hoist_tension", "trolley_x",
                 "trolley_z", "trolley_vx", "trolley_vz"]
        names += [f"corner_{c}_{k}" for c in CORNER_NAMES for k in "xyz"]
        names += [f"normal_{c}" for c in CORNER_NAMES] + [f"sling_{j}" for j in legs]
        cols = {k: np.zeros(n_out + 1) for k in names}
        S = np.zeros((n_out + 1, 7))

        def record(i):
            mj.mj_forward(m, d)
            R, r, ck = corner_kin()
            q = _quat_mul(_quat_mul(QMi, d.qpos[a + 3:a + 7]), QM)
            S[i, :3], S[i, 3:7] = r, q / np.linalg.norm(q)
            row = {"payload_x": r[0], "payload_y": r[1], "payload_z": r[2],
                   "pitch": math.asin(max(-1.0, min(1.0, R[1, 0]))),
                   "roll": math.atan2(-R[1, 2], R[1, 1]), "yaw": math.atan2(-R[2, 0], R[0, 0]),
                   "quat_norm": 1.0, "trolley_x": 0.0, "trolley_z": 0.0, "trolley_vx": 0.0,
                   "trolley_vz": 0.0, "hoist_tension": -float(d.actuator_force[0])}
            hp = M.T @ d.site_xpos[mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, "hook_pt")]
            row.update({"hook_x": hp[0], "hook_y": hp[1], "hook_z": hp[2]})
            H = sc.crane.trolley_height
            row["hoist_angle"] = math.acos(max(-1.0, min(1.0, (H - hp[1])
                                                          / np.linalg.norm(hp - [0, H, 0]))))
            for c, (pos, _) in zip(CORNER_NAMES, ck):
                for j, k in enumerate("xyz"):
                    row[f"corner_{c}_{k}"] = pos[j]
            fn = dict.fromkeys(cgeom, 0.0)
            for kc in range(d.ncon):
                con = d.contact[kc]
                g = con.geom2 if con.geom2 in fn else con.geom1
                if g in fn:
                    mj.mj_contactForce(m, d, kc, buf)
                    fn[g] += buf[0]
            for c, g in zip(CORNER_NAMES, cgeom):
                row[f"normal_{c}"] = fn[g]
            for li, j in enumerate(legs):
                st = d.ten_length[li] - rg.length
                row[f"sling_{j}"] = (max(0.0, rg.stiffness * st + rg.damping * d.ten_velocity[li])
                                     if st > 0 else 0.0)
            for k, val in row.items():
                cols[k][i] = val

        sampled_steps(d, n_out, every, self.dt, Lfun, step, record)
        wall = time.perf_counter() - t_wall
        return Lift3DResult(scenario=sc, t=t, states=S, series=cols,
                            method=f"mujoco-{self.variant}", wall_time=wall,
                            success=bool(np.isfinite(S).all()))


# ----------------------------------------------------------------- comparison
def clear_liftoff(res, clearance=LIFT_CLEARANCE):
    """First time all four corners stay >= ``clearance`` above the ground for 50 ms
    (the 2-D cross-check's rule, :func:`contact_free_from`)."""
    h = np.min([res[f"corner_{c}_y"] for c in CORNER_NAMES], axis=0) - clearance
    return contact_free_from(res.t, h)


def episodes(res, tl, gap=EPISODE_GAP_S):
    """Touch-down episodes after ``tl`` in time order: [(t, corner)], touch-downs of one
    corner less than ``gap`` apart merged (the 2-D cross-check's :func:`episode_list`)."""
    return episode_list(res, tl, gap)


def row_of(res) -> dict:
    m = res.metrics()
    tc = clear_liftoff(res)
    i = res.t.size - 1 if tc is None else min(int(np.searchsorted(res.t, tc)), res.t.size - 1)
    dx = res["payload_x"][i] - res["payload_x"][0]
    dz = res["payload_z"][i] - res["payload_z"][0]
    s = res.t >= (tc if tc is not None else res.t[-1])
    swing = float(np.max(np.hypot(res["payload_x"][s], res["payload_z"][s]))) if tc else None
    ep = episodes(res, tc)
    return {"lift": m["liftoff_time_s"], "lift_clear": tc,
            "slide_x": dx, "slide_z": dz, "slide": math.hypot(dx, dz),
            "dir": math.degrees(math.atan2(dz, dx)),
            "yaw": math.degrees(res["yaw"][i] - res["yaw"][0]),
            "swing": swing, "impacts": m["impacts_after_liftoff"]["total"],
            "episodes": len(ep), "sequence": " ".join(c for _, c in ep[:10]),
            "last": m["last_contact_time_s"], "wall": res.wall_time}


COLS = (("lift_clear", "lift-off s (0.1 mm)", ".3f"), ("lift", "lift-off s (h<=0)", ".3f"),
        ("slide_x", "slide x m", ".3f"), ("slide_z", "slide z m", ".3f"),
        ("dir", "slide dir deg", ".2f"), ("yaw", "yaw at lift-off deg", ".3f"),
        ("swing", "swing m", ".3f"), ("impacts", "impacts", "d"),
        ("episodes", "touch-down episodes", "d"), ("last", "last contact s", ".2f"),
        ("wall", "wall s", ".2f"))


def _f(v, spec):
    if v is None:
        return "-"
    return format(int(v), "d") if spec == "d" else format(v, spec)


def table(rows: dict) -> str:
    head = ["model"] + [h for _, h, _ in COLS]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    ref = rows["liftoff"]
    for name, r in rows.items():
        out.append("| " + " | ".join([name] + [_f(r[k], f) for k, _, f in COLS]) + " |")
        if name != "liftoff":
            cells = [f"{name} - liftoff"]
            for k, _, f in COLS:
                a, b = r[k], ref[k]
                cells.append("-" if a is None or b is None or k == "wall" else
                             (format(int(a - b), "+d") if f == "d" else format(a - b, "+" + f)))
            out.append("| " + " | ".join(cells) + " |")
    seq = ["", "Touch-down episodes after lift-off (first 10, corners cp/cm/dp/dm):"]
    seq += [f"  {name:16s} {r['sequence']}" for name, r in rows.items()]
    return "\n".join(out + seq)


def compare(sc: Lift3DScenario, t_end: float, variants, dt: float) -> dict:
    rows = {"liftoff": row_of(simulate3d(sc, t_end, 1000.0))}
    for v in variants:
        rows[f"mujoco-{v}"] = row_of(MujocoLift3D(sc, v, dt).run(t_end, 1000.0))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", type=Path, default=ROOT / "examples" / "liftoff_diagonal.toml")
    ap.add_argument("--t-end", type=float, default=30.0)
    ap.add_argument("--dt", type=float, default=2e-4, help="MuJoCo time step, s")
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    args = ap.parse_args(argv)
    import mujoco

    sc = load_scenario3d(args.config)
    print(f"MuJoCo {mujoco.__version__}, {args.config.name}, offset {list(sc.offset)} m, "
          f"{args.t_end:g} s, MuJoCo dt {args.dt * 1e3:g} ms")
    print(table(compare(sc, args.t_end, args.variants, args.dt)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

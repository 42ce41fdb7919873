"""Independent lift-off cross-check: the liftoff scenario rebuilt in MuJoCo (issue 7, item 3).

The same :class:`liftoff.LiftScenario` (payload, sling, hook, crane, hoist, ground and
friction values) is built as a planar MuJoCo model and simulated next to the liftoff
(CasADi/CVODES) model for several offsets and hoist speeds; both are scored with the
same metric code (:meth:`liftoff.LiftResult.metrics`, plus three threshold variants
defined here and applied to both) and the table prints both and their differences.
The two engines differ in their contact laws, so the table is a report of agreement,
not a fit: nothing is tuned to make the numbers match.

MuJoCo model (x-z plane, z up; liftoff's y is MuJoCo's z):

* payload: one body on three joints (slide x, slide z, hinge about -y, so the tilt has
  liftoff's sign), mass, inertia about y and size from the scenario; contact only
  through two small spheres whose lowest points are the bottom corners C and D;
* hook: point mass on a body with a hinge at the trolley pulley (axis -y, so the angle
  is liftoff's phi; joint stiffness/damping = K_pulley, C_pulley) and a slide joint
  along the cable (the hoist length L), driven by a stiff position actuator
  (kp = 1e7 N/m) whose set-point follows liftoff's hoist schedule (same ramps);
* sling legs: spatial tendons hook -> top attachment points with Table 1 stiffness in
  N/m and a dead band [0, l0] on the spring length, so the spring only pulls; the
  tendon damper (bilateral in MuJoCo) is switched on only while the leg is longer than
  l0, checked once per step;
* ground: a plane; two explicit contact pairs (ground-corner) with condim 3, elliptic
  cone, impratio 1, solref in direct (-stiffness, -damping) form and a constant, small
  impedance (solimp dmin = dmax = 0.01), which makes each normal row a per-corner
  spring-damper in N/m (Table 1's K_ground, C_ground); solreffriction sets the friction
  rows' velocity gain (FRICTION_RATE_DT), the trade-off between creep while stuck and
  chatter while sliding; see docs/crosscheck.md for the calibration;
* friction, two variants:
  ``native``  MuJoCo's Coulomb friction with one coefficient mu_s and its two-way
              contact damper (clipped at zero force, as every MuJoCo contact);
  ``matched`` the same contact, but once per step the corner's friction coefficient
              is set to the Stribeck envelope mu(v) of its slip speed and the contact
              damper is switched off while the corner moves up (liftoff's one-way
              damper, eq. 4).  Friction stays MuJoCo's (true stiction from the
              constraint solver, no tanh regularisation).

Start: the liftoff rigid initial pose (hook above the payload's centre, legs at l0,
payload at m g / (2 K) penetration), then ``--settle`` seconds in MuJoCo with the hoist
held, then t = 0 and the hoist schedule.

    python benchmarks/crosscheck_mujoco.py            # 4 offsets x 2 hoist speeds, 30 s
    python benchmarks/crosscheck_mujoco.py --quick    # 2 offsets x 1 speed, matched only
    python benchmarks/crosscheck_mujoco.py --sensitivity   # paper case, MuJoCo settings

Needs ``mujoco`` (``pip install mujoco``, the ``bench`` extra of pyproject.toml).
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

from liftoff import LiftResult, LiftScenario, load_scenario, simulate  # noqa: E402
from liftoff.dynamics import OUTPUT_NAMES, hoist_schedule  # noqa: E402
from liftoff.result import LIFTOFF_HOLD_S  # noqa: E402

G = 9.81
CORNER_RADIUS = 0.002          # m, contact spheres at the bottom corners
IMPEDANCE = 0.01               # solimp dmin = dmax: small, so each row acts as a spring
HOIST_KP = 1.0e7               # N/m, hoist position actuator (rigid cable in liftoff)
IMPRATIO = 1.0                 # friction rows as soft as normal ones (stiffer: sliding
                               # inflates the normal force, see docs/crosscheck.md)
VARIANTS = ("native", "matched")
INTEGRATOR = "Euler"           # semi-implicit Euler; implicitfast's dt * D added to the mass
                               # matrix (stiff sling/hoist dampers) lengthens the swing 5 %


def _need_mujoco(script: str = "crosscheck_mujoco.py"):
    try:
        import mujoco
    except ImportError:                                   # pragma: no cover
        sys.exit(f"{script} needs MuJoCo: /work/venv/bin/pip install mujoco "
                 "(or pip install -e '.[bench]')")
    return mujoco


# ----------------------------------------------------------------- hoist schedule
def hoist_length(sc: LiftScenario, schedule=hoist_schedule):
    """L(t) of liftoff's trapezoidal hoist schedule, as a numpy function, and L0.
    ``schedule(sc) -> (L0, L_stop, t_ramp, v_peak, t_stop)``: the 2-D model's
    :func:`liftoff.dynamics.hoist_schedule` or the 3-D one."""
    L0, L_stop, tr, vp, ts = schedule(sc)
    a = vp / tr if tr > 0 else 0.0

    def L(t: float) -> float:
        if vp == 0.0 or t <= 0.0:
            return L0
        if t < tr:
            s = 0.5 * a * t * t
        elif t < ts - tr:
            s = 0.5 * a * tr * tr + vp * (t - tr)
        elif t < ts:
            s = (L0 - L_stop) - 0.5 * a * (ts - t) ** 2
        else:
            s = L0 - L_stop
        return L0 - s

    return L, L0


def rigid_start(sc: LiftScenario):
    """Rigid initial pose (as in liftoff): payload centre height, hook position, L0, phi0."""
    p, H = sc.payload, sc.crane.trolley_height
    pen = sc.weight / (2.0 * sc.ground.stiffness)
    y0 = p.height / 2 - pen
    y_hook = p.height - pen + math.sqrt(sc.rigging.length ** 2 - p.attach_half_span ** 2)
    L0 = math.hypot(sc.offset, H - y_hook)
    phi0 = math.atan2(-sc.offset, H - y_hook)
    return y0, L0, phi0


# ----------------------------------------------------------------- MJCF
FRICTION_RATE_DT = 0.05        # friction rows: velocity-damping rate x dt (see docs/crosscheck.md)
EPISODE_GAP_S = 0.5            # touch-downs closer than this are one episode (swing: 3.9 s)
LIFT_CLEARANCE = 1e-4          # m, "robust" lift-off: both corners this high for 50 ms


def pair_attributes(mu: float, k_dir: float, b_dir: float, tc_fric: float,
                    impedance: float = IMPEDANCE) -> str:
    """Attributes of a ground-corner contact pair (2-D and 3-D cross-checks): friction in
    the ground plane (condim 3), direct-form solref, friction time constant, impedance."""
    imp = f"{impedance} {impedance} 0.001 0.5 2"
    return (f'condim="3" friction="{mu} {mu} 0 0 0" solref="{-k_dir:.9g} {-b_dir:.9g}" '
            f'solreffriction="{tc_fric:.6g} 1" solimp="{imp}"')


def calibrate_rows(d, normal_rows, impedance: float, A: float, A_t: float,
                   friction_rate: float, dt: float, ground):
    """Direct-form contact parameters ``(k_dir, b_dir, tc_fric, A_d)`` from a probe's
    contact rows (see the comment of :meth:`MujocoLift._calibrate`; docs/crosscheck.md):
    ``A``, ``A_t`` exact inverse inertias of a corner's normal and friction rows."""
    # R = (1 - d) / d * A_d  ->  A_d, whatever MuJoCo's diagonal approximation is
    A_d = float(np.mean(d.efc_R[normal_rows])) * impedance / (1.0 - impedance)
    eff = impedance * A + (1.0 - impedance) * A_d
    R_t = float(np.mean(d.efc_R[[i + 1 for i in normal_rows]]))
    b_f = friction_rate / (dt * A_t / (A_t + R_t))
    return ground.stiffness * eff, ground.damping * eff, 2.0 / (impedance * b_f), A_d


def stribeck_mu(fr, slip: float) -> float:
    """The matched variant's friction coefficient at slip speed ``slip`` (the Stribeck
    envelope of liftoff's regularised law), set on a contact pair once per step."""
    return fr.mu_kinetic + (fr.mu_static - fr.mu_kinetic) * math.exp(-slip / fr.stribeck_velocity)


def output_grid(t_end: float, rate_hz: float, dt: float):
    """``(every, n_out, t)``: MuJoCo steps per output sample, number of output intervals,
    and the output times."""
    every = max(1, int(round(1.0 / (rate_hz * dt))))
    n_out = int(round(t_end / (every * dt)))
    return every, n_out, np.arange(n_out + 1) * every * dt


def sampled_steps(d, n_out: int, every: int, dt: float, Lfun, step, record) -> None:
    """``record(i)`` at each of the ``n_out + 1`` output samples and ``every`` calls of
    ``step()`` between two, the hoist actuator following ``Lfun`` (liftoff's schedule,
    from t = 0 at the first sample)."""
    k_step = 0
    for i in range(n_out + 1):
        record(i)
        if i == n_out:
            break
        for _ in range(every):
            d.ctrl[0] = Lfun(k_step * dt)
            step()
            k_step += 1


def mjcf(sc: LiftScenario, dt: float, k_dir: float, b_dir: float, tc_fric: float,
         impedance: float = IMPEDANCE, integrator: str = "Euler") -> str:
    """Planar MJCF of the scenario.  ``k_dir``, ``b_dir``: direct-form contact solref;
    ``tc_fric``: time constant of the friction rows (solreffriction)."""
    p, rg, hk, cr = sc.payload, sc.rigging, sc.hook, sc.crane
    w2, h2, a, r = p.width / 2, p.height / 2, p.attach_half_span, CORNER_RADIUS
    hook_kv = 2.0 * math.sqrt(HOIST_KP * hk.mass)
    sphere = 'type="sphere" size="%g" contype="0" conaffinity="0"' % r
    pair = pair_attributes(sc.friction.mu_static, k_dir, b_dir, tc_fric, impedance)
    return f"""
<mujoco model="liftoff_crosscheck">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{dt}" gravity="0 0 {-G}" integrator="{integrator}" cone="elliptic"
          impratio="{IMPRATIO}"/>
  <worldbody>
    <geom name="ground" type="plane" size="50 1 0.1" friction="0 0 0"/>
    <site name="trolley" pos="0 0 {cr.trolley_height}"/>
    <body name="hook" pos="0 0 {cr.trolley_height}">
      <joint name="phi" type="hinge" axis="0 -1 0" stiffness="{cr.pulley_stiffness}"
             damping="{cr.pulley_damping}"/>
      <joint name="hoist" type="slide" axis="0 0 -1"/>
      <inertial pos="0 0 0" mass="{hk.mass}" diaginertia="1e-6 1e-6 1e-6"/>
      <site name="hook_pt" pos="0 0 0"/>
    </body>
    <body name="payload" pos="0 0 0">
      <joint name="px" type="slide" axis="1 0 0"/>
      <joint name="pz" type="slide" axis="0 0 1"/>
      <joint name="pa" type="hinge" axis="0 -1 0"/>
      <inertial pos="0 0 0" mass="{p.mass}"
                diaginertia="{p.inertia} {p.inertia} {p.inertia}"/>
      <geom name="box" type="box" size="{w2} 0.05 {h2}" contype="0" conaffinity="0"
            mass="0"/>
      <geom name="corner_c" pos="{w2} 0 {-h2 + r}" {sphere}/>
      <geom name="corner_d" pos="{-w2} 0 {-h2 + r}" {sphere}/>
      <site name="att1" pos="{a} 0 {h2}"/>
      <site name="att2" pos="{-a} 0 {h2}"/>
    </body>
  </worldbody>
  <contact>
    <pair name="ground_c" geom1="ground" geom2="corner_c" {pair}/>
    <pair name="ground_d" geom1="ground" geom2="corner_d" {pair}/>
  </contact>
  <tendon>
    <spatial name="leg1" stiffness="{rg.stiffness}" damping="{rg.damping}"
             springlength="0 {rg.length}">
      <site site="hook_pt"/><site site="att1"/>
    </spatial>
    <spatial name="leg2" stiffness="{rg.stiffness}" damping="{rg.damping}"
             springlength="0 {rg.length}">
      <site site="hook_pt"/><site site="att2"/>
    </spatial>
  </tendon>
  <actuator>
    <position name="hoist" joint="hoist" kp="{HOIST_KP}" kv="{hook_kv:.6g}"/>
  </actuator>
</mujoco>
"""


class MujocoLift:
    """The scenario in MuJoCo; :meth:`run` returns a :class:`liftoff.LiftResult`."""

    def __init__(self, sc: LiftScenario, variant: str = "matched", dt: float = 2e-4,
                 impedance: float = IMPEDANCE, friction_rate: float = FRICTION_RATE_DT,
                 integrator: str = INTEGRATOR):
        if variant not in VARIANTS:
            raise ValueError(f"variant {variant!r} not in {VARIANTS}")
        if sc.hook.stiffness or sc.hook.damping:
            raise ValueError("the MuJoCo model has no hook phantom spring/damper "
                             "(Table 1 sets both to 0)")
        if sc.control.active:
            raise ValueError("the MuJoCo model has a fixed trolley (control.mode = none)")
        self.mj = _need_mujoco()
        self.sc, self.variant, self.dt = sc, variant, dt
        self.impedance, self.friction_rate, self.integrator = impedance, friction_rate, integrator
        self.k_dir, self.b_dir, self.tc_fric = self._calibrate()
        self.model = self.mj.MjModel.from_xml_string(mjcf(sc, dt, self.k_dir, self.b_dir,
                                                          self.tc_fric, impedance,
                                                          integrator))
        self.data = self.mj.MjData(self.model)
        self._ids()

    # Direct-form solref so that one contact row is a spring K_ground [N/m] and a
    # damper C_ground [N s/m] (see docs/crosscheck.md): with impedance d, MuJoCo's row
    # force is f = (aref - a0) / (A + R), aref = -(b/d) v - (k/d) r, R = (1-d)/d A_d,
    # so K [N/m] = k / (d A + (1-d) A_d).  A: exact inverse inertia of the normal row at a
    # corner, A_d: MuJoCo's diagonal approximation of it (read from a probe model).
    #
    # Friction rows: MuJoCo's reference acceleration is -b_f v with b_f = 2 / (d tc); the
    # row's velocity then decays by b_f A_t / (A_t + R_t) per second.  tc is chosen so that
    # this rate times dt is FRICTION_RATE_DT: a stuck corner creeps at about
    # a0 dt / FRICTION_RATE_DT (a0: the tangential acceleration the load would cause).
    def _calibrate(self):
        mj, sc, p = self.mj, self.sc, self.sc.payload
        dimp = self.impedance
        probe = mj.MjModel.from_xml_string(mjcf(sc, self.dt, 1.0, 1.0, 1.0, dimp))
        d = mj.MjData(probe)
        y0, L0, phi0 = rigid_start(sc)
        self._set_pose(probe, d, y0 - 1e-3, L0, phi0)
        mj.mj_forward(probe, d)
        normal_rows = [d.contact[k].efc_address for k in range(d.ncon)]
        if len(normal_rows) != 2:
            raise RuntimeError(f"calibration probe: {len(normal_rows)} contacts, expected 2")
        A = 1.0 / p.mass + (p.width / 2) ** 2 / p.inertia
        A_t = 1.0 / p.mass + (p.height / 2) ** 2 / p.inertia
        k_dir, b_dir, tc, A_d = calibrate_rows(d, normal_rows, dimp, A, A_t,
                                               self.friction_rate, self.dt, sc.ground)
        self.A_exact, self.A_diag = A, A_d
        return k_dir, b_dir, tc

    def _ids(self):
        mj, m = self.mj, self.model
        j = lambda n: m.jnt_qposadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, n)]  # noqa: E731
        self.q = {n: j(n) for n in ("phi", "hoist", "px", "pz", "pa")}
        self.v = {n: m.jnt_dofadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, n)]
                  for n in ("phi", "hoist", "px", "pz", "pa")}
        self.g_c = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, "corner_c")
        self.g_d = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, "corner_d")

    def _set_pose(self, m, d, y, L, phi):
        mj = self.mj
        qa = lambda n: m.jnt_qposadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, n)]  # noqa: E731
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        d.qpos[qa("px")] = -self.sc.offset
        d.qpos[qa("pz")] = y
        d.qpos[qa("phi")] = phi
        d.qpos[qa("hoist")] = L
        d.ctrl[:] = L

    # ------------------------------------------------------------- kinematics
    def _corners(self):
        """(x, height of lowest sphere point, vx, vz) of C and D from the joint state."""
        d, q, v, p = self.data, self.q, self.v, self.sc.payload
        x, z, al = d.qpos[q["px"]], d.qpos[q["pz"]], d.qpos[q["pa"]]
        vx, vz, om = d.qvel[v["px"]], d.qvel[v["pz"]], d.qvel[v["pa"]]
        ca, sa = math.cos(al), math.sin(al)
        out = []
        for bx in (p.width / 2, -p.width / 2):
            bz = -p.height / 2
            ax, az = ca * bx - sa * bz, sa * bx + ca * bz           # corner arm
            # sphere centre sits CORNER_RADIUS above the corner in the body frame
            cz = z + az + ca * CORNER_RADIUS
            out.append((x + ax, cz - CORNER_RADIUS, vx - om * az, vz + om * ax))
        return out

    def _update_contact_params(self, corners):
        """``matched``: Stribeck mu(v) and the one-way damper, set once per step."""
        fr, m = self.sc.friction, self.model
        for i, (_, _, vx, vz) in enumerate(corners):
            m.pair_friction[i, :2] = stribeck_mu(fr, abs(vx))
            m.pair_solref[i, 1] = -self.b_dir if vz < 0.0 else 0.0

    def _update_rigging_damping(self):
        d, m, l0, c = self.data, self.model, self.sc.rigging.length, self.sc.rigging.damping
        for i in range(2):
            m.tendon_damping[i] = c if d.ten_length[i] > l0 else 0.0

    def _normal_forces(self):
        mj, m, d = self.mj, self.model, self.data
        f = {self.g_c: 0.0, self.g_d: 0.0}
        buf = np.zeros(6)
        for i in range(d.ncon):
            con = d.contact[i]
            g = con.geom2 if con.geom2 in f else con.geom1
            if g in f:
                mj.mj_contactForce(m, d, i, buf)
                f[g] += buf[0]
        return f[self.g_c], f[self.g_d]

    # ------------------------------------------------------------- run
    def run(self, t_end: float, rate_hz: float = 1000.0, settle: float = 1.5) -> LiftResult:
        mj, m, d, sc = self.mj, self.model, self.data, self.sc
        Lfun, L0 = hoist_length(sc)
        y0, L0r, phi0 = rigid_start(sc)
        self._set_pose(m, d, y0, L0r, phi0)
        d.ctrl[0] = L0
        mj.mj_forward(m, d)
        matched = self.variant == "matched"

        def step():
            if matched:
                self._update_contact_params(self._corners())
            self._update_rigging_damping()
            mj.mj_step(m, d)

        t_wall = time.perf_counter()
        for _ in range(int(round(settle / self.dt))):
            step()
        settle_speed = float(np.max(np.abs(d.qvel)))
        every, n_out, t = output_grid(t_end, rate_hz, self.dt)
        cols = {k: np.full(n_out + 1, np.nan) for k in OUTPUT_NAMES}
        q, v = self.q, self.v

        def record(i):
            mj.mj_forward(m, d)
            (cxc, cyc, vxc, vzc), (cxd, cyd, vxd, vzd) = self._corners()
            fnc, fnd = self._normal_forces()
            L, ph = d.qpos[q["hoist"]], d.qpos[q["phi"]]
            row = {
                "payload_x": d.qpos[q["px"]], "payload_y": d.qpos[q["pz"]],
                "tilt": d.qpos[q["pa"]], "corner_c_x": cxc, "corner_c_y": cyc,
                "corner_d_x": cxd, "corner_d_y": cyd, "normal_c": fnc, "normal_d": fnd,
                "rigging_1": max(0.0, self._leg_tension(0)),
                "rigging_2": max(0.0, self._leg_tension(1)),
                "hook_x": L * math.sin(ph), "hook_y": sc.crane.trolley_height - L * math.cos(ph),
                "hoist_angle": ph, "trolley_x": 0.0, "hoist_length": L,
                "slip_c": vxc, "slip_d": vxd, "corner_c_vy": vzc, "corner_d_vy": vzd,
                "hoist_tension": -float(d.actuator_force[0]),
                "trolley_velocity": 0.0, "trolley_acceleration": 0.0,
                "hoist_rate": d.qvel[v["hoist"]],
                "rigging_lift": self._rigging_lift(),
            }
            for k, val in row.items():
                cols[k][i] = val

        sampled_steps(d, n_out, every, self.dt, Lfun, step, record)
        wall = time.perf_counter() - t_wall
        S = np.column_stack([cols["payload_x"], cols["payload_y"], cols["tilt"],
                             cols["hoist_angle"]])
        res = LiftResult(scenario=sc, t=t, states=S, series=cols,
                         method=f"mujoco-{self.variant}", wall_time=wall,
                         success=bool(np.isfinite(S).all()),
                         message=f"settle residual speed {settle_speed:.2e}")
        res.settle_speed = settle_speed
        return res

    def _rigging_lift(self) -> float:
        """Upward force of both sling legs on the payload, N (liftoff's rigging_lift)."""
        mj, m, d = self.mj, self.model, self.data
        hook = d.site_xpos[mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, "hook_pt")]
        up = 0.0
        for i, name in enumerate(("att1", "att2")):
            att = d.site_xpos[mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, name)]
            dz, ell = hook[2] - att[2], float(np.linalg.norm(hook - att))
            up += max(0.0, self._leg_tension(i)) * dz / ell
        return up

    def _leg_tension(self, i: int) -> float:
        d, rg = self.data, self.sc.rigging
        stretch = d.ten_length[i] - rg.length
        if stretch <= 0.0:
            return 0.0
        return rg.stiffness * stretch + rg.damping * d.ten_velocity[i]


# ----------------------------------------------------------------- comparison
def episode_list(res, tl: float | None, gap: float = EPISODE_GAP_S) -> list:
    """Touch-down episodes after ``tl`` in time order, ``[(t, corner), ...]``: contacts of
    one corner less than ``gap`` apart are one episode (a chattering or rebounding
    touch-down counts once).  For a 2-D or a 3-D result."""
    if tl is None:
        return []
    out = []
    for c, iv in res.contact_timeline().items():
        end = None
        for a, b in iv:
            if a <= tl:
                continue
            if end is None or a - end >= gap:
                out.append((a, c))
            end = b
    return sorted(out)


def touchdown_episodes(res: LiftResult, tl: float | None,
                       gap: float = EPISODE_GAP_S) -> int:
    """How many touch-down episodes (:func:`episode_list`) follow ``tl``."""
    return len(episode_list(res, tl, gap))


def clear_liftoff(res: LiftResult, clearance: float = LIFT_CLEARANCE) -> float | None:
    """First time both corners stay at least ``clearance`` above the ground for
    LIFTOFF_HOLD_S (the lift-off rule with a height threshold instead of 0)."""
    h = np.minimum(res["corner_c_y"], res["corner_d_y"]) - clearance
    return contact_free_from(res.t, h)


def contact_free_from(t: np.ndarray, h: np.ndarray) -> float | None:
    up = h > 0.0
    edges = np.flatnonzero(np.diff(up.astype(np.int8)) == 1) + 1
    starts = ([0] if up[0] else []) + list(edges)
    for i in starts:
        j = np.flatnonzero(~up[i:])
        end = t[-1] if j.size == 0 else t[i + j[0]]
        if end - t[i] >= LIFTOFF_HOLD_S:
            return float(t[i])
    return None


def slide_until(res: LiftResult, t: float | None) -> float | None:
    """Horizontal travel of the payload centre from t = 0 to ``t``."""
    if t is None:
        return None
    i = min(int(np.searchsorted(res.t, t)), res.t.size - 1)
    return float(abs(res["payload_x"][i] - res["payload_x"][0]))


def after(res: LiftResult, t: float | None) -> dict:
    """Max |tilt| and |hoist angle| (deg) and max |payload_x - trolley_x| (m) from ``t``."""
    if t is None:
        return {"tilt": None, "phi": None, "swing": None}
    s = res.t >= t
    return {"tilt": math.degrees(float(np.max(np.abs(res["tilt"][s])))),
            "phi": math.degrees(float(np.max(np.abs(res["hoist_angle"][s])))),
            "swing": float(np.max(np.abs(res["payload_x"][s] - res["trolley_x"][s])))}


def metrics_row(res: LiftResult) -> dict:
    m = res.metrics()
    tc = clear_liftoff(res)
    a = after(res, tc)
    return {"episodes": touchdown_episodes(res, tc), "lift_clear": tc,
            "tilt_clear": a["tilt"], "phi_clear": a["phi"], "swing_clear": a["swing"],
            "lift": m["liftoff_time_s"], "slide": m["slide_distance_m"],
            "slide_clear": slide_until(res, tc),
            "impacts": m["impacts_after_liftoff"]["total"],
            "tilt": m["max_tilt_after_liftoff_deg"],
            "phi": m["max_hoist_angle_after_liftoff_deg"],
            "swing": m["swing_after_liftoff_m"], "last": m["last_contact_time_s"],
            "wall": res.wall_time}


def _f(v, spec):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(int(v), "d") if spec == "d" else format(v, spec)


def _d(a, b, spec):
    if a is None or b is None:
        return "-"
    return format(int(a - b), "+d") if spec == "d" else format(a - b, "+" + spec)


COLUMNS = (  # key, header, format: LiftResult.metrics(), contact = height <= 0
    ("lift", "lift-off s", ".3f"), ("slide", "slide m", ".3f"),
    ("impacts", "impacts", "d"), ("tilt", "tilt deg", ".2f"),
    ("phi", "phi deg", ".2f"), ("swing", "swing m", ".3f"),
    ("last", "last contact s", ".2f"),
)
COLUMNS_CLEAR = (  # the same with a 0.1 mm clearance for lift-off and merged touch-downs
    ("lift_clear", "lift-off s", ".3f"), ("slide_clear", "slide m", ".3f"),
    ("episodes", "touch-down episodes", "d"), ("tilt_clear", "tilt deg", ".2f"),
    ("phi_clear", "phi deg", ".2f"), ("swing_clear", "swing m", ".3f"),
)


def table(rows: list[dict], first=("offset m", "hoist m/s"), columns=COLUMNS) -> str:
    COLUMNS = columns  # noqa: N806
    head = list(first) + ["model"] + [h for _, h, _ in COLUMNS] + ["wall s"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        ref = r["models"]["liftoff"]
        for name, mr in r["models"].items():
            lead = [str(x) for x in r["label"]]
            cells = lead + [name] + [_f(mr[k], f) for k, _, f in COLUMNS] + [
                _f(mr["wall"], ".1f")]
            out.append("| " + " | ".join(cells) + " |")
            if name != "liftoff":
                dc = [""] * len(lead) + [f"  {name} - liftoff"] + [
                    _d(mr[k], ref[k], f) for k, _, f in COLUMNS] + [""]
                out.append("| " + " | ".join(dc) + " |")
    return "\n".join(out)


def print_tables(rows, first=("offset m", "hoist m/s")) -> None:
    print("A. LiftResult.metrics() of both models (a corner touches while its height <= 0; "
          "lift-off: both off >= 50 ms; tilt, phi, swing: max after that lift-off)")
    print()
    print(table(rows, first, COLUMNS))
    print()
    print(f"B. The same with lift-off when both corners are >= {LIFT_CLEARANCE * 1e3:g} mm "
          f"above the ground for >= 50 ms (slide, tilt, phi, swing relative to it) and "
          f"touch-downs of one corner less than {EPISODE_GAP_S:g} s apart counted once")
    print()
    print(table(rows, first, COLUMNS_CLEAR))


def run(config: Path, offsets, speeds, t_end, variants, dt, settle, verbose=True):
    base = load_scenario(config)
    rows = []
    for off in offsets:
        for v in speeds:
            sc = base.with_(offset=off, hoist={"speed": v})
            models = {}
            ref = simulate(sc, t_end, 1000.0)
            models["liftoff"] = metrics_row(ref)
            extra = {}
            for var in variants:
                ml = MujocoLift(sc, var, dt)
                res = ml.run(t_end, 1000.0, settle)
                models[f"mujoco-{var}"] = metrics_row(res)
                extra[var] = {"settle_speed": res.settle_speed,
                              "pen0_mm": -1e3 * float(np.mean([res["corner_c_y"][0],
                                                               res["corner_d_y"][0]])),
                              "x0_shift_mm": 1e3 * (res["payload_x"][0] + off),
                              "A": ml.A_exact, "A_diag": ml.A_diag}
            rows.append({"offset": off, "speed": v, "label": (f"{off:g}", f"{v:g}"),
                         "models": models, "extra": extra})
            if verbose:
                print(f"offset {off:g} m, hoist {v:g} m/s done "
                      + ", ".join(f"{k} {m['wall']:.1f} s" for k, m in models.items()),
                      file=sys.stderr, flush=True)
    return rows


SENSITIVITY = (  # label, MujocoLift keyword arguments
    ("baseline (Euler, dt 0.2 ms, d 0.01, rate 0.05)", {}),
    ("dt 0.1 ms", {"dt": 1e-4}),
    ("impedance d 0.005", {"impedance": 0.005}),
    ("impedance d 0.02", {"impedance": 0.02}),
    ("friction rate 0.02", {"friction_rate": 0.02}),
    ("friction rate 0.2", {"friction_rate": 0.2}),
    ("friction rate 0.8", {"friction_rate": 0.8}),
    ("integrator implicitfast", {"integrator": "implicitfast"}),
    ("implicitfast, dt 0.1 ms", {"integrator": "implicitfast", "dt": 1e-4}),
)


def sensitivity(config: Path, t_end: float, settle: float, variant: str = "matched"):
    """The paper case with MuJoCo's numerical contact settings varied, one at a time."""
    sc = load_scenario(config)
    ref = metrics_row(simulate(sc, t_end, 1000.0))
    rows = []
    for label, kw in SENSITIVITY:
        kw = {"dt": 2e-4, **kw}
        res = MujocoLift(sc, variant, **kw).run(t_end, 1000.0, settle)
        rows.append({"label": (label,), "models": {"liftoff": ref,
                                                   f"mujoco-{variant}": metrics_row(res)}})
        print(f"sensitivity {label} done ({res.wall_time:.1f} s)", file=sys.stderr, flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="offsets 0.6 and 1.2 m, hoist 0.02 m/s, matched variant only (about 15 s)")
    ap.add_argument("--config", type=Path, default=ROOT / "examples" / "liftoff_offcentre.toml")
    ap.add_argument("--offsets", type=float, nargs="+", default=[0.3, 0.6, 0.9, 1.2])
    ap.add_argument("--speeds", type=float, nargs="+", default=[0.02, 0.04])
    ap.add_argument("--t-end", type=float, default=30.0)
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    ap.add_argument("--dt", type=float, default=2e-4, help="MuJoCo time step, s")
    ap.add_argument("--settle", type=float, default=1.5,
                    help="MuJoCo settling time with the hoist held before t = 0, s")
    ap.add_argument("--sensitivity", action="store_true",
                    help="only the paper case, MuJoCo contact settings varied one at a time")
    args = ap.parse_args(argv)
    if args.sensitivity:
        mj = _need_mujoco()
        rows = sensitivity(args.config, args.t_end, args.settle)
        print(f"MuJoCo {mj.__version__}, paper case ({args.config.name}), {args.t_end:g} s, "
              "matched variant")
        print()
        print_tables(rows, first=("MuJoCo setting",))
        return 0
    if args.quick:
        args.offsets, args.speeds, args.variants = [0.6, 1.2], [0.02], ["matched"]
    mj = _need_mujoco()
    rows = run(args.config, args.offsets, args.speeds, args.t_end, args.variants, args.dt,
               args.settle)
    print(f"MuJoCo {mj.__version__} ({INTEGRATOR}, dt = {args.dt * 1e3:g} ms, contact "
          f"impedance {IMPEDANCE:g}, friction rate {FRICTION_RATE_DT:g}) against liftoff "
          f"(CVODES, 1 kHz output); {args.t_end:g} s, config {args.config.name}")
    print()
    print_tables(rows)
    print()
    for r in rows:
        for var, e in r["extra"].items():
            print(f"offset {r['offset']:g}, hoist {r['speed']:g}, {var}: after settling "
                  f"penetration {e['pen0_mm']:.2f} mm (liftoff "
                  f"{1e3 * load_scenario(args.config).static_penetration:.2f} mm), "
                  f"x shift {e['x0_shift_mm']:+.3f} mm, residual speed "
                  f"{e['settle_speed']:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

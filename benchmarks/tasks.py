"""Seeded random lay-down tasks that are feasible by construction.

Used by ``benchmarks/plan_speed.py`` (the random set) and meant for reuse by other
benchmarks and property tests::

    from benchmarks.tasks import random_tasks, describe
    for task in random_tasks(50, seed=0):
        print(describe(task))

What is drawn (every value independently from its own stream of one
``numpy.random.Generator(seed)``; the same ``(n, seed)`` always gives the same list,
on any machine, and ``random_tasks(n, seed)[:k] == random_tasks(k, seed)``)
------------------------------------------------------------------------------------

==========================  ===========================================================
payload mass                log-uniform 500 kg ... 20 t ("size" u = position in the log
                            range, 0 for a 500 kg beam, 1 for a 20 t ingot)
payload length L            3 ... 20 m, centred on 3 + 17 u (heavier is longer), +-4 m
trolley height H            L * U(1.08, 1.40) (the cable exit a bit above the standing top)
mu_static                   U(0.10, 0.80)
com_distance d              U(0.35, 0.65) * L
inertia about the pivot     m d^2 + m L^2 / 12 * U(0.7, 1.0): the inertia about G is at
                            most that of a uniform bar (mass concentrated near G, never
                            beyond a bar), so the parallel-axis theorem always holds
side pull                   U(5, 15) deg
trolley v / a / j           0.25 ... 1.0 m/s, 0.15 ... 0.5 m/s^2, 0.3 ... 1.5 m/s^3
hoist   v / a / j           0.06 ... 0.33 m/s, 0.08 ... 0.4 m/s^2, 0.2 ... 1.0 m/s^3
                            (both: a base falling with u, heavy cranes are slower, times a
                            +-25 % spread; the catalogue range of overhead cranes)
margins                     friction_utilisation U(0.7, 0.9), pivot and tension fractions
                            U(0.03, 0.08) (defaults 0.8, 0.05, 0.05)
manoeuvre                   phi_start U(3, 10) deg, phi_end U(80, 90) deg (90 in 1 of 3),
                            theta_start 0 (vertical cable), theta_margin 2 deg (default)
==========================  ===========================================================

Why every task is feasible
--------------------------
With a vertical cable at rest (theta = 0, no motion) the forces are
``T = rho m g``, ``F_j = (1 - rho) m g``, ``F_i = 0`` (eqs. 11-13 with
``phi_dot = phi_ddot = 0``), and ``rho = d / L`` lies in [0.35, 0.65], so the tension and
pivot margins (fractions <= 0.08) hold with >= 0.27 m g to spare and the slip margin is
``util mu F_j > 0``.  The stable-branch margin ``phi - theta >= 2 deg`` holds for
``phi >= phi_start >= 3 deg``.  Moving slowly enough along the vertical-cable path
(``x = L sin phi, l = H - L cos phi``) makes the dynamic terms as small as wanted, so a
feasible plan exists for every task; the planner should never report infeasibility.
Every task is nevertheless passed through :func:`laydown_opt.precheck` (as the brief
asks) and a draw that fails it is replaced by the next draw (by the argument above this
should not happen; none of the first 60 draws of seed 0 is rejected);
:data:`LAST_STATS` counts the rejections of the last call.

Feasible does not mean easy: small ``phi_start`` with a short cable (``H`` close to
``L``), low ``mu`` with a high centre of mass, and slow hoists on long payloads
(durations of several minutes) are all drawn, on purpose.
"""

from __future__ import annotations

import math

import numpy as np

from laydown_opt import (
    AxisLimits,
    Crane,
    LaydownSpec,
    LaydownTask,
    Limits,
    Margins,
    Payload,
    precheck,
)

__all__ = ["random_tasks", "random_task", "describe", "task_params", "LAST_STATS"]

LAST_STATS: dict = {"drawn": 0, "rejected": 0, "rejected_messages": []}
"""Draws and precheck rejections of the last :func:`random_tasks` call."""


def _lerp(a: float, b: float, u: float) -> float:
    return a + (b - a) * u


def random_task(rng: np.random.Generator, name: str = "random") -> LaydownTask:
    """One random task drawn from ``rng`` (see the module docstring for the ranges).

    Draws exactly 18 numbers from ``rng`` whatever the values are, so a sequence of
    draws is reproducible.
    """
    r = rng.random(18)
    mass = math.exp(_lerp(math.log(500.0), math.log(20000.0), r[0]))
    u = (math.log(mass) - math.log(500.0)) / (math.log(20000.0) - math.log(500.0))
    length = float(np.clip(3.0 + 17.0 * u + _lerp(-4.0, 4.0, r[1]), 3.0, 20.0))
    height = length * _lerp(1.08, 1.40, r[2])
    mu = _lerp(0.10, 0.80, r[3])
    rho = _lerp(0.35, 0.65, r[4])
    d = rho * length
    inertia = mass * d**2 + mass * length**2 / 12.0 * _lerp(0.7, 1.0, r[5])
    side_pull = math.radians(_lerp(5.0, 15.0, r[6]))

    def spread(x):
        return _lerp(0.75, 1.25, x)

    # heavy cranes are slower: base values fall linearly with the size u
    trolley = AxisLimits(max_velocity=_lerp(0.8, 0.33, u) * spread(r[7]),
                         max_acceleration=_lerp(0.4, 0.2, u) * spread(r[8]),
                         max_jerk=_lerp(1.2, 0.4, u) * spread(r[9]), name="trolley")
    hoist = AxisLimits(max_velocity=_lerp(0.25, 0.08, u) * spread(r[10]),
                       max_acceleration=_lerp(0.3, 0.1, u) * spread(r[11]),
                       max_jerk=_lerp(0.8, 0.3, u) * spread(r[12]), name="hoist")
    margins = Margins(friction_utilisation=_lerp(0.7, 0.9, r[13]),
                      min_pivot_force_fraction=_lerp(0.03, 0.08, r[14]),
                      min_tension_fraction=_lerp(0.03, 0.08, r[15]))
    phi_start = math.radians(_lerp(3.0, 10.0, r[16]))
    phi_end = math.radians(90.0 if r[17] < 1 / 3 else _lerp(80.0, 90.0, (r[17] - 1 / 3) * 1.5))
    return LaydownTask(
        payload=Payload(mass=mass, length=length, mu_static=mu, com_distance=d,
                        inertia_about_pivot=inertia),
        crane=Crane(trolley_height=height),
        limits=Limits(side_pull=side_pull, trolley=trolley, hoist=hoist),
        margins=margins,
        laydown=LaydownSpec(phi_start=phi_start, phi_end=phi_end),
        name=name,
    )


def random_tasks(n: int, seed: int = 0, check: bool = True) -> list[LaydownTask]:
    """``n`` random, feasible-by-construction lay-down tasks, reproducible from ``seed``.

    Parameters
    ----------
    n : int, >= 0.  Number of tasks returned.
    seed : int.  Seed of the ``numpy.random.Generator``; the list for ``(n, seed)`` is a
        prefix of the list for ``(n + k, seed)``.
    check : bool.  Keep only tasks that pass :func:`laydown_opt.precheck` (default True;
        see the module docstring: with these ranges every draw passes).

    Returns
    -------
    list of LaydownTask, named ``"rand<seed>-<i>"`` with ``i`` the draw index.
    """
    if n < 0:
        raise ValueError(f"n = {n!r} is invalid: must be >= 0")
    rng = np.random.default_rng(seed)
    out: list[LaydownTask] = []
    LAST_STATS.update(drawn=0, rejected=0, rejected_messages=[])
    i = 0
    while len(out) < n:
        if i > 10 * n + 100:
            raise RuntimeError(f"random_tasks: only {len(out)} of {n} draws passed the "
                               "precheck; the ranges are no longer feasible by construction")
        task = random_task(rng, name=f"rand{seed}-{i}")
        i += 1
        LAST_STATS["drawn"] += 1
        if check:
            ok, msg, _ = precheck(task)
            if not ok:
                LAST_STATS["rejected"] += 1
                LAST_STATS["rejected_messages"].append(f"{task.name}: {msg}")
                continue
        out.append(task)
    return out


def task_params(task: LaydownTask) -> dict:
    """The task's numbers as a flat dict (SI, angles in degrees), for reports and tables."""
    p, lim, mg, ld = task.payload, task.limits, task.margins, task.laydown
    return {
        "name": task.name, "mass_kg": p.mass, "length_m": p.length,
        "height_m": task.crane.trolley_height, "mu": p.mu_static,
        "com_over_L": p.com_distance / p.length,
        "inertia_over_mL2": p.inertia_about_pivot / (p.mass * p.length**2),
        "side_pull_deg": math.degrees(lim.side_pull),
        "trolley_vaj": (lim.trolley.max_velocity, lim.trolley.max_acceleration,
                        lim.trolley.max_jerk),
        "hoist_vaj": (lim.hoist.max_velocity, lim.hoist.max_acceleration, lim.hoist.max_jerk),
        "util": mg.friction_utilisation, "fj_min": mg.min_pivot_force_fraction,
        "t_min": mg.min_tension_fraction,
        "phi_start_deg": math.degrees(ld.phi_start), "phi_end_deg": math.degrees(ld.phi_end),
    }


def describe(task: LaydownTask) -> str:
    """One line with every parameter of ``task`` (enough to rebuild it by hand)."""
    q = task_params(task)
    tv, hv = q["trolley_vaj"], q["hoist_vaj"]
    return (f"{q['name']}: m={q['mass_kg']:.0f} kg L={q['length_m']:.2f} m "
            f"H={q['height_m']:.2f} m mu={q['mu']:.3f} d/L={q['com_over_L']:.3f} "
            f"I/(mL^2)={q['inertia_over_mL2']:.4f} side_pull={q['side_pull_deg']:.2f} deg "
            f"trolley v/a/j={tv[0]:.3f}/{tv[1]:.3f}/{tv[2]:.3f} "
            f"hoist v/a/j={hv[0]:.3f}/{hv[1]:.3f}/{hv[2]:.3f} "
            f"util={q['util']:.3f} fj_min={q['fj_min']:.3f} t_min={q['t_min']:.3f} "
            f"phi {q['phi_start_deg']:.2f}->{q['phi_end_deg']:.2f} deg")

"""Stiction of the bristle law (a block on the ground, the API other packages will use).

A block of mass m on the ground carries N = m g.  A horizontal load ramps to a
fraction of mu_s N and is then held.  The bristle law must hold it (true stiction);
the regularised Coulomb law creeps at about v_reg atanh(F / (mu N)), which the test
also shows, so that the hold test would catch a law without stiction.
"""

import casadi as ca
import numpy as np
import pytest

from crane_core import contact

M, G = 40.0, 9.81
N = M * G
MU_S, MU_K, V_M = 0.316, 0.169, 0.9


def block(law, load, t_ramp, t_hold, t_end, sigma0=2e4, sigma1=150.0, v_reg=1e-3):
    """Integrate the block; the load ramps over t_ramp, holds until t_hold, then is 0."""
    t = ca.SX.sym("t")
    s = ca.SX.sym("s", 3)                   # x, v, z
    v, z = s[1], s[2]
    if law == "bristle":
        f, zd = contact.bristle_friction(v, z, N, MU_S, MU_K, V_M, sigma0, sigma1)
    else:
        f = contact.coulomb_friction(v, N, MU_S, MU_K, V_M, v_reg)
        zd = 0.0 * v
    push = load * ca.if_else(t < t_ramp, t / t_ramp, ca.if_else(t < t_hold, 1.0, 0.0))
    ode = ca.vertcat(v, (push + f) / M, zd)
    grid = np.linspace(0, t_end, 601)
    F = ca.integrator("blk", "cvodes", {"t": t, "x": s, "ode": ode}, 0.0, list(grid[1:]),
                      {"abstol": 1e-10, "reltol": 1e-8, "max_num_steps": 10**6})
    X = np.array(F(x0=[0, 0, 0])["xf"])
    return grid[1:], X[0]


def test_bristle_holds_80_percent_of_static_friction_for_30_s():
    _, x = block("bristle", 0.8 * MU_S * N, 1.0, 31.0, 31.0)
    assert np.max(np.abs(x)) < 1e-4                      # < 0.1 mm in 30 s
    # and it has settled: no creep in the last 20 s
    assert abs(x[-1] - x[len(x) // 3]) < 1e-7


def test_regularised_coulomb_creeps_under_the_same_load():
    _, x = block("coulomb", 0.8 * MU_S * N, 1.0, 31.0, 31.0)
    creep = 1e-3 * np.arctanh(0.8) * 30.0                # about v_reg atanh(F / mu N) t
    assert x[-1] > 1e-3                                  # fails the 0.1 mm hold by far
    assert x[-1] == pytest.approx(creep, rel=0.15)


def test_bristle_slides_above_static_friction():
    _, x = block("bristle", 1.05 * MU_S * N, 0.5, 2.0, 2.0)
    assert x[-1] > 0.01


@pytest.mark.parametrize("law, key", [("bristle", "sigma0"), ("coulomb", "v_reg")])
def test_slip_distance_converges_when_regularisation_is_halved(law, key):
    """Push at 1.2 mu_s N for 1 s, release, let it stop: the slip distance changes <= 5 %."""
    base = {"sigma0": 2e4, "v_reg": 1e-3}
    half = dict(base)
    half[key] = base[key] * 2 if key == "sigma0" else base[key] / 2   # halve the compliance
    _, x1 = block(law, 1.2 * MU_S * N, 0.2, 1.2, 4.0, sigma0=base["sigma0"], v_reg=base["v_reg"])
    _, x2 = block(law, 1.2 * MU_S * N, 0.2, 1.2, 4.0, sigma0=half["sigma0"], v_reg=half["v_reg"])
    assert x1[-1] > 0.5                                  # it did slide (about 0.85 m)
    assert abs(x2[-1] - x1[-1]) <= 0.05 * x1[-1]

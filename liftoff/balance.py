"""The static-balance Newton shared by the planar (:mod:`liftoff.dynamics`) and the 3-D
(:mod:`liftoff.spatial.dynamics`) initial states.

Both solve ``r(w) = 0`` for the balance unknowns ``w`` (accelerations as the residual)
with the same globalised Newton: least-squares steps on the residual scaled to forces,
each step capped per unknown and backtracked (halved) until the scaled residual norm
decreases.  They differ only in when to stop and how far to backtrack, which are the
two parameters here (the numbers each caller used are kept, so the balances are
unchanged).
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

__all__ = ["scaled_newton"]


def scaled_newton(fr: ca.Function, w0, scale, cap, *,
                  converged: Callable[[np.ndarray, float], bool], min_step: float,
                  max_iter: int = 400) -> tuple[np.ndarray, float]:
    """Globalised Newton on ``fr: w -> (r, dr/dw)``; returns ``(w, |r * scale|)``.

    scale : per-residual factors turning accelerations into forces (N per m/s^2).
    cap : largest change of each unknown in one step (the step is shrunk as a whole).
    converged : ``(r, f) -> bool``, the stopping rule on the residual ``r`` and its
        scaled norm ``f`` (N), checked before each step.
    min_step : backtracking halves the step length down to this fraction; below it the
        iteration stops (no descent direction: stuck).
    """
    scale = np.asarray(scale, dtype=float)
    cap = np.asarray(cap, dtype=float)
    wk = np.array(w0, dtype=float)

    def evaluate(wv):
        rv, J = (np.array(v, dtype=float) for v in fr(wv))
        return rv.ravel(), J

    rv, J = evaluate(wk)
    fk = np.linalg.norm(rv * scale)
    for _ in range(max_iter):
        if converged(rv, fk):
            break
        step = np.linalg.lstsq(J * scale[:, None], -rv * scale, rcond=None)[0]
        step /= max(1.0, np.max(np.abs(step) / cap))
        lam = 1.0
        while lam > min_step:
            rt, Jt = evaluate(wk + lam * step)
            ft = np.linalg.norm(rt * scale)
            if np.isfinite(ft) and ft < fk:
                break
            lam *= 0.5
        else:
            break                                  # no descent: stuck
        wk, rv, J, fk = wk + lam * step, rt, Jt, ft
    return wk, fk

"""The one motion-sample type and the one quintic Hermite.

A lay-down moves two drives: the trolley (position ``x`` from the pivot, m) and the hoist
(cable length ``l`` from the trolley to the payload's top, m; positive ``l_dot`` pays out).
Every layer that holds such a motion -- a plan's nodes (:class:`laydown_opt.Plan`), the
smoothed drive commands (:class:`laydown_opt.MotorProfile`), the verifier's replay points,
the execution check's commands and the figures' time series -- speaks of the same seven
arrays ``(t, x, x_dot, x_ddot, l, l_dot, l_ddot)``: :class:`MotionSamples`, exposed by
each of them as ``.samples``.

Between two samples the drives are interpolated by :func:`hermite_quintic`, the quintic
that matches position, velocity and acceleration at both ends of a cycle.  The verifier,
its sampled emergency stops and the execution check's commanded input all use this one
polynomial (:func:`quintic_coefficients`).

This module sits below the model, the planner, the drives, the verifier and the figures:
it imports numpy only (a never-rule of ``tests/test_architecture.py``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["SAMPLE_FIELDS", "SAMPLE_COLUMNS", "MotionSamples", "quintic_coefficients",
           "hermite_quintic"]

SAMPLE_FIELDS = ("t", "x", "x_dot", "x_ddot", "l", "l_dot", "l_ddot")
"""Attribute names of a motion sample, in order (s, m, m/s, m/s^2 for each drive)."""

SAMPLE_COLUMNS = ("t_s", "trolley_pos_m", "trolley_vel_mps", "trolley_acc_mps2",
                  "hoist_len_m", "hoist_vel_mps", "hoist_acc_mps2")
"""CSV column of each of :data:`SAMPLE_FIELDS` (the first seven of ``plan.csv`` and
``motor_profile.csv``, :data:`laydown_opt.planner.plan.PROFILE_COLUMNS`)."""


@dataclass(frozen=True, eq=False)
class MotionSamples:
    """Trolley and hoist states at times ``t``: seven 1-D float arrays of one length.

    The arrays are read-only copies.  Construction checks only the shape (one dimension,
    equal lengths); whether the samples are finite, time-ordered and a feasible motion is
    for the consumer to judge (the verifier reports a broken profile as a failed
    verification, it does not raise).
    """

    t: np.ndarray
    x: np.ndarray
    x_dot: np.ndarray
    x_ddot: np.ndarray
    l: np.ndarray  # noqa: E741
    l_dot: np.ndarray
    l_ddot: np.ndarray

    def __post_init__(self):
        n = None
        for k in SAMPLE_FIELDS:
            a = np.array(getattr(self, k), dtype=float)
            if a.ndim != 1:
                raise ValueError(f"motion samples: {k} must be a 1-D array, got shape "
                                 f"{a.shape}")
            if n is None:
                n = a.size
            elif a.size != n:
                raise ValueError(f"motion samples: {k} has {a.size} samples, t has {n}")
            a.setflags(write=False)
            object.__setattr__(self, k, a)

    # ----------------------------------------------------------------- construction
    @classmethod
    def of(cls, obj) -> "MotionSamples":
        """The samples of anything holding them: a ``MotionSamples`` (returned as is), an
        object with a ``.samples`` of this type, one with the seven attributes, or a
        mapping of the CSV columns (:data:`SAMPLE_COLUMNS`) or an object holding one as
        ``.columns`` (what :func:`laydown_opt.drive.profile.read_profile_csv` returns)."""
        if isinstance(obj, cls):
            return obj
        s = getattr(obj, "samples", None)
        if isinstance(s, cls):
            return s
        cols = obj if isinstance(obj, Mapping) else getattr(obj, "columns", None)
        if isinstance(cols, Mapping) and all(c in cols for c in SAMPLE_COLUMNS):
            return cls(*(cols[c] for c in SAMPLE_COLUMNS))
        missing = [k for k in SAMPLE_FIELDS if not hasattr(obj, k)]
        if missing:
            raise TypeError(f"a {type(obj).__name__} holds no motion samples "
                            f"(missing {', '.join(missing)})")
        return cls(*(getattr(obj, k) for k in SAMPLE_FIELDS))

    # ----------------------------------------------------------------- access
    def __len__(self) -> int:
        return int(self.t.size)

    def arrays(self) -> tuple[np.ndarray, ...]:
        """``(t, x, x_dot, x_ddot, l, l_dot, l_ddot)``."""
        return tuple(getattr(self, k) for k in SAMPLE_FIELDS)

    def axis(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(position, velocity, acceleration)`` of the ``"x"`` (trolley) or ``"l"``
        (hoist) drive."""
        if name not in ("x", "l"):
            raise ValueError(f"axis = {name!r} is invalid: 'x' (trolley) or 'l' (hoist)")
        return getattr(self, name), getattr(self, f"{name}_dot"), getattr(self, f"{name}_ddot")

    def columns(self) -> dict[str, np.ndarray]:
        """CSV column name (:data:`SAMPLE_COLUMNS`) -> array."""
        return dict(zip(SAMPLE_COLUMNS, self.arrays()))

    @property
    def duration(self) -> float:
        """s, from the first to the last sample (0 with fewer than two)."""
        return float(self.t[-1] - self.t[0]) if self.t.size > 1 else 0.0

    def is_finite(self) -> bool:
        return bool(all(np.all(np.isfinite(a)) for a in self.arrays()))

    # ----------------------------------------------------------------- interpolation
    def between(self, substeps: int) -> "MotionSamples":
        """The quintic Hermite interpolation (:func:`hermite_quintic`) at ``substeps - 1``
        equally spaced interior points of every cycle, in time order (cycle by cycle);
        no points for ``substeps <= 1`` or fewer than two samples."""
        m = int(substeps)
        if m <= 1 or self.t.size < 2:
            return MotionSamples(*(np.zeros(0) for _ in SAMPLE_FIELDS))
        s = np.arange(1, m) / m
        h = np.diff(self.t)
        out = [(self.t[:-1, None] + h[:, None] * s[None, :]).ravel()]
        for ax in ("x", "l"):
            p, v, a = self.axis(ax)
            out += [q.ravel() for q in hermite_quintic(h, p[:-1], v[:-1], a[:-1], p[1:],
                                                       v[1:], a[1:], s)]
        return MotionSamples(*out)


def quintic_coefficients(h, p0, v0, a0, p1, v1, a1):
    """Coefficients ``c0 .. c5`` of the quintic ``p(s) = sum c_k s^k``, ``s = (t - t0) / h``
    in [0, 1], that matches position, velocity and acceleration at both ends of cycles of
    length ``h`` (arrays of one shape, or ``h`` a scalar)."""
    c0, c1, c2 = p0, v0 * h, a0 * h**2 / 2
    P = p1 - (c0 + c1 + c2)
    V = v1 * h - (c1 + 2 * c2)
    A = a1 * h**2 - 2 * c2
    c3 = 10 * P - 4 * V + A / 2
    c4 = -15 * P + 7 * V - A
    c5 = 6 * P - 3 * V + A / 2
    return c0, c1, c2, c3, c4, c5


def hermite_quintic(h, p0, v0, a0, p1, v1, a1, s):
    """Quintic Hermite interpolation on cycles of length ``h`` at fractions ``s`` in [0, 1].

    ``p0 .. a1`` are (n,) end states of n cycles; ``s`` an (m,) array (the same fractions in
    every cycle) or an (n, m) array (per cycle); returns (pos, vel, acc) of shape (n, m).
    The polynomial matches position, velocity and acceleration at both ends of each cycle.
    """
    cs = quintic_coefficients(h, p0, v0, a0, p1, v1, a1)
    s = np.asarray(s, float)
    s = s[None, :] if s.ndim == 1 else s
    h = np.asarray(h, float)
    h = h[:, None] if h.ndim else h
    c = [ci[:, None] for ci in cs]
    pos = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
    vel = (c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))) / h
    acc = (2 * c[2] + s * (6 * c[3] + s * (12 * c[4] + s * 20 * c[5]))) / h**2
    return pos, vel, acc

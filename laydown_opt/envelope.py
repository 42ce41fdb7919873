"""Allowable static configurations (paper section 5.4, eqs. 18-22 corrected).

Closed forms for a payload whose centre of mass sits at ``d = rho L`` from the
pivot (``rho = 1/2`` in the paper).  At rest (eq. 17 corrected, ERRATA)::

    T   / (m g) = rho sin phi / sin(phi - theta)
    F_i / (m g) = -rho sin phi sin theta / sin(phi - theta)
    F_j / (m g) = ((1 - rho) sin phi cos theta - cos phi sin theta) / sin(phi - theta)

so on the stable branch (``sin(phi - theta) > 0``, ``|theta| < 90 deg``):

* pivot contact ``F_j >= 0``  <=>  ``tan theta <= (1 - rho) tan phi``            (19)
* no slip for ``theta >= 0``  <=>  ``tan theta <= mu (1 - rho) sin phi / (rho sin phi + mu cos phi)``
* no slip for ``theta < 0`` binds only when ``tan phi > mu / rho`` (``> 2 mu``):
  ``tan theta >= -mu (1 - rho) sin phi / (rho sin phi - mu cos phi)``            (21)

With ``rho = 1/2`` these are the paper's theta_c, theta_mu2 and theta_mu1.  The
allowable interval is ``theta_min <= theta <= theta_max`` with
``theta_max = theta_mu2`` (always below theta_c: the pivot slips before it lifts)
and ``theta_min = theta_mu1`` where it exists, else ``-pi/2`` (unbounded).

These closed forms are the deliberate second form of the physics: the tests
hold them against :func:`laydown_opt.dynamics.static_forces` on dense grids.
"""

from __future__ import annotations

import numpy as np

__all__ = ["theta_c", "theta_mu1", "theta_mu2", "static_interval"]


def theta_c(phi, rho=0.5):
    """Cable angle at which the pivot lifts off at rest, rad (eq. 19): atan((1 - rho) tan phi)."""
    phi = np.asarray(phi, float)
    return np.arctan2((1.0 - rho) * np.sin(phi), np.cos(phi))


def theta_mu2(phi, mu, rho=0.5):
    """Upper no-slip cable angle at rest, rad (eq. 21, second form)."""
    phi = np.asarray(phi, float)
    return np.arctan2(mu * (1.0 - rho) * np.sin(phi), rho * np.sin(phi) + mu * np.cos(phi))


def theta_mu1(phi, mu, rho=0.5):
    """Lower no-slip cable angle at rest, rad (eq. 21, first form).

    Exists only where ``tan phi > mu / rho`` (``tan phi > 2 mu`` for a uniform payload);
    elsewhere no negative cable angle makes the pivot slip and the value is NaN.
    """
    phi = np.asarray(phi, float)
    den = rho * np.sin(phi) - mu * np.cos(phi)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = -np.arctan(mu * (1.0 - rho) * np.sin(phi) / den)
    return np.where(den > 0, out, np.nan)


def static_interval(phi, mu, rho=0.5):
    """Allowable static cable-angle interval ``(theta_min, theta_max)``, rad.

    ``theta_min`` is ``-pi/2`` where the no-slip condition sets no lower bound.
    """
    lo = theta_mu1(phi, mu, rho)
    return np.where(np.isnan(lo), -np.pi / 2, lo), theta_mu2(phi, mu, rho)

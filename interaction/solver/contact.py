"""Hertz wheel-rail contact: ``delta = G * P**(2/3)``, no tension.

``G = 4.57e-8 * R**-0.149`` m/N^(2/3) for a conical tread (R wheel radius, m), after
Zhai, *Vehicle-Track Coupled Dynamics*.  A wheel DOF may stand for ``n_c`` identical contacts in
parallel (a wheelset on two rails in a 2-D model): each carries ``P/n_c`` at the same
compression, so ``P = n_c * (delta/G)**1.5``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .errors import VehicleError


def hertz_coefficient(radius: float) -> float:
    """Hertz flexibility coefficient ``G = 4.57e-8 * R**-0.149`` (m/N^(2/3)).

    Parameters
    ----------
    radius : float
        Wheel rolling radius R, m.

    Examples
    --------
    >>> round(hertz_coefficient(0.43) * 1e8, 2)
    5.18
    """
    r = float(radius)
    if not np.isfinite(r) or r <= 0:
        raise VehicleError(f"wheel_radius: expected a positive radius in m, got {radius!r}")
    return 4.57e-8 * r**-0.149


@njit(cache=True)
def hertz_force(delta, G, n_c):
    """Contact force (N) for compression ``delta`` (m); exactly 0 when delta <= 0.

    ``x**1.5`` as ``x * sqrt(x)``: a square root costs a fraction of a power, and the contact
    iteration evaluates it for every wheel in every iteration.

    Examples
    --------
    >>> hertz_force(4e-4, 1e-4, 2.0), hertz_force(-1e-6, 1e-4, 2.0)
    (16.0, 0.0)
    """
    if delta <= 0.0:
        return 0.0
    x = delta / G
    return n_c * x * np.sqrt(x)


@njit(cache=True)
def hertz_tangent(delta, G, n_c):
    """dP/d(delta) = 1.5 n_c sqrt(delta/G) / G, N/m; 0 when delta <= 0.

    Examples
    --------
    >>> hertz_tangent(4e-4, 1e-4, 2.0)
    60000.0
    """
    if delta <= 0.0:
        return 0.0
    return 1.5 * n_c * np.sqrt(delta / G) / G


def static_compression(P, G, n_c):
    """Compression (m) at which the contact carries ``P`` (N): ``G (P/n_c)**(2/3)``."""
    return G * (np.asarray(P, float) / n_c) ** (2.0 / 3.0)

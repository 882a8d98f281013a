"""LM71 on the deck's influence lines for ``train-bridge assess``: the rail stations'
deflection and the stresses under LM71 placed most unfavourably (EN 1991-2 6.3.2), from the
modes and the residual flexibility."""

from __future__ import annotations

import numpy as np

from ..solver.residual import interpolation_matrix
from .en1991 import lm71_max_static

__all__ = ["lm71_rail_deflection", "lm71_stress", "rail_influence_lines"]


def rail_influence_lines(bridge, x_load, rail_weights=None):
    """Static deflection of every rail station under a unit downward load on the track, m/N.

    ``y_rj(x) = sum_n phi_rn(x_j) phi_n(x) / omega_n^2 + G_rj(x)``: the kept modes and the
    residual flexibility of the truncated ones (when the bridge has it), the load on the
    track line (the rails combined with ``rail_weights``, equal shares by default), + down.

    Parameters
    ----------
    bridge : ModalBridge
    x_load : array_like, shape (n_x,)
        Load positions along the track, m.
    rail_weights : array_like, shape (n_rails,), optional

    Returns
    -------
    ndarray, shape (n_rails, n_pts, n_x)

    Examples
    --------
    >>> from interaction.solver.modal_bridge import ModalBridge
    >>> b = ModalBridge.simply_supported(L=20.0, EI=1e10, mass_per_m=1e4, n_modes=2,
    ...                                  static_correction=True)
    >>> y = rail_influence_lines(b, [10.0])
    >>> round(float(y[0, 100, 0]) * 48e10 / 20.0**3, 6)        # P L^3 / 48 EI
    1.0
    """
    x = np.atleast_1d(np.asarray(x_load, dtype=float))
    w = (np.full(bridge.n_rails, 1.0 / bridge.n_rails) if rail_weights is None
         else np.asarray(rail_weights, dtype=float))
    line = bridge.shapes_at(x, w) / bridge.omega**2                       # (n_x, n_m)
    y = bridge.rail_phi @ line.T                # one GEMM (einsum's own loop: 40 x slower)
    res = bridge.residual_line(w)
    if res is not None:
        W = res.matrix(x)                                                # (n_x, n_line)
        xr = bridge.residual_x
        for r in range(bridge.n_rails):
            blk = sum(w[r2] * bridge.rail_flex_res[r, :, r2, :]
                      @ interpolation_matrix(xr[r2], res.x).T
                      for r2 in range(bridge.n_rails) if w[r2] > 0)
            if bridge.flex_x is not None:
                blk = interpolation_matrix(xr[r], bridge.rail_x[r]) @ blk
            y[r] += blk @ W.T
    return y


def _lm71(x, y, alpha):
    """The largest |response| of :func:`lm71_max_static` (max or min placement)."""
    e = lm71_max_static(x, y, alpha)
    return max(abs(e.max.value), abs(e.min.value))


def _load_grid(bridge, dx=0.1):
    x0, x1 = bridge.x_start, bridge.x_end
    return np.linspace(x0, x1, max(int(np.ceil((x1 - x0) / dx)) + 1, 3))


def lm71_rail_deflection(bridge, alpha=1.0, dx=0.1):
    """Largest |deflection| of every rail station under LM71 x alpha placed on its influence
    line most unfavourably (EN 1991-2 6.3.2, :func:`lm71_max_static`), m (no Phi).

    The influence lines are sampled every ``dx`` m and read piecewise-linearly: 0.1 m errs
    by 2e-5 of the mid-span deflection of a 20 m span (5.5e-4 at 0.5 m; tested).

    Returns
    -------
    ndarray, shape (n_rails, n_pts)
    """
    x = _load_grid(bridge, dx)
    y = rail_influence_lines(bridge, x)
    out = np.zeros(y.shape[:2])
    for r in range(y.shape[0]):
        for j in range(y.shape[1]):
            out[r, j] = _lm71(x, y[r, j], alpha) if np.any(y[r, j]) else 0.0
    return out


def lm71_stress(bridge, alpha=1.0, dx=0.1):
    """Largest |stress| of every stress output under LM71 x alpha (no Phi), Pa, shape (n_s,);
    and the same for the observation outputs' deflection, m, shape (n_obs,)."""
    x = _load_grid(bridge, dx)
    obs, st = bridge.static_influence(x)

    def worst(lines):
        # static_influence is per +z load: -ln per downward load
        return np.array([_lm71(x, -ln, alpha) if np.any(ln) else 0.0 for ln in lines])
    return worst(st), worst(obs)

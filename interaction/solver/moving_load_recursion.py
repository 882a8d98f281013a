"""The exact modal recursion of the moving-load passage, for a force linear or cubic in a step.

Mode ``n`` (mass-normalised) obeys ``q'' + 2 xi w q' + w**2 q = p(t)``. Over a step ``dt``
the response to a force that is a polynomial in the step is exact: the particular solution
of a polynomial force is a polynomial of the same degree, the rest a free vibration.

Linear force (Nigam & Jennings, *Bull. Seism. Soc. Am.* 59(2), 1969; Chopra, *Dynamics of
Structures*, 4th ed., §5.2, Table 5.2.1, with m = 1, k = w**2):

    q_{i+1} = A q_i + B v_i + C p_i + D p_{i+1}
    v_{i+1} = A' q_i + B' v_i + C' p_i + D' p_{i+1}

with ``w_d = w sqrt(1 - xi**2)``, ``e = exp(-xi w dt)``, ``s = sin(w_d dt)``,
``c = cos(w_d dt)``, ``r = xi / sqrt(1 - xi**2)``:

    A  = e (r s + c)                        B  = e s / w_d
    C  = [2 xi/(w dt) + e(((1 - 2 xi**2)/(w_d dt) - r) s - (1 + 2 xi/(w dt)) c)] / k
    D  = [1 - 2 xi/(w dt) + e((2 xi**2 - 1) s/(w_d dt) + 2 xi c/(w dt))] / k
    A' = -e w s / sqrt(1 - xi**2)           B' = e (c - r s)
    C' = [-1/dt + e((w / sqrt(1 - xi**2) + r/dt) s + c/dt)] / k
    D' = [1 - e (r s + c)] / (k dt)

Cubic force: on the step ``[t_i, t_{i+1}]`` the cubic through ``p_{i-1}, p_i, p_{i+1},
p_{i+2}`` (Lagrange; its error O(dt**4 p'''') against the linear one's O(dt**2 p'')), written
in powers of ``tau = t - t_i`` as ``sum_m a_m tau**m``; the particular solution
``sum_m b_m tau**m`` has (undetermined coefficients, ``c = 2 xi w``)

    b3 = a3 / k,  b2 = (a2 - 3 c b3) / k,  b1 = (a1 - 2 c b2 - 6 b3) / k,
    b0 = (a0 - c b1 - 2 b2) / k

and ``q_{i+1} = q_p(dt) + A (q_i - b0) + B (v_i - b1)``, ``v_{i+1} = q_p'(dt) + A' (q_i - b0)
+ B' (v_i - b1)``. Both are written as four taps on ``p_{i-1} .. p_{i+2}``
(:func:`step_coefficients`; the linear one's outer taps are zero).

Either is exact for any ``dt`` (no stability limit, no period error): the only approximations
are the interpolation of the modal force within a step and the sampling of the maxima at the
steps. The acceleration is ``q'' = p - 2 xi w v - w**2 q`` at the steps.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["FORCES", "recursion_coefficients", "step_coefficients"]

FORCES = ("linear", "cubic")


def recursion_coefficients(omega, zeta, dt):
    """Coefficients of the exact piecewise-linear recursion (module docstring), shape (8, n).

    Rows ``A, B, C, D, A', B', C', D'`` for every mode (``omega`` rad/s, ``zeta`` < 1, ``dt`` s),
    unit modal mass (Chopra, *Dynamics of Structures*, Table 5.2.1).

    Examples
    --------
    A constant force held from rest (C + D) gives the static response ``p / k`` plus the
    free vibration ``-p/k cos(w dt)`` undamped:

    >>> A, B, C, D, *_ = recursion_coefficients(np.array([2.0]), np.array([0.0]), 0.5)
    >>> bool(abs(C[0] + D[0] - (1 - np.cos(1.0)) / 4) < 1e-15)
    True
    """
    w = np.asarray(omega, dtype=float)
    z = np.broadcast_to(np.asarray(zeta, dtype=float), w.shape)
    sq = np.sqrt(1.0 - z**2)
    wd = w * sq
    e = np.exp(-z * w * dt)
    s, c = np.sin(wd * dt), np.cos(wd * dt)
    r = z / sq
    k = w**2
    wdt, wddt = w * dt, wd * dt
    A = e * (r * s + c)
    B = e * s / wd
    C = (2 * z / wdt + e * (((1 - 2 * z**2) / wddt - r) * s - (1 + 2 * z / wdt) * c)) / k
    D = (1 - 2 * z / wdt + e * ((2 * z**2 - 1) / wddt * s + 2 * z / wdt * c)) / k
    Ap = -e * w * s / sq
    Bp = e * (c - r * s)
    Cp = (-1 / dt + e * ((w / sq + r / dt) * s + c / dt)) / k
    Dp = (1 - e * (r * s + c)) / (k * dt)
    return np.array([A, B, C, D, Ap, Bp, Cp, Dp])


# the Lagrange cubic through s = -1, 0, 1, 2 (s = tau / dt), one row per tap, powers s**0..s**3
_LAGRANGE = np.array([[0.0, -1 / 3, 1 / 2, -1 / 6],
                      [1.0, -1 / 2, -1.0, 1 / 2],
                      [0.0, 1.0, 1 / 2, -1 / 2],
                      [0.0, -1 / 6, 0.0, 1 / 6]])


def step_coefficients(omega, zeta, dt, force="cubic"):
    """Four-tap coefficients of one step of the exact recursion, shape (12, n).

    ``q_{i+1} = A q_i + B v_i + sum_j T_j p_{i-1+j}``, ``v_{i+1} = A' q_i + B' v_i + sum_j
    T'_j p_{i-1+j}`` (j = 0..3): rows ``A, B, T_0..T_3, A', B', T'_0..T'_3``. ``force``
    ``"linear"``: Chopra's C, D on the middle taps (:func:`recursion_coefficients`);
    ``"cubic"``: the Lagrange cubic through the four taps (module docstring).

    Examples
    --------
    The cubic through samples of a linear force is that force: the taps agree with the linear
    recursion's.

    >>> w, z = np.array([30.0, 200.0]), np.array([0.01, 0.02])
    >>> lin, cub = step_coefficients(w, z, 1e-3, "linear"), step_coefficients(w, z, 1e-3)
    >>> ramp = np.array([-1.0, 0.0, 1.0, 2.0])            # p = t / dt at the four taps
    >>> bool(np.allclose(ramp @ lin[2:6], ramp @ cub[2:6], rtol=1e-9, atol=0))
    True
    """
    if force not in FORCES:
        raise ValueError(f"force: expected one of {', '.join(FORCES)}, got {force!r}")
    co = recursion_coefficients(omega, zeta, dt)
    A, B, _, _, Ap, Bp, _, _ = co
    n = A.shape[0]
    out = np.zeros((12, n))
    out[0], out[1], out[6], out[7] = A, B, Ap, Bp
    if force == "linear":
        out[3], out[4], out[9], out[10] = co[2], co[3], co[6], co[7]
        return out
    w = np.asarray(omega, dtype=float)
    k = w**2
    c = 2.0 * np.broadcast_to(np.asarray(zeta, dtype=float), w.shape) * w
    for j in range(4):
        a0, a1, a2, a3 = _LAGRANGE[j] / dt ** np.arange(4)
        b3 = a3 / k
        b2 = (a2 - 3 * c * b3) / k
        b1 = (a1 - 2 * c * b2 - 6 * b3) / k
        b0 = (a0 - c * b1 - 2 * b2) / k
        qp = b0 + dt * (b1 + dt * (b2 + dt * b3))
        vp = b1 + dt * (2 * b2 + 3 * dt * b3)
        out[2 + j] = qp - A * b0 - B * b1
        out[8 + j] = vp - Ap * b0 - Bp * b1
    return out


# fastmath: the outputs' sums over the modes vectorise once reassociated (a rounding-level
# change; 0.70 x the recursion's time on the coarse girder)
@njit(cache=True, fastmath=True)
def _recur(coef, w2, cdamp, F, state, rows, dq, qdd, out_d, out_s, out_a, stride_a=1, stride_d=1):
    """Advance the modes over a block of ``nb = out_d.shape[0]`` steps; ``F`` (nb + 1, n_m):
    the modal forces of the loads pushing down (``p = -F``) at the block's steps and the one
    after it (the cubic's last tap).

    ``coef`` (12, n_m): :func:`step_coefficients`. ``state`` (7, n_m) = (q, v, p) at the step
    before the block, the p of the step before that, rows 0-3, updated in place; a block
    starting at step 0 passes ``state[4, 0] = 1``: the bridge at rest at its first row, the
    force before it extrapolated linearly (``p_{-1} = 2 p_0 - p_1``: the cubic's first step is
    then exact for a force linear or cubic from the start). Rows 5, 6: the running maxima of
    ``|dq|``, ``|qdd|`` over the sampled steps (the bound of the modes an output may leave
    out). Writes ``dq = q - p / w**2`` (the dynamic increment) every ``stride_d``-th step (row
    ``i // stride_d``) and ``qdd`` every ``stride_a``-th, in their own dtype: the station
    envelopes are sampled at those steps; and the few outputs ``rows @ q``, ``rows @ p /
    w**2`` (crawl) and ``rows @ qdd`` in float64 at every step, while the modes are in cache."""
    nb = out_d.shape[0]
    nm = F.shape[1]
    n_o = rows.shape[0]
    start = state[4, 0] > 0.5
    # the state's and the coefficients' rows as arrays of their own: the compiler then knows
    # they do not alias one another and vectorises the sweeps (0.78 x the time on the coarse
    # girder, 0.9 x on the reference; the same values)
    q, v, p0s, pms = state[0].copy(), state[1].copy(), state[2].copy(), state[3].copy()
    mdq, mqdd = state[5].copy(), state[6].copy()
    c0, c1, c2, c3 = coef[0].copy(), coef[1].copy(), coef[2].copy(), coef[3].copy()
    c4, c5, c6, c7 = coef[4].copy(), coef[5].copy(), coef[6].copy(), coef[7].copy()
    c8, c9, c10, c11 = coef[8].copy(), coef[9].copy(), coef[10].copy(), coef[11].copy()
    qs = np.empty(nm)
    acc = np.empty(nm)
    inv_w2 = 1.0 / w2
    for i in range(nb):
        # the branches hoisted out of the loops over the modes, which then vectorise
        if start and i == 0:
            for n in range(nm):
                q[n], v[n] = 0.0, 0.0
                p0s[n] = -np.float64(F[0, n])
                pms[n] = 2.0 * p0s[n] + np.float64(F[1, n])
        else:
            for n in range(nm):
                pm, p0 = pms[n], p0s[n]
                p1, p2 = -np.float64(F[i, n]), -np.float64(F[i + 1, n])
                q0, v0 = q[n], v[n]
                q[n] = c0[n] * q0 + c1[n] * v0 + c2[n] * pm + c3[n] * p0 + c4[n] * p1 + c5[n] * p2
                v[n] = c6[n] * q0 + c7[n] * v0 + c8[n] * pm + c9[n] * p0 + c10[n] * p1 + c11[n] * p2
                pms[n], p0s[n] = p0, p1
        for n in range(nm):
            qs[n] = p0s[n] * inv_w2[n]
            acc[n] = p0s[n] - cdamp[n] * v[n] - w2[n] * q[n]
        if i % stride_d == 0:
            k = i // stride_d
            for n in range(nm):
                d = q[n] - qs[n]
                dq[k, n] = d
                mdq[n] = max(mdq[n], abs(d))
        if i % stride_a == 0:
            k = i // stride_a
            for n in range(nm):
                qdd[k, n] = acc[n]
                mqdd[n] = max(mqdd[n], abs(acc[n]))
        for o in range(n_o):
            sd, ss, sa = 0.0, 0.0, 0.0
            for n in range(nm):
                sd += rows[o, n] * q[n]
                ss += rows[o, n] * qs[n]
                sa += rows[o, n] * acc[n]
            out_d[i, o], out_s[i, o], out_a[i, o] = sd, ss, sa
    state[0], state[1], state[2], state[3] = q, v, p0s, pms
    state[5], state[6] = mdq, mqdd
    state[4, 0] = 0.0


def _recur_numpy(coef, w2, cdamp, F, state, rows, dq, qdd, out_d, out_s, out_a, stride_a=1,
                 stride_d=1):
    """Plain-numpy twin of :func:`_recur` (vectorised over the modes)."""
    for i in range(out_d.shape[0]):
        p1, p2 = -F[i].astype(float), -F[i + 1].astype(float)
        if state[4, 0] > 0.5 and i == 0:
            qn, vn, p0 = np.zeros_like(p1), np.zeros_like(p1), 2 * p1 - p2
        else:
            q0, v0, pm, p0 = state[0], state[1], state[3], state[2].copy()
            taps = np.stack([pm, p0, p1, p2])
            qn = coef[0] * q0 + coef[1] * v0 + (coef[2:6] * taps).sum(0)
            vn = coef[6] * q0 + coef[7] * v0 + (coef[8:12] * taps).sum(0)
        state[0], state[1], state[2], state[3] = qn, vn, p1, p0
        a = p1 - cdamp * vn - w2 * qn
        if i % stride_d == 0:
            dq[i // stride_d] = qn - p1 / w2
            state[5] = np.maximum(state[5], np.abs(qn - p1 / w2))
        if i % stride_a == 0:
            qdd[i // stride_a] = a
            state[6] = np.maximum(state[6], np.abs(a))
        out_d[i], out_s[i], out_a[i] = rows @ qn, rows @ (p1 / w2), rows @ a
    state[4, 0] = 0.0

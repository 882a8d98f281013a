"""Small pieces of the time step (:func:`interaction.solver.integrator.run`): locating a wheel on
the track lines, the mode shapes at a position, the modal flexibility per step, the modal
cross-compliance between wheels (its table and its evaluation), the dense solves of the
contact Newton step, the residual correction of an output.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from threadpoolctl import threadpool_limits


__all__ = ['segment', 'locate', 'wheel_ahead_slot', 'shape_row', 'modal_flexibility', 'cross_compliance',
           'cross_compliance_table', 'cross_band', 'bicubic_in_distance', 'solve_small',
           'back_substitute', 'lu', 'lu_solve', 'residual_output']


@njit(cache=True)
def segment(xs, n, x, i):
    """Segment of ``x`` on the stations ``xs[:n]``: the largest ``i <= n - 2`` with
    ``xs[i] <= x``, -1 outside ``[xs[0], xs[n-1]]``.

    ``i`` on entry is a guess (the segment of a previous position, or -1): a position at most
    one segment beyond it is found without a search (a wheel moves by a fraction of a segment
    per step).

    Examples
    --------
    >>> xs = np.arange(5.0)
    >>> int(segment(xs, 5, 2.5, -1)), int(segment(xs, 5, 2.5, 1)), int(segment(xs, 5, 4.0, 3))
    (2, 2, 3)
    """
    if x < xs[0] or x > xs[n - 1]:
        return -1
    if 0 <= i <= n - 2 and xs[i] <= x:
        if i == n - 2 or x < xs[i + 1]:
            return i
        if i == n - 3 or x < xs[i + 2]:
            return i + 1
    i = np.searchsorted(xs[:n], x, side="right") - 1
    if i > n - 2:
        i = n - 2
    return max(i, 0)


@njit(cache=True)
def wheel_ahead_slot(ia, kon, wheel_veh):
    """The slot of the wheel just ahead of slot ``ia``'s on the same vehicle, or -1.

    A vehicle's wheels are numbered consecutively and the slots ``kon`` hold the wheels on the
    bridge in that order, so the pair is two consecutive slots of consecutive wheels of one
    vehicle (a bogie's two axles): the pair whose compliance joins the Newton Jacobian.

    Examples
    --------
    >>> kon, veh = np.array([0, 1, 2, 4]), np.array([0, 0, 1, 1, 1])
    >>> [wheel_ahead_slot(i, kon, veh) for i in range(4)]
    [-1, 0, -1, -1]
    """
    ka = kon[ia]
    if ia > 0 and kon[ia - 1] == ka - 1 and wheel_veh[ka - 1] == wheel_veh[ka]:
        return ia - 1
    return -1


@njit(cache=True)
def locate(x, line_x, line_npts, seg_i, seg_s):
    """Segment index and local abscissa of x on every track line (-1: off that line).

    ``seg_i`` holds on entry the segments of a previous position (or -1), see :func:`segment`.
    Returns True if x is on the bridge (on at least one line)."""
    on = False
    for ln in range(line_x.shape[0]):
        i = segment(line_x[ln], line_npts[ln], x, seg_i[ln])
        seg_i[ln] = i
        if i < 0:
            continue
        on = True
        seg_s[ln] = x - line_x[ln, i]
    return on


@njit(cache=True)
def solve_small(J, rhs, n):
    """Solve J[:n,:n] x = rhs[:n] in place (Gaussian elimination, partial pivoting)."""
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(J[i, k]) > abs(J[p, k]):
                p = i
        if p != k:
            for j in range(n):
                J[k, j], J[p, j] = J[p, j], J[k, j]
            rhs[k], rhs[p] = rhs[p], rhs[k]
        for i in range(k + 1, n):
            f = J[i, k] / J[k, k]
            for j in range(k, n):
                J[i, j] -= f * J[k, j]
            rhs[i] -= f * rhs[k]
    back_substitute(J, n, rhs)


@njit(cache=True)
def back_substitute(J, n, rhs):
    """Solve U x = rhs[:n] in place, U the upper triangle of J[:n,:n]."""
    for i in range(n - 1, -1, -1):
        s = rhs[i]
        for j in range(i + 1, n):
            s -= J[i, j] * rhs[j]
        rhs[i] = s / J[i, i]


@njit(cache=True, fastmath=True)
def lu(J, n):
    """LU factors of J[:n,:n] in place, no pivoting (Doolittle; unit lower triangle).

    For the contact Jacobian of the compression form, ``diag(G_H) + M diag(d)`` (d >= 0, M the
    vehicles' positive-definite compliance blocks plus the point and residual compliances,
    symmetric positive semi-definite), no pivoting is needed: for d > 0 it is
    ``(diag(G_H / d) + M) diag(d)``, whose elimination is that of a positive-definite matrix
    with scaled columns, and a column with d = 0 is ``G_H e_k``."""
    for k in range(n):
        inv = 1.0 / J[k, k]
        for i in range(k + 1, n):
            f = J[i, k] * inv
            J[i, k] = f
            if f != 0.0:
                for j in range(k + 1, n):
                    J[i, j] -= f * J[k, j]


@njit(cache=True, fastmath=True)
def lu_solve(J, n, rhs):
    """Solve with the factors of :func:`lu`, rhs[:n] in place."""
    for i in range(n):
        s = rhs[i]
        for j in range(i):
            s -= J[i, j] * rhs[j]
        rhs[i] = s
    back_substitute(J, n, rhs)


@njit(cache=True, fastmath=True)
def residual_output(res_y, o, rl, n_rl, rj0, rw, P, wheel_veh, wheel_F):
    """``sum_l G_y(x_l) P_l`` of output row ``o`` over the wheels on the residual line."""
    s = 0.0
    for ia in range(n_rl):
        ka = rl[ia]
        fk = P[ka] if wheel_veh[ka] >= 0 else wheel_F[ka]
        ja = rj0[ka]
        for pa in range(4):
            s += rw[ka, pa] * res_y[o, ja + pa] * fk
    return s


@njit(cache=True)
def modal_flexibility(omega, xi, dt):
    """Newmark (average acceleration) flexibility of each mode, ``b_j`` (per unit modal mass).

    ``q_j = q_hat_j - b_j f_j`` for a modal force ``f_j`` in a step of ``dt``, with
    ``b_j = 1 / (omega_j^2 + 2 xi_j omega_j (2/dt) + 4/dt^2)`` (the effective stiffness of
    Newmark's average-acceleration rule; Chopra, *Dynamics of Structures*, sec. 5.4).

    Parameters
    ----------
    omega : ndarray, shape (n_modes,)
        Circular frequencies, rad/s.
    xi : ndarray, shape (n_modes,)
        Damping ratios.
    dt : float
        Time step, s.

    Returns
    -------
    ndarray, shape (n_modes,)
        s^2 (m/N for mass-normalised modes).

    The compiled loop calls it compiled; set-up code calls ``modal_flexibility.py_func`` (the
    same array expression in numpy, without loading the compiled version).

    Examples
    --------
    >>> float(modal_flexibility(np.zeros(1), np.zeros(1), 0.002)[0])   # a free mode: dt^2/4
    1e-06
    """
    return 1.0 / (omega**2 + 2.0 * xi * omega * (2.0 / dt) + 4.0 / (dt * dt))


@njit(cache=True, fastmath=True)
def shape_row(line_c, seg_i, seg_s, row):
    """Mode shapes at one position, summed over the track lines it is on (``seg_i >= 0``)."""
    for j in range(row.shape[0]):
        row[j] = 0.0
    for ln in range(line_c.shape[0]):
        i = seg_i[ln]
        if i < 0:
            continue
        sx = seg_s[ln]
        c = line_c[ln, i]
        for j in range(row.shape[0]):
            row[j] += c[0, j] + sx * (c[1, j] + sx * (c[2, j] + sx * c[3, j]))


@njit(cache=True, fastmath=True)
def cross_compliance(cross, wheel, seg, sx, n, dist, W, pair_seg, pair_d0, pair_poly):
    """Modal cross-compliance ``W[a, b] = sum_j phi_j(x_a) b_j phi_j(x_b)`` of n wheels.

    Wheel ``a`` (number ``wheel[a]`` of the train) is at ``sx[a, 0]`` into segment
    ``seg[a, 0]`` of the one track line; ``cross`` is the table of
    :func:`cross_compliance_table`. Both wheels' segments are cubics, so the sum is the
    bicubic ``sum_(p,r) s_lo^p T[p, r] s_hi^r`` of the table's block of the two segments.
    The wheels move together (``s = s_0 + dist - d_0``, ``dist`` the distance travelled, m),
    so while both stay on their segments the bicubic is a polynomial of degree 6 in ``dist``:
    its coefficients are kept per pair of wheels (``pair_poly`` (n_w, n_w, 7), ``pair_seg``
    (n_w, n_w, 2) the segments they hold for, -1 initially, ``pair_d0`` (n_w, n_w) their
    origin) and rebuilt when a wheel of the pair enters another segment; a step costs
    6 products per pair. Writes ``W[:n, :n]``; returns False when two segments are further
    apart than the table reaches.

    Examples
    --------
    >>> T = np.zeros((3, 2, 4, 4)); T[1, 1, 0, 1] = 1.0      # W = s_hi between segments 0, 1
    >>> W, pd, pp = np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2, 7))
    >>> ps, k, seg = np.full((2, 2, 2), -1), np.arange(2), np.array([[1], [0]])
    >>> ok = cross_compliance(T, k, seg, np.array([[0.25], [0.75]]), 2, 0.0, W, ps, pd, pp)
    >>> ok = cross_compliance(T, k, seg, np.array([[0.5], [1.0]]), 2, 0.25, W, ps, pd, pp)
    >>> float(W[0, 1]), int(ps[0, 1, 0])                  # the held polynomial, moved 0.25 m
    (0.5, 1)
    """
    n_band = cross.shape[1]
    for ia in range(n):
        ka = wheel[ia]
        sa = seg[ia, 0]
        for ib in range(ia, n):
            kb = wheel[ib]
            sb = seg[ib, 0]
            if pair_seg[ka, kb, 0] != sa or pair_seg[ka, kb, 1] != sb:
                if sa >= sb:
                    d = sa - sb
                    s_hi = sa
                    lo = sx[ib, 0]
                    hi = sx[ia, 0]
                else:
                    d = sb - sa
                    s_hi = sb
                    lo = sx[ia, 0]
                    hi = sx[ib, 0]
                if d >= n_band:
                    return False
                bicubic_in_distance(cross[s_hi, d], lo, hi, pair_poly[ka, kb])
                pair_seg[ka, kb, 0] = sa
                pair_seg[ka, kb, 1] = sb
                pair_d0[ka, kb] = dist
            c = pair_poly[ka, kb]
            t = dist - pair_d0[ka, kb]
            g = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * (c[5] + t * c[6])))))
            W[ia, ib] = g
            W[ib, ia] = g
    return True


@njit(cache=True, fastmath=True)
def bicubic_in_distance(T, lo, hi, out):
    """Coefficients of ``sum_(p,r) (lo + t)^p T[p, r] (hi + t)^r`` in powers of t (7).

    Examples
    --------
    >>> out = np.zeros(7)
    >>> bicubic_in_distance(np.eye(4), 1.0, 2.0, out)      # sum_p ((1 + t)(2 + t))^p
    >>> out.tolist()
    [15.0, 51.0, 80.0, 69.0, 34.0, 9.0, 1.0]
    """
    # (x + t)^p = sum_i binom(p, i) x^(p-i) t^i
    V = np.zeros((4, 4))
    U = np.zeros((4, 4))
    h2 = hi * hi
    l2 = lo * lo
    V[0, 0] = 1.0
    V[1, 0], V[1, 1] = hi, 1.0
    V[2, 0], V[2, 1], V[2, 2] = h2, 2.0 * hi, 1.0
    V[3, 0], V[3, 1], V[3, 2], V[3, 3] = h2 * hi, 3.0 * h2, 3.0 * hi, 1.0
    U[0, 0] = 1.0
    U[1, 0], U[1, 1] = lo, 1.0
    U[2, 0], U[2, 1], U[2, 2] = l2, 2.0 * lo, 1.0
    U[3, 0], U[3, 1], U[3, 2], U[3, 3] = l2 * lo, 3.0 * l2, 3.0 * lo, 1.0
    for m in range(7):
        out[m] = 0.0
    for p in range(4):
        # t_p(t) = sum_r T[p, r] (hi + t)^r, then out += (lo + t)^p t_p(t)
        tp0 = T[p, 0] + T[p, 1] * V[1, 0] + T[p, 2] * V[2, 0] + T[p, 3] * V[3, 0]
        tp1 = T[p, 1] + T[p, 2] * V[2, 1] + T[p, 3] * V[3, 1]
        tp2 = T[p, 2] + T[p, 3] * V[3, 2]
        tp3 = T[p, 3]
        for i in range(p + 1):
            u = U[p, i]
            out[i] += u * tp0
            out[i + 1] += u * tp1
            out[i + 2] += u * tp2
            out[i + 3] += u * tp3


def cross_band(line_x, line_npts, reach):
    """Segments of the first track line within ``reach`` (m) of one another: the band of
    :func:`cross_compliance_table` (1 + the largest index difference).

    Examples
    --------
    >>> cross_band(np.linspace(0.0, 10.0, 11)[None], np.array([11]), 2.5)
    4
    """
    npt = int(line_npts[0])
    xs = line_x[0, :npt]
    n_seg = npt - 1
    # the last segment a wheel up to `reach` beyond the end of segment s can be on
    last = np.minimum(np.searchsorted(xs, xs[1:] + reach, side="right") - 1, n_seg - 1)
    return int(np.max(last - np.arange(n_seg))) + 1


def cross_compliance_table(line_x, line_c, line_npts, b, reach, block=64):
    """Table of the modal cross-compliance between the segments of one track line.

    ``T[s, d, p, r] = sum_j c_p,j(s - d) b_j c_r,j(s)``: with the mode shapes cubic on each
    segment (``phi_j = sum_p c_p,j s^p``), the compliance between two wheels on segments
    ``s_lo <= s_hi`` is the bicubic ``sum_(p,r) s_lo^p T[s_hi, s_hi - s_lo, p, r] s_hi^r``
    (:func:`cross_compliance`). Only the segment pairs within ``reach`` of each other are kept
    (the band), indexed by the higher segment: a train runs towards higher segments with its
    first wheel first, so the pairs of one wheel with those behind it are read from one row.
    Built by matrix products over blocks of segments, on one BLAS thread (measured on the
    reference girder, 1,593 modes: 0.074 s on one thread, 0.34 s on two with the second core
    busy; a sweep runs its passages on both cores anyway).

    Parameters
    ----------
    line_x : ndarray, shape (1, n_pts_max)
        Stations of the one track line, m (padded with +inf).
    line_c : ndarray, shape (1, n_pts_max - 1, 4, n_modes)
        Its spline coefficients (:meth:`interaction.solver.modal_bridge.ModalBridge.track_lines`).
    line_npts : ndarray of int, shape (1,)
    b : ndarray, shape (n_modes,)
        Modal flexibility per step (:func:`modal_flexibility`), s^2.
    reach : float
        Largest distance between two wheels, m.
    block : int
        Segments per matrix product.

    Returns
    -------
    ndarray, shape (n_seg, n_band, 4, 4)
        m/N (per unit modal mass and the units of ``b``); zero where ``d > s``.

    Examples
    --------
    >>> x = np.linspace(0.0, 3.0, 4)[None]
    >>> c = np.zeros((1, 3, 4, 2)); c[0, :, 0] = [1.0, 2.0]       # two constant modes
    >>> T = cross_compliance_table(x, c, np.array([4]), np.array([1.0, 0.5]), 0.5)
    >>> T.shape, float(T[1, 1, 0, 0])                            # 1*1*1 + 2*0.5*2
    ((3, 2, 4, 4), 3.0)
    """
    n_seg = int(line_npts[0]) - 1
    n_band = cross_band(line_x, line_npts, reach)
    n_m = line_c.shape[-1]
    F = line_c[0, :n_seg].reshape(n_seg * 4, n_m).astype(np.float64)
    Fb = F * b
    T = np.zeros((n_seg, n_band, 4, 4))
    with threadpool_limits(limits=1, user_api="blas"):
        for s0 in range(0, n_seg, block):
            s1 = min(n_seg, s0 + block)
            lo = max(0, s0 - n_band + 1)
            # rows: the lower segments lo..s1-1, columns: the higher segments s0..s1-1
            G = Fb[4 * lo:4 * s1] @ F[4 * s0:4 * s1].T
            for s in range(s0, s1):
                nb = min(n_band, s + 1)
                i = s - lo
                rows = G[4 * (i - nb + 1):4 * (i + 1), 4 * (s - s0):4 * (s - s0) + 4]
                T[s, :nb] = rows.reshape(nb, 4, 4)[::-1]
    return T

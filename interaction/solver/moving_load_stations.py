"""The station space of the moving-load passage: the axle loads spread on the rail stations, the
residual flexibility at the stations, the station-space operators (cached on the bridge), the
twist as a matrix, the loaded columns of a block, and the modes a station output can leave out
within a bound (:func:`kept_modes`, :func:`_mode_sets`).

The modal force of the track lines is a cubic spline in the station values, ``F = S(t)
Phi_pts``, with ``S`` the axle loads spread by the spline's cardinal functions
(:func:`_spread_loads`); only the stations the train is on carry loads, so the GEMMs read the
loaded columns only (:func:`loaded_ranges`, exact: the others are zeros).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
from numba import njit

from fem.jit import invalidate_stale_cache

from .envelopes import twist_operator
from .integrator_steps import segment
from .residual import interpolation_matrix, stencil_in
from .track_lines import eval_lines, line_coefficients

invalidate_stale_cache(__name__, [".integrator_steps", ".residual"])

__all__ = ["cardinal_band", "kept_modes", "loaded_ranges"]


def cardinal_band(C, rtol=1e-15):
    """Column range of each segment's cardinal coefficients above ``rtol`` of their largest.

    The cardinal functions of a cubic spline decay by ``2 - sqrt(3)`` = 0.268 per station away
    from their own (de Boor, *A Practical Guide to Splines*, ch. V): on a segment only the
    ~25 stations either side carry coefficients above 1e-15 of the largest (~15 above 1e-9),
    and the rest are left out: the geometric tails leave out about ``2 rtol / (1 - 0.268)
    = 2.7 rtol`` of an axle's load (the cut is on the segment's polynomial coefficients,
    each below ``rtol`` of the largest, not on the function's values).

    Returns
    -------
    lo, hi : ndarray of int, shape (n_lines, n_seg)
    """
    mag = np.abs(C).max(axis=2)                                  # (n_lines, n_seg, n_pts)
    big = mag > rtol * mag.max(axis=2, keepdims=True)
    lo = np.argmax(big, axis=2)
    hi = mag.shape[2] - np.argmax(big[:, :, ::-1], axis=2)
    return lo.astype(np.int64), hi.astype(np.int64)


@njit(cache=True)
def _spread_loads(xf, ax, P, X, C, npts, col0, rx, out_s, out_r, lo, hi):
    """Axle loads spread on the stations, one row per train position ``xf``.

    ``out_s[m, col0[l] + j] = sum_k P_k b_lj(xf[m] + a_k)`` with ``b_lj`` the cardinal
    functions of line ``l`` (spline coefficients ``C`` of the identity, weight included) over
    the columns ``lo .. hi`` of each segment (:func:`cardinal_band`), and ``out_r[m, j]`` the
    same on the residual stations ``rx`` by their C1 stencils."""
    nb = xf.shape[0]
    n_l = X.shape[0]
    nres = rx.shape[0]
    w = np.zeros(4)
    cs = np.zeros(3)
    # each axle's segment of the last row: the next is found without a search (a row moves
    # the train by a fraction of a station spacing), the search was most of the cost
    hint = np.full((ax.shape[0], n_l + 1), -1, dtype=np.int64)
    for m in range(nb):
        out_s[m, :] = 0.0
        out_r[m, :] = 0.0
        for k in range(ax.shape[0]):
            x = xf[m] + ax[k]
            for line in range(n_l):
                i = segment(X[line], npts[line], x, hint[k, line])
                hint[k, line] = i
                if i < 0:
                    continue
                s = x - X[line, i]
                o = col0[line]
                for j in range(lo[line, i], hi[line, i]):
                    out_s[m, o + j] += P[k] * (C[line, i, 0, j] + s * (C[line, i, 1, j]
                                               + s * (C[line, i, 2, j] + s * C[line, i, 3, j])))
            if nres:
                ir = segment(rx, nres, x, hint[k, n_l])
                hint[k, n_l] = ir
                if ir >= 0:
                    j0 = stencil_in(rx, nres, x, ir, w, cs)
                    for p in range(4):
                        out_r[m, j0 + p] += P[k] * w[p]


def _spread_loads_numpy(xf, ax, P, X, C, npts, col0, rx, out_s, out_r, lo=None, hi=None):
    """Plain-numpy twin of :func:`_spread_loads` (every column: the band is not read)."""
    out_s[:] = 0.0
    out_r[:] = 0.0
    xs = (xf[:, None] + ax[None, :]).ravel()
    for line in range(X.shape[0]):
        v = eval_lines(X[line:line + 1], C[line:line + 1], npts[line:line + 1], xs)
        v = v.reshape(xf.size, ax.size, -1)[:, :, :npts[line]]
        out_s[:, col0[line]:col0[line] + npts[line]] = np.einsum("mkj,k->mj", v, P)
    if rx.size:
        out_r[:] = (interpolation_matrix(rx, xs).reshape(xf.size, ax.size, -1) * P[None, :, None]).sum(1)

def _station_residual(bridge, w, res):
    """Residual deflection at every rail station per unit load on the line's residual stations,
    (n_rails * n_pts, n_line), m/N (rows: the rails' stations, as ``rail_phi``)."""
    xr = bridge.residual_x
    nr = bridge.n_rails
    cols = [interpolation_matrix(xr[r2], res.x) for r2 in range(nr)]     # (n_line, n_f)
    rows = []
    for r in range(nr):
        blk = sum(w[r2] * bridge.rail_flex_res[r, :, r2, :] @ cols[r2].T
                  for r2 in range(nr) if w[r2] > 0)
        if bridge.flex_x is not None:
            blk = interpolation_matrix(xr[r], bridge.rail_x[r]) @ blk
        rows.append(blk)
    return np.concatenate(rows)


def loaded_ranges(S, col0, npts):
    """Column ranges of ``S`` (nb, sum(npts)) that carry a load, one per line: ``[(a, b), ...]``
    with every non-zero column of line ``l`` in ``a .. b-1`` (a line without load: none).

    Examples
    --------
    >>> S = np.zeros((2, 7)); S[0, 1] = S[1, 2] = S[1, 5] = 1.0
    >>> loaded_ranges(S, np.array([0, 4]), np.array([4, 3]))
    [(1, 3), (5, 6)]
    """
    nz = np.flatnonzero(np.any(S != 0.0, axis=0))
    out = []
    for a0, n in zip(col0, npts):
        cols = nz[(nz >= a0) & (nz < a0 + n)]
        if cols.size:
            out.append((int(cols[0]), int(cols[-1]) + 1))
    return out


def kept_modes(peak, shapes, scale, tol, colmax=None):
    """The modes an output cannot leave out: all but the largest set ``D`` (smallest bounds
    first) whose bound ``max_j sum_{n in D} |Phi_jn| max_t |x_n(t)|`` is at most ``tol * scale``.

    The output ``sum_n Phi_jn x_n(t)`` at station ``j`` and any time changes by at most
    ``sum_{n in D} |Phi_jn| max_t |x_n(t)|`` when ``D`` is left out (the triangle inequality),
    so every station's envelope moves by at most ``tol * scale``. The modes are taken in the
    order of their own bound ``max_j |Phi_jn| max_t |x_n(t)|``.

    Parameters
    ----------
    peak : ndarray, shape (n_m,)
        ``max_t |x_n(t)|`` of every mode's coordinate over the passage.
    shapes : ndarray, shape (n_rows, n_m)
        The output's rows ``Phi_jn`` (their absolute values are read).
    scale, tol : float
        The output's own scale and the relative bound.
    colmax : ndarray, shape (n_m,), optional
        ``max_j |Phi_jn|``, when the caller holds it (computed otherwise).

    Returns
    -------
    keep : ndarray of int
        The kept modes, ascending.
    bound : float
        The bound of the modes left out (<= ``tol * scale``).

    Examples
    --------
    Two small modes at different stations: their bounds do not add.

    >>> shapes = np.array([[1.0, 1.0, 0.0, 1.0], [1.0, 0.0, 1.0, 1.0]])
    >>> keep, bound = kept_modes(np.array([1.0, 2e-9, 3e-9, 0.5]), shapes, 1.0, 3e-9)
    >>> keep.tolist(), float(bound)
    ([0, 3], 3e-09)
    """
    peak = np.asarray(peak, dtype=float)
    shapes = np.asarray(shapes, dtype=float)
    if colmax is None:
        colmax = np.abs(shapes).max(axis=0) if shapes.shape[0] else np.zeros_like(peak)
    own = np.asarray(colmax, dtype=float) * peak
    # a mode whose own bound exceeds the limit is never left out, and the modes are taken
    # smallest bound first: only those within it are summed (the same set, the same sums)
    cand = np.flatnonzero(own <= tol * scale)
    order = cand[np.argsort(own[cand], kind="stable")]
    At = np.abs(shapes[:, order].T) * peak[order, None]                 # (n_cand, n_rows)
    np.cumsum(At, axis=0, out=At)                 # the rows contiguous: a vectorised sweep
    worst = At.max(axis=1) if At.shape[1] else np.zeros(order.size)    # non-decreasing
    n_drop = int(np.searchsorted(worst, tol * scale, side="right"))
    keep = np.setdiff1d(np.arange(peak.size), order[:n_drop], assume_unique=True)
    return keep, float(worst[n_drop - 1]) if n_drop else 0.0


def _station_space(bridge, rail_weights, static_correction, dtype):
    """The cardinal splines of the track lines and the station-space operators (a dict), cached
    on the bridge per (rail weights, static correction, dtype) as its track lines are (a speed
    sweep builds them once)."""
    w = bridge._weights(rail_weights)
    key = (tuple(w.tolist()), bool(static_correction), np.dtype(dtype).str, id(bridge.rail_x),
           id(bridge.rail_phi), id(bridge.freq_hz))
    cache = bridge.__dict__.setdefault("_station_cache", {})
    if cache.get("key") != key:
        cache["key"], cache["space"] = key, _build_station_space(bridge, w, rail_weights,
                                                                 static_correction, dtype)
    return cache["space"]


def _build_station_space(bridge, w, rail_weights, static_correction, dtype):
    """:func:`_station_space`, built."""
    nr, npt, nm = bridge.rail_phi.shape
    eye = np.broadcast_to(np.eye(npt), (nr, npt, npt))
    X, Ccard, npts = line_coefficients(bridge.rail_x, eye, w)
    if X.shape[0] == 1:                       # the rails share their stations: one line
        phi_cols = np.tensordot(w, bridge.rail_phi, axes=(0, 0))
    else:
        phi_cols = np.concatenate([bridge.rail_phi[r] for r in range(nr) if w[r] > 0])
    # the band's tails within 2.7 rtol of a load: below the rounding of the GEMMs' dtype
    # (float32: rtol 1.9e-9, ~15 stations either side instead of ~25), 1e-15 in float64
    lo, hi = cardinal_band(Ccard, rtol=max(1e-15, float(np.finfo(dtype).eps) / 64))
    res = bridge.residual_line(rail_weights) if static_correction else None
    phi_st = bridge.rail_phi.reshape(nr * npt, nm)
    # station-space static flexibility of the kept modes, and the residual's
    Kst = phi_st @ (phi_cols / bridge.omega**2).T
    if res is not None:
        Kst = np.concatenate([Kst, _station_residual(bridge, w, res)], axis=1)
    n_obs, n_s = len(bridge.obs_names), len(bridge.stress_names)
    return dict(
        w=w, X=X, C=Ccard, npts=npts, lo=lo, hi=hi, res=res, phi_st=phi_st,
        phi_max=np.abs(phi_st).max(axis=0),
        col0=np.concatenate([[0], np.cumsum(npts)[:-1]]).astype(np.int64),
        rx=np.zeros(0) if res is None else np.ascontiguousarray(res.x),
        KT=np.ascontiguousarray(-Kst.T, dtype=dtype),      # the loads' sign (down) folded in
        PhiT=np.ascontiguousarray(phi_st.T, dtype=dtype),
        cols_T=np.ascontiguousarray(phi_cols, dtype=dtype),
        rows=np.ascontiguousarray(np.concatenate([bridge.obs_phi, bridge.stress_phi])),
        res_out=(np.concatenate([res.obs, res.stress]).T if res is not None
                 else np.zeros((0, n_obs + n_s))))


def _gemm_loaded(S, ranges, B, out):
    """``out = S @ B`` over the loaded column ranges of ``S`` only (the others are zeros)."""
    if not ranges:
        out[:] = 0.0
        return
    (a, b), *more = ranges
    np.matmul(S[:, a:b], B[a:b], out=out)
    for a, b in more:
        out += S[:, a:b] @ B[a:b]


def _twist_setup(bridge, twist_base, gauge, rail_spacing):
    """The twist operator on rail 0's stations: ``(twist, idx, j0, weights, W10, scale, T,
    Tphi, Tphi_max)``, with ``W10`` reading rail 1 at rail 0's stations (None when they share
    them), ``scale`` the cross-level at the gauge per unit difference of the rails'
    deflections, ``T`` (n_tw, n_stations) the twist of the station deflections as a sparse
    matrix, ``Tphi = T Phi_st`` the modes' twists and ``Tphi_max`` their largest magnitudes.
    Cached on the bridge per (base, gauge, rail spacing), as :func:`_station_space` is."""
    key = ("twist", float(twist_base), float(gauge), float(rail_spacing), id(bridge.rail_x),
           id(bridge.rail_phi))
    cache = bridge.__dict__.setdefault("_station_cache", {})
    if cache.get("twist_key") != key:
        cache["twist_key"], cache["twist"] = key, _build_twist(bridge, twist_base, gauge,
                                                               rail_spacing)
    return cache["twist"]


def _build_twist(bridge, twist_base, gauge, rail_spacing):
    """:func:`_twist_setup`, built."""
    nr, npt, nm = bridge.rail_phi.shape
    if nr < 2:
        return (False, np.zeros(0, dtype=int), np.zeros(0, dtype=np.int64), np.zeros((0, 4)),
                None, 0.0, scipy.sparse.csr_matrix((0, nr * npt)), np.zeros((0, nm)),
                np.zeros(nm))
    idx, tj0, tw = twist_operator(bridge.rail_x[0], twist_base)
    same = np.array_equal(bridge.rail_x[0], bridge.rail_x[1])
    W10 = None if same else interpolation_matrix(bridge.rail_x[1], bridge.rail_x[0])
    scale = gauge / rail_spacing
    Tw = np.zeros((idx.size, npt))
    np.add.at(Tw, (np.arange(idx.size)[:, None], tj0[:, None] + np.arange(4)), tw)
    Tw[np.arange(idx.size), idx] -= 1.0
    cross = np.zeros((npt, nr * npt))
    cross[:, :npt] = np.eye(npt)
    cross[:, npt:2 * npt] = -(np.eye(npt) if W10 is None else W10)
    T = scipy.sparse.csr_matrix(scale * Tw @ cross)
    Tphi = T @ bridge.rail_phi.reshape(nr * npt, nm)
    Tphi_max = np.abs(Tphi).max(axis=0) if idx.size else np.zeros(nm)
    return True, idx, tj0, tw, W10, scale, T, Tphi, Tphi_max


@njit(cache=True)
def _csr_absmax(indptr, indices, data, Y):
    """``max |Y @ T.T|`` over every row of ``Y`` (n, n_cols) and row of the CSR matrix ``T``
    (its ``indptr``, ``indices``, ``data``), summed in float64."""
    out = 0.0
    for m in range(Y.shape[0]):
        for i in range(indptr.shape[0] - 1):
            s = 0.0
            for k in range(indptr[i], indptr[i + 1]):
                s += data[k] * np.float64(Y[m, indices[k]])
            out = max(out, abs(s))
    return out


def _mode_sets(peaks, n_acc, Ys, sp, tws, mode_tol):
    """The modes the deflection (with the twist) and the acceleration keep
    (:func:`interaction.solver.moving_load_stations.kept_modes`), and the bounds left out
    relative to each output's scale, and the scales (m; m at the gauge; m/s2). ``sp``: the
    station space (:func:`_station_space`), ``tws``: the twist (:func:`_twist_setup`).
    ``mode_tol`` 0: every mode, the bounds 0 and the scales not formed (NaN)."""
    if mode_tol == 0:        # every mode kept: no bound to form, no scale to find
        outs = ("disp", "twist", "acc") if tws[6].shape[0] else ("disp", "acc")
        return (np.arange(peaks.shape[1]), np.arange(n_acc), dict.fromkeys(outs, 0.0),
                dict.fromkeys(outs, float("nan")))
    pd, pa = peaks[0], peaks[1, :n_acc]
    phi_st, colmax = sp["phi_st"], sp["phi_max"]
    T, Tphi, Tphi_max = tws[6], tws[7], tws[8]
    scale_d = float(np.abs(Ys).max())
    keep_d, bound_d = kept_modes(pd, phi_st, scale_d, mode_tol, colmax)
    bounds = dict(disp=bound_d / scale_d if scale_d > 0 else 0.0)
    scales = dict(disp=scale_d)
    if T.shape[0]:
        scale_t = _csr_absmax(T.indptr, T.indices, T.data, Ys)
        keep_t, bound_t = kept_modes(pd, Tphi, scale_t, mode_tol, Tphi_max)
        keep_d = np.union1d(keep_d, keep_t)
        bounds["twist"] = bound_t / scale_t if scale_t > 0 else 0.0
        scales["twist"] = scale_t
    scale_a = float((pa * colmax[:n_acc]).max()) if n_acc else 0.0
    keep_a, bound_a = kept_modes(pa, phi_st[:, :n_acc], scale_a, mode_tol, colmax[:n_acc])
    bounds["acc"] = bound_a / scale_a if scale_a > 0 else 0.0
    scales["acc"] = scale_a
    return keep_d, keep_a, bounds, scales

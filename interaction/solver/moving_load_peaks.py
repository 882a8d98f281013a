"""The envelopes of the moving-load passage: running maxima over blocks of steps, refined
between the samples (:func:`_peak`), and the extremes of the output histories.

The fold (:func:`_reduce`) and its plain-numpy twin (:func:`_reduce_numpy`) keep, per rail
station, the largest and smallest deflection, crawling deflection and largest |acceleration|
with their times, and the largest |twist| per base.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__: list[str] = []


@njit(cache=True, inline="always")
def _peak(env, tenv, j, p2, p1, c, g, refine):
    """Fold sample ``c`` (step ``g``) into the running maximum ``env[j]`` (at ``tenv[j]``, in
    steps), and, with ``refine``, the parabola's peak through the three samples ``p2, p1, c``
    (steps g-2 .. g) when the middle one is a local maximum: the sampled maximum of a smooth
    signal errs by O((w dt)**2), the parabola's by O((w dt)**4) (Smith, *Spectral Audio
    Signal Processing*, "Quadratic interpolation of spectral peaks"), so a coarser step samples
    the peaks as well as a fine one."""
    if c > env[j]:
        env[j] = c
        tenv[j] = g
    # the parabola's peak exceeds p1 by at most |c - p2| / 8: most samples stop at this test
    if refine and g >= 2 and p1 + 0.125 * abs(c - p2) > env[j] and p1 >= p2 and p1 >= c:
        d = p2 - 2.0 * p1 + c
        if d < 0.0:
            val = p1 - 0.125 * (c - p2) ** 2 / d
            if val > env[j]:
                env[j] = val
                tenv[j] = g - 1 + 0.5 * (p2 - c) / d


@njit(cache=True, inline="always")
def _peak_abs(env, tenv, j, p2, p1, c, g, refine):
    """:func:`_peak` of ``|signal|``: the parabola through the signed samples in the sign of the
    middle one (|.| has a kink where the signal crosses zero, the signal itself none)."""
    s = 1.0 if p1 >= 0.0 else -1.0
    if abs(c) > env[j]:
        env[j] = abs(c)
        tenv[j] = g
    _peak(env, tenv, j, s * p2, s * p1, s * c, g, refine)


@njit(cache=True)
def _column_bounds(X, pv, absolute):
    """Per column of a block ``X`` (nb, n) with the two samples before it ``pv`` (2, n): the
    largest sample ``max(p1)`` (of ``|X|`` with ``absolute``) and that of ``-X`` (row 1), and
    ``max|c - p2| / 8``, the most a refined peak (:func:`_peak`) can exceed its middle
    sample: no sample or refined peak of the block exceeds their sum."""
    nb, n = X.shape
    out = np.empty((2, n))
    hi = np.empty(n)
    lo = np.empty(n)
    dd = np.zeros(n)
    for j in range(n):
        hi[j] = abs(pv[0, j]) if absolute else pv[0, j]
        lo[j] = pv[0, j]
    for m in range(nb):
        for j in range(n):
            c = np.float64(X[m, j])
            p2 = pv[1 - m, j] if m < 2 else np.float64(X[m - 2, j])
            d = abs(c - p2)
            if d > dd[j]:
                dd[j] = d
            v = abs(c) if absolute else c
            if v > hi[j]:
                hi[j] = v
            if c < lo[j]:
                lo[j] = c
    for j in range(n):
        dd[j] *= 0.125
        out[0, j] = hi[j]
        out[1, j] = -lo[j]
    return out, dd


@njit(cache=True)
def _fold(X, m0, env, tenv, prev, both, absolute, refine):
    """Fold a block ``X`` (nb, n) of one quantity into its running envelopes.

    ``env``, ``tenv`` (1 or 2, n): the maxima of ``X`` (``|X|`` with ``absolute``) in row 0,
    of ``-X`` in row 1 with ``both``, and their times in samples (fractional where refined);
    ``prev`` (2, n): the samples one and two before the block's first row (sample ``m0``),
    carried across blocks for the peak refinement (:func:`_peak`), updated.

    A station's envelope is swept only where the block can raise it (:func:`_column_bounds`:
    no sample or refined peak of the block reaches the running maximum elsewhere), and within
    the sweep :func:`_peak` runs only where the sample or the one before it reaches the
    threshold ``max(env, hi) - dd / 8`` (``hi`` the block's largest sample, ``dd / 8`` the
    most a refined peak exceeds its middle sample): the envelope after the block is at least
    ``max(env, hi)``, and a sample or a parabola below the threshold cannot reach it. The
    result is that of sweeping every sample (the same operations on the samples that can
    count, in the same order); the rows are swept in memory order."""
    nb, n = X.shape
    top, dd8 = _column_bounds(X, prev, absolute)
    sel = np.empty(n, np.int64)
    thr = np.full((2, n), np.inf)
    ns = 0
    for j in range(n):
        k0 = top[0, j] + dd8[j] > env[0, j]
        k1 = both and top[1, j] + dd8[j] > env[1, j]
        if k0 or k1:
            sel[ns] = j
            ns += 1
            if k0:
                thr[0, j] = max(env[0, j], top[0, j]) - dd8[j]
            if k1:
                thr[1, j] = max(env[1, j], top[1, j]) - dd8[j]
    if ns:
        x1 = prev[0].copy()
        x2 = prev[1].copy()
        e0, t0 = env[0], tenv[0]
        r1 = min(1, env.shape[0] - 1)
        e1, t1 = env[r1], tenv[r1]
        for m in range(nb):
            g = m0 + m
            for jj in range(ns):
                j = sel[jj]
                x = np.float64(X[m, j])
                p1 = x1[j]
                if absolute:
                    if abs(x) >= thr[0, j] or abs(p1) >= thr[0, j]:
                        _peak_abs(e0, t0, j, x2[j], p1, x, g, refine)
                else:
                    if x >= thr[0, j] or p1 >= thr[0, j]:
                        _peak(e0, t0, j, x2[j], p1, x, g, refine)
                    if -x >= thr[1, j] or -p1 >= thr[1, j]:
                        _peak(e1, t1, j, -x2[j], -p1, -x, g, refine)
                x2[j] = p1
                x1[j] = x
    if nb >= 2:
        for j in range(n):
            prev[0, j] = np.float64(X[nb - 1, j])
            prev[1, j] = np.float64(X[nb - 2, j])
    elif nb == 1:
        for j in range(n):
            prev[1, j] = prev[0, j]
            prev[0, j] = np.float64(X[0, j])


@njit(cache=True)
def _twist_fold(Y, U, m0, idx, j0, w, tmax, tmax_t, tprev, scale, refine):
    """Fold a block's twist ``sum_p w[i, p] U[j0[i] + p] - U[idx[i]]`` into ``tmax``, ``tmax_t``
    (``tprev`` (2, n_tw): its two samples before the block) by :func:`_fold` of ``|twist|``.
    ``U`` (nb, n_pts): the cross-level; ``scale`` > 0: ``U`` is not read but formed row by
    row from ``Y``, ``(Y[:, :n_pts] - Y[:, n_pts:2 n_pts]) scale`` (two rails on the same
    stations)."""
    npt = U.shape[1]
    u = np.empty(npt)
    tb = np.empty((Y.shape[0], idx.shape[0]))
    for m in range(Y.shape[0]):
        for j in range(npt):
            u[j] = (Y[m, j] - Y[m, npt + j]) * scale if scale > 0 else U[m, j]
        for i in range(idx.shape[0]):
            tw = -u[idx[i]]
            for p in range(4):
                tw += w[i, p] * u[j0[i] + p]
            tb[m, i] = tw
    _fold(tb, m0, tmax.reshape(1, -1), tmax_t.reshape(1, -1), tprev, False, True, refine)


@njit(cache=True)
def _reduce(Y, Ys, Aa, U, m0, idx, j0, w, env, tenv, prev, tmax, tmax_t, tprev, scale, refine):
    """Fold a block of the three station quantities and the twist, sampled at the same steps,
    into the running envelopes (:func:`_fold`, :func:`_twist_fold`).

    ``env`` rows, all as maxima: ``Y``, ``-Y`` (dynamic), ``Ys``, ``-Ys`` (crawling), ``|Aa|``;
    ``tenv`` their times in samples. ``prev`` (2, 3, n): the samples of ``Y, Ys, Aa`` one and
    two before the block's first row. ``idx`` empty: no twist."""
    _fold(Y, m0, env[0:2], tenv[0:2], prev[:, 0], True, False, refine)
    _fold(Ys, m0, env[2:4], tenv[2:4], prev[:, 1], True, False, refine)
    _fold(Aa, m0, env[4:5], tenv[4:5], prev[:, 2], False, True, refine)
    if idx.shape[0]:
        _twist_fold(Y, U, m0, idx, j0, w, tmax, tmax_t, tprev, scale, refine)


def _reduce_numpy(Y, Ys, Aa, U, m0, idx, j0, w, env, tenv, prev, tmax, tmax_t, tprev, scale,
                  refine):
    """Plain-numpy twin of :func:`_reduce` (vectorised over the block's rows)."""
    if scale > 0:
        npt = U.shape[1]
        U = (Y[:, :npt] - Y[:, npt:2 * npt]) * scale
    nb = Y.shape[0]
    g = m0 + np.arange(nb)

    def fold(vals, pv, e, te, absolute):
        # vals (nb, k); pv (2, k): samples at steps m0-1, m0-2
        full = np.concatenate([pv[::-1], vals.astype(float)])          # steps m0-2 .. m0+nb-1
        if absolute:
            raw = np.abs(full[2:])
        else:
            raw = full[2:]
        i = raw.argmax(axis=0)
        v = raw[i, np.arange(raw.shape[1])]
        better = v > e
        e[better], te[better] = v[better], g[i[better]]
        if refine and m0 + nb >= 3:
            p2, p1, c = full[:-2], full[1:-1], full[2:]
            sg = np.where(p1 >= 0, 1.0, -1.0) if absolute else 1.0
            p2, p1, c = sg * p2, sg * p1, sg * c
            d = p2 - 2 * p1 + c
            ok = (g[:, None] >= 2) & (p1 >= p2) & (p1 >= c) & (d < 0)
            with np.errstate(divide="ignore", invalid="ignore"):
                val = np.where(ok, p1 - 0.125 * (c - p2) ** 2 / d, -np.inf)
                tt = g[:, None] - 1 + 0.5 * (p2 - c) / d
            i = val.argmax(axis=0)
            v = val[i, np.arange(val.shape[1])]
            better = v > e
            e[better], te[better] = v[better], tt[i, np.arange(val.shape[1])][better]
        pv[0], pv[1] = full[-1], full[-2]

    prev0 = prev.copy()
    for r, (arr, sgn, absolute) in enumerate(((Y, 1, False), (Y, -1, False), (Ys, 1, False),
                                              (Ys, -1, False), (Aa, 1, True))):
        k = (0, 0, 1, 1, 2)[r]
        pv = sgn * prev0[:, k]
        fold(sgn * arr, pv, env[r], tenv[r], absolute)
        if sgn > 0:
            prev[:, k] = pv
    if idx.size:
        tb = (U[:, j0[:, None] + np.arange(4)] * w).sum(axis=2) - U[:, idx]
        fold(tb, tprev, tmax, tmax_t, True)


def _history_extremes(h, refine):
    """Max and min over the steps of every column of ``h`` (n_t, k) and their times in steps,
    refined between the samples as :func:`_peak` does."""
    out = []
    for sg in (1.0, -1.0):
        v = sg * h
        i = v.argmax(axis=0)
        cols = np.arange(h.shape[1])
        best, tb = v[i, cols], i.astype(float)
        if refine and h.shape[0] >= 3:
            p2, p1, c = v[:-2], v[1:-1], v[2:]
            d = p2 - 2 * p1 + c
            ok = (p1 >= p2) & (p1 >= c) & (d < 0)
            with np.errstate(divide="ignore", invalid="ignore"):
                val = np.where(ok, p1 - 0.125 * (c - p2) ** 2 / d, -np.inf)
                tt = np.arange(1, h.shape[0] - 1)[:, None] + 0.5 * (p2 - c) / d
            k = val.argmax(axis=0)
            vk = val[k, cols]
            better = vk > best
            best[better], tb[better] = vk[better], tt[k, cols][better]
        out += [sg * best, tb]
    return out

"""The semi-analytic resonance prediction: each mode's response to the moving axle loads.

Duhamel's integral of every mode's generalized force under the train's constant axle loads
moving over the rail mode shapes (no time integration of the coupled system, no irregularity),
split into its quasi-static part and the envelope of its resonant part; the predicted response
at an observation point is the SRSS of the modes' resonant acceleration amplitudes, and its
prominent maxima over speed are the predicted resonances (:mod:`interaction.resonance.peaks`;
the paper's eq. 16 with the harmonic
``j`` and the coherence of the actual axle pattern over the actual shape, Fig. 8).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.interpolate import CubicSpline

from .closed_form import ResonanceInputError

__all__ = ["ModalPassage", "modal_passage"]


# nogil: the passages of several speeds (each its own call) may run on threads
@njit(cache=True, nogil=True)
def _axle_forces(s, ax, P, g0, g1, dx, length, F, Fs):
    """Add every axle's generalized force ``P g(s + a)`` and its slope to the rows of F, Fs.

    ``g0``, ``g1`` hold the mode shapes and their slopes on a uniform grid of step ``dx``
    along the track line (length ``length``); each axle reads them at its offset ``a`` by
    linear interpolation.
    """
    n, nm = F.shape
    for m in range(n):
        for a_i in range(ax.size):
            y = s[m] + ax[a_i]
            if y < 0.0 or y > length:
                continue
            pos = y / dx
            i = int(pos)
            th = pos - i
            w0 = P[a_i] * (1.0 - th)
            w1 = P[a_i] * th
            for j in range(nm):
                F[m, j] += w0 * g0[i, j] + w1 * g0[i + 1, j]
                Fs[m, j] += w0 * g1[i, j] + w1 * g1[i + 1, j]


@njit(cache=True, nogil=True)
def _envelopes(t, F, Fs, vel, zw, wd, lam):
    """Largest and final ``D`` of :func:`modal_passage` for every mode (columns of F).

    ``I(t) = int_0^t F(s) e^{-z w (t - s)} e^{-i wd s} ds`` by the trapezoid rule, stepped as
    ``I_m = I_{m-1} e^{-z w dt} + dt/2 (g_{m-1} e^{-z w dt} + g_m)`` (no growing exponential),
    and ``D = |I - F e^{-i wd t} / lam + V F_s e^{-i wd t} / lam**2| / wd``. Time runs in the
    outer loop (the rows of F are contiguous); on the uniform part of the grid the rotation
    ``e^{-i wd t}`` advances by one complex product per step instead of an exponential.
    """
    n_t, n_m = F.shape
    best = np.zeros(n_m)
    d = np.zeros(n_m)
    acc = np.zeros(n_m, dtype=np.complex128)
    g_prev = np.empty(n_m, dtype=np.complex128)
    rot = np.empty(n_m, dtype=np.complex128)
    inc = np.empty(n_m, dtype=np.complex128)
    dec = np.empty(n_m)
    c1 = np.empty(n_m, dtype=np.complex128)
    c2 = np.empty(n_m, dtype=np.complex128)
    for k in range(n_m):
        rot[k] = np.exp(-1j * wd[k] * t[0])
        c1[k] = 1.0 / lam[k]
        c2[k] = vel / lam[k] ** 2
        g_prev[k] = F[0, k] * rot[k]
        d[k] = abs(-g_prev[k] * c1[k] + Fs[0, k] * rot[k] * c2[k])
        best[k] = d[k]
    h_prev = -1.0
    for m in range(1, n_t):
        h = t[m] - t[m - 1]
        uniform = abs(h - h_prev) <= 1e-12 * h
        if not uniform:
            for k in range(n_m):
                dec[k] = np.exp(-zw[k] * h)
                inc[k] = np.exp(-1j * wd[k] * h)
            h_prev = h
        for k in range(n_m):
            if uniform:
                rot[k] = rot[k] * inc[k]
            else:
                rot[k] = np.exp(-1j * wd[k] * t[m])
            g = F[m, k] * rot[k]
            acc[k] = acc[k] * dec[k] + 0.5 * h * (g_prev[k] * dec[k] + g)
            dk = abs(acc[k] - g * c1[k] + Fs[m, k] * rot[k] * c2[k])
            if dk > best[k]:
                best[k] = dk
            d[k] = dk
            g_prev[k] = g
    for k in range(n_m):
        best[k] /= wd[k]
        d[k] /= wd[k]
    return best, d


@dataclass(frozen=True)
class ModalPassage:
    """Resonant response of each mode to a train of moving forces (no interaction).

    Attributes
    ----------
    speeds : ndarray, shape (n_v,)
        Train speeds, m/s.
    modes : ndarray of int, shape (n_m,)
        Indices (0-based) of the modes evaluated.
    freq_hz : ndarray, shape (n_m,)
    q_amp : ndarray, shape (n_v, n_m)
        Largest envelope of the resonant part of the modal coordinate (the response minus its
        quasi-static part ``F / omega**2`` and that part's first correction, see
        :func:`modal_passage`) from the first axle's entry to the last axle's exit,
        mass-normalised units.
    q_free : ndarray, shape (n_v, n_m)
        Amplitude of the free vibration left when the last axle leaves.
    acc_amp : ndarray, shape (n_v, n_m)
        ``omega**2 * q_amp * |obs_phi|``: the mode's resonant acceleration amplitude at the
        observation point, m/s².
    """

    speeds: np.ndarray
    modes: np.ndarray
    freq_hz: np.ndarray
    q_amp: np.ndarray
    q_free: np.ndarray
    acc_amp: np.ndarray

    def srss(self):
        """Square root of the sum of squares of ``acc_amp`` over the modes, shape (n_v,), m/s².

        Examples
        --------
        >>> mp = ModalPassage(speeds=np.array([10.0]), modes=np.arange(2), freq_hz=np.ones(2),
        ...                   q_amp=np.zeros((1, 2)), q_free=np.zeros((1, 2)),
        ...                   acc_amp=np.array([[3.0, 4.0]]))
        >>> mp.srss().tolist()
        [5.0]
        """
        return np.sqrt(np.sum(self.acc_amp**2, axis=1))


def modal_passage(freq_hz, damping_ratio, track_x, track_phi, axle_x, axle_loads, speeds,
                  obs_phi=None, modes=None, steps_per_period=40):
    """Envelope of each mode's response to moving constant axle loads, by Duhamel's integral.

    For mode n (mass-normalised shape ``phi`` along the track line, circular frequency ``w``,
    damping ratio ``z``, ``w_d = w sqrt(1 - z**2)``, ``lam = z w - i w_d``, ``|lam| = w``) the
    generalized force of axle loads ``P_k`` at ``x_front(t) + a_k`` is
    ``F(t) = sum_k P_k phi(x_front(t) + a_k)`` (paper eq. 15 with the real shape instead of a
    sinusoid), and the modal coordinate is exactly

        q(t) = Im[e^{-lam t} Q(t)] / w_d,   Q(t) = int_0^t F(s) e^{lam s} ds.

    Integrating by parts twice splits off the quasi-static terms,
    ``e^{-lam t} Q = F / lam - F' / lam**2 + R``: ``Im[F / lam] / w_d = F / w**2`` is the static
    deflection, the ``F'`` term its first correction (an envelope of ``|F'| / w**3`` that
    would pose as an acceleration amplitude ``|F'| / w`` at low speed), and
    ``D(t) = |R| / w_d = |e^{-lam t} Q - F / lam + F' / lam**2| / w_d`` is the envelope of the
    resonant part. Once the train has left (F = F' = 0), ``D`` is the amplitude of the free
    vibration. ``q_amp`` is the largest ``D`` during the passage, ``q_free`` its value at the
    last axle's exit. This is the semi-analytic resonance
    prediction: it needs the mode shapes only, no time integration of the coupled system, and
    holds the coherence of the actual axle pattern over the actual shape (paper Fig. 8) and the
    build-up and damping over the finite train.

    Parameters
    ----------
    freq_hz, damping_ratio : array_like, shape (n_modes,)
        Natural frequencies, Hz, and modal damping ratios in [0, 1).
    track_x : array_like, shape (n_pts,)
        Stations of the track line, m (increasing); the shapes are 0 outside.
    track_phi : array_like, shape (n_pts, n_modes)
        Mass-normalised vertical mode shapes along the track line (the mean of the rails for a
        wheelset on both rails), m per unit modal coordinate; interpolated by a cubic spline.
    axle_x : array_like, shape (n_ax,)
        Axle positions relative to the leading axle, m (<= 0 behind it).
    axle_loads : array_like, shape (n_ax,)
        Axle (or wheel) loads, N.
    speeds : array_like, shape (n_v,)
        Speeds, m/s (> 0).
    obs_phi : array_like, shape (n_modes,), optional
        Mode shapes at the observation point; default ones (``acc_amp = w**2 q_amp``).
    modes : array_like of int, optional
        Mode indices to evaluate; default all.
    steps_per_period : int
        Integration points per period of the highest mode evaluated at the lowest speed (the
        trapezoid rule on the oscillating integrand errs by about ``(2 pi / n)**2 / 12``, 0.2 %
        at 40).

    Returns
    -------
    ModalPassage

    Raises
    ------
    ResonanceInputError
        Stations not increasing or shapes of another shape, frequencies <= 0, damping outside
        [0, 1), axle positions > 0 or of another length than the loads, speeds not finite and
        > 0, mode indices out of range, or ``obs_phi`` of another length.

    Examples
    --------
    One load over a simply supported beam's first mode ``sqrt(2/(m L)) sin(pi x / L)``,
    undamped, leaves a free vibration of amplitude
    ``P sqrt(2/(m L)) 2 w0 |cos(w L / 2V)| / (w |w**2 - w0**2|)``, ``w0 = pi V / L``:

    >>> L, m, P, V, f = 20.0, 1e4, 1e5, 30.0, 4.0
    >>> x = np.linspace(0, L, 201)
    >>> phi = np.sqrt(2 / (m * L)) * np.sin(np.pi * x / L)[:, None]
    >>> mp = modal_passage([f], [0.0], x, phi, [0.0], [P], [V])
    >>> w, w0 = 2 * np.pi * f, np.pi * V / L
    >>> exact = P * np.sqrt(2 / (m * L)) * 2 * w0 * abs(np.cos(w * L / 2 / V)) / (w * (w**2 - w0**2))
    >>> bool(abs(mp.q_free[0, 0] / exact - 1) < 1e-3)
    True
    """
    f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    zeta = np.broadcast_to(np.asarray(damping_ratio, dtype=float), f.shape)
    x = np.asarray(track_x, dtype=float)
    phi = np.asarray(track_phi, dtype=float)
    if phi.ndim == 1:
        phi = phi[:, None]
    if x.ndim != 1 or phi.shape != (x.size, f.size) or x.size < 2 or np.any(np.diff(x) <= 0):
        raise ResonanceInputError(
            f"track_x must be increasing (n_pts,) and track_phi (n_pts, {f.size}); got "
            f"{x.shape} and {phi.shape}")
    if np.any(f <= 0) or np.any(zeta < 0) or np.any(zeta >= 1):
        raise ResonanceInputError("frequencies must be > 0 and damping ratios in [0, 1)")
    ax = np.atleast_1d(np.asarray(axle_x, dtype=float))
    P = np.atleast_1d(np.asarray(axle_loads, dtype=float))
    if ax.shape != P.shape or ax.ndim != 1 or ax.size < 1 or np.any(ax > 1e-9):
        raise ResonanceInputError(
            f"axle_x (<= 0, relative to the leading axle) and axle_loads must be 1-D of equal "
            f"length >= 1; got {ax.shape} and {P.shape}")
    v = np.atleast_1d(np.asarray(speeds, dtype=float))
    if v.size < 1 or np.any(~np.isfinite(v)) or np.any(v <= 0):
        raise ResonanceInputError(f"speeds must be finite and > 0 m/s, got {speeds!r}")
    sel = np.arange(f.size) if modes is None else np.asarray(modes, dtype=int).ravel()
    if sel.size == 0 or sel.min() < 0 or sel.max() >= f.size:
        raise ResonanceInputError(f"modes must be indices in 0..{f.size - 1}")
    obs = np.ones(f.size) if obs_phi is None else np.asarray(obs_phi, dtype=float).ravel()
    if obs.size != f.size:
        raise ResonanceInputError(f"obs_phi has {obs.size} values, expected {f.size}")
    f, zeta, obs = f[sel], zeta[sel], obs[sel]
    w = 2 * np.pi * f
    wd = w * np.sqrt(1 - zeta**2)
    lam = zeta * w - 1j * wd
    # One grid of the front position serves every speed: F(x_front) does not depend on the
    # speed, only the time weights do. Spacing: steps_per_period points per period of the
    # fastest mode at the slowest speed, and at most the median station spacing.
    dx = min(v.min() / (f.max() * int(steps_per_period)), float(np.median(np.diff(x))))
    # to one step after the last axle has left (F = F' = 0 there: q_free is a free vibration)
    n = int(np.ceil((x[-1] - x[0] - ax.min()) / dx)) + 2
    s = np.arange(n) * dx
    # the shape and its slope on the same uniform grid along the track, once; each axle reads
    # them at its offset by linear interpolation (error (2 pi dx / lambda)^2 / 8: 0.2 % for a
    # 5 m wavelength at dx = 0.1 m)
    spline = CubicSpline(x, phi[:, sel], axis=0)
    n_g = int(np.ceil((x[-1] - x[0]) / dx)) + 2
    xg = x[0] + np.arange(n_g) * dx
    ong = xg <= x[-1]
    g0 = np.zeros((n_g + 1, sel.size))
    g1 = np.zeros((n_g + 1, sel.size))
    g0[:n_g][ong] = spline(xg[ong])
    g1[:n_g][ong] = spline.derivative()(xg[ong])
    F = np.zeros((n, sel.size))
    Fs = np.zeros((n, sel.size))  # dF / d(x_front)
    _axle_forces(s, ax, P, g0, g1, dx, float(x[-1] - x[0]), F, Fs)
    del g0, g1, spline                       # the shape grids and the spline: not needed now
    q_amp = np.empty((v.size, sel.size))
    q_free = np.empty_like(q_amp)
    def one(iv):
        vel = float(v[iv])
        # faster trains need fewer points per metre for the same points per period
        stride = max(1, int(vel / v.min()))
        idx = np.arange(0, n, stride)
        if idx[-1] != n - 1:
            idx = np.append(idx, n - 1)
        t = s[idx] / vel
        # every point (the slowest speed): the arrays themselves, not copies
        Fi, Fsi = (F, Fs) if idx.size == n else (np.ascontiguousarray(F[idx]),
                                                  np.ascontiguousarray(Fs[idx]))
        q_amp[iv], q_free[iv] = _envelopes(t, Fi, Fsi, vel, zeta * w, wd, lam)

    # the speeds are independent and the compiled kernel releases the GIL: one thread per core
    with ThreadPoolExecutor(max_workers=min(v.size, os.cpu_count() or 1)) as ex:
        list(ex.map(one, range(v.size)))
    return ModalPassage(speeds=v, modes=sel, freq_hz=f, q_amp=q_amp, q_free=q_free,
                        acc_amp=q_amp * w**2 * np.abs(obs))

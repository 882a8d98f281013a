"""The resonance peaks of ``train-bridge assess``: which speeds are peaks, the speeds that
bracket each to the tolerance, and the mode behind each.

A peak is a local maximum of the deck acceleration or of the deflection against speed that
the study's resonance rule keeps (:func:`local_maxima`); it is bracketed by its best speed run
and the nearest speeds run on either side (:func:`refine_speeds`), and the mode behind it is
the one that carries the response at the governing station (:func:`modes_behind`).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..resonance.passage import modal_passage
from ..resonance.peaks import relative_prominence
from .layout import vehicle_length

__all__ = ["local_maxima", "modes_behind", "refine_speeds"]


def local_maxima(y, rel=0.1, min_prominence=0.05):
    """Indices of the peaks of ``y`` against speed that are refined: local maxima at least
    ``rel`` of the largest, interior ones with a relative prominence of at least
    ``min_prominence`` (:func:`interaction.resonance.peaks.relative_prominence` with the
    range's ends open), the ends as they are.

    The prominence rule is the study's resonance rule
    (:func:`interaction.resonance.peaks.resonance_peaks`), with the range's ends left open (a
    side that reaches the last speed before rising again does not count: counting its fall, a
    curve's largest value 3.5 % above the last speed would be a ripple): a whole-deck maximum over a 700 m deck of hundreds of modes ripples by a few per cent between
    resonances, and a ripple is no resonance to locate; the curve's largest value always is one.
    An end is kept as it is: the largest value may lie at the first or the last speed.

    Parameters
    ----------
    y : ndarray, shape (n_speeds,)
    rel : float
        Least height, relative to the largest.
    min_prominence : float
        Least relative prominence of an interior maximum.

    Returns
    -------
    list of int

    Examples
    --------
    >>> local_maxima(np.array([1.0, 3.0, 2.0, 2.5, 0.1, 0.2]))   # 0.2: below 10 % of 3
    [1, 3]
    >>> local_maxima(np.array([1.0, 3.0, 2.9, 2.95, 0.1, 0.2]))  # 2.95: a 1.7 % ripple
    [1]
    >>> local_maxima(np.array([1.0, 2.0, 3.0]))                   # the last speed is kept
    [2]
    >>> local_maxima(np.array([1.0, 3.0, 2.0, 4.0, 3.9, 3.85]))   # 4.0: the largest, 4 % above the end
    [1, 3]
    """
    y = np.asarray(y, dtype=float)
    if y.size == 0 or not np.isfinite(y).any():
        return []
    top = np.nanmax(y)
    out = []
    for i in range(y.size):
        left = y[i - 1] if i > 0 else -np.inf
        right = y[i + 1] if i < y.size - 1 else -np.inf
        if not (y[i] >= rel * top and y[i] >= left and y[i] >= right
                and (y[i] > left or y[i] > right)):
            continue
        if 0 < i < y.size - 1 and relative_prominence(y, i, open_ends=True) < min_prominence:
            continue
        out.append(i)
    return out


def _kmh(v):
    """The one float for a speed (m/s) given in km/h: dict keys must agree exactly."""
    return round(float(v), 6) / 3.6


def _value(r, output):
    """Deck acceleration or deflection of one stored passage."""
    if "acc_max" in r:
        if output == "deck_acc":
            return float(np.max(r["acc_max"]))
        return float(max(np.abs(r["disp_max"]).max(), np.abs(r["disp_min"]).max()))
    pre = "max:acc_filtered/" if output == "deck_acc" else "max:disp/"
    vals = [float(np.ravel(v)[0]) for k, v in r.items() if k.startswith(pre)]
    return max(vals) if vals else float("nan")


def _bracket(xs, ys, lo, hi):
    """The best sample of a peak and its two neighbours' distances: ``(k, left, right)``, ``k``
    the index of the best in ``xs``; a side at the end of the speed range counts 0 (the peak
    may be the range's end)."""
    k = int(np.argmax(ys))
    left = 0.0 if xs[k] <= lo + 1e-9 else (xs[k] - xs[k - 1] if k > 0 else np.inf)
    right = 0.0 if xs[k] >= hi - 1e-9 else (xs[k + 1] - xs[k] if k + 1 < xs.size else np.inf)
    return k, left, right


def _proposals(xs, ys, tol, lo, hi):
    """The speeds that narrow one peak's bracket, km/h (empty: both sides within ``tol``).

    Both sides wider than ``tol``: three speeds ``tol`` apart centred on the vertex of the
    parabola through the logarithms of the best sample and its neighbours (exact for a Gaussian
    peak; clipped inside the neighbours): a well-predicted peak is then closed in one round.
    One side wider: one speed on it, ``tol`` from the best (or half-way, when that closes the
    side).
    """
    k, left, right = _bracket(xs, ys, lo, hi)
    b, d = xs[k], 0.98 * tol          # 2 % inside tol: the rounding of the speeds keeps it
    if left <= tol and right <= tol:
        return []
    if left > tol and right > tol:
        a, c = xs[k - 1], xs[k + 1]
        fa, fb, fc = ys[k - 1], ys[k], ys[k + 1]
        if min(fa, fb, fc) > 0:      # the parabola of the logarithm: exact for a Gaussian peak
            fa, fb, fc = np.log(fa), np.log(fb), np.log(fc)
        den = (b - a) * (fb - fc) + (c - b) * (fb - fa)
        v = b if den <= 0 else b - 0.5 * ((b - a)**2 * (fb - fc) - (c - b)**2 * (fb - fa)) / den
        m = min(max(v, a + d), c - d)
        want = [m - d, m, m + d]
    elif right > tol:
        want = [b + (right / 2 if right <= 2 * tol else d)]
    else:
        want = [b - (left / 2 if left <= 2 * tol else d)]
    want = [round(w, 2) for w in want if lo - 1e-9 <= w <= hi + 1e-9]
    return [w for w in want if np.min(np.abs(xs - w)) > 0.02 * tol]


def refine_speeds(run, names, grid_kmh, step_kmh, tol_kmh, lo_kmh, hi_kmh):
    """Speeds near every peak until each is bracketed within ``tol_kmh`` of its best speed.

    A peak's bracket is its best speed run and the nearest speeds run on either side (both
    lower); the maximum of a unimodal curve lies between them, so within the larger of the two
    distances of the best speed. Each round adds, for every peak whose bracket is still wider
    than ``tol_kmh`` on a side, the speeds of :func:`_proposals` (all the peaks of a round at
    once): three speeds around the parabola's vertex while both sides are wide, one while one
    is: 3.2 passages a peak on the coarse girder's default assessment, from a 5 km/h grid to
    1 km/h (halving the step takes six).

    Parameters
    ----------
    run : callable(list of (name, m/s)) -> dict {(name, m/s): result}
        Runs (or loads) the passages asked for, all of a round at once.
    names : list of str
    grid_kmh : ndarray
        The speeds already run, km/h.
    step_kmh, tol_kmh, lo_kmh, hi_kmh : float
        Grid step, the peak tolerance and the speed range, km/h.

    Returns
    -------
    dict of str -> list of dict
        Per train, every peak: ``output``, ``speed_kmh`` (the best speed run), ``value``,
        ``h_kmh`` (the bracket's larger side: the peak lies within it of ``speed_kmh``).

    Examples
    --------
    One peak at 301.3 km/h on a 5 km/h grid (a Lorentzian: the log-parabola's vertex is off by
    0.5 km/h): three speeds around the vertex and one beside them close it within 1 km/h.

    >>> f = lambda v: 1.0 / (1.0 + ((v - 301.3) / 4.0) ** 2)
    >>> run = lambda items: {(n, v): {"acc_max": np.array([f(v * 3.6)]),
    ...                               "disp_max": np.array([0.0]), "disp_min": np.array([0.0])}
    ...                      for n, v in items}
    >>> pk = refine_speeds(run, ["t"], np.arange(280.0, 321.0, 5.0), 5.0, 1.0, 280.0, 320.0)
    >>> p = [q for q in pk["t"] if q["output"] == "deck_acc"][0]
    >>> p["speed_kmh"], p["h_kmh"] <= 1.0
    (300.94, True)
    """
    seen = dict(run([(n, _kmh(v)) for n in names for v in grid_kmh]))
    peaks, spans = {}, {}
    for n in names:
        peaks[n] = []
        for out in ("deck_acc", "deflection"):
            y = np.array([_value(seen[(n, _kmh(v))], out) for v in grid_kmh])
            for i in local_maxima(y):
                # the peak's own stretch of the curve: between the grid's neighbours
                lo = float(grid_kmh[max(i - 1, 0)])
                hi = float(grid_kmh[min(i + 1, grid_kmh.size - 1)])
                peaks[n].append({"output": out, "speed_kmh": float(grid_kmh[i]),
                                 "value": float(y[i]), "h_kmh": float(step_kmh)})
                spans[(n, len(peaks[n]) - 1)] = (lo, hi)

    def samples(n, j):
        lo, hi = spans[(n, j)]
        xs = np.array(sorted({round(v * 3.6, 6) for (m, v) in seen
                              if m == n and lo - 1e-9 <= v * 3.6 <= hi + 1e-9}))
        out = peaks[n][j]["output"]
        return xs, np.array([_value(seen[(n, _kmh(x))], out) for x in xs])

    for _ in range(64):                      # a bound, never reached: each round narrows
        want = set()
        for n, pk in peaks.items():
            for j in range(len(pk)):
                xs, ys = samples(n, j)
                want |= {(n, _kmh(w)) for w in _proposals(xs, ys, tol_kmh, lo_kmh, hi_kmh)}
        if not want:
            break
        seen.update(run(sorted(want)))
    for n, pk in peaks.items():
        for j, p in enumerate(pk):
            xs, ys = samples(n, j)
            k, left, right = _bracket(xs, ys, lo_kmh, hi_kmh)
            p.update(speed_kmh=float(xs[k]), value=float(ys[k]), h_kmh=float(max(left, right)))
    for n in peaks:       # two outputs peaking at the same speed: both kept, sorted
        peaks[n].sort(key=lambda p: (p["speed_kmh"], p["output"]))
    return peaks


def modes_behind(bridge, train, peaks, series, workers=1):
    """The mode with the largest modal response at each peak, and its order i of v = f D / i,
    written into each peak's dict (``mode``, 1-based; ``freq_hz``, ``i``, ``D_m``,
    ``rule_speed_kmh``).

    A train of axle loads: from its passage at the peak's speed, the mode whose largest
    acceleration (a deck-acceleration peak) or dynamic increment ``q - p / w**2`` (a deflection
    peak) times its shape at the governing station is the largest (``mode_peaks``,
    :func:`interaction.solver.moving_load_passage`): the mode that carries the computed response
    there. A car train: each mode's resonant envelope at the observation output by Duhamel's
    integral (:func:`interaction.resonance.passage.modal_passage`; its interaction passage
    keeps no modal history), the peaks on ``min(workers, 2)`` threads.
    """
    if not peaks:
        return
    d = vehicle_length(train)
    axles = series["kind"] == "axles"
    if not axles:
        x = bridge.rail_x[0]
        shapes = bridge.shapes_at(x)
        ax = train.wheel_positions()
        loads = np.ones(ax.size)     # the axle pattern decides the mode, not the load's size
        obs = bridge.obs_phi[0] if bridge.obs_phi.shape[0] else None

        def duhamel(p):
            """The mode with the largest resonant envelope at the peak's speed: one speed per
            call (the grid of modal_passage is set by its slowest speed, so a peak's mode does
            not depend on the other peaks)."""
            mp = modal_passage(bridge.freq_hz, bridge.damping_ratio, x, shapes, ax, loads,
                               np.array([p["speed_kmh"] / 3.6]), obs_phi=obs,
                               steps_per_period=12)
            acc = p["output"] == "deck_acc"
            resp = mp.acc_amp[0] if acc else mp.q_amp[0] * (1.0 if obs is None else np.abs(obs))
            k = int(np.argmax(resp))
            return int(mp.modes[k]), float(mp.freq_hz[k])

        # the peaks on up to two threads, as many as the assessment's workers: the compiled
        # kernels release the GIL, the rest holds it (1.47 x on two cores), and each passage
        # holds ~0.9 GB on the reference girder
        n_thr = max(1, min(len(peaks), int(workers), os.cpu_count() or 1, 2))
        with ThreadPoolExecutor(max_workers=n_thr) as ex:
            found = list(ex.map(duhamel, peaks))
    for ip, p in enumerate(peaks):
        iv = int(np.argmin(np.abs(series["speeds"] * 3.6 - p["speed_kmh"])))
        v = p["speed_kmh"] / 3.6
        if axles:
            acc = p["output"] == "deck_acc"
            # the governing station of the peak's output at that speed
            a = series["acc_max"][iv] if acc else np.maximum(np.abs(series["disp_min"][iv]),
                                                             np.abs(series["disp_max"][iv]))
            r, j = np.unravel_index(int(np.argmax(a)), a.shape)
            resp = series["mode_peaks"][iv, 1 if acc else 0] * np.abs(bridge.rail_phi[r, j])
            m = int(np.argmax(resp))
            f = float(bridge.freq_hz[m])
        else:
            m, f = found[ip]
        i = max(1, int(round(f * d / v)))
        p.update(mode=m + 1, freq_hz=f, i=i, D_m=d, rule_speed_kmh=f * d / i * 3.6)

"""``train-bridge assess``: the EN 1991-2 / EN 1990 dynamic assessment of a deck, end to end.

Every train of the ``[assess]`` table (:mod:`interaction.study.assess_config`) crosses the deck at
every speed from 40 m/s to 1.2 x the line speed (EN 1991-2:2003 6.4.6.2), each passage stored
as it finishes (:mod:`interaction.study.assess_runs`); near every peak of the deck acceleration and
of the deflection against speed, speeds are added around the best speed until the speeds run on
either side of it are within ``peak_tol_kmh`` (the true peak of a unimodal curve then lies
within that of a run speed; :func:`refine_speeds`). The checks (:mod:`interaction.study.assess_checks`) and the
resonances (each peak, and the mode with the largest modal response there, with its order ``i`` of ``v = f D / i``) are
written to ``OUT`` (:mod:`interaction.study.assess_report`).
"""

from __future__ import annotations

import copy
import logging
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ..resonance.passage import modal_passage
from ..resonance.peaks import relative_prominence
from ..solver.trains import Train
from . import store
from .assess_checks import make_checks
from .assess_config import PACKAGED_RAIL_SPACING_M, AssessConfig
from .assess_lm71 import lm71_rail_deflection, lm71_stress
from .assess_runs import run_items
from .assess_series import axle_series, car_series
from .en1991 import (
    assessment_speeds_kmh,
    determinant_length_continuous,
    phi2,
    phi3,
    phi_double_prime,
)
from .layout import vehicle_length
from .scenario import Scenario, ScenarioError

__all__ = ["local_maxima", "refine_speeds", "run_assessment", "with_damping"]

log = logging.getLogger(__name__)


def local_maxima(y, rel=0.1, min_prominence=0.05):
    """Indices of the peaks of ``y`` against speed that are refined: local maxima at least
    ``rel`` of the largest, interior ones with a relative prominence of at least
    ``min_prominence``, the ends as they are.

    The prominence rule is the study's resonance rule
    (:func:`interaction.resonance.peaks.resonance_peaks`): a whole-deck maximum over a 700 m deck
    of hundreds of modes ripples by a few per cent between resonances, and a ripple is no
    resonance to locate. An end is kept without it: the largest value may lie at the first or
    the last speed.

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
        if 0 < i < y.size - 1 and relative_prominence(y, i) < min_prominence:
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
    """The best sample of a peak and its two neighbours' distances: ``(b, fb, left, right)``;
    a side at the end of the speed range counts 0 (the peak may be the range's end)."""
    k = int(np.argmax(ys))
    left = 0.0 if xs[k] <= lo + 1e-9 else (xs[k] - xs[k - 1] if k > 0 else np.inf)
    right = 0.0 if xs[k] >= hi - 1e-9 else (xs[k + 1] - xs[k] if k + 1 < xs.size else np.inf)
    return k, left, right


def _proposals(xs, ys, tol, lo, hi):
    """The speeds that narrow one peak's bracket, km/h (empty: both sides within ``tol``).

    Both sides wider than ``tol``: three speeds ``tol`` apart centred on the vertex of the
    parabola through the logarithms of the best sample and its neighbours (exact for a Gaussian
    peak; clipped inside the neighbours): a well-predicted peak is then closed in one round. One side wider: one speed on it, ``tol`` from the best
    (or half-way, when that closes the side).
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
    is; about 3.5 passages a peak from a 5 km/h grid to 1 km/h (halving the step would take six).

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


def _mode_behind(bridge, train, peaks, series):
    """The mode with the largest modal response at each peak, and its order i of v = f D / i.

    A train of axle loads: from its passage at the peak's speed, the mode whose largest
    acceleration (a deck-acceleration peak) or dynamic increment ``q - p / w**2`` (a deflection
    peak) times its shape at the governing station is the largest (``mode_peaks``,
    :func:`interaction.solver.moving_load_passage`): the mode that carries the computed response
    there. A car train: each mode's resonant envelope at the observation output by Duhamel's
    integral (:func:`interaction.resonance.passage.modal_passage`; its interaction passage
    keeps no modal history).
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
    for p in peaks:
        iv = int(np.argmin(np.abs(series["speeds"] * 3.6 - p["speed_kmh"])))
        v = p["speed_kmh"] / 3.6
        acc = p["output"] == "deck_acc"
        if axles:
            # the governing station of the peak's output at that speed
            a = series["acc_max"][iv] if acc else np.maximum(np.abs(series["disp_min"][iv]),
                                                             np.abs(series["disp_max"][iv]))
            r, j = np.unravel_index(int(np.argmax(a)), a.shape)
            resp = series["mode_peaks"][iv, 1 if acc else 0] * np.abs(bridge.rail_phi[r, j])
            m = int(np.argmax(resp))
            f = float(bridge.freq_hz[m])
        else:
            # one speed per call: the grid of modal_passage is set by its slowest speed
            mp = modal_passage(bridge.freq_hz, bridge.damping_ratio, x, shapes, ax, loads,
                               np.array([v]), obs_phi=obs, steps_per_period=12)
            resp = mp.acc_amp[0] if acc else mp.q_amp[0] * (1.0 if obs is None else np.abs(obs))
            k = int(np.argmax(resp))
            m, f = int(mp.modes[k]), float(mp.freq_hz[k])
        i = max(1, int(round(f * d / v)))
        p.update(mode=m + 1, freq_hz=f, i=i, D_m=d, rule_speed_kmh=f * d / i * 3.6)


def with_damping(bridge, damping_ratio=None):
    """A copy of ``bridge`` with every mode's damping ratio set to ``damping_ratio`` (None:
    the modes' own); the modes themselves are shared, not copied.

    Examples
    --------
    >>> from interaction.solver.modal_bridge import ModalBridge
    >>> b = ModalBridge.simply_supported(L=20.0, EI=2e10, mass_per_m=1e4, n_modes=2)
    >>> with_damping(b, 0.02).damping_ratio.tolist(), b.damping_ratio.tolist()
    ([0.02, 0.02], [0.0, 0.0])
    """
    b = copy.copy(bridge)
    if damping_ratio is not None:
        b.damping_ratio = np.full(bridge.n_modes, float(damping_ratio))
    return b


def _static_ref(track, train, sim_kw, store_dir):
    from ..solver.static import static_response

    key = store.digest({"bridge": store.bridge_hash(track), "train": train,
                        "static": "quasi-static", "simulate": sim_kw}, "static")
    path = Path(store_dir) / f"static_{key[:12]}.npz"
    got = store.load_arrays(path, key)
    if got is not None:
        return got[0]
    stat = static_response(track, train, simulate_kwargs=sim_kw)
    store.save_arrays(path, stat, {"key": key})
    return stat


def rail_spacing_of(bridge, configured=None):
    """The distance of the two modelled rails, m: ``configured`` if given, else the modes
    file's ``meta["rail_spacing"]`` (rebuild-modes records the rails' transverse positions),
    else 1.505 m (``rails.rail_spacing`` of the packaged girder configs) with a warning: a
    modes file written before the positions were recorded.

    Examples
    --------
    >>> from interaction.solver.modal_bridge import ModalBridge
    >>> b = ModalBridge.simply_supported(L=10.0, EI=1e9, mass_per_m=1e3, n_modes=2)
    >>> b.meta["rail_spacing"] = 1.5
    >>> rail_spacing_of(b), rail_spacing_of(b, 1.435)
    (1.5, 1.435)
    """
    if configured:
        return float(configured)
    got = bridge.meta.get("rail_spacing")
    if got:
        return float(got)
    log.warning("assess: the modes file does not record the rails' transverse positions "
                "(meta 'rail_spacing': written before they were recorded); the rails are taken "
                "%.3f m apart (rails.rail_spacing of the packaged girders): rebuild the modes, or "
                "give rail_spacing_m", PACKAGED_RAIL_SPACING_M)
    return PACKAGED_RAIL_SPACING_M


def _prepare_trains(bridge, cfg, store_dir):
    """Trains, their settings and cache inputs, the car trains' tracks and static references."""
    from .preparation import setup

    trains, settings, common, tracks, statics = {}, {}, {}, {}, {}
    rail_spacing = rail_spacing_of(bridge, cfg.rail_spacing_m)
    bh = store.bridge_hash(bridge)
    for name in cfg.trains:
        t = Train.load(name)
        trains[name] = t
        if not t.vehicles:
            settings[name] = {"kind": "axles", "gauge": cfg.gauge_m,
                              "rail_spacing": float(rail_spacing)}
            common[name] = {"bridge": bh, "train": t, "settings": settings[name]}
            continue
        sc = Scenario(train=name, irregularity=cfg.irregularity, rail_pads=cfg.rail_pads,
                      min_participation=cfg.min_participation, solver=cfg.solver)
        track, t2, _, irr, sim_kw = setup(bridge, sc, store_dir)
        tracks[name] = track
        statics[name] = _static_ref(track, t2, sim_kw, store_dir)
        settings[name] = {"kind": "cars", "irregularity": irr, "simulate_kwargs": sim_kw,
                          "content_hz": 30.0}
        common[name] = {"bridge": store.bridge_hash(track), "train": t2,
                        "settings": settings[name]}
    return trains, settings, common, tracks, statics, float(rail_spacing)


def _code_context(bridge, cfg):
    spans = cfg.spans_m or bridge.meta.get("spans")
    if not spans:
        spans = [bridge.x_end - bridge.x_start]
        log.warning("assess: the modes record no spans: the deck taken as one span of %.1f m "
                    "(give spans_m)", spans[0])
    L_phi = cfg.determinant_length_m or determinant_length_continuous(spans)
    Phi = (phi2 if cfg.dynamic_factor_kind == "phi2" else phi3)(L_phi)
    # phi'' of Annex C: alpha = 1 above 22 m/s, so one value holds for all the speeds (>= 40 m/s)
    pdd = phi_double_prime(L_phi, float(bridge.freq_hz[0]), 40.0)
    lm_st, lm_obs = lm71_stress(bridge, cfg.alpha)
    return {"track": cfg.track, "Phi": float(Phi), "L_phi": float(L_phi), "phi_dd": float(pdd),
            "lm71_rail": lm71_rail_deflection(bridge, cfg.alpha), "lm71_stress": lm_st,
            "lm71_obs": lm_obs, "stress_names": list(bridge.stress_names),
            "obs_names": list(bridge.obs_names), "x": bridge.rail_x,
            "spans": [float(s) for s in spans], "x_start": float(bridge.x_start),
            "alpha": float(cfg.alpha)}


def run_assessment(bridge, cfg: AssessConfig, out_dir, quiet=False, modes_label=""):
    """Run the assessment of ``cfg`` on ``bridge`` and write its files to ``out_dir``.

    Parameters
    ----------
    bridge : ModalBridge
        The deck's modes (two rails for the twist).
    cfg : AssessConfig
    out_dir : path
        ``assessment.json``, ``maxima.csv``, ``envelopes.npz``, ``report.md``,
        ``report.html``; the passages in ``out_dir/store`` (resumable).
    quiet : bool
        No progress bar.
    modes_label : str
        How the modes are named in the report.

    Returns
    -------
    dict
        The content of ``assessment.json`` (``checks``, ``resonances``, ``inputs``,
        ``provenance``), with ``computed``: the passages computed in this run.

    Raises
    ------
    ScenarioError
        ``out_dir`` is a file.
    SweepRunError
        A passage failed; the ones finished before are stored.
    """
    from .assess_report import write_assessment

    t0 = time.perf_counter()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"-o {out}: exists and is not a folder")
    store_dir = out / "store"
    store_dir.mkdir(parents=True, exist_ok=True)
    bridge = with_damping(bridge, cfg.damping_ratio)
    trains, settings, common, tracks, statics, spacing = _prepare_trains(bridge, cfg, store_dir)
    bridges = {"deck": bridge, "track": tracks}
    grid = assessment_speeds_kmh(cfg.line_speed_kmh, cfg.speed_step_kmh)
    results, computed = {}, [0]

    def run(items):
        """Run the passages of one round (all trains at once) and keep them."""
        got, n = run_items(items, bridges, trains, settings, common, store_dir, cfg.workers,
                           cfg.scheduler, cfg.scheduler_timeout, quiet, results)
        computed[0] += n
        return got

    # the LM71 influence lines and the code's factors need no passage: formed in a thread of
    # this process while the workers run the passages, not after them
    with ThreadPoolExecutor(max_workers=1) as pool:
        code_ctx = pool.submit(_code_context, bridge, cfg)
        peaks = refine_speeds(run, list(trains), grid, cfg.speed_step_kmh, cfg.peak_tol_kmh,
                              float(grid[0]), float(grid[-1]))
        ctx = code_ctx.result()
    series = {}
    for n in trains:
        v = np.array(sorted(s for (m, s) in results if m == n))
        rr = {s: results[(n, s)] for s in v}
        series[n] = (axle_series(rr, v, cfg.stress_limit_pa) if settings[n]["kind"] == "axles"
                     else car_series(rr, v, statics[n], cfg.stress_limit_pa))
        _mode_behind(bridge, trains[n], peaks[n], series[n])
        for p in peaks[n]:
            iv = int(np.argmin(np.abs(series[n]["speeds"] * 3.6 - p["speed_kmh"])))
            p["valid"] = bool(series[n]["valid"][iv])
    checks = make_checks(series, ctx)
    inputs = {k: getattr(cfg, k) for k in cfg.__dataclass_fields__
              if k not in ("solver", "rebuild")}
    inputs.update(rail_spacing_m_used=spacing, determinant_length_m_used=ctx["L_phi"],
                  spans_m_used=ctx["spans"], Phi=ctx["Phi"], phi_double_prime=ctx["phi_dd"],
                  speeds_kmh=[float(s) for s in grid], damping_ratio_used=float(
                      np.median(bridge.damping_ratio)), modes=modes_label or cfg.modes,
                  n_modes=int(bridge.n_modes), n_rails=int(bridge.n_rails),
                  f1_hz=float(bridge.freq_hz[0]))
    doc = {"checks": checks, "resonances": peaks, "inputs": inputs,
           "provenance": {"version": store.package_version(),
                          "bridge_hash": store.bridge_hash(bridge),
                          "code": store.code_fingerprint(), "computed": computed[0],
                          "passages": len(results), "wall_s": time.perf_counter() - t0}}
    write_assessment(out, doc, series, ctx, trains)
    doc["computed"] = computed[0]
    return doc

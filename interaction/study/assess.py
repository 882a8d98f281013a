"""``train-bridge assess``: the EN 1991-2 / EN 1990 dynamic assessment of a deck, end to end.

Every train of the ``[assess]`` table (:mod:`interaction.study.assess_config`) crosses the deck at
every speed from 40 m/s to 1.2 x the line speed (EN 1991-2:2003 6.4.6.2), each passage stored
as it finishes (:mod:`interaction.study.assess_runs`); near every peak of the deck acceleration and
of the deflection against speed, speeds are added around the best speed until the speeds run on
either side of it are within ``peak_tol_kmh`` (the true peak of a unimodal curve then lies
within that of a run speed; :mod:`interaction.study.assess_peaks`). The checks
(:mod:`interaction.study.assess_checks`) and the resonances (each peak, and the mode with the
largest modal response there, with its order ``i`` of ``v = f D / i``) are written to ``OUT``
(:mod:`interaction.study.assess_report`).
"""

from __future__ import annotations

import contextlib
import copy
import logging
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from ..solver.trains import Train
from . import executors, store
from .assess_checks import make_checks
from .assess_config import PACKAGED_RAIL_SPACING_M, AssessConfig
from .assess_lm71 import lm71_rail_deflection, lm71_stress
from .assess_peaks import modes_behind, refine_speeds
from .assess_runs import run_items, run_passage
from .assess_series import axle_series, car_series
from .en1991 import (
    assessment_speeds_kmh,
    determinant_length_continuous,
    phi2,
    phi3,
    phi_double_prime,
)
from .scenario import Scenario, ScenarioError

__all__ = ["run_assessment", "with_damping"]

log = logging.getLogger(__name__)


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
    """The code's factors and the LM71 static response, on one BLAS thread: formed while the
    workers' passages hold the cores."""
    with threadpool_limits(limits=1, user_api="blas"):
        return _code_context_on(bridge, cfg)


def _code_context_on(bridge, cfg):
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

    # one pool of workers for every round of the refinement: each worker starts, receives the
    # bridges and builds their caches once, not once a round
    procs = (executors.open_pool(cfg.workers, run_passage, bridges, trains)
             if int(cfg.workers) > 1 and not cfg.scheduler else None)

    def run(items):
        """Run the passages of one round (all trains at once) and keep them."""
        got, n = run_items(items, bridges, trains, settings, common, store_dir, cfg.workers,
                           cfg.scheduler, cfg.scheduler_timeout, quiet, results, pool=procs)
        computed[0] += n
        return got

    # the LM71 influence lines and the code's factors need no passage: formed in a thread of
    # this process while the workers run the passages, not after them
    with procs or contextlib.nullcontext(), ThreadPoolExecutor(max_workers=1) as thread:
        code_ctx = thread.submit(_code_context, bridge, cfg)
        peaks = refine_speeds(run, list(trains), grid, cfg.speed_step_kmh, cfg.peak_tol_kmh,
                              float(grid[0]), float(grid[-1]))
        ctx = code_ctx.result()
    series = {}
    for n in trains:
        v = np.array(sorted(s for (m, s) in results if m == n))
        rr = {s: results[(n, s)] for s in v}
        series[n] = (axle_series(rr, v, cfg.stress_limit_pa) if settings[n]["kind"] == "axles"
                     else car_series(rr, v, statics[n], cfg.stress_limit_pa))
        modes_behind(bridge, trains[n], peaks[n], series[n], cfg.workers)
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

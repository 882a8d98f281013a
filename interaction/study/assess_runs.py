"""The passages of an assessment: one (train, speed) each, stored as it finishes, resumable.

A train of axle loads (HSLM-A, ``kind = "axles"``) crosses the deck by the linear moving-load
path (:func:`interaction.solver.moving_load.moving_load_passage`: whole-deck envelopes); a train
with car bodies through the interaction solver (:func:`interaction.study.sweep.run_speed`, the
study's unit of work: the maxima at the observation and stress outputs, the car-body
acceleration, the unloading and the smallest contact force). Each result is written to
``<store>/<train>_<speed>kmh_<key>.npz`` under the hash of its inputs and of the code that
computes it (:mod:`interaction.study.store`); a run that finds the file loads it. The passages run
on the sweep's executors (:mod:`interaction.study.executors`): here, on local processes or Dask.
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import numpy as np

from . import executors, store
from ..solver.moving_load import moving_load_passage
from .sweep import run_speed

__all__ = ["ASSESS_MODULES", "run_passage", "item_key", "item_path", "run_items",
           "compiles_apart"]

log = logging.getLogger(__name__)

#: The modules whose code computes a stored passage (its cache key holds their source).
ASSESS_MODULES = tuple(sorted(set(store.MODULES["speed"]) | {
    "interaction.solver.moving_load", "interaction.solver.moving_load_recursion",
    "interaction.solver.moving_load_stations", "interaction.solver.moving_load_peaks",
    "interaction.solver.envelopes",
    "interaction.solver.content", "interaction.study.assess_runs"}))

_ENV_FIELDS = ("x", "disp_max", "disp_min", "stat_max", "stat_min", "acc_max", "twist_x",
               "twist_max", "stress_max", "stress_min", "stress_stat_max", "stress_stat_min")


def run_passage(bridges, trains, name, speed, settings, key):
    """One passage of train ``name`` at ``speed`` (m/s), reduced to what the checks need.

    Parameters
    ----------
    bridges : dict
        ``"deck"``: the ModalBridge of the moving-load path; ``"track"``: per car train, the
        bridge its wheels run on (:func:`interaction.study.preparation.setup`).
    trains : dict of str -> Train
    name : str
    speed : float
        m/s.
    settings : dict
        ``kind`` ``"axles"`` (keys ``gauge``, ``rail_spacing``) or ``"cars"`` (keys
        ``irregularity``, ``simulate_kwargs``, ``content_hz``).
    key : str
        The cache key, stored with the result.

    Returns
    -------
    dict of str -> ndarray
        Axles: the envelopes' arrays (:class:`interaction.solver.envelopes.Envelopes`, m, m/s²,
        Pa; the twist in m per 3 m base at the gauge) and ``mode_peaks`` (2, n_modes: every
        mode's largest dynamic increment and acceleration, the modes behind a peak). Cars:
        ``max:<key>`` of :class:`interaction.study.maxima.SpeedResult`. Both: ``speed`` and ``wall_s``.
    """
    t0 = time.perf_counter()
    train = trains[name]
    if settings["kind"] == "axles":
        env = moving_load_passage(bridges["deck"], train, float(speed),
                                  gauge=settings["gauge"], rail_spacing=settings["rail_spacing"])
        out = {f: np.asarray(getattr(env, f), dtype=float) for f in _ENV_FIELDS}
        out["twist_max_t"] = np.asarray(env.twist_max_t, dtype=float)
        out["acc_max_t"] = np.asarray(env.acc_max_t, dtype=float)
        out["mode_peaks"] = np.asarray(env.meta["mode_peaks"], dtype=float)
    else:
        r = run_speed(bridges["track"][name], train, float(speed), settings["irregularity"],
                      (0,), settings["simulate_kwargs"], key, settings["content_hz"])
        out = {f"max:{k}": np.asarray(v, dtype=float) for k, v in r.maxima.items()}
    out["speed"] = np.array(float(speed))
    out["wall_s"] = np.array(time.perf_counter() - t0)
    return out


def item_key(common: dict, name: str, speed: float, code: str | None = None) -> str:
    """Cache key of one passage: its inputs and the code of :data:`ASSESS_MODULES` (``code``:
    their fingerprint, when the caller has it: one per round, not one per passage).

    Examples
    --------
    >>> a = item_key({"bridge": "b"}, "hslm_a1", 50.0)
    >>> a == item_key({"bridge": "b"}, "hslm_a1", 50.0), a == item_key({"bridge": "b"}, "hslm_a1", 51.0)
    (True, False)
    """
    return store.fingerprint({"inputs": {**common, "train_name": name, "speed": float(speed)},
                              "code": code or store.code_fingerprint(ASSESS_MODULES),
                              "format": store.FORMAT_VERSION})


def item_path(store_dir, name: str, speed: float, key: str) -> Path:
    """``<store_dir>/<train>_<km/h>kmh_<key[:12]>.npz``."""
    return Path(store_dir) / f"{Path(name).stem}_{speed * 3.6:08.3f}kmh_{key[:12]}.npz"


def compiles_apart(order, is_car):
    """``order`` with its first axle passage moved behind its first car passage.

    A worker compiles a kernel on its first call unless numba's cache holds it (``cache=True``;
    a fresh install, or a changed kernel, has none). On the longest-first order both workers
    start on car passages and then, at once, both compile the moving-load kernels (~15 s on the
    coarse girder). With the first axle passage second, the second worker compiles them while
    the first runs car passages, and the first finds them in the cache when it reaches the
    axle passages (the car passages' time loop is compiled, and cached, before the workers
    start: by the standing ``simulate`` of the car train's static reference). In two cold runs
    of the coarse assessment the longest-first order compiled the moving-load kernels in both
    workers once (passages of 14.5 and 10.3 s) and in one the other time; this order in one
    (13.7 s). A run with the cache filled loses nothing.

    Parameters
    ----------
    order : list of int
        The passages, car passages first.
    is_car : sequence of bool
        Per passage index: a car train's (the interaction solver).

    Returns
    -------
    list of int

    Examples
    --------
    >>> compiles_apart([0, 1, 2, 3, 4], [True, True, False, False, False])
    [0, 2, 1, 3, 4]
    >>> compiles_apart([2, 3], [False, False, False, False])
    [2, 3]
    """
    cars = [i for i in order if is_car[i]]
    axles = [i for i in order if not is_car[i]]
    if not cars or not axles:
        return list(order)
    return [cars[0], axles[0], *cars[1:], *axles[1:]]


def _progress(n, quiet):
    if quiet or n == 0 or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=n, desc="passages", unit="passage")


def run_items(items, bridges, trains, settings, common, store_dir, workers=1, scheduler=None,
              scheduler_timeout=10.0, quiet=False, results=None, pool=None):
    """Load or compute every (train, speed) of ``items``; each computed one stored at once.

    Parameters
    ----------
    items : list of (str, float)
        Train names and speeds, m/s.
    bridges, trains : dict
        As :func:`run_passage`.
    settings : dict of str -> dict
        Each train's settings (:func:`run_passage`).
    common : dict of str -> dict
        Each train's inputs for its cache key (bridge hash, train, settings).
    store_dir : path
    workers : int
    scheduler : str, optional
        Dask scheduler address.
    scheduler_timeout : float
    quiet : bool
        No progress bar.
    results : dict, optional
        ``{(name, speed): result}`` already in memory (not loaded again).
    pool : concurrent.futures.ProcessPoolExecutor, optional
        Worker processes kept across calls (:func:`interaction.study.executors.open_pool` of
        :func:`run_passage` with ``bridges`` and ``trains``), used instead of starting
        ``workers`` new ones.

    Returns
    -------
    (dict, int)
        ``results`` with every item of ``items`` added, and the number computed here.

    Raises
    ------
    SweepRunError
        A passage failed; the ones finished before are stored.
    """
    store_dir = Path(store_dir)
    store_dir.mkdir(parents=True, exist_ok=True)
    results = {} if results is None else results
    items = [it for it in dict.fromkeys(items) if it not in results]
    code = store.code_fingerprint(ASSESS_MODULES)
    keys = [item_key(common[n], n, v, code) for n, v in items]
    todo = []
    for i, ((n, v), k) in enumerate(zip(items, keys)):
        got = store.load_arrays(item_path(store_dir, n, v, k), k)
        if got is None:
            todo.append(i)
        else:
            results[(n, v)] = got[0]
    # the longest first, so that no worker is left alone with a long one at a round's end: a
    # car train's interaction passage costs several moving-load ones, and a slower passage
    # more steps
    todo.sort(key=lambda i: (settings[items[i][0]]["kind"] != "cars", items[i][1]))
    if scheduler or pool is not None or int(workers) > 1:
        todo = compiles_apart(todo, [settings[n]["kind"] == "cars" for n, _ in items])
    bar = _progress(len(todo), quiet)
    if todo:
        log.info("assess: %d passages to compute (%d loaded)", len(todo), len(items) - len(todo))

    def done(i, r):
        """Store and keep the finished passage ``i``."""
        n, v = items[i]
        store.save_arrays(item_path(store_dir, n, v, keys[i]), r,
                          {"key": keys[i], "train": n, "speed_kmh": v * 3.6,
                           "units": {"speed": "m/s", "disp": "m", "acc": "m/s^2",
                                     "stress": "Pa", "twist": "m per 3 m at the gauge"}})
        results[(n, v)] = r
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"{n} {v * 3.6:.1f} km/h")

    def args(i):
        """The arguments of :func:`run_passage` after the bridges and trains."""
        n, v = items[i]
        return n, v, settings[n], keys[i]

    speeds = [v for _, v in items]
    try:
        if scheduler:
            client = executors.connect(scheduler, scheduler_timeout)
            try:
                executors.run_dask(client, run_passage, bridges, trains, todo, args, done, speeds)
            finally:
                client.close()
        elif pool is None and (int(workers) == 1 or len(todo) <= 1):
            executors.run_serial(run_passage, bridges, trains, todo, args, done, speeds)
        elif todo:
            executors.run_pool(int(workers), run_passage, bridges, trains, todo, args, done,
                               speeds, pool=pool)
    finally:
        if bar is not None:
            bar.close()
    return results, len(todo)

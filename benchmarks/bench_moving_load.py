"""Speed of the linear moving-load passage with whole-deck envelopes, against the interaction
solver on the same passage.

Bridge: ``--modes PATH`` (default ``out/modes.npz``, the reference girder's from
``rebuild-modes -o out``, if it exists, else ``out_coarse/modes.npz``); train: HSLM-A1 (50
axles, 397.5 m) at ``--speed-kmh`` (300). Cases, each after a
warm-up (compile, spline and residual caches), ``--repeats`` timed runs (min / median of the CPU
and wall times):

1. the linear path (the previous default): the force linear in a step at 20 steps per period
   of the content limit, station envelopes every 2nd step, every mode in every GEMM
   (``force="linear", mode_tol=0``);
2. ``moving_load_passage`` at its defaults (the cubic force at 10 steps per period, every step
   sampled and refined, every mode, float32 GEMMs, one BLAS thread): every rail station of
   both rails (deflection, crawl, acceleration, twist), the stresses and observation outputs;
3. the defaults in float64: the float32 rounding of the envelopes is the difference;
4. the defaults leaving out the modes each station output can leave out within 10 eps of
   float32 (``mode_tol=1.2e-6``): what the mode drop gives at round-off level;
5. the deflection, crawl and twist sampled every 2nd step (``disp_stride=2``);
6. the defaults with the process's BLAS threads (``blas_threads=None``: one per core): one
   passage alone on the machine, its wall time;
7. ``interaction.solver.simulate`` with the same train (moving forces: no contact iteration) at its
   default step: one observation output and four stresses only.

Accuracy, untimed: each case against the linear path and against a reference (the linear
force at 80 steps per period, every step, refined): the relative change of every whole-deck
maximum, and the largest change of the per-station envelopes over the largest |value|.

The peak memory in one more, identical run (as ``bench_interaction.py``); the load average
(other jobs share the cores).

Run (from the repository root):
      PYTHONPATH=. python benchmarks/bench_moving_load.py [--modes PATH] [--speed-kmh 300]
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np
from _common import PeakRSS, table

import interaction as ia
from interaction.solver.moving_load import moving_load_passage

DEFAULT = ["out/modes.npz", "out_coarse/modes.npz"]


def timed(fn, repeats):
    fn()                                                  # warm-up
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    with PeakRSS() as pk:
        fn()
    return out, np.array(walls), np.array(cpus), pk.peak


def gemm_floor(n_steps, n_modes, n_stations, repeats):
    """Least time of one station GEMM of the passage's shape alone (float32, one BLAS thread):
    ``(s, Gflop/s)``. The default's second pass runs two (deflection, acceleration), so twice
    this is the floor of a passage on one core."""
    from threadpoolctl import threadpool_limits

    rng = np.random.default_rng(0)
    a = rng.standard_normal((n_steps, n_modes)).astype(np.float32)
    b = np.asfortranarray(rng.standard_normal((n_modes, n_stations)).astype(np.float32))
    c = np.empty((n_steps, n_stations), np.float32)
    with threadpool_limits(limits=1, user_api="blas"):
        np.dot(a, b, out=c)
        best = np.inf
        for _ in range(max(repeats, 3)):
            t0 = time.perf_counter()
            np.dot(a, b, out=c)
            best = min(best, time.perf_counter() - t0)
    return best, 2.0 * n_steps * n_modes * n_stations / best / 1e9


FIELDS = ("disp_min", "disp_max", "stat_min", "acc_max", "twist_max", "stress_max", "stress_min")
DECK = ("deck_acc_max", "deflection_max", "twist_max_mm_per_3m", "phi_dyn_max")


def accuracy(env, ref):
    """Relative change of the whole-deck maxima, and the per-station envelopes' largest change
    over the largest |value| of the reference."""
    d, d0 = env.deck_maxima(), ref.deck_maxima()
    deck = {k: d[k].value / d0[k].value - 1 for k in DECK if k in d0}
    station = {f: float(np.abs(getattr(env, f) - getattr(ref, f)).max()
                        / np.abs(getattr(ref, f)).max()) for f in FIELDS if getattr(ref, f).size}
    return deck, station


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default=next((p for p in DEFAULT if os.path.exists(p)), None))
    ap.add_argument("--speed-kmh", type=float, default=300.0)
    ap.add_argument("--train", default="hslm_a1")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bridge = ia.ModalBridge.load(args.modes)
    train = ia.Train.load(args.train)
    v = args.speed_kmh / 3.6
    load0 = os.getloadavg()[0]

    LINEAR, DEF = "linear path (20 steps/period, stride 2, every mode)", "default"
    TOL = 10 * float(np.finfo(np.float32).eps)
    DROP = f"default, modes left out within 10 eps (mode_tol {TOL:.1e})"
    cases = {
        LINEAR: lambda: moving_load_passage(bridge, train, v, force="linear", mode_tol=0.0),
        DEF: lambda: moving_load_passage(bridge, train, v),
        "default, float64": lambda: moving_load_passage(bridge, train, v, dtype=np.float64),
        DROP: lambda: moving_load_passage(bridge, train, v, mode_tol=TOL),
        "default, disp_stride 2": lambda: moving_load_passage(bridge, train, v, disp_stride=2),
        "default, every core's BLAS thread (blas_threads=None)": lambda: moving_load_passage(
            bridge, train, v, blas_threads=None),
    }
    out, rows = {}, []
    for name, fn in cases.items():
        env, wall, cpu, peak = timed(fn, args.repeats)
        out[name] = env
        m = env.meta
        rows.append([name, f"{m['n_modes']} ({m['n_modes_disp_kept']} / {m['n_modes_acc_kept']}) x "
                           f"{m['n_stations']} x {m['n_steps']} / {m['stride']}",
                     f"{m['dt'] * 1e3:.3f}", f"{cpu.min():.2f} / {np.median(cpu):.2f}",
                     f"{wall.min():.2f} / {np.median(wall):.2f}", f"{peak / 2**20:.0f}"])
    env0, old_env = out[DEF], out[LINEAR]
    fine = moving_load_passage(bridge, train, v, dt=old_env.meta["dt"] / 4, stride=1,
                               force="linear", mode_tol=0.0)
    res, wall_s, cpu_s, peak_s = timed(lambda: ia.simulate(bridge, train, v), args.repeats)
    rows.append(["simulate (1 obs + 4 stresses)",
                 f"{bridge.n_modes} x 5 outputs x {res.meta['n_steps']}",
                 f"{res.meta['dt'] * 1e3:.3f}", f"{cpu_s.min():.2f} / {np.median(cpu_s):.2f}",
                 f"{wall_s.min():.2f} / {np.median(wall_s):.2f}", f"{peak_s / 2**20:.0f}"])
    for r in rows:
        c = float(r[3].split(" / ")[1])
        w = float(r[4].split(" / ")[1])
        r.append(f"{c / np.median(cpu_s):.2f} / {w / np.median(wall_s):.2f}")
    m0 = out[DEF].meta
    g_s, g_rate = gemm_floor(m0["n_steps"], m0["n_modes"], m0["n_stations"], args.repeats)
    load1 = os.getloadavg()[0]

    print(f"bridge: {args.modes}: {bridge.n_modes} modes ({bridge.freq_hz[0]:.2f}-"
          f"{bridge.freq_hz[-1]:.2f} Hz), {bridge.n_rails} rails x {bridge.rail_x.shape[1]} "
          f"stations, residual on {bridge.residual_x.shape[1]} per rail")
    print(f"train: {train.name}, {train.forces.size} axles, {train.length:.1f} m, "
          f"{args.speed_kmh:.0f} km/h")
    print(f"machine: {os.cpu_count()} cores, load average {load0:.1f} before, {load1:.1f} after; "
          f"{args.repeats} timed runs per case")
    print()
    print(table(rows, ["case", "modes (kept: deflection / acceleration) x stations x steps / stride",
                       "dt (ms)",
                       "CPU min / median (s)", "wall min / median (s)", "peak RSS (MB)",
                       "median / simulate (CPU / wall)"]))
    print(f"one station GEMM of the default's shape alone ({m0['n_steps']} x {m0['n_modes']} "
          f"x {m0['n_stations']}, float32, one BLAS thread): {g_s:.3f} s, {g_rate:.0f} Gflop/s; "
          f"the default's two: {2 * g_s:.3f} s, its floor on one core")
    print()
    for rname, ref in (("the linear path", old_env), ("80 steps/period, every step", fine)):
        print(f"against {rname}: whole-deck maxima (relative change) | per-station envelopes "
              "(max |change| / max |value|)")
        for name, env in out.items():
            if env is ref:
                continue
            deck, st = accuracy(env, ref)
            print(f"  {name}: " + ", ".join(f"{k} {x:+.1e}" for k, x in deck.items()) + " | "
                  + ", ".join(f"{k} {x:.1e}" for k, x in st.items()))
    e64 = out["default, float64"]
    print("float32 against float64 (defaults), max over the deck / max |value|: " + ", ".join(
        f"{f} {np.abs(getattr(env0, f) - getattr(e64, f)).max() / np.abs(getattr(e64, f)).max():.1e}"
        for f in ("disp_min", "acc_max", "twist_max", "stat_min")))
    n0 = round(res.t_enter / res.meta["dt"])
    name = bridge.obs_names[0]
    print(f"observation output {name}: max |disp| {np.abs(env0.obs_disp).max():.5e} m "
          f"(simulate {np.abs(res.obs[name].disp[n0:]).max():.5e}), max |acc| "
          f"{np.abs(env0.obs_acc).max():.4f} m/s2 (simulate {np.abs(res.obs[name].acc[n0:]).max():.4f})")
    print(f"modes left out ({DROP}): the bounds over each output's scale "
          f"{out[DROP].meta['mode_bounds']}")
    for k, g in env0.deck_maxima().items():
        print(f"  {k}: {g.value:.5g} at rail {g.rail}, station {g.station}, x = {g.x:.2f} m, "
              f"t = {g.t:.3f} s ({g.name})")


if __name__ == "__main__":
    main()

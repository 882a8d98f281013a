"""Wall time, CPU and memory of ``train-bridge assess`` at its defaults, against the speed grid
alone in the same run.

Two runs of the command in fresh processes and fresh output folders, from cached modes
(``--modes PATH``; the default ``out/modes.npz``, the reference girder's from
``rebuild-modes -o out``, if it exists, else ``out_coarse/modes.npz``), ``--workers`` (2):

1. the defaults: the ten HSLM-A trains and the paper's, 144-420 km/h every 5 km/h, every
   resonance peak bracketed to 1 km/h (``peak_tol_kmh`` 1);
2. the reference: the same grid alone (``--peak-tol-kmh 5``, the grid step: no speed is added),
   so that the ratio is what the bracketing and the report cost over the grid's passages.

Each row: the passages (from ``assessment.json``), the wall time, the CPU time of the command
and its workers (``RUSAGE_CHILDREN``), the peak memory of the process tree
(:class:`_common.PeakRSS`, proportional set sizes summed, sampled every 0.5 s: see
:func:`run`), and the load average before and after (other jobs share the cores).

With ``--against TREE`` (a checkout of other code, e.g. ``git worktree add /tmp/old HEAD~1``)
the defaults run instead on the two trees in turn, ``--rounds`` times (``PYTHONPATH`` set to
each tree: its ``interaction`` imported in place of this one), so that a change of the code is
timed against the code before it on the same machine, in alternation: a round's two runs see
the same load. The first run of a tree whose compiled kernels are not yet cached pays their
compilation in each worker; a round before the timed ones (``--warmup``) fills the caches, and
``--cold`` gives every run an empty numba cache instead (``NUMBA_CACHE_DIR``), to time what a
first run after an install costs.

Run (from the repository root):
      PYTHONPATH=. python benchmarks/bench_assess.py [--modes PATH] [--workers 2] [--keep DIR]
      PYTHONPATH=. python benchmarks/bench_assess.py --modes PATH --against TREE [--rounds 1]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import PeakRSS, table

DEFAULT = ["out/modes.npz", "out_coarse/modes.npz"]


def run(modes, out, workers, extra=(), tree=None, cold=False):
    """One ``train-bridge assess`` in a fresh process (its ``interaction`` from ``tree`` if
    given; with ``cold``, numba's cache in a new empty folder: every kernel compiled, as on a
    fresh install): ``(wall s, CPU s, peak bytes, doc)``."""
    cmd = [sys.executable, "-m", "interaction.study.cli", "-q", "assess", "--modes", str(modes),
           "-o", str(out), "--workers", str(workers), *extra]
    env = dict(os.environ)
    if tree:
        env["PYTHONPATH"] = str(Path(tree).resolve())
    if cold:
        env["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="bench_assess_numba_")
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    # sampled every 0.5 s, not 10 ms: reading a worker's memory takes its memory-map lock,
    # and the peak is of a minutes-long run whose passages each hold their arrays for a
    # second or more
    with PeakRSS(dt=0.5) as pk:
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
    wall = time.perf_counter() - t0
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
    doc = json.loads((Path(out) / "assessment.json").read_text())
    return wall, cpu, pk.peak, doc


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default=next((p for p in DEFAULT if os.path.exists(p)), None))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--keep", default=None, help="keep the two output folders under DIR")
    ap.add_argument("--against", default=None, help="a checkout of other code to alternate with")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--warmup", action="store_true", help="an untimed round first (--against)")
    ap.add_argument("--cold", action="store_true",
                    help="every run with an empty numba cache (--against): a first run's compiles")
    args = ap.parse_args()
    if args.modes is None:
        ap.error("--modes: no out/modes.npz or out_coarse/modes.npz; give a modes file")
    base = Path(args.keep or tempfile.mkdtemp(prefix="bench_assess_"))
    if args.against:
        return against(args, base)
    load0 = os.getloadavg()[0]
    cases = [("defaults (peaks bracketed to 1 km/h)", base / "defaults", ()),
             ("the grid alone (--peak-tol-kmh 5)", base / "grid", ("--peak-tol-kmh", "5"))]
    rows, got = [], {}
    for name, out, extra in cases:
        wall, cpu, peak, doc = run(args.modes, out, args.workers, extra)
        got[name] = wall
        n_peaks = sum(len(v) for v in doc["resonances"].values())
        rows.append([name, f"{doc['provenance']['passages']} passages, {n_peaks} peaks",
                     f"{int(wall // 60)} min {wall % 60:04.1f} s", f"{cpu:.0f}",
                     f"{peak / 2**30:.2f}"])
    ref = got[cases[1][0]]
    for r, (name, _, _) in zip(rows, cases):
        r.append(f"{got[name] / ref:.2f}")
    load1 = os.getloadavg()[0]
    doc = json.loads((base / "defaults" / "assessment.json").read_text())
    print(f"modes: {args.modes}: {doc['inputs']['n_modes']} modes; {args.workers} workers; "
          f"machine: {os.cpu_count()} cores, load average {load0:.1f} before, {load1:.1f} after")
    print()
    print(table(rows, ["case", "size", "wall", "CPU (s)", "peak memory (GB)",
                       "wall / the grid alone"]))
    print()
    for c in doc["checks"]:
        print(f"  {c['name']}: {c['value']} (limit {c['limit']}) passed={c['passed']} "
              f"valid={c['valid']} {c['train']} {c['speed_kmh']} km/h")
    if not args.keep:
        print(f"outputs in {base}")


def against(args, base):
    """The defaults on this tree and on ``args.against``, alternated round by round."""
    trees = {"this tree": Path(__file__).resolve().parents[1], "--against": Path(args.against)}
    rows, walls = [], {k: [] for k in trees}
    for r in range(-1 if args.warmup else 0, args.rounds):
        for name, tree in trees.items():
            out = base / f"{'this' if name == 'this tree' else 'against'}_{r}"
            wall, cpu, peak, doc = run(args.modes, out, args.workers, tree=tree, cold=args.cold)
            if r < 0:
                continue
            walls[name].append(wall)
            rows.append([r, name, str(tree), f"{doc['provenance']['passages']} passages",
                         f"{int(wall // 60)} min {wall % 60:04.1f} s", f"{cpu:.0f}",
                         f"{peak / 2**30:.2f}", f"{os.getloadavg()[0]:.1f}"])
    print(f"modes: {args.modes}; {args.workers} workers; machine: {os.cpu_count()} cores")
    print()
    print(table(rows, ["round", "code", "tree", "size", "wall", "CPU (s)", "peak memory (GB)",
                       "load after"]))
    a, b = (min(walls[k]) for k in trees)
    print(f"\nleast wall: this tree / --against = {a:.1f} / {b:.1f} s = {a / b:.3f}")


if __name__ == "__main__":
    main()

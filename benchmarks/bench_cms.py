"""Benchmark of the CMS pipeline: stage times and peak memory, against its targets and against
a full-model solve of the same modes.

1. The coarse girder: ``rebuild_modes`` with the defaults (every mode up to the EN 1990 window,
   30 Hz here; fixed-interface modes up to 1.5 x 30 Hz; the static correction) against the
   full-model block shift-invert Krylov solve of the same modes (every mode up to the same
   f_max), in the same run; the CMS frequency error index by index. Target: <= 40 s.
2. ``--levers``: the measured levers on the coarse girder, each against its alternative in the
   same run: the final eigen-solve of the assembled CB model, dense LAPACK against the block
   Krylov solver on the structured operator and against the interface reduced to its
   characteristic constraint modes (``--final-solves reference``: the last comparison alone,
   on the reference girder); image substructures (translations and mirrors)
   against reducing every substructure.
3. The reference girder, ``rebuild_modes`` with the defaults: every stage (targets: <= 300 s
   wall and <= 8 GB peak with the workers; goals 120 s and 4 GB).

Peak memory: the proportional set size of this process plus its worker processes, sampled
every 10 ms during each measured call (``_common.PeakRSS``).

Usage::

    python benchmarks/bench_cms.py [--skip-reference] [--skip-coarse] [--levers] [--workers 2]
                                   [--f-max HZ] [--final-solves coarse|reference]
"""

from __future__ import annotations

import argparse
import os
import tempfile

import numpy as np
from _common import PeakRSS

TARGETS = {"reference": (300.0, 8.0), "coarse": (40.0, None)}
GOALS = {"reference": (120.0, 4.0)}


def _load():
    la = os.getloadavg()
    return f"load average {la[0]:.2f} {la[1]:.2f} {la[2]:.2f} on {os.cpu_count()} CPUs"


def _rebuild(density, workers, f_max):
    from cms.pipeline import rebuild_modes
    out = tempfile.mkdtemp(prefix=f"bench-cms-{density}-")
    with PeakRSS() as run:
        res = rebuild_modes(density=density, out_dir=out, f_max=f_max, workers=workers,
                            force=True, quiet=True)
    return res, run


def _stages(res, run, name):
    tim = res.meta["timings"]
    print(res.summary)
    print(f"\n{'stage':24s} {'wall s':>9s}")
    for k, v in tim.items():
        print(f"{k:24s} {v:9.1f}")
    target = TARGETS.get(name, (None, None))
    goal = GOALS.get(name)
    t_txt = f" (target <= {target[0]:.0f} s" + (f", goal {goal[0]:.0f} s)" if goal else ")") \
        if target[0] else ""
    m_txt = f" (target <= {target[1]:.0f} GB" + (f", goal {goal[1]:.0f} GB)" if goal else ")") \
        if target[1] else ""
    print(f"{'rebuild_modes total':24s} {run.wall:9.1f}{t_txt}; peak RSS {run.peak / 2**30:.2f} GB "
          f"(this process + workers){m_txt}")


def bench_coarse(workers: int, f_max):
    import fem
    import meshes
    print(f"\n== Coarse girder ({_load()} at the start)")
    res, run = _rebuild("coarse", workers, f_max)
    _stages(res, run, "coarse")
    f = res.meta["f_max_hz"]
    model = meshes.build_girder(meshes.reference_bridge(density="coarse"))
    with PeakRSS() as full:
        md = fem.solve_modes(model, method="block", f_max=f)
    n = min(len(md.freq_hz), res.meta["n_modes"])
    err = res.freq_hz[:n] / md.freq_hz[:n] - 1
    rows = [("full model, block shift-invert Krylov", full.wall, full.peak, len(md.freq_hz)),
            ("rebuild-modes (CMS, static correction, VTU)", run.wall, run.peak,
             res.meta["n_modes"])]
    print(f"\nsame modes (every mode up to {f:.2f} Hz), {model.n_nodes} nodes, "
          f"{len(model.free_dofs())} free DOFs, workers={workers}")
    print(f"{'method':46s} {'wall s':>8s} {'peak GB':>8s} {'modes':>6s} {'ratio':>6s}")
    for label, wall, peak, nm in rows:
        print(f"{label:46s} {wall:8.1f} {peak / 2**30:8.2f} {nm:6d} {wall / rows[0][1]:6.2f}")
    print("ratio: wall time / the full-model solve of the same modes, this run")
    print(f"CMS frequencies index by index: error {100 * err.min():.3f} ... {100 * err.max():.3f} % "
          f"over {n} modes ({md.freq_hz[0]:.3f}-{md.freq_hz[n - 1]:.3f} Hz)")
    print(f"({_load()} at the end)")
    return res


def bench_levers(workers: int, f_max):
    import meshes
    from cms.parallel import make_mapper
    from cms.partition import partition
    from cms.synthesis import synthesize
    print(f"\n== Levers on the coarse girder ({_load()} at the start)")
    model = meshes.build_girder(meshes.reference_bridge(density="coarse"))
    f = f_max or 30.0
    n_sup = sum(1 for k in model.node_sets if k.startswith("support_"))
    sections = np.unique(np.concatenate([6 * model.node_sets[f"support_{k}"][:, None] + np.arange(6)
                                         for k in range(1, n_sup - 1)]).ravel())
    obs = 6 * np.asarray(model.node_sets["obs_rail_outer_span4"]) + 2
    variants = [
        ("default: interface = shared nodes, rails recovered, images", {}),
        ("images off (every substructure reduced)", dict(images=False)),
        ("interface = whole cut sections, rails recovered",
         dict(subs=partition(model, rail_sets=(), extra_boundary=sections))),
        ("interface = whole cut sections + rails (the paper's layout)",
         dict(rails_on_boundary=True, extra_boundary=np.union1d(sections, obs))),
    ]
    rows = []
    cm0 = None
    for label, kw in variants:
        kw = {"extra_boundary": obs, **kw}
        with PeakRSS() as r:
            cm = synthesize(model, f_max=f, cb_cutoff_hz=1.5 * f,
                            mapper=make_mapper(workers, quiet=True), **kw)
        n_red = sum(im.src == k for k, im in enumerate(cm.images))
        rows.append((f"{label}", n_red, cm.reduced.n_phys, cm.reduced.n, cm.n_modes,
                     cm.timings["craig_bampton"], cm.timings["eigen"], r.wall, r.peak))
        cm0 = cm0 or cm
    print(f"{'variant':60s} {'reduct.':>7s} {'n_phys':>7s} {'n_red':>6s} {'modes':>6s} "
          f"{'CB s':>7s} {'eigen s':>8s} {'total s':>8s} {'peak GB':>8s}")
    for row in rows:
        print(f"{row[0]:60s} {row[1]:7d} {row[2]:7d} {row[3]:6d} {row[4]:6d} {row[5]:7.1f} "
              f"{row[6]:8.1f} {row[7]:8.1f} {row[8] / 2**30:8.2f}")
    print("(ratios to the default, this run: total "
          + ", ".join(f"{r[7] / rows[0][7]:.2f}" for r in rows) + ")")
    final_solves(cm0, f, ("dense", "block", "interface"))
    print(f"({_load()} at the end)")


def final_solves(cm, f, methods):
    """The final eigen-solve of one assembled CB model, by each method, in this run: dense
    LAPACK on the whole model, block Krylov on the structured operator, and the interface
    reduced to its CC modes up to 10 x f_max (the default) before the dense solve."""
    from cms.synthesis import CMSModes, solve_modes_of
    out = []
    for method in methods:
        c2 = CMSModes(np.zeros(0), np.zeros((cm.reduced.n, 0)), cm.reduced, None, cm.subs,
                      cm.ses, cm.rail_dofs, {}, False, cm.fixed_dofs, cm.images, f)
        with PeakRSS() as r:
            if method == "interface":
                solve_modes_of(c2, None, f, method="dense", interface_cutoff_hz=10.0 * f)
            else:
                solve_modes_of(c2, None, f, method=method)
        out.append((method, c2.timings["eigen"], r.peak, c2.freq_hz, c2.interface))
    ref = out[0][3]
    print(f"\nfinal eigen-solve of the default assembled CB model ({cm.reduced.n} coordinates, "
          f"{cm.reduced.n_phys} of them cut-section DOFs)")
    print(f"{'method':12s} {'wall s':>8s} {'peak GB':>8s} {'modes':>6s} {'ratio':>6s} "
          f"{'max |f/f_dense - 1|':>20s}")
    for method, wall, peak, fr, cc in out:
        err = (np.abs(fr / ref - 1).max() if len(fr) == len(ref) else float("nan"))
        print(f"{method:12s} {wall:8.1f} {peak / 2**30:8.2f} {len(fr):6d} "
              f"{wall / out[0][1]:6.2f} {err:20.2e}"
              + (f"  ({cc['n_modes']} CC modes up to {cc['cutoff_hz']:g} Hz)" if cc else ""))


def bench_final_solves(density: str, workers: int, f_max):
    import meshes
    from cms.parallel import make_mapper
    from cms.synthesis import synthesize
    print(f"\n== The final eigen-solve, {density} girder ({_load()} at the start)")
    model = meshes.build_girder(meshes.reference_bridge(density=density))
    f = f_max or 30.0
    cm = synthesize(model, f_max=f, cb_cutoff_hz=1.5 * f, mapper=make_mapper(workers, quiet=True),
                    interface_cutoff_hz=10.0 * f)
    print(f"craig-bampton {cm.timings['craig_bampton']:.1f} s")
    final_solves(cm, f, ("dense", "interface"))
    print(f"({_load()} at the end)")


def bench_reference(workers: int, f_max):
    print(f"\n== Reference girder ({_load()} at the start)")
    res, run = _rebuild("reference", workers, f_max)
    _stages(res, run, "reference")
    print(f"({_load()} at the end)")
    return res


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--skip-reference", action="store_true")
    p.add_argument("--skip-coarse", action="store_true")
    p.add_argument("--levers", action="store_true", help="also measure the levers (coarse)")
    p.add_argument("--final-solves", choices=("coarse", "reference"), default=None,
                   help="only the final eigen-solve of that girder, whole interface against "
                        "the interface reduction")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    p.add_argument("--f-max", type=float, default=None,
                   help="default: rebuild-modes' own (the EN 1990 window)")
    a = p.parse_args(argv)
    if a.final_solves:
        bench_final_solves(a.final_solves, a.workers, a.f_max)
        return
    if not a.skip_coarse:
        bench_coarse(a.workers, a.f_max)
    if a.levers:
        bench_levers(a.workers, a.f_max)
    if not a.skip_reference:
        bench_reference(a.workers, a.f_max)


if __name__ == "__main__":
    main()

"""Block size of the fixed-interface block Krylov solve, by a cut-off: 16 against 32.

One thread (as in a pool worker). Cases: a reference-girder segment (span 2 cut into the four
segments of the two-level reduction, the second one; every mode up to 90 Hz, the level-1
cut-off) and a coarse-girder span (every mode up to 45 Hz). The same factor of K_ii for both
block sizes; prints the modes found, wall time, peak memory, the ratio to blocks of 32 and the
largest eigenvalue difference.

    python benchmarks/bench_cb_blocks.py
"""

from __future__ import annotations

import os

import numpy as np
from threadpoolctl import threadpool_limits

from _common import PeakRSS, table


def _interior(model, sub):
    from cms.partition import substructure_matrices
    K, M = substructure_matrices(model, sub)
    mask = np.ones(K.shape[0], bool)
    mask[sub.boundary_local] = False
    i = np.flatnonzero(mask)
    return K[i][:, i].tocsc(), M[i][:, i].tocsr()


def main():
    import meshes
    from cms.linalg import factorize
    from cms.partition import partition
    from cms.twolevel import segments
    from fem.solvers import eigen_modes
    print(f"load average {os.getloadavg()[0]:.1f} at the start ({os.cpu_count()} CPUs)")
    ref = meshes.build_girder(meshes.reference_bridge(density="reference"))
    span = next(s for s in partition(ref) if s.name == "substructure_2")
    coarse = meshes.build_girder(meshes.reference_bridge(density="coarse"))
    cases = [("reference span 2, segment 2 of 4", ref, segments(ref, span, 4)[1], 90.0),
             ("coarse span 2", coarse, next(s for s in partition(coarse)
                                            if s.name == "substructure_2"), 45.0)]
    rows = []
    for label, model, sub, cut in cases:
        Kii, Mii = _interior(model, sub)
        fac = factorize(Kii)
        up = (2 * np.pi * cut) ** 2
        out = {}
        with threadpool_limits(1):
            for block in (32, 16):
                with PeakRSS() as pk:
                    lam, _, _ = eigen_modes(Kii, Mii, 64, shift=0.0, factor=fac, upper=up,
                                            tol=1e-9, block=block, method="block")
                out[block] = (lam, pk.wall, pk.peak)
        for block in (32, 16):
            lam, wall, peak = out[block]
            ref_lam = out[32][0]
            n = min(len(lam), len(ref_lam))
            rows.append([label, Kii.shape[0], f"{cut:g}", block, len(lam), f"{wall:.2f}",
                         f"{peak / 2**30:.2f}", f"{wall / out[32][1]:.2f}",
                         f"{np.abs(lam[:n] / ref_lam[:n] - 1).max():.1e}"])
    print(table(rows, ["case", "n_i", "cut-off Hz", "block", "modes", "wall s", "peak GB",
                       "ratio to 32", "max |dlam/lam|"]))
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()

"""Two-level Craig-Bampton (a span reduced through its segments) against the one-level reduction.

Exact statements (both levels use exact constraint modes): the span's condensed boundary
stiffness, the constraint-mode rows at the recovery DOFs and the fixed-interface flexibility
K_ii^-1 at the load DOFs equal the one-level ones to rounding. Approximate: the span's
fixed-interface modes are Rayleigh-Ritz values from the segments' bases (upper bounds of the
one-level ones, close well below the segments' cut-off).
"""

from __future__ import annotations

import numpy as np
import pytest

import meshes
from cms.partition import partition, substructure_matrices
from cms.synthesis import reduce_substructure
from cms.twolevel import segments

CUT = 45.0


@pytest.fixture(scope="module")
def span():
    model = meshes.build_girder(meshes.reference_bridge(density="coarse"))
    sub = next(s for s in partition(model) if s.name == "substructure_2")
    inner = sub.interior_local
    rng = np.random.default_rng(0)
    rec = np.sort(rng.choice(inner, 40, replace=False))
    loads = rec[::4]
    one = reduce_substructure(model, sub, cutoff_hz=CUT, recover=rec, loads=loads,
                              segment_dofs=None)
    two = reduce_substructure(model, sub, cutoff_hz=CUT, recover=rec, loads=loads,
                              segment_dofs=2500)
    return model, sub, one, two


def test_segments_cover_the_span_once(span):
    model, sub, _, _ = span
    segs = segments(model, sub, 3)
    assert len(segs) == 3
    elems = np.concatenate([s.element_ids for s in segs])
    assert np.array_equal(np.sort(elems), np.sort(sub.element_ids))
    # every span boundary DOF is on some segment's boundary, and the segments meet in cut planes
    assert np.all(np.isin(sub.boundary, np.concatenate([s.boundary for s in segs])))
    shared = np.intersect1d(segs[0].dofs, segs[1].dofs)
    assert len(shared) > 0 and np.all(np.isin(shared, segs[0].boundary))


def test_two_levels_ran(span):
    _, _, one, two = span
    assert two.timings["segments"] >= 3 and "segments" not in one.timings
    assert two.timings["segment_modes"] > two.n_q


def test_boundary_stiffness_is_exact(span):
    _, _, one, two = span
    n_b = len(one.boundary)
    assert np.array_equal(one.boundary, two.boundary)
    Kb1, Kb2 = one.K[:n_b, :n_b], two.K[:n_b, :n_b]
    # the exact static condensation either way: equal to rounding (measured 9e-16)
    assert np.abs(Kb2 - Kb1).max() < 1e-11 * np.abs(Kb1).max()


def test_recovery_rows_and_static_flexibility_are_exact(span):
    _, _, one, two = span
    assert np.array_equal(one.rec_dofs, two.rec_dofs)
    # equal to rounding (measured 2.8e-13 and 2.5e-15)
    assert np.abs(two.rec_psi - one.rec_psi).max() < 1e-11 * np.abs(one.rec_psi).max()
    assert np.abs(two.rec_G - one.rec_G).max() < 1e-11 * np.abs(one.rec_G).max()


def test_fixed_interface_modes_are_close_upper_bounds(span):
    model, sub, one, two = span
    n = min(one.n_q, two.n_q)
    assert abs(one.n_q - two.n_q) <= 0.05 * one.n_q
    rel = two.freq_hz[:n] / one.freq_hz[:n] - 1
    assert rel.min() > -1e-7                      # Rayleigh-Ritz: from above
    low = one.freq_hz[:n] < CUT / 3
    # measured 2.0e-4 below 15 Hz, 3.0e-3 at 15-30 Hz, 9.5e-3 at 30-45 Hz (4 segments of
    # ~2,200 interior DOFs, level-1 cut-off 90 Hz, the cuts' CC modes to 450 Hz at level 2;
    # with every cut DOF: 2.0e-4, 2.9e-3, 9.4e-3)
    assert rel[low].max() < 4e-4, rel[low].max()
    K, M = substructure_matrices(model, sub)
    i = sub.interior_local
    Mii = M[i][:, i]
    P = two.phi_i
    assert np.abs(P.T @ (Mii @ P) - np.eye(two.n_q)).max() < 1e-8

"""Interface reduction by characteristic constraint modes (cms.interface).

Exact solutions: with every CC mode kept the reduction is a change of basis, so the
eigenvalues equal the unreduced model's to rounding; with fewer they are Rayleigh-Ritz upper
bounds. On the coarse girder the default (CC modes up to 10 x f_max) is compared with the
whole interface on the same super-elements.
"""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from cms.errors import CMSInputError
from cms.interface import reduce_interface
from cms.pipeline import rebuild_modes
from cms.superelements import ReducedModel
from cms.synthesis import resolve
from fem.solvers import eigen_modes


def _cb_model(p=40, m=60, seed=3):
    """A synthetic assembled CB model: K = diag(K_bb, Lambda), M = [[M_bb, M_bq], [M_qb, I]],
    M positive definite (M_bq scaled well inside the Schur bound)."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((p, p))
    K_bb = A @ A.T + p * np.eye(p)
    B = rng.standard_normal((p, p))
    M_bb = B @ B.T / p + np.eye(p)
    M_bq = 0.2 * rng.standard_normal((p, m)) / np.sqrt(m)
    lam = np.sort(rng.uniform(1.0, 400.0, m))
    K = sp.block_diag([K_bb, np.diag(lam)]).tocsr()
    M = sp.csr_matrix(np.block([[M_bb, M_bq], [M_bq.T, np.eye(m)]]))
    return ReducedModel(K, M, np.arange(p), [slice(p, p + m)], ["s"])


def test_all_cc_modes_is_a_change_of_basis():
    red = _cb_model()
    exact = sla.eigh(red.K.toarray(), red.M.toarray(), eigvals_only=True)
    cc = reduce_interface(red, 1e6)          # above every CC mode: all 40 kept
    assert cc.n_c == 40
    lam, Y, used = eigen_modes(cc.K, cc.M, 30, method="dense", shift=0.0)
    assert used == "dense"
    np.testing.assert_allclose(lam, exact[:30], rtol=1e-10)
    X = cc.expand(Y)                          # back on [u_b; q]: M-orthonormal there
    np.testing.assert_allclose(X.T @ (red.M @ X), np.eye(30), atol=1e-10)
    np.testing.assert_allclose(X.T @ (red.K @ X), np.diag(lam), atol=1e-8 * lam.max())


def test_truncated_cc_modes_give_upper_bounds():
    red = _cb_model()
    exact = sla.eigh(red.K.toarray(), red.M.toarray(), eigvals_only=True)
    f_cc = reduce_interface(red, 1e6).freq_hz
    cc = reduce_interface(red, float(f_cc[19]) * 1.0001)      # the lowest 20 of 40
    assert cc.n_c == 20
    lam, _, _ = eigen_modes(cc.K, cc.M, 10, method="dense", shift=0.0)
    assert np.all(lam >= exact[:10] * (1 - 1e-12))
    assert np.all(lam <= exact[:10] * 1.5)


def test_diagonal_stiffness_path_equals_the_cholesky_path():
    """The factor-free standard form of a diagonal K against LAPACK on the dense pencil."""
    red = _cb_model()
    cc = reduce_interface(red, 1e6)
    lam_d, Y_d, _ = eigen_modes(cc.K, cc.M, upper=200.0, method="dense", shift=0.0)
    lam_c, Y_c, _ = eigen_modes(cc.K.toarray(), cc.M, upper=200.0, method="dense", shift=0.0)
    assert len(lam_d) == len(lam_c) > 0
    np.testing.assert_allclose(lam_d, lam_c, rtol=1e-11)
    np.testing.assert_allclose(np.abs(Y_d), np.abs(Y_c), atol=1e-9)


def test_bad_cutoff():
    with pytest.raises(CMSInputError, match="interface cut-off: expected a positive frequency"):
        reduce_interface(_cb_model(), -1.0)


@pytest.mark.parametrize("bad", [0.5, -2.0, float("nan")])
def test_bad_interface_factor(tmp_path, bad):
    with pytest.raises(CMSInputError, match=r"interface_factor \(--interface-factor\) must be 0 "
                                            r"\(keep every cut-section DOF\) or a number >= 1"):
        rebuild_modes(density="coarse", out_dir=tmp_path, interface_factor=bad, quiet=True)


def test_coarse_girder_against_the_whole_interface(coarse_default_run):
    """Default: 413 CC modes up to 300 Hz for 1,420 cut-section DOFs. Measured on the coarse
    girder: every frequency within 3.0e-4 of the whole interface's (and never below it); held
    at 6e-4."""
    res = coarse_default_run
    cm = res.cms
    assert res.meta["interface"] == dict(cutoff_hz=300.0, n_modes=413, n_dofs=1420)
    assert "interface: 413 characteristic constraint modes up to 300.0 Hz" in res.summary
    whole = resolve(cm, f_max=cm.f_max, keep_interface=True)
    assert whole.interface is None and whole.n_modes == cm.n_modes
    rel = cm.freq_hz / whole.freq_hz - 1
    assert rel.min() > -1e-9 and rel.max() < 6e-4

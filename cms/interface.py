"""Interface reduction of the assembled Craig-Bampton model by characteristic constraint modes.

The assembled model (:mod:`cms.superelements`) has the coordinates ``x = [u_b; q]``: the
physical boundary DOFs of every cut section, then the fixed-interface modal coordinates of
every super-element, with

    K = [[K_bb, 0], [0, Lambda]],      M = [[M_bb, M_bq], [M_qb, I]].

``K_bb, M_bb`` are the Guyan matrices of the whole structure on its interface. Their own
eigenvectors, the characteristic constraint (CC) modes of Castanier, Tan & Pierre (2001,
"Characteristic constraint modes for component mode synthesis", AIAA J. 39(6)),

    K_bb Psi = M_bb Psi Omega^2,    Psi^T M_bb Psi = I,

are the interface's own shapes ordered by frequency; ``u_b = Psi_c eta`` with the CC modes up
to a cut-off is a Rayleigh-Ritz reduction of the interface, like the fixed-interface modal
truncation inside each substructure.  In the coordinates ``y = [eta; q]`` the stiffness is
diagonal and the mass is the identity plus a border:

    K_r = diag(Omega_c^2, Lambda),     M_r = [[I, Psi_c^T M_bq], [M_qb Psi_c, I]].

So the eigen-solve of the reduced model needs no factorisation (its standard form is
``D^-1/2 M_r D^-1/2``, :func:`fem.solvers.eigen_modes`), and the problem shrinks from
``n_b + n_q`` to ``n_c + n_q`` coordinates; dense LAPACK costs grow as the cube of that.
Frequencies are upper bounds of the unreduced model's (Rayleigh-Ritz).  The static parts of
the outputs (the residual flexibility, :func:`cms.pipeline.static_residuals`) come from the
exact ``K_bb`` factor, not from these modes, so the reduction touches only the dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from fem.solvers import eigen_modes

from .errors import CMSInputError
from .superelements import ReducedModel


@dataclass
class InterfaceReduction:
    """The CC-mode reduction of an assembled CB model.

    Attributes
    ----------
    psi : ndarray (n_b, n_c) -- CC modes, ``psi^T M_bb psi = I``.
    freq_hz : ndarray (n_c,) -- their frequencies, Hz.
    K : scipy sparse (n_c + n_q, n_c + n_q) -- diagonal ``diag(Omega_c^2, Lambda)``.
    M : ndarray (n_c + n_q, n_c + n_q) -- dense reduced mass.
    cutoff_hz : float
    n_b : int -- interface DOFs before the reduction.
    """

    psi: np.ndarray
    freq_hz: np.ndarray
    K: sp.spmatrix
    M: np.ndarray
    cutoff_hz: float
    n_b: int

    @property
    def n_c(self) -> int:
        return self.psi.shape[1]

    def expand(self, y) -> np.ndarray:
        """Reduced vectors ``[eta; q]`` (n_c + n_q, k) -> assembled coordinates ``[u_b; q]``."""
        y = np.asarray(y, dtype=float)
        return np.concatenate([self.psi @ y[:self.n_c], y[self.n_c:]], axis=0)


def reduce_interface(red: ReducedModel, cutoff_hz: float) -> InterfaceReduction:
    """CC modes of ``red``'s interface up to ``cutoff_hz`` and the reduced matrices.

    Parameters
    ----------
    red : ReducedModel
        Assembled CB model (physical rows first, then modal rows with ``K_qq = Lambda``
        diagonal and ``M_qq = I``: mass-normalised fixed-interface modes).
    cutoff_hz : float
        Every CC mode up to this frequency is kept, Hz (> 0).

    Returns
    -------
    InterfaceReduction

    Raises
    ------
    CMSInputError
        For a cut-off that is not a positive number.

    Examples
    --------
    Two unit masses on springs (k = 1e4 N/m to ground and between them) as the "interface",
    one modal coordinate (omega^2 = 9e4) coupled to the first mass by M_bq = 0.1; the CC modes
    are the two-mass system's own modes (15.9 and 27.6 Hz):

    >>> import numpy as np, scipy.sparse as sp
    >>> K = sp.csr_matrix(np.array([[2e4, -1e4, 0], [-1e4, 2e4, 0], [0, 0, 9e4]]))
    >>> M = sp.csr_matrix(np.array([[1.0, 0, 0.1], [0, 1.0, 0], [0.1, 0, 1.0]]))
    >>> red = ReducedModel(K, M, np.array([0, 1]), [slice(2, 3)], ["s"])
    >>> cc = reduce_interface(red, 20.0)
    >>> cc.n_c, np.round(cc.freq_hz, 2).tolist(), cc.M.shape
    (1, [15.92], (2, 2))
    """
    if not np.isfinite(cutoff_hz) or cutoff_hz <= 0:
        raise CMSInputError(f"interface cut-off: expected a positive frequency in Hz, "
                            f"got {cutoff_hz!r}")
    p, n = red.n_phys, red.n
    K_bb = red.physical_stiffness()
    M = red.M.tocsr()
    M_bb = M[:p][:, :p].toarray()
    upper = (2.0 * np.pi * float(cutoff_hz)) ** 2
    # dense: the interface is a few thousand DOFs at most and a fifth of its modes is wanted
    w2, psi, _ = eigen_modes(K_bb.toarray(), M_bb, upper=upper, method="dense", shift=0.0)
    del M_bb
    M_bq = M[:p][:, p:]
    B = np.asarray((M_bq.T @ psi).T)
    k, m = psi.shape[1], n - p
    Mr = np.empty((k + m, k + m))
    Mr[:k, :k] = np.eye(k)
    Mr[:k, k:] = B
    Mr[k:, :k] = B.T
    Mr[k:, k:] = M[p:][:, p:].toarray()
    Kr = sp.diags(np.concatenate([w2, red.modal_stiffness()]), format="csr")
    return InterfaceReduction(psi, np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi), Kr, Mr,
                              float(cutoff_hz), p)

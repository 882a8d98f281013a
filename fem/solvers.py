"""Static and modal solutions of a ``Model`` (supports applied by eliminating fixed DOFs)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .assembly import assemble
from .eigensolver import lowest_eigenpairs
from .errors import MechanismError, SolverError
from .linalg import factorize
from .model import DOF_NAMES


@dataclass
class Modes:
    """Natural modes of a model.

    Attributes
    ----------
    freq_hz : ndarray (n,) -- natural frequencies, Hz, ascending (rigid-body modes ~0)
    omega2 : ndarray (n,) -- eigenvalues omega^2, (rad/s)^2 (may be -0 for rigid-body modes)
    phi : ndarray (n_dof, n) -- mass-normalised shapes (phi.T M phi = I), zero at fixed DOFs
    backend : str -- factorization used for the shift-invert
    """

    freq_hz: np.ndarray
    omega2: np.ndarray
    phi: np.ndarray
    backend: str = ""

    @property
    def omega(self) -> np.ndarray:
        return np.sqrt(np.maximum(self.omega2, 0.0))


def constrained(K, M, free):
    """The free-free blocks ``K[free][:, free]`` and ``M[free][:, free]`` (CSR slicing)."""
    K = sp.csr_matrix(K)[free][:, free]
    M = sp.csr_matrix(M)[free][:, free]
    return K.tocsr(), M.tocsr()


DEFAULT_SHIFT = -1.0
"""Default shift sigma, (rad/s)^2: just below zero (omega = 1 rad/s, 0.16 Hz).

Shift-invert Lanczos converges fastest when sigma sits close below the wanted eigenvalues;
a shift scaled to the mean diag(K)/diag(M) ratio (dominated by stiff, light rotational DOFs)
came out near -1.4e5 on the coarse girder and made 20 modes take 600 s instead of 40 s.
With sigma = -1, K - sigma M is positive definite even for a free structure, and the
rigid-body modes come out at 0 Hz to about 1e-3 Hz (the factor's backward error relative
to the unit eigenvalue of a rigid-body mode)."""


DENSE_MAX = 600
"""Sparse pencils up to this size are solved densely (LAPACK, exact and instant there; ARPACK
also needs fewer wanted modes than DOFs). Dense input arrays are always solved densely."""


def eigen_modes(K, M, n_modes: int | None = None, shift: float | None = None,
                backend: str | None = None, method: str = "auto", upper: float | None = None,
                factor=None, max_modes: int | None = None, tol: float = 1e-8, block: int = 64):
    """The lowest eigenpairs of ``K phi = omega^2 M phi``: the one eigen-solver entry point.

    Shift-invert about ``sigma`` with one factor of ``K - sigma M``: ARPACK (Lanczos, one
    vector per solve) or the block Krylov solver of :func:`fem.eigensolver.lowest_eigenpairs`
    (64 right-hand sides per solve, matrix-matrix work; it pays off for hundreds of modes,
    ``benchmarks/bench_solve_modes.py``); dense LAPACK for small sparse pencils
    (n <= ``DENSE_MAX``) or dense arrays. The dense path solves ``M x = mu (K - sigma M) x``,
    ``omega^2 = sigma + 1/mu``, so a semi-definite M (massless DOFs) is allowed everywhere.

    Parameters
    ----------
    K, M : sparse or dense (n, n), symmetric; ``K - sigma M`` positive definite. On the
        Krylov path ``M`` may be any object with ``M @ X``.
    n_modes : int, optional
        Modes wanted; with ``upper``, a first guess of their count (default 32).
    shift : float, optional
        sigma in (rad/s)^2; default ``DEFAULT_SHIFT`` (-1, so rigid-body modes are found), or 0
        when ``factor`` is given.
    backend : str, optional
        Factorization back end for ``K - sigma M`` (``fem.linalg.factorize``).
    method : {"auto", "arpack", "block", "dense"}
        "auto": dense as above or when the Krylov basis would reach half the problem size,
        else "block" for ``upper`` or 50 modes or more, else ARPACK.
    upper : float, optional
        Every mode with ``omega^2 <= upper``, (rad/s)^2, instead of a count.
    factor : object with ``solve(B)``, optional
        A factor of ``K - sigma M`` to reuse (``shift`` must then be its sigma).
    max_modes : int, optional
        With ``upper``: the most modes allowed below it (raises beyond).
    tol : float
        Relative residual of the Krylov solvers (eigenvalue error ~ tol^2).
    block : int
        Block size of the block Krylov solver.

    Returns
    -------
    omega2 : ndarray (k,), ascending, (rad/s)^2
    phi : ndarray (n, k), ``phi^T M phi = I``, the largest component of each mode positive
    backend : str
        "dense", or the factorization used.

    Raises
    ------
    SolverError
        For a bad method or mode count, or more than ``max_modes`` modes below ``upper``.

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> n = 1000                    # a string of 1000 unit masses on springs of 1e6 N/m
    >>> K = 1e6 * sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1],
    ...                    format="csc")
    >>> w2, phi, used = eigen_modes(K, sp.identity(n, format="csc"), upper=100.0)
    >>> exact = 1e6 * (2 - 2 * np.cos(np.arange(1, 11) * np.pi / (n + 1)))
    >>> len(w2), bool(np.allclose(w2, exact[exact <= 100.0], rtol=1e-9))
    (3, True)
    """
    if method not in ("auto", "arpack", "block", "dense"):
        raise SolverError(f"method must be 'auto', 'arpack', 'block' or 'dense', got {method!r}")
    n = K.shape[0]
    if upper is None:
        if n_modes is None or n_modes < 1:
            raise SolverError(f"n_modes must be >= 1, got {n_modes}")
        if n_modes > n:
            raise SolverError(f"n_modes = {n_modes} must not exceed the number of free DOFs ({n})")
        n_modes = int(n_modes)
    elif not np.isfinite(upper) or upper <= 0:
        raise SolverError(f"upper must be a positive (rad/s)^2 bound, got {upper!r}")
    sigma = (0.0 if factor is not None else DEFAULT_SHIFT) if shift is None else float(shift)
    guess = n_modes if n_modes is not None else 32
    # a Krylov basis (up to 4 k + 8 blocks) near the size of the problem: LAPACK is cheaper
    dense = (method == "dense" or not sp.issparse(K) or n <= DENSE_MAX
             or (method == "auto" and 4 * guess + 8 * block >= n // 2))
    if dense:
        lam, vecs = _dense_modes(K, M, n_modes, sigma, upper)
        used = "dense"
    else:
        if method == "arpack" and upper is not None:
            raise SolverError("method='arpack' needs a mode count; use method='block' with upper")
        use_block = method == "block" or (method == "auto" and (upper is not None or n_modes >= 50))
        if use_block and sigma >= 0 and factor is None:
            raise SolverError(f"method='block' needs a negative shift (K - sigma M positive "
                              f"definite), got shift={sigma:g}")
        if factor is None:
            factor = factorize((K - sigma * M).tocsc(), spd=sigma < 0, backend=backend)
        used = getattr(factor, "backend", "given factor")
        if use_block:
            lam, vecs, _ = lowest_eigenpairs(K, M, min(guess, n - 1), factor.solve, sigma=sigma,
                                             block=block, tol=tol, upper=upper,
                                             max_modes=max_modes)
        else:
            op = spla.LinearOperator((n, n), matvec=lambda x: np.asarray(factor.solve(x)).ravel(),
                                     dtype=float)
            ncv = min(n, max(2 * n_modes + 1, n_modes + 20))
            lam, vecs = spla.eigsh(K, k=n_modes, M=M, sigma=sigma, which="LM", OPinv=op, ncv=ncv,
                                   tol=tol * 1e-2, v0=np.random.default_rng(0).standard_normal(n))
            order = np.argsort(lam)
            lam, vecs = lam[order], vecs[:, order]
    if upper is not None and max_modes is not None and len(lam) > max_modes:
        raise SolverError(f"more than {max_modes} eigenvalues lie below upper = {upper:.6g}")
    # the dense path's vectors are mass-normalised already (_dense_modes)
    return lam, (_fix_signs(vecs) if used == "dense" else normalise_modes(vecs, M)), used


def _dense_modes(K, M, n_modes, sigma, upper):
    """LAPACK on ``M x = mu (K - sigma M) x``: the largest mu are the lowest omega^2.

    In standard form on the Cholesky factor ``K - sigma M = L L^T``: ``C = L^-1 M L^-T``,
    ``C y = mu y``, ``x = L^-T y``, with the MRRR driver (``syevr``) for the wanted subset;
    measured twice as fast as the generalized expert driver (``sygvx``: the same reduction,
    then bisection and inverse iteration) on the 2,635-coordinate assembled CB model of the
    coarse girder (713 modes: 38.6 s against 70.4 s, same run, loaded machine).  A sparse
    diagonal ``K`` with ``sigma = 0`` (an interface-reduced CB model, :mod:`cms.interface`)
    is its own factor, ``L = diag(sqrt(k))``: no factorisation, no triangular solves.
    ``x^T M x = y^T C y = mu``, so ``x / sqrt(mu)`` is mass-normalised without a product
    with ``M``."""
    if sigma == 0 and sp.issparse(K) and sp.triu(K, 1).nnz == 0 and sp.tril(K, -1).nnz == 0:
        return _diagonal_modes(K.diagonal(), M, n_modes, upper)
    # three n x n arrays at most (A -> L, M, C; the assembled CB model of the reference girder
    # has ~9,000 coordinates, 0.6 GB each): no symmetrised copies, since the Cholesky factor
    # and the symmetric eigen-solver read one triangle only, and M's asymmetry is rounding
    A = K.toarray() if sp.issparse(K) else np.array(K, dtype=float)
    Md = M.toarray() if sp.issparse(M) else np.asarray(M, dtype=float)
    if sigma:
        A -= sigma * Md
    try:
        # A.T: the Fortran-ordered view of the same (symmetric) array, factored in place
        L = sla.cholesky(A.T, lower=True, overwrite_a=True, check_finite=False)
    except sla.LinAlgError as exc:
        raise SolverError(f"dense eigen-solve failed: K - sigma M (sigma = {sigma:g}) is not "
                          f"positive definite ({exc})") from exc
    del A
    C = sla.solve_triangular(L, Md, lower=True, check_finite=False)
    del Md
    C = sla.solve_triangular(L, C.T, lower=True, overwrite_b=True, check_finite=False)
    mu, Y = _standard_subset(C, n_modes, sigma, upper)
    vecs = sla.solve_triangular(L, Y, lower=True, trans="T", check_finite=False)
    vecs /= np.sqrt(mu)
    return sigma + 1.0 / mu, vecs


def _diagonal_modes(k, M, n_modes, upper):
    """:func:`_dense_modes` for ``K = diag(k)``, ``k > 0``: ``C = D^-1/2 M D^-1/2``."""
    k = np.asarray(k, dtype=float)
    if np.any(k <= 0) or not np.all(np.isfinite(k)):
        raise SolverError(f"dense eigen-solve failed: the diagonal stiffness has "
                          f"{int(np.sum(~(k > 0)))} entries that are not positive")
    s = 1.0 / np.sqrt(k)
    C = M.toarray() if sp.issparse(M) else np.array(M, dtype=float)
    C *= s[:, None]
    C *= s[None, :]
    mu, Y = _standard_subset(C, n_modes, 0.0, upper)
    Y *= s[:, None]
    Y /= np.sqrt(mu)
    return 1.0 / mu, Y


def _standard_subset(C, n_modes, sigma, upper):
    """The wanted eigenpairs ``C y = mu y`` of the standard form (overwrites ``C``): the
    ``n_modes`` largest mu, or every mu >= 1 / (upper - sigma); finite ones (mu > 0) only,
    descending (the lowest omega^2 first)."""
    n = C.shape[0]
    if upper is None:
        mu, Y = sla.eigh(C, subset_by_index=[n - n_modes, n - 1], driver="evr", overwrite_a=True,
                         check_finite=False)
    else:
        mu, Y = sla.eigh(C, subset_by_value=[1.0 / (upper - sigma), np.inf], driver="evr",
                         overwrite_a=True, check_finite=False)
    keep = mu > 0
    if upper is None and not np.all(keep):
        raise SolverError(f"only {int(np.sum(keep))} finite eigenvalues exist (massless DOFs), "
                          f"{n_modes} asked")
    return mu[keep][::-1], Y[:, keep][:, ::-1]


def normalise_modes(phi, M):
    """Mass-normalised modes, each with its largest component positive (a deterministic sign).

    Parameters
    ----------
    phi : ndarray (n, k)
    M : sparse, dense or operator (n, n) with ``M @ phi``

    Returns
    -------
    ndarray (n, k), ``phi^T M phi`` with unit diagonal.

    Examples
    --------
    >>> import numpy as np
    >>> phi = normalise_modes(np.array([[1.0, -3.0], [1.0, 1.0]]), np.diag([1.0, 3.0]))
    >>> np.round(phi, 3).tolist()
    [[0.5, 0.866], [0.5, -0.289]]
    """
    phi = np.asarray(phi, dtype=float)
    if phi.shape[1] == 0:
        return phi
    mm = np.einsum("ij,ij->j", phi, np.asarray(M @ phi))
    return _fix_signs(phi / np.sqrt(np.abs(mm)))


def _fix_signs(phi) -> np.ndarray:
    """``phi`` (n, k) float with each column's largest component made positive, in place."""
    phi = np.asarray(phi, dtype=float)
    if phi.shape[1] == 0:
        return phi
    idx = np.argmax(np.abs(phi), axis=0)
    phi *= np.sign(phi[idx, np.arange(phi.shape[1])])
    return phi


def solve_modes(model, n_modes: int | None = 10, shift: float | None = None, lumped: bool = False,
                drill_scale: float = 1.0, backend: str | None = None,
                method: str = "auto", f_max: float | None = None) -> Modes:
    """Natural frequencies and mass-normalised mode shapes of a model.

    Solves ``K phi = omega^2 M phi`` on the free DOFs by shift-invert (:func:`eigen_modes`)
    with a single factorization of ``K - sigma M``.

    Parameters
    ----------
    model : fem.Model
    n_modes : int or None
        The lowest modes wanted (ignored with ``f_max``).
    shift : float, optional
        sigma, (rad/s)^2. The default is slightly negative, so free or partly free
        structures work (rigid-body modes come out near 0 Hz).
    lumped, drill_scale : passed to ``fem.assemble``.
    backend : {"cholespy", "superlu"}, optional
    method : {"auto", "arpack", "block", "dense"}
        Eigen-solver (see :func:`eigen_modes`): "auto" takes "block" for 50 modes or more.
    f_max : float, optional
        Every mode up to this frequency, Hz, instead of a count (block Krylov).

    Returns
    -------
    Modes

    Examples
    --------
    >>> import numpy as np, fem
    >>> x = np.linspace(0, 1, 11)
    >>> m = fem.Model(np.column_stack([x, 0 * x, 0 * x]))
    >>> _ = m.add_beams(np.column_stack([np.arange(10), np.arange(1, 11)]),
    ...                 fem.BeamSection(A=1e-2, Iy=1e-5, Iz=1e-5, J=2e-5), fem.Material(2e11, 0.3, 7850))
    >>> modes = fem.solve_modes(m, n_modes=8)
    >>> bool(np.all(modes.freq_hz[:6] < 1e-3 * modes.freq_hz[6]))   # 6 rigid-body modes
    True
    """
    K, M = assemble(model, drill_scale=drill_scale, lumped=lumped)
    free = model.free_dofs()
    Kf, Mf = constrained(K, M, free)
    upper = None if f_max is None else (2.0 * np.pi * float(f_max)) ** 2
    vals, vecs, used = eigen_modes(Kf, Mf, None if upper is not None else n_modes, shift=shift,
                                   backend=backend, method=method, upper=upper)
    phi = np.zeros((model.n_dof, vecs.shape[1]))
    phi[free] = vecs
    freq = np.sqrt(np.maximum(vals, 0.0)) / (2.0 * np.pi)
    return Modes(freq_hz=freq, omega2=vals, phi=phi, backend=used)


def _describe_dofs(dofs, limit=12) -> str:
    names = [f"node {d // 6} {DOF_NAMES[d % 6]}" for d in dofs[:limit]]
    more = f" (+{len(dofs) - limit} more)" if len(dofs) > limit else ""
    return ", ".join(names) + more


def _mechanism_dofs(Kf, free, n_zero):
    """Free DOFs taking part in the near-zero-stiffness modes of Kf (by a small eigen-solve)."""
    n = Kf.shape[0]
    scale = np.abs(Kf.diagonal()).max()
    sigma = -1e-8 * scale
    A = (Kf - sigma * sp.identity(n, format="csr")).tocsc()
    lu = spla.splu(A)
    op = spla.LinearOperator((n, n), matvec=lu.solve, dtype=np.float64)
    k = min(max(n_zero, 1) + 6, n - 1)
    while True:  # widen until a non-zero eigenvalue shows, so every mechanism is counted
        vals, vecs = spla.eigsh(Kf, k=k, sigma=sigma, which="LM", OPinv=op)
        zero = np.abs(vals) < 1e-9 * scale
        if not np.all(zero) or k >= n - 1:
            break
        k = min(2 * k, n - 1)
    if not np.any(zero):
        zero = np.argsort(np.abs(vals))[:1]
    amp = np.abs(vecs[:, zero]).max(axis=1)
    involved = np.flatnonzero(amp > 1e-3 * amp.max())
    return free[involved], int(np.count_nonzero(zero))


def solve_static(model, loads, drill_scale: float = 1.0):
    """Static displacements ``K u = f`` with the model's supports and springs.

    Parameters
    ----------
    model : fem.Model
    loads : ndarray (n_dof,) or (n_dof, n_cases)
        Nodal forces and moments, N and N m, at global DOFs ``6*node + k``.

    Returns
    -------
    u : ndarray like ``loads``, m and rad (zero at fixed DOFs)

    Raises
    ------
    MechanismError
        The supported stiffness is singular (a rigid-body motion or a DOF attached to
        nothing is left free); the message names the unrestrained DOFs.

    Examples
    --------
    >>> import numpy as np, fem
    >>> m = fem.Model(np.array([[0, 0, 0], [2.0, 0, 0]]))
    >>> _ = m.add_beams([[0, 1]], fem.BeamSection(A=1e-2, Iy=1e-5, Iz=1e-5, J=2e-5),
    ...                 fem.Material(2e11, 0.3, 7850.0))
    >>> m.fix(0, "all")
    >>> f = np.zeros(12); f[8] = -1000.0                      # tip load in -z
    >>> u = fem.solve_static(m, f)
    >>> round(float(u[8] / (-1000 * 2.0**3 / (3 * 2e11 * 1e-5))), 9)
    1.0
    """
    f = np.asarray(loads, dtype=float)
    if f.shape[0] != model.n_dof:
        raise SolverError(f"loads must have {model.n_dof} rows (6 per node), got shape {f.shape}")
    K, _ = assemble(model, drill_scale=drill_scale)
    free = model.free_dofs()
    Kf = sp.csr_matrix(K)[free][:, free].tocsc()
    diag = np.abs(Kf.diagonal())
    scale = diag.max() if diag.size else 1.0
    unattached = np.flatnonzero(diag <= 1e-14 * scale)
    if unattached.size:
        raise MechanismError(
            "static solve: the stiffness is singular; unrestrained DOFs with no stiffness: "
            f"{_describe_dofs(free[unattached])}")
    try:
        lu = spla.splu(Kf, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True))
        # each pivot against its own column's diagonal: translations (N/m) and rotations
        # (N m/rad) have different scales, so one global threshold would misjudge them
        pivots = np.abs(lu.U.diagonal()) / diag[lu.perm_c]
        singular = pivots.min() <= 1e-10
    except RuntimeError:  # "Factor is exactly singular"
        lu, singular = None, True
    if singular:
        n_zero = int(np.count_nonzero(pivots <= 1e-10)) if lu is not None else 1
        dofs, n_mech = _mechanism_dofs(sp.csr_matrix(Kf), free, n_zero)
        raise MechanismError(
            f"static solve: the stiffness is singular ({n_mech} mechanism(s), e.g. rigid-body "
            f"motion): unrestrained DOFs involved: {_describe_dofs(dofs)}; add supports "
            "(model.fix) or springs")
    u = np.zeros_like(f)
    u[free] = lu.solve(f[free])
    return u

r"""Sparse linear solvers: the one module that calls ``scipy.sparse.linalg``.

* :func:`spd_factor` factors a symmetric positive definite sparse matrix once and solves for
  any number of right-hand sides. Backends, chosen once per factor and reported as
  ``factor.backend``:

  - ``"cholmod"``: CHOLMOD through scikit-sparse 0.4.16 (AMD ordering), when it imports;
  - ``"scipy"``: SuperLU with the symmetric options (``permc_spec="MMD_AT_PLUS_A"``,
    ``diag_pivot_thresh=0``, ``SymmetricMode``), always available. Measured 5.5x faster than
    SuperLU defaults on the 1M-face vertex Laplacian (``shared/notes/perf_limits.md``).

* :class:`SingularSPDSolver` solves ``A x = b`` for a symmetric positive semidefinite ``A``
  whose kernel is known to be spanned by the indicator vectors of given blocks (constants per
  connected component for a graph Laplacian): one unknown per block is pinned to zero, the
  reduced SPD matrix is factored, and the result is shifted to zero mean per block. This is
  exact, not an ``eps * I`` regularisation.

* :func:`cg` and :func:`lsqr` wrap the iterative solvers with today's keywords (``rtol``,
  ``atol``), check convergence and raise :class:`~dec.SolverError` with iterations and
  residual when they fail.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from dec.errors import SolverError

__all__ = [
    "PSDSolver",
    "SPDFactor",
    "SingularSPDSolver",
    "available_backends",
    "cg",
    "default_backend",
    "lsqr",
    "spd_factor",
]


def available_backends() -> list[str]:
    """Backends that import on this machine, fastest first."""
    out = []
    try:
        import sksparse.cholmod  # noqa: F401

        out.append("cholmod")
    except ImportError:
        pass
    out.append("scipy")
    return out


def default_backend() -> str:
    """The backend used when none is asked for (the first of :func:`available_backends`)."""
    return available_backends()[0]


def _check_square(A, name: str = "A") -> sp.csc_matrix:
    if not sp.issparse(A):
        raise ValueError(f"{name} must be a scipy.sparse matrix, got {type(A).__name__}")
    if A.shape[0] != A.shape[1]:
        raise ValueError(f"{name} must be square, got shape {A.shape}")
    A = sp.csc_matrix(A, dtype=np.float64)
    if A.nnz and not np.isfinite(A.data).all():
        raise ValueError(f"{name} contains NaN or inf")
    return A


class SPDFactor:
    """A factorisation of a sparse symmetric positive definite matrix, reused for every solve.

    Parameters
    ----------
    A : (n, n) scipy.sparse matrix
        Symmetric positive definite.
    backend : {"cholmod", "scipy"}, optional
        Default: :func:`default_backend`.

    Raises
    ------
    SolverError
        If the matrix is not positive definite (CHOLMOD) or exactly singular (SuperLU).
    """

    def __init__(self, A, backend: str | None = None) -> None:
        A = _check_square(A)
        backend = default_backend() if backend is None else backend
        if backend not in ("cholmod", "scipy"):
            raise ValueError(f"backend must be 'cholmod' or 'scipy', got {backend!r}")
        if backend not in available_backends():
            raise ValueError(f"backend {backend!r} is not installed here; available: "
                             f"{available_backends()}")
        self.backend = backend
        self.shape = A.shape
        self._A = A
        n = A.shape[0]
        if n == 0:
            self._solve = lambda B: np.zeros_like(B)
            return
        if backend == "cholmod":
            from sksparse.cholmod import CholmodNotPositiveDefiniteError, analyze

            try:
                sym = analyze(A, ordering_method="amd")
                self._factor = sym.cholesky(A)
            except CholmodNotPositiveDefiniteError as exc:
                raise SolverError(f"matrix is not positive definite: {exc}") from exc
            self._solve = self._factor
        else:
            try:
                lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                               options={"SymmetricMode": True})
            except RuntimeError as exc:
                raise SolverError(f"matrix is singular: {exc}") from exc
            self._solve = lu.solve

    def solve(self, B) -> np.ndarray:
        """Solve ``A X = B`` for a vector ``(n,)`` or a block ``(n, c)`` of right-hand sides."""
        B = np.asarray(B, dtype=np.float64)
        if B.shape[0] != self.shape[0] or B.ndim not in (1, 2):
            raise ValueError(f"right-hand side must have shape ({self.shape[0]},) or "
                             f"({self.shape[0]}, c), got {B.shape}")
        X = np.asarray(self._solve(np.ascontiguousarray(B)))
        if X.ndim != B.ndim:
            X = X.reshape(B.shape)
        if not np.isfinite(X).all():
            raise SolverError("the solve produced NaN or inf (singular matrix?)")
        return X


def spd_factor(A, backend: str | None = None) -> SPDFactor:
    """Factor a sparse SPD matrix once; see :class:`SPDFactor`."""
    return SPDFactor(A, backend)


class SingularSPDSolver:
    r"""Solve :math:`A x = b` for PSD ``A`` with kernel = span of block indicator vectors.

    ``labels[i]`` is the block of unknown ``i`` (e.g. the connected component of a vertex);
    the kernel of ``A`` must be exactly the piecewise-constant vectors. The right-hand side is
    projected onto the range (zero sum per block; the removed part is reported as
    :attr:`last_incompatibility`, relative to ``|b|``), one unknown per block is pinned, the
    reduced SPD matrix is factored once, and each solution is returned with zero mean per
    block: the minimum-norm solution of the singular system.
    """

    def __init__(self, A, labels, backend: str | None = None) -> None:
        A = _check_square(A)
        labels = np.asarray(labels)
        if labels.shape != (A.shape[0],):
            raise ValueError(f"labels must have shape ({A.shape[0]},), got {labels.shape}")
        _, self._labels = np.unique(labels, return_inverse=True)
        self.n_blocks = int(self._labels.max()) + 1 if len(labels) else 0
        n = A.shape[0]
        pins = np.full(self.n_blocks, n, dtype=np.int64)
        np.minimum.at(pins, self._labels, np.arange(n))
        self.pins = pins
        keep = np.ones(n, dtype=bool)
        keep[pins] = False
        self._keep = np.nonzero(keep)[0]
        self._sizes = np.bincount(self._labels, minlength=self.n_blocks)
        self._factor = SPDFactor(A[self._keep][:, self._keep], backend)
        self.backend = self._factor.backend
        self.shape = A.shape
        self.last_incompatibility = 0.0

    def _block_mean(self, X: np.ndarray) -> np.ndarray:
        if X.ndim == 1:
            return np.bincount(self._labels, weights=X, minlength=self.n_blocks) / self._sizes
        return np.stack([self._block_mean(X[:, j]) for j in range(X.shape[1])], axis=1)

    def solve(self, b) -> np.ndarray:
        """Minimum-norm solution (zero mean per block) for ``(n,)`` or ``(n, c)`` ``b``."""
        b = np.asarray(b, dtype=np.float64)
        if b.shape[0] != self.shape[0] or b.ndim not in (1, 2):
            raise ValueError(f"right-hand side must have shape ({self.shape[0]},) or "
                             f"({self.shape[0]}, c), got {b.shape}")
        mean = self._block_mean(b)
        bc = b - mean[self._labels]
        nb = float(np.linalg.norm(b))
        self.last_incompatibility = float(np.linalg.norm(b - bc)) / nb if nb > 0 else 0.0
        x = np.zeros_like(bc)
        x[self._keep] = self._factor.solve(bc[self._keep])
        return x - self._block_mean(x)[self._labels]


class PSDSolver:
    r"""Minimum-residual solves of :math:`A x = b` for a sparse symmetric positive
    *semi*-definite ``A`` with an unknown (small) kernel and a consistent right-hand side
    (:math:`b \in \operatorname{Im} A`).

    ``A + delta I`` (``delta = shift * mean(diag A)``) is factored once; each solve runs
    iterative refinement :math:`x \leftarrow x + (A + \delta I)^{-1}(b - A x)` from
    :math:`x = 0`. In exact arithmetic every iterate stays in :math:`\operatorname{Im} A` (the
    shifted matrix keeps the eigenspaces of ``A``) and the error of each eigencomponent is
    multiplied by :math:`\delta / (\lambda + \delta)` per step. In floating point the kernel
    component picks up round-off amplified by :math:`1/\delta` (about ``eps / shift``, 1e-6
    relative): irrelevant to every quantity in the range (``A x``, or ``G x`` when
    ``A = G^T M G``), which is what the shift must not change, and does not. Raises
    :class:`~dec.SolverError` if ``|b - A x| > rtol |b|`` after ``max_steps``.
    """

    def __init__(self, A, *, shift: float = 1e-10, rtol: float = 1e-12, max_steps: int = 30,
                 backend: str | None = None) -> None:
        A = _check_square(A)
        self._A = A.tocsr()
        d = A.diagonal()
        self.delta = float(shift * (np.abs(d).mean() if len(d) else 1.0))
        self._factor = SPDFactor((A + self.delta * sp.eye(A.shape[0], format="csc")).tocsc(),
                                 backend)
        self.backend = self._factor.backend
        self.rtol, self.max_steps = rtol, max_steps
        self.shape = A.shape
        self.last_steps = 0
        self.last_residual = 0.0

    def solve(self, b, scale=None) -> np.ndarray:
        """Solve for ``(n,)`` or ``(n, c)`` ``b``. The residual is measured relative to
        ``max(|b|, scale)``: pass as ``scale`` the size ``b`` would have without cancellation
        (e.g. ``| |G^T| |M v| |`` for ``b = G^T M v``), so that a right-hand side that is
        zero up to round-off (a field already in the kernel) is not asked for digits it does
        not have."""
        b = np.asarray(b, dtype=np.float64)
        nb = np.linalg.norm(b, axis=0)
        if scale is not None:
            nb = np.maximum(nb, np.asarray(scale, dtype=np.float64))
        x = np.zeros_like(b)
        r = b.copy()
        step = 0
        while True:
            step += 1
            x = x + self._factor.solve(r)
            r = b - self._A @ x
            res = float(np.max(np.linalg.norm(r, axis=0) / np.where(nb > 0, nb, 1.0)))
            if res <= self.rtol or step >= self.max_steps:
                break
        self.last_steps, self.last_residual = step, res
        if res > self.rtol:
            raise SolverError(f"refinement did not reach rtol {self.rtol:.1e} in {step} steps "
                              f"(relative residual {res:.2e}); is b in the range of A?",
                              iterations=step, residual=res)
        return x


def _check_iterative(name, info, iterations, residual, rtol):
    if info != 0 or not np.isfinite(residual) or residual > max(rtol, 0) * 10:
        raise SolverError(f"{name} did not converge: {iterations} iterations, relative "
                          f"residual {residual:.3e} (asked {rtol:.1e})",
                          iterations=iterations, residual=residual)


def cg(A, b, *, rtol: float = 1e-10, atol: float = 0.0, M=None, maxiter: int | None = None,
       x0=None) -> np.ndarray:
    """Conjugate gradients for SPD ``A`` (matrix or LinearOperator); raises on failure."""
    b = np.asarray(b, dtype=np.float64)
    count = [0]

    def cb(_):
        count[0] += 1

    x, info = spla.cg(A, b, x0=x0, rtol=rtol, atol=atol, M=M, maxiter=maxiter, callback=cb)
    nb = np.linalg.norm(b)
    res = float(np.linalg.norm(b - A @ x) / nb) if nb > 0 else 0.0
    _check_iterative("CG", info, count[0], res, rtol if nb > 0 else 1.0)
    return x


def lsqr(A, b, *, atol: float = 1e-12, btol: float = 1e-12, iter_lim: int | None = None):
    """LSQR least squares ``min |A x - b|``; returns ``(x, info)`` and raises if it stopped on
    the iteration limit. ``info`` holds ``istop``, ``iterations``, ``residual``, ``normal``
    (the normal-equation residual relative to ``|A| |r|``)."""
    b = np.asarray(b, dtype=np.float64)
    out = spla.lsqr(A, b, atol=atol, btol=btol, iter_lim=iter_lim)
    x, istop, itn, r1 = out[0], out[1], out[2], out[3]
    anorm, arnorm = out[5], out[7]
    info = {"istop": int(istop), "iterations": int(itn), "residual": float(r1),
            "normal": float(arnorm / (anorm * r1)) if anorm * r1 > 0 else 0.0}
    if istop == 7:
        raise SolverError(f"LSQR hit its iteration limit ({itn}); residual {r1:.3e}",
                          iterations=int(itn), residual=float(r1))
    return x, info

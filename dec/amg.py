r"""Algebraic-multigrid preconditioned conjugate gradients (pyamg): the ``"amg"`` backend.

A direct factor of a surface Laplacian holds :math:`O(n \log n)` entries
(:data:`FILL_PER_LOG2`) and its factorisation needs more again; past a few million faces the
two factors of the explicit decomposition no longer fit in memory. The ``"amg"`` backend
trades them for a smoothed aggregation hierarchy (operator complexity 1.4-1.7: that many times
the entries of the matrix) and a few tens of CG iterations per solve:

* :class:`AMGFactor` (registered as the ``"spd"`` backend ``"amg"``, priority 50, so never the
  default): ``pyamg.smoothed_aggregation_solver`` is built once per matrix (constant
  near-kernel, symmetric strength, forward Gauss-Seidel before and backward after the coarse
  correction, so that the V-cycle is a symmetric positive definite preconditioner; coarsest
  level at most :data:`AMG_MAX_COARSE` unknowns, solved by SuperLU), then every solve runs
  preconditioned CG on all right-hand-side columns in lockstep (one sparse product with the
  block per iteration, converged columns dropped) until each recursive relative residual is at
  most ``rtol`` (default :data:`AMG_RTOL`) and the true one :math:`|b - A x| / |b|` at most
  ``CONVERGENCE_SLACK * rtol`` (:data:`dec.solvers.CONVERGENCE_SLACK`). A column that has not
  converged after ``maxiter`` iterations raises :class:`~dec.SolverError` with its iteration
  count and residual. Iterations and residuals of the last solve are kept
  (:attr:`AMGFactor.last_iterations`, :attr:`AMGFactor.last_residual`).

* Singular Laplacians go through :class:`dec.solvers.SingularSPDSolver` unchanged: it pins one
  unknown per kernel block and hands the reduced (definite) matrix to the backend, then
  centres the solution per block, so ``Decomposer(V, F, backend="amg")`` returns the same
  minimum-norm potentials as the direct path (to the CG tolerance). Pinning one unknown was
  measured not to slow the AMG down (pyamg's default SA at rtol 1e-10, 10^6-face torus: L_V
  31 iterations pinned, 32 on the singular system with a consistent right-hand side; L_E 32
  and 34).

* :func:`estimate_direct_nbytes` predicts the memory of a direct factor without computing it,
  and :func:`choose_backend` picks ``"amg"`` when that estimate exceeds a budget. The ``"spd"``
  backend ``"auto"`` makes that choice per matrix, so ``Decomposer(V, F, backend="auto")``
  factors what fits and iterates on the rest (budget: :func:`direct_budget`).

Both Laplacians of the explicit decomposition are graph-Laplacian-like: :math:`L_V` the cotan
Laplacian on the vertices, :math:`L_E = C M^{-1} C^T` in effect a stiffness matrix of
edge-midpoint (non-conforming) potentials, a Laplacian on the edges coupling each edge with the
four others of its two faces (5 entries per row, constants in its kernel). Smoothed
aggregation with the constant near-kernel converges on both in a number of iterations that
grows slowly with the mesh (see :data:`AMG_OPTIONS` and benchmarks/bench_amg.py).
"""

from __future__ import annotations

import os
import time

import numpy as np
import scipy.sparse as sp

from dec.errors import SolverError
from dec.solvers import (
    BYTES_PER_ENTRY,
    CONVERGENCE_SLACK,
    BaseFactor,
    _check_square,
    available_backends,
    default_backend,
    importable,
    register_backend,
    spd_factor,
)

__all__ = [
    "AMG_MAXITER",
    "AMG_MAX_COARSE",
    "AMG_MAX_RESTARTS",
    "AMG_OPTIONS",
    "AMG_RTOL",
    "DIRECT_BUDGET_ENV",
    "DIRECT_BUDGET_FRACTION",
    "FILL_PER_LOG2",
    "AMGFactor",
    "AutoFactor",
    "choose_backend",
    "direct_budget",
    "estimate_direct_nbytes",
]

#: Relative residual :math:`|b - A x| / |b|` every column of an AMG-CG solve must reach. The
#: explicit decomposition's own checks need it: its harmonic basis is orthonormalised with a
#: Gram matrix that assumes exact solves (probe threshold 1e-10, failed at rtol 1e-10 on a
#: holed torus); at 1e-12 the parts agree with the direct ones to about 1e-11 relative
#: (tests/test_amg.py asserts 1e-8).
AMG_RTOL = 1e-12
#: Restarts of a column whose true residual stays above ``CONVERGENCE_SLACK * rtol`` (CG's
#: recursive residual drifted below ``rtol``) before :class:`~dec.SolverError`: the tolerance
#: is below the attainable accuracy of that system.
AMG_MAX_RESTARTS = 3
#: Most CG iterations per solve before :class:`~dec.SolverError` (the surface Laplacians need
#: 20-50).
AMG_MAXITER = 500
#: Largest coarsest level of the hierarchy, factored by SuperLU.
AMG_MAX_COARSE = 2000
#: Keywords of ``pyamg.smoothed_aggregation_solver`` besides the coarse level: symmetric
#: strength of connection dropping couplings below 0.05 of the geometric mean of the two
#: diagonals, one forward Gauss-Seidel sweep before the coarse correction and one backward
#: after (together a symmetric preconditioner, as CG needs; half the smoothing of pyamg's
#: default symmetric sweeps, which took fewer iterations but more time). Measured at rtol
#: 1e-12 on 1e5-2e5 faces (plain / staggered / 20-holed torus, genus-3 surface), iterations
#: L_E 42 / 32 / 41 / 24 with pyamg's theta = 0 against 27 / 22 / 27 / 21 with 0.05, and L_V
#: 32 / 22 / 32 / 25 against 16-18, for 10-20 % more hierarchy memory; theta = 0.2 made the
#: coarsening stall on the plain torus (operator complexity 3.2, 277 iterations).
AMG_OPTIONS = {
    "strength": ("symmetric", {"theta": 0.05}),
    # the prolongation smoother (I - omega D^-1 A) weighted by the Gershgorin row sums
    # (|A| 1 = 2 diag A for a Laplacian: the same 2/3 D^-1 A as pyamg's default 4/3 over the
    # spectral radius) instead of a spectral radius estimate per level, which took 2/3 of the
    # setup of L_E (2e5 faces: setup 1.9-2.3 s -> 1.3-1.5 s, iterations 22-27 -> 25-27)
    "smooth": ("jacobi", {"omega": 4.0 / 3.0, "weighting": "local"}),
    "presmoother": ("gauss_seidel", {"sweep": "forward"}),
    "postsmoother": ("gauss_seidel", {"sweep": "backward"}),
}
#: Entries of a direct Cholesky factor per entry of ``A`` and per ``log2 n``:
#: ``nnz(L) ~ FILL_PER_LOG2 * nnz(A) * log2(n)``. Measured with CHOLMOD (AMD) on tori,
#: 10^4 / 10^5 / 10^6 faces: L_V (7 entries per row) nnz(L)/n = 49 / 72 / 80, i.e. 0.57 / 0.66
#: / 0.60 nnz(A) log2 n; L_E (5 per row) 31 / 37 / 42, i.e. 0.45 / 0.43 / 0.41. The largest
#: is taken, so the estimate errs on the side of more memory.
FILL_PER_LOG2 = 0.66
#: Environment variable holding the memory budget (bytes, e.g. ``4e9``) of one direct factor
#: for the ``"auto"`` backend.
DIRECT_BUDGET_ENV = "DEC_HODGE_DIRECT_BUDGET"
#: Default budget of one direct factor: this fraction of the physical memory (the explicit
#: decomposition holds two factors beside its operators).
DIRECT_BUDGET_FRACTION = 0.25


def _csr_nbytes(M) -> int:
    M = sp.csr_matrix(M) if not sp.issparse(M) else M
    if not hasattr(M, "indptr"):
        M = M.tocsr()
    return int(M.data.nbytes + M.indices.nbytes + M.indptr.nbytes)


def _dots(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Row dot products of two C-contiguous ``(k, n)`` blocks (einsum: no BLAS threads)."""
    return np.einsum("ij,ij->i", X, Y)


@register_backend("amg", kind="spd", priority=50, available=lambda: importable("pyamg"))
class AMGFactor(BaseFactor):
    r"""Smoothed-aggregation AMG preconditioned CG for a sparse SPD matrix (pyamg).

    Parameters
    ----------
    A : (n, n) scipy.sparse matrix
        Symmetric positive definite (symmetry is checked on a random vector; a singular matrix
        usually fails in the coarse factorisation or by not converging: pin it with
        :class:`dec.solvers.SingularSPDSolver`).
    rtol : float, optional
        Relative residual each column must reach (default :data:`AMG_RTOL`, read when the
        factor is built).
    maxiter : int, optional
        Most CG iterations per solve (default :data:`AMG_MAXITER`).

    Attributes
    ----------
    last_iterations : int
        Iterations of the last :meth:`solve` (the largest over its columns).
    last_residual : float
        Largest true relative residual :math:`|b - A x| / |b|` over the columns of the last
        solve.
    last_column_iterations, last_column_residuals : ndarray
        The same per column.
    setup_time : float
        Seconds to build the hierarchy.
    levels, operator_complexity : int, float
        Levels of the hierarchy and its total entries over those of ``A``.

    Raises
    ------
    ValueError
        ``A`` not square, not finite, or not symmetric; bad ``rtol`` / ``maxiter``.
    SolverError
        The hierarchy cannot be built (a singular coarse level), or a solve does not converge.
    """

    #: Solutions to ``rtol``, not to round-off: listed by
    #: ``dec.solvers.available_backends(iterative=True)`` only.
    iterative = True

    def __init__(self, A, *, rtol: float | None = None, maxiter: int | None = None) -> None:
        rtol = AMG_RTOL if rtol is None else rtol
        maxiter = AMG_MAXITER if maxiter is None else maxiter
        if isinstance(rtol, bool) or not isinstance(rtol, (float, int)) or not 0 < rtol < 1:
            raise ValueError(f"rtol must be a number in (0, 1), got {rtol!r}")
        if isinstance(maxiter, bool) or not isinstance(maxiter, (int, np.integer)) \
                or maxiter < 1:
            raise ValueError(f"maxiter must be a positive integer, got {maxiter!r}")
        self.rtol, self.maxiter = float(rtol), int(maxiter)
        self.last_iterations, self.last_residual = 0, 0.0
        self.last_column_iterations = np.zeros(0, dtype=np.int64)
        self.last_column_residuals = np.zeros(0)
        self.total_iterations = 0
        self.setup_time, self.levels, self.operator_complexity = 0.0, 0, 0.0
        # BaseFactor's checks, but CSR: a canonical CSR float64 matrix (what SingularSPDSolver
        # passes) is shared, not copied (a copy of L_E is 0.9 GB at 1e7 faces); pyamg only
        # reads it, and the solver must not be used after the caller changes it in place
        A = _check_square(A, fmt="csr")
        self.shape = (int(A.shape[0]), int(A.shape[1]))
        self._nbytes = None
        if self.shape[0] == 0:
            self._nbytes = 0
            return
        self._factorize(A)

    def _factorize(self, A: sp.csr_matrix) -> None:
        import pyamg

        t0 = time.perf_counter()
        n = A.shape[0]
        v = np.random.default_rng(12345).standard_normal(n)
        Av, ATv = A @ v, A.T @ v
        if np.linalg.norm(Av - ATv) > 1e-12 * max(np.linalg.norm(Av), 1e-300):
            raise ValueError("A is not symmetric (|A v - A^T v| > 1e-12 |A v| for a random v); "
                             "the AMG backend solves symmetric positive definite systems")
        self._A = A
        try:
            self._ml = pyamg.smoothed_aggregation_solver(
                A, symmetry="hermitian", max_coarse=AMG_MAX_COARSE, max_levels=25,
                coarse_solver="splu", **AMG_OPTIONS)
            if len(self._ml.levels) == 1:          # n <= max_coarse: one exact solve
                self._ml.coarse_solver(A, np.zeros(n))
            else:
                lvl = self._ml.levels[-1]
                self._ml.coarse_solver(lvl.A, np.zeros(lvl.A.shape[0]))
        except RuntimeError as exc:                # SuperLU: singular coarsest level
            raise SolverError(f"AMG hierarchy could not be built ({exc}): A is singular? "
                              "pin its kernel (dec.solvers.SingularSPDSolver)") from exc
        # pyamg keeps the coarse levels as BSR with 1 x 1 blocks: its BSR Gauss-Seidel and
        # products were measured 1.5-2x slower per entry than the CSR ones (L_E, 6e5 unknowns:
        # levels 1-2 took 3x the time of level 0), so every level is made CSR once
        # and the restrictions R = P^T (real symmetric A) become views of the prolongators
        # (a CSC transpose: no second copy of every P)
        for lvl in self._ml.levels:
            for name in ("A", "P"):
                M = getattr(lvl, name, None)
                if M is not None and sp.issparse(M) and M.format != "csr":
                    setattr(lvl, name, M.tocsr())
            if getattr(lvl, "P", None) is not None:
                lvl.R = lvl.P.T
        # pyamg's own cycle without its residual bookkeeping (two extra products with A per
        # preconditioner application in MultilevelSolver.solve); fall back on the public
        # preconditioner if a later pyamg renames it
        self._cycle = getattr(self._ml, "_MultilevelSolver__solve", None)
        self._precond = None if self._cycle is not None else self._ml.aspreconditioner("V")
        self.levels = len(self._ml.levels)
        self.operator_complexity = float(self._ml.operator_complexity())
        self.setup_time = time.perf_counter() - t0

    def _apply_preconditioner(self, R: np.ndarray) -> np.ndarray:
        """One symmetric V-cycle per row of ``R`` (``(k, n)``: one right-hand side per
        contiguous row), from a zero guess."""
        Z = np.empty_like(R)
        for j in range(len(R)):                    # a handful of rows, each a full V-cycle
            if self.levels == 1:
                Z[j] = self._ml.coarse_solver(self._A, R[j])
            elif self._cycle is not None:
                Z[j] = 0.0
                self._cycle(0, Z[j], R[j], "V", 1)
            else:
                Z[j] = self._precond @ R[j]
        return Z

    def _product(self, P: np.ndarray) -> np.ndarray:
        """``(A P^T)^T`` for a ``(k, n)`` block (``A`` symmetric), C-contiguous."""
        if len(P) == 1:
            return (self._A @ P[0])[None, :]
        return np.ascontiguousarray((self._A @ P.T).T)

    def _solve(self, B: np.ndarray, floor=None) -> np.ndarray:
        r"""Preconditioned CG on every column at once (``solve(B, floor=...)``: ``floor``, a
        number or one per column, stops a column at ``|r| <= rtol * max(|b|, floor)``
        instead of ``rtol * |b|``, for right-hand sides that are zero up to round-off, whose
        size before cancellation is ``floor``; passed per call, so thread-safe).

        Per iteration: :math:`\alpha = r^T z / p^T A p`, :math:`x \leftarrow x + \alpha p`,
        :math:`r \leftarrow r - \alpha A p`, :math:`z = M r` (one V-cycle),
        :math:`\beta = r^T z / r_{old}^T z_{old}`, :math:`p \leftarrow z + \beta p`, per column
        (the block is held transposed, one contiguous row per column, so that the dot products
        and the V-cycles read contiguous memory).
        When a column's recursive residual reaches ``rtol`` its true residual is computed; the
        column is done if that is at most :data:`dec.solvers.CONVERGENCE_SLACK` ``* rtol``
        (the recursive residual drifts from the true one by a small factor, as in
        :func:`dec.solvers.cg`), else CG restarts on it from the current iterate."""
        rtol = self.rtol
        vector = B.ndim == 1
        BT = np.ascontiguousarray(B.reshape(len(B), -1).T)      # (k, n)
        k = len(BT)
        XT = np.zeros_like(BT)
        nb = np.sqrt(_dots(BT, BT))
        if floor is not None:
            # residuals relative to the size before cancellation (see solve): a column with
            # |b| at most rtol times it is solved by x = 0
            nb = np.maximum(nb, np.broadcast_to(np.asarray(floor, dtype=np.float64), (k,)))
            small = np.sqrt(_dots(BT, BT)) <= rtol * nb
            if small.any():
                BT = BT.copy()                      # may be a view of the caller's B
                BT[small] = 0.0
        its = np.zeros(k, dtype=np.int64)
        res = np.zeros(k)
        restarts = np.zeros(k, dtype=np.int64)
        cols = np.nonzero(np.any(BT != 0, axis=1))[0]   # active columns (b = 0 gives x = 0)
        Xa, R = XT[cols], BT[cols]                 # copies (fancy indexing)
        Z = self._apply_preconditioner(R)
        P = Z.copy()
        rz = _dots(R, Z)
        it = 0
        while cols.size:
            if it >= self.maxiter:
                rel = np.sqrt(_dots(R, R)) / nb[cols]
                worst = int(np.argmax(rel))
                raise SolverError(
                    f"AMG-CG did not converge: {it} iterations (maxiter), relative residual "
                    f"{rel[worst]:.3e} of column {int(cols[worst])} (asked {rtol:.1e}); raise "
                    "maxiter or use a direct backend", iterations=it, residual=float(rel[worst]))
            it += 1
            AP = self._product(P)
            pap = _dots(P, AP)
            if not np.all(pap > 0):
                raise SolverError("AMG-CG broke down (p^T A p <= 0): A is not positive "
                                  "definite on the right-hand side's Krylov space",
                                  iterations=it, residual=None)
            alpha = (rz / pap)[:, None]
            Xa += alpha * P
            R -= alpha * AP
            rel = np.sqrt(_dots(R, R)) / nb[cols]
            restart = np.zeros(cols.size, dtype=bool)
            hit = np.nonzero(rel <= rtol)[0]
            if hit.size:
                T = BT[cols[hit]] - self._product(Xa[hit])   # true residuals of candidates
                true = np.sqrt(_dots(T, T)) / nb[cols[hit]]
                ok = true <= CONVERGENCE_SLACK * rtol
                done = hit[ok]
                XT[cols[done]] = Xa[done]
                its[cols[done]] = it
                res[cols[done]] = true[ok]
                R[hit[~ok]] = T[~ok]                      # drifted: restart from the iterate
                restart[hit[~ok]] = True
                restarts[cols[hit[~ok]]] += 1
                if restarts.max() > AMG_MAX_RESTARTS:
                    j = int(np.argmax(restarts))
                    worst = float(true[~ok].max())
                    raise SolverError(
                        f"AMG-CG stagnated: column {j} restarted {int(restarts[j])} times with "
                        f"true relative residual {worst:.3e} above {CONVERGENCE_SLACK:g} x rtol "
                        f"{rtol:.1e} (below the attainable accuracy of this system: raise "
                        "rtol)",
                        iterations=it, residual=worst)
                keep = np.ones(cols.size, dtype=bool)
                keep[done] = False
                if not keep.all():
                    cols, Xa, R, P = cols[keep], Xa[keep], R[keep], P[keep]
                    rz, restart = rz[keep], restart[keep]
                if not cols.size:
                    break
            Z = self._apply_preconditioner(R)
            rz_new = _dots(R, Z)
            beta = np.where(restart, 0.0, rz_new / rz)[:, None]
            P = Z + beta * P
            rz = rz_new
        self.last_column_iterations, self.last_column_residuals = its, res
        self.last_iterations = int(its.max()) if k else 0
        self.last_residual = float(res.max()) if k else 0.0
        self.total_iterations += self.last_iterations
        return XT[0] if vector else np.ascontiguousarray(XT.T)

    def _factor_nbytes(self) -> int:
        """Matrices of every level (``A`` and ``P``; ``R`` is a view of ``P``) plus the
        coarsest factor (the finest ``A`` is the caller's when it was shared)."""
        total = 0
        for lvl in self._ml.levels:
            for name in ("A", "P"):                    # R is a view of P
                M = getattr(lvl, name, None)
                if M is not None and sp.issparse(M):
                    total += _csr_nbytes(M)
        lu = getattr(self._ml.coarse_solver, "LU", None)
        if lu is not None:
            total += int(lu.nnz) * BYTES_PER_ENTRY
        return total

    def info(self) -> dict:
        """Hierarchy and last-solve figures, for reports: ``backend``, ``rtol``, ``levels``,
        ``operator_complexity``, ``setup_time``, ``last_iterations``, ``last_residual``,
        ``total_iterations``, ``nbytes``."""
        return {"backend": self.backend, "rtol": self.rtol, "levels": self.levels,
                "operator_complexity": self.operator_complexity,
                "setup_time": self.setup_time, "last_iterations": self.last_iterations,
                "last_residual": self.last_residual,
                "total_iterations": self.total_iterations, "nbytes": self.nbytes}


# ---------------------------------------------------------------------- automatic choice
def estimate_direct_nbytes(A, backend: str | None = None) -> int:
    r"""Predicted memory of a direct factor of the SPD matrix ``A``, without factoring it.

    :math:`\mathrm{nnz}(L) \approx` :data:`FILL_PER_LOG2` :math:`\cdot \mathrm{nnz}(A) \log_2 n`
    (nested-dissection-like fill of a 2D mesh graph, calibrated on surface Laplacians; a 3D
    mesh fills faster, :math:`O(n^{4/3})`, and is underestimated), times
    :data:`dec.solvers.BYTES_PER_ENTRY`; SuperLU (``"scipy"``) stores both triangles, so twice
    that. ``backend``: the direct backend the estimate is for (default: the default one).
    """
    if not sp.issparse(A) or A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be a square scipy.sparse matrix, got {type(A).__name__} "
                         f"{getattr(A, 'shape', None)}")
    n = int(A.shape[0])
    if n == 0:
        return 0
    backend = default_backend() if backend is None else backend
    entries = FILL_PER_LOG2 * A.nnz * max(np.log2(n), 1.0)
    triangles = 1 if backend == "cholmod" else 2
    return int(triangles * entries * BYTES_PER_ENTRY)


def direct_budget() -> int:
    """Memory budget of one direct factor for :func:`choose_backend` and ``"auto"``: the
    environment variable :data:`DIRECT_BUDGET_ENV` (bytes) if set, else
    :data:`DIRECT_BUDGET_FRACTION` of the physical memory."""
    raw = os.environ.get(DIRECT_BUDGET_ENV)
    if raw:
        try:
            value = float(raw)
        except ValueError:
            raise ValueError(f"{DIRECT_BUDGET_ENV} must be a number of bytes (e.g. 4e9), got "
                             f"{raw!r}") from None
        if not value > 0:
            raise ValueError(f"{DIRECT_BUDGET_ENV} must be positive, got {raw!r}")
        return int(value)
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return int(DIRECT_BUDGET_FRACTION * total)


def choose_backend(A, budget_bytes: int | None = None, *, direct: str | None = None) -> str:
    """The backend for the SPD matrix ``A``: the direct ``direct`` (default: the default
    backend) if :func:`estimate_direct_nbytes` fits in ``budget_bytes`` (default
    :func:`direct_budget`), else ``"amg"``; the direct one when pyamg is not installed.

    Examples
    --------
    >>> import scipy.sparse as sp
    >>> A = sp.diags([2.0] * 10).tocsc()
    >>> choose_backend(A, budget_bytes=10**9) == default_backend()
    True
    >>> choose_backend(A, budget_bytes=1) in ("amg", default_backend())
    True
    """
    budget = direct_budget() if budget_bytes is None else budget_bytes
    if isinstance(budget, bool) or not isinstance(budget, (int, float, np.integer)) \
            or not budget > 0:
        raise ValueError(f"budget_bytes must be a positive number, got {budget_bytes!r}")
    direct = default_backend() if direct is None else direct
    if direct not in available_backends("spd"):
        raise ValueError(f"direct backend {direct!r} is not available; available: "
                         f"{available_backends('spd')}")
    if estimate_direct_nbytes(A, direct) <= budget \
            or "amg" not in available_backends("spd", iterative=True):
        return direct
    return "amg"


@register_backend("auto", kind="spd", priority=60)
class AutoFactor:
    """``spd_factor(A, "auto")``: the factor of the backend :func:`choose_backend` picks for
    ``A`` (budget :func:`direct_budget`). Constructing it returns that backend's factor, so
    ``factor.backend`` names the backend actually used (``"cholmod"``, ``"scipy"`` or
    ``"amg"``)."""

    iterative = True

    def __new__(cls, A):
        if not sp.issparse(A):
            raise ValueError(f"A must be a scipy.sparse matrix, got {type(A).__name__}")
        return spd_factor(A, choose_backend(A))

    def solve(self, B):  # pragma: no cover - instances are never of this class
        raise NotImplementedError

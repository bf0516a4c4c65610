r"""Sparse linear solvers: the one module that calls ``scipy.sparse.linalg``.

One protocol, :class:`Factor` ("factor once, solve many right-hand sides"), and a registry of
backends implementing it, each a class registered with :func:`register_backend`:

=============  =========  ==================================================================
backend        kind       class
=============  =========  ==================================================================
``"cholmod"``  spd        :class:`CholmodFactor`: CHOLMOD through scikit-sparse 0.4.16, AMD
                          ordering; only when ``sksparse.cholmod`` imports (priority 0)
``"scipy"``    spd        :class:`SuperLUSPDFactor`: SuperLU with the symmetric options
                          (``permc_spec="MMD_AT_PLUS_A"``, ``diag_pivot_thresh=0``,
                          ``SymmetricMode``); always available (priority 10)
``"superlu"``  general    :class:`SuperLUFactor`: SuperLU with partial pivoting and COLAMD
                          ordering, for any square non-singular matrix (non-symmetric,
                          indefinite, KKT systems); always available
``"amg"``      spd        :class:`dec.amg.AMGFactor`: smoothed-aggregation AMG preconditioned
                          CG (pyamg), relative residual 1e-12; for matrices whose direct
                          factor does not fit in memory (priority 50, registered by
                          :mod:`dec.amg`, imported with the package)
``"auto"``     spd        :class:`dec.amg.AutoFactor`: the direct default when its estimated
                          factor fits :func:`dec.amg.direct_budget`, else ``"amg"``
                          (:func:`dec.amg.choose_backend`; priority 60)
=============  =========  ==================================================================

* :func:`spd_factor` factors a symmetric positive definite sparse matrix with the ``"spd"``
  backend of lowest priority number that is available (or the one asked for), and
  :func:`lu_factor` a general square sparse matrix with a ``"general"`` backend. The backend
  is reported as ``factor.backend`` and the memory of the factor as ``factor.nbytes``.
  SuperLU with the symmetric options was measured 5.5x faster than SuperLU with its defaults
  on the vertex Laplacian of a 10^6-face triangle mesh (it factors ``A + A^T`` ordered by
  minimum degree and never pivots off the diagonal, which an SPD matrix does not need).

* :class:`SingularSPDSolver` solves ``A x = b`` for a symmetric positive semidefinite ``A``
  whose kernel is known to be spanned by the indicator vectors of given blocks (constants per
  connected component for a graph Laplacian): one unknown per block is pinned to zero, the
  reduced SPD matrix is factored, and the result is shifted to zero mean per block. This is
  exact, not an ``eps * I`` regularisation.

* :class:`PSDSolver`: a shifted factorisation plus iterative refinement for a semidefinite
  matrix with an unknown kernel and a consistent right-hand side.

* :func:`triangular_solve` solves a sparse triangular system (no factorisation needed).

* :func:`cg` and :func:`lsqr` wrap the iterative solvers with today's keywords (``rtol``,
  ``atol``), check convergence and raise :class:`~dec.SolverError` with iterations and
  residual when they fail.

Adding a backend
----------------
A new backend (an algebraic-multigrid preconditioned CG, a distributed direct solver, ...) is
one class plus the decorator; nothing else changes, and every caller (``spd_factor``,
:class:`SingularSPDSolver`, :class:`PSDSolver`, ``hodge``) can use it by name::

    @register_backend("amg-cg", kind="spd", priority=20,
                      available=lambda: importable("pyamg"))
    class AMGFactor(BaseFactor):
        def _factorize(self, A):            # A: validated (n, n) CSC float64, n >= 1
            import pyamg
            self._ml = pyamg.smoothed_aggregation_solver(A)
            self._A = A
        def _solve(self, B):                # B: C-contiguous float64, (n,) or (n, c)
            ...                             # one preconditioned CG per column
        def _factor_nbytes(self):
            return sum(level.A.data.nbytes for level in self._ml.levels)

:class:`BaseFactor` does the input checks, the empty matrix, the shape checks of the
right-hand side and the NaN/inf check of every solution. A class that does not derive from it
only has to satisfy :class:`Factor` and accept ``cls(A)``.
"""

from __future__ import annotations

import abc
import importlib
import itertools
import threading
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from dec import kernels
from dec.errors import SolverError
from dec.threads import solve_threads

__all__ = [
    "BYTES_PER_ENTRY",
    "CG_RTOL",
    "CONVERGENCE_SLACK",
    "KINDS",
    "LSQR_TOL",
    "PSD_MAX_STEPS",
    "PSD_RTOL",
    "PSD_SHIFT",
    "PSD_STALL",
    "BaseFactor",
    "CholmodFactor",
    "Factor",
    "PSDSolver",
    "SPDFactor",
    "SingularSPDSolver",
    "SuperLUFactor",
    "SuperLUSPDFactor",
    "available_backends",
    "cg",
    "default_backend",
    "importable",
    "lsqr",
    "lu_factor",
    "register_backend",
    "registered_backends",
    "spd_factor",
    "triangular_solve",
    "unregister_backend",
]

#: Kinds of backends: ``"spd"`` (symmetric positive definite matrices, :func:`spd_factor`) and
#: ``"general"`` (any square non-singular matrix, :func:`lu_factor`).
KINDS = ("spd", "general")

#: Bytes per stored entry of a sparse factor in the :attr:`Factor.nbytes` estimates: an 8-byte
#: float64 value and a 4-byte row index (the column pointers are ignored).
BYTES_PER_ENTRY = 12

#: Refinement steps :class:`SingularSPDSolver` may take when the first residual is above
#: :data:`SINGULAR_RTOL`.
SINGULAR_REFINE_STEPS = 3
#: Above this many right-hand sides :class:`SingularSPDSolver` checks the residual of two
#: random combinations of the solutions instead of every column.
RESIDUAL_COLUMNS = 4
#: Default relative shift of :class:`PSDSolver`: ``delta = PSD_SHIFT * mean(|diag A|)``.
PSD_SHIFT = 1e-10
#: Default relative residual :math:`|b - A x| / |b|` that :class:`PSDSolver` must reach.
PSD_RTOL = 1e-12
#: Default maximum number of refinement steps of :class:`PSDSolver`.
PSD_MAX_STEPS = 30
#: :class:`PSDSolver` refines past ``rtol`` towards this residual while each step at least
#: halves it: the orthogonality of a projection's residual to its range is this accurate
#: (``<x - P x, P x> = p^T r``), 1e-12 relative is not enough for a 1e-12 orthogonality test.
PSD_TARGET = 1e-15
#: :class:`PSDSolver` stops past ``rtol`` when, in every column above the target, the
#: residual the shift leaves (``delta D dx``, exact in exact arithmetic) is below this
#: fraction of the measured residual: the rest is rounding, and a further step would not
#: halve it (measured on L_F at 3e5 tets: residuals 2.2e-10, 2.7e-14, 2.6e-14, 2.7e-14;
#: the third step only confirmed the stall).
PSD_STALL = 0.1
#: Relative residual a pinned (SingularSPDSolver) solve must reach; a backward-stable
#: Cholesky solve gives about eps * cond (1e-8 at worst on 1e6-vertex Laplacians), a wrong
#: kernel O(1).
SINGULAR_RTOL = 1e-6
#: Default relative residual of :func:`cg`.
CG_RTOL = 1e-10
#: Default ``atol`` and ``btol`` of :func:`lsqr`.
LSQR_TOL = 1e-12
#: :func:`cg` raises when the true relative residual exceeds ``CONVERGENCE_SLACK * rtol``
#: (CG's recursive residual drifts from the true one by a small factor).
CONVERGENCE_SLACK = 10.0


# ---------------------------------------------------------------------- the protocol
@runtime_checkable
class Factor(Protocol):
    """A factorisation of a sparse square matrix ``A``: factor once, solve many times.

    Attributes
    ----------
    backend : str
        Name of the registered backend that built it (``"cholmod"``, ``"scipy"``,
        ``"superlu"``, ...).
    shape : tuple of int
        ``(n, n)``, the shape of ``A``.
    nbytes : int
        Best estimate of the memory held by the factor, in bytes (:data:`BYTES_PER_ENTRY` per
        stored entry of the triangular factors).
    """

    backend: str
    shape: tuple[int, int]

    @property
    def nbytes(self) -> int:  # pragma: no cover - protocol
        """Memory of the factor in bytes (best estimate)."""
        ...

    def solve(self, B) -> np.ndarray:  # pragma: no cover - protocol
        """Solve ``A X = B`` for ``B`` of shape ``(n,)`` or ``(n, c)``."""
        ...


# ---------------------------------------------------------------------- the registry
@dataclass(frozen=True)
class _Backend:
    name: str
    kind: str
    cls: type
    priority: int
    available: Callable[[], bool]
    order: int                      # registration order, breaks priority ties


_BACKENDS: dict[str, dict[str, _Backend]] = {kind: {} for kind in KINDS}


def _check_kind(kind) -> str:
    if not isinstance(kind, str) or kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    return kind


def register_backend(name: str, *, kind: str = "spd", priority: int = 100,
                     available: Callable[[], bool] | None = None, replace: bool = False):
    """Class decorator registering a solver backend under ``name``.

    The class must build a :class:`Factor` from ``cls(A)`` (``A`` any square scipy.sparse
    matrix); deriving from :class:`BaseFactor` gives the input checks for free. The decorator
    sets the class attributes ``backend = name`` and ``kind = kind`` and returns the class
    unchanged otherwise.

    Parameters
    ----------
    name : str
        Backend name, as passed to ``spd_factor(A, backend=name)`` and reported in
        ``factor.backend``.
    kind : {"spd", "general"}
        ``"spd"``: symmetric positive definite matrices (:func:`spd_factor`, the solvers built
        on it); ``"general"``: any square non-singular matrix (:func:`lu_factor`).
    priority : int, default 100
        Lower is preferred: the default backend of a kind is the available one with the lowest
        priority (ties: first registered).
    available : callable, optional
        ``available() -> bool``: whether the backend works on this machine (e.g.
        ``lambda: importable("sksparse.cholmod")``). Default: always available.
    replace : bool, default False
        Allow replacing a backend already registered under the same kind and name.

    Returns
    -------
    callable
        The decorator.

    Raises
    ------
    ValueError
        Bad ``name``, ``kind`` or ``priority``, a name already taken (without ``replace``),
        or a class without a ``solve`` method.

    Examples
    --------
    >>> @register_backend("dense-demo", kind="general", priority=1000)
    ... class DenseFactor(BaseFactor):
    ...     def _factorize(self, A):
    ...         self._inv = np.linalg.inv(A.toarray())
    ...     def _solve(self, B):
    ...         return self._inv @ B
    ...     def _factor_nbytes(self):
    ...         return self._inv.nbytes
    >>> lu_factor(sp.eye(2).tocsc(), backend="dense-demo").solve(np.ones(2)).tolist()
    [1.0, 1.0]
    >>> _ = unregister_backend("dense-demo", kind="general")
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"backend name must be a non-empty string, got {name!r}")
    kind = _check_kind(kind)
    if isinstance(priority, bool) or not isinstance(priority, (int, np.integer)):
        raise ValueError(f"priority must be an integer, got {priority!r}")
    if available is None:
        available = _always
    if not callable(available):
        raise ValueError(f"available must be a callable returning bool, got {available!r}")

    def decorate(cls):
        if not isinstance(cls, type) or not callable(getattr(cls, "solve", None)):
            raise ValueError(f"backend {name!r} must be a class with a solve(B) method, got "
                             f"{cls!r}")
        table = _BACKENDS[kind]
        if name in table and not replace and table[name].cls is not cls:
            raise ValueError(f"a {kind} backend named {name!r} is already registered "
                             f"({table[name].cls.__name__}); pass replace=True to replace it")
        order = table[name].order if name in table else next(_ORDER)
        table[name] = _Backend(name, kind, cls, int(priority), available, order)
        cls.backend = name
        cls.kind = kind
        return cls

    return decorate


def unregister_backend(name: str, *, kind: str = "spd") -> type:
    """Remove a registered backend; returns its class. Raises ValueError if unknown."""
    table = _BACKENDS[_check_kind(kind)]
    if name not in table:
        raise ValueError(f"no {kind} backend named {name!r}; registered: {sorted(table)}")
    return table.pop(name).cls


_ORDER = itertools.count()


def _always() -> bool:
    return True


@cache
def importable(module: str) -> bool:
    """True if ``import module`` succeeds (cached: a failed import is retried only once per
    process). For the ``available=`` argument of :func:`register_backend`."""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def _ranked(kind: str) -> list[_Backend]:
    return sorted(_BACKENDS[_check_kind(kind)].values(), key=lambda b: (b.priority, b.order))


def registered_backends(kind: str = "spd") -> list[str]:
    """Names of every registered backend of ``kind``, installed or not, preferred first."""
    return [b.name for b in _ranked(kind)]


def available_backends(kind: str = "spd", *, iterative: bool = False) -> list[str]:
    """Backends of ``kind`` that work on this machine, preferred (fastest) first.

    For ``kind="spd"`` this is ``["cholmod", "scipy"]`` with scikit-sparse installed and
    ``["scipy"]`` without; for ``kind="general"``, ``["superlu"]``. Backends whose class sets
    ``iterative = True`` (``"amg"``, ``"auto"`` of :mod:`dec.amg`: solutions to a tolerance,
    not to round-off) are listed only with ``iterative=True`` (after the direct ones of
    lower priority number) and are never the default.
    """
    return [b.name for b in _ranked(kind) if b.available()
            and (iterative or not getattr(b.cls, "iterative", False))]


def default_backend(kind: str = "spd") -> str:
    """The backend used when none is asked for (the first of :func:`available_backends`)."""
    names = available_backends(kind)
    if not names:  # pragma: no cover - SuperLU is always registered
        raise ValueError(f"no {kind} backend is available; registered: "
                         f"{registered_backends(kind)}")
    return names[0]


def _lookup(kind: str, backend: str | None) -> _Backend:
    if backend is None:
        backend = default_backend(kind)
    table = _BACKENDS[kind]
    if not isinstance(backend, str) or backend not in table:
        raise ValueError(f"backend must be one of {registered_backends(kind)} for {kind} "
                         f"matrices, got {backend!r}")
    entry = table[backend]
    if not entry.available():
        raise ValueError(f"backend {backend!r} is not installed here; available: "
                         f"{available_backends(kind)}")
    return entry


# ---------------------------------------------------------------------- validation
def _check_square(A, name: str = "A", fmt: str = "csc") -> sp.csc_matrix | sp.csr_matrix:
    """Validate a square sparse matrix; return it as float64 CSC (or CSR), sharing the data
    of an input that already has that format and dtype (never modified)."""
    if not sp.issparse(A):
        raise ValueError(f"{name} must be a scipy.sparse matrix, got {type(A).__name__}")
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"{name} must be square, got shape {A.shape}")
    A = (sp.csr_matrix if fmt == "csr" else sp.csc_matrix)(A, dtype=np.float64)
    if not A.has_canonical_format:       # the backends sort indices in place: not the input's
        A = A.copy()
        A.sum_duplicates()
    if A.nnz and not np.isfinite(A.data).all():
        raise ValueError(f"{name} contains NaN or inf")
    return A


def _check_rhs(B, n: int) -> np.ndarray:
    B = np.asarray(B, dtype=np.float64)
    if B.ndim not in (1, 2) or B.shape[0] != n:
        raise ValueError(f"right-hand side must have shape ({n},) or ({n}, c), got {B.shape}")
    return B


def _check_solution(X: np.ndarray) -> np.ndarray:
    if not np.isfinite(X).all():
        raise SolverError("the solve produced NaN or inf (singular matrix?)")
    return X


# ---------------------------------------------------------------------- backends
class BaseFactor(abc.ABC):
    """Base class of the direct backends: validation common to all, three hooks to write.

    ``BaseFactor(A)`` checks that ``A`` is a square scipy.sparse matrix with finite entries,
    converts it to CSC float64 (the caller's matrix is not modified) and, unless ``n = 0``,
    calls ``self._factorize(A)``. :meth:`solve` checks the right-hand side, calls
    ``self._solve(B)`` with a C-contiguous float64 copy and checks that the solution is
    finite. A subclass implements:

    * ``_factorize(A)``: factor the validated ``(n, n)`` CSC float64 matrix (``n >= 1``);
      raise :class:`~dec.SolverError` if it cannot be factored;
    * ``_solve(B)``: return :math:`A^{-1} B` for ``B`` of shape ``(n,)`` or ``(n, c)``;
    * ``_factor_nbytes()``: memory of the factor in bytes (called once, on the first access
      of :attr:`nbytes`, so it may be expensive).
    """

    backend: str = ""
    kind: str = ""
    #: Whether :meth:`_factor_nbytes` costs nothing (SuperLU counts its entries; CHOLMOD has
    #: to extract L, about 2.6 s at 1e6 unknowns), so that reports may ask for it.
    cheap_nbytes: ClassVar[bool] = True

    def __init__(self, A) -> None:
        A = _check_square(A)
        self.shape: tuple[int, int] = (int(A.shape[0]), int(A.shape[1]))
        self._nbytes: int | None = None
        if self.shape[0] == 0:
            self._nbytes = 0
            return
        self._factorize(A)

    @abc.abstractmethod
    def _factorize(self, A: sp.csc_matrix) -> None:
        """Factor the validated matrix (``n >= 1``)."""

    @abc.abstractmethod
    def _solve(self, B: np.ndarray) -> np.ndarray:
        """``A^{-1} B`` for a C-contiguous float64 ``B``."""

    @abc.abstractmethod
    def _factor_nbytes(self) -> int:
        """Memory of the factor in bytes."""

    @property
    def nbytes(self) -> int:
        """Memory of the factor in bytes (best estimate; 0 for an empty matrix)."""
        if self._nbytes is None:
            self._nbytes = int(self._factor_nbytes())
        return self._nbytes

    @property
    def nbytes_if_cheap(self) -> int | None:
        """:attr:`nbytes` when it is known or free to count, else None (what reports show
        without slowing a decomposition down)."""
        if self._nbytes is None and not self.cheap_nbytes:
            return None
        return self.nbytes

    #: Whether ``_solve`` accepts ``out=`` (writes the solution there).
    _solves_into: bool = False

    def solve(self, B, out=None, **options) -> np.ndarray:
        """Solve ``A X = B`` for a vector ``(n,)`` or a block ``(n, c)`` of right-hand sides.
        ``options`` go to the backend's ``_solve`` (e.g. ``floor`` of
        :class:`dec.amg.AMGFactor`; direct backends take none). ``out``: a C-contiguous
        float64 array of ``B``'s shape (not sharing ``B``'s memory) that receives the
        solution, which is returned.

        Raises
        ------
        ValueError
            ``B`` of the wrong shape.
        SolverError
            The solution has NaN or inf entries (a singular matrix that factored).
        """
        B = _check_rhs(B, self.shape[0])
        if out is not None and not (isinstance(out, np.ndarray) and out.shape == B.shape
                                    and out.dtype == np.float64 and out.flags.c_contiguous
                                    and out.flags.writeable and not np.shares_memory(out, B)):
            raise ValueError(f"out must be a writeable C-contiguous float64 array of shape "
                             f"{B.shape}, not sharing memory with B")
        if self.shape[0] == 0:
            if out is None:
                return np.zeros_like(B)
            out.fill(0.0)
            return out
        if out is not None and self._solves_into:
            self._solve(np.ascontiguousarray(B), out=out, **options)
            return _check_solution(out)
        X = np.asarray(self._solve(np.ascontiguousarray(B), **options))
        if X.shape != B.shape:
            X = X.reshape(B.shape)
        if out is not None:
            out[...] = X
            X = out
        return _check_solution(X)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(backend={self.backend!r}, shape={self.shape})"


@register_backend("cholmod", kind="spd", priority=0,
                  available=lambda: importable("sksparse.cholmod"))
class CholmodFactor(BaseFactor):
    r"""Sparse Cholesky :math:`P A P^T = L L^T` with CHOLMOD (scikit-sparse), AMD ordering.

    ``sksparse.cholmod.analyze(A, ordering_method="amd").cholesky(A)``; only the lower
    triangle of ``A`` is read, so ``A`` must be symmetric.

    Raises
    ------
    SolverError
        ``A`` is not positive definite (``CholmodNotPositiveDefiniteError``).
    """

    def _factorize(self, A: sp.csc_matrix) -> None:
        from sksparse.cholmod import CholmodNotPositiveDefiniteError, analyze

        try:
            self._factor = analyze(A, ordering_method="amd").cholesky(A)
        except CholmodNotPositiveDefiniteError as exc:
            raise SolverError(f"matrix is not positive definite: {exc}") from exc

    cheap_nbytes = False
    #: ``(L, perm)`` once :meth:`compile_solves` took over the solves, else None.
    _compiled = None
    _compile_lock = threading.Lock()

    def compile_solves(self) -> bool:
        r"""Solve from here on with :func:`dec.kernels.llt_solve` on the factor extracted
        as a CSC matrix (``L()``, ``P()``), and free CHOLMOD's.

        For a caller that solves wide blocks: on the 94M-entry factor of the implicit
        decomposition's ``L_F`` at 1e6 tets CHOLMOD's supernodal solve takes 0.12 s per
        column whatever the block's width (one BLAS thread: more lose), the compiled one
        0.037 s per column for 65 columns and 0.06 for 18 (two threads), but 0.69 s for a
        single column against 0.25 s. The extraction takes about 1.2 s there and, while both
        exist, twice the factor's memory. The extracted factor is checked first (lower
        triangular, each column's diagonal first and positive, ``P`` a permutation); returns
        False and keeps CHOLMOD's solves when numba is not installed or the check fails.
        :attr:`nbytes` becomes that of the extracted factor."""
        with CholmodFactor._compile_lock:      # one extraction, whoever else asks meanwhile
            return self._compile_solves()

    def _compile_solves(self) -> bool:
        if self._compiled is not None:
            return True
        if not kernels.AVAILABLE or self.shape[0] == 0:
            return False
        n = self.shape[0]
        L = self._factor.L().tocsc()
        if not L.has_sorted_indices:
            L.sort_indices()
        perm = np.ascontiguousarray(self._factor.P(), dtype=np.int64)
        # sorted indices with the diagonal first: every entry of column j is at or below
        # row j (lower triangular)
        ok = (L.shape == (n, n) and L.has_sorted_indices
              and bool(np.all(np.diff(L.indptr) > 0))
              and bool(np.array_equal(L.indices[L.indptr[:-1]], np.arange(n)))
              and bool(np.all(L.data[L.indptr[:-1]] > 0))
              and bool(np.array_equal(np.sort(perm), np.arange(n))))
        if not ok:
            return False
        L.indptr = L.indptr.astype(np.int64)     # n + 1 entries: 64-bit offsets in the loops
        # the work array and its lock first, then _compiled, then CHOLMOD's factor freed: a
        # solve on another thread meanwhile finds either CHOLMOD's factor or all of these
        self._work = None
        self._work_lock = threading.Lock()
        self._nbytes = int(L.data.nbytes + L.indices.nbytes + L.indptr.nbytes + perm.nbytes)
        self._compiled = (L, perm)
        self._factor = None                      # CHOLMOD's factor freed
        return True

    @property
    def _solves_into(self) -> bool:
        return self._compiled is not None

    def _solve(self, B: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        factor = self._factor       # before _compiled: compile_solves frees it after setting that
        if self._compiled is not None:
            return self._compiled_solve(B, out)
        # one BLAS thread per solve (dec.threads: the supernodes' small products lose with
        # more on 2 cores; the factorisation above keeps the user's threads)
        with solve_threads():
            return factor(B)

    def _compiled_solve(self, B: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        L, perm = self._compiled
        B2 = B.reshape(len(B), -1)
        out = np.empty(B2.shape) if out is None else out.reshape(B2.shape)
        # the slabs' array is kept from one block to the next (fresh memory costs more to
        # touch than the solve's arithmetic on it: release_work frees it); a concurrent
        # solve makes its own
        if self._work_lock.acquire(blocking=False):
            try:
                need = kernels.llt_work_size(*B2.shape)
                if self._work is None or self._work.size < need:
                    self._work = None
                    self._work = np.empty(need)
                kernels.llt_solve(L, perm, B2, out, self._work)
            finally:
                self._work_lock.release()
        else:
            kernels.llt_solve(L, perm, B2, out)
        return out.reshape(B.shape)

    def release_work(self) -> None:
        """Free the compiled solves' work array (made again by the next solve)."""
        self._work = None

    def _factor_nbytes(self) -> int:
        # L() extracts the factor as a scipy matrix (about 20% of the factorisation time on a
        # 2D Laplacian, and a temporary copy of L), hence computed on first use only
        return int(self._factor.L().nnz) * BYTES_PER_ENTRY


class _SuperLUBase(BaseFactor):
    """SuperLU ``P_r A P_c = L U`` with the keyword arguments of ``_options``."""

    _options: ClassVar[dict] = {}

    def _factorize(self, A: sp.csc_matrix) -> None:
        try:
            self._lu = spla.splu(A, **self._options)
        except RuntimeError as exc:
            raise SolverError(f"matrix is singular: {exc}") from exc

    def _solve(self, B: np.ndarray) -> np.ndarray:
        return self._lu.solve(B)

    def _factor_nbytes(self) -> int:
        # SuperLU's own count of stored entries of L and U (supernodal storage, including the
        # explicit zeros of dense supernodes); reading it copies nothing, unlike lu.L / lu.U
        return int(self._lu.nnz) * BYTES_PER_ENTRY


@register_backend("scipy", kind="spd", priority=10)
class SuperLUSPDFactor(_SuperLUBase):
    r"""SuperLU with the options for a symmetric positive definite matrix.

    ``splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
    options={"SymmetricMode": True})``: minimum degree ordering of :math:`A + A^T` applied
    symmetrically and no off-diagonal pivoting, so :math:`P A P^T = L U` with
    :math:`U = D L^T`. 5.5x faster than the SuperLU defaults on the vertex Laplacian of a
    10^6-face mesh.

    Raises
    ------
    SolverError
        ``A`` is exactly singular.
    """

    _options: ClassVar[dict] = {"permc_spec": "MMD_AT_PLUS_A", "diag_pivot_thresh": 0.0,
                                "options": {"SymmetricMode": True}}


@register_backend("superlu", kind="general", priority=10)
class SuperLUFactor(_SuperLUBase):
    r"""SuperLU with partial pivoting for a general square matrix: :math:`P_r A P_c = L U`.

    ``splu(A, permc_spec="COLAMD")`` (scipy's defaults): for non-symmetric or indefinite
    matrices (KKT systems, the square cohomology systems of :mod:`dec.cohomology`).

    Raises
    ------
    SolverError
        ``A`` is exactly singular.
    """

    _options: ClassVar[dict] = {"permc_spec": "COLAMD"}


# ---------------------------------------------------------------------- factories
def spd_factor(A, backend: str | None = None) -> Factor:
    """Factor a sparse symmetric positive definite matrix once, for many solves.

    Parameters
    ----------
    A : (n, n) scipy.sparse matrix
        Symmetric positive definite (not checked: CHOLMOD reads the lower triangle only).
    backend : str, optional
        A name of :func:`available_backends` ``("spd")``; default :func:`default_backend`.

    Returns
    -------
    Factor
        With ``.solve(B)``, ``.backend``, ``.shape`` and ``.nbytes``.

    Raises
    ------
    ValueError
        ``A`` not a square sparse matrix or not finite; an unknown or uninstalled backend.
    SolverError
        ``A`` is not positive definite (CHOLMOD) or exactly singular (SuperLU).
    """
    return _lookup("spd", backend).cls(A)


def lu_factor(A, backend: str | None = None) -> Factor:
    """Factor a general square sparse matrix (non-symmetric or indefinite) once.

    Parameters
    ----------
    A : (n, n) scipy.sparse matrix
        Non-singular.
    backend : str, optional
        A name of :func:`available_backends` ``("general")``; default ``"superlu"``.

    Returns
    -------
    Factor
        With ``.solve(B)``, ``.backend``, ``.shape`` and ``.nbytes``.

    Raises
    ------
    ValueError
        ``A`` not a square sparse matrix or not finite; an unknown or uninstalled backend.
    SolverError
        ``A`` is exactly singular.
    """
    return _lookup("general", backend).cls(A)


class SPDFactor:
    """A factorisation of a sparse symmetric positive definite matrix, reused for every solve.

    Kept for compatibility: ``SPDFactor(A, backend)`` builds ``spd_factor(A, backend)`` (the
    registered backend class) and delegates to it.

    Parameters
    ----------
    A : (n, n) scipy.sparse matrix
        Symmetric positive definite.
    backend : str, optional
        ``"cholmod"`` or ``"scipy"`` (or any registered ``"spd"`` backend). Default:
        :func:`default_backend`.

    Raises
    ------
    SolverError
        If the matrix is not positive definite (CHOLMOD) or exactly singular (SuperLU).
    """

    def __init__(self, A, backend: str | None = None) -> None:
        self._impl = spd_factor(A, backend)
        self.backend: str = self._impl.backend
        self.shape = self._impl.shape

    @property
    def nbytes(self) -> int:
        """Memory of the factor in bytes (best estimate)."""
        return self._impl.nbytes

    def solve(self, B) -> np.ndarray:
        """Solve ``A X = B`` for a vector ``(n,)`` or a block ``(n, c)`` of right-hand sides."""
        return self._impl.solve(B)


def triangular_solve(M, rhs, lower: bool = True) -> np.ndarray:
    r"""Solve :math:`M X = B` for a sparse triangular ``M`` by substitution.

    Forward substitution :math:`x_i = (b_i - \sum_{j < i} M_{ij} x_j) / M_{ii}` for
    ``lower=True``, backward for ``lower=False`` (``scipy.sparse.linalg.spsolve_triangular``);
    entries on the other side of the diagonal are ignored.

    Parameters
    ----------
    M : (n, n) scipy.sparse matrix
        Triangular, non-zero diagonal.
    rhs : (n,) or (n, c) array_like
        Not modified.
    lower : bool, default True
        ``M`` is lower (True) or upper (False) triangular.

    Returns
    -------
    (n,) or (n, c) float64 array

    Raises
    ------
    ValueError
        ``M`` not a square sparse matrix, ``rhs`` of the wrong shape, NaN/inf input.
    SolverError
        A zero on the diagonal, or a non-finite solution.
    """
    M = _check_square(M, "M", fmt="csr")
    B = _check_rhs(rhs, M.shape[0])
    if not np.isfinite(B).all():
        raise ValueError("rhs contains NaN or inf")
    if M.shape[0] == 0:
        return np.zeros_like(B)
    try:
        X = spla.spsolve_triangular(M, B.copy(), lower=bool(lower))
    except np.linalg.LinAlgError as exc:
        raise SolverError(f"the triangular matrix is singular: {exc}") from exc
    return _check_solution(np.asarray(X).reshape(B.shape))


# ---------------------------------------------------------------------- semidefinite solvers
class _FactorMemory:
    """Memory of a solver's inner factor (``self._factor``)."""

    @property
    def nbytes(self) -> int:
        """Memory of the inner factor in bytes (best estimate)."""
        return self._factor.nbytes

    @property
    def nbytes_if_cheap(self) -> int | None:
        """:attr:`nbytes` when free to know (see :attr:`BaseFactor.nbytes_if_cheap`)."""
        return getattr(self._factor, "nbytes_if_cheap", None)

    @property
    def last_iterations(self) -> int:
        """Iterations of the last solve of an iterative backend (``"amg"``: CG iterations,
        the most over the columns); 0 for a direct factor."""
        return int(getattr(self._factor, "last_iterations", 0))

    @property
    def factor(self) -> Factor:
        """The inner :class:`Factor` (e.g. :class:`dec.amg.AMGFactor`, for its ``info()``)."""
        return self._factor


class SingularSPDSolver(_FactorMemory):
    r"""Solve :math:`A x = b` for PSD ``A`` with kernel = span of block indicator vectors.

    ``labels[i]`` is the block of unknown ``i`` (e.g. the connected component of a vertex);
    the kernel of ``A`` must be exactly the piecewise-constant vectors on the blocks with a
    non-negative label; unknowns labelled ``-1`` belong to blocks on which ``A`` is definite
    (e.g. a component with Dirichlet values on its boundary), nothing is pinned or projected
    there. The right-hand side is projected onto the range (zero sum per kernel block; the
    removed part is reported as :attr:`last_incompatibility`, relative to ``|b|``), one
    unknown per kernel block is pinned, the reduced SPD matrix :math:`A[\bar p, \bar p]`
    (``p`` the pinned unknowns) is factored once with :func:`spd_factor`, and each solution is
    returned with zero mean per kernel block: the minimum-norm solution of the singular
    system. ``backend`` and ``nbytes`` are those of that factor.
    """

    def __init__(self, A, labels, backend: str | None = None) -> None:
        A = _check_square(A, fmt="csr")         # a CSR input (the Laplacians) is not copied
        labels = np.asarray(labels)
        if labels.shape != (A.shape[0],):
            raise ValueError(f"labels must have shape ({A.shape[0]},), got {labels.shape}")
        n = A.shape[0]
        in_kernel = labels >= 0
        self._rows = np.nonzero(in_kernel)[0]                  # unknowns of kernel blocks
        _, lab = np.unique(labels[in_kernel], return_inverse=True)
        self._labels = lab.reshape(-1)
        self.n_blocks = int(self._labels.max()) + 1 if len(self._labels) else 0
        pins = np.full(self.n_blocks, n, dtype=np.int64)
        np.minimum.at(pins, self._labels, self._rows)
        self.pins = pins
        keep = np.ones(n, dtype=bool)
        keep[pins] = False
        self._keep = np.nonzero(keep)[0]
        self._sizes = np.bincount(self._labels, minlength=self.n_blocks)
        # block means as one sparse product (blocks x kernel unknowns), for any number of
        # right-hand sides at once
        self._mean_op = sp.csr_matrix(
            (1.0 / self._sizes[self._labels], (self._labels, np.arange(len(self._labels)))),
            shape=(self.n_blocks, len(self._labels)))
        # fast paths for the usual case, one kernel block covering every unknown (a closed
        # connected surface): centring is a column mean, the reduced unknowns a slice
        self._whole = len(self._rows) == n
        k = self._keep
        self._keep_slice = (slice(int(k[0]), int(k[-1]) + 1) if len(k) and
                            int(k[-1]) - int(k[0]) + 1 == len(k) else None)
        # one copy of the entries: a contiguous range of unknowns is cut out of the CSR matrix
        # in one pass (A[k][:, k] of a CSC copy made four: L_E at 1e7 faces is 0.9 GB each)
        if self._keep_slice is not None:
            self._reduced = A[self._keep_slice, self._keep_slice].tocsr()
        else:
            self._reduced = A[self._keep][:, self._keep].tocsr()
        self._factor = spd_factor(self._reduced, backend)
        self.backend: str = self._factor.backend
        self.shape = A.shape
        self.last_incompatibility = 0.0
        self.last_residual = 0.0

    def _centre(self, X: np.ndarray) -> np.ndarray:
        """``X`` minus its mean on each kernel block (other unknowns unchanged)."""
        if not self.n_blocks:
            return X.copy()
        if self._whole:
            if self.n_blocks == 1:
                # (numpy's mean, not a BLAS product with ones, which was faster for blocks but
                # summed in another order: the pinned residual of the far-flung-vertex mesh of
                # tests/test_hostile.py, 1.0e-6 at the threshold, then fell on the other side)
                return X - X.mean(axis=0)
            return X - (self._mean_op @ X)[self._labels]
        out = X.copy()
        Xk = X[self._rows]
        out[self._rows] = Xk - (self._mean_op @ Xk)[self._labels]
        return out

    def solve(self, b, scale=None, floor: bool = False) -> np.ndarray:
        """Minimum-norm solution (zero mean per kernel block) for ``(n,)`` or ``(n, c)``
        ``b``. The residual check is relative to ``max(|b|, scale)`` per column: pass as
        ``scale`` (an array, or a callable evaluated only when the check against ``|b|``
        fails) the size ``b`` would have without cancellation (``| |A^T| |M x| |`` for
        ``b = A^T M x``), so that a right-hand side that is zero up to round-off (a field in
        the kernel, such as a harmonic one) is not asked for digits it does not have.

        ``floor=True`` (with ``scale``): an iterative backend also *stops* at that residual,
        ``rtol * max(|b|, scale)`` (the certificate's solves of near-zero right-hand sides,
        where CG would otherwise iterate on round-off); direct factors ignore it."""
        iterative = getattr(self._factor, "iterative", False)
        if floor and iterative and scale is not None:
            scale = np.asarray(scale() if callable(scale) else scale, dtype=np.float64)
        b = _check_rhs(b, self.shape[0])
        bc = self._centre(b)
        nb = float(np.linalg.norm(b))
        self.last_incompatibility = float(np.linalg.norm(b - bc)) / nb if nb > 0 else 0.0
        x = np.zeros_like(bc)
        ks = self._keep if self._keep_slice is None else self._keep_slice
        bk = bc[ks]
        if floor and iterative and scale is not None:
            xk = self._factor.solve(bk, floor=scale)
        else:
            xk = self._factor.solve(bk)
        # the reduced matrix is definite only if the labels name the whole kernel: a wrong
        # kernel still "factors" by round-off and returns garbage, which the residual shows.
        # Many right-hand sides: the residual of two fixed random combinations of them (a
        # wrong kernel spoils every solution, so it shows in any combination; one product
        # instead of one per column: 2 s of a 101-column solve at 1e6 faces)
        comb = None
        if xk.ndim == 2 and xk.shape[1] > RESIDUAL_COLUMNS:
            comb = np.random.default_rng(0).standard_normal((xk.shape[1], 2))
            bt, xt = bk @ comb, xk @ comb
        else:
            bt, xt = bk, xk
        nbk = np.linalg.norm(bt, axis=0)
        r = np.linalg.norm(self._reduced @ xt - bt, axis=0)
        res = float(np.max(r / np.where(nbk > 0, nbk, 1.0))) if r.size else 0.0
        if not res <= SINGULAR_RTOL and scale is not None:
            # measured against the size b would have without cancellation (``scale`` may be
            # a callable, evaluated only here: it costs a product with |A^T|)
            floor = np.asarray(scale() if callable(scale) else scale, dtype=np.float64)
            if comb is not None:
                floor = np.abs(comb).T @ np.broadcast_to(floor, (xk.shape[1],))
            nbk = np.maximum(nbk, floor)
            res = float(np.max(r / np.where(nbk > 0, nbk, 1.0))) if r.size else 0.0
        # an ill-conditioned but valid system (a mesh with a far-flung vertex: 1.02e-6) is
        # brought down by a few steps of iterative refinement; a wrong kernel is not
        steps = 0
        while not res <= SINGULAR_RTOL and steps < SINGULAR_REFINE_STEPS and np.isfinite(res):
            steps += 1
            xn = xk + self._factor.solve(bk - self._reduced @ xk)
            xt = xn if comb is None else xn @ comb
            r = np.linalg.norm(self._reduced @ xt - bt, axis=0)
            rn = float(np.max(r / np.where(nbk > 0, nbk, 1.0))) if r.size else 0.0
            if not rn < res:                 # diverging: the factor is not accurate enough
                break
            xk, res = xn, rn
        self.last_residual = res
        if not res <= SINGULAR_RTOL:
            raise SolverError(f"the pinned system has relative residual {res:.2e} > "
                              f"{SINGULAR_RTOL:.0e}: the kernel of A is not the constants on "
                              "the labelled blocks (wrong labels, or a singular block)",
                              residual=res)
        x[ks] = xk
        return self._centre(x)


class PSDSolver(_FactorMemory):
    r"""Minimum-residual solves of :math:`A x = b` for a sparse symmetric positive
    *semi*-definite ``A`` with an unknown (small) kernel and a consistent right-hand side
    (:math:`b \in \operatorname{Im} A`).

    ``A + delta D`` (``D = diag A``, ``delta = shift``, default :data:`PSD_SHIFT`: a shift
    relative to each row's scale) is factored once with :func:`spd_factor`; each solve runs
    iterative refinement :math:`x \leftarrow x + (A + \delta D)^{-1}(b - A x)` from
    :math:`x = 0`. In the Jacobi-scaled unknowns :math:`y = D^{1/2} x`, with
    :math:`\hat A = D^{-1/2} A D^{-1/2}`, every iterate stays in
    :math:`\operatorname{Im} \hat A` and the error of each eigencomponent is multiplied by
    :math:`\delta / (\hat\lambda + \delta)` per step: the limit is the solution of least
    :math:`D`-norm. In floating point the kernel component
    picks up round-off amplified by :math:`1/\delta` (about ``eps / shift``, 1e-6 relative):
    irrelevant to every quantity in the range (``A x``, or ``G x`` when ``A = G^T M G``),
    which is what the shift must not change, and does not. Raises :class:`~dec.SolverError`
    if ``|b - A x| > rtol |b|`` (``rtol`` default :data:`PSD_RTOL`) after ``max_steps``
    (default :data:`PSD_MAX_STEPS`); past ``rtol`` the refinement goes on towards
    :data:`PSD_TARGET` while each step at least halves the residual. ``backend`` and
    ``nbytes`` are those of the factor. ``compiled=True`` asks for the compiled block solves
    of :meth:`CholmodFactor.compile_solves` (3x faster for blocks of 65 right-hand sides,
    2.8x slower for one); :attr:`compiled` says whether they are used.
    """

    def __init__(self, A, *, shift: float = PSD_SHIFT, rtol: float = PSD_RTOL,
                 max_steps: int = PSD_MAX_STEPS, backend: str | None = None,
                 compiled: bool = False) -> None:
        # kept as CSR for the residual products (a CSR input is shared, not copied: the
        # caller's normal matrix is not held twice); the shifted copy for the factor is
        # temporary
        A = _check_square(A, fmt="csr")
        self._A = A
        d = np.abs(A.diagonal())
        # the shift is relative to each diagonal entry (a Jacobi-scaled shift): rows whose
        # scales differ by many orders of magnitude (weights spanning 1e8, level-set areas
        # spanning 1e6) are all shifted by the same relative amount; zero rows get the mean
        ref = float(d.mean()) if len(d) and d.mean() > 0 else 1.0
        self._shift_diag = shift * np.where(d > 0, d, ref)
        self.delta = float(shift * ref)
        shifted = (A + sp.diags(self._shift_diag)).tocsc()
        self._factor = spd_factor(shifted, backend)
        del shifted
        # compiled block solves (CholmodFactor.compile_solves): for a caller that solves
        # wide blocks; a backend without them, or no numba, keeps its own solves
        self.compiled = bool(compiled and hasattr(self._factor, "compile_solves")
                             and self._factor.compile_solves())
        self.backend: str = self._factor.backend
        self.rtol, self.max_steps = rtol, max_steps
        self.shape = A.shape
        self.last_steps = 0
        self.last_residual = 0.0

    def release_work(self) -> None:
        """Free the work array of the compiled solves, if any (made again when needed)."""
        release = getattr(self._factor, "release_work", None)
        if release is not None:
            release()

    def _solve_into(self, b: np.ndarray, out: np.ndarray) -> None:
        """``out[...] = factor^-1 b`` (a factor of the :class:`Factor` protocol need not take
        ``out``)."""
        # BaseFactor.solve itself, not a subclass's override (a user's solve(B) need not
        # take out=)
        if getattr(type(self._factor), "solve", None) is BaseFactor.solve:
            self._factor.solve(b, out=out)
        else:
            out[...] = self._factor.solve(b)

    def solve(self, b, scale=None, target: float | None = None, *, out=None,
              work=None) -> np.ndarray:
        """Solve for ``(n,)`` or ``(n, c)`` ``b``. The residual is measured relative to
        ``max(|b|, scale)``: pass as ``scale`` the size ``b`` would have without cancellation
        (e.g. ``| |G^T| |M v| |`` for ``b = G^T M v``), so that a right-hand side that is
        zero up to round-off (a field already in the kernel) is not asked for digits it does
        not have. ``target`` (default :data:`PSD_TARGET`) is the residual at which the
        refinement stops early; between ``rtol`` and it, it goes on while a step at least
        halves the residual (a caller that needs less than PSD_TARGET saves the last,
        stalling step).

        ``out`` and ``work``: C-contiguous float64 arrays of ``b``'s shape (not ``b``
        itself) that receive the solution (returned) and the residual, for a caller that
        solves block after block and reuses its arrays (fresh memory costs more to touch
        than the arithmetic: 2-3 s per GB on a virtual machine that returns freed pages to
        its host)."""
        b = _check_rhs(b, self.shape[0])
        target = PSD_TARGET if target is None else float(target)
        for name, a in (("out", out), ("work", work)):
            if a is not None and not (isinstance(a, np.ndarray) and a.shape == b.shape
                                      and a.dtype == np.float64 and a.flags.c_contiguous
                                      and a.flags.writeable and not np.shares_memory(a, b)):
                raise ValueError(f"{name} must be a writeable C-contiguous float64 array of "
                                 f"shape {b.shape}, not sharing memory with b")
        if out is not None and work is not None and np.shares_memory(out, work):
            raise ValueError("out and work must not share memory")

        if b.size == 0:                       # no columns, or n = 0: nothing to refine
            x = np.zeros_like(b, order="C") if out is None else out
            x.fill(0.0)
            self.last_steps, self.last_residual = 0, 0.0
            return x

        def colnorm(a):                       # column norms without a squared copy of a
            a2 = a.reshape(len(a), -1)
            return np.sqrt(np.einsum("ij,ij->j", a2, a2)).reshape(a.shape[1:])

        nb = colnorm(b)
        if scale is not None:
            nb = np.maximum(nb, np.asarray(scale, dtype=np.float64))
        # x and the residual r are the only arrays of b's size made here (written in place
        # every step: at 1e6 tets a block of samples is 0.2-0.4 GB, and fresh memory costs
        # more to touch than the arithmetic); the first step solves with b itself
        x = np.empty_like(b, order="C") if out is None else out
        r = np.empty_like(x) if work is None else work
        step = 0
        prev = np.inf
        dx = None
        shift2 = self._shift_diag ** 2
        while True:
            step += 1
            # the first step solves into x, later ones into one correction array (no fresh
            # arrays per step: at 1e6 tets a block of samples is 0.1-0.3 GB)
            if step == 1:
                self._solve_into(b, x)
                step_x = x
            else:
                if dx is None:
                    dx = np.empty_like(x)
                self._solve_into(r, dx)
                x += dx
                step_x = dx
            # the part of the new residual that the shift leaves: in exact arithmetic
            # b - A x = delta D dx after the step (A dx = r - delta D dx), so a residual far
            # above it is rounding (about eps |A| |x|), which no further step halves
            sx = step_x.reshape(len(step_x), -1)
            shift_part = np.sqrt(np.einsum("ij,ij,i->j", sx, sx, shift2)).reshape(
                step_x.shape[1:])
            del sx, step_x
            kernels.sparse_combine(self._A, x, r, b, subtract=True)   # r = b - A x
            # relative to |b| (not a backward error against |A| |x|: x carries kernel
            # round-off amplified by 1/delta, which would make such a test lax)
            den = np.where(nb > 0, nb, 1.0)
            cols = np.atleast_1d(colnorm(r) / den)
            res = float(np.max(cols))
            # past rtol, go on towards target while a step at least halves the residual and
            # the residual is not rounding already (PSD_STALL: the step that would only
            # confirm the stall is not taken)
            stalled = bool(np.all((cols <= target) | (
                np.atleast_1d(shift_part / den) < PSD_STALL * cols)))
            if res <= target or step >= self.max_steps or (
                    res <= self.rtol and (res > 0.5 * prev or stalled)):
                break
            prev = res
        self.last_steps, self.last_residual = step, res
        if res > self.rtol:
            raise SolverError(f"refinement did not reach rtol {self.rtol:.1e} in {step} steps "
                              f"(relative residual {res:.2e}): b is not in the range of A, or A "
                              "is too ill-conditioned (weights spanning many orders of "
                              "magnitude)",
                              iterations=step, residual=res)
        return x


# ---------------------------------------------------------------------- iterative solvers
def _check_iterative(name, info, iterations, residual, rtol):
    if info != 0 or not np.isfinite(residual) or residual > max(rtol, 0) * CONVERGENCE_SLACK:
        raise SolverError(f"{name} did not converge: {iterations} iterations, relative "
                          f"residual {residual:.3e} (asked {rtol:.1e})",
                          iterations=iterations, residual=residual)


def cg(A, b, *, rtol: float = CG_RTOL, atol: float = 0.0, M=None, maxiter: int | None = None,
       x0=None) -> np.ndarray:
    r"""Conjugate gradients for SPD ``A`` (matrix or LinearOperator); raises on failure.

    Stops when :math:`|b - A x| \le \max(\mathrm{rtol}\,|b|, \mathrm{atol})` and raises
    :class:`~dec.SolverError` if it did not, or if the true relative residual exceeds
    ``CONVERGENCE_SLACK * rtol``.
    """
    b = np.asarray(b, dtype=np.float64)
    count = [0]

    def cb(_):
        count[0] += 1

    x, info = spla.cg(A, b, x0=x0, rtol=rtol, atol=atol, M=M, maxiter=maxiter, callback=cb)
    nb = np.linalg.norm(b)
    res = float(np.linalg.norm(b - A @ x) / nb) if nb > 0 else 0.0
    _check_iterative("CG", info, count[0], res, rtol if nb > 0 else 1.0)
    return x


def lsqr(A, b, *, atol: float = LSQR_TOL, btol: float = LSQR_TOL, iter_lim: int | None = None):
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

r"""The projection core shared by every Helmholtz-Hodge decomposition (``hodge`` and ``dec``).

It lives in the generic layer (it is linear algebra on cochains and fields, nothing specific
to surfaces), so that decompositions of ``dec`` itself can be built on it as well as those of
:mod:`hodge`; :mod:`hodge.core` re-exports it.

Every decomposition here is the same computation. The discrete fields form
:math:`X = \mathbb{R}^n` with the inner product :math:`\langle a, b\rangle_M = a^T M b`
(``M`` sparse, symmetric positive definite: face areas, tet weights, a Hodge star). A variant
supplies a list of mutually :math:`M`-orthogonal *ranges* (curl-free :math:`\operatorname{Im}
G`, divergence-free :math:`\operatorname{Im} M^{-1} C^T`, normal fields, ...) and a basis of
the *harmonic space*, the common :math:`M`-orthogonal complement of the ranges. The core then
computes, for a field :math:`x`,

.. math::

    P_A x = A\,(A^T M A)^{+} A^T M x \quad\text{for each range } A, \qquad
    h = \sum_i \langle q_i, x\rangle_M\, q_i, \qquad
    r = x - \sum_A P_A x - h,

one solve with the normal-equation matrix :math:`N_A = A^T M A` per range (factored once by a
:mod:`dec.solvers` factory and reused for every field), and one typed :class:`HodgeReport`:
orthogonality of the parts, reconstruction, per-stage timings, solver backends, and a
:class:`HarmonicCertificate`.

The certificate is computed, not asserted. Its generic check counts the directions of the
supplied harmonic space that are :math:`M`-orthogonal to every range: with :math:`Q` an
:math:`M`-orthonormal basis of the supplied space and :math:`R = \sum_A P_A Q`, the found
dimension is the number of eigenvalues :math:`\sigma_i^2` of :math:`R^T M R` with
:math:`\sigma_i \le` :data:`HARMONIC_TOL` (a harmonic field has no component in any range).
That count is compared with the dimension expected from gudhi's Betti numbers; a space of the
wrong dimension, or one holding a gradient, fails. Variants add their own evidence (an
algebraic kernel count, a Rayleigh-spectrum cluster count, principal cosines against a
second discretisation) as further :class:`Check` rows. PASS means every check passed.

A variant is a subclass of :class:`HodgeDecomposer` that builds its discretisation only:
:meth:`~HodgeDecomposer._build_inner_product`, :meth:`~HodgeDecomposer._build_ranges`,
:meth:`~HodgeDecomposer._build_harmonic_space`, :meth:`~HodgeDecomposer._prepare_field` and
:meth:`~HodgeDecomposer._make_result` (see docs/architecture.md).
"""

from __future__ import annotations

import itertools
import math
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp

from dec import kernels
from dec.geometry import TINY, power_of_two_unit
from dec.pages import small_pages

__all__ = [
    "COMPLEMENT_FLOOR",
    "GRAM_RANK_TOL",
    "HARMONIC_TOL",
    "MANY_CHUNK_BYTES",
    "MANY_CHUNK_MAX",
    "ORTHOGONALITY_TOL",
    "BlockPool",
    "Check",
    "HarmonicCertificate",
    "HarmonicSpace",
    "HodgeDecomposer",
    "HodgeDecomposition",
    "HodgeReport",
    "InnerProduct",
    "LazyPotential",
    "OperatorRange",
    "PointwiseRange",
    "ProjectionCore",
    "Range",
]

#: A supplied harmonic direction counts as harmonic when its component in the ranges has
#: relative M-norm at most this. Exact harmonic fields measure 1e-15 to 1e-12 here; a gradient
#: or a co-gradient direction measures O(1).
HARMONIC_TOL = 1e-6
#: A decomposition whose parts are not orthogonal to this (relative to the squared norm of
#: the input) fails.
ORTHOGONALITY_TOL = 1e-8
#: A harmonic direction ``q`` counts as orthogonal to a complement range that is not factored
#: when its relative adjoint residual ``|A^T M q| / | |A^T M| |q| |`` is at most this (round-off:
#: measured 1e-16 to 3e-14 on exact harmonic bases); its component is then below this times
#: ``| |A^T M| |q| | / sqrt(lambda_min(N))``, about 1e-9 at 1e7 faces. Above it the range is
#: factored and the component measured (:meth:`ProjectionCore.range_gram`).
COMPLEMENT_FLOOR = 1e-12
#: Rows per chunk of a Gram matrix of blocks of fields.
ROW_CHUNK = 1 << 16
#: Above this many harmonic fields the certificate probes random combinations first (one
#: solve per range for each probe instead of one per field; a bad direction enters a Gaussian
#: combination with probability 1, and then every field is measured).
PROBE_MIN = 4
#: Number of random combinations probed.
PROBE_COUNT = 4
#: Relative eigenvalue of the Gram matrix under which supplied columns count as dependent.
GRAM_RANK_TOL = 1e-10
#: Bytes of one block of fields in :meth:`HodgeDecomposer.decompose_many` (the default chunk
#: size is this over the bytes of one field): 256 MiB, so 8 fields (the cap) up to 1e6
#: faces, 1 at 1e7. Blocks this large are fresh mappings whose first touch cost 0.1-0.6 s
#: per 120 MB here; the :class:`BlockPool` hands the same blocks out again from chunk to
#: chunk, so only the first chunk pays it.
MANY_CHUNK_BYTES = 1 << 28
#: Bytes of the row block of one ``(n, k)`` array in the fused passes over a block of fields
#: (:func:`_complement_pass`, :func:`stack_columns`): the seven or so arrays of one step
#: stay in the 4 MiB L2 cache here, so each block is read from memory once per pass.
FUSED_BYTES = 1 << 18
#: Most fields per block solve of :meth:`HodgeDecomposer.decompose_many` (at 1e5 faces,
#: blocks of 4 to 32 fields measured the same time per field within the noise of a loaded
#: machine; larger blocks only cost memory).
MANY_CHUNK_MAX = 8


def _json_safe(value):
    """Plain-Python, strict-JSON value: numpy scalars and arrays converted, non-finite floats
    (``inf`` spectral gaps, ``nan``) become ``None``."""
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if hasattr(value, "to_dict"):
        return value.to_dict()
    return value


# ---------------------------------------------------------------------------- inner product
class InnerProduct:
    r""":math:`\langle a, b\rangle_M = a^T M b` for ``M`` given as a positive diagonal (a
    1-D array) or a sparse symmetric positive (semi)definite matrix.

    Parameters
    ----------
    M : (n,) array or (n, n) scipy.sparse matrix
    name : str
        What it is (e.g. ``"face areas (dec.metric.volumes, k=2)"``), shown in the report.
    """

    def __init__(self, M, name: str = "M") -> None:
        if sp.issparse(M):
            if M.shape[0] != M.shape[1]:
                raise ValueError(f"inner product must be square, got shape {M.shape}")
            self.matrix = sp.csr_matrix(M, dtype=np.float64)
            if self.matrix.nnz and not np.isfinite(self.matrix.data).all():
                raise ValueError("inner product has NaN or inf entries")
            d = self.matrix.diagonal()
            off = self.matrix - sp.diags(d)
            self.diagonal = d if off.nnz == 0 or not np.any(off.data) else None
        else:
            d = np.array(M, dtype=np.float64).reshape(-1)
            if not np.isfinite(d).all():
                raise ValueError("inner product weights have NaN or inf")
            self.diagonal = d
            self.matrix = sp.diags(d).tocsr()
        if self.diagonal is not None and (self.diagonal <= 0).any():
            bad = int(np.nonzero(self.diagonal <= 0)[0][0])
            raise ValueError(f"inner product weights must be positive; entry {bad} is "
                             f"{self.diagonal[bad]:.3e}")
        self.name = name
        self.n = self.matrix.shape[0]

    def apply(self, x: np.ndarray) -> np.ndarray:
        """``M x`` for a vector or a block of columns."""
        if self.diagonal is not None:
            return self.diagonal * x if x.ndim == 1 else self.diagonal[:, None] * x
        return self.matrix @ x

    def solve(self, x: np.ndarray) -> np.ndarray:
        """``M^{-1} x`` (diagonal inner products only)."""
        if self.diagonal is None:
            raise NotImplementedError("M^-1 of a non-diagonal inner product is not formed")
        return x / self.diagonal if x.ndim == 1 else x / self.diagonal[:, None]

    def inner(self, a: np.ndarray, b: np.ndarray):
        """``a^T M b`` (a number for vectors, a matrix for blocks of columns; blocks are
        summed over row chunks, so no field-sized temporary is made). ``a`` may also be a
        basis kept as factors (with ``rmatmat(y) = a^T y``, e.g. the harmonic basis of
        :class:`hodge.explicit.Decomposer`)."""
        if hasattr(a, "rmatmat"):
            dense = getattr(a, "dense", None)
            if dense is None or self.diagonal is None or b.ndim == 1:
                return a.rmatmat(self.apply(b))
            a = dense                 # a few dense columns: the chunked product below
        if self.diagonal is None or b.ndim == 1 or len(b) <= ROW_CHUNK:
            return a.T @ self.apply(b)
        out = None
        for lo in range(0, len(b), ROW_CHUNK):
            hi = lo + ROW_CHUNK
            part = a[lo:hi].T @ (self.diagonal[lo:hi, None] * b[lo:hi])
            out = part if out is None else out + part
        return out

    def inner_columns(self, a: np.ndarray, b: np.ndarray):
        """``a_j^T M b_j`` for each column ``j`` of two blocks ``(n, k)`` (a ``(k,)`` array;
        a number for vectors), summed over row chunks without a block-sized temporary."""
        if a.ndim == 1:
            return float(a @ self.apply(b))
        if self.diagonal is None:
            return np.einsum("ij,ij->j", a, self.matrix @ b)
        out = np.zeros(a.shape[1])
        for lo in range(0, len(b), ROW_CHUNK):
            hi = lo + ROW_CHUNK
            out += np.einsum("ij,ij->j", a[lo:hi], self.diagonal[lo:hi, None] * b[lo:hi])
        return out

    def column_grams(self, blocks: Sequence[np.ndarray]) -> np.ndarray:
        """``G[a, b, j] = <blocks[a][:, j], blocks[b][:, j]>_M`` for ``p`` blocks ``(n, k)``
        (an array ``(p, p, k)``): every inner product of the ``j``-th columns, read in one
        pass over row chunks (instead of one pass over two blocks per pair)."""
        p, k = len(blocks), blocks[0].shape[1]
        if self.diagonal is None:
            out = np.empty((p, p, k))
            for a in range(p):
                Mb = self.matrix @ blocks[a]
                for b in range(a, p):
                    out[a, b] = out[b, a] = np.einsum("ij,ij->j", blocks[b], Mb)
            return out
        out = np.zeros((p, p, k))
        n = len(blocks[0])
        for lo in range(0, n, ROW_CHUNK):
            hi = min(lo + ROW_CHUNK, n)
            w = self.diagonal[lo:hi]
            for j in range(k):
                S = np.stack([blk[lo:hi, j] for blk in blocks])        # (p, rows)
                out[:, :, j] += (S * w) @ S.T
        return out

    def norm(self, a: np.ndarray) -> float:
        """``sqrt(a^T M a)`` of a vector."""
        return float(np.sqrt(max(float(a @ self.apply(a)), 0.0)))

    def orthonormalise(self, B: np.ndarray) -> tuple[np.ndarray, int]:
        r"""An :math:`M`-orthonormal basis of the span of the columns of ``B``.

        Returns ``(Q, rank)``: ``rank`` counts the eigenvalues of the Gram matrix
        :math:`B^T M B / \max` above :data:`GRAM_RANK_TOL` (the columns of ``Q``)."""
        if B.shape[1] == 0:
            return B.copy(), 0
        gram = self.inner(B, B)
        gram = 0.5 * (gram + gram.T)
        evals, evecs = np.linalg.eigh(gram)
        top = max(float(evals[-1]), TINY)
        keep = evals > GRAM_RANK_TOL * top
        Q = B @ (evecs[:, keep] / np.sqrt(evals[keep]))
        return Q, int(keep.sum())


# ---------------------------------------------------------------------------- ranges
class Range:
    """A subspace of the fields whose :math:`M`-orthogonal projection is one part."""

    name: str
    potential: str | None = None

    def project(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """``(P x, potential)`` for a vector or a block of columns."""
        raise NotImplementedError

    def gram(self, Q: np.ndarray) -> np.ndarray:
        """:math:`Q^T M P Q` (``d x d``): the squared M-norms of the components of the columns
        of ``Q`` in this range (and their cross terms)."""
        raise NotImplementedError

    backend: str | None = None
    nbytes: int | None = None


class OperatorRange(Range):
    r"""The image of a sparse operator ``A`` (fields = ``A p``): :math:`P x = A p` with
    :math:`N p = A^T M x`, :math:`N = A^T M A` factored once by ``solver(N)``.

    Parameters
    ----------
    name : str
        Key of the part (``"curl_free"``, ``"div_free"``, ...).
    A : sparse (n, p)
    adjoint : sparse (p, n), optional
        :math:`A^T M` when it has a simpler exact form (e.g. ``D = G^T M`` or ``C`` for
        :math:`A = M^{-1} C^T`); default computed.
    normal_matrix : sparse (p, p), optional
        :math:`N = A^T M A` when it is already built (e.g. a cotan Laplacian).
    solver : callable
        ``solver(N)`` returns a factor-once object with ``solve(b)`` (a :mod:`dec.solvers`
        class), created on first use.
    potential : str, optional
        Key of the potential ``p`` in the result (``"f"``, ``"g"``).
    residual_scale : bool or "lazy"
        Pass ``scale = | |A^T M| |x| |`` to ``solve`` (for :class:`dec.solvers.PSDSolver`,
        whose residual check needs the size of the right-hand side before cancellation);
        ``"lazy"``: pass a callable that computes it, for solvers that evaluate it only when
        the check against ``|b|`` fails (:class:`dec.solvers.SingularSPDSolver`).
    complement : bool
        The part of this range is computed without a solve, as the complement
        :math:`x - \sum_B P_B x - H H^T M x` of the other ranges and the certified harmonic
        space (exact when the ranges and the harmonic space fill the field space, which the
        certificate's dimension count checks). Its normal matrix is then factored only when
        its potential is asked for (:class:`LazyPotential`) or when the certificate needs
        it: if every harmonic direction's relative adjoint residual
        :math:`|A^T M q|_2 / |\,|A^T M|\,|q|\,|_2` (zero exactly when :math:`q \perp`
        the range) is at round-off (:data:`COMPLEMENT_FLOOR`) no solve is made, otherwise the
        range is factored and the components measured (a small relative adjoint residual is
        not a small component). At most one range of a core may be a complement.
    """

    def __init__(self, name: str, A, *, solver: Callable, inner: InnerProduct,
                 adjoint=None, normal_matrix=None, potential: str | None = None,
                 residual_scale: bool = False, timings: dict | None = None,
                 timing_key: str | None = None, complement: bool = False) -> None:
        self.name, self.potential = name, potential
        self._A = A
        self.complement = bool(complement)
        self.timing_key = timing_key or f"factor_{name}"
        self._adjoint, self._normal = adjoint, normal_matrix
        self._make_solver, self._inner = solver, inner
        self.residual_scale = residual_scale
        self._timings = timings if timings is not None else {}

    @cached_property
    def A(self) -> sp.csr_matrix:
        """The operator (``A``, ``adjoint`` and ``normal_matrix`` may be given as callables
        that make them: a complement range's ``A`` and ``N`` are then built only if its
        potential is asked for)."""
        return sp.csr_matrix(self._A() if callable(self._A) else self._A)

    @cached_property
    def adjoint(self) -> sp.csr_matrix:
        r""":math:`A^T M` (``p x n``)."""
        if self._adjoint is not None:
            a = self._adjoint
            return sp.csr_matrix(a() if callable(a) else a)
        return sp.csr_matrix(self.A.T @ self._inner.matrix)

    @cached_property
    def normal_matrix(self) -> sp.csr_matrix:
        r""":math:`N = A^T M A`."""
        if self._normal is not None:
            n = self._normal
            return sp.csr_matrix(n() if callable(n) else n)
        return sp.csr_matrix(self.adjoint @ self.A)

    @cached_property
    def _abs_adjoint(self) -> sp.csr_matrix:
        return abs(self.adjoint).tocsr()

    @cached_property
    def abs_adjoint_norm(self) -> float:
        r""":math:`\sqrt{\|\,|A^T M|\,\|_1 \|\,|A^T M|\,\|_\infty}`, an upper bound of the
        2-norm of :math:`|A^T M|`."""
        a = self._abs_adjoint
        if a.nnz == 0:
            return 0.0
        rows = float(np.max(a.sum(axis=1)))
        cols = float(np.max(a.sum(axis=0)))
        return float(np.sqrt(rows * cols))

    @cached_property
    def schur_weights(self) -> np.ndarray:
        r""":math:`\omega = |A^T M|^T (|A^T M|\,\mathbf{1})`: by Cauchy-Schwarz on each row,
        :math:`(\sum_t a_t |s_t|)^2 \le (\sum_t a_t)(\sum_t a_t s_t^2)`, so
        :math:`|\,|A^T M|\,|s|\,|_2^2 \le \sum_t \omega_t s_t^2`: the size of
        :math:`A^T M s` before cancellation bounded by one weighted sum of squares instead
        of a product with :math:`|A^T M|` (within a factor 1.1-1.3 for smooth and random
        fields: only the spread of :math:`|s|` over a row's support is lost). Computed by
        row blocks of the CSR arrays, without a copy of :math:`|A^T M|` (1.1 GB at 1e7
        faces)."""
        a = self.adjoint
        omega = np.zeros(a.shape[1])
        step = 1 << 18
        for lo in range(0, a.shape[0], step):
            hi = min(lo + step, a.shape[0])
            s, e = int(a.indptr[lo]), int(a.indptr[hi])
            if e == s:
                continue
            mag = np.abs(a.data[s:e])
            row = np.repeat(np.arange(hi - lo), np.diff(a.indptr[lo:hi + 1]))
            sums = np.bincount(row, weights=mag, minlength=hi - lo)     # |A^T M| 1
            omega += np.bincount(a.indices[s:e], weights=mag * sums[row],
                                 minlength=a.shape[1])
        return omega

    @cached_property
    def solver(self):
        """The factored normal-equation solver (made on first use, timed as ``timing_key``,
        default ``factor_<name>``)."""
        t = time.perf_counter()
        s = self._make_solver(self.normal_matrix)
        self._timings[self.timing_key] = time.perf_counter() - t
        return s

    @property
    def factored(self) -> bool:
        """Whether the normal matrix has been factored (always, once a part was solved)."""
        return "solver" in self.__dict__

    @property
    def backend(self) -> str | None:
        if self.complement and not self.factored:
            return None
        return getattr(self.solver, "backend", None)

    @property
    def nbytes(self) -> int | None:
        """Memory of the factor when it is free to know (``None`` for CHOLMOD until asked:
        ``range.solver.nbytes`` extracts it; ``None`` for a complement range not factored)."""
        if self.complement and not self.factored:
            return None
        return getattr(self.solver, "nbytes_if_cheap", None)

    def adjoint_residual(self, Q: np.ndarray, *,
                         abs_scale: np.ndarray | None = None) -> np.ndarray:
        r""":math:`|A^T M q|_2 / |\,|A^T M|\,|s|\,|_2` per column ``q`` of ``Q`` (``|s|`` is
        ``abs_scale`` when given, else ``|q|``): the size of the part of ``q`` this range
        sees, relative to its size before cancellation; zero exactly when ``q`` is
        M-orthogonal to the range."""
        Q = np.asarray(Q, dtype=np.float64)
        num = np.linalg.norm(self.adjoint @ Q, axis=0)
        if abs_scale is None:
            abs_scale = np.abs(Q)
        den = np.linalg.norm(self._abs_adjoint @ abs_scale, axis=0)
        return num / np.maximum(den, TINY)

    def _potential(self, x, floor: bool = False):
        b = sparse_times(self.adjoint, x)
        if self.residual_scale == "lazy":      # computed by the solver only if it needs it
            scale = lambda: np.linalg.norm(self._abs_adjoint @ np.abs(x), axis=0)  # noqa: E731
            if floor:
                return b, self.solver.solve(b, scale=scale, floor=True)
            return b, self.solver.solve(b, scale=scale)
        if self.residual_scale:
            scale = np.linalg.norm(self._abs_adjoint @ np.abs(x), axis=0)
            return b, self.solver.solve(b, scale=scale)
        return b, self.solver.solve(b)

    def project(self, x):
        _, p = self._potential(x)
        return self.A @ p, p

    def gram(self, Q):
        r""":math:`Q^T M A N^{+} A^T M Q = b^T p` with :math:`b = A^T M Q`, :math:`N p = b`:
        potential-sized arrays only, no field-sized ones.

        With ``residual_scale="lazy"`` an iterative solver stops at the residual
        ``rtol * max(|b|, s)``, ``s = | |A^T M| |q| |`` (``floor=True``): the columns of a
        harmonic basis have ``b`` at round-off, on which CG would iterate as long as on a real
        right-hand side (half the certificate's time at 1e7 faces). CG from zero
        under-estimates :math:`b^T N^+ b` by :math:`|e|_N^2 \le |r|^2 / \lambda_{min}(N)`:
        for the explicit ``L_V`` at 1e7 faces (``s`` about 1, :math:`\lambda_{min}` about
        :math:`h^2` = 1e-7) below 1e-17, a range component below 3e-9 against the
        tolerance 1e-6; a direction with a real component ``c`` has ``|b|`` of order ``c s``
        and is solved to ``rtol / c`` relative."""
        b, p = self._potential(Q, floor=self.residual_scale == "lazy")
        return b.T @ p


class PointwiseRange(Range):
    """A range whose projection is pointwise and needs no solve (e.g. the normal fields
    :math:`(v\\cdot n) n` of the implicit decomposition): ``project(x) -> P x``."""

    def __init__(self, name: str, project: Callable[[np.ndarray], np.ndarray]) -> None:
        self.name, self._project = name, project

    def project(self, x):
        return self._project(x), None



# ---------------------------------------------------------------------------- certificate
@dataclass(frozen=True)
class Check:
    """One line of a certificate: ``value`` compared with ``expected`` (or a ``threshold``)."""

    name: str
    value: Any
    expected: Any = None
    threshold: float | None = None
    passed: bool = True
    detail: str = ""

    def to_dict(self) -> dict:
        return _json_safe({"name": self.name, "value": self.value, "expected": self.expected,
                           "threshold": self.threshold, "passed": self.passed,
                           "detail": self.detail})


@dataclass(frozen=True)
class HarmonicSpace:
    r"""What a variant hands the core: a basis of its harmonic space and how it was found.

    ``basis`` is ``(n, d)`` (columns; the core :math:`M`-orthonormalises it), ``expected_dim``
    the dimension the topology demands (from gudhi's Betti numbers, ``expected_source`` says
    which), ``method`` how the space was built, ``checks`` the variant's own evidence.
    ``orthonormal=True``: the variant has already M-orthonormalised ``basis`` (and says how
    it checked that in ``checks``); the core then uses it as it is, without a Gram pass over
    the basis and a copy of it (2.4 GB each for 101 fields at 1e6 faces)."""

    basis: np.ndarray
    expected_dim: int
    expected_source: str
    method: str
    checks: tuple[Check, ...] = ()
    orthonormal: bool = False


@dataclass(frozen=True)
class HarmonicCertificate:
    """How the harmonic dimension was checked; ``passed`` only if every check passed."""

    method: str
    expected_dim: int
    expected_source: str
    found_dim: int
    supplied_dim: int
    range_residuals: tuple[float, ...]
    checks: tuple[Check, ...]

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def status(self) -> str:
        return "PASS" if self.passed else "FAIL"

    def failures(self) -> list[str]:
        """One line per failed check."""
        return [f"{c.name}: {c.value} (expected {c.expected}"
                + (f", threshold {c.threshold:g}" if c.threshold is not None else "") + ")"
                + (f"; {c.detail}" if c.detail else "")
                for c in self.checks if not c.passed]

    def to_dict(self) -> dict:
        return _json_safe({
            "status": self.status, "passed": self.passed, "method": self.method,
            "expected_dim": self.expected_dim, "expected_source": self.expected_source,
            "found_dim": self.found_dim, "supplied_dim": self.supplied_dim,
            "range_residuals": list(self.range_residuals), "harmonic_tol": HARMONIC_TOL,
            "checks": [c.to_dict() for c in self.checks]})


# ---------------------------------------------------------------------------- report
@dataclass(eq=False)
class HodgeReport(Mapping):
    r"""The one typed report of every decomposition.

    Read-only mapping access (``report["harmonic_dim"]``) returns the raw values of
    :meth:`to_dict` (``inf`` kept); :meth:`to_dict` is strict JSON (non-finite numbers become
    ``null``) and is what ``--json`` prints. Variant-specific entries live in ``details``
    (e.g. Betti numbers, counts, spectral gap); the keys of ``details`` and of the typed
    fields are one flat namespace, as the command line has always printed it.
    """

    kind: str
    parts: tuple[str, ...]
    inner_product: str
    expected_harmonic_dim: int
    harmonic_dim: int
    orthogonality: dict[str, float]
    reconstruction_residual: float
    kernel_remainder: float
    backend: str | None
    solvers: dict[str, dict]
    timings: dict[str, float]
    certificate: HarmonicCertificate
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def orthogonality_residual(self) -> float:
        """Largest :math:`|\\langle p_i, p_j\\rangle_M| / |x|_M^2` over pairs of parts."""
        return max(self.orthogonality.values(), default=0.0)

    @property
    def orthogonal(self) -> bool:
        """Whether the parts are mutually orthogonal to :data:`ORTHOGONALITY_TOL`."""
        return self.orthogonality_residual <= ORTHOGONALITY_TOL

    @property
    def passed(self) -> bool:
        """PASS only if the harmonic certificate passed, the parts are orthogonal and (when a
        part is a complement) the solved ranges see none of the complement part
        (``complement_residual`` at most :data:`ORTHOGONALITY_TOL`)."""
        comp = self.details.get("complement_residual", 0.0)
        return self.certificate.passed and self.orthogonal and comp <= ORTHOGONALITY_TOL

    def _raw(self) -> dict:
        out = dict(self.details)
        out.update({
            "kind": self.kind, "parts": list(self.parts), "inner_product": self.inner_product,
            "expected_harmonic_dim": self.expected_harmonic_dim,
            "harmonic_dim": self.harmonic_dim,
            "harmonic_status": self.certificate.status,
            "status": "PASS" if self.passed else "FAIL",
            "orthogonality_tol": ORTHOGONALITY_TOL,
            "orthogonality_residual": self.orthogonality_residual,
            "orthogonality": dict(self.orthogonality),
            "reconstruction_residual": self.reconstruction_residual,
            "kernel_remainder": self.kernel_remainder,
            "backend": self.backend, "solvers": self.solvers,
            "timings": dict(self.timings), "certificate": self.certificate,
        })
        return out

    def to_dict(self) -> dict:
        """Strict-JSON dict of every entry (the ``--json`` output)."""
        return _json_safe(self._raw())

    def __getitem__(self, key: str):
        raw = self._raw()
        if key == "certificate":
            return self.certificate.to_dict()
        return raw[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._raw())

    def __len__(self) -> int:
        return len(self._raw())


class LazyPotential:
    """The potential of a complement range's part, solved when first asked for:
    ``transform(unit * p)`` with ``N p = b``, ``b = A^T M y`` (``y`` the part in the units of
    the solve; ``unit`` the field's power-of-two unit; ``transform`` maps the potential to
    the result's layout and units, set by the variant's ``_make_result``).

    ``rhs`` is ``b`` itself, or a callable returning ``(b, scale)`` made on first access
    (the core's: :math:`A^T M (x - H c)` from the decomposer's private copy of the field,
    equal to :math:`A^T M y` because the other ranges are M-orthogonal to this one, so that
    editing a returned part in place does not change the potential and nothing is computed
    for a potential never read); ``scale`` is the size of ``b`` before cancellation for the
    solver's residual check."""

    __slots__ = ("range", "rhs", "scale", "transform", "unit")

    def __init__(self, rng: OperatorRange, rhs, unit: float,
                 transform: Callable | None = None, scale: float | None = None) -> None:
        self.range, self.rhs, self.unit, self.transform = rng, rhs, float(unit), transform
        self.scale = scale

    def then(self, transform: Callable) -> LazyPotential:
        """The same potential followed by ``transform``."""
        first = self.transform
        return LazyPotential(self.range, self.rhs, self.unit,
                              transform if first is None else
                              (lambda p: transform(first(p))), scale=self.scale)

    def resolve(self) -> np.ndarray:
        if callable(self.rhs):
            b, scale = self.rhs()
        else:
            b, scale = self.rhs, self.scale
        b = np.ascontiguousarray(b)
        solver = self.range.solver
        p = solver.solve(b) if scale is None else solver.solve(b, scale=scale)
        if self.unit != 1.0:
            p = p * self.unit
        return p if self.transform is None else self.transform(p)


class HodgeDecomposition:
    """Result of every decomposition: the parts (``parts[name]``, also as attributes), the
    potentials (``potentials[name]``, also as attributes), the remainder ``r`` (the part of
    ``x`` the ranges and the harmonic space do not explain; zero to round-off when the
    decomposition is exact) and the :class:`HodgeReport`.

    The potential of a part computed as a complement (e.g. ``g`` of the explicit
    decomposition with ``div_free="complement"``) is solved on first access of
    ``result.g`` or ``result.potentials`` (one solve; the first access on a decomposer
    factors its normal matrix) and kept; pickling a result resolves it first."""

    def __init__(self, parts: dict, potentials: dict, remainder: np.ndarray,
                 report: HodgeReport) -> None:
        self.parts = dict(parts)
        self._potentials = dict(potentials)
        self.remainder = remainder
        self.report = report

    def _potential(self, name: str) -> np.ndarray:
        p = self._potentials[name]
        if isinstance(p, LazyPotential):
            p = self._potentials[name] = p.resolve()
        return p

    @property
    def potentials(self) -> dict:
        """Every potential by name (lazy ones solved now)."""
        return {name: self._potential(name) for name in self._potentials}

    @property
    def lazy_potentials(self) -> list[str]:
        """Names of the potentials not solved yet."""
        return [k for k, p in self._potentials.items() if isinstance(p, LazyPotential)]

    def __getstate__(self):
        self.potentials  # noqa: B018 - a pickled result is complete, without its decomposer
        return self.__dict__

    def __setstate__(self, state):
        self.__dict__.update(state)

    def __getattr__(self, name: str):
        d = self.__dict__
        if name in d.get("parts", {}):
            return d["parts"][name]
        if name in d.get("_potentials", {}):
            return self._potential(name)
        raise AttributeError(f"{type(self).__name__} has no part or potential {name!r}; "
                             f"parts: {list(d.get('parts', {}))}, potentials: "
                             f"{list(d.get('_potentials', {}))}")

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(parts={list(self.parts)}, "
                f"potentials={list(self._potentials)}, "
                f"harmonic {self.report.certificate.status})")


# ---------------------------------------------------------------------------- the core
class ProjectionCore:
    """Projections onto a list of mutually M-orthogonal ranges and a harmonic space."""

    def __init__(self, inner: InnerProduct, ranges: Sequence[Range]) -> None:
        names = [r.name for r in ranges]
        if len(set(names)) != len(names):
            raise ValueError(f"range names must be distinct, got {names}")
        self.inner = inner
        self.ranges = list(ranges)
        comp = [r for r in self.ranges if getattr(r, "complement", False)]
        if len(comp) > 1:
            raise ValueError(f"at most one complement range, got {[r.name for r in comp]}")
        #: The range whose part is the complement of the others (or None).
        self.complement_range = comp[0] if comp else None

    def _norm_weights(self, solved: Sequence[OperatorRange]) -> np.ndarray:
        """``(n, 1 + len(solved))``: the diagonal of M and each range's
        :attr:`~OperatorRange.schur_weights` (made once): ``weights.T @ x**2`` gives
        :math:`|x|_M^2` and the complement residual's scales."""
        key = tuple(r.name for r in solved)
        cache = self.__dict__.setdefault("_norm_weight_cache", {})
        if key not in cache:
            cols = [self.inner.diagonal] + [r.schur_weights for r in solved]
            W = np.empty((self.inner.n, len(cols)))
            for i, col in enumerate(cols):
                W[:, i] = col
            cache[key] = W
        return cache[key]

    def _weighted_basis(self, Hd: np.ndarray) -> np.ndarray:
        """``M H`` of a dense harmonic basis (made once; ``(M H)^T y = H^T M y``)."""
        cache = self.__dict__.get("_weighted_basis_cache")
        if cache is None or cache[0] is not Hd:
            cache = self.__dict__["_weighted_basis_cache"] = (Hd, self.inner.apply(Hd))
        return cache[1]

    def _adjoint_basis(self, r: OperatorRange, Hd: np.ndarray) -> np.ndarray:
        """``A^T M H`` of a range and a dense harmonic basis (made once, potential-sized)."""
        cache = self.__dict__.setdefault("_adjoint_basis_cache", {})
        hit = cache.get(r.name)
        if hit is None or hit[0] is not Hd:
            hit = cache[r.name] = (Hd, np.asarray(r.adjoint @ Hd))
        return hit[1]

    def project_ranges(self, x: np.ndarray) -> tuple[dict, dict]:
        """``({name: P x}, {potential name: potential})`` (vector or columns) of the ranges
        that are solved (a complement range's part is made by :class:`HodgeDecomposer`)."""
        parts, pots = {}, {}
        for r in self.ranges:
            if r is self.complement_range:
                continue
            p, pot = r.project(x)
            parts[r.name] = p
            if r.potential is not None:
                pots[r.potential] = pot
        return parts, pots

    def complement(self, x: np.ndarray) -> np.ndarray:
        """:math:`x - \\sum_A P_A x`: the projection onto the harmonic space when the ranges
        and the harmonic space fill the whole field space."""
        if self.complement_range is not None:
            raise ValueError("complement() needs every range solved; this core computes "
                             f"{self.complement_range.name!r} as a complement")
        parts, _ = self.project_ranges(x)
        return x - sum(parts.values())

    def range_gram(self, Q: np.ndarray) -> np.ndarray:
        r""":math:`K = \sum_A Q^T M P_A Q`: for M-orthonormal ``Q``, the eigenvalues of ``K``
        are the squared range components of the principal directions of ``span Q`` (the
        ranges being mutually orthogonal, :math:`\sum_A |P_A q|^2 = |\sum_A P_A q|^2`)."""
        K = np.zeros((Q.shape[1], Q.shape[1]))
        for r in self.ranges:
            if isinstance(r, PointwiseRange):
                K += self.inner.inner(Q, r.project(Q)[0])
            elif r is self.complement_range and not r.factored:
                # no factor yet: if A^T M q is at round-off for every column (relative to its
                # size before cancellation), the component is below COMPLEMENT_FLOOR times
                # that size over sqrt(lambda_min(N)) and no solve is needed; otherwise the
                # range is factored now and the component measured exactly (a small relative
                # adjoint residual is NOT a small component: for a smooth field of the range
                # it is smaller by the mesh size h)
                Qd = np.asarray(Q)
                R = np.asarray(r.adjoint @ Qd)
                den = np.linalg.norm(r._abs_adjoint @ np.abs(Qd), axis=0)
                rel = np.linalg.norm(R, axis=0) / np.maximum(den, TINY)
                if rel.size and float(rel.max()) > COMPLEMENT_FLOOR:
                    K += r.gram(Q)
                else:
                    K += (R.T @ R) / max(float(den.max(initial=0.0)), TINY) ** 2
            else:
                K += r.gram(Q)
        return 0.5 * (K + K.T)

    def _range_components(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Range components ``sigma`` of the principal directions ``U`` of ``span Q``.

        Above :data:`PROBE_MIN` columns, :data:`PROBE_COUNT` random unit combinations are
        probed first: if every probe's range component is below
        :data:`HARMONIC_TOL` / (4 sqrt d), no direction is above the tolerance (up to a
        probability of about 2e-3 for a direction just at it, none for one well above), and
        every direction is reported at sqrt(d) times the probes' largest value (a bound for a
        typical direction); otherwise every column is measured."""
        d = Q.shape[1]
        if d > PROBE_MIN:
            # unit combinations: a direction with range component s enters one with a
            # coefficient of typical size 1/sqrt(d); the probes must stay below
            # HARMONIC_TOL / (4 sqrt(d)), so that a direction at the tolerance is missed only if
            # its coefficient is below a quarter of typical in all PROBE_COUNT probes
            G = np.random.default_rng(0).standard_normal((d, PROBE_COUNT))
            G /= np.linalg.norm(G, axis=0)
            Kp = self.range_gram(Q @ G)
            probe = np.sqrt(np.clip(np.diag(Kp), 0.0, None))
            if probe.max() <= HARMONIC_TOL / (4.0 * np.sqrt(d)):
                return np.full(d, float(probe.max() * np.sqrt(d))), np.eye(d)
        sig2, U = np.linalg.eigh(self.range_gram(np.asarray(Q)))
        return np.sqrt(np.clip(sig2, 0.0, None)), U

    def certify(self, space: HarmonicSpace) -> tuple[np.ndarray, HarmonicCertificate]:
        """M-orthonormal basis of the harmonic directions of ``space`` and its certificate."""
        # an orthonormal basis is used as given (it may be kept as factors: ``B @ c``,
        # ``B.shape``, ``inner(B, x)``; materialised only on the slow path below)
        B = space.basis if space.orthonormal else np.asarray(space.basis, dtype=np.float64)
        if B.ndim != 2 or B.shape[0] != self.inner.n:
            raise ValueError(f"harmonic basis must have shape ({self.inner.n}, d), got "
                             f"{B.shape}")
        supplied = int(B.shape[1])
        if space.orthonormal:
            Q, rank = B, supplied
        else:
            Q, rank = self.inner.orthonormalise(B)
        del B
        if rank:
            sig, U = self._range_components(Q)
            good = sig <= HARMONIC_TOL
            H = Q if good.all() else Q @ U[:, good]
            residuals = tuple(float(s) for s in sig)
        else:
            H, residuals = Q, ()
        found = int(H.shape[1])
        comp = self.complement_range
        how = "" if comp is None or comp.factored else \
            f"; in {comp.name} (not factored): relative adjoint residual |A^T M q|"
        checks = (
            Check("harmonic directions found",
                  found, space.expected_dim, passed=found == space.expected_dim,
                  detail=f"{supplied} supplied, {rank} independent, "
                         f"largest range component "
                         f"{max(residuals, default=0.0):.1e} (tol {HARMONIC_TOL:g}){how}"),
        ) + tuple(space.checks)
        cert = HarmonicCertificate(method=space.method, expected_dim=space.expected_dim,
                                   expected_source=space.expected_source, found_dim=found,
                                   supplied_dim=supplied, range_residuals=residuals,
                                   checks=checks)
        return H, cert


def _iteration_info(solver) -> dict:
    """Iterations, final relative residual and tolerance of an iterative backend's last solve
    (:class:`dec.amg.AMGFactor` behind a pinned solver); ``{}`` for direct factors."""
    f = getattr(solver, "factor", None)
    if f is None or not getattr(f, "iterative", False):
        return {}
    return {"iterations": int(f.last_iterations), "residual": float(f.last_residual),
            "rtol": float(f.rtol)}


# ---------------------------------------------------------------------------- base variant
class HodgeDecomposer:
    """Base class of every decomposition: builds the core from the variant's discretisation
    and runs :meth:`decompose`.

    Subclasses implement

    * ``_build_inner_product() -> InnerProduct``
    * ``_build_ranges() -> list[Range]`` (mutually M-orthogonal)
    * ``_build_harmonic_space() -> HarmonicSpace``
    * ``_prepare_field(v) -> (x, info)``: validate and flatten (``info`` goes to the report)
    * ``_make_result(parts, potentials, remainder, report, x)``

    (``harmonic_residual``, the part of ``h`` off the certified space, is reported by the
    core for ``harmonic_from = "remainder"``.)

    and may override ``_report_details(x, parts, harmonic) -> dict`` and
    ``kind``/``harmonic_from`` (``"projection"``: ``h`` is the projection onto the certified
    space, the remainder reported; ``"remainder"``: ``h = x - sum of range parts``, exact by
    construction, its distance from the certified space reported as ``kernel_remainder``).
    """

    kind = "hodge"
    harmonic_from = "projection"
    #: For ``harmonic_from = "projection"``: the part that takes the remainder (None: it is
    #: returned separately as ``remainder``; its size is ``kernel_remainder`` either way).
    remainder_part: str | None = None

    def __init__(self) -> None:
        self.timings: dict[str, float] = getattr(self, "timings", {})

    # -- timing
    @contextmanager
    def _timed(self, stage: str):
        """Time a stage (the last run of it: ``solve`` is per field, not cumulative)."""
        t = time.perf_counter()
        try:
            yield
        finally:
            self.timings[stage] = time.perf_counter() - t

    # -- the core, built once
    @cached_property
    def inner_product(self) -> InnerProduct:
        """The :class:`InnerProduct` of the decomposition."""
        return self._build_inner_product()

    @cached_property
    def core(self) -> ProjectionCore:
        """The :class:`ProjectionCore` of this discretisation."""
        return ProjectionCore(self.inner_product, self._build_ranges())

    @cached_property
    def _certified(self) -> tuple[np.ndarray, HarmonicCertificate]:
        with small_pages():
            space = self._build_harmonic_space()
            with self._timed("certificate"):
                return self.core.certify(space)

    @property
    def certificate(self) -> HarmonicCertificate:
        """The :class:`HarmonicCertificate` of the harmonic space (computed once)."""
        return self._certified[1]

    def range_solver(self, name: str):
        """The factored solver of the range ``name`` (made on first use)."""
        for r in self.core.ranges:
            if r.name == name and isinstance(r, OperatorRange):
                with small_pages():
                    return r.solver
        raise KeyError(f"no operator range {name!r}; ranges: "
                       f"{[r.name for r in self.core.ranges]}")

    @cached_property
    def block_pool(self) -> BlockPool:
        """The :class:`BlockPool` of :meth:`decompose_many` (``block_pool.clear()`` returns
        the memory of the blocks it keeps once no result uses them)."""
        return BlockPool()

    def _harmonic_matrix(self) -> np.ndarray:
        """``(n, d)`` M-orthonormal certified harmonic basis."""
        return self._certified[0]

    # -- hooks
    def _build_inner_product(self) -> InnerProduct:  # pragma: no cover - abstract
        raise NotImplementedError

    def _build_ranges(self) -> list[Range]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _build_harmonic_space(self) -> HarmonicSpace:  # pragma: no cover - abstract
        raise NotImplementedError

    def _prepare_field(self, v) -> tuple[np.ndarray, dict]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _make_result(self, parts, potentials, remainder, report, x):  # pragma: no cover
        raise NotImplementedError

    def _report_details(self, x, parts, harmonic) -> dict:
        return {}

    # -- the decomposition
    def decompose(self, v):
        """Decompose one field; returns the variant's :class:`HodgeDecomposition`."""
        with small_pages():
            try:
                X, infos, tops = self._prepare_block([v])
            except _FieldError as exc:
                raise exc.error from None
            return self._decompose_block(X, infos, tops=tops)[0]

    def decompose_many(self, fields, *, chunk_size: int | None = None):
        r"""Decompose many fields on this discretisation with multi-right-hand-side solves.

        ``fields`` is a stack (an array whose first axis indexes the fields, e.g.
        ``(n_fields, m, 3)`` face fields for :class:`hodge.Decomposer`; a list or tuple of
        fields is a stack too), or any other iterable of fields (an iterator, a generator,
        ``np.load(..., mmap_mode="r")`` frames read lazily). A stack returns a ``list`` of the
        results; any other iterable returns a *generator* that yields them one by one, in
        order, reading ``chunk_size`` fields ahead (so a long run keeps only one chunk in
        memory). Each result is the one :meth:`decompose` gives for that field, to
        round-off: the fields of a chunk are the columns of one block :math:`X` and every
        range solves :math:`N P = A^T M X` once for all of them (one pass over each factor
        instead of one per field), then the checks are computed column by column.

        Per-field reports are those of :meth:`decompose`, except that solver statistics of
        the block solve (e.g. ``poisson_incompatibility``, ``refinement_steps``) are those of
        the chunk, ``timings["solve"]`` is the chunk's solve time divided by its number of
        fields, and ``details["batch_size"]`` is that number.

        ``chunk_size`` (default :meth:`many_chunk_size`: about :data:`MANY_CHUNK_BYTES` per
        block of fields, where block solves paid here) bounds the memory: a chunk holds
        about ``(number of ranges + 5)`` blocks of ``chunk_size`` fields, besides the
        results. Keep in mind that each
        result holds its parts (a returned list of ``n`` results holds ``n`` of them); for
        long runs pass an iterator (``iter(stack)``) and keep what you need of each result.
        The core hands each result the columns of one block per part (views, strided for
        chunks of more than one field; the explicit decomposer's ``(m, 3)`` parts are strided
        views of them too): keeping a result's array keeps that block, i.e. the same part of
        the chunk's other fields, alive; ``np.ascontiguousarray`` it if that matters.

        Raises ``ValueError`` (naming the field) for a field the variant refuses, and for a
        single field passed where a stack is expected.
        """
        if isinstance(fields, (np.ndarray, list, tuple)):
            return list(self._iter_many(fields, chunk_size))
        return self._iter_many(fields, chunk_size)

    def many_chunk_size(self, chunk_size: int | None = None) -> int:
        """Fields per block solve of :meth:`decompose_many`: ``chunk_size`` if given (a
        positive integer), else :data:`MANY_CHUNK_BYTES` over the bytes of one field, between
        1 and :data:`MANY_CHUNK_MAX`."""
        if chunk_size is not None:
            if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) \
                    or chunk_size < 1:
                raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
            return int(chunk_size)
        per_field = 8 * max(self.inner_product.n, 1)
        return int(min(MANY_CHUNK_MAX, max(1, MANY_CHUNK_BYTES // per_field)))

    def _iter_many(self, fields, chunk_size):
        chunk = self.many_chunk_size(chunk_size)
        if self._pipelined(chunk):
            yield from self._iter_pipelined(fields, chunk)
            return
        for first, buf in _chunks(fields, chunk):
            yield from self._many_block(fields, buf, first)

    def _pipelined(self, chunk: int) -> bool:
        """Whether :meth:`decompose_many` overlaps each block's solve with the previous
        block's checks (:meth:`_iter_pipelined`): blocks of several fields through the
        compiled complement pass, and a second core."""
        core = self.core
        fast = _fast_pass(core)
        return fast and (os.cpu_count() or 1) > 1 and \
            _compiled_pass(core, self._harmonic_matrix(), chunk)

    def _iter_pipelined(self, fields, chunk: int):
        """:meth:`_iter_many` in two stages on two threads: this thread prepares and solves
        block ``i + 1`` (CHOLMOD holds the interpreter lock, the compiled passes do not)
        while a second thread makes the parts, checks and results of block ``i`` with the
        one-thread compiled passes. The results, their order and the errors are those of
        the one-thread path (a refused field is reported after the results before it)."""
        from concurrent.futures import ThreadPoolExecutor

        pool = self.block_pool

        def finish(stage):
            with small_pages():
                return self._block_finish(stage, batch=True, alloc=pool.take, serial=True)

        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="hodge-block") as ex:
            pending = None
            chunks = _chunks(fields, chunk)
            while True:
                try:
                    first, buf = next(chunks, (None, None))
                    if buf is None:
                        break
                    stage = self._many_stage(fields, buf, first)
                except Exception:                 # a refused field, a failing read or solve
                    if pending is not None:       # the results before the refused field
                        yield from pending.result()
                        pending = None
                    raise
                nxt = ex.submit(finish, stage)
                if pending is not None:
                    yield from pending.result()
                pending = nxt
            if pending is not None:
                yield from pending.result()

    def _many_stage(self, fields, buf: list, first: int) -> _BlockStage:
        """Prepare and solve the block of the fields ``buf`` (``first``: the index of the
        first one)."""
        with small_pages():
            try:
                X, infos, tops = self._prepare_block(buf, self.block_pool.take)
            except _FieldError as exc:
                i = first + exc.index
                if i == 0:
                    self._refuse_single_field(fields)
                raise ValueError(f"field {i} of the stack: {exc.error}") from exc.error
            del buf[:]
            return self._block_solve(X, infos, tops)

    def _many_block(self, fields, buf: list, first: int) -> list:
        """The results of the fields ``buf`` (``first``: the index of the first one)."""
        stage = self._many_stage(fields, buf, first)
        with small_pages():
            return self._block_finish(stage, batch=True, alloc=self.block_pool.take)

    def _prepare_block(self, fields: Sequence,
                       alloc: Callable = np.empty) -> tuple[np.ndarray, list[dict], Any]:
        """The prepared fields as the columns of one ``(n, k)`` C-order block (what sparse
        products and a factor's block solve read), their report entries, and each field's
        largest absolute entry (or None: the core measures it). A field the variant refuses
        raises :class:`_FieldError` with its index in ``fields``.

        This default prepares each field with ``_prepare_field`` and interleaves them in
        row blocks that stay in cache (a column written into a C-order block of ``k``
        columns touches every cache line of it: ``k`` passes instead of one); variants may
        override it to prepare the whole block in one pass (:class:`hodge.Decomposer`)."""
        xs, infos = [], []
        for i, v in enumerate(fields):
            try:
                x, info = self._prepare_field(v)
            except ValueError as exc:
                raise _FieldError(i, exc) from exc
            xs.append(x)
            infos.append(info)
        return stack_columns(xs, alloc), infos, None

    def _refuse_single_field(self, fields) -> None:
        """Raise a clear error when ``fields`` is one field rather than a stack of them."""
        import warnings

        if not isinstance(fields, np.ndarray):
            return
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self._prepare_field(fields)
        except (ValueError, TypeError):
            return
        raise ValueError(f"decompose_many takes a stack of fields (first axis: the fields); "
                         f"got one field of shape {fields.shape}: use decompose(v), or pass "
                         "v[None] for a stack of one")

    def _decompose_block(self, X: np.ndarray, infos: list[dict], *, batch: bool = False,
                         tops=None, alloc: Callable = np.empty) -> list:
        """The decompositions of the prepared fields, the columns of the ``(n, k)`` block
        ``X``: :meth:`_block_solve` then :meth:`_block_finish`."""
        return self._block_finish(self._block_solve(X, infos, tops), batch=batch,
                                  alloc=alloc)

    def _block_solve(self, X: np.ndarray, infos: list[dict], tops=None) -> _BlockStage:
        r"""The decompositions of the prepared fields, the columns of the ``(n, k)`` block
        ``X`` (C order; ``tops``: each field's largest absolute entry, or None); one result
        per field, in order.

        Per field ``x`` (vectorised over the block): range parts and potentials, harmonic
        coefficients :math:`c = H^T M x`, :math:`h` (projection :math:`H c`, or remainder
        :math:`x - \sum_A P_A x`), remainder :math:`x - \sum_A P_A x - H c`, pairwise
        orthogonality :math:`|\langle p_a, p_b\rangle_M| / |x|_M^2`, and for
        ``harmonic_from = "remainder"`` the part of ``h`` off the certified space.

        Everything stays in the ``(n, k)`` layout of the solves (what a sparse product and a
        factor's block solve read and write), and each result's arrays are columns of the
        chunk's blocks (views, strided for ``k > 1``): at 1e6 faces a transposing copy of a
        block of 5 fields cost about 0.1 s, as much as a sparse product. With a complement
        range and a diagonal inner product the complement part and every check are made in
        one pass over row blocks that stay in cache (:func:`_complement_pass`)."""
        core = self.core
        H = self._harmonic_matrix()          # factors, basis and certificate, made once
        n, k = X.shape
        xs = [X[:, j] for j in range(k)]
        # each field in units of a power of two near its largest entry (an exact scaling,
        # undone on the outputs): squared norms and Gram sums neither overflow (a field of
        # 1e160 gave NaN residuals) nor underflow (one of 1e-300 gave vacuous zeros)
        if tops is None:
            tops = np.maximum(X.max(axis=0), -X.min(axis=0)) if n else np.zeros(k)
        top = np.asarray(tops, dtype=np.float64)
        unit = np.ones(k)
        big = (top > 0) & ((top > 2.0 ** 64) | (top < 2.0 ** -64))
        if big.any():
            # 2^(e-1) <= top < 2^e: always finite, even for top near the float64 maximum
            unit[big] = power_of_two_unit(top[big])
            X = X / unit
        comp = core.complement_range
        fast = _fast_pass(core)
        compiled = fast and _compiled_pass(core, H, k)
        with self._timed("solve"):
            if compiled:           # the solved part A p is made in the compiled pass
                (r,) = [r for r in core.ranges if r is not comp]
                parts, pots = {}, {r.potential: r._potential(X)[1]}
            else:
                parts, pots = core.project_ranges(X)
        self.timings["solve"] /= k
        # this block's solver statistics and timings, taken now: the pipelined
        # decompose_many makes its results on another thread while the next block solves
        solved = [r for r in core.ranges if not isinstance(r, PointwiseRange)
                  and (r is not comp or r.factored)]
        solvers = {r.name: {"backend": r.backend, "nbytes": r.nbytes,
                            **_iteration_info(getattr(r, "solver", None))} for r in solved}
        return _BlockStage(X, xs, infos, unit, parts, pots, H, fast, compiled,
                           dict(self.timings), solved, solvers, self._solve_details())

    def _solve_details(self) -> dict:
        """Report entries of the solver state right after a block's solves (e.g. the
        explicit decomposition's ``poisson_incompatibility``); they override those of
        ``_report_details``, which may run later, on another thread."""
        return {}

    def _block_finish(self, st: _BlockStage, *, batch: bool = False,
                      alloc: Callable = np.empty, serial: bool = False) -> list:
        """The parts, checks and results of a block whose ranges are solved
        (:meth:`_block_solve`); ``serial``: compiled passes on one thread (the pipelined
        :meth:`decompose_many` runs this on a second thread while the next block solves)."""
        core = self.core
        ip = core.inner
        X, parts, pots, H, fast, compiled = st.X, st.parts, st.pots, st.H, st.fast, st.compiled
        k = X.shape[1]
        d = H.shape[1]
        comp = core.complement_range
        t = time.perf_counter()
        if not d:
            coeffs = np.zeros((0, k))
        elif fast and _dense_basis(H) is not None and (compiled or _keep_weighted(H)):
            coeffs = core._weighted_basis(_dense_basis(H)).T @ X     # one product: H^T M x
        else:
            coeffs = ip.inner(H, X)
        if fast:
            fused = _complement_pass(core, X, parts, pots, H, coeffs, alloc, compiled, serial)
            pots[comp.potential] = None
            den = np.where(fused.nx > 0, fused.nx, 1.0)
            off_norm = np.sqrt(np.einsum("ij,ij->j", fused.cy, fused.cy))
            chk = _BlockChecks(fused.parts, pots, None, None, list(fused.parts), fused.ortho,
                               den, off_norm, fused.recon, off_norm / den,
                               fused.complement_res, fused.comp_rhs, None)
        else:
            chk = self._block_checks(X, parts, pots, H, coeffs)
        # note: with the remainder absorbed (``remainder_part``) the parts sum to x by
        # construction and reconstruction_residual is round-off only; the checks that can
        # fail are then the orthogonality (the absorbed remainder against the other parts)
        # and kernel_remainder (its size)
        return self._block_results(st, chk, coeffs, time.perf_counter() - t, batch)

    def _block_checks(self, X, parts, pots, H, coeffs):
        """The complement part (if any), the harmonic part and every check of a block,
        block-wide passes (the general path: any inner product, any ``harmonic_from``)."""
        core = self.core
        ip = core.inner
        k = X.shape[1]
        d = H.shape[1]
        h_proj = H @ coeffs if d else np.zeros_like(X)
        # x - sum of the range parts, accumulated in place (every new block of a large chunk
        # is fresh memory, whose first touch costs more than the arithmetic)
        rest = X.copy()
        for p in parts.values():
            rest -= p
        comp = core.complement_range
        if comp is not None:
            # the complement range's part: x - other parts - H c (exact when the certified
            # space is the whole harmonic space: its dimension is checked); h = H c
            rest -= h_proj
            h, remainder = h_proj, None
            parts[comp.name] = rest
            pots[comp.potential] = None
        elif self.harmonic_from == "remainder":
            h = rest
            remainder = rest - h_proj
        else:
            h = h_proj
            remainder = rest
            remainder -= h_proj
        del rest
        parts["harmonic"] = h
        absorb = self.remainder_part if self.harmonic_from == "projection" and comp is None \
            else None
        if absorb is not None:
            # the remainder (in the complement of the ranges, M-orthogonal to the certified
            # space) joins the part ``absorb``: the parts then sum to x, and the remainder's
            # size stays reported as kernel_remainder
            parts[absorb] = parts[absorb] + remainder
        names = list(parts)
        # every M-inner product of x and the parts per field, in one pass over the blocks
        gram = ip.column_grams([X] + [parts[a] for a in names])
        nx = np.sqrt(np.clip(gram[0, 0], 0.0, None))
        den = np.where(nx > 0, nx, 1.0)
        ortho = {f"{a}.{b}": np.abs(gram[1 + i, 1 + i + 1 + jb]) / den ** 2
                 for i, a in enumerate(names) for jb, b in enumerate(names[i + 1:])}
        off_norm = complement_res = None
        if comp is not None:
            # what of the complement part is off its range: its harmonic content |H^T M y|
            # (kernel_remainder, harmonic_residual) and what the solved ranges still see of
            # it, |A^T M y| relative to |A^T M| |x| (complement_residual)
            y = parts[comp.name]
            cy = ip.inner(H, y) if d else np.zeros((0, k))
            off_norm = np.sqrt(np.einsum("ij,ij->j", cy, cy))
            complement_res = np.zeros(k)
            scratch = np.abs(X)                   # |x|, then the reconstruction gap below
            for r in core.ranges:
                if isinstance(r, OperatorRange) and r is not comp:
                    complement_res = np.maximum(complement_res,
                                                r.adjoint_residual(y, abs_scale=scratch))
        elif self.harmonic_from == "remainder":
            # the part of the remainder h off the certified space: h - H H^T M h
            if d:
                off = H @ ip.inner(H, h)
                np.subtract(h, off, out=off)
            else:
                off = h
            off_norm = np.sqrt(np.clip(ip.inner_columns(off, off), 0.0, None))
            del off
        # |x - sum of the parts| / |x|, the sum including the harmonic projection H c (for
        # "remainder" variants: with h replaced by H c, so the sum is not exact by design)
        if comp is not None or absorb is not None:
            gap = np.empty_like(X) if comp is None else scratch   # scratch: |x| is used up
            np.copyto(gap, X)
            for p in parts.values():
                gap -= p
        else:
            gap = remainder
        recon = _column_norms(gap) / np.maximum(_column_norms(X), TINY)
        del gap
        if comp is not None:
            kernel = off_norm / den
        else:
            kernel = np.sqrt(np.clip(ip.inner_columns(remainder, remainder), 0.0, None)) / den
        comp_rhs = comp_scale = None
        if comp is not None:
            # right-hand side of the lazy potential, made now from the block (one product
            # for the chunk), and a bound on its size before cancellation that costs nothing:
            # | |A^T M| |y| |_2 <= sqrt(|.|_1 |.|_inf) |y|_2 and |y|_2 <= |y|_M / sqrt(min M)
            y = parts[comp.name]
            comp_rhs = comp.adjoint @ y
            iy = 1 + names.index(comp.name)
            if ip.diagonal is not None and ip.n:
                comp_scale = comp.abs_adjoint_norm * np.sqrt(
                    np.clip(gram[iy, iy], 0.0, None) / float(ip.diagonal.min()))
            else:
                comp_scale = np.linalg.norm(comp._abs_adjoint @ np.abs(y), axis=0)
            del y
        return _BlockChecks(parts, pots, remainder, absorb, names, ortho, den, off_norm,
                            recon, kernel, complement_res, comp_rhs, comp_scale)

    def _block_results(self, st: _BlockStage, chk: _BlockChecks, coeffs: np.ndarray,
                       checks_time: float, batch: bool) -> list:
        """One result per column of the block (views of its columns, in the field's units)."""
        X, xs, infos, unit, solved, solvers = (st.X, st.xs, st.infos, st.unit, st.solved,
                                               st.solvers)
        parts, pots, remainder, absorb, names = (chk.parts, chk.pots, chk.remainder,
                                                 chk.absorb, chk.names)
        ortho, den, off_norm, recon, kernel = (chk.ortho, chk.den, chk.off_norm, chk.recon,
                                               chk.kernel)
        complement_res, comp_rhs, comp_scale = chk.complement_res, chk.comp_rhs, chk.comp_scale
        n, k = X.shape
        ip, cert = self.core.inner, self.certificate
        comp = self.core.complement_range
        d = coeffs.shape[0]
        out = []
        for j in range(k):
            t = time.perf_counter()
            x = xs[j]
            # one field's column of each block: a view, no copy
            parts_j = {name: p[:, j] for name, p in parts.items()}
            pots_j = {name: p[:, j] for name, p in pots.items() if p is not None}
            rem_j = np.zeros(n) if absorb is not None or remainder is None else \
                remainder[:, j]
            details = dict(infos[j])
            details["harmonic_coefficients"] = (coeffs[:, j] * unit[j]).tolist()
            if off_norm is not None:
                details["harmonic_residual"] = float(off_norm[j] / den[j])
            if complement_res is not None:
                details["complement_residual"] = float(complement_res[j])
                details["complement_part"] = comp.name
            # relative checks of the variant on the field in its units
            details.update(self._report_details(X[:, j], parts_j, parts_j["harmonic"]))
            details.update(st.details)
            if comp is not None:
                # the complement range's potential, solved on first access (its factor too),
                # from A^T M y made now or from the private copy of x: a returned part
                # edited in place does not change it
                rhs = comp_rhs(j) if callable(comp_rhs) else comp_rhs[:, j]
                pots_j[comp.potential] = LazyPotential(
                    comp, rhs, unit[j], scale=None if comp_scale is None else
                    float(comp_scale[j]))
            if unit[j] != 1.0:                  # back to the field's units
                u = unit[j]
                parts_j = {name: p * u for name, p in parts_j.items()}
                pots_j = {name: p if isinstance(p, LazyPotential) else p * u
                          for name, p in pots_j.items()}
                rem_j = rem_j * u
            if batch:
                details["batch_size"] = k
            checks = checks_time / k + time.perf_counter() - t
            self.timings["checks"] = checks
            report = HodgeReport(
                kind=self.kind, parts=tuple(names), inner_product=ip.name,
                expected_harmonic_dim=cert.expected_dim, harmonic_dim=int(d),
                orthogonality={key: float(val[j]) for key, val in ortho.items()},
                # |x - (range parts + projection onto the certified harmonic space)| / |x|:
                # the sum is checked with the harmonic part computed independently of the
                # ranges
                reconstruction_residual=float(recon[j]),
                kernel_remainder=float(kernel[j]),
                backend=solved[0].backend if solved else None,
                solvers={name: dict(v) for name, v in solvers.items()},
                timings={**st.timings, "checks": checks}, certificate=cert,
                details=details)
            out.append(self._make_result(parts_j, pots_j, rem_j, report, x))
        return out


class BlockPool:
    """Blocks of fields reused from chunk to chunk of :meth:`HodgeDecomposer.decompose_many`.

    A fresh block of more than 32 MiB is a new memory mapping: its first touch costs the
    kernel's page faults and zeroing (and, with transparent huge pages, sometimes
    compaction), measured at half the time of a chunk of 8 fields at 1e6 faces. A block is
    handed out again only when nothing but the pool refers to it: a result's parts are views
    whose base is the block, so while a result (or any view of its arrays) is alive its block
    is not reused. At most :attr:`per_shape` blocks of each shape are kept (others are
    allocated as usual); :meth:`clear` drops them."""

    per_shape = 12      # three chunks of four blocks: the results being yielded, the block
    #                     being finished on the second thread, the next block being prepared

    def __init__(self) -> None:
        import threading

        self._blocks: dict[tuple, list[np.ndarray]] = {}
        self._lock = threading.Lock()

    def take(self, shape) -> np.ndarray:
        """A C-order float64 block of ``shape`` (contents undefined)."""
        import sys

        shape = tuple(int(s) for s in shape)
        with self._lock:
            blocks = self._blocks.setdefault(shape, [])
            for i in range(len(blocks)):
                # 2: the pool's list and getrefcount's argument; any view adds its base
                if sys.getrefcount(blocks[i]) <= 2:
                    return blocks[i]
            out = np.empty(shape)
            if len(blocks) < self.per_shape:
                blocks.append(out)
            return out

    def clear(self) -> None:
        """Forget every block (the memory of those no result uses is returned)."""
        with self._lock:
            self._blocks.clear()

    @property
    def nbytes(self) -> int:
        """Bytes of the blocks kept."""
        return int(sum(b.nbytes for lst in self._blocks.values() for b in lst))


def _chunks(fields, chunk: int):
    """``(index of the first field, list of up to chunk fields)`` for an iterable of fields
    (the list may be emptied by its user: the index of the next chunk does not depend on it)."""
    it = iter(fields)
    first = 0
    while True:
        buf = list(itertools.islice(it, chunk))
        if not buf:
            return
        n = len(buf)
        yield first, buf
        first += n


class _FieldError(ValueError):
    """A field of a block that the variant refuses: its index in the block and the error."""

    def __init__(self, index: int, error: ValueError) -> None:
        super().__init__(str(error))
        self.index, self.error = index, error


def rows_per_block(k: int) -> int:
    """Rows of a ``(n, k)`` array per step of a fused pass (:data:`FUSED_BYTES` of it)."""
    return max(256, FUSED_BYTES // (8 * max(int(k), 1)))


def stack_columns(xs: Sequence[np.ndarray], alloc: Callable = np.empty) -> np.ndarray:
    """The 1-D arrays ``xs`` (equal lengths) as the columns of one ``(n, k)`` C-order block,
    interleaved row block by row block (each block written once, from cache); one array
    gives a ``(n, 1)`` view of it."""
    if len(xs) == 1:
        return np.asarray(xs[0]).reshape(-1, 1)
    n, k = len(xs[0]), len(xs)
    X = alloc((n, k))
    step = rows_per_block(k)
    for lo in range(0, n, step):
        blk = X[lo:lo + step]
        for j, x in enumerate(xs):
            blk[:, j] = x[lo:lo + step]
    return X


@dataclass
class _BlockStage:
    """A block of fields whose ranges are solved (:meth:`HodgeDecomposer._block_solve`)."""

    X: np.ndarray               # the prepared fields, in their power-of-two units
    xs: list                    # the columns of the block as prepared (before the units)
    infos: list
    unit: np.ndarray
    parts: dict                 # the solved parts (empty for the compiled pass: made there)
    pots: dict
    H: Any
    fast: bool                  # the complement pass (diagonal M, a complement range)
    compiled: bool              # ... in dec.kernels
    timings: dict               # self.timings right after the solve
    solved: list                # the ranges solved (reported under "solvers")
    solvers: dict               # their statistics after this block's solve
    details: dict               # _solve_details() after this block's solve


@dataclass
class _BlockChecks:
    """The parts and the per-field checks of a block (:meth:`HodgeDecomposer._block_finish`;
    arrays ``(k,)`` per field unless said)."""

    parts: dict
    pots: dict
    remainder: Any              # (n, k) block, or None (complement, absorbed)
    absorb: str | None          # the part that took the remainder
    names: list
    ortho: dict
    den: np.ndarray             # |x|_M (1 where x = 0)
    off_norm: Any               # harmonic content of the complement part / h, or None
    recon: np.ndarray
    kernel: np.ndarray
    complement_res: Any         # or None without a complement range
    comp_rhs: Any               # the lazy potential's right-hand sides (block or callable)
    comp_scale: Any             # their scales, or None


@dataclass
class _ComplementChecks:
    """What :func:`_complement_pass` returns for a block of ``k`` fields."""

    parts: dict                 # the solved parts, the complement part and "harmonic"
    ortho: dict                 # "a.b" -> |<p_a, p_b>_M| / |x|_M^2, (k,)
    nx: np.ndarray              # |x|_M
    cy: np.ndarray              # H^T M y, (d, k)
    recon: np.ndarray           # |x - sum of the parts| / |x|
    complement_res: np.ndarray  # max over the solved ranges of |A^T M y| / s(x)
    comp_rhs: Callable          # j -> callable () -> (A^T M y_j, its scale): lazy potential


def sparse_times(A, B, parallel: bool = True):
    """``A @ B``; a C-order float64 block ``B`` of several columns times a CSR ``A`` goes
    through the compiled product (:func:`dec.kernels.csr_times_block`; rows in parallel
    unless ``parallel=False``)."""
    if kernels.compiled_product(A, B):
        return kernels.csr_times_block(A, B, parallel=parallel)
    return A @ B


#: Entries of ``M H`` up to which a single field's ``H^T M x`` uses a cached ``M H`` (96 MB at
#: 1e6 faces for genus 1; above it, the row-chunked products: at 1e7 faces the 480 MB would
#: count in the peak).
WEIGHTED_BASIS_ENTRIES = 1 << 24


def _keep_weighted(H) -> bool:
    """Whether the cached ``M H`` is worth its memory (:data:`WEIGHTED_BASIS_ENTRIES`)."""
    return H.shape[0] * H.shape[1] <= WEIGHTED_BASIS_ENTRIES


def _dense_basis(H):
    """The dense array of a harmonic basis (``H`` itself, or a factored basis's ``dense``),
    or None."""
    return H if isinstance(H, np.ndarray) else getattr(H, "dense", None)


def _plain_projection(r) -> bool:
    r"""Whether the part of ``r`` is ``A p`` of its potential (``OperatorRange.project``, not
    replaced by a subclass or an instance attribute): the identities of
    :func:`_complement_pass` (:math:`\langle A p, y\rangle_M = p \cdot A^T M y`, ...) hold
    only then; any other part is checked from its own Gram sums (``_block_checks``)."""
    return (isinstance(r, OperatorRange) and r.potential is not None
            and "project" not in vars(r) and type(r).project is OperatorRange.project)


def _fast_pass(core: ProjectionCore) -> bool:
    """Whether a block takes :func:`_complement_pass`: a complement range, a diagonal inner
    product, and every other range a plain operator range (:func:`_plain_projection`)."""
    comp = core.complement_range
    return comp is not None and core.inner.diagonal is not None and all(
        _plain_projection(r) for r in core.ranges if r is not comp)


def _compiled_pass(core: ProjectionCore, H, k: int) -> bool:
    """Whether :func:`_complement_pass` can run compiled: a block of several fields (one
    field takes the numpy path, measured faster at 1e6 faces: 0.24-0.26 s against 0.34-0.43
    s per further field), numba, one solved range (a CSR operator with a potential) and a
    dense harmonic basis (or none)."""
    if not kernels.AVAILABLE or k < 2:
        return False
    solved = [r for r in core.ranges if r is not core.complement_range]
    # a range whose projection is replaced (a subclass or an instance attribute) keeps it
    plain = len(solved) == 1 and "project" not in vars(solved[0]) and \
        type(solved[0]).project is OperatorRange.project
    return plain and (H.shape[1] == 0 or _dense_basis(H) is not None)


def _complement_pass(core: ProjectionCore, X: np.ndarray, parts: dict, pots: dict, H,
                     coeffs: np.ndarray, alloc: Callable = np.empty,
                     compiled: bool = False, serial: bool = False) -> _ComplementChecks:
    r"""The complement part :math:`y = x - \sum_A P_A x - H c`, the harmonic part
    :math:`h = H c` and every check of a block, for a diagonal inner product ``w``.

    One pass over row blocks of ``rows_per_block(k)`` rows (each step's arrays stay in
    cache) makes ``h``, ``y``, the gap :math:`(x - \sum_A P_A x - y) - h` in the order of
    the reconstruction sum, and, as small matrix products (a column-wise ``einsum`` over a
    ``(rows, k)`` block costs three times a product here), :math:`|x|^2`, :math:`|x|_M^2`,
    :math:`\sum_t \omega_t x_t^2` per solved range (:attr:`OperatorRange.schur_weights`)
    and :math:`H^T M y` (the harmonic content of ``y``: kernel_remainder). After it, one
    sparse product per solved range, :math:`A^T M y`: the complement residual
    :math:`|A^T M y|_2 / (\sum_t \omega_t x_t^2)^{1/2}` (the denominator bounds
    :math:`|\,|A^T M|\,|x|\,|_2`) and, through the range's potential ``p``
    (:math:`P_A x = A p`), the orthogonality of the parts from exact identities on
    potential-sized arrays: :math:`\langle A p, y\rangle_M = p \cdot A^T M y`,
    :math:`\langle A p, h\rangle_M = p \cdot (A^T M H) c`, :math:`\langle y,
    h\rangle_M = c \cdot H^T M y` (and :math:`p_a \cdot A_a^T M A_b p_b` between solved
    ranges). The complement range's potential is left to :class:`LazyPotential`, from
    :math:`A^T M (x - H c)` (equal to :math:`A^T M y`: the solved ranges are M-orthogonal
    to it), so a potential never read costs nothing."""
    comp = core.complement_range
    ip = core.inner
    n, k = X.shape
    d = coeffs.shape[0]
    solved = [r for r in core.ranges if r is not comp]
    Hd = _dense_basis(H)
    dense_h = Hd is not None and d > 0
    Hb = H @ coeffs if d and not dense_h else alloc(X.shape)   # a factored basis: products
    Y = alloc(X.shape)
    if k == 1 and not compiled:
        # one field: whole-vector operations (contiguous, no stacked weights or M H made)
        sums, gg, cy = _complement_vector(X, [parts[r.name] for r in solved],
                                          Hd if dense_h else None, Hb, Y, coeffs,
                                          ip.diagonal, [r.schur_weights for r in solved])
        if dense_h:                                                  # H^T M y
            cy = core._weighted_basis(Hd).T @ Y if _keep_weighted(Hd) else ip.inner(H, Y)
        weights = Hw = None
    else:
        # [1, w, omega_r...]: the norms of x as one product per step
        weights = core._norm_weights(solved)
        Hw = core._weighted_basis(Hd) if dense_h and not compiled else None
    if weights is None:
        pass
    elif compiled:
        (r,) = solved
        parts = {r.name: alloc(X.shape)}
        Hk = Hd if dense_h else np.zeros((n, 0))
        sums, gg, cy = kernels.complement_rows(
            np.ascontiguousarray(X), r.A, np.ascontiguousarray(pots[r.potential]),
            np.ascontiguousarray(Hk), np.ascontiguousarray(coeffs), weights, parts[r.name],
            Y, Hb, parallel=not serial)
    else:
        sums, gg, cy = _complement_rows_numpy(
            X, [parts[r.name] for r in solved], Hd if dense_h else None, Hb, Y, coeffs,
            weights, Hw)
    P = [parts[r.name] for r in solved]
    if d and not dense_h:
        cy = ip.inner(H, Y)
    xx, xMx = sums[0], sums[1]
    nx = np.sqrt(np.clip(xMx, 0.0, None))
    den2 = np.where(nx > 0, nx, 1.0) ** 2
    names = [r.name for r in solved] + [comp.name, "harmonic"]
    ortho = {}
    complement_res = np.zeros(k)

    def dots(a, b):
        return np.einsum("ij,ij->j", a, b)

    for i, r in enumerate(solved):
        p = pots[r.potential]
        Ay = sparse_times(r.adjoint, Y, parallel=not serial)
        scale = np.sqrt(np.clip(sums[2 + i], 0.0, None))
        complement_res = np.maximum(complement_res,
                                    _column_norms(Ay) / np.maximum(scale, TINY))
        for j2 in range(i + 1, len(solved)):
            other = sparse_times(r.adjoint, P[j2], parallel=not serial)
            ortho[f"{r.name}.{solved[j2].name}"] = np.abs(dots(p, other)) / den2
        ortho[f"{r.name}.{comp.name}"] = np.abs(dots(p, Ay)) / den2
        Ah = (core._adjoint_basis(r, Hd) @ coeffs) if dense_h else \
            (r.adjoint @ Hb if d else np.zeros_like(p))
        ortho[f"{r.name}.harmonic"] = np.abs(dots(p, Ah)) / den2
    ortho[f"{comp.name}.harmonic"] = np.abs(dots(coeffs, cy)) / den2 if d else np.zeros(k)
    ortho = {f"{a}.{b}": ortho[f"{a}.{b}"] for i, a in enumerate(names)
             for b in names[i + 1:]}                    # in the order of the parts
    recon = np.sqrt(gg) / np.maximum(np.sqrt(np.clip(xx, 0.0, None)), TINY)
    out = dict(parts)
    out[comp.name] = Y
    out["harmonic"] = Hb

    def comp_rhs(j: int):
        x, c = X[:, j], coeffs[:, j]

        def make():
            z = x - H @ c if d else np.array(x)
            return comp.adjoint @ z, float(np.linalg.norm(comp._abs_adjoint @ np.abs(z)))
        return make

    return _ComplementChecks(out, ortho, nx, cy, recon, complement_res, comp_rhs)


def _subtract_parts(x, parts, h, y):
    """``y = (x - sum of parts) - h`` in place; returns the gap ``((x - parts) - y) - h`` in
    the order of the reconstruction sum (round-off: what the reconstruction check measures)."""
    if parts:
        np.subtract(x, parts[0], out=y)
        for p in parts[1:]:
            y -= p
    else:
        np.copyto(y, x)
    gap = y.copy()
    y -= h
    gap -= y
    gap -= h
    return gap


def _complement_vector(X, P, Hd, Hb, Y, coeffs, w, omegas):
    """:func:`_complement_rows_numpy` for one field (``(n, 1)`` blocks), without ``H^T M y``
    (the caller's ``inner``)."""
    x, y, hb = X[:, 0], Y[:, 0], Hb[:, 0]
    if Hd is not None:
        np.matmul(Hd, coeffs[:, 0], out=hb)
    elif not coeffs.shape[0]:
        hb.fill(0.0)
    parts = [Pa[:, 0] for Pa in P]
    # row chunks: the gap and x^2 never as whole temporaries (two field-sized arrays, 480 MB
    # at 1e7 faces, in the peak of a single decomposition)
    sums = np.zeros((2 + len(omegas), 1))
    gg = 0.0
    for lo in range(0, len(x), ROW_CHUNK):
        hi = lo + ROW_CHUNK
        gap = _subtract_parts(x[lo:hi], [p[lo:hi] for p in parts], hb[lo:hi], y[lo:hi])
        gg += float(gap @ gap)
        x2 = x[lo:hi] * x[lo:hi]
        sums[0, 0] += x2.sum()
        sums[1, 0] += w[lo:hi] @ x2
        for i, o in enumerate(omegas):
            sums[2 + i, 0] += o[lo:hi] @ x2
    return sums, np.array([gg]), np.zeros((coeffs.shape[0], 1))


def _complement_rows_numpy(X, P, Hd, Hb, Y, coeffs, weights, Hw):
    """The numpy path of :func:`dec.kernels.complement_rows` (``P``: the solved parts,
    already made), over row blocks of ``rows_per_block(k)`` rows that stay in cache; ``Hd``
    None: ``Hb`` is already made (or there is no harmonic space)."""
    n, k = X.shape
    d = coeffs.shape[0]
    dense_h = Hd is not None
    sums = np.zeros((1 + weights.shape[1], k))
    gg = np.zeros(k)
    cy = np.zeros((d, k))
    step = rows_per_block(k)
    for lo in range(0, n, step):
        hi = min(lo + step, n)
        xb = X[lo:hi]
        hb = Hb[lo:hi]
        if dense_h:
            np.matmul(Hd[lo:hi], coeffs, out=hb)
        elif not d:
            hb.fill(0.0)
        yb = Y[lo:hi]
        gap = _subtract_parts(xb, [Pa[lo:hi] for Pa in P], hb, yb)
        np.multiply(gap, gap, out=gap)
        gg += gap.sum(axis=0)
        np.multiply(xb, xb, out=gap)                    # gap's buffer: x^2
        sums[0] += gap.sum(axis=0)
        sums[1:] += weights[lo:hi].T @ gap
        if dense_h:
            cy += Hw[lo:hi].T @ yb
    return sums, gg, cy


def _column_norms(a: np.ndarray) -> np.ndarray:
    """Euclidean norm of each column of an ``(n, k)`` block, without a block-sized
    temporary."""
    return np.sqrt(np.einsum("ij,ij->j", a, a))

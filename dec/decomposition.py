r"""Hodge decomposition of k-cochains on any simplicial complex, on the projection core.

For a finite simplicial complex and a positive definite inner product :math:`M_k` on
k-cochains (a Hodge star of :mod:`dec.metric`, the identity, or user weights), discrete
Hodge theory gives the :math:`M_k`-orthogonal splitting

.. math::

    C^k = \operatorname{Im} d_{k-1} \;\oplus\; \operatorname{Im} M_k^{-1} d_k^T
          \;\oplus\; \mathcal{H}^k, \qquad
    x = d_{k-1} a + M_k^{-1} d_k^T b + h,

with :math:`\mathcal{H}^k = \ker d_k \cap \ker d_{k-1}^T M_k` (the kernel of the Hodge
Laplacian :math:`L_k`), of dimension :math:`b_k` over the reals, whatever the positive inner
product: the two ranges are :math:`M_k`-orthogonal because :math:`d_k d_{k-1} = 0`. Only
:math:`M_k` changes the parts (a star on :math:`(k+1)`-cochains would rescale ``b`` only).

* exact part: one solve with :math:`d_{k-1}^T M_k d_{k-1}` (semidefinite, kernel the closed
  :math:`(k-1)`-cochains: :class:`dec.solvers.PSDSolver`, the potential of least norm
  weighted by the diagonal of the normal matrix);
* co-exact part: for a diagonal :math:`M_k`, one solve with :math:`d_k M_k^{-1} d_k^T`; for a
  sparse :math:`M_k` (Galerkin/Whitney), the saddle-point system
  :math:`\begin{pmatrix} M_k & d_k^T \\ d_k & 0 \end{pmatrix}
  \begin{pmatrix} y \\ -b \end{pmatrix} = \begin{pmatrix} 0 \\ d_k x \end{pmatrix}`,
  factored once (:class:`SaddleRange`), never forming :math:`M_k^{-1}`;
* harmonic space: the complement of both ranges applied to random cochains, its numerical
  rank counted (relative to the size of the inputs), certified against gudhi's :math:`b_k`
  over two prime fields; the core's check measures each direction's range component. When
  the two primes disagree the complex has torsion; the real Betti number is the smaller one
  (it is the dimension over :math:`\mathbb{Q}` unless both primes divide the torsion).
"""

from __future__ import annotations

import time
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from dec._validate import as_complex, as_field, as_int
from dec.errors import SolverError
from dec.projection import (
    Check,
    HarmonicSpace,
    HodgeDecomposer,
    HodgeDecomposition,
    InnerProduct,
    OperatorRange,
    Range,
)
from dec.solvers import PSDSolver, lu_factor

__all__ = ["BETTI_PRIMES", "STARS", "CochainDecomposer", "CochainDecomposition",
           "SaddleRange", "hodge_decomposition"]

#: Inner products of k-cochains: the identity, or a Hodge star of :mod:`dec.metric`.
STARS = ("identity", "barycentric", "circumcentric", "galerkin")
#: The two prime fields of the Betti numbers (they disagree on torsion).
BETTI_PRIMES = (2, 3001)
#: Random cochains beyond b_k used to span the harmonic space.
EXTRA_SAMPLES = 8
#: Rank tolerance of the sampled harmonic directions, relative to the inputs' size.
SAMPLE_RANK_TOL = 1e-8
#: Relative shift of the saddle-point factor and the residual it must reach.
SADDLE_SHIFT, SADDLE_RTOL, SADDLE_STEPS = 1e-10, 1e-12, 30


class SaddleRange(Range):
    r"""The range :math:`\operatorname{Im} M^{-1} B^T` for a sparse SPD ``M`` that is not
    diagonal: :math:`P x = y` with :math:`M y = B^T z`, :math:`B y = B x`, solved as the
    saddle-point system :math:`[[M, B^T], [B, -\delta I]]\,[y; -z] = [0; B x]` (factored
    once; :math:`\delta` = :data:`SADDLE_SHIFT` times the mean diagonal of ``M`` makes it
    quasi-definite where :math:`\ker B^T \ne 0`), refined against the unshifted system until
    :math:`|B y - B x| \le` :data:`SADDLE_RTOL` :math:`|B x|`. The potential is ``z``."""

    def __init__(self, name: str, M, B, *, potential: str | None = None,
                 timings: dict | None = None) -> None:
        self.name, self.potential = name, potential
        self.M, self.B = sp.csr_matrix(M), sp.csr_matrix(B)
        self._timings = timings if timings is not None else {}

    @cached_property
    def _system(self):
        t = time.perf_counter()
        n, q = self.M.shape[0], self.B.shape[0]
        delta = SADDLE_SHIFT * float(np.abs(self.M.diagonal()).mean() or 1.0)
        K = sp.bmat([[self.M, self.B.T], [self.B, None]]).tocsr()
        reg = sp.block_diag([sp.csr_matrix((n, n)), -delta * sp.eye(q)]).tocsr()
        fac = lu_factor((K + reg).tocsc())
        self._timings[f"factor_{self.name}"] = time.perf_counter() - t
        return K, fac, n

    @cached_property
    def _abs_B(self) -> sp.csr_matrix:
        return abs(self.B).tocsr()

    @property
    def backend(self) -> str:
        return self._system[1].backend

    @property
    def nbytes(self) -> int | None:
        return getattr(self._system[1], "nbytes_if_cheap", None)

    def _solve(self, x):
        K, fac, n = self._system
        Bx = self.B @ x
        rhs = np.concatenate([np.zeros((n,) + x.shape[1:]), Bx])
        sol = np.zeros_like(rhs)
        r = rhs.copy()
        nb = np.maximum(np.linalg.norm(Bx, axis=0), np.linalg.norm(
            self._abs_B @ np.abs(x), axis=0))
        res = np.inf
        for _ in range(SADDLE_STEPS):
            sol = sol + fac.solve(r)
            r = rhs - K @ sol
            res = float(np.max(np.linalg.norm(r, axis=0) / np.where(nb > 0, nb, 1.0)))
            if res <= SADDLE_RTOL:
                break
        else:
            raise SolverError(f"saddle-point refinement did not reach {SADDLE_RTOL:.0e} "
                              f"(relative residual {res:.2e})", iterations=SADDLE_STEPS,
                              residual=res)
        return sol[:n], -sol[n:]

    def project(self, x):
        y, z = self._solve(x)
        return y, z

    def gram(self, Q):
        """:math:`Q^T M P Q = (B Q)^T z`."""
        _, z = self._solve(Q)
        return (self.B @ Q).T @ z


class CochainDecomposition(HodgeDecomposition):
    """Result of :func:`hodge_decomposition`: ``exact`` (:math:`d_{k-1} a`), ``coexact``
    (:math:`M_k^{-1} d_k^T b`), ``harmonic`` (``h``), the potentials ``a`` ((k-1)-cochain)
    and ``b`` ((k+1)-cochain), the ``remainder`` (``h`` off the certified harmonic space,
    zero to round-off) and the report (``harmonic_dim`` certified against gudhi)."""


class CochainDecomposer(HodgeDecomposer):
    r"""Hodge decomposition of k-cochains of one complex, factored once for every cochain.

    Parameters
    ----------
    sc : dec.SimplicialComplex
        Any simplicial complex (pure or not, with or without boundary); it needs ``points``
        for every star but ``"identity"``.
    k : int
        Degree, ``0 <= k <= sc.dim``.
    star : {"identity", "barycentric", "circumcentric", "galerkin"}
        The inner product :math:`M_k` (:func:`dec.metric.star`); it must be positive
        definite (a circumcentric star with non-positive entries is refused).
    weights : (n_k,) array, optional
        Positive weights of a diagonal :math:`M_k` instead of ``star`` (e.g. HodgeRank).
    samples : int, optional
        Random cochains used to span the harmonic space (default :math:`b_k` + 8).
    seed : int
        Their seed (the spanned space does not depend on it).
    """

    kind = "cochain"
    harmonic_from = "remainder"

    def __init__(self, sc, k: int, *, star: str = "identity", weights=None,
                 samples: int | None = None, seed: int = 0,
                 backend: str | None = None) -> None:
        as_complex(sc, "sc")
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k <= sc.dim:
            raise ValueError(f"k must be an integer in [0, {sc.dim}], got {k!r}")
        if star not in STARS:
            raise ValueError(f"star must be one of {', '.join(STARS)}, got {star!r}")
        self.sc, self.k, self.star_kind = sc, int(k), star
        if samples is not None:
            samples = as_int("samples", samples, 1)
        self.samples, self.seed = samples, as_int("seed", seed, 0)
        self.backend = backend
        self.timings = {}
        n = sc.n_simplices(self.k)
        if weights is not None:
            self._M = as_field(weights, "weights", n, what=f"{self.k}-simplex")
            self.star_kind = "weights"
        elif star == "identity":
            self._M = np.ones(n)
        else:
            from dec.metric import star as hodge_star

            S = hodge_star(sc, self.k, star)
            self._M = S.diagonal() if star != "galerkin" else S
        self.inner_product  # noqa: B018 - refuses non-positive stars now

    def _build_inner_product(self) -> InnerProduct:
        name = {"identity": "identity", "weights": "user weights"}.get(
            self.star_kind, f"{self.star_kind} star_{self.k} (dec.metric.star)")
        return InnerProduct(self._M, name=name)

    def _build_ranges(self) -> list:
        sc, k, ip, backend = self.sc, self.k, self.inner_product, self.backend
        out = []

        def psd(N):
            return PSDSolver(N.tocsc(), backend=backend)

        if k > 0:
            d = sc.d(k - 1)
            out.append(OperatorRange("exact", d, inner=ip, solver=psd, potential="a",
                                     residual_scale=True, timings=self.timings))
        if k < sc.dim:
            d = sc.d(k)
            if ip.diagonal is not None:
                A = (sp.diags(1.0 / ip.diagonal) @ d.T).tocsr()
                out.append(OperatorRange("coexact", A, adjoint=d, normal_matrix=(d @ A).tocsr(),
                                         inner=ip, solver=psd, potential="b",
                                         residual_scale=True, timings=self.timings))
            else:
                out.append(SaddleRange("coexact", ip.matrix, d, potential="b",
                                       timings=self.timings))
        return out

    @cached_property
    def betti(self) -> dict:
        """Betti numbers of ``sc`` over the two prime fields of :data:`BETTI_PRIMES`, the real
        ``b_k`` (the smaller) and whether they disagree (torsion)."""
        t = time.perf_counter()
        b = {p: self.sc.betti_numbers(p) for p in BETTI_PRIMES}
        p, q = BETTI_PRIMES
        bk = min(b[p][self.k], b[q][self.k])
        self.timings["betti"] = time.perf_counter() - t
        return {"betti": b[q], f"betti_z{p}": b[p], f"betti_z{q}": b[q], "b_k": int(bk),
                "torsion": b[p] != b[q]}

    def _build_harmonic_space(self) -> HarmonicSpace:
        expected = self.betti["b_k"]
        t = time.perf_counter()
        n = self.sc.n_simplices(self.k)
        m = min(n, self.samples or expected + EXTRA_SAMPLES)
        rng = np.random.default_rng(self.seed)
        ip = self.inner_product
        while True:
            Z = rng.standard_normal((n, m))
            size = max(float(np.sqrt(np.max(np.einsum("ij,ij->j", Z, ip.apply(Z))))), 1.0)
            basis, s = self._principal(self.core.complement(Z))
            # singular values in the M-norm, relative to the inputs: a complement that is pure
            # round-off (b_k = 0) must count as zero
            found = int(np.sum(s > SAMPLE_RANK_TOL * size))
            if found < m or m >= n:
                break
            m = min(2 * m, n)
        H = basis[:, :found]
        self.timings["harmonic_space"] = time.perf_counter() - t
        b = self.betti
        p, q = BETTI_PRIMES
        checks = (
            Check("sampled harmonic rank vs gudhi b_k", found, expected, passed=found == expected,
                  detail=f"{m} random cochains, rank tolerance {SAMPLE_RANK_TOL:g} of their "
                         "size"),
            Check(f"Betti numbers over Z/{p} and Z/{q} agree (no torsion)",
                  not b["torsion"], True, passed=True,
                  detail="torsion: the real b_k is the smaller" if b["torsion"] else ""),
        )
        return HarmonicSpace(basis=H, expected_dim=expected,
                             expected_source=f"gudhi b_{self.k} over Z/{p} and Z/{q} (min)",
                             method="complement of both ranges applied to random cochains",
                             checks=checks)

    def _principal(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M-orthonormal principal directions of the columns of ``X`` and their singular
        values in the M-norm (thin QR of :math:`M^{1/2} X` when ``M`` is diagonal)."""
        ip = self.inner_product
        if X.shape[1] == 0:
            return X, np.zeros(0)
        if ip.diagonal is not None:
            w = np.sqrt(ip.diagonal)
            Qr, R = np.linalg.qr(w[:, None] * X)
            U, s, _ = np.linalg.svd(R)
            return (Qr @ U) / w[:, None], s
        Q, _ = ip.orthonormalise(X)
        U, s, _ = np.linalg.svd(Q.T @ ip.apply(X), full_matrices=False)
        return Q @ U, s

    def harmonic_basis(self) -> np.ndarray:
        """``(n_k, b_k)`` M-orthonormal harmonic cochains (a copy)."""
        return self._harmonic_matrix().copy()

    def _prepare_field(self, x) -> tuple[np.ndarray, dict]:
        return as_field(x, "x", self.sc.n_simplices(self.k), what=f"{self.k}-simplex"), {}

    def _report_details(self, x, parts, harmonic) -> dict:
        out = {key: val for key, val in self.betti.items()}
        out.update({"k": self.k, "star": self.star_kind, "dim": self.sc.dim,
                    "counts": list(self.sc.counts)})
        return out

    def _make_result(self, parts, potentials, remainder, report, x) -> CochainDecomposition:
        n = len(x)
        parts = {"exact": parts.get("exact", np.zeros(n)),
                 "coexact": parts.get("coexact", np.zeros(n)), "harmonic": parts["harmonic"]}
        k = self.k
        pots = {"a": potentials.get("a", np.zeros(self.sc.n_simplices(k - 1)) if k else
                                    np.zeros(0)),
                "b": potentials.get("b", np.zeros(self.sc.n_simplices(k + 1))
                                    if k < self.sc.dim else np.zeros(0))}
        return CochainDecomposition(parts, pots, remainder, report)


def hodge_decomposition(sc, k: int, x, star: str = "identity", **kwargs) -> CochainDecomposition:
    """Decompose the k-cochain ``x`` of ``sc``: :math:`x = d_{k-1} a + M_k^{-1} d_k^T b + h`
    (see the module docstring). Keywords go to :class:`CochainDecomposer`.

    Raises
    ------
    ValueError
        Bad ``k``, ``star``, weights or cochain (shape, dtype, NaN/inf); a star that is not
        positive definite.
    """
    return CochainDecomposer(sc, k, star=star, **kwargs).decompose(x)

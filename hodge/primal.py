r"""Hodge decomposition of primal 1-cochains (DEC), the second formulation of report Section 1.

For a 1-cochain :math:`\omega` on the edges of a closed oriented surface,

.. math::

    \omega = d_0\alpha + \delta_2\beta + \gamma, \qquad
    \delta_2 = \star_1^{-1} d_1^T \star_2,

    d_0^T \star_1 d_0\, \alpha = d_0^T \star_1 \omega, \qquad
    d_1 \star_1^{-1} d_1^T\, \tilde\beta = d_1 \omega \ (\tilde\beta = \star_2 \beta), \qquad
    \gamma = \omega - d_0\alpha - \star_1^{-1} d_1^T \tilde\beta,

with :math:`d_1` taken with the consistent face orientation (so that both systems are singular
exactly on the constants of each component) and the Hodge star ``star`` (default the
circumcentric "cotan" star, which needs positive dual edge lengths, i.e. an intrinsically
Delaunay mesh; ``"barycentric"`` is always positive). The three parts are
:math:`\star_1`-orthogonal. The harmonic space is spanned by the cohomology generators minus
their exact parts, dimension :math:`b_1 = 2g`.

It is an instance of the projection core (:mod:`dec.projection`): inner product
:math:`\star_1`, ranges :math:`\operatorname{Im} d_0` and
:math:`\operatorname{Im} \star_1^{-1} d_1^T`, harmonic space from the generators, certified
by the core's count of directions orthogonal to both ranges against gudhi's :math:`b_1`.

Conversions to and from face fields (:class:`hodge.Decomposer`'s space):
:func:`face_field_to_cochain` integrates a face field along each edge (mean of the two faces),
:func:`hodge.operators.local_potential_field` turns a closed cochain into a face field.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from dec import TopologyError
from dec.metric import star as hodge_star
from dec.projection import (
    Check,
    HarmonicSpace,
    HodgeDecomposer,
    HodgeDecomposition,
    InnerProduct,
    OperatorRange,
)
from dec.solvers import SingularSPDSolver
from hodge import operators as ops
from hodge.explicit import Decomposer

__all__ = ["PrimalDecomposer", "PrimalDecomposition", "face_field_to_cochain"]


def face_field_to_cochain(dcp: Decomposer, v: np.ndarray) -> np.ndarray:
    r"""1-cochain of a face field: :math:`\omega(e) = \tfrac12 (v_{t_1} + v_{t_2}) \cdot
    (p_b - p_a)` for edge ``(a, b)``, ``a < b``, shared by faces :math:`t_1, t_2`."""
    B = abs(dcp.complex.boundary(2)).tocsr()
    E = dcp.complex.simplices(1)
    evec = dcp.V[E[:, 1]] - dcp.V[E[:, 0]]
    vf = np.asarray(v, dtype=np.float64).reshape(len(dcp.F), 3)
    mean = (B @ vf) / np.asarray(B.sum(axis=1))
    return np.einsum("ij,ij->i", mean, evec)


class PrimalDecomposition(HodgeDecomposition):
    """Result of :meth:`PrimalDecomposer.decompose`: parts ``exact``, ``coexact``,
    ``harmonic`` (edge cochains), potentials ``alpha`` and ``beta_tilde``, the report. Also
    readable as the dict it used to be (``out["exact"]``, ``out["harmonic_dim"]``,
    ``out["orthogonality_residual"]``, ``out["harmonic_residual"]``)."""

    def __getitem__(self, key: str):
        if key in self.parts:
            return self.parts[key]
        if key in self.potentials:
            return self.potentials[key]
        return self.report[key]


class PrimalDecomposer(HodgeDecomposer):
    """DEC Hodge decomposition of 1-cochains on a closed oriented triangle mesh.

    Parameters
    ----------
    mesh : Decomposer or (V, F)
        The mesh (validated as for :class:`hodge.Decomposer`).
    star : {"circumcentric", "barycentric"}
        Diagonal Hodge stars from :func:`dec.metric.star`.

    Raises
    ------
    ValueError
        If the chosen :math:`\\star_1` has non-positive entries (not Delaunay).
    """

    kind = "primal"
    harmonic_from = "remainder"

    def __init__(self, mesh, *, star: str = "circumcentric", backend: str | None = None):
        self.mesh = mesh if isinstance(mesh, Decomposer) else Decomposer(*mesh, backend=backend)
        sc = self.mesh.complex
        if not sc.is_closed:
            raise TopologyError("the primal 1-cochain decomposition needs a closed surface; "
                                "for a surface with boundary use hodge.Decomposer(V, F, "
                                "boundary=...) or dec.hodge_decomposition(sc, 1, omega)")
        s1 = hodge_star(sc, 1, star).diagonal()
        bad = np.nonzero(s1 <= 0)[0]
        if bad.size:
            raise ValueError(f"{bad.size} edge(s) have a non-positive {star} Hodge star (first "
                             f"edge {sc.simplices(1)[bad[0]].tolist()}: {s1[bad[0]]:.3e}); the "
                             "mesh is not Delaunay: use star='barycentric'")
        self.star_kind = star
        self.star1 = s1
        self.star2 = hodge_star(sc, 2, star).diagonal()
        self.d0 = sc.d(0)
        self.d1 = sc.boundary(2, oriented=True).T.tocsr()
        self.timings = {}
        self._solve_0 = self.range_solver("exact")
        self._solve_2 = self.range_solver("coexact")
        self.backend = self._solve_0.backend

    def _build_inner_product(self) -> InnerProduct:
        return InnerProduct(self.star1, name=f"{self.star_kind} star_1 (dec.metric.star)")

    def _build_ranges(self):
        sc, ip = self.mesh.complex, self.inner_product
        _ncomp, vlab = self.mesh._components
        flab = vlab[sc.index(0, sc.simplices(2)[:, :1])]
        backend = self.mesh.backend
        inv = sp.diags(1.0 / self.star1)
        return [
            OperatorRange("exact", self.d0, inner=ip, potential="alpha", timings=self.timings,
                          solver=lambda N: SingularSPDSolver(N, vlab, backend)),
            OperatorRange("coexact", (inv @ self.d1.T).tocsr(), adjoint=self.d1,
                          normal_matrix=(self.d1 @ inv @ self.d1.T).tocsr(), inner=ip,
                          potential="beta_tilde", timings=self.timings,
                          solver=lambda N: SingularSPDSolver(N, flab, backend)),
        ]

    def inner(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        r""":math:`a^T \star_1 b` (columns allowed)."""
        return self.inner_product.inner(a, b)

    def _build_harmonic_space(self) -> HarmonicSpace:
        from dec.cohomology import cohomology_basis

        W = cohomology_basis(self.mesh.complex, tree=self.mesh.tree)
        expected = self.mesh.topology["expected_harmonic_dim"]
        if W.shape[1]:
            W = W - self.d0 @ self._solve_0.solve(self.d0.T @ (self.star1[:, None] * W))
        return HarmonicSpace(
            basis=W, expected_dim=expected, expected_source="gudhi b1 (Z/2) of the surface",
            method="cohomology generators minus their exact parts",
            checks=(Check("cohomology generators", int(W.shape[1]), expected,
                          passed=W.shape[1] == expected),))

    def harmonic_basis(self) -> np.ndarray:
        """``(n_E, 2g)`` star_1-orthonormal harmonic 1-cochains (closed and co-closed)."""
        return self._harmonic_matrix().copy()

    def _prepare_field(self, omega) -> tuple[np.ndarray, dict]:
        nE = self.mesh.complex.n_simplices(1)
        w = np.asarray(omega)
        if w.shape != (nE,) or w.dtype == bool or not np.issubdtype(w.dtype, np.number) \
                or np.iscomplexobj(w):
            raise ValueError(f"omega must be a finite real ({nE},) edge cochain, got shape "
                             f"{w.shape} and dtype {w.dtype}")
        w = np.array(w, dtype=np.float64)
        if not np.isfinite(w).all():
            raise ValueError(f"omega must be a finite ({nE},) edge cochain (it has NaN or inf)")
        return w, {}

    def _report_details(self, x, parts, harmonic) -> dict:
        return {"star": self.star_kind}

    def _make_result(self, parts, potentials, remainder, report, x) -> PrimalDecomposition:
        return PrimalDecomposition(parts, potentials, remainder, report)

    def decompose(self, omega) -> PrimalDecomposition:
        r"""Return ``exact`` :math:`d_0\alpha`, ``coexact`` :math:`\delta_2\beta`, ``harmonic``
        :math:`\gamma`, the potentials ``alpha``, ``beta_tilde`` and the report."""
        return super().decompose(omega)

    def harmonic_face_field(self, gamma: np.ndarray) -> np.ndarray:
        """Face field ``(m, 3)`` of a closed cochain (e.g. the harmonic part)."""
        m = self.mesh
        return ops.local_potential_field(m.complex, m.V, m.F, gamma)

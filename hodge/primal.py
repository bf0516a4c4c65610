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

Conversions to and from face fields (:class:`hodge.Decomposer`'s space):
:func:`face_field_to_cochain` integrates a face field along each edge (mean of the two faces),
:func:`hodge.operators.local_potential_field` turns a closed cochain into a face field.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from dec import TopologyError
from dec.metric import star as hodge_star
from dec.solvers import SingularSPDSolver
from hodge import operators as ops
from hodge.explicit import Decomposer

__all__ = ["PrimalDecomposer", "face_field_to_cochain"]


def face_field_to_cochain(dcp: Decomposer, v: np.ndarray) -> np.ndarray:
    r"""1-cochain of a face field: :math:`\omega(e) = \tfrac12 (v_{t_1} + v_{t_2}) \cdot
    (p_b - p_a)` for edge ``(a, b)``, ``a < b``, shared by faces :math:`t_1, t_2`."""
    B = abs(dcp.complex.boundary(2)).tocsr()
    E = dcp.complex.simplices(1)
    evec = dcp.V[E[:, 1]] - dcp.V[E[:, 0]]
    vf = np.asarray(v, dtype=np.float64).reshape(len(dcp.F), 3)
    mean = (B @ vf) / np.asarray(B.sum(axis=1))
    return np.einsum("ij,ij->i", mean, evec)


class PrimalDecomposer:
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

    def __init__(self, mesh, *, star: str = "circumcentric", backend: str | None = None):
        self.mesh = mesh if isinstance(mesh, Decomposer) else Decomposer(*mesh, backend=backend)
        sc = self.mesh.complex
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
        _ncomp, vlab = self.mesh._components
        S1 = sp.diags(s1)
        self._solve_0 = SingularSPDSolver(self.d0.T @ S1 @ self.d0, vlab, self.mesh.backend)
        flab = vlab[sc.index(0, sc.simplices(2)[:, :1])]
        self._solve_2 = SingularSPDSolver(self.d1 @ sp.diags(1.0 / s1) @ self.d1.T, flab,
                                          self.mesh.backend)
        self.backend = self._solve_0.backend
        self._harmonic = None

    def inner(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        r""":math:`a^T \star_1 b` (columns allowed)."""
        return a.T @ (self.star1[:, None] * b if b.ndim == 2 else self.star1 * b)

    def harmonic_basis(self) -> np.ndarray:
        """``(n_E, 2g)`` star_1-orthonormal harmonic 1-cochains (closed and co-closed)."""
        if self._harmonic is None:
            from dec.cohomology import cohomology_basis

            W = cohomology_basis(self.mesh.complex, tree=self.mesh.tree)
            expected = self.mesh.topology["expected_harmonic_dim"]
            if W.shape[1] != expected:
                raise TopologyError(f"{W.shape[1]} generators, expected 2g = {expected}")
            if expected:
                alpha = self._solve_0.solve(self.d0.T @ (self.star1[:, None] * W))
                H = W - self.d0 @ alpha
                R = np.linalg.cholesky(self.inner(H, H)).T
                W = np.linalg.solve(R.T, H.T).T
            self._harmonic = W
        return self._harmonic.copy()

    def decompose(self, omega) -> dict:
        r"""Return ``exact`` :math:`d_0\alpha`, ``coexact`` :math:`\delta_2\beta`, ``harmonic``
        :math:`\gamma`, the potentials ``alpha``, ``beta_tilde`` and the residuals."""
        nE = self.mesh.complex.n_simplices(1)
        w = np.asarray(omega, dtype=np.float64)
        if w.shape != (nE,) or not np.isfinite(w).all():
            raise ValueError(f"omega must be a finite ({nE},) edge cochain, got {w.shape}")
        alpha = self._solve_0.solve(self.d0.T @ (self.star1 * w))
        bt = self._solve_2.solve(self.d1 @ w)
        exact = self.d0 @ alpha
        coexact = (self.d1.T @ bt) / self.star1
        gamma = w - exact - coexact
        H = self.harmonic_basis()
        off = gamma - H @ self.inner(H, gamma) if H.shape[1] else gamma
        nw = np.sqrt(self.inner(w, w)) or 1.0
        parts = (exact, coexact, gamma)
        ortho = max(abs(self.inner(parts[i], parts[j])) / nw ** 2
                    for i in range(3) for j in range(i + 1, 3))
        return {"exact": exact, "coexact": coexact, "harmonic": gamma, "alpha": alpha,
                "beta_tilde": bt, "harmonic_dim": H.shape[1],
                "orthogonality_residual": float(ortho),
                "harmonic_residual": float(np.sqrt(self.inner(off, off)) / nw)}

    def harmonic_face_field(self, gamma: np.ndarray) -> np.ndarray:
        """Face field ``(m, 3)`` of a closed cochain (e.g. the harmonic part)."""
        m = self.mesh
        return ops.local_potential_field(m.complex, m.V, m.F, gamma)

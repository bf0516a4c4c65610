r"""DENSE REFERENCE ORACLE of the implicit decomposition (report Section 2), small bands only.

A line-by-line dense transcription of the report's formulas, used by the tests as the oracle
that the sparse implementation must match. It forms the dense extrapolators
:math:`\Lambda_V`, :math:`\Lambda_F`, a null-space basis ``R`` of :math:`A_F` and a basis of
:math:`\ker H_2` exactly as the report does, so it costs :math:`O(|T|^3)` time and
:math:`O(|T|^2)` memory: it refuses bands above :data:`MAX_TETS` tetrahedra. Nothing else in
the library may import it.

Deviations from the report, each deliberate and documented:

* least squares are weighted by :math:`M_T` (each part is then the :math:`M_T`-orthogonal
  projection onto the image of its operator; on a Kuhn grid all tets have the same volume, so
  this equals the report's plain 2-norm);
* every inverse of a singular Gram matrix (:math:`A_F A_F^T` has one zero direction per tet:
  the normal row of :math:`JG_C` and of :math:`M_T^{-1}C_\phi^T` vanish; :math:`R^T L_C R` is
  singular on :math:`\ker C_\phi^T`) is a Moore-Penrose pseudo-inverse, which leaves the
  outputs unchanged because those directions are annihilated by :math:`C_\phi^T`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from dec import SimplicialComplex
from hodge import implicit_operators as iop

__all__ = ["MAX_TETS", "ReferenceImplicit"]

MAX_TETS = 3000


class ReferenceImplicit:
    """Dense operators and parts of report Section 2 for a band ``(V, T, values)`` and its
    level-set mesh ``surface`` (a :class:`meshing.marching.LevelSetMesh`)."""

    def __init__(self, V, T, values, surface, *, lam: float = 1.0) -> None:
        if len(T) > MAX_TETS:
            raise ValueError(f"the dense reference is for bands of at most {MAX_TETS} tets, "
                             f"got {len(T)}")
        self.V, self.T, self.values, self.lam = V, T, values, lam
        k = len(T)
        sc = SimplicialComplex(T, points=V)
        n = iop.level_set_normals(V, T, values)
        self.normals = n
        faces = iop.interior_faces(sc, V)
        M = iop.masses(V, T, faces)
        self.MT = np.diag(M["M_T"])
        self.MT_inv = np.diag(1.0 / M["M_T"])
        MTs = np.diag(M["M_T_star"])
        self.G = iop.gradient_3d(V, T, len(V)).toarray()
        self.Pi = iop.projector(n).toarray()
        self.Gphi = self.Pi @ self.G
        Cphi, _ = iop.tangential_curl(faces, V, values, k)
        self.Cphi = Cphi.toarray()
        self.C3 = iop.curl_3d(faces, k).toarray()
        self.perp = iop.normal_operator(n).toarray()
        JGC = iop.corner_rotated_gradient(V, T, n).toarray()
        K = iop.continuity(faces, T).toarray()
        MC = np.diag(M["M_C"])
        BV = surface.B_V.toarray()
        BF = surface.B_F.toarray()
        n0, e0, nfi = BV.shape[0], BF.shape[0], len(faces)
        # --- 2.3.1: Lambda_V = lam (A_V^T A_V)^{-1} B_V^T
        AV = np.vstack([np.sqrt(MTs) @ (self.Gphi - self.G), np.sqrt(lam) * BV])
        self.Lambda_V = lam * np.linalg.solve(AV.T @ AV, BV.T)
        # --- 2.3.2: Lambda_F through the null space R of A_F (Amemiya's estimator)
        AF = np.block([[JGC, -self.MT_inv @ self.Cphi.T],
                       [BF, np.zeros((e0, nfi))]])
        p = AF.shape[1]
        Ktil = np.zeros((3 * nfi, p))
        Ktil[:, : 4 * k] = np.sqrt(MC) @ K
        LC = Ktil.T @ Ktil
        R = sla.null_space(AF)
        self.null_dim_AF = R.shape[1]
        part = AF.T @ np.linalg.pinv(AF @ AF.T)                 # A_F^T (A_F A_F^T)^+
        proj = np.eye(p) - R @ np.linalg.pinv(R.T @ LC @ R) @ R.T @ LC
        sel = np.zeros((p, nfi))
        sel[4 * k:, :] = np.eye(nfi)
        rhs = np.zeros((AF.shape[0], e0))
        rhs[3 * k:, :] = np.eye(e0)
        self.Lambda_F = sel.T @ proj @ part @ rhs
        self.constraint_residual = float(np.abs(AF @ (proj @ part @ rhs)
                                                - rhs).max())
        # --- operators of 2.4 and the harmonic operators of 2.3.3
        self.Gt = self.Gphi @ self.Lambda_V                     # G~
        self.JGt = self.MT_inv @ self.Cphi.T @ self.Lambda_F    # JG~
        H2 = np.vstack([self.Lambda_V.T @ self.Gphi.T @ self.MT,
                        self.Lambda_F.T @ self.Cphi, self.perp])
        self.ker_H2 = sla.null_space(H2)
        H3 = np.vstack([self.G.T @ self.MT, self.C3])
        MH = np.diag(np.concatenate([1.0 / M["M_V"], np.repeat(1.0 / M["M_Fi"], 3)]))
        self.L_H = H3.T @ MH @ H3
        self.n0, self.e0 = n0, e0

    # ---------------------------------------------------------------- parts
    def _project(self, A: np.ndarray, v: np.ndarray) -> np.ndarray:
        """M_T-orthogonal projection of ``v`` onto Im(A) (least squares, pseudo-inverse)."""
        w = np.sqrt(np.diag(self.MT))
        coef = np.linalg.lstsq(w[:, None] * A, w * v, rcond=None)[0]
        return A @ coef

    def normal_part(self, v: np.ndarray) -> np.ndarray:
        n = self.normals
        vv = v.reshape(-1, 3)
        return (np.einsum("ij,ij->i", vv, n)[:, None] * n).reshape(-1)

    def curl_free(self, v: np.ndarray) -> np.ndarray:
        r""":math:`\Pi_\phi G \Lambda_V f^0_*`, :math:`f^0_*` the least-squares fit (2.3.1)."""
        return self._project(self.Gt, v)

    def div_free(self, v: np.ndarray) -> np.ndarray:
        r""":math:`M_T^{-1} C_\phi^T \Lambda_F g^0_*` (2.3.2)."""
        return self._project(self.JGt, v)

    def harmonic_basis(self, dim: int, method: str = "rayleigh") -> np.ndarray:
        """``(3|T|, dim)``: the report's selection (``"report"``: the ``dim`` basis columns of
        ``ker H2`` with the lowest ``h^T L_H h``) or the basis-independent one (``"rayleigh"``:
        the ``dim``-dimensional subspace of ``ker H2`` minimising the Rayleigh quotient of
        ``L_H``, i.e. its lowest eigenvectors there)."""
        B = self.ker_H2
        if method == "report":
            q = np.einsum("ij,ij->j", B, self.L_H @ B)
            return B[:, np.argsort(q)[:dim]]
        evals, evecs = np.linalg.eigh(B.T @ self.L_H @ B)
        self.rayleigh_eigenvalues = evals
        return B @ evecs[:, :dim]

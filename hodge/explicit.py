r"""Explicit Helmholtz-Hodge decomposition of face-based tangent fields (report Section 1).

For a closed, oriented, manifold triangle mesh and a face-based tangent field ``v``:

.. math::

    v = G_V f + JG_E\, g + h, \qquad
    L_V f = D v,\quad L_E g = C v,\quad h = v - G_V f - JG_E g,

with :math:`D = G_V^T M_X` (the report's divergence sign), :math:`JG_E = M_X^{-1} C^T`,
:math:`L_V = G_V^T M_X G_V` and :math:`L_E = C M_X^{-1} C^T` (report 1.2). Both Laplacians are
singular only on the constants of each connected component; these are handled exactly (one
pinned unknown per component, :class:`dec.solvers.SingularSPDSolver`), each matrix is factored
once and the factors are reused for every further field and for the harmonic basis.

The three parts are mutually :math:`M_X`-orthogonal because :math:`C G_V = 0` and
:math:`D JG_E = 0`, and :math:`\dim \ker H = 2g` (report 1.3). The harmonic basis is built from
the cohomology generators of :mod:`dec.cohomology` (tree-cotree): each closed non-exact
1-cochain becomes the face field of :func:`hodge.operators.local_potential_field` (curl-free),
its exact part is removed with the :math:`L_V` factor, and the 2g fields are
:math:`M_X`-orthonormalised. Its dimension is checked against :math:`b_1` from gudhi.

Input fields must be tangent: the normal component is removed, and a ``UserWarning`` is
emitted when it exceeds ``1e-8`` of the field's norm (its size is in the report as
``normal_component``).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from dec import SimplicialComplex, TopologyError
from dec._validate import as_index_array, as_points
from dec.solvers import SingularSPDSolver, default_backend
from hodge import operators as ops

__all__ = ["Decomposer", "Decomposition", "decompose"]

_TANGENT_WARN = 1e-8


@dataclass(frozen=True, eq=False)
class Decomposition:
    """Result of :meth:`Decomposer.decompose`; the parts are ``(m, 3)`` face fields."""

    curl_free: np.ndarray
    div_free: np.ndarray
    harmonic: np.ndarray
    f: np.ndarray
    g: np.ndarray
    report: dict = field(default_factory=dict)


class Decomposer:
    r"""Operators and factorisations of one mesh, reused for every field.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 3) int
        Closed, manifold, orientable; if inconsistently oriented it is re-oriented (each
        component keeps the orientation of its first face; ``report["reoriented_faces"]``).
    backend : {"cholmod", "scipy"}, optional
        Sparse Cholesky backend (default: the fastest installed).
    tree : str, default "bfs"
        Spanning-tree choice passed to the cohomology generators.

    Raises
    ------
    ValueError
        Wrong shapes/dtypes, NaN/inf, degenerate (zero-area) triangles.
    TopologyError
        Open, non-manifold or non-orientable meshes.
    """

    def __init__(self, V, F, *, backend: str | None = None, tree: str = "bfs") -> None:
        t0 = time.perf_counter()
        self.V = as_points(V, "V", dim=3)
        F = as_index_array(F, "F", width=3)
        if F.max() >= len(self.V):
            raise ValueError(f"F refers to vertex {int(F.max())} but V has {len(self.V)} rows")
        sc = SimplicialComplex(F, points=self.V)
        if not sc.is_manifold:
            raise TopologyError(f"not a manifold surface: {sc._manifold_problem()}")
        if not sc.is_closed:
            nb = sc.n_boundary_components()
            raise TopologyError(f"mesh has {nb} boundary loop(s); the explicit decomposition "
                                "needs a closed surface (fill the holes or use a closed mesh)")
        if not sc.is_orientable:
            raise TopologyError("mesh is not orientable (e.g. a Klein bottle); the "
                                "decomposition needs an orientable surface")
        F_used = np.array(F)
        reoriented = 0
        if not sc.is_consistently_oriented():
            osc = sc.orient()
            flip = osc.orientation != sc.orientation
            reoriented = int(flip.sum())
            F_used[flip] = F[flip][:, [0, 2, 1]]          # reverse the user's row
            sc = SimplicialComplex(F_used, points=self.V)
        self.F = F_used
        self.F.setflags(write=False)
        self.complex = sc
        areas = ops.face_areas(self.V, self.F)
        scale = np.mean(np.linalg.norm(self.V[self.F[:, 1]] - self.V[self.F[:, 0]], axis=1))
        bad = np.nonzero(areas <= 1e-12 * scale ** 2)[0]
        if bad.size:
            raise ValueError(f"{bad.size} degenerate (zero-area) triangle(s); first is face "
                             f"{int(bad[0])} {self.F[bad[0]].tolist()} with area "
                             f"{areas[bad[0]]:.3e}; remove or repair them")
        self.areas = areas
        self.backend = default_backend() if backend is None else backend
        self.tree = tree
        self.timings = {"operators": 0.0, "setup_checks": time.perf_counter() - t0}
        self.reoriented_faces = reoriented

    # ---------------------------------------------------------------- operators
    @cached_property
    def _ops(self) -> dict:
        t = time.perf_counter()
        n = self.complex.n_simplices(0)
        if self.complex.vertices[-1] != n - 1:
            raise ValueError("V has unreferenced vertices; remove them (every row of V must "
                             "be a vertex of F)")
        G = ops.gradient(self.V, self.F, n)
        M = ops.face_mass(self.V, self.F)
        inv_m = np.repeat(1.0 / self.areas, 3)
        C = ops.curl(self.complex, self.V)
        JG = (C.T.multiply(inv_m[:, None])).tocsr()
        out = {"G_V": G, "M_X": M, "C": C, "JG_E": JG, "D": (G.T @ M).tocsr(),
               "L_V": (G.T @ M @ G).tocsr(), "L_E": (C @ JG).tocsr()}
        self.timings["operators"] = time.perf_counter() - t
        return out

    G_V = property(lambda self: self._ops["G_V"], doc="Gradient ``3|F| x |V|`` (report 1.1).")
    M_X = property(lambda self: self._ops["M_X"], doc="Face mass ``3|F| x 3|F|``.")
    C = property(lambda self: self._ops["C"], doc="Curl ``|E| x 3|F|`` (report 1.1).")
    D = property(lambda self: self._ops["D"], doc="Divergence ``D = G_V^T M_X``.")
    JG_E = property(lambda self: self._ops["JG_E"], doc="``M_X^{-1} C^T`` (``3|F| x |E|``).")
    L_V = property(lambda self: self._ops["L_V"], doc="``G_V^T M_X G_V`` (cotan Laplacian).")
    L_E = property(lambda self: self._ops["L_E"], doc="``C M_X^{-1} C^T``.")

    @cached_property
    def _components(self) -> tuple[int, np.ndarray]:
        return self.complex.connected_components()

    @cached_property
    def _solver_V(self) -> SingularSPDSolver:
        t = time.perf_counter()
        s = SingularSPDSolver(self.L_V, self._components[1], self.backend)
        self.timings["factor_L_V"] = time.perf_counter() - t
        return s

    @cached_property
    def _solver_E(self) -> SingularSPDSolver:
        t = time.perf_counter()
        E = self.complex.simplices(1)
        vlab = self._components[1]
        s = SingularSPDSolver(self.L_E, vlab[self.complex.index(0, E[:, :1])], self.backend)
        self.timings["factor_L_E"] = time.perf_counter() - t
        return s

    # ---------------------------------------------------------------- topology
    @cached_property
    def topology(self) -> dict:
        """Betti numbers (gudhi, Z/2), genus per component (from chi), expected 2g.

        ``component_genera`` cross-checks gudhi's ``b1`` with the Euler characteristic of each
        component; on a closed orientable surface homology has no torsion, so one field
        suffices.
        """
        t = time.perf_counter()
        b2 = self.complex.betti_numbers(2)
        genera = self.complex.component_genera()
        out = {"betti": b2, "genus": int(genera.sum()),
               "component_genera": genera.tolist(), "components": len(genera),
               "expected_harmonic_dim": int(2 * genera.sum())}
        if b2[1] != out["expected_harmonic_dim"]:
            raise TopologyError(f"Betti numbers {b2} do not fit a closed orientable surface "
                                f"of genus {out['genus']}")
        self.timings["topology"] = time.perf_counter() - t
        return out

    # ---------------------------------------------------------------- harmonic basis
    @cached_property
    def _harmonic(self) -> np.ndarray:
        from dec.cohomology import cohomology_basis

        expected = self.topology["expected_harmonic_dim"]
        t = time.perf_counter()
        # b1 was checked against gudhi in `topology`; the generators certify themselves
        # (pairing with their cycles is the identity), so skip the second gudhi run
        W = cohomology_basis(self.complex, method="tree-cotree", tree=self.tree,
                             check_betti=False)
        if W.shape[1] != expected:
            raise TopologyError(f"found {W.shape[1]} cohomology generators, expected 2g = "
                                f"{expected}")
        m = len(self.F)
        if expected == 0:
            self.timings["harmonic_basis"] = time.perf_counter() - t
            return np.zeros((0, m, 3))
        U = ops.local_potential_field(self.complex, self.V, self.F, W).reshape(expected, -1).T
        # remove the exact part (the co-exact part is zero: C U = 0)
        F_pot = self._solver_V.solve(self.D @ U)
        H = U - self.G_V @ F_pot
        # M_X-orthonormalise: H <- H R^{-1}, with R from the Cholesky factor of the Gram matrix
        gram = H.T @ (self.M_X @ H)
        evals = np.linalg.eigvalsh(gram / np.trace(gram) * expected)
        if evals.min() < 1e-10:
            raise TopologyError(f"harmonic fields are linearly dependent (smallest normalised "
                                f"Gram eigenvalue {evals.min():.2e}); found dimension < 2g")
        R = np.linalg.cholesky(gram).T
        H = np.linalg.solve(R.T, H.T).T
        self._basis_gram_min = float(evals.min())
        self.timings["harmonic_basis"] = time.perf_counter() - t
        return H.T.reshape(expected, m, 3)

    def harmonic_basis(self) -> np.ndarray:
        """``(2g, m, 3)`` M_X-orthonormal basis of the harmonic fields (a copy)."""
        return self._harmonic.copy()

    # ---------------------------------------------------------------- decomposition
    def _check_field(self, v) -> tuple[np.ndarray, float]:
        m = len(self.F)
        arr = np.asarray(v)
        if arr.shape != (m, 3):
            raise ValueError(f"field must have shape ({m}, 3) (one vector per face), got "
                             f"{arr.shape}")
        if arr.dtype == bool or not np.issubdtype(arr.dtype, np.number) \
                or np.iscomplexobj(arr):
            raise ValueError(f"field must be real, got dtype {arr.dtype}")
        arr = np.array(arr, dtype=np.float64)
        if not np.isfinite(arr).all():
            bad = int(np.nonzero(~np.isfinite(arr).all(axis=1))[0][0])
            raise ValueError(f"field has NaN or inf (first at face {bad})")
        n = ops.face_normals(self.V, self.F)
        normal = np.einsum("ij,ij->i", arr, n)
        total = np.linalg.norm(arr)
        rel = float(np.linalg.norm(normal) / total) if total > 0 else 0.0
        if rel > _TANGENT_WARN:
            warnings.warn(f"field is not tangent (normal component {rel:.2e} of its norm); "
                          "projected onto the face planes", UserWarning, stacklevel=3)
        return arr - normal[:, None] * n, rel

    def decompose(self, v) -> Decomposition:
        """Decompose a face-based field ``v`` ``(m, 3)``; see the module docstring."""
        topo = self.topology
        vt, normal_rel = self._check_field(v)
        solver_V, solver_E, H = self._solver_V, self._solver_E, self._harmonic   # factor once
        t0 = time.perf_counter()
        x = vt.reshape(-1)
        f = solver_V.solve(self.D @ x)
        g = solver_E.solve(self.C @ x)
        t_solve = time.perf_counter() - t0
        gf = self.G_V @ f
        jg = self.JG_E @ g
        h = x - gf - jg
        H = H.reshape(len(H), 3 * len(self.F))
        M = self.M_X
        t1 = time.perf_counter()
        norm_v = float(np.sqrt(x @ (M @ x)))
        den = norm_v if norm_v > 0 else 1.0
        parts = {"curl_free": gf, "div_free": jg, "harmonic": h}
        names = list(parts)
        ortho = {}
        for i in range(3):
            for j in range(i + 1, 3):
                a, b = parts[names[i]], parts[names[j]]
                ortho[f"{names[i]}.{names[j]}"] = abs(float(a @ (M @ b))) / den ** 2
        coeffs = H @ (M @ h) if len(H) else np.zeros(0)
        off_span = h - H.T @ coeffs if len(H) else h
        report = dict(topo)
        report.update({
            "harmonic_dim": int(len(H)),
            "orthogonality_residual": max(ortho.values()),
            "orthogonality": ortho,
            # h is the remainder v - G f - JG g; the sum is checked with the harmonic part
            # computed independently, as the projection onto the 2g-dimensional basis
            "reconstruction_residual": float(np.linalg.norm(
                x - gf - jg - (H.T @ coeffs if len(H) else 0.0))
                / max(np.linalg.norm(x), 1e-300)),
            "harmonic_residual": float(np.sqrt(off_span @ (M @ off_span))) / den,
            "harmonic_coefficients": coeffs.tolist(),
            "normal_component": normal_rel,
            "poisson_incompatibility": max(self._solver_V.last_incompatibility,
                                           self._solver_E.last_incompatibility),
            "reoriented_faces": self.reoriented_faces,
            "vertices": self.complex.n_simplices(0), "edges": self.complex.n_simplices(1),
            "faces": self.complex.n_simplices(2), "backend": self._solver_V.backend,
        })
        self.timings["solve"] = t_solve
        self.timings["checks"] = time.perf_counter() - t1
        report["timings"] = dict(self.timings)
        m = len(self.F)
        return Decomposition(curl_free=gf.reshape(m, 3), div_free=jg.reshape(m, 3),
                             harmonic=h.reshape(m, 3), f=f, g=g, report=report)


def decompose(V, F, v, **kwargs) -> Decomposition:
    """One-shot :meth:`Decomposer.decompose`; keywords go to :class:`Decomposer`."""
    return Decomposer(V, F, **kwargs).decompose(v)

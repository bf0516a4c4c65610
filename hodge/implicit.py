r"""Implicit Helmholtz-Hodge decomposition on a tetrahedral band (report Section 2), sparse.

A tet-based field ``v`` ``(k, 3)`` on a band :math:`\mathcal{M}` around :math:`S_0 = \{\phi =
0\}` is split into mutually :math:`M_T`-orthogonal parts

.. math:: v = \underbrace{(v \cdot n) n}_{\text{normal}}
          + \underbrace{\Pi_\phi G \Lambda_V f^0_*}_{\text{curl-free}}
          + \underbrace{M_T^{-1} C_\phi^T \Lambda_F g^0_*}_{\text{divergence-free}}
          + \underbrace{B_{\mathcal{H}} c_*}_{\text{harmonic}} + r,

each the :math:`M_T`-orthogonal projection of ``v`` onto the image of its operator (report
2.3), ``r`` the part of ``v`` in :math:`\ker H_2` outside the harmonic space (reported).

How it is made sparse (never forming :math:`\Lambda_V`, :math:`\Lambda_F`, ``R`` or a basis of
:math:`\ker H_2` densely):

* **Curl-free.** :math:`\operatorname{Im}(G_\phi \Lambda_V) = \operatorname{Im}(G_\phi)`
  whenever :math:`\ker B_V = \operatorname{span}(\phi)` (true for the crossing-tet bands: every
  band vertex lies on a crossing edge; checked against the dense oracle). Proof:
  :math:`\operatorname{Im}\Lambda_V = N_V^{-1}\phi^\perp` with :math:`N_V = A_V^T A_V`, a
  hyperplane containing the constants (:math:`N_V 1 = \lambda B_V^T 1 \perp \phi` because
  :math:`B_V\phi = 0`) but not :math:`\phi` (:math:`\phi^T N_V \phi = |N G\phi|^2_{M^*} > 0`),
  and :math:`\ker G_\phi \ni \phi`, so adding the kernel gives all of :math:`\mathbb{R}^{|V|}`.
  The part is therefore the projection onto :math:`\operatorname{Im} G_\phi`: one sparse
  solve with :math:`L_\phi = G_\phi^T M_T G_\phi` (positive semidefinite, kernel
  :math:`\supseteq \operatorname{span}(1, \phi)`), factored once.
* **Divergence-free.** :math:`\operatorname{Im}(M_T^{-1} C_\phi^T \Lambda_F) =
  \operatorname{Im}(M_T^{-1} C_\phi^T)` when :math:`\Lambda_F^T` is injective on
  :math:`\operatorname{Im} C_\phi` (the report observes that it is "in practice"; the tests
  check the equality of images and of parts against the dense oracle), so the part is the
  projection onto :math:`\operatorname{Im}(M_T^{-1} C_\phi^T)`: one solve with
  :math:`L_F = C_\phi M_T^{-1} C_\phi^T` (kernel :math:`\ker C_\phi^T`).
* Both singular systems are solved by :class:`dec.solvers.PSDSolver` (a shifted factor plus
  iterative refinement that converges to the minimum-norm solution: the shift changes no
  output).
* **Harmonic.** With the two images above, :math:`\ker H_2` is the tangential fields with
  :math:`G_\phi^T M_T h = 0` and :math:`C_\phi h = 0`, and
  :math:`P_H = I - P_{normal} - P_{grad} - P_{rot}` is the exact :math:`M_T`-orthogonal
  projector onto it (the three images are mutually orthogonal: :math:`C_\phi G_\phi = 0`).
  :math:`P_H` applied to random fields spans :math:`\ker H_2` (its dimension ``d`` is found
  from the singular values; on crossing-tet bands it is small, e.g. 4 on a torus band); the
  harmonic space is the ``2g``-dimensional subspace of :math:`\ker H_2` with the lowest
  Rayleigh quotients of :math:`L_H = H_3^T M_H H_3` (basis-independent), and the spectral gap
  :math:`\lambda_{2g+1} / \lambda_{2g}` is reported. The report's selection (the ``2g``
  columns of a given basis of :math:`\ker H_2` with the lowest :math:`h^T L_H h`) is available
  as ``harmonic="report"``; it depends on the basis.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from dec import TopologyError
from dec.solvers import PSDSolver
from hodge import implicit_operators as iop

__all__ = ["ImplicitDecomposer", "ImplicitDecomposition", "decompose_implicit"]


@dataclass(frozen=True, eq=False)
class ImplicitDecomposition:
    """Parts on the band (``(k, 3)`` tet fields), their restriction to the level-set mesh
    (``(m0, 3)`` face fields, ``*_surface``), potentials and the report."""

    normal: np.ndarray
    curl_free: np.ndarray
    div_free: np.ndarray
    harmonic: np.ndarray
    remainder: np.ndarray
    f: np.ndarray
    g: np.ndarray
    surface: dict = field(default_factory=dict)
    report: dict = field(default_factory=dict)


class ImplicitDecomposer:
    """Operators, factorisations and the harmonic basis of one band, reused for every field.

    Parameters
    ----------
    band : meshing.Band
        A band whose topology check passed (it is re-checked here).
    harmonic : {"rayleigh", "report"}
        Basis-independent Rayleigh selection (default) or the report's column selection.
    samples : int, optional
        Number of random fields used to span ``ker H2`` (default ``2g + 12``; doubled while it
        is not enough, up to ``max_samples``).
    seed : int
        Seed of those random fields (the spanned space does not depend on it).
    backend : str, optional
        Sparse Cholesky backend.
    lam : float, default 1.0
        The weight :math:`\\lambda` of the level-set term in :math:`\\Lambda_V` (report 2.3.1).
    edge_shift : float, default 1e-10
        Relative shift of the KKT factor behind :meth:`extrapolate_edge`.
    metric : {"volume", "surface"}, default "volume"
        Inner product of the projections: the report's :math:`M_T` (tet volumes), or the
        level-set area in each tet (a quadrature of :math:`\\int_{S_0}`), which converges
        under refinement where the volume metric does not (docs/implicit.md).
    """

    def __init__(self, band, *, harmonic: str = "rayleigh", samples: int | None = None,
                 max_samples: int = 400, seed: int = 0, backend: str | None = None,
                 lam: float = 1.0, edge_shift: float = 1e-10,
                 metric: str = "volume") -> None:
        if harmonic not in ("rayleigh", "report"):
            raise ValueError(f"harmonic must be 'rayleigh' or 'report', got {harmonic!r}")
        t0 = time.perf_counter()
        self.band = band
        top = band.check_topology()
        if top["genus"] is None:
            raise TopologyError("the level-set mesh is not a closed orientable surface")
        self.genus = int(top["genus"])
        self.harmonic_method = harmonic
        self.samples, self.max_samples, self.seed = samples, max_samples, seed
        self.backend = backend
        self.lam, self.edge_shift = float(lam), float(edge_shift)
        V, T, values = band.V, band.T, band.values - band.level
        self.V, self.T, self.values = V, T, values
        k = len(T)
        sc = band.complex
        self.normals = iop.level_set_normals(V, T, values)
        self.faces = iop.interior_faces(sc, V)
        self.mass = iop.masses(V, T, self.faces)
        self.G = iop.gradient_3d(V, T, len(V))
        self.Pi = iop.projector(self.normals)
        self.G_phi = (self.Pi @ self.G).tocsr()
        self.C_phi, self.tau = iop.tangential_curl(self.faces, V, values, k)
        self.C_3 = iop.curl_3d(self.faces, k)
        self.perp = iop.normal_operator(self.normals)
        self.metric = metric
        self.M = self._metric_weights(metric)
        self.timings = {"operators": time.perf_counter() - t0}

    def _metric_weights(self, metric: str) -> np.ndarray:
        r"""Diagonal (``3|T|``) of the inner product of the decomposition: ``"volume"`` is the
        report's :math:`M_T` (tet volumes); ``"surface"`` weights each tet by the area of the
        level-set mesh :math:`\mathcal{M}^0` inside it, a quadrature of the surface
        :math:`L^2` product :math:`\int_{S_0} u \cdot v` (tets without level-set area are
        refused)."""
        if metric == "volume":
            return self.mass["M_T"]
        if metric != "surface":
            raise ValueError(f"metric must be 'volume' or 'surface', got {metric!r}")
        surf = self.band.surface
        V0, F0 = surf.V0, surf.F0
        area = 0.5 * np.linalg.norm(np.cross(V0[F0[:, 1]] - V0[F0[:, 0]],
                                             V0[F0[:, 2]] - V0[F0[:, 0]]), axis=1)
        w = np.bincount(surf.face_tet, weights=area, minlength=len(self.T))
        empty = np.nonzero(w <= 1e-12 * w.max())[0]
        if empty.size:
            raise ValueError(f"metric='surface' needs level-set area in every tet; {empty.size} "
                             "tet(s) have none (use the crossing-tet band of tet_band, or "
                             "metric='volume')")
        return np.repeat(w, 3)

    # ---------------------------------------------------------------- solvers (factor once)
    @cached_property
    def _solve_grad(self) -> PSDSolver:
        t = time.perf_counter()
        MT = sp.diags(self.M)
        s = PSDSolver((self.G_phi.T @ MT @ self.G_phi).tocsc(), backend=self.backend)
        self.timings["factor_grad"] = time.perf_counter() - t
        return s

    @cached_property
    def _solve_rot(self) -> PSDSolver:
        t = time.perf_counter()
        inv = sp.diags(1.0 / self.M)
        s = PSDSolver((self.C_phi @ inv @ self.C_phi.T).tocsc(), backend=self.backend)
        self.timings["factor_rot"] = time.perf_counter() - t
        return s

    @cached_property
    def L_H(self) -> sp.csr_matrix:
        r""":math:`L_H = H_3^T M_H H_3`, :math:`H_3 = (G^T M_T; C_3)`,
        :math:`M_H = \operatorname{diag}(M_V^{-1}, M_{F^i}^{-1})` (report 2.3.3)."""
        MT = sp.diags(self.mass["M_T"])
        D = (self.G.T @ MT).tocsr()
        wV = sp.diags(1.0 / self.mass["M_V"])
        wF = sp.diags(np.repeat(1.0 / self.mass["M_Fi"], 3))
        return (D.T @ wV @ D + self.C_3.T @ wF @ self.C_3).tocsr()

    # ---------------------------------------------------------------- extrapolators (2.3)
    @cached_property
    def _vertex_extrapolator(self):
        """Sparse factor of :math:`N_V = A_V^T A_V = G^T M_T^* N G + \\lambda B_V^T B_V`."""
        from dec.solvers import spd_factor

        t = time.perf_counter()
        Ms = sp.diags(self.mass["M_T_star"])
        N = sp.eye(3 * len(self.T), format="csr") - self.Pi
        BV = self.band.B_V
        NV = (self.G.T @ Ms @ N @ self.G + self.lam * (BV.T @ BV)).tocsc()
        fac = spd_factor(NV, self.backend)
        self.timings["factor_Lambda_V"] = time.perf_counter() - t
        return fac

    def extrapolate_vertex(self, f0) -> np.ndarray:
        r""":math:`\Lambda_V f^0 = \lambda (A_V^T A_V)^{-1} B_V^T f^0` (report 2.3.1).

        One solve with the sparse factor of :math:`A_V^T A_V` made once. ``f0`` is
        ``(|V^0|,)`` or a block of columns; returns band vertex values."""
        f0 = np.asarray(f0, dtype=np.float64)
        return self.lam * self._vertex_extrapolator.solve(self.band.B_V.T @ f0)

    @cached_property
    def _edge_extrapolator(self) -> dict:
        r"""Sparse LU of the regularised KKT matrix of report 2.3.2 (see
        :meth:`extrapolate_edge`)."""
        import scipy.sparse.linalg as spla

        t = time.perf_counter()
        k = len(self.T)
        n = self.normals
        # orthonormal tangent frame per tet: the constraint rows along n vanish identically
        # (both JG_C and M^-1 C_phi^T give tangential fields), so keep 2 rows per tet
        a = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
        e1 = np.cross(n, a)
        e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
        e2 = np.cross(n, e1)
        rows = np.repeat(np.arange(2 * k), 3)
        cols = (3 * np.repeat(np.arange(k), 2)[:, None] + np.arange(3)).reshape(-1)
        E = sp.csr_matrix((np.stack([e1, e2], axis=1).reshape(-1), (rows, cols)),
                          shape=(2 * k, 3 * k))
        JGC = iop.corner_rotated_gradient(self.V, self.T, n)
        W = sp.diags(1.0 / self.mass["M_T"]) @ self.C_phi.T
        BF = self.band.B_F
        nF, e0 = W.shape[1], BF.shape[0]
        A = sp.bmat([[E @ JGC, -(E @ W)], [BF, None]]).tocsr()
        K = iop.continuity(self.faces, self.T)
        LC = sp.block_diag([K.T @ sp.diags(self.mass["M_C"]) @ K,
                            sp.csr_matrix((nF, nF))]).tocsr()
        p, q = A.shape[1], A.shape[0]
        scale = float(abs(LC).max())
        reg = sp.block_diag([sp.csr_matrix((4 * k, 4 * k)),
                             self.edge_shift * scale * sp.eye(nF),
                             -self.edge_shift * scale * sp.eye(q)]).tocsc()
        KKT = sp.bmat([[LC, A.T], [A, None]]).tocsc()
        lu = spla.splu((KKT + reg).tocsc())
        self.timings["factor_Lambda_F"] = time.perf_counter() - t
        return {"KKT": KKT, "lu": lu, "p": p, "q": q, "k": k, "nF": nF, "e0": e0, "W": W}

    def extrapolate_edge(self, g0, *, steps: int = 3) -> np.ndarray:
        r""":math:`\Lambda_F g^0` (report 2.3.2): the face potential :math:`g^F` of the most
        continuous corner potential :math:`g^C` (minimising :math:`|\sqrt{M_C} K g^C|`) with
        :math:`JG_C g^C = M_T^{-1} C_\phi^T g^F` and :math:`B_F g^C = g^0`.

        Solved as one sparse KKT system :math:`[[L_C, A_F^T], [A_F, 0]]` (never forming the
        null-space basis ``R``), with the constraint rows of :math:`A_F` written in a tangent
        frame (their normal components vanish identically). The report's :math:`\tilde K` is
        singular on :math:`\ker C_\phi^T` (face potentials that produce no field) and the
        multipliers can be undetermined; the factor is of the KKT matrix plus
        ``edge_shift * |L_C|`` on the :math:`g^F` block and minus it on the multiplier block
        (quasi-definite), followed by ``steps`` steps of iterative refinement against the
        unshifted system. Only :math:`M_T^{-1} C_\phi^T g^F` is meaningful (``g^F`` itself is
        defined up to :math:`\ker C_\phi^T`); the tests check that this output matches the
        dense oracle and does not change with the shift.
        """
        ex = self._edge_extrapolator
        g0 = np.asarray(g0, dtype=np.float64)
        cols = g0.reshape(len(g0), -1)
        rhs = np.zeros((ex["p"] + ex["q"], cols.shape[1]))
        rhs[ex["p"] + 2 * ex["k"]:] = cols
        x = np.zeros_like(rhs)
        r = rhs.copy()
        for _ in range(max(1, steps)):
            x = x + ex["lu"].solve(r)
            r = rhs - ex["KKT"] @ x
        gF = x[4 * ex["k"]: ex["p"]]
        return gF[:, 0] if g0.ndim == 1 else gF

    # ---------------------------------------------------------------- projections
    def _normal(self, x: np.ndarray) -> np.ndarray:
        u = x.reshape(len(self.T), 3, -1)
        return (np.einsum("tc,tcj->tj", self.normals, u)[:, None, :]
                * self.normals[:, :, None]).reshape(x.shape)

    def _grad(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        MT = self.M
        Mx = MT[:, None] * x if x.ndim == 2 else MT * x
        scale = np.linalg.norm(abs(self.G_phi).T @ np.abs(Mx), axis=0)
        f = self._solve_grad.solve(self.G_phi.T @ Mx, scale=scale)
        return self.G_phi @ f, f

    def _rot(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = self._solve_rot.solve(self.C_phi @ x,
                                  scale=np.linalg.norm(abs(self.C_phi) @ np.abs(x), axis=0))
        w = (self.C_phi.T @ g) / (self.M if x.ndim == 1 else self.M[:, None])
        return w, g

    def project_harmonic_space(self, x: np.ndarray) -> np.ndarray:
        r""":math:`P_H x = x - P_{normal} x - P_{grad} x - P_{rot} x` (columns allowed)."""
        return x - self._normal(x) - self._grad(x)[0] - self._rot(x)[0]

    def _inner(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        MT = self.M
        return a.T @ (MT[:, None] * b if b.ndim == 2 else MT * b)

    # ---------------------------------------------------------------- harmonic space
    @cached_property
    def _kernel(self) -> dict:
        """Orthonormal basis of ker H2 (dimension d) and the Rayleigh-Ritz data of L_H."""
        t = time.perf_counter()
        k = len(self.T)
        m = self.samples or 2 * self.genus + 12
        rng = np.random.default_rng(self.seed)
        w = np.sqrt(self.M)
        X = np.zeros((3 * k, 0))
        input_norm = 0.0
        while True:
            # keep the samples already projected; add new ones up to m columns
            Z = rng.standard_normal((3 * k, m - X.shape[1]))
            input_norm = max(input_norm, float(np.linalg.norm(w[:, None] * Z, axis=0).max()))
            X = np.hstack([X, self.project_harmonic_space(Z)])
            # thin QR, then the SVD of the small R (a direct SVD of the tall matrix is ~30x
            # slower under threaded OpenBLAS)
            Qr, R = np.linalg.qr(w[:, None] * X)
            Ur, s, _ = np.linalg.svd(R)
            U = Qr @ Ur
            # rank relative to the size of the inputs, not of the outputs: when ker H2 = {0}
            # (genus 0) the projected samples are pure round-off and must count as zero. A
            # genuine direction keeps about sqrt(d / 2k) of a random input (>= 1e-4 here),
            # the projection error is ~1e-13
            tol = 1e-8 * input_norm
            d = int((s > tol).sum())
            if d < m or m >= self.max_samples:
                break
            m = min(2 * m, self.max_samples)
        if d >= m:
            raise TopologyError(
                f"ker H2 has dimension >= {m}: too large to span by sampling; use a thinner "
                "band (the crossing tets, tet_band's default) ")
        Q = U[:, :d] / w[:, None]                         # M_T-orthonormal basis
        LQ = self.L_H @ Q
        evals, evecs = np.linalg.eigh(Q.T @ LQ)
        self.timings["harmonic_space"] = time.perf_counter() - t
        return {"Q": Q, "dim": d, "evals": evals, "evecs": evecs,
                "sv_gap": float(s[d] / s[d - 1]) if 0 < d < len(s) else 0.0,
                "LQ_diag": np.einsum("ij,ij->j", Q, LQ)}

    @cached_property
    def _harmonic(self) -> np.ndarray:
        kern = self._kernel
        two_g = 2 * self.genus
        if kern["dim"] < two_g:
            raise TopologyError(f"ker H2 has dimension {kern['dim']} < 2g = {two_g}: the "
                                "band cannot carry the harmonic fields of S0")
        Q = kern["Q"]
        if self.harmonic_method == "rayleigh":
            H = Q @ kern["evecs"][:, :two_g]
        else:                                              # the report's column selection
            H = Q[:, np.argsort(kern["LQ_diag"])[:two_g]]
        return H

    def harmonic_basis(self) -> np.ndarray:
        """``(2g, k, 3)`` M_T-orthonormal harmonic fields on the band (a copy)."""
        H = self._harmonic
        return H.T.reshape(H.shape[1], len(self.T), 3).copy()

    def spectral_gap(self) -> float:
        r""":math:`\lambda_{2g+1} / \lambda_{2g}` of :math:`L_H` on :math:`\ker H_2` (inf when
        :math:`\dim\ker H_2 = 2g`; for genus 0 :math:`\lambda_1` itself is reported by
        :meth:`report`)."""
        ev, two_g = self._kernel["evals"], 2 * self.genus
        if len(ev) <= two_g:
            return float("inf")
        return float(ev[two_g] / ev[two_g - 1]) if two_g > 0 else float("inf")

    # ---------------------------------------------------------------- decomposition
    def _check_field(self, v) -> np.ndarray:
        k = len(self.T)
        arr = np.asarray(v)
        if arr.shape != (k, 3):
            raise ValueError(f"field must have shape ({k}, 3) (one vector per tet), got "
                             f"{arr.shape}")
        if arr.dtype == bool or not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
            raise ValueError(f"field must be real, got dtype {arr.dtype}")
        arr = np.array(arr, dtype=np.float64).reshape(-1)
        if not np.isfinite(arr).all():
            raise ValueError("field has NaN or inf")
        return arr

    def decompose(self, v) -> ImplicitDecomposition:
        """Decompose a tet field ``v`` ``(k, 3)``; see the module docstring."""
        x = self._check_field(v)
        H = self._harmonic
        t = time.perf_counter()
        nrm = self._normal(x)
        cf, f = self._grad(x)
        df, g = self._rot(x)
        coeffs = self._inner(H, x)
        h = H @ coeffs
        rem = x - nrm - cf - df - h
        self.timings["solve"] = time.perf_counter() - t
        parts = {"normal": nrm, "curl_free": cf, "div_free": df, "harmonic": h}
        nv = float(np.sqrt(self._inner(x, x))) or 1.0
        names = list(parts)
        ortho = {f"{a}.{b}": abs(float(self._inner(parts[a], parts[b]))) / nv ** 2
                 for i, a in enumerate(names) for b in names[i + 1:]}
        k = len(self.T)
        tangential = max(float(np.abs(self.perp @ p).max()) for p in (cf, df, h)) / max(
            float(np.abs(x).max()), 1e-300)
        kern = self._kernel
        top = self.band.topology
        report = {
            "tets": k, "vertices": len(self.V), "surface_vertices": len(self.band.V0),
            "surface_faces": len(self.band.F0),
            "band_betti": top["band_betti"], "surface_betti": top["surface_betti"],
            "betti": top["surface_betti"], "genus": self.genus,
            "expected_harmonic_dim": 2 * self.genus, "harmonic_dim": int(H.shape[1]),
            "ker_H2_dim": kern["dim"], "spectral_gap": self.spectral_gap(),
            "rayleigh_quotients": kern["evals"][: 2 * self.genus + 2].tolist(),
            "harmonic_method": self.harmonic_method, "metric": self.metric,
            "orthogonality_residual": max(ortho.values()), "orthogonality": ortho,
            # |v - (normal + curl-free + div-free + harmonic)| / |v|: the part of v in ker H2
            # beyond the 2g harmonic fields (zero when dim ker H2 = 2g)
            "reconstruction_residual": float(np.linalg.norm(x - nrm - cf - df - h)
                                             / max(np.linalg.norm(x), 1e-300)),
            "kernel_remainder": float(np.sqrt(self._inner(rem, rem))) / nv,
            "tangential_residual": tangential,
            "refinement_steps": {"grad": self._solve_grad.last_steps,
                                 "rot": self._solve_rot.last_steps},
            "backend": self._solve_grad.backend,
            "timings": dict(self.timings),
        }
        surf = self.band.surface
        face_tet = surf.face_tet
        surface = {name: p.reshape(k, 3)[face_tet] for name, p in parts.items()
                   if name != "normal"}
        surface["f0"] = surf.B_V @ f
        return ImplicitDecomposition(
            normal=nrm.reshape(k, 3), curl_free=cf.reshape(k, 3), div_free=df.reshape(k, 3),
            harmonic=h.reshape(k, 3), remainder=rem.reshape(k, 3), f=f, g=g,
            surface=surface, report=report)


def decompose_implicit(phi_or_band, v=None, **kwargs) -> ImplicitDecomposition:
    """Decompose ``v`` on a band (or on ``meshing.tet_band(phi)`` for a shape ``phi``).

    ``v`` is a ``(k, 3)`` tet field, a callable ``v(points)`` evaluated at tet centroids, or
    None (a random field, seed 0). Keywords go to :class:`ImplicitDecomposer`.
    """
    band = phi_or_band
    if not hasattr(band, "surface"):
        from meshing import tet_band

        band = tet_band(phi_or_band)
    dcp = ImplicitDecomposer(band, **kwargs)
    if v is None:
        v = np.random.default_rng(0).standard_normal((len(band.T), 3))
    elif callable(v):
        v = np.asarray(v(band.V[band.T].mean(axis=1)), dtype=np.float64)
    return dcp.decompose(v)

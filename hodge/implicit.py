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
  iterative refinement that converges to the solution of least diagonally weighted norm: the
  shift, :data:`RANGE_SHIFT`, changes no output); on large bands the block solves with
  :math:`L_F` run on the extracted factor by a compiled substitution
  (:data:`COMPILED_ROT_SOLVES`), 2-3x faster than CHOLMOD's for the sampled blocks.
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

The decomposition is an instance of the projection core (:mod:`dec.projection`): the inner
product (``weights``: ``"volume"``, the report's :math:`M_T`, or ``"surface"``, the level-set
area per tet; the old keyword ``metric=`` still works), the ranges (normal, curl-free,
divergence-free) and the harmonic space, with a certificate that can fail:

* the core's generic count of supplied directions orthogonal to every range;
* the **Rayleigh count**: the number of eigenvalues :math:`\lambda_i` of :math:`L_H` on
  :math:`\ker H_2` (Rayleigh quotients against the tet volumes :math:`M_T`) with
  :math:`\lambda_i h^2 <` :data:`RAYLEIGH_THRESHOLD`, ``h`` the band spacing, against
  :math:`2g` from gudhi. Harmonic fields are smooth (:math:`\lambda = O(1/L^2)`), the extra
  modes of :math:`\ker H_2` live on the grid scale (:math:`\lambda = O(1/h^2)`): measured on
  the built-in shapes at three resolutions each, both weights, :math:`\lambda h^2 \le 3.0`
  for the harmonic modes and :math:`\ge 9.3` for the others;
* the **second discretisation**: principal cosines between the harmonic fields restricted to
  the level-set mesh :math:`\mathcal{M}^0` and the explicit harmonic basis of
  :math:`\mathcal{M}^0` (:class:`hodge.Decomposer`), at least :data:`COSINE_MIN`
  (measured 0.96-0.98 with volume weights, 0.999 with surface weights);
* the band and the level set have the same Betti numbers (homotopy check).
"""

from __future__ import annotations

import time
import warnings
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from dec import TopologyError, kernels
from dec._validate import as_field, as_int, as_real
from dec.geometry import TINY, tangent_frames, triangle_areas
from dec.pages import small_pages
from dec.projection import (
    Check,
    HarmonicSpace,
    HodgeDecomposer,
    HodgeDecomposition,
    InnerProduct,
    OperatorRange,
    PointwiseRange,
)
from dec.solvers import PSDSolver, lu_factor, spd_factor
from hodge import implicit_operators as iop

__all__ = ["COSINE_MIN", "COSINE_MIN_VOLUME", "RAYLEIGH_THRESHOLD", "SURFACE_FLOOR", "WEIGHTS",
           "ImplicitDecomposer", "ImplicitDecomposition", "decompose_implicit", "ker_B_V_dim"]

#: Extents of the band's coordinates accepted (lengths^6 and their sums stay in float64).
IMPLICIT_EXTENT = (1e-40, 1e40)
#: Inner products of the implicit decomposition (``weights=``).
WEIGHTS = ("volume", "surface")
#: A mode of ker H2 counts as harmonic when its L_H Rayleigh quotient (against tet volumes)
#: times the squared band spacing is below this (harmonic <= 3.0, grid modes >= 9.3 measured).
RAYLEIGH_THRESHOLD = 6.0
#: Smallest principal cosine accepted against the explicit harmonic basis on M0 with the
#: default surface weights (measured 0.9987-0.9997 on the built-in shapes), and with the
#: report's volume weights, whose parts do not converge (measured 0.961-0.976).
COSINE_MIN, COSINE_MIN_VOLUME = 0.99, 0.9
#: The cross-check against the explicit basis on M0 runs by default up to this many faces.
CROSS_CHECK_MAX_FACES = 50_000
#: Default number of random samples beyond 2g used to span ker H2, and the largest count.
EXTRA_SAMPLES, MAX_SAMPLES = 12, 400
#: Smallest number of samples added per sampling round when the previous ones were all
#: independent, and the samples kept beyond dim ker H2 (oversampling: the smallest singular
#: value of the d-dimensional part of m random samples grows like sqrt(m) - sqrt(d), and
#: the solver error of the samples is amplified by its inverse).
SAMPLE_STEP, SAMPLE_MARGIN = 8, 6
#: Rank tolerance of the projected samples, relative to the size of the inputs.
SAMPLE_RANK_TOL = 1e-8
#: Relative residual at which the refinement of the sampling solves stops (below PSDSolver's
#: rtol of 1e-12, above its round-off floor of about 2e-14 on the built-in bands).
SAMPLE_TARGET = 1e-13
#: Relative shift of the two range factors (PSDSolver's ``shift``; its default is 1e-10).
#: Refinement multiplies the error along an eigenvalue ``mu`` of the Jacobi-scaled matrix by
#: ``shift / (mu + shift)`` per step: on the wireframe at 3e5 tets the divergence-free
#: residuals after one, two, three steps are 2.6e-8, 1.1e-11, 3.3e-14 with 1e-10 and 2.6e-10,
#: 3.3e-14 with 1e-12 (the round-off floor), so every block solve of L_F takes one step
#: fewer (3 instead of 4, 2 instead of 3 for the samples: the largest single cost of the
#: harmonic space). The shift changes no output (tests/test_implicit.py).
RANGE_SHIFT = 1e-12
#: Relative shift of the curl-free factor (L_phi), smaller than RANGE_SHIFT: one refinement
#: step then leaves a residual of about 2.4e-14 (2.4e-12 with 1e-12; the wireframe at 1e6
#: tets), below SAMPLE_TARGET, so every sample of ker H2 takes one L_phi solve instead of
#: two. L_phi (kernel span(1, phi)) factors with shifts down to 1e-16 on that band, so
#: 1e-14 is two orders of magnitude from a failed factorisation; L_F is not shifted this
#: far (it failed at 1e-16 and takes two steps for the samples at 1e-14 as at 1e-12). The
#: kernel round-off of the potential f grows like eps / shift (it moves f by a constant
#: and a multiple of phi, which no part sees); tests/test_implicit.py checks that the
#: parts do not change.
GRAD_SHIFT = 1e-14
#: Solve with L_F by the compiled block solve (dec.kernels.llt_solve) instead of CHOLMOD's
#: supernodal one: the samples of ker H2 are solved 9-20 columns at a time (the rounds of the
#: 1e6-tet wireframe), where it takes 0.06-0.11 s per column against CHOLMOD's 0.12 s at any
#: width (0.037 s for 65 columns); one column is 2.8x slower (0.69 s against 0.25 s, about
#: 0.6 s more for a single field's refinement steps). L_phi keeps CHOLMOD's solves (0.022 s
#: per column: the compiled solve does not gain there).
COMPILED_ROT_SOLVES = True
#: ... on bands of at least this many interior faces (about 1.6e5 tets): below, the
#: sampling's solves are a small part of the time, and loading numba and its kernels costs
#: 0.2-0.5 s per process (the demo's band has 2e4 faces).
COMPILED_ROT_MIN_FACES = 1 << 18
#: Floor of the surface weights, relative to the mean level-set area per tet: a tet that the
#: level set barely cuts (a corner within 1e-3 h of a grid vertex holds ~1e-7 of the mean
#: area) would make the two Laplacians as ill-conditioned as its area is small (refinement
#: then stalls at 1.4e-12); with the floor the weights span at most 1 / SURFACE_FLOOR.
SURFACE_FLOOR = 1e-3


def ker_B_V_dim(band) -> int:
    r""":math:`\dim\ker B_V` of a band, exactly, without a rank computation.

    Row ``i`` of :math:`B_V` is :math:`(1 - t) f_a + t f_b` on the crossing edge ``(a, b)``;
    on a connected set of crossing edges these equations fix ``f`` up to one factor (and
    :math:`\phi`, nonzero off the level, is a solution), and a vertex on no crossing edge is
    free. So :math:`\dim\ker B_V` is the number of connected components of the graph of
    band vertices and crossing edges: one per level-set component on a band of crossing
    tets (every vertex of a crossing tet lies on a crossing edge), more on a band with
    rings, a width or a whole user mesh."""
    from scipy.sparse.csgraph import connected_components

    n = band.surface.B_V.shape[1]
    E = band.surface.vertex_edge
    graph = sp.csr_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n))
    return int(connected_components(graph, directed=False)[0])


def _sample_increment(m: int) -> int:
    """Samples added to ``m`` that were all independent: half of them, at least
    :data:`SAMPLE_STEP`. A round's block solve with the compiled L_F factor costs a fixed
    part (two passes over the factor) plus a little per column: on the 1e6-tet wireframe
    about 0.85 s + 0.024 s per column and refinement step, so few wide rounds beat many
    narrow ones (dim ker H2 = 54 there: 18, 27, 40, 60 samples in four rounds instead of 18,
    26, 34, 42, 52, 65 in six), while doubling would solve more columns than needed (72)."""
    return max(SAMPLE_STEP, m // 2)


def _times_blocks(blocks: list, coef: np.ndarray, rows: int = 1 << 16) -> np.ndarray:
    """``np.hstack(blocks) @ coef`` without the concatenated array: row block by row block,
    the blocks' rows side by side in a small buffer, then one GEMM into the result."""
    n = blocks[0].shape[0]
    out = np.empty((n, coef.shape[1]))
    if len(blocks) == 1:
        return np.matmul(blocks[0], coef, out=out)
    buf = np.empty((min(rows, n), sum(B.shape[1] for B in blocks)))
    for r0 in range(0, n, rows):
        r1 = min(r0 + rows, n)
        src = buf[: r1 - r0]
        np.concatenate([B[r0:r1] for B in blocks], axis=1, out=src)
        np.matmul(src, coef, out=out[r0:r1])
    return out


class _Buffers:
    """Work arrays reused from one sampling round to the next (the first round is the
    widest): at 1e6 tets each round's right-hand sides, solutions and residuals are
    0.1-0.4 GB each, and memory freed and allocated again seconds later is fresh memory
    (2-3 s per GB to touch here, where freed pages go back to the virtual machine's host)."""

    def __init__(self) -> None:
        self._store: dict = {}

    def get(self, key, rows: int, cols: int) -> np.ndarray:
        buf = self._store.get(key)
        if buf is None or buf.size < rows * cols:
            buf = self._store[key] = np.empty(rows * cols)
        return buf[: rows * cols].reshape(rows, cols)


class _KernelData(dict):
    """The Rayleigh-Ritz data of ker H2 (a dict); ``"Q"``, the M-orthonormal basis of
    the whole kernel, is made by ``make_basis`` on first access (the decomposition never
    needs it)."""

    def __init__(self, data: dict, make_basis) -> None:
        super().__init__(data)
        self._make_basis = make_basis

    def __missing__(self, key):
        if key != "Q":
            raise KeyError(key)
        self["Q"] = Q = self._make_basis()
        return Q


def _check_crossing_band(band, surface_components: int) -> int:
    r""":func:`ker_B_V_dim`, refusing a band where it exceeds the number of level-set
    components (the sparse reformulation of the module docstring needs
    :math:`\ker B_V = \operatorname{span}(\phi)` per component)."""
    t = band.surface.vertex_t
    on_level = np.nonzero((t <= 0) | (t >= 1))[0]
    if on_level.size:
        # a band vertex with phi exactly at the level: its row of B_V pins f there instead
        # of tying its edge's two ends, so the component count is not dim ker B_V
        a, b = band.surface.vertex_edge[on_level[0]]
        raise ValueError(f"{on_level.size} level-set vertices sit exactly on band vertices "
                         f"(first on the edge {int(a)}-{int(b)}: phi equals the level "
                         "there); snap the values (band_from_arrays(..., snap=True), or "
                         "tet_band's default snapping)")
    dim = ker_B_V_dim(band)
    if dim != surface_components:
        n = band.surface.B_V.shape[1]
        E = band.surface.vertex_edge
        lonely = int(n - np.count_nonzero(np.bincount(E.ravel(), minlength=n)))
        raise ValueError(
            f"dim ker B_V = {dim}, but the level set has {surface_components} component(s): "
            f"{lonely} band vertices lie on no crossing edge (a band with rings, a width, or "
            "a whole tet mesh). The sparse implicit decomposition holds on bands of "
            "crossing tets only (Im(G_phi Lambda_V) = Im(G_phi) needs ker B_V = span(phi) "
            "per component); use tet_band(..., rings=0, width=None) or "
            "band_from_arrays(..., rings=0)")
    return dim


class ImplicitDecomposition(HodgeDecomposition):
    """Parts on the band (``(k, 3)`` tet fields: ``normal``, ``curl_free``, ``div_free``,
    ``harmonic``, ``remainder``), potentials ``f`` (band vertices) and ``g`` (interior
    faces), their restriction to the level-set mesh (``surface``: ``(m0, 3)`` face fields and
    ``f0``) and the :class:`dec.projection.HodgeReport`."""

    def __init__(self, parts, potentials, remainder, report, surface) -> None:
        super().__init__(parts, potentials, remainder, report)
        self.surface = surface


class ImplicitDecomposer(HodgeDecomposer):
    """Operators, factorisations and the harmonic basis of one band, reused for every field.

    Parameters
    ----------
    band : meshing.Band
        A band whose topology check passed (it is re-checked here).
    harmonic : {"rayleigh", "report"}
        Basis-independent Rayleigh selection (default) or the report's column selection. The
        report's selection depends on the sampled basis of ker H2 and its principal cosines
        against the explicit harmonic basis on M0 are 0.5-0.7 on the built-in bands, so its
        certificate FAILs there (the cross-check is doing its job).
    samples : int, optional
        Number of random fields used to span ``ker H2`` (default ``2g + 12``; while they
        are all independent, grown by half, at least :data:`SAMPLE_STEP`; then topped up
        to ``dim ker H2 +`` :data:`SAMPLE_MARGIN`; at most ``max_samples``).
    seed : int
        Seed of those random fields (the spanned space does not depend on it).
    backend : str, optional
        Sparse Cholesky backend.
    lam : float, default 1.0
        The weight :math:`\\lambda` of the level-set term in :math:`\\Lambda_V` (report 2.3.1).
    edge_shift : float, default 1e-10
        Relative shift of the KKT factor behind :meth:`extrapolate_edge`.
    weights : {"surface", "volume"}, default "surface"
        Inner product of the projections: the level-set area in each tet (a quadrature of
        :math:`\\int_{S_0}`; the default, because it converges at O(h) under refinement), or
        the report's :math:`M_T` (tet volumes), whose parts do not converge
        (docs/implicit.md). ``metric=`` is the former name of this keyword and still works.
    remainder : {"curl_free", "separate"}, default "curl_free"
        Where the part of ``v`` in :math:`\\ker H_2` outside the harmonic space goes. Its
        modes are grid-scale fields whose restriction to :math:`\\mathcal{M}^0` is a
        gradient (measured: their M0 curl vanishes to 1e-11), M-orthogonal to every other
        part; by default they join the curl-free part, so the four parts sum to ``v``
        (``result.remainder`` is then zero). ``"separate"`` returns them as
        ``result.remainder``. Their size is ``report["kernel_remainder"]`` either way; they
        are never called harmonic.
    cross_check : bool, optional
        Compare the harmonic space with the explicit one on the level-set mesh (principal
        cosines, in the certificate). Default: when the level-set mesh has at most
        :data:`CROSS_CHECK_MAX_FACES` faces.
    """

    kind = "implicit"
    harmonic_from = "projection"

    def __init__(self, band, *, harmonic: str = "rayleigh", samples: int | None = None,
                 max_samples: int = MAX_SAMPLES, seed: int = 0, backend: str | None = None,
                 lam: float = 1.0, edge_shift: float = 1e-10, weights: str | None = None,
                 metric: str | None = None, cross_check: bool | None = None,
                 remainder: str = "curl_free") -> None:
        # the operators are some 2 GB of new arrays at 1e6 tets: made with small pages, as
        # the core makes its factors, samples and parts (dec.pages: NumPy's huge-page advice
        # makes the kernel compact memory on their first touch)
        with small_pages():
            self._setup(band, harmonic=harmonic, samples=samples, max_samples=max_samples,
                        seed=seed, backend=backend, lam=lam, edge_shift=edge_shift,
                        weights=weights, metric=metric, cross_check=cross_check,
                        remainder=remainder)

    def _setup(self, band, *, harmonic, samples, max_samples, seed, backend, lam, edge_shift,
               weights, metric, cross_check, remainder) -> None:
        if harmonic not in ("rayleigh", "report"):
            raise ValueError(f"harmonic must be 'rayleigh' or 'report', got {harmonic!r}")
        if weights is not None and metric is not None and weights != metric:
            raise ValueError(f"weights={weights!r} and metric={metric!r} disagree; metric is "
                             "the former name of weights: pass one")
        weights = weights or metric or "surface"
        if remainder not in ("curl_free", "separate"):
            raise ValueError(f"remainder must be 'curl_free' or 'separate', got {remainder!r}")
        self.remainder_part = "curl_free" if remainder == "curl_free" else None
        t0 = time.perf_counter()
        extent = float(np.max(np.ptp(band.V, axis=0))) if len(band.V) else 0.0
        if not IMPLICIT_EXTENT[0] <= extent <= IMPLICIT_EXTENT[1]:
            # tet volumes are cubes of lengths and the Gram sums their squares: past this the
            # float64 products overflow or vanish (the explicit decomposition rescales
            # internally; the band's operators are not rescaled yet)
            raise ValueError(f"the band's extent is {extent:.3g}; the implicit decomposition "
                             f"needs coordinates of extent {IMPLICIT_EXTENT[0]:.0e} .. "
                             f"{IMPLICIT_EXTENT[1]:.0e}: rescale the shape (the parts do not "
                             "depend on the unit of length)")
        self.band = band
        top = band.check_topology()
        if top["genus"] is None:
            raise TopologyError("the level-set mesh is not a closed orientable surface")
        self.genus = int(top["genus"])
        self.harmonic_method = harmonic
        max_samples = as_int("max_samples", max_samples, 1)
        if samples is not None:
            samples = as_int("samples", samples, 1, max_samples,
                             why="fields spanning ker H2, at most max_samples")
        seed = as_int("seed", seed, 0)
        if cross_check is not None and not isinstance(cross_check, (bool, np.bool_)):
            raise ValueError(f"cross_check must be True, False or None, got {cross_check!r}")
        self.samples, self.max_samples, self.seed = samples, max_samples, seed
        self.backend = backend
        self.lam = as_real("lam", lam, positive=True)
        self.edge_shift = as_real("edge_shift", edge_shift, positive=True)
        self.cross_check = cross_check
        V, T, values = band.V, band.T, band.values - band.level
        self.V, self.T, self.values = V, T, values
        k = len(T)
        sc = band.complex
        grads = iop.tet_gradients(V, T)        # once, for the normals and G
        self.normals = iop.level_set_normals(V, T, values, gradients=grads)
        self.ker_B_V_dim = _check_crossing_band(band, int(top["surface_betti"][0]))
        self.faces = iop.interior_faces(sc, V)
        self.mass = iop.masses(V, T, self.faces)
        self.G = iop.gradient_3d(V, T, len(V), gradients=grads)
        self.G_phi = iop.projected_gradient(V, T, len(V), self.normals, gradients=grads)
        del grads
        self.C_phi, self.tau = iop.tangential_curl(self.faces, V, values, k)
        self.C_3 = iop.curl_3d(self.faces, k)
        self.perp = iop.normal_operator(self.normals)
        self.weights = self.metric = weights
        self.M = self._metric_weights(weights)
        self.timings = {"operators": time.perf_counter() - t0}

    def _metric_weights(self, weights: str) -> np.ndarray:
        r"""Diagonal (``3|T|``) of the inner product of the decomposition: ``"volume"`` is the
        report's :math:`M_T` (tet volumes); ``"surface"`` weights each tet by the area
        :math:`A_t` of the level-set mesh :math:`\mathcal{M}^0` inside it, a quadrature of the
        surface :math:`L^2` product :math:`\int_{S_0} u \cdot v`, plus a floor:
        :math:`w_t = A_t + \eta \bar A` with :math:`\eta` = :data:`SURFACE_FLOOR` and
        :math:`\bar A` the mean area (bounded conditioning when the level set only grazes a
        tet; the floor changes the measured errors on M0 by < 1 % of their size)."""
        if weights == "volume":
            return self.mass["M_T"]
        if weights != "surface":
            raise ValueError(f"weights (metric) must be 'volume' or 'surface', got {weights!r}")
        surf = self.band.surface
        area = triangle_areas(surf.V0, surf.F0)
        w = np.bincount(surf.face_tet, weights=area, minlength=len(self.T))
        return np.repeat(w + SURFACE_FLOOR * float(w.mean()), 3)

    # ---------------------------------------------------------------- discretisation
    def _build_inner_product(self) -> InnerProduct:
        name = {"volume": "tet volumes M_T (report 2.3)",
                "surface": "level-set area per tet"}[self.weights]
        return InnerProduct(self.M, name=name)

    def _normal(self, x: np.ndarray) -> np.ndarray:
        u = x.reshape(len(self.T), 3, -1)
        return (np.einsum("tc,tcj->tj", self.normals, u)[:, None, :]
                * self.normals[:, :, None]).reshape(x.shape)

    def _build_ranges(self):
        ip, backend = self.inner_product, self.backend

        def psd(N, shift=None, compiled=False):
            # the CSR normal matrix itself (PSDSolver keeps it for its residuals; a CSC copy
            # of it is made only for the factor, and dropped)
            return PSDSolver(N, shift=RANGE_SHIFT if shift is None else shift,
                             backend=backend, compiled=compiled)

        # W = M^-1 C_phi^T: the transpose with its rows scaled in place, and L_F = C_phi W
        # (one sparse product; diag @ C^T and C @ diag @ C^T were two more at 1e6 tets)
        W = self.C_phi.T.tocsr()
        W.data *= np.repeat(1.0 / self.M, np.diff(W.indptr))
        return [
            PointwiseRange("normal", self._normal),
            OperatorRange("curl_free", self.G_phi, inner=ip,
                          solver=lambda N: psd(N, GRAD_SHIFT), potential="f",
                          residual_scale=True, timings=self.timings,
                          timing_key="factor_grad"),
            OperatorRange("div_free", W, adjoint=self.C_phi,
                          normal_matrix=(self.C_phi @ W).tocsr(), inner=ip,
                          solver=lambda N: psd(N, compiled=COMPILED_ROT_SOLVES and
                                               N.shape[0] >= COMPILED_ROT_MIN_FACES),
                          potential="g", residual_scale=True,
                          timings=self.timings, timing_key="factor_rot"),
        ]

    @cached_property
    def Pi(self) -> sp.csr_matrix:
        r""":math:`\Pi_\phi` (``3|T| x 3|T|``, blocks :math:`I - n_t n_t^T`), made on first use
        (only the vertex extrapolator needs it; :math:`G_\phi` is written directly)."""
        return iop.projector(self.normals)

    _solve_grad = property(lambda self: self.range_solver("curl_free"), doc="L_phi solver.")
    _solve_rot = property(lambda self: self.range_solver("div_free"), doc="L_F solver.")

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
        t = time.perf_counter()
        k = len(self.T)
        n = self.normals
        # orthonormal tangent frame per tet: the constraint rows along n vanish identically
        # (both JG_C and M^-1 C_phi^T give tangential fields), so keep 2 rows per tet
        frame = tangent_frames(n)                          # (k, 2, 3): e1, e2 per tet
        rows = np.repeat(np.arange(2 * k), 3)
        cols = (3 * np.repeat(np.arange(k), 2)[:, None] + np.arange(3)).reshape(-1)
        E = sp.csr_matrix((frame.reshape(-1), (rows, cols)),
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
        lu = lu_factor((KKT + reg).tocsc())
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
    def project_harmonic_space(self, x: np.ndarray) -> np.ndarray:
        r""":math:`P_H x = x - P_{normal} x - P_{grad} x - P_{rot} x` (columns allowed)."""
        return self.core.complement(x)

    # ---------------------------------------------------------------- harmonic space
    @cached_property
    def _kernel(self) -> dict:
        r"""Rayleigh-Ritz of :math:`L_H` on all of ker H2 (dimension d) and the 2g harmonic
        fields; the M-orthonormal basis ``Q`` of ker H2 is formed only when asked for.

        Random fields are projected onto ker H2 by :meth:`_sample_span`. With ``X`` the
        ``m`` samples and ``C`` (``m x d``) from the eigenvectors of their Gram matrix (then
        a Cholesky orthonormalisation), :math:`Q = X C`. Nothing tall is formed from ``Q``:
        the Rayleigh-Ritz matrices are :math:`C^T (X^T L_H X) C` and
        :math:`C^T (X^T M_T X) C` (:meth:`_rayleigh_matrices` on the samples), and the
        harmonic fields are ``X`` times the ``m x 2g`` coefficients of the selected modes.
        At 1e6 tets forming ``Q`` (3e6 x 54) cost 5 s; the products with the 65 samples
        instead of 54 columns cost less. ``Q`` (``kern["Q"]``, for tests and callers that
        want the whole kernel) is made on first access from the same samples, drawn again
        (same seed, same rounds)."""
        t = time.perf_counter()
        blocks, gram, s, V_, d = self._sample_span()
        for r in self.core.ranges:             # the sampling's wide work arrays (0.3 GB at 1e6)
            if isinstance(r, OperatorRange) and r.factored and hasattr(r.solver, "release_work"):
                r.solver.release_work()
        k = len(self.T)
        two_g = 2 * self.genus
        sw = np.sqrt(self.M)
        if d:
            # C from the eigenvectors, orthonormalised by the Cholesky factor of
            # C^T (Y^T Y) C (the d x d Gram matrix of Y C, from the exact Gram matrix of the
            # samples): Q = X C is M-orthonormal to about 1e-12 (the eigenvectors' error),
            # which moves the Ritz values by as little relative to themselves; the core
            # M-orthonormalises the harmonic basis it is handed (2g columns)
            C = V_[:, :d] / s[:d]
            R = np.linalg.cholesky(C.T @ gram @ C)
            C = C @ sla.solve_triangular(R, np.eye(d), lower=True).T
        else:
            C = np.zeros((gram.shape[0], 0))
        # the samples stay in their rounds' blocks, in the scaled coordinates Y = M^(1/2) X:
        # the Rayleigh-Ritz products read them row block by row block (no 3k x m copy side
        # by side, which at 1e6 tets was 1.6 GB of fresh memory and 4 s)
        if d:
            SL, SM = self._rayleigh_matrices(blocks, divide=sw)
            QLQ, MQ = C.T @ SL @ C, C.T @ SM @ C
            QLQ, MQ = 0.5 * (QLQ + QLQ.T), 0.5 * (MQ + MQ.T)
        else:
            QLQ = MQ = np.zeros((0, 0))
        evals, evecs = np.linalg.eigh(QLQ)
        LQ_diag = np.diag(QLQ).copy()
        H = None
        if two_g <= d:
            # the harmonic fields: the 2g lowest Ritz vectors (Rayleigh), or the report's 2g
            # columns of Q with the lowest h^T L_H h, as coefficients of the samples
            cols = evecs[:, :two_g] if self.harmonic_method == "rayleigh" else \
                np.eye(d)[:, np.argsort(LQ_diag)[:two_g]]
            H = _times_blocks(blocks, C @ cols)
            H /= sw[:, None]
        del blocks
        # Rayleigh quotients against the tet volumes, scaled by h^2 (the certificate's count)
        if d:
            rho = sla.eigh(QLQ, MQ, eigvals_only=True)
            rho = rho * float(self.band.spacing) ** 2
        else:
            rho = np.zeros(0)
        self.timings["harmonic_space"] = time.perf_counter() - t

        def basis() -> np.ndarray:
            if not d:
                return np.zeros((3 * k, 0))
            Qb = _times_blocks(self._sample_span()[0], C)
            Qb /= sw[:, None]
            return Qb

        return _KernelData({"dim": d, "evals": evals, "evecs": evecs, "rho": rho,
                            "sv_gap": float(s[d] / s[d - 1]) if 0 < d < len(s) else 0.0,
                            "LQ_diag": LQ_diag, "H": H, "C": C}, basis)

    def _sample_span(self):
        r"""Random fields ``Z`` projected onto ker H2 by :meth:`_sample_kernel`, in rounds
        (the first of ``samples`` columns, then growing by :func:`_sample_increment` while
        the rank ``d`` equals their number, then topped up to ``d +`` :data:`SAMPLE_MARGIN`;
        at most ``max_samples``). Everything tall is kept in the scaled coordinates
        :math:`Y = M^{1/2} P_H Z`, so that the Gram matrix :math:`Y^T Y` is grown block by
        block with GEMMs and no weighted copies. Returns the blocks of ``Y`` (one per
        round), the Gram matrix, its singular values ``s`` (descending) and eigenvectors,
        and ``d``."""
        k = len(self.T)
        m = self.samples or 2 * self.genus + EXTRA_SAMPLES
        rng = np.random.default_rng(self.seed)
        sw = np.sqrt(self.M)
        blocks: list[np.ndarray] = []                     # Y = M^(1/2) P_H Z, by round
        gram = np.zeros((0, 0))                           # Y^T Y, grown block by block
        have, input_norm = 0, 0.0
        buffers = _Buffers()                              # reused by every round
        while True:
            # uniform entries: any continuous distribution spans ker H2 with probability 1,
            # and these are 3x cheaper to draw than normal ones (1e8 of them at 1e6 tets)
            Z = rng.random((3 * k, m - have))
            Z -= 0.5
            input_norm = max(input_norm, float(np.sqrt(
                np.einsum("ij,ij,i->j", Z, Z, self.M)).max()))
            Y = self._sample_kernel(Z, buffers=buffers)
            del Z
            Y *= sw[:, None]
            if blocks:
                cross = np.vstack([B.T @ Y for B in blocks])
                gram = np.block([[gram, cross], [cross.T, Y.T @ Y]])
            else:
                gram = Y.T @ Y
            blocks.append(Y)
            have = m
            del Y
            # singular values of M^(1/2) X from its small Gram matrix (GEMMs instead of a
            # QR of the tall matrix: 7.8 s -> < 1 s on the wireframe's 9.7e4 x 72 samples);
            # the genuine directions keep about sqrt(d / 2k) of a random input (>= 1e-4
            # here), the projection error is ~1e-13: squares 1e-8 and 1e-26 against the
            # Gram matrix's round-off ~1e-20, so squaring loses nothing that decides d
            ev, V_ = np.linalg.eigh(0.5 * (gram + gram.T))
            ev, V_ = ev[::-1], V_[:, ::-1]
            s = np.sqrt(np.clip(ev, 0.0, None))
            # rank relative to the size of the inputs, not of the outputs: when ker H2 = {0}
            # (genus 0) the projected samples are pure round-off and must count as zero
            tol = SAMPLE_RANK_TOL * input_norm
            d = int((s > tol).sum())
            if d <= m - SAMPLE_MARGIN or m >= self.max_samples:
                break
            # d < m: d is known, top up to d + SAMPLE_MARGIN; d == m: grow by half
            m = min(d + SAMPLE_MARGIN if d < m else m + _sample_increment(m),
                    self.max_samples)
        if d >= m:
            raise TopologyError(
                f"ker H2 has dimension >= {m}: too large to span by sampling; use a thinner "
                "band (the crossing tets, tet_band's default) ")
        return blocks, gram, s, V_, d

    def _rayleigh_matrices(self, Q, rows: int = 1 << 18, divide: np.ndarray | None = None):
        r""":math:`Q^T L_H Q` and :math:`Q^T M_T Q` from the factors of
        :math:`L_H = D^T M_V^{-1} D + C_3^T M_{F^i}^{-1} C_3` (:math:`D = G^T M_T`), the
        tall products taken over blocks of ``rows`` rows (at 1e6 tets :math:`C_3 Q` alone
        is 6e6 x 65 for the 65 samples: 3.1 GB). Every Gram sum is written :math:`B^T B` of
        one weighted block, which numpy computes as a symmetric rank-k update (4x faster
        than the general product with a weighted copy, measured).

        ``Q`` is an array or a list of blocks of columns (the sampling rounds), never put
        side by side: each row block of the result is assembled from them; with ``divide``
        the columns are ``blocks / divide[:, None]`` (the samples are kept scaled by
        :math:`M^{1/2}`)."""
        blocks = Q if isinstance(Q, list) else [np.asarray(Q)]
        widths = [B.shape[1] for B in blocks]
        d, n = sum(widths), blocks[0].shape[0]
        MT = self.mass["M_T"]
        sMT = np.sqrt(MT)
        inv = None if divide is None else 1.0 / divide
        MQ = np.zeros((d, d))
        DQ = np.zeros((self.G.shape[1], d))
        buf = np.empty((min(rows, n), d))
        for s0 in range(0, n, rows):
            s1 = min(s0 + rows, n)
            blk = buf[: s1 - s0]
            if len(blocks) == 1:
                blk[...] = blocks[0][s0:s1]
            else:
                np.concatenate([B[s0:s1] for B in blocks], axis=1, out=blk)
            w = sMT[s0:s1] if inv is None else sMT[s0:s1] * inv[s0:s1]
            blk *= w[:, None]
            MQ += blk.T @ blk
            blk *= sMT[s0:s1, None]
            DQ += self.G[s0:s1].T @ blk            # D Q, D = G^T M_T
        del blk, buf
        DQ /= np.sqrt(self.mass["M_V"])[:, None]
        QLQ = DQ.T @ DQ
        del DQ
        swF = np.repeat(1.0 / np.sqrt(self.mass["M_Fi"]), 3)
        nF = self.C_3.shape[0]
        buf = np.empty((min(rows, nF), d))
        src_buf = None
        for s0 in range(0, nF, rows):
            s1 = min(s0 + rows, nF)
            Cb = self.C_3[s0:s1]
            if np.shares_memory(Cb.data, self.C_3.data) or \
                    np.shares_memory(Cb.indices, self.C_3.indices):
                Cb = Cb.copy()
            X = buf[: s1 - s0]
            if Cb.nnz == 0:
                continue
            if inv is not None:                # C_3 diag(1 / divide), on the row block's copy
                Cb.data *= inv[Cb.indices]
            # a row block of C_3 reads a narrow range of tets (faces and tets are numbered
            # along the grid: about 0.6 of the block's rows at 3e5 tets), so the rows
            # j0:j1 of the blocks are put side by side and multiplied at once (one wide
            # product instead of one narrow product per sampling round)
            j0, j1 = int(Cb.indices.min()), int(Cb.indices.max()) + 1
            if len(blocks) == 1:
                X[...] = Cb @ blocks[0]
            elif j1 - j0 <= 2 * rows:
                if src_buf is None:
                    src_buf = np.empty((min(2 * rows, n), d))
                src = src_buf[: j1 - j0]
                np.concatenate([B[j0:j1] for B in blocks], axis=1, out=src)
                local = sp.csr_matrix((Cb.data, Cb.indices - j0, Cb.indptr),
                                      shape=(s1 - s0, j1 - j0))
                kernels.sparse_combine(local, src, X)
            else:                              # no locality: one product per round's block
                c0 = 0
                for B, w in zip(blocks, widths, strict=True):
                    X[:, c0:c0 + w] = Cb @ B
                    c0 += w
            X *= swF[s0:s1, None]
            QLQ += X.T @ X
        return 0.5 * (QLQ + QLQ.T), 0.5 * (MQ + MQ.T)

    def _abs_adjoint(self, r) -> sp.csr_matrix:
        """``|A^T M|`` of an operator range (the size of its right-hand sides before
        cancellation, for the solver's residual test), made once per range."""
        cache = self.__dict__.setdefault("_abs_adjoints", {})
        if r.name not in cache:
            cache[r.name] = abs(r.adjoint).tocsr()
        return cache[r.name]

    def _sample_kernel(self, Z: np.ndarray, scaled: bool = False,
                       buffers: _Buffers | None = None) -> np.ndarray:
        r""":math:`P_H Z` for a block of columns, computed in place (``Z`` is overwritten
        and returned): ``Z`` minus its curl-free and divergence-free projections, then
        projected onto the tangent planes. The last step removes the normal part of ``Z``
        and, in the same pass, the normal round-off of the two projections (exactly
        tangential in exact arithmetic; the surface weights amplify that round-off where a
        tet holds little level-set area): the same as :meth:`project_harmonic_space`
        followed by the removal of the normal round-off, which is what the samples were
        made with before.

        ``scaled``: measure the solves' residuals against the size of the right-hand sides
        before cancellation (``|A^T M| |Z|``; needed when ``Z`` may already lie near the
        complement of a range, e.g. a field in ker H2). Random samples do not: their
        right-hand sides are of the size of those terms (measured on the default torus and
        wireframe bands: ``|b|`` is 0.25-0.27 of it for the curl-free range, 0.53-0.55 for
        the divergence-free one), and the two products with ``|A^T M|`` cost 2.5 s at 1e6
        tets."""
        # both right-hand sides from the input (as P_grad, P_rot of Z itself), then Z is
        # overwritten: no second full-size array (at 1e6 tets 65 columns are 1.6 GB, and
        # fresh memory costs more to touch than the subtraction)
        ops = [r for r in self.core.ranges if isinstance(r, OperatorRange)]
        bufs = _Buffers() if buffers is None else buffers
        m = Z.shape[1]
        absZ = np.abs(Z) if scaled else None
        rhs = []
        for r in ops:
            scale = None
            if scaled:
                scale = self._abs_adjoint(r) @ absZ
                scale = np.sqrt(np.einsum("ij,ij->j", scale, scale))
            b = kernels.sparse_combine(r.adjoint, Z,
                                       bufs.get(("b", r.name), r.adjoint.shape[0], m))
            rhs.append([b, scale])
        del absZ
        for r, item in zip(ops, rhs, strict=True):
            # the range's projection A N^+ A^T M Z, with the refinement stopped at
            # SAMPLE_TARGET (the stalling last step towards PSD_TARGET changes nothing the
            # samples need: measured residuals 1.5e-8, 3e-12, 1.9e-14, 1.9e-14)
            p = r.adjoint.shape[0]
            x = r.solver.solve(item[0], scale=item[1], target=SAMPLE_TARGET,
                               out=bufs.get(("x", r.name), p, m),
                               work=bufs.get(("r", r.name), p, m))
            item[0] = None
            kernels.sparse_combine(r.A, x, Z, Z, subtract=True)   # Z -= A x, no temporary
            del x
        # the normal part, removed in place, one component at a time
        u = Z.reshape(len(self.T), 3, -1)
        dots = np.einsum("tc,tcj->tj", self.normals, u)
        tmp = bufs.get("normal", len(self.T), m)
        for c in range(3):
            np.multiply(self.normals[:, c, None], dots, out=tmp)
            u[:, c, :] -= tmp
        return Z

    def _select_harmonic(self) -> np.ndarray:
        kern = self._kernel
        two_g = 2 * self.genus
        if kern["dim"] < two_g:
            raise TopologyError(f"ker H2 has dimension {kern['dim']} < 2g = {two_g}: the "
                                "band cannot carry the harmonic fields of S0")
        # made with the kernel (_kernel): the 2g lowest Ritz vectors of L_H, or with
        # harmonic="report" the report's 2g columns of Q with the lowest h^T L_H h
        return kern["H"]

    def _cross_check(self, H: np.ndarray) -> Check:
        """Principal cosines of the harmonic space restricted to M0 against the explicit
        harmonic basis of M0 (the second discretisation)."""
        from hodge import operators as ops
        from hodge.explicit import Decomposer

        name = "principal cosines vs explicit on M0 (min)"
        threshold = COSINE_MIN if self.weights == "surface" else COSINE_MIN_VOLUME
        surf = self.band.surface
        run = self.cross_check
        if run is None:
            run = len(surf.F0) <= CROSS_CHECK_MAX_FACES
        if not run:
            return Check(name, None, threshold=threshold, passed=True,
                         detail=f"not run: M0 has {len(surf.F0)} faces > "
                                f"{CROSS_CHECK_MAX_FACES} (pass cross_check=True)")
        if H.shape[1] == 0:
            return Check(name, None, threshold=threshold, passed=True,
                         detail="genus 0: no harmonic fields to compare")
        t = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ex = Decomposer(surf.V0, surf.F0, backend=self.backend)
                He = ex._harmonic_matrix()
        except (ValueError, TopologyError) as exc:
            self.timings["cross_check"] = time.perf_counter() - t
            return Check(name, None, threshold=threshold, passed=False,
                         detail=f"the explicit decomposition of M0 failed: {exc}")
        Hi = H.T.reshape(H.shape[1], len(self.T), 3)[:, surf.face_tet]
        fn = ops.face_normals(ex.V, ex.F)
        Hi = Hi - np.einsum("kij,ij->ki", Hi, fn)[:, :, None] * fn     # onto the face planes
        ip = ex.inner_product
        Qi, _ = ip.orthonormalise(Hi.reshape(len(Hi), -1).T)
        cos = np.linalg.svd(ip.inner(He, Qi), compute_uv=False) if Qi.shape[1] else []
        self.timings["cross_check"] = time.perf_counter() - t
        low = float(np.min(cos)) if len(cos) == He.shape[1] == H.shape[1] else 0.0
        return Check(name, round(low, 6), threshold=threshold, passed=low >= threshold,
                     detail="cosines " + ", ".join(f"{c:.4f}" for c in cos)
                            + f" ({He.shape[1]} explicit fields)")

    def _build_harmonic_space(self) -> HarmonicSpace:
        H = self._select_harmonic()
        kern, two_g = self._kernel, 2 * self.genus
        rho = kern["rho"]
        count = int((rho < RAYLEIGH_THRESHOLD).sum())
        top = self.band.topology
        shown = ", ".join(f"{r:.2f}" for r in rho[: two_g + 2])
        checks = (
            Check("Rayleigh count (lambda h^2 < threshold)",
                  count, two_g, threshold=RAYLEIGH_THRESHOLD, passed=count == two_g,
                  detail=f"dim ker H2 = {kern['dim']}; lowest lambda h^2: {shown}"),
            self._cross_check(H),
            Check("band / level-set Betti numbers", top["band_betti"][:3],
                  top["surface_betti"], passed=top["band_betti"][:3] == top["surface_betti"]),
        )
        method = ("P_H samples of ker H2, " + ("Rayleigh-Ritz of L_H (2g lowest)"
                                               if self.harmonic_method == "rayleigh" else
                                               "the report's column selection"))
        return HarmonicSpace(basis=H, expected_dim=two_g,
                             expected_source="gudhi b1 of the level-set mesh M0",
                             method=method, checks=checks)

    def harmonic_basis(self) -> np.ndarray:
        """``(2g, k, 3)`` M-orthonormal harmonic fields on the band (a copy)."""
        H = self._harmonic_matrix()
        return H.T.reshape(H.shape[1], len(self.T), 3).copy()

    def spectral_gap(self) -> float:
        r""":math:`\lambda_{2g+1} / \lambda_{2g}` of :math:`L_H` on :math:`\ker H_2` (inf when
        :math:`\dim\ker H_2 = 2g` or for genus 0, where the lowest Rayleigh quotients are in
        the report's ``rayleigh_quotients``)."""
        ev, two_g = self._kernel["evals"], 2 * self.genus
        if len(ev) <= two_g:
            return float("inf")
        return float(ev[two_g] / ev[two_g - 1]) if two_g > 0 else float("inf")

    # ---------------------------------------------------------------- decomposition
    def _prepare_field(self, v) -> tuple[np.ndarray, dict]:
        return as_field(v, "field", len(self.T), 3, what="tet").reshape(-1), {}

    def _agreement(self) -> float | None:
        """The smallest principal cosine of the cross-check (``harmonic_agreement``), None
        when it did not run (1.0 for genus 0: nothing to disagree on)."""
        for c in self.certificate.checks:
            if c.name.startswith("principal cosines"):
                if c.value is None and self.genus == 0:
                    return 1.0
                return None if c.value is None else float(c.value)
        return None

    def _report_details(self, x, parts, harmonic) -> dict:
        kern = self._kernel
        top = self.band.topology
        tangential = max(float(np.abs(self.perp @ parts[p]).max())
                         for p in ("curl_free", "div_free", "harmonic")) / max(
            float(np.abs(x).max()), TINY)
        return {
            "tets": len(self.T), "vertices": len(self.V),
            "surface_vertices": len(self.band.V0), "surface_faces": len(self.band.F0),
            "band_betti": top["band_betti"], "surface_betti": top["surface_betti"],
            "betti": top["surface_betti"], "genus": self.genus,
            "ker_H2_dim": kern["dim"], "spectral_gap": self.spectral_gap(),
            "rayleigh_quotients": kern["evals"][: 2 * self.genus + 2].tolist(),
            "rayleigh_h2": kern["rho"][: 2 * self.genus + 2].tolist(),
            "harmonic_agreement": self._agreement(),
            "ker_B_V_dim": self.ker_B_V_dim,
            "harmonic_method": self.harmonic_method, "metric": self.weights,
            "weights": self.weights, "tangential_residual": tangential,
            "refinement_steps": {"grad": self._solve_grad.last_steps,
                                 "rot": self._solve_rot.last_steps},
        }

    def _make_result(self, parts, potentials, remainder, report, x) -> ImplicitDecomposition:
        k = len(self.T)
        shaped = {name: p.reshape(k, 3) for name, p in parts.items()}
        surf = self.band.surface
        surface = {name: p[surf.face_tet] for name, p in shaped.items() if name != "normal"}
        surface["f0"] = surf.B_V @ potentials["f"]
        parts_out = {n: shaped[n] for n in ("normal", "curl_free", "div_free", "harmonic")}
        return ImplicitDecomposition(parts_out, potentials, remainder.reshape(k, 3), report,
                                     surface)


def decompose_implicit(phi_or_band, v=None, *, resolution=None, bounds=None, genus=None,
                       max_memory=None, field_at: str = "auto",
                       **kwargs) -> ImplicitDecomposition:
    r"""Decompose ``v`` on a band, or on the band :func:`meshing.tet_band` makes around the
    zero level set of a shape or function (:mod:`hodge.implicit_inputs`).

    Parameters
    ----------
    phi_or_band : meshing.Band, meshing.shapes.Shape or callable
        A band (used as is); a shape: a built-in (``meshing.shapes.torus()``), the signed
        distance of a closed triangle mesh (``meshing.shapes.mesh_sdf(V, F)``, whose genus the
        band is checked against), a sampled grid (``meshing.shapes.from_grid(values,
        bounds)``); or a plain vectorised ``phi(points (n, 3)) -> (n,)``, which needs
        ``bounds``.
    v : None, array or callable
        None: a random ambient field (standard normal, ``seed``, default 0). ``(k, 3)``: one
        vector per band tet. ``(n, 3)``: one per band vertex; each tet takes the mean of its 4
        vertices. A callable ``v(points (m, 3)) -> (m, 3)``: evaluated at the tet centroids
        (at the band vertices, then averaged, with ``field_at="vertices"``); its output is
        checked (shape, finite).
    resolution, bounds, genus, max_memory
        Band options (:func:`meshing.tet_band`); refused with a band, which is already built.
    field_at : {"auto", "tets", "vertices"}
        How to read an array ``v``. ``"auto"``: by its number of rows; when the band has as
        many tets as vertices, as tet values.
    **kwargs
        :class:`ImplicitDecomposer` options (``seed`` also seeds the random field).

    Returns
    -------
    ImplicitDecomposition
        Its ``report.details`` also record ``field`` (``"random"``, ``"array"``,
        ``"callable"``) and ``field_at`` (the reading used).
    """
    from hodge.implicit_inputs import as_band, field_on_band

    band = as_band(phi_or_band, resolution=resolution, bounds=bounds, genus=genus,
                   max_memory=max_memory)
    x, info = field_on_band(band, v, field_at=field_at, seed=kwargs.get("seed", 0))
    res = ImplicitDecomposer(band, **kwargs).decompose(x)
    res.report.details.update(info)
    return res

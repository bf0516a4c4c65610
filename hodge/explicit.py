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

By default (``div_free="complement"``) the divergence-free part is computed as
:math:`x - G_V f - H c` (the three spaces are orthogonal and fill the field space), so only
:math:`L_V` is factored; :math:`L_E` is factored when the potential ``g`` is first read.

The decomposition is an instance of the projection core (:mod:`dec.projection`): the inner
product (``inner_product``: the face areas of :func:`dec.metric.volumes`, or a face mass
transferred from the vertex Hodge star :func:`dec.metric.star` of a chosen kind, or the
user's own positive weights), the ranges :math:`\operatorname{Im} G_V` and
:math:`\operatorname{Im} M^{-1} C^T`, and the harmonic space with its certificate (the
directions of the basis orthogonal to both ranges, and the kernel count
:math:`2|F| - \operatorname{rank} G_V - \operatorname{rank} JG_E`, against gudhi's
:math:`b_1`). With weights :math:`w \ne` areas, :math:`D = G_V^T M`, :math:`JG_E = M^{-1}C^T`
and both Laplacians use :math:`M`; the parts are :math:`M`-orthogonal and change with ``M``,
the harmonic dimension does not.

Input fields must be tangent: the normal component is removed, and a ``UserWarning`` is
emitted when it exceeds ``1e-8`` of the field's norm (its size is in the report as
``normal_component``).
"""

from __future__ import annotations

import time
import warnings
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from dec import SimplicialComplex, TopologyError, kernels
from dec import metric as dec_metric
from dec._validate import as_field, as_index_array, as_points, check_field_shape, require_finite
from dec.errors import SolverError
from dec.geometry import (
    TINY,
    VANISH_RTOL,
    power_of_two_unit,
    triangle_areas,
    triangle_double_normals,
    triangle_p1_gradients,
)
from dec.pages import small_pages
from dec.projection import (
    GRAM_RANK_TOL,
    ROW_CHUNK,
    Check,
    HarmonicSpace,
    HodgeDecomposer,
    HodgeDecomposition,
    InnerProduct,
    LazyPotential,
    OperatorRange,
    _FieldError,
)
from dec.solvers import SingularSPDSolver, default_backend
from hodge import operators as ops

__all__ = ["BETTI_SOURCES", "BOUNDARY_CONDITIONS", "DIV_FREE_MODES", "INNER_PRODUCTS",
           "Decomposer", "Decomposition", "decompose", "face_mass_weights"]

#: Relative normal component of an input field above which a warning is emitted.
TANGENT_WARN = 1e-8
#: Faces per step of :meth:`Decomposer._prepare_block` (its block of the prepared fields stays
#: in cache).
PREPARE_FACES = 1 << 13
#: A triangle is degenerate when its area is below this times the median edge length squared.
DEGENERATE_AREA = VANISH_RTOL
#: Boundary conditions of surfaces with boundary (Poelke & Polthier 2016): ``"tangential"``
#: (f free, g = 0 on boundary edges, harmonic fields tangent to the boundary) or ``"normal"``
#: (f = 0 on boundary vertices, g free, harmonic fields normal to the boundary).
BOUNDARY_CONDITIONS = ("tangential", "normal")
#: Named inner products of face fields: ``"area"`` is the report's :math:`M_X`; the others
#: transfer the vertex Hodge star of that kind from :mod:`dec.metric` to the faces.
INNER_PRODUCTS = ("area", "barycentric", "circumcentric", "galerkin")
#: How the divergence-free part is computed: ``"complement"`` (default) as
#: :math:`x - G_V f - H c` (the parts are M-orthogonal and fill the field space), its
#: potential ``g`` solved only when ``result.g`` is read (the edge Laplacian factored then);
#: ``"solve"``: :math:`JG_E g` with :math:`L_E g = C x` for every field (the report's
#: formulas; ``h`` is then the remainder :math:`x - G_V f - JG_E g`).
DIV_FREE_MODES = ("complement", "solve")
#: With ``betti="auto"``, above this many faces the topology stage takes the Betti numbers
#: from the Euler-Poincare formula with b0 and b2 counted (exact for a 2-complex) instead of
#: gudhi's persistence (1.9 s of a 10 s budget at 1e6 faces, 16 s and over a GB at 4e6).
GUDHI_MAX_FACES = 500_000
#: Sources of the Betti numbers (``Decomposer(betti=...)``).
BETTI_SOURCES = ("auto", "gudhi", "euler")
#: Columns per block of the Poisson solves that remove the exact parts of the cocycle fields.
BASIS_BLOCK = 16
#: Random unit probes of the M-orthonormality of the harmonic basis, and the largest error
#: of the probes' Gram matrix accepted (measured 1e-15 to 1e-13).
BASIS_PROBES = 4
ORTHONORMAL_TOL = 1e-10


def face_mass_weights(sc: SimplicialComplex, kind: str = "area",
                      areas: np.ndarray | None = None) -> np.ndarray:
    r"""Per-face weights :math:`w_t` of the inner product :math:`\langle u, v\rangle =
    \sum_t w_t\, u_t \cdot v_t` of face-constant fields, from :mod:`dec.metric`.

    * ``"area"``: :math:`w_t = |t|` (:func:`dec.metric.volumes` with ``k = 2``), the report's
      :math:`M_X`, i.e. :math:`\int_S u \cdot v`;
    * a Hodge-star kind (``"barycentric"``, ``"circumcentric"``, ``"galerkin"``): the vertex
      star :math:`\star_0` of that kind (:func:`dec.metric.star`, lumped to its row sums
      :math:`s_v`) transferred to the faces in proportion to area,
      :math:`w_t = |t| \sum_{v \in t} s_v / \sum_{t' \ni v} |t'|`. The barycentric (and the
      lumped Galerkin) star gives back :math:`w_t = |t|` exactly; the circumcentric one
      weights faces by their share of the Voronoi areas.

    ``areas``: the face areas, when the caller has them. Raises ``ValueError`` when a weight
    is not positive (e.g. circumcentric on a mesh with negative Voronoi areas)."""
    if kind not in INNER_PRODUCTS:
        raise ValueError(f"inner_product must be one of {', '.join(INNER_PRODUCTS)} or an "
                         f"array of positive face weights, got {kind!r}")
    if areas is not None:
        area = np.asarray(areas, dtype=np.float64)
    elif sc.dim == 2 and sc.points is not None and sc.points.shape[1] == 3:
        # the cross-product formula of dec.metric.volumes (same bits) without its second
        # area pass and mean edge lengths for the degeneracy check (1.4 s at 1e6 faces):
        # zero areas are refused below, and by Decomposer before
        area = triangle_areas(sc.points, sc.simplices(2))
    else:
        area = dec_metric.volumes(sc, 2)
    if kind == "area":
        bad = np.nonzero(~(area > 0))[0]
        if bad.size:
            raise ValueError(f"face {int(bad[0])} has zero area; remove degenerate faces")
        return area
    F = sc.simplices(2)
    s = np.asarray(dec_metric.star(sc, 0, kind).sum(axis=1)).reshape(-1)
    rows = sc.index(0, F.reshape(-1, 1)).reshape(F.shape)
    star_area = np.bincount(rows.reshape(-1), weights=np.repeat(area, 3),
                            minlength=sc.n_simplices(0))
    w = area * (s[rows] / star_area[rows]).sum(axis=1)
    bad = np.nonzero(~(w > 0))[0]
    if bad.size:
        raise ValueError(f"the {kind} face mass has {bad.size} non-positive weight(s) (first: "
                         f"face {int(bad[0])}, {w[bad[0]]:.3e}); use inner_product='area'")
    return w


class FactoredFieldBasis:
    r"""An ``(3m, r)`` basis of face fields kept as its factors,
    :math:`Q = \Lambda - G\,\Pi` (:math:`\Lambda` sparse ``(3m, r)``, :math:`G` the sparse
    gradient, :math:`\Pi` a dense potential block ``(p, r)``): the harmonic basis of
    :class:`Decomposer`, whose columns are cocycle fields :math:`L W R` (supported on a few
    faces along dual paths) minus gradients of the potentials :math:`P R`.

    It takes :math:`(p + \text{nnz}(\Lambda)) / 3m` of the memory of the dense array (at 1e6
    faces and 101 fields: 0.4 GB instead of 2.4 GB) and each product reads the potential block
    instead of the dense basis. Supports what the projection core does with a basis:
    ``shape``, ``Q @ c`` (vector or block), ``Q.T @ y`` / :meth:`rmatmat`, row slices
    ``Q[lo:hi]`` (dense rows) and ``np.asarray(Q)`` / :meth:`toarray` / :meth:`copy` (the
    dense array)."""

    ndim = 2
    dtype = np.dtype(np.float64)

    #: Up to this many columns the dense array is made once and used for every product (96 MB
    #: at 1e6 faces for 4 columns; the closed genus-1 and genus-2 cases).
    DENSE_MAX = 4

    def __init__(self, local: sp.csr_matrix, G: sp.csr_matrix, potentials: np.ndarray) -> None:
        self._local, self._G, self._pot = sp.csr_matrix(local), G, potentials
        self._GT = G.T                                    # a CSC view, no copy
        self.shape = (G.shape[0], potentials.shape[1])
        self._dense = self._product(np.eye(self.shape[1])) if self.shape[1] <= \
            self.DENSE_MAX else None

    @property
    def dense(self) -> np.ndarray | None:
        """The dense array when it is kept (at most :data:`DENSE_MAX` columns; read-only
        use), else None."""
        return self._dense

    @property
    def nbytes(self) -> int:
        """Bytes held by the factors (the gradient is the decomposer's)."""
        L = self._local
        dense = 0 if self._dense is None else self._dense.nbytes
        return int(self._pot.nbytes + L.data.nbytes + L.indices.nbytes + L.indptr.nbytes
                   + dense)

    def _product(self, c: np.ndarray) -> np.ndarray:
        out = self._G @ (self._pot @ c)
        np.negative(out, out=out)
        out += self._local @ c
        return out

    def __matmul__(self, c):
        c = np.asarray(c, dtype=np.float64)
        return self._dense @ c if self._dense is not None else self._product(c)

    def rmatmat(self, y):
        """:math:`Q^T y` for a field ``(3m,)`` or a block ``(3m, k)``."""
        y = np.asarray(y, dtype=np.float64)
        if self._dense is not None:
            return self._dense.T @ y
        return self._local.T @ y - self._pot.T @ (self._GT @ y)

    @property
    def T(self):
        return _Adjoint(self)

    def __getitem__(self, key):
        if self._dense is not None:
            return np.array(self._dense[key])
        if isinstance(key, slice):
            lo, hi, step = key.indices(self.shape[0])
            if step == 1:
                out = self._G[lo:hi] @ self._pot
                np.negative(out, out=out)
                out += self._local[lo:hi] @ np.eye(self.shape[1])
                return out
        return self.toarray()[key]

    def toarray(self) -> np.ndarray:
        """The dense ``(3m, r)`` array (a new one)."""
        return self._dense.copy() if self._dense is not None else \
            self._product(np.eye(self.shape[1]))

    def copy(self) -> np.ndarray:
        return self.toarray()

    def __array__(self, dtype=None, copy=None):
        out = self.toarray()
        return out if dtype is None else out.astype(dtype, copy=False)

    def __len__(self) -> int:
        return self.shape[0]


class _Adjoint:
    """``Q.T`` of a :class:`FactoredFieldBasis`: ``Q.T @ y``."""

    def __init__(self, basis: FactoredFieldBasis) -> None:
        self._basis = basis
        self.shape = basis.shape[::-1]

    def __matmul__(self, y):
        return self._basis.rmatmat(y)


class Decomposition(HodgeDecomposition):
    """Result of :meth:`Decomposer.decompose`: ``curl_free``, ``div_free``, ``harmonic``
    (``(m, 3)`` face fields), the potentials ``f`` (vertices) and ``g`` (edges), ``report``
    (a :class:`dec.projection.HodgeReport`) and ``remainder`` (the part of ``harmonic`` off the
    certified harmonic space: zero to round-off)."""


class Decomposer(HodgeDecomposer):
    r"""Operators and factorisations of one mesh, reused for every field.

    Parameters
    ----------
    V : (n, 3) float64
        Coordinates of any magnitude (1e-150 .. 1e150 tested): lengths are taken internally
        in units of a power of two near the extent (:attr:`length_scale`), an exact scaling,
        and every output is in the input's units. Rows that no face uses are dropped
        (``unreferenced_vertices``; :attr:`vertex_rows` maps the vertices of :attr:`V` back
        to the rows of the input).
    F : (m, 3) int
        Manifold, orientable, closed or with boundary (``boundary=``); if inconsistently
        oriented it is re-oriented (each component keeps the orientation of its first face;
        ``report["reoriented_faces"]``).
    backend : {"cholmod", "scipy"}, optional
        Sparse Cholesky backend (default: the fastest installed).
    tree : str, default "bfs"
        Spanning-tree choice passed to the cohomology generators.
    inner_product : str or (m,) array, default "area"
        Inner product of face fields (:func:`face_mass_weights`): ``"area"`` (the report's
        :math:`M_X`), a Hodge-star kind of :mod:`dec.metric`, or positive face weights.
    betti : {"auto", "gudhi", "euler"}, default "auto"
        Source of the Betti numbers the harmonic dimension is checked against: gudhi's
        persistence, or the Euler-Poincare formula with :math:`b_0, b_2` counted
        (:func:`dec.boundary.euler_surface_betti`, exact on the manifold surfaces accepted
        here); ``"auto"``: gudhi up to :data:`GUDHI_MAX_FACES` faces.
    div_free : {"complement", "solve"}, default "complement"
        :data:`DIV_FREE_MODES`: the divergence-free part as :math:`x - G_V f - H c` with
        ``g`` (and the :math:`L_E` factor) solved only when ``result.g`` is read, or
        :math:`JG_E g` from the edge solve of every field (docs/explicit.md).

    Raises
    ------
    ValueError
        Wrong shapes/dtypes, NaN/inf, degenerate (zero-area) triangles, bad weights.
    TopologyError
        Open, non-manifold or non-orientable meshes.
    """

    kind = "explicit"
    harmonic_from = "remainder"
    #: Where the Betti numbers came from: ``"gudhi"``, or above :data:`GUDHI_MAX_FACES`
    #: faces the Euler-Poincare formula (:func:`dec.boundary.euler_surface_betti`).
    betti_source = "gudhi"

    def __init__(self, V, F, *, backend: str | None = None, tree: str = "bfs",
                 inner_product="area", boundary: str = "tangential",
                 div_free: str = "complement", betti: str = "auto") -> None:
        with small_pages():
            self._setup(V, F, backend, tree, inner_product, boundary, div_free, betti)

    def _setup(self, V, F, backend, tree, inner_product, boundary, div_free, betti) -> None:
        t0 = time.perf_counter()
        if betti not in BETTI_SOURCES:
            raise ValueError(f"betti must be one of {', '.join(BETTI_SOURCES)}, got {betti!r}")
        self._betti = betti
        if div_free not in DIV_FREE_MODES:
            raise ValueError(f"div_free must be one of {', '.join(DIV_FREE_MODES)}, got "
                             f"{div_free!r}")
        self.div_free = div_free
        V = as_points(V, "V", dim=3)
        F = as_index_array(F, "F", width=3)
        if len(F) == 0:
            raise ValueError("F is empty; a decomposition needs at least one triangle")
        if F.max() >= len(V):
            raise ValueError(f"F refers to vertex {int(F.max())} but V has {len(V)} rows")
        # rows of V that no face uses (read_mesh keeps them) are dropped: V and F below are
        # the mesh as used, vertex_rows maps its vertices back to the rows of the input V
        used = np.zeros(len(V), dtype=bool)
        used[F.ravel()] = True
        self.unreferenced_vertices = int(len(V) - np.count_nonzero(used))
        if self.unreferenced_vertices:
            self.vertex_rows = np.nonzero(used)[0]
            F = (np.cumsum(used) - 1)[F]
            V = V[self.vertex_rows]
        else:
            self.vertex_rows = np.arange(len(V))
        self.V = V
        # lengths in units of a power of two near the mesh's extent, so that areas, squared
        # norms and Gram matrices neither overflow nor underflow for coordinates of any size
        # (exact: the parts do not change, potentials are scaled back by length_scale)
        self.length_scale = _length_scale(V)
        if not 2.0 ** -510 <= self.length_scale <= 2.0 ** 510:
            raise ValueError(f"coordinates of extent {self.length_scale:.3g}: areas in these "
                             "units would overflow or vanish in float64 (the decomposition "
                             "handles extents 1e-153 .. 1e153); rescale the mesh")
        self._V = V if self.length_scale == 1.0 else V / self.length_scale
        try:
            sc = SimplicialComplex(F, points=self._V)
        except ValueError as exc:        # repeated vertices or faces: the mesh is defective
            raise ValueError(f"{exc}; or repair the mesh: hodge repair IN OUT "
                             "(meshing.repair.repair_mesh)") from exc
        if boundary not in BOUNDARY_CONDITIONS:
            raise ValueError(f"boundary must be one of {', '.join(BOUNDARY_CONDITIONS)}, got "
                             f"{boundary!r}")
        if not sc.is_manifold:
            raise TopologyError(f"not a manifold surface: {sc._manifold_problem()}; repair it "
                                "first (hodge repair IN OUT, or meshing.repair.repair_mesh)")
        if not sc.is_orientable:
            kind = "a Moebius band" if not sc.is_closed else "a Klein bottle"
            raise TopologyError(f"mesh is not orientable (e.g. {kind}); the "
                                "decomposition needs an orientable surface")
        F_used = np.array(F)
        reoriented = 0
        if not sc.is_consistently_oriented():
            osc = sc.orient()
            flip = osc.orientation != sc.orientation
            reoriented = int(flip.sum())
            F_used[flip] = F[flip][:, [0, 2, 1]]          # reverse the user's row
            sc = SimplicialComplex(F_used, points=self._V)
        self.F = F_used
        self.F.setflags(write=False)
        self.complex = sc
        # one cross product for the areas, the unit normals and the hat gradients
        dn = triangle_double_normals(self._V, self.F)
        twice = np.linalg.norm(dn, axis=1)         # the bits of triangle_p1_gradients
        areas = 0.5 * twice
        # degenerate relative to the mesh's typical edge (a sliver among ordinary triangles),
        # not to the mean edge, which one far-flung vertex can make huge
        edge = np.linalg.norm(self._V[self.F[:, 1]] - self._V[self.F[:, 0]], axis=1)
        scale = float(np.median(edge))
        bad = np.nonzero(areas <= DEGENERATE_AREA * scale ** 2)[0]
        if bad.size:
            raise ValueError(f"{bad.size} degenerate (zero-area) triangle(s); first is face "
                             f"{int(bad[0])} {self.F[bad[0]].tolist()} with area "
                             f"{areas[bad[0]] * self.length_scale ** 2:.3e}; remove or repair "
                             "them")
        self.areas = areas if self.length_scale == 1.0 else areas * self.length_scale ** 2
        dn /= twice[:, None]
        self._unit_normals, self._twice_areas = dn, twice
        if isinstance(inner_product, str):
            # internal weights have the units of area in units of length_scale
            self._weights = face_mass_weights(sc, inner_product, areas=areas)
            self._weight_scale = self.length_scale ** 2
            self.inner_product_name = inner_product
        else:
            w = as_field(inner_product, "inner_product weights", len(self.F), what="face")
            # a constant factor does not change an orthogonal projection: weights in units of
            # a power of two near their largest (exact), so that Gram sums cannot overflow
            top = float(np.max(np.abs(w))) if w.size else 0.0
            self._weight_scale = float(power_of_two_unit(top)) if top > 0 else 1.0
            self._weights = w / self._weight_scale
            self.inner_product_name = "user face weights"
        #: Face weights of the inner product, in the input's units.
        self.weights = (self._weights if self._weight_scale == 1.0 else
                        self._weights * self._weight_scale)
        self.backend = default_backend() if backend is None else backend
        self.tree = tree
        self.timings = {"operators": 0.0, "setup_checks": time.perf_counter() - t0}
        self.reoriented_faces = reoriented
        self.boundary = boundary
        self.inner_product  # noqa: B018 - validates the weights now, not at the first field

    # ---------------------------------------------------------------- discretisation
    def _build_inner_product(self) -> InnerProduct:
        name = {"area": "face areas M_X (dec.metric.volumes, k=2)",
                "user face weights": "user face weights"}.get(
            self.inner_product_name,
            f"{self.inner_product_name} vertex star transferred to faces (dec.metric.star)")
        return InnerProduct(np.repeat(self._weights, 3), name=name)

    def _operators(self) -> dict:
        with self._timed("operators"):
            # straight into CSR from per-face data (hodge.operators.assemble): 5.7 s of
            # sparse products and conversions at 1e6 faces before; JG_E and L_E only on
            # first use (timed as operators_edge) when div_free is a complement
            g = triangle_p1_gradients(self._V, self.F, normals=self._unit_normals,
                                      twice_areas=self._twice_areas)
            out = _Operators(ops.assemble(self.complex, self._V, self.F, self._weights,
                                          edge=False, g=g))
            out.make_edge = lambda: self._edge_operators(out["C"])
            if self.div_free == "solve":
                out["JG_E"]
            return out

    def _edge_operators(self, C) -> dict:
        with self._timed("operators_edge"):
            return ops.edge_operators(C, self._weights)

    @cached_property
    def surface_boundary(self):
        """:class:`dec.boundary.SurfaceBoundary`: loops, per-component g, b, b1."""
        from dec.boundary import surface_boundary

        return surface_boundary(self.complex, self._V)

    @cached_property
    def _free(self) -> dict:
        """Unknowns of the two potentials and their kernel labels (the component of each
        unknown where the Laplacian is singular on its constants, -1 where the boundary
        values make it definite)."""
        sb = self.surface_boundary
        vlab = self._components[1]
        elab = vlab[self.complex.index(0, self.complex.simplices(1)[:, :1])]
        closed = sb.component_loops == 0
        if self.boundary == "tangential":           # f free, g = 0 on boundary edges
            fv = np.arange(len(vlab))
            fe = np.nonzero(~sb.edge_mask)[0]
            lv = vlab
            le = np.where(closed[elab[fe]], elab[fe], -1)
        else:                                       # f = 0 on boundary vertices, g free
            fv = np.nonzero(~sb.vertex_mask)[0]
            fe = np.arange(len(elab))
            lv = np.where(closed[vlab[fv]], vlab[fv], -1)
            le = elab
        return {"vertices": fv, "edges": fe, "vertex_labels": lv, "edge_labels": le}

    def _build_ranges(self):
        o, fr = self._ops, self._free
        fv, fe = fr["vertices"], fr["edges"]
        lv, le = fr["vertex_labels"], fr["edge_labels"]
        backend = self.backend
        full_v, full_e = len(fv) == o["G_V"].shape[1], len(fe) == o["C"].shape[0]
        G = o["G_V"] if full_v else o["G_V"][:, fv]
        D = o["D"] if full_v else o["D"][fv]
        LV = o["L_V"] if full_v else o["L_V"][fv][:, fv]
        C = o["C"] if full_e else o["C"][fe]

        def JG():                       # made on first use (a complement range: for g)
            return o["JG_E"] if full_e else o["JG_E"][:, fe]

        def LE():
            return o["L_E"] if full_e else o["L_E"][fe][:, fe]
        return [
            OperatorRange("curl_free", G, adjoint=D, normal_matrix=LV,
                          solver=lambda N: _MeshSolver(N, lv, backend, self._shape_report),
                          inner=self.inner_product, potential="f", timings=self.timings,
                          timing_key="factor_L_V", residual_scale="lazy"),
            OperatorRange("div_free", JG, adjoint=C, normal_matrix=LE,
                          solver=lambda N: _MeshSolver(N, le, backend, self._shape_report),
                          inner=self.inner_product, potential="g", timings=self.timings,
                          timing_key="factor_L_E", residual_scale="lazy",
                          complement=self.div_free == "complement"),
        ]

    @cached_property
    def _ops(self) -> dict:
        with small_pages():
            return self._operators()

    G_V = property(lambda self: self._user_op("G_V"),
                   doc="Gradient ``3|F| x |V|`` (report 1.1).")
    M_X = property(lambda self: self._user_op("M_X"),
                   doc="Face mass ``3|F| x 3|F|`` (the inner product).")
    C = property(lambda self: self._user_op("C"), doc="Curl ``|E| x 3|F|`` (report 1.1).")
    D = property(lambda self: self._user_op("D"), doc="Divergence ``D = G_V^T M_X``.")
    JG_E = property(lambda self: self._user_op("JG_E"),
                    doc="``M_X^{-1} C^T`` (``3|F| x |E|``).")
    L_V = property(lambda self: self._user_op("L_V"),
                   doc="``G_V^T M_X G_V`` (cotan Laplacian).")
    L_E = property(lambda self: self._user_op("L_E"), doc="``C M_X^{-1} C^T``.")

    def _user_op(self, name: str):
        """An operator in the units of the input (the internal ones have lengths in units of
        :attr:`length_scale` and weights in units of their own power of two; identical when
        both are 1, the usual case): gradient 1/length, curl length, mass weight, and the
        products of those."""
        op = self.inner_product.matrix if name == "M_X" else self._ops[name]
        length, weight = {"G_V": (-1, 0), "C": (1, 0), "D": (-1, 1), "JG_E": (1, -1),
                          "L_V": (-2, 1), "L_E": (2, -1), "M_X": (0, 1)}[name]
        factor = self.length_scale ** length * self._weight_scale ** weight
        return op if factor == 1.0 else op * factor

    def _shape_report(self) -> str:
        """Edge-length spread of the mesh, for the error of a numerically singular solve."""
        E = self.complex.simplices(1)
        lengths = np.linalg.norm(self._V[E[:, 1]] - self._V[E[:, 0]], axis=1)
        lo, hi = float(lengths.min()), float(lengths.max())
        return (f"edge lengths span {lo * self.length_scale:.3g} .. {hi * self.length_scale:.3g}"
                f" (ratio {hi / lo:.3g})" if lo > 0 else "zero-length edges")

    def _user_loop(self, loop) -> dict:
        out = dict(loop)
        if "length" in out:
            out["length"] = float(out["length"]) * self.length_scale
        return out

    @cached_property
    def _components(self) -> tuple[int, np.ndarray]:
        return self.complex.connected_components()

    _solver_V = property(lambda self: self.range_solver("curl_free"), doc="L_V solver.")
    _solver_E = property(lambda self: self.range_solver("div_free"), doc="L_E solver.")

    # ---------------------------------------------------------------- topology
    @cached_property
    def topology(self) -> dict:
        """Betti numbers (gudhi, Z/2; above :data:`GUDHI_MAX_FACES` faces the Euler-Poincare
        formula, :attr:`betti_source`), genus and boundary loops per component (from chi),
        and the expected harmonic dimension of the chosen boundary condition.

        ``b1`` is gudhi's :math:`b_1(M)` (the dimension of the tangential harmonic space) and
        ``relative_b1`` the :math:`b_1` of :math:`M` with a cone over its boundary, i.e.
        :math:`b_1(M, \\partial M)` (the normal one), both computed by gudhi in one
        persistence run (:func:`dec.boundary.surface_betti`: the surface at filtration 0, the
        cone at 1; the homology at 0 is that of :math:`M`, the essential classes that of the
        coned complex), not taken from Lefschetz duality; both must equal
        :math:`\\sum_c 2 g_c + b_c - 1` (:math:`2 g_c` for a closed component), with
        :math:`g_c` from the Euler characteristic. On an orientable surface homology has no
        torsion, so one field suffices.
        """
        with self._timed("topology"):
            sb = self.surface_boundary
            genera = sb.component_genera
            if self._betti == "euler" or (self._betti == "auto"
                                          and len(self.F) > GUDHI_MAX_FACES):
                from dec.boundary import euler_surface_betti

                # Euler-Poincare with b0, b2 counted (exact); the harmonic certificate's
                # measured count stays the independent check
                b2, relative = euler_surface_betti(self.complex)
                self.betti_source = "Euler-Poincare (b0, b2 counted)"
            elif sb.n_loops:
                from dec.boundary import surface_betti

                # one gudhi run: M at filtration 0, the cone over its boundary at 1
                b2, relative = surface_betti(self.complex, 2)
            else:
                b2 = self.complex.betti_numbers(2)
                relative = int(b2[1])
            expected_sum = int(sb.component_b1.sum())
            out = {"betti": b2, "betti_source": self.betti_source, "genus": int(genera.sum()),
                   "component_genera": genera.tolist(), "components": len(genera),
                   "boundary": self.boundary, "boundary_loops": sb.n_loops,
                   "component_boundary_loops": sb.component_loops.tolist(),
                   "component_b1": sb.component_b1.tolist(),
                   "loops": [self._user_loop(lp) for lp in sb.loops],
                   "b1": int(b2[1]), "relative_b1": relative,
                   "expected_harmonic_dim": int(b2[1]) if self.boundary == "tangential"
                   else relative}
            if b2[1] != expected_sum or relative != expected_sum:
                raise TopologyError(f"Betti numbers {b2} (relative b1 {relative}) do not fit "
                                    f"an orientable surface with genera {genera.tolist()} "
                                    f"and boundary loops {sb.component_loops.tolist()}")
        return out

    # ---------------------------------------------------------------- harmonic basis
    def _cocycles(self) -> tuple[sp.csc_matrix, str]:
        """Closed 1-cochains (sparse columns) whose face fields span the harmonic space, and
        the method."""
        from dec.boundary import relative_cohomology_basis
        from dec.cohomology import cohomology_basis

        if not self.surface_boundary.n_loops:
            # b1 was checked against gudhi in `topology`; the generators certify themselves
            # (pairing with their cycles is the identity), so skip the second gudhi run
            return (cohomology_basis(self.complex, method="tree-cotree", tree=self.tree,
                                     check_betti=False, sparse=True),
                    "tree-cotree cohomology generators minus their exact parts")
        if self.boundary == "tangential":
            # b1 was checked against gudhi in `topology`: no second gudhi run
            return (cohomology_basis(self.complex, method="tree-cotree-boundary",
                                     tree=self.tree, check_betti=False, sparse=True),
                    "tree-cotree (dual tree rooted at the boundary) cohomology generators "
                    "minus their exact parts")
        return (sp.csc_matrix(relative_cohomology_basis(self.complex)[0]),
                "relative cocycles (M with a cone over its boundary) minus their exact parts")

    def _build_harmonic_space(self) -> HarmonicSpace:
        r"""Closed non-exact 1-cochains (absolute ones for ``tangential``, relative ones,
        zero on the boundary, for ``normal``) made into curl-free face fields, minus their
        exact part (solves with the factor already made, with the boundary condition of
        the curl-free range). Evidence besides the core's generic check: the kernel count
        :math:`2|F| - \operatorname{rank} G - \operatorname{rank} JG` of the two ranges, with
        each rank = number of unknowns minus the pinned constants of a factorisation that
        succeeded (so the kernels are exactly those constants), and the number of cocycles."""
        expected = self.topology["expected_harmonic_dim"]
        rng_V, rng_E = self.core.ranges
        solver_V = self._solver_V                                     # factor once
        if not rng_E.complement:
            self._solver_E  # noqa: B018 - factor now (timed as factor_L_E)
        with self._timed("harmonic_basis"):
            W, method = self._cocycles()
            H, probe = self._orthonormal_harmonic_fields(W, rng_V, solver_V)
        m = len(self.F)
        rank_G = rng_V.A.shape[1] - solver_V.n_blocks
        n_edges = rng_E.adjoint.shape[0]                      # the free edge unknowns
        if rng_E.factored:
            rank_JG = n_edges - self._solver_E.n_blocks
            how_JG = "pinned factorisations"
        else:
            # ker JG_E = the constants of the closed components (a nonconforming P1 function
            # with zero gradient on every face is constant on each component; on a component
            # with boundary, g = 0 on its boundary edges or the boundary vertices' f = 0 make
            # the other kernel trivial)
            labels = self._free["edge_labels"]
            rank_JG = n_edges - len(np.unique(labels[labels >= 0]))
            how_JG = ("G_V measured by its pinned factorisation; JG_E not measured (L_E not "
                      "factored): |E| minus the closed components, the kernel of C^T")
        count = 2 * m - rank_G - rank_JG
        source = ("gudhi b1 (Z/2) of the surface" if self.boundary == "tangential"
                  or not self.surface_boundary.n_loops else
                  "gudhi b1 (Z/2) of the surface with a cone over its boundary")
        if self.betti_source != "gudhi":
            source = source.replace("gudhi", self.betti_source)
        return HarmonicSpace(
            basis=H, expected_dim=expected, expected_source=source, method=method,
            checks=(
                Check("kernel count 2|F| - rank G_V - rank JG_E", int(count), expected,
                      passed=int(count) == expected,
                      detail=f"rank G_V = {rank_G}, rank JG_E = {rank_JG} ({how_JG})"),
                Check("cocycles (cohomology generators)", int(W.shape[1]), expected,
                      passed=W.shape[1] == expected),
                Check("M-orthonormality of the basis (random probes)", probe,
                      threshold=ORTHONORMAL_TOL, passed=probe <= ORTHONORMAL_TOL,
                      detail=f"max |P^T Q^T M Q P - P^T P| over {BASIS_PROBES} unit "
                             "probes P"),
            ), orthonormal=True)

    def _orthonormal_harmonic_fields(self, W, rng_V,
                                     solver_V) -> tuple[FactoredFieldBasis, float]:
        r"""M-orthonormal basis ``Q`` (``(3m, r)``, a :class:`FactoredFieldBasis`) of the
        fields :math:`U = L W - G P` (:math:`L` =
        :func:`hodge.operators.local_potential_operator`, :math:`P = L_V^{+} D L W` the exact
        part, so :math:`D U = 0`), and the orthonormality error of ``Q`` on random probes.

        Built without field-sized temporaries: :math:`L W` is sparse (a cocycle lives on one
        dual-tree path), the Poisson solves run in blocks of :data:`BASIS_BLOCK` columns, and
        the Gram matrix is computed from potential-sized products,
        :math:`U^T M U = (LW)^T M (LW) - S^T P` with :math:`S = D L W = L_V P` (the
        :math:`P^T L_V P` of the expansion is :math:`P^T S`: 1e10 flops saved at 1e6 faces);
        with its eigenpairs :math:`(\lambda, V)`, :math:`Q = U V \Lambda^{-1/2}` (eigenvalues
        below :data:`dec.projection.GRAM_RANK_TOL` of the largest dropped, as
        :meth:`dec.projection.InnerProduct.orthonormalise` does) is kept as its factors
        :math:`L W R` (sparse) and :math:`P R` (potentials): no field-sized array at all (the
        dense basis would take 2.4 GB at 1e6 faces and 101 cocycles)."""
        m3 = 3 * len(self.F)
        W = sp.csc_matrix(W)                  # a dense array of cocycles is accepted too
        d = W.shape[1]
        if d == 0:
            return FactoredFieldBasis(sp.csr_matrix((m3, 0)), rng_V.A,
                                      np.zeros((rng_V.A.shape[1], 0))), 0.0
        ip = self.inner_product
        G = rng_V.A
        LW = (ops.local_potential_operator(self.complex, self._V, self.F,
                                           g=self._p1_gradients()) @ W).tocsr()
        S = (rng_V.adjoint @ LW).tocsc()
        P = np.empty((S.shape[0], d))
        for lo in range(0, d, BASIS_BLOCK):
            blk = slice(lo, min(lo + BASIS_BLOCK, d))
            P[:, blk] = solver_V.solve(S[:, blk].toarray())
        # U^T M U = (LW)^T M LW - S^T P, since N P = S (the pinned solves check their
        # residual); the probes below measure the orthonormality that results
        SP = np.asarray(S.T @ P)
        gram = (LW.T @ LW.multiply(ip.diagonal[:, None]).tocsr()).toarray() - SP
        gram = 0.5 * (gram + gram.T)
        evals, evecs = np.linalg.eigh(gram)
        keep = evals > GRAM_RANK_TOL * max(float(evals[-1]), TINY)
        R = evecs[:, keep] / np.sqrt(evals[keep])
        r = R.shape[1]
        for lo in range(0, len(P), ROW_CHUNK):                    # P <- P R in place
            P[lo:lo + ROW_CHUNK, :r] = P[lo:lo + ROW_CHUNK] @ R
        local = LW @ sp.csr_matrix(R)                              # rows of L W only
        Q = FactoredFieldBasis(local, G, np.ascontiguousarray(P[:, :r]))
        del P, LW, S
        if not r:
            return Q, 0.0
        probes = np.random.default_rng(0).standard_normal((r, BASIS_PROBES))
        probes /= np.linalg.norm(probes, axis=0)
        QP = Q @ probes
        return Q, float(np.abs(ip.inner(QP, QP) - probes.T @ probes).max())

    def _p1_gradients(self) -> np.ndarray:
        """The hat-function gradients ``(m, 3, 3)`` read back from ``G_V``'s CSR arrays (a
        view: row ``3t + c`` holds the corners ``F[t]`` in order, as
        :func:`hodge.operators.gradient` writes it), recomputed if that layout is gone."""
        G, m = self._ops["G_V"], len(self.F)
        if G.nnz == 9 * m and np.array_equal(G.indices.reshape(m, 3, 3)[:, 0], self.F):
            return G.data.reshape(m, 3, 3).transpose(0, 2, 1)
        return ops.barycentric_gradients(self._V, self.F)

    @property
    def _harmonic(self) -> np.ndarray:
        H = np.asarray(self._harmonic_matrix())
        return H.T.reshape(H.shape[1], len(self.F), 3)

    def harmonic_basis(self) -> np.ndarray:
        """``(2g, m, 3)`` M_X-orthonormal basis of the harmonic fields (a copy)."""
        return self._harmonic.copy()

    # ---------------------------------------------------------------- decomposition
    def _prepare_field(self, v) -> tuple[np.ndarray, dict]:
        try:
            X, infos, _ = self._prepare_block([v])
        except _FieldError as exc:
            raise exc.error from None
        return X[:, 0], infos[0]

    def _prepare_block(self, fields, alloc=np.empty) -> tuple[np.ndarray, list[dict],
                                                               np.ndarray]:
        r"""The tangent parts :math:`v - (v\cdot n) n` of the face fields ``fields`` as the
        columns of one ``(3m, k)`` block, made in one pass over row blocks (each field read
        once, the block written once; the inputs are not modified and need not be copies:
        frames of a memory-mapped stack are read as they are used), with each field's
        relative normal component (reported; warned about above :data:`TANGENT_WARN`) and
        largest absolute entry. NaN/inf are found from the sums of squares (NaN or inf
        there), then located by :func:`dec._validate.require_finite`."""
        m = len(self.F)
        arrs = []
        for i, v in enumerate(fields):
            try:
                arrs.append(check_field_shape(v, "field", m, 3, what="face"))
            except ValueError as exc:
                raise _FieldError(i, exc) from exc
        k = len(arrs)
        normals = self._face_normals
        X = alloc((3 * m, k))
        sq, nsq = np.zeros(k), np.zeros(k)
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):   # judged below
            if kernels.AVAILABLE and k > 1:       # compiled for blocks of several fields
                sq[:], nsq[:] = kernels.tangent_block(arrs, normals, X)
            else:
                self._fill_tangent_block(arrs, X, sq, nsq)
        infos = []
        tops = np.sqrt(sq)      # the scale of each field (the core's power-of-two unit)
        for j, a in enumerate(arrs):
            if not np.isfinite(sq[j]):
                try:
                    require_finite(np.asarray(a, dtype=np.float64), "field", what="face")
                except ValueError as exc:
                    raise _FieldError(j, exc) from exc
            if 2.0 ** -400 < tops[j] < 2.0 ** 400:        # squares neither overflow nor vanish
                rel = float(np.sqrt(nsq[j] / sq[j]))
            else:            # norms in units of the largest entry (no overflow for 1e160)
                a64 = np.asarray(a, dtype=np.float64)
                top = float(np.max(np.abs(a64))) if a64.size else 0.0
                tops[j] = top
                if top > 0:
                    a64 = a64 / top
                    nrm = np.einsum("ij,ij->i", a64, normals)
                    rel = float(np.linalg.norm(nrm) / np.linalg.norm(a64))
                else:
                    rel = 0.0
            if rel > TANGENT_WARN:
                warnings.warn(f"field is not tangent (normal component {rel:.2e} of its "
                              "norm); projected onto the face planes", UserWarning,
                              stacklevel=3)
            infos.append({"normal_component": rel})
        return X, infos, tops

    def _fill_tangent_block(self, arrs, X, sq, nsq) -> None:
        """``X[:, j]`` = tangent part of ``arrs[j]``; ``sq``, ``nsq``: the sums of the
        squares of each field and of its normal components (one read of each field)."""
        m = len(self.F)
        normals = self._face_normals
        # each field's rows of a step are contiguous: per-field operations on them are three
        # times faster than on a (rows, k) stack; the rows of X they fill stay in cache
        # (PREPARE_FACES faces: 1.5 MB of X for 8 fields)
        step = PREPARE_FACES
        for lo in range(0, m, step):
            hi = min(lo + step, m)
            nb = normals[lo:hi]
            Xb = X[3 * lo:3 * hi]
            for j, a in enumerate(arrs):
                vb = np.asarray(a[lo:hi], dtype=np.float64)
                nv = np.einsum("ij,ij->i", vb, nb)
                flat = vb.reshape(-1)
                sq[j] += flat @ flat
                nsq[j] += nv @ nv
                Xb[:, j] = (vb - nv[:, None] * nb).reshape(-1)

    def _report_details(self, x, parts, harmonic) -> dict:
        out = dict(self.topology)
        out["boundary_residual"] = self._boundary_residual(harmonic, x)
        sc = self.complex
        out.update({
            "poisson_incompatibility": max(r.solver.last_incompatibility
                                           for r in self.core.ranges if r.factored),
            "div_free_from": self.div_free,
            "reoriented_faces": self.reoriented_faces,
            "unreferenced_vertices": self.unreferenced_vertices,
            "length_scale": self.length_scale,
            "vertices": sc.n_simplices(0), "edges": sc.n_simplices(1),
            "faces": sc.n_simplices(2),
        })
        return out

    def _solve_details(self) -> dict:
        return {"poisson_incompatibility": max(r.solver.last_incompatibility
                                               for r in self.core.ranges if r.factored)}

    def _boundary_residual(self, h: np.ndarray, x: np.ndarray) -> float:
        r"""How far the harmonic part is from its boundary condition, relative to the input:
        :math:`(\sum_e w_t (h_t \cdot u_e)^2)^{1/2} / |x|_M` over the boundary edges ``e``
        (face ``t``), with :math:`u_e` the in-plane unit conormal (``tangential``: the normal
        component) or the unit edge direction (``normal``: the tangential component, zero to
        round-off since :math:`C h = 0`). 0 when closed.

        The tangential condition holds only weakly (:math:`D h = 0` at the boundary vertices):
        measured 1e-15 on the staggered annulus, whose edges follow the circles, but 2e-3 of
        a random field on holes cut out of a torus by removing faces, whose zig-zag edges are
        not tangent to the smooth boundary the fields converge to."""
        if not self.surface_boundary.n_loops:
            return 0.0
        faces, u = self._boundary_directions
        ht = h.reshape(-1, 3)[faces]
        w = self._weights[faces]
        num = float(np.sum(w * np.einsum("ij,ij->i", ht, u) ** 2))
        nx = self.inner_product.norm(x)
        return float(np.sqrt(num)) / nx if nx > 0 else 0.0

    @cached_property
    def _face_normals(self) -> np.ndarray:
        """Unit normals of the (oriented) faces, computed once for every field."""
        return self._unit_normals

    @cached_property
    def _boundary_directions(self) -> tuple[np.ndarray, np.ndarray]:
        """``(faces, u)`` of the boundary edges: the face of each and the unit direction whose
        component the boundary condition constrains (conormal or edge direction)."""
        sc = self.complex
        rows = np.nonzero(self.surface_boundary.edge_mask)[0]
        faces = abs(sc.boundary(2)).tocsr()[rows].indices    # one face per boundary edge
        E = sc.simplices(1)[rows]
        u = self._V[E[:, 1]] - self._V[E[:, 0]]
        if self.boundary == "tangential":
            u = np.cross(u, self._face_normals[faces])
        return faces, u / np.linalg.norm(u, axis=1, keepdims=True)

    def _make_result(self, parts, potentials, remainder, report, x) -> Decomposition:
        m = len(self.F)
        fr = self._free
        full = {}
        for key, idx, n in (("f", fr["vertices"], self._ops["G_V"].shape[1]),
                            ("g", fr["edges"], self._ops["C"].shape[0])):
            # back to the input's units: f = length x field (G f), g = length x field x
            # weight / length^2 (M^-1 C^T g)
            factor = self.length_scale if key == "f" else \
                self._weight_scale / self.length_scale
            full[key] = _full_potential(potentials[key], factor, idx, n)
        return Decomposition({k: p.reshape(m, 3) for k, p in parts.items()}, full,
                             remainder.reshape(m, 3), report)


def _full_potential(p, factor: float, idx: np.ndarray, n: int):
    """A potential on its free unknowns ``idx`` scaled by ``factor`` and extended by zero to
    all ``n`` (a lazy potential gets the same as a transform, applied when it is solved)."""
    if isinstance(p, LazyPotential):
        return p.then(lambda q: _full_potential(q, factor, idx, n))
    if factor != 1.0:
        p = p * factor
    if len(idx) == n:
        return p
    out = np.zeros(n)                                   # zero on the constrained unknowns
    out[idx] = p
    return out


class _Operators(dict):
    """The explicit operators by name; ``JG_E`` and ``L_E`` are made on first access by
    ``make_edge()`` (a complement divergence-free part needs them only for ``g``)."""

    make_edge = None

    def __missing__(self, key):
        if key in ("JG_E", "L_E") and self.make_edge is not None:
            self.update(self.make_edge())
            return self[key]
        raise KeyError(key)


class MeshConditionError(ValueError):
    """The mesh's Laplacians are numerically singular: its shape (a far-flung vertex, needle
    triangles) is beyond what a direct solve in float64 resolves. A user error."""


class _MeshSolver(SingularSPDSolver):
    """:class:`dec.solvers.SingularSPDSolver` whose numerical failures (factorisation not
    positive definite, residual above the check) name the mesh's shape: with kernel labels
    from the mesh's components they come from its conditioning, not from wrong labels."""

    def __init__(self, A, labels, backend, shape_report) -> None:
        self._shape_report = shape_report
        try:
            super().__init__(A, labels, backend)
        except SolverError as exc:
            if backend in ("amg", "auto") or getattr(getattr(self, "_factor", None),
                                                      "iterative", False):
                raise      # an iterative backend's failure is the solver's, not the mesh's
            raise self._error(exc) from exc

    def _error(self, exc) -> MeshConditionError:
        return MeshConditionError(
            f"the mesh's Laplacian is numerically singular ({self._shape_report()}): its "
            f"shape is beyond a float64 direct solve (far-flung vertices or needle "
            f"triangles); remesh it or remove those faces [{str(exc).splitlines()[0]}]")

    def solve(self, b, scale=None, floor: bool = False):
        try:
            return super().solve(b, scale=scale, floor=floor)
        except SolverError as exc:
            if getattr(getattr(self, "_factor", None), "iterative", False):
                raise      # an iterative backend's failure is the solver's, not the mesh's
            raise self._error(exc) from exc


def _length_scale(V: np.ndarray) -> float:
    """1 for coordinates of ordinary size (extent within 2^-30 .. 2^30), else the power of two
    nearest the extent: dividing by it is exact, and it keeps squares of lengths, areas and
    Gram sums in range (coordinates of 1e+-150 overflow or underflow their fourth powers)."""
    lo = V.min(axis=0)
    ext = float(np.max(V.max(axis=0) - lo)) if len(V) else 0.0
    if not np.isfinite(ext):             # the extent itself overflows: halve first
        ext = 2.0 * float(np.max(V.max(axis=0) / 2 - lo / 2))
    if ext <= 0 or 2.0 ** -30 <= ext <= 2.0 ** 30:
        return 1.0
    return float(power_of_two_unit(ext))


def decompose(V, F, v, **kwargs) -> Decomposition:
    """One-shot :meth:`Decomposer.decompose`; keywords go to :class:`Decomposer`."""
    return Decomposer(V, F, **kwargs).decompose(v)

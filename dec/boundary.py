r"""The boundary of a surface: its loops, the topology of each component, and relative
cohomology through a cone over the boundary.

For a compact orientable surface :math:`M` with genus :math:`g` and :math:`b` boundary loops
(per connected component), :math:`\chi = 2 - 2g - b` and :math:`b_1(M) = 2g + b - 1` when
:math:`b \ge 1` (:math:`2g` when closed). By Lefschetz duality
:math:`b_1(M, \partial M) = b_1(M)`; it is computed here independently, as :math:`b_1` of the
complex :math:`M \cup C\partial M` (one apex vertex joined to every boundary edge): for a
non-empty boundary, :math:`\tilde H_*(M \cup C\partial M) \cong H_*(M, \partial M)`, and the
cone changes only :math:`b_0` (it joins the components that have a boundary).

:func:`relative_cohomology_basis` turns a cohomology basis of the coned complex into closed
1-cochains of :math:`M` that vanish on every boundary edge (relative cocycles): with
:math:`W` closed on :math:`M \cup C\partial M`, put :math:`\varphi(v) = -W(v, o)` on the
boundary vertices (``o`` the apex, the largest label), :math:`\varphi = 0` elsewhere; then
:math:`W - d\varphi` is closed, zero on the cone edges, hence zero on each boundary edge
``ab`` (closedness on the cone triangle ``(a, b, o)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csgraph, csr_matrix

from dec.cohomology import cohomology_basis
from dec.complex import SimplicialComplex
from dec.errors import TopologyError

__all__ = ["SurfaceBoundary", "boundary_loops", "cone_over_boundary", "relative_betti_1",
           "relative_cohomology_basis", "surface_betti", "surface_boundary"]

#: A relative cocycle must vanish on the boundary edges to this (relative to its largest value).
RELATIVE_TOL = 1e-9


@dataclass(frozen=True)
class SurfaceBoundary:
    """Boundary data of a 2-manifold (with or without boundary).

    ``edge_mask`` / ``vertex_mask`` mark the boundary edges (rows of ``simplices(1)``) and
    vertices (rows of ``simplices(0)``); ``loop_of_edge`` the loop of each boundary edge (-1
    elsewhere); ``loops`` one dict per loop (``component``, ``vertices``, ``edges``,
    ``length``); per component (label order of ``connected_components``): ``component_chi``,
    ``component_loops`` (b), ``component_genera`` (g) and ``component_b1`` (2g + b - 1, or 2g
    when closed)."""

    edge_mask: np.ndarray
    vertex_mask: np.ndarray
    loop_of_edge: np.ndarray
    loops: tuple[dict, ...]
    component_chi: np.ndarray
    component_loops: np.ndarray
    component_genera: np.ndarray
    component_b1: np.ndarray

    @property
    def n_loops(self) -> int:
        return len(self.loops)


def surface_boundary(sc: SimplicialComplex, points=None) -> SurfaceBoundary:
    """Boundary loops of a 2-manifold ``sc`` and the genus of each component from
    :math:`\\chi_c = 2 - 2 g_c - b_c`; loop lengths need ``points`` (or ``sc.points``).

    Raises
    ------
    TopologyError
        If ``sc`` is not a 2-manifold, or a component's genus is not a non-negative integer
        (non-orientable).
    """
    if sc.dim != 2:
        raise TopologyError(f"a surface is needed (dimension 2), got dimension {sc.dim}")
    sc.require_manifold()
    emask, loop_of_edge, loops = boundary_loops(sc, points)
    nV = sc.n_simplices(0)
    vmask = np.zeros(nV, dtype=bool)
    bE = sc.simplices(1)[emask]
    vmask[sc.index(0, bE.reshape(-1, 1)).reshape(-1)] = True
    ncomp, vlab = sc.connected_components()
    chi = np.zeros(ncomp, dtype=np.int64)
    for k in range(3):
        first_v = sc.index(0, sc.simplices(k)[:, :1])
        chi += (-1) ** k * np.bincount(vlab[first_v], minlength=ncomp)
    b = np.bincount(np.array([lp["component"] for lp in loops], dtype=np.int64),
                    minlength=ncomp)
    twice_g = 2 - chi - b
    if (twice_g < 0).any() or (twice_g % 2).any():
        c = int(np.nonzero((twice_g < 0) | (twice_g % 2 == 1))[0][0])
        raise TopologyError(f"component {c} has Euler characteristic {chi[c]} and {b[c]} "
                            "boundary loop(s): not an orientable surface")
    genera = twice_g // 2
    b1 = np.where(b > 0, 2 * genera + b - 1, 2 * genera)
    return SurfaceBoundary(edge_mask=emask, vertex_mask=vmask, loop_of_edge=loop_of_edge,
                           loops=tuple(loops), component_chi=chi, component_loops=b,
                           component_genera=genera, component_b1=b1)


def boundary_loops(sc: SimplicialComplex, points=None) -> tuple[np.ndarray, np.ndarray,
                                                                   tuple[dict, ...]]:
    """``(edge_mask, loop_of_edge, loops)`` of a 2-manifold, orientable or not: the boundary
    edges, the loop of each (-1 elsewhere), and one dict per loop (``component``,
    ``vertices``, ``edges``, ``length``; lengths need ``points`` or ``sc.points``)."""
    if sc.dim != 2:
        raise TopologyError(f"a surface is needed (dimension 2), got dimension {sc.dim}")
    sc.require_manifold()
    pts = sc.points if points is None else np.asarray(points, dtype=np.float64)
    E = sc.simplices(1)
    emask = sc.coface_count(1) == 1
    nV = sc.n_simplices(0)
    bE = E[emask]
    rows = sc.index(0, bE.reshape(-1, 1)).reshape(-1, 2)
    _, vlab = sc.connected_components()
    loop_of_edge = np.full(len(E), -1, dtype=np.int64)
    loops = []
    if len(bE):
        g = csr_matrix((np.ones(len(rows)), (rows[:, 0], rows[:, 1])), shape=(nV, nV))
        _, lab = csgraph.connected_components(g, directed=False)
        used, edge_loop = np.unique(lab[rows[:, 0]], return_inverse=True)
        loop_of_edge[np.nonzero(emask)[0]] = edge_loop
        length = np.zeros(len(used))
        if pts is not None:
            np.add.at(length, edge_loop, np.linalg.norm(pts[bE[:, 1]] - pts[bE[:, 0]], axis=1))
        counts = np.bincount(edge_loop, minlength=len(used))
        first = np.zeros(len(used), dtype=np.int64)
        first[edge_loop[::-1]] = rows[::-1, 0]
        for i in range(len(used)):
            loops.append({"component": int(vlab[first[i]]), "vertices": int(counts[i]),
                          "edges": int(counts[i]), "length": float(length[i])})
    return emask, loop_of_edge, tuple(loops)


def cone_over_boundary(sc: SimplicialComplex) -> tuple[SimplicialComplex, int]:
    """``(K, apex)``: the triangles of ``sc`` plus one triangle ``(a, b, apex)`` for every
    boundary edge ``ab``, with ``apex`` a new vertex label (one more than the largest)."""
    F = sc.simplices(2)
    apex = int(sc.vertices.max()) + 1 if sc.n_simplices(0) else 0
    bE = sc.simplices(1)[sc.coface_count(1) == 1]
    cone = np.column_stack([bE, np.full(len(bE), apex, dtype=bE.dtype)])
    return SimplicialComplex(np.vstack([F, cone]) if len(cone) else F), apex


def relative_betti_1(sc: SimplicialComplex, field: int = 2) -> int:
    """:math:`b_1(M, \\partial M)` over Z/``field`` as gudhi's :math:`b_1` of
    :math:`M \\cup C\\partial M` (:func:`cone_over_boundary`); see :func:`surface_betti`."""
    return surface_betti(sc, field)[1]


def euler_surface_betti(sc: SimplicialComplex) -> tuple[list[int], int]:
    r"""``(betti, relative_b1)`` of an orientable manifold surface (closed or with boundary)
    without gudhi, by the Euler-Poincare formula :math:`\chi = b_0 - b_1 + b_2` (exact over
    any field for a finite complex), with :math:`b_0` and :math:`b_2` counted:
    :math:`b_0` = connected components, :math:`b_2` = closed components (on a manifold
    surface a 2-cycle is a union of closed components, each one a cycle, orientable ones over
    Z as well as Z/2); relative to the boundary, :math:`b_0(M, \partial M)` = closed
    components, :math:`b_2(M, \partial M)` = components (every face of a connected surface,
    with the orientation, is a relative cycle), and :math:`\chi(M, \partial M) = \chi(M)`
    (the boundary is a union of circles). For the explicit decomposition above
    ``GUDHI_MAX_FACES`` (gudhi's simplex tree of 3e7 simplices: 40 s and 4 GB at 1e7 faces);
    the caller must have checked the surface is a manifold and orientable. Tests compare it
    with :func:`surface_betti` (gudhi)."""
    ncomp, labels = sc.connected_components()
    chi = sc.euler_characteristic()
    emask = sc.coface_count(1) == 1
    bE = sc.simplices(1)[emask]
    with_boundary = np.zeros(ncomp, dtype=bool)
    if len(bE):
        with_boundary[labels[sc.index(0, bE[:, :1]).reshape(-1)]] = True
    closed = int(ncomp - with_boundary.sum())
    b1 = ncomp + closed - chi
    return [int(ncomp), int(b1), closed], int(closed + ncomp - chi)


def surface_betti(sc: SimplicialComplex, field: int = 2) -> tuple[list[int], int]:
    """``(betti, relative_b1)``: the Betti numbers ``[b0, b1, b2]`` of the surface ``sc`` and
    :math:`b_1(M \\cup C\\partial M) = b_1(M, \\partial M)` (``b1`` itself when closed),
    over Z/``field``, from **one** gudhi persistence run: the triangles of ``sc`` enter at
    filtration 0 and those of the cone (one apex joined to every boundary edge, given to
    gudhi directly, no :class:`~dec.complex.SimplicialComplex` of the cone is built) at 1, so
    the persistent Betti numbers at 0 are the homology of :math:`M` and the essential classes
    that of the coned complex. At 1e6 triangles this replaces two runs and the complex of the
    cone (3.5 s of the 5.8 s topology stage)."""
    import gudhi

    F = sc.simplices(2)
    emask = sc.coface_count(1) == 1
    bE = sc.simplices(1)[emask]
    apex = int(sc.vertices.max()) + 1 if sc.n_simplices(0) else 0
    st = gudhi.SimplexTree()
    st.insert_batch(np.ascontiguousarray(F.T), np.zeros(len(F)))
    if len(bE):
        cone = np.column_stack([bE, np.full(len(bE), apex, dtype=bE.dtype)])
        st.insert_batch(np.ascontiguousarray(cone.T), np.ones(len(cone)))
    st.compute_persistence(homology_coeff_field=field, min_persistence=-1.0,
                           persistence_dim_max=True)
    surf = list(st.persistent_betti_numbers(0.0, 0.0)) if len(bE) else list(st.betti_numbers())
    surf = [int(x) for x in surf[:3]] + [0] * (3 - len(surf[:3]))
    ess = list(st.betti_numbers())
    return surf, int(ess[1]) if len(ess) > 1 else 0


def relative_cohomology_basis(sc: SimplicialComplex) -> tuple[np.ndarray, SimplicialComplex]:
    """``(W, K)``: ``W`` ``(n_1, r)`` closed 1-cochains of ``sc`` (edge order of
    ``sc.simplices(1)``) vanishing on the boundary edges, a basis of
    :math:`H^1(M, \\partial M; \\mathbb{R})` (``r = b_1`` of the cone ``K``), made from the
    certified cohomology basis of ``K`` as in the module docstring.

    Raises
    ------
    TopologyError
        If a cocycle does not vanish on the boundary to :data:`RELATIVE_TOL`.
    """
    K, apex = cone_over_boundary(sc)
    WK = cohomology_basis(K, method="general")
    E = sc.simplices(1)
    if WK.shape[1] == 0:
        return np.zeros((len(E), 0)), K
    rows_M = K.index(1, E)
    bV = np.unique(E[sc.coface_count(1) == 1])
    phi = np.zeros((K.n_simplices(0), WK.shape[1]))
    if len(bV):
        spokes = K.index(1, np.column_stack([bV, np.full(len(bV), apex, dtype=bV.dtype)]))
        phi[K.index(0, bV.reshape(-1, 1))] = -WK[spokes]
    a = K.index(0, E[:, :1])
    b = K.index(0, E[:, 1:])
    W = WK[rows_M] - (phi[b] - phi[a])
    bmask = sc.coface_count(1) == 1
    scale = max(float(np.abs(W).max()), 1.0)
    if bmask.any() and float(np.abs(W[bmask]).max()) > RELATIVE_TOL * scale:
        raise TopologyError("internal error: a relative cocycle does not vanish on the "
                            "boundary")
    W[bmask] = 0.0
    return W, K

r"""Small test meshes built with numpy only.

Every function returns fresh arrays: vertices ``V`` as float64 of shape ``(n, 3)`` and
simplices as int64 of shape ``(m, 3)`` (triangles) or ``(m, 4)`` (tetrahedra). All results are
genuine simplicial complexes: no repeated vertex within a simplex, no two simplices with the
same vertex set, no unreferenced vertex and no degenerate simplex.

* Triangles of closed orientable surfaces are consistently oriented with outward normals,
  so that the signed volume :math:`\sum_f \det[v_0, v_1, v_2] / 6` is positive.
* Every tetrahedron has positive signed volume :math:`\det[v_1 - v_0, v_2 - v_0, v_3 - v_0]`.

Periodic grids need at least 3 cells per periodic direction; below that two different
simplices would share a vertex set, and a ``ValueError`` is raised.
"""

from __future__ import annotations

import numpy as np

from dec._validate import as_int, as_real
from dec.geometry import TINY, VANISH_RTOL, tet_signed_volumes, triangle_double_normals

__all__ = [
    "genus_surface",
    "icosphere",
    "klein_bottle",
    "kuhn_grid",
    "moebius_strip",
    "projective_plane",
    "single_tet",
    "single_triangle",
    "solid_torus",
    "tet_ball",
    "thick_torus",
    "torus",
    "two_triangles",
]

# The 6 permutations of the axes and their signs, for the Kuhn (Freudenthal) split of a cube.
_PERMS = np.array([[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]])
_PERM_SIGNS = np.array([1, -1, -1, 1, 1, -1])

# genus_surface stops smoothing before a step that leaves some triangle with a projected area,
# on its voxel face normal, below this fraction of its voxel area (flipped or nearly flat)
_MIN_PROJECTED_AREA = 0.15


# --------------------------------------------------------------------------- validation


def _int_arg(name: str, value, minimum: int, why: str = "") -> int:
    """``value`` as an int >= ``minimum`` (see :func:`dec._validate.as_int`)."""
    return as_int(name, value, minimum, why=why)


def _pos_arg(name: str, value) -> float:
    """``value`` as a finite float > 0."""
    return as_real(name, value, positive=True)


_PERIODIC = "a periodic direction needs at least 3 cells to be a simplicial complex"


# --------------------------------------------------------------------------- helpers


def _unique_edges(F: np.ndarray) -> np.ndarray:
    """Sorted undirected edges (e, 2) of a triangle array."""
    e = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    return np.unique(e, axis=0)


def _grid_quads(n0: int, n1: int, vid) -> np.ndarray:
    """Quads ``(a, b, c, d)`` of an ``n0 x n1`` cell grid, in parameter order.

    ``vid(i, j)`` maps lattice points ``(i, j)`` (``i`` up to ``n0``, ``j`` up to ``n1``,
    arrays) to vertex indices, applying the identifications; the quad is ``(i, j), (i+1, j),
    (i+1, j+1), (i, j+1)``, so its triangles ``(a, b, c)``, ``(a, c, d)`` have the orientation
    of the parameter plane.
    """
    i, j = np.meshgrid(np.arange(n0), np.arange(n1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    return np.stack([vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)], axis=1)


def _quads_to_tris(Q: np.ndarray) -> np.ndarray:
    """Split each quad ``(a, b, c, d)`` into ``(a, b, c)`` and ``(a, c, d)``."""
    return np.concatenate([Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]], axis=0).astype(np.int64)


def _kuhn_tets(cells, periodic, keep=None) -> np.ndarray:
    """Kuhn tetrahedra of a 3D cell grid, positively oriented in index space.

    ``cells`` gives the number of cells per axis; along a periodic axis there are as many
    vertices as cells (index wraps), otherwise one more. Vertices are numbered in C order of
    the vertex grid. Each cell is split into 6 tetrahedra along its main diagonal: for the
    permutation ``p`` the path ``0 -> e_p0 -> e_p0 + e_p1 -> (1, 1, 1)``. The split is the same
    in every cell, so it is conforming (also across a periodic wrap).
    """
    cells = np.asarray(cells, dtype=np.int64)
    periodic = np.asarray(periodic, dtype=bool)
    nvert = np.where(periodic, cells, cells + 1)
    base = np.indices(tuple(cells)).reshape(3, -1)  # (3, ncells)
    if keep is not None:
        base = base[:, np.asarray(keep, dtype=bool).ravel()]
    eye = np.eye(3, dtype=np.int64)
    # corner offsets (6, 4, 3) for each permutation
    offsets = np.zeros((6, 4, 3), dtype=np.int64)
    offsets[:, 1] = eye[_PERMS[:, 0]]
    offsets[:, 2] = offsets[:, 1] + eye[_PERMS[:, 1]]
    offsets[:, 3] = 1
    # odd permutations: swap two vertices so that every tet is positive in index space
    odd = _PERM_SIGNS < 0
    offsets[odd] = offsets[odd][:, [0, 2, 1, 3]]
    pts = base.T[:, None, None, :] + offsets[None]  # (ncells, 6, 4, 3)
    pts = np.where(periodic, pts % nvert, pts)
    idx = np.ravel_multi_index(tuple(np.moveaxis(pts, -1, 0)), tuple(nvert))
    return idx.reshape(-1, 4).astype(np.int64)


def _orient_tets(V: np.ndarray, T: np.ndarray, what: str) -> np.ndarray:
    """Flip all tets if the parametrisation reverses orientation; check all are positive."""
    vol = tet_signed_volumes(V, T)
    if np.median(vol) < 0:
        T = T[:, [0, 2, 1, 3]]
        vol = -vol
    tol = VANISH_RTOL * max(float(np.abs(vol).max()), TINY)
    if np.any(vol <= tol):
        raise ValueError(f"{what}: the grid is too coarse for the embedding "
                         f"({int(np.sum(vol <= tol))} tetrahedra are inverted or flat); "
                         f"use more cells")
    return np.ascontiguousarray(T, dtype=np.int64)


def _compact(V: np.ndarray, S: np.ndarray):
    """Drop unreferenced vertices and renumber."""
    used, inv = np.unique(S, return_inverse=True)
    return np.ascontiguousarray(V[used], dtype=np.float64), inv.reshape(S.shape).astype(np.int64)


def _icosahedron():
    """The 12 vertices (edge length 2) and 20 outward faces of the regular icosahedron."""
    phi = (1.0 + np.sqrt(5.0)) / 2.0
    s = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=np.float64)
    blocks = []
    for k in range(3):  # cyclic permutations of (0, +-1, +-phi)
        b = np.zeros((4, 3))
        b[:, (k + 1) % 3] = s[:, 0]
        b[:, (k + 2) % 3] = s[:, 1] * phi
        blocks.append(b)
    V = np.concatenate(blocks)
    d = np.linalg.norm(V[:, None] - V[None], axis=2)
    A = np.isclose(d, 2.0)
    i, j, k = np.nonzero(A[:, :, None] & A[:, None, :] & A[None, :, :])
    sel = (i < j) & (j < k)
    F = np.stack([i[sel], j[sel], k[sel]], axis=1)
    flip = np.linalg.det(V[F]) < 0
    F[flip] = F[flip][:, [0, 2, 1]]
    return V, F.astype(np.int64)


# --------------------------------------------------------------------------- surfaces


def icosphere(subdivisions=2, radius=1.0):
    r"""Icosphere: a subdivided icosahedron projected to a sphere.

    Parameters
    ----------
    subdivisions : int, default 2
        Number of 1-to-4 subdivisions (>= 0). Each splits every triangle into 4 at its edge
        midpoints (one new vertex per edge) and projects the new vertices to the sphere.
    radius : float, default 1.0
        Sphere radius (> 0).

    Returns
    -------
    V : ndarray of float64, shape (10 * 4**subdivisions + 2, 3)
        Vertices, all at distance ``radius`` from the origin.
    F : ndarray of int64, shape (20 * 4**subdivisions, 3)
        Triangles, oriented with outward normals.

    Raises
    ------
    ValueError
        If ``subdivisions`` is not an integer >= 0 or ``radius`` is not a finite number > 0.

    Examples
    --------
    >>> V, F = icosphere(0)
    >>> V.shape, F.shape
    ((12, 3), (20, 3))
    >>> icosphere(2)[1].shape
    (320, 3)
    """
    subdivisions = _int_arg("subdivisions", subdivisions, 0)
    radius = _pos_arg("radius", radius)
    V, F = _icosahedron()
    V = V / np.linalg.norm(V, axis=1, keepdims=True)
    for _ in range(subdivisions):
        e = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 3, 2), axis=2)
        edges, inv = np.unique(e.reshape(-1, 2), axis=0, return_inverse=True)
        mid = V[edges].mean(axis=1)
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = inv.reshape(-1, 3) + len(V)  # midpoints of edges (01, 12, 20)
        a, b, c = F.T
        ab, bc, ca = m.T
        F = np.concatenate([np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1),
                            np.stack([c, ca, bc], 1), np.stack([ab, bc, ca], 1)])
        V = np.concatenate([V, mid])
    return np.ascontiguousarray(V * radius, dtype=np.float64), F.astype(np.int64)


def torus(R=1.0, r=0.4, n_major=24, n_minor=12, staggered=False):
    r"""Parametric torus of revolution around the z axis.

    The vertex ``(i, j)`` sits at major angle :math:`u = 2\pi i / n_{major}` and minor angle
    :math:`v = 2\pi j / n_{minor}`:
    :math:`((R + r\cos v)\cos u, (R + r\cos v)\sin u, r\sin v)`. Each grid quad is split into
    2 triangles. With ``staggered=True`` every odd ring is shifted by half a cell in ``u`` and
    the triangles follow the shifted lattice: with the default proportions (``n_major = 2
    n_minor``) all triangles are acute, so the circumcentric (cotan) Hodge star is positive,
    whereas the plain grid has right-angled pairs (zero cotan weights on the diagonals).

    Parameters
    ----------
    R : float, default 1.0
        Major radius (> r).
    r : float, default 0.4
        Minor (tube) radius (> 0).
    n_major : int, default 24
        Cells around the z axis (>= 3).
    n_minor : int, default 12
        Cells around the tube (>= 3; even when ``staggered``).
    staggered : bool, default False
        Shift odd rings by half a cell (a near-equilateral lattice).

    Returns
    -------
    V : ndarray of float64, shape (n_major * n_minor, 3)
    F : ndarray of int64, shape (2 * n_major * n_minor, 3)
        Outward-oriented triangles; Euler characteristic 0.

    Raises
    ------
    ValueError
        If a radius is not positive, ``R <= r``, or a cell count is below 3.

    Examples
    --------
    >>> V, F = torus()
    >>> V.shape, F.shape
    ((288, 3), (576, 3))
    """
    R, r = _pos_arg("R", R), _pos_arg("r", r)
    if R <= r:
        raise ValueError(f"need R > r for an embedded torus, got R={R}, r={r}")
    n_major = _int_arg("n_major", n_major, 3, _PERIODIC)
    n_minor = _int_arg("n_minor", n_minor, 3, _PERIODIC)
    if staggered and n_minor % 2:
        raise ValueError(f"a staggered torus needs an even n_minor, got {n_minor}")
    I, J = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    U = 2.0 * np.pi * (I + (0.5 * (J % 2) if staggered else 0.0)) / n_major
    W = 2.0 * np.pi * J / n_minor
    rho = R + r * np.cos(W)
    V = np.stack([rho * np.cos(U), rho * np.sin(U), r * np.sin(W)], axis=-1).reshape(-1, 3)
    if staggered:
        def vid(i, j):
            return (i % n_major) * n_minor + (j % n_minor)

        i, j = I.ravel(), J.ravel()
        a, b, c, d = vid(i, j), vid(i + 1, j), vid(i, j + 1), vid(i + 1, j + 1)
        even = (j % 2) == 0
        t1 = np.where(even[:, None], np.stack([a, b, c], 1), np.stack([a, d, c], 1))
        t2 = np.where(even[:, None], np.stack([b, d, c], 1), np.stack([a, b, d], 1))
        F = np.concatenate([t1, t2]).astype(np.int64)
        return np.ascontiguousarray(V, dtype=np.float64), F
    # d/du x d/dv points outward, so parameter order (i, j) gives outward triangles
    Q = _grid_quads(n_major, n_minor,
                    lambda i, j: (i % n_major) * n_minor + (j % n_minor))
    return np.ascontiguousarray(V, dtype=np.float64), _quads_to_tris(Q)


def genus_surface(g, resolution=2, smooth=10):
    r"""Closed orientable surface of genus ``g``: the boundary of a holed voxel slab.

    The solid is a ``(2g+1) x 3 x 1`` block of unit voxels with the ``g`` voxels
    ``(2k+1, 1, 0)``, ``k = 0, ..., g-1``, removed (square holes through the slab, separated by
    solid voxels, so that no two solid voxels touch only along an edge or at a vertex). Each
    voxel is split into ``resolution**3`` sub-voxels; every face between a solid and an empty
    sub-voxel becomes 2 triangles oriented outward, and coincident corners are merged. Then
    ``smooth`` steps of uniform (umbrella) Laplacian smoothing round the shape: each step is
    :math:`x \leftarrow x + \lambda(\bar x_{nbrs} - x)` with :math:`\lambda = 0.5` followed by
    the same with :math:`\mu = -0.53` (Taubin's pair; plain Laplacian steps would shrink the
    one-voxel-thick slab to a fraction of its volume). A step that would make any triangle
    turn by more than about 80 degrees from its voxel face normal, or become nearly flat, is
    not applied and smoothing stops there (this only happens for ``resolution = 1``), so the
    result never has degenerate or inverted triangles.

    Parameters
    ----------
    g : int
        Genus (>= 0). ``g = 0`` gives a (smoothed) box, a topological sphere.
    resolution : int, default 2
        Sub-voxels per unit voxel edge (>= 1).
    smooth : int, default 10
        Number of Laplacian smoothing steps (>= 0); 0 keeps the voxel surface.

    Returns
    -------
    V : ndarray of float64, shape (n, 3)
        Vertices; the unsmoothed block spans ``[0, 2g+1] x [0, 3] x [0, 1]``.
    F : ndarray of int64, shape (m, 3)
        Outward-oriented triangles; ``n - m/2 = 2 - 2g`` (Euler characteristic).

    Raises
    ------
    ValueError
        If ``g < 0``, ``resolution < 1`` or ``smooth < 0`` (or they are not integers).

    Examples
    --------
    >>> V, F = genus_surface(2)
    >>> len(V) - len(F) // 2
    -2
    >>> genus_surface(0, resolution=1, smooth=0)[1].shape
    (28, 3)
    """
    g = _int_arg("g", g, 0)
    s = _int_arg("resolution", resolution, 1)
    smooth = _int_arg("smooth", smooth, 0)

    dims = np.array([(2 * g + 1) * s, 3 * s, s])
    # padded sub-voxel occupancy; voxel coordinate of sub-voxel a is (a - 1) // s
    ix, iy, _ = np.ogrid[0:dims[0] + 2, 0:dims[1] + 2, 0:dims[2] + 2]
    X, Y = (ix - 1) // s, (iy - 1) // s
    solid = np.zeros(tuple(dims + 2), dtype=bool)
    solid[1:-1, 1:-1, 1:-1] = True
    solid &= ~((X % 2 == 1) & (Y == 1))

    lattice = dims + 3  # lattice points of the padded voxel grid per axis
    eye = np.eye(3, dtype=np.int64)
    quads = []
    for d in range(3):
        d1, d2 = (d + 1) % 3, (d + 2) % 3
        jump = np.diff(solid.astype(np.int8), axis=d)  # -1: solid below, +1: solid above
        pos = np.argwhere(jump != 0)
        outward_plus = jump[tuple(pos.T)] < 0
        base = pos + eye[d]  # the face lies in the lattice plane between the two voxels
        corners = np.stack([base, base + eye[d1], base + eye[d1] + eye[d2], base + eye[d2]],
                           axis=1)  # normal e_d1 x e_d2 = +e_d
        corners[~outward_plus] = corners[~outward_plus][:, ::-1]
        # alternate the split diagonal in a checkerboard (a more isotropic mesh)
        parity = (base.sum(axis=1) % 2).astype(bool)
        corners[parity] = np.roll(corners[parity], 1, axis=1)
        quads.append(np.ravel_multi_index(tuple(np.moveaxis(corners, -1, 0)), tuple(lattice)))
    Q = np.concatenate(quads)
    used, inv = np.unique(Q, return_inverse=True)
    Q = inv.reshape(Q.shape)
    V = (np.stack(np.unravel_index(used, tuple(lattice)), axis=1) - 1.0) / s
    F = _quads_to_tris(Q)

    if smooth:
        E = _unique_edges(F)
        n = len(V)
        deg = np.bincount(E.ravel(), minlength=n).astype(np.float64)
        n0 = triangle_double_normals(V, F)
        a0 = np.linalg.norm(n0, axis=1)
        n0 /= a0[:, None]
        for _ in range(smooth):
            W = V
            for lam in (0.5, -0.53):  # Taubin pair: smooth, then re-inflate
                nbr = np.zeros_like(W)
                np.add.at(nbr, E[:, 0], W[E[:, 1]])
                np.add.at(nbr, E[:, 1], W[E[:, 0]])
                W = W + lam * (nbr / deg[:, None] - W)
            nn = triangle_double_normals(W, F)
            # projected area on the voxel normal: > 0 (no flip), not small (no degeneracy)
            if np.min(np.einsum("ij,ij->i", nn, n0) / a0) < _MIN_PROJECTED_AREA:
                break
            V = W
    return np.ascontiguousarray(V, dtype=np.float64), F


def moebius_strip(n=12, width=0.3):
    r"""Open, non-orientable Moebius strip, 2 cells across.

    Vertex ``(i, j)``, ``i < n``, ``j in {0, 1, 2}`` sits at :math:`u = 2\pi i/n`,
    :math:`w = \mathrm{width}\,(j - 1)/2`:
    :math:`((1 + w\cos\frac u2)\cos u, (1 + w\cos\frac u2)\sin u, w\sin\frac u2)`; going once
    around identifies ``(n, j)`` with ``(0, 2 - j)``.

    Parameters
    ----------
    n : int, default 12
        Cells around the strip (>= 3).
    width : float, default 0.3
        Width of the strip (0 < width < 2); the centre circle has radius 1.

    Returns
    -------
    V : ndarray of float64, shape (3n, 3)
    F : ndarray of int64, shape (4n, 3)
        Triangles; Euler characteristic 0, one boundary circle of ``2n`` edges.

    Raises
    ------
    ValueError
        If ``n < 3`` or ``width`` is not in (0, 2).

    Examples
    --------
    >>> V, F = moebius_strip()
    >>> V.shape, F.shape
    ((36, 3), (48, 3))
    """
    n = _int_arg("n", n, 3, _PERIODIC)
    width = _pos_arg("width", width)
    if width >= 2.0:
        raise ValueError(f"width must be < 2 (the centre circle has radius 1), got {width}")
    i, j = np.meshgrid(np.arange(n), np.arange(3), indexing="ij")
    u = 2.0 * np.pi * i / n
    w = width * (j - 1) / 2.0
    rho = 1.0 + w * np.cos(u / 2)
    V = np.stack([rho * np.cos(u), rho * np.sin(u), w * np.sin(u / 2)], -1).reshape(-1, 3)

    def vid(i, j):
        wrap = i >= n
        return (i % n) * 3 + np.where(wrap, 2 - j, j)

    Q = _grid_quads(n, 2, vid)
    return np.ascontiguousarray(V, dtype=np.float64), _quads_to_tris(Q)


def klein_bottle(n=8, m=6):
    r"""Klein bottle from an ``n x m`` grid, immersed in R^3 as the figure-8 bottle.

    Vertex ``(i, j)``, ``i < n``, ``j < m``; the grid is periodic in ``j`` (``(i, m) ~ (i, 0)``)
    and twisted in ``i``: ``(n, j) ~ (0, m - 1 - j)``. The coordinates use
    :math:`u = 2\pi i/n`, :math:`v = 2\pi(j + \tfrac12)/m` in the figure-8 immersion
    :math:`((2 + c)\cos u, (2 + c)\sin u, \sin\frac u2\sin v + \cos\frac u2\sin 2v)`,
    :math:`c = \cos\frac u2\sin v - \sin\frac u2\sin 2v` (self-intersecting, but no two vertices
    coincide); only the combinatorics matter.

    Parameters
    ----------
    n : int, default 8
        Cells along the twisted direction (>= 3).
    m : int, default 6
        Cells along the periodic direction (>= 3).

    Returns
    -------
    V : ndarray of float64, shape (n * m, 3)
    F : ndarray of int64, shape (2 * n * m, 3)
        Triangles of a closed non-orientable surface: Betti numbers ``[1, 2, 1]`` over Z2,
        ``[1, 1, 0]`` over Z3.

    Raises
    ------
    ValueError
        If ``n < 3`` or ``m < 3``.

    Examples
    --------
    >>> V, F = klein_bottle()
    >>> V.shape, F.shape
    ((48, 3), (96, 3))
    """
    n = _int_arg("n", n, 3, _PERIODIC)
    m = _int_arg("m", m, 3, _PERIODIC)
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    u = 2.0 * np.pi * i / n
    v = 2.0 * np.pi * (j + 0.5) / m
    c = np.cos(u / 2) * np.sin(v) - np.sin(u / 2) * np.sin(2 * v)
    V = np.stack([(2 + c) * np.cos(u), (2 + c) * np.sin(u),
                  np.sin(u / 2) * np.sin(v) + np.cos(u / 2) * np.sin(2 * v)], -1)

    def vid(i, j):
        wrap = i >= n
        return (i % n) * m + np.where(wrap, m - 1 - j % m, j % m)

    Q = _grid_quads(n, m, vid)
    return np.ascontiguousarray(V.reshape(-1, 3), dtype=np.float64), _quads_to_tris(Q)


def projective_plane():
    r"""Minimal triangulation of the real projective plane (6 vertices, 10 triangles).

    The quotient of the icosahedron by the antipodal map: each vertex class is represented
    by the icosahedron vertex ``x`` with ``x . (1, 2, 3) > 0``, and each antipodal pair of faces
    gives one triangle.

    Returns
    -------
    V : ndarray of float64, shape (6, 3)
        Representative icosahedron vertices (unit length).
    F : ndarray of int64, shape (10, 3)
        Triangles; Betti numbers ``[1, 1, 1]`` over Z2, ``[1, 0, 0]`` over Z3.

    Examples
    --------
    >>> V, F = projective_plane()
    >>> V.shape, F.shape
    ((6, 3), (10, 3))
    """
    V, F = _icosahedron()
    up = V @ np.array([1.0, 2.0, 3.0]) > 0
    rep = np.nonzero(up)[0]
    cls = np.empty(len(V), dtype=np.int64)
    cls[rep] = np.arange(len(rep))
    anti = np.argmin(np.linalg.norm(V[:, None] + V[None], axis=2), axis=1)
    cls[~up] = cls[anti[~up]]
    G = cls[F]
    _, first = np.unique(np.sort(G, axis=1), axis=0, return_index=True)
    G = G[np.sort(first)]
    Vr = V[rep] / np.linalg.norm(V[rep], axis=1, keepdims=True)
    return np.ascontiguousarray(Vr, dtype=np.float64), G.astype(np.int64)


def single_triangle():
    r"""The triangle ``(0,0,0), (1,0,0), (0,1,0)``, normal +z.

    Returns
    -------
    V : ndarray of float64, shape (3, 3)
    F : ndarray of int64, shape (1, 3)
        ``[[0, 1, 2]]``.

    Examples
    --------
    >>> V, F = single_triangle()
    >>> F.tolist()
    [[0, 1, 2]]
    """
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return V, np.array([[0, 1, 2]], dtype=np.int64)


def two_triangles():
    r"""The unit square split along the diagonal from ``(1,0)`` to ``(0,1)``, normals +z.

    Returns
    -------
    V : ndarray of float64, shape (4, 3)
        ``(0,0,0), (1,0,0), (0,1,0), (1,1,0)``.
    F : ndarray of int64, shape (2, 3)
        ``[[0, 1, 2], [1, 3, 2]]``.

    Examples
    --------
    >>> V, F = two_triangles()
    >>> F.tolist()
    [[0, 1, 2], [1, 3, 2]]
    """
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    return V, np.array([[0, 1, 2], [1, 3, 2]], dtype=np.int64)


# --------------------------------------------------------------------------- tetrahedra


def single_tet():
    r"""The unit corner tetrahedron ``(0,0,0), (1,0,0), (0,1,0), (0,0,1)`` (volume 1/6).

    Returns
    -------
    V : ndarray of float64, shape (4, 3)
    T : ndarray of int64, shape (1, 4)
        ``[[0, 1, 2, 3]]``, positively oriented.

    Examples
    --------
    >>> V, T = single_tet()
    >>> T.tolist()
    [[0, 1, 2, 3]]
    """
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    return V, np.array([[0, 1, 2, 3]], dtype=np.int64)


def kuhn_grid(shape, lower=(0.0, 0.0, 0.0), upper=(1.0, 1.0, 1.0), keep=None):
    r"""Box ``[lower, upper]`` split into ``nx x ny x nz`` cubes, 6 Kuhn tetrahedra per cube.

    Every cube is split along its main diagonal from its corner ``(0,0,0)`` to ``(1,1,1)``:
    for each permutation ``p`` of the axes, the tetrahedron on the path
    ``0 -> e_p0 -> e_p0 + e_p1 -> e_p0 + e_p1 + e_p2``. The split is the same in every cube,
    so neighbouring cubes share their face triangulations (the mesh is conforming).

    Parameters
    ----------
    shape : sequence of 3 ints
        Number of cubes ``(nx, ny, nz)`` along each axis (each >= 1).
    lower, upper : sequence of 3 floats, default (0, 0, 0) and (1, 1, 1)
        Opposite corners of the box, ``lower < upper`` componentwise.
    keep : ndarray of bool, shape (nx, ny, nz), optional
        Which cubes to include (default all). Vertices of no kept cube are dropped and the
        rest renumbered (in grid order). Not modified.

    Returns
    -------
    V : ndarray of float64, shape (n, 3)
        Grid vertices, ``(nx+1)(ny+1)(nz+1)`` of them when ``keep`` is None, in C order of
        the index ``(i, j, k)``.
    T : ndarray of int64, shape (6 * number of kept cubes, 4)
        Tetrahedra, all with positive signed volume.

    Raises
    ------
    ValueError
        If ``shape`` is not 3 integers >= 1, ``lower``/``upper`` are not 3 finite numbers
        with ``lower < upper``, or ``keep`` has the wrong shape or selects no cube.

    Examples
    --------
    >>> V, T = kuhn_grid((2, 2, 2))
    >>> V.shape, T.shape
    ((27, 3), (48, 4))
    >>> keep = np.zeros((2, 1, 1), dtype=bool); keep[0] = True
    >>> kuhn_grid((2, 1, 1), keep=keep)[0].shape
    (8, 3)
    """
    try:
        shp = tuple(shape)
    except TypeError:
        raise ValueError(f"shape must be a sequence of 3 integers, got {shape!r}") from None
    if len(shp) != 3:
        raise ValueError(f"shape must have 3 entries (nx, ny, nz), got {shape!r}")
    shp = tuple(_int_arg(f"shape[{a}]", v, 1) for a, v in enumerate(shp))
    lo = np.asarray(lower, dtype=np.float64)
    hi = np.asarray(upper, dtype=np.float64)
    if lo.shape != (3,) or hi.shape != (3,):
        raise ValueError(f"lower and upper must have 3 entries, got {lower!r} and {upper!r}")
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()) or np.any(lo >= hi):
        raise ValueError(f"need finite lower < upper componentwise, got lower={lo.tolist()}, "
                         f"upper={hi.tolist()}")
    if keep is not None:
        k = np.asarray(keep)
        if k.dtype != bool:
            raise ValueError(f"keep must be a boolean array, got dtype {k.dtype}")
        if k.shape != shp:
            raise ValueError(f"keep must have shape {shp}, got {k.shape}")
        if not k.any():
            raise ValueError("keep selects no cube; the result would be empty")
        keep = k
    T = _kuhn_tets(shp, (False, False, False), keep)
    idx = np.indices(tuple(np.array(shp) + 1)).reshape(3, -1).T
    V = lo + idx * ((hi - lo) / np.array(shp))
    if keep is not None:
        V, T = _compact(V, T)
    return np.ascontiguousarray(V, dtype=np.float64), T


def tet_ball(resolution=4):
    r"""Tetrahedralised round 3-ball of radius 1.

    A Kuhn grid of the cube ``[-1, 1]^3`` with ``resolution`` cubes per side, mapped radially
    onto the unit ball (:math:`x \mapsto x\,\|x\|_\infty / \|x\|_2`), which keeps every
    tetrahedron positive. Betti numbers ``[1, 0, 0, 0]``.

    Parameters
    ----------
    resolution : int, default 4
        Cubes per side (>= 1).

    Returns
    -------
    V : ndarray of float64, shape ((resolution + 1)**3, 3)
        Vertices; the boundary vertices lie on the unit sphere.
    T : ndarray of int64, shape (6 * resolution**3, 4)
        Positively oriented tetrahedra.

    Raises
    ------
    ValueError
        If ``resolution`` is not an integer >= 1.

    Examples
    --------
    >>> V, T = tet_ball()
    >>> V.shape, T.shape
    ((125, 3), (384, 4))
    """
    resolution = _int_arg("resolution", resolution, 1)
    V, T = kuhn_grid((resolution,) * 3, (-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
    r2 = np.linalg.norm(V, axis=1)
    rinf = np.abs(V).max(axis=1)
    scale = np.divide(rinf, r2, out=np.ones_like(r2), where=r2 > 0)
    W = V * scale[:, None]
    return np.ascontiguousarray(W, dtype=np.float64), _orient_tets(W, T, "tet_ball")


def thick_torus(R=1.0, r=0.4, thickness=0.15, n_major=16, n_minor=8, n_layers=2):
    r"""Torus shell :math:`T^2 \times [0, 1]` as tetrahedra.

    Vertex ``(i, j, k)`` sits at major angle :math:`u = 2\pi i/n_{major}`, minor angle
    :math:`v = 2\pi j/n_{minor}` and tube radius
    :math:`\rho = r - t/2 + t\,k/n_{layers}` (``t = thickness``):
    :math:`((R + \rho\cos v)\cos u, (R + \rho\cos v)\sin u, \rho\sin v)`. The index grid is
    periodic in ``i`` and ``j``; each cell is split into 6 Kuhn tetrahedra by index.
    Betti numbers ``[1, 2, 1, 0]``; the boundary is two tori (``k = 0`` and ``k = n_layers``).

    Parameters
    ----------
    R : float, default 1.0
        Major radius (> r + thickness/2).
    r : float, default 0.4
        Mid tube radius (> thickness/2).
    thickness : float, default 0.15
        Shell thickness (> 0).
    n_major, n_minor : int, default 16 and 8
        Cells around the major and the minor circle (>= 3).
    n_layers : int, default 2
        Cells across the shell (>= 1).

    Returns
    -------
    V : ndarray of float64, shape (n_major * n_minor * (n_layers + 1), 3)
    T : ndarray of int64, shape (6 * n_major * n_minor * n_layers, 4)
        Positively oriented tetrahedra.

    Raises
    ------
    ValueError
        For non-positive sizes, ``thickness >= 2r``, ``R <= r + thickness/2``, cell counts
        below the minimum, or a grid too coarse to embed with positive tetrahedra.

    Examples
    --------
    >>> V, T = thick_torus()
    >>> V.shape, T.shape
    ((384, 3), (1536, 4))
    """
    R, r, t = _pos_arg("R", R), _pos_arg("r", r), _pos_arg("thickness", thickness)
    if t >= 2 * r:
        raise ValueError(f"thickness must be < 2r (inner tube radius > 0), got "
                         f"thickness={t}, r={r}")
    if R <= r + t / 2:
        raise ValueError(f"need R > r + thickness/2 for an embedded shell, got R={R}, r={r}, "
                         f"thickness={t}")
    n_major = _int_arg("n_major", n_major, 3, _PERIODIC)
    n_minor = _int_arg("n_minor", n_minor, 3, _PERIODIC)
    n_layers = _int_arg("n_layers", n_layers, 1)
    i, j, k = np.indices((n_major, n_minor, n_layers + 1)).reshape(3, -1)
    u = 2.0 * np.pi * i / n_major
    v = 2.0 * np.pi * j / n_minor
    rho = r - t / 2 + t * k / n_layers
    a = R + rho * np.cos(v)
    V = np.stack([a * np.cos(u), a * np.sin(u), rho * np.sin(v)], axis=1)
    T = _kuhn_tets((n_major, n_minor, n_layers), (True, True, False))
    return np.ascontiguousarray(V, dtype=np.float64), _orient_tets(V, T, "thick_torus")


def solid_torus(R=1.0, r=0.4, n_major=16, n_cross=4):
    r"""Solid torus :math:`D^2 \times S^1` with a square cross-section, as tetrahedra.

    Vertex ``(i, j, k)`` sits at major angle :math:`u = 2\pi i/n_{major}` with offsets
    :math:`a = r(2j/n_{cross} - 1)` (radial) and :math:`b = r(2k/n_{cross} - 1)` (height):
    :math:`((R + a)\cos u, (R + a)\sin u, b)`. The grid is periodic in ``i``; each cell is split
    into 6 Kuhn tetrahedra by index. Betti numbers ``[1, 1, 0, 0]``.

    Parameters
    ----------
    R : float, default 1.0
        Major radius (> r).
    r : float, default 0.4
        Half side of the square cross-section (> 0).
    n_major : int, default 16
        Cells around the major circle (>= 3).
    n_cross : int, default 4
        Cells per side of the cross-section (>= 1).

    Returns
    -------
    V : ndarray of float64, shape (n_major * (n_cross + 1)**2, 3)
    T : ndarray of int64, shape (6 * n_major * n_cross**2, 4)
        Positively oriented tetrahedra.

    Raises
    ------
    ValueError
        For non-positive radii, ``R <= r``, cell counts below the minimum, or a grid too
        coarse to embed with positive tetrahedra.

    Examples
    --------
    >>> V, T = solid_torus()
    >>> V.shape, T.shape
    ((400, 3), (1536, 4))
    """
    R, r = _pos_arg("R", R), _pos_arg("r", r)
    if R <= r:
        raise ValueError(f"need R > r for an embedded solid torus, got R={R}, r={r}")
    n_major = _int_arg("n_major", n_major, 3, _PERIODIC)
    n_cross = _int_arg("n_cross", n_cross, 1)
    i, j, k = np.indices((n_major, n_cross + 1, n_cross + 1)).reshape(3, -1)
    u = 2.0 * np.pi * i / n_major
    a = R + r * (2.0 * j / n_cross - 1.0)
    b = r * (2.0 * k / n_cross - 1.0)
    V = np.stack([a * np.cos(u), a * np.sin(u), b], axis=1)
    T = _kuhn_tets((n_major, n_cross, n_cross), (True, False, False))
    return np.ascontiguousarray(V, dtype=np.float64), _orient_tets(V, T, "solid_torus")

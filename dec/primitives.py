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
    "annulus",
    "cylinder",
    "disk",
    "genus_surface",
    "holed_genus_surface",
    "holed_torus",
    "icosphere",
    "klein_bottle",
    "kuhn_grid",
    "moebius_strip",
    "pair_of_pants",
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


# --------------------------------------------------------------------------- open surfaces


def _components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Component label (0, 1, ...) of each of ``n`` nodes of the graph with edges ``(a, b)``.

    Minimum-label propagation with pointer jumping: every label is the index of a node of the
    same component and never increases, so the loop ends; at its end the two ends of every edge
    carry the same label.
    """
    lab = np.arange(n)
    a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    while True:
        m = np.minimum(lab[a], lab[b])
        new = lab.copy()
        for t in (a, b, lab[a], lab[b]):
            np.minimum.at(new, t, m)
        while True:  # pointer jumping: new[i] <= i, so this ends
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, lab):
            break
        lab = new
    return np.unique(lab, return_inverse=True)[1].astype(np.int64)


def _edge_face_counts(F: np.ndarray):
    """Sorted undirected edges of ``F`` and the number of triangles at each."""
    e = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    return np.unique(e, axis=0, return_counts=True)


def _vertex_fans(F: np.ndarray, n: int):
    """The fans around the vertices of a triangle array (at most 2 triangles per edge).

    Returns the fan label of each corner ``3 f + k`` (corners of one vertex that are linked
    through shared edges at that vertex have the same label) and the number of fans at each of
    the ``n`` vertices (0 for an unreferenced vertex, 1 for a manifold vertex, more for a
    bow-tie).
    """
    v = F.ravel()
    corner = np.arange(3 * len(F))
    nxt, prv = F[:, [1, 2, 0]].ravel(), F[:, [2, 0, 1]].ravel()
    keys = np.concatenate([v * n + nxt, v * n + prv])  # (vertex, other end of an edge at it)
    owner = np.concatenate([corner, corner])
    order = np.argsort(keys, kind="stable")
    keys, owner = keys[order], owner[order]
    same = keys[1:] == keys[:-1]
    lab = _components(len(corner), owner[:-1][same], owner[1:][same])
    pairs = np.unique(v * (3 * len(F)) + lab)
    return lab, np.bincount(pairs // (3 * len(F)), minlength=n)


def _boundary_loops(F: np.ndarray, n: int):
    """Boundary edges of ``F``, a loop label per edge and the boundary degree per vertex."""
    E, counts = _edge_face_counts(F)
    B = E[counts == 1]
    deg = np.bincount(B.ravel(), minlength=n)
    if len(B) == 0:
        return B, np.zeros(0, dtype=np.int64), deg
    vlab = _components(n, B[:, 0], B[:, 1])
    return B, np.unique(vlab[B[:, 0]], return_inverse=True)[1].astype(np.int64), deg


def _face_components(F: np.ndarray) -> int:
    """Number of pieces of ``F`` connected through shared edges."""
    e = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    keys = e[:, 0] * (int(F.max()) + 1) + e[:, 1]
    face = np.repeat(np.arange(len(F)), 3)
    order = np.argsort(keys, kind="stable")
    keys, face = keys[order], face[order]
    same = keys[1:] == keys[:-1]
    return int(_components(len(F), face[:-1][same], face[1:][same]).max()) + 1


def _cut_holes(V: np.ndarray, F: np.ndarray, centres, radius: float):
    r"""Cut one hole around each centre out of a manifold triangle mesh.

    Every triangle whose centroid lies within ``radius`` of a centre is removed. Vertices that
    are then pinch points (bow-ties: their triangles form several fans) are repaired by also
    removing every fan but the largest (most triangles; the first in triangle order on a tie)
    at them, repeatedly. Unreferenced vertices are dropped and the rest renumbered in order
    (:func:`_compact`); the remaining triangles keep their order and orientation.

    The result is checked: every centre removed at least one triangle and no triangle is near
    two centres, the surface has as many pieces as before, every boundary vertex lies on
    exactly 2 boundary edges (simple loops), there are ``len(centres)`` more boundary loops,
    each of the new loops is nearest to a different centre, and the Euler characteristic has
    dropped by ``len(centres)`` (so each removed region was a disc).

    Raises
    ------
    ValueError
        If a check fails (hole too small for the mesh, holes overlapping or cutting the surface
        apart); the message says which.
    """
    C = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    k = len(C)
    cen = V[F].mean(axis=1)
    near = np.linalg.norm(cen[:, None, :] - C[None, :, :], axis=2) < radius  # (m, k)
    hits = near.sum(axis=0)
    if np.any(hits == 0):
        raise ValueError(f"hole {int(np.argmin(hits))} removes no triangle: the hole radius "
                         f"{radius:g} is below the mesh spacing; use a larger radius or a finer "
                         f"mesh")
    if np.any(near.sum(axis=1) > 1):
        raise ValueError(f"holes overlap: a triangle lies within {radius:g} of two centres; use "
                         f"a smaller hole radius or fewer holes")
    n = len(V)
    _, b_before, _ = _boundary_loops(F, n)
    loops_before = int(b_before.max()) + 1 if len(b_before) else 0
    chi_before = n - len(_edge_face_counts(F)[0]) + len(F)
    pieces = _face_components(F)

    G = F[~near.any(axis=1)]
    while len(G):
        lab, nfans = _vertex_fans(G, n)
        bad = np.nonzero(nfans > 1)[0]
        if not bad.size:
            break
        v = G.ravel()
        at_bad = np.isin(v, bad)
        # size of each fan (corners per label); keep the largest at each bad vertex
        size = np.bincount(lab, minlength=len(v))
        cand = np.nonzero(at_bad)[0]
        score = size[lab[cand]] * len(v) - lab[cand]  # larger fan, then lower label
        order = np.lexsort((-score, v[cand]))
        cand_sorted = cand[order]
        first = np.ones(len(cand_sorted), dtype=bool)
        first[1:] = v[cand_sorted[1:]] != v[cand_sorted[:-1]]
        keep_lab = np.full(n, -1)
        keep_lab[v[cand_sorted[first]]] = lab[cand_sorted[first]]
        drop_corner = at_bad & (lab != keep_lab[v])
        G = G[~drop_corner.reshape(-1, 3).any(axis=1)]
    if len(G) == 0:
        raise ValueError("the holes remove the whole surface; use a smaller hole radius")

    if _face_components(G) != pieces:
        raise ValueError("the holes cut the surface into pieces; use a smaller hole radius or "
                         "fewer holes")
    B, loop, deg = _boundary_loops(G, n)
    if np.any((deg != 0) & (deg != 2)):
        raise ValueError("a boundary loop is not simple (a vertex on more than 2 boundary "
                         "edges); use a different hole radius")
    nloops = int(loop.max()) + 1 if len(loop) else 0
    chi = len(np.unique(G)) - len(_edge_face_counts(G)[0]) + len(G)
    if nloops != loops_before + k or chi != chi_before - k:
        raise ValueError(f"the holes do not cut {k} disc(s): {nloops - loops_before} new "
                         f"boundary loop(s), Euler characteristic {chi_before} -> {chi}; use a "
                         f"smaller hole radius or fewer holes")
    # each new loop belongs to a different centre (the loops that existed before are far)
    d = np.linalg.norm(V[B[:, 0]][:, None, :] - C[None, :, :], axis=2)  # (edges, k)
    dmin = np.full((nloops, k), np.inf)
    np.minimum.at(dmin, loop, d)
    new_loops = np.argsort(dmin.min(axis=1))[:k]
    owner = np.argmin(dmin[new_loops], axis=1)
    if len(np.unique(owner)) != k:
        raise ValueError("two boundary loops surround the same hole; use a different hole "
                         "radius")
    return _compact(V, G)


def _staggered_band(n_around: int, n_across: int) -> np.ndarray:
    """Triangles of a band periodic in ``i`` (``n_around`` cells) with ``n_across`` cell rows.

    Vertex ``(i, j)``, ``j = 0..n_across``, has index ``j * n_around + i % n_around``; odd rows
    are meant to sit half a cell further in ``i``. Each cell gives the two triangles of that
    shifted lattice, oriented like the ``(i, j)`` parameter plane.
    """
    I, J = np.meshgrid(np.arange(n_around), np.arange(n_across), indexing="ij")
    i, j = I.ravel(), J.ravel()

    def vid(i, j):
        return j * n_around + i % n_around

    a, b, c, d = vid(i, j), vid(i + 1, j), vid(i, j + 1), vid(i + 1, j + 1)
    even = (j % 2 == 0)[:, None]
    t1 = np.where(even, np.stack([a, b, c], 1), np.stack([a, d, c], 1))
    t2 = np.where(even, np.stack([b, d, c], 1), np.stack([a, b, d], 1))
    return np.concatenate([t1, t2]).astype(np.int64)


def _alternating_band(n_around: int, n_across: int) -> np.ndarray:
    """Like :func:`_staggered_band` on the unshifted lattice, diagonals in a checkerboard."""
    I, J = np.meshgrid(np.arange(n_around), np.arange(n_across), indexing="ij")
    i, j = I.ravel(), J.ravel()

    def vid(i, j):
        return j * n_around + i % n_around

    a, b, c, d = vid(i, j), vid(i + 1, j), vid(i, j + 1), vid(i + 1, j + 1)
    even = ((i + j) % 2 == 0)[:, None]
    t1 = np.where(even, np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    t2 = np.where(even, np.stack([a, d, c], 1), np.stack([b, d, c], 1))
    return np.concatenate([t1, t2]).astype(np.int64)


def disk(n_rings=8, n_sectors=None, radius=1.0):
    r"""Planar disc :math:`x^2 + y^2 \le \mathrm{radius}^2` in the plane ``z = 0``.

    Genus ``g = 0`` with ``b = 1`` boundary loop: Betti numbers ``[1, 0, 0]``
    (:math:`b_1 = 2g + b - 1 = 0`), Euler characteristic 1.

    A centre vertex and ``n_rings`` concentric rings: ring ``k`` (``k = 1..n_rings``) has
    radius :math:`\mathrm{radius}\,k/n_{rings}` and ``n_sectors * k`` equally spaced vertices,
    the first at angle 0, so the tangential spacing stays close to the radial spacing. The
    band between rings ``k - 1`` and ``k`` is split into ``n_sectors`` sectors of ``k``
    triangles with a base on ring ``k`` and ``k - 1`` with a base on ring ``k - 1``. With the
    default 6 sectors this is the hexagonal pattern of near-equilateral triangles, bent onto
    circles; no angle is below about 40 degrees.

    Parameters
    ----------
    n_rings : int, default 8
        Number of rings (>= 1); the radial spacing is ``radius / n_rings``.
    n_sectors : int, optional
        Number of triangles around the centre (>= 3); default 6.
    radius : float, default 1.0
        Radius of the disc (> 0).

    Returns
    -------
    V : ndarray of float64, shape (1 + n_sectors * n_rings * (n_rings + 1) / 2, 3)
        Vertices, the centre first and then ring by ring; the ``n_sectors * n_rings`` vertices
        of the last ring lie on the circle of radius ``radius``.
    F : ndarray of int64, shape (n_sectors * n_rings**2, 3)
        Triangles, oriented with normal +z (counter-clockwise seen from above).

    Raises
    ------
    ValueError
        If ``n_rings < 1``, ``n_sectors < 3`` or ``radius`` is not a finite number > 0.

    Examples
    --------
    >>> V, F = disk(2)
    >>> V.shape, F.shape
    ((19, 3), (24, 3))
    """
    n_rings = _int_arg("n_rings", n_rings, 1)
    s = 6 if n_sectors is None else _int_arg("n_sectors", n_sectors, 3)
    radius = _pos_arg("radius", radius)
    k = np.repeat(np.arange(1, n_rings + 1), s * np.arange(1, n_rings + 1))
    start = 1 + s * (k - 1) * k // 2  # index of the first vertex of ring k
    t = np.arange(len(k)) + 1 - start
    ang = 2.0 * np.pi * t / (s * k)
    rad = radius * k / n_rings
    V = np.zeros((len(k) + 1, 3))
    V[1:, 0], V[1:, 1] = rad * np.cos(ang), rad * np.sin(ang)

    def ring(kk, tt):  # vertex t of ring kk (periodic in t); ring 0 is the centre
        return np.where(kk == 0, 0, 1 + s * (kk - 1) * kk // 2 + tt % np.maximum(s * kk, 1))

    # triangles with a base on ring k: outer t, t+1 and inner t - sector (angles match)
    kk = k
    sec = t // kk
    up = np.stack([ring(kk, t), ring(kk, t + 1), ring(kk - 1, t - sec)], axis=1)
    # triangles with a base on ring k - 1 (k >= 2): inner u, u+1 with outer u + sector + 1
    ki = np.repeat(np.arange(2, n_rings + 1), s * np.arange(1, n_rings))
    u = np.arange(len(ki)) - s * (ki - 2) * (ki - 1) // 2
    secu = u // (ki - 1)
    down = np.stack([ring(ki - 1, u), ring(ki, u + secu + 1), ring(ki - 1, u + 1)], axis=1)
    F = np.concatenate([up, down]).astype(np.int64)
    return np.ascontiguousarray(V, dtype=np.float64), F


def annulus(r_in=1.0, r_out=2.0, n_radial=8, n_angular=None, staggered=True):
    r"""Planar annulus :math:`r_{in} \le \sqrt{x^2 + y^2} \le r_{out}` in the plane ``z = 0``.

    Genus ``g = 0`` with ``b = 2`` boundary loops (the two circles): Betti numbers
    ``[1, 1, 0]`` (:math:`b_1 = 2g + b - 1 = 1`), Euler characteristic 0.

    A polar grid: ring ``j = 0..n_radial`` has radius
    :math:`r_j = r_{in} + (r_{out} - r_{in})\,j/n_{radial}` (the first and last exactly
    ``r_in`` and ``r_out``) and ``n_angular`` vertices at angles
    :math:`2\pi(i + \tfrac12 [j\ \mathrm{odd}])/n_{angular}` when ``staggered`` (odd rings
    shifted by half a cell, triangles of that shifted lattice), else :math:`2\pi i/n_{angular}`
    with the quads split along alternating diagonals. The default ``n_angular`` makes the
    cells square at the middle radius, so that doubling ``n_radial`` halves the mesh size
    ``h`` (for convergence studies). Staggered with the default ``n_angular`` (and
    ``h`` small against ``r_in``) every triangle is acute, so the mesh is Delaunay and the
    circumcentric Hodge star is positive; the unshifted grid has nearly right angles.

    Parameters
    ----------
    r_in, r_out : float, default 1.0 and 2.0
        Inner and outer radius, ``0 < r_in < r_out``.
    n_radial : int, default 8
        Cells across the annulus (>= 1).
    n_angular : int, optional
        Cells around (>= 3); default
        :math:`\max(3, \mathrm{round}(\pi (r_{in} + r_{out})\, n_{radial} / (r_{out} - r_{in})))`.
    staggered : bool, default True
        Shift odd rings by half a cell (a near-equilateral, acute lattice).

    Returns
    -------
    V : ndarray of float64, shape ((n_radial + 1) * n_angular, 3)
        Vertices ring by ring, from the inner circle out.
    F : ndarray of int64, shape (2 * n_radial * n_angular, 3)
        Triangles, oriented with normal +z.

    Raises
    ------
    ValueError
        If a radius is not a finite number > 0, ``r_out <= r_in``, ``n_radial < 1``,
        ``n_angular < 3``, or, when ``staggered``, ``n_angular`` so small that a triangle with
        its base on a ring would have its third corner less than half a ring spacing inside
        that base (:math:`r_{out}(1 - \cos(\pi/n_{angular})) > (r_{out} - r_{in})/(2 n_{radial})`).

    Examples
    --------
    >>> V, F = annulus()
    >>> V.shape, F.shape
    ((675, 3), (1200, 3))
    >>> annulus(n_radial=16)[0].shape
    (2567, 3)
    """
    r_in, r_out = _pos_arg("r_in", r_in), _pos_arg("r_out", r_out)
    if r_out <= r_in:
        raise ValueError(f"need r_in < r_out, got r_in={r_in}, r_out={r_out}")
    n_radial = _int_arg("n_radial", n_radial, 1)
    if n_angular is None:
        n_angular = max(3, int(round(np.pi * (r_in + r_out) * n_radial / (r_out - r_in))))
    n_angular = _int_arg("n_angular", n_angular, 3, _PERIODIC)
    dr = (r_out - r_in) / n_radial
    if staggered and r_out * (1.0 - np.cos(np.pi / n_angular)) > 0.5 * dr:
        raise ValueError(f"the staggered annulus is too coarse around for its ring spacing: "
                         f"with n_angular={n_angular} the outer triangles would be flat or "
                         f"inverted (need r_out (1 - cos(pi / n_angular)) <= (r_out - r_in) / "
                         f"(2 n_radial)); use a larger n_angular or staggered=False")
    J, I = np.meshgrid(np.arange(n_radial + 1), np.arange(n_angular), indexing="ij")
    shift = 0.5 * (J % 2) if staggered else 0.0
    ang = 2.0 * np.pi * (I + shift) / n_angular
    rad = r_in + (r_out - r_in) * J / n_radial
    rad[-1] = r_out  # exactly, whatever the rounding of the line above
    V = np.zeros((n_angular * (n_radial + 1), 3))
    V[:, 0], V[:, 1] = (rad * np.cos(ang)).ravel(), (rad * np.sin(ang)).ravel()
    F = (_staggered_band if staggered else _alternating_band)(n_angular, n_radial)
    # the angle grows with i and the radius with j: the (i, j) plane maps to -z, so flip
    return np.ascontiguousarray(V, dtype=np.float64), F[:, [0, 2, 1]].copy()


def cylinder(radius=1.0, height=2.0, n_angular=24, n_height=8):
    r"""Open tube :math:`x^2 + y^2 = \mathrm{radius}^2`, :math:`0 \le z \le \mathrm{height}`.

    Genus ``g = 0`` with ``b = 2`` boundary loops (the end circles): Betti numbers
    ``[1, 1, 0]`` (:math:`b_1 = 2g + b - 1 = 1`), Euler characteristic 0.

    Ring ``j = 0..n_height`` at height :math:`\mathrm{height}\,j/n_{height}` has ``n_angular``
    vertices at angles :math:`2\pi(i + \tfrac12 [j\ \mathrm{odd}])/n_{angular}`, and the
    triangles follow this staggered lattice (as ``torus(staggered=True)``): all are acute
    when the ring spacing exceeds half the chord between neighbours on a ring (true for the
    defaults).

    Parameters
    ----------
    radius : float, default 1.0
        Tube radius (> 0).
    height : float, default 2.0
        Tube length (> 0).
    n_angular : int, default 24
        Cells around (>= 3).
    n_height : int, default 8
        Cells along the axis (>= 1).

    Returns
    -------
    V : ndarray of float64, shape ((n_height + 1) * n_angular, 3)
        Vertices ring by ring from ``z = 0`` up, all at distance ``radius`` from the z axis.
    F : ndarray of int64, shape (2 * n_height * n_angular, 3)
        Triangles, oriented with normals pointing away from the axis.

    Raises
    ------
    ValueError
        If ``radius`` or ``height`` is not a finite number > 0, ``n_angular < 3`` or
        ``n_height < 1``.

    Examples
    --------
    >>> V, F = cylinder()
    >>> V.shape, F.shape
    ((216, 3), (384, 3))
    """
    radius, height = _pos_arg("radius", radius), _pos_arg("height", height)
    n_angular = _int_arg("n_angular", n_angular, 3, _PERIODIC)
    n_height = _int_arg("n_height", n_height, 1)
    J, I = np.meshgrid(np.arange(n_height + 1), np.arange(n_angular), indexing="ij")
    ang = 2.0 * np.pi * (I + 0.5 * (J % 2)) / n_angular
    V = np.stack([radius * np.cos(ang), radius * np.sin(ang), height * J / n_height],
                 axis=-1).reshape(-1, 3)
    # d/dangle x d/dz points away from the axis: the (i, j) orientation is outward
    return np.ascontiguousarray(V, dtype=np.float64), _staggered_band(n_angular, n_height)


def _hole_radius(hole_radius, default: float) -> float:
    return default if hole_radius is None else _pos_arg("hole_radius", hole_radius)


def pair_of_pants(subdivisions=3, radius=1.0, hole_radius=None):
    r"""Pair of pants: an icosphere with 3 round holes around its equator.

    Genus ``g = 0`` with ``b = 3`` boundary loops: Betti numbers ``[1, 2, 0]``
    (:math:`b_1 = 2g + b - 1 = 2`), Euler characteristic -1.

    ``icosphere(subdivisions, radius)`` with the triangles whose centroids lie within
    ``hole_radius`` of one of the points :math:`\mathrm{radius}(\cos\frac{2\pi k}3,
    \sin\frac{2\pi k}3, 0)`, ``k = 0, 1, 2``, removed (and the mesh repaired and checked as
    described in :func:`_cut_holes`).

    Parameters
    ----------
    subdivisions : int, default 3
        Subdivisions of the icosphere (>= 1).
    radius : float, default 1.0
        Sphere radius (> 0).
    hole_radius : float, optional
        Distance from a hole centre within which triangles are removed (> 0); default
        ``0.5 * radius``. It must exceed the mesh spacing and stay below about
        ``0.8 * radius`` (the centres are ``sqrt(3) * radius`` apart).

    Returns
    -------
    V : ndarray of float64, shape (n, 3)
        Vertices on the sphere of radius ``radius``.
    F : ndarray of int64, shape (m, 3)
        Triangles, oriented with outward normals.

    Raises
    ------
    ValueError
        For bad arguments, or a hole radius too small for the mesh or so large that the holes
        merge.

    Examples
    --------
    >>> V, F = pair_of_pants()
    >>> E = np.unique(np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    >>> len(V) - len(E) + len(F)
    -1
    """
    subdivisions = _int_arg("subdivisions", subdivisions, 1)
    radius = _pos_arg("radius", radius)
    rho = _hole_radius(hole_radius, 0.5 * radius)
    V, F = icosphere(subdivisions, radius)
    a = 2.0 * np.pi * np.arange(3) / 3
    C = radius * np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)
    return _cut_holes(V, F, C, rho)


def holed_torus(holes=1, hole_radius=None, **torus_kwargs):
    r"""Torus with ``holes`` round holes cut along its outer equator.

    Genus ``g = 1`` with ``b = holes`` boundary loops: Betti numbers ``[1, 1 + holes, 0]``
    (:math:`b_1 = 2g + b - 1`), Euler characteristic ``-holes``.

    ``torus(**torus_kwargs)`` with the triangles whose centroids lie within ``hole_radius``
    of one of the points :math:`((R + r)\cos u_k, (R + r)\sin u_k, 0)`,
    :math:`u_k = 2\pi (k + \tfrac12)/\mathrm{holes}`, removed (and the mesh repaired and
    checked as described in :func:`_cut_holes`).

    Parameters
    ----------
    holes : int, default 1
        Number of holes (>= 1).
    hole_radius : float, optional
        Distance from a hole centre within which triangles are removed (> 0); default ``r``
        (the hole spans a third of the tube's girth). It must exceed the mesh spacing, stay
        below ``2 r`` (else it cuts the tube) and below about half the distance
        :math:`2(R + r)\sin(\pi/\mathrm{holes})` between neighbouring centres.
    **torus_kwargs
        Passed to :func:`torus` (``R``, ``r``, ``n_major``, ``n_minor``, ``staggered``).

    Returns
    -------
    V : ndarray of float64, shape (n, 3)
    F : ndarray of int64, shape (m, 3)
        Triangles, oriented with outward normals.

    Raises
    ------
    ValueError
        For bad arguments (as :func:`torus`), or a hole radius too small for the mesh or so
        large that holes merge or cut the tube.

    Examples
    --------
    >>> V, F = holed_torus(2)
    >>> E = np.unique(np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    >>> len(V) - len(E) + len(F)
    -2
    """
    holes = _int_arg("holes", holes, 1)
    V, F = torus(**torus_kwargs)
    R = float(torus_kwargs.get("R", 1.0))
    r = float(torus_kwargs.get("r", 0.4))
    rho = _hole_radius(hole_radius, r)
    u = 2.0 * np.pi * (np.arange(holes) + 0.5) / holes
    C = (R + r) * np.stack([np.cos(u), np.sin(u), np.zeros(holes)], axis=1)
    return _cut_holes(V, F, C, rho)


def holed_genus_surface(g=2, holes=3, resolution=2, smooth=10, hole_radius=None):
    r"""Closed genus-``g`` surface (:func:`genus_surface`) with ``holes`` round holes cut.

    Genus ``g`` with ``b = holes`` boundary loops: Betti numbers ``[1, 2g + holes - 1, 0]``
    (:math:`b_1 = 2g + b - 1`), Euler characteristic ``2 - 2g - holes``.

    The hole centres are the top-face centres :math:`(2c + \tfrac12, y, 1)` of the corner
    voxels of the solid columns ``x = 2c`` (``c = 0..g``), on the front bar (``y = 1/2``) and
    the back bar (``y = 5/2``) of the unsmoothed slab, so any two are at least 2 apart:
    ``ceil(holes / 2)`` columns evenly spread from ``c = 0`` on the front bar and
    ``floor(holes / 2)`` evenly spread from ``c = g`` on the back bar. Triangles whose
    centroids lie within ``hole_radius`` of a centre are removed, and the mesh is repaired and
    checked as described in :func:`_cut_holes`.

    Parameters
    ----------
    g : int, default 2
        Genus (>= 0).
    holes : int, default 3
        Number of holes, ``1 <= holes <= 2 (g + 1)``.
    resolution, smooth : int, default 2 and 10
        Passed to :func:`genus_surface`.
    hole_radius : float, optional
        Distance from a hole centre within which triangles are removed (> 0); default 0.6.
        It must exceed the mesh spacing (about ``0.5 / resolution``); up to 0.7 the holes
        stay discs on every resolution (the centres are 2 apart).

    Returns
    -------
    V : ndarray of float64, shape (n, 3)
    F : ndarray of int64, shape (m, 3)
        Triangles, oriented with outward normals.

    Raises
    ------
    ValueError
        For bad arguments (as :func:`genus_surface`), ``holes > 2 (g + 1)``, or a hole radius
        too small for the mesh or so large that holes merge.

    Examples
    --------
    >>> V, F = holed_genus_surface(2, 3)
    >>> E = np.unique(np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    >>> len(V) - len(E) + len(F)
    -5
    """
    g = _int_arg("g", g, 0)
    holes = _int_arg("holes", holes, 1)
    if holes > 2 * (g + 1):
        raise ValueError(f"holes must be <= 2 (g + 1) = {2 * (g + 1)} (two per solid column "
                         f"of the slab), got {holes}")
    rho = _hole_radius(hole_radius, 0.6)
    V, F = genus_surface(g, resolution=resolution, smooth=smooth)
    n_front, n_back = (holes + 1) // 2, holes // 2
    cols = np.concatenate([np.round(np.linspace(0, g, n_front)),
                           np.round(np.linspace(g, 0, n_back))])
    y = np.concatenate([np.full(n_front, 0.5), np.full(n_back, 2.5)])
    C = np.stack([2.0 * cols + 0.5, y, np.ones(holes)], axis=1)
    return _cut_holes(V, F, C, rho)

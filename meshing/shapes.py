r"""Implicit shapes: functions :math:`\phi:\mathbb{R}^3\to\mathbb{R}` whose zero level set is a
closed surface (negative inside, positive outside).

A :class:`Shape` is a callable ``phi(points)`` mapping ``(n, 3)`` points to ``(n,)`` float64
values, vectorised, with a bounding box, an optional gradient and the genus that its zero level
set is expected to have (used by :func:`meshing.tet_band` to check the topology it meshes).

The implicit Helmholtz-Hodge method needs :math:`\nabla\phi \neq 0` on the level set
:math:`S_0`, **not** an exact signed distance. Which built-ins are exact signed distance
functions (``exact_sdf=True``: :math:`|\nabla\phi| = 1` wherever it is differentiable):

====================  ==========  =====================================================
shape                 exact SDF   gradient
====================  ==========  =====================================================
:func:`sphere`        yes         analytic
:func:`torus`         yes         analytic
:func:`genus2`        no          analytic (smooth union of two tori)
:func:`wireframe`     no          analytic (product of two distance functions)
:func:`mesh_sdf`      yes (mesh)  from libigl's closest points
:func:`from_grid`     no          analytic derivative of the trilinear interpolant
:func:`offset`        no          that of the shape
:func:`smooth_union`  no          analytic if both shapes have one
====================  ==========  =====================================================

A shape may also carry a Lipschitz bound (:attr:`Shape.lipschitz`: 1 for the exact SDFs and
the smooth union of two of them, a local bound for the wireframe, a global one for sampled
data), which lets :func:`meshing.tet_band` skip the parts of the grid far from the surface.

Every shape validates its input: ``points`` must be a real ``(n, 3)`` array of finite numbers
(a :class:`ValueError` says what came instead). Large inputs are evaluated in chunks of
:data:`CHUNK` points so that memory stays bounded.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from dec.errors import TopologyError
from dec.geometry import TINY, VANISH_RTOL, enclosed_volume

__all__ = [
    "CHUNK",
    "Shape",
    "central_difference_gradient",
    "from_grid",
    "genus2",
    "mesh_sdf",
    "offset",
    "smooth_union",
    "sphere",
    "torus",
    "wireframe",
]

CHUNK = 1 << 18
"""Number of points evaluated at once by a :class:`Shape` (bounds the temporary memory)."""


def _as_query_points(points) -> np.ndarray:
    """(n, 3) float64 view/copy of query points, checked (shape, dtype, finite)."""
    arr = np.asarray(points)
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.floating)
                                 or np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"points must be a real array of shape (n, 3), got dtype {arr.dtype}")
    if arr.ndim != 2 or arr.shape[1] != 3:
        hint = "; for one point use points.reshape(1, 3)" if arr.shape == (3,) else ""
        raise ValueError(f"points must have shape (n, 3), got {arr.shape}{hint}")
    arr = np.asarray(arr, dtype=np.float64)
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        row = int(np.nonzero(bad)[0][0])
        raise ValueError(f"points has {int(bad.sum())} row(s) with NaN or inf; first is row "
                         f"{row}: {arr[row].tolist()}")
    return arr


def _as_bounds(bounds, name: str = "bounds") -> np.ndarray:
    try:
        b = np.array(bounds, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (2, 3) array [[xmin, ymin, zmin], "
                         f"[xmax, ymax, zmax]], got {bounds!r}") from None
    if b.shape != (2, 3):
        raise ValueError(f"{name} must have shape (2, 3) [[xmin, ymin, zmin], "
                         f"[xmax, ymax, zmax]], got shape {b.shape}")
    if not np.isfinite(b).all() or np.any(b[0] >= b[1]):
        raise ValueError(f"{name} must be finite with lower < upper componentwise, got "
                         f"{b.tolist()}")
    b.setflags(write=False)
    return b


def _finite_number(name: str, value, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not np.isfinite(v) or (positive and v <= 0):
        raise ValueError(f"{name} must be a finite number{' > 0' if positive else ''}, "
                         f"got {value!r}")
    return v


def _as_center(center) -> np.ndarray:
    c = np.array(center, dtype=np.float64)
    if c.shape != (3,) or not np.isfinite(c).all():
        raise ValueError(f"center must be 3 finite numbers, got {center!r}")
    return c


def _chunked(func: Callable, pts: np.ndarray, width: int | None) -> np.ndarray:
    """Evaluate ``func`` on chunks of rows; check the shape of what it returns."""
    n = len(pts)
    shape = (n,) if width is None else (n, width)
    out = np.empty(shape, dtype=np.float64)
    for s in range(0, max(n, 1), CHUNK):
        part = pts[s:s + CHUNK]
        val = np.asarray(func(part), dtype=np.float64)
        want = (len(part),) if width is None else (len(part), width)
        if val.shape != want:
            raise ValueError(f"the shape's function returned an array of shape {val.shape} for "
                             f"{len(part)} points; expected {want}")
        out[s:s + len(part)] = val
    return out


def central_difference_gradient(func: Callable, points, h: float = 1e-6) -> np.ndarray:
    r"""Gradient of a vectorised scalar function by central differences,
    :math:`\partial_i\phi \approx (\phi(x + h e_i) - \phi(x - h e_i)) / 2h`.

    Parameters
    ----------
    func : callable (n, 3) -> (n,)
    points : (n, 3) array
    h : float, default 1e-6
        Step (> 0); the error is :math:`O(h^2)` plus round-off :math:`O(\epsilon/h)`.

    Returns
    -------
    (n, 3) float64 array.
    """
    pts = _as_query_points(points)
    h = _finite_number("h", h, positive=True)
    g = np.empty((len(pts), 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        g[:, i] = (np.asarray(func(pts + e), dtype=np.float64)
                   - np.asarray(func(pts - e), dtype=np.float64)) / (2 * h)
    return g


@dataclass(frozen=True, eq=False)
class Shape:
    r"""An implicit shape: its zero level set :math:`S_0 = \{\phi = 0\}` is the surface.

    Calling the shape, ``shape(points)``, evaluates :math:`\phi` on ``(n, 3)`` points and returns
    ``(n,)`` float64 values (negative inside). The input is validated and never modified.

    Attributes
    ----------
    func : callable (n, 3) -> (n,)
        The raw function (receives validated float64 points, in chunks of :data:`CHUNK`).
    name : str
    bounds : (2, 3) float64 array
        A box ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]`` containing the zero level set with a
        margin (room for a tetrahedral band around it at the suggested resolution).
    gradient : callable (n, 3) -> (n, 3) or None
        :math:`\nabla\phi`, validated like the shape itself (None if unknown; then
        :meth:`numerical_gradient` gives central differences).
    exact_sdf : bool
        Whether :math:`\phi` is an exact signed distance (:math:`|\nabla\phi| = 1`). The implicit
        decomposition does not need this, only :math:`\nabla\phi\neq 0` on :math:`S_0`.
    genus : int or None
        Expected (total) genus of :math:`S_0`, checked by :func:`meshing.tet_band`; None if
        unknown.
    description : str
    resolution : int
        Suggested number of grid cubes along the longest side of :attr:`bounds` for which
        :func:`meshing.tet_band` gets the right topology (its default).
    lipschitz : float, callable or None
        A bound on :math:`|\nabla\phi|`: a number valid on all of :attr:`bounds`, or a
        callable ``(points (n, 3), radius) -> (n,)`` bounding :math:`|\nabla\phi|` on the
        ball of that radius around each point. Lets :func:`meshing.tet_band` skip sampling
        the grid far from the level set (exactly: a block is skipped only if the bound proves
        :math:`\phi \ne \ell` on it). 1 for exact SDFs; None if unknown.
    """

    func: Callable
    name: str = "shape"
    bounds: np.ndarray = field(default_factory=lambda: np.array([[-1.0] * 3, [1.0] * 3]))
    gradient: Callable | None = None
    exact_sdf: bool = False
    genus: int | None = None
    description: str = ""
    resolution: int = 32
    lipschitz: float | Callable | None = None

    def __post_init__(self) -> None:
        if not callable(self.func):
            raise ValueError(f"func must be callable (points (n, 3) -> (n,)), got "
                             f"{type(self.func).__name__}")
        object.__setattr__(self, "bounds", _as_bounds(self.bounds))
        if self.gradient is not None:
            if not callable(self.gradient):
                raise ValueError("gradient must be callable (points (n, 3) -> (n, 3)) or None")
            raw = self.gradient

            def gradient(points, _raw=raw):
                return _chunked(_raw, _as_query_points(points), 3)

            gradient.__doc__ = f"Gradient of {self.name}: (n, 3) points -> (n, 3)."
            object.__setattr__(self, "gradient", gradient)
        if self.genus is not None and (isinstance(self.genus, bool) or
                                       not isinstance(self.genus, (int, np.integer))
                                       or self.genus < 0):
            raise ValueError(f"genus must be an integer >= 0 or None, got {self.genus!r}")
        if isinstance(self.resolution, bool) or not isinstance(self.resolution,
                                                               (int, np.integer)) \
                or self.resolution < 2:
            raise ValueError(f"resolution must be an integer >= 2, got {self.resolution!r}")
        object.__setattr__(self, "exact_sdf", bool(self.exact_sdf))
        lip = self.lipschitz
        if lip is not None and not callable(lip):
            lip = _finite_number("lipschitz", lip, positive=True)
            object.__setattr__(self, "lipschitz", lip)

    def __call__(self, points) -> np.ndarray:
        """Values of :math:`\\phi` at ``(n, 3)`` points, ``(n,)`` float64."""
        return _chunked(self.func, _as_query_points(points), None)

    def numerical_gradient(self, points, h: float = 1e-6) -> np.ndarray:
        """Central-difference gradient (see :func:`central_difference_gradient`)."""
        return central_difference_gradient(self, points, h)

    def grad(self, points) -> np.ndarray:
        """:attr:`gradient` if known, else central differences."""
        if self.gradient is not None:
            return self.gradient(points)
        return self.numerical_gradient(points)

    def __repr__(self) -> str:
        return (f"Shape({self.name!r}, exact_sdf={self.exact_sdf}, genus={self.genus}, "
                f"bounds={self.bounds.tolist()})")


def _scaled_resolution(base: int, ratio: float, base_ratio: float) -> int:
    """Suggested resolution: ``base`` for the default proportions (box side / thinnest
    feature = ``base_ratio``), scaled with that ratio for other parameters."""
    return int(min(2048, max(base, np.ceil(base * ratio / base_ratio))))


def _box(center, half) -> np.ndarray:
    center = np.asarray(center, dtype=np.float64)
    half = np.broadcast_to(np.asarray(half, dtype=np.float64), (3,))
    return np.stack([center - half, center + half])


def _unit(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """v / n row-wise, 0 where n == 0."""
    safe = np.where(n > 0, n, 1.0)
    return np.where((n > 0)[:, None], v / safe[:, None], 0.0)


# ---------------------------------------------------------------------------- sphere
def sphere(radius: float = 1.0, center=(0.0, 0.0, 0.0)) -> Shape:
    r"""Sphere, exact signed distance :math:`\phi(x) = \|x - c\| - r`; genus 0.

    Gradient :math:`(x - c)/\|x - c\|` (0 at the centre). Bounds: the cube of half-side
    ``1.3 radius`` around the centre. Suggested resolution 24.
    """
    r = _finite_number("radius", radius, positive=True)
    c = _as_center(center)

    def f(p):
        return np.linalg.norm(p - c, axis=1) - r

    def g(p):
        d = p - c
        return _unit(d, np.linalg.norm(d, axis=1))

    return Shape(f, name="sphere", bounds=_box(c, 1.3 * r), gradient=g, exact_sdf=True,
                 genus=0, resolution=24, lipschitz=1.0,
                 description=f"sphere of radius {r} centred at {c.tolist()} (exact SDF)")


# ---------------------------------------------------------------------------- torus
def _torus_parts(p, R, r, c):
    d = p - c
    rho = np.hypot(d[:, 0], d[:, 1])
    q = np.hypot(rho - R, d[:, 2])
    return d, rho, q


def torus(R: float = 1.0, r: float = 0.4, center=(0.0, 0.0, 0.0)) -> Shape:
    r"""Torus around the z axis, exact signed distance
    :math:`\phi(x) = \sqrt{(\sqrt{x^2+y^2} - R)^2 + z^2} - r`; genus 1 (needs ``0 < r < R``).

    Gradient :math:`(x - p)/\|x - p\|` with :math:`p` the nearest point of the core circle
    (0 on the circle and on the z axis, where :math:`\phi` is not differentiable).
    Bounds: the torus' box ``R + r`` (x, y) by ``r`` (z) grown by ``0.25 (R + r)`` on every side,
    so that a band at the suggested resolution fits with 3 cells to spare. Suggested resolution:
    32 for the default proportions (the topology is right from 14), scaled by the box side over
    the thinnest feature ``min(r, R - r)`` otherwise.
    """
    R = _finite_number("R", R, positive=True)
    r = _finite_number("r", r, positive=True)
    if r >= R:
        raise ValueError(f"need r < R for a torus (genus 1), got R={R}, r={r}")
    c = _as_center(center)

    def f(p):
        return _torus_parts(p, R, r, c)[2] - r

    def g(p):
        d, rho, q = _torus_parts(p, R, r, c)
        radial = _unit(d[:, :2], rho)                   # unit vector in the xy plane
        v = np.column_stack([(rho - R)[:, None] * radial, d[:, 2]])
        return _unit(v, q)

    m = 0.25 * (R + r)
    half = np.array([R + r + m, R + r + m, r + m])
    return Shape(f, name="torus", bounds=_box(c, half), gradient=g, exact_sdf=True, genus=1,
                 resolution=_scaled_resolution(32, 2 * half.max() / min(r, R - r), 8.75),
                 lipschitz=1.0,
                 description=f"torus R={R}, r={r} around the z axis at {c.tolist()} (exact SDF)")


# ---------------------------------------------------------------------------- smooth union
def _smin_weight(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    return np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)


def smooth_union(a: Shape, b: Shape, k: float = 0.1) -> Shape:
    r"""Smooth union by the polynomial smooth minimum of blending width ``k`` (> 0):

    .. math:: h = \mathrm{clamp}\big(\tfrac12 + \tfrac{b - a}{2k}, 0, 1\big),\qquad
              \phi = h\,a + (1 - h)\,b - k\,h(1 - h),

    equal to :math:`\min(a, b)` where :math:`|a - b| \ge k`. **Not an exact SDF** (it
    under-estimates the distance near the blend by at most ``k/4``). Gradient
    :math:`h\nabla a + (1-h)\nabla b` (exact: the terms in :math:`\nabla h` cancel), available
    when both shapes have one. Genus: unknown (None); bounds: the union of both boxes.
    """
    for s, nm in ((a, "a"), (b, "b")):
        if not isinstance(s, Shape):
            raise ValueError(f"{nm} must be a Shape, got {type(s).__name__}")
    k = _finite_number("k", k, positive=True)

    def f(p):
        va, vb = a.func(p), b.func(p)
        h = _smin_weight(va, vb, k)
        return h * va + (1 - h) * vb - k * h * (1 - h)

    grad = None
    if a.gradient is not None and b.gradient is not None:
        def grad(p):
            h = _smin_weight(a.func(p), b.func(p), k)[:, None]
            return h * a.gradient(p) + (1 - h) * b.gradient(p)

    bounds = np.stack([np.minimum(a.bounds[0], b.bounds[0]),
                       np.maximum(a.bounds[1], b.bounds[1])])
    return Shape(f, name=f"smooth_union({a.name}, {b.name})", bounds=bounds, gradient=grad,
                 exact_sdf=False, genus=None, resolution=max(a.resolution, b.resolution),
                 lipschitz=_max_lipschitz(a.lipschitz, b.lipschitz),
                 description=f"smooth union (k={k}) of {a.name} and {b.name} (not an exact SDF)")


def _max_lipschitz(la, lb):
    """Lipschitz bound of a pointwise convex combination of two gradients."""
    if la is None or lb is None:
        return None
    if not callable(la) and not callable(lb):
        return max(la, lb)

    def lip(p, radius):
        va = la(p, radius) if callable(la) else la
        vb = lb(p, radius) if callable(lb) else lb
        return np.maximum(va, vb)

    return lip


def offset(shape: Shape, d: float) -> Shape:
    r"""Offset surface :math:`\{\phi = d\}`: :math:`\phi_d = \phi - d` (outwards for ``d > 0``).

    **Not an exact SDF** in general (even for an exact input, :math:`\phi - d` is the distance to
    the offset surface only outside it when ``d > 0``). The gradient is that of the shape; the
    genus is unknown (None: an offset can merge or open handles); bounds grow by ``max(d, 0)``.
    """
    if not isinstance(shape, Shape):
        raise ValueError(f"shape must be a Shape, got {type(shape).__name__}")
    d = _finite_number("d", d)

    def f(p):
        return shape.func(p) - d

    grad = None if shape.gradient is None else shape.gradient
    grow = max(d, 0.0)
    bounds = shape.bounds + np.array([[-grow] * 3, [grow] * 3])
    return Shape(f, name=f"offset({shape.name}, {d})", bounds=bounds, gradient=grad,
                 exact_sdf=False, genus=None, resolution=shape.resolution,
                 lipschitz=shape.lipschitz,
                 description=f"{shape.name} offset by {d} (not an exact SDF)")


# ---------------------------------------------------------------------------- genus 2
def genus2(R: float = 1.0, r: float = 0.4, separation: float = 1.7, k: float = 0.15) -> Shape:
    r"""Genus-2 surface: smooth union (:func:`smooth_union`, width ``k``) of two tori of radii
    ``R``, ``r`` around vertical axes at :math:`x = \pm` ``separation/2``.

    With the defaults the two core circles cross (``separation < 2R``), the tubes merge into one
    blob in the middle while both holes stay open (about 0.9 wide along the x axis with the
    defaults), so the level set is a closed genus-2 surface. **Not an exact SDF** (the smooth
    minimum of two exact SDFs; 1-Lipschitz). Analytic gradient
    :math:`h\nabla a + (1-h)\nabla b`; it does not vanish on :math:`S_0` because the two tori's
    normals are never opposite where the blend is active. Suggested resolution 48 for the
    defaults (the topology is right from 20 cubes along the longest side), scaled with
    ``1 / min(r, R - r)`` otherwise.
    """
    R = _finite_number("R", R, positive=True)
    r = _finite_number("r", r, positive=True)
    s = _finite_number("separation", separation, positive=True)
    if not (r < R and 2 * r < s < 2 * R):
        raise ValueError(f"genus2 needs r < R and 2r < separation < 2R (crossing tori, open "
                         f"holes), got R={R}, r={r}, separation={s}")
    a = torus(R, r, center=(-s / 2, 0.0, 0.0))
    b = torus(R, r, center=(s / 2, 0.0, 0.0))
    u = smooth_union(a, b, k)
    m = 0.25 * (R + r)
    half = np.array([s / 2 + R + r + m, R + r + m, r + m])
    return Shape(u.func, name="genus2", bounds=_box((0.0, 0.0, 0.0), half), gradient=u.gradient,
                 exact_sdf=False, genus=2, lipschitz=u.lipschitz,
                 resolution=_scaled_resolution(48, 2 * half.max() / min(r, R - r), 13.0),
                 description=f"smooth union (k={k}) of two tori R={R}, r={r} at x = +-{s / 2} "
                             "(genus 2, not an exact SDF)")


# ---------------------------------------------------------------------------- wireframe
TETRA_VERTICES = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0],
                           [-1.0, -1.0, 1.0]])
"""Vertices of the regular tetrahedron used by :func:`wireframe` (edge length 2 sqrt 2)."""
TETRA_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])

WIREFRAME_C = 0.6
"""Default ``c`` of :func:`wireframe` (see there for why)."""


def _wire_distances(p: np.ndarray, P: np.ndarray, A: np.ndarray, B: np.ndarray,
                    vectors: bool):
    """Distances to the nearest vertex (d0) and nearest segment (d1), one pass per feature.

    With ``vectors`` also the vectors from the nearest points to ``p``. Loops over the 4
    vertices and 6 segments (not over points), on (n,) arrays.
    """
    n = len(p)
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    d0 = np.full(n, np.inf)
    d1 = np.full(n, np.inf)
    q0 = np.zeros((n, 3)) if vectors else None
    q1 = np.zeros((n, 3)) if vectors else None
    for v in P:
        dd = (x - v[0]) ** 2 + (y - v[1]) ** 2 + (z - v[2]) ** 2
        better = dd < d0
        d0 = np.where(better, dd, d0)
        if vectors:
            q0[better] = v
    for a, b in zip(A, B, strict=True):
        ab = b - a
        t = ((x - a[0]) * ab[0] + (y - a[1]) * ab[1] + (z - a[2]) * ab[2]) / (ab @ ab)
        np.clip(t, 0.0, 1.0, out=t)
        qx, qy, qz = a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]
        dd = (x - qx) ** 2 + (y - qy) ** 2 + (z - qz) ** 2
        better = dd < d1
        d1 = np.where(better, dd, d1)
        if vectors:
            q1[better] = np.column_stack([qx[better], qy[better], qz[better]])
    d0, d1 = np.sqrt(d0), np.sqrt(d1)
    if vectors:
        return d0, p - q0, d1, p - q1
    return d0, d1


def wireframe(c: float = WIREFRAME_C, scale: float = 1.0) -> Shape:
    r"""The report's "tetrahedron wireframe" (its Figure 7), a closed genus-3 surface:

    .. math:: \phi(x) = d(x, T_0)\, d(x, T_1) - c,

    with :math:`T_0` the 4 vertices and :math:`T_1` the 6 edges (segments) of the regular
    tetrahedron with vertices ``scale *`` :data:`TETRA_VERTICES`
    (:math:`(1,1,1), (1,-1,-1), (-1,1,-1), (-1,-1,1)`, edge length :math:`2\sqrt2`).

    **Choice of c** (default ``c = 0.6`` for ``scale = 1``). :math:`\{\phi < 0\}` is a
    thickened wireframe of the complete graph :math:`K_4` (genus :math:`E - V + 1 = 3`) for
    ``0 < c < 4/3``: above :math:`4/3`, the value of :math:`d_0 d_1` at the centre of a face
    (:math:`\sqrt{8/3}\cdot\sqrt{2/3}`), the triangular faces close up; the cavity inside the
    tetrahedron (value :math:`\sqrt3` at the centre) stays outside the surface. In that range
    the surface has two thin features, the tube around each edge, thinnest at its midpoint
    where its radius :math:`\rho` solves :math:`\rho\sqrt{2 + \rho^2} = c`, and the hole in
    each face, whose inradius is about the face's inradius :math:`\sqrt{2/3} = 0.816` minus
    :math:`\rho`. The grid needed for the right topology is set by the thinner of the two;
    they are equal, :math:`\rho = \sqrt{2/3}/2 = 0.408`, at
    :math:`c = \rho\sqrt{2 + \rho^2} = 0.60`. So ``c = 0.6`` is the level at which
    the genus-3 surface is the most robust to a coarse grid: with the crossing-tet band it
    gets the right topology from 17 cubes per side of the default box (measured over 12-63;
    ``c = 0.5`` needs 21, ``c = 0.8`` needs 22, ``c = 0.3`` needs 33). The blob around each
    vertex reaches :math:`\sqrt c` along the outward axes; the default box is
    :math:`[-2.02, 2.02]^3`, the default resolution 40 (about 3e4 band tets), scaled with the
    thinner feature for other ``c``.

    **Not an exact SDF.** :math:`\nabla\phi = d_1\nabla d_0 + d_0\nabla d_1`, with unit
    :math:`\nabla d_i`, vanishes only where the nearest vertex and nearest edge point are in
    opposite directions at equal distance, which does not happen on :math:`S_0` for ``0 < c <
    4/3``; :math:`\phi` is only Lipschitz across the bisector planes of the vertices (a crease
    of the surface at the edge midpoints). The gradient is this analytic formula (one-sided on
    the creases). Lipschitz bound on a ball of radius :math:`r` around :math:`x`:
    :math:`d_0(x) + d_1(x) + 2r`.

    Parameters
    ----------
    c : float, default 0.6
        Level, in ``(0, 4/3) * scale**2`` for genus 3.
    scale : float, default 1.0
        Size of the tetrahedron (vertices ``scale * TETRA_VERTICES``).
    """
    c = _finite_number("c", c, positive=True)
    s = _finite_number("scale", scale, positive=True)
    if c >= 4.0 / 3.0 * s * s:
        raise ValueError(f"c must be in (0, 4/3 * scale**2) = (0, {4 / 3 * s * s:.4g}) for a "
                         f"genus-3 wireframe (above it the faces close up), got c={c}")
    P = TETRA_VERTICES * s
    A, B = P[TETRA_EDGES[:, 0]], P[TETRA_EDGES[:, 1]]

    def f(p):
        d0, d1 = _wire_distances(p, P, A, B, False)
        return d0 * d1 - c

    def g(p):
        d0, v0, d1, v1 = _wire_distances(p, P, A, B, True)
        return d1[:, None] * _unit(v0, d0) + d0[:, None] * _unit(v1, d1)

    def lip(p, radius):
        d0, d1 = _wire_distances(p, P, A, B, False)
        return d0 + d1 + 2.0 * radius

    half = max(s * (1.0 + np.sqrt(c / (s * s))) + 0.25 * s, 2.0 * s)
    rho = s * np.sqrt(-1.0 + np.sqrt(1.0 + (c / (s * s)) ** 2))    # tube radius at midpoints
    feature = min(rho, s * np.sqrt(2.0 / 3.0) - rho)                # or face-hole inradius
    return Shape(f, name="wireframe", bounds=_box((0.0, 0.0, 0.0), half), gradient=g,
                 exact_sdf=False, genus=3, lipschitz=lip,
                 resolution=_scaled_resolution(40, 2 * half / feature, 9.95),
                 description=f"tetrahedron wireframe d(x, vertices) d(x, edges) = {c} "
                             f"(scale {s}; genus 3, not an exact SDF)")


# ---------------------------------------------------------------------------- mesh SDF
def mesh_sdf(V, F, *, name: str = "mesh") -> Shape:
    r"""Exact signed distance to a closed triangle mesh (libigl ``signed_distance``, sign by
    pseudonormals): negative inside.

    The mesh must be a closed orientable 2-manifold; it is oriented consistently and outwards
    (positive enclosed volume) on a copy, so the sign does not depend on the input orientation.
    Gradient :math:`\operatorname{sign}(\phi)(x - p)/\|x - p\|` with :math:`p` the closest
    point (the pseudonormal on the surface). Genus from the mesh
    (:meth:`dec.SimplicialComplex.genus`). Bounds: the bounding box grown by 15% of its
    largest side on every side.

    Raises
    ------
    ValueError
        Malformed ``V`` / ``F``.
    dec.TopologyError
        The mesh is open, non-manifold or non-orientable.
    """
    import igl

    from dec._validate import as_index_array, as_points
    from dec.complex import SimplicialComplex

    Vc = as_points(V, "V", dim=3)
    Fc = as_index_array(F, "F", width=3)
    if len(Fc) == 0:
        raise ValueError("F is empty; mesh_sdf needs a closed triangle mesh")
    if Fc.max() >= len(Vc):
        raise ValueError(f"F refers to vertex {int(Fc.max())} but V has {len(Vc)} rows")
    sc = SimplicialComplex(Fc, points=Vc)
    if not sc.is_closed:
        nb = sc.n_boundary_components() if sc.is_pure else 0
        raise TopologyError(f"mesh_sdf needs a closed triangle mesh; this one has a boundary "
                            f"({nb} boundary loop(s)): close the holes first")
    sc.require_manifold(closed=True, orientable=True)
    genus = sc.genus()
    Fo = np.ascontiguousarray(sc.orient().top_simplices, dtype=np.int64)
    # outward: positive signed volume (sum over components of the enclosed volumes)
    if enclosed_volume(Vc, Fo) < 0:
        Fo = np.ascontiguousarray(Fo[:, [0, 2, 1]])
    Fo.setflags(write=False)
    sign_type = igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL

    def query(p):
        return igl.signed_distance(np.ascontiguousarray(p), Vc, Fo, sign_type)

    def f(p):
        return np.asarray(query(p)[0], dtype=np.float64)

    def g(p):
        S, _, C, N = query(p)
        d = p - C
        n = np.linalg.norm(d, axis=1)
        out = np.sign(S)[:, None] * _unit(d, n)
        on = n <= VANISH_RTOL * max(1.0, float(np.abs(p).max()))
        if on.any():
            out[on] = _unit(N[on], np.linalg.norm(N[on], axis=1))
        return out

    lo, hi = Vc.min(axis=0), Vc.max(axis=0)
    m = 0.15 * float((hi - lo).max())
    return Shape(f, name=name, bounds=np.stack([lo - m, hi + m]), gradient=g, exact_sdf=True,
                 genus=genus, resolution=32, lipschitz=1.0,
                 description=f"signed distance to a closed triangle mesh ({len(Vc)} vertices, "
                             f"{len(Fo)} triangles, genus {genus}; exact SDF of the mesh)")


# ---------------------------------------------------------------------------- sampled data
def _grid_values(values, name: str = "values") -> np.ndarray:
    """Samples of a grid, checked: a read-only float64 copy of a real ``(nx, ny, nz)`` array
    with every ``n >= 2`` and no NaN or inf (their count and the first index named)."""
    arr = np.asarray(values)
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.floating)
                                 or np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"{name} must be a real array (nx, ny, nz), got dtype {arr.dtype}")
    if arr.ndim != 3 or min(arr.shape) < 2:
        raise ValueError(f"{name} must have shape (nx, ny, nz) with every n >= 2 (samples of "
                         f"phi on a regular grid), got shape {arr.shape}")
    vals = np.array(arr, dtype=np.float64)
    bad = ~np.isfinite(vals)
    if bad.any():
        i = tuple(int(j) for j in np.argwhere(bad)[0])
        raise ValueError(f"{name} has {int(bad.sum())} NaN or inf sample(s), first at index "
                         f"{i}")
    vals.setflags(write=False)
    return vals


def from_grid(values, bounds, *, name: str = "grid", genus: int | None = None,
              resolution: int | None = None) -> Shape:
    r"""A scalar field sampled on a regular grid, trilinearly interpolated.

    ``values[i, j, k]`` is the value at ``lower + (i, j, k) * (upper - lower) / (shape - 1)``
    (grid points on the box corners included). Between them :math:`\phi` is the trilinear
    interpolant (exact on functions :math:`a + bx + cy + dz + exy + fyz + gzx + hxyz`); points
    outside the box are clamped to it (the value of the nearest box point). **Not an exact
    SDF**. Gradient: the derivative of the trilinear interpolant in the containing cell
    (0 across the clamped outside).

    Parameters
    ----------
    values : (nx, ny, nz) real array, each ``n >= 2``, finite (copied)
    bounds : (2, 3) array ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``
    genus : int, optional
        Expected genus of the zero level set, if known (checked by :func:`meshing.tet_band`).
    resolution : int, optional
        Suggested band resolution (default: the largest grid dimension minus one).
    """
    vals = _grid_values(values)
    b = _as_bounds(bounds)
    shape = np.array(vals.shape)
    step = (b[1] - b[0]) / (shape - 1)

    def locate(p):
        u = (np.clip(p, b[0], b[1]) - b[0]) / step
        i = np.minimum(np.floor(u).astype(np.int64), shape - 2)
        return i, u - i

    def corners(i):
        c = {}
        for dx in (0, 1):
            for dy in (0, 1):
                for dz in (0, 1):
                    c[dx, dy, dz] = vals[i[:, 0] + dx, i[:, 1] + dy, i[:, 2] + dz]
        return c

    def f(p):
        i, t = locate(p)
        c = corners(i)
        x, y, z = t.T
        c00 = c[0, 0, 0] * (1 - x) + c[1, 0, 0] * x
        c01 = c[0, 0, 1] * (1 - x) + c[1, 0, 1] * x
        c10 = c[0, 1, 0] * (1 - x) + c[1, 1, 0] * x
        c11 = c[0, 1, 1] * (1 - x) + c[1, 1, 1] * x
        c0 = c00 * (1 - y) + c10 * y
        c1 = c01 * (1 - y) + c11 * y
        return c0 * (1 - z) + c1 * z

    def g(p):
        i, t = locate(p)
        c = corners(i)
        x, y, z = t.T
        w = {0: (1 - x, 1 - y, 1 - z), 1: (x, y, z)}
        out = np.zeros((len(p), 3))
        for (dx, dy, dz), cv in c.items():
            sx, sy, sz = (1 if dx else -1), (1 if dy else -1), (1 if dz else -1)
            out[:, 0] += cv * sx * w[dy][1] * w[dz][2]
            out[:, 1] += cv * sy * w[dx][0] * w[dz][2]
            out[:, 2] += cv * sz * w[dx][0] * w[dy][1]
        out /= step
        outside = (p < b[0]) | (p > b[1])
        out[outside] = 0.0
        return out

    res = int(shape.max() - 1) if resolution is None else resolution
    slopes = [float(np.abs(np.diff(vals, axis=a)).max()) / step[a] for a in range(3)]
    lip = max(float(np.sqrt(np.sum(np.square(slopes)))), TINY)
    return Shape(f, name=name, bounds=b, gradient=g, exact_sdf=False, genus=genus,
                 resolution=max(res, 2), lipschitz=lip,
                 description=f"trilinear interpolation of a {tuple(vals.shape)} grid over "
                             f"{b.tolist()} (not an exact SDF)")

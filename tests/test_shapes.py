"""Tests of the implicit shapes in ``meshing.shapes``."""

from __future__ import annotations

import numpy as np
import pytest

from dec import TopologyError
from dec.primitives import icosphere, single_triangle
from dec.primitives import torus as torus_mesh
from meshing import shapes as S

RNG = np.random.default_rng(12345)


def builtins():
    return [S.sphere(), S.torus(), S.genus2(), S.wireframe()]


def random_points(shape, n=400, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = shape.bounds
    return rng.uniform(lo, hi, size=(n, 3))


# --------------------------------------------------------------------------- the Shape API
@pytest.mark.parametrize("shape", builtins(), ids=lambda s: s.name)
def test_builtin_attributes_and_vectorisation(shape):
    P = random_points(shape, 300)
    P_copy = P.copy()
    v = shape(P)
    assert v.shape == (300,) and v.dtype == np.float64
    assert np.array_equal(P, P_copy)                       # input not modified
    one_by_one = np.array([shape(p.reshape(1, 3))[0] for p in P[:20]])
    assert np.allclose(one_by_one, v[:20], rtol=0, atol=1e-15)
    assert shape.bounds.shape == (2, 3) and np.all(shape.bounds[0] < shape.bounds[1])
    assert not shape.bounds.flags.writeable
    assert isinstance(shape.genus, int)
    assert shape.description and shape.name
    assert shape.gradient is not None
    g = shape.gradient(P)
    assert g.shape == (300, 3) and g.dtype == np.float64
    # read-only and integer inputs are accepted
    P.setflags(write=False)
    assert np.array_equal(shape(P), v)
    assert shape(np.zeros((2, 3), dtype=np.int64)).shape == (2,)


def test_exact_sdf_flags_and_genera():
    flags = {s.name: (s.exact_sdf, s.genus) for s in builtins()}
    assert flags == {"sphere": (True, 0), "torus": (True, 1), "genus2": (False, 2),
                     "wireframe": (False, 3)}


@pytest.mark.parametrize("shape", builtins(), ids=lambda s: s.name)
def test_gradient_matches_central_differences(shape):
    P = random_points(shape, 300, seed=1)
    g = shape.gradient(P)
    gn = S.central_difference_gradient(shape, P, h=1e-6)
    assert np.max(np.abs(g - gn)) < 1e-6
    assert np.allclose(shape.numerical_gradient(P), gn)


@pytest.mark.parametrize("shape", [S.sphere(), S.torus(), S.sphere(0.7, (1, 2, 3)),
                                   S.torus(2.0, 0.5, (0, 1, 0))], ids=str)
def test_exact_sdfs_have_unit_gradient(shape):
    P = random_points(shape, 500, seed=2)
    assert np.allclose(np.linalg.norm(shape.gradient(P), axis=1), 1.0, atol=1e-12)


def test_sphere_values():
    s = S.sphere(2.0, center=(1.0, 0.0, 0.0))
    P = np.array([[1.0, 0, 0], [3.0, 0, 0], [1.0, 5.0, 0], [1.0, 0, -1.0]])
    assert np.allclose(s(P), [-2.0, 0.0, 3.0, -1.0], atol=1e-15)
    assert np.allclose(s.gradient(P[1:]), [[1, 0, 0], [0, 1, 0], [0, 0, -1]])
    assert np.array_equal(s.gradient(P[:1]), [[0.0, 0.0, 0.0]])   # at the centre
    assert s.exact_sdf and s.genus == 0
    assert np.allclose(s.bounds, [[-1.6, -2.6, -2.6], [3.6, 2.6, 2.6]])


def test_torus_values():
    t = S.torus(1.0, 0.4)
    P = np.array([[1.0, 0, 0], [1.4, 0, 0], [0, 0.6, 0], [0, 0, 0], [0, 1.0, 1.0],
                  [0, 0, 3.0]])
    assert np.allclose(t(P), [-0.4, 0.0, 0.0, 0.6, 0.6, np.sqrt(10) - 0.4], atol=1e-15)
    assert np.allclose(t.gradient(P[[1, 2, 4]]), [[1, 0, 0], [0, -1, 0], [0, 0, 1]])


def test_wireframe_values():
    c = S.WIREFRAME_C
    w = S.wireframe()
    assert c == 0.6 and w.genus == 3 and not w.exact_sdf
    P = np.vstack([S.TETRA_VERTICES, [[0.0, 0, 0], [1.0, 0, 0], [1 / 3, 1 / 3, -1 / 3]]])
    # on the vertices d0 = d1 = 0; centre: sqrt(3) * 1; edge midpoint (1, 0, 0): d1 = 0;
    # face centre: sqrt(8/3) * sqrt(2/3) = 4/3
    want = [-c] * 4 + [np.sqrt(3) - c, -c, 4 / 3 - c]
    assert np.allclose(w(P), want, atol=1e-12)
    # the tube radius at an edge midpoint solves rho sqrt(2 + rho^2) = c
    rho = np.sqrt(-1 + np.sqrt(1 + c * c))
    mid = np.array([1.0, 0.0, 0.0])
    perp = np.array([0.0, 1.0, -1.0]) / np.sqrt(2)
    assert abs(w((mid + rho * perp).reshape(1, 3))[0]) < 1e-12
    scaled = S.wireframe(c=0.6 * 4, scale=2.0)
    assert np.allclose(scaled(2 * P), 4 * (w(P) + c) - 2.4, atol=1e-12)


def test_wireframe_lipschitz_bound_holds():
    w = S.wireframe()
    rng = np.random.default_rng(3)
    X = rng.uniform(-2, 2, size=(200, 3))
    r = 0.2
    Y = X + r * rng.uniform(-1, 1, size=(200, 3)) / np.sqrt(3)
    bound = w.lipschitz(X, r)
    assert np.all(np.linalg.norm(w.gradient(Y), axis=1) <= bound + 1e-12)


def test_genus2_is_a_smooth_union_of_two_tori():
    g = S.genus2()
    a, b = S.torus(center=(-0.85, 0, 0)), S.torus(center=(0.85, 0, 0))
    P = random_points(g, 2000, seed=4)
    va, vb = a(P), b(P)
    assert np.all(g(P) <= np.minimum(va, vb) + 1e-15)
    assert np.all(g(P) >= np.minimum(va, vb) - 0.15 / 4 - 1e-15)
    far = np.abs(va - vb) >= 0.15
    assert np.allclose(g(P)[far], np.minimum(va, vb)[far])
    assert g.lipschitz == 1.0
    assert np.all(np.linalg.norm(g.gradient(P), axis=1) <= 1 + 1e-12)


def test_smooth_union_and_offset():
    a, b = S.sphere(1.0, (-0.5, 0, 0)), S.sphere(1.0, (0.5, 0, 0))
    u = S.smooth_union(a, b, k=0.2)
    assert not u.exact_sdf and u.genus is None
    P = random_points(u, 500, seed=5)
    assert np.allclose(u.gradient(P), S.central_difference_gradient(u, P), atol=1e-6)
    assert np.all(u(P) <= np.minimum(a(P), b(P)) + 1e-15)
    o = S.offset(S.sphere(), 0.5)
    assert not o.exact_sdf and o.genus is None
    assert np.allclose(o(np.array([[2.0, 0, 0], [0, 0, 0]])), [0.5, -1.5])
    assert np.allclose(o.bounds, S.sphere().bounds + [[-0.5] * 3, [0.5] * 3])
    assert np.array_equal(o.gradient(P), S.sphere().gradient(P))


# --------------------------------------------------------------------------- mesh SDF
def test_mesh_sdf_against_a_sphere_mesh():
    V, F = icosphere(3)
    m = S.mesh_sdf(V, F)
    assert m.exact_sdf and m.genus == 0
    # the mesh lies in the shell r_min <= |x| <= 1 (r_min: closest face plane to the centre)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    r_min = np.min(np.abs(np.einsum("ij,ij->i", n / np.linalg.norm(n, axis=1)[:, None],
                                    V[F[:, 0]])))
    err = 1.0 - r_min
    P = np.random.default_rng(6).uniform(-1.5, 1.5, size=(2000, 3))
    d = m(P)
    exact = np.linalg.norm(P, axis=1) - 1.0
    assert np.max(np.abs(d - exact)) <= err + 1e-12
    assert np.max(np.abs(d - exact)) > 0.2 * err             # the bound is not vacuous
    r = np.linalg.norm(P, axis=1)
    assert np.all(d[r < r_min] < 0) and np.all(d[r > 1.0] > 0)       # negative inside
    g = m.gradient(P)
    assert np.allclose(np.linalg.norm(g, axis=1), 1.0)
    away = np.abs(d) > 0.05
    gn = S.central_difference_gradient(m, P[away], h=1e-7)
    assert np.mean(np.linalg.norm(g[away] - gn, axis=1) < 1e-5) > 0.98


def test_mesh_sdf_orientation_does_not_matter_and_genus_is_read():
    V, F = icosphere(2)
    P = np.array([[0.0, 0, 0], [2.0, 0, 0]])
    assert np.allclose(S.mesh_sdf(V, F[:, ::-1])(P), S.mesh_sdf(V, F)(P))
    assert S.mesh_sdf(V, F)(P)[0] < 0 < S.mesh_sdf(V, F)(P)[1]
    Vt, Ft = torus_mesh(1.0, 0.4, 24, 12)
    mt = S.mesh_sdf(Vt, Ft)
    assert mt.genus == 1
    assert mt(np.array([[1.0, 0, 0]]))[0] < 0 < mt(np.array([[0.0, 0, 0]]))[0]


def test_mesh_sdf_validation():
    V, F = icosphere(1)
    with pytest.raises(TopologyError, match="closed"):
        S.mesh_sdf(V, F[1:])
    Vt, Ft = single_triangle()
    with pytest.raises(TopologyError):
        S.mesh_sdf(Vt, Ft)
    with pytest.raises(ValueError, match="NaN"):
        S.mesh_sdf(np.where(np.arange(len(V))[:, None] == 3, np.nan, V), F)
    with pytest.raises(ValueError, match="3 columns"):
        S.mesh_sdf(V, F[:, :2])
    with pytest.raises(ValueError, match="refers to vertex"):
        S.mesh_sdf(V[:5], F)
    Fc = F.copy()
    S.mesh_sdf(V, Fc)
    assert np.array_equal(Fc, F)


# --------------------------------------------------------------------------- sampled data
def trilinear(P):
    x, y, z = P.T
    return 1 + 2 * x - y + 0.5 * z + 3 * x * y - y * z + 0.25 * x * z + 2 * x * y * z


def trilinear_grad(P):
    x, y, z = P.T
    return np.column_stack([2 + 3 * y + 0.25 * z + 2 * y * z, -1 + 3 * x - z + 2 * x * z,
                            0.5 - y + 0.25 * x + 2 * x * y])


def test_from_grid_is_exact_on_trilinear_functions():
    bounds = np.array([[-1.0, 0.0, 2.0], [1.0, 3.0, 2.5]])
    shp = (5, 7, 3)
    axes = [np.linspace(bounds[0, a], bounds[1, a], shp[a]) for a in range(3)]
    G = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    vals = trilinear(G).reshape(shp)
    vals_copy = vals.copy()
    f = S.from_grid(vals, bounds)
    assert np.array_equal(vals, vals_copy)
    P = np.random.default_rng(7).uniform(bounds[0], bounds[1], size=(1000, 3))
    assert np.allclose(f(P), trilinear(P), atol=1e-12)
    assert np.allclose(f.gradient(P), trilinear_grad(P), atol=1e-11)
    assert np.allclose(f(G), trilinear(G), atol=1e-12)         # grid points (and corners)
    # outside: clamped to the box
    Q = np.array([[5.0, 1.0, 2.2], [-3.0, -1.0, 9.0]])
    Qc = np.clip(Q, bounds[0], bounds[1])
    assert np.allclose(f(Q), trilinear(Qc))
    assert not f.exact_sdf and f.genus is None
    assert f.lipschitz >= np.max(np.linalg.norm(f.gradient(P), axis=1))


def test_from_grid_validation():
    with pytest.raises(ValueError, match="shape"):
        S.from_grid(np.zeros((3, 3)), [[0, 0, 0], [1, 1, 1]])
    with pytest.raises(ValueError, match=">= 2"):
        S.from_grid(np.zeros((1, 3, 3)), [[0, 0, 0], [1, 1, 1]])
    bad = np.zeros((3, 3, 3))
    bad[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match=r"\(1, 2, 0\)"):
        S.from_grid(bad, [[0, 0, 0], [1, 1, 1]])
    with pytest.raises(ValueError, match="lower < upper"):
        S.from_grid(np.zeros((3, 3, 3)), [[0, 0, 0], [1, 0, 1]])
    with pytest.raises(ValueError, match=r"\(2, 3\)"):
        S.from_grid(np.zeros((3, 3, 3)), [0, 1])


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize("bad, match", [
    (np.zeros(3), r"reshape\(1, 3\)"),
    (np.zeros((4, 2)), r"\(n, 3\)"),
    (np.array([[0.0, np.nan, 0.0]]), "NaN"),
    (np.array([[0.0, np.inf, 0.0]]), "NaN or inf"),
    (np.array([["a", "b", "c"]]), "real"),
    (np.zeros((2, 3), dtype=bool), "real"),
])
def test_points_are_validated(bad, match):
    for shape in (S.sphere(), S.wireframe()):
        with pytest.raises(ValueError, match=match):
            shape(bad)
        with pytest.raises(ValueError, match=match):
            shape.gradient(bad)


def test_constructor_validation():
    with pytest.raises(ValueError, match="radius"):
        S.sphere(-1.0)
    with pytest.raises(ValueError, match="center"):
        S.sphere(1.0, center=(0, 0))
    with pytest.raises(ValueError, match="r < R"):
        S.torus(1.0, 1.5)
    with pytest.raises(ValueError, match="4/3"):
        S.wireframe(c=1.5)
    with pytest.raises(ValueError, match="separation"):
        S.genus2(separation=2.5)
    with pytest.raises(ValueError, match="callable"):
        S.Shape(3.0)
    with pytest.raises(ValueError, match="bounds"):
        S.Shape(lambda p: p[:, 0], bounds=[[0, 0, 0], [0, 1, 1]])
    with pytest.raises(ValueError, match="genus"):
        S.Shape(lambda p: p[:, 0], genus=-1)
    with pytest.raises(ValueError, match="resolution"):
        S.Shape(lambda p: p[:, 0], resolution=1)
    with pytest.raises(ValueError, match="Shape"):
        S.offset(lambda p: p[:, 0], 0.1)
    with pytest.raises(ValueError, match="k"):
        S.smooth_union(S.sphere(), S.torus(), k=0.0)
    bad_out = S.Shape(lambda p: np.zeros((len(p), 2)))
    with pytest.raises(ValueError, match="expected"):
        bad_out(np.zeros((4, 3)))


def test_large_inputs_are_chunked():
    t = S.torus()
    P = np.random.default_rng(8).uniform(-2, 2, size=(S.CHUNK + 1000, 3))
    direct = np.hypot(np.hypot(P[:, 0], P[:, 1]) - 1.0, P[:, 2]) - 0.4
    assert np.allclose(t(P), direct, atol=1e-15)

"""Tests of the tetrahedral band around a level set (``meshing.band``)."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

import meshing
from dec import TopologyError
from dec.primitives import icosphere, kuhn_grid, solid_torus, thick_torus
from meshing import shapes as S
from meshing.band import GUDHI_MAX_TETS, SNAP

SHAPES = {"sphere": S.sphere, "torus": S.torus, "genus2": S.genus2, "wireframe": S.wireframe}
BETTI = {"sphere": [1, 0, 1], "torus": [1, 2, 1], "genus2": [1, 4, 1], "wireframe": [1, 6, 1]}
_CACHE: dict = {}


def default_band(name):
    if name not in _CACHE:
        _CACHE[name] = meshing.tet_band(SHAPES[name]())
    return _CACHE[name]


def tet_volumes(V, T):
    X = V[T]
    return np.linalg.det(X[:, 1:] - X[:, :1]) / 6.0


# --------------------------------------------------------------------------- every shape
@pytest.mark.parametrize("name", list(SHAPES))
def test_default_band_has_the_topology_of_the_level_set(name):
    band = default_band(name)
    top = band.check_topology()
    g = SHAPES[name]().genus
    s = BETTI[name]
    assert top["passed"] and top["problems"] == []
    assert top["surface_betti"] == s
    assert top["band_betti"] == s + [0]
    assert top["boundary_betti"] == [2 * b for b in s]
    assert top["genus"] == top["expected_genus"] == g
    assert top["chi_surface"] == top["chi_band"] == 2 - 2 * g
    assert top["chi_boundary"] == 2 * (2 - 2 * g)
    assert top["method"] == "gudhi"
    assert top["tets"] == len(band.T) and top["vertices"] == len(band.V)
    assert 2000 < len(band.T) < 60000                      # moderate default bands


@pytest.mark.parametrize("name, resolution", [("sphere", 40), ("torus", 48), ("genus2", 72),
                                              ("wireframe", 60)])
def test_finer_band_has_the_topology_of_the_level_set(name, resolution):
    band = meshing.tet_band(SHAPES[name](), resolution=resolution)
    top = band.topology
    assert top["passed"] and top["band_betti"] == BETTI[name] + [0]
    assert len(band.T) > len(default_band(name).T)


@pytest.mark.parametrize("shape", [S.torus(1.0, 0.2), S.torus(1.0, 0.75), S.genus2(r=0.25),
                                   S.sphere(0.01, (5.0, 5.0, 5.0))], ids=repr)
def test_suggested_resolution_follows_the_parameters(shape):
    band = meshing.tet_band(shape)
    assert band.topology["passed"] and band.topology["genus"] == shape.genus
    assert len(band.T) < 60000


@pytest.mark.parametrize("name", list(SHAPES))
def test_band_structure(name):
    band = default_band(name)
    shape = SHAPES[name]()
    V, T = band.V, band.T
    assert V.dtype == np.float64 and T.dtype == np.int64 and T.shape[1] == 4
    assert np.all(tet_volumes(V, T) > 0)                   # positively oriented
    assert np.array_equal(np.unique(T), np.arange(len(V)))  # no unreferenced vertex
    assert len(np.unique(V, axis=0)) == len(V)
    # values are phi at V, except the snapped ones (moved to level + tau)
    exact = shape(V)
    moved = band.values != exact
    assert np.count_nonzero(moved) == band.n_snapped
    assert np.all(band.values[moved] == band.level + band.snap_tolerance)
    assert np.all(np.abs(exact[moved] - band.level) < band.snap_tolerance)
    # every tet crosses the level set (rings=0), the surface and the interpolation matrices
    pos = band.values[T] >= band.level
    assert np.all(pos.any(axis=1) & ~pos.all(axis=1))
    assert np.allclose(band.B_V @ V, band.V0)
    assert np.allclose(band.B_V @ band.values, band.level)
    assert band.B_F.shape == (len(band.surface.edges0), 4 * len(T))
    assert band.surface.n_degenerate == 0
    assert band.surface.min_area_ratio > 1e-5
    # V0 near the surface; the gradient does not vanish there (the method's requirement)
    assert np.max(np.abs(shape(band.V0))) < 0.5 * band.spacing * np.max(
        np.linalg.norm(shape.gradient(band.V0), axis=1))
    assert np.min(np.linalg.norm(shape.gradient(band.V0), axis=1)) > 0.1
    # grad_phi is the P1 gradient: exact on the linear part, close to grad phi for SDFs
    assert band.grad_phi.shape == (len(T), 3)
    if shape.exact_sdf:
        c = V[T].mean(axis=1)
        cos = np.einsum("ij,ij->i", band.grad_phi, shape.gradient(c)) / np.linalg.norm(
            band.grad_phi, axis=1)
        assert np.median(cos) > 0.99
    for arr in (band.V, band.T, band.values, band.source_index, band.grad_phi):
        assert not arr.flags.writeable
    # normals of F0 point towards increasing values
    F0 = band.F0
    n = np.cross(band.V0[F0[:, 1]] - band.V0[F0[:, 0]], band.V0[F0[:, 2]] - band.V0[F0[:, 0]])
    centroid = band.V0[F0].mean(axis=1)
    assert np.mean(np.einsum("ij,ij->i", n, shape.gradient(centroid)) > 0) > 0.99


def test_band_source_index_and_summary():
    band = default_band("torus")
    cells = np.array(band.params["cells"])
    lo = np.array(band.params["bounds"][0])
    gi = np.stack(np.unravel_index(band.source_index, tuple(cells + 1)), axis=1)
    assert np.allclose(lo + gi * band.spacing, band.V)
    summ = band.summary()
    for key in ("tets", "vertices", "surface_faces", "band_betti", "surface_betti",
                "boundary_betti", "genus", "passed", "timings", "n_snapped", "min_area_ratio"):
        assert key in summ
    assert summ["passed"] and summ["genus"] == 1 and summ["rings"] == 0
    assert set(summ["timings"]) >= {"sample", "band", "march", "topology"}
    assert "torus" in repr(band)
    assert band.complex.counts[3] == len(band.T)


def test_box_is_made_of_cubic_cells():
    band = meshing.tet_band(S.torus(), resolution=20)
    lo, hi = (np.array(b) for b in band.params["bounds"])
    cells = np.array(band.params["cells"])
    assert cells.max() == 20
    assert np.allclose((hi - lo) / cells, band.spacing)
    assert np.all(lo <= S.torus().bounds[0] + 1e-12) and np.all(hi >= S.torus().bounds[1] - 1e-12)


@pytest.mark.parametrize("name", ["torus", "wireframe"])
def test_gudhi_and_duality_agree(name):
    a = meshing.tet_band(SHAPES[name](), resolution=30, betti="gudhi")
    b = meshing.tet_band(SHAPES[name](), resolution=30, betti="duality")
    assert a.topology["method"] == "gudhi" and b.topology["method"] == "duality"
    for key in ("band_betti", "surface_betti", "boundary_betti", "chi_band", "chi_boundary"):
        assert a.topology[key] == b.topology[key]
    assert GUDHI_MAX_TETS >= 100_000


def test_duality_falls_back_to_gudhi_on_a_non_manifold_boundary():
    # a thicker band (one ring) of genus2 has pinched boundary vertices at this resolution
    band = meshing.tet_band(S.genus2(), resolution=50, rings=1, betti="duality", check=False)
    top = band.topology
    assert top["method"] == "gudhi"
    assert top["band_betti"] == band.complex.betti_numbers(2)


@pytest.mark.parametrize("rings", [0, 1])
def test_narrow_band_sampling_is_exact(rings):
    shape = S.wireframe()
    a = meshing.tet_band(shape, resolution=44, rings=rings, check=False)
    b = meshing.tet_band(shape, resolution=44, rings=rings, check=False, narrow=False)
    assert np.array_equal(a.T, b.T) and np.array_equal(a.V, b.V)
    assert np.array_equal(a.values, b.values)
    assert a.params["evaluations"] < b.params["evaluations"] == b.params["grid_vertices"]


def test_width_and_rings_thicken_the_band():
    base = default_band("torus")
    h = base.spacing
    wide = meshing.tet_band(S.torus(), width=0.8 * h)
    ring = meshing.tet_band(S.torus(), resolution=40, rings=1)
    assert len(wide.T) > len(base.T) and wide.topology["passed"]
    assert ring.topology["passed"]
    assert np.array_equal(wide.F0.shape, base.F0.shape)        # same level set


def test_plain_callable_needs_bounds_and_works_with_them():
    def f(p):
        return np.linalg.norm(p, axis=1) - 1.0

    with pytest.raises(ValueError, match="bounds is required"):
        meshing.tet_band(f)
    band = meshing.tet_band(f, resolution=16, bounds=[[-1.4] * 3, [1.4] * 3])
    assert band.topology["surface_betti"] == [1, 0, 1]
    assert band.expected_genus is None
    # with a Lipschitz bound the same band comes from fewer evaluations
    lip = meshing.tet_band(f, resolution=16, bounds=[[-1.4] * 3, [1.4] * 3], lipschitz=1.0)
    assert np.array_equal(lip.T, band.T)
    assert lip.params["evaluations"] < band.params["evaluations"]


def test_other_levels_and_inside_out():
    band = meshing.tet_band(S.torus(), level=0.1)
    assert band.topology["genus"] == 1
    assert np.allclose(band.B_V @ band.values, 0.1)
    assert np.allclose(S.torus()(band.V0), 0.1, atol=0.05)
    t = S.torus()
    inv = S.Shape(lambda p: -t.func(p), bounds=t.bounds, genus=1)
    band = meshing.tet_band(inv)
    assert band.topology["passed"]


def test_mesh_sdf_and_from_grid_shapes():
    V, F = icosphere(3)
    band = meshing.tet_band(S.mesh_sdf(V, F), resolution=20)
    assert band.topology["genus"] == 0
    t = S.torus()
    axes = [np.linspace(t.bounds[0, a], t.bounds[1, a], 41) for a in range(3)]
    G = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    grid = S.from_grid(t(G).reshape(41, 41, 41), t.bounds, genus=1)
    band = meshing.tet_band(grid, resolution=32)
    assert band.topology["genus"] == 1


# --------------------------------------------------------------------------- failing on purpose
def test_far_too_coarse_wireframe_fails_with_the_numbers():
    with pytest.raises(TopologyError) as info:
        meshing.tet_band(S.wireframe(), resolution=14)
    msg = str(info.value)
    assert "band Betti numbers [1, 3, 1, 0] differ from those of the level set [1, 6, 1]" in msg
    assert "resolution=28" in msg and "finer grid" in msg
    band = meshing.tet_band(S.wireframe(), resolution=14, check=False)
    assert not band.topology["passed"]
    with pytest.raises(TopologyError):
        band.check_topology()


def test_coarse_torus_fails_and_a_too_thick_band_fails():
    with pytest.raises(TopologyError, match=r"band Betti numbers \[1, 2, 0, 0\]"):
        meshing.tet_band(S.torus(), resolution=8)
    # one ring at 28 cubes fills the tube (radius 3.2 cells): extra loops appear
    with pytest.raises(TopologyError, match=r"band Betti numbers \[1, 10, 1, 0\] differ"):
        meshing.tet_band(S.torus(), resolution=28, rings=1)


def test_declared_genus_is_checked():
    with pytest.raises(TopologyError, match="genus 1 but the shape declares genus 2"):
        meshing.tet_band(S.torus(), genus=2)


def test_solid_torus_is_not_a_band_of_its_torus():
    V, T = solid_torus(1.0, 0.4)
    x, y, z = V.T
    values = np.hypot(np.hypot(x, y) - 1.0, z) - 0.2
    with pytest.raises(TopologyError) as info:
        meshing.band_from_arrays(V, T, values)
    msg = str(info.value)
    assert "band Betti numbers [1, 1, 0, 0] differ from those of the level set [1, 2, 1]" in msg
    assert "rings=0" in msg


def test_thick_torus_is_a_band_of_its_middle_torus():
    V, T = thick_torus(1.0, 0.4, thickness=0.15)
    x, y, z = V.T
    values = np.hypot(np.hypot(x, y) - 1.0, z) - 0.4
    band = meshing.band_from_arrays(V, T, values, genus=1)
    assert band.topology["band_betti"] == [1, 2, 1, 0]
    assert len(band.T) == len(T)


# --------------------------------------------------------------------------- user arrays
def test_band_from_arrays_on_a_kuhn_grid():
    V, T = kuhn_grid((14, 14, 14), (-1.3, -1.3, -1.3), (1.3, 1.3, 1.3))
    values = np.linalg.norm(V, axis=1) - 1.0 + 0.1 * V[:, 0] * V[:, 1]
    copies = V.copy(), T.copy(), values.copy()
    # the whole box is a ball, not a band around the sphere
    with pytest.raises(TopologyError, match=r"band Betti numbers \[1, 0, 0, 0\]"):
        meshing.band_from_arrays(V, T, values)
    band = meshing.band_from_arrays(V, T, values, rings=0, genus=0)
    assert band.topology["band_betti"] == [1, 0, 1, 0]
    assert np.allclose(V[band.source_index], band.V)
    assert np.array_equal(values[band.source_index], band.values)
    ring = meshing.band_from_arrays(V, T, values, rings=1)
    assert ring.topology["passed"] and len(ring.T) > len(band.T)
    for a, b in zip(copies, (V, T, values), strict=True):
        assert np.array_equal(a, b)                          # inputs not mutated
    # the same band as tet_band on the same grid
    f = S.Shape(lambda p: np.linalg.norm(p, axis=1) - 1.0 + 0.1 * p[:, 0] * p[:, 1],
                bounds=[[-1.3] * 3, [1.3] * 3])
    tb = meshing.tet_band(f, resolution=14, snap=False)
    assert len(tb.T) == len(band.T)
    assert np.allclose(np.sort(tb.V0, axis=0), np.sort(band.V0, axis=0))


def test_band_from_arrays_orientation_gradients_and_snapping():
    V, T = kuhn_grid((10, 10, 10), (-1.25, -1.25, -1.25), (1.25, 1.25, 1.25))
    T_flipped = T.copy()
    T_flipped[::2] = T[::2][:, [1, 0, 2, 3]]                 # half the tets negative
    a = np.array([0.3, -1.0, 2.0])
    lin = V @ a + 0.05
    band = meshing.band_from_arrays(V, T_flipped, lin, rings=0, check=False)
    assert np.all(tet_volumes(band.V, band.T) > 0)
    assert np.allclose(band.grad_phi, a)                      # P1 gradient of a linear field
    sph = np.linalg.norm(V, axis=1) - 1.0                     # exactly 0 at 6 grid vertices
    assert np.count_nonzero(sph == 0) == 6
    raw = meshing.band_from_arrays(V, T, sph, rings=0)
    assert raw.surface.n_degenerate == 6 and raw.n_snapped == 0
    snapped = meshing.band_from_arrays(V, T, sph, rings=0, snap=True)
    assert snapped.n_snapped >= 6 and snapped.surface.n_degenerate == 0
    assert snapped.surface.min_area_ratio > 1e-5
    assert snapped.params["snap"] == SNAP


def test_band_from_arrays_validation():
    V, T = kuhn_grid((3, 3, 3), (-1, -1, -1), (1, 1, 1))
    vals = np.linalg.norm(V, axis=1) - 0.5
    bad = vals.copy()
    bad[7] = np.nan
    with pytest.raises(ValueError, match="vertex 7"):
        meshing.band_from_arrays(V, T, bad)
    with pytest.raises(ValueError, match="shape"):
        meshing.band_from_arrays(V, T, vals[:-1])
    with pytest.raises(ValueError, match="does not cross"):
        meshing.band_from_arrays(V, T, vals + 10)
    with pytest.raises(ValueError, match="vertex index"):
        meshing.band_from_arrays(V[:10], T, vals[:10])
    with pytest.raises(ValueError, match="repeats a vertex"):
        meshing.band_from_arrays(V, np.array([[0, 1, 1, 2]]), vals)
    flat = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]])
    with pytest.raises(ValueError, match="flat"):
        meshing.band_from_arrays(flat, np.array([[0, 1, 2, 3]]), np.array([-1.0, 1, 1, 1]))
    with pytest.raises(ValueError, match="rings"):
        meshing.band_from_arrays(V, T, vals, rings=-1)


# --------------------------------------------------------------------------- degenerate inputs
def test_values_exactly_at_the_level_on_grid_vertices():
    # spacing 0.125 (exact in binary): phi = |x| - 1 is exactly 0 at the 6 points (+-1, 0, 0)...
    sphere = S.sphere(1.0)
    bounds = [[-1.25] * 3, [1.25] * 3]
    band = meshing.tet_band(sphere, resolution=20, bounds=bounds)
    assert band.spacing == 0.125 and band.n_snapped >= 6
    assert band.surface.n_degenerate == 0
    assert band.surface.min_area_ratio > 1e-5
    assert band.topology["surface_betti"] == [1, 0, 1]
    assert np.min(np.abs(band.surface.vertex_t - 0.5)) < 0.5 - 1e-4   # off the grid vertices
    assert np.all((band.surface.vertex_t > 1e-4) & (band.surface.vertex_t < 1 - 1e-4))
    raw = meshing.tet_band(sphere, resolution=20, bounds=bounds, snap=False)
    assert raw.surface.n_degenerate == 6 and raw.surface.min_area_ratio == 0.0
    assert raw.topology["passed"]                               # no crash, topology right


def test_level_set_absent():
    with pytest.raises(ValueError, match=r"does not cross the box .*phi ranges over \[-1"):
        meshing.tet_band(S.sphere(), level=5.0)
    with pytest.raises(ValueError, match="does not cross the box"):
        meshing.tet_band(S.sphere(), bounds=[[2, 2, 2], [3, 3, 3]])


def test_level_set_touching_the_box():
    with pytest.raises(ValueError, match=r"reaches the boundary .*x = xmax") as info:
        meshing.tet_band(S.sphere(), bounds=[[-1.3, -1.3, -1.3], [0.8, 1.3, 1.3]])
    assert "x = xmin" not in str(info.value) and "enlarge bounds" in str(info.value)
    with pytest.raises(ValueError, match="reaches the boundary"):
        meshing.tet_band(S.sphere(), bounds=[[-0.9] * 3, [0.9] * 3])


def test_nan_from_phi_names_a_point():
    def f(p):
        v = np.linalg.norm(p, axis=1) - 1.0
        return np.where(p[:, 0] > 1.0, np.nan, v)

    with pytest.raises(ValueError, match=r"phi returned nan at the point \[1\.\d+"):
        meshing.tet_band(f, resolution=10, bounds=[[-1.3] * 3, [1.3] * 3])
    shape = S.Shape(f, bounds=[[-1.3] * 3, [1.3] * 3], lipschitz=1.0)
    with pytest.raises(ValueError, match="phi returned nan"):
        meshing.tet_band(shape, resolution=10)


@pytest.mark.parametrize("kwargs, match", [
    ({"resolution": 0}, "resolution"),
    ({"resolution": 1.5}, "resolution"),
    ({"resolution": True}, "resolution"),
    ({"resolution": 10**6}, "resolution"),
    ({"bounds": [[0, 0, 0], [1, 1]]}, "bounds"),
    ({"bounds": [[1, 0, 0], [0, 1, 1]]}, "bounds"),
    ({"level": np.nan}, "level"),
    ({"rings": -1}, "rings"),
    ({"width": -0.1}, "width"),
    ({"snap": 0.7}, "snap"),
    ({"betti": "homology"}, "betti"),
    ({"lipschitz": -1.0}, "lipschitz"),
])
def test_tet_band_argument_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        meshing.tet_band(S.sphere(), **kwargs)


def test_non_callable_phi_and_bad_outputs():
    with pytest.raises(ValueError, match="callable"):
        meshing.tet_band(np.zeros(3), bounds=[[0, 0, 0], [1, 1, 1]])
    with pytest.raises(ValueError, match="one value per point"):
        meshing.tet_band(lambda p: p, resolution=4, bounds=[[-1] * 3, [1] * 3])
    with pytest.raises(ValueError, match="real numbers"):
        meshing.tet_band(lambda p: p[:, 0] > 0, resolution=4, bounds=[[-1] * 3, [1] * 3])


def test_public_api():
    assert meshing.marching_tets is meshing.marching.marching_tets
    assert meshing.LevelSetMesh is meshing.marching.LevelSetMesh
    for name in ("sphere", "torus", "genus2", "wireframe", "mesh_sdf"):
        assert callable(getattr(meshing.shapes, name))
    for name in meshing.__all__:
        assert hasattr(meshing, name)
    io = importlib.import_module("meshing.io")
    assert callable(io.read_mesh)


def test_a_level_set_below_the_grid_resolution():
    # one grid vertex (the origin) is barely inside: snapping removes the crossing (clear
    # error); without snapping the band is the star of that vertex, a ball around a sphere
    def f(p):
        return np.linalg.norm(p, axis=1) - 1e-9

    box = [[-1.0] * 3, [1.0] * 3]
    with pytest.raises(ValueError, match="no longer crosses the level"):
        meshing.tet_band(f, resolution=8, bounds=box)
    with pytest.raises(TopologyError, match=r"band Betti numbers \[1, 0, 0, 0\] differ"):
        meshing.tet_band(f, resolution=8, bounds=box, snap=False)


def test_closed_surface_check_on_broken_surfaces():
    """The one-sort twin test (each undirected edge key exactly twice, opposite directions)
    accepts closed oriented surfaces, also two disjoint ones, and refuses a hole, a
    duplicated or flipped triangle, an edge shared by three triangles and two surfaces glued
    at one vertex (a pinch); the row sort by min/max equals np.sort."""
    from meshing.band import _closed_surface_fast, _sort3

    band = meshing.tet_band(meshing.shapes.torus())
    F = np.asarray(band.F0)
    assert _closed_surface_fast(F) == (True, 1, 0)
    off = F.max() + 1
    assert _closed_surface_fast(np.vstack([F, F + off])) == (True, 2, 0)
    assert _closed_surface_fast(F[:, ::-1]) == (True, 1, 0)
    flipped = F.copy()
    flipped[7] = flipped[7, ::-1]
    pinch = np.where(F == F[0, 0], F[0, 0], F + off)
    a, b = F[0, 0], F[0, 1]
    three = np.vstack([F, [[a, b, off + 5]], [[b, a, off + 6]]])
    for bad in (F[1:], np.vstack([F, F[:1]]), flipped, np.vstack([F, pinch]), three):
        assert _closed_surface_fast(bad)[0] is False
    R = np.random.default_rng(0).integers(0, 50, size=(200, 3))
    assert np.array_equal(_sort3(R), np.sort(R, axis=1))

"""Mesh files (libigl, meshio) and open3d conversions: round trips, cell data, bad files."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from dec import SimplicialComplex
from dec import primitives as P
from dec.primitives import kuhn_grid
from meshing.io import (
    MeshReadError,
    from_open3d_tetra_mesh,
    from_open3d_triangle_mesh,
    open3d_level_set,
    read_mesh,
    to_open3d_tetra_mesh,
    to_open3d_triangle_mesh,
    write_mesh,
)


@pytest.fixture(scope="module")
def surface():
    V, F = P.torus(n_major=12, n_minor=7)
    rng = np.random.default_rng(0)
    return V + 1e-3 * rng.standard_normal(V.shape), F      # coordinates with many digits


@pytest.fixture(scope="module")
def tets():
    V, T = kuhn_grid((3, 2, 2), (0, 0, 0), (1.5, 1.0, 1.0))
    rng = np.random.default_rng(1)
    return V + 1e-3 * rng.standard_normal(V.shape), T


# ---------------------------------------------------------------- triangle formats (libigl)


@pytest.mark.parametrize("ext, tol", [(".obj", 1e-14), (".off", 1e-14), (".ply", 0.0)])
def test_triangle_round_trip(tmp_path, surface, ext, tol):
    V, F = surface
    path = tmp_path / f"s{ext}"
    write_mesh(path, V, F)
    V2, F2, info = read_mesh(path)
    assert V2.dtype == np.float64 and F2.dtype == np.int64
    assert np.array_equal(F2, F)
    err = np.abs(V2 - V).max() / np.abs(V).max()
    assert err <= tol
    if ext == ".ply":                                   # binary PLY with float64: exact
        assert b"binary" in path.read_bytes()[:200] and b"double" in path.read_bytes()[:200]
    assert info == {"format": ext, "unreferenced_vertices": 0, "cell_data": {}}


def test_stl_round_trip_is_welded_and_keeps_faces(tmp_path, surface):
    V, F = surface
    path = tmp_path / "s.stl"
    write_mesh(path, V, F)
    V2, F2, _ = read_mesh(path)
    assert V2.shape == V.shape and F2.shape == F.shape
    _d, j = cKDTree(V).query(V2)
    assert len(np.unique(j)) == len(V)
    assert np.array_equal(V2, V[j].astype(np.float32).astype(np.float64))   # binary: float32
    assert np.array_equal(j[F2], F)                      # same faces, same orientation, in order


def test_triangle_formats_refuse_tets_and_cell_data(tmp_path, surface, tets):
    V, F = surface
    with pytest.raises(ValueError, match=r"use \.vtu"):
        write_mesh(tmp_path / "t.obj", *tets)
    with pytest.raises(ValueError, match=r"use \.vtu"):
        write_mesh(tmp_path / "s.off", V, F, cell_data={"a": np.zeros(len(F))})
    with pytest.raises(ValueError, match=r"use \.vtu"):
        write_mesh(tmp_path / "s.xyz", V, F)


# ---------------------------------------------------------------- meshio formats


@pytest.mark.parametrize("ext", [".vtu", ".vtk", ".msh"])
def test_tet_round_trip_with_cell_data(tmp_path, tets, ext):
    V, T = tets
    rng = np.random.default_rng(2)
    data = {"scalar": rng.standard_normal(len(T)), "vector": rng.standard_normal((len(T), 3)),
            "label": np.arange(len(T), dtype=np.int64)}
    path = tmp_path / f"t{ext}"
    write_mesh(path, V, T, cell_data=data)
    V2, T2, info = read_mesh(path)
    assert np.array_equal(V2, V) and np.array_equal(T2, T) and T2.dtype == np.int64
    for key, val in data.items():
        np.testing.assert_array_equal(info["cell_data"][key], val)
    assert info["format"] == ext and info["unreferenced_vertices"] == 0


def test_medit_keeps_one_integer_label(tmp_path, tets):
    V, T = tets
    path = tmp_path / "t.mesh"
    labels = np.arange(len(T)) % 5
    write_mesh(path, V, T, cell_data={"region": labels})
    V2, T2, info = read_mesh(path)
    assert np.array_equal(V2, V) and np.array_equal(T2, T)
    np.testing.assert_array_equal(info["cell_data"]["medit:ref"], labels)
    with pytest.raises(ValueError, match="one integer label"):
        write_mesh(path, V, T, cell_data={"x": np.zeros(len(T))})
    with pytest.raises(ValueError, match="one integer label"):
        write_mesh(path, V, T, cell_data={"a": labels, "b": labels})


@pytest.mark.parametrize("ext", [".vtu", ".msh", ".mesh"])
def test_tet_round_trip_without_cell_data(tmp_path, tets, ext):
    V, T = tets
    write_mesh(tmp_path / f"t{ext}", V, T)
    V2, T2, _ = read_mesh(tmp_path / f"t{ext}")
    assert np.array_equal(V2, V) and np.array_equal(T2, T)


def test_triangle_mesh_in_vtu_with_vector_data(tmp_path, surface):
    V, F = surface
    v = np.random.default_rng(3).standard_normal((len(F), 3))
    write_mesh(tmp_path / "s.vtu", V, F, cell_data={"field": v})
    V2, F2, info = read_mesh(tmp_path / "s.vtu")
    assert np.array_equal(V2, V) and np.array_equal(F2, F)
    np.testing.assert_array_equal(info["cell_data"]["field"], v)


def test_write_validates(tmp_path, surface):
    V, F = surface
    with pytest.raises(ValueError, match="cell_data"):
        write_mesh(tmp_path / "s.vtu", V, F, cell_data={"a": np.zeros(len(F) + 1)})
    with pytest.raises(ValueError, match="index"):
        write_mesh(tmp_path / "s.vtu", V, F + len(V))
    with pytest.raises(ValueError, match="NaN"):
        write_mesh(tmp_path / "s.vtu", np.full_like(V, np.nan), F)
    with pytest.raises(ValueError, match="columns"):
        write_mesh(tmp_path / "s.vtu", V, F[:, :2])
    assert not (tmp_path / "s.vtu").exists()


# ---------------------------------------------------------------- bad files


EXTS = [".obj", ".off", ".ply", ".stl", ".vtu", ".vtk", ".msh", ".mesh"]
CONTENTS = {
    "empty": b"",
    "text": b"hello world\nthis is not a mesh\n",
    "binary": bytes(np.random.default_rng(4).integers(0, 256, 300, dtype=np.uint8)),
}


@pytest.mark.parametrize("ext", EXTS)
@pytest.mark.parametrize("kind", sorted(CONTENTS))
def test_bad_files_raise_mesh_read_error(tmp_path, capsys, ext, kind):
    path = tmp_path / f"bad{ext}"
    path.write_bytes(CONTENTS[kind])
    with pytest.raises(MeshReadError, match=r"bad\.\w+: (could not read|empty mesh)"):
        read_mesh(path)
    assert capsys.readouterr().out == ""                 # meshio's messages are captured


@pytest.mark.parametrize("name, text", [
    ("huge.off", "OFF\n1000000000 1 0\n0 0 0\n"),
    ("huge.ply", "ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\n"
                 "property float y\nproperty float z\nelement face 1\n"
                 "property list uchar int vertex_indices\nend_header\n0 0 0\n"),
])
def test_headers_declaring_too_much_are_refused_before_parsing(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(MeshReadError, match="header declares"):
        read_mesh(path)


def test_missing_and_unsupported(tmp_path):
    with pytest.raises(MeshReadError, match="no such file"):
        read_mesh(tmp_path / "nope.obj")
    (tmp_path / "a.txt").write_text("1 2 3\n")
    with pytest.raises(MeshReadError, match="unsupported extension"):
        read_mesh(tmp_path / "a.txt")


def test_points_only_vtu_is_refused(tmp_path):
    import meshio

    meshio.write(tmp_path / "p.vtu", meshio.Mesh(np.zeros((3, 3)), [("vertex", [[0], [1], [2]])]))
    with pytest.raises(MeshReadError, match="no triangle or tetra cells"):
        read_mesh(tmp_path / "p.vtu")


# ---------------------------------------------------------------- open3d


def test_open3d_triangle_round_trip(surface):
    import open3d as o3d

    V, F = surface
    m = to_open3d_triangle_mesh(V, F)
    assert isinstance(m, o3d.geometry.TriangleMesh)
    assert np.asarray(m.triangles).dtype == np.int32
    V2, F2 = from_open3d_triangle_mesh(m)
    assert V2.dtype == np.float64 and F2.dtype == np.int64
    assert np.array_equal(V2, V) and np.array_equal(F2, F)
    V2[0] = 99.0                                          # a copy, not a view of open3d's data
    assert np.asarray(m.vertices)[0, 0] != 99.0
    assert m.is_edge_manifold() and m.euler_poincare_characteristic() == 0


def test_open3d_tetra_round_trip(tets):
    import open3d as o3d

    V, T = tets
    m = to_open3d_tetra_mesh(V, T.astype(np.int32))
    assert isinstance(m, o3d.geometry.TetraMesh)
    V2, T2 = from_open3d_tetra_mesh(m)
    assert T2.dtype == np.int64 and np.array_equal(V2, V) and np.array_equal(T2, T)


def test_open3d_conversions_validate(surface, tets):
    V, F = surface
    with pytest.raises(ValueError, match="columns"):
        to_open3d_triangle_mesh(V, tets[1])
    with pytest.raises(ValueError, match="index"):
        to_open3d_triangle_mesh(V, F + len(V))
    with pytest.raises(ValueError, match="columns"):
        to_open3d_tetra_mesh(V, F)
    with pytest.raises(ValueError, match="TriangleMesh"):
        from_open3d_triangle_mesh(to_open3d_tetra_mesh(*tets))
    with pytest.raises(ValueError, match="TetraMesh"):
        from_open3d_tetra_mesh(to_open3d_triangle_mesh(V, F))


def test_open3d_level_set(tets):
    V, T = tets
    phi = V @ np.array([0.3, -0.8, 0.45]) - 0.05
    W, F = open3d_level_set(V, T, phi, 0.0)
    assert W.dtype == np.float64 and F.dtype == np.int64 and len(F) > 0
    # vertices on the level set of the P1 interpolant, which is linear here
    assert np.abs(W @ np.array([0.3, -0.8, 0.45]) - 0.05).max() <= 1e-14
    with pytest.raises(ValueError, match="vertex 2"):
        open3d_level_set(V, T, np.where(np.arange(len(V)) == 2, np.nan, phi))
    with pytest.raises(ValueError, match="shape"):
        open3d_level_set(V, T, phi[:-1])


# ---------------------------------------------------------------- malformed files (issue 12)
_PLY_HEAD = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float {y}\n"
             "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
             "end_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n")
MALFORMED = {
    # each crashed libigl's reader (double free, SIGSEGV) or was read wrongly
    "mixed.ply": (_PLY_HEAD.format(y="y") + "3 0 1 2\n4 0 1 2 3\n", "same simplex"),
    "w.ply": (_PLY_HEAD.format(y="w") + "3 0 1 2\n3 0 1 3\n", "x, y and z"),
    "short.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1\nf 1 2 3\n", "a face with 1"),
    "float.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1.7 2 3\n", "not an integer index"),
    "bad.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\nzz\n3 0 1 2\n", "a vertex needs"),
}


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_malformed_files_exit_2_in_one_line_without_crash(tmp_path, name):
    import subprocess
    import sys

    text, fragment = MALFORMED[name]
    path = tmp_path / name
    path.write_text(text)
    res = subprocess.run([sys.executable, "-m", "hodge.cli", "topology", str(path)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, (res.returncode, res.stderr)     # not -6 / -11: no crash
    assert res.stdout == "" and len(res.stderr.strip().splitlines()) == 1
    assert fragment in res.stderr


def test_polygons_are_triangulated_and_obj_variants_read(tmp_path):
    cube = tmp_path / "cube.ply"       # an all-quad cube: 12 triangles, a sphere
    cube.write_text("ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\n"
                    "property float y\nproperty float z\nelement face 6\n"
                    "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n"
                    "1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n4 0 3 2 1\n4 4 5 6 7\n"
                    "4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n")
    V, S, _ = read_mesh(cube)
    assert S.shape == (12, 3) and SimplicialComplex(S).betti_numbers() == [1, 0, 1]
    obj = tmp_path / "v.obj"           # texture indices, negative indices, a quad, comments
    obj.write_text("# c\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/1\n"
                   "f -3 -1 -2\nf 1 2 4 3 # quad\n")
    V, S, _ = read_mesh(obj)
    assert sorted(map(sorted, S.tolist())) == [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]
    off = tmp_path / "blank.off"       # a blank line after the header (CGAL's elephant.off)
    off.write_text("OFF\n\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n4 0 1 3 2\n")
    V, S, _ = read_mesh(off)
    assert len(V) == 4 and S.shape == (3, 3)

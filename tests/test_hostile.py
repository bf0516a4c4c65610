"""Hostile input (issue 12): outputs written safely, usage errors on one line, the band's
memory guard, and the implicit decomposer's argument checks."""

from __future__ import annotations

import re
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

from dec import primitives as P
from dec.files import atomic_output
from meshing import shapes, tet_band
from meshing.band import PROBE_RESOLUTION
from meshing.io import write_mesh
from meshing.memory import MemoryBudgetError, format_bytes, parse_size


def _hodge(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hodge.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


# ------------------------------------------------------------------ atomic, symlink-safe files
def test_atomic_output_keeps_the_old_file_on_failure(tmp_path):
    dst = tmp_path / "out.txt"
    dst.write_text("old")
    with pytest.raises(RuntimeError), atomic_output(dst) as tmp:
        tmp.write_text("half")
        raise RuntimeError("writer died")
    assert dst.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]   # no temporary left


def test_atomic_output_replaces_a_symlink_not_its_target(tmp_path):
    victim = tmp_path / "victim.obj"
    victim.write_text("precious")
    link = tmp_path / "out" / "mesh.obj"
    link.parent.mkdir()
    link.symlink_to(victim)
    V, F = P.torus(n_major=8, n_minor=4)
    write_mesh(link, V, F)
    assert victim.read_text() == "precious"
    assert not link.is_symlink() and link.stat().st_size > 0


def test_atomic_output_refuses_a_directory(tmp_path):
    with pytest.raises(IsADirectoryError), atomic_output(tmp_path):
        pass


def test_cli_out_does_not_write_through_symlinks(tmp_path):
    V, F = P.torus(n_major=12, n_minor=6)
    mesh = tmp_path / "torus.obj"
    write_mesh(mesh, V, F)
    victim = tmp_path / "victim.npz"
    victim.write_bytes(b"keep me")
    out = tmp_path / "out"
    out.mkdir()
    (out / "decomposition.npz").symlink_to(victim)
    (out / "decomposition.vtu").symlink_to(tmp_path / "elsewhere.vtu")
    r = _hodge("decompose", str(mesh), "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    assert victim.read_bytes() == b"keep me"
    assert not (tmp_path / "elsewhere.vtu").exists()
    assert not (out / "decomposition.npz").is_symlink()
    with np.load(out / "decomposition.npz") as z:
        assert z["curl_free"].shape == (len(F), 3)
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]   # no temporaries


def test_cli_out_refuses_a_symlink_to_the_input(tmp_path):
    V, F = P.torus(n_major=12, n_minor=6)
    mesh = tmp_path / "topology.vtu"
    write_mesh(mesh, V, F)
    before = mesh.read_bytes()
    out = tmp_path / "out"
    out.mkdir()
    (out / "topology.vtu").symlink_to(mesh)
    r = _hodge("topology", str(mesh), "--out", str(out))
    assert r.returncode == 2 and "overwrite the input" in r.stderr
    assert mesh.read_bytes() == before


# ------------------------------------------------------------------ usage errors
@pytest.mark.parametrize("args", [(), ("bogus",), ("decompose",),
                                  ("decompose", "x.obj", "--boundary", "sideways"),
                                  ("implicit", "--resolution", "abc")])
def test_usage_errors_are_one_line_plus_the_usage(args):
    r = _hodge(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 2, r.stderr
    assert re.match(r"hodge( \w+)?: error: ", lines[0])
    assert lines[1].startswith("usage: hodge") and "--help" in lines[1]
    assert r.stdout == ""


# ------------------------------------------------------------------ memory guard of the band
def test_parse_size():
    assert parse_size("8G") == 8 * 2 ** 30
    assert parse_size("500M") == 500 * 2 ** 20
    assert parse_size("1.5GiB") == int(1.5 * 2 ** 30)
    assert parse_size("1e9") == 10 ** 9
    assert parse_size(4096) == 4096
    for bad in ("abc", "-1G", "0", "nan", "", "1X"):
        with pytest.raises(ValueError):
            parse_size(bad)


def test_resolution_2048_is_refused_before_allocating():
    tracemalloc.start()
    with pytest.raises(MemoryBudgetError, match=r"largest resolution that fits is about \d+"):
        tet_band(shapes.torus(), resolution=2048, max_memory="16G")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 200 * 2 ** 20          # only the probe band was built


def test_largest_resolution_named_fits_the_budget():
    budget = 300 * 2 ** 20
    with pytest.raises(MemoryBudgetError) as info:
        tet_band(shapes.torus(), resolution=1024, max_memory=budget)
    fits = int(re.search(r"fits is about (\d+)", str(info.value)).group(1))
    assert PROBE_RESOLUTION < fits < 1024
    tracemalloc.start()
    band = tet_band(shapes.torus(), resolution=fits, max_memory=budget, check=False)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak <= budget, format_bytes(peak)
    # and the estimate is not vacuous: twice the resolution is refused
    with pytest.raises(MemoryBudgetError):
        tet_band(shapes.torus(), resolution=2 * fits, max_memory=budget)
    assert len(band.T) > 0


def test_estimate_tracks_the_measured_peak():
    from meshing.band import _check_memory

    shp = shapes.wireframe()
    tracemalloc.start()
    band = tet_band(shp, resolution=160, check=False, max_memory=float("inf"))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    size = np.asarray(shp.bounds[1]) - np.asarray(shp.bounds[0])

    def probe(r):
        return tet_band(shp, r, check=False, max_memory=float("inf"))

    # a budget 10 % below the measured peak is refused, one 40 % above it passes
    with pytest.raises(MemoryBudgetError):
        _check_memory(int(0.9 * peak), 160, size, probe, False)
    _check_memory(int(1.4 * peak), 160, size, probe, False)
    assert len(band.T)


def test_cli_max_memory():
    r = _hodge("implicit", "--resolution", "2048", "--json")
    assert r.returncode == 2 and r.stdout == ""
    assert "largest resolution that fits" in r.stderr and len(r.stderr.splitlines()) == 1
    r = _hodge("implicit", "--max-memory", "lots")
    assert r.returncode == 2 and "memory size" in r.stderr


# ------------------------------------------------------------------ implicit arguments
@pytest.fixture(scope="module")
def torus_band():
    return tet_band(shapes.torus())


@pytest.mark.parametrize("kw, pattern", [
    ({"samples": -1}, "samples must be an integer in"),
    ({"samples": 2.5}, "samples must be an integer"),
    ({"max_samples": 0}, "max_samples must be an integer"),
    ({"lam": float("nan")}, "lam must be finite"),
    ({"lam": -1.0}, "lam must be > 0"),
    ({"edge_shift": float("inf")}, "edge_shift must be finite"),
    ({"edge_shift": 0.0}, "edge_shift must be > 0"),
    ({"seed": -3}, "seed must be an integer >= 0"),
    ({"cross_check": "yes"}, "cross_check must be"),
])
def test_implicit_arguments_are_checked(torus_band, kw, pattern):
    from hodge.implicit import ImplicitDecomposer

    with pytest.raises(ValueError, match=pattern):
        ImplicitDecomposer(torus_band, **kw)


# ------------------------------------------------------------------ badly shaped meshes
def _spiked_torus():
    """The fuzz case: the 48-face torus seed with one vertex of one facet thrown out to
    x = -56000 (its STL file welds it into a far-flung vertex)."""
    import fuzzing

    from meshing.io import read_mesh

    lines = fuzzing.seed_files("stl-ascii")[2][1].split(b"\n")
    lines[304] = b"      vertex -55981.140026835594 -0.8660254037844383 -0.4"
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        path = f"{d}/spike.stl"
        with open(path, "wb") as fh:
            fh.write(b"\n".join(lines))
        V, F, _ = read_mesh(path)
    return V, F


def _stretched_cube():
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=float)
    F = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    V[3, 1] = -2e19                      # float64 cannot resolve the unit edges next to it
    return V, F


@pytest.mark.parametrize("make, message", [
    (_spiked_torus, "numerically singular.*edge lengths span"),
    (_stretched_cube, "degenerate|numerically singular")])
def test_badly_shaped_meshes_are_a_user_error(make, message, tmp_path):
    """Fuzzing found these exit 1 with an internal SolverError ('pinned system has relative
    residual 1.02e-06', 'not positive definite'); the mesh's shape is the cause, so the
    error names it and the CLI exits 2 with one line."""
    import warnings

    from hodge import Decomposer

    V, F = make()
    with pytest.raises(ValueError, match=message), warnings.catch_warnings():
        warnings.simplefilter("ignore")          # the constant field is not tangent
        Decomposer(V, F).decompose(np.zeros((len(F), 3)) + [1.0, 0.0, 0.0])
    mesh = tmp_path / "bad.obj"
    write_mesh(mesh, V, F)
    r = _hodge("decompose", str(mesh), "--json")
    assert r.returncode == 2 and r.stdout == "" and len(r.stderr.splitlines()) == 1, r.stderr


def test_ill_conditioned_but_valid_solves_are_refined():
    """A residual slightly above the check after the first solve is brought down by
    refinement; the solution then satisfies the system to the check."""
    import scipy.sparse as sp

    from dec.solvers import SINGULAR_RTOL, SingularSPDSolver

    n = 200
    rng = np.random.default_rng(0)
    w = 10.0 ** rng.uniform(-7, 7, n - 1)            # path graph, weights over 14 decades
    L = sp.diags([np.r_[w, 0] + np.r_[0, w], -w, -w], [0, 1, -1]).tocsr()
    x = rng.standard_normal(n)
    s = SingularSPDSolver(L, np.zeros(n, dtype=int))
    y = s.solve(L @ x)
    assert s.last_residual <= SINGULAR_RTOL
    assert np.linalg.norm(L @ y - L @ x) <= SINGULAR_RTOL * np.linalg.norm(L @ x)


def test_outputs_get_the_umask_mode(tmp_path):
    """mkstemp makes files 0600; outputs get the mode of a plain open() (0666 & ~umask)."""
    import os

    old = os.umask(0o022)
    try:
        with atomic_output(tmp_path / "x.txt") as tmp:
            tmp.write_text("x")
    finally:
        os.umask(old)
    assert (tmp_path / "x.txt").stat().st_mode & 0o777 == 0o644


def test_stack_npz_holds_the_mesh_its_potentials_index(tmp_path):
    """A stack run on a mesh with an unused vertex row: the npz's V must match f (the
    decomposer drops the row); it wrote the input V beside the decomposer's f."""
    from hodge import operators as ops

    V, F = P.torus(n_major=12, n_minor=6)
    V2 = np.vstack([V, [[9.0, 9.0, 9.0]]])
    mesh = tmp_path / "m.obj"
    write_mesh(mesh, V2, F)
    n = ops.face_normals(V, F)
    rng = np.random.default_rng(0)
    stack = rng.standard_normal((3, len(F), 3))
    stack -= np.einsum("kij,ij->ki", stack, n)[:, :, None] * n
    np.save(tmp_path / "frames.npy", stack)
    out = tmp_path / "out"
    r = _hodge("decompose", str(mesh), "--field", str(tmp_path / "frames.npy"), "--out",
               str(out), "--json")
    assert r.returncode == 0, r.stderr
    with np.load(out / "decomposition.npz") as z:
        assert z["V"].shape == V.shape and z["f"].shape == (3, len(V))
        np.testing.assert_allclose(z["V"], V, rtol=0, atol=1e-12)     # OBJ text: 15 digits
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]


def test_dask_cache_key_sees_every_weight():
    from hodge.distributed import mesh_key

    V, F = P.torus(n_major=40, n_minor=20)             # 1600 faces: repr abbreviates
    w1 = np.ones(len(F))
    w2 = w1.copy()
    w2[len(F) // 2] = 2.0
    assert mesh_key(V, F, {"inner_product": w1}) != mesh_key(V, F, {"inner_product": w2})
    assert mesh_key(V, F, {"inner_product": w1}) == mesh_key(V, F, {"inner_product": w1.copy()})

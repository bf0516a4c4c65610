"""The ``hodge`` command: topology reports, JSON keys, exit status 2 on bad input."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dec import primitives as P
from hodge.cli import TOPOLOGY_KEYS, main
from meshing.io import MeshReadError, read_mesh, write_mesh


def run_json(capsys, *args):
    rc = main(list(args))
    out = capsys.readouterr().out
    assert rc == 0
    return json.loads(out)


@pytest.mark.parametrize("ext", [".obj", ".off", ".ply", ".stl", ".vtu", ".msh"])
def test_topology_json_triangle_mesh(tmp_path, capsys, ext):
    V, F = P.torus(n_major=10, n_minor=6)
    path = tmp_path / f"torus{ext}"
    write_mesh(path, V, F)
    rep = run_json(capsys, "topology", str(path), "--json")
    assert set(TOPOLOGY_KEYS) <= set(rep)
    assert rep["vertices"] == 60 and rep["edges"] == 180 and rep["faces"] == 120
    assert rep["tets"] == 0
    assert rep["betti"] == [1, 2, 1] and rep["euler_characteristic"] == 0 and rep["genus"] == 1
    assert rep["closed"] and rep["manifold"] and rep["orientable"]
    assert rep["boundary_loops"] == 0 and rep["components"] == 1


@pytest.mark.parametrize("ext", [".vtu", ".msh", ".mesh"])
def test_topology_json_tet_mesh(tmp_path, capsys, ext):
    V, T = P.thick_torus(n_major=6, n_minor=4, n_layers=1)
    path = tmp_path / f"shell{ext}"
    write_mesh(path, V, T)
    rep = run_json(capsys, "topology", str(path), "--json")
    assert rep["tets"] == len(T) and rep["betti"] == [1, 2, 1, 0]
    assert rep["boundary_loops"] == 2 and not rep["closed"] and rep["manifold"]
    assert rep["genus"] is None


def test_topology_open_nonorientable(tmp_path, capsys):
    V, F = P.moebius_strip()
    path = tmp_path / "m.off"
    write_mesh(path, V, F)
    rep = run_json(capsys, "topology", str(path), "--json")
    assert rep["orientable"] is False and rep["boundary_loops"] == 1 and rep["betti"] == [1, 1, 0]


def test_topology_table(tmp_path, capsys):
    V, F = P.icosphere(1)
    path = tmp_path / "s.obj"
    write_mesh(path, V, F)
    assert main(["topology", str(path)]) == 0
    out = capsys.readouterr().out
    assert "betti" in out and "[1, 0, 1]" in out and "genus" in out


@pytest.mark.parametrize("content, name, fragment", [
    (None, "missing.obj", "no such file"),
    ("hello", "notes.txt", "unsupported extension"),
    ("this is not a mesh\n", "bad.off", "could not read|empty mesh"),
    ("", "empty.obj", "could not read|empty mesh"),
])
def test_bad_files_exit_2_one_line(tmp_path, capsys, content, name, fragment):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    rc = main(["topology", str(path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1
    import re
    assert re.search(fragment, err), err


def test_bad_cells_exit_2(tmp_path, capsys):
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    path = tmp_path / "deg.off"
    path.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 1\n")
    assert main(["topology", str(path)]) == 2
    assert "repeats a vertex" in capsys.readouterr().err
    del V


def test_read_mesh_reports_unreferenced_vertices(tmp_path):
    path = tmp_path / "extra.off"
    path.write_text("OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n5 5 5\n3 0 1 2\n")
    V, F, info = read_mesh(path)
    assert V.shape == (4, 3) and F.tolist() == [[0, 1, 2]]
    assert info["unreferenced_vertices"] == 1
    with pytest.raises(MeshReadError, match="no such file"):
        read_mesh(tmp_path / "nope.vtu")


def test_stl_is_welded(tmp_path):
    V, F = P.icosphere(1)
    path = tmp_path / "s.stl"
    write_mesh(path, V, F)
    V2, F2, _ = read_mesh(path)
    assert len(V2) == len(V) and len(F2) == len(F)


def test_console_script_and_demo(tmp_path):
    exe = Path(sys.executable).with_name("hodge")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "hodge.cli"]
    res = subprocess.run([*cmd, "demo", "--json", "--out", str(tmp_path)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    rep = json.loads(res.stdout)
    tor = rep["explicit_torus"]
    assert tor["betti"] == [1, 2, 1] and tor["harmonic_dim"] == tor["expected_harmonic_dim"] == 2
    assert tor["orthogonality_residual"] < 1e-10 and tor["reconstruction_residual"] < 1e-12
    imp = rep["implicit_torus"]
    assert imp["band_betti"] == [1, 2, 1, 0] and imp["surface_betti"] == [1, 2, 1]
    assert imp["harmonic_dim"] == imp["expected_harmonic_dim"] == 2
    assert (tmp_path / "decomposition.vtu").exists()
    assert (tmp_path / "implicit_band.vtu").exists()
    for png in ("decomposition.png", "implicit.png"):        # pictures of the parts
        data = (tmp_path / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000
    res = subprocess.run([*cmd, "demo", "--out", str(tmp_path / "d2")], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0 and "PASS" in res.stdout and "implicit.png" in res.stdout
    res = subprocess.run([*cmd, "--help"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "topology" in res.stdout and "decompose" in res.stdout
    for sub in ("topology", "decompose", "implicit", "demo"):
        res = subprocess.run([*cmd, sub, "--help"], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0 and "usage" in res.stdout


DECOMPOSE_KEYS = {"genus", "betti", "expected_harmonic_dim", "harmonic_dim",
                  "orthogonality_residual", "reconstruction_residual", "timings"}


@pytest.mark.parametrize("kind", ["random", "gradient", "rotated", "harmonic", "mixed"])
def test_decompose_json_field_kinds(tmp_path, capsys, kind):
    V, F = P.genus_surface(2)
    path = tmp_path / "g2.obj"
    write_mesh(path, V, F)
    rep = run_json(capsys, "decompose", str(path), "--field-kind", kind, "--json")
    assert DECOMPOSE_KEYS <= set(rep)
    assert rep["genus"] == 2 and rep["harmonic_dim"] == 4 and rep["betti"] == [1, 4, 1]
    assert rep["orthogonality_residual"] < 1e-10 and rep["reconstruction_residual"] < 1e-12


@pytest.mark.parametrize("mode", ["complement", "solve"])
def test_decompose_div_free_modes(tmp_path, capsys, mode):
    """--div-free: both modes give the same parts; the complement mode reports its residual
    and writes g (solved for the npz) equal to the edge solve's."""
    V, F = P.torus()
    path = tmp_path / "t.obj"
    write_mesh(path, V, F)
    out = tmp_path / mode
    rep = run_json(capsys, "decompose", str(path), "--field-kind", "mixed", "--div-free", mode,
                   "--out", str(out), "--json")
    assert rep["div_free_from"] == mode and rep["status"] == "PASS"
    assert ("complement_residual" in rep) == (mode == "complement")
    if mode == "complement":
        assert rep["complement_residual"] < 1e-10
    data = np.load(out / "decomposition.npz")
    from hodge import Decomposer

    dcp = Decomposer(data["V"], data["F"], div_free="solve")
    np.testing.assert_allclose((dcp.JG_E @ data["g"]).reshape(-1, 3), data["div_free"],
                               atol=1e-9 * np.abs(data["input"]).max())
    with pytest.raises(SystemExit):
        main(["decompose", str(path), "--div-free", "edge"])


def test_decompose_field_file_and_out(tmp_path, capsys):
    import meshio

    V, F = P.torus()
    path = tmp_path / "t.off"
    write_mesh(path, V, F)
    v = np.cross(np.random.default_rng(0).standard_normal((len(F), 3)), [0, 0, 1.0])
    np.save(tmp_path / "v.npy", v)
    with pytest.warns(UserWarning, match="not tangent"):
        rep = run_json(capsys, "decompose", str(path), "--field", str(tmp_path / "v.npy"),
                       "--out", str(tmp_path / "o"), "--json")
    assert rep["normal_component"] > 0
    data = np.load(tmp_path / "o" / "decomposition.npz")
    from hodge.operators import face_normals

    n = face_normals(data["V"], data["F"])
    tangent = v - np.einsum("ij,ij->i", v, n)[:, None] * n          # the field decomposed
    np.testing.assert_allclose(data["curl_free"] + data["div_free"] + data["harmonic"],
                               tangent, atol=1e-12 * np.abs(v).max())
    m = meshio.read(tmp_path / "o" / "decomposition.vtu")
    assert set(m.cell_data) >= {"curl_free", "div_free", "harmonic", "input"}


@pytest.mark.parametrize("make, fragment", [
    (lambda d: P.klein_bottle()[1], "not orientable"),
])
def test_decompose_bad_meshes_exit_2(tmp_path, capsys, make, fragment):
    F = make(None)
    V = P.klein_bottle()[0] if "orientable" in fragment else P.torus()[0]
    path = tmp_path / "bad.off"
    write_mesh(path, V, F)
    assert main(["decompose", str(path)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_decompose_wrong_field_shape_exit_2(tmp_path, capsys):
    V, F = P.torus()
    path = tmp_path / "t.off"
    write_mesh(path, V, F)
    np.save(tmp_path / "v.npy", np.zeros((3, 3)))
    assert main(["decompose", str(path), "--field", str(tmp_path / "v.npy")]) == 2
    assert "shape (576, 3)" in capsys.readouterr().err
    assert main(["decompose", str(path), "--field", str(tmp_path / "missing.npy")]) == 2
    assert main(["decompose", str(path), "--field-kind", "harmonic"]) == 0
    V, F = P.icosphere(1)
    write_mesh(tmp_path / "s.off", V, F)
    capsys.readouterr()
    assert main(["decompose", str(tmp_path / "s.off"), "--field-kind", "harmonic"]) == 2
    assert "genus 0" in capsys.readouterr().err


IMPLICIT_KEYS = DECOMPOSE_KEYS | {"tets", "band_betti", "surface_betti", "spectral_gap"}


@pytest.mark.parametrize("shape, genus", [("sphere", 0), ("torus", 1), ("genus2", 2)])
def test_implicit_json(capsys, shape, genus):
    rep = run_json(capsys, "implicit", "--shape", shape, "--json")
    assert IMPLICIT_KEYS <= set(rep)
    assert rep["genus"] == genus and rep["harmonic_dim"] == 2 * genus
    assert rep["band_betti"] == [1, 2 * genus, 1, 0]
    assert rep["orthogonality_residual"] < 1e-10
    # strict JSON: the infinite gap of genus 0 (no lambda_2g) is null, not "Infinity"
    assert rep["spectral_gap"] > 3 if genus else rep["spectral_gap"] is None
    assert rep["harmonic_status"] == "PASS" and rep["certificate"]["passed"]


def test_implicit_surface_metric(capsys):
    rep = run_json(capsys, "implicit", "--shape", "torus", "--metric", "surface", "--json")
    assert rep["metric"] == "surface" and rep["harmonic_dim"] == 2
    assert rep["orthogonality_residual"] < 1e-10


def test_implicit_table_and_out(tmp_path, capsys):
    import meshio

    assert main(["implicit", "--shape", "torus", "--field-kind", "harmonic",
                 "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and "spectral gap" in out
    m = meshio.read(tmp_path / "implicit_band.vtu")
    assert {"normal", "curl_free", "div_free", "harmonic"} <= set(m.cell_data)


def test_implicit_bad_input_exit_2(capsys):
    assert main(["implicit", "--shape", "wireframe", "--resolution", "10"]) == 2
    err = capsys.readouterr().err
    assert "Betti" in err and len(err.strip().splitlines()) == 1
    assert main(["implicit", "--shape", "sphere", "--field-kind", "harmonic"]) == 2
    assert "genus 0" in capsys.readouterr().err


def test_progress_on_stderr_and_quiet(capsys, monkeypatch):
    monkeypatch.setenv("HODGE_PROGRESS", "1")
    assert main(["implicit", "--shape", "sphere"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) >= 4 and all(line.startswith("[") and " s] " in line for line in err)
    assert "band" in err[0]
    assert main(["implicit", "--shape", "sphere", "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    assert main(["--quiet", "implicit", "--shape", "sphere"]) == 0
    assert capsys.readouterr().err == ""


def test_topology_out_writes_vtu_and_picture(tmp_path, capsys):
    import meshio

    V, T = P.thick_torus(n_major=6, n_minor=4, n_layers=1)
    path = tmp_path / "shell.vtu"
    write_mesh(path, V, T)
    assert main(["topology", str(path), "--out", str(tmp_path / "o")]) == 0
    assert "topology.png" in capsys.readouterr().out
    m = meshio.read(tmp_path / "o" / "topology.vtu")
    assert "component" in m.cell_data
    assert (tmp_path / "o" / "topology.png").read_bytes()[:4] == b"\x89PNG"


def test_internal_errors_are_one_line(capsys, monkeypatch):
    import hodge.cli as cli

    def boom(args):
        raise RuntimeError("solver exploded\nsecond line")

    monkeypatch.setattr(cli, "cmd_demo", boom)
    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    for action in parser._subparsers._group_actions[0].choices.values():
        if action.prog.endswith("demo"):
            action.set_defaults(func=boom)
    assert main(["demo"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "internal error: RuntimeError: solver exploded" in err[0]


def test_traceback_accepted_after_the_subcommand(tmp_path, capsys):
    """Every error message suggests --traceback; it works after the sub-command too."""
    missing = str(tmp_path / "missing.obj")
    assert main(["topology", missing]) == 2
    assert "error" in capsys.readouterr().err
    with pytest.raises((ValueError, OSError)):
        main(["topology", missing, "--traceback"])
    with pytest.raises((ValueError, OSError)):
        main(["--traceback", "topology", missing])


def test_user_file_errors_exit_2(tmp_path, capsys):
    V, F = P.torus(n_major=10, n_minor=6)
    mesh = tmp_path / "t.off"
    write_mesh(mesh, V, F)
    empty = tmp_path / "empty.npy"
    empty.write_bytes(b"")
    assert main(["decompose", str(mesh), "--field", str(empty)]) == 2
    assert "cannot read field file" in capsys.readouterr().err
    long_name = tmp_path / ("x" * 300 + ".obj")
    assert main(["topology", str(long_name)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "internal error" not in err
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["decompose", str(mesh), "--out", str(afile)]) == 2
    assert "not a directory" in capsys.readouterr().err


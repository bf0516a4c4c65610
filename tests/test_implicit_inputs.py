"""The implicit decomposition on the user's own surfaces and fields (issue 11, item 5):
``hodge implicit --mesh / --sdf / --field``, ``decompose_implicit(callable | Shape | Band, v)``
and :mod:`hodge.implicit_inputs` (what each input means, and every refusal)."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from dec import TopologyError
from dec import primitives as P
from hodge.cli import main
from hodge.implicit import ImplicitDecomposer, decompose_implicit
from hodge.implicit_inputs import as_band, check_grid, field_on_band, read_mesh_shape, read_sdf
from meshing import shapes as S
from meshing import tet_band
from meshing.io import write_mesh

MESH_RES = 24          # genus-2 voxel mesh: the band's topology is right from 16
GRID_N = 33            # torus samples per side; the band takes the grid's resolution, 32


def strict_json(text: str) -> dict:
    """json.loads that refuses NaN / Infinity (what --json promises)."""
    def refuse(const):
        raise AssertionError(f"non-strict JSON constant {const}")
    return json.loads(text, parse_constant=refuse)


def run_json(capsys, *argv) -> tuple[int, dict]:
    capsys.readouterr()
    code = main(["implicit", *argv, "--json"])
    return code, strict_json(capsys.readouterr().out)


def run_error(capsys, *argv) -> str:
    """Exit status 2 and one line on stderr naming the reason; returns that line."""
    capsys.readouterr()
    assert main(["implicit", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("hodge implicit: error: "), err
    return err


def torus_grid(n: int = GRID_N):
    tor = S.torus()
    b = np.array(tor.bounds)
    axes = [np.linspace(b[0, i], b[1, i], n) for i in range(3)]
    X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return tor(X).reshape(n, n, n), b


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    V, F = P.genus_surface(2)
    write_mesh(d / "genus2.obj", V, F)
    values, bounds = torus_grid()
    np.savez(d / "torus.npz", values=values, bounds=bounds)
    np.save(d / "torus_values.npy", values)
    (d / "field.py").write_text("import numpy as np\n\n\ndef v(p):\n    return np.stack("
                                "[np.sin(p[:, 1]), p[:, 0] * p[:, 2], np.cos(p[:, 0])], 1)\n")
    return SimpleNamespace(dir=d, mesh=d / "genus2.obj", npz=d / "torus.npz",
                           npy=d / "torus_values.npy", py=d / "field.py", V=V, F=F,
                           values=values, bounds=bounds)


def smooth_field(p):
    return np.stack([np.sin(p[:, 1]), p[:, 0] * p[:, 2], np.cos(p[:, 0])], axis=1)


def assert_certified(rep, genus: int) -> None:
    """The issue's acceptance numbers on one report (mapping or strict-JSON dict)."""
    assert rep["genus"] == genus and rep["harmonic_dim"] == 2 * genus
    assert rep["reconstruction_residual"] < 1e-10
    assert rep["orthogonality_residual"] < 1e-12
    checks = {c["name"] if isinstance(c, dict) else c.name: c
              for c in (rep["certificate"]["checks"] if isinstance(rep, dict)
                        else rep.certificate.checks)}
    count = checks["Rayleigh count (lambda h^2 < threshold)"]
    value = count["value"] if isinstance(count, dict) else count.value
    assert value == 2 * genus                  # counted from the spectrum, not by construction
    if genus:
        assert rep["harmonic_agreement"] > 0.99
    assert rep["status" if isinstance(rep, dict) else "harmonic_status"] == "PASS"


# ---------------------------------------------------------------------------- surfaces
def test_mesh_sdf_genus2_through_python(files):
    phi = read_mesh_shape(files.mesh)
    assert phi.genus == 2 and phi.name == "genus2" and phi.exact_sdf
    band = as_band(phi, resolution=MESH_RES)
    assert band.expected_genus == 2                  # the band is checked against the mesh
    res = decompose_implicit(phi, smooth_field, resolution=MESH_RES)
    assert res.report.passed
    assert_certified(res.report, 2)
    # same surface from arrays (meshing.shapes.mesh_sdf), same parts
    again = decompose_implicit(S.mesh_sdf(files.V, files.F), smooth_field,
                               resolution=MESH_RES)
    np.testing.assert_allclose(again.curl_free, res.curl_free, atol=1e-12)


def test_mesh_sdf_genus2_through_cli(files, capsys, tmp_path):
    code, rep = run_json(capsys, "--mesh", str(files.mesh), "--resolution", str(MESH_RES),
                         "--out", str(tmp_path))
    assert code == 0
    assert rep["input"] == "mesh" and rep["mesh_genus"] == 2 and rep["shape"] == "genus2"
    assert rep["field"] == "mixed" and rep["field_at"] == "tets"
    assert_certified(rep, 2)
    with np.load(tmp_path / "implicit.npz") as out:
        assert out["T"].shape == (rep["tets"], 4) and out["V"].shape == (rep["vertices"], 3)
    # the table (not JSON) names the input
    capsys.readouterr()
    assert main(["implicit", "--mesh", str(files.mesh), "--resolution", str(MESH_RES)]) == 0
    out = capsys.readouterr().out
    assert "signed distance of" in out and "PASS" in out


def test_mesh_band_genus_is_checked(files, capsys):
    # too coarse for the genus-2 mesh: the band's topology differs, refused with the numbers
    err = run_error(capsys, "--mesh", str(files.mesh), "--resolution", "8")
    assert "Betti" in err
    # a genus declared against the mesh's is refused by the band's check
    with pytest.raises(TopologyError, match="declares genus 1"):
        as_band(read_mesh_shape(files.mesh), resolution=MESH_RES, genus=1)


@pytest.mark.parametrize("how", ["npz", "npy"])
def test_sampled_grid_through_cli(files, capsys, how):
    args = (["--sdf", str(files.npz)] if how == "npz" else
            ["--sdf", str(files.npy), "--bounds", *map(str, files.bounds.ravel())])
    code, rep = run_json(capsys, *args, "--genus", "1")
    assert code == 0 and rep["input"] == "sdf"
    assert_certified(rep, 1)
    assert rep["tets"] > 0


def test_sampled_grid_through_python(files):
    values, bounds = files.values.copy(), files.bounds.copy()
    values.setflags(write=False)
    keep = values.copy()
    res = decompose_implicit(S.from_grid(values, bounds, genus=1), smooth_field)
    assert_certified(res.report, 1)
    np.testing.assert_array_equal(values, keep)
    # the file reader gives the same shape (values and box)
    phi = read_sdf(files.npz)
    p = np.random.default_rng(1).uniform(bounds[0], bounds[1], (50, 3))
    np.testing.assert_allclose(phi(p), S.from_grid(values, bounds)(p), atol=1e-15)
    # a wrong declared genus is caught (genus from the caller, checked by the band)
    with pytest.raises(TopologyError, match="declares genus 2"):
        decompose_implicit(read_sdf(files.npz, genus=2))


@pytest.mark.parametrize("shape, genus, resolution", [
    (S.sphere, 0, 12), (S.torus, 1, 20), (S.genus2, 2, 28), (S.wireframe, 3, 24)])
def test_built_in_shapes_and_plain_callable(shape, genus, resolution):
    phi = shape()
    res = decompose_implicit(phi, resolution=resolution)
    assert_certified(res.report, genus)
    if genus == 1:
        # a plain function with bounds gives the same band and parts (genus not declared)
        plain = decompose_implicit(lambda p: phi(p), resolution=resolution,
                                   bounds=phi.bounds, genus=1)
        np.testing.assert_allclose(plain.div_free, res.div_free, atol=1e-12)


def test_band_passed_as_is():
    band = tet_band(S.torus(), 20)
    res = decompose_implicit(band, smooth_field)
    want = ImplicitDecomposer(band).decompose(smooth_field(band.V[band.T].mean(axis=1)))
    np.testing.assert_allclose(res.harmonic, want.harmonic, atol=1e-13)
    with pytest.raises(ValueError, match="resolution, bounds cannot apply to a Band"):
        decompose_implicit(band, resolution=24, bounds=[[-2] * 3, [2] * 3])


def test_surface_refusals(files):
    with pytest.raises(ValueError, match="needs bounds="):
        decompose_implicit(lambda p: np.linalg.norm(p, axis=1) - 1)
    with pytest.raises(ValueError, match=r"shape factory; call it.*torus\(\.\.\.\)"):
        decompose_implicit(S.torus)
    with pytest.raises(ValueError, match="mesh_sdf"):
        decompose_implicit((files.V, files.F))
    with pytest.raises(ValueError, match="got str"):
        decompose_implicit("torus")


# ---------------------------------------------------------------------------- grid checks
def test_grid_refusals(files, tmp_path):
    values, bounds = files.values, files.bounds
    with pytest.raises(ValueError, match=r"shape \(nx, ny, nz\).*got shape \(33, 1089\)"):
        check_grid(values.reshape(33, -1))
    bad = values.copy()
    bad[3, 4, 5] = np.nan
    with pytest.raises(ValueError, match=r"1 NaN or inf sample\(s\), first at index \(3, 4, 5\)"):
        check_grid(bad)
    with pytest.raises(ValueError, match=r"is not in the grid.*range over \[0\.1"):
        check_grid(np.abs(values) + 0.1)
    with pytest.raises(ValueError, match="reaches the faces x = xmin"):
        check_grid(values[8:])                    # the grid cut through the torus
    with pytest.raises(ValueError, match="real array"):
        check_grid(values > 0)
    with pytest.raises(ValueError, match=r"bounds must have shape \(2, 3\)"):
        check_grid(values, [0, 1])
    with pytest.raises(ValueError, match="lower < upper"):
        check_grid(values, [[1, 0, 0], [0, 1, 1]])
    # files
    np.savez(tmp_path / "nobounds.npz", values=values)
    with pytest.raises(ValueError, match=r"'values' .* and 'bounds' .*it holds \['values'\]"):
        read_sdf(tmp_path / "nobounds.npz")
    with pytest.raises(ValueError, match="holds only the samples; give the box"):
        read_sdf(files.npy)
    with pytest.raises(ValueError, match="holds its own bounds"):
        read_sdf(files.npz, bounds)
    with pytest.raises(ValueError, match=r"must be \.npz"):
        read_sdf(tmp_path / "grid.txt")
    with pytest.raises(ValueError, match="no such file"):
        read_sdf(tmp_path / "missing.npz")
    np.savez(tmp_path / "badgenus.npz", values=values, bounds=bounds, genus=1.5)
    with pytest.raises(ValueError, match="'genus' must be one integer"):
        read_sdf(tmp_path / "badgenus.npz")


def test_cli_input_refusals(files, capsys, tmp_path):
    assert "holds only the samples" in run_error(capsys, "--sdf", str(files.npy))
    assert "holds its own bounds" in run_error(capsys, "--sdf", str(files.npz), "--bounds",
                                               *map(str, files.bounds.ravel()))
    assert "--bounds is the box" in run_error(capsys, "--mesh", str(files.mesh), "--bounds",
                                              "0", "0", "0", "1", "1", "1")
    assert "--genus is the expected genus" in run_error(capsys, "--mesh", str(files.mesh),
                                                        "--genus", "2")
    assert "declares genus 3" in run_error(capsys, "--sdf", str(files.npz), "--genus", "3")
    assert "--field-at says how" in run_error(capsys, "--shape", "sphere", "--field-at",
                                              "vertices")
    # open mesh, with the repair hint; tet mesh; missing file
    V, F = P.genus_surface(1)
    write_mesh(tmp_path / "open.obj", V, F[:-1])
    err = run_error(capsys, "--mesh", str(tmp_path / "open.obj"))
    assert "has a boundary (1 boundary loop(s))" in err and "hodge repair" in err
    Vt, Tt = P.thick_torus(n_major=6, n_minor=4, n_layers=1)
    write_mesh(tmp_path / "tets.vtu", Vt, Tt)
    assert "is a tet mesh" in run_error(capsys, "--mesh", str(tmp_path / "tets.vtu"))
    assert "no such file" in run_error(capsys, "--mesh", str(tmp_path / "missing.obj"))
    # two surfaces: argparse's one-line usage error
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["implicit", "--mesh", str(files.mesh), "--sdf", str(files.npz)])
    assert exc.value.code == 2 and "not allowed with" in capsys.readouterr().err


def test_non_manifold_mesh_refused(tmp_path, capsys):
    # two tetrahedron surfaces sharing one vertex: a bow-tie (closed, not manifold)
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0],
                  [0, 0, -1]], dtype=float)
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3],
                  [0, 4, 5], [0, 6, 4], [0, 5, 6], [4, 6, 5]])
    write_mesh(tmp_path / "bowtie.obj", V, F)
    err = run_error(capsys, "--mesh", str(tmp_path / "bowtie.obj"))
    assert "not a manifold: vertex [0] is a pinch point" in err and "hodge repair" in err


def test_out_never_overwrites_an_input(files, capsys, tmp_path):
    src = tmp_path / "implicit.npz"                  # the name of the command's npz output
    src.write_bytes(files.npz.read_bytes())
    before = src.read_bytes()
    err = run_error(capsys, "--sdf", str(src), "--genus", "1", "--out", str(tmp_path))
    assert "would overwrite the input" in err
    assert src.read_bytes() == before


# ---------------------------------------------------------------------------- fields
@pytest.fixture(scope="module")
def small():
    """A small torus band, its decomposer, and the centroids."""
    band = tet_band(S.torus(), 20)
    return SimpleNamespace(band=band, dcp=ImplicitDecomposer(band),
                           c=band.V[band.T].mean(axis=1), k=len(band.T), n=len(band.V))


def test_fields_tets_vertices_callable(small):
    band, dcp, k, n = small.band, small.dcp, small.k, small.n
    assert k != n
    at_tets = smooth_field(small.c)
    at_vertices = smooth_field(np.asarray(band.V))
    for arr in (at_tets, at_vertices):
        arr.setflags(write=False)
    keep = at_vertices.copy()
    # (k, 3): tet values as given
    x, info = field_on_band(band, at_tets)
    assert info == {"field": "array", "field_at": "tets"}
    np.testing.assert_array_equal(x, at_tets)
    # (n, 3): each tet takes the mean of its four vertices (by hand for tet 0)
    x, info = field_on_band(band, at_vertices)
    assert info["field_at"] == "vertices"
    t0 = band.T[0]
    np.testing.assert_allclose(x[0], (at_vertices[t0[0]] + at_vertices[t0[1]]
                                      + at_vertices[t0[2]] + at_vertices[t0[3]]) / 4, atol=1e-15)
    np.testing.assert_array_equal(at_vertices, keep)
    # a callable: at the centroids, or at the vertices then averaged
    x, info = field_on_band(band, smooth_field)
    assert info == {"field": "callable", "field_at": "tets"}
    np.testing.assert_array_equal(x, at_tets)
    y, info = field_on_band(band, smooth_field, field_at="vertices")
    assert info["field_at"] == "vertices"
    np.testing.assert_allclose(y, field_on_band(band, at_vertices)[0], atol=0)
    # None: the random ambient field of the seed
    z, info = field_on_band(band, None, seed=3)
    assert info["field"] == "random"
    np.testing.assert_array_equal(z, np.random.default_rng(3).standard_normal((k, 3)))
    # through decompose_implicit: the parts of the averaged field, and the reading reported
    res = decompose_implicit(band, at_vertices)
    want = dcp.decompose(at_vertices[band.T].mean(axis=1))
    np.testing.assert_allclose(res.curl_free, want.curl_free, atol=1e-13)
    assert res.report.details["field_at"] == "vertices"
    assert res.report.to_dict()["field"] == "array"


def test_callable_may_write_into_its_points(small):
    def rude(p):
        p -= 1.0                                   # a fresh array: the band is untouched
        return np.ones((len(p), 3))

    V = np.array(small.band.V)
    x, _ = field_on_band(small.band, rude)
    assert x.shape == (small.k, 3)
    np.testing.assert_array_equal(small.band.V, V)


def test_ambiguous_field_prefers_tets():
    # 5 vertices, 5 tets (a fake band: only V and T are read)
    band = SimpleNamespace(V=np.eye(5, 3), T=np.array([[0, 1, 2, 3], [1, 2, 3, 4],
                                                       [0, 2, 3, 4], [0, 1, 3, 4],
                                                       [0, 1, 2, 4]]))
    v = np.arange(15.0).reshape(5, 3)
    x, info = field_on_band(band, v)
    assert info["field_at"] == "tets"
    np.testing.assert_array_equal(x, v)
    x, info = field_on_band(band, v, field_at="vertices")
    assert info["field_at"] == "vertices"
    np.testing.assert_allclose(x[1], v[1:].mean(axis=0))


def test_field_refusals(small):
    band, k, n = small.band, small.k, small.n
    with pytest.raises(ValueError, match=rf"shape \({k}, 3\) \(one vector per tet\) or "
                                         rf"\({n}, 3\) \(one per band vertex\).*got shape "
                                         r"\(7, 3\)"):
        field_on_band(band, np.zeros((7, 3)))
    with pytest.raises(ValueError, match="got shape"):
        field_on_band(band, np.zeros((k, 2)))
    bad = np.zeros((k, 3))
    bad[11, 2] = np.inf
    with pytest.raises(ValueError, match=r"NaN or inf.*tet 11"):
        field_on_band(band, bad)
    with pytest.raises(ValueError, match="real"):
        field_on_band(band, np.zeros((k, 3), dtype=complex))
    with pytest.raises(ValueError, match=rf"field_at='vertices' needs shape \({n}, 3\)"):
        field_on_band(band, np.zeros((k, 3)), field_at="vertices")
    with pytest.raises(ValueError, match=rf"field_at='tets' needs shape \({k}, 3\)"):
        field_on_band(band, np.zeros((n, 3)), field_at="tets")
    with pytest.raises(ValueError, match="field_at must be one of auto, tets, vertices"):
        field_on_band(band, None, field_at="faces")
    with pytest.raises(ValueError, match=rf"returned shape \({k},\) for {k} points"):
        field_on_band(band, lambda p: p[:, 0])
    with pytest.raises(ValueError, match=rf"returned shape \({n}, 2\) for {n} points "
                                         r"\(band vertices\)"):
        field_on_band(band, lambda p: p[:, :2], field_at="vertices")

    def nan_at_5(p):
        out = np.array(p)
        out[5, 0] = np.nan
        return out

    with pytest.raises(ValueError, match=r"output has NaN or inf.*tet centroid 5"):
        field_on_band(band, nan_at_5)
    with pytest.raises(ValueError, match=r"not an .* array"):
        field_on_band(band, lambda p: [[1.0, 2.0], [3.0]])


def test_cli_field_files(files, capsys, tmp_path, small):
    band = small.band
    # the band of `--shape torus --resolution 20` is the one of the fixture
    at_vertices = smooth_field(np.asarray(band.V))
    np.save(tmp_path / "v_vertices.npy", at_vertices)
    np.save(tmp_path / "v_tets.npy", smooth_field(small.c))
    base = ["--shape", "torus", "--resolution", "20"]
    _, by_vertices = run_json(capsys, *base, "--field", str(tmp_path / "v_vertices.npy"))
    _, by_function = run_json(capsys, *base, "--field", f"{files.py}:v", "--field-at",
                              "vertices")
    _, by_tets = run_json(capsys, *base, "--field", str(tmp_path / "v_tets.npy"))
    _, fn_tets = run_json(capsys, *base, "--field", f"{files.py}:v")
    assert by_vertices["field_at"] == by_function["field_at"] == "vertices"
    assert by_tets["field_at"] == fn_tets["field_at"] == "tets"
    for rep in (by_vertices, by_function, by_tets, fn_tets):
        assert_certified(rep, 1)
    # same field, same decomposition: the harmonic coefficients agree
    want = small.dcp.decompose(at_vertices[band.T].mean(axis=1)).report
    np.testing.assert_allclose(by_vertices["harmonic_coefficients"],
                               want["harmonic_coefficients"], atol=1e-12)
    np.testing.assert_allclose(by_function["harmonic_coefficients"],
                               want["harmonic_coefficients"], atol=1e-12)
    np.testing.assert_allclose(by_tets["harmonic_coefficients"],
                               fn_tets["harmonic_coefficients"], atol=1e-12)
    # refusals, each one line, exit 2
    np.save(tmp_path / "wrong.npy", np.zeros((10, 3)))
    assert "(10, 3)" in run_error(capsys, *base, "--field", str(tmp_path / "wrong.npy"))
    assert "name the function too" in run_error(capsys, *base, "--field", str(files.py))
    assert "defines no function 'w'" in run_error(capsys, *base, "--field", f"{files.py}:w")
    assert "no such file" in run_error(capsys, *base, "--field", str(tmp_path / "no.py:v"))
    assert "cannot read field file" in run_error(capsys, *base, "--field",
                                                 str(tmp_path / "missing.npy"))
    np.savez(tmp_path / "two.npz", a=np.zeros(3), b=np.zeros(3))
    assert "archive of arrays" in run_error(capsys, *base, "--field", str(tmp_path / "two.npz"))
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["implicit", *base, "--field", str(tmp_path / "v_tets.npy"), "--field-kind",
              "random"])
    assert exc.value.code == 2 and "not allowed with" in capsys.readouterr().err


def test_help_shows_an_example_per_input_kind(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["implicit", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for example in ("hodge implicit --shape genus2", "hodge implicit --mesh surface.obj",
                    "hodge implicit --sdf grid.npz", "--sdf values.npy --bounds",
                    "--field v_tets.npy", "--field v_vertices.npy", "--field-at vertices",
                    "--field myfield.py:v", "hodge.decompose_implicit("):
        assert example in out, example

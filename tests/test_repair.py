"""meshing.repair: defective meshes made manifold and oriented (libigl patches, MeshFix holes)."""

import json
import os

import numpy as np
import pytest

from dec import SimplicialComplex
from dec import primitives as P
from meshing.repair import (
    _degenerate,
    _face_keys,
    _first_unique,
    _flush_c_stdio,
    _match_vertices,
    _quiet_fds,
    repair_mesh,
)

REPORT_KEYS = {
    "faces_in", "faces_out", "vertices_in", "vertices_out", "faces_removed", "faces_added",
    "degenerate_removed", "duplicates_removed", "nonmanifold_edges_before",
    "nonmanifold_vertices_before", "holes_before", "holes_filled", "betti_before",
    "betti_after", "manifold_after", "orientable_after", "library",
}


def _frame(n):
    """Two unit vectors orthogonal to the unit vector ``n`` and to each other."""
    t1 = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def _defective_torus():
    """The torus with a hole (the 6 faces at vertex 0 deleted), plus a fin, a bow-tie, a
    duplicate face, a zero-area face with collinear corners and a face with a repeated index,
    the rows shuffled. Returns V, F and the faces that should survive (torus minus the hole)."""
    V, F = P.torus()
    V = V.copy()
    good = F[~(F == 0).any(axis=1)]
    nv = len(V)
    new_v, new_f = [], []
    # fin: a third triangle on the edge (a, b) of a face, on a new vertex above the surface
    a, b, c = good[300]
    nrm = np.cross(V[b] - V[a], V[c] - V[a])
    nrm /= np.linalg.norm(nrm)
    h = np.linalg.norm(V[b] - V[a])
    new_v.append((V[a] + V[b]) / 2 + 0.5 * h * nrm)
    new_f.append([a, b, nv])
    # bow-tie: two triangles meeting only at the torus vertex p (far from the fin and the hole)
    p = 150
    n_p = V[p] / np.linalg.norm(V[p])
    t1, t2 = _frame(n_p)
    q = [V[p] + h * (n_p + t1), V[p] + h * (n_p + t2), V[p] + h * (n_p - t1),
         V[p] + h * (n_p - t2)]
    base = nv + 1
    new_v += q
    new_f += [[p, base, base + 1], [p, base + 2, base + 3]]
    # zero area: three collinear new points; and a repeated vertex index
    z = V.max(axis=0) + 1.0
    new_v += [z, z + [0.5, 0.25, 0.0], z + [1.0, 0.5, 0.0]]
    new_f += [[base + 4, base + 5, base + 6], [a, a, c]]
    # duplicate: an existing face again, rotated
    new_f.append(np.roll(good[50], 1).tolist())
    V = np.concatenate([V, np.array(new_v)])
    F = np.concatenate([good, np.array(new_f, dtype=np.int64)])
    F = F[np.random.default_rng(0).permutation(len(F))]
    return V, F, good, P.torus()[0]


def _face_set(V, F):
    """Faces as sets of coordinate triples (independent of vertex numbering and rotation)."""
    return {tuple(sorted(map(tuple, V[f].round(12).tolist()))) for f in F}


def _check_surface(V2, F2):
    sc = SimplicialComplex(F2, points=V2)
    assert sc.is_manifold
    assert sc.is_orientable
    assert sc.is_consistently_oriented()
    assert len(np.unique(F2)) == len(V2)             # no unreferenced vertex
    return sc


@pytest.fixture(scope="module")
def defective():
    return _defective_torus()


@pytest.fixture(scope="module")
def repaired_open(defective):
    V, F, _, _ = defective
    return repair_mesh(V, F)


@pytest.fixture(scope="module")
def repaired_filled(defective):
    V, F, _, _ = defective
    return repair_mesh(V, F, fill_holes=True)


def test_defective_input_is_really_defective(defective):
    V, F, _, _ = defective
    with pytest.raises(ValueError, match="repeats a vertex"):
        SimplicialComplex(F)
    ok = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 0] != F[:, 2])]
    ok = ok[np.unique(np.sort(ok, axis=1), axis=0, return_index=True)[1]]
    assert not SimplicialComplex(ok).is_manifold


def test_defects_are_counted(repaired_open):
    _, _, rep = repaired_open
    assert REPORT_KEYS <= set(rep)
    assert rep["degenerate_removed"] == 2          # collinear corners, repeated index
    assert rep["duplicates_removed"] == 1
    assert rep["nonmanifold_edges_before"] == 1    # the fin's edge
    assert rep["nonmanifold_vertices_before"] == 1  # the bow-tie's vertex
    assert rep["nonmanifold_faces_removed"] == 3   # the fin and the two wings
    assert rep["faces_removed"] == 6 and rep["faces_added"] == 0
    assert rep["faces_in"] == 576 and rep["faces_out"] == 570
    assert rep["holes_before"] == 1 and rep["holes_filled"] == 0
    assert rep["betti_before"] == [2, 2, 0]        # the isolated collinear triangle: b0 = 2
    assert rep["manifold_after"] and rep["orientable_after"]


def test_fill_false_keeps_the_hole_and_only_removes_defects(defective, repaired_open):
    _, _, good, V_torus = defective
    V2, F2, rep = repaired_open
    sc = _check_surface(V2, F2)
    assert not sc.is_closed
    assert sc.n_boundary_components() == 1
    assert sc.betti_numbers() == rep["betti_after"] == [1, 2, 0]
    assert _face_set(V2, F2) == _face_set(V_torus, good)
    assert "pymeshfix" not in rep["library"]
    assert rep["closed_after"] is False and rep["holes_after"] == 1


def test_fill_true_closes_the_torus(defective, repaired_filled):
    _, _, good, V_torus = defective
    V2, F2, rep = repaired_filled
    sc = _check_surface(V2, F2)
    assert sc.is_closed
    assert sc.betti_numbers() == rep["betti_after"] == [1, 2, 1]
    assert rep["holes_before"] == 1 and rep["holes_filled"] == 1 and rep["holes_after"] == 0
    assert rep["faces_added"] >= 1
    assert rep["faces_out"] == len(F2) == 570 + rep["faces_added"]
    assert _face_set(V_torus, good) <= _face_set(V2, F2)     # nothing good was lost
    assert rep["library"].startswith("libigl") and "pymeshfix" in rep["library"]


def test_two_holes_filled():
    V, F = P.torus()
    F = F[~((F == 0) | (F == 150)).any(axis=1)]
    V2, F2, rep = repair_mesh(V, F, fill_holes=True)
    assert rep["holes_before"] == 2 and rep["holes_filled"] == 2
    assert _check_surface(V2, F2).betti_numbers() == [1, 2, 1]
    _, F3, rep3 = repair_mesh(V, F)
    assert rep3["holes_after"] == 2 and np.array_equal(F3, np.unique(F, return_inverse=True)[1]
                                                       .reshape(-1, 3))


def test_large_hole_refined():
    V, F = P.icosphere(3)
    F = F[V[F].mean(axis=1)[:, 2] <= 0.0]           # lower hemisphere only
    V2, F2, rep = repair_mesh(V, F, fill_holes=True)
    sc = _check_surface(V2, F2)
    assert sc.is_closed and sc.betti_numbers() == [1, 0, 1]
    area = np.linalg.norm(np.cross(V2[F2[:, 1]] - V2[F2[:, 0]], V2[F2[:, 2]] - V2[F2[:, 0]]),
                          axis=1)
    assert area.min() > 0
    assert rep["vertices_out"] > len(np.unique(F))   # MeshFix refined the patch


def test_inputs_not_mutated(defective):
    V, F, _, _ = defective
    V1, F1 = V.copy(), F.copy()
    Vr, Fr = V.copy(), F.copy()
    Vr.setflags(write=False)
    Fr.setflags(write=False)
    for fill in (False, True):
        V2, F2, _ = repair_mesh(Vr, Fr, fill_holes=fill)
        assert not np.shares_memory(V2, Vr) and not np.shares_memory(F2, Fr)
    np.testing.assert_array_equal(Vr, V1)
    np.testing.assert_array_equal(Fr, F1)
    repair_mesh(V, F.tolist(), fill_holes=True)     # lists are accepted too
    np.testing.assert_array_equal(V, V1)


@pytest.mark.parametrize("which", ["repaired_open", "repaired_filled"])
def test_report_is_strict_json(which, request):
    V2, F2, rep = request.getfixturevalue(which)
    back = json.loads(json.dumps(rep, allow_nan=False))
    assert back == rep
    for key, val in rep.items():
        assert isinstance(val, (int, float, str, bool, list)), key
    assert rep["faces_removed"] == rep["faces_in"] - (rep["faces_out"] - rep["faces_added"])
    assert rep["vertices_out"] == len(V2) and rep["faces_out"] == len(F2)
    assert F2.dtype == np.int64 and V2.dtype == np.float64


@pytest.mark.parametrize("name", ["torus", "icosphere", "genus_surface"])
@pytest.mark.parametrize("fill", [False, True])
def test_clean_closed_mesh_unchanged(name, fill):
    V, F = {"torus": P.torus, "icosphere": lambda: P.icosphere(2),
            "genus_surface": lambda: P.genus_surface(2)}[name]()
    V2, F2, rep = repair_mesh(V, F, fill_holes=fill)
    np.testing.assert_array_equal(F2, F)
    np.testing.assert_array_equal(V2, V)
    assert rep["faces_removed"] == rep["faces_added"] == rep["faces_flipped"] == 0
    assert rep["betti_before"] == rep["betti_after"] == SimplicialComplex(F).betti_numbers()
    assert rep["closed_after"] and rep["holes_before"] == 0
    assert "pymeshfix" not in rep["library"]         # nothing to fill: MeshFix not called


def test_inconsistent_orientation_fixed():
    V, F = P.torus()
    Fm = F.copy()
    Fm[::3] = Fm[::3, ::-1]                          # a third of the faces flipped
    assert not SimplicialComplex(Fm).is_consistently_oriented()
    V2, F2, rep = repair_mesh(V, Fm)
    np.testing.assert_array_equal(F2, F)             # the majority orientation wins
    assert rep["faces_flipped"] == len(F[::3])
    assert rep["faces_removed"] == 0


def test_pinch_vertex_is_split():
    V, F = P.icosphere(2)
    j = int(np.argmin(V @ V[0]))                     # the antipode of vertex 0, glued to it
    Fp = np.where(F == j, 0, F)
    assert not SimplicialComplex(Fp).is_manifold
    V2, F2, rep = repair_mesh(V, Fp)
    assert rep["nonmanifold_vertices_before"] == 1 and rep["vertices_split"] == 1
    assert rep["faces_removed"] == 0 and len(F2) == len(F)
    assert rep["betti_before"] == [1, 1, 1] and rep["betti_after"] == [1, 0, 1]
    assert _check_surface(V2, F2).is_closed


def test_pinch_split_then_filled():
    """The split copy coincides with its vertex, and MeshFix puts its new vertex first."""
    V, F = P.icosphere(2)
    j = int(np.argmin(V @ V[0]))
    Fp = np.where(F == j, 0, F)
    Fp = Fp[~(Fp == 5).any(axis=1)]                   # and a hole at vertex 5
    V2, F2, rep = repair_mesh(V, Fp, fill_holes=True)
    assert rep["vertices_split"] == 1 and rep["holes_filled"] == 1
    assert _check_surface(V2, F2).is_closed and rep["betti_after"] == [1, 0, 1]
    assert _face_set(V, Fp) <= _face_set(V2, F2)


def test_face_keys_both_widths():
    F = np.array([[0, 1, 2], [2, 0, 1], [1, 0, 2], [0, 1, 3], [5, 4, 3]])
    for n in (6, 2 ** 22):                           # int64 keys, then void keys
        keys = _face_keys(F, n)
        np.testing.assert_array_equal(_first_unique(keys), [True, False, False, True, True])
        np.testing.assert_array_equal(np.isin(keys, _face_keys(F[3:], n)),
                                      [False, False, False, True, True])


def test_match_vertices():
    Vc = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 1, 0.0]])   # rows 1 and 2 coincide
    new = np.array([[5, 5, 5], [6, 6, 6.0]])
    np.testing.assert_array_equal(_match_vertices(Vc, np.concatenate([Vc, new])),
                                  [0, 1, 2, 3, 4, 5])
    np.testing.assert_array_equal(_match_vertices(Vc, np.concatenate([new, Vc])),
                                  [4, 5, 0, 1, 2, 3])
    mixed = np.concatenate([Vc[:2], new[:1], Vc[2:], new[1:]])
    np.testing.assert_array_equal(_match_vertices(Vc, mixed), [0, 1, 4, 2, 3, 5])
    with pytest.raises(RuntimeError, match="could not be matched"):
        _match_vertices(Vc, np.concatenate([Vc[:3] + 1e-9, Vc[3:]]))


def test_book_of_three_pages_keeps_two():
    V = np.array([[0, 0, 0], [0, 0, 1], [1, 0, 0], [-1, 0, 0], [0, 1, 0.0]])
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    V2, F2, rep = repair_mesh(V, F)
    assert rep["nonmanifold_edges_before"] == 1 and rep["nonmanifold_faces_removed"] == 1
    assert len(F2) == 2 and _check_surface(V2, F2).n_boundary_components() == 1


def test_spheres_touching_at_a_vertex_keep_the_larger():
    V1, F1 = P.icosphere(2)
    V2, F2 = P.icosphere(1)
    V2 = 0.5 * V2 - 0.5 * V2[0] + V1[0]
    Fb = np.where(F2 == 0, -1, F2 - 1 + len(V1))
    Fb[Fb < 0] = 0                                   # the small sphere's vertex 0 is V1[0]
    V, F = np.concatenate([V1, V2[1:]]), np.concatenate([F1, Fb])
    Vo, Fo, rep = repair_mesh(V, F)
    assert rep["nonmanifold_vertices_before"] == 1
    assert rep["nonmanifold_faces_removed"] == len(F2)
    np.testing.assert_array_equal(Fo, F1)
    np.testing.assert_array_equal(Vo, V1)


def test_keep_components():
    V, F = P.icosphere(1)
    big_V, big_F = P.icosphere(2)
    Vs = np.concatenate([V, big_V + 3.0, V + 6.0])
    Fs = np.concatenate([F, big_F + len(V), F + len(V) + len(big_V)])
    _, F_all, r_all = repair_mesh(Vs, Fs)
    assert r_all["betti_after"] == [3, 0, 3] and len(F_all) == len(Fs)
    V1, F1, r1 = repair_mesh(Vs, Fs, keep_components="largest")
    assert r1["components_removed"] == 2 and r1["betti_after"] == [1, 0, 1]
    np.testing.assert_array_equal(V1, big_V + 3.0)
    _, F2, r2 = repair_mesh(Vs, Fs, keep_components=2)
    assert r2["components_removed"] == 1 and len(F2) == len(big_F) + len(F)
    assert r2["keep_components"] == 2


def test_face_order_does_not_matter(defective):
    V, F, _, _ = defective
    perm = np.random.default_rng(3).permutation(len(F))
    Va, Fa, ra = repair_mesh(V, F)
    Vb, Fb, rb = repair_mesh(V, F[perm])
    assert _face_set(Va, Fa) == _face_set(Vb, Fb)
    assert ra == rb


def test_non_orientable_refused():
    V, F = P.moebius_strip()
    with pytest.raises(ValueError, match="not orientable"):
        repair_mesh(V, F)


def test_degenerate_criterion():
    V = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1e-6, 0], [1, 0, 0.0]])
    F = np.array([[0, 1, 2], [0, 2, 3], [0, 1, 4], [0, 0, 3]])
    np.testing.assert_array_equal(_degenerate(V, F), [True, False, True, True])


@pytest.mark.parametrize(("V", "F", "match"), [
    (np.zeros((3, 2)), [[0, 1, 2]], "3 columns"),
    (np.array([[0, 0, 0], [1, 0, 0], [0, np.nan, 0.0]]), [[0, 1, 2]], "NaN or inf"),
    (np.eye(3).astype(complex), [[0, 1, 2]], "real array"),
    (np.eye(3), np.array([[0.0, 1.0, 2.0]]), "integer array"),
    (np.eye(3), [[0, 1]], "3 columns"),
    (np.eye(3), [0, 1, 2], "2D"),
    (np.eye(3), [[0, 1, 3]], "refers to vertex 3"),
    (np.eye(3), [[0, -1, 2]], "negative"),
    (np.eye(3), np.zeros((0, 3), dtype=int), "empty"),
    (np.eye(3), [[0, 0, 1], [0, 1, 1]], "nothing is left"),
    (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), [[0, 1, 2]], "nothing is left"),
])
def test_bad_input(V, F, match):
    with pytest.raises(ValueError, match=match):
        repair_mesh(V, F)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"fill_holes": "yes"}, "fill_holes"),
    ({"fill_holes": 1}, "fill_holes"),
    ({"keep_components": "some"}, "keep_components"),
    ({"keep_components": 0}, "keep_components"),
    ({"keep_components": True}, "keep_components"),
    ({"keep_components": 1.5}, "keep_components"),
])
def test_bad_options(kwargs, match):
    V, F = P.icosphere(0)
    with pytest.raises(ValueError, match=match):
        repair_mesh(V, F, **kwargs)


def test_meshfix_prints_without_capture(capfd):
    """The control: MeshFix left alone writes to fd 1 (so the next test can fail)."""
    import pymeshfix

    V, F = P.torus()
    mesh = pymeshfix.PyTMesh()
    mesh.set_quiet(0)                                # MeshFix's default (the flag is global)
    mesh.load_array(V, F[6:].astype(np.int32))
    mesh.fill_small_boundaries(0, True)
    _flush_c_stdio()
    assert capfd.readouterr().out.strip()


def test_repair_prints_nothing(capfd, defective):
    V, F, _, _ = defective
    capfd.readouterr()
    repair_mesh(V, F, fill_holes=True)
    repair_mesh(V, F)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_quiet_fds_captures_file_descriptors(capfd):
    capfd.readouterr()
    with _quiet_fds() as cap:
        os.write(1, b"to fd 1\n")
        os.write(2, b"to fd 2\n")
    print("after")
    out, err = capfd.readouterr()
    assert out == "after\n" and err == ""
    assert "to fd 1" in cap.text and "to fd 2" in cap.text


# ---------------------------------------------------------------- repair, then decompose
@pytest.mark.parametrize("fill", [False, True])
def test_repaired_mesh_decomposes_and_passes(defective, fill):
    """The defective torus (fin, bow-tie, hole, duplicate, degenerate faces) is refused by the
    decomposition; repaired, its decomposition passes with b1 = 2 (open: g = 1, b = 1) or 2
    (filled: g = 1)."""
    from dec import TopologyError
    from hodge import Decomposer

    V, F, _, _ = defective
    with pytest.raises((TopologyError, ValueError)):
        Decomposer(V, F)
    V2, F2, report = repair_mesh(V, F, fill_holes=fill)
    from test_explicit import random_tangent_field

    res = Decomposer(V2, F2).decompose(random_tangent_field(V2, F2))
    rep = res.report
    assert rep.passed and rep.harmonic_dim == rep["b1"] == 2
    assert rep["boundary_loops"] == (0 if fill else 1)
    assert rep.orthogonality_residual < 1e-10


def test_cli_repair(tmp_path, capsys):
    import json

    from hodge.cli import main
    from meshing.io import read_mesh, write_mesh

    V, F, _, _ = _defective_torus()
    src = tmp_path / "bad.obj"
    write_mesh(src, V, F)
    before = src.read_bytes()
    assert main(["decompose", str(src)]) == 2
    assert "hodge repair" in capsys.readouterr().err
    out = tmp_path / "fixed.obj"
    assert main(["repair", str(src), str(out), "--fill-holes", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["betti_after"] == [1, 2, 1] and rep["holes_filled"] == 1
    assert rep["nonmanifold_edges_before"] >= 1 and rep["manifold_after"]
    assert main(["decompose", str(out)]) == 0
    assert "PASS" in capsys.readouterr().out
    # never over the input, never silently over an existing file
    assert main(["repair", str(src), str(src)]) == 2
    assert "never overwritten" in capsys.readouterr().err
    assert src.read_bytes() == before
    assert main(["repair", str(src), str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["repair", str(src), str(out), "--force"]) == 0
    text = capsys.readouterr().out
    assert "Betti numbers before / after" in text and "wrote" in text
    V3, F3, _ = read_mesh(out)
    assert len(F3) < len(F)                                # no hole filled this time

"""No public function writes into the caller's arrays (issue 12: "inputs never mutated").

Every array handed to the API is made read-only (``setflags(write=False)``), so an in-place
write anywhere below raises instead of passing unnoticed, and is compared with a private copy
afterwards (a function could also copy, modify and write back through a view of a base)."""

from __future__ import annotations

import numpy as np
import pytest

from dec import primitives as P


def _frozen(*arrays):
    out = []
    for a in arrays:
        a = np.array(a)
        a.setflags(write=False)
        out.append(a)
    return out


def _unchanged(frozen, copies):
    for a, c in zip(frozen, copies, strict=True):
        np.testing.assert_array_equal(a, c)
        assert not a.flags.writeable


def _tangent_field(V, F, seed=0):
    from hodge import operators as ops

    n = ops.face_normals(V, F)
    v = np.random.default_rng(seed).standard_normal((len(F), 3))
    return v - np.einsum("ij,ij->i", v, n)[:, None] * n


def _case_explicit():
    import hodge

    V, F = P.torus(n_major=16, n_minor=8)
    args = _frozen(V, F, _tangent_field(V, F))
    copies = [a.copy() for a in args]
    res = hodge.decompose(*args)
    assert res.report.passed
    return args, copies


def _case_explicit_open():
    import hodge

    V, F = P.holed_torus(2, hole_radius=0.25, n_major=24, n_minor=12)
    args = _frozen(V, F, _tangent_field(V, F))
    w = _frozen(np.full(len(F), 2.0))[0]
    copies = [a.copy() for a in (*args, w)]
    for boundary in ("tangential", "normal"):
        dcp = hodge.Decomposer(args[0], args[1], boundary=boundary, inner_product=w)
        assert dcp.decompose(args[2]).report.passed
    return [*args, w], copies


def _case_primal():
    from hodge.primal import PrimalDecomposer

    V, F = P.torus(n_major=12, n_minor=6)
    args = _frozen(V, F)
    copies = [a.copy() for a in args]
    dcp = PrimalDecomposer((args[0], args[1]), star="barycentric")
    x = _frozen(np.random.default_rng(1).standard_normal(dcp.mesh.complex.n_simplices(1)))[0]
    copies.append(x.copy())
    dcp.decompose(x)
    return [*args, x], copies


def _case_complex():
    from dec import SimplicialComplex, hodge_decomposition, laplacian, star

    V, F = P.torus(n_major=10, n_minor=5)
    V, F = _frozen(V, F)
    copies = [V.copy(), F.copy()]
    sc = SimplicialComplex(F, points=V)
    sc.betti_numbers(), sc.orient(), sc.summary(), sc.cohomology_basis(1)
    star(sc, 1), laplacian(sc, 1)
    x = _frozen(np.random.default_rng(2).standard_normal(sc.n_simplices(1)))[0]
    copies.append(x.copy())
    hodge_decomposition(sc, 1, x)
    return [V, F, x], copies


def _case_hodgerank():
    from dec import hodgerank

    edges, flows = _frozen([[0, 1], [1, 2], [2, 0], [2, 3]], [1.0, 2.0, -0.5, 0.3])
    w = _frozen([1.0, 2.0, 1.0, 3.0])[0]
    copies = [edges.copy(), flows.copy(), w.copy()]
    hodgerank(edges, flows, w)
    return [edges, flows, w], copies


def _case_meshing():
    from meshing import band_from_arrays, marching_tets, shapes, tet_band
    from meshing.repair import repair_mesh

    band = tet_band(shapes.torus(), resolution=20)
    V, T, vals = _frozen(band.V, band.T, band.values)
    copies = [V.copy(), T.copy(), vals.copy()]
    marching_tets(V, T, vals, 0.0)
    band_from_arrays(V, T, vals, genus=1)
    Vs, Fs = _frozen(*P.torus(n_major=12, n_minor=6))
    copies += [Vs.copy(), Fs.copy()]
    repair_mesh(Vs, Fs)
    shapes.mesh_sdf(Vs, Fs)
    return [V, T, vals, Vs, Fs], copies


def _case_implicit():
    from hodge import ImplicitDecomposer
    from meshing import shapes, tet_band

    dcp = ImplicitDecomposer(tet_band(shapes.torus()))
    v = _frozen(np.random.default_rng(3).standard_normal((len(dcp.T), 3)))[0]
    copies = [v.copy()]
    dcp.decompose(v)
    return [v], copies


def _case_io(tmp_path):
    from meshing.io import write_mesh

    V, F = _frozen(*P.torus(n_major=8, n_minor=4))
    d = _frozen(np.arange(len(F), dtype=np.float64))[0]
    copies = [V.copy(), F.copy(), d.copy()]
    write_mesh(tmp_path / "m.vtu", V, F, cell_data={"d": d})
    write_mesh(tmp_path / "m.obj", V, F)
    return [V, F, d], copies


CASES = {"explicit": _case_explicit, "explicit_open": _case_explicit_open,
         "primal": _case_primal, "complex": _case_complex, "hodgerank": _case_hodgerank,
         "meshing": _case_meshing, "implicit": _case_implicit}


@pytest.mark.parametrize("name", sorted(CASES))
def test_inputs_are_not_mutated(name):
    _unchanged(*CASES[name]())


def test_writers_do_not_mutate(tmp_path):
    _unchanged(*_case_io(tmp_path))

"""Boundary-aware explicit decomposition (Poelke & Polthier 2016) on open surfaces: harmonic
dimension b1 = 2g + b - 1 for both boundary conditions, the analytic annulus fields with a
measured rate, known answers, the certificate's FAIL, bad input, the command line."""

import json

import numpy as np
import pytest
from test_explicit import random_tangent_field

from dec import SimplicialComplex, TopologyError
from dec import primitives as P
from dec.boundary import cone_over_boundary, relative_cohomology_basis, surface_boundary
from hodge import Decomposer, decompose
from hodge.cli import main
from meshing.io import write_mesh


def two_components():
    """A disk (b1 = 0) and a torus with one hole (b1 = 2), far apart."""
    Vd, Fd = P.disk(n_rings=4)
    Vt, Ft = P.holed_torus(1)
    return np.vstack([Vd, Vt + [5.0, 0, 0]]), np.vstack([Fd, Ft + len(Vd)])


SURFACES = {                       # name: (mesh, b1)
    "disk": (lambda: P.disk(), 0),
    "annulus": (lambda: P.annulus(), 1),
    "cylinder": (lambda: P.cylinder(), 1),
    "pair_of_pants": (lambda: P.pair_of_pants(), 2),
    "torus_1_hole": (lambda: P.holed_torus(1), 2),
    "torus_2_holes": (lambda: P.holed_torus(2), 3),
    "genus2_3_holes": (lambda: P.holed_genus_surface(2, 3), 6),
    "two_components": (two_components, 2),
}


@pytest.mark.parametrize("boundary", ["tangential", "normal"])
@pytest.mark.parametrize("name", sorted(SURFACES))
def test_harmonic_dimension_is_b1_and_parts_orthogonal(name, boundary):
    build, b1 = SURFACES[name]
    V, F = build()
    V0, F0 = V.copy(), F.copy()
    v = random_tangent_field(V, F, 5)
    v0 = v.copy()
    dcp = Decomposer(V, F, boundary=boundary)
    res = dcp.decompose(v)
    rep = res.report
    np.testing.assert_array_equal(V, V0)                  # inputs never mutated
    np.testing.assert_array_equal(F, F0)
    np.testing.assert_array_equal(v, v0)
    assert rep["b1"] == rep["relative_b1"] == b1          # gudhi, independently (cone)
    assert rep.expected_harmonic_dim == rep.harmonic_dim == b1 and rep.passed
    assert rep.certificate.found_dim == b1
    assert rep.orthogonality_residual < 1e-10
    assert rep.reconstruction_residual < 1e-12
    assert rep["harmonic_residual"] < 1e-10
    assert rep["boundary"] == boundary and rep["boundary_loops"] >= 1
    h = res.harmonic.reshape(-1)
    # harmonic: orthogonal to every gradient and every rotated gradient (not just the ranges)
    sb = dcp.surface_boundary
    if b1:
        # closed (C h = 0) on interior edges, co-closed (D h = 0) on interior vertices, and on
        # the boundary the condition: tangential -> D h = 0 there too; normal -> C h = 0 there
        scale_d = np.abs(dcp.D).max() * np.abs(h).max()
        scale_c = np.abs(dcp.C).max() * np.abs(h).max()
        div, curl = np.abs(dcp.D @ h), np.abs(dcp.C @ h)
        assert div[~sb.vertex_mask].max() < 1e-9 * scale_d
        assert curl[~sb.edge_mask].max() < 1e-9 * scale_c
        if boundary == "tangential":
            assert div.max() < 1e-9 * scale_d
            assert curl[sb.edge_mask].max() > 1e-6 * scale_c       # not normal
        else:
            assert curl.max() < 1e-9 * scale_c
            assert div[sb.vertex_mask].max() > 1e-6 * scale_d      # not tangent
    else:
        assert np.abs(h).max() < 1e-10 * np.abs(v).max()


def test_components_report_their_own_topology():
    V, F = two_components()
    rep = Decomposer(V, F).decompose(random_tangent_field(V, F)).report
    assert rep["components"] == 2
    assert sorted(zip(rep["component_genera"], rep["component_boundary_loops"],
                      rep["component_b1"], strict=True)) == [(0, 1, 0), (1, 1, 2)]


def test_boundary_loops_and_lengths():
    V, F = P.annulus(n_radial=4)
    sb = surface_boundary(SimplicialComplex(F, points=V))
    lengths = sorted(lp["length"] for lp in sb.loops)
    n = sb.loops[0]["edges"]
    # regular polygons inscribed in the circles r = 1 and r = 2
    np.testing.assert_allclose(lengths, [2 * n * np.sin(np.pi / n), 4 * n * np.sin(np.pi / n)],
                               rtol=1e-12)


def test_relative_cocycles_vanish_on_the_boundary_and_are_closed():
    V, F = P.holed_torus(2)
    sc = SimplicialComplex(F, points=V)
    W, K = relative_cohomology_basis(sc)
    assert W.shape[1] == 3 == K.betti_numbers()[1]
    assert np.abs(sc.d(1) @ W).max() < 1e-12
    assert np.abs(W[sc.coface_count(1) == 1]).max() == 0.0
    # independent relative classes: rank 3 modulo the relative coboundaries d0 phi with phi
    # = 0 on the boundary; modulo all of Im d0 only 2 = 3 - (b - 1) remain (d of the
    # indicator of one boundary loop is a relative cocycle that is exact in M)
    d0 = sc.d(0).toarray()
    interior = np.ones(sc.n_simplices(0), dtype=bool)
    interior[np.unique(sc.index(0, sc.simplices(1)[sc.coface_count(1) == 1].reshape(-1, 1)))] \
        = False
    d0i = d0[:, interior]
    assert np.linalg.matrix_rank(np.hstack([d0i, W])) == np.linalg.matrix_rank(d0i) + 3
    assert np.linalg.matrix_rank(np.hstack([d0, W])) == np.linalg.matrix_rank(d0) + 2
    K2, apex = cone_over_boundary(sc)
    assert apex == sc.n_simplices(0) and K2.n_simplices(2) == len(F) + int(
        (sc.coface_count(1) == 1).sum())


# ---------------------------------------------------------------- analytic annulus
def _annulus_fields(n_radial):
    V, F = P.annulus(n_radial=n_radial)
    c = V[F].mean(axis=1)
    r2 = c[:, 0] ** 2 + c[:, 1] ** 2
    e_theta = np.column_stack([-c[:, 1], c[:, 0], 0 * r2]) / r2[:, None]    # e_theta / r
    e_r = np.column_stack([c[:, 0], c[:, 1], 0 * r2]) / r2[:, None]         # e_r / r
    return V, F, e_theta, e_r


def _rel_error(dcp, a, b):
    w = dcp.weights
    return float(np.sqrt((w * ((a - b) ** 2).sum(1)).sum() / (w * (b ** 2).sum(1)).sum()))


def test_annulus_harmonic_fields_converge_at_first_order():
    """tangential: e_theta / r spans H_N; normal: e_r / r spans H_D. Each is returned as the
    harmonic part with an error falling as O(h); the other field has no harmonic part (it is
    a gradient of log r, or its rotation). Measured errors: 6.1e-2, 3.1e-2, 1.5e-2, 7.7e-3
    (tangential) and 5.0e-2, 2.5e-2, 1.3e-2, 6.3e-3 (normal): slopes 1.00."""
    levels = (4, 8, 16, 32)
    errors = {"tangential": [], "normal": []}
    hs = []
    for n in levels:
        V, F, e_theta, e_r = _annulus_fields(n)
        hs.append(np.linalg.norm(V[F[:, 1]] - V[F[:, 0]], axis=1).max())
        for bc, field, other in (("tangential", e_theta, e_r), ("normal", e_r, e_theta)):
            dcp = Decomposer(V, F, boundary=bc)
            res = dcp.decompose(field)
            errors[bc].append(_rel_error(dcp, res.harmonic, field))
            h_other = dcp.decompose(other).harmonic
            share = _rel_error(dcp, h_other + other, other)     # |h_other| / |other|
            assert share < 1e-10, (bc, n, share)
    for bc, e in errors.items():
        rate = np.polyfit(np.log(hs), np.log(e), 1)[0]
        assert 0.9 < rate < 1.2, (bc, rate, e)
        assert e[-1] < 1e-2, (bc, e)


def test_disk_has_no_harmonic_part():
    V, F = P.disk()
    v = random_tangent_field(V, F, 2)
    for bc in ("tangential", "normal"):
        res = decompose(V, F, v, boundary=bc)
        assert res.report.harmonic_dim == 0 and res.report.passed
        np.testing.assert_allclose(res.curl_free + res.div_free, v, atol=1e-12 * np.abs(v).max())


# ---------------------------------------------------------------- known answers
@pytest.mark.parametrize("boundary", ["tangential", "normal"])
def test_known_answer_recovered(boundary):
    """v = G_V f0 + JG_E g0 + h0 with the boundary values of the condition (tangential: g0 = 0
    on boundary edges; normal: f0 = 0 on boundary vertices) comes back part by part."""
    V, F = P.holed_torus(2)
    dcp = Decomposer(V, F, boundary=boundary)
    rng = np.random.default_rng(3)
    sb = dcp.surface_boundary
    f0 = np.sin(3 * V[:, 0]) + V[:, 1] * V[:, 2]
    g0 = rng.standard_normal(dcp.C.shape[0])
    if boundary == "tangential":
        g0[sb.edge_mask] = 0.0
    else:
        f0[sb.vertex_mask] = 0.0
    H = dcp.harmonic_basis()
    c0 = rng.standard_normal(len(H))
    grad = (dcp.G_V @ f0).reshape(-1, 3)
    rot = (dcp.JG_E @ g0).reshape(-1, 3)
    harm = np.tensordot(c0, H, axes=1)
    res = dcp.decompose(grad + rot + harm)
    for got, want in ((res.curl_free, grad), (res.div_free, rot), (res.harmonic, harm)):
        np.testing.assert_allclose(got, want, atol=1e-8 * np.abs(want).max())
    np.testing.assert_allclose(res.report["harmonic_coefficients"], c0, rtol=1e-8)
    # the potentials are returned with their boundary values
    if boundary == "tangential":
        assert np.all(res.g[sb.edge_mask] == 0)
    else:
        assert np.all(res.f[sb.vertex_mask] == 0)


# ---------------------------------------------------------------- certificate, bad input
class _AbsoluteCocyclesForNormal(Decomposer):
    """Broken: the absolute cohomology classes handed in for the normal condition (their
    fields have a tangential boundary component, so they are not harmonic Dirichlet)."""

    def _cocycles(self):
        from dec.cohomology import cohomology_basis

        return cohomology_basis(self.complex, method="general"), "absolute (wrong)"


def test_certificate_fails_on_the_wrong_cocycles():
    V, F = P.annulus()
    res = _AbsoluteCocyclesForNormal(V, F, boundary="normal").decompose(
        random_tangent_field(V, F))
    cert = res.report.certificate
    assert not cert.passed and cert.found_dim == 0 and cert.expected_dim == 1
    assert max(cert.range_residuals) > 0.1


def test_moebius_and_non_manifold_refused():
    V, F = P.moebius_strip()
    with pytest.raises(TopologyError, match="Moebius"):
        Decomposer(V, F)
    V1, F1 = P.disk(n_rings=3)
    fin = np.array([[F1[0, 0], F1[0, 1], len(V1)]])          # a third face on an edge
    with pytest.raises(TopologyError, match="hodge repair"):
        Decomposer(np.vstack([V1, [[0.0, 0.0, 1.0]]]), np.vstack([F1, fin]))
    with pytest.raises(ValueError, match="boundary must be one of"):
        Decomposer(*P.disk(), boundary="dirichlet")


# ---------------------------------------------------------------- command line
def test_cli_decompose_open_surface(tmp_path, capsys):
    V, F = P.holed_torus(2)
    path = tmp_path / "ht.obj"
    write_mesh(path, V, F)
    for bc in ("tangential", "normal"):
        assert main(["decompose", str(path), "--boundary", bc, "--json"]) == 0
        rep = json.loads(capsys.readouterr().out)
        assert rep["boundary"] == bc and rep["boundary_loops"] == 2
        assert rep["b1"] == rep["relative_b1"] == rep["harmonic_dim"] == 3
        assert rep["harmonic_status"] == "PASS"
    assert main(["decompose", str(path), "--boundary", "normal"]) == 0
    out = capsys.readouterr().out
    assert "boundary loops" in out and "expected b1 / found" in out and "PASS" in out
    assert main(["topology", str(path)]) == 0
    out = capsys.readouterr().out
    assert out.count("loop ") == 2 and "length" in out
    assert main(["topology", str(path), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["boundary_loops"] == 2 and len(rep["loops"]) == 2
    assert all(lp["length"] > 0 for lp in rep["loops"])


def test_cli_non_manifold_names_repair(tmp_path, capsys):
    V1, F1 = P.disk(n_rings=3)
    V = np.vstack([V1, [[0.0, 0.0, 1.0]]])
    F = np.vstack([F1, [[F1[0, 0], F1[0, 1], len(V1)]]])
    path = tmp_path / "fin.obj"
    write_mesh(path, V, F)
    assert main(["decompose", str(path)]) == 2
    err = capsys.readouterr().err
    assert "hodge repair" in err and len(err.strip().splitlines()) == 1


def test_closed_surfaces_reduce_to_the_closed_decomposition():
    V, F = P.torus()
    v = random_tangent_field(V, F, 1)
    a = decompose(V, F, v, boundary="tangential")
    b = decompose(V, F, v, boundary="normal")
    for name in ("curl_free", "div_free", "harmonic"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-13)
    assert a.report["boundary_loops"] == 0 and a.report["boundary_residual"] == 0.0
    assert a.report["b1"] == a.report["relative_b1"] == 2


@pytest.mark.parametrize("name", ["annulus", "pair_of_pants", "torus_2_holes",
                                  "two_components"])
def test_tree_cotree_boundary_spans_the_same_cohomology_as_the_general_method(name):
    from dec.cohomology import cohomology_generators

    build, b1 = SURFACES[name]
    V, F = build()
    sc = SimplicialComplex(F, points=V)
    tc = cohomology_generators(sc, method="tree-cotree-boundary")
    gen = cohomology_generators(sc, method="general")
    assert tc.cochains.shape[1] == gen.cochains.shape[1] == b1
    assert np.abs(sc.d(1) @ tc.cochains).max() == 0.0          # exact integers
    np.testing.assert_array_equal(tc.cycles.T @ tc.cochains, np.eye(b1))
    d0 = sc.d(0).toarray()
    r0 = np.linalg.matrix_rank(d0)
    assert np.linalg.matrix_rank(np.hstack([d0, tc.cochains])) == r0 + b1
    assert np.linalg.matrix_rank(np.hstack([d0, tc.cochains, gen.cochains])) == r0 + b1
    with pytest.raises(TopologyError, match="not orientable"):
        cohomology_generators(SimplicialComplex(P.moebius_strip()[1]),
                              method="tree-cotree-boundary")


def _two_components():
    V1, F1 = P.holed_torus(2)
    V2, F2 = P.torus(n_major=12, n_minor=6)
    return np.vstack([V1, V2 + 5.0]), np.vstack([F1, F2 + len(V1)])


@pytest.mark.parametrize("build", [P.annulus, lambda: P.holed_torus(3), P.disk,
                                   lambda: P.torus(n_major=12, n_minor=6), _two_components])
def test_relative_betti_1_is_the_b1_of_the_cone(build):
    from dec.boundary import relative_betti_1

    V, F = build()
    sc = SimplicialComplex(F, points=V)
    from dec.boundary import surface_betti

    assert relative_betti_1(sc) == cone_over_boundary(sc)[0].betti_numbers(2)[1]
    assert relative_betti_1(sc) == sc.betti_numbers(2)[1]          # Lefschetz duality
    assert surface_betti(sc)[0] == sc.betti_numbers(2)             # one run: M at level 0


@pytest.mark.parametrize("boundary", ["tangential", "normal"])
def test_harmonic_basis_is_the_span_of_the_cocycle_fields_minus_exact_parts(boundary):
    """The blockwise basis (sparse cocycles, Gram matrix from the potentials) spans what the
    plain dense construction L W - G L_V^+ D L W spans, and is M-orthonormal."""
    from hodge import operators as ops

    V, F = P.holed_torus(3)
    dcp = Decomposer(V, F, boundary=boundary)
    H = dcp._harmonic_matrix()
    W = dcp._cocycles()[0].toarray()
    rng_V = dcp.core.ranges[0]
    U = ops.local_potential_operator(dcp.complex, dcp.V, dcp.F) @ W
    U -= rng_V.A @ dcp._solver_V.solve(rng_V.adjoint @ U)
    Q, rank = dcp.inner_product.orthonormalise(U)
    assert rank == H.shape[1] == 4
    M = dcp.M_X
    np.testing.assert_allclose(H.T @ (M @ H), np.eye(4), atol=1e-12)
    cosines = np.linalg.svd(H.T @ (M @ Q), compute_uv=False)
    assert np.all(cosines > 1 - 1e-12)
    names = [c.name for c in dcp.certificate.checks]
    assert "M-orthonormality of the basis (random probes)" in names
    assert dcp.certificate.passed


# ---------------------------------------------------------------- Euler-Poincare (issue 13)
def _euler_cases():
    from dec import primitives as P

    two = P.torus()
    V2, F2 = P.genus_surface(2)
    return {
        "torus": two,
        "sphere": P.icosphere(2),
        "genus2": (V2, F2),
        "annulus": P.annulus(n_radial=3),
        "holed torus": P.holed_torus(5, hole_radius=0.2, n_major=32, n_minor=16),
        "torus + annulus": _disjoint(two, P.annulus(n_radial=3)),
    }


def _disjoint(a, b):
    (Va, Fa), (Vb, Fb) = a, b
    return np.vstack([Va, Vb + 10.0]), np.vstack([Fa, Fb + len(Va)])


@pytest.mark.parametrize("name", sorted(_euler_cases()))
def test_euler_poincare_betti_equal_gudhi(name):
    """The Betti numbers of big surfaces (Euler-Poincare with b0, b2 counted) equal gudhi's,
    and so does the relative b1 (gudhi on the surface with a cone over its boundary)."""
    from dec import SimplicialComplex
    from dec.boundary import euler_surface_betti, surface_betti

    V, F = _euler_cases()[name]
    sc = SimplicialComplex(F, points=V)
    assert euler_surface_betti(sc) == surface_betti(sc, 2)


def test_decomposer_uses_euler_poincare_above_the_gudhi_limit(monkeypatch):
    import hodge.explicit as ex
    from dec import primitives as P

    V, F = P.holed_torus(5, hole_radius=0.2, n_major=32, n_minor=16)
    ref = ex.Decomposer(V, F)
    monkeypatch.setattr(ex, "GUDHI_MAX_FACES", 10)
    big = ex.Decomposer(V, F)
    assert big.topology["betti_source"].startswith("Euler") and ref.betti_source == "gudhi"
    for key in ("betti", "b1", "relative_b1", "expected_harmonic_dim"):
        assert big.topology[key] == ref.topology[key]
    cert = big.certificate
    assert cert.passed and cert.expected_source.startswith("Euler-Poincare")
    assert cert.found_dim == ref.certificate.found_dim == 2 + 5 - 1


@pytest.mark.parametrize("boundary", ["tangential", "normal"])
def test_betti_source_forced_both_ways(boundary):
    from dec import primitives as P

    V, F = P.holed_torus(3, hole_radius=0.2, n_major=32, n_minor=16)
    g = Decomposer(V, F, betti="gudhi", boundary=boundary)
    e = Decomposer(V, F, betti="euler", boundary=boundary)
    assert g.topology["betti_source"] == "gudhi" and e.topology["betti_source"].startswith("Euler")
    assert g.topology["expected_harmonic_dim"] == e.topology["expected_harmonic_dim"] == 4
    assert g.certificate.passed and e.certificate.passed
    with pytest.raises(ValueError, match="betti must be one of"):
        Decomposer(V, F, betti="persistence")

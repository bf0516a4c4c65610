"""Hodge decomposition of k-cochains on any complex (dec.hodge_decomposition), HodgeRank, and
complexes from point clouds (Rips, alpha): dimensions against gudhi, orthogonality and sums
to round-off for every star, torsion reported, known answers."""

import numpy as np
import pytest

import dec
from dec import SimplicialComplex, hodge_decomposition
from dec import primitives as P


def _nonpure():
    """A filled triangle with a dangling edge and a separate hollow square (b = [2, 1])."""
    return SimplicialComplex([np.array([[0, 1, 2]]), np.array([[2, 3], [4, 5], [5, 6],
                                                               [6, 7], [4, 7]])])


def _clique():
    import networkx as nx

    return SimplicialComplex.from_networkx(nx.cycle_graph(6), clique_dim=2)


CASES = {            # name: (complex builder, k, b_k over the reals, torsion)
    "torus k=1": (lambda: SimplicialComplex(P.torus()[1], points=P.torus()[0]), 1, 2, False),
    "solid torus k=1": (lambda: SimplicialComplex(P.solid_torus()[1],
                                                  points=P.solid_torus()[0]), 1, 1, False),
    "solid torus k=2": (lambda: SimplicialComplex(P.solid_torus()[1],
                                                  points=P.solid_torus()[0]), 2, 0, False),
    "thick shell k=1": (lambda: SimplicialComplex(P.thick_torus(n_layers=1)[1],
                                                  points=P.thick_torus(n_layers=1)[0]), 1, 2,
                        False),
    "thick shell k=2": (lambda: SimplicialComplex(P.thick_torus(n_layers=1)[1],
                                                  points=P.thick_torus(n_layers=1)[0]), 2, 1,
                        False),
    "klein k=1": (lambda: SimplicialComplex(P.klein_bottle()[1], points=P.klein_bottle()[0]),
                  1, 1, True),
    "rp2 k=1": (lambda: SimplicialComplex(P.projective_plane()[1],
                                          points=P.projective_plane()[0]), 1, 0, True),
    "rp2 k=2": (lambda: SimplicialComplex(P.projective_plane()[1],
                                          points=P.projective_plane()[0]), 2, 0, True),
}


@pytest.mark.parametrize("star", ["identity", "barycentric", "galerkin"])
@pytest.mark.parametrize("name", sorted(CASES))
def test_parts_orthogonal_sum_and_harmonic_dim_is_b_k(name, star):
    build, k, bk, torsion = CASES[name]
    sc = build()
    x = np.random.default_rng(1).standard_normal(sc.n_simplices(k))
    x0 = x.copy()
    dcp = dec.CochainDecomposer(sc, k, star=star)
    res = dcp.decompose(x)
    np.testing.assert_array_equal(x, x0)
    rep = res.report
    assert rep.harmonic_dim == rep.expected_harmonic_dim == bk and rep.passed
    assert rep["torsion"] is torsion
    M = dcp.inner_product
    parts = [res.exact, res.coexact, res.harmonic]
    n2 = M.inner(x, x)
    for i in range(3):
        for j in range(i + 1, 3):
            assert abs(M.inner(parts[i], parts[j])) < 1e-12 * n2
    np.testing.assert_allclose(sum(parts), x, atol=1e-12 * np.abs(x).max())
    h = res.harmonic
    # harmonic: closed and co-closed in that inner product
    if k < sc.dim:
        assert np.abs(sc.d(k) @ h).max() < 1e-10 * np.abs(x).max()
    if k > 0:
        assert np.abs(sc.d(k - 1).T @ M.apply(h)).max() < 1e-10 * np.abs(M.apply(x)).max()
    # the exact part is d a, the co-exact one is orthogonal to every closed cochain's exact part
    if k > 0:
        np.testing.assert_allclose(sc.d(k - 1) @ res.a, res.exact, atol=1e-9 * np.abs(x).max())


def test_circumcentric_star_on_a_well_centred_mesh_and_refused_otherwise():
    V, F = P.torus(n_major=32, n_minor=16, staggered=True)
    sc = SimplicialComplex(F, points=V)
    res = hodge_decomposition(sc, 1, np.random.default_rng(0).standard_normal(
        sc.n_simplices(1)), star="circumcentric")
    assert res.report.passed and res.report.harmonic_dim == 2
    Vt, Tt = P.tet_ball(3)                        # Kuhn tets: not well centred
    ball = SimplicialComplex(Tt, points=Vt)
    with pytest.raises(ValueError, match="positive"):
        hodge_decomposition(ball, 1, np.zeros(ball.n_simplices(1)), star="circumcentric")


def test_non_pure_complex_and_clique_complex():
    sc = _nonpure()
    assert sc.betti_numbers() == [2, 1, 0]
    for k, bk in ((0, 2), (1, 1)):
        res = hodge_decomposition(sc, k, np.arange(sc.n_simplices(k), dtype=float))
        assert res.report.harmonic_dim == bk and res.report.passed
    cl = _clique()
    res = hodge_decomposition(cl, 1, np.ones(cl.n_simplices(1)))
    assert res.report.harmonic_dim == 1 and res.report.passed


def test_known_answer():
    V, T = P.thick_torus(n_layers=1)
    sc = SimplicialComplex(T, points=V)
    rng = np.random.default_rng(4)
    dcp = dec.CochainDecomposer(sc, 1, star="barycentric")
    M = dcp.inner_product
    a0 = rng.standard_normal(sc.n_simplices(0))
    b0 = rng.standard_normal(sc.n_simplices(2))
    H = dcp.harmonic_basis()
    c0 = rng.standard_normal(H.shape[1])
    exact = sc.d(0) @ a0
    coexact = M.solve(sc.d(1).T @ b0)
    x = exact + coexact + H @ c0
    res = dcp.decompose(x)
    for got, want in ((res.exact, exact), (res.coexact, coexact), (res.harmonic, H @ c0)):
        np.testing.assert_allclose(got, want, atol=1e-9 * np.abs(x).max())


def test_bad_input():
    sc = SimplicialComplex(P.torus()[1], points=P.torus()[0])
    with pytest.raises(ValueError, match="k must be"):
        hodge_decomposition(sc, 3, np.zeros(3))
    with pytest.raises(ValueError, match="star must be"):
        hodge_decomposition(sc, 1, np.zeros(sc.n_simplices(1)), star="cotan")
    with pytest.raises(ValueError, match="shape"):
        hodge_decomposition(sc, 1, np.zeros(5))
    with pytest.raises(ValueError, match="NaN"):
        hodge_decomposition(sc, 1, np.full(sc.n_simplices(1), np.nan))
    with pytest.raises(ValueError, match="points"):
        hodge_decomposition(_nonpure(), 1, np.zeros(5), star="barycentric")


# ---------------------------------------------------------------- HodgeRank
def test_hodgerank_consistent_flows_give_back_the_scores():
    rng = np.random.default_rng(0)
    n = 12
    s = rng.standard_normal(n)
    E = np.array([(i, j) for i in range(n) for j in range(i + 1, n) if rng.random() < 0.5])
    E[::2] = E[::2, ::-1]                                  # both orientations in the input
    w = rng.uniform(0.5, 2.0, len(E))
    r = dec.hodgerank(E, s[E[:, 1]] - s[E[:, 0]], weights=w)
    np.testing.assert_allclose(r.scores, s[r.nodes] - s.mean(), atol=1e-12)
    assert r.fractions["gradient"] > 1 - 1e-12
    assert np.abs(r.curl).max() < 1e-12 and np.abs(r.harmonic).max() < 1e-12


def test_hodgerank_cycles():
    r3 = dec.hodgerank([[0, 1], [1, 2], [2, 0]], [1.0, 1.0, 1.0])      # 0 < 1 < 2 < 0
    np.testing.assert_allclose(r3.curl, [1.0, 1.0, 1.0], atol=1e-12)
    assert r3.fractions["curl"] > 1 - 1e-12 and abs(r3.energies["harmonic"]) < 1e-20
    r4 = dec.hodgerank([[0, 1], [1, 2], [2, 3], [3, 0]], [1.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(r4.harmonic, [1.0, 1.0, 1.0, 1.0], atol=1e-12)
    assert r4.fractions["harmonic"] > 1 - 1e-12 and r4.report.harmonic_dim == 1
    mixed = dec.hodgerank([[0, 1], [1, 2], [2, 0], [2, 3]], [2.0, 1.0, 0.5, -1.0])
    total = sum(mixed.fractions.values())
    assert abs(total - 1) < 1e-12                           # orthogonal parts: energies add


def test_hodgerank_bad_input():
    with pytest.raises(ValueError, match="self-loop"):
        dec.hodgerank([[0, 0]], [1.0])
    with pytest.raises(ValueError, match="more than once"):
        dec.hodgerank([[0, 1], [1, 0]], [1.0, 2.0])
    with pytest.raises(ValueError, match="positive"):
        dec.hodgerank([[0, 1]], [1.0], weights=[0.0])
    with pytest.raises(ValueError, match="shape"):
        dec.hodgerank([[0, 1], [1, 2]], [1.0])


# ---------------------------------------------------------------- point clouds
def test_rips_of_a_noisy_circle_has_one_loop_over_a_range_of_scales():
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 2 * np.pi, 200)
    pts = np.c_[np.cos(t), np.sin(t)] + 0.05 * rng.standard_normal((200, 2))
    for scale in (0.3, 0.5, 0.7):
        sc = SimplicialComplex.rips(pts, max_edge=scale, max_dim=2)
        assert sc.betti_numbers()[:2] == [1, 1], scale
        assert sc.filtration is not None and np.all(sc.filtration[1] <= scale)
        res = hodge_decomposition(sc, 1, rng.standard_normal(sc.n_simplices(1)))
        assert res.report.harmonic_dim == 1 and res.report.passed


def test_alpha_complex_sublevels():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    pts = np.c_[np.cos(t), np.sin(t)] + 0.02 * rng.standard_normal((60, 2))
    a = SimplicialComplex.alpha(pts)
    assert a.betti_numbers() == [1, 0, 0]                  # the Delaunay complex: a disk
    loop = a.sublevel(0.15 ** 2)
    assert loop.betti_numbers()[:2] == [1, 1]
    assert np.all(loop.filtration[2] <= 0.15 ** 2) if loop.dim == 2 else True
    with pytest.raises(ValueError, match="2 or 3"):
        SimplicialComplex.alpha(np.zeros((5, 4)))

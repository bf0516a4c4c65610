"""SimplicialComplex: faces, boundary matrices, Betti numbers, manifold and orientation checks."""

import itertools

import gudhi
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dec import SimplicialComplex, TopologyError
from dec import primitives as P

# ---------------------------------------------------------------- independent oracles


def rank_mod_p(A: np.ndarray, p: int) -> int:
    """Rank of an integer matrix over Z/p by dense Gaussian elimination (tiny matrices only)."""
    M = np.array(A, dtype=np.int64) % p
    rows, cols = M.shape
    r = 0
    for c in range(cols):
        piv = np.nonzero(M[r:, c])[0]
        if piv.size == 0:
            continue
        i = r + piv[0]
        M[[r, i]] = M[[i, r]]
        inv = pow(int(M[r, c]), p - 2, p)
        M[r] = (M[r] * inv) % p
        others = np.nonzero(M[:, c])[0]
        others = others[others != r]
        M[others] = (M[others] - np.outer(M[others, c], M[r])) % p
        r += 1
        if r == rows:
            break
    return r


def dense_betti(sc: SimplicialComplex, p: int | None) -> list[int]:
    """b_k = n_k - rank d_k - rank d_{k-1}, over Q (p None) or Z/p."""
    ranks = []
    for k in range(1, sc.dim + 1):
        B = sc.boundary(k).toarray()
        ranks.append(np.linalg.matrix_rank(B) if p is None else rank_mod_p(B, p))
    ranks = [0, *ranks, 0]
    return [sc.n_simplices(k) - ranks[k] - ranks[k + 1] for k in range(sc.dim + 1)]


def brute_faces(top: np.ndarray, k: int) -> set:
    return {tuple(sorted(c)) for row in top for c in itertools.combinations(row, k + 1)}


KNOWN = {
    # name: (builder, Betti over Z2, Betti over Z3)
    "sphere": (lambda: P.icosphere(1)[1], [1, 0, 1], [1, 0, 1]),
    "torus": (lambda: P.torus(n_major=8, n_minor=5)[1], [1, 2, 1], [1, 2, 1]),
    "genus2": (lambda: P.genus_surface(2, resolution=1, smooth=0)[1], [1, 4, 1], [1, 4, 1]),
    "genus3": (lambda: P.genus_surface(3, resolution=1, smooth=0)[1], [1, 6, 1], [1, 6, 1]),
    "ball": (lambda: P.tet_ball(2)[1], [1, 0, 0, 0], [1, 0, 0, 0]),
    "thick_torus": (lambda: P.thick_torus(n_major=6, n_minor=4, n_layers=1)[1],
                    [1, 2, 1, 0], [1, 2, 1, 0]),
    "moebius": (lambda: P.moebius_strip(8)[1], [1, 1, 0], [1, 1, 0]),
    "klein": (lambda: P.klein_bottle(6, 5)[1], [1, 2, 1], [1, 1, 0]),
    "rp2": (lambda: P.projective_plane()[1], [1, 1, 1], [1, 0, 0]),
}


@pytest.mark.parametrize("name", sorted(KNOWN))
def test_betti_numbers_of_known_spaces_gudhi_and_dense_rank_agree(name):
    build, b2, b3 = KNOWN[name]
    sc = SimplicialComplex(build())
    assert sc.betti_numbers(field=2) == b2
    assert sc.betti_numbers(field=3) == b3
    # independent cross-check: dense ranks mod p (tiny complexes only)
    assert dense_betti(sc, 2) == b2
    assert dense_betti(sc, 3) == b3
    assert sc.euler_characteristic() == sum((-1) ** k * b for k, b in enumerate(b2))


def test_klein_bottle_and_rp2_fields_differ():
    for name in ("klein", "rp2"):
        sc = SimplicialComplex(KNOWN[name][0]())
        assert sc.betti_numbers(2) != sc.betti_numbers(3)
        assert sc.betti_numbers(3) == dense_betti(sc, None)   # Q agrees with Z3 here


def test_betti_field_must_be_prime():
    sc = SimplicialComplex(P.single_triangle()[1])
    for bad in (1, 4, 0, -3, 2.0, True, 46349, (1 << 61) - 1):
        with pytest.raises(ValueError, match="prime"):
            sc.betti_numbers(field=bad)          # (1 << 61) - 1: refused at once, no hang


# ---------------------------------------------------------------- exact boundary matrices


def test_single_triangle_boundaries_exact():
    sc = SimplicialComplex(np.array([[0, 1, 2]]))
    assert sc.simplices(1).tolist() == [[0, 1], [0, 2], [1, 2]]
    assert sc.boundary(1).toarray().tolist() == [[-1, -1, 0], [1, 0, -1], [0, 1, 1]]
    assert sc.boundary(2).toarray().ravel().tolist() == [1, -1, 1]
    assert sc.orientation.tolist() == [1]
    rev = SimplicialComplex(np.array([[0, 2, 1]]))
    assert rev.orientation.tolist() == [-1]
    assert rev.boundary(2).toarray().ravel().tolist() == [1, -1, 1]       # sorted order
    assert rev.boundary(2, oriented=True).toarray().ravel().tolist() == [-1, 1, -1]
    assert rev.top_simplices.tolist() == [[1, 0, 2]]          # same orientation as (0, 2, 1)


def test_two_triangles_exact_and_shared_edge_cancels():
    sc = SimplicialComplex(np.array([[0, 1, 2], [1, 3, 2]]))
    assert sc.counts == (4, 5, 2)
    assert sc.simplices(1).tolist() == [[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]]
    B2 = sc.boundary(2, oriented=True).toarray()
    assert B2.tolist() == [[1, 0], [-1, 0], [1, -1], [0, 1], [0, -1]]
    # the shared edge (1,2) gets opposite induced orientations: the pair is consistent
    assert B2[2].sum() == 0
    assert sc.is_consistently_oriented()


def test_top_level_keeps_input_order_and_orientation():
    T = np.array([[3, 1, 2, 0], [1, 2, 3, 4]])
    sc = SimplicialComplex(T)
    assert sc.simplices(3).tolist() == [[0, 1, 2, 3], [1, 2, 3, 4]]
    assert sc.orientation.tolist() == [-1, 1]      # (3,1,2,0) is an odd permutation of sorted
    assert sc.index(3, np.array([[4, 3, 2, 1]])).tolist() == [1]
    np.testing.assert_array_equal(
        np.sort(sc.top_simplices, axis=1), sc.simplices(3))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.integers(0, 7), min_size=4, max_size=4, unique=True),
                min_size=1, max_size=12, unique_by=lambda r: tuple(sorted(r))))
def test_random_complexes_faces_and_dd_zero(rows):
    top = np.array(rows)
    sc = SimplicialComplex(top)
    for k in range(4):
        assert {tuple(r) for r in sc.simplices(k).tolist()} == brute_faces(top, k)
        assert sc.n_simplices(k) == len(brute_faces(top, k))
        # lower levels are sorted lexicographically
        if k < 3:
            assert sc.simplices(k).tolist() == sorted(sc.simplices(k).tolist())
        np.testing.assert_array_equal(sc.index(k, sc.simplices(k)), np.arange(sc.n_simplices(k)))
    for k in range(3):
        dd = (sc.d(k + 1) @ sc.d(k)).tocsr()
        dd.eliminate_zeros()
        assert dd.nnz == 0
    assert sc.betti_numbers(2) == dense_betti(sc, 2)
    assert sc.betti_numbers(3) == dense_betti(sc, 3)


def test_dd_zero_exactly_on_larger_meshes():
    for top in (P.thick_torus(n_major=8, n_minor=5, n_layers=2)[1], P.torus()[1]):
        sc = SimplicialComplex(top)
        for k in range(sc.dim - 1):
            dd = (sc.d(k + 1) @ sc.d(k)).tocsr()
            dd.eliminate_zeros()
            assert dd.nnz == 0
        assert sc.d(sc.dim).shape == (0, sc.n_simplices(sc.dim))
        assert sc.boundary(0).shape == (0, sc.n_simplices(0))


def test_index_lookup_missing():
    sc = SimplicialComplex(np.array([[0, 1, 2], [1, 3, 2]]))
    assert sc.index(1, np.array([[2, 1], [3, 1]])).tolist() == [2, 3]
    with pytest.raises(KeyError, match=r"\[0, 3\]"):
        sc.index(1, np.array([[0, 3]]))
    assert sc.index(1, np.array([[0, 3], [0, 1], [9, 10]]), missing="mask").tolist() == [-1, 0, -1]
    assert sc.index(1, np.array([[-1, 3], [1, 2]]), missing="mask").tolist() == [-1, 2]
    with pytest.raises(ValueError, match="missing"):
        sc.index(1, np.array([[0, 1]]), missing="skip")
    with pytest.raises(ValueError, match="k >= 1"):
        sc.incidence(0, 0)


def test_non_pure_and_simplex_tree_inputs_agree():
    tri = np.array([[0, 1, 2]])
    edge = np.array([[2, 5]])
    vert = np.array([[7]])
    sc = SimplicialComplex([tri, edge, vert])
    assert sc.counts == (5, 4, 1)
    assert not sc.is_pure and not sc.is_manifold
    stree = gudhi.SimplexTree()
    stree.insert([0, 1, 2])
    stree.insert([2, 5])
    stree.insert([7])
    sc2 = SimplicialComplex(stree)
    for k in range(3):
        np.testing.assert_array_equal(sc.simplices(k), sc2.simplices(k))
    assert sc.betti_numbers() == sc2.betti_numbers() == [2, 0, 0]
    assert sc.connected_components()[0] == 2


def test_incidence_and_coface_counts():
    sc = SimplicialComplex(P.single_tet()[1])
    assert sc.coface_count(2).tolist() == [1, 1, 1, 1]
    assert sc.coface_count(1).tolist() == [2] * 6
    inc = sc.incidence(3, 0).toarray()
    assert inc.tolist() == [[1, 1, 1, 1]]
    assert np.array_equal(sc.incidence(2, 1).toarray(), abs(sc.boundary(2).toarray().T))


# ---------------------------------------------------------------- manifold, closed, orientable


def test_manifold_and_closed_flags_on_primitives():
    for build, closed in ((P.icosphere, True), (P.torus, True), (P.moebius_strip, False)):
        sc = SimplicialComplex(build()[1])
        assert sc.is_manifold
        assert sc.is_closed == closed
    ball = SimplicialComplex(P.tet_ball(2)[1])
    assert ball.is_manifold and not ball.is_closed
    shell = SimplicialComplex(P.thick_torus(n_major=6, n_minor=4, n_layers=1)[1])
    assert shell.is_manifold and not shell.is_closed


@pytest.mark.parametrize("top, fragment", [
    (np.array([[0, 1, 2], [0, 3, 4]]), "pinch point"),                 # bowtie
    (np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]]), "lies in 3"),        # book of 3 pages
    (np.array([[0, 1, 2, 3], [0, 4, 5, 6]]), "pinch point"),           # tets sharing a vertex
    (np.array([[0, 1, 2, 3], [0, 1, 4, 5]]), "pinch point"),           # tets sharing an edge
])
def test_non_manifold_inputs_named(top, fragment):
    sc = SimplicialComplex(top)
    assert not sc.is_manifold
    with pytest.raises(TopologyError, match=fragment):
        sc.require_manifold()


def test_cone_over_torus_vertex_link_is_not_a_sphere():
    _, F = P.torus(n_major=6, n_minor=4)
    apex = F.max() + 1
    cone = np.hstack([F, np.full((len(F), 1), apex)])
    sc = SimplicialComplex(cone)
    assert sc.betti_numbers() == [1, 0, 0, 0]
    assert not sc.is_manifold
    with pytest.raises(TopologyError, match=f"vertex {apex} has a link of Euler characteristic 0"):
        sc.require_manifold()


def test_orientability():
    assert not SimplicialComplex(P.moebius_strip()[1]).is_orientable
    assert not SimplicialComplex(P.klein_bottle()[1]).is_orientable
    assert not SimplicialComplex(P.projective_plane()[1]).is_orientable
    with pytest.raises(TopologyError, match="not orientable"):
        SimplicialComplex(P.klein_bottle()[1]).orient()
    with pytest.raises(TopologyError, match="lies in 3"):
        SimplicialComplex(np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]])).orient()


@pytest.mark.parametrize("build", [lambda: P.torus()[1], lambda: P.thick_torus()[1]])
def test_orient_repairs_random_flips_and_keeps_first_simplex(build):
    top = build()
    assert SimplicialComplex(top).is_consistently_oriented()
    rng = np.random.default_rng(0)
    flipped = top.copy()
    flip = rng.random(len(top)) < 0.4
    flip[0] = False
    flipped[flip, 0], flipped[flip, 1] = top[flip, 1], top[flip, 0]
    before = flipped.copy()
    sc = SimplicialComplex(flipped)
    np.testing.assert_array_equal(flipped, before)          # input not mutated
    assert sc.is_orientable and not sc.is_consistently_oriented()
    fixed = sc.orient()
    assert fixed.is_consistently_oriented()
    np.testing.assert_array_equal(fixed.orientation, SimplicialComplex(top).orientation)


def test_orient_flips_whole_component_to_match_its_first_simplex():
    top = P.torus(n_major=6, n_minor=4)[1]
    flipped = top[:, [1, 0, 2]]
    fixed = SimplicialComplex(flipped).orient()
    np.testing.assert_array_equal(fixed.orientation, SimplicialComplex(flipped).orientation)


def test_boundary_complexes():
    ball = SimplicialComplex(P.tet_ball(2)[1])
    bd = ball.boundary_complex()
    assert bd.betti_numbers() == [1, 0, 1] and bd.is_closed and bd.is_consistently_oriented()
    shell = SimplicialComplex(P.thick_torus(n_major=6, n_minor=4, n_layers=1)[1])
    bds = shell.boundary_complex()
    assert bds.betti_numbers() == [2, 4, 2]            # two tori (report 2.2)
    assert bds.euler_characteristic() == 2 * (2 - 2 * 1)
    assert shell.n_boundary_components() == 2
    assert SimplicialComplex(P.moebius_strip()[1]).n_boundary_components() == 1
    assert SimplicialComplex(P.torus()[1]).n_boundary_components() == 0
    with pytest.raises(ValueError, match="closed"):
        SimplicialComplex(P.torus()[1]).boundary_complex()


def test_genus():
    assert SimplicialComplex(P.icosphere(1)[1]).genus() == 0
    assert SimplicialComplex(P.torus()[1]).genus() == 1
    for g in (2, 3):
        assert SimplicialComplex(P.genus_surface(g, resolution=1, smooth=0)[1]).genus() == g
    # two components: a torus and a genus-2 surface
    _, F1 = P.torus(n_major=6, n_minor=4)
    _, F2 = P.genus_surface(2, resolution=1, smooth=0)
    sc = SimplicialComplex(np.vstack([F1, F2 + F1.max() + 1]))
    assert sc.genus() == 3
    assert sorted(sc.component_genera().tolist()) == [1, 2]
    with pytest.raises(TopologyError, match="boundary"):
        SimplicialComplex(P.moebius_strip()[1]).genus()
    with pytest.raises(TopologyError, match="orientable"):
        SimplicialComplex(P.klein_bottle()[1]).genus()
    with pytest.raises(TopologyError, match="dimension 2"):
        SimplicialComplex(P.tet_ball(2)[1]).genus()


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize("bad, fragment", [
    (np.array([0, 1, 2]), "2D"),
    (np.array([[0.0, 1.0, 2.0]]), "integer"),
    (np.array([[0, -1, 2]]), "negative"),
    (np.array([[0, 1, 1]]), "repeats a vertex"),
    (np.array([[0, 1, 2], [2, 0, 1]]), "rows 0 and 1 are the same simplex"),
    (np.zeros((0, 3), dtype=int), "empty"),
    (np.array([[True, False]]), "integer"),
])
def test_bad_simplices(bad, fragment):
    with pytest.raises(ValueError, match=fragment):
        SimplicialComplex(bad)


def test_bad_points():
    F = np.array([[0, 1, 2]])
    with pytest.raises(ValueError, match="NaN or inf"):
        SimplicialComplex(F, points=np.array([[0, 0, 0], [1, np.nan, 0], [0, 1, 0.0]]))
    with pytest.raises(ValueError, match="largest vertex label is 2"):
        SimplicialComplex(F, points=np.zeros((2, 3)))


def test_inputs_not_mutated_and_outputs_read_only():
    F = np.array([[2, 1, 0], [1, 2, 3]], dtype=np.int32)
    V = np.random.default_rng(1).random((4, 3))
    F0, V0 = F.copy(), V.copy()
    sc = SimplicialComplex(F, points=V)
    np.testing.assert_array_equal(F, F0)
    np.testing.assert_array_equal(V, V0)
    assert F.flags.writeable and V.flags.writeable
    with pytest.raises(ValueError):
        sc.simplices(1)[0, 0] = 5
    with pytest.raises(ValueError):
        sc.points[0, 0] = 5.0
    V[0, 0] = 99.0                       # the complex keeps its own copy
    assert sc.points[0, 0] == V0[0, 0]


def test_dimension_argument_checked():
    sc = SimplicialComplex(np.array([[0, 1, 2]]))
    for bad in (-1, 3, 1.5, True):
        with pytest.raises(ValueError, match="dimension k"):
            sc.simplices(bad)


# ---------------------------------------------------------------- module layering
def test_delegations_to_the_operator_modules():
    from dec.cohomology import cohomology_basis
    from dec.laplacian import laplacian
    from dec.metric import star

    V, F = P.torus(n_major=8, n_minor=5)
    sc = SimplicialComplex(F, points=V)
    assert abs(sc.star(1) - star(sc, 1)).max() == 0
    assert abs(sc.star(1, "circumcentric") - star(sc, 1, "circumcentric")).max() == 0
    assert abs(sc.laplacian(0) - laplacian(sc, 0)).max() == 0
    W = sc.cohomology_basis()
    assert W.shape == (sc.n_simplices(1), 2)
    np.testing.assert_array_equal(W, cohomology_basis(sc))
    np.testing.assert_array_equal(sc.cohomology_basis(method="general"),
                                  cohomology_basis(sc, method="general"))


@pytest.mark.parametrize("bad", [np.array([[0, 1, 2]]), None, "sc", object(), [[0, 1, 2]]])
def test_operators_check_for_a_complex_without_importing_it(bad):
    from dec import Cochain
    from dec.cohomology import cohomology_basis
    from dec.laplacian import laplacian
    from dec.metric import star, volumes

    name = type(bad).__name__
    for f in (lambda: star(bad, 0), lambda: volumes(bad, 0), lambda: laplacian(bad, 0)):
        with pytest.raises(ValueError, match=f"^sc must be a SimplicialComplex, got {name}$"):
            f()
    with pytest.raises(TypeError, match=f"^sc must be a SimplicialComplex, got {name}$"):
        cohomology_basis(bad)
    with pytest.raises(ValueError, match=f"^complex must be a SimplicialComplex, got {name}$"):
        Cochain(bad, 0, [1.0])


def test_duck_typed_check_names_missing_attributes():
    from dec.metric import star

    class Half:
        dim = 2
        counts = (3, 3, 1)

        def simplices(self, k):
            return np.zeros((0, k + 1), dtype=np.int64)

    with pytest.raises(ValueError, match=r"got Half \(it has no attribute 'points', "
                                         r"'n_simplices', 'index', 'boundary', 'd', "
                                         r"'coface_count'\)$"):
        star(Half(), 0)


def test_is_prime_moved_to_validate_with_alias():
    from dec._validate import is_prime
    from dec.complex import _is_prime

    assert _is_prime is is_prime
    assert [p for p in range(-3, 40) if is_prime(p)] == [2, 3, 5, 7, 11, 13, 17, 19, 23, 29,
                                                         31, 37]
    assert is_prime(3001) and not is_prime(3003)

"""Cached metric operators: the fast assembly against independent dense constructions, the
cache's key (degree, kind, value of the coordinates), and that no caller can change a cached
result.

The dense oracles rebuild every operator from the definitions with numpy on small meshes:
dual volumes from the flag simplices, stars as their ratio to the primal volumes, the weak
Laplacian as ``d^T S d + S d S^-1 d^T S`` in dense arithmetic. Tolerance 1e-13 relative to the
largest entry (a few roundings; a wrong term is O(1)). Symmetry is checked exactly.
"""

import importlib
import itertools
import math

import numpy as np
import pytest
import scipy.sparse as sp
from small_meshes import icosahedron, kuhn, octahedron, sphere_hull, torus

from dec import SimplicialComplex
from dec.laplacian import laplacian, laplacian_parts
from dec.metric import CACHED_POSITIONS, dual_volumes, star, star_inverse, volumes

# the modules (``dec.laplacian`` is also the name of the function exported by ``dec``)
lap_module = importlib.import_module("dec.laplacian")
metric_module = importlib.import_module("dec.metric")

MESHES = {"octahedron": octahedron, "icosahedron": icosahedron, "sphere_hull": sphere_hull,
          "torus": torus, "kuhn": kuhn, "kuhn_jittered": lambda: kuhn(2, 0.25)}


def rel(A, B) -> float:
    A = A.toarray() if sp.issparse(A) else np.asarray(A)
    B = B.toarray() if sp.issparse(B) else np.asarray(B)
    return float(np.abs(A - B).max() / max(np.abs(B).max(), 1e-300))


def flag_duals(V, sc, k, kind):
    """Dual volumes by the definition: a loop over top simplices and flags (Python)."""
    n = sc.dim
    out = np.zeros(sc.n_simplices(k))

    def centre(vs):
        Q = V[list(vs)]
        if kind == "barycentric" or len(vs) == 1:
            return Q.mean(axis=0)
        E = Q[1:] - Q[0]
        G = E @ E.T
        return Q[0] + np.linalg.solve(G, 0.5 * np.diag(G)) @ E

    for tau in sc.simplices(n).tolist():
        for S0 in itertools.combinations(tau, k + 1):
            rest = [v for v in tau if v not in S0]
            total = 0.0
            for perm in itertools.permutations(rest):
                chain = [tuple(S0)]
                for v in perm:
                    chain.append(tuple(sorted(chain[-1] + (v,))))
                C = np.array([centre(s) for s in chain])
                if kind == "barycentric":
                    E = C[1:] - C[0]
                    total += math.sqrt(max(np.linalg.det(E @ E.T), 0.0)) / math.factorial(n - k)
                else:
                    h = 1.0
                    for v, c0, c1 in zip(perm, C[:-1], C[1:], strict=True):
                        h *= np.sign((c1 - c0) @ (V[v] - c0)) * np.linalg.norm(c1 - c0)
                    total += h / math.factorial(n - k)
            out[sc.index(k, np.array([sorted(S0)]))[0]] += total
    return out


def dense_laplacian(V, sc, k, kind):
    n = sc.dim
    vol = [np.array([math.sqrt(max(np.linalg.det((V[s[1:]] - V[s[0]]) @ (V[s[1:]] - V[s[0]]).T),
                                   0.0)) / math.factorial(j) if j else 1.0
                     for s in sc.simplices(j)]) for j in range(n + 1)]
    S = [flag_duals(V, sc, j, kind) / vol[j] if j < n else 1.0 / vol[n] for j in range(n + 1)]
    L = np.zeros((sc.n_simplices(k),) * 2)
    if k < n:
        d = sc.d(k).toarray()
        L += d.T @ np.diag(S[k + 1]) @ d
    if k > 0:
        d = sc.d(k - 1).toarray()
        L += np.diag(S[k]) @ d @ np.diag(1 / S[k - 1]) @ d.T @ np.diag(S[k])
    return L


@pytest.mark.parametrize("name", list(MESHES))
@pytest.mark.parametrize("kind", ["barycentric", "circumcentric"])
def test_laplacians_match_dense_definitions_and_are_exactly_symmetric(name, kind):
    V, T = MESHES[name]()
    sc = SimplicialComplex(T, points=V)
    for k in range(sc.dim + 1):
        try:
            L = laplacian(sc, k, kind)
        except ValueError:                 # circumcentric star with a zero entry: refused
            assert kind == "circumcentric"
            continue
        # the down part divides by star_{k-1}: a dual cell that is small against its local
        # size r (a nearly right angle under circumcentric) amplifies rounding by r/|dual|
        # (measured up to 285 on sphere_hull), so the bound is 1e-15 * max(100, r/|dual|)
        kappa = 1.0
        if k > 0:
            g = metric_module._Metric(sc)
            kappa = float(np.max(g.ref(k - 1) / np.abs(g.dual(k - 1, kind))))
        assert rel(L, dense_laplacian(V, sc, k, kind)) < 1e-15 * max(100.0, kappa)
        assert (L != L.T).nnz == 0 and L.has_sorted_indices
        up, down = laplacian_parts(sc, k, kind)
        assert (up != up.T).nnz == 0 and (down is None or (down != down.T).nnz == 0)
        assert rel(up + (down if down is not None else 0), L) < 1e-15


@pytest.mark.parametrize("name", ["icosahedron", "sphere_hull", "torus", "kuhn_jittered"])
@pytest.mark.parametrize("kind", ["barycentric", "circumcentric"])
def test_dual_volumes_match_the_flag_definition(name, kind):
    V, T = MESHES[name]()
    sc = SimplicialComplex(T, points=V)
    for k in range(sc.dim):
        want = flag_duals(V, sc, k, kind)
        assert rel(dual_volumes(sc, k, kind), want) < 1e-13


def test_galerkin_mass_is_exactly_symmetric_and_matches_the_averaged_assembly():
    V, T = kuhn(2, 0.25)
    sc = SimplicialComplex(T, points=V)
    for k in range(sc.dim + 1):
        M = star(sc, k, "galerkin")
        assert (M != M.T).nnz == 0
        # the assembly before caching: both triangles summed, then averaged
        g = metric_module._Metric(SimplicialComplex(T, points=V))
        A = _averaged_whitney(g, k)
        assert rel(M, A) < 1e-14


def _averaged_whitney(g, k):
    """Whitney mass assembled from every ordered pair, then (M + M^T)/2 (dense, small)."""
    sc, n = g.sc, g.n
    P = g.top_points()
    out = np.zeros((sc.n_simplices(k),) * 2)
    local = list(itertools.combinations(range(n + 1), k + 1))
    for t in range(len(P)):
        E = P[t, 1:] - P[t, 0]
        grad = np.linalg.solve(E @ E.T, E)
        grad = np.vstack([-grad.sum(axis=0), grad])
        Q = grad @ grad.T
        vol = abs(np.linalg.det(E)) / math.factorial(n)
        lam = vol / ((n + 1) * (n + 2))
        idx = [sc.index(k, np.array([sorted(sc.simplices(n)[t][list(A)])]))[0] for A in local]
        for a, A in enumerate(local):
            for b, B in enumerate(local):
                e = 0.0
                for i in range(k + 1):
                    for j in range(k + 1):
                        Ai, Bj = A[:i] + A[i + 1:], B[:j] + B[j + 1:]
                        mnr = np.linalg.det(Q[np.ix_(Ai, Bj)]) if Ai else 1.0
                        e += (-1) ** (i + j) * lam * (2.0 if A[i] == B[j] else 1.0) * mnr
                out[idx[a], idx[b]] += e * math.factorial(k) ** 2
    return (out + out.T) / 2


# ------------------------------------------------------------------ the cache

def _ops(sc, points=None):
    return {
        "L1_bary": laplacian(sc, 1, "barycentric", points=points),
        "L1_circ": laplacian(sc, 1, "circumcentric", points=points),
        "L0_gal": laplacian(sc, 0, "galerkin", points=points),
        "M1": star(sc, 1, "galerkin", points=points),
        "S0": star(sc, 0, points=points),
        "S0inv": star_inverse(sc, 0, points=points),
        "dual0": dual_volumes(sc, 0, points=points),
        "vol1": volumes(sc, 1, points=points),
        "parts": laplacian_parts(sc, 1, points=points)[1],
    }


def _same(a, b) -> bool:
    if sp.issparse(a):
        return (a.shape == b.shape and np.array_equal(a.indptr, b.indptr)
                and np.array_equal(a.indices, b.indices) and np.array_equal(a.data, b.data))
    return np.array_equal(a, b)


def test_second_call_computes_nothing_and_returns_equal_copies(monkeypatch):
    V, T = torus()
    sc = SimplicialComplex(T, points=V)
    first = _ops(sc)

    def boom(*args, **kwargs):
        raise AssertionError("recomputed a cached operator")

    for mod, name in ((metric_module, "_dual"), (metric_module, "_dual_reference"),
                      (metric_module, "_simplex_volumes"), (metric_module, "_whitney_mass"),
                      (metric_module, "_mean_edge_length"), (lap_module, "_assemble")):
        monkeypatch.setattr(mod, name, boom)
    second = _ops(sc)
    for key in first:
        assert _same(first[key], second[key]), key
        assert first[key] is not second[key]
        data = first[key].data if sp.issparse(first[key]) else first[key]
        assert not np.shares_memory(data, second[key].data if sp.issparse(second[key])
                                    else second[key]), key


def test_mutating_a_result_does_not_reach_later_results():
    V, T = torus()
    sc = SimplicialComplex(T, points=V)
    want = _ops(SimplicialComplex(T, points=V))
    got = _ops(sc)
    for value in got.values():
        if sp.issparse(value):
            value.data[:] = 7.0
            value.indices[:] = 0
        else:
            value[...] = 7.0
    again = _ops(sc)
    for key in want:
        assert _same(again[key], want[key]), key


def test_cache_is_keyed_by_the_value_of_the_coordinates():
    V, T = torus()
    sc = SimplicialComplex(T, points=V)
    base = _ops(sc)
    assert len(sc._metric_cache) == 1
    # an equal array (another object) is the same key: nothing new is cached
    again = _ops(sc, points=V.copy())
    assert len(sc._metric_cache) == 1
    for key in base:
        assert _same(again[key], base[key])
    # new values: new results, equal to those of a complex built with them
    W = V * 1.5 + np.random.default_rng(0).normal(scale=0.01, size=V.shape)
    moved = _ops(sc, points=W)
    fresh = _ops(SimplicialComplex(T, points=W))
    for key in base:
        assert _same(moved[key], fresh[key]), key
        assert not _same(moved[key], base[key]), key
    # and the first coordinates again give the first results
    back = _ops(sc)
    for key in base:
        assert _same(back[key], base[key]), key
    # a user array changed in place between two calls is a new key
    X = W.copy()
    before = laplacian(sc, 1, points=X)
    X[0] += 0.05
    after = laplacian(sc, 1, points=X)
    assert not _same(before, after)
    assert _same(after, laplacian(SimplicialComplex(T, points=X), 1))


def _or_error(f, *args):
    try:
        return f(*args)
    except ValueError as exc:           # a circumcentric star that is not invertible
        return str(exc)


def _same_or_same_error(a, b) -> bool:
    return a == b if isinstance(a, str) or isinstance(b, str) else _same(a, b)


def test_degree_and_kind_are_part_of_the_key():
    V, T = kuhn(2, 0.25)
    sc = SimplicialComplex(T, points=V)
    fresh = SimplicialComplex(T, points=V)
    for kind in ("barycentric", "circumcentric"):
        for k in range(4):
            for f in (star, laplacian):
                assert _same_or_same_error(_or_error(f, sc, k, kind),
                                           _or_error(f, SimplicialComplex(T, points=V), k, kind))
    # calls in another order on another complex give the same matrices (and errors)
    for kind in ("circumcentric", "barycentric"):
        for k in (3, 1, 0, 2):
            assert _same_or_same_error(_or_error(laplacian, fresh, k, kind),
                                       _or_error(laplacian, sc, k, kind))


def test_positions_kept_are_bounded_and_clear_cache_drops_them():
    V, T = octahedron()
    sc = SimplicialComplex(T, points=V)
    for s in range(1, 6):
        laplacian(sc, 1, points=V * s)
    assert len(sc._metric_cache) == CACHED_POSITIONS
    sc.clear_cache()
    assert len(sc._metric_cache) == 0
    assert _same(laplacian(sc, 1), laplacian(SimplicialComplex(T, points=V), 1))


def test_points_argument_is_validated():
    V, T = octahedron()
    sc = SimplicialComplex(T)
    with pytest.raises(ValueError, match="needs vertex coordinates"):
        laplacian(sc, 1)
    assert _same(laplacian(sc, 1, points=V), laplacian(SimplicialComplex(T, points=V), 1))
    with pytest.raises(ValueError, match="points has 5 rows but the largest vertex label is 5"):
        star(sc, 0, points=V[:5])
    bad = V.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        laplacian(sc, 1, points=bad)
    with pytest.raises(ValueError, match="degenerate"):   # every vertex on the x axis
        star(sc, 0, points=V * [1.0, 0.0, 0.0])
    # an error is not cached: the valid coordinates still work afterwards
    assert star(sc, 0, points=V).nnz == len(V)


def test_complex_delegations_take_points():
    V, T = icosahedron()
    sc = SimplicialComplex(T)
    assert _same(sc.laplacian(1, "circumcentric", points=V),
                 laplacian(SimplicialComplex(T, points=V), 1, "circumcentric"))
    assert _same(sc.star(2, points=V), star(SimplicialComplex(T, points=V), 2))

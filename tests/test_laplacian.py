"""Tests of dec.laplacian: weak Hodge Laplacians, their kernels and their parts.

Kernel dimensions are counted from dense eigenvalues (all matrices here have < 1000 rows):
an eigenvalue is zero when below 1e-9 times the largest, and the count is accepted only if the
smallest nonzero eigenvalue is above 1e-6 times the largest, so the answer does not depend on
the threshold (measured: zero eigenvalues ~1e-15 relative, smallest nonzero >= ~1e-3).
Matrix identities are compared relative to the largest entry with 1e-12 (measured ~1e-15).
"""

from __future__ import annotations

import itertools

import igl
import numpy as np
import pytest
import scipy.sparse as sp
from small_meshes import icosahedron, kuhn, octahedron, right_triangle, torus
from small_meshes import sphere_hull as _sphere_hull

from dec import SimplicialComplex
from dec.laplacian import laplacian, laplacian_parts
from dec.metric import non_positive_star_entries, star, star_inverse


# ----------------------------------------------------------------------------- meshes
def sphere_hull(n=30, seed=4):
    return _sphere_hull(n, seed)


def _kuhn_cells(shape, index):
    """6 Kuhn tets per hex cell: monotone lattice paths from corner (0,0,0) to (1,1,1)."""
    T = []
    for cell in itertools.product(*(range(s) for s in shape)):
        for perm in itertools.permutations(range(3)):
            c = list(cell)
            row = [index(c)]
            for axis in perm:
                c[axis] += 1
                row.append(index(c))
            T.append(row)
    return np.array(T)


def thick_torus(nu=6, nv=5, layers=2, R=3.0, r0=0.6, r1=1.2):
    """T^2 x [0, 1]: periodic grid in the two angles times radial layers, Kuhn-split hexes."""
    i, j, l = np.meshgrid(np.arange(nu), np.arange(nv), np.arange(layers + 1), indexing="ij")
    u, v = 2 * np.pi * i.ravel() / nu, 2 * np.pi * j.ravel() / nv
    r = r0 + (r1 - r0) * l.ravel() / layers
    V = np.stack([(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u),
                  r * np.sin(v)], axis=1)
    T = _kuhn_cells((nu, nv, layers),
                    lambda c: ((c[0] % nu) * nv + c[1] % nv) * (layers + 1) + c[2])
    return V, T


MESHES = {
    "octahedron": (octahedron, [1, 0, 1]),
    "icosahedron": (icosahedron, [1, 0, 1]),
    "sphere_hull": (sphere_hull, [1, 0, 1]),
    "torus": (torus, [1, 2, 1]),
    "kuhn_cube": (kuhn, [1, 0, 0, 0]),
    "kuhn_cube_jittered": (lambda: kuhn(2, 0.25), [1, 0, 0, 0]),
    "thick_torus": (thick_torus, [1, 2, 1, 0]),
}


def make(name):
    V, T = MESHES[name][0]()
    return SimplicialComplex(T, points=V), V, T


def rel_diff(A, B) -> float:
    A = A.toarray() if sp.issparse(A) else np.asarray(A)
    B = B.toarray() if sp.issparse(B) else np.asarray(B)
    return float(np.abs(A - B).max() / np.abs(B).max())


def kernel_dim(L) -> int:
    ev = np.linalg.eigvalsh(L.toarray())
    top = np.abs(ev).max()
    zero = np.abs(ev) < 1e-9 * top
    assert ev.min() > -1e-9 * top, "not positive semidefinite"
    assert ev[~zero].min() > 1e-6 * top, "no clear gap between zero and nonzero eigenvalues"
    return int(zero.sum())


# ----------------------------------------------------------------------------- kernels
@pytest.mark.parametrize("name", sorted(MESHES))
def test_kernel_dimension_is_betti_number(name):
    sc, _, _ = make(name)
    betti = sc.betti_numbers()
    assert betti == MESHES[name][1]            # the mesh is what it claims to be
    assert [kernel_dim(laplacian(sc, k)) for k in range(sc.dim + 1)] == betti


@pytest.mark.parametrize("name", ["octahedron", "icosahedron", "sphere_hull"])
def test_kernel_dimension_circumcentric_on_well_centred_meshes(name):
    sc, _, _ = make(name)
    assert set(non_positive_star_entries(sc, "circumcentric").values()) == {0}
    assert [kernel_dim(laplacian(sc, k, "circumcentric")) for k in range(3)] == [1, 0, 1]


def test_galerkin_vertex_laplacian_kernel():
    for name in ("torus", "thick_torus"):
        sc, _, _ = make(name)
        assert kernel_dim(laplacian(sc, 0, "galerkin")) == 1


def test_harmonic_one_cochains_on_torus_are_closed_and_coclosed():
    sc, _, _ = make("torus")
    L = laplacian(sc, 1).toarray()
    ev, U = np.linalg.eigh(L)
    H = U[:, :2]
    assert ev[1] < 1e-9 * ev[-1] < ev[2]
    d1 = sc.d(1).toarray()
    co = sc.d(0).T.toarray() @ star(sc, 1).toarray()
    # a unit vector in ker L satisfies d h = 0 and d^T * h = 0 (both parts are semidefinite)
    assert np.abs(d1 @ H).max() < 1e-6
    assert np.abs(co @ H).max() < 1e-6 * np.abs(co).max()


# ----------------------------------------------------------------------------- structure
@pytest.mark.parametrize("name", sorted(MESHES))
def test_symmetric_positive_semidefinite(name):
    sc, _, _ = make(name)
    for k in range(sc.dim + 1):
        L = laplacian(sc, k)
        assert isinstance(L, sp.csr_matrix) and L.shape == (sc.counts[k],) * 2
        assert (L != L.T).nnz == 0                  # symmetrised exactly
        ev = np.linalg.eigvalsh(L.toarray())
        assert ev[0] > -1e-12 * ev[-1]


@pytest.mark.parametrize("name", sorted(MESHES))
@pytest.mark.parametrize("kind", ["barycentric", "circumcentric", "galerkin"])
def test_vertex_laplacian_rows_sum_to_zero(name, kind):
    sc, _, _ = make(name)
    L = laplacian(sc, 0, kind)
    assert np.abs(L @ np.ones(L.shape[0])).max() <= 1e-12 * abs(L).max()


@pytest.mark.parametrize("name", ["octahedron", "icosahedron", "sphere_hull", "torus"])
def test_circumcentric_vertex_laplacian_is_cotangent_laplacian(name):
    sc, V, F = make(name)
    assert rel_diff(laplacian(sc, 0, "circumcentric"), -igl.cotmatrix(V, F)) < 1e-12


@pytest.mark.parametrize("name", sorted(MESHES))
def test_galerkin_vertex_laplacian_is_p1_stiffness(name):
    sc, V, T = make(name)
    assert rel_diff(laplacian(sc, 0, "galerkin"), -igl.cotmatrix(V, T)) < 1e-12


@pytest.mark.parametrize("name", ["torus", "kuhn_cube_jittered", "thick_torus"])
def test_parts(name):
    sc, _, _ = make(name)
    n = sc.dim
    for k in range(n + 1):
        up, down = laplacian_parts(sc, k)
        L = laplacian(sc, k)
        if k == 0:
            assert down is None
            assert (L != up).nnz == 0
            continue
        assert rel_diff(up + down, L) < 1e-15
        if k == n:
            assert up.shape == L.shape and up.nnz == 0
        else:
            # up * star^-1 * down = d^T * (d d) ... = 0 exactly in exact arithmetic
            prod = up @ star_inverse(sc, k) @ down
            scale = abs(up).max() * abs(star_inverse(sc, k)).max() * abs(down).max()
            assert abs(prod).max() < 1e-12 * scale
            assert abs(up).max() > 0 and abs(down).max() > 0


def test_up_part_is_coboundary_form():
    sc, _, _ = make("thick_torus")
    for k in range(3):
        up, _ = laplacian_parts(sc, k, "barycentric")
        x = np.random.default_rng(k).normal(size=sc.counts[k])
        dx = sc.d(k) @ x
        # x^T up x = |d x|^2 in the star of degree k + 1
        np.testing.assert_allclose(x @ (up @ x), dx @ (star(sc, k + 1) @ dx), rtol=1e-12)


# ----------------------------------------------------------------------------- errors
def test_galerkin_above_degree_zero_is_refused():
    sc, _, _ = make("torus")
    for f in (laplacian, laplacian_parts):
        with pytest.raises(ValueError, match="dense"):
            f(sc, 1, "galerkin")


def test_circumcentric_with_zero_star_entry_is_refused():
    # the long diagonal of every Kuhn tet holds its circumcentre: *1 has zero entries
    sc, _, _ = make("kuhn_cube")
    laplacian(sc, 1, "circumcentric")              # needs *0^-1 only: fine
    with pytest.raises(ValueError, match="not invertible"):
        laplacian(sc, 2, "circumcentric")
    V, F = right_triangle()
    sc = SimplicialComplex(F, points=V)
    with pytest.raises(ValueError, match=r"\[1, 2\]"):
        laplacian(sc, 2, "circumcentric")


def test_bad_arguments():
    sc, _, _ = make("octahedron")
    with pytest.raises(ValueError, match="valid kinds"):
        laplacian(sc, 0, "cotan")
    with pytest.raises(ValueError, match=r"\[0, 2\]"):
        laplacian(sc, 3)
    with pytest.raises(ValueError, match="needs vertex coordinates"):
        laplacian(SimplicialComplex(octahedron()[1]), 0)

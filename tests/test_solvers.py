"""dec.solvers: every available backend agrees; singular Laplacians handled exactly."""

import numpy as np
import pytest
import scipy.sparse as sp

from dec import SimplicialComplex, SolverError
from dec import primitives as P
from dec.solvers import SingularSPDSolver, available_backends, cg, lsqr, spd_factor


def graph_laplacian(sc):
    d0 = sc.d(0)
    return (d0.T @ d0).tocsc()


@pytest.fixture
def two_tori():
    _, F = P.torus(n_major=10, n_minor=6)
    return SimplicialComplex(np.vstack([F, F + F.max() + 1]))


def test_backends_agree_on_spd_system():
    sc = SimplicialComplex(P.torus()[1])
    A = graph_laplacian(sc) + sp.eye(sc.n_simplices(0))
    B = np.random.default_rng(0).standard_normal((A.shape[0], 3))
    sols = {b: spd_factor(A, b).solve(B) for b in available_backends()}
    for b, X in sols.items():
        assert np.linalg.norm(A @ X - B) / np.linalg.norm(B) < 1e-12, b
    ref = sols["scipy"]
    for X in sols.values():
        assert np.abs(X - ref).max() / np.abs(ref).max() < 1e-10
    assert spd_factor(A).solve(B[:, 0]).shape == (A.shape[0],)


def test_singular_laplacian_constants_per_component(two_tori):
    L = graph_laplacian(two_tori)
    ncomp, labels = two_tori.connected_components()
    assert ncomp == 2
    solver = SingularSPDSolver(L, labels)
    rng = np.random.default_rng(2)
    x_true = rng.standard_normal(L.shape[0])
    b = L @ x_true
    x = solver.solve(b)
    assert np.linalg.norm(L @ x - b) / np.linalg.norm(b) < 1e-12
    for c in range(2):                        # zero mean per component: minimum norm
        assert abs(x[labels == c].mean()) < 1e-12
        assert np.ptp((x - x_true)[labels == c]) < 1e-9
    assert solver.last_incompatibility < 1e-14
    # an incompatible right-hand side is projected, and the amount is reported
    solver.solve(b + 1.0)
    assert solver.last_incompatibility > 0.1


def test_spd_factor_errors():
    with pytest.raises(ValueError, match="square"):
        spd_factor(sp.eye(3, 4).tocsr())
    with pytest.raises(ValueError, match=r"scipy\.sparse"):
        spd_factor(np.eye(3))
    with pytest.raises(ValueError, match="backend"):
        spd_factor(sp.eye(3).tocsr(), backend="magic")
    singular = sp.csc_matrix(np.array([[1.0, 1.0], [1.0, 1.0]]))
    for b in available_backends():
        with pytest.raises(SolverError):
            spd_factor(singular, b).solve(np.ones(2))
    with pytest.raises(ValueError, match="right-hand side"):
        spd_factor(sp.eye(3).tocsc()).solve(np.ones(4))


def test_cg_and_lsqr_check_convergence():
    sc = SimplicialComplex(P.torus()[1])
    A = graph_laplacian(sc) + sp.eye(sc.n_simplices(0))
    b = np.random.default_rng(3).standard_normal(A.shape[0])
    x = cg(A, b, rtol=1e-12)
    assert np.linalg.norm(A @ x - b) / np.linalg.norm(b) < 1e-11
    with pytest.raises(SolverError, match="did not converge"):
        cg(A, b, rtol=1e-14, maxiter=2)
    x, _info = lsqr(A, b)
    assert np.linalg.norm(A @ x - b) / np.linalg.norm(b) < 1e-8
    with pytest.raises(SolverError, match="iteration limit"):
        lsqr(A, b, iter_lim=2)


def test_psd_solver_unknown_kernel_min_norm():
    from dec.solvers import PSDSolver

    # a Laplacian plus a rank-deficient term: kernel = constants on two components
    _, F = P.torus(n_major=10, n_minor=6)
    sc = SimplicialComplex(np.vstack([F, F + F.max() + 1]))
    L = graph_laplacian(sc)
    rng = np.random.default_rng(4)
    b = L @ rng.standard_normal(L.shape[0])               # consistent right-hand side
    s = PSDSolver(L)
    x = s.solve(b)
    assert np.linalg.norm(L @ x - b) / np.linalg.norm(b) < 1e-12
    # the kernel component is only round-off amplified by 1/shift (~eps/1e-10), not O(1)
    _, lab = sc.connected_components()
    for c in range(2):
        assert abs(x[lab == c].mean()) < 1e-4 * np.abs(x).max()
    assert 1 <= s.last_steps <= 5
    # the shift changes no output that lives in the range (here d0 x, the gradient)
    x2 = PSDSolver(L, shift=1e-8).solve(b)
    d0 = sc.d(0)
    assert np.abs(d0 @ (x2 - x)).max() < 1e-10 * np.abs(d0 @ x).max()
    # an inconsistent right-hand side cannot reach the tolerance
    with pytest.raises(SolverError, match="refinement"):
        PSDSolver(L, max_steps=5).solve(b + 1.0)

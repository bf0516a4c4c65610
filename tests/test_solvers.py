"""dec.solvers: every available backend agrees; singular Laplacians handled exactly."""

import ast
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from dec import SimplicialComplex, SolverError
from dec import primitives as P
from dec import solvers as S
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


def test_singular_solver_fast_paths_and_block_residual_check(two_tori):
    """One block covering every unknown (column mean, slice), several blocks, and many
    right-hand sides (residual checked on random combinations): same solutions as column
    by column; wrong labels (one label for two components) still raise with a block."""
    L = graph_laplacian(two_tori)
    ncomp, labels = two_tori.connected_components()
    rng = np.random.default_rng(3)
    B = L @ rng.standard_normal((L.shape[0], 9))
    solver = SingularSPDSolver(L, labels)
    X = solver.solve(B)
    for j in range(9):
        np.testing.assert_allclose(X[:, j], solver.solve(B[:, j]), rtol=0, atol=1e-12)
    assert np.linalg.norm(L @ X - B) / np.linalg.norm(B) < 1e-12
    for c in range(ncomp):
        assert np.abs(X[labels == c].mean(axis=0)).max() < 1e-12
    one = labels == 0                                   # one component: the whole-block path
    L1 = L[one][:, one]
    s1 = SingularSPDSolver(L1, np.zeros(int(one.sum()), dtype=int))
    X1 = s1.solve(L1 @ rng.standard_normal((int(one.sum()), 6)))
    assert np.abs(X1.mean(axis=0)).max() < 1e-12
    # wrong labels (one block for two components): a right-hand side with zero total sum
    # but not zero per component is not in the range; the garbage shows in the residual of
    # the single and of the block path
    wrong = SingularSPDSolver(L, np.zeros_like(labels))
    bad = B + np.where(labels == 0, 1.0, -1.0)[:, None] * (np.abs(B).max() / np.bincount(
        labels)[labels])[:, None]
    for rhs in (bad[:, 0], bad):
        with pytest.raises(SolverError, match="pinned system"):
            wrong.solve(rhs)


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


def test_psd_solver_blocks_layouts_and_input_untouched():
    """The in-place refinement (x and the residual written into two arrays, the residual
    accumulated by scipy's CSR kernel) gives, for a block of right-hand sides in C or
    Fortran order or a strided view, the solutions of the columns one by one up to the
    kernel (the constants: a block may take another number of steps, and each step adds
    kernel round-off amplified by 1/shift), and leaves b unchanged."""
    from dec.solvers import PSDSolver

    _, F = P.torus(n_major=10, n_minor=6)
    L = graph_laplacian(SimplicialComplex(F))
    rng = np.random.default_rng(5)
    B = L @ rng.standard_normal((L.shape[0], 5))
    s = PSDSolver(L)
    single = np.column_stack([s.solve(B[:, j]) for j in range(5)])
    for rhs in (B, np.asfortranarray(B), np.repeat(B, 2, axis=1)[:, ::2]):
        keep = rhs.copy()
        X = s.solve(rhs)
        assert X.flags.c_contiguous and X.shape == rhs.shape
        np.testing.assert_array_equal(rhs, keep)
        assert np.linalg.norm(L @ X - rhs) / np.linalg.norm(rhs) < 1e-12
        D = (X - single) - (X - single).mean(axis=0)
        assert np.abs(D).max() < 1e-10 * np.abs(single).max()


def test_psd_solver_stops_at_the_rounding_floor(monkeypatch):
    """Past rtol the refinement stops when the residual the shift leaves (delta D dx) is
    below PSD_STALL of the measured residual: the step that would only show the stall is not
    taken. Same residual (within the halving rule's factor 2) in fewer steps than with the
    rule off; a residual the shift dominates still refines (the first steps)."""
    from dec import solvers as S

    _, F = P.torus(n_major=40, n_minor=20)
    L = graph_laplacian(SimplicialComplex(F))
    b = L @ np.random.default_rng(6).standard_normal((L.shape[0], 3))
    s = S.PSDSolver(L, shift=1e-8)
    x = s.solve(b, target=1e-30)                    # an unreachable target: it must stall
    steps, res = s.last_steps, s.last_residual
    monkeypatch.setattr(S, "PSD_STALL", 0.0)
    x0 = s.solve(b, target=1e-30)
    steps0, res0 = s.last_steps, s.last_residual
    assert 2 <= steps < steps0 and res <= 2.0 * res0 and res <= S.PSD_RTOL
    d0 = SimplicialComplex(F).d(0)
    assert np.abs(d0 @ (x - x0)).max() < 1e-10 * np.abs(d0 @ x0).max()


# ----------------------------------------------------------------------------- the registry
def spd_matrix():
    sc = SimplicialComplex(P.torus(n_major=8, n_minor=5)[1])
    A = graph_laplacian(sc) + sp.eye(sc.n_simplices(0))
    return A.tocsc()


def kkt_matrix(seed=5):
    """[[K, B^T], [B, 0]]: symmetric indefinite (a saddle point system)."""
    rng = np.random.default_rng(seed)
    K = spd_matrix()
    n = K.shape[0]
    B = sp.random(6, n, density=0.3, random_state=seed, format="csr") + \
        sp.csr_matrix((np.ones(6), (np.arange(6), rng.choice(n, 6, replace=False))), (6, n))
    return sp.bmat([[K, B.T], [B, None]], format="csc")


def test_default_backends_unchanged():
    want = ["cholmod", "scipy"] if S.importable("sksparse.cholmod") else ["scipy"]
    assert available_backends() == want
    assert available_backends("spd") == want
    assert S.default_backend() == want[0]
    assert available_backends("general") == ["superlu"]
    assert S.default_backend("general") == "superlu"
    assert S.registered_backends("spd")[:2] == ["cholmod", "scipy"]
    with pytest.raises(ValueError, match="kind must be one of"):
        available_backends("psd")


@pytest.mark.parametrize("backend", available_backends())
def test_every_spd_backend_implements_the_protocol(backend):
    A = spd_matrix()
    f = spd_factor(A, backend)
    assert isinstance(f, S.Factor) and isinstance(f, S.BaseFactor)
    assert f.backend == backend and f.shape == A.shape
    cls = {"cholmod": S.CholmodFactor, "scipy": S.SuperLUSPDFactor}[backend]
    assert type(f) is cls
    # a factor holds at least the lower triangle of A, 12 bytes per entry
    assert isinstance(f.nbytes, int)
    assert f.nbytes >= S.BYTES_PER_ENTRY * sp.tril(A).nnz
    assert f.nbytes < S.BYTES_PER_ENTRY * A.shape[0] ** 2
    B = np.random.default_rng(1).standard_normal((A.shape[0], 2))
    X = f.solve(B)
    assert X.shape == B.shape and np.linalg.norm(A @ X - B) < 1e-12 * np.linalg.norm(B)
    x = f.solve(B[:, 0])
    assert x.shape == (A.shape[0],) and np.abs(x - X[:, 0]).max() < 1e-13
    e = spd_factor(sp.csc_matrix((0, 0)), backend)
    assert e.nbytes == 0 and e.solve(np.zeros(0)).shape == (0,)
    assert e.solve(np.zeros((0, 3))).shape == (0, 3)


def test_spd_factor_class_still_works():
    A = spd_matrix()
    b = np.arange(A.shape[0], dtype=float)
    for backend in [*available_backends(), None]:
        f = S.SPDFactor(A, backend)
        assert f.backend == (backend or S.default_backend())
        assert f.shape == A.shape and f.nbytes > 0
        assert np.linalg.norm(A @ f.solve(b) - b) < 1e-12 * np.linalg.norm(b)
        assert isinstance(f, S.Factor)
    with pytest.raises(ValueError, match="backend"):
        S.SPDFactor(A, "superlu")                  # a general backend, not an SPD one


def test_lu_factor_general_and_indefinite_matrices():
    rng = np.random.default_rng(2)
    n = 30
    A = (sp.random(n, n, density=0.1, random_state=3) + 4 * sp.eye(n)).tocsr()
    assert abs(A - A.T).max() > 0                  # really non-symmetric
    f = S.lu_factor(A)
    assert type(f) is S.SuperLUFactor and f.backend == "superlu"
    assert f.nbytes >= S.BYTES_PER_ENTRY * n
    B = rng.standard_normal((n, 3))
    assert np.linalg.norm(A @ f.solve(B) - B) < 1e-12 * np.linalg.norm(B)
    K = kkt_matrix()
    w = np.linalg.eigvalsh(K.toarray())
    assert w.min() < -1e-8 and w.max() > 1e-8     # indefinite
    b = rng.standard_normal(K.shape[0])
    x = S.lu_factor(K, "superlu").solve(b)
    assert np.linalg.norm(K @ x - b) < 1e-10 * np.linalg.norm(b)
    with pytest.raises(SolverError, match="singular"):
        S.lu_factor(sp.csc_matrix(np.array([[1.0, 2.0], [2.0, 4.0]])))
    with pytest.raises(ValueError, match=r"backend must be one of \['superlu'\]"):
        S.lu_factor(A, backend="scipy")            # an SPD backend, not a general one
    with pytest.raises(ValueError, match="square"):
        S.lu_factor(sp.eye(2, 3).tocsr())


def test_solvers_report_backend_and_nbytes(two_tori):
    L = graph_laplacian(two_tori)
    _, labels = two_tori.connected_components()
    for backend in available_backends():
        s = SingularSPDSolver(L, labels, backend)
        assert s.backend == backend and s.nbytes == s._factor.nbytes > 0
        p = S.PSDSolver(L, backend=backend)
        assert p.backend == backend and p.nbytes == p._factor.nbytes > 0
        assert p.delta == S.PSD_SHIFT * np.abs(L.diagonal()).mean()
        assert (p.rtol, p.max_steps) == (S.PSD_RTOL, S.PSD_MAX_STEPS)
    assert SingularSPDSolver(L, labels).backend == S.default_backend()


def test_inputs_not_mutated():
    A = spd_matrix()
    # the same matrix with unsorted row indices in every column (not canonical): SuperLU
    # sorts indices in place, which must happen on a copy, not on the caller's arrays
    M = A.copy()
    for j in range(M.shape[1]):
        col = slice(M.indptr[j], M.indptr[j + 1])
        M.indices[col] = M.indices[col][::-1].copy()
        M.data[col] = M.data[col][::-1].copy()
    M.has_sorted_indices = False
    assert not M.has_canonical_format
    before = (M.data.copy(), M.indices.copy(), M.indptr.copy())
    b = np.ones(A.shape[0])
    b0 = b.copy()
    for backend in available_backends():
        x = spd_factor(M, backend).solve(b)
        assert np.linalg.norm(A @ x - b) < 1e-10 * np.linalg.norm(b)
    S.lu_factor(M).solve(b)
    S.triangular_solve(sp.tril(A, format="csr"), b)
    for arr, old in zip((M.data, M.indices, M.indptr), before, strict=True):
        np.testing.assert_array_equal(arr, old)
    np.testing.assert_array_equal(b, b0)


def test_triangular_solve():
    rng = np.random.default_rng(6)
    n = 25
    R = sp.random(n, n, density=0.2, random_state=7).toarray()
    Lo = sp.csr_matrix(np.tril(R, -1) + np.diag(rng.uniform(1, 2, n)))
    B = rng.standard_normal((n, 2))
    np.testing.assert_allclose(S.triangular_solve(Lo, B), np.linalg.solve(Lo.toarray(), B),
                               rtol=1e-12, atol=1e-12)
    U = Lo.T.tocsc()
    x = S.triangular_solve(U, B[:, 0], lower=False)
    assert x.shape == (n,)
    np.testing.assert_allclose(U @ x, B[:, 0], rtol=1e-12, atol=1e-12)
    # integer unit-diagonal systems come out as exact integers (as the cohomology needs)
    I = sp.csr_matrix(np.triu(np.ones((4, 4))))
    assert S.triangular_solve(I, np.array([4.0, 3, 2, 1]), lower=False).tolist() == [1, 1, 1, 1]
    with pytest.raises(SolverError, match="singular"):
        S.triangular_solve(sp.csr_matrix(np.array([[1.0, 0], [1, 0]])), np.ones(2))
    with pytest.raises(ValueError, match="right-hand side"):
        S.triangular_solve(Lo, np.ones(n + 1))
    with pytest.raises(ValueError, match="NaN"):
        S.triangular_solve(Lo, np.full(n, np.nan))
    with pytest.raises(ValueError, match="square"):
        S.triangular_solve(sp.eye(2, 3).tocsr(), np.ones(2))
    assert S.triangular_solve(sp.csr_matrix((0, 0)), np.zeros(0)).shape == (0,)


@pytest.fixture
def scratch_backends():
    """Remove every backend a test registers."""
    before = {k: set(S.registered_backends(k)) for k in S.KINDS}
    yield
    for k in S.KINDS:
        for name in set(S.registered_backends(k)) - before[k]:
            S.unregister_backend(name, kind=k)


class DenseFactor(S.BaseFactor):
    """A toy backend: the dense inverse."""

    def _factorize(self, A):
        self._inv = np.linalg.inv(A.toarray())

    def _solve(self, B):
        return self._inv @ B

    def _factor_nbytes(self):
        return self._inv.nbytes


def test_register_a_backend(scratch_backends, two_tori):
    cls = S.register_backend("dense", kind="spd", priority=50)(DenseFactor)
    assert cls is DenseFactor and DenseFactor.backend == "dense" and DenseFactor.kind == "spd"
    assert "dense" in available_backends() and available_backends()[-1] == "dense"
    assert S.default_backend() != "dense"                 # priority 50 > 0 and 10
    A = spd_matrix()
    f = spd_factor(A, "dense")
    assert type(f) is DenseFactor and f.nbytes == 8 * A.shape[0] ** 2
    b = np.ones(A.shape[0])
    assert np.linalg.norm(A @ f.solve(b) - b) < 1e-10 * np.linalg.norm(b)
    # usable by name everywhere a backend is taken
    L = graph_laplacian(two_tori)
    s = SingularSPDSolver(L, two_tori.connected_components()[1], backend="dense")
    assert s.backend == "dense"
    rhs = L @ np.random.default_rng(0).standard_normal(L.shape[0])
    assert np.linalg.norm(L @ s.solve(rhs) - rhs) < 1e-9 * np.linalg.norm(rhs)
    # the lowest priority number becomes the default
    S.register_backend("dense-first", kind="spd", priority=-1)(
        type("DenseFirst", (DenseFactor,), {}))
    assert S.default_backend() == "dense-first" and available_backends()[0] == "dense-first"
    assert spd_factor(A).backend == "dense-first"
    S.unregister_backend("dense-first")
    assert S.default_backend() in ("cholmod", "scipy")


def test_unavailable_and_bad_registrations(scratch_backends):
    S.register_backend("nowhere", kind="general", available=lambda: False)(
        type("Nowhere", (DenseFactor,), {}))
    assert "nowhere" in S.registered_backends("general")
    assert "nowhere" not in available_backends("general")
    with pytest.raises(ValueError, match="'nowhere' is not installed here"):
        S.lu_factor(sp.eye(2).tocsc(), backend="nowhere")
    with pytest.raises(ValueError, match="already registered"):
        S.register_backend("superlu", kind="general")(type("Other", (DenseFactor,), {}))
    assert S.registered_backends("general").count("superlu") == 1
    with pytest.raises(ValueError, match="kind must be one of"):
        S.register_backend("x", kind="psd")
    with pytest.raises(ValueError, match="non-empty string"):
        S.register_backend("")
    with pytest.raises(ValueError, match="priority must be an integer"):
        S.register_backend("x", priority=1.5)
    with pytest.raises(ValueError, match=r"solve\(B\) method"):
        S.register_backend("x")(type("NoSolve", (), {}))
    with pytest.raises(ValueError, match="no spd backend named"):
        S.unregister_backend("never-registered")
    assert "x" not in S.registered_backends()


def test_nan_solutions_are_caught(scratch_backends):
    class Broken(DenseFactor):
        def _solve(self, B):
            return np.full_like(B, np.nan)

    S.register_backend("broken", kind="spd", priority=99)(Broken)
    with pytest.raises(SolverError, match="NaN or inf"):
        spd_factor(sp.eye(3).tocsc(), "broken").solve(np.ones(3))


def test_only_solvers_calls_scipy_sparse_linalg():
    root = Path(__file__).resolve().parents[1] / "dec"
    pattern = re.compile(r"scipy\.sparse\.linalg|\bspla\.|\bsplu\(|spsolve")
    offenders = [f"{p.name}:{i}" for p in sorted(root.glob("*.py")) if p.name != "solvers.py"
                 for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
                 if pattern.search(line)]
    assert not offenders, offenders
    assert pattern.search((root / "solvers.py").read_text(encoding="utf-8"))


def test_tolerances_are_named_constants():
    tree = ast.parse((Path(S.__file__)).read_text(encoding="utf-8"))
    literals = [n for n in ast.walk(tree) if isinstance(n, ast.Constant)
                and isinstance(n.value, float) and 0 < n.value < 1e-3]
    names = {t.id for n in tree.body if isinstance(n, ast.Assign) for t in n.targets
             if isinstance(t, ast.Name)}
    assert {"PSD_SHIFT", "PSD_RTOL", "CG_RTOL", "LSQR_TOL"} <= names
    # every small float literal sits in a module-level constant assignment
    consts = {id(n.value) for n in tree.body if isinstance(n, ast.Assign)}
    assert all(id(n) in consts for n in literals), [n.lineno for n in literals]


@pytest.fixture
def shifted_laplacian():
    sc = SimplicialComplex(P.torus(n_major=24, n_minor=12)[1])
    return (graph_laplacian(sc) + 1e-3 * sp.eye(sc.n_simplices(0))).tocsc()


@pytest.mark.skipif(not S.importable("sksparse.cholmod"), reason="CHOLMOD not installed")
def test_compiled_solves_agree_with_cholmod(shifted_laplacian):
    from dec import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba not installed")
    A = shifted_laplacian
    B = np.random.default_rng(1).standard_normal((A.shape[0], 9))
    ref_fac = spd_factor(A, "cholmod")
    ref = ref_fac.solve(B)
    fac = spd_factor(A, "cholmod")
    assert fac.compile_solves() and fac.compile_solves()      # once; then already done
    assert fac._factor is None                                # CHOLMOD's factor freed
    for cols in (B, B[:, 0], B[:, :2]):
        X = fac.solve(cols)
        want = ref_fac.solve(cols)
        assert X.shape == cols.shape
        assert np.abs(X - want).max() <= 1e-12 * np.abs(want).max()
    out = np.full_like(B, np.nan)
    assert fac.solve(B, out=out) is out
    assert np.abs(out - ref).max() <= 1e-12 * np.abs(ref).max()
    L = ref_fac._factor.L()
    assert fac.nbytes >= L.nnz * 12                           # the extracted factor's memory
    fac.release_work()
    assert np.abs(fac.solve(B) - ref).max() <= 1e-12 * np.abs(ref).max()


@pytest.mark.skipif(not S.importable("sksparse.cholmod"), reason="CHOLMOD not installed")
def test_compile_solves_refuses_a_factor_that_fails_its_check(shifted_laplacian, monkeypatch):
    from dec import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba not installed")
    fac = spd_factor(shifted_laplacian, "cholmod")
    good = fac._factor.L()
    bad = good.copy()
    bad.data[bad.indptr[:-1]] *= -1.0                         # a non-positive diagonal

    class _Wrapped:                                           # CHOLMOD's factor, L() broken
        def __init__(self, inner):
            self._inner = inner

        def L(self):
            return bad

        def __getattr__(self, name):
            return getattr(self._inner, name)

        def __call__(self, B):
            return self._inner(B)

    fac._factor = _Wrapped(fac._factor)
    assert not fac.compile_solves()
    assert fac._compiled is None and fac._factor is not None  # CHOLMOD's solves kept
    B = np.ones(shifted_laplacian.shape[0])
    np.testing.assert_allclose(shifted_laplacian @ fac.solve(B), B, atol=1e-10)


def test_solve_out_is_checked_and_filled(shifted_laplacian):
    A = shifted_laplacian
    fac = spd_factor(A)
    B = np.random.default_rng(2).standard_normal((A.shape[0], 2))
    out = np.empty_like(B)
    assert fac.solve(B, out=out) is out
    np.testing.assert_allclose(A @ out, B, atol=1e-10)
    for bad in (np.empty((A.shape[0], 3)), np.empty_like(B, dtype=np.float32),
                np.asfortranarray(np.empty_like(B)), B):
        with pytest.raises(ValueError, match="out must be"):
            fac.solve(B, out=bad)


@pytest.mark.skipif(not S.importable("sksparse.cholmod"), reason="CHOLMOD not installed")
def test_psd_solver_compiled_gives_the_same_solutions():
    from dec import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba not installed")
    sc = SimplicialComplex(P.torus(n_major=24, n_minor=12)[1])
    Lap = graph_laplacian(sc).tocsr()                       # kernel: the constants
    rng = np.random.default_rng(3)
    b = rng.standard_normal((Lap.shape[0], 6))
    b -= b.mean(axis=0)                                      # in the range
    plain = S.PSDSolver(Lap, backend="cholmod")
    fast = S.PSDSolver(Lap, backend="cholmod", compiled=True)
    assert fast.compiled and not plain.compiled
    x0, x1 = plain.solve(b), fast.solve(b)
    np.testing.assert_allclose(Lap @ x1, b, rtol=0, atol=1e-11 * np.abs(b).max())
    # the same refinement from the same factor: equal up to the kernel's round-off
    d0, d1 = x0 - x0.mean(axis=0), x1 - x1.mean(axis=0)
    assert np.abs(d1 - d0).max() <= 1e-9 * np.abs(d0).max()


@pytest.mark.skipif(not S.importable("sksparse.cholmod"), reason="CHOLMOD not installed")
def test_compile_solves_from_two_threads_extracts_once(shifted_laplacian, monkeypatch):
    import threading

    from dec import kernels

    if not kernels.AVAILABLE:
        pytest.skip("numba not installed")
    fac = spd_factor(shifted_laplacian, "cholmod")
    calls = []
    inner = fac._factor

    class _Counting:
        def L(self):
            calls.append(1)
            return inner.L()

        def __getattr__(self, name):
            return getattr(inner, name)

        def __call__(self, B):
            return inner(B)

    fac._factor = _Counting()
    results = []
    ts = [threading.Thread(target=lambda: results.append(fac.compile_solves()))
          for _ in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(30)
    assert results == [True, True] and calls == [1]
    B = np.ones(shifted_laplacian.shape[0])
    np.testing.assert_allclose(shifted_laplacian @ fac.solve(B), B, atol=1e-10)

"""dec.amg: the AMG-CG backend agrees with the direct factors, reports its iterations and
residuals, fails loudly, and the automatic choice follows the memory estimate."""

import numpy as np
import pytest
import scipy.sparse as sp

import hodge
from dec import SolverError
from dec import amg as A
from dec import primitives as P
from dec import solvers as S

pytest.importorskip("pyamg")

# meshes above AMG_MAX_COARSE unknowns, so that the hierarchies have several levels
MESHES = {
    "torus": lambda: P.torus(n_major=80, n_minor=40),
    "staggered torus": lambda: P.torus(n_major=80, n_minor=40, staggered=True),
    "holed torus": lambda: P.holed_torus(holes=2, n_major=80, n_minor=40),
}
#: CG iterations the surface Laplacians of these meshes may take at rtol 1e-12
MAX_ITERATIONS = 60


def _rel(x, y):
    return float(np.linalg.norm(x - y) / np.linalg.norm(y))


def _field(d, seed=0):
    """A tangent field with curl-free, divergence-free and harmonic parts of comparable size
    (a random field's harmonic part is 1e-3 of it: its relative error would measure the
    others' absolute one)."""
    rng = np.random.default_rng(seed)
    v = rng.standard_normal((len(d.F), 3))
    n = d._face_normals
    v -= np.einsum("ij,ij->i", v, n)[:, None] * n
    H = d.harmonic_basis()
    scale = np.sqrt(float(np.sum(d.weights[:, None] * v * v)))
    return v + scale * H.sum(axis=0)


@pytest.mark.parametrize("name,boundary", [("torus", "tangential"),
                                           ("staggered torus", "tangential"),
                                           ("holed torus", "tangential"),
                                           ("holed torus", "normal")])
def test_amg_decomposition_agrees_with_direct(name, boundary):
    V, F = MESHES[name]()
    direct = hodge.Decomposer(V, F, boundary=boundary)
    amg = hodge.Decomposer(V, F, backend="amg", boundary=boundary)
    v = _field(direct)
    rd, ra = direct.decompose(v), amg.decompose(v)
    assert ra.report.passed, ra.report
    for part in ("curl_free", "div_free", "harmonic"):
        ref = getattr(rd, part)
        assert np.linalg.norm(ref) > 0.05 * np.linalg.norm(v)
        assert _rel(getattr(ra, part), ref) < 1e-8, part
    for pot in ("f", "g"):              # the same minimum-norm (centred) potentials
        assert _rel(ra.potentials[pot], rd.potentials[pot]) < 1e-8, pot
    # the harmonic bases span the same space: |Q_d^T M Q_a| has singular values 1
    Hd = direct.harmonic_basis().reshape(len(direct.harmonic_basis()), -1)
    Ha = amg.harmonic_basis().reshape(len(Hd), -1)
    w = np.repeat(direct.weights, 3)
    s = np.linalg.svd((Hd * w) @ Ha.T, compute_uv=False)
    assert np.abs(s - 1).max() < 1e-8
    for solver in (amg._solver_V, amg._solver_E):
        f = solver.factor
        assert solver.backend == "amg" and isinstance(f, A.AMGFactor)
        assert f.levels >= 2                       # a real hierarchy, not one coarse solve
        assert 0 < solver.last_iterations <= MAX_ITERATIONS
        assert 0 < f.last_residual <= S.CONVERGENCE_SLACK * A.AMG_RTOL
        info = f.info()
        assert info["rtol"] == A.AMG_RTOL and info["nbytes"] > 0
        assert 1.0 < info["operator_complexity"] < 2.0
    assert direct._solver_V.last_iterations == 0     # direct factors: no iterations


def _laplacian():
    V, F = MESHES["torus"]()
    d = hodge.Decomposer(V, F)
    L = d.L_V.tocsc()
    return L[1:, 1:].tocsc()          # pinned: SPD


def test_block_right_hand_sides_and_zero_columns():
    L = _laplacian()
    n = L.shape[0]
    rng = np.random.default_rng(3)
    B = rng.standard_normal((n, 5))
    B[:, 2] = 0.0
    f = S.spd_factor(L, "amg")
    assert type(f) is A.AMGFactor and f.backend == "amg"
    X = f.solve(B)
    assert X.shape == B.shape and not X[:, 2].any()
    ref = S.spd_factor(L).solve(B)
    cols = [0, 1, 3, 4]
    assert _rel(X[:, cols], ref[:, cols]) < 1e-7
    res = np.linalg.norm(L @ X[:, cols] - B[:, cols], axis=0) / np.linalg.norm(B[:, cols],
                                                                                axis=0)
    assert res.max() <= S.CONVERGENCE_SLACK * A.AMG_RTOL
    assert f.last_column_iterations.shape == (5,) and f.last_column_iterations[2] == 0
    assert np.all(f.last_column_iterations[cols] > 0)
    assert np.allclose(f.last_column_residuals[cols], res, rtol=1e-3, atol=0)
    assert f.last_iterations == f.last_column_iterations.max()
    first = int(f.last_column_iterations[0])
    x = f.solve(B[:, 0])                            # a vector gives a vector
    assert x.shape == (n,) and _rel(x, X[:, 0]) < 1e-12
    assert f.solve(np.zeros(n)).tolist() == [0.0] * n
    assert f.last_iterations == 0 and f.last_residual == 0.0
    # another rtol is honoured
    g = A.AMGFactor(L, rtol=1e-6)
    g.solve(B[:, 0])
    assert g.last_residual <= S.CONVERGENCE_SLACK * 1e-6 and 0 < g.last_iterations < first


def test_non_convergence_raises_solver_error():
    L = _laplacian()
    b = np.random.default_rng(4).standard_normal(L.shape[0])
    f = A.AMGFactor(L, maxiter=3)
    with pytest.raises(SolverError, match="did not converge: 3 iterations") as exc:
        f.solve(b)
    assert exc.value.iterations == 3 and exc.value.residual > A.AMG_RTOL


def test_non_convergence_through_the_decomposer(monkeypatch):
    V, F = MESHES["torus"]()
    monkeypatch.setattr(A, "AMG_MAXITER", 2)
    d = hodge.Decomposer(V, F, backend="amg")
    # hodge.explicit re-labels solver failures as MeshConditionError (a ValueError) carrying
    # the solver's message; either way the AMG failure must surface, not a wrong result
    with pytest.raises((SolverError, ValueError), match="AMG-CG did not converge"):
        d.decompose(_field(hodge.Decomposer(V, F)))


def test_bad_input():
    L = _laplacian()
    with pytest.raises(ValueError, match="not symmetric"):
        A.AMGFactor(L + sp.triu(L, 1).tocsc() * 0.5)
    for bad in (0.0, 1.0, -1e-3, True, "1e-8"):
        with pytest.raises(ValueError, match="rtol"):
            A.AMGFactor(L, rtol=bad)
    for bad in (0, -5, 2.5, True):
        with pytest.raises(ValueError, match="maxiter"):
            A.AMGFactor(L, maxiter=bad)
    with pytest.raises(ValueError, match="right-hand side"):
        A.AMGFactor(L).solve(np.ones(3))


def test_input_matrix_not_modified():
    L = _laplacian()
    before = (L.data.copy(), L.indices.copy(), L.indptr.copy())
    f = A.AMGFactor(L)
    f.solve(np.ones((L.shape[0], 2)))
    for a, b in zip(before, (L.data, L.indices, L.indptr), strict=True):
        assert np.array_equal(a, b)


def test_registry_lists_amg_as_iterative_only():
    assert "amg" not in S.available_backends() and S.default_backend() != "amg"
    assert S.available_backends("spd", iterative=True)[-2:] == ["amg", "auto"]
    assert "amg" in S.registered_backends("spd")


def test_direct_memory_estimate_and_choice(monkeypatch):
    L = _laplacian()
    for backend in S.available_backends():
        est = A.estimate_direct_nbytes(L, backend)
        real = S.spd_factor(L, backend).nbytes
        assert real / 2 < est < 3 * real, backend     # the model errs on the high side
    est = A.estimate_direct_nbytes(L)
    assert A.choose_backend(L, est) == S.default_backend()
    assert A.choose_backend(L, est - 1) == "amg"
    assert A.choose_backend(L, est, direct="scipy") == "amg" or \
        A.estimate_direct_nbytes(L, "scipy") <= est
    with pytest.raises(ValueError, match="budget_bytes"):
        A.choose_backend(L, 0)
    with pytest.raises(ValueError, match="not available"):
        A.choose_backend(L, est, direct="amg-nowhere")
    with pytest.raises(ValueError, match="square"):
        A.estimate_direct_nbytes(np.eye(3))
    # the "auto" backend reads the budget from the environment
    monkeypatch.setenv(A.DIRECT_BUDGET_ENV, "1")
    assert A.direct_budget() == 1
    assert S.spd_factor(L, "auto").backend == "amg"
    V, F = MESHES["torus"]()
    d = hodge.Decomposer(V, F, backend="auto")
    assert d._solver_V.backend == "amg" and d._solver_E.backend == "amg"
    monkeypatch.setenv(A.DIRECT_BUDGET_ENV, "1e15")
    assert S.spd_factor(L, "auto").backend == S.default_backend()
    monkeypatch.setenv(A.DIRECT_BUDGET_ENV, "lots")
    with pytest.raises(ValueError, match=A.DIRECT_BUDGET_ENV):
        A.direct_budget()
    monkeypatch.delenv(A.DIRECT_BUDGET_ENV)
    assert 0 < A.direct_budget()


# ---------------------------------------------------------------- residual floor (issue 13)
def test_floor_stops_a_round_off_right_hand_side_and_keeps_real_ones():
    """With ``floor`` (the size before cancellation) CG stops at ``rtol * max(|b|, floor)``:
    a right-hand side at round-off is solved by x = 0 at once, a real one as before."""
    V, F = MESHES["torus"]()
    d = hodge.Decomposer(V, F)
    L = d._ops["L_V"][1:, 1:].tocsr()
    f = A.AMGFactor(L)
    rng = np.random.default_rng(1)
    b = rng.standard_normal(L.shape[0])
    tiny = 1e-14 * b
    keep = tiny.copy()
    x = f.solve(tiny, floor=np.linalg.norm(b))
    assert np.all(x == 0) and np.array_equal(tiny, keep)         # input not modified
    f.solve(tiny)                                                  # no floor: full CG
    assert f.last_iterations > 5
    xr = f.solve(b, floor=np.linalg.norm(b))
    assert np.linalg.norm(L @ xr - b) <= 10 * f.rtol * np.linalg.norm(b)


class _GradientInsteadAMG(hodge.Decomposer):
    """Broken: a gradient field in place of one harmonic field (AMG backend)."""

    def _build_harmonic_space(self):
        from dec.projection import HarmonicSpace

        s = super()._build_harmonic_space()
        B = np.asarray(s.basis).copy()
        B[:, 0] = self.G_V @ (self.V[:, 0] ** 2)
        return HarmonicSpace(B, s.expected_dim, s.expected_source, s.method, s.checks)


def test_certificate_with_the_floor_still_fails_on_a_gradient():
    V, F = MESHES["torus"]()
    bad = _GradientInsteadAMG(V, F, backend="amg").certificate
    assert not bad.passed and bad.found_dim == 1 and max(bad.range_residuals) > 0.5
    good = hodge.Decomposer(V, F, backend="amg").certificate
    ref = hodge.Decomposer(V, F).certificate
    assert good.passed and max(good.range_residuals) < 1e-8
    assert good.found_dim == ref.found_dim == 2

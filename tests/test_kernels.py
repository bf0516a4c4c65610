"""The compiled passes of dec.kernels against plain numpy/scipy, and the complement residual's
scale bound (OperatorRange.schur_weights)."""

import numpy as np
import pytest
import scipy.sparse as sp

from dec import kernels
from dec.projection import InnerProduct, OperatorRange

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is a dependency")


@pytest.mark.parametrize("index_dtype", [np.int32, np.int64])
def test_csr_times_block_is_the_sparse_product(index_dtype):
    rng = np.random.default_rng(0)
    A = sp.random(300, 200, density=0.05, format="csr", random_state=1)
    A.indices = A.indices.astype(index_dtype)
    A.indptr = A.indptr.astype(index_dtype)
    B = rng.standard_normal((200, 5))
    out = kernels.csr_times_block(A, B)
    np.testing.assert_allclose(out, A @ B, rtol=0, atol=1e-13 * np.abs(A @ B).max())
    again = np.full((300, 5), np.nan)                   # an output buffer is overwritten
    assert kernels.csr_times_block(A, B, again) is again
    np.testing.assert_array_equal(again, out)


def test_tangent_block_projects_onto_the_planes():
    rng = np.random.default_rng(2)
    m, k = 1000, 3
    N = rng.standard_normal((m, 3))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    fields = [rng.standard_normal((m, 3)) for _ in range(k)]
    fields[1] = fields[1].astype(np.float32)            # converted, not refused
    X = np.empty((3 * m, k))
    sq, nsq = kernels.tangent_block(fields, N, X)
    for j, v in enumerate(fields):
        v = np.asarray(v, dtype=np.float64)
        nv = np.einsum("ij,ij->i", v, N)
        np.testing.assert_allclose(X[:, j], (v - nv[:, None] * N).ravel(), rtol=0,
                                   atol=1e-14)
        np.testing.assert_allclose(sq[j], (v * v).sum(), rtol=1e-13)
        np.testing.assert_allclose(nsq[j], nv @ nv, rtol=1e-13)
    assert np.abs(np.einsum("ij,ij->i", X[:, 0].reshape(m, 3), N)).max() < 1e-14


def test_complement_rows_matches_numpy():
    rng = np.random.default_rng(3)
    n, q, k, d = 500, 80, 4, 2
    A = sp.random(n, q, density=0.04, format="csr", random_state=4)
    X, p = rng.standard_normal((n, k)), rng.standard_normal((q, k))
    Hd, c = rng.standard_normal((n, d)), rng.standard_normal((d, k))
    W = rng.random((n, 2))                     # [w, omega]
    P, Y, Hb = (np.empty((n, k)) for _ in range(3))
    sums, gap, cy = kernels.complement_rows(X, A, p, Hd, c, W, P, Y, Hb)
    np.testing.assert_allclose(P, A @ p, rtol=0, atol=1e-13)
    np.testing.assert_allclose(Hb, Hd @ c, rtol=0, atol=1e-13)
    np.testing.assert_allclose(Y, X - A @ p - Hd @ c, rtol=0, atol=1e-13)
    np.testing.assert_allclose(sums[0], (X ** 2).sum(axis=0), rtol=1e-12)
    np.testing.assert_allclose(sums[1:], W.T @ X ** 2, rtol=1e-12)
    np.testing.assert_allclose(cy, (W[:, :1] * Hd).T @ Y, rtol=0, atol=1e-11)
    assert np.all(gap >= 0) and np.all(gap <= 1e-28 * (X ** 2).sum(axis=0) + 1e-300)


def test_schur_weights_bound_the_absolute_product():
    """sum_t omega_t s_t^2 >= | |A^T M| |s| |^2 for any s, and within a small factor of it
    for random and for smooth s."""
    rng = np.random.default_rng(5)
    n, q = 400, 60
    A = sp.random(n, q, density=0.05, format="csr", random_state=6)
    w = rng.random(n) + 0.1
    rng_ = OperatorRange("r", A, solver=lambda N: None, inner=InnerProduct(w))
    omega = rng_.schur_weights
    absT = abs(rng_.adjoint)
    np.testing.assert_allclose(omega, absT.T @ (absT @ np.ones(n)), rtol=1e-13)
    for s in (rng.standard_normal(n), np.sin(np.linspace(0, 3, n)), np.ones(n)):
        exact = np.linalg.norm(absT @ np.abs(s))
        bound = np.sqrt(omega @ s ** 2)
        assert exact <= bound * (1 + 1e-12)
        assert bound <= 3.0 * exact


def test_kernels_from_two_threads_and_after_a_fork():
    """Concurrent calls from two threads (one gets the one-thread variant) and a forked
    child running a parallel kernel both work and give the sparse product."""
    import os
    import threading

    A = sp.random(2000, 700, density=0.01, format="csr", random_state=7)
    B = np.random.default_rng(8).standard_normal((700, 6))
    ref = A @ B
    errors = []

    def work():
        for _ in range(40):
            if np.abs(kernels.csr_times_block(A, B) - ref).max() > 1e-12:
                errors.append("wrong product")

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    if not hasattr(os, "fork"):
        return
    pid = os.fork()
    if pid == 0:                                   # the child: a parallel kernel, then exit
        ok = np.abs(kernels.csr_times_block(A, B) - ref).max() <= 1e-12
        os._exit(0 if ok else 3)
    _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0


def test_one_thread_variants_have_their_own_disk_cache():
    """numba's disk cache keys a function by its name and line, not by ``parallel``: the
    one-thread variants must not share the parallel ones' cache files."""
    for par, ser in ((kernels._complement_rows_jit, kernels._complement_rows_serial),
                     (kernels._csr_times_block_jit, kernels._csr_times_block_serial),
                     (kernels._tangent_block_jit, kernels._tangent_block_serial)):
        assert par.targetoptions.get("parallel") and not ser.targetoptions.get("parallel")
        assert par._cache._cache_file._index_name != ser._cache._cache_file._index_name


@pytest.mark.parametrize("parallel", [True, False])
def test_csr_combine_is_scipys_product_added(parallel):
    rng = np.random.default_rng(3)
    A = sp.random(400, 300, density=0.04, format="csr", random_state=4)
    B = rng.standard_normal((300, 6))
    C = rng.standard_normal((400, 6))
    out = kernels.csr_combine(A, B, C, -1.0, np.empty_like(C), parallel=parallel)
    # each row summed in A's order, then subtracted: scipy's numbers exactly
    np.testing.assert_array_equal(out, C - A @ B)
    inplace = C.copy()                                   # C may be out: out += s A B
    kernels.csr_combine(A, B, inplace, 2.5, inplace, parallel=parallel)
    np.testing.assert_allclose(inplace, C + 2.5 * (A @ B), rtol=0, atol=1e-13)


def test_compiled_product_needs_large_c_order_blocks():
    A = sp.random(2000, 2000, density=1e-3, format="csr", random_state=0)
    big = np.zeros((kernels.MIN_ENTRIES // 4 + 1, 4))
    assert kernels.compiled_product(A, big)
    assert not kernels.compiled_product(A, big[:, :3])            # too few columns
    assert not kernels.compiled_product(A, np.zeros((10, 8)))      # too few entries
    assert not kernels.compiled_product(A, np.asfortranarray(big))
    assert not kernels.compiled_product(A.tocsc(), big)
    assert not kernels.compiled_product(A, big.astype(np.float32))


def _spd_and_factor(n=300, seed=5):
    """An SPD matrix, a random symmetric permutation and the lower Cholesky factor of the
    permuted matrix as CSC (diagonal first in each column)."""
    rng = np.random.default_rng(seed)
    R = sp.random(n, n, density=0.02, random_state=seed)
    A = (R @ R.T + sp.eye(n) * 0.5).toarray()
    perm = rng.permutation(n).astype(np.int64)
    L = np.linalg.cholesky(A[np.ix_(perm, perm)])
    Lc = sp.csc_matrix(np.where(np.abs(L) > 0, L, 0.0))
    Lc.sort_indices()
    Lc.indptr = Lc.indptr.astype(np.int64)
    return A, Lc, perm


@pytest.mark.parametrize("parallel", [True, False])
@pytest.mark.parametrize("k", [1, 3, 8])
def test_llt_solve_solves_the_permuted_factorisation(parallel, k):
    A, L, perm = _spd_and_factor()
    B = np.random.default_rng(k).standard_normal((len(A), k))
    X = kernels.llt_solve(L, perm, B, parallel=parallel)
    np.testing.assert_allclose(A @ X, B, rtol=0, atol=1e-10 * np.abs(B).max())
    np.testing.assert_allclose(X, np.linalg.solve(A, B), rtol=1e-9, atol=1e-12)
    inplace = B.copy()                                   # out may be B itself
    work = np.full(kernels.llt_work_size(*B.shape), np.nan)
    kernels.llt_solve(L, perm, inplace, inplace, work, parallel=parallel)
    np.testing.assert_array_equal(inplace, X)


def test_csr_times_block_checks_shapes():
    A = sp.random(50, 40, density=0.1, format="csr", random_state=6)
    B = np.ones((40, 4))
    for bad_B, bad_out in ((np.ones((39, 4)), None), (np.ones(40), None),
                           (B, np.empty((50, 3))), (B, np.empty((49, 4)))):
        with pytest.raises(ValueError, match="csr_times_block"):
            kernels.csr_times_block(A, bad_B, bad_out)
    square = sp.random(40, 40, density=0.1, format="csr", random_state=7)
    with pytest.raises(ValueError, match="share memory"):
        kernels.csr_times_block(square, B, B)


@pytest.mark.parametrize("big", [False, True])
@pytest.mark.parametrize("k", [0, 1, 5])
def test_sparse_combine_every_form(big, k):
    """out = A X, C + A X, C - A X, out -= A X in place; through the compiled kernels for
    large blocks and scipy's otherwise (k = 0: a 1-D X), X never modified."""
    rng = np.random.default_rng(8)
    n = (kernels.MIN_ENTRIES // 4 + 7) if big else 300
    cols = () if k == 0 else (k,)
    r = rng.integers(0, n, 3 * n)
    A = sp.csr_matrix((rng.standard_normal(3 * n), (np.repeat(np.arange(n), 3), r)),
                      shape=(n, n))
    A.sum_duplicates()
    X = rng.standard_normal((n,) + cols)
    C = rng.standard_normal((n,) + cols)
    X0 = X.copy()
    AX = A @ X
    out = np.full_like(C, np.nan)
    assert kernels.sparse_combine(A, X, out) is out
    np.testing.assert_array_equal(out, AX)                 # the same sums in the same order
    np.testing.assert_array_equal(kernels.sparse_combine(A, X, out, C, subtract=True), C - AX)
    np.testing.assert_array_equal(kernels.sparse_combine(A, X, out, C), C + AX)
    inplace = C.copy()
    kernels.sparse_combine(A, X, inplace, inplace, subtract=True)
    np.testing.assert_allclose(inplace, C - AX, rtol=0, atol=1e-12 * np.abs(AX).max())
    np.testing.assert_array_equal(X, X0)
    with pytest.raises(ValueError, match="subtract needs C"):
        kernels.sparse_combine(A, X, out, subtract=True)
    plain = kernels.sparse_combine(A.tocsc(), X, np.empty_like(C), C, subtract=True)
    np.testing.assert_allclose(plain, C - AX, rtol=0, atol=1e-12 * np.abs(AX).max())

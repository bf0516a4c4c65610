"""Review of the compiled solves (dec.kernels.csr_combine / llt_solve, CholmodFactor.
compile_solves, BaseFactor.solve(out=), PSDSolver's refinement, dec.threads): edge cases
and misuse that the first tests did not cover."""

import multiprocessing
import threading

import numpy as np
import pytest
import scipy.sparse as sp
from test_solvers import DenseFactor

from dec import kernels, threads
from dec import solvers as S
from dec.solvers import PSDSolver

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not installed")


def _path_laplacian(n=40):
    e = np.ones(n)
    A = sp.diags([-e[:-1], 2 * e, -e[:-1]], [-1, 0, 1]).tolil()
    A[0, 0] = A[-1, -1] = 1.0
    return A.tocsr()


# ------------------------------------------------------------------ users' factors
class _OwnSolve(DenseFactor):
    """A user's backend that derives from BaseFactor but overrides ``solve(B)`` (a logging
    or caching wrapper): it takes no ``out=``."""

    calls = 0

    def solve(self, B):
        type(self).calls += 1
        return super().solve(B)


@pytest.fixture
def own_solve_backend():
    S.register_backend("review-own-solve", kind="spd", priority=10_000)(_OwnSolve)
    try:
        yield "review-own-solve"
    finally:
        S.unregister_backend("review-own-solve", kind="spd")


def test_psd_solver_with_a_factor_whose_solve_takes_no_out(own_solve_backend):
    # PSDSolver used to call factor.solve(b) only; a BaseFactor subclass with its own
    # solve(B) must keep working (before the fix: TypeError, unexpected keyword 'out')
    A = (_path_laplacian() + 0.5 * sp.eye(40)).tocsr()       # regular: one solution
    b = np.random.default_rng(0).standard_normal((A.shape[0], 3))
    solver = PSDSolver(A, backend=own_solve_backend)
    x = solver.solve(b)
    assert _OwnSolve.calls >= 1
    assert np.abs(A @ x - b).max() < 1e-10 * np.abs(b).max()
    ref = PSDSolver(A, backend="scipy").solve(b)
    assert np.abs(x - ref).max() < 1e-10


# ------------------------------------------------------------------ empty blocks
@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("shape", [(40, 0), (0,), (0, 3)])
def test_psd_solver_empty_right_hand_sides(compiled, shape):
    # no columns, or an empty matrix: an empty solution (before: "zero-size array to
    # reduction" / "cannot reshape array of size 0")
    A = _path_laplacian(shape[0]) if shape[0] else sp.csr_matrix((0, 0))
    solver = PSDSolver(A, compiled=compiled)
    b = np.zeros(shape)
    x = solver.solve(b)
    assert x.shape == shape
    out, work = np.full(shape, np.nan), np.full(shape, np.nan)
    assert solver.solve(b, out=out, work=work) is out


# ------------------------------------------------------------------ kernels' inputs
@needs_numba
def test_csr_combine_checks_shapes():
    # no bounds checks in the compiled loops: a mismatch read past the arrays (garbage or
    # a crash) instead of raising as scipy's product does
    rng = np.random.default_rng(1)
    A = sp.random(30, 20, density=0.2, format="csr", random_state=2)
    good = rng.standard_normal((20, 5))
    C = rng.standard_normal((30, 5))
    for B, C_, out in [(rng.standard_normal((19, 5)), C, np.empty((30, 5))),
                       (good, C, np.empty((31, 5))),
                       (good, rng.standard_normal((30, 4)), np.empty((30, 5))),
                       (good, C, np.empty((29, 5)))]:
        with pytest.raises(ValueError):
            kernels.csr_combine(A, B, C_, 1.0, out)


@needs_numba
def test_csr_combine_refuses_out_aliasing_b():
    # out = C + s A B written row by row: with out = B the rows read later are already
    # overwritten (silently wrong before)
    A = sp.random(25, 25, density=0.3, format="csr", random_state=3)
    B = np.random.default_rng(4).standard_normal((25, 6))
    with pytest.raises(ValueError):
        kernels.csr_combine(A, B, np.zeros_like(B), 1.0, B)


@needs_numba
def test_llt_solve_checks_shapes():
    rng = np.random.default_rng(5)
    n = 30
    M = sp.random(n, n, density=0.1, random_state=6)
    A = (M @ M.T + sp.eye(n)).tocsc()
    L = sp.csc_matrix(np.linalg.cholesky(A.toarray()))
    L.indptr = L.indptr.astype(np.int64)
    perm = np.arange(n, dtype=np.int64)
    B = rng.standard_normal((n, 4))
    x = kernels.llt_solve(L, perm, B)
    assert np.abs(A @ x - B).max() < 1e-10
    for args in [(L, perm, rng.standard_normal((n + 1, 4))),
                 (L, perm[:-1], B),
                 (L, perm, B, np.empty((n, 3)))]:
        with pytest.raises(ValueError):
            kernels.llt_solve(*args)


# ------------------------------------------------------------------ fork
def _child_threads_inside(q):
    import threadpoolctl

    try:
        with threadpoolctl.threadpool_limits(limits=2, user_api="blas"):
            with threads.solve_threads():
                ctl = threadpoolctl.ThreadpoolController().select(user_api="blas")
                q.put(max(lib.num_threads for lib in ctl.lib_controllers))
    except BaseException as exc:                # pragma: no cover - reported to the parent
        q.put(repr(exc))


def test_solve_threads_cap_holds_in_a_child_forked_during_a_solve(monkeypatch):
    # a child forked while another thread is inside solve_threads inherited the count of
    # solves in progress: its own solves never reached depth 0, so the cap was never set
    # there (and the user's threads never restored)
    threadpoolctl = pytest.importorskip("threadpoolctl")
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork")
    try:
        import sksparse.cholmod  # noqa: F401
    except ImportError:
        pass
    if not threadpoolctl.ThreadpoolController().select(user_api="blas").lib_controllers:
        pytest.skip("no BLAS library seen by threadpoolctl")
    monkeypatch.setenv("DEC_SOLVE_THREADS", "1")
    inside, leave = threading.Event(), threading.Event()

    def solving():
        with threads.solve_threads():
            inside.set()
            leave.wait(30)

    t = threading.Thread(target=solving)
    t.start()
    try:
        assert inside.wait(30)
        ctx = multiprocessing.get_context("fork")
        q = ctx.Queue()
        p = ctx.Process(target=_child_threads_inside, args=(q,))
        p.start()
        got = q.get(timeout=60)
        p.join(60)
    finally:
        leave.set()
        t.join(30)
    assert got == 1


# ------------------------------------------------------------------ compile_solves and threads
@needs_numba
def test_a_solve_while_compile_solves_runs_on_another_thread(monkeypatch):
    # compile_solves published the extracted factor (_compiled) before making the work
    # array's lock: a solve on another thread at that moment failed (AttributeError). The
    # other thread's solve is run at the moment compile_solves makes its lock.
    pytest.importorskip("sksparse.cholmod")
    A = (_path_laplacian(60) + 0.25 * sp.eye(60)).tocsc()
    f = S.spd_factor(A, "cholmod")
    b = np.random.default_rng(7).standard_normal((60, 3))
    real_lock = threading.Lock
    seen = []

    def lock_with_a_solve():
        if not seen:
            seen.append(None)
            seen[0] = f.solve(b)               # what another thread may do right now
        return real_lock()

    monkeypatch.setattr(S.threading, "Lock", lock_with_a_solve)
    assert f.compile_solves()
    monkeypatch.setattr(S.threading, "Lock", real_lock)
    assert seen and np.abs(A @ seen[0] - b).max() < 1e-10
    assert np.abs(A @ f.solve(b) - b).max() < 1e-10

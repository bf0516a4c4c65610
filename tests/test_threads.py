"""dec.threads.solve_threads: at most the cap of BLAS threads inside, the user's setting back
after (nested, concurrent, on an exception); DEC_SOLVE_THREADS overrides; CHOLMOD's solves
run inside it."""

import threading

import numpy as np
import pytest
import scipy.sparse as sp

from dec import threads

threadpoolctl = pytest.importorskip("threadpoolctl")


def _blas_threads():
    ctl = threadpoolctl.ThreadpoolController().select(user_api="blas")
    return [lib.num_threads for lib in ctl.lib_controllers]


@pytest.fixture
def two_threads(monkeypatch):
    """Every BLAS library at 2 threads for the test (the user's setting), restored after."""
    monkeypatch.delenv("DEC_SOLVE_THREADS", raising=False)
    try:                                  # CHOLMOD's BLAS loaded before the libraries are read
        import sksparse.cholmod  # noqa: F401
    except ImportError:
        pass
    ctl = threadpoolctl.ThreadpoolController()
    if not ctl.select(user_api="blas").lib_controllers:
        pytest.skip("no BLAS library visible to threadpoolctl")
    with ctl.limit(limits=2, user_api="blas"):
        assert set(_blas_threads()) == {2}
        yield


def test_capped_inside_restored_after(two_threads):
    with threads.solve_threads():
        assert set(_blas_threads()) == {1}
        with threads.solve_threads():                 # nested: still capped, and after it
            assert set(_blas_threads()) == {1}
        assert set(_blas_threads()) == {1}
    assert set(_blas_threads()) == {2}
    with pytest.raises(RuntimeError):                 # restored on an exception too
        with threads.solve_threads():
            raise RuntimeError
    assert set(_blas_threads()) == {2}


class _FakeBlas:
    """Stands in for threadpoolctl's controller: counts limits and restorations (threadpoolctl
    lets only one Python thread set OpenBLAS's threads, so the counting of concurrent uses
    is tested on its own)."""

    def __init__(self):
        self.threads, self.calls = 2, []
        self.lib_controllers = [self]

    @property
    def num_threads(self):
        return self.threads

    def limit(self, limits):
        self.calls.append(("limit", limits))
        saved, self.threads = self.threads, limits
        fake = self

        class _Limiter:
            def restore_original_limits(self):
                fake.calls.append(("restore", saved))
                fake.threads = saved

        return _Limiter()


def test_concurrent_uses_restore_the_users_setting(monkeypatch):
    # thread A enters, B enters, A leaves (B still inside: still capped), B leaves: restored,
    # with one limit and one restoration in all
    monkeypatch.delenv("DEC_SOLVE_THREADS", raising=False)
    fake = _FakeBlas()
    monkeypatch.setattr(threads, "_blas_controller", lambda: fake)
    a_in, b_in, a_out = threading.Event(), threading.Event(), threading.Event()
    seen = {}

    def a():
        with threads.solve_threads():
            a_in.set()
            b_in.wait(5)
        a_out.set()

    def b():
        a_in.wait(5)
        with threads.solve_threads():
            b_in.set()
            a_out.wait(5)
            seen["b after a left"] = fake.threads

    ts = [threading.Thread(target=f) for f in (a, b)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(10)
    assert seen["b after a left"] == 1
    assert fake.threads == 2
    assert fake.calls == [("limit", 1), ("restore", 2)]


def test_no_limit_when_already_within_the_cap(monkeypatch):
    monkeypatch.delenv("DEC_SOLVE_THREADS", raising=False)
    fake = _FakeBlas()
    fake.threads = 1
    monkeypatch.setattr(threads, "_blas_controller", lambda: fake)
    with threads.solve_threads():
        assert fake.threads == 1
    assert fake.calls == []


def test_environment_overrides(two_threads, monkeypatch):
    monkeypatch.setenv("DEC_SOLVE_THREADS", "none")
    assert threads.solve_thread_cap() is None
    with threads.solve_threads():
        assert set(_blas_threads()) == {2}
    monkeypatch.setenv("DEC_SOLVE_THREADS", "2")
    with threads.solve_threads():
        assert set(_blas_threads()) == {2}
    for bad in ("0", "-1", "two", ""):
        monkeypatch.setenv("DEC_SOLVE_THREADS", bad)
        with pytest.raises(ValueError, match="DEC_SOLVE_THREADS"):
            threads.solve_thread_cap()


def test_the_module_cap_can_be_lifted(two_threads, monkeypatch):
    monkeypatch.setattr(threads, "SOLVE_THREADS", None)
    with threads.solve_threads():
        assert set(_blas_threads()) == {2}


def test_cholmod_solves_run_capped(two_threads):
    pytest.importorskip("sksparse.cholmod")
    from dec.solvers import spd_factor

    n = 50
    A = sp.diags([-np.ones(n - 1), 2.5 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tocsc()
    fac = spd_factor(A, "cholmod")
    inner = fac._factor
    seen = []

    def recording(B):
        seen.append(set(_blas_threads()))
        return inner(B)

    fac._factor = recording
    b = np.arange(n, dtype=float)
    x = fac.solve(b)
    np.testing.assert_allclose(A @ x, b, rtol=0, atol=1e-12 * np.abs(b).max())
    assert seen == [{1}]
    assert set(_blas_threads()) == {2}

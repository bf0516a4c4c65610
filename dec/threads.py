r"""BLAS threads of the sparse direct solves.

A CHOLMOD solve with a block of right-hand sides runs one small triangular solve and one
small matrix product per supernode; with more than one BLAS thread each of them is handed to
the threads and taken back, and on this 2-core machine that costs more than it saves
(OpenBLAS's waiting threads show up as system time). Measured on the 1e6-tet wireframe band
of the implicit decomposition (65 sampled fields, 195 column solves with two factors of 40M
and 94M entries): the harmonic stage took 49.2 s with two BLAS threads everywhere, 43.0 s with
one everywhere and 40.7 s with one thread in the solves and two elsewhere; the numeric
factorisations themselves gain from the threads (9.8 s against 14.2 s for the two factors).
So :func:`solve_threads` caps the BLAS threads while a solve runs and leaves every other
BLAS call (factorisations, NumPy's products) as the user has it.

The cap is :data:`SOLVE_THREADS` (``None``: no cap); ``DEC_SOLVE_THREADS`` in the environment
overrides it (a positive integer, or ``none``). Threads are counted process-wide by the BLAS
libraries, so nested and concurrent solves are counted here: the user's setting is restored
when the last one ends. threadpoolctl lets one Python thread at a time set the threads of a
pthreads OpenBLAS (the first that does, while it lives): solves on other threads then keep
the user's setting, which changes their speed, never their results. Without
:mod:`threadpoolctl` (or with no BLAS library loaded) nothing changes.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager

from dec._scoped import CountedSetting

__all__ = ["SOLVE_THREADS", "solve_thread_cap", "solve_threads"]

#: Most BLAS threads a sparse direct solve runs with (None: as many as the user's setting).
SOLVE_THREADS: int | None = 1

_controller = None
_modules = 0


def solve_thread_cap() -> int | None:
    """The cap in force: ``DEC_SOLVE_THREADS`` when set (``none`` for no cap), else
    :data:`SOLVE_THREADS`.

    Raises
    ------
    ValueError
        ``DEC_SOLVE_THREADS`` is neither a positive integer nor ``none``.
    """
    raw = os.environ.get("DEC_SOLVE_THREADS")
    if raw is None:
        return SOLVE_THREADS
    if raw.strip().lower() == "none":
        return None
    try:
        cap = int(raw)
    except ValueError:
        cap = 0
    if cap < 1:
        raise ValueError(f"DEC_SOLVE_THREADS must be a positive integer or 'none', got {raw!r}")
    return cap


def _blas_controller():
    """The threadpoolctl controller of the loaded BLAS libraries (None without
    threadpoolctl), kept while no module was imported since it was made (a scan of the
    loaded libraries costs 2.5 ms, a limit and its restoration 10 us; CHOLMOD's BLAS comes
    with scikit-sparse, after NumPy's)."""
    global _controller, _modules
    if _controller is None or len(sys.modules) != _modules:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:                               # pragma: no cover
            return None
        _controller = ThreadpoolController().select(user_api="blas")
        _modules = len(sys.modules)
    return _controller


def _cap_threads():
    """Apply the cap (the token: threadpoolctl's limiter, None when nothing is above it)."""
    cap = solve_thread_cap()
    blas = _blas_controller()
    if cap is None or blas is None or not any(lib.num_threads > cap
                                              for lib in blas.lib_controllers):
        return None
    return blas.limit(limits=cap)


_setting = CountedSetting(_cap_threads, lambda limiter: limiter.restore_original_limits())


@contextmanager
def solve_threads():
    """At most :func:`solve_thread_cap` BLAS threads inside the block (restored after, on an
    exception too; nested and concurrent uses share one cap:
    :class:`dec._scoped.CountedSetting`)."""
    if solve_thread_cap() is None:
        yield
        return
    with _setting.scope():
        yield

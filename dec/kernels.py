r"""Compiled fused passes over blocks of fields (numba), for the many-field path of the core.

A block of ``k`` fields is an ``(n, k)`` C-order array. In numpy each step of the complement
decomposition (``P = A p``, ``h = H c``, ``y = x - P - h``, the sums of the checks) is a pass
over the whole block at about 1 ns per entry and operation, with fresh temporaries; at 1e6
faces and 8 fields that was about 0.1 s per field. Here the same arithmetic is one pass over
the rows, every quantity of a row computed from registers, in parallel over row blocks
(:data:`ROWS`), each block's sums kept apart and added in block order, so results do not
depend on the number of threads. The order of every floating-point operation is that of the
numpy path (:func:`dec.projection._complement_pass`), so both give the same numbers to
round-off (``fastmath`` is off).

:data:`AVAILABLE` is False when numba cannot be imported; the core then uses its numpy path.

Threads and processes: numba's ``forksafe`` choice of threading layer is asked for (unless
``NUMBA_THREADING_LAYER`` is set): TBB when it is installed, else numba's own ``workqueue``
(here), because numba's default picks GNU OpenMP where libgomp is installed, and that kills a
forked child that runs a parallel kernel (Python's ``multiprocessing`` forks on Linux). The
workqueue must not be entered by two threads at once, so one thread at a time runs the
parallel variants and any other thread meanwhile runs the one-thread ones (same arithmetic,
same results).
"""

from __future__ import annotations

import importlib.util
import os
import threading
import types
from contextlib import contextmanager

import numpy as np

__all__ = ["AVAILABLE", "MIN_COLUMNS", "MIN_ENTRIES", "ROWS", "compiled_product", "complement_rows",
           "csr_combine", "csr_times_block", "llt_solve", "llt_work_size", "sparse_combine",
           "tangent_block"]

#: Entries of a block from which :func:`dec.projection.sparse_times` uses the compiled
#: product: smaller products (the certificate's few columns on a small mesh) stay in scipy
#: and do not load numba (loading the cached kernels costs about 0.2-0.5 s per process,
#: compiling them once per installation about 20 s).
MIN_ENTRIES = 1 << 20
#: ... and of at least this many columns (a genus-1 certificate's two columns stay in scipy:
#: loading numba costs about 0.2 GB of memory, which the 1e7-face single-field run, at 16 GB,
#: does not have).
MIN_COLUMNS = 4

#: Rows per parallel block (its sums are kept apart, then added in order).
ROWS = 1 << 14
#: Faces per sub-block of :func:`tangent_block`.
SUB = 256

#: Whether numba is installed (it is imported on the first compiled call, not with
#: :mod:`dec`: 0.16 s and 50 MB that single decompositions do not need).
AVAILABLE = importlib.util.find_spec("numba") is not None
numba = None            # the module once loaded (the kernels' bodies refer to numba.prange)
_load_lock = threading.RLock()
_dispatchers: dict = {}

#: One thread at a time runs the parallel variants; another thread meanwhile runs the
#: one-thread ones (a Dask worker's threads, the pipeline of decompose_many).
_parallel_slot = threading.Lock()


def _numba():
    """Import numba (once) and choose its threading layer."""
    global numba
    with _load_lock:
        if numba is None:
            import numba as nb

            if "NUMBA_THREADING_LAYER" not in os.environ:
                # TBB if installed, else numba's workqueue: its default would pick GNU
                # OpenMP where libgomp is installed, which kills a forked child that runs a
                # parallel kernel (multiprocessing's default start method on Linux, the
                # fuzz tests' isolation). The workqueue must not be entered from two
                # threads at once: _parallel_slot.
                nb.config.THREADING_LAYER = "forksafe"
            numba = nb
        return numba


def _kernel(fn, parallel: bool):
    """The numba dispatcher of ``fn`` (made on first use)."""
    key = (fn.__name__, parallel)
    with _load_lock:
        if key not in _dispatchers:
            _dispatchers[key] = _jit(fn, parallel)
        return _dispatchers[key]


def _jit(fn, parallel: bool = True):
    nb = _numba()
    if not parallel:
        # a renamed copy: numba's disk cache is keyed by the function's name and line, not
        # by the parallel flag, so the one-thread variant would load the parallel code
        name = fn.__name__ + "_one_thread"
        code = fn.__code__.replace(co_name=name)      # co_qualname: Python 3.11+ only
        fn = types.FunctionType(code, fn.__globals__, name, fn.__defaults__, fn.__closure__)
        fn.__qualname__ = name
    return nb.njit(parallel=parallel, cache=True, fastmath=False, nogil=True)(fn)


def _complement_rows(X, indptr, indices, data, p, Hd, coeffs, W, P, Y, Hb):
    n, k = X.shape
    d = coeffs.shape[0]
    nw = W.shape[1]
    nblk = (n + ROWS - 1) // ROWS
    sums = np.zeros((nblk, nw + 1, k))
    gaps = np.zeros((nblk, k))
    cys = np.zeros((nblk, d, k))
    for b in numba.prange(nblk):
        lo = b * ROWS
        hi = min(n, lo + ROWS)
        acc = np.empty(k)
        hrow = np.empty(k)
        ls = np.zeros((nw + 1, k))      # this block's sums (row 0: |x|^2, then W^T x^2)
        lg = np.zeros(k)
        lc = np.zeros((d, k))
        hw = np.empty(d)
        for i in range(lo, hi):
            acc[:] = 0.0
            for q in range(indptr[i], indptr[i + 1]):
                col = indices[q]
                a = data[q]
                for j in range(k):
                    acc[j] += a * p[col, j]
            hrow[:] = 0.0
            wi = W[i, 0]
            for e in range(d):
                he = Hd[i, e]
                hw[e] = wi * he          # (M H)_ie: H^T M y without a stored M H
                for j in range(k):
                    hrow[j] += he * coeffs[e, j]
            for j in range(k):
                x = X[i, j]
                h = hrow[j]
                t = x - acc[j]
                y = t - h
                P[i, j] = acc[j]
                Y[i, j] = y
                Hb[i, j] = h
                g = (t - y) - h
                lg[j] += g * g
                x2 = x * x
                ls[0, j] += x2
                for c in range(nw):
                    ls[c + 1, j] += W[i, c] * x2
                for e in range(d):
                    lc[e, j] += hw[e] * y
        sums[b] = ls
        gaps[b] = lg
        cys[b] = lc
    tot = np.zeros((nw + 1, k))
    gap = np.zeros(k)
    cy = np.zeros((d, k))
    for b in range(nblk):           # in block order: independent of the thread count
        tot += sums[b]
        gap += gaps[b]
        cy += cys[b]
    return tot, gap, cy


def _csr_times_block(indptr, indices, data, B, out):
    n = out.shape[0]
    k = out.shape[1]
    for i in numba.prange(n):
        for j in range(k):
            out[i, j] = 0.0
        for q in range(indptr[i], indptr[i + 1]):
            col = indices[q]
            a = data[q]
            for j in range(k):
                out[i, j] += a * B[col, j]
    return out


def _csr_combine(indptr, indices, data, B, C, out, s):
    n = out.shape[0]
    k = out.shape[1]
    nblk = (n + ROWS - 1) // ROWS
    for b in numba.prange(nblk):
        acc = np.empty(k)               # one row's product, made once per block of rows
        for i in range(b * ROWS, min(n, (b + 1) * ROWS)):
            acc[:] = 0.0
            for q in range(indptr[i], indptr[i + 1]):
                col = indices[q]
                a = data[q]
                for j in range(k):
                    acc[j] += a * B[col, j]
            for j in range(k):
                out[i, j] = C[i, j] + s * acc[j]
    return out


def _tangent_block(V, N, X):
    k = len(V)
    m = N.shape[0]
    nblk = (m + ROWS - 1) // ROWS
    sq = np.zeros((nblk, k))
    nsq = np.zeros((nblk, k))
    for b in numba.prange(nblk):
        lo = b * ROWS
        hi = min(m, lo + ROWS)
        s = np.zeros(k)
        ns = np.zeros(k)
        # sub-blocks of SUB faces: their rows of X (SUB * 3 * k values) stay in L1 while
        # each field writes its column
        for lo2 in range(lo, hi, SUB):
            hi2 = min(hi, lo2 + SUB)
            for j in range(k):
                v = V[j]
                sj = 0.0
                nj = 0.0
                for t in range(lo2, hi2):
                    n0, n1, n2 = N[t, 0], N[t, 1], N[t, 2]
                    v0, v1, v2 = v[t, 0], v[t, 1], v[t, 2]
                    nv = (v0 * n0 + v1 * n1) + v2 * n2
                    sj += (v0 * v0 + v1 * v1) + v2 * v2
                    nj += nv * nv
                    X[3 * t, j] = v0 - nv * n0
                    X[3 * t + 1, j] = v1 - nv * n1
                    X[3 * t + 2, j] = v2 - nv * n2
                s[j] += sj
                ns[j] += nj
        sq[b] = s
        nsq[b] = ns
    tot = np.zeros(k)
    ntot = np.zeros(k)
    for b in range(nblk):
        tot += sq[b]
        ntot += nsq[b]
    return tot, ntot


def _llt_solve(indptr, indices, data, perm, B, out, work, nslab):
    n = B.shape[0]
    w = B.shape[1]
    ws = work.shape[2]
    for s in numba.prange(nslab):
        c0 = s * ws
        m = min(w, c0 + ws) - c0
        if m <= 0:
            continue
        # this slab's columns, rows in the factor's order, contiguous: the solves below
        # read and write whole rows of the slab
        X = work[s]
        for j in range(n):
            pj = perm[j]
            for c in range(m):
                X[j, c] = B[pj, c0 + c]
        if m == 1:                              # one column: the same loops, scalar
            for j in range(n):
                p0 = indptr[j]
                xj = X[j, 0] / data[p0]
                X[j, 0] = xj
                for q in range(p0 + 1, indptr[j + 1]):
                    X[indices[q], 0] -= data[q] * xj
            for j in range(n - 1, -1, -1):
                p0 = indptr[j]
                acc = X[j, 0]
                for q in range(p0 + 1, indptr[j + 1]):
                    acc -= data[q] * X[indices[q], 0]
                X[j, 0] = acc / data[p0]
            for j in range(n):
                out[perm[j], c0] = X[j, 0]
            continue
        for j in range(n):                      # L y = b, by columns of L (diagonal first)
            p0 = indptr[j]
            d = data[p0]
            for c in range(m):
                X[j, c] /= d
            for q in range(p0 + 1, indptr[j + 1]):
                i = indices[q]
                a = data[q]
                for c in range(m):
                    X[i, c] -= a * X[j, c]
        for j in range(n - 1, -1, -1):          # L^T x = y, by rows of L^T
            p0 = indptr[j]
            for q in range(p0 + 1, indptr[j + 1]):
                i = indices[q]
                a = data[q]
                for c in range(m):
                    X[j, c] -= a * X[i, c]
            d = data[p0]
            for c in range(m):
                X[j, c] /= d
        for j in range(n):
            pj = perm[j]
            for c in range(m):
                out[pj, c0 + c] = X[j, c]
    return out


_KERNELS = {"_complement_rows": _complement_rows, "_csr_times_block": _csr_times_block,
            "_csr_combine": _csr_combine, "_llt_solve": _llt_solve,
            "_tangent_block": _tangent_block}


def __getattr__(name: str):
    """``_<kernel>_jit`` / ``_<kernel>_serial``: the parallel and one-thread dispatchers
    (one-thread variants are compiled from renamed copies: numba's disk cache is keyed by
    the function's name and line, not by the parallel flag)."""
    for suffix, parallel in (("_jit", True), ("_serial", False)):
        base = name[: -len(suffix)]
        if name.endswith(suffix) and base in _KERNELS:
            return _kernel(_KERNELS[base], parallel)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@contextmanager
def _variant(fn, parallel: bool):
    """The parallel dispatcher of ``fn`` if asked for and no other thread runs a parallel
    kernel now, else the one-thread one."""
    if parallel and _parallel_slot.acquire(blocking=False):
        try:
            yield _kernel(fn, True)
        finally:
            _parallel_slot.release()
    else:
        yield _kernel(fn, False)


def complement_rows(X, A, p, Hd, coeffs, W, P, Y, Hb, parallel: bool = True):
    r"""One pass over the rows of the block ``X`` (``(n, k)``): ``P = A p`` (``A`` CSR
    ``(n, q)``, ``p`` ``(q, k)``), ``h = Hd c`` into ``Hb``, ``y = (x - P) - h`` into ``Y``;
    returns, per column, ``[|x|^2; W^T x^2]`` (``W`` ``(n, c)``, its first column the
    diagonal ``w`` of M), ``|((x - P) - y) - h|^2`` and ``Hd^T M y`` (``(d, k)``). ``P``,
    ``Y``, ``Hb`` are written in place; ``parallel=False``: on the calling thread only."""
    with _variant(_complement_rows, parallel) as fn:
        return fn(X, A.indptr, A.indices, A.data, p, Hd, coeffs, W, P, Y, Hb)


def csr_times_block(A, B, out=None, parallel: bool = True) -> np.ndarray:
    """``A @ B`` for CSR ``A`` ``(n, q)`` and a C-order block ``B`` ``(q, k)``, into ``out``
    (made if None), rows in parallel (scipy's product is one thread) unless
    ``parallel=False``."""
    # the loops do not check bounds: a mismatch would read or write past the arrays
    if B.ndim != 2 or B.shape[0] != A.shape[1] or (
            out is not None and (out.ndim != 2 or out.shape != (A.shape[0], B.shape[1]))):
        raise ValueError(f"csr_times_block: A {A.shape}, B {B.shape}"
                         f"{'' if out is None else f', out {out.shape}'} do not match")
    if out is None:
        out = np.empty((A.shape[0], B.shape[1]))
    elif np.may_share_memory(out, B) and np.shares_memory(out, B):
        raise ValueError("csr_times_block: out must not share memory with B")
    with _variant(_csr_times_block, parallel) as fn:
        return fn(A.indptr, A.indices, A.data, B, out)


def compiled_product(A, *blocks) -> bool:
    """Whether a product of the CSR ``A`` with these blocks is worth the compiled kernels:
    numba installed, ``A`` CSR float64 in canonical form, every block a C-order float64
    ``(n, k)`` array of at least :data:`MIN_COLUMNS` columns and :data:`MIN_ENTRIES`
    entries."""
    import scipy.sparse as sp

    if not (AVAILABLE and sp.isspmatrix_csr(A) and A.dtype == np.float64
            and A.has_canonical_format):
        return False
    return all(isinstance(B, np.ndarray) and B.ndim == 2 and B.dtype == np.float64
               and B.flags.c_contiguous and B.shape[1] >= MIN_COLUMNS
               and B.size >= MIN_ENTRIES for B in blocks)


def csr_combine(A, B, C, s: float, out, parallel: bool = True) -> np.ndarray:
    """``out = C + s (A @ B)`` for CSR ``A`` ``(n, q)`` and C-order blocks ``B`` ``(q, k)``,
    ``C`` and ``out`` ``(n, k)`` (``C`` may be ``out``: ``out += s A B`` in place), rows in
    parallel unless ``parallel=False``; no ``A @ B`` temporary. Each row's product is summed
    in the order of ``A``'s entries, as scipy's kernel does, then added to ``C``."""
    # the loops do not check bounds: a mismatch would read or write past the arrays; and
    # out must not be B (its rows are read after earlier rows of out are written)
    n, q = A.shape
    if not (B.ndim == C.ndim == out.ndim == 2 and B.shape[0] == q
            and C.shape == out.shape == (n, B.shape[1])):
        raise ValueError(f"csr_combine: A {A.shape}, B {B.shape}, C {C.shape}, out "
                         f"{out.shape} do not match (out = C + s A B)")
    if np.may_share_memory(out, B) and np.shares_memory(out, B):
        raise ValueError("csr_combine: out must not share memory with B")
    with _variant(_csr_combine, parallel) as fn:
        return fn(A.indptr, A.indices, A.data, B, C, out, float(s))


def sparse_combine(A, X, out, C=None, subtract: bool = False) -> np.ndarray:
    r"""``out = C + A X`` (``C - A X`` with ``subtract``; ``C`` None: ``out = A X``; ``C``
    may be ``out`` itself) for a sparse ``A`` and ``X`` ``(q,)`` or ``(q, k)``, without an
    ``A X`` temporary; returns ``out``. Large blocks (:func:`compiled_product`) go through
    the compiled kernels, rows in parallel; otherwise scipy's CSR kernel accumulates into
    ``out``, each row summed in ``A``'s order either way; the plain expression where neither
    applies (another format or dtype). ``X`` is never modified."""
    if C is None:
        if subtract:
            raise ValueError("sparse_combine: subtract needs C (out = C - A X)")
        if compiled_product(A, X, out):
            return csr_times_block(A, X, out)
    if C is not None and compiled_product(A, X, C, out):
        return csr_combine(A, X, C, -1.0 if subtract else 1.0, out)
    import scipy.sparse as sp

    try:
        from scipy.sparse import _sparsetools
    except ImportError:                                   # pragma: no cover
        _sparsetools = None
    shape = (A.shape[0],) + X.shape[1:]
    if (_sparsetools is None or not sp.isspmatrix_csr(A) or X.ndim not in (1, 2)
            or not A.dtype == X.dtype == out.dtype == np.float64
            or A.indptr.dtype != A.indices.dtype or X.shape[0] != A.shape[1]
            or out.shape != shape or not (X.flags.c_contiguous and out.flags.c_contiguous)
            or (C is not None and C is not out and np.shares_memory(C, out))):
        AX = A @ X
        if C is None:
            np.copyto(out, AX)
        else:
            (np.subtract if subtract else np.add)(C, AX, out=out)
        return out
    inplace = C is out
    if inplace and subtract:
        np.negative(out, out=out)   # -(-out + A X): the sums of out - A X, negation is exact
    elif not inplace:
        out.fill(0.0)
    if X.ndim == 1:
        _sparsetools.csr_matvec(A.shape[0], A.shape[1], A.indptr, A.indices, A.data, X, out)
    else:
        _sparsetools.csr_matvecs(A.shape[0], A.shape[1], X.shape[1], A.indptr, A.indices,
                                 A.data, X.ravel(), out.ravel())
    if inplace and subtract:
        np.negative(out, out=out)
    elif not inplace and C is not None:
        (np.subtract if subtract else np.add)(C, out, out=out)
    return out


def tangent_block(fields, N, X, parallel: bool = True):
    r"""``X[3t + i, j] = (v_j - (v_j \cdot n_t) n_t)_i`` for the ``(m, 3)`` fields ``v_j``
    (a sequence, each read once where it is: C-order float64 arrays are not copied) and unit
    normals ``N`` ``(m, 3)``; returns each field's :math:`\sum |v|^2` and
    :math:`\sum (v \cdot n)^2`."""
    from numba.typed import List

    V = List()
    for v in fields:
        V.append(np.ascontiguousarray(v, dtype=np.float64))
    with _variant(_tangent_block, parallel) as fn:
        return fn(V, N, X)


def _slabs(n: int, k: int, threads: int) -> tuple[int, int, int]:
    """``(slabs, width, entries)`` of the work array for an ``(n, k)`` block on ``threads``
    threads: one slab per thread (at most ``k``), ``k`` rounded up to a multiple of them."""
    slabs = max(1, min(threads, k))
    width = (k + slabs - 1) // slabs
    return slabs, width, n * slabs * width


def llt_work_size(n: int, k: int) -> int:
    """Entries of the ``work`` array :func:`llt_solve` needs for an ``(n, k)`` block with up
    to numba's number of threads."""
    return _slabs(n, k, int(_numba().get_num_threads()))[2]


def llt_solve(L, perm, B, out=None, work=None, parallel: bool = True) -> np.ndarray:
    r""":math:`x = A^{-1} b` for each column of ``B`` (``(n, k)``, C order) from a Cholesky
    factor :math:`A_{pp} = L L^T` of ``A[perm][:, perm]`` (``L`` lower triangular CSC, each
    column's diagonal entry first, 64-bit ``indptr``): gather :math:`y = b_p`, solve
    :math:`L z = y` by columns and :math:`L^T u = z` by rows, scatter :math:`x_p = u`.

    The columns are split into one contiguous slab per thread (``parallel``, unless another
    thread runs a parallel kernel now); ``work`` (float64, at least :func:`llt_work_size`
    entries; made if None or smaller) holds the slabs. ``out`` (made if None) may be ``B``:
    each slab reads its columns of ``B`` before it writes them. Measured on the 94M-entry
    factor of ``L_F`` at 1e6 tets (2 threads): 0.69 s for one column (CHOLMOD 0.25 s), 0.12
    s per column for 8, 0.037 s per column for 65 (CHOLMOD 0.12 s per column from 8 on)."""
    if B.ndim != 2:
        raise ValueError(f"llt_solve: B must be 2-D (n, k), got shape {B.shape}")
    n, k = B.shape
    # the loops do not check bounds: a mismatch would read or write past the arrays
    if L.shape != (n, n) or perm.shape != (n,) or (
            n and not (0 <= int(perm.min()) and int(perm.max()) < n)):
        raise ValueError(f"llt_solve: L {L.shape}, perm {perm.shape} (a permutation of "
                         f"range(n)) and B {B.shape} do not match")
    if out is None:
        out = np.empty((n, k))
    elif out.shape != (n, k):
        raise ValueError(f"llt_solve: out has shape {out.shape}, B {B.shape}")
    with _variant(_llt_solve, parallel) as fn:
        threads = 1
        if parallel and fn is _kernel(_llt_solve, True):
            threads = int(_numba().get_num_threads())
        slabs, ws, need = _slabs(n, k, threads)
        if work is None or work.size < need or work.dtype != np.float64:
            work = np.empty(need)
        slab = work.reshape(-1)[:need].reshape(slabs, n, ws)
        return fn(L.indptr, L.indices, L.data, perm, B, out, slab, slabs)

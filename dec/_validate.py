"""Input validation shared by every public function.

Messages say what was expected, what came, and how to fix it. No ``assert`` on user input.
"""

from __future__ import annotations

import numpy as np


def as_index_array(a, name: str, *, width: int | None = None, min_width: int = 1) -> np.ndarray:
    """Return a read-only int64 copy of a 2D index array, checked for shape and dtype."""
    arr = np.asarray(a)
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
        if np.issubdtype(arr.dtype, np.floating) and arr.size and np.all(np.isfinite(arr)) \
                and np.all(arr == np.round(arr)):
            raise ValueError(
                f"{name} must be an integer array, got dtype {arr.dtype} (integral values); "
                f"convert with {name}.astype(np.int64)")
        raise ValueError(f"{name} must be an integer array, got dtype {arr.dtype}")
    if arr.ndim != 2:
        raise ValueError(f"{name} must be 2D (m, k+1), got shape {arr.shape}")
    if width is not None and arr.shape[1] != width:
        raise ValueError(f"{name} must have {width} columns, got shape {arr.shape}")
    if arr.shape[1] < min_width:
        raise ValueError(f"{name} must have at least {min_width} column(s), got shape {arr.shape}")
    out = np.array(arr, dtype=np.int64, copy=True)
    if out.size and out.min() < 0:
        row = int(np.nonzero((out < 0).any(axis=1))[0][0])
        raise ValueError(f"{name} has a negative vertex index in row {row}: {out[row].tolist()}")
    out.setflags(write=False)
    return out


def as_points(a, name: str = "V", *, dim: int | None = None) -> np.ndarray:
    """Return a read-only float64 copy of an (n, d) coordinate array, finite."""
    arr = np.asarray(a)
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)) \
            or arr.dtype == bool:
        raise ValueError(f"{name} must be a real array, got dtype {arr.dtype}")
    if arr.ndim != 2:
        raise ValueError(f"{name} must be 2D (n, d), got shape {arr.shape}")
    if dim is not None and arr.shape[1] != dim:
        raise ValueError(f"{name} must have {dim} columns, got shape {arr.shape}")
    out = np.array(arr, dtype=np.float64, copy=True)
    bad = ~np.isfinite(out).all(axis=1)
    if bad.any():
        row = int(np.nonzero(bad)[0][0])
        raise ValueError(f"{name} has {int(bad.sum())} row(s) with NaN or inf; first is row {row}: "
                         f"{out[row].tolist()}")
    out.setflags(write=False)
    return out


def as_values(a, name: str, rows: int) -> np.ndarray:
    """Return a read-only float64 copy of cochain values with ``rows`` rows, finite."""
    arr = np.asarray(a)
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.floating)
                                 or np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"{name} must be a real array, got dtype {arr.dtype}")
    if arr.ndim not in (1, 2) or arr.shape[0] != rows:
        raise ValueError(f"{name} must have shape ({rows},) or ({rows}, c), got {arr.shape}")
    out = np.array(arr, dtype=np.float64, copy=True)
    if not np.isfinite(out).all():
        raise ValueError(f"{name} contains NaN or inf")
    out.setflags(write=False)
    return out


def as_int(name: str, value, lo: int, hi: int | None = None, *, why: str = "") -> int:
    """Return ``value`` as a Python int in ``[lo, hi]`` (``hi`` None: no upper bound)."""
    import operator

    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be an integer, got bool {value!r}")
    try:
        out = operator.index(value)
    except TypeError:
        raise ValueError(f"{name} must be an integer, got {type(value).__name__} "
                         f"{value!r}") from None
    if out < lo or (hi is not None and out > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        extra = f" ({why})" if why else ""
        raise ValueError(f"{name} must be an integer {rng}{extra}, got {out}")
    return out


def as_real(name: str, value, *, positive: bool = False, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float (``> 0``, or ``>= 0`` with ``allow_zero``, when
    ``positive``)."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a real number, got bool {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if positive and (out < 0 or (out == 0 and not allow_zero)):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return out

"""Input validation shared by every public function.

Messages say what was expected, what came, and how to fix it. No ``assert`` on user input.
"""

from __future__ import annotations

import numpy as np


def as_index_array(a, name: str, *, width: int | None = None, min_width: int = 1) -> np.ndarray:
    """Return a read-only int64 copy of a 2D index array, checked for shape and dtype.

    Entries must fit in int64. Integers beyond it (Python ints, or uint64 values >= 2**63,
    which numpy would otherwise turn into float64 or wrap to negative numbers) are refused
    with a message naming the first one.
    """
    arr = _exact_integers(a, name)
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


_INT64_MAX = int(np.iinfo(np.int64).max)


def _exact_integers(a, name: str) -> np.ndarray:
    """``np.asarray(a)``, except that integers numpy cannot hold exactly in int64 are caught.

    ``np.asarray([[0, 2**63]])`` is float64 (precision lost), ``[[0, 2**64]]`` is an object
    array, and a uint64 array above ``2**63 - 1`` would wrap on conversion to int64. An input
    made only of integers that all fit in int64 comes back as int64; one with an integer
    outside int64 raises ``ValueError``; anything else is returned as numpy made it (the
    caller's dtype checks then apply). The element loop runs only for object arrays and for
    non-array input that numpy made floating (never for an integer ndarray).
    """
    arr = np.asarray(a)
    if arr.dtype.kind == "u" and arr.size and int(arr.max()) > _INT64_MAX:
        flat = int(np.argmax(arr.reshape(-1) > _INT64_MAX))
        raise ValueError(f"{name} has an integer outside the int64 range: "
                         f"{int(arr.reshape(-1)[flat])} (entries must be in [0, 2**63 - 1])")
    if arr.dtype == object or (arr.dtype.kind == "f" and not isinstance(a, np.ndarray)):
        try:
            obj = np.asarray(a, dtype=object)
        except (TypeError, ValueError):  # pragma: no cover - numpy accepted it above
            return arr
        flat = obj.reshape(-1)
        if not flat.size or not all(isinstance(x, (int, np.integer))
                                    and not isinstance(x, (bool, np.bool_)) for x in flat):
            return arr
        big = next((int(x) for x in flat if not -_INT64_MAX - 1 <= int(x) <= _INT64_MAX), None)
        if big is not None:
            raise ValueError(f"{name} has an integer outside the int64 range: {big} "
                             "(entries must be in [0, 2**63 - 1])")
        arr = np.array([int(x) for x in flat], dtype=np.int64).reshape(obj.shape)
    return arr


def _require_real(arr: np.ndarray, name: str) -> None:
    """Refuse a bool, complex, object or string dtype (the message of every field check)."""
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.floating)
                                 or np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"{name} must be a real array, got dtype {arr.dtype}")


def as_points(a, name: str = "V", *, dim: int | None = None) -> np.ndarray:
    """Return a read-only float64 copy of an (n, d) coordinate array, finite."""
    arr = np.asarray(a)
    _require_real(arr, name)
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


def as_field(a, name: str, rows: int, width: int | None = None, *,
             what: str = "face") -> np.ndarray:
    """Return a new float64 array of a field with one row per ``what`` (face, tet, vertex...).

    The input must have a real (integer or floating, not bool or complex) dtype and shape
    ``(rows,)`` when ``width`` is None (a scalar per element), else ``(rows, width)`` (a vector
    per element), and be finite. The result is always a fresh writable copy, never a view of
    ``a`` (which is not modified). Messages name the expected shape, e.g. ``field must have
    shape (12, 3) (one vector per face), got (3, 12)``, and the first bad element, e.g.
    ``field has NaN or inf (first at face 7)``.
    """
    arr = check_field_shape(a, name, rows, width, what=what)
    out = np.array(arr, dtype=np.float64, copy=True)
    require_finite(out, name, what=what)
    return out


def check_field_shape(a, name: str, rows: int, width: int | None = None, *,
                      what: str = "face") -> np.ndarray:
    """``np.asarray(a)`` (no copy) after :func:`as_field`'s dtype and shape checks, with the
    same messages; finiteness is left to the caller (:func:`require_finite`)."""
    arr = np.asarray(a)
    _require_real(arr, name)
    shape = (rows,) if width is None else (rows, width)
    if arr.shape != shape:
        per = f"one value per {what}" if width is None else f"one vector per {what}"
        raise ValueError(f"{name} must have shape {shape} ({per}), got {arr.shape}")
    return arr


def require_finite(out: np.ndarray, name: str, *, what: str = "face") -> None:
    """Raise ``ValueError`` naming the first row of ``out`` with a NaN or inf."""
    bad = ~np.isfinite(out)
    if bad.ndim == 2:
        bad = bad.any(axis=1)
    if bad.any():
        raise ValueError(f"{name} has NaN or inf (first at {what} {int(np.argmax(bad))})")


def as_values(a, name: str, rows: int) -> np.ndarray:
    """Return a read-only float64 copy of cochain values with ``rows`` rows, finite
    (:func:`as_field` with any number of columns)."""
    arr = np.asarray(a)
    _require_real(arr, name)
    if arr.ndim not in (1, 2) or arr.shape[0] != rows:
        raise ValueError(f"{name} must have shape ({rows},) or ({rows}, c), got {arr.shape}")
    out = as_field(arr, name, rows, arr.shape[1] if arr.ndim == 2 else None, what="simplex")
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


def is_prime(p: int) -> bool:
    r"""True if the integer ``p`` is prime (trial division by :math:`2..\lfloor\sqrt p\rfloor`)."""
    p = int(p)
    if p < 2:
        return False
    return all(p % q for q in range(2, int(p ** 0.5) + 1))


#: Attributes (with :class:`~dec.complex.SimplicialComplex` meaning) that :func:`as_complex`
#: requires: the interface the operator modules use.
COMPLEX_ATTRIBUTES = ("dim", "counts", "points", "simplices", "n_simplices", "index",
                      "boundary", "d", "coface_count")


def as_complex(sc, name: str = "sc", *, need_points: bool = False, error: type = ValueError):
    """Return ``sc`` if it looks like a :class:`~dec.complex.SimplicialComplex`.

    Duck-typed (no import of :mod:`dec.complex`, so that the operator modules do not import
    the class that delegates to them): ``sc`` must have every attribute of
    :data:`COMPLEX_ATTRIBUTES`. With ``need_points``, ``sc.points`` must not be None.

    Parameters
    ----------
    sc : object
    name : str
        Name of the argument in the message.
    need_points : bool
        Require vertex coordinates.
    error : type, default ValueError
        Exception raised for a non-complex (the metric operators and cochains raise
        ``ValueError``, :mod:`dec.cohomology` ``TypeError``).

    Raises
    ------
    ValueError or error
        ``"<name> must be a SimplicialComplex, got <type>"`` (naming the missing attributes
        when ``sc`` has ``dim`` and ``simplices``); ``ValueError`` when ``need_points`` and
        there are no coordinates.
    """
    missing = [a for a in COMPLEX_ATTRIBUTES if not hasattr(sc, a)]
    if missing:
        # an object with a dimension and simplices is a complex-like attempt: say what it lacks
        extra = f" (it has no attribute {', '.join(repr(a) for a in missing)})" \
            if hasattr(sc, "dim") and hasattr(sc, "simplices") else ""
        raise error(f"{name} must be a SimplicialComplex, got {type(sc).__name__}{extra}")
    if need_points and sc.points is None:
        raise ValueError("this operator needs vertex coordinates: "
                         "SimplicialComplex(simplices, points=V)")
    return sc

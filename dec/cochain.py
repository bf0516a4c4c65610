r"""Cochains: values on the k-simplices of a complex.

A k-cochain :math:`\omega \in C^k(K)` assigns a number (or a vector of ``c`` numbers) to each
k-simplex, oriented by the sorted order of its vertices. The coboundary is the matrix product
:math:`d\omega = d_k \omega` with :math:`d_k = \partial_{k+1}^T`, so :math:`d(d\omega) = 0`
exactly. The inner product under a Hodge star :math:`\star_k` (any symmetric positive matrix,
e.g. :func:`dec.metric.star`) is :math:`\langle \alpha, \beta \rangle = \alpha^T \star_k \beta`.

Values may be a matrix of columns (a vector-valued cochain, or a basis of cochains): then
``d`` of the identity basis is the operator matrix itself, one code path for fields and
operators.

Examples
--------
>>> import numpy as np
>>> from dec import SimplicialComplex
>>> sc = SimplicialComplex(np.array([[0, 1, 2]]))
>>> f = Cochain(sc, 0, [0.0, 1.0, 3.0])
>>> f.d().values.tolist()                   # edges (0,1), (0,2), (1,2)
[1.0, 3.0, 2.0]
>>> float(np.abs(f.d().d().values).max())
0.0
"""

from __future__ import annotations

import numbers
from typing import TYPE_CHECKING

import numpy as np

from dec._validate import as_complex, as_values

if TYPE_CHECKING:
    from dec.complex import SimplicialComplex

__all__ = ["Cochain"]


class Cochain:
    """A k-cochain on a :class:`~dec.SimplicialComplex`.

    Parameters
    ----------
    complex : SimplicialComplex
    degree : int
        ``k`` in ``[0, complex.dim]``.
    values : (n_k,) or (n_k, c) array_like
        One value (or ``c`` values) per k-simplex, in the row order of
        ``complex.simplices(k)``. Copied; the caller's array is never modified.

    Raises
    ------
    ValueError
        Wrong degree, wrong number of rows, NaN/inf values; mixing cochains of different
        degrees or complexes in ``+``, ``-`` or :meth:`inner`.
    """

    __array_priority__ = 100

    def __init__(self, complex: SimplicialComplex, degree: int, values) -> None:
        as_complex(complex, "complex")
        if not isinstance(degree, (int, np.integer)) or not 0 <= degree <= complex.dim:
            raise ValueError(f"degree must be an integer in [0, {complex.dim}], got {degree!r}")
        self.complex = complex
        self.degree = int(degree)
        self.values = as_values(values, "values", complex.n_simplices(self.degree))

    @classmethod
    def zeros(cls, complex: SimplicialComplex, degree: int, width: int | None = None):
        """The zero k-cochain (``width`` columns if given)."""
        n = complex.n_simplices(degree)
        return cls(complex, degree, np.zeros(n if width is None else (n, width)))

    def d(self) -> Cochain:
        r"""Coboundary :math:`d_k \omega`, a (k+1)-cochain; raises at the top degree."""
        if self.degree == self.complex.dim:
            raise ValueError(f"d of a {self.degree}-cochain is not defined on a complex of "
                             f"dimension {self.complex.dim}")
        return Cochain(self.complex, self.degree + 1, self.complex.d(self.degree) @ self.values)

    def _check_same(self, other: Cochain, op: str) -> None:
        if not isinstance(other, Cochain):
            raise ValueError(f"cannot {op} a Cochain and a {type(other).__name__}")
        if other.complex is not self.complex:
            raise ValueError(f"cannot {op} cochains on different complexes")
        if other.degree != self.degree:
            raise ValueError(f"cannot {op} a {self.degree}-cochain and a "
                             f"{other.degree}-cochain")
        if other.values.shape != self.values.shape:
            raise ValueError(f"cannot {op} cochains of shapes {self.values.shape} and "
                             f"{other.values.shape}")

    def __add__(self, other: Cochain) -> Cochain:
        self._check_same(other, "add")
        return Cochain(self.complex, self.degree, self.values + other.values)

    def __sub__(self, other: Cochain) -> Cochain:
        self._check_same(other, "subtract")
        return Cochain(self.complex, self.degree, self.values - other.values)

    def __neg__(self) -> Cochain:
        return Cochain(self.complex, self.degree, -self.values)

    def __mul__(self, scalar) -> Cochain:
        if not isinstance(scalar, numbers.Real):
            return NotImplemented
        return Cochain(self.complex, self.degree, float(scalar) * self.values)

    __rmul__ = __mul__

    def inner(self, other: Cochain, star) -> np.ndarray | float:
        r"""Inner product :math:`\alpha^T \star_k \beta` under a Hodge star.

        Parameters
        ----------
        other : Cochain
            Same complex and degree.
        star : (n_k, n_k) sparse or dense matrix, or (n_k,) diagonal
            E.g. ``dec.metric.star(complex, k, kind)``.

        Returns
        -------
        float for 1-column cochains, else the ``(c, c')`` Gram matrix.
        """
        self._check_same_space(other)
        n = self.complex.n_simplices(self.degree)
        if np.ndim(star) == 1:
            s = np.asarray(star, dtype=np.float64)
            if s.shape != (n,):
                raise ValueError(f"diagonal star must have shape ({n},), got {s.shape}")
            sb = s.reshape((n,) + (1,) * (other.values.ndim - 1)) * other.values
        else:
            if getattr(star, "shape", None) != (n, n):
                raise ValueError(f"star must have shape ({n}, {n}), got "
                                 f"{getattr(star, 'shape', None)}")
            sb = star @ other.values
        out = self.values.T @ sb
        return float(out) if np.ndim(out) == 0 else np.asarray(out)

    def _check_same_space(self, other: Cochain) -> None:
        if not isinstance(other, Cochain):
            raise ValueError(f"inner product needs a Cochain, got {type(other).__name__}")
        if other.complex is not self.complex or other.degree != self.degree:
            raise ValueError("inner product needs cochains of the same degree on the same "
                             f"complex (got degrees {self.degree} and {other.degree})")

    def __repr__(self) -> str:
        return f"Cochain(degree={self.degree}, shape={self.values.shape})"

r"""Simplicial complexes of any dimension: faces, oriented boundary matrices, topology.

A :class:`SimplicialComplex` is built from an ``(m, k+1)`` integer array of top simplices
(``k = 1, 2, 3, ...``), from a list of such arrays of several dimensions (a non-pure complex),
or from a :class:`gudhi.SimplexTree`. Every face of every dimension is enumerated with numpy
(sorting integer keys; no Python loop over simplices).

Conventions (written once, in ``docs/conventions.md``):

* a ``j``-simplex is stored with its vertex labels sorted increasingly; level ``j`` (``j`` below
  the top dimension) is stored in lexicographic order; the top level keeps the order of the
  input rows when the complex is built from one array, so that row ``i`` of the user's ``F`` or
  ``T`` is top simplex ``i``;
* orientation is a sign relative to the sorted order: the input orientation of the top
  simplices is kept as :attr:`SimplicialComplex.orientation` (the parity of the sorting
  permutation of each input row);
* ``boundary(j)`` is the ``(n_{j-1}, n_j)`` CSR matrix with entries
  :math:`\partial_j[\tau_i, \sigma] = (-1)^i` where :math:`\tau_i` is :math:`\sigma` without its
  ``i``-th (sorted) vertex; ``d(j) = boundary(j+1).T`` so that :math:`d_{j+1} d_j = 0` exactly
  (integer entries stored as float64).

Vertex labels are any integers in ``[0, 2**63 - 1]`` (not necessarily contiguous: a mesh
subset, node ids of a graph, hashes). Internally every vertex is replaced by its *row*
``r(v)``, its position in the sorted labels :attr:`SimplicialComplex.vertices` (``0 .. n_0-1``);
the face keys, the boundary matrices and the gudhi tree of ``betti_numbers`` use rows, and
every public method speaks labels (``simplices``, ``top_simplices``, ``index``,
``boundary_faces``, ``to_networkx``, ``to_simplex_tree``...; ``vertex_rows`` and
``compact=True`` give the rows). When the labels are already ``0 .. n_0-1`` the map is the
identity and is skipped. Why: gudhi stores vertices as 32-bit ints (a label ``2**32`` became 0 and
``2**32 - 1`` became -1, a crash), and keys built from raw labels overflow int64 for labels near
``2**60``. Negative labels are refused: ``-1`` is the "not a simplex" value of
``index(..., missing="mask")`` and ``points`` is indexed by label.

Lookup uses an integer key per simplex: ``key_0(r) = r`` and
``key_j(r_0..r_j) = rank_{j-1}(r_0..r_{j-1}) * n_0 + r_j`` on vertex rows, with ``rank`` the
lexicographic position; keys sort like the simplices and are below ``n_{j-1} * n_0``, far below
2**63 for any complex that fits in memory.

Build: the candidates of level ``j`` are the ``(j+1)``-subsets of the given simplices; the
first part of a candidate's key is read from the face table of level ``j-1`` (the index of
every face of every given simplex, kept as ``_tables``), so no key is looked up. One value sort
of ``key << b | position`` per level (:func:`_sorted_order`) gives the distinct faces, their
table (scatter of the ranks) and, for the codimension-1 faces of an input array, the CSR
matrix of ``boundary(dim)`` (rows: the sorted runs; columns: the positions). The other
boundary matrices come from the tables when first asked for. The topology checks
(``is_manifold``, ``is_orientable``) are one connected-components pass over a graph built from
these tables (corners of the stars; the doubled dual graph), with no further sort or lookup.
"""

from __future__ import annotations

import itertools
from collections import OrderedDict
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from dec import cohomology as _cohomology
from dec import laplacian as _laplacian
from dec import metric as _metric
from dec._validate import as_index_array, as_int, as_points, as_real, is_prime
from dec.errors import TopologyError

#: Largest prime coefficient field of gudhi's persistence (products must fit its integers).
MAX_FIELD = 46337
#: Largest vertex gudhi's SimplexTree stores exactly (its Vertex_handle is a 32-bit int).
_GUDHI_MAX_VERTEX = 2**31 - 1
_INT64_MAX = 2**63 - 1

__all__ = ["SimplicialComplex"]

_is_prime = is_prime   # former private name, kept for old imports


def _sort_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sort each row; return sorted rows and the parity sign (+1/-1) of the permutation.

    Rows of up to 6 entries go through a bubble-sort network of column compare-exchanges
    (each exchange is one transposition, so the parity is the number of exchanges mod 2);
    wider rows through an argsort and the parity of its number of inversions. For a row with
    a repeated entry the sign is meaningless (such rows are refused by the caller).
    """
    k = rows.shape[1]
    if k <= 6:
        cols = [np.ascontiguousarray(rows[:, i]) for i in range(k)]
        odd = np.zeros(rows.shape[0], dtype=bool)
        for p in range(k - 1):
            for i in range(k - 1 - p):
                a, b = cols[i], cols[i + 1]
                swap = a > b
                odd ^= swap
                cols[i], cols[i + 1] = np.minimum(a, b), np.maximum(a, b)
        sorted_rows = np.stack(cols, axis=1) if k else rows.copy()
        return sorted_rows, np.where(odd, -1, 1).astype(np.int8)
    order = np.argsort(rows, axis=1, kind="stable")
    sorted_rows = np.take_along_axis(rows, order, axis=1)
    # parity of each permutation = parity of its number of inversions
    inv = np.zeros(rows.shape[0], dtype=np.int64)
    for i, j in itertools.combinations(range(k), 2):
        inv += order[:, i] > order[:, j]
    sign = np.where(inv % 2 == 0, 1, -1).astype(np.int8)
    return sorted_rows, sign

def _sorted_order(keys: np.ndarray, bound: int, *,
                  overwrite: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Stable sort of non-negative int64 keys below ``bound``: ``(order, keys[order])``.

    When the key and its position fit in 63 bits together, one ``np.sort`` of
    ``key << b | position`` (values, not an argsort: several times faster) gives both; ties
    come out in position order, as a stable argsort would give them. With ``overwrite`` the
    packing is done in ``keys``' own memory (which then holds the sorted keys).
    """
    n = len(keys)
    ib = max(1, (n - 1).bit_length())
    if max(1, (int(bound) - 1).bit_length()) + ib <= 63:
        packed = keys if overwrite else keys.copy()
        packed <<= ib
        packed |= np.arange(n, dtype=np.int64)
        packed.sort()
        order = packed & ((1 << ib) - 1)
        packed >>= ib
        return order, packed
    # keys too wide to pack with a position: an unstable argsort, then the dense rank of each
    # key (below n, so that rank and position fit together) packed with the position and
    # sorted again, which puts equal keys in position order
    order = np.argsort(keys)
    skeys = keys[order]
    rank = np.empty(n, dtype=np.int64)
    rank[:1] = 0
    np.cumsum(skeys[1:] != skeys[:-1], out=rank[1:])
    rank <<= ib
    rank |= order
    rank.sort()
    rank &= (1 << ib) - 1
    return rank, skeys


class SimplicialComplex:
    r"""A finite abstract simplicial complex, optionally embedded (vertex coordinates).

    Parameters
    ----------
    simplices : (m, k+1) int array, list of int arrays, or gudhi.SimplexTree
        Top simplices (one row each, any vertex order: the order gives the orientation kept in
        :attr:`orientation`). A list of arrays of different widths builds a non-pure complex.
        The complex is the closure: all faces are added. Vertex labels are any integers in
        ``[0, 2**63 - 1]``, not necessarily contiguous (see :meth:`vertex_rows`). The input
        is copied, never modified.
    points : (n, d) float array, optional
        Coordinates of the vertices, indexed by vertex label (``points[v]``). Needed only by the
        metric operators (Hodge stars, Laplacians with a metric).

    Raises
    ------
    ValueError
        Empty input, wrong shape or dtype, negative labels or labels beyond int64, a simplex
        with a repeated vertex, a duplicated simplex, labels out of range of ``points``,
        NaN/inf coordinates.

    Examples
    --------
    >>> import numpy as np
    >>> sc = SimplicialComplex(np.array([[0, 1, 2], [1, 3, 2]]))
    >>> sc.counts
    (4, 5, 2)
    >>> (sc.d(1) @ sc.d(0)).nnz
    0
    >>> sc.betti_numbers()
    [1, 0, 0]
    """

    def __init__(self, simplices, *, points=None) -> None:
        given, orientation, top_rows_input = self._read_input(simplices)
        labels, given = self._compact(given)
        self._dim = max(given)
        self._given = given                    # vertex rows, not labels
        labels.setflags(write=False)
        #: sorted vertex labels; ``_labels[r]`` is the label of vertex row ``r``
        self._labels = labels
        self._N = len(labels)                  # base of the keys (rows are 0 .. N-1)
        self._label_bound = int(labels[-1]) + 1
        self._identity = self._label_bound == self._N     # labels are 0 .. N-1
        self._label_rows: dict[int, np.ndarray] = {}     # simplices(k) in labels, if not identity
        rows0 = np.arange(self._N, dtype=np.int64)
        self._rows: list[np.ndarray] = [rows0.reshape(-1, 1)]   # vertex rows per level
        self._keys: list[np.ndarray] = [rows0]       # sorted keys per level
        self._lex2store: list[np.ndarray | None] = [None]
        self._boundary_cache: dict[tuple[int, bool], sp.csr_matrix] = {}
        #: for each entry of boundary(dim) (CSR order), the column of its face in
        #: _top_faces(dim - 1), when the build made boundary(dim) (else None)
        self._entry_face: np.ndarray | None = None
        n = self._dim
        # _tables[j][k]: (m_j, C(j+1, k+1)) index of the k-face of each given j-simplex, one
        # column per local vertex subset in itertools.combinations order (level 0: the rows)
        self._tables: dict[int, dict[int, np.ndarray]] = {j: {0: g} for j, g in given.items()}
        # _rep[k]: for each stored k-simplex, the candidate it was first seen as (see _parts)
        self._rep: list[np.ndarray | None] = [None]
        for k in range(1, n + 1):
            parts = self._parts(k)
            blocks = []
            for j, _, _, pre, last in parts:
                block = self._tables[j][k - 1][:, pre]          # a new (m_j, C) array
                block *= self._N
                block += given[j][:, last]
                blocks.append(block.reshape(-1))
            keys = blocks[0] if len(blocks) == 1 else np.concatenate(blocks)
            n_cand = len(keys)
            order, skeys = _sorted_order(keys, len(self._keys[k - 1]) * self._N,
                                         overwrite=True)
            del keys, blocks
            if k == n and top_rows_input:
                top = given[n]
                dup = np.nonzero(skeys[1:] == skeys[:-1])[0]
                if dup.size:
                    a, b = sorted((int(order[dup[0]]), int(order[dup[0] + 1])))
                    raise ValueError(
                        f"simplices rows {a} and {b} are the same simplex "
                        f"{self._labels[top[a]].tolist()}; remove duplicated simplices")
                self._rows.append(top)
                self._keys.append(skeys)
                self._lex2store.append(order)
                self._rep.append(None)
                break
            new = np.empty(len(skeys), dtype=bool)
            new[:1] = True
            np.not_equal(skeys[1:], skeys[:-1], out=new[1:])
            rank = np.cumsum(new, dtype=np.int64)
            rank -= 1
            inv = np.empty(n_cand, dtype=np.int64)
            inv[order] = rank
            del rank
            rep = order[new]
            for j, start, C, _, _ in parts:
                if j > k:
                    self._tables[j][k] = inv[start: start + len(given[j]) * C].reshape(-1, C)
            ukeys = skeys[new]
            # a key is (rank of the first k vertices) * N + last vertex: the rows follow
            prefix, last = np.divmod(ukeys, self._N)
            rows = np.empty((len(ukeys), k + 1), dtype=np.int64)
            rows[:, :k] = self._rows[k - 1][prefix]
            rows[:, k] = last
            if k == n - 1 and top_rows_input:
                # the codimension-1 faces of the input rows, sorted by (face, top simplex):
                # the CSR matrix of boundary(n) without a further sort
                m = len(given[n])
                sign = np.array([(-1.0) ** (n - c) for c in range(n + 1)])
                indptr = np.empty(len(rep) + 1, dtype=np.int64)
                indptr[:-1] = np.flatnonzero(new)
                indptr[-1] = len(new)
                t, c = np.divmod(order, n + 1)
                B = sp.csr_matrix((sign[c], t, indptr), shape=(len(rep), m))
                B.sort_indices()          # a check: they are sorted
                self._boundary_cache[(n, False)] = B
                # which local face of its top simplex each entry of boundary(n) is
                self._entry_face = c.astype(np.int8)
            self._rows.append(rows)
            self._keys.append(ukeys)
            self._lex2store.append(None)
            self._rep.append(rep)
        for r in self._rows:
            r.setflags(write=False)
        if orientation is None:
            orientation = np.ones(len(self._rows[n]), dtype=np.int8)
        orientation.setflags(write=False)
        self._orientation = orientation
        self._betti_cache: dict[int, list[int]] = {}
        self._components: tuple[int, np.ndarray] | None = None
        # metric operators per coordinate digest (dec.metric: stars, Laplacians)
        self._metric_cache: OrderedDict = OrderedDict()
        self._points = None
        if points is not None:
            pts = as_points(points, "points")
            if pts.shape[0] < self._label_bound:
                raise ValueError(
                    f"points has {pts.shape[0]} rows but the largest vertex label is "
                    f"{self._label_bound - 1}; give one coordinate row per vertex label "
                    "(points[v] for label v)")
            self._points = pts
        #: Original node labels when the complex was built by :meth:`from_networkx` from a
        #: graph with labels other than non-negative integers (``node_labels[v]`` is the
        #: label of vertex ``v``), else None.
        self.node_labels: list | None = None
        #: Filtration value of every simplex (``filtration[k]`` aligned with
        #: ``simplices(k)``) for complexes made by :meth:`rips` and :meth:`alpha`, else None.
        self.filtration: list | None = None

    # ------------------------------------------------------------------ input
    @staticmethod
    def _compact(given: dict[int, np.ndarray]) -> tuple[np.ndarray, dict[int, np.ndarray]]:
        """Sorted distinct labels, and the given rows with every label replaced by its row.

        Labels ``0 .. n-1`` (the usual case: rows of ``V``) are returned as they are. Labels
        below ``4 * entries + 1024`` use a presence table and a prefix sum (O(entries), no
        sort); larger ones ``np.unique(..., return_inverse=True)``. The map is increasing, so
        sorted rows stay sorted and orientations are unchanged.
        """
        flat = np.concatenate([g.ravel() for g in given.values()])
        hi = int(flat.max())
        if hi < 4 * flat.size + 1024:
            present = np.zeros(hi + 1, dtype=bool)
            present[flat] = True
            labels = np.flatnonzero(present).astype(np.int64, copy=False)
            if len(labels) == hi + 1:
                return labels, given
            lut = np.cumsum(present, dtype=np.int64) - 1
            out = {j: lut[g] for j, g in given.items()}
        else:
            labels, inv = np.unique(flat, return_inverse=True)
            inv = inv.reshape(-1).astype(np.int64, copy=False)
            out, start = {}, 0
            for j, g in given.items():
                out[j] = inv[start: start + g.size].reshape(g.shape)
                start += g.size
        return labels.astype(np.int64, copy=False), out

    def _to_rows(self, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Vertex rows of an int64 array of labels (any shape) and a mask of labels that are
        vertices (rows of non-vertices are 0)."""
        if self._identity:
            ok = (labels >= 0) & (labels < self._N)
            return np.where(ok, labels, 0), ok
        pos = np.minimum(np.searchsorted(self._labels, labels), self._N - 1)
        ok = self._labels[pos] == labels
        return np.where(ok, pos, 0), ok

    @staticmethod
    def _read_input(simplices):
        """Return ({dim: sorted rows}, orientation of top rows or None, top kept in input order)."""
        try:
            import gudhi
            is_tree = isinstance(simplices, gudhi.SimplexTree)
        except ImportError:  # pragma: no cover - gudhi is a dependency
            is_tree = False
        if is_tree:
            by_dim: dict[int, list] = {}
            for s, _ in simplices.get_simplices():
                by_dim.setdefault(len(s) - 1, []).append(s)
            if not by_dim:
                raise ValueError("the SimplexTree is empty; a complex needs at least one simplex")
            arrays = [np.array(v, dtype=np.int64) for _, v in sorted(by_dim.items())]
            given = {a.shape[1] - 1: np.sort(a, axis=1) for a in arrays}
            return given, None, False
        if isinstance(simplices, (list, tuple)) and simplices \
                and all(np.ndim(s) == 2 for s in simplices):
            given = {}
            for i, s in enumerate(simplices):
                arr = as_index_array(s, f"simplices[{i}]")
                if arr.shape[0] == 0:
                    continue
                srt, _ = _sort_rows(arr)
                SimplicialComplex._check_rows(srt, f"simplices[{i}]")
                j = arr.shape[1] - 1
                given[j] = np.concatenate([given[j], srt]) if j in given else srt
            if not given:
                raise ValueError("no simplices given; a complex needs at least one simplex")
            return given, None, False
        arr = as_index_array(simplices, "simplices")
        if arr.shape[0] == 0:
            raise ValueError("simplices is empty (shape "
                             f"{arr.shape}); a complex needs at least one simplex")
        srt, sign = _sort_rows(arr)
        SimplicialComplex._check_rows(srt, "simplices")
        return {arr.shape[1] - 1: srt}, sign, True

    @staticmethod
    def _check_rows(srt: np.ndarray, name: str) -> None:
        if srt.shape[1] > 1:
            rep = (srt[:, 1:] == srt[:, :-1]).any(axis=1)
            if rep.any():
                row = int(np.nonzero(rep)[0][0])
                raise ValueError(f"{name} row {row} repeats a vertex: {srt[row].tolist()}; "
                                 "a simplex needs distinct vertices (remove degenerate rows)")

    def _parts(self, k: int) -> list[tuple[int, int, int, np.ndarray, np.ndarray]]:
        """Candidates of level k: for each given dimension ``j >= k``, ``(j, start, C, pre,
        last)``. The candidates of ``given[j]`` are its ``C = C(j+1, k+1)`` local vertex
        subsets (itertools.combinations order), candidate ``start + r * C + c`` being subset
        ``c`` of row ``r``; ``pre[c]`` is the column of the subset's first k vertices in
        ``_tables[j][k-1]`` and ``last[c]`` its last local vertex."""
        out, start = [], 0
        for j in sorted(self._given):
            if j < k:
                continue
            combos = list(itertools.combinations(range(j + 1), k + 1))
            col = {c: i for i, c in enumerate(itertools.combinations(range(j + 1), k))}
            pre = np.array([col[c[:-1]] for c in combos], dtype=np.int64)
            last = np.array([c[-1] for c in combos], dtype=np.int64)
            out.append((j, start, len(combos), pre, last))
            start += len(self._given[j]) * len(combos)
        return out

    def _top_faces(self, k: int) -> np.ndarray:
        """(n_dim, C(dim+1, k+1)) int64 index of every k-face of every top simplex (rows in
        the order of ``simplices(dim)``, one column per local vertex subset in
        itertools.combinations order of the sorted vertices). Read-only, cached. Used by the
        metric operators and the manifold checks instead of looking the faces up."""
        cache = self.__dict__.setdefault("_top_faces_cache", {})
        if k not in cache:
            n = self._dim
            if k == n:
                out = np.arange(self.n_simplices(n), dtype=np.int64).reshape(-1, 1)
            elif k == 0:
                out = self._rows[n]
            else:
                out = self._tables[n][k]
                if self._rep[n] is not None:    # stored top rows: the first candidate of each
                    out = out[self._rep[n]]
            out = np.ascontiguousarray(out)
            out.setflags(write=False)
            cache[k] = out
        return cache[k]

    # ------------------------------------------------------------------ keys and lookup
    def _lex_rank(self, k: int, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lexicographic rank of sorted vertex-row tuples at level k, and a mask of the ones
        that exist."""
        if k == 0:
            v = rows[:, 0]
            ok = (v >= 0) & (v < self._N)
            return np.where(ok, v, 0), ok
        prefix, ok_prefix = self._lex_rank(k - 1, rows[:, :k])
        last = rows[:, k]
        # a last entry outside 0..N-1 would alias the key of another simplex
        ok_prefix = ok_prefix & (last >= 0) & (last < self._N)
        keys = prefix * self._N + last
        skeys = self._keys[k]
        pos = np.searchsorted(skeys, keys)
        pos_c = np.minimum(pos, len(skeys) - 1)
        ok = skeys[pos_c] == keys
        if k > 0:
            ok &= ok_prefix
        return np.where(ok, pos_c, 0), ok

    def _find(self, k: int, rows: np.ndarray) -> np.ndarray:
        """Indices of k-simplices given as sorted vertex-row tuples that all exist (internal:
        faces of the complex's own simplices; no validation, no label map)."""
        pos, ok = self._lex_rank(k, rows)
        if not ok.all():  # pragma: no cover - faces of the complex exist
            raise RuntimeError(f"internal error: a {k}-face is missing")
        order = self._lex2store[k]
        return pos if order is None else order[pos]

    def index(self, k: int, simplices, *, missing: str = "raise",
              compact: bool = False) -> np.ndarray:
        """Row indices of k-simplices given by their vertices (any order within a row).

        Parameters
        ----------
        k : int
            Dimension of the simplices.
        simplices : (q, k+1) int array
            Vertex labels (as in :meth:`simplices`), or vertex rows with ``compact=True``.
        missing : {"raise", "mask"}
            ``"raise"`` (default) raises ``KeyError`` naming the first simplex not in the
            complex; ``"mask"`` returns -1 for those rows (a label that is not a vertex, or a
            negative entry, makes its row missing).
        compact : bool, default False
            The entries are vertex rows ``0 .. n_0-1`` (positions in :attr:`vertices`, the
            labels of :meth:`vertex_rows` and :meth:`to_simplex_tree` ``(compact=True)``)
            instead of labels. Same result when the labels are ``0 .. n_0-1``.

        Returns
        -------
        (q,) int64 array of row indices into :meth:`simplices` ``(k)``.
        """
        self._check_k(k)
        if missing not in ("raise", "mask"):
            raise ValueError(f"missing must be 'raise' or 'mask', got {missing!r}")
        arr = np.asarray(simplices)
        if missing == "mask" and arr.ndim == 2 and np.issubdtype(arr.dtype, np.integer) \
                and arr.size and arr.min() < 0:
            neg = (arr < 0).any(axis=1)
            out = np.full(len(arr), -1, dtype=np.int64)
            if (~neg).any():
                out[~neg] = self.index(k, arr[~neg], missing="mask", compact=compact)
            return out
        labels = as_index_array(arr, "simplices", width=k + 1)
        labels = np.sort(labels, axis=1)
        if compact or self._identity:
            rows = labels
            pos, ok = self._lex_rank(k, rows)
        else:
            rows, vok = self._to_rows(labels)   # increasing map: rows stay sorted
            pos, ok = self._lex_rank(k, rows)
            ok &= vok.all(axis=1)
        order = self._lex2store[k]
        idx = pos if order is None else order[pos]
        if not ok.all():
            if missing == "raise":
                bad = int(np.nonzero(~ok)[0][0])
                what = "vertex rows " if compact and not self._identity else ""
                raise KeyError(f"{what}{labels[bad].tolist()} is not a {k}-simplex of the "
                               "complex")
            idx = np.where(ok, idx, -1)
        return idx.astype(np.int64)

    # ------------------------------------------------------------------ basic accessors
    @property
    def dim(self) -> int:
        """Dimension of the complex (largest simplex dimension)."""
        return self._dim

    @property
    def counts(self) -> tuple[int, ...]:
        """Number of simplices of each dimension, ``(n_0, ..., n_dim)``."""
        return tuple(len(r) for r in self._rows)

    @property
    def vertices(self) -> np.ndarray:
        """Vertex labels, sorted (read-only int64 array); ``vertices[r]`` is the label of
        vertex row ``r``."""
        return self._labels

    @property
    def points(self) -> np.ndarray | None:
        """Vertex coordinates indexed by label, or None (read-only copy of the input)."""
        return self._points

    @property
    def orientation(self) -> np.ndarray:
        """(n_dim,) int8 signs of the input top simplices relative to their sorted order."""
        return self._orientation

    @property
    def top_simplices(self) -> np.ndarray:
        """Top simplices with the input orientation (sorted rows with the first two vertices
        swapped where :attr:`orientation` is -1)."""
        rows = np.array(self.simplices(self._dim))
        if rows.shape[1] > 1:
            neg = self._orientation < 0
            rows[neg, 0], rows[neg, 1] = rows[neg, 1].copy(), rows[neg, 0].copy()
        return rows

    def _check_k(self, k: int, lo: int = 0, hi: int | None = None) -> None:
        hi = self._dim if hi is None else hi
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not lo <= k <= hi:
            raise ValueError(f"dimension k must be an integer in [{lo}, {hi}], got {k!r}")

    def simplices(self, k: int) -> np.ndarray:
        """(n_k, k+1) int64 array of k-simplices as vertex labels, each row sorted
        (read-only)."""
        self._check_k(k)
        if self._identity:
            return self._rows[k]
        if k not in self._label_rows:
            out = self._labels[self._rows[k]]
            out.setflags(write=False)
            self._label_rows[k] = out
        return self._label_rows[k]

    def vertex_rows(self, k: int) -> np.ndarray:
        """(n_k, k+1) int64 array of k-simplices as vertex rows ``0 .. n_0-1`` (positions in
        :attr:`vertices`), each row sorted (read-only): ``vertices[vertex_rows(k)]`` is
        ``simplices(k)``. The same array as :meth:`simplices` when the labels are
        ``0 .. n_0-1``. Use it for anything that stores vertices in 32 bits (gudhi) or
        sizes arrays by the largest label."""
        self._check_k(k)
        return self._rows[k]

    def n_simplices(self, k: int) -> int:
        """Number of k-simplices (0 outside ``[0, dim]``)."""
        return len(self._rows[k]) if 0 <= k <= self._dim else 0

    @cached_property
    def is_pure(self) -> bool:
        """True if every simplex is a face of a top-dimensional simplex."""
        if self._dim == 0 or list(self._given) == [self._dim]:
            return True        # built from top simplices only: every face is a face of one
        return all((self.coface_count(k) > 0).all() for k in range(self._dim))

    # ------------------------------------------------------------------ boundary operators
    def boundary(self, k: int, *, oriented: bool = False) -> sp.csr_matrix:
        r"""Oriented boundary matrix :math:`\partial_k`, shape ``(n_{k-1}, n_k)``, CSR float64.

        :math:`\partial_k[\sigma \setminus v_i, \sigma] = (-1)^i` for the sorted vertices
        :math:`v_0 < \dots < v_k` of :math:`\sigma`. ``boundary(0)`` is the ``(0, n_0)`` zero
        matrix. With ``oriented=True`` and ``k == dim`` the columns are multiplied by
        :attr:`orientation` (the input orientation of the top simplices).
        """
        self._check_k(k)
        oriented = bool(oriented and k == self._dim)
        key = (k, oriented)
        if key not in self._boundary_cache:
            if oriented:
                B = self.boundary(k).copy()
                B.data *= self._orientation[B.indices]
            elif k == 0:
                B = sp.csr_matrix((0, self.n_simplices(0)), dtype=np.float64)
            else:
                R = self._face_rows(k)                      # (n_k, k+1), column i: sigma \ v_i
                m = len(R)
                # entries in column order: the CSR conversion keeps each row's columns sorted
                vals = np.tile((-1.0) ** np.arange(k + 1), m)
                cols = np.repeat(np.arange(m), k + 1)
                B = sp.csr_matrix((vals, (R.reshape(-1), cols)),
                                  shape=(self.n_simplices(k - 1), m))
                B.sort_indices()
            self._boundary_cache[key] = B
        return self._boundary_cache[key]

    def _face_rows(self, k: int) -> np.ndarray:
        """(n_k, k+1) int64: column i is the index of the face sigma minus its i-th (sorted)
        vertex, for every stored k-simplex sigma (k >= 1), from the face tables (no lookup)."""
        if self._rep[k] is None:             # the input top rows (k == dim)
            # combinations(range(k + 1), k) lists "all but vertex i" at position k - i
            return self._tables[k][k - 1][:, [k - i for i in range(k + 1)]]
        rep = self._rep[k]
        out = np.empty((len(rep), k + 1), dtype=np.int64)
        for j, start, C, _, _ in self._parts(k):
            col = {c: i for i, c in enumerate(itertools.combinations(range(j + 1), k))}
            faceid = np.array([[col[c[:i] + c[i + 1:]] for i in range(k + 1)]
                               for c in itertools.combinations(range(j + 1), k + 1)])
            sel = np.nonzero((rep >= start) & (rep < start + len(self._given[j]) * C))[0]
            q = rep[sel] - start
            out[sel] = self._tables[j][k - 1][(q // C)[:, None], faceid[q % C]]
        return out

    def d(self, k: int) -> sp.csr_matrix:
        r"""Coboundary :math:`d_k = \partial_{k+1}^T`, shape ``(n_{k+1}, n_k)``, CSR float64.

        ``d(dim)`` is the ``(0, n_dim)`` zero matrix, so that ``d`` exists in every degree.
        """
        self._check_k(k)
        if k == self._dim:
            return sp.csr_matrix((0, self.n_simplices(k)), dtype=np.float64)
        return self.boundary(k + 1).T.tocsr()

    def coface_count(self, k: int) -> np.ndarray:
        """(n_k,) number of (k+1)-simplices containing each k-simplex."""
        self._check_k(k)
        if k == self._dim:
            return np.zeros(self.n_simplices(k), dtype=np.int64)
        return np.diff(self.boundary(k + 1).indptr).astype(np.int64)

    def incidence(self, k: int, j: int) -> sp.csr_matrix:
        """Unsigned incidence between k-simplices (rows) and j-simplices (columns), j < k.

        Entry 1 where the j-simplex is a face of the k-simplex. CSR, int64.
        """
        self._check_k(k)
        if k == 0:
            raise ValueError("incidence(k, j) needs k >= 1 (vertices have no proper faces)")
        self._check_k(j, 0, k - 1)
        S = self._rows[k]
        combos = list(itertools.combinations(range(k + 1), j + 1))
        cols = np.concatenate([self._find(j, S[:, list(c)]) for c in combos])
        rows = np.tile(np.arange(len(S)), len(combos))
        M = sp.csr_matrix((np.ones(len(rows), dtype=np.int64), (rows, cols)),
                          shape=(len(S), self.n_simplices(j)))
        M.sort_indices()
        return M

    # ------------------------------------------------------------------ graphs (networkx)
    def to_networkx(self):
        r"""The 1-skeleton (vertices and edges) as an undirected :class:`networkx.Graph`.

        Node ``v`` (a vertex label, Python int) carries ``index`` (its row in
        ``simplices(0)``), ``position`` (a float64 copy of ``points[v]``, when the complex has
        points) and ``label`` (``node_labels[v]``, when set by :meth:`from_networkx`). Edge
        ``(a, b)`` with ``a < b`` carries ``index``, its row in ``simplices(1)``; edges have no
        orientation. ``G.graph["simplices"]`` is :attr:`counts`. Nodes and edges are inserted
        in row order.

        Returns
        -------
        networkx.Graph
            With ``n_0`` nodes and ``n_1`` edges.

        Examples
        --------
        >>> import numpy as np
        >>> G = SimplicialComplex(np.array([[0, 1, 2], [1, 3, 2]])).to_networkx()
        >>> sorted(G.edges), G.graph["simplices"]
        ([(0, 1), (0, 2), (1, 2), (1, 3), (2, 3)], (4, 5, 2))
        """
        import networkx as nx

        G = nx.Graph(simplices=self.counts)
        labels = self.vertices.tolist()
        attrs = [{"index": i} for i in range(len(labels))]
        if self._points is not None:
            P = np.array(self._points[self.vertices], dtype=np.float64)    # fresh copy
            for i, a in enumerate(attrs):
                a["position"] = P[i]
        if self.node_labels is not None:
            for a, v in zip(attrs, labels, strict=True):
                a["label"] = self.node_labels[v]
        G.add_nodes_from(zip(labels, attrs, strict=True))
        if self._dim >= 1:
            E = self.simplices(1).tolist()
            G.add_edges_from((a, b, {"index": i}) for i, (a, b) in enumerate(E))
        return G

    @classmethod
    def rips(cls, points, max_edge: float, max_dim: int = 2) -> SimplicialComplex:
        r"""The Vietoris-Rips complex of a point cloud (``gudhi.RipsComplex``): every set of
        at most ``max_dim + 1`` points with pairwise distances :math:`\le` ``max_edge``.

        The filtration value of each simplex (its longest edge) is kept as
        ``filtration[k]``, aligned with ``simplices(k)``; ``points`` are the coordinates.

        Examples
        --------
        >>> import numpy as np
        >>> t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
        >>> sc = SimplicialComplex.rips(np.c_[np.cos(t), np.sin(t)], max_edge=0.4)
        >>> sc.betti_numbers()
        [1, 1, 0]
        """
        import gudhi

        pts = as_points(points, "points")
        edge = as_real("max_edge", max_edge, positive=True)
        dim = as_int("max_dim", max_dim, 1)
        st = gudhi.RipsComplex(points=pts, max_edge_length=edge).create_simplex_tree(
            max_dimension=dim)
        return cls._from_filtered_tree(st, pts)

    @classmethod
    def alpha(cls, points) -> SimplicialComplex:
        r"""The alpha complex of a point cloud in 2 or 3 dimensions (``gudhi.AlphaComplex``,
        the Delaunay complex filtered by the squared radius of the smallest empty
        circumscribing ball): its simplices, with ``filtration[k]`` the squared radius at
        which each appears (gudhi's convention), aligned with ``simplices(k)``.

        Filter it with :meth:`sublevel`, e.g. ``SimplicialComplex.alpha(P).sublevel(r ** 2)``.
        """
        import gudhi

        pts = as_points(points, "points")
        if pts.shape[1] not in (2, 3):
            raise ValueError(f"alpha needs points in 2 or 3 dimensions, got shape {pts.shape}")
        st = gudhi.AlphaComplex(points=pts).create_simplex_tree()
        return cls._from_filtered_tree(st, pts)

    @classmethod
    def _from_filtered_tree(cls, st, pts) -> SimplicialComplex:
        by_dim: dict[int, tuple[list, list]] = {}
        for simplex, value in st.get_simplices():
            rows, vals = by_dim.setdefault(len(simplex) - 1, ([], []))
            rows.append(simplex)
            vals.append(value)
        sc = cls(st, points=pts)
        sc.filtration = [np.zeros(sc.n_simplices(k)) for k in range(sc.dim + 1)]
        for k, (rows, vals) in by_dim.items():
            sc.filtration[k][sc.index(k, np.sort(np.array(rows, dtype=np.int64), axis=1))] = vals
        return sc

    def sublevel(self, value: float) -> SimplicialComplex:
        """The subcomplex of the simplices whose ``filtration`` is at most ``value`` (for a
        complex made by :meth:`rips` or :meth:`alpha`), with its own ``filtration``."""
        if getattr(self, "filtration", None) is None:
            raise ValueError("this complex has no filtration (build it with rips or alpha)")
        v = as_real("value", value)
        keep = [self.simplices(k)[f <= v] for k, f in enumerate(self.filtration)]
        keep = [rows for rows in keep if len(rows)]
        if not keep:
            raise ValueError(f"no simplex has filtration <= {v}")
        sub = SimplicialComplex(keep, points=self._points)
        sub.filtration = [self.filtration[k][self.index(k, sub.simplices(k))]
                          for k in range(sub.dim + 1)]
        return sub

    @classmethod
    def from_networkx(cls, G, clique_dim: int = 2, points=None) -> SimplicialComplex:
        r"""The clique (flag) complex of a graph, up to dimension ``clique_dim``.

        .. math::

            X_k(G) = \{\sigma \subseteq V(G) : 1 \le |\sigma| \le k + 1,\;
            \{u, v\} \in E(G) \text{ for all } u \ne v \in \sigma\}

        with ``k = clique_dim``: every clique of at most ``k + 1`` nodes is a simplex. The top
        simplices are the maximal ones: the ``(k + 1)``-subsets of the larger maximal cliques
        and the maximal cliques with at most ``k + 1`` nodes, so the result is non-pure
        in general (an isolated node is a vertex, an edge in no triangle an edge).

        The maximal cliques come from :func:`networkx.find_cliques` (Bron-Kerbosch; the
        edges directly for ``clique_dim = 1``); the subsets, the faces and the lookup are
        numpy. Measured on the graph of a triangulated torus (45,000 nodes, 135,000 edges):
        0.35 s for ``find_cliques``, against 0.94 s for :func:`networkx.enumerate_all_cliques`
        stopped at 3 nodes. (A graph can have exponentially many maximal cliques while its
        truncated clique complex stays small, e.g. complete multipartite graphs; such graphs
        are not the target here.)

        Parameters
        ----------
        G : networkx.Graph
            Undirected, no self-loops, no parallel edges (``DiGraph`` and ``MultiGraph`` are
            refused). If every node is an integer in ``[0, 2**63 - 1]``, the nodes are the
            vertex labels (of any size); otherwise the nodes are relabelled ``0 .. n-1`` in
            insertion order (``list(G)``) and the original labels are kept in
            :attr:`node_labels`. Integer nodes are relabelled too when they carry positions
            and are sparse (largest node ``>= 4 n + 1024`` for ``n`` nodes): coordinates are
            indexed by label, and such labels would need an array of ``max + 1`` rows.
        clique_dim : int, default 2
            Largest simplex dimension, ``>= 1``.
        points : (N, d) float array, optional
            Vertex coordinates, indexed by vertex label (by insertion position after
            relabelling). Default: the node attribute ``position`` if every node has one
            (rows of labels that are not nodes are zero), else no points.

        Returns
        -------
        SimplicialComplex
            Of dimension at most ``clique_dim``; ``node_labels`` is set when relabelled.

        Raises
        ------
        ValueError
            ``G`` not a networkx graph, directed, a multigraph, empty or with a self-loop;
            ``clique_dim`` not an integer ``>= 1``; positions of different lengths; bad
            ``points``.

        Examples
        --------
        >>> import networkx as nx
        >>> SimplicialComplex.from_networkx(nx.cycle_graph(5)).betti_numbers()
        [1, 1]
        >>> sc = SimplicialComplex.from_networkx(nx.complete_graph(4), clique_dim=3)
        >>> sc.counts, sc.betti_numbers()
        ((4, 6, 4, 1), [1, 0, 0, 0])
        """
        import networkx as nx

        if not isinstance(G, nx.Graph):
            raise ValueError(f"G must be a networkx.Graph, got {type(G).__name__}")
        if G.is_directed():
            raise ValueError(f"G is a directed graph ({type(G).__name__}); a clique complex "
                             "needs an undirected graph: pass G.to_undirected()")
        if G.is_multigraph():
            raise ValueError(f"G is a multigraph ({type(G).__name__}); parallel edges have no "
                             "meaning in a simplicial complex: pass networkx.Graph(G)")
        k = as_int("clique_dim", clique_dim, 1)
        nodes = list(G)
        if not nodes:
            raise ValueError("G has no nodes; a complex needs at least one vertex")
        loop = next(iter(nx.selfloop_edges(G)), None)
        if loop is not None:
            raise ValueError(
                f"G has {nx.number_of_selfloops(G)} self-loop(s), the first at node "
                f"{loop[0]!r}; a simplex needs distinct vertices: remove them with "
                "G.remove_edges_from(list(networkx.selfloop_edges(G)))")
        keep = all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))
                   and 0 <= v <= _INT64_MAX for v in nodes)
        if keep and points is None and int(max(nodes)) >= 4 * len(nodes) + 1024 \
                and all(G.nodes[v].get("position") is not None for v in nodes):
            keep = False     # points indexed by such sparse labels would need max + 1 rows
        ids = None if keep else {v: i for i, v in enumerate(nodes)}
        if k == 1:
            cliques = [(v,) for v, deg in G.degree() if deg == 0]
            cliques.extend(G.edges())
        else:
            cliques = list(nx.find_cliques(G))
        sizes = np.fromiter(map(len, cliques), np.int64, count=len(cliques))
        flat = itertools.chain.from_iterable(cliques)
        if ids is not None:
            flat = map(ids.__getitem__, flat)
        flat = np.fromiter(flat, np.int64, count=int(sizes.sum()))
        start = np.cumsum(sizes) - sizes
        arrays = []
        for size in np.unique(sizes).tolist():
            rows = flat[start[sizes == size, None] + np.arange(size)]
            if size > k + 1:        # all (k+1)-subsets; shared ones are merged by the closure
                sub = np.array(list(itertools.combinations(range(size), k + 1)))
                rows = rows[:, sub].reshape(-1, k + 1)
            arrays.append(rows)
        if points is None:
            labels = np.arange(len(nodes)) if ids else np.array(nodes, dtype=np.int64)
            points = cls._positions(G, nodes, labels)
        sc = cls(arrays, points=points)
        sc.node_labels = None if keep else nodes
        return sc

    @staticmethod
    def _positions(G, nodes: list, labels: np.ndarray) -> np.ndarray | None:
        """(max label + 1, d) coordinates from the node attribute ``position``, or None if a
        node has none."""
        pos = [G.nodes[v].get("position") for v in nodes]
        if any(p is None for p in pos):
            return None
        try:
            P = np.array([np.asarray(p, dtype=np.float64).reshape(-1) for p in pos])
        except (TypeError, ValueError):
            raise ValueError("the node attribute 'position' must be a sequence of d real "
                             "numbers, the same d for every node") from None
        if P.ndim != 2:  # pragma: no cover - the reshape above makes every row 1D
            raise ValueError("the node attribute 'position' must be 1D per node")
        out = np.zeros((int(labels.max()) + 1, P.shape[1]))
        out[labels] = P
        return out

    # ------------------------------------------------------------------ topology
    def to_simplex_tree(self, *, compact: bool = False):
        """A :class:`gudhi.SimplexTree` holding the maximal simplices (filtration 0).

        Its vertices are the labels, or with ``compact=True`` the vertex rows ``0 .. n_0-1``
        (map back with ``vertices[r]``; look up with ``index(..., compact=True)``).

        Raises
        ------
        ValueError
            If ``compact`` is False and a label exceeds ``2**31 - 1``: gudhi stores vertices
            as 32-bit ints and would silently wrap it (``2**32`` becomes 0) or crash.
        """
        import gudhi

        if not compact and self._label_bound - 1 > _GUDHI_MAX_VERTEX:
            raise ValueError(
                f"the largest vertex label {self._label_bound - 1} does not fit gudhi's 32-bit "
                f"vertices (at most {_GUDHI_MAX_VERTEX}); use to_simplex_tree(compact=True), "
                "whose vertices are the rows 0 .. n_0-1 of sc.vertices")
        st = gudhi.SimplexTree()
        for k in range(self._dim, -1, -1):
            rows = self._rows[k] if compact else self.simplices(k)
            if k < self._dim:
                rows = rows[self.coface_count(k) == 0]
            if len(rows):
                st.insert_batch(np.ascontiguousarray(rows.T), np.zeros(len(rows)))
        return st

    def betti_numbers(self, field: int = 2) -> list[int]:
        """Betti numbers ``[b_0, ..., b_dim]`` with coefficients in Z/``field`` (gudhi).

        Computed by gudhi's persistent cohomology of the complex with every filtration value 0
        (``persistence_dim_max=True``, so the top dimension is included).

        Parameters
        ----------
        field : int, default 2
            A prime (2, 3, 5, ...). Fields 2 and 3 differ on non-orientable spaces with
            torsion (Klein bottle: [1, 2, 1] vs [1, 1, 0]).
        """
        if isinstance(field, (bool, np.bool_)) or not isinstance(field, (int, np.integer)) \
                or not 2 <= field <= MAX_FIELD or not is_prime(int(field)):
            # the range is checked first: trial division of a huge number would hang
            raise ValueError(f"field must be a prime number in [2, {MAX_FIELD}] (gudhi's "
                             f"coefficient fields), got {field!r}")
        field = int(field)
        if field not in self._betti_cache:
            st = self.to_simplex_tree(compact=True)      # any labels: rows fit gudhi's int
            st.compute_persistence(homology_coeff_field=field, min_persistence=-1.0,
                                   persistence_dim_max=True)
            b = list(st.betti_numbers())
            b = [int(x) for x in b[: self._dim + 1]] + [0] * (self._dim + 1 - len(b))
            self._betti_cache[field] = b
        return list(self._betti_cache[field])

    def euler_characteristic(self) -> int:
        r""":math:`\chi = \sum_k (-1)^k n_k`."""
        return int(sum((-1) ** k * n for k, n in enumerate(self.counts)))

    def connected_components(self) -> tuple[int, np.ndarray]:
        """Number of connected components and the component label of each vertex (row order).

        Computed once per complex (the complex is immutable); the labels are read-only."""
        if self._components is None:
            n0 = self.n_simplices(0)
            if self._dim == 0:
                ncomp, labels = n0, np.arange(n0)
            else:
                E = self._rows[1]
                G = sp.csr_matrix((np.ones(len(E), dtype=np.int8), (E[:, 0], E[:, 1])),
                                  shape=(n0, n0))
                ncomp, labels = csgraph.connected_components(G, directed=False)
            labels.setflags(write=False)
            self._components = (int(ncomp), labels)
        return self._components

    def top_components(self) -> tuple[int, np.ndarray]:
        """Connected components as labels of the top simplices (same numbering as vertices)."""
        ncomp, vlab = self.connected_components()
        return ncomp, vlab[self._rows[self._dim][:, 0]]

    @cached_property
    def is_closed(self) -> bool:
        """Pure, and every codimension-1 face lies in exactly two top simplices."""
        if self._dim == 0:
            return True
        return bool(self.is_pure and (self.coface_count(self._dim - 1) == 2).all())

    def _manifold_problem(self) -> str | None:
        """Why the complex is not a combinatorial manifold (with boundary), or None (cached)."""
        if "_manifold_problem_value" not in self.__dict__:
            self.__dict__["_manifold_problem_value"] = self._find_manifold_problem()
        return self.__dict__["_manifold_problem_value"]

    def _find_manifold_problem(self) -> str | None:
        n = self._dim
        if n == 0:
            return None
        if not self.is_pure:
            for k in range(n):
                free = np.nonzero(self.coface_count(k) == 0)[0]
                if free.size:
                    s = self.simplices(k)[free[0]].tolist()
                    return (f"the complex is not pure: {k}-simplex {s} is in no "
                            f"{n}-simplex")
        cc = self.coface_count(n - 1)
        bad = np.nonzero(cc > 2)[0]
        if bad.size:
            s = self.simplices(n - 1)[bad[0]].tolist()
            return (f"{n - 1}-simplex {s} lies in {int(cc[bad[0]])} {n}-simplices "
                    f"(a manifold allows at most 2); {bad.size} such face(s)")
        if n > 3:
            raise NotImplementedError(
                "manifold recognition is implemented for dimension <= 3 only "
                f"(this complex has dimension {n})")
        for j in range(n - 1):
            ncomp = self._star_components(j)
            bad = np.nonzero(ncomp != 1)[0]
            if bad.size:
                s = self.simplices(j)[bad[0]].tolist()
                what = "vertex" if j == 0 else f"{j}-simplex"
                return (f"{what} {s} is a pinch point: the {n}-simplices around it form "
                        f"{int(ncomp[bad[0]])} separate fans (its link is not connected)")
        if n == 3:
            # vertex links must be spheres (chi 2, interior) or discs (chi 1, boundary)
            chi = np.zeros(self.n_simplices(0), dtype=np.int64)
            for k in range(1, n + 1):
                v = self._rows[k].reshape(-1)            # vertex rows
                chi += (-1) ** (k - 1) * np.bincount(v, minlength=len(chi))
            on_bd = np.zeros(len(chi), dtype=bool)
            on_bd[self._rows[n - 1][cc == 1].reshape(-1)] = True
            want = np.where(on_bd, 1, 2)
            bad = np.nonzero(chi != want)[0]
            if bad.size:
                v = int(self._labels[bad[0]])
                return (f"vertex {v} has a link of Euler characteristic {int(chi[bad[0]])} "
                        f"(a manifold needs {int(want[bad[0]])}: a "
                        f"{'disc' if on_bd[bad[0]] else 'sphere'})")
        return None

    def _star_components(self, j: int) -> np.ndarray:
        """For each j-simplex, the number of components of its star (top simplices around it,
        adjacent through codimension-1 faces that contain it).

        The nodes are the corners ``(t, s)``: top simplex ``t`` with its local j-face ``s``
        (node ``t * C + s``, ``C = C(n+1, j+1)``). An interior codimension-1 face shared by
        ``t1`` and ``t2`` joins the corners of its j-faces in both: its q-th vertex sits at the
        same local position of the face in each, so the pairs come from a small table per
        local face, with no lookup. One connected-components pass over all corners; each
        component lies around one j-simplex, so counting components per simplex is a
        bincount (no sort). Needs every codimension-1 face in at most 2 top simplices.
        """
        n = self._dim
        m = self.n_simplices(n)
        combos_j = list(itertools.combinations(range(n + 1), j + 1))
        pos_j = {c: i for i, c in enumerate(combos_j)}
        C = len(combos_j)
        faces = list(itertools.combinations(range(n + 1), n))    # local codim-1 faces
        Bn = self.boundary(n)
        cc = np.diff(Bn.indptr)
        inner = np.nonzero(cc == 2)[0]
        p = Bn.indptr[inner]
        t1, t2 = Bn.indices[p].astype(np.int64), Bn.indices[p + 1].astype(np.int64)
        if self._entry_face is not None:          # the local faces, from the build
            c1, c2 = self._entry_face[p], self._entry_face[p + 1]
        else:
            T = self._top_faces(n - 1)
            c1 = np.argmax(T[t1] == inner[:, None], axis=1)
            c2 = np.argmax(T[t2] == inner[:, None], axis=1)
        a_list, b_list = [], []
        for Q in itertools.combinations(range(n), j + 1):
            lut = np.array([pos_j[tuple(f[q] for q in Q)] for f in faces], dtype=np.int64)
            a_list.append(t1 * C + lut[c1])
            b_list.append(t2 * C + lut[c2])
        a = np.concatenate(a_list) if a_list else np.zeros(0, dtype=np.int64)
        b = np.concatenate(b_list) if b_list else np.zeros(0, dtype=np.int64)
        G = sp.csr_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(m * C, m * C))
        ncomp, lab = csgraph.connected_components(G, directed=False)
        around = np.empty(ncomp, dtype=np.int64)
        around[lab] = self._top_faces(j).reshape(-1)     # the j-simplex of each component
        return np.bincount(around, minlength=self.n_simplices(j))

    @cached_property
    def is_manifold(self) -> bool:
        """Combinatorial manifold, possibly with boundary (dimension <= 3).

        Pure; every codimension-1 face in at most 2 top simplices; the star of every simplex of
        dimension <= dim-2 connected (surfaces: vertex links are cycles or paths; tet meshes:
        edge links are cycles or paths) and, for tet meshes, vertex links of Euler
        characteristic 2 (spheres) inside and 1 (discs) on the boundary.
        """
        return self._manifold_problem() is None

    def require_manifold(self, *, closed: bool = False, orientable: bool = False) -> None:
        """Raise :class:`~dec.TopologyError` naming the first defect, if any."""
        problem = self._manifold_problem()
        if problem is not None:
            raise TopologyError(f"not a manifold: {problem}")
        if closed and not self.is_closed:
            nb = self.n_boundary_components()
            raise TopologyError(
                f"the complex has a boundary ({nb} boundary component(s), "
                f"{int((self.coface_count(self._dim - 1) == 1).sum())} boundary "
                f"{self._dim - 1}-simplices); a closed {self._dim}-manifold is needed")
        if orientable:
            signs, why = self._orientation_signs()
            if signs is None:
                raise TopologyError(why)

    def _orientation_signs(self) -> tuple[np.ndarray | None, str | None]:
        """Consistent signs (relative to sorted order) per top simplex, or the reason none exist
        (cached)."""
        if "_orientation_value" not in self.__dict__:
            self.__dict__["_orientation_value"] = self._find_orientation_signs()
        return self.__dict__["_orientation_value"]

    def _find_orientation_signs(self) -> tuple[np.ndarray | None, str | None]:
        n = self._dim
        m = self.n_simplices(n)
        if n == 0:
            return np.ones(m, dtype=np.int8), None
        if not self.is_pure:
            return None, self._manifold_problem()
        cc = self.coface_count(n - 1)
        if (cc > 2).any():
            return None, self._manifold_problem()
        Bn = self.boundary(n)
        inner = np.nonzero(cc == 2)[0]
        p = Bn.indptr[inner]
        t1, t2 = Bn.indices[p], Bn.indices[p + 1]
        # s2 = r * s1 for consistency, r = -(induced sign in t1) * (induced sign in t2)
        # doubled graph: node t is "t with sign +", node t + m is "t with sign -"; r = +1 joins
        # (t1+, t2+) and (t1-, t2-), r = -1 joins (t1+, t2-) and (t1-, t2+)
        flip = np.where(Bn.data[p] * Bn.data[p + 1] > 0, m, 0)     # r = -1
        a = np.concatenate([t1, t1 + m])
        b = np.concatenate([t2 + flip, t2 + (m - flip)])
        G = sp.csr_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(2 * m, 2 * m))
        ncomp2, lab2 = csgraph.connected_components(G, directed=False)
        clash = np.nonzero(lab2[:m] == lab2[m:])[0]
        if clash.size:
            s = self.simplices(n)[clash[0]].tolist()
            return None, (f"the complex is not orientable: no consistent orientation exists "
                          f"around {n}-simplex {s} (e.g. a Moebius strip or Klein bottle)")
        # without a clash each piece of the dual graph is two components {t+}, {t-} of the
        # doubled one: the smaller of the two labels names the piece
        lab = np.minimum(lab2[:m], lab2[m:])
        ref = np.full(ncomp2, m, dtype=np.int64)
        np.minimum.at(ref, lab, np.arange(m))
        r_t = ref[lab]
        signs = np.where(lab2[:m] == lab2[r_t], 1, -1) * self._orientation[r_t]
        return signs.astype(np.int8), None

    @cached_property
    def is_orientable(self) -> bool:
        """True if the top simplices can be oriented consistently (every codimension-1 face in
        at most 2 of them, with opposite induced orientations where shared). False for
        non-pure or branching complexes."""
        return self._orientation_signs()[0] is not None

    def orient(self) -> SimplicialComplex:
        """A copy whose top simplices are consistently oriented, component by component.

        In each connected piece (top simplices linked through shared codimension-1 faces) the
        top simplex with the lowest index keeps its input orientation. Row order is kept.

        Raises
        ------
        TopologyError
            If the complex is not orientable, not pure, or branches.
        """
        signs, why = self._orientation_signs()
        if signs is None:
            raise TopologyError(why)
        rows = np.array(self.simplices(self._dim))
        if rows.shape[1] > 1:
            neg = signs < 0
            rows[neg, 0], rows[neg, 1] = rows[neg, 1].copy(), rows[neg, 0].copy()
        out = SimplicialComplex(rows, points=self._points)
        out.node_labels = self.node_labels
        return out

    def is_consistently_oriented(self) -> bool:
        """True if the input orientation of the top simplices is already consistent."""
        signs, _ = self._orientation_signs()
        if signs is None:
            return False
        B = self.boundary(self._dim, oriented=True)
        cc = self.coface_count(self._dim - 1) if self._dim else np.zeros(0)
        s = np.asarray(abs(B @ np.ones(B.shape[1]))).ravel()
        return bool(np.all(s[cc == 2] == 0))

    def boundary_faces(self) -> np.ndarray:
        """(b, dim) codimension-1 faces in exactly one top simplex, with the orientation that
        the input top simplices induce (outward normal first, as in Stokes' theorem)."""
        n = self._dim
        if n == 0:
            return np.zeros((0, 0), dtype=np.int64)
        B = self.boundary(n, oriented=True)
        cc = self.coface_count(n - 1)
        bd = np.nonzero(cc == 1)[0]
        sign = B.data[B.indptr[bd]]
        rows = np.array(self.simplices(n - 1)[bd])
        if rows.shape[1] > 1:
            neg = sign < 0
            rows[neg, 0], rows[neg, 1] = rows[neg, 1].copy(), rows[neg, 0].copy()
        return rows

    def boundary_complex(self) -> SimplicialComplex:
        """The boundary as a complex of dimension ``dim - 1`` (induced orientation).

        Raises
        ------
        ValueError
            If the complex is closed (its boundary is empty) or has dimension 0.
        """
        rows = self.boundary_faces()
        if len(rows) == 0:
            raise ValueError("the complex is closed: its boundary is empty")
        out = SimplicialComplex(rows, points=self._points)
        out.node_labels = self.node_labels
        return out

    def n_boundary_components(self) -> int:
        """Number of connected components of the boundary (0 if closed); for a surface, the
        number of boundary loops."""
        if self._dim == 0 or not (self.coface_count(self._dim - 1) == 1).any():
            return 0
        return self.boundary_complex().connected_components()[0]

    def genus(self) -> int:
        r"""Total genus of a closed orientable surface: :math:`g = b_1 / 2`.

        Cross-checked with :math:`\chi = 2 b_0 - b_1` and :math:`b_2 = b_0` (one per
        component). For several components this is the sum of their genera (see
        :meth:`component_genera`).

        Raises
        ------
        TopologyError
            If the complex is not a closed, orientable 2-manifold, or the Betti numbers and
            the Euler characteristic disagree.
        """
        if self._dim != 2:
            raise TopologyError(f"genus needs a surface (dimension 2), got dimension {self._dim}")
        self.require_manifold(closed=True, orientable=True)
        b0, b1, b2 = self.betti_numbers(2)
        chi = self.euler_characteristic()
        if b2 != b0 or chi != 2 * b0 - b1 or b1 % 2:
            raise TopologyError(f"inconsistent topology: Betti numbers {[b0, b1, b2]} and Euler "
                                f"characteristic {chi} do not fit a closed orientable surface")
        return b1 // 2

    def component_genera(self) -> np.ndarray:
        r"""Genus of each connected component of a closed orientable surface,
        :math:`g_c = (2 - \chi_c)/2`, in component-label order."""
        total = self.genus()
        ncomp, vlab = self.connected_components()
        chi = np.zeros(ncomp, dtype=np.int64)
        for k in range(3):
            first = self._rows[k][:, 0]                   # vertex rows
            chi += (-1) ** k * np.bincount(vlab[first], minlength=ncomp)
        g = (2 - chi) // 2
        if g.sum() != total:  # pragma: no cover - guarded by genus()
            raise TopologyError("per-component genera do not add up to b1/2")
        return g

    # ------------------------------------------------------------------ delegations
    def cohomology_basis(self, k: int = 1, **kwargs) -> np.ndarray:
        """``(n_1, b_1)`` closed, non-exact 1-cochains forming a basis of
        :math:`H^1(K; \\mathbb{R})`; see :func:`dec.cohomology.cohomology_basis`."""
        return _cohomology.cohomology_basis(self, k, **kwargs)

    def star(self, k: int, kind: str = "barycentric", *, points=None):
        """Hodge star of degree ``k`` (needs ``points``); see :func:`dec.metric.star`."""
        return _metric.star(self, k, kind, points=points)

    def laplacian(self, k: int, kind: str = "barycentric", *, points=None):
        """Weak Hodge Laplacian of degree ``k``; see :func:`dec.laplacian.laplacian`."""
        return _laplacian.laplacian(self, k, kind, points=points)

    def clear_cache(self) -> None:
        """Drop the cached metric operators (stars, dual volumes, Laplacians of every
        coordinate set). They are cached per value of the coordinates (see
        :mod:`dec.metric`); the combinatorial data (faces, boundary matrices, Betti numbers)
        is kept."""
        self._metric_cache.clear()

    def summary(self) -> dict:
        """Counts and topology as a plain dict (used by ``hodge topology --json``)."""
        counts = self.counts + (0,) * (4 - len(self.counts))
        closed = self.is_closed
        manifold = self.is_manifold if self._dim <= 3 else None
        orientable = self.is_orientable
        genus = None
        if self._dim == 2 and closed and manifold and orientable:
            genus = self.genus()
        return {
            "dimension": self._dim,
            "vertices": counts[0], "edges": counts[1], "faces": counts[2], "tets": counts[3],
            "betti": self.betti_numbers(2),
            "euler_characteristic": self.euler_characteristic(),
            "genus": genus,
            "closed": closed, "manifold": manifold, "orientable": orientable,
            "boundary_loops": self.n_boundary_components(),
            "components": self.connected_components()[0],
        }

    def __repr__(self) -> str:
        return f"SimplicialComplex(dim={self._dim}, counts={self.counts})"

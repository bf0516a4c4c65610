r"""A basis of the first real cohomology :math:`H^1(K;\mathbb{R})`, with dual homology cycles.

:func:`cohomology_basis` returns an ``(n_E, b_1)`` array whose columns are closed, non-exact
1-cochains (values on the rows of ``sc.simplices(1)``) representing a basis of
:math:`H^1 = \ker d_1 / \operatorname{im} d_0`. :func:`cohomology_generators` returns the same
basis in a :class:`CohomologyGenerators` object together with integer 1-cycles
:math:`z_1, \dots, z_{b_1}` such that :math:`\langle w_i, z_j \rangle = \delta_{ij}`.

Construction common to both methods
-----------------------------------
Let :math:`T` be a spanning forest of the vertex-edge graph: breadth first from one root per
connected component (one :func:`scipy.sparse.csgraph.breadth_first_order` from a virtual vertex
joined to every component's root, so no loop over components), or a minimum spanning forest
of given edge weights (:func:`scipy.sparse.csgraph.minimum_spanning_tree`). Every edge
:math:`e = [a, b]` (:math:`a < b`) not in :math:`T` closes the fundamental cycle

.. math:: z_e = [a, b] + \gamma_T(b \to a), \qquad \partial z_e = (b - a) + (a - b) = 0,

where :math:`\gamma_T(b \to a)` is the chain of the unique path from :math:`b` to :math:`a` in
:math:`T`. The returned cochain :math:`w_l` of a generator edge :math:`l \in L` satisfies

.. math:: w_l|_T = 0, \qquad w_l(l') = \delta_{l l'} \ (l' \in L), \qquad d_1 w_l = 0,

so :math:`\langle w_l, z_{l'} \rangle = w_l(l') + \sum_{\epsilon \in \gamma} \pm w_l(\epsilon)
= \delta_{l l'}`: the pairing matrix ``cycles.T @ cochains`` is the identity. Consequences:

* the classes :math:`[w_l]` are linearly independent in :math:`H^1` (a relation
  :math:`\sum c_l w_l = d_0 f` paired with :math:`z_{l'}` gives :math:`c_{l'} =
  \langle d_0 f, z_{l'}\rangle = \langle f, \partial z_{l'} \rangle = 0`), and none is exact;
* they span :math:`H^1`: a closed :math:`w` is cohomologous to one vanishing on :math:`T`
  (subtract :math:`d_0 f`, :math:`f` integrated along :math:`T`), and a closed cochain that
  vanishes on :math:`T` is determined by its values on :math:`L` (shown below for each method),
  so :math:`w - \sum_l w(l)\, w_l` vanishes on :math:`T \cup L`, hence everywhere.

Therefore ``b1 = len(L)`` is the real first Betti number, certified by the checks done before
returning (``d1 @ W`` zero to round-off over *all* triangles, ``boundary(1) @ Z == 0``,
``Z.T @ W == I``); a failing check raises instead of returning a wrong basis.

Method ``"tree-cotree"`` (closed orientable 2-manifolds)
--------------------------------------------------------
The triangles adjacent through edges *not* in :math:`T` form a connected graph per component
(cutting a closed surface along a tree does not disconnect it); let :math:`C` be a spanning
forest of it (the cotree: the edge :math:`\pi(t)` joins a non-root triangle :math:`t` to its
BFS parent). The leftover edges :math:`L = E \setminus (T \cup C)` number
:math:`|E| - (|V| - c) - (|F| - c) = 2c - \chi = \sum 2 g_i`. The closedness equations
:math:`(d_1 w)_t = 0` of the non-root triangles, in the unknowns :math:`w(\pi(s))`, read

.. math:: \sum_{s:\ s = t \text{ or } \operatorname{parent}(s) = t} d_1[t, \pi(s)]\, w(\pi(s))
          = - d_1[t, L]\, w_L ,

an upper triangular square system in dual-BFS order (parents first) with diagonal
:math:`d_1[t, \pi(t)] = \pm 1`. It is not solved as a matrix: summing the equations of the
dual subtree :math:`S(s)` below a triangle :math:`s` (with a consistent orientation
:math:`o`, propagated from the root along the cotree, the interior edges cancel) leaves
:math:`o_s d_1[s, \pi(s)]\, w(\pi(s)) + \sum_l o_a d_1[a, l]\, w(l) = 0` over the
generators with one side :math:`a` in :math:`S(s)`. So :math:`w_l` is :math:`\mp 1` on the
cotree edges of the dual-tree path between the two sides of :math:`l` and zero elsewhere:
exact integers, one sparse path per generator, found by walking all generators up the dual
tree in lockstep (one numpy step per level; the dense triangular solve with :math:`b_1`
right-hand sides took 8.6 s at 1e6 triangles with 101 generators).
The equation of each root triangle is implied by the others on an orientable component (the
consistently signed sum of all equations of a component is zero), and is verified.

Method ``"tree-cotree-boundary"`` (orientable 2-manifolds with or without boundary)
---------------------------------------------------------------------------------------
The same with one extra dual node ``OUT`` joined to each triangle through its non-tree
boundary edges: in a component with boundary the dual BFS tree is rooted at ``OUT``, so every
triangle has a cotree edge and every closedness equation is kept (none is redundant: the
triangles of a surface with boundary have independent equations, :math:`H^2 = 0`). The
leftover edges number :math:`|E| - (|V| - 1) - |F| = 1 - \chi = 2g + b - 1` per such
component. It is the fast path for open surfaces (one triangular solve instead of gudhi's
pairing and a sparse LU); ``"auto"`` keeps choosing ``"general"`` for them.

Method ``"general"`` (any complex: surfaces with boundary, non-orientable, tet meshes, ...)
-------------------------------------------------------------------------------------------
Filter the 2-skeleton as vertices (0), edges of :math:`T` (1), the other edges :math:`N` (2),
triangles (3) and run gudhi's persistence over :math:`\mathbb{Z}/p` (``prime``, default
:data:`LARGE_PRIME` = 3001; gudhi accepts primes up to 46337 but its set-up time grows like
:math:`p^2`: 9 ms for 3001, 0.1 s for 10007, 1.9 s for 46337, paid on every call). All tree
edges are 0-dimensional deaths (a forest has no cycle) and the edges of :math:`N` are all
1-dimensional births (the tree spans every component). The edges of :math:`N` are split into
:math:`P` (killed, paired with a triangle of :math:`K`) and :math:`L` (essential, infinite
death, :math:`|L| = b_1(\mathbb{Z}/p)`).

*The square matrix* :math:`d_1[K, P]` *is invertible.* By the persistence pairing, the boundary
columns :math:`\partial_2[:, K]` are a basis of :math:`\operatorname{im} \partial_2` over
:math:`\mathbb{Z}/p` (each positive triangle's boundary is a combination of earlier columns),
and the reduced matrix :math:`R[:, K] = \partial_2[:, K]\, M` (``M`` invertible: both are
bases of the same space) has in column :math:`t` its lowest non-zero entry (in filtration
order) at the edge paired with :math:`t`; these "pivots" are distinct and are exactly the rows
:math:`P`, so :math:`R[P, K]` is triangular with non-zero diagonal up to a permutation, and
:math:`\partial_2[P, K] = R[P, K] M^{-1}` is invertible mod :math:`p`; its integer determinant
is non-zero mod :math:`p`, hence non-zero over :math:`\mathbb{R}`. For a generator :math:`l`
the closedness rows :math:`K` give the square system

.. math:: d_1[K, P]\, w_P = - d_1[K, l],

solved with one SuperLU factorisation (:func:`dec.solvers.lu_factor`, COLAMD ordering) for
all :math:`b_1` right-hand sides. This also shows that a closed cochain vanishing on
:math:`T \cup L` vanishes. The remaining (positive) triangles are implied when
:math:`\operatorname{rank}_{\mathbb{Q}} \partial_2 = \operatorname{rank}_{\mathbb{Z}/p}
\partial_2`, i.e. when :math:`H_1(K;\mathbb{Z})` has no :math:`p`-torsion; this is not
assumed but checked (the residual over *all* triangles).

Why SuperLU on the square system and not the normal equations
:math:`d_1[:, P]^T d_1[:, P]\, w_P = -d_1[:, P]^T d_1[:, l]` through
:func:`dec.solvers.spd_factor` (CHOLMOD), measured on a thick torus shell of 10^6 Kuhn
tetrahedra (``|P|`` = 1.17e6): ``splu`` of :math:`d_1[K, P]` (COLAMD) takes 1.4 s with
:math:`L + U` holding 4.3e6 entries for 2.8e6 in the matrix (it is nearly triangular) and gives
the exact integers; CHOLMOD on the normal equations takes 29 s (3D fill-in) and misses the
integers by 2e-9 (squared condition number). On a 10^6-triangle torus both take 0.85 s. The
values are snapped to integers when all lie within :math:`10^{-8}` of one (the usual case; the
checks run on the returned values).

Only the 2-skeleton enters: :math:`H^1` and the edge-triangle pairs do not depend on the
higher simplices, so tetrahedra are never given to gudhi.

Betti numbers over several fields
---------------------------------
By the universal coefficient theorem :math:`b_1(\mathbb{Z}/q) = \operatorname{rank} H_1 +
t_q`, with :math:`t_q` the number of :math:`q`-primary torsion summands of
:math:`H_1(K;\mathbb{Z})`, so :math:`b_1(\mathbb{R}) \le b_1(\mathbb{Z}/q)` for every prime. With
``check_betti=True`` (default) :math:`b_1` over :math:`\mathbb{Z}/2` is computed too:

* equal values: the common value (certified by the checks above);
* :math:`b_1(\mathbb{Z}/2) > b_1(\mathbb{Z}/p)`: 2-torsion (Klein bottle, projective plane):
  the real Betti number is the :math:`\mathbb{Z}/p` one, which the checks certify; the basis
  has :math:`b_1(\mathbb{Z}/p)` columns (Klein bottle: 1) and ``.betti`` records both values;
* :math:`b_1(\mathbb{Z}/2) < b_1(\mathbb{Z}/p)`: :math:`H_1` has :math:`p`-torsion and the real
  :math:`b_1` is not determined by these two fields: :class:`~dec.TopologyError`.
"""

from __future__ import annotations

import gc
from dataclasses import dataclass, field
from itertools import chain
from operator import itemgetter
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from dec._validate import as_complex, as_field, is_prime
from dec.errors import SolverError, TopologyError
from dec.solvers import lu_factor

if TYPE_CHECKING:
    from dec.complex import SimplicialComplex

__all__ = [
    "LARGE_PRIME",
    "METHODS",
    "CohomologyGenerators",
    "cohomology_basis",
    "cohomology_generators",
]

#: Default prime field of the persistence pairing. Any odd prime not dividing the torsion of
#: H_1 works, and a wrong one is detected (module docstring); gudhi accepts primes <= 46337
#: with a set-up cost growing like p**2 (9 ms for 3001, 0.1 s for 10007, 1.9 s for 46337).
LARGE_PRIME = 3001
_MAX_PRIME = 46337
#: Accepted values of ``method``.
METHODS = ("auto", "tree-cotree", "general", "tree-cotree-boundary")
_RESIDUAL_TOL = 1e-10
_SNAP_TOL = 1e-8


@dataclass(frozen=True, eq=False)
class CohomologyGenerators:
    r"""A basis of :math:`H^1(K;\mathbb{R})` and dual integer 1-cycles.

    Attributes
    ----------
    cochains : (n_E, b1) float64 array
        Closed 1-cochains :math:`w_j` (rows: ``sc.simplices(1)``), zero on the spanning
        forest and :math:`w_j(l_i) = \delta_{ij}` on the generator edges.
    cycles : (n_E, b1) int64 array
        1-cycles :math:`z_j = l_j + \gamma_T(b_j \to a_j)` (generator edge :math:`l_j =
        [a_j, b_j]` plus the path back through the spanning forest), :math:`\partial z_j = 0`
        and ``cycles.T @ cochains == I``.
    generator_edges : (b1,) int64 array
        Edge rows :math:`l_j`.
    tree_edges : (n_V - b0,) int64 array
        Edge rows of the spanning forest :math:`T`.
    method : str
        ``"tree-cotree"`` or ``"general"`` (the method actually used).
    betti : dict
        :math:`b_1` per coefficient field that was computed, e.g. ``{2: 2, 3001: 1}`` for a
        Klein bottle; empty for tree-cotree with ``check_betti=False``.
    residual : float
        :math:`\max_j \lVert d_1 w_j \rVert_\infty / \lVert w_j \rVert_\infty` (checked
        below ``1e-10``).
    """

    cochains: np.ndarray
    cycles: np.ndarray
    generator_edges: np.ndarray
    tree_edges: np.ndarray
    method: str
    betti: dict = field(default_factory=dict)
    residual: float = 0.0

    @property
    def b1(self) -> int:
        """Number of generators (the real first Betti number)."""
        return int(self.cochains.shape[1])

    def pairing(self) -> np.ndarray:
        r"""The ``(b1, b1)`` matrix :math:`\langle w_j, z_i \rangle` = ``cycles.T @ cochains``
        (the identity)."""
        out = self.cycles.T.astype(np.float64) @ self.cochains
        return out.toarray() if sp.issparse(out) else np.asarray(out)


# ---------------------------------------------------------------------- public functions
def cohomology_basis(sc: SimplicialComplex, k: int = 1, method: str = "auto", tree="bfs", *,
                     root: int | None = None, check_betti: bool = True,
                     prime: int = LARGE_PRIME, sparse: bool = False) -> np.ndarray:
    r"""Closed, non-exact 1-cochains whose classes are a basis of :math:`H^1(K;\mathbb{R})`.

    Parameters
    ----------
    sc : SimplicialComplex
        Any complex of dimension >= 1 (dimension 0 gives an empty ``(0, 0)`` basis).
    k : int, default 1
        Cohomology degree; only ``k = 1`` is implemented.
    method : {"auto", "tree-cotree", "general", "tree-cotree-boundary"}
        ``"auto"`` uses tree-cotree on closed orientable 2-manifolds and ``"general"``
        otherwise (see the module docstring for both).
    tree : {"bfs", "mst"} or (n_E,) array of edge weights
        Primal spanning forest: breadth first from one root per component (``"bfs"``),
        minimum spanning forest of the edge lengths (``"mst"``, needs ``sc.points``), or of the
        given weights.
    root : int, optional
        Vertex label used as the root of its component's tree (the lowest label of each
        component otherwise).
    check_betti : bool, default True
        Cross-check :math:`b_1` with gudhi over :math:`\mathbb{Z}/2` and
        :math:`\mathbb{Z}/p` (the general method always runs the latter).
    prime : int, default :data:`LARGE_PRIME` (3001)
        The odd prime :math:`p` of the persistence pairing (at most 46337, gudhi's limit).
    sparse : bool, default False
        Return the cochains (and, from :func:`cohomology_generators`, the cycles) as
        ``scipy.sparse`` CSC matrices. Tree-cotree cochains are supported on one dual-tree
        path each (about :math:`\sqrt{|F|}` edges on a mesh of a surface), so at 1e6
        triangles with 101 generators the dense array (1.2 GB) is a thousand times larger.

    Returns
    -------
    W : (n_E, b1) float64 array
        Column :math:`w_j` satisfies :math:`d_1 w_j = 0` (to round-off; exactly for integer
        values), and :math:`[w_1], \dots, [w_{b_1}]` are independent modulo
        :math:`\operatorname{im} d_0` with :math:`b_1 = \dim H^1(K;\mathbb{R})`. Values are
        integers in the usual cases. The dual cycles are in :func:`cohomology_generators`.

    Raises
    ------
    NotImplementedError
        For ``k != 1``.
    TopologyError
        ``method="tree-cotree"`` on a complex that is not a closed orientable 2-manifold, or
        :math:`b_1` differing over :math:`\mathbb{Z}/2` and :math:`\mathbb{Z}/p` in a way
        that leaves the real :math:`b_1` undetermined, or a failed closedness check caused by
        :math:`p`-torsion in :math:`H_1` (retry with another ``prime``).
    SolverError
        If a numerical check fails (residual, pairing, boundary of the cycles).

    Examples
    --------
    >>> import numpy as np
    >>> i, j = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
    >>> v = lambda a, b: (a % 4) * 4 + b % 4
    >>> F = np.concatenate([np.stack([v(i, j), v(i + 1, j), v(i + 1, j + 1)], -1),
    ...                     np.stack([v(i, j), v(i + 1, j + 1), v(i, j + 1)], -1)]).reshape(-1, 3)
    >>> W = cohomology_basis(SimplicialComplex(F))
    >>> W.shape
    (48, 2)
    """
    return cohomology_generators(sc, k, method, tree, root=root, check_betti=check_betti,
                                 prime=prime, sparse=sparse).cochains


def cohomology_generators(sc: SimplicialComplex, k: int = 1, method: str = "auto", tree="bfs",
                          *, root: int | None = None,
                          check_betti: bool = True,
                          prime: int = LARGE_PRIME,
                          sparse: bool = False) -> CohomologyGenerators:
    r"""Basis of :math:`H^1(K;\mathbb{R})` with dual cycles, as a :class:`CohomologyGenerators`.

    Same parameters as :func:`cohomology_basis`. The result holds ``cochains`` (the array
    :func:`cohomology_basis` returns), integer ``cycles`` with ``cycles.T @ cochains == I``,
    ``generator_edges``, ``tree_edges``, the ``method`` used, the Betti numbers per field and
    the closedness ``residual``.
    """
    sc = as_complex(sc, "sc", error=TypeError)
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
        raise TypeError(f"k must be an integer, got {k!r}")
    if k != 1:
        raise NotImplementedError(
            f"cohomology_basis is implemented for k = 1 only (got k = {k}); H^0 is spanned by "
            "the indicator cochains of the connected components (sc.connected_components())")
    if isinstance(prime, bool) or not isinstance(prime, (int, np.integer)) \
            or not 2 < prime <= _MAX_PRIME or not is_prime(int(prime)):
        raise ValueError(f"prime must be an odd prime <= {_MAX_PRIME}, got {prime!r}")
    prime = int(prime)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if sc.dim < 1:
        z = np.zeros((0, 0))
        return CohomologyGenerators(z, z.astype(np.int64), np.zeros(0, np.int64),
                                    np.zeros(0, np.int64), "general", {}, 0.0)
    if method == "auto":
        method = "tree-cotree" if _is_closed_orientable_surface(sc) else "general"
    elif method in ("tree-cotree", "tree-cotree-boundary"):
        _require_orientable_surface(sc, closed=method == "tree-cotree")

    forest = _Forest(sc, tree, root)
    if method in ("tree-cotree", "tree-cotree-boundary"):
        W, gens, betti = _tree_cotree(sc, forest, check_betti, prime)
    else:
        W, gens, betti = _general(sc, forest, check_betti, prime)
        W = sp.csc_matrix(W)
    Z = forest.cycles(gens)
    residual = _verify(sc, W, Z, gens, method, prime)
    if not sparse:
        W, Z = W.toarray(), Z.toarray()
    return CohomologyGenerators(W, Z, gens, forest.tree_edges, method, betti, residual)


# ---------------------------------------------------------------------- topology checks
def _is_closed_orientable_surface(sc: SimplicialComplex) -> bool:
    return bool(sc.dim == 2 and sc.is_closed and sc.is_manifold and sc.is_orientable)


def _require_orientable_surface(sc: SimplicialComplex, *, closed: bool) -> None:
    """Refuse what tree-cotree cannot do: not a 2-manifold, not orientable, or (``closed``)
    a surface with boundary; the message names the method and the alternative."""
    base = ("method='tree-cotree' needs a closed orientable 2-manifold (use method='general')"
            if closed else "method='tree-cotree-boundary' needs an orientable 2-manifold, "
                           "closed or with boundary (use method='general')")
    if sc.dim != 2:
        raise TopologyError(f"{base}; the complex has dimension {sc.dim}")
    if not sc.is_manifold:
        try:
            sc.require_manifold()
        except TopologyError as exc:
            raise TopologyError(f"{base}; {exc}") from None
    if closed and not sc.is_closed:
        nb = int((sc.coface_count(1) == 1).sum())
        raise TopologyError(f"{base}; the surface has a boundary ({nb} boundary edges)")
    if not sc.is_orientable:
        raise TopologyError(f"{base}; the surface is not orientable")


# ---------------------------------------------------------------------- spanning forest
class _Forest:
    """Rooted spanning forest of the vertex-edge graph (vertex rows, not labels)."""

    def __init__(self, sc: SimplicialComplex, tree, root) -> None:
        nV = sc.n_simplices(0)
        E = sc.simplices(1)
        nE = len(E)
        labels = sc.vertices
        ev = sc.index(0, E.reshape(-1, 1)).reshape(-1, 2)      # vertex rows, ev[:, 0] < ev[:, 1]
        self.sc, self.ev, self.labels = sc, ev, labels
        ncomp, comp = sc.connected_components()
        reps = np.unique(comp, return_index=True)[1]
        if root is not None:
            if isinstance(root, bool) or not isinstance(root, (int, np.integer)):
                raise TypeError(f"root must be a vertex label (int), got {root!r}")
            r = sc.index(0, np.array([[int(root)]]), missing="mask")[0]
            if r < 0:
                raise ValueError(f"root {root} is not a vertex of the complex")
            reps[comp[r]] = r
        weights = _tree_weights(sc, tree, E, nE)
        if weights is None:
            graph_edges = ev
        else:
            # MST is invariant under adding a constant: make every weight > 0 (scipy drops 0s)
            span = float(weights.max() - weights.min()) if nE else 0.0
            data = weights - weights.min() + (span if span > 0 else 1.0)
            G = sp.csr_matrix((data, (ev[:, 0], ev[:, 1])), shape=(nV, nV))
            M = csgraph.minimum_spanning_tree(G).tocoo()
            graph_edges = np.stack([np.minimum(M.row, M.col), np.maximum(M.row, M.col)], 1)
        # one BFS from a virtual root joined to one vertex per component
        vr = nV
        a = np.concatenate([graph_edges[:, 0], np.full(ncomp, vr)])
        b = np.concatenate([graph_edges[:, 1], reps])
        A = sp.csr_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(nV + 1, nV + 1))
        order, pred = csgraph.breadth_first_order(A, vr, directed=False,
                                                  return_predecessors=True)
        if len(order) != nV + 1:  # pragma: no cover - reps cover every component
            raise RuntimeError("internal error: the spanning forest misses vertices")
        pred = pred[:nV].astype(np.int64)
        is_root = pred == vr
        pred[is_root] = np.nonzero(is_root)[0]                  # roots point to themselves
        self.pred = pred
        child = np.nonzero(~is_root)[0]
        tedge = np.full(nV, -1, dtype=np.int64)
        tedge[child] = sc.index(1, np.stack([labels[child], labels[pred[child]]], 1))
        self.tedge = tedge
        self.tree_edges = np.sort(tedge[child])
        in_tree = np.zeros(nE, dtype=bool)
        in_tree[self.tree_edges] = True
        self.in_tree = in_tree
        self.ncomp = ncomp
        self.depth = _depths(pred)

    def cycles(self, gens: np.ndarray) -> sp.csc_matrix:
        r"""Integer cycles :math:`z_l = [a, b] + \gamma_T(b \to a)`, shape ``(n_E, len(gens))``
        (sparse: one tree path each).

        Walks all generators up the tree in lockstep (one numpy step per tree level)."""
        nE, g = len(self.ev), len(gens)
        pred, depth, tedge = self.pred, self.depth, self.tedge
        u = self.ev[gens, 0].copy()      # a: path LCA -> a, traversed pred[u] -> u
        v = self.ev[gens, 1].copy()      # b: path b -> LCA, traversed v -> pred[v]
        cols = np.arange(g)
        rows_l, cols_l, vals_l = [gens], [cols], [np.ones(g, dtype=np.int64)]
        for mv, mu in _lockstep_to_lca(u, v, pred, depth):
            pv, pu = pred[v[mv]], pred[u[mu]]
            rows_l += [tedge[v[mv]], tedge[u[mu]]]
            cols_l += [cols[mv], cols[mu]]
            vals_l += [np.where(v[mv] < pv, 1, -1), np.where(pu < u[mu], 1, -1)]
        Z = sp.csc_matrix((np.concatenate(vals_l).astype(np.int64),
                           (np.concatenate(rows_l), np.concatenate(cols_l))), shape=(nE, g))
        Z.sum_duplicates()
        return Z


def _lockstep_to_lca(u: np.ndarray, v: np.ndarray, par: np.ndarray, depth: np.ndarray):
    """Walk the node pairs ``(u[i], v[i])`` of a rooted forest up to their lowest common
    ancestors in lockstep, one numpy step per level: yields the masks ``(mv, mu)`` of the pairs
    whose ``v`` resp. ``u`` steps now (the deeper one, both at equal depth), then moves those
    nodes to their parents (``u`` and ``v`` are updated in place)."""
    while True:
        active = u != v
        if not active.any():
            return
        mv = active & (depth[v] >= depth[u])
        mu = active & (depth[u] >= depth[v])
        yield mv, mu
        v[mv], u[mu] = par[v[mv]], par[u[mu]]


def _tree_weights(sc: SimplicialComplex, tree, E: np.ndarray, nE: int) -> np.ndarray | None:
    if isinstance(tree, str):
        if tree == "bfs":
            return None
        if tree == "mst":
            if sc.points is None:
                raise ValueError("tree='mst' uses edge lengths and needs sc.points; build the "
                                 "complex with points=... or pass an (n_E,) weight array")
            P = sc.points
            return np.linalg.norm(P[E[:, 1]] - P[E[:, 0]], axis=1)
        raise ValueError(f"tree must be 'bfs', 'mst' or an (n_E,) weight array, got {tree!r}")
    return as_field(tree, "tree weights", nE, what="edge")


def _depths(pred: np.ndarray) -> np.ndarray:
    """Depth of every node of a forest given parents (roots are their own parent), by pointer
    jumping: O(n log depth)."""
    n = len(pred)
    par = pred.copy()
    dist = (par != np.arange(n)).astype(np.int64)
    while True:
        nxt = par[par]
        if np.array_equal(nxt, par):
            return dist
        dist = dist + dist[par]
        par = nxt


# ---------------------------------------------------------------------- tree-cotree
def _tree_cotree(sc: SimplicialComplex, forest: _Forest, check_betti: bool, prime: int):
    r"""Tree-cotree on an orientable surface. The dual graph has the triangles as nodes, the
    non-tree interior edges as arcs, and (surfaces with boundary) one extra node ``OUT`` with
    an arc through every non-tree boundary edge; a BFS spanning tree of it, rooted at ``OUT``
    in components with boundary and at one triangle in closed ones, gives each non-root
    triangle its cotree edge (to its parent). The leftover edges are the generators:
    :math:`|E| - (|V| - c) - (|F| + 1 - c_{dual})` of them, :math:`b_1 = 2g` per closed
    component and :math:`2g + b - 1` per component with boundary (the closedness equations of
    every triangle are then independent: none is dropped)."""
    nE, nF = sc.n_simplices(1), sc.n_simplices(2)
    B2 = sc.boundary(2)                       # (n_E, n_F), two entries per row (one: boundary)
    cnt = np.diff(B2.indptr)
    OUT = nF
    t1 = B2.indices[B2.indptr[:-1]]
    second = np.minimum(B2.indptr[:-1] + 1, max(len(B2.indices) - 1, 0))
    t2 = np.where(cnt == 2, B2.indices[second], OUT)
    has_out = bool((cnt == 1).any())
    nodes = nF + 1                            # OUT is an isolated node when closed
    free = np.nonzero(~forest.in_tree)[0]     # dual graph: triangles through non-tree edges
    a, b = t1[free], t2[free]
    D = sp.csr_matrix((np.ones(len(free), dtype=np.int8), (a, b)), shape=(nodes, nodes))
    ndual, dlab = csgraph.connected_components(D, directed=False)
    if not has_out:                           # OUT is its own (isolated) component: drop it
        keep = np.arange(ndual) != dlab[OUT]
    else:
        keep = np.ones(ndual, dtype=bool)
    reps = np.unique(dlab, return_index=True)[1]
    if has_out:
        reps[dlab[OUT]] = OUT                 # the boundary is the root of its component
    reps = reps[keep]
    ndual = int(keep.sum())
    vr = nodes
    Dv = sp.csr_matrix((np.ones(len(free) + ndual, dtype=np.int8),
                        (np.concatenate([a, np.full(ndual, vr)]), np.concatenate([b, reps]))),
                       shape=(nodes + 1, nodes + 1))
    order, dpred = csgraph.breadth_first_order(Dv, vr, directed=False, return_predecessors=True)
    tt = order[1:]
    tt = tt[(dpred[tt] != vr) & (tt != OUT)]  # non-root triangles, parents before children
    # cotree edge pi(t) joining t to its parent: look up the key of the node pair (a triangle
    # and OUT may share several boundary edges: any one of them is its cotree edge)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo.astype(np.int64) * (nodes + 1) + hi
    srt = np.argsort(key, kind="stable")
    p = dpred[tt]
    qkey = np.minimum(tt, p).astype(np.int64) * (nodes + 1) + np.maximum(tt, p)
    pos = np.searchsorted(key[srt], qkey)
    cot = free[srt[pos]]
    is_gen = ~forest.in_tree
    is_gen[cot] = False
    gens = np.nonzero(is_gen)[0]
    n_closed = ndual - (1 if has_out else 0)  # dual components rooted at a triangle
    b1_count = forest.ncomp + n_closed - sc.euler_characteristic()
    if len(gens) != b1_count:  # pragma: no cover - orientable surfaces
        raise TopologyError(
            f"tree-cotree left {len(gens)} generator edges and {ndual} dual components, "
            f"expected c + c_closed - chi = {b1_count}")
    betti = {}
    if check_betti:
        # an orientable surface has torsion-free homology, so b1 over Z/2 is the real b1:
        # reuse the complex's cached gudhi Betti numbers instead of a filtered re-run
        b1_z2 = sc.betti_numbers(2)[1]
        if b1_z2 != len(gens):
            raise TopologyError(f"gudhi gives b1 = {b1_z2} (Z/2) but tree-cotree found "
                                f"{len(gens)} generators")
        betti = {2: b1_z2}
    # the cocycles from the dual tree (module docstring): w_l(pi(s)) = -o_s B[pi(s), s]
    # o_a B[l, a] for the triangles s on the dual path from a side a of l up to the meeting
    # node (the other side, the lowest common ancestor or OUT), o the orientation propagated
    # along the dual tree
    second_sign = np.where(cnt == 2, B2.data[second], 0.0)
    first_sign = B2.data[B2.indptr[:-1]]
    par = np.arange(nodes + 1)
    par[tt] = dpred[tt]
    cot_of = np.full(nodes + 1, -1, dtype=np.int64)
    cot_of[tt] = cot
    # sign of each triangle in its cotree edge, and of its parent (when a triangle)
    s_self = np.where(t1[cot] == tt, first_sign[cot], second_sign[cot])
    p_tri = par[tt] != OUT
    s_par = np.where(t1[cot] == par[tt], first_sign[cot], second_sign[cot])
    rel = np.ones(nodes + 1, dtype=np.int8)
    rel[tt[p_tri]] = (-s_self[p_tri] * s_par[p_tri]).astype(np.int8)
    orient, depth = _path_products(par, rel)
    own = np.zeros(nodes + 1, dtype=np.int8)           # o_s B[pi(s), s]
    own[tt] = (orient[tt] * s_self).astype(np.int8)
    W = _dual_walk(par, depth, cot_of, own, orient, gens, t1, t2, first_sign, second_sign,
                   nE)
    return W, gens, betti


def _path_products(par: np.ndarray, rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Products of ``rel`` (+-1) and depths along the paths to the roots of a forest given
    by parents (roots are their own parent), by pointer jumping: O(n log depth)."""
    n = len(par)
    par = par.copy()
    prod = rel.copy()
    dist = (par != np.arange(n)).astype(np.int64)
    while True:
        nxt = par[par]
        if np.array_equal(nxt, par):
            return prod, dist
        prod = prod * prod[par]
        dist = dist + dist[par]
        par = nxt


def _dual_walk(par, depth, cot_of, own, orient, gens, t1, t2, first_sign, second_sign, nE):
    """Sparse ``(n_E, len(gens))`` cocycles: 1 on the generator edge, and on the cotree edge
    of every triangle on the dual-tree path between the two sides of the generator (all
    generators walked up in lockstep, one numpy step per level)."""
    g = len(gens)
    u, v = t1[gens].copy(), t2[gens].copy()
    su = (orient[u] * first_sign[gens]).astype(np.int8)         # o_a B[l, a], side u
    sv = (orient[v] * second_sign[gens]).astype(np.int8)        # side v (0 for OUT)
    cols = np.arange(g)
    rows_l, cols_l, vals_l = [gens], [cols], [np.ones(g)]
    for mv, mu in _lockstep_to_lca(u, v, par, depth):
        for m_, x, sx in ((mv, v, sv), (mu, u, su)):
            nodes = x[m_]
            rows_l.append(cot_of[nodes])
            cols_l.append(cols[m_])
            vals_l.append(-(own[nodes] * sx[m_]).astype(np.float64))
    W = sp.csc_matrix((np.concatenate(vals_l), (np.concatenate(rows_l), np.concatenate(cols_l))),
                      shape=(nE, g))
    W.sum_duplicates()
    return W


# ---------------------------------------------------------------------- general method
def _filtered_skeleton(sc: SimplicialComplex, forest: _Forest):
    """gudhi SimplexTree of the 2-skeleton: vertices 0, tree edges 1, other edges 2,
    triangles 3."""
    import gudhi

    st = gudhi.SimplexTree()
    st.insert_batch(np.ascontiguousarray(sc.vertex_rows(0).T), np.zeros(sc.n_simplices(0)))
    st.insert_batch(np.ascontiguousarray(sc.vertex_rows(1).T),
                    np.where(forest.in_tree, 1.0, 2.0))
    if sc.dim >= 2:
        st.insert_batch(np.ascontiguousarray(sc.vertex_rows(2).T),
                        np.full(sc.n_simplices(2), 3.0))
    return st


def _persistence(st, field: int, top: int) -> None:
    # persistence_dim_max is needed only when edges are the top simplices (a graph): with
    # triangles present, H^0 and H^1 are computed and H^2 (not needed) is skipped
    st.compute_persistence(homology_coeff_field=field, min_persistence=-1.0,
                           persistence_dim_max=top < 2)


def _essential_b1(st) -> int:
    b = st.betti_numbers()              # numbers of infinite intervals, counted by gudhi
    return int(b[1]) if len(b) > 1 else 0


def _compare_fields(b2: int, bp: int, prime: int) -> None:
    if b2 < bp:
        raise TopologyError(
            f"b1 is {b2} over Z/2 but {bp} over Z/{prime}: H_1 has {prime}-torsion, so the "
            f"real b1 (at most {b2}) is not determined by these two fields; retry with "
            "another prime=...")


def _betti_check(sc: SimplicialComplex, forest: _Forest, expected: int, prime: int) -> dict:
    st = _filtered_skeleton(sc, forest)
    top = min(sc.dim, 2)
    betti = {}
    for q in (2, prime):
        _persistence(st, q, top)
        betti[q] = _essential_b1(st)
    _compare_fields(betti[2], betti[prime], prime)
    if betti[prime] != expected:
        raise TopologyError(f"gudhi gives b1 = {betti} per field but tree-cotree found "
                            f"{expected} generators")
    return betti


def _general(sc: SimplicialComplex, forest: _Forest, check_betti: bool, prime: int):
    nE = sc.n_simplices(1)
    top = min(sc.dim, 2)
    st = _filtered_skeleton(sc, forest)
    _persistence(st, prime, top)
    ess, killed, killers = _edge_pairs(sc, st)
    betti = {prime: len(ess)}
    n_free = nE - len(forest.tree_edges)
    births = np.concatenate([ess, killed])
    if len(births) != n_free or forest.in_tree[births].any():  # pragma: no cover
        raise RuntimeError("internal error: gudhi's pairing does not use the spanning forest")
    if check_betti:
        _persistence(st, 2, top)
        betti[2] = _essential_b1(st)
        _compare_fields(betti[2], betti[prime], prime)
    gens = np.sort(ess)
    W = np.zeros((nE, len(gens)))
    W[gens, np.arange(len(gens))] = 1.0
    if len(gens) and len(killed):
        rows = sc.d(1)[killers]
        A = rows[:, killed].tocsc()
        rhs = -(rows[:, gens].toarray())
        try:
            lu = lu_factor(A)
        except SolverError as exc:  # pragma: no cover - invertible by the pairing argument
            raise SolverError(f"the square system d1[K, P] is singular: {exc}") from exc
        X = lu.solve(rhs).reshape(len(killed), len(gens))
        res = np.abs(A @ X - rhs).max()
        if not np.isfinite(res) or res > _RESIDUAL_TOL * max(1.0, np.abs(X).max()):
            raise SolverError(f"the sparse LU solve of d1[K, P] is inaccurate (residual "
                              f"{res:.3e})", residual=float(res))
        W[killed] = _snap(X)
    return W, gens, betti


def _edge_pairs(sc: SimplicialComplex, st):
    """(essential edges, killed edges, killer triangles) as row arrays from gudhi's pairs.

    ``st.persistence_pairs()`` is a Python list of ``(birth, death)`` vertex lists. It is
    flattened with C-level iteration (``map``/``chain`` into ``np.fromiter``) and then sliced
    with numpy; the garbage collector is paused meanwhile (the ~10^6 small lists otherwise
    trigger repeated full collections: 1.7 s instead of 0.25 s for 750k pairs)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        pairs = st.persistence_pairs()
        n = len(pairs)
        births = list(map(itemgetter(0), pairs))
        deaths = list(map(itemgetter(1), pairs))
        del pairs
        lb = np.fromiter(map(len, births), np.int64, count=n)
        ld = np.fromiter(map(len, deaths), np.int64, count=n)
        fb = np.fromiter(chain.from_iterable(births), np.int64, count=int(lb.sum()))
        fd = np.fromiter(chain.from_iterable(deaths), np.int64, count=int(ld.sum()))
        del births, deaths
    finally:
        if enabled:
            gc.enable()
    ob = np.cumsum(lb) - lb
    od = np.cumsum(ld) - ld
    edge = lb == 2
    ess = np.nonzero(edge & (ld == 0))[0]
    fin = np.nonzero(edge & (ld == 3))[0]
    # gudhi's tree holds vertex rows (labels of any size are compacted first)
    ess_rows = sc.index(1, fb[ob[ess, None] + np.arange(2)], compact=True)
    killed = sc.index(1, fb[ob[fin, None] + np.arange(2)], compact=True)
    if sc.dim < 2:                         # a graph: nothing is killed
        return ess_rows, killed, np.zeros(0, dtype=np.int64)
    killers = sc.index(2, fd[od[fin, None] + np.arange(3)], compact=True)
    return ess_rows, killed, killers


def _snap(X: np.ndarray) -> np.ndarray:
    """Round to integers when every value is within 1e-8 of one (removes round-off)."""
    R = np.rint(X) + 0.0          # + 0.0 turns -0.0 into 0.0
    return R if X.size == 0 or np.abs(X - R).max() <= _SNAP_TOL else X


# ---------------------------------------------------------------------- verification
def _verify(sc: SimplicialComplex, W: sp.csc_matrix, Z: sp.csc_matrix, gens: np.ndarray,
            method: str, prime: int) -> float:
    r"""The checks of the module docstring on sparse ``W`` (cochains) and ``Z`` (cycles):
    :math:`d_1 W = 0` over all triangles, :math:`\partial_1 Z = 0`, :math:`Z^T W = I`."""
    g = W.shape[1]
    if g == 0:
        return 0.0
    scale = abs(W).max(axis=0).toarray().reshape(-1)
    residual = 0.0
    if sc.dim >= 2:
        R = abs(sc.d(1) @ W).tocsc()
        per = R.max(axis=0).toarray().reshape(-1) / scale
        residual = float(per.max())
        if not np.isfinite(residual) or residual > _RESIDUAL_TOL:
            j = int(np.argmax(per))
            t = int(np.argmax(R[:, j].toarray()))
            tri = sc.simplices(2)[t].tolist()
            msg = (f"cohomology basis check failed ({method}): |d1 w| / |w| = {residual:.3e} "
                   f"for generator edge {sc.simplices(1)[gens[j]].tolist()} at triangle {tri}")
            if method == "general":
                raise TopologyError(msg + f"; H_1 has {prime}-torsion (the Z/{prime} pairing "
                                    "misses a relation): retry with another prime=...")
            raise SolverError(msg, residual=residual)
    bz = sc.boundary(1) @ Z
    bz = float(abs(bz).max()) if bz.nnz else 0.0
    if bz != 0:  # pragma: no cover - built as tree paths
        raise SolverError(f"internal error: a homology cycle has boundary {bz}")
    err = np.abs((Z.T.astype(np.float64) @ W).toarray() - np.eye(g)).max()
    if not err <= _RESIDUAL_TOL:  # pragma: no cover - w vanishes on the tree and on L
        raise SolverError(f"internal error: cycles.T @ cochains differs from I by {err:.3e}")
    return residual

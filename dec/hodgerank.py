r"""HodgeRank (Jiang, Lim, Yao, Ye 2011): a global ranking from pairwise comparisons, and how
inconsistent they are, as the Hodge decomposition of an edge flow on the clique complex.

``flows[e]`` for the comparison edge ``(i, j)`` is how much ``j`` beats ``i`` (consistent
comparisons are ``s[j] - s[i]`` for scores ``s``). On the clique complex of the comparison
graph (triangles = 3-cliques) with the weights :math:`w_e` as the inner product on edges,

.. math:: Y = d_0 s + w^{-1} d_1^T \phi + h

(:func:`dec.hodge_decomposition` with ``k = 1``): the **gradient** :math:`d_0 s` (``s`` the
least-squares scores, :math:`\min_s \sum_e w_e (s_j - s_i - Y_e)^2`, mean zero on each
connected component), the **curl** part (local inconsistency: cyclic triangles) and the
**harmonic** part (global inconsistency: cycles longer than three that no triangle fills; its
dimension is :math:`b_1` of the clique complex). The three parts are orthogonal in
:math:`\langle a, b\rangle_w = \sum_e w_e a_e b_e` and sum to ``Y``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dec._validate import as_field, as_index_array
from dec.complex import SimplicialComplex
from dec.decomposition import CochainDecomposer

__all__ = ["HodgeRank", "hodgerank"]


@dataclass(frozen=True, eq=False)
class HodgeRank:
    """Result of :func:`hodgerank`. Edge arrays are in the input order and orientation
    (``(i, j)``: positive when ``j`` is ahead); ``scores[v]`` belongs to ``nodes[v]``;
    ``curl_potential`` lives on ``complex.simplices(2)``; ``energies`` are the weighted
    squared norms of the input and of each part, ``fractions`` their share of the input's."""

    nodes: np.ndarray
    scores: np.ndarray
    gradient: np.ndarray
    curl: np.ndarray
    harmonic: np.ndarray
    curl_potential: np.ndarray
    energies: dict
    fractions: dict
    complex: SimplicialComplex
    report: object


def hodgerank(edges, flows, weights=None) -> HodgeRank:
    """Decompose pairwise-comparison flows on a graph; see the module docstring.

    Parameters
    ----------
    edges : (m, 2) int
        Comparison pairs ``(i, j)`` of non-negative node labels, each unordered pair once.
    flows : (m,) float
        How much ``j`` beats ``i`` on each edge.
    weights : (m,) float, optional
        Positive confidence of each comparison (e.g. the number of games); default 1.

    Raises
    ------
    ValueError
        Bad shapes or values, self-loops, a pair given twice.
    """
    E = as_index_array(edges, "edges", width=2)
    m = len(E)
    if m == 0:
        raise ValueError("edges is empty; give at least one comparison")
    Y = as_field(flows, "flows", m, what="edge")
    w = np.ones(m) if weights is None else as_field(weights, "weights", m, what="edge")
    if (w <= 0).any():
        bad = int(np.nonzero(w <= 0)[0][0])
        raise ValueError(f"weights must be positive; edge {bad} has {w[bad]}")
    loops = np.nonzero(E[:, 0] == E[:, 1])[0]
    if loops.size:
        raise ValueError(f"edge {int(loops[0])} {E[loops[0]].tolist()} is a self-loop; a "
                         "comparison needs two different items")
    S = np.sort(E, axis=1)
    _, first, counts = np.unique(S, axis=0, return_index=True, return_counts=True)
    if (counts > 1).any():
        pair = S[first[np.nonzero(counts > 1)[0][0]]]
        raise ValueError(f"the pair {pair.tolist()} is given more than once; merge its "
                         "comparisons into one flow (and weight)")
    sign = np.where(E[:, 0] < E[:, 1], 1.0, -1.0)
    import networkx as nx

    G = nx.Graph()
    G.add_edges_from(map(tuple, S.tolist()))
    sc = SimplicialComplex.from_networkx(G, clique_dim=2)
    rows = sc.index(1, S)
    n1 = sc.n_simplices(1)
    x = np.zeros(n1)
    x[rows] = sign * Y
    wf = np.ones(n1)
    wf[rows] = w
    dcp = CochainDecomposer(sc, 1, weights=wf)
    res = dcp.decompose(x)

    def back(part):
        return sign * part[rows]

    def energy(part):
        return float(np.sum(wf * part ** 2))

    # the potential is defined up to a constant per component (the kernel of d_0): fix the
    # mean of each component to zero exactly (the shifted solve leaves round-off there)
    ncomp, comp = sc.connected_components()
    scores = res.a - (np.bincount(comp, weights=res.a, minlength=ncomp)
                      / np.bincount(comp, minlength=ncomp))[comp]
    total = energy(x)
    energies = {"total": total, "gradient": energy(res.exact), "curl": energy(res.coexact),
                "harmonic": energy(res.harmonic)}
    fractions = {k: (v / total if total > 0 else 0.0) for k, v in energies.items()
                 if k != "total"}
    return HodgeRank(nodes=sc.vertices.copy(), scores=scores, gradient=back(res.exact),
                     curl=back(res.coexact), harmonic=back(res.harmonic),
                     curl_potential=res.b, energies=energies, fractions=fractions,
                     complex=sc, report=res.report)

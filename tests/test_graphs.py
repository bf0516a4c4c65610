"""SimplicialComplex.to_networkx / from_networkx: 1-skeletons and clique (flag) complexes."""

import itertools

import networkx as nx
import numpy as np
import pytest

from dec import SimplicialComplex
from dec import primitives as P


def rows_set(a: np.ndarray) -> set:
    return {tuple(r) for r in np.sort(a, axis=1).tolist()}


def graph_triangles(G: nx.Graph) -> set:
    """Every 3-clique of G, brute force (sorted tuples)."""
    return {t for t in itertools.combinations(sorted(G), 3)
            if G.has_edge(t[0], t[1]) and G.has_edge(t[0], t[2]) and G.has_edge(t[1], t[2])}


@pytest.fixture
def torus():
    V, F = P.torus()
    return SimplicialComplex(F, points=V)


# ----------------------------------------------------------------------------- to_networkx
def test_to_networkx_nodes_edges_and_attributes(torus):
    G = torus.to_networkx()
    assert type(G) is nx.Graph
    assert G.number_of_nodes() == torus.n_simplices(0)
    assert G.number_of_edges() == torus.n_simplices(1)
    assert G.graph["simplices"] == torus.counts == (288, 864, 576)
    assert list(G.nodes) == torus.vertices.tolist()          # inserted in row order
    for i, v in enumerate(torus.vertices.tolist()):
        assert G.nodes[v]["index"] == i
        np.testing.assert_array_equal(G.nodes[v]["position"], torus.points[v])
        assert "label" not in G.nodes[v]
    E = torus.simplices(1)
    for i, (a, b) in enumerate(E.tolist()):
        assert G.edges[a, b]["index"] == i
    assert {tuple(sorted(e)) for e in G.edges} == rows_set(E)
    # positions are copies: the graph can be edited without touching the complex
    pos = G.nodes[0]["position"]
    assert pos.flags.writeable and not np.shares_memory(pos, torus.points)
    pos[:] = 7.0
    assert not np.any(torus.points[0] == 7.0)


def test_to_networkx_without_points_and_of_a_point_cloud():
    sc = SimplicialComplex(np.array([[0, 1, 2], [1, 3, 2]]))
    G = sc.to_networkx()
    assert all("position" not in d for _, d in G.nodes(data=True))
    assert sorted(G.edges) == [(0, 1), (0, 2), (1, 2), (1, 3), (2, 3)]
    sc0 = SimplicialComplex(np.array([[0], [4]]))
    G0 = sc0.to_networkx()
    assert sorted(G0.nodes) == [0, 4] and G0.number_of_edges() == 0
    assert G0.nodes[4]["index"] == 1 and G0.graph["simplices"] == (2,)


def test_to_networkx_keeps_sparse_labels():
    sc = SimplicialComplex(np.array([[10, 3, 7]]))
    G = sc.to_networkx()
    assert sorted(G.nodes) == [3, 7, 10]
    assert G.nodes[10]["index"] == 2
    assert G.edges[3, 10]["index"] == 1


# ----------------------------------------------------------------------------- round trips
def test_round_trip_torus_same_edges_triangles_points(torus):
    # every 3-cycle of this torus grid is a face: the flag complex is the mesh
    G = torus.to_networkx()
    assert graph_triangles(G) == rows_set(torus.simplices(2))
    sc = SimplicialComplex.from_networkx(G, clique_dim=2)
    assert sc.counts == torus.counts
    np.testing.assert_array_equal(sc.simplices(1), torus.simplices(1))
    assert rows_set(sc.simplices(2)) == rows_set(torus.simplices(2))
    np.testing.assert_array_equal(sc.points, torus.points)  # from the node positions
    assert sc.node_labels is None
    assert sc.betti_numbers() == [1, 2, 1]
    assert sc.is_manifold and sc.is_closed
    # clique_dim beyond the clique number changes nothing; clique_dim 1 keeps the graph
    assert SimplicialComplex.from_networkx(G, clique_dim=5).counts == torus.counts
    g1 = SimplicialComplex.from_networkx(G, clique_dim=1)
    assert g1.counts == torus.counts[:2]
    assert g1.betti_numbers() == [1, 864 - 288 + 1]


def test_flag_complex_of_a_thin_torus_is_a_strict_superset():
    # n_minor = 3: each minor circle is a 3-cycle of the graph that is not a face
    V, F = P.torus(n_major=8, n_minor=3)
    mesh = SimplicialComplex(F)
    G = mesh.to_networkx()
    flag = SimplicialComplex.from_networkx(G, clique_dim=2)
    np.testing.assert_array_equal(flag.simplices(1), mesh.simplices(1))
    faces, tris = rows_set(mesh.simplices(2)), rows_set(flag.simplices(2))
    assert faces < tris
    assert tris == graph_triangles(G)
    extra = tris - faces
    assert len(extra) == 8                                    # one per minor circle
    angles = []
    for t in extra:                 # the 3 vertices of a minor circle share the major angle
        phi = np.arctan2(V[list(t), 1], V[list(t), 0])
        assert np.ptp(phi) < 1e-12
        angles.append(phi[0])
    assert len(np.unique(np.round(angles, 9))) == 8           # one circle per major angle
    # filling the 8 minor circles: b1 drops to 1 and b2 = 1 + 7
    assert flag.betti_numbers() == [1, 1, 8]
    assert flag.euler_characteristic() == mesh.euler_characteristic() + 8


def test_round_trip_from_a_graph():
    G = nx.petersen_graph()                   # girth 5: no triangles
    sc = SimplicialComplex.from_networkx(G, clique_dim=3)
    assert sc.dim == 1 and sc.counts == (10, 15)
    H = sc.to_networkx()
    assert set(H.nodes) == set(G.nodes)
    assert {frozenset(e) for e in H.edges} == {frozenset(e) for e in G.edges}
    assert sc.betti_numbers() == [1, 15 - 10 + 1]


# ----------------------------------------------------------------------------- Betti numbers
@pytest.mark.parametrize("n", [4, 5, 6, 9])
def test_cycle_graph_is_a_circle(n):
    sc = SimplicialComplex.from_networkx(nx.cycle_graph(n), clique_dim=2)
    assert sc.counts == (n, n)
    assert sc.betti_numbers() == [1, 1]


def test_triangle_is_filled_only_with_clique_dim_2():
    C3 = nx.cycle_graph(3)
    assert SimplicialComplex.from_networkx(C3, clique_dim=1).betti_numbers() == [1, 1]
    assert SimplicialComplex.from_networkx(C3, clique_dim=2).betti_numbers() == [1, 0, 0]


def test_complete_graph_is_a_simplex_and_its_skeletons():
    K5 = nx.complete_graph(5)
    sc = SimplicialComplex.from_networkx(K5, clique_dim=4)
    assert sc.counts == (5, 10, 10, 5, 1)
    assert sc.betti_numbers() == [1, 0, 0, 0, 0]
    # the 2-skeleton of the 4-simplex: chi = 5 - 10 + 10 = 1 + b2
    sk = SimplicialComplex.from_networkx(K5, clique_dim=2)
    assert sk.counts == (5, 10, 10)
    assert sk.betti_numbers() == [1, 0, 4]
    # the 3-skeleton is the boundary of the 4-simplex: a 3-sphere
    assert SimplicialComplex.from_networkx(K5, clique_dim=3).betti_numbers() == [1, 0, 0, 1]
    # K6, clique_dim 2: every 3-subset of the one maximal clique
    assert SimplicialComplex.from_networkx(nx.complete_graph(6)).counts == (6, 15, 20)


def test_octahedron_graph_is_a_sphere():
    G = nx.octahedral_graph()
    sc = SimplicialComplex.from_networkx(G, clique_dim=2)
    assert sc.counts == (6, 12, 8)
    assert sc.betti_numbers() == [1, 0, 1]
    assert sc.is_manifold and sc.is_closed and sc.is_orientable
    # no 4-clique: a larger clique_dim gives the same complex
    assert SimplicialComplex.from_networkx(G, clique_dim=3).counts == (6, 12, 8)


def test_disjoint_triangles_and_an_isolated_node():
    G = nx.Graph([(0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3)])
    G.add_node(9)
    graph = SimplicialComplex.from_networkx(G, clique_dim=1)
    assert graph.vertices.tolist() == [0, 1, 2, 3, 4, 5, 9]
    assert graph.betti_numbers() == [3, 2]            # unfilled: two circles
    filled = SimplicialComplex.from_networkx(G, clique_dim=2)
    assert filled.counts == (7, 6, 2)
    assert filled.betti_numbers() == [3, 0, 0]
    assert not filled.is_pure                         # the isolated vertex is a top simplex
    assert filled.connected_components()[0] == 3


def test_non_pure_clique_complex():
    # a triangle with a pendant edge and a dangling 4-clique joined by a vertex
    G = nx.Graph([(0, 1), (1, 2), (0, 2), (2, 3)])
    G.add_edges_from(itertools.combinations([3, 4, 5, 6], 2))
    sc = SimplicialComplex.from_networkx(G, clique_dim=3)
    assert sc.counts == (7, 10, 5, 1)
    assert not sc.is_pure
    top = sc.to_simplex_tree()
    maximal = sorted(tuple(s) for s, _ in top.get_simplices()
                     if not any(set(s) < set(t) for t, _ in top.get_simplices()))
    assert maximal == [(0, 1, 2), (2, 3), (3, 4, 5, 6)]
    assert sc.betti_numbers() == [1, 0, 0, 0]


# ----------------------------------------------------------------------------- labels
def test_string_labels_are_relabelled_in_insertion_order():
    G = nx.Graph()
    G.add_edges_from([("x", "y"), ("y", "z"), ("z", "x"), ("z", "w")])
    G.add_node("lonely")
    sc = SimplicialComplex.from_networkx(G, clique_dim=2)
    assert sc.node_labels == ["x", "y", "z", "w", "lonely"]
    assert sc.vertices.tolist() == [0, 1, 2, 3, 4]
    assert rows_set(sc.simplices(1)) == {(0, 1), (1, 2), (0, 2), (2, 3)}
    assert rows_set(sc.simplices(2)) == {(0, 1, 2)}
    assert sc.betti_numbers() == [2, 0, 0]
    H = sc.to_networkx()                              # the labels travel along
    assert [H.nodes[v]["label"] for v in H] == ["x", "y", "z", "w", "lonely"]
    # a labelled octahedron keeps its labels through orient() and boundary-free copies
    O = nx.relabel_nodes(nx.octahedral_graph(), dict(enumerate("abcdef")))
    so = SimplicialComplex.from_networkx(O)
    assert sorted(so.node_labels) == list("abcdef") and so.node_labels == list(O)
    assert so.orient().node_labels == so.node_labels
    assert so.orient().betti_numbers() == [1, 0, 1]


def test_tuple_labels_of_a_periodic_grid():
    G = nx.grid_2d_graph(4, 5, periodic=True)       # a square grid torus, no triangles
    sc = SimplicialComplex.from_networkx(G)
    assert sc.node_labels == list(G)
    assert sc.counts == (20, 40)
    assert sc.betti_numbers() == [1, 21]
    lab = sc.node_labels
    assert {frozenset((lab[a], lab[b])) for a, b in sc.simplices(1).tolist()} \
        == {frozenset(e) for e in G.edges}


@pytest.mark.parametrize("nodes", [[-1, 0, 1], [0, 1, "2"], [0.0, 1.0, 2.0], [True, 2, 3]])
def test_labels_that_are_not_non_negative_ints_are_relabelled(nodes):
    G = nx.Graph()
    G.add_nodes_from(nodes)
    G.add_edges_from([(nodes[0], nodes[1]), (nodes[1], nodes[2])])
    sc = SimplicialComplex.from_networkx(G, clique_dim=2)
    assert sc.node_labels == nodes
    assert sc.vertices.tolist() == [0, 1, 2]
    assert rows_set(sc.simplices(1)) == {(0, 1), (1, 2)}


def test_non_negative_int_labels_are_kept():
    G = nx.Graph([(10, 3), (3, 7), (7, 10), (np.int64(20), 3)])
    sc = SimplicialComplex.from_networkx(G)
    assert sc.node_labels is None
    assert sc.vertices.tolist() == [3, 7, 10, 20]
    assert rows_set(sc.simplices(2)) == {(3, 7, 10)}
    assert sc.index(1, np.array([[20, 3]])).tolist() == [2]   # (3,7) (3,10) (3,20) (7,10)


# ----------------------------------------------------------------------------- points
def test_points_argument_and_position_attribute():
    G = nx.cycle_graph(4)
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    sc = SimplicialComplex.from_networkx(G, points=pts)
    np.testing.assert_array_equal(sc.points, pts)
    # from the node attribute, placed by label (label 5 absent from rows 1..4: zeros)
    H = nx.Graph([(0, 5), (5, 7), (7, 0)])
    for v in H:
        H.nodes[v]["position"] = [float(v), 2.0 * v, 1.0]
    sc = SimplicialComplex.from_networkx(H)
    assert sc.points.shape == (8, 3)
    np.testing.assert_array_equal(sc.points[[0, 5, 7]], [[0, 0, 1], [5, 10, 1], [7, 14, 1]])
    assert not sc.points[[1, 2, 3, 4, 6]].any()
    # the argument wins over the attribute
    override = np.ones((8, 2))
    np.testing.assert_array_equal(SimplicialComplex.from_networkx(H, points=override).points,
                                  override)
    # one node without a position: no points
    del H.nodes[7]["position"]
    assert SimplicialComplex.from_networkx(H).points is None


def test_position_attribute_with_relabelling_and_errors():
    G = nx.Graph([("a", "b"), ("b", "c"), ("c", "a")])
    for i, v in enumerate(G):
        G.nodes[v]["position"] = np.array([i, i * i], dtype=float)
    sc = SimplicialComplex.from_networkx(G)
    np.testing.assert_array_equal(sc.points, [[0, 0], [1, 1], [2, 4]])
    assert sc.node_labels == ["a", "b", "c"]
    G.nodes["c"]["position"] = [1.0, 2.0, 3.0]
    with pytest.raises(ValueError, match="same d for every node"):
        SimplicialComplex.from_networkx(G)
    G.nodes["c"]["position"] = [np.nan, 0.0]
    with pytest.raises(ValueError, match="NaN"):
        SimplicialComplex.from_networkx(G)
    with pytest.raises(ValueError, match="points has 2 rows"):
        SimplicialComplex.from_networkx(G, points=np.zeros((2, 2)))


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(("G", "fragment"), [
    (np.eye(3), "must be a networkx.Graph"),
    ({0: [1]}, "must be a networkx.Graph"),
    (nx.DiGraph([(0, 1)]), "directed"),
    (nx.MultiDiGraph([(0, 1)]), "directed"),
    (nx.MultiGraph([(0, 1), (0, 1)]), "multigraph"),
    (nx.Graph(), "no nodes"),
    (nx.Graph([(0, 1), (1, 1)]), "self-loop"),
])
def test_bad_graphs(G, fragment):
    with pytest.raises(ValueError, match=fragment):
        SimplicialComplex.from_networkx(G)


@pytest.mark.parametrize("clique_dim", [0, -1, 1.5, True, "2", None])
def test_bad_clique_dim(clique_dim):
    with pytest.raises(ValueError, match="clique_dim"):
        SimplicialComplex.from_networkx(nx.cycle_graph(4), clique_dim=clique_dim)


def test_self_loop_message_names_the_node_and_graph_is_not_modified():
    G = nx.Graph([("p", "q"), ("q", "q")])
    with pytest.raises(ValueError, match=r"1 self-loop\(s\), the first at node 'q'"):
        SimplicialComplex.from_networkx(G)
    H = nx.octahedral_graph()
    for v in H:
        H.nodes[v]["position"] = np.array([v, 0.0, 1.0])
    before = (list(H.nodes(data=True)), list(H.edges(data=True)), dict(H.graph))
    snap = [d["position"].copy() for _, d in H.nodes(data=True)]
    sc = SimplicialComplex.from_networkx(H)
    assert (list(H.nodes(data=True)), list(H.edges(data=True)), dict(H.graph)) == before
    for (_, d), p in zip(H.nodes(data=True), snap, strict=True):
        np.testing.assert_array_equal(d["position"], p)
    assert not np.shares_memory(sc.points, H.nodes[0]["position"])


def test_node_labels_default_is_none():
    assert SimplicialComplex(np.array([[0, 1, 2]])).node_labels is None

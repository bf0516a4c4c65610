"""Sign and orientation conventions of the implicit decomposition, pinned by known answers.

Every expected number below is worked out by hand from explicit coordinates and values (in the
comments), never from ``hodge.implicit_operators``: the dense oracle builds its matrices with
the same functions, so a flipped convention would change both sides of an oracle test equally.
Each assertion checks the sign, not only the magnitude, so flipping any convention fails here:

* the level-set normal ``n_t = grad phi_t / |grad phi_t|`` points towards increasing phi;
* for an interior face ``f`` (sorted labels ``a < b < c``) ``n_f = (b - a) x (c - a) / |.|``,
  ``boundary(3, oriented=True)[f, t1] == +1`` and ``n_f`` points from ``t1`` into ``t2``;
* ``tau_f`` is a positive multiple of ``n_f x grad phi`` (either tet's gradient: they differ by
  a multiple of ``n_f``);
* ``(C_3 v)_f = |f| (v_1 - v_2) x n_f``, ``(C_phi v)_f = |f| (v_1 - v_2) . tau_f``;
* the tet gradient, signed volumes and masses; the marching-tets triangles have normals
  ``(b - a) x (c - a)`` towards increasing values (``meshing.marching`` module docstring);
* on a real band, the curl-free potential of ``Pi_phi grad u`` is ``u`` (not ``-u``), up to
  the kernel ``span(1, phi)`` of ``G_phi``;
* snapping scales with the gradient of phi: ``tet_band(10 * s)`` is ``tet_band(s)`` with a
  10x tolerance.
"""

import numpy as np
import pytest

import meshing
from dec import SimplicialComplex
from hodge import implicit_operators as iop
from hodge.implicit import ImplicitDecomposer
from meshing import marching_tets
from meshing.shapes import Shape

SQRT5 = np.sqrt(5.0)


# ======================================================================== one tet
# A tet with no right angle: p0 = 0, p1 = (2, 0, 0), p2 = (0, 3, 0), p3 = (1, 1, 4), and the
# linear phi = 1 + x - 2y + z/2: values 1, 3, -5, 2; grad phi = (1, -2, 1/2), |.|^2 = 21/4.
SKEW_V = np.array([[0.0, 0, 0], [2, 0, 0], [0, 3, 0], [1, 1, 4]])
SKEW_PHI = np.array([1.0, 3.0, -5.0, 2.0])
SKEW_GRAD = np.array([1.0, -2.0, 0.5])


@pytest.mark.parametrize("row", [[0, 1, 2, 3], [1, 0, 2, 3], [3, 2, 0, 1]])
def test_level_set_normal_points_towards_increasing_phi(row):
    """n_t = (1, -2, 1/2) / sqrt(21/4) whatever the vertex order (and orientation) of the row."""
    T = np.array([row])
    n = iop.level_set_normals(SKEW_V, T, SKEW_PHI)
    np.testing.assert_allclose(n, [SKEW_GRAD / np.sqrt(21 / 4)], rtol=1e-14, atol=1e-15)
    n = iop.level_set_normals(SKEW_V, T, -SKEW_PHI)
    np.testing.assert_allclose(n, [-SKEW_GRAD / np.sqrt(21 / 4)], rtol=1e-14, atol=1e-15)


def test_gradient_operator_known_answer():
    """(G f)_t is the gradient of the linear interpolant: (1, -2, 1/2) for SKEW_PHI, in the
    rows 3t, 3t+1, 3t+2."""
    G = iop.gradient_3d(SKEW_V, np.array([[0, 1, 2, 3], [2, 0, 3, 1]]), 4)
    assert G.shape == (6, 4)
    np.testing.assert_allclose(G @ SKEW_PHI, np.tile(SKEW_GRAD, 2), rtol=1e-14, atol=1e-14)


def test_barycentric_gradients_follow_the_row_order():
    """Box-corner tet p0 = 0, p1 = (2,0,0), p2 = (0,3,0), p3 = (0,0,4): the barycentric
    coordinates are x/2, y/3, z/4 and 1 - x/2 - y/3 - z/4, so grad B_1 = (1/2, 0, 0),
    grad B_2 = (0, 1/3, 0), grad B_3 = (0, 0, 1/4), grad B_0 = -(1/2, 1/3, 1/4); entry
    [t, i] belongs to vertex T[t, i]."""
    V = np.array([[0.0, 0, 0], [2, 0, 0], [0, 3, 0], [0, 0, 4]])
    by_vertex = {0: [-1 / 2, -1 / 3, -1 / 4], 1: [1 / 2, 0, 0], 2: [0, 1 / 3, 0],
                 3: [0, 0, 1 / 4]}
    row = [2, 0, 3, 1]
    g = iop.tet_gradients(V, np.array([row]))
    np.testing.assert_allclose(g[0], [by_vertex[i] for i in row], rtol=1e-14, atol=1e-15)


def test_signed_volumes_and_masses_known_answer():
    """The box-corner tet has volume 2*3*4/6 = 4: +4 for the positive row [0, 1, 2, 3]
    (det[p1-p0, p2-p0, p3-p0] = 24), -4 for [2, 0, 3, 1] (det[p0-p2, p3-p2, p1-p2] =
    det[[0,-3,0],[0,-3,4],[2,-3,0]] = -24); masses refuse the negative one."""
    V = np.array([[0.0, 0, 0], [2, 0, 0], [0, 3, 0], [0, 0, 4]])
    np.testing.assert_allclose(iop.tet_volumes(V, np.array([[0, 1, 2, 3], [2, 0, 3, 1]])),
                               [4.0, -4.0], rtol=1e-15)
    T = np.array([[2, 0, 3, 1]])
    faces = iop.interior_faces(SimplicialComplex(T, points=V), V)
    with pytest.raises(ValueError, match="non-positive volume"):
        iop.masses(V, T, faces)


# ======================================================================== two tets
# Two tets glued along the triangle z = 0 with corners o = (0,0,0), x = (1,0,0), y = (0,1,0):
# "upper" with apex u = (0,0,1) (volume 1/6) and "lower" with apex w = (0.2, 0.3, -2)
# (volume det[[0,1,0],[1,0,0],[0.2,0.3,-2]]/6 = 2/6 = 1/3). Both rows are positively
# oriented. phi = x + 2y + 3z on o, x, y, u (values 0, 1, 2, 3) and phi(w) = 5, so
# grad phi = (1, 2, 3) in the upper tet and (1, 2, -2.1) in the lower one
# (0.2 + 0.6 - 2 gz = 5). The field v is (1, 0, 0) in the upper tet and (0, 2, 0) in the lower.
#
# In each case the shared face is f = (a, b, c) sorted; n_f = (b - a) x (c - a) / |.| and
# t1 is the tet with boundary(3, oriented=True)[f, t1] = +1, worked out per case:
#
# "labels": o, x, y, u, w = 0..4, T = [upper [0,1,2,3], lower [0,2,1,4]]. f = (0,1,2),
#   n_f = (1,0,0) x (0,1,0) = +z. boundary: the sorted upper (0,1,2,3) drops v_3 -> -1, its
#   row is even -> -1; the sorted lower (0,1,2,4) drops v_3 -> -1, its row [0,2,1,4] is odd
#   -> +1. So t1 = lower (1), t2 = upper (0), and +z points from lower to upper.
#   tau: (phi_b - phi_a)(c - a) - (phi_c - phi_a)(b - a) = 1 (0,1,0) - 2 (1,0,0) = (-2,1,0),
#   and n_f x grad phi = z x (1,2,3) = (-2, 1, 0): tau = (-2, 1, 0)/sqrt5.
# "swapped": the same rows in the other order, T = [lower, upper]: t1 = 0, t2 = 1.
# "relabelled": o, x, y, u, w get the labels 3, 0, 4, 1, 2; T = [upper [3,0,4,1],
#   lower [3,4,0,2]] (the same vertex sequences, so the same geometric orientation).
#   f = (0, 3, 4) = (x, o, y): n_f = (o - x) x (y - x) = (-1,0,0) x (-1,1,0) = -z.
#   boundary: the sorted upper (0,1,3,4) drops v_1 -> -1, its row [3,0,4,1] has 3 inversions
#   (odd) -> +1: t1 = upper (0), t2 = lower (1), and -z points from upper to lower.
#   tau: a = x, b = o, c = y: (0 - 1)(y - x) - (2 - 1)(o - x) = -(-1,1,0) - (-1,0,0)
#   = (2, -1, 0); n_f x grad phi = -z x (1,2,3) = (2, -1, 0): tau = (2, -1, 0)/sqrt5.
#
# Label-free answers (the same in every case): the integral of curl v over the two tets is
# |f| n_{lower->upper} x (v_upper - v_lower) = 1/2 z x (1, -2, 0) = (1, 1/2, 0), which is
# (C_3 v)_f; and (C_phi v)_f = |f| (v_1 - v_2) . tau_f = 1/2 (-1,2,0).(-2,1,0)/sqrt5 = 2/sqrt5.
O, X, Y, U, W = [0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0], [0.0, 0, 1], [0.2, 0.3, -2]
GRAD_UPPER, GRAD_LOWER = np.array([1.0, 2, 3]), np.array([1.0, 2, -2.1])
V_UPPER, V_LOWER = np.array([1.0, 0, 0]), np.array([0.0, 2, 0])
TWO_TETS = {
    # name: (V by label, phi by label, T, upper row, face labels, n_f, t1, t2, tau)
    "labels": ([O, X, Y, U, W], [0, 1, 2, 3, 5], [[0, 1, 2, 3], [0, 2, 1, 4]], 0,
               [0, 1, 2], [0, 0, 1], 1, 0, [-2, 1, 0]),
    "swapped": ([O, X, Y, U, W], [0, 1, 2, 3, 5], [[0, 2, 1, 4], [0, 1, 2, 3]], 1,
                [0, 1, 2], [0, 0, 1], 0, 1, [-2, 1, 0]),
    "relabelled": ([X, U, W, O, Y], [1, 3, 5, 0, 2], [[3, 0, 4, 1], [3, 4, 0, 2]], 0,
                   [0, 3, 4], [0, 0, -1], 0, 1, [2, -1, 0]),
}


def two_tets(name):
    V, phi, T, upper, face, n_f, t1, t2, tau = TWO_TETS[name]
    V, phi, T = np.array(V, dtype=float), np.array(phi, dtype=float), np.array(T)
    sc = SimplicialComplex(T, points=V)
    v = np.array([V_UPPER, V_LOWER] if upper == 0 else [V_LOWER, V_UPPER])
    return V, phi, T, sc, upper, v, face, np.array(n_f, dtype=float), t1, t2, \
        np.array(tau, dtype=float) / SQRT5


@pytest.mark.parametrize("name", sorted(TWO_TETS))
def test_interior_face_normal_points_from_t1_into_t2(name):
    V, _, T, sc, _, _, face, n_f, t1, t2, _ = two_tets(name)
    B = sc.boundary(3, oriented=True).toarray()
    f = sc.index(2, np.array([face]))[0]
    assert B[f, t1] == 1.0 and B[f, t2] == -1.0
    faces = iop.interior_faces(sc, V)
    assert len(faces) == 1
    assert faces.index.tolist() == [f]
    assert faces.vertices.tolist() == [face]
    assert faces.t1.tolist() == [t1] and faces.t2.tolist() == [t2]
    np.testing.assert_allclose(faces.normal, [n_f], atol=1e-15)
    np.testing.assert_allclose(faces.area, [0.5], rtol=1e-15)
    # geometrically: from the centroid of t1 towards the centroid of t2
    assert (V[T[t2]].mean(0) - V[T[t1]].mean(0)) @ n_f > 0


@pytest.mark.parametrize("name", sorted(TWO_TETS))
def test_tau_is_a_positive_multiple_of_n_f_cross_grad_phi(name):
    V, phi, T, sc, upper, v, _, n_f, t1, t2, tau = two_tets(name)
    faces = iop.interior_faces(sc, V)
    C_phi, got = iop.tangential_curl(faces, V, phi, 2)
    np.testing.assert_allclose(got, [tau], atol=1e-15)
    for grad in (GRAD_UPPER, GRAD_LOWER):            # the same direction from either side
        w = np.cross(n_f, grad)
        assert got[0] @ w > 0.999 * np.linalg.norm(w)
    # the level-set normals of the two tets, and tau orthogonal to both gradients
    grads = np.array([GRAD_UPPER, GRAD_LOWER] if upper == 0 else [GRAD_LOWER, GRAD_UPPER])
    np.testing.assert_allclose(iop.level_set_normals(V, T, phi),
                               grads / np.linalg.norm(grads, axis=1)[:, None], rtol=1e-14)
    np.testing.assert_allclose(grads @ got[0], 0.0, atol=1e-14)
    # the matrix: row f holds |f| tau at t1's columns and -|f| tau at t2's
    want = np.zeros((1, 6))
    want[0, 3 * t1:3 * t1 + 3], want[0, 3 * t2:3 * t2 + 3] = 0.5 * tau, -0.5 * tau
    np.testing.assert_allclose(C_phi.toarray(), want, atol=1e-15)
    np.testing.assert_allclose(C_phi @ v.reshape(-1), [2 / SQRT5], rtol=1e-14)


@pytest.mark.parametrize("name", sorted(TWO_TETS))
def test_curl_3d_is_the_integral_of_the_curl(name):
    """(C_3 v)_f = (1, 1/2, 0) in every labelling (see the comment above TWO_TETS)."""
    V, _, _, sc, _, v, _, _, _, _, _ = two_tets(name)
    C3 = iop.curl_3d(iop.interior_faces(sc, V), 2)
    np.testing.assert_allclose(C3 @ v.reshape(-1), [1.0, 0.5, 0.0], atol=1e-15)


@pytest.mark.parametrize("name", sorted(TWO_TETS))
def test_two_tet_masses_known_answer(name):
    """Volumes 1/6 (upper) and 1/3 (lower): M_T repeats them 3 times; M_V = sum |t|/4 = 1/8
    on the face vertices, 1/24 and 1/12 on the apexes; M_Fi = (1/6 + 1/3)/4 = 1/8,
    M_C = (1/6 + 1/3)/8 = 1/16 (3 times)."""
    V, _, T, sc, upper, _, face, _, _, _, _ = two_tets(name)
    m = iop.masses(V, T, iop.interior_faces(sc, V))
    vol = np.array([1 / 6, 1 / 3] if upper == 0 else [1 / 3, 1 / 6])
    np.testing.assert_allclose(m["M_T"], np.repeat(vol, 3), rtol=1e-14)
    np.testing.assert_allclose(m["M_T_star"], np.repeat(vol, 3) / 1.5, rtol=1e-14)
    want_V = np.zeros(5)
    want_V[face] = 1 / 8
    want_V[T[upper][~np.isin(T[upper], face)]] = 1 / 24
    want_V[T[1 - upper][~np.isin(T[1 - upper], face)]] = 1 / 12
    np.testing.assert_allclose(m["M_V"], want_V, rtol=1e-14)
    np.testing.assert_allclose(m["M_Fi"], [1 / 8], rtol=1e-14)
    np.testing.assert_allclose(m["M_C"], [1 / 16] * 3, rtol=1e-14)


# ======================================================================== marching tets
CORNER_V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])


def cyclic(F):
    """Triangles as a set of rows rotated to start at their smallest label (orientation kept)."""
    return {tuple(np.roll(f, -int(np.argmin(f)))) for f in np.asarray(F).tolist()}


@pytest.mark.parametrize("row", [[0, 1, 2, 3], [0, 2, 1, 3]])
@pytest.mark.parametrize("sign", [1, -1])
def test_marching_triangle_faces_increasing_values(row, sign):
    """Corner tet, phi = sign (x + y + z - 1/4): values -1/4, 3/4, 3/4, 3/4 (times sign); the
    crossings on the edges (0,1), (0,2), (0,3) are at t = 1/4: V0 = (1/4,0,0), (0,1/4,0),
    (0,0,1/4). The triangle (0, 1, 2) has normal (-1/4,1/4,0) x (-1/4,0,1/4) = (1,1,1)/16,
    so it is the triangle for sign = +1 and (0, 2, 1) for sign = -1, for either
    orientation of the tet row."""
    phi = sign * (CORNER_V.sum(1) - 0.25)
    ls = marching_tets(CORNER_V, np.array([row]), phi)
    np.testing.assert_allclose(ls.V0, [[0.25, 0, 0], [0, 0.25, 0], [0, 0, 0.25]], atol=1e-15)
    assert cyclic(ls.F0) == ({(0, 1, 2)} if sign > 0 else {(0, 2, 1)})


def test_marching_quad_faces_increasing_values():
    """Corner tet, phi = x + 2y - 1/2: values -1/2, 1/2, 3/2, -1/2. Crossings, ordered by
    edge: (0,1) t = 1/2 -> (1/2,0,0); (0,2) t = 1/4 -> (0,1/4,0); (1,3) t = 1/2 ->
    (1/2,0,1/2); (2,3) t = 3/4 -> (0,1/4,3/4). The diagonal 1-2 (length^2 0.5625) is shorter
    than 0-3 (0.875). Normals towards grad phi = (1, 2, 0): (0,1,2) has (1/8, 1/4, 0) and
    (1,2,3) has -(3/16, 3/8, 0), so the triangles are (0,1,2) and (1,3,2)."""
    phi = CORNER_V @ [1.0, 2.0, 0.0] - 0.5
    for row in ([0, 1, 2, 3], [1, 0, 2, 3]):
        ls = marching_tets(CORNER_V, np.array([row]), phi)
        np.testing.assert_allclose(ls.V0, [[0.5, 0, 0], [0, 0.25, 0], [0.5, 0, 0.5],
                                           [0, 0.25, 0.75]], atol=1e-15)
        assert cyclic(ls.F0) == {(0, 1, 2), (1, 3, 2)}


# ======================================================================== on a real band
@pytest.fixture(scope="module")
def sphere_dcp():
    band = meshing.tet_band(meshing.shapes.sphere(), resolution=8)        # 828 tets
    return ImplicitDecomposer(band, weights="surface")


def hand_gradients(V, T, values):
    """P1 gradients per tet from the 3x3 systems (p_i - p_0) . g = f_i - f_0, solved here."""
    E = V[T[:, 1:]] - V[T[:, :1]]
    return np.linalg.solve(E, (values[T[:, 1:]] - values[T[:, :1]])[:, :, None])[:, :, 0]


def test_band_conventions_on_every_tet_and_face(sphere_dcp):
    """The same conventions on every tet and interior face of a sphere band: normals point
    outwards (phi is the signed distance, increasing outwards), B[f, t1] = +1 and n_f points
    from t1's centroid into t2's, tau_f = n_f x grad phi_{t1} / |.| with a positive sign."""
    dcp = sphere_dcp
    V, T = dcp.V, dcp.T
    centroid = V[T].mean(1)
    assert np.all(np.einsum("ij,ij->i", dcp.normals, centroid / np.linalg.norm(
        centroid, axis=1)[:, None]) > 0.9)
    grads = hand_gradients(V, T, dcp.values)
    np.testing.assert_allclose(dcp.normals, grads / np.linalg.norm(grads, axis=1)[:, None],
                               atol=1e-12)
    f = dcp.faces
    B = dcp.band.complex.boundary(3, oriented=True)
    np.testing.assert_array_equal(np.asarray(B[f.index, f.t1]).ravel(), 1.0)
    np.testing.assert_array_equal(np.asarray(B[f.index, f.t2]).ravel(), -1.0)
    a, b, c = (V[f.vertices[:, i]] for i in range(3))
    n = np.cross(b - a, c - a)
    np.testing.assert_allclose(f.normal, n / np.linalg.norm(n, axis=1)[:, None], atol=1e-14)
    assert np.all(np.einsum("ij,ij->i", centroid[f.t2] - centroid[f.t1], f.normal) > 0)
    w = np.cross(f.normal, grads[f.t1])
    wn = np.linalg.norm(w, axis=1)
    ok = wn > 1e-6 * np.abs(grads).max()                # phi not constant on the face
    assert ok.mean() > 0.99
    np.testing.assert_allclose(dcp.tau[ok], w[ok] / wn[ok, None], atol=1e-9)


def test_curl_free_potential_has_the_sign_of_the_function(sphere_dcp):
    """For a linear u, Pi_phi grad u = G_phi u exactly, so it is all curl-free (to 1e-10) and
    its potential f solves G_phi f = G_phi u: f - u lies in ker G_phi = span(1, phi) (least
    squares residual at round-off), which fails for -u."""
    dcp = sphere_dcp
    u = dcp.V @ np.array([0.3, -1.1, 0.7]) + 2.0
    g = np.array([0.3, -1.1, 0.7])
    v = g - (dcp.normals @ g)[:, None] * dcp.normals
    res = dcp.decompose(v)
    scale = np.abs(v).max()
    assert np.abs(res.curl_free - v).max() < 1e-10 * scale
    for p in ("div_free", "harmonic", "normal"):
        assert np.abs(res.parts[p]).max() < 1e-10 * scale, p
    K = np.column_stack([np.ones(len(u)), dcp.values])
    for sign, small in ((1, True), (-1, False)):
        d = res.potentials["f"] - sign * u
        resid = d - K @ np.linalg.lstsq(K, d, rcond=None)[0]
        assert (np.abs(resid).max() < 1e-8 * np.abs(u).max()) == small, sign


# ======================================================================== snapping scale
def near_sphere_phi(scale):
    """scale * (|p| - r) with r = 1 - 0.004 h for the grid spacing h = 0.125 of
    bounds [-1.25, 1.25]^3 at resolution 20: the six grid vertices (+-1, 0, 0), ... sit at
    0.004 h from the level, inside the snap tolerance 1e-2 h |grad phi| (|grad phi| estimated
    between 0.5 and 1 on the grid) but outside a tenth of it."""
    r = 1.0 - 0.004 * 0.125

    def phi(p):
        return scale * (np.linalg.norm(p, axis=1) - r)

    return phi


BOX = np.array([[-1.25] * 3, [1.25] * 3])


@pytest.mark.parametrize("kind", ["callable", "shape"])
def test_snapping_scales_with_the_gradient(kind):
    """tet_band(10 s) snaps with a 10x tolerance and gives the band of tet_band(s): the same
    tets, vertices, snapped count and level set, values times 10. Dropping the gradient scale
    from the tolerance would snap fewer values of 10 s (those within a tenth of it)."""
    bands = []
    for scale in (1.0, 10.0):
        phi = near_sphere_phi(scale)
        if kind == "shape":
            phi = Shape(phi, name="near-sphere", bounds=BOX, genus=0, lipschitz=scale)
        bands.append(meshing.tet_band(phi, resolution=20, bounds=BOX))
    one, ten = bands
    assert one.spacing == 0.125
    np.testing.assert_allclose(ten.snap_tolerance, 10 * one.snap_tolerance, rtol=1e-12)
    assert 0.005 * 0.125 < one.snap_tolerance <= 0.01 * 0.125
    # the construction works: values snapped beyond a tenth of the tolerance
    raw = near_sphere_phi(1.0)(one.V)
    snapped = np.abs(raw) < one.snap_tolerance
    assert one.n_snapped == np.count_nonzero(snapped) >= 6
    assert np.any(np.abs(raw[snapped]) >= 0.1 * one.snap_tolerance)
    np.testing.assert_allclose(one.values[snapped], one.snap_tolerance, rtol=1e-14)
    assert ten.n_snapped == one.n_snapped
    np.testing.assert_array_equal(ten.T, one.T)
    np.testing.assert_array_equal(ten.V, one.V)
    np.testing.assert_array_equal(ten.source_index, one.source_index)
    np.testing.assert_allclose(ten.values, 10 * one.values, rtol=1e-12)
    np.testing.assert_array_equal(ten.F0, one.F0)
    np.testing.assert_allclose(ten.V0, one.V0, rtol=0, atol=1e-12)


def test_snapping_scales_with_the_gradient_on_a_user_mesh():
    """band_from_arrays(snap=True) on the same grid: the tolerance 1e-2 (median edge) (median
    |grad phi| on crossing tets) is 10x for 10 s, and the bands are the same."""
    from dec.primitives import kuhn_grid

    Vg, Tg = kuhn_grid((20, 20, 20), BOX[0], BOX[1])
    bands = [meshing.band_from_arrays(Vg, Tg, near_sphere_phi(s)(Vg), snap=True, rings=0,
                                      genus=0) for s in (1.0, 10.0)]
    one, ten = bands
    assert one.n_snapped >= 6 and ten.n_snapped == one.n_snapped
    np.testing.assert_allclose(ten.snap_tolerance, 10 * one.snap_tolerance, rtol=1e-12)
    np.testing.assert_array_equal(ten.T, one.T)
    np.testing.assert_allclose(ten.values, 10 * one.values, rtol=1e-12)
    np.testing.assert_allclose(ten.V0, one.V0, rtol=0, atol=1e-12)


def test_snapping_scale_on_a_built_in_shape():
    """The default torus and 10x its SDF (a Shape with lipschitz 10): the same band."""
    torus = meshing.shapes.torus()
    ten_torus = Shape(lambda p: 10 * torus(p), name="10 torus", bounds=torus.bounds, genus=1,
                      resolution=torus.resolution, lipschitz=10.0)
    one, ten = meshing.tet_band(torus), meshing.tet_band(ten_torus)
    np.testing.assert_allclose(ten.snap_tolerance, 10 * one.snap_tolerance, rtol=1e-12)
    assert ten.n_snapped == one.n_snapped
    np.testing.assert_array_equal(ten.T, one.T)
    np.testing.assert_array_equal(ten.V, one.V)
    np.testing.assert_allclose(ten.values, 10 * one.values, rtol=1e-12)

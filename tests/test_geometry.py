"""dec.geometry (triangle/tet formulas shared by the operators and the meshing) and the field
validator dec._validate.as_field: known answers, invariants, bad inputs."""

import numpy as np
import pytest

import dec.geometry as geo
from dec._validate import as_field, as_values
from dec.primitives import kuhn_grid, torus

RIGHT = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])        # unit right triangle in z = 0
CORNER = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])   # unit corner tet


def random_triangles(rng, m=50):
    V = rng.standard_normal((3 * m, 3))
    return V, np.arange(3 * m).reshape(m, 3)


def random_tets(rng, k=50):
    V = rng.standard_normal((4 * k, 3))
    return V, np.arange(4 * k).reshape(k, 4)


# ---------------------------------------------------------------- triangles


def test_unit_right_triangle():
    F = np.array([[0, 1, 2]])
    assert geo.triangle_areas(RIGHT, F).tolist() == [0.5]
    assert geo.triangle_double_normals(RIGHT, F).tolist() == [[0.0, 0.0, 1.0]]
    assert geo.triangle_normals(RIGHT, F).tolist() == [[0.0, 0.0, 1.0]]
    # the other orientation flips the normal, not the area
    assert geo.triangle_normals(RIGHT, F[:, [0, 2, 1]]).tolist() == [[0.0, 0.0, -1.0]]
    assert geo.triangle_areas(RIGHT, F[:, [0, 2, 1]]).tolist() == [0.5]
    # scaling by s multiplies the area by s^2 and keeps the normal
    assert geo.triangle_areas(3.0 * RIGHT, F)[0] == pytest.approx(4.5)
    assert geo.triangle_normals(3.0 * RIGHT, F).tolist() == [[0.0, 0.0, 1.0]]


def test_triangle_quantities_agree():
    rng = np.random.default_rng(0)
    V, F = random_triangles(rng)
    d = geo.triangle_double_normals(V, F)
    n = geo.triangle_normals(V, F)
    a = geo.triangle_areas(V, F)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-15)
    np.testing.assert_allclose(d, 2.0 * a[:, None] * n, rtol=1e-13, atol=1e-15)
    # Heron's formula
    p0, p1, p2 = (V[F[:, i]] for i in range(3))
    x, y, z = (np.linalg.norm(p1 - p0, axis=1), np.linalg.norm(p2 - p1, axis=1),
               np.linalg.norm(p0 - p2, axis=1))
    s = (x + y + z) / 2
    np.testing.assert_allclose(a, np.sqrt(s * (s - x) * (s - y) * (s - z)), rtol=1e-9)


def test_zero_area_normals():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]])
    F = np.array([[0, 1, 3], [0, 1, 2]])                  # face 1 is a segment
    assert geo.triangle_areas(V, F).tolist() == [0.5, 0.0]
    zero = geo.triangle_normals(V, F, degenerate="zero")
    assert zero.tolist() == [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]
    with pytest.warns(RuntimeWarning):
        nan = geo.triangle_normals(V, F)                  # default "nan": plain quotient
    assert nan[0].tolist() == [0.0, 0.0, 1.0] and np.isnan(nan[1]).all()
    with pytest.raises(ValueError, match="degenerate must be 'nan' or 'zero'"):
        geo.triangle_normals(V, F, degenerate="raise")


def test_triangle_p1_gradients():
    rng = np.random.default_rng(1)
    V, F = random_triangles(rng)
    g = geo.triangle_p1_gradients(V, F)
    assert g.shape == (len(F), 3, 3)
    scale = np.abs(g).max(axis=(1, 2))
    assert (np.abs(g.sum(axis=1)).max(axis=1) <= 1e-12 * scale).all()     # sum to zero
    n = geo.triangle_normals(V, F)
    assert np.abs(np.einsum("tic,tc->ti", g, n)).max() <= 1e-12 * scale.max()  # tangent
    # lambda_i(p_j) = delta_ij: grad lambda_i . (p_j - p_0) = delta_ij - delta_i0
    E = V[F] - V[F[:, :1]]                                # (m, 3 corners, 3)
    np.testing.assert_allclose(np.einsum("tic,tjc->tij", g, E),
                               np.broadcast_to(np.eye(3) - np.eye(3)[:1].T, (len(F), 3, 3)),
                               atol=1e-10)
    # linear f(x) = a.x: the P1 gradient is the tangential part of a
    a = np.array([0.3, -1.2, 2.0])
    grad = np.einsum("tic,ti->tc", g, V[F] @ a)
    tangential = a - (n @ a)[:, None] * n
    np.testing.assert_allclose(grad, tangential, atol=1e-9 * np.abs(a).max())
    # in the plane z = 0 it is a itself, exactly for the unit right triangle
    g0 = geo.triangle_p1_gradients(RIGHT, [[0, 1, 2]])[0]
    assert g0.tolist() == [[-1.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    a2 = np.array([2.0, -3.0, 0.0])
    assert (g0.T @ (RIGHT @ a2)).tolist() == a2.tolist()


def test_operators_use_the_shared_helpers():
    import hodge.operators as ops

    V, F = torus()
    assert np.array_equal(ops.face_areas(V, F), geo.triangle_areas(V, F))
    assert np.array_equal(ops.face_normals(V, F), geo.triangle_normals(V, F))
    assert np.array_equal(ops.barycentric_gradients(V, F), geo.triangle_p1_gradients(V, F))


def test_enclosed_volume():
    # boundary of the corner tet, outward (the faces opposite each vertex, induced orientation)
    F = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])
    assert geo.enclosed_volume(CORNER, F) == pytest.approx(1 / 6, rel=1e-15)
    assert geo.enclosed_volume(CORNER, F[:, [0, 2, 1]]) == pytest.approx(-1 / 6, rel=1e-15)
    assert geo.enclosed_volume(CORNER + [5.0, -2.0, 7.0], F) == pytest.approx(1 / 6, rel=1e-12)
    V, F = torus(R=1.0, r=0.4, n_major=64, n_minor=32)
    assert geo.enclosed_volume(V, F) == pytest.approx(2 * np.pi ** 2 * 0.4 ** 2, rel=2e-2)


# ---------------------------------------------------------------- tetrahedra


def test_corner_tet_volume_and_sign():
    T = np.array([[0, 1, 2, 3]])
    assert geo.tet_signed_volumes(CORNER, T)[0] == pytest.approx(1 / 6, rel=1e-15)
    for i, j in [(0, 1), (1, 2), (2, 3), (0, 3)]:
        S = T.copy()
        S[0, [i, j]] = S[0, [j, i]]
        assert geo.tet_signed_volumes(CORNER, S)[0] == pytest.approx(-1 / 6, rel=1e-15)
    assert geo.tet_signed_volumes(2.0 * CORNER, T)[0] == pytest.approx(8 / 6, rel=1e-15)
    flat = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    assert geo.tet_signed_volumes(flat, T)[0] == 0.0


def test_tet_volumes_equal_determinants():
    rng = np.random.default_rng(2)
    V, T = random_tets(rng)
    X = V[T]
    det = np.linalg.det(X[:, 1:] - X[:, :1]) / 6.0
    np.testing.assert_allclose(geo.tet_signed_volumes(V, T), det, rtol=1e-12, atol=1e-15)
    # a Kuhn grid of the unit cube: positive tets of total volume 1
    Vk, Tk = kuhn_grid((3, 2, 4))
    vol = geo.tet_signed_volumes(Vk, Tk)
    assert (vol > 0).all() and vol.sum() == pytest.approx(1.0, rel=1e-14)


def test_tet_p1_gradients():
    rng = np.random.default_rng(3)
    V, T = random_tets(rng)
    g = geo.tet_p1_gradients(V, T)
    assert g.shape == (len(T), 4, 3)
    scale = np.abs(g).max(axis=(1, 2))
    assert (np.abs(g.sum(axis=1)).max(axis=1) <= 1e-12 * scale).all()     # sum to zero
    E = V[T] - V[T[:, :1]]                                # (k, 4 corners, 3)
    np.testing.assert_allclose(np.einsum("tic,tjc->tij", g, E),
                               np.broadcast_to(np.eye(4) - np.eye(4)[:1].T, (len(T), 4, 4)),
                               atol=1e-9)
    # linear f(x) = a.x + c: the gradient is a, in every tet
    a = np.array([0.3, -1.2, 2.0])
    f = V @ a + 0.7
    grad = geo.tet_interpolant_gradients(V, T, f)
    np.testing.assert_allclose(grad, np.broadcast_to(a, grad.shape), atol=1e-9)
    np.testing.assert_allclose(np.einsum("tic,ti->tc", g, f[T]), grad, rtol=0, atol=0)
    # the corner tet: exact
    g0 = geo.tet_p1_gradients(CORNER, [[0, 1, 2, 3]])[0]
    assert g0.tolist() == [[-1.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                           [0.0, 0.0, 1.0]]
    # the orientation does not matter: swapping two corners swaps their gradients
    g1 = geo.tet_p1_gradients(CORNER, [[1, 0, 2, 3]])[0]
    assert g1.tolist() == g0[[1, 0, 2, 3]].tolist()


def test_flat_tet_gradients_raise():
    flat = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    with pytest.raises(np.linalg.LinAlgError):
        geo.tet_p1_gradients(flat, [[0, 1, 2, 3]])


def test_implicit_operators_use_the_shared_helpers():
    import hodge.implicit_operators as iop

    V, T = kuhn_grid((3, 3, 3), (-1, -1, -1), (1, 1, 1))
    assert np.array_equal(iop.tet_volumes(V, T), geo.tet_signed_volumes(V, T))
    assert np.array_equal(iop.tet_gradients(V, T), geo.tet_p1_gradients(V, T))


# ---------------------------------------------------------------- frames


def test_tangent_frames():
    rng = np.random.default_rng(4)
    n = rng.standard_normal((200, 3))
    n = np.vstack([np.eye(3), -np.eye(3), [[0.9, np.sqrt(0.19), 0]], n])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    fr = geo.tangent_frames(n)
    assert fr.shape == (len(n), 2, 3)
    e1, e2 = fr[:, 0], fr[:, 1]
    for u, v, want in [(e1, e1, 1), (e2, e2, 1), (e1, e2, 0), (e1, n, 0), (e2, n, 0)]:
        np.testing.assert_allclose(np.einsum("ij,ij->i", u, v), want, atol=1e-14)
    np.testing.assert_allclose(np.cross(e1, e2), n, atol=1e-14)   # right-handed (e1, e2, n)
    assert geo.tangent_frames(np.zeros((0, 3))).shape == (0, 2, 3)


# ---------------------------------------------------------------- bad inputs


F1 = np.array([[0, 1, 2]])
T1 = np.array([[0, 1, 2, 3]])


@pytest.mark.parametrize("call, fragment", [
    (lambda: geo.triangle_areas(RIGHT[:, :2], F1), r"V must have shape \(n, 3\)"),
    (lambda: geo.triangle_areas(RIGHT.ravel(), F1), r"V must have shape \(n, 3\)"),
    (lambda: geo.triangle_areas(RIGHT.astype(complex), F1), "V must be a real array"),
    (lambda: geo.triangle_areas(RIGHT > 0, F1), "V must be a real array"),
    (lambda: geo.triangle_areas(RIGHT, [[0, 1, 2, 0]]), r"F must have shape \(m, 3\)"),
    (lambda: geo.triangle_areas(RIGHT, [0, 1, 2]), r"F must have shape \(m, 3\)"),
    (lambda: geo.triangle_areas(RIGHT, [[0.0, 1.0, 2.0]]), "F must be an integer array"),
    (lambda: geo.triangle_areas(RIGHT, [[True, False, True]]), "F must be an integer array"),
    (lambda: geo.triangle_areas(RIGHT, [[0, 1, 3]]), r"outside \[0, 3\)"),
    (lambda: geo.triangle_areas(RIGHT, [[-1, 1, 2]]), r"outside \[0, 3\)"),
    (lambda: geo.triangle_normals(RIGHT, [[0, 1]]), r"F must have shape \(m, 3\)"),
    (lambda: geo.triangle_double_normals(RIGHT, [[0, 1]]), r"F must have shape \(m, 3\)"),
    (lambda: geo.triangle_p1_gradients(RIGHT[:, :2], F1), r"V must have shape \(n, 3\)"),
    (lambda: geo.enclosed_volume(RIGHT, [[0, 1, 2, 2]]), r"F must have shape \(m, 3\)"),
    (lambda: geo.tet_signed_volumes(CORNER, [[0, 1, 2]]), r"T must have shape \(m, 4\)"),
    (lambda: geo.tet_signed_volumes(CORNER[:, :2], T1), r"V must have shape \(n, 3\)"),
    (lambda: geo.tet_signed_volumes(CORNER, [[0, 1, 2, 4]]), r"outside \[0, 4\)"),
    (lambda: geo.tet_p1_gradients(CORNER, [[0, 1, 2]]), r"T must have shape \(m, 4\)"),
    (lambda: geo.tet_p1_gradients(CORNER, T1.astype(float)), "T must be an integer array"),
    (lambda: geo.tet_interpolant_gradients(CORNER, T1, np.zeros(3)),
     r"values must have shape \(4,\)"),
    (lambda: geo.tet_interpolant_gradients(CORNER, T1, np.zeros(4, dtype=complex)),
     "values must be a real array"),
    (lambda: geo.tangent_frames(np.zeros((3, 2))), r"normals must have shape \(k, 3\)"),
    (lambda: geo.tangent_frames(np.zeros(3)), r"normals must have shape \(k, 3\)"),
    (lambda: geo.tangent_frames(np.zeros((1, 3), dtype=bool)), "normals must be a real"),
])
def test_bad_inputs_raise_value_error(call, fragment):
    with pytest.raises(ValueError, match=fragment):
        call()


def test_empty_and_integer_inputs():
    assert geo.triangle_areas(RIGHT, np.zeros((0, 3))).shape == (0,)
    assert geo.tet_signed_volumes(CORNER, np.zeros((0, 4), dtype=np.int32)).shape == (0,)
    assert geo.tet_p1_gradients(CORNER, np.zeros((0, 4), dtype=np.int64)).shape == (0, 4, 3)
    # integer coordinates and int32 indices are fine
    assert geo.tet_signed_volumes(CORNER.astype(int), T1.astype(np.int32))[0] == \
        pytest.approx(1 / 6)


def test_inputs_are_not_modified():
    rng = np.random.default_rng(5)
    V, T = random_tets(rng, 5)
    V.setflags(write=False)
    T.setflags(write=False)
    V0, T0 = V.copy(), T.copy()
    geo.tet_signed_volumes(V, T)
    geo.tet_p1_gradients(V, T)
    geo.triangle_p1_gradients(V, T[:, :3])
    geo.triangle_normals(V, T[:, :3], degenerate="zero")
    assert np.array_equal(V, V0) and np.array_equal(T, T0)


def test_constants():
    assert 0 < geo.TINY < 1e-200
    assert 0 < geo.ROUNDOFF_RTOL < geo.VANISH_RTOL < 1e-6
    assert {"TINY", "VANISH_RTOL", "ROUNDOFF_RTOL"} <= set(geo.__all__)


# ---------------------------------------------------------------- as_field


def test_as_field_accepts_and_copies():
    a = np.arange(12, dtype=np.float64).reshape(4, 3)
    out = as_field(a, "field", 4, 3)
    assert out.dtype == np.float64 and out.shape == (4, 3) and out.flags.writeable
    assert np.array_equal(out, a) and not np.shares_memory(out, a)
    out[0, 0] = 99.0                                      # the caller's array is untouched
    assert a[0, 0] == 0.0
    ints = np.arange(5, dtype=np.int32)
    v = as_field(ints, "values", 5, what="vertex")
    assert v.dtype == np.float64 and v.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert not np.shares_memory(v, ints)
    ro = np.ones((2, 3))
    ro.setflags(write=False)
    assert as_field(ro, "field", 2, 3).flags.writeable    # read-only input, fresh output
    assert as_field([[1, 2, 3]], "field", 1, 3).tolist() == [[1.0, 2.0, 3.0]]   # lists too
    assert as_field(np.zeros((0, 3)), "field", 0, 3).shape == (0, 3)
    assert as_field(np.ones(3, dtype=np.float32), "f", 3).dtype == np.float64


@pytest.mark.parametrize("a, rows, width, what, message", [
    (np.zeros((3, 12)), 12, 3, "face",
     r"field must have shape \(12, 3\) \(one vector per face\), got \(3, 12\)"),
    (np.zeros(36), 12, 3, "tet",
     r"field must have shape \(12, 3\) \(one vector per tet\), got \(36,\)"),
    (np.zeros((12, 3)), 12, None, "vertex",
     r"field must have shape \(12,\) \(one value per vertex\), got \(12, 3\)"),
    (np.zeros(11), 12, None, "vertex",
     r"field must have shape \(12,\) \(one value per vertex\), got \(11,\)"),
    (np.float64(1.0), 1, None, "vertex", r"must have shape \(1,\) .*got \(\)"),
    (np.zeros((12, 3), dtype=complex), 12, 3, "face",
     "field must be a real array, got dtype complex128"),
    (np.zeros((12, 3), dtype=bool), 12, 3, "face", "field must be a real array, got dtype bool"),
    (np.array(["a"] * 12), 12, None, "face", "field must be a real array, got dtype <U1"),
    (np.array([None] * 12), 12, None, "face", "field must be a real array, got dtype object"),
])
def test_as_field_errors(a, rows, width, what, message):
    with pytest.raises(ValueError, match=message):
        as_field(a, "field", rows, width, what=what)


def test_as_field_non_finite_names_the_first_element():
    v = np.zeros((12, 3))
    v[9, 0] = np.inf
    v[7, 2] = np.nan
    v0 = v.copy()
    with pytest.raises(ValueError, match=r"^field has NaN or inf \(first at face 7\)$"):
        as_field(v, "field", 12, 3)
    assert np.array_equal(v, v0, equal_nan=True)           # not modified
    s = np.zeros(5)
    s[3] = -np.inf
    with pytest.raises(ValueError, match=r"^values has NaN or inf \(first at vertex 3\)$"):
        as_field(s, "values", 5, what="vertex")
    with pytest.raises(ValueError, match=r"first at tet 0"):
        as_field(np.full((2, 3), np.nan), "field", 2, 3, what="tet")


def test_as_values_keeps_its_contract():
    out = as_values(np.ones((4, 2)), "values", 4)
    assert out.shape == (4, 2) and not out.flags.writeable
    assert not as_values(np.ones(4), "values", 4).flags.writeable
    with pytest.raises(ValueError, match=r"values must have shape \(4,\) or \(4, c\), got \(3,\)"):
        as_values(np.ones(3), "values", 4)
    with pytest.raises(ValueError, match=r"values must have shape \(4,\) or \(4, c\)"):
        as_values(np.ones((4, 2, 1)), "values", 4)
    with pytest.raises(ValueError, match="values must be a real array, got dtype bool"):
        as_values(np.ones(4, dtype=bool), "values", 4)
    bad = np.ones(4)
    bad[2] = np.nan
    with pytest.raises(ValueError, match=r"values has NaN or inf \(first at simplex 2\)"):
        as_values(bad, "values", 4)


def test_power_of_two_unit():
    from dec.geometry import power_of_two_unit

    x = np.array([1.5e308, 1.0, 3.0, 1e-300, 5e-324])
    u = power_of_two_unit(x)
    assert np.isfinite(u).all()
    assert np.all((x / u >= 1) & (x / u < 2))
    assert np.all(np.log2(u) == np.round(np.log2(u)))       # powers of two: exact division
    assert float(power_of_two_unit(3.0)) == 2.0

"""Cochain: d, arithmetic, inner products, errors."""

import numpy as np
import pytest

from dec import SimplicialComplex
from dec import primitives as P
from dec.cochain import Cochain


@pytest.fixture
def torus():
    return SimplicialComplex(P.torus(n_major=8, n_minor=5)[1])


def test_d_matches_operator_and_squares_to_zero(torus):
    rng = np.random.default_rng(0)
    f = Cochain(torus, 0, rng.standard_normal(torus.n_simplices(0)))
    df = f.d()
    assert df.degree == 1
    np.testing.assert_array_equal(df.values, torus.d(0) @ f.values)
    # applied in sequence to random floats: round-off only
    assert np.abs(df.d().values).max() <= 4 * np.finfo(float).eps * np.abs(f.values).max() * 4
    # integer-valued cochains: exactly zero
    fi = Cochain(torus, 0, rng.integers(-50, 50, torus.n_simplices(0)))
    assert np.abs(fi.d().d().values).max() == 0.0
    with pytest.raises(ValueError, match="not defined"):
        Cochain.zeros(torus, 2).d()


def test_vector_valued_cochain_is_operator_basis(torus):
    n0 = torus.n_simplices(0)
    basis = Cochain(torus, 0, np.eye(n0))
    np.testing.assert_array_equal(basis.d().values, torus.d(0).toarray())


def test_arithmetic_and_inner_product(torus):
    rng = np.random.default_rng(1)
    n1 = torus.n_simplices(1)
    a = Cochain(torus, 1, rng.standard_normal(n1))
    b = Cochain(torus, 1, rng.standard_normal(n1))
    w = rng.random(n1) + 0.5
    np.testing.assert_allclose((a + b).values, a.values + b.values)
    np.testing.assert_allclose((a - b).values, a.values - b.values)
    np.testing.assert_allclose((2.5 * a).values, 2.5 * a.values)
    np.testing.assert_allclose((a * 2.5).values, 2.5 * a.values)
    np.testing.assert_allclose((-a).values, -a.values)
    import scipy.sparse as sp
    ip = a.inner(b, sp.diags(w))
    assert ip == pytest.approx(float(a.values @ (w * b.values)), rel=1e-14)
    assert a.inner(b, w) == pytest.approx(ip, rel=1e-14)
    gram = Cochain(torus, 1, np.stack([a.values, b.values], 1))
    G = gram.inner(gram, w)
    assert G.shape == (2, 2) and G[0, 1] == pytest.approx(ip, rel=1e-14)


def test_mismatches_raise(torus):
    other = SimplicialComplex(P.torus(n_major=8, n_minor=5)[1])
    a = Cochain.zeros(torus, 1)
    with pytest.raises(ValueError, match="1-cochain and a 0-cochain"):
        a + Cochain.zeros(torus, 0)
    with pytest.raises(ValueError, match="different complexes"):
        a + Cochain.zeros(other, 1)
    with pytest.raises(ValueError, match="same degree"):
        a.inner(Cochain.zeros(torus, 0), np.ones(torus.n_simplices(1)))
    with pytest.raises(ValueError, match="diagonal star"):
        a.inner(a, np.ones(3))
    with pytest.raises(ValueError, match="shape"):
        Cochain(torus, 1, np.zeros(3))
    with pytest.raises(ValueError, match="degree"):
        Cochain(torus, 5, np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        Cochain(torus, 0, np.full(torus.n_simplices(0), np.nan))


def test_values_copied(torus):
    v = np.ones(torus.n_simplices(0))
    c = Cochain(torus, 0, v)
    v[0] = 5.0
    assert c.values[0] == 1.0

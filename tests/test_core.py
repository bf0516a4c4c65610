"""The projection core (``hodge.core``): one report type, inner products as a parameter, and a
harmonic certificate that fails when the harmonic space is wrong (API and command line)."""

import json

import numpy as np
import pytest
from test_explicit import random_tangent_field

import hodge.explicit as explicit_module
import hodge.implicit as implicit_module
import meshing
from dec import SimplicialComplex
from dec import primitives as P
from hodge import Decomposer
from hodge.cli import main
from hodge.core import HarmonicSpace, HodgeDecomposition, HodgeReport, InnerProduct
from hodge.explicit import face_mass_weights
from hodge.implicit import ImplicitDecomposer
from hodge.primal import PrimalDecomposer
from meshing.io import write_mesh


@pytest.fixture(scope="module")
def acute_torus():
    return P.torus(n_major=32, n_minor=16, staggered=True)


def test_barycentric_face_mass_is_the_area(acute_torus):
    V, F = acute_torus
    sc = SimplicialComplex(F, points=V)
    area = face_mass_weights(sc, "area")
    np.testing.assert_allclose(face_mass_weights(sc, "barycentric"), area, rtol=1e-13)
    np.testing.assert_allclose(face_mass_weights(sc, "galerkin"), area, rtol=1e-13)
    circ = face_mass_weights(sc, "circumcentric")
    assert np.abs(circ / area - 1).max() > 1e-3          # a different inner product
    np.testing.assert_allclose(circ.sum(), area.sum(), rtol=1e-12)   # same total area


def test_swapping_the_inner_product_changes_parts_keeps_orthogonality(acute_torus):
    """The circumcentric star of dec.metric, transferred to the faces, against the face
    areas: different parts, each set orthogonal in its own inner product, same dimension."""
    V, F = acute_torus
    v = random_tangent_field(V, F, 3)
    res = {}
    for kind in ("area", "circumcentric"):
        dcp = Decomposer(V, F, inner_product=kind)
        r = dcp.decompose(v)
        res[kind] = (dcp, r)
        rep = r.report
        assert rep.passed and rep.harmonic_dim == rep.expected_harmonic_dim == 2
        M = dcp.M_X
        parts = [r.curl_free.reshape(-1), r.div_free.reshape(-1), r.harmonic.reshape(-1)]
        norm2 = v.reshape(-1) @ (M @ v.reshape(-1))
        for i in range(3):
            for j in range(i + 1, 3):
                assert abs(parts[i] @ (M @ parts[j])) < 1e-12 * norm2
        assert rep.orthogonality_residual < 1e-12 and rep.reconstruction_residual < 1e-12
        assert kind in rep.inner_product or "areas" in rep.inner_product
    (d_a, r_a), (_, r_c) = res["area"], res["circumcentric"]
    for name in ("curl_free", "div_free", "harmonic"):
        diff = np.linalg.norm(getattr(r_a, name) - getattr(r_c, name))
        assert diff > 1e-3 * np.linalg.norm(getattr(r_a, name)), name
    # the parts of one inner product are not orthogonal in the other
    M_a = d_a.M_X
    cross = abs(r_c.curl_free.reshape(-1) @ (M_a @ r_c.div_free.reshape(-1)))
    assert cross > 1e-8 * (v.reshape(-1) @ (M_a @ v.reshape(-1)))


def test_user_face_weights(acute_torus):
    V, F = acute_torus
    w = np.random.default_rng(1).uniform(0.5, 2.0, len(F))
    w_in = w.copy()
    dcp = Decomposer(V, F, inner_product=w)
    r = dcp.decompose(random_tangent_field(V, F, 4))
    np.testing.assert_array_equal(w, w_in)                # not mutated
    assert r.report.passed and r.report.orthogonality_residual < 1e-12
    assert r.report.inner_product == "user face weights"
    with pytest.raises(ValueError, match="positive"):
        Decomposer(V, F, inner_product=-w)
    with pytest.raises(ValueError, match="one value per face"):
        Decomposer(V, F, inner_product=w[:-1])
    with pytest.raises(ValueError, match="inner_product must be one of"):
        Decomposer(V, F, inner_product="cotan")


def test_inner_product_validation():
    with pytest.raises(ValueError, match="positive"):
        InnerProduct(np.array([1.0, 0.0]))
    with pytest.raises(ValueError, match="NaN"):
        InnerProduct(np.array([1.0, np.nan]))
    ip = InnerProduct(np.array([1.0, 4.0]))
    assert ip.norm(np.array([0.0, 1.0])) == 2.0


def test_one_report_type_strict_json_and_mapping():
    V, F = P.torus()
    res = Decomposer(V, F).decompose(random_tangent_field(V, F))
    rep = res.report
    assert isinstance(res, HodgeDecomposition) and isinstance(rep, HodgeReport)
    d = rep.to_dict()
    json.dumps(d, allow_nan=False)                        # strict JSON
    assert d["harmonic_status"] == "PASS" and d["certificate"]["found_dim"] == 2
    assert d["certificate"]["expected_source"].startswith("gudhi")
    assert {c["name"] for c in d["certificate"]["checks"]} >= {
        "kernel count 2|F| - rank G_V - rank JG_E"}
    assert rep["harmonic_dim"] == rep.harmonic_dim == 2 and set(rep) == set(d)
    assert d["solvers"]["curl_free"]["backend"] == rep.backend
    assert {"factor_L_V", "solve", "certificate"} <= set(rep.timings)
    with pytest.raises(AttributeError, match="no part or potential"):
        _ = res.bogus


def test_implicit_report_strict_json_with_infinite_gap():
    band = meshing.tet_band(meshing.shapes.sphere())
    res = ImplicitDecomposer(band).decompose(np.ones((len(band.T), 3)))
    rep = res.report
    assert rep["spectral_gap"] == float("inf")           # the raw value
    d = rep.to_dict()
    assert d["spectral_gap"] is None                      # strict JSON: null
    json.dumps(d, allow_nan=False)
    assert rep.passed and rep.certificate.found_dim == 0


# ---------------------------------------------------------------- the certificate can fail
class _DropOne(Decomposer):
    """A deliberately broken variant: hands the core one harmonic field too few."""

    def _build_harmonic_space(self):
        s = super()._build_harmonic_space()
        return HarmonicSpace(s.basis[:, 1:], s.expected_dim, s.expected_source, s.method,
                             s.checks)


class _GradientInstead(Decomposer):
    """Broken: a gradient field in place of one harmonic field."""

    def _build_harmonic_space(self):
        s = super()._build_harmonic_space()
        B = s.basis.copy()
        B[:, 0] = self.G_V @ self.V[:, 0]
        return HarmonicSpace(B, s.expected_dim, s.expected_source, s.method, s.checks)


@pytest.mark.parametrize("div_free", ["complement", "solve"])
@pytest.mark.parametrize("cls, supplied", [(_DropOne, 1), (_GradientInstead, 2)])
def test_certificate_fails_on_a_wrong_harmonic_space(cls, supplied, div_free):
    V, F = P.torus()
    dcp = cls(V, F, div_free=div_free)
    res = dcp.decompose(random_tangent_field(V, F))
    cert = res.report.certificate
    assert not cert.passed and cert.status == "FAIL" and not res.report.passed
    assert cert.expected_dim == 2 and cert.found_dim == 1 and cert.supplied_dim == supplied
    assert res.report["harmonic_status"] == "FAIL" and res.report.harmonic_dim == 1
    assert "found" in cert.failures()[0]
    if div_free == "solve":
        # the unexplained part shows: the parts no longer sum with the certified space
        assert res.report.reconstruction_residual > 1e-3
    else:
        # the divergence-free part is the complement: the missing harmonic direction lands in
        # it, off Im JG_E (seen against the edge solve, made here on purpose)
        jg = (dcp.JG_E @ res.g).reshape(-1, 3)
        assert np.linalg.norm(jg - res.div_free) > 1e-3 * np.linalg.norm(res.div_free)
    if cls is _GradientInstead:                 # the gradient direction was measured, O(1)
        assert max(cert.range_residuals) > 0.5


def test_certificate_passes_on_the_correct_space_for_every_variant():
    V, F = P.torus(n_major=32, n_minor=16, staggered=True)
    dcp = Decomposer(V, F)
    assert dcp.certificate.passed and dcp.certificate.found_dim == 2
    assert max(dcp.certificate.range_residuals) < 1e-10
    pd = PrimalDecomposer(dcp)
    assert pd.certificate.passed and pd.certificate.found_dim == 2


@pytest.fixture(scope="module")
def torus_band():
    return meshing.tet_band(meshing.shapes.torus())


def test_implicit_certificate_evidence(torus_band):
    dcp = ImplicitDecomposer(torus_band)
    cert = dcp.certificate
    assert cert.passed, cert.failures()
    checks = {c.name.split(" (")[0]: c for c in cert.checks}
    assert checks["Rayleigh count"].value == 2 and dcp._kernel["dim"] == 4
    cos = next(c for c in cert.checks if c.name.startswith("principal cosines"))
    assert cos.value > 0.95                                # measured 0.966 (volume weights)
    surf = ImplicitDecomposer(torus_band, weights="surface").certificate
    cos_s = next(c for c in surf.checks if c.name.startswith("principal cosines"))
    assert surf.passed and cos_s.value > 0.999             # measured 0.9993


def test_implicit_rayleigh_count_can_fail(torus_band, monkeypatch):
    monkeypatch.setattr(implicit_module, "RAYLEIGH_THRESHOLD", 1e-3)
    cert = ImplicitDecomposer(torus_band).certificate
    assert not cert.passed
    assert any(f.startswith("Rayleigh count") for f in cert.failures())


class _WrongModes(ImplicitDecomposer):
    """Broken selection: the 2g grid modes of ker H2 with the HIGHEST Rayleigh quotients.
    They are in ker H2, so the generic range check and the Rayleigh count (which does not
    depend on the selection) pass; the second discretisation catches it."""

    def _select_harmonic(self):
        k = self._kernel
        return k["Q"] @ k["evecs"][:, -2 * self.genus:]


def test_cross_check_against_explicit_basis_catches_a_wrong_selection(torus_band):
    cert = _WrongModes(torus_band).certificate
    assert cert.found_dim == 2                             # generic check alone is fooled
    assert not cert.passed
    bad = [c for c in cert.checks if not c.passed]
    assert [c.name for c in bad] == ["principal cosines vs explicit on M0 (min)"]
    assert bad[0].value < 0.5


def test_implicit_metric_keyword_still_works(torus_band):
    a = ImplicitDecomposer(torus_band, metric="surface")
    b = ImplicitDecomposer(torus_band, weights="surface")
    np.testing.assert_array_equal(a.M, b.M)
    assert a.weights == a.metric == "surface"
    with pytest.raises(ValueError, match="disagree"):
        ImplicitDecomposer(torus_band, weights="volume", metric="surface")


# ---------------------------------------------------------------- command line: FAIL, exit 1
def _break_explicit(monkeypatch):
    orig = explicit_module.Decomposer._build_harmonic_space

    def dropped(self):
        s = orig(self)
        return HarmonicSpace(s.basis[:, 1:], s.expected_dim, s.expected_source, s.method,
                             s.checks)

    monkeypatch.setattr(explicit_module.Decomposer, "_build_harmonic_space", dropped)


def test_cli_decompose_prints_fail_and_exits_1(tmp_path, capsys, monkeypatch):
    V, F = P.torus(n_major=16, n_minor=8)
    path = tmp_path / "t.off"
    write_mesh(path, V, F)
    assert main(["decompose", str(path)]) == 0
    assert "PASS" in capsys.readouterr().out
    _break_explicit(monkeypatch)
    assert main(["decompose", str(path)]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "PASS" not in out
    assert main(["decompose", str(path), "--json"]) == 1
    rep = json.loads(capsys.readouterr().out)
    assert rep["harmonic_status"] == "FAIL" and rep["certificate"]["found_dim"] == 1


def test_cli_implicit_prints_fail_and_exits_1(capsys, monkeypatch):
    monkeypatch.setattr(implicit_module, "RAYLEIGH_THRESHOLD", 1e-3)
    assert main(["implicit", "--shape", "torus"]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "Rayleigh count" in out
    assert main(["implicit", "--shape", "torus", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["harmonic_status"] == "FAIL"


@pytest.mark.parametrize("broken", ["explicit", "implicit"])
def test_cli_demo_prints_fail_and_exits_1(tmp_path, capsys, monkeypatch, broken):
    if broken == "explicit":
        _break_explicit(monkeypatch)
    else:
        monkeypatch.setattr(implicit_module, "RAYLEIGH_THRESHOLD", 1e-3)
    assert main(["demo", "--out", str(tmp_path)]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_certificate_probes_many_fields_and_still_fails_on_one_bad_direction():
    """Above PROBE_MIN fields the core first probes random combinations; a single gradient
    among 20 fields still makes it measure every direction and count 19."""
    from dec.projection import PROBE_MIN

    V, F = P.genus_surface(10, resolution=1)
    good = Decomposer(V, F).certificate
    assert good.expected_dim == 20 > PROBE_MIN and good.passed and good.found_dim == 20
    assert len(good.range_residuals) == 20 and max(good.range_residuals) < 1e-9
    assert max(good.range_residuals) < 1e-10
    bad = _GradientInstead(V, F).certificate
    assert not bad.passed and bad.found_dim == 19 and max(bad.range_residuals) > 0.5


# ---------------------------------------------------------------- regressions (review)
def test_primal_refuses_open_surfaces():
    from dec import TopologyError

    with pytest.raises(TopologyError, match="closed surface"):
        PrimalDecomposer(P.annulus(n_radial=3), star="barycentric")


def test_singular_solver_detects_a_wrong_kernel():
    from dec import SolverError
    from dec.solvers import SingularSPDSolver

    V1, F1 = P.torus(n_major=8, n_minor=4)
    V, F = np.vstack([V1, V1 + 5.0]), np.vstack([F1, F1 + len(V1)])
    L = Decomposer(V, F).L_V                        # kernel: constants on 2 components
    b = np.random.default_rng(0).standard_normal(L.shape[0])
    with pytest.raises(SolverError, match="kernel"):
        SingularSPDSolver(L, np.zeros(L.shape[0], dtype=int)).solve(b)


def test_probes_do_not_let_a_slightly_bad_direction_pass():
    V, F = P.holed_genus_surface(2, 3, resolution=1)
    dcp = Decomposer(V, F)
    H = dcp._harmonic_matrix()
    assert H.shape[1] == 6                          # above PROBE_MIN: the probe path
    g = dcp.G_V @ np.random.default_rng(0).standard_normal(dcp.G_V.shape[1])
    g /= dcp.inner_product.norm(g)
    B = H.copy()
    B[:, 0] += 2e-6 * g                            # a range component twice the tolerance
    _, cert = dcp.core.certify(HarmonicSpace(B, 6, "test", "test"))
    assert not cert.passed and cert.found_dim == 5


def test_report_fails_when_parts_are_not_orthogonal(monkeypatch):
    import dec.projection as proj

    V, F = P.torus()
    rep = Decomposer(V, F).decompose(random_tangent_field(V, F)).report
    assert rep.passed and rep["status"] == "PASS"
    monkeypatch.setattr(proj, "ORTHOGONALITY_TOL", 0.0)
    assert rep.certificate.passed and not rep.orthogonal and not rep.passed


def test_unreferenced_vertices_are_dropped_and_bad_inputs_refused():
    V, F = P.torus()
    for Vx, Fx, rows in ((np.vstack([V, [[9.0, 9, 9]]]), F, np.arange(len(V))),  # trailing
                         (np.vstack([[[9.0, 9, 9]], V]), F + 1,                  # leading
                          np.arange(1, len(V) + 1))):
        dcp = Decomposer(Vx, Fx)
        assert dcp.unreferenced_vertices == 1
        np.testing.assert_array_equal(dcp.vertex_rows, rows)
        np.testing.assert_array_equal(dcp.V, V)
    with pytest.raises(ValueError, match="real"):
        Decomposer(V, F, inner_product=np.ones(len(F)) * (1 + 1j))
    with pytest.raises(ValueError, match="empty"):
        Decomposer(V, F[:0])


def test_boundary_residual_is_relative_to_the_input():
    V, F = P.disk(n_rings=3)
    for bc in ("tangential", "normal"):
        rep = Decomposer(V, F, boundary=bc).decompose(random_tangent_field(V, F)).report
        assert rep.harmonic_dim == 0 and rep["boundary_residual"] < 1e-12


def test_out_never_overwrites_the_input(tmp_path, capsys):
    V, F = P.torus(n_major=10, n_minor=6)
    src = tmp_path / "decomposition.vtu"
    write_mesh(src, V, F)
    before = src.read_bytes()
    assert main(["decompose", str(src), "--out", str(tmp_path)]) == 2
    assert "overwrite the input" in capsys.readouterr().err
    assert main(["topology", str(tmp_path / "decomposition.vtu"), "--out", str(tmp_path)]) == 0
    assert src.read_bytes() == before
    topo = tmp_path / "t2" / "topology.vtu"
    topo.parent.mkdir()
    write_mesh(topo, V, F)
    assert main(["topology", str(topo), "--out", str(topo.parent)]) == 2
    assert "overwrite the input" in capsys.readouterr().err


def test_topology_lists_the_loop_of_a_moebius_band(tmp_path, capsys):
    V, F = P.moebius_strip()
    path = tmp_path / "m.obj"
    write_mesh(path, V, F)
    assert main(["topology", str(path), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["boundary_loops"] == 1 and len(rep["loops"]) == 1 and rep["loops"][0]["length"] > 0


# ---------------------------------------------------------------- complement part (issue 13)
class _CoGradientInstead(Decomposer):
    """Broken: a rotated gradient (a field of Im JG_E) in place of one harmonic field."""

    def _build_harmonic_space(self):
        s = super()._build_harmonic_space()
        B = np.asarray(s.basis).copy()
        g = np.random.default_rng(2).standard_normal(self.complex.n_simplices(1))
        B[:, 0] = self.JG_E @ g
        return HarmonicSpace(B, s.expected_dim, s.expected_source, s.method, s.checks)


@pytest.mark.parametrize("div_free", ["complement", "solve"])
def test_certificate_sees_a_co_gradient_without_the_edge_factor(div_free):
    """With the divergence-free part a complement, L_E is not factored, and the certificate
    measures a direction's component in Im JG_E by its curl (relative adjoint residual): a
    co-gradient taken as harmonic still fails, as it does with the edge solve."""
    V, F = P.torus()
    dcp = _CoGradientInstead(V, F, div_free=div_free)
    cert = dcp.certificate
    # its curl is far above round-off: the certificate factors L_E and measures it
    assert dcp.core.ranges[1].factored
    assert not cert.passed and cert.found_dim == 1 and cert.supplied_dim == 2
    assert max(cert.range_residuals) > 1e-3
    good_dcp = Decomposer(V, F, div_free=div_free)
    good = good_dcp.certificate
    assert good.passed and max(good.range_residuals) < 1e-12
    assert good_dcp.core.ranges[1].factored == (div_free == "solve")


class _BrokenRange(Decomposer):
    """A decomposer whose curl-free range has one method replaced by ``broken(orig)``."""

    method = "project"

    def broken(self, orig):  # pragma: no cover - abstract
        raise NotImplementedError

    def _build_ranges(self):
        ranges = super()._build_ranges()
        rng = ranges[0]
        setattr(rng, self.method, self.broken(getattr(rng, self.method)))
        return ranges


class _WrongPotential(_BrokenRange):
    """Broken: the curl-free solve returns 0.9 of the potential."""

    def broken(self, project):
        def wrong(x):
            p, f = project(x)
            return 0.9 * p, 0.9 * f
        return wrong


class _WrongSolve(_BrokenRange):
    """Broken below the projection: the curl-free solve's potential is 0.9 of the right one
    (the path where the compiled pass makes the part from the potential)."""

    method = "_potential"

    def broken(self, potential):
        def wrong(x, floor=False):
            b, f = potential(x, floor)
            return b, 0.9 * f
        return wrong


class _LeakyPart(_BrokenRange):
    """Broken: the curl-free part gets a co-gradient added (its potential is right), so
    D y = 0 and H^T M y = 0 still hold: only the parts' own orthogonality can see it."""

    def broken(self, project):
        def wrong(x):
            p, f = project(x)
            return p + 0.3 * (self._ops["JG_E"] @ (self._ops["C"] @ x)), f
        return wrong


def test_a_part_that_is_not_its_potentials_image_fails_the_orthogonality():
    V, F = P.torus()
    dcp = _LeakyPart(V, F)
    stack = [random_tangent_field(V, F, seed=s) for s in range(3)]
    for rep in [dcp.decompose(stack[0]).report] + [
            r.report for r in dcp.decompose_many(stack)]:
        assert rep["complement_residual"] < 1e-12          # what the leak does not change
        assert rep.orthogonality["curl_free.div_free"] > 1e-3 and not rep.passed


@pytest.mark.parametrize("broken", [_WrongPotential, _WrongSolve])
def test_complement_residual_fails_on_a_wrong_curl_free_part(broken):
    V, F = P.torus()
    dcp = broken(V, F)
    rep = dcp.decompose(random_tangent_field(V, F)).report
    assert rep.certificate.passed                      # the harmonic space is right
    assert rep["complement_residual"] > 1e-3 and not rep.passed and rep["status"] == "FAIL"
    stack = np.stack([random_tangent_field(V, F, seed=s) for s in range(3)])
    for res in dcp.decompose_many(stack):              # block path: the same failure
        assert res.report["complement_residual"] > 1e-3 and not res.report.passed
    ok = Decomposer(V, F).decompose(random_tangent_field(V, F)).report
    assert ok["complement_residual"] < 1e-12 and ok.passed


class _SmoothCoGradient(Decomposer):
    """Broken: 1e-5 (10 x the tolerance) of a smooth field of Im JG_E mixed into one harmonic
    field; its relative curl is about h times that, below any fixed proxy threshold."""

    def _build_harmonic_space(self):
        s = super()._build_harmonic_space()
        B = np.asarray(s.basis).copy()
        E = self.complex.simplices(1)
        mid = 0.5 * (self._V[E[:, 0]] + self._V[E[:, 1]])
        u = self.JG_E @ np.sin(np.arctan2(mid[:, 1], mid[:, 0]))
        B[:, 0] += 1e-5 * u / self.inner_product.norm(u)
        return HarmonicSpace(B, s.expected_dim, s.expected_source, s.method, s.checks)


@pytest.mark.parametrize("div_free", ["complement", "solve"])
def test_certificate_measures_a_smooth_co_gradient(div_free):
    """Review finding: a small relative curl is not a small component. A relative adjoint
    residual above round-off makes the certificate factor L_E and measure it: FAIL in both
    modes; an exact basis leaves L_E unfactored."""
    V, F = P.torus(n_major=96, n_minor=48)
    dcp = _SmoothCoGradient(V, F, div_free=div_free)
    cert = dcp.certificate
    assert not cert.passed and cert.found_dim == 1
    assert 5e-6 < max(cert.range_residuals) < 2e-5            # measured, not a proxy
    assert dcp.core.ranges[1].factored
    good = Decomposer(V, F)
    assert good.certificate.passed and not good.core.ranges[1].factored


def test_editing_a_returned_part_does_not_change_the_lazy_potential():
    V, F = P.torus()
    v = random_tangent_field(V, F)
    ref = Decomposer(V, F, div_free="solve").decompose(v).g
    for res in (Decomposer(V, F).decompose(v), Decomposer(V, F).decompose_many(
            np.stack([v, 2 * v]))[0]):
        res.div_free[:] *= 2.0
        res.curl_free[:] = 0.0
        np.testing.assert_allclose(res.g, ref, atol=1e-10 * np.abs(ref).max())


@pytest.mark.parametrize("size", [1.0, 1e160, 1e-300])
def test_lazy_g_of_a_curl_free_field_is_round_off(size):
    """A gradient field's divergence-free part is round-off; its lazy g is solved against the
    size of C y before cancellation (a bound made from the part's norm), without a
    SolverError, and is round-off next to g of a generic field of the same size."""
    V, F = P.torus()
    dcp = Decomposer(V, F)
    v = (dcp.G_V @ np.sin(3 * V[:, 0])).reshape(-1, 3) * size
    res = dcp.decompose(v)
    ref = dcp.decompose(random_tangent_field(V, F) * size)
    assert res.report.passed
    assert np.abs(res.g).max() <= 1e-10 * np.abs(ref.g).max()
    exact = Decomposer(V, F, div_free="solve").decompose(v)
    assert np.abs(res.g - exact.g).max() <= 1e-10 * np.abs(ref.g).max()

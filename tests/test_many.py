"""Many fields on one discretisation: ``HodgeDecomposer.decompose_many`` (block solves, chunks)
against ``decompose`` field by field, for the explicit, implicit and cochain decompositions;
the generator for iterators; clear errors; and the stack handling of ``hodge decompose``
(``hodge.batch``).

"Equal" means every part, potential and remainder agrees with the one-field result to
``1e-12`` relative to the largest entry of that part (round-off of a block solve against a
vector solve), and the report's numbers to ``1e-12`` absolute (they are relative residuals).
"""

import json
import types
import warnings

import numpy as np
import pytest

import dec
import meshing
from dec import primitives as P
from hodge import Decomposer
from hodge import operators as ops
from hodge.implicit import ImplicitDecomposer

TOL = 1e-12


def tangent_fields(V, F, n, seed=0):
    normals = ops.face_normals(V, F)
    v = np.random.default_rng(seed).standard_normal((n, len(F), 3))
    return v - np.einsum("kij,ij->ki", v, normals)[..., None] * normals


def assert_same(a, b, tol=TOL):
    """Two results of the same field agree: parts, potentials, remainder, report numbers."""
    assert set(a.parts) == set(b.parts) and set(a.potentials) == set(b.potentials)
    for name in a.parts:
        ref = np.abs(b.parts[name]).max()
        assert np.abs(a.parts[name] - b.parts[name]).max() <= tol * max(ref, 1.0), name
    for name in a.potentials:
        ref = np.abs(b.potentials[name]).max()
        assert np.abs(a.potentials[name] - b.potentials[name]).max() <= tol * max(ref, 1.0), \
            name
    assert np.abs(a.remainder - b.remainder).max() <= tol * max(np.abs(b.parts["harmonic"])
                                                                .max(), 1.0)
    ra, rb = a.report, b.report
    assert ra.passed == rb.passed
    assert abs(ra.reconstruction_residual - rb.reconstruction_residual) <= TOL
    assert abs(ra.kernel_remainder - rb.kernel_remainder) <= TOL
    assert ra.orthogonality.keys() == rb.orthogonality.keys()
    for key in ra.orthogonality:
        assert abs(ra.orthogonality[key] - rb.orthogonality[key]) <= TOL
    np.testing.assert_allclose(ra["harmonic_coefficients"], rb["harmonic_coefficients"],
                               rtol=0, atol=TOL * max(1.0, np.abs(rb["harmonic_coefficients"])
                                                      .max(initial=0)))


@pytest.fixture(scope="module")
def torus():
    V, F = P.torus(n_major=32, n_minor=16)
    return V, F, Decomposer(V, F)


def test_explicit_stack_equals_one_field_at_a_time(torus):
    V, F, dcp = torus
    fields = tangent_fields(V, F, 7)
    before = fields.copy()
    many = dcp.decompose_many(fields, chunk_size=3)        # chunks of 3, 3, 1
    np.testing.assert_array_equal(fields, before)           # the stack is not modified
    assert isinstance(many, list) and len(many) == 7
    for v, res in zip(fields, many, strict=True):
        one = dcp.decompose(v)
        assert_same(res, one)
        assert res.report.passed and res.report.harmonic_dim == 2
        assert type(res) is type(one)
        # the parts are the decomposition of this field, not of another one of the chunk
        np.testing.assert_allclose(res.curl_free + res.div_free + res.harmonic, v,
                                   atol=1e-10 * np.abs(v).max())
    assert [r.report["batch_size"] for r in many] == [3, 3, 3, 3, 3, 3, 1]
    assert "batch_size" not in dcp.decompose(fields[0]).report.details


def test_default_chunk_and_list_input(torus):
    V, F, dcp = torus
    fields = tangent_fields(V, F, 3, seed=1)
    assert dcp.many_chunk_size() == 8                     # 1e3 faces: the cap
    many = dcp.decompose_many(list(fields))
    assert isinstance(many, list) and len(many) == 3
    for v, res in zip(fields, many, strict=True):
        assert_same(res, dcp.decompose(v))
    assert dcp.decompose_many(np.zeros((0, len(F), 3))) == []


def test_iterator_gives_a_lazy_generator(torus):
    V, F, dcp = torus
    fields = tangent_fields(V, F, 5, seed=2)
    taken = []

    def frames():
        for i, v in enumerate(fields):
            taken.append(i)
            yield v

    gen = dcp.decompose_many(frames(), chunk_size=2)
    assert isinstance(gen, types.GeneratorType) and taken == []
    first = next(gen)
    # one chunk read ahead, or two when the next chunk solves while the first is checked
    ahead = 2 if dcp._pipelined(2) else 1
    assert taken == list(range(2 * ahead))
    rest = list(gen)
    assert taken == [0, 1, 2, 3, 4] and len(rest) == 4
    for v, res in zip(fields, [first, *rest], strict=True):
        assert_same(res, dcp.decompose(v))


def test_open_surface_both_boundary_conditions():
    V, F = P.holed_torus(2, n_major=24, n_minor=12)
    fields = tangent_fields(V, F, 4, seed=3)
    for boundary in ("tangential", "normal"):
        dcp = Decomposer(V, F, boundary=boundary)
        for v, res in zip(fields, dcp.decompose_many(fields, chunk_size=3), strict=True):
            one = dcp.decompose(v)
            assert_same(res, one)
            assert abs(res.report["boundary_residual"] - one.report["boundary_residual"]) \
                <= TOL


def test_bad_input(torus):
    V, F, dcp = torus
    fields = tangent_fields(V, F, 3)
    with pytest.raises(ValueError, match="one field of shape"):
        dcp.decompose_many(fields[0])
    bad = fields.copy()
    bad[2, 5, 1] = np.nan
    with pytest.raises(ValueError, match="field 2 of the stack"):
        dcp.decompose_many(bad)
    with pytest.raises(ValueError, match="field 0 of the stack"):
        dcp.decompose_many(np.zeros((2, len(F) + 1, 3)))
    for chunk in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="chunk_size"):
            dcp.decompose_many(fields, chunk_size=chunk)


def test_not_tangent_fields_warn_per_field(torus):
    V, F, dcp = torus
    fields = tangent_fields(V, F, 2)
    fields[1] += ops.face_normals(V, F)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        many = dcp.decompose_many(fields)
    assert len([w for w in caught if "not tangent" in str(w.message)]) == 1
    assert many[0].report["normal_component"] < 1e-12 < many[1].report["normal_component"]


def test_cochain_decomposer_stack():
    sc = dec.SimplicialComplex(P.torus(n_major=12, n_minor=6)[1],
                               points=P.torus(n_major=12, n_minor=6)[0])
    dcp = dec.CochainDecomposer(sc, 1, star="barycentric")
    X = np.random.default_rng(4).standard_normal((5, sc.n_simplices(1)))
    for x, res in zip(X, dcp.decompose_many(X, chunk_size=2), strict=True):
        assert_same(res, dcp.decompose(x))
        assert res.report.passed


def test_primal_decomposer_stack(torus):
    from hodge.primal import PrimalDecomposer

    V, F, dcp = torus
    pd = PrimalDecomposer(dcp, star="barycentric")
    X = np.random.default_rng(7).standard_normal((3, dcp.complex.n_simplices(1)))
    for x, res in zip(X, pd.decompose_many(X, chunk_size=2), strict=True):
        assert_same(res, pd.decompose(x))


def test_implicit_decomposer_stack():
    """The implicit decomposition's PSD solves refine the block until its worst column
    converges, so a column may get one refinement step more than alone: agreement to
    ``1e-10`` (the solver's tolerance is ``1e-12`` relative to the right-hand side)."""
    band = meshing.tet_band(meshing.shapes.torus(), resolution=16)
    dcp = ImplicitDecomposer(band)
    X = np.random.default_rng(5).standard_normal((3, len(band.T), 3))
    for x, res in zip(X, dcp.decompose_many(X, chunk_size=2), strict=True):
        one = dcp.decompose(x)
        for name in ("normal", "curl_free", "div_free", "harmonic"):
            ref = np.abs(one.parts[name]).max()
            assert np.abs(res.parts[name] - one.parts[name]).max() <= 1e-10 * max(ref, 1.0)
        assert res.report.passed == one.report.passed


# ------------------------------------------------------------------- CLI (hodge.batch)
def test_cli_stack(tmp_path, capsys):
    from hodge.cli import main
    from meshing.io import write_mesh

    V, F = P.torus(n_major=24, n_minor=12)
    mesh = tmp_path / "torus.obj"
    write_mesh(mesh, V, F)
    fields = tangent_fields(V, F, 5, seed=6)
    np.save(tmp_path / "frames.npy", fields)
    out = tmp_path / "out"
    code = main(["decompose", str(mesh), "--field", str(tmp_path / "frames.npy"), "--out",
                 str(out), "--json", "--chunk-size", "2"])
    rep = json.loads(capsys.readouterr().out)
    assert code == 0 and rep["status"] == "PASS" and rep["fields"] == 5
    assert len(rep["per_field"]) == 5 and all(r["status"] == "PASS" for r in rep["per_field"])
    data = np.load(out / "decomposition.npz")
    assert data["curl_free"].shape == (5, len(F), 3) and data["f"].shape[0] == 5
    dcp = Decomposer(V, F)
    for i in (0, 4):
        one = dcp.decompose(fields[i])
        for name in ("curl_free", "div_free", "harmonic"):
            np.testing.assert_allclose(data[name][i], one.parts[name], rtol=0,
                                       atol=TOL * np.abs(one.parts[name]).max())
        np.testing.assert_allclose(data["input"][i], fields[i])
    assert rep["per_field"][4]["max_residual"] == pytest.approx(
        max(one.report.reconstruction_residual, one.report.orthogonality_residual,
            one.report["harmonic_residual"]), abs=TOL)
    # the table: one summary, no traceback; a (m, 3) field keeps the single-field output
    code = main(["decompose", str(mesh), "--field", str(tmp_path / "frames.npy")])
    text = capsys.readouterr().out
    assert code == 0 and "5 fields" in text and "all passed" in text
    np.save(tmp_path / "one.npy", fields[0])
    code = main(["decompose", str(mesh), "--field", str(tmp_path / "one.npy"), "--json"])
    single = json.loads(capsys.readouterr().out)
    assert code == 0 and "per_field" not in single and single["status"] == "PASS"


def test_cli_stack_bad_shapes(tmp_path, capsys):
    from hodge.cli import main
    from meshing.io import write_mesh

    V, F = P.torus(n_major=12, n_minor=6)
    mesh = tmp_path / "torus.obj"
    write_mesh(mesh, V, F)
    np.save(tmp_path / "bad.npy", np.zeros((2, 3, len(F), 3)))
    assert main(["decompose", str(mesh), "--field", str(tmp_path / "bad.npy")]) == 2
    assert "an (m, 3) field or a stack (n, m, 3)" in capsys.readouterr().err
    np.save(tmp_path / "empty.npy", np.zeros((0, len(F), 3)))
    assert main(["decompose", str(mesh), "--field", str(tmp_path / "empty.npy")]) == 2
    assert "no fields" in capsys.readouterr().err


def test_cli_progress_bar_only_on_a_terminal(tmp_path, capsys, monkeypatch):
    import sys

    from hodge.cli import main
    from meshing.io import write_mesh

    V, F = P.torus(n_major=12, n_minor=6)
    write_mesh(tmp_path / "t.obj", V, F)
    np.save(tmp_path / "s.npy", tangent_fields(V, F, 3))
    argv = ["decompose", str(tmp_path / "t.obj"), "--field", str(tmp_path / "s.npy")]
    monkeypatch.delenv("HODGE_PROGRESS", raising=False)
    assert main(argv) == 0
    assert capsys.readouterr().err == ""                   # not a terminal: quiet
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "decomposing:" in err and "/3 [" in err          # the tqdm bar
    assert main([*argv, "--quiet"]) == 0
    assert "/3 [" not in capsys.readouterr().err


def test_compiled_and_numpy_block_paths_agree(torus, monkeypatch):
    """The compiled pass (dec.kernels) and the numpy pass give the same decomposition and
    report numbers for a block of fields."""
    from dec import kernels

    V, F, dcp = torus
    fields = tangent_fields(V, F, 4, seed=3)
    compiled = dcp.decompose_many(fields, chunk_size=4)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    plain = dcp.decompose_many(fields, chunk_size=4)
    for a, b in zip(compiled, plain, strict=True):
        assert_same(a, b)
        assert abs(a.report["complement_residual"] - b.report["complement_residual"]) <= TOL


def test_block_pool_reuses_only_blocks_no_result_uses(torus):
    V, F, dcp = torus
    pool = dcp.block_pool
    fields = tangent_fields(V, F, 6, seed=4)
    held = next(dcp.decompose_many(iter(fields[:3]), chunk_size=3))   # keeps its chunk
    kept = held.div_free.copy()
    for res in dcp.decompose_many(iter(fields[3:]), chunk_size=3):
        assert not np.shares_memory(res.div_free, held.div_free)
        assert not np.shares_memory(res.curl_free, held.curl_free)
    np.testing.assert_array_equal(held.div_free, kept)          # not overwritten
    first = [r.div_free.__array_interface__["data"][0] for r in
             dcp.decompose_many(iter(fields[:3]), chunk_size=3)]
    # those results are gone: the next chunk gets the same memory, and the same parts
    again = list(dcp.decompose_many(iter(fields[:3]), chunk_size=3))
    assert [r.div_free.__array_interface__["data"][0] for r in again] == first
    for v, res in zip(fields[:3], again, strict=True):
        assert_same(res, dcp.decompose(v))
    assert pool.nbytes > 0
    pool.clear()
    assert pool.nbytes == 0


def test_lazy_g_of_a_block_is_the_edge_solve_and_ignores_edits(torus):
    V, F, _ = torus
    fields = tangent_fields(V, F, 3, seed=5)
    lazy = Decomposer(V, F).decompose_many(fields, chunk_size=3)
    solved = Decomposer(V, F, div_free="solve").decompose_many(fields, chunk_size=3)
    for a, b in zip(lazy, solved, strict=True):
        assert a.lazy_potentials == ["g"]
        a.div_free[:] = 0.0                       # editing a part does not change g
        a.curl_free[:] = 0.0
        scale = np.abs(b.g).max()
        assert np.abs(a.g - b.g).max() <= 1e-9 * scale


def test_pipelined_and_one_thread_paths_agree(torus, monkeypatch):
    """The two-thread pipeline (solve of block i + 1 beside the checks of block i) gives the
    results of the one-thread path, in order, and reports a refused field after the results
    of the fields before it."""
    V, F, dcp = torus
    if not dcp._pipelined(3):
        pytest.skip("one core or no numba: the pipeline is not used")
    fields = tangent_fields(V, F, 7, seed=6)
    piped = list(dcp.decompose_many(iter(fields), chunk_size=3))
    monkeypatch.setattr(type(dcp), "_pipelined", lambda self, chunk: False)
    plain = list(dcp.decompose_many(iter(fields), chunk_size=3))
    for a, b in zip(piped, plain, strict=True):
        assert_same(a, b)
    bad = list(fields)
    bad[4] = np.full_like(bad[4], np.nan)
    for pipelined in (False, True):           # the one-thread path (patched), then the pipeline
        if pipelined:
            monkeypatch.undo()
        got = []
        with pytest.raises(ValueError, match="field 4 of the stack"):
            for res in dcp.decompose_many(iter(bad), chunk_size=3):
                got.append(res)
        assert len(got) == 3                  # the first chunk's results came out first
        for v, res in zip(fields[:3], got, strict=True):
            assert_same(res, dcp.decompose(v))


def test_pipelined_reports_carry_their_own_blocks_statistics(torus):
    """The second thread makes block i's results while block i + 1 solves: each result's
    poisson_incompatibility and timings["solve"] are those of its own block's solve."""
    import time

    V, F, _ = torus
    dcp = Decomposer(V, F)
    if not dcp._pipelined(3):
        pytest.skip("one core or no numba: the pipeline is not used")
    solve, results = dcp._block_solve, dcp._block_results
    seen = []

    def recorded(X, infos, tops=None):
        st = solve(X, infos, tops)
        seen.append((dcp.timings["solve"],
                     dcp.core.ranges[0].solver.last_incompatibility))
        return st

    def slow(*args, **kwargs):          # the next block's solve ends before these results
        time.sleep(0.2)
        return results(*args, **kwargs)

    dcp._block_solve, dcp._block_results = recorded, slow
    out = list(dcp.decompose_many(iter(tangent_fields(V, F, 9, seed=7)), chunk_size=3))
    assert len(seen) == 3 and len({s[1] for s in seen}) == 3
    for j, res in enumerate(out):
        assert res.report.timings["solve"] == seen[j // 3][0]
        assert res.report["poisson_incompatibility"] == seen[j // 3][1]


def test_results_before_a_failing_read_come_out_first(torus):
    V, F, dcp = torus
    fields = tangent_fields(V, F, 6, seed=8)

    def frames():
        for i, v in enumerate(fields):
            if i == 4:
                raise OSError("frame 4 unreadable")
            yield v

    got = []
    with pytest.raises(OSError, match="frame 4"):
        for res in dcp.decompose_many(frames(), chunk_size=3):
            got.append(res)
    assert len(got) == 3                      # as the one-thread path


def test_block_pool_serves_a_long_run_after_the_first_chunks(torus, monkeypatch):
    """A long run whose results are dropped as they come allocates blocks only for its
    first two chunks (the caller holds the last result of one chunk while the next is made).
    On the one-thread path, so that the count does not depend on thread timing (the
    pipeline has up to three chunks alive: the pool keeps twelve blocks per shape)."""
    from dec.projection import BlockPool

    V, F, _ = torus
    dcp = Decomposer(V, F)
    monkeypatch.setattr(type(dcp), "_pipelined", lambda self, chunk: False)
    fresh = []
    take = BlockPool.take

    def counting(self, shape):
        kept = {id(b) for blocks in self._blocks.values() for b in blocks}
        out = take(self, shape)
        fresh.append(id(out) not in kept)
        return out

    dcp.block_pool.take = counting.__get__(dcp.block_pool)
    fields = list(tangent_fields(V, F, 3, seed=9)) * 12
    for _ in dcp.decompose_many(iter(fields), chunk_size=3):
        pass
    assert len(fresh) == 4 * 12 and all(fresh[:4 * 2]) and not any(fresh[4 * 2:])

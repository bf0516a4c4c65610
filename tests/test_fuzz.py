"""Fuzzing the mesh readers and the ``hodge`` command (issue 12: bad input never crashes,
never lies, never destroys a file).

Every case runs in a forked child (``tests/fuzzing.py``): a crash or an abort is a failed
case, not a dead test runner; a hang is killed by the per-case timeout. 500 byte-mutated
files per format (OBJ, OFF, ASCII and binary PLY, ASCII and binary STL) go through
:func:`meshing.io.read_mesh` and 240 through ``hodge topology|decompose|repair``, with the
answers of exit 0 checked against an independent GF(2) rank computation (see the module
docstring of ``fuzzing``); 25 rewrites per format of the seed files that describe the same mesh
(comments, blanks, CRLF, header comments) must read back as exactly the seed.
``benchmarks/fuzz.py`` runs the same machinery longer. Below the fuzz runs: regression tests of
the reader bugs they found (a hang, printed warnings, files read as another mesh).
"""

import os
import signal
import time

import numpy as np
import pytest
from fuzzing import (
    FAILURES,
    READER_FORMATS,
    Case,
    format_table,
    gf2_rank,
    independent_topology,
    make_cases,
    run_cases,
    seed_files,
    tally,
)

JOBS = 2
N_PER_FORMAT = 500
N_CLI = 240


def _failures(outcomes):
    bad = [o for o in outcomes if o.outcome in FAILURES]
    return "\n".join(f"{o.outcome}: {o.case.label} {' '.join(o.case.argv)}: {o.detail[:400]}"
                     for o in bad[:20])


# ------------------------------------------------------------------ the independent check


def test_gf2_rank_small_matrices():
    assert gf2_rank(np.zeros((3, 4), dtype=bool)) == 0
    assert gf2_rank(np.eye(5, dtype=bool)) == 5
    # rows 1+2 = row 3 over GF(2) (over the rationals the rank is 3)
    A = np.array([[1, 1, 0], [0, 1, 1], [1, 0, 1]], dtype=bool)
    assert gf2_rank(A) == 2 and np.linalg.matrix_rank(A.astype(float)) == 3
    rng = np.random.default_rng(0)
    for shape in ((7, 13), (40, 9), (70, 70)):
        B = rng.random(shape) < 0.3
        C = B.copy()
        C[-1] = C[0] ^ C[1]                           # a dependent row
        assert gf2_rank(C) <= min(shape) and gf2_rank(C) == gf2_rank(C.T)
        assert gf2_rank(np.vstack([C, C])) == gf2_rank(C)


@pytest.mark.parametrize("name, betti", [("tetrahedron", [1, 0, 1]), ("cube", [1, 0, 1]),
                                         ("torus", [1, 2, 1])])
def test_independent_topology_of_the_seeds(name, betti):
    seed = next(s for s, _ in seed_files("obj") if s.name == name)
    ind = independent_topology(seed.triangles)
    assert ind["valid"] and ind["betti"] == betti
    assert ind["euler"] == betti[0] - betti[1] + betti[2]


def test_independent_topology_non_orientable_and_invalid():
    from dec import primitives as P

    V, F = P.projective_plane()
    assert independent_topology(F)["betti"] == [1, 1, 1]     # Z/2: RP^2 has b1 = b2 = 1
    V, F = P.klein_bottle()
    assert independent_topology(F)["betti"] == [1, 2, 1]
    assert not independent_topology([[0, 1, 1], [0, 1, 2]])["valid"]
    assert independent_topology([[0, 1, 2], [2, 1, 0]])["duplicate"]


# ------------------------------------------------------------------ the machinery itself


def _segfault():
    os.kill(os.getpid(), signal.SIGSEGV)


def _abort():
    os.abort()


def _hang():
    while True:
        time.sleep(0.01)


def _prints():
    print("hello")
    return {"status": "ok", "problems": [], "topology": {}}


def _c_level_write():
    os.write(2, b"from C\n")                          # below sys.stderr
    return {"status": "ok", "problems": [], "topology": {}}


def _warns():
    np.float64(1e308) * 10                            # RuntimeWarning: overflow
    return {"status": "ok", "problems": [], "topology": {}}


def _raises():
    raise RuntimeError("boom")


def _exits():
    raise SystemExit(3)


def _fine():
    return {"status": "ok", "problems": [], "topology": {}}


def test_machinery_classifies_every_failure():
    funcs = [(_segfault, "crash"), (_abort, "crash"), (_hang, "hang"), (_prints, "stray"),
             (_c_level_write, "stray"), (_warns, "stray"), (_raises, "crash"),
             (_exits, "crash"), (_fine, "ok")]
    cases = [Case("call", "obj", b"", f.__name__, func=f, timeout=1.0) for f, _ in funcs]
    t0 = time.perf_counter()
    got = [o.outcome for o in run_cases(cases, jobs=JOBS)]
    assert got == [want for _, want in funcs]
    assert time.perf_counter() - t0 < 20


# ------------------------------------------------------------------ regressions


def test_ply_without_end_header_is_refused_not_a_hang():
    """meshio's PLY header loop never ends at the end of the file (it skips blank lines
    until a significant one): a truncated header hung ``read_mesh`` forever."""
    cases = [Case("read", "ply-ascii", data, "truncated header", timeout=10.0)
             for data in (b"ply\n", b"ply\nformat ascii 1.0\nelement vertex 4\n",
                          b"ply\nformat ascii 1.0\ncomment end_header\n\n\n")]
    out = run_cases(cases, jobs=JOBS)
    assert [o.outcome for o in out] == ["error"] * 3, _failures(out)
    assert all("end_header" in o.detail for o in out)


def test_ply_counts_are_read_as_meshio_reads_them():
    """meshio takes the count of ``element face 1000000000000t ...`` (a prefix match) and
    looped over 1e12 faces; the size check skipped the line (not three tokens)."""
    lines = _ply_lines()
    i = lines.index("element face 4")
    lines[i:i + 2] = ["element face 1000000000000t uchar int vertex_indices"]
    out = run_cases([Case("read", "ply-ascii", "\n".join(lines).encode(), "prefix count",
                          timeout=10.0)], jobs=1)
    assert out[0].outcome == "error" and "more elements than" in out[0].detail, \
        _failures(out)


def _read(tmp_path, name, data):
    from meshing.io import read_mesh

    path = tmp_path / name
    path.write_bytes(data)
    return read_mesh(path)


def _stl_tetra_lines():
    return seed_files("stl-ascii")[0][1].decode().split("\n")


@pytest.mark.parametrize("edit, match", [
    # a normal line and a vertex line swapped: meshio read the normal as a vertex
    (lambda ln: ln.__setitem__(slice(1, 4), [ln[3], ln[2], ln[1]]), "facet 0"),
    (lambda ln: ln.__setitem__(3, "vertex 5 1 0 0"), "not whole facets"),   # took "1 0 0"
    (lambda ln: ln.__setitem__(3, "vurtex 1 0 0"), "facet 0"),
    (lambda ln: ln.__delitem__(1), "not whole facets"),                       # no normal
    (lambda ln: ln.__delitem__(slice(-2, None)), "nothing outside"),          # no endsolid
    (lambda ln: ln.insert(8, "junk"), "not whole facets"),
])
def test_ascii_stl_is_read_strictly(tmp_path, edit, match):
    """meshio's ASCII STL reader takes the last three numbers of every line: a swapped,
    missing or extra line gave another mesh, silently."""
    from meshing.io import MeshReadError

    lines = _stl_tetra_lines()
    edit(lines)
    with pytest.raises(MeshReadError, match=match):
        _read(tmp_path, "t.stl", "\n".join(lines).encode())


def test_ascii_stl_variants_that_are_valid(tmp_path):
    lines = _stl_tetra_lines()
    text = "\n".join(lines)
    two = text + "\n" + text.replace("tetrahedron", "second")        # two solids
    upper = text.upper().replace("\n", "\r\n")                     # CRLF, upper case
    flat = "\n".join([lines[0], " ".join(lines[1:-2]), lines[-2]])  # facets on one line
    for data in (two, upper, flat):
        V, F, _ = _read(tmp_path, "t.stl", data.encode())
        assert V.shape == (4, 3) and len(F) == 4 * (2 if data is two else 1)
        # two solids of the same facets: every face twice
        assert independent_topology(F)["duplicate"] == (data is two)


def _ply_lines():
    return seed_files("ply-ascii")[0][1].decode().split("\n")


@pytest.mark.parametrize("edit, match", [
    (lambda ln: ln.__setitem__(-5, "4 0 2 1"), "face 0 of 4"),       # 4 declared, 3 given
    (lambda ln: ln.__setitem__(-5, "3 0 2 1 3"), "face 0 of 4"),     # an undeclared value
    (lambda ln: ln.insert(-1, "3 0 1 2"), "after the 4 declared"),   # an extra face line
])
def test_ascii_ply_body_must_match_its_header(tmp_path, edit, match):
    """meshio read "4 0 2 1" as the triangle (0, 2, 1) and ignored extra values and lines."""
    from meshing.io import MeshReadError

    lines = _ply_lines()
    edit(lines)
    with pytest.raises(MeshReadError, match=match):
        _read(tmp_path, "t.ply", "\n".join(lines).encode())


def test_binary_ply_body_must_match_its_header(tmp_path):
    from meshing.io import MeshReadError

    seed, data = seed_files("ply-binary")[1]                        # cube, quads, float32
    V, F, _ = _read(tmp_path, "c.ply", data)
    assert len(F) == 12 and independent_topology(F)["betti"] == [1, 0, 1]
    with pytest.raises(MeshReadError, match="bytes after the header"):
        _read(tmp_path, "c.ply", data + b"\x00")                    # trailing bytes
    head = data.index(b"end_header\n") + 11 + 8 * 12               # first face: count 4
    for count in (3, 5):        # a changed list count shifts every face after it
        bad = data[:head] + bytes([count]) + data[head + 1:]
        with pytest.raises(MeshReadError):
            _read(tmp_path, "c.ply", bad)
    # mixed triangles and quads (the walk, not the uniform fast path), big endian
    seed = next(s for s in __import__("fuzzing").seed_meshes() if s.name == "cube")
    mixed = __import__("fuzzing").Seed("mixed", seed.V, seed.polygons[:5] + (
        (1, 5, 7), (1, 7, 3)), (1, 0, 1))
    V, F, _ = _read(tmp_path, "m.ply", __import__("fuzzing")._ply_binary(mixed, 2))
    assert len(F) == 12 and independent_topology(F)["betti"] == [1, 0, 1]


def test_ply_faces_before_vertices_are_refused(tmp_path):
    """meshio reads the first block of the body as the vertices whatever the header says."""
    from meshing.io import MeshReadError

    lines = _ply_lines()
    i, j = lines.index("element vertex 4"), lines.index("element face 4")
    lines[i:j + 2] = lines[j:j + 2] + lines[i:j]
    with pytest.raises(MeshReadError, match="expected 'vertex' then 'face'"):
        _read(tmp_path, "t.ply", "\n".join(lines).encode())


def test_obj_index_zero_is_refused(tmp_path):
    """Index 0 became "the vertex count so far", so before the last vertex line it silently
    named a vertex defined later."""
    from meshing.io import MeshReadError

    data = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\nv 0 0 1\nf 1 2 3\n"
    with pytest.raises(MeshReadError, match="index 0"):
        _read(tmp_path, "z.obj", data)


@pytest.mark.parametrize("extra", [b"3 0 1 2\n", b"0.5 0.5 0.5\n"])
def test_off_lines_beyond_the_counts_are_refused(tmp_path, extra):
    """A face line beyond the declared count was dropped silently (both parsers)."""
    from meshing.io import MeshReadError

    data = seed_files("off")[0][1] + extra
    for text in (data, b"# comment: the slow parser\n" + data):
        with pytest.raises(MeshReadError, match="the file has 9 data lines"):
            _read(tmp_path, "e.off", text)


def test_huge_coordinates_are_refused(tmp_path):
    """1e200 is finite, but its squares are not: the CLI printed numpy's overflow warnings
    and refused its own JSON (an infinite loop length) with a misleading message."""
    from meshing.io import MAX_COORDINATE, MeshReadError

    tet = seed_files("obj")[0][1]
    V, F, _ = _read(tmp_path, "ok.obj", tet.replace(b"v 1.0 0.0 0.0", b"v 1e75 0.0 0.0"))
    assert V.max() == MAX_COORDINATE
    for big in (b"1e200", b"-1.5e76", b"1e308"):
        with pytest.raises(MeshReadError, match="lengths and areas would overflow"):
            _read(tmp_path, "big.obj", tet.replace(b"v 1.0 0.0 0.0", b"v " + big + b" 0 0"))


def _pinched_torus():
    """The 6 x 4 torus with vertex 14 glued to vertex 0: a vertex whose two fans are joined
    through the surface, which repair splits into two vertices at one point."""
    from dec import primitives as P

    V, F = P.torus(n_major=6, n_minor=4)
    return V, np.where(F == 14, 0, F)


def test_stl_cannot_hold_split_vertices(tmp_path, capsys):
    """``hodge repair`` splits a pinched vertex into two at the same point; STL, which names
    vertices by their float32 coordinates, welded them back: the file written held the
    unrepaired mesh while the report gave the Betti numbers of the repaired one."""
    from dec import primitives as P
    from hodge.cli import main
    from meshing.io import write_mesh

    V0, F0 = P.torus(n_major=6, n_minor=4)                 # vertex 14 moved onto vertex 0
    with pytest.raises(ValueError, match="vertices 0 and 24 have the same"):
        write_mesh(tmp_path / "d.stl", np.vstack([V0, V0[:1]]), np.where(F0 == 14, 24, F0))
    V, F = _pinched_torus()
    src = tmp_path / "pinched.obj"
    write_mesh(src, V, F)
    assert main(["repair", str(src), str(tmp_path / "out.stl")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "STL identifies vertices" in err
    assert not (tmp_path / "out.stl").exists()
    assert main(["repair", str(src), str(tmp_path / "out.ply"), "--json"]) == 0
    import json

    report = json.loads(capsys.readouterr().out)
    from meshing.io import read_mesh

    V2, F2, _ = read_mesh(tmp_path / "out.ply")
    assert report["vertices_split"] == 1
    assert report["betti_after"] == independent_topology(F2)["betti"] == [1, 2, 1]
    write_mesh(tmp_path / "plain.stl", V, F)     # vertex 14 unreferenced: STL is fine


# ------------------------------------------------------------------ the fuzz runs


@pytest.fixture(scope="module")
def reader_outcomes():
    cases = make_cases(N_PER_FORMAT, 0, seed=12)
    t0 = time.perf_counter()
    out = run_cases(cases, jobs=JOBS)
    print(f"\n{len(cases)} reader cases in {time.perf_counter() - t0:.1f} s\n"
          + format_table(tally(out)))
    return out


@pytest.mark.parametrize("fmt", READER_FORMATS)
def test_reader_fuzz(reader_outcomes, fmt):
    out = [o for o in reader_outcomes if o.case.fmt == fmt]
    assert len(out) >= N_PER_FORMAT + 3 + N_PER_FORMAT // 20
    assert not any(o.outcome in FAILURES for o in out), _failures(out)
    # the seeds, and rewrites of them that describe the same mesh, read back exactly
    seeds = [o for o in out if o.case.expect is not None]
    assert len(seeds) == 3 + N_PER_FORMAT // 20
    assert all(o.outcome == "ok" for o in seeds), _failures(seeds)
    counts = tally(out)[fmt]
    # the mutations reach both sides: some files still read (and are checked), most fail
    assert counts["ok"] >= 0.03 * len(out) and counts["error"] >= 0.3 * len(out), counts


def test_cli_fuzz():
    cases = make_cases(0, N_CLI, seed=13)
    t0 = time.perf_counter()
    out = run_cases(cases, jobs=JOBS)
    table = tally(out)
    print(f"\n{len(cases)} CLI cases in {time.perf_counter() - t0:.1f} s\n" + format_table(table))
    assert len(out) >= 200
    assert not any(o.outcome in FAILURES for o in out), _failures(out)
    for cmd in ("topology", "decompose", "repair"):
        assert table[f"cli {cmd}"]["ok"] >= 3, table     # answers checked for every command
    assert any(o.case.out_exists for o in out)          # OUT existed: refused, kept

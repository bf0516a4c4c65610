"""Fuzzing machinery for the mesh readers and the ``hodge`` command (issue 12).

Shared by ``tests/test_fuzz.py`` (a few thousand cases inside the suite) and
``benchmarks/fuzz.py`` (long runs). Three pieces:

* **Seeds** (:func:`seed_files`): a tetrahedron, a cube of quads and a small torus, written by
  this module itself (no project writer involved) as OBJ, OFF, ASCII PLY, binary PLY, ASCII
  STL and binary STL, with variants of each syntax (comments, ``a/t/n`` and negative OBJ
  indices, face colours in OFF, float32/float64 and both byte orders in binary PLY).
* **Mutations** (:func:`mutate`): 1-3 of bit flips, random bytes written, inserted or
  deleted, truncation, duplicated/deleted/swapped lines, numbers replaced by huge values,
  NaN, inf, negative, float or overflowing integers, header counts changed, binary fields
  overwritten with special patterns, splices of two files. Deterministic in the seed.
* **Isolation** (:func:`run_cases`): every case runs in a child made by ``os.fork()`` of the
  parent, which has imported everything already (a fork costs about a millisecond where a new
  interpreter costs half a second). The child points file descriptors 1 and 2 at files
  (``os.dup2``, so C-level output is caught too), arms ``SIGALRM`` with the default action
  (a hang kills the child, even inside C code) and an address-space limit (a header that
  declares 1e12 vertices fails with MemoryError instead of waking the OOM killer), runs the
  reader or ``hodge.cli.main`` and writes a small JSON result to a file before
  ``os._exit(0)``. The parent waits on a pidfd with its own deadline (SIGKILL as a backstop)
  and classifies the case from the exit status, the captured output and the result.

Outcomes: ``ok`` (read or exit 0, every check passed), ``error`` (a clean refusal: the
reader raised :class:`meshing.io.MeshReadError`; the command exited 2 with one line on
stderr, or 1 with a FAIL certificate), and the failures ``crash`` (killed by a signal, an
exception other than MeshReadError, no result), ``hang``, ``stray`` (any output where none
is allowed), ``internal`` (the command reported an internal error on a bad file) and
``wrong`` (an independent check disagreed with the answer).

The independent check of a successful read recomputes the counts ``V`` (referenced
vertices), ``E`` (unique sorted edges), ``F`` and the Betti numbers over GF(2) by Gaussian
elimination of the dense boundary matrices, ``b_0 = V - r_1``, ``b_1 = E - r_1 - r_2``,
``b_2 = F - r_2`` (``r_k`` the rank of the boundary map of k-simplices), and compares them
with ``dec.SimplicialComplex(F).betti_numbers()`` (gudhi) and with
``euler_characteristic()``; ``b_0 - b_1 + b_2 = V - E + F`` ties the two together.
"""

from __future__ import annotations

import contextlib
import gc
import hashlib
import json
import os
import re
import resource
import select
import signal
import struct
import sys
import tempfile
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

READER_FORMATS = ("obj", "off", "ply-ascii", "ply-binary", "stl-ascii", "stl-binary")
EXTENSION = {"obj": ".obj", "off": ".off", "ply-ascii": ".ply", "ply-binary": ".ply",
             "stl-ascii": ".stl", "stl-binary": ".stl"}
OUTCOMES = ("ok", "error", "crash", "hang", "stray", "internal", "wrong")
FAILURES = ("crash", "hang", "stray", "internal", "wrong")
READER_TIMEOUT = 20.0        # seconds per case; a seed reads in a few milliseconds
CLI_TIMEOUT = 60.0
MEMORY_HEADROOM = 3 << 30    # bytes of address space a child may add to the parent's
MAX_CHECKED_FACES = 4000     # larger results get the counts and invariants, not the ranks

# ------------------------------------------------------------------------------- seeds


@dataclass(frozen=True)
class Seed:
    """A seed mesh: vertices, polygons (lists of 0-based indices) and its known topology."""

    name: str
    V: np.ndarray
    polygons: tuple
    betti: tuple

    @property
    def triangles(self) -> np.ndarray:
        """Fan triangulation ``(p0, pi, pi+1)`` of every polygon (what the readers return)."""
        return np.array([(p[0], p[i], p[i + 1]) for p in self.polygons
                         for i in range(1, len(p) - 1)], dtype=np.int64)


def seed_meshes() -> list[Seed]:
    """Tetrahedron (4 triangles), cube (6 quads) and a torus (48 triangles, b_1 = 2)."""
    from dec import primitives as P

    tet = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    tet_f = ((0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3))
    cube = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
    cube_f = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
              (1, 5, 7, 3))
    Vt, Ft = P.torus(n_major=6, n_minor=4)
    return [Seed("tetrahedron", tet, tet_f, (1, 0, 1)),
            Seed("cube", cube, cube_f, (1, 0, 1)),
            Seed("torus", np.asarray(Vt, dtype=np.float64),
                 tuple(tuple(int(i) for i in f) for f in Ft), (1, 2, 1))]


def _num(x: float) -> str:
    return repr(float(x))


def _obj(seed: Seed, variant: int) -> bytes:
    out = []
    if variant == 1:
        out.append("# cube with quads, normals and a/b/c indices\nmtllib none.mtl\no cube\n")
    for p in seed.V:
        out.append("v " + " ".join(map(_num, p)) + ("\n" if variant != 2 else " 1.0\n"))
    if variant == 1:
        out.append("vn 0 0 1\nvt 0.5 0.5\ng faces\ns off\n")
    n = len(seed.V)
    for f in seed.polygons:
        if variant == 1:
            out.append("f " + " ".join(f"{i + 1}/1/1" for i in f) + "\n")
        elif variant == 2:                                  # negative (relative) indices
            out.append("f " + " ".join(f"{i - n}" for i in f) + "\n")
        else:
            out.append("f " + " ".join(str(i + 1) for i in f) + "\n")
    return "".join(out).encode()


def _off(seed: Seed, variant: int) -> bytes:
    head = f"OFF {len(seed.V)} {len(seed.polygons)} 0\n" if variant == 2 else \
        f"OFF\n{len(seed.V)} {len(seed.polygons)} 0\n"
    out = [head if variant != 1 else "OFF\n# a comment\n\n" + head[4:]]
    for p in seed.V:
        out.append(" ".join(map(_num, p)) + "\n")
    for f in seed.polygons:
        out.append(f"{len(f)} " + " ".join(map(str, f)) + (" 255 0 0\n" if variant == 1
                                                           else "\n"))
    return "".join(out).encode()


def _ply_header(seed: Seed, fmt: str, vtype: str, itype: str, extra: bool) -> str:
    return (f"ply\nformat {fmt} 1.0\ncomment fuzz seed {seed.name}\n"
            f"element vertex {len(seed.V)}\nproperty {vtype} x\nproperty {vtype} y\n"
            f"property {vtype} z\n" + ("property uchar red\n" if extra else "") +
            f"element face {len(seed.polygons)}\nproperty list uchar {itype} vertex_indices\n"
            "end_header\n")


def _ply_ascii(seed: Seed, variant: int) -> bytes:
    out = [_ply_header(seed, "ascii", "float" if variant == 1 else "double", "int",
                       variant == 2)]
    for p in seed.V:
        out.append(" ".join(map(_num, p)) + (" 7\n" if variant == 2 else "\n"))
    for f in seed.polygons:
        out.append(f"{len(f)} " + " ".join(map(str, f)) + "\n")
    return "".join(out).encode()


def _ply_binary(seed: Seed, variant: int) -> bytes:
    order = "big" if variant == 2 else "little"
    e = ">" if order == "big" else "<"
    vtype, vcode = ("float", "f") if variant == 1 else ("double", "d")
    itype, icode = ("uint", "I") if variant == 1 else ("int", "i")
    body = [_ply_header(seed, f"binary_{order}_endian", vtype, itype, False).encode()]
    body.append(np.asarray(seed.V, dtype=e + vcode).tobytes())
    for f in seed.polygons:
        body.append(struct.pack(f"{e}B{len(f)}{icode}", len(f), *f))
    return b"".join(body)


def _stl_ascii(seed: Seed, variant: int) -> bytes:
    out = [f"solid {seed.name}\n"]
    for t in seed.triangles:
        out.append("  facet normal 0 0 0\n    outer loop\n")
        for i in t:
            out.append("      vertex " + " ".join(map(_num, seed.V[i])) + "\n")
        out.append("    endloop\n  endfacet\n")
    out.append(f"endsolid {seed.name}\n")
    return "".join(out).encode()


def _stl_binary(seed: Seed, variant: int) -> bytes:
    T = seed.triangles
    rec = np.zeros(len(T), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = seed.V[T]
    header = f"binary STL fuzz seed {seed.name}".encode().ljust(80, b" ")
    return header + struct.pack("<I", len(T)) + rec.tobytes()


WRITERS = {"obj": _obj, "off": _off, "ply-ascii": _ply_ascii, "ply-binary": _ply_binary,
           "stl-ascii": _stl_ascii, "stl-binary": _stl_binary}


def seed_files(fmt: str) -> list[tuple[Seed, bytes]]:
    """The seed meshes of one format, each seed in its own syntax variant (index 0, 1, 2)."""
    return [(s, WRITERS[fmt](s, i)) for i, s in enumerate(seed_meshes())]


# ------------------------------------------------------------------------------- mutations

_NUMBER = re.compile(rb"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")
_SPECIAL = (b"1e308", b"1e400", b"-1e400", b"nan", b"NaN", b"inf", b"-inf", b"-1", b"-0",
            b"0", b"1", b"2.5", b"-3.0", b"1e-320", b"2147483647", b"2147483648",
            b"4294967296", b"9223372036854775807", b"9223372036854775808",
            b"99999999999999999999999", b"", b"0x10", b"1_000", b"+4", b"3e", b"--1", b"\xff")
_BINARY_SPECIAL = (b"\xff\xff\xff\xff", b"\x7f\xff\xff\xff", b"\x80\x00\x00\x00",
                   b"\x00\x00\x80\x7f", b"\x00\x00\xc0\x7f", b"\x00\x00\x00\x00",
                   struct.pack("<d", float("nan")), struct.pack("<d", float("inf")),
                   struct.pack("<d", 1e308), b"\xff", b"\x00")


def _flip(rng, data, fmt):
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 9))):
        if b:
            i = int(rng.integers(len(b)))
            b[i] ^= 1 << int(rng.integers(8))
    return bytes(b)


def _overwrite(rng, data, fmt):
    if not data:
        return data
    i = int(rng.integers(len(data)))
    k = int(rng.integers(1, 9))
    return data[:i] + rng.integers(0, 256, k, dtype=np.uint8).tobytes() + data[i + k:]


def _insert(rng, data, fmt):
    i = int(rng.integers(len(data) + 1))
    pick = rng.integers(3)
    ins = (rng.integers(0, 256, int(rng.integers(1, 17)), dtype=np.uint8).tobytes()
           if pick == 0 else bytes(rng.choice(list(b" \t\r\n#/-.e0123456789"),
                                              int(rng.integers(1, 9)))) if pick == 1
           else rng.choice([b"\n", b"\r\n", b"\x00", b"#", b" ", b"\n\n\n", b"f 1 2\n",
                            b"v 1 2\n", b"f 1 1 1\n", b"4 0 1 2\n", b"endloop\n"]))
    return data[:i] + ins + data[i:]


def _delete(rng, data, fmt):
    if not data:
        return data
    i = int(rng.integers(len(data)))
    return data[:i] + data[i + int(rng.integers(1, 33)):]


def _truncate(rng, data, fmt):
    return data[:int(rng.integers(len(data) + 1))]


def _lines(rng, data, fmt):
    lines = data.split(b"\n")
    if len(lines) < 2:
        return data
    i, j = (int(x) for x in rng.integers(len(lines), size=2))
    op = rng.integers(4)
    if op == 0:
        lines.insert(j, lines[i])                   # duplicated line
    elif op == 1:
        del lines[i]
    elif op == 2:
        lines[i], lines[j] = lines[j], lines[i]
    else:
        lines[i:i] = [lines[i]] * int(rng.integers(2, 40))  # many copies
    return b"\n".join(lines)


def _number(rng, data, fmt):
    spans = [m.span() for m in _NUMBER.finditer(data[:200_000])]
    if not spans:
        return data
    out = data
    for _ in range(int(rng.integers(1, 4))):
        a, b = spans[int(rng.integers(len(spans)))]
        if b > len(out):
            continue
        kind = rng.integers(4)
        new = (_SPECIAL[int(rng.integers(len(_SPECIAL)))] if kind < 2 else
               str(int(out[a:b].split(b".")[0] or 0) + int(rng.integers(-3, 4))).encode()
               if kind == 2 and re.fullmatch(rb"-?\d+", out[a:b]) else
               repr(float(rng.standard_normal() * 10.0 ** rng.integers(-5, 6))).encode())
        out = out[:a] + new + out[b:]
    return out


def _header_count(rng, data, fmt):
    """Change an element count: the PLY ``element`` lines, the OFF counts, the STL facet count."""
    if fmt.startswith("stl-binary") and len(data) >= 84:
        n = struct.unpack("<I", data[80:84])[0]
        new = int(rng.choice([0, 1, n - 1, n + 1, 2 * n, 2 ** 31, 2 ** 32 - 1]))
        return data[:80] + struct.pack("<I", new % 2 ** 32) + data[84:]
    if fmt.startswith("ply"):
        m = list(re.finditer(rb"element (\w+) (\d+)", data[:4096]))
    elif fmt == "off":
        m = list(re.finditer(rb"(\d+) (\d+)", data[:200]))[:1]
    else:
        m = []
    if not m:
        return _number(rng, data, fmt)
    g = m[int(rng.integers(len(m)))]
    grp = 2 if fmt.startswith("ply") or rng.integers(2) else 1
    n = int(g.group(grp))
    new = rng.choice([0, 1, n - 1, n + 1, 2 * n, n + 1000, 10 ** 9, 10 ** 12, 2 ** 63, -1])
    return data[:g.start(grp)] + str(int(new)).encode() + data[g.end(grp):]


def _binary_field(rng, data, fmt):
    """Overwrite an aligned 1-8 byte field of the body with a special pattern."""
    start = data.find(b"end_header\n") + 11 if fmt.startswith("ply") else 80
    if len(data) <= start + 1:
        return data
    pat = _BINARY_SPECIAL[int(rng.integers(len(_BINARY_SPECIAL)))]
    i = start + 4 * int(rng.integers(max(1, (len(data) - start) // 4)))
    return data[:i] + pat + data[i + len(pat):]


def _splice(rng, data, fmt):
    other = seed_files(fmt)[int(rng.integers(3))][1]
    i, j = int(rng.integers(len(data) + 1)), int(rng.integers(len(other) + 1))
    return data[:i] + other[j:]


def equivalent(data: bytes, fmt: str, rng: np.random.Generator) -> tuple[bytes, list[str]]:
    """A rewrite of a seed file that describes the same mesh: CRLF line ends, runs of blanks
    and tabs between tokens, comment and blank lines, header comments, a binary STL header
    that starts with "solid". The reader must return the seed exactly (never lies: the same
    answer for the same mesh, whichever parser path the file takes)."""
    names = []
    text = fmt in ("obj", "off", "ply-ascii", "stl-ascii")
    head, sep, body = data.partition(b"end_header\n") if fmt.startswith("ply") else \
        (b"", b"", data)
    if fmt.startswith("ply") and rng.random() < 0.7:
        lines = head.split(b"\n")
        lines.insert(int(rng.integers(2, len(lines))), b"comment equivalent " +
                     bytes(rng.choice(list(b"abc 123#"), 8)))
        head, names = b"\n".join(lines), names + ["header comment"]
    if fmt == "stl-binary" and rng.random() < 0.7:
        body = b"solid, but binary".ljust(80) + body[80:]
        names.append("solid header")
    if text and fmt != "stl-ascii" and fmt != "ply-ascii" and rng.random() < 0.6:
        lines = body.split(b"\n")
        for _ in range(int(rng.integers(1, 5))):
            i = int(rng.integers(len(lines) + 1))
            lines.insert(i, rng.choice([b"# a comment", b"", b"   ", b"#"]))
        k = int(rng.integers(len(lines)))
        if lines[k].strip() and not lines[k].startswith(b"#"):
            lines[k] += b" # trailing comment"
        body, names = b"\n".join(lines), names + ["comments"]
    if text and rng.random() < 0.6:
        body = re.sub(rb"(?<=\S) (?=\S)", lambda m: rng.choice([b" ", b"  ", b"\t", b" \t "]),
                      body)
        names.append("blanks")
    if text and rng.random() < 0.4:
        body, names = body + b"\n\n  \n", names + ["trailing blank lines"]
    out = head + sep + body
    if text and rng.random() < 0.4:
        out, names = out.replace(b"\n", b"\r\n"), names + ["crlf"]
    return out, names or ["none"]


MUTATORS = (_flip, _overwrite, _insert, _delete, _truncate, _lines, _number, _header_count,
            _binary_field, _splice)
_TEXT_WEIGHTS = np.array([2, 1, 2, 2, 1, 3, 5, 3, 0, 1], dtype=float)
_BINARY_WEIGHTS = np.array([3, 2, 1, 1, 1, 1, 1, 3, 5, 1], dtype=float)


def mutate(data: bytes, fmt: str, rng: np.random.Generator) -> tuple[bytes, list[str]]:
    """1-3 random mutations of ``data`` (weights tuned per text/binary format)."""
    w = _BINARY_WEIGHTS if fmt in ("ply-binary", "stl-binary") else _TEXT_WEIGHTS
    names = []
    for _ in range(int(rng.choice([1, 1, 2, 3]))):
        f = MUTATORS[int(rng.choice(len(MUTATORS), p=w / w.sum()))]
        data = f(rng, data, fmt)
        names.append(f.__name__.lstrip("_"))
    return data, names


# ------------------------------------------------------------------------------- checks


def gf2_rank(A) -> int:
    """Rank over GF(2) of a 0/1 matrix by Gaussian elimination, rows as Python integers.

    Each row (an integer whose bit ``j`` is entry ``j``) is reduced by the pivot rows kept so
    far, XOR by XOR on its leading bit, until it vanishes (dependent) or shows a new leading
    bit (a new pivot row); the rank is the number of pivot rows. Exact, and for the small
    matrices of the fuzz cases faster than array elimination."""
    A = np.asarray(A, dtype=bool)
    if A.ndim != 2 or A.size == 0:
        return 0
    weights = [1 << j for j in range(A.shape[1])]
    return _gf2_rank_rows([sum(weights[j] for j in np.flatnonzero(row)) for row in A])


def _gf2_rank_rows(rows) -> int:
    pivots: dict[int, int] = {}              # leading bit -> pivot row
    for r in rows:
        while r:
            top = r.bit_length() - 1
            if top not in pivots:
                pivots[top] = r
                break
            r ^= pivots[top]
    return len(pivots)


def independent_topology(S: np.ndarray) -> dict:
    """Counts, validity and GF(2) Betti numbers of a triangle list, by plain numpy.

    ``valid`` is False when a row repeats a vertex or two rows are the same triangle (the
    complex must refuse those); the ranks are skipped (``betti`` None) then or above
    :data:`MAX_CHECKED_FACES` faces."""
    S = np.asarray(S, dtype=np.int64)
    srt = np.sort(S, axis=1)
    degenerate = bool((srt[:, 1:] == srt[:, :-1]).any())
    faces = np.unique(srt, axis=0)
    duplicate = len(faces) != len(srt)
    verts = np.unique(S)
    edges = np.unique(np.concatenate([srt[:, [0, 1]], srt[:, [0, 2]], srt[:, [1, 2]]]), axis=0)
    out = {"valid": not (degenerate or duplicate), "degenerate": degenerate,
           "duplicate": duplicate, "vertices": len(verts), "edges": len(edges),
           "faces": len(faces), "euler": len(verts) - len(edges) + len(faces), "betti": None}
    if not out["valid"] or len(faces) > MAX_CHECKED_FACES:
        return out
    # boundary maps over GF(2), one integer per simplex with a bit per face of it:
    # d1 row of an edge = its two vertex bits, d2 row of a triangle = its three edge bits
    vid = np.searchsorted(verts, edges)
    ekey = edges[:, 0] * (verts[-1] + 1) + edges[:, 1]
    fe = np.stack([np.searchsorted(ekey, faces[:, a] * (verts[-1] + 1) + faces[:, b])
                   for a, b in ((0, 1), (0, 2), (1, 2))], axis=1)
    r1 = _gf2_rank_rows((1 << a) | (1 << b) for a, b in vid.tolist())
    r2 = _gf2_rank_rows((1 << a) | (1 << b) | (1 << c) for a, b, c in fe.tolist())
    out["betti"] = [len(verts) - r1, len(edges) - r1 - r2, len(faces) - r2]
    return out


def check_read(V, S, info, ext: str) -> tuple[list[str], dict]:
    """Problems with a successful :func:`meshing.io.read_mesh` result and its independent
    topology: types and shapes, finite coordinates, indices in range, the unreferenced count,
    and the complex (gudhi) against :func:`independent_topology`."""
    from dec import SimplicialComplex

    bad = []
    if not (isinstance(V, np.ndarray) and V.dtype == np.float64 and V.ndim == 2
            and V.shape[1] == 3):
        return [f"V is not float64 (n, 3): {getattr(V, 'dtype', type(V))} "
                f"{getattr(V, 'shape', '')}"], {}
    if not (isinstance(S, np.ndarray) and S.dtype == np.int64 and S.ndim == 2
            and S.shape[1] == 3 and len(S)):
        return [f"S is not non-empty int64 (m, 3): {getattr(S, 'dtype', type(S))} "
                f"{getattr(S, 'shape', '')}"], {}
    if not np.isfinite(V).all():
        bad.append("non-finite coordinates returned")
    if S.min() < 0 or S.max() >= len(V):
        return bad + [f"indices outside [0, {len(V)})"], {}
    if not (V.flags.writeable and S.flags.writeable):
        bad.append("read-only arrays returned")
    if info.get("format") != ext:
        bad.append(f"info format {info.get('format')!r} != {ext!r}")
    unref = len(V) - len(np.unique(S))
    if info.get("unreferenced_vertices") != unref:
        bad.append(f"unreferenced_vertices {info.get('unreferenced_vertices')} != {unref}")
    ind = independent_topology(S)
    try:
        sc = SimplicialComplex(S, points=V)
    except ValueError as exc:
        if ind["valid"]:
            bad.append(f"the complex refused valid faces: {exc}")
        return bad, ind
    if not ind["valid"]:
        bad.append("the complex accepted degenerate or duplicate faces")
        return bad, ind
    counts = sc.counts
    if (counts[0], counts[1], counts[2]) != (ind["vertices"], ind["edges"], ind["faces"]):
        bad.append(f"counts {counts} != independent {ind['vertices'], ind['edges']}, "
                   f"{ind['faces']}")
    if sc.euler_characteristic() != ind["euler"]:
        bad.append(f"Euler characteristic {sc.euler_characteristic()} != V - E + F = "
                   f"{ind['euler']}")
    if ind["betti"] is not None:
        b = sc.betti_numbers()
        if list(b) != ind["betti"]:
            bad.append(f"gudhi Betti numbers {b} != GF(2) ranks {ind['betti']}")
        if ind["betti"][0] - ind["betti"][1] + ind["betti"][2] != ind["euler"]:
            bad.append(f"b0 - b1 + b2 of {ind['betti']} != Euler {ind['euler']}")
    return bad, ind


def strict_json(text: str):
    """The one JSON object of ``text`` (one line), NaN/Infinity refused; raises ValueError."""
    def refuse(name):
        raise ValueError(f"non-strict JSON constant {name}")

    if not text.endswith("\n") or text.count("\n") != 1:
        raise ValueError(f"expected exactly one line of JSON, got {text.count(chr(10))} lines")
    obj = json.loads(text, parse_constant=refuse)
    if not isinstance(obj, dict):
        raise ValueError(f"expected a JSON object, got {type(obj).__name__}")
    return obj


# ------------------------------------------------------------------------------- cases


@dataclass
class Case:
    """One fuzz case: ``kind`` "read" or "cli", the format, the file's bytes and, for the
    CLI, the argument list (``IN``/``OUT`` placeholders for the paths)."""

    kind: str
    fmt: str
    data: bytes
    label: str
    argv: tuple = ()
    out_exists: bool = False
    expect: Seed | None = None          # an unmutated seed: its topology must come back
    func: Callable[[], dict] | None = None  # kind "call": run this in the child (self-tests)
    timeout: float | None = None


@dataclass
class Outcome:
    case: Case
    outcome: str
    detail: str = ""
    seconds: float = 0.0
    result: dict = field(default_factory=dict)


CLI_COMMANDS = (  # (weight, argv); IN and OUT stand for the mesh and the output path
    (4, ("topology", "IN", "--json")), (1, ("topology", "IN")),
    (2, ("decompose", "IN", "--json")), (1, ("decompose", "IN")),
    (2, ("repair", "IN", "OUT", "--json")), (1, ("repair", "IN", "OUT")),
)


def make_cases(n_per_format: int, n_cli: int, seed: int = 0,
               formats=READER_FORMATS, n_equivalent: int | None = None) -> list[Case]:
    """``n_per_format`` mutated files per reader format (plus the unmutated seeds and
    ``n_equivalent`` rewrites of them that :func:`equivalent` keeps the same mesh, default
    5 %), and ``n_cli`` mutated files of random formats through random sub-commands."""
    rng = np.random.default_rng(seed)
    cases = []
    n_eq = n_per_format // 20 if n_equivalent is None else n_equivalent
    for fmt in formats:
        seeds = seed_files(fmt)
        cases += [Case("read", fmt, data, f"{fmt}/{s.name}/seed", expect=s)
                  for s, data in seeds if n_per_format]
        for i in range(n_eq):
            s, data = seeds[i % len(seeds)]
            same, names = equivalent(data, fmt, rng)
            cases.append(Case("read", fmt, same, f"{fmt}/{s.name}/equivalent {i}:"
                              f"{'+'.join(names)}", expect=s))
        for i in range(n_per_format):
            s, data = seeds[i % len(seeds)]
            mutated, names = mutate(data, fmt, rng)
            cases.append(Case("read", fmt, mutated, f"{fmt}/{s.name}/{i}:{'+'.join(names)}"))
    w = np.array([c[0] for c in CLI_COMMANDS], dtype=float)
    for i in range(n_cli):
        fmt = formats[i % len(formats)]
        s, data = seed_files(fmt)[int(rng.integers(3))]
        argv = CLI_COMMANDS[int(rng.choice(len(CLI_COMMANDS), p=w / w.sum()))][1]
        if rng.random() < 0.9:
            data, names = mutate(data, fmt, rng)
        else:
            names = ["none"]
        cases.append(Case("cli", fmt, data, f"cli {argv[0]}/{fmt}/{s.name}/{i}:"
                          f"{'+'.join(names)}", argv=argv,
                          out_exists=argv[0] == "repair" and rng.random() < 0.15))
    return cases


def prepare() -> None:
    """Import everything the children use, once, in the parent (forks share it)."""
    import gudhi  # noqa: F401
    import meshio  # noqa: F401
    import scipy.sparse.linalg  # noqa: F401

    import dec
    import dec.boundary  # noqa: F401
    import hodge
    import hodge.cli  # noqa: F401
    import meshing.io
    import meshing.repair  # noqa: F401


# ------------------------------------------------------------------------------- children


def _read_child(case: Case, path: Path) -> dict:
    from meshing.io import MeshReadError, read_mesh

    try:
        V, S, info = read_mesh(path)
    except MeshReadError as exc:
        msg = str(exc)
        return {"status": "error", "message": msg, "lines": len(msg.splitlines())}
    bad, ind = check_read(V, S, info, path.suffix)
    res = {"status": "ok", "problems": bad, "topology": ind}
    if case.expect is not None and not bad:
        used = np.unique(S)
        res["bbox"] = [V[used].min(axis=0).tolist(), V[used].max(axis=0).tolist()]
    return res


def _cli_child(case: Case, path: Path, out: Path) -> dict:
    from hodge.cli import main
    from meshing.io import MeshReadError, read_mesh

    argv = [os.fspath(path) if a == "IN" else os.fspath(out) if a == "OUT" else a
            for a in case.argv]
    try:
        rc = main(argv)
    except SystemExit as exc:           # argparse on our fixed argv: should not happen
        return {"status": "exception", "traceback": f"SystemExit({exc.code})"}
    sys.stdout.flush()
    sys.stderr.flush()
    res = {"status": "done", "rc": rc}
    if rc in (0, 1):                    # the facts the parent checks the report against
        for key, p in (("input", path), ("output", out)):
            if key == "output" and (case.argv[0] != "repair" or not p.exists()):
                continue
            try:
                V, S, info = read_mesh(p)
            except MeshReadError as exc:
                res[key] = {"error": str(exc)}
                continue
            bad, ind = check_read(V, S, info, p.suffix)
            res[key] = {"problems": bad, "topology": ind, "faces_read": len(S),
                        "unreferenced": info["unreferenced_vertices"]}
    return res


def _address_space() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def _show_warning(message, category, filename, lineno, file=None, line=None):
    sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def _child_main(case: Case, work: Path, timeout: float) -> None:
    """In the forked child: isolate, run, record, ``os._exit`` (never returns)."""
    try:
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.setitimer(signal.ITIMER_REAL, timeout)
        limit = _address_space() + MEMORY_HEADROOM
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        for fd, name in ((1, "stdout"), (2, "stderr")):
            f = os.open(work / name, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            os.dup2(f, fd)
            os.close(f)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.close(null)
        sys.stdin = open(0, closefd=False)
        sys.stdout = open(1, "w", closefd=False)
        sys.stderr = open(2, "w", closefd=False)
        with contextlib.suppress(Exception):
            import faulthandler

            faulthandler.enable(file=sys.stderr)
        # what a user of the command sees: every warning printed (pytest's "error" filter and
        # any "ignore" of the parent are dropped)
        warnings.resetwarnings()
        warnings.simplefilter("default")
        warnings.showwarning = _show_warning     # pytest's recording hook would swallow them
        os.environ.pop("HODGE_PROGRESS", None)
        path = work / f"mesh{EXTENSION[case.fmt]}"
        path.write_bytes(case.data)
        out = work / f"out{EXTENSION[case.fmt]}"
        if case.out_exists:
            out.write_bytes(b"sentinel: must survive\n")
        try:
            res = case.func() if case.kind == "call" else _read_child(case, path) \
                if case.kind == "read" else _cli_child(case, path, out)
        except BaseException:
            res = {"status": "exception", "traceback": traceback.format_exc()[-4000:]}
        sys.stdout.flush()
        sys.stderr.flush()
        text = json.dumps(res, default=str)
        fd = os.open(work / "result.json", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        os.write(fd, text.encode())
        os.close(fd)
    finally:
        os._exit(0)


# ------------------------------------------------------------------------------- parent


def _judge_read(case: Case, res: dict, stdout: bytes, stderr: bytes) -> tuple[str, str]:
    if stdout or stderr:
        return "stray", f"reader printed {(stdout + stderr)[:300]!r}"
    st = res.get("status")
    if st == "error":
        if res["lines"] != 1:
            return "wrong", f"MeshReadError of {res['lines']} lines: {res['message'][:300]!r}"
        if case.expect is not None:
            return "wrong", f"an unmutated seed was refused: {res['message']}"
        return "error", res["message"][:300]
    if st != "ok":
        return "crash", res.get("traceback", repr(res))[-1500:]
    if res["problems"]:
        return "wrong", "; ".join(res["problems"])
    if case.expect is not None:
        s, ind = case.expect, res["topology"]
        want = (len(s.V), len(s.triangles), list(s.betti))
        got = (ind["vertices"], ind["faces"], ind["betti"])
        if got != want:
            return "wrong", f"seed {s.name}: (V, F, betti) {got} != {want}"
        lo, hi = np.array(res["bbox"])
        if not (np.allclose(lo, s.V.min(axis=0), atol=1e-6)
                and np.allclose(hi, s.V.max(axis=0), atol=1e-6)):
            return "wrong", f"seed {s.name}: bounding box {lo}, {hi}"
    return "ok", ""


def _compare(report: dict, facts: dict, keys) -> list[str]:
    """Report entries (CLI JSON) against the independent facts of the same mesh."""
    ind = facts.get("topology") or {}
    bad = list(facts.get("problems", []))
    for rk, fk in keys:
        if ind.get(fk) is not None and rk in report and report[rk] != ind[fk]:
            bad.append(f"{rk} = {report[rk]} but the independent count is {ind[fk]}")
    return bad


def _judge_cli(case: Case, res: dict, stdout: bytes, stderr: bytes,
               before: bytes, after: bytes | None) -> tuple[str, str]:
    cmd = case.argv[0]
    json_mode = "--json" in case.argv
    if res.get("status") != "done":
        return "crash", res.get("traceback", repr(res))[-1500:]
    rc = res["rc"]
    if after != before:
        return "wrong", "the input file was changed"
    try:
        out, err = stdout.decode(), stderr.decode()
    except UnicodeDecodeError:
        return "stray", f"undecodable output {stdout[:200]!r} {stderr[:200]!r}"
    if case.out_exists and res.get("sentinel") is False:
        return "wrong", "an existing output file was replaced without --force"
    if rc == 2:
        if out:
            return "stray", f"exit 2 with stdout {out[:300]!r}"
        if err.count("\n") != 1 or not err.endswith("\n") or \
                not err.startswith(f"hodge {cmd}: error: "):
            return "stray", f"exit 2 stderr is not one 'hodge {cmd}: error:' line: {err[:500]!r}"
        return "error", err.strip()[:300]
    if rc == 1 and not out and err.startswith(f"hodge {cmd}: internal error"):
        if err.count("\n") != 1:
            return "stray", f"internal error of several lines: {err[:500]!r}"
        return "internal", err.strip()[:300]
    if rc not in (0, 1):
        return "wrong", f"exit status {rc!r}"
    if err:
        return "stray", f"exit {rc} with stderr {err[:500]!r}"
    if rc == 1 and cmd != "decompose":
        return "wrong", f"exit 1 from {cmd} without an internal error line: {out[:300]!r}"
    report = None
    if json_mode:
        try:
            report = strict_json(out)
        except ValueError as exc:
            return "stray", f"--json stdout is not one strict JSON object ({exc}): {out[:300]!r}"
    elif not out:
        return "stray", f"exit {rc} with nothing on stdout"
    facts = res.get("input", {})
    if "error" in facts:
        return "wrong", f"exit {rc}, but the input does not read: {facts['error']}"
    ind = facts.get("topology", {})
    if not ind.get("valid", True) and cmd != "repair":      # repair removes those
        return "wrong", f"exit {rc} on degenerate or duplicate faces"
    bad = []
    if report is not None and cmd == "topology":
        bad = _compare(report, facts, [("vertices", "vertices"), ("edges", "edges"),
                                       ("faces", "faces"), ("betti", "betti"),
                                       ("euler_characteristic", "euler")])
        if report.get("unreferenced_vertices") != facts.get("unreferenced"):
            bad.append(f"unreferenced_vertices {report.get('unreferenced_vertices')} != "
                       f"{facts.get('unreferenced')}")
    elif report is not None and cmd == "decompose":
        bad = _compare(report, facts, [("vertices", "vertices"), ("edges", "edges"),
                                       ("faces", "faces"), ("betti", "betti")])
        if (rc == 1) == (report.get("status") == "PASS"):
            bad.append(f"exit {rc} with certificate status {report.get('status')!r}")
    elif cmd == "repair":
        outf = res.get("output")
        if outf is None:
            return "wrong", "exit 0 but no output file was written"
        if "error" in outf:
            return "wrong", f"repair wrote a file that does not read: {outf['error']}"
        if not outf.get("topology", {}).get("valid", False):
            return "wrong", "repair wrote degenerate or duplicate faces"
        if report is not None:
            bad = _compare(report, outf, [("betti_after", "betti")])
            if report.get("faces_out") != outf.get("faces_read"):
                bad.append(f"faces_out {report.get('faces_out')} != {outf.get('faces_read')} "
                           "faces read back")
            if report.get("faces_in") != facts.get("faces_read"):
                bad.append(f"faces_in {report.get('faces_in')} != {facts.get('faces_read')}")
    if bad:
        return "wrong", "; ".join(bad)
    return ("ok" if rc == 0 else "error"), ("" if rc == 0 else "FAIL certificate")


def _finish(case: Case, work: Path, status: int | None, seconds: float,
            timed_out: bool) -> Outcome:
    def read(name):
        p = work / name
        return p.read_bytes() if p.exists() else b""

    stdout, stderr = read("stdout"), read("stderr")
    if timed_out or (status is not None and os.WIFSIGNALED(status)
                     and os.WTERMSIG(status) == signal.SIGALRM):
        return Outcome(case, "hang", f"no answer within the timeout ({seconds:.1f} s)",
                       seconds)
    if status is None or os.WIFSIGNALED(status):
        sig = signal.Signals(os.WTERMSIG(status)).name if status is not None else "?"
        return Outcome(case, "crash", f"killed by {sig}; stderr {stderr[-800:]!r}", seconds)
    try:
        res = json.loads(read("result.json") or b"null")
    except ValueError:
        res = None
    if not isinstance(res, dict):
        return Outcome(case, "crash", f"exit status {os.WEXITSTATUS(status)} without a result; "
                                      f"stderr {stderr[-800:]!r}", seconds)
    if case.kind in ("read", "call"):
        outcome, detail = _judge_read(case, res, stdout, stderr)
    else:
        out = work / f"out{EXTENSION[case.fmt]}"
        if case.out_exists:
            res["sentinel"] = out.exists() and (
                out.read_bytes() == b"sentinel: must survive\n" or "--force" in case.argv)
        outcome, detail = _judge_cli(case, res, stdout, stderr, case.data,
                                     read(f"mesh{EXTENSION[case.fmt]}"))
        if case.out_exists and outcome == "ok":
            outcome, detail = "wrong", "exit 0 although OUT existed and --force was not given"
    return Outcome(case, outcome, detail, seconds, res)


def run_cases(cases: list[Case], *, jobs: int = 1, progress=None,
              keep_failures: Path | None = None) -> list[Outcome]:
    """Run every case in its own forked child, ``jobs`` at a time; outcomes in case order.

    ``progress(done, total)`` is called after each case; failing inputs are copied to
    ``keep_failures`` (with a ``.txt`` of the label and detail) when given."""
    prepare()
    sys.stdout.flush()
    sys.stderr.flush()
    # the objects of the parent are never collected in a child: a collection would touch
    # (and so copy) every page the fork shares
    gc.collect()
    gc.freeze()
    results: list[Outcome | None] = [None] * len(cases)
    shm = "/dev/shm" if os.access("/dev/shm", os.W_OK) else None   # no disk for scratch
    with tempfile.TemporaryDirectory(prefix="hodge-fuzz-", dir=shm) as tmp:
        free = [Path(tmp) / f"slot{k}" for k in range(jobs)]
        for w in free:
            w.mkdir()
        running: dict[int, tuple] = {}          # pidfd -> (pid, index, work, t0)
        poller = select.poll()
        nxt = done = 0
        while done < len(cases):
            while nxt < len(cases) and len(running) < jobs:
                case = cases[nxt]
                work = free.pop()
                timeout = case.timeout or (CLI_TIMEOUT if case.kind == "cli" else
                                           READER_TIMEOUT)
                pid = os.fork()
                if pid == 0:
                    _child_main(case, work, timeout)
                pfd = os.pidfd_open(pid)
                poller.register(pfd, select.POLLIN)
                running[pfd] = (pid, nxt, work, time.perf_counter(), timeout)
                nxt += 1
            events = poller.poll(200)
            now = time.perf_counter()
            finished = [(pfd, False) for pfd, _ in events]
            finished += [(pfd, True) for pfd, r in running.items()
                         if now - r[3] > r[4] + 5.0 and pfd not in dict(events)]
            for pfd, late in finished:
                pid, i, work, t0, _ = running.pop(pfd)
                poller.unregister(pfd)
                if late:
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(pid, signal.SIGKILL)
                _, status = os.waitpid(pid, 0)
                os.close(pfd)
                o = _finish(cases[i], work, None if late else status,
                            time.perf_counter() - t0, late)
                results[i] = o
                if keep_failures is not None and o.outcome in FAILURES:
                    _keep(keep_failures, i, o)
                for p in work.iterdir():
                    p.unlink()
                free.append(work)
                done += 1
                if progress is not None:
                    progress(done, len(cases))
    gc.unfreeze()
    return results  # type: ignore[return-value]


def _keep(folder: Path, i: int, o: Outcome) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha1(o.case.data).hexdigest()[:10]
    stem = folder / f"{o.outcome}-{o.case.fmt}-{i}-{digest}"
    stem.with_suffix(EXTENSION[o.case.fmt]).write_bytes(o.case.data)
    stem.with_suffix(".txt").write_text(f"{o.case.label}\nargv {' '.join(o.case.argv)}\n"
                                        f"{o.outcome}: {o.detail}\n")


def tally(outcomes: list[Outcome]) -> dict[str, dict[str, int]]:
    """Counts of each outcome per group (reader format, or ``cli <command>``), and totals."""
    table: dict[str, dict[str, int]] = {}
    for o in outcomes:
        group = o.case.fmt if o.case.kind == "read" else f"cli {o.case.argv[0]}"
        for g in (group, "all reads" if o.case.kind == "read" else "all cli"):
            row = table.setdefault(g, dict.fromkeys(("cases",) + OUTCOMES, 0))
            row["cases"] += 1
            row[o.outcome] += 1
    return table


def format_table(table: dict[str, dict[str, int]]) -> str:
    cols = ("cases",) + OUTCOMES
    lines = ["group".ljust(16) + "".join(c.rjust(9) for c in cols)]
    for g, row in table.items():
        lines.append(g.ljust(16) + "".join(str(row[c]).rjust(9) for c in cols))
    return "\n".join(lines)

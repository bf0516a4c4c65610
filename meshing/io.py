"""Mesh files in and out (libigl, meshio) and conversions from/to open3d.

Formats: triangle meshes ``.obj .off .ply .stl`` (read by strict Python parsers for OBJ, OFF
and ASCII STL, by numpy for binary STL and by meshio for PLY, whose body is then checked
against its header; never by libigl's C++ readers, which abort the process on malformed files;
polygons are split into fans, a face of fewer than 3 vertices or a non-integer index is an
error, and so is a file holding more or less than its header declares; written by libigl; STL
facets come unmerged and are welded by exact coordinate equality), tet or triangle meshes
``.vtu .vtk .msh .mesh`` (meshio; ``.msh`` is written as Gmsh 4.1 binary). Every reader returns
fresh ``(V, S)`` arrays: ``V`` float64 (n, 3), ``S`` int64 (m, 3) triangles or (m, 4) tets
(when a file holds both, the tets). Precision of a write/read round trip: ``.ply`` is written
as binary PLY with float64 coordinates (exact; libigl's ASCII PLY would keep only about 6
digits), ``.stl`` as binary STL (float32 by the format), ``.obj``/``.off`` as text with 15
significant digits (about 5e-15 relative); the meshio formats are exact. Unreferenced vertices
are kept in ``V`` (the complex built from ``S`` ignores them); :func:`read_mesh` reports their
number in its ``info`` dict.

Per-cell data (:func:`write_mesh` ``cell_data``): ``.vtu``, ``.vtk`` and ``.msh`` keep any
number of named ``(m,)`` or ``(m, c)`` arrays exactly; ``.mesh`` (Medit) keeps one integer
label per cell, read back under the name ``"medit:ref"``; the triangle formats keep none.

open3d (imported only inside the functions that need it, it is slow to import):
:func:`to_open3d_triangle_mesh`, :func:`from_open3d_triangle_mesh`,
:func:`to_open3d_tetra_mesh`, :func:`from_open3d_tetra_mesh` (open3d's int32 indices come
back as int64) and :func:`open3d_level_set` (open3d's marching tetrahedra, used as a
cross-check of :func:`meshing.marching.marching_tets`).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
from pathlib import Path

import numpy as np

from dec._validate import as_field, as_index_array, as_points
from dec.files import atomic_output

__all__ = [
    "MeshReadError",
    "from_open3d_tetra_mesh",
    "from_open3d_triangle_mesh",
    "open3d_level_set",
    "read_mesh",
    "to_open3d_tetra_mesh",
    "to_open3d_triangle_mesh",
    "write_mesh",
]

TRIANGLE_FORMATS = (".obj", ".off", ".ply", ".stl")
MESHIO_FORMATS = (".vtu", ".vtk", ".msh", ".mesh")
# meshio format names tried in order for each extension (".msh" is ambiguous: Gmsh or ANSYS)
_MESHIO_READ = {".vtu": ("vtu",), ".vtk": ("vtk",), ".msh": ("gmsh", "ansys"),
                ".mesh": ("medit",), ".ply": ("ply",), ".stl": ("stl",)}
_MESHIO_WRITE = {".vtu": "vtu", ".vtk": "vtk", ".msh": "gmsh", ".mesh": "medit"}
_INT32_MAX = np.iinfo(np.int32).max
#: Largest coordinate magnitude read: products of four coordinate differences (squared areas,
#: squared lengths times each other) stay below float64's 1.8e308 up to (2e75)^4 = 1.6e301;
#: a file with 1e200 in it is refused here rather than overflowing (with printed warnings and
#: inf results) in the geometry later.
MAX_COORDINATE = 1e75


class MeshReadError(ValueError):
    """A file could not be read as a mesh (missing, unknown format, empty, malformed)."""


def _weld(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices with identical coordinates (STL stores three per facet): rows sorted
    lexicographically (``np.lexsort``, the order of ``np.unique(V, axis=0)`` at a fifth of
    its cost), a new vertex wherever a row differs from the one before."""
    if not len(V):
        return V, F
    order = np.lexsort(V.T[::-1])
    Vs = V[order]
    new = np.ones(len(V), dtype=bool)
    new[1:] = (Vs[1:] != Vs[:-1]).any(axis=1)
    inv = np.empty(len(V), dtype=np.int64)
    inv[order] = np.cumsum(new) - 1
    return Vs[new], inv[F]


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else ""


def _meshio_read(path: Path, ext: str):
    """meshio.read, trying each format of the extension; never exits, never prints.

    meshio prints a failed reader's message and calls ``sys.exit(1)`` when no reader
    succeeds; both are captured here and turned into a :class:`MeshReadError`.
    """
    import meshio

    errors = []
    for fmt in _MESHIO_READ[ext]:
        out, err = io.StringIO(), io.StringIO()
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                return meshio.read(os.fspath(path), file_format=fmt)
        except SystemExit:
            msg = (out.getvalue().strip() or err.getvalue().strip()).splitlines()
            errors.append(f"{fmt}: {msg[0] if msg else 'unreadable'}")
        except Exception as exc:  # a reader's own parse error
            errors.append(f"{fmt}: {type(exc).__name__}: {_first_line(exc)}")
    raise MeshReadError(f"{path}: could not read as a mesh ({'; '.join(errors)})")


def _fan(rows: np.ndarray) -> np.ndarray:
    """Triangles ``(0, i, i + 1)`` of each polygon row (a fan, as libigl triangulates)."""
    k = rows.shape[1]
    return np.concatenate([rows[:, [0, i, i + 1]] for i in range(1, k - 1)]) if k > 3 \
        else rows


def _triangulate(path: Path, blocks) -> np.ndarray:
    """Triangles of cell blocks ``(type, (m, k) array)``: triangles kept, quads and polygons
    split into fans, point and line cells ignored; a face of fewer than 3 vertices is an
    error, not dropped."""
    tris = []
    for kind, data in blocks:
        data = np.asarray(data, dtype=np.int64)
        if kind in ("vertex", "line") or data.size == 0:
            continue
        if data.ndim != 2 or data.shape[1] < 3:
            raise MeshReadError(f"{path}: could not read as a mesh (a face with "
                                f"{data.shape[-1] if data.ndim == 2 else 0} vertices)")
        if kind not in ("triangle", "quad") and not kind.startswith("polygon"):
            raise MeshReadError(f"{path}: could not read as a mesh (cells of type {kind!r})")
        tris.append(_fan(data))
    return np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)


def _ints(token: str, path: Path, lineno: int) -> int:
    try:
        return int(token)
    except ValueError:
        raise MeshReadError(f"{path}: could not read as a mesh (line {lineno}: {token!r} is "
                            "not an integer index)") from None


def _floats(tokens, path: Path, lineno: int) -> list[float]:
    try:
        return [float(t) for t in tokens]
    except ValueError:
        raise MeshReadError(f"{path}: could not read as a mesh (line {lineno}: "
                            f"{' '.join(tokens)!r} is not a coordinate)") from None


def _polygons(path: Path, faces: list[list[int]]) -> np.ndarray:
    """Triangles of polygons given as index lists (grouped by size, fans)."""
    by_size: dict[int, list[list[int]]] = {}
    for f in faces:
        by_size.setdefault(len(f), []).append(f)
    return _triangulate(path, [("polygon", np.array(rows)) for _, rows in
                               sorted(by_size.items())])


def _uniform_block(lines: list[str], dtype, width: int | None = None):
    """The whitespace-separated tokens of ``lines`` as one ``(len(lines), k)`` array when
    every line has the same number ``k`` of tokens that parse as ``dtype`` (numpy does the
    parsing), else None (the caller parses line by line and reports the bad line)."""
    if not lines:
        return None
    counts = np.fromiter(map(len, map(str.split, lines)), dtype=np.int64, count=len(lines))
    k = int(counts[0])
    if (counts != k).any() or (width is not None and k != width):
        return None
    try:
        arr = np.array(" ".join(lines).split(), dtype=dtype)
    except ValueError:
        return None
    return arr.reshape(len(lines), k)


def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """A Wavefront OBJ: ``v x y z [w]`` and ``f a[/t[/n]] b c ...`` (1-based, negative =
    relative; 0 is an error); other statements (``vt``, ``vn``, ``g``, ``l``, ...) are
    skipped. Plain files (comment-free ``v x y z`` and ``f a b c`` lines of one arity) are
    parsed by numpy."""
    with open(path, encoding="utf-8", errors="replace") as fh:
        text = fh.read()
    if "#" not in text and "/" not in text:
        lines = text.splitlines()
        vl = [ln[2:] for ln in lines if ln.startswith("v ")]
        fl = [ln[2:] for ln in lines if ln.startswith("f ")]
        V = _uniform_block(vl, np.float64, 3)
        Fi = _uniform_block(fl, np.int64)
        if V is not None and Fi is not None and Fi.shape[1] >= 3 and (Fi > 0).all() \
                and all(ln[:2] in ("v ", "f ") or not ln.strip() for ln in lines):
            return V, _triangulate(path, [("polygon", Fi - 1)])
    verts, faces = [], []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            w = line.split("#", 1)[0].split()
            if not w:
                continue
            if w[0] == "v":
                if len(w) < 4:
                    raise MeshReadError(f"{path}: could not read as a mesh (line {lineno}: "
                                        "a vertex needs x, y and z)")
                verts.append(_floats(w[1:4], path, lineno))
            elif w[0] == "f":
                idx = [_ints(t.split("/", 1)[0], path, lineno) for t in w[1:]]
                if len(idx) < 3:
                    raise MeshReadError(f"{path}: could not read as a mesh (line {lineno}: "
                                        f"a face with {len(idx)} vertices)")
                if 0 in idx:              # 1-based: 0 would become the next vertex read
                    raise MeshReadError(f"{path}: could not read as a mesh (line {lineno}: "
                                        "vertex index 0; OBJ indices start at 1)")
                n = len(verts)
                idx = [i - 1 if i > 0 else n + i for i in idx]
                if min(idx) < 0:
                    raise MeshReadError(f"{path}: could not read as a mesh (line {lineno}: "
                                        "a vertex index out of range)")
                faces.append(idx)
    V = np.array(verts, dtype=np.float64).reshape(-1, 3)
    return V, _polygons(path, faces)


def _read_off(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """An OFF file: ``OFF`` (or counts on the same line), ``nv nf ne``, vertices, faces
    ``k i_1 .. i_k`` (extra colour values ignored); comments and blank lines anywhere; exactly
    ``nv + nf`` data lines (a line beyond the counts means a wrong count, not a line to drop)."""
    with open(path, encoding="utf-8", errors="replace") as fh:
        text = fh.read()
    if "#" not in text:
        raw = [ln for ln in text.splitlines() if ln.strip()]
        w0 = raw[0].split() if raw else []
        if w0 and w0[0].endswith("OFF") and len(w0) == 1 and len(raw) > 1:
            head = raw[1].split()
            if len(head) >= 2 and head[0].isdigit() and head[1].isdigit():
                nv, nf = int(head[0]), int(head[1])
                vblock = _uniform_block(raw[2:2 + nv], np.float64, 3)
                fblock = _uniform_block(raw[2 + nv:2 + nv + nf], np.int64)
                if len(raw) == 2 + nv + nf and vblock is not None and fblock is not None \
                        and fblock.shape[1] >= 4 and (fblock[:, 0] == fblock.shape[1] - 1).all():
                    return vblock, _triangulate(path, [("polygon", fblock[:, 1:])])
    lines = [(i, ln.split("#", 1)[0].split()) for i, ln in enumerate(text.splitlines(), 1)]
    lines = [(i, w) for i, w in lines if w]
    if not lines or not lines[0][1][0].endswith("OFF"):
        raise MeshReadError(f"{path}: could not read as a mesh (no OFF header)")
    head = lines[0][1][1:]
    rest = lines[1:]
    if not head:
        if not rest:
            raise MeshReadError(f"{path}: could not read as a mesh (no counts)")
        (lineno, head), rest = rest[0], rest[1:]
    else:
        lineno = lines[0][0]
    if len(head) < 2:
        raise MeshReadError(f"{path}: could not read as a mesh (line {lineno}: counts)")
    nv, nf = _ints(head[0], path, lineno), _ints(head[1], path, lineno)
    if nv < 0 or nf < 0 or len(rest) != nv + nf:      # extra lines: a wrong count, refused
        raise MeshReadError(f"{path}: could not read as a mesh (the header declares {nv} "
                            f"vertices and {nf} faces, the file has {len(rest)} data lines)")
    verts = []
    for i, w in rest[:nv]:
        if len(w) < 3:
            raise MeshReadError(f"{path}: could not read as a mesh (line {i}: a vertex "
                                "needs x, y and z)")
        verts.append(_floats(w[:3], path, i))
    faces = []
    for i, w in rest[nv:nv + nf]:
        k = _ints(w[0], path, i)
        if k < 3 or len(w) < k + 1:
            raise MeshReadError(f"{path}: could not read as a mesh (line {i}: a face of "
                                f"{k} vertices with {len(w) - 1} indices)")
        faces.append([_ints(t, path, i) for t in w[1:k + 1]])
    return np.array(verts, dtype=np.float64).reshape(-1, 3), _polygons(path, faces)


# one facet of an ASCII STL, token by token (None: a number)
_STL_FACET = ("facet", "normal", None, None, None, "outer", "loop",
              "vertex", None, None, None, "vertex", None, None, None, "vertex", None, None, None,
              "endloop", "endfacet")
_PLY_ELEMENT = re.compile(r"element (vertex|face) (\d+)")
_STL_SOLID = re.compile(r"^[ \t]*(end)?solid(?:[ \t][^\n]*)?$", re.MULTILINE)


def _stl_is_binary(path: Path) -> bool:
    """Binary STL: 80 header bytes, a uint32 facet count ``n`` and ``50 n`` bytes of facets,
    recognised by the size (an ASCII file may start with "solid" in either case)."""
    size = path.stat().st_size
    if size < 84:
        return False
    with open(path, "rb") as fh:
        head = fh.read(84)
    return 84 + 50 * int.from_bytes(head[80:84], "little") == size


def _read_stl_binary(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """A binary STL of consistent size (:func:`_stl_is_binary`): 50-byte records of a normal,
    three float32 points and a uint16 attribute after the 84-byte header; facets unwelded."""
    rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    data = np.fromfile(path, dtype=rec, offset=84)
    V = data["v"].reshape(-1, 3).astype(np.float64)
    return V, np.arange(len(V), dtype=np.int64).reshape(-1, 3)


def _read_stl_ascii(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """An ASCII STL: ``solid [name]``, facets ``facet normal nx ny nz``, ``outer loop``,
    three ``vertex x y z``, ``endloop``, ``endfacet``, then ``endsolid [name]`` (several solids
    may follow each other). Keywords are matched case-insensitively token by token (line
    breaks are free); anything else is an error, a missing ``endsolid`` included (a file
    truncated after a facet). meshio's reader took the last three numbers of every line, so
    a swapped, missing or extra line, or a vertex of four numbers, gave another mesh
    silently. Facets come unwelded: three vertices each, ``F = [[0, 1, 2], [3, 4, 5], ..]``."""
    with open(path, encoding="utf-8", errors="replace") as fh:
        text = fh.read().lower()
    marks = list(_STL_SOLID.finditer(text))
    kinds = ["end" if m.group(1) else "solid" for m in marks]
    if not marks or kinds != ["solid", "end"] * (len(marks) // 2) or len(marks) % 2 \
            or text[:marks[0].start()].strip() or text[marks[-1].end():].strip() \
            or any(text[a.end():b.start()].strip()
                   for a, b in zip(marks[1::2], marks[2::2], strict=False)):
        raise MeshReadError(f"{path}: could not read as a mesh (an ASCII STL is 'solid', "
                            "facets, 'endsolid', with nothing outside)")
    words = [i for i, w in enumerate(_STL_FACET) if w is not None]
    nums = [i for i, w in enumerate(_STL_FACET) if w is None]
    coords = []
    for k, (a, b) in enumerate(zip(marks[0::2], marks[1::2], strict=True)):
        tokens = text[a.end():b.start()].split()
        if len(tokens) % len(_STL_FACET):
            raise MeshReadError(f"{path}: could not read as a mesh (solid {k}: "
                                f"{len(tokens)} tokens are not whole facets of "
                                f"{len(_STL_FACET)} tokens 'facet normal nx ny nz outer loop "
                                "vertex x y z (x3) endloop endfacet')")
        n, m = len(_STL_FACET), len(tokens) // len(_STL_FACET)
        # column i of the facets is the list slice tokens[i::n] (compared and parsed in C)
        for i in words:
            col = tokens[i::n]
            if col.count(_STL_FACET[i]) != m:
                f = next(j for j, t in enumerate(col) if t != _STL_FACET[i])
                raise MeshReadError(f"{path}: could not read as a mesh (solid {k}, facet {f}: "
                                    f"{' '.join(tokens[f * n:(f + 1) * n])[:160]!r} is not "
                                    "'facet normal nx ny nz outer loop vertex x y z (x3) "
                                    "endloop endfacet')")
        try:
            xyz = np.stack([np.array(tokens[i::n], dtype=np.float64) for i in nums], axis=1)
        except ValueError as exc:
            raise MeshReadError(f"{path}: could not read as a mesh (solid {k}: a coordinate "
                                f"that is not a number: {_first_line(exc)})") from None
        coords.append(xyz[:, 3:].reshape(-1, 3))        # normals parsed, not kept
    V = np.concatenate(coords) if coords else np.zeros((0, 3))
    return V, np.arange(len(V), dtype=np.int64).reshape(-1, 3)


_PLY_SIZE = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2,
             "int16": 2, "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4,
             "float": 4, "float32": 4, "int64": 8, "uint64": 8, "double": 8, "float64": 8}


def _ply_layout(path: Path):
    """``(format, [(element, count, properties)], body offset)`` of a PLY header that meshio
    has accepted; a property is a type name, or ``(count type, item type)`` for a list."""
    elements: list = []
    fmt = None
    with open(path, "rb") as fh:
        fh.readline()
        for raw in fh:
            w = raw.decode().split()
            if not w or w[0] in ("comment", "obj_info"):
                continue
            if w == ["end_header"]:
                return fmt, elements, fh.tell()
            if w[0] == "format":
                fmt = w[1]
            elif w[0] == "element":
                elements.append((w[1], int(w[2]), []))
            elif w[0] == "property":
                elements[-1][2].append((w[2], w[3]) if w[1] == "list" else w[1])
    raise ValueError("no end_header")


def _ply_face_tokens(tokens: list[str], props) -> int:
    """Tokens that the face properties ``props`` consume from the start of ``tokens``."""
    j = 0
    for p in props:
        j += 1 + int(tokens[j]) if isinstance(p, tuple) else 1
    return j


def _check_ply_body(path: Path) -> None:
    """Refuse a PLY file whose body is not exactly what its header declares.

    meshio stops reading after the declared elements: extra face lines or trailing bytes were
    ignored, an ASCII face ``4 0 1 2`` (four declared, three given) came back as a triangle,
    a list count changed in a binary file shifted the faces after it, and a header listing
    the faces before the vertices had its blocks swapped. Here: ``vertex`` then ``face``
    elements only; ASCII: the vertex rows (blank and ``#`` lines skipped, as numpy reads
    them), then one line per face whose tokens the face properties consume exactly, then
    only blank lines; binary: the walk over the list counts ends exactly at the end of the
    file."""
    try:
        fmt, elements, offset = _ply_layout(path)
    except (ValueError, IndexError, UnicodeDecodeError):
        raise MeshReadError(f"{path}: could not read as a mesh (malformed PLY header)") from None
    names = [e[0] for e in elements]
    if names != ["vertex", "face"]:
        raise MeshReadError(f"{path}: could not read as a mesh (PLY elements {names}; "
                            "expected 'vertex' then 'face')")
    (_, nv, vprops), (_, nf, fprops) = elements
    with open(path, "rb") as fh:
        fh.seek(offset)
        body = fh.read()
    bad = f"{path}: could not read as a mesh (the PLY body does not match its header: "
    if fmt == "ascii":
        lines = body.decode(errors="replace").split("\n")
        i, need = 0, nv
        while need and i < len(lines):
            need -= bool(lines[i].split("#", 1)[0].strip())
            i += 1
        faces = lines[i:i + nf]
        try:
            used = [_ply_face_tokens(t, fprops) == len(t) for t in map(str.split, faces)]
        except (ValueError, IndexError):
            used = [False]
        if need or len(faces) < nf or not all(used):
            k = used.index(False) if False in used else len(faces)
            raise MeshReadError(bad + f"face {k} of {nf} is missing or has the wrong number "
                                "of values)")
        if any(ln.strip() for ln in lines[i + nf:]):
            raise MeshReadError(bad + f"data after the {nf} declared faces)")
        return
    order = "big" if fmt == "binary_big_endian" else "little"
    at = nv * sum(_PLY_SIZE[t] for t in vprops)
    sizes = [(_PLY_SIZE[p[0]], _PLY_SIZE[p[1]]) if isinstance(p, tuple) else (_PLY_SIZE[p], 0)
             for p in fprops]
    if len(sizes) == 1 and sizes[0][1] and nf and len(body) >= at + sizes[0][0]:
        cs, isz = sizes[0]                      # one list: all faces of the first's size?
        k0 = int.from_bytes(body[at:at + cs], order)
        stride = cs + k0 * isz
        if at + nf * stride == len(body):
            counts = np.ndarray((nf,), dtype=np.dtype(f"{'>' if order == 'big' else '<'}"
                                                      f"u{cs}"),
                                buffer=body, offset=at, strides=(stride,))
            if (counts == k0).all():
                return
    for _ in range(nf):
        for cs, isz in sizes:
            at += cs + (int.from_bytes(body[at:at + cs], order) * isz if isz else 0)
        if at > len(body):
            break
    if at != len(body):
        raise MeshReadError(bad + f"{len(body)} bytes after the header, the header and list "
                            f"counts describe {at})")


def _ply_header_end(path: Path) -> None:
    """Refuse a PLY file whose header has no ``end_header`` line.

    meshio reads the header with ``readline().decode().strip()`` and skips blank lines until
    the next significant one, which never comes at the end of the file: a truncated header
    made it loop forever. The lines are read here the same way, so meshio reaches the line
    found here (or raises earlier, e.g. on a line that is not UTF-8)."""
    with open(path, "rb") as fh:
        for raw in fh:
            try:
                line = raw.decode().strip()
            except UnicodeDecodeError:
                return                                  # meshio raises on this line too
            if line == "end_header":
                return
    raise MeshReadError(f"{path}: could not read as a mesh (the PLY header has no "
                        "'end_header' line)")


def _sniff_triangle_file(path: Path, ext: str) -> None:
    """Cheap checks before a file is parsed: not empty, and (OFF, PLY, STL) a header whose
    element counts fit in the file size, so that a two-line file declaring 1e9 vertices is
    refused before anything is allocated."""
    size = path.stat().st_size
    if size == 0:
        raise MeshReadError(f"{path}: empty mesh (the file is empty)")
    with open(path, "rb") as fh:
        head = fh.read(4096)
    if ext == ".off":
        tokens = b" ".join(line.split(b"#")[0] for line in head.splitlines()).split()
        if tokens and tokens[0].endswith(b"OFF") and len(tokens) >= 4:
            try:
                nv, nf = int(tokens[1]), int(tokens[2])
            except ValueError:
                return                                  # the parser reports the bad header
            if nv < 0 or nf < 0 or 6 * nv + 8 * nf > size:
                raise MeshReadError(f"{path}: could not read as a mesh (the header declares "
                                    f"{nv} vertices and {nf} faces, more than {size} bytes "
                                    "can hold)")
    elif ext == ".ply":
        if not head.startswith(b"ply"):
            raise MeshReadError(f"{path}: could not read as a mesh (no 'ply' magic number)")
        _ply_header_end(path)
        lines = head.split(b"end_header")[0].splitlines()
        ascii_ = any(line.split()[:2] == [b"format", b"ascii"] for line in lines if line.split())
        need = 0
        for line in lines:
            # the counts as meshio reads them: a prefix match on the stripped line, so that
            # "element face 1000000000000t ..." counts 1e12 faces (meshio looped over them)
            m = _PLY_ELEMENT.match(line.decode(errors="replace").strip())
            if m:
                need += int(m.group(2)) * ((6 if ascii_ else 3) if m.group(1) == "vertex"
                                           else (8 if ascii_ else 4))
        if need > size:
            raise MeshReadError(f"{path}: could not read as a mesh (the header declares more "
                                f"elements than {size} bytes can hold)")
    elif ext == ".stl":
        if not _stl_is_binary(path) and not head.lstrip().lower().startswith(b"solid"):
            raise MeshReadError(f"{path}: could not read as a mesh (neither ASCII STL, which "
                                "starts with 'solid', nor binary STL of consistent size)")


def read_mesh(path) -> tuple[np.ndarray, np.ndarray, dict]:
    """Read a triangle or tet mesh file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    V : (n, 3) float64
    S : (m, 3) or (m, 4) int64
    info : dict
        ``format`` (the extension), ``unreferenced_vertices`` (int) and ``cell_data`` (dict
        name -> array with one row per row of ``S``; empty for the triangle formats; Gmsh
        files add ``"gmsh:geometrical"``/``"gmsh:physical"`` tags, Medit files
        ``"medit:ref"``).

    Raises
    ------
    MeshReadError
        Missing file, unsupported extension, unreadable content, no triangles or tets,
        indices out of range, NaN/inf coordinates or coordinates above
        :data:`MAX_COORDINATE` in magnitude.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshReadError(f"{path}: no such file")
    ext = path.suffix.lower()
    cell_data: dict[str, np.ndarray] = {}
    try:
        # NaN/inf and overflow are refused below by name; numpy's warnings about them
        # (a signalling NaN in a float32 cast, 1e400 parsed) would be stray output
        with np.errstate(all="ignore"):
            if ext in TRIANGLE_FORMATS:
                # parsed in Python (OBJ, OFF) or by meshio (PLY, STL), never by libigl's C++
                # reader, which aborts the process on malformed files (double free, SIGSEGV)
                _sniff_triangle_file(path, ext)
                if ext == ".obj":
                    V, S = _read_obj(path)
                elif ext == ".off":
                    V, S = _read_off(path)
                elif ext == ".stl":
                    V, S = _read_stl_binary(path) if _stl_is_binary(path) else \
                        _read_stl_ascii(path)
                else:
                    m = _meshio_read(path, ext)
                    V = np.asarray(m.points, dtype=np.float64)
                    if V.ndim != 2 or V.shape[1] != 3:
                        raise MeshReadError(f"{path}: could not read as a mesh (vertices need "
                                            f"x, y and z; got coordinates of shape {V.shape})")
                    S = _triangulate(path, [(c.type, np.asarray(c.data)) for c in m.cells])
                    if ext == ".ply":
                        _check_ply_body(path)
                if ext == ".stl" and len(S):
                    V, S = _weld(V, S)
            elif ext in MESHIO_FORMATS:
                if path.stat().st_size == 0:
                    raise MeshReadError(f"{path}: empty mesh (the file is empty)")
                m = _meshio_read(path, ext)
                V = np.asarray(m.points, dtype=np.float64)
                if V.ndim == 2 and V.shape[1] == 2:
                    V = np.hstack([V, np.zeros((len(V), 1))])
                blocks: dict[str, list[int]] = {}
                for i, cb in enumerate(m.cells):
                    blocks.setdefault(cb.type, []).append(i)
                kind = "tetra" if "tetra" in blocks else \
                    "triangle" if "triangle" in blocks else None
                if kind is None:
                    raise MeshReadError(f"{path}: no triangle or tetra cells "
                                        f"(found {sorted(blocks) or 'none'})")
                S = np.vstack([np.asarray(m.cells[i].data) for i in blocks[kind]]).astype(np.int64)
                for name, arrays in m.cell_data.items():
                    cell_data[name] = np.concatenate([np.asarray(arrays[i]) for i in blocks[kind]])
            else:
                raise MeshReadError(f"{path}: unsupported extension {ext!r}; use one of "
                                    f"{', '.join(TRIANGLE_FORMATS + MESHIO_FORMATS)}")
    except MeshReadError:
        raise
    except Exception as exc:  # a library's own parse error: report it in one line
        raise MeshReadError(f"{path}: could not read as a mesh ({type(exc).__name__}: "
                            f"{_first_line(exc)})") from exc
    if V.ndim != 2 or V.shape[1] != 3 or len(S) == 0 or S.ndim != 2 or S.shape[1] not in (3, 4):
        raise MeshReadError(f"{path}: empty mesh or not a 3D triangle/tet mesh "
                            f"(vertices {V.shape}, cells {S.shape})")
    if not np.isfinite(V).all():
        raise MeshReadError(f"{path}: vertex coordinates contain NaN or inf")
    if len(V) and np.abs(V).max() > MAX_COORDINATE:
        raise MeshReadError(f"{path}: a vertex coordinate of magnitude {np.abs(V).max():.3g} "
                            f"(above {MAX_COORDINATE:.0e}: lengths and areas would overflow)")
    if S.min() < 0 or S.max() >= len(V):
        raise MeshReadError(f"{path}: cell indices out of range [0, {len(V)})")
    used = np.zeros(len(V), dtype=bool)
    used[S.ravel()] = True
    return V, S, {"format": ext, "unreferenced_vertices": int((~used).sum()),
                  "cell_data": cell_data}


def _check_mesh(V, S, name: str = "S", widths=(3, 4)) -> tuple[np.ndarray, np.ndarray]:
    """Validated float64 (n, 3) vertices and int64 cells of an allowed width, in range."""
    Vc = as_points(V, "V", dim=3)
    Sc = as_index_array(S, name)
    if Sc.shape[1] not in widths:
        want = " or ".join(str(w) for w in widths)
        raise ValueError(f"{name} must have {want} columns, got shape {Sc.shape}")
    big = Sc >= len(Vc)
    if big.any():
        row = int(np.nonzero(big.any(axis=1))[0][0])
        raise ValueError(f"{name} row {row} {Sc[row].tolist()} has an index >= {len(Vc)} "
                         f"(V has {len(Vc)} rows)")
    return Vc, Sc


def _check_stl_vertices(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    """Refuse a mesh that an STL file cannot hold: STL stores three float32 points per facet
    and the reader welds equal points, so two referenced vertices at the same float32
    position (vertices split by :func:`meshing.repair.repair_mesh` at a bow-tie, or closer
    than float32 resolves) would come back as one vertex, another mesh."""
    used = np.unique(F)
    P = V[used].astype(np.float32)
    uniq, first, counts = np.unique(P, axis=0, return_index=True, return_counts=True)
    if len(uniq) < len(used):
        dup = int(np.flatnonzero(counts > 1)[0])
        i = int(used[first[dup]])
        j = int(used[np.flatnonzero((P == uniq[dup]).all(axis=1))[1]])
        raise ValueError(f"{path}: STL identifies vertices by their float32 coordinates, and "
                         f"vertices {i} and {j} have the same ones ({len(used) - len(uniq)} "
                         "such pairs): the file would hold another mesh; write .ply, .obj or "
                         ".off")


def write_mesh(path, V, S, *, cell_data: dict | None = None, lines=None) -> None:
    """Write a triangle or tet mesh (and optional per-cell arrays) with meshio or libigl.

    The file is written under a temporary name in the same directory and renamed into place
    (:func:`dec.files.atomic_output`): a failed write leaves an existing file intact, and a
    ``path`` that is a symbolic link is replaced, its target never written.

    Parameters
    ----------
    path : str or Path
        The extension picks the format (see the module docstring).
    V : (n, 3) float array
    S : (m, 3) or (m, 4) int array
    cell_data : dict, optional
        name -> real, finite ``(m,)`` or ``(m, c)`` array (written with its dtype). ``.vtu``,
        ``.vtk`` and ``.msh`` keep any number of them (``.vtu`` for ParaView); ``.mesh`` keeps
        exactly one integer ``(m,)`` array.
    lines : (k, 2) int array, optional
        Extra line cells (e.g. the boundary loops of an open surface), written as a second
        cell block of a ``.vtu``/``.vtk`` file, with the cell data ``line`` = 1 on them and 0
        on the triangles or tets (the other cell data are 0 on the lines).

    Raises
    ------
    ValueError
        Malformed ``V``/``S``/``cell_data`` (shape, dtype, NaN/inf), tets or cell data for a
        triangle-only format, an unsupported extension, cell data that the format cannot
        hold, or (``.stl``) two vertices at the same float32 position, which the format
        cannot tell apart.
    """
    path = Path(path)
    Vc, Sc = _check_mesh(V, S)
    ext = path.suffix.lower()
    data = {}
    for key, val in (cell_data or {}).items():
        arr = np.asarray(val)
        if not isinstance(key, str) or arr.ndim not in (1, 2) or arr.shape[0] != len(Sc):
            raise ValueError(f"cell_data[{key!r}] must be named by a str and have shape "
                             f"({len(Sc)},) or ({len(Sc)}, c), got {arr.shape}")
        # real and finite; written with its own dtype (integer labels stay integer)
        as_field(arr, f"cell_data[{key!r}]", len(Sc), arr.shape[1] if arr.ndim == 2 else None,
                 what="cell")
        data[key] = [arr]
    L = None
    if lines is not None:
        Vc, L = _check_mesh(Vc, lines, "lines", (2,))
        if ext not in (".vtu", ".vtk"):
            raise ValueError(f"line cells need .vtu or .vtk, got {ext!r}")
    if ext == ".stl" and Sc.shape[1] == 3:
        _check_stl_vertices(path, Vc, Sc)
    if ext in TRIANGLE_FORMATS and Sc.shape[1] == 3 and not data:
        import igl

        binary = ext in (".ply", ".stl")
        with atomic_output(path) as tmp:       # temporary name, then rename (dec.files)
            igl.write_triangle_mesh(os.fspath(tmp), Vc, Sc, encoding=igl.FileEncoding.Binary
                                    if binary else igl.FileEncoding.Ascii)
        return
    if ext not in MESHIO_FORMATS:
        if ext not in TRIANGLE_FORMATS:
            raise ValueError(f"unsupported mesh extension {ext!r}; use .vtu (or one of "
                             f"{', '.join(sorted(set(TRIANGLE_FORMATS) | set(MESHIO_FORMATS)))})")
        raise ValueError(f"cannot write {ext!r} with cell data or tets; use .vtu")
    if ext == ".mesh" and data and (len(data) != 1 or any(
            v[0].ndim != 1 or not np.issubdtype(v[0].dtype, np.integer) for v in data.values())):
        raise ValueError("a Medit .mesh file holds one integer label per cell: give a single "
                         "integer (m,) array in cell_data, or write .vtu")
    import meshio

    kind = {3: "triangle", 4: "tetra"}[Sc.shape[1]]
    cells = [(kind, Sc)]
    if L is not None:
        cells.append(("line", L))
        data = {k: [v[0], np.zeros((len(L),) + v[0].shape[1:], dtype=v[0].dtype)]
                for k, v in data.items()}
        data["line"] = [np.zeros(len(Sc)), np.ones(len(L))]
    with atomic_output(path) as tmp, contextlib.redirect_stdout(io.StringIO()), \
            contextlib.redirect_stderr(io.StringIO()):
        meshio.write(os.fspath(tmp), meshio.Mesh(Vc, cells, cell_data=data),
                     file_format=_MESHIO_WRITE[ext])


# --------------------------------------------------------------------------- open3d


def _int32(S: np.ndarray, name: str) -> np.ndarray:
    if S.size and S.max() > _INT32_MAX:
        raise ValueError(f"{name} has an index above {_INT32_MAX}: open3d stores int32")
    return S.astype(np.int32)


def to_open3d_triangle_mesh(V, F):
    """An ``open3d.geometry.TriangleMesh`` with vertices ``V`` (n, 3) and triangles ``F``.

    Raises
    ------
    ValueError
        Malformed ``V`` or ``F`` (shape, dtype, NaN/inf, indices out of range).
    """
    import open3d as o3d

    Vc, Fc = _check_mesh(V, F, "F", (3,))
    return o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(Vc.copy()),
                                     o3d.utility.Vector3iVector(_int32(Fc, "F")))


def from_open3d_triangle_mesh(mesh) -> tuple[np.ndarray, np.ndarray]:
    """``(V, F)``: float64 (n, 3) and int64 (m, 3) copies of an open3d TriangleMesh."""
    import open3d as o3d

    if not isinstance(mesh, o3d.geometry.TriangleMesh):
        raise ValueError(f"expected an open3d.geometry.TriangleMesh, got {type(mesh).__name__}")
    V = np.array(mesh.vertices, dtype=np.float64).reshape(-1, 3)
    F = np.array(mesh.triangles, dtype=np.int64).reshape(-1, 3)
    return V, F


def to_open3d_tetra_mesh(V, T):
    """An ``open3d.geometry.TetraMesh`` with vertices ``V`` (n, 3) and tets ``T`` (k, 4).

    Raises
    ------
    ValueError
        Malformed ``V`` or ``T`` (shape, dtype, NaN/inf, indices out of range).
    """
    import open3d as o3d

    Vc, Tc = _check_mesh(V, T, "T", (4,))
    return o3d.geometry.TetraMesh(o3d.utility.Vector3dVector(Vc.copy()),
                                  o3d.utility.Vector4iVector(_int32(Tc, "T")))


def from_open3d_tetra_mesh(mesh) -> tuple[np.ndarray, np.ndarray]:
    """``(V, T)``: float64 (n, 3) and int64 (k, 4) copies of an open3d TetraMesh."""
    import open3d as o3d

    if not isinstance(mesh, o3d.geometry.TetraMesh):
        raise ValueError(f"expected an open3d.geometry.TetraMesh, got {type(mesh).__name__}")
    V = np.array(mesh.vertices, dtype=np.float64).reshape(-1, 3)
    T = np.array(mesh.tetras, dtype=np.int64).reshape(-1, 4)
    return V, T


def open3d_level_set(V, T, values, level=0.0) -> tuple[np.ndarray, np.ndarray]:
    """open3d's marching tetrahedra: ``TetraMesh.extract_triangle_mesh(values, level)``.

    Returns ``(V0, F0)`` (float64, int64): one vertex per crossing edge, normals along
    increasing values. No interpolation matrices; use
    :func:`meshing.marching.marching_tets` for those (this is its cross-check).

    Raises
    ------
    ValueError
        Malformed mesh, ``values`` not a finite ``(n,)`` array, non-finite ``level``.
    """
    import open3d as o3d

    tm = to_open3d_tetra_mesh(V, T)
    n = len(tm.vertices)
    vals = as_field(values, "values", n, what="vertex")
    lev = float(level)
    if not np.isfinite(lev):
        raise ValueError(f"level must be finite, got {level!r}")
    out = tm.extract_triangle_mesh(o3d.utility.DoubleVector(vals), lev)
    return from_open3d_triangle_mesh(out)

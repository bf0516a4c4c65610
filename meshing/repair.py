"""Repair of defective triangle meshes into manifold, consistently oriented surfaces.

:func:`repair_mesh` turns a triangle soup with the usual defects (degenerate and duplicate
faces, fins, bow-ties, mixed orientation, holes) into a surface that
:class:`~dec.SimplicialComplex` accepts as a manifold and can orient, which is what the
Helmholtz-Hodge decompositions need. Every change is counted in a plain ``report`` dict.

Which library does what, and why:

* the non-manifold pieces come from libigl (``igl.extract_manifold_patches`` splits the
  faces into patches joined through edges of exactly two faces); which patches to keep is
  decided here, by size (see :func:`repair_mesh`), so the result does not depend on the
  order of the faces, and fans around vertices are counted as
  :meth:`dec.SimplicialComplex.is_manifold` counts them;
* hole filling is MeshFix's (``pymeshfix.PyTMesh.fill_small_boundaries``: the holes are
  triangulated and the patches refined and faired), used only with ``fill_holes=True``.
  MeshFix is not used for the rest because every one of its cleaning passes fills holes
  (``clean``/``strong_degeneracy_removal`` close all boundaries they meet, so
  ``fill_holes=False`` would be impossible), its loader turns fins, bow-ties and duplicate
  faces into separate one-face components instead of removing them, and its default
  ``repair`` keeps the largest component only;
* orientation uses :meth:`dec.SimplicialComplex.orient` and the final checks
  ``SimplicialComplex.is_manifold``, ``is_orientable``, ``betti_numbers``.

MeshFix writes progress to the process's standard output from C++; :func:`_quiet_fds`
sends file descriptors 1 and 2 to a temporary file around every call into it.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import threading
from collections.abc import Iterator

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from dec._validate import as_index_array, as_points
from dec.complex import SimplicialComplex
from dec.errors import TopologyError

__all__ = ["DEGENERATE_TOL", "repair_mesh"]

#: A face is degenerate (zero area) when twice its area is at most ``DEGENERATE_TOL`` times
#: the square of its longest edge, i.e. its largest angle is within about 1e-12 rad of 180
#: degrees (collinear corners), or when two of its corners coincide.
DEGENERATE_TOL = 1e-12

_KEEP_WORDS = ("all", "largest")
_FD_LOCK = threading.Lock()


# --------------------------------------------------------------------------- console capture


class _Captured:
    """What :func:`_quiet_fds` caught: ``text`` is filled when the block ends."""

    text: str = ""


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (a C++ library's ``printf`` output waits there)."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # pragma: no cover - no C runtime handle
        pass


def _flush_python() -> None:
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()


@contextlib.contextmanager
def _quiet_fds() -> Iterator[_Captured]:
    """Redirect file descriptors 1 and 2 to a temporary file for the duration of the block.

    Catches what C/C++ code writes to the process's stdout and stderr (which
    ``contextlib.redirect_stdout`` cannot see, as it only swaps ``sys.stdout``). Python's and
    the C library's buffers are flushed before and after, so nothing written inside leaks out
    later. The captured text is in the yielded object's ``text`` after the block. Process-wide
    (file descriptors are shared by all threads): a lock serialises the blocks of this module.
    If the descriptors cannot be duplicated (closed stdout), the block runs unredirected.
    """
    cap = _Captured()
    with _FD_LOCK, tempfile.TemporaryFile() as tmp:
        _flush_python()
        _flush_c_stdio()
        try:
            saved = (os.dup(1), os.dup(2))
        except OSError:  # pragma: no cover - descriptors closed
            yield cap
            return
        try:
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            yield cap
        finally:
            _flush_python()
            _flush_c_stdio()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            tmp.seek(0)
            cap.text = tmp.read().decode("utf-8", errors="replace")


# --------------------------------------------------------------------------- small helpers


def _version(dist: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:  # pragma: no cover - installed with the package
        return "unknown"


def _face_keys(F: np.ndarray, n: int) -> np.ndarray:
    """One key per face for its vertex set (orientation and rotation ignored), comparable
    between arrays with the same ``n`` (an upper bound of the vertex labels): an int64 while
    ``n**3`` fits in one, else the sorted row as a 24-byte void scalar."""
    S = np.sort(np.asarray(F, dtype=np.int64), axis=1)
    if n < 2 ** 21:
        return (S[:, 0] * n + S[:, 1]) * n + S[:, 2]
    return np.ascontiguousarray(S).view(np.dtype((np.void, 24))).ravel()


def _edges(F: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(m, 3) unique-edge index of the half-edges ``F[f, c] -> F[f, c+1]``, and the number
    of faces at each unique edge."""
    E = np.sort(np.stack([F, np.roll(F, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    _, inv, cnt = np.unique(E[:, 0] * n + E[:, 1], return_inverse=True, return_counts=True)
    return inv.reshape(-1, 3), cnt


def _corner_fans(F: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Fans around every vertex: a label per corner ``(f, c)`` (row-major, ``3f + c``) and the
    number of fans per vertex (0 for unreferenced vertices).

    Two corners at the same vertex are in one fan when their faces share an edge that has
    exactly two faces and contains the vertex (the convention of
    :meth:`dec.SimplicialComplex.is_manifold`).
    """
    m = len(F)
    if m == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(n, dtype=np.int64)
    uidx, cnt = _edges(F, n)
    h = np.nonzero(cnt[uidx.ravel()] == 2)[0]          # half-edges on two-face edges
    order = np.argsort(uidx.ravel()[h], kind="stable")
    h1, h2 = h[order[0::2]], h[order[1::2]]            # the two half-edges of each such edge

    def ends(hh):
        f, c = hh // 3, hh % 3
        return 3 * f + c, 3 * f + (c + 1) % 3

    s1, t1 = ends(h1)
    s2, t2 = ends(h2)
    flat = F.ravel()
    same = flat[s1] == flat[s2]                         # both half-edges run the same way
    a = np.concatenate([s1, t1])
    b = np.concatenate([np.where(same, s2, t2), np.where(same, t2, s2)])
    G = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(3 * m, 3 * m))
    _, lab = csgraph.connected_components(G, directed=False)
    pairs = np.unique(flat * (3 * m) + lab)
    return lab, np.bincount(pairs // (3 * m), minlength=n)


def _degenerate(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Mask of faces with a repeated vertex index or zero area (see :data:`DEGENERATE_TOL`)."""
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2])
    P0, P1, P2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    dbl_area = np.linalg.norm(np.cross(P1 - P0, P2 - P0), axis=1)
    longest2 = np.max(np.stack([((P1 - P0) ** 2).sum(1), ((P2 - P1) ** 2).sum(1),
                                ((P0 - P2) ** 2).sum(1)]), axis=0)
    return rep | (dbl_area <= DEGENERATE_TOL * longest2)


def _first_unique(keys: np.ndarray) -> np.ndarray:
    """Mask keeping the first occurrence of every key."""
    keep = np.zeros(len(keys), dtype=bool)
    keep[np.unique(keys, return_index=True)[1]] = True
    return keep


def _betti(F: np.ndarray) -> list[int]:
    if len(F) == 0:
        return []
    return [int(b) for b in SimplicialComplex(F).betti_numbers()]


def _check_keep(keep_components):
    if isinstance(keep_components, str):
        if keep_components not in _KEEP_WORDS:
            raise ValueError(f"keep_components must be 'all', 'largest' or an integer >= 1, "
                             f"got {keep_components!r}")
        return keep_components
    if isinstance(keep_components, (bool, np.bool_)) or not isinstance(
            keep_components, (int, np.integer)) or keep_components < 1:
        raise ValueError(f"keep_components must be 'all', 'largest' or an integer >= 1, "
                         f"got {keep_components!r}")
    return int(keep_components)


# --------------------------------------------------------------------------- repair steps


def _keep_manifold_patches(F: np.ndarray, n: int) -> np.ndarray:
    """Mask of the faces kept when non-manifold edges and vertices are removed.

    libigl's manifold patches (faces joined through edges of exactly two faces) are taken in
    decreasing size (ties: the patch with the lower first face); a patch is kept if, together
    with the patches kept so far, no edge has more than two faces and the faces at every vertex
    they share still form one fan.
    """
    import igl

    m = len(F)
    npatch, patch = igl.extract_manifold_patches(np.ascontiguousarray(F, dtype=np.int64))
    patch = np.asarray(patch, dtype=np.int64)
    if npatch <= 1:
        return np.ones(m, dtype=bool)
    uidx, cnt = _edges(F, n)
    size = np.bincount(patch, minlength=npatch)
    first = np.full(npatch, m, dtype=np.int64)
    np.minimum.at(first, patch, np.arange(m))
    by_patch = np.argsort(patch, kind="stable")
    starts = np.concatenate([[0], np.cumsum(size)])
    # vertex -> faces incidence, for the local fan checks
    VF = sp.csr_matrix((np.ones(3 * m, dtype=bool), (F.ravel(), np.repeat(np.arange(m), 3))),
                       shape=(n, m))
    kept = np.zeros(m, dtype=bool)
    edge_used = np.zeros(len(cnt), dtype=np.int64)
    vert_used = np.zeros(n, dtype=bool)
    for p in sorted(range(npatch), key=lambda q: (-size[q], first[q])):
        faces = by_patch[starts[p]:starts[p + 1]]
        e, ce = np.unique(uidx[faces].ravel(), return_counts=True)
        if (edge_used[e] + ce > 2).any():
            continue                                   # would make a fin
        verts = np.unique(F[faces])
        shared = verts[vert_used[verts]]
        if shared.size:
            trial = kept.copy()
            trial[faces] = True
            local = np.unique(VF[shared].indices)
            local = local[trial[local]]
            _, nfan = _corner_fans(F[local], n)
            if (nfan[shared] > 1).any():
                continue                               # would make a bow-tie
        kept[faces] = True
        edge_used[e] += ce
        vert_used[verts] = True
    return kept


def _split_pinches(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Give every fan but the largest at a pinch vertex its own copy of the vertex."""
    n = len(V)
    lab, nfan = _corner_fans(F, n)
    bad = np.nonzero(nfan > 1)[0]
    if bad.size == 0:
        return V, F, 0
    flat = F.ravel().copy()
    by_vertex = np.argsort(flat, kind="stable")
    ranked = flat[by_vertex]
    lo = np.searchsorted(ranked, bad, side="left")
    hi = np.searchsorted(ranked, bad, side="right")
    extra = []
    for v, a, b in zip(bad.tolist(), lo.tolist(), hi.tolist(), strict=True):
        corners = by_vertex[a:b]
        fans, size = np.unique(lab[corners], return_counts=True)
        keep = fans[np.argmax(size)]
        for fan in fans:
            if fan == keep:
                continue
            flat[corners[lab[corners] == fan]] = n + len(extra)
            extra.append(v)
    return np.concatenate([V, V[extra]]), flat.reshape(-1, 3), len(extra)


def _orient(F: np.ndarray, vote: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Consistently oriented copy of a manifold ``F`` (row order kept) and the mask of the
    faces flipped. In each connected component the orientation of the majority of its faces
    (of its ``vote`` faces, when given) is kept."""
    sc = SimplicialComplex(F)
    try:
        oriented = sc.orient()
    except TopologyError as exc:
        raise TopologyError(f"cannot orient the repaired surface: {exc}; repair_mesh does not "
                            "cut non-orientable surfaces open") from None
    flip = oriented.orientation != sc.orientation
    ncomp, comp = sc.top_components()
    w = np.ones(len(F)) if vote is None else vote.astype(np.float64)
    nflip = np.bincount(comp, weights=w * flip, minlength=ncomp)
    ntot = np.bincount(comp, weights=w, minlength=ncomp)
    flip ^= (2 * nflip > ntot)[comp]
    out = F.copy()
    out[flip] = out[flip][:, ::-1]
    return out, flip


def _match_vertices(Vc: np.ndarray, Vf: np.ndarray) -> np.ndarray:
    """Index of every row of ``Vf`` (MeshFix's vertices after filling) in ``Vc`` (the loaded
    ones), new vertices numbered ``len(Vc), len(Vc) + 1, ...`` in their order in ``Vf``.

    MeshFix keeps the loaded vertices in their order and puts the new ones before or after
    them (its vertex list is a linked list), so the loaded rows are matched as a subsequence
    of ``Vf`` by exact coordinates; coincident loaded vertices (pinch copies) are told apart
    by their order.
    """
    k, kf = len(Vc), len(Vf)
    back = np.empty(kf, dtype=np.int64)
    if kf >= k and np.array_equal(Vf[:k], Vc):            # new vertices appended
        back[:k] = np.arange(k)
        back[k:] = k + np.arange(kf - k)
        return back
    if kf >= k and np.array_equal(Vf[kf - k:], Vc):       # new vertices prepended
        back[kf - k:] = np.arange(k)
        back[:kf - k] = k + np.arange(kf - k)
        return back
    i = n_new = 0
    for j, row in enumerate(Vf):
        if i < k and np.array_equal(row, Vc[i]):
            back[j] = i
            i += 1
        else:
            back[j] = k + n_new
            n_new += 1
    if i != k:
        raise RuntimeError(f"MeshFix's vertices could not be matched to the {k} loaded ones "
                           f"(only {i} were found in order); fill the holes another way")
    return back


def _fill_with_meshfix(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fill every hole of a manifold oriented ``(V, F)`` with MeshFix.

    Returns ``(V2, F2)`` with ``V2[:len(V)] == V`` and ``F2[:len(F)] == F`` (new vertices and
    faces appended); faces MeshFix dropped, if any, are missing from ``F2``.
    """
    try:
        import pymeshfix
    except ImportError as exc:  # pragma: no cover - a dependency of the package
        raise ImportError("fill_holes=True needs pymeshfix: pip install pymeshfix") from exc
    used = np.unique(F)
    remap = np.full(len(V), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    Vc = np.ascontiguousarray(V[used], dtype=np.float64)
    Fc = np.ascontiguousarray(remap[F], dtype=np.int32)
    # MeshFix's quiet flag is process-wide (a static of its C++ mesh class): it is left as the
    # caller set it and the progress lines go to the temporary file of _quiet_fds instead
    with _quiet_fds():
        mesh = pymeshfix.PyTMesh()
        mesh.load_array(Vc, Fc)
        mesh.fill_small_boundaries(0, True)
        Vf, Ff = mesh.return_arrays()
    Vf = np.asarray(Vf, dtype=np.float64)
    Ff = np.asarray(Ff, dtype=np.int64)
    back = _match_vertices(Vc, Vf)
    k = len(Vc)
    new = back >= k
    Vf = np.concatenate([Vc, Vf[new]])             # new vertices numbered in Vf's order
    Ff = back[Ff]
    # to the caller's vertex numbering: old vertices by `used`, new ones after len(V)
    to_caller = np.concatenate([used, len(V) + np.arange(len(Vf) - k)])
    Ff = to_caller[Ff]
    V2 = np.concatenate([V, Vf[k:]])
    n2 = len(V2)
    old_keys = _face_keys(F, n2)
    new_keys = _face_keys(Ff, n2)
    kept_old = np.isin(old_keys, new_keys)
    added = Ff[~np.isin(new_keys, old_keys)]
    return V2, np.concatenate([F[kept_old], added])


def _compact(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop unreferenced vertices, keeping the order of the others."""
    used = np.unique(F)
    remap = np.full(len(V), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return np.ascontiguousarray(V[used]), remap[F]


# --------------------------------------------------------------------------- public


def repair_mesh(V, F, *, fill_holes: bool = False, keep_components="all"):
    r"""Repair a defective triangle mesh into a manifold, consistently oriented surface.

    The steps, in order (each counted in ``report``):

    1. **Degenerate faces** are dropped: a repeated vertex index, or zero area (twice the
       area at most :data:`DEGENERATE_TOL` times the squared longest edge: collinear or
       coincident corners). One inside a surface leaves a slit, counted as a hole (closed
       with ``fill_holes=True``); edges are not collapsed.
    2. **Duplicate faces** (the same three vertices, in any order or orientation) are
       dropped, keeping the first.
    3. **Non-manifold edges** (fins: an edge in three or more faces) and **non-manifold
       vertices** (bow-ties: a vertex whose faces form two or more fans) are removed by
       whole pieces: libigl's manifold patches (faces joined through two-face edges) are
       visited from the largest down, and a patch is dropped when adding it to the patches
       kept so far would put a third face on an edge or a second fan at a vertex. A fin
       triangle or a bow-tie wing is a small patch glued to a larger one, so it goes; the
       larger surface stays intact. A vertex pinched within one patch (its fans connected
       elsewhere) is split instead: each fan but the largest gets a copy of the vertex.
    4. **Components**: ``keep_components`` keeps all of them, the largest, or the ``k``
       largest (by number of faces).
    5. **Orientation**: the faces are oriented consistently
       (:meth:`dec.SimplicialComplex.orient`), in each component keeping the orientation of
       the majority of its faces (a consistent input keeps its faces untouched).
    6. **Holes**, only with ``fill_holes=True``: every boundary loop is triangulated by
       MeshFix (``pymeshfix.PyTMesh.fill_small_boundaries`` with refinement and fairing:
       new vertices may be added inside the patches). A loop MeshFix cannot fill (e.g. the
       boundary of a lone triangle) stays open and is counted in ``holes_after``.
    7. **Unreferenced vertices** are dropped (the others keep their order; vertices added by
       hole filling or pinch splitting come last).

    Nothing is cut open: a surface that is still not orientable after these steps (a Moebius
    strip, a Klein bottle) raises. Self-intersections are not looked for.

    Parameters
    ----------
    V : (n, 3) float array
        Vertex coordinates (finite).
    F : (m, 3) int array
        Triangles (indices into ``V``, any orientation).
    fill_holes : bool, default False
        Close the holes (MeshFix). With False the boundary loops stay open.
    keep_components : {"all", "largest"} or int, default "all"
        Which connected components of the repaired surface to keep ("largest" is 1).

    Returns
    -------
    V2 : (n2, 3) float64 ndarray
        New vertex array (the inputs are not modified).
    F2 : (m2, 3) int64 ndarray
        Triangles: the kept input faces first, in input order (reversed where reoriented),
        then the faces added by hole filling.
    report : dict
        Plain JSON-able numbers (``json.dumps(report, allow_nan=False)`` works):
        ``faces_in``, ``faces_out``, ``vertices_in``, ``vertices_out``;
        ``faces_removed`` (input faces not in the output) and ``faces_added`` (by hole
        filling); ``degenerate_removed``, ``duplicates_removed``;
        ``nonmanifold_edges_before`` and ``nonmanifold_vertices_before`` (counted after
        steps 1-2; a vertex is counted only if it is on no non-manifold edge, so a fin counts
        as an edge and a bow-tie as a vertex), ``nonmanifold_faces_removed``,
        ``vertices_split``; ``components_removed`` and ``component_faces_removed``
        (step 4); ``faces_flipped``; ``holes_before`` (boundary loops after step 5),
        ``holes_filled``, ``holes_after``; ``betti_before`` (of the input without its
        repeated-index and duplicate rows, which a complex cannot hold) and ``betti_after``
        (mod 2, :meth:`dec.SimplicialComplex.betti_numbers`); ``manifold_after``,
        ``orientable_after``, ``closed_after``; ``fill_holes``, ``keep_components``;
        ``library`` (the libraries used and their versions, e.g.
        ``"libigl 2.6.3, pymeshfix 0.18.1"``).

    Raises
    ------
    ValueError
        Wrong shape or dtype of ``V`` or ``F``, NaN/inf coordinates, an index out of range,
        an empty ``F``, a bad ``fill_holes`` or ``keep_components``; nothing left after the
        repair (every face degenerate, for instance).
    TopologyError
        (a ``ValueError``) The repaired surface is not orientable, or not a manifold (the
        message names the first defect).

    Examples
    --------
    >>> import numpy as np
    >>> from dec import primitives as P
    >>> V, F = P.icosphere(1)
    >>> F_bad = np.concatenate([F, F[:1], [[0, 0, 1]]])       # a duplicate, a degenerate
    >>> V2, F2, rep = repair_mesh(V, F_bad)
    >>> len(F2), rep["duplicates_removed"], rep["degenerate_removed"], rep["betti_after"]
    (80, 1, 1, [1, 0, 1])
    """
    V0 = as_points(V, "V", dim=3)
    F0 = as_index_array(F, "F", width=3)
    if len(F0) == 0:
        raise ValueError("F is empty (shape (0, 3)); a mesh needs at least one triangle")
    if F0.max() >= len(V0):
        row = int(np.nonzero((F0 >= len(V0)).any(axis=1))[0][0])
        raise ValueError(f"F row {row} {F0[row].tolist()} refers to vertex {int(F0[row].max())}"
                         f" but V has only {len(V0)} rows")
    if not isinstance(fill_holes, (bool, np.bool_)):
        raise ValueError(f"fill_holes must be True or False, got {fill_holes!r}")
    fill_holes = bool(fill_holes)
    keep = _check_keep(keep_components)
    n = len(V0)
    libs = [f"libigl {_version('libigl')}"]

    # betti_before: the input as a complex (repeated-index rows and duplicates removed)
    rep = (F0[:, 0] == F0[:, 1]) | (F0[:, 1] == F0[:, 2]) | (F0[:, 0] == F0[:, 2])
    Fr = F0[~rep]
    betti_before = _betti(Fr[_first_unique(_face_keys(Fr, n))])

    # 1-2: degenerate and duplicate faces
    deg = _degenerate(V0, F0)
    F1 = F0[~deg]
    dup = ~_first_unique(_face_keys(F1, n))
    F1 = F1[~dup]

    # 3: fins and bow-ties
    nm_edges = nm_verts = nm_removed = 0
    if len(F1):
        uidx, cnt = _edges(F1, n)
        nm_edges = int((cnt > 2).sum())
        bad_e = np.nonzero(cnt[uidx.ravel()] > 2)[0]
        on_fin = np.zeros(n, dtype=bool)
        on_fin[F1.ravel()[bad_e]] = True
        on_fin[np.roll(F1, -1, axis=1).ravel()[bad_e]] = True
        _, nfan = _corner_fans(F1, n)
        nm_verts = int(((nfan > 1) & ~on_fin).sum())
        if nm_edges or nm_verts:
            keep_f = _keep_manifold_patches(F1, n)
            nm_removed = int((~keep_f).sum())
            F1 = F1[keep_f]
    if len(F1) == 0:
        raise ValueError(f"nothing is left of the mesh: of its {len(F0)} faces "
                         f"{int(deg.sum())} are degenerate and {int(dup.sum())} duplicates")
    V1, F1, n_split = _split_pinches(V0, F1)

    # 4: components
    comp_removed = comp_faces_removed = 0
    if keep != "all":
        k = 1 if keep == "largest" else keep
        ncomp, comp = SimplicialComplex(F1).top_components()
        if ncomp > k:
            size = np.bincount(comp, minlength=ncomp)
            first = np.full(ncomp, len(F1))
            np.minimum.at(first, comp, np.arange(len(F1)))
            best = sorted(range(ncomp), key=lambda c: (-size[c], first[c]))[:k]
            mask = np.isin(comp, best)
            comp_removed = ncomp - k
            comp_faces_removed = int((~mask).sum())
            F1 = F1[mask]

    # 5: orientation
    sc = SimplicialComplex(F1)
    try:
        sc.require_manifold()
    except TopologyError as exc:  # pragma: no cover - steps 1-3 leave a manifold
        raise TopologyError(f"the repaired mesh is still not a manifold: {exc}") from None
    F1, flipped = _orient(F1)
    n_flipped = int(flipped.sum())
    holes_before = sc.n_boundary_components()

    # 6: holes
    n_orig = len(F1)
    if fill_holes and holes_before:
        libs.append(f"pymeshfix {_version('pymeshfix')}")
        V1, F2 = _fill_with_meshfix(V1, F1)
        kept_old = np.isin(_face_keys(F1, len(V1)), _face_keys(F2, len(V1)))
        n_orig = int(kept_old.sum())
        if len(F2) > n_orig:   # MeshFix's orientation of the new faces, made ours
            F2, _ = _orient(F2, vote=np.arange(len(F2)) < n_orig)
        F1 = F2

    # 7: unreferenced vertices, final checks
    V2, F2 = _compact(V1, F1)
    sc2 = SimplicialComplex(F2, points=V2)
    try:
        sc2.require_manifold()
    except TopologyError as exc:
        raise TopologyError(f"the repaired mesh is not a manifold: {exc}") from None
    if not sc2.is_orientable:  # pragma: no cover - checked by _orient
        raise TopologyError("the repaired mesh is not orientable")
    holes_after = sc2.n_boundary_components()
    report = {
        "faces_in": len(F0),
        "faces_out": len(F2),
        "vertices_in": n,
        "vertices_out": len(V2),
        "faces_removed": len(F0) - n_orig,
        "faces_added": len(F2) - n_orig,
        "degenerate_removed": int(deg.sum()),
        "duplicates_removed": int(dup.sum()),
        "nonmanifold_edges_before": nm_edges,
        "nonmanifold_vertices_before": nm_verts,
        "nonmanifold_faces_removed": nm_removed,
        "vertices_split": n_split,
        "components_removed": comp_removed,
        "component_faces_removed": comp_faces_removed,
        "faces_flipped": n_flipped,
        "holes_before": int(holes_before),
        "holes_filled": int(max(holes_before - holes_after, 0)),
        "holes_after": int(holes_after),
        "betti_before": betti_before,
        "betti_after": [int(b) for b in sc2.betti_numbers()],
        "manifold_after": bool(sc2.is_manifold),
        "orientable_after": bool(sc2.is_orientable),
        "closed_after": bool(sc2.is_closed),
        "fill_holes": fill_holes,
        "keep_components": keep,
        "library": ", ".join(libs),
    }
    return V2, F2.astype(np.int64), report

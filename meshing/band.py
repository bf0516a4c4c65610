r"""The tetrahedral band around a level set (report Section 2.2), with its topology check.

The implicit decomposition works on a tet mesh :math:`\mathcal{M}` around the level set
:math:`S_\ell = \{\phi = \ell\}` that must be **homotopy-equivalent** to :math:`S_\ell`, so that
both have :math:`2g` harmonic fields. :func:`tet_band` builds such a band from a function,
:func:`band_from_arrays` takes a user's tet mesh and vertex values; both run the marching tets
(:func:`meshing.marching.marching_tets`) and check, through ``dec`` and gudhi:

* :math:`\mathcal{M}^0` (the marching-tets mesh) is a closed orientable 2-manifold with Betti
  numbers :math:`[b_0, 2g, b_0]`;
* the band has Betti numbers :math:`[b_0, 2g, b_0, 0]` (those of :math:`S_\ell`) and
  :math:`\chi(\mathcal{M}) = \chi(S_\ell) = 2b_0 - 2g`;
* the band's boundary is two copies of :math:`S_\ell`: Betti numbers
  :math:`[2b_0, 4g, 2b_0]`, :math:`\chi(\partial\mathcal{M}) = 2\chi(S_\ell)`;
* if the shape declares a genus, :math:`g` equals it.

Any difference raises :class:`dec.TopologyError` saying which numbers differ and what to change.

**Band selection** (:func:`tet_band`). A background Kuhn grid (6 tets per cube, the split of
:func:`dec.primitives.kuhn_grid`) of cubic cells covers the box. The band is the set of
*crossing* tets (a vertex with ``value >= level`` and one with ``value < level``), plus, when
``width`` is given, the tets whose four values lie within ``width`` of the level, grown by
``rings`` rings of tets sharing a vertex (default ``rings=0``). Why the crossing tets: each of
them is the join of its positive and negative faces, cut once along every join segment by the
level set, so their union is the double mapping cylinder of ``C+ <- S -> C-`` (``C+-`` the
positive/negative faces) and is homotopy-equivalent to ``S`` as soon as both one-sided layers
are, i.e. as soon as the grid resolves the shape. It is the thinnest band (at most one tet,
``sqrt(3)`` cells, on each side of ``S``), so it is also the one that stays clear of the holes
and tubes of thin handles longest. Measured on the built-in shapes (every resolution in the
ranges): the crossing tets give the right topology for the torus from 14 to 79 cubes along the
longest side, for genus2 from 20 to 95, for the wireframe from 17 to 63 (16 fails); one extra
ring (the closed star, about twice as thick) needs 30 for the torus and 42 for the wireframe.
Only cubes near the level set are tetrahedralised, so the cost is proportional to the band,
not to the box.

**Snapping.** A grid value within ``tau = snap * spacing * G`` of the level (``G`` the median
:math:`|\nabla\phi|` estimated on the grid edges that cross the level, so ``tau`` is
``snap * spacing`` for a signed distance) is moved to ``level + tau`` (off the level, on the
positive side). Every crossing then happens at parameter ``t >= ~tau / (tau + G h_e)`` from the
grid vertex along its edge, so no level-set vertex lies on (or within ``~snap`` edge lengths of)
a grid vertex, and no triangle degenerates to the zero-area or area-1e-11 slivers a value
exactly (or nearly) at the level produces. With the default ``snap = 1e-2`` the level set moves
by at most ``2e-2`` cells, far below the :math:`O(h^2)` error of the piecewise-linear
interpolation at the resolutions used; the smallest triangle is 1e-4 to 4e-4 of the mean area
on the built-in shapes (0 without snapping when values are exactly at the level).

**Sampling.** With a Lipschitz bound on :math:`\phi` (:attr:`meshing.shapes.Shape.lipschitz`:
1 for exact SDFs), the grid is sampled only on the blocks of ``BLOCK**3`` cubes that can
contain the level set; the result is identical to full sampling (see :func:`_sample_grid`).

**The box.** ``resolution`` cubes span the longest side of ``bounds``; the other sides get the
whole number of cubes of the same size that covers them (the box grows symmetrically to fit).
The box is *not* padded automatically: if the level set reaches the box (``phi - level``
changes sign on its faces), :func:`tet_band` raises a ``ValueError`` naming the faces and
suggesting larger bounds. A band cut by the box a few cells away from the level set is allowed
(the topology check decides).

**Betti numbers.** ``betti="gudhi"`` computes them with gudhi (:meth:`dec.SimplicialComplex.
betti_numbers`, field Z/2); ``betti="duality"`` uses exact identities for a compact
3-manifold :math:`\mathcal{M}\subset\mathbb{R}^3` whose boundary is a closed surface:
:math:`b_3 = 0`, :math:`b_2 = b_0(\partial\mathcal{M}) - b_0(\mathcal{M})` (Alexander duality: each
boundary surface separates space), :math:`b_1 = b_0 + b_2 - \chi`, and
:math:`[b_0, 2b_0 - \chi, b_0]` for closed orientable surfaces; it falls back to gudhi
whenever these hypotheses fail. ``betti="auto"`` (default) uses gudhi up to
:data:`GUDHI_MAX_TETS` tetrahedra and duality above (gudhi needs ~7 s at 1e6 tets); the tests
check that both agree.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from dec._validate import as_int, as_real
from dec.complex import SimplicialComplex
from dec.errors import TopologyError
from dec.geometry import ROUNDOFF_RTOL, tet_interpolant_gradients, tet_signed_volumes
from dec.pages import small_pages
from dec.primitives import kuhn_grid
from meshing import memory as mem
from meshing.marching import LevelSetMesh, _check_inputs, marching_tets

__all__ = ["GUDHI_MAX_TETS", "SNAP", "Band", "band_from_arrays", "tet_band"]

SNAP = 1e-2
"""Default relative snapping tolerance (in grid spacings, scaled by the typical gradient)."""

GUDHI_MAX_TETS = 300_000
"""Above this many band tets, ``betti="auto"`` uses the duality formulas instead of gudhi."""

DEFAULT_RESOLUTION = 32
"""Resolution of :func:`tet_band` for a plain callable (a Shape carries its own)."""

MAX_RESOLUTION = 2048
_SLAB = 1 << 20          # grid points evaluated per call of phi
# relative slack of the narrow-band test |phi(c) - level| <= L R (1 + _LIPSCHITZ_SLACK): keeps
# a block whose bound is met with equality up to round-off
_LIPSCHITZ_SLACK = 1e-9
# a box side within this many cubes of a whole number of cubes gets that number (round-off of
# size / h must not add a cube)
_CELL_ROUNDING = 1e-9


# =============================================================================== helpers
_int_arg = as_int
_real_arg = as_real


def _snap_arg(snap) -> float:
    if snap is True:
        return SNAP
    if snap is False or snap is None:
        return 0.0
    eps = _real_arg("snap", snap, positive=True, allow_zero=True)
    if eps >= 0.5:
        raise ValueError(f"snap is a fraction of the grid spacing and must be < 0.5, got {snap}")
    return eps


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _fmt_box(lo, hi) -> str:
    return ("[[" + ", ".join(_fmt(v) for v in lo) + "], [" + ", ".join(_fmt(v) for v in hi)
            + "]]")


def _crossing(pos_t: np.ndarray) -> np.ndarray:
    """Rows (tets) that have both a positive and a negative vertex."""
    return pos_t.any(axis=1) & ~pos_t.all(axis=1)


def _sorted_unique_count(keys: np.ndarray) -> int:
    if keys.size == 0:
        return 0
    k = np.sort(keys)
    return int(np.count_nonzero(k[1:] != k[:-1])) + 1


def _row_keys(S: np.ndarray, n: int) -> np.ndarray:
    """Integer key of each row of S (labels < n); None if the keys could overflow."""
    if float(n) ** S.shape[1] >= 2.0 ** 62:               # pragma: no cover - huge meshes
        return None
    key = S[:, 0].astype(np.int64)
    for j in range(1, S.shape[1]):
        key = key * n + S[:, j]
    return key


def _sort3(F: np.ndarray) -> np.ndarray:
    """Rows of an ``(m, 3)`` integer array sorted, by min/max (same as ``np.sort(F, 1)``)."""
    a, b, c = F[:, 0], F[:, 1], F[:, 2]
    lo = np.minimum(np.minimum(a, b), c)
    hi = np.maximum(np.maximum(a, b), c)
    return np.stack([lo, a + b + c - lo - hi, hi], axis=1)


def _tet_counts(T: np.ndarray) -> tuple[tuple[int, int, int, int], np.ndarray]:
    """Simplex counts of the closure of T and its boundary triangles (induced orientation).

    Numpy only (sorting integer keys); for positive tets the boundary triangles' normals point
    out of the band.
    """
    n = int(T.max()) + 1
    mark = np.zeros(n, dtype=bool)
    mark[T.ravel()] = True
    nv = int(np.count_nonzero(mark))
    # rows sorted by min/max (a sort along a short axis is several times slower)
    ea, eb = T[:, [0, 0, 0, 1, 1, 2]].ravel(), T[:, [1, 2, 3, 2, 3, 3]].ravel()
    E = np.stack([np.minimum(ea, eb), np.maximum(ea, eb)], axis=1)
    del ea, eb
    ek = _row_keys(E, n)
    ne = _sorted_unique_count(ek) if ek is not None else len(np.unique(E, axis=0))
    loc = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])
    Fo = T[:, loc].reshape(-1, 3)
    fk = _row_keys(_sort3(Fo), n)
    if fk is None:                                        # pragma: no cover - huge meshes
        _, fk = np.unique(_sort3(Fo), axis=0, return_inverse=True)
        fk = fk.reshape(-1)
    order = np.argsort(fk, kind="stable")
    sk = fk[order]
    new = np.ones(len(sk), dtype=bool)
    new[1:] = sk[1:] != sk[:-1]
    nf = int(np.count_nonzero(new))
    last = np.ones(len(sk), dtype=bool)
    last[:-1] = sk[1:] != sk[:-1]
    single = new & last
    bfaces = Fo[np.sort(order[single])]
    return (nv, ne, nf, len(T)), bfaces


def _closed_surface_fast(F: np.ndarray) -> tuple[bool, int, int]:
    """Exact test that F is a closed, consistently oriented 2-manifold without pinch vertices.

    Every directed edge must occur once and its reverse once (closed, consistently oriented,
    two triangles per edge), and the corners around each vertex must form one cycle (the
    triangles around a vertex connected through shared edges). Returns (ok, b0, chi).
    """
    import scipy.sparse as sp
    from scipy.sparse import csgraph

    m = len(F)
    if m == 0:
        return False, 0, 0
    n = int(F.max()) + 1
    mark = np.zeros(n, dtype=bool)
    mark[F.ravel()] = True
    nv = int(np.count_nonzero(mark))
    a = F.ravel()                                          # corner 3 f + i sits at vertex a
    b = F[:, [1, 2, 0]].ravel()                            # half-edge a -> b in face f
    # each directed edge once and its reverse once <=> every undirected edge key occurs
    # exactly twice, in opposite directions; then the twins are neighbours in the sorted
    # order (one sort, no search)
    if (3 * m) % 2:
        return False, 0, 0
    ukey = np.minimum(a, b) * n + np.maximum(a, b)
    order = np.argsort(ukey)
    su = ukey[order]
    if not (np.array_equal(su[0::2], su[1::2]) and np.all(su[1:-1:2] != su[2::2])):
        return False, 0, 0
    fwd = (a < b)[order]
    if np.any(fwd[0::2] == fwd[1::2]):
        return False, 0, 0
    twin = np.empty(3 * m, dtype=np.int64)                 # half-edge b -> a, corner at b
    twin[order[0::2]] = order[1::2]
    twin[order[1::2]] = order[0::2]
    # the corner at a in the twin's face: the twin starts at b, its next corner is at a
    face_t = twin // 3
    corner_a_in_twin = 3 * face_t + (twin % 3 + 1) % 3
    hc = np.arange(3 * m)
    G = sp.csr_matrix((np.ones(3 * m, dtype=np.int8), (hc, corner_a_in_twin)),
                      shape=(3 * m, 3 * m))
    ncyc = csgraph.connected_components(G, directed=False)[0]
    if ncyc != nv:
        return False, 0, 0
    ne = 3 * m // 2
    chi = nv - ne + m
    Ev = sp.csr_matrix((np.ones(3 * m, dtype=np.int8), (a, b)), shape=(n, n))
    b0 = csgraph.connected_components(Ev, directed=False)[0] - (n - nv)
    return True, int(b0), int(chi)


def _surface_topology(F: np.ndarray, method: str, sc_factory) -> tuple[list[int], bool, int,
                                                                      list[str]]:
    """Betti numbers, closed-orientable-manifold flag, chi and the reasons it is not one."""
    ok, b0, chi = _closed_surface_fast(F)
    if ok and method == "duality":
        return [b0, 2 * b0 - chi, b0], True, chi, []
    sc = sc_factory()
    chi = sc.euler_characteristic()
    why: list[str] = []
    if not ok:
        if not sc.is_closed:
            why.append(f"it has {sc.n_boundary_components()} boundary loop(s)"
                       if sc.is_pure else "it is not pure")
        if not sc.is_manifold:
            why.append("it is not a manifold")
        elif not sc.is_orientable:
            why.append("it is not orientable")
        ok = not why
    return sc.betti_numbers(2), ok, chi, why


# =============================================================================== the band
@dataclass(frozen=True, eq=False)
class Band:
    r"""A tetrahedral band around a level set, with its level-set mesh and topology.

    Built by :func:`tet_band` or :func:`band_from_arrays`; arrays are read-only.

    Attributes
    ----------
    V : (n, 3) float64
        Band vertices (only those referenced by ``T``).
    T : (k, 4) int64
        Tetrahedra, all positively oriented (``det[b - a, c - a, d - a] > 0``).
    values : (n,) float64
        :math:`\phi` at ``V`` after snapping.
    level : float
    spacing : float
        Grid spacing (cube side) for :func:`tet_band`; the median edge length for
        :func:`band_from_arrays`.
    surface : LevelSetMesh
        The marching-tets level set of ``values`` on ``(V, T)``.
    source_index : (n,) int64
        For each vertex, its flat index in the background grid (C order, :func:`tet_band`) or
        its row in the user's ``V`` (:func:`band_from_arrays`).
    expected_genus : int or None
        Genus declared by the shape (or the ``genus`` argument), checked.
    n_snapped : int
        Number of vertex values moved off the level (see the module docstring).
    snap_tolerance : float
        ``tau``: the values within ``tau`` of the level were set to ``level + tau``.
    params : dict
        How the band was made (``origin``, ``resolution``, ``bounds``, ``rings``, ``width``,
        ``betti``, ``name``), used in error messages and :meth:`summary`.
    timings : dict
        Seconds per stage (``sample``, ``band``, ``march``, ``topology``).
    """

    V: np.ndarray
    T: np.ndarray
    values: np.ndarray
    level: float
    spacing: float
    surface: LevelSetMesh
    source_index: np.ndarray
    expected_genus: int | None = None
    n_snapped: int = 0
    snap_tolerance: float = 0.0
    params: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("V", "T", "values", "source_index"):
            getattr(self, name).setflags(write=False)

    # ------------------------------------------------------------------ shortcuts
    @property
    def V0(self) -> np.ndarray:
        """Level-set vertices (``surface.V0``)."""
        return self.surface.V0

    @property
    def F0(self) -> np.ndarray:
        """Level-set triangles, normals towards increasing values (``surface.F0``)."""
        return self.surface.F0

    @property
    def B_V(self):
        """Vertex interpolation matrix :math:`B_\\mathcal{V}`, ``(n0, n)`` (``surface.B_V``)."""
        return self.surface.B_V

    @property
    def B_F(self):
        """Corner interpolation matrix :math:`B_\\mathcal{F}`, ``(e0, 4k)`` (``surface.B_F``)."""
        return self.surface.B_F

    @property
    def n_tets(self) -> int:
        return len(self.T)

    @cached_property
    def complex(self) -> SimplicialComplex:
        """The band as a :class:`dec.SimplicialComplex` (``points=V``; row ``i`` of ``T`` is
        tet ``i``)."""
        return SimplicialComplex(self.T, points=self.V)

    @cached_property
    def grad_phi(self) -> np.ndarray:
        """``(k, 3)`` gradient of the P1 interpolant of :attr:`values` in each tet (read-only)."""
        g = tet_interpolant_gradients(self.V, self.T, self.values)
        g.setflags(write=False)
        return g

    # ------------------------------------------------------------------ topology
    @cached_property
    def topology(self) -> dict:
        r"""Topology of the band, its boundary and the level-set mesh, and the verdict.

        Keys: ``band_betti``, ``surface_betti``, ``boundary_betti``, ``genus`` (of
        :math:`\mathcal{M}^0`, None if it is not a closed orientable surface),
        ``expected_genus``, ``chi_band``, ``chi_surface``, ``chi_boundary``, ``tets``,
        ``vertices``, ``surface_faces``, ``method`` (``"gudhi"`` or ``"duality"``),
        ``problems`` (list of what differs) and ``passed``.
        """
        t0 = time.perf_counter()
        out = _topology(self)
        self.timings["topology"] = time.perf_counter() - t0
        return out

    def check_topology(self) -> dict:
        """Return :attr:`topology`; raise :class:`dec.TopologyError` if the check failed,
        saying what differs and what to change."""
        top = self.topology
        if not top["passed"]:
            raise TopologyError(self._failure_message(top))
        return top

    def _failure_message(self, top: dict) -> str:
        p = self.params
        what = "; ".join(top["problems"])
        if p.get("origin") == "grid":
            res = p["resolution"]
            advice = (f"use a finer grid (e.g. resolution={2 * res} instead of {res}), so that a "
                      "cell is small against the thinnest tube and the narrowest hole of the "
                      f"shape; or change the band (now rings={p['rings']}, width={p['width']}): "
                      "rings=0 and no width (the crossing tets) is the thinnest band and the "
                      "least likely to fill holes, each ring or a width thickens it by about a "
                      "cell on each side")
        else:
            advice = ("refine the tet mesh around the level set, or select a band from it "
                      "(band_from_arrays(..., rings=0) keeps the crossing tets): the mesh must "
                      "be homotopy-equivalent to the level set, e.g. a shell around it, not a "
                      "solid")
        return (f"the band ({top['tets']} tets, {top['vertices']} vertices) is not "
                f"homotopy-equivalent to the level set phi = {_fmt(self.level)}: {what}. "
                f"To fix: {advice}.")

    def summary(self) -> dict:
        """Sizes, parameters, mesh quality, timings and topology as a plain dict."""
        top = self.topology
        return {
            "name": self.params.get("name"),
            "origin": self.params.get("origin"),
            "level": self.level,
            "spacing": self.spacing,
            "resolution": self.params.get("resolution"),
            "bounds": self.params.get("bounds"),
            "rings": self.params.get("rings"),
            "width": self.params.get("width"),
            "tets": len(self.T),
            "vertices": len(self.V),
            "surface_vertices": len(self.V0),
            "surface_faces": len(self.F0),
            "n_snapped": self.n_snapped,
            "snap_tolerance": self.snap_tolerance,
            "n_degenerate": self.surface.n_degenerate,
            "min_area_ratio": self.surface.min_area_ratio,
            "genus": top["genus"],
            "expected_genus": top["expected_genus"],
            "band_betti": top["band_betti"],
            "surface_betti": top["surface_betti"],
            "boundary_betti": top["boundary_betti"],
            "passed": top["passed"],
            "timings": dict(self.timings),
        }

    def __repr__(self) -> str:
        return (f"Band({self.params.get('name')!r}, tets={len(self.T)}, vertices={len(self.V)}, "
                f"surface_faces={len(self.F0)}, spacing={self.spacing:.4g})")


def _topology(band: Band) -> dict:
    method = band.params.get("betti", "auto")
    if method == "auto":
        method = "gudhi" if len(band.T) <= GUDHI_MAX_TETS else "duality"
    problems: list[str] = []

    # ---- the level-set mesh M0
    F0 = np.asarray(band.F0)
    surface_betti, good0, chi0, why = _surface_topology(F0, method, band.surface.complex)
    if not good0:
        problems.append("the level-set mesh M0 is not a closed orientable surface ("
                        + ", ".join(why) + ")")
    b0, b1, b2 = surface_betti
    genus = b1 // 2 if good0 and b1 % 2 == 0 and b2 == b0 else None
    if good0 and genus is None:
        problems.append(f"the level-set mesh M0 has Betti numbers {surface_betti}, not those "
                        "of a closed orientable surface [b0, 2g, b0]")

    # ---- the band and its boundary
    T = np.asarray(band.T)
    (nv, ne, nf, nt), bfaces = _tet_counts(T)
    chi_band = nv - ne + nf - nt
    if len(bfaces) == 0:                                   # pragma: no cover - finite band
        boundary_betti, bgood, chi_boundary = [0, 0, 0], False, 0
    else:
        boundary_betti, bgood, chi_boundary, _ = _surface_topology(
            bfaces, method, lambda: SimplicialComplex(bfaces))
    used_method = method
    if method == "duality" and bgood:
        c0 = _components(T, len(band.V))
        bb2 = boundary_betti[0] - c0
        band_betti = [c0, c0 + bb2 - chi_band, bb2, 0]
    else:
        used_method = "gudhi"
        band_betti = band.complex.betti_numbers(2)
        if method == "duality":
            boundary_betti = SimplicialComplex(bfaces).betti_numbers(2)

    expected_band = list(surface_betti) + [0]
    if band_betti != expected_band:
        problems.append(f"band Betti numbers {band_betti} differ from those of the level set "
                        f"{list(surface_betti)} (expected {expected_band})")
    expected_boundary = [2 * b0, 2 * b1, 2 * b2]
    if boundary_betti != expected_boundary:
        problems.append(f"the band's boundary has Betti numbers {boundary_betti}, not those of "
                        f"two copies of the level set {expected_boundary}")
    if chi_boundary != 2 * chi0:
        problems.append(f"chi(boundary) = {chi_boundary} differs from 2 chi(S0) = {2 * chi0}")
    if chi_band != chi0:
        problems.append(f"chi(band) = {chi_band} differs from chi(S0) = {chi0}")
    eg = band.expected_genus
    if eg is not None and genus is not None and genus != eg:
        problems.append(f"the level set has genus {genus} but the shape declares genus {eg}")
    return {
        "band_betti": band_betti,
        "surface_betti": list(surface_betti),
        "boundary_betti": list(boundary_betti),
        "genus": genus,
        "expected_genus": eg,
        "chi_band": chi_band,
        "chi_surface": chi0,
        "chi_boundary": chi_boundary,
        "tets": nt,
        "vertices": nv,
        "surface_faces": len(F0),
        "method": used_method,
        "problems": problems,
        "passed": not problems,
    }


def _components(T: np.ndarray, n: int) -> int:
    import scipy.sparse as sp
    from scipy.sparse import csgraph

    rows = np.repeat(T[:, 0], 3)
    cols = T[:, 1:].ravel()
    A = sp.csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n, n))
    return int(csgraph.connected_components(A, directed=False)[0])


# =============================================================================== snapping
def _snap(values: np.ndarray, level: float, spacing: float, grad_scale: float,
          eps: float) -> tuple[np.ndarray, int, float]:
    """Move values within tau = eps * spacing * grad_scale of the level to level + tau."""
    if eps <= 0:
        return values, 0, 0.0
    tau = eps * spacing * grad_scale
    if not tau > 0 or level + tau == level:               # zero gradient or tau below round-off
        tau = max(abs(level), 1.0) * 8 * np.finfo(np.float64).eps if not tau > 0 else tau
        tau = max(tau, abs(np.nextafter(level, np.inf) - level))
    near = np.abs(values - level) < tau
    n = int(np.count_nonzero(near))
    if n:
        values = values.copy()
        values[near] = level + tau
    return values, n, float(tau)


def _grid_gradient_scale(vals: np.ndarray, pos: np.ndarray, step: np.ndarray) -> float:
    """Median |finite difference| / step over the axis-aligned grid edges crossing the level."""
    samples = []
    for a in range(3):
        lo_sl = [slice(None)] * 3
        hi_sl = [slice(None)] * 3
        lo_sl[a], hi_sl[a] = slice(0, -1), slice(1, None)
        lo_sl, hi_sl = tuple(lo_sl), tuple(hi_sl)
        idx = np.nonzero(pos[lo_sl] != pos[hi_sl])
        samples.append(np.abs(vals[hi_sl][idx] - vals[lo_sl][idx]) / step[a])
    s = np.concatenate(samples)
    return float(np.median(s)) if s.size else 0.0


# =============================================================================== grid band
def _corner_or(mask: np.ndarray) -> np.ndarray:
    """(nx, ny, nz) cube mask: any of the 8 corners of the cube set in the vertex mask."""
    out = np.zeros(tuple(np.array(mask.shape) - 1), dtype=bool)
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                out |= mask[dx:mask.shape[0] - 1 + dx, dy:mask.shape[1] - 1 + dy,
                            dz:mask.shape[2] - 1 + dz]
    return out


def _corner_and(mask: np.ndarray) -> np.ndarray:
    return ~_corner_or(~mask)


def _cell_to_vertex_or(cells: np.ndarray) -> np.ndarray:
    """Vertex mask: any of the (up to 8) cubes around the vertex set in the cube mask."""
    out = np.zeros(tuple(np.array(cells.shape) + 1), dtype=bool)
    nx, ny, nz = cells.shape
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                out[dx:nx + dx, dy:ny + dy, dz:nz + dz] |= cells
    return out


def _dilate(mask: np.ndarray) -> np.ndarray:
    """Cells with any of their 26 neighbours (or themselves) set."""
    p = np.pad(mask, 1)
    out = np.zeros_like(mask)
    nx, ny, nz = mask.shape
    for dx in range(3):
        for dy in range(3):
            for dz in range(3):
                out |= p[dx:nx + dx, dy:ny + dy, dz:nz + dz]
    return out


_KUHN_TEMPLATE: tuple[np.ndarray, np.ndarray] | None = None


def _kuhn_template() -> tuple[np.ndarray, np.ndarray]:
    """Corner offsets (8, 3) and the 6 tets (6, 4) of one cube, from dec.primitives.kuhn_grid.

    Every cube of the background grid is split like this one, so the band's tets are exactly
    those of ``kuhn_grid(cells, lo, hi)`` (same split, same positive orientation).
    """
    global _KUHN_TEMPLATE
    if _KUHN_TEMPLATE is None:
        V1, T1 = kuhn_grid((1, 1, 1))
        _KUHN_TEMPLATE = (np.rint(V1).astype(np.int64), np.asarray(T1, dtype=np.int64))
    return _KUHN_TEMPLATE


def _cube_tets(cube_mask: np.ndarray) -> np.ndarray:
    """Kuhn tets of the selected cubes as (6 * cubes, 4) flat indices of grid vertices (C
    order), cube by cube in C order."""
    off, T1 = _kuhn_template()
    nv = np.array(cube_mask.shape) + 1
    strides = np.array([nv[1] * nv[2], nv[2], 1], dtype=np.int64)
    corner = off @ strides                                # (8,) flat offsets of the corners
    cubes = np.nonzero(cube_mask.ravel())[0]
    ci = np.unravel_index(cubes, cube_mask.shape)
    base = ci[0] * strides[0] + ci[1] * strides[1] + ci[2]
    return (base[:, None, None] + corner[T1][None]).reshape(-1, 4)


def _select_grid_band(vals: np.ndarray, pos: np.ndarray, level: float, rings: int,
                      width: float | None) -> np.ndarray:
    """Band tets (flat grid vertex indices): crossing (+ width) tets grown by ``rings``."""
    cand = _corner_or(pos) & ~_corner_and(pos)            # mixed cubes
    near = None
    if width is not None:
        near = np.abs(vals - level) < width
        cand = cand | _corner_or(near)
    Tg = _cube_tets(cand)
    pos_f = pos.ravel()
    seed = _crossing(pos_f[Tg])
    if near is not None:
        seed |= near.ravel()[Tg].all(axis=1)
    Tg = Tg[seed]
    for _ in range(rings):
        X = np.zeros(vals.size, dtype=bool)
        X[Tg.ravel()] = True
        Tall = _cube_tets(_corner_or(X.reshape(vals.shape)))
        Tg = Tall[X[Tall].any(axis=1)]
    return Tg


def _eval_phi(phi, P: np.ndarray) -> np.ndarray:
    """phi at the points P, checked: one finite real value per point."""
    out = np.empty(len(P))
    for s in range(0, len(P), _SLAB):
        part = P[s:s + _SLAB]
        v = np.asarray(phi(part))
        if v.shape != (len(part),):
            if v.shape == (len(part), 1):
                v = v[:, 0]
            else:
                raise ValueError(f"phi must return one value per point, shape ({len(part)},) "
                                 f"for {len(part)} points, got shape {v.shape}")
        if v.dtype == bool or not (np.issubdtype(v.dtype, np.floating)
                                   or np.issubdtype(v.dtype, np.integer)):
            raise ValueError(f"phi must return real numbers, got dtype {v.dtype}")
        bad = ~np.isfinite(v)
        if bad.any():
            r = int(np.nonzero(bad)[0][0])
            raise ValueError(f"phi returned {v[r]} at the point {part[r].tolist()} "
                             f"({int(bad.sum())} non-finite value(s) among {len(part)} grid "
                             "points); phi must be finite on the whole box (change bounds or "
                             "fix phi)")
        out[s:s + len(part)] = v
    return out


def _grid_points(flat: np.ndarray, lo: np.ndarray, step: np.ndarray, nv) -> np.ndarray:
    gi = np.unravel_index(flat, tuple(nv))
    return np.column_stack([lo[a] + gi[a] * step[a] for a in range(3)])


BLOCK = 4
"""Side, in cubes, of the blocks that narrow-band sampling keeps or skips."""


def _sample_grid(phi, lo: np.ndarray, step: np.ndarray, cells: np.ndarray, level: float,
                 lipschitz, margin: float, rings: int) -> tuple[np.ndarray, int]:
    """phi at the grid vertices ``lo + (i, j, k) * step`` (array of shape ``cells + 1``).

    Without a Lipschitz bound every vertex is evaluated. With one, phi is first evaluated at
    the centres ``c`` of blocks of ``BLOCK**3`` cubes; a block is skipped when
    ``|phi(c) - level| > L(c, R) R + margin`` (``R`` its half-diagonal), which proves that phi
    differs from the level, with a constant sign, on the closed block. Kept blocks are dilated
    by ``rings`` blocks and all their vertices evaluated; the skipped vertices get the value at
    their block's centre (same sign, farther than ``margin`` from the level), so signs, crossing
    tets and the band are exactly those of full sampling. Returns the values and the number of
    evaluations.
    """
    nv = cells + 1
    if lipschitz is None:
        idx = np.arange(int(np.prod(nv)))
        return _eval_phi(phi, _grid_points(idx, lo, step, nv)).reshape(tuple(nv)), len(idx)
    nb = -(-cells // BLOCK)
    bidx = np.arange(int(np.prod(nb)))
    bi = np.unravel_index(bidx, tuple(nb))
    centers = np.column_stack([lo[a] + (bi[a] + 0.5) * BLOCK * step[a] for a in range(3)])
    pc = _eval_phi(phi, centers)
    R = 0.5 * BLOCK * float(np.linalg.norm(step))
    L = lipschitz(centers, R) if callable(lipschitz) else lipschitz
    L = np.broadcast_to(np.asarray(L, dtype=np.float64), pc.shape)
    keep = (np.abs(pc - level) <= L * R * (1 + _LIPSCHITZ_SLACK) + margin).reshape(tuple(nb))
    for _ in range(rings):
        keep = _dilate(keep)
    pcg = pc.reshape(tuple(nb))
    ax = [np.minimum(np.arange(nv[a]) // BLOCK, nb[a] - 1) for a in range(3)]
    vals = pcg[np.ix_(ax[0], ax[1], ax[2])]              # block-centre values everywhere
    cell_keep = keep[np.ix_(*[np.arange(cells[a]) // BLOCK for a in range(3)])]
    need = np.nonzero(_cell_to_vertex_or(cell_keep).ravel())[0]
    vals.reshape(-1)[need] = _eval_phi(phi, _grid_points(need, lo, step, nv))
    return vals, len(need) + len(pc)


def _check_box(vals: np.ndarray, level: float, lo: np.ndarray, hi: np.ndarray) -> None:
    vmin, vmax = float(vals.min()), float(vals.max())
    if not (vmax >= level > vmin):
        raise ValueError(f"the level set phi = {_fmt(level)} does not cross the box "
                         f"{_fmt_box(lo, hi)}: phi ranges over [{_fmt(vmin)}, {_fmt(vmax)}] on "
                         "the grid; choose a level in that range, or a box (bounds) that "
                         "contains the surface")
    faces = {"x = xmin": vals[0], "x = xmax": vals[-1], "y = ymin": vals[:, 0],
             "y = ymax": vals[:, -1], "z = zmin": vals[:, :, 0], "z = zmax": vals[:, :, -1]}
    pos = {k: v >= level for k, v in faces.items()}
    n_pos = sum(int(p.sum()) for p in pos.values())
    n_all = sum(p.size for p in pos.values())
    if 0 < n_pos < n_all:
        outside = n_pos * 2 >= n_all                      # majority sign on the box faces
        touched = [k for k, p in pos.items() if (~p if outside else p).any()]
        size = hi - lo
        glo, ghi = lo.copy(), hi.copy()
        for k in touched:
            a = "xyz".index(k[0])
            if k.endswith("min"):
                glo[a] -= 0.25 * size[a]
            else:
                ghi[a] += 0.25 * size[a]
        raise ValueError(f"the level set phi = {_fmt(level)} reaches the boundary of the box "
                         f"{_fmt_box(lo, hi)} (phi - level changes sign on its face(s) "
                         f"{', '.join(touched)}), so its mesh would be open; tet_band does not "
                         f"pad the box: enlarge bounds, e.g. bounds={_fmt_box(glo, ghi)}")


def tet_band(phi, resolution: int | None = None, bounds=None, level: float = 0.0,
             width: float | None = None, rings: int = 0, *, snap: float | bool = SNAP,
             genus: int | None = None, check: bool = True, betti: str = "auto",
             lipschitz=None, narrow: bool = True, max_memory=None) -> Band:
    r"""Tetrahedral band around the level set :math:`\{\phi = \ell\}` on a Kuhn grid, checked.

    Parameters
    ----------
    phi : Shape or callable
        Vectorised function ``(n, 3) -> (n,)``. A :class:`meshing.shapes.Shape` supplies the
        default ``bounds``, ``resolution`` and the expected genus.
    resolution : int, optional
        Number of cubes along the longest side of the box (2 to 2048). Default: the shape's
        suggested resolution (sphere 24, torus 32, genus2 48, wireframe 40 with their default
        parameters, scaled with the thinnest feature otherwise), else 32.
    bounds : (2, 3) array, optional
        Box ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``; default ``phi.bounds`` for a Shape,
        required for a plain callable. Grown symmetrically to a whole number of cubes.
    level : float, default 0.0
    width : float, optional
        Also include the tets whose four values are within ``width`` of the level (in units of
        phi; a distance for a signed distance function), before the rings are added.
    rings : int, default 0
        Rings of tets (sharing a vertex) added around the crossing tets (see the module
        docstring; 0: the crossing tets only, the most robust band).
    snap : float or bool, default 1e-2
        Relative snapping tolerance (``True``: the default, ``False`` or 0: no snapping).
    genus : int, optional
        Expected genus (overrides the shape's).
    check : bool, default True
        Run :meth:`Band.check_topology` (raise on a topology mismatch). With False the topology
        is computed only when :attr:`Band.topology` is first read.
    betti : {"auto", "gudhi", "duality"}
        How the band's Betti numbers are computed (module docstring).
    lipschitz : float or callable, optional
        Bound on :math:`|\nabla\phi|` (see :attr:`meshing.shapes.Shape.lipschitz`; default the
        shape's). When known, phi is evaluated only on the blocks of the grid that can contain
        the level set (the result is the same as with full sampling, see the module docstring).
    narrow : bool, default True
        Use that narrow-band sampling when a Lipschitz bound is known (False: evaluate phi at
        every grid vertex).
    max_memory : int or str, optional
        Memory budget in bytes (or ``"8G"``, ``"500M"``); default: the memory available now.
        Before anything is allocated, the band's peak memory is estimated
        (:mod:`meshing.memory`: grid vertices and band tets, the latter extrapolated from a
        probe band at resolution 32) and a request above the budget is refused with the
        estimate and the largest resolution that fits. ``float("inf")`` disables the guard.

    Returns
    -------
    Band

    Raises
    ------
    ValueError
        Non-callable ``phi``, bad ``resolution``/``bounds``/``level``/``rings``/``width``, NaN or
        inf returned by ``phi`` (naming the point), a level set absent from the box or reaching
        its boundary.
    meshing.memory.MemoryBudgetError
        (a ValueError) The estimated memory exceeds ``max_memory``.
    dec.TopologyError
        The band, its boundary or the level-set mesh have the wrong topology (the message says
        which numbers differ and what to change).
    """
    # a band at 1e6 tets is some 1.5 GB of new arrays: made with small pages (dec.pages:
    # NumPy's huge-page advice makes the kernel compact memory on their first touch)
    with small_pages():
        return _tet_band(phi, resolution, bounds, level, width, rings, snap=snap, genus=genus,
                         check=check, betti=betti, lipschitz=lipschitz, narrow=narrow,
                         max_memory=max_memory)


def _tet_band(phi, resolution, bounds, level, width, rings, *, snap, genus, check, betti,
              lipschitz, narrow, max_memory) -> Band:
    """:func:`tet_band` (its arguments as given)."""
    from meshing.shapes import Shape

    t0 = time.perf_counter()
    if not callable(phi):
        raise ValueError(f"phi must be callable (a Shape or a function (n, 3) -> (n,)), got "
                         f"{type(phi).__name__}")
    is_shape = isinstance(phi, Shape)
    if resolution is None:
        resolution = phi.resolution if is_shape else DEFAULT_RESOLUTION
    resolution = _int_arg("resolution", resolution, 2, MAX_RESOLUTION)
    if bounds is None:
        if not is_shape:
            raise ValueError("bounds is required when phi is a plain function: pass "
                             "bounds=[[xmin, ymin, zmin], [xmax, ymax, zmax]] (a box containing "
                             "the level set with a margin), or use a meshing.shapes.Shape")
        bounds = phi.bounds
    try:
        b = np.array(bounds, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"bounds must be a (2, 3) array of numbers, got {bounds!r}") from None
    if b.shape != (2, 3) or not np.isfinite(b).all() or np.any(b[0] >= b[1]):
        raise ValueError(f"bounds must be a finite (2, 3) array [[xmin, ymin, zmin], [xmax, "
                         f"ymax, zmax]] with min < max, got {np.asarray(bounds).tolist()}")
    level = _real_arg("level", level)
    rings = _int_arg("rings", rings, 0, 50)
    if width is not None:
        width = _real_arg("width", width, positive=True)
    eps = _snap_arg(snap)
    if betti not in ("auto", "gudhi", "duality"):
        raise ValueError(f"betti must be 'auto', 'gudhi' or 'duality', got {betti!r}")
    if genus is None and is_shape:
        genus = phi.genus
    elif genus is not None:
        genus = _int_arg("genus", genus, 0)

    # ---- grid of cubic cells
    size = b[1] - b[0]
    h = float(size.max()) / resolution
    cells = np.maximum(1, np.ceil(size / h - _CELL_ROUNDING)).astype(np.int64)
    center = 0.5 * (b[0] + b[1])
    lo = center - 0.5 * cells * h
    hi = lo + cells * h
    step = (hi - lo) / cells
    if lipschitz is None and is_shape:
        lipschitz = phi.lipschitz
    if lipschitz is not None and not callable(lipschitz):
        lipschitz = _real_arg("lipschitz", lipschitz, positive=True)
    if not narrow:
        lipschitz = None
    _check_memory(max_memory, resolution, size, lambda r: tet_band(
        phi, r, b, level, width, rings, snap=snap, check=False, lipschitz=lipschitz,
        narrow=narrow, max_memory=float("inf")), width is not None)
    vals, n_evals = _sample_grid(phi, lo, step, cells, level, lipschitz,
                                 0.0 if width is None else width, rings)
    if lipschitz is not None and not (vals.max() >= level > vals.min()):
        # no crossing: sample everything so that the message gives the true range of phi
        vals, n_evals = _sample_grid(phi, lo, step, cells, level, None, 0.0, rings)
    _check_box(vals, level, lo, hi)
    t1 = time.perf_counter()

    # ---- snapping, band selection
    pos = vals >= level
    G = _grid_gradient_scale(vals, pos, step)
    vflat, n_snapped, tau = _snap(vals.reshape(-1), level, h, G, eps)
    vals = vflat.reshape(vals.shape)
    pos = vals >= level
    Tg = _select_grid_band(vals, pos, level, rings, width)
    if len(Tg) == 0:
        raise ValueError(f"after snapping the {n_snapped} grid value(s) within {tau:.3g} of the "
                         f"level to level + {tau:.3g}, phi no longer crosses the level "
                         f"{_fmt(level)}: the level set is smaller than the grid resolution; "
                         "use a finer grid or snap=False")
    mark = np.zeros(vals.size, dtype=bool)
    mark[Tg.ravel()] = True
    used = np.nonzero(mark)[0]
    relabel = np.cumsum(mark) - 1
    T = relabel[Tg]
    V = _grid_points(used, lo, step, cells + 1)
    values = vflat[used]
    t2 = time.perf_counter()

    surface = marching_tets(V, T, values, level)
    t3 = time.perf_counter()
    params = {"origin": "grid", "name": getattr(phi, "name", getattr(phi, "__name__", "phi")),
              "resolution": resolution, "bounds": [lo.tolist(), hi.tolist()],
              "cells": cells.tolist(), "rings": rings, "width": width, "snap": eps,
              "betti": betti, "evaluations": n_evals,
              "grid_vertices": int(np.prod(cells + 1))}
    band = Band(V=np.ascontiguousarray(V), T=T, values=values, level=level, spacing=h,
                surface=surface, source_index=used.astype(np.int64), expected_genus=genus,
                n_snapped=n_snapped, snap_tolerance=tau, params=params,
                timings={"sample": t1 - t0, "band": t2 - t1, "march": t3 - t2})
    if check:
        band.check_topology()
    return band


def _grid_vertices(size: np.ndarray, resolution: int) -> int:
    """Grid vertices of the box ``size`` at ``resolution`` cubes along its longest side."""
    cells = np.maximum(1, np.ceil(size / (float(size.max()) / resolution) - _CELL_ROUNDING))
    return int(np.prod(cells + 1))


PROBE_RESOLUTION = 32   # the coarse band whose tet count is extrapolated
UNGUARDED_RESOLUTION = 64  # up to here (peak <= 160 MiB on the built-in shapes) no probe


def _check_memory(max_memory, resolution: int, size: np.ndarray, probe, thick: bool) -> None:
    """Refuse a band whose estimated peak memory (:mod:`meshing.memory`) exceeds the budget,
    naming the estimate and the largest resolution that fits."""
    if max_memory is not None and max_memory == float("inf"):
        return
    if max_memory is None and resolution <= UNGUARDED_RESOLUTION:
        return
    budget = mem.available_memory() if max_memory is None else mem.parse_size(max_memory)
    r0 = min(PROBE_RESOLUTION, resolution)
    try:
        tets0 = len(probe(r0).T)
    except ValueError:          # no band at the probe's resolution: count the grid only
        tets0 = 0
    power = 3 if thick else 2

    def tets(r: int) -> float:
        return tets0 * (r / r0) ** power

    def estimate(r: int) -> float:
        return mem.GRID_BYTES * _grid_vertices(size, r) + mem.TET_BYTES * tets(r)

    need = estimate(resolution)
    if need <= budget:
        return
    lo, hi = 1, resolution           # largest r with estimate(r) <= budget, by bisection
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if estimate(mid) <= budget else (lo, mid)
    fits = (f"the largest resolution that fits is about {lo}" if lo >= 2 else
            "no resolution fits")
    raise mem.MemoryBudgetError(
        f"resolution {resolution} needs about {mem.format_bytes(need)} "
        f"({_grid_vertices(size, resolution):.3g} grid vertices, about {tets(resolution):.3g} "
        f"band tets) but the budget is {mem.format_bytes(budget)} ("
        f"{'max_memory' if max_memory is not None else 'available memory'}); {fits}, or "
        "raise max_memory (--max-memory)")


# =============================================================================== user meshes
def band_from_arrays(V, T, values, level: float = 0.0, *, snap: float | bool = False,
                     rings: int | None = None, genus: int | None = None, check: bool = True,
                     betti: str = "auto", name: str = "mesh") -> Band:
    r"""A :class:`Band` from a user's tet mesh (e.g. read from a TetGen/gmsh file) and values.

    Parameters
    ----------
    V : (n, 3) float array
    T : (k, 4) int array
        Tetrahedra; negatively oriented ones are reoriented (two vertices swapped) on a copy,
        flat ones are an error.
    values : (n,) float array
        :math:`\phi` at the vertices.
    level : float, default 0.0
    snap : float or bool, default False
        Snap values near the level as :func:`tet_band` does (``True``: tolerance ``1e-2`` of
        the median edge length times the median gradient on crossing tets).
    rings : int, optional
        None (default): the whole mesh is the band. An integer: keep only the crossing tets
        grown by that many rings of tets sharing a vertex (as :func:`tet_band`).
    genus : int, optional
        Expected genus of the level set, checked.
    check, betti
        As in :func:`tet_band`.

    Returns
    -------
    Band
        Unreferenced vertices are dropped; ``source_index`` gives each vertex's row in ``V``.

    Raises
    ------
    ValueError
        Malformed arrays, NaN/inf (naming the vertex), flat tets, a level the mesh does not
        cross.
    dec.TopologyError
        As in :func:`tet_band`.
    """
    # the same checks as marching_tets (shapes, index range, repeated vertices, NaN values)
    Vc, Tc, vals, level = _check_inputs(V, T, values, level)
    n = len(Vc)
    eps = _snap_arg(snap)
    if rings is not None:
        rings = _int_arg("rings", rings, 0, 50)
    if genus is not None:
        genus = _int_arg("genus", genus, 0)
    if betti not in ("auto", "gudhi", "duality"):
        raise ValueError(f"betti must be 'auto', 'gudhi' or 'duality', got {betti!r}")
    t0 = time.perf_counter()
    vol = tet_signed_volumes(Vc, Tc)
    scale = float(np.abs(vol).max())
    flat = np.abs(vol) <= ROUNDOFF_RTOL * scale
    if flat.any():
        row = int(np.nonzero(flat)[0][0])
        raise ValueError(f"T row {row} {Tc[row].tolist()} is a flat tetrahedron (volume "
                         f"{vol[row]:.3g}); remove degenerate tets")
    Tw = np.array(Tc)
    neg = vol < 0
    Tw[neg, 1], Tw[neg, 2] = Tc[neg, 2], Tc[neg, 1]
    X = Vc[Tw]
    pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    elen = np.concatenate([np.linalg.norm(X[:, i] - X[:, j], axis=1) for i, j in pairs])
    spacing = float(np.median(elen))

    used0 = np.unique(Tw)
    uv = vals[used0]
    if not (uv.max() >= level > uv.min()):
        raise ValueError(f"the level set {_fmt(level)} does not cross the mesh: values range "
                         f"over [{_fmt(uv.min())}, {_fmt(uv.max())}] on its vertices")
    n_snapped, tau = 0, 0.0
    if eps > 0:
        cross = _crossing(vals[Tw] >= level)
        G = float(np.median(np.linalg.norm(tet_interpolant_gradients(Vc, Tw[cross], vals),
                                           axis=1)))
        new, n_snapped, tau = _snap(vals[used0], level, spacing, G, eps)
        vals[used0] = new
    if not _crossing(vals[Tw] >= level).any():
        raise ValueError(f"after snapping the {n_snapped} value(s) within {tau:.3g} of the level "
                         f"to level + {tau:.3g}, the values no longer cross the level "
                         f"{_fmt(level)}; refine the mesh or use snap=False")
    if rings is not None:
        sel = _crossing(vals[Tw] >= level)
        for _ in range(rings):
            X = np.zeros(n, dtype=bool)
            X[Tw[sel].ravel()] = True
            sel = X[Tw].any(axis=1)
        Tw = Tw[sel]
    used, inv = np.unique(Tw, return_inverse=True)
    Tb = inv.reshape(Tw.shape).astype(np.int64)
    Vb = np.ascontiguousarray(Vc[used])
    vb = vals[used]
    t1 = time.perf_counter()
    surface = marching_tets(Vb, Tb, vb, level)
    t2 = time.perf_counter()
    params = {"origin": "arrays", "name": name, "resolution": None, "bounds": None,
              "rings": rings, "width": None, "snap": eps, "betti": betti}
    band = Band(V=Vb, T=Tb, values=vb, level=level, spacing=spacing, surface=surface,
                source_index=used.astype(np.int64), expected_genus=genus, n_snapped=n_snapped,
                snap_tolerance=tau, params=params,
                timings={"sample": 0.0, "band": t1 - t0, "march": t2 - t1})
    if check:
        band.check_topology()
    return band

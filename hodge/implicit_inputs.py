r"""The user's own surfaces and fields for the implicit decomposition (issue 11, item 5).

Surfaces (:func:`as_band`): a :class:`meshing.Band`, a :class:`meshing.shapes.Shape` (the
built-ins, :func:`meshing.shapes.mesh_sdf` of a closed triangle mesh,
:func:`meshing.shapes.from_grid` of a sampled grid) or a plain callable
``phi(points (n, 3)) -> (n,)`` with ``bounds``. Files (:func:`read_mesh_shape`,
:func:`read_sdf`): a closed triangle mesh, whose signed distance (libigl, pseudonormal sign)
is the level-set function and whose genus (:meth:`dec.SimplicialComplex.genus`) is the genus
the band must have; a sampled signed distance ``.npz`` (keys ``values`` ``(nx, ny, nz)`` and
``bounds`` ``(2, 3)``, optional ``genus``) or a ``.npy`` grid with the bounds given
separately.

Fields (:func:`field_on_band`): None (a random ambient field of the given seed), ``(k, 3)``
values per band tet, ``(n, 3)`` values per band vertex (each tet takes the mean of its four
vertices, :math:`v_t = \tfrac14\sum_{i\in t} v_i`, the P1 interpolant's value at the
centroid), or a callable ``v(points (m, 3)) -> (m, 3)`` evaluated at the tet centroids (or at
the band vertices and averaged as above, with ``field_at="vertices"``). When a band has as
many tets as vertices (``k == n``) an array is ambiguous: ``field_at="auto"`` takes it as tet
values; pass ``field_at="vertices"`` for the other reading. The reading used is returned (and
reported as ``field_at``).

Every function validates its input and says what came instead; nothing is written into the
caller's arrays.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dec.errors import TopologyError

__all__ = ["FIELD_AT", "as_band", "check_grid", "field_on_band", "load_field",
           "read_mesh_shape", "read_sdf"]

#: Readings of a field array (``field_at=``).
FIELD_AT = ("auto", "tets", "vertices")


# ---------------------------------------------------------------------------- surfaces
def _shape_factories() -> dict:
    from meshing import shapes as S

    return {f: name for name in ("sphere", "torus", "genus2", "wireframe", "mesh_sdf",
                                 "from_grid", "offset", "smooth_union")
            if callable(f := getattr(S, name, None))}


def as_band(phi_or_band, *, resolution=None, bounds=None, genus=None, max_memory=None):
    r"""The band on which to decompose: ``phi_or_band`` itself if it is a
    :class:`meshing.Band`, else :func:`meshing.tet_band` of it.

    Parameters
    ----------
    phi_or_band : Band, Shape or callable
        A band (then the other arguments must be None: it is already built), a shape
        (its bounds, resolution, genus and Lipschitz bound are the defaults), or a plain
        vectorised ``phi(points (n, 3)) -> (n,)`` (``bounds`` required).
    resolution, bounds, genus, max_memory
        Passed to :func:`meshing.tet_band` (``genus`` is the expected genus the band's level
        set is checked against; it overrides the shape's).

    Raises
    ------
    ValueError
        Anything else than a band, a shape or a callable; a shape factory passed uncalled
        (``meshing.shapes.torus`` instead of ``meshing.shapes.torus()``); a plain callable
        without ``bounds``; band options given with a band; and whatever
        :func:`meshing.tet_band` refuses.
    dec.TopologyError
        The band's topology differs from the expected genus or from its level set's.
    """
    from meshing import tet_band
    from meshing.band import Band
    from meshing.shapes import Shape

    if isinstance(phi_or_band, Band):
        given = [n for n, x in (("resolution", resolution), ("bounds", bounds),
                                ("genus", genus), ("max_memory", max_memory)) if x is not None]
        if given:
            raise ValueError(f"{', '.join(given)} cannot apply to a Band, which is already "
                             "built; pass the shape (or phi) instead, or build the band with "
                             "meshing.tet_band(..., " + ", ".join(f"{n}=..." for n in given) + ")")
        return phi_or_band
    factories = _shape_factories()
    if callable(phi_or_band) and phi_or_band in factories:
        name = factories[phi_or_band]
        raise ValueError(f"meshing.shapes.{name} is a shape factory; call it to get the shape: "
                         f"meshing.shapes.{name}(...)")
    if isinstance(phi_or_band, tuple) and len(phi_or_band) == 2:
        raise ValueError("a (V, F) mesh is not a level-set function; pass "
                         "meshing.shapes.mesh_sdf(V, F), its signed distance")
    if not callable(phi_or_band):
        raise ValueError("phi_or_band must be a meshing.Band, a meshing.shapes.Shape or a "
                         "callable phi(points (n, 3)) -> (n,), got "
                         f"{type(phi_or_band).__name__}")
    if not isinstance(phi_or_band, Shape) and bounds is None:
        raise ValueError("a plain function phi needs bounds=[[xmin, ymin, zmin], [xmax, ymax, "
                         "zmax]] (a box containing its zero level set with a margin), or wrap "
                         "it in a meshing.shapes.Shape that carries them")
    return tet_band(phi_or_band, resolution, bounds, genus=genus, max_memory=max_memory)


def read_mesh_shape(path):
    r"""The signed distance of the closed triangle mesh in ``path`` as a shape
    (:func:`meshing.shapes.mesh_sdf`), named after the file, with the mesh's genus.

    The file is read with :func:`meshing.io.read_mesh`; the mesh must be a closed, manifold,
    orientable triangle mesh (its orientation does not matter: it is made consistent and
    outward on a copy). The genus is :meth:`dec.SimplicialComplex.genus` of its faces (total
    over components); :func:`meshing.tet_band` checks the band's level set against it.

    Raises
    ------
    meshing.io.MeshReadError
        (a ValueError) The file cannot be read.
    ValueError
        A tet mesh.
    dec.TopologyError
        An open, non-manifold or non-orientable mesh (the message says which and how to fix it).
    """
    from meshing.io import read_mesh
    from meshing.shapes import mesh_sdf

    path = Path(path)
    V, F, _ = read_mesh(path)
    if F.shape[1] != 3:
        raise ValueError(f"{path} is a tet mesh; --mesh needs a closed triangle mesh (e.g. the "
                         "boundary surface of the tets)")
    # mesh_sdf refuses an open, non-manifold or non-orientable mesh (naming the first bad
    # simplex) and takes the genus of the faces, SimplicialComplex(F).genus(), as the shape's
    # expected genus: tet_band checks the band's level set against it
    try:
        return mesh_sdf(V, F, name=path.stem)
    except TopologyError as exc:
        raise TopologyError(f"{path}: {exc} (the signed distance needs a closed, manifold, "
                            f"orientable triangle mesh; hodge repair {path.name} OUT "
                            "[--fill-holes] makes it manifold, oriented and closed)") from None


def check_grid(values, bounds=None, *, level: float = 0.0, name: str = "values") -> np.ndarray:
    r"""A sampled level-set function, checked: a read-only float64 copy of ``values``.

    ``values[i, j, k]`` is the sample at ``lower + (i, j, k) (upper - lower) / (shape - 1)``
    (the corners of the box are samples, :func:`meshing.shapes.from_grid`). Refused, with
    the reason: a non-real dtype, a shape other than ``(nx, ny, nz)`` with every ``n >= 2``,
    NaN or inf (first index named), no sample on either side of ``level`` (the level set is
    not in the grid; the range is named), and a level set that reaches the faces of the
    grid box (its mesh would be open: sample a larger box). ``bounds`` (optional here) must
    be ``(2, 3)`` with lower < upper.
    """
    from meshing.shapes import _as_bounds, _grid_values

    vals = _grid_values(values, name)        # the checks of meshing.shapes.from_grid
    if bounds is not None:
        _as_bounds(bounds)
    lo, hi = float(vals.min()), float(vals.max())
    if not (hi >= level > lo):
        raise ValueError(f"the level set phi = {level:g} is not in the grid: its {vals.size} "
                         f"samples range over [{lo:.6g}, {hi:.6g}] (a signed distance is "
                         "negative inside, positive outside)")
    faces = {"x = xmin": vals[0], "x = xmax": vals[-1], "y = ymin": vals[:, 0],
             "y = ymax": vals[:, -1], "z = zmin": vals[:, :, 0], "z = zmax": vals[:, :, -1]}
    pos = {k: f >= level for k, f in faces.items()}
    n_pos = sum(int(p.sum()) for p in pos.values())
    n_all = sum(p.size for p in pos.values())
    if 0 < n_pos < n_all:
        outside = 2 * n_pos >= n_all
        cut = [k for k, p in pos.items() if (~p if outside else p).any()]
        raise ValueError(f"the level set phi = {level:g} reaches the faces {', '.join(cut)} of "
                         "the grid, so its surface would be open: sample phi on a larger box")
    return vals


def read_sdf(path, bounds=None, *, genus=None):
    r"""A sampled signed distance (or any level-set function) read from a file, as a shape
    (:func:`meshing.shapes.from_grid`, trilinear interpolation; **not** an exact SDF).

    * ``.npz``: keys ``values`` (``(nx, ny, nz)`` samples) and ``bounds`` (``(2, 3)``:
      ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``, the box whose corners are the corner
      samples); optional ``genus`` (an integer, the expected genus of the level set). Passing
      ``bounds`` as well is refused (two boxes).
    * ``.npy``: the ``values`` array alone; ``bounds`` is then required (a grid without its box
      has no size, and guessing one would silently scale every part).

    ``genus`` (optional, overrides the file's) is checked by :func:`meshing.tet_band`; without
    one the band is checked against its own level set only. The grid is checked by
    :func:`check_grid`. Files are read without pickles.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in (".npz", ".npy"):
        raise ValueError(f"{path}: a sampled grid must be .npz (values, bounds) or .npy "
                         f"(values, with --bounds), got {ext or 'no extension'}")
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise ValueError(f"cannot read {path}: {exc}") from exc
    file_genus = None
    if ext == ".npz":
        with data:
            keys = sorted(data.files)
            if "values" not in keys or "bounds" not in keys:
                raise ValueError(f"{path} must hold arrays 'values' (nx, ny, nz) and 'bounds' "
                                 f"(2, 3); it holds {keys or 'nothing'}")
            if bounds is not None:
                raise ValueError(f"{path} holds its own bounds; do not pass bounds (--bounds) "
                                 "as well")
            values, bounds = data["values"], data["bounds"]
            if "genus" in keys:
                g = data["genus"]
                if g.shape != () or not np.issubdtype(g.dtype, np.integer) or int(g) < 0:
                    raise ValueError(f"{path}: 'genus' must be one integer >= 0, got {g!r}")
                file_genus = int(g)
    else:
        if not isinstance(data, np.ndarray):
            raise ValueError(f"{path} is not a single array")
        if bounds is None:
            raise ValueError(f"{path} holds only the samples; give the box they span with "
                             "--bounds XMIN YMIN ZMIN XMAX YMAX ZMAX (bounds=) or save an .npz "
                             "with 'values' and 'bounds'")
        values = data
    if np.shape(bounds) == (6,):                   # the command line's six numbers
        bounds = np.reshape(bounds, (2, 3))
    vals = check_grid(values, bounds)
    from meshing.shapes import from_grid

    return from_grid(vals, bounds, name=path.stem,
                     genus=file_genus if genus is None else genus)


# ---------------------------------------------------------------------------- fields
def load_field(spec):
    """A field from a file: ``FILE.npy`` (an array, read without pickles, as stored) or
    ``FILE.py:NAME`` (the callable ``NAME`` defined by running the Python file ``FILE.py``;
    the command line's way to pass a function of points; the file is yours and is run as
    such)."""
    text = str(spec)
    if ".py:" in text and text.rsplit(":", 1)[0].endswith(".py"):
        import runpy

        script, name = text.rsplit(":", 1)
        if not Path(script).is_file():
            raise ValueError(f"field function file {script}: no such file")
        if not name.isidentifier():
            raise ValueError(f"{text}: {name!r} is not a Python name (FILE.py:NAME)")
        namespace = runpy.run_path(script, run_name="hodge_field")
        if name not in namespace or not callable(namespace[name]):
            raise ValueError(f"{script} defines no function {name!r} (FILE.py:NAME, with "
                             f"def {name}(points): return an (m, 3) array)")
        return namespace[name]
    path = Path(text)
    if path.suffix.lower() == ".py":
        raise ValueError(f"{path}: name the function too, as {path}:NAME")
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:        # EOFError: an empty .npy
        raise ValueError(f"cannot read field file {path}: {exc}") from exc
    if not isinstance(arr, np.ndarray):
        arr.close()
        raise ValueError(f"field file {path} is an archive of arrays, not one array; save the "
                         "field alone with numpy.save(FILE.npy, v)")
    return arr


def _checked_vectors(arr, rows: int, name: str, what: str) -> np.ndarray:
    from dec._validate import as_field

    return as_field(arr, name, rows, 3, what=what)


def field_on_band(band, v=None, *, field_at: str = "auto", seed: int = 0):
    r"""The ``(k, 3)`` tet field of ``v`` on ``band``, and how it was read.

    Parameters
    ----------
    band : meshing.Band
    v : None, array or callable
        None: a random ambient field, standard normal per component (``seed``).
        ``(k, 3)``: one vector per tet. ``(n, 3)``: one per band vertex, averaged over each
        tet's four vertices (:math:`v_t = \frac14 \sum_{i \in t} v_i`). A callable
        ``v(points (m, 3)) -> (m, 3)``: evaluated at the tet centroids (or, with
        ``field_at="vertices"``, at the band vertices, then averaged).
    field_at : {"auto", "tets", "vertices"}
        How to read ``v``: ``"auto"`` decides by the number of rows and, when ``k == n``, takes
        tet values (pass ``"vertices"`` for the other reading).
    seed : int

    Returns
    -------
    v : (k, 3) float64 array, a new one (``v`` is never modified)
    info : dict
        ``field`` (``"random"``, ``"array"`` or ``"callable"``) and ``field_at`` (``"tets"`` or
        ``"vertices"``; ``"random"`` for None).
    """
    from dec._validate import as_int

    if field_at not in FIELD_AT:
        raise ValueError(f"field_at must be one of {', '.join(FIELD_AT)}, got {field_at!r}")
    T = np.asarray(band.T)
    k, n = len(T), len(band.V)
    if v is None:
        seed = as_int("seed", seed, 0)
        return (np.random.default_rng(seed).standard_normal((k, 3)),
                {"field": "random", "field_at": "random"})
    if callable(v):
        at = "vertices" if field_at == "vertices" else "tets"
        # a fresh array: the function may modify it without touching the band
        pts = np.array(band.V, dtype=np.float64) if at == "vertices" \
            else band.V[T].mean(axis=1)
        rows = len(pts)
        where = "band vertex" if at == "vertices" else "tet centroid"
        wheres = "band vertices" if at == "vertices" else "tet centroids"
        out = v(pts)
        try:
            arr = np.asarray(out)
        except ValueError as exc:                         # a ragged list
            raise ValueError(f"the field function v(points) returned something that is not "
                             f"an ({rows}, 3) array: {exc}") from None
        if arr.shape != (rows, 3):
            raise ValueError(f"the field function v(points) returned shape {arr.shape} for "
                             f"{rows} points ({wheres}); it must return ({rows}, 3)")
        vals = _checked_vectors(arr, rows, "the field function's output", where)
        info = {"field": "callable", "field_at": at}
    else:
        arr = np.asarray(v)
        if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] not in (k, n):
            raise ValueError(f"the field must have shape ({k}, 3) (one vector per tet) or "
                             f"({n}, 3) (one per band vertex) on this band, or be a callable "
                             f"v(points) -> (m, 3); got shape {arr.shape} (a field saved from "
                             "another band, e.g. another resolution?)")
        if field_at == "tets" and arr.shape[0] != k:
            raise ValueError(f"field_at='tets' needs shape ({k}, 3), got {arr.shape}")
        if field_at == "vertices" and arr.shape[0] != n:
            raise ValueError(f"field_at='vertices' needs shape ({n}, 3), got {arr.shape}")
        at = field_at if field_at != "auto" else ("tets" if arr.shape[0] == k else "vertices")
        vals = _checked_vectors(arr, k if at == "tets" else n, "field",
                                "tet" if at == "tets" else "band vertex")
        info = {"field": "array", "field_at": at}
    if at == "vertices":
        vals = vals[T].mean(axis=1)
    return vals, info

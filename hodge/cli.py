"""The ``hodge`` command. Only calls the public API of ``dec``, ``meshing`` and ``hodge``.

Sub-commands:

* ``hodge topology MESH [--json]``: counts, Betti numbers (gudhi), Euler characteristic,
  genus, closed / manifold / orientable, boundary loops, components of a triangle or tet mesh;
* ``hodge decompose MESH [--field FILE.npy | --field-kind ...] [--seed N] [--out DIR] [--json]``:
  explicit Helmholtz-Hodge decomposition with its topology report;
* ``hodge implicit --shape sphere|torus|genus2|wireframe [--resolution N] [--field-kind ...]
  [--out DIR] [--json]``: implicit decomposition on the band around a level set;
* ``hodge demo [--out DIR] [--json]``: the implicit decomposition on the torus level set and
  the explicit one on a built-in torus mesh.

Bad input (missing file, unreadable mesh, malformed cells, badly shaped meshes, estimates
above the memory budget) exits with status 2 and a one-line reason on stderr; a failure of
ours exits 1 with one line; never a traceback (``--traceback``, accepted anywhere, shows it).
Usage errors print the reason and the usage, one line each. ``--json`` prints one strict JSON
object (non-finite values as ``null``) and nothing else on stdout. Outputs are written under
a temporary name and renamed (a symbolic link in ``--out`` is replaced, never written
through); the outputs of a command in ``--out`` are replaced, but never one of its inputs,
and ``hodge repair`` replaces an existing OUT only with ``--force``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from hodge.clitools import _PROGRESS, _out_dir, _print_json, _print_table, _stage

TOPOLOGY_KEYS = ("vertices", "edges", "faces", "tets", "betti", "euler_characteristic",
                 "genus", "closed", "manifold", "orientable", "boundary_loops", "components")


def _topology_report(V, S) -> dict:
    from dec import SimplicialComplex

    sc = SimplicialComplex(S, points=V)
    summary = sc.summary()
    report = {k: summary[k] for k in TOPOLOGY_KEYS}
    report["betti_z3"] = sc.betti_numbers(3)
    report["loops"] = []
    if sc.dim == 2 and summary["manifold"] and summary["boundary_loops"]:
        from dec.boundary import boundary_loops

        report["loops"] = [dict(lp) for lp in boundary_loops(sc, V)[2]]
    return report


def _print_report(title: str, rows: dict, timings: dict) -> None:
    """A decomposition report: the table of rows, then the time of each stage."""
    _print_table(title, rows)
    print("  time per stage (s): " + ", ".join(f"{k} {v:.3f}" for k, v in timings.items()))


def cmd_topology(args) -> int:
    from meshing.io import read_mesh

    _stage(f"reading {args.mesh}")
    V, S, info = read_mesh(args.mesh)
    _stage(f"topology of {len(S)} cells (gudhi Betti numbers, manifold/orientation checks)")
    report = _topology_report(V, S)
    report["unreferenced_vertices"] = info["unreferenced_vertices"]
    if args.out:
        _stage(f"writing the mesh with its components and a picture to {args.out}")
        report["written"] = _write_topology(args.out, V, S, args.mesh)
    if args.json:
        _print_json(report)
    else:
        written = report.pop("written", [])
        loops = report.pop("loops", [])
        _print_table(f"topology of {args.mesh}", report)
        for i, lp in enumerate(loops):
            print(f"  loop {i}: component {lp['component']}, {lp['edges']} edges, length "
                  f"{lp['length']:.6g}")
        for path in written:
            print(f"  wrote {path}")
    return 0


def _write_topology(out_dir, V, S, src=None) -> list[str]:
    """The mesh as .vtu with cell data ``component`` (and, for tets, the boundary surface) and
    a picture of the surface coloured by component (triangles) or of the tet boundary."""

    import numpy as np

    from dec import SimplicialComplex
    from dec.geometry import triangle_normals
    from hodge.pictures import plot_parts
    from meshing.io import write_mesh

    out = _out_dir(out_dir, "topology", src)
    sc = SimplicialComplex(S, points=V)
    _, comp = sc.top_components()
    write_mesh(out / "topology.vtu", V, S, cell_data={"component": comp.astype(np.float64)})
    F = S if S.shape[1] == 3 else sc.boundary_faces()
    if S.shape[1] == 4 and len(F) == 0:
        return [str(out / "topology.vtu")]
    Fc = SimplicialComplex(F, points=V)
    _, fcomp = Fc.top_components()
    n = triangle_normals(V, F, degenerate="zero")
    png = plot_parts(V, F, {"outward normals, colour = component + 1": n * (1.0 + fcomp[:, None])},
                     out / "topology.png", max_arrows=200,
                     title="mesh" if S.shape[1] == 3 else "boundary of the tet mesh")
    return [str(out / "topology.vtu"), png]


FIELD_KINDS = ("random", "gradient", "rotated", "harmonic", "mixed")


def _built_in_field(kind: str, seed: int, points, grad_op, normals, basis, *,
                    normal_share: float = 0.0):
    """A built-in field: smooth potentials of the vertex coordinates ``points`` turned into
    cell vectors by ``grad_op`` (gradient, and its rotation ``n x``), a random combination of
    the harmonic ``basis``, a random tangent field, or their sum (``mixed``, plus
    ``normal_share`` times a normal field)."""
    import numpy as np

    rng = np.random.default_rng(seed)
    m = len(normals)
    x, y, z = (points - points.mean(axis=0)).T
    a = rng.standard_normal(3)
    grad = (grad_op @ (a[0] * x * y + a[1] * z + a[2] * x ** 2)).reshape(m, 3)
    rot = np.cross(normals, (grad_op @ (a[2] * y * z + a[0] * x - a[1] * z ** 2)).reshape(m, 3))
    harm = np.tensordot(rng.standard_normal(len(basis)), basis, axes=1) if len(basis) \
        else 0 * grad
    if kind == "random":
        v = rng.standard_normal((m, 3))
        return v - np.einsum("ij,ij->i", v, normals)[:, None] * normals
    if kind == "gradient":
        return grad
    if kind == "rotated":
        return rot
    if kind == "harmonic":
        if not len(basis):
            raise ValueError("the surface has genus 0: it has no harmonic fields")
        return harm
    scale = np.sqrt(np.mean(grad ** 2))
    hs = np.sqrt(np.mean(harm ** 2)) if len(basis) else 1.0
    return grad + rot + harm * (scale / hs) + normal_share * scale * normals


def _make_field(dcp, kind: str, seed: int):
    """A built-in face field on the mesh of an explicit :class:`hodge.Decomposer`."""
    from hodge import operators as ops

    return _built_in_field(kind, seed, dcp.V, dcp.G_V, ops.face_normals(dcp.V, dcp.F),
                           dcp.harmonic_basis())


def _decomposition_report(res, extra: dict | None = None) -> dict:
    """The strict-JSON dict of a result's typed report, with the command's own entries."""
    rep = res.report.to_dict()
    if extra:
        rep.update(extra)
    return rep


def _certificate_rows(report) -> dict:
    """The certificate of a :class:`dec.projection.HodgeReport`, one row per check."""
    cert = report.certificate
    what = "b1" if report.details.get("boundary_loops") else "2g"
    rows = {f"harmonic dim: expected {what} / found":
            f"{cert.expected_dim} / {report.harmonic_dim}  {cert.status}"}
    for c in cert.checks:
        shown = "-" if c.value is None else (f"{c.value:.6g}" if isinstance(c.value, float)
                                             else c.value)
        rows[f"  {c.name}"] = f"{shown}  {'ok' if c.passed else 'FAIL'}" + (
            f"  ({c.detail})" if c.detail else "")
    return rows


def _print_result(title: str, report, mesh_rows: dict, check_rows: dict) -> bool:
    """One printer for every decomposition's typed report: the mesh and topology rows of the
    variant, the inner product, the certificate, the residuals, the variant's own residual
    rows, the solver and the time of each stage. Returns the certificate's verdict."""
    for name, s in report.solvers.items():
        if "iterations" in s:
            check_rows = {**check_rows, f"{name} solver iterations / residual (rtol)":
                          f"{s['iterations']} / {s['residual']:.1e} ({s['rtol']:.0e})"}
    rows = {**mesh_rows, "inner product": report.inner_product, **_certificate_rows(report),
            "orthogonality residual": f"{report.orthogonality_residual:.2e}",
            "reconstruction residual": f"{report.reconstruction_residual:.2e}",
            **check_rows, "solver backend": report.backend}
    _print_report(title, rows, report.timings)
    return report.passed


def _print_decomposition(title: str, res) -> bool:
    d = res.report.details
    rows = {
        "V / E / F": f"{d['vertices']} / {d['edges']} / {d['faces']}",
        "components": d["components"],
        f"Betti numbers ({d.get('betti_source', 'gudhi')}, Z/2)": d["betti"],
        "genus (per component)": f"{d['genus']} {d['component_genera']}",
    }
    checks = {"harmonic residual (off span)": f"{d['harmonic_residual']:.2e}"}
    if "complement_residual" in d:
        checks["complement residual (div of the div-free part)"] = \
            f"{d['complement_residual']:.2e}"
    if d["boundary_loops"]:
        rows["boundary loops (per component)"] = (f"{d['boundary_loops']} "
                                                  f"{d['component_boundary_loops']}")
        rows[f"b1 / relative b1 ({d.get('betti_source', 'gudhi')})"] = \
            f"{d['b1']} / {d['relative_b1']}"
        rows["boundary condition"] = d["boundary"]
        checks["boundary residual (harmonic part)"] = f"{d['boundary_residual']:.2e}"
    return _print_result(title, res.report, rows, checks)


def _write_parts(out_dir, dcp, res, v, *inputs) -> list[str]:
    """npz, vtu (with the boundary loops as line cells) and a picture (boundary drawn)."""

    import numpy as np

    from meshing.io import write_mesh

    V, F = dcp.V, dcp.F
    out = _out_dir(out_dir, "decompose", *inputs)
    parts = {"input": v, "curl_free": res.curl_free, "div_free": res.div_free,
             "harmonic": res.harmonic}
    from dec.files import atomic_output

    with atomic_output(out / "decomposition.npz") as tmp:
        np.savez(tmp, V=V, F=F, f=res.f, g=res.g, **parts)
    sb = dcp.surface_boundary
    edges = dcp.complex.simplices(1)[sb.edge_mask] if sb.n_loops else None
    write_mesh(out / "decomposition.vtu", V, F, cell_data=parts, lines=edges)
    from hodge.pictures import plot_parts

    title = "explicit Helmholtz-Hodge decomposition"
    if sb.n_loops:
        title += f" ({dcp.boundary} boundary condition, {sb.n_loops} loops)"
    png = plot_parts(V, F, {"input (tangential part)": res.curl_free + res.div_free +
                            res.harmonic, "curl-free": res.curl_free,
                            "divergence-free": res.div_free, "harmonic": res.harmonic},
                     out / "decomposition.png", title=title, boundary_edges=edges)
    return [str(out / "decomposition.npz"), str(out / "decomposition.vtu"), png]


def cmd_decompose(args) -> int:
    from hodge import Decomposer
    from meshing.io import read_mesh

    _stage(f"reading {args.mesh}")
    V, F, _ = read_mesh(args.mesh)
    if F.shape[1] != 3:
        raise ValueError(f"{args.mesh} is a tet mesh; the explicit decomposition needs a "
                         "closed triangle mesh")
    if args.field:
        from hodge import batch  # a stack (n, m, 3), or --scheduler: hodge.batch

        v = batch.load_fields(args.field, len(F))
        if v.ndim == 3 or args.scheduler:
            return batch.run(args, V, F, v if v.ndim == 3 else v[None])
    elif args.scheduler:
        raise ValueError("--scheduler spreads the fields of --field FILE.npy over Dask "
                         "workers; give --field")
    dcp = Decomposer(V, F, boundary=args.boundary, div_free=args.div_free,
                     backend=None if args.solver == "direct" else args.solver)
    if not args.field:
        _stage("harmonic basis (cohomology generators) for the built-in field")
        v = _make_field(dcp, args.field_kind, args.seed)
    _stage(f"decomposing on {len(dcp.F)} faces ("
           + ("L_V and L_E factored once, 2 solves)" if args.div_free == "solve" else
              "L_V factored once, 1 solve; the divergence-free part is the complement)"))
    res = dcp.decompose(v)
    rep = _decomposition_report(res, {"mesh": args.mesh, "field": args.field or
                                      args.field_kind})
    if args.out:
        _stage(f"writing parts and picture to {args.out}")
        rep["written"] = _write_parts(args.out, dcp, res, v, args.mesh, args.field)
    return _finish(args, rep, res, _print_decomposition,
                   f"explicit Helmholtz-Hodge decomposition of {args.mesh}")


def _finish(args, rep: dict, res, printer, title: str) -> int:
    """Print the JSON or the table of one decomposition; exit status 1 on FAIL."""
    if args.json:
        _print_json(rep)
        return 0 if res.report.passed else 1
    ok = printer(title, res)
    for path in rep.get("written", []):
        print(f"  wrote {path}")
    return 0 if ok else 1


SHAPES = ("sphere", "torus", "genus2", "wireframe")

IMPLICIT_EXAMPLES = """\
examples, one per input kind:
  built-in shape         hodge implicit --shape genus2 --resolution 40
  closed triangle mesh   hodge implicit --mesh surface.obj --resolution 48
  sampled grid, .npz     hodge implicit --sdf grid.npz
                         (numpy.savez("grid.npz", values=phi_samples, bounds=[lo, hi]))
  sampled grid, .npy     hodge implicit --sdf values.npy --bounds -2 -2 -1 2 2 1 --genus 1
  tet field              hodge implicit --mesh surface.obj --field v_tets.npy
                         (k, 3); run once with --out DIR: DIR/implicit.npz has the band's V, T
  band-vertex field      hodge implicit --mesh surface.obj --field v_vertices.npy
                         --field-at vertices        (n, 3); each tet takes its vertices' mean
  function of points     hodge implicit --sdf grid.npz --field myfield.py:v
                         (def v(points): return an (m, 3) array; evaluated at tet centroids)
  in Python              hodge.decompose_implicit(meshing.shapes.mesh_sdf(V, F), v)
"""


def cmd_repair(args) -> int:
    """``hodge repair IN OUT``: a defective triangle mesh made manifold and oriented."""
    from pathlib import Path

    from meshing.io import read_mesh, write_mesh
    from meshing.repair import repair_mesh

    src, dst = Path(args.mesh), Path(args.out)
    if dst.exists() and (dst.resolve() == src.resolve() or (src.exists()
                         and os.path.samefile(src, dst))):
        raise ValueError(f"{dst} is the input mesh; give another output path (the input is "
                         "never overwritten)")
    if dst.exists() and not args.force:
        raise ValueError(f"{dst} exists; pass --force to replace it")
    if not dst.parent.is_dir():
        raise ValueError(f"the directory of {dst} does not exist; create it first")
    _stage(f"reading {src}")
    V, F, _ = read_mesh(src)
    if F.shape[1] != 3:
        raise ValueError(f"{src} is a tet mesh; hodge repair works on triangle meshes")
    _stage(f"repairing {len(F)} faces (degenerate/duplicate faces, fins, bow-ties, "
           f"orientation{', hole filling' if args.fill_holes else ''})")
    V2, F2, report = repair_mesh(V, F, fill_holes=args.fill_holes)
    write_mesh(dst, V2, F2)
    report.update({"input": str(src), "output": str(dst)})
    if args.json:
        _print_json(report)
        return 0
    rows = {
        "faces in / out": f"{report['faces_in']} / {report['faces_out']}",
        "faces removed / added": f"{report['faces_removed']} / {report['faces_added']}",
        "degenerate / duplicate faces removed":
            f"{report['degenerate_removed']} / {report['duplicates_removed']}",
        "non-manifold edges / vertices before":
            f"{report['nonmanifold_edges_before']} / {report['nonmanifold_vertices_before']}",
        "faces flipped (orientation)": report["faces_flipped"],
        "holes before / filled / after":
            f"{report['holes_before']} / {report['holes_filled']} / {report['holes_after']}",
        "Betti numbers before / after": f"{report['betti_before']} / {report['betti_after']}",
        "manifold / orientable after":
            f"{'yes' if report['manifold_after'] else 'no'} / "
            f"{'yes' if report['orientable_after'] else 'no'}",
        "library": report["library"],
    }
    _print_table(f"repair of {src}", rows)
    print(f"  wrote {dst}")
    return 0


def _implicit_field(dcp, kind: str, seed: int):
    """A built-in tet field on the band of an :class:`hodge.ImplicitDecomposer` (``random``
    is an ambient field, normal part included)."""
    import numpy as np

    if kind == "random":
        return np.random.default_rng(seed).standard_normal((len(dcp.T), 3))
    return _built_in_field(kind, seed, dcp.V, dcp.G_phi, dcp.normals, dcp.harmonic_basis(),
                           normal_share=0.3)


def _print_implicit(title: str, res) -> bool:
    d = res.report.details
    gap = d["spectral_gap"]
    return _print_result(title, res.report, {
        "band V / T": f"{d['vertices']} / {d['tets']}",
        "level set V0 / F0": f"{d['surface_vertices']} / {d['surface_faces']}",
        "Betti numbers band / level set (gudhi)": f"{d['band_betti']} / {d['surface_betti']}",
        "genus": d["genus"],
        "weights": d["weights"],
    }, {
        "dim ker H2; spectral gap l(2g+1)/l(2g)":
            f"{d['ker_H2_dim']}; {'inf' if gap == float('inf') else f'{gap:.2f}'}",
        "part of v in ker H2 beyond 2g": f"{res.report.kernel_remainder:.2e}",
        "tangential residual": f"{d['tangential_residual']:.2e}",
    })


def _implicit_surface(shape, mesh, sdf, bounds, genus):
    """The level-set function of the implicit command and how to name it: a built-in shape, the
    signed distance of a closed triangle mesh (``--mesh``, expected genus: the mesh's) or a
    sampled grid (``--sdf``, ``--bounds`` for a ``.npy``, optional ``--genus``)."""
    from hodge import implicit_inputs as inp
    from meshing import shapes as S

    if sum(x is not None for x in (shape, mesh, sdf)) > 1:
        raise ValueError("give one surface: --shape, --mesh or --sdf")
    if bounds is not None and sdf is None:
        raise ValueError("--bounds is the box of an --sdf .npy grid; the other inputs carry "
                         "their own")
    if genus is not None and sdf is None:
        raise ValueError("--genus is the expected genus of an --sdf grid; a mesh and the "
                         "built-in shapes know their own")
    if mesh is not None:
        _stage(f"reading {mesh} (closed, manifold, orientable; genus; libigl signed distance)")
        phi = inp.read_mesh_shape(mesh)
        return phi, {"input": "mesh", "input_path": str(mesh), "mesh_genus": phi.genus}
    if sdf is not None:
        _stage(f"reading the sampled grid {sdf}")
        phi = inp.read_sdf(sdf, bounds, genus=genus)
        return phi, {"input": "sdf", "input_path": str(sdf)}
    shape = "torus" if shape is None else shape
    if shape not in SHAPES:
        raise ValueError(f"unknown shape {shape!r}; choose one of {', '.join(SHAPES)}")
    return getattr(S, shape)(), {"input": "shape"}


def _run_implicit(shape, resolution, kind: str, seed: int, out_dir, weights=None,
                  max_memory=None, *, mesh=None, sdf=None, bounds=None, genus=None,
                  field=None, field_at: str = "auto"):
    """Band, decomposition and strict-JSON report of the implicit command: ``(res, rep)``.

    The surface is ``shape`` (a built-in name), ``mesh`` or ``sdf`` (files); the field is the
    built-in ``kind`` or the file ``field`` (``.npy`` tet or band-vertex values, or
    ``FILE.py:NAME`` a function of points), read as ``field_at``. ``weights`` None: the
    decomposer's default."""
    from hodge import implicit_inputs as inp
    from hodge.implicit import ImplicitDecomposer

    phi, source = _implicit_surface(shape, mesh, sdf, bounds, genus)
    if field is None and field_at != "auto":
        raise ValueError("--field-at says how to read a --field file; the built-in fields are "
                         "tet fields")
    user_field = inp.load_field(field) if field is not None else None
    _stage(f"tetrahedral band around the {phi.name} level set (marching tets, topology check)")
    band = inp.as_band(phi, resolution=resolution, max_memory=max_memory,
                       genus=phi.genus if mesh is not None else None)
    if field is not None:
        v, info = inp.field_on_band(band, user_field, field_at=field_at)
        info["field"] = str(field)
    _stage(f"band operators on {len(band.T)} tets")
    dcp = ImplicitDecomposer(band, **({} if weights is None else {"weights": weights}))
    if field is None:
        _stage("harmonic space (P_H samples of ker H2, Rayleigh-Ritz of L_H)")
        v = _implicit_field(dcp, kind, seed)
        info = {"field": kind, "field_at": "tets"}
    _stage("decomposing the field")
    res = dcp.decompose(v)
    rep = _decomposition_report(res, {"shape": phi.name, **source, **info,
                                      "band_timings": dict(band.timings)})
    if out_dir:
        _stage(f"writing parts and picture to {out_dir}")
        inputs = [p for p in (mesh, sdf, None if field is None else str(field).split(":")[0])
                  if p is not None]
        rep["written"] = _write_implicit(out_dir, band, res, v, *inputs)
    return res, rep


def _write_implicit(out_dir, band, res, v, *inputs) -> list[str]:
    import numpy as np

    from meshing.io import write_mesh

    out = _out_dir(out_dir, "implicit", *inputs)
    parts = {"input": v, "normal": res.normal, "curl_free": res.curl_free,
             "div_free": res.div_free, "harmonic": res.harmonic, "remainder": res.remainder}
    from dec.files import atomic_output

    with atomic_output(out / "implicit.npz") as tmp:
        np.savez(tmp, V=band.V, T=band.T, values=band.values, **parts)
    write_mesh(out / "implicit_band.vtu", band.V, band.T, cell_data=parts)
    write_mesh(out / "implicit_surface.vtu", band.V0, band.F0,
               cell_data={k: res.surface[k] for k in ("curl_free", "div_free", "harmonic")})
    from hodge.pictures import plot_parts

    ft = band.surface.face_tet
    tangential = (res.curl_free + res.div_free + res.harmonic + res.remainder)[ft]
    png = plot_parts(band.V0, band.F0, {"input (tangential part)": tangential,
                                        "curl-free": res.surface["curl_free"],
                                        "divergence-free": res.surface["div_free"],
                                        "harmonic": res.surface["harmonic"]},
                     out / "implicit.png",
                     title="implicit Helmholtz-Hodge decomposition (restricted to M0)")
    return [str(out / n) for n in ("implicit.npz", "implicit_band.vtu",
                                   "implicit_surface.vtu")] + [png]


def cmd_implicit(args) -> int:
    res, rep = _run_implicit(args.shape, args.resolution, args.field_kind, args.seed,
                             args.out, args.weights, args.max_memory, mesh=args.mesh,
                             sdf=args.sdf, bounds=args.bounds, genus=args.genus,
                             field=args.field, field_at=args.field_at)
    what = {"mesh": f"signed distance of {args.mesh}", "sdf": f"sampled grid {args.sdf}",
            "shape": f"{rep['shape']} level set"}[rep["input"]]
    return _finish(args, rep, res, _print_implicit,
                   f"implicit Helmholtz-Hodge decomposition, {what}")


def cmd_demo(args) -> int:
    from dec import primitives as P
    from hodge import Decomposer

    if args.out is None:
        args.out = "hodge-demo"
    imp_res, imp = _run_implicit("torus", None, "mixed", args.seed, args.out)
    _stage("explicit decomposition on a built-in torus mesh")
    V, F = P.torus(n_major=64, n_minor=32)
    dcp = Decomposer(V, F)
    v = _make_field(dcp, "mixed", args.seed)
    res = dcp.decompose(v)
    rep = _decomposition_report(res, {"mesh": "built-in torus (R=1, r=0.4, 64 x 32)",
                                      "field": "mixed"})
    if args.out:
        _stage(f"writing parts and pictures to {args.out}")
        rep["written"] = _write_parts(args.out, dcp, res, v)
    passed = imp_res.report.passed and res.report.passed
    if args.json:
        _print_json({"implicit_torus": imp, "explicit_torus": rep})
        return 0 if passed else 1
    ok = _print_implicit("implicit Helmholtz-Hodge decomposition, torus level set "
                         "(default band)", imp_res)
    ok &= _print_decomposition("explicit Helmholtz-Hodge decomposition, built-in torus mesh",
                               res)
    for path in imp.get("written", []) + rep.get("written", []):
        print(f"  wrote {path}")
    return 0 if ok else 1


def _add_quiet(p: argparse.ArgumentParser) -> None:
    """The options every sub-command accepts after its name too (``--quiet``,
    ``--traceback``)."""
    p.add_argument("--quiet", action="store_true", default=argparse.SUPPRESS,
                   help="no stage-by-stage progress on stderr")
    p.add_argument("--traceback", action="store_true", default=argparse.SUPPRESS,
                   help="show the Python traceback on errors")


class _Parser(argparse.ArgumentParser):
    """argparse with the usage error on one line, then the usage on one line (status 2), as
    every other user error of the command."""

    def error(self, message: str):
        usage = " ".join(self.format_usage().split())
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())}\n{usage} "
                     f"(see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="hodge",
        description="Discrete exterior calculus and topology-checked Helmholtz-Hodge "
                    "decompositions.")
    parser.add_argument("--traceback", action="store_true",
                        help="show the Python traceback on errors")
    parser.add_argument("--quiet", action="store_true",
                        help="no stage-by-stage progress on stderr")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("topology", help="topology report of a triangle or tet mesh file",
                       description="Counts, Betti numbers (gudhi), Euler characteristic, genus, "
                                   "closed/manifold/orientable, boundary loops, components.")
    p.add_argument("mesh", help="mesh file (.obj .off .ply .stl .vtu .vtk .msh .mesh)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR",
                   help="write the mesh with its components (vtu) and a picture (png) to DIR "
                        "(outputs there are replaced; an input never is)")
    _add_quiet(p)
    p.set_defaults(func=cmd_topology)
    p = sub.add_parser("decompose", help="explicit Helmholtz-Hodge decomposition of a field "
                                         "on a triangle mesh (closed or with boundary)",
                       description="Decompose a face-based tangent field into curl-free, "
                                   "divergence-free and harmonic parts (report Section 1; "
                                   "with boundary: Poelke & Polthier 2016), with the topology "
                                   "check harmonic dim = b1 = 2g + b - 1.")
    p.add_argument("mesh", help="triangle mesh, closed or with boundary (.obj .off .ply .stl "
                                ".vtu .msh)")
    p.add_argument("--boundary", choices=("tangential", "normal"), default="tangential",
                   help="boundary condition on a surface with boundary: tangential (default; "
                        "harmonic fields tangent to the boundary, f free, g = 0 on boundary "
                        "edges) or normal (harmonic fields normal to it, f = 0 on boundary "
                        "vertices, g free)")
    p.add_argument("--solver", choices=("direct", "amg", "auto"), default="direct",
                   help="Laplacian solver: direct sparse Cholesky (default); amg (pyamg "
                        "AMG-preconditioned CG, relative residual 1e-12, for meshes whose "
                        "factors do not fit in memory); auto (amg for each Laplacian whose "
                        "estimated direct factor exceeds DEC_HODGE_DIRECT_BUDGET bytes, "
                        "default a quarter of the RAM)")
    p.add_argument("--div-free", choices=("complement", "solve"), default="complement",
                   dest="div_free",
                   help="divergence-free part: complement (default; x - curl-free - "
                        "harmonic, the edge Laplacian factored only if g is written, with "
                        "--out) or solve (JG_E g from the edge solve for every field); a "
                        "stack of fields with --out always solves, in blocks (its npz holds "
                        "g for every field)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--field", metavar="FILE.npy", help="(m, 3) face field, one row per "
                     "face, or a stack (n, m, 3) of them (block solves; one summary)")
    src.add_argument("--field-kind", choices=FIELD_KINDS, default="random",
                     help="built-in field (default: random)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--scheduler", metavar="ADDRESS|local:N",
                   help="spread the fields of --field over Dask workers: a scheduler address "
                        "(tcp://host:8786) or local:N worker processes (docs/scaling.md)")
    p.add_argument("--chunk-size", type=int, metavar="N",
                   help="fields per block solve of a stack (default: about 32 MiB of fields, "
                        "at most 8)")
    p.add_argument("--out", metavar="DIR",
                   help="write the parts (npz, vtu) and a picture (png) to DIR (outputs "
                        "there are replaced; an input never is)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    _add_quiet(p)
    p.set_defaults(func=cmd_decompose)
    p = sub.add_parser("implicit", help="implicit Helmholtz-Hodge decomposition on a level "
                                        "set (tetrahedral band)",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Decompose a tet field on the band around a level set (a\n"
                                   "built-in shape, the signed distance of your closed\n"
                                   "triangle mesh, or your sampled grid) into normal,\n"
                                   "curl-free, divergence-free and harmonic parts (report\n"
                                   "Section 2), with the band/level-set topology check and\n"
                                   "the spectral gap of the harmonic space.",
                       epilog=IMPLICIT_EXAMPLES)
    surf = p.add_mutually_exclusive_group()
    surf.add_argument("--shape", choices=SHAPES, default=None, help="built-in shape "
                      "(default torus)")
    surf.add_argument("--mesh", metavar="FILE",
                      help="closed triangle mesh (.obj .off .ply .stl ...): its signed "
                           "distance (libigl) is phi; the band's genus is checked against "
                           "the mesh's")
    surf.add_argument("--sdf", metavar="FILE.npz|FILE.npy",
                      help="phi sampled on a regular grid, trilinearly interpolated: .npz with "
                           "arrays 'values' (nx, ny, nz) and 'bounds' (2, 3) (optional "
                           "'genus'), or a .npy of the values with --bounds; the corner "
                           "samples sit on the corners of the box")
    p.add_argument("--bounds", type=float, nargs=6,
                   metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"),
                   help="box of an --sdf .npy grid")
    p.add_argument("--genus", type=int, help="expected genus of the --sdf level set "
                   "(checked; default: the .npz's 'genus', else only band vs level set)")
    p.add_argument("--resolution", type=int, help="cubes along the longest side of the box "
                   "(default: the shape's own; 32 for a mesh; the grid's for --sdf)")
    fsrc = p.add_mutually_exclusive_group()
    fsrc.add_argument("--field", metavar="FILE",
                      help="your field: FILE.npy with (k, 3) values per band tet or (n, 3) "
                           "per band vertex (for the same input and --resolution; the band's "
                           "V and T are in implicit.npz of --out), or FILE.py:NAME, a "
                           "function NAME(points (m, 3)) -> (m, 3) evaluated at tet "
                           "centroids")
    fsrc.add_argument("--field-kind", choices=FIELD_KINDS, default="mixed",
                      help="built-in field (default: mixed)")
    p.add_argument("--field-at", choices=("auto", "tets", "vertices"), default="auto",
                   help="how to read --field: by its number of rows (auto, default; tets "
                        "when the band has as many tets as vertices), per tet, or per band "
                        "vertex (each tet takes the mean of its 4 vertices; a function is "
                        "then evaluated at the vertices)")
    p.add_argument("--weights", "--metric", dest="weights", choices=("volume", "surface"),
                   default=None,
                   help="inner product weights: the level-set area per tet (converges under "
                        "refinement) or the report's tet volumes (docs/implicit.md); default "
                        "that of hodge.ImplicitDecomposer; --metric is the former name")
    p.add_argument("--max-memory", metavar="SIZE",
                   help="memory budget of the band, e.g. 8G or 500M (default: the available "
                        "memory); a larger estimate is refused before anything is allocated, "
                        "naming the largest resolution that fits")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--out", metavar="DIR",
                   help="write the parts (npz, vtu) and a picture (png) to DIR (outputs "
                        "there are replaced; an input never is)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    _add_quiet(p)
    p.set_defaults(func=cmd_implicit)
    p = sub.add_parser("repair", help="make a defective triangle mesh manifold and oriented",
                       description="Remove degenerate and duplicate faces, fins (edges with "
                                   "3+ faces) and bow-ties (vertices with 2+ fans), orient "
                                   "consistently, optionally fill holes (MeshFix), and write "
                                   "the result; prints what changed and the Betti numbers "
                                   "before and after. The input is never overwritten.")
    p.add_argument("mesh", help="input triangle mesh")
    p.add_argument("out", help="output mesh file (a new path; the extension picks the format)")
    p.add_argument("--fill-holes", action="store_true", help="fill the holes (MeshFix)")
    p.add_argument("--force", action="store_true", help="replace OUT if it exists (never "
                                                        "the input)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    _add_quiet(p)
    p.set_defaults(func=cmd_repair)
    p = sub.add_parser("demo", help="implicit and explicit decompositions on built-in tori",
                       description="Implicit decomposition of a mixed field on the default "
                                   "band of the torus level set, then the explicit one on a "
                                   "built-in torus mesh, with their topology reports.")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--out", metavar="DIR", help="write the parts (npz, vtu) and pictures (png) "
                   "to DIR (default: ./hodge-demo)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _add_quiet(p)
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # progress goes to an interactive stderr (or when HODGE_PROGRESS=1), so that piped error
    # output stays the one-line reason

    wanted = sys.stderr.isatty() or os.environ.get("HODGE_PROGRESS") == "1"
    _PROGRESS["on"] = wanted and not (args.quiet or getattr(args, "json", False))
    _PROGRESS["t0"] = time.perf_counter()
    try:
        return args.func(args)
    # bad input, named reason: values, missing keys, files that cannot be read or written
    # (permissions, missing directories, names too long)
    except (ValueError, KeyError, NotImplementedError, OSError) as exc:
        if args.traceback:
            raise
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"hodge {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except Exception as exc:      # a failure of ours (e.g. a solver): one line, status 1
        if args.traceback:
            raise
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        print(f"hodge {args.command}: internal error: {type(exc).__name__}: {msg} "
              "(run with --traceback for details)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

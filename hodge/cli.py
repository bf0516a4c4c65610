"""The ``hodge`` command. Only calls the public API of ``dec``, ``meshing`` and ``hodge``.

Sub-commands:

* ``hodge topology MESH [--json]``: counts, Betti numbers (gudhi), Euler characteristic,
  genus, closed / manifold / orientable, boundary loops, components of a triangle or tet mesh;
* ``hodge demo [--json]``: the topology report of the built-in meshes (a torus surface and a
  thick torus shell of tets) with their cohomology generators; it becomes the implicit-torus
  decomposition when that lands.

Bad input (missing file, unreadable mesh, malformed cells) exits with status 2 and a one-line
reason on stderr, never a traceback (``--traceback`` shows it for debugging).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

TOPOLOGY_KEYS = ("vertices", "edges", "faces", "tets", "betti", "euler_characteristic",
                 "genus", "closed", "manifold", "orientable", "boundary_loops", "components")


def _topology_report(V, S) -> dict:
    from dec import SimplicialComplex

    sc = SimplicialComplex(S, points=V)
    summary = sc.summary()
    report = {k: summary[k] for k in TOPOLOGY_KEYS}
    report["betti_z3"] = sc.betti_numbers(3)
    return report


def _print_table(title: str, report: dict) -> None:
    print(title)
    width = max(len(k) for k in report)
    for k, v in report.items():
        if isinstance(v, bool):
            v = "yes" if v else "no"
        elif v is None:
            v = "-"
        print(f"  {k.ljust(width)}  {v}")


def cmd_topology(args) -> int:
    from meshing.io import read_mesh

    V, S, info = read_mesh(args.mesh)
    report = _topology_report(V, S)
    report["unreferenced_vertices"] = info["unreferenced_vertices"]
    if args.json:
        print(json.dumps(report))
    else:
        _print_table(f"topology of {args.mesh}", report)
    return 0


def cmd_demo(args) -> int:
    from dec import SimplicialComplex
    from dec import primitives as P
    from dec.cohomology import cohomology_basis

    out = {}
    for name, (V, S) in (("torus surface", P.torus()), ("thick torus shell (tets)",
                                                          P.thick_torus())):
        t0 = time.perf_counter()
        report = _topology_report(V, S)
        W = cohomology_basis(SimplicialComplex(S))
        report["cohomology_generators"] = int(W.shape[1])
        report["seconds"] = round(time.perf_counter() - t0, 3)
        out[name] = report
    if args.json:
        print(json.dumps(out))
    else:
        for name, report in out.items():
            _print_table(name, report)
        ok = all(r["cohomology_generators"] == r["betti"][1] for r in out.values())
        print(f"cohomology generators = b1 on every mesh: {'PASS' if ok else 'FAIL'}")
        if not ok:
            return 1
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hodge",
        description="Discrete exterior calculus and topology-checked Helmholtz-Hodge "
                    "decompositions.")
    parser.add_argument("--traceback", action="store_true",
                        help="show the Python traceback on errors")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("topology", help="topology report of a triangle or tet mesh file",
                       description="Counts, Betti numbers (gudhi), Euler characteristic, genus, "
                                   "closed/manifold/orientable, boundary loops, components.")
    p.add_argument("mesh", help="mesh file (.obj .off .ply .stl .vtu .vtk .msh .mesh)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_topology)
    p = sub.add_parser("demo", help="topology report of the built-in meshes",
                       description="Topology report and cohomology generators of a built-in "
                                   "torus surface and thick torus shell.")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, KeyError, NotImplementedError) as exc:   # bad input, named reason
        if args.traceback:
            raise
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"hodge {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

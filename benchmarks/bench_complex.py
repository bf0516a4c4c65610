"""Benchmark of the generic layer: complex build, boundary matrices, gudhi Betti numbers,
cohomology basis, peak memory, on triangle tori and thick torus shells of tets; then the
rank-1 weak Hodge Laplacian ``dec.laplacian(sc, 1, kind)`` for the two diagonal stars, its
cached second call, and for the Galerkin (Whitney) star, whose ``L_1`` is refused (its down
part needs a dense inverse), the mass matrix ``M_1 = star(sc, 1, "galerkin")`` and ``L_0``.

Each size runs in a fresh subprocess (so peak RSS is its own). The baseline, timed in the same
process, is libigl's C++ edge enumeration ``igl.edges`` (triangles) or one
``np.unique(axis=0)`` of all tet faces (tets): the ratio says how far the full face
enumeration with indices is from a bare one.

Usage: ``python benchmarks/bench_complex.py [--max 1e6] [--json]``
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time


def _torus_grid(faces: int):
    from dec import primitives as P

    n_minor = max(3, int(round(math.sqrt(faces / 8))))
    n_major = max(3, int(round(faces / (2 * n_minor))))
    return P.torus(n_major=n_major, n_minor=n_minor)


def _shell(tets: int):
    from dec import primitives as P

    # 6 tets per hex cell; cells = n_major * n_minor * n_layers with n_major = 2 n_minor
    n_layers = 2
    n_minor = max(3, int(round(math.sqrt(tets / (6 * n_layers * 2)))))
    n_major = max(3, int(round(tets / (6 * n_layers * n_minor))))
    return P.thick_torus(n_major=n_major, n_minor=n_minor, n_layers=n_layers)


def run_case(kind: str, size: int) -> dict:
    import numpy as np

    from dec import SimplicialComplex
    from dec.cohomology import cohomology_basis

    V, S = _torus_grid(size) if kind == "tri" else _shell(size)
    row = {"kind": kind, "size": len(S)}
    t = time.perf_counter()
    if kind == "tri":
        import igl

        igl.edges(S)
    else:
        faces = np.sort(np.concatenate([S[:, [0, 1, 2]], S[:, [0, 1, 3]], S[:, [0, 2, 3]],
                                        S[:, [1, 2, 3]]]), axis=1)
        np.unique(faces, axis=0)
    row["baseline_s"] = time.perf_counter() - t
    t = time.perf_counter()
    sc = SimplicialComplex(S, points=V)
    row["build_s"] = time.perf_counter() - t
    t = time.perf_counter()
    for k in range(1, sc.dim + 1):
        sc.boundary(k)
    row["boundary_s"] = time.perf_counter() - t
    t = time.perf_counter()
    row["betti"] = sc.betti_numbers(2)
    row["betti_s"] = time.perf_counter() - t
    t = time.perf_counter()
    W = cohomology_basis(sc)
    row["cohomology_s"] = time.perf_counter() - t
    row["generators"] = int(W.shape[1])
    row["total_s"] = row["build_s"] + row["boundary_s"] + row["betti_s"] + row["cohomology_s"]
    row["ratio_build_to_baseline"] = row["build_s"] / max(row["baseline_s"], 1e-9)
    row["peak_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    from dec import laplacian, star

    for name, call in (("L1_barycentric", lambda: laplacian(sc, 1, "barycentric")),
                       ("L1_circumcentric", lambda: laplacian(sc, 1, "circumcentric")),
                       ("M1_galerkin", lambda: star(sc, 1, "galerkin")),
                       ("L0_galerkin", lambda: laplacian(sc, 0, "galerkin")),
                       ("L1_cached", lambda: laplacian(sc, 1, "barycentric"))):
        t = time.perf_counter()
        try:
            call()
            row[f"{name}_s"] = time.perf_counter() - t
        except ValueError:              # e.g. a circumcentric star that is not invertible
            row[f"{name}_s"] = None
    row["peak_laplacian_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max", type=float, default=1e6, help="largest size (default 1e6)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--case", nargs=2, metavar=("KIND", "SIZE"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        print(json.dumps(run_case(args.case[0], int(float(args.case[1])))))
        return
    sizes = [s for s in (1e4, 1e5, 1e6) if s <= args.max]
    rows = []
    for kind in ("tri", "tet"):
        for s in sizes:
            out = subprocess.run([sys.executable, __file__, "--case", kind, str(int(s))],
                                 capture_output=True, text=True, check=True)
            rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    if args.json:
        print(json.dumps(rows))
        return
    head = (f"{'kind':4} {'size':>9} {'build':>7} {'bdry':>7} {'betti':>7} {'cohom':>7} "
            f"{'total':>7} {'base':>7} {'ratio':>6} {'peakMB':>7}  betti")
    print(head)
    for r in rows:
        print(f"{r['kind']:4} {r['size']:9d} {r['build_s']:7.2f} {r['boundary_s']:7.2f} "
              f"{r['betti_s']:7.2f} {r['cohomology_s']:7.2f} {r['total_s']:7.2f} "
              f"{r['baseline_s']:7.3f} {r['ratio_build_to_baseline']:6.1f} "
              f"{r['peak_MB']:7.0f}  {r['betti']}")
    for kind in ("tri", "tet"):
        rs = [r for r in rows if r["kind"] == kind]
        if len(rs) >= 2:
            a, b = rs[-2], rs[-1]
            k = math.log(b["total_s"] / a["total_s"]) / math.log(b["size"] / a["size"])
            print(f"{kind}: total time grows as n^{k:.2f} between {a['size']} and {b['size']}")
    print()
    print(f"{'kind':4} {'size':>9} {'L1bary':>7} {'L1circ':>7} {'M1gal':>7} {'L0gal':>7} "
          f"{'cached':>7} {'peakMB':>7}   (rank-1 Laplacian per star kind; cached 2nd call)")

    def cell(x):
        return f"{x:7.2f}" if x is not None else f"{'-':>7}"

    for r in rows:
        print(f"{r['kind']:4} {r['size']:9d} {cell(r['L1_barycentric_s'])} "
              f"{cell(r['L1_circumcentric_s'])} {cell(r['M1_galerkin_s'])} "
              f"{cell(r['L0_galerkin_s'])} {cell(r['L1_cached_s'])} "
              f"{r['peak_laplacian_MB']:7.0f}")


if __name__ == "__main__":
    main()

"""Benchmark of the explicit Helmholtz-Hodge decomposition (report Section 1).

For closed tori, genus-3 surfaces and an open surface (``holed``: a torus with 100 holes, the
tangential boundary condition) of about 1e4, 1e5, 1e6 (and 4e6 with ``--max 4e6``) faces:
operator build, the two factorisations, the harmonic basis (2g solves), the first
decomposition, each further field, peak memory, and in the same process a plain baseline:
``scipy.sparse.linalg.spsolve`` on the two pinned Poisson systems for one field, no factor
reuse, SciPy defaults. Each size runs in its own subprocess (peak RSS is its own); the mesh
is made by a further subprocess and read from a ``.npz`` (so that the peak is that of the
decomposition: cutting 100 holes out of a 1e6-face torus peaks at 6.2 GB by itself). The
harmonic basis is timed as the certified basis the decomposer keeps (no copy of it, which
``harmonic_basis()`` makes: 2.4 GB for 101 fields at 1e6 faces). ``--stages`` prints the
per-stage times of the report (``report["timings"]``) as well.

Usage: ``python benchmarks/bench_explicit.py [--max 1e6] [--baseline-max 1e6] [--json]
[--div-free complement,solve] [--batch [FACES ...]] [--amg [FACES ...]]`` (the issue's one
run: ``--baseline-max 1e6 --kinds torus --batch --amg``)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time


def _mesh(kind: str, faces: int):
    from dec import primitives as P

    if kind == "torus":
        n_minor = max(4, int(round(math.sqrt(faces / 4))))
        return P.torus(n_major=2 * n_minor, n_minor=n_minor)
    if kind == "holed":
        # an open surface: a torus with 100 holes along its outer equator (10 below 1e5 faces)
        n_minor = max(4, int(round(math.sqrt(faces / 4))))
        holes = 100 if faces >= 1e5 else 10
        return P.holed_torus(holes, hole_radius=0.025 if holes == 100 else 0.2,
                             n_major=2 * n_minor, n_minor=n_minor)
    # genus_surface(3, resolution=r) has about 136 r^2 faces
    r = max(1, int(round(math.sqrt(faces / 136))))
    return P.genus_surface(3, resolution=r, smooth=10)


def _mesh_file(kind: str, size: int) -> str:
    """Path of a ``.npz`` holding the mesh, made once by a subprocess."""
    import os
    import tempfile

    path = os.path.join(tempfile.gettempdir(), f"dec_hodge_bench_{kind}_{size}.npz")
    if not os.path.exists(path):
        subprocess.run([sys.executable, __file__, "--make-mesh", kind, str(size), path],
                       check=True)
    return path


def run_case(kind: str, size: int, baseline: bool, mesh_file: str | None = None,
             div_free: str = "complement") -> dict:
    import numpy as np
    import scipy.sparse.linalg as spla

    from hodge import Decomposer
    from hodge import operators as ops

    if mesh_file:
        with np.load(mesh_file) as z:
            V, F = z["V"], z["F"]
    else:
        V, F = _mesh(kind, size)
    rng = np.random.default_rng(0)
    n = ops.face_normals(V, F)

    def field():
        v = rng.standard_normal((len(F), 3))
        return v - np.einsum("ij,ij->i", v, n)[:, None] * n

    row = {"kind": kind, "faces": len(F), "div_free": div_free}
    t = time.perf_counter()
    dcp = Decomposer(V, F, div_free=div_free)
    dcp.L_V  # noqa: B018 - builds the operators (JG_E and L_E only for div_free="solve")
    row["operators_s"] = time.perf_counter() - t
    t = time.perf_counter()
    dcp._solver_V  # noqa: B018
    if div_free == "solve":           # the complement mode factors L_E only for g
        dcp._solver_E  # noqa: B018
    row["factor_s"] = time.perf_counter() - t
    t = time.perf_counter()
    topo = dcp.topology
    row["topology_s"] = time.perf_counter() - t
    t = time.perf_counter()
    H = dcp._harmonic_matrix()            # the certified basis, kept by the decomposer
    row["harmonic_basis_s"] = time.perf_counter() - t
    first, further = field(), [field() for _ in range(3)]     # made before the timings
    t = time.perf_counter()
    res = dcp.decompose(first)
    row["first_field_s"] = time.perf_counter() - t
    t = time.perf_counter()
    for v in further:
        dcp.decompose(v)
    row["further_field_s"] = (time.perf_counter() - t) / 3
    row["total_s"] = sum(row[k] for k in ("operators_s", "factor_s", "topology_s",
                                          "harmonic_basis_s", "first_field_s"))
    row["genus"] = topo["genus"]
    row["harmonic_dim"] = int(H.shape[1])
    row["stages"] = {k: round(v, 3) for k, v in res.report["timings"].items()}
    row["orthogonality"] = res.report["orthogonality_residual"]
    row["reconstruction"] = res.report["reconstruction_residual"]
    row["backend"] = res.report["backend"]
    row["peak_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if baseline:
        x = field().reshape(-1)
        t = time.perf_counter()
        for A, b in ((dcp.L_V, dcp.D @ x), (dcp.L_E, dcp.C @ x)):
            A = A.tolil()
            A[0, :] = 0
            A[:, 0] = 0
            A[0, 0] = 1.0
            b = b - b.mean()
            b[0] = 0.0
            spla.spsolve(A.tocsc(), b)
        row["baseline_spsolve_s"] = time.perf_counter() - t
        row["ratio_further_to_baseline"] = row["further_field_s"] / row["baseline_spsolve_s"]
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max", type=float, default=1e6)
    ap.add_argument("--baseline-max", type=float, default=1e6)
    ap.add_argument("--kinds", default="torus,genus3,holed")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--stages", action="store_true",
                    help="print the per-stage times of the first field's report")
    ap.add_argument("--div-free", default="complement",
                    help="comma-separated modes of Decomposer(div_free=...): complement "
                         "(default), solve")
    ap.add_argument("--batch", type=float, nargs="*", default=None, metavar="FACES",
                    help="also the batch row: 100 further fields through decompose_many at "
                         "these sizes (benchmarks/bench_many.py; default 1e6 when given "
                         "without sizes)")
    ap.add_argument("--amg", type=float, nargs="*", default=None, metavar="FACES",
                    help="also the AMG rows at these sizes (benchmarks/bench_amg.py: time, "
                         "memory, and agreement with the direct parts up to 1e6; default "
                         "1e6 1e7 when given without sizes)")
    ap.add_argument("--case", nargs=5, help=argparse.SUPPRESS)
    ap.add_argument("--make-mesh", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.make_mesh:
        import numpy as np

        kind, size, path = args.make_mesh
        V, F = _mesh(kind, int(size))
        np.savez(path, V=V, F=F)
        return
    if args.case:
        kind, size, base, path, mode = args.case
        print(json.dumps(run_case(kind, int(float(size)), base == "1", path, mode)))
        return
    sizes = [s for s in (1e4, 1e5, 1e6, 4e6) if s <= args.max]
    rows = []
    cases = [(k, m) for k in args.kinds.split(",") for m in args.div_free.split(",")]
    for kind, mode in cases:
        for s in sizes:
            base = "1" if s <= args.baseline_max else "0"
            path = _mesh_file(kind, int(s))
            out = subprocess.run([sys.executable, __file__, "--case", kind, str(int(s)), base,
                                  path, mode], capture_output=True, text=True)
            if out.returncode != 0:
                print(f"{kind} {int(s)}: failed: {out.stderr.strip().splitlines()[-1:]}")
                continue
            rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    if args.json:
        print(json.dumps(rows))
        return
    print(f"{'mesh':6} {'div_free':10} {'faces':>8} {'ops':>6} {'factor':>6} {'topo':>6} "
          f"{'harm':>6} "
          f"{'1st':>6} {'next':>6} {'total':>6} {'spsolve':>8} {'ratio':>6} {'MB':>6} "
          f"{'2g':>3} {'ortho':>8} {'recon':>8}")
    for r in rows:
        base = r.get("baseline_spsolve_s")
        base_s = f"{base:8.2f}" if base else "       -"
        ratio_s = f"{r['ratio_further_to_baseline']:6.3f}" if base else "     -"
        print(f"{r['kind']:6} {r['div_free']:10} {r['faces']:8d} {r['operators_s']:6.2f} "
              f"{r['factor_s']:6.2f} "
              f"{r['topology_s']:6.2f} {r['harmonic_basis_s']:6.2f} {r['first_field_s']:6.2f} "
              f"{r['further_field_s']:6.2f} {r['total_s']:6.2f} "
              f"{base_s} {ratio_s} "
              f"{r['peak_MB']:6.0f} {r['harmonic_dim']:3d} {r['orthogonality']:8.1e} "
              f"{r['reconstruction']:8.1e}")
    print(f"backend: {rows[0]['backend'] if rows else '-'}")
    if args.stages:
        for r in rows:
            print(f"{r['kind']} {r['div_free']} {r['faces']}: " + ", ".join(f"{k} {v:.2f}"
                                                      for k, v in r["stages"].items()))
    for kind, mode in cases:
        rs = [r for r in rows if r["kind"] == kind and r["div_free"] == mode]
        if len(rs) >= 2:
            a, b = rs[-2], rs[-1]
            k = math.log(b["total_s"] / a["total_s"]) / math.log(b["faces"] / a["faces"])
            # least-squares slope of log time over every size
            x = [math.log(r["faces"]) for r in rs]
            y = [math.log(r["total_s"]) for r in rs]
            mx, my = sum(x) / len(x), sum(y) / len(y)
            fit = sum((u - mx) * (w - my) for u, w in zip(x, y, strict=True)) / sum(
                (u - mx) ** 2 for u in x)
            print(f"{kind} ({mode}): total time grows as n^{k:.2f} between {a['faces']} and "
                  f"{b['faces']}; fitted over {len(rs)} sizes: n^{fit:.2f}")
    here = os.path.dirname(os.path.abspath(__file__))
    if args.batch is not None:
        sizes = ",".join(str(int(f)) for f in (args.batch or [1e6]))
        print("\nbatch (benchmarks/bench_many.py, 100 further fields, 1 BLAS thread):",
              flush=True)
        subprocess.run([sys.executable, os.path.join(here, "bench_many.py"), "--sizes", sizes,
                        "--fields", "100", "--sequential", "5", "--blas-threads", "1"],
                       check=False)
    if args.amg is not None:
        faces = [str(int(f)) for f in (args.amg or [1e6, 1e7])]
        print("\nAMG backend (benchmarks/bench_amg.py; agreement with the direct parts where "
              "both run):", flush=True)
        subprocess.run([sys.executable, os.path.join(here, "bench_amg.py"), "--faces", *faces,
                        "--direct-max", "1e6", "--memory-limit", "22"], check=False)


if __name__ == "__main__":
    main()

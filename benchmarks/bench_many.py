"""Benchmark of many fields on one mesh: ``Decomposer.decompose_many`` (block solves) against
sequential ``decompose`` calls in the same process, and the memory of each stage.

For each size (closed tori of about 1e5 and 1e6 faces), in its own subprocess (so that peak
RSS is its own):

* ``first_s``: ``Decomposer(V, F)`` plus the first field (operators, both factors, the
  harmonic basis and its certificate, one decomposition);
* ``many_s``: ``--fields`` further fields through ``decompose_many`` (an iterator, so that
  results are dropped as they come: the time is the decomposition's, not the list's), per
  field and in total;
* ``sequential_s``: ``--sequential`` further fields through ``decompose`` one by one, per
  field; ``ratio`` = many per field / sequential per field;
* memory: RSS after each stage (mesh, setup, operators, factor L_V, harmonic
  basis and certificate, first field, many fields) as bytes per face above the previous
  stage, and the peak RSS (``ru_maxrss``).

The fields cycle through 10 random tangent fields made in advance (each solve is
independent; this keeps the inputs out of the memory figures). Before the timings a
two-field run on a small torus loads the compiled passes of :mod:`dec.kernels` (numba
compiles them once per installation, about 15 s, and caches them on disk); ``many_s``
includes everything else the first chunks pay: the block pool's first allocations and the
weights of the checks.

Usage: ``python benchmarks/bench_many.py [--sizes 1e5,1e6] [--fields 100] [--sequential 100]
[--chunk-size N] [--blas-threads N] [--json]``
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


def _rss() -> int:
    import psutil

    return psutil.Process().memory_info().rss


def run_case(faces: int, n_fields: int, n_sequential: int, chunk_size) -> dict:
    import numpy as np

    from dec import primitives as P
    from hodge import Decomposer
    from hodge import operators as ops

    # the compiled passes of dec.kernels (numba) are compiled once per installation and
    # cached on disk; a small warm-up loads them, so that the timings below do not include it
    Vw, Fw = P.torus(n_major=16, n_minor=8)
    Decomposer(Vw, Fw).decompose_many(np.zeros((2, len(Fw), 3)))
    rss = {"start": _rss()}
    n_minor = max(4, int(round(math.sqrt(faces / 4))))
    V, F = P.torus(n_major=2 * n_minor, n_minor=n_minor)
    normals = ops.face_normals(V, F)
    v = np.random.default_rng(0).standard_normal((10, len(F), 3))
    v -= np.einsum("kij,ij->ki", v, normals)[..., None] * normals
    del normals
    rss["mesh and fields"] = _rss()
    row = {"faces": len(F)}
    t = time.perf_counter()
    dcp = Decomposer(V, F)
    rss["setup"] = _rss()
    dcp.L_V  # noqa: B018 - the operators (JG_E and L_E only if div_free="solve")
    rss["operators"] = _rss()
    dcp.range_solver("curl_free")
    rss["factor L_V"] = _rss()
    dcp.certificate  # noqa: B018 - topology, harmonic basis and its certificate
    rss["harmonic basis"] = _rss()
    first = dcp.decompose(v[0])
    row["first_s"] = time.perf_counter() - t
    rss["first field"] = _rss()
    assert first.report.passed
    row["chunk"] = dcp.many_chunk_size(chunk_size)
    t = time.perf_counter()
    worst, passed = 0.0, True
    for res in dcp.decompose_many((v[i % 10] for i in range(n_fields)),
                                  chunk_size=chunk_size):
        worst = max(worst, res.report.reconstruction_residual,
                    res.report.orthogonality_residual)
        passed &= res.report.passed
    row["many_s"] = time.perf_counter() - t
    row["many_per_field_s"] = row["many_s"] / n_fields
    row["many_fields"] = n_fields
    row["many_all_passed"] = bool(passed)
    row["many_worst_residual"] = worst
    rss["many fields"] = _rss()
    del res
    t = time.perf_counter()
    for i in range(n_sequential):
        dcp.decompose(v[i % 10])
    row["sequential_fields"] = n_sequential
    row["sequential_per_field_s"] = (time.perf_counter() - t) / max(n_sequential, 1)
    row["ratio"] = row["many_per_field_s"] / row["sequential_per_field_s"]
    row["peak_rss_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e9
    names = list(rss)
    row["bytes_per_face"] = {names[i]: (rss[names[i]] - rss[names[i - 1]]) / len(F)
                             for i in range(1, len(names))}
    row["stage_timings"] = {k: round(val, 3) for k, val in dcp.timings.items()}
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e5,1e6")
    ap.add_argument("--fields", type=int, default=100)
    ap.add_argument("--sequential", type=int, default=100)
    ap.add_argument("--chunk-size", type=int)
    ap.add_argument("--blas-threads", type=int, help="OPENBLAS/OMP/MKL_NUM_THREADS of the "
                    "runs (default: the environment's; 1 is faster on a loaded machine)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--case", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        print(json.dumps(run_case(int(float(args.case)), args.fields, args.sequential,
                                  args.chunk_size)))
        return
    rows = []
    for size in args.sizes.split(","):
        cmd = [sys.executable, __file__, "--case", size, "--fields", str(args.fields),
               "--sequential", str(args.sequential)]
        if args.chunk_size:
            cmd += ["--chunk-size", str(args.chunk_size)]
        env = dict(os.environ)
        if args.blas_threads:
            for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
                env[var] = str(args.blas_threads)
        out = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
        if not args.json:
            r = rows[-1]
            print(f"{r['faces']:>9} faces  first {r['first_s']:7.2f} s  "
                  f"{r['many_fields']} fields (chunks of {r['chunk']}) {r['many_s']:7.2f} s "
                  f"= {r['many_per_field_s']:.3f} s/field  sequential "
                  f"{r['sequential_per_field_s']:.3f} s/field ({r['sequential_fields']})  "
                  f"ratio {r['ratio']:.2f}  peak {r['peak_rss_gb']:.2f} GB  "
                  f"passed {r['many_all_passed']}", flush=True)
            print("           bytes/face: " + ", ".join(
                f"{k} {val:.0f}" for k, val in r["bytes_per_face"].items()), flush=True)
    if args.json:
        print(json.dumps(rows))


if __name__ == "__main__":
    main()

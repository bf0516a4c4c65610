"""Benchmark of the AMG-CG backend (dec.amg) against the direct factors on large tori.

For a torus ``torus(n_major=2k, n_minor=k)`` (``4 k^2`` faces, ``2 k^2`` vertices, ``6 k^2``
edges; genus 1, so 2 harmonic fields), each backend runs in its own subprocess (its own peak
RSS): operators, the two factors (direct) or hierarchies (AMG), topology, the certified
harmonic basis, the first field, a further field; after each stage the resident and peak
memory (``VmRSS``, ``VmHWM`` of /proc/self/status). AMG rows give the CG iterations and the
final true relative residual of the last solve of each Laplacian. Each subprocess saves its
parts, the parent reports the relative difference of the AMG parts from the direct ones
(``|x_amg - x_direct| / |x_direct|`` per part, and the largest). One BLAS thread in each
subprocess (the machine has 2 cores shared with other work).

Usage: ``python benchmarks/bench_amg.py [--faces 1e6 1e7] [--direct-max 1e6] [--json]
[--memory-limit GB] [--laplacians-only] [--div-free complement|solve]``
(``--direct-max``: largest size also run with the direct backend; ``--laplacians-only``:
the AMG setup and solves of the two Laplacians alone).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

#: Parts and potentials compared between the backends.
PARTS = ("curl_free", "div_free", "harmonic", "f", "g")
STAGES = ("operators", "factor_L_V", "factor_L_E", "topology", "harmonic_basis", "first_field",
          "further_field")


def _memory_gb() -> tuple[float, float]:
    """(VmRSS, VmHWM) of this process in GB."""
    out = {}
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(("VmRSS:", "VmHWM:")):
                key, value = line.split(":")
                out[key] = int(value.split()[0]) / 1e6
    return out.get("VmRSS", 0.0), out.get("VmHWM", 0.0)


def run_case(faces: int, backend: str, out_path: str, div_free: str = "complement") -> dict:
    import numpy as np

    from dec import primitives as P
    from hodge import Decomposer
    from hodge import operators as ops

    k = max(4, int(round(math.sqrt(faces / 4))))
    V, F = P.torus(n_major=2 * k, n_minor=k)
    n = ops.face_normals(V, F)
    rng = np.random.default_rng(0)

    def field():
        v = rng.standard_normal((len(F), 3))
        return v - np.einsum("ij,ij->i", v, n)[:, None] * n

    row = {"backend": backend, "faces": len(F), "stages": {}}
    t_all = time.perf_counter()

    def stage(name, fn):
        t = time.perf_counter()
        out = fn()
        rss, hwm = _memory_gb()
        row["stages"][name] = {"s": round(time.perf_counter() - t, 2), "rss_GB": round(rss, 2),
                               "peak_GB": round(hwm, 2)}
        print(f"{name}: {row['stages'][name]}", file=sys.stderr, flush=True)
        return out

    dcp = Decomposer(V, F, backend=None if backend == "direct" else backend,
                     div_free=div_free)
    row["div_free"] = div_free
    stage("operators", lambda: dcp.L_V)
    stage("factor_L_V", lambda: dcp._solver_V)
    if div_free == "solve":            # the complement mode needs L_E only for g
        stage("factor_L_E", lambda: dcp._solver_E)
    stage("topology", lambda: dcp.topology)
    H = stage("harmonic_basis", dcp._harmonic_matrix)
    v = field()
    res = stage("first_field", lambda: dcp.decompose(v))
    row["total_s"] = round(time.perf_counter() - t_all, 2)
    stage("further_field", lambda: dcp.decompose(field()))
    row["harmonic_dim"] = int(H.shape[1])
    row["status"] = res.report["status"]
    row["orthogonality"] = res.report["orthogonality_residual"]
    row["reconstruction"] = res.report["reconstruction_residual"]
    row["peak_GB"] = round(_memory_gb()[1], 2)
    from dec.amg import estimate_direct_nbytes

    solvers = [("L_V", dcp._solver_V)] + ([("L_E", dcp._solver_E)] if div_free == "solve"
                                          else [])
    for key, solver in solvers:
        f = solver.factor
        # after the timings: CHOLMOD's count extracts L (seconds at 1e6 faces)
        info = {"backend": solver.backend, "nbytes_GB": round(solver.nbytes / 1e9, 3),
                "direct_estimate_GB": round(estimate_direct_nbytes(
                    solver._reduced) / 1e9, 3)}
        if hasattr(f, "info"):
            i = f.info()
            info.update(levels=i["levels"], operator_complexity=round(i["operator_complexity"],
                                                                      3),
                        setup_s=round(i["setup_time"], 2), last_iterations=i["last_iterations"],
                        last_residual=i["last_residual"], rtol=i["rtol"])
        row[key] = info
    np.savez(out_path, coefficients=np.asarray(res.report["harmonic_coefficients"]),
             **{p: getattr(res, p) for p in ("curl_free", "div_free", "harmonic")},
             f=res.f, **({"g": res.g} if div_free == "solve" else {}))
    return row


def run_laplacians(faces: int) -> dict:
    """The solver alone at a size whose full decomposition does not fit: the two pinned
    Laplacians of the torus (the decomposer's operators are dropped once they are cut out),
    the AMG setup of each, one solve with a random consistent right-hand side and one with a
    block of 2 (the harmonic basis), time, iterations, residual, memory."""
    import gc

    import numpy as np

    from dec import primitives as P
    from dec.solvers import SingularSPDSolver
    from hodge import Decomposer

    k = max(4, int(round(math.sqrt(faces / 4))))
    V, F = P.torus(n_major=2 * k, n_minor=k)
    row = {"backend": "amg (Laplacians only)", "faces": len(F), "stages": {}}
    t = time.perf_counter()
    dcp = Decomposer(V, F, backend="amg")
    mats = {"L_V": dcp.L_V, "L_E": dcp.L_E}
    row["operators_s"] = round(time.perf_counter() - t, 2)
    del dcp, V, F
    gc.collect()
    rng = np.random.default_rng(0)
    for name, L in mats.items():
        n = L.shape[0]
        t = time.perf_counter()
        s = SingularSPDSolver(L, np.zeros(n, dtype=np.int64), "amg")
        setup = time.perf_counter() - t
        out = {"unknowns": n, "setup_s": round(setup, 2)}
        for cols in (1, 2):
            b = rng.standard_normal((n, cols))
            b -= b.mean(axis=0)
            t = time.perf_counter()
            s.solve(b[:, 0] if cols == 1 else b)
            out[f"solve{cols}_s"] = round(time.perf_counter() - t, 2)
            out[f"solve{cols}_iterations"] = s.last_iterations
            out[f"solve{cols}_residual"] = s.factor.last_residual
        out["hierarchy_GB"] = round(s.nbytes / 1e9, 3)
        out["rss_GB"], out["peak_GB"] = (round(x, 2) for x in _memory_gb())
        row["stages"][name] = out
        print(f"{name}: {out}", file=sys.stderr, flush=True)
        del s
        gc.collect()
    row["peak_GB"] = round(_memory_gb()[1], 2)
    return row


def _agreement(amg_path: str, direct_path: str) -> dict:
    import numpy as np

    out = {}
    with np.load(amg_path) as a, np.load(direct_path) as d:
        for key in PARTS:
            if key not in a or key not in d:
                continue
            out[key] = float(np.linalg.norm(a[key] - d[key]) / np.linalg.norm(d[key]))
        v = d["curl_free"] + d["div_free"] + d["harmonic"]
        out["harmonic_vs_field"] = float(np.linalg.norm(a["harmonic"] - d["harmonic"])
                                         / np.linalg.norm(v))
        out["coefficients"] = float(np.abs(a["coefficients"] - d["coefficients"]).max()
                                    / np.abs(d["coefficients"]).max())
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--faces", type=float, nargs="+", default=[1e6])
    ap.add_argument("--direct-max", type=float, default=1e6)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--laplacians-only", action="store_true",
                    help="only the AMG setup and solves of the two Laplacians (in this "
                         "process; for sizes whose whole decomposition does not fit)")
    ap.add_argument("--memory-limit", type=float, default=None, metavar="GB",
                    help="address-space limit of each case (RLIMIT_AS): a MemoryError row "
                         "instead of the machine's OOM killer")
    ap.add_argument("--div-free", default="complement", choices=("complement", "solve"),
                    help="Decomposer(div_free=...): complement (default; L_E not factored) "
                         "or solve (both Laplacians, and g compared)")
    ap.add_argument("--case", nargs=4, metavar=("FACES", "BACKEND", "OUT", "DIV_FREE"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case and args.memory_limit:
        import resource

        limit = int(args.memory_limit * 1e9)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    if args.case:
        print(json.dumps(run_case(int(float(args.case[0])), args.case[1], args.case[2],
                                  args.case[3])))
        return
    if args.laplacians_only:
        for faces in args.faces:
            print(json.dumps(run_laplacians(int(faces))), flush=True)
        return
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    rows = []
    for faces in args.faces:
        paths = {}
        for backend in (["direct"] if faces <= args.direct_max else []) + ["amg"]:
            path = os.path.join(tempfile.gettempdir(), f"dec_bench_amg_{backend}_{int(faces)}.npz")
            cmd = [sys.executable, __file__, "--case", str(int(faces)), backend, path,
                   args.div_free]
            if args.memory_limit:
                cmd += ["--memory-limit", str(args.memory_limit)]
            out = subprocess.run(cmd, capture_output=True, text=True, env=env)
            if out.returncode:
                err = out.stderr.strip().splitlines()
                rows.append({"backend": backend, "faces": int(faces),
                             "error": [ln for ln in err if ln.startswith(tuple(STAGES))]
                             + err[-1:]})
                print(json.dumps(rows[-1]), flush=True)
                continue
            row = json.loads(out.stdout.strip().splitlines()[-1])
            paths[backend] = path
            rows.append(row)
            if backend == "amg" and "direct" in paths:
                row["agreement"] = _agreement(path, paths["direct"])
            print(json.dumps(row) if args.json else _line(row), flush=True)
    if not args.json:
        print()
        print(_table(rows))


def _line(row: dict) -> str:
    return f"{row['faces']:>9} {row['backend']:>6}: " + ", ".join(
        f"{k} {v['s']} s ({v['peak_GB']} GB)" for k, v in row["stages"].items())


def _table(rows: list[dict]) -> str:
    head = (f"{'faces':>9} {'backend':>7} {'ops s':>6} {'L_V s':>6} {'L_E s':>6} {'topo s':>6} "
            f"{'basis s':>7} {'field1 s':>8} {'total s':>7} {'next s':>6} {'peak GB':>7} "
            f"{'its V/E':>7} {'res V/E':>17} {'max rel diff':>12}")
    lines = [head, "-" * len(head)]
    for r in rows:
        if "error" in r:
            lines.append(f"{r['faces']:>9} {r['backend']:>7} error: {r['error']}")
            continue
        s = r["stages"]
        its = res = "-"
        le = r.get("L_E", {})
        if "last_iterations" in r["L_V"]:
            its = f"{r['L_V']['last_iterations']}/{le.get('last_iterations', '-')}"
            res = f"{r['L_V']['last_residual']:.1e}/" + (
                f"{le['last_residual']:.1e}" if "last_residual" in le else "-")
        agree = r.get("agreement")
        diff = "-" if agree is None else f"{max(agree[k] for k in PARTS if k in agree):.1e}"
        fle = s["factor_L_E"]["s"] if "factor_L_E" in s else "-"
        lines.append(f"{r['faces']:>9} {r['backend']:>7} {s['operators']['s']:>6} "
                     f"{s['factor_L_V']['s']:>6} {fle:>6} "
                     f"{s['topology']['s']:>6} {s['harmonic_basis']['s']:>7} "
                     f"{s['first_field']['s']:>8} {r['total_s']:>7} "
                     f"{s['further_field']['s']:>6} {r['peak_GB']:>7} {its:>7} {res:>17} "
                     f"{diff:>12}")
    return "\n".join(lines)


if __name__ == "__main__":
    main()

"""Benchmark of the sparse implicit Helmholtz-Hodge decomposition (report Section 2).

For the torus and the genus-3 tetrahedron wireframe, at about 1e3, 3e3, 1e4, 3e4, 1e5 (and 3e5,
1e6 with ``--max 1e6``) band tets: seconds per stage (``band``: :func:`meshing.tet_band` with its
topology check; ``ops``: the operators; ``fgrad``/``frot``: the two factorisations; ``harm``: the
basis of ker H2 and the 2g harmonic fields; ``1st``: the first decomposition of a random field,
without the stages above; ``2nd``: a second field, every factor reused), total, its CPU
seconds (``cpu``: below the wall time when other processes take the cores), peak memory
(``ru_maxrss`` of a fresh subprocess per case), dim ker H2, number of harmonic fields, spectral
gap, orthogonality residual and the certificate's status (``cert``; the JSON rows also hold
the Rayleigh count); and the fitted exponent of total time against tets (log-log slope
between the two largest sizes, and ``np.polyfit`` over the sizes >= 1e4). The issue-11 target
line asks for the 1e6 wireframe in < 60 s and < 8 GB with its certificate passing and the
total growing at most like n^1.2.

Baseline, in the same run: the dense oracle ``tests/oracle/implicit_reference.py``
(``ReferenceImplicit``, compared with the sparse decomposer in the report's settings:
``weights="volume", remainder="separate"``)
(O(k^3) time, O(k^2) memory) on the sizes up to ``--ref-max`` tets, each in its own subprocess
(so that its gigabytes do not count in the sparse row's peak): its seconds (operators, the
curl-free and divergence-free projections and the harmonic basis), the ratio dense / sparse
(sparse: every stage but the band) and the max relative difference
``max|sparse - dense| / max|dense|`` of the curl-free, divergence-free and harmonic parts.

Band sizes. Tets grow like resolution**2 for these crossing-tet bands, but a band must pass its
topology check, and the small ones often do not. The table :data:`CASES` was found by scanning
resolutions (and, for the smallest torus, shifts of the default box by a fraction of a cell):
no default torus band passes below 1008 tets (resolution 11, box shifted by half a cell in x
and y; resolutions <= 13 fail on the default box), and no wireframe band passes below 2988 tets
(resolution 12; 14 and 16 fail, everything from 17 on passes), so the wireframe has no 1e3
row. If a listed resolution no longer passes, the next ones are tried. Hence ``--ref-max``
defaults to 1100: the torus's smallest band only (the dense oracle takes about 5 min and 3.5 GB
there on 2 cores); 0 skips the reference.

``--keep-freed-memory`` runs each case with glibc keeping freed memory in the process
(:data:`KEEP_FREED_MEMORY`), to measure what touching fresh memory costs (on the 2-core
virtual machine of these measurements, whose freed pages go back to its host, 2-3 s per GB).

``--demo`` also times the command ``hodge demo`` (wall time, interpreter start, imports and
its pictures included) and, in a fresh interpreter with the imports excluded, the implicit
part of it (the default torus band, the decomposer and one random field with its
certificate).

Usage: ``python benchmarks/bench_implicit.py [--max 1e5] [--ref-max 1100]
[--shapes torus wireframe] [--demo] [--keep-freed-memory] [--json]``. The issue-11 target
line (wireframe at 1e6 tets) needs ``--max 1e6 --shapes wireframe``.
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

# target tets -> (resolution, shift of the default box in cells, or None)
CASES = {
    "torus": {1e3: (11, (0.5, 0.5, 0.0)), 3e3: (19, None), 1e4: (34, None),
              3e4: (60, None), 1e5: (107, None), 3e5: (186, None), 1e6: (340, None)},
    "wireframe": {3e3: (12, None), 1e4: (22, None), 3e4: (39, None), 1e5: (71, None),
                  3e5: (122, None), 1e6: (223, None)},
}
TARGETS = (1e3, 3e3, 1e4, 3e4, 1e5, 3e5, 1e6)
SEED = 1


def _band(shape: str, target: float):
    """Build the band of :data:`CASES`; returns (band, resolution, shift, seconds)."""
    import numpy as np

    import meshing
    from dec import TopologyError
    from meshing import shapes

    res0, shift = CASES[shape][target]
    phi = getattr(shapes, shape)()
    b0 = np.asarray(phi.bounds, dtype=np.float64)
    last = None
    for res in (res0, res0 + 1, res0 + 2, res0 + 3):
        bounds = None
        if shift is not None:
            h = float((b0[1] - b0[0]).max()) / res
            bounds = b0 + np.asarray(shift) * h
        t = time.perf_counter()
        try:
            band = meshing.tet_band(phi, resolution=res, bounds=bounds)
        except TopologyError as e:
            last = e
            continue
        return band, res, shift, time.perf_counter() - t
    raise last


def _fields(k: int):
    import numpy as np

    rng = np.random.default_rng(SEED)
    return rng.standard_normal((k, 3)), rng.standard_normal((k, 3))


def run_case(shape: str, target: float) -> dict:
    from hodge.implicit import ImplicitDecomposer

    cpu0 = time.process_time()
    band, res, shift, band_s = _band(shape, target)
    v1, v2 = _fields(len(band.T))
    stages = {}
    t = time.perf_counter()
    dcp = ImplicitDecomposer(band)
    stages["operators"] = time.perf_counter() - t
    # each stage forced in turn (all are cached properties built on first use), so that the
    # harmonic space does not count the factorisations it would otherwise trigger
    for name, build in (("factor_grad", lambda: dcp._solve_grad),
                        ("factor_rot", lambda: dcp._solve_rot),
                        ("harmonic_space", dcp.harmonic_basis)):
        t = time.perf_counter()
        build()
        stages[name] = time.perf_counter() - t
    t = time.perf_counter()
    out = dcp.decompose(v1)
    first_s = time.perf_counter() - t
    cpu_s = time.process_time() - cpu0                  # of what total_s times
    t = time.perf_counter()
    out2 = dcp.decompose(v2)
    second_s = time.perf_counter() - t
    rep = out.report
    decomp = sum(stages.values()) + first_s
    return {
        "shape": shape, "target": target, "resolution": res, "shift": shift,
        "tets": len(band.T), "vertices": len(band.V), "surface_faces": len(band.F0),
        "band_s": band_s, "band_timings": dict(band.timings), **{f"{k}_s": v for k, v in
                                                                   stages.items()},
        "first_field_s": first_s, "solve_s": rep["timings"]["solve"], "second_field_s": second_s,
        "decomposition_s": decomp, "total_s": band_s + decomp, "cpu_s": cpu_s,
        "peak_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "genus": rep["genus"], "ker_H2_dim": rep["ker_H2_dim"],
        "harmonic_dim": rep["harmonic_dim"], "spectral_gap": rep["spectral_gap"],
        "rayleigh_quotients": rep["rayleigh_quotients"],
        "orthogonality": rep["orthogonality_residual"],
        "orthogonality_2nd": out2.report["orthogonality_residual"],
        "reconstruction": rep["reconstruction_residual"],
        "kernel_remainder": rep["kernel_remainder"], "tangential": rep["tangential_residual"],
        "harmonic_status": rep["harmonic_status"],
        "rayleigh_count": _check_value(rep, "Rayleigh count"),
        "rayleigh_h2": rep["rayleigh_h2"],
        "refinement_steps": rep["refinement_steps"], "backend": rep["backend"],
    }


def _check_value(rep, prefix: str):
    """The value of the certificate check whose name starts with ``prefix`` (None if absent)."""
    for c in rep.certificate.checks:
        if c.name.startswith(prefix):
            return c.value
    return None


def run_reference(shape: str, target: float) -> dict:
    """Sparse and dense decomposition of the same field on the same band, compared."""
    import numpy as np

    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
    from oracle.implicit_reference import ReferenceImplicit

    from hodge.implicit import ImplicitDecomposer

    band, res, _, _ = _band(shape, target)
    v1, _ = _fields(len(band.T))
    t = time.perf_counter()
    # the oracle transcribes the report: its volume weights, the kernel remainder kept apart
    # (the sparse defaults, surface weights with the remainder in the curl-free part, are
    # other parts by design)
    dcp = ImplicitDecomposer(band, weights="volume", remainder="separate")
    out = dcp.decompose(v1)
    sparse_s = time.perf_counter() - t
    x = v1.reshape(-1)
    t = time.perf_counter()
    ref = ReferenceImplicit(band.V, band.T, band.values - band.level, band.surface)
    cf = ref.curl_free(x)
    df = ref.div_free(x)
    B = ref.harmonic_basis(2 * dcp.genus)
    dense_s = time.perf_counter() - t
    MT = dcp.mass["M_T"]
    MB = MT[:, None] * B                                   # M_T-orthogonal projection on Im B
    h = B @ np.linalg.solve(B.T @ MB, MB.T @ x)

    def rel(a, b):
        return float(np.abs(a.reshape(-1) - b).max() / max(np.abs(b).max(), 1e-300))

    return {"shape": shape, "target": target, "resolution": res, "tets": len(band.T),
            "sparse_s": sparse_s, "dense_s": dense_s, "ratio": dense_s / sparse_s,
            "curl_free_diff": rel(out.curl_free, cf), "div_free_diff": rel(out.div_free, df),
            "harmonic_diff": rel(out.harmonic, h),
            "dense_ker_H2_dim": int(ref.ker_H2.shape[1]),
            "sparse_ker_H2_dim": out.report["ker_H2_dim"],
            "dense_peak_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


#: Environment of ``--keep-freed-memory``: glibc serves every allocation from its heap and
#: never gives freed memory back to the kernel, so that memory freed and allocated again is
#: not fresh (on a virtual machine that reports free pages to its host, touching fresh
#: memory costs 2-3 s per GB; see docs/implicit.md). The process keeps its peak resident.
KEEP_FREED_MEMORY = {"MALLOC_MMAP_MAX_": "0", "MALLOC_TRIM_THRESHOLD_": str(1 << 40)}


def _sub(flag: str, shape: str, target: float, env: dict | None = None) -> dict | str:
    out = subprocess.run([sys.executable, __file__, flag, shape, repr(target)],
                         capture_output=True, text=True,
                         env=None if env is None else {**os.environ, **env})
    if out.returncode != 0:
        lines = out.stderr.strip().splitlines()
        return lines[-1] if lines else f"exit code {out.returncode}"
    return json.loads(out.stdout.strip().splitlines()[-1])


def _demo_seconds() -> float:
    """Wall time of ``hodge demo --out DIR`` (interpreter start and imports included)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "hodge.cli", "demo", "--out", tmp],
                       capture_output=True, text=True, check=True)
        return time.perf_counter() - t


_DEMO_IMPLICIT = """
import time
import numpy as np
import hodge
import meshing
from hodge.implicit import ImplicitDecomposer
t = time.perf_counter()
band = meshing.tet_band(meshing.shapes.torus())
dcp = ImplicitDecomposer(band)
v = np.random.default_rng(0).standard_normal((len(band.T), 3))
res = dcp.decompose(v)
print(time.perf_counter() - t, res.report["harmonic_status"])
"""


def _demo_implicit_seconds() -> tuple[float, str]:
    """Seconds of the implicit part of the demo in a fresh interpreter, imports excluded:
    the default torus band with its topology check, the decomposer, one random field with
    the certificate (the explicit cross-check on M0 included); and its status."""
    out = subprocess.run([sys.executable, "-c", _DEMO_IMPLICIT], capture_output=True,
                         text=True, check=True)
    secs, status = out.stdout.split()[-2:]
    return float(secs), status


def _slopes(rows: list[dict], key: str) -> tuple[float | None, float | None]:
    import numpy as np

    rs = sorted(rows, key=lambda r: r["tets"])
    last = None
    if len(rs) >= 2:
        a, b = rs[-2], rs[-1]
        last = math.log(b[key] / a[key]) / math.log(b["tets"] / a["tets"])
    big = [r for r in rs if r["target"] >= 1e4]
    fit = None
    if len(big) >= 2:
        fit = float(np.polyfit(np.log([r["tets"] for r in big]),
                               np.log([r[key] for r in big]), 1)[0])
    return last, fit


def _fmt_slope(s: float | None) -> str:
    return "-" if s is None else f"{s:.2f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max", type=float, default=1e5, help="largest target size (tets)")
    ap.add_argument("--ref-max", type=float, default=1100,
                    help="run the dense reference on bands of at most this many tets "
                         "(default 1100: the torus's smallest passing band, about 5 min and "
                         "3.5 GB here; 0 skips it)")
    ap.add_argument("--shapes", nargs="+", default=["torus", "wireframe"],
                    choices=sorted(CASES))
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--keep-freed-memory", action="store_true",
                    help="run each case with glibc keeping freed memory in the process "
                         "(MALLOC_MMAP_MAX_=0, MALLOC_TRIM_THRESHOLD_=2^40): measures what "
                         "touching fresh memory costs on this machine")
    ap.add_argument("--demo", action="store_true",
                    help="also time the command `hodge demo` (target < 3 s)")
    ap.add_argument("--case", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--ref-case", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case:
        print(json.dumps(run_case(args.case[0], float(args.case[1]))))
        return 0
    if args.ref_case:
        print(json.dumps(run_reference(args.ref_case[0], float(args.ref_case[1]))))
        return 0

    load0 = os.getloadavg()[0]
    rows, refs, failures = [], [], []
    for shape in args.shapes:
        for target in TARGETS:
            if target > args.max * 1.0001:
                continue
            if target not in CASES[shape]:
                failures.append(f"{shape} ~{target:.0e}: no band of this size passes the "
                                "topology check (see the module docstring)")
                continue
            r = _sub("--case", shape, target,
                     KEEP_FREED_MEMORY if args.keep_freed_memory else None)
            if isinstance(r, str):
                failures.append(f"{shape} ~{target:.0e}: failed: {r}")
                continue
            rows.append(r)
            if r["tets"] <= args.ref_max:
                d = _sub("--ref-case", shape, target)
                if isinstance(d, str):
                    failures.append(f"{shape} {r['tets']} (reference): failed: {d}")
                else:
                    refs.append(d)
        if args.ref_max > 0 and not any(d["shape"] == shape for d in refs):
            small = min((r["tets"] for r in rows if r["shape"] == shape), default=None)
            failures.append(f"{shape}: no dense reference (smallest band {small} tets > "
                            f"--ref-max {args.ref_max:g})")
    fits = {}
    for shape in args.shapes:
        rs = [r for r in rows if r["shape"] == shape]
        fits[shape] = {key: _slopes(rs, key) for key in
                       ("total_s", "decomposition_s", "harmonic_space_s", "peak_MB")
                       if rs}
    load = (load0, os.getloadavg()[0])
    threads = {k: os.environ[k] for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")
               if k in os.environ}
    if args.keep_freed_memory:
        threads.update(KEEP_FREED_MEMORY)
    if args.json:
        print(json.dumps({"rows": rows, "reference": refs, "exponents": fits,
                          "notes": failures, "load_average": load, "cpus": os.cpu_count(),
                          "threads": threads}, indent=1))
        return 0

    head = (f"{'shape':<10}{'res':>5}{'tets':>8}{'band':>7}{'ops':>6}{'fgrad':>6}{'frot':>6}"
            f"{'harm':>7}{'1st':>6}{'2nd':>6}{'total':>7}{'cpu':>7}{'MB':>6}{'kerH2':>6}{'2g':>3}"
            f"{'gap':>6}{'ortho':>9}{'cert':>6}")
    print(head)
    print("-" * len(head))
    for r in rows:
        res = f"{r['resolution']}{'*' if r['shift'] else ''}"
        print(f"{r['shape']:<10}{res:>5}{r['tets']:>8}{r['band_s']:>7.2f}"
              f"{r['operators_s']:>6.2f}{r['factor_grad_s']:>6.2f}{r['factor_rot_s']:>6.2f}"
              f"{r['harmonic_space_s']:>7.2f}{r['first_field_s']:>6.2f}"
              f"{r['second_field_s']:>6.2f}{r['total_s']:>7.2f}{r['cpu_s']:>7.2f}"
              f"{r['peak_MB']:>6.0f}"
              f"{r['ker_H2_dim']:>6}{r['harmonic_dim']:>3}{r['spectral_gap']:>6.2f}"
              f"{r['orthogonality']:>9.1e}{r['harmonic_status']:>6}")
    if any(r["shift"] for r in rows):
        print("* box shifted by a fraction of a cell (the default box gives no passing band)")
    print(f"backend: {rows[0]['backend'] if rows else '-'}; total = band + ops + fgrad + frot "
          "+ harm + 1st (wall seconds); cpu: CPU seconds of the same (all threads; below the "
          "wall time when other processes take the cores); 2nd: one further field")
    if refs:
        print()
        head = (f"{'dense ref':<10}{'tets':>8}{'dense s':>9}{'sparse s':>9}{'ratio':>8}"
                f"{'curl-free':>11}{'div-free':>10}{'harmonic':>10}{'kerH2 d/s':>10}"
                f"{'MB':>7}")
        print(head)
        print("-" * len(head))
        for d in refs:
            print(f"{d['shape']:<10}{d['tets']:>8}{d['dense_s']:>9.1f}{d['sparse_s']:>9.3f}"
                  f"{d['ratio']:>8.0f}{d['curl_free_diff']:>11.1e}{d['div_free_diff']:>10.1e}"
                  f"{d['harmonic_diff']:>10.1e}"
                  f"{d['dense_ker_H2_dim']:>5}/{d['sparse_ker_H2_dim']:<4}"
                  f"{d['dense_peak_MB']:>7.0f}")
        print("diff: max|sparse - dense| / max|dense| of each part for the same random field")
    print()
    for shape, f in fits.items():
        for key, name in (("total_s", "total time"), ("decomposition_s", "without band"),
                          ("harmonic_space_s", "harmonic space"), ("peak_MB", "peak memory")):
            if key in f:
                last, fit = f[key]
                print(f"{shape}: {name} ~ n^{_fmt_slope(last)} (two largest sizes), "
                      f"n^{_fmt_slope(fit)} (polyfit, sizes >= 1e4)")
    wf = [r for r in rows if r["shape"] == "wireframe"]
    big = [r for r in wf if r["target"] >= 1e6]
    if big:
        # issue 11: the wireframe at 1e6 tets, all parts and the certificate, < 60 s and
        # < 8 GB, total time growing at most like n^1.2 (polyfit over >= 4 sizes >= 1e4)
        r = big[0]
        n_fit = sum(1 for x in wf if x["target"] >= 1e4)
        slope = fits["wireframe"]["total_s"][1]
        ok = (r["total_s"] < 60 and r["peak_MB"] < 8192 and n_fit >= 4
              and slope is not None and slope <= 1.2 and r["harmonic_status"] == "PASS")
        print(f"target (wireframe 1e6 tets, < 60 s, < 8 GB, total <= n^1.2 fitted over >= 4 "
              f"sizes >= 1e4, certificate PASS): {r['tets']} tets, {r['total_s']:.1f} s, "
              f"{r['peak_MB']:.0f} MB, n^{_fmt_slope(slope)} over {n_fit} sizes, certificate "
              f"{r['harmonic_status']} (Rayleigh count {r['rayleigh_count']} of dim ker H2 = "
              f"{r['ker_H2_dim']}): {'met' if ok else 'NOT met'}")
    if args.demo:
        print(f"hodge demo (default torus band and the explicit torus, wall time of the "
              f"command with its pictures): {_demo_seconds():.2f} s (target < 3 s)")
        secs, status = _demo_implicit_seconds()
        print(f"implicit part of the demo (default torus band, decomposition and "
              f"certificate, imports excluded): {secs:.2f} s, certificate {status}")
    for note in failures:
        print(f"note: {note}")
    print(f"{os.cpu_count()} cpus, 1-min load average {load[0]:.1f} at the start, "
          f"{load[1]:.1f} at the end (other processes distort the timings); "
          f"thread settings: {threads or 'defaults'}")
    return 0


if __name__ == "__main__":
    t0 = time.perf_counter()
    code = main()
    if "--case" not in sys.argv and "--ref-case" not in sys.argv and "--json" not in sys.argv:
        print(f"(wall time {time.perf_counter() - t0:.1f} s)")
    sys.exit(code)

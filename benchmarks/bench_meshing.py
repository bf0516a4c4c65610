"""Benchmark of the meshing layer: tetrahedral band + marching tets + topology check.

For the torus and the genus-3 tetrahedron wireframe, at about 1e4, 1e5 and 1e6 band tets:
seconds per stage (``sample``: phi on the grid, narrow band; ``band``: snapping and band
selection; ``march``: marching tets with B_V; ``topology``: the homotopy check of report
Section 2.2), total, tets per second and peak memory (``ru_maxrss`` of a fresh subprocess per
case, so each size's peak is its own). The resolution for a target size is extrapolated from
the default band (tets grow like resolution**2). ``B_F``: the corner interpolation matrix,
assembled on first access since it is read only by the implicit edge extrapolator (not in
the total; timed after it). The target of issue 13 is printed for the rows near 1e6 tets:
``tet_band`` < 5 s.

Usage: ``python benchmarks/bench_meshing.py [--sizes 1e4 1e5 1e6] [--shapes torus wireframe]
[--betti auto|gudhi|duality] [--json]``
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time

DEFAULTS = {"torus": (32, 8840), "wireframe": (40, 32316)}   # resolution, tets at it


def run_case(shape: str, target: int, betti: str) -> dict:
    import meshing
    from meshing import shapes

    res0, n0 = DEFAULTS[shape]
    res = max(8, int(round(res0 * math.sqrt(target / n0))))
    phi = getattr(shapes, shape)()
    t = time.perf_counter()
    band = meshing.tet_band(phi, resolution=res, betti=betti)
    total = time.perf_counter() - t
    top = band.topology
    t = time.perf_counter()
    nnz_bf = band.B_F.nnz
    bf = time.perf_counter() - t
    return {
        "shape": shape, "resolution": res, "tets": len(band.T), "vertices": len(band.V),
        "surface_faces": len(band.F0), **{k: band.timings[k] for k in
                                          ("sample", "band", "march", "topology")},
        "total": total, "B_F": bf, "B_F_nnz": nnz_bf, "tets_per_s": len(band.T) / total,
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "method": top["method"], "passed": top["passed"], "band_betti": top["band_betti"],
        "evaluations": band.params["evaluations"],
        "grid_vertices": band.params["grid_vertices"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", type=float, default=[1e4, 1e5, 1e6])
    ap.add_argument("--shapes", nargs="+", default=["torus", "wireframe"],
                    choices=sorted(DEFAULTS))
    ap.add_argument("--betti", default="auto", choices=["auto", "gudhi", "duality"])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--case", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case:
        shape, size, betti = args.case
        print(json.dumps(run_case(shape, int(float(size)), betti)))
        return 0
    rows = []
    for shape in args.shapes:
        for size in args.sizes:
            out = subprocess.run([sys.executable, __file__, "--case", shape, str(size),
                                  args.betti], capture_output=True, text=True)
            if out.returncode:
                print(out.stderr, file=sys.stderr)
                return out.returncode
            rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    head = (f"{'shape':<10}{'res':>5}{'tets':>10}{'sample':>8}{'band':>7}{'march':>7}"
            f"{'topo':>7}{'total':>7}{'B_F':>6}{'tets/s':>10}{'peak MB':>9}  {'check':<7}"
            f"{'method'}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['shape']:<10}{r['resolution']:>5}{r['tets']:>10}{r['sample']:>8.2f}"
              f"{r['band']:>7.2f}{r['march']:>7.2f}{r['topology']:>7.2f}{r['total']:>7.2f}"
              f"{r['B_F']:>6.2f}{r['tets_per_s']:>10.3g}{r['peak_mb']:>9.0f}  "
              f"{'ok' if r['passed'] else 'FAIL':<7}{r['method']}")
    for r in rows:
        if 0.7e6 <= r["tets"] <= 1.5e6:
            print(f"target (tet_band at 1e6 tets < 5 s): {r['shape']} {r['tets']} tets "
                  f"{r['total']:.2f} s: {'met' if r['total'] < 5 else 'NOT met'}")
    import os

    print(f"1-min load average {os.getloadavg()[0]:.1f} at the end (other processes distort "
          "the timings)")
    return 0


if __name__ == "__main__":
    t0 = time.perf_counter()
    code = main()
    if "--case" not in sys.argv and "--json" not in sys.argv:
        print(f"(wall time {time.perf_counter() - t0:.1f} s)")
    sys.exit(code)

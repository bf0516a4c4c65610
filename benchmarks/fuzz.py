"""Long fuzz run of the mesh readers and the ``hodge`` command (issue 12).

Same machinery as ``tests/test_fuzz.py`` (``tests/fuzzing.py``: a forked child per case, fd
level capture of stdout/stderr, a timeout per case, answers of exit 0 checked against an
independent GF(2) rank computation), more cases::

    python benchmarks/fuzz.py --cases 20000 [--seed S] [--formats obj off ...] [--jobs 2]
        [--keep DIR]

``--cases`` is the total: split evenly between the reader formats and the CLI (one share
each, the CLI share spread over the formats and over ``topology``, ``decompose`` and
``repair``). Prints one row of counts per format and per sub-command, and exits 1 when any
case crashed, hung, printed stray output, reported an internal error or was contradicted by
the independent check (the inputs of those cases are kept in ``--keep``, default
``fuzz-failures/``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import fuzzing  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", type=int, default=2000, help="total number of cases")
    p.add_argument("--seed", type=int, default=0, help="mutation seed (default 0)")
    p.add_argument("--formats", nargs="+", choices=fuzzing.READER_FORMATS,
                   default=list(fuzzing.READER_FORMATS), help="reader formats (default all)")
    p.add_argument("--cli-share", type=float, default=None,
                   help="fraction of the cases that go through the CLI (default: one share "
                        "like each format)")
    p.add_argument("--jobs", type=int, default=2, help="children at a time (default 2)")
    p.add_argument("--keep", type=Path, default=Path("fuzz-failures"),
                   help="directory for the inputs of failing cases")
    args = p.parse_args(argv)
    share = args.cli_share if args.cli_share is not None else 1 / (len(args.formats) + 1)
    n_cli = round(args.cases * share)
    n_fmt = (args.cases - n_cli) // len(args.formats)
    cases = fuzzing.make_cases(n_fmt, n_cli, seed=args.seed, formats=tuple(args.formats))
    print(f"{len(cases)} cases ({n_fmt} mutated files per format + 3 seeds each, {n_cli} "
          f"through the CLI), seed {args.seed}, {args.jobs} jobs", flush=True)
    t0 = time.perf_counter()
    step = max(1, len(cases) // 20)

    def progress(done, total):
        if done % step == 0 or done == total:
            print(f"  {done}/{total} cases, {time.perf_counter() - t0:.0f} s", flush=True)

    outcomes = fuzzing.run_cases(cases, jobs=args.jobs, progress=progress,
                                 keep_failures=args.keep)
    elapsed = time.perf_counter() - t0
    print(fuzzing.format_table(fuzzing.tally(outcomes)))
    secs = sorted(o.seconds for o in outcomes)
    print(f"{elapsed:.1f} s in all; per case median {1e3 * secs[len(secs) // 2]:.1f} ms, "
          f"slowest {secs[-1]:.2f} s")
    bad = [o for o in outcomes if o.outcome in fuzzing.FAILURES]
    for o in bad[:50]:
        print(f"{o.outcome}: {o.case.label} {' '.join(o.case.argv)}: {o.detail[:300]}")
    if bad:
        print(f"{len(bad)} failing cases; inputs in {args.keep}/")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

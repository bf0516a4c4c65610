"""Helpers of the ``hodge`` command shared by :mod:`hodge.cli` and :mod:`hodge.batch`:
stage progress on stderr, tables, strict JSON on stdout, and the output directory that never
overwrites an input. (A module of its own so that neither command module imports the other.)
"""

from __future__ import annotations

import json
import os
import sys
import time

_PROGRESS = {"on": False, "t0": 0.0}


def _stage(message: str) -> None:
    """Stage-by-stage progress on stderr with the elapsed time (interactive stderr or
    HODGE_PROGRESS=1; off with --quiet or --json)."""
    if _PROGRESS["on"]:
        print(f"[{time.perf_counter() - _PROGRESS['t0']:7.2f} s] {message}", file=sys.stderr,
              flush=True)


def _print_table(title: str, report: dict) -> None:
    print(title)
    width = max(len(k) for k in report)
    for k, v in report.items():
        if isinstance(v, bool):
            v = "yes" if v else "no"
        elif v is None:
            v = "-"
        print(f"  {k.ljust(width)}  {v}")


_OUTPUTS = {
    "decompose": ("decomposition.npz", "decomposition.vtu", "decomposition.png"),
    "topology": ("topology.vtu", "topology.png"),
    "implicit": ("implicit.npz", "implicit_band.vtu", "implicit_surface.vtu", "implicit.png"),
}


def _out_dir(out_dir, command: str, *inputs):
    """The output directory of ``command``, refusing an output file that is one of the
    inputs (the outputs of a command never overwrite an input). Existing outputs of the
    command in it are replaced, each written under a temporary name and renamed
    (:func:`dec.files.atomic_output`), so a symbolic link there is replaced, never written
    through."""
    from pathlib import Path

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a directory")
    names = _OUTPUTS[command]
    for src in inputs:
        if src is None or not Path(src).exists():
            continue
        for name in names:
            dst = out / name
            if dst.exists() and os.path.samefile(dst, src):
                raise ValueError(f"--out {out} would overwrite the input {src} ({name}); "
                                 "choose another output directory")
    out.mkdir(parents=True, exist_ok=True)
    return out


def _print_json(obj) -> None:
    """Strict JSON (no NaN/Infinity) on stdout, nothing else. A report that cannot be
    written so is our failure, not the user's: RuntimeError (exit 1)."""
    try:
        text = json.dumps(obj, allow_nan=False)
    except (ValueError, TypeError) as exc:
        raise RuntimeError(f"the report is not strict JSON: {exc}") from exc
    print(text)

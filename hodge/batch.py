"""Stacks of fields for ``hodge decompose MESH --field frames.npy`` (the command's many-field
path; ``hodge.cli`` calls :func:`load_fields` and :func:`decompose_stack`).

* ``--field`` holds one face field ``(m, 3)`` (the single-field output is unchanged) or a stack
  ``(n, m, 3)`` of them (a simulation's frames, an ensemble), read with ``mmap_mode="r"`` so
  that a stack larger than memory is read chunk by chunk.
* The stack is decomposed with :meth:`hodge.Decomposer.decompose_many` (one block solve per
  chunk, ``--chunk-size``), or over Dask workers with :mod:`hodge.distributed`
  (``--scheduler ADDRESS|local:N``).
* A progress bar (tqdm) goes to stderr when it is a terminal (not with ``--quiet``/``--json``).
* ``--out DIR`` writes the parts stacked by part (``curl_free``, ``div_free``, ``harmonic``,
  ``input``: ``(n, m, 3)``; potentials ``f``: ``(n, |V|)``, ``g``: ``(n, |E|)``; and ``V``,
  ``F``) to ``DIR/decomposition.npz``; when the parts of the whole stack exceed
  :data:`NPZ_BYTES`, to one ``DIR/decomposition_NNNNN.npz`` per group of fields (``first``:
  the index of its first field), so that memory stays bounded on long runs.
* The report (table or ``--json``) summarises every field: its status and largest residual,
  the largest residuals over the stack, and whether all passed (exit status 1 otherwise).
"""

from __future__ import annotations

import sys
import time

import numpy as np

__all__ = ["NPZ_BYTES", "decompose_stack", "load_fields", "print_stack", "run", "stack_report"]

#: Bytes of stacked parts kept in memory before they are written as one npz file.
NPZ_BYTES = 1 << 30
#: Residuals summarised per field (each a relative number; a field passes on its report).
RESIDUALS = ("reconstruction_residual", "orthogonality_residual", "harmonic_residual",
             "kernel_remainder", "boundary_residual")


def load_fields(path, m: int) -> np.ndarray:
    """The field file ``path``: an ``(m, 3)`` field (a plain array) or an ``(n, m, 3)`` stack
    (memory-mapped, read lazily). Raises ``ValueError`` naming the file for an unreadable
    file, another shape, or an empty stack."""
    try:
        v = np.load(path, mmap_mode="r")
    except (OSError, ValueError, EOFError) as exc:     # EOFError: an empty .npy
        raise ValueError(f"cannot read field file {path}: {exc}") from exc
    if not isinstance(v, np.ndarray):
        raise ValueError(f"field file {path} holds several arrays (an npz?); save one array "
                         "with numpy.save")
    if v.ndim == 3 and v.shape[1:] == (m, 3):
        if not len(v):
            raise ValueError(f"field file {path} holds a stack of no fields, shape {v.shape}")
        return v
    if v.ndim == 2:
        return np.array(v)                           # one field: checked by the decomposer
    raise ValueError(f"field file {path} must hold an (m, 3) field or a stack (n, m, 3) of "
                     f"them, one row per face (m = {m}); got shape {v.shape}")


def _progress(total: int, enabled: bool):
    """A tqdm bar on stderr (or a no-op object when disabled or tqdm is missing)."""
    if enabled:
        try:
            from tqdm import tqdm

            return tqdm(total=total, unit="field", file=sys.stderr, leave=False,
                        desc="decomposing")
        except ImportError:                           # pragma: no cover - tqdm is a dependency
            pass

    class _Quiet:
        def update(self, n=1):
            pass

        def close(self):
            pass

    return _Quiet()


def _field_summary(i: int, rep) -> dict:
    row = {"index": i, "status": "PASS" if rep.passed else "FAIL"}
    for key in RESIDUALS:
        if key in rep:
            row[key] = float(rep[key])
    row["max_residual"] = max(row[k] for k in ("reconstruction_residual",
                                               "orthogonality_residual", "harmonic_residual")
                              if k in row)
    return row


class _Writer:
    """Stacked parts by part, flushed to npz files every :data:`NPZ_BYTES`."""

    PARTS = ("curl_free", "div_free", "harmonic")

    def __init__(self, out, V, F, n: int, per_field_bytes: int, inputs=()) -> None:
        # the mesh as the decomposer uses it: rows of V that no face uses are dropped (as
        # hodge.Decomposer does), so that f is indexed by the rows of the V written beside it
        used = np.zeros(len(V), dtype=bool)
        used[np.asarray(F).ravel()] = True
        if not used.all():
            F = (np.cumsum(used) - 1)[F]
            V = np.asarray(V)[used]
        self.out, self.V, self.F = out, V, F
        self.inputs = [p for p in inputs if p]
        self.group = max(1, NPZ_BYTES // max(per_field_bytes, 1))
        self.split = n > self.group
        self.buf: dict[str, list] = {}
        self.first = 0
        self.written: list[str] = []

    def add(self, i: int, v, res) -> None:
        if not self.buf:
            self.first = i
            self.buf = {k: [] for k in (*self.PARTS, "input", "f", "g")}
        for k in self.PARTS:
            self.buf[k].append(res.parts[k])
        self.buf["input"].append(np.asarray(v))
        self.buf["f"].append(res.f)
        self.buf["g"].append(res.g)
        if len(self.buf["f"]) == self.group:
            self.flush()

    def flush(self) -> None:
        if not self.buf:
            return
        name = (f"decomposition_{self.first:05d}.npz" if self.split else "decomposition.npz")
        path = self.out / name
        import os

        from dec.files import atomic_output

        for src in self.inputs:             # never write over an input (split names too)
            if path.exists() and os.path.exists(src) and os.path.samefile(path, src):
                raise ValueError(f"--out {self.out} would overwrite the input {src} ({name}); "
                                 "choose another output directory")
        with atomic_output(path) as tmp:    # temporary name, then rename
            np.savez(tmp, V=self.V, F=self.F, first=np.int64(self.first),
                     **{k: np.stack(v) for k, v in self.buf.items()})
        self.written.append(str(path))
        self.buf = {}


def stack_report(rows: list[dict], first_report, extra: dict) -> dict:
    """The strict-JSON report of a stack: the mesh/topology/certificate entries of the first
    field's report, the per-field rows and the summary over the stack."""
    rep = first_report.to_dict()
    for key in ("harmonic_coefficients", "orthogonality", "normal_component", *RESIDUALS,
                "orthogonality_tol", "status", "batch_size", "poisson_incompatibility"):
        rep.pop(key, None)
    failed = [r["index"] for r in rows if r["status"] != "PASS"]
    rep.update(extra)
    rep.update({
        "fields": len(rows), "all_passed": not failed, "failed_fields": failed,
        "status": "PASS" if not failed else "FAIL",
        "max_residuals": {k: max(r[k] for r in rows) for k in (*RESIDUALS, "max_residual")
                          if all(k in r for r in rows)},
        "per_field": rows,
    })
    return rep


def decompose_stack(args, V, F, stack, *, mesh_label: str, field_label: str) -> dict:
    """Decompose every field of ``stack`` for the command line (local block solves or Dask);
    returns the report dict (``"written"``: the npz files)."""
    from hodge.clitools import _out_dir, _stage

    n = len(stack)
    scheduler = getattr(args, "scheduler", None)
    chunk = getattr(args, "chunk_size", None)
    # the npz holds g for every field: solve it in the block solves rather than per field
    kwargs = {"boundary": args.boundary,
              "div_free": "solve" if args.out else getattr(args, "div_free", "complement")}
    if getattr(args, "solver", "direct") != "direct":
        kwargs["backend"] = args.solver
    # --out is checked before a Dask cluster is started (a refused --out left it running)
    out = _out_dir(args.out, "decompose", args.mesh, args.field) if args.out else None
    t0 = time.perf_counter()
    t_setup = None                   # on Dask the setup runs on the workers, with the fields
    if scheduler:
        from hodge import distributed as hd

        _stage(f"connecting to the Dask scheduler {scheduler}")
        client, close = hd.connect(scheduler)
        _stage(f"decomposing {n} fields on {len(F)} faces over "
               f"{len(client.scheduler_info()['workers'])} Dask workers (one build each)")
        results = hd.iter_decompose_fields(V, F, stack, client, chunk_size=chunk, **kwargs)
    else:
        from hodge import Decomposer

        close = None
        dcp = Decomposer(V, F, **kwargs)
        _stage("operators, factors, harmonic basis and its certificate (once)")
        dcp.certificate  # noqa: B018 - the setup, timed apart from the fields
        t_setup = time.perf_counter() - t0
        _stage(f"decomposing {n} fields on {len(dcp.F)} faces (block solves of "
               f"{dcp.many_chunk_size(chunk)} fields)")
        results = dcp.decompose_many(iter(stack), chunk_size=chunk)
    writer = None
    bar = _progress(n, sys.stderr.isatty() and not (getattr(args, "quiet", False)
                                                    or args.json))
    rows, first = [], None
    try:
        for i, res in enumerate(results):
            if first is None:
                first = res.report
                if out is not None:
                    per = sum(res.parts[k].nbytes for k in _Writer.PARTS) + res.f.nbytes \
                        + res.g.nbytes + res.parts["harmonic"].nbytes
                    writer = _Writer(out, V, F, n, per, (args.mesh, args.field))
            rows.append(_field_summary(i, res.report))
            if writer is not None:
                writer.add(i, stack[i], res)
            bar.update(1)
        if writer is not None:
            writer.flush()
    finally:
        bar.close()
        if close is not None:
            close()
    total = time.perf_counter() - t0
    extra = {"mesh": mesh_label, "field": field_label,
             "scheduler": scheduler or "local",
             "stack_timings": {"setup_s": t_setup, "total_s": total,
                               "per_field_s": (total - (t_setup or 0.0)) / n}}
    rep = stack_report(rows, first, extra)
    if writer is not None:
        rep["written"] = writer.written
    return rep


def print_stack(title: str, rep: dict) -> bool:
    """The table of a stack report; returns whether every field passed."""
    from hodge.clitools import _print_table

    n, failed = rep["fields"], rep["failed_fields"]
    st = rep["stack_timings"]
    rows = {
        "V / E / F": f"{rep['vertices']} / {rep['edges']} / {rep['faces']}",
        "Betti numbers (gudhi, Z/2)": rep["betti"],
        "genus (per component)": f"{rep['genus']} {rep['component_genera']}",
        "harmonic dim: expected / found": f"{rep['expected_harmonic_dim']} / "
                                          f"{rep['harmonic_dim']}  {rep['harmonic_status']}",
        "fields": f"{n} fields, all passed" if not failed else
                  f"{n} fields, {len(failed)} FAILED (fields {', '.join(map(str, failed[:10]))}"
                  f"{', ...' if len(failed) > 10 else ''})",
    }
    for key, val in rep["max_residuals"].items():
        rows[f"largest {key.replace('_', ' ')}"] = f"{val:.2e}"
    rows["solver backend"] = rep["backend"]
    rows["scheduler"] = rep["scheduler"]
    setup = st["setup_s"]
    rows["time: setup / per field / total (s)"] = (
        f"{'-' if setup is None else f'{setup:.3f}'} / {st['per_field_s']:.3f} / "
        f"{st['total_s']:.3f}")
    _print_table(title, rows)
    for path in rep.get("written", []):
        print(f"  wrote {path}")
    return not failed


def run(args, V, F, stack) -> int:
    """``hodge decompose`` on a stack: decompose, print the table or the JSON, exit status 1
    if a field failed."""
    from hodge.clitools import _print_json

    chunk = getattr(args, "chunk_size", None)
    if chunk is not None and chunk < 1:
        raise ValueError(f"--chunk-size must be a positive integer, got {chunk}")
    rep = decompose_stack(args, V, F, stack, mesh_label=args.mesh, field_label=args.field)
    if args.json:
        _print_json(rep)
        return 0 if rep["all_passed"] else 1
    ok = print_stack(f"explicit Helmholtz-Hodge decomposition of {args.mesh}: a stack of "
                     f"{rep['fields']} fields", rep)
    return 0 if ok else 1

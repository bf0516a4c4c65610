r"""Many fields on one mesh across machines: a Dask (``dask.distributed``) backend.

The workload that outgrows one machine first is not one giant mesh but many fields on one
mesh (a simulation's frames, an ensemble, a parameter sweep). Every field costs two solves
with factors that depend on the mesh only, so the fields are split into chunks and spread over
Dask workers, and **each worker builds the** :class:`hodge.Decomposer` **once** (operators,
the two factorisations, the harmonic basis and its certificate) and reuses it for every chunk
it is given (:meth:`hodge.Decomposer.decompose_many`: one block solve per chunk).

* The mesh ``(V, F)`` is sent to the workers once (``client.scatter(..., broadcast=True)``)
  and named by a hash of its bytes and of the decomposer's keywords; a worker keeps its
  decomposers in a per-process cache (:data:`_CACHE`, keyed by that hash), so a second call
  on the same mesh reuses them, and a different mesh or keyword set builds another.
* One warm-up task per worker used builds its decomposer (pinned to that worker, so that the
  builds run in parallel and each worker builds exactly once); the chunk tasks are then
  placed round-robin on those workers (a hint: if a worker is lost, another takes its chunks
  and builds its own decomposer once).
* :func:`worker_stats` reports, per worker, how many times each mesh was built and how many
  fields it decomposed (what the tests check: one build per worker).

Memory: each worker holds one decomposer (docs/scaling.md: about 3 kB per face for the
mesh, operators, factors and harmonic basis, measured at 1e5 and 1e6 faces) plus one task of
fields and their parts (about 110 bytes per face per field); the results travel back to the
client, which holds what it keeps of them.

Example::

    from dask.distributed import Client
    from hodge.distributed import decompose_fields

    client = Client("tcp://scheduler:8786")        # or LocalCluster(...), SSHCluster(...)
    results = decompose_fields(V, F, frames, client=client)   # frames: (n, m, 3)

``client=None`` uses the current default client if there is one, else starts a
``LocalCluster`` of one single-threaded worker process per core for the call and closes it.
"""

from __future__ import annotations

import hashlib
import os
import threading
from collections.abc import Iterator

import numpy as np

__all__ = ["clear_cache", "connect", "decompose_fields", "iter_decompose_fields",
           "mesh_key", "worker_stats"]

#: Per-process cache of the decomposers a worker has built: ``key -> {"decomposer",
#: "builds", "fields"}`` (``builds`` counts constructions, i.e. factorisations, of that key).
_CACHE: dict[str, dict] = {}
_LOCK = threading.Lock()
#: Default fields per task: large enough for a block solve to pay, small enough that the
#: fields spread over the workers.
TASK_FIELDS = 8


def mesh_key(V, F, kwargs: dict | None = None) -> str:
    """SHA-256 of the mesh's bytes (dtype and shape included) and of the decomposer's
    keywords: the cache key under which each worker keeps its decomposer."""
    h = hashlib.sha256()
    for a in (np.ascontiguousarray(V), np.ascontiguousarray(F)):
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    for name, value in sorted((kwargs or {}).items()):
        h.update(repr(name).encode())
        if isinstance(value, np.ndarray) or (isinstance(value, (list, tuple)) and value
                                              and not isinstance(value[0], str)):
            # by value: numpy's repr abbreviates arrays above 1000 entries with "..."
            a = np.ascontiguousarray(value)
            h.update(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
        else:
            h.update(repr(value).encode())
    return h.hexdigest()


def _decomposer(mesh, key: str, kwargs: dict):
    """The worker's decomposer of ``key`` (built on first use, under a lock)."""
    with _LOCK:
        entry = _CACHE.get(key)
        if entry is None:
            from hodge import Decomposer

            V, F = mesh
            # results travel back with g: solved in the block solves (not one per field)
            dcp = Decomposer(V, F, **{"div_free": "solve", **kwargs})
            dcp.certificate  # noqa: B018 - factors and harmonic basis, built once here
            entry = {"decomposer": dcp, "builds": 0, "fields": 0, "lock": threading.Lock()}
            _CACHE[key] = entry
            entry["builds"] += 1
        return entry


def _warm(mesh, key: str, kwargs: dict) -> int:
    """Build (or find) the decomposer on this worker; returns its build count."""
    return _decomposer(mesh, key, kwargs)["builds"]


def _run_chunk(mesh, key: str, kwargs: dict, chunk: np.ndarray, chunk_size) -> list:
    """Decompose one chunk of fields with the worker's cached decomposer."""
    entry = _decomposer(mesh, key, kwargs)
    # one chunk at a time per decomposer: its timings, solver statistics and factor are
    # shared state (a worker may run several threads)
    with entry["lock"]:
        out = entry["decomposer"].decompose_many(chunk, chunk_size=chunk_size)
        for res in out:           # a lazy potential is solved here, under the lock, not
            res.potentials        # noqa: B018 - when the result is pickled
    with _LOCK:
        entry["fields"] += len(chunk)
    return out


def _stats() -> dict:
    with _LOCK:
        return {key: {"builds": e["builds"], "fields": e["fields"]} for key, e in _CACHE.items()}


def _clear() -> int:
    with _LOCK:
        n = len(_CACHE)
        _CACHE.clear()
        return n


def worker_stats(client) -> dict:
    """``{worker address: {mesh key: {"builds": int, "fields": int}}}`` of every worker."""
    return client.run(_stats)


def clear_cache(client) -> dict:
    """Drop every worker's cached decomposers (returns how many each dropped)."""
    return client.run(_clear)


def connect(scheduler: str | None = None):
    """``(client, close)`` for ``scheduler``: ``"local:N"`` starts a ``LocalCluster`` of ``N``
    single-threaded worker processes (dashboard on a free port), any other string is a
    scheduler address (``tcp://host:8786``); None uses the current default client, or starts
    a local cluster of one worker per core. ``close()`` closes what this call started
    (nothing for an existing client)."""
    from distributed import Client, LocalCluster

    if scheduler is None:
        try:
            from distributed import get_client

            return get_client(), lambda: None
        except ValueError:
            scheduler = f"local:{os.cpu_count() or 1}"
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ValueError(f"scheduler must be an address or local:N, got {scheduler!r}")
    if scheduler.startswith("local:"):
        n = scheduler[len("local:"):]
        if not n.isdigit() or int(n) < 1:
            raise ValueError(f"local:N needs a positive number of workers, got {scheduler!r}")
        cluster = LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client = Client(cluster)

        def close():
            client.close()
            cluster.close()

        return client, close
    client = Client(scheduler)
    return client, client.close


def _as_stack(fields) -> np.ndarray:
    arr = fields if isinstance(fields, np.ndarray) else np.asarray(fields)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"fields must be a stack (n_fields, m, 3) of face fields, got shape "
                         f"{arr.shape}")
    return arr


def iter_decompose_fields(V, F, fields, client=None, *, task_fields: int | None = None,
                          chunk_size: int | None = None,
                          **decomposer_kwargs) -> Iterator:
    """Generator form of :func:`decompose_fields`: yields the results in order as their
    chunks arrive (the tasks run ahead; a closed generator cancels what is left)."""
    from dask.distributed import wait  # noqa: F401 - checks that distributed is installed

    stack = _as_stack(fields)
    n = len(stack)
    V = np.ascontiguousarray(V)
    F = np.ascontiguousarray(F)
    if n == 0:
        return
    per_task = TASK_FIELDS if task_fields is None else int(task_fields)
    if per_task < 1:
        raise ValueError(f"task_fields must be a positive integer, got {task_fields!r}")
    own = client is None
    close = None
    if own:
        client, close = connect(None)
    futures = []
    try:
        key = mesh_key(V, F, decomposer_kwargs)
        workers = sorted(client.scheduler_info()["workers"])
        if not workers:
            raise RuntimeError("the Dask cluster has no workers")
        starts = list(range(0, n, per_task))
        used = workers[: min(len(workers), len(starts))]
        [mesh] = client.scatter([(V, F)], broadcast=True, hash=False)
        warm = [client.submit(_warm, mesh, key, decomposer_kwargs, workers=[w],
                              allow_other_workers=False, pure=False) for w in used]
        for i, lo in enumerate(starts):
            # the chunk goes straight to its worker (not into the task graph)
            w = used[i % len(used)]
            [chunk] = client.scatter([np.ascontiguousarray(stack[lo:lo + per_task])],
                                     workers=[w], hash=False)
            futures.append(client.submit(_run_chunk, mesh, key, decomposer_kwargs, chunk,
                                         chunk_size, workers=[w], allow_other_workers=True,
                                         pure=False))
        client.gather(warm)               # a build error surfaces here, once
        for fut in futures:
            yield from fut.result()
            fut.release()
    finally:
        for fut in futures:
            fut.cancel()
        if close is not None:
            close()


def decompose_fields(V, F, fields, client=None, *, task_fields: int | None = None,
                     chunk_size: int | None = None, **decomposer_kwargs) -> list:
    """Decompose a stack of face fields ``(n_fields, m, 3)`` on the mesh ``(V, F)`` with Dask.

    Returns the list of :class:`hodge.Decomposition` results, in order, equal to those of
    ``Decomposer(V, F, **decomposer_kwargs).decompose_many(fields)`` (each worker runs
    exactly that on its chunks). ``client``: a ``distributed.Client`` (None: the current
    default client, or a local cluster for this call). ``task_fields`` fields go to each
    task (default :data:`TASK_FIELDS`), ``chunk_size`` is passed to ``decompose_many`` on
    the worker. The decomposer is built once per worker and cached there (see
    :func:`worker_stats`). Unless ``div_free`` is given, the workers use
    ``div_free="solve"``: the results come back with ``g``, solved in the block solves."""
    return list(iter_decompose_fields(V, F, fields, client, task_fields=task_fields,
                                      chunk_size=chunk_size, **decomposer_kwargs))

"""The Dask backend (``hodge.distributed``) on a two-process ``LocalCluster``: the results
equal the serial ones to 1e-12 (relative to the largest entry of the field, or of the
potential), each worker builds (factors) its decomposer exactly once and
reuses it for every chunk and for a second call, and the cluster is closed afterwards."""

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from dec import primitives as P  # noqa: E402
from hodge import Decomposer  # noqa: E402
from hodge import distributed as hd  # noqa: E402
from hodge import operators as ops  # noqa: E402

TOL = 1e-12
# distributed's servers leave sockets for the garbage collector when a cluster closes; the
# suite turns warnings into errors, and these would surface in whatever test runs next
pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning",
                                        "ignore::pytest.PytestUnraisableExceptionWarning")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=50)
    client = distributed.Client(cluster)
    try:
        client.wait_for_workers(2, timeout=60)
        yield client
    finally:
        client.close()
        cluster.close()


@pytest.fixture(scope="module")
def mesh():
    V, F = P.torus(n_major=32, n_minor=32)              # 2048 faces
    normals = ops.face_normals(V, F)
    v = np.random.default_rng(0).standard_normal((8, len(F), 3))
    return V, F, v - np.einsum("kij,ij->ki", v, normals)[..., None] * normals


def test_equal_to_serial_and_one_build_per_worker(client, mesh):
    V, F, fields = mesh
    results = hd.decompose_fields(V, F, fields, client=client, task_fields=2)
    serial = Decomposer(V, F)
    assert len(results) == len(fields)
    for v, res in zip(fields, results, strict=True):
        one = serial.decompose(v)
        # relative to the field (the harmonic part is a remainder: its round-off is the
        # field's, not its own size's)
        scale = np.abs(v).max()
        for name in ("curl_free", "div_free", "harmonic"):
            assert np.abs(res.parts[name] - one.parts[name]).max() <= TOL * scale, name
        for name in ("f", "g"):
            ref = np.abs(one.potentials[name]).max()
            assert np.abs(res.potentials[name] - one.potentials[name]).max() <= TOL * ref
        assert res.report.passed and res.report.harmonic_dim == 2
    key = hd.mesh_key(V, F, {})
    stats = hd.worker_stats(client)
    assert len(stats) == 2
    # one warm-up task pinned to each worker builds its decomposer; the chunk tasks may be
    # stolen by either worker (both have it by then)
    for worker, entries in stats.items():
        assert entries[key]["builds"] == 1, (worker, entries)
    assert sum(e[key]["fields"] for e in stats.values()) == 8
    # a second call on the same mesh reuses the workers' factors
    again = hd.decompose_fields(V, F, fields[:3], client=client, task_fields=1)
    for a, b in zip(again, results[:3], strict=True):
        np.testing.assert_allclose(a.curl_free, b.curl_free, rtol=0,
                                   atol=TOL * np.abs(b.curl_free).max())
    stats = hd.worker_stats(client)
    assert all(e[key]["builds"] == 1 for e in stats.values())
    assert sum(e[key]["fields"] for e in stats.values()) == 11
    # another keyword set is another decomposer (another key), built once where used
    hd.decompose_fields(V, F, fields[:1], client=client, backend="scipy")
    other = hd.mesh_key(V, F, {"backend": "scipy"})
    stats = hd.worker_stats(client)
    assert sum(e.get(other, {}).get("builds", 0) for e in stats.values()) == 1
    assert sum(hd.clear_cache(client).values()) == 3


def test_bad_input(client, mesh):
    V, F, fields = mesh
    with pytest.raises(ValueError, match="stack"):
        hd.decompose_fields(V, F, fields[0], client=client)
    with pytest.raises(ValueError, match="task_fields"):
        hd.decompose_fields(V, F, fields, client=client, task_fields=0)
    with pytest.raises(ValueError, match="local:N"):
        hd.connect("local:zero")
    assert hd.decompose_fields(V, F, fields[:0], client=client) == []
    # a field the decomposer refuses: the worker's error, named, reaches the caller
    bad = fields[:2].copy()
    bad[1, 0, 0] = np.nan
    with pytest.raises(ValueError, match="field 1 of the stack"):
        hd.decompose_fields(V, F, bad, client=client)


def test_cli_scheduler_local(tmp_path, capsys):
    import json

    from hodge.cli import main
    from meshing.io import write_mesh

    V, F = P.torus(n_major=16, n_minor=8)
    write_mesh(tmp_path / "t.obj", V, F)
    normals = ops.face_normals(V, F)
    v = np.random.default_rng(1).standard_normal((3, len(F), 3))
    np.save(tmp_path / "v.npy", v - np.einsum("kij,ij->ki", v, normals)[..., None] * normals)
    code = main(["decompose", str(tmp_path / "t.obj"), "--field", str(tmp_path / "v.npy"),
                 "--scheduler", "local:1", "--json"])
    captured = capsys.readouterr()
    assert captured.out, captured.err
    rep = json.loads(captured.out)
    assert code == 0 and rep["fields"] == 3 and rep["status"] == "PASS"
    assert rep["scheduler"] == "local:1"

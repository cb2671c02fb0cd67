"""The sweep engine on a dask.distributed LocalCluster of 2 workers: the same rows as the serial run,
a worker killed mid-sweep, the executor."""
from __future__ import annotations

import os
import signal

import pytest

from freeplay_app.core import results
from freeplay_app.core.engine import executor, local_cluster, run_sweep
from freeplay_app.core.sweep import SweepDefinition

from test_sweep_results import same_rows  # noqa: E402  (tests/freeplay_app is on sys.path)

pytestmark = pytest.mark.slow

#: 50 airfoil points, short runs (~20-40 ms each), one of them outside the model's speed range
FIFTY = SweepDefinition(model="airfoil", analyses=("lco", "df"), base={"duration_s": 0.5},
                        grid={"speed_m_s": [6.0 + 0.6 * i for i in range(24)] + [400.0],
                              "freeplay_deg": [1.0, 2.5]})


@pytest.fixture(scope="module")
def client():
    from distributed import Client
    cluster = local_cluster(2)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def serial():
    r = run_sweep(FIFTY, None, serial=True)
    assert r.total == 50 and r.failed == 2
    return r


def test_cluster_rows_equal_the_serial_run(client, serial, tmp_path):
    r = run_sweep(FIFTY, tmp_path / "res", client=client)
    assert (r.computed, r.skipped, r.failed, r.lost, r.workers) == (50, 0, 2, 0, 2)
    same_rows(r.rows, serial.rows)
    same_rows(results.read_rows(tmp_path / "res"), serial.rows)


def test_killed_worker_loses_no_point(client, serial, tmp_path):
    pids = client.run(os.getpid)                  # {worker address: pid}
    assert len(pids) == 2
    killed = []

    def kill_one(rows):
        if not killed:                           # after the first results: the other tasks are running
            addr = sorted(pids)[0]
            os.kill(pids[addr], signal.SIGKILL)
            killed.append(addr)

    d = SweepDefinition.from_dict({**FIFTY.to_dict(), "batch_size": 2})
    r = run_sweep(d, tmp_path / "res", client=client, on_rows=kill_one)
    assert killed and r.lost == 0 and r.computed == 50
    ids = [row["point_id"] for row in results.read_rows(tmp_path / "res")]
    assert len(ids) == len(set(ids)) == 50                   # none missing, none twice
    same_rows(r.rows, serial.rows)
    client.wait_for_workers(2, timeout=120)                   # the nanny restarted the killed worker
    assert pids[killed[0]] not in client.run(os.getpid).values()


def test_executor_runs_functions_on_the_cluster(client):
    with executor(client=client) as ex:
        futs = [ex.submit(pow, 2, k) for k in range(5)]
        assert [f.result() for f in futs] == [1, 2, 4, 8, 16]
    assert client.status == "running"                          # a passed client stays open

"""The local campaign pool: a worker that dies costs its job an error row, never a hang."""

import os
import subprocess
import sys
import time

import pytest

from companion.campaign.pool import default_memory_limit, run_pool
from companion.campaign.rows import Job


def _jobs(n):
    return [Job(f"e{i}", 0, i, "swerve", "kinematic", i, "", f"encounters/e{i}.yaml")
            for i in range(n)]  # fmt: skip


@pytest.fixture
def runners(monkeypatch, request):
    monkeypatch.syspath_prepend(str(request.path.parent))  # the spawned workers import it too
    import pool_runners

    return pool_runners


def _run(runner, n, workers=2, **kw):
    rows = []
    assert run_pool(_jobs(n), workers, rows.append, runner=runner, **kw) is True
    return {r["index"]: r for r in rows}


def test_a_worker_that_exits_costs_only_its_job(runners):
    rows = _run(runners.exits_on_two, 6)
    assert sorted(rows) == list(range(6))  # every job has its row; the pool went on
    assert "exited with code 3" in rows[2]["error"]
    assert all(rows[i]["error"] is None for i in (0, 1, 3, 4, 5))


def test_a_killed_worker_is_named_by_its_signal_and_replaced(runners):
    rows = _run(runners.killed_on_one, 5, workers=1)  # one process: the rest ran on its successor
    assert sorted(rows) == list(range(5))
    assert "killed by SIGKILL" in rows[1]["error"] and "out-of-memory" in rows[1]["error"]
    assert rows[0]["pid"] != rows[2]["pid"] == rows[4]["pid"]


def test_the_memory_cap_turns_a_runaway_run_into_an_error_row(runners):
    capped = _run(runners.allocates, 2, memory_limit=2 << 30)
    assert all(r["error"].startswith("MemoryError") for r in capped.values())
    free = _run(runners.allocates, 1, workers=1, memory_limit=None)
    assert free[0]["error"] is None  # the same run passes without the cap


def test_the_default_cap_shares_out_most_of_the_memory():
    one, two = default_memory_limit(1), default_memory_limit(2)
    assert one is not None and 0 < two < one and abs(one - 2 * two) <= 1


def test_workers_run_blas_on_one_thread(runners):
    rows = _run(runners.blas_threads, 2)
    assert all(r["blas"] and set(r["blas"]) == {1} for r in rows.values())


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie has ended too
        return f.read().split(")")[-1].split()[0] != "Z"


def test_workers_end_when_the_campaign_is_killed_outright(tmp_path, request):
    pids = tmp_path / "pids"
    code = (
        "import sys; sys.path.insert(0, sys.argv[1])\n"
        "import pool_runners\n"
        "from companion.campaign.pool import run_pool\n"
        "from companion.campaign.rows import Job\n"
        "jobs = [Job(f'e{i}', 0, i, 'swerve', 'kinematic', i, '', sys.argv[2]) for i in range(4)]\n"
        "run_pool(jobs, 2, print, runner=pool_runners.sleeps)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code, str(request.path.parent), str(pids)])
    workers = []
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(workers) < 2:
            time.sleep(0.2)
            workers = [int(x) for x in pids.read_text().split()] if pids.exists() else []
        assert len(workers) == 2
        parent.kill()
        parent.wait(timeout=10)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(_alive(p) for p in workers):
            time.sleep(0.2)
        assert not any(_alive(p) for p in workers)  # long before their minute is up
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        for p in workers:
            if _alive(p):
                os.kill(p, 9)

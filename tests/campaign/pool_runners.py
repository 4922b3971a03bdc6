"""Job runners for tests/campaign/test_pool.py, importable by the pool's spawned workers."""

import os
import signal

import numpy as np

from companion.campaign.rows import error_row


def _row(job):
    return {"encounter": job.encounter, "arm": job.arm, "index": job.index, "error": None,
            "pid": os.getpid()}  # fmt: skip


def exits_on_two(job):
    if job.index == 2:
        os._exit(3)
    return _row(job)


def killed_on_one(job):
    if job.index == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return _row(job)


def allocates(job):
    try:
        block = np.empty(4 << 30, dtype=np.uint8)  # 4 GiB of address space, untouched
    except MemoryError as exc:
        return error_row(job, f"MemoryError: {exc}", 0.0)
    del block
    return _row(job)


def blas_threads(job):
    from threadpoolctl import threadpool_info

    row = _row(job)
    row["blas"] = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    return row


def sleeps(job):
    """Note this worker's pid in the file the job names, then take a minute."""
    import time

    with open(job.scenario_file, "a") as f:
        f.write(f"{os.getpid()}\n")
    time.sleep(60)
    return _row(job)

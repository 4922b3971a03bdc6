"""A process pool for campaign jobs that survives a worker's death.

``multiprocessing.Pool`` loses the task of a worker that dies (the kernel's out-of-memory
killer, a segfault in a native library): it starts a new worker but the lost task's result
never comes, so ``imap_unordered`` waits forever — a seed-9 campaign hung so after one worker
grew to 24 GB. Here each worker has its own pipe and the pool knows which job each one holds:
when a worker's process ends without a result, that job (and only it) gets an ``error`` row
naming the exit code or signal, a new worker takes its place and the campaign goes on.

Each worker's address space is capped (``RLIMIT_AS``, where the platform has it) so a run that
grows without bound fails with ``MemoryError`` in that run — an error row — long before the
machine runs out: by default at 80 % of the physical memory shared out among the workers.
Workers ignore SIGINT: Ctrl-C reaches the parent only, which terminates them and returns; a
worker whose parent is gone (killed outright) exits at once. Workers run BLAS on one thread
(:func:`companion.process.configure_planner_process`): the workers are the parallelism.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable
from multiprocessing.connection import wait

from companion.campaign.rows import Job, error_row, run_job

__all__ = ["default_memory_limit", "run_pool"]

Runner = Callable[[Job], dict]


def default_memory_limit(workers: int) -> int | None:
    """Bytes of address space per worker: 80 % of physical memory / workers (None: unknown)."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None
    return int(0.8 * total / max(1, workers))


def _limit_memory(limit: int | None) -> None:
    if not limit:
        return
    try:
        import resource
    except ImportError:  # not on this platform: no cap
        return
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def _exit_with(sentinel) -> None:
    wait([sentinel])
    os._exit(1)


def _worker_main(conn, limit: int | None, runner: Runner) -> None:
    from companion.process import configure_planner_process

    parent = multiprocessing.parent_process()
    if parent is not None:  # the campaign killed outright: stop now, not after this job
        threading.Thread(target=_exit_with, args=(parent.sentinel,), daemon=True).start()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    configure_planner_process()  # BLAS on one thread: the workers are the parallelism
    _limit_memory(limit)
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        conn.send(runner(job))


def _death(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        why = " (the kernel's out-of-memory killer?)" if -exitcode == signal.SIGKILL else ""
        return f"WorkerDied: the worker process was killed by {name}{why} while flying this job"
    return f"WorkerDied: the worker process exited with code {exitcode} while flying this job"


class _Worker:
    def __init__(self, ctx, limit: int | None, runner: Runner) -> None:
        from companion.process import portable_numerics

        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, limit, runner), daemon=True)
        with portable_numerics():  # the same rows on any CPU (companion.process)
            self.proc.start()
        child.close()
        self.job: Job | None = None
        self.t0 = 0.0
        self.eof = False  # its end of the pipe closed: the process is ending

    def give(self, job: Job) -> None:
        self.job, self.t0 = job, time.perf_counter()
        self.conn.send(job)

    def result(self) -> dict | None:
        """The finished job's row, or None if the worker died without one."""
        try:
            if self.conn.poll():
                return self.conn.recv()
        except (EOFError, OSError):
            self.eof = True
        return None

    def stop(self, *, kill: bool = False) -> None:
        if kill:
            self.proc.terminate()
        else:
            try:
                self.conn.send(None)
            except OSError:
                pass
        self.proc.join(timeout=10)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def run_pool(
    jobs: Iterable[Job],
    workers: int,
    on_row: Callable[[dict], None],
    *,
    memory_limit: int | None = None,
    runner: Runner = run_job,
) -> bool:
    """Run ``jobs`` on ``workers`` spawned processes; ``on_row`` for each row as it finishes
    (a dead worker's job gets an error row). False if interrupted (Ctrl-C)."""
    ctx = multiprocessing.get_context("spawn")
    it = iter(jobs)
    pool = [_Worker(ctx, memory_limit, runner) for _ in range(max(1, workers))]

    def feed(w: _Worker) -> None:
        job = next(it, None)
        w.job = None
        if job is not None:
            w.give(job)

    try:
        for w in pool:
            feed(w)
        while True:
            busy = [w for w in pool if w.job is not None]
            if not busy:
                return True
            wait([w.conn for w in busy] + [w.proc.sentinel for w in busy])
            for i, w in enumerate(pool):
                if w.job is None:
                    continue
                row = w.result()
                if row is not None:
                    on_row(row)
                    feed(w)
                elif w.eof or not w.proc.is_alive():
                    w.proc.join()  # (after EOF it is ending: no spinning on a ready pipe)
                    on_row(error_row(w.job, _death(w.proc.exitcode), time.perf_counter() - w.t0))
                    w.conn.close()
                    pool[i] = w = _Worker(ctx, memory_limit, runner)
                    feed(w)
    except KeyboardInterrupt:
        for w in pool:
            w.stop(kill=True)
        pool = []
        return False
    finally:
        for w in pool:
            w.stop()

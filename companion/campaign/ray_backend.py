"""``--backend ray``: the kinematic jobs as Ray tasks, with bounded in-flight work.

Input: the jobs, a row callback, the CPUs for a local Ray (``ray.init(num_cpus=...)``) or the
address of an existing cluster. The jobs go out in batches of ``batch_size`` (one task runs a
batch in order with :func:`companion.campaign.rows.run_jobs`, the same function the local pool
runs per job, so the rows are the same); at most ``max_in_flight`` tasks are submitted at once
and ``ray.wait`` hands back each batch as it finishes. Ctrl-C cancels the tasks in flight and
returns False. Ray is imported only here (``pip install 'swerve[ray]'``); the job carries the
scenario text, so workers on other machines need the package, not the campaign directory.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from itertools import islice

from companion.campaign.rows import Job, run_jobs

__all__ = ["run_ray"]


def _run_batch(jobs: list[Job]) -> list[dict]:
    """One Ray task: BLAS on one thread (as in the local pool's workers), then the jobs."""
    from companion.process import configure_planner_process

    configure_planner_process()
    return run_jobs(jobs)


def run_ray(
    jobs: Iterable[Job],
    on_row: Callable[[dict], None],
    *,
    num_cpus: int | None = None,
    address: str | None = None,
    batch_size: int = 4,
    max_in_flight: int | None = None,
) -> bool:
    """Run ``jobs`` on Ray; ``on_row`` per row as each batch finishes. False if interrupted."""
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError(
            "--backend ray needs Ray: pip install 'swerve[ray]' (or pip install ray)"
        ) from exc
    from companion.process import portable_numerics_env

    started = not ray.is_initialized()
    if started:  # the workers' environment: the same rows on any CPU (companion.process)
        runtime_env = {"env_vars": portable_numerics_env()}
        if address:
            ray.init(address=address, log_to_driver=False, runtime_env=runtime_env)
        else:
            ray.init(
                num_cpus=num_cpus,
                include_dashboard=False,
                log_to_driver=False,
                runtime_env=runtime_env,
            )
    task = ray.remote(num_cpus=1)(_run_batch)
    cpus = int(ray.cluster_resources().get("CPU", 1))
    limit = max_in_flight or max(2 * cpus, 1)
    it = iter(jobs)  # batches taken as Ray has room for them: the jobs may be drawn lazily
    pending: list = []
    try:
        while True:
            while len(pending) < limit and (batch := list(islice(it, batch_size))):
                pending.append(task.remote(batch))
            if not pending:
                break
            ready, pending = ray.wait(pending, num_returns=1)
            for rows in ray.get(ready):
                for row in rows:
                    on_row(row)
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref, force=True)
        return False
    finally:
        if started:
            ray.shutdown()
    return True

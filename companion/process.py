"""Process-wide settings for Swerve's entry points (``swerve fly``, the benchmarks).

Library modules never change the interpreter or its native libraries; the commands that own a
process call :func:`configure_planner_process` once at start-up:

- BLAS to one thread (threadpoolctl): the planner's batched evaluation is many small matrix
  products, where BLAS threads only add hand-off cost and compete with the I/O loop for the
  machine's cores;
- with ``responsive_io``, a 1 ms thread switch interval, so the link's I/O loop is not held up
  for CPython's default 5 ms by the planner worker thread.
"""

from __future__ import annotations

import sys

__all__ = ["configure_planner_process"]

_limits = None  # kept alive: threadpoolctl restores the old limits when it is collected


def configure_planner_process(*, responsive_io: bool = False) -> None:
    """Apply the settings above to this process (idempotent)."""
    global _limits
    from threadpoolctl import threadpool_limits

    if _limits is None:
        _limits = threadpool_limits(limits=1, user_api="blas")
    if responsive_io:
        sys.setswitchinterval(0.001)

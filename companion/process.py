"""Process-wide settings for Swerve's entry points (``swerve fly``, campaigns, the benchmarks).

Library modules never change the interpreter or its native libraries; the commands that own a
process call :func:`configure_planner_process` once at start-up:

- BLAS to one thread (threadpoolctl): the planner's batched evaluation is many small matrix
  products, where BLAS threads only add hand-off cost and compete with the I/O loop (or the
  other campaign workers) for the machine's cores. numpy and scipy each bring their own
  OpenBLAS, and threadpoolctl limits only the libraries already loaded, so both are loaded
  first: a limit set before ``import scipy`` left scipy's at one thread per core, and one set
  before ``import numpy`` limited nothing (campaign workers ran their matrix products on two
  threads each, 1.8 times the CPU time on this 2-core machine);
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
        import numpy  # noqa: F401 - load the BLAS libraries the limit is to cover
        import scipy.linalg  # noqa: F401

        _limits = threadpool_limits(limits=1, user_api="blas")
    if responsive_io:
        sys.setswitchinterval(0.001)

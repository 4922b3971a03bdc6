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

:func:`portable_numerics` is for the processes a campaign starts (its workers): it sets
``NPY_DISABLE_CPU_FEATURES`` for them so that numpy dispatches none of its AVX-512 loops.
Those (``arctan2`` and ``exp`` among them) differ from the C library's results in the last
bit, where numpy's other loops do not, and a closed loop of thousands of replans turns a last
bit into another flight: on an AVX-512 machine the same seeded encounters flew differently
from the machines without it (the planner-encounter tests, written on those, failed there).
Without those loops a campaign's rows are the same on both kinds of machine. A variable the
user has set is left as it is.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

__all__ = ["configure_planner_process", "portable_numerics", "portable_numerics_env"]

NPY_DISABLE = "NPY_DISABLE_CPU_FEATURES"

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


def portable_numerics_env() -> dict[str, str]:
    """The environment that keeps numpy's AVX-512 loops off in a process started with it (see
    the module docstring): ``{"NPY_DISABLE_CPU_FEATURES": names}`` with the AVX-512 groups
    this numpy build dispatches, or ``{}`` when it dispatches none or the variable is set."""
    if NPY_DISABLE in os.environ:
        return {}
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_dispatch__
    names = [n for n in __cpu_dispatch__ if n.startswith("AVX512") or n == "X86_V4"]
    return {NPY_DISABLE: " ".join(names)} if names else {}


@contextlib.contextmanager
def portable_numerics() -> Iterator[dict[str, str]]:
    """Set :func:`portable_numerics_env` in ``os.environ`` while processes are started (they
    inherit it), then restore it; yields what was set."""
    env = portable_numerics_env()
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        yield env
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v

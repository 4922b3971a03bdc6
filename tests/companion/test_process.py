"""companion.process: the entry points' process-wide settings, and no library import sets them."""

from __future__ import annotations

import subprocess
import sys


def _run(code: str) -> str:
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    return out.stdout.strip()


def test_importing_the_planner_changes_nothing_process_wide():
    code = (
        "import sys, numpy, scipy.interpolate\n"
        "from threadpoolctl import threadpool_info\n"
        "def state():\n"
        "    return sys.getswitchinterval(), [i['num_threads'] for i in threadpool_info()]\n"
        "before = state()\n"
        "import companion.planning, companion.fly.runner, companion.sim.kinematic\n"
        "import companion.bench.planner\n"
        "print(state() == before)"
    )
    assert _run(code) == "True"


def test_configure_limits_blas_to_one_thread_and_sets_the_switch_interval():
    code = (
        "import sys; from threadpoolctl import threadpool_info\n"
        "from companion.process import configure_planner_process\n"
        "configure_planner_process(responsive_io=True)\n"  # before numpy and scipy are imported
        "import numpy, scipy.interpolate, scipy.linalg\n"
        "blas = [i['num_threads'] for i in threadpool_info() if i['user_api'] == 'blas']\n"
        "print(len(blas) >= 2 and all(n == 1 for n in blas), sys.getswitchinterval())"
    )
    assert _run(code) == "True 0.001"  # numpy's and scipy's OpenBLAS both limited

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


def test_portable_numerics_names_the_avx512_loops_and_restores_the_environment(monkeypatch):
    import os

    from companion.process import NPY_DISABLE, portable_numerics, portable_numerics_env

    monkeypatch.delenv(NPY_DISABLE, raising=False)
    env = portable_numerics_env()
    assert set(env) <= {NPY_DISABLE}
    assert all(n.startswith("AVX512") or n == "X86_V4" for n in env.get(NPY_DISABLE, "").split())
    with portable_numerics() as set_now:
        assert set_now == env and all(os.environ[k] == v for k, v in env.items())
    assert NPY_DISABLE not in os.environ  # as it was
    monkeypatch.setenv(NPY_DISABLE, "AVX512_SPR")  # the user's own choice stays
    assert portable_numerics_env() == {}
    with portable_numerics():
        assert os.environ[NPY_DISABLE] == "AVX512_SPR"


def test_a_campaign_worker_computes_as_the_c_library_does():
    """numpy's arctan2 and exp in a pool worker equal libm's bit for bit (with the AVX-512
    loops on, they did not for 8 % and 5 % of these arguments on an AVX-512 AMD EPYC)."""
    from companion.campaign.pool import run_pool
    from companion.campaign.rows import Job

    rows: list[dict] = []
    job = Job("libm", None, 0, "swerve", "kinematic", 0, "", "x.yaml")
    assert run_pool([job], 1, rows.append, runner=_libm_mismatches)
    assert rows == [{"encounter": "libm", "arm": "swerve", "mismatches": 0}]


def _libm_mismatches(job) -> dict:
    import math

    import numpy as np

    rng = np.random.default_rng(0)
    x, y = rng.uniform(-10.0, 10.0, (2, 20000))
    bad = int(
        (np.arctan2(y, x) != np.array([math.atan2(b, a) for a, b in zip(x, y, strict=True)])).sum()
    )
    bad += int((np.exp(x) != np.array([math.exp(a) for a in x])).sum())
    return {"encounter": job.encounter, "arm": job.arm, "mismatches": bad}

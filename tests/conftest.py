"""Shared pytest configuration. Tests mirror the packages: tests/<package>/test_*.py.

The suite runs with numpy's AVX-512 loops off (``companion.process.portable_numerics``, as
campaign workers do): tests that fly seeded encounters pin whole closed-loop flights, and with
those loops on an AVX-512 machine flies some of them differently from the others. The
variable has to be set before numpy is imported (here, before any test module is; pytest-xdist
workers inherit it), so its value is asked of a child process.
"""

from __future__ import annotations

import os
import subprocess
import sys

if "NPY_DISABLE_CPU_FEATURES" not in os.environ:
    _ask = "from companion.process import portable_numerics_env as e; print(*e().values())"
    _names = subprocess.run(
        [sys.executable, "-c", _ask], capture_output=True, text=True, check=True
    ).stdout.strip()
    if _names:
        os.environ["NPY_DISABLE_CPU_FEATURES"] = _names

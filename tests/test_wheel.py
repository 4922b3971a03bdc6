"""The installable wheel: built with ``python -m build``, installed into a fresh virtual
environment outside the source tree, ``swerve demo`` flies and passes from a temporary
directory (so the scenarios and everything else it needs are inside the wheel)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


def _run(cmd, *, cwd, timeout, env=None):
    done = subprocess.run(
        [str(c) for c in cmd],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )
    assert done.returncode == 0, f"{cmd[:3]} exited {done.returncode}:\n{done.stderr[-3000:]}"
    return done


def test_wheel_installs_into_a_fresh_venv_and_the_demo_passes(tmp_path):
    dist = tmp_path / "dist"
    _run(
        [sys.executable, "-m", "build", "--wheel", "--outdir", dist, ROOT],
        cwd=tmp_path,
        timeout=300,
    )
    (wheel,) = dist.glob("swerve-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "mission/scenarios/demo.yaml" in names and "companion/cli.py" in names
    assert not any(n.startswith("tests/") for n in names)

    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True, clear=True).create(env_dir)
    bin_dir = env_dir / "bin"
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    clean["PATH"] = f"{bin_dir}{os.pathsep}{clean.get('PATH', '')}"
    _run(
        [bin_dir / "python", "-m", "pip", "install", "--quiet", wheel],
        cwd=tmp_path,
        timeout=900,
        env=clean,
    )
    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    where = _run(
        [bin_dir / "python", "-c", "import companion; print(companion.__file__)"],
        cwd=run_dir,
        timeout=60,
        env=clean,
    )
    assert Path(where.stdout.strip()).is_relative_to(env_dir)  # not the source tree

    _run([bin_dir / "swerve", "demo", "--out", "out"], cwd=run_dir, timeout=600, env=clean)
    summary = json.loads((run_dir / "out" / "summary.json").read_text(encoding="utf-8"))
    assert summary["mission_complete"] and summary["losses_of_separation"] == 0
    assert summary["nfz_incursions"] == 0
    assert (run_dir / "out" / "report.png").stat().st_size > 0

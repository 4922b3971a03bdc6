"""The ten worst encounters of the tiny model (seed 11, swerve arm), flown in the kinematic loop.

The files in ``regression/`` are the campaign's own encounter files (``swerve campaign run
--model tests/campaign/tiny_model.yaml --count 50 --seed 11``; ``swerve campaign report``
ranks them), flown with the campaign's planner seed for their (seed, index). Those in
:data:`PASSING` must keep every separation (all ten since 2026-12-24); any others still lose
separation and are expected failures. Not strict ones: a closed loop's outcome on a
borderline encounter hangs on the last bits of the floating point, which differ between
machines' numerical libraries (encounter 25 lost separation on the machines of 2026-12-16,
CI's included, and kept it on the one of 2026-12-18), so an XPASS is shown for attention, not
failed. Each flight must still keep out of the zones: that part is asserted whatever the
separation.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from companion.campaign.runner import run_seed
from companion.sim.kinematic import run_scenario
from mission.scenario import load_scenario

HERE = Path(__file__).with_name("regression")
FILES = sorted(HERE.glob("*.yaml"))
# encounter ids that now keep separation (seven since the direction bands' rescue, 2026-12-19,
# each by 75-287 m; 6, 7 and 32 since the span and separation first, 2026-12-24; none of them
# completes its mission within this tiny model's 1.2 x nominal time + 10 s, which the test
# does not ask of them)
PASSING: frozenset[str] = frozenset(
    f"tiny-s11-{i:06d}" for i in (6, 7, 9, 20, 22, 25, 26, 32, 35, 37)
)


def _seed_index(path: Path) -> tuple[int, int]:
    m = re.search(r"-s(\d+)-(\d+)$", path.stem)
    assert m, path
    return int(m.group(1)), int(m.group(2))


def test_the_regression_set_is_there():
    assert len(FILES) == 10


@pytest.mark.slow
@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_regression_encounter(path, request):
    seed, index = _seed_index(path)
    r = run_scenario(load_scenario(path), arm="swerve", seed=run_seed(seed, index))
    assert r.summary["nfz_incursions"] == 0, path.stem
    if path.stem not in PASSING:
        request.applymarker(pytest.mark.xfail(strict=False, reason="still loses separation"))
    assert r.losses_of_separation == 0, (path.stem, r.min_separation_m)

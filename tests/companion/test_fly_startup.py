"""swerve fly's start-up as a value: over an in-memory link to a fake vehicle, start_up waits
for home, loads the flight plan, reads the L1 tuning and hands back a FlySetup the runner is
built from (the start-up's values taken in without running the loops)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from companion.decode import Home, VehicleMode, VehicleState
from companion.fly.runner import FlyConfig, Runner
from companion.fly.startup import start_up, with_tuning
from companion.link import Link
from mission.frames import GeoOrigin
from tests.companion.fly_support import FakeVehicle, ManualClock, MemoryPort
from tests.companion.test_fly_flight_plan import fence, mission
from tests.companion.test_fly_runner import InlineWorker, StraightPlanner

REPO = Path(__file__).resolve().parents[2]


def connected(mode=15):
    clock = ManualClock(0.0)
    port = MemoryPort()
    vehicle = FakeVehicle(port, mode=mode)

    class Stepping:
        """Every read advances the vehicle by 25 ms (the start-up waits block on reads)."""

        def read(self, timeout_s):
            vehicle.step_ms()
            clock.advance(0.025)
            return port.read(timeout_s)

        def write(self, data):
            port.write(data)

        def close(self):
            pass

    link = Link(lambda: Stepping(), clock=clock, wall_clock=clock)
    link.wait_heartbeat(5.0, poll_s=0.0)
    return link, vehicle


def test_start_up_from_a_mission_file_gives_a_setup_the_runner_is_built_from(tmp_path):
    from mission.files import write_mission_file
    from mission.geofence import mission_to_fence
    from mission.plan import MissionPlan

    path = tmp_path / "m.plan"
    geofence = mission_to_fence(fence())
    write_mission_file(path, MissionPlan(mission=mission(), fence=geofence), allow_loss=True)
    link, vehicle = connected()
    said = []
    setup = start_up(link, FlyConfig(), mission=str(path), say=said.append)
    home = setup.decoder.home
    assert isinstance(home, Home) and home.alt_amsl_m == pytest.approx(850.0)
    assert setup.decoder.origin == home.origin()  # no scenario: the local frame is about home
    assert len(setup.plan.waypoints) == 3 and setup.plan.source == str(path)
    assert setup.params == {"NAVL1_PERIOD": 20.0, "WP_LOITER_RAD": 80.0}
    assert setup.config.setpoints.l1_period_s == 20.0
    assert setup.config.setpoints.loiter_radius_m == 80.0
    assert setup.config.setpoints.l1_damping == FlyConfig().setpoints.l1_damping  # not answered
    assert any("autopilot tuning" in line for line in said)
    assert any(isinstance(v, VehicleMode) for v in setup.backlog)
    runner = Runner(setup, StraightPlanner(), status_out=None, worker=InlineWorker())
    assert runner.mode_name == "GUIDED" and runner.takeover.phase.value == "active"
    assert isinstance(runner.state, VehicleState) and runner.counters["setpoints"] == 0
    assert runner.config is setup.config


def test_a_plan_with_its_own_origin_becomes_the_local_frame(tmp_path):
    text = (REPO / "mission" / "scenarios" / "head-on.yaml").read_text(encoding="utf-8")
    moved = text.replace("lat_deg: -19.87,", "lat_deg: -19.86,")
    assert moved != text
    path = tmp_path / "moved.yaml"
    path.write_text(moved, encoding="utf-8")
    link, _ = connected()
    said = []
    setup = start_up(link, FlyConfig(), mission=str(path), say=said.append)
    assert setup.decoder.origin == GeoOrigin(-19.86, -43.96, 850.0)
    assert setup.decoder.assembler.origin_source == "scenario"
    assert setup.decoder.home is not None and setup.decoder.time_s is not None  # kept
    assert any("has its own origin" in line for line in said)


def test_with_tuning_keeps_defaults_for_missing_or_non_positive_parameters():
    cfg = FlyConfig()
    assert with_tuning(cfg, {}) is cfg
    tuned = with_tuning(cfg, {"WP_LOITER_RAD": -90.0, "NAVL1_PERIOD": 0.0})
    assert tuned.setpoints.loiter_radius_m == 90.0
    assert tuned.setpoints.l1_period_s == cfg.setpoints.l1_period_s


def test_with_tuning_ignores_non_finite_parameters():
    cfg = FlyConfig()
    tuned = with_tuning(cfg, {"NAVL1_PERIOD": math.inf, "NAVL1_DAMPING": math.nan})
    assert tuned is cfg

"""Where the flight plan comes from: the vehicle (mission download), a file, or a scenario.

Inputs: the open :class:`companion.link.Link`, a message sink (the runner's ``handle``, so the
state keeps flowing while we wait) and the ``--mission`` / ``--scenario`` choices. Outputs: a
:class:`companion.fly.plan.FlightPlan`. Rate: once at start-up. State: none kept.

- ``vehicle`` (default): MISSION download with the mission package's
  :class:`mission.transfer.protocol.DownloadClient` driven over our link (so it appears in the
  tlog and uses our identity), then the FENCE download (exclusion zones -> no-fly zones; a
  vehicle without fence support simply yields none).
- ``FILE.plan`` / ``FILE.waypoints``: :func:`mission.files.read_mission_file` (mission + fence).
- ``FILE.yaml`` / ``.yml`` / ``.json``: a scenario (:func:`mission.scenario.load_scenario`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.fly.plan import FlightPlan, plan_from_mission, plan_from_scenario
from companion.link import COMPANION_COMPONENT, LinkError
from mission.frames import GeoOrigin
from mission.items import Mission

__all__ = ["download", "load_flight_plan", "wait_home"]

SCENARIO_SUFFIXES = (".yaml", ".yml", ".json")


def download(link, mission_type: int, sink: Callable[[object], None], timeout_s: float = 30.0):
    """Download the vehicle's items of ``mission_type`` over ``link``; raises the transfer's
    typed errors (MissionTimeout, MissionRejected) or LinkError when the link is down."""
    from mission.transfer.protocol import DownloadClient

    client = DownloadClient(
        mission_type,
        link.target_system,
        link.target_component,
        own_system=link.sysid,
        own_component=COMPANION_COMPONENT,
    )
    clock = link.clock
    start = clock()
    for msg in client.start(clock()):
        link.send(msg)
    while not client.finished:
        if clock() - start > timeout_s:
            raise LinkError(f"mission download (type {mission_type}) took over {timeout_s:g} s")
        for msg in link.poll(0.02):
            replies = client.handle(msg, clock())
            for reply in replies:
                link.send(reply)
            sink(msg)
        for reply in client.tick(clock()):
            link.send(reply)
    client.raise_for_error()
    return client.mission


def wait_home(link, runner, timeout_s: float) -> None:
    """Pump messages into ``runner`` until HOME_POSITION has been seen (LinkError on timeout)."""
    clock = link.clock
    start = clock()
    while runner.assembler.home is None:
        if clock() - start > timeout_s:
            raise LinkError(f"no HOME_POSITION from the vehicle within {timeout_s:g} s")
        for msg in link.poll(0.05):
            runner.handle(msg)


def load_flight_plan(
    mission_arg: str, link, runner, origin: GeoOrigin, home_alt_amsl_m: float
) -> FlightPlan:
    """The flight plan per ``--mission`` (``vehicle`` or a file path)."""
    if mission_arg == "vehicle":
        mission = download(link, mavlink.MAV_MISSION_TYPE_MISSION, runner.handle)
        try:
            fence = download(link, mavlink.MAV_MISSION_TYPE_FENCE, runner.handle, timeout_s=15.0)
        except Exception as exc:  # no fence support on the vehicle: no zones from it
            runner.counters["fence_download_failed"] += 1
            runner.last_fence_error = str(exc)
            fence = Mission((), mavlink.MAV_MISSION_TYPE_FENCE)
        return plan_from_mission(mission, origin, home_alt_amsl_m, fence, source="vehicle")
    path = Path(mission_arg)
    if path.suffix.lower() in SCENARIO_SUFFIXES:
        from mission.scenario import load_scenario

        return plan_from_scenario(load_scenario(path))
    from mission.files import read_mission_file

    mission_plan = read_mission_file(path)
    return plan_from_mission(
        mission_plan.mission,
        origin,
        home_alt_amsl_m,
        _fence_mission(mission_plan),
        source=str(path),
    )


def _fence_mission(mission_plan) -> Mission | None:
    """The file's geofence as MAVLink fence items (what a vehicle would serve)."""
    from mission.geofence import fence_to_mission

    fence = getattr(mission_plan, "fence", None)
    if fence is None or isinstance(fence, Mission):
        return fence
    return fence_to_mission(fence)


def read_params(
    link,
    names: tuple[str, ...],
    sink: Callable[[object], None],
    timeout_s: float = 1.5,
    settle_s: float = 0.4,
) -> dict[str, float]:
    """PARAM_REQUEST_READ each of ``names``; the values that came back. Gives up after
    ``timeout_s``, or ``settle_s`` after the last answer (a vehicle answers the ones it has at
    once and never answers the others). Missing ones are absent (the caller keeps defaults)."""
    clock = link.clock
    start = clock()
    got: dict[str, float] = {}
    last_ask = -1e9
    last_answer = None
    while clock() - start < timeout_s and len(got) < len(names):
        if last_answer is not None and clock() - last_answer > settle_s:
            break
        if clock() - last_ask >= 0.5:
            for name in names:
                if name not in got:
                    link.send(
                        mavlink.MAVLink_param_request_read_message(
                            link.target_system, link.target_component, name.encode(), -1
                        )
                    )
            last_ask = clock()
        for msg in link.poll(0.05):
            if msg.get_type() == "PARAM_VALUE":
                pid = msg.param_id
                if isinstance(pid, bytes):
                    pid = pid.decode("ascii", errors="replace")
                pid = pid.split("\x00", 1)[0]
                if pid in names:
                    got[pid] = float(msg.param_value)
                    last_answer = clock()
            sink(msg)
    return got

"""``swerve fly`` start-up as a value: connect, wait for home, learn the mission, read tuning.

Inputs: the open :class:`companion.link.Link` (heartbeat seen), the :class:`FlyConfig` from the
command line, the ``--mission`` choice and the scenario (if any). Output: a frozen
:class:`FlySetup` — the link, the decoder (origin and home known), the flight plan, the config
with the autopilot's L1 tuning, the parameters read, and everything the vehicle said meanwhile
(``backlog``, decoded, in order) for the runner to take in before it flies. Rate: once. State:
none kept. Every wait runs in the edge's one pump loop (:func:`companion.link.converse`).

Where the flight plan comes from (``--mission``):

- ``vehicle`` (default): MISSION download (:func:`companion.link.download`), then the FENCE
  download (exclusion zones -> no-fly zones; a vehicle without fence support simply yields
  none: ``fence_error``). ArduPilot's mission has home at seq 0, PX4's has no home item
  (``FlyConfig.autopilot`` says which; home is HOME_POSITION either way).

Parameters read: ArduPlane's L1 tuning (:data:`TUNING_PARAMS`, into the setpoint stage), or on
PX4 the offboard-loss failsafe (:data:`PX4_PARAMS`, reported: :func:`px4_failsafe_text`).
- ``FILE.plan`` / ``FILE.waypoints``: :func:`mission.files.read_mission_file` (mission + fence).
- ``FILE.yaml`` / ``.yml`` / ``.json``: a scenario (:func:`mission.scenario.load_scenario`).

With ``--scenario``, the scenario's yaws are put on the plan's waypoints and, for a vehicle
mission, its no-fly zones join the vehicle's fence. A plan with its own origin (a scenario
file) becomes the local frame: the decoder is re-oriented to it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from companion.decode import Decoded, Decoder, StateAssembler
from companion.fly.flight_plan import (
    FlightPlan,
    plan_from_mission,
    plan_from_scenario,
    with_yaws_from,
)
from companion.fly.runner import FlyConfig
from companion.link import Link, download, read_params, wait_home
from mission.conventions import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION
from mission.frames import GeoOrigin
from mission.items import Mission

__all__ = ["TUNING_PARAMS", "FlySetup", "load_flight_plan", "start_up", "with_tuning"]

SCENARIO_SUFFIXES = (".yaml", ".yml", ".json")
#: The ArduPlane parameters the setpoint stage is tuned with.
TUNING_PARAMS = ("NAVL1_PERIOD", "NAVL1_DAMPING", "WP_LOITER_RAD")
#: The PX4 parameters read at start-up: what PX4 does when the companion's stream stops (the
#: offboard-loss timeout and action), reported to the user; nothing is tuned from them.
PX4_PARAMS = ("COM_OF_LOSS_T", "COM_OBL_RC_ACT")
#: COM_OBL_RC_ACT's values (PX4's commander/failsafe); the first three need manual control
#: (RC): without it PX4 falls back to NAV_RCL_ACT's action.
PX4_OBL_ACTIONS = {
    0: "Position",
    1: "Altitude",
    2: "Stabilized",
    3: "Return",
    4: "Land",
    5: "Hold",
    6: "Terminate",
    7: "Disarm",
}


@dataclass(frozen=True)
class FlySetup:
    """What start-up learnt; the :class:`companion.fly.runner.Runner` is built from it. The
    decoder knows the origin of the local frame (the plan's) and the vehicle's home."""

    link: Link
    decoder: Decoder
    plan: FlightPlan
    config: FlyConfig
    params: dict[str, float]
    backlog: tuple[Decoded, ...] = ()
    fence_error: str | None = None


def with_tuning(config: FlyConfig, params: dict[str, float]) -> FlyConfig:
    """``config`` with the setpoint stage's L1 tuning from the parameters the vehicle gave
    (NAVL1_PERIOD, NAVL1_DAMPING, |WP_LOITER_RAD|; missing, non-positive or non-finite ones
    keep the defaults)."""
    tuning = {
        "l1_period_s": params.get("NAVL1_PERIOD"),
        "l1_damping": params.get("NAVL1_DAMPING"),
        "loiter_radius_m": abs(params["WP_LOITER_RAD"]) if "WP_LOITER_RAD" in params else None,
    }
    tuning = {k: v for k, v in tuning.items() if v is not None and 0 < v < math.inf}
    if not tuning:
        return config
    return replace(config, setpoints=replace(config.setpoints, **tuning))


def start_up(
    link: Link,
    config: FlyConfig,
    *,
    mission: str = "vehicle",
    scenario=None,
    home_timeout_s: float = 10.0,
    say: Callable[[str], None] = lambda text: None,
) -> FlySetup:
    """Wait for home (unless a scenario gives the origin and the mission is a file), load the
    flight plan, read the tuning parameters; returns the :class:`FlySetup`. Raises LinkError /
    OSError (link or file trouble), ValueError (a bad file, an empty mission) and the mission
    transfer's errors."""
    origin = scenario.origin if scenario is not None else None
    decoder = Decoder(link.target_system, StateAssembler(origin))
    backlog: list[Decoded] = []
    px4 = config.autopilot == "px4"
    # PX4's setpoints are above home: always know it there
    if origin is None or mission == "vehicle" or px4:
        wait_home(link, decoder, backlog.append, timeout_s=home_timeout_s)
    home = decoder.home
    home_alt = home.alt_amsl_m if home is not None else decoder.origin.alt_amsl_m
    fence_error = None
    if mission == "vehicle":
        mission_items = download(link, decoder, MISSION_TYPE_MISSION, backlog.append)
        try:
            fence = download(link, decoder, MISSION_TYPE_FENCE, backlog.append, timeout_s=15.0)
        except Exception as exc:  # no fence support on the vehicle: no zones from it
            fence_error = str(exc)
            fence = Mission((), MISSION_TYPE_FENCE)
        plan = plan_from_mission(
            mission_items, decoder.origin, home_alt, fence, source="vehicle", home_item=not px4
        )
    else:
        plan = load_flight_plan(mission, decoder.origin, home_alt)
    if px4:
        params = read_params(link, decoder, PX4_PARAMS, backlog.append, bytewise=True)
        say(px4_failsafe_text(params))
    else:
        params = read_params(link, decoder, TUNING_PARAMS, backlog.append)
        say(f"autopilot tuning: {params or 'not readable, ArduPlane defaults assumed'}")
    if scenario is not None:
        plan = with_yaws_from(plan, scenario)
        if plan.source == "vehicle" and scenario.no_fly_zones:
            # the scenario's zones are known no-fly zones too (a vehicle fence may lack them)
            plan = replace(plan, zones=tuple(plan.zones) + tuple(scenario.no_fly_zones))
    if plan.origin != decoder.origin:
        say(f"note: {plan.source} has its own origin; using it for the local frame")
        decoder = decoder.reoriented(plan.origin)
    return FlySetup(
        link,
        decoder,
        plan,
        config if px4 else with_tuning(config, params),
        params,
        tuple(backlog),
        fence_error,
    )


def px4_failsafe_text(params: dict[str, float]) -> str:
    """What PX4 will do if the companion's stream stops, from COM_OF_LOSS_T / COM_OBL_RC_ACT
    (PX4's defaults named when the vehicle did not answer)."""
    from mission.conventions import PX4_COM_OF_LOSS_T_DEFAULT_S

    timeout = params.get("COM_OF_LOSS_T")
    action = params.get("COM_OBL_RC_ACT")
    t_text = f"{timeout:g} s" if timeout is not None else f"{PX4_COM_OF_LOSS_T_DEFAULT_S:g} s?"
    if action is None:
        a_text = "COM_OBL_RC_ACT not readable"
    else:
        a_text = PX4_OBL_ACTIONS.get(int(action), f"action {int(action)}")
        if int(action) in (0, 1, 2):
            a_text += " (without manual control: NAV_RCL_ACT's action)"
    return f"PX4 offboard-loss failsafe: after {t_text} without setpoints -> {a_text}"


def load_flight_plan(mission_arg: str, origin: GeoOrigin, home_alt_amsl_m: float) -> FlightPlan:
    """The flight plan from a file (``--mission FILE``): a scenario, or a mission file with its
    geofence."""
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

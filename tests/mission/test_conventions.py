"""mission.conventions: the global frames and their altitude references, mode names."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission import conventions as c


def test_global_frames_and_their_altitude_reference():
    assert c.GLOBAL_FRAMES == {
        mavlink.MAV_FRAME_GLOBAL,
        mavlink.MAV_FRAME_GLOBAL_INT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
    assert c.altitude_amsl_m(c.FRAME_GLOBAL_INT, 970.0, 840.0) == 970.0
    assert c.altitude_amsl_m(c.FRAME_GLOBAL_RELATIVE_ALT_INT, 120.0, 840.0) == 960.0
    assert c.altitude_amsl_m(c.FRAME_GLOBAL_TERRAIN_ALT, 120.0, 840.0) == 960.0  # flat terrain
    with pytest.raises(ValueError, match="not a global frame"):
        c.altitude_amsl_m(mavlink.MAV_FRAME_LOCAL_NED, 10.0, 840.0)


def test_arduplane_modes_round_trip_and_unknown_numbers_are_named():
    assert c.ARDUPLANE_MODE_NUMBERS["GUIDED"] == 15 and c.ARDUPLANE_MODES[10] == "AUTO"
    assert all(c.ARDUPLANE_MODE_NUMBERS[n] == k for k, n in c.ARDUPLANE_MODES.items())
    assert c.arduplane_mode_name(99) == "MODE99"


def test_waypoint_commands_are_the_flown_nav_items():
    assert c.CMD_NAV_WAYPOINT in c.WAYPOINT_COMMANDS
    assert c.CMD_NAV_RETURN_TO_LAUNCH not in c.WAYPOINT_COMMANDS


def test_altitude_above_origin_follows_the_same_frame_rule():
    def above(frame, z):
        return c.altitude_above_origin_m(
            frame, z, origin_alt_amsl_m=800.0, home_above_origin_m=40.0
        )

    assert above(c.FRAME_GLOBAL, 970.0) == 170.0
    assert above(c.FRAME_GLOBAL_RELATIVE_ALT_INT, 120.0) == 160.0
    assert above(c.FRAME_GLOBAL_TERRAIN_ALT_INT, 120.0) == 160.0
    for frame in c.GLOBAL_FRAMES:  # the same answer as via AMSL
        assert above(frame, 120.0) == c.altitude_amsl_m(frame, 120.0, 840.0) - 800.0
    with pytest.raises(ValueError, match="not a global frame"):
        above(mavlink.MAV_FRAME_LOCAL_NED, 10.0)


def test_px4_custom_mode_packs_main_and_sub_modes_as_px4_does():
    # px4_custom_mode.h: main mode in bits 16-23, AUTO's sub mode in bits 24-31.
    assert c.px4_custom_mode(c.PX4_MODES["MISSION"]) == (4 << 16) | (4 << 24)
    assert c.px4_custom_mode(c.PX4_MODES["OFFBOARD"]) == 6 << 16
    assert all(c.px4_mode_name(c.px4_custom_mode(m)) == n for n, m in c.PX4_MODES.items())
    # A sub mode outside AUTO is not part of the mode.
    assert c.px4_mode_from_custom((6 << 16) | (3 << 24)) == c.PX4_MODES["OFFBOARD"]
    assert c.px4_mode_name(9 << 16) == "PX4:9.0"


def test_autopilot_names_from_heartbeat_values():
    assert c.autopilot_name(mavlink.MAV_AUTOPILOT_PX4) == "px4"
    assert c.autopilot_name(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA) == "ardupilot"
    assert c.autopilot_name(mavlink.MAV_AUTOPILOT_GENERIC) is None

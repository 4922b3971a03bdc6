"""Decode boundary (GLOBAL_POSITION_INT/ATTITUDE/VFR_HUD/HOME_POSITION/HEARTBEAT) and the
encoders, checked on recorded packed bytes round-tripped through pymavlink."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion import encode
from companion.decode import Decoder, StateAssembler, decode_heartbeat, is_autopilot_heartbeat
from mission.frames import GeoOrigin, geodetic_to_ned

ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)


def roundtrip(msg, sysid=1, compid=1):
    mav = mavlink.MAVLink(None, sysid, compid)
    buf = msg.pack(mav)
    (out,) = mavlink.MAVLink(None, 255, 0).parse_buffer(buf)
    return out, buf


def gpi(t_ms=12345, lat=-198700000, lon=-439600000, alt=970000, rel=120000, vx=2300, vy=-100):
    return mavlink.MAVLink_global_position_int_message(t_ms, lat, lon, alt, rel, vx, vy, 50, 9000)


def test_state_waits_for_home_then_uses_it_as_origin():
    sa = StateAssembler()
    assert sa.update(roundtrip(gpi())[0]) is None
    assert sa.time_s == pytest.approx(12.345)
    home = mavlink.MAVLink_home_position_message(
        -198700000, -439600000, 850000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0
    )
    sa.update(roundtrip(home)[0])
    att = mavlink.MAVLink_attitude_message(12300, 0.1, 0.02, 1.5, 0, 0, 0)
    sa.update(roundtrip(att)[0])
    hud = mavlink.MAVLink_vfr_hud_message(22.5, 23.0, 90, 50, 970.0, 0.0)
    sa.update(roundtrip(hud)[0])
    st = sa.update(roundtrip(gpi(vy=2300, vx=0))[0])
    assert st.origin_source == "home"
    assert (st.origin.lat_deg, st.origin.lon_deg, st.origin.alt_amsl_m) == pytest.approx(
        (-19.87, -43.96, 850.0)
    )
    assert st.north_m == pytest.approx(0.0, abs=1e-6) and st.down_m == pytest.approx(-120.0)
    assert st.altitude_m == pytest.approx(120.0)
    assert (st.vn_m_s, st.ve_m_s, st.vd_m_s) == pytest.approx((0.0, 23.0, 0.5))
    assert st.course_rad == pytest.approx(math.pi / 2)
    assert (st.roll_rad, st.pitch_rad, st.yaw_rad) == pytest.approx((0.1, 0.02, 1.5))
    assert st.airspeed_m_s == pytest.approx(22.5) and st.relative_alt_m == pytest.approx(120.0)


def test_scenario_origin_overrides_home():
    origin = GeoOrigin(-19.871, -43.96, 800.0)
    sa = StateAssembler(origin)
    st = sa.update(roundtrip(gpi())[0])
    n, e, d = geodetic_to_ned(-19.87, -43.96, 970.0, origin)
    assert st.origin_source == "scenario"
    assert (st.north_m, st.east_m, st.down_m) == pytest.approx((float(n), float(e), float(d)))


def test_heartbeat_mode_and_autopilot_filter():
    hb = mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_FIXED_WING,
        mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
        mavlink.MAV_MODE_FLAG_SAFETY_ARMED | 1,
        15,
        mavlink.MAV_STATE_ACTIVE,
        3,
    )
    msg, _ = roundtrip(hb)
    mode = decode_heartbeat(msg)
    assert mode.name == "GUIDED" and mode.is_guided and mode.armed
    assert is_autopilot_heartbeat(msg, 1) and not is_autopilot_heartbeat(msg, 2)
    gcs, _ = roundtrip(
        mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3
        ),
        sysid=255,
        compid=190,
    )
    assert not is_autopilot_heartbeat(gcs)


def test_reposition_encoding():
    msg, buf = roundtrip(encode.reposition(1, 1, -19.8712345, -43.9654321, 120.0), 1, 191)
    assert buf[0] == 0xFD  # MAVLink 2
    assert msg.get_srcComponent() == 191
    assert msg.command == mavlink.MAV_CMD_DO_REPOSITION
    assert msg.frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert (msg.x, msg.y) == (-198712345, -439654321)
    assert msg.z == pytest.approx(120.0)
    assert int(msg.param2) & mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE == 0
    assert msg.param4 == 0.0  # clockwise loiter


@pytest.mark.parametrize("bad", [dict(lat_deg=math.nan), dict(lat_deg=95.0), dict(alt_m=math.inf)])
def test_reposition_rejects_bad_input(bad):
    args = dict(lat_deg=-19.87, lon_deg=-43.96, alt_m=120.0) | bad
    with pytest.raises(ValueError):
        encode.reposition(1, 1, **args)


@pytest.mark.parametrize(
    ("course", "deg"), [(0.0, 0.0), (math.pi / 2, 90.0), (-math.pi / 2, 270.0), (-1e-18, 0.0)]
)
def test_change_heading_is_course_over_ground_in_0_360(course, deg):
    msg, _ = roundtrip(encode.change_heading(1, 1, course, 5.3))
    assert msg.command == mavlink.MAV_CMD_GUIDED_CHANGE_HEADING
    assert msg.param1 == 0.0  # HEADING_TYPE_COURSE_OVER_GROUND
    assert msg.param2 == pytest.approx(deg) and 0.0 <= msg.param2 < 360.0
    assert msg.param3 == pytest.approx(5.3)


def test_set_mode_and_message_interval():
    msg, _ = roundtrip(encode.set_mode(1, 1, 12))
    assert msg.command == mavlink.MAV_CMD_DO_SET_MODE and (msg.param1, msg.param2) == (1.0, 12.0)
    msg, _ = roundtrip(encode.set_message_interval(1, 1, 33, 10.0))
    assert msg.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL
    assert (msg.param1, msg.param2) == (33.0, 100000.0)
    hb, _ = roundtrip(encode.heartbeat(), 1, 191)
    assert hb.type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER


def test_traffic_report_carries_the_sender_of_its_message():
    adsb = mavlink.MAVLink_adsb_vehicle_message(
        0xA00001, -198700000, -439600000, 1, 970000, 0, 0, 0, b"X", 1, 0, 1, 0
    )
    msg, _ = roundtrip(adsb, sysid=1, compid=156)
    decoder = Decoder(1, StateAssembler(ORIGIN))
    (report,) = decoder.decode(msg)
    assert (report.src_system, report.src_component) == (1, 156)
    assert report.source == (1, 156)


def home(lat=-198700000, lon=-439600000, alt=850000):
    return mavlink.MAVLink_home_position_message(lat, lon, alt, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0)


def test_decoder_counts_every_message_once_and_rejects_unusable_content():
    decoder = Decoder(1, StateAssembler(None))
    gcs_hb = mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3
    )
    messages = [
        home(lat=-950000000),  # |lat| > 90: would become the origin
        home(alt=-2_000_000_000),
        gpi(lat=2_000_000_000),
        mavlink.MAVLink_attitude_message(100, math.nan, 0.0, 0.0, 0, 0, 0),
        mavlink.MAVLink_vfr_hud_message(math.inf, 0.0, 0, 0, 0.0, 0.0),
        gcs_hb,
        mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0),
        home(),
        mavlink.MAVLink_attitude_message(100, 0.1, 0.0, 0.2, 0, 0, 0),
        gpi(),
    ]
    values = [v for m in messages for v in decoder.decode(roundtrip(m)[0])]
    assert decoder.rejected == {
        "HOME_POSITION.out_of_range": 2,
        "GLOBAL_POSITION_INT.out_of_range": 1,
        "ATTITUDE.nan": 1,
        "VFR_HUD.nan": 1,
    }
    assert decoder.counters == {"HEARTBEAT": 1, "SYS_STATUS": 1}
    assert decoder.accepted == {"HOME_POSITION": 1, "ATTITUDE": 1, "GLOBAL_POSITION_INT": 1}
    total = sum(decoder.rejected.values()) + decoder.counters.total() + decoder.accepted.total()
    assert total == len(messages)
    assert decoder.home.lat_deg == pytest.approx(-19.87)  # the bad homes changed nothing
    state = values[-1]
    assert state.roll_rad == pytest.approx(0.1) and math.isnan(state.airspeed_m_s)

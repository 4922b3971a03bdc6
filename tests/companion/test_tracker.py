"""Traffic tracker: every rejection reason, velocity from heading+speed, prediction, expiry,
R_view and vertical band filters."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.decode import TrafficReport, decode_traffic
from companion.tracker import Tracker, TrackerConfig
from mission.frames import GeoOrigin, ned_to_geodetic

ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)
ALL = 1 | 2 | 4 | 8 | 16


def report(
    n=1000.0,
    e=0.0,
    alt=120.0,
    t=10.0,
    icao=0xA00001,
    heading_deg=180.0,
    speed=30.0,
    flags=ALL,
    **kw,
):
    lat, lon, alt_amsl = ned_to_geodetic(n, e, -alt, ORIGIN)
    fields = dict(
        time_s=t,
        icao=icao,
        callsign="TRF1",
        lat_deg=float(lat),
        lon_deg=float(lon),
        altitude_type=1,
        alt_m=float(alt_amsl),
        heading_rad=math.radians(heading_deg),
        hor_speed_m_s=speed,
        ver_speed_up_m_s=0.0,
        flags=flags,
        tslc_s=0.0,
        emitter_type=1,
        squawk=0,
    )
    fields.update(kw)
    return TrafficReport(**fields)


def test_accepts_and_converts_velocity_from_heading_and_speed():
    tr = Tracker()
    assert tr.update(report(heading_deg=90.0, speed=20.0, ver_speed_up_m_s=2.0), ORIGIN)
    (track,) = tr.tracks(10.0)
    np.testing.assert_allclose(track.position_ned_m, [1000.0, 0.0, -120.0], atol=0.05)
    np.testing.assert_allclose(track.velocity_ned_m_s, [0.0, 20.0, -2.0], atol=1e-9)
    assert track.velocity_valid and track.altitude_valid


def test_constant_velocity_prediction():
    tr = Tracker()
    tr.update(report(heading_deg=180.0, speed=30.0), ORIGIN)
    (track,) = tr.tracks(12.5)
    np.testing.assert_allclose(track.position_ned_m[:2], [1000.0 - 75.0, 0.0], atol=0.05)
    assert track.t_s == 12.5


@pytest.mark.parametrize(
    ("kwargs", "reason"),
    [
        (dict(icao=0), "icao_zero"),
        (dict(icao=0x123456), "own_icao"),
        (dict(flags=ALL & ~1), "no_coords"),
        (dict(lat_deg=math.nan), "nan"),
        (dict(hor_speed_m_s=math.inf), "nan"),
        (dict(lat_deg=91.0), "out_of_range"),
        (dict(lon_deg=-181.0), "out_of_range"),
        (dict(alt_m=50000.0), "out_of_range"),
        (dict(heading_rad=math.radians(360.0)), "out_of_range"),
        (dict(hor_speed_m_s=700.0), "out_of_range"),
        (dict(tslc_s=11.0), "stale"),
    ],
)
def test_rejections_are_counted_by_reason(kwargs, reason):
    tr = Tracker(TrackerConfig(own_icao=0x123456))
    assert not tr.update(report(**kwargs), ORIGIN)
    assert tr.counters[reason] == 1
    assert len(tr) == 0 and tr.counters["accepted"] == 0


def test_out_of_order_report_rejected():
    tr = Tracker()
    assert tr.update(report(t=10.0), ORIGIN)
    assert not tr.update(report(t=9.0, n=0.0), ORIGIN)
    assert tr.counters["out_of_order"] == 1
    assert tr.tracks(10.0)[0].position_ned_m[0] == pytest.approx(1000.0, abs=0.05)


def test_missing_altitude_is_taken_as_our_altitude_and_never_band_filtered():
    tr = Tracker(TrackerConfig(vertical_band_m=30.0))
    assert tr.update(report(flags=ALL & ~2, alt_m=0.0), ORIGIN, own_down_m=-120.0)
    assert tr.counters["no_altitude"] == 1
    (track,) = tr.tracks(10.0, own_ned_m=[0.0, 0.0, -500.0])
    assert not track.altitude_valid
    assert track.position_ned_m[2] == -120.0
    assert track.velocity_ned_m_s[2] == 0.0


def test_missing_velocity_estimated_from_successive_positions():
    tr = Tracker()
    flags = ALL & ~8
    tr.update(report(n=1000.0, t=10.0, flags=flags), ORIGIN)
    assert tr.tracks(10.0)[0].velocity_ned_m_s[0] == 0.0  # nothing to difference yet
    tr.update(report(n=970.0, t=11.0, flags=flags), ORIGIN)
    (track,) = tr.tracks(11.0)
    assert not track.velocity_valid
    np.testing.assert_allclose(track.velocity_ned_m_s[:2], [-30.0, 0.0], atol=0.05)
    assert tr.counters["no_velocity"] == 2


def test_stale_tracks_expire_after_the_configured_time():
    tr = Tracker(TrackerConfig(expiry_s=2.0))
    tr.update(report(t=10.0), ORIGIN)
    assert len(tr.tracks(12.0)) == 1
    assert tr.tracks(12.01) == ()
    assert tr.counters["expired"] == 1


def test_default_expiry_coasts_a_five_second_dropout():
    tr = Tracker()
    tr.update(report(t=0.0), ORIGIN)
    assert len(tr.tracks(5.6)) == 1  # 5 s without reports after a 2 Hz report: coasting
    assert len(tr.tracks(10.0)) == 1 and tr.tracks(10.1) == ()


def test_view_range_and_vertical_band_filters():
    tr = Tracker(TrackerConfig(view_range_m=1500.0, vertical_band_m=30.0))
    tr.update(report(icao=1, n=1000.0, alt=120.0), ORIGIN)
    tr.update(report(icao=2, n=2000.0, alt=120.0), ORIGIN)  # beyond R_view
    tr.update(report(icao=3, n=500.0, alt=200.0), ORIGIN)  # outside the band
    tr.update(report(icao=4, n=500.0, alt=145.0), ORIGIN)  # inside the band
    kept = tr.tracks(10.0, own_ned_m=[0.0, 0.0, -120.0])
    assert [t.icao for t in kept] == [1, 4]
    assert tr.counters["filtered_range"] == 1 and tr.counters["filtered_band"] == 1
    assert len(tr.tracks(10.0)) == 4  # filters do not delete tracks


def test_decode_traffic_converts_mavlink_units():
    msg = mavlink.MAVLink_adsb_vehicle_message(
        ICAO_address=0xA00001,
        lat=-198700000,
        lon=-439600000,
        altitude_type=1,
        altitude=970000,
        heading=18000,
        hor_velocity=3000,
        ver_velocity=-150,
        callsign=b"TRF1",
        emitter_type=1,
        tslc=1,
        flags=ALL,
        squawk=1200,
    )
    r = decode_traffic(msg, time_s=3.5)
    assert r.lat_deg == pytest.approx(-19.87) and r.lon_deg == pytest.approx(-43.96)
    assert r.alt_m == pytest.approx(970.0)
    assert r.heading_rad == pytest.approx(math.pi)
    assert r.hor_speed_m_s == pytest.approx(30.0) and r.ver_speed_up_m_s == pytest.approx(-1.5)
    assert r.callsign == "TRF1" and r.time_s == 3.5 and r.tslc_s == 1.0

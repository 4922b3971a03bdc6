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
        (dict(hor_speed_m_s=351.0), "implausible_speed"),
        (dict(ver_speed_up_m_s=-201.0), "implausible_speed"),
        (dict(tslc_s=-1.0), "out_of_range"),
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


def test_the_band_holds_a_track_seen_inside_it_through_a_noisy_altitude():
    own = [0.0, 0.0, -120.0]
    tr = Tracker(TrackerConfig(vertical_band_m=30.0))  # band_hold_s 3 s by default
    tr.update(report(icao=1, n=500.0, alt=100.0, t=10.0, speed=0.0), ORIGIN)  # 20 m below
    tr.update(report(icao=2, n=500.0, alt=200.0, t=10.0, speed=0.0), ORIGIN)  # never inside
    assert [t.icao for t in tr.tracks(10.0, own_ned_m=own)] == [1]
    tr.update(report(icao=1, n=500.0, alt=85.0, t=11.0, speed=0.0), ORIGIN)  # 35 m: noise
    assert [t.icao for t in tr.tracks(11.0, own_ned_m=own)] == [1]
    assert [t.icao for t in tr.tracks(13.0, own_ned_m=own)] == [1]  # 3 s since inside
    assert tr.counters["band_held"] == 2
    assert tr.tracks(13.1, own_ned_m=own) == ()  # outside for longer: filtered
    tr.update(report(icao=1, n=500.0, alt=110.0, t=14.0, speed=0.0), ORIGIN)  # back inside
    assert [t.icao for t in tr.tracks(14.0, own_ned_m=own)] == [1]
    assert tr.counters["filtered_band"] == 5 + 1  # icao 2 at all five queries, icao 1 once


def test_no_band_hold_filters_at_the_first_report_outside():
    own = [0.0, 0.0, -120.0]
    tr = Tracker(TrackerConfig(vertical_band_m=30.0, band_hold_s=0.0))
    tr.update(report(n=500.0, alt=100.0, t=10.0, speed=0.0), ORIGIN)
    assert len(tr.tracks(10.0, own_ned_m=own)) == 1
    tr.update(report(n=500.0, alt=85.0, t=10.5, speed=0.0), ORIGIN)
    assert tr.tracks(10.5, own_ned_m=own) == ()
    with pytest.raises(ValueError, match="band_hold_s"):
        TrackerConfig(band_hold_s=-1.0)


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


# -- hardening: plausibility, teleports, sources, caps -------------------------------------------


def test_fields_whose_flag_is_clear_are_not_judged():
    tr = Tracker()
    # no heading / velocity flag: a garbage heading and speed are not used, so not rejected
    r = report(flags=1 | 2, heading_rad=math.radians(655.35), hor_speed_m_s=655.35)
    assert tr.update(r, ORIGIN)
    # no altitude flag: a garbage altitude is not used either (the track is at our altitude)
    assert tr.update(report(icao=2, flags=ALL & ~2, alt_m=-2e6), ORIGIN, own_down_m=-100.0)
    assert tr.counters["accepted"] == 2


def test_a_report_far_from_the_prediction_is_a_teleport():
    tr = Tracker()
    assert tr.update(report(n=1000.0, t=10.0, heading_deg=180.0, speed=30.0), ORIGIN)
    # 1 s later the prediction is n = 970; 150 m + 10 m allowed
    assert tr.update(report(n=970.0 - 150.0, t=11.0), ORIGIN)
    assert not tr.update(report(n=820.0 - 30.0 - 200.0, t=12.0), ORIGIN)
    assert tr.counters["teleport"] == 1
    (track,) = tr.tracks(12.0)
    assert track.position_ned_m[0] == pytest.approx(820.0 - 30.0, abs=0.1)  # the prediction


def test_teleport_bound_grows_with_the_time_since_the_last_report():
    tr = Tracker()
    assert tr.teleport_bound_m(0.0, True) == pytest.approx(150.0)
    assert tr.teleport_bound_m(4.0, True) == pytest.approx(150.0 + 0.5 * 20.0 * 16.0)
    assert tr.teleport_bound_m(1.0, False) == pytest.approx(150.0 + 10.0 + 350.0)
    tr.update(report(n=1000.0, t=0.0, speed=0.0, heading_deg=0.0), ORIGIN)
    assert not tr.update(report(n=1000.0 + 200.0, t=0.5, speed=0.0, heading_deg=0.0), ORIGIN)
    tr = Tracker()
    tr.update(report(n=1000.0, t=0.0, speed=0.0, heading_deg=0.0), ORIGIN)
    assert tr.update(report(n=1000.0 + 200.0, t=4.0, speed=0.0, heading_deg=0.0), ORIGIN)


def test_a_track_without_reported_velocity_may_move_at_the_speed_limit():
    tr = Tracker()
    no_vel = ALL & ~8
    tr.update(report(n=0.0, t=0.0, flags=no_vel), ORIGIN)
    assert tr.update(report(n=400.0, t=1.0, flags=no_vel), ORIGIN)  # 400 m in 1 s: < 510 m
    assert not tr.update(report(n=400.0 + 30.0 * 400, t=2.0, flags=no_vel), ORIGIN)


def test_three_consistent_teleported_reports_restart_the_track():
    tr = Tracker()
    assert tr.update(report(n=1000.0, t=0.0, heading_deg=0.0, speed=20.0), ORIGIN)
    # the aircraft is now reported 3 km away, moving consistently there
    far = [report(n=4000.0 + 20.0 * k, t=1.0 + k, heading_deg=0.0, speed=20.0) for k in range(3)]
    assert not tr.update(far[0], ORIGIN) and not tr.update(far[1], ORIGIN)
    assert tr.tracks(2.0)[0].position_ned_m[0] == pytest.approx(1040.0, abs=0.1)
    assert tr.update(far[2], ORIGIN)
    assert tr.counters["teleport"] == 2 and tr.counters["restarted"] == 1
    assert tr.tracks(3.0)[0].position_ned_m[0] == pytest.approx(4040.0, abs=0.1)


def test_alternating_fake_positions_never_move_the_track():
    tr = Tracker()
    tr.update(report(n=1000.0, t=0.0, heading_deg=0.0, speed=20.0), ORIGIN)
    for k in range(1, 20):
        t = 0.5 * k
        fake = report(n=3000.0 + 20.0 * t, t=t, heading_deg=0.0, speed=20.0)
        real = report(n=1000.0 + 20.0 * t, t=t, heading_deg=0.0, speed=20.0)
        assert not tr.update(fake, ORIGIN)
        assert tr.update(real, ORIGIN)
    assert tr.counters["restarted"] == 0 and tr.counters["teleport"] == 19
    assert tr.tracks(9.5)[0].position_ned_m[0] == pytest.approx(1190.0, abs=0.1)


def test_an_icao_is_bound_to_the_source_that_created_it_until_it_expires():
    tr = Tracker(TrackerConfig(expiry_s=2.0))
    assert tr.update(report(n=1000.0, t=0.0, src_system=1, src_component=1), ORIGIN)
    # the same address from another sender, at a plausible position: still rejected
    assert not tr.update(report(n=990.0, t=0.5, src_system=1, src_component=156), ORIGIN)
    assert not tr.update(report(n=5000.0, t=1.0, src_system=7, src_component=1), ORIGIN)
    assert tr.counters["source_conflict"] == 2
    assert tr.update(report(n=970.0, t=1.0, src_system=1, src_component=1), ORIGIN)
    # once the first sender is silent past the expiry, the other may take the address
    assert tr.update(report(n=500.0, t=3.5, src_system=1, src_component=156), ORIGIN)
    assert tr.counters["expired"] == 1
    assert not tr.update(report(n=400.0, t=4.0, src_system=1, src_component=1), ORIGIN)
    (track,) = tr.tracks(3.5)
    assert track.position_ned_m[0] == pytest.approx(500.0, abs=0.1)


def test_track_cap_keeps_the_nearest():
    tr = Tracker(TrackerConfig(max_tracks=3))
    own = [0.0, 0.0, -120.0]
    for icao, n in ((1, 3000.0), (2, 2000.0), (3, 1000.0)):
        assert tr.update(report(icao=icao, n=n, speed=0.0), ORIGIN, own_ned_m=own)
    assert not tr.update(report(icao=4, n=4000.0, speed=0.0), ORIGIN, own_ned_m=own)
    assert tr.counters["capacity"] == 1
    assert tr.update(report(icao=5, n=500.0, speed=0.0), ORIGIN, own_ned_m=own)
    assert tr.counters["evicted"] == 1 and len(tr) == 3
    assert [t.icao for t in tr.tracks(10.0)] == [2, 3, 5]  # the farthest (1) went
    # a held track is updated whatever its distance
    assert tr.update(report(icao=2, n=2000.0, t=10.5, speed=0.0), ORIGIN, own_ned_m=own)


def test_the_planner_query_gives_at_most_the_nearest_max_planner_tracks():
    tr = Tracker(TrackerConfig(max_planner_tracks=2))
    for icao, n in ((1, 900.0), (2, 300.0), (3, 600.0), (4, 100.0)):
        tr.update(report(icao=icao, n=n, speed=0.0), ORIGIN)
    kept = tr.tracks(10.0, own_ned_m=[0.0, 0.0, -120.0])
    assert [t.icao for t in kept] == [2, 4]
    assert tr.counters["capped"] == 2
    assert len(tr.tracks(10.0)) == 4  # no cap without an ownship (not the planner's query)


def test_every_report_is_accepted_or_rejected_for_one_reason():
    rng = np.random.default_rng(3)
    tr = Tracker(TrackerConfig(own_icao=7, max_tracks=5))
    n = 0
    for k in range(400):
        t = 0.05 * k
        kw = dict(
            icao=int(rng.integers(0, 12)),
            n=float(rng.normal(0.0, 3000.0)),
            t=t + float(rng.normal(0.0, 0.5)),
            speed=float(rng.uniform(0.0, 400.0)),
            flags=int(rng.integers(0, 32)),
            src_component=int(rng.integers(1, 3)),
        )
        tr.update(report(**kw), ORIGIN)
        n += 1
        if k % 50 == 0:
            tr.tracks(t)
    assert tr.counters["accepted"] + sum(tr.rejected.values()) == n
    assert len(tr) <= 5
    assert all(tr.rejected[r] > 0 for r in ("icao_zero", "own_icao", "no_coords", "teleport"))

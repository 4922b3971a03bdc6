"""Scoring on synthetic truth logs with known answers (written and read as real logs)."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.scoring import SUMMARY_KEYS, flown_curvature, score, summary_ok, zone_episodes
from mission.truth import TruthLogWriter, read_truth_log
from mission.zones import CircleZone, PolygonZone

RATE_HZ = 10.0
ZERO_ATT = {"vd_m_s": 0.0, "roll_rad": 0.0, "pitch_rad": 0.0, "yaw_rad": 0.0, "airspeed_m_s": 23.0}


def make_log(tmp_path, t, own_ne, *, own_vel=None, own_down=None, intruders=(), zones=(),
             waypoints=None, band=30.0, name="synthetic"):  # fmt: skip
    """Write a truth log: ownship (T, 2) track; intruders = [(icao, present (T,), ned (T, 3))]."""
    t = np.asarray(t, float)
    own_ne = np.asarray(own_ne, float)
    if own_vel is None:
        own_vel = np.column_stack([np.gradient(own_ne[:, i], t) for i in range(2)])
    if own_down is None:
        own_down = np.full(len(t), -120.0)
    if waypoints is None:
        waypoints = [own_ne[0].tolist(), own_ne[-1].tolist()]
    header = {
        "scenario": name,
        "origin": {"lat_deg": -19.87, "lon_deg": -43.96, "alt_amsl_m": 850.0},
        "safe_radius_m": 50.0,
        "min_turn_radius_m": 100.0,
        "separation_band_m": band,
        "waypoints": [
            {"north_m": n, "east_m": e, "yaw_deg": None, "acceptance_radius_m": r}
            for n, e, r in ((w[0], w[1], w[2] if len(w) > 2 else 50.0) for w in waypoints)
        ],
        "no_fly_zones": list(zones),
        "rate_hz": RATE_HZ,
    }
    path = tmp_path / f"{name}.jsonl"
    with TruthLogWriter(path, header) as w:
        for k in range(len(t)):
            own = dict(ZERO_ATT, north_m=own_ne[k, 0], east_m=own_ne[k, 1], down_m=own_down[k],
                       vn_m_s=own_vel[k, 0], ve_m_s=own_vel[k, 1])  # fmt: skip
            intr = [
                {"icao": icao, "callsign": f"T{icao}", "north_m": ned[k, 0], "east_m": ned[k, 1],
                 "down_m": ned[k, 2], "vn_m_s": 0.0, "ve_m_s": 0.0, "vd_m_s": 0.0}
                for icao, present, ned in intruders if present[k]
            ]  # fmt: skip
            w.write_sample(t[k], own, intruders=intr, mode="GUIDED", mission_seq=1)
    return read_truth_log(path)


def straight(t, v=23.0):
    return np.column_stack([v * t, np.zeros_like(t)])


T = np.arange(0.0, 80.0, 1 / RATE_HZ)


def head_on_intruder(offset_e, alt=120.0):
    # southbound 25 m/s; closest approach at t = 2000/48 = 41.666.. s, between two samples
    ned = np.column_stack([2000 - 25 * T, np.full_like(T, offset_e), np.full_like(T, -alt)])
    return (0xA1, np.ones(len(T), bool), ned)


def test_pass_at_exactly_r_safe_is_not_a_loss(tmp_path):
    s = score(make_log(tmp_path, T, straight(T), intruders=[head_on_intruder(50.0)]))
    assert s["losses_of_separation"] == 0
    assert s["min_separation_m"] == pytest.approx(50.0, abs=1e-9)


def test_fast_pass_between_samples_is_caught(tmp_path):
    """At 49.99 m every *sample* is > 50 m (3.2 m along-track at the nearest samples)."""
    log = make_log(tmp_path, T, straight(T), intruders=[head_on_intruder(49.99)])
    d_samples = np.hypot(*(log.intruders[0xA1].ned_m[:, :2] - log.own_ned[:, :2]).T)
    assert d_samples.min() > 50.0
    s = score(log)
    assert s["losses_of_separation"] == 1
    assert s["min_separation_m"] == pytest.approx(49.99, abs=1e-6)


def test_vertical_band(tmp_path):
    above = score(make_log(tmp_path, T, straight(T), intruders=[head_on_intruder(0.0, 150.0)]))
    assert above["losses_of_separation"] == 0 and above["min_separation_m"] is None
    inside = score(make_log(tmp_path, T, straight(T), intruders=[head_on_intruder(0.0, 149.0)]))
    assert inside["losses_of_separation"] == 1 and inside["min_separation_m"] < 1.0


def test_two_separate_episodes(tmp_path):
    """An intruder weaving across the ownship's path: in, out (> R), in again = 2 losses;
    a second intruder with a gap in presence while close also gives 2 (presence breaks)."""
    own = straight(T)
    # 1: east offset oscillates 0 -> 200 -> 0 while flying alongside (same north)
    e1 = 200 * (1 - np.cos(2 * np.pi * T / 40.0)) / 2  # 0 at t=0, 40, 80
    ned1 = np.column_stack([own[:, 0], e1, np.full_like(T, -120.0)])
    present1 = T > 10.0  # starts far (e=100+), closes at t=40, opens, closes again at t=80
    # 2: sits 20 m off, present for t in [5, 15) and [20, 30)
    ned2 = np.column_stack([own[:, 0], np.full_like(T, 20.0), np.full_like(T, -120.0)])
    present2 = ((T >= 5) & (T < 15)) | ((T >= 20) & (T < 30))
    log = make_log(tmp_path, T, own, intruders=[(1, present1, ned1), (2, present2, ned2)])
    s = score(log)
    assert s["losses_of_separation"] == 2 + 2
    assert s["min_separation_m"] == pytest.approx(0.0, abs=1e-6)


def test_no_traffic(tmp_path):
    s = score(make_log(tmp_path, T, straight(T)))
    assert s["min_separation_m"] is None and s["losses_of_separation"] == 0


SQUARE = {"polygon": [[1000, 100], [1200, 100], [1200, 300], [1000, 300]]}


def test_incursion_clipping_a_polygon_corner(tmp_path):
    """Samples a = (999, 102) and b = (1002, 99) are both outside; between them the track
    cuts the corner (1000, 100) for s in (1/3, 2/3)."""
    k = np.arange(-30, 31)
    own = np.column_stack([1002 + 3.0 * (k - 1), 99 - 3.0 * (k - 1)])  # k=0 -> a, k=1 -> b
    t = np.arange(len(k)) / RATE_HZ
    log = make_log(tmp_path, t, own, zones=[SQUARE])
    from mission.zones import PolygonZone

    assert not PolygonZone(tuple(map(tuple, SQUARE["polygon"]))).contains(own).any()
    s = score(log)
    assert s["nfz_incursions"] == 1
    assert s["min_nfz_clearance_m"] > 0  # the samples themselves never were inside
    # the same line moved 1.5 m + 1.5 m outwards (n + e = 1098 < 1100) misses the corner
    s2 = score(make_log(tmp_path, t, own - [1.5, 1.5], zones=[SQUARE], name="b"))
    assert s2["nfz_incursions"] == 0


def test_circle_incursions_counted_per_episode(tmp_path):
    circle = {"circle": {"north_m": 500.0, "east_m": 0.0, "radius_m": 100.0}}
    far = {"circle": {"north_m": 500.0, "east_m": 150.0, "radius_m": 150.0}}  # tangent at e=0
    t = np.arange(0, 100, 0.1)
    own = np.column_stack([20 * t, np.zeros_like(t)])  # straight through the circle once
    s = score(make_log(tmp_path, t, own, zones=[circle]))
    assert s["nfz_incursions"] == 1 and s["min_nfz_clearance_m"] == pytest.approx(-100, abs=1)
    # out and back through it: two episodes; tangent to the other: none
    back = np.column_stack([np.where(t < 50, 20 * t, 2000 - 20 * t), np.zeros_like(t)])
    s = score(make_log(tmp_path, t, back, zones=[circle, far], name="back"))
    assert s["nfz_incursions"] == 2


def test_zone_episodes_between_sparse_samples_and_on_the_boundary():
    """Every sample outside, yet two passes through the circle between samples: 2 episodes;
    one sample inside joined by the segments on either side: 1; along an edge: 0."""
    circle = CircleZone(0.0, 0.0, 50.0)
    zig = np.array([[-100.0, -10.0], [100.0, 10.0], [100.0, 80.0], [-100.0, 20.0]])
    assert not circle.contains(zig).any()
    assert zone_episodes(zig, circle) == 2
    assert zone_episodes(np.array([[-100.0, 0.0], [0.0, 0.0], [100.0, 0.0]]), circle) == 1
    square = PolygonZone(tuple(map(tuple, SQUARE["polygon"])))
    along = np.array([[1000.0, 50.0], [1000.0, 350.0], [1300.0, 350.0]])  # edge, then outside
    assert zone_episodes(along, square) == 0
    assert zone_episodes(np.zeros((0, 2)), square) == 0
    assert zone_episodes(np.array([[1100.0, 200.0]]), square) == 1


def test_waypoints_in_order(tmp_path):
    """Fly start -> B -> A -> B: B passed first does not count; A then B does."""
    a, b = (1000.0, 0.0), (1000.0, 1000.0)
    legs = [(0.0, 0.0), b, a, b]
    pts = np.concatenate(
        [np.linspace(legs[i], legs[i + 1], 500, endpoint=False) for i in range(3)] + [[b]]
    )
    t = np.arange(len(pts)) * 0.1
    s = score(make_log(tmp_path, t, pts, waypoints=[[0, 0], [*a, 30], [*b, 30]]))
    assert s["waypoints_total"] == 2 and s["waypoints_reached"] == 2 and s["mission_complete"]
    # legs 2 and 3 fly at 20 m/s: A is 30 m away 1.5 s before t = 100, B before t = 150
    # (B's first pass at t = 48.5, before A, does not count)
    assert s["waypoint_reached_s"] == pytest.approx([98.5, 148.5])
    # without the final leg: A reached, B (passed only before A) is not
    s = score(make_log(tmp_path, t[:1000], pts[:1000], waypoints=[[0, 0], [*a, 30], [*b, 30]],
                       name="short"))  # fmt: skip
    assert s["waypoints_reached"] == 1 and not s["mission_complete"]


def test_waypoint_passed_between_samples(tmp_path):
    """Samples 23 m apart pass 10 m abeam the waypoint midway: each sample is 15.2 m away."""
    t = np.arange(0, 20, 1.0)
    own = np.column_stack([23 * t - 11.5, np.full_like(t, 10.0)])
    wp = [[0, 0], [23 * 5, 0, 12.0]]
    s = score(make_log(tmp_path, t, own, waypoints=wp))
    assert s["waypoints_reached"] == 1
    assert s["waypoint_reached_s"][0] == pytest.approx(5.5 - math.sqrt(12**2 - 10**2) / 23)


@pytest.mark.parametrize("radius_m", [95.0, 200.0])
def test_circle_curvature_is_one_over_r_despite_noise(tmp_path, radius_m):
    rng = np.random.default_rng(3)
    v = 23.0
    t = np.arange(0, 90, 0.02)  # 50 Hz
    th = v * t / radius_m
    own = radius_m * np.column_stack([np.sin(th), 1 - np.cos(th)])
    vel = v * np.column_stack([np.cos(th), np.sin(th)])
    own_noisy = own + rng.normal(0, 0.1, own.shape)
    vel_noisy = vel + rng.normal(0, 0.05, vel.shape)
    k = flown_curvature(t, vel_noisy, own_noisy)
    assert np.median(k) == pytest.approx(1 / radius_m, rel=0.01)
    assert k.max() == pytest.approx(1 / radius_m, rel=0.05)
    # positions only (velocity missing): still 1/R from the noise-free positions
    k2 = flown_curvature(t, np.full_like(vel, np.nan), own)
    assert np.median(k2) == pytest.approx(1 / radius_m, rel=0.01)


def test_curvature_of_straight_flight_and_turn_log(tmp_path):
    rng = np.random.default_rng(4)
    t = np.arange(0, 60, 0.1)
    vel = np.column_stack([np.full_like(t, 23.0), np.zeros_like(t)]) + rng.normal(
        0, 0.05, (len(t), 2)
    )
    s = score(make_log(tmp_path, t, straight(t), own_vel=vel))
    assert s["max_flown_curvature_per_m"] < 2e-3
    # flown length covers the mission window: until the last waypoint is reached
    t_end = s["waypoint_reached_s"][-1] if s["mission_complete"] else t[-1]
    assert s["flown_length_m"] == pytest.approx(23 * t_end, rel=0.01)
    assert s["sim_seconds"] == pytest.approx(t[-1])


def test_summary_keys_and_replan_figures(tmp_path):
    log = make_log(tmp_path, T, straight(T), intruders=[head_on_intruder(120.0)])
    s = score(log)
    assert set(SUMMARY_KEYS) <= set(s)
    assert s["replans"] is None and s["replan_ms_p50"] is None and s["wall_seconds"] is None
    assert s["scenario"] == "synthetic" and s["safe_radius_m"] == 50.0
    json.dumps(s, allow_nan=False)
    ms = list(range(1, 101))
    s = score(log, replan_stats={"replan_ms": ms, "infeasible_replans": 3}, wall_seconds=12.5)
    assert s["replans"] == 100 and s["infeasible_replans"] == 3
    assert s["replan_ms_p50"] == pytest.approx(50.5) and s["replan_ms_p99"] == pytest.approx(99.01)
    assert s["wall_seconds"] == 12.5
    s2 = score(log.path, replan_stats={"replans": 7, "infeasible_replans": 0,
                                       "replan_ms_p50": 4.0, "replan_ms_p99": 9.0})  # fmt: skip
    assert (s2["replans"], s2["replan_ms_p50"], s2["replan_ms_p99"]) == (7, 4.0, 9.0)
    assert summary_ok(s) and s["mission_complete"]
    records = [
        {"t_s": 0.1, "latency_ms": 12.0, "feasible": True},
        {"t_s": 0.2, "latency_ms": 30.0, "feasible": False, "kept_previous": True},
        {"t_s": 0.3, "event": "replan_overdue"},
        {"event": "exit", "wall_s": 3.0},
    ]
    s3 = score(log, planner_records=records)
    assert (s3["replans"], s3["infeasible_replans"], s3["replan_ms_p50"]) == (2, 1, 21.0)
    with pytest.raises(ValueError, match="not both"):
        score(log, planner_records=records, replan_stats={"replans": 1})
    bad = dict(s, losses_of_separation=1)
    assert not summary_ok(bad)


@pytest.mark.parametrize("name", ["demo", "crowded"])
def test_non_avoiding_nominal_flight_of_a_builtin(tmp_path, name):
    """Flying the demo/crowded nominal path blindly: every aimed intruder is a loss, every zone
    on the path an incursion, the mission completes, curvature peaks at 1/R_min."""
    from mission.nominal import nominal_track
    from mission.scenario import load_builtin
    from mission.truth import header_from_scenario

    sc = load_builtin(name)
    r = sc.aircraft.min_turn_radius_m
    t, ne = nominal_track(sc.waypoints_ne(), r, sc.aircraft.airspeed_m_s, 0.1)
    vel = np.column_stack([np.gradient(ne[:, i], t) for i in range(2)])
    path = tmp_path / "truth.jsonl"
    with TruthLogWriter(path, header_from_scenario(sc, RATE_HZ)) as w:
        for k, tk in enumerate(t):
            own = dict(ZERO_ATT, north_m=ne[k, 0], east_m=ne[k, 1], down_m=-sc.altitude_m,
                       vn_m_s=vel[k, 0], ve_m_s=vel[k, 1])  # fmt: skip
            intr = []
            for tr in sc.traffic:
                st = tr.state_at(tk)
                if st is not None:
                    (n, e, d), (vn, ve, vd) = st
                    intr.append({"icao": tr.icao, "callsign": tr.callsign, "north_m": n,
                                 "east_m": e, "down_m": d, "vn_m_s": vn, "ve_m_s": ve,
                                 "vd_m_s": vd})  # fmt: skip
            w.write_sample(tk, own, intruders=intr)
    s = score(path)
    assert s["scenario"] == name and s["mission_complete"] and s["waypoints_total"] == 3
    zones_on_path = sum(bool(z.contains(ne).any()) for z in sc.no_fly_zones)
    assert s["nfz_incursions"] == zones_on_path >= 2
    assert s["losses_of_separation"] == (2 if name == "demo" else 7)
    assert s["min_separation_m"] < 5.0
    assert s["max_flown_curvature_per_m"] == pytest.approx(1 / r, rel=0.05)
    # the mission window ends where the last waypoint's acceptance circle is entered
    assert s["flown_length_m"] == pytest.approx(s["waypoint_reached_s"][-1] * 23.0, rel=0.01)
    assert not summary_ok(s)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-400, 400),
    st.floats(-400, 400),
    st.floats(-40, 40),
    st.floats(-40, 40),
    st.sampled_from([1.0, 2.0, 10.0]),
)
def test_min_separation_is_the_exact_cpa_at_any_rate(n0, e0, vn, ve, rate_hz):
    """Straight-line encounters: the scored minimum equals the closed-form closest approach,
    whatever the sample rate; losses are 1 iff that minimum is under R_safe."""
    from mission.scoring import separation_episodes
    from mission.truth import IntruderTrack

    t = np.arange(0.0, 60.0 + 1e-9, 1.0 / rate_hz)
    own = np.column_stack([23.0 * t, np.zeros_like(t)])
    rel0, vrel = np.array([n0, e0]), np.array([vn, ve])
    intr = own + rel0 + t[:, None] * vrel
    den = float(vrel @ vrel)
    ts = 0.0 if den == 0 else min(max(-float(rel0 @ vrel) / den, 0.0), 60.0)
    cpa = float(np.hypot(*(rel0 + ts * vrel)))
    track = IntruderTrack(1, "X", t, np.column_stack([intr, np.full_like(t, -120.0)]),
                          np.zeros((len(t), 3)), np.arange(len(t)))  # fmt: skip
    losses, best = separation_episodes(own, track, np.full(len(t), -120.0), 50.0, 30.0)
    assert best == pytest.approx(cpa, abs=1e-6)
    if abs(cpa - 50.0) > 1e-3:
        assert losses == (1 if cpa < 50.0 else 0)


def test_loiter_after_the_last_waypoint_is_outside_the_mission_window(tmp_path):
    # 40 s straight north to a waypoint at 920 m, then the autopilot's own 60 m loiter
    t = np.arange(0.0, 100.0, 0.1)
    leg = np.column_stack([23.0 * np.minimum(t, 40.0), np.zeros_like(t)])
    phase = np.clip(t - 40.0, 0.0, None) * 23.0 / 60.0
    loiter = np.column_stack([60.0 * np.sin(phase), 60.0 * (1.0 - np.cos(phase))])
    own = leg + loiter
    waypoints = [[0.0, 0.0], [920.0, 0.0]]
    s = score(make_log(tmp_path, t, own, waypoints=waypoints))
    assert s["mission_complete"]
    assert s["max_flown_curvature_per_m"] < 1e-3  # the 1/60 m^-1 loiter is not counted
    assert s["flown_length_m"] == pytest.approx(920.0 - 50.0, abs=3.0)
    # the same track without completing the mission: the loiter counts
    s2 = score(make_log(tmp_path, t, own, waypoints=[[0.0, 0.0], [5000.0, 0.0]]))
    assert not s2["mission_complete"]
    assert s2["max_flown_curvature_per_m"] == pytest.approx(1 / 60.0, rel=0.05)

"""One trajectory, two paths to a score: the SITL's (TruthLogWriter -> JSONL file -> score(path))
and the kinematic loop's (companion.sim.outcome.truth_log in memory -> score(log)). The
summaries must be identical on every key, so loss of separation, incursion and waypoint
reached mean the same in a kinematic run and a SITL flight."""

from __future__ import annotations

import numpy as np

from companion.sim.kinematic import run_closed_loop
from companion.sim.outcome import IntruderTruth, Trajectory, truth_header, truth_log
from companion.sim.scenarios import encounter
from companion.state import Waypoint
from mission.scenario import load_builtin
from mission.scoring import SUMMARY_KEYS, score
from mission.truth import INTRUDER_KEYS, OWN_KEYS, TruthLogWriter, header_from_scenario

RATE_HZ = 10.0
ALT_M = 100.0


def _write_like_the_sitl(path, header: dict, traj: Trajectory) -> None:
    """The trajectory through TruthLogWriter, as fdm.sim writes its truth: one sample per
    row, listing the intruders present (finite) at that row."""
    with TruthLogWriter(path, header) as w:
        for k, t in enumerate(traj.t_s):
            own = [*traj.own_ned_m[k], *traj.own_vel_ned_m_s[k], np.nan, 0.0, traj.course_rad[k]]
            intruders = [
                {"icao": icao, "callsign": it.callsign,
                 **dict(zip(INTRUDER_KEYS, [*it.ned_m[k], *it.vel_ned_m_s[k]], strict=True))}
                for icao, it in traj.intruders.items()
                if np.all(np.isfinite(it.ned_m[k]))
            ]  # fmt: skip
            w.write_sample(
                t,
                dict(zip(OWN_KEYS, [*own, traj.airspeed_m_s[k]], strict=True)),
                intruders=intruders,
                mode="GUIDED",
                armed=True,
                mission_seq=0,
            )


def _synthetic() -> tuple[dict, Trajectory]:
    """North at 20 m/s for 100 s at 100 m: waypoints at 600 m and 1500 m reached, one far
    east never; through a 30 m circle zone at 1000 m (one incursion); an intruder alongside
    that closes to 20 m twice (two episodes) and vanishes for 5 s; one 100 m above us at 10 m
    horizontally (outside the band: no loss); one appearing late, far away."""
    t = np.arange(0.0, 100.0 + 1e-9, 1.0 / RATE_HZ)
    n = len(t)
    own = np.column_stack([20.0 * t, np.zeros(n), np.full(n, -ALT_M)])
    vel = np.tile([20.0, 0.0, 0.0], (n, 1))
    offset = np.where(((t >= 20) & (t < 30)) | ((t >= 50) & (t < 60)), 20.0, 80.0)
    a = np.column_stack([own[:, 0], offset, own[:, 2]])
    a[(t >= 70) & (t < 75)] = np.nan
    above = own + [0.0, 10.0, -100.0]
    late = np.where((t >= 90)[:, None], own + [0.0, 900.0, 0.0], np.nan)
    intruders = {
        0xA1: IntruderTruth("ALONG", a, np.where(np.isnan(a), np.nan, vel)),
        0xA2: IntruderTruth("ABOVE", above, vel),
        0xA3: IntruderTruth("LATE", late, np.where(np.isnan(late), np.nan, vel)),
    }
    traj = Trajectory(t, own, vel, np.zeros(n), np.full(n, 20.0), intruders)
    wps = [
        Waypoint(0.0, 0.0, 0.0),
        Waypoint(600.0, 0.0, 0.0, 50.0),
        Waypoint(1500.0, 0.0, None, 50.0),
        Waypoint(1500.0, 3000.0, None, 50.0),
    ]
    zones = [("circle", 1000.0, 0.0, 30.0), ("polygon", [(300, 200), (400, 200), (400, 300)])]
    header = truth_header(
        wps, zones, safe_radius_m=50.0, min_turn_radius_m=100.0, rate_hz=RATE_HZ,
        scenario="synthetic", altitude_m=ALT_M,
    )  # fmt: skip
    return header, traj


def test_one_trajectory_scores_identically_from_the_sitl_file_and_in_memory(tmp_path):
    header, traj = _synthetic()
    path = tmp_path / "truth.jsonl"
    _write_like_the_sitl(path, header, traj)
    from_file = score(path)
    in_memory = score(truth_log(header, traj))
    assert set(SUMMARY_KEYS) <= set(in_memory)
    assert from_file == in_memory
    # the trajectory exercises every figure the two paths must agree on
    assert in_memory["losses_of_separation"] == 2
    assert in_memory["min_separation_m"] == 20.0
    assert in_memory["nfz_incursions"] == 1 and in_memory["min_nfz_clearance_m"] < 0
    assert (in_memory["waypoints_reached"], in_memory["waypoints_total"]) == (2, 3)
    assert not in_memory["mission_complete"]


def test_a_kinematic_run_scores_as_its_truth_log_written_like_the_sitl(tmp_path):
    e = encounter("synthetic-head-on")
    r = run_closed_loop(e.waypoints, e.intruders, e.zones, duration_s=e.duration_s)
    path = tmp_path / "truth.jsonl"
    _write_like_the_sitl(path, r.truth.header, r.trajectory)
    stats = {"replans": r.replans, "infeasible_replans": r.infeasible_replans,
             "replan_ms": list(r.replan_ms)}  # fmt: skip
    assert score(path, replan_stats=stats) == r.summary
    assert r.summary["truth_samples"] == len(r.t_s) and r.summary["mission_complete"]
    # the result's figures are the summary's
    assert r.losses_of_separation == r.summary["losses_of_separation"] == 0
    assert r.min_separation_m == r.summary["min_separation_m"]


def test_truth_header_has_the_sitl_header_keys():
    sc = load_builtin("crowded")
    sitl = header_from_scenario(sc, RATE_HZ)
    header, _ = _synthetic()
    assert set(header) == set(sitl)
    assert header["altitude_m"] == ALT_M and header["separation_band_m"] == 30.0
    assert header["no_fly_zones"][0] == {
        "circle": {"north_m": 1000.0, "east_m": 0.0, "radius_m": 30.0}
    }
    assert header["no_fly_zones"][1]["polygon"][0] == [300.0, 200.0]

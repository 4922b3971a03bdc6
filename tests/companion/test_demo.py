"""The demo's own pieces: the truth-log follower behind its progress lines, and its usage errors."""

from __future__ import annotations

import subprocess
import sys

from companion.demo.run import DemoPaths, TruthFollower, progress_line, restart_command
from mission.truth import TruthLogWriter

OWN = dict(
    north_m=0.0,
    east_m=0.0,
    down_m=-120.0,
    vn_m_s=23.0,
    ve_m_s=0.0,
    vd_m_s=0.0,
    roll_rad=0.0,
    pitch_rad=0.0,
    yaw_rad=0.0,
    airspeed_m_s=23.0,
)
HEADER = {
    "scenario": "t",
    "waypoints": [
        {"north_m": 0, "east_m": 0, "acceptance_radius_m": 50},
        {"north_m": 1000, "east_m": 0, "acceptance_radius_m": 50},
        {"north_m": 1000, "east_m": 1000, "acceptance_radius_m": 50},
    ],
}


def test_follower_counts_waypoints_in_order_and_waits_for_partial_lines(tmp_path):
    path = tmp_path / "truth.jsonl"
    follower = TruthFollower(path)
    assert follower.poll() is None  # no file yet
    with open(path, "w", encoding="utf-8") as f:
        w = TruthLogWriter(f, HEADER)
        # passes the second waypoint first: must not count (order), then the first one
        w.write_sample(1.0, {**OWN, "north_m": 1000.0, "east_m": 990.0})
        w.write_sample(2.0, {**OWN, "north_m": 980.0, "east_m": 0.0}, mode="GUIDED")
        f.write('{"type": "sample", "t_s": 3.0, "own": {"north_m": 1000')  # half a line
        f.flush()
        sample = follower.poll()
        assert sample["t_s"] == 2.0 and follower.reached == 1 and follower.waypoints_total == 2
        f.write(', "east_m": 1010}}\n')
        f.flush()
        assert follower.poll()["t_s"] == 3.0
        assert follower.reached == 2


def test_progress_line_names_the_nearest_intruder():
    sample = {
        "t_s": 42.0,
        "mode": "GUIDED",
        "own": {"north_m": 0.0, "east_m": 0.0},
        "intruders": [{"north_m": 300.0, "east_m": 400.0}, {"north_m": 0.0, "east_m": 900.0}],
    }
    line = progress_line(sample, 1, 4)
    assert "t=  42.0 s" in line and "GUIDED" in line and "waypoints 1/4" in line
    assert "nearest intruder    500 m" in line
    assert "no traffic" in progress_line({**sample, "intruders": []}, 0, 4)


def _demo(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "companion", "demo", *args],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=cwd,
    )


def test_demo_lists_builtins_one_line_each_with_its_description():
    from mission.scenario import builtin_names, load_builtin

    proc = _demo("--list")
    assert proc.returncode == 0
    lines = proc.stdout.splitlines()
    assert [line.split()[0] for line in lines] == builtin_names()
    for name, line in zip(builtin_names(), lines, strict=True):
        first = " ".join(load_builtin(name).description.split()).split(". ")[0]
        assert first and first in line, name
    head_on = lines[builtin_names().index("head-on")]
    assert head_on.endswith("[1 leg, 1 intruder, 0 zones, 200 s]")


def test_latencies_are_printed_to_a_tenth_of_a_millisecond():
    from companion.demo.cli import _ms

    assert _ms(21.091059999999928) == "21.1" and _ms(1.258) == "1.3" and _ms(None) == "n/a"


def test_bad_scenario_is_exit_2_naming_the_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "version: 1\nname: bad\norigin: {lat_deg: 0, lon_deg: 0, alt_amsl_m: 0}\n"
        "aircraft: {model: J3Cub, airspeed_m_s: 23, min_turn_radius_m: -5, safe_radius_m: 50}\n"
        "altitude_m: 100\nmission: [{north_m: 0, east_m: 0}, {north_m: 900, east_m: 0}]\n"
        "duration_s: 60\n"
    )
    proc = _demo(str(bad), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    assert "aircraft.min_turn_radius_m" in proc.stderr
    assert not (tmp_path / "out").exists()  # nothing was started or written


def test_unknown_scenario_is_exit_2():
    proc = _demo("no-such-scenario")
    assert proc.returncode == 2
    assert "no-such-scenario" in proc.stderr


def test_input_counters_come_from_the_last_exit_record():
    from companion.demo.run import INPUT_COUNTER_KEYS, input_counters

    records = [
        {"t_s": 1.0, "latency_ms": 3.0},
        {"t_s": 2.0, "event": "input_dropped", "traffic_rejected": {"teleport": 1}},
        {"event": "exit", "traffic_rejected": {"teleport": 2}, "link_dropped": {"foreign": 1},
         "decode_rejected": {}},
    ]  # fmt: skip
    assert input_counters(records) == {
        "traffic_rejected": {"teleport": 2},
        "link_dropped": {"foreign": 1},
        "decode_rejected": {},
    }
    assert input_counters(records[:2]) == dict.fromkeys(INPUT_COUNTER_KEYS)  # killed: no exit


def test_restart_command_drops_preplan_and_logs_under_restart(tmp_path):
    paths = DemoPaths(tmp_path)
    first = ["py", "-m", "companion", "fly", "--connect", "udpin:127.0.0.1:5", "--tlog",
             str(paths.tlog), "--log-dir", str(tmp_path), "--takeover", "--preplan"]  # fmt: skip
    again = restart_command(first, paths)
    assert "--preplan" not in again and "--takeover" in again
    assert again[again.index("--tlog") + 1] == str(tmp_path / "restart" / "fly.tlog")
    assert again[again.index("--log-dir") + 1] == str(tmp_path / "restart")
    assert again[again.index("--connect") + 1] == "udpin:127.0.0.1:5"

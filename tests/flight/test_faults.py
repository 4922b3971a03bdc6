"""Injected faults, each flown end to end through ``swerve demo`` (real ``swerve sitl`` and
``swerve fly`` processes over loopback UDP) with the outcome a user expects, scored from the
SITL's truth log.

Each test writes a scenario file: a built-in scenario with a ``faults:`` section appended
(the SITL applies the vehicle's faults, the demo orchestrator kills and restarts the
companion). The figures each test prints (``FIGURES ...``) are the README's "measured
outcome" column.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from companion.logs import read_planner_log, read_tlog
from mission.frames import geodetic_to_ned
from mission.scenario import load_builtin, load_scenario
from mission.truth import read_truth_log
from tests.flight.demo_run import run_demo, start_demo
from tests.flight.fly_harness import REPO, setpoint_vehicle_times

pytestmark = pytest.mark.flight

SPEEDUP = float(os.environ.get("SWERVE_FLIGHT_SPEEDUP", "8"))


def scenario_with_faults(tmp_path: Path, builtin: str, faults_yaml: str) -> Path:
    """A scenario file: the built-in ``builtin`` with ``faults_yaml`` as its faults section."""
    text = Path(load_builtin(builtin).path).read_text()
    path = tmp_path / f"{builtin}-faults.yaml"
    path.write_text(text.rstrip("\n") + "\nfaults:\n" + faults_yaml)
    load_scenario(path)  # valid
    return path


def demo(scenario: Path, out: Path, speedup: float = SPEEDUP, extra: tuple[str, ...] = ()) -> dict:
    """Run ``swerve demo`` to the end (cleaned up by PID; ``extra``: more ``swerve demo``
    arguments); its summary and process facts."""
    wall_limit = 180.0 + 3.0 * load_scenario(scenario).duration_s / speedup
    r = run_demo(scenario, out, speedup=speedup, wall_limit_s=wall_limit, extra_args=extra)
    return {"rc": r.rc, "summary": r.summary, "out": r.out, "context": r.context}


def assert_safe_and_complete(result: dict) -> dict:
    s = result["summary"]
    assert s is not None, result["context"]
    assert s["mission_complete"], result["context"]
    assert s["losses_of_separation"] == 0, result["context"]
    assert s["nfz_incursions"] == 0, result["context"]
    assert result["rc"] == 0, result["context"]
    return s


def fault_counters(out: Path) -> dict:
    log = read_truth_log(out / "truth.jsonl")
    return [e for e in log.events if e["what"] == "fault_counters"][-1]


def figures(name: str, s: dict, **extra) -> None:
    parts = [
        f"complete={s['mission_complete']}",
        f"min_sep={None if s['min_separation_m'] is None else round(s['min_separation_m'], 1)}",
        f"LoS={s['losses_of_separation']}",
        f"NFZ={s['nfz_incursions']}",
    ]
    parts += [f"{k}={v}" for k, v in extra.items()]
    sys.stderr.write(f"\nFIGURES {name}: {' '.join(parts)}\n")


LOSSY = """\
  link: {loss: 0.2, delay_s: 0.15, jitter_s: 0.05}
"""


# crowded's first zone lies on the mission line 330 m from the start, which the aircraft
# reaches at t = 14.6 s if it boots flying the mission (AUTO). Over the lossy link the
# companion's start-up (parameter reads and the mission and fence downloads, retried on
# wall-clock timeouts) takes 1-4 s of wall time: at 8x it took over at 18.3 s, inside the zone,
# and even at 2x a slow start-up on CI (over 7 s wall) once let it in. So crowded boots
# circling its start (LOITER), as an operator holds an aircraft until the companion is up; the
# companion takes over from there. Its traffic is scripted on sim time, so the encounters fall
# elsewhere on the path than in the AUTO flight: the figures print how close they came.
LOSSY_MODE = {"crowded": ("--mode", "LOITER")}


@pytest.mark.parametrize("builtin", ["head-on", "crossing-90", "crowded"])
def test_lossy_delayed_link_whole_flight_is_still_safe(tmp_path, builtin):
    path = scenario_with_faults(tmp_path, builtin, LOSSY)
    result = demo(path, tmp_path / "out", extra=LOSSY_MODE.get(builtin, ()))
    s = assert_safe_and_complete(result)
    c = fault_counters(result["out"])
    up = c["to_vehicle_lost"] / c["to_vehicle_sent"]
    down = c["from_vehicle_lost"] / c["from_vehicle_sent"]
    assert 0.15 < up < 0.25 and 0.15 < down < 0.25, c  # the impairment really acted
    log = read_truth_log(result["out"] / "truth.jsonl")
    modes = [e for e in log.events if e.get("mode")]
    start_mode = LOSSY_MODE.get(builtin, ("", "AUTO"))[1]
    assert modes[0]["mode"] == start_mode, modes[:3]  # the SITL booted in the mode asked for
    guided = next(e["t_s"] for e in modes if e["mode"] == "GUIDED")
    figures(
        f"lossy {builtin}",
        s,
        lost_up=f"{up:.3f}",
        lost_down=f"{down:.3f}",
        guided_at_s=guided,
        start_mode=start_mode,
    )


BLACKOUT_TEST = "test_blackout_before_head_on_cpa_is_survived"


@pytest.fixture(scope="module", autouse=True)
def blackout_flight(request, tmp_path_factory):
    """The blackout flight flies at 1x (see its test): 130 s of wall time with the machine
    nearly idle. So, when its test is selected, it starts with the module and flies beside the
    other fault flights; its test waits for it. Stopped by PID at the module's end."""
    if not any(item.name == BLACKOUT_TEST for item in request.session.items):
        yield None
        return
    base = tmp_path_factory.mktemp("blackout")
    # head-on: the nominal CPA is at t = 65 s; a 3 s blackout from 55 s
    faults = "  link:\n    blackouts: [{start_s: 55, duration_s: 3}]\n"
    path = scenario_with_faults(base, "head-on", faults)
    run = start_demo(path, base / "out", speedup=1.0)
    yield run, 180.0 + 3.0 * load_scenario(path).duration_s
    run.stop()


def test_adsb_dropout_during_the_conflict_coasts_the_track(tmp_path):
    # head-on: the intruder is within ADS-B range (1500 m) from t = 34 s, CPA at ~65 s
    faults = "  adsb_dropouts: [{icao: 0xA00001, start_s: 50, duration_s: 5}]\n"
    result = demo(scenario_with_faults(tmp_path, "head-on", faults), tmp_path / "out")
    s = assert_safe_and_complete(result)
    out = result["out"]
    assert fault_counters(out)["adsb_hidden"] >= 9  # 5 s at 2 Hz
    records = read_planner_log(out / "planner.jsonl")
    # the last report before the dropout is at ~49.5 s, the next at ~55 s: every replan in
    # between still plans around the intruder (the track coasts on its prediction)
    during = [r for r in records if "intruders" in r and 49.5 <= r["t_s"] <= 56.0]
    assert len(during) > 40 and all(r["intruders"] == 1 for r in during), [
        (r["t_s"], r["intruders"]) for r in during
    ]
    tracker = records[-1]["tracker"]  # one expiry: after the encounter, out of range
    figures(
        "adsb dropout 5 s head-on",
        s,
        replans_in_dropout=len(during),
        intruders_considered=sorted({r["intruders"] for r in during}),
        expired=tracker.get("expired", 0),
    )


def _last_reposition_ne(tlog: Path, origin) -> np.ndarray:
    last = None
    for _, msg in read_tlog(tlog):
        if msg.get_type() == "COMMAND_INT" and msg.command == REPO:
            last = msg
    assert last is not None
    n, e, _ = geodetic_to_ned(last.x * 1e-7, last.y * 1e-7, origin.alt_amsl_m, origin)
    return np.array([float(n), float(e)])


def test_killed_companion_leaves_it_loitering_and_the_restarted_one_completes(tmp_path):
    # demo: the head-on intruder of leg 1 meets the nominal path at t = 60 s; the companion is
    # killed at 50 s, mid-avoidance, and restarted 30 s later
    faults = "  companion_kill: {at_s: 50, restart_after_s: 30}\n"
    path = scenario_with_faults(tmp_path, "demo", faults)
    result = demo(path, tmp_path / "out")
    out = result["out"]
    s = result["summary"]
    assert s is not None, result["context"]
    kill = [e for e in s["faults"] if e["fault"] == "companion_kill"]
    assert [e["phase"] for e in kill] == ["start", "end"], s["faults"]
    t_kill, t_restart = kill[0]["t_s"], kill[1]["t_s"]
    log = read_truth_log(out / "truth.jsonl")
    origin = load_scenario(path).origin
    target = _last_reposition_ne(out / "fly.tlog", origin)
    t_last_setpoint = float(setpoint_vehicle_times(out / "fly.tlog")[-1])
    assert t_kill - 0.5 <= t_last_setpoint <= t_kill + 0.3
    alone = (log.t_s >= t_kill) & (log.t_s < t_restart)
    modes = {m for m, a in zip(log.modes, alone, strict=True) if a}
    assert modes == {"GUIDED"}  # the SITL stays in GUIDED: it loiters at the last setpoint
    own, vel = log.own_ned[:, :2], log.own_vel[:, :2]
    to_target = target - own
    dist = np.hypot(*to_target.T)
    turn = np.arctan2(to_target[:, 1], to_target[:, 0]) - np.arctan2(vel[:, 1], vel[:, 0])
    bearing_err = np.degrees(np.abs(np.angle(np.exp(1j * turn))))
    i3 = int(np.searchsorted(log.t_s, t_kill + 3.0))
    err3 = float(bearing_err[i3])
    assert err3 <= 20.0  # by kill + 3 s it is flying to the loiter point
    captured = np.flatnonzero(alone & (dist <= 60.0 + 25.0))
    assert captured.size, float(dist[alone].min())
    t_capture = float(log.t_s[captured[0]]) - t_kill
    circling = alone & (log.t_s >= log.t_s[captured[0]] + 3.0)
    radii = dist[circling]
    assert radii.size and radii.max() < 100.0 and radii.min() > 25.0  # circling the point
    assert s["nfz_incursions"] == 0, result["context"]
    # the restarted companion took over (setpoints again) and completed the mission
    sp2 = setpoint_vehicle_times(out / "restart" / "fly.tlog")
    assert sp2.size > 50, result["context"]
    # vehicle time from the restart to its first setpoint: the process start-up and the new
    # planner's offline paths are wall time, multiplied by the speedup here
    takeover_s = float(sp2.min() - t_restart)
    assert s["mission_complete"], result["context"]
    assert result["rc"] in (0, 1)  # 1 only when separation was lost while it was dead
    figures(
        "companion killed mid-avoidance, restarted after 30 s",
        s,
        last_setpoint_vs_kill_s=f"{t_last_setpoint - t_kill:+.2f}",
        bearing_err_at_3s_deg=f"{err3:.1f}",
        loiter_capture_s=f"{t_capture:.1f}",
        loiter_radius_m=f"{radii.mean():.0f}+-{radii.std():.0f}",
        takeover_after_restart_s=f"{takeover_s:.1f}",
        speedup=SPEEDUP,
    )


def test_autopilot_reboot_mid_flight_companion_resyncs_and_completes(tmp_path):
    # demo: t = 100 s is on leg 2 (after the head-on of leg 1)
    faults = "  autopilot_reboot: {at_s: 100}\n"
    result = demo(scenario_with_faults(tmp_path, "demo", faults), tmp_path / "out")
    s = assert_safe_and_complete(result)
    out = result["out"]
    log = read_truth_log(out / "truth.jsonl")
    reboot = next(e for e in s["faults"] if e["fault"] == "autopilot_reboot")
    t_reboot = reboot["t_s"]
    modes = [(e["t_s"], e["mode"]) for e in log.events if e["what"] == "mode_change"]
    after = [m for t, m in modes if t >= t_reboot - 0.1]  # the autopilot's 20 Hz clock
    assert after[:2] == ["AUTO", "GUIDED"], modes  # boot mode, then taken over again
    t_back = next(t for t, m in modes if t >= t_reboot and m == "GUIDED")
    fly_log = (out / "fly.log").read_text()
    assert "autopilot rebooted: home re-read" in fly_log, fly_log[-2000:]
    assert "autopilot rebooted: mission re-read, unchanged (3 waypoints)" in fly_log
    exit_line = read_planner_log(out / "planner.jsonl")[-1]
    counters = exit_line["counters"]
    assert counters["vehicle_time_reset"] == 1 and counters["resyncs"] == 1, counters
    assert "resync_failed" not in counters
    replans = [r for r in read_planner_log(out / "planner.jsonl") if "latency_ms" in r]
    # the first replan on the new clock: a new planner, its offline paths included
    pairs = zip(replans, replans[1:], strict=False)
    rebuilt = next(r for a, r in pairs if r["t_s"] < a["t_s"] - 10.0)
    figures(
        "autopilot reboot at 100 s",
        s,
        guided_again_after_s=f"{t_back - t_reboot:.1f}",
        first_replan_after_reboot_wall_ms=round(rebuilt["latency_ms"]),
        resyncs=counters["resyncs"],
    )


def test_gps_glitch_no_turn_beyond_the_limit_and_no_zone(tmp_path):
    # demo: at t = 20 s the aircraft is routing round the circle zone of leg 1 (600 N, r 120)
    faults = "  gps_glitch: {start_s: 20, duration_s: 2, north_m: 0, east_m: 200}\n"
    path = scenario_with_faults(tmp_path, "demo", faults)
    result = demo(path, tmp_path / "out")
    s = assert_safe_and_complete(result)
    kappa_max = 1.0 / load_scenario(path).aircraft.min_turn_radius_m
    ratio = s["max_flown_curvature_per_m"] / kappa_max
    assert s["max_flown_curvature_per_m"] <= kappa_max * 1.02, ratio
    glitch = [e for e in s["faults"] if e["fault"] == "gps_glitch"]
    assert [e["phase"] for e in glitch] == ["start", "end"]
    figures("gps glitch 200 m 2 s", s, kappa_over_kmax=f"{ratio:.3f}")


# last in the module: the other flights fly while it does (the blackout_flight fixture)
def test_blackout_before_head_on_cpa_is_survived(blackout_flight):
    # head-on: the nominal CPA is at t = 65 s; a 3 s blackout from 55 s. Flown at 1x: the
    # companion's link-health timers (heartbeat loss 3 s, stream re-request 2 s) are wall
    # time, as they must be for a real radio, so only 1x shows them acting on a 3 s outage.
    run, wall_limit = blackout_flight
    r = run.wait(wall_limit)
    result = {"rc": r.rc, "summary": r.summary, "out": r.out, "context": r.context}
    s = assert_safe_and_complete(result)
    out = result["out"]
    assert fault_counters(out)["blackout_dropped"] > 0
    # on the tlog's clock (wall): the outage is the longest gap between the vehicle's
    # GLOBAL_POSITION_INT; the companion must ask for its streams again (SET_MESSAGE_INTERVAL)
    # within it or within 1 s after it
    gpi, requests = [], []
    for stamp, msg in read_tlog(out / "fly.tlog"):
        if msg.get_type() == "GLOBAL_POSITION_INT" and msg.get_srcComponent() == 1:
            gpi.append((stamp, msg.time_boot_ms * 1e-3))
        elif msg.get_type() == "COMMAND_LONG" and msg.command == 511:
            requests.append(stamp)
    stamps = np.array([w for w, _ in gpi])
    k = int(np.argmax(np.diff(stamps)))
    gone, back = stamps[k], stamps[k + 1]
    assert 54.5 <= gpi[k][1] <= 55.1 and 57.9 <= gpi[k + 1][1] <= 58.5, (gpi[k], gpi[k + 1])
    rerequested = [w for w in requests if gone < w <= back + 1.0]
    assert rerequested, (gone, back, requests)
    exit_line = read_planner_log(out / "planner.jsonl")[-1]
    sp = setpoint_vehicle_times(out / "fly.tlog")
    after = sp[sp > 58.0]
    resume = float(after.min() - 58.0)
    assert resume < 1.0  # setpoints again within 1 s of the link's return
    gaps = np.diff(sp[(sp > 40.0) & (sp < 80.0)])
    figures(
        "blackout 3 s head-on",
        s,
        outage_wall_s=f"{back - gone:.2f}",
        set_message_interval_sent=len(rerequested),
        link_lost=exit_line["link"].get("link_lost", 0),
        reconnects=exit_line["link"].get("reconnects", 0),
        setpoints_resume_s=f"{resume:.2f}",
        max_setpoint_gap_s=f"{gaps.max():.2f}",
    )

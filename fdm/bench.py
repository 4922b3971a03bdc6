"""``swerve bench sitl``: how many sim seconds the SITL harness runs per wall second.

Workload: the built-in ``head-on`` scenario (one intruder, ADS-B at 2 Hz) flown in AUTO by the
full harness — JSBSim J3Cub at 120 Hz, the flight controllers at 60 Hz, mode logic and L1
navigation at 20 Hz, telemetry at the default rates packed and sent to a real loopback UDP
socket (an endpoint bound and never read, so the kernel drops what overflows), the traffic
emitter and the truth log at 10 Hz (written to the null device). Anchor, in the same run: bare
JSBSim (the same model, trimmed, ``FGFDMExec.run()`` at 120 Hz with no Python work per step).

Figures (each the best of ``repeats`` runs, since interference only ever slows a run down):

- ``realtime_factor``: full harness, sim seconds per wall second (target >= 100);
- ``bare_jsbsim_realtime_factor``: the anchor;
- ``aircraft_only_realtime_factor``: the JSBSim adapter stepping with fixed controls (state
  read-back, no control);
- ``no_io_realtime_factor``: harness without endpoints or truth log (control + mode logic);
- ``harness_overhead_us_per_step``: (1/realtime_factor - 1/bare) per 120 Hz step, in us;
- ``physics_frames_per_sim_second``: JSBSim frames the full harness integrated (JSBSim's own
  frame counter) per second of sim time it flew: the work behind the rate, 120 when lockstep
  holds (a count, so it does not vary with the machine's load).

``--quick`` flies 5 s once (plumbing check); the full run flies 60 s, best of 3.
"""

from __future__ import annotations

import os
import sys
import time

__all__ = ["run", "describe"]

SCENARIO = "head-on"


def _bare_jsbsim(scenario, seconds: float) -> float:
    import jsbsim

    jsbsim.FGJSBBase().debug_lvl = 0
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.load_model(scenario.aircraft.model)
    fdm.set_dt(1.0 / 120.0)
    fdm["ic/lat-geod-deg"] = scenario.origin.lat_deg
    fdm["ic/long-gc-deg"] = scenario.origin.lon_deg
    fdm["ic/h-sl-ft"] = (scenario.origin.alt_amsl_m + scenario.altitude_m) / 0.3048
    fdm["ic/terrain-elevation-ft"] = scenario.origin.alt_amsl_m / 0.3048
    fdm["ic/vt-fps"] = scenario.aircraft.airspeed_m_s / 0.3048
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm.do_trim(1)
    steps = int(seconds * 120)
    t0 = time.perf_counter()
    for _ in range(steps):
        fdm.run()
    return seconds / (time.perf_counter() - t0)


def _aircraft_only(scenario, seconds: float) -> float:
    from fdm.aircraft import JSBSimAircraft

    aircraft = JSBSimAircraft(
        scenario.aircraft.model,
        origin=scenario.origin,
        altitude_m=scenario.altitude_m,
        airspeed_m_s=scenario.aircraft.airspeed_m_s,
        heading_rad=0.0,
    )
    controls = aircraft.trim_controls
    steps = int(seconds * 120)
    t0 = time.perf_counter()
    for _ in range(steps):
        aircraft.step(controls)
    return seconds / (time.perf_counter() - t0)


def _harness(scenario, seconds: float, with_io: bool) -> tuple[float, float]:
    """(sim seconds per wall second, JSBSim frames per sim second) of one harness run."""
    from fdm.endpoint import EndpointSet
    from fdm.sim import Sitl
    from mission.truth import TruthLogWriter, header_from_scenario

    sink = endpoints = truth = None
    if with_io:
        sink = EndpointSet.open(["udpin:127.0.0.1:0"])  # bound, never read
        endpoints = EndpointSet.open([sink.urls[0].replace("udpin:", "udpout:")])
        truth = TruthLogWriter(os.devnull, header_from_scenario(scenario, 10.0))
    sitl = Sitl(scenario, endpoints=endpoints, truth=truth)
    try:
        frame0, sim0 = sitl.aircraft.property("simulation/frame"), sitl.state.t_s
        t0 = time.perf_counter()
        sitl.run(duration_s=seconds, speedup=0.0)
        wall = time.perf_counter() - t0
        frames = sitl.aircraft.property("simulation/frame") - frame0
        return seconds / wall, frames / (sitl.state.t_s - sim0)
    finally:
        sitl.close()
        if sink is not None:
            sink.close()


def run(quick: bool = False) -> dict:
    from mission.scenario import load_builtin

    scenario = load_builtin(SCENARIO)
    seconds, repeats = (5.0, 1) if quick else (60.0, 3)
    figures: dict[str, list[float]] = {"bare": [], "aircraft": [], "no_io": [], "full": []}
    frame_rates: list[float] = []
    for i in range(repeats):
        print(f"swerve bench sitl: round {i + 1}/{repeats}", file=sys.stderr)
        figures["bare"].append(_bare_jsbsim(scenario, seconds))
        figures["aircraft"].append(_aircraft_only(scenario, seconds))
        figures["no_io"].append(_harness(scenario, seconds, with_io=False)[0])
        rate, frames_per_sim_s = _harness(scenario, seconds, with_io=True)
        figures["full"].append(rate)
        frame_rates.append(frames_per_sim_s)
    best = {k: max(v) for k, v in figures.items()}
    overhead_us = (1.0 / best["full"] - 1.0 / best["bare"]) / 120.0 * 1e6
    return {
        "benchmark": "sitl",
        "scenario": SCENARIO,
        "sim_seconds_per_run": seconds,
        "repeats": repeats,
        "quick": quick,
        "realtime_factor": round(best["full"], 1),
        "bare_jsbsim_realtime_factor": round(best["bare"], 1),
        "aircraft_only_realtime_factor": round(best["aircraft"], 1),
        "no_io_realtime_factor": round(best["no_io"], 1),
        "harness_overhead_us_per_step": round(overhead_us, 1),
        "physics_frames_per_sim_second": round(min(frame_rates), 3),
        "target_realtime_factor": 100.0,
        "meets_target": best["full"] >= 100.0,
        "all_runs": {k: [round(x, 1) for x in v] for k, v in figures.items()},
    }


def describe(result: dict) -> str:
    rows = [
        ("full harness (JSBSim + emulator + telemetry + truth)", result["realtime_factor"]),
        ("harness without I/O (no endpoints, no truth log)", result["no_io_realtime_factor"]),
        ("JSBSim adapter only (fixed controls)", result["aircraft_only_realtime_factor"]),
        ("bare JSBSim (anchor)", result["bare_jsbsim_realtime_factor"]),
    ]
    lines = [
        f"swerve bench sitl: scenario {result['scenario']}, {result['sim_seconds_per_run']:g} s "
        f"of sim time per run, best of {result['repeats']}",
        f"{'workload':<56} {'sim s / wall s':>14}",
    ]
    lines += [f"{name:<56} {value:>14.1f}" for name, value in rows]
    verdict = "meets" if result["meets_target"] else "MISSES"
    lines.append(
        f"harness overhead {result['harness_overhead_us_per_step']:.1f} us per 120 Hz step; "
        f"{verdict} the target of {result['target_realtime_factor']:g}x"
    )
    return "\n".join(lines)

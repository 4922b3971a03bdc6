"""``swerve fly``: the companion process — link, traffic, online replanning, setpoint streaming.

Exit codes: 0 the mission was flown and handed back (or the process was asked to stop with
SIGINT/SIGTERM: logs are flushed and closed first); 1 the flight could not be flown (no
autopilot heartbeat within ``--heartbeat-timeout``, mission download failed, no planner, the
hand-back failed); 2 bad usage or input (unreadable mission/scenario file, a bad
``--signing-key`` file: the file and the reason are named).

Killing the process never leaves the aircraft flying an unbounded straight line with the default
setpoint scheme: ArduPlane flies on to the last reposition (at most ``--carrot-distance`` ahead,
along the last commanded course of the safe path) and loiters there; PX4 flies on along the
last setpoint's tangent for ``COM_OF_LOSS_T`` seconds, then its offboard-loss failsafe
(``COM_OBL_RC_ACT``: Hold, Return, ...) takes over (:mod:`companion.setpoints`).

``--autopilot auto`` (default) reads the autopilot from its HEARTBEAT; an autopilot that is
neither ArduPilot nor PX4 is an error (exit 2) unless ``--autopilot`` names one.
"""

from __future__ import annotations

import argparse

HELP = (
    "fly a mission as the companion computer: replan around traffic, stream GUIDED (ArduPlane) "
    "or OFFBOARD (PX4) setpoints"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    a = parser.add_argument
    a(
        "--connect",
        required=True,
        metavar="URL",
        help="autopilot link as pymavlink names it: udpin:HOST:PORT, udpout:HOST:PORT, "
        "tcp:HOST:PORT, or a serial device",
    )
    a(
        "--mission",
        default="vehicle",
        metavar="vehicle|FILE",
        help="download the mission from the vehicle (default), or a .plan/.waypoints/scenario file",
    )
    a(
        "--scenario",
        metavar="FILE|NAME",
        help="scenario file or built-in name: its origin becomes the local frame, its "
        "aircraft/sensing settings the planner's, its no-fly zones join the vehicle's fence",
    )
    a("--no-vo", action="store_true", help="switch off the Velocity-Obstacle constraint")
    a(
        "--preplan",
        action="store_true",
        help="with --scenario: plan the initial path from the scenario's start before "
        "connecting (no flight time passes while the offline paths are computed)",
    )
    a("--tlog", metavar="FILE", help="telemetry log (default LOG_DIR/fly.tlog)")
    a(
        "--autopilot",
        choices=("auto", "ardupilot", "px4"),
        default="auto",
        help="the autopilot's rules: ArduPlane (GUIDED) or PX4 (OFFBOARD); auto (default) "
        "from its HEARTBEAT",
    )
    a(
        "--setpoint",
        choices=("reposition", "course", "offboard"),
        default=None,
        help="ArduPlane: GUIDED repositions along the path (default; loiters if Swerve dies) "
        "or GUIDED_CHANGE_HEADING course commands; PX4: offboard position+velocity+"
        "acceleration targets (its only scheme)",
    )
    a(
        "--takeover",
        action="store_true",
        help="ask for GUIDED / OFFBOARD (DO_SET_MODE) instead of waiting (PX4: after 1 s of "
        "setpoint stream)",
    )
    a(
        "--on-complete",
        choices=("loiter", "rtl", "auto"),
        default="loiter",
        help="mode to hand back to after the last waypoint (default loiter)",
    )
    a(
        "--heartbeat-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="give up (exit 1) without an autopilot heartbeat within S seconds (default 30)",
    )
    a(
        "--log-dir",
        default="swerve-fly-logs",
        metavar="DIR",
        help="directory for fly.tlog and planner.jsonl (default swerve-fly-logs)",
    )
    a(
        "--sysid",
        type=int,
        default=1,
        help="system id used before the autopilot's heartbeat is heard (then the vehicle's)",
    )
    a("--airspeed", type=float, default=None, help="planning airspeed m/s (default 23)")
    a("--min-turn-radius", type=float, default=None, help="minimum turn radius m (default 100)")
    a("--safe-radius", type=float, default=None, help="R_safe m (default 50)")
    a("--view-range", type=float, default=None, help="R_view m (default 1500)")
    a("--vertical-band", type=float, default=None, help="traffic vertical band m (default 30)")
    a("--track-expiry", type=float, default=10.0, help="drop tracks silent for S s (default 10)")
    a("--own-icao", type=lambda s: int(s, 0), default=None, help="our own ICAO (ignored)")
    a("--replan-period", type=float, default=0.1, help="t_s, s of vehicle time (default 0.1)")
    a(
        "--setpoint-rate",
        type=float,
        default=None,
        help="setpoints per s of vehicle time (default 5 for ArduPlane, 10 for PX4)",
    )
    a(
        "--carrot-distance",
        type=float,
        default=400.0,
        help="reposition distance along the commanded bearing, m (default 400, raised to what "
        "keeps ArduPlane's L1 in pursuit rather than circling)",
    )
    a("--seed", type=int, default=0, help="planner seed (default 0)")
    a(
        "--offline-evals",
        type=int,
        default=None,
        help="evaluation budget of the offline initial paths (default: the planner's, 30000; "
        "they are computed while the aircraft flies on: ~5-15 s here for 3 legs through 4 "
        "zones, 1 s at 5000)",
    )
    a(
        "--signing-key",
        default=None,
        metavar="FILE",
        help="MAVLink 2 signing key file (64 hex digits or a passphrase, as MAVProxy's "
        "'signing setup'): sign everything sent, drop unsigned/badly signed input",
    )
    a(
        "--allow-unsigned",
        default=None,
        metavar="LIST",
        help="with --signing-key: message names/ids accepted unsigned, comma-separated "
        "(default RADIO_STATUS,RADIO; the list replaces it; 'none': nothing)",
    )
    a(
        "--lockstep",
        action="store_true",
        help="the SITL runs lockstep (swerve sitl --lockstep): acknowledge every vehicle time "
        "after sending its setpoints, wait for each replan at its vehicle time, no planner "
        "deadline (the evaluation budget bounds a replan): the same flight at any load",
    )
    a(
        "--planner-deadline",
        type=float,
        default=0.05,
        help="hard wall-clock stop per replan, s (default 0.05; 0 = none; off with --lockstep)",
    )


def run(args: argparse.Namespace) -> int:
    from companion.fly.app import fly

    return fly(args)

"""A model of ArduPlane's own ADS-B avoidance (AP_Avoidance + AP_Avoidance_Plane), for campaigns.

This is the peer a user would otherwise switch on (``AVD_ENABLE 1``): the ``ap-avoidance`` arm of
the kinematic loop (:func:`companion.sim.kinematic.run_scenario`) flies the mission as the
``unmitigated`` arm does and lets this model take the aircraft over, as ArduPlane would.
Written from a reading of ``libraries/AP_Avoidance/AP_Avoidance.{h,cpp}``,
``ArduPlane/avoidance_adsb.cpp`` and ``ArduPlane/commands.cpp`` / ``mode.cpp`` (ArduPilot master;
own code, the behaviour reproduced, not the text).

Inputs per :meth:`ApAvoidance.update` (called at 10 Hz, the rate of Plane's
``avoidance_adsb_update`` task): the time (s), the ownship NED position and velocity, and the
obstacles heard at that time (icao, NED position, NED velocity). Output: an
:class:`AvoidanceCommand` -- the flight mode (``"AUTO"`` or ``"AVOID_ADSB"``), the guided point
(north, east) and altitude demand while in AVOID_ADSB, the action taken and the threat level.
State: the obstacle list (last report and its time per icao), the latched threat level and the
time it last changed, the ADS-B failsafe flag and the guided point. Pure apart from that state.

Modelled, as in the source:

- parameters with the Plane defaults of ``AP_Avoidance.cpp``: ``AVD_F_TIME`` 30 s,
  ``AVD_F_DIST_XY`` 300 m, ``AVD_F_DIST_Z`` 100 m, ``AVD_W_TIME`` 30 s, ``AVD_W_DIST_XY``
  1000 m, ``AVD_W_DIST_Z`` 300 m, ``AVD_F_RCVRY`` 3 (resume if AUTO else loiter),
  ``AVD_F_ALT_MIN`` 0. ``AVD_F_ACTION`` defaults to 1 (REPORT: nothing is flown); the arm flies
  3 (MOVE_HORIZONTALLY), the action a user switches on for a fixed wing (enum of the parameter:
  0 none, 1 report, 2 climb or descend, 3 move horizontally, 4 move perpendicularly in 3-D,
  5 RTL, 6 hover); 2 is modelled too (:data:`ACTION_ASCEND_OR_DESCEND`).
- the threat test (``update_threat_level``): the horizontal closest approach of the two
  constant-velocity motions over ``[0, F_TIME + age]`` (distance from the relative position to
  the segment ``(v_obstacle - v_own) * horizon``) below F_DIST_XY -> HIGH, else over W_TIME below
  W_DIST_XY -> LOW; then the vertical test (``closest_approach_D``: the current vertical gap if
  the two are diverging vertically, else the gap after the horizon) above W_DIST_Z -> NONE, above
  F_DIST_Z -> LOW; an obstacle not heard for 5 s is no threat and leaves the list. The positions
  are used as last reported (not extrapolated), the horizon grows by the report's whole
  seconds of age, as the source does.
- the most serious threat: highest level, ties broken by the shorter time to closest approach
  (``(current distance - closest distance) / |relative velocity|``).
- the state machine (``handle_avoidance_local``): a higher level is taken at once, a lower one
  only 2 s (AP_AVOIDANCE_STATE_RECOVERY_TIME_MS) after the last change; leaving HIGH runs the
  recovery; while HIGH the action is re-run at every update the threat is still HIGH.
- MOVE_HORIZONTALLY (``handle_avoidance_horizontal``): on the first action the mode becomes
  AVOID_ADSB (guided: the guided point starts at the current location); at each update the
  guided point moves 10 km along the horizontal part of the unit vector from the obstacle's
  velocity line to us (``perpendicular``: our position relative to the obstacle with the
  component along its 3-D velocity removed; directly away from it if it is slower than 1 m/s);
  a zero vector (we are on its velocity line) moves nothing -- the guided point stays where it
  was, which at the first update is where we are, so the aircraft loiters there.
- ASCEND_OR_DESCEND (``handle_avoidance_vertical``): climb (altitude demand 10 m above us at
  every update) if we are above the obstacle, else descend if we are above the RTL altitude
  (``ALT_HOLD_RTL``, 100 m), else no action; the guided point stays where the mode was entered.
  As in the source, "above the RTL altitude" compares our altitude above mean sea level with
  the RTL altitude (which is relative to home): with home above 100 m AMSL it always descends
  (``home_amsl_m``; the kinematic loop gives the scenario origin's).
- recovery ``AVD_F_RCVRY``: 0 stay in AVOID_ADSB, 1 resume the previous mode, 2 RTL, 3 resume
  AUTO if that was the previous mode, else stay. Resuming AUTO restarts the current mission
  waypoint with cross-tracking off (``Mode::enter``: ``next_wp_crosstrack = false``), so the
  aircraft flies direct from where it is to that waypoint: the loop models exactly that.

Not modelled: ADS-B reception itself (the loop hands over every intruder in sensing range at
each update, exactly, as it does the planner), the ``AVD_OBS_MAX`` list limit (20), the
warn-level action (report only), GCS messages, mode changes by a pilot, RTL and hover as
actions (not fixed-wing avoidance), the TECS energy trade and the altitude response (the loop
climbs or sinks at a constant rate, ``TECS_CLMB_MAX`` / ``TECS_SINK_MAX`` 5 m/s), L1 itself (the
loop steers at the guided point with the same turn limit as every arm).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

__all__ = [
    "ApAvoidance",
    "AvoidanceCommand",
    "AvoidanceParams",
    "closest_approach_ne_m",
    "closest_approach_d_m",
    "perpendicular_unit_ne",
    "THREAT_NONE",
    "THREAT_LOW",
    "THREAT_HIGH",
    "ACTION_NONE",
    "ACTION_REPORT",
    "ACTION_ASCEND_OR_DESCEND",
    "ACTION_MOVE_HORIZONTALLY",
    "UPDATE_PERIOD_S",
]

THREAT_NONE, THREAT_LOW, THREAT_HIGH = 0, 1, 2  # MAV_COLLISION_THREAT_LEVEL
ACTION_NONE, ACTION_REPORT, ACTION_ASCEND_OR_DESCEND, ACTION_MOVE_HORIZONTALLY = 0, 1, 2, 3
RECOVERY_REMAIN, RECOVERY_RESUME_PREVIOUS, RECOVERY_RTL, RECOVERY_RESUME_IF_AUTO = 0, 1, 2, 3
UPDATE_PERIOD_S = 0.1  # Plane's avoidance_adsb_update task runs at 10 Hz
STATE_RECOVERY_TIME_S = 2.0  # AP_AVOIDANCE_STATE_RECOVERY_TIME_MS
MAX_OBSTACLE_AGE_S = 5.0  # MAX_OBSTACLE_AGE_MS
LOW_VELOCITY_THRESHOLD_M_S = 1.0  # fly directly away from a slower obstacle
GUIDED_PUSH_M = 10000.0  # the guided point moves this far per update
ALT_STEP_M = 10.0  # climb/descend: altitude demand this far above/below us per update
FLT_EPSILON = 1.1920929e-07


@dataclass(frozen=True)
class AvoidanceParams:
    """The AVD_* parameters (Plane defaults, see the module docstring) and the two vehicle
    parameters the actions read. ``fail_action`` is what the arm flies (3), not the
    parameter's default (1, report only)."""

    fail_action: int = ACTION_MOVE_HORIZONTALLY
    fail_recovery: int = RECOVERY_RESUME_IF_AUTO
    fail_time_s: int = 30
    fail_dist_xy_m: float = 300.0
    fail_dist_z_m: float = 100.0
    warn_time_s: int = 30
    warn_dist_xy_m: float = 1000.0
    warn_dist_z_m: float = 300.0
    fail_alt_min_m: float = 0.0
    rtl_altitude_m: float = 100.0  # ALT_HOLD_RTL (cm 10000)
    home_amsl_m: float = 0.0  # the altitudes given are above home; descend compares AMSL
    climb_rate_m_s: float = 5.0  # TECS_CLMB_MAX
    sink_rate_m_s: float = 5.0  # TECS_SINK_MAX


@dataclass(frozen=True)
class AvoidanceCommand:
    """What the model asks of the aircraft after an update.

    ``mode``: ``"AUTO"`` (fly the mission) or ``"AVOID_ADSB"`` (fly to ``guided_ne_m`` at
    ``guided_alt_m``); ``resumed``: this update recovered into AUTO (the loop then flies direct to
    the current waypoint); ``threat_level``: the latched level; ``action``: the action taken at
    this update (ACTION_NONE when none); ``threat_icao``: the most serious threat, if any."""

    mode: str
    guided_ne_m: tuple[float, float] | None
    guided_alt_m: float | None
    threat_level: int
    action: int
    resumed: bool
    threat_icao: int | None


def _closest_radial(w: np.ndarray, p: np.ndarray) -> float:
    """Distance from point ``p`` to the segment from the origin to ``w`` (2-D)."""
    l2 = float(w @ w)
    if l2 < FLT_EPSILON:
        return float(math.hypot(*(w - p)))
    t = float(p @ w) / l2
    c = np.zeros(2) if t <= 0.0 else (w if t >= 1.0 else w * t)
    return float(math.hypot(*(c - p)))


def closest_approach_ne_m(own_ne, own_vel_ne, obs_ne, obs_vel_ne, horizon_s: float) -> float:
    """Horizontal closest approach (m) of two constant-velocity motions over
    ``[0, horizon_s]``: the distance from our position relative to the obstacle to the segment
    ``(v_obstacle - v_own) * horizon`` (AP_Avoidance's ``closest_approach_NE``)."""
    dv = np.asarray(obs_vel_ne, float)[:2] - np.asarray(own_vel_ne, float)[:2]
    dp = np.asarray(own_ne, float)[:2] - np.asarray(obs_ne, float)[:2]
    return _closest_radial(dv * float(horizon_s), dp)


def closest_approach_d_m(own_alt_m, own_vd, obs_alt_m, obs_vd, horizon_s: float) -> float:
    """Vertical closest approach (m) as AP_Avoidance computes it (``closest_approach_D``):
    the current gap when the vertical motion does not close it, else the gap after the
    horizon (which may have crossed zero: its absolute value). Altitudes up, rates down."""
    dvd = float(obs_vd) - float(own_vd)
    dpd = float(obs_alt_m) - float(own_alt_m)  # obstacle altitude minus ours (the source's sign)
    if dpd >= 0 and dvd >= 0:
        return dpd
    if dpd <= 0 and dvd <= 0:
        return abs(dpd)
    return abs(dpd - dvd * float(horizon_s))


def perpendicular_unit_ne(own_ned, obs_ned, obs_vel_ned) -> np.ndarray | None:
    """The horizontal unit vector the guided point is pushed along (``get_vector_perpendicular``
    then ``handle_avoidance_horizontal``), or None when it is zero (no action).

    Our position relative to the obstacle in NEU with its component along the obstacle's NEU
    velocity removed (unchanged if the dot product is zero); directly away from the obstacle if
    it is slower than 1 m/s; then the vertical part dropped and the rest normalised."""
    own, obs, v = (np.asarray(a, float)[:3] for a in (own_ned, obs_ned, obs_vel_ned))
    dp = np.array([own[0] - obs[0], own[1] - obs[1], -(own[2] - obs[2])])  # NEU, obstacle -> us
    if float(np.linalg.norm(v)) < LOW_VELOCITY_THRESHOLD_M_S:
        if np.all(np.abs(dp) < FLT_EPSILON):
            return None
        vec = dp / np.linalg.norm(dp)
    else:
        v_neu = np.array([v[0], v[1], -v[2]])
        d = float(dp @ v_neu)
        vec = dp if abs(d) < FLT_EPSILON else dp - v_neu * d / float(v_neu @ v_neu)
        if np.all(np.abs(vec) < FLT_EPSILON):
            return None
        vec = vec / np.linalg.norm(vec)
    ne = vec[:2]
    if abs(ne[0]) < FLT_EPSILON and abs(ne[1]) < FLT_EPSILON:
        return None
    return ne / float(np.hypot(ne[0], ne[1]))


@dataclass
class _Obstacle:
    icao: int
    t_s: float
    ned: np.ndarray
    vel: np.ndarray
    level: int = THREAT_NONE
    time_to_ca_s: float = 0.0


class ApAvoidance:
    """AP_Avoidance for Plane, one aircraft (see the module docstring)."""

    def __init__(self, params: AvoidanceParams | None = None) -> None:
        self.p = params or AvoidanceParams()
        if self.p.fail_action not in (ACTION_NONE, ACTION_REPORT, 2, 3):
            raise ValueError(f"AVD_F_ACTION {self.p.fail_action} is not modelled (0-3 are)")
        if self.p.fail_recovery not in (0, 1, 3):
            raise ValueError(f"AVD_F_RCVRY {self.p.fail_recovery} is not modelled (0, 1, 3 are)")
        self._obstacles: dict[int, _Obstacle] = {}
        self._threat_level = THREAT_NONE
        self._last_change_s = -math.inf
        self._failsafe = False
        self.mode = "AUTO"
        self._prev_mode = "AUTO"
        self._guided_ne: np.ndarray | None = None
        self._guided_alt: float | None = None
        self.events: list[tuple[float, str]] = []  # (t_s, what) for diagnostics

    # --------------------------------------------------------------- threat assessment
    def _threat(self, ob: _Obstacle, now: float, own_ned, own_vel) -> None:
        p = self.p
        age = now - ob.t_s
        extra = float(int(age))  # the source adds the whole seconds of age to the horizon
        ob.level = THREAT_NONE
        ca = closest_approach_ne_m(own_ned, own_vel, ob.ned, ob.vel, p.fail_time_s + extra)
        if ca < p.fail_dist_xy_m:
            ob.level = THREAT_HIGH
        else:
            ca = closest_approach_ne_m(own_ned, own_vel, ob.ned, ob.vel, p.warn_time_s + extra)
            if ca < p.warn_dist_xy_m:
                ob.level = THREAT_LOW
        own_alt, obs_alt = -float(own_ned[2]), -float(ob.ned[2])
        if ob.level != THREAT_NONE:
            dz = closest_approach_d_m(
                own_alt, own_vel[2], obs_alt, ob.vel[2], p.warn_time_s + extra
            )
            if dz > p.warn_dist_z_m:
                ob.level = THREAT_NONE
            else:
                dz = closest_approach_d_m(
                    own_alt, own_vel[2], obs_alt, ob.vel[2], p.fail_time_s + extra
                )
                if dz > p.fail_dist_z_m:
                    ob.level = THREAT_LOW
        if age > MAX_OBSTACLE_AGE_S:
            ob.level = THREAT_NONE
        dist = float(math.hypot(own_ned[0] - ob.ned[0], own_ned[1] - ob.ned[1]))
        net = float(math.hypot(own_vel[0] - ob.vel[0], own_vel[1] - ob.vel[1]))
        to_ca = dist - ca
        ob.time_to_ca_s = to_ca / net if abs(to_ca) > FLT_EPSILON and net > FLT_EPSILON else 0.0

    def _most_serious(self, now: float, own_ned, own_vel) -> _Obstacle | None:
        best = None
        for icao in list(self._obstacles):
            ob = self._obstacles[icao]
            self._threat(ob, now, own_ned, own_vel)
            if now - ob.t_s > MAX_OBSTACLE_AGE_S:
                del self._obstacles[icao]
                continue
            if (
                best is None
                or ob.level > best.level
                or (ob.level == best.level and ob.time_to_ca_s < best.time_to_ca_s)
            ):
                best = ob
        return best

    # --------------------------------------------------------------- vehicle handlers
    def _enter_avoid(self, own_ned) -> None:
        self.mode = "AVOID_ADSB"
        self._guided_ne = np.array([own_ned[0], own_ned[1]], dtype=float)  # guided: here
        self._guided_alt = -float(own_ned[2])

    def _handle_avoidance(self, now: float, ob: _Obstacle, action: int, own_ned) -> int:
        change = False
        if not self._failsafe:
            self._failsafe = True
            change = True
            self._prev_mode = self.mode
        if change and self.mode != "AVOID_ADSB":
            self._enter_avoid(own_ned)
            self.events.append((now, f"avoid action {action}"))
        if self.mode != "AVOID_ADSB":
            return ACTION_NONE
        if action == ACTION_MOVE_HORIZONTALLY:
            u = perpendicular_unit_ne(own_ned, ob.ned, ob.vel)
            if u is None:
                return ACTION_NONE
            self._guided_ne = self._guided_ne + GUIDED_PUSH_M * u
            return action
        if action == ACTION_ASCEND_OR_DESCEND:
            own_alt = -float(own_ned[2])
            if own_alt > -float(ob.ned[2]):
                self._guided_alt = own_alt + ALT_STEP_M
                return action
            if self.p.home_amsl_m + own_alt > self.p.rtl_altitude_m:
                self._guided_alt = own_alt - ALT_STEP_M
                return action
            return ACTION_NONE
        return action

    def _handle_recovery(self, now: float) -> bool:
        """True when the aircraft goes back to AUTO."""
        if not self._failsafe:
            return False
        self._failsafe = False
        r = self.p.fail_recovery
        back = r == RECOVERY_RESUME_PREVIOUS or (
            r == RECOVERY_RESUME_IF_AUTO and self._prev_mode == "AUTO"
        )
        if back:
            self.mode = self._prev_mode
            self.events.append((now, "resume " + self.mode))
        return back and self.mode == "AUTO"

    # --------------------------------------------------------------- one update
    def update(
        self,
        now_s: float,
        own_ned: np.ndarray,
        own_vel_ned: np.ndarray,
        obstacles: Iterable[tuple[int, np.ndarray, np.ndarray]],
    ) -> AvoidanceCommand:
        """One 10 Hz update with the reports heard now (icao, NED position, NED velocity)."""
        now = float(now_s)
        own_ned = np.asarray(own_ned, float)
        own_vel = np.asarray(own_vel_ned, float)
        for icao, pos, vel in obstacles:
            self._obstacles[int(icao)] = _Obstacle(
                int(icao), now, np.asarray(pos, float)[:3].copy(), np.asarray(vel, float)[:3].copy()
            )
        threat = self._most_serious(now, own_ned, own_vel)
        new_level = THREAT_NONE if threat is None else threat.level
        action = ACTION_NONE
        if new_level == THREAT_HIGH:
            action = self.p.fail_action
            if (
                action != ACTION_NONE
                and self.p.fail_alt_min_m > 0
                and -own_ned[2] < self.p.fail_alt_min_m
            ):
                action = ACTION_REPORT
        resumed = False
        if new_level != self._threat_level:
            if now - self._last_change_s > STATE_RECOVERY_TIME_S or new_level > self._threat_level:
                if self._threat_level == THREAT_HIGH:
                    resumed = self._handle_recovery(now)
                self._last_change_s = now
                self._threat_level = new_level
        taken = ACTION_NONE
        if threat is not None and self._threat_level == THREAT_HIGH and action > ACTION_REPORT:
            taken = self._handle_avoidance(now, threat, action, own_ned)
        avoiding = self.mode == "AVOID_ADSB"
        return AvoidanceCommand(
            mode=self.mode,
            guided_ne_m=(
                (float(self._guided_ne[0]), float(self._guided_ne[1])) if avoiding else None
            ),
            guided_alt_m=self._guided_alt if avoiding else None,
            threat_level=self._threat_level,
            action=taken,
            resumed=resumed,
            threat_icao=None if threat is None else threat.icao,
        )

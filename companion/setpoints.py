"""Setpoint schemes: from the current path and the ownship to a GUIDED (ArduPlane) or OFFBOARD
(PX4) setpoint, at a steady rate.

Inputs: the current path as a :class:`companion.guidance.vector_field.PathTable` (NED
north/east, m), the ownship :class:`companion.decode.VehicleState`, the target altitude (m
above the origin), vehicle time ``now_s``. Outputs: a command value when one is due — a
:class:`companion.commands.Reposition` or :class:`companion.commands.CourseCommand`
(ArduPlane), a :class:`companion.commands.PositionTarget` (PX4), which the runner encodes
(:func:`companion.encode.command`) and sends — else None. Rate: ``rate_hz`` of vehicle time
(default 5 Hz for ArduPlane, 10 Hz for PX4's offboard). State: the next due time, the
closest-point hint on the current path, the last carrot / target, counters.

Schemes (``reposition`` and ``course`` for ArduPlane, ``offboard`` for PX4):

- ``reposition`` (default): a reposition (DO_REPOSITION) to a *carrot* ``carrot_distance_m``
  ahead of the aircraft on the bearing ψ_r + λ, where ψ_r is the vector field's course at the
  aircraft (converging onto the planned path and then along it) and λ a lead angle for the
  turn the field asks for. Why this shape, measured against the L1 controller ArduPlane flies
  guided points with:
  * ArduPlane pursues a guided point ("capture") only while it is far outside the loiter
    circle; a point a few hundred metres or less away is circled (kept on the right for a
    clockwise loiter) rather than pursued, which offsets the track by ~WP_LOITER_RAD. The
    carrot is therefore at least WP_LOITER_RAD + (K + Kv·v)/Kx + 50 m away (the distance at
    which the capture demand always wins; Kx, Kv, K from NAVL1_PERIOD/NAVL1_DAMPING).
  * In capture the lateral acceleration is K sin(ν), K = 4πζv/T, ν the bearing error to the
    carrot, so a turn at rate ψ̇ needs ν = asin(ψ̇ T / (4πζ)); without that lead the aircraft
    lags the path outward in every turn (and a streamline carrot pursued at a few seconds'
    lookahead cuts every corner by tens of metres: both were measured in the SITL). ψ̇ is the
    rate of the field's course along the aircraft's motion (the guidance feed-forward).
  * The bearing is kept within ν_max = asin(f v² κmax / K) of the current ground course (v the
    ground speed, as L1 uses), so the turn ArduPlane flies towards it never asks more than
    f·κmax of the ground track. f = ``turn_demand_fraction`` (default 0.9, the fraction the
    planner plans to) leaves the autopilot's roll loop room to lag and overshoot its bank
    demand: with f = 1 the J3Cub in the SITL overshot the bank a sharp corner needed by ~2°
    and flew 1.09·κmax.
  * The margin is not always enough: the autopilot's roll integrator holds the aileron a long
    turn needed, and after a reversal into the opposite turn that aileron banks the aircraft
    *beyond* its new demand until the integrator unwinds (ArduPlane's AP_RollController
    integrates the rate error the same way); the altitude loop's pull-up after the roll adds
    to it. Measured in the SITL (``crowded`` in lockstep, a left turn at 0.9·κmax reversed
    into a right one): bank demand ≤ 25.4° but 28.0° flown for a second, the integrator
    unwinding from the left turn's +0.16 aileron, and a ground-track curvature of 1.035·κmax.
    So the companion closes the loop on the turn it sees: the ground track's turn rate over
    the last command period (from the reported course) gives the flown lateral
    acceleration a = ω v; while it exceeds the allowance f v² κmax in the direction it turns,
    the allowance that way is cut by ``flown_turn_gain`` (G, default 2) times the excess
    (a persistent excess b is then flown as b / (1 + G) — a proportional limiter, stable with
    the roll loop's ~0.5 s lag and the 0.2 s command period), so the bearing error that way is
    bounded by asin(max(0, f v² κmax − G·excess) / K). G = 0 turns it off.
  If Swerve dies, ArduPlane flies on to the last carrot and **loiters there** at
  WP_LOITER_RAD: a bounded excursion (at most ``carrot_distance_m``, ~17 s at 23 m/s) along the
  last commanded course, which pointed along the last safe (feasible, checked) path — never
  an unbounded straight line.
- ``course``: a course command (GUIDED_CHANGE_HEADING, course over ground) with the field's
  course at the aircraft, and a lateral-acceleration limit v² κmax. A heading command has no
  timeout in ArduPlane: if Swerve dies the aircraft flies that course forever — hence not the
  default.
- ``offboard`` (PX4's; the default there): SET_POSITION_TARGET_GLOBAL_INT with position,
  velocity and acceleration, altitude above home (GLOBAL_RELATIVE_ALT_INT), yaw and yaw rate
  ignored, at ``rate_hz`` >= 10 Hz of vehicle time. What PX4's fixed-wing position controller
  does with it in OFFBOARD (fw_pos_control; the SITL's PX4 personality implements the same
  contract): with position and velocity valid it *follows a path* — the position is taken as
  the closest point on the path and the velocity's direction as the path tangent there, so
  the aircraft converges onto and tracks the straight line through the point along the
  velocity (its lateral guidance, NPFG, does the convergence; the companion need not lead);
  a valid acceleration's component normal to the velocity becomes the path's curvature
  (radius |v|² / |a⊥|, on the side a⊥ points to), which the controller flies as a roll
  feed-forward; a position alone is loitered about. So the companion sends, from its planned
  NURBS path (:meth:`PathTable.at_arc`: point, tangent, curvature):
  * position: the path point ``L`` of arc ahead of the point closest to the aircraft, with
    L = v · (T/2 + ``lookahead_latency_s`` + ``roll_response_s``), v the ground speed,
    T = 1/``rate_hz``. PX4 takes the point as the closest one, so with L = 0 the curvature
    feed-forward would start as the aircraft reaches the bend — but it acts through the roll
    loop, which needs about two roll time constants (FW_R_TC 0.4 s in PX4, 0.5 s in the
    SITL's loop: 86 % of a first-order step) to bank most of the way; meanwhile the aircraft
    drifts outside the bend and the path follower's correction adds to the feed-forward.
    ``roll_response_s`` (0.9 s) moves the whole setpoint — point, tangent, curvature — that
    far ahead so the bank has built when the bend arrives, and T/2 + latency (0.05 + 0.05 s)
    account for the setpoint being kept for a period and arriving a loop-and-link latency
    after it was made: L ≈ 23 m at 23 m/s and 10 Hz. The price is a cut inside each bend of
    about κL²/2 (2.6 m at 23 m and κ = 1/100 m). Measured in the SITL (``crowded``, lockstep):
    flown curvature 1.08 κmax with L = v·0.1 s, 1.04 with v·0.5 s, 0.97 with v·1.0 s, for a
    path planned to 0.9 κmax;
  * velocity: the unit tangent there × the ground speed (horizontal; vz 0, the altitude is
    held by the position's altitude);
  * acceleration: the centripetal κ v² along the normal towards the turn's centre (⟂ the
    tangent; 0 on straight pieces), with the same v, so PX4's radius |v|²/|a| is 1/|κ|.
  **If Swerve dies** PX4 stops receiving setpoints; after ``COM_OF_LOSS_T`` seconds (vehicle
  time; default :data:`mission.conventions.PX4_COM_OF_LOSS_T_DEFAULT_S`) its offboard-loss
  failsafe switches to the ``COM_OBL_RC_ACT`` action: 5 Hold (a loiter about where it is),
  3 Return (RTL), 4 Land, ...; the default 0 Position — like 1 Altitude and 2 Stabilized —
  needs manual control, and without RC PX4 takes ``NAV_RCL_ACT``'s action instead (default
  Return). Meanwhile it flies on along the last setpoint's tangent line with its curvature
  feed-forward: ``COM_OF_LOSS_T`` · v (≈ 23 m at the default 1 s) along the last safe path
  before the failsafe mode takes over. Never an unbounded straight line either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from companion.commands import CourseCommand, PositionTarget, Reposition
from companion.guidance.vector_field import (
    NEW_PATH_HINT,
    GuidanceParams,
    PathTable,
    vector_field,
)
from companion.state import VehicleState
from mission.frames import ned_to_geodetic

__all__ = [
    "AUTOPILOT_SCHEMES",
    "DEFAULT_RATE_HZ",
    "SCHEMES",
    "SetpointConfig",
    "SetpointStream",
    "field_course",
    "lead_angle_rad",
    "offboard_target",
]

SCHEMES = ("reposition", "course", "offboard")
#: The schemes each autopilot is commanded with (its first is the default).
AUTOPILOT_SCHEMES: dict[str, tuple[str, ...]] = {
    "ardupilot": ("reposition", "course"),
    "px4": ("offboard",),
}
#: Default rate (Hz of vehicle time) per scheme.
DEFAULT_RATE_HZ: dict[str, float] = {"reposition": 5.0, "course": 5.0, "offboard": 10.0}
#: PX4 leaves OFFBOARD when offboard setpoints come slower than 2 Hz.
PX4_MIN_RATE_HZ = 2.0
_TIME_TOL_S = 5e-4  # vehicle time has 1 ms resolution


@dataclass(frozen=True)
class SetpointConfig:
    """Scheme, rate (Hz of vehicle time), carrot distance (m) and the autopilot's L1 tuning
    (NAVL1_PERIOD s, NAVL1_DAMPING, WP_LOITER_RAD m; read from the vehicle when it answers)."""

    scheme: str = "reposition"
    rate_hz: float = 5.0
    carrot_distance_m: float = 400.0
    l1_period_s: float = 17.0
    l1_damping: float = 0.75
    loiter_radius_m: float = 60.0
    feedforward_dt_s: float = 0.5
    turn_demand_fraction: float = 0.9
    lookahead_latency_s: float = 0.05
    roll_response_s: float = 0.9
    flown_turn_gain: float = 2.0

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {self.scheme!r}")
        if self.scheme == "offboard" and not self.rate_hz > PX4_MIN_RATE_HZ:
            raise ValueError(
                f"the offboard setpoint rate must be > {PX4_MIN_RATE_HZ:g} Hz (PX4 leaves "
                f"OFFBOARD below it), got {self.rate_hz}"
            )
        for name in ("lookahead_latency_s", "roll_response_s", "flown_turn_gain"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"SetpointConfig.{name} must be >= 0, got {value}")

        for name in (
            "rate_hz",
            "carrot_distance_m",
            "l1_period_s",
            "l1_damping",
            "loiter_radius_m",
            "feedforward_dt_s",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"SetpointConfig.{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 < self.turn_demand_fraction <= 1.0:
            raise ValueError(
                "SetpointConfig.turn_demand_fraction must be in (0, 1], got "
                f"{self.turn_demand_fraction}"
            )

    def offboard_lookahead_s(self) -> float:
        """The offboard setpoint's look-ahead in time (s): L = v times this (module
        docstring)."""
        return 0.5 / self.rate_hz + self.lookahead_latency_s + self.roll_response_s

    def min_carrot_distance_m(self, speed_m_s: float) -> float:
        """Distance beyond which ArduPlane's L1 loiter stays in capture (module docstring)."""
        omega = 2.0 * math.pi / self.l1_period_s
        kx = omega * omega
        kv = 2.0 * self.l1_damping * omega
        k = _l1_gain(speed_m_s, self.l1_period_s, self.l1_damping)
        return self.loiter_radius_m + (k + kv * speed_m_s) / kx + 50.0

    def turn_allowance_m_s2(self, speed_m_s: float, kappa_max_per_m: float) -> float:
        """The lateral acceleration the setpoints ask for at most: f v² κmax (f the
        turn-demand fraction of the aircraft's turn limit κmax)."""
        return self.turn_demand_fraction * speed_m_s**2 * kappa_max_per_m

    def bearing_error_for_rad(self, speed_m_s: float, accel_m_s2: float) -> float:
        """The bearing error at which L1 capture demands ``accel_m_s2`` (>= 0)."""
        k = _l1_gain(speed_m_s, self.l1_period_s, self.l1_damping)
        return math.asin(min(1.0, max(0.0, accel_m_s2) / k))

    def max_bearing_error_rad(self, speed_m_s: float, kappa_max_per_m: float) -> float:
        """The bearing error at which L1 capture demands f v² κmax."""
        return self.bearing_error_for_rad(
            speed_m_s, self.turn_allowance_m_s2(speed_m_s, kappa_max_per_m)
        )


def _l1_gain(speed_m_s: float, period_s: float, damping: float) -> float:
    return 4.0 * math.pi * damping * speed_m_s / period_s


def lead_angle_rad(turn_rate_rad_s: float, l1_period_s: float, l1_damping: float) -> float:
    """Bearing lead ν = asin(ψ̇ T / (4πζ)) (clipped to ±70°) for a steady L1-capture turn."""
    x = turn_rate_rad_s * l1_period_s / (4.0 * math.pi * l1_damping)
    return math.asin(max(-0.94, min(0.94, x)))


def field_course(
    table: PathTable,
    position_ne_m,
    course_rad: float,
    params: GuidanceParams,
    dt_s: float,
    hint: int | None = None,
) -> tuple[float, float, int]:
    """(ψ_r, ψ̇_r, closest segment index for the next call's ``hint``): the field's course at
    the aircraft and its rate along the aircraft's motion (finite difference over ``dt_s`` at
    the airspeed along ``course_rad``). Without a hint the closest point is the global one."""
    p = np.asarray(position_ne_m, dtype=float)[:2]
    phi, _, _, index = vector_field(table, p, params, hint)
    psi = math.atan2(phi[1], phi[0])
    step = params.airspeed_m_s * dt_s
    ahead = p + step * np.array([math.cos(course_rad), math.sin(course_rad)])
    phi2, _, _, _ = vector_field(table, ahead, params, index)
    dpsi = (math.atan2(phi2[1], phi2[0]) - psi + math.pi) % (2.0 * math.pi) - math.pi
    return psi, dpsi / dt_s, index


def offboard_target(
    table: PathTable,
    position_ne_m,
    speed_m_s: float,
    lookahead_m: float,
    hint: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The ``offboard`` scheme's geometry (module docstring): (point (2,), velocity (2,),
    acceleration (2,), closest segment index for the next call's ``hint``), NED north/east,
    for an aircraft at ``position_ne_m`` flying at ``speed_m_s``: the path point ``lookahead_m``
    of arc beyond the closest one, the tangent there × the speed, the centripetal κ v²
    towards the centre of the turn."""
    index, _, _, _, arc = table.closest(np.asarray(position_ne_m, dtype=float)[:2], hint)
    point, tangent, kappa = table.at_arc(arc + lookahead_m)
    velocity = speed_m_s * tangent
    right_normal = np.array([-tangent[1], tangent[0]])  # NED: 90 deg clockwise of the tangent
    accel = kappa * speed_m_s**2 * right_normal  # kappa > 0 turns right: centre to the right
    return point, velocity, accel, index


class SetpointStream:
    """Emits the configured scheme's command at ``rate_hz`` of vehicle time."""

    def __init__(self, config: SetpointConfig, guidance: GuidanceParams) -> None:
        self.config = config
        self.guidance = guidance
        self.period_s = 1.0 / config.rate_hz
        self.next_due_s = -math.inf
        self.last_sent_s: float | None = None
        self.last_carrot_ne: np.ndarray | None = None
        self.last_bearing_rad: float | None = None
        self.last_course_rad: float | None = None
        self.last_target: PositionTarget | None = None
        self._hint: tuple[PathTable, int] | None = None
        self._last_track: tuple[float, float] | None = None  # (time, course) of the last command
        self.flown_lateral_accel_m_s2: float | None = None  # ω v over the last period
        self.sent = 0

    def _hint_on(self, table: PathTable) -> int:
        """Where the closest-point search on ``table`` starts: the last command's segment on
        the same table, else (a new path) its start (``NEW_PATH_HINT``: the aircraft is taken
        on along the path from where it starts, not to its globally closest point)."""
        return self._hint[1] if self._hint is not None and self._hint[0] is table else NEW_PATH_HINT

    def due(self, now_s: float) -> bool:
        return now_s >= self.next_due_s - _TIME_TOL_S

    def reset(self) -> None:
        """Forget the schedule (after a pause or a vehicle-time reset): next tick sends."""
        self.next_due_s = -math.inf
        self._last_track = None

    def make(
        self,
        table: PathTable,
        state: VehicleState,
        altitude_m: float,
        home_alt_amsl_m: float | None,
        now_s: float,
    ) -> Reposition | CourseCommand | PositionTarget | None:
        """The command to send now (and advance the schedule), or None if not due."""
        if not self.due(now_s):
            return None
        # steady schedule on vehicle time; resynchronise after a gap instead of bursting
        base = self.next_due_s if math.isfinite(self.next_due_s) else now_s
        self.next_due_s = base + self.period_s
        if self.next_due_s <= now_s:
            self.next_due_s = now_s + self.period_s
        pos = np.array([state.north_m, state.east_m])
        cfg = self.config
        if cfg.scheme == "offboard":
            command = self._offboard(table, state, pos, altitude_m, home_alt_amsl_m, now_s)
            self.last_sent_s = now_s
            self.sent += 1
            return command
        course_now = state.course_rad if state.groundspeed_m_s > 3.0 else state.yaw_rad
        if not math.isfinite(course_now):
            course_now = 0.0
        psi, psi_dot, index = field_course(
            table, pos, course_now, self.guidance, cfg.feedforward_dt_s, self._hint_on(table)
        )
        self._hint = (table, index)
        if cfg.scheme == "course":
            accel = self.guidance.airspeed_m_s**2 * self.guidance.kappa_max_per_m
            command = CourseCommand(psi, accel)
            self.last_course_rad = psi
        else:
            # L1's gain and the ground-track curvature both go with the ground speed
            speed = state.groundspeed_m_s
            if not (math.isfinite(speed) and speed > 3.0):
                speed = self.guidance.airspeed_m_s
            bearing = psi + lead_angle_rad(psi_dot, cfg.l1_period_s, cfg.l1_damping)
            # bound the bearing error so L1's demand K sin(nu) stays within f v^2 kappa_max,
            # less the excess of the turn flown now (module docstring)
            nu_left, nu_right = self._bearing_bounds(now_s, course_now, speed)
            error = (bearing - course_now + math.pi) % (2.0 * math.pi) - math.pi
            bearing = course_now + max(-nu_left, min(nu_right, error))
            dist = max(cfg.carrot_distance_m, cfg.min_carrot_distance_m(speed))
            carrot = pos + dist * np.array([math.cos(bearing), math.sin(bearing)])
            self.last_course_rad = psi
            self.last_bearing_rad = bearing
            lat, lon, _ = ned_to_geodetic(carrot[0], carrot[1], -altitude_m, state.origin)
            # altitude as the autopilot holds it, vertically (no earth curvature): above home
            # when home is known, else AMSL
            alt_amsl = state.origin.alt_amsl_m + altitude_m
            if home_alt_amsl_m is None:
                command = Reposition(float(lat), float(lon), alt_amsl, above_home=False)
            else:
                command = Reposition(float(lat), float(lon), alt_amsl - home_alt_amsl_m)
            self.last_carrot_ne = carrot
        self.last_sent_s = now_s
        self.sent += 1
        return command

    def _bearing_bounds(self, now_s: float, course_rad: float, speed_m_s: float):
        """(left, right) bounds of the bearing error (rad, >= 0): L1's demand within the
        allowance f v² κmax, less ``flown_turn_gain`` times the excess of the turn flown
        since the last command in that turn's direction (module docstring)."""
        cfg = self.config
        allowance = cfg.turn_allowance_m_s2(speed_m_s, self.guidance.kappa_max_per_m)
        nu_max = cfg.bearing_error_for_rad(speed_m_s, allowance)
        self._measure_turn(now_s, course_rad, speed_m_s)
        flown = self.flown_lateral_accel_m_s2
        if flown is None or cfg.flown_turn_gain <= 0.0 or abs(flown) <= allowance:
            return nu_max, nu_max
        cut = allowance - cfg.flown_turn_gain * (abs(flown) - allowance)
        nu_cut = min(nu_max, cfg.bearing_error_for_rad(speed_m_s, cut))
        return (nu_max, nu_cut) if flown > 0.0 else (nu_cut, nu_max)

    def _measure_turn(self, now_s: float, course_rad: float, speed_m_s: float) -> None:
        """Set ``flown_lateral_accel_m_s2``: the ground track's lateral acceleration ω v
        (m/s², + turning right) since the last command, None without one in the last two
        periods; remember this one."""
        last, self._last_track = self._last_track, (now_s, course_rad)
        self.flown_lateral_accel_m_s2 = None
        if last is None:
            return
        dt = now_s - last[0]
        if 0.0 < dt <= 2.0 * self.period_s + _TIME_TOL_S:
            turn = (course_rad - last[1] + math.pi) % (2.0 * math.pi) - math.pi
            self.flown_lateral_accel_m_s2 = turn / dt * speed_m_s

    def _offboard(
        self,
        table: PathTable,
        state: VehicleState,
        pos: np.ndarray,
        altitude_m: float,
        home_alt_amsl_m: float | None,
        now_s: float,
    ) -> PositionTarget:
        speed = state.groundspeed_m_s
        if not (math.isfinite(speed) and speed > 3.0):
            speed = self.guidance.airspeed_m_s
        lookahead = speed * self.config.offboard_lookahead_s()
        point, vel, acc, index = offboard_target(table, pos, speed, lookahead, self._hint_on(table))
        self._hint = (table, index)
        lat, lon, _ = ned_to_geodetic(point[0], point[1], -altitude_m, state.origin)
        # above home, vertically (no earth curvature); home unknown: the origin is home
        home = state.origin.alt_amsl_m if home_alt_amsl_m is None else home_alt_amsl_m
        alt_rel = state.origin.alt_amsl_m + altitude_m - home
        target = PositionTarget(
            float(lat),
            float(lon),
            float(alt_rel),
            float(vel[0]),
            float(vel[1]),
            0.0,
            float(acc[0]),
            float(acc[1]),
            0.0,
            int(round(now_s * 1000.0)),
        )
        self.last_target = target
        self.last_carrot_ne = point
        self.last_course_rad = math.atan2(vel[1], vel[0])
        return target

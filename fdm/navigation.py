"""Lateral navigation (L1 guidance, after Park, Deyst & How 2004, as ArduPlane flies it).

Inputs (each call): an :class:`~fdm.aircraft.AircraftState` (position NED about the origin and
the ground velocity, so wind is accounted for) and the geometry (a track A -> B, a loiter
circle, or a course over ground). Output: a bank-angle demand, radians (+ right), clipped to
``NavParams.bank_limit_rad``; the lateral acceleration a becomes bank = atan(a / g).
Rate: any rate (the emulator calls it with the control loop, >= 10 Hz); the only time-based
state, the cross-track integrator, uses the difference of ``state.t_s`` between calls.
State: the cross-track integrator, the last turn decision (indecision guard) and diagnostics
(``l1_distance_m``, ``crosstrack_error_m``, ``nav_bearing_rad``, ``target_bearing_rad``,
``bearing_error_rad``, ``on_loiter_circle``) for NAV_CONTROLLER_OUTPUT-style telemetry.

Laws (gains from ``l1_period_s`` T and ``l1_damping`` z, as in ArduPilot's AP_L1_Control):

- waypoint: L1 distance = z.T.V/pi (V ground speed), K = 4.z^2, a = K.V^2/L1.sin(Nu) with
  Nu = Nu1 + Nu2 (Nu1 = asin(cross-track / L1) limited to a 45 deg capture angle plus a small
  cross-track integrator, Nu2 = velocity angle to the track), |Nu| <= 90 deg. Far behind A
  (more than L1 away and outside a +-135 deg arc) the aircraft flies to A first; 3 s past B
  it flies back to B.
- loiter: outside the circle an L1 capture towards the centre; on the circle a PD law on the
  radial error (omega = 2.pi/T, Kx = omega^2, Kv = 2.z.omega) plus the centripetal term
  V_t^2 / r, switching where the two demands cross, as ArduPlane does. Captures from inside
  by the circle law.
- course: Nu = wrap(course - course over ground), limited to +-90 deg,
  a = 2.sin(Nu).V.omega_a with omega_a = sqrt(2).pi/T (ArduPlane's heading-hold law, but on
  the ground track, as GUIDED_CHANGE_HEADING with param1 = 0 asks).

Defaults: T = 20 s (the emulator's NAVL1_PERIOD default; ArduPilot's default is 17 s, 20 is
gentler for the slow J3Cub), z = 0.75, bank limit 45 deg (ROLL_LIMIT_DEG), WP_RADIUS 90 m
(ArduPlane's default), loiter radius 120 m (ArduPlane's WP_LOITER_RAD default is 60 m, tighter
than the J3Cub at 23 m/s can hold in wind within the bank limit).

:data:`NavDemand` is what the mode logic (:mod:`fdm.autopilot`) asks for at each navigation
step, one of a few frozen types: :class:`Leg` (track A -> B), :class:`Path` (the line through
a point along a direction, with a curvature feed-forward: PX4's fixed-wing offboard
position + velocity (+ acceleration) setpoint, :mod:`fdm.px4`), :class:`Loiter` (a circle),
:class:`Course` (a course over ground), :class:`Bank` (a bank held, no guidance) and
:class:`Manual` (sticks centred); each carries the altitude (above the origin, up, m) and
airspeed the flight controllers hold. :meth:`Navigator.fly` turns one into a bank demand.

:func:`waypoint_reached` is ArduPlane's switching rule as a pure function: within the
acceptance radius of B, or past B's finish line (the line through B perpendicular to A -> B).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from fdm.aircraft import AircraftState

__all__ = [
    "Path",
    "Bank",
    "Course",
    "Leg",
    "Loiter",
    "Manual",
    "NavDemand",
    "NavParams",
    "Navigator",
    "acceptance_radius_m",
    "waypoint_reached",
]

G = 9.80665
_SQRT2_PI = math.sqrt(2.0) * math.pi


@dataclass(frozen=True)
class NavParams:
    """Navigation parameters (SI, radians)."""

    bank_limit_rad: float = math.radians(35.0)
    l1_period_s: float = 20.0
    l1_damping: float = 0.75
    xtrack_i_gain: float = 0.02
    wp_radius_m: float = 90.0
    loiter_radius_m: float = 120.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise ValueError(f"NavParams.{f.name} must be a finite number, got {value!r}")
        if not 0.0 < self.bank_limit_rad < math.radians(80.0):
            raise ValueError(
                f"NavParams.bank_limit_rad must be in (0, 80 deg), got {self.bank_limit_rad}"
            )
        if not 1.0 <= self.l1_period_s <= 60.0:
            raise ValueError(f"NavParams.l1_period_s must be in [1, 60], got {self.l1_period_s}")
        if not 0.6 <= self.l1_damping <= 1.0:
            raise ValueError(f"NavParams.l1_damping must be in [0.6, 1], got {self.l1_damping}")
        if not 0.0 <= self.xtrack_i_gain <= 0.1:
            raise ValueError(
                f"NavParams.xtrack_i_gain must be in [0, 0.1], got {self.xtrack_i_gain}"
            )
        if self.wp_radius_m <= 0.0 or self.loiter_radius_m <= 0.0:
            raise ValueError(
                "NavParams.wp_radius_m and loiter_radius_m must be > 0, got "
                f"{self.wp_radius_m}, {self.loiter_radius_m}"
            )


@dataclass(frozen=True)
class Leg:
    """Fly the track ``prev_ne`` -> ``next_ne`` (north_m, east_m)."""

    altitude_m: float
    airspeed_m_s: float
    prev_ne: tuple[float, float]
    next_ne: tuple[float, float]


@dataclass(frozen=True)
class Path:
    """Track the straight line through ``point_ne`` along the unit direction ``direction_ne``
    (north, east) — a path's tangent — adding the lateral acceleration ``curvature_1_m`` x V^2
    (V ground speed; curvature + turning right, 1/m) as a feed-forward, as a path follower
    does when the path bends."""

    altitude_m: float
    airspeed_m_s: float
    point_ne: tuple[float, float]
    direction_ne: tuple[float, float]
    curvature_1_m: float = 0.0


@dataclass(frozen=True)
class Loiter:
    """Circle ``center_ne`` at ``radius_m``, clockwise or not."""

    altitude_m: float
    airspeed_m_s: float
    center_ne: tuple[float, float]
    radius_m: float
    clockwise: bool


@dataclass(frozen=True)
class Course:
    """Hold a course over ground (radians from north), banking at most ``max_roll_rad``."""

    altitude_m: float
    airspeed_m_s: float
    course_rad: float
    max_roll_rad: float = math.inf


@dataclass(frozen=True)
class Bank:
    """Hold the bank ``roll_rad`` (+ right): no lateral guidance."""

    altitude_m: float
    airspeed_m_s: float
    roll_rad: float


@dataclass(frozen=True)
class Manual:
    """Sticks centred (surfaces neutral, trim throttle); the targets are for telemetry only."""

    altitude_m: float
    airspeed_m_s: float


NavDemand = Leg | Path | Loiter | Course | Bank | Manual
_PATH_HALF_LENGTH_M = 1.0e5  # a Path is flown as a leg this far either side of its point


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def waypoint_reached(
    position_ne: tuple[float, float],
    prev_ne: tuple[float, float],
    next_ne: tuple[float, float],
    acceptance_radius_m: float,
) -> bool:
    """ArduPlane's rule: within ``acceptance_radius_m`` of ``next_ne`` or past its finish line.

    The finish line goes through ``next_ne`` perpendicular to prev -> next; with a degenerate
    leg (prev == next) only the radius counts. Positions (north_m, east_m).
    """
    dn, de = position_ne[0] - next_ne[0], position_ne[1] - next_ne[1]
    if dn * dn + de * de <= acceptance_radius_m * acceptance_radius_m:
        return True
    ln, le = next_ne[0] - prev_ne[0], next_ne[1] - prev_ne[1]
    if ln * ln + le * le < 1e-12:
        return False
    return dn * ln + de * le > 0.0


def acceptance_radius_m(wp_radius_m: float, l1_distance_m: float, turn_angle_rad: float) -> float:
    """ArduPlane's turn distance: min(WP_RADIUS, L1), scaled down linearly for turns < 90 deg.

    ``turn_angle_rad`` is the change of track at the waypoint (0 = straight on), so a straight
    leg is only passed at its finish line and a sharp turn starts early.
    """
    distance = min(wp_radius_m, l1_distance_m) if l1_distance_m > 0.0 else wp_radius_m
    angle = abs(turn_angle_rad)
    if angle >= 0.5 * math.pi:
        return distance
    return distance * angle / (0.5 * math.pi)


class Navigator:
    """L1 lateral guidance; each method returns a bank demand (radians, + right)."""

    def __init__(self, params: NavParams | None = None) -> None:
        self.params = params if params is not None else NavParams()
        self._xtrack_i = 0.0
        self._last_t: float | None = None
        self._last_nu = 0.0
        self.lateral_accel_m_s2 = 0.0
        self.l1_distance_m = 0.0
        self.crosstrack_error_m = 0.0
        self.nav_bearing_rad = 0.0
        self.target_bearing_rad = 0.0
        self.bearing_error_rad = 0.0
        self.on_loiter_circle = False

    # -- helpers -----------------------------------------------------------------------------
    def _bank(self, lat_accel: float) -> float:
        self.lateral_accel_m_s2 = lat_accel
        limit = self.params.bank_limit_rad
        return _clip(math.atan(lat_accel / G), -limit, limit)

    def _dt(self, state: AircraftState) -> float:
        last, self._last_t = self._last_t, state.t_s
        if last is None:
            return 0.0
        dt = state.t_s - last
        if dt > 1.0 or dt < 0.0:  # not called for a while (or time went back): restart
            self._xtrack_i = 0.0
            return 0.0
        return min(dt, 0.1)

    def _ground_velocity(self, state: AircraftState) -> tuple[float, float, float]:
        vn, ve = state.vn_m_s, state.ve_m_s
        speed = math.hypot(vn, ve)
        forwards = abs(_wrap(math.atan2(ve, vn) - state.yaw_rad)) < 0.5 * math.pi
        if speed < 0.1 or not forwards:  # use the heading when (nearly) not moving forwards
            speed = 0.1
            vn, ve = speed * math.cos(state.yaw_rad), speed * math.sin(state.yaw_rad)
        return vn, ve, speed

    def _prevent_indecision(self, nu: float, state: AircraftState) -> float:
        """Keep the previous turn direction when pointing away from the target and Nu flips."""
        limit = 0.9 * math.pi
        if (
            abs(nu) > limit
            and abs(self._last_nu) > limit
            and abs(_wrap(self.target_bearing_rad - state.yaw_rad)) > math.radians(120.0)
            and nu * self._last_nu < 0.0
        ):
            nu = self._last_nu
        self._last_nu = nu
        return nu

    # -- laws --------------------------------------------------------------------------------
    def fly(self, state: AircraftState, demand: NavDemand) -> float:
        """The bank demand (radians, + right) for ``demand`` (0 for :class:`Manual`)."""
        match demand:
            case Leg():
                return self.waypoint(state, demand.prev_ne, demand.next_ne)
            case Path():
                return self.path(state, demand.point_ne, demand.direction_ne, demand.curvature_1_m)
            case Loiter():
                return self.loiter(state, demand.center_ne, demand.radius_m, demand.clockwise)
            case Course():
                limit = demand.max_roll_rad if math.isfinite(demand.max_roll_rad) else None
                return self.course(state, demand.course_rad, limit)
            case Bank():
                return demand.roll_rad
        return 0.0

    def waypoint(
        self,
        state: AircraftState,
        prev_ne: tuple[float, float],
        next_ne: tuple[float, float],
    ) -> float:
        """Track the line prev -> next (NED north/east, m); bank demand in radians."""
        p = self.params
        dt = self._dt(state)
        k_l1 = 4.0 * p.l1_damping * p.l1_damping
        vn, ve, speed = self._ground_velocity(state)
        l1 = max(p.l1_damping * p.l1_period_s * speed / math.pi, 1.0)
        self.l1_distance_m = l1
        pn, pe = state.north_m, state.east_m
        self.target_bearing_rad = math.atan2(next_ne[1] - pe, next_ne[0] - pn)

        abn, abe = next_ne[0] - prev_ne[0], next_ne[1] - prev_ne[1]
        ab_len = math.hypot(abn, abe)
        if ab_len < 1e-6:
            abn, abe = next_ne[0] - pn, next_ne[1] - pe
            if math.hypot(abn, abe) < 1e-6:
                abn, abe = math.cos(state.yaw_rad), math.sin(state.yaw_rad)
        norm = math.hypot(abn, abe)
        abn, abe = abn / norm, abe / norm

        an, ae = pn - prev_ne[0], pe - prev_ne[1]  # aircraft relative to A
        self.crosstrack_error_m = an * abe - ae * abn  # + left of track
        dist_a = math.hypot(an, ae)
        along = an * abn + ae * abe
        if dist_a > l1 and along / max(dist_a, 1.0) < -0.7071:
            un, ue = -an / dist_a, -ae / dist_a  # fly to A
            nu = math.atan2(vn * ue - ve * un, vn * un + ve * ue)
            self.nav_bearing_rad = math.atan2(ue, un)
        elif along > ab_len + 3.0 * speed:
            bn, be = pn - next_ne[0], pe - next_ne[1]  # fly back to B
            dist_b = max(math.hypot(bn, be), 1e-6)
            un, ue = -bn / dist_b, -be / dist_b
            nu = math.atan2(vn * ue - ve * un, vn * un + ve * ue)
            self.nav_bearing_rad = math.atan2(ue, un)
        else:
            nu2 = math.atan2(vn * abe - ve * abn, vn * abn + ve * abe)
            sine_nu1 = _clip(self.crosstrack_error_m / l1, -0.7071, 0.7071)
            nu1 = math.asin(sine_nu1)
            if p.xtrack_i_gain <= 0.0:
                self._xtrack_i = 0.0
            elif abs(nu1) < math.radians(5.0):
                self._xtrack_i = _clip(self._xtrack_i + nu1 * p.xtrack_i_gain * dt, -0.1, 0.1)
            nu1 += self._xtrack_i
            nu = nu1 + nu2
            self.nav_bearing_rad = _wrap(math.atan2(abe, abn) + nu1)
        nu = self._prevent_indecision(nu, state)
        nu = _clip(nu, -0.5 * math.pi, 0.5 * math.pi)
        self.bearing_error_rad = nu
        self.on_loiter_circle = False
        # Nu > 0: the L1 point lies right of the velocity vector, turn right (+ accel).
        return self._bank(k_l1 * speed * speed / l1 * math.sin(nu))

    def path(
        self,
        state: AircraftState,
        point_ne: tuple[float, float],
        direction_ne: tuple[float, float],
        curvature_1_m: float = 0.0,
    ) -> float:
        """Track the line through ``point_ne`` along ``direction_ne`` (the L1 waypoint law on a
        leg long enough never to end) plus the curvature feed-forward kappa.V^2; bank demand in
        radians. A zero direction falls back to the aircraft's heading."""
        dn, de = direction_ne
        norm = math.hypot(dn, de)
        if norm < 1e-9 or not math.isfinite(norm):
            dn, de, norm = math.cos(state.yaw_rad), math.sin(state.yaw_rad), 1.0
        dn, de = dn / norm, de / norm
        h = _PATH_HALF_LENGTH_M
        prev_ne = (point_ne[0] - h * dn, point_ne[1] - h * de)
        next_ne = (point_ne[0] + h * dn, point_ne[1] + h * de)
        self.waypoint(state, prev_ne, next_ne)
        kappa = curvature_1_m if math.isfinite(curvature_1_m) else 0.0
        speed = math.hypot(state.vn_m_s, state.ve_m_s)
        return self._bank(self.lateral_accel_m_s2 + kappa * speed * speed)

    def loiter(
        self,
        state: AircraftState,
        center_ne: tuple[float, float],
        radius_m: float | None = None,
        clockwise: bool = True,
    ) -> float:
        """Circle ``center_ne`` at ``radius_m`` (None, 0 or NaN: ``NavParams.loiter_radius_m``;
        the sign is ignored, the direction comes from ``clockwise``)."""
        p = self.params
        self._dt(state)
        radius = p.loiter_radius_m if radius_m is None else abs(radius_m)
        if not math.isfinite(radius) or radius < 1.0:  # 0 / NaN: the default, as ArduPlane
            radius = p.loiter_radius_m
        direction = 1.0 if clockwise else -1.0
        omega = 2.0 * math.pi / p.l1_period_s
        kx, kv = omega * omega, 2.0 * p.l1_damping * omega
        k_l1 = 4.0 * p.l1_damping * p.l1_damping
        vn, ve = state.vn_m_s, state.ve_m_s
        speed = max(math.hypot(vn, ve), 1.0)
        l1 = p.l1_damping * p.l1_period_s * speed / math.pi
        self.l1_distance_m = l1
        an, ae = state.north_m - center_ne[0], state.east_m - center_ne[1]
        dist = math.hypot(an, ae)
        self.target_bearing_rad = math.atan2(-ae, -an)
        if dist > 0.1:
            un, ue = an / dist, ae / dist
        elif math.hypot(vn, ve) >= 0.1:
            un, ue = vn / math.hypot(vn, ve), ve / math.hypot(vn, ve)
        else:
            un, ue = math.cos(state.yaw_rad), math.sin(state.yaw_rad)
        # velocity across / along the radial (inbound positive along)
        xtrack_vel_cap = un * ve - ue * vn  # + clockwise tangential velocity
        ltrack_vel_cap = -(vn * un + ve * ue)
        nu = math.atan2(xtrack_vel_cap, ltrack_vel_cap)
        nu = self._prevent_indecision(nu, state)
        nu = _clip(nu, -0.5 * math.pi, 0.5 * math.pi)
        acc_capture = k_l1 * speed * speed / l1 * math.sin(nu)

        xtrack_vel_circ = -ltrack_vel_cap  # radial outbound velocity
        xtrack_err_circ = dist - radius  # + outside
        self.crosstrack_error_m = xtrack_err_circ
        acc_pd = xtrack_err_circ * kx + xtrack_vel_circ * kv
        vel_tangent = xtrack_vel_cap * direction
        if ltrack_vel_cap < 0.0 and vel_tangent < 0.0:  # flying the wrong way: do not over-turn
            acc_pd = max(acc_pd, 0.0)
        acc_centripetal = vel_tangent * vel_tangent / max(0.5 * radius, radius + xtrack_err_circ)
        acc_circle = direction * (acc_pd + acc_centripetal)
        self.nav_bearing_rad = math.atan2(-ue, -un)
        if xtrack_err_circ > 0.0 and direction * acc_capture < direction * acc_circle:
            self.on_loiter_circle = False
            self.bearing_error_rad = nu
            return self._bank(acc_capture)
        self.on_loiter_circle = True
        self.bearing_error_rad = 0.0
        return self._bank(acc_circle)

    def course(
        self, state: AircraftState, course_rad: float, max_roll_rad: float | None = None
    ) -> float:
        """Hold a course over ground (radians clockwise from north); ``max_roll_rad``
        optionally tightens the bank limit (GUIDED_CHANGE_HEADING's lateral-acceleration cap)."""
        p = self.params
        self._dt(state)
        omega_a = _SQRT2_PI / p.l1_period_s
        vn, ve = state.vn_m_s, state.ve_m_s
        speed = math.hypot(vn, ve)
        ground_course = math.atan2(ve, vn) if speed > 1.0 else state.yaw_rad
        self.target_bearing_rad = _wrap(course_rad)
        self.nav_bearing_rad = self.target_bearing_rad
        self.l1_distance_m = speed / omega_a
        self.crosstrack_error_m = 0.0
        self.on_loiter_circle = False
        nu = _wrap(course_rad - ground_course)
        if abs(nu) > 0.9 * math.pi and nu * self._last_nu < 0.0:
            nu = math.copysign(abs(nu), self._last_nu)  # keep turning the way we started
        self._last_nu = nu
        self.bearing_error_rad = nu
        nu = _clip(nu, -0.5 * math.pi, 0.5 * math.pi)
        roll = self._bank(2.0 * math.sin(nu) * speed * omega_a)
        if max_roll_rad is not None and math.isfinite(max_roll_rad) and max_roll_rad >= 0.0:
            roll = _clip(roll, -max_roll_rad, max_roll_rad)
        return roll

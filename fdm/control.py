"""Inner flight control: bank/altitude/airspeed demands -> surface and throttle commands.

Inputs (each call): an :class:`~fdm.aircraft.AircraftState`, a :class:`FlightTarget` (bank
angle, altitude above the origin, true airspeed) and the time since the previous call ``dt_s``.
Output: :class:`~fdm.aircraft.Controls` (signs: + gives + body rate, see fdm.aircraft).
Rate: any fixed or varying rate >= 50 Hz (every JSBSim step at 120 Hz, or every second step);
all filters and integrators use ``dt_s``. State: integrators, the airspeed-rate filter and the
last valid target (kept in the controller; :meth:`FlightController.reset` re-seeds them).

Loops (all gains in :class:`ControlParams`; surface gains are scaled by (v_ref / V)^2 so the
loops keep their bandwidth at other airspeeds):

- Roll: bank demand clipped to ``bank_limit_rad`` -> roll-rate demand (error / ``roll_tau_s``,
  limited) -> aileron = feed-forward x rate demand + P on the rate error + I on the bank error.
- Turn coordination: rudder = ``yaw_beta_gain`` x beta (in this sign convention that is
  JSBSim's -k.beta) + yaw damping towards the coordinated turn rate g.tan(phi)/V + I on beta.
- Pitch: pitch demand (from TECS) -> pitch-rate demand (error / ``pitch_tau_s`` plus the
  body pitch rate of a level turn) -> elevator = feed-forward + P on the rate error + I on the
  pitch error.
- TECS-like energy control (specific energies per unit mass, J/kg): the altitude and airspeed
  errors become a climb-rate demand (limited to ``climb_max_m_s`` / ``sink_max_m_s``) and an
  acceleration demand. Throttle controls the total energy rate g.hdot + V.vdot (feed-forward
  from the cruise throttle, P on the total-rate error, I on the total-energy error, bank
  compensation for induced drag); pitch controls the energy balance rate g.hdot - V.vdot
  (flight-path demand / (g.V), I on the balance-rate error, added to the level-flight pitch).
  When the airspeed falls more than 1 m/s below demand the balance shifts to speed only
  (underspeed protection), as ArduPlane's TECS does.
  Integrators are clamped and frozen while their output saturates (anti-windup).

The bank limit defaults to 45 deg, ArduPlane's ROLL_LIMIT_DEG default; pitch limits default
to ArduPlane's PTCH_LIM_MAX_DEG 20 / PTCH_LIM_MIN_DEG -25.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from fdm.aircraft import AircraftState, Controls

__all__ = ["ControlParams", "FlightController", "FlightTarget"]

G = 9.80665


@dataclass(frozen=True)
class FlightTarget:
    """Demands for the inner loops: bank angle (+ right), altitude above origin, true airspeed."""

    roll_rad: float
    altitude_m: float
    airspeed_m_s: float


@dataclass(frozen=True)
class ControlParams:
    """Limits and gains. Angles in radians, rates in rad/s, surfaces normalised."""

    bank_limit_rad: float = math.radians(35.0)
    pitch_max_rad: float = math.radians(20.0)
    pitch_min_rad: float = math.radians(-25.0)
    throttle_min: float = 0.0
    throttle_max: float = 1.0
    cruise_throttle: float = 0.5  # replaced by the trim throttle on reset(trim=...)
    v_ref_m_s: float = 23.0  # airspeed at which the surface gains below apply
    # roll
    roll_tau_s: float = 0.5  # ArduPlane's RLL2SRV_TCONST default
    roll_rate_max_rad_s: float = math.radians(30.0)
    # integrate the bank error only inside this band: wider, the integrator winds up while the
    # bank lags a ramping demand and overshoots it (8 deg: +3.5 deg on a 12.5 deg/s ramp to
    # 25 deg; 4 deg: +1.5 deg, measured on the J3Cub)
    roll_i_band_rad: float = math.radians(4.0)
    roll_rate_ff: float = 0.9  # aileron per rad/s of roll-rate demand
    roll_rate_p: float = 2.0  # aileron per rad/s of roll-rate error
    roll_i: float = 1.0  # aileron per rad.s of bank error
    roll_i_max: float = 0.4
    # yaw
    yaw_beta_gain: float = 2.0  # rudder per rad of sideslip
    yaw_rate_p: float = 1.0  # rudder per rad/s of yaw-rate error
    yaw_i: float = 1.0  # rudder per rad.s of sideslip
    yaw_i_max: float = 0.3
    # pitch
    pitch_tau_s: float = 0.5
    pitch_rate_max_rad_s: float = math.radians(25.0)
    pitch_rate_ff: float = 1.5  # elevator per rad/s of pitch-rate demand
    pitch_rate_p: float = 1.2  # elevator per rad/s of pitch-rate error
    pitch_i: float = 2.0  # elevator per rad.s of pitch error
    pitch_turn_ff: float = 1.5  # elevator per unit of (1/cos(phi) - 1), load factor in turns
    pitch_i_max: float = 0.5
    # TECS
    height_tau_s: float = 5.0
    speed_tau_s: float = 4.0
    climb_max_m_s: float = 1.5
    sink_max_m_s: float = 3.0
    accel_max_m_s2: float = 1.0
    vdot_filter_tau_s: float = 0.4
    thr_per_energy_rate: float = 0.012  # throttle per J/kg/s of total energy rate demand
    thr_damp: float = 0.02  # throttle per J/kg/s of total energy rate error
    thr_i: float = 0.0008  # throttle per J/kg.s of total energy error
    thr_i_max: float = 0.5
    thr_bank_ff: float = 0.4  # throttle per unit of (1/cos(phi) - 1)
    pitch_seb_i: float = 0.4  # 1/s on the balance-rate error, as flight-path angle (rad)
    pitch_seb_i_max_rad: float = math.radians(10.0)
    pitch_seb_damp: float = 0.5  # share of the balance-rate error added to the path demand
    integ_err_max: float = 15.0  # J/kg; the total-energy error is clipped before integrating
    underspeed_band_m_s: float = 2.0  # below demand by 1..1+band m/s: pitch shifts to speed only

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise ValueError(f"ControlParams.{f.name} must be a finite number, got {value!r}")
        if not 0.0 < self.bank_limit_rad < math.radians(80.0):
            raise ValueError(
                f"ControlParams.bank_limit_rad must be in (0, 80 deg), got {self.bank_limit_rad}"
            )
        if not self.pitch_min_rad < 0.0 < self.pitch_max_rad:
            raise ValueError(
                "ControlParams.pitch_min_rad < 0 < pitch_max_rad is required, got "
                f"{self.pitch_min_rad}, {self.pitch_max_rad}"
            )
        if not 0.0 <= self.throttle_min < self.throttle_max <= 1.0:
            raise ValueError(
                "ControlParams.throttle_min/throttle_max must satisfy "
                f"0 <= min < max <= 1, got {self.throttle_min}, {self.throttle_max}"
            )
        for name in (
            "roll_tau_s",
            "pitch_tau_s",
            "height_tau_s",
            "speed_tau_s",
            "vdot_filter_tau_s",
            "v_ref_m_s",
            "climb_max_m_s",
            "sink_max_m_s",
            "accel_max_m_s2",
        ):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"ControlParams.{name} must be > 0, got {getattr(self, name)}")


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


class FlightController:
    """Roll, yaw, pitch and TECS loops; see the module docstring. One instance per aircraft."""

    def __init__(self, params: ControlParams | None = None) -> None:
        self.params = params if params is not None else ControlParams()
        self.rejected_targets = 0  # targets with a non-finite field (previous target kept)
        self._ready = False
        self._target: FlightTarget | None = None
        self.reset_integrators()

    def reset_integrators(self) -> None:
        """Zero all integrators (keeps trims and the filter)."""
        self._i_roll = 0.0
        self._i_yaw = 0.0
        self._i_pitch = 0.0
        self._i_thr = 0.0
        self._i_seb = 0.0

    def reset(self, state: AircraftState, trim: Controls | None = None) -> None:
        """Seed trims and filters from a trimmed state (and the trim controls, if known)."""
        p = self.params
        self.reset_integrators()
        self._pitch_level = state.pitch_rad if abs(state.climb_m_s) < 1.0 else 0.0
        self._thr_cruise = p.cruise_throttle if trim is None else trim.throttle
        self._ail_trim = 0.0 if trim is None else trim.aileron
        self._rud_trim = 0.0 if trim is None else trim.rudder
        self._ele_trim = 0.0 if trim is None else trim.elevator
        self._v_prev = state.airspeed_m_s
        self._vdot = 0.0
        self._pitch_dem = state.pitch_rad
        self._ready = True

    @property
    def pitch_demand_rad(self) -> float:
        """The pitch demand of the last update (TECS output), radians."""
        return self._pitch_dem

    def update(self, state: AircraftState, target: FlightTarget, dt_s: float) -> Controls:
        """One control step of ``dt_s`` seconds; never raises on bad targets (counts them)."""
        p = self.params
        if not self._ready:
            self.reset(state)
        if not (
            math.isfinite(target.roll_rad)
            and math.isfinite(target.altitude_m)
            and math.isfinite(target.airspeed_m_s)
        ):
            self.rejected_targets += 1
            target = self._target or FlightTarget(0.0, -state.down_m, state.airspeed_m_s)
        self._target = target
        dt = _clip(dt_s, 1e-4, 0.1) if math.isfinite(dt_s) else 1.0 / 50.0

        v = max(state.airspeed_m_s, 5.0)
        scale = _clip((p.v_ref_m_s / v) ** 2, 0.3, 2.5)
        phi, theta = state.roll_rad, state.pitch_rad
        cos_phi = max(math.cos(phi), 0.3)

        # --- airspeed rate (filtered derivative)
        vdot_raw = (state.airspeed_m_s - self._v_prev) / dt
        self._v_prev = state.airspeed_m_s
        a = dt / (p.vdot_filter_tau_s + dt)
        self._vdot += a * (vdot_raw - self._vdot)

        # --- TECS
        h = -state.down_m
        e_h = target.altitude_m - h
        v_dem = max(target.airspeed_m_s, 1.0)
        e_v = v_dem - state.airspeed_m_s
        hdot_dem = _clip(e_h / p.height_tau_s, -p.sink_max_m_s, p.climb_max_m_s)
        vdot_dem = _clip(e_v / p.speed_tau_s, -p.accel_max_m_s2, p.accel_max_m_s2)
        hdot = state.climb_m_s
        ste_err = G * e_h + 0.5 * (v_dem * v_dem - state.airspeed_m_s**2)
        # balance weight w: 1 = height and speed alike; 0 = pitch controls speed only
        # (underspeed protection when the throttle cannot supply the energy)
        w = _clip(1.0 - (e_v - 1.0) / p.underspeed_band_m_s, 0.0, 1.0)
        ste_rate_dem = G * hdot_dem + v * vdot_dem
        ste_rate = G * hdot + v * self._vdot
        seb_rate_dem = w * G * hdot_dem - (2.0 - w) * v * vdot_dem
        seb_rate = w * G * hdot - (2.0 - w) * v * self._vdot

        thr_ff = self._thr_cruise + p.thr_bank_ff * (1.0 / cos_phi - 1.0)
        thr_unsat = (
            thr_ff
            + p.thr_per_energy_rate * ste_rate_dem
            + p.thr_damp * (ste_rate_dem - ste_rate)
            + self._i_thr
        )
        throttle = _clip(thr_unsat, p.throttle_min, p.throttle_max)
        if throttle == thr_unsat or (thr_unsat > throttle) != (ste_err > 0.0):
            self._i_thr = _clip(
                self._i_thr + p.thr_i * _clip(ste_err, -p.integ_err_max, p.integ_err_max) * dt,
                -p.thr_i_max,
                p.thr_i_max,
            )

        gamma_dem = (seb_rate_dem + p.pitch_seb_damp * (seb_rate_dem - seb_rate)) / (G * v)
        pitch_unsat = self._pitch_level + gamma_dem + self._i_seb
        pitch_dem = _clip(pitch_unsat, p.pitch_min_rad, p.pitch_max_rad)
        seb_rate_err = seb_rate_dem - seb_rate
        if pitch_dem == pitch_unsat or (pitch_unsat > pitch_dem) != (seb_rate_err > 0.0):
            self._i_seb = _clip(
                self._i_seb + p.pitch_seb_i * seb_rate_err / (G * v) * dt,
                -p.pitch_seb_i_max_rad,
                p.pitch_seb_i_max_rad,
            )
        self._pitch_dem = pitch_dem

        # --- roll
        roll_dem = _clip(target.roll_rad, -p.bank_limit_rad, p.bank_limit_rad)
        e_roll = roll_dem - phi
        p_dem = _clip(e_roll / p.roll_tau_s, -p.roll_rate_max_rad_s, p.roll_rate_max_rad_s)
        ail_unsat = (
            self._ail_trim
            + scale * (p.roll_rate_ff * p_dem + p.roll_rate_p * (p_dem - state.p_rad_s))
            + self._i_roll
        )
        aileron = _clip(ail_unsat, -1.0, 1.0)
        if aileron == ail_unsat and abs(e_roll) < p.roll_i_band_rad:
            self._i_roll = _clip(
                self._i_roll + scale * p.roll_i * e_roll * dt, -p.roll_i_max, p.roll_i_max
            )

        # --- yaw: coordination (sideslip) + damping towards the coordinated turn rate
        psi_dot = G * math.tan(_clip(phi, -1.3, 1.3)) / v
        r_ref = psi_dot * cos_phi * math.cos(theta)
        rud_unsat = (
            self._rud_trim
            + scale * (p.yaw_beta_gain * state.beta_rad + p.yaw_rate_p * (r_ref - state.r_rad_s))
            + self._i_yaw
        )
        rudder = _clip(rud_unsat, -1.0, 1.0)
        if rudder == rud_unsat:
            self._i_yaw = _clip(
                self._i_yaw + scale * p.yaw_i * state.beta_rad * dt, -p.yaw_i_max, p.yaw_i_max
            )

        # --- pitch
        q_turn = psi_dot * math.sin(phi) * math.cos(theta)
        e_pitch = pitch_dem - theta
        q_dem = q_turn + _clip(
            e_pitch / p.pitch_tau_s, -p.pitch_rate_max_rad_s, p.pitch_rate_max_rad_s
        )
        ele_unsat = (
            self._ele_trim
            + scale
            * (
                p.pitch_rate_ff * q_dem
                + p.pitch_rate_p * (q_dem - state.q_rad_s)
                + p.pitch_turn_ff * (1.0 / cos_phi - 1.0)
            )
            + self._i_pitch
        )
        elevator = _clip(ele_unsat, -1.0, 1.0)
        if elevator == ele_unsat:
            self._i_pitch = _clip(
                self._i_pitch + scale * p.pitch_i * e_pitch * dt, -p.pitch_i_max, p.pitch_i_max
            )

        return Controls(aileron=aileron, elevator=elevator, rudder=rudder, throttle=throttle)

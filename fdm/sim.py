"""The SITL runner, paced or lockstep: JSBSim + autopilot emulator + telemetry + traffic + truth.

Inputs: a :class:`mission.scenario.Scenario`, optional MAVLink endpoints
(:class:`fdm.endpoint.EndpointSet`), an optional truth log writer, and for :meth:`Sitl.run`
an injected wall clock / sleeper (pacing) and a stop predicate (signals). Outputs: MAVLink
traffic on the endpoints, truth samples (>= 10 Hz) and events. State: the aircraft, the
autopilot, controllers, stream scheduler, mission server, traffic emitter.

Rates, all from sim time: JSBSim 120 Hz (one :meth:`Sitl.step` = 1/120 s); every second step
(60 Hz) the flight controllers (roll/pitch/yaw loops, TECS) run and due telemetry and traffic go
out; the mode logic and the L1 navigation run at 20 Hz (ArduPlane navigates at 10 Hz and holds
the bank demand in between, as here); the endpoints are read at 30 Hz; the truth log is
written at ``truth_rate_hz`` (default 10 Hz).
``time_boot_ms`` is sim time. Message timestamps never come from the wall clock. Links that
never set stream rates share one scheduler (packed once, broadcast); a link that sends
SET_MESSAGE_INTERVAL / REQUEST_DATA_STREAM gets its own, as each ArduPilot channel has.

Pacing (:meth:`Sitl.run`): sim time advances ``speedup`` times faster than the injected wall
clock; ``speedup <= 0`` (or ``inf``) means as fast as possible. When the machine cannot keep up
the sim simply runs slower (every step is taken, nothing is skipped); after a stall of more than
0.5 s wall the pacing re-anchors instead of bursting to catch up.

Lockstep (``lockstep=True``, ``swerve sitl --lockstep``): vehicle time advances only when the
companion has consumed the previous tick, so a scenario's truth log is the same byte for byte at
any machine load and any speedup. The protocol:

1. A *tick* is a control step at which GLOBAL_POSITION_INT goes out on some link (the
   companion runs its loops once per GLOBAL_POSITION_INT, 10 Hz by default). After it the
   SITL does not step on until some link acknowledges that vehicle time.
2. The acknowledgement is SYSTEM_TIME with ``time_unix_usec = 0`` and ``time_boot_ms`` = the
   tick's ``time_boot_ms`` (or later). SYSTEM_TIME because it is a standard message that a
   real ArduPilot handles harmlessly: its ``handle_system_time_message`` only offers
   ``time_unix_usec`` to the RTC, which rejects a time before its minimum (0 is 1970), and
   ignores ``time_boot_ms``; TIMESYNC would instead make ArduPilot (and this SITL) answer
   every tick. ``time_unix_usec = 0`` also keeps a real time source (MAVProxy's system_time
   module sends the UNIX time) from being taken for an acknowledgement.
3. While it waits the SITL reads its endpoints every millisecond of wall time and handles
   everything that arrives at the tick's vehicle time, then steps on once acknowledged. The
   companion sends its setpoints and mode requests for tick k before the ack of k on the
   same socket (UDP on loopback and TCP keep one sender's order), so all of them are handled
   at tick k, never later. The regular 30 Hz inbound poll goes on between ticks (it sees
   only what is not tied to a tick: the companion's wall-clock heartbeats).
4. Keep-alive: with no ack for ``lockstep_resend_s`` (0.5 s wall) the SITL sends the tick's
   telemetry again (every stream with a rate, same ``time_boot_ms``). This is how a
   companion that starts after the SITL (the SITL waits at t = 0 for the first ack) finds
   the vehicle, and how a lost datagram is recovered; the companion ticks once per vehicle
   time and re-acknowledges a repeat.
5. Guard: with no ack for ``lockstep_timeout_s`` (wall) the SITL warns (``on_warning``) and
   :meth:`run` returns with :attr:`lockstep_timed_out` set (``swerve sitl`` exits 1); it
   never hangs. A stop request (signal) is seen while waiting.

``speedup`` is then a cap: the SITL never runs faster than it, and slower whenever the
companion takes longer. Nothing in the truth log comes from the wall clock (samples and events
carry sim time; traffic reports and their noise come from sim time and the scenario's seed).

Protocol timeouts of the embedded mission server (request retries, abandoned uploads) are
measured on the *link clock* (wall time by default, injected), not sim time: they exist for
the client on the other end of a socket, whose own timers run in wall time; at a speedup of
100 a sim-time 0.25 s retry would fire every 2.5 ms and abandon uploads a real GCS is still
sending.

Personality (``autopilot="ardupilot"|"px4"``, :mod:`fdm.personality`): the same aircraft and
loops under ArduPlane's or PX4's MAVLink face — parameters, mode logic, command answers,
mission convention (PX4: no home item at seq 0; home only in HOME_POSITION), AUTOPILOT_VERSION.
``start_mode`` is an internal mode number (``Personality.start_mode`` maps ``--mode`` names).

Bad input never stops the loop: the endpoint drops and counts undecodable bytes; every decoded
message is handled inside a guard that counts and drops a message whose handling raised.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fdm.autopilot import AUTO, MANUAL
from fdm.commands import CommandHandler
from fdm.navigation import Manual, NavDemand
from fdm.params import ParamStore
from fdm.telemetry import StreamScheduler, TelemetryEncoder
from fdm.traffic import TrafficEmitter
from mission.conventions import MISSION_TYPE_MISSION
from mission.files import home_item, mission_from_scenario
from mission.items import Mission
from mission.truth import OWN_KEYS

__all__ = ["Sitl", "PHYSICS_RATE_HZ", "CONTROL_DIVIDER"]

PHYSICS_RATE_HZ = 120.0
CONTROL_DIVIDER = 2  # flight controllers and telemetry every 2nd physics step (60 Hz)
NAV_DIVIDER = 3  # mode logic and L1 navigation every 3rd control step (20 Hz; ArduPlane: 10 Hz)
POLL_DIVIDER = 2  # endpoints read every 2nd control step (30 Hz of sim time)
_MISSION_TYPES = {
    "MISSION_COUNT",
    "MISSION_REQUEST_LIST",
    "MISSION_REQUEST_INT",
    "MISSION_REQUEST",
    "MISSION_CLEAR_ALL",
    "MISSION_SET_CURRENT",
    "MISSION_ACK",
    "MISSION_ITEM_INT",
    "MISSION_ITEM",
}


def _start_heading_rad(scenario) -> float:
    first = scenario.mission[0]
    if first.yaw_deg is not None:
        return math.radians(first.yaw_deg)
    if len(scenario.mission) > 1:
        nxt = scenario.mission[1]
        return math.atan2(nxt.east_m - first.east_m, nxt.north_m - first.north_m)
    return 0.0


class Sitl:
    """One simulated vehicle. Build it, then :meth:`run` (paced) or :meth:`step` (tests)."""

    def __init__(
        self,
        scenario,
        *,
        endpoints=None,
        truth=None,
        model: str | None = None,
        aircraft_path=None,
        start_mode: int = AUTO,
        truth_rate_hz: float = 10.0,
        link_clock: Callable[[], float] = time.monotonic,
        param_overrides: dict[str, float] | None = None,
        telemetry_rates_hz: dict[str, float] | None = None,
        traffic_rng=None,
        lockstep: bool = False,
        lockstep_timeout_s: float = 60.0,
        lockstep_resend_s: float = 0.5,
        on_warning: Callable[[str], None] | None = None,
        autopilot: str = "ardupilot",
    ) -> None:
        from fdm.aircraft import JSBSimAircraft
        from fdm.control import ControlParams, FlightController, FlightTarget
        from fdm.navigation import Navigator, NavParams
        from fdm.personality import personality
        from mission.transfer import MissionServer

        self._FlightTarget = FlightTarget
        self._built = False  # parameter changes act once the controllers and links exist
        self.personality = persona = personality(autopilot)
        self.scenario = scenario
        self.endpoints = endpoints
        self.truth = truth
        self.link_clock = link_clock
        origin = scenario.origin
        first = scenario.mission[0]
        wind = (scenario.wind.north_m_s, scenario.wind.east_m_s, 0.0)
        cruise = scenario.aircraft.airspeed_m_s
        overrides = {  # the speed envelope follows the scenario's aircraft
            "AIRSPEED_CRUISE": cruise,
            "AIRSPEED_MIN": min(16.0, math.floor(0.7 * cruise)),
            "AIRSPEED_MAX": max(32.0, math.ceil(1.4 * cruise)),
        }
        overrides.update(param_overrides or {})
        self.params = ParamStore(
            persona.param_specs,
            overrides=overrides,
            on_change=self._param_changed,
            aliases=persona.param_aliases,
            bytewise=persona.param_bytewise,
        )
        self.aircraft = JSBSimAircraft(
            model or scenario.aircraft.model,
            origin=origin,
            north_m=first.north_m,
            east_m=first.east_m,
            altitude_m=scenario.altitude_m,
            airspeed_m_s=scenario.aircraft.airspeed_m_s,
            heading_rad=_start_heading_rad(scenario),
            wind_ned_m_s=wind,
            dt_s=1.0 / PHYSICS_RATE_HZ,
            aircraft_path=aircraft_path,
        )
        self.state = self.aircraft.state
        self.control_dt_s = CONTROL_DIVIDER / PHYSICS_RATE_HZ
        self.navigator = Navigator(NavParams())
        self.controller = FlightController(ControlParams())
        self._apply_flight_params()
        self.controller.reset(self.state, self.aircraft.trim_controls)
        mission = mission_from_scenario(scenario)
        if not persona.home_at_seq0:  # PX4: seq 0 is the first item, home is not listed
            mission = Mission(
                tuple(replace(item, seq=i) for i, item in enumerate(mission.items[1:])),
                mission.mission_type,
            )
        self.autopilot = persona.autopilot_class(
            origin,
            self.params,
            home_ne=(first.north_m, first.east_m),
            mode=start_mode,
            armed=True,
            mission=mission.items,
        )
        self.mission_server = MissionServer(
            system_id=self.system_id,
            component_id=mavlink.MAV_COMP_ID_AUTOPILOT1,
            on_change=self._mission_changed,
            on_current=self._mission_set_current,
            home_at_seq0=persona.home_at_seq0,
        )
        self.mission_server.load(mission)
        if persona.home_at_seq0:
            self.mission_server.set_home(mission.items[0])
        self.scheduler = StreamScheduler(telemetry_rates_hz)  # links that set no rates
        self._link_streams: dict = {}  # Link -> its own StreamScheduler
        self.telemetry = TelemetryEncoder(
            wind, capabilities=persona.capabilities, flight_sw_version=persona.flight_sw_version
        )
        self.commands = persona.command_class(
            self.autopilot,
            self.params,
            self.scheduler,
            self.telemetry,
            lambda: (self.state.t_s, self._nav),
            system_id=lambda: self.system_id,
        )
        self.commands.on_home_changed = self._home_changed
        self.commands.on_setup_signing = self._setup_signing
        self.traffic = TrafficEmitter(scenario.traffic, scenario.sensing, origin, rng=traffic_rng)
        self.truth_period_s = 1.0 / truth_rate_hz
        self._next_truth_s = 0.0
        self._steps = 0
        self._control_steps = 0
        self._controls = self.aircraft.trim_controls
        self._demand: NavDemand | None = None
        self._target = None
        self.handler_errors = 0
        self.messages_in = 0
        self.lockstep = lockstep
        self.lockstep_timeout_s = lockstep_timeout_s
        self.lockstep_resend_s = lockstep_resend_s
        self.on_warning = on_warning
        self.lockstep_timed_out = False
        self.lockstep_resends = 0
        self._await_ms: int | None = None  # the tick (time_boot_ms) waiting for its ack
        self._acked_ms = -1  # the latest vehicle time acknowledged
        if endpoints is not None:
            from fdm.endpoint import MavlinkEncoder

            self.encoder = MavlinkEncoder(self.system_id, mavlink.MAV_COMP_ID_AUTOPILOT1)
        else:
            self.encoder = None
        self._boot_mode = start_mode
        self._telemetry_rates_hz = telemetry_rates_hz
        self._nav = self.state  # the state as the vehicle estimates it (fdm.faults: GPS glitch)
        self.faults = None
        if scenario.faults is not None and scenario.faults.any_vehicle_fault:
            from fdm.faults import VehicleFaults

            self.faults = VehicleFaults(scenario.faults, origin)
            if endpoints is not None:
                self.endpoints = self.faults.wrap(endpoints, lambda: self.state.t_s)
        self._built = True
        self._control_step()  # first demand and first telemetry at t = 0

    # ------------------------------------------------------------------ parameters

    @property
    def system_id(self) -> int:
        return int(self.params.get("SYSID_THISMAV"))

    def _apply_flight_params(self) -> None:
        p = self.params
        bank = math.radians(p.get("ROLL_LIMIT_DEG"))
        self.navigator.params = replace(
            self.navigator.params,
            bank_limit_rad=bank,
            l1_period_s=p.get("NAVL1_PERIOD"),
            wp_radius_m=p.get("WP_RADIUS"),
            loiter_radius_m=abs(p.get("WP_LOITER_RAD")) or 60.0,
        )
        self.controller.params = replace(
            self.controller.params,
            bank_limit_rad=bank,
            pitch_max_rad=math.radians(p.get("PTCH_LIM_MAX_DEG")),
            pitch_min_rad=math.radians(p.get("PTCH_LIM_MIN_DEG")),
        )

    def _param_changed(self, name: str, value: float) -> None:
        if not self._built:
            return  # start-up overrides, applied when the controllers are built
        try:
            self._apply_flight_params()
        except ValueError:  # a combination the control laws reject: keep flying as before
            self.handler_errors += 1
        if name == self.params.canonical("SYSID_THISMAV"):
            if self.encoder is not None:
                self.encoder.system_id = int(value)
            self.mission_server.system_id = int(value)

    # ------------------------------------------------------------------ mission hooks

    def _mission_changed(self, mission_type: int, mission: Mission) -> None:
        if mission_type == MISSION_TYPE_MISSION:
            self.autopilot.set_mission(mission.items)

    def _mission_set_current(self, seq: int) -> None:
        self.autopilot.set_current(seq)

    def _home_changed(self) -> None:
        home = self.autopilot.home
        if self.mission_server.home_at_seq0:  # ArduPilot keeps home as mission item 0
            self.mission_server.set_home(home_item(home.lat_deg, home.lon_deg, home.alt_amsl_m))
            self.autopilot.mission.load(self.mission_server.mission().items)  # new home item
        self._broadcast(
            self.telemetry.build("HOME_POSITION", self.state.t_s, self.state, self.autopilot)
        )

    def _setup_signing(self, key: bytes, initial_timestamp: int) -> None:
        """An accepted SETUP_SIGNING: re-key every endpoint (all zeros: signing off)."""
        if self.endpoints is None:
            return
        if self.endpoints.signing is None:
            from mission.signing import Signing

            self.endpoints.use_signing(Signing(None, clock=time.time))
        self.endpoints.signing.rekey(key, initial_timestamp)

    # ------------------------------------------------------------------ I/O

    def _broadcast(self, msg) -> None:
        if msg is None or self.endpoints is None:
            return
        self.endpoints.broadcast(self.encoder.pack(msg))

    def _reply(self, link, messages: list) -> None:
        for msg in messages:
            if msg is not None:
                link.send(self.encoder.pack(msg))

    def _handle_inbound(self) -> None:
        now = self.state.t_s
        for link, msg in self.endpoints.poll():
            self.messages_in += 1
            if msg.get_type() == "SYSTEM_TIME" and msg.time_unix_usec == 0:
                self._acked_ms = max(self._acked_ms, int(msg.time_boot_ms))  # a lockstep ack
                continue
            try:
                if msg.get_type() in _MISSION_TYPES and not CommandHandler.is_guided_item(msg):
                    replies = self.mission_server.handle(msg, self.link_clock())
                else:
                    replies = self.commands.handle(
                        msg, now, streams=lambda link=link: self._streams_for(link)
                    )
                self._reply(link, replies)
            except Exception:  # noqa: BLE001 - a bad message must never stop the vehicle
                self.handler_errors += 1
        for msg in self.mission_server.tick(self.link_clock()):
            self._broadcast(msg)

    def _streams_for(self, link):
        """The stream scheduler of ``link``, split off the shared one on first use."""
        sched = self._link_streams.get(link)
        if sched is None:
            sched = self.scheduler.copy(self.state.t_s)
            self._link_streams[link] = sched
        return sched

    def _tick_sent(self, names, t: float) -> None:
        """Lockstep: GLOBAL_POSITION_INT went out at ``t``, so this is a tick to wait at."""
        if self.lockstep and "GLOBAL_POSITION_INT" in names:
            self._await_ms = int(round(t * 1000.0))  # its time_boot_ms

    def _send_telemetry(self, t: float, state, ap) -> None:
        due = self.scheduler.due(t)
        if not self._link_streams:
            for name in due:
                self._broadcast(self.telemetry.build(name, t, state, ap))
            self._tick_sent(due, t)
            return
        links = self.endpoints.links()
        live = set(links)
        for gone in [link for link in self._link_streams if link not in live]:
            del self._link_streams[gone]
        packed: dict[str, bytes | None] = {}

        def data(name: str) -> bytes | None:
            if name not in packed:
                msg = self.telemetry.build(name, t, state, ap)
                packed[name] = None if msg is None else self.encoder.pack(msg)
            return packed[name]

        for name in due:
            blob = data(name)
            if blob is not None:
                for link in links:
                    if link not in self._link_streams:
                        link.send(blob)
        if any(link not in self._link_streams for link in links):
            self._tick_sent(due, t)
        for link, sched in self._link_streams.items():
            link_due = sched.due(t)
            for name in link_due:
                blob = data(name)
                if blob is not None:
                    link.send(blob)
            self._tick_sent(link_due, t)

    def _flush_events(self) -> None:
        for event in self.autopilot.drain_events():
            if event.kind == "statustext":
                self._broadcast(self.telemetry.statustext(event.severity, event.text))
                if self.truth is not None:
                    self.truth.write_event(event.t_s, "statustext", text=event.text)
            elif event.kind == "mission_current":
                self.mission_server.current_seq = event.seq
                self._broadcast(
                    self.telemetry.mission_current(event.t_s, self.state, self.autopilot)
                )
            elif event.kind == "item_reached":
                self._broadcast(mavlink.MAVLink_mission_item_reached_message(event.seq))
                if self.truth is not None:
                    self.truth.write_event(event.t_s, "wp_reached", seq=event.seq)
            elif event.kind == "mode_change":
                self._broadcast(self.telemetry.heartbeat(event.t_s, self.state, self.autopilot))
                if self.truth is not None:
                    self.truth.write_event(event.t_s, "mode_change", mode=event.text)
            elif event.kind == "offboard_loss" and self.truth is not None:
                self.truth.write_event(event.t_s, "offboard_loss", last_setpoint_s=event.ref_s)

    # ------------------------------------------------------------------ stepping

    def _control_step(self) -> None:
        self._control_steps += 1
        if self.faults is None:
            self._nav = self.state
        elif self._fault_step():
            return  # the autopilot is rebooting
        nav = self._nav
        # lockstep: t = 0 goes only to the peers known when the endpoints opened (a UDP peer
        # heard during start-up would make the first traffic reports arrive in some runs only)
        first = self.lockstep and self._control_steps == 1
        if self.endpoints is not None and self._control_steps % POLL_DIVIDER == 1 and not first:
            self._handle_inbound()
        ap = self.autopilot
        if self._control_steps % NAV_DIVIDER == 1 or self._demand is None:
            demand = ap.update(nav)
            self._demand = demand
            if isinstance(demand, Manual) or ap.mode == MANUAL:
                ap.nav_roll_rad = 0.0
                self._target = None
            else:
                roll = self.navigator.fly(nav, demand)
                ap.nav_roll_rad = roll
                self._target = self._FlightTarget(roll, demand.altitude_m, demand.airspeed_m_s)
        if self._target is None:
            controls = self.aircraft.trim_controls
        else:
            controls = self.controller.update(self.state, self._target, self.control_dt_s)
        if not ap.armed:
            controls = replace(controls, throttle=0.0)
        self._controls = controls
        if self.endpoints is not None:
            self._flush_events()
            t, state = self.state.t_s, self.state
            self._send_telemetry(t, nav, ap)
            reports = self.traffic.due(t, (state.north_m, state.east_m, state.down_m))
            if self.faults is not None:
                reports = self.faults.adsb(t, reports)
            for msg in reports:
                self._broadcast(msg)
        else:
            self._flush_events()
        if self.faults is not None:
            self._fault_events(self.faults.tick(self.state.t_s))
        if self.truth is not None and self.state.t_s >= self._next_truth_s - 1e-9:
            self._write_truth()

    # ------------------------------------------------------------------ faults (fdm.faults)

    def _fault_step(self) -> bool:
        """Before a control step: the GPS glitch's estimate, a reboot when due. True while
        the autopilot boots (surfaces at trim, silent; the truth log goes on)."""
        faults, t = self.faults, self.state.t_s
        self._nav = faults.perceived(self.state)
        if faults.reboot_due(t):
            self._reboot(t)
        if not faults.silent(t):
            return False
        self._controls = self.aircraft.trim_controls
        self._fault_events(faults.tick(t))
        if self.truth is not None and t >= self._next_truth_s - 1e-9:
            self._write_truth()
        return True

    def _reboot(self, t: float) -> None:
        self.telemetry.boot_s = t
        self.autopilot.reboot(self._boot_mode)
        self.scheduler = StreamScheduler(self._telemetry_rates_hz)
        self.commands.scheduler = self.scheduler
        self._link_streams.clear()
        self._demand = None
        self.controller.reset(self.state, self.aircraft.trim_controls)
        self._fault_events([{"t_s": t, "fault": "autopilot_reboot", "phase": "start",
                             "boot_mode": self.autopilot.mode_name}])  # fmt: skip

    def _fault_events(self, events: list[dict]) -> None:
        if self.truth is None:
            return
        for event in events:
            fields = {k: v for k, v in event.items() if k != "t_s"}
            self.truth.write_event(event["t_s"], "fault", **fields)

    def _write_truth(self) -> None:
        t = self.state.t_s
        self._next_truth_s += self.truth_period_s
        if self._next_truth_s <= t:
            self._next_truth_s = t + self.truth_period_s
        ap = self.autopilot
        state = self.state
        self.truth.write_sample(
            t,
            {k: getattr(state, k) for k in OWN_KEYS},  # a dict: the writer's fast path
            intruders=[vars(i) for i in self.traffic.truth(t)],
            mode=ap.mode_name,
            armed=ap.armed,
            mission_seq=ap.mission_seq,
        )

    def step(self) -> None:
        """Advance one physics step (1/120 s); run the 60 Hz work on every second step."""
        self.state = self.aircraft.step(self._controls)
        self._steps += 1
        if self._steps % CONTROL_DIVIDER == 0:
            self._control_step()

    def run_for(self, sim_seconds: float) -> None:
        """Step as fast as possible for ``sim_seconds`` of sim time (tests, bench)."""
        steps = int(round(sim_seconds * PHYSICS_RATE_HZ))
        for _ in range(steps):
            self.step()

    def _resend_tick(self) -> None:
        """Lockstep keep-alive: the current tick's telemetry again (same time_boot_ms)."""
        self.lockstep_resends += 1
        t, state, ap = self.state.t_s, self.state, self.autopilot
        for name in self.scheduler.names():
            if self.scheduler.rate_hz(name) > 0 or name == "GLOBAL_POSITION_INT":
                self._broadcast(self.telemetry.build(name, t, state, ap))

    def wait_for_ack(
        self,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        should_stop: Callable[[], bool] = lambda: False,
        poll_s: float = 0.001,
    ) -> bool:
        """Lockstep: handle inbound at the current tick until it is acknowledged (True), the
        guard expires or ``should_stop()`` (False). No-op (True) when no tick is waiting."""
        if self._await_ms is None or self.endpoints is None:
            return True
        start = last_send = clock()
        while self._acked_ms < self._await_ms:
            if should_stop():
                return False
            now = clock()
            if now - start > self.lockstep_timeout_s:
                self.lockstep_timed_out = True
                if self.on_warning is not None:
                    self.on_warning(
                        f"lockstep: no acknowledgement of t={self._await_ms / 1000:.3f} s for "
                        f"{self.lockstep_timeout_s:g} s of wall time; stopping"
                    )
                return False
            if now - last_send >= self.lockstep_resend_s:
                self._resend_tick()
                last_send = now
            self._handle_inbound()
            self._flush_events()
            if self._acked_ms < self._await_ms:
                sleep(poll_s)
        self._await_ms = None
        return True

    def run(
        self,
        *,
        duration_s: float | None = None,
        speedup: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        should_stop: Callable[[], bool] = lambda: False,
    ) -> None:
        """Run paced against ``clock`` until ``duration_s`` of sim time or ``should_stop()``
        (in lockstep also until the acknowledgement guard expires; see the module docstring)."""
        paced = speedup > 0 and math.isfinite(speedup)
        end_s = math.inf if duration_s is None else self.state.t_s + duration_s
        wall0, sim0 = clock(), self.state.t_s
        while self.state.t_s < end_s - 1e-9 and not should_stop():
            if self.lockstep and not self.wait_for_ack(clock, sleep, should_stop):
                break
            for _ in range(CONTROL_DIVIDER):
                self.step()
            if not paced:
                continue
            ahead = wall0 + (self.state.t_s - sim0) / speedup - clock()
            if ahead > 0.001:
                sleep(ahead)
            elif ahead < -0.5:
                wall0, sim0 = clock(), self.state.t_s

    def close(self) -> None:
        if self.truth is not None:
            if self.faults is not None:
                counters = dict(sorted(self.faults.counters.items()))
                self.truth.write_event(self.state.t_s, "fault_counters", **counters)
            self.truth.close()
        if self.endpoints is not None:
            self.endpoints.close()

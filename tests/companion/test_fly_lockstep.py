"""Runner in lockstep (component tests, in-memory link, a real planner worker thread): every
vehicle time is acknowledged after its setpoints, a repeated vehicle time is acknowledged
again but not ticked again, a slow replan is waited for and applied at its vehicle time (never
late), and nothing is ticked or acknowledged after the hand-back."""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.fly.flight_plan import FlightPlan
from companion.fly.runner import FlyConfig, Runner
from companion.fly.worker import PlannerWorker
from companion.link import Link
from companion.state import Waypoint
from companion.takeover import TakeoverConfig
from tests.companion.fly_support import FakeVehicle, ManualClock, MemoryPort, start_up_by_hand
from tests.companion.test_fly_runner import ORIGIN, REPO, StraightPlanner, fly


class SlowPlanner(StraightPlanner):
    """Takes 30 ms of wall time per replan: longer than the 25 ms the test's vehicle waits."""

    def replan(self, state, tracks, now_s):
        time.sleep(0.03)
        return super().replan(state, tracks, now_s)


def lockstep_setup(planner, mode=15, goal_n=3000.0):
    clock = ManualClock(0.0)
    port = MemoryPort()
    link = Link(lambda: port, clock=clock, wall_clock=clock)
    vehicle = FakeVehicle(port, mode=mode)
    cfg = FlyConfig(takeover=TakeoverConfig(takeover=False), lockstep=True)
    plan = FlightPlan((Waypoint(goal_n, 0.0, None, 50.0, 120.0),), (), ORIGIN, "test")
    setup = start_up_by_hand(link, clock, vehicle, cfg, plan)
    worker = PlannerWorker()
    runner = Runner(setup, planner, status_out=None, worker=worker)
    return clock, link, vehicle, runner


def _order(vehicle):
    """(t_ms, kind, value) of what the companion sent: setpoints and acks."""
    out = []
    for t, m in vehicle.received:
        if m.get_type() == "SYSTEM_TIME":
            out.append((t, "ack", m.time_boot_ms, m.time_unix_usec))
        elif m.get_type() == "COMMAND_INT" and m.command == REPO:
            out.append((t, "sp", None, None))
    return out


def test_every_vehicle_time_acked_after_its_setpoints_and_slow_replans_are_waited_for():
    clock, link, vehicle, runner = lockstep_setup(SlowPlanner())
    try:
        fly(clock, link, vehicle, runner, 3.0)
        vehicle.step_ms()  # deliver what the companion sent last
        acks = [(t, ms, unix) for t, kind, ms, unix in _order(vehicle) if kind == "ack"]
        assert all(unix == 0 for _, _, unix in acks)
        acked = [ms for _, ms, _ in acks]
        assert acked == sorted(set(acked)), "one ack per vehicle time, in order"
        assert acked[-1] >= 2900 and len(acked) >= 28  # every 100 ms GLOBAL_POSITION_INT
        # a setpoint is always followed by the ack of its tick before the vehicle steps on
        order = _order(vehicle)
        for i, (t, kind, _, _) in enumerate(order):
            if kind == "sp":
                nxt = next(o for o in order[i + 1 :] if o[1] == "ack")
                assert nxt[0] == t  # the same vehicle step read both
        assert runner.counters["replans"] >= 25
        assert runner.counters["replans_late"] == 0  # waited for, not late, at 30 ms/replan
        assert runner.counters["replan_busy"] == 0
    finally:
        runner.close()


def test_repeated_vehicle_time_is_reacked_not_reticked():
    clock, link, vehicle, runner = lockstep_setup(StraightPlanner())
    try:
        fly(clock, link, vehicle, runner, 1.0)
        ticks_before = runner.counters["replans"] + runner.counters["setpoints"]
        acks_before = runner.counters["lockstep_acks"]
        gpi = mavlink.MAVLink_global_position_int_message(
            vehicle.t_ms, vehicle.lat0, vehicle.lon0, 970000, 120000, 2300, 0, 0, 0
        )
        link._port.inbox += vehicle.ap.pack(gpi)  # the SITL's keep-alive: same vehicle time
        runner.step()
        assert runner.counters["lockstep_acks"] == acks_before + 1
        assert runner.counters["replans"] + runner.counters["setpoints"] == ticks_before
    finally:
        runner.close()


def test_no_tick_and_no_ack_after_the_hand_back():
    clock, link, vehicle, runner = lockstep_setup(StraightPlanner(goal_n=300.0))
    try:
        for _ in range(1000):
            vehicle.step_ms()
            clock.advance(0.025)
            runner.step()
            if runner.done:
                break
        assert runner.done
        acks = runner.counters["lockstep_acks"]
        fly(clock, link, vehicle, runner, 1.0)  # the vehicle keeps sending
        assert runner.counters["lockstep_acks"] == acks
    finally:
        runner.close()

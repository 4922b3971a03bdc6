"""Runner component tests: in-memory link, manual clocks, a fake vehicle and a trivial fake
planner (tests only). Covers takeover, the setpoint rate on vehicle time, stop/resume on a
pilot's mode change, hand-back at the end, a failing or slow planner, and reconnect."""

from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.fly.flight_plan import FlightPlan
from companion.fly.replanner import PlanOutcome
from companion.fly.runner import FlyConfig, Runner
from companion.fly.worker import JobResult
from companion.guidance.vector_field import PathTable
from companion.link import Link
from companion.state import VehicleState, Waypoint
from companion.takeover import Phase, TakeoverConfig
from mission.frames import GeoOrigin
from tests.companion.fly_support import FakeVehicle, ManualClock, MemoryPort, start_up_by_hand

REPO = mavlink.MAV_CMD_DO_REPOSITION
ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)


class InlineWorker:
    """Runs each job at submit time (deterministic component tests)."""

    def __init__(self):
        self._result = None
        self.busy = False

    def submit(self, tag, fn, *args):
        try:
            self._result = JobResult(tag, fn(*args), None, 0.001)
        except Exception as exc:
            self._result = JobResult(tag, None, exc, 0.001)
        return True

    def poll(self):
        r, self._result = self._result, None
        return r

    def busy_for_s(self):
        return 0.0

    def close(self):
        pass


class StraightPlanner:
    """Fake planner: a straight path north to the goal; complete within 50 m of it."""

    def __init__(self, goal_n=3000.0, fail_after=None):
        self.goal_n = goal_n
        self.calls = 0
        self.fail_after = fail_after

    def replan(self, state, tracks, now_s):
        self.calls += 1
        if self.fail_after is not None and self.calls > self.fail_after:
            raise RuntimeError("optimiser exploded")
        n = np.linspace(0.0, self.goal_n, 50)
        table = PathTable.from_points(np.column_stack([n, np.zeros_like(n)]))
        done = state.north_m > self.goal_n - 50.0
        return PlanOutcome(
            table, True, cost=self.goal_n, leg=1, legs=1, complete=done, intruders=len(tracks)
        )


def setup(mode=10, takeover=False, on_complete="loiter", planner=None, worker=None):
    clock = ManualClock(0.0)
    port = MemoryPort()
    link = Link(lambda: port, clock=clock, wall_clock=clock)
    vehicle = FakeVehicle(port, mode=mode)
    cfg = FlyConfig(takeover=TakeoverConfig(takeover=takeover, on_complete=on_complete))
    plan = FlightPlan((Waypoint(3000.0, 0.0, None, 50.0, 120.0),), (), ORIGIN, "test")
    # connect (the start-up), then build the runner from it
    setup = start_up_by_hand(link, clock, vehicle, cfg, plan)
    assert link.connected
    runner = Runner(
        setup, planner or StraightPlanner(), status_out=None, worker=worker or InlineWorker()
    )
    return clock, link, vehicle, runner


def fly(clock, link, vehicle, runner, seconds, on_tick=None):
    for _ in range(int(round(seconds / 0.025))):
        vehicle.step_ms()
        clock.advance(0.025)
        runner.step()
        if on_tick:
            on_tick(vehicle.t_ms)


def setpoint_times(vehicle):
    return [t for t, _ in vehicle.sent_of("COMMAND_INT", REPO)]


def test_no_setpoints_outside_guided_without_takeover():
    clock, link, vehicle, runner = setup(mode=10)
    fly(clock, link, vehicle, runner, 3.0)
    assert setpoint_times(vehicle) == []
    assert vehicle.sent_of("COMMAND_LONG", mavlink.MAV_CMD_DO_SET_MODE) == []
    assert runner.counters["replans"] > 0  # planning runs anyway


def test_takeover_then_steady_5hz_stream():
    clock, link, vehicle, runner = setup(mode=10, takeover=True)
    fly(clock, link, vehicle, runner, 10.0)
    modes = vehicle.sent_of("COMMAND_LONG", mavlink.MAV_CMD_DO_SET_MODE)
    assert modes and int(modes[0][1].param2) == 15
    times = np.array(setpoint_times(vehicle)) * 1e-3
    assert len(times) > 40
    gaps = np.diff(times)
    assert gaps.max() <= 0.25 and np.median(gaps) == pytest.approx(0.2, abs=0.01)
    _, msg = vehicle.sent_of("COMMAND_INT", REPO)[-1]
    assert int(msg.param2) & 1 == 0  # never the change-mode flag


def test_pilot_mode_change_stops_setpoints_fast_and_guided_resumes():
    clock, link, vehicle, runner = setup(mode=15)
    events = {}

    def pilot(t_ms):
        if t_ms == 5000:
            vehicle.mode = 12  # a GCS switches to LOITER
            events["off"] = t_ms
        if t_ms == 10000:
            vehicle.mode = 15
            events["on"] = t_ms

    fly(clock, link, vehicle, runner, 15.0, pilot)
    times = np.array(setpoint_times(vehicle))
    after_off = times[(times > events["off"]) & (times < events["on"])]
    assert after_off.size == 0 or after_off.max() - events["off"] <= 500
    assert (times > events["on"]).sum() > 10  # resumed
    assert times[times > events["on"]].min() - events["on"] <= 500
    assert vehicle.sent_of("COMMAND_LONG", mavlink.MAV_CMD_DO_SET_MODE) == []  # never re-grabs


@pytest.mark.parametrize(("on_complete", "mode"), [("loiter", 12), ("rtl", 11), ("auto", 10)])
def test_hand_back_at_the_end(on_complete, mode):
    planner = StraightPlanner(goal_n=200.0)
    clock, link, vehicle, runner = setup(mode=15, on_complete=on_complete, planner=planner)
    fly(clock, link, vehicle, runner, 12.0)
    modes = vehicle.sent_of("COMMAND_LONG", mavlink.MAV_CMD_DO_SET_MODE)
    assert modes and int(modes[0][1].param2) == mode
    assert vehicle.mode == mode and runner.done
    t_handback = modes[0][0]
    assert all(t <= t_handback for t in setpoint_times(vehicle))


def test_failing_planner_keeps_last_good_path_and_stream():
    clock, link, vehicle, runner = setup(mode=15, planner=StraightPlanner(fail_after=5))
    fly(clock, link, vehicle, runner, 6.0)
    assert runner.counters["replan_errors"] > 10
    times = np.array(setpoint_times(vehicle)) * 1e-3
    assert np.diff(times).max() <= 0.25 and times[-1] > 5.5


def test_slow_planner_never_blocks_the_setpoint_stream():
    from companion.fly.worker import PlannerWorker

    gate = threading.Event()

    class Slow(StraightPlanner):
        def replan(self, state, tracks, now_s):
            if self.calls >= 1:
                gate.wait(10.0)  # hangs until released
            return super().replan(state, tracks, now_s)

    worker = PlannerWorker()
    try:
        clock, link, vehicle, runner = setup(mode=15, planner=Slow(), worker=worker)
        # first replan must land: wait for the worker in wall time, then fly
        fly(clock, link, vehicle, runner, 0.1)
        worker_result = None
        for _ in range(100):
            if runner.table is not None:
                break
            worker_result = worker.wait(0.05)
            if worker_result is not None:
                runner._pending = worker_result
            fly(clock, link, vehicle, runner, 0.1)
        assert runner.table is not None
        fly(clock, link, vehicle, runner, 5.0)  # planner hung the whole time
        times = np.array(setpoint_times(vehicle)) * 1e-3
        assert np.diff(times[times > 1.0]).max() <= 0.25
        assert runner.counters["replan_busy"] > 20
    finally:
        gate.set()
        worker.close()


def test_link_loss_and_reconnect_resumes_stream():
    clock, link, vehicle, runner = setup(mode=15)
    fly(clock, link, vehicle, runner, 3.0)
    n_before = len(setpoint_times(vehicle))
    for _ in range(200):  # 5 s wall of silence: the vehicle is unreachable
        clock.advance(0.025)
        link.poll()
        vehicle.port.sent.clear()
    assert not link.connected
    fly(clock, link, vehicle, runner, 3.0)
    assert link.connected and link.counters["reconnects"] == 1
    assert len(setpoint_times(vehicle)) > n_before + 10
    assert runner.takeover.phase is Phase.ACTIVE


class StatePlanner:
    """Fake planner whose path depends on the state it was given (so timing matters)."""

    def replan(self, state, tracks, now_s):
        n0 = state.north_m
        n = np.linspace(n0, n0 + 3000.0, 301)
        e = np.full_like(n, 20.0 * np.sin(0.7 * now_s))
        return PlanOutcome(PathTable.from_points(np.column_stack([n, e])), True, leg=0, legs=1)


class DeliveringWorker(InlineWorker):
    """Computes at submit time but hands the result over only once the vehicle time has
    reached ``tag + delay_s`` (a replan finishing at some wall time)."""

    def __init__(self, now, delay_s):
        super().__init__()
        self.now, self.delay_s = now, delay_s

    def poll(self):
        if self._result is None or self.now() < self._result.tag + self.delay_s - 1e-6:
            return None
        return super().poll()


def carrots(vehicle):
    return [(t, m.x, m.y) for t, m in vehicle.sent_of("COMMAND_INT", REPO)]


def fly_with(worker_factory):
    clock = ManualClock(0.0)
    port = MemoryPort()
    link = Link(lambda: port, clock=clock, wall_clock=clock)
    vehicle = FakeVehicle(port, mode=15)
    plan = FlightPlan((Waypoint(3000.0, 0.0, None, 50.0, 120.0),), (), ORIGIN, "test")
    setup = start_up_by_hand(link, clock, vehicle, FlyConfig(), plan)
    worker = worker_factory(lambda: setup.decoder.time_s or 0.0)
    runner = Runner(setup, StatePlanner(), status_out=None, worker=worker)
    fly(clock, link, vehicle, runner, 8.0)
    return carrots(vehicle), runner


def test_replans_are_applied_on_vehicle_time_so_wall_latency_does_not_change_decisions():
    instant, r1 = fly_with(lambda now: InlineWorker())
    just_in_time, r2 = fly_with(lambda now: DeliveringWorker(now, 0.1))
    late, r3 = fly_with(lambda now: DeliveringWorker(now, 0.2))
    assert len(instant) > 30
    assert instant == just_in_time  # finished at once or just before t + t_s: same setpoints
    assert r1.counters["replans_late"] == r2.counters["replans_late"] == 0
    assert late != instant  # a replan later than t + t_s does change them (and is counted)
    assert r3.counters["replans_late"] > 0


def test_vehicle_reboot_resets_the_schedules_and_drops_the_stale_replan():
    clock, link, vehicle, runner = setup(mode=15)
    fly(clock, link, vehicle, runner, 3.0)
    n = len(setpoint_times(vehicle))
    vehicle.t_ms = 0  # the autopilot rebooted: time_boot_ms starts again
    fly(clock, link, vehicle, runner, 3.0)
    assert runner.counters["vehicle_time_reset"] == 1
    times = setpoint_times(vehicle)[n:]
    assert len(times) > 10 and max(times) < 3500  # streaming again on the new time base
    assert runner.counters["replans"] > 40


def test_planner_log_lines_per_replan_with_the_path_when_it_changes():
    import io
    import json

    from companion.logs import PlannerLog

    buf = io.StringIO()
    clock = ManualClock(0.0)
    port = MemoryPort()
    link = Link(lambda: port, clock=clock, wall_clock=clock)
    vehicle = FakeVehicle(port, mode=15)
    plan = FlightPlan((Waypoint(3000.0, 0.0, None, 50.0, 120.0),), (), ORIGIN, "test")
    setup = start_up_by_hand(link, clock, vehicle, FlyConfig(), plan)
    runner = Runner(
        setup, StatePlanner(), status_out=None, worker=InlineWorker(), planner_log=PlannerLog(buf)
    )
    fly(clock, link, vehicle, runner, 2.0)
    records = [json.loads(x) for x in buf.getvalue().splitlines()]
    assert len(records) == runner.counters["replans"] >= 15
    for r in records:
        assert {"t_s", "applied_t_s", "latency_ms", "feasible", "intruders", "late"} <= set(r)
        assert r["applied_t_s"] == pytest.approx(r["t_s"] + 0.1, abs=1e-6)
        path = np.array(r["path_ne"])  # StatePlanner changes the path every time
        assert path.shape[1] == 2 and 100 <= len(path) <= 140  # 3 km at ~25 m


def test_read_params_gets_what_the_vehicle_has_and_skips_the_rest():
    from companion.link import read_params

    clock, link, vehicle, runner = setup(mode=15)

    class Stepping:
        def __init__(self, inner):
            self.inner = inner

        def read(self, timeout_s):
            vehicle.step_ms()
            clock.advance(0.025)
            return self.inner.read(timeout_s)

        def write(self, data):
            self.inner.write(data)

        def close(self):
            pass

    link._port = Stepping(link._port)
    seen = []
    names = ("NAVL1_PERIOD", "NAVL1_DAMPING", "WP_LOITER_RAD")
    got = read_params(link, runner.decoder, names, seen.append)
    assert got == {"NAVL1_PERIOD": 20.0, "WP_LOITER_RAD": 80.0}
    assert any(isinstance(v, VehicleState) for v in seen)  # the state kept flowing meanwhile


class Resettable(StraightPlanner):
    """A straight path north ``east_m`` east of the aircraft; counts resets."""

    resets = 0

    def __init__(self, east_m=0.0):
        super().__init__()
        self.east_m = east_m

    def replan(self, state, tracks, now_s):
        out = super().replan(state, tracks, now_s)
        pts = out.table.points_m + np.array([0.0, self.east_m])
        return replace(out, table=PathTable.from_points(pts))

    def reset(self):
        self.resets += 1


def test_vehicle_reboot_near_the_path_keeps_the_plan():
    planner = Resettable()
    clock, link, vehicle, runner = setup(mode=15, planner=planner)
    fly(clock, link, vehicle, runner, 2.0)
    table = runner.table
    vehicle.t_ms = 0
    fly(clock, link, vehicle, runner, 0.15)
    assert planner.resets == 0 and runner.counters["plan_kept_over_reset"] == 1
    assert runner.table is table


def test_vehicle_reboot_far_from_the_path_resets_the_plan_source():
    planner = Resettable(east_m=1000.0)
    clock, link, vehicle, runner = setup(mode=15, planner=planner)
    fly(clock, link, vehicle, runner, 2.0)
    vehicle.t_ms = 0
    vehicle.mode = 10  # rebooted into AUTO
    fly(clock, link, vehicle, runner, 0.15)
    assert planner.resets == 1
    n = len(setpoint_times(vehicle))
    fly(clock, link, vehicle, runner, 3.0)
    assert len(setpoint_times(vehicle)) == n  # not in GUIDED: no setpoints
    # the boot mode is no pilot's choice: waiting for GUIDED again, but without --takeover
    # the companion does not ask for it
    assert runner.takeover.phase is Phase.WAITING
    assert vehicle.sent_of("COMMAND_LONG", mavlink.MAV_CMD_DO_SET_MODE) == []
    assert runner.resync_due is False  # no resync callback: nothing to re-read


def test_vehicle_reboot_with_takeover_asks_for_guided_again_and_resyncs():
    calls = []

    def resync(r):
        calls.append(r.now_s)
        return []

    clock, link, vehicle, runner = setup(mode=10, takeover=True)
    runner.resync = resync
    fly(clock, link, vehicle, runner, 3.0)
    assert runner.takeover.phase is Phase.ACTIVE
    requests_before = len(vehicle.sent_of("COMMAND_LONG", mavlink.MAV_CMD_DO_SET_MODE))
    vehicle.t_ms = 0
    vehicle.mode = 10  # rebooted into AUTO
    fly(clock, link, vehicle, runner, 3.0)
    assert runner.counters["vehicle_time_reset"] == 1
    assert len(vehicle.sent_of("COMMAND_LONG", mavlink.MAV_CMD_DO_SET_MODE)) > requests_before
    assert runner.takeover.phase is Phase.ACTIVE  # the fake vehicle obeys: GUIDED again
    assert calls and runner.counters["resyncs"] == 1

"""MissionTransfer (driver) against LoopbackVehicle (MissionServer) over real UDP on 127.0.0.1.

Real MAVLink 2 bytes through real sockets; packet loss is the vehicle dropping datagrams in
both directions with a seeded RNG. Lossy runs use loopback-scaled timeouts (30 ms items; a
loopback round trip is well under a millisecond) so a 500-item transfer stays in seconds;
everything else runs with the defaults.
"""

from __future__ import annotations

import math
import socket
import time
from dataclasses import astuple, replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.items import Mission, MissionItem
from mission.transfer import (
    MissionRejected,
    MissionServer,
    MissionTimeout,
    ServerTimeouts,
    TransferTimeouts,
)
from mission.transfer.driver import MissionTransfer, open_connection, wait_vehicle_heartbeat
from mission.transfer.loopback import LoopbackVehicle

FENCE, RALLY = mavlink.MAV_MISSION_TYPE_FENCE, mavlink.MAV_MISSION_TYPE_RALLY
FAST = TransferTimeouts(step_s=0.3, item_s=0.03)
FAST_SERVER = ServerTimeouts(item_retry_s=0.03, upload_timeout_s=8.0)


def waypoints(n):
    items = [
        MissionItem(
            seq=i,
            frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            command=mavlink.MAV_CMD_NAV_WAYPOINT,
            param2=10.0,
            param4=math.nan,
            x=-353_632_000 + 37 * i,
            y=1_491_652_000 - 53 * i,
            z=40.0 + 0.5 * i,
        )
        for i in range(n)
    ]
    return Mission(tuple(items))


def key(mission):
    """Comparable form: NaN == NaN, and the vehicle's `current` flag ignored."""
    return mission.mission_type, [
        tuple(
            "nan" if isinstance(v, float) and math.isnan(v) else v
            for v in astuple(replace(i, current=0))
        )
        for i in mission.items
    ]


@pytest.fixture
def vehicle_factory():
    started = []

    def make(**kw):
        vehicle = LoopbackVehicle(**kw).start()
        started.append(vehicle)
        return vehicle

    yield make
    for vehicle in started:
        vehicle.stop()


@pytest.fixture
def connect():
    opened = []

    def make(url):
        conn = open_connection(url)
        opened.append(conn)
        return conn

    yield make
    for conn in opened:
        conn.close()


def roundtrip(vehicle, conn, mission, timeouts=None):
    transfer = MissionTransfer(conn, vehicle.system_id, vehicle.component_id, timeouts=timeouts)
    transfer.upload(mission)
    with vehicle.lock:
        stored = vehicle.server.mission(mission.mission_type)
    assert key(stored) == key(mission)
    downloaded = transfer.download(mission.mission_type)
    assert key(downloaded) == key(mission)
    return transfer


@pytest.mark.parametrize("n", [1, 50, 500])
def test_upload_and_download_over_udp(vehicle_factory, connect, n):
    vehicle = vehicle_factory(telemetry_hz=100.0)  # unrelated traffic during the transfer
    conn = connect(vehicle.url)
    assert wait_vehicle_heartbeat(conn, 5.0) == (1, 1)
    roundtrip(vehicle, conn, waypoints(n))
    assert conn.WIRE_PROTOCOL_VERSION == "2.0"


@pytest.mark.parametrize("n", [1, 50])
def test_lossy_link_20_percent_each_way(vehicle_factory, connect, n):
    server = MissionServer(timeouts=FAST_SERVER)
    vehicle = vehicle_factory(server=server, drop_rate=0.2, seed=n, telemetry_hz=50.0)
    conn = connect(vehicle.url)
    roundtrip(vehicle, conn, waypoints(n), FAST)
    assert vehicle.dropped_in + vehicle.dropped_out > 0 or n == 1


@pytest.mark.slow
def test_lossy_link_500_items(vehicle_factory, connect):
    server = MissionServer(timeouts=FAST_SERVER)
    vehicle = vehicle_factory(server=server, drop_rate=0.2, seed=500)
    conn = connect(vehicle.url)
    t0 = time.monotonic()
    transfer = roundtrip(vehicle, conn, waypoints(500), FAST)
    elapsed = time.monotonic() - t0
    assert vehicle.dropped_in > 50 and vehicle.dropped_out > 50
    assert transfer.last_client.retries_total > 0
    print(f"500 items up+down at 20% loss each way: {elapsed:.1f} s")


def test_fence_rally_and_clear(vehicle_factory, connect):
    vehicle = vehicle_factory()
    conn = connect(vehicle.url)
    transfer = MissionTransfer(conn, 1, 1)
    fence = Mission(
        tuple(
            MissionItem(
                seq=i,
                frame=mavlink.MAV_FRAME_GLOBAL_INT,
                command=mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                param1=4.0,
                x=-353_600_000 + 1000 * (i % 2),
                y=1_491_600_000 + 1000 * (i // 2),
                mission_type=FENCE,
            )
            for i in range(4)
        ),
        FENCE,
    )
    rally = Mission(
        (
            MissionItem(
                seq=0,
                frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                command=mavlink.MAV_CMD_NAV_RALLY_POINT,
                x=-353_610_000,
                y=1_491_610_000,
                z=60.0,
                mission_type=RALLY,
            ),
        ),
        RALLY,
    )
    transfer.upload(waypoints(3))
    transfer.upload(fence)
    transfer.upload(rally)
    assert key(transfer.download(FENCE)) == key(fence)
    assert key(transfer.download(RALLY)) == key(rally)
    transfer.clear(FENCE)
    assert len(transfer.download(FENCE)) == 0
    assert len(transfer.download()) == 3
    transfer.clear()
    assert len(transfer.download()) == 0 and len(transfer.download(RALLY)) == 1


def test_rejected_upload_names_the_result(vehicle_factory, connect):
    vehicle = vehicle_factory(server=MissionServer(capacity={0: 10}))
    conn = connect(vehicle.url)
    transfer = MissionTransfer(conn, 1, 1)
    with pytest.raises(MissionRejected, match="MAV_MISSION_NO_SPACE") as info:
        transfer.upload(waypoints(11))
    assert info.value.result == mavlink.MAV_MISSION_NO_SPACE
    bad = Mission(
        (*waypoints(2).items, replace(waypoints(3).items[2], frame=mavlink.MAV_FRAME_LOCAL_NED))
    )
    with pytest.raises(MissionRejected, match="MAV_MISSION_UNSUPPORTED_FRAME"):
        transfer.upload(bad)
    assert len(vehicle.server.mission()) == 0  # nothing half-stored


def test_silent_vehicle_times_out_and_the_bytes_are_mavlink2(connect):
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sink.bind(("127.0.0.1", 0))
        sink.settimeout(5.0)
        conn = connect(f"udpout:127.0.0.1:{sink.getsockname()[1]}")
        transfer = MissionTransfer(
            conn, 1, 1, timeouts=TransferTimeouts(step_s=0.05, max_retries=2)
        )
        with pytest.raises(MissionTimeout, match="MISSION_REQUEST_LIST") as info:
            transfer.download(FENCE)
        assert info.value.step == "MISSION_REQUEST_LIST" and info.value.retries == 2
        data, _ = sink.recvfrom(4096)
        assert data[0] == 0xFD  # MAVLink 2 from the first datagram
        (msg,) = mavlink.MAVLink(None).parse_buffer(data)
        assert msg.get_type() == "MISSION_REQUEST_LIST" and msg.mission_type == FENCE
        assert (msg.get_srcSystem(), msg.get_srcComponent()) == (255, 190)
    finally:
        sink.close()


def test_vehicle_busy_with_another_gcs_denies(vehicle_factory, connect):
    vehicle = vehicle_factory()
    other = connect(vehicle.url)
    other.mav.send(mavlink.MAVLink_mission_count_message(1, 1, 5, 0))  # starts, never finishes
    deadline = time.monotonic() + 5.0
    while not vehicle.server.busy() and time.monotonic() < deadline:
        time.sleep(0.01)
    conn = open_connection(vehicle.url, source_system=254)
    try:
        with pytest.raises(MissionRejected, match="MAV_MISSION_DENIED"):
            MissionTransfer(conn, 1, 1).download()
    finally:
        conn.close()


def test_traffic_from_another_vehicle_is_ignored(vehicle_factory, connect):
    """A second system (sysid 2) floods our GCS port with mission replies aimed at us."""
    import threading

    vehicle = vehicle_factory(telemetry_hz=50.0)
    conn = connect(vehicle.url)
    transfer = MissionTransfer(conn, 1, 1)
    transfer.upload(waypoints(2))  # our socket now has a local port to flood
    gcs_port = conn.port.getsockname()[1]
    impostor = mavlink.MAVLink(None, srcSystem=2, srcComponent=1)
    junk = [
        mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_NO_SPACE, 0),
        mavlink.MAVLink_mission_count_message(255, 190, 0, 0),
        mavlink.MAVLink_mission_request_int_message(255, 190, 7, 0),
        mavlink.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3),
    ]
    stop = threading.Event()
    primed = threading.Event()  # junk already queued on our socket when the transfer starts
    sent = [0]

    def flood():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            while not stop.is_set():
                for msg in junk:
                    sock.sendto(msg.pack(impostor), ("127.0.0.1", gcs_port))
                    sent[0] += 1
                if sent[0] > 20:
                    primed.set()
                time.sleep(0.002)

    thread = threading.Thread(target=flood, daemon=True)
    thread.start()
    assert primed.wait(10.0)  # the flood overlaps the transfer however the threads are scheduled
    try:
        mission = waypoints(50)
        transfer.upload(mission)
        assert key(transfer.download()) == key(mission)
        transfer.clear()
    finally:
        stop.set()
        thread.join(timeout=5.0)
    assert sent[0] > 20 and len(vehicle.server.mission()) == 0

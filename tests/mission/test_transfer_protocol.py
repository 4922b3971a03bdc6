"""GCS-side state machines (UploadClient, DownloadClient, ClearClient) on recorded sequences.

Every message a test feeds in has been through real MAVLink 2 bytes (``wire``), so source ids,
extension fields and float32 rounding are what a socket would deliver.
"""

from __future__ import annotations

import math
from dataclasses import astuple

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.conventions import MISSION_TYPE_FENCE
from mission.items import Mission, MissionItem
from mission.transfer import (
    ClearClient,
    DownloadClient,
    MissionRejected,
    MissionTimeout,
    MissionTransferError,
    TransferTimeouts,
    UploadClient,
)

VEHICLE = (1, 1)
GCS = (255, 190)


def wire(msg, src=VEHICLE):
    """Pack ``msg`` as MAVLink 2 from ``src`` and decode it again."""
    buf = msg.pack(mavlink.MAVLink(None, srcSystem=src[0], srcComponent=src[1]))
    assert buf[0] == 0xFD  # MAVLink 2 magic
    decoded = mavlink.MAVLink(None).parse_buffer(buf)
    assert decoded is not None and len(decoded) == 1
    return decoded[0]


def waypoints(n, mission_type=mavlink.MAV_MISSION_TYPE_MISSION):
    return Mission(
        tuple(
            MissionItem(
                seq=i,
                frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                command=mavlink.MAV_CMD_NAV_WAYPOINT,
                x=473_977_000 + 1000 * i,
                y=85_456_000 - 700 * i,
                z=100.0 + i,
                param4=math.nan,
                mission_type=mission_type,
            )
            for i in range(n)
        ),
        mission_type,
    )


def same(a, b):
    """Missions equal, NaN params matching NaN (dataclass == says NaN != NaN)."""

    def key(m):
        return m.mission_type, [
            tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in astuple(i))
            for i in m.items
        ]

    return key(a) == key(b)


def request(seq, mission_type=0, kind="MISSION_REQUEST_INT"):
    cls = getattr(mavlink, f"MAVLink_{kind.lower()}_message")
    return wire(cls(GCS[0], GCS[1], seq, mission_type))


def ack(result, mission_type=0):
    return wire(mavlink.MAVLink_mission_ack_message(GCS[0], GCS[1], result, mission_type))


def kinds_seqs(messages):
    return [(m.get_type(), getattr(m, "seq", None)) for m in messages]


def new_upload(n=3, **kw):
    client = UploadClient(waypoints(n), *VEHICLE, own_system=GCS[0], own_component=GCS[1], **kw)
    out = client.start(10.0)
    assert kinds_seqs(out) == [("MISSION_COUNT", None)]
    assert out[0].count == n and client.state == "running"
    return client


# -- upload -----------------------------------------------------------------------------


def test_upload_answers_out_of_order_and_repeated_requests_then_finishes_on_ack():
    client = new_upload(3)
    served = []
    for seq, kind in [
        (0, "MISSION_REQUEST_INT"),
        (2, "MISSION_REQUEST_INT"),
        (1, "MISSION_REQUEST"),
        (1, "MISSION_REQUEST_INT"),
        (2, "MISSION_REQUEST"),
    ]:
        served += client.handle(request(seq, kind=kind), 10.1)
    assert kinds_seqs(served) == [("MISSION_ITEM_INT", s) for s in (0, 2, 1, 1, 2)]
    sent = wire(served[1], GCS)
    assert (sent.x, sent.y, sent.z) == (473_979_000, 85_454_600, 102.0)
    assert sent.target_system == VEHICLE[0] and math.isnan(sent.param4)
    assert client.progress == (3, 3)
    assert client.handle(ack(mavlink.MAV_MISSION_ACCEPTED), 10.2) == []
    assert client.state == "done" and client.error is None
    client.raise_for_error()


def test_upload_ignores_traffic_not_for_it():
    client = new_upload(2)
    other_vehicle = mavlink.MAVLink_mission_request_int_message(*GCS, 0, 0)
    assert client.handle(wire(other_vehicle, src=(2, 1)), 10.1) == []
    other_gcs = mavlink.MAVLink_mission_request_int_message(254, 190, 0, 0)
    assert client.handle(wire(other_gcs), 10.1) == []
    fence = mavlink.MAVLink_mission_request_int_message(*GCS, 0, MISSION_TYPE_FENCE)
    assert client.handle(wire(fence), 10.1) == []
    telemetry = mavlink.MAVLink_attitude_message(1, 0.1, 0.2, 0.3, 0, 0, 0)
    assert client.handle(wire(telemetry), 10.1) == []
    assert client.handle(request(5), 10.1) == []  # beyond the mission
    assert client.ignored == 2 and client.state == "running"


def test_upload_rejection_names_the_result():
    client = new_upload(3)
    client.handle(request(0), 10.1)
    client.handle(ack(mavlink.MAV_MISSION_NO_SPACE), 10.2)
    assert client.state == "failed"
    with pytest.raises(MissionRejected, match="upload rejected by vehicle: MAV_MISSION_NO_SPACE"):
        client.raise_for_error()
    assert client.error.result == mavlink.MAV_MISSION_NO_SPACE
    assert client.error.result_name == "MAV_MISSION_NO_SPACE"


def test_upload_invalid_sequence_ack_is_not_final_and_stale_accept_is_ignored():
    client = new_upload(2)
    client.handle(ack(mavlink.MAV_MISSION_ACCEPTED), 10.05)  # left over from an earlier clear
    assert client.state == "running"
    client.handle(request(0), 10.1)
    client.handle(ack(mavlink.MAV_MISSION_INVALID_SEQUENCE), 10.2)
    assert client.state == "running" and client.invalid_sequence_acks == 1
    client.handle(request(1), 10.3)
    client.handle(ack(mavlink.MAV_MISSION_ACCEPTED), 10.4)
    assert client.state == "done"


def test_upload_early_accept_is_an_error():
    client = new_upload(3)
    client.handle(request(0), 10.1)
    client.handle(ack(mavlink.MAV_MISSION_ACCEPTED), 10.2)
    assert isinstance(client.error, MissionTransferError)
    assert "1 of 3" in str(client.error)


def test_upload_retries_count_with_escalating_copies_then_times_out():
    client = new_upload(2)
    assert client.next_deadline_s == pytest.approx(11.5)
    assert client.tick(11.49) == []
    copies = []
    now = 11.5
    for _ in range(5):
        out = client.tick(now)
        assert {m.get_type() for m in out} == {"MISSION_COUNT"}
        copies.append(len(out))
        assert client.next_deadline_s == pytest.approx(now + 1.5)
        now = client.next_deadline_s
    assert copies == [2, 3, 3, 3, 3]
    assert client.tick(now) == [] and client.state == "failed"
    err = client.error
    assert isinstance(err, MissionTimeout)
    assert (err.step, err.seq, err.retries) == ("MISSION_COUNT", None, 5)
    assert "MISSION_COUNT" in str(err) and "mission upload" in str(err)


def test_upload_timeout_after_items_names_the_last_item_and_resends_it():
    client = new_upload(3)
    client.handle(request(0), 10.1)
    client.handle(request(1), 10.2)
    out = client.tick(11.7)
    assert kinds_seqs(out) == [("MISSION_ITEM_INT", 1)] * 2
    client.handle(request(1), 11.8)  # the vehicle answered: the retries restart
    now = 11.8
    for _ in range(6):
        now = client.next_deadline_s
        client.tick(now)
    assert isinstance(client.error, MissionTimeout)
    assert (client.error.step, client.error.seq) == ("MISSION_ITEM_INT", 1)
    assert "seq 1" in str(client.error)


def lose_final_ack(client):
    """Serve all requests, then let the final ack vanish: the client re-sends the last item."""
    for seq in range(len(client.mission)):
        client.handle(request(seq), 10.1)
    out = client.tick(client.next_deadline_s)
    assert kinds_seqs(out) == [("MISSION_ITEM_INT", len(client.mission) - 1)] * 2
    return client


def test_lost_final_ack_with_ardupilot_is_confirmed_by_the_count():
    client = lose_final_ack(new_upload(3))
    # ArduPilot is no longer receiving and answers the re-sent item with MAV_MISSION_ERROR
    out = client.handle(ack(mavlink.MAV_MISSION_ERROR), 11.7)
    assert kinds_seqs(out) == [("MISSION_REQUEST_LIST", None)] and client.confirming
    assert client.handle(ack(mavlink.MAV_MISSION_ERROR), 11.7) == []  # the second copy's answer
    assert client.state == "running"
    client.handle(wire(mavlink.MAVLink_mission_count_message(*GCS, 3, 0)), 11.8)
    assert client.state == "done" and client.error is None


def test_lost_final_ack_and_a_different_count_fails():
    client = lose_final_ack(new_upload(3))
    client.handle(ack(mavlink.MAV_MISSION_ERROR), 11.7)
    client.handle(wire(mavlink.MAVLink_mission_count_message(*GCS, 2, 0)), 11.8)
    assert isinstance(client.error, MissionTransferError) and "holds 2 items" in str(client.error)


def test_error_ack_without_a_resend_is_a_rejection():
    client = new_upload(3)
    for seq in range(3):
        client.handle(request(seq), 10.1)
    client.handle(ack(mavlink.MAV_MISSION_ERROR), 10.2)
    assert isinstance(client.error, MissionRejected)
    assert client.error.result_name == "MAV_MISSION_ERROR"


def test_upload_cancel_tells_the_vehicle():
    client = new_upload(3)
    client.handle(request(0), 10.1)
    out = client.cancel(10.2)
    assert kinds_seqs(out) == [("MISSION_ACK", None)]
    assert out[0].type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert client.state == "failed" and "cancelled" in str(client.error)
    assert client.cancel(10.3) == []


def test_vehicle_cancellation_is_a_rejection():
    client = new_upload(3)
    client.handle(request(0), 10.1)
    client.handle(ack(mavlink.MAV_MISSION_OPERATION_CANCELLED), 18.2)
    assert isinstance(client.error, MissionRejected)
    assert client.error.result_name == "MAV_MISSION_OPERATION_CANCELLED"


def test_empty_upload_finishes_on_ack():
    client = UploadClient(Mission((), MISSION_TYPE_FENCE), *VEHICLE)
    (count,) = client.start(0.0)
    assert count.count == 0 and count.mission_type == MISSION_TYPE_FENCE
    client.handle(ack(mavlink.MAV_MISSION_ACCEPTED, MISSION_TYPE_FENCE), 0.1)
    assert client.state == "done"


# -- download ---------------------------------------------------------------------------


def item_msg(item):
    from mission.codec import item_to_message

    return wire(item_to_message(item, *GCS))


def test_download_requests_each_item_ignores_duplicates_and_acks():
    mission = waypoints(3)
    client = DownloadClient(0, *VEHICLE, own_system=GCS[0])
    assert kinds_seqs(client.start(0.0)) == [("MISSION_REQUEST_LIST", None)]
    out = client.handle(wire(mavlink.MAVLink_mission_count_message(*GCS, 3, 0)), 0.1)
    assert kinds_seqs(out) == [("MISSION_REQUEST_INT", 0)]
    assert client.handle(wire(mavlink.MAVLink_mission_count_message(*GCS, 3, 0)), 0.1) == []
    out = client.handle(item_msg(mission.items[0]), 0.2)
    assert kinds_seqs(out) == [("MISSION_REQUEST_INT", 1)]
    assert client.handle(item_msg(mission.items[0]), 0.2) == []  # duplicate
    assert client.handle(item_msg(mission.items[2]), 0.2) == []  # not asked for yet
    client.handle(item_msg(mission.items[1]), 0.3)
    out = client.handle(item_msg(mission.items[2]), 0.4)
    assert kinds_seqs(out) == [("MISSION_ACK", None)]
    assert out[0].type == mavlink.MAV_MISSION_ACCEPTED
    assert client.state == "done" and same(client.mission, mission)
    assert client.duplicates == 3


def test_download_of_an_empty_list():
    client = DownloadClient(mavlink.MAV_MISSION_TYPE_RALLY, *VEHICLE)
    client.start(0.0)
    out = client.handle(wire(mavlink.MAVLink_mission_count_message(*GCS, 0, 2)), 0.1)
    assert kinds_seqs(out) == [("MISSION_ACK", None)]
    assert client.mission == Mission((), mavlink.MAV_MISSION_TYPE_RALLY)


def test_download_item_retries_back_off_then_time_out_naming_the_seq():
    client = DownloadClient(0, *VEHICLE, timeouts=TransferTimeouts())
    client.start(0.0)
    client.handle(wire(mavlink.MAVLink_mission_count_message(*GCS, 4, 0)), 0.0)
    client.handle(item_msg(waypoints(4).items[0]), 0.0)
    waits, now = [], 0.0
    while client.state == "running":
        waits.append(round(client.next_deadline_s - now, 6))
        now = client.next_deadline_s
        out = client.tick(now)
        assert all(kinds_seqs([m]) == [("MISSION_REQUEST_INT", 1)] for m in out)
    assert waits == [0.25, 0.5, 1.0, 1.5, 1.5, 1.5]
    assert isinstance(client.error, MissionTimeout)
    assert (client.error.step, client.error.seq) == ("MISSION_REQUEST_INT", 1)


def test_download_denied_while_vehicle_busy():
    client = DownloadClient(0, *VEHICLE)
    client.start(0.0)
    client.handle(ack(mavlink.MAV_MISSION_DENIED), 0.1)
    with pytest.raises(MissionRejected, match="download rejected by vehicle: MAV_MISSION_DENIED"):
        client.raise_for_error()


def test_download_legacy_float_item_is_converted_to_dege7():
    from mission.codec import item_to_legacy_message

    item = waypoints(1).items[0]
    client = DownloadClient(0, *VEHICLE)
    client.start(0.0)
    client.handle(wire(mavlink.MAVLink_mission_count_message(*GCS, 1, 0)), 0.0)
    client.handle(wire(item_to_legacy_message(item, *GCS)), 0.1)
    got = client.mission.items[0]
    # float32 degrees keep ~7 significant digits: within 1e-5 deg (about a metre)
    assert abs(got.x - item.x) < 100 and abs(got.y - item.y) < 100


# -- clear ------------------------------------------------------------------------------


def test_clear_accepts_and_rejects():
    client = ClearClient(MISSION_TYPE_FENCE, *VEHICLE)
    (msg,) = client.start(0.0)
    assert msg.get_type() == "MISSION_CLEAR_ALL" and msg.mission_type == MISSION_TYPE_FENCE
    client.handle(ack(mavlink.MAV_MISSION_ACCEPTED, 0), 0.1)  # other type: ignored
    assert client.state == "running"
    client.handle(ack(mavlink.MAV_MISSION_ACCEPTED, MISSION_TYPE_FENCE), 0.1)
    assert client.state == "done"
    client = ClearClient(0, *VEHICLE)
    client.start(0.0)
    client.handle(ack(mavlink.MAV_MISSION_DENIED), 0.1)
    assert isinstance(client.error, MissionRejected) and client.error.operation == "clear"


def test_timeouts_are_validated():
    with pytest.raises(ValueError, match="item_s"):
        TransferTimeouts(item_s=0)
    with pytest.raises(ValueError, match="max_retries"):
        TransferTimeouts(max_retries=-1)

"""``swerve mission upload|download|clear|convert`` in-process against a LoopbackVehicle (UDP)."""

from __future__ import annotations

import socket
from dataclasses import replace

import pytest

from companion.cli import main
from mission.items import Mission, MissionItem
from mission.transfer import MissionServer
from mission.transfer.loopback import LoopbackVehicle

WPL = (
    "QGC WPL 110\n"
    "0\t1\t0\t16\t0\t0\t0\t0\t-35.3632620\t149.1652300\t584.000000\t1\n"
    "1\t0\t3\t16\t0\t0\t0\t0\t-35.3600000\t149.1600000\t100.000000\t1\n"
    "2\t0\t3\t16\t0\t0\t0\t0\t-35.3550000\t149.1700000\t120.000000\t1\n"
    "3\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1\n"
)


@pytest.fixture
def vehicle():
    started = []

    def make(server=None):
        v = LoopbackVehicle(server, heartbeat_hz=20.0, telemetry_hz=20.0).start()
        started.append(v)
        return v

    yield make
    for v in started:
        v.stop()


def waypoints(n):
    return Mission(
        tuple(
            MissionItem(seq=i, frame=6, command=16, x=-353_600_000 + i, y=1_491_600_000, z=50.0)
            for i in range(n)
        )
    )


def test_clear(vehicle, capsys):
    v = vehicle()
    v.server.load(waypoints(4))
    assert main(["mission", "clear", "--connect", v.url, "--timeout", "5"]) == 0
    assert len(v.server.mission()) == 0
    assert "cleared mission" in capsys.readouterr().err


def test_no_heartbeat_exits_1(capsys):
    silent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        silent.bind(("127.0.0.1", 0))
        url = f"udpout:127.0.0.1:{silent.getsockname()[1]}"
        assert main(["mission", "clear", "--connect", url, "--timeout", "0.3"]) == 1
    finally:
        silent.close()
    err = capsys.readouterr().err
    assert "no HEARTBEAT" in err and "0.3 s" in err and url in err


def test_bad_connect_url_exits_2(capsys):
    assert main(["mission", "clear", "--connect", "udpout:nohostport", "--timeout", "0.1"]) == 2
    assert "--connect" in capsys.readouterr().err


def test_wrong_sysid_is_no_heartbeat(vehicle, capsys):
    v = vehicle()
    argv = ["mission", "clear", "--connect", v.url, "--sysid", "7", "--timeout", "0.3"]
    assert main(argv) == 1
    assert "system 7" in capsys.readouterr().err


# -- with mission files (mission.files) ---------------------------------------------------


@pytest.fixture
def files():
    import mission.files

    return mission.files


def test_upload_waypoints_file(vehicle, files, tmp_path, capsys):
    path = tmp_path / "m.waypoints"
    path.write_text(WPL)
    v = vehicle()
    assert main(["mission", "upload", str(path), "--connect", v.url, "--timeout", "5"]) == 0
    stored = v.server.mission()
    assert stored == files.read_mission_file(path).mission
    assert [i.command for i in stored.items] == [16, 16, 16, 20]
    assert stored.items[1].x == -353_600_000 and stored.items[2].z == 120.0
    err = capsys.readouterr().err
    assert "uploading mission item 4/4" in err and "uploaded mission: 4 items" in err


def test_upload_rejected_names_the_result(vehicle, files, tmp_path, capsys):
    path = tmp_path / "m.waypoints"
    path.write_text(WPL)
    v = vehicle(MissionServer(capacity={0: 3}))
    assert main(["mission", "upload", str(path), "--connect", v.url, "--timeout", "5"]) == 1
    assert "MAV_MISSION_NO_SPACE" in capsys.readouterr().err


def test_bad_file_exits_2_before_talking(vehicle, files, tmp_path, capsys):
    path = tmp_path / "broken.waypoints"
    path.write_text(WPL.replace("\t584.000000", "\tnot-a-number"))
    v = vehicle()
    assert main(["mission", "upload", str(path), "--connect", v.url, "--timeout", "5"]) == 2
    assert "broken.waypoints" in capsys.readouterr().err
    assert v.received == 0


def test_download_writes_the_file(vehicle, files, tmp_path, capsys):
    v = vehicle()
    v.server.load(waypoints(5))
    out = tmp_path / "got.waypoints"
    assert main(["mission", "download", str(out), "--connect", v.url, "--timeout", "5"]) == 0
    got = files.read_mission_file(out).mission
    assert [(i.x, i.y, i.z) for i in got.items] == [(i.x, i.y, i.z) for i in waypoints(5).items]
    assert "wrote" in capsys.readouterr().err


def test_convert(files, tmp_path):
    src = tmp_path / "m.waypoints"
    src.write_text(WPL)
    dst = tmp_path / "m.plan"
    assert main(["mission", "convert", str(src), str(dst)]) == 0

    def plain(path):  # the `current` flag is not part of a .plan file
        return [replace(i, current=0) for i in files.read_mission_file(path).mission.items]

    assert plain(dst) == plain(src) and len(plain(dst)) == 4


def test_convert_bad_input_exits_2(files, tmp_path, capsys):
    src = tmp_path / "bad.plan"
    src.write_text("{not json")
    dst = tmp_path / "out.waypoints"
    assert main(["mission", "convert", str(src), str(dst)]) == 2
    assert "bad.plan" in capsys.readouterr().err
    assert not dst.exists()


def test_plan_with_fence_and_rally_round_trips_through_the_vehicle(vehicle, files, tmp_path):
    from mission.geofence import FenceCircle, FencePolygon, Geofence, RallyPoint, fence_to_mission
    from mission.plan import MissionPlan

    fence = Geofence(
        polygons=(FencePolygon(((-35.36, 149.16), (-35.36, 149.17), (-35.37, 149.17))),),
        circles=(FenceCircle(-35.365, 149.165, 80.0, inclusion=False),),
    )
    plan = MissionPlan(
        mission=files.read_mission_file(_write(tmp_path / "m.waypoints", WPL)).mission,
        fence=fence,
        rally=(RallyPoint(-35.361, 149.161, 60.0),),
    )
    src = tmp_path / "full.plan"
    files.write_mission_file(src, plan)
    v = vehicle()
    assert main(["mission", "upload", str(src), "--connect", v.url, "--timeout", "5"]) == 0
    assert v.server.mission(1) == fence_to_mission(fence)
    assert len(v.server.mission(2)) == 1 and len(v.server.mission(0)) == 4
    out = tmp_path / "back.plan"
    argv = ["mission", "download", str(out), "--connect", v.url, "--type", "all", "--timeout", "5"]
    assert main(argv) == 0
    back = files.read_mission_file(out)
    assert back.fence == plan.fence and back.rally == plan.rally
    assert [(i.command, i.x, i.y, i.z) for i in back.mission.items] == [
        (i.command, i.x, i.y, i.z) for i in plan.mission.items
    ]
    # only the fence this time: the mission on the vehicle is left alone
    v.server.load(Mission(()))
    argv = ["mission", "upload", str(src), "--connect", v.url, "--type", "fence", "--timeout", "5"]
    assert main(argv) == 0 and len(v.server.mission(0)) == 0


def _write(path, text):
    path.write_text(text)
    return path


def test_convert_a_plan_with_a_fence_to_waypoints_names_the_way_on(files, tmp_path, capsys):
    from mission.geofence import FenceCircle, Geofence, RallyPoint
    from mission.plan import MissionPlan

    src = tmp_path / "fenced.plan"
    mission = files.read_mission_file(_wpl_file(tmp_path)).mission
    plan = MissionPlan(
        mission=mission,
        fence=Geofence(circles=(FenceCircle(-35.362, 149.165, 80.0, inclusion=False),)),
        rally=(RallyPoint(-35.361, 149.161, 60.0),),
    )
    files.write_mission_file(src, plan)
    dst = tmp_path / "out.waypoints"
    assert main(["mission", "convert", str(src), str(dst)]) == 2
    err = capsys.readouterr().err
    assert "--mission-only" in err and "1 circles" in err and not dst.exists()

    assert main(["mission", "convert", str(src), str(dst), "--mission-only"]) == 0
    err = capsys.readouterr().err
    assert "dropped the geofence (0 polygons, 1 circles) and 1 rally points" in err

    def plain(items):  # the `current` flag is not part of a .plan file
        return [replace(i, current=0) for i in items]

    assert plain(files.read_mission_file(dst).mission.items) == plain(mission.items)

    again = tmp_path / "again.plan"  # to a .plan too: the mission alone
    assert main(["mission", "convert", str(src), str(again), "--mission-only"]) == 0
    back = files.read_mission_file(again)
    assert not back.fence and back.rally == () and len(back.mission.items) == 4


def _wpl_file(tmp_path):
    path = tmp_path / "m.waypoints"
    path.write_text(WPL)
    return path

"""``swerve mission`` against ``swerve sitl --autopilot px4`` (a real SITL process, loopback UDP):
PX4 keeps no home item, the files keep home at seq 0. A download writes HOME_POSITION as the
file's seq 0 and the vehicle's items after it; an upload sends the file's mission without its
seq 0, so what comes back is what was meant."""

from __future__ import annotations

import pytest

from companion.cli import main
from mission.files import read_mission_file
from mission.frames import geodetic_to_ned
from mission.scenario import load_builtin
from tests.fdm import sitl_proc

pytestmark = pytest.mark.flight

SCENARIO = load_builtin("empty-leg")
WPL = (
    "QGC WPL 110\n"
    "0\t1\t0\t16\t0\t0\t0\t0\t-19.8700000\t-43.9600000\t850.000000\t1\n"
    "1\t0\t3\t16\t0\t40\t0\t0\t-19.8610000\t-43.9600000\t120.000000\t1\n"
    "2\t0\t3\t16\t0\t40\t0\t0\t-19.8610000\t-43.9500000\t130.000000\t1\n"
    "3\t0\t3\t16\t0\t40\t0\t0\t-19.8700000\t-43.9500000\t140.000000\t1\n"
)


def ne(item):
    n, e, _ = geodetic_to_ned(item.lat_deg, item.lon_deg, 850.0, SCENARIO.origin)
    return round(float(n)), round(float(e))


def test_px4_download_puts_home_at_seq_0_and_upload_drops_it(tmp_path, capsys):
    args = ["empty-leg", "--autopilot", "px4", "--mavlink", "udpin:127.0.0.1:0"]
    with sitl_proc.SitlProcess(*args) as sitl:
        url = f"udpout:127.0.0.1:{sitl.port('udpin')}"
        got = tmp_path / "got.waypoints"
        assert main(["mission", "download", str(got), "--connect", url, "--timeout", "10"]) == 0
        err = capsys.readouterr().err
        assert "downloaded mission: 1 items" in err  # the vehicle's: the one waypoint
        assert "HOME_POSITION written as the file's seq 0" in err
        items = read_mission_file(got).mission.items
        assert len(items) == 2
        assert ne(items[0]) == (0, 0) and items[0].z == pytest.approx(850.0, abs=0.5)  # home
        assert ne(items[1]) == (2500, 0) and items[1].z == pytest.approx(SCENARIO.altitude_m)

        mine = tmp_path / "mine.waypoints"
        mine.write_text(WPL)
        assert main(["mission", "upload", str(mine), "--connect", url, "--timeout", "10"]) == 0
        err = capsys.readouterr().err
        assert "without the file's seq 0 (home)" in err and "uploaded mission: 3 items" in err
        back = tmp_path / "back.waypoints"
        assert main(["mission", "download", str(back), "--connect", url, "--timeout", "10"]) == 0
        assert "downloaded mission: 3 items" in capsys.readouterr().err
        sent = read_mission_file(mine).mission.items
        returned = read_mission_file(back).mission.items
        assert [(i.x, i.y, i.z) for i in returned[1:]] == [(i.x, i.y, i.z) for i in sent[1:]]
        assert ne(returned[0]) == (0, 0)  # home stays the vehicle's

"""Mission files: golden files, round trips, error reporting, atomic writes.

Regenerate the golden files (after an intended format change, review the diff!) with
``.venv/bin/python tests/mission/test_files.py --regen``.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from mission.conventions import FRAME_GLOBAL_RELATIVE_ALT_INT
from mission.files import (
    MissionFileError,
    MissionPlan,
    convert,
    mission_from_scenario,
    read_mission_file,
    waypoints_ne,
    write_mission_file,
)
from mission.frames import GeoOrigin, ned_to_geodetic
from mission.geofence import (
    FenceCircle,
    FencePolygon,
    Geofence,
    RallyPoint,
    deg_to_e7,
    fence_to_mission,
    mission_to_fence,
    mission_to_rally,
    rally_to_mission,
)
from mission.items import Mission, MissionItem
from mission.plan_file import format_plan, parse_plan
from mission.scenario import load_builtin
from mission.waypoints_file import format_waypoints, parse_waypoints

GOLDEN = Path(__file__).parent / "golden"
ORIGIN = GeoOrigin(-19.87, -43.96, 850.0)
NAN = math.nan


def e7(north_m, east_m):
    lat, lon, _ = ned_to_geodetic(north_m, east_m, 0.0, ORIGIN)
    return deg_to_e7(float(lat)), deg_to_e7(float(lon))


def deg(north_m, east_m):
    x, y = e7(north_m, east_m)
    return x / 1e7, y / 1e7


def golden_plan() -> MissionPlan:
    """A 4-waypoint mission with takeoff, speed change, loiter and RTL; fence and rally."""

    def wp(seq, n, e, command=16, **kw):
        x, y = e7(n, e)
        return MissionItem(seq=seq, frame=3, command=command, x=x, y=y, z=120.0, **kw)

    hx, hy = e7(0, 0)
    items = (
        MissionItem(seq=0, frame=0, command=16, current=0, x=hx, y=hy, z=850.0),
        MissionItem(seq=1, frame=3, command=22, param1=15.0, param4=NAN, z=120.0),
        MissionItem(seq=2, frame=2, command=178, param1=0.0, param2=23.0, param3=-1.0),
        wp(3, 1800, 0, param2=50.0, param4=NAN),
        wp(4, 1800, 1600, param2=50.0, param4=NAN),
        wp(5, 3000, 1600, command=19, param1=30.0, param3=100.0, param4=1.0),
        MissionItem(seq=6, frame=2, command=20),
    )
    fence = Geofence(
        polygons=(
            FencePolygon(tuple(deg(n, e) for n, e in [(-500, -800), (3500, -800), (3500, 2400),
                                                      (-500, 2400)]), True),
            FencePolygon(tuple(deg(n, e) for n, e in [(2300, 1520), (2500, 1540), (2500, 1750),
                                                      (2300, 1700)]), False),
        ),
        circles=(FenceCircle(*deg(600, 40), 120.0, False), FenceCircle(*deg(1500, 800), 5000.5)),
    )  # fmt: skip
    rally = (RallyPoint(*deg(900, -300), 100.0), RallyPoint(*deg(2500, 2000), 150.5))
    return MissionPlan(Mission(items), fence, rally, cruise_speed_m_s=23.0, hover_speed_m_s=5.0)


def key(item: MissionItem, *, current=True):
    """A comparable tuple (NaN-safe) of every field."""
    vals = [item.seq, item.frame, item.command, item.autocontinue, item.x, item.y, item.z]
    vals += ["nan" if math.isnan(p) else p for p in
             (item.param1, item.param2, item.param3, item.param4)]  # fmt: skip
    vals.append(item.mission_type)
    if current:
        vals.append(item.current)
    return tuple(vals)


def same_items(a: Mission, b: Mission, *, current=True):
    assert [key(i, current=current) for i in a.items] == [key(i, current=current) for i in b.items]


# ----------------------------------------------------------------------------- golden files


def test_golden_plan_bytes():
    assert format_plan(golden_plan()) == (GOLDEN / "demo.plan").read_text()


def test_golden_waypoints_bytes():
    assert format_waypoints(golden_plan().mission) == (GOLDEN / "demo.waypoints").read_text()


def test_read_golden_plan():
    plan = read_mission_file(GOLDEN / "demo.plan")
    ref = golden_plan()
    same_items(plan.mission, ref.mission)
    assert plan.fence == ref.fence and plan.rally == ref.rally
    assert plan.cruise_speed_m_s == 23.0 and plan.firmware_type == 3 and plan.vehicle_type == 1


def test_read_golden_waypoints():
    plan = read_mission_file(GOLDEN / "demo.waypoints")
    same_items(plan.mission, golden_plan().mission)
    assert not plan.fence and plan.rally == ()


def test_foreign_waypoints_file():
    """Mission Planner style: spaces, comments, CRLF, home with command 0, 8 decimals."""
    plan = read_mission_file(GOLDEN / "foreign.waypoints")
    it = plan.mission.items
    assert len(it) == 4
    assert it[0].command == 16 and it[0].current == 1 and it[0].x == -198700000
    assert it[1].x == -198612345 and it[1].y == -439600001 and it[1].z == 120.5
    assert it[2].command == 178 and it[2].param2 == 23.0 and it[2].frame == 2
    assert it[3].command == 20 and it[3].autocontinue == 1


def test_foreign_plan_file():
    """QGroundControl style: PX4 firmware, a survey ComplexItem, breach return, unknown keys."""
    plan = read_mission_file(GOLDEN / "foreign.plan")
    it = plan.mission.items
    assert plan.firmware_type == 12 and plan.cruise_speed_m_s == 15
    assert [i.command for i in it] == [16, 22, 16, 16, 16, 20]
    assert it[0].x == 473977507 and it[0].z == 488.9 and it[0].frame == 0
    assert math.isnan(it[1].param4) and it[1].z == 50
    assert plan.fence.breach_return == (47.3979, 8.5461, 30.0)
    assert (
        plan.fence.polygons[0].inclusion is True and len(plan.fence.polygons[0].vertices_deg) == 4
    )
    assert plan.rally == (RallyPoint(47.3981, 8.5458, 40.0),)


# ----------------------------------------------------------------------------- round trips


def test_round_trip_through_files(tmp_path):
    ref = golden_plan()
    write_mission_file(tmp_path / "a.plan", ref)
    convert(tmp_path / "a.plan", tmp_path / "b.plan")
    assert (tmp_path / "a.plan").read_bytes() == (tmp_path / "b.plan").read_bytes()
    with pytest.raises(MissionFileError, match="holds only mission items"):
        convert(tmp_path / "a.plan", tmp_path / "c.waypoints")
    assert not (tmp_path / "c.waypoints").exists()
    convert(tmp_path / "a.plan", tmp_path / "c.waypoints", allow_loss=True)
    convert(tmp_path / "c.waypoints", tmp_path / "d.plan")
    back = read_mission_file(tmp_path / "d.plan")
    same_items(back.mission, ref.mission)
    convert(tmp_path / "d.plan", tmp_path / "e.waypoints")
    assert (tmp_path / "e.waypoints").read_text() == (GOLDEN / "demo.waypoints").read_text()


FRAMES = st.sampled_from([0, 2, 3, 6, 10])
PARAM = st.one_of(st.floats(allow_nan=True, allow_infinity=False, width=32), st.just(NAN))


SMALL = st.integers(-1000, 1000)


@st.composite
def missions(draw):
    n = draw(st.integers(1, 12))
    items = []
    for seq in range(n):
        frame = 0 if seq == 0 else draw(FRAMES)
        glob = frame != 2
        items.append(
            MissionItem(
                seq=seq,
                frame=frame,
                command=16 if seq == 0 else draw(st.integers(0, 65535)),
                current=draw(st.integers(0, 1)),
                autocontinue=draw(st.integers(0, 1)),
                param1=draw(PARAM),
                param2=draw(PARAM),
                param3=draw(PARAM),
                param4=draw(PARAM),
                x=draw(st.integers(-900_000_000, 900_000_000) if glob else SMALL),
                y=draw(st.integers(-1_800_000_000, 1_800_000_000) if glob else SMALL),
                z=draw(st.floats(-1e4, 1e5, allow_nan=False)),
            )
        )  # fmt: skip
    return Mission(tuple(items))


@settings(max_examples=60, deadline=None)
@given(missions())
def test_property_round_trip(mission):
    same_items(parse_waypoints(format_waypoints(mission)), mission)
    h = mission.items[0]
    # a lone home at exactly (0, 0, 0) is the placeholder of a fence-only plan
    assume(not (len(mission) == 1 and h.x == 0 and h.y == 0 and h.z == 0))
    plan = parse_plan(format_plan(MissionPlan(mission)))
    expected = Mission(tuple(
        MissionItem(**{**it.__dict__, "current": 0}) if it.seq else
        MissionItem(seq=0, frame=0, command=16, x=it.x, y=it.y, z=it.z) for it in mission.items
    ))  # fmt: skip
    same_items(plan.mission, expected)


def test_fence_and_rally_items_round_trip():
    ref = golden_plan()
    fm = fence_to_mission(ref.fence)
    assert [i.command for i in fm.items] == [5001] * 4 + [5002] * 4 + [5004, 5003]
    assert fm.items[0].param1 == 4 and fm.items[8].param1 == 120.0 and fm.mission_type == 1
    assert mission_to_fence(fm) == ref.fence
    rm = rally_to_mission(ref.rally)
    assert rm.items[1].z == 150.5 and rm.items[0].frame == 3 and rm.mission_type == 2
    assert mission_to_rally(rm) == ref.rally
    with_ret = Geofence(ref.fence.polygons, (), (-19.86, -43.95, 80.0))
    assert mission_to_fence(fence_to_mission(with_ret)) == with_ret


# ----------------------------------------------------------------------------- errors


def _golden_text(name: str) -> str:
    try:
        return (GOLDEN / name).read_text()
    except FileNotFoundError:  # only while regenerating
        return "\n" * 10 if name.endswith(".waypoints") else "{}"


WPL_OK = _golden_text("demo.waypoints").splitlines()


def wpl_with(lineno, text):
    lines = list(WPL_OK)
    lines[lineno - 1] = text
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("text", "where", "reason"),
    [
        ("QGC WPL 100\n", "line 1", "expected the header 'QGC WPL 110'"),
        ("", "line 1", "expected the header"),
        (wpl_with(3, "1\t0\t3\t22\t15\t0"), "line 3", "expected 12 fields"),
        (wpl_with(3, WPL_OK[3]), "line 3", "INDEX is 2, expected 1"),
        (
            wpl_with(3, WPL_OK[2].replace("\t22\t", "\tTAKEOFF\t")),
            "line 3",
            "COMMAND must be an integer",
        ),
        (wpl_with(4, WPL_OK[3].replace("\t23\t", "\tfast\t")), "line 4", "PARAM2 must be a number"),
        (wpl_with(5, WPL_OK[4].replace("-19.", "-99.")), "line 5", "X/LATITUDE must be within ±90"),
        (
            wpl_with(4, WPL_OK[3].replace("\t0\t0\t0\t1", "\t0.5\t0\t0\t1")),
            "line 4",
            "must be an integer for a non-global frame",
        ),
        (
            wpl_with(5, WPL_OK[4].replace("\t120\t", "\tnan\t")),
            "line 5",
            "Z/ALTITUDE must be finite",
        ),
    ],
)
def test_waypoints_errors(tmp_path, text, where, reason):
    p = tmp_path / "bad.waypoints"
    p.write_text(text)
    with pytest.raises(MissionFileError) as err:
        read_mission_file(p)
    assert err.value.where == where
    assert str(err.value).startswith(f"{p}: {where}: ")
    assert reason in str(err.value)


PLAN_OK = _golden_text("demo.plan")


def plan_edit(edit):
    import json

    doc = json.loads(PLAN_OK)
    try:
        edit(doc)
    except (KeyError, IndexError):  # only while regenerating
        pass
    return json.dumps(doc)


def _set(path, value):
    def edit(doc):
        node = doc
        for k in path[:-1]:
            node = node[k]
        if value is DELETE:
            del node[path[-1]]
        else:
            node[path[-1]] = value

    return plan_edit(edit)


DELETE = object()


@pytest.mark.parametrize(
    ("text", "where", "reason"),
    [
        ('{"fileType": "Plan",\n "version": 1,,}', "line 2, column 15", "invalid JSON"),
        ("[1, 2]", "(top level)", "must be a JSON object"),
        (_set(["fileType"], "Mission"), "fileType", "must be 'Plan'"),
        (_set(["version"], 2), "version", "unsupported version 2"),
        (_set(["mission", "version"], 3), "mission.version", "unsupported version 3"),
        (
            _set(["mission", "plannedHomePosition"], [1, 2]),
            "mission.plannedHomePosition",
            "[lat, lon, alt]",
        ),
        (_set(["mission", "items", 1, "params"], [0] * 6), "mission.items[1].params", "7 values"),
        (
            _set(["mission", "items", 2, "params", 4], "x"),
            "mission.items[2].params[4]",
            "must be a number or null",
        ),
        (
            _set(["mission", "items", 2, "params", 4], 95.0),
            "mission.items[2].params[4]",
            "within ±90",
        ),
        (
            _set(["mission", "items", 3, "frame"], DELETE),
            "mission.items[3].frame",
            "required key missing",
        ),
        (
            _set(["mission", "items", 3, "command"], 1.5),
            "mission.items[3].command",
            "must be an integer",
        ),
        (
            _set(["mission", "items", 3, "autoContinue"], 1),
            "mission.items[3].autoContinue",
            "true or false",
        ),
        (
            _set(["mission", "items", 0, "type"], "Foo"),
            "mission.items[0].type",
            "'SimpleItem' or 'ComplexItem'",
        ),
        (_set(["mission", "items", 0, "type"], "ComplexItem"), "mission.items[0]", "unsupported"),
        (_set(["mission", "items"], DELETE), "mission.items", "required key missing"),
        (
            _set(["geoFence", "polygons", 0, "polygon"], [[0, 0], [1, 1]]),
            "geoFence.polygons[0].polygon",
            "at least 3",
        ),
        (
            _set(["geoFence", "circles", 0, "circle", "radius"], -3),
            "geoFence.circles[0].circle.radius",
            "> 0",
        ),
        (_set(["geoFence", "version"], 1), "geoFence.version", "unsupported version 1"),
        (_set(["rallyPoints", "points", 1], [1, 2]), "rallyPoints.points[1]", "[lat, lon, alt]"),
    ],
)
def test_plan_errors(tmp_path, text, where, reason):
    p = tmp_path / "bad.plan"
    p.write_text(text)
    with pytest.raises(MissionFileError) as err:
        read_mission_file(p)
    assert err.value.where == where, str(err.value)
    assert str(err.value).startswith(f"{p}: {where}: ")
    assert reason in str(err.value)


def test_nothing_written_on_error(tmp_path):
    out = tmp_path / "out.plan"
    out.write_text("previous contents\n")
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\n")
    with pytest.raises(MissionFileError, match="line 2"):
        convert(bad, out)
    assert out.read_text() == "previous contents\n"
    with pytest.raises(MissionFileError, match="unsupported suffix '.kml'"):
        convert(GOLDEN / "demo.plan", tmp_path / "x.kml")
    with pytest.raises(MissionFileError, match="holds only mission items"):
        write_mission_file(tmp_path / "x.waypoints", golden_plan())
    assert out.read_text() == "previous contents\n"
    with pytest.raises(MissionFileError, match="cannot read"):
        read_mission_file(tmp_path / "missing.plan")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.waypoints", "out.plan"]


def test_fence_only_plan(tmp_path):
    ref = golden_plan()
    fence_only = MissionPlan(fence=ref.fence, rally=ref.rally)
    write_mission_file(tmp_path / "f.plan", fence_only)
    back = read_mission_file(tmp_path / "f.plan")
    assert len(back.mission) == 0 and back.fence == ref.fence and back.rally == ref.rally
    empty = read_mission_file(write_text(tmp_path / "e.plan", format_plan(MissionPlan())))
    assert len(empty.mission) == 0


def write_text(path, text):
    path.write_text(text)
    return path


def test_plan_needs_a_home_item():
    takeoff_first = Mission((MissionItem(seq=0, frame=3, command=22, z=30.0),))
    with pytest.raises(MissionFileError, match="must be the home"):
        format_plan(MissionPlan(takeoff_first))


# ----------------------------------------------------------------------------- scenarios


def test_scenario_mission_round_trip(tmp_path):
    sc = load_builtin("demo")
    mission = mission_from_scenario(sc)
    assert len(mission) == 4 and mission.items[1].z == 120
    assert mission.items[1].frame == FRAME_GLOBAL_RELATIVE_ALT_INT  # above home, as served
    assert mission.items[1].param2 == 50
    route = np.array(waypoints_ne(MissionPlan(mission), sc.origin))
    np.testing.assert_allclose(route, sc.waypoints_ne(), atol=0.02)
    # and a scenario that points at the mission as a .plan file
    write_mission_file(tmp_path / "route.plan", MissionPlan(mission))
    text = (
        Path(sc.path).read_text().replace("mission:\n", "mission_file: route.plan\nold_mission:\n")
    )
    lines = [ln for ln in text.splitlines() if not ln.startswith(("old_mission:", "  - {north_m"))]
    (tmp_path / "s.yaml").write_text("\n".join(lines) + "\n")
    from mission.scenario import ScenarioError, load_scenario

    sc2 = load_scenario(tmp_path / "s.yaml")
    np.testing.assert_allclose(sc2.waypoints_ne(), sc.waypoints_ne(), atol=0.02)
    (tmp_path / "route.plan").write_text("{}")
    with pytest.raises(ScenarioError) as err:
        load_scenario(tmp_path / "s.yaml")
    assert err.value.field == "mission_file" and "fileType" in str(err.value)


def regen() -> None:
    plan = golden_plan()
    (GOLDEN / "demo.plan").write_text(format_plan(plan))
    (GOLDEN / "demo.waypoints").write_text(format_waypoints(plan.mission))


if __name__ == "__main__" and "--regen" in sys.argv:
    regen()

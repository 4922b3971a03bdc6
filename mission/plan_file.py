"""QGroundControl ``.plan`` files (JSON): mission, geofence and rally points.

Layout (plan ``version`` 1; sections as QGroundControl writes them)::

    {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
     "mission": {"version": 2, "firmwareType": 3, "vehicleType": 1, "cruiseSpeed": ..,
                 "hoverSpeed": .., "plannedHomePosition": [lat, lon, alt_amsl],
                 "items": [{"type": "SimpleItem", "command": .., "frame": .., "params": [7],
                            "autoContinue": true, "doJumpId": n, "AMSLAltAboveTerrain": null,
                            "Altitude": .., "AltitudeMode": ..}, ...]},
     "geoFence": {"version": 2, "polygons": [{"inclusion": bool, "polygon": [[lat, lon], ...],
                  "version": 1}], "circles": [{"circle": {"center": [lat, lon], "radius": r},
                  "inclusion": bool, "version": 1}], "breachReturn": [lat, lon, alt]?},
     "rallyPoints": {"version": 2, "points": [[lat, lon, alt], ...]}}

Mapping to MAVLink items: ``plannedHomePosition`` is seq 0 (NAV_WAYPOINT, MAV_FRAME_GLOBAL,
params 0), each SimpleItem the next seq; ``params`` are param1-4, x/lat, y/lon, z (``null`` =
NaN for param1-4, 0 for x/y/z); x/y are degrees in global frames (degE7 = round(deg * 1e7))
and the raw integer otherwise. ``current`` is not stored in a .plan: read as 0. A plan
without mission items is written with ``plannedHomePosition`` [0, 0, 0] (QGroundControl
requires the key), and a plan with no items and that home reads as an empty mission. A
``ComplexItem`` (survey, corridor scan) reads as its ``TransectStyleComplexItem.Items``;
writing always emits SimpleItems. ``Altitude``/``AltitudeMode`` are written for items in a
global frame (AltitudeMode 1 relative, 2 AMSL, 4 terrain frame) and ignored on read
(``params[6]`` is the authority, as for MAVSDK). Unknown keys are ignored; known keys are
type-checked. Errors: :class:`mission.plan.MissionFileError` naming the file, the JSON path
(``mission.items[3].params[4]``) and the reason. Stateless.
"""

from __future__ import annotations

import json
import math
from typing import Any

from mission.conventions import GLOBAL_FRAMES
from mission.geofence import FenceCircle, FencePolygon, Geofence, RallyPoint
from mission.items import Mission, MissionItem
from mission.plan import MissionFileError, MissionPlan

__all__ = ["parse_plan", "format_plan"]

_ALT_MODE = {3: 1, 6: 1, 0: 2, 5: 2, 10: 4, 11: 4}
HOME_FRAME = 0  # MAV_FRAME_GLOBAL (AMSL), as ArduPilot reports home
NAV_WAYPOINT = 16


class _P:
    def __init__(self, display: str) -> None:
        self.display = display

    def fail(self, where: str, reason: str) -> MissionFileError:
        return MissionFileError(self.display, where or "(top level)", reason)

    def obj(self, v: Any, where: str) -> dict:
        if not isinstance(v, dict):
            raise self.fail(where, f"must be a JSON object, got {_tn(v)}")
        return v

    def arr(self, v: Any, where: str) -> list:
        if not isinstance(v, list):
            raise self.fail(where, f"must be a JSON array, got {_tn(v)}")
        return v

    def req(self, d: dict, key: str, where: str) -> Any:
        if key not in d:
            raise self.fail(_j(where, key), "required key missing")
        return d[key]

    def integer(self, v: Any, where: str, lo: int | None = None, hi: int | None = None) -> int:
        if isinstance(v, bool) or not isinstance(v, int | float) or v != v or v != int(v):
            raise self.fail(where, f"must be an integer, got {v!r}")
        iv = int(v)
        if (lo is not None and iv < lo) or (hi is not None and iv > hi):
            raise self.fail(where, f"must be in [{lo}, {hi}], got {iv}")
        return iv

    def number(self, v: Any, where: str, *, null: float | None = None) -> float:
        if v is None and null is not None:
            return null
        if isinstance(v, bool) or not isinstance(v, int | float):
            allowed = "a number or null" if null is not None else "a number"
            raise self.fail(where, f"must be {allowed}, got {v!r}")
        return float(v)

    def boolean(self, v: Any, where: str) -> bool:
        if not isinstance(v, bool):
            raise self.fail(where, f"must be true or false, got {v!r}")
        return v

    def version(self, d: dict, where: str, expected: int) -> None:
        v = self.req(d, "version", where)
        if isinstance(v, bool) or v != expected:
            raise self.fail(
                _j(where, "version"), f"unsupported version {v!r} (expected {expected})"
            )

    def latlon(self, v: Any, where: str, n: int = 2) -> list[float]:
        a = self.arr(v, where)
        if len(a) != n:
            names = "[lat, lon]" if n == 2 else "[lat, lon, alt]"
            raise self.fail(where, f"must be {names}, got {len(a)} values")
        out = [self.number(x, f"{where}[{k}]") for k, x in enumerate(a)]
        if not all(math.isfinite(x) for x in out):
            raise self.fail(where, "must be finite")
        if abs(out[0]) > 90 or abs(out[1]) > 180:
            raise self.fail(where, f"latitude/longitude out of range: {out[:2]}")
        return out


def _tn(v: Any) -> str:
    return "null" if v is None else type(v).__name__


def _j(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _e7(p: _P, deg: float, where: str, limit: float) -> int:
    if not math.isfinite(deg) or abs(deg) > limit:
        raise p.fail(where, f"must be a finite latitude/longitude within ±{limit:g}, got {deg}")
    v = deg * 1e7
    return int(math.floor(abs(v) + 0.5)) * (1 if v >= 0 else -1)


def _simple_item(p: _P, d: dict, where: str, seq: int) -> MissionItem:
    command = p.integer(p.req(d, "command", where), _j(where, "command"), 0, 0xFFFF)
    frame = p.integer(p.req(d, "frame", where), _j(where, "frame"), 0, 255)
    autocontinue = p.boolean(p.req(d, "autoContinue", where), _j(where, "autoContinue"))
    if "doJumpId" in d:
        p.integer(d["doJumpId"], _j(where, "doJumpId"))
    params = p.arr(p.req(d, "params", where), _j(where, "params"))
    pw = _j(where, "params")
    if len(params) != 7:
        raise p.fail(pw, f"must have 7 values, got {len(params)}")
    pr = [p.number(params[k], f"{pw}[{k}]", null=math.nan) for k in range(4)]
    xs = [p.number(params[k], f"{pw}[{k}]", null=0.0) for k in (4, 5)]
    z = p.number(params[6], f"{pw}[6]", null=0.0)
    if not math.isfinite(z):
        raise p.fail(f"{pw}[6]", f"altitude must be finite, got {z}")
    if frame in GLOBAL_FRAMES:
        x = _e7(p, xs[0], f"{pw}[4]", 90.0)
        y = _e7(p, xs[1], f"{pw}[5]", 180.0)
    else:
        x, y = (
            p.integer(v, f"{pw}[{k}]", -(2**31), 2**31 - 1) for k, v in zip((4, 5), xs, strict=True)
        )
    return MissionItem(
        seq=seq,
        frame=frame,
        command=command,
        current=0,
        autocontinue=1 if autocontinue else 0,
        param1=pr[0],
        param2=pr[1],
        param3=pr[2],
        param4=pr[3],
        x=x,
        y=y,
        z=z,
    )


def _mission(p: _P, m: dict) -> tuple[Mission, dict]:
    p.version(m, "mission", 2)
    meta: dict[str, Any] = {}
    meta["firmware_type"] = p.integer(
        p.req(m, "firmwareType", "mission"), "mission.firmwareType", 0, 255
    )
    if "vehicleType" in m:
        meta["vehicle_type"] = p.integer(m["vehicleType"], "mission.vehicleType", 0, 255)
    for key, name in (("cruiseSpeed", "cruise_speed_m_s"), ("hoverSpeed", "hover_speed_m_s")):
        if key in m and m[key] is not None:
            meta[name] = p.number(m[key], f"mission.{key}")
    home = p.latlon(p.req(m, "plannedHomePosition", "mission"), "mission.plannedHomePosition", 3)
    items = [
        MissionItem(
            seq=0,
            frame=HOME_FRAME,
            command=NAV_WAYPOINT,
            current=0,
            autocontinue=1,
            x=_e7(p, home[0], "mission.plannedHomePosition[0]", 90.0),
            y=_e7(p, home[1], "mission.plannedHomePosition[1]", 180.0),
            z=home[2],
        )
    ]
    for i, raw in enumerate(p.arr(p.req(m, "items", "mission"), "mission.items")):
        w = f"mission.items[{i}]"
        d = p.obj(raw, w)
        kind = p.req(d, "type", w)
        if kind == "SimpleItem":
            items.append(_simple_item(p, d, w, len(items)))
        elif kind == "ComplexItem":
            ts = d.get("TransectStyleComplexItem")
            if not isinstance(ts, dict) or not isinstance(ts.get("Items"), list):
                ctype = d.get("complexItemType", "?")
                raise p.fail(
                    w, f"ComplexItem {ctype!r} without TransectStyleComplexItem.Items unsupported"
                )
            for k, sub in enumerate(ts["Items"]):
                sw = f"{w}.TransectStyleComplexItem.Items[{k}]"
                items.append(_simple_item(p, p.obj(sub, sw), sw, len(items)))
        else:
            raise p.fail(_j(w, "type"), f"must be 'SimpleItem' or 'ComplexItem', got {kind!r}")
    if len(items) == 1 and home == [0.0, 0.0, 0.0]:
        items = []  # the placeholder home of a fence/rally-only plan (see format_plan)
    return Mission(tuple(items)), meta


def _fence(p: _P, g: dict) -> Geofence:
    p.version(g, "geoFence", 2)
    polys = []
    for i, raw in enumerate(p.arr(g.get("polygons", []), "geoFence.polygons")):
        w = f"geoFence.polygons[{i}]"
        d = p.obj(raw, w)
        inc = p.boolean(d.get("inclusion", True), _j(w, "inclusion"))
        pts = p.arr(p.req(d, "polygon", w), _j(w, "polygon"))
        if len(pts) < 3:
            raise p.fail(_j(w, "polygon"), f"needs at least 3 vertices, got {len(pts)}")
        verts = tuple(tuple(p.latlon(v, f"{w}.polygon[{k}]")) for k, v in enumerate(pts))
        polys.append(FencePolygon(verts, inc))  # type: ignore[arg-type]
    circles = []
    for i, raw in enumerate(p.arr(g.get("circles", []), "geoFence.circles")):
        w = f"geoFence.circles[{i}]"
        d = p.obj(raw, w)
        inc = p.boolean(d.get("inclusion", True), _j(w, "inclusion"))
        c = p.obj(p.req(d, "circle", w), _j(w, "circle"))
        lat, lon = p.latlon(p.req(c, "center", _j(w, "circle")), f"{w}.circle.center")
        r = p.number(p.req(c, "radius", _j(w, "circle")), f"{w}.circle.radius")
        if not (math.isfinite(r) and r > 0):
            raise p.fail(f"{w}.circle.radius", f"must be > 0, got {r}")
        circles.append(FenceCircle(lat, lon, r, inc))
    ret = None
    if g.get("breachReturn") is not None:
        ret = tuple(p.latlon(g["breachReturn"], "geoFence.breachReturn", 3))
    return Geofence(tuple(polys), tuple(circles), ret)  # type: ignore[arg-type]


def _rally(p: _P, r: dict) -> tuple[RallyPoint, ...]:
    p.version(r, "rallyPoints", 2)
    pts = p.arr(r.get("points", []), "rallyPoints.points")
    return tuple(RallyPoint(*p.latlon(v, f"rallyPoints.points[{k}]", 3)) for k, v in enumerate(pts))


def parse_plan(text: str, display: str = "<plan>") -> MissionPlan:
    """Parse ``.plan`` JSON text into a :class:`MissionPlan`."""
    p = _P(display)
    try:
        root = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(
            display, f"line {exc.lineno}, column {exc.colno}", f"invalid JSON: {exc.msg}"
        ) from exc
    root = p.obj(root, "")
    if root.get("fileType") != "Plan":
        raise p.fail("fileType", f"must be 'Plan', got {root.get('fileType')!r}")
    p.version(root, "", 1)
    mission, meta = _mission(p, p.obj(p.req(root, "mission", ""), "mission"))
    fence = Geofence()
    if root.get("geoFence") is not None:
        fence = _fence(p, p.obj(root["geoFence"], "geoFence"))
    rally: tuple[RallyPoint, ...] = ()
    if root.get("rallyPoints") is not None:
        rally = _rally(p, p.obj(root["rallyPoints"], "rallyPoints"))
    gs = root.get("groundStation", "QGroundControl")
    if not isinstance(gs, str):
        raise p.fail("groundStation", f"must be a string, got {_tn(gs)}")
    return MissionPlan(mission=mission, fence=fence, rally=rally, ground_station=gs, **meta)


def _jnum(v: float) -> float | int | None:
    v = float(v)
    if not math.isfinite(v):
        return None
    return int(v) if v == int(v) and abs(v) < 1e15 else v


def _deg(e7: int) -> float | int:
    return _jnum(e7 / 1e7)  # type: ignore[return-value]


def format_plan(plan: MissionPlan, display: str = "<plan>") -> str:
    """``.plan`` JSON text (4-space indent, sorted keys, as QGroundControl writes)."""
    items = plan.mission.items
    if not items:  # a fence/rally-only plan: QGroundControl still wants a home position
        items = (MissionItem(seq=0, frame=HOME_FRAME, command=NAV_WAYPOINT),)
    home = items[0]
    if home.command != NAV_WAYPOINT or home.frame not in GLOBAL_FRAMES:
        raise MissionFileError(
            display,
            "mission.plannedHomePosition",
            f"mission item 0 must be the home (NAV_WAYPOINT in a global frame), got command "
            f"{home.command} frame {home.frame}",
        )
    out_items = []
    for it in items[1:]:
        glob = it.frame in GLOBAL_FRAMES
        params = [_jnum(it.param1), _jnum(it.param2), _jnum(it.param3), _jnum(it.param4)]
        params += [_deg(it.x), _deg(it.y)] if glob else [it.x, it.y]
        params.append(_jnum(it.z))
        d: dict[str, Any] = {
            "autoContinue": bool(it.autocontinue),
            "command": it.command,
            "doJumpId": it.seq,
            "frame": it.frame,
            "params": params,
            "type": "SimpleItem",
        }
        if glob:
            d["AMSLAltAboveTerrain"] = None
            d["Altitude"] = _jnum(it.z)
            d["AltitudeMode"] = _ALT_MODE[it.frame]
        out_items.append(d)
    fence: dict[str, Any] = {
        "circles": [
            {
                "circle": {"center": [c.lat_deg, c.lon_deg], "radius": _jnum(c.radius_m)},
                "inclusion": c.inclusion,
                "version": 1,
            }
            for c in plan.fence.circles
        ],
        "polygons": [
            {
                "inclusion": poly.inclusion,
                "polygon": [[lat, lon] for lat, lon in poly.vertices_deg],
                "version": 1,
            }
            for poly in plan.fence.polygons
        ],
        "version": 2,
    }
    if plan.fence.breach_return is not None:
        fence["breachReturn"] = list(plan.fence.breach_return)
    doc = {
        "fileType": "Plan",
        "geoFence": fence,
        "groundStation": plan.ground_station,
        "mission": {
            "cruiseSpeed": _jnum(plan.cruise_speed_m_s),
            "firmwareType": plan.firmware_type,
            "hoverSpeed": _jnum(plan.hover_speed_m_s),
            "items": out_items,
            "plannedHomePosition": [_deg(home.x), _deg(home.y), _jnum(home.z)],
            "vehicleType": plan.vehicle_type,
            "version": 2,
        },
        "rallyPoints": {
            "points": [[r.lat_deg, r.lon_deg, _jnum(r.alt_m)] for r in plan.rally],
            "version": 2,
        },
        "version": 1,
    }
    return json.dumps(doc, indent=4, sort_keys=True, allow_nan=False) + "\n"

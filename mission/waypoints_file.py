"""QGC WPL 110 ``.waypoints`` files (Mission Planner, MAVProxy, QGroundControl, MAVSDK).

Format (text, one item per line)::

    QGC WPL 110
    <INDEX>\\t<CURRENT_WP>\\t<COORD_FRAME>\\t<COMMAND>\\t<P1>\\t<P2>\\t<P3>\\t<P4>\\t<X/LAT>\\t<Y/LON>\\t<Z>\\t<AUTOCONTINUE>

Line 1 is the header; the item on the next line (INDEX 0) is the home position (ArduPilot
keeps seq 0 as home). X/Y are latitude/longitude in degrees for global frames (see
:data:`mission.conventions.GLOBAL_FRAMES`) and the raw integer param5/param6 otherwise.

Reading (:func:`parse_waypoints`): fields split on any whitespace (tabs are written); blank
lines and ``#`` comment lines are skipped; INDEX must count 0, 1, 2, ...; a home line with
command 0 (some Mission Planner versions) reads as NAV_WAYPOINT (16). Writing
(:func:`format_waypoints`): tabs, ``\\n`` line ends, latitude/longitude as the exact decimal
of the degE7 integer (7 decimals), other numbers in the shortest form that reads back to the
same float (``nan`` for NaN). Errors: :class:`mission.plan.MissionFileError` naming the file,
the 1-based line and the reason. Stateless.
"""

from __future__ import annotations

import math

from mission.conventions import GLOBAL_FRAMES
from mission.items import Mission, MissionItem
from mission.plan import MissionFileError

__all__ = ["WPL_HEADER", "parse_waypoints", "format_waypoints"]

WPL_HEADER = "QGC WPL 110"
_FIELDS = (
    "INDEX",
    "CURRENT_WP",
    "COORD_FRAME",
    "COMMAND",
    "PARAM1",
    "PARAM2",
    "PARAM3",
    "PARAM4",
    "X/LATITUDE",
    "Y/LONGITUDE",
    "Z/ALTITUDE",
    "AUTOCONTINUE",
)


def _int(text: str, name: str, lo: int, hi: int, err) -> int:
    try:
        v = int(text)
    except ValueError:
        raise err(f"{name} must be an integer, got {text!r}") from None
    if not lo <= v <= hi:
        raise err(f"{name} must be in [{lo}, {hi}], got {v}")
    return v


def _float(text: str, name: str, err, finite: bool = False) -> float:
    try:
        v = float(text)
    except ValueError:
        raise err(f"{name} must be a number, got {text!r}") from None
    if finite and not math.isfinite(v):
        raise err(f"{name} must be finite, got {text!r}")
    return v


def _degrees_to_e7(text: str, name: str, limit: float, err) -> int:
    v = _float(text, name, err, finite=True)
    if abs(v) > limit:
        raise err(f"{name} must be within ±{limit:g} degrees, got {v}")
    x = v * 1e7
    return int(math.floor(abs(x) + 0.5)) * (1 if x >= 0 else -1)


def _raw_int(text: str, name: str, err) -> int:
    v = _float(text, name, err, finite=True)
    if v != int(v):
        raise err(f"{name} must be an integer for a non-global frame, got {text!r}")
    iv = int(v)
    if not -(2**31) <= iv < 2**31:
        raise err(f"{name} does not fit an int32: {text!r}")
    return iv


def parse_waypoints(text: str, display: str = "<waypoints>") -> Mission:
    """Parse QGC WPL 110 text into a MISSION-type :class:`Mission` (seq 0 = home)."""
    lines = text.splitlines()
    first = lines[0].lstrip("\ufeff").strip() if lines else ""
    if first != WPL_HEADER:
        raise MissionFileError(
            display, "line 1", f"expected the header {WPL_HEADER!r}, got {first[:40]!r}"
        )
    items: list[MissionItem] = []
    for lineno, raw in enumerate(lines[1:], start=2):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue

        def err(reason: str, _n: int = lineno) -> MissionFileError:
            return MissionFileError(display, f"line {_n}", reason)

        f = line.split()
        if len(f) != len(_FIELDS):
            raise err(f"expected {len(_FIELDS)} fields (INDEX ... AUTOCONTINUE), got {len(f)}")
        seq = _int(f[0], "INDEX", 0, 0xFFFF, err)
        if seq != len(items):
            raise err(f"INDEX is {seq}, expected {len(items)} (items must be numbered 0, 1, ...)")
        current = _int(f[1], "CURRENT_WP", 0, 255, err)
        frame = _int(f[2], "COORD_FRAME", 0, 255, err)
        command = _int(f[3], "COMMAND", 0, 0xFFFF, err)
        if seq == 0 and command == 0:
            command = 16  # Mission Planner's home line
        params = [_float(f[4 + k], _FIELDS[4 + k], err) for k in range(4)]
        if frame in GLOBAL_FRAMES:
            x = _degrees_to_e7(f[8], "X/LATITUDE", 90.0, err)
            y = _degrees_to_e7(f[9], "Y/LONGITUDE", 180.0, err)
        else:
            x = _raw_int(f[8], "X/LATITUDE", err)
            y = _raw_int(f[9], "Y/LONGITUDE", err)
        z = _float(f[10], "Z/ALTITUDE", err, finite=True)
        autocontinue = _int(f[11], "AUTOCONTINUE", 0, 255, err)
        items.append(
            MissionItem(
                seq=seq,
                frame=frame,
                command=command,
                current=current,
                autocontinue=autocontinue,
                param1=params[0],
                param2=params[1],
                param3=params[2],
                param4=params[3],
                x=x,
                y=y,
                z=z,
            )
        )
    return Mission(tuple(items))


def _num(v: float) -> str:
    v = float(v)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(v)


def _e7(v: int) -> str:
    sign = "-" if v < 0 else ""
    a = abs(int(v))
    return f"{sign}{a // 10**7}.{a % 10**7:07d}"


def format_waypoints(mission: Mission) -> str:
    """QGC WPL 110 text of a MISSION-type mission (seq 0 = home), ``\\n`` line ends."""
    out = [WPL_HEADER]
    for it in mission.items:
        if it.frame in GLOBAL_FRAMES:
            x, y = _e7(it.x), _e7(it.y)
        else:
            x, y = str(it.x), str(it.y)
        fields = [
            str(it.seq),
            str(it.current),
            str(it.frame),
            str(it.command),
            _num(it.param1),
            _num(it.param2),
            _num(it.param3),
            _num(it.param4),
            x,
            y,
            _num(it.z),
            str(it.autocontinue),
        ]
        out.append("\t".join(fields))
    return "\n".join(out) + "\n"

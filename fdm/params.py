"""The emulator's small, honest parameter set and the MAVLink parameter protocol.

Inputs: PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET messages (decoded pymavlink
objects). Outputs: PARAM_VALUE messages to send back (the caller owns the link). State: the
current value of every parameter. No time, no sockets.

Every parameter listed here changes the emulator's behaviour (the autopilot reads them each
control step through :meth:`ParamStore.get`); there are no decorative entries. Names and units
follow ArduPlane 4.5+ (``AIRSPEED_CRUISE`` in m/s, ``ROLL_LIMIT_DEG`` in degrees,
``RTL_ALTITUDE`` in metres above home).

Refusals follow the protocol's convention: a PARAM_SET with an unknown name is ignored (no
reply), one with a NaN/inf or out-of-range value (or, for a parameter with a list of allowed
values, one not in it) is refused by answering with the unchanged current value, so a client
sees that the write did not take. Refusals are counted.

Personalities (:mod:`fdm.px4`): a store can carry *aliases* (the name the shared flight code
asks for -> the autopilot's own name, e.g. ``WP_LOITER_RAD`` -> PX4's ``NAV_LOITER_RAD``), so
the same control code reads PX4-named parameters; only the autopilot's names are on the wire.
``bytewise=True`` encodes integer parameters as PX4 does on the wire
(MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE: the int32's four bytes in ``param_value``)
instead of ArduPilot's float cast.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["ParamSpec", "ParamStore", "DEFAULT_PARAMS"]

REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
INT8 = mavlink.MAV_PARAM_TYPE_INT8
INT16 = mavlink.MAV_PARAM_TYPE_INT16
INT32 = mavlink.MAV_PARAM_TYPE_INT32


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (<= 16 chars), default, MAV_PARAM_TYPE, allowed range, meaning;
    ``allowed``: the only values accepted (an enumeration of which only some are emulated),
    None for any value in the range."""

    name: str
    default: float
    param_type: int
    minimum: float
    maximum: float
    description: str
    allowed: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not 0 < len(self.name) <= 16:
            raise ValueError(f"ParamSpec.name must be 1-16 characters, got {self.name!r}")
        if not self.minimum <= self.default <= self.maximum:
            raise ValueError(f"ParamSpec {self.name}: default outside [minimum, maximum]")
        if self.allowed is not None and self.default not in self.allowed:
            raise ValueError(f"ParamSpec {self.name}: default not among the allowed values")


DEFAULT_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("SYSID_THISMAV", 1, INT16, 1, 255, "MAVLink system id of this vehicle"),
    ParamSpec("SYSID_MYGCS", 255, INT16, 1, 255, "system id of the GCS whose heartbeat counts"),
    ParamSpec("WP_RADIUS", 90, INT16, 1, 32767, "waypoint acceptance radius, m"),
    ParamSpec("WP_LOITER_RAD", 60, INT16, -32767, 32767, "loiter radius, m (<0: CCW)"),
    ParamSpec("AIRSPEED_CRUISE", 23, REAL32, 5, 100, "cruise airspeed target, m/s"),
    ParamSpec("AIRSPEED_MIN", 16, INT16, 5, 100, "minimum commanded airspeed, m/s"),
    ParamSpec("AIRSPEED_MAX", 32, INT16, 5, 100, "maximum commanded airspeed, m/s"),
    ParamSpec("ROLL_LIMIT_DEG", 45, REAL32, 5, 75, "bank angle limit, deg"),
    ParamSpec("PTCH_LIM_MAX_DEG", 20, REAL32, 1, 60, "maximum pitch demand, deg"),
    ParamSpec("PTCH_LIM_MIN_DEG", -25, REAL32, -60, -1, "minimum pitch demand, deg"),
    ParamSpec("NAVL1_PERIOD", 20, REAL32, 1, 60, "L1 navigation period, s"),
    ParamSpec("RTL_ALTITUDE", 100, REAL32, -1, 10000, "RTL altitude above home, m (-1: keep)"),
    ParamSpec("FS_GCS_ENABL", 0, INT8, 0, 2, "GCS heartbeat-loss failsafe (0 off, 1 on)"),
    ParamSpec("FS_LONG_TIMEOUT", 5, REAL32, 1, 300, "GCS heartbeat-loss timeout, s"),
)


def _param_id_text(param_id: bytes | str) -> str:
    if isinstance(param_id, bytes):
        param_id = param_id.decode("ascii", errors="replace")
    return param_id.split("\x00", 1)[0]


class ParamStore:
    """Parameter values plus the PARAM_* protocol. ``on_change(name, value)`` is called after
    every accepted change (e.g. to apply SYSID_THISMAV to the link)."""

    def __init__(
        self,
        specs: tuple[ParamSpec, ...] = DEFAULT_PARAMS,
        overrides: dict[str, float] | None = None,
        on_change: Callable[[str, float], None] | None = None,
        *,
        aliases: dict[str, str] | None = None,
        bytewise: bool = False,
    ) -> None:
        self._aliases = dict(aliases or {})
        self.bytewise = bool(bytewise)
        self._specs = {spec.name: spec for spec in specs}
        for alias, name in self._aliases.items():
            if name not in self._specs:
                raise ValueError(f"parameter alias {alias} -> {name}: no such parameter")
        self._order = [spec.name for spec in specs]
        self._values = {spec.name: float(spec.default) for spec in specs}
        self._on_change = on_change
        self.refused = 0
        for name, value in (overrides or {}).items():
            if not self.set(name, value):
                raise ValueError(f"parameter override {name}={value!r}: {self._refusal(name)}")

    def __contains__(self, name: str) -> bool:
        return self._aliases.get(name, name) in self._values

    def names(self) -> list[str]:
        return list(self._order)

    def _refusal(self, name: str) -> str:
        spec = self._specs.get(self._aliases.get(name, name))
        if spec is None:
            return "unknown parameter"
        if spec.allowed is not None:
            allowed = ", ".join(f"{v:g}" for v in spec.allowed)
            return f"must be one of {allowed} (the values emulated)"
        return f"must be a number in [{spec.minimum:g}, {spec.maximum:g}]"

    def canonical(self, name: str) -> str:
        """The stored (wire) name for ``name`` or one of its aliases."""
        return self._aliases.get(name, name)

    def get(self, name: str) -> float:
        return self._values[self._aliases.get(name, name)]

    def spec(self, name: str) -> ParamSpec:
        return self._specs[self._aliases.get(name, name)]

    def set(self, name: str, value: float) -> bool:
        """Set one value (by its name or an alias); False (nothing changed) for an unknown
        name, NaN, out of range or not an allowed value."""
        name = self._aliases.get(name, name)
        spec = self._specs.get(name)
        try:
            value = float(value)
        except (TypeError, ValueError):
            return False
        if spec is None or not math.isfinite(value):
            return False
        if spec.param_type != REAL32:
            value = float(round(value))
        if not spec.minimum <= value <= spec.maximum:
            return False
        if spec.allowed is not None and value not in spec.allowed:
            return False
        self._values[name] = value
        if self._on_change is not None:
            self._on_change(name, value)
        return True

    # -- protocol -------------------------------------------------------------------------

    def _wire_value(self, spec: ParamSpec, value: float) -> float:
        if self.bytewise and spec.param_type != REAL32:
            return struct.unpack("<f", struct.pack("<i", int(value)))[0]
        return value

    def _from_wire(self, spec: ParamSpec, value: float) -> float:
        if self.bytewise and spec.param_type != REAL32:
            try:
                return float(struct.unpack("<i", struct.pack("<f", value))[0])
            except (OverflowError, struct.error):
                return math.nan
        return value

    def value_message(self, name: str) -> mavlink.MAVLink_param_value_message:
        spec = self._specs[name]
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"),
            self._wire_value(spec, self._values[name]),
            spec.param_type,
            len(self._order),
            self._order.index(name),
        )

    def handle(self, msg) -> list:
        """Answer one PARAM_* message; returns the PARAM_VALUE messages to send."""
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            return [self.value_message(name) for name in self._order]
        if kind == "PARAM_REQUEST_READ":
            index = int(msg.param_index)
            if index >= 0:
                if index >= len(self._order):
                    self.refused += 1
                    return []
                return [self.value_message(self._order[index])]
            name = _param_id_text(msg.param_id)
            if name not in self._values:
                self.refused += 1
                return []
            return [self.value_message(name)]
        if kind == "PARAM_SET":
            name = _param_id_text(msg.param_id)
            if name not in self._values:
                self.refused += 1
                return []
            if not self.set(name, self._from_wire(self._specs[name], msg.param_value)):
                self.refused += 1
            return [self.value_message(name)]
        return []

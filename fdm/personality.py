"""Autopilot personalities of the SITL: what the vehicle is on MAVLink, over one flight model.

A :class:`Personality` bundles what differs between the emulated autopilots — the parameter
set (names, types, wire encoding, the aliases through which the shared flight code reads
them), the mode-logic class (:class:`fdm.autopilot.Autopilot` or a subclass), the command
handler class, the mission convention (a home item at seq 0 or not), AUTOPILOT_VERSION's
capabilities and version, and the ``--mode`` names — so :class:`fdm.sim.Sitl` builds either
from the same JSBSim aircraft, navigation and control loops. ``ardupilot`` is the ArduPlane
emulator exactly as before; ``px4`` is :mod:`fdm.px4`. Pure data; no state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fdm.params import DEFAULT_PARAMS, ParamSpec

__all__ = ["Personality", "personality", "PERSONALITY_NAMES"]


@dataclass(frozen=True)
class Personality:
    """One autopilot's personality (module docstring)."""

    name: str
    param_specs: tuple[ParamSpec, ...]
    autopilot_class: type
    command_class: type
    home_at_seq0: bool
    capabilities: int
    flight_sw_version: int
    start_modes: dict[str, int]
    param_aliases: dict[str, str] = field(default_factory=dict)
    param_bytewise: bool = False

    def start_mode(self, name: str) -> int:
        """The internal mode for a ``--mode`` name (case-insensitive); ValueError naming the
        choices otherwise."""
        mode = self.start_modes.get(name.upper())
        if mode is None:
            choices = ", ".join(self.start_modes)
            raise ValueError(f"--mode {name!r}: use one of {choices} (autopilot {self.name})")
        return mode


PERSONALITY_NAMES = ("ardupilot", "px4")


def personality(name: str) -> Personality:
    """The personality called ``name`` (``ardupilot`` or ``px4``); ValueError otherwise."""
    if name == "ardupilot":
        from fdm.autopilot import Autopilot
        from fdm.commands import CommandHandler
        from fdm.telemetry import CAPABILITIES, FLIGHT_SW_VERSION, MODE_NUMBERS

        return Personality(
            name="ardupilot",
            param_specs=DEFAULT_PARAMS,
            autopilot_class=Autopilot,
            command_class=CommandHandler,
            home_at_seq0=True,
            capabilities=CAPABILITIES,
            flight_sw_version=FLIGHT_SW_VERSION,
            start_modes=dict(MODE_NUMBERS),
        )
    if name == "px4":
        from fdm import px4

        return Personality(
            name="px4",
            param_specs=px4.PX4_PARAMS,
            autopilot_class=px4.Px4Autopilot,
            command_class=px4.Px4CommandHandler,
            home_at_seq0=False,
            capabilities=px4.CAPABILITIES,
            flight_sw_version=px4.FLIGHT_SW_VERSION,
            start_modes=dict(px4.PX4_START_MODES),
            param_aliases=dict(px4.PX4_PARAM_ALIASES),
            param_bytewise=True,
        )
    raise ValueError(f"unknown autopilot {name!r}: use one of {', '.join(PERSONALITY_NAMES)}")

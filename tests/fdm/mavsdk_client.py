"""MAVSDK as a ground station in the tests: connect over loopback UDP and wait for values.

:func:`ground_station` opens a MAVSDK instance with the GROUND_STATION component type, listens on
``udpin://127.0.0.1:PORT`` and yields the first autopilot it discovers (asserting one is found);
:func:`first` awaits the first value of a MAVSDK stream that satisfies a predicate, with a
timeout. Import it only after ``pytest.importorskip("mavsdk")``.
"""

from __future__ import annotations

import asyncio
from contextlib import asynccontextmanager

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

__all__ = ["first", "ground_station"]


@asynccontextmanager
async def ground_station(port: int, timeout_s: float = 20.0):
    """The first autopilot heard on ``udpin://127.0.0.1:port``, for the ``async with`` body."""
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=timeout_s)
        assert system is not None, "no autopilot discovered"
        yield system


async def first(gen, predicate=lambda _: True, timeout_s: float = 20.0):
    """The first value of the async stream ``gen`` for which ``predicate`` holds."""

    async def inner():
        async for value in gen:
            if predicate(value):
                return value

    return await asyncio.wait_for(inner(), timeout_s)

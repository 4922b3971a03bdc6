"""The vehicle's faults from a scenario's ``faults:`` section, applied by the SITL on sim time.

Inputs: the :class:`mission.scenario_types.FaultsSpec`, the origin, and from the sim: its
endpoints (to wrap), the sim time, the ADS-B reports due, the aircraft state. Outputs: an
impaired endpoint set (same interface as :class:`fdm.endpoint.EndpointSet`), the reports
that survive the dropouts, the position the vehicle believes (GPS glitch), whether an
autopilot reboot is due, and fault events for the truth log. State: the delay queues, a
seeded ``numpy.random.Generator`` (``FaultsSpec.seed``: the same seed and the same sequence of
datagrams give the same losses, delays, duplicates and reorderings), the windows entered
and left, counters (:attr:`VehicleFaults.counters`).

What is the vehicle's (here) and what the companion's (the demo orchestrator,
:mod:`companion.demo.run`: the companion kill and restart):

- Link impairment and blackouts act on **every** MAVLink endpoint of the SITL (the SITL cannot
  tell which link is the companion's; in ``swerve demo`` there is only the companion's).
  From the vehicle: each datagram sent (one message each) is dropped with ``loss``, else
  queued for ``delay_s`` + U(-``jitter_s``, ``jitter_s``) sim seconds (never earlier than the
  datagram before it: jitter alone does not reorder), sent twice with ``duplicate``, and with
  ``reorder`` held back until the next datagram on that link has gone. To the vehicle: each
  message read is impaired the same way and handed to the vehicle when its time comes. A
  blackout drops everything both ways while it lasts (counted as ``blackout_dropped``);
  datagrams queued before it are delivered after it only if their time falls after it.
  Queued outgoing datagrams go out at :meth:`VehicleFaults.tick` (the 60 Hz control step),
  incoming ones at the endpoint poll (30 Hz): delays are quantised to those steps.
- ADS-B dropouts: the SITL emits no ADSB_VEHICLE of that intruder (or of any) in the window.
- GPS glitch: the vehicle's position *estimate* is off by the offset within the window and
  recovers at once at its end. Everything that comes from the estimate sees it: the reported
  GLOBAL_POSITION_INT / GPS_RAW_INT / LOCAL_POSITION_NED and the emulator's own navigation
  (L1, guided loiter, waypoint distances), as in ArduPilot where telemetry and navigation
  share the EKF's output. This is the pessimistic case: ArduPilot's EKF would normally reject
  a 200 m step at its innovation gate and dead-reckon; here it was accepted. The aircraft
  itself (physics, truth log) does not move.
- Autopilot reboot (watchdog-style, in the air): ``time_boot_ms`` restarts at 0; the
  autopilot is silent for :data:`BOOT_SILENCE_S` (no telemetry, nothing read, the control
  surfaces at trim), then comes back armed (ArduPilot restores the armed state after an
  in-flight watchdog reset) in the SITL's boot mode (``--mode``, default AUTO, resuming the
  mission at its current item), with home and the mission kept (they are in storage) and
  every link's stream rates back to their defaults; the guided target is gone.

Truth-log events (``what``): ``fault`` with ``fault`` = ``link_blackout`` /
``adsb_dropout`` / ``gps_glitch`` and ``phase`` = ``start`` / ``end``, or ``fault`` =
``autopilot_reboot`` (phase ``start`` at the reboot, ``end`` when it is back); and at the end
of the run ``fault_counters`` with the link counters.
"""

from __future__ import annotations

import heapq
import math
from collections import Counter
from dataclasses import replace
from itertools import count

import numpy as np

from mission.frames import GeoOrigin, ned_to_geodetic
from mission.scenario_types import FaultsSpec, LinkImpairment, TimeWindow

__all__ = ["BOOT_SILENCE_S", "ImpairedEndpoints", "VehicleFaults"]

#: How long the rebooting autopilot says and reads nothing (sim seconds).
BOOT_SILENCE_S = 2.0


class _Queue:
    """One direction's impairment: a time-ordered queue of (release time, item)."""

    def __init__(self, spec: LinkImpairment, rng: np.random.Generator, counters, prefix: str):
        self.spec = spec
        self.rng = rng
        self.counters = counters
        self.prefix = prefix
        self._heap: list = []
        self._seq = count()
        self._last_release = -math.inf
        self._held: list = []  # items held back behind the next one

    def put(self, now_s: float, item) -> None:
        s = self.spec
        c = self.counters
        c[self.prefix + "sent"] += 1
        if s.loss > 0 and self.rng.random() < s.loss:
            c[self.prefix + "lost"] += 1
            return
        release = now_s + s.delay_s
        if s.jitter_s > 0:
            release += self.rng.uniform(-s.jitter_s, s.jitter_s)
        release = max(release, now_s, self._last_release)
        self._last_release = release
        copies = 1
        if s.duplicate > 0 and self.rng.random() < s.duplicate:
            copies = 2
            c[self.prefix + "duplicated"] += 1
        if s.reorder > 0 and self.rng.random() < s.reorder:
            c[self.prefix + "reordered"] += 1
            self._held.extend([item] * copies)
            return
        for _ in range(copies):
            heapq.heappush(self._heap, (release, next(self._seq), item))
        for held in self._held:  # released just after the datagram that overtook them
            heapq.heappush(self._heap, (release, next(self._seq), held))
        self._held.clear()

    def due(self, now_s: float) -> list:
        out = []
        heap = self._heap
        while heap and heap[0][0] <= now_s + 1e-9:
            out.append(heapq.heappop(heap)[2])
        return out

    def clear(self) -> None:
        self._heap.clear()
        self._held.clear()


class _ImpairedLink:
    """A proxy for one :class:`fdm.endpoint.Link` whose sends go through the outgoing queue."""

    __slots__ = ("inner", "_owner")

    def __init__(self, inner, owner: ImpairedEndpoints) -> None:
        self.inner = inner
        self._owner = owner

    def send(self, data: bytes) -> None:
        self._owner._send(self, data)


class ImpairedEndpoints:
    """An :class:`fdm.endpoint.EndpointSet` behind the link faults (module docstring).
    ``now`` gives the sim time; ``blackout`` tells whether a blackout holds at a time."""

    def __init__(self, inner, faults: VehicleFaults, now) -> None:
        self.inner = inner
        self._faults = faults
        self._now = now
        self._proxies: dict = {}
        self._out: dict = {}  # proxy -> its outgoing _Queue
        spec = faults.spec.link
        self._in = _Queue(spec.to_vehicle, faults.rng, faults.counters, "to_vehicle_")

    def _proxy(self, link) -> _ImpairedLink:
        proxy = self._proxies.get(link)
        if proxy is None:
            proxy = _ImpairedLink(link, self)
            self._proxies[link] = proxy
        return proxy

    def _send(self, proxy: _ImpairedLink, data: bytes) -> None:
        f = self._faults
        now = self._now()
        if f.silent(now):
            return
        if f.blackout(now):
            f.counters["blackout_dropped"] += 1
            return
        queue = self._out.get(proxy)
        if queue is None:
            queue = _Queue(f.spec.link.from_vehicle, f.rng, f.counters, "from_vehicle_")
            self._out[proxy] = queue
        queue.put(now, data)

    def flush(self, now_s: float) -> None:
        """Send the outgoing datagrams whose time has come."""
        for proxy, queue in self._out.items():
            for data in queue.due(now_s):
                proxy.inner.send(data)

    # -- the EndpointSet interface ------------------------------------------------------------
    @property
    def endpoints(self) -> list:
        return self.inner.endpoints

    @property
    def urls(self) -> list[str]:
        return self.inner.urls

    def poll(self) -> list:
        f = self._faults
        now = self._now()
        for link, msg in self.inner.poll():
            if f.silent(now):
                continue
            if f.blackout(now):
                f.counters["blackout_dropped"] += 1
                continue
            self._in.put(now, (self._proxy(link), msg))
        if f.silent(now):
            self._in.clear()
            return []
        return self._in.due(now)

    def broadcast(self, data: bytes) -> None:
        for link in self.links():
            link.send(data)

    def links(self) -> list:
        return [self._proxy(link) for link in self.inner.links()]

    def stats(self):
        return self.inner.stats()

    def close(self) -> None:
        self.inner.close()


class VehicleFaults:
    """The SITL's side of a scenario's faults (module docstring). One per run."""

    def __init__(self, spec: FaultsSpec, origin: GeoOrigin) -> None:
        self.spec = spec
        self.origin = origin
        self.rng = np.random.default_rng(int(spec.seed))
        self.counters: Counter[str] = Counter()
        self.endpoints: ImpairedEndpoints | None = None
        self._reboot_done = False
        self._boot_until_s = -math.inf
        self._open: set = set()  # windows entered and not yet left
        windows: list[tuple[str, TimeWindow, dict]] = []
        windows += [("link_blackout", w, {}) for w in spec.link.blackouts]
        for d in spec.adsb_dropouts:
            windows.append(("adsb_dropout", d.window, {"icao": d.icao}))
        g = spec.gps_glitch
        if g is not None:
            windows.append(("gps_glitch", g.window, {"north_m": g.north_m, "east_m": g.east_m}))
        self._windows = windows

    # -- link ------------------------------------------------------------------------------
    def wrap(self, endpoints, now) -> ImpairedEndpoints:
        """``endpoints`` behind the link faults; ``now()`` is the sim time."""
        self.endpoints = ImpairedEndpoints(endpoints, self, now)
        return self.endpoints

    def blackout(self, t_s: float) -> bool:
        return any(w.contains(t_s) for w in self.spec.link.blackouts)

    def silent(self, t_s: float) -> bool:
        """The autopilot is rebooting: it neither sends nor reads."""
        return t_s < self._boot_until_s

    # -- per control step ------------------------------------------------------------------
    def tick(self, t_s: float) -> list[dict]:
        """Flush due datagrams; the fault events that begin or end at ``t_s`` (dicts with
        ``t_s``, ``fault``, ``phase`` and the fault's fields)."""
        if self.endpoints is not None:
            self.endpoints.flush(t_s)
        events = []
        for i, (kind, w, fields) in enumerate(self._windows):
            if i not in self._open and w.start_s <= t_s < w.end_s:
                self._open.add(i)
                events.append({"t_s": w.start_s, "fault": kind, "phase": "start", **fields})
            elif i in self._open and t_s >= w.end_s:
                self._open.discard(i)
                events.append({"t_s": w.end_s, "fault": kind, "phase": "end", **fields})
        if self._reboot_done and self._boot_until_s <= t_s and self._boot_until_s > -math.inf:
            events.append({"t_s": t_s, "fault": "autopilot_reboot", "phase": "end"})
            self._boot_until_s = -math.inf
        return events

    def reboot_due(self, t_s: float) -> bool:
        """True once, at the first call at or after the reboot time; the silence starts."""
        r = self.spec.autopilot_reboot
        if r is None or self._reboot_done or t_s < r.at_s:
            return False
        self._reboot_done = True
        self._boot_until_s = t_s + BOOT_SILENCE_S
        self.counters["autopilot_reboots"] += 1
        if self.endpoints is not None:
            for queue in self.endpoints._out.values():
                queue.clear()
            self.endpoints._in.clear()
        return True

    # -- ADS-B -----------------------------------------------------------------------------
    def adsb(self, t_s: float, messages: list) -> list:
        """The ADSB_VEHICLE messages no dropout hides at ``t_s``."""
        drops = self.spec.adsb_dropouts
        if not drops or not messages:
            return messages
        out = []
        for msg in messages:
            if any(d.hides(int(msg.ICAO_address), t_s) for d in drops):
                self.counters["adsb_hidden"] += 1
            else:
                out.append(msg)
        return out

    # -- GPS -------------------------------------------------------------------------------
    def perceived(self, state):
        """The vehicle's estimate of ``state``: shifted by the glitch within its window."""
        g = self.spec.gps_glitch
        if g is None or not g.window.contains(state.t_s):
            return state
        north, east = state.north_m + g.north_m, state.east_m + g.east_m
        lat, lon, _ = ned_to_geodetic(north, east, state.down_m, self.origin)
        return replace(state, north_m=north, east_m=east, lat_deg=float(lat), lon_deg=float(lon))

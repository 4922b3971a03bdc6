"""A signed ``swerve fly`` against a signed ``swerve sitl`` (real processes, loopback UDP), with
an attacker sending to the companion's port: unsigned and forged-signature ADSB_VEHICLE reports
never reach the tracker (the planner never sees an intruder, drops counted in the exit record),
a captured signed report replayed is refused, and a forged far-future timestamp on the
vehicle's own stream does not cut the vehicle off."""

from __future__ import annotations

import json
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from companion.logs import read_tlog
from mission.signing import load_key, signature_fields
from mission.truth import read_truth_log
from tests.flight.fly_harness import Flight, wait_for
from tests.security.support import Peer, write_key

pytestmark = [pytest.mark.flight, pytest.mark.slow]

FAKE_UNSIGNED, FAKE_FORGED, GENUINE = 0xBAD001, 0xBAD002, 0x600D01


def _adsb(icao: int, north_deg: float):
    """A report at 120 m above the origin, ``north_deg`` north of it, flying south at 40 m/s
    (head-on to the aircraft for the fakes)."""
    flags = 0x1 | 0x2 | 0x4 | 0x8 | 0x10  # coords, altitude, heading, velocity, callsign
    return M.MAVLink_adsb_vehicle_message(
        icao, int((-19.87 + north_deg) * 1e7), int(-43.96 * 1e7), 0, 970_000, 18000, 4000, 0,
        b"FAKE", 1, 1, flags, 1200,
    )  # fmt: skip


class SignedFlight(Flight):
    """The SITL sends to the companion's ``udpin`` port (so a third party can reach the
    companion there too); both processes get the key file."""

    def __init__(self, workdir, scenario, key_file, speedup=5.0):
        super().__init__(workdir, scenario, speedup=speedup)
        self.key_file = key_file

    def start_signed(self) -> None:
        self.fly = self._spawn(
            ["fly", "--connect", f"udpin:127.0.0.1:{self.port}", "--log-dir", str(self.dir),
             "--scenario", self.scenario, "--takeover", "--heartbeat-timeout", "60",
             "--signing-key", self.key_file],
            "fly",
        )  # fmt: skip
        self.sitl = self._spawn(
            ["sitl", self.scenario, "--mavlink", f"udpout:127.0.0.1:{self.port}",
             "--speedup", str(self.speedup), "--truth", str(self.truth),
             "--signing-key", self.key_file],
            "sitl",
        )  # fmt: skip


def test_signed_companion_ignores_injected_traffic_and_replays(tmp_path):
    key_file = write_key(tmp_path / "key")
    key = load_key(key_file)
    with SignedFlight(tmp_path / "run", "empty-leg", key_file) as f:
        f.start_signed()
        assert wait_for(lambda: "mission from" in f.stderr("fly"), 90.0), f.stderr("fly")
        target = ("127.0.0.1", f.port)
        unsigned = Peer(target, None, sysid=1, compid=1)  # claims to be the autopilot
        forger = Peer(target, None, sysid=1, compid=1, link_id=0)  # the SITL's own stream
        insider = Peer(target, key, sysid=1, compid=1, link_id=9)  # holds the key
        try:
            captured = insider.frame(_adsb(GENUINE, 0.5))  # 55 km north: far out of range
            insider.send_raw(captured)
            t_attack = time.time()
            for _ in range(30):
                unsigned.send(_adsb(FAKE_UNSIGNED, 0.01), signed=False)
                forger.send_raw(forger.forged(_adsb(FAKE_FORGED, 0.01)))
                forger.send_raw(forger.forged(M.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3)))
                insider.send_raw(captured)  # replayed
                time.sleep(0.1)
            time.sleep(3.0)
        finally:
            for peer in (unsigned, forger, insider):
                peer.close()
        f.stop(f.fly)
        records = [json.loads(x) for x in (f.dir / "planner.jsonl").read_text().splitlines()]
    exit_record = records[-1]
    assert exit_record["event"] == "exit"
    link, tracker = exit_record["link"], exit_record["tracker"]
    assert link["signing_unsigned"] >= 30
    assert link["signing_bad_signature"] >= 60
    assert link["signing_replay"] >= 30
    assert link["signing_ok"] > 100 and link.get("link_lost", 0) == 0
    assert tracker.get("accepted", 0) == 1  # the one genuine report, nothing else
    replans = [r for r in records if "intruders" in r]
    assert replans and max(r["intruders"] for r in replans) == 0  # path never disturbed
    tlog = read_tlog(f.tlog)
    icaos = [m.ICAO_address for _, m in tlog if m.get_type() == "ADSB_VEHICLE"]
    assert icaos == [GENUINE]
    # the vehicle's telemetry kept flowing after the forged far-future frames
    gpi_after = [t for t, m in tlog if m.get_type() == "GLOBAL_POSITION_INT" and t > t_attack + 3]
    assert len(gpi_after) > 20
    # what the companion sent was signed; the SITL took its takeover (a signed DO_SET_MODE)
    sent = [m for _, m in tlog if m.get_srcComponent() == 191]
    assert sent and all(signature_fields(bytes(m.get_msgbuf())) for m in sent)
    assert "GUIDED" in list(read_truth_log(f.truth).modes)


def test_companion_without_the_key_gets_no_mission_from_a_signed_vehicle(tmp_path):
    key_file = write_key(tmp_path / "key")
    with SignedFlight(tmp_path / "run", "empty-leg", key_file) as f:
        # no key: it hears the vehicle (signed frames parse), the vehicle drops all it says
        f.fly = f._spawn(
            ["fly", "--connect", f"udpin:127.0.0.1:{f.port}", "--log-dir", str(f.dir),
             "--takeover", "--heartbeat-timeout", "60"],
            "fly",
        )  # fmt: skip
        f.sitl = f._spawn(
            ["sitl", "empty-leg", "--mavlink", f"udpout:127.0.0.1:{f.port}",
             "--speedup", "5", "--truth", str(f.truth), "--signing-key", key_file],
            "sitl",
        )  # fmt: skip
        rc = f.wait_fly(150.0)
        err = f.stderr("fly")
    assert rc == 1, err
    assert "connected to system 1" in err and "mission" in err.splitlines()[-1], err
    assert "GUIDED" not in list(read_truth_log(f.truth).modes)

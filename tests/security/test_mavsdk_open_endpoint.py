"""MAVSDK cannot sign: on a signed ``swerve sitl`` it is connected through an endpoint named in
``--allow-unsigned`` (ArduPilot's USB-channel exception). There it reads the signed telemetry
and its commands are obeyed; the SITL's other endpoint still refuses unsigned commands."""

from __future__ import annotations

import asyncio

import pytest

from mission.truth import read_truth_log
from tests.security.support import Peer, acks, mode_command, write_key

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode  # noqa: E402

from tests.fdm import sitl_proc  # noqa: E402
from tests.fdm.mavsdk_client import ground_station  # noqa: E402

pytestmark = pytest.mark.flight


async def _rtl(port: int) -> FlightMode:
    async with ground_station(port) as system:
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        await action.return_to_launch()

        async def rtl():
            async for mode in telemetry.subscribe_flight_mode():
                if mode == FlightMode.RETURN_TO_LAUNCH:
                    return mode

        return await asyncio.wait_for(rtl(), 20.0)


def test_mavsdk_on_an_unsigned_allowed_endpoint(tmp_path):
    key_file = write_key(tmp_path / "key")
    port = sitl_proc.free_udp_port()
    gcs_url = f"udpout:127.0.0.1:{port}"
    truth = tmp_path / "truth.jsonl"
    args = ["empty-leg", "--speedup", "5", "--mavlink", gcs_url, "--mavlink", "udpin:127.0.0.1:0"]
    args += ["--truth", str(truth), "--signing-key", key_file, "--allow-unsigned", gcs_url]
    with sitl_proc.SitlProcess(*args) as sitl:
        other = Peer(("127.0.0.1", sitl.port("udpin")))
        try:
            other.send(mode_command(12), signed=False)  # the closed endpoint: refused
            assert acks(other.collect(1.5)) == []
        finally:
            other.close()
        assert asyncio.run(asyncio.wait_for(_rtl(port), 60.0)) == FlightMode.RETURN_TO_LAUNCH
        assert sitl.stop() == 0
        err = sitl.stderr()
    # the mode-change events, not the samples: the SITL writes the event and sends the
    # HEARTBEAT MAVSDK saw in the same step, while the next sample may come after the stop
    log = read_truth_log(truth)
    modes = [e["mode"] for e in log.events if e["what"] == "mode_change"]
    assert modes[-1] == "RTL" and "LOITER" not in modes, modes
    assert "signing_open_link=" in err and "signing_unsigned=" in err, err

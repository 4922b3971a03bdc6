"""``swerve signing``: key a vehicle for MAVLink 2 signing (SETUP_SIGNING), or un-key it.

::

    swerve signing setup --connect URL KEYFILE [--signing-key CURRENT] [--timeout S]
    swerve signing remove --connect URL --signing-key CURRENT [--timeout S]

``setup`` waits for the vehicle's HEARTBEAT, sends SETUP_SIGNING with KEYFILE's key (64 hex
digits or a passphrase, :mod:`mission.signing`) and the current time as initial timestamp, then
waits for a HEARTBEAT signed with the new key — SETUP_SIGNING has no acknowledgement, so that
is the proof. A vehicle that is already keyed drops an unsigned SETUP_SIGNING (ArduPilot does,
except on its USB channel): give its current key with ``--signing-key``. ArduPilot (and
``swerve sitl``) refuse SETUP_SIGNING while armed ("ERROR: Won't setup signing when armed");
an armed ``swerve sitl`` is keyed at start with ``swerve sitl --signing-key FILE`` instead.
``remove`` sends the all-zero key (signing off) and waits for an unsigned HEARTBEAT.

Common options as ``swerve mission``: ``--sysid``, ``--source-system`` (255),
``--source-component`` (190). Exit codes: 0 done; 1 no heartbeat, refused, or no proof within
the timeout; 2 bad usage or a bad key file (the file and the reason are named).
"""

from __future__ import annotations

import argparse
import sys
import time

HELP = "key a vehicle for MAVLink 2 signing (SETUP_SIGNING) or remove its key"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mission.cli import add_signing_options

    sub = parser.add_subparsers(dest="signing_command", metavar="ACTION")
    sub.required = True
    setup = sub.add_parser("setup", help="send KEYFILE's key to the vehicle (SETUP_SIGNING)")
    remove = sub.add_parser("remove", help="switch the vehicle's signing off (all-zero key)")
    setup.add_argument(
        "keyfile", metavar="KEYFILE", help="the new key: 64 hex digits or a passphrase"
    )
    for p in (setup, remove):
        p.add_argument(
            "--connect", required=True, metavar="URL", help="pymavlink URL of the vehicle"
        )
        p.add_argument("--sysid", type=int, default=None, metavar="N", help="vehicle system id")
        p.add_argument(
            "--timeout", type=float, default=10.0, metavar="S", help="seconds per wait (default 10)"
        )
        p.add_argument("--source-system", type=int, default=255, metavar="N")
        p.add_argument("--source-component", type=int, default=190, metavar="N")
        add_signing_options(p)


def _err(text: str) -> None:
    print(f"swerve signing: {text}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    from mission.cli import connect_vehicle, signing_from_args
    from mission.signing import Signing, load_key, mavlink_timestamp

    try:
        new_key = load_key(args.keyfile) if args.signing_command == "setup" else bytes(32)
        current = signing_from_args(args)
    except ValueError as exc:
        _err(str(exc))
        return 2
    if args.signing_command == "remove" and current is None:
        _err("remove needs the vehicle's current key (--signing-key FILE)")
        return 2
    opened = connect_vehicle(args, current, _err)
    if isinstance(opened, int):
        return opened
    conn, sysid, compid = opened
    try:
        stamp = mavlink_timestamp(time.time()) if any(new_key) else 0
        conn.mav.setup_signing_send(sysid, compid, list(new_key), stamp)
        proof = Signing(new_key if any(new_key) else None, clock=time.time)
        verdict = _await_proof(conn, (sysid, compid), proof, args.timeout)
        if verdict is not None:
            _err(f"system {sysid}: {verdict}")
            return 1
        done = "keyed" if any(new_key) else "signing removed"
        print(f"swerve signing: system {sysid} {done} on {args.connect}", file=sys.stderr)
        return 0
    finally:
        conn.close()


def _await_proof(conn, vehicle: tuple[int, int], proof, timeout_s: float) -> str | None:
    """Wait for a vehicle HEARTBEAT that ``proof`` accepts (signed with the new key, or
    unsigned when signing was removed); None when seen, else why not. Frames are read raw here
    (the connection's own check would drop what the vehicle signs with the new key)."""
    from mission.signing import signature_fields

    mav = conn.mav
    decode = type(mav).decode.__get__(mav)  # the codec's plain decode, no signing check
    mav.decode = decode
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = conn.recv_match(blocking=True, timeout=0.2)
        if msg is None or msg.get_srcSystem() != vehicle[0]:
            continue
        kind = msg.get_type()
        if kind == "STATUSTEXT" and "signing" in str(msg.text).lower():
            return f"refused: {msg.text}"
        if kind != "HEARTBEAT" or msg.get_srcComponent() != vehicle[1]:
            continue
        frame = bytes(msg.get_msgbuf())
        if proof.enabled and proof.check(frame) == "ok":
            return None
        if not proof.enabled and signature_fields(frame) is None:
            return None
    wanted = "signed with the new key" if proof.enabled else "unsigned"
    return f"no heartbeat {wanted} within {timeout_s:g} s"

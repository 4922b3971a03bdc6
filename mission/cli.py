"""``swerve mission``: move missions, fences and rally points between files and a vehicle.

Sub-commands::

    swerve mission upload FILE --connect URL [--type mission|fence|rally|all]
    swerve mission download FILE --connect URL [--type mission|fence|rally|all]
    swerve mission clear --connect URL [--type mission|fence|rally|all]
    swerve mission convert IN OUT [--mission-only]

Common options: ``--sysid N`` / ``--compid N`` (the vehicle; default: the first vehicle
HEARTBEAT heard), ``--timeout S`` (how long to wait for that heartbeat, default 10 s),
``--source-system`` / ``--source-component`` (who we are: default 255 / 190,
MAV_COMP_ID_MISSIONPLANNER — this tool acts as a ground station, so it uses a GCS identity,
unlike the companion, which must never use 255), ``--signing-key FILE`` (sign what we send and
drop what the vehicle sends unsigned or badly signed; 64 hex digits or a passphrase, see
:mod:`mission.signing`) with ``--allow-unsigned LIST`` (message names/ids; default
RADIO_STATUS,RADIO).

``upload`` sends every part present in FILE (``--type all``, the default) or just one;
``download`` fetches the mission (default) or the named part(s) and writes FILE by suffix
(``.plan`` or ``.waypoints``, see :mod:`mission.files`); nothing is written unless every
download succeeded. Progress goes to stderr ("uploading mission item 37/500").

PX4 (the vehicle's HEARTBEAT says MAV_AUTOPILOT_PX4): its mission has no home item, while the
files keep home at seq 0 (ArduPilot's form). ``upload`` sends the file's mission without its
seq 0; ``download`` asks for HOME_POSITION and writes it as the file's seq 0 (both say so on
stderr). Fence and rally are the same for both.

Exit codes: 0 done; 1 the vehicle did not answer (no heartbeat, transfer timeout) or rejected
the transfer (the MAV_MISSION_* result is named); 2 bad usage or a bad file (the file error
message names file, line or JSON path, and reason; a bad key file names the file and reason).
"""

from __future__ import annotations

import argparse
import sys
import time

HELP = "upload, download or clear a vehicle's mission/fence/rally over MAVLink; convert files"

_TYPES = {"mission": 0, "fence": 1, "rally": 2}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="mission_command", metavar="ACTION")
    sub.required = True

    def vehicle_options(p: argparse.ArgumentParser, default_type: str) -> None:
        p.add_argument(
            "--connect",
            required=True,
            metavar="URL",
            help="pymavlink URL of the vehicle, e.g. udpout:127.0.0.1:14550",
        )
        p.add_argument(
            "--type",
            choices=[*_TYPES, "all"],
            default=default_type,
            help=f"which list (default: {default_type})",
        )
        p.add_argument(
            "--sysid",
            type=int,
            default=None,
            metavar="N",
            help="vehicle system id (default: first vehicle heartbeat)",
        )
        p.add_argument(
            "--compid",
            type=int,
            default=None,
            metavar="N",
            help="vehicle component id (default: that heartbeat's)",
        )
        p.add_argument(
            "--timeout",
            type=float,
            default=10.0,
            metavar="S",
            help="seconds to wait for the vehicle's heartbeat (default 10)",
        )
        p.add_argument(
            "--source-system",
            type=int,
            default=255,
            metavar="N",
            help="our system id (default 255, a GCS)",
        )
        p.add_argument(
            "--source-component",
            type=int,
            default=190,
            metavar="N",
            help="our component id (default 190, MAV_COMP_ID_MISSIONPLANNER)",
        )
        add_signing_options(p)

    p = sub.add_parser("upload", help="send FILE's mission (+ fence/rally) to the vehicle")
    p.add_argument("file", metavar="FILE", help=".plan or .waypoints file")
    vehicle_options(p, "all")
    p = sub.add_parser("download", help="fetch the vehicle's mission into FILE")
    p.add_argument("file", metavar="FILE", help=".plan or .waypoints file to write")
    vehicle_options(p, "mission")
    p = sub.add_parser("clear", help="delete the vehicle's mission (or --type)")
    vehicle_options(p, "mission")
    p = sub.add_parser("convert", help="convert between .plan and .waypoints (by suffix)")
    p.add_argument("input", metavar="IN")
    p.add_argument("output", metavar="OUT")
    p.add_argument(
        "--mission-only",
        action="store_true",
        help="write the mission items alone: drop the geofence and rally points (says what)",
    )


def add_signing_options(p: argparse.ArgumentParser) -> None:
    """``--signing-key FILE`` and ``--allow-unsigned LIST`` (shared with ``swerve signing``)."""
    p.add_argument(
        "--signing-key",
        default=None,
        metavar="FILE",
        help="MAVLink 2 signing key file (64 hex digits or a passphrase): sign what we send, "
        "drop unsigned replies",
    )
    p.add_argument(
        "--allow-unsigned",
        default=None,
        metavar="LIST",
        help="with --signing-key: message names/ids accepted unsigned (default "
        "RADIO_STATUS,RADIO; 'none': nothing)",
    )


def signing_from_args(args: argparse.Namespace):
    """The :class:`mission.signing.Signing` of ``--signing-key`` (None without one);
    ValueError (a SigningKeyError for the file) when the options are bad."""
    from mission.signing import Signing, load_key, parse_allow_unsigned

    allow = parse_allow_unsigned(args.allow_unsigned)
    if args.signing_key is None:
        return None
    return Signing(load_key(args.signing_key), clock=time.time, allow_unsigned=allow)


def connect_vehicle(args: argparse.Namespace, signing, err, heartbeats: list | None = None):
    """Open ``--connect`` (signed with ``signing``) and wait for the vehicle's HEARTBEAT:
    ``(conn, sysid, compid)``, or the exit code after ``err`` said why — 2 when the URL does not
    open, 1 when no vehicle answered (the connection is then closed). The HEARTBEAT goes to
    ``heartbeats`` when given."""
    from mission.transfer import MissionTransferError
    from mission.transfer.driver import open_connection, wait_vehicle_heartbeat

    try:
        conn = open_connection(
            args.connect, args.source_system, args.source_component, signing=signing
        )
    except Exception as exc:  # pymavlink raises assorted types for bad URLs
        err(f"cannot open --connect {args.connect!r}: {exc}")
        return 2
    try:
        sysid, compid = wait_vehicle_heartbeat(
            conn, args.timeout, args.sysid, heartbeats=heartbeats
        )
    except MissionTransferError as exc:
        err(f"{exc} on {args.connect}")
        conn.close()
        return 1
    return conn, sysid, compid


def _err(text: str) -> None:
    print(f"swerve mission: {text}", file=sys.stderr)


class _Progress:
    """Prints "uploading mission item 37/500" lines to stderr, at most ~5 per second."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self.last_s = 0.0

    def __call__(self, operation: str, done: int, total: int) -> None:
        now = time.monotonic()
        if total == 0 or (done < total and now - self.last_s < 0.2):
            return
        self.last_s = now
        verb = {"upload": "uploading", "download": "downloading"}.get(operation, operation)
        print(f"{verb} {self.kind} item {done}/{total}", file=sys.stderr)


def _selected(kind: str) -> list[str]:
    return list(_TYPES) if kind == "all" else [kind]


def run(args: argparse.Namespace) -> int:
    command = args.mission_command
    file_errors: tuple[type[Exception], ...] = ()
    if command != "clear":
        from mission.files import MissionFileError

        file_errors = (MissionFileError,)
    try:
        if command == "convert":
            from mission.files import convert

            plan = convert(args.input, args.output, mission_only=args.mission_only)
            fence = plan.fence
            if args.mission_only and (fence or plan.rally):
                print(
                    f"--mission-only: dropped the geofence ({len(fence.polygons)} polygons, "
                    f"{len(fence.circles)} circles) and {len(plan.rally)} rally points",
                    file=sys.stderr,
                )
            print(f"wrote {args.output}", file=sys.stderr)
            return 0
        plan = None
        if command == "upload":
            from mission.files import read_mission_file

            plan = read_mission_file(args.file)
        return _talk(args, plan)
    except file_errors as exc:
        _err(str(exc))
        return 2
    except OSError as exc:
        _err(f"{getattr(exc, 'filename', None) or ''}: {exc.strerror or exc}")
        return 2


def without_home(mission):
    """A mission file's :class:`mission.items.Mission` (seq 0 = home, ArduPilot's form) as
    PX4 keeps it: without seq 0, renumbered from 0."""
    from dataclasses import replace

    from mission.items import Mission

    items = tuple(replace(item, seq=i) for i, item in enumerate(mission.items[1:]))
    return Mission(items, mission.mission_type)


def with_home(mission, home):
    """A PX4 mission (no home item) in a mission file's form: ``home`` (a
    :class:`mission.items.MissionItem`) at seq 0, the items renumbered from 1."""
    from dataclasses import replace

    from mission.items import Mission

    items = (replace(home, seq=0),)
    items += tuple(replace(item, seq=i + 1) for i, item in enumerate(mission.items))
    return Mission(items, mission.mission_type)


def _parts_of(plan: object, kinds: list[str]) -> list[tuple[str, object]]:
    """(kind, Mission) for every non-empty part of ``plan`` among ``kinds``."""
    from mission.geofence import fence_to_mission, rally_to_mission

    parts = []
    if "mission" in kinds and len(plan.mission):
        parts.append(("mission", plan.mission))
    if "fence" in kinds and plan.fence:
        parts.append(("fence", fence_to_mission(plan.fence)))
    if "rally" in kinds and plan.rally:
        parts.append(("rally", rally_to_mission(plan.rally)))
    return parts


def _talk(args: argparse.Namespace, plan: object) -> int:
    from mission.conventions import autopilot_name
    from mission.transfer import MissionTransferError
    from mission.transfer.driver import MissionTransfer

    kinds = _selected(args.type)
    parts = _parts_of(plan, kinds) if plan is not None else []
    if plan is not None and not parts:
        _err(f"{args.file}: nothing to upload ({args.type})")
        return 2
    try:
        signing = signing_from_args(args)
    except ValueError as exc:
        _err(str(exc))
        return 2
    heartbeats: list = []
    opened = connect_vehicle(args, signing, _err, heartbeats)
    if isinstance(opened, int):
        return opened
    conn, sysid, compid = opened
    px4 = bool(heartbeats) and autopilot_name(heartbeats[-1].autopilot) == "px4"
    try:
        if args.compid is not None:
            compid = args.compid
        transfer = MissionTransfer(conn, sysid, compid, heartbeat_s=1.0)
        try:
            if args.mission_command == "upload":
                for kind, mission in parts:
                    if kind == "mission" and px4:
                        mission = without_home(mission)
                        print(
                            "PX4 keeps no home item: uploading the mission without the "
                            "file's seq 0 (home)",
                            file=sys.stderr,
                        )
                    transfer.progress = _Progress(kind)
                    transfer.upload(mission)
                    print(f"uploaded {kind}: {len(mission)} items", file=sys.stderr)
            elif args.mission_command == "download":
                got = {}
                for kind in kinds:
                    transfer.progress = _Progress(kind)
                    got[kind] = transfer.download(_TYPES[kind])
                    print(f"downloaded {kind}: {len(got[kind])} items", file=sys.stderr)
                    if kind == "mission" and px4:
                        from mission.files import home_item
                        from mission.transfer.driver import request_home

                        home = request_home(conn, sysid, compid, timeout_s=args.timeout)
                        got[kind] = with_home(got[kind], home_item(*home))
                        print(
                            "PX4 mission (no home item): HOME_POSITION written as the file's seq 0",
                            file=sys.stderr,
                        )
                _write(args.file, got)
            else:
                for kind in kinds:
                    transfer.clear(_TYPES[kind])
                    print(f"cleared {kind}", file=sys.stderr)
        except MissionTransferError as exc:
            _err(str(exc))
            return 1
        except ValueError as exc:  # e.g. a downloaded fence that is not a valid fence
            _err(f"vehicle sent an unusable list: {exc}")
            return 1
        return 0
    finally:
        conn.close()


def _write(path: str, got: dict) -> None:
    from mission.files import write_mission_file
    from mission.geofence import mission_to_fence, mission_to_rally
    from mission.plan import MissionPlan

    fields = {}
    if "mission" in got:
        fields["mission"] = got["mission"]
    if "fence" in got:
        fields["fence"] = mission_to_fence(got["fence"])
    if "rally" in got:
        fields["rally"] = mission_to_rally(got["rally"])
    write_mission_file(path, MissionPlan(**fields))
    print(f"wrote {path}", file=sys.stderr)

"""mission.signing: key files, signature vectors against pymavlink's own signing, the replay
rules, and the forged far-future timestamp that locks pymavlink's check out but not ours."""

from __future__ import annotations

import hashlib
import importlib.util
import os
import stat
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.signing import (
    DEFAULT_ALLOW_UNSIGNED,
    MAVLINK_EPOCH_UNIX_S,
    NEW_STREAM_WINDOW,
    Signing,
    SigningKeyError,
    load_key,
    mavlink_timestamp,
    new_key,
    parse_allow_unsigned,
    passphrase_key,
    sign_frame,
    signature_fields,
    write_key_file,
)

KEY = bytes(range(1, 33))
NOW = 1_765_000_000.0  # a UNIX time in 2025


def _unsigned(msg=None, sysid=1, compid=1) -> bytes:
    mav = mavlink.MAVLink(None, sysid, compid)
    msg = msg or mavlink.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3)
    return msg.pack(mav)


def _pymavlink_signed(key, stamp, link_id=0, sysid=1, compid=1, msg=None) -> bytes:
    mav = mavlink.MAVLink(None, sysid, compid)
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = stamp
    msg = msg or mavlink.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3)
    return msg.pack(mav)


def _pymavlink_receiver(key, stamp):
    mav = mavlink.MAVLink(None, 255, 190)
    mav.signing.secret_key = key
    mav.signing.timestamp = stamp
    mav.robust_parsing = True
    return mav


# -- keys -------------------------------------------------------------------------------------
def test_hex_key_file(tmp_path):
    path = tmp_path / "k"
    path.write_text(KEY.hex().upper() + "\n")
    assert load_key(path) == KEY


def test_passphrase_is_mavproxys_key(tmp_path):
    path = tmp_path / "k"
    path.write_text("correct horse battery\n")
    assert load_key(path) == hashlib.sha256(b"correct horse battery").digest()
    if importlib.util.find_spec("MAVProxy") is not None:
        from MAVProxy.modules.mavproxy_signing import SigningModule

        # the same derivation, called unbound (it does not touch the module's state)
        assert SigningModule.passphrase_to_key(None, "correct horse battery") == load_key(path)


def test_64_chars_that_are_not_hex_are_a_passphrase(tmp_path):
    text = "z" * 64
    (tmp_path / "k").write_text(text)
    assert load_key(tmp_path / "k") == passphrase_key(text)


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        (None, "no such file"),
        (b"", "empty"),
        (b"  \n", "empty"),
        (b"\xff\xfe\x00", "not text"),
        (b"00" * 32, "all-zero"),
    ],
)
def test_bad_key_files_name_file_and_reason(tmp_path, content, reason):
    path = tmp_path / "key.txt"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(SigningKeyError) as exc:
        load_key(path)
    assert str(path) in str(exc.value) and reason in str(exc.value)
    assert exc.value.file == str(path)


def test_unreadable_key_file(tmp_path, monkeypatch):
    path = tmp_path / "key"
    path.write_text(KEY.hex())

    def denied(self):  # as for a 0000 file read by a non-root user (root reads any file)
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_bytes", denied)
    with pytest.raises(SigningKeyError, match="cannot read: Permission denied"):
        load_key(path)


def test_a_directory_is_not_a_key_file(tmp_path):
    with pytest.raises(SigningKeyError, match="is a directory"):
        load_key(tmp_path)


def test_written_key_file_is_private_and_loads(tmp_path):
    key = new_key()
    path = write_key_file(tmp_path / "demo.key", key)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert load_key(path) == key and len(key) == 32


def test_allow_unsigned_list():
    assert parse_allow_unsigned(None) == DEFAULT_ALLOW_UNSIGNED
    assert mavlink.MAVLINK_MSG_ID_RADIO_STATUS in DEFAULT_ALLOW_UNSIGNED
    assert parse_allow_unsigned("none") == frozenset()
    assert parse_allow_unsigned("heartbeat, 246") == {0, 246}
    with pytest.raises(ValueError, match="NOPE"):
        parse_allow_unsigned("RADIO_STATUS,NOPE")
    with pytest.raises(ValueError, match="99999"):
        parse_allow_unsigned("99999")


def test_timestamp_units():
    assert mavlink_timestamp(MAVLINK_EPOCH_UNIX_S) == 0
    assert mavlink_timestamp(MAVLINK_EPOCH_UNIX_S + 1.5) == 150_000
    assert mavlink_timestamp(0.0) == 0  # before 2015: clamped


# -- signature vectors ------------------------------------------------------------------------
@pytest.mark.parametrize("link_id", [0, 7, 255])
def test_our_signature_is_pymavlinks(link_id):
    stamp = mavlink_timestamp(NOW)
    ours = sign_frame(_unsigned(), KEY, link_id, stamp)
    theirs = _pymavlink_signed(KEY, stamp, link_id)
    assert ours == theirs
    assert signature_fields(ours)[:2] == (link_id, stamp)


def test_pymavlink_accepts_ours_and_we_accept_pymavlinks():
    stamp = mavlink_timestamp(NOW)
    receiver = _pymavlink_receiver(KEY, stamp)
    msg = receiver.decode(bytearray(sign_frame(_unsigned(), KEY, 3, stamp + 5)))
    assert msg._signed and msg.get_type() == "HEARTBEAT"
    ours = Signing(KEY, clock=lambda: NOW)
    assert ours.check(_pymavlink_signed(KEY, stamp + 1)) == "ok"
    assert ours.counters["signing_ok"] == 1


def test_signed_frames_carry_increasing_timestamps_at_least_the_clock():
    clock = [NOW]
    signing = Signing(KEY, clock=lambda: clock[0])
    stamps = [signature_fields(signing.sign(_unsigned(), 0))[1] for _ in range(3)]
    assert stamps[0] > mavlink_timestamp(NOW) and stamps == sorted(set(stamps))
    clock[0] -= 100.0  # the wall clock steps back: the timestamp does not
    assert signature_fields(signing.sign(_unsigned(), 0))[1] > stamps[-1]


def test_sign_resigns_a_signed_frame_and_leaves_mavlink1_alone():
    signed = sign_frame(_unsigned(), KEY, 0, 100)
    again = sign_frame(signed[:-13], KEY, 1, 200)
    assert again == sign_frame(_unsigned(), KEY, 1, 200)
    v1 = mavlink.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3).pack(
        mavlink.MAVLink(None, 1, 1), force_mavlink1=True
    )
    assert sign_frame(v1, KEY, 0, 1) == v1


# -- verification -----------------------------------------------------------------------------
def test_unsigned_dropped_except_allowed_and_open_links():
    signing = Signing(KEY, clock=lambda: NOW)
    assert signing.check(_unsigned()) == "unsigned"
    radio = mavlink.MAVLink_radio_status_message(200, 190, 50, 40, 30, 0, 0)
    assert signing.check(_unsigned(radio)) == "unsigned_allowed"
    assert signing.check(_unsigned(), open_link=True) == "open_link"
    assert signing.counters == {
        "signing_unsigned": 1,
        "signing_unsigned_allowed": 1,
        "signing_open_link": 1,
    }


def test_wrong_key_and_tampered_payload_are_bad_signatures():
    signing = Signing(KEY, clock=lambda: NOW)
    stamp = mavlink_timestamp(NOW)
    assert signing.check(sign_frame(_unsigned(), bytes(32 * [9]), 0, stamp)) == "bad_signature"
    frame = bytearray(sign_frame(_unsigned(), KEY, 0, stamp))
    frame[12] ^= 0x01
    assert signing.check(bytes(frame)) == "bad_signature"
    assert signing.streams == {}


def test_replay_is_refused_per_stream():
    signing = Signing(KEY, clock=lambda: NOW)
    stamp = mavlink_timestamp(NOW)
    frame = sign_frame(_unsigned(), KEY, 0, stamp)
    assert signing.check(frame) == "ok"
    assert signing.check(frame) == "replay"
    assert signing.check(sign_frame(_unsigned(), KEY, 0, stamp - 1)) == "replay"
    # the same timestamp on another link id or from another component is another stream
    assert signing.check(sign_frame(_unsigned(), KEY, 1, stamp)) == "ok"
    assert signing.check(sign_frame(_unsigned(compid=191), KEY, 0, stamp)) == "ok"
    assert signing.check(sign_frame(_unsigned(), KEY, 0, stamp + 1)) == "ok"


def test_new_stream_window_is_one_minute_behind_local_time():
    signing = Signing(KEY, clock=lambda: NOW)
    local = mavlink_timestamp(NOW)
    assert signing.check(sign_frame(_unsigned(), KEY, 0, local - NEW_STREAM_WINDOW - 1)) == "stale"
    assert signing.check(sign_frame(_unsigned(), KEY, 1, local - NEW_STREAM_WINDOW + 10)) == "ok"


def test_accepted_timestamp_raises_the_local_one():
    signing = Signing(KEY, clock=lambda: NOW)
    ahead = mavlink_timestamp(NOW) + 30 * 100_000
    assert signing.check(sign_frame(_unsigned(), KEY, 0, ahead)) == "ok"
    assert signature_fields(signing.sign(_unsigned(), 0))[1] > ahead


def test_no_key_passes_everything_unsigned():
    signing = Signing(None, clock=lambda: NOW)
    assert signing.check(_unsigned()) == "no_key"
    assert signing.sign(_unsigned(), 0) == _unsigned()
    signing.rekey(KEY, initial_timestamp=mavlink_timestamp(NOW) + 5)
    assert signing.enabled and signing.check(_unsigned()) == "unsigned"
    signing.rekey(bytes(32))
    assert not signing.enabled


# -- the attack that pymavlink's ordering lets through ----------------------------------------
FAR_FUTURE = mavlink_timestamp(NOW + 10 * 365 * 86400.0)


def _forged_far_future() -> bytes:
    """A frame that claims the genuine sender's stream (sysid 1, compid 1, link 0) with a
    timestamp ten years ahead, signed with a key the attacker guessed wrong."""
    return sign_frame(_unsigned(), os.urandom(32), 0, FAR_FUTURE)


def test_pymavlink_check_is_locked_out_by_a_forged_future_timestamp():
    """The pinned pymavlink records the stream's timestamp before comparing the signature:
    after one forgery every genuine frame on that stream is refused. (If this starts failing,
    pymavlink fixed its ordering; our check below does not depend on it.)"""
    stamp = mavlink_timestamp(NOW)
    receiver = _pymavlink_receiver(KEY, stamp)
    assert receiver.decode(bytearray(_pymavlink_signed(KEY, stamp + 1)))._signed
    with pytest.raises(mavlink.MAVError, match="signature"):
        receiver.decode(bytearray(_forged_far_future()))
    with pytest.raises(mavlink.MAVError, match="signature"):
        receiver.decode(bytearray(_pymavlink_signed(KEY, stamp + 2)))  # genuine, locked out
    assert receiver.signing.stream_timestamps[(0, 1, 1)] == FAR_FUTURE


def test_our_check_is_not_locked_out_by_a_forged_future_timestamp():
    stamp = mavlink_timestamp(NOW)
    signing = Signing(KEY, clock=lambda: NOW)
    assert signing.check(_pymavlink_signed(KEY, stamp + 1)) == "ok"
    assert signing.check(_forged_far_future()) == "bad_signature"
    assert signing.check(_pymavlink_signed(KEY, stamp + 2)) == "ok"
    assert signing.streams[(1, 1, 0)] == stamp + 2
    assert signature_fields(signing.sign(_unsigned(), 0))[1] < FAR_FUTURE

"""Every command that takes ``--signing-key`` exits 2 on a bad key file, naming the file and the
reason, before it opens a link or starts a process; a bad ``--allow-unsigned`` entry too."""

from __future__ import annotations

import pytest

from companion.cli import main


def _commands(key: str, tmp_path) -> dict[str, list[str]]:
    out = str(tmp_path / "out")
    return {
        "sitl": ["sitl", "empty-leg", "--mavlink", "udpin:127.0.0.1:0", "--signing-key", key],
        "fly": ["fly", "--connect", "udpin:127.0.0.1:0", "--log-dir", out, "--signing-key", key],
        "mission": [
            "mission", "download", str(tmp_path / "m.plan"), "--connect", "udpin:127.0.0.1:0",
            "--signing-key", key,
        ],
        "demo": ["demo", "empty-leg", "--out", out, "--signing-key", key],
        "signing": ["signing", "setup", "--connect", "udpin:127.0.0.1:0", key],
    }  # fmt: skip


BAD = {
    "missing": (None, "no such file"),
    "empty": ("\n", "empty"),
    "zeros": ("0" * 64, "all-zero"),
}


@pytest.mark.parametrize("command", ["sitl", "fly", "mission", "demo", "signing"])
@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_key_file_exits_2_naming_file_and_reason(tmp_path, capsys, command, case):
    content, reason = BAD[case]
    key = tmp_path / f"{case}.key"
    if content is not None:
        key.write_text(content)
    assert main(_commands(str(key), tmp_path)[command]) == 2
    err = capsys.readouterr().err
    assert str(key) in err and reason in err, err
    assert not (tmp_path / "out" / "fly.tlog").exists()


@pytest.mark.parametrize("command", ["sitl", "fly", "mission", "demo"])
def test_unknown_allow_unsigned_entry_exits_2(tmp_path, capsys, command):
    key = tmp_path / "k"
    key.write_text("a passphrase")
    argv = _commands(str(key), tmp_path)[command] + ["--allow-unsigned", "RADIO_STATUS,BOGUS"]
    assert main(argv) == 2
    assert "BOGUS" in capsys.readouterr().err

"""docker/: the Dockerfile and compose file, checked statically (no Docker engine here).

What a Docker host would run must hold: every path the Dockerfile copies exists, the image's
entry point is the ``swerve`` console script, it runs as a non-root user; the compose file
parses, runs ``sitl`` and ``fly`` on their own network with the demo scenario, publishes the
GCS port 14550/udp, keeps logs in a volume, has a health check per service, and every service
command is a valid ``swerve`` invocation (parsed by the real CLI parser, its scenario a built-in,
its endpoint URLs well formed, and the sub-command's ``--help`` runs).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCKERFILE = ROOT / "docker" / "Dockerfile"
COMPOSE = ROOT / "docker" / "compose.yaml"


def _instructions() -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) per Dockerfile instruction, continuation lines joined."""
    text = re.sub(r"\\\n", " ", DOCKERFILE.read_text(encoding="utf-8"))
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            word, _, rest = line.partition(" ")
            out.append((word.upper(), rest.strip()))
    return out


def test_every_path_the_dockerfile_copies_from_the_context_exists():
    copies = [args for word, args in _instructions() if word == "COPY"]
    assert copies, "the Dockerfile copies nothing"
    checked = 0
    for args in copies:
        parts = args.split()
        if any(p.startswith("--from=") for p in parts):
            continue  # from a build stage, not from the context
        for src in parts[:-1]:
            assert (ROOT / src).exists(), f"Dockerfile COPY {src}: no such path in the project"
            checked += 1
    assert checked >= 4  # pyproject.toml, README.md and the three packages


def test_dockerfile_installs_the_wheel_and_runs_swerve_as_a_non_root_user():
    ins = _instructions()
    words = [w for w, _ in ins]
    bases = [a for w, a in ins if w == "FROM"]
    assert all("slim" in b for b in bases), bases
    runs = " ".join(a for w, a in ins if w == "RUN")
    assert "build --wheel" in runs and "pip install /dist/*.whl" in runs
    user = [a for w, a in ins if w == "USER"]
    assert user and user[-1] not in ("root", "0")
    assert words.index("USER") > max(i for i, w in enumerate(words) if w == "RUN")
    assert dict(ins)["ENTRYPOINT"] == '["swerve"]'


def _compose() -> dict:
    return yaml.safe_load(COMPOSE.read_text(encoding="utf-8"))


def test_compose_runs_sitl_and_fly_on_their_own_network_with_logs_in_a_volume():
    c = _compose()
    services = c["services"]
    assert set(services) == {"sitl", "fly"}
    assert set(c["networks"]) == {"swerve"} and set(c["volumes"]) == {"logs"}
    for name, svc in services.items():
        assert svc["networks"] == ["swerve"], name
        assert "logs:/logs" in svc["volumes"], name
        assert svc["healthcheck"]["test"][0] == "CMD", name
    assert "14550:14550/udp" in services["sitl"]["ports"]
    assert "ports" not in services["fly"]  # the companion is reached only over the network
    assert services["fly"]["depends_on"]["sitl"]["condition"] == "service_started"
    assert services["sitl"]["build"]["dockerfile"] == "docker/Dockerfile"
    assert (COMPOSE.parent / services["sitl"]["build"]["context"]).resolve() == ROOT


@pytest.mark.parametrize("service", ["sitl", "fly"])
def test_each_service_command_is_a_valid_swerve_invocation(service):
    from companion.cli import build_parser
    from mission.scenario import builtin_names

    command = [str(a) for a in _compose()["services"][service]["command"]]
    args = build_parser().parse_args(command)  # exits 2 on an unknown option or bad value
    assert args.command == service
    scenario = args.scenario
    assert scenario in builtin_names(), f"{service}: scenario {scenario!r} is not built in"
    urls = args.mavlink if service == "sitl" else [args.connect]
    for url in urls:
        assert re.fullmatch(r"(udpin|udpout|tcpin|tcp):[\w.-]+:\d+", url), url
    if service == "fly":
        assert args.connect.split(":")[2] in {u.split(":")[2] for u in _sitl_urls()}
        assert args.log_dir == "/logs"
    else:
        assert args.truth == "/logs/truth.jsonl"
    done = subprocess.run(
        [sys.executable, "-m", "companion", service, "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0 and f"usage: swerve {service}" in done.stdout


def _sitl_urls() -> list[str]:
    return [a for a in _compose()["services"]["sitl"]["command"] if ":" in str(a)]

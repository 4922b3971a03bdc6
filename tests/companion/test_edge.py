"""The MAVLink edge: only companion/link.py, decode.py, encode.py and the tlog writer (logs.py)
import pymavlink or name a ``MAV_*`` identifier; every other module of ``companion`` works on
the typed values and command values (comments and docstrings may name messages)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

COMPANION = Path(__file__).resolve().parents[2] / "companion"
EDGE = {"link.py", "decode.py", "encode.py", "logs.py"}


def _violations(tree: ast.AST) -> list[str]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.split(".")[0] == "pymavlink"]
        elif isinstance(node, ast.ImportFrom):
            if (node.module or "").split(".")[0] == "pymavlink":
                found.append(f"from {node.module}")
            found += [a.name for a in node.names if a.name.startswith("MAV_")]
        elif isinstance(node, ast.Name) and node.id.startswith("MAV_"):
            found.append(node.id)
        elif isinstance(node, ast.Attribute) and node.attr.startswith("MAV_"):
            found.append(f".{node.attr}")
    return found


def _modules() -> list[Path]:
    return sorted(
        p for p in COMPANION.rglob("*.py") if p.relative_to(COMPANION).as_posix() not in EDGE
    )


def test_the_checker_catches_what_it_looks_for():
    source = "import pymavlink\nfrom x import MAV_A\nm.MAV_B\nMAV_C\n# MAV_D in a comment\n"
    assert sorted(_violations(ast.parse(source))) == [".MAV_B", "MAV_A", "MAV_C", "pymavlink"]
    assert _violations(ast.parse('"""MAV_RESULT_FAILED in a docstring"""')) == []


@pytest.mark.parametrize("path", _modules(), ids=lambda p: p.relative_to(COMPANION).as_posix())
def test_no_mavlink_past_the_edge(path):
    assert _violations(ast.parse(path.read_text(encoding="utf-8"))) == []

"""ARCHITECTURE.md's import rule, read from the source: flightsw imports only the
standard library; sim may import flightsw; hil may import both; nothing imports
hil except the CLI (package ``chute``)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PROJECT = {"flightsw", "sim", "hil", "chute"}
ALLOWED_PROJECT = {
    "flightsw": {"flightsw"},
    "sim": {"sim", "flightsw"},
    "hil": {"hil", "sim", "flightsw"},
    "chute": {"chute", "sim", "flightsw", "hil"},
}


def imported_roots(source: str) -> set[str]:
    """Top-level module names a source file imports (absolute imports only)."""
    roots: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            roots.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def violations(package: str, source: str) -> set[str]:
    """Imports in ``source`` (a file of ``package``) that the rule forbids."""
    bad = set()
    for root in imported_roots(source):
        if root in PROJECT:
            if root not in ALLOWED_PROJECT[package]:
                bad.add(root)
        elif package == "flightsw" and root not in sys.stdlib_module_names and root != "__future__":
            bad.add(root)
    return bad


@pytest.mark.parametrize("package", sorted(PROJECT))
def test_package_obeys_import_rule(package: str) -> None:
    files = sorted((REPO / package).rglob("*.py"))
    assert files, f"no sources found for {package}"
    found = {str(f.relative_to(REPO)): violations(package, f.read_text()) for f in files}
    assert {k: v for k, v in found.items() if v} == {}


def test_checker_catches_violations() -> None:
    assert violations("flightsw", "import numpy\n") == {"numpy"}
    assert violations("flightsw", "from sim.units import FT_M\n") == {"sim"}
    assert violations("sim", "import hil.link\n") == {"hil"}
    assert violations("sim", "from hil import x\nimport math\n") == {"hil"}
    assert violations("flightsw", "import math\nfrom typing import NamedTuple\n") == set()
    assert violations("chute", "import hil\n") == set()

"""docs/architecture.md's import rule, read from the source: flightsw imports only the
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


#: Inside sim, each subpackage may import only the layers below it (and its own); the
#: top-level modules (config, files, fsw_config, jit, rng, rows, units) are the bottom.
SIM_LAYERS = ("top", "gas", "physics", "sensors", "flown", "closedloop", "jsbsim", "studies",
              "campaign")


def sim_layer(module: str) -> str:
    """The layer of a ``sim`` module name (``sim.physics.dynamics`` -> ``physics``)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and (REPO / "sim" / parts[1]).is_dir() else "top"


def sim_layer_violations(module: str, source: str) -> set[str]:
    """``sim`` modules ``source`` (the file of ``module``) imports from a higher layer."""
    mine = SIM_LAYERS.index(sim_layer(module))
    bad = set()
    for node in ast.walk(ast.parse(source)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        for name in names:
            if name.split(".")[0] == "sim" and SIM_LAYERS.index(sim_layer(name)) > mine:
                bad.add(name)
    return bad


def module_name(path: Path) -> str:
    rel = path.relative_to(REPO).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def test_every_sim_module_is_in_a_known_layer() -> None:
    layers = {sim_layer(module_name(f)) for f in (REPO / "sim").rglob("*.py")}
    assert layers <= set(SIM_LAYERS), layers - set(SIM_LAYERS)


def test_sim_subpackages_import_only_lower_layers() -> None:
    found = {module_name(f): sim_layer_violations(module_name(f), f.read_text())
             for f in sorted((REPO / "sim").rglob("*.py"))}
    assert {k: v for k, v in found.items() if v} == {}


def test_layer_checker_catches_violations() -> None:
    assert sim_layer_violations("sim.physics.dynamics", "from sim.closedloop.loop import x\n") \
        == {"sim.closedloop.loop"}
    assert sim_layer_violations("sim.closedloop.loop", "import sim.jsbsim.plant\n") \
        == {"sim.jsbsim.plant"}
    assert sim_layer_violations("sim.jsbsim.plant", "from sim.closedloop.loop import x\n") \
        == set()
    assert sim_layer_violations("sim.units", "from sim.physics import dynamics\n") \
        == {"sim.physics"}


def private_imports(module: str, source: str) -> set[str]:
    """Private names (``_x``) ``source`` imports from another project module."""
    bad = set()
    for node in ast.walk(ast.parse(source)):
        if (isinstance(node, ast.ImportFrom) and node.level == 0 and node.module
                and node.module.split(".")[0] in PROJECT and node.module != module):
            bad.update(f"{node.module}.{a.name}" for a in node.names
                       if a.name.startswith("_") and not a.name.startswith("__"))
    return bad


@pytest.mark.parametrize("package", sorted(PROJECT))
def test_no_private_names_are_imported_across_modules(package: str) -> None:
    found = {module_name(f): private_imports(module_name(f), f.read_text())
             for f in sorted((REPO / package).rglob("*.py"))}
    assert {k: v for k, v in found.items() if v} == {}


def test_private_import_checker_catches_them() -> None:
    assert private_imports("chute.gas_cli", "from chute.cli import _finite, ok\n") \
        == {"chute.cli._finite"}
    assert private_imports("sim.jit", "from numba.core.caching import _CacheLocator\n") == set()
    assert private_imports("sim.a", "from sim.a import _x\n") == set()

"""tools/c_mutation.py: the C operator mutants it makes, and that the differential
stream kills a spread of them."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from sim import ccore

ROOT = Path(__file__).resolve().parents[2]


def _tool():
    spec = importlib.util.spec_from_file_location("c_mutation", ROOT / "tools" / "c_mutation.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["c_mutation"] = module
    spec.loader.exec_module(module)
    return module


def test_mutants_change_one_operator_of_code_and_nothing_in_comments_or_tables() -> None:
    tool = _tool()
    source = (ccore.source_dir() / "trigger.c").read_text()
    found = tool.mutants(source)
    assert len(found) > 200
    kinds = {m.change for m in found}
    assert {"< -> <=", "<= -> <", "== -> !=", "&& -> ||", "|| -> &&", "+ -> -",
            "true -> false", "! -> (nothing)"} <= kinds
    lines = source.split("\n")
    for m in found:
        row = lines[m.line - 1]
        assert not row.lstrip().startswith(("/*", "*", "#")), m
        assert "TRIGGER_MODE_SAFE, TRIGGER_MODE_ARMED, TRIGGER_EV_ARMED}" not in row, m
        changed = m.apply(source).split("\n")
        assert [i for i, (a, b) in enumerate(zip(lines, changed, strict=True)) if a != b] == [
            m.line - 1]
    # the transition table's and fault table's rows are data, not mutated here
    assert not any("[TRIGGER_EV_" in lines[m.line - 1] for m in found)
    assert not any("trigger_sizeof" in lines[m.line - 1] for m in found)


def test_spread_takes_evenly_through_the_file() -> None:
    tool = _tool()
    found = tool.mutants((ccore.source_dir() / "trigger.c").read_text())
    some = tool.spread(found, 10)
    assert len(some) == 10 and some[0] == found[0]
    assert [m.line for m in some] == sorted(m.line for m in some)
    assert tool.spread(found, None) == found


@pytest.mark.slow
def test_a_spread_of_mutants_is_killed_by_the_differential_stream(monkeypatch) -> None:
    tool = _tool()
    monkeypatch.setattr(tool, "FRAMES", 60_000)
    source = (ccore.source_dir() / "trigger.c").read_text()
    summary = tool.run(tool.spread(tool.mutants(source), 12), source)
    assert summary["killed"] + summary["equivalent"] + summary["stillborn"] == 12, summary
    assert summary["survived"] == 0, summary["survivors"]


def test_the_equivalents_table_in_the_docs_is_the_files() -> None:
    import re

    tool = _tool()
    text = (ROOT / "docs" / "testing.md").read_text()
    block = re.search(r"<!-- c-equivalents:.*?-->\n(.*?)<!-- /c-equivalents -->", text, re.S)
    assert block, "docs/testing.md has no c-equivalents block"
    assert block.group(1) == tool.docs_table(), "regenerate: python tools/c_mutation.py --docs"
    # every entry names a line the tool mutates, with a change it makes there
    found = {(m.text, m.change) for m in tool.mutants(
        (ccore.source_dir() / "trigger.c").read_text())}
    for e in tool.load_equivalents():
        assert (e["code"], e["change"]) in found, e
        assert len(e["reason"]) > 40

"""tools/mutation.py: how a mutation run is counted, and docs/testing.md kept equal to
its equivalents list."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tool():
    spec = importlib.util.spec_from_file_location("mutation_tool",
                                                  REPO / "tools" / "mutation.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules["mutation_tool"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    yield module
    del sys.modules["mutation_tool"]


def test_docs_list_every_equivalent_with_its_reason(tool) -> None:
    text = (REPO / "docs" / "testing.md").read_text()
    block = re.search(r"<!-- equivalents:.*?-->\n(.*?)<!-- /equivalents -->", text, re.S)
    assert block and block.group(1) == tool.docs_table()


def test_scopes_pick_their_mutants_by_name(tool) -> None:
    assert tool.scope_of("flightsw.trigger.x_step__mutmut_3") == "flightsw"
    assert tool.scope_of("hil.flight_computer.xǁFlightComputerǁ_on_param_set__mutmut_1") == "hil"
    assert tool.scope_of("hil.flight_computer.xǁFlightComputerǁ_step__mutmut_1") is None
    assert tool.scope_of("sim.campaign.spec.x__parse_dispersion__mutmut_9") == "campaign"
    assert tool.scope_of("sim.campaign.spec.x_load_campaign__mutmut_9") is None


def test_counts_score_and_equivalents(tool, monkeypatch: pytest.MonkeyPatch) -> None:
    def m(status: str, change: str = "-a\n+b", function: str = "trigger.step"):
        return tool.Mutant("flightsw.trigger.x_step__mutmut_1", "flightsw", status,
                           "flightsw/trigger.py", 10, function, change)

    monkeypatch.setattr(tool, "load_equivalents", lambda: [
        {"function": "trigger.step", "change": "- a\n+  b", "reason": "same output"}])
    mutants = [m("killed")] * 18 + [m("survived"), m("no tests", "-c\n+d"), m("timeout"),
                                    m("survived", "-x\n+y")]
    s = tool.summarise(mutants, 1.0)
    f = s["scopes"]["flightsw"]
    # the matching survivor is equivalent; the one no test reaches counts as survived
    assert (f["killed"], f["survived"], f["equivalent"], f["timeout"], f["no_tests"]) == (
        18, 2, 1, 1, 1)
    assert f["score"] == 0.9 and not f["met"] and s["score"] == 0.9
    assert [r["change"] for r in s["survivors"]] == ["-c\n+d", "-x\n+y"]
    assert s["equivalents"][0]["reason"] == "same output" and not s["unused_equivalents"]

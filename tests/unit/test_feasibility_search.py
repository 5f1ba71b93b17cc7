"""The feasibility search's logic (sim.campaign.feasibility.search_knob) on a stand-in
mission whose design and verification thresholds are known: the boundary is bisected on
the design, rounded on the relaxed side, and only a value the verification passes is an
alternative."""

from __future__ import annotations

from typing import Any

import pytest

from sim.campaign import feasibility
from sim.campaign.feasibility import Knob, search_knob

FLOOR = Knob("qualification.min_altitude_km", "altitude floor", "down", 8.0, "km")
MACH = Knob("qualification.max_mach", "Mach ceiling", "up", 2.0, "")


def value_of(settings: list[str]) -> float:
    (item,) = settings
    return float(item.partition("=")[2])


@pytest.fixture()
def mission(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """A mission that designs below ``designs`` (floor) and verifies below ``verifies``."""
    m: dict[str, Any] = {"designs": 5.0, "verifies": 5.0, "verified": []}

    def designs(spec: list[str], backups: tuple[str, ...] = ()) -> tuple[bool, Any]:
        return value_of(spec) <= m["designs"], None

    def qualification(load: Any, settings: list[str], backups: tuple[str, ...] = ()
                      ) -> dict[str, Any]:
        v = value_of(settings)
        m["verified"].append(v)
        ok = v <= m["verifies"]
        return {"qualified": ok, "problems": [] if ok else [f"fails at {v}"]}

    monkeypatch.setattr(feasibility, "designs", designs)
    monkeypatch.setattr(feasibility, "qualification", qualification)
    return m


def load(settings: list[str], fsw: Any) -> list[str]:
    return settings


def test_the_boundary_is_bisected_and_rounded_to_the_relaxed_side(mission: dict) -> None:
    r = search_knob(FLOOR, load)
    assert r["qualified"] is True and r["set"] == FLOOR.key
    # 6 halvings of 8 -> 0.4 km: within 7.6 / 64 = 0.12 km below the boundary, 3 digits
    assert 5.0 - 7.6 / 64 <= r["value"] <= 5.0
    assert r["value"] == float(f"{r['value']:.3g}")
    assert mission["verified"] == [r["value"]]
    assert r["shown"] == f"altitude floor <= {r['value']:g} km"


def test_a_value_that_designs_but_does_not_verify_is_not_an_alternative(mission: dict
                                                                        ) -> None:
    mission["verifies"] = 4.0
    r = search_knob(FLOOR, load)
    assert r["qualified"] is True and r["value"] <= 4.0
    assert len(mission["verified"]) == 2 and mission["verified"][0] > 4.0
    mission["verified"].clear()
    mission["verifies"] = 0.1  # below the far end: nothing verifies
    r = search_knob(FLOOR, load)
    assert r["qualified"] is False and "does not verify" in r["why"]
    assert len(mission["verified"]) == 1 + feasibility.RETRIES


def test_a_knob_that_does_not_design_even_at_its_far_end_says_so(mission: dict) -> None:
    mission["designs"] = 0.1
    r = search_knob(FLOOR, load)
    assert r == {"set": FLOOR.key, "qualified": False, "searched_to": 0.4,
                 "why": "no design even at altitude floor <= 0.4 km, holding the rest of the "
                        "mission as it is"}
    assert mission["verified"] == []


def test_a_ceiling_is_searched_upwards(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(feasibility, "designs",
                        lambda spec, backups=(): (value_of(spec) >= 2.3, None))
    monkeypatch.setattr(feasibility, "qualification",
                        lambda load, s, backups=(): {"qualified": value_of(s) >= 2.3,
                                                     "problems": []})
    r = search_knob(MACH, load)
    assert r["qualified"] and 2.3 <= r["value"] <= 2.3 + 2.0 / 64


def test_a_verification_in_which_nothing_deploys_is_refused_in_words() -> None:
    """No run deploys: the margins have no tail; the refusal says so, not 'nan' or 'inf'."""
    import math
    import re

    from sim.campaign.design import verification_problems

    check = {"runs": 10, "success_probability": 0.0, "failures": {"no_deploy_ground": 10},
             "margins": {"mach": {"tail": math.nan, "limit": 2.0, "margin": -math.inf},
                         "altitude_m": {"tail": math.nan, "limit": 1000.0,
                                        "margin": -math.inf}}}
    binding, problems = verification_problems(check)
    assert binding in check["margins"]
    assert problems == ["the designed set does not qualify in the closed-loop verification: "
                        "no run of the corridor deploys, so no limit has a 3-sigma tail"]
    assert not re.search(r"\b(nan|inf)\b", " ".join(problems), re.IGNORECASE)

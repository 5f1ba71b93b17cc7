"""``[site] elevation_m``: the ground at the landing site above the atmosphere's datum.

The run ends at the ground, the ``[qualification]`` altitude floor is above the ground,
and results carry the deploy altitude both above the datum and above the ground.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from chute.cli import main
from sim.closedloop.flight import run
from sim.closedloop.scenario import load_scenario, parse_settings
from sim.config import ConfigError

DESIGNED = "configs/fsw/pathfinder_class_designed.toml"


def _scenario(*settings: str):
    return load_scenario("pathfinder_class", fsw=DESIGNED,
                         overrides=parse_settings(list(settings)))


@pytest.fixture(scope="module")
def at_datum():
    return run(_scenario())


def test_without_a_site_the_ground_is_the_datum(at_datum) -> None:
    assert at_datum.site_elevation_m == 0.0
    assert at_datum.deploy_altitude_above_ground_m == at_datum.deploy_altitude_m


def test_the_floor_is_above_the_ground_and_both_altitudes_are_reported(at_datum) -> None:
    h = at_datum.deploy_altitude_m
    assert h is not None and h > 2500.0
    # the same flight (a site changes where the ground is, not the air above it) ...
    high = run(_scenario(f"site.elevation_m={h - 500.0!r}"))
    assert high.deploy_tick == at_datum.deploy_tick and high.deploy_altitude_m == h
    assert high.site_elevation_m == h - 500.0
    assert high.deploy_altitude_above_ground_m == pytest.approx(500.0, abs=1e-9)
    # ... fails its 1 km floor 500 m above that ground, and passes it above a lower one
    verdict = {v["name"]: v for v in high.verdicts}["altitude_m"]
    assert not verdict["passed"] and verdict["limit"] == pytest.approx(h + 500.0)
    low = run(_scenario(f"site.elevation_m={h - 1500.0!r}"))
    assert {v["name"]: v for v in low.verdicts}["altitude_m"]["passed"]
    assert low.passed


def test_the_run_ends_at_the_ground_of_the_site() -> None:
    # disarmed, nothing deploys: the vehicle falls to the ground, 2 km above the datum
    s = _scenario("site.elevation_km=2.0", "run.max_time_s=2000")
    s = s.with_overrides(commands=())
    r = run(s, history=True)
    assert not r.deployed and r.end_reason == "ground"
    h = r.history["altitude_m"]
    assert np.all(h[:-1] > 2000.0) and h[-1] <= 2000.0
    # one tick's fall, at most, past the ground
    assert h[-1] > 2000.0 - abs(np.diff(h)[-1]) - 1e-9


def test_an_impossible_site_is_refused_naming_every_problem(capsys) -> None:
    with pytest.raises(ConfigError) as exc:  # above Olympus Mons, and a second problem
        _scenario("site.elevation_km=30.5", "qualification.max_mach=-1")
    text = "\n".join(exc.value.problems)
    assert "[site]" in text and "elevation" in text and "max_mach" in text
    # a floor above the ground that is at the entry altitude leaves no deploy in the box
    with pytest.raises(ConfigError, match="the site's elevation 25000 m"):
        _scenario("site.elevation_km=25", "qualification.min_altitude_km=100")
    assert main(["run", "--scenario", "pathfinder_class", "--set",
                 "site.elevation_m=nan"]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_the_json_and_the_campaign_summary_carry_the_site(capsys, tmp_path) -> None:
    code = main(["run", "--scenario", "pathfinder_class", "--fsw", DESIGNED,
                 "--set", "site.elevation_m=-1200", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["site_elevation_m"] == -1200.0
    assert out["deploy_altitude_above_ground_m"] == pytest.approx(
        out["deploy_altitude_m"] + 1200.0, abs=1e-9)
    code = main(["campaign", "pathfinder-class", "--runs", "4", "--fsw", DESIGNED,
                 "--set", "site.elevation_m=-1200", "--out", str(tmp_path / "c"), "--json",
                 "--quiet"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["site_elevation_m"] == -1200.0

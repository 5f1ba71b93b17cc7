"""``[wind] table_km``: a wind profile over the rotating planet (issue 28).

The physics is checked against JSBSim in a uniform wind (``chute crosscheck jsbsim
--rotating``, tests/integration/test_jsbsim.py) and by the force it applies
(tests/unit/test_rotating.py); these are the scenario's contract.
"""

from __future__ import annotations

import json

import pytest

from chute.cli import main
from sim.closedloop.flight import run
from sim.closedloop.scenario import load_scenario, parse_settings
from sim.config import ConfigError

DESIGNED = "configs/fsw/pathfinder_class_designed.toml"
ROTATING = ("entry.model=rotating",)


def _scenario(*settings: str):
    return load_scenario("pathfinder_class", fsw=DESIGNED,
                         overrides=parse_settings([*ROTATING, *settings]))


@pytest.fixture(scope="module")
def calm():
    return run(_scenario())


def test_a_calm_profile_flies_as_no_wind_at_all(calm) -> None:
    still = run(_scenario("wind.table_km=[[0, 0, 0], [130, 0, 0]]"))
    assert still.deploy_tick == calm.deploy_tick
    assert still.deploy_velocity_mps == calm.deploy_velocity_mps
    assert still.deploy_mach == calm.deploy_mach


def test_a_tailwind_deploys_faster_over_the_ground_and_slower_through_the_air(calm) -> None:
    # Pathfinder's track is west-south-west: a 40 m/s wind toward 253.7 deg blows with it
    import math

    h = math.radians(253.67)
    east, north = 40.0 * math.sin(h), 40.0 * math.cos(h)
    windy = run(_scenario(f"wind.table_km=[[0, {east}, {north}], [130, {east}, {north}]]"))
    assert windy.deployed
    # the ground speed carries the wind; the canopy's Mach and q are the air's
    assert windy.deploy_velocity_mps > calm.deploy_velocity_mps + 20.0
    assert windy.deploy_mach < calm.deploy_mach + 0.02
    assert abs(windy.deploy_position["heading_deg"] - calm.deploy_position["heading_deg"]) < 1.0


def test_a_wind_that_cannot_be_flown_is_refused_naming_every_problem(capsys) -> None:
    with pytest.raises(ConfigError) as exc:  # the planar model, a gap below 20 km
        load_scenario("pathfinder_class", overrides=parse_settings(
            ["wind.table_km=[[20, 5, 0], [130, 5, 0]]"]))
    text = "\n".join(exc.value.problems)
    assert 'model = "rotating"' in text and "not extrapolated" in text
    with pytest.raises(ConfigError) as exc:
        _scenario("wind.table_km=[[0, 5, 0], [0, 5, 0], [130, 'x', 0]]")
    text = "\n".join(exc.value.problems)
    assert "row 3" in text and "three finite numbers" in text
    with pytest.raises(ConfigError, match="strictly increasing"):
        _scenario("wind.table_km=[[0, 5, 0], [0, 5, 0], [130, 5, 0]]")
    with pytest.raises(ConfigError, match="unknown key"):
        _scenario("wind.speed_mps=5")
    assert main(["run", "--scenario", "pathfinder_class", "--set",
                 "wind.table_km=[[0, 5, 0], [130, 5, 0]]"]) == 2
    err = capsys.readouterr().err
    assert 'model = "rotating"' in err and "Traceback" not in err


def test_a_lifting_vehicle_is_refused_a_wind() -> None:
    with pytest.raises(ConfigError, match="lift in a wind is not modelled"):
        _scenario("wind.table_km=[[0, 5, 0], [130, 5, 0]]", "plant.lift_to_drag=0.2")


def test_the_command_flies_a_wind(capsys) -> None:
    code = main(["run", "--scenario", "pathfinder_class", "--fsw", DESIGNED, "--json",
                 "--set", "entry.model=rotating",
                 "--set", "wind.table_km=[[0, -40, 25], [130, -40, 25]]"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["deploy_reason"] == "ratio" and out["model"] == "rotating"

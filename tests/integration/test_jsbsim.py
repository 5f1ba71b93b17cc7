"""JSBSim 1.3.3 on identical physics: the cross-check, the closed loop, bad input."""

from __future__ import annotations

import json

import pytest

from chute.cli import main
from sim.closedloop.flight import run
from sim.closedloop.scenario import load_scenario
from sim.config import ConfigError
from sim.jsbsim.crosscheck import LIMITS, CrossCase, compare, default_cases
from sim.jsbsim.plant import run_jsbsim


@pytest.mark.parametrize("case", [CrossCase("J", -60.0, 100.0), CrossCase("G", -60.0, 1000.0),
                                  CrossCase("us1962", -60.0, 100.0)],
                         ids=lambda c: c.name)
def test_crosscheck_cases_agree_within_the_limits(case: CrossCase) -> None:
    r = compare(case)
    assert r["passed"], r
    # far inside the limits: the physics is the same, only the integrators differ
    assert r["peak_rel"] < 1e-5 and r["altitude_m"] < 0.01


@pytest.mark.slow
def test_every_crosscheck_case(capfd: pytest.CaptureFixture[str]) -> None:
    assert len(default_cases()) >= 20
    assert main(["crosscheck", "jsbsim", "--json"]) == 0
    rows = json.loads(capfd.readouterr().out)
    assert len(rows) == len(default_cases()) and all(r["passed"] for r in rows)
    assert {"name", "passed", *LIMITS} <= set(rows[0])


@pytest.mark.parametrize("name", ["nominal", "F2", "F6"])
def test_flight_software_with_the_jsbsim_plant_deploys_on_the_same_tick(name: str) -> None:
    sc = load_scenario(name)
    a, b = run(sc), run_jsbsim(sc)
    assert b.deploy_tick is not None and abs(b.deploy_tick - a.deploy_tick) <= 1
    assert b.deploy_velocity_mps == pytest.approx(a.deploy_velocity_mps, rel=1e-5)
    assert [e["name"] for e in b.events] == [e["name"] for e in a.events]


def test_run_plant_jsbsim_json_is_clean(capfd: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--plant", "jsbsim", "--json"]) == 0
    out = capfd.readouterr().out  # fd-level: JSBSim's own prints would land here
    assert json.loads(out)["deploy_tick"] == 5423


def test_jitter_is_not_representable(capfd: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ConfigError, match="jitter"):
        run_jsbsim(load_scenario("F11"))
    assert main(["run", "--plant", "jsbsim", "--scenario", "F11"]) == 2
    assert "cannot represent" in capfd.readouterr().err


def test_wrong_jsbsim_version_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    import jsbsim

    from sim.jsbsim.plant import require_jsbsim

    monkeypatch.setattr(jsbsim, "__version__", "1.2.0")
    with pytest.raises(ConfigError, match=r"jsbsim==1\.3\.3; found 1\.2\.0"):
        require_jsbsim()


def test_flat_planet_is_refused_before_running() -> None:
    from sim.jsbsim.plant import check_representable

    case = load_scenario("nominal").case
    p = case.params()._replace(flat_planet=True)
    with pytest.raises(ConfigError, match="spherical planet"):
        check_representable(p, case.tables())


# ------------------------------------------------------------------ the rotating planet


def test_the_rotating_equations_agree_with_jsbsim_over_a_rotating_planet(
        capfd: pytest.CaptureFixture[str]) -> None:
    from sim.jsbsim.crosscheck import ROTATING_LIMITS

    assert main(["crosscheck", "jsbsim", "--rotating", "--json"]) == 0
    results = json.loads(capfd.readouterr().out)
    assert len(results) == 5 and all(r["passed"] for r in results)
    for r in results:
        for key, limit in ROTATING_LIMITS.items():
            assert r[key] <= limit, (r["name"], key)
        # the entry flew through its peak to Mach 1.5 (not a short, easy stretch)
        assert r["peak_decel_mps2"] > 100.0 and r["flown_s"] > 120.0


@pytest.mark.parametrize("left_out", ["rotation", "j2", "wind"])
def test_the_rotating_check_fails_when_jsbsim_leaves_a_term_out(left_out: str) -> None:
    # the check can fail: JSBSim without the planet's rotation, without J2, or without
    # the wind, against our equations with all three
    from sim.jsbsim.crosscheck import (
        ROTATING_LIMITS,
        RotatingCase,
        fly_rotating_pair,
        rotating_differences,
    )

    a, b, radius = fly_rotating_pair(RotatingCase("pathfinder_class", wind_mps=(-40.0, 25.0)),
                                     jsbsim_rotation=left_out != "rotation",
                                     jsbsim_j2=left_out != "j2",
                                     jsbsim_wind=left_out != "wind")
    got = rotating_differences(a, b, radius)
    failing = {k for k, v in got.items() if v > ROTATING_LIMITS[k]}
    assert "radius_m" in failing and "ground_m" in failing
    if left_out == "rotation":
        assert got["velocity_rel"] > 0.1  # 214 m/s of the planet's surface speed

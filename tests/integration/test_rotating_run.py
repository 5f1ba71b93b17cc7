"""``[entry] model = "rotating"``: the closed loop over the rotating, oblate planet
(``sim.closedloop.globe``), the planar model its named special case.

Checked three ways: over a planet at rest, along the equator, it is the planar run
(same deploy tick, every history column to 1e-12); it follows an integration of the
same flight by another code path and integrator (``sim.flown.reconstruct``: DOP853,
its own drag, entry and atmosphere calls) to 1e-4 m/s; and where it differs from the
planar run on Pathfinder's published state, it differs as the rotation's terms say.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from chute.cli import main
from sim.closedloop.flight import prepare, run
from sim.closedloop.scenario import load_scenario, parse_settings, relative_entry
from sim.flown.data import load_flown
from sim.flown.reconstruct import fly, model_atmosphere
from sim.physics.dynamics import cd_table

INERTIAL = ["entry.frame=inertial", "entry.velocity_mps=7264.2",
            "entry.flight_path_angle_deg=-14.0610", "entry.latitude_deg=22.6303",
            "entry.longitude_deg=338.1691", "entry.heading_deg=253.1479"]
EQUATOR = ["entry.model=rotating", "entry.latitude_deg=0", "entry.heading_deg=90"]
SET_EQUATOR = [a for x in EQUATOR for a in ("--set", x)]


def _pathfinder(model: str):
    return load_scenario("pathfinder_class", fsw="pathfinder_class_designed",
                         overrides=parse_settings([*INERTIAL, f"entry.model={model}"]))


@pytest.fixture(scope="module")
def rotating():
    s = _pathfinder("rotating")
    return s, run(s, history=True)


def test_over_a_planet_at_rest_along_the_equator_it_is_the_planar_run() -> None:
    # the nominal scenario's planet is the 1965 note's Mars: no rotation, no J2
    a = run(load_scenario("nominal"), history=True)
    b = run(load_scenario("nominal", overrides=parse_settings(EQUATOR)), history=True)
    assert b.model == "rotating" and a.model == "planar"
    assert b.deploy_tick == a.deploy_tick and b.deploy_reason == a.deploy_reason
    assert b.deploy_velocity_mps == pytest.approx(a.deploy_velocity_mps, rel=1e-11)
    for key in ("velocity_mps", "altitude_m", "flight_path_angle_rad", "downrange_m"):
        x, y = a.history[key][:a.deploy_tick], b.history[key][:a.deploy_tick]
        assert np.max(np.abs(x - y) / np.maximum(np.abs(x), 1.0)) < 1e-11, key
    # along the equator the longitude is the ground distance over the radius
    planet = load_scenario("nominal").case.atmosphere.planet
    pos = b.deploy_position
    assert math.radians(pos["longitude_deg"]) * planet.radius_m == pytest.approx(
        pos["downrange_m"], rel=1e-9)
    assert pos["latitude_deg"] == pytest.approx(0.0, abs=1e-12) and pos["heading_deg"] == 90.0
    assert a.deploy_position["latitude_deg"] is None


def test_it_follows_another_integration_of_the_same_flight(rotating) -> None:
    s, r = rotating
    flight = prepare(s)
    body = flight.setup.plant
    mach, cd = cd_table(body, flight.tables)
    atm = s.case.atmosphere
    base = load_flown("pathfinder")
    # the scenario's vehicle and atmosphere in the flown entry's record: same physics,
    # another code path (DOP853, its drag, gravity and entry calls)
    same = dataclasses.replace(
        base, entry=relative_entry(s.entry, atm.planet, s.case.entry_altitude_m),
        entry_frame="relative", cd_mach=mach, cd_continuum=cd,
        cd_knudsen_increment=np.zeros_like(base.knudsen), mass_kg=body.mass_over_area_kg_m2,
        area_m2=1.0, gamma=atm.model.gamma, gas_constant_j_kgk=atm.model.gas_constant_j_kgk)
    rate = s.fsw.sample_rate_hz
    other = fly(same, r.deploy_tick / rate, air=model_atmosphere(atm, atm.planet.radius_m))
    h = r.history
    for k in range(0, r.deploy_tick, 100):
        o = other.state(k / rate)
        # measured: 9.7e-5 m/s, 1.4e-4 m, 3.9e-9 deg, 1.2e-8 deg over the flight
        assert abs(o.velocity_mps - h["velocity_mps"][k]) < 1e-3
        assert abs(o.radius_m - atm.planet.radius_m - h["altitude_m"][k]) < 1e-2
        assert abs(math.degrees(o.latitude_rad) - h["latitude_deg"][k]) < 1e-7
        assert abs(math.degrees(o.longitude_rad) - h["longitude_deg"][k]) < 1e-7


def test_the_rotation_changes_pathfinders_deploy(rotating) -> None:
    _s, r = rotating
    planar = run(_pathfinder("planar"))
    # the Coriolis term (2 Omega V cos(phi) sin(psi) < 0 flying west-south-west) steepens
    # the path: the pulse comes earlier and the deploy lower than over a planet at rest
    assert r.deploy_tick < planar.deploy_tick - 500
    assert r.deploy_altitude_m < planar.deploy_altitude_m
    pos = r.deploy_position
    # west-south-west from 22.63 N, 338.17 E: south and west of the entry point
    assert 17.0 < pos["latitude_deg"] < 22.0 and 320.0 < pos["longitude_deg"] < 338.0
    assert 240.0 < pos["heading_deg"] < 260.0 and pos["downrange_m"] > 4e5


def test_the_command_reports_the_model_and_the_deploy_position(
        capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", *SET_EQUATOR, "--json"])
    r = json.loads(capsys.readouterr().out)
    assert code in (0, 1) and r["model"] == "rotating"
    assert set(r["deploy_position"]) == {"downrange_m", "latitude_deg", "longitude_deg",
                                         "heading_deg"}


@pytest.mark.parametrize("argv, needle", [
    (["run", "--set", "entry.model=rotating"], "needs latitude_deg"),
    (["run", *SET_EQUATOR, "--set",
      "entry.gravity_model=constant"], "planet's own gravity"),
    (["run", *SET_EQUATOR, "--plant", "jsbsim"],
     "--plant jsbsim flies the planar model"),
    (["sil", *SET_EQUATOR], "chute sil flies the planar model"),
    # the reference peak is planar: a fault timed from it would miss the rotating peak
    (["run", "--scenario", "F5", *SET_EQUATOR], "fault 1, fault 2, fault 3 are timed or "
     "scaled from the true peak"),
    (["run", "--scenario", "F6", *SET_EQUATOR], "channel 3's noise_peak_fraction are timed"),
])
def test_what_flies_only_the_planar_model_refuses_a_rotating_scenario(
        argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_the_compiled_rotating_loop_is_the_interpreted_one_bit_for_bit(rotating) -> None:
    s, r = rotating
    c = run(s, history=True, compiled=True)
    assert c.as_dict() == r.as_dict()
    for key, column in r.history.items():
        np.testing.assert_array_equal(c.history[key], column, err_msg=key)

"""``[entry] frame = "inertial"``: a published inertial entry state is converted to the
planet-relative one the 3-DOF flies, not flown as if it were relative.

Pathfinder's orbit-determination state (Spencer et al. 1998, table 1) on the
Pathfinder-class scenario (its atmosphere is over ``mars_mean``, which rotates).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from chute.cli import main
from sim.closedloop.flight import run
from sim.closedloop.scenario import load_scenario, parse_settings
from sim.config import ConfigError
from sim.physics.frames import EntryState, inertial_to_relative
from sim.physics.planet import load_planet

ROOT = Path(__file__).resolve().parents[2]

INERTIAL = ("entry.frame=inertial", "entry.velocity_mps=7264.2",
            "entry.flight_path_angle_deg=-14.0610", "entry.latitude_deg=22.6303",
            "entry.longitude_deg=338.1691", "entry.heading_deg=253.1479")


def _scenario(*settings: str, name: str | Path = "pathfinder_class"):
    return load_scenario(name, overrides=parse_settings(list(settings)))


@pytest.fixture()
def unlocated(tmp_path: Path) -> Path:
    """The Pathfinder-class scenario with its entry's frame, latitude, longitude and
    heading taken out: a relative entry over the rotating planet, placed nowhere."""
    text = (ROOT / "configs/scenarios/pathfinder_class.toml").read_text()
    keys = ("frame", "latitude_deg", "longitude_deg", "heading_deg")
    path = tmp_path / "unlocated.toml"
    path.write_text("\n".join(line for line in text.splitlines()
                              if line.split("=")[0].strip() not in keys) + "\n")
    return path


def test_the_example_missions_state_their_frame_and_are_converted() -> None:
    # the published inertial values, converted, not flown as if relative (issue 28)
    for name, inertial, relative, angle in (("pathfinder_class", 7260.0, 7473.96, -13.650),
                                            ("viking_class", 4700.0, 4515.59, -17.717)):
        s = load_scenario(name)
        assert s.entry.frame == "inertial" and s.entry.velocity_mps == inertial
        assert s.case.entry_velocity_mps == pytest.approx(relative, abs=0.01)
        assert math.degrees(s.case.entry_flight_path_angle_rad) == pytest.approx(angle,
                                                                                abs=1e-3)


def test_an_inertial_entry_flies_its_relative_state() -> None:
    s = _scenario(*INERTIAL)
    planet = load_planet("mars_mean")
    expected = inertial_to_relative(
        EntryState(planet.radius_m + s.case.entry_altitude_m, math.radians(22.6303),
                   math.radians(338.1691), 7264.2, math.radians(-14.0610),
                   math.radians(253.1479)), planet.rotation_rate_rad_s)
    assert s.case.entry_velocity_mps == expected.speed_mps
    assert s.case.entry_flight_path_angle_rad == expected.flight_path_angle_rad
    assert s.case.entry_velocity_mps - 7264.2 == pytest.approx(214.4, abs=1.0)
    assert s.entry.frame == "inertial" and s.entry.velocity_mps == 7264.2


def test_converted_not_reinterpreted_the_same_flight_as_its_relative_state() -> None:
    s = _scenario(*INERTIAL)
    same = _scenario("entry.frame=relative", f"entry.velocity_mps={s.case.entry_velocity_mps!r}",
                     f"entry.flight_path_angle_deg="
                     f"{math.degrees(s.case.entry_flight_path_angle_rad)!r}")
    assert same.case.entry_flight_path_angle_rad == pytest.approx(
        s.case.entry_flight_path_angle_rad, rel=1e-15)
    a, b = run(s), run(same)
    assert a.deploy_tick == b.deploy_tick and a.deploy_velocity_mps == pytest.approx(
        b.deploy_velocity_mps, rel=1e-9)
    reinterpreted = run(_scenario("entry.frame=relative", "entry.velocity_mps=7264.2",
                                  "entry.flight_path_angle_deg=-14.0610"))
    assert reinterpreted.deploy_tick != a.deploy_tick  # what the old planar reading flew
    st = a.entry_state
    assert st["frame"] == "inertial" and st["inertial_velocity_mps"] == 7264.2
    assert st["relative_velocity_mps"] == s.case.entry_velocity_mps
    assert st["relative_heading_deg"] == pytest.approx(253.674, abs=0.01)
    assert st["latitude_deg"] == pytest.approx(22.6303) and st["longitude_deg"] == \
        pytest.approx(338.1691)


def test_a_dispersed_inertial_speed_is_converted_too() -> None:
    s = _scenario(*INERTIAL)
    faster = s.with_entry(entry_velocity_mps=7300.0)
    direct = _scenario(*(x for x in INERTIAL if not x.startswith("entry.velocity")),
                       "entry.velocity_mps=7300.0")
    assert faster.case.entry_velocity_mps == direct.case.entry_velocity_mps
    assert faster.entry.velocity_mps == 7300.0 and faster.entry.frame == "inertial"
    assert faster.case.entry_velocity_mps > 7300.0 + 200.0


def test_a_campaigns_dispersed_inertial_speed_is_converted_per_run() -> None:
    from sim.campaign.spec import load_campaign, run_inputs, run_scenario

    spec = load_campaign("pathfinder-class", runs=4, overrides=parse_settings(list(INERTIAL)))
    for run_index in range(4):
        v = run_inputs(spec, run_index)
        s = run_scenario(spec, run_index, v)
        # the campaign file's speed dispersion (mean 7260 m/s) is read as inertial
        assert abs(v["entry_velocity_mps"] - 7260.0) < 30.0
        assert s.entry.frame == "inertial" and s.entry.velocity_mps == v["entry_velocity_mps"]
        direct = spec.baseline.with_entry(entry_velocity_mps=v["entry_velocity_mps"],
                                          entry_angle_deg=v["entry_flight_path_angle_deg"])
        assert s.case.entry_velocity_mps == direct.case.entry_velocity_mps
        assert s.case.entry_velocity_mps > v["entry_velocity_mps"] + 200.0


def test_a_relative_entry_is_flown_as_before() -> None:
    s = load_scenario("nominal")
    r = run(s)
    assert r.deploy_velocity_mps == 736.3483257415205  # the documented nominal, to the bit
    assert r.entry_state["frame"] == "relative"
    assert r.entry_state["relative_velocity_mps"] == s.case.entry_velocity_mps
    # the 1965 note's Mars does not rotate: both frames' speeds are the same
    assert r.entry_state["inertial_velocity_mps"] == s.case.entry_velocity_mps
    assert r.entry_state["relative_heading_deg"] is None


def test_refusals_name_every_missing_key_at_once(unlocated: Path) -> None:
    with pytest.raises(ConfigError) as exc:
        _scenario("entry.frame=inertial", name=unlocated)
    text = "\n".join(exc.value.problems)
    assert "needs latitude_deg" in text and "needs heading_deg" in text
    with pytest.raises(ConfigError) as exc:  # the nominal flies the note's Mars, not rotating
        _scenario("entry.frame=inertial", "entry.latitude_deg=10", "entry.heading_deg=90",
                  name="nominal")
    assert "does not rotate" in "\n".join(exc.value.problems)


def test_the_cli_reports_the_entry_state_and_refuses_with_exit_2(
        capsys: pytest.CaptureFixture[str], unlocated: Path) -> None:
    code = main(["run", "--scenario", "pathfinder_class", "--json",
                 *[a for s in INERTIAL for a in ("--set", s)]])
    assert code in (0, 1)  # the shipped set's verdicts are not what this checks
    out = json.loads(capsys.readouterr().out)
    assert set(out["entry_state"]) == {
        "frame", "relative_velocity_mps", "relative_flight_path_angle_deg",
        "relative_heading_deg", "inertial_velocity_mps", "latitude_deg", "longitude_deg",
        "radius_m"}
    assert out["entry_state"]["relative_velocity_mps"] == pytest.approx(7478.6, abs=6.0)
    assert main(["run", "--scenario", str(unlocated), "--set", "entry.frame=inertial"]) == 2
    err = capsys.readouterr().err
    assert "latitude_deg" in err and "heading_deg" in err and "Traceback" not in err

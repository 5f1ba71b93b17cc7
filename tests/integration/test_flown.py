"""``chute flown pathfinder``: Mars Pathfinder flown again and its accelerometer through the
trigger, checked against the flight's own numbers.

Three kinds of check:

* the shipped data against themselves and against what was published: the measured
  peak is the one published (155.38 m/s^2 at 77.52 s), the atmosphere obeys the gas law
  with the archive's molecular weight, and the drag coefficient traced back from the
  data (CD = 2 m a / (rho A V^2)) is the table's, so no column was mistyped;
* the flight against the reconstruction and the measurement: the issue's targets
  (altitude rms <= 0.1 km, speed rms <= 10 m/s, deceleration rms <= 1 %, peak within
  0.5 % and 0.3 s) and today's numbers as regressions, with the tolerance that says how
  far each may move; the modelling each needs (rotation, J2, the frame conversion);
* the trigger on the record: the designed Pathfinder-class set deploys by ratio, after
  the flown deploy, as it does on the simulated trajectory.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from chute.cli import main
from sim.config import ConfigError
from sim.flown.data import load_flown
from sim.flown.reconstruct import drag_coefficient, fly
from sim.flown.replay import held_record
from sim.flown.report import flown_report
from sim.fsw_config import check_fsw_values, load_fsw_values
from sim.sensors.record import read_accel_record

G0 = 9.80665


@pytest.fixture(scope="module")
def entry():
    return load_flown("pathfinder")


@pytest.fixture(scope="module")
def report(entry):
    params = check_fsw_values(load_fsw_values(entry.default_fsw), "fsw")
    return flown_report(entry, params, entry.default_fsw)


# ------------------------------------------------------------------ the data


def test_the_record_is_32_hz_and_its_peak_is_the_published_one(entry) -> None:
    r = entry.record
    assert r.time_s.size == 4800
    assert np.allclose(np.diff(r.time_s), 1.0 / 32.0, atol=1e-9)
    k = int(np.argmax(r.axial_mps2))
    # Spencer et al. 1998 / the PDS label: 155.38 m/s^2 at 77.52 s after entry interface
    assert r.axial_mps2[k] == pytest.approx(entry.measured_peak_mps2, abs=0.005)
    assert entry.after_entry_s(r.time_s[k]) == pytest.approx(entry.measured_peak_time_s,
                                                             abs=0.005)
    assert int(r.replaced.sum()) == 32  # two range switches of 16 samples in the span


def test_the_published_entry_state_converts_to_the_relative_one(entry) -> None:
    rel = entry.relative_entry
    assert rel.speed_mps == pytest.approx(7478.63, abs=0.01)
    assert math.degrees(rel.flight_path_angle_rad) == pytest.approx(-13.6499, abs=1e-4)
    assert math.degrees(rel.heading_rad) == pytest.approx(253.6746, abs=1e-4)


def test_the_shipped_atmosphere_obeys_the_gas_law(entry) -> None:
    # below 100 km the archive's mean molecular weight is 43.49 kg/kmol: p = rho R T there
    # to the printed digits (5 significant figures); a mistyped cell breaks it
    rec = entry.reconstruction
    low = (rec.radius_m - entry.landing_site_radius_m) < 100e3
    gas = rec.density_kg_m3 * entry.gas_constant_j_kgk * rec.temperature_k / rec.pressure_pa
    assert low.sum() > 500
    assert np.max(np.abs(gas[low] - 1.0)) < 2e-4  # 9.8e-5 today


def test_the_drag_table_is_the_drag_the_data_trace_back(entry) -> None:
    # CD = 2 m a / (rho A V^2) from the record, the archive's density and the integrated
    # speed, against the table at the data's own Mach and Knudsen numbers, in the continuum
    # below 62 km where the table was read (the table reproduces the traced values to
    # 0.12 % rms, its author says; the 40 g range switch is 1.7 % at worst)
    from sim.flown.reconstruct import AirState, knudsen_number

    rec = entry.reconstruction
    t = rec.time_s
    a = held_record(entry.record.time_s, entry.record.axial_mps2)
    rows = (t > entry.record.time_s[0]) & (t < entry.archive_time_s(entry.mortar_fire_s))
    traced, table = [], []
    for k in np.flatnonzero(rows):
        air = AirState(rec.density_kg_m3[k], rec.pressure_pa[k], rec.temperature_k[k], False)
        kn = knudsen_number(entry, air)
        if kn > 5e-3:
            continue
        v = rec.speed_mps[k]
        traced.append(2 * entry.mass_kg * a(t[k]) / (rec.density_kg_m3[k] * entry.area_m2 * v * v))
        mach = v / math.sqrt(entry.gamma * entry.gas_constant_j_kgk * rec.temperature_k[k])
        table.append(drag_coefficient(entry, mach, kn))
    ratio = np.array(traced) / np.array(table)
    assert len(ratio) > 400
    # today 0.121 % rms, median 0.038 %, 1.77 % at worst (at the 40 g switch)
    assert np.sqrt(np.mean((ratio - 1) ** 2)) < 0.002
    assert np.median(np.abs(ratio - 1)) < 0.001
    assert np.count_nonzero(np.abs(ratio - 1) > 0.01) <= 3


def test_a_damaged_folder_is_refused_naming_every_problem(tmp_path: Path) -> None:
    from sim.config import configs_dir

    folder = tmp_path / "broken"
    shutil.copytree(configs_dir("flown") / "pathfinder", folder)
    lines = (folder / "acceleration.csv").read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("70.03100"))
    lines[at] = "70.03100,abc,0"
    lines[at + 5] = lines[at + 5].split(",")[0] + ",inf,0"
    lines[at + 9], lines[at + 10] = lines[at + 10], lines[at + 9]
    (folder / "acceleration.csv").write_text("\n".join(lines) + "\n")
    toml = (folder / "flight.toml").read_text().replace("mass_kg = 585.3", "mass_kg = -1")
    (folder / "flight.toml").write_text(toml)
    with pytest.raises(ConfigError) as err:
        load_flown(folder)
    text = str(err.value)
    assert "mass_kg" in text
    # the TOML problem stops the CSVs being read; fixed, the CSVs' problems come together
    (folder / "flight.toml").write_text(toml.replace("mass_kg = -1", "mass_kg = 585.3"))
    with pytest.raises(ConfigError) as err:
        load_flown(folder)
    text = str(err.value)
    assert "'abc' is not a number" in text and "inf is not finite" in text
    with pytest.raises(ConfigError, match="times must be strictly increasing"):
        read_accel_record(_without(folder / "acceleration.csv", "abc", "inf"))


def _without(path: Path, *bad: str) -> Path:
    lines = [line for line in path.read_text().splitlines() if not any(b in line for b in bad)]
    path.write_text("\n".join(lines) + "\n")
    return path


# ------------------------------------------------------------------ the flight


def test_the_flight_meets_the_targets(report) -> None:
    tr = report.result["trajectory"]
    # the targets
    assert tr["altitude_rms_m"] <= 100.0
    assert tr["speed_rms_mps"] <= 10.0
    assert tr["deceleration_rms_fraction"] <= 0.01
    assert abs(tr["peak_deceleration_mps2"] / tr["measured_peak_deceleration_mps2"] - 1) < 0.005
    assert abs(tr["peak_time_s"] - tr["measured_peak_time_s"]) < 0.3
    # and today's numbers (45.3 m, 4.20 m/s, 0.369 %, 155.363 m/s^2 at 77.77 s): these
    # bands are the regressions, each a few times what an integrator or platform can move
    assert tr["altitude_rms_m"] == pytest.approx(45.3, abs=2.0)
    assert tr["speed_rms_mps"] == pytest.approx(4.20, abs=0.2)
    assert tr["deceleration_rms_fraction"] == pytest.approx(0.00369, abs=0.0002)
    assert tr["peak_deceleration_mps2"] == pytest.approx(155.363, abs=0.05)
    assert tr["peak_time_s"] == pytest.approx(77.77, abs=0.02)
    at = tr["at_flown_deploy"]
    assert at["velocity_mps"] == pytest.approx(at["reconstructed_velocity_mps"], abs=2.0)
    assert at["altitude_above_ground_m"] == pytest.approx(
        at["reconstructed_altitude_above_ground_m"], abs=60.0)
    assert at["altitude_above_ground_m"] - at["altitude_m"] == pytest.approx(982.0, abs=1e-6)


def test_the_integrator_has_converged(entry) -> None:
    a, b = fly(entry, 200.0), fly(entry, 200.0, rtol=1e-8)
    for t in np.arange(0.0, 200.0, 1.0):
        assert abs(a.state(t).radius_m - b.state(t).radius_m) < 0.1
        assert abs(a.state(t).velocity_mps - b.state(t).velocity_mps) < 0.05


def _rms_speed(entry, traj) -> float:
    rec = entry.reconstruction
    t = entry.after_entry_s(rec.time_s)
    rows = (t >= 0) & (t <= entry.mortar_fire_s)
    v = np.array([traj.state(x).velocity_mps for x in t[rows]])
    return float(np.sqrt(np.mean((v - rec.speed_mps[rows]) ** 2)))


def test_the_rotating_planet_and_the_frame_conversion_are_what_make_it_fit(entry) -> None:
    planet = entry.planet
    still = dataclasses.replace(planet, rotation_rate_rad_s=0.0, j2=0.0)
    # the old planar reading: the inertial speed flown as relative, over a planet at rest
    old = dataclasses.replace(entry, planet=still)
    assert _rms_speed(entry, fly(old, 170.0)) > 100.0
    # the relative state over a planet at rest: the Coriolis term left out
    rel = dataclasses.replace(entry, planet=still, entry=entry.relative_entry,
                              entry_frame="relative")
    assert _rms_speed(entry, fly(rel, 170.0)) > 100.0
    # J2 is worth about a metre per second here
    flat = dataclasses.replace(entry, planet=dataclasses.replace(planet, j2=0.0))
    assert _rms_speed(entry, fly(flat, 170.0)) > _rms_speed(entry, fly(entry, 170.0)) + 0.5


def test_a_climatology_costs_what_the_anchor_found(entry) -> None:
    params = check_fsw_values(load_fsw_values(entry.default_fsw), "fsw")
    gram = flown_report(entry, params, entry.default_fsw, atmosphere="marsgram_ref").result
    tr = gram["trajectory"]
    assert gram["atmosphere"] == "marsgram_ref"
    # tens of times the flight atmosphere's errors (the anchor's MCD run: 145 m/s, 11 %)
    assert 50.0 < tr["speed_rms_mps"] < 200.0
    assert 0.05 < tr["deceleration_rms_fraction"] < 0.2


# ------------------------------------------------------------------ the trigger


def test_the_designed_set_deploys_by_ratio_on_the_flown_record(report) -> None:
    tg = report.result["trigger"]
    assert tg["deploy_reason"] == "ratio" and tg["simulated"]["deploy_reason"] == "ratio"
    assert tg["flown_deploy_time_s"] == 169.6
    # its ratio (0.0516) is below the flown one (0.0567 of the measured peak): later
    assert tg["measured_ratio_at_flown_deploy"] == pytest.approx(0.05674, abs=2e-4)
    assert 169.6 < tg["deploy_time_s"] < 180.0
    assert tg["deploy_time_s"] == pytest.approx(tg["simulated"]["deploy_time_s"], abs=0.5)
    # the record is read up to the mortar's recoil, then continued
    assert tg["mortar_recoil_s"] == pytest.approx(171.42, abs=0.02)
    assert tg["continued_with_simulation"] and abs(tg["continuation_scale"] - 1) < 0.01
    assert tg["held_peak_mps2"] == pytest.approx(report.result["trajectory"][
        "measured_peak_deceleration_mps2"], rel=0.002)


# ------------------------------------------------------------------ the command


def test_the_json_has_the_interface_keys(capsys: pytest.CaptureFixture[str],
                                         tmp_path: Path) -> None:
    png = tmp_path / "pf.png"
    assert main(["flown", "pathfinder", "--json", "--plot", str(png)]) == 0
    r = json.loads(capsys.readouterr().out)
    assert {"altitude_rms_m", "speed_rms_mps", "deceleration_rms_fraction",
            "peak_deceleration_mps2", "peak_time_s", "measured_peak_deceleration_mps2",
            "measured_peak_time_s", "at_flown_deploy"} <= set(r["trajectory"])
    assert {"time_s", "velocity_mps", "altitude_m", "mach", "dynamic_pressure_pa",
            "reconstructed_velocity_mps", "reconstructed_altitude_m"} <= set(
        r["trajectory"]["at_flown_deploy"])
    assert {"deploy_time_s", "deploy_reason", "flown_deploy_time_s",
            "measured_ratio_at_flown_deploy", "simulated"} <= set(r["trigger"])
    assert {"frame", "relative_velocity_mps", "relative_flight_path_angle_deg",
            "relative_heading_deg", "inertial_velocity_mps", "latitude_deg", "longitude_deg",
            "radius_m"} == set(r["entry_state"])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_usage_names_every_problem_and_writes_nothing(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    png = tmp_path / "x.png"
    code = main(["flown", "nosuch", "--fsw", "nope", "--atmosphere", "zz", "--plot",
                 str(tmp_path / "missing" / "x.png")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    for needle in ("nosuch", "nope", "--atmosphere zz", "--plot"):
        assert needle in err
    assert not png.exists()

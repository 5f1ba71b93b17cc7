"""chute fsw design --mission: the examples qualify, an infeasible box names its binding limit
and writes nothing, and the designed file round-trips through --fsw."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from chute.cli import main

pytestmark = pytest.mark.slow


def design(capfd: pytest.CaptureFixture[str], mission: str, out: Path, runs: int = 60,
           extra: tuple[str, ...] = ("--preliminary",)) -> tuple[int, dict]:
    # fewer runs than the 3-sigma tails need (741): a draft (README's walkthrough flies
    # the qualified one)
    rc = main(["fsw", "design", "--mission", mission, "--runs", str(runs), "--out", str(out),
               "--json", *extra])
    text = capfd.readouterr().out
    return rc, json.loads(text) if text.strip() else {}


@pytest.mark.parametrize("mission", ["pathfinder-class", "viking-class"])
def test_the_design_qualifies_the_example_corridors(capfd: pytest.CaptureFixture[str],
                                                    tmp_path: Path, mission: str) -> None:
    out = tmp_path / "p.toml"
    rc, rep = design(capfd, mission, out)
    assert rc == 0, rep.get("problems")
    assert out.is_file()
    assert rep["preliminary"] is True and rep["qualified"] is False
    assert "PRELIMINARY, not qualified: 60 runs" in out.read_text()
    v = rep["verification"]
    assert v["runs"] == 60 and v["success_probability"] == 1.0
    assert set(v["deploy_reasons"]) == {"ratio"}
    for name, m in v["margins"].items():
        assert m["margin"] >= 0.0, (name, m)
    # the shipped (note-tuned) parameters do not fly this corridor
    assert rep["starting"]["success_probability"] < 0.5
    assert set(rep["parameters"]) >= {"deploy_ratio", "aoa_bias", "backup_delay_s",
                                      "arm_timeout_s", "onset_threshold_mps2", "min_peak_mps2"}
    for k in ("deploy_ratio", "backup_delay_s", "onset_threshold_mps2"):
        assert "rule" in rep["rationale"][k]
    # the file holds the designed values, a comment on each derived one
    values = tomllib.loads(out.read_text())
    for k, x in rep["parameters"].items():
        assert values[k] == x
    assert out.read_text().count("\n# ") >= 8
    sens = rep["sensitivity"]["outputs"]["deploy_velocity_mps"]
    assert sens["ranking"] and sens["r2"] is not None


def test_an_infeasible_box_exits_1_naming_the_binding_limit(capfd: pytest.CaptureFixture[str],
                                                            tmp_path: Path) -> None:
    scen = tmp_path / "tight.toml"
    scen.write_text('base = "pathfinder_class"\n[qualification]\nmax_mach = 0.9\n')
    camp = tmp_path / "tight-campaign.toml"
    src = (Path(__file__).parents[2] / "configs" / "campaigns" / "pathfinder-class.toml")
    camp.write_text(src.read_text().replace('scenario = "pathfinder_class"',
                                            f'scenario = "{scen}"'))
    out = tmp_path / "never.toml"
    rc, rep = design(capfd, str(camp), out, runs=20)
    assert rc == 1
    assert rep["qualified"] is False and rep["binding_limit"] == "mach"
    assert any("mach" in p and "beyond" in p for p in rep["problems"])
    assert not out.exists()


def test_the_designed_file_flies_through_fsw(capfd: pytest.CaptureFixture[str],
                                             tmp_path: Path) -> None:
    out = tmp_path / "p.toml"
    rc, _ = design(capfd, "pathfinder-class", out, runs=30)
    assert rc == 0
    assert main(["run", "--scenario", "pathfinder_class", "--fsw", str(out), "--json"]) == 0
    run = json.loads(capfd.readouterr().out)
    assert run["deploy_reason"] == "ratio" and run["passed"]
    assert main(["run", "--scenario", "pathfinder_class", "--json"]) == 1
    shipped = json.loads(capfd.readouterr().out)
    assert shipped["deploy_reason"] != "ratio" or not shipped["passed"]


def test_design_usage_errors_exit_2(capfd: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["fsw", "design", "--mission", "pathfinder-class"]) == 2
    assert "--out" in capfd.readouterr().err
    assert main(["fsw", "design", "--mission", "pathfinder-class", "--out",
                 str(tmp_path / "x.txt"), "--max-deploy-velocity-mps", "400"]) == 2
    err = capfd.readouterr().err
    assert ".toml" in err and "give one" in err
    assert main(["fsw", "design", "--mission", "no-such-mission", "--out",
                 str(tmp_path / "x.toml")]) == 2


def test_fsw_design_takes_set_as_the_other_commands_do(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    """``--set`` lays a key over the mission's baseline before the design flies: a floor
    above the entry is refused at once, naming the setting, and nothing is written."""
    from chute.cli import main

    out = tmp_path / "set.toml"
    code = main(["fsw", "design", "--mission", "pathfinder-class", "--runs", "10",
                 "--preliminary", "--out", str(out), "--set", "qualification.min_altitude_km=500"])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert "with qualification.min_altitude_km=500" in err
    assert "at or above the entry altitude" in err


def test_a_corridor_with_invalid_draws_is_designed_from_its_valid_runs(
        capfd: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """Invalid draws (a noise density dispersed partly below zero) never crash or refuse a
    design: the truth corridor and the verification count them apart, with their reasons,
    and judge the valid runs alone."""
    src = (Path(__file__).parents[2] / "configs" / "campaigns" / "pathfinder-class.toml")
    text = src.read_text()
    wide = text.replace('accel_noise_density_ug_rthz = { distribution = "uniform", low = 50.0, '
                        'high = 300.0 }', 'accel_noise_density_ug_rthz = { distribution = '
                        '"uniform", low = -100.0, high = 300.0 }')
    assert wide != text
    camp = tmp_path / "wide.toml"
    camp.write_text(wide)
    rc, rep = design(capfd, str(camp), tmp_path / "p.toml", runs=40)
    assert rc == 0, rep.get("problems")
    bad = rep["invalid_draws"]
    assert bad["count"] > 0
    assert bad["reasons"] and all("accel_noise_density" in r and "<drawn>" in r
                                  for r in bad["reasons"])
    v = rep["verification"]
    assert v["invalid_draws"]["count"] == bad["count"]
    assert v["runs"] == 40 and v["runs_counted"] == 40 - bad["count"]
    assert v["success_probability"] == 1.0 and "invalid_input" not in v["failures"]

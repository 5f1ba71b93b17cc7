"""``chute run``, ``chute scenario`` and ``chute fsw`` from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from chute.cli import main

RUN_KEYS = {"deploy_tick", "deploy_time_s", "deploy_velocity_mps", "deploy_altitude_m",
            "deploy_mach", "deploy_dynamic_pressure_pa", "deploy_reason", "peak_decel_mps2",
            "events", "verdicts"}


def test_run_json_has_the_interface_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert RUN_KEYS <= set(out)
    assert out["deploy_reason"] == "ratio" and out["deploy_tick"] == 5423
    assert [e["name"] for e in out["events"]][-1] == "DEPLOY_RATIO"
    assert all(v["passed"] for v in out["verdicts"])


def test_run_overrides_and_fault(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--atmosphere", "G", "--entry-angle-deg", "-90", "--json"]) == 0
    g = json.loads(capsys.readouterr().out)
    assert g["deploy_velocity_mps"] > 900.0  # G deploys faster (Table 1: 3253 ft/s at 12%)
    assert main(["run", "--fault", "F1", "--json"]) == 0
    f1 = json.loads(capsys.readouterr().out)
    assert f1["deploy_reason"] == "arm_timeout" and "SIGN" in f1["faults"]


def test_run_plot_is_written(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "run.png"
    assert main(["run", "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "DEPLOY (ratio)" in capsys.readouterr().out


@pytest.mark.parametrize("argv,needle", [
    (["run", "--atmosphere", "Z"], "unknown atmosphere 'Z'"),
    (["run", "--plot", "out.jpg"], "must end in .png"),
    (["run", "--fault", "F99"], "unknown scenario 'F99'"),
    (["run", "--entry-angle-deg", "-120"], "out of range"),
    (["run", "--scenario", "nope.toml"], "scenario file not found"),
    (["scenario", "F99"], "unknown fault scenario 'F99'"),
])
def test_bad_usage_exits_2_and_names_the_problem(argv, needle, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    assert needle in capsys.readouterr().err


def test_bad_scenario_keys_all_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "nominal"\n[imu]\nbias = 1.0\nnoise_density_mps2_rthz = -1\n'
                   '[[faults]]\nkind = "melt"\nstart_s = 0\n[[commands]]\ntime_s = 1\n'
                   'command = "launch"\n')
    png = tmp_path / "x.png"
    assert main(["run", "--scenario", str(bad), "--plot", str(png)]) == 2
    err = capsys.readouterr().err
    for needle in ("'bias' has no unit", "'noise_density_mps2_rthz' = -1", "'melt'",
                   "'launch'"):
        assert needle in err
    assert not png.exists()


def test_scenario_list_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenario", "list"]) == 0
    listing = capsys.readouterr().out
    assert all(f"F{i} " in listing for i in range(1, 16))
    assert "F11-link" in listing
    assert main(["scenario", "F4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out[0]["id"] == "F4" and out[0]["passed"] is True
    assert {"name", "expected", "got", "passed"} <= set(out[0]["checks"][0])


def test_fsw_params_markdown_and_design(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fsw", "params", "--markdown"]) == 0
    md = capsys.readouterr().out
    assert md == (Path(__file__).resolve().parents[2] / "docs" / "parameters.md").read_text()
    assert main(["fsw", "design", "--max-deploy-velocity-mps", "741.7", "--aoa-bias", "0",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["deploy_ratio"] == pytest.approx(0.12, rel=1e-3)
    assert main(["fsw", "design", "--max-deploy-velocity-mps", "6000"]) == 2


def test_the_corridor_design_options_are_refused_without_a_mission(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """Eq 7's design takes none of --mission's options: each given is named, none ignored,
    and nothing is written."""
    out = tmp_path / "p.toml"
    assert main(["fsw", "design", "--max-deploy-velocity-mps", "400", "--out", str(out),
                 "--runs", "5", "--set", "qualification.max_mach=2", "--compare",
                 "--no-alternatives", "--preliminary"]) == 2
    err = capsys.readouterr().err
    for flag in ("--out", "--runs", "--set", "--compare", "--no-alternatives",
                 "--preliminary"):
        assert flag in err, flag
    assert "only with --mission" in err and not out.exists()

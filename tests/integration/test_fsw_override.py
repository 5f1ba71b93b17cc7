"""``--fsw FILE`` flies a parameter file instead of the scenario's: on ``chute run``
and ``chute sil`` it is the same as a scenario naming that file, and a campaign's
manifest and summary record it with the hash of its values (which key the results)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from chute.cli import main
from sim.campaign.runner import run_campaign
from sim.campaign.spec import load_campaign
from sim.fsw_config import fsw_hash, load_fsw_values

CAMPAIGN = """
description = "fsw override test"
scenario = "nominal"
runs = 4
seed = 5
chunk_size = 2

[run]
stop_after_deploy_s = 0.0

[dispersions]
entry_flight_path_angle_deg = { distribution = "uniform", low = -65.0, high = -55.0 }
"""


def params_file(tmp_path: Path, ratio: float) -> Path:
    p = tmp_path / f"ratio{ratio:g}.toml"
    p.write_text(f'description = "a later deploy"\ndeploy_ratio = {ratio}\naoa_bias = 0.0\n')
    return p


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict]:
    code = main(list(argv))
    out = capsys.readouterr().out
    return code, json.loads(out)


def test_run_fsw_equals_a_scenario_that_names_the_file(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    f = params_file(tmp_path, 0.08)
    scen = tmp_path / "mine.toml"
    scen.write_text(f'base = "nominal"\nfsw = "{f}"\n')
    code_a, a = run_json(capsys, "run", "--fsw", str(f), "--json")
    code_b, b = run_json(capsys, "run", "--scenario", str(scen), "--json")
    _, c = run_json(capsys, "run", "--json")
    assert code_a == code_b and a["fsw"] == str(f)
    assert {k: v for k, v in a.items() if k != "scenario"} == \
        {k: v for k, v in b.items() if k != "scenario"}
    assert a["deploy_tick"] > c["deploy_tick"]  # 8% of the peak comes after 12% x (1 - bias)


def test_a_bad_fsw_file_is_a_usage_error_naming_it(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("deploy_ratio = 7.0\nno_such_parameter = 1\n")
    assert main(["run", "--fsw", str(bad), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "deploy_ratio" in captured.err and "no_such_parameter" in captured.err
    assert main(["run", "--fsw", "no-such-set"]) == 2
    assert "unknown fsw parameter set 'no-such-set'" in capsys.readouterr().err


@pytest.mark.slow
def test_sil_flies_the_fsw_file_on_the_flight_computer(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    f = params_file(tmp_path, 0.08)
    _, ref = run_json(capsys, "run", "--fsw", str(f), "--json")
    code, got = run_json(capsys, "sil", "--fsw", str(f), "--json")
    assert code == 0 and got["deploy_tick"] == ref["deploy_tick"]


def test_campaign_records_the_fsw_file_and_its_hash(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN)
    f = params_file(tmp_path, 0.08)
    plain = load_campaign(path)
    mine = load_campaign(path, fsw=f)
    assert mine.baseline.fsw.deploy_ratio == 0.08 and plain.baseline.fsw.deploy_ratio != 0.08
    assert mine.config_hash != plain.config_hash
    # the values themselves key the results: the same file name, edited, is another campaign
    edited = tmp_path / "edited"
    edited.mkdir()
    g = params_file(edited, 0.08)
    before = load_campaign(path, fsw=g).config_hash
    g.write_text(g.read_text().replace("0.08", "0.09"))
    assert load_campaign(path, fsw=g).config_hash != before
    summary = run_campaign(mine, tmp_path / "out")
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    want = fsw_hash(load_fsw_values(f))
    assert manifest["fsw"] == summary["fsw"] == str(f)
    assert manifest["fsw_hash"] == summary["fsw_hash"] == want
    assert manifest["config"]["fsw"]["values"] == load_fsw_values(f)
    from sim.campaign.results import CampaignIOError

    with pytest.raises(CampaignIOError, match="another campaign"):
        run_campaign(plain, tmp_path / "out", resume=True)

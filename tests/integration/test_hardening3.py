"""Issue 26, the simulator and CLI side: what a campaign's hash covers, the design's gate,
exact integers, conflicting settings, under-determined fits, aero tables without drag,
integers beyond a float, the design's outputs and interrupt, schema-1 results and every
``--help`` page (each test fails on the code before its fix)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from chute.cli import main
from sim.campaign.results import CampaignIOError
from sim.campaign.runner import run_campaign
from sim.campaign.spec import load_campaign
from sim.config import ConfigError

ROOT = Path(__file__).resolve().parents[2]

CAMPAIGN = """
description = "hash test"
scenario = "scen.toml"
runs = 8
seed = 3
chunk_size = 4

[run]
stop_after_deploy_s = 0.0

[dispersions]
entry_flight_path_angle_deg = { distribution = "uniform", low = -62.0, high = -58.0 }
"""


def _mission(tmp_path: Path) -> Path:
    """A campaign whose scenario names a vehicle of its own by a path relative to itself."""
    d = tmp_path / "mission"
    d.mkdir()
    (d / "veh.toml").write_text('description = "test vehicle"\nm_over_cda_slug_ft2 = 0.2\n'
                                "lift_to_drag = 0.0\n")
    (d / "scen.toml").write_text('base = "nominal"\nvehicle = "veh.toml"\n')
    (d / "camp.toml").write_text(CAMPAIGN)
    return d / "camp.toml"


def test_resume_refuses_an_input_file_edited_since_the_interrupt(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    camp = _mission(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the paths in the files are relative to the files
    out = tmp_path / "out"

    def stop_after_first(start: int, stop: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(load_campaign(camp), out, on_chunk=stop_after_first)
    manifest = json.loads((out / "manifest.json").read_text())
    veh = camp.parent / "veh.toml"
    assert str(veh.resolve()) in {f["path"] for f in manifest["input_files"]}
    # the vehicle edited between the interrupt and --resume: before the fix the hash
    # covered the path only, and the "complete" table held two vehicles
    veh.write_text(veh.read_text().replace("0.2", "0.25"))
    with pytest.raises(CampaignIOError, match=re.escape("veh.toml (edited since the results were")):
        run_campaign(load_campaign(camp), out, resume=True)
    assert main(["campaign", str(camp), "--out", str(out), "--resume", "--quiet"]) == 2
    assert "edited since the results were started" in capsys.readouterr().err
    veh.write_text(veh.read_text().replace("0.25", "0.2"))  # restored: resumes
    done = run_campaign(load_campaign(camp), out, resume=True)
    assert done["runs_computed"] == 4


def test_a_path_in_a_file_is_relative_to_that_file(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    camp = _mission(tmp_path)
    monkeypatch.chdir(tmp_path)
    spec = load_campaign(camp)
    assert spec.baseline.case.vehicle.name == "veh"
    # written relative to the working directory, as files were read before: refused, with
    # the spelling that works
    (camp.parent / "scen.toml").write_text('base = "nominal"\nvehicle = "mission/veh.toml"\n')
    with pytest.raises(ConfigError, match=re.escape("write 'veh.toml'")):
        load_campaign(camp)


PROBE_HASH = """
import json, sys
from sim.campaign.spec import load_campaign
s = load_campaign("kaplan-demo", runs=10)
print(json.dumps({"hash": s.config_hash, "code": s.code}))
"""


def test_the_campaign_hash_covers_the_code(tmp_path: Path) -> None:
    src = tmp_path / "src"
    for pkg in ("sim", "flightsw", "configs"):
        shutil.copytree(ROOT / pkg, src / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    env = dict(os.environ, PYTHONPATH=str(src), CHUTE_CONFIGS=str(src / "configs"))

    def probe() -> dict:
        out = subprocess.run([sys.executable, "-c", PROBE_HASH], env=env, capture_output=True,
                             text=True, check=True, cwd=src)
        return json.loads(out.stdout)

    before = probe()
    dyn = src / "sim" / "physics" / "dynamics.py"
    dyn.write_text(dyn.read_text() + "\n# edited\n")
    after = probe()
    assert after["code"] != before["code"] and after["hash"] != before["hash"]

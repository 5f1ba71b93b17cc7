"""``chute compile``: what ``make install`` runs so that a user's first command loads its
compiled code instead of compiling it.

The slow test runs the command twice in new processes against this machine's cache
(the one ``make install`` filled): whatever the first run still had to compile (after
an edit of the sources), the second must load every stage, and a first campaign of
each example mission in a further process must report its kernel loaded.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from chute.cli import main
from sim.campaign.precompile import example_campaigns, stages
from sim.config import configs_dir

ROOT = Path(__file__).resolve().parents[2]


def _chute(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "chute", *args], capture_output=True,
                          text=True, cwd=ROOT, env=env, timeout=1800)


def test_every_example_campaign_has_its_stages() -> None:
    shipped = sorted(p.stem for p in configs_dir("campaigns").glob("*.toml"))
    assert example_campaigns() == shipped and "pathfinder-class" in shipped
    names = [s.name for s in stages()]
    assert names[0].startswith("campaign kernel (parallel)")
    assert names[1].startswith("campaign kernel (serial")
    assert "rotating" in names[2]
    assert "trigger in C" in names[3] and "trigger in C" in names[4]
    for mission in shipped:
        assert sum(n.startswith(f"{mission}: ") for n in names) == 2
    assert len(names) == len(set(names)) == 5 + 2 * len(shipped)


def test_with_the_cache_off_it_compiles_nothing_and_says_so(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("CHUTE_NO_CACHE", "1")
    assert main(["compile", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["cache"] == "off" and report["stages"] == []
    assert "CHUTE_NO_CACHE" in report["notes"][0]
    assert main(["compile"]) == 0
    assert "nothing was compiled" in capsys.readouterr().out


@pytest.mark.slow
def test_after_compile_a_first_command_loads_every_compiled_path(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "CHUTE_NO_CACHE"}
    first = _chute("compile", "--json", env=env)
    assert first.returncode == 0, first.stderr
    second = _chute("compile", "--json", env=env)
    assert second.returncode == 0, second.stderr
    report = json.loads(second.stdout)
    assert report["cache"] == "on" and report["notes"] == []
    assert [s["name"] for s in report["stages"]] == [s.name for s in stages()]
    for stage in report["stages"]:
        assert stage["compiled"] == 0, stage  # everything the first run stored loads
    assert report["stages"][0]["loaded"] > 0
    for mission in example_campaigns():
        run = _chute("campaign", mission, "--runs", "3", "--out", str(tmp_path / mission),
                     "--json", "--quiet", env=env)
        assert run.returncode in (0, 1), run.stderr
        assert json.loads(run.stdout)["compile_cache"] == "loaded", mission

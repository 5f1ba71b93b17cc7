"""The trigger in C flown where the reference flies: every scenario of configs/scenarios
(F1-F12 and their variants, the nominal entry and both example missions), SIL with a log
the other core replays, and a campaign, each identical to the reference's."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from chute import api
from sim.closedloop.flight import run
from sim.closedloop.scenario import available_scenarios, load_scenario


def _record(result) -> dict:
    d = result.as_dict()
    d.pop("fsw_core")
    return d


@pytest.mark.slow
@pytest.mark.parametrize("name", available_scenarios())
def test_every_scenario_flies_identically_with_the_c_core(name: str) -> None:
    scenario = load_scenario(name)
    python = run(scenario, history=True, compiled=True)
    c = run(scenario, history=True, fsw_core="c")
    assert (python.fsw_core, c.fsw_core) == ("python", "c")
    assert c.deploy_tick == python.deploy_tick
    assert _record(c) == _record(python)
    assert python.history is not None and c.history is not None
    for key, column in python.history.items():
        assert np.array_equal(column, c.history[key], equal_nan=True), key


def test_the_example_missions_are_among_the_scenarios_flown() -> None:
    names = set(available_scenarios())
    assert {"pathfinder_class", "viking_class", "nominal"} <= names
    # F8 is four variants (density high and low, a G-troposphere deploy, lift)
    assert {f"F{i}" for i in range(1, 13) if i != 8} <= names
    assert sum(n.startswith("F8_") for n in names) == 4


@pytest.mark.slow
def test_sil_with_the_c_core_matches_the_reference_and_its_log_replays_on_either(
        tmp_path) -> None:
    log = tmp_path / "c.tlog"
    flight = api.sil("F10", tlog=log)
    flight_c = api.sil("F10", tlog=tmp_path / "c2.tlog", fsw_core="c")
    assert flight_c.result["fsw_core"] == "c" and flight.result["fsw_core"] == "python"
    assert flight_c.deploy_tick == flight.deploy_tick == run(load_scenario("F10")).deploy_tick
    assert flight_c.result["events"] == flight.result["events"]
    for core in ("python", "c"):
        got = api.replay(tmp_path / "c2.tlog", core=core)
        assert got["identical"] and got["core"] == core, got["first_difference"]
        assert got["outputs_compared"] > 1000


@pytest.mark.slow
def test_a_campaign_flown_with_the_c_core_writes_the_references_rows(tmp_path) -> None:
    spec = api.load_campaign("kaplan-demo", runs=60)
    py = api.campaign(spec, tmp_path / "py", workers=2)
    c = api.campaign(spec, tmp_path / "c", workers=2, fsw_core="c")
    assert c.summary["fsw_core"] == "c" and py.summary["fsw_core"] == "python"
    manifest = json.loads((tmp_path / "c" / "manifest.json").read_text())
    assert manifest["fsw_core"] == "c"
    assert pq.read_table(tmp_path / "c" / "results.parquet").equals(
        pq.read_table(tmp_path / "py" / "results.parquet"))
    # one directory, one core: resuming the C directory with the reference is refused
    with pytest.raises(api.InputError):
        api.campaign(spec, tmp_path / "c", workers=2)


def _chute(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "chute", *args], capture_output=True,
                          text=True, timeout=600, check=False)


def test_the_c_core_is_refused_where_it_cannot_fly_naming_why() -> None:
    done = _chute("run", "--fsw-core", "c", "--plant", "jsbsim")
    assert done.returncode == 2 and "--fsw-core c flies the 3-DOF plant" in done.stderr
    assert "Traceback" not in done.stderr
    done = _chute("run", "--fsw-core", "fortran")
    assert done.returncode == 2 and "invalid choice: 'fortran'" in done.stderr
    with pytest.raises(api.InputError, match="fsw_core='c' flies the 3-DOF plant"):
        api.fly("nominal", plant="jsbsim", history=False, fsw_core="c")
    with pytest.raises(api.InputError, match="fsw_core='cobol'"):
        api.fly("nominal", fsw_core="cobol")


def test_a_missing_compiler_is_named_not_a_traceback(tmp_path) -> None:
    """No C compiler where the C core is asked for: exit 1, the compiler named."""
    import os

    env = dict(os.environ, CC=str(tmp_path / "no-such-cc"), CHUTE_C_DIR=str(tmp_path / "c"))
    done = subprocess.run([sys.executable, "-m", "chute", "run", "--fsw-core", "c"],
                          capture_output=True, text=True, timeout=600, env=env, check=False)
    assert done.returncode == 1, done.stderr
    assert "no C compiler" in done.stderr and "no-such-cc" in done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize(("path", "flag"), [(["fsw"], "--core"), (["run"], "--fsw-core"),
                                            (["sil"], "--fsw-core"),
                                            (["campaign"], "--fsw-core"),
                                            (["replay"], "--core")])
def test_each_help_page_names_its_core_flag(path: list[str], flag: str, capsys) -> None:
    from chute.cli import main

    with pytest.raises(SystemExit):
        main([*path, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"{flag} {{python,c}}" in text and "flightsw/c" in text

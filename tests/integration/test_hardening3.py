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


def _corridor(tmp_path: Path, qualification: str) -> Path:
    """The Pathfinder-class corridor about a scenario with another [qualification] box."""
    scen = tmp_path / "box.toml"
    scen.write_text(f'base = "pathfinder_class"\n[qualification]\n{qualification}\n')
    camp = tmp_path / "box-campaign.toml"
    src = ROOT / "configs" / "campaigns" / "pathfinder-class.toml"
    camp.write_text(src.read_text().replace('scenario = "pathfinder_class"',
                                            'scenario = "box.toml"'))
    return camp


def _design(capfd: pytest.CaptureFixture[str], camp: Path, out: Path, *extra: str
            ) -> tuple[int, dict, str]:
    rc = main(["fsw", "design", "--mission", str(camp), "--out", str(out), "--json", *extra])
    captured = capfd.readouterr()
    return rc, json.loads(captured.out) if captured.out.strip() else {}, captured.err


@pytest.mark.slow
@pytest.mark.parametrize("floor_pa", [300.0, 720.0])
def test_the_design_holds_the_canopys_inflation_floor(capfd: pytest.CaptureFixture[str],
                                                      tmp_path: Path, floor_pa: float) -> None:
    camp = _corridor(tmp_path, f"min_dynamic_pressure_pa = {floor_pa}")
    out = tmp_path / "p.toml"
    rc, rep, err = _design(capfd, camp, out, "--runs", "60", "--preliminary")
    # before the fix the design's limits had no floor: 720 Pa gave exit 0, "qualified",
    # with P = 0.525 in the verification
    if floor_pa == 720.0:
        assert rc == 1 and not out.exists()
        assert rep["binding_limit"] == "min_dynamic_pressure_pa", rep.get("problems")
        assert "min_dynamic_pressure_pa has its 3-sigma tail" in err
    else:
        assert rc == 0, err
        m = rep["verification"]["margins"]["min_dynamic_pressure_pa"]
        assert m["limit"] == floor_pa and m["margin"] >= 0.0 and m["tail"] >= floor_pa
        assert rep["verification"]["success_probability"] == 1.0


def test_a_verification_with_failed_runs_does_not_qualify() -> None:
    from sim.campaign.design import MIN_SUCCESS_PROBABILITY, verification_problems

    inside = {"dynamic_pressure_pa": {"tail": 500.0, "limit": 850.0, "margin": 0.41}}
    ok = {"margins": inside, "success_probability": 1.0, "failures": {}}
    assert verification_problems(ok) == ("", [])
    # every margin inside, yet runs failed: before the fix only the margins were checked
    low = {"margins": inside, "success_probability": 0.525,
           "failures": {"violates_min_dynamic_pressure_pa": 475}}
    binding, problems = verification_problems(low)
    assert binding == "success_probability"
    assert "0.5250" in problems[0] and "violates_min_dynamic_pressure_pa 475" in problems[0]
    edge = {**low, "success_probability": MIN_SUCCESS_PROBABILITY}
    assert verification_problems(edge) == ("", [])


@pytest.mark.parametrize(("qualification", "needle"), [
    ("min_dynamic_pressure_pa = 900.0\nmax_dynamic_pressure_pa = 800.0",
     "min_dynamic_pressure (900 Pa) is at or above max_dynamic_pressure (800 Pa)"),
    ("min_altitude_km = 200.0", "min_altitude (200000 m) is at or above the entry altitude"),
])
def test_a_box_no_deploy_can_be_inside_is_bad_input(capfd: pytest.CaptureFixture[str],
                                                    tmp_path: Path, qualification: str,
                                                    needle: str) -> None:
    camp = _corridor(tmp_path, qualification)
    out = tmp_path / "p.toml"
    # before the fix: exit 0 with P = 0.0, and a floor above the entry was reported as an
    # onset-threshold failure after the corridor had been flown
    rc, _, err = _design(capfd, camp, out, "--runs", "800")
    assert rc == 2 and needle in err and not out.exists()
    scen = tmp_path / "box.toml"
    assert main(["run", "--scenario", str(scen)]) == 2
    assert needle in capfd.readouterr().err


def test_too_few_runs_for_the_tails_is_refused_before_anything_runs(
        capfd: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "p.toml"
    for runs in ("1", "740"):
        rc, _, err = _design(capfd, ROOT / "configs/campaigns/pathfinder-class.toml", out,
                             "--runs", runs)
        assert rc == 2 and "need at least 741 runs" in err and "--preliminary" in err
    assert not out.exists()


def test_the_designs_outputs_are_checked_before_it_runs(capfd: pytest.CaptureFixture[str],
                                                        tmp_path: Path) -> None:
    # /proc refuses new files whatever the permission bits (root ignores them)
    rc, _, err = _design(capfd, ROOT / "configs/campaigns/pathfinder-class.toml",
                         Path("/proc/designed.toml"), "--plot", str(tmp_path / "missing" / "p.png"))
    assert rc == 2
    assert "--out /proc/designed.toml: cannot write" in err
    assert f"--plot {tmp_path / 'missing' / 'p.png'}: directory" in err
    assert "flying" not in err  # nothing ran


def _design_child(argv: list[str], limit_bytes: int | None = None) -> subprocess.Popen[str]:
    def limit() -> None:
        if limit_bytes is not None:
            import resource

            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "chute", "fsw", "design", *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=limit)


@pytest.mark.slow
def test_a_plot_that_cannot_be_written_after_the_design_is_a_clear_error(tmp_path: Path
                                                                         ) -> None:
    out, plot = tmp_path / "p.toml", tmp_path / "p.png"
    # the directory takes an empty probe file up front, but the finished figure does not
    # fit (the OS refuses it, as a full disk does): before the fix, a traceback
    child = _design_child(["--mission", "pathfinder-class", "--runs", "60", "--preliminary",
                           "--out", str(out), "--plot", str(plot)], limit_bytes=4096)
    _, err = child.communicate(timeout=900)
    assert child.returncode == 2, err
    assert "Traceback" not in err and "the parameter file was not written" in err
    assert not out.exists() and not plot.exists()
    assert not list(tmp_path.glob(".*tmp*"))


def test_an_interrupted_design_exits_130_with_nothing_written(tmp_path: Path) -> None:
    import signal

    out = tmp_path / "p.toml"
    child = _design_child(["--mission", "pathfinder-class", "--runs", "741", "--out", str(out)])
    assert child.stderr is not None
    for line in child.stderr:
        if "design: flying" in line:
            break
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=300)
    assert child.returncode == 130, err
    assert "interrupted; nothing written" in err and "Traceback" not in err
    assert not out.exists()


def _command_paths() -> list[list[str]]:
    """Every command and subcommand of the parser, walked from its subparsers."""
    import argparse

    from chute.cli import build_parser

    out: list[list[str]] = []

    def walk(p: argparse.ArgumentParser, path: list[str]) -> None:
        out.append(path)
        for a in p._actions:  # argparse keeps its subparsers here
            if isinstance(a, argparse._SubParsersAction):
                for name, sub in a.choices.items():
                    walk(sub, [*path, name])

    walk(build_parser(), [])
    return out


PATHS = _command_paths()


def test_the_walk_finds_every_command() -> None:
    names = {" ".join(p) for p in PATHS}
    assert {"", "run", "campaign", "fsw", "fsw design", "fsw params", "sil", "replay",
            "tlog summary", "tlog export", "paper table1", "cone", "mhd", "flown"} <= names
    assert len(PATHS) >= 25


@pytest.mark.parametrize("path", [*PATHS, ["campaign", "summary"]],
                         ids=lambda p: " ".join(p) or "chute")
def test_every_help_page_prints(path: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    # `chute campaign --help` and `chute campaign summary --help` raised ValueError on an
    # unescaped % in "(95% bootstrap)"
    with pytest.raises(SystemExit) as stop:
        main([*path, "--help"])
    out = capsys.readouterr()
    assert stop.value.code == 0, out.err
    assert out.out.startswith("usage: chute") and "Traceback" not in out.err


@pytest.mark.parametrize("seed", [9007199254740993, 2**63 - 1])
def test_a_seed_is_flown_exactly(seed: int, capsys: pytest.CaptureFixture[str]) -> None:
    from sim.closedloop.scenario import load_scenario, parse_settings

    # before the fix a seed went through a float: 2^53 + 1 flew as 2^53, and 2^63 - 1
    # rounded to 2^63 and was refused as above 2^63 - 1
    s = load_scenario("nominal", overrides=parse_settings([f"seed={seed}"]))
    assert s.seed == seed and isinstance(s.seed, int)
    assert main(["run", "--set", f"seed={seed}", "--set", "run.max_time_s=0.5",
                 "--json"]) == 1  # no deploy in half a second
    assert json.loads(capsys.readouterr().out)["seed"] == seed


def test_whole_numbers_in_files_are_refused_if_not_whole(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    scen = tmp_path / "s.toml"
    scen.write_text('base = "nominal"\nseed = 1.5\n[run]\nrk4_substeps = 1e17\n')
    assert main(["run", "--scenario", str(scen)]) == 2
    err = capsys.readouterr().err
    assert "'seed' = 1.5 must be a whole number" in err
    assert "'rk4_substeps' = 1e+17 must be a whole number" in err


@pytest.mark.parametrize(("argv", "needle"), [
    (["--entry-altitude-m", "120000", "--set", "entry.altitude_km=125"],
     "--entry-altitude-m 120000 and --set entry.altitude_km=125 both set entry.altitude"),
    (["--set", "entry.altitude_km=125", "--set", "entry.altitude_m=120000"],
     "--set entry.altitude_km=125 and --set entry.altitude_m=120000 both set entry.altitude"),
    (["--set", "qualification.max_mach=2", "--set", "qualification.max_mach=3"],
     "both set qualification.max_mach"),
    (["--fsw", "default", "--set", "fsw=noisy_sensor"], "--fsw default and --set "
                                                        "fsw=noisy_sensor both set fsw"),
    (["--vehicle", "paper_capsule", "--set", "vehicle=viking_class"], "both set vehicle"),
    (["--seed", "3", "--set", "seed=4"], "--seed 3 and --set seed=4 both set seed"),
    (["--atmosphere", "H", "--set", "atmosphere=G"], "both set atmosphere"),
    (["--entry-angle-deg", "-50", "--set", "entry.flight_path_angle_deg=-40"],
     "both set entry.flight_path_angle"),
    (["--entry-velocity-mps", "7000", "--set", "entry.velocity_fps=20000"],
     "both set entry.velocity"),
    (["--set", "fsw.deploy_ratio=0.1", "--set", "fsw.deploy_ratio=0.11"],
     "both set fsw.deploy_ratio"),
])
def test_conflicting_settings_are_refused_naming_both(argv: list[str], needle: str,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    # before the fix the last one (or the named option) won silently
    assert main(["run", *argv]) == 2
    assert needle in capsys.readouterr().err


def test_a_campaign_refuses_a_baseline_seed_it_would_ignore(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    # before the fix it was hashed into the campaign and then ignored by every run
    assert main(["campaign", "kaplan-demo", "--runs", "4", "--set", "seed=9",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--set seed=9: a campaign's runs take their seeds from its root seed" in err
    assert not (tmp_path / "o").exists()
    assert main(["campaign", "kaplan-demo", "--fsw", "default", "--set", "fsw=default",
                 "--runs", "4"]) == 2
    assert "both set fsw" in capsys.readouterr().err


def test_an_under_determined_sensitivity_fit_is_refused() -> None:
    import numpy as np

    from sim.campaign.sensitivity import refusals, runs_needed, sensitivity

    rng = np.random.default_rng(1)
    inputs = {f"x{i}": rng.normal(size=12) for i in range(19)}
    y = {"deploy_velocity_mps": rng.normal(size=12)}
    # before the fix: R^2 1.000 and every share 0.000 from 12 runs over 19 inputs
    r = sensitivity(inputs, y, resamples=5)
    (why,) = refusals(r)
    assert r["outputs"]["deploy_velocity_mps"]["ranking"] == []
    assert "12 runs" in why and "19 inputs" in why and "at least 21 runs" in why
    # a choice counts one column per level but its first
    choice = {"atmosphere": np.array(["G", "H", "I", "J"] * 3, dtype=object)}
    assert runs_needed({**choice, "x0": inputs["x0"]}) == 3 + 1 + 2
    enough = {k: rng.normal(size=40) for k in list(inputs)[:3]}
    r = sensitivity(enough, {"deploy_velocity_mps": rng.normal(size=40)}, resamples=5)
    assert refusals(r) == [] and len(r["outputs"]["deploy_velocity_mps"]["ranking"]) == 3


@pytest.fixture(scope="module")
def small_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete 12-run campaign over kaplan-demo's many dispersed inputs."""
    out = tmp_path_factory.mktemp("small") / "out"
    assert main(["campaign", "kaplan-demo", "--runs", "12", "--out", str(out), "--quiet"]) == 0
    return out


def test_summary_sensitivity_of_too_few_runs_says_how_many_it_needs(
        small_results: Path, capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert main(["campaign", "summary", str(small_results), "--sensitivity"]) == 2
    err = capsys.readouterr().err
    assert "--sensitivity: 12 runs" in err and "the fit needs at least" in err


def _rewrite_results(out: Path, table: object, schema: int) -> None:
    import pyarrow.parquet as pq

    from sim.campaign.results import sha256_file

    pq.write_table(table, out / "results.parquet")
    m = json.loads((out / "manifest.json").read_text())
    m.update(schema_version=schema, results_sha256=sha256_file(out / "results.parquet"))
    (out / "manifest.json").write_text(json.dumps(m))


def test_results_of_another_layout_are_refused_by_the_sensitivity(
        small_results: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import pyarrow.parquet as pq

    old = tmp_path / "old"
    shutil.copytree(small_results, old)
    t = pq.read_table(old / "results.parquet")
    _rewrite_results(old, t.drop(["seed_stream_id", "verdict_min_dynamic_pressure"]), 1)
    capsys.readouterr()
    # before the fix: ValueError 'seed_stream_id' is not in list, a traceback
    assert main(["campaign", "summary", str(old), "--sensitivity"]) == 2
    err = capsys.readouterr().err
    assert "holds results of schema 1" in err and "no seed_stream_id column" in err
    assert main(["campaign", "summary", str(old)]) == 0  # the summary itself still reads


AERO = """description = "a capsule"
mass_over_area_kg_m2 = 60.0
cd_mach_table = [[0.0, 1.0], [40.0, 1.0]]
aero_model = "table"
aero_table = {rows}
"""


@pytest.mark.parametrize(("rows", "needle"), [
    # C_N this negative cancels C_A along the wind axis at 45 deg: drag 0 (a division by
    # zero), then negative (a peak of 371 read against 155 m/s^2)
    ("[[0.0, 1.0, 0.0], [45.0, 1.0, -1.0], [60.0, 1.0, -1.0]]", "at alpha = 45 deg"),
    ("[[0.0, 1.0, 0.0], [30.0, 1.0, -3.0], [60.0, 1.0, -3.0]]", "at alpha = 24 deg"),
])
def test_an_aero_table_whose_drag_vanishes_or_goes_negative_is_refused(
        tmp_path: Path, rows: str, needle: str) -> None:
    from sim.physics.vehicle import load_vehicle

    path = tmp_path / "v.toml"
    path.write_text(AERO.format(rows=rows))
    with pytest.raises(ConfigError, match="drag along the wind axis") as err:
        load_vehicle(path)
    assert needle in str(err.value) and "must be > 0 at every angle flown" in str(err.value)


def test_a_cd_table_with_no_drag_is_refused(tmp_path: Path) -> None:
    from sim.physics.vehicle import load_vehicle

    path = tmp_path / "v.toml"
    path.write_text('mass_over_area_kg_m2 = 60.0\ncd_mach_table = [[0.0, 0.0], [40.0, 1.0]]\n')
    with pytest.raises(ConfigError, match="y values must lie in \\(0, 10\\]"):
        load_vehicle(path)


BEYOND = ["1" + "0" * 400, "-1" + "0" * 400]
TOO_LONG = "1" * 5001


@pytest.mark.parametrize("value", [*BEYOND, "1e400"])
@pytest.mark.parametrize("key", ["seed", "entry.altitude_km", "run.rk4_substeps",
                                 "qualification.max_mach", "imu.bias_mps2", "aoa.phase_deg",
                                 "parachute.mass_kg", "fsw.n_channels", "fsw.deploy_ratio",
                                 "fsw.filter_kind", "fsw.onset_time_s"])
def test_numbers_beyond_a_float_are_bad_input_in_settings(
        key: str, value: str, capsys: pytest.CaptureFixture[str]) -> None:
    # before the fix: OverflowError: int too large to convert to float (a traceback)
    assert main(["run", "--set", f"{key}={value}"]) == 2
    err = capsys.readouterr().err
    assert key.rpartition(".")[2] in err and "Traceback" not in err


@pytest.mark.parametrize("where", ["scenario seed", "campaign seed", "campaign runs",
                                   "dispersion mean", "dispersion value", "sweep value",
                                   "settings"])
@pytest.mark.parametrize("value", [BEYOND[0], TOO_LONG])
def test_integers_beyond_a_float_are_bad_input_in_every_file(
        where: str, value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scen = tmp_path / "s.toml"
    camp = tmp_path / "c.toml"
    scen.write_text('base = "nominal"\n' + (f"seed = {value}\n" if where == "scenario seed"
                                              else ""))
    body = {"campaign seed": f"seed = {value}\nruns = 4\n",
            "campaign runs": f"seed = 1\nruns = {value}\n"}.get(where, "seed = 1\nruns = 4\n")
    extra = {"dispersion mean": "[dispersions]\nentry_velocity_mps = { distribution = "
                                f'"normal", mean = {value}, std = 5.0 }}\n',
             "dispersion value": f'[dispersions]\n"fsw.deploy_vote_n" = {value}\n',
             "sweep value": f"[sweep]\nentry_velocity_mps = {{ values = [7000, {value}] }}\n"}
    camp.write_text(f'scenario = "s.toml"\n{body}{extra.get(where, "")}')
    argv = ["campaign", str(camp), "--out", str(tmp_path / "o")]
    if where == "settings":
        argv += ["--set", f"entry.velocity_mps={value}"]
    if where == "scenario seed":
        argv = ["run", "--scenario", str(scen)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_the_campaign_hash_covers_every_input_files_contents(tmp_path: Path) -> None:
    camp = _mission(tmp_path)
    before = load_campaign(camp)
    veh = camp.parent / "veh.toml"
    veh.write_text(veh.read_text() + "# a comment only\n")
    edited = load_campaign(camp)
    assert edited.config_hash != before.config_hash
    # where the files are is no part of it
    moved = tmp_path / "moved"
    shutil.copytree(camp.parent, moved)
    assert load_campaign(moved / "camp.toml").config_hash == edited.config_hash
    # every atmosphere a run may fly is an input, not only the first one probed
    demo = load_campaign("kaplan-demo", runs=10)
    assert {Path(p).stem for p, _ in demo.inputs} >= {"G", "H", "I", "J", "kaplan-demo"}


def test_a_dispersed_entry_below_the_altitude_floor_is_named_before_any_run(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    camp = _corridor(tmp_path, "min_altitude_km = 100.0")
    camp.write_text(camp.read_text() + 'entry_altitude_km = { distribution = "uniform", '
                    "low = 90.0, high = 130.0 }\n")
    rc, _, err = _design(capfd, camp, tmp_path / "p.toml", "--runs", "800")
    assert rc == 1 and "at or above the corridor's lowest entry altitude (90000 m)" in err

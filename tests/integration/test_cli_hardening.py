"""Issue 16, the command-line side: verdicts, skip-outs, tails, corrupt results, and
bad input of every class named at once with exit 2 and nothing written (each test fails on
the code before the fix)."""

from __future__ import annotations

import argparse
import json
import math
import shlex
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from chute.cli import build_parser, main, resume_command
from flightsw.parameters import ParameterError, build_params
from sim.campaign.kernel import OUTCOME_COLUMNS
from sim.campaign.runner import result_columns
from sim.campaign.spec import load_campaign, run_inputs
from sim.closedloop.scenario import MIN_DYNAMIC_PRESSURE_PA, Qualification, load_scenario


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse usage errors
        code = int(exc.code)  # type: ignore[arg-type]
    out, err = capsys.readouterr()
    return code, out, err


def strict_json(text: str) -> object:
    """JSON as RFC 8259 spells it: NaN and Infinity refused."""
    def refuse(name: str) -> None:
        raise ValueError(f"invalid JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


CAMPAIGN = """
scenario = "nominal"
runs = {runs}
seed = 3
chunk_size = 2
[run]
stop_after_deploy_s = 0.0
[dispersions]
entry_flight_path_angle_deg = {{ distribution = "uniform", low = -62.0, high = -58.0 }}
{extra}
"""


def campaign_file(tmp_path: Path, runs: int = 4, extra: str = "", name: str = "c") -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(CAMPAIGN.format(runs=runs, extra=extra))
    return p


# ------------------------------------------------------------- verdicts


def test_a_deploy_in_vacuum_fails_the_inflation_floor(capsys: pytest.CaptureFixture[str]) -> None:
    # deploys by arm timeout at ~318 km, q ~ 1e-11 Pa: every ceiling passed before the fix
    code, out, _ = run(capsys, "run", "--entry-velocity-mps", "100", "--json")
    r = strict_json(out)
    v = {x["name"]: x for x in r["verdicts"]}  # type: ignore[index]
    assert r["deployed"] and r["deploy_dynamic_pressure_pa"] < 1e-6  # type: ignore[index]
    assert v["min_dynamic_pressure_pa"]["passed"] is False
    assert v["min_dynamic_pressure_pa"]["limit"] == MIN_DYNAMIC_PRESSURE_PA
    assert code == 1
    code, out, _ = run(capsys, "run", "--json")
    assert code == 0 and all(x["passed"] for x in strict_json(out)["verdicts"])  # type: ignore


def test_the_results_table_carries_the_floor_verdict_and_reason() -> None:
    names = list(OUTCOME_COLUMNS)
    import numpy as np

    out = np.zeros((2, len(names)))
    out[:, names.index("deploy_tick")] = 100
    out[:, names.index("deploy_dynamic_pressure_pa")] = (1e-11, 500.0)
    out[:, names.index("deploy_altitude_m")] = 3e5
    out[:, names.index("end_reason")] = 0
    qual = Qualification(max_dynamic_pressure_pa=1e9, max_mach=1e9, max_heating_ratio=1e9,
                         heating_exponent=3.0, min_altitude_m=0.0,
                         min_dynamic_pressure_pa=MIN_DYNAMIC_PRESSURE_PA)
    cols = result_columns(np.array([0, 1]), {}, out, np.array([100.0, 100.0]), [qual, qual],
                          ["", ""])
    assert list(cols["verdict_min_dynamic_pressure"]) == [False, True]
    assert list(cols["success"]) == [False, True]
    assert cols["failure_reason"][0] == "violates_min_dynamic_pressure_pa"


def test_the_floor_is_a_qualification_key(tmp_path: Path) -> None:
    from sim.config import configs_dir

    text = (configs_dir("scenarios") / "nominal.toml").read_text()
    p = tmp_path / "s.toml"
    p.write_text(text.replace("min_altitude_m = 5000.0",
                              "min_altitude_m = 5000.0\nmin_dynamic_pressure_pa = 250.0"))
    assert load_scenario(str(p)).qualification.min_dynamic_pressure_pa == 250.0


# ------------------------------------------------------------- trajectory


@pytest.mark.parametrize("angle", ["30", "-1"])
def test_a_skip_out_has_no_crossing_and_exits_1(capsys: pytest.CaptureFixture[str],
                                                angle: str) -> None:
    code, out, _ = run(capsys, "trajectory", "--entry-angle-deg", angle, "--json")
    d = strict_json(out)
    assert code == 1
    assert d["end_reason"] == "above_atmosphere" and d["skipped_out"] is True  # type: ignore
    assert d["crossing"] is None and d["crossing_sampled"] is None  # type: ignore[index]
    code, out, _ = run(capsys, "trajectory", "--entry-angle-deg", angle)
    assert code == 1 and "skipped out" in out


def test_an_unbounded_step_count_is_refused_up_front(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "trajectory", "--dt-s", "1e-6", "--max-time-s", "100000")
    assert code == 2 and out == "" and "at most 2,000,000" in err


# ----------------------------------------------------------- distributions


def test_bounds_far_in_one_tail_draw_near_the_near_bound(tmp_path: Path) -> None:
    # mean 1, std 0.01, bounds 1.5-3: before the fix every draw was 3.0
    for lo, hi, near in ((1.5, 3.0, 1.5), (-1.0, 0.5, 0.5)):
        p = campaign_file(tmp_path, runs=50, extra=(
            f'density_scale = {{ distribution = "truncated_normal", mean = 1.0, std = 0.01, '
            f'low = {lo}, high = {hi} }}'))
        spec = load_campaign(p)
        draws = [run_inputs(spec, i)["density_scale"] for i in range(50)]
        # 50 sigma out the tail is an exponential of scale std^2 / 0.5 = 2e-4
        assert all(abs(x - near) < 0.01 for x in draws), draws[:5]
        assert len(set(draws)) == 50


def test_a_distribution_wholly_outside_the_models_is_refused_before_any_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = campaign_file(tmp_path, extra=(
        'entry_velocity_mps = { distribution = "normal", mean = 50000, std = 10 }\n'
        'accel_noise_density_mps2_rthz = { distribution = "uniform", low = -2, high = -1 }\n'
        '"fsw.deploy_ratio" = { distribution = "uniform", low = 1.5, high = 2.0 }\n'))
    p.write_text(p.read_text().replace("low = -62.0, high = -58.0", "low = -130, high = -100"))
    out = tmp_path / "out"
    code, _, err = run(capsys, "campaign", str(p), "--out", str(out), "--quiet")
    assert code == 2 and not out.exists()
    for key in ("entry_flight_path_angle_deg", "entry_velocity_mps",
                "accel_noise_density_mps2_rthz", "fsw.deploy_ratio"):
        assert f"[dispersions] {key}: lies wholly outside" in err, key
    # partly outside is allowed: those runs are recorded as invalid_input
    p.write_text(CAMPAIGN.format(runs=4, extra="").replace("low = -62.0, high = -58.0",
                                                           "low = -100, high = -60"))
    load_campaign(p)


# ------------------------------------------------------------- results


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("camp")
    out = tmp / "out"
    assert main(["campaign", str(campaign_file(tmp)), "--out", str(out), "--quiet"]) == 0
    return out


def test_summary_refuses_results_that_differ_from_the_manifest(
        finished: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import shutil

    d = tmp_path / "copy"
    shutil.copytree(finished, d)
    assert run(capsys, "campaign", "summary", str(d), "--json")[0] == 0
    data = bytearray((d / "results.parquet").read_bytes())
    data[len(data) // 2] ^= 0x01
    (d / "results.parquet").write_bytes(bytes(data))
    code, out, err = run(capsys, "campaign", "summary", str(d), "--json")
    assert code == 2 and out == ""
    assert f"{d / 'results.parquet'}: corrupt" in err


@pytest.mark.parametrize("manifest", ['[1, 2]', '"text"', '{"campaign": "c"}',
                                      '{"status": "running"}', '\xff\xfe'])
def test_summary_names_a_malformed_manifest(finished: Path, tmp_path: Path, manifest: str,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    import shutil

    d = tmp_path / "copy"
    shutil.copytree(finished, d)
    (d / "manifest.json").write_bytes(manifest.encode("latin-1"))
    code, out, err = run(capsys, "campaign", "summary", str(d))
    assert code == 2 and out == "" and "manifest.json" in err and "Traceback" not in err


def test_only_a_run_that_did_not_deploy_prints_strict_json(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = campaign_file(tmp_path, extra="[qualification]\n")
    p.write_text(p.read_text().replace("[qualification]\n", "").replace(
        'scenario = "nominal"', 'scenario = "nominal"').replace(
        "stop_after_deploy_s = 0.0", "stop_after_deploy_s = 0.0\nmax_time_s = 5.0"))
    code, out, _ = run(capsys, "campaign", str(p), "--only", "1", "--json")
    row = strict_json(out)
    assert code == 0 and row["deployed"] is False  # type: ignore[index]
    assert row["deploy_velocity_mps"] is None  # type: ignore[index]


def test_the_resume_hint_is_the_exact_command(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str],
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    import sim.campaign.runner as runner

    p = campaign_file(tmp_path, runs=6)
    out = tmp_path / "out dir"
    real = runner.run_campaign

    def interrupted(*a: object, **kw: object) -> object:
        def stop(start: int, stop: int) -> None:
            raise KeyboardInterrupt
        return real(*a, **{**kw, "on_chunk": stop})  # type: ignore[arg-type]

    monkeypatch.setattr(runner, "run_campaign", interrupted)
    argv = ["campaign", str(p), "--runs", "5", "--seed", "9", "--out", str(out), "--quiet"]
    assert main(argv) == 130
    hint = capsys.readouterr().err.split("`")[1]
    monkeypatch.setattr(runner, "run_campaign", real)
    words = shlex.split(hint)
    assert words[0] == "chute" and "--runs" in words and "--seed" in words
    assert main(words[1:]) == 0  # verbatim: the same campaign, resumed
    assert pq.read_table(out / "results.parquet").num_rows == 5
    assert resume_command(["campaign", "x.toml"], Path("o")) == (
        "chute campaign x.toml --out o --resume")


# ------------------------------------------------------------- bad input


@pytest.mark.parametrize("argv, words", [
    (["campaign", "kaplan-demo", "--runs", "2", "--out", "/proc/chute-x"], "--out"),
    (["campaign", "kaplan-demo", "--runs", "2", "--out", "{file}/sub"], "not a directory"),
    (["campaign", "kaplan-demo", "--runs", "2", "--plots", "/proc/chute-p"], "--plots"),
    (["sil", "--tlog", "/proc/chute.tlog"], "--tlog"),
    (["simulate", "--link", "udpout:127.0.0.1:9", "--tlog", "/proc/chute.tlog"], "--tlog"),
    (["fsw", "--link", "udpin:127.0.0.1:0", "--tlog", "/proc/chute.tlog"], "--tlog"),
    (["run", "--plot", "/proc/chute.png"], "--plot"),
    (["cone", "--gas", "perfect", "--gamma", "1.0"], "--gamma"),
    (["cone", "--gas", "perfect", "--gamma", "1.7"], "--gamma"),
    (["mhd", "--profile", "even", "--eps", "0.1", "--times", "1e308"], "--times"),
    (["mhd", "--profile", "odd", "--eps", "0.1", "--times", "800", "--clark"], "--times"),
    (["mhd", "--profile", "gaussian", "--eps", "1e300", "--times", "1"], "--eps"),
    (["fsw", "--link", "udpin:127.0.0.1:0", "--real-time", "--speed", "1e300"], "--speed"),
    (["fsw", "--link", "udpin:127.0.0.1:0", "--real-time", "--speed", "1e-300"], "--speed"),
    (["fsw", "--link", "udpin:127.0.0.1:0", "--max-advance-s", "0"], "--max-advance-s"),
    (["replay", "x.tlog", "--to", "udpout:127.0.0.1:9", "--speed", "1e300"], "--speed"),
    (["simulate", "--link", "udpout:127.0.0.1:9", "--real-time", "--speed", "1e9"], "--speed"),
])
def test_bad_input_is_exit_2_and_writes_nothing(tmp_path: Path, argv: list[str], words: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    regular = tmp_path / "file"
    regular.write_text("x")
    argv = [a.replace("{file}", str(regular)) for a in argv]
    before = sorted(tmp_path.rglob("*"))
    code, _, err = run(capsys, *argv)
    assert code == 2, err
    assert words in err and "Traceback" not in err
    assert sorted(tmp_path.rglob("*")) == before


def test_mhd_json_is_strict_at_every_allowed_time(capsys: pytest.CaptureFixture[str]) -> None:
    for profile in ("gaussian", "odd", "even"):
        for eps in ("1e-6", "0.1", "1.5", "1e20"):
            code, out, err = run(capsys, "mhd", "--profile", profile, "--eps", eps, "--times",
                                 "0,0.5,10,50,100", "--json")
            assert code == 0, err
            strict_json(out)


def test_every_problem_is_named_at_once(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "trajectory", "--atmosphere", "nope", "--vehicle", "nope",
                       "--entry-velocity-mps", "50000")
    assert code == 2 and "unknown atmosphere" in err and "unknown vehicle" in err
    assert "entry_velocity = 50000" in err
    code, _, err = run(capsys, "run", "--atmosphere", "nope", "--entry-velocity-mps", "50000",
                       "--fault", "F99")
    assert code == 2 and "unknown atmosphere" in err and "entry_velocity = 50000" in err
    assert "F99" in err
    with pytest.raises(ParameterError) as exc:
        build_params({"deploy_vote_m": 5, "deploy_vote_n": 3, "onset_time_s": -1.0,
                      "bogus": 1})
    text = str(exc.value)
    assert "bogus" in text and "onset_time_s" in text and "'deploy_vote_m' = 5" in text


def _text_options(parser: argparse.ArgumentParser, path: list[str]) -> list[tuple[list[str],
                                                                                  str]]:
    """(subcommand path, option) for every text option of every subcommand."""
    found = []
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                found += _text_options(sub, [*path, name])
        elif (a.option_strings and a.type is None and a.nargs is None and a.choices is None
              and a.const is None and not isinstance(a.default, bool)):
            found.append((path, a.option_strings[0]))
    return found


TEXT_OPTIONS = _text_options(build_parser(), [])


@pytest.mark.parametrize("path, option", TEXT_OPTIONS,
                         ids=[" ".join([*p, o]) for p, o in TEXT_OPTIONS])
def test_an_empty_text_option_is_refused(path: list[str], option: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    # the class: every text option of every command (--out "", --scenario "", --fault "")
    needed = {"campaign": ["kaplan-demo"], "replay": ["x.tlog"], "summary": ["x.tlog"],
              "export": ["x.tlog"], "flown": ["pathfinder"],
              "simulate": ["--link", "udpout:127.0.0.1:9"],
              "mhd": ["--profile", "odd", "--eps", "1", "--times", "1"]}
    argv = [*path, *needed.get(path[-1], []), option, ""]
    code, _, err = run(capsys, *argv)
    assert code == 2 and f"{option} is empty" in err, (argv, err)


@pytest.mark.parametrize("argv", [["atmosphere", "--altitude-m", ""],
                                  ["cone", "--half-angle-deg", ""],
                                  ["mhd", "--profile", "odd", "--eps", "1", "--times", " "]])
def test_an_empty_number_list_is_refused(argv: list[str],
                                         capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, *argv)
    assert code == 2 and "give at least one number" in err


def test_a_nan_free_summary_of_a_finished_campaign(finished: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "campaign", "summary", str(finished), "--json")
    assert code == 0 and not math.isnan(strict_json(out)["success_probability"])  # type: ignore

"""The Python API (``chute.api``): each command's ``--json`` equals the function's result
on the same inputs, errors name Python arguments, tables open in pandas."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from chute import api
from chute.cli import main
from chute.contract import json_safe
from sim.closedloop.scenario import parse_settings

#: a campaign's summary keys that time the run (they differ between two runs of it)
TIMING = {"runs_per_second", "compile_seconds", "kernel_seconds", "compile_cache",
          "compile_cache_notes"}


def as_json(obj: Any) -> Any:
    """What the CLI's printer makes of an object (strict JSON, NaN as null)."""
    return json.loads(json.dumps(json_safe(obj)))


def cli_json(capsys: pytest.CaptureFixture[str], argv: list[str], code: int = 0) -> Any:
    assert main(argv) == code
    return json.loads(capsys.readouterr().out)


def test_run_json_equals_fly(capsys: pytest.CaptureFixture[str]) -> None:
    out = cli_json(capsys, ["run", "--set", "qualification.max_mach=3.5", "--seed", "4",
                            "--json"])
    flight = api.fly(api.load_scenario("nominal", seed=4,
                                       **{"qualification.max_mach": 3.5}), history=False)
    got = as_json(flight.result)
    # the command records --seed as typed after the --set items; the API as a setting
    assert sorted(out.pop("overrides")) == sorted(got.pop("overrides"))
    assert out == got
    assert flight.deploy_tick == out["deploy_tick"] and flight.deployed
    assert [v.name for v in flight.verdicts] == [v["name"] for v in out["verdicts"]]
    assert all(isinstance(v, api.Verdict) for v in flight.verdicts)


def test_fly_history_is_a_table_pandas_opens() -> None:
    flight = api.fly("nominal")
    table = flight.history
    assert table.num_rows == flight.result["counters"]["ticks"]
    frame = table.to_pandas()
    assert list(frame.columns) == table.column_names
    assert frame["altitude_m"].iloc[0] == pytest.approx(flight.result["entry_altitude_m"])
    with pytest.raises(api.InputError, match="history=True"):
        _ = api.fly("nominal", history=False).history


def test_campaign_json_equals_campaign(tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    cli_dir, api_dir = tmp_path / "cli", tmp_path / "api"
    out = cli_json(capsys, ["campaign", "kaplan-demo", "--runs", "40", "--out", str(cli_dir),
                            "--quiet", "--require-success", "0.5", "--json"])
    result = api.campaign(api.load_campaign("kaplan-demo", runs=40), api_dir,
                          require_success=0.5)
    got = as_json(result.summary)
    for d in (out, got):
        for k in TIMING:
            d.pop(k, None)
    text = json.dumps(got).replace(str(api_dir), str(cli_dir))
    assert out == json.loads(text)
    assert result.passed_gate is True
    frame = result.results.to_pandas()
    assert len(frame) == 40 and set(frame["deploy_reason"]) == {"ratio"}
    # the summary of the directory, again, as `campaign summary DIR` prints it
    again = cli_json(capsys, ["campaign", "summary", str(cli_dir), "--sensitivity", "--json"])
    opened = api.open_campaign(cli_dir, sensitivity=True)
    assert again == as_json(opened.summary)
    assert opened.sensitivity() == opened.summary["sensitivity"]


def test_design_json_equals_design(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "designed.toml"
    out = cli_json(capsys, ["fsw", "design", "--mission", "pathfinder-class", "--runs", "100",
                            "--preliminary", "--set", "qualification.max_mach=2.2",
                            "--out", str(target), "--json"])
    d = api.design("pathfinder-class", runs=100, preliminary=True,
                   **{"qualification.max_mach": 2.2})
    text = target.read_text()
    assert d.write(target) == target and target.read_text() == text  # the same file
    assert out == as_json(d.report)
    assert not d.qualified and not d.refused and d.parameters["deploy_ratio"] > 0
    assert d.verification["success_probability"] == out["verification"]["success_probability"]
    assert set(d.rationale) >= {"deploy_ratio", "backup_delay_s"}


def test_flown_json_equals_flown(capsys: pytest.CaptureFixture[str]) -> None:
    out = cli_json(capsys, ["flown", "pathfinder", "--json"])
    assert out == as_json(api.flown("pathfinder").result)


def test_sil_and_replay_json_equal_the_functions(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    log_cli, log_api = tmp_path / "cli.tlog", tmp_path / "api.tlog"
    out = cli_json(capsys, ["sil", "--tlog", str(log_cli), "--json"])
    flight = api.sil("nominal", tlog=log_api, history=False)
    got = as_json(flight.result)
    # the link's record: wall times differ, and so may re-sends on a loaded machine (each
    # adds to frames_sent); the ticks flown and the commands sent do not
    s_out, s_got = out.pop("sil"), got.pop("sil")
    assert out == got
    for part in ("ticks", "commands_sent"):
        assert s_out["simulator"][part] == s_got["simulator"][part]
    replayed = cli_json(capsys, ["replay", str(log_api), "--json"])
    assert replayed == as_json(api.replay(log_api)) and replayed["identical"]


def test_errors_name_python_arguments(tmp_path: Path) -> None:
    with pytest.raises(api.InputError) as bad:
        api.load_campaign("kaplan-demo", runs=0, seed=-1)
    assert {"runs=0", "seed=-1"} <= {p.split(":")[0] for p in bad.value.problems}
    with pytest.raises(api.InputError) as unknown:
        api.load_scenario("nominal", **{"qualification.no_such_key": 1, "speed": object()})
    text = " ".join(unknown.value.problems)
    assert "speed=" in text and "--set" not in text
    spec = api.load_campaign("kaplan-demo", runs=5)
    api.campaign(spec, tmp_path / "c")
    with pytest.raises(api.InputError) as again:
        api.campaign(spec, tmp_path / "c")
    assert "resume=True" in str(again.value) and "--resume" not in str(again.value)
    assert "--resume" in " ".join(again.value.as_flags)  # the command's own words kept
    assert api.campaign(spec, tmp_path / "c", resume=True).summary["runs"] == 5
    with pytest.raises(api.InputError) as few:
        api.design("pathfinder-class", runs=100)
    assert "runs=100:" in str(few.value) and "give runs=741 or more, or preliminary=True" in str(
        few.value)


@settings(max_examples=60, deadline=None)
@example("back\\slash")
@example('a "quoted" \\" text')
@example("tab\tand\x7fdel and \x00")
@given(st.one_of(st.booleans(), st.integers(-10**12, 10**12),
                 st.floats(allow_nan=False, allow_infinity=False),
                 st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)),
                         min_size=1, max_size=12).filter(str.strip)))
def test_keyword_settings_read_back_as_given(value: Any) -> None:
    """A keyword setting reaches the scenario reader as the same value ``--set`` would."""
    (text,) = api.settings_text({"qualification__max_mach": value})
    assert text.startswith("qualification.max_mach=")
    read = parse_settings([text]).scenario["qualification"]["max_mach"]
    assert read == value and type(read) is type(value)


def test_non_finite_and_objects_are_refused_by_name() -> None:
    with pytest.raises(api.InputError) as bad:
        api.settings_text({"a": float("nan"), "b": None, "c__d": [1, float("inf")]})
    assert [p.split("=")[0] for p in bad.value.problems] == ["a", "b", "c.d"]


def test_public_names_are_documented() -> None:
    """docs/api.md lists every public name of the API, with its signature's arguments."""
    import inspect

    from chute.api_doc import api_markdown

    doc = (Path(__file__).resolve().parents[2] / "docs" / "api.md").read_text()
    assert doc == api_markdown(), "regenerate: python -m chute.api_doc > docs/api.md"
    for name in api.__all__:
        obj = getattr(api, name)
        assert f"`{name}" in doc, name
        if inspect.isfunction(obj):
            for arg in inspect.signature(obj).parameters:
                assert arg in doc, f"{name}({arg})"
        assert obj.__doc__ and obj.__doc__.strip(), name

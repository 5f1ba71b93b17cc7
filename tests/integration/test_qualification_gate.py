"""The qualification gate (issue 30, item 4): ``chute campaign ... --require-success P``
(or ``require_success`` in the campaign file) exits 1 when the 95% Wilson lower bound of
P(success) is below P, naming what failed; the summary lists the deploy reasons."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from chute.cli import main
from sim.campaign.results import qualification_gate, runs_needed, wilson_interval
from sim.campaign.spec import load_campaign

DEMO = Path(__file__).resolve().parents[2] / "configs" / "campaigns" / "kaplan-demo.toml"


def test_the_gate_passes_exactly_when_the_wilson_bound_reaches_it() -> None:
    summary = {"success_interval_95": list(wilson_interval(95, 100)), "failures": {"x": 5},
               "violations": {"max_mach": 3, "max_dynamic_pressure_pa": 0}}
    low = summary["success_interval_95"][0]
    assert qualification_gate(summary, low)["passed"]
    g = qualification_gate(summary, low + 1e-12)
    assert not g["passed"] and g["wilson_low"] == low
    assert g["violated_limits"] == {"max_mach": 3} and g["failures"] == {"x": 5}


@pytest.mark.parametrize("p", [0.5, 0.9, 0.99, 0.9973])
def test_runs_needed_is_the_fewest_flawless_runs_whose_bound_reaches_the_gate(p: float) -> None:
    n = runs_needed(p)
    assert n is not None and wilson_interval(n, n)[0] >= p > wilson_interval(n - 1, n - 1)[0]
    assert runs_needed(1.0) is None  # a finite campaign never shows certainty


@pytest.fixture(scope="module")
def flown(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("gate") / "c"
    assert main(["campaign", "kaplan-demo", "--runs", "8", "--out", str(out), "--quiet"]) == 0
    return out


def test_a_campaign_below_its_gate_exits_1_naming_the_bound_and_what_failed(
        flown: Path, capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    low = wilson_interval(8, 8)[0]  # 8 of 8: 0.676
    assert main(["campaign", "summary", str(flown), "--require-success", "0.9"]) == 1
    cap = capsys.readouterr()
    assert f"{low:.4f} is below the required 0.9" in cap.err
    assert f"without a failure, {runs_needed(0.9):,} runs reach it" in cap.err
    assert "qualification gate: 95% Wilson low" in cap.out and "FAILED" in cap.out
    assert "deploy reasons: ratio 8" in cap.out
    assert main(["campaign", "summary", str(flown), "--require-success", "0.6",
                 "--json"]) == 0
    gate = json.loads(capsys.readouterr().out)["gate"]
    assert gate["passed"] and gate["require_success"] == 0.6 and gate["wilson_low"] == low


@pytest.mark.parametrize("bad", ["1.5", "-0.1", "nan", "99"])
def test_a_gate_that_is_not_a_probability_is_bad_usage(flown: Path, bad: str,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["campaign", "summary", str(flown), "--require-success", bad]) == 2
    err = capsys.readouterr().err
    assert "--require-success" in err and "probability in [0, 1]" in err
    if bad == "99":
        assert "a percentage? give 0.99" in err


def test_the_campaign_file_sets_the_gate_and_the_flag_overrides_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = DEMO.read_text()
    gated = tmp_path / "gated.toml"
    gated.write_text(f"require_success = 0.9\n{text}")
    assert load_campaign(gated).require_success == 0.9
    assert load_campaign(DEMO).require_success is None
    out = tmp_path / "c"
    capsys.readouterr()
    assert main(["campaign", str(gated), "--runs", "8", "--out", str(out), "--quiet"]) == 1
    assert "below the required 0.9" in capsys.readouterr().err
    assert main(["campaign", str(gated), "--runs", "8", "--out", str(out), "--quiet",
                 "--resume", "--require-success", "0.5"]) == 0
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(f"require_success = 1.5\n{text}")
    assert main(["campaign", str(wrong), "--runs", "8", "--out", str(tmp_path / "w")]) == 2
    assert "require_success = 1.5 must be a probability" in capsys.readouterr().err
    assert not (tmp_path / "w").exists()


def test_invalid_draws_are_counted_apart_and_left_out_of_the_gate(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A run whose drawn input a model refuses (a negative entry speed here) is no trial
    of the trigger: the summary names it with its reason, P(success) and the gate's bound
    are over the other runs, and the campaign does not stop."""
    line = 'entry_velocity_mps = { distribution = "normal", mean = 7620.0, std = 15.0 }\n'
    text = DEMO.read_text()
    assert line in text
    camp = tmp_path / "wide.toml"
    camp.write_text(text.replace(line, "").replace("runs = 2000\n", "runs = 8\n")
                    + "\n[sweep]\nentry_velocity_mps = { values = "
                    "[7620.0, -5.0] }\nrepeats = 4\n")
    out = tmp_path / "c"
    assert main(["campaign", str(camp), "--out", str(out), "--quiet", "--json",
                 "--require-success", "0.5"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["runs"] == 8 and s["runs_counted"] == 4
    bad = s["invalid_draws"]
    assert bad["count"] == 4 and [d["run"] for d in bad["first"]] == [4, 5, 6, 7]
    assert sum(bad["reasons"].values()) == 4 and all("<drawn>" in r for r in bad["reasons"])
    assert "invalid_input" not in s["failures"]
    assert s["success_interval_95"] == list(wilson_interval(s["successes"], 4))
    assert s["gate"]["invalid_draws"] == 4
    assert s["gate"]["wilson_low"] == s["success_interval_95"][0]
    point = s["per_sweep_point"][1]
    assert point["runs_counted"] == 0 and point["success_probability"] is None
    assert main(["campaign", "summary", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "8 runs (4 invalid draws, not counted), 4 of 4 successes" in printed
    assert "invalid draws (inputs a model refused; excluded from P(success)): 4" in printed

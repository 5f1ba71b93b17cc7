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

"""``chute cone`` and ``chute mhd`` from the command line: JSON keys, defaults, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from chute.cli import main

KEYS = ("half_angle_deg", "shock_angle_deg", "cp", "pressure_ratio", "surface_temperature_k",
        "density_ratio", "alpha_surface")


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_cone_defaults_to_the_notes_case(capsys: pytest.CaptureFixture[str],
                                         tmp_path: Path) -> None:
    png = tmp_path / "cone.png"
    d = run_json(capsys, "cone", "--half-angle-deg", "20,40", "--json", "--plot", str(png))
    assert d["gas"] == "oxygen" and d["mach"] == 26.24
    assert d["pressure_pa"] == pytest.approx(1114.28, abs=0.01)
    assert d["temperature_k"] == pytest.approx(226.985, abs=0.001)
    assert png.stat().st_size > 10_000
    for row in d["results"]:
        for k in KEYS:
            assert k in row
            if k != "half_angle_deg":
                assert k + "_frozen" in row and k + "_perfect" in row
        assert row["surface_temperature_k"] < row["surface_temperature_k_frozen"]


def test_cone_perfect_gas_and_explicit_state(capsys: pytest.CaptureFixture[str]) -> None:
    d = run_json(capsys, "cone", "--gas", "perfect", "--gamma", "1.4", "--mach", "3",
                 "--pressure-pa", "1000", "--temperature-k", "250", "--half-angle-deg", "10",
                 "--json")
    row = d["results"][0]
    assert "cp_frozen" not in row and 10 < row["shock_angle_deg"] < 25


@pytest.mark.parametrize(("argv", "words"), [
    (["cone", "--half-angle-deg", "70"], "largest cone with an attached shock"),
    (["cone", "--mach", "0.8"], "supersonic"),
    (["cone", "--pressure-pa", "1000", "--temperature-k", "-3"], "must be positive"),
    (["cone", "--pressure-pa", "1000"], "go together"),
    (["cone", "--half-angle-deg", "0,95"], "out of range"),
    (["cone", "--mach", "nan"], "not finite"),
    (["cone", "--gas", "argon"], "unknown gas"),
    (["cone", "--gamma", "1.3"], "--gas perfect only"),
    (["cone", "--altitude-ft", "9e9"], "altitude"),
    (["mhd", "--profile", "odd", "--eps", "0", "--times", "1"], "must be positive"),
    (["mhd", "--profile", "odd", "--eps", "0.2", "--times", ","], "at least one number"),
    (["cone", "--half-angle-deg", ","], "at least one number"),
    (["mhd", "--profile", "odd", "--eps", "0.2", "--times", "-1"], ">= 0"),
    (["mhd", "--profile", "even", "--eps", "0.2", "--times", "1", "--clark"], "odd"),
    (["mhd", "--profile", "odd", "--eps", "0.2", "--times", "1", "--plot", "x.pdf"], ".png"),
])
def test_bad_input_is_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str],
                             words: str) -> None:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    assert code == 2
    assert words in capsys.readouterr().err


def test_mhd_json(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    png = tmp_path / "h.png"
    d = run_json(capsys, "mhd", "--profile", "gaussian", "--eps", "0.1", "--times", "0,0.5,1",
                 "--json", "--plot", str(png))
    assert png.exists()
    rows = d["times"]
    assert [r["t"] for r in rows] == [0.0, 0.5, 1.0]
    for r in rows:
        assert {"t", "lambda", "energy", "dissipation", "growth_threshold_x"} <= set(r)
    assert rows[0]["energy"] == pytest.approx(3.141592653589793 ** 0.5)
    assert rows[2]["energy"] < rows[1]["energy"] < rows[0]["energy"]
    c = run_json(capsys, "mhd", "--profile", "odd", "--eps", "0.2", "--times", "0.5",
                 "--clark", "--json")
    assert c["t_e"] == pytest.approx(0.5 * __import__("math").log(8.0))
    c = run_json(capsys, "mhd", "--profile", "odd", "--eps", "0.7", "--times", "0.5",
                 "--clark", "--json")
    assert c["t_e"] is None and "2/3" in c["t_e_note"]

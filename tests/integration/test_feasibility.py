"""A refused design says what would qualify (issue 30, item 1): the new user's
Phoenix-class lander (examples/phoenix_class) at its 8 km floor is refused with the
nominal's window in the box and each knob's nearest verified value; a 3 km floor
qualifies; a box no state of the nominal meets is named as infeasible before any
dispersion; no number in the refusal is inf or NaN."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from chute.cli import main
from sim.campaign.feasibility import Knob, number

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
PHOENIX = str(ROOT / "examples" / "phoenix_class" / "corridor.toml")
#: Few runs (a draft): the search flies about 35 designs; the qualified case in
#: docs/mission_design.md is the 2,000-run one.
RUNS = "80"
NOT_A_NUMBER = re.compile(r"\b(inf|nan)\b", re.IGNORECASE)


def design(capfd: pytest.CaptureFixture[str], out: Path, *extra: str, runs: str = RUNS
           ) -> tuple[int, dict, str]:
    rc = main(["fsw", "design", "--mission", PHOENIX, "--runs", runs, "--preliminary",
               "--out", str(out), "--json", *extra])
    cap = capfd.readouterr()
    return rc, json.loads(cap.out) if cap.out.strip() else {}, cap.err


@pytest.fixture(scope="module")
def refused(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict, str, Path]:
    out = tmp_path_factory.mktemp("phoenix") / "never.toml"
    import contextlib
    import io

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        rc = main(["fsw", "design", "--mission", PHOENIX, "--runs", RUNS, "--preliminary",
                   "--out", str(out), "--json"])
    return rc, json.loads(text.getvalue()), "", out


def test_the_8_km_floor_is_refused_naming_the_floor_that_qualifies(
        refused: tuple[int, dict, str, Path]) -> None:
    rc, rep, _, out = refused
    assert rc == 1 and not out.exists()
    assert rep["qualified"] is False and rep["binding_limit"] in ("altitude_m", "mach")
    assert rep["problems"] and not any(NOT_A_NUMBER.search(p) for p in rep["problems"])
    # the nominal is inside the box, but for a few seconds only: Mach 2 is met at ~9 km
    w = rep["nominal_window"]
    assert w["inside"] and 0.0 < w["window"]["duration_s"] < 10.0
    assert 8.0e3 < w["limits"]["mach"]["altitude_m"] < 10.0e3
    assert "inside the box for" in w["text"]
    alts = {a["set"]: a for a in rep["alternatives"]}
    assert set(alts) == {"qualification.min_altitude_km", "qualification.max_mach",
                         "qualification.max_dynamic_pressure_pa",
                         "dispersions.entry_flight_path_angle_deg.std",
                         "dispersions.entry_velocity_mps.std"}
    floor = alts["qualification.min_altitude_km"]
    assert floor["qualified"] is True and 1.0 < floor["value"] < 8.0
    assert floor["success_probability"] == 1.0
    assert all(m["margin"] >= 0.0 for m in floor["margins"].values())
    for a in alts.values():
        assert a["qualified"] or (a["why"] and not NOT_A_NUMBER.search(a["why"]))


def test_each_alternative_qualifies_when_given_back_with_set(
        refused: tuple[int, dict, str, Path], capfd: pytest.CaptureFixture[str],
        tmp_path: Path) -> None:
    _, rep, _, _ = refused
    for a in (a for a in rep["alternatives"] if a["qualified"]):
        rc, again, err = design(capfd, tmp_path / "p.toml", "--set", f"{a['set']}={a['value']}")
        assert rc == 0, (a["set"], err)
        assert again["verification"]["success_probability"] == 1.0


def test_a_3_km_floor_qualifies(capfd: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "p.toml"
    rc, rep, err = design(capfd, out, "--set", "qualification.min_altitude_km=3")
    assert rc == 0, err
    assert out.is_file() and rep["overrides"] == ["qualification.min_altitude_km=3"]
    margins = rep["verification"]["margins"]
    assert all(m["margin"] >= 0.0 for m in margins.values())
    # one limit table for design and verification: the inflation floor has its margin line
    assert margins["min_dynamic_pressure_pa"]["limit"] == 250.0


def test_a_box_the_nominal_never_meets_is_named_infeasible_before_any_dispersion(
        capfd: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, rep, err = design(capfd, tmp_path / "p.toml", "--set", "qualification.max_mach=1.2",
                          "--no-alternatives")
    assert rc == 1 and "alternatives" not in rep
    w = rep["nominal_window"]
    assert w["inside"] is False and w["window"] is None
    assert "infeasible even for the nominal entry" in w["text"]
    # where the nominal meets each limit: Mach 1.2 only below the 8 km floor
    assert w["limits"]["mach"]["altitude_m"] < 8.0e3 < w["limits"]["altitude_m"]["altitude_m"]
    assert "infeasible even for the nominal entry" in err
    assert not NOT_A_NUMBER.search(err)


def test_the_printed_refusal_names_the_alternatives_as_set_options(
        refused: tuple[int, dict, str, Path], capfd: pytest.CaptureFixture[str],
        tmp_path: Path) -> None:
    _, rep, _, _ = refused
    floor = next(a for a in rep["alternatives"] if a["set"].endswith("min_altitude_km"))
    rc = main(["fsw", "design", "--mission", PHOENIX, "--runs", RUNS, "--preliminary",
               "--out", str(tmp_path / "p.toml")])
    err = capfd.readouterr().err
    assert rc == 1
    assert f"--set qualification.min_altitude_km={floor['value']:g}" in err
    assert "feasible, each alone with the rest of the mission as it is" in err
    assert not NOT_A_NUMBER.search(err)


@given(st.floats(1e-6, 1e6), st.sampled_from(["down", "up"]))
def test_a_reported_value_is_rounded_to_the_relaxed_side(x: float, direction: str) -> None:
    knob = Knob("k", "k", direction, 1.0, "")
    r = knob.rounded(x)
    assert (r <= x * (1 + 1e-9)) if direction == "down" else (r >= x * (1 - 1e-9))
    assert abs(r - x) <= 10.0 ** (math.floor(math.log10(x)) - 2) * (1 + 1e-6)
    assert "e" not in number(r) and not NOT_A_NUMBER.search(number(r))


def test_the_lander_at_a_1_deg_corridor_qualifies_with_the_sensed_velocity_backup(
        capfd: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """The new user's +-1.0 deg 3-sigma delivery corridor (item 2), at the 3 km floor that
    qualifies the narrow one: no timer spans it, the sensed velocity loss does (200 runs:
    at 80 the tails are too close to the median for the peak timer to be refused)."""
    rc, rep, err = design(capfd, tmp_path / "p.toml", "--no-alternatives",
                          "--set", "qualification.min_altitude_km=3",
                          "--set", "dispersions.entry_flight_path_angle_deg.std=0.3333",
                          "--set", "dispersions.entry_flight_path_angle_deg.low=-14.5",
                          "--set", "dispersions.entry_flight_path_angle_deg.high=-11.5",
                          runs="200")
    assert rc == 0, err
    assert rep["parameters"]["backup_kind"] == "sensed_velocity"
    assert rep["rationale"]["backup_kind"]["rooms"]["entry_timer"] is None
    assert rep["verification"]["success_probability"] == 1.0

"""Table 1 under docs/reference.md section 4: every row cross-checked by an independent
integrator and by the physics the docs give for it (the printed values are
withheld; these are the checks that do not need them)."""

from __future__ import annotations

import math

import pytest

from sim.physics.trajectory import integrate_reference, reference_events
from sim.studies.paper import (
    PAPER_ENTRY_VELOCITY_MPS,
    TABLE1_CASES,
    paper_case,
    run_case,
    table1,
)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def rows():
    return {(r.atmosphere, r.entry_angle_deg): r for r in table1()}


@pytest.mark.parametrize("case", TABLE1_CASES)
def test_rk4_crossing_matches_dop853(case) -> None:
    """The 100 Hz RK4 continuous crossing equals an adaptive DOP853 solution
    (rtol 1e-12). Measured ~1e-11 relative in V, except G -90 deg (8.7e-8, 0.0003
    ft/s): its peak lies at the tropopause, where the density gradient jumps and
    the step across the kink loses RK4's order. Tolerance 5e-7 in V, 0.01 m in h."""
    c = paper_case(*case)
    ev = run_case(c)
    ref = reference_events(integrate_reference(*c.plant(), c.initial_state(), ev.crossing.time_s
                                               + 5.0), 0.12)
    assert ev.crossing.velocity_mps == pytest.approx(ref.crossing_state.velocity_mps, rel=5e-7)
    assert ev.crossing.altitude_m == pytest.approx(ref.crossing_state.altitude_m, abs=0.01)
    assert ev.peak.sensed_decel_mps2 == pytest.approx(ref.peak_decel_mps2, rel=5e-7)


@pytest.mark.parametrize("case", TABLE1_CASES)
def test_sampled_crossing_is_at_most_one_sample_late(case, rows) -> None:
    ev = rows[case].events
    dt = 1.0 / ev.sample_rate_hz
    assert ev.crossing.time_s <= ev.crossing_sampled.time_s < ev.crossing.time_s + dt + 1e-9
    assert ev.crossing_sampled.velocity_mps <= ev.crossing.velocity_mps


@pytest.mark.parametrize("case", TABLE1_CASES)
def test_stratosphere_deploys_obey_eq7_without_gravity(case, rows) -> None:
    """Where the whole pulse down to the crossing lies in the isothermal
    stratosphere, the flat, gravity-free run is exactly Allen-Eggers (Eq 7);
    in the troposphere it is not, and the docs say why."""
    r = rows[case]
    d = r.as_dict()
    eq7 = 0.097340418 * PAPER_ENTRY_VELOCITY_MPS
    if not d["deploy_in_troposphere"]:
        assert r.velocity_flat_no_gravity_mps == pytest.approx(eq7, rel=1e-5)
        # gravity adds 1-2% (docs/reference.md section 3), curvature little at these angles
        assert 1.005 < r.velocity_flat_mps / r.velocity_flat_no_gravity_mps < 1.02
    else:
        assert r.velocity_flat_no_gravity_mps > 1.1 * eq7


def test_g_rows_deploy_in_the_troposphere_the_others_above(rows) -> None:
    where = {k: r.as_dict()["deploy_in_troposphere"] for k, r in rows.items()}
    assert where == {k: k[0] == "G" for k in rows}


def test_vertical_entries_feel_no_curvature(rows) -> None:
    for k, r in rows.items():
        if k[1] == -90.0:
            assert r.events.crossing.velocity_mps == pytest.approx(r.velocity_flat_mps, rel=1e-9)
            assert math.degrees(r.events.crossing.flight_path_angle_rad) == pytest.approx(-90.0)


def test_docs_table1_matches_the_computation(rows) -> None:
    """docs/validation.md's computed Table 1 is what the code computes now."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "validation.md").read_text()
    section = text.split("## Table 1", 1)[1].split("### ", 1)[0]
    found = 0
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 6 or cells[0] not in "GHIJ" or not cells[0]:
            continue
        key = (cells[0], float(cells[1].replace("−", "-")))
        d = rows[key].as_dict()
        assert float(cells[2]) == pytest.approx(d["velocity_fps"], abs=0.051), key
        assert float(cells[3]) == pytest.approx(d["altitude_ft"], abs=0.51), key
        assert float(cells[4]) == pytest.approx(d["velocity_fps_sampled"], abs=0.051), key
        assert float(cells[5]) == pytest.approx(d["altitude_ft_sampled"], abs=0.51), key
        found += 1
    assert found == len(TABLE1_CASES)

"""The backup choices flown in the closed loop and compared by the design (issue 30,
item 2): the sensed-velocity backup deploys inside the box when the ratio path never
fires, later and slower for a larger fraction; ``fsw design --compare`` designs and
verifies each choice on the same runs and names the widest flight-path-angle corridor
each qualifies."""

from __future__ import annotations

import json

import pytest

from chute.cli import main

#: The 1.0 deg 3-sigma Pathfinder-class design's values (docs/mission_design.md) with the
#: ratio path disabled (a ratio the deceleration never falls to above the floor).
VELOCITY = ["fsw.backup_kind=sensed_velocity", "fsw.expected_entry_velocity_mps=7474.1",
            "fsw.deploy_ratio=0.001", "fsw.backup_delay_s=161.7", "fsw.arm_timeout_s=197.6"]


def fly(capsys: pytest.CaptureFixture[str], fraction: float) -> dict:
    items = [*VELOCITY, f"fsw.backup_velocity_loss_fraction={fraction}"]
    main(["run", "--scenario", "pathfinder_class", "--json",
          *(w for s in items for w in ("--set", s))])
    return json.loads(capsys.readouterr().out)


def test_the_sensed_velocity_backup_deploys_in_the_box_when_the_ratio_never_fires(
        capsys: pytest.CaptureFixture[str]) -> None:
    r = fly(capsys, 0.9665)
    assert r["deploy_reason"] == "backup_velocity" and r["passed"]
    early = fly(capsys, 0.96)
    assert early["deploy_reason"] == "backup_velocity"
    assert early["deploy_time_s"] < r["deploy_time_s"]
    assert early["deploy_velocity_mps"] > r["deploy_velocity_mps"]


@pytest.mark.slow
def test_fsw_design_compare_designs_each_backup_on_the_same_runs(
        capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    rc = main(["fsw", "design", "--mission", "pathfinder-class", "--runs", "60",
               "--preliminary", "--compare", "--out", str(tmp_path / "p.toml"), "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert rc == 0 and rep["parameters"]["backup_kind"] == "entry_timer"
    rows = {r["backup"]: r for r in rep["comparison"]}
    assert set(rows) == {"entry_timer", "peak_timer", "sensed_velocity"}
    assert rows["entry_timer"]["qualified"]
    for r in rows.values():
        assert set(r) >= {"backup", "qualified", "margins", "widest_flight_path_angle_3sigma_deg"}
        if r["qualified"]:
            assert all(m["margin"] >= 0.0 for m in r["margins"].values())
            # the mission's own 0.2 deg corridor qualifies, so the widest is at least it
            assert r["widest_flight_path_angle_3sigma_deg"] >= 3 * 0.067 - 1e-9
    # the sensed velocity follows the corridor where the timers cannot
    assert rows["sensed_velocity"]["widest_flight_path_angle_3sigma_deg"] > (
        rows["entry_timer"]["widest_flight_path_angle_3sigma_deg"])

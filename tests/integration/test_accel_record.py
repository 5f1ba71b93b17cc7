"""``chute run --accel-record FILE``: a measured record drives the flight software instead
of the IMU model (``sim.closedloop.recorded``).

The check that it is the IMU's place the record takes and nothing else: a record that is
the IMU's own output (one channel, with its noise and the vehicle's oscillation) flies
the same ticks, readings and deploy as the IMU-driven run; any other record changes them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from chute.cli import main
from sim.closedloop.flight import run
from sim.closedloop.recorded import run_recorded
from sim.closedloop.scenario import load_scenario, parse_settings
from sim.files import write_table_atomic
from sim.sensors.record import AccelRecord, held_sample, record_end_s

ONE_CHANNEL = ("fsw.n_channels=1",)


@pytest.fixture(scope="module")
def imu_run():
    s = load_scenario("pathfinder_class", overrides=parse_settings(list(ONE_CHANNEL)))
    return s, run(s, history=True)


def _record(result, scale: float = 1.0, rows: int | None = None) -> AccelRecord:
    h = result.history
    n = h["time_s"].size if rows is None else rows
    return AccelRecord(time_s=h["time_s"][:n], axial_mps2=scale * h["reading_mps2"][:n],
                       replaced=np.zeros(n, bool), source="the IMU's own output")


def test_the_imus_own_output_as_a_record_flies_the_same_run(imu_run) -> None:
    s, a = imu_run
    b = run_recorded(s, _record(a), history=True)
    assert b.deploy_tick == a.deploy_tick and b.deploy_reason == a.deploy_reason
    assert b.deploy_velocity_mps == a.deploy_velocity_mps
    assert b.verdicts == a.verdicts and b.events == a.events
    k = a.deploy_tick
    assert np.array_equal(b.history["reading_mps2"][:k + 1], a.history["reading_mps2"][:k + 1])
    assert np.array_equal(b.history["velocity_mps"], a.history["velocity_mps"])
    assert b.sensor_source["kind"] == "record" and a.sensor_source == {"kind": "imu"}


def test_another_record_changes_the_deploy(imu_run) -> None:
    s, a = imu_run
    # the same pulse read 10 % low, up to the IMU run's deploy (after it the record holds
    # that run's canopy loads): the held peak is 10 % lower, entry is detected later
    b = run_recorded(s, _record(a, scale=0.9, rows=a.deploy_tick + 1))
    assert b.peak_decel_mps2 == pytest.approx(0.9 * a.peak_decel_mps2, rel=1e-6)
    assert b.deploy_tick != a.deploy_tick


def test_outside_the_record_the_samples_are_invalid(imu_run) -> None:
    s, a = imu_run
    b = run_recorded(s, _record(a, rows=1000))
    assert b.counters["invalid_samples"] > 0


def test_the_reading_is_the_newest_sample_at_or_before_the_tick() -> None:
    times = np.array([0.0, 0.1, 0.25, 0.3])
    values = np.array([1.0, 2.0, 3.0, 4.0])
    end = record_end_s(times)
    assert end == pytest.approx(0.4)  # the last sample holds for the median spacing
    read = [held_sample(times, values, t, end) for t in (-0.01, 0.0, 0.09, 0.1, 0.26, 0.3, 0.4)]
    assert np.isnan(read[0])
    assert read[1:] == [1.0, 1.0, 2.0, 3.0, 4.0, 4.0]
    assert np.isnan(held_sample(times, values, 0.41, end))  # past the last sample's interval


@given(st.lists(st.floats(0.0, 100.0, allow_nan=False), min_size=2, max_size=30, unique=True),
       st.floats(-5.0, 205.0, allow_nan=False))
def test_the_held_record_never_reads_a_later_sample(times: list[float], t: float) -> None:
    ts = np.array(sorted(times))
    end = record_end_s(ts)
    x = held_sample(ts, np.arange(ts.size, dtype=float), t, end)
    if t < ts[0] or t > end:
        assert np.isnan(x)
        return
    k = int(x)
    assert ts[k] <= t  # never a later sample ...
    assert k == ts.size - 1 or ts[k + 1] > t  # ... and never an older one than the newest


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_the_command_reads_a_record(imu_run, tmp_path: Path, suffix: str,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    _s, a = imu_run
    path = tmp_path / f"record{suffix}"
    rec = _record(a)
    write_table_atomic(path, {"time_s": rec.time_s, "axial_mps2": rec.axial_mps2})
    code = main(["run", "--scenario", "pathfinder_class", "--set", ONE_CHANNEL[0],
                 "--accel-record", str(path), "--json"])
    r = json.loads(capsys.readouterr().out)
    assert code in (0, 1)
    assert r["deploy_tick"] == a.deploy_tick and r["sensor_source"]["file"] == str(path)


def test_bad_records_are_refused_naming_every_problem(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.csv"
    path.write_text("time_s,axial_mps2\n0.0,1.0\n0.01,x\n0.005,2.0\n0.02\n")
    code = main(["run", "--accel-record", str(path), "--plant", "jsbsim",
                 "--accel-record-shift-s", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "'x' is not a number" in err and "line 5 has 1 fields" in err
    assert "--plant jsbsim" in err
    assert main(["run", "--accel-record-shift-s", "2"]) == 2
    assert "shifts an --accel-record" in capsys.readouterr().err
    path.write_text("time_s,axial_mps2\n0.0,1.0\n0.0,2.0\n")
    assert main(["run", "--accel-record", str(path)]) == 2
    assert "times must be strictly increasing" in capsys.readouterr().err

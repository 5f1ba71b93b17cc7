"""The results' schema from one source: each record field lands in its own column
(sentinel values, one per column, through every writer and reader), the end
reasons are one IntEnum, and the campaign manifest carries SCHEMA_VERSION."""

from __future__ import annotations

import typing

import numpy as np
import pytest

from flightsw.trigger import Telemetry
from sim.campaign.kernel import OUTCOME_COLUMNS, store_outcome
from sim.campaign.runner import result_columns
from sim.closedloop.eventlog import EVENT_COLUMNS
from sim.closedloop.flight import read_telemetry
from sim.closedloop.loop import END_REASONS, EndReason, FlightOutcome, log_event
from sim.closedloop.scenario import Qualification


def sentinel_outcome() -> FlightOutcome:
    """Field j holds 1000 + j (ints stay ints), so a swapped column shows."""
    hints = typing.get_type_hints(FlightOutcome)
    return FlightOutcome(*(hints[f](1000 + j) for j, f in enumerate(FlightOutcome._fields)))


def test_outcome_writer_puts_field_j_in_column_j() -> None:
    row = np.full(len(OUTCOME_COLUMNS), np.nan)
    store_outcome(row, sentinel_outcome())
    assert row.tolist() == [1000.0 + j for j in range(len(OUTCOME_COLUMNS))]
    assert OUTCOME_COLUMNS == FlightOutcome._fields


def sentinel_telemetry() -> Telemetry:
    hints = typing.get_type_hints(Telemetry)
    values = []
    for j, f in enumerate(Telemetry._fields):
        kind = hints[f]
        if typing.get_origin(kind) is tuple:
            values.append(tuple(2000 + 10 * j + i for i in range(len(typing.get_args(kind)))))
        elif kind is bool:
            values.append(j % 2 == 0)
        else:
            values.append(kind(2000 + 10 * j))
    return Telemetry(*values)


def test_event_row_round_trips_every_telemetry_field() -> None:
    tel = sentinel_telemetry()
    log = np.full((2, len(EVENT_COLUMNS)), np.nan)
    assert log_event(log, 0, 77, 5, tel) == 1
    assert log[0, 0] == 77 and log[0, 1] == 5
    back = read_telemetry(log[0])
    assert back == tel._replace(tick=77)  # the event's own tick replaces the step's
    assert np.isnan(log[1]).all()
    assert log_event(log[:1], 1, 0, 1, tel) == 2  # a full log counts, does not write


def test_result_columns_take_each_outcome_column_by_name() -> None:
    names = list(OUTCOME_COLUMNS)
    out = np.array([[float(1000 + j) for j in range(len(names))]])
    out[0, names.index("end_reason")] = EndReason.AFTER_DEPLOY
    out[0, names.index("deploy_reason")] = 1
    out[0, names.index("faults")] = 0
    qual = Qualification(max_dynamic_pressure_pa=1e9, max_mach=1e9, max_heating_ratio=1e9,
                         heating_exponent=3.0, min_altitude_m=-1e9)
    cols = result_columns(np.array([3]), {}, out, np.array([10.0]), [qual], [""])

    def sent(name: str) -> float:
        return 1000.0 + names.index(name)

    for col in ("deploy_velocity_mps", "deploy_altitude_m", "deploy_mach",
                "deploy_dynamic_pressure_pa", "deploy_heating_ratio_n3",
                "deploy_heating_ratio_n3_5", "true_peak_decel_mps2", "invalid_samples",
                "saturated_samples", "spikes_rejected"):
        assert cols[col][0] == sent(col), col
    assert cols["deploy_tick"][0] == sent("deploy_tick")
    assert cols["deploy_time_s"][0] == sent("deploy_tick") / 10.0
    assert cols["peak_decel_mps2"][0] == sent("deploy_peak_mps2")
    assert cols["deploy_heating_ratio"][0] == sent("deploy_heating_ratio_n3")
    assert cols["true_peak_time_s"][0] == sent("true_peak_tick") / 10.0
    assert cols["end_time_s"][0] == sent("last_tick") / 10.0
    assert cols["end_reason"] == ["after_deploy"]
    assert cols["deploy_reason"] == ["ratio"]


def test_end_reasons_are_one_append_only_enum() -> None:
    # values are in stored results: existing ones never change
    assert [(r.value, r.label) for r in EndReason] == [
        (0, "time_limit"), (1, "ground"), (2, "stop_altitude"), (3, "above_atmosphere"),
        (4, "after_deploy"), (5, "numerical_failure")]
    assert END_REASONS == tuple(r.label for r in EndReason)


class Open(typing.NamedTuple):
    a: float
    b: tuple[float, ...]


class Texty(typing.NamedTuple):
    a: float
    b: str


@pytest.mark.parametrize(("cls", "match"), [(Open, "fixed-length"), (Texty, "scalars only")])
def test_row_writer_refuses_what_cannot_live_in_a_row(cls: type, match: str) -> None:
    from sim.rows import row_reader, row_writer

    with pytest.raises(TypeError, match=match):
        row_writer(cls)
    with pytest.raises(TypeError, match=match):
        row_reader(cls)

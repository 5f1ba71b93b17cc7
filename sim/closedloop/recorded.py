"""A measured accelerometer record as the sensor: the 3-DOF flies, the trigger reads the record.

``chute run --accel-record FILE``. The closed loop is the same skeleton
(:func:`sim.closedloop.loop.closed_loop`) with the 3-DOF plant and the on-board
trigger; only what the sensor is given changes (:data:`RECORDED`'s ``sensed``
hook): at tick k the record's newest sample at or before t_k = k / rate (a
zero-order hold: what a flight computer polling that sensor reads; nothing from
the future), NaN outside the record's span (the trigger counts those samples
invalid). The record's clock is the run's: t = 0 is the scenario's entry state.

The record already is a sensor's output, so the IMU model's own errors are left
out: the assembly keeps its channel count, full scale and the scenario's fault
injections, and has no bias, scale factor, misalignment, noise, quantization,
oscillation or filter (:func:`pass_through`). Every channel reads the record.
With those, a record that is the IMU's own output (one channel) flies the same
ticks as the IMU-driven run (``tests/integration/test_accel_record.py``).

The plant still flies the scenario's trajectory: the deploy conditions and the
qualification verdicts are the simulated vehicle's at the tick the record made
the trigger deploy.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from sim.closedloop.eventlog import EVENT_COLUMNS
from sim.closedloop.flight import (
    RunResult,
    build_imu,
    needs_reference,
    prepare,
    reference_peak,
    result_from_outcome,
)
from sim.closedloop.loop import (
    HISTORY_COLUMNS,
    FlightOptions,
    Plant,
    Track,
    specialise,
)
from sim.closedloop.onboard import ONBOARD, onboard_computer
from sim.closedloop.scenario import Scenario
from sim.closedloop.threedof import (
    ThreeDofPlant,
    plant_advance,
    plant_aero,
    plant_track,
    three_dof_plant,
)
from sim.physics.dynamics import AeroConditions, TrajectoryState
from sim.sensors.imu import AoaModel, ChannelModel, ImuModel, imu_params
from sim.sensors.record import HOLD_METHOD, AccelRecord, held_sample, record_end_s


class RecordedPlant(NamedTuple):
    """The 3-DOF plant and where its record sits in the tables array.

    Attributes
    ----------
    plant : ThreeDofPlant
        The flight.
    offset : int
        Index of the record's first time in ``tables``; its values follow the times.
    rows : int
        Samples in the record.
    end_s : float
        The end of the record's span, s (:func:`sim.sensors.record.record_end_s`).
    """

    plant: ThreeDofPlant
    offset: int
    rows: int
    end_s: float


def _state(p: RecordedPlant) -> TrajectoryState:
    return p.plant.state


def _aero(p: RecordedPlant, state: TrajectoryState, tables: np.ndarray) -> AeroConditions:
    return plant_aero(p.plant, state, tables)


def _sensed(p: RecordedPlant, state: TrajectoryState, aero: AeroConditions, tables: np.ndarray,
            k: int, opts: FlightOptions) -> AeroConditions:
    value = held_sample(tables[p.offset:p.offset + p.rows],
                        tables[p.offset + p.rows:p.offset + 2 * p.rows],
                        k / opts.sample_rate_hz, p.end_s)
    return aero._replace(drag_per_mass_mps2=value, lift_per_mass_mps2=0.0)


def _advance(p: RecordedPlant, state: TrajectoryState, aero: AeroConditions,
             tables: np.ndarray, canopy_changed: bool, canopy_cda_over_mass_m2_kg: float,
             opts: FlightOptions) -> RecordedPlant:
    return p._replace(plant=plant_advance(p.plant, state, aero, tables, canopy_changed,
                                          canopy_cda_over_mass_m2_kg, opts))


def _track(p: RecordedPlant) -> Track:
    return plant_track(p.plant)


#: The 3-DOF plant whose sensor reads a record.
RECORDED = Plant(state=_state, aero=_aero, sensed=_sensed, advance=_advance, track=_track)
#: The closed loop with it and the on-board trigger.
fly_recorded = specialise("fly_recorded", RECORDED, ONBOARD)


def pass_through(model: ImuModel) -> ImuModel:
    """The assembly with its channel count, full scales and faults, and no error of its own."""
    return ImuModel(channels=tuple(ChannelModel(full_scale_mps2=c.full_scale_mps2)
                                   for c in model.channels),
                    sample_rate_hz=model.sample_rate_hz, aoa=AoaModel(), faults=model.faults)


def run_recorded(scenario: Scenario, record: AccelRecord, history: bool = False) -> RunResult:
    """Fly a scenario with the trigger reading ``record`` instead of the IMU model.

    Parameters
    ----------
    scenario : Scenario
        The run (plant, parameters, commands, faults, limits).
    record : AccelRecord
        The measured axial acceleration, on the run's clock.
    history : bool
        Keep the per-tick arrays (their raw reading is the record's).

    Returns
    -------
    RunResult
        Its ``sensor_source`` names the record and how it was read.
    """
    flight = prepare(scenario)
    ref = reference_peak(scenario) if needs_reference(scenario) else None
    imu = imu_params(pass_through(build_imu(scenario, ref)), scenario.seed, scenario.run)
    offset = flight.tables.size
    tables = np.concatenate([flight.tables, record.time_s, record.axial_mps2])
    setup = flight.setup._replace(imu=imu)
    opts = setup.options
    rows = opts.max_ticks + 1 if history else 0
    hist = np.zeros((rows, len(HISTORY_COLUMNS)))
    log = np.zeros((opts.max_ticks + 2 + flight.commands.shape[0], len(EVENT_COLUMNS)))
    plant = RecordedPlant(plant=three_dof_plant(setup.plant, setup.initial), offset=offset,
                          rows=int(record.time_s.size), end_s=record_end_s(record.time_s))
    out = fly_recorded(plant, onboard_computer(setup.fsw), setup, tables, flight.imu_faults,
                       flight.commands, hist, log)
    result = result_from_outcome(scenario, out, log, hist if history else None)
    return dataclasses.replace(result, sensor_source={
        "kind": "record", "file": record.source, "samples": int(record.time_s.size),
        "from_s": float(record.time_s[0]), "to_s": float(record.time_s[-1]),
        "reading": HOLD_METHOD})

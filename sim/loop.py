"""One closed-loop flight as a pure, numba-compatible function: :func:`fly`.

This is the loop of ARCHITECTURE.md, written once. :func:`sim.closed_loop.run`
calls it interpreted (or compiled) for one run; the campaign kernel
(:mod:`sim.campaign.kernel`) calls the same source compiled for blocks of
runs in parallel. Per tick k (t = k / rate)::

    sample_k = imu(truth_k, k)        sim.imu.imu_sample
    unless frame k is dropped:
        commands due by k          -> flightsw.handle_command (tick k)
        state, out_k = flightsw.step(state, sample_k, params)
    truth_{k+1} = rk4^n(truth_k, dt)  sim.dynamics.rk4_step, dt = 1 / (rate n), with the
                                      canopy drag the deploy command has produced by then

What :func:`fly` reads is flat: a :class:`FlightSetup` of scalar NamedTuples,
and beside it three contiguous arrays (the plant's packed tables, the IMU's
fault rows, the ground commands), passed as arguments and never held in a
tuple, because a compiled RK4 step on a NamedTuple holding ten arrays cost
about ten times one on scalars (docs/campaigns.md). :func:`sim.closed_loop.prepare` returns them
together as a :class:`PreparedFlight`, so ``fly(*flight, history, log)`` flies it.
Everything it returns is a :class:`FlightOutcome` of scalars plus what it
wrote into the caller's history and event-log arrays (rows beyond their size
are counted, not written, so a campaign passes empty arrays).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from flightsw.parameters import Params
from flightsw.trigger import (
    Command,
    Inputs,
    Mode,
    Telemetry,
    handle_command,
    initial_state,
    step,
    telemetry,
)
from sim.dynamics import (
    AeroConditions,
    DynamicsParams,
    TrajectoryState,
    aero_conditions,
    rhs,
    rhs_from_aero,
    rk4_step,
    rk4_step_from,
    with_canopy,
)
from sim.heating import HeatingReference, heating_ratio
from sim.imu import ImuParams, imu_initial_state, imu_sample
from sim.rng import STREAM_TIMING, uniform

#: How a flight ended (values are part of the results' schema; append-only).
END_TIME_LIMIT = 0
END_GROUND = 1
END_STOP_ALTITUDE = 2
END_ABOVE_ATMOSPHERE = 3
END_AFTER_DEPLOY = 4
END_NUMERICAL = 5
END_REASONS = ("time_limit", "ground", "stop_altitude", "above_atmosphere", "after_deploy",
               "numerical_failure")

#: Columns of the history array.
HISTORY_COLUMNS = ("time_s", "velocity_mps", "altitude_m", "true_decel_mps2", "reading_mps2",
                   "filtered_mps2", "peak_mps2", "threshold_mps2", "mode")
#: Columns of the event log: the event's tick and id mask, then the telemetry frame.
EVENT_COLUMNS = ("tick", "mask", *(
    name for f in Telemetry._fields
    for name in ((f"{f}0", f"{f}1", f"{f}2") if f == "channel_health" else (f,))))


class FlightOptions(NamedTuple):
    """Run options of one flight (SI; ticks are FSW sample ticks)."""

    sample_rate_hz: float
    rk4_substeps: int
    max_ticks: int
    floor_altitude_m: float
    stop_altitude_m: float
    ceiling_altitude_m: float
    stop_after_deploy_s: float
    frame_drop_every: int
    sample_jitter_fraction: float
    seed: int
    run: int
    canopy_cda_over_mass_m2_kg: float
    inflation_delay_s: float
    inflation_time_s: float
    heating_reference_density_kg_m3: float
    heating_reference_velocity_mps: float


class FlightSetup(NamedTuple):
    """The scalars of one flight (built by :func:`sim.closed_loop.prepare`)."""

    plant: DynamicsParams
    initial: TrajectoryState
    imu: ImuParams
    fsw: Params
    options: FlightOptions


class PreparedFlight(NamedTuple):
    """A prepared flight: its scalars and the arrays :func:`fly` reads beside them.

    Attributes
    ----------
    setup : FlightSetup
        Scalars only.
    tables : numpy.ndarray
        The plant's flat float64 tables (:func:`sim.dynamics.plant_tables`).
    imu_faults : numpy.ndarray
        Fault rows, shape (n, len(sim.imu.FAULT_COLUMNS)) (:func:`sim.imu.imu_faults`).
    commands : numpy.ndarray
        Ground commands, (tick, CommandId) int64 rows sorted by tick.
    """

    setup: FlightSetup
    tables: np.ndarray
    imu_faults: np.ndarray
    commands: np.ndarray


class FlightOutcome(NamedTuple):
    """What a flight produced (SI). ``deploy_tick`` is -1 when nothing deployed."""

    deploy_tick: int
    deploy_velocity_mps: float
    deploy_altitude_m: float
    deploy_mach: float
    deploy_dynamic_pressure_pa: float
    deploy_heating_ratio_n3: float
    deploy_heating_ratio_n3_5: float
    deploy_reason: int
    deploy_peak_mps2: float
    true_peak_decel_mps2: float
    true_peak_tick: int
    end_reason: int
    last_tick: int
    final_mode: int
    faults: int
    invalid_samples: int
    saturated_samples: int
    spikes_rejected: int
    frames_rejected: int
    events_logged: int


def canopy_open_fraction(time_since_command_s: float, inflation_delay_s: float,
                         inflation_time_s: float) -> float:
    """Fraction of the canopy's C_D A acting: 0 until the delay, then linear to 1.

    Parameters
    ----------
    time_since_command_s : float
        Time since the deploy command, s.
    inflation_delay_s, inflation_time_s : float
        Delay before the canopy starts to fill, and its fill time, s.
    """
    t = time_since_command_s - inflation_delay_s
    if t < 0.0:
        return 0.0
    if inflation_time_s <= 0.0 or t >= inflation_time_s:
        return 1.0
    return t / inflation_time_s


def _log_event(log: np.ndarray, n: int, tick: int, mask: int, tel: Telemetry) -> int:
    if n < log.shape[0]:
        row = log[n]
        row[0] = tick
        row[1] = mask
        row[2] = tick  # the event's own tick, not the last step's
        row[3] = tel.mode
        row[4] = tel.deploy
        row[5] = tel.deploy_reason
        row[6] = tel.inhibited
        row[7] = tel.raw_mps2
        row[8] = tel.filtered_mps2
        row[9] = tel.peak_mps2
        row[10] = tel.peak_tick
        row[11] = tel.ratio
        row[12] = tel.threshold_mps2
        row[13] = tel.vote_count
        row[14] = tel.fall_count
        row[15] = tel.onset_count
        row[16] = tel.channel_health[0] + 0  # IntEnum value
        row[17] = tel.channel_health[1] + 0
        row[18] = tel.channel_health[2] + 0
        row[19] = tel.channels_in_service
        row[20] = tel.invalid_samples
        row[21] = tel.saturated_samples
        row[22] = tel.spikes_rejected
        row[23] = tel.frames_rejected
        row[24] = tel.ticks_since_entry
        row[25] = tel.peak_ticks_after_entry
        row[26] = tel.peak_velocity_loss_mps
        row[27] = tel.faults
    return n + 1


def sensed_conditions(state: TrajectoryState, plant: DynamicsParams, tables: np.ndarray,
                      aero: AeroConditions, k: int, opts: FlightOptions) -> AeroConditions:
    """The conditions the IMU samples at tick ``k`` (shared with the HIL simulator).

    ``aero`` is the truth at t_k. With jitter the sample is taken at t_k + delta
    (delta uniform in +-jitter/rate from the timing stream, :func:`sample_offset_s`)
    but carries tick k.
    """
    if opts.sample_jitter_fraction > 0.0:
        return aero_conditions(rk4_step(state, sample_offset_s(k, opts), plant, tables), plant,
                               tables)
    return aero


def frame_dropped(k: int, opts: FlightOptions) -> bool:
    """True if the drop rule removes tick ``k``'s frame (the sensor still ran)."""
    drop_every = opts.frame_drop_every
    return drop_every > 0 and k % drop_every == drop_every - 1


def sample_offset_s(k: int, opts: FlightOptions) -> float:
    """The jitter of tick ``k``'s sample time, s (0 without jitter)."""
    if opts.sample_jitter_fraction <= 0.0:
        return 0.0
    return (2.0 * uniform(opts.seed, opts.run, STREAM_TIMING, k) - 1.0
            ) * opts.sample_jitter_fraction / opts.sample_rate_hz


class DeployConditions(NamedTuple):
    """The true conditions at a deploy command (SI)."""

    velocity_mps: float
    altitude_m: float
    mach: float
    dynamic_pressure_pa: float
    heating_ratio_n3: float
    heating_ratio_n3_5: float


def deploy_conditions(state: TrajectoryState, aero: AeroConditions,
                      opts: FlightOptions) -> DeployConditions:
    """V, h, Mach, q and the heating ratios (n = 3 and 3.5) at a deploy."""
    ref = HeatingReference(opts.heating_reference_density_kg_m3,
                           opts.heating_reference_velocity_mps)
    return DeployConditions(
        state.velocity_mps, state.altitude_m, aero.mach, aero.dynamic_pressure_pa,
        heating_ratio(aero.density_kg_m3, state.velocity_mps, 3.0, ref),
        heating_ratio(aero.density_kg_m3, state.velocity_mps, 3.5, ref))


def end_check(state: TrajectoryState, k: int, deploy_tick: int, opts: FlightOptions) -> int:
    """The END_* reason the flight stops at after tick ``k``, or -1 to go on."""
    stop_alt = max(opts.floor_altitude_m, opts.stop_altitude_m)
    if state.altitude_m <= stop_alt:
        return END_GROUND if stop_alt == opts.floor_altitude_m else END_STOP_ALTITUDE
    if state.altitude_m > opts.ceiling_altitude_m:
        return END_ABOVE_ATMOSPHERE
    if k >= opts.max_ticks:
        return END_TIME_LIMIT
    if deploy_tick >= 0 and (k - deploy_tick) / opts.sample_rate_hz >= opts.stop_after_deploy_s:
        return END_AFTER_DEPLOY
    return -1


def state_is_finite(state: TrajectoryState) -> bool:
    """Speed positive and every state component finite (else END_NUMERICAL)."""
    return (state.velocity_mps > 0.0 and math.isfinite(state.velocity_mps)
            and math.isfinite(state.altitude_m) and math.isfinite(state.flight_path_angle_rad))


def advance_tick(state: TrajectoryState, aero: AeroConditions, body: DynamicsParams,
                 plant: DynamicsParams, tables: np.ndarray, fill: float, k: int,
                 deploy_tick: int,
                 opts: FlightOptions) -> tuple[TrajectoryState, DynamicsParams, float]:
    """truth_{k+1}: RK4 substeps with the canopy the deploy command has opened by k + 1.

    ``aero`` is the truth's aerodynamics at t_k under ``plant``; the first RK4
    stage reuses it unless the canopy changes the plant at this tick.
    Returns the new state, the plant in effect and the canopy's open fraction.
    """
    rate = opts.sample_rate_hz
    same_plant = True
    if deploy_tick >= 0:
        new_fill = canopy_open_fraction((k + 1 - deploy_tick) / rate, opts.inflation_delay_s,
                                        opts.inflation_time_s)
        if new_fill != fill:
            fill = new_fill
            plant = with_canopy(body, fill * opts.canopy_cda_over_mass_m2_kg)
            same_plant = False
    n_sub = opts.rk4_substeps
    dt = 1.0 / (rate * n_sub)
    if same_plant:
        k1 = rhs_from_aero(state, aero, plant)
    else:
        k1 = rhs(state, plant, tables)
    state = rk4_step_from(state, k1, dt, plant, tables)
    if n_sub > 1:
        state = rk4_steps(state, n_sub - 1, dt, plant, tables)
    return state, plant, fill


def rk4_steps(state: TrajectoryState, n: int, dt_s: float, plant: DynamicsParams,
              tables: np.ndarray) -> TrajectoryState:
    """``n`` RK4 steps of ``dt_s`` s."""
    for _ in range(n):
        state = rk4_step(state, dt_s, plant, tables)
    return state


# a loop that passes the tables array: a call of its own (made only with substeps), so
# the closed loop's inlined body has no loop that keeps numba from pruning the array's
# reference counting
rk4_steps.jit_inline = False  # type: ignore[attr-defined]


def fly(setup: FlightSetup, tables: np.ndarray, imu_faults: np.ndarray, commands: np.ndarray,
        history: np.ndarray, event_log: np.ndarray) -> FlightOutcome:
    """Fly one closed-loop run to its stop condition.

    Parameters
    ----------
    setup : FlightSetup
        Plant, entry state, IMU, flight-software parameters, options.
    tables, imu_faults, commands : numpy.ndarray
        The arrays of the :class:`PreparedFlight` (see there).
    history : numpy.ndarray, shape (rows, len(HISTORY_COLUMNS))
        Per-tick record, written for ticks < rows (pass shape (0, 9) for none).
    event_log : numpy.ndarray, shape (rows, len(EVENT_COLUMNS))
        One row per nonzero event mask (command responses and steps), written
        while rows last; ``events_logged`` counts them all.

    Returns
    -------
    FlightOutcome
        Deploy conditions are the true state at the tick the command is issued;
        a non-finite or non-positive speed ends the flight as ``END_NUMERICAL``.
    """
    body = setup.plant
    plant = body
    opts = setup.options
    p = setup.fsw
    imu = setup.imu
    rate = opts.sample_rate_hz

    fsw = initial_state(p)
    sensor = imu_initial_state()
    state = setup.initial
    fill = 0.0
    ci = 0
    n_events = 0
    k = 0
    end_reason = END_TIME_LIMIT
    deploy_tick = -1
    deploy_v = deploy_h = deploy_mach = deploy_q = math.nan
    heat3 = heat35 = deploy_peak = math.nan
    true_peak = -math.inf
    true_peak_tick = 0
    while True:
        if not state_is_finite(state):
            end_reason = END_NUMERICAL
            break
        aero = aero_conditions(state, plant, tables)
        sensed = sensed_conditions(state, plant, tables, aero, k, opts)
        sensor, acc, valid, sat = imu_sample(imu, imu_faults, sensor, k,
                                             sensed.drag_per_mass_mps2,
                                             sensed.lift_per_mass_mps2,
                                             sensed.dynamic_pressure_pa)
        if deploy_tick < 0 and aero.drag_per_mass_mps2 > true_peak:
            true_peak = aero.drag_per_mass_mps2
            true_peak_tick = k
        if not frame_dropped(k, opts):
            # a command takes effect before the next step the flight software runs (a
            # flight computer behind a link applies it with the next frame it receives)
            while ci < commands.shape[0] and commands[ci, 0] <= k:
                fsw, resp = handle_command(fsw, Command(k, commands[ci, 1]), p)
                if resp.events != 0:
                    n_events = _log_event(event_log, n_events, k, resp.events,
                                          telemetry(fsw, p))
                ci += 1
            fsw, out = step(fsw, Inputs(k, acc, valid, sat), p)
            if out.events != 0:
                n_events = _log_event(event_log, n_events, k, out.events, telemetry(fsw, p))
        if deploy_tick < 0 and fsw.mode == Mode.DEPLOY_COMMANDED:
            deploy_tick = fsw.deploy_tick
            cond = deploy_conditions(state, aero, opts)
            deploy_v = cond.velocity_mps
            deploy_h = cond.altitude_m
            deploy_mach = cond.mach
            deploy_q = cond.dynamic_pressure_pa
            heat3 = cond.heating_ratio_n3
            heat35 = cond.heating_ratio_n3_5
            deploy_peak = telemetry(fsw, p).peak_mps2
        if k < history.shape[0]:
            tel = telemetry(fsw, p)
            row = history[k]
            row[0] = k / rate
            row[1] = state.velocity_mps
            row[2] = state.altitude_m
            row[3] = aero.drag_per_mass_mps2
            row[4] = tel.raw_mps2
            row[5] = tel.filtered_mps2
            row[6] = tel.peak_mps2
            row[7] = tel.threshold_mps2
            row[8] = tel.mode
        stop = end_check(state, k, deploy_tick, opts)
        if stop >= 0:
            end_reason = stop
            break
        state, plant, fill = advance_tick(state, aero, body, plant, tables, fill, k,
                                          deploy_tick, opts)
        k += 1
    tel = telemetry(fsw, p)
    # `+ 0`: the IntEnum's value (int() of an IntEnum does not compile)
    return FlightOutcome(
        deploy_tick, deploy_v, deploy_h, deploy_mach, deploy_q, heat3, heat35,
        fsw.deploy_reason + 0, deploy_peak, true_peak, true_peak_tick, end_reason, k,
        fsw.mode + 0, fsw.faults, tel.invalid_samples, tel.saturated_samples,
        tel.spikes_rejected, tel.frames_rejected, n_events)


# the campaign kernel's prange body calls fly: inlined there, numba's parallel
# array analysis fails on its NamedTuple unpacking ("Dimension mismatch"), so
# fly stays its own compiled function whatever its bytecode size
fly.jit_inline = False  # type: ignore[attr-defined]

"""The closed loop of docs/architecture.md, written once: :func:`closed_loop`.

Per tick k (t = k / rate), whatever the plant and the flight computer::

    truth_k  = plant.state, plant.aero          finite, or the flight ends (NUMERICAL)
    sample_k = imu(plant.sensed(truth_k), k)    sim.sensors.imu.imu_sample
    true peak (before any deploy)
    computer.tick                               (clock, ground truth for a monitor)
    unless frame k is dropped:
        computer.frame(sample_k, commands due by k)   -> flightsw.handle_command, step
    deploy latch: the true conditions at the tick the command is issued
    history row k; end check
    canopy fill at k + 1 (inflation delay, then linear)
    plant.advance to t_{k+1}

The skeleton calls its plant and its flight computer through hook names
(``plant_state``, ``plant_aero``, ``plant_sensed``, ``plant_advance``; ``computer_tick``,
``computer_skip``, ``computer_frame``, ``computer_deployed``, ``computer_deploy_tick``,
``computer_peak``, ``computer_readout``, ``computer_summary``) that
:func:`specialise` binds to a :class:`Plant` and a :class:`Computer`. The source
is one; each specialisation is a function object of its own (so numba compiles
the 3-DOF one with its hooks inlined, ``sim.jit``). The specialisations:

- :func:`sim.closedloop.flight.fly`: the 3-DOF plant (:mod:`.threedof`) and the
  on-board trigger (:mod:`.onboard`), interpreted or compiled, single runs and the
  campaign kernel alike;
- :func:`sim.jsbsim.plant.fly_with_jsbsim`: JSBSim as the plant;
- :func:`hil.simulator.simulate`: the 3-DOF plant against a flight computer behind
  a MAVLink link.

What the compiled loop reads is flat: a :class:`FlightSetup` of scalar
NamedTuples and beside it three contiguous arrays (the plant's packed tables,
the IMU's fault rows, the ground commands), passed as arguments and never held
in a tuple, because a compiled RK4 step on a NamedTuple holding ten arrays cost
about ten times one on scalars (docs/campaigns.md). It returns a
:class:`FlightOutcome` of scalars and writes the caller's history and event-log
arrays (rows beyond their size are counted, not written, so a campaign passes
empty arrays).
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np

from flightsw.parameters import Params
from flightsw.trigger import Summary, Telemetry
from sim.closedloop.eventlog import write_event_row
from sim.jit import rebound
from sim.physics.dynamics import AeroConditions, DynamicsParams, TrajectoryState
from sim.physics.heating import HeatingReference, heating_ratio
from sim.rng import STREAM_TIMING, uniform
from sim.sensors.imu import ImuParams, imu_initial_state, imu_sample


class EndReason(IntEnum):
    """How a flight ended (values are part of the results' schema; append-only)."""

    TIME_LIMIT = 0
    GROUND = 1
    STOP_ALTITUDE = 2
    ABOVE_ATMOSPHERE = 3
    AFTER_DEPLOY = 4
    NUMERICAL = 5

    @property
    def label(self) -> str:
        """The name the results use (``numerical_failure`` for NUMERICAL)."""
        return "numerical_failure" if self is EndReason.NUMERICAL else self.name.lower()


#: The results' end-reason labels, indexed by :class:`EndReason` value.
END_REASONS = tuple(r.label for r in EndReason)

#: Columns of the history array.
HISTORY_COLUMNS = ("time_s", "velocity_mps", "altitude_m", "true_decel_mps2", "reading_mps2",
                   "filtered_mps2", "peak_mps2", "threshold_mps2", "mode",
                   "flight_path_angle_rad", "mach", "dynamic_pressure_pa", "downrange_m",
                   "latitude_deg", "longitude_deg", "heading_deg")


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
    """The scalars of one flight (built by :func:`sim.closedloop.flight.prepare`)."""

    plant: DynamicsParams
    initial: TrajectoryState
    imu: ImuParams
    fsw: Params
    options: FlightOptions


class PreparedFlight(NamedTuple):
    """A prepared flight: its scalars and the arrays the loop reads beside them.

    Attributes
    ----------
    setup : FlightSetup
        Scalars only.
    tables : numpy.ndarray
        The plant's flat float64 tables (:func:`sim.physics.dynamics.plant_tables`).
    imu_faults : numpy.ndarray
        Fault rows, shape (n, len(FAULT_COLUMNS)) (:func:`sim.sensors.imu.imu_faults`).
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


class ComputerSummary(NamedTuple):
    """The flight computer's part of a :class:`FlightOutcome` at the end of a flight: the
    trigger's :class:`flightsw.trigger.Summary` and the event rows the computer logged."""

    trigger: Summary
    events_logged: int


class Track(NamedTuple):
    """Where a vehicle is over its planet: planetocentric latitude, body-fixed longitude
    and the heading of its relative velocity (clockwise from north), rad; NaN for a plant
    that flies no position on a globe (the planar 3-DOF)."""

    latitude_rad: float
    longitude_rad: float
    heading_rad: float


class Plant(NamedTuple):
    """A plant's hooks (each a plain function; see :func:`closed_loop` for when each runs).

    Attributes
    ----------
    state : callable
        ``state(plant) -> TrajectoryState``: the truth at t_k.
    aero : callable
        ``aero(plant, state, tables) -> AeroConditions``: its aerodynamics at t_k
        (drag and lift over mass are what an accelerometer senses).
    sensed : callable
        ``sensed(plant, state, aero, tables, k, opts) -> AeroConditions``: the
        conditions the IMU samples at tick k (t_k plus any jitter).
    advance : callable
        ``advance(plant, state, aero, tables, canopy_changed, canopy_cda_over_mass_m2_kg,
        opts) -> plant``: the plant at t_{k+1}, the canopy's (C_D A)/m acting.
    track : callable
        ``track(plant) -> Track``: its position over the planet at t_k, for the history.
    """

    state: Callable[..., Any]
    aero: Callable[..., Any]
    sensed: Callable[..., Any]
    advance: Callable[..., Any]
    track: Callable[..., Any]


class Computer(NamedTuple):
    """A flight computer's hooks (see :func:`closed_loop`).

    Attributes
    ----------
    tick : callable
        ``tick(fc, k, state, aero, opts) -> fc``: every tick, before its frame.
    skip : callable
        ``skip(fc, k) -> fc``: tick k's frame is dropped.
    frame : callable
        ``frame(fc, k, acc, valid, sat, commands, ci, event_log, params) -> (fc, ci)``:
        apply the commands due by k (rows ci.. of ``commands``) and the sample.
    deployed : callable
        ``deployed(fc) -> bool``: the deploy command has been issued.
    deploy_tick : callable
        ``deploy_tick(fc, k) -> int``: the tick it was issued at.
    peak : callable
        ``peak(fc, params) -> float``: the peak it held then, m/s^2.
    readout : callable
        ``readout(fc, params) -> Readout``.
    summary : callable
        ``summary(fc, params) -> ComputerSummary``.
    """

    tick: Callable[..., Any]
    skip: Callable[..., Any]
    frame: Callable[..., Any]
    deployed: Callable[..., Any]
    deploy_tick: Callable[..., Any]
    peak: Callable[..., Any]
    readout: Callable[..., Any]
    summary: Callable[..., Any]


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


def log_event(log: np.ndarray, n: int, tick: int, mask: int, tel: Telemetry) -> int:
    """Write event row ``n`` (if the log has room) and return the new count.

    The row is :data:`sim.closedloop.eventlog.EVENT_COLUMNS`
    (:func:`sim.closedloop.eventlog.write_event_row`).
    """
    if n < log.shape[0]:
        write_event_row(log[n], tick, mask, tel)
    return n + 1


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
    """The :class:`EndReason` value the flight stops at after tick ``k``, or -1 to go on."""
    stop_alt = max(opts.floor_altitude_m, opts.stop_altitude_m)
    if state.altitude_m <= stop_alt:
        if stop_alt == opts.floor_altitude_m:
            return EndReason.GROUND.value
        return EndReason.STOP_ALTITUDE.value
    if state.altitude_m > opts.ceiling_altitude_m:
        return EndReason.ABOVE_ATMOSPHERE.value
    if k >= opts.max_ticks:
        return EndReason.TIME_LIMIT.value
    if deploy_tick >= 0 and (k - deploy_tick) / opts.sample_rate_hz >= opts.stop_after_deploy_s:
        return EndReason.AFTER_DEPLOY.value
    return -1


def state_is_finite(state: TrajectoryState) -> bool:
    """Speed positive and every state component finite (else ``EndReason.NUMERICAL``)."""
    return (state.velocity_mps > 0.0 and math.isfinite(state.velocity_mps)
            and math.isfinite(state.altitude_m) and math.isfinite(state.flight_path_angle_rad))




#: degrees per radian (the history's angles are in degrees)
_DEG = 180.0 / math.pi


def closed_loop(plant: Any, computer: Any, setup: FlightSetup, tables: np.ndarray,
                imu_faults: np.ndarray, commands: np.ndarray, history: np.ndarray,
                event_log: np.ndarray) -> FlightOutcome:
    """Fly one closed-loop run to its stop condition (the skeleton; call a specialisation).

    Parameters
    ----------
    plant, computer
        The initial plant and flight-computer states of the :class:`Plant` and
        :class:`Computer` this skeleton was specialised with (:func:`specialise`).
    setup : FlightSetup
        Plant parameters, entry state, IMU, flight-software parameters, options.
    tables, imu_faults, commands : numpy.ndarray
        The arrays of the :class:`PreparedFlight` (see there).
    history : numpy.ndarray, shape (rows, len(HISTORY_COLUMNS))
        Per-tick record, written for ticks < rows (pass shape (0, len(HISTORY_COLUMNS)) for none).
    event_log : numpy.ndarray, shape (rows, len(EVENT_COLUMNS))
        One row per nonzero event mask, written while rows last (the on-board
        computer counts them all in ``events_logged``).

    Returns
    -------
    FlightOutcome
        Deploy conditions are the true state at the tick the command is issued;
        a non-finite or non-positive speed ends the flight as ``EndReason.NUMERICAL``.
    """
    opts = setup.options
    p = setup.fsw
    imu = setup.imu
    rate = opts.sample_rate_hz
    sensor = imu_initial_state()
    fill = 0.0
    ci = 0
    k = 0
    end_reason = EndReason.TIME_LIMIT.value
    deploy_tick = -1
    deploy_v = deploy_h = deploy_mach = deploy_q = math.nan
    heat3 = heat35 = deploy_peak = math.nan
    true_peak = -math.inf
    true_peak_tick = 0
    while True:
        state = plant_state(plant)
        if not state_is_finite(state):
            end_reason = EndReason.NUMERICAL.value
            break
        aero = plant_aero(plant, state, tables)
        sensed = plant_sensed(plant, state, aero, tables, k, opts)
        sensor, acc, valid, sat = imu_sample(imu, imu_faults, sensor, k,
                                             sensed.drag_per_mass_mps2,
                                             sensed.lift_per_mass_mps2,
                                             sensed.dynamic_pressure_pa)
        if deploy_tick < 0 and aero.drag_per_mass_mps2 > true_peak:
            true_peak = aero.drag_per_mass_mps2
            true_peak_tick = k
        computer = computer_tick(computer, k, state, aero, opts)
        if frame_dropped(k, opts):
            computer = computer_skip(computer, k)
        else:
            computer, ci = computer_frame(computer, k, acc, valid, sat, commands, ci,
                                          event_log, p)
        if deploy_tick < 0 and computer_deployed(computer):
            deploy_tick = computer_deploy_tick(computer, k)
            cond = deploy_conditions(state, aero, opts)
            deploy_v = cond.velocity_mps
            deploy_h = cond.altitude_m
            deploy_mach = cond.mach
            deploy_q = cond.dynamic_pressure_pa
            heat3 = cond.heating_ratio_n3
            heat35 = cond.heating_ratio_n3_5
            deploy_peak = computer_peak(computer, p)
        if k < history.shape[0]:
            shown = computer_readout(computer, p)
            row = history[k]
            row[0] = k / rate
            row[1] = state.velocity_mps
            row[2] = state.altitude_m
            row[3] = aero.drag_per_mass_mps2
            row[4] = shown.reading_mps2
            row[5] = shown.filtered_mps2
            row[6] = shown.peak_mps2
            row[7] = shown.threshold_mps2
            row[8] = shown.mode
            row[9] = state.flight_path_angle_rad
            row[10] = aero.mach
            row[11] = aero.dynamic_pressure_pa
            row[12] = state.downrange_m
            where = plant_track(plant)
            row[13] = where.latitude_rad * _DEG
            row[14] = where.longitude_rad * _DEG
            row[15] = where.heading_rad * _DEG
        stop = end_check(state, k, deploy_tick, opts)
        if stop >= 0:
            end_reason = stop
            break
        changed = False
        if deploy_tick >= 0:
            new_fill = canopy_open_fraction((k + 1 - deploy_tick) / rate, opts.inflation_delay_s,
                                            opts.inflation_time_s)
            if new_fill != fill:
                fill = new_fill
                changed = True
        plant = plant_advance(plant, state, aero, tables, changed,
                              fill * opts.canopy_cda_over_mass_m2_kg, opts)
        k += 1
    done = computer_summary(computer, p)
    fc = done.trigger
    return FlightOutcome(
        deploy_tick=deploy_tick, deploy_velocity_mps=deploy_v, deploy_altitude_m=deploy_h,
        deploy_mach=deploy_mach, deploy_dynamic_pressure_pa=deploy_q,
        deploy_heating_ratio_n3=heat3, deploy_heating_ratio_n3_5=heat35,
        deploy_reason=fc.deploy_reason, deploy_peak_mps2=deploy_peak,
        true_peak_decel_mps2=true_peak, true_peak_tick=true_peak_tick, end_reason=end_reason,
        last_tick=k, final_mode=fc.final_mode, faults=fc.faults,
        invalid_samples=fc.invalid_samples, saturated_samples=fc.saturated_samples,
        spikes_rejected=fc.spikes_rejected, frames_rejected=fc.frames_rejected,
        events_logged=done.events_logged)


#: The hook names :func:`closed_loop` calls, by the :class:`Plant` / :class:`Computer`
#: field that supplies each.
HOOKS = {**{f"plant_{f}": ("plant", f) for f in Plant._fields},
         **{f"computer_{f}": ("computer", f) for f in Computer._fields}}


def specialise(name: str, plant: Plant, computer: Computer) -> types.FunctionType:
    """:func:`closed_loop` with its hooks bound to ``plant`` and ``computer``.

    Returns a new function object named ``name`` that shares the skeleton's code
    (nothing is copied: an edit to :func:`closed_loop` reaches every
    specialisation) and differs only in what its hook names resolve to.
    """
    parts = {"plant": plant, "computer": computer}
    return rebound(closed_loop, name, {hook: getattr(parts[owner], field)
                                       for hook, (owner, field) in HOOKS.items()})


def unbound_hook(*args: Any) -> Any:
    """What the bare skeleton's hooks are: :func:`closed_loop` runs only specialised."""
    raise TypeError("closed_loop is the skeleton; fly a specialisation (sim.closedloop.loop."
                    "specialise), e.g. sim.closedloop.flight.fly")


plant_state = plant_aero = plant_sensed = plant_advance = plant_track = unbound_hook
computer_tick = computer_skip = computer_frame = computer_deployed = unbound_hook
computer_deploy_tick = computer_peak = computer_readout = computer_summary = unbound_hook

"""The closed loop of docs/architecture.md: plant, IMU and flight software, tick by tick.

    for tick k (t = k / rate):
        sample_k = imu(truth_k, k)                          sim.sensors.imu
        unless frame k is dropped:
            commands due by k -> flightsw.handle_command
            state, out_k = flightsw.step(state, sample_k, params)
        truth_{k+1} = rk4(truth_k, dt), dt = 1 / (rate * substeps), with the canopy
                      drag the deploy command has produced by then (inflation delay,
                      then a linear fill), so the chute acts from tick k+1

The loop is :func:`sim.closedloop.loop.closed_loop`; :func:`fly` here is it with the
3-DOF plant and the on-board trigger (one source for single runs and the campaign
kernel). This module prepares its inputs from a scenario and turns
its outcome into a :class:`RunResult`. The deploy conditions are the true
state at the tick the command is issued.
A run continues after the deploy to a stop condition (``stop_after_deploy_s``,
the ground or ``stop_altitude_m``, ``max_time_s``), so the canopy's effect is
in the history.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from flightsw.trigger import (
    EVENTS,
    DeployReason,
    Telemetry,
    event_ids,
    fault_names,
    format_event,
)
from sim.closedloop.eventlog import EVENT_COLUMNS
from sim.closedloop.globe import (
    GLOBE,
    GlobeSetup,
    GlobeState,
    PlanetMotion,
    globe_initial,
    globe_plant,
)
from sim.closedloop.globe import planet_motion as motion_of
from sim.closedloop.loop import (
    END_REASONS,
    HISTORY_COLUMNS,
    FlightOptions,
    FlightOutcome,
    FlightSetup,
    PreparedFlight,
    specialise,
)
from sim.closedloop.onboard import ONBOARD, onboard_computer
from sim.closedloop.scenario import QUALIFICATION_TABLE, Scenario, relative_entry
from sim.closedloop.threedof import THREE_DOF, three_dof_plant
from sim.jit import borrowed, compile_function
from sim.physics.dynamics import DynamicsParams
from sim.physics.frames import entry_state_record as state_record
from sim.physics.frames import relative_to_inertial
from sim.physics.heating import HeatingReference, hyperflo_reference
from sim.physics.trajectory import integrate_fixed
from sim.rows import row_reader
from sim.sensors.imu import FaultInjection, ImuModel, imu_faults, imu_params


@dataclass(frozen=True)
class ReferencePeak:
    """The fault-free, noise-free truth peak of a scenario's case, on the sample grid."""

    tick: int
    time_s: float
    decel_mps2: float
    #: altitude and speed at the peak, m and m/s
    altitude_m: float = math.nan
    velocity_mps: float = math.nan


def reference_peak(scenario: Scenario) -> ReferencePeak:
    """T_pk and the true peak D/m of the scenario's entry (no faults, no chute).

    Integrated with the run's own RK4 step and sampled at the FSW's ticks, so a
    fault timed "at T_pk" lands on the tick the closed loop will see as the peak.
    The loop runs compiled (bit-identical; ~1 ms where interpreted took ~0.1 s,
    which a campaign with peak-timed faults paid per run).
    """
    rate = scenario.fsw.sample_rate_hz
    n = scenario.rk4_substeps
    params, tables = scenario_plant(scenario)
    traj = integrate_fixed(params, tables, scenario.case.initial_state(),
                           1.0 / (rate * n), scenario.max_time_s,
                           stop_altitude_m=scenario.case.floor_altitude_m, stop_after_ratio=0.05,
                           ceiling_altitude_m=scenario.case.atmosphere.max_altitude_m,
                           compiled=True)
    decel = traj.sensed_decel_mps2[::n]
    k = int(np.argmax(decel))
    return ReferencePeak(k, k / rate, float(decel[k]), float(traj.altitude_m[::n][k]),
                         float(traj.velocity_mps[::n][k]))


def scenario_plant(scenario: Scenario) -> tuple[DynamicsParams, np.ndarray]:
    """The plant's parameters and flat tables for a scenario's run.

    The case's tables, then (with a density perturbation) run (seed, run)'s
    delta(h) profile on its grid (:mod:`sim.physics.perturbation`).

    Raises
    ------
    sim.physics.perturbation.PerturbationError
        If the drawn profile makes the density non-positive somewhere.
    """
    params = scenario.case.params()._replace(density_scale=scenario.density_scale)
    tables = scenario.case.tables()
    model = scenario.density_perturbation
    if model is None:
        return params, tables
    base, step, n = model.grid()
    delta = model.profile(scenario.seed, scenario.run)
    params = params._replace(perturbation_offset=int(tables.size), perturbation_rows=int(n),
                             perturbation_base_m=float(base), perturbation_step_m=float(step))
    return params, np.ascontiguousarray(np.concatenate([tables, delta]))


def build_imu(scenario: Scenario, ref: ReferencePeak | None) -> ImuModel:
    """The scenario's IMU with fault windows and levels resolved against the true peak."""
    rate = scenario.fsw.sample_rate_hz
    channels = list(scenario.imu_channels)
    for c, frac in enumerate(scenario.noise_peak_fraction):
        if frac is not None:
            if ref is None:
                raise ValueError("noise_peak_fraction needs the reference peak")
            # sigma per sample = density sqrt(rate)
            density = frac * ref.decel_mps2 / math.sqrt(rate)
            channels[c] = replace(channels[c], noise_density_mps2_rthz=density)
    faults = []
    for f in scenario.faults:
        offset = 0.0
        if f.time_reference == "peak":
            if ref is None:
                raise ValueError("a fault timed from the peak needs the reference peak")
            offset = ref.time_s
        value = f.value_mps2
        if f.value_peak_fraction is not None:
            if ref is None:
                raise ValueError("value_peak_fraction needs the reference peak")
            value = f.value_peak_fraction * ref.decel_mps2
        start = round((offset + f.start_s) * rate)
        end = round((offset + f.start_s + f.duration_s) * rate) if f.duration_s < 1e5 else 2**62
        faults.append(FaultInjection(f.kind, f.channels, start, end,
                                     0.0 if value is None else value))
    return ImuModel(tuple(channels), rate, scenario.aoa, tuple(faults))


def needs_reference(scenario: Scenario) -> bool:
    """True if the scenario times or scales something by the true peak."""
    return any(f.time_reference == "peak" or f.value_peak_fraction is not None
               for f in scenario.faults) or any(
        x is not None for x in scenario.noise_peak_fraction)


@dataclass
class RunResult:
    """Outcome of one closed-loop run (SI; keys of :meth:`as_dict` carry units)."""

    scenario: str
    fsw: str
    seed: int
    run: int
    deployed: bool
    deploy_tick: int | None
    deploy_time_s: float | None
    deploy_velocity_mps: float | None
    deploy_altitude_m: float | None
    deploy_mach: float | None
    deploy_dynamic_pressure_pa: float | None
    deploy_heating_ratio: dict[str, float] | None
    deploy_reason: str
    peak_decel_mps2: float | None
    true_peak_decel_mps2: float
    true_peak_time_s: float
    true_peak_tick: int
    events: list[dict[str, Any]]
    verdicts: list[dict[str, Any]]
    faults: list[str]
    counters: dict[str, int]
    end_reason: str
    end_time_s: float
    history: dict[str, np.ndarray] | None = field(default=None, repr=False)
    #: the settings laid over the scenario file (``--set``, ``--vehicle``, ...), as given
    overrides: tuple[str, ...] = ()
    #: the vehicle, atmosphere and entry state flown, for titles and records
    vehicle: str = ""
    atmosphere: str = ""
    entry_velocity_mps: float = math.nan
    entry_flight_path_angle_deg: float = math.nan
    entry_altitude_m: float = math.nan
    #: the entry state in both frames (:func:`entry_state_record`)
    entry_state: dict[str, Any] = field(default_factory=dict)
    #: what the trigger read: the IMU model, or a measured record
    #: (:func:`sim.closedloop.recorded.run_recorded`)
    sensor_source: dict[str, Any] = field(default_factory=lambda: {"kind": "imu"})
    #: the equations flown (``[entry] model``)
    model: str = "planar"
    #: where the deploy was commanded: ``downrange_m`` (ground distance from the entry
    #: state), ``latitude_deg``, ``longitude_deg``, ``heading_deg`` (None where the model
    #: flies no position on a globe); None without a deploy or a history to read it from
    deploy_position: dict[str, float | None] | None = None
    #: the ground at the site above the datum, m (``[site] elevation``); every
    #: ``*_altitude_m`` is above the datum
    site_elevation_m: float = 0.0
    #: the deploy altitude above the ground at the site, m (None without a deploy)
    deploy_altitude_above_ground_m: float | None = None
    #: the trigger's code that flew: ``"python"`` (flightsw.trigger) or ``"c"`` (flightsw/c)
    fsw_core: str = "python"
    #: the flight's outcome every field above was built from (:func:`result_from_outcome`);
    #: a campaign's row of the run is built from it too (``sim.campaign.runner.result_row``)
    outcome: FlightOutcome | None = field(default=None, repr=False, compare=False)

    @property
    def passed(self) -> bool:
        """All qualification verdicts pass."""
        return all(v["passed"] for v in self.verdicts)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields (``--json``); the history is left out."""
        d = {k: v for k, v in self.__dict__.items() if k not in ("history", "outcome")}
        d["passed"] = self.passed
        return d


def prepare(scenario: Scenario, ref: ReferencePeak | None = None) -> PreparedFlight:
    """Everything :func:`fly` needs for a scenario (the reference peak is
    computed here if the scenario needs it and none is given)."""
    if ref is None and needs_reference(scenario):
        ref = reference_peak(scenario)
    p = scenario.fsw
    rate = p.sample_rate_hz
    case = scenario.case
    heat_ref = _heating_reference()
    chute = scenario.parachute
    options = FlightOptions(
        sample_rate_hz=rate, rk4_substeps=scenario.rk4_substeps,
        max_ticks=math.ceil(scenario.max_time_s * rate),
        floor_altitude_m=case.floor_altitude_m, stop_altitude_m=scenario.stop_altitude_m,
        ceiling_altitude_m=case.atmosphere.max_altitude_m,
        stop_after_deploy_s=scenario.stop_after_deploy_s,
        frame_drop_every=scenario.frame_drop_every,
        sample_jitter_fraction=scenario.sample_jitter_fraction,
        seed=scenario.seed, run=scenario.run,
        canopy_cda_over_mass_m2_kg=chute.canopy_cd_area_m2 / chute.mass_kg,
        inflation_delay_s=chute.inflation_delay_s, inflation_time_s=chute.inflation_time_s,
        heating_reference_density_kg_m3=heat_ref.density_kg_m3,
        heating_reference_velocity_mps=heat_ref.velocity_mps)
    commands = sorted(((round(t * rate), int(c)) for t, c in scenario.commands),
                      key=lambda x: x[0])
    imu = build_imu(scenario, ref)
    plant_params, tables = scenario_plant(scenario)
    setup = FlightSetup(plant=plant_params, initial=case.initial_state(),
                        imu=imu_params(imu, scenario.seed, scenario.run), fsw=p, options=options)
    return PreparedFlight(setup, tables, imu_faults(imu),
                  np.array(commands, dtype=np.int64).reshape(len(commands), 2))


#: The closed loop with the 3-DOF plant and the on-board trigger.
fly_three_dof = specialise("fly_three_dof", THREE_DOF, ONBOARD)


def fly(setup: FlightSetup, tables: np.ndarray, imu_faults: np.ndarray, commands: np.ndarray,
        history: np.ndarray, event_log: np.ndarray) -> FlightOutcome:
    """Fly a prepared flight on the 3-DOF plant with the on-board trigger.

    ``fly(*prepare(scenario), history, event_log)``; see
    :func:`sim.closedloop.loop.closed_loop` for the arguments and the loop. One
    source for single runs (interpreted or :func:`compiled_fly`) and the
    campaign kernel.
    """
    # the loop reads the arrays its caller holds through views without a reference
    # count (sim.jit.borrowed): the tick's inlined stages bind them dozens of times
    return fly_three_dof(three_dof_plant(setup.plant, setup.initial), onboard_computer(setup.fsw),
                         setup, borrowed(tables), borrowed(imu_faults), borrowed(commands),
                         borrowed(history), borrowed(event_log))


_HEAT_REF: list[HeatingReference] = []


def _heating_reference() -> HeatingReference:
    if not _HEAT_REF:
        _HEAT_REF.append(hyperflo_reference())
    return _HEAT_REF[0]


#: The closed loop with the rotating-planet plant and the on-board trigger.
fly_globe_loop = specialise("fly_globe", GLOBE, ONBOARD)


def fly_rotating(setup: FlightSetup, initial: GlobeState, motion: PlanetMotion,
                 tables: np.ndarray, imu_faults: np.ndarray, commands: np.ndarray,
                 history: np.ndarray, event_log: np.ndarray) -> FlightOutcome:
    """:func:`fly` over the rotating planet (``[entry] model = "rotating"``): the same loop
    and trigger, the plant of :mod:`sim.closedloop.globe` from ``initial``."""
    # borrowed views, as in fly: the inlined stages bind the arrays dozens of times a tick
    return fly_globe_loop(globe_plant(setup.plant, initial, motion), onboard_computer(setup.fsw),
                          setup, borrowed(tables), borrowed(imu_faults), borrowed(commands),
                          borrowed(history), borrowed(event_log))


def fly_globe(setup: GlobeSetup, tables: np.ndarray, imu_faults: np.ndarray,
              commands: np.ndarray, history: np.ndarray, event_log: np.ndarray) -> FlightOutcome:
    """:func:`fly_rotating` with :func:`fly`'s arguments (``fly_globe(*prepare_flight(s),
    history, event_log)`` for a rotating scenario): the campaign kernel's flight over the
    rotating planet, one source with ``chute run``'s."""
    return fly_rotating(setup.flight, setup.initial, setup.motion, tables, imu_faults, commands,
                        history, event_log)


def prepare_flight(scenario: Scenario, ref: ReferencePeak | None = None) -> PreparedFlight:
    """:func:`prepare` for the scenario's model: planar, or (``[entry] model = "rotating"``)
    with a :class:`sim.closedloop.globe.GlobeSetup` and the wind profile's rows after the
    plant's own tables (whose offsets stay), for :func:`fly_globe`."""
    flight = prepare(scenario, ref)
    if scenario.entry.model != "rotating":
        return flight
    planet = scenario.case.atmosphere.planet
    start = relative_entry(scenario.entry, planet, scenario.case.entry_altitude_m)
    tables = np.ascontiguousarray(np.concatenate([flight.tables,
                                                  np.asarray(scenario.wind, float).ravel()]))
    motion = motion_of(flight.setup.plant, planet.rotation_rate_rad_s, planet.j2,
                       wind_offset=flight.tables.size, wind_rows=len(scenario.wind))
    return flight._replace(setup=GlobeSetup(flight=flight.setup, initial=globe_initial(start),
                                            motion=motion), tables=tables)


def flight_setup(setup: FlightSetup | GlobeSetup) -> FlightSetup:
    """The planar flight's scalars of a prepared setup (its options, IMU, trigger)."""
    return setup.flight if isinstance(setup, GlobeSetup) else setup


def deploy_position(history: np.ndarray, deploy_tick: int) -> dict[str, float | None] | None:
    """The history's ground distance and track at the deploy tick (None: no deploy, or a
    history that does not reach it)."""
    if deploy_tick < 0 or deploy_tick >= history.shape[0]:
        return None
    row = dict(zip(HISTORY_COLUMNS, history[deploy_tick].tolist(), strict=True))

    def value(name: str) -> float | None:
        return None if math.isnan(row[name]) else row[name]
    return {k: value(k) for k in ("downrange_m", "latitude_deg", "longitude_deg",
                                  "heading_deg")}


def compiled_fly() -> Callable[..., FlightOutcome]:
    """:func:`fly` compiled with numba (once per process)."""
    return compile_function(fly)


def compiled_fly_globe() -> Callable[..., FlightOutcome]:
    """:func:`fly_globe` compiled with numba (once per process)."""
    return compile_function(fly_globe)


def run(scenario: Scenario, history: bool = False, compiled: bool = False,
        fsw_core: str = "python") -> RunResult:
    """Fly one closed-loop run.

    Parameters
    ----------
    scenario : Scenario
        From :func:`sim.closedloop.scenario.load_scenario`.
    history : bool
        Keep per-tick arrays (time, truth, readings, filter, peak, threshold, mode).
    compiled : bool
        Fly the numba-compiled loop (the campaign kernel's) instead of the
        interpreted one; the results are identical.
    fsw_core : str
        ``"python"`` (the reference, :mod:`flightsw.trigger`) or ``"c"`` (``flightsw/c``
        through :mod:`sim.closedloop.flight_c`; always compiled). The results are
        identical (tests/differential).

    Returns
    -------
    RunResult
    """
    flight = prepare_flight(scenario)
    opts = flight_setup(flight.setup).options
    rotating = isinstance(flight.setup, GlobeSetup)
    # a rotating run keeps its history for the deploy's position on the planet
    rows = opts.max_ticks + 1 if history or rotating else 0
    hist = np.zeros((rows, len(HISTORY_COLUMNS)))
    # at most one event row per tick and per command
    log = np.zeros((opts.max_ticks + 2 + flight.commands.shape[0], len(EVENT_COLUMNS)))
    if fsw_core == "c":
        from sim.closedloop import flight_c  # the C library and numba only when asked for

        fly_fn = flight_c.compiled_fly_globe_c() if rotating else flight_c.compiled_fly_c()
    elif fsw_core != "python":
        raise ValueError(f"no trigger core {fsw_core!r}: 'python' or 'c'")
    elif rotating:
        fly_fn = compiled_fly_globe() if compiled else fly_globe
    else:
        fly_fn = compiled_fly() if compiled else fly
    out = fly_fn(*flight, hist, log)
    result = result_from_outcome(scenario, out, log, hist if history else None)
    return replace(result, model=scenario.entry.model, fsw_core=fsw_core,
                   deploy_position=deploy_position(hist, out.deploy_tick))


def events_from_log(log: np.ndarray, count: int, rate_hz: float) -> list[dict[str, Any]]:
    """The event dictionaries of a flight's event log (:data:`.loop.EVENT_COLUMNS`)."""
    events: list[dict[str, Any]] = []
    for row in log[:count]:
        frame = read_telemetry(row)
        tick = int(row[0])
        for e in event_ids(int(row[1])):
            events.append({"tick": tick, "time_s": tick / rate_hz, "id": int(e), "name": e.name,
                           "severity": EVENTS[e].severity.name,
                           "message": format_event(e, frame)})
    return events


#: An event-log row's telemetry frame (columns 2.. of :data:`.loop.EVENT_COLUMNS`).
read_telemetry = row_reader(Telemetry, offset=2)


#: The results' deploy-reason labels, indexed by :class:`flightsw.trigger.DeployReason` value.
DEPLOY_REASONS = tuple(r.name.lower() for r in sorted(DeployReason))


def heating_for_exponent(n3: Any, n3_5: Any, exponent: Any) -> Any:
    """The deploy heating ratio the box's heating exponent selects (n = 3 or 3.5; NaN for
    any other), for scalars or numpy arrays."""
    return np.where(exponent == 3.0, n3, np.where(exponent == 3.5, n3_5, np.nan))


def outcome_columns(outcomes: np.ndarray, rates_hz: np.ndarray, qualifications: list[Any],
                    ok: np.ndarray) -> dict[str, Any]:
    """What flights' outcomes report, column by column: the one path from a
    :class:`FlightOutcome` to a result (``chute run``'s :class:`RunResult` reads its one
    row, a campaign's results table every row).

    Parameters
    ----------
    outcomes : numpy.ndarray, shape (n, len(FlightOutcome._fields))
        The outcomes as float rows (rows where ``ok`` is False are ignored).
    rates_hz : numpy.ndarray
        Each flight's sample rate, Hz (ticks to seconds).
    qualifications : list
        Each flight's :class:`sim.closedloop.scenario.Qualification` (None where not ok).
    ok : numpy.ndarray of bool
        The flights that flew (a campaign's run whose inputs were refused did not).

    Returns
    -------
    dict
        The results' outcome columns in the schema's order (``deployed`` ...
        ``end_time_s``, one ``verdict_*`` per limit of
        :data:`sim.closedloop.scenario.QUALIFICATION_TABLE`), then ``passed`` (every
        verdict), ``heating_exponent``, ``limits`` (field -> array) and ``values``
        (the limits' deploy quantity -> array): numpy arrays, or lists of text.
    """
    n = outcomes.shape[0]
    col = {name: outcomes[:, j] for j, name in enumerate(FlightOutcome._fields)}
    tick = col["deploy_tick"]
    deployed = ok & (tick >= 0)
    nan = np.full(n, np.nan)

    def when(x: np.ndarray) -> np.ndarray:
        return np.where(deployed, x, np.nan)

    heat3, heat35 = col["deploy_heating_ratio_n3"], col["deploy_heating_ratio_n3_5"]
    limits = {lim.field: np.array([getattr(q, lim.field) if q else np.nan
                                   for q in qualifications]) for lim in QUALIFICATION_TABLE}
    n_exp = np.array([q.heating_exponent if q else np.nan for q in qualifications])
    heat = heating_for_exponent(heat3, heat35, n_exp)
    values = {"dynamic_pressure_pa": col["deploy_dynamic_pressure_pa"], "mach": col["deploy_mach"],
              "heating_ratio": heat, "altitude_m": col["deploy_altitude_m"]}
    verdicts = qualification_verdicts(deployed, values, limits)
    verdict = dict(verdicts)
    end_idx = np.where(ok, col["end_reason"], 0).astype(np.int64)
    end_names = np.array(END_REASONS, dtype=object)[end_idx]
    reason_names = np.array(DEPLOY_REASONS, dtype=object)
    reason = np.where(deployed, reason_names[np.where(deployed, col["deploy_reason"], 0)
                                             .astype(np.int64)], "none")
    masks = np.where(ok, col["faults"], 0).astype(np.int64)
    names = {int(m): ",".join(fault_names(int(m))) for m in np.unique(masks)}
    counters = {c: np.where(ok, col[c], -1).astype(np.int64)
                for c in ("invalid_samples", "saturated_samples", "spikes_rejected")}
    return {
        "deployed": deployed,
        "deploy_reason": reason.astype(str).tolist(),
        "deploy_tick": np.where(deployed, tick, -1).astype(np.int64),
        "deploy_time_s": when(tick / rates_hz),
        "deploy_velocity_mps": when(col["deploy_velocity_mps"]),
        "deploy_altitude_m": when(col["deploy_altitude_m"]),
        "deploy_mach": when(col["deploy_mach"]),
        "deploy_dynamic_pressure_pa": when(col["deploy_dynamic_pressure_pa"]),
        "deploy_heating_ratio": when(heat),
        "deploy_heating_ratio_n3": np.where(deployed, heat3, nan),
        "deploy_heating_ratio_n3_5": np.where(deployed, heat35, nan),
        "peak_decel_mps2": when(col["deploy_peak_mps2"]),
        "true_peak_decel_mps2": np.where(ok, col["true_peak_decel_mps2"], nan),
        "true_peak_time_s": np.where(ok, col["true_peak_tick"] / rates_hz, nan),
        "fault_flags": [names[int(m)] if o else "" for m, o in zip(masks, ok, strict=True)],
        **counters,
        "end_reason": end_names.astype(str).tolist(),
        "end_time_s": np.where(ok, col["last_tick"] / rates_hz, nan),
        **{lim.verdict_column: verdict[lim.name] for lim in QUALIFICATION_TABLE},
        "passed": np.logical_and.reduce([v for _, v in verdicts]),
        "heating_exponent": n_exp, "limits": limits, "values": values,
    }


#: :func:`outcome_columns`' entries that are not results columns.
OUTCOME_EXTRAS = ("passed", "heating_exponent", "limits", "values")


def result_from_outcome(scenario: Scenario, out: FlightOutcome, log: np.ndarray | None = None,
                        hist: np.ndarray | None = None) -> RunResult:
    """A :class:`RunResult` from a flight's outcome (and its event log and history):
    row 0 of :func:`outcome_columns`, the campaign's own columns."""
    rate = scenario.fsw.sample_rate_hz
    events: list[dict[str, Any]] = []
    if log is not None:
        if out.events_logged > log.shape[0]:
            raise RuntimeError(f"event log overflow: {out.events_logged} rows, "
                               f"{log.shape[0]} allocated")
        events = events_from_log(log, out.events_logged, rate)
    q = scenario.qualification
    cols = outcome_columns(np.array([out], dtype=float), np.array([rate]), [q],
                           np.array([True]))
    row = {k: v[0].item() if isinstance(v, np.ndarray) else v[0] for k, v in cols.items()
           if k not in OUTCOME_EXTRAS}
    deployed = bool(row["deployed"])
    verdicts = [{"name": "deployed", "limit": True, "value": deployed, "passed": deployed}]
    if deployed:
        for lim in q.limits:
            verdicts.append({"name": lim.verdict_name(q.heating_exponent),
                             "limit": q.limit_value(lim), "op": lim.op,
                             "value": float(cols["values"][lim.quantity][0]),
                             "passed": bool(row[lim.verdict_column])})

    def when(name: str) -> float | None:
        return float(row[name]) if deployed else None

    history = None
    if hist is not None:
        n = out.last_tick + 1
        history = {name: hist[:n, j].copy() for j, name in enumerate(HISTORY_COLUMNS)}
    return RunResult(
        scenario=scenario.name, fsw=scenario.fsw_name, seed=scenario.seed, run=scenario.run,
        deployed=deployed, deploy_tick=int(row["deploy_tick"]) if deployed else None,
        deploy_time_s=when("deploy_time_s"), deploy_velocity_mps=when("deploy_velocity_mps"),
        deploy_altitude_m=when("deploy_altitude_m"), deploy_mach=when("deploy_mach"),
        deploy_dynamic_pressure_pa=when("deploy_dynamic_pressure_pa"),
        deploy_heating_ratio=({"n3": row["deploy_heating_ratio_n3"],
                               "n3.5": row["deploy_heating_ratio_n3_5"]} if deployed else None),
        deploy_reason=row["deploy_reason"], peak_decel_mps2=when("peak_decel_mps2"),
        true_peak_decel_mps2=row["true_peak_decel_mps2"],
        true_peak_time_s=row["true_peak_time_s"], true_peak_tick=int(out.true_peak_tick),
        events=events, verdicts=verdicts,
        faults=row["fault_flags"].split(",") if row["fault_flags"] else [],
        counters={"invalid_samples": row["invalid_samples"],
                  "saturated_samples": row["saturated_samples"],
                  "spikes_rejected": row["spikes_rejected"],
                  "frames_rejected": int(out.frames_rejected),
                  "ticks": int(out.last_tick) + 1},
        end_reason=row["end_reason"], end_time_s=row["end_time_s"],
        history=history, overrides=tuple(scenario.overrides), vehicle=scenario.case.vehicle.name,
        atmosphere=scenario.case.atmosphere.name,
        entry_velocity_mps=scenario.case.entry_velocity_mps,
        entry_flight_path_angle_deg=math.degrees(scenario.case.entry_flight_path_angle_rad),
        entry_altitude_m=scenario.case.entry_altitude_m,
        entry_state=entry_state_record(scenario),
        site_elevation_m=scenario.case.ground_altitude_m,
        deploy_altitude_above_ground_m=(
            float(row["deploy_altitude_m"]) - scenario.case.ground_altitude_m
            if deployed else None),
        outcome=out,
    )


def entry_state_record(scenario: Scenario) -> dict[str, Any]:
    """The entry state in both frames, as ``chute run --json`` reports it (``entry_state``).

    Keys: ``frame`` (the one the scenario gives), ``relative_velocity_mps``,
    ``relative_flight_path_angle_deg`` and ``relative_heading_deg`` (what the 3-DOF
    flies), ``inertial_velocity_mps``, ``latitude_deg``, ``longitude_deg`` and
    ``radius_m`` (from the planet's centre). A value that needs a latitude or a heading
    the scenario does not give is None; over a planet that does not rotate the two
    frames' speeds are the same.
    """
    given, case = scenario.entry, scenario.case
    planet = case.atmosphere.planet
    flown = relative_entry(given, planet, case.entry_altitude_m)
    if given.frame == "inertial":
        inertial: float | None = given.velocity_mps
    elif planet.rotation_rate_rad_s == 0.0:
        inertial = case.entry_velocity_mps
    elif given.latitude_rad is not None and given.heading_rad is not None:
        inertial = relative_to_inertial(flown, planet.rotation_rate_rad_s).speed_mps
    else:
        inertial = None
    # the 3-DOF flies the case's speed and angle (bit for bit what it flew before frames)
    flown = flown._replace(speed_mps=case.entry_velocity_mps,
                           flight_path_angle_rad=case.entry_flight_path_angle_rad)
    return state_record(given.frame, flown, inertial, given.latitude_rad,
                        given.longitude_rad, given.heading_rad is not None)


def qualification_verdicts(deployed: Any, values: dict[str, Any],
                           limits: dict[str, Any]) -> list[tuple[str, Any]]:
    """The verdicts of deploys, scalars or arrays: ("deployed", passed), then one
    (name, passed) per :data:`sim.closedloop.scenario.QUALIFICATION_TABLE` limit, each
    False where nothing deployed. ``values`` maps the limits' deploy quantities
    (``dynamic_pressure_pa``, ``mach``, ``heating_ratio``, ``altitude_m``) and
    ``limits`` their Qualification fields."""
    out = [("deployed", deployed)]
    for lim in QUALIFICATION_TABLE:
        out.append((lim.name, deployed & lim.passes(values[lim.quantity], limits[lim.field])))
    return out

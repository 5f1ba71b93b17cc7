"""Design the trigger's mission-dependent parameters from a corridor, and qualify them.

``chute fsw design --mission CAMPAIGN``: the campaign file is the mission: its
baseline scenario (vehicle, atmosphere, IMU, the canopy's [qualification]
box) and its dispersions (the corridor). Every mission-dependent parameter is
derived from the corridor by simulation, each by a stated rule:

1. **Truth corridor.** Each run's dispersed entry is flown without the
   parachute by the compiled fixed-step RK4 (the closed loop's own plant,
   density perturbation included) to the box's floor; each run's sensing is
   its IMU model (noise, bias, angle-of-attack oscillation and law).
2. **expected_entry_velocity_mps**: the corridor's median entry speed.
3. **onset_threshold_mps2**: 10% of the corridor's lowest peak, so entry is
   detected inside the pulse, where the runs' timing spread (which the
   backup timer must span) is smallest; it must be at least twice the
   worst noise floor (|bias| + 5 sigma per sample over runs and channels).
4. **min_peak_mps2**: half the corridor's lowest true peak.
5. **aoa_bias**: from the vehicle's reading law and the oscillation
   envelope: the trigger compares the reading against r (1 - b) times the
   held (read) peak, so the true deploy ratio is r (1 - b) F_pk / F_dep with
   F the cycle-mean reading factor (:meth:`sim.sensors.imu.AoaModel.cycle_mean_reading`)
   at the peak's and the deploy's dynamic pressure. b = 1 - F_dep / F_pk
   makes it r; the design takes the corridor's median b.
6. **deploy_ratio**: starts from Eq 7 (the post-peak root at the nominal
   run's speed where it first enters the box) and is corrected by simulation:
   over a grid of ratios, each run's true deploy state is found on its
   truth trajectory, and the ratio chosen maximises the smallest normalised
   margin to the box at the corridor's 3-sigma tails (p99.865 of q, Mach and
   heating against their ceilings, p0.135 of altitude against its floor).
7. **backup_delay_s** (from entry detection) and **arm_timeout_s** (from
   arming): the backup must not pre-empt a healthy ratio deploy (later than
   the corridor's p99.865 deploy time) and must still fire before the box is
   lost (earlier than the p0.135 time of the fall through the altitude
   floor): the midpoint of that gap. A ratio whose deploys leave no gap is
   not admissible in rule 6. The arm timeout runs only until entry is
   detected, so it must come after the healthy detection and after the truth
   has entered the box's ceilings (p99.865), and before the floor.
8. **peak_window_min_s / max_s** (peak time after detection) and
   **peak_velocity_loss_min/max_fraction** (sensed velocity lost by the peak,
   over V_E): the corridor's extremes widened by 20% / 25%.

The designed set is then flown through the whole corridor by the campaign
kernel (the verification), as is the starting set. A design qualifies when
its deploy distribution at p0.135 / p99.865 sits inside every box limit
(every row of the qualification's table, the canopy's inflation floor
``min_dynamic_pressure_pa`` included), in the truth design and in the
verification, when the verification's P(success) is at least
:data:`MIN_SUCCESS_PROBABILITY` (0.9973, both 3-sigma tails), and when the
corridor holds at least :data:`MIN_QUALIFYING_RUNS` runs (741: fewer, and a
3-sigma tail is only the corridor's most extreme run; such a design is a
draft). Otherwise :class:`DesignInfeasibleError` names the binding limit and by
how much.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flightsw.design import deceleration_ratio, post_peak_velocity_ratio
from flightsw.parameters import PARAMETERS_BY_NAME, build_params
from flightsw.trigger import CommandId
from sim.campaign.results import INVALID_DRAW, PERCENTILES, invalid_draws, summarise
from sim.campaign.runner import compute_chunk
from sim.campaign.spec import CampaignSpec, run_scenario, support_values
from sim.closedloop.flight import scenario_plant
from sim.closedloop.scenario import (
    QUALIFICATION_TABLE,
    Qualification,
    Scenario,
    planar_only_problem,
)
from sim.config import ConfigError
from sim.jit import compile_function
from sim.physics.dynamics import TrajectoryState, aero_conditions
from sim.physics.heating import HeatingReference, heating_ratio, hyperflo_reference
from sim.physics.trajectory import integrate_fixed
from sim.sensors.imu import cycle_mean_factors

#: Tails the box is checked at: 3-sigma of a normal, one-sided.
LOW_TAIL, HIGH_TAIL = 0.135, 99.865
#: The onset threshold as a fraction of the corridor's lowest peak (rule 3).
ONSET_PEAK_FRACTION = 0.10
#: Midpoint-rule points of the cycle-mean reading factor (rule 5).
CYCLE_PHASES = 256
#: The deploy-ratio grid searched (log-spaced).
RATIO_GRID = tuple(float(x) for x in np.geomspace(0.005, 0.6, 120))
#: The parameters :func:`design` derives (the rest keep the starting set's values).
DESIGNED = ("expected_entry_velocity_mps", "onset_threshold_mps2", "min_peak_mps2", "aoa_bias",
            "deploy_ratio", "backup_kind", "backup_delay_s", "backup_after_peak_s",
            "backup_velocity_loss_fraction", "arm_timeout_s", "peak_window_min_s",
            "peak_window_max_s", "peak_velocity_loss_min_fraction",
            "peak_velocity_loss_max_fraction")
#: Box limits, from the qualification's own table (:data:`QUALIFICATION_TABLE`): the
#: limit's name, its column of a deploy-state table (:func:`crossing_state`), its column of
#: the results, its kind ("max" ceiling or "min" floor) and its Qualification field.
LIMITS = tuple((lim.name, lim.quantity, f"deploy_{lim.quantity}", lim.direction, lim.field)
               for lim in QUALIFICATION_TABLE)
#: The share of the corridor that must succeed in the verification for a set to qualify:
#: both 3-sigma tails of a normal (the same standard as the margins), 1 - 2 x 0.00135.
MIN_SUCCESS_PROBABILITY = 1.0 - 2.0 * (LOW_TAIL / 100.0)
#: The fewest runs whose 3-sigma tails are estimated rather than pinned at the corridor's
#: most extreme run: 1 / 0.00135 = 740.7, so that the corridor holds, on average, one run
#: beyond each tail. A design from fewer runs is a draft (``--preliminary``), never
#: qualified.
MIN_QUALIFYING_RUNS = math.ceil(100.0 / LOW_TAIL)


def runs_problem(runs: int, preliminary: bool) -> str | None:
    """Why a corridor of ``runs`` cannot qualify a design (None: it can, or ``preliminary``
    asks for a draft): its 3-sigma tails need :data:`MIN_QUALIFYING_RUNS` runs. Said with
    the command's flags (``chute.api`` says them as its arguments)."""
    if runs >= MIN_QUALIFYING_RUNS or preliminary:
        return None
    return (f"--runs {runs}: the design's 3-sigma tails (p0.135, p99.865) need at least "
            f"{MIN_QUALIFYING_RUNS} runs (1/0.00135: one run expected beyond each tail; fewer "
            f"and the tail is the corridor's most extreme run); give --runs "
            f"{MIN_QUALIFYING_RUNS} or more, or --preliminary for a draft that is not "
            "qualified")


class DesignInfeasibleError(Exception):
    """No parameter set qualifies the corridor: ``binding`` names the limit, ``problems``
    say by how much."""

    def __init__(self, problems: list[str], binding: str, report: dict[str, Any]) -> None:
        super().__init__("; ".join(problems))
        self.problems = problems
        self.binding = binding
        self.report = report


@dataclass
class RunTruth:
    """One corridor run's truth, reduced to what the rules need (SI, times from t = 0)."""

    scenario: Scenario
    entry_velocity_mps: float
    peak_mps2: float
    peak_time_s: float
    peak_q_pa: float
    arm_time_s: float
    end_time_s: float
    reached_floor: bool
    noise_floor_mps2: float
    time_s: np.ndarray = field(repr=False)
    decel_mps2: np.ndarray = field(repr=False)
    states: np.ndarray = field(repr=False)  # V, gamma, h per sample
    plant: tuple[Any, np.ndarray] = field(repr=False, default=None)  # type: ignore[assignment]
    #: the oscillation's parameters and its cycle-mean reading factor at the peak's q
    aoa_params: Any = field(repr=False, default=None)
    peak_factor: float = 1.0
    #: the sample of the peak, and -min(D/m) from it to each later sample: nondecreasing,
    #: so the first post-peak sample at or below a level is one binary search away
    peak_index: int = field(init=False, repr=False)
    falling_floor: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.peak_index = int(np.argmax(self.decel_mps2))
        # fmin: a NaN sample never counts as at or below a level (as in a comparison)
        self.falling_floor = -np.fmin.accumulate(self.decel_mps2[self.peak_index:])


def _arm_time(sc: Scenario) -> float:
    arms = [t for t, c in sc.commands if c == CommandId.ARM]
    return float(min(arms)) if arms else 0.0


def fly_truth(sc: Scenario) -> RunTruth:
    """A run's entry without the parachute, sampled at the trigger's rate, to the box floor."""
    params, tables = scenario_plant(sc)
    rate = sc.fsw.sample_rate_hz
    n = sc.rk4_substeps
    floor = max(sc.case.floor_altitude_m, sc.qualification.min_altitude_m)
    traj = integrate_fixed(params, tables, sc.case.initial_state(), 1.0 / (rate * n),
                           sc.max_time_s, stop_altitude_m=floor,
                           ceiling_altitude_m=sc.case.atmosphere.max_altitude_m, compiled=True)
    t = traj.time_s[::n]
    decel = traj.sensed_decel_mps2[::n]
    states = np.column_stack([traj.velocity_mps[::n], traj.flight_path_angle_rad[::n],
                              traj.altitude_m[::n]])
    k = int(np.argmax(decel))
    pk_state = TrajectoryState(float(states[k, 0]), float(states[k, 1]), float(states[k, 2]),
                               0.0)
    q_pk = aero_conditions(pk_state, params, tables).dynamic_pressure_pa
    noise = max((abs(c.bias_mps2) + 5.0 * c.noise_density_mps2_rthz * math.sqrt(rate)
                 for c in sc.imu_channels), default=0.0)
    aoa = sc.aoa.params()
    return RunTruth(sc, sc.case.entry_velocity_mps, float(decel[k]), float(t[k]), q_pk,
                    _arm_time(sc), float(t[-1]), traj.end_reason == "ground", noise,
                    t, decel, states, (params, tables), aoa,
                    float(_cycle_means(aoa, np.array([q_pk]))[0]))


#: Columns of a deploy-state table (:func:`crossing_states`).
STATE_COLUMNS = ("time_s", "velocity_mps", "altitude_m", "mach", "dynamic_pressure_pa",
                 "heating_ratio")


@dataclass(frozen=True)
class InvalidDraw:
    """A corridor run whose drawn inputs a model refused (no trial of the trigger)."""

    run: int
    reason: str


@dataclass(frozen=True)
class Corridor:
    """The corridor's truth flights (:func:`fly_corridor`): the valid draws' truths in run
    order, and the invalid draws apart."""

    runs: list[RunTruth]
    invalid: list[InvalidDraw]

    def invalid_summary(self) -> dict[str, Any]:
        """``count``, ``reasons`` and ``first``, as a campaign summary's ``invalid_draws``."""
        runs = np.array([d.run for d in self.invalid], dtype=np.int64)
        reasons = np.array([d.reason for d in self.invalid], dtype=object)
        return invalid_draws(runs, reasons, np.ones(runs.size, dtype=bool))


def truth_or_invalid(spec: CampaignSpec, run: int) -> RunTruth | InvalidDraw:
    """Run ``run``'s truth (:func:`fly_truth`), or the reason its draw is invalid."""
    try:
        sc = run_scenario(spec, run)
    except (ConfigError, ValueError) as exc:
        return InvalidDraw(run, str(exc))
    return fly_truth(sc)


def fly_corridor(spec: CampaignSpec, threads: int | None = None) -> Corridor:
    """Every run's truth (:func:`fly_truth`), in run order, on ``threads`` threads (default
    every core): the compiled loop releases the GIL, and each run is a pure function of
    the spec and its index, so the corridor is the same on any number of threads. A run
    whose drawn inputs a model refuses is an invalid draw, kept apart, never a crash."""
    done: list[RunTruth | InvalidDraw] = []
    # serially up to the first valid draw: it compiles (or loads) once, before the threads
    while len(done) < spec.runs and (not done or isinstance(done[-1], InvalidDraw)):
        done.append(truth_or_invalid(spec, len(done)))
    rest = range(len(done), spec.runs)
    workers = max(1, min(threads or os.cpu_count() or 1, len(rest)))
    if workers == 1:
        done += [truth_or_invalid(spec, i) for i in rest]
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            done += list(pool.map(lambda i: truth_or_invalid(spec, i), rest))
    return Corridor([r for r in done if isinstance(r, RunTruth)],
                    [r for r in done if isinstance(r, InvalidDraw)])


def crossing_state(run: RunTruth, ratio: float, heat_ref: HeatingReference,
                   exponent: float) -> dict[str, float] | None:
    """The state where the true D/m first falls to ``ratio`` x peak after the peak
    (linear between samples), or None if the trajectory reaches the floor first."""
    cols, reached = crossing_states(run, np.array([ratio], dtype=np.float64), heat_ref,
                                    exponent, compiled=False)
    if not reached[0]:
        return None
    return {k: float(v[0]) for k, v in cols.items()}


def crossing_states(run: RunTruth, ratios: np.ndarray, heat_ref: HeatingReference,
                    exponent: float, compiled: bool = True,
                    ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """:func:`crossing_state` at each of an array of ratios: the columns of
    :data:`STATE_COLUMNS` (NaN where the ratio is never reached) and the reached mask.

    The first post-peak sample at or below ``ratio`` x peak is the first at which the
    running minimum of D/m from the peak is (the running minimum reaches a level exactly
    where the samples first do), found by binary search; the interpolation and the
    conditions are the scalar arithmetic, element by element.
    """
    levels = ratios * run.peak_mps2
    at = np.searchsorted(run.falling_floor, -levels, side="left")
    reached = at < run.falling_floor.size
    j = run.peak_index + at[reached]
    level = levels[reached]
    d0, d1 = run.decel_mps2[j - 1], run.decel_mps2[j]
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(d0 == d1, 0.0, (d0 - level) / (d0 - d1))
    s0, s1 = run.states[j - 1], run.states[j]
    state = s0 + w[:, None] * (s1 - s0)
    t0, t1 = run.time_s[j - 1], run.time_s[j]
    params, tables = run.plant
    conditions = compile_function(deploy_conditions) if compiled else deploy_conditions
    mach, q, heating = conditions(np.ascontiguousarray(state[:, 0]),
                                  np.ascontiguousarray(state[:, 1]),
                                  np.ascontiguousarray(state[:, 2]), params, tables,
                                  float(exponent), heat_ref)
    cols = {k: np.full(ratios.size, np.nan) for k in STATE_COLUMNS}
    for name, values in (("time_s", t0 + w * (t1 - t0)), ("velocity_mps", state[:, 0]),
                         ("altitude_m", state[:, 2]), ("mach", mach),
                         ("dynamic_pressure_pa", q), ("heating_ratio", heating)):
        cols[name][reached] = values
    return cols, reached


def deploy_conditions(velocity_mps: np.ndarray, flight_path_angle_rad: np.ndarray,
                      altitude_m: np.ndarray, params: Any, tables: np.ndarray,
                      exponent: float, reference: HeatingReference,
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mach, dynamic pressure (Pa) and heating ratio (Eq 4) at each of an array of states.

    The plant's own :func:`sim.physics.dynamics.aero_conditions`, compiled by
    :func:`crossing_states` (``sim.jit.compile_function``) so that a run's whole ratio
    grid costs one call.
    """
    n = velocity_mps.size
    mach = np.empty(n)
    q = np.empty(n)
    heating = np.empty(n)
    for i in range(n):
        aero = aero_conditions(TrajectoryState(velocity_mps[i], flight_path_angle_rad[i],
                                               altitude_m[i], 0.0), params, tables)
        mach[i] = aero.mach
        q[i] = aero.dynamic_pressure_pa
        heating[i] = heating_ratio(aero.density_kg_m3, velocity_mps[i], exponent, reference)
    return mach, q, heating


def detection_time(run: RunTruth, onset_mps2: float, onset_time_s: float) -> float:
    """When the true D/m has stayed above the onset threshold for the onset time, s."""
    above = np.nonzero(run.decel_mps2 >= onset_mps2)[0]
    if above.size == 0:
        return math.nan
    return float(run.time_s[above[0]] + onset_time_s)


def margins(values: dict[str, np.ndarray], box: Qualification) -> dict[str, dict[str, float]]:
    """Normalised margins to each box limit at the 3-sigma tail (the value, the limit and
    (limit - value) / limit for ceilings, (value - floor) / floor for the floors).

    ``values`` holds each limit's deploy values by the limit's name (:data:`LIMITS`)."""
    out: dict[str, dict[str, float]] = {}
    for lim in box.limits:
        limit = box.limit_value(lim)
        x = values[lim.name]
        x = x[np.isfinite(x)]
        if not x.size:
            out[lim.name] = {"tail": math.nan, "limit": limit, "margin": -math.inf}
            continue
        tail = float(np.percentile(x, HIGH_TAIL if lim.direction == "max" else LOW_TAIL))
        out[lim.name] = {"tail": tail, "limit": limit, "margin": lim.margin(tail, limit)}
    return out


def _binding(m: dict[str, dict[str, float]]) -> tuple[str, float]:
    name = min(m, key=lambda k: m[k]["margin"])
    return name, m[name]["margin"]


def _deploy_table(cols: dict[str, np.ndarray], reached: np.ndarray,
                  ) -> tuple[dict[str, np.ndarray], int]:
    """One ratio's deploy states over the corridor (a row of :func:`crossing_states`'s
    columns, runs along it): a run that never gets there has a NaN state, counted against
    the floor (altitude -inf: the box is lost)."""
    table = {k: v.copy() for k, v in cols.items()}
    table["altitude_m"][~reached] = -math.inf
    return table, int(np.count_nonzero(~reached))


def _ratio_scan(runs: list[RunTruth], ratios: np.ndarray, heat_ref: HeatingReference,
                exponent: float) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Every run's crossing states at its own row of ``ratios`` (runs x grid): the columns
    as (grid x runs) arrays and the reached mask."""
    cols = {k: np.empty((ratios.shape[1], len(runs))) for k in STATE_COLUMNS}
    reached = np.empty((ratios.shape[1], len(runs)), dtype=bool)
    for i, run in enumerate(runs):
        c, hit = crossing_states(run, ratios[i], heat_ref, exponent)
        for k in STATE_COLUMNS:
            cols[k][:, i] = c[k]
        reached[:, i] = hit
    return cols, reached


def _quantile(x: np.ndarray, p: float) -> float:
    x = x[np.isfinite(x)]
    return float(np.percentile(x, p)) if x.size else math.nan


@dataclass
class Design:
    """What :func:`design` returns (every value SI, as in the parameter table)."""

    parameters: dict[str, Any]
    starting: dict[str, Any]
    rationale: dict[str, dict[str, Any]]
    truth_margins: dict[str, dict[str, float]]
    #: the truth corridor's invalid draws (:meth:`Corridor.invalid_summary`): left out
    invalid_draws: dict[str, Any]


@dataclass(frozen=True)
class Rule:
    """One design rule's result: the parameter values it sets (SI) and, per parameter,
    its rationale (the rule's text and the corridor's numbers behind it)."""

    values: dict[str, Any]
    rationale: dict[str, dict[str, Any]]


@dataclass(frozen=True)
class RatioChoice:
    """Rules 5 and 6 together (:func:`_choose_ratio`): the deploy ratio and the
    angle-of-attack bias that fly each other's deploys, and what the choice leaves.

    Attributes
    ----------
    ratio : float
        The chosen grid ratio.
    bias : float
        The corridor's median bias at that ratio's deploys.
    biases : list of float
        Each run's bias.
    eq7_start : float
        Rule 6's starting point (Eq 7 at the nominal run's speed into the box).
    info : dict
        The choice's margins, binding limit and its margin (``worst``), the timers'
        admissible windows (``timers``: name -> (earliest, latest) s), their room.
    """

    ratio: float
    bias: float
    biases: list[float]
    eq7_start: float
    info: dict[str, Any]


#: The two timers rule 7 sets: (parameter, what it is timed from).
_TIMERS = (("backup_delay_s", "entry detection"), ("arm_timeout_s", "arming"))
#: The backup choices (parameter ``backup_kind``): the parameter each sets and what it is
#: counted from (:class:`flightsw.parameters.BackupKind`).
BACKUPS = {"entry_timer": ("backup_delay_s", "entry detection", "s"),
           "peak_timer": ("backup_after_peak_s", "the held peak", "s"),
           "sensed_velocity": ("backup_velocity_loss_fraction",
                               "entry detection, in sensed velocity loss over V_E", "")}


def _refuse_unusable_box(spec: CampaignSpec) -> None:
    """A box the design cannot balance: a rotating corridor, no altitude floor, or a
    floor at or above every entry."""
    if problem := planar_only_problem(spec.baseline, "the design's truth corridor"):
        raise ConfigError([problem])
    box = spec.baseline.qualification
    if not box.min_altitude_m > 0.0:
        raise DesignInfeasibleError(
            ["the design balances the box's ceilings against its altitude floor; the "
             "baseline's [qualification] min_altitude_m is 0"], "altitude_m", {})
    entry_low = _lowest_entry_altitude(spec)
    if box.min_altitude_m >= entry_low:
        raise DesignInfeasibleError(
            [f"the box's altitude floor ({box.min_altitude_m:.6g} m) is at or above the "
             f"corridor's lowest entry altitude ({entry_low:.6g} m): every run starts below "
             "the floor, so no deploy can be inside the box"], "altitude_m", {})


def _entry_velocity_rule(runs: list[RunTruth], ve: float) -> Rule:
    """Rule 2: the corridor's median entry speed ``ve`` (m/s)."""
    return Rule({"expected_entry_velocity_mps": round(ve, 1)}, {"expected_entry_velocity_mps": {
        "rule": "the corridor's median entry speed",
        "corridor": [float(min(r.entry_velocity_mps for r in runs)),
                     float(max(r.entry_velocity_mps for r in runs))]}})


def _onset_rule(runs: list[RunTruth], peaks: np.ndarray) -> Rule:
    """Rule 3: 10% of the lowest peak, at least twice the worst noise floor (m/s^2)."""
    floor = max(r.noise_floor_mps2 for r in runs)
    onset = ONSET_PEAK_FRACTION * float(peaks.min())
    if onset < 2.0 * floor:
        raise DesignInfeasibleError(
            [f"onset_threshold: twice the noise floor ({2 * floor:.3g} m/s^2) exceeds "
             f"{ONSET_PEAK_FRACTION:.0%} of the lowest peak ({onset:.3g} m/s^2): the sensor "
             "cannot see the rise of this corridor's weakest entry"], "onset_threshold_mps2", {})
    value = _round_sig(onset)
    return Rule({"onset_threshold_mps2": value}, {"onset_threshold_mps2": {
        "rule": f"{ONSET_PEAK_FRACTION:.0%} of the corridor's lowest peak (detection inside the "
                "pulse, where the corridor's timing spread, which the backup timer must "
                "span, is smallest), at least twice the worst noise floor (|bias| + 5 sigma "
                "per sample)",
        "noise_floor_mps2": floor, "lowest_peak_mps2": float(peaks.min()),
        "margin_to_lowest_peak": 1.0 - value / float(peaks.min())}})


def _min_peak_rule(peaks: np.ndarray) -> Rule:
    """Rule 4: half the lowest true peak (m/s^2)."""
    return Rule({"min_peak_mps2": _round_sig(0.5 * float(peaks.min()))}, {"min_peak_mps2": {
        "rule": "half the corridor's lowest true peak", "lowest_peak_mps2": float(peaks.min()),
        "highest_peak_mps2": float(peaks.max())}})


def _timer_windows(t_dep: np.ndarray, t_det: np.ndarray, t_arm: np.ndarray,
                   t_box: np.ndarray, t_lost: np.ndarray, t_peak: np.ndarray,
                   loss_dep: np.ndarray, loss_lost: np.ndarray
                   ) -> dict[str, tuple[float, float]]:
    """Each backup's and the arm timeout's (earliest admissible, latest admissible) value,
    3-sigma tails: after the healthy ratio deploy ``t_dep`` (the arm timeout, which only
    runs until entry is detected: after the healthy detection and the box's entry) and
    before the fall through the floor ``t_lost``. The entry timer is timed from
    detection, the peak timer from the true peak, the sensed-velocity backup in the true
    sensed velocity loss from detection over V_E (``loss_dep``, ``loss_lost``)."""
    out = {}
    for name, first, lost in (
            ("backup_delay_s", t_dep - t_det, t_lost - t_det),
            ("backup_after_peak_s", t_dep - t_peak, t_lost - t_peak),
            ("backup_velocity_loss_fraction", loss_dep, loss_lost),
            ("arm_timeout_s", np.maximum(t_det, t_box) - t_arm, t_lost - t_arm)):
        out[name] = (_quantile(first, HIGH_TAIL) if np.all(np.isfinite(first)) else math.inf,
                     _quantile(lost, LOW_TAIL) if np.any(np.isfinite(lost)) else math.inf)
    return out


def _room(window: tuple[float, float]) -> float:
    """A window's room: its width over its latest end (1 if it never closes); -inf if it
    is empty."""
    lo, hi = window
    if not hi > lo:
        return -math.inf
    return (hi - lo) / hi if math.isfinite(hi) and hi > 0 else 1.0


def _sensed_loss(run: RunTruth, cum: np.ndarray, times: np.ndarray, t_detect: float,
                 ve: float) -> np.ndarray:
    """The true sensed velocity loss from ``t_detect`` to each of ``times`` over V_E
    (``cum``: the run's integral of D/m from its start, trapezoids; inf where a time is
    not finite: a deploy or a floor that never comes)."""
    finite = np.isfinite(times)
    at = np.interp(np.where(finite, times, run.time_s[-1]), run.time_s, cum)
    out = (at - np.interp(t_detect, run.time_s, cum)) / ve
    return np.where(finite, out, math.inf)


def _choose_ratio(runs: list[RunTruth], peaks: np.ndarray, t_det: np.ndarray, ve: float,
                  box: Qualification, heat_ref: HeatingReference,
                  backups: tuple[str, ...] = tuple(BACKUPS)) -> RatioChoice:
    """Rules 5 and 6 together: the bias depends on the deploy q, the deploy on the bias.

    A ratio is admissible only if the arm timeout and one of ``backups`` (rule 7) fit
    between its deploys and the box's floor; at each ratio the entry timer is taken where
    it fits, else the backup with the most room. The reading factor at each grid
    ratio's crossing does not depend on the bias: it is taken once, and each pass (at
    most three) finds only the crossings at the true ratios.
    """
    # every run's crossings of the ratio grid: rule 6's start, the box's entry, and the
    # deploy q each grid ratio's reading factor is taken at
    grid = np.array(RATIO_GRID)
    at_grid, hit_grid = _ratio_scan(runs, np.tile(grid, (len(runs), 1)), heat_ref,
                                    box.heating_exponent)
    # rule 6's starting point: Eq 7 at the nominal run's speed where it enters the box
    nominal = int(np.argsort(peaks)[len(runs) // 2])
    r0 = _eq7_start(at_grid, hit_grid, nominal, box, ve)
    t_lost = np.array([r.end_time_s if r.reached_floor else math.inf for r in runs])
    t_arm = np.array([r.arm_time_s for r in runs])
    # when each run's truth first satisfies every ceiling after the peak (the largest grid
    # ratio whose crossing is inside them): an arm-timeout deploy must not come earlier
    t_box = np.array([_box_entry_time(at_grid, hit_grid, i, box) for i in range(len(runs))])
    q_grid = np.where(hit_grid, at_grid["dynamic_pressure_pa"],
                      np.array([run.peak_q_pa for run in runs]) * grid[:, None])
    t_peak = np.array([r.peak_time_s for r in runs])
    cums = [np.concatenate([[0.0], np.cumsum(0.5 * (r.decel_mps2[1:] + r.decel_mps2[:-1])
                                             * np.diff(r.time_s))]) for r in runs]
    loss_lost = np.array([_sensed_loss(r, c, np.array([tl]), td, ve)[0]
                          for r, c, tl, td in zip(runs, cums, t_lost, t_det, strict=True)])
    f_peak = np.array([run.peak_factor for run in runs])
    f_dep = np.column_stack([_cycle_means(run.aoa_params, q_grid[:, i])
                             for i, run in enumerate(runs)])
    bias = 0.0
    best: tuple[float, float, dict[str, Any]] | None = None
    biases: list[float] = []
    for _ in range(3):
        factor = grid[:, None] * ((1.0 - bias) * f_peak / f_dep)
        true = np.where(factor < 0.999, factor, 0.999)
        cols, hit = _ratio_scan(runs, np.ascontiguousarray(true.T), heat_ref,
                                box.heating_exponent)
        loss = np.column_stack([_sensed_loss(r, c, cols["time_s"][:, i], t_det[i], ve)
                                for i, (r, c) in enumerate(zip(runs, cums, strict=True))])
        scored = []
        for g, r in enumerate(RATIO_GRID):
            table, missed = _deploy_table({k: v[g] for k, v in cols.items()}, hit[g])
            m = margins({name: table[column] for name, column, *_ in LIMITS}, box)
            name, worst = _binding(m)
            bounds = _timer_windows(table["time_s"], t_det, t_arm, t_box, t_lost, t_peak,
                                    loss[g], loss_lost)
            # each window's room, as a fraction of its latest admissible value, counts as a
            # margin too: the ratio balances the box's ceilings against the backup's window
            # the arm timeout (entry never detected: a dead or inverted sensor) counts
            # where its window is open; where the corridor leaves it none it is set after
            # every healthy case (rule 7) and does not decide the ratio
            arm = _room(bounds["arm_timeout_s"])
            rooms = {k: min(_room(bounds[BACKUPS[k][0]]), arm) if arm > -math.inf
                     else _room(bounds[BACKUPS[k][0]]) for k in backups}
            # the entry timer wherever it fits (one event to count from, the heritage
            # backup); else the backup with the most room
            kind = ("entry_timer" if "entry_timer" in backups
                    and rooms["entry_timer"] > -math.inf
                    else max(backups, key=lambda k: rooms[k]))
            room = rooms[kind]
            lo, hi = bounds[BACKUPS[kind][0]]
            gap = hi - lo if arm == -math.inf else min(
                hi - lo, bounds["arm_timeout_s"][1] - bounds["arm_timeout_s"][0])
            scored.append((min(worst, room) if gap > 0.0 else -math.inf, r,
                           {"margins": m, "binding": name, "worst": worst, "missed": missed,
                            "table": table, "timers": bounds, "gap": gap, "room": room,
                            "backup": kind, "backup_rooms": rooms}))

        def finite(x: float) -> float:
            return x if x == x else -math.inf  # NaN ranks last

        admissible = [c for c in scored if c[2]["gap"] > 0.0]
        inside = [c for c in scored if c[2]["worst"] >= 0.0]
        if admissible:
            best = max(admissible, key=lambda c: (c[0], c[2]["gap"]))
        elif not inside:  # no ratio meets the ceilings: the best-margin one names them
            best = max(scored, key=lambda c: finite(c[2]["worst"]))
        else:  # the ceilings can be met but never with a timer window: the floor binds
            best = max(inside, key=lambda c: finite(c[2]["gap"]))
        q_at = best[2]["table"]["dynamic_pressure_pa"]
        biases = [float(1.0 - _cycle_means(run.aoa_params, np.array([q]))[0] / run.peak_factor)
                  for run, q in zip(runs, q_at, strict=True) if math.isfinite(q)]
        new_bias = float(np.median(biases)) if biases else 0.0
        if abs(new_bias - bias) < 1e-4:
            break
        bias = new_bias
    assert best is not None
    return RatioChoice(ratio=best[1], bias=bias, biases=biases, eq7_start=r0, info=best[2])


def _aoa_bias_rule(choice: RatioChoice, law: str) -> Rule:
    """Rule 5: the corridor's median 1 - F_dep / F_pk at the chosen ratio's deploys."""
    return Rule({"aoa_bias": round(choice.bias, 4)}, {"aoa_bias": {
        "rule": "1 - F_dep / F_pk, the cycle-mean reading factor at the deploy's and the "
                "peak's dynamic pressure (vehicle law and oscillation envelope), median "
                "over the corridor",
        "law": law,
        "range_over_corridor": ([float(min(choice.biases)), float(max(choice.biases))]
                                if choice.biases else [0, 0])}})


def _deploy_ratio_rule(choice: RatioChoice) -> Rule:
    """Rule 6: the grid ratio with the largest smallest normalised margin."""
    info = choice.info
    return Rule({"deploy_ratio": round(choice.ratio, 5)}, {"deploy_ratio": {
        "rule": "Eq 7 start, corrected by simulation: the grid ratio maximising the smallest "
                "of the normalised margins to the box at p0.135 / p99.865 and the backup "
                "timers' room (their admissible window over its end time; a ratio leaving "
                "none is not admissible)",
        "eq7_start": choice.eq7_start, "binding_limit": info["binding"],
        "binding_margin": info["worst"], "timer_room": info["room"],
        "margins": info["margins"]}})


def _timer_first(name: str) -> str:
    return ("the healthy entry detection and the box's ceilings" if name == "arm_timeout_s"
            else "the healthy ratio deploy")


def _refuse_infeasible_ratio(choice: RatioChoice) -> None:
    """The ceilings first (a box no ratio meets), then the timers (no window at any ratio)."""
    info, r_best, worst = choice.info, choice.ratio, choice.info["worst"]
    backups = tuple(info["backup_rooms"])
    report = {"deploy_ratio": r_best, "margins": info["margins"], "timers": info["timers"],
              "backup": info["backup"]}
    if worst < 0.0 and not math.isfinite(info["margins"][info["binding"]]["tail"]):
        raise DesignInfeasibleError(
            [f"no deploy ratio puts the corridor inside the box: at the best ratio "
             f"{r_best:.4g} no run reaches the ratio above the floor"], info["binding"], report)
    if worst < 0.0:
        m = info["margins"][info["binding"]]
        raise DesignInfeasibleError(
            [f"no deploy ratio puts the corridor inside the box: at the best ratio "
             f"{r_best:.4g} the binding limit {info['binding']} has its 3-sigma tail "
             f"{m['tail']:.4g} against {m['limit']:.4g} ({-worst:.1%} beyond)"],
            info["binding"], report)
    kind = info["backup"]
    arm_open = _room(info["timers"]["arm_timeout_s"]) > -math.inf
    for name, what in ((BACKUPS[kind][0], BACKUPS[kind][1]), _TIMERS[1]):
        lo, hi = info["timers"][name]
        if hi > lo or (name == "arm_timeout_s" and not arm_open):
            continue
        unit = BACKUPS[kind][2] if name != "arm_timeout_s" else "s"
        if not math.isfinite(lo):
            # some runs never reach the ratio above the floor: no healthy deploy to time
            n = len(info["table"]["time_s"])
            first = (f"{info['missed']} of the corridor's {n} runs fall through the box "
                     f"floor before the ratio with the widest window ({r_best:.4g}) deploys "
                     f"them, so {_timer_first(name)} has no 3-sigma value")
        else:
            first = (f"{_timer_first(name)} (p99.865, {_amount(lo, unit)} after {what}, at "
                     f"the widest window, ratio {r_best:.4g}) comes after the fall through "
                     f"the box floor (p0.135, {_amount(hi, unit)}, {_amount(lo - hi, unit)} "
                     "short)")
        others = "; ".join(
            f"{k}: {_amount(w[0] - w[1], BACKUPS[k][2])} short" if w[1] <= w[0] else
            f"{k}: fits" for k in backups
            if k != kind and (w := info["timers"][BACKUPS[k][0]]) and math.isfinite(w[0]))
        raise DesignInfeasibleError(
            [f"{name}: at every deploy ratio, {first}: no backup ({', '.join(backups)}) can "
             "back up the ratio without pre-empting it; the altitude floor binds against the "
             "corridor's spread" + (f" (at that ratio, {others})" if others else "")],
            "altitude_m", report)


def _amount(x: float, unit: str) -> str:
    """A window's value: seconds to 0.1 s, a fraction of V_E to 4 digits."""
    return f"{x:.1f} s" if unit == "s" else f"{x:.4f} V_E"


def _timer_rule(choice: RatioChoice) -> Rule:
    """Rule 7: the backup with the most room (``backup_kind``) at the midpoint of its
    admissible window, and the arm timeout at the midpoint of its own. With the peak timer
    or the sensed-velocity backup, the entry timer stays as the fail-safe of a trigger that
    never sees the peak or a sensor that goes silent: after every healthy deploy (its
    earliest admissible time x 1.05, or its window's midpoint where it has one)."""
    kind = choice.info["backup"]
    windows = choice.info["timers"]
    values: dict[str, Any] = {"backup_kind": kind}
    rationale: dict[str, dict[str, Any]] = {"backup_kind": {
        "rule": "the entry timer wherever its admissible window is open (one event to count "
                "from); else the backup whose window leaves the most room (its width over "
                "its latest end, with the arm timeout's) at the chosen ratio",
        "rooms": {k: (r if r > -math.inf else None)  # None: no window at this ratio
                  for k, r in choice.info["backup_rooms"].items()}}}
    names = [(BACKUPS[kind][0], BACKUPS[kind][1]), _TIMERS[1]]
    if kind != "entry_timer":
        lo, hi = windows["backup_delay_s"]
        fail_safe = lo + 0.5 * (hi - lo) if hi > lo else 1.05 * lo
        values["backup_delay_s"] = round(fail_safe, 1)
        rationale["backup_delay_s"] = {
            "rule": f"the fail-safe of the {kind} backup (a peak never seen, a silent "
                    "sensor): after every healthy ratio deploy, timed from entry detection "
                    "(the midpoint of its window, or 1.05 x its earliest admissible time "
                    "where the corridor leaves it none, which a silent sensor may then "
                    "deploy below the floor)",
            "earliest_admissible_s": lo, "latest_admissible_s": hi}
    for name, what in names:
        lo, hi = windows[name]
        if name == "arm_timeout_s" and not hi > lo:
            values[name] = round(1.05 * lo, 1)
            rationale[name] = {
                "rule": "the corridor leaves the arm timeout no window (its healthy "
                        "detections and box entries spread past its earliest fall through "
                        "the floor): 1.05 x its earliest admissible time, after every healthy "
                        "case, so it never pre-empts one; an entry never detected (a dead or "
                        "inverted sensor, a double fault) may then deploy below the floor",
                "earliest_admissible_s": lo, "latest_admissible_s": hi}
            continue
        digits = 4 if name == "backup_velocity_loss_fraction" else 1
        value = round(lo + 0.5 * (hi - lo) if math.isfinite(hi) else 1.5 * lo, digits)
        values[name] = value
        rationale[name] = {
            "rule": f"midpoint between {_timer_first(name)} (p99.865) and the fall through "
                    f"the altitude floor (p0.135), counted from {what}",
            "earliest_admissible": lo, "latest_admissible": hi,
            "margin_early": value - lo, "margin_late": hi - value}
        if name != "backup_velocity_loss_fraction":  # the names issue 15 gave the timers
            rationale[name].update({"earliest_admissible_s": lo, "latest_admissible_s": hi,
                                    "margin_early_s": value - lo, "margin_late_s": hi - value})
    return Rule(values, rationale)


def _peak_window_rule(runs: list[RunTruth], t_det: np.ndarray) -> Rule:
    """Rule 8, time: the corridor's earliest x 0.8 and latest x 1.25 peak after detection."""
    t_pk = np.array([r.peak_time_s for r in runs]) - t_det
    why = {"rule": "the corridor's earliest x 0.8 and latest x 1.25 peak time after detection",
           "corridor_s": [float(np.nanmin(t_pk)), float(np.nanmax(t_pk))]}
    return Rule({"peak_window_min_s": round(max(0.0, 0.8 * float(np.nanmin(t_pk))), 2),
                 "peak_window_max_s": round(1.25 * float(np.nanmax(t_pk)), 2)},
                {"peak_window_min_s": why, "peak_window_max_s": why})


def _velocity_window_rule(runs: list[RunTruth], t_det: np.ndarray, ve: float) -> Rule:
    """Rule 8, velocity: the smallest x 0.8 and largest x 1.25 sensed loss to the peak,
    over V_E."""
    dv = np.array([_velocity_loss(r, td) for r, td in zip(runs, t_det, strict=True)]) / ve
    why = {"rule": "the corridor's smallest x 0.8 and largest x 1.25 sensed velocity loss "
                   "from detection to the peak, over V_E",
           "corridor": [float(np.nanmin(dv)), float(np.nanmax(dv))]}
    return Rule({"peak_velocity_loss_min_fraction": round(max(0.0, 0.8 * float(np.nanmin(dv))),
                                                          4),
                 "peak_velocity_loss_max_fraction": round(min(2.0, 1.25 * float(np.nanmax(dv))),
                                                          4)},
                {"peak_velocity_loss_min_fraction": why, "peak_velocity_loss_max_fraction": why})


def design(spec: CampaignSpec, backups: tuple[str, ...] = tuple(BACKUPS)) -> Design:
    """Derive the mission-dependent parameters from the corridor, rule by rule (module
    docstring): each rule returns its values and rationale (:class:`Rule`).

    Raises
    ------
    DesignInfeasibleError
        If a rule's bounds cross or the best deploy ratio leaves a box limit violated.
    """
    _refuse_unusable_box(spec)
    corridor = fly_corridor(spec)  # rule 1
    if not corridor.runs:
        reasons = corridor.invalid_summary()["reasons"]
        raise ConfigError([f"every one of the corridor's {spec.runs} runs is an invalid draw "
                           f"(inputs a model refuses), e.g. {next(iter(reasons))}"])
    try:
        return _design_from(spec, corridor, backups)
    except DesignInfeasibleError as exc:
        exc.report.setdefault("invalid_draws", corridor.invalid_summary())
        raise


def _design_from(spec: CampaignSpec, corridor: Corridor, backups: tuple[str, ...]
                 ) -> Design:
    """Rules 2-9 over the corridor's valid draws (:func:`design`), rule 7 choosing among
    ``backups``."""
    box = spec.baseline.qualification
    start = dict(spec.baseline.fsw_values)
    runs = corridor.runs
    peaks = np.array([r.peak_mps2 for r in runs])
    ve = float(np.median([r.entry_velocity_mps for r in runs]))
    rules = [_entry_velocity_rule(runs, ve), _onset_rule(runs, peaks), _min_peak_rule(peaks)]
    onset_s = float(start.get("onset_time_s", PARAMETERS_BY_NAME["onset_time_s"].default))
    onset = rules[1].values["onset_threshold_mps2"]
    t_det = np.array([detection_time(r, onset, onset_s) for r in runs])
    unknown = sorted(set(backups) - set(BACKUPS))
    if unknown or not backups:
        raise ConfigError([f"backups {unknown or '(none)'}: choose from {', '.join(BACKUPS)}"])
    choice = _choose_ratio(runs, peaks, t_det, ve, box, hyperflo_reference(), backups)
    rules += [_aoa_bias_rule(choice, spec.baseline.aoa.law), _deploy_ratio_rule(choice)]
    _refuse_infeasible_ratio(choice)
    rules += [_timer_rule(choice), _peak_window_rule(runs, t_det),
              _velocity_window_rule(runs, t_det, ve)]
    p: dict[str, Any] = {}
    rationale: dict[str, dict[str, Any]] = {}
    for rule in rules:
        p.update(rule.values)
        rationale.update(rule.rationale)
    values = {**start, **p}
    build_params(values)  # the cross-checks (onset < min_peak, window order, ...)
    return Design(values, start, rationale, choice.info["margins"],
                  corridor.invalid_summary())


def _lowest_entry_altitude(spec: CampaignSpec) -> float:
    """The lowest entry altitude of the corridor, m (the baseline's unless dispersed)."""
    values = [spec.baseline.case.entry_altitude_m]
    values += [float(v) for d in spec.dispersions if d.column == "entry_altitude_m"
               for v in support_values(d)]
    values += [float(v) for a in spec.sweep if a.column == "entry_altitude_m" for v in a.values]
    return min(values)


def _velocity_loss(run: RunTruth, t_detect: float) -> float:
    """integral of the true D/m from detection to the peak, m/s (what the trigger senses)."""
    k = run.peak_index
    j = int(np.searchsorted(run.time_s, t_detect))
    if not j < k:
        return math.nan
    dt = run.time_s[1] - run.time_s[0]
    return float(np.sum(run.decel_mps2[j:k]) * dt)


def _inside_ceilings(at_grid: dict[str, np.ndarray], hit_grid: np.ndarray, run: int,
                     box: Qualification) -> int | None:
    """The largest grid ratio (its index) whose crossing on a run's truth satisfies every
    ceiling: where the run first enters them after the peak, to the grid's resolution;
    None if it never does above the floor."""
    for g in reversed(range(len(RATIO_GRID))):
        if not hit_grid[g, run]:
            return None  # a larger ratio is crossed earlier: no smaller one is reached
        if all(lim.passes(at_grid[lim.quantity][g, run], box.limit_value(lim))
               for lim in box.limits if lim.direction == "max"):
            return g
    return None


def _box_entry_time(at_grid: dict[str, np.ndarray], hit_grid: np.ndarray, run: int,
                    box: Qualification) -> float:
    """When the run's truth, after the peak, first satisfies every ceiling (to the ratio
    grid's resolution), s; inf if it never does above the floor."""
    g = _inside_ceilings(at_grid, hit_grid, run, box)
    return math.inf if g is None else float(at_grid["time_s"][g, run])


def _eq7_start(at_grid: dict[str, np.ndarray], hit_grid: np.ndarray, run: int,
               box: Qualification, ve: float) -> float:
    """Eq 7's ratio at the nominal run's speed where its truth first satisfies every ceiling."""
    g = _inside_ceilings(at_grid, hit_grid, run, box)
    if g is None:
        return math.nan
    x = float(at_grid["velocity_mps"][g, run]) / ve
    if x < math.exp(-0.5):
        return deceleration_ratio(x)
    return deceleration_ratio(post_peak_velocity_ratio(0.999))


def _cycle_means(aoa: Any, dynamic_pressures_pa: np.ndarray) -> np.ndarray:
    """An oscillation's cycle-mean reading factor (its ``ImuParams``) at each dynamic
    pressure (compiled)."""
    return compile_function(cycle_mean_factors)(aoa, dynamic_pressures_pa, CYCLE_PHASES)


def _round_sig(x: float, digits: int = 3) -> float:
    if x == 0 or not math.isfinite(x):
        return x
    return round(x, digits - 1 - math.floor(math.log10(abs(x))))


def verify(spec: CampaignSpec, parallel: bool = True) -> dict[str, Any]:
    """The corridor flown by the campaign kernel with ``spec``'s parameters: runs, success
    probability (Wilson 95%), deploy reasons, percentiles and 3-sigma margins to the box.
    Invalid draws are counted apart (``invalid_draws``) and left out of all of it, as in a
    campaign's summary (:func:`sim.campaign.results.summarise`)."""
    table, _ = compute_chunk(spec, 0, spec.runs, parallel=parallel)
    summary = summarise(table)
    cols = {c: np.asarray(table.column(c).to_numpy(zero_copy_only=False)) for c in (
        "deployed", "deploy_velocity_mps", "deploy_altitude_m", "deploy_mach",
        "deploy_dynamic_pressure_pa", "deploy_heating_ratio", "deploy_time_s")}
    counted = np.asarray(table.column("failure_reason").to_pylist(), object) != INVALID_DRAW
    deployed = cols["deployed"].astype(bool)[counted]
    # a run that never deploys has no deploy state: the margins leave it out and
    # P(success) counts it
    values = {name: np.where(deployed, cols[c].astype(float)[counted],
                             -math.inf if kind == "min" else math.inf)
              for name, _, c, kind, _ in LIMITS}
    pct = {}
    for c in ("deploy_velocity_mps", "deploy_altitude_m", "deploy_mach",
              "deploy_dynamic_pressure_pa", "deploy_heating_ratio", "deploy_time_s"):
        x = cols[c].astype(float)[counted][deployed]
        x = x[np.isfinite(x)]
        pct[c] = ({f"p{q:g}": float(v) for q, v in zip(PERCENTILES, np.percentile(
            x, PERCENTILES), strict=True)} if x.size else {f"p{q:g}": None for q in PERCENTILES})
    out = {k: summary[k] for k in ("runs", "runs_counted", "success_probability",
                                   "success_interval_95", "invalid_draws", "deploy_reasons",
                                   "failures")}
    return {**out, "percentiles": pct,
            "margins": margins(values, spec.baseline.qualification), "table": table}


def verify_designed(d: Design, name: str, load: Callable[[Path], CampaignSpec]
                    ) -> dict[str, Any]:
    """:func:`verify` of the designed set ``d``: its parameter file (:func:`parameters_toml`,
    mission ``name``) written to a temporary directory and the corridor loaded with it by
    ``load(path)`` (the mission's campaign with ``fsw=path``)."""
    with tempfile.TemporaryDirectory(prefix="chute-design-") as tmp:
        draft = Path(tmp) / "designed.toml"
        draft.write_text(parameters_toml(d.parameters, d, name))
        return verify(load(draft))


def verification_problems(check: dict[str, Any]) -> tuple[str, list[str]]:
    """Why a verification (:func:`verify`) does not qualify its set: the binding limit and
    the problems, or ``("", [])``. Every box limit's 3-sigma margin must be >= 0, and the
    share of runs that succeed at least :data:`MIN_SUCCESS_PROBABILITY` (a run can fail in
    ways the tails do not show: the margins and the verdicts are two counts of one box)."""
    bad = {k: m for k, m in check["margins"].items() if not m["margin"] >= 0.0}
    if bad:
        name = min(bad, key=lambda k: bad[k]["margin"])
        m = bad[name]
        if not math.isfinite(m["tail"]):
            return name, ["the designed set does not qualify in the closed-loop verification: "
                          "no run of the corridor deploys, so no limit has a 3-sigma tail"]
        return name, [f"the designed set does not qualify in the closed-loop verification: "
                      f"{name}'s 3-sigma tail {m['tail']:.4g} against {m['limit']:.4g} "
                      f"({-m['margin']:.1%} beyond)"]
    if check["success_probability"] is None:
        return "success_probability", [
            f"the designed set cannot be verified: every one of the corridor's "
            f"{check['runs']} runs is an invalid draw (inputs a model refuses)"]
    if not check["success_probability"] >= MIN_SUCCESS_PROBABILITY:
        why = ", ".join(f"{k} {v}" for k, v in check.get("failures", {}).items()) or "none named"
        return "success_probability", [
            f"the designed set does not qualify in the closed-loop verification: P(success) "
            f"= {check['success_probability']:.4f} is below {MIN_SUCCESS_PROBABILITY:.4f} "
            f"(both 3-sigma tails); failed runs: {why}"]
    return "", []


def parameters_toml(values: dict[str, Any], design_: Design, mission: str,
                    preliminary: bool = False, runs: int = 0) -> str:
    """The designed set in the configs/fsw format, a comment on each derived value; a
    ``preliminary`` set (from fewer runs than :data:`MIN_QUALIFYING_RUNS`) says so in its
    description."""
    status = (f"PRELIMINARY, not qualified: {runs} runs, the 3-sigma tails need "
              f"{MIN_QUALIFYING_RUNS}; " if preliminary else "")
    lines = [f'description = "{status}Designed by chute fsw design --mission {mission} '
             '(rules: sim/campaign/design.py; the derived values say how)"']
    for p in PARAMETERS_BY_NAME.values():
        if p.name not in values or p.name == "description":
            continue
        v = values[p.name]
        text = f'"{v}"' if isinstance(v, str) else repr(v)
        if p.name in design_.rationale:
            lines.append(f"# {design_.rationale[p.name]['rule']}")
        lines.append(f"{p.name} = {text}")
    return "\n".join(lines) + "\n"
